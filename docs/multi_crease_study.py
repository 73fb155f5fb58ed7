"""The study of docs/multi-crease.md: several creases in one sheet.

Every number and figure of docs/multi-crease.md comes from this script. It folds

1. the curved pleat of configs/curved_pleat.yaml (parallel circular arcs 0.3 apart,
   alternating mountain / valley, K = 50, gamma0 = pi/2) with 2, 3, 4 and 5 creases;
2. the 3-crease pleat for K = 5, 20, 50 and gamma0 = pi/3, pi/2, 2 pi/3 (--quick: K at
   gamma0 = pi/2 and gamma0 at K = 50; the full run: the whole 3 x 3 grid);
3. the Bauhaus hat of configs/bauhaus_hat.yaml (concentric circles 0.1 apart from
   radius 1, K = 100, gamma0 = pi/2) with 2 and 3 circles (--quick) or 2 to 8 circles,
   stopping at the first count that does not converge (the full run); each converged
   hat's checks that do not use the optimizer (seam gaps, rulings crossing) and the
   same hat at 32 nodes; the 3-circle hat's K and gamma0; the hats' basis degree;
4. the check of Dias & Santangelo (EPL 100, 54005, 2012): the Gaussian curvature of the
   mid-surface of concentric folds against -tau^2, computed from the 3-D creases of the
   converged solves, and the Gaussian curvature of the folded sheet itself (angle defect
   of its mesh), on the pleats, the hats and the single circle of
   configs/annulus_circle.yaml.

Run:  python docs/multi_crease_study.py [--quick]
It writes docs/multi-crease/*.png, prints the tables as Markdown and writes them into
docs/multi-crease.md between the ``<!-- table:NAME -->`` and ``<!-- /table -->`` marks.
"""

from __future__ import annotations

import argparse
import re
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import study_cases  # beside this script
import yaml
from study_cases import Case, solve

from foldopt.export import MV_COLORS
from foldopt.export_pattern import build_pattern_mesh
from foldopt.plots_pattern import crease_fields_figure, pattern_figure, pattern_folded_figure
from foldopt.result import Result, crease_rows, crossed_rulings, pattern_creases

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "docs" / "multi-crease"
DOC = ROOT / "docs" / "multi-crease.md"
PI = np.pi

PLEAT_COUNTS = [2, 3, 4, 5]
KS = [5, 20, 50]
GAMMA0S = [("pi/3", PI / 3), ("pi/2", PI / 2), ("2*pi/3", 2 * PI / 3)]
#: seconds a pleat solve may take (the 3-crease pleat takes 20-50 s here)
PLEAT_TIME_LIMIT = 240.0
#: ... and the 5-crease pleat (221 s on a quiet machine; 240 s stopped it on a busy one)
PLEAT_5_TIME_LIMIT = 900.0
#: seconds a hat solve may take (--quick / full run)
HAT_TIME_LIMIT = {True: 300.0, False: 2400.0}


def load(name: str) -> dict:
    return yaml.safe_load((ROOT / "configs" / name).read_text())


def pleat(count: int = 3, K: float = 50, gamma0: str = "pi/2") -> dict:
    m = load("curved_pleat.yaml")
    m["creases"]["count"] = count
    m["creases"].pop("assignment", None)  # the default alternates M, V, M, ...
    m["material"] = {"K": K, "gamma0": gamma0}
    m["solver"] = {"time_limit": PLEAT_TIME_LIMIT if count < 5 else PLEAT_5_TIME_LIMIT}
    return m


def hat(count: int, time_limit: float) -> dict:
    m = load("bauhaus_hat.yaml")
    m["creases"]["count"] = count
    m["creases"].pop("assignment", None)
    # the shipped bands: 0.1 inside the first circle, 0.05 outside the last
    m["solver"] = {"time_limit": time_limit}
    return m


# -- what a solve says about the shape ------------------------------------------------

def crease_points(result: Result) -> np.ndarray:
    return np.concatenate([c.solution.fields.crease_xyz for c in pattern_creases(result)])


def height_range(result: Result) -> float:
    """Extent of all the folded creases across their common best-fit plane (SVD)."""
    pts = crease_points(result)
    centred = pts - pts.mean(axis=0)
    _, _, vt = np.linalg.svd(centred, full_matrices=False)
    return float(np.ptp(centred @ vt[-1]))


