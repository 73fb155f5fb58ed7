"""A drawn crease: a smooth fit of sampled points, in true arc length.

A designer's curve arrives as points ``p_i`` (from an SVG path or a CSV file,
see :mod:`foldopt.curve_io`). The energy method needs the flat crease's
geodesic curvature ``kappa_g(s)`` and its derivative in arc length ``s``
[Badger 2019 Sec. 2.1], so the points are fitted by a smooth curve whose
curvature is accurate, then re-parametrised to arc length:

1. *Parameter*: the cumulative chord length ``u_i`` of the points (closed: the
   closing chord included, period ``U``).
2. *Fit* of ``r(u) = (x(u), y(u))`` by least squares: a real Fourier series of
   period ``U`` for a closed curve, a Chebyshev series on ``[0, U]`` for an
   open one. Exact samples of a smooth curve are fitted by a truncated series
   (degree from the decay of the coefficients: spectral accuracy). Otherwise
   the series is *smoothed*: the penalised least squares
   ``sum |r(u_i) - p_i|^2 + lambda int |r'''|^2 du`` (the spectral analogue of
   a quintic smoothing spline) with ``lambda = (n/U) (ell/2 pi)^6``, so that a
   wiggle of wavelength ``ell`` (the smoothing length) keeps half its
   amplitude, one of ``ell/2`` a 65th, and features longer than ``2 ell`` are
   kept to within 2%. With ``smoothing=None``, ``ell`` is chosen by
   generalised cross-validation (the noise level, Craven & Wahba 1979), and
   raised if needed until the curvature is resolved by the series.
3. *Arc length*: ``s(u) = int |r'| du`` (spectrally), inverted by Newton;
   ``x(s), y(s)`` are re-interpolated in ``s`` (Fourier of period ``L`` for a
   closed curve, Chebyshev on ``[0, L]`` for an open one). Then
   ``kappa_g = (x' y'' - y' x'') / |r'|^3`` and its derivative come from that
   series, ``theta`` by integrating ``kappa_g`` from the tangent at ``s = 0``,
   and the flat crease's position *from the fitted series itself* (so a
   closed fit stays closed).

Conventions: ``s = 0`` is the point of the fitted curve nearest the first
input point (the first point of the path, or of the CSV file), and ``s``
increases in the order of the points, except that a closed curve traversed
clockwise is reversed (keeping its first point) so that its inside is on the
left, ``kappa_g > 0`` on a convex part and its total turning is ``+2 pi``;
:attr:`FittedCurve.reoriented` says so. ``kappa_g > 0`` where the curve turns
left. Lengths (and ``smoothing``) are in the units of the input points.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from numpy.polynomial import chebyshev as C

from foldopt.crease import FlatCrease
from foldopt.optimize import single_threaded_blas
from foldopt.tables import TableError, chebyshev_fit

#: Fewest points accepted.
MIN_POINTS = 8
#: Largest number of modes (Fourier) or degree (Chebyshev) of the fit in ``u``.
MAX_MODES = 200
#: Largest condition number of the least-squares matrix (open curves: a high-degree
#: polynomial is not determined near the ends by equispaced points; Coppersmith & Rivlin).
MAX_CONDITION = 1e3
#: Exact samples: the fit is truncated where its coefficients fall below this (relative)
#: or below the samples' round-off floor.
EXACT_TAIL = 1e-13
#: Exact samples: the unsmoothed fit passes this close to them (relative to the size of
#: the curve: its RMS distance from its centroid).
EXACT_RESIDUAL = 1e-9
#: Trailing coefficients of ``r''`` (relative) below this: the curvature is resolved.
RESOLVED_TAIL = 1e-4
#: Without a smoothing given, the smoothing needed to resolve the curvature may move
#: the curve by at most this fraction of its length (else: too rough to fit).
AUTO_RESIDUAL = 1e-3
#: The point index is tried as the fit parameter only if the spacing of the points varies
#: by at most this factor (else points crowded somewhere would make the curve crawl there);
#: for noisy points (a smoothed fit) the spacing averaged over 9 chords.
INDEX_SPREAD = 20.0
#: Smoothed fits are refitted this often in the arc length of the points' feet.
PARAMETER_CORRECTIONS = 2
#: ... and any automatic smoothing by at most this fraction.
AUTO_RESIDUAL_NOISY = 0.02
#: Shortest accepted curve, relative to the size of its coordinates.
MIN_LENGTH = 1e-9
#: Closed curves: the first point repeated at the end within this (relative) is dropped.
REPEAT_TOL = 1e-9


class CurveError(ValueError):
    """A drawn curve that cannot be a crease (one line: what and what to do)."""


# --------------------------------------------------------------------------------------
# Series bases in the fit parameter u


class _FourierBasis:
    """Real trigonometric series of period ``U``: columns ``1, cos w1 u, sin w1 u, ...``."""

    def __init__(self, period: float, modes: int) -> None:
        self.period, self.modes = float(period), int(modes)
        self.omega = 2.0 * np.pi * np.arange(1, modes + 1) / period

    @property
    def size(self) -> int:
        return 1 + 2 * self.modes

    def truncated(self, modes: int) -> _FourierBasis:
        return _FourierBasis(self.period, modes)

    def derivative_values(self, u: np.ndarray, m: int) -> np.ndarray:
        """The ``m``-th derivative of every column at ``u``, ``(len(u), size)``."""
        u = np.asarray(u, dtype=float)
        phase = np.multiply.outer(u, self.omega) + 0.5 * np.pi * m
        out = np.empty((u.size, self.size))
        out[:, 0] = 1.0 if m == 0 else 0.0
        scale = self.omega ** m
        out[:, 1::2] = np.cos(phase) * scale
        out[:, 2::2] = np.sin(phase) * scale
        return out

    def evaluate(self, coef: np.ndarray, u: np.ndarray, m: int = 0) -> np.ndarray:
        return self.evaluate_orders(coef, u, (m,))[0]

    def evaluate_orders(self, coef: np.ndarray, u: np.ndarray,
                        orders: tuple[int, ...]) -> list[np.ndarray]:
        """The derivatives of the given orders of the series ``coef`` at ``u`` (one
        cosine and one sine table for all of them)."""
        u = np.asarray(u, dtype=float).ravel()
        phase = np.multiply.outer(u, self.omega)
        cos, sin = np.cos(phase), np.sin(phase)
        a, b = coef[1::2], coef[2::2]
        out = []
        for m in orders:
            w = (self.omega ** m)[:, None]
            # d^m/du^m of cos and sin: a quarter turn of the phase per order
            ca, cb = [(a, b), (b, -a), (-a, -b), (-b, a)][m % 4]
            value = cos @ (ca * w) + sin @ (cb * w)
            out.append(value + coef[0] if m == 0 else value)
        return out

    def penalty(self) -> np.ndarray:
        """``int_0^U f_j''' f_k''' du``: diagonal."""
        d = np.zeros(self.size)
        d[1::2] = d[2::2] = self.omega ** 6 * self.period / 2.0
        return np.diag(d)

    def amplitudes(self, coef: np.ndarray, m: int = 0) -> np.ndarray:
        """Per mode ``k = 0..M``, the size of the ``m``-th derivative's coefficients."""
        a = np.empty(self.modes + 1)
        a[0] = 0.0 if m else np.linalg.norm(coef[0])
        a[1:] = np.sqrt((coef[1::2] ** 2).sum(axis=1) + (coef[2::2] ** 2).sum(axis=1))
        a[1:] *= self.omega ** m
        return a


