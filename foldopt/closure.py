"""Closure of a folded closed crease: six equality constraints and their exact Jacobian.

The folded crease has curvature ``kappa = kappa_g / cos(gamma / 2)`` and
torsion ``tau``; its Frenet frame ``F = [T n b]`` (columns) follows
``F' = F [Omega]_x`` with the body angular velocity ``Omega = (tau, 0, kappa)``
(Frenet-Serret, ``docs/geometry.md``). A closed crease must come back to
itself after one loop (``docs/closed-creases.md``, Dias et al. PRL 2012):

- rotation: ``P = F(0)^T F(L) = I`` -- three conditions, the residual
  ``rho = vee((P - P^T) / 2)`` (the rotation vector of ``P`` to first order);
- position: ``X(L) - X(0) = int_0^L T ds = 0`` -- three conditions, the
  residual ``p = F(0)^T int T ds / L`` (relative to the length).

The frame is integrated by the fourth-order Magnus method of :mod:`foldopt.frenet`
on ``steps`` equal steps (global error ``O(h^4)``), and ``int T ds``
by the trapezoid rule (spectral once the crease closes: ``T`` is then
periodic). The Jacobian is the exact derivative of *this discrete* map: with
``J_l`` the left Jacobian of the rotation exponential, a change of the step
vectors moves the end frame by the spatial rotation
``eta = sum_k Q_k J_l(w_k) dw_k`` (``Q_k = E_0 .. E_{k-1}``), so
``d rho = 1/2 (tr P I - P) eta``, and each ``T_j`` by ``eta_j x T_j`` with
``eta_j`` the partial sum up to ``j``, so
``d int T = sum_k a_k x S_k``, ``a_k = Q_k J_l(w_k) dw_k``,
``S_k = sum_{j > k} w_j T_j``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import null_space

from foldopt.basis import Basis
from foldopt.crease import FlatCrease
from foldopt.frenet import (
    GAUSS,
    exp_and_jacobian,
    omega,
    prefix_products,
    step_jacobian,
    step_vectors,
)


@dataclass(frozen=True)
class ClosureResidual:
    """Residuals ``(rho, p)`` (6,) and, when asked, their Jacobian ``(6, 2 size)`` by
    ``concatenate([tau_coeffs, gamma_coeffs])``."""

    residual: np.ndarray
    jacobian: np.ndarray | None
    #: ``cos`` of the angle of ``P`` (``(trace P - 1) / 2``): ``rho`` is ``sin`` of that
    #: angle times its axis, so ``rho = 0`` at a turn by ``pi`` as well as at ``P = I``
    cos_angle: float = 1.0

    @property
    def rotation(self) -> float:
        """The angle by which the frame misses itself after one loop (``atan2(|rho|,
        cos)``: ``pi`` for a frame that comes back turned over, where ``rho = 0`` too)."""
        return float(np.arctan2(np.linalg.norm(self.residual[:3]), self.cos_angle))

    @property
    def turned(self) -> bool:
        """The frame comes back turned by more than a right angle: ``rho`` near 0 does
        not mean closed there (a false closure; its Jacobian is rank-deficient)."""
        return self.cos_angle <= 0.0

    @property
    def position(self) -> float:
        """``|X(L) - X(0)| / L``."""
        return float(np.linalg.norm(self.residual[3:]))


class Closure:
    """The closure residuals of the folded ``crease`` for fields in ``basis``.

    Parameters
    ----------
    crease : a closed :class:`~foldopt.crease.FlatCrease`.
    basis : the basis of ``tau`` and ``gamma``.
    steps : Magnus steps around the loop (error ``~ (L / steps)^4``).
    """

    def __init__(self, crease: FlatCrease, basis: Basis, *, steps: int = 1024) -> None:
        self.crease, self.basis, self.steps = crease, basis, int(steps)
        L = crease.length
        self.h = L / self.steps
        left = crease.s0 + self.h * np.arange(self.steps)
        #: the two Gauss points of every step, (steps, 2)
        self.s_gauss = left[:, None] + self.h * GAUSS[None, :]
        flat = self.s_gauss.ravel()
        self.kappa_g = np.broadcast_to(crease.kappa_g(flat), flat.shape).astype(float)
        self.V = basis.vander(flat)
        #: trapezoid weights of the step end points (steps + 1)
        self.weights = np.full(self.steps + 1, self.h)
        self.weights[[0, -1]] = 0.5 * self.h

    def __call__(self, tau_coeffs: np.ndarray, gamma_coeffs: np.ndarray, *,
                 jacobian: bool = False) -> ClosureResidual:
        n, h = self.steps, self.h
        tau = self.V @ tau_coeffs
        half = 0.5 * (self.V @ gamma_coeffs)
        cos_half = np.cos(half)
        kappa = self.kappa_g / cos_half
        Omega = omega(tau, kappa)
        O1, O2 = Omega[0::2], Omega[1::2]
        w = step_vectors(h, O1, O2)
        E, J = exp_and_jacobian(w)
        Q = prefix_products(E)
        P = Q[-1]
        T = Q[:, :, 0]  # T_k in the frame of s0
        integral = self.weights @ T
        rho = 0.5 * np.array([P[2, 1] - P[1, 2], P[0, 2] - P[2, 0], P[1, 0] - P[0, 1]])
        residual = np.concatenate([rho, integral / self.crease.length])
        cos_angle = 0.5 * (float(np.trace(P)) - 1.0)
        if not jacobian:
            return ClosureResidual(residual, None, cos_angle)
        # d w_k by (tau, kappa) at the two Gauss points, (steps, 3, 4)
        size = self.basis.size
        dw = step_jacobian(h, O1, O2)
        # a_k = Q_k J_l(w_k) dw_k, then by the coefficients through (tau, kappa) at the
        # Gauss points: kappa = kappa_g / cos(gamma / 2)
        a = (Q[:-1] @ J) @ dw  # (steps, 3, 4)
        Vg = self.V.reshape(n, 2, size)
        d_kappa = (self.kappa_g * np.sin(half) / (2.0 * cos_half**2)).reshape(n, 2, 1)
        A = np.concatenate([a[:, :, 0::2] @ Vg, a[:, :, 1::2] @ (d_kappa * Vg)], axis=2)
        eta = A.sum(axis=0)  # (3, 2 size)
        d_rho = 0.5 * (np.trace(P) * np.eye(3) - P) @ eta
        # S_k = sum_{j > k} w_j T_j (the T after step k); d int T = sum_k a_k x S_k
        wT = self.weights[:, None] * T
        S = np.cumsum(wT[::-1], axis=0)[::-1][1:, :, None]  # (steps, 3, 1)
        d_int = np.stack([(A[:, 1] * S[:, 2] - A[:, 2] * S[:, 1]).sum(axis=0),
                          (A[:, 2] * S[:, 0] - A[:, 0] * S[:, 2]).sum(axis=0),
                          (A[:, 0] * S[:, 1] - A[:, 1] * S[:, 0]).sum(axis=0)])
        return ClosureResidual(residual, np.concatenate([d_rho, d_int / self.crease.length]),
                               cos_angle)


class NoClosedFoldError(ValueError):
    """No closed fold was found from the start (closed creases)."""


def _newton(closure: Closure, tau: np.ndarray, gamma: np.ndarray, *, fixed: np.ndarray,
            zero_rows: np.ndarray | None = None, iters: int = 30, tol: float = 1e-13
            ) -> np.ndarray | None:
    """Gauss-Newton (minimum-norm steps) on the closure residual over the ``tau``
    coefficients not in ``fixed``, the steps kept in the null space of ``zero_rows``
    (rows ``C`` on the ``tau`` coefficients: ``C tau`` stays what it is); ``None`` if
    it does not converge, or converges to a frame turned over (``rho = 0`` at a turn by
    ``pi``: not closed, :attr:`ClosureResidual.turned`)."""
    free = np.setdiff1d(np.arange(tau.size), fixed)
    N = None
    if zero_rows is not None and zero_rows.size:
        N = null_space(zero_rows[:, free])  # (free, k): the directions C leaves alone
    for _ in range(iters):
        r = closure(tau, gamma, jacobian=True)
        if not np.all(np.isfinite(r.residual)):
            return None
        if np.abs(r.residual).max() < tol:
            return None if r.turned else tau
        J = r.jacobian[:, free]
        if N is None:
            step = np.linalg.lstsq(J, -r.residual, rcond=None)[0]
        else:
            step = N @ np.linalg.lstsq(J @ N, -r.residual, rcond=None)[0]
        tau = tau.copy()
        tau[free] += step
    return None


def harmonic_phase(crease: FlatCrease, n: int, *, points: int = 256) -> float:
    """The phase ``phi`` of the ``n``-th harmonic of a closed crease's ``kappa_g``,
    ``a cos(n w u) + b sin(n w u) = R cos(n w u - phi)`` (``u = s - s0``,
    ``w = 2 pi / L``, by the trapezoid rule on ``points`` equal steps, spectral for a
    periodic ``kappa_g``); 0 where the harmonic is absent (``R <= 1e-9`` of the mean
    ``|kappa_g|``: a circle)."""
    s = np.linspace(crease.s0, crease.s1, points, endpoint=False)
    kappa_g = np.broadcast_to(crease.kappa_g(s), s.shape)
    angle = n * 2.0 * np.pi * (s - crease.s0) / crease.length
    a, b = float(np.mean(kappa_g * np.cos(angle))), float(np.mean(kappa_g * np.sin(angle)))
    if np.hypot(a, b) <= 1e-9 * float(np.mean(np.abs(kappa_g))):
        return 0.0
    return float(np.arctan2(b, a))


def closed_start(closure: Closure, gamma_coeffs: np.ndarray, *, lobes: int = 2,
                 gauge: np.ndarray | None = None, continuation: tuple[int, ...] = (1, 4, 16, 64),
                 inflections: np.ndarray | None = None) -> np.ndarray:
    """Torsion coefficients that close the fold with the given ``gamma`` (a Fourier basis).

    A folded circle cannot stay planar (``docs/closed-creases.md``); near the flat
    circle its closed folds are the ``n``-lobed ones, ``tau ~ A cos(n w s)``
    with, for ``z = eps cos(n phi)`` on a cylinder, ``tau = eps n (n^2 - 1) sin(n phi)``
    and total curvature ``2 pi (1 + eps^2 n^2 (n^2 - 1) / 4)``, which must be
    ``2 pi / cos(gamma / 2) ~ 2 pi (1 + gamma^2 / 8)``: so
    ``A = gamma sqrt((n^2 - 1) / 2)`` (``lobes`` = ``n``). On a crease that is not a
    circle the lobes sit where ``kappa_g``'s own ``n``-th harmonic peaks,
    ``tau ~ A cos(n w s - phi)`` (:func:`harmonic_phase`; with no ``gauge``), so that
    the start, like the fold, does not depend on where ``s = 0`` sits on the crease
    (where the crease has that harmonic; the guess along the turning angle below is
    still placed from ``s0``).
    From that guess, Gauss-Newton on the six closure residuals over the torsion coefficients
    (``gauge``: indices held at their value), continued in ``gamma`` from 0 in
    ``1, 4, 16, 64`` steps until one converges to a frame that comes back to itself
    (not turned over: :attr:`ClosureResidual.turned`; from ``gamma ~ 3 pi / 4`` on, the
    coarse continuations of a circle land on such false closures).

    A crease with ``inflections`` (zeros of ``kappa_g``) needs ``tau = 0`` at each
    (``docs/geometry.md``, inflections: otherwise its rulings turn into the crease
    there, ``cot beta = tau / kappa_n``, and the bending energy is infinite; the
    optimizer imposes it as an equality constraint). There the guess follows the
    turning angle ``theta(s)`` of the flat crease instead of its arc length,
    ``tau ~ A (kappa_g / kbar) cos(n theta)`` (``kbar = 2 pi / L``; the circle's
    guess again), fitted to the basis, which vanishes at the inflections and tilts
    the rulings there the least; it is projected onto ``tau(s_i) = 0`` (least
    change of the coefficients not held) and the Newton steps keep it.

    Raises
    ------
    NoClosedFoldError
        When no continuation closes the fold.
    """
    basis = closure.basis
    if getattr(basis, "modes", 0) < lobes:
        raise NoClosedFoldError(
            f"fold.lobes = {lobes} needs a basis of at least {lobes} Fourier modes "
            f"(basis.degree), got {getattr(basis, 'modes', 0)}")
    fixed = np.array([] if gauge is None else gauge, dtype=int)
    gamma_coeffs = np.asarray(gamma_coeffs, dtype=float)
    mean = float(gamma_coeffs[0])
    rows = shape = None
    free = np.setdiff1d(np.arange(basis.size), fixed)
    if inflections is not None and np.size(inflections):
        rows = basis.vander(np.asarray(inflections, dtype=float))
        crease = closure.crease
        s = np.linspace(crease.s0, crease.s1, 8 * basis.size, endpoint=False)
        turn = crease.theta(s) - crease.theta(np.array([crease.s0]))[0]
        kappa_g = np.broadcast_to(crease.kappa_g(s), s.shape)
        shape = np.linalg.lstsq(basis.vander(s), kappa_g * crease.length / (2.0 * np.pi)
                                * np.cos(lobes * turn), rcond=None)[0]
    # the lobes where the crease's own lobes-th harmonic of kappa_g peaks (none on a
    # circle): the same start relative to the crease wherever s = 0 sits on it
    phase = 0.0 if fixed.size else harmonic_phase(closure.crease, lobes)
    for steps in continuation:
        amplitude = mean / steps * np.sqrt((lobes * lobes - 1) / 2.0)
        tau = np.zeros(basis.size)
        tau[2 * lobes - 1] = amplitude * np.cos(phase)
        tau[2 * lobes] = amplitude * np.sin(phase)
        if shape is not None:  # along the turning angle, tau = 0 at the inflections
            tau = amplitude * shape
            tau[fixed] = 0.0
            tau[free] -= np.linalg.lstsq(rows[:, free], rows @ tau, rcond=None)[0]
        for j in range(1, steps + 1):
            if j > 1:
                tau = tau * j / (j - 1)
            tau = _newton(closure, tau, gamma_coeffs * j / steps, fixed=fixed, zero_rows=rows)
            if tau is None:
                break
        if tau is not None:
            return tau
    raise NoClosedFoldError(
        f"no closed fold with {lobes} torsion lobes was found at this fold angle "
        f"(gamma ~ {mean:.4g}): try another fold.lobes (2, 3, 4), a smaller fold.gamma, "
        f"or a larger basis.degree")
