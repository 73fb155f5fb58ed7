"""The study of docs/closed-creases.md: a circle folded in an annulus, and other closed creases.

Every number and figure of docs/closed-creases.md comes from this script. It folds
configs/annulus_circle.yaml (a circle of radius 1, bands 0.2 wide on each side,
K = 100, gamma0 = pi/2, 2 torsion lobes, Fourier degree 6, 64 nodes) and copies of
it with one thing changed:

1. K, gamma0 and the band width (one at a time);
2. the number of torsion lobes of the closed start (fold.lobes: 2, 3, 4);
3. the height profile z(s) of the folded crease (distance from its best-fit plane);
4. what Dias et al. (PRL 109, 114301, 2012) compare: the crease's curvature and
   torsion for a soft and a stiff crease;
5. an ellipse (configs/shapes/ellipse.svg) and non-convex "beans" with inflections
   (configs/shapes/bean_points.csv, r = 1 + 0.3 cos 2phi + 0.08 cos phi, and a
   milder r = 1 + 0.15 cos 2phi that this script writes to configs/shapes/mild_bean.csv).

Run:  python docs/closed_creases_study.py [--quick | --ellipse] [--store [--reuse]]
(writes docs/closed-creases/*.png and prints the tables as Markdown; --quick leaves
out the ellipse and the beans, which take minutes each, and caps the 3- and 4-lobed
starts at 60 s; --ellipse solves only the circle and the ellipse and draws shapes.png
from them; --store keeps every result in runs/closed_creases_study/ and --reuse reads
back those already there for the same spec)
"""

from __future__ import annotations

import re
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import study_cases  # beside this script
import yaml
from matplotlib.collections import LineCollection
from study_cases import Case, solve

from foldopt.result import Result
from foldopt.spec import parse_spec

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "docs" / "closed-creases"
BASE_SPEC = ROOT / "configs" / "annulus_circle.yaml"
PI = np.pi

KS = [10, 30, 100, 300, 1000]
GAMMA0S = [("pi/4", PI / 4), ("pi/2", PI / 2), ("3*pi/4", 3 * PI / 4)]
WIDTHS = [0.05, 0.1, 0.2, 0.3]
LOBES = [2, 3, 4]


def base_mapping() -> dict:
    return yaml.safe_load(BASE_SPEC.read_text())


def circle(K: float = 100, gamma0: str = "pi/2", width: float = 0.2, lobes: int = 2,
           time_limit: float | None = None) -> dict:
    m = base_mapping()
    m["material"]["K"] = K
    m["material"]["gamma0"] = gamma0
    m["sheet"]["width"] = width
    m["fold"]["lobes"] = lobes
    m["solver"] = {"time_limit": CIRCLE_TIME_LIMIT if time_limit is None else time_limit}
    return m


#: seconds the 3- and 4-lobed starts may take in the full run (--quick: the circles'
#: 60 s); solved to the end they take minutes
LOBE_TIME_LIMIT = 900.0
#: seconds a circle's solve may take (most take 3-20 s; a capped one is "not converged")
CIRCLE_TIME_LIMIT = 60.0
#: seconds a drawn crease may take (the beans with inflections are slow: each energy
#: evaluation of a non-circular crease with inflections costs seconds, not milliseconds)
DRAWN_TIME_LIMIT = 1200.0


#: seconds the ellipse may take (the spec's default: it folds in about 3 minutes, most
#: of them on the narrow bands the widening starts from)
ELLIPSE_TIME_LIMIT = 600.0


def drawn(file: Path | str, width: float = 0.2, lobes: int = 2,
          time_limit: float = DRAWN_TIME_LIMIT) -> dict:
    m = circle(width=width, lobes=lobes)
    m["crease"] = {"curve": {"file": str(file)}, "closed": True}
    m["solver"] = {"time_limit": time_limit}
    return m


def ellipse() -> tuple[str, dict]:
    return "ellipse 1.5 x 1, w = 0.2", drawn("shapes/ellipse.svg", time_limit=ELLIPSE_TIME_LIMIT)


def main_ellipse() -> None:
    """``--ellipse``: the circle and the ellipse only (their table rows and shapes.png)."""
    t0 = time.perf_counter()
    label, m = ellipse()
    base = solve("circle r = 1, w = 0.2", circle())
    case = solve(label, m)
    table("5. the circle and the ellipse (K = 100, gamma0 = pi/2, 2 lobes)", [base, case])
    if case.result is None:
        print(f"\n{case.label}: {case.error}")
    print()
    shapes_figure([base, case], [flat_of(base, circle()), flat_of(case, m)])
    print(f"\ntotal: {time.perf_counter() - t0:.0f} s")


