"""Fast interpolants of smooth functions along the crease.

- :func:`chebyshev_fit`: an adaptive Chebyshev interpolant (spectrally
  accurate; the flat crease is integrated on these).
- :class:`HermiteTable`: a piecewise quintic Hermite interpolant of a few
  *named* components on a uniform grid, built from exact values and first
  and second derivatives and checked against them (:func:`build_table`); any
  number of points costs a fixed handful of numpy calls. The crease, the
  edges and ``kappa_g`` of a sheet are tabulated this way once per solve.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
from numpy.polynomial import chebyshev as C

Function = Callable[[np.ndarray], np.ndarray]

_MAX_DEGREE = 8192


class TableError(ValueError):
    """A function that is not finite where it is fitted."""


def chebyshev_interpolant(func: Function, s0: float, s1: float, degree: int) -> C.Chebyshev:
    """The Chebyshev interpolant of degree ``degree`` at the points of the first kind,
    by a discrete cosine transform (``O(n log n)``; ``Chebyshev.interpolate`` builds an
    ``n x n`` matrix)::

        x_j = cos(pi (j + 1/2) / N),  c_k = (2 / N) sum_j f(x_j) cos(pi k (j + 1/2) / N),

    ``N = degree + 1``, ``c_0`` halved.
    """
    from scipy.fft import dct

    n = degree + 1
    x = np.cos(np.pi * (np.arange(n) + 0.5) / n)
    values = np.broadcast_to(np.asarray(func(0.5 * (s1 - s0) * x + 0.5 * (s1 + s0)),
                                        dtype=float), x.shape)
    coef = dct(values, type=2) / n
    coef[0] *= 0.5
    return C.Chebyshev(coef, domain=[s0, s1])


def chebyshev_fit(func: Function, s0: float, s1: float, *, what: str,
                  max_degree: int | None = None) -> C.Chebyshev | None:
    """Adaptive Chebyshev interpolant of ``func`` on ``[s0, s1]``.

    The degree doubles until the trailing coefficients fall below 1e-13 of
    the largest (interpolation round-off grows like degree * eps, so a
    stricter rule never stops); non-smooth input stops at 8192 (or, with
    ``max_degree``, gives ``None`` past that degree).
    """
    degree = 16
    limit = _MAX_DEGREE if max_degree is None else min(max_degree, _MAX_DEGREE)
    while True:
        # numpy's interpolation (an n x n matrix) while that is cheap; the transform beyond
        series = (C.Chebyshev.interpolate(func, degree, domain=[s0, s1]) if degree <= 512
                  else chebyshev_interpolant(func, s0, s1, degree))
        coef = np.abs(series.coef)
        if not np.all(np.isfinite(coef)):
            raise TableError(f"{what} is not finite on [{s0:g}, {s1:g}]")
        scale = max(coef.max(), 1e-300)
        tail = coef[-max(4, degree // 8) :]
        if tail.max() <= 1e-13 * scale:
            return series.trim(tol=1e-15 * scale)
        if degree >= limit:
            # not resolved: None with max_degree, else the best there is
            return None if max_degree is not None else series.trim(tol=1e-15 * scale)
        degree *= 2


#: Cells of a :class:`HermiteTable` are doubled from this ...
TABLE_MIN_CELLS = 64
#: ... up to this; a function the table cannot follow is evaluated exactly instead.
TABLE_MAX_CELLS = 16384
#: Creases whose Chebyshev series is longer than this (not smooth) get no tables.
TABLE_MAX_SERIES = 1024

#: the derivative error a table may keep when doubling its grid no longer reduces it:
#: the floor set by the accuracy of the second derivatives it interpolates
DERIVATIVE_FLOOR = 1e-10


class HermiteTable:
    """Piecewise quintic Hermite interpolant of a few functions on a uniform grid.

    Built from exact values, first and second derivatives at the grid points;
    evaluating any number of points costs a fixed handful of numpy calls
    (one gather and one batched product), independent of how the functions
    were defined. Each cell holds the power-series coefficients, in the
    local ``t in [0, 1]``, of the values and of the first derivatives (and,
    with ``orders=2``, of the second derivatives).
    """

    def __init__(self, s0: float, s1: float, values: np.ndarray, first: np.ndarray,
                 second: np.ndarray, *, orders: int = 1,
                 names: Sequence[str] | None = None) -> None:
        cells = values.shape[0] - 1
        h = (s1 - s0) / cells
        p0, p1 = values[:-1], values[1:]
        d0, d1 = h * first[:-1], h * first[1:]
        q0, q1 = h * h * second[:-1], h * h * second[1:]
        dp = p1 - p0
        c = np.stack([
            p0, d0, 0.5 * q0,
            10.0 * dp - 6.0 * d0 - 4.0 * d1 - 0.5 * (3.0 * q0 - q1),
            -15.0 * dp + 8.0 * d0 + 7.0 * d1 + 0.5 * (3.0 * q0 - 2.0 * q1),
            6.0 * dp - 3.0 * d0 - 3.0 * d1 - 0.5 * (q0 - q1),
        ], axis=-1)  # (cells, ncomp, 6)
        blocks = [c]
        for _ in range(orders):
            dc = np.zeros_like(c)
            dc[..., :5] = blocks[-1][..., 1:] * (np.arange(1, 6) / h)
            blocks.append(dc)
        self.s0, self.s1, self.cells = float(s0), float(s1), cells
        self.inv_h = 1.0 / h
        self.width = values.shape[1]
        #: the components' names, in column order (``component i`` by default)
        self.names = tuple(names) if names is not None else tuple(
            f"component {i}" for i in range(self.width))
        if len(self.names) != self.width:
            raise ValueError(f"{len(self.names)} names for {self.width} components")
        #: (cells, 6 powers, (orders + 1) ncomp): coefficients of ``t**0 .. t**5`` of the
        #: values, then of the derivatives
        self.coef = np.ascontiguousarray(np.concatenate(blocks, axis=1).transpose(0, 2, 1))
        self._flat = self.coef

    def __call__(self, u: np.ndarray, rows: np.ndarray | None = None) -> np.ndarray:
        """Values then derivatives of every component at ``u``: ``(len(u), 2 ncomp)``
        (``3 ncomp`` for a table built with ``orders=2``: second derivatives last).

        ``rows`` (optional) selects one of several stacked tables per point
        (a table built with a leading axis, see :meth:`stacked`).
        """
        x = (u - self.s0) * self.inv_h
        i = x.astype(np.intp)
        np.minimum(i, self.cells - 1, out=i)
        np.maximum(i, 0, out=i)
        t = x - i
        powers = np.empty((6, t.size))  # t**0 .. t**5, by products (cheaper than power)
        powers[0] = 1.0
        powers[1] = t
        np.multiply(t, t, out=powers[2])
        np.multiply(powers[2], t, out=powers[3])
        np.multiply(powers[2], powers[2], out=powers[4])
        np.multiply(powers[4], t, out=powers[5])
        if rows is not None:  # one flat gather (faster than indexing two axes)
            i = i + rows * self.cells
        coef = self._flat.take(i, axis=0)  # (n, 6, ncomp)
        return np.matmul(powers.T[:, None, :], coef)[:, 0]

    def at(self, u: float, column: int) -> float:
        """One ``column`` of :meth:`__call__` at one finite point ``u``, on Python floats
        (a Newton step: at one point numpy's calls cost ten times the arithmetic);
        a table of one set of functions (not :meth:`stacked`). The same cell and powers;
        the six products summed in order."""
        x = (u - self.s0) * self.inv_h
        i = min(max(int(x), 0), self.cells - 1)
        t = x - i
        t2 = t * t
        t4 = t2 * t2
        c = self.coef[i, :, column].tolist()
        return c[0] + c[1] * t + c[2] * t2 + c[3] * (t2 * t) + c[4] * t4 + c[5] * (t4 * t)

    def column(self, name: str, order: int = 0) -> int:
        """The column of component ``name``'s ``order``-th derivative in what a call returns."""
        return order * self.width + self.names.index(name)

    def select(self, names: Sequence[str]) -> HermiteTable:
        """The table of the components ``names`` only (all orders kept)."""
        orders = self.coef.shape[-1] // self.width
        columns = [self.column(name, order) for order in range(orders) for name in names]
        out = object.__new__(HermiteTable)
        out.__dict__.update(self.__dict__)
        out.width = len(names)
        out.names = tuple(names)
        out.coef = np.ascontiguousarray(self.coef[..., columns])
        out._flat = out.coef.reshape(-1, *out.coef.shape[-2:])
        return out

    @classmethod
    def stacked(cls, tables: list[HermiteTable]) -> HermiteTable:
        """Tables on the same grid, selected per point by ``rows``."""
        out = object.__new__(cls)
        out.__dict__.update(tables[0].__dict__)
        out.coef = np.ascontiguousarray(np.stack([t.coef for t in tables]))
        out._flat = out.coef.reshape(-1, *out.coef.shape[-2:])
        return out


def build_table(
    s0: float,
    s1: float,
    exact: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray]],
    *,
    rtol: float = 2e-14,
    rtol_derivative: float = 1e-12,
    min_cells: int = TABLE_MIN_CELLS,
    orders: int = 1,
    names: Sequence[str] | None = None,
) -> HermiteTable | None:
    """A :class:`HermiteTable` of ``exact`` accurate to ``rtol`` (values) everywhere.

    ``exact(s)`` returns values, first and second derivatives, each
    ``(len(s), ncomp)``. The grid is doubled until the table agrees with
    ``exact`` at the quarter and mid points of every cell to ``rtol`` times
    the component's scale (derivatives to ``rtol_derivative``, or to
    :data:`DERIVATIVE_FLOOR` once doubling the grid stops reducing their error or
    the grid is the largest);
    ``None`` if
    that takes more than :data:`TABLE_MAX_CELLS` cells (a function that is
    not smooth enough: callers then evaluate it exactly).
    """
    cells = min_cells
    previous = np.inf  # the last grid's worst derivative error, relative
    while cells <= TABLE_MAX_CELLS:
        grid = np.linspace(s0, s1, cells + 1)
        values, first, second = exact(grid)
        if not (np.all(np.isfinite(values)) and np.all(np.isfinite(first))
                and np.all(np.isfinite(second))):
            return None
        table = HermiteTable(s0, s1, values, first, second, orders=orders, names=names)
        check = (grid[:-1, None] + (grid[1] - grid[0]) * np.array([0.25, 0.5, 0.75])).ravel()
        v_exact, d_exact, _ = exact(check)
        got = table(check)
        n = values.shape[1]
        scale = np.maximum(1.0, np.abs(values).max(axis=0))
        d_scale = np.maximum(1.0, np.abs(first).max(axis=0))
        d_error = float(np.max(np.abs(got[:, n:2 * n] - d_exact) / d_scale))
        if np.all(np.abs(got[:, :n] - v_exact) <= rtol * scale):
            if d_error <= rtol_derivative:
                return table
            if d_error <= DERIVATIVE_FLOOR and (d_error > 0.5 * previous
                                                or 2 * cells > TABLE_MAX_CELLS):
                # the derivative has reached the floor its own second derivative sets
                # (a drawn crease's kappa_g' to ~1e-9), or the last grid there is holds
                # it within that floor: halving the cells no longer helps
                return table
        previous = d_error
        cells *= 2
    return None
