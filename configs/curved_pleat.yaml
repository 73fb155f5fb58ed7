# A curved pleat: 3 parallel open arcs in a strip, alternating mountain and
# valley. The first arc is a circular arc of radius 2 (kappa_g = 0.5) of
# length 2; the others are its parallel offsets 0.3 apart, with a band 0.3
# wide on either side of the pleat.
name: curved_pleat
crease:
  kappa_g: 0.5
  s: [0, 2]
sheet:
  width: 0.3
creases:
  count: 3
  family: parallel
  spacing: 0.3
  # assignment: mountain / valley of each crease; left out, they alternate
  # M, V, M, ... (which also lets a sweep change creases.count)
material:
  K: 50
  gamma0: pi/2
fold:
  mode: natural
basis:
  degree: 6