# -- what a solve says about the shape ------------------------------------------------

def height(result: Result) -> np.ndarray:
    """Signed distance of the folded crease from its best-fit plane (SVD), on the grid."""
    pts = np.asarray(result.solution.fields.crease_xyz, dtype=float)
    centred = pts - pts.mean(axis=0)
    _, _, vt = np.linalg.svd(centred, full_matrices=False)
    z = centred @ vt[-1]
    return z if z[0] >= 0 else -z


def curvature(result: Result) -> np.ndarray:
    """The folded crease's curvature ``kappa = kappa_g / cos(gamma / 2)`` (eq. 2)."""
    f = result.solution.fields
    return np.asarray(f.kappa_g) / np.cos(0.5 * np.asarray(f.gamma))


def dominant_lobes(result: Result) -> int:
    """The harmonic ``n`` of the torsion with the largest amplitude (coefficients
    ``a_0, a_1, b_1, a_2, b_2, ..``)."""
    c = np.asarray(result.solution.tau_coeffs)
    amp = np.hypot(c[1::2], c[2::2])
    return int(np.argmax(amp)) + 1


def shown(case: Case) -> bool:
    """Figures show converged solves only (a capped solve's iterate is no shape)."""
    return case.result is not None and case.result.converged


def narrower(case: Case) -> float | None:
    """The fraction of the width a time-limited widening stopped at (its fold is of
    that narrower sheet, not of the spec's), or None."""
    m = re.search(r"widening stopped at ([0-9.]+) of the sheet's width",
                  case.result.optimizer.message if case.result is not None else "")
    return float(m.group(1)) if m else None


def row(case: Case) -> dict:
    r = case.result
    if r is None:
        return {"case": case.label, "status": "failed"}
    f = r.solution.fields
    gamma, tau, kappa, z = np.asarray(f.gamma), np.asarray(f.tau), curvature(r), height(r)
    e = r.energy
    return {
        "case": case.label,
        "status": r.status if narrower(case) is None else
        f"{r.status} (a fold of {narrower(case):g} of the width)",
        "E": e.total, "E_bend": e.bending_left + e.bending_right, "E_crease": e.crease,
        "gamma_mean": r.solution.shape()["gamma_mean"], "gamma_min": gamma.min(),
        "gamma_max": gamma.max(), "tau_amp": np.abs(tau).max(),
        "kappa_osc": np.ptp(kappa) / np.mean(kappa[:-1]), "z_range": np.ptp(z),
        "lobes": dominant_lobes(r), "s": case.seconds,
    }


COLUMNS = [("case", "case", "{}"), ("status", "status", "{}"), ("E", "E total", "{:.3f}"),
           ("E_bend", "E bending", "{:.3f}"), ("E_crease", "E crease", "{:.3f}"),
           ("gamma_mean", "mean gamma (rad)", "{:.3f}"),
           ("gamma_min", "gamma min", "{:.3f}"), ("gamma_max", "gamma max", "{:.3f}"),
           ("tau_amp", "max abs tau", "{:.3f}"), ("kappa_osc", "kappa ptp / mean", "{:.3f}"),
           ("z_range", "height range", "{:.4f}"), ("lobes", "tau harmonic", "{}"),
           ("s", "solve (s)", "{:.0f}")]


def table(title: str, cases: list[Case]) -> None:
    print(f"\n### {title}\n")
    print("| " + " | ".join(h for _, h, _ in COLUMNS) + " |")
    print("|" + "---|" * len(COLUMNS))
    for case in cases:
        d = row(case)
        cells = [fmt.format(d[k]) if k in d else "-" for k, _, fmt in COLUMNS]
        print("| " + " | ".join(cells) + " |")


# -- figures ---------------------------------------------------------------------------

