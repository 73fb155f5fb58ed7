# An S pleat: 2 parallel open creases with inflections, mountain then valley.
# The first crease turns left, right, left (kappa_g = 0.5 cos s over one period,
# length 2 pi, inflections at s = pi/2 and 3 pi/2); the second is its offset
# 0.3 to the right, with a band 0.3 wide on either side. At every inflection
# the fold has no torsion on either side (foldopt imposes it). It folds gently
# (|tau| <= 0.06, gamma ~ 1.55, E = 0.698). Solves in about 1 s of optimizer
# time (about 7 s with start-up). For 3 creases use
# basis.degree=4 (at degree 6 it did not leave its start in 300 s).
name: s_pleat
crease:
  kappa_g: 0.5*cos(s)
  s: [0, 2*pi]
sheet:
  width: 0.3
creases:
  count: 2
  family: parallel
  spacing: 0.3
material:
  K: 50
  gamma0: pi/2
fold:
  mode: natural
basis:
  degree: 6
