"""The page of one result: the folded sheet, the pattern, the fields, the numbers."""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path

import numpy as np

from foldopt.conventions import EXIT_CLASSES, FOLDED, SIDES
from foldopt.report import figures as fg
from foldopt.report.labels import DENSITY, ENERGY, LENGTH, MODEL, PER_LENGTH, PageUnits
from foldopt.report.page import esc, figure_html, relative_link, render
from foldopt.report.scene import COLOR_FIELDS, Scene, color_range, scene_from_result
from foldopt.result import (
    Configuration,
    Result,
    crease_rows,
    crease_view,
    in_physical_units,
    pattern_creases,
)

#: Files beside a result that its page links to, when named after it
#: (``<stem>.<ext>`` or ``<stem>_<figure>.<ext>``, as ``foldopt plot`` names them).
LINKED_SUFFIXES = (".obj", ".stl", ".ply", ".svg", ".fold", ".png", ".pdf", ".csv", ".json")


#: Rulings per side and points per ruling of the surface grid of the 3-D view (the
#: link and the crease use every grid point); within ``figures.MAX_GRID_RATIO``.
SURFACE_ROWS, SURFACE_SEGMENTS = 51, 40


def _v0_values(inv_v0: np.ndarray) -> list:
    """``v0 = 1 / inv_v0``, "∞" where the rulings are parallel (``inv_v0 == 0``)."""
    with np.errstate(divide="ignore"):
        v0 = fg.compact(1.0 / np.asarray(inv_v0, dtype=float))
    return ["∞" if x is None else x for x in v0]


def _readout(config: Configuration, units: PageUnits = MODEL) -> list[dict]:
    """The readout of ruling ``i`` of one crease: ``s``, fold angle, torsion, and per
    side its ruling angle, ``v0``, ruling energy, Upsilon at the exit and exit class
    (labelled with ``units``)."""
    f = config.fields
    readout: list[dict] = [{"group": "", "items": [
        ("s" + units.suffix(LENGTH), fg.compact(f.s)),
        ("fold angle γ (°)", fg.compact(np.degrees(f.gamma))),
        ("torsion τ" + units.suffix(PER_LENGTH), fg.compact(f.tau)),
    ]}]
    for name in SIDES:
        side = config.side(name)
        readout.append({"group": f"{name}:", "items": [
            ("β (°)", fg.compact(np.degrees(side.beta))),
            ("v0" + units.suffix(LENGTH), _v0_values(side.inv_v0)),
            ("e_R" + units.suffix(DENSITY), fg.compact(units.shown(DENSITY, side.ruling_energy))),
            ("Υ at exit", fg.compact(side.upsilon_exit)),
            ("exits through", [EXIT_CLASSES.get(int(e), "?") for e in side.exit_through]),
        ]})
    return readout


def link_data(result: Result, scene: Scene, units: PageUnits = MODEL) -> dict:
    """What the page script needs to mark ruling ``i`` of crease ``c``: its segments and
    a readout (one entry per crease of the scene)."""
    links = []
    for c, crease in zip(pattern_creases(result), scene.creases, strict=True):
        links.append({
            "label": crease.label,
            "s": fg.compact(crease.s),
            "families": [{"label": fam.label,
                          "a3": fg.compact(fam.a_xyz), "b3": fg.compact(fam.b_xyz),
                          "a2": fg.compact(fam.a_xy), "b2": fg.compact(fam.b_xy)}
                         for fam in crease.families],
            "readout": _readout(c.unsigned().solution, units),
        })
    return {"links": links}


def _num(x: float, digits: int = 6) -> str:
    return f"{x:.{digits}g}" if math.isfinite(x) else "—"


def _energy_text(joules: float, units: PageUnits, digits: int = 5) -> str:
    """An energy as a card shows it: ``"0.92934 mJ"`` (a model energy: the number)."""
    return _num(float(units.shown(ENERGY, joules)), digits) + units.after(ENERGY)


def _crease_text(result: Result, units: PageUnits) -> str:
    """The header's line on the crease(s): ``K``, ``gamma0``, the arc length."""
    if result.creases:
        cs = result.creases
        Ks = sorted({c.K for c in cs})
        g0s = sorted({c.gamma0 for c in cs})
        return (f"{len(cs)} creases ({' '.join(c.assignment for c in cs)}) · K = "
                f"{', '.join(f'{k:g}' for k in Ks)} · γ0 = "
                f"{', '.join(f'{g:.4g}' for g in g0s)} rad")
    return (f"K = {result.K:g} · γ0 = {result.gamma0:.4g} rad "
            f"({math.degrees(result.gamma0):.1f}°) · "
            f"s from {result.s0:.4g} to {result.s1:.4g}{units.after(LENGTH)}")