def sweep_figure(k_cases, g_cases, w_cases) -> Path:
    quantities = [("E", "total energy E"), ("gamma_mean", "mean fold angle gamma (rad)"),
                  ("tau_amp", "torsion amplitude max |tau|"),
                  ("z_range", "height range of the crease")]
    sweeps = [("K (crease stiffness)", KS, k_cases, True),
              ("gamma0 (rest fold angle, rad)", [g for _, g in GAMMA0S][:len(g_cases)], g_cases,
               False),
              ("band width w (each side)", WIDTHS, w_cases, False)]
    fig, axes = plt.subplots(len(sweeps), len(quantities), figsize=(15, 10))
    for i, (xlabel, xs, cases, logx) in enumerate(sweeps):
        rows = [row(c) for c in cases]
        for j, (key, ylabel) in enumerate(quantities):
            ax = axes[i, j]
            pts = [(x, r[key]) for x, r, c in zip(xs, rows, cases, strict=True)
                   if key in r and shown(c)]
            if pts:
                ax.plot(*zip(*pts, strict=True), "o-", color=f"C{i}")
            if logx:
                ax.set_xscale("log")
            if key == "E":
                ax.set_yscale("log")
            ax.set_xlabel(xlabel)
            ax.set_ylabel(ylabel)
            ax.grid(alpha=0.3)
    fig.suptitle("A circle of radius 1 folded in an annulus: one parameter at a time "
                 "(others: K = 100, gamma0 = pi/2, w = 0.2; lengths in units of the radius)",
                 fontsize=11)
    fig.tight_layout(rect=(0, 0, 1, 0.96))
    return save(fig, "sweeps.png")


def lobes_figure(cases: list[Case]) -> Path:
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.4))
    for n, case in zip(LOBES, cases, strict=True):
        r = case.result
        if not shown(case):
            axes[0].plot([], [], " ", label=f"{n} lobes: {r.status if r else 'failed'}")
            continue
        f = r.solution.fields
        phi = np.asarray(f.s)  # arc length = angle on the unit circle
        lab = f"{n} lobes: E = {r.energy.total:.3f}"
        axes[0].plot(phi, f.gamma, label=lab)
        axes[1].plot(phi, f.tau, label=lab)
        axes[2].plot(phi, height(r), label=lab)
    for ax, ylabel in zip(axes, ["fold angle gamma (rad)", "torsion tau",
                                 "height z above the best-fit plane"], strict=True):
        ax.set_xlabel("s = angle around the circle (rad)")
        ax.set_ylabel(ylabel)
        ax.set_xticks(np.arange(0, 2 * PI + 0.1, PI / 2),
                      ["0", "pi/2", "pi", "3pi/2", "2pi"])
        ax.grid(alpha=0.3)
        ax.legend(fontsize=9)
    fig.suptitle("Closed starts with 2, 3 and 4 torsion lobes, each solved "
                 "(circle radius 1, w = 0.2, K = 100, gamma0 = pi/2)", fontsize=11)
    fig.tight_layout(rect=(0, 0, 1, 0.93))
    return save(fig, "lobes.png")


def height_figure(base: Case, k_cases: list[Case]) -> Path:
    fig = plt.figure(figsize=(14, 5))
    ax = fig.add_subplot(1, 2, 1)
    for K, case in zip(KS, k_cases, strict=True):
        if shown(case):
            ax.plot(case.result.solution.fields.s, height(case.result), label=f"K = {K}")
    ax.set_xlabel("s = angle around the circle (rad)")
    ax.set_ylabel("height z above the best-fit plane")
    ax.set_xticks(np.arange(0, 2 * PI + 0.1, PI / 2), ["0", "pi/2", "pi", "3pi/2", "2pi"])
    ax.grid(alpha=0.3)
    ax.legend(fontsize=9, title="w = 0.2, gamma0 = pi/2")
    ax.set_title("Height profile z(s) of the folded crease")
    ax3 = fig.add_subplot(1, 2, 2, projection="3d")
    r = base.result
    f = r.solution.fields
    xyz = np.asarray(f.crease_xyz)
    for side, colour in (("left", "C0"), ("right", "C3")):
        sd = r.solution.side(side)
        for i in range(0, len(xyz) - 1, 4):
            seg = np.stack([xyz[i], sd.exit_xyz[i]])
            ax3.plot(*seg.T, color=colour, lw=0.6, alpha=0.7)
    ax3.plot(*xyz.T, color="k", lw=2, label="crease")
    ax3.plot([], [], color="C0", label="rulings, inner band")
    ax3.plot([], [], color="C3", label="rulings, outer band")
    lim = 1.3
    ax3.set_xlim(-lim, lim)
    ax3.set_ylim(-lim, lim)
    ax3.set_zlim(-lim, lim)
    ax3.set_box_aspect((1, 1, 1))
    ax3.set_xlabel("x")
    ax3.set_ylabel("y")
    ax3.set_zlabel("z")
    ax3.legend(fontsize=8, loc="upper left")
    ax3.set_title(f"The natural fold (K = 100): a saddle, height range "
                  f"{np.ptp(height(r)):.3f}")
    fig.tight_layout()
    return save(fig, "height.png")


