"""The ruling kernel compiled with numba: the same chain as :mod:`foldopt.kernel`, one
loop over the points instead of ~500 numpy calls.

:mod:`foldopt.kernel` stays the reference (and the fallback: no numba installed, or
``FOLDOPT_KERNEL=numpy``); every formula here is a transcription of one there, in the
same order of operations, so that the two agree to round-off (tested to 1e-12 relative
on random points, values and derivatives, and on the energies and gradients of the
shipped configs). Import this module only through :func:`foldopt.kernel.compiled`
(numba's own import costs about as much as numpy's).

What is compiled:

- :func:`rulings`: :func:`foldopt.kernel.rulings` with the same inputs and outputs
  (fields [eqs. 3, 7, 13], exits through the edge and the ends [eqs. 15-18] with the
  edge Newton on the sheet's table and the edge scan where it does not settle, ruling
  length [eq. 19], density [eq. 23], ``Upsilon`` [eq. 11] and every derivative);
- :class:`FusedEnergy`: what :meth:`foldopt.energy.EnergyModel.evaluate` does per
  evaluation (the local inputs, the corner breakpoints, the panels, the kernel, the
  sums per side, the crease energy [eq. 20] and the chain rule through the basis) in
  one call.

Anything the compiled code does not cover (no table for the sheet, a closed crease, a
basis other than Legendre or Fourier, a corner bracket across an inflection) is handed
back to the numpy code, for that call only: the results are the same either way.

Compilation is cached (``cache=True``): next to this file in ``__pycache__`` where
that is writable, else in numba's user-wide cache directory (``NUMBA_CACHE_DIR``
overrides both).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from foldopt.conventions import EXIT_EDGE, EXIT_END, EXIT_START, SIDES
from foldopt.crease import Sheet
from foldopt.discretisation import POINT_FIELDS, Points
from foldopt.domain import _NEWTON_STEPS, Exits
from foldopt.fields import KAPPA_N_FLOOR, CreaseFields, SideFieldDerivatives, SideFields
from foldopt.kernel import UPSILON_FLOOR, Rulings
from foldopt.kernel import rulings as numpy_rulings

_JIT = {"cache": True, "error_model": "numpy", "nogil": True}

#: Rows of the kernel's float output, per point (the derivatives by the four
#: intermediates of :data:`foldopt.fields.INTERMEDIATES`, then by the five local inputs).
OUT_ROWS = ("kappa_n", "kappa_n_prime", "tau_side", "beta", "sin_beta", "cos_beta",
            "beta_prime", "inv_v0", "kappa_p", "kappa_p_sq_sin_beta", "v_exit", "u_edge",
            "dv_dbeta", "length", "density", "upsilon", "du_dbeta")
_O = {name: i for i, name in enumerate(OUT_ROWS)}
(O_KN, O_KNP, O_TS, O_BETA, O_SIN, O_COS, O_BP, O_INV_V0, O_KP, O_KP2, O_V, O_U, O_DV,
 O_LENGTH, O_DENSITY, O_UPSILON, O_DU) = range(len(OUT_ROWS))
D_BETA, D_INV_V0, D_KP2, D_KP = (len(OUT_ROWS) + 4 * j for j in range(4))
D_DENSITY, D_UPSILON = len(OUT_ROWS) + 16, len(OUT_ROWS) + 21
N_OUT = len(OUT_ROWS) + 26

_P = {name: i for i, name in enumerate(POINT_FIELDS)}
(P_S, P_SIGMA, P_WEIGHT, P_KG, P_KGP, P_THETA, P_FX, P_FY, P_CHI_X, P_CHI_Y, P_CHI_XS,
 P_CHI_YS, P_CHI_XSS, P_CHI_YSS) = (_P[name] for name in POINT_FIELDS)

#: The rows of :data:`~foldopt.discretisation.POINT_FIELDS` filled from the sheet table,
#: in the order of :attr:`SheetData.point_cols`.
_POINT_ROWS = np.array([P_THETA, P_FX, P_FY, P_KG, P_KGP, P_CHI_X, P_CHI_Y, P_CHI_XS,
                        P_CHI_YS, P_CHI_XSS, P_CHI_YSS], dtype=np.int64)

#: Status of a fused evaluation: done, or what sends it back to the numpy code.
DONE, ACROSS_INFLECTION = 0, 1


# --------------------------------------------------------------------------------------
# Tables and bases
# --------------------------------------------------------------------------------------

@njit(**_JIT)
def _cell(u, t0, inv_h, cells, row):
    """The flat table row and the local ``t`` of ``u`` (:class:`foldopt.tables.HermiteTable`)."""
    x = (u - t0) * inv_h
    if x != x:
        i = 0
    else:
        i = int(x) if abs(x) < 2e9 else (cells - 1 if x > 0 else 0)
    if i > cells - 1:
        i = cells - 1
    if i < 0:
        i = 0
    return i + row * cells, x - i


@njit(**_JIT)
def _table(coef, i, t, col):
    """One column of a :class:`~foldopt.tables.HermiteTable` at cell ``i``, local ``t``."""
    t2 = t * t
    t4 = t2 * t2
    return (coef[i, 0, col] + t * coef[i, 1, col] + t2 * coef[i, 2, col]
            + t2 * t * coef[i, 3, col] + t4 * coef[i, 4, col] + t4 * t * coef[i, 5, col])


@njit(**_JIT)
def _vander(kind, p0, p1, size, s, out):
    """Basis functions at ``s`` into ``out`` (``(len(s), size)``): Legendre (``kind`` 0,
    ``p0, p1 = s0, s1``) or Fourier (1, ``p0 = s0``, ``p1 = omega``), as
    :meth:`foldopt.basis.LegendreBasis.vander` and :meth:`~foldopt.basis.FourierBasis.vander`."""
    for i in range(s.size):
        if kind == 0:
            t = 2.0 * (s[i] - p0) / (p1 - p0) - 1.0
            out[i, 0] = 1.0
            if size > 1:
                out[i, 1] = t
            for j in range(2, size):
                v = ((2.0 * j - 1.0) * t) * out[i, j - 1]
                v -= (j - 1) * out[i, j - 2]
                out[i, j] = v / j
        else:
            u = p1 * (s[i] - p0)
            out[i, 0] = 1.0
            if size > 1:
                c1, s1 = math.cos(u), math.sin(u)
                out[i, 1], out[i, 2] = c1, s1
                for k in range(2, (size - 1) // 2 + 1):
                    ck, sk = out[i, 2 * k - 3], out[i, 2 * k - 2]
                    out[i, 2 * k - 1] = ck * c1 - sk * s1
                    out[i, 2 * k] = sk * c1 + ck * s1


# --------------------------------------------------------------------------------------
# The kernel
# --------------------------------------------------------------------------------------

@njit(**_JIT)
def _fields(side, data, values, derivatives, out):
    """Crease and side fields and their derivatives (:mod:`foldopt.fields`) at every point;
    returns the ruling directions ``ex, ey``."""
    n = side.size
    ex = np.empty(n)
    ey = np.empty(n)
    for i in range(n):
        sigma = data[P_SIGMA, i]
        kg, kgp = data[P_KG, i], data[P_KGP, i]
        tau, tau_p = values[0, i], values[1, i]
        gamma, gamma_p, gamma_pp = values[2, i], values[3, i], values[4, i]
        # crease_fields_from_values
        half = 0.5 * gamma
        tan_half = math.tan(half)
        cos_half = math.cos(half)
        kn = kg * tan_half
        knp = kgp * tan_half + kg * 0.5 * gamma_p / (cos_half * cos_half)
        # ruling_angle
        ts = tau + 0.5 * sigma * gamma_p
        tsp = tau_p + 0.5 * sigma * gamma_pp
        r2 = kn * kn + ts * ts
        degenerate = r2 < 1e-300
        if degenerate:
            r2 = 1.0
        sign = 1.0 if kn >= 0.0 else -1.0
        r = math.sqrt(r2)
        abs_kn = abs(kn)
        sin_b = abs_kn / r
        cos_b = sign * ts / r
        bp = (ts * knp - tsp * kn) / r2
        if degenerate:
            sin_b, cos_b, bp = 1.0, 0.0, 0.0
        # side_fields
        kn_floor = max(abs_kn, KAPPA_N_FLOOR)
        sin_floor = max(sin_b, KAPPA_N_FLOOR)
        kappa_p = r2 / (sign * kn_floor)
        kp2 = r2 * r / kn_floor
        if degenerate:
            kappa_p, kp2 = 0.0, 0.0
        beta = math.atan2(sin_b, cos_b)
        inv_v0 = (sigma * kg + bp) / sin_floor
        out[0, i], out[1, i], out[2, i], out[3, i] = kn, knp, ts, beta
        out[4, i], out[5, i], out[6, i], out[7, i] = sin_b, cos_b, bp, inv_v0
        out[8, i], out[9, i] = kappa_p, kp2
        angle = data[P_THETA, i] + sigma * beta
        ex[i] = math.cos(angle)
        ey[i] = math.sin(angle)
        if derivatives:
            inv_r2 = 0.0 if degenerate else 1.0 / r2
            numer = ts * knp - tsp * kn
            bp_kn = -(tsp + 2.0 * kn * numer * inv_r2) * inv_r2
            bp_ts = (knp - 2.0 * ts * numer * inv_r2) * inv_r2
            inv_r3 = inv_r2 / r
            sin_kn = sign * ts * ts * inv_r3
            sin_ts = -abs_kn * ts * inv_r3
            held = 0.0 if sin_b < KAPPA_N_FLOOR else inv_v0 / sin_floor
            p_held = 0.0 if abs_kn < KAPPA_N_FLOOR else kp2 / kn_floor
            three_r = 3.0 * r / kn_floor
            if degenerate:
                three_r, p_held = three_r * 0.0, p_held * 0.0
            out[D_BETA, i] = ts * inv_r2
            out[D_BETA + 1, i] = 0.0
            out[D_BETA + 2, i] = -kn * inv_r2
            out[D_BETA + 3, i] = 0.0
            out[D_INV_V0, i] = bp_kn / sin_floor - held * sin_kn
            out[D_INV_V0 + 1, i] = ts * inv_r2 / sin_floor
            out[D_INV_V0 + 2, i] = bp_ts / sin_floor - held * sin_ts
            out[D_INV_V0 + 3, i] = -kn * inv_r2 / sin_floor
            out[D_KP2, i] = three_r * kn - p_held * sign
            out[D_KP2 + 1, i] = 0.0
            out[D_KP2 + 2, i] = three_r * ts
            out[D_KP2 + 3, i] = 0.0
            # kappa_p = r^2 / kappa_n (signed; |kappa_n| held where floored)
            ratio = ts / (sign * kn_floor)
            kp_kn = 0.0 if abs_kn < KAPPA_N_FLOOR else 1.0 - ratio * ratio
            kp_ts = 2.0 * ratio
            if degenerate:
                kp_kn, kp_ts = kp_kn * 0.0, kp_ts * 0.0
            out[D_KP, i] = kp_kn
            out[D_KP + 1, i] = 0.0
            out[D_KP + 2, i] = kp_ts
            out[D_KP + 3, i] = 0.0
    return ex, ey


@njit(**_JIT)
def _first_guess(data, i, fx, fy, ex, ey, offset, s0, s1):
    """:func:`foldopt.domain._first_guess` for one ruling (an open crease)."""
    s = data[P_S, i]
    px, py = data[P_CHI_X, i], data[P_CHI_Y, i]
    dx, dy = data[P_CHI_XS, i], data[P_CHI_YS, i]
    g = px * ey - py * ex - offset
    dg = dx * ey - dy * ex
    u = s - (g / dg if dg != 0.0 else 0.0)
    bend = dx * data[P_CHI_YSS, i] - dy * data[P_CHI_XSS, i]
    speed2 = dx * dx + dy * dy
    fac = speed2 / bend if bend != 0.0 else 0.0
    cx, cy = px - dy * fac, py + dx * fac
    qx, qy = fx - cx, fy - cy
    b = qx * ex + qy * ey
    gap = qx * qx + qy * qy - speed2 * fac * fac
    root = math.sqrt(max(b * b - gap, 0.0))
    v = -b - root if gap > 0.0 else -b + root
    hx, hy = fx + v * ex - cx, fy + v * ey - cy
    rx, ry = px - cx, py - cy
    turn = math.atan2(rx * hy - ry * hx, rx * hx + ry * hy)
    curved = abs(bend) * (s1 - s0) > 1e-6 * speed2 * math.sqrt(speed2)
    u_circle = s + turn * fac
    if (curved and b * b >= gap and v > 0.0 and abs(turn) <= 0.5 * math.pi
            and u_circle > s0 and u_circle < s1):
        u = u_circle
    return min(max(u, s0), s1)


@njit(**_JIT)
def _sign(x):
    return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else 0.0)


@njit(**_JIT)
def _edge_scan(k, fx, fy, exi, eyi, scan, coef, t0, inv_h, cells, cols, geo, min_v):
    """:func:`foldopt.domain._edge_scan` for one ruling of side ``k``: its first crossing
    with the polyline ``scan[k]`` of the edge at ``np.linspace(s0, s1, m)`` (the exact
    edge, as the numpy code's), polished by Newton to 1e-12 of the length;
    ``(u, v, chi'_x, chi'_y)`` (nan, inf where it misses). The numpy code polishes on
    the exact edge, this one on the sheet's table (accurate to ~1e-14 of the edge's
    scale; the tangent from the table too), and it accepts the polished point where the
    ray passes within 1e-9 of the sheet's largest width (the numpy code: of the largest
    width at the polished points)."""
    m = scan.shape[1]
    step_s = (geo[1] - geo[0]) / (m - 1)  # the grid np.linspace(s0, s1, m) of the polyline
    best, u_out = np.inf, np.nan
    rx0, ry0 = scan[k, 0, 0] - fx, scan[k, 0, 1] - fy
    g0 = rx0 * eyi - ry0 * exi
    a0 = rx0 * exi + ry0 * eyi
    for j in range(m - 1):
        rx1, ry1 = scan[k, j + 1, 0] - fx, scan[k, j + 1, 1] - fy
        g1 = rx1 * eyi - ry1 * exi
        a1 = rx1 * exi + ry1 * eyi
        if _sign(g0) != _sign(g1) or g0 == 0.0:
            denom = g0 - g1
            frac = g0 / (denom if denom != 0.0 else 1.0)
            v = a0 + frac * (a1 - a0)
            if v > min_v and v < best:
                best, u_out = v, (j * step_s + geo[0]) + frac * ((step_s + geo[0]) - geo[0])
        g0, a0 = g1, a1
    if not math.isfinite(best):
        return np.nan, np.inf, np.nan, np.nan
    s0, s1, length, max_width = geo[0], geo[1], geo[2], geo[3]
    tol = 1e-12 * max(1.0, length)
    offset = fx * eyi - fy * exi
    u, du = u_out, 0.0
    for _ in range(_NEWTON_STEPS):
        row, t = _cell(u, t0, inv_h, cells, k)
        g = _table(coef, row, t, cols[0]) * eyi - _table(coef, row, t, cols[1]) * exi - offset
        dg = _table(coef, row, t, cols[2]) * eyi - _table(coef, row, t, cols[3]) * exi
        step = g / dg if dg != 0.0 else 0.0
        u_new = min(max(u - step, s0), s1)
        du = u_new - u
        u = u_new
        if abs(du) <= tol:
            break
    row, t = _cell(u, t0, inv_h, cells, k)
    cx, cy = _table(coef, row, t, cols[0]), _table(coef, row, t, cols[1])
    rel_x, rel_y = cx - fx, cy - fy
    v_new = rel_x * exi + rel_y * eyi
    if (abs(du) <= tol and abs(rel_x * eyi - rel_y * exi) <= 1e-9 * max(1.0, max_width)
            and abs(v_new - best) < 1e-3 * max(1.0, length)):
        u_out, best = u, v_new
    row, t = _cell(u_out, t0, inv_h, cells, k)
    return u_out, best, _table(coef, row, t, cols[2]), _table(coef, row, t, cols[3])


@njit(**_JIT)
def _exits(side, data, ex, ey, coef, t0, inv_h, cells, cols, geo, ends, span, widths, scan,
           out, through, fallback):
    """:func:`foldopt.domain.exits` of an open crease with a sheet table: the edge Newton
    (all rulings in step, as :func:`foldopt.domain._edge_newton`), the edge scan
    (:func:`_edge_scan`) for the rulings where it does not settle, the ends in closed
    form, rulings on an end."""
    s0, s1, length, max_width = geo[0], geo[1], geo[2], geo[3]
    n = side.size
    min_v = 1e-12 * max(1.0, length)
    tol = min_v
    settle = 1e-9 * max(1.0, length)
    u = np.empty(n)
    du = np.zeros(n)
    offset = np.empty(n)
    c = np.empty((n, 6))
    for i in range(n):
        fx, fy = data[P_FX, i], data[P_FY, i]
        offset[i] = fx * ey[i] - fy * ex[i]
        u[i] = _first_guess(data, i, fx, fy, ex[i], ey[i], offset[i], s0, s1)
    largest = np.inf
    for _ in range(12):
        previous = largest
        largest = 0.0
        for i in range(n):
            row, t = _cell(u[i], t0, inv_h, cells, side[i])
            for k in range(6):
                c[i, k] = _table(coef, row, t, cols[k])
            g = c[i, 0] * ey[i] - c[i, 1] * ex[i] - offset[i]
            dg = c[i, 2] * ey[i] - c[i, 3] * ex[i]
            step = g / dg if dg != 0.0 else 0.0
            u_new = min(max(u[i] - step, s0), s1)
            du[i] = u_new - u[i]
            u[i] = u_new
            largest = max(largest, abs(du[i]))
        if largest <= tol or (largest <= settle and largest <= 0.01 * previous):
            break
    limit = settle if largest <= settle else tol
    any_on_end = False
    for i in range(n):
        s = data[P_S, i]
        if abs(s - s0) <= min_v or abs(s - s1) <= min_v:
            any_on_end = True
    for i in range(n):
        k = side[i]
        sigma = data[P_SIGMA, i]
        fx, fy = data[P_FX, i], data[P_FY, i]
        exi, eyi = ex[i], ey[i]
        converged = abs(du[i]) <= limit
        if converged:
            cx = c[i, 0] + du[i] * c[i, 2]
            cy = c[i, 1] + du[i] * c[i, 3]
            tx = c[i, 2] + du[i] * c[i, 4]
            ty = c[i, 3] + du[i] * c[i, 5]
        else:
            row, t = _cell(u[i], t0, inv_h, cells, k)
            for j in range(4):
                c[i, j] = _table(coef, row, t, cols[j])
            cx, cy, tx, ty = c[i, 0], c[i, 1], c[i, 2], c[i, 3]
        rel_x, rel_y = cx - fx, cy - fy
        ok = converged and abs(rel_x * eyi - rel_y * exi) <= 1e-9 * max(1.0, max_width)
        v_edge = rel_x * exi + rel_y * eyi
        interior = u[i] > s0 and u[i] < s1
        edge_ok = ok and v_edge > min_v and interior
        if interior and not ok:  # the scan (domain._edge_crossings)
            fallback[i] = True
            ui, v_edge, sx, sy = _edge_scan(k, fx, fy, exi, eyi, scan, coef, t0, inv_h, cells,
                                            cols, geo, min_v)
            if math.isfinite(ui):
                tx, ty = sx, sy
        else:
            if not edge_ok:
                v_edge = np.inf
            ui = u[i] if edge_ok else np.nan
        # the two ends (domain._end_hits); the first boundary met is the exit
        best, cls = v_edge, EXIT_EDGE
        for e in range(2):
            ax, ay = span[k, e, 0], span[k, e, 1]
            denom = exi * ay - eyi * ax
            rx, ry = ends[e, 0] - fx, ends[e, 1] - fy
            v = (rx * ay - ry * ax) / denom
            mu = (rx * eyi - ry * exi) / denom
            if abs(denom) > 1e-14 and mu >= -1e-12 and mu <= 1 + 1e-12 and v > min_v:
                if v < best:
                    best, cls = v, EXIT_START + e
        v_exit = best
        fixed = False
        if any_on_end:  # domain._rulings_on_ends
            s = data[P_S, i]
            first, last = abs(s - s0) <= min_v, abs(s - s1) <= min_v
            theta = data[P_THETA, i]
            tangential = exi * math.cos(theta) + eyi * math.sin(theta)
            along = abs(tangential) <= 1e-9
            out_start = first and tangential < -1e-9
            out_end = last and tangential > 1e-9
            on_start, on_end = first and along, last and along
            if out_start or out_end:
                v_exit = 0.0
            if on_start:
                v_exit = widths[k, 0]
            elif on_end:
                v_exit = widths[k, 1]
            if out_start:
                cls = EXIT_START
            elif out_end:
                cls = EXIT_END
            if on_start or on_end:
                cls = EXIT_EDGE
            if on_start:
                ui = s0
            elif on_end:
                ui = s1
            fixed = out_start or out_end or on_start or on_end
        if cls != EXIT_EDGE:
            ui = np.nan
            e = 0 if cls == EXIT_START else 1
            tx, ty = span[k, e, 0], span[k, e, 1]
        if not math.isfinite(v_exit):
            v_exit = 0.0
        cross_et = exi * ty - eyi * tx
        dv = v_exit * sigma * (eyi * ty + exi * tx) / cross_et
        bad = not math.isfinite(dv)
        # d u_edge / d beta (domain.exits): 0 where the ruling leaves by an end
        du_b = sigma * v_exit / cross_et if cls == EXIT_EDGE and not bad else 0.0
        if fixed or bad:
            dv = 0.0
        out[O_DU, i] = du_b
        out[O_V, i] = v_exit
        out[O_U, i] = ui
        out[O_DV, i] = dv
        through[i] = cls


@njit(**_JIT)
def _length_and_density(data, values, derivatives, out):
    """:func:`foldopt.kernel.ruling_length` (with its vectorized choice of the fast
    formula when no point is near a limit), the density, ``Upsilon`` and their
    derivatives carried to the local inputs (:func:`foldopt.fields.to_local_inputs`)."""
    n = out.shape[1]
    xc = 1.0 - UPSILON_FLOOR
    fast = True
    for i in range(n):
        x = out[O_V, i] * out[O_INV_V0, i]
        if abs(x) < 1e-6 or x >= xc:
            fast = False
            break
    floor2 = UPSILON_FLOOR * UPSILON_FLOOR
    for i in range(n):
        v, q = out[O_V, i], out[O_INV_V0, i]
        x = v * q
        if fast:
            length = -math.log1p(-x) / q
            h_prime = 1.0 / (1.0 - x)
            dl_dq = v * v * ((h_prime - length / v) / x)
        else:
            small, beyond = abs(x) < 1e-6, x >= xc
            if small:
                g = 1.0 + x / 2.0 + x * x / 3.0
            elif beyond:
                dx = x - xc
                h = -math.log1p(-xc) + dx / UPSILON_FLOOR + 0.5 * dx * dx / floor2
                g = h / (x if x != 0 else 1.0)
            else:
                g = -math.log1p(-x) / x
            length = v * g
            if beyond:
                h_prime = 1.0 / UPSILON_FLOOR + (x - xc) / floor2
            else:
                h_prime = 1.0 / (1.0 - x)
            g = length / (v if v != 0 else 1.0)
            g_prime = 0.5 + 2.0 * x / 3.0 if small else (h_prime - g) / x
            dl_dq = v * v * g_prime
        kp2 = out[O_KP2, i]
        out[O_LENGTH, i] = length
        out[O_DENSITY, i] = kp2 * length
        out[O_UPSILON, i] = 1.0 - v * q
        if derivatives:
            dv = out[O_DV, i]
            sigma = data[P_SIGMA, i]
            half = 0.5 * values[2, i]
            cos_half = math.cos(half)
            sec2 = 1.0 / (cos_half * cos_half)
            kg, kgp = data[P_KG, i], data[P_KGP, i]
            kn_gamma = 0.5 * kg * sec2
            knp_gamma = 0.5 * sec2 * (kgp + kg * values[3, i] * math.tan(half))
            d0 = d1 = d2 = d3 = u0 = u1 = u2 = u3 = 0.0
            for j in range(4):
                db, dq = out[D_BETA + j, i], out[D_INV_V0 + j, i]
                dd = out[D_KP2 + j, i] * length + kp2 * (h_prime * dv * db + dl_dq * dq)
                du = -(dv * q * db + v * dq)
                if j == 0:
                    d0, u0 = dd, du
                elif j == 1:
                    d1, u1 = dd, du
                elif j == 2:
                    d2, u2 = dd, du
                else:
                    d3, u3 = dd, du
            # to_local_inputs: (kappa_n, kappa_n', tau_side, tau_side') -> the local inputs
            out[D_DENSITY, i] = d2
            out[D_DENSITY + 1, i] = d3
            out[D_DENSITY + 2, i] = d0 * kn_gamma + d1 * knp_gamma
            out[D_DENSITY + 3, i] = d1 * kn_gamma + 0.5 * sigma * d2
            out[D_DENSITY + 4, i] = 0.5 * sigma * d3
            out[D_UPSILON, i] = u2
            out[D_UPSILON + 1, i] = u3
            out[D_UPSILON + 2, i] = u0 * kn_gamma + u1 * knp_gamma
            out[D_UPSILON + 3, i] = u1 * kn_gamma + 0.5 * sigma * u2
            out[D_UPSILON + 4, i] = 0.5 * sigma * u3


@njit(**_JIT)
def _kernel(side, data, values, derivatives, coef, t0, inv_h, cells, cols, geo, ends, span,
            widths, scan):
    """The whole chain at every point: ``(out, through, fallback)``."""
    n = side.size
    out = np.empty((N_OUT, n))
    through = np.zeros(n, dtype=np.int8)
    fallback = np.zeros(n, dtype=np.bool_)
    ex, ey = _fields(side, data, values, derivatives, out)
    _exits(side, data, ex, ey, coef, t0, inv_h, cells, cols, geo, ends, span, widths, scan,
           out, through, fallback)
    _length_and_density(data, values, derivatives, out)
    return out, through, fallback


# --------------------------------------------------------------------------------------
# The energy evaluation: corners, panels, kernel, sums and chain rule in one call
# --------------------------------------------------------------------------------------

@njit(**_JIT)
def _angle(kg, kgp, tau, tau_p, gamma, gamma_p, gamma_pp, sigma):
    """``sin beta``, ``cos beta``, ``beta'`` (:func:`foldopt.fields.ruling_angle`)."""
    half = 0.5 * gamma
    tan_half = math.tan(half)
    cos_half = math.cos(half)
    kn = kg * tan_half
    knp = kgp * tan_half + kg * 0.5 * gamma_p / (cos_half * cos_half)
    ts = tau + 0.5 * sigma * gamma_p
    tsp = tau_p + 0.5 * sigma * gamma_pp
    r2 = kn * kn + ts * ts
    if r2 < 1e-300:
        return 1.0, 0.0, 0.0
    sign = 1.0 if kn >= 0.0 else -1.0
    r = math.sqrt(r2)
    return abs(kn) / r, sign * ts / r, (ts * knp - tsp * kn) / r2


