"""Legendre series for ``tau(s)`` and ``gamma(s)`` and Gauss-Legendre nodes.

Both fields are Legendre series in ``t = 2 (s - s0) / (s1 - s0) - 1``
[Badger 2019 Sec. 3.3; degree 6 in the paper]. The matrices map
coefficients (lowest degree first) to values and exact ``s``-derivatives.
"""

from __future__ import annotations

import functools
import itertools
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.polynomial import legendre as L


@dataclass(frozen=True)
class LegendreBasis:
    """Legendre polynomials ``P_0 .. P_degree`` on ``[s0, s1]``."""

    s0: float
    s1: float
    degree: int

    @property
    def size(self) -> int:
        return self.degree + 1

    def t(self, s: np.ndarray) -> np.ndarray:
        return 2.0 * (np.asarray(s, dtype=float) - self.s0) / (self.s1 - self.s0) - 1.0

    def matrices(self, s: np.ndarray, *, derivatives: int = 2) -> list[np.ndarray]:
        """``[V, V', V'', ...]``: values and ``s``-derivatives, each ``(len(s), size)``.

        ``V @ c`` is the series with coefficients ``c`` at ``s``; ``V' @ c``
        its exact derivative in ``s`` (``V`` times the differentiation matrix).
        """
        V = self.vander(np.atleast_1d(s))
        return [V] + [V @ D for D in self._scaled_derivatives(derivatives)]

    def vander(self, s: np.ndarray) -> np.ndarray:
        """``V``, ``(len(s), size)``: ``P_j(t(s))`` by the three-term recurrence.

        ``numpy.polynomial.legendre.legvander`` (to round-off) with a
        fraction of its call overhead (this runs several times per energy
        evaluation): ``P_j = ((2j - 1) t P_(j-1) - (j - 1) P_(j-2)) / j``.
        """
        t = 2.0 * (np.asarray(s, dtype=float) - self.s0) / (self.s1 - self.s0) - 1.0
        V = np.empty((self.size, t.size))
        V[0] = 1.0
        if self.size > 1:
            V[1] = t
        if self.size > 2:
            at = np.multiply.outer(self._odd, t)  # (2j - 1) t, row j
            for j in range(2, self.size):
                np.multiply(at[j], V[j - 1], out=V[j])
                V[j] -= (j - 1) * V[j - 2]
                V[j] /= j
        return V.T

    @cached_property
    def _odd(self) -> np.ndarray:
        return 2.0 * np.arange(self.size) - 1.0

    def local_coefficients(self, tau_coeffs: np.ndarray, gamma_coeffs: np.ndarray) -> np.ndarray:
        """``(size, 5)``: ``V @`` it gives ``tau, tau', gamma, gamma', gamma''`` at once."""
        D1, D2 = self._scaled_derivatives(2)
        return np.array([tau_coeffs, D1 @ tau_coeffs, gamma_coeffs, D1 @ gamma_coeffs,
                         D2 @ gamma_coeffs]).T

    @functools.cache  # noqa: B019 - a handful of (basis, order) pairs per process
    def _scaled_derivatives(self, derivatives: int) -> tuple[np.ndarray, ...]:
        """``D^k (2 / (s1 - s0))^k`` for ``k = 1 .. derivatives``."""
        scale = 2.0 / (self.s1 - self.s0)
        out = []
        D = np.eye(self.size)
        for k in range(1, derivatives + 1):
            D = self._derivative_matrix @ D
            out.append(D * scale**k)
        return tuple(out)

    @cached_property
    def _derivative_matrix(self) -> np.ndarray:
        """``D`` with ``legder(c) == (D @ c)[:-1]`` (coefficient space, in ``t``)."""
        D = np.zeros((self.size, self.size))
        for j in range(1, self.size):
            D[: j, j] = L.legder(np.eye(self.size)[j])[:j]
        return D

    def evaluate(self, coeffs: np.ndarray, s: np.ndarray, *, derivative: int = 0) -> np.ndarray:
        """The series with ``coeffs`` (or its ``derivative``-th s-derivative) at ``s``."""
        c = np.asarray(coeffs, dtype=float)
        if derivative:
            c = L.legder(c, derivative) * (2.0 / (self.s1 - self.s0)) ** derivative
        return L.legval(self.t(s), c)


@functools.lru_cache(maxsize=64)
def _leggauss(nodes: int) -> tuple[np.ndarray, np.ndarray]:
    x, w = L.leggauss(nodes)
    x.flags.writeable = False
    w.flags.writeable = False
    return x, w


def gauss_legendre(s0: float, s1: float, nodes: int) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Legendre nodes and weights on ``[s0, s1]``."""
    x, w = _leggauss(nodes)
    half = 0.5 * (s1 - s0)
    return s0 + half * (x + 1.0), half * w


def composite_gauss(
    s0: float, s1: float, breaks: np.ndarray, nodes: int
) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Legendre on the panels of ``[s0, s1]`` split at ``breaks``.

    Each panel gets a share of ``nodes`` proportional to its length, at least
    8: spectrally accurate for an integrand that is smooth on each panel but
    has kinks at ``breaks``. (Panels of one rule each: :func:`panel_gauss`.)
    """
    inner = np.asarray(breaks, dtype=float)
    inner = np.unique(inner[(inner > s0) & (inner < s1)])
    edges = np.concatenate([[s0], inner, [s1]])
    s_all, w_all = [], []
    for a, b in itertools.pairwise(edges):
        n = max(8, round(nodes * (b - a) / (s1 - s0)))
        s, w = gauss_legendre(a, b, n)
        s_all.append(s)
        w_all.append(w)
    return np.concatenate(s_all), np.concatenate(w_all)


def panel_gauss(lower: np.ndarray, upper: np.ndarray,
                rule: tuple[np.ndarray, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """The Gauss-Legendre ``rule`` (nodes, weights on ``[-1, 1]``) on each panel
    ``[lower[i], upper[i]]``, in one vectorized map; panels in order."""
    x, w = rule
    a, half = lower[:, None], 0.5 * (upper - lower)[:, None]
    return (a + half * (x + 1.0)).ravel(), (half * w).ravel()