def dias_figure(k_cases: list[Case]) -> Path:
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.4))
    for K, case in zip(KS, k_cases, strict=True):
        r = case.result
        if not shown(case):
            continue
        s = r.solution.fields.s
        axes[0].plot(s, curvature(r), label=f"K = {K}")
        axes[1].plot(s, r.solution.fields.tau, label=f"K = {K}")
    rows = [row(c) for c in k_cases if shown(c)]
    ks = [K for K, c in zip(KS, k_cases, strict=True) if shown(c)]
    axes[2].plot(ks, [d["kappa_osc"] for d in rows], "o-",
                 label="curvature: (max - min) / mean")
    axes[2].plot(ks, [(d["gamma_max"] - d["gamma_min"]) for d in rows],
                 "s--", label="fold angle: max - min (rad)")
    axes[2].set_xscale("log")
    axes[2].set_xlabel("K (crease stiffness)")
    axes[2].set_ylabel("oscillation around the loop")
    for ax, ylabel in ((axes[0], "crease curvature kappa = kappa_g / cos(gamma/2)"),
                       (axes[1], "torsion tau")):
        ax.set_xlabel("s = angle around the circle (rad)")
        ax.set_ylabel(ylabel)
        ax.set_xticks(np.arange(0, 2 * PI + 0.1, PI / 2), ["0", "pi/2", "pi", "3pi/2", "2pi"])
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.legend(fontsize=9)
    fig.suptitle("Soft and stiff creases (Dias et al. 2012): curvature and torsion of the "
                 "folded circle (w = 0.2, gamma0 = pi/2)", fontsize=11)
    fig.tight_layout(rect=(0, 0, 1, 0.93))
    return save(fig, "dias.png")


def shapes_figure(cases: list[Case], flats: list[tuple[np.ndarray, np.ndarray]]) -> Path:
    fig, axes = plt.subplots(2, len(cases), figsize=(4.2 * len(cases), 8.2),
                             gridspec_kw={"height_ratios": [1.3, 1]})
    for j, (case, (xy, k)) in enumerate(zip(cases, flats, strict=True)):
        ax = axes[0, j]
        seg = np.stack([xy[:-1], xy[1:]], axis=1)
        lines = LineCollection(seg, cmap="coolwarm", linewidths=2.5)
        bound = max(np.abs(k).max(), 1e-9)
        lines.set_array(0.5 * (k[:-1] + k[1:]))
        lines.set_clim(-bound, bound)
        ax.add_collection(lines)
        ax.set_aspect("equal")
        ax.autoscale()
        ax.margins(0.1)
        fig.colorbar(lines, ax=ax, orientation="horizontal", fraction=0.05, pad=0.1,
                     label="kappa_g of the flat crease")
        r = case.result
        status = "FAILED: no feasible start" if r is None else \
            f"{r.status}, E = {r.energy.total:.3f}"
        ax.set_title(f"{case.label}\n{status}", fontsize=9)
        ax2 = axes[1, j]
        if r is not None:
            f = r.solution.fields
            ax2.plot(f.s, f.gamma, label="fold angle gamma (rad)")
            ax2.plot(f.s, f.tau, label="torsion tau")
            ax2.plot(f.s, height(r), label="height z")
            ax2.legend(fontsize=8)
        else:
            ax2.text(0.5, 0.5, "no fold", ha="center", va="center",
                     transform=ax2.transAxes)
        ax2.axhline(0, color="0.6", lw=0.8)
        ax2.set_xlabel("s (arc length)")
        ax2.grid(alpha=0.3)
    fig.suptitle("Closed creases (band width as labelled, K = 100, gamma0 = pi/2, 2 lobes):\n"
                 "the flat crease coloured by kappa_g (top), the fold along s (bottom)",
                 fontsize=10)
    fig.tight_layout(rect=(0, 0, 1, 0.93))
    return save(fig, "shapes.png")


def save(fig, name: str) -> Path:
    return study_cases.save(fig, OUT / name)


def mild_bean(path: Path, amplitude: float = 0.15, points: int = 240) -> Path:
    """Points of ``r = 1 + amplitude cos 2 phi`` (first point repeated at the end)."""
    phi = np.linspace(0.0, 2 * PI, points + 1)
    r = 1 + amplitude * np.cos(2 * phi)
    xy = np.column_stack([r * np.cos(phi), r * np.sin(phi)])
    np.savetxt(path, xy, delimiter=",", header="x,y", comments="", fmt="%.6f")
    return path