def on_common_grid(result: Result, n: int = 201) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every crease's 3-D points and torsion at the same normalised arc length
    ``u = (s - s0) / L`` (for parallel circular arcs and concentric circles, the points
    at one ``u`` lie on one flat normal line: the same angle about the common centre).
    Returns ``u`` (n,), ``X`` (creases, n, 3) and ``tau`` (creases, n)."""
    u = np.linspace(0.0, 1.0, n)
    xs, taus = [], []
    for c in pattern_creases(result):
        f = c.solution.fields
        s = np.asarray(f.s, dtype=float)
        su = (s - s[0]) / (s[-1] - s[0])
        xyz = np.asarray(f.crease_xyz, dtype=float)
        xs.append(np.stack([np.interp(u, su, xyz[:, k]) for k in range(3)], axis=1))
        taus.append(np.interp(u, su, np.asarray(f.tau, dtype=float)))
    return u, np.array(xs), np.array(taus)


def gaussian_curvature(P: np.ndarray, du: float, dv: float) -> np.ndarray:
    """Gaussian curvature ``(LN - M^2) / (EG - F^2)`` of a surface sampled as ``P[v, u]``
    (second-order finite differences, ``np.gradient``)."""
    Pv, Pu = np.gradient(P, dv, du, axis=(0, 1))
    Pvv, Pvu = np.gradient(Pv, dv, du, axis=(0, 1))
    Puu = np.gradient(Pu, du, axis=1)
    n = np.cross(Pu, Pv)
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    E, F, G = (np.einsum("...i,...i", a, b) for a, b in ((Pu, Pu), (Pu, Pv), (Pv, Pv)))
    L, M, N = (np.einsum("...i,...i", a, n) for a in (Puu, Pvu, Pvv))
    return (L * N - M * M) / (E * G - F * F)


def mid_surface_check(result: Result, spacing: float, closed: bool) -> dict | None:
    """Dias & Santangelo's mid-surface: the surface through the midlines between
    neighbouring creases, ``P_j(u) = (X_j(u) + X_{j+1}(u)) / 2``. Its Gaussian curvature
    (finite differences over ``u`` and ``j``) on the interior midlines, against
    ``-tau^2`` averaged over the two creases each midline lies between. Needs at least
    four creases (three midlines); open creases leave out 10 % at each end."""
    u, X, tau = on_common_grid(result)
    if len(X) < 4:
        return None
    P = 0.5 * (X[1:] + X[:-1])
    L0 = float(np.ptp(pattern_creases(result)[0].solution.fields.s))
    Kmid = gaussian_curvature(P, du=L0 * (u[1] - u[0]), dv=spacing)
    tau2 = 0.5 * (tau[1:] ** 2 + tau[:-1] ** 2)
    inner = slice(1, len(P) - 1)
    keep = np.ones_like(u, dtype=bool) if closed else (u >= 0.1) & (u <= 0.9)
    if closed:
        keep[-1] = False
    km, t2 = Kmid[inner][:, keep], tau2[inner][:, keep]
    return {"u": u[keep], "K_mid": km, "minus_tau2": -t2,
            "K_mean": float(km.mean()), "K_min": float(km.min()), "K_max": float(km.max()),
            "mtau2_mean": float(-t2.mean()), "mtau2_min": float(-t2.max()),
            "mtau2_max": float(-t2.min()),
            "rms_diff": float(np.sqrt(np.mean((km + t2) ** 2))),
            "corr": float(np.corrcoef(km.ravel(), -t2.ravel())[0, 1])}


def saddle_check(result: Result) -> dict | None:
    """Dias & Santangelo's mid-surface of closed concentric creases as one quadric:
    ``z = c + d x + e y + A x^2 + B x y + C y^2`` fitted (least squares, in the frame of
    the creases' best-fit plane) to the midlines ``(X_j + X_{j+1}) / 2``; its Gaussian
    curvature at the centre, ``(4 A C - B^2) / (1 + d^2 + e^2)^2``, against ``-tau^2``
    averaged over every crease. Needs two midlines (three circles)."""
    _, X, tau = on_common_grid(result)
    if len(X) < 3:
        return None
    P = 0.5 * (X[1:] + X[:-1])[:, :-1].reshape(-1, 3)
    centre = P.mean(axis=0)
    _, _, vt = np.linalg.svd(P - centre, full_matrices=False)
    x, y, z = ((P - centre) @ vt.T).T
    A = np.column_stack([np.ones_like(x), x, y, x * x, x * y, y * y])
    coef, *_ = np.linalg.lstsq(A, z, rcond=None)
    _, d, e, a2, b2, c2 = coef
    t2 = tau[:, :-1] ** 2
    return {"K_centre": float((4 * a2 * c2 - b2 * b2) / (1 + d * d + e * e) ** 2),
            "fit_rms": float(np.sqrt(np.mean((A @ coef - z) ** 2))),
            "z_range": float(np.ptp(z)), "mtau2_mean": float(-t2.mean()),
            "mtau2_min": float(-t2.max()), "mtau2_max": float(-t2.min())}


def angle_sums(xyz: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per vertex: the sum of its triangle angles, and a third of its triangles' area."""
    sums, area = np.zeros(len(xyz)), np.zeros(len(xyz))
    tri = xyz[faces]
    a = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    A = 0.5 * np.linalg.norm(a, axis=1)
    for k in range(3):
        p, q, r = tri[:, k], tri[:, (k + 1) % 3], tri[:, (k + 2) % 3]
        e1, e2 = q - p, r - p
        cos = np.einsum("ij,ij->i", e1, e2) / np.maximum(
            np.linalg.norm(e1, axis=1) * np.linalg.norm(e2, axis=1), 1e-300)
        np.add.at(sums, faces[:, k], np.arccos(np.clip(cos, -1.0, 1.0)))
        np.add.at(area, faces[:, k], A / 3.0)
    return sums, area


def sheet_curvature(result: Result) -> dict:
    """Gaussian curvature of the folded sheet itself, by the angle defect of a fine mesh
    (``build_pattern_mesh``): at every vertex inside a strip (flat angle sum 2 pi),
    ``K = (2 pi - folded angle sum) / (area / 3)``; and ``max tau^2`` along the creases."""
    mesh = build_pattern_mesh(result, rulings=161, segments=12)
    flat = np.column_stack([mesh.xy, np.zeros(len(mesh.xy))])
    s_flat, _ = angle_sums(flat, mesh.faces)
    s_fold, area = angle_sums(mesh.xyz, mesh.faces)
    inside = np.abs(s_flat - 2 * PI) < 1e-9
    K = (2 * PI - s_fold[inside]) / area[inside]
    tau2 = max(float(np.max(np.asarray(c.solution.fields.tau) ** 2))
               for c in pattern_creases(result))
    return {"vertices": int(inside.sum()), "K_abs_max": float(np.abs(K).max()),
            "K_abs_mean": float(np.abs(K).mean()), "tau2_max": tau2}


# -- tables ---------------------------------------------------------------------------

TABLES: dict[str, str] = {}


def table(name: str, header: list[str], rows: list[list[str]]) -> None:
    text = "\n".join(["| " + " | ".join(header) + " |", "|" + "---|" * len(header),
                      *("| " + " | ".join(r) + " |" for r in rows)])
    TABLES[name] = text
    print(f"\n#### {name}\n\n{text}\n", flush=True)


def f3(x: float) -> str:
    return f"{x:.3f}"


def outcome_rows(cases: list[Case], labels: list[str]) -> list[list[str]]:
    rows = []
    for lab, c in zip(labels, cases, strict=True):
        r = c.result
        if r is None:
            rows.append([lab, "failed", "-", "-", "-", "-", "-", f"{c.seconds:.0f}",
                         c.error.split(";")[0][:120]])
            continue
        rows.append([lab, r.status, f"{r.energy.total:.4f}", f"{r.baseline_energy.total:.4f}",
                     f"{100 * r.reduction:.1f} %", f"{height_range(r):.3f}",
                     str(r.optimizer.iterations), f"{c.seconds:.0f}", r.optimizer.message])
    return rows


OUTCOME_HEADER = ["case", "outcome", "E total", "E planar-uniform", "reduction",
                  "height range", "iterations", "wall time (s)", "optimizer message"]


def crease_table_rows(cases: list[Case], labels: list[str]) -> list[list[str]]:
    rows = []
    for lab, c in zip(labels, cases, strict=True):
        if c.result is None:
            continue
        for d in crease_rows(c.result):
            rows.append([lab, str(d["index"]), d["assignment"], f"{d['s1'] - d['s0']:.3f}",
                         f3(d["gamma_min"]), f3(d["gamma_mean"]), f3(d["gamma_max"]),
                         f3(d["tau_max_abs"]), f"{100 * d['share']:.1f} %"])
    return rows


CREASE_HEADER = ["case", "crease", "M/V", "length", "gamma min", "gamma mean", "gamma max",
                 "max abs tau", "E share"]


def write_tables() -> None:
    """Put every table into docs/multi-crease.md between its marks."""
    if not DOC.exists():
        return
    text = DOC.read_text()
    for name, body in TABLES.items():
        pat = re.compile(rf"(<!-- table:{re.escape(name)} -->\n)(?:(?!<!--).)*(<!-- /table -->)",
                         re.S)
        text, n = pat.subn(lambda m, b=body: m.group(1) + b + "\n" + m.group(2), text)
        if n == 0:
            print(f"(no mark for table {name} in {DOC.name})")
    DOC.write_text(text)
    print(f"wrote the tables into {DOC.relative_to(ROOT)}")


# -- figures --------------------------------------------------------------------------

def save(fig, name: str) -> Path:
    return study_cases.save(fig, OUT / name)


def angles_figure(cases: list[Case], labels: list[str], title: str, name: str) -> Path:
    """Per case, the fold angle of every crease (mean, and min-max as a bar) against the
    crease's index, and each crease's largest torsion."""
    fig, (ax_g, ax_t) = plt.subplots(1, 2, figsize=(13, 4.8))
    shown = [(lab, c) for lab, c in zip(labels, cases, strict=True) if c.converged]
    width = 0.8 / max(1, len(shown))
    for j, (lab, c) in enumerate(shown):
        rows = crease_rows(c.result)
        x = np.array([d["index"] for d in rows]) + (j - (len(shown) - 1) / 2) * width
        mean = np.array([d["gamma_mean"] for d in rows])
        lo = mean - np.array([d["gamma_min"] for d in rows])
        hi = np.array([d["gamma_max"] for d in rows]) - mean
        ax_g.errorbar(x, mean, yerr=[lo, hi], fmt="o", capsize=3, color=f"C{j}", label=lab)
        ax_t.plot(x, [d["tau_max_abs"] for d in rows], "o", color=f"C{j}", label=lab)
        for d, xx in zip(rows, x, strict=True):
            ax_g.plot(xx, d["gamma_mean"], "s", ms=9, mfc="none",
                      mec=MV_COLORS[d["assignment"]])
    rest = {float(c.result.gamma0) for _, c in shown}
    if len(rest) == 1:  # one rest angle for every case: a line at it
        ax_g.axhline(rest.pop(), color="0.4", lw=1, ls=":", label="rest angle gamma0")
    ax_g.set_ylabel("fold angle gamma (rad): mean, bar = min to max")
    ax_t.set_ylabel("largest torsion max |tau| of the crease")
    for ax in (ax_g, ax_t):
        ax.set_xlabel("crease (0 = first; square: red mountain, blue valley)")
        ax.xaxis.set_major_locator(matplotlib.ticker.MultipleLocator(1))
        ax.grid(alpha=0.3)
        ax.legend(fontsize=9)
    fig.suptitle(title, fontsize=11)
    fig.tight_layout(rect=(0, 0, 1, 0.94))
    return save(fig, name)


def degree_table(hats: list[Case], counts: list[int], limit: float) -> None:
    """The hats of 2 to 4 circles solved again at higher basis degrees: how far the
    degree of the study (the shipped config's 6) is from converged, in the energy and
    in every circle's fold angle; and a figure of the fold angles along the circles."""
    base = int(load("bauhaus_hat.yaml")["basis"]["degree"])
    rows, series = [], {}
    for n, c in zip(counts, hats, strict=True):
        if n not in HAT_DEGREES or not c.converged:
            continue
        cases = {base: c}
        for d in HAT_DEGREES[n]:
            m = hat(n, limit)
            m["basis"] = {**m["basis"], "degree": d}
            cases[d] = solve(f"hat, {n} circles, degree {d}", m)
        series[n] = cases
        top = cases[max(cases)]
        for d, cd in cases.items():
            r = cd.result
            if r is None:
                rows.append([f"{n} circles", str(d), "failed", *["-"] * 4,
                             f"{cd.seconds:.0f}"])
                continue
            change = ("-" if not top.converged or d == max(cases) else
                      f"{100 * (r.energy.total / top.result.energy.total - 1):+.2f} %")
            rows.append([f"{n} circles", str(d), r.status, f"{r.energy.total:.4f}", change,
                         " / ".join(f3(x["gamma_mean"]) for x in crease_rows(r)),
                         f3(max(x["tau_max_abs"] for x in crease_rows(r))),
                         f"{cd.seconds:.0f}"])
    table("hat-degree", ["case", "basis degree", "outcome", "E total",
                         "E against the highest degree", "gamma mean, circle by circle",
                         "max abs tau", "wall time (s)"], rows)
    if not series:
        return
    fig, axes = plt.subplots(len(series), 1, figsize=(10, 3.6 * len(series)), squeeze=False)
    for ax, (n, cases) in zip(axes[:, 0], series.items(), strict=True):
        for j, (d, cd) in enumerate(sorted(cases.items())):
            if not cd.converged:
                continue
            for k, cr in enumerate(pattern_creases(cd.result)):
                f = cr.unsigned().solution.fields
                ax.plot(f.s, f.gamma, color=f"C{j}", lw=1.4, ls=("-", "--", "-.", ":")[k % 4],
                        label=f"degree {d}" if k == 0 else None)
        ax.set_title(f"{n} circles: fold angle of every circle (line style: circle 0, 1, ...)",
                     fontsize=10)
        ax.set_ylabel("fold angle |gamma| (rad)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=9)
    axes[-1, 0].set_xlabel("arc length s along each circle")
    fig.tight_layout()
    save(fig, "hat_degree.png")


def _kept_degree(result: Result) -> int:
    """The degree of a closed pattern's later circles' series (their coefficients)."""
    return (pattern_creases(result)[1].solution.tau_coeffs.size - 1) // 2


def _checks(result: Result) -> tuple[str, str]:
    """The largest seam gap (and its circle) and the number of rulings crossing."""
    gaps = [d["seam_gap"] for d in crease_rows(result)]
    worst = int(np.argmax(gaps))
    return f"{gaps[worst]:.1e} ({worst})", str(len(crossed_rulings(result)))


def hat_checks(hats: list[Case], counts: list[int], limit: float) -> None:
    """Every converged hat's checks that do not use the optimizer (how far each circle
    misses closing, rulings crossing between the nodes), the degree its later circles
    kept, and the same hat at half the nodes (32): how far the quadrature is from
    converged where the degree is the same (at 32 nodes the fit points allow 15 at
    most)."""
    rows = []
    for n, c in zip(counts, hats, strict=True):
        if not c.converged:
            continue
        m = hat(n, limit)
        m["basis"] = {**m["basis"], "nodes": 32}
        half = solve(f"hat, {n} circles, 32 nodes", m)
        r, h = c.result, half.result
        gap, crossed = _checks(r)
        if half.converged:
            gap32, crossed32 = _checks(h)
            e32 = f"{h.energy.total:.4f}"
            change = f"{100 * (h.energy.total / r.energy.total - 1):+.3f} %"
        else:
            gap32 = crossed32 = change = "-"
            e32 = h.status if h is not None else "failed"
        rows.append([f"{n} circles", str(_kept_degree(r)), f"{r.energy.total:.4f}", gap,
                     crossed, f"{c.seconds:.0f}", e32, change, gap32, crossed32,
                     f"{half.seconds:.0f}"])
    table("hat-checks", ["case", "later circles' degree", "E total", "largest seam gap "
                         "(circle)", "rulings crossing", "wall time (s)", "E, 32 nodes",
                         "against 64 nodes", "largest seam gap, 32 nodes",
                         "rulings crossing, 32 nodes", "wall time, 32 nodes (s)"], rows)


#: the 3-circle hat's other materials: (K, gamma0) beside the shipped (100, pi/2)
HAT_MATERIALS = [(30, "pi/2"), (300, "pi/2"), (100, "pi/3"), (100, "2*pi/3")]


def hat_material(shipped: Case | None, limit: float) -> None:
    """The 3-circle hat with another K or gamma0, one at a time: its outcome, energy and
    every circle's mean fold angle against gamma0."""
    rows = []
    cases = [((100, "pi/2"), shipped)] if shipped is not None else []
    for K, g in HAT_MATERIALS:
        m = hat(3, limit)
        m["material"] = {"K": K, "gamma0": g}
        cases.append(((K, g), solve(f"hat, 3 circles, K = {K}, gamma0 = {g}", m)))
    for (K, g), c in sorted(cases, key=lambda kc: (dict(GAMMA0S)[kc[0][1]], kc[0][0])):
        r, g0 = c.result, dict(GAMMA0S)[g]
        if r is None:
            rows.append([str(K), g.replace("*", " "), "failed", *["-"] * 5])
            continue
        cr = crease_rows(r)
        rows.append([str(K), g.replace("*", " "), r.status, f"{r.energy.total:.4f}",
                     " / ".join(f3(d["gamma_mean"] / g0) for d in cr),
                     f3(max(d["tau_max_abs"] for d in cr)), f"{height_range(r):.3f}",
                     f"{c.seconds:.0f}"])
    table("hat-material", ["K", "gamma0", "outcome", "E total",
                           "gamma mean / gamma0, circle by circle", "max abs tau",
                           "height range", "wall time (s)"], rows)


#: the hats solved again at higher degrees (number of circles: degrees)
HAT_DEGREES = {2: (8, 10), 3: (8, 10), 4: (8,)}


def material_figure(grid: dict[tuple[float, str], Case]) -> Path:
    """Mean fold angle / gamma0 and the energy reduction against K (a line per gamma0)
    and against gamma0 (a line per K), converged solves only."""
    fig, axes = plt.subplots(2, 2, figsize=(13, 8.5))
    g0s = dict(GAMMA0S)

    def point(K: float, g: str) -> tuple[float, float] | None:
        c = grid.get((K, g))
        if c is None or not c.converged:
            return None
        r = c.result
        return (float(np.mean([d["gamma_mean"] for d in crease_rows(r)])) / g0s[g],
                100 * r.reduction)

    for j, (g, _) in enumerate(GAMMA0S):
        pts = [(K, point(K, g)) for K in KS if point(K, g) is not None]
        for q, ax in enumerate(axes[0]):
            ax.plot([K for K, _ in pts], [p[q] for _, p in pts], "o-", color=f"C{j}",
                    label=f"gamma0 = {g.replace('*', ' ')}")
    for j, K in enumerate(KS):
        pts = [(g0s[g], point(K, g)) for g, _ in GAMMA0S if point(K, g) is not None]
        for q, ax in enumerate(axes[1]):
            ax.plot([x for x, _ in pts], [p[q] for _, p in pts], "s-", color=f"C{j + 3}",
                    label=f"K = {K}")
    for ax in axes[0]:
        ax.set_xscale("log")
        ax.minorticks_off()
        ax.set_xticks(KS, [str(K) for K in KS])
        ax.set_xlabel("crease stiffness K")
    for ax in axes[1]:
        ax.set_xticks([g for _, g in GAMMA0S], [g.replace("*", " ") for g, _ in GAMMA0S])
        ax.set_xlabel("rest fold angle gamma0")
    for ax in axes[:, 0]:
        ax.set_ylabel("mean fold angle of the 3 creases / gamma0")
    for ax in axes[:, 1]:
        ax.set_ylabel("energy reduction vs planar-uniform (%)")
    for ax in axes.ravel():
        ax.grid(alpha=0.3)
        ax.legend(fontsize=9)
    fig.suptitle("The 3-crease curved pleat: effect of K and gamma0 (converged solves; "
                 "a line needs two points)", fontsize=11)
    fig.tight_layout(rect=(0, 0, 1, 0.95))
    return save(fig, "pleat_material.png")


def dias_figure(checks: list[tuple[str, dict]]) -> Path:
    """Two panels a row; in each the mid-surface's K (solid) and -tau^2 (dashed), one
    colour per interior midline; the line styles are explained once, below."""
    from matplotlib.lines import Line2D

    rows = (len(checks) + 1) // 2
    fig, axes = plt.subplots(rows, 2, figsize=(13, 4.2 * rows + 0.6), squeeze=False)
    for ax, (lab, d) in zip(axes.ravel(), checks, strict=False):  # an odd count: one spare
        count = d["K_mid"].shape[0]
        for j in range(count):
            ax.plot(d["u"], d["K_mid"][j], color=f"C{j}")
            ax.plot(d["u"], d["minus_tau2"][j], "--", color=f"C{j}")
        ax.set_xlabel("u = s / L, normalised arc length along the creases")
        ax.set_ylabel("Gaussian curvature")
        which = ("its interior midline" if count == 1 else
                 f"its {count} interior midlines, a colour each")
        ax.set_title(f"{lab}: {which}", fontsize=10)
        ax.grid(alpha=0.3)
    for ax in axes.ravel()[len(checks):]:
        ax.set_visible(False)
    styles = [Line2D([], [], color="0.2", label="K of the mid-surface"),
              Line2D([], [], color="0.2", ls="--",
                     label="-tau^2 of the creases on either side of the midline")]
    fig.legend(handles=styles, loc="lower center", ncol=2, fontsize=9, frameon=False)
    fig.suptitle("Dias & Santangelo (EPL 2012): mid-surface Gaussian curvature against "
                 "-tau^2", fontsize=11)
    fig.tight_layout(rect=(0, 0.05, 1, 0.96))
    return save(fig, "dias.png")


# -- the study -------------------------------------------------------------------------

def main(quick: bool = False, most_circles: int = 8) -> None:
    t_start = time.perf_counter()

    print("1. the curved pleat, 2 to 5 creases (K = 50, gamma0 = pi/2)", flush=True)
    pleats = [solve(f"pleat, {n} creases", pleat(n)) for n in PLEAT_COUNTS]
    labels = [f"{n} creases" for n in PLEAT_COUNTS]
    table("pleat-outcome", OUTCOME_HEADER, outcome_rows(pleats, labels))
    table("pleat-creases", CREASE_HEADER, crease_table_rows(pleats, labels))
    for n, c in zip(PLEAT_COUNTS, pleats, strict=True):
        if c.result is not None:
            save(pattern_folded_figure(c.result), f"pleat_{n}_folded.png")
    if pleats[-1].result is not None:
        save(pattern_figure(pleats[-1].result), f"pleat_{PLEAT_COUNTS[-1]}_pattern.png")
        save(crease_fields_figure(pleats[-1].result), f"pleat_{PLEAT_COUNTS[-1]}_fields.png")
    angles_figure(pleats, labels, "Curved pleat (K = 50, gamma0 = pi/2): fold angle and "
                  "torsion crease by crease", "pleat_angles.png")

    print("2. the 3-crease pleat: K and gamma0", flush=True)
    grid: dict[tuple[float, str], Case] = {(50, "pi/2"): pleats[PLEAT_COUNTS.index(3)]}
    points = [(K, g) for K in KS for g, _ in GAMMA0S]
    if quick:
        points = [(K, g) for K, g in points if K == 50 or g == "pi/2"]
    for K, g in points:
        if (K, g) not in grid:
            grid[(K, g)] = solve(f"pleat K = {K}, gamma0 = {g}", pleat(3, K, g))
    rows = []
    for K, g in points:
        c, g0 = grid[(K, g)], dict(GAMMA0S)[g]
        r = c.result
        if r is None:
            rows.append([str(K), g.replace("*", " "), "failed", *["-"] * 6])
            continue
        cr = crease_rows(r)
        rows.append([str(K), g.replace("*", " "), r.status, f"{r.energy.total:.4f}",
                     f"{100 * r.reduction:.1f} %",
                     " / ".join(f3(d["gamma_mean"]) for d in cr),
                     f3(np.mean([d["gamma_mean"] for d in cr]) / g0),
                     f3(max(d["tau_max_abs"] for d in cr)), f"{c.seconds:.0f}"])
    table("pleat-material", ["K", "gamma0", "outcome", "E total", "reduction",
                             "gamma mean, creases 0 / 1 / 2", "mean gamma / gamma0",
                             "max abs tau", "wall time (s)"], rows)
    material_figure(grid)

    print("3. the Bauhaus hat, concentric circles", flush=True)
    limit = HAT_TIME_LIMIT[quick]
    hats, hat_counts = [], []
    for n in ([2, 3] if quick else range(2, most_circles + 1)):
        c = solve(f"hat, {n} circles", hat(n, limit))
        hats.append(c)
        hat_counts.append(n)
        if not c.converged:
            break
    hat_labels = [f"{n} circles" for n in hat_counts]
    table("hat-outcome", OUTCOME_HEADER, outcome_rows(hats, hat_labels))
    table("hat-creases", CREASE_HEADER, crease_table_rows(hats, hat_labels))
    for n, c in zip(hat_counts, hats, strict=True):
        if c.converged:
            save(pattern_folded_figure(c.result), f"hat_{n}_folded.png")
            save(crease_fields_figure(c.result), f"hat_{n}_fields.png")
    angles_figure(hats, hat_labels, "Bauhaus hat (K = 100, gamma0 = pi/2): fold angle and "
                  "torsion crease by crease (converged solves)", "hat_angles.png")

    print("3d. the hats' checks, and the hats at 32 nodes", flush=True)
    hat_checks(hats, hat_counts, limit)

    print("3c. the 3-circle hat: K and gamma0", flush=True)
    hat_material(hats[hat_counts.index(3)] if 3 in hat_counts else None, limit)

    print("3b. the hat's basis degree", flush=True)
    degree_table(hats, hat_counts, limit)

    print("4. Dias & Santangelo: Gaussian curvature", flush=True)
    circle = load("annulus_circle.yaml")
    single = solve("annulus, one circle", circle)
    checks, rows, mid_rows, saddle_rows = [], [], [], []
    spacing = {"pleat": float(load("curved_pleat.yaml")["creases"]["spacing"]),
               "hat": float(load("bauhaus_hat.yaml")["creases"]["spacing"])}
    candidates = ([(lab, c, "pleat") for lab, c in zip(labels, pleats, strict=True)]
                  + [(lab, c, "hat") for lab, c in zip(hat_labels, hats, strict=True)]
                  + [("1 circle (annulus_circle)", single, "circle")])
    for lab, c, kind in candidates:
        if not c.converged:
            continue
        name = f"{kind}, {lab}" if kind != "circle" else lab
        d = sheet_curvature(c.result)
        rows.append([name, str(d["vertices"]), f"{d['K_abs_max']:.2e}",
                     f"{d['K_abs_mean']:.2e}", f"{d['tau2_max']:.3f}"])
        if kind == "hat":
            q = saddle_check(c.result)
            if q is not None:
                saddle_rows.append([name, f"{q['K_centre']:.3f}", f"{q['fit_rms']:.4f}",
                                    f"{q['z_range']:.3f}", f"{q['mtau2_mean']:.3f}",
                                    f"{q['mtau2_min']:.3f} .. {q['mtau2_max']:.3f}"])
        if kind != "circle":
            m = mid_surface_check(c.result, spacing[kind], closed=kind == "hat")
            if m is None:
                continue
            checks.append((f"{kind}, {lab}", m))
            mid_rows.append([name, f"{m['K_mean']:.2e}", f"{m['K_min']:.2e} .. {m['K_max']:.2e}",
                             f"{m['mtau2_mean']:.2e}",
                             f"{m['mtau2_min']:.2e} .. {m['mtau2_max']:.2e}",
                             f"{m['rms_diff']:.2e}", f"{m['corr']:.3f}"])
    table("sheet-curvature", ["fold", "mesh vertices inside strips", "max abs K (angle defect)",
                              "mean abs K", "max tau^2 on the creases"], rows)
    table("mid-surface", ["fold", "mid-surface K, mean", "K range",
                          "-tau^2, mean", "-tau^2 range", "rms (K + tau^2)",
                          "correlation of K and -tau^2"], mid_rows)
    table("saddle", ["fold", "mid-surface quadric: K at the centre", "fit rms",
                     "its height range", "-tau^2, mean over the creases", "-tau^2 range"],
          saddle_rows)
    if checks:  # the pleats, and the hats with the fewest and the most circles
        hats_checked = [c for c in checks if c[0].startswith("hat")]
        dias_figure([c for c in checks if not c[0].startswith("hat")]
                    + [c for c in hats_checked if c in (hats_checked[0], hats_checked[-1])])

    write_tables()
    print(f"\nthe study took {time.perf_counter() - t_start:.0f} s "
          f"({'--quick' if quick else 'full run'})", flush=True)


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true",
                    help="K x gamma0 as two lines instead of the grid; the hat with 2 and 3 "
                         "circles only (about 10 minutes)")
    ap.add_argument("--store", type=Path, default=None,
                    help="keep every result in this folder (e.g. runs/multi_crease_study)")
    ap.add_argument("--reuse", action="store_true",
                    help="with --store: read back the results already there for the same "
                         "spec instead of solving them again")
    ap.add_argument("--most-circles", type=int, default=8,
                    help="the full run's largest hat (default 8)")
    args = ap.parse_args()
    study_cases.STORE.update(dir=args.store, reuse=args.reuse)
    main(args.quick, args.most_circles)
