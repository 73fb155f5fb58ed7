# Badger et al. 2019, Sec. 4.1, Figs. 7 and 8: quarter unit circle, width 0.05
# on both sides, fold angle fixed at gamma = pi/2, torsion free from tau = 0
# (a "uniform" fold: no crease energy). Paper: bending energy about 4 % below the
# planar-uniform fold.
name: sec41_fig07_width005_uniform
crease:
  kappa_g: 1
  s: [0, pi/2]
sheet:
  width: 0.05
material:
  K: 0              # unused in uniform mode (no crease energy)
  gamma0: pi/2
fold:
  mode: uniform
  gamma: pi/2
  tau: 0
basis:
  degree: 6