class _ChebyshevBasis:
    """Chebyshev series ``T_k(2u/U - 1)``, ``k = 0..M``, on ``[0, U]``."""

    def __init__(self, period: float, modes: int) -> None:
        self.period, self.modes = float(period), int(modes)

    @property
    def size(self) -> int:
        return self.modes + 1

    def truncated(self, modes: int) -> _ChebyshevBasis:
        return _ChebyshevBasis(self.period, modes)

    def _t(self, u: np.ndarray) -> np.ndarray:
        return 2.0 * np.asarray(u, dtype=float) / self.period - 1.0

    def derivative_values(self, u: np.ndarray, m: int) -> np.ndarray:
        v = C.chebvander(self._t(u), self.modes)
        if m == 0:
            return v
        d = C.chebder(np.eye(self.size), m, scl=2.0 / self.period, axis=0)
        return v[:, : d.shape[0]] @ d

    def evaluate(self, coef: np.ndarray, u: np.ndarray, m: int = 0) -> np.ndarray:
        c = C.chebder(coef, m, scl=2.0 / self.period, axis=0) if m else coef
        if not c.shape[0]:
            return np.zeros((np.size(u), coef.shape[1]))
        return C.chebval(self._t(u), c).T

    def evaluate_orders(self, coef: np.ndarray, u: np.ndarray,
                        orders: tuple[int, ...]) -> list[np.ndarray]:
        return [self.evaluate(coef, u, m) for m in orders]

    def penalty(self) -> np.ndarray:
        """Diagonal: ``T_k`` penalised like the Fourier mode it resembles mid-curve,
        ``cos(w_k u)``, ``w_k = 2k/U`` (``T_k = cos(k theta)`` with ``t = cos theta``):
        ``w_k^6 U / 2``. A spectral filter, so that the coefficients of a smoothed fit
        decay; the integral ``int |r'''|^2 du`` is dominated by the ends, where
        ``T_k'''`` is ``O(k^6)``, and leaves high degrees in the interior unfiltered."""
        w = 2.0 * np.arange(self.size) / self.period
        return np.diag(w ** 6 * self.period / 2.0)

    def amplitudes(self, coef: np.ndarray, m: int = 0) -> np.ndarray:
        """Per degree ``k = 0..M-m``, the size of the ``m``-th derivative's coefficients."""
        c = C.chebder(coef, m, scl=2.0 / self.period, axis=0) if m else coef
        return np.linalg.norm(c, axis=1)


class _SplineBasis:
    """Quintic B-splines on uniform knots over ``[0, U]``: the smoother of a noisy or
    rough *open* curve (local, so the smoothing is the same along the whole curve,
    ends included; a Chebyshev penalty is not: ``T_k`` resolves finer near the ends)."""

    degree = 5

    def __init__(self, period: float, intervals: int) -> None:
        self.period, self.modes = float(period), int(intervals)
        inner = np.linspace(0.0, period, intervals + 1)
        self.knots = np.concatenate([[0.0] * self.degree, inner, [period] * self.degree])

    @property
    def size(self) -> int:
        return self.modes + self.degree

    def derivative_values(self, u: np.ndarray, m: int) -> np.ndarray:
        from scipy.interpolate import BSpline

        u = np.clip(np.asarray(u, dtype=float), 0.0, self.period)
        return BSpline(self.knots, np.eye(self.size), self.degree)(u, nu=m)

    def evaluate(self, coef: np.ndarray, u: np.ndarray, m: int = 0) -> np.ndarray:
        from scipy.interpolate import BSpline

        u = np.clip(np.asarray(u, dtype=float), 0.0, self.period)
        return BSpline(self.knots, coef, self.degree)(u, nu=m)

    def penalty(self) -> np.ndarray:
        """``int_0^U f_j''' f_k''' du``, exactly (Gauss-Legendre on every knot interval)."""
        x, w = np.polynomial.legendre.leggauss(self.degree)
        h = self.period / self.modes
        left = np.arange(self.modes) * h
        nodes = (left[:, None] + 0.5 * h * (x + 1.0)).ravel()
        d3 = self.derivative_values(nodes, 3)
        weights = np.tile(0.5 * h * w, self.modes)
        return d3.T @ (d3 * weights[:, None])



def _tail(amplitudes: np.ndarray, fraction: float = 0.15) -> float:
    """Largest amplitude among the last ``fraction`` of the modes (at least 2)."""
    k = max(2, int(np.ceil(fraction * amplitudes.size)))
    return float(amplitudes[-k:].max())