@njit(**_JIT)
def _hermite_root(ha, hb, da, db, a, b):
    """:func:`foldopt.breakpoints.hermite_root`."""
    d = b - a
    c1 = d * da
    c2 = 3.0 * (hb - ha) - d * (2.0 * da + db)
    c3 = 2.0 * (ha - hb) + d * (da + db)
    negative = ha < 0.0
    lo, hi = 0.0, 1.0
    t = ha / (ha - hb)
    for _ in range(60):
        p = ((c3 * t + c2) * t + c1) * t + ha
        if p == 0.0:
            break
        if (p < 0.0) == negative:
            lo = t
        else:
            hi = t
        slope = (3.0 * c3 * t + 2.0 * c2) * t + c1
        step = p / slope if slope != 0.0 else 2.0
        new = t - step
        if not (lo < new and new < hi):
            new = 0.5 * (lo + hi)
        if abs(new - t) <= 1e-15 or hi - lo <= 1e-15:
            t = new
            break
        t = new
    slope = (3.0 * c3 * t + 2.0 * c2) * t + c1
    bend = 6.0 * c3 * t + 2.0 * c2
    ratio = abs(bend) / (2.0 * abs(slope) * d) if slope != 0.0 else np.inf
    return a + t * d, ratio


@njit(**_JIT)
def _local_values(vander, local, start):
    """``(vander[start:] @ local).T``: the five local inputs at the points."""
    n = vander.shape[0] - start
    out = np.zeros((5, n))
    for i in range(n):
        for c in range(vander.shape[1]):
            v = vander[start + i, c]
            for r in range(5):
                out[r, i] += v * local[c, r]
    return out


