"""The ruling angles that reach the edge of a wider sheet: a constraint of the widening.

On a narrow band a ruling may lean towards the crease so far that, on the band the
widening is heading for (the *target* sheet), it would miss that band's edge and run
back to the crease: exit class ``crease`` in :func:`foldopt.domain.exits`, its length
the chord across the crease's bend, whatever the width. Every later, wider step then
starts past an edge of regression (``docs/closed-creases.md``, ``gamma0 = 3 pi/4``).
For a unit circle's inner band of width ``w``, a ruling at ``beta`` from the tangent
reaches the edge circle of radius ``1 - w`` only if ``cos beta < 1 - w``.

In general the angles are read off the flat target sheet: from each crease point
``f(s)`` of a side, the rays at ``beta`` in ``(0, pi)`` that leave the sheet through
its edge or an end (not back across the crease) form, around the normal
``beta = pi / 2``, an interval ``(beta_lo(s), beta_hi(s))`` whose ends are grazing
rays (tangent to the edge, or through a corner). :func:`reach_window` finds it by a
scan of :func:`~foldopt.domain.exits` and bisection; it depends on the flat geometry
only, not on the fold. :class:`ReachConstraint` then asks, at the model's nodes,

    beta(s) - beta_lo(s) - margin >= 0,   beta_hi(s) - margin - beta(s) >= 0,

with ``beta = arccot(tau_side / kappa_n)`` [Badger 2019 eqs. 3, 13] and its exact
derivative by the coefficients of ``tau`` and ``gamma`` (``d beta = (tau_side
d kappa_n - kappa_n d tau_side) / r^2``, :func:`foldopt.fields.side_fields`).
A ruling inside the window on the target sheet leaves every narrower band
containing the crease by its edge too (the narrower band lies inside the target
one, and the ray meets no crease before the target edge), so its ``v_exit`` varies
continuously while the band widens.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from foldopt.conventions import EXIT_CREASE, SIDES, SIGMAS
from foldopt.crease import Sheet
from foldopt.domain import exits
from foldopt.fields import crease_fields, side_fields, to_local_inputs

#: How far (rad) inside the window the constraint keeps each ruling.
REACH_MARGIN = 0.02
#: Ruling angles scanned in (0, pi) before the bisection.
_SCAN = 181
_BISECTIONS = 30
#: A window end this close to 0 or pi is no constraint.
_OPEN = 1e-6


def _reaches(sheet: Sheet, k: int, s: np.ndarray, beta: np.ndarray) -> np.ndarray:
    """Whether the ruling of side ``k`` at ``(s, beta)`` leaves ``sheet`` by an edge or
    an end (not back across the crease)."""
    theta, start = sheet.crease.evaluate(s)
    side = np.full(s.shape, k, dtype=np.intp)
    with np.errstate(all="ignore"):
        ex = exits(sheet, side, s, beta, theta, start)
    return (ex.through != EXIT_CREASE) & (ex.v_exit > 0)


def reach_window(sheet: Sheet, k: int, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(beta_lo, beta_hi)`` at each ``s`` on side ``k``: the interval of ruling angles
    around ``pi / 2`` whose rulings reach the edge (or an end) of ``sheet`` (module
    docstring). Where the normal itself does not reach it, ``(0, pi)`` (no window)."""
    s = np.asarray(s, dtype=float)
    n = s.size
    grid = np.linspace(0.0, np.pi, _SCAN)[1:-1]
    ok = _reaches(sheet, k, np.repeat(s, grid.size), np.tile(grid, n)).reshape(n, grid.size)
    mid = grid.size // 2  # the normal, pi / 2
    lo, hi = np.zeros(n), np.full(n, np.pi)
    for i in range(n):
        if not ok[i, mid]:
            continue
        below = np.flatnonzero(~ok[i, :mid])
        above = np.flatnonzero(~ok[i, mid:])
        if below.size:
            lo[i] = grid[below[-1]]
        if above.size:
            hi[i] = grid[mid + above[0]]
    # bisection between the last angle that does not reach and the first that does
    for which, bound in ((0, lo), (1, hi)):
        active = bound > _OPEN if which == 0 else bound < np.pi - _OPEN
        if not active.any():
            continue
        bad = bound[active].copy()
        step = np.pi / (_SCAN - 1)
        good = bad + step if which == 0 else bad - step
        si = s[active]
        for _ in range(_BISECTIONS):
            half = 0.5 * (bad + good)
            reach = _reaches(sheet, k, si, half)
            good = np.where(reach, half, good)
            bad = np.where(reach, bad, half)
        bound[active] = good
    return lo, hi


