# The Bauhaus hat: an annulus folded along 4 concentric circles, alternating
# mountain and valley (Albers' and Huffman's models; Dias and Santangelo,
# EPL 2012). The innermost circle has radius 1; the others are its offsets
# 0.1 apart, with a band 0.1 wide inside the first and 0.05 outside the last.
# The solve starts from a saddle; where that start is infeasible on the whole
# pattern it is grown circle by circle (the optimizer message says how). It
# converges in about 11 s on a 2-core machine; with creases.count=8 in about 25 s.
name: bauhaus_hat
crease:
  kappa_g: 1            # the innermost circle, radius 1 ...
  s: [0, 2*pi]          # ... once around
  closed: true
sheet:
  width_left: 0.1       # the inner band (left of the first circle)
  width_right: 0.05     # the outer band (right of the last)
creases:
  count: 4
  family: concentric
  spacing: 0.1
  # assignment: mountain / valley of each crease; left out, they alternate
  # M, V, M, ... (which also lets a sweep change creases.count)
material:
  K: 100
  gamma0: pi/2
fold:
  mode: natural
  lobes: 2              # the saddle
basis:
  degree: 6
  nodes: 64
solver:
  time_limit: 900       # seconds, for all the widening steps
