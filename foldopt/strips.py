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
(:func:`propagate` returns ``d (B's coefficients) / d (A's local inputs)``).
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
    """``B``'s coefficients and their derivatives by ``A``'s local inputs at ``A``'s right
    nodes: ``d_tau``, ``d_gamma`` of shape ``(size, 5, n_A)``."""

    tau: np.ndarray
    gamma: np.ndarray
    d_tau: np.ndarray
    d_gamma: np.ndarray
    arrivals: Arrivals


def _fit(V: np.ndarray, V1: np.ndarray, w: np.ndarray, y: np.ndarray, dy: np.ndarray,
         du: np.ndarray, penalty: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Weighted, penalised least squares ``c = argmin sum w (V c - y)^2 + sum P c^2`` at
    moving points (``P = penalty``, per coefficient, constant), and ``dc``: ``(size, 5,
    n)`` from ``dy`` ``(n, 5, n)`` (value j by input l at node k) and ``du`` ``(5, n)``
    (point k by its own inputs). The normal equations ``(V^T W V + P) c = V^T W y``,
    differentiated (``P`` does not move)::

        dc = G V^T W (dy - dV c) + G dV^T W r,   G = (V^T W V + P)^-1,  r = y - V c
    """
    VW = V.T * w
    normal = VW @ V
    if penalty is not None:
        normal = normal + np.diag(penalty)
    G = np.linalg.inv(normal)
    c = G @ (VW @ y)
    r = y - V @ c
    slope = V1 @ c  # d(V c)/du at each point
    # dy - dV c: only point k moves with its own inputs
    moved = dy.copy()
    n = y.size
    moved[np.arange(n), :, np.arange(n)] -= (slope * du).T
    dc = np.einsum("sj,jlk->slk", G @ VW, moved)
    dc += (G @ (V1.T * (w * r)))[:, None, :] * du[None, :, :]
    return c, dc


class TooFewArrivals(ValueError):
    """Fewer rulings reach the next crease than its series has coefficients."""

    def __init__(self, arrived: int, needed: int) -> None:
        super().__init__(f"only {arrived} rulings reach the next crease; its series has "
                         f"{needed} coefficients")
        self.arrived, self.needed = arrived, needed


def propagate(arr: Arrivals, basis: Basis, n_a: int,
              penalty: np.ndarray | None = None) -> Propagated:
    """``B``'s series from the :class:`Arrivals`: ``gamma`` fitted, then
    ``tau = tau_left - gamma' / 2`` fitted at the same points, each with the smoothness
    ``penalty`` per coefficient (:func:`foldopt.pattern_energy.smoothing_penalty`; none:
    plain least squares); exact derivatives."""
    n = arr.u.size
    if n < basis.size:
        raise TooFewArrivals(n, basis.size)
    V, V1, V2 = basis.matrices(arr.u, derivatives=2)
    # values by the inputs of the node they come from: (n, 5, n), diagonal in the nodes
    eye = np.arange(n)

    def diagonal(d: np.ndarray) -> np.ndarray:
        out = np.zeros((n, 5, n))
        out[eye, :, eye] = d.T
        return out

    c_gamma, dc_gamma = _fit(V, V1, arr.weight, arr.gamma, diagonal(arr.d_gamma), arr.du,
                             penalty)
    gamma_prime = V1 @ c_gamma
    # d gamma'(u_j) = V2_j c du_j + V1_j dc
    d_gamma_prime = np.einsum("js,slk->jlk", V1, dc_gamma)
    d_gamma_prime[eye, :, eye] += ((V2 @ c_gamma) * arr.du).T
    tau = arr.tau_left - 0.5 * gamma_prime
    d_tau = diagonal(arr.d_tau_left) - 0.5 * d_gamma_prime
    c_tau, dc_tau = _fit(V, V1, arr.weight, tau, d_tau, arr.du, penalty)
    # back to all of A's right nodes (the unreached contribute nothing)
    full = np.zeros((basis.size, 5, n_a))
    d_tau_full, d_gamma_full = full.copy(), full
    d_tau_full[:, :, arr.index] = dc_tau
    d_gamma_full[:, :, arr.index] = dc_gamma
    return Propagated(c_tau, c_gamma, d_tau_full, d_gamma_full, arr)
