"""The flat crease and the flat sheet around it.

The crease is given by its geodesic curvature ``kappa_g(s)`` on ``[s0, s1]``
(arc length, unit speed). Its tangent angle, position and normal follow by
integration [Badger 2019 Sec. 2.1]::

    theta(s) = theta0 + int kappa_g ds,   f(s) = f0 + int (cos theta, sin theta) ds
    T = (cos theta, sin theta),           N = (-sin theta, cos theta)

Both integrals are done on adaptive Chebyshev interpolants (spectrally
accurate for smooth ``kappa_g``), so any ``s`` is evaluated in O(degree).
The sheet adds a width on each side; its free edge is
``chi(s) = f(s) + sigma w(s) N(s)`` [eq. 15], ``sigma = +1`` left, ``-1`` right.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from numpy.polynomial import chebyshev as C

from foldopt.conventions import SIGMA
from foldopt.tables import (
    TABLE_MAX_SERIES,
    TABLE_MIN_CELLS,
    HermiteTable,
    TableError,
    build_table,
    chebyshev_fit,
)

Function = Callable[[np.ndarray], np.ndarray]

#: Components of :attr:`FlatCrease.table`: the tangent angle and the position.
CREASE_TABLE_COMPONENTS = ("theta", "x", "y")
#: Components of :attr:`Sheet.sheet_table`: the crease, the free edge beside it, ``kappa_g``.
SHEET_TABLE_COMPONENTS = ("theta", "x", "y", "chi_x", "chi_y", "kappa_g")
#: Points of :attr:`Sheet.edge_polyline` (the exit search's edge scan).
EDGE_SCAN_POINTS = 2049


class SheetError(ValueError):
    """A sheet that cannot exist (self-intersecting edge, bad width, ...)."""


#: The longest Chebyshev series of ``kappa_g`` accepted: a smooth curvature that
#: turns the crease by the spec's limit needs far fewer; a kink or a jump never
#: converges, and would make every later step slow.
MAX_CURVATURE_SERIES = 8192


def _not_smooth(kappa_g: Function, s0: float, s1: float, samples: int = 20001) -> str:
    """Where ``kappa_g`` is least smooth (largest second difference on a fine grid), as
    the message of a refusal."""
    s = np.linspace(s0, s1, samples)
    k = np.broadcast_to(np.asarray(kappa_g(s), dtype=float), s.shape)
    i = int(np.argmax(np.abs(np.diff(k, 2)))) + 1
    return (f"crease.kappa_g is not smooth near s = {s[i]:.4g} (a kink or a jump: its "
            f"Chebyshev series does not converge); foldopt needs a smooth curvature: "
            f"round the corner (for example sqrt((s - a)^2 + eps^2) for abs(s - a)), or "
            f"end the crease there")


@dataclass(frozen=True)
class FlatCrease:
    """Flat crease from ``kappa_g`` [Badger 2019 Sec. 2.1].

    Build with :meth:`from_curvature`. ``theta``, ``position``, ``tangent``
    and ``normal`` accept arrays of ``s``.
    """

    s0: float
    s1: float
    kappa_g: Function
    kappa_g_prime: Function
    theta_series: C.Chebyshev
    x_series: C.Chebyshev
    y_series: C.Chebyshev
    #: a closed crease: ``s`` is periodic with period ``s1 - s0`` (no ends)
    closed: bool = False
    stacked: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        # theta, x, y as one coefficient matrix: one Clenshaw sweep for all three
        series = (self.theta_series, self.x_series, self.y_series)
        n = max(len(p.coef) for p in series)
        stacked = np.zeros((n, 3))
        for j, p in enumerate(series):
            stacked[: len(p.coef), j] = p.coef
        object.__setattr__(self, "stacked", stacked)

    @classmethod
    def from_curvature(
        cls,
        kappa_g: Function,
        kappa_g_prime: Function,
        s0: float,
        s1: float,
        *,
        theta0: float = 0.0,
        origin: tuple[float, float] = (0.0, 0.0),
        closed: bool = False,
    ) -> FlatCrease:
        """Integrate ``kappa_g`` into the flat crease.

        Parameters
        ----------
        kappa_g, kappa_g_prime : callables
            ``kappa_g(s)`` and its derivative, vectorized over arrays.
        s0, s1 : float
            Arc-length range, ``s1 > s0``.
        theta0, origin : keyword-only
            Tangent angle and position at ``s0``.
        closed : keyword-only
            A closed crease (``docs/closed-creases.md``): it must turn once
            (``int kappa_g ds = +-2 pi``) and come back to its start, else
            :class:`SheetError` says by how much it misses.
        """
        if not s1 > s0:
            raise SheetError(f"crease.s: need s1 > s0, got [{s0:g}, {s1:g}]")
        try:
            kappa = chebyshev_fit(kappa_g, s0, s1, what="crease.kappa_g",
                                  max_degree=MAX_CURVATURE_SERIES)
            if kappa is None:
                raise SheetError(_not_smooth(kappa_g, s0, s1))
            theta = kappa.integ(lbnd=s0, k=theta0)
            x = chebyshev_fit(lambda s: np.cos(theta(s)), s0, s1, what="cos theta")
            y = chebyshev_fit(lambda s: np.sin(theta(s)), s0, s1, what="sin theta")
        except TableError as exc:
            raise SheetError(str(exc)) from None
        x = x.integ(lbnd=s0, k=origin[0])
        y = y.integ(lbnd=s0, k=origin[1])
        crease = cls(float(s0), float(s1), kappa_g, kappa_g_prime, theta, x, y, closed)
        if closed:
            crease.check_closed()
        return crease

    def check_closed(self, *, tol: float = 1e-6) -> None:
        """Refuse a crease declared closed that does not close on itself.

        A simple closed curve turns once: ``theta(s1) - theta(s0) = +-2 pi``
        (``+2 pi`` with its inside on the left); and it ends where it starts,
        with the same tangent (``tol`` of its length).
        """
        turning = float(self.theta(self.s1) - self.theta(self.s0))
        if abs(abs(turning) - 2.0 * np.pi) > tol * 2.0 * np.pi:
            raise SheetError(
                f"crease.closed: a closed crease must turn once around, int kappa_g ds = "
                f"+-2 pi = +-{2 * np.pi:.6g}, but it turns {turning:.6g} over "
                f"[{self.s0:.6g}, {self.s1:.6g}]; fix crease.s or crease.kappa_g")
        gap = float(np.hypot(*(self.position(self.s1) - self.position(self.s0))))
        if gap > tol * self.length:
            raise SheetError(
                f"crease.closed: the curve does not close: its end lies {gap:.3g} from its "
                f"start (crease length {self.length:.6g}); fix crease.s or crease.kappa_g, "
                f"or set crease.closed: false")

    def wrap(self, s: np.ndarray) -> np.ndarray:
        """``s`` brought into ``[s0, s1)`` on a closed crease (unchanged on an open one)."""
        if not self.closed:
            return s
        return self.s0 + np.mod(np.asarray(s, dtype=float) - self.s0, self.length)

    @property
    def length(self) -> float:
        return self.s1 - self.s0

    def theta(self, s: np.ndarray) -> np.ndarray:
        return self.theta_series(np.asarray(s, dtype=float))

    def inflections(self, *, samples: int = 4001) -> np.ndarray:
        """Points of ``[s0, s1]`` where ``kappa_g`` changes sign or vanishes.

        Sign changes on a fine grid, each refined by ``brentq`` on
        ``kappa_g`` itself; a crease with ``kappa_g = 0`` everywhere has none
        (it is straight, not inflected).
        """
        from scipy.optimize import brentq

        s = np.linspace(self.s0, self.s1, samples)
        k = np.broadcast_to(self.kappa_g(s), s.shape).astype(float)
        if not np.any(k):
            return np.empty(0)
        roots = list(s[k == 0.0])
        for i in np.flatnonzero(k[:-1] * k[1:] < 0):
            roots.append(brentq(lambda x: float(self.kappa_g(np.array([x]))[0]), s[i],
                                s[i + 1], xtol=1e-15, rtol=1e-15))
        out = np.unique(np.array(roots, dtype=float))
        if self.closed and out.size and out[-1] >= self.s1:  # s1 is s0 on a loop
            out = np.unique(np.concatenate([[self.s0], out[:-1]]))
        return out

    @cached_property
    def table(self) -> HermiteTable | None:
        """Fast table of ``(theta, x, y)``, their derivatives ``(kappa_g, cos, sin)``
        and second derivatives (``kappa_g'`` first; only accurate to ~1e-9).

        Quintic Hermite on a uniform grid, built from the Chebyshev series
        (values and exact derivatives) and checked against them to ~1e-14;
        ``None`` if the crease is not smooth enough for that.
        """
        if len(self.stacked) > TABLE_MAX_SERIES:
            return None  # a rough kappa_g: the series is long and no table would pass
        return build_table(self.s0, self.s1, self.series_derivatives,
                           min_cells=self.table_start_cells, orders=2,
                           names=CREASE_TABLE_COMPONENTS)

    def series_derivatives(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(theta, x, y)``, their first and second derivatives from the Chebyshev
        series, each ``(len(s), 3)``."""
        t = (2.0 * s - (self.s0 + self.s1)) / (self.s1 - self.s0)
        return (C.chebval(t, self.stacked).T, C.chebval(t, self._series_d1).T,
                C.chebval(t, self._series_d2).T)

    @cached_property
    def _series_d1(self) -> np.ndarray:
        return C.chebder(self.stacked, axis=0) * (2.0 / (self.s1 - self.s0))

    @cached_property
    def _series_d2(self) -> np.ndarray:
        d1 = self._series_d1
        return (C.chebder(d1, axis=0) * (2.0 / (self.s1 - self.s0)) if len(d1) > 1
                else np.zeros((1, 3)))

    @property
    def table_start_cells(self) -> int:
        """First grid of the fast tables: a power of two near twice the series' length."""
        return max(TABLE_MIN_CELLS, 1 << int(np.ceil(np.log2(2 * len(self.stacked)))))

    def curvature(self, s: np.ndarray) -> np.ndarray:
        """``kappa_g(s)`` fast: from :attr:`table` (``theta'``, to its derivative
        tolerance) where there is one, else :attr:`kappa_g`. For integrators that call
        it point by point (a drawn crease's ``kappa_g`` is a long series)."""
        s = np.asarray(s, dtype=float)
        table = self.table
        if table is None:
            return np.broadcast_to(self.kappa_g(s), s.shape)
        if s.size == 1 and np.isfinite(s.flat[0]):  # one point (a Newton step)
            return np.full(s.shape, table.at(float(self.wrap(s).flat[0]), 3))
        return table(self.wrap(s).ravel())[:, 3].reshape(s.shape)  # d theta / ds

    def evaluate_fast(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`evaluate` at ``s`` in ``[s0, s1]`` from :attr:`table` where there is
        one (its values agree with the series to ~1e-14, at a third of the cost for a
        few hundred points), else from the series; like :meth:`curvature`, for searches
        that evaluate the crease again and again."""
        table = self.table
        if table is None:
            return self.evaluate(s)
        s = np.asarray(s, dtype=float)
        v = table(s.ravel())
        return v[:, 0].reshape(s.shape), v[:, 1:3].reshape(*s.shape, 2)

    def evaluate(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``theta(s)`` and ``f(s)`` (shape ``s.shape + (2,)``) in one sweep."""
        s = np.asarray(s, dtype=float)
        t = (2.0 * s - (self.s0 + self.s1)) / (self.s1 - self.s0)
        values = C.chebval(t, self.stacked)
        return values[0], np.stack([values[1], values[2]], axis=-1)

    def evaluate_lobatto(self, points: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``s``, ``theta(s)`` and ``f(s)`` on the ``points`` Chebyshev-Lobatto points of
        ``[s0, s1]`` (increasing ``s``), by one type-I DCT of the series' coefficients:
        O(points log points) however long the series, where :meth:`evaluate` costs
        points x its length (a crease that turns many times has thousands of terms)."""
        from scipy.fft import dct

        m = max(int(points), len(self.stacked), 2) - 1
        coef = np.zeros((m + 1, 3))
        coef[: len(self.stacked)] = self.stacked
        # sum_j c_j cos(pi j k / m) = (DCT-I(c)_k + c_0 + (-1)^k c_m) / 2
        values = 0.5 * (dct(coef, type=1, axis=0) + coef[0]
                        + np.outer((-1.0) ** np.arange(m + 1), coef[m]))
        t = np.cos(np.pi * np.arange(m + 1) / m)
        s = 0.5 * (self.s0 + self.s1) + 0.5 * (self.s1 - self.s0) * t
        s, values = s[::-1], values[::-1]
        s[0], s[-1] = self.s0, self.s1
        return s, values[:, 0], values[:, 1:]

    def position(self, s: np.ndarray) -> np.ndarray:
        """Flat crease ``f(s)``, shape ``s.shape + (2,)``."""
        s = np.asarray(s, dtype=float)
        return np.stack([self.x_series(s), self.y_series(s)], axis=-1)

    def tangent(self, s: np.ndarray) -> np.ndarray:
        th = self.theta(s)
        return np.stack([np.cos(th), np.sin(th)], axis=-1)

    def normal(self, s: np.ndarray) -> np.ndarray:
        """Left normal ``N``: the tangent turned by +90 degrees."""
        th = self.theta(s)
        return np.stack([-np.sin(th), np.cos(th)], axis=-1)


@dataclass(frozen=True)
class Sheet:
    """The flat sheet: a crease and a width on each side [Badger 2019 eq. 15]."""

    crease: FlatCrease
    width_left: Function
    width_left_prime: Function
    width_right: Function
    width_right_prime: Function
    #: what is built from this sheet whatever the fold (:func:`foldopt.energy.model_geometry`),
    #: kept with it and gone with it
    built: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    @property
    def closed(self) -> bool:
        """A sheet around a closed crease: two bands, no ends."""
        return self.crease.closed

    def width(self, side: str, s: np.ndarray) -> np.ndarray:
        s = np.asarray(s, dtype=float)
        w = self.width_left(s) if side == "left" else self.width_right(s)
        return np.broadcast_to(np.asarray(w, dtype=float), s.shape)

    def width_prime(self, side: str, s: np.ndarray) -> np.ndarray:
        s = np.asarray(s, dtype=float)
        w = self.width_left_prime(s) if side == "left" else self.width_right_prime(s)
        return np.broadcast_to(np.asarray(w, dtype=float), s.shape)

    def edge(self, side: str, s: np.ndarray) -> np.ndarray:
        """Free edge ``chi(s) = f(s) + sigma w(s) N(s)`` [eq. 15], ``(..., 2)``."""
        sigma = SIGMA[side]
        theta, f = self.crease.evaluate(s)
        normal = np.stack([-np.sin(theta), np.cos(theta)], axis=-1)
        return f + (sigma * self.width(side, s))[..., None] * normal

    @cached_property
    def corners(self) -> dict[str, np.ndarray]:
        """Per side, the end segments' points ``[[f(s0), chi(s0)], [f(s1), chi(s1)]]``."""
        ends = np.array([self.crease.s0, self.crease.s1])
        f = self.crease.position(ends)
        return {side: np.stack([f, self.edge(side, ends)], axis=1) for side in SIGMA}

    @cached_property
    def corner_array(self) -> np.ndarray:
        """:attr:`corners` as one array, ``(2 sides (left, right), 2 ends, 2 points, 2)``."""
        return np.stack([self.corners[side] for side in SIGMA])

    @cached_property
    def end_segments(self) -> tuple[np.ndarray, np.ndarray]:
        """The end segments as ``f(s_end)``, ``(2 ends, 2)``, and ``chi(s_end) - f(s_end)``
        per side, ``(2 sides, 2 ends, 2)``."""
        corners = self.corner_array
        return corners[0, :, 0], corners[:, :, 1] - corners[:, :, 0]

    @cached_property
    def end_widths(self) -> np.ndarray:
        """Widths at ``s0`` and ``s1``, ``(2 sides (left, right), 2)``."""
        ends = np.array([self.crease.s0, self.crease.s1])
        return np.stack([self.width(side, ends) for side in SIGMA])

    @cached_property
    def edge_polyline(self) -> np.ndarray:
        """Both free edges, exactly, at ``np.linspace(s0, s1, EDGE_SCAN_POINTS)``:
        ``(2 sides (left, right), EDGE_SCAN_POINTS, 2)``, the polyline of the exit
        search's edge scan (:func:`foldopt.domain._edge_scan`; it does not depend on the
        fold, so it is built once per sheet)."""
        grid = np.linspace(self.crease.s0, self.crease.s1, EDGE_SCAN_POINTS)
        return np.ascontiguousarray(np.stack([self.edge(side, grid) for side in SIGMA]))

    @cached_property
    def max_width(self) -> float:
        """Largest width of either side (on a fine sample): a length scale."""
        s = np.linspace(self.crease.s0, self.crease.s1, 1025)
        return float(max(np.max(np.abs(self.width(side, s))) for side in SIGMA))

    @cached_property
    def edge_table(self) -> HermiteTable | None:
        """Fast table of both free edges: rows 0 (left) and 1 (right) of a stacked table.

        Components ``chi_x, chi_y``, their derivatives and (for the exit search's
        first guess only; not checked) second derivatives: the edge part of
        :attr:`sheet_table`. ``None`` if an edge is not smooth enough (then it
        is evaluated exactly).
        """
        table = self.sheet_table
        return None if table is None else table.select(["chi_x", "chi_y"])

    @cached_property
    def sheet_table(self) -> HermiteTable | None:
        """Fast table of the crease and a free edge, per side (rows 0 left, 1 right).

        Components :data:`SHEET_TABLE_COMPONENTS` (``theta, x, y, chi_x, chi_y,
        kappa_g``; look a column up by name with :meth:`HermiteTable.column`), their
        derivatives (``kappa_g'`` among them) and second derivatives (only a
        guide, not checked), quintic Hermite on a uniform grid from the
        crease's Chebyshev series, the exact ``chi``, ``chi'``, ``chi''`` (``w''``
        from a Chebyshev fit of ``w'``) and the exact ``kappa_g``, ``kappa_g'``
        (``kappa_g''`` from a fit of ``kappa_g'``), checked against them to ~1e-14
        (values) and 1e-12 (derivatives); ``None`` if an edge is not smooth
        enough. One evaluation gives a crease point and the edge point beside it.
        """
        crease = self.crease
        if len(crease.stacked) > TABLE_MAX_SERIES:
            return None
        try:  # kappa_g'' from a Chebyshev fit of kappa_g' (it only shapes the interpolant)
            curvature_fit = chebyshev_fit(lambda s: np.broadcast_to(np.asarray(
                crease.kappa_g_prime(s), dtype=float), np.shape(s)), crease.s0, crease.s1,
                what="crease.kappa_g'", max_degree=TABLE_MAX_SERIES)
        except TableError:
            return None
        if curvature_fit is None:
            return None
        k2 = curvature_fit.deriv()
        exact = {}
        for side, sigma in SIGMA.items():
            prime = self.width_left_prime if side == "left" else self.width_right_prime
            try:
                fit = chebyshev_fit(lambda s, f=prime: np.broadcast_to(
                    np.asarray(f(s), dtype=float), np.shape(s)), crease.s0, crease.s1,
                    what=f"sheet.width_{side}'", max_degree=TABLE_MAX_SERIES)
            except TableError:
                return None
            if fit is None:  # a rough width: no table would pass
                return None
            second = fit.deriv()

            def chi_derivatives(s: np.ndarray, side=side, sigma=sigma, second=second):
                chi, dchi = self.edge_and_derivative(side, s)
                theta = crease.theta(s)
                T = np.stack([np.cos(theta), np.sin(theta)], axis=-1)
                N = np.stack([-T[:, 1], T[:, 0]], axis=-1)
                w, wp = self.width(side, s), self.width_prime(side, s)
                k = np.broadcast_to(crease.kappa_g(s), s.shape)
                kp = np.broadcast_to(crease.kappa_g_prime(s), s.shape)
                ddchi = ((-sigma * (2.0 * wp * k + w * kp))[:, None] * T
                         + ((1.0 - sigma * w * k) * k + sigma * second(s))[:, None] * N)
                values, first, second_ = crease.series_derivatives(s)
                return (np.hstack([values, chi, k[:, None]]), np.hstack([first, dchi, kp[:, None]]),
                        np.hstack([second_, ddchi, k2(s)[:, None]]))

            exact[side] = chi_derivatives
        cells = crease.table_start_cells
        while True:  # the same grid for both sides
            tables = [build_table(crease.s0, crease.s1, exact[side], min_cells=cells, orders=2,
                                  names=SHEET_TABLE_COMPONENTS) for side in SIGMA]
            if any(t is None for t in tables):
                return None
            if tables[0].cells == tables[1].cells:
                return HermiteTable.stacked(tables)
            cells = max(t.cells for t in tables)

    def edge_and_derivative(self, side: str, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``chi(s)`` and ``chi'(s) = (1 - sigma w kappa_g) T + sigma w' N``."""
        sigma = SIGMA[side]
        s = np.asarray(s, dtype=float)
        theta, f = self.crease.evaluate(s)
        T = np.stack([np.cos(theta), np.sin(theta)], axis=-1)
        N = np.stack([-T[..., 1], T[..., 0]], axis=-1)
        w = self.width(side, s)
        wp = self.width_prime(side, s)
        k = np.broadcast_to(self.crease.kappa_g(s), s.shape)
        chi = f + (sigma * w)[..., None] * N
        dchi = (1.0 - sigma * w * k)[..., None] * T + (sigma * wp)[..., None] * N
        return chi, dchi

    def check(self, *, samples: int = 4001) -> None:
        """Refuse a sheet that cannot exist.

        Widths must be finite and positive, and the edge of each side must not
        fold back over itself: ``sigma kappa_g w < 1`` (the inner edge of a
        sheet wider than the local radius of curvature self-intersects); and the
        sheet as a whole must not lie over itself (:meth:`check_overlap`).

        Raises
        ------
        SheetError
            Naming the side, the ``s`` where it fails and the numbers.
        """
        s = np.linspace(self.crease.s0, self.crease.s1, samples)
        k = np.broadcast_to(self.crease.kappa_g(s), s.shape)
        if not np.all(np.isfinite(k)):
            i = int(np.argmin(np.isfinite(k)))
            raise SheetError(f"crease.kappa_g is not finite at s = {s[i]:.6g}")
        for side, sigma in SIGMA.items():
            key = f"sheet.width_{side}"
            w = self.width(side, s)
            bad = ~np.isfinite(w) | (w <= 0)
            if bad.any():
                i = int(np.argmax(bad))
                raise SheetError(f"{key}: width must be finite and > 0, got {w[i]:.6g} "
                                 f"at s = {s[i]:.6g}")
            reach = sigma * k * w
            if reach.max() >= 1.0:
                i = int(np.argmax(reach))
                radius = 1.0 / abs(k[i])
                raise SheetError(
                    f"{key}: the {side} edge self-intersects at s = {s[i]:.6g}: width "
                    f"{w[i]:.6g} reaches past the local radius of curvature {radius:.6g} "
                    f"on the inner side of the crease; make the {side} side narrower than "
                    f"{radius:.6g} there"
                )
        self.check_overlap()

    def outline(self, segments: int) -> tuple[list[tuple[np.ndarray, np.ndarray]], np.ndarray]:
        """The boundary of the flat sheet as closed polygons: :func:`foldopt.overlap.outline`."""
        from foldopt.overlap import outline

        return outline(self, segments)

    def covering(self, point: np.ndarray, *, samples: int = 4001) -> np.ndarray:
        """The crease ``s`` of every layer over ``point``: :func:`foldopt.overlap.covering`."""
        from foldopt.overlap import covering

        return covering(self, point, samples=samples)

    def check_overlap(self) -> None:
        """Refuse a sheet that lies over itself: :func:`foldopt.overlap.check_overlap`."""
        from foldopt.overlap import check_overlap

        check_overlap(self)
