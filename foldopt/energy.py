"""Energies of a fold [Badger 2019 eqs. 19-23].

Bending of one side, with the inner integral over the ruling in closed form
(``kappa_p(s, v) = kappa_p(s) / Upsilon``, ``dA = sin(beta) Upsilon ds dv``)::

    E_B = int kappa_p(s)^2 sin(beta) l(s) ds,   l(s) = int_0^v_exit dv / Upsilon
        = -v0 log(1 - v_exit / v0)                                  [eq. 19]

``e_R(s) = kappa_p^2 sin(beta) l(s)`` is the ruling energy [eq. 23], and
``E_C = K/2 int (cos(gamma/2) - cos(gamma0/2))^2 ds`` the crease [eq. 20].
"""

from __future__ import annotations

import numpy as np

from foldopt.fields import SideFields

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


def ruling_energy(side: SideFields, v_exit: np.ndarray) -> np.ndarray:
    """Bending energy per unit crease length, ``kappa_p^2 sin(beta) l`` [eq. 23]."""
    return side.kappa_p_sq_sin_beta * ruling_length_weight(v_exit, side.inv_v0)


def crease_energy_density(gamma: np.ndarray, *, K: float, gamma0: float) -> np.ndarray:
    """``K/2 (cos(gamma/2) - cos(gamma0/2))^2`` [eq. 20]."""
    return 0.5 * K * (np.cos(0.5 * gamma) - np.cos(0.5 * gamma0)) ** 2
