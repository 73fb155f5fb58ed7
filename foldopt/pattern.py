"""Several creases in one flat sheet: a family of offset creases and its strips.

The creases ``C_0 .. C_m`` are offsets of a base crease ``C_0`` along its
right normal, ``C_k(s) = f_0(s) - D_k N_0(s)`` (``0 = D_0 < D_1 < .. < D_m``):
concentric circles (the Bauhaus hat) and parallel pleats, ``docs/multi-crease.md``.
Offsets share their normal lines, so each crease's neighbour is exactly the
free edge of a sheet of constant width around that crease: the strip between
``C_k`` and ``C_k+1`` is the right side of the single-crease sheet of ``C_k``
with width ``D_k+1 - D_k`` (and the left side of ``C_k+1``'s with the same
width). Every crease is a :class:`~foldopt.crease.FlatCrease` in its own arc
length; :class:`Link` maps the edge parameter of ``C_k``'s right side (its own
arc length) to ``C_k+1``'s arc length. The ends of open creases are the common
normal lines at the base crease's ends (the sheet's straight end cuts).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.polynomial import chebyshev as C

from foldopt.crease import FlatCrease, Sheet, SheetError
from foldopt.tables import chebyshev_fit

Function = Callable[[np.ndarray], np.ndarray]


def _constant(value: float) -> Function:
    return lambda s: np.full(np.shape(s), float(value))


@dataclass(frozen=True)
class Link:
    """From ``C_k``'s right edge to ``C_k+1``: ``C_k+1``'s arc length at ``C_k``'s own
    arc length ``u`` along their common normal, ``m(u) = int (1 + d kappa_g,k) du``
    (``d`` the strip's width), and ``m'(u)``."""

    m: C.Chebyshev
    m_prime: C.Chebyshev
    closed: bool
    length: float  # of C_k+1

    def __call__(self, u: np.ndarray) -> np.ndarray:
        out = self.m(u)
        return np.mod(out, self.length) if self.closed else out


@dataclass(frozen=True)
class Pattern:
    """The flat crease pattern: creases, the sheet of each, the links between them.

    ``signs[k]`` is the fold direction the spec asks of crease ``k`` (+1: like
    crease 0, -1: the other way); ``K`` and ``gamma0`` are per crease.
    """

    creases: tuple[FlatCrease, ...]
    sheets: tuple[Sheet, ...]
    offsets: tuple[float, ...]
    links: tuple[Link, ...]
    signs: tuple[int, ...]
    K: tuple[float, ...]
    gamma0: tuple[float, ...]

    @property
    def count(self) -> int:
        return len(self.creases)

    @property
    def closed(self) -> bool:
        return self.creases[0].closed


#: Offset creases of one base made before, by distance (:func:`offset_pattern`).
OffsetCache = dict[float, FlatCrease]


def _offset_crease(base: FlatCrease, D: float, samples: int = 4097) -> FlatCrease:
    """The offset ``f_0 - D N_0`` as a crease in its own arc length."""
    s0, s1 = base.s0, base.s1
    speed = chebyshev_fit(lambda s: 1.0 + D * np.broadcast_to(base.kappa_g(s), np.shape(s)),
                          s0, s1, what="offset speed")
    arc = speed.integ(lbnd=s0)
    length = float(arc(s1))
    # the base parameter at the offset's own arc length: Newton on the series
    sigma = np.linspace(0.0, length, samples)
    s = s0 + sigma / length * (s1 - s0)
    for _ in range(50):
        step = (arc(s) - sigma) / speed(s)
        s = np.clip(s - step, s0, s1)
        if np.abs(step).max() < 1e-15 * max(1.0, length):
            break
    back = C.Chebyshev.fit(sigma, s, deg=min(samples - 1, max(16, len(speed.coef) * 4)),
                           domain=[0.0, length])

    def kappa(x: np.ndarray) -> np.ndarray:
        b = back(np.asarray(x, dtype=float))
        k0 = np.broadcast_to(base.kappa_g(b), np.shape(b))
        return k0 / (1.0 + D * k0)

    series = chebyshev_fit(kappa, 0.0, length, what="offset kappa_g")
    dseries = series.deriv()
    theta0 = float(base.theta(s0))
    start = base.position(np.array([s0]))[0] - D * np.array([-np.sin(theta0), np.cos(theta0)])
    crease = FlatCrease.from_curvature(series, dseries, 0.0, length, theta0=theta0,
                                       origin=(float(start[0]), float(start[1])),
                                       closed=base.closed)
    return crease


def offset_pattern(base: FlatCrease, spacings: Sequence[float], *, inner: float, outer: float,
                   signs: Sequence[int], K: Sequence[float], gamma0: Sequence[float],
                   offsets_made: OffsetCache | None = None) -> Pattern:
    """The pattern of ``len(spacings) + 1`` offset creases of ``base``, the first ``base``
    itself (re-parametrised from 0), ``spacings[k]`` between ``C_k`` and ``C_k+1``, with a
    band ``inner`` wide on the left of ``C_0`` and ``outer`` on the right of ``C_m``.

    ``offsets_made`` (optional): the offsets of this same ``base`` made before, by
    distance, used and filled (a pattern grown one crease at a time is built again for
    every count, and each offset costs a fit); the caller keeps one per base.

    Raises
    ------
    SheetError
        A spacing or band that is not positive, or creases that would touch: an offset
        past the base's radius of curvature on its concave side (the message names the
        creases and where).
    """
    spacings = [float(x) for x in spacings]
    if any(not d > 0 for d in spacings):
        raise SheetError(f"creases.spacing: every spacing must be > 0, got {spacings}")
    offsets = np.concatenate([[0.0], np.cumsum(spacings)])
    s = np.linspace(base.s0, base.s1, 4001)
    k0 = np.broadcast_to(base.kappa_g(s), s.shape)
    for k, D in enumerate(offsets[1:], start=1):
        reach = 1.0 + D * k0  # the offset's speed: it folds back over itself where <= 0
        if reach.min() <= 0.05:
            i = int(np.argmin(reach))
            raise SheetError(
                f"creases {k - 1} and {k}: crease {k} lies {D:.6g} from crease 0, past the "
                f"radius of curvature {1 / abs(k0[i]):.6g} of crease 0 at s = {s[i]:.6g}: the "
                f"creases touch there; make the spacing smaller or the creases fewer")
    made = {} if offsets_made is None else offsets_made
    creases = []
    for D in offsets:
        if float(D) not in made:
            made[float(D)] = _offset_crease(base, float(D))
        creases.append(made[float(D)])
    widths = [inner, *spacings, outer]
    sheets = []
    for k, crease in enumerate(creases):
        sheet = Sheet(crease, _constant(widths[k]), _constant(0.0), _constant(widths[k + 1]),
                      _constant(0.0))
        try:
            sheet.check()
        except SheetError as exc:
            raise SheetError(f"crease {k}: {exc}") from None
        sheets.append(sheet)
    links = []
    for k in range(len(creases) - 1):
        d = spacings[k]
        a = creases[k]
        speed = chebyshev_fit(lambda u, a=a, d=d: 1.0 + d * np.broadcast_to(
            a.kappa_g(u), np.shape(u)), a.s0, a.s1, what="link")
        links.append(Link(speed.integ(lbnd=a.s0), speed, a.closed, creases[k + 1].length))
    return Pattern(tuple(creases), tuple(sheets), tuple(float(D) for D in offsets),
                   tuple(links), tuple(int(x) for x in signs), tuple(float(x) for x in K),
                   tuple(float(x) for x in gamma0))
