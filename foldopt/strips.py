"""Across a strip: the fields of the next crease from the fold of the one before.

The strip between creases ``A = C_k`` and ``B = C_k+1`` is one developable
surface (``docs/multi-crease.md``, several creases): the right-side rulings of ``A``
run across it and arrive at ``B``. Where a ruling from ``A``'s node ``s_j``
arrives (``u_j`` on ``B``, at distance ``v_j``), the strip fixes ``B``'s fold:

- the ruling meets ``B`` at ``B``'s left ruling angle
  ``beta_L = angle(-e_A) - theta_B(u_j)`` (``e_A`` the flat ruling direction);
- the strip's principal curvature there is ``kappa_p,A(s_j) / Upsilon_A(s_j, v_j)``
  [eqs. 11, 13-14]; by Euler's formula ``B``'s normal curvature in the strip is
  ``kappa_ns = -(kappa_p,A / Upsilon_A) sin^2(beta_L)`` (the minus: ``B``'s left
  side sees the strip from its other face);
- ``B``'s fold angle follows from the angle between the strip and ``B``'s
  osculating plane, ``tan(gamma_B / 2) = kappa_ns / kappa_g,B`` (so
  ``kappa_n,B = kappa_g,B tan(gamma_B / 2) = kappa_ns``), signed: a strip that
  bends the other way folds ``B`` the other way (mountain after valley);
- and ``B``'s left torsion from its ruling angle, ``tau_B + gamma_B' / 2 =
  kappa_ns cot(beta_L)`` [eq. 3].

This is the *propagation* formulation: ``B``'s series are fitted (weighted
least squares, with a smoothness penalty on the high harmonics,
:func:`foldopt.pattern_energy.smoothing_penalty`) to ``gamma_B`` and to
``tau_B = tau_L - gamma_B' / 2`` at the points where ``A``'s rulings arrive;
where none arrive (near the ends of open creases) the series continue smoothly.
Every step is differentiated exactly
(:func:`propagate` returns ``d (B's coefficients) / d (A's coefficients)``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from foldopt.basis import Basis
from foldopt.conventions import EXIT_EDGE
from foldopt.crease import FlatCrease
from foldopt.fields import to_local_inputs
from foldopt.kernel import Rulings
from foldopt.pattern import Link


@dataclass(frozen=True)
class Arrivals:
    """Where ``A``'s right rulings arrive at ``B`` and what they fix there (reached
    rulings only), each value with its derivatives by ``A``'s local inputs at the
    ruling's node, ``(5, n)``."""

    index: np.ndarray       # which of A's right nodes reach B
    u: np.ndarray           # B's arc length where they arrive
    du: np.ndarray
    gamma: np.ndarray       # B's fold angle there
    d_gamma: np.ndarray
    tau_left: np.ndarray    # B's left torsion tau + gamma' / 2 there
    d_tau_left: np.ndarray
    beta_left: np.ndarray   # B's left ruling angle there
    weight: np.ndarray      # A's quadrature weights of the nodes (the fit's weights)


def _local(r: Rulings, d: np.ndarray) -> np.ndarray:
    """Derivatives by the intermediates ``(4, n)`` -> by the local inputs ``(5, n)``."""
    return to_local_inputs(r.crease, r.points.sigma, d)