def _material_text(result: Result, units: PageUnits) -> tuple[str, str] | None:
    """The header's lines on the material and on the units (None in model units), the
    numbers ``foldopt info`` prints."""
    from foldopt.units import format_energy, format_quantity

    system = result.units
    if not units.physical or system is None:
        return None
    name = f"{system.material}: " if system.material else ""
    return (f"material {name}t = {format_quantity(system.thickness, units.length)}, "
            f"E = {format_quantity(system.youngs_modulus, 'GPa')}, ν = {system.poisson_ratio:g}, "
            f"k = {system.crease_stiffness:.4g} N·m/m, B = {system.bending_modulus:.4g} N·m",
            f"lengths in {units.length} (1 model length = {system.length_scale:.6g} "
            f"{units.length}), energies in joules (1 model energy = B/2 = "
            f"{format_energy(system.energy_scale)})")


def header_html(result: Result, source: Path, units: PageUnits = MODEL) -> str:
    opt = result.optimizer
    chip = ('<span class="chip">converged</span>' if opt.success
            else '<span class="chip bad">NOT converged</span>')
    if result.status == FOLDED and result.degree is not None and not result.degree.converged:
        # as the summary's outcome line says: of a fold (a flat sheet or a failed solve
        # has no fold to converge)
        chip += (f' <span class="chip warn" title="{esc(result.degree.describe())}">'
                 'not converged in degree</span>')
    rows = crease_rows(result)
    g_lo, g_hi = min(r["gamma_min"] for r in rows), max(r["gamma_max"] for r in rows)
    cards = [
        ("total energy", _energy_text(result.energy.total, units)),
        ("planar-uniform", _energy_text(result.baseline_energy.total, units)),
        ("energy / planar-uniform", f"{result.baseline_ratio:.3g} ×")
        if result.baseline_ratio is not None else ("reduction", result.against_baseline),
        ("fold angle γ", f"{math.degrees(g_lo):.1f}° … {math.degrees(g_hi):.1f}°"),
        ("smallest Υ at the exits", f"{opt.constraint_margin:.4g}"),
    ]
    material = _material_text(result, units)
    note = _reduction_note(result)
    # a card with a caveat: a tooltip, and the note below
    tips = {"reduction": note, "energy / planar-uniform": note}

    def card(k: str, v: str) -> str:
        tip = tips.get(k, "")
        title, mark = (f' title="{esc(tip)}"', " *") if tip else ("", "")
        return (f'<div class="card"{title}><div class="k">{esc(k)}{mark}</div>'
                f'<div class="v">{esc(v)}</div></div>')

    cards_html = "".join(card(k, v) for k, v in cards)
    material_html = "".join(f"<br>{esc(line)}" for line in material or ())
    note_html = f'<p class="note">* {esc(note)}</p>' if note else ""
    return (
        f"<h1>{esc(result.name)}</h1>"
        f'<div class="sub">{chip} mode <b>{esc(result.mode)}</b> · '
        f"{esc(_crease_text(result, units))} · {esc(source.name)}{material_html}</div>"
        f'<div class="cards">{cards_html}</div>{note_html}'
    )


def _reduction_note(result: Result) -> str:
    """The reduction's caveat (:attr:`foldopt.result.Result.reduction_note`) as a
    sentence on its own, or empty."""
    note = result.reduction_note
    return f"Reduction against the planar-uniform fold: {note}." if note else ""


