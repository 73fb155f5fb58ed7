# Badger et al. 2019, Sec. 4.3, Fig. 10: kappa_g = cos(s), s in [0, 3 pi],
# constant width 0.7, K = 100, gamma0 = pi/2, natural configuration.
name: sec43_fig10_cosine
crease:
  kappa_g: cos(s)
  s: [0, 3*pi]
sheet:
  width: 0.7
material:
  K: 100
  gamma0: pi/2
fold:
  mode: natural
basis:
  degree: 6
