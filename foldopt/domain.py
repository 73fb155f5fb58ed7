"""The restricted domain: how far each ruling runs inside the flat sheet.

A side of the flat sheet is bounded by the crease, its free edge
``chi(u) = f(u) + sigma w(u) N(u)`` [Badger 2019 eq. 15] and the two straight
end segments ``f(s0) -> chi(s0)``, ``f(s1) -> chi(s1)``. The ruling from
``f(s)`` runs in the flat plane along ``e = cos(beta) T + sigma sin(beta) N``
(angle ``theta + sigma beta``) and is sheet up to the first boundary point
it meets, at distance ``v_exit`` (the paper's eqs. 16-18 find the ruling
through each edge point instead; where rulings reach the edge the two agree).

The edge crossing is found by a vectorized Newton iteration on the edge
parameter ``u``, started from the ruling's own ``s``, so the cost grows like
the number of rulings; the ends are straight segments intersected in
closed form. Rulings where Newton does not settle fall back to a scan of
the edge (rare; counted in :attr:`Exits.fallbacks`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from foldopt.conventions import (
    EXIT_CLASSES,
    EXIT_CREASE,
    EXIT_EDGE,
    EXIT_END,
    EXIT_START,
    SIDES,
    SIGMAS,
    side_index,
)
from foldopt.crease import EDGE_SCAN_POINTS, Sheet

_NEWTON_STEPS = 12


@dataclass(frozen=True)
class Exits:
    """Exit of every ruling (of one side, or of both: ``side`` per ruling).

    Attributes
    ----------
    v_exit : distance along the ruling from the crease to the exit point.
    through : EXIT_EDGE, EXIT_START or EXIT_END per ruling.
    u_edge : edge parameter of the exit point (nan where it leaves by an end).
    fallback : which rulings needed the edge scan.
    dv_dbeta : d v_exit / d beta with the crease point held, by implicit
        differentiation of ``f + v e(beta) = boundary(u)``:
        ``-v cross(de/dbeta, t) / cross(e, t)``, ``t`` the boundary's tangent.
    du_dbeta : d u_edge / d beta likewise, ``-sigma v / cross(chi'(u), e)`` (0 where the
        ruling leaves by an end).
    """

    v_exit: np.ndarray
    through: np.ndarray
    u_edge: np.ndarray
    fallback: np.ndarray
    dv_dbeta: np.ndarray
    du_dbeta: np.ndarray

    @property
    def fallbacks(self) -> int:
        """How many rulings needed the edge scan."""
        return int(np.count_nonzero(self.fallback))

    def take(self, index: np.ndarray | slice) -> Exits:
        """The exits of some of the rulings."""
        return Exits(self.v_exit[index], self.through[index], self.u_edge[index],
                     self.fallback[index], self.dv_dbeta[index], self.du_dbeta[index])


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def ruling_direction(theta: np.ndarray, beta: np.ndarray, sigma: int) -> np.ndarray:
    """Unit ruling direction in the flat plane, angle ``theta + sigma beta``."""
    angle = theta + sigma * beta
    return np.stack([np.cos(angle), np.sin(angle)], axis=-1)


def edge_points(sheet: Sheet, side: np.ndarray, u: np.ndarray) -> np.ndarray:
    """``chi`` and ``chi'`` of the edges at ``u``: ``(len(u), 4)`` = x, y, x', y'
    (6 columns from a table, see below).

    ``side`` is the side index per point. From the sheet's fast table
    (accurate to ~1e-14) when it has one, else exactly. The table also gives
    ``chi''`` (columns 4, 5: x'', y''; a guide only, not checked to 1e-14).
    """
    table = sheet.edge_table
    if table is not None:
        return table(u, side)
    return _exact_edge_points(sheet, side, u)


def _exact_edge_points(sheet: Sheet, side: np.ndarray, u: np.ndarray) -> np.ndarray:
    """:func:`edge_points` evaluated exactly (never from the table)."""
    out = np.empty((u.size, 4))
    for k, name in enumerate(SIDES):
        mask = side == k
        if mask.any():
            chi, dchi = sheet.edge_and_derivative(name, u[mask])
            out[mask, :2], out[mask, 2:] = chi, dchi
    return out


def _edge_newton(sheet: Sheet, side: np.ndarray, offset: np.ndarray, ex: np.ndarray,
                 ey: np.ndarray, u: np.ndarray, *, settle: float, exact: bool = False):
    """Newton on ``g(u) = cross(chi(u), e) - cross(f, e) = 0`` (``offset = cross(f, e)``),
    ``u`` clamped to ``[s0, s1]``.

    Done when every step is below ``tol`` (1e-12 of the crease's length), or
    once the largest step is below ``settle`` and fell by 100x or more on the
    last step (quadratic convergence: the error left is ~(step)^2 / scale,
    below 1e-15). Returns ``u``, the edge ``chi, chi'`` there (to second
    order in the last step where converged, so no new evaluation: ``chi''``
    for ``chi'`` from a table; evaluated exactly, pass ``settle = tol``) and
    which rulings converged. With ``exact`` the edge is evaluated exactly,
    and again at the last ``u``.
    """
    evaluate = _exact_edge_points if exact else edge_points
    crease = sheet.crease
    s0, s1 = crease.s0, crease.s1
    tol = 1e-12 * max(1.0, crease.length)
    largest = np.inf
    du = np.zeros(u.shape)
    c = evaluate(sheet, side, u)
    for step_count in range(_NEWTON_STEPS):
        if step_count:
            c = evaluate(sheet, side, u)
        g = c[:, 0] * ey - c[:, 1] * ex - offset
        dg = c[:, 2] * ey - c[:, 3] * ex
        step = np.divide(g, dg, out=np.zeros(g.shape), where=dg != 0.0)
        if crease.closed:  # the edge is a loop: u wraps around
            u, du = crease.wrap(u - step), -step
        else:
            u_new = np.minimum(np.maximum(u - step, s0), s1)
            u, du = u_new, u_new - u
        previous, largest = largest, float(np.abs(du).max(initial=0.0))
        if largest <= tol or (largest <= settle and largest <= 0.01 * previous):
            break
    converged = np.abs(du) <= (settle if largest <= settle else tol)
    if exact:
        return u, evaluate(sheet, side, u), converged
    if c.shape[1] >= 6:
        c = c[:, :4] + du[:, None] * c[:, 2:]
    else:
        c = c.copy()
        c[:, :2] += du[:, None] * c[:, 2:]
    if not converged.all():
        c = np.where(converged[:, None], c, edge_points(sheet, side, u)[:, :4])
    return u, c, converged


def _edge_scan(sheet: Sheet, side: int, start: np.ndarray, e: np.ndarray, min_v: float):
    """First crossing of each ray with the edge of side ``side``, on a fine polyline
    of the edge.

    Used only for the few rulings where Newton does not settle; then polished
    by Newton (:func:`_edge_newton`) from the crossing found.
    """
    s0, s1 = sheet.crease.s0, sheet.crease.s1
    grid = np.linspace(s0, s1, EDGE_SCAN_POINTS)
    name = SIDES[side]
    rel = sheet.edge_polyline[side][None, :, :] - start[:, None, :]  # (m, M, 2)
    g = _cross(rel, e[:, None, :])
    along = np.einsum("imk,ik->im", rel, e)
    cross_sign = (np.sign(g[:, :-1]) != np.sign(g[:, 1:])) | (g[:, :-1] == 0)
    denom = g[:, :-1] - g[:, 1:]
    frac = g[:, :-1] / np.where(denom == 0, 1.0, denom)
    v = along[:, :-1] + frac * (along[:, 1:] - along[:, :-1])
    v = np.where(cross_sign & (v > min_v), v, np.inf)
    j = np.argmin(v, axis=1)
    rows = np.arange(len(start))
    v_out = v[rows, j]
    u_out = np.where(np.isfinite(v_out), grid[j] + frac[rows, j] * (grid[1] - grid[0]), np.nan)
    hit = np.isfinite(v_out)
    if hit.any():
        sh, eh = start[hit], e[hit]
        offset = sh[:, 0] * eh[:, 1] - sh[:, 1] * eh[:, 0]
        u_new, c, ok = _edge_newton(sheet, np.full(sh.shape[0], side), offset, eh[:, 0],
                                    eh[:, 1], u_out[hit], settle=0.0, exact=True)
        g = _cross(c[:, :2] - sh, eh)
        ok &= np.abs(g) <= 1e-9 * max(1.0, float(np.max(np.abs(sheet.width(name, u_new)))))
        v_new = np.einsum("ij,ij->i", c[:, :2] - sh, eh)
        good = ok & (np.abs(v_new - v_out[hit]) < 1e-3 * max(1.0, sheet.crease.length))
        u_out[np.flatnonzero(hit)[good]] = u_new[good]
        v_out[np.flatnonzero(hit)[good]] = v_new[good]
    return u_out, v_out


def _end_hits(origin: np.ndarray, ex: np.ndarray, ey: np.ndarray, ends: np.ndarray,
              span: np.ndarray, min_v: float) -> np.ndarray:
    """Distance along each ray to the two end segments ``ends[k] -> ends[k] + span[:, k]``,
    ``(n, 2)`` (inf where it misses): ``origin + v e = end + mu span`` with ``0 <= mu <= 1``."""
    ax, ay = span[..., 0], span[..., 1]
    ex, ey = ex[:, None], ey[:, None]
    denom = ex * ay - ey * ax
    rel = ends[None] - origin[:, None]  # (n, 2 ends, 2)
    rx, ry = rel[..., 0], rel[..., 1]
    with np.errstate(divide="ignore", invalid="ignore"):
        v = (rx * ay - ry * ax) / denom
        mu = (rx * ey - ry * ex) / denom
    hit = (np.abs(denom) > 1e-14) & (mu >= -1e-12) & (mu <= 1 + 1e-12) & (v > min_v)
    return np.where(hit, v, np.inf)


def _first_guess(c: np.ndarray, s: np.ndarray, fx: np.ndarray, fy: np.ndarray,
                 ex: np.ndarray, ey: np.ndarray, offset: np.ndarray, s0: float,
                 s1: float, *, closed: bool = False) -> np.ndarray:
    """Where each ruling from ``f(s)`` along ``e`` first meets a model of the edge at ``s``.

    ``c``: ``chi``, ``chi'`` (and ``chi''``, from a table built with second
    derivatives) at ``s``, per ruling. With ``chi''`` the model is the edge's
    osculating circle at ``chi(s)``: the ray's first crossing with it, mapped
    back to ``u`` by the arc length, is exact for a circular edge (a circular
    crease of constant width) and second-order accurate otherwise. Where
    there is no ``chi''``, the circle is nearly straight, the ray misses it,
    or the crossing lies more than a quarter turn away or beyond an end of
    the crease (Newton from there can bounce between the ends): the tangent
    line (Newton's first step, ``s - g / g'``). On a ``closed`` crease ``u``
    wraps around instead of stopping at the ends.
    """
    g = c[:, 0] * ey - c[:, 1] * ex - offset
    dg = c[:, 2] * ey - c[:, 3] * ex
    u = s - np.divide(g, dg, out=np.zeros(g.shape), where=dg != 0.0)
    if c.shape[1] >= 6:
        px, py, dx, dy = c[:, 0], c[:, 1], c[:, 2], c[:, 3]
        bend = dx * c[:, 5] - dy * c[:, 4]  # cross(chi', chi'')
        speed2 = dx * dx + dy * dy
        # centre C = chi + N_e / kappa_e = chi + (-chi'_y, chi'_x) speed^2 / bend
        fac = np.divide(speed2, bend, out=np.zeros(bend.shape), where=bend != 0.0)
        cx, cy = px - dy * fac, py + dx * fac
        qx, qy = fx - cx, fy - cy
        b = qx * ex + qy * ey
        gap = qx * qx + qy * qy - speed2 * fac * fac  # |f - C|^2 - R^2
        root = np.sqrt(np.maximum(b * b - gap, 0.0))
        v = np.where(gap > 0.0, -b - root, -b + root)  # the first crossing ahead
        hx, hy = fx + v * ex - cx, fy + v * ey - cy
        rx, ry = px - cx, py - cy
        turn = np.arctan2(rx * hy - ry * hx, rx * hx + ry * hy)  # from chi(s), about C
        # the curvature radius against the crease's length: nearly straight is linear
        curved = np.abs(bend) * (s1 - s0) > 1e-6 * speed2 * np.sqrt(speed2)
        u_circle = s + turn * fac
        use = curved & (b * b >= gap) & (v > 0.0) & (np.abs(turn) <= 0.5 * np.pi)
        if not closed:
            use &= (u_circle > s0) & (u_circle < s1)
        u = np.where(use, u_circle, u)
    if closed:
        return s0 + np.mod(u - s0, s1 - s0)
    return np.minimum(np.maximum(u, s0), s1)


def _edge_crossings(sheet: Sheet, side: np.ndarray, s: np.ndarray, start: np.ndarray,
                    ex: np.ndarray, ey: np.ndarray, edge_at_s: np.ndarray, min_v: float):
    """Where each ruling first crosses its side's free edge between the ends:
    ``u``, ``v`` (nan / inf where it does not), the edge's tangent there, and
    which rulings needed the scan.

    Newton (:func:`_edge_newton`) from :func:`_first_guess`; Newton pinned at
    an end means the edge is not crossed between the ends (a closed crease
    has none: its edge parameter wraps around); anything else unsettled is
    scanned (a Newton still cycling when it stops at an end
    counts as pinned: seen only for rulings that would cross the crease again,
    which the model leaves out, and scanning them all made wild trial folds
    10x slower).
    """
    crease = sheet.crease
    s0, s1 = crease.s0, crease.s1
    tol = 1e-12 * max(1.0, crease.length)
    settle = 1e-9 * max(1.0, crease.length) if sheet.edge_table is not None else tol
    fx, fy = start[:, 0], start[:, 1]
    offset = fx * ey - fy * ex  # cross(f(s), e)
    u = _first_guess(edge_at_s, s, fx, fy, ex, ey, offset, s0, s1, closed=crease.closed)
    u, c, converged = _edge_newton(sheet, side, offset, ex, ey, u, settle=settle)
    rel_x, rel_y = c[:, 0] - fx, c[:, 1] - fy
    ok = converged & (np.abs(rel_x * ey - rel_y * ex) <= 1e-9 * max(1.0, sheet.max_width))
    v_edge = rel_x * ex + rel_y * ey
    interior = np.ones(u.shape, dtype=bool) if crease.closed else (u > s0) & (u < s1)
    edge_ok = ok & (v_edge > min_v) & interior
    retry = interior & ~ok
    v_edge = np.where(edge_ok, v_edge, np.inf)
    u = np.where(edge_ok, u, np.nan)
    tangent = c[:, 2:]
    if retry.any():
        e = np.stack([ex, ey], axis=-1)
        tangent = tangent.copy()
        for k, name in enumerate(SIDES):
            again = retry & (side == k)
            if again.any():
                u_scan, v_scan = _edge_scan(sheet, k, start[again], e[again], min_v)
                u[again], v_edge[again] = u_scan, v_scan
                hit = np.isfinite(u_scan)
                if hit.any():
                    idx = np.flatnonzero(again)[hit]
                    tangent[idx] = sheet.edge_and_derivative(name, u_scan[hit])[1]
    return u, v_edge, tangent, retry


def _crease_crossings(sheet: Sheet, side: np.ndarray, s: np.ndarray, start: np.ndarray,
                      ex: np.ndarray, ey: np.ndarray, min_v: float):
    """On a closed crease, where each ruling would meet its own crease again: ``u`` and
    ``v`` (nan / inf where it does not before the far side).

    A ruling into the concave side of the crease (``sigma kappa_g > 0``) runs
    along a chord of the crease's osculating circle, ``u ~ s + 2 beta / kappa_g``
    (``beta`` from the tangent): Newton on ``cross(f(u) - f(s), e) = 0`` from
    there. Such a ruling, if it does not reach the edge first, would cross into
    the other side: outside the model of one crease (the exit class says so,
    and a converged fold has none). Rulings into the convex side, and chords
    Newton does not close, are taken not to meet the crease.
    """
    crease = sheet.crease
    sigma = np.asarray(SIGMAS, dtype=float)[side]
    theta, _ = crease.evaluate_fast(s)  # its table, where it has one
    k = np.broadcast_to(crease.kappa_g(s), s.shape).astype(float)
    # the turn of the ray from the tangent, towards the side: sigma beta in (0, pi)
    turn = np.arctan2(np.cos(theta) * ey - np.sin(theta) * ex,
                      np.cos(theta) * ex + np.sin(theta) * ey)
    concave = (sigma * k > 0) & (sigma * turn > 0)
    u = np.full(s.shape, np.nan)
    v = np.full(s.shape, np.inf)
    if not concave.any():
        return u, v
    idx = np.flatnonzero(concave)
    fx, fy = start[idx, 0], start[idx, 1]
    exi, eyi = ex[idx], ey[idx]
    x = crease.wrap(s[idx] + 2.0 * turn[idx] / k[idx])
    tol = 1e-12 * max(1.0, crease.length)
    for _ in range(_NEWTON_STEPS):
        th, f = crease.evaluate_fast(x)
        g = (f[:, 0] - fx) * eyi - (f[:, 1] - fy) * exi
        dg = np.cos(th) * eyi - np.sin(th) * exi
        step = np.divide(g, dg, out=np.zeros(g.shape), where=dg != 0.0)
        x = crease.wrap(x - step)
        if np.abs(step).max(initial=0.0) <= tol:
            break
    _, f = crease.evaluate_fast(x)
    rx, ry = f[:, 0] - fx, f[:, 1] - fy
    along = rx * exi + ry * eyi
    hit = ((np.abs(rx * eyi - ry * exi) <= 1e-9 * max(1.0, crease.length)) & (along > min_v)
           & (np.abs(crease.wrap(x - s[idx] + 0.5 * crease.length) - crease.s0
                     - 0.5 * crease.length) > 1e-9 * crease.length))
    u[idx[hit]] = x[hit]
    v[idx[hit]] = along[hit]
    return u, v


def _rulings_on_ends(sheet: Sheet, side: np.ndarray, s: np.ndarray, ex: np.ndarray,
                     ey: np.ndarray, theta_s: np.ndarray, min_v: float):
    """Rulings that start on an end: pointing out of the sheet they have no length;
    running along the end segment they are that segment. ``None`` if no ruling
    starts on an end, else ``(out_start, out_end, on_start, on_end)`` masks."""
    s0, s1 = sheet.crease.s0, sheet.crease.s1
    first = np.abs(s - s0) <= min_v
    last = np.abs(s - s1) <= min_v
    if not (first.any() or last.any()):
        return None
    tangential = ex * np.cos(theta_s) + ey * np.sin(theta_s)
    along_tol = 1e-9
    along = np.abs(tangential) <= along_tol
    return (first & (tangential < -along_tol), last & (tangential > along_tol),
            first & along, last & along)


def exits(sheet: Sheet, side: np.ndarray, s: np.ndarray, beta: np.ndarray, theta: np.ndarray,
          start: np.ndarray, *, theta_s: np.ndarray | None = None,
          edge_at_s: np.ndarray | None = None) -> Exits:
    """Where each ruling leaves the flat sheet [eqs. 15-18], all rulings of both sides in
    one vectorized pass.

    Parameters
    ----------
    side : side index per ruling (0 left, 1 right).
    s, beta, theta : crease point, ruling angle and the tangent angle used for
        the ruling direction (angle ``theta + sigma beta``).
    start : the crease point ``f(s)``, ``(n, 2)``.
    theta_s : the crease's own tangent angle at ``s`` (default ``theta``).
    edge_at_s : optional, :func:`edge_points` at ``(side, s)`` when already known
        (they do not depend on the fold).
    """
    crease = sheet.crease
    sigma = np.asarray(SIGMAS, dtype=float)[side]
    angle = theta + sigma * beta
    ex, ey = np.cos(angle), np.sin(angle)
    min_v = 1e-12 * max(1.0, crease.length)
    if edge_at_s is None:
        edge_at_s = edge_points(sheet, side, s)
    u, v_edge, tangent, retry = _edge_crossings(sheet, side, s, start, ex, ey, edge_at_s,
                                                min_v)
    # the two straight ends, both at once; the first boundary met is the exit
    # (on a tie the edge, then the start end: argmin takes the first). A closed
    # crease has no ends.
    distances = np.full((s.size, len(EXIT_CLASSES)), np.inf)
    distances[:, EXIT_EDGE] = v_edge
    on_ends = span = u_crease = None
    if crease.closed:
        u_crease, distances[:, EXIT_CREASE] = _crease_crossings(sheet, side, s, start, ex, ey,
                                                                min_v)
    else:
        ends, span = sheet.end_segments
        span = span[side]  # (n, 2 ends, 2): chi(s_end) - f(s_end)
        distances[:, [EXIT_START, EXIT_END]] = _end_hits(start, ex, ey, ends, span, min_v)
        on_ends = _rulings_on_ends(sheet, side, s, ex, ey,
                                   theta if theta_s is None else theta_s, min_v)
    through = distances.argmin(axis=1)
    v_exit = distances.min(axis=1)
    fixed = None
    if on_ends is not None:
        out_start, out_end, on_start, on_end = on_ends
        out, on = out_start | out_end, on_start | on_end
        fixed = out | on
        widths = sheet.end_widths[side]
        v_exit = np.where(out, 0.0, v_exit)
        v_exit = np.where(on_start, widths[:, 0], np.where(on_end, widths[:, 1], v_exit))
        through = np.where(out_start, EXIT_START, np.where(out_end, EXIT_END, through))
        through = np.where(on, EXIT_EDGE, through)  # it meets the edge at the corner
        u = np.where(on_start, crease.s0, np.where(on_end, crease.s1, u))
    edge = through == EXIT_EDGE
    u = np.where(edge, u, np.nan)
    # a ray that meets nothing cannot happen in a closed region; keep it finite
    v_exit = np.where(np.isfinite(v_exit), v_exit, 0.0)
    # d v_exit / d beta: the boundary's tangent at each exit point; e_beta = sigma (-e_y, e_x)
    if span is not None:
        tangent = np.where(edge[:, None], tangent,
                           np.where((through == EXIT_START)[:, None], span[:, 0], span[:, 1]))
    if u_crease is not None:
        again = through == EXIT_CREASE
        if again.any():
            theta_u = crease.theta(np.where(again, u_crease, s))
            tangent = np.where(again[:, None], np.stack([np.cos(theta_u), np.sin(theta_u)],
                                                        axis=-1), tangent)
    tx, ty = tangent[:, 0], tangent[:, 1]
    cross_et = ex * ty - ey * tx
    dv = v_exit * sigma * (ey * ty + ex * tx) / cross_et
    bad = ~np.isfinite(dv)
    dv = np.where(bad if fixed is None else bad | fixed, 0.0, dv)
    # d u_edge / d beta: cross(chi' du - v e_beta - dv e, e) = 0, e_beta = sigma e_perp
    du = np.where(edge & ~bad, sigma * v_exit / np.where(bad, 1.0, cross_et), 0.0)
    return Exits(v_exit, through.astype(np.int8), u, retry, dv, du)


def ruling_exits(
    sheet: Sheet,
    side: str,
    s: np.ndarray,
    beta: np.ndarray,
    *,
    theta: np.ndarray | None = None,
) -> Exits:
    """Where each ruling of ``side`` leaves the flat sheet.

    Parameters
    ----------
    sheet : Sheet
        Crease, widths and edges.
    side : "left" or "right"
    s : array
        Crease points the rulings start from.
    beta : array
        Ruling angles in (0, pi) at ``s``.
    theta : array, optional
        Tangent angle at ``s`` (computed from the crease if omitted).
    """
    k = side_index(side)
    s = np.asarray(s, dtype=float)
    theta_s, start = sheet.crease.evaluate(s)
    theta = theta_s if theta is None else np.asarray(theta, dtype=float)
    rows = np.full(s.shape, k, dtype=np.intp)
    with np.errstate(all="ignore"):
        return exits(sheet, rows, s, np.asarray(beta, dtype=float), theta, start,
                     theta_s=theta_s)