def _periodic_interpolate(func, period: float, *, scale: float = 0.0, start: int = 64,
                          limit: int = 1 << 16) -> np.ndarray:
    """Fourier coefficients (constant, cos/sin pairs) of a smooth ``period``-periodic
    ``func`` (values ``(N, d)``), the number of samples doubled until the trailing
    eighth of the modes falls below 1e-14 of the largest or of ``scale`` (the size of
    what it is added to), and the modes agree to that with those of half the samples,
    or ``limit`` samples.

    The second test is for symmetric curves: a shape with ``m``-fold symmetry has only
    every ``m``-th mode, and a mirror symmetry only sines or only cosines, so the
    trailing modes can be zeros and the Nyquist term blind to a sine while the modes
    beyond still alias into the ones kept (a rounded square's arc-length map was taken
    at 64 samples where it needs 512, and its turning missed ``2 pi`` by 8e-5).
    """
    n = start
    previous = None
    while True:
        s = np.arange(n) * (period / n)
        values = np.asarray(func(s), dtype=float).reshape(n, -1)
        f = np.fft.rfft(values, axis=0) / n
        amp = np.abs(f).max(axis=1)
        top = max(2, (n // 2) // 8)
        big = max(amp.max(), scale, 1e-300)
        converged = (amp[-top:].max() <= 1e-14 * big and previous is not None
                     and np.abs(f[: n // 4] - previous[: n // 4]).max() <= 1e-14 * big)
        if converged or n >= limit:
            modes = n // 2 - 1  # drop the Nyquist term
            keep = np.flatnonzero(amp[: modes + 1] > 1e-16 * big)
            modes = int(keep.max()) if keep.size else 0
            coef = np.empty((1 + 2 * modes, values.shape[1]))
            coef[0] = f[0].real
            coef[1::2] = 2.0 * f[1 : modes + 1].real
            coef[2::2] = -2.0 * f[1 : modes + 1].imag
            return coef
        previous = f
        n *= 2


# --------------------------------------------------------------------------------------
# Polyline checks shared with the reader


def self_intersection(points: np.ndarray, *, closed: bool, s: np.ndarray | None = None
                      ) -> tuple[float, float, np.ndarray] | None:
    """The first crossing of the polyline through ``points`` with itself, or ``None``.

    Returns ``(s_a, s_b, point)``: the arc-length positions (along the polyline
    from its first point, or interpolated in ``s``, the points' own positions)
    of the two passes through the crossing, ``s_a < s_b``, and the crossing
    point. Segments that share a vertex are not compared.
    """
    from scipy.spatial import cKDTree

    p = np.asarray(points, dtype=float)
    b = np.roll(p, -1, axis=0) if closed else p[1:]
    a = p[: len(b)]
    seg = b - a
    length = np.hypot(seg[:, 0], seg[:, 1])
    if s is None:
        cum = np.concatenate([[0.0], np.cumsum(length)])
    else:
        cum = np.asarray(s, dtype=float)
        if closed:
            cum = np.concatenate([cum, [cum[-1] + (cum[-1] - cum[-2])]])
    step = np.diff(cum)[: len(a)]
    m = len(a)
    if m < 3:
        return None
    tree = cKDTree(0.5 * (a + b))
    pairs = tree.query_pairs(r=float(length.max()) * (1 + 1e-9), output_type="ndarray")
    if pairs.size == 0:
        return None
    i, j = pairs.min(axis=1), pairs.max(axis=1)
    adjacent = (j - i == 1) | (closed & (i == 0) & (j == m - 1))
    i, j = i[~adjacent], j[~adjacent]
    if i.size == 0:
        return None
    d1, d2 = seg[i], seg[j]
    r = a[j] - a[i]
    den = d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (r[:, 0] * d2[:, 1] - r[:, 1] * d2[:, 0]) / den
        w = (r[:, 0] * d1[:, 1] - r[:, 1] * d1[:, 0]) / den
    hit = (den != 0) & (t >= 0) & (t <= 1) & (w >= 0) & (w <= 1)
    if not hit.any():
        return None
    k = np.flatnonzero(hit)
    first = k[np.argmin(cum[i[k]] + t[k] * step[i[k]])]
    s_a = cum[i[first]] + t[first] * step[i[first]]
    s_b = cum[j[first]] + w[first] * step[j[first]]
    return float(s_a), float(s_b), a[i[first]] + t[first] * d1[first]


def polyline_length(points: np.ndarray, *, closed: bool) -> float:
    p = np.asarray(points, dtype=float)
    q = np.vstack([p, p[:1]]) if closed else p
    return float(np.hypot(*np.diff(q, axis=0).T).sum())


def _fmt_point(p: np.ndarray) -> str:
    return f"({p[0]:.6g}, {p[1]:.6g})"


# --------------------------------------------------------------------------------------
# The fitted curve


@dataclass(frozen=True)
class _ParamCurve:
    """The fit ``r(u)`` (input units) as a series in the fit parameter ``u``."""

    basis: _FourierBasis | _ChebyshevBasis
    coef: np.ndarray

    def orders(self, u: np.ndarray, orders: tuple[int, ...]) -> list[np.ndarray]:
        return self.basis.evaluate_orders(self.coef, np.asarray(u, dtype=float).ravel(), orders)


@dataclass(frozen=True)
class _ArcMap:
    """``u(s)``: the fit parameter at arc length ``s``.

    Closed: ``u(s) = u0 + (U/L) s + p(s)`` with ``p`` a Fourier series of period
    ``L`` (``p(0) = 0``); open: a Chebyshev series on ``[0, L]``.
    """

    length: float
    closed: bool
    u0: float
    rate: float
    coef: np.ndarray

    @cached_property
    def _basis(self) -> _FourierBasis | _ChebyshevBasis:
        if self.closed:
            return _FourierBasis(self.length, (self.coef.shape[0] - 1) // 2)
        return _ChebyshevBasis(self.length, self.coef.shape[0] - 1)

    def __call__(self, s: np.ndarray) -> np.ndarray:
        s = np.asarray(s, dtype=float).ravel()
        value = self._basis.evaluate(self.coef, s)[:, 0]
        return self.u0 + self.rate * s + value if self.closed else value


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]


@dataclass(frozen=True)
class FittedCurve:
    """A smooth curve fitted to drawn points, in true arc length ``s in [0, length]``.

    Evaluated as ``r(u(s))``: the fit ``r`` in its own parameter ``u`` and the
    arc-length map ``u(s)``; ``kappa_g`` and ``kappa_g'`` come from ``r``'s
    derivatives (a parametrisation-invariant formula, so the map's small error
    is not differentiated).

    Attributes
    ----------
    length : float
        Arc length of the fitted curve (input units).
    closed : bool
        A closed curve (periodic in ``s``, period ``length``).
    reoriented : bool
        ``True`` if the input was a clockwise closed curve and was reversed
        (keeping its first point), so that its inside is on the left.
    smoothing : float
        The smoothing length used (input units); ``0.0``: none, the points
        were fitted to their round-off by a truncated series.
    residual_rms, residual_max : float
        RMS and largest distance of the input points to the fitted curve
        (input units).
    n_points : int
        Number of input points used (a repeated closing point dropped).
    modes : int
        Fourier modes (closed) or Chebyshev degree (open) of the fit ``r(u)``.
    parameter : str
        The fit parameter ``u``: ``"chord"`` (cumulative chord length) or
        ``"index"`` (the points taken as evenly spaced), whichever
        cross-validates better.
    point_s : ndarray
        Arc length ``s`` of each input point's foot on the fitted curve (in
        the order used: reversed after a reorientation).
    """

    length: float
    closed: bool
    reoriented: bool
    smoothing: float
    residual_rms: float
    residual_max: float
    n_points: int
    modes: int
    parameter: str
    point_s: np.ndarray = field(repr=False)
    _curve: _ParamCurve = field(repr=False)
    _arc: _ArcMap = field(repr=False)
    theta_series: C.Chebyshev = field(repr=False)

    def _at(self, s: np.ndarray, orders: tuple[int, ...]) -> list[np.ndarray]:
        return self._curve.orders(self._arc(s), orders)

    def position(self, s: np.ndarray) -> np.ndarray:
        """Fitted curve ``f(s)``, shape ``(*s.shape, 2)`` (input units)."""
        s = np.asarray(s, dtype=float)
        return self._at(s, (0,))[0].reshape((*s.shape, 2))

    def tangent(self, s: np.ndarray) -> np.ndarray:
        """Unit tangent ``f'(s)``, shape ``(*s.shape, 2)``."""
        s = np.asarray(s, dtype=float)
        d1 = self._at(s, (1,))[0]
        return (d1 / np.hypot(d1[:, 0], d1[:, 1])[:, None]).reshape((*s.shape, 2))

    def theta(self, s: np.ndarray) -> np.ndarray:
        """Tangent angle ``theta(s)``, continuous (``theta(L) - theta(0)`` is the turning)."""
        return self.theta_series(np.asarray(s, dtype=float))

    def kappa_g(self, s: np.ndarray) -> np.ndarray:
        """Signed curvature ``(r' x r'') / |r'|^3`` (> 0 where the curve turns left)."""
        s = np.asarray(s, dtype=float)
        d1, d2 = self._at(s, (1, 2))
        return (_cross(d1, d2) / np.hypot(d1[:, 0], d1[:, 1]) ** 3).reshape(s.shape)

    def kappa_g_prime(self, s: np.ndarray) -> np.ndarray:
        """``d kappa_g / ds = [(r' x r''') / |r'|^3 - 3 (r' x r'') (r'.r'') / |r'|^5] / |r'|``."""
        s = np.asarray(s, dtype=float)
        d1, d2, d3 = self._at(s, (1, 2, 3))
        speed2 = (d1 ** 2).sum(axis=1)
        dot = (d1 * d2).sum(axis=1)
        value = (_cross(d1, d3) / speed2 - 3.0 * _cross(d1, d2) * dot / speed2 ** 2) / speed2
        return value.reshape(s.shape)

    @property
    def total_turning(self) -> float:
        """``int kappa_g ds`` (``2 pi`` for a simple closed curve)."""
        return float(self.theta_series(self.length) - self.theta_series(0.0))

    def flat_crease(self) -> FlatCrease:
        """The flat crease on ``[0, length]``, where the points were drawn.

        ``theta`` is :attr:`theta_series`, ``kappa_g`` and ``kappa_g'`` its
        derivatives (they agree with :meth:`kappa_g` and :meth:`kappa_g_prime` to
        ~1e-12), and the position its integral from the fitted ``f(0)``
        (:meth:`FlatCrease.from_curvature`). Not the fitted position's own series:
        the crease's fast tables need ``f' = (cos theta, sin theta)`` to ~1e-14,
        which the arc-length map gives only to ~1e-12. The price is a closed
        crease whose ends meet to that accuracy, not exactly:
        :meth:`closure_gap` measures it (~1e-12 of the length).
        """
        kappa = self.theta_series.deriv()
        start = self.position(np.array([0.0]))[0]
        return FlatCrease.from_curvature(
            kappa, kappa.deriv(), 0.0, float(self.length),
            theta0=float(self.theta_series(0.0)), origin=(float(start[0]), float(start[1])),
            closed=self.closed)

    def closure_gap(self, crease: FlatCrease | None = None) -> float:
        """``|f(L) - f(0)| / L`` of :meth:`flat_crease` (0 for an exactly closed crease)."""
        crease = self.flat_crease() if crease is None else crease
        ends = crease.position(np.array([0.0, self.length]))
        return float(np.hypot(*(ends[1] - ends[0])) / self.length)

    def summary(self) -> dict[str, float | int | bool | str]:
        """The fit's numbers, for a result file or a report."""
        return {"length": self.length, "closed": self.closed, "reoriented": self.reoriented,
                "smoothing": self.smoothing, "residual_rms": self.residual_rms,
                "residual_max": self.residual_max, "n_points": self.n_points,
                "modes": self.modes, "parameter": self.parameter}


# --------------------------------------------------------------------------------------
# Fitting


class _Smoother:
    """Penalised least squares in the Demmler-Reinsch form: one SVD and one symmetric
    eigenproblem, then the fit, its residual and its GCV score for any ``lambda``."""

    def __init__(self, basis: _FourierBasis | _ChebyshevBasis, u: np.ndarray,
                 q: np.ndarray) -> None:
        self.basis, self.u, self.q, self.n = basis, u, q, len(u)
        a = basis.derivative_values(u, 0)
        ua, sv, vt = np.linalg.svd(a, full_matrices=False)
        keep = sv > sv[0] * 1e-13
        ua, sv, vt = ua[:, keep], sv[keep], vt[keep]
        z0 = ua.T @ q
        b = (vt @ basis.penalty() @ vt.T) / np.outer(sv, sv)
        eig, w = np.linalg.eigh(0.5 * (b + b.T))
        self.eig = np.clip(eig, 0.0, None)
        self.g = w.T @ z0
        self.transform = vt.T @ (w / sv[:, None])
        self.rss0 = max(float((q ** 2).sum() - (z0 ** 2).sum()), 0.0)

    def coef(self, lam: float) -> np.ndarray:
        return self.transform @ (self.g / (1.0 + lam * self.eig)[:, None])

    def _rss(self, lam: float) -> tuple[float, float]:
        f = 1.0 / (1.0 + lam * self.eig)
        return self.rss0 + float((((1.0 - f)[:, None] * self.g) ** 2).sum()), float(f.sum())

    def gcv(self, lam: float) -> float:
        """Generalised cross-validation score (Craven & Wahba 1979)."""
        rss, trace = self._rss(lam)
        return rss / (2 * self.n) / max(1.0 - trace / self.n, 1e-12) ** 2

    def rms(self, lam: float) -> float:
        return float(np.sqrt(self._rss(lam)[0] / self.n))


def _lambda(ell: float, n: int, period: float) -> float:
    """Penalty weight for smoothing length ``ell``: the mode of wavelength ``ell`` is halved."""
    return n / period * (ell / (2.0 * np.pi)) ** 6


def _ladder(period: float, modes: int) -> np.ndarray:
    """Smoothing lengths tried (normalised): from below the shortest wavelength of the
    series to twice the curve's length."""
    return np.geomspace(0.25 * period / modes, 2.0 * period, 90)


def _resolved(basis, coef: np.ndarray) -> float:
    """Trailing size of ``r''``'s coefficients relative to their largest (the curvature's
    scale): small when the series resolves the curvature."""
    amp = basis.amplitudes(coef, 2)
    scale = max(float(amp.max()), 1.0 / basis.period ** 2)
    return _tail(amp) / scale


def _max_modes(basis_cls, u: np.ndarray, period: float, closed: bool) -> int:
    """The most modes the points determine: a third of them, at most :data:`MAX_MODES`,
    and (open) a well-conditioned least-squares matrix (nested columns: bisect on
    the leading blocks of one QR factor)."""
    n = len(u)
    top = max(min((n - 1) // 3 if closed else n // 3, MAX_MODES), 2)
    if closed:
        return top
    r = np.linalg.qr(basis_cls(period, top).derivative_values(u, 0), mode="r")
    if np.linalg.cond(r) <= MAX_CONDITION:
        return top
    lo, hi = 2, top
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if np.linalg.cond(r[: mid + 1, : mid + 1]) <= MAX_CONDITION:
            lo = mid
        else:
            hi = mid
    return lo


@dataclass
class _Candidate:
    """A fit parameter ``u``: the exact (unsmoothed) fit if there is one, and the
    penalised smoother (Fourier for a closed curve, quintic splines for an open one)."""

    name: str
    u: np.ndarray
    period: float
    closed: bool
    smoother: _Smoother
    exact: tuple[_FourierBasis | _ChebyshevBasis, np.ndarray] | None

    @cached_property
    def ladder(self) -> np.ndarray:
        return _ladder(self.period, self.smoother.basis.modes)

    @property
    def score(self) -> tuple[int, float]:
        """Exact fits first (fewest modes), then the lowest GCV score."""
        if self.exact is not None:
            return 0, float(self.exact[0].modes)
        n = self.smoother.n
        return 1, min(self.smoother.gcv(_lambda(e, n, self.period)) for e in self.ladder)

    def smoothed(self, ell: float) -> tuple[_FourierBasis | _ChebyshevBasis, np.ndarray] | None:
        """The fit smoothed over ``ell`` (normalised) as a Fourier or Chebyshev series in
        ``u``, or ``None`` if that series does not resolve the curvature."""
        coef = self.smoother.coef(_lambda(ell, self.smoother.n, self.period))
        basis = self.smoother.basis
        if not self.closed:  # the spline, projected on a Chebyshev series
            found = _chebyshev_projection(lambda x: basis.evaluate(coef, x), self.period)
            if found is None:
                return None
            basis, coef = found
        return (basis, coef) if _resolved(basis, coef) <= RESOLVED_TAIL else None


def _chebyshev_projection(func, period: float, *, max_degree: int = 512
                          ) -> tuple[_ChebyshevBasis, np.ndarray] | None:
    """Chebyshev interpolant of a smooth ``func`` on ``[0, period]``, cut where its
    coefficients reach their plateau (``None``: not reached by ``max_degree``)."""
    degree = 32
    while degree <= max_degree:
        t = np.cos(np.pi * (np.arange(degree + 1) + 0.5) / (degree + 1))
        values = func(0.5 * period * (t + 1.0))
        coef = C.chebfit(t, values, degree)
        amp = np.linalg.norm(coef, axis=1)
        amp[0] = 0.0
        keep = _chop(amp, 1e-13)
        if keep < 0.8 * degree:
            return _ChebyshevBasis(period, keep), coef[: keep + 1]
        degree *= 2
    return None


def _candidate(name: str, u: np.ndarray, q: np.ndarray, period: float,
               closed: bool) -> _Candidate:
    n = len(u)
    basis_cls = _FourierBasis if closed else _ChebyshevBasis
    basis = basis_cls(period, _max_modes(basis_cls, u, period, closed))
    if closed:
        smoother = _Smoother(basis, u, q)
        coef = smoother.coef(0.0)
    else:
        smoother = _Smoother(_SplineBasis(period, int(np.clip(n // 3, 4, 300))), u, q)
        coef = np.linalg.lstsq(basis.derivative_values(u, 0), q, rcond=None)[0]
    rms = float(np.sqrt(((basis.evaluate(coef, u) - q) ** 2).sum(axis=1).mean()))
    exact = None
    if rms <= EXACT_RESIDUAL and _resolved(basis, coef) <= RESOLVED_TAIL:
        # exact samples of a smooth curve: no smoothing
        amp = basis.amplitudes(coef)
        amp[0] = 0.0  # the mean (or T_0) is not part of the shape
        modes = max(_chop(amp, EXACT_TAIL), 2)
        exact = (basis, coef)
        if modes < basis.modes:  # truncate the round-off floor
            small = basis.truncated(modes)
            short = np.linalg.lstsq(small.derivative_values(u, 0), q, rcond=None)[0]
            if np.sqrt(((small.evaluate(short, u) - q) ** 2).sum(axis=1).mean()) \
                    <= EXACT_RESIDUAL:  # (the cut modes were round-off)
                exact = (small, short)
    return _Candidate(name, u, period, closed, smoother, exact)


def _chop(amp: np.ndarray, tol: float) -> int:
    """Where a spectrum ``amp`` (per mode) reaches its plateau of round-off: the number
    of modes worth keeping (``len(amp) - 1`` if none is found).

    The rule of Chebfun's ``standardChop`` (Aurentz & Trefethen, ACM TOMS 43, 2017): on
    the envelope ``e_j = max_{k >= j} amp_k / max amp``, a plateau starts at the first
    ``j`` with ``e_{j2} / e_j > 3 (1 - log e_j / log tol)``, ``j2 = 1.25 j + 5`` (flat
    enough, the flatter the higher it lies above ``tol``); the cut is the minimum of
    ``log e_k`` tilted by a line rising by ``log(1/tol) / 3`` over ``[0, j2]``.
    """
    top = float(amp.max())
    if top == 0:
        return 0
    env = np.maximum.accumulate((amp / top)[::-1])[::-1]
    n = env.size
    for j in range(1, n):
        j2 = round(1.25 * j + 5)
        if j2 >= n:
            return n - 1
        if env[j] == 0.0:
            return j
        if env[j2] / env[j] > 3.0 * (1.0 - np.log(env[j]) / np.log(tol)):
            break
    else:
        return n - 1
    with np.errstate(divide="ignore"):
        tilted = np.log10(np.maximum(env[: j2 + 1], 1e-300)) + np.linspace(
            0.0, -np.log10(tol) / 3.0, j2 + 1)
    return int(np.argmin(tilted))


def _min_resolving(cand: _Candidate, start: float | None = None) -> float:
    """The smallest smoothing length (normalised, on the ladder) that resolves the
    curvature."""
    ladder = cand.ladder if start is None else cand.ladder[cand.ladder >= start]
    for ell in ladder:
        if cand.smoothed(ell) is not None:
            return float(ell)
    return float(cand.ladder[-1])


def _choose(cand: _Candidate, smoothing: float | None, scale: float, source: str
            ) -> tuple[float, _FourierBasis | _ChebyshevBasis, np.ndarray, float | None]:
    """The smoothing length (normalised), the series of the fit and, if the smoothing
    had to be raised past the cross-validated one to resolve the curvature, the RMS
    residual at the cross-validated one (else ``None``)."""
    smoother, n, period = cand.smoother, cand.smoother.n, cand.period
    if smoothing is None or smoothing == 0:
        if cand.exact is not None:
            return 0.0, *cand.exact, None
        if smoothing == 0:
            raise CurveError(
                f"{source}: too rough to fit without smoothing: its curvature is not resolved "
                f"by its {n} points (a corner, a jump in curvature, noise, or too few points "
                f"for its bends); give a smoothing length, e.g. "
                f"{1.3 * _min_resolving(cand) * scale:.3g}, or more points")
    if smoothing is not None:
        ell = smoothing / scale
        found = cand.smoothed(ell)
        if found is None:
            need = _min_resolving(cand, start=ell)
            raise CurveError(
                f"{source}: smoothing {smoothing:.3g} is too small to resolve the curvature "
                f"with its {n} points; use about {1.3 * need * scale:.3g} or more (or give "
                "more points)")
        return ell, *found, None
    ladder = cand.ladder
    best = int(np.argmin([smoother.gcv(_lambda(e, n, period)) for e in ladder]))
    for ell in ladder[best:]:
        found = cand.smoothed(ell)
        if found is not None:
            forced = None if ell == ladder[best] else smoother.rms(
                _lambda(ladder[best], n, period))
            return float(ell), *found, forced
    raise CurveError(f"{source}: too rough to fit: its curvature is not resolved by its {n} "
                     "points at any smoothing shorter than twice its length; give more "
                     "points or check them")


def fit_curve(points: np.ndarray, *, closed: bool, smoothing: float | None = None,
              source: str = "the curve") -> FittedCurve:
    """Fit a smooth curve, in true arc length, to drawn points (see the module docstring).

    Parameters
    ----------
    points : (n, 2) array
        The curve's points in order. A closed curve's first point may be repeated
        at the end (it is dropped); repeated consecutive points are dropped.
    closed : bool
        Fit a closed (periodic) curve.
    smoothing : float, optional
        A length (input units): features shorter than it are smoothed out (for
        noisy hand-drawn or digitised points). ``None``: chosen automatically
        (none for exact samples of a smooth curve); ``0``: no smoothing.
    source : str
        Names the curve in error messages (e.g. the file).

    Raises
    ------
    CurveError
        Too few points, non-finite values, a curve too short, too rough to fit
        (its curvature is not resolved), or a fitted curve that crosses itself.
    """
    with single_threaded_blas():  # small dense problems: threads only contend
        return _fit_curve(points, closed=closed, smoothing=smoothing, source=source)


def _fit_curve(points: np.ndarray, *, closed: bool, smoothing: float | None,
               source: str) -> FittedCurve:
    p = np.asarray(points, dtype=float)
    if p.ndim != 2 or p.shape[1] != 2:
        raise CurveError(f"{source}: expected points as an (n, 2) array of x, y, got shape "
                         f"{p.shape}")
    if not np.all(np.isfinite(p)):
        i = int(np.argmin(np.isfinite(p).all(axis=1)))
        raise CurveError(f"{source}: point {i + 1} is not finite ({p[i, 0]}, {p[i, 1]}); "
                         "give finite x, y values")
    if smoothing is not None and not (np.isfinite(smoothing) and smoothing >= 0):
        raise CurveError(f"{source}: smoothing must be a length >= 0, got {smoothing}")
    extent = float(np.abs(p).max()) if p.size else 0.0
    tol = REPEAT_TOL * max(extent, 1e-300)
    if len(p) > 1:
        step = np.hypot(*np.diff(p, axis=0).T)
        p = np.concatenate([p[:1], p[1:][step > tol]])
    if closed and len(p) > 1 and np.hypot(*(p[-1] - p[0])) <= tol:
        p = p[:-1]
    n = len(p)
    if n < MIN_POINTS:
        raise CurveError(f"{source}: {n} distinct points; at least {MIN_POINTS} are needed "
                         "to fit a curve: sample it more densely")
    total = polyline_length(p, closed=closed)
    if total <= MIN_LENGTH * max(extent, 1.0):
        raise CurveError(f"{source}: the curve is too short (length {total:.3g}); "
                         "check its units and coordinates")
    reoriented = False
    if closed:
        area = 0.5 * float(np.sum(p[:, 0] * np.roll(p[:, 1], -1)
                                  - np.roll(p[:, 0], -1) * p[:, 1]))
        if area < 0:  # clockwise: reverse, keeping the first point
            p = np.concatenate([p[:1], p[:0:-1]])
            reoriented = True

    # normalised coordinates: centred, unit RMS radius
    centre = p.mean(axis=0)
    scale = float(np.sqrt(((p - centre) ** 2).sum(axis=1).mean()))
    q = (p - centre) / scale
    chords = np.hypot(*np.diff(np.vstack([q, q[:1]]) if closed else q, axis=0).T)
    period = float(chords.sum())
    chord_u = np.concatenate([[0.0], np.cumsum(chords)[: n - 1]])
    candidates = [_candidate("chord", chord_u, q, period, closed)]
    if chords.max() <= INDEX_SPREAD * chords.min():
        candidates.append(_candidate("index", np.arange(n) * (period / (n if closed else n - 1)),
                                     q, period, closed))
    cand = min(candidates, key=lambda c: c.score)
    if cand.exact is None:
        # to be smoothed: the chords of noisy points overstate the length (and so shrink
        # the smoothing asked for); take them on the points averaged over 9 neighbours
        from scipy.ndimage import uniform_filter1d

        averaged = uniform_filter1d(q, 9, axis=0, mode="wrap" if closed else "nearest")
        steps = np.hypot(*np.diff(np.vstack([averaged, averaged[:1]]) if closed else averaged,
                                  axis=0).T)
        if steps.sum() > 0:
            period = float(steps.sum())
            u = np.concatenate([[0.0], np.cumsum(steps)[: n - 1]])
            smooth_cands = [_candidate("averaged chord", u, q, period, closed)]
            local = np.convolve(chords, np.ones(9) / 9.0, mode="valid")  # noise averaged
            if local.max() <= INDEX_SPREAD * local.min():
                smooth_cands.append(_candidate(
                    "index", np.arange(n) * (period / (n if closed else n - 1)), q, period,
                    closed))
            cand = min(smooth_cands, key=lambda c: c.score)
    name = cand.name
    for correction in range(1 + PARAMETER_CORRECTIONS):
        ell, basis, coef, forced_rms = _choose(cand, smoothing, scale, source)
        scaled = coef * scale
        scaled[0] += centre  # the constant (Fourier) or T_0 (Chebyshev) term
        curve = _ParamCurve(basis, scaled)
        arc, length, foot = _arc_map(curve, p, cand.u, closed, source)
        point_s = _s_of_u(curve, arc, foot)
        if ell == 0.0 or correction == PARAMETER_CORRECTIONS:
            break
        # a smoothed fit: refit in the arc length of the points' feet on it (Hoschek's
        # parameter correction; noisy chords overstate the length and distort u)
        cand = _candidate(f"{name}, corrected", point_s / scale, q, length / scale, closed)
        name = cand.name
    dist = np.hypot(*(curve.orders(foot, (0,))[0] - p).T)
    if smoothing is None and ell > 0:
        # smoothing raised past the noise level to resolve kappa_g may move the curve by
        # little; any automatic smoothing may not move it far
        limit = (AUTO_RESIDUAL_NOISY * length if forced_rms is None else
                 min(max(AUTO_RESIDUAL * length, 5.0 * forced_rms * scale),
                     AUTO_RESIDUAL_NOISY * length))
        if dist.max() > limit:
            i = int(np.argmax(dist))
            raise CurveError(
                f"{source}: too rough to fit: resolving its curvature needs smoothing over "
                f"{ell * scale:.3g}, which moves the curve by {dist[i]:.3g} at point "
                f"{_fmt_point(p[i])} ({dist[i] / length:.2g} of its length): round the "
                f"corners or kinks there, give more points, or set the smoothing to "
                f"{ell * scale:.3g} to accept it")
    theta_series = _theta_series(curve, arc, length, source)
    fitted = FittedCurve(
        length=float(length), closed=closed, reoriented=reoriented,
        smoothing=float(ell * scale), residual_rms=float(np.sqrt(np.mean(dist ** 2))),
        residual_max=float(dist.max()), n_points=n, modes=int(basis.modes), parameter=name,
        point_s=point_s, _curve=curve, _arc=arc, theta_series=theta_series)
    _check_fitted(fitted, source)
    return fitted


def _speed(curve: _ParamCurve, u: np.ndarray) -> np.ndarray:
    d = curve.orders(u, (1,))[0]
    return np.hypot(d[:, 0], d[:, 1])


def _arc_map(curve: _ParamCurve, p: np.ndarray, u: np.ndarray, closed: bool,
             source: str) -> tuple[_ArcMap, float, np.ndarray]:
    """The arc-length map ``u(s)`` (``s = 0`` at the first point's foot), the length,
    and the feet (in ``u``) of the points on the curve."""
    period = curve.basis.period
    grid = np.linspace(0.0, period, 8 * curve.basis.size + 1)
    v = _speed(curve, grid)
    if v.min() <= 1e-6 * v.max():
        i = int(np.argmin(v))
        raise CurveError(f"{source}: too rough to fit: the fitted curve stops and turns back "
                         f"(a cusp) near {_fmt_point(curve.orders(grid[i:i + 1], (0,))[0][0])}; "
                         "smooth it there")
    if closed:
        vc = _periodic_interpolate(lambda x: _speed(curve, x)[:, None], period,
                                   scale=float(v.mean()))
        vb = _FourierBasis(period, (vc.shape[0] - 1) // 2)
        mean = float(vc[0, 0])
        ic = np.zeros_like(vc)  # the periodic part's integral, zero at u = 0
        ic[1::2, 0] = -vc[2::2, 0] / vb.omega
        ic[2::2, 0] = vc[1::2, 0] / vb.omega
        ic[0, 0] = -ic[1::2, 0].sum()

        def s_of_u(x):
            return mean * x + vb.evaluate(ic, x)[:, 0]

        length = mean * period
    else:
        try:
            ss = chebyshev_fit(lambda x: _speed(curve, x), 0.0, period,
                               what="the fit's speed").integ(lbnd=0.0)
        except TableError as exc:
            raise CurveError(f"{source}: {exc}") from None

        def s_of_u(x):
            return ss(x)

        length = float(ss(period))

    # the feet of the points: Newton on (r(u) - p) . r'(u) = 0 from their own parameter
    x = u.copy()
    for _ in range(40):
        d0, d1, d2 = curve.orders(x, (0, 1, 2))
        d0 = d0 - p
        g = (d1 * d0).sum(axis=1)
        h = (d1 * d1).sum(axis=1) + (d2 * d0).sum(axis=1)
        h = np.where(h > 0, h, (d1 * d1).sum(axis=1))
        dx = np.clip(g / h, -0.05 * period, 0.05 * period)
        x = x - dx
        if not closed:
            x = np.clip(x, 0.0, period)
        if np.max(np.abs(dx)) <= 1e-14 * period:
            break
    if closed:
        x = np.mod(x, period)

    def invert(s, start):
        y = start
        for _ in range(60):
            dy = (s_of_u(y) - s) / _speed(curve, y)
            y = y - dy
            if not closed:
                y = np.clip(y, 0.0, period)
            if np.max(np.abs(dy)) <= 1e-15 * period:
                break
        return y

    if closed:
        u0 = float(x[0])
        s0 = float(s_of_u(np.array([u0]))[0])
        rate = period / length

        def periodic(s):
            return invert(s0 + s, u0 + rate * s) - u0 - rate * s

        coef = _periodic_interpolate(lambda s: periodic(s)[:, None], length, scale=period)
        return _ArcMap(length, True, u0, rate, coef), length, x
    try:
        series = chebyshev_fit(lambda s: invert(s, s * (period / length)), 0.0, length,
                               what="u(s)")
    except TableError as exc:
        raise CurveError(f"{source}: {exc}") from None
    return _ArcMap(length, False, 0.0, 0.0, series.coef[:, None]), length, x


def _s_of_u(curve: _ParamCurve, arc: _ArcMap, foot: np.ndarray) -> np.ndarray:
    """Arc length of each foot: invert ``u(s)`` by Newton (``du/ds = 1/|r'|``)."""
    length = arc.length
    if arc.closed:
        s = np.mod((foot - arc.u0) / arc.rate, length)
    else:
        s = foot * (length / curve.basis.period)
    for _ in range(60):
        du = arc(s) - foot
        if arc.closed:
            du = np.mod(du + 0.5 * curve.basis.period, curve.basis.period) \
                - 0.5 * curve.basis.period
        ds = du * _speed(curve, arc(s))
        s = s - ds
        s = np.mod(s, length) if arc.closed else np.clip(s, 0.0, length)
        if np.max(np.abs(ds)) <= 1e-14 * length:
            break
    return s


def _theta_series(curve: _ParamCurve, arc: _ArcMap, length: float,
                  source: str) -> C.Chebyshev:
    """``theta(s)``: the tangent angle at ``s = 0`` plus the integral of ``kappa_g``."""

    def kappa(s):
        d1, d2 = curve.orders(arc(s), (1, 2))
        return _cross(d1, d2) / np.hypot(d1[:, 0], d1[:, 1]) ** 3

    t0 = curve.orders(arc(np.array([0.0])), (1,))[0][0]
    try:
        k = chebyshev_fit(kappa, 0.0, length, what="kappa_g")
    except TableError as exc:
        raise CurveError(f"{source}: {exc}") from None
    return k.integ(lbnd=0.0, k=float(np.arctan2(t0[1], t0[0])))


def _check_fitted(fitted: FittedCurve, source: str) -> None:
    """Refuse a fitted curve that crosses itself; check ``theta`` against the tangent."""
    s = np.linspace(0.0, fitted.length, max(4096, 16 * fitted.modes),
                    endpoint=not fitted.closed)
    hit = self_intersection(fitted.position(s), closed=fitted.closed, s=s)
    if hit is not None:
        s_a, s_b, point = hit
        raise CurveError(
            f"{source}: the curve crosses itself at {_fmt_point(point)}, at arc length "
            f"s = {s_a:.6g} and s = {s_b:.6g} (from its first point); a crease cannot "
            "cross itself: redraw it without the loop")
    t = fitted.tangent(s)
    th = fitted.theta(s)
    mismatch = np.abs(np.angle(np.exp(1j * th) * (t[:, 0] - 1j * t[:, 1])))
    if mismatch.max() > 1e-7:
        raise CurveError(f"{source}: too rough to fit: the fitted curve's tangent and the "
                         f"integral of its curvature disagree by {mismatch.max():.2g} rad; "
                         "smooth it or give more points")
