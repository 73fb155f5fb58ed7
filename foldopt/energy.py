"""Energies of a fold [Badger 2019 eqs. 19-23].

Bending of one side, with the inner integral over the ruling in closed form
(``kappa_p(s, v) = kappa_p(s) / Upsilon``, ``dA = sin(beta) Upsilon ds dv``)::

    E_B = int kappa_p(s)^2 sin(beta) l(s) ds,   l(s) = int_0^v_exit dv / Upsilon
        = -v0 log(1 - v_exit / v0)                                  [eq. 19]

``e_R(s) = kappa_p^2 sin(beta) l(s)`` is the ruling energy [eq. 23], and
``E_C = K/2 int (cos(gamma/2) - cos(gamma0/2))^2 ds`` the crease [eq. 20].
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from foldopt.basis import LegendreBasis, composite_gauss
from foldopt.crease import SIGMA, Sheet
from foldopt.domain import Exits, corner_breakpoints, ruling_exits
from foldopt.fields import (
    CreaseFields,
    SideFields,
    crease_fields,
    side_field_derivatives,
    side_fields,
)

#: ``1 - v_exit / v0`` below which ``l`` is continued by its quadratic Taylor
#: polynomial, so that infeasible trial points give large finite energies.
UPSILON_FLOOR = 1e-6


def upsilon_exit(side: SideFields, v_exit: np.ndarray) -> np.ndarray:
    """Normalized coordinate at the exit point, ``1 - v_exit / v0`` [eq. 11]."""
    return 1.0 - v_exit * side.inv_v0


def ruling_length_weight(v_exit: np.ndarray, inv_v0: np.ndarray) -> np.ndarray:
    """``l = int_0^v_exit dv / (1 - v / v0) = -v0 log(1 - v_exit / v0)``.

    Evaluated as ``v_exit * g(x)``, ``x = v_exit / v0``, ``g = -log1p(-x) / x``,
    which tends to ``v_exit`` for a cylinder (``|v0| -> inf``); beyond the edge
    of regression (``x -> 1``) it is continued smoothly and stays finite.
    """
    x = v_exit * inv_v0
    xc = 1.0 - UPSILON_FLOOR
    small = np.abs(x) < 1e-6
    xs = np.where(small | (x >= xc), 0.5, x)
    g = np.where(small, 1.0 + x / 2.0 + x * x / 3.0, -np.log1p(-xs) / xs)
    # h(x) = -log(1 - x) continued past xc by its Taylor polynomial
    dx = x - xc
    h = -np.log1p(-xc) + dx / UPSILON_FLOOR + 0.5 * dx * dx / UPSILON_FLOOR**2
    g = np.where(x >= xc, h / np.where(x == 0, 1.0, x), g)
    return v_exit * g


def ruling_length_weight_derivatives(
    v_exit: np.ndarray, inv_v0: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``l`` and its exact partial derivatives ``dl/dv_exit``, ``dl/d(1/v0)``."""
    x = v_exit * inv_v0
    xc = 1.0 - UPSILON_FLOOR
    small = np.abs(x) < 1e-6
    beyond = x >= xc
    length = ruling_length_weight(v_exit, inv_v0)
    xs = np.where(small | (x == 0), 1.0, x)
    g = np.where(small, 1.0 + x / 2.0 + x * x / 3.0,
                 length / np.where(v_exit == 0, 1.0, v_exit))
    g = np.where(v_exit == 0, 1.0 + x / 2.0, g)
    # g' = (h'(x) - g) / x with h = -log(1 - x) (or its continuation past xc)
    h_prime = np.where(beyond, 1.0 / UPSILON_FLOOR + (x - xc) / UPSILON_FLOOR**2,
                       1.0 / (1.0 - np.where(beyond, 0.0, x)))
    g_prime = np.where(small, 0.5 + 2.0 * x / 3.0, (h_prime - g) / xs)
    return length, g + v_exit * g_prime * inv_v0, v_exit * v_exit * g_prime


def ruling_energy(side: SideFields, v_exit: np.ndarray) -> np.ndarray:
    """Bending energy per unit crease length, ``kappa_p^2 sin(beta) l`` [eq. 23]."""
    return side.kappa_p_sq_sin_beta * ruling_length_weight(v_exit, side.inv_v0)


def crease_energy_density(gamma: np.ndarray, *, K: float, gamma0: float) -> np.ndarray:
    """``K/2 (cos(gamma/2) - cos(gamma0/2))^2`` [eq. 20]."""
    return 0.5 * K * (np.cos(0.5 * gamma) - np.cos(0.5 * gamma0)) ** 2


