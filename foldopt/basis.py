"""Series bases for the fold fields ``tau(s)`` and ``gamma(s)``.

A basis is a class with one interface (:class:`Basis`) and interchangeable
implementations, in the manner of Dedalus: everything downstream (the energy,
the optimizer, the result) uses only that interface, so a new basis (for
example a periodic one for closed creases) is one new class.

What a basis must provide:

- ``size``: the number of coefficients of one field;
- ``vander(s)``: the values of the basis functions at ``s``, ``(len(s), size)``;
- ``derivative_matrices(k)``: the coefficient-space maps ``D_1 .. D_k`` with
  ``vander(s) @ D_j @ c`` the exact ``j``-th ``s``-derivative of the series
  ``vander(s) @ c``;
- ``constant(value)``: the coefficients of the constant function;
- ``attrs()``: what identifies it in a result file (``kind`` and parameters),
  so that :func:`basis_from_attrs` rebuilds it.

Everything else (:meth:`Basis.matrices`, :meth:`Basis.local_coefficients`,
:meth:`Basis.evaluate`) is built from those on the base class.

:class:`LegendreBasis` is the paper's choice: Legendre series in
``t = 2 (s - s0) / (s1 - s0) - 1`` [Badger 2019 Sec. 3.3; degree 6 there].
:class:`FourierBasis` is periodic, for closed creases.
"""

from __future__ import annotations

import functools
import math
from abc import ABC, abstractmethod
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np
from numpy.polynomial import legendre as L

#: The local inputs of a crease point, in order: every field of a point is a
#: function of these (and of the flat crease). ``local_coefficients`` maps to them.
LOCAL_INPUTS = ("tau", "tau_prime", "gamma", "gamma_prime", "gamma_second")


class Basis(ABC):
    """A series basis on the crease's parameter range (see the module docstring)."""

    #: the name recorded in result files
    kind: str = ""

    @property
    @abstractmethod
    def size(self) -> int:
        """Number of coefficients of one field."""

    @abstractmethod
    def vander(self, s: np.ndarray) -> np.ndarray:
        """Basis functions at ``s``: ``(len(s), size)``."""

    @abstractmethod
    def derivative_matrices(self, derivatives: int) -> tuple[np.ndarray, ...]:
        """``(D_1, .., D_derivatives)``, each ``(size, size)``: coefficients of the
        ``j``-th ``s``-derivative are ``D_j @ c``."""

    def constant(self, value: float) -> np.ndarray:
        """Coefficients of the constant function ``value`` (both bases put it first:
        ``P_0 = 1``, the Fourier mean)."""
        c = np.zeros(self.size)
        c[0] = value
        return c

    @abstractmethod
    def attrs(self) -> dict[str, Any]:
        """``kind`` and the parameters that rebuild this basis (result files)."""

    # -- built from the above -----------------------------------------------------------

    def matrices(self, s: np.ndarray, *, derivatives: int = 2) -> list[np.ndarray]:
        """``[V, V', V'', ...]``: values and ``s``-derivatives, each ``(len(s), size)``."""
        V = self.vander(np.atleast_1d(np.asarray(s, dtype=float)))
        return [V] + [V @ D for D in self.derivative_matrices(derivatives)]

    def local_coefficients(self, tau_coeffs: np.ndarray, gamma_coeffs: np.ndarray) -> np.ndarray:
        """``(size, 5)``: ``vander(s) @`` it gives the :data:`LOCAL_INPUTS`
        ``tau, tau', gamma, gamma', gamma''`` at ``s`` at once."""
        D1, D2 = self.derivative_matrices(2)
        return np.array([tau_coeffs, D1 @ tau_coeffs, gamma_coeffs, D1 @ gamma_coeffs,
                         D2 @ gamma_coeffs]).T

    def local_gradient(self, d_local: np.ndarray, vander: np.ndarray) -> np.ndarray:
        """The chain rule through the basis: a weighted sum's derivatives by the five
        :data:`LOCAL_INPUTS` at each point (``d_local``, ``(5, n)``, and ``vander`` at
        those points) -> by ``concatenate([tau_coeffs, gamma_coeffs])``:
        ``sum_i d_i V'_i = (d V) D`` for each derivative order."""
        D1, D2 = self.derivative_matrices(2)
        G = d_local @ vander
        return np.concatenate([G[0] + G[1] @ D1, G[2] + G[3] @ D1 + G[4] @ D2])

    def local_jacobian_blocks(self, vander: np.ndarray) -> np.ndarray:
        """``d(local input) / d(tau, gamma coefficients)`` at each point: ``(5, n, 2 size)``
        (for Jacobians of per-point quantities, such as ``upsilon`` at each node)."""
        D1, D2 = self.derivative_matrices(2)
        V1, V2 = vander @ D1, vander @ D2
        Z = np.zeros_like(vander)
        return np.stack([np.hstack(pair) for pair in
                         ((vander, Z), (V1, Z), (Z, vander), (Z, V1), (Z, V2))])

    def evaluate(self, coeffs: np.ndarray, s: np.ndarray, *, derivative: int = 0) -> np.ndarray:
        """The series with ``coeffs`` (or its ``derivative``-th s-derivative) at ``s``."""
        c = np.asarray(coeffs, dtype=float)
        if derivative:
            c = self.derivative_matrices(derivative)[-1] @ c
        s = np.asarray(s, dtype=float)
        return (self.vander(np.atleast_1d(s)) @ c).reshape(s.shape)


