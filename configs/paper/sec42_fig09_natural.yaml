# Badger et al. 2019, Sec. 4.2, Fig. 9 (and Fig. 12): natural configuration of
# a quarter unit circle, width 0.8 on both sides, K = 50, gamma0 = pi/2; tau
# and gamma free (total energy, Eq. 21), started from the planar-uniform fold.
name: sec42_fig09_natural
crease:
  kappa_g: 1
  s: [0, pi/2]
sheet:
  width: 0.8
material:
  K: 50
  gamma0: pi/2
fold:
  mode: natural
basis:
  degree: 6