@njit(**_JIT)
def _corner_h(side, code, x, local, coef, t0, inv_h, cells, pcols, corner_points, kind, p0,
              p1, size, row_v):
    """``h`` and ``dh/ds`` at ``x`` (:meth:`foldopt.breakpoints.Breakpoints._h`)."""
    row, t = _cell(x, t0, inv_h, cells, side)
    f = np.empty(5)
    for r in range(5):
        f[r] = _table(coef, row, t, pcols[r])
    theta, fx, fy, k, kp = f[0], f[1], f[2], f[3], f[4]
    sigma = 1.0 - 2.0 * side
    xs = np.empty(1)
    xs[0] = x
    _vander(kind, p0, p1, size, xs, row_v)
    v = np.zeros(5)
    for c in range(size):
        for r in range(5):
            v[r] += row_v[0, c] * local[c, r]
    sb, cb, bp = _angle(k, kp, v[0], v[1], v[2], v[3], v[4], sigma)
    ct, st = math.cos(theta), math.sin(theta)
    ex = ct * cb - sigma * st * sb
    ey = st * cb + sigma * ct * sb
    rx, ry = corner_points[side, code, 0] - fx, corner_points[side, code, 1] - fy
    h = rx * ey - ry * ex
    dh = (k + sigma * bp) * (rx * ex + ry * ey) - (ct * ey - st * ex)
    return h, dh