def crease_table(result: Result, units: PageUnits = MODEL) -> str:
    """The creases of a pattern, one row each (:func:`foldopt.result.crease_rows`); a
    closed pattern's with how far each circle misses closing (its seam gap)."""
    closed = result.closed
    head = ("crease", "s" + units.suffix(LENGTH), "M/V", "γ min (°)", "γ mean (°)",
            "γ max (°)", "|τ| max" + units.suffix(PER_LENGTH), "energy share",
            *(("seam gap" + units.suffix(LENGTH),) if closed else ()))
    body = "".join(
        f'<tr><td class="num">{r["index"]}</td><td>{r["s0"]:.4g}\u00a0…\u00a0{r["s1"]:.4g}</td>'
        f'<td>{esc(r["assignment"])}</td>'
        + "".join(f'<td class="num">{math.degrees(r[k]):.2f}</td>'
                  for k in ("gamma_min", "gamma_mean", "gamma_max"))
        + f'<td class="num">{r["tau_max_abs"]:.3g}</td>'
        f'<td class="num">{100 * r["share"]:.1f} %</td>'
        + (f'<td class="num">{r["seam_gap"]:.1e}</td>' if closed else "")
        + "</tr>"
        for r in crease_rows(result))
    num = ' class="num"'
    cells = "".join(f"<th{num if i >= 3 else ''}>{esc(h)}</th>" for i, h in enumerate(head))
    return f"<table><tr>{cells}</tr>{body}</table>"


def energy_table(result: Result, units: PageUnits = MODEL) -> str:
    """The energies of the fold and of its planar-uniform baseline (in ``units``)."""
    sol, base = result.energy.shown(), result.baseline_energy.shown()

    def shown(x: float) -> str:
        return _num(float(units.shown(ENERGY, x)))

    rows = "".join(
        f'<tr><td>{esc(k.replace("_", " "))}</td><td class="num">{shown(sol[k])}</td>'
        f'<td class="num">{shown(base[k])}</td></tr>'
        for k in ("bending_left", "bending_right", "crease", "total"))
    unit = esc(units.suffix(ENERGY))
    return (f'<table><tr><th>energy</th><th class="num">solution{unit}</th>'
            f'<th class="num">planar-uniform{unit}</th></tr>{rows}</table>'
            + (f"<p>Energy: <b>{esc(result.against_baseline)}</b> *.</p>" if result.closed
               else f"<p>Reduction against the planar-uniform fold: "
                    f"<b>{esc(result.against_baseline)}</b> (Badger 2019 eq. 21)"
                    + (" *" if result.reduction_note else "") + ".</p>"))


def optimizer_table(result: Result) -> str:
    o = result.optimizer
    rows = [
        ("status", "converged" if o.success else "NOT converged"),
        ("message", o.message),
        ("iterations", o.iterations),
        ("evaluations", o.evaluations),
        ("seconds", f"{o.seconds:.3g}"),
        ("smallest Υ at the exits",
         f"{o.constraint_margin:.4g} (required ≥ {o.margin_required:g})"),
    ]
    return "<table>" + "".join(f"<tr><td>{esc(k)}</td><td>{esc(v)}</td></tr>"
                               for k, v in rows) + "</table>"


def versions_table(result: Result) -> str:
    from foldopt.report.page import plotly_versions

    keys = ("foldopt_version", "numpy_version", "scipy_version", "created")
    rows = [(k.replace("_version", "").replace("_", " "), result.metadata[k])
            for k in keys if k in result.metadata]
    rows += [(k.replace("_", " "), v) for k, v in sorted(result.metadata.items())
             if k not in keys and k != "arrays"]  # "arrays": in_physical_units' mark
    from foldopt import __version__

    rows.append(("this page", f"foldopt {__version__}, {plotly_versions()}"))
    return "<table>" + "".join(f"<tr><td>{esc(k)}</td><td>{esc(v)}</td></tr>"
                               for k, v in rows) + "</table>"


def files_beside(source: Path, page: Path) -> list[Path]:
    """The result file and the files named after it in its folder (exports, figures)."""
    stem = source.stem
    found = [source]
    for p in sorted(source.parent.iterdir()):
        if p == source or p.resolve() == page.resolve() or not p.is_file():
            continue
        if p.suffix.lower() in LINKED_SUFFIXES and (
                p.stem == stem or p.stem.startswith(stem + "_")):
            found.append(p)
    return found


def files_html(source: Path, page: Path) -> str:
    items = "".join(f'<li><a href="{esc(relative_link(p, page))}">{esc(p.name)}</a></li>'
                    for p in files_beside(source, page))
    return (f'<ul class="files">{items}</ul><p class="hint">Exports (<code>foldopt export</code>)'
            " and figures (<code>foldopt plot</code>) named after the result are listed when "
            "they are beside it.</p>")