def flat_of(case: Case, mapping: dict) -> tuple[np.ndarray, np.ndarray]:
    """The flat crease and its kappa_g (from the spec, solved or not)."""
    from foldopt.pipeline import build_sheet
    spec = parse_spec(mapping, default_name=case.label, base_dir=ROOT / "configs")
    crease = build_sheet(spec).crease
    s = np.linspace(crease.s0, crease.s1, 600)
    return crease.position(s), np.broadcast_to(crease.kappa_g(s), s.shape)


def main(quick: bool = False) -> None:
    """``quick``: leave out the slow cases (the ellipse and the beans;
    each costs minutes, see docs/closed-creases.md)."""
    t0 = time.perf_counter()
    print("1. K", flush=True)
    k_cases = [solve(f"K = {K}", circle(K=K)) for K in KS]
    base = k_cases[KS.index(100)]
    print("1. gamma0", flush=True)
    gammas = GAMMA0S
    g_cases = [base if g == "pi/2" else solve(f"gamma0 = {g}", circle(gamma0=g))
               for g, _ in gammas]
    print("1. width", flush=True)
    w_cases = [base if w == 0.2 else solve(f"w = {w}", circle(width=w)) for w in WIDTHS]
    print("2. lobes", flush=True)
    l_cases = [base if n == 2 else
               solve(f"{n} lobes", circle(lobes=n, time_limit=None if quick else LOBE_TIME_LIMIT))
               for n in LOBES]
    base.label = "K = 100, gamma0 = pi/2, w = 0.2, 2 lobes"
    print("5. other closed curves", flush=True)
    s_cases, flats, shapes = [], [], []
    if not quick:
        mild_bean(ROOT / "configs" / "shapes" / "mild_bean.csv")
    shapes = [ellipse(),
              ("bean (bean_points.csv), w = 0.2", drawn("shapes/bean_points.csv")),
              ("bean (bean_points.csv), w = 0.05",
               drawn("shapes/bean_points.csv", width=0.05)),
              ("mild bean r = 1 + 0.15 cos 2phi, w = 0.2", drawn("shapes/mild_bean.csv"))]
    shapes = [] if quick else shapes
    s_cases = [solve(label, m) for label, m in shapes]
    flats = [flat_of(c, m) for c, (_, m) in zip(s_cases, shapes, strict=True)]
    for c, (label, _) in zip(s_cases, shapes, strict=True):
        c.label = label
    solved = time.perf_counter() - t0

    for c, K in zip(k_cases, KS, strict=True):
        c.label = f"K = {K}"
    table("1a. K (gamma0 = pi/2, w = 0.2)", k_cases)
    for c, (g, _) in zip(g_cases, gammas, strict=True):
        c.label = f"gamma0 = {g}"
    table("1b. gamma0 (K = 100, w = 0.2)", g_cases)
    for c, w in zip(w_cases, WIDTHS, strict=True):
        c.label = f"w = {w}"
    table("1c. band width (K = 100, gamma0 = pi/2)", w_cases)
    for c, n in zip(l_cases, LOBES, strict=True):
        c.label = f"{n} lobes"
    table("2. torsion lobes of the start (K = 100, gamma0 = pi/2, w = 0.2)", l_cases)
    done = [c for c in l_cases if c.converged]  # a capped iterate is no mode
    lowest = min(done, key=lambda c: c.result.energy.total) if done else None
    print(f"\nlowest-energy mode (of the converged solves): "
          f"{lowest.label if lowest else 'none converged'}")
    if s_cases:
        table("5. other closed creases (K = 100, gamma0 = pi/2, 2 lobes)", s_cases)
    for c in s_cases:
        if c.result is None:
            print(f"\n{c.label}: {c.error}")

    print()
    sweep_figure(k_cases, g_cases, w_cases)
    for c, n in zip(l_cases, LOBES, strict=True):
        c.label = f"{n} lobes"
    lobes_figure(l_cases)
    height_figure(base, k_cases)
    dias_figure(k_cases)
    if s_cases:
        shapes_figure(s_cases, flats)
    print(f"\nsolves: {solved:.0f} s; total: {time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    import sys

    if "--ellipse" in sys.argv[1:]:
        main_ellipse()
    else:
        if "--store" in sys.argv[1:]:  # keep every result there; --reuse reads them back
            study_cases.STORE.update(dir=ROOT / "runs" / "closed_creases_study",
                                     reuse="--reuse" in sys.argv[1:])
        main(quick="--quick" in sys.argv[1:])
