# Badger et al. 2019, Sec. 4.4: v0 < 0 on both sides needs beta_L' < -kappa_g,
# so a crease whose turning angle exceeds pi cannot keep v0,L < 0 everywhere.
# A circular arc of turning angle 1.25 pi (> pi), width 0.5, natural at
# K = 50, gamma0 = pi/2, to check that v0,L > 0 somewhere.
name: sec44_turning_angle
crease:
  kappa_g: 1
  s: [0, 1.25*pi]
sheet:
  width: 0.5
material:
  K: 50
  gamma0: pi/2
fold:
  mode: natural
basis:
  degree: 6