@njit(**_JIT)
def _insert(rows, counts, k, value):
    """Insert ``value`` into the sorted ``rows[k, :counts[k]]`` unless it is there."""
    n = counts[k]
    j = n
    while j > 0 and rows[k, j - 1] > value:
        j -= 1
    if j > 0 and rows[k, j - 1] == value:
        return
    for i in range(n, j, -1):
        rows[k, i] = rows[k, i - 1]
    rows[k, j] = value
    counts[k] = n + 1


@njit(**_JIT)
def _corners(values_base, base_data, local, ext_index, ext_s, cos_theta, sin_theta,
             corner_rel, h_floor, ext_kappa_g, smooth, corner_points, coef, t0, inv_h, cells,
             pcols, geo, kind, p0, p1, size):
    """:meth:`foldopt.breakpoints.Breakpoints.corners`: the roots per side (``(2, m)``
    padded with nan, and their counts), the brackets ``(2, 2, n + 1)`` and the status
    (ACROSS_INFLECTION where a bracket spans an inflection)."""
    m = ext_s.size
    h = np.empty((2, 2, m))
    along = np.empty((2, 2, m))
    turn_dh = np.empty((2, 2, m))
    for k in range(2):
        sig = 1.0 if k == 0 else -1.0
        for j in range(m):
            i = ext_index[k, j]
            sb, cb, bp = _angle(base_data[P_KG, i], base_data[P_KGP, i], values_base[0, i],
                                values_base[1, i], values_base[2, i], values_base[3, i],
                                values_base[4, i], base_data[P_SIGMA, i])
            ct, st = cos_theta[j], sin_theta[j]
            ex = ct * cb - sig * st * sb
            ey = st * cb + sig * ct * sb
            turn = ext_kappa_g[k, j] + sig * bp
            for c in range(2):
                rx, ry = corner_rel[k, c, j, 0], corner_rel[k, c, j, 1]
                h[k, c, j] = rx * ey - ry * ex
                along[k, c, j] = rx * ex + ry * ey
                turn_dh[k, c, j] = turn * along[k, c, j] - (ct * ey - st * ex)
        for c in range(2):
            for j in (0, m - 1):
                if abs(h[k, c, j]) <= h_floor:
                    h[k, c, j] = 0.0
    bracketed = np.zeros((2, 2, m - 1), dtype=np.bool_)
    count = 0
    status = DONE
    for k in range(2):
        for c in range(2):
            for j in range(m - 1):
                if (h[k, c, j] * h[k, c, j + 1] < 0
                        and (along[k, c, j] > 0 or along[k, c, j + 1] > 0)):
                    bracketed[k, c, j] = True
                    if smooth[j]:
                        count += 1
                    else:
                        status = ACROSS_INFLECTION
    roots = np.full((2, max(count, 1)), np.nan)
    counts = np.zeros(2, dtype=np.int64)
    if status != DONE or count == 0:
        return roots, counts, bracketed, status
    bs = np.empty(count, dtype=np.int64)
    bc = np.empty(count, dtype=np.int64)
    x = np.empty(count)
    curv = np.empty(count)
    a = np.empty(count)
    b = np.empty(count)
    neg = np.empty(count, dtype=np.bool_)
    q = 0
    for k in range(2):
        for c in range(2):
            for j in range(m - 1):
                if bracketed[k, c, j] and smooth[j]:
                    bs[q], bc[q] = k, c
                    a[q], b[q] = ext_s[j], ext_s[j + 1]
                    x[q], curv[q] = _hermite_root(h[k, c, j], h[k, c, j + 1],
                                                  turn_dh[k, c, j], turn_dh[k, c, j + 1],
                                                  a[q], b[q])
                    neg[q] = h[k, c, j] < 0
                    q += 1
    # Breakpoints._newton: all brackets in step
    s0, s1, length = geo[0], geo[1], geo[2]
    tol = 1e-12 * max(1.0, length)
    row_v = np.empty((1, size))
    for _ in range(60):
        done = True
        for q in range(count):
            hx, dhx = _corner_h(bs[q], bc[q], x[q], local, coef, t0, inv_h, cells, pcols,
                                corner_points, kind, p0, p1, size, row_v)
            if (hx < 0) == neg[q]:
                a[q] = x[q]
            else:
                b[q] = x[q]
            newton = x[q] - hx / dhx
            inside = newton > a[q] and newton < b[q]
            if hx == 0:
                new = x[q]
            elif inside:
                new = newton
            else:
                new = 0.5 * (a[q] + b[q])
            step = new - x[q]
            x[q] = new
            if not (hx == 0 or (inside and curv[q] * step * step <= tol) or b[q] - a[q] <= tol):
                done = False
        if done:
            break
    near = 1e-9 * max(1.0, length)
    lo, hi = s0 + near, s1 - near
    for q in range(count):
        if x[q] > lo and x[q] < hi:
            _insert(roots, counts, bs[q], x[q])
    return roots, counts, bracketed, status