@dataclass(frozen=True, eq=True)
class LegendreBasis(Basis):
    """Legendre polynomials ``P_0 .. P_degree`` on ``[s0, s1]`` [Badger 2019 Sec. 3.3]."""

    s0: float
    s1: float
    degree: int
    kind = "legendre"

    @property
    def size(self) -> int:
        return self.degree + 1

    def t(self, s: np.ndarray) -> np.ndarray:
        return 2.0 * (np.asarray(s, dtype=float) - self.s0) / (self.s1 - self.s0) - 1.0

    def vander(self, s: np.ndarray) -> np.ndarray:
        """``V``, ``(len(s), size)``: ``P_j(t(s))`` by the three-term recurrence.

        ``numpy.polynomial.legendre.legvander`` (to round-off) with a
        fraction of its call overhead (this runs several times per energy
        evaluation): ``P_j = ((2j - 1) t P_(j-1) - (j - 1) P_(j-2)) / j``.
        """
        t = 2.0 * (np.asarray(s, dtype=float) - self.s0) / (self.s1 - self.s0) - 1.0
        if t.size == 1:  # one point (a Newton step): the same recurrence on floats
            return np.array([self._point(float(t.flat[0]))])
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

    def _point(self, t: float) -> list[float]:
        """:meth:`vander`'s row at one ``t``, by the same operations in the same order
        (so the same bits) on Python floats: at one point a numpy call costs more than
        the whole series, and the Frenet-Serret integration asks point by point."""
        row = [1.0, t][: self.size]
        for j in range(2, self.size):
            row.append(((2.0 * j - 1.0) * t * row[j - 1] - (j - 1) * row[j - 2]) / j)
        return row

    @cached_property
    def _odd(self) -> np.ndarray:
        return 2.0 * np.arange(self.size) - 1.0

    @functools.cache  # noqa: B019 - a handful of (basis, order) pairs per process
    def derivative_matrices(self, derivatives: int) -> tuple[np.ndarray, ...]:
        """``D^k (2 / (s1 - s0))^k`` for ``k = 1 .. derivatives`` (``D``: ``legder`` as a
        matrix in coefficient space, in ``t``)."""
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

    def attrs(self) -> dict[str, Any]:
        return {"kind": self.kind, "s0": float(self.s0), "s1": float(self.s1),
                "degree": int(self.degree)}