@dataclass(frozen=True)
class ReachConstraint:
    """``beta`` inside the target sheet's window at the nodes ``s`` of a model
    (module docstring): the rows whose window is open on that end are left out.

    ``lo``, ``hi``: per side, ``(n,)``; ``kappa_g``, ``kappa_g_prime`` and
    ``matrices`` (``V, V', V''``) at ``s``.
    """

    s: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    kappa_g: np.ndarray
    kappa_g_prime: np.ndarray
    matrices: tuple[np.ndarray, ...]
    margin: float = REACH_MARGIN

    @classmethod
    def of(cls, target: Sheet, s: np.ndarray, matrices: Sequence[np.ndarray], *,
           margin: float = REACH_MARGIN) -> ReachConstraint:
        """The constraint at the nodes ``s`` (basis ``matrices`` there) from the target
        sheet."""
        s = np.asarray(s, dtype=float)
        windows = [reach_window(target, k, s) for k in range(len(SIDES))]
        crease = target.crease
        kg = np.broadcast_to(crease.kappa_g(s), s.shape).astype(float)
        kgp = np.broadcast_to(crease.kappa_g_prime(s), s.shape).astype(float)
        return cls(s, np.array([w[0] for w in windows]), np.array([w[1] for w in windows]),
                   kg, kgp, tuple(matrices[:3]), margin)

    @property
    def active(self) -> bool:
        """Whether any ruling's angle is bounded at all."""
        return bool(np.any(self.lo > _OPEN) or np.any(self.hi < np.pi - _OPEN))

    def beta(self, tau_coeffs: np.ndarray, gamma_coeffs: np.ndarray, *,
             jacobian: bool = False) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
        """``beta`` per side at the nodes ``(sides, n)`` and, with ``jacobian``, its
        derivative by ``concatenate([tau, gamma])`` coefficients ``(sides, n, c)``."""
        cf = crease_fields(self.kappa_g, self.kappa_g_prime, list(self.matrices),
                           tau_coeffs, gamma_coeffs)
        V, V1, V2 = self.matrices
        betas, jacs = [], []
        for sigma in SIGMAS:
            sf = side_fields(cf, sigma, derivatives=jacobian)
            betas.append(sf.beta)
            if jacobian:
                d = to_local_inputs(cf, sigma, sf.d.beta)  # (5, n) by LOCAL_INPUTS
                jacs.append(np.concatenate([d[0][:, None] * V + d[1][:, None] * V1,
                                            d[2][:, None] * V + d[3][:, None] * V1
                                            + d[4][:, None] * V2], axis=1))
        return (np.array(betas), np.array(jacs)) if jacobian else np.array(betas)

    def _rows(self) -> tuple[np.ndarray, np.ndarray]:
        return self.lo > _OPEN, self.hi < np.pi - _OPEN

    def values(self, tau_coeffs: np.ndarray, gamma_coeffs: np.ndarray) -> np.ndarray:
        """The constraint values, all ``>= 0`` when every ruling is inside its window."""
        b = self.beta(tau_coeffs, gamma_coeffs)
        low, high = self._rows()
        return np.concatenate([(b - self.lo - self.margin)[low],
                               (self.hi - self.margin - b)[high]])

    def jacobian(self, tau_coeffs: np.ndarray, gamma_coeffs: np.ndarray) -> np.ndarray:
        """The derivative of :meth:`values` by ``concatenate([tau, gamma])``."""
        _, J = self.beta(tau_coeffs, gamma_coeffs, jacobian=True)
        low, high = self._rows()
        return np.concatenate([J[low], -J[high]])