@njit(**_JIT)
def _point_from_table(data, q, k, s, coef, t0, inv_h, cells, pcols, prows):
    """Column ``q`` of a points' data: side ``k`` at ``s``, from the sheet table
    (:meth:`foldopt.discretisation.Discretisation.points`; the weight is left alone)."""
    data[P_S, q] = s
    data[P_SIGMA, q] = 1.0 if k == 0 else -1.0
    row, t = _cell(s, t0, inv_h, cells, k)
    for r in range(prows.size):
        data[prows[r], q] = _table(coef, row, t, pcols[r])


@njit(**_JIT)
def _classify(sides, xs, local, coef, t0, inv_h, cells, edge_cols, pcols, prows, geo, ends_xy,
              span, widths, scan, kind, p0, p1, through):
    """The exit class of the rulings at ``xs`` on the sides ``sides`` (into ``through``),
    as the numpy code's classification for the grazing search."""
    n = xs.size
    data = np.zeros((len(POINT_FIELDS), n))
    for q in range(n):
        _point_from_table(data, q, sides[q], xs[q], coef, t0, inv_h, cells, pcols, prows)
    vander = np.empty((n, local.shape[0]))
    _vander(kind, p0, p1, local.shape[0], xs, vander)
    values = _local_values(vander, local, 0)
    out = np.empty((N_OUT, n))
    fallback = np.zeros(n, dtype=np.bool_)
    ex, ey = _fields(sides, data, values, False, out)
    _exits(sides, data, ex, ey, coef, t0, inv_h, cells, edge_cols, geo, ends_xy, span, widths,
           scan, out, through, fallback)