def spec_html(text: str, hang: int = 4) -> str:
    """The spec as a box of its lines, each its own block: a line too long for the box
    wraps (``page.css``), its continuation ``hang`` characters deeper than the line
    starts, so that it does not read as a key of its own."""
    lines = []
    for line in text.rstrip("\n").split("\n"):
        deep = len(line) - len(line.lstrip(" ")) + hang
        lines.append(f'<span style="padding-left:{deep}ch;text-indent:-{deep}ch">'
                     f"{esc(line)}</span>")
    return f'<pre class="spec">{"".join(lines)}</pre>'


def _pattern_hint(result: Result) -> str:
    mv = ('<b style="color:{M}">red: mountain</b>, <b style="color:{V}">blue: valley</b>'
          .format(**fg.MV_COLORS))
    if result.creases:
        return (f"the creases ({mv}, numbered in the legend), the rulings of every strip "
                "(a colour each; the bands by the sheet's edge grey)")
    word = {"M": "a mountain", "V": "a valley"}[pattern_creases(result)[0].assignment]
    return (f"the crease (black; {word} seen from +z), the rulings of each side "
            f'(<span style="color:{fg.SIDE_COLORS[0]}">left</span>, '
            f'<span style="color:{fg.SIDE_COLORS[1]}">right</span>)')


def _creases_html(result: Result, units: PageUnits) -> str:
    return f"<h2>Creases</h2>{crease_table(result, units)}" if result.creases else ""


def _along_html(result: Result, units: PageUnits) -> str:
    """The fields along each crease, each with the readout of its marked ruling."""
    hint = ("Hover the plots along the crease below (or the crease in either view) to mark "
            "that ruling in magenta in the 3-D view and the pattern.")
    if not result.creases:
        fields = figure_html(fg.fields_figure(result, units=units), "fields")
        return (f'<div class="readout" id="readout-0"><span>{hint}</span></div>'
                f'<h2>Along the crease</h2><div class="panel">{fields}</div>')
    parts = []
    for c in result.creases:
        view = crease_view(result, c, unsigned=True)  # a valley's fold angle shown > 0
        fields = figure_html(fg.fields_figure(view, crease=c.index, units=units),
                             f"fields-{c.index}")
        parts.append(f"<h2>Along crease {c.index} ({esc(c.assignment)})</h2>"
                     f'<div class="readout" id="readout-{c.index}"><span>{hint}</span></div>'
                     f'<div class="panel">{fields}</div>')
    return "".join(parts)


def page_for(result: Result, source: Path, out: Path) -> Callable[[str | None], str]:
    """Build the figures of ``result`` (read from ``source``); return the function that
    renders its page (to be written at ``out``).

    A result with units is shown in them: converted here, once
    (:func:`foldopt.result.in_physical_units`), and every figure and table is told
    which units it shows (:class:`foldopt.report.labels.PageUnits`)."""
    result = in_physical_units(result)
    units = PageUnits.of(result)
    scene = scene_from_result(result, rows=SURFACE_ROWS, segments=SURFACE_SEGMENTS,
                              units=units)
    baseline = scene_from_result(result, "baseline", rows=SURFACE_ROWS,
                                 segments=SURFACE_SEGMENTS, units=units)
    ranges = {key: color_range(key, [scene]) for key in COLOR_FIELDS}
    folded = figure_html(fg.folded_figure(scene, baseline, ranges, units=units), "folded")
    pattern = figure_html(fg.pattern_figure(scene, units=units), "pattern")
    data = link_data(result, scene, units)
    header = header_html(result, source, units)
    along = _along_html(result, units)
    body = f"""
<h2>Folded sheet</h2>
<div class="row">
 <div><p class="hint">Drag to turn, scroll to zoom, the house icon (top right) resets the view.
 The menu picks the colour; click <i>planar-uniform baseline</i> in the legend to show the
 fold it is compared with.</p><div class="panel">{folded}</div></div>
 <div><p class="hint">The flat pattern at true aspect ratio: {_pattern_hint(result)}, planar
 pieces no ruling reaches (grey).</p><div class="panel">{pattern}</div></div>
</div>
{along}
<div class="cols">
 <div>{_creases_html(result, units)}<h2>Energies</h2>{energy_table(result, units)}
 <h2>Optimizer</h2>{optimizer_table(result)}
 <h2>Versions</h2>{versions_table(result)}<h2>Files</h2>{files_html(source, out)}</div>
 <div><h2>Spec</h2>{spec_html(result.spec_yaml)}</div>
</div>
"""

    def build(plotly_src: str | None) -> str:
        return render(f"{result.name} — foldopt", header, body, data, plotly_src=plotly_src)

    return build
