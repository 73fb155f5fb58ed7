"""Fold fields along the crease: normal curvature, ruling angles, ``v0``, ``kappa_p``.

Given ``kappa_g`` and the Legendre series of ``tau`` and ``gamma`` (with
their exact derivatives), per side ``sigma`` [Badger 2019 eqs. 3, 7, 13]::

    kappa_n   = kappa_g tan(gamma / 2)
    tau_side  = tau + sigma gamma' / 2
    cot beta  = tau_side / kappa_n,            beta in (0, pi)
    v0        = sin beta / (sigma kappa_g + beta')
    kappa_p   = kappa_n / sin(beta)^2 = (kappa_n^2 + tau_side^2) / kappa_n

(the printed eq. 3 has ``kappa csc(gamma/2)`` and eq. 13 is garbled; these
are the forms that ``det(T, d, d') = 0`` gives, see ``docs/geometry.md``).
Inflections (``kappa_n = 0``) and the flat limit are handled without NaN:
``beta`` comes from ``atan2``, ``1 / v0`` is carried instead of ``v0``, and
``|kappa_n|`` is floored at :data:`KAPPA_N_FLOOR` where it divides.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Smallest ``|kappa_n|`` (and ``sin beta``) used as a divisor.
KAPPA_N_FLOOR = 1e-12


@dataclass(frozen=True)
class CreaseFields:
    """``tau``, ``gamma`` and ``kappa_n`` with their s-derivatives at some nodes."""

    kappa_g: np.ndarray
    kappa_g_prime: np.ndarray
    tau: np.ndarray
    tau_prime: np.ndarray
    gamma: np.ndarray
    gamma_prime: np.ndarray
    gamma_second: np.ndarray
    kappa_n: np.ndarray
    kappa_n_prime: np.ndarray


@dataclass(frozen=True)
class SideFields:
    """Ruling geometry of one side (``sigma = +1`` left, ``-1`` right)."""

    sigma: int
    tau_side: np.ndarray
    beta: np.ndarray
    sin_beta: np.ndarray
    cos_beta: np.ndarray
    beta_prime: np.ndarray
    inv_v0: np.ndarray
    kappa_p: np.ndarray
    kappa_p_sq_sin_beta: np.ndarray

    @property
    def v0(self) -> np.ndarray:
        """Distance to the edge of regression [eq. 7]; +-inf for a cylinder."""
        with np.errstate(divide="ignore"):
            return 1.0 / self.inv_v0


def crease_fields(
    kappa_g: np.ndarray,
    kappa_g_prime: np.ndarray,
    matrices: list[np.ndarray],
    tau_coeffs: np.ndarray,
    gamma_coeffs: np.ndarray,
) -> CreaseFields:
    """Evaluate the crease fields from Legendre coefficients.

    Parameters
    ----------
    kappa_g, kappa_g_prime : arrays
        Geodesic curvature and its s-derivative at the nodes.
    matrices : [V, V', V'']
        From :meth:`foldopt.basis.LegendreBasis.matrices` at the same nodes.
    tau_coeffs, gamma_coeffs : arrays
        Legendre coefficients (lowest degree first).
    """
    V, V1, V2 = matrices[:3]
    tau = V @ tau_coeffs
    tau_prime = V1 @ tau_coeffs
    gamma = V @ gamma_coeffs
    gamma_prime = V1 @ gamma_coeffs
    gamma_second = V2 @ gamma_coeffs
    half = 0.5 * gamma
    tan_half = np.tan(half)
    kappa_n = kappa_g * tan_half
    kappa_n_prime = kappa_g_prime * tan_half + kappa_g * 0.5 * gamma_prime / np.cos(half) ** 2
    return CreaseFields(
        kappa_g, kappa_g_prime, tau, tau_prime, gamma, gamma_prime, gamma_second,
        kappa_n, kappa_n_prime,
    )


def side_fields(crease: CreaseFields, sigma: int) -> SideFields:
    """Ruling angle, ``1 / v0`` and ``kappa_p`` on one side [eqs. 3, 7, 13]."""
    kn = crease.kappa_n
    ts = crease.tau + 0.5 * sigma * crease.gamma_prime
    ts_prime = crease.tau_prime + 0.5 * sigma * crease.gamma_second
    r2 = kn * kn + ts * ts
    degenerate = r2 < 1e-300  # flat and untwisted: take the ruling normal to T
    sign = np.where(kn >= 0.0, 1.0, -1.0)
    abs_kn = np.abs(kn)
    r = np.sqrt(np.where(degenerate, 1.0, r2))
    sin_beta = np.where(degenerate, 1.0, abs_kn / r)
    cos_beta = np.where(degenerate, 0.0, sign * ts / r)
    beta = np.arctan2(sin_beta, cos_beta)
    # d/ds arccot(ts / kn) = (ts kn' - ts' kn) / (kn^2 + ts^2)
    beta_prime = np.where(
        degenerate, 0.0, (ts * crease.kappa_n_prime - ts_prime * kn) / np.where(degenerate, 1.0, r2)
    )
    sin_safe = np.maximum(sin_beta, KAPPA_N_FLOOR)
    inv_v0 = (sigma * crease.kappa_g + beta_prime) / sin_safe
    kn_safe = sign * np.maximum(abs_kn, KAPPA_N_FLOOR)
    kappa_p = np.where(degenerate, 0.0, r2 / kn_safe)
    # kappa_p^2 sin(beta) = (kn^2 + ts^2)^(3/2) / |kn|, finite wherever ts -> 0 with kn
    kp2_sin = np.where(degenerate, 0.0, r2 * r / np.maximum(abs_kn, KAPPA_N_FLOOR))
    return SideFields(sigma, ts, beta, sin_beta, cos_beta, beta_prime, inv_v0, kappa_p, kp2_sin)