@njit(**_JIT)
def _grazing(through, cos_ends, bracketed, nodes, ext_s, local, coef, t0, inv_h, cells,
             edge_cols, pcols, prows, geo, ends_xy, span, widths, scan, kind, p0, p1):
    """:meth:`foldopt.breakpoints.Breakpoints.grazing` with
    :func:`foldopt.breakpoints.section_class`: the grazing points per side (``(2, m)``
    padded, counts)."""
    missing = _missing(through, cos_ends, bracketed, nodes)
    count = 0
    for k in range(2):
        for c in range(2):
            for j in range(nodes + 1):
                if missing[k, c, j]:
                    count += 1
    side = np.empty(count, dtype=np.int64)
    code = np.empty(count, dtype=np.int8)
    a = np.empty(count)
    b = np.empty(count)
    q = 0
    for k in range(2):
        for c in range(2):
            for j in range(nodes + 1):
                if missing[k, c, j]:
                    side[q], code[q] = k, EXIT_START if c == 0 else EXIT_END
                    a[q], b[q] = ext_s[j], ext_s[j + 1]
                    q += 1
    s0, s1, length = geo[0], geo[1], geo[2]
    tol = 1e-13 * max(1.0, length)
    parts = 64
    found = np.full((2, max(count, 1)), np.nan)
    counts = np.zeros(2, dtype=np.int64)
    cls = np.empty(count, dtype=np.int8)
    _classify(side, a, local, coef, t0, inv_h, cells, edge_cols, pcols, prows, geo, ends_xy,
              span, widths, scan, kind, p0, p1, cls)
    ca = cls == code
    sides = np.repeat(side, parts - 1)
    m = np.empty(count * (parts - 1))
    cls_m = np.empty(count * (parts - 1), dtype=np.int8)
    while True:
        wide = False
        for q in range(count):
            if b[q] - a[q] > tol:
                wide = True
        if not wide:
            break
        for q in range(count):
            for j in range(1, parts):
                m[q * (parts - 1) + j - 1] = a[q] + (b[q] - a[q]) * (j / parts)
        _classify(sides, m, local, coef, t0, inv_h, cells, edge_cols, pcols, prows, geo,
                  ends_xy, span, widths, scan, kind, p0, p1, cls_m)
        for q in range(count):
            k = parts - 1
            for j in range(parts - 1):
                if (cls_m[q * (parts - 1) + j] == code[q]) != ca[q]:
                    k = j
                    break
            lo = a[q] if k == 0 else m[q * (parts - 1) + k - 1]
            hi = b[q] if k == parts - 1 else m[q * (parts - 1) + k]
            a[q], b[q] = lo, hi
    for q in range(count):
        x = 0.5 * (a[q] + b[q])
        if x > s0 and x < s1:
            _insert(found, counts, side[q], x)
    return found, counts


@njit(**_JIT)
def _panels(roots, counts, inflections, base_side, base_data, base_vander, ends, nodes,
            rule_x, rule_w, coef, t0, inv_h, cells, pcols, prows, geo, kind, p0, p1, size):
    """:meth:`foldopt.discretisation.Discretisation.with_panels` without the ends: the
    nodes of both sides (the split sides' weights zeroed), then the panels."""
    s0, s1 = geo[0], geo[1]
    n_nodes = 2 * nodes
    edges = np.empty((2, roots.shape[1] + inflections.size + 2))
    n_edges = np.zeros(2, dtype=np.int64)
    total = n_nodes
    for k in range(2):
        if counts[k] == 0:
            continue
        for j in range(counts[k]):
            if roots[k, j] > s0 and roots[k, j] < s1:
                _insert(edges, n_edges, k, roots[k, j])
        for j in range(inflections.size):
            if inflections[j] > s0 and inflections[j] < s1:
                _insert(edges, n_edges, k, inflections[j])
        total += (n_edges[k] + 1) * rule_x.size
    side = np.empty(total, dtype=np.int64)
    data = np.zeros((base_data.shape[0], total))
    vander = np.empty((total, size))
    side[:n_nodes] = base_side[ends:]
    data[:, :n_nodes] = base_data[:, ends:]
    vander[:n_nodes] = base_vander[ends:]
    q = n_nodes
    for k in range(2):
        if counts[k] == 0:
            continue
        data[P_WEIGHT, k * nodes:(k + 1) * nodes] = 0.0
        start = q
        for e in range(n_edges[k] + 1):
            lower = s0 if e == 0 else edges[k, e - 1]
            upper = s1 if e == n_edges[k] else edges[k, e]
            half = 0.5 * (upper - lower)
            for g in range(rule_x.size):
                s = lower + half * (rule_x[g] + 1.0)
                side[q] = k
                data[P_WEIGHT, q] = half * rule_w[g]
                _point_from_table(data, q, k, s, coef, t0, inv_h, cells, pcols, prows)
                q += 1
        _vander(kind, p0, p1, size, data[P_S, start:q], vander[start:q])
    return side, data, vander


@njit(**_JIT)
def _missing(through, cos_ends, bracketed, nodes):
    """The brackets ``(side, end, j)`` of ``[s0, nodes, s1]`` where the exit class changes
    with no corner root (:meth:`foldopt.breakpoints.Breakpoints.grazing`); all False
    when every ruling, those on the ends too, leaves by the edge."""
    missing = np.zeros((2, 2, nodes + 1), dtype=np.bool_)
    anything = False
    for i in range(2 * nodes):
        if through[i] != 0:
            anything = True
    for k in range(2):
        if cos_ends[k, 0] < 0 or cos_ends[k, 1] > 0:
            anything = True
    if not anything:
        return missing
    for k in range(2):
        for c in range(2):
            code = EXIT_START if c == 0 else EXIT_END
            previous = cos_ends[k, 0] < 0 if c == 0 else through[k * nodes] == EXIT_END
            for j in range(nodes + 1):
                if j < nodes:
                    current = through[k * nodes + j] == code
                elif c == 0:
                    current = through[k * nodes + nodes - 1] == EXIT_START
                else:
                    current = cos_ends[k, 1] > 0
                missing[k, c, j] = current != previous and not bracketed[k, c, j]
                previous = current
    return missing