def arrivals(right: Rulings, weights: np.ndarray, link: Link, b: FlatCrease) -> Arrivals:
    """The quantities the right rulings of ``A`` (``right``: the kernel on ``A``'s right
    nodes, with derivatives) fix at ``B`` (see the module docstring)."""
    ex, sf = right.exits, right.side
    reached = (ex.through == EXIT_EDGE) & np.isfinite(ex.u_edge)
    idx = np.flatnonzero(reached)
    if idx.size == 0:
        empty = np.empty(0)
        return Arrivals(idx, empty, np.empty((5, 0)), empty, np.empty((5, 0)), empty,
                        np.empty((5, 0)), empty, empty)
    sub = right.side.take(idx)
    d = sf.d
    d_beta = _local(right, d.beta)[:, idx]
    d_kappa_p = _local(right, d.kappa_p)[:, idx]
    d_ups = right.d_upsilon[:, idx]
    beta = sub.beta
    kappa_p = sub.kappa_p
    ups = right.upsilon[idx]
    # the flat ruling direction of A's right side: angle phi = theta_A - beta
    phi = right.points.theta[idx] - beta
    d_phi = -d_beta
    # where it arrives on B, in B's arc length
    u_a = ex.u_edge[idx]
    du_a = ex.du_dbeta[idx] * d_beta
    u_b = link(u_a)
    du_b = link.m_prime(u_a) * du_a
    theta_b, _ = b.evaluate(u_b)
    kg_b = np.broadcast_to(b.kappa_g(u_b), u_b.shape).astype(float)
    kgp_b = np.broadcast_to(b.kappa_g_prime(u_b), u_b.shape).astype(float)
    # B's left ruling angle: from B's tangent to -e_A, towards B's left
    beta_l = np.mod(phi + np.pi - theta_b, 2.0 * np.pi)
    d_beta_l = d_phi - kg_b * du_b
    sin_l, cos_l = np.sin(beta_l), np.cos(beta_l)
    # the strip's principal curvature at the arrival, A's kappa_p / Upsilon
    strip = kappa_p / ups
    d_strip = d_kappa_p / ups - strip / ups * d_ups
    # B's normal curvature in the strip, and from it B's fold angle and left torsion
    kns = -strip * sin_l * sin_l
    d_kns = -d_strip * sin_l * sin_l - strip * 2.0 * sin_l * cos_l * d_beta_l
    ratio = kns / kg_b
    d_ratio = d_kns / kg_b - kns * kgp_b / kg_b**2 * du_b
    gamma = 2.0 * np.arctan(ratio)
    d_gamma = 2.0 / (1.0 + ratio * ratio) * d_ratio
    cot = cos_l / sin_l
    tau_left = kns * cot
    d_tau_left = d_kns * cot - kns / (sin_l * sin_l) * d_beta_l
    return Arrivals(idx, u_b, du_b, gamma, d_gamma, tau_left, d_tau_left, beta_l,
                    weights[idx])


@dataclass(frozen=True)
class Propagated:
    """``B``'s coefficients and their derivatives by ``A``'s coefficients: ``jacobian``,
    ``(2 size_B, 2 size_A)``, rows ``concatenate([tau_B, gamma_B])`` by columns
    ``concatenate([tau_A, gamma_A])``."""

    tau: np.ndarray
    gamma: np.ndarray
    jacobian: np.ndarray
    arrivals: Arrivals


