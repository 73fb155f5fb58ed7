"""Legendre series for ``tau(s)`` and ``gamma(s)`` and Gauss-Legendre nodes.

Both fields are Legendre series in ``t = 2 (s - s0) / (s1 - s0) - 1``
[Badger 2019 Sec. 3.3; degree 6 in the paper]. The matrices map
coefficients (lowest degree first) to values and exact ``s``-derivatives.
"""

from __future__ import annotations

from dataclasses import dataclass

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
        its exact derivative in ``s``.
        """
        t = self.t(np.atleast_1d(s))
        scale = 2.0 / (self.s1 - self.s0)
        eye = np.eye(self.size)
        out = []
        for k in range(derivatives + 1):
            columns = [L.legval(t, L.legder(eye[j], k)) if k else L.legval(t, eye[j])
                       for j in range(self.size)]
            out.append(np.stack(columns, axis=-1) * scale**k)
        return out

    def evaluate(self, coeffs: np.ndarray, s: np.ndarray, *, derivative: int = 0) -> np.ndarray:
        """The series with ``coeffs`` (or its ``derivative``-th s-derivative) at ``s``."""
        c = np.asarray(coeffs, dtype=float)
        if derivative:
            c = L.legder(c, derivative) * (2.0 / (self.s1 - self.s0)) ** derivative
        return L.legval(self.t(s), c)


def gauss_legendre(s0: float, s1: float, nodes: int) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Legendre nodes and weights on ``[s0, s1]``."""
    x, w = L.leggauss(nodes)
    half = 0.5 * (s1 - s0)
    return s0 + half * (x + 1.0), half * w