@njit(**_JIT)
def _fused(tau, gamma, derivatives, D1, D2, base_side, base_data, base_vander, ends, nodes,
           ext_index, ext_s, cos_theta, sin_theta, corner_rel, h_floor, ext_kappa_g, smooth,
           corner_points, inflections, rule_x, rule_w, weights, K, gamma0, crease_energy,
           V_nodes, blocks, coef, t0, inv_h, cells, edge_cols, pcols, prows, geo, ends_xy,
           span, widths, scan, kind, p0, p1):
    """One evaluation of :meth:`foldopt.energy.EnergyModel.evaluate` on an open crease."""
    size = tau.size
    local = np.empty((size, 5))
    for c in range(size):
        t1 = g1 = g2 = 0.0
        for j in range(size):
            t1 += D1[c, j] * tau[j]
            g1 += D1[c, j] * gamma[j]
            g2 += D2[c, j] * gamma[j]
        local[c, 0], local[c, 1], local[c, 2] = tau[c], t1, gamma[c]
        local[c, 3], local[c, 4] = g1, g2
    values_base = _local_values(base_vander, local, 0)
    roots, counts, bracketed, status = _corners(
        values_base, base_data, local, ext_index, ext_s, cos_theta, sin_theta, corner_rel,
        h_floor, ext_kappa_g, smooth, corner_points, coef, t0, inv_h, cells, pcols, geo, kind,
        p0, p1, size)
    side, data, vander = _panels(roots, counts, inflections, base_side, base_data,
                                 base_vander, ends, nodes, rule_x, rule_w, coef, t0, inv_h,
                                 cells, pcols, prows, geo, kind, p0, p1, size)
    values = _local_values(vander, local, 0)
    out = np.empty((N_OUT, side.size))
    through = np.zeros(side.size, dtype=np.int8)
    fallback = np.zeros(side.size, dtype=np.bool_)
    bending = np.zeros(2)
    grad = np.zeros(2 * size)
    jac = np.zeros((2 * nodes, 2 * size))
    ec = 0.0
    if status == DONE:
        ex, ey = _fields(side, data, values, derivatives, out)
        _exits(side, data, ex, ey, coef, t0, inv_h, cells, edge_cols, geo, ends_xy, span,
               widths, scan, out, through, fallback)
    if status == DONE:
        cos_ends = np.empty((2, 2))
        for k in range(2):
            for c in range(2):
                i = 2 * k + c
                cos_ends[k, c] = _angle(base_data[P_KG, i], base_data[P_KGP, i],
                                        values_base[0, i], values_base[1, i],
                                        values_base[2, i], values_base[3, i],
                                        values_base[4, i], base_data[P_SIGMA, i])[1]
        missing = _missing(through, cos_ends, bracketed, nodes)
        if missing.any():  # rulings grazing the edge: split there too, and again
            found, n_found = _grazing(through, cos_ends, bracketed, nodes, ext_s, local,
                                      coef, t0, inv_h, cells, edge_cols, pcols, prows, geo,
                                      ends_xy, span, widths, scan, kind, p0, p1)
            merged = np.full((2, roots.shape[1] + found.shape[1]), np.nan)
            n_merged = np.zeros(2, dtype=np.int64)
            for k in range(2):
                for j in range(counts[k]):
                    _insert(merged, n_merged, k, roots[k, j])
                for j in range(n_found[k]):
                    _insert(merged, n_merged, k, found[k, j])
            roots, counts = merged, n_merged
            side, data, vander = _panels(roots, counts, inflections, base_side, base_data,
                                         base_vander, ends, nodes, rule_x, rule_w, coef, t0,
                                         inv_h, cells, pcols, prows, geo, kind, p0, p1, size)
            values = _local_values(vander, local, 0)
            out = np.empty((N_OUT, side.size))
            through = np.zeros(side.size, dtype=np.int8)
            fallback = np.zeros(side.size, dtype=np.bool_)
            ex, ey = _fields(side, data, values, derivatives, out)
            _exits(side, data, ex, ey, coef, t0, inv_h, cells, edge_cols, geo, ends_xy, span,
                   widths, scan, out, through, fallback)
    if status == DONE:
        ec = _sums(side, data, values, derivatives, out, nodes, size, weights, K, gamma0,
                   crease_energy, D1, D2, vander, V_nodes, blocks, bending, grad, jac)
    return (status, roots, counts, side, data, vander, values, out, through, fallback,
            bending, ec, grad, jac)


@njit(**_JIT)
def _sums(side, data, values, derivatives, out, nodes, size, weights, K, gamma0,
          crease_energy, D1, D2, vander, V_nodes, blocks, bending, grad, jac):
    """Energies per side and of the crease, the gradient and the Jacobian of ``Upsilon``
    at the nodes (into ``bending``, ``grad``, ``jac``); returns the crease energy."""
    _length_and_density(data, values, derivatives, out)
    for i in range(side.size):
        w = data[P_WEIGHT, i]
        if w != 0:
            bending[side[i]] += w * out[O_DENSITY, i]
    ec = 0.0
    d_ec = np.zeros(nodes)
    if crease_energy:
        gap0 = math.cos(0.5 * gamma0)
        for i in range(nodes):
            half = 0.5 * values[2, i]
            gap = math.cos(half) - gap0
            ec += weights[i] * (0.5 * K * gap * gap)
            d_ec[i] = -0.5 * K * gap * math.sin(half)
    if derivatives:
        G = np.zeros((5, size))
        for i in range(side.size):
            w = data[P_WEIGHT, i]
            if w != 0:
                for r in range(5):
                    d = out[D_DENSITY + r, i] * w
                    for c in range(size):
                        G[r, c] += d * vander[i, c]
        for c in range(size):
            gt = G[0, c]
            gg = G[2, c]
            for j in range(size):
                gt += G[1, j] * D1[j, c]
                gg += G[3, j] * D1[j, c] + G[4, j] * D2[j, c]
            grad[c] = gt
            grad[size + c] = gg
        if crease_energy:
            for c in range(size):
                acc = 0.0
                for i in range(nodes):
                    acc += weights[i] * d_ec[i] * V_nodes[i, c]
                grad[size + c] += acc
        for i in range(2 * nodes):
            for r in range(5):
                d = out[D_UPSILON + r, i]
                for c in range(2 * size):
                    jac[i, c] += d * blocks[r, i, c]
    return ec


# --------------------------------------------------------------------------------------
# Python side: the kernel with foldopt.kernel.rulings's interface
# --------------------------------------------------------------------------------------

@dataclass(frozen=True)
class SheetData:
    """What the compiled code needs of a sheet (``None`` from :func:`sheet_data` where
    it cannot take the sheet: no table, or a closed crease)."""

    coef: np.ndarray
    t0: float
    inv_h: float
    cells: int
    #: the table columns of chi_x, chi_y, their first and second derivatives
    edge_cols: np.ndarray
    #: theta, f_x, f_y, kappa_g, kappa_g', chi_x, chi_y, chi_x', chi_y', chi_x'', chi_y''
    point_cols: np.ndarray
    #: s0, s1, length, max_width
    geo: np.ndarray
    ends: np.ndarray
    span: np.ndarray
    widths: np.ndarray
    #: the exact edges at the edge scan's grid (:func:`foldopt.domain._edge_scan`),
    #: ``(sides, points, 2)``
    scan: np.ndarray

    def args(self) -> tuple:
        return (self.coef, self.t0, self.inv_h, self.cells, self.edge_cols, self.geo,
                self.ends, self.span, self.widths, self.scan)


_SHEETS: dict[int, tuple[Sheet, SheetData | None]] = {}


def sheet_data(sheet: Sheet) -> SheetData | None:
    """The compiled code's view of ``sheet`` (cached per sheet object)."""
    key = id(sheet)
    hit = _SHEETS.get(key)
    if hit is not None and hit[0] is sheet:
        return hit[1]
    table = sheet.sheet_table
    if table is None or sheet.closed:
        data = None
    else:
        edge_cols = np.array([table.column(name, order) for order in range(3)
                              for name in ("chi_x", "chi_y")], dtype=np.int64)
        point_cols = np.array(
            [table.column("theta"), table.column("x"), table.column("y"),
             table.column("kappa_g"), table.column("kappa_g", 1)]
            + [table.column(name, order) for order in range(3) for name in ("chi_x", "chi_y")],
            dtype=np.int64)
        crease = sheet.crease
        ends, span = sheet.end_segments
        data = SheetData(np.ascontiguousarray(table._flat), float(table.s0),
                         float(table.inv_h), int(table.cells), edge_cols, point_cols,
                         np.array([crease.s0, crease.s1, crease.length, sheet.max_width]),
                         np.ascontiguousarray(ends, dtype=float),
                         np.ascontiguousarray(span, dtype=float),
                         np.ascontiguousarray(sheet.end_widths, dtype=float),
                         sheet.edge_polyline)
    if len(_SHEETS) > 64:
        _SHEETS.clear()
    _SHEETS[key] = (sheet, data)
    return data