class _Fit:
    """Weighted, penalised least squares ``c = argmin sum w (V c - y)^2 + sum P c^2`` at
    moving points (``P = penalty``, per coefficient, constant), for several ``y`` at the
    same points, with the exact derivatives of ``c`` by the coefficients of the fold
    the points come from. The normal equations ``(V^T W V + P) c = V^T W y``,
    differentiated (``P`` does not move)::

        dc = M (dy - dV c) + G dV^T W r,   G = (V^T W V + P)^-1,  M = G V^T W,  r = y - V c

    Point ``k`` moves, and a value measured there changes, with the five local inputs
    at its own node only: ``du`` and ``diagonal``, ``(5, n)``; ``blocks`` ``(5, n,
    cols)`` are those inputs by the coefficients. So ``dV c = diag(V1 c) du`` and ``dy``
    are diagonal in the points, and ``dc`` by the coefficients is::

        M D(diagonal - (V1 c) du) + H D(du),   H = G V1^T diag(w r),
        D(x)[k] = sum_l x[l, k] blocks[l, k]   ((n, cols))

    A value that depends on every point through an earlier fit's coefficients adds ``M
    F @ jacobian_earlier`` (``F`` ``(n, s')``). Nothing larger than ``(n, cols)`` is
    formed.
    """

    def __init__(self, V: np.ndarray, V1: np.ndarray, w: np.ndarray, du: np.ndarray,
                 blocks: np.ndarray, penalty: np.ndarray | None = None) -> None:
        VW = V.T * w
        normal = VW @ V
        if penalty is not None:
            normal = normal + np.diag(penalty)
        self.G = np.linalg.inv(normal)
        self.M = self.G @ VW
        self.V, self.V1, self.w, self.du, self.blocks = V, V1, w, du, blocks
        self.D_u = self.by_coefficients(du)

    def by_coefficients(self, x: np.ndarray) -> np.ndarray:
        """``D_x``: per point, ``x`` ``(5, n)`` (by the local inputs of its node) by the
        coefficients, ``(n, cols)``."""
        return np.einsum("lk,lkc->kc", x, self.blocks)

    def __call__(self, y: np.ndarray, diagonal: np.ndarray,
                 dense: tuple[np.ndarray, np.ndarray] | None = None
                 ) -> tuple[np.ndarray, np.ndarray]:
        """``c`` and its Jacobian ``(s, cols)`` for ``y`` with ``dy = diag(diagonal) + F
        @ d(earlier coefficients)`` (``dense = (F, jacobian_earlier)``, optional)."""
        M = self.M
        c = M @ y
        r = y - self.V @ c
        slope = self.V1 @ c  # d(V c)/du at each point
        # M (diag(diagonal) - dV c) + G dV^T W r: both diagonal in the points
        H = self.G @ (self.V1.T * (self.w * r))
        jacobian = M @ self.by_coefficients(diagonal - slope * self.du) + H @ self.D_u
        if dense is not None:
            F, earlier = dense
            jacobian += (M @ F) @ earlier
        return c, jacobian


class TooFewArrivals(ValueError):
    """Fewer rulings reach the next crease than its series has coefficients."""

    def __init__(self, arrived: int, needed: int) -> None:
        super().__init__(f"only {arrived} rulings reach the next crease; its series has "
                         f"{needed} coefficients")
        self.arrived, self.needed = arrived, needed


def propagate(arr: Arrivals, basis: Basis, blocks: np.ndarray,
              penalty: np.ndarray | None = None) -> Propagated:
    """``B``'s series from the :class:`Arrivals`: ``gamma`` fitted, then
    ``tau = tau_left - gamma' / 2`` fitted at the same points, each with the smoothness
    ``penalty`` per coefficient (:func:`foldopt.pattern_energy.smoothing_penalty`; none:
    plain least squares); exact derivatives by ``A``'s coefficients through ``blocks``,
    ``(5, n_A, 2 size_A)``: ``A``'s local inputs at its right nodes by its coefficients
    (:meth:`~foldopt.basis.Basis.local_jacobian_blocks`)."""
    n = arr.u.size
    if n < basis.size:
        raise TooFewArrivals(n, basis.size)
    V, V1, V2 = basis.matrices(arr.u, derivatives=2)
    # the unreached nodes contribute nothing
    fit = _Fit(V, V1, arr.weight, arr.du, blocks[:, arr.index], penalty)
    # each value by the inputs of the node it comes from: diagonal in the nodes
    c_gamma, d_gamma = fit(arr.gamma, arr.d_gamma)
    gamma_prime = V1 @ c_gamma
    # d gamma'(u_j) = V2_j c du_j + V1_j dc: the first diagonal, the second through dc
    tau = arr.tau_left - 0.5 * gamma_prime
    c_tau, d_tau = fit(tau, arr.d_tau_left - 0.5 * (V2 @ c_gamma) * arr.du,
                       (-0.5 * V1, d_gamma))
    return Propagated(c_tau, c_gamma, np.concatenate([d_tau, d_gamma]), arr)