@dataclass(frozen=True)
class Evaluation:
    """Everything one point of coefficient space gives, at the nodes."""

    tau_coeffs: np.ndarray
    gamma_coeffs: np.ndarray
    crease: CreaseFields
    sides: dict[str, SideFields]
    exits: dict[str, Exits]
    upsilon_exit: dict[str, np.ndarray]
    ruling_energy: dict[str, np.ndarray]
    bending: dict[str, float]
    crease_energy: float
    gradient: np.ndarray | None = None
    upsilon_jacobian: dict[str, np.ndarray] = field(default_factory=dict)

    @property
    def total(self) -> float:
        return self.bending["left"] + self.bending["right"] + self.crease_energy

    @property
    def min_upsilon(self) -> float:
        return float(min(self.upsilon_exit["left"].min(), self.upsilon_exit["right"].min()))


class EnergyModel:
    """The energy of a sheet as a function of the coefficients.

    What does not change between evaluations (flat crease at the nodes,
    basis matrices, quadrature weights) is computed once here.

    Parameters
    ----------
    sheet : Sheet
    degree : int
        Legendre degree of ``tau`` and ``gamma``.
    nodes : int
        Gauss-Legendre nodes along the crease (composite: split at the
        inflections of ``kappa_g``, and, per evaluation, where rulings start
        leaving through an end; see :func:`foldopt.domain.corner_breakpoints`).
    K, gamma0 : float
        Crease stiffness and preset angle [eq. 20].
    crease_energy : bool
        Include ``E_C`` (natural, fixed) or not (uniform).
    """

    def __init__(
        self,
        sheet: Sheet,
        *,
        degree: int,
        nodes: int,
        K: float,
        gamma0: float,
        crease_energy: bool = True,
    ) -> None:
        crease = sheet.crease
        self.sheet = sheet
        self.basis = LegendreBasis(crease.s0, crease.s1, degree)
        self.inflections = crease.inflections()
        self.s, self.weights = composite_gauss(crease.s0, crease.s1, self.inflections, nodes)
        self.matrices = self.basis.matrices(self.s)
        self.panel_size = max(16, (nodes + 1) // 2)
        self.kappa_g = np.broadcast_to(crease.kappa_g(self.s), self.s.shape).astype(float)
        self.kappa_g_prime = np.broadcast_to(crease.kappa_g_prime(self.s), self.s.shape)
        self.theta = crease.theta(self.s)
        self.K = float(K)
        self.gamma0 = float(gamma0)
        self.crease_energy = bool(crease_energy)
        self.evaluations = 0

    def evaluate(self, tau_coeffs: np.ndarray, gamma_coeffs: np.ndarray, *,
                 gradient: bool = False) -> Evaluation:
        """Fields, exits, upsilon and energies at the nodes.

        With ``gradient=True`` the evaluation also carries the exact gradient
        of the total energy and the Jacobian of ``upsilon_exit`` (per side)
        with respect to ``concatenate([tau_coeffs, gamma_coeffs])``.
        """
        self.evaluations += 1
        tau_coeffs = np.asarray(tau_coeffs, dtype=float)
        gamma_coeffs = np.asarray(gamma_coeffs, dtype=float)
        grad = np.zeros(tau_coeffs.size + gamma_coeffs.size) if gradient else None
        ups_jac: dict[str, np.ndarray] = {}
        with np.errstate(all="ignore"):
            cf = crease_fields(self.kappa_g, self.kappa_g_prime, self.matrices,
                               tau_coeffs, gamma_coeffs)
            sides, exits, ups, dens, bend = {}, {}, {}, {}, {}
            for name, sigma in SIGMA.items():
                sf = side_fields(cf, sigma)
                ex = ruling_exits(self.sheet, name, self.s, sf.beta, theta=self.theta)
                sides[name], exits[name] = sf, ex
                ups[name] = upsilon_exit(sf, ex.v_exit)
                dens[name] = ruling_energy(sf, ex.v_exit)
                if gradient:
                    d_rho, d_ups = _local_derivatives(cf, sf, ex)
                    ups_jac[name] = _to_coefficients(d_ups, self.matrices)
                    base = (self.weights, d_rho, self.matrices)
                else:
                    base = None
                bend[name], g = self._bending(name, sf, ex, dens[name], tau_coeffs,
                                              gamma_coeffs, base)
                if gradient:
                    grad += g
            ec = 0.0
            if self.crease_energy:
                ec = float(self.weights @ crease_energy_density(cf.gamma, K=self.K,
                                                                gamma0=self.gamma0))
                if gradient:
                    half = 0.5 * cf.gamma
                    d_gamma = -0.5 * self.K * (np.cos(half) - np.cos(0.5 * self.gamma0)) \
                        * np.sin(half)
                    grad[tau_coeffs.size:] += (self.weights * d_gamma) @ self.matrices[0]
        return Evaluation(tau_coeffs, gamma_coeffs, cf, sides, exits, ups, dens, bend, ec,
                          grad, ups_jac)

    def crease_fields_at(self, s: np.ndarray, tau_coeffs: np.ndarray,
                         gamma_coeffs: np.ndarray,
                         matrices: list[np.ndarray] | None = None) -> CreaseFields:
        """Crease fields at any points (basis matrices built on the fly)."""
        crease = self.sheet.crease
        k = np.broadcast_to(crease.kappa_g(s), s.shape).astype(float)
        kp = np.broadcast_to(crease.kappa_g_prime(s), s.shape).astype(float)
        matrices = self.basis.matrices(s) if matrices is None else matrices
        return crease_fields(k, kp, matrices, tau_coeffs, gamma_coeffs)

    def _bending(self, name: str, sf: SideFields, ex: Exits, density: np.ndarray,
                 tau_coeffs: np.ndarray, gamma_coeffs: np.ndarray,
                 base: tuple | None) -> tuple[float, np.ndarray | None]:
        """E_B of one side [eq. 19] (and its gradient when ``base`` is given),
        split where rulings start leaving by an end.

        The breakpoints move with the coefficients, but at a kink the
        integrand is continuous, so (Leibniz) their motion adds nothing to
        the gradient; at a grazing jump it would, and is neglected.
        """
        sigma = SIGMA[name]

        def beta_at(x: np.ndarray) -> np.ndarray:
            return side_fields(self.crease_fields_at(x, tau_coeffs, gamma_coeffs), sigma).beta

        breaks = corner_breakpoints(self.sheet, name, self.s, ex.through, beta_at)
        if breaks.size == 0:
            if base is None:
                return float(self.weights @ density), None
            w, d_rho, matrices = base
            return float(w @ density), _to_coefficients(d_rho, matrices, w)
        crease = self.sheet.crease
        s, w = composite_gauss(crease.s0, crease.s1, np.concatenate([breaks, self.inflections]),
                               0, per_panel=self.panel_size)
        matrices = self.basis.matrices(s)
        cf_p = self.crease_fields_at(s, tau_coeffs, gamma_coeffs, matrices)
        sf_p = side_fields(cf_p, sigma)
        ex_p = ruling_exits(self.sheet, name, s, sf_p.beta)
        value = float(w @ ruling_energy(sf_p, ex_p.v_exit))
        if base is None:
            return value, None
        d_rho, _ = _local_derivatives(cf_p, sf_p, ex_p)
        return value, _to_coefficients(d_rho, matrices, w)


def _local_derivatives(cf: CreaseFields, sf: SideFields,
                       ex: Exits) -> tuple[np.ndarray, np.ndarray]:
    """d(ruling energy) and d(upsilon_exit) by the five local inputs, ``(5, n)`` each."""
    d = side_field_derivatives(cf, sf)
    length, dl_dv, dl_dq = ruling_length_weight_derivatives(ex.v_exit, sf.inv_v0)
    dv = ex.dv_dbeta * d.beta
    d_rho = (d.kappa_p_sq_sin_beta * length
             + sf.kappa_p_sq_sin_beta * (dl_dv * dv + dl_dq * d.inv_v0))
    d_ups = -(dv * sf.inv_v0 + ex.v_exit * d.inv_v0)
    return d_rho, d_ups


def _to_coefficients(d_local: np.ndarray, matrices: list[np.ndarray],
                     weights: np.ndarray | None = None) -> np.ndarray:
    """Chain rule through the basis: local rows ``(5, n)`` -> coefficients.

    With ``weights``: the gradient of ``sum(w * f)``, shape ``(2 size,)``;
    without: the Jacobian of ``f`` at each node, shape ``(n, 2 size)``.
    """
    V, V1, V2 = matrices[:3]
    if weights is not None:
        d_local = d_local * weights
        tau = d_local[0] @ V + d_local[1] @ V1
        gamma = d_local[2] @ V + d_local[3] @ V1 + d_local[4] @ V2
        return np.concatenate([tau, gamma])
    tau = d_local[0][:, None] * V + d_local[1][:, None] * V1
    gamma = d_local[2][:, None] * V + d_local[3][:, None] * V1 + d_local[4][:, None] * V2
    return np.concatenate([tau, gamma], axis=1)