class CompiledRulings(Rulings):
    """A :class:`~foldopt.kernel.Rulings` whose fields are cut from the compiled kernel's
    output on first access (the energy's sums need none of them)."""

    def __init__(self, points: Points, values: np.ndarray, out: np.ndarray,
                 through: np.ndarray, fallback: np.ndarray, derivatives: bool) -> None:
        object.__setattr__(self, "_raw", (points, values, out, through, fallback, derivatives))
        # d_density and d_upsilon have class-level defaults: set them here
        object.__setattr__(self, "d_density", out[D_DENSITY:D_DENSITY + 5] if derivatives
                           else None)
        object.__setattr__(self, "d_upsilon", out[D_UPSILON:D_UPSILON + 5] if derivatives
                           else None)

    def __getattr__(self, name: str):
        if name not in _GROUPS:
            raise AttributeError(name)
        points, values, out, through, fallback, derivatives = self._raw
        if name == "crease":
            value = CreaseFields(points.kappa_g, points.kappa_g_prime, *values, out[O_KN],
                                 out[O_KNP])
        elif name == "side":
            d = (SideFieldDerivatives(out[D_BETA:D_BETA + 4], out[D_INV_V0:D_INV_V0 + 4],
                                      out[D_KP2:D_KP2 + 4], out[D_KP:D_KP + 4])
                 if derivatives else None)
            value = SideFields(points.sigma, *out[O_TS:O_KP2 + 1], d)
        elif name == "exits":
            value = Exits(out[O_V], through, out[O_U], fallback, out[O_DV], out[O_DU])
        else:
            value = {"points": points, "length": out[O_LENGTH], "density": out[O_DENSITY],
                     "upsilon": out[O_UPSILON]}[name]
        object.__setattr__(self, name, value)
        return value


_GROUPS = frozenset(("points", "crease", "side", "exits", "length", "density", "upsilon"))


def rulings(sheet: Sheet, points: Points, values: np.ndarray, *, derivatives: bool = False,
            crease: CreaseFields | None = None, angle=None,
            side: SideFields | None = None) -> Rulings:
    """:func:`foldopt.kernel.rulings`, compiled (same inputs, same outputs).

    Given ``side`` fields (the limits at inflections) and sheets the compiled code does
    not take go to the numpy kernel; given ``crease`` fields or ruling angles are
    recomputed (they are functions of ``values``).
    """
    data = sheet_data(sheet)
    if data is None or side is not None or points.size == 0:
        return numpy_rulings(sheet, points, values, derivatives=derivatives, crease=crease,
                             angle=angle, side=side)
    values = np.ascontiguousarray(values, dtype=float)
    out, through, fallback = _kernel(np.ascontiguousarray(points.side, dtype=np.int64),
                                     np.ascontiguousarray(points.data), values, derivatives,
                                     *data.args())
    return CompiledRulings(points, values, out, through, fallback, derivatives)


class FusedEnergy:
    """:meth:`foldopt.energy.EnergyModel.evaluate` in one compiled call, for one model.

    :meth:`evaluate` returns None where the numpy code must take the evaluation
    (see the module docstring); :func:`supports` says whether a model can use it at all.
    """

    def __init__(self, model) -> None:
        disc, bp, basis = model.discretisation, model.breakpoints, model.basis
        sheet = model.sheet
        data = sheet_data(sheet)
        base = disc.base
        D1, D2 = basis.derivative_matrices(2)
        kind, p0, p1 = _basis_params(basis)
        rule_x, rule_w = disc._panel_rule
        c = np.ascontiguousarray
        self.nodes = disc.nodes
        self._static = (
            c(D1), c(D2), c(base.side, dtype=np.int64), c(base.data), c(base.vander),
            int(base.ends), int(disc.nodes), c(bp.ext_index, dtype=np.int64), c(bp.ext_s),
            c(bp._cos_theta), c(bp._sin_theta), c(bp._corner_rel), float(bp._h_floor),
            c(bp._ext_kappa_g), c(bp._smooth), c(bp.corner_points),
            c(disc.inflections, dtype=float), c(rule_x), c(rule_w), c(model.weights),
            float(model.K), float(model.gamma0), bool(model.crease_energy),
            c(model.matrices[0]), c(model._local_blocks), data.coef, data.t0, data.inv_h,
            data.cells, data.edge_cols, data.point_cols, _POINT_ROWS, data.geo, data.ends,
            data.span,
            data.widths, data.scan, kind, p0, p1)

    @staticmethod
    def supports(model) -> bool:
        """An open crease with a sheet table and a Legendre or Fourier basis, every
        ruling counted (a pattern's covered sides take the rulings kernel only)."""
        return (model.breakpoints is not None and model.counted == ("all", "all")
                and sheet_data(model.sheet) is not None
                and _basis_params(model.basis) is not None
                and model.discretisation.base.ends == 2 * len(SIDES))

    def evaluate(self, tau: np.ndarray, gamma: np.ndarray, gradient: bool):
        """The :class:`~foldopt.energy.Evaluation`, or None (the numpy code takes it)."""
        from foldopt.energy import Evaluation

        s = self._static
        (status, roots, counts, side, data, vander, values, out, through, fallback, bending,
         ec, grad, jac) = _fused(tau, gamma, gradient, *s)
        if status != DONE:
            return None
        n = self.nodes
        left, right = SIDES
        ups = out[O_UPSILON]
        r = CompiledRulings(Points(side, vander, data), values, out, through, fallback,
                            gradient)
        return Evaluation(
            tau, gamma, {left: ups[:n], right: ups[n:2 * n]},
            {left: float(bending[0]), right: float(bending[1])}, float(ec),
            grad if gradient else None,
            {left: jac[:n], right: jac[n:]} if gradient else {},
            {left: roots[0, :counts[0]].copy(), right: roots[1, :counts[1]].copy()}, r,
            values[2, :n])


def _basis_params(basis) -> tuple[int, float, float] | None:
    """The compiled code's basis: (kind, p0, p1), or None for a basis it does not know."""
    from foldopt.basis import FourierBasis, LegendreBasis

    if type(basis) is LegendreBasis:
        return 0, float(basis.s0), float(basis.s1)
    if type(basis) is FourierBasis:
        return 1, float(basis.s0), float(basis.omega)
    return None


__all__ = ["CompiledRulings", "FusedEnergy", "rulings", "sheet_data"]


def is_cached() -> bool | None:
    """Whether numba's cache holds a compiled copy of this module for this source and
    this numba (numba's own index files, where numba looks for them: ``NUMBA_CACHE_DIR``,
    ``__pycache__`` beside this file or numba's user-wide cache); None if numba's cache
    cannot be asked. If not, the first evaluation compiles it: about a minute of CPU."""
    from numba.core.registry import CPUDispatcher

    try:
        return any(bool(d._cache._cache_file._load_index())
                   for d in globals().values() if isinstance(d, CPUDispatcher))
    except Exception:  # numba's cache layout is its own (private): then say nothing
        return None
