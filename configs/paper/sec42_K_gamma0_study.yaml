# Badger et al. 2019, Sec. 4.2: the K / gamma0 study of the natural quarter
# circle of width 0.8: "K ranging between 1 and 100, gamma0 between pi/4 and
# pi"; "larger K and gamma0 fold more"; "ruling angles beta vary at most
# 0.02 rad". gamma0 = pi itself is outside the model's range (0, pi): the
# grid stops at 0.95 pi. Run with
#   foldopt sweep configs/paper/sec42_K_gamma0_study.yaml
name: sec42_K_gamma0_study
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
sweep:
  grid:
    material.K: [1, 5, 10, 25, 50, 100]
    material.gamma0: [pi/4, 3*pi/8, pi/2, 5*pi/8, 3*pi/4, 7*pi/8, 0.95*pi]
  out: runs/paper/sec42_K_gamma0_study
