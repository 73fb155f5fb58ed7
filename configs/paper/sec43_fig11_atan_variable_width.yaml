# Badger et al. 2019, Sec. 4.3, Fig. 11: kappa_g = 4 atan(s), s in [-1.5, 1.5],
# width varying linearly between 0.1 and 0.7, K = 100, gamma0 = pi/2, natural.
#
# How we read "varies linearly between 0.1 and 0.7": kappa_g is about -3.9 at
# s = -1.5 and +3.9 at s = 1.5 (radius of curvature 0.25 at both ends), so the
# inner side is the right side at s = -1.5 and the left side at s = 1.5. The
# same width on both sides cannot reach 0.7 at either end (the inner edge
# would self-intersect), so each side narrows towards the end where it is the
# inner side: left 0.7 -> 0.1, right 0.1 -> 0.7 (point-symmetric, like the
# crease). sigma kappa_g w stays below 0.64 everywhere.
name: sec43_fig11_atan_variable_width
crease:
  kappa_g: 4*atan(s)
  s: [-1.5, 1.5]
sheet:
  width_left: 0.4 - 0.2*s
  width_right: 0.4 + 0.2*s
material:
  K: 100
  gamma0: pi/2
fold:
  mode: natural
basis:
  degree: 6