@dataclass(frozen=True, eq=True)
class FourierBasis(Basis):
    """A real Fourier series of period ``s1 - s0``: ``1, cos(k w u), sin(k w u)`` for
    ``k = 1 .. modes``, ``u = s - s0``, ``w = 2 pi / (s1 - s0)``: the fields of a
    closed crease (``docs/closed-creases.md``). Coefficients in that order
    (``a_0, a_1, b_1, a_2, b_2, ...``); ``size = 2 modes + 1``.
    """

    s0: float
    s1: float
    modes: int
    kind = "fourier"

    @property
    def size(self) -> int:
        return 2 * self.modes + 1

    @property
    def omega(self) -> float:
        return 2.0 * np.pi / (self.s1 - self.s0)

    def vander(self, s: np.ndarray) -> np.ndarray:
        """``(len(s), size)``: ``1, cos(w u), sin(w u), cos(2 w u), ...`` (the harmonics
        by the angle-addition recurrence from one ``cos``, ``sin`` pair)."""
        u = self.omega * (np.asarray(s, dtype=float) - self.s0)
        if u.size == 1 and math.isfinite(u.flat[0]):  # one point (a Newton step)
            return np.array([self._point(float(u.flat[0]))])
        V = np.empty((self.size, u.size))
        V[0] = 1.0
        if self.modes:
            c1, s1 = np.cos(u), np.sin(u)
            V[1], V[2] = c1, s1
            for k in range(2, self.modes + 1):
                ck, sk = V[2 * k - 3], V[2 * k - 2]
                V[2 * k - 1] = ck * c1 - sk * s1
                V[2 * k] = sk * c1 + ck * s1
        return V.T

    def _point(self, u: float) -> list[float]:
        """:meth:`vander`'s row at one ``u``: the same recurrence on Python floats, from
        ``math.cos`` and ``math.sin`` (which may differ from numpy's in the last bit on
        some processors; see :meth:`LegendreBasis._point`)."""
        row = [1.0]
        if self.modes:
            c1, s1 = math.cos(u), math.sin(u)
            row += [c1, s1]
            for _ in range(2, self.modes + 1):
                ck, sk = row[-2], row[-1]
                row += [ck * c1 - sk * s1, sk * c1 + ck * s1]
        return row

    @functools.cache  # noqa: B019 - a handful of (basis, order) pairs per process
    def derivative_matrices(self, derivatives: int) -> tuple[np.ndarray, ...]:
        """``D^j``: ``d/ds (a cos + b sin)(k w u) = k w (b cos - a sin)(k w u)``."""
        D = np.zeros((self.size, self.size))
        for k in range(1, self.modes + 1):
            a, b = 2 * k - 1, 2 * k
            D[a, b] = k * self.omega
            D[b, a] = -k * self.omega
        out, M = [], np.eye(self.size)
        for _ in range(derivatives):
            M = D @ M
            out.append(M)
        return tuple(out)

    @property
    def degree(self) -> int:
        """The degree as the spec names it (``basis.degree``): the number of harmonics."""
        return self.modes

    def attrs(self) -> dict[str, Any]:
        return {"kind": self.kind, "s0": float(self.s0), "s1": float(self.s1),
                "modes": int(self.modes)}


#: Basis classes by ``kind`` (result files name their basis by it).
BASES: dict[str, type[Basis]] = {LegendreBasis.kind: LegendreBasis,
                                 FourierBasis.kind: FourierBasis}


def basis_from_attrs(attrs: dict[str, Any]) -> Basis:
    """The basis a result file's ``basis`` attributes describe (see :meth:`Basis.attrs`)."""
    params = dict(attrs)
    kind = str(params.pop("kind"))
    if kind not in BASES:
        raise ValueError(f"unknown basis kind {kind!r}; known: {', '.join(BASES)}")
    return BASES[kind](**params)
