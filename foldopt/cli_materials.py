"""The ``materials`` command: the shipped material table (added by ``register``)."""

from __future__ import annotations

import json
import math
from typing import Annotated

import typer
from rich.markup import escape
from rich.table import Table

from foldopt.cli_common import out


def materials(
    as_json: Annotated[
        bool, typer.Option("--json", help="The table as JSON, for scripts.")
    ] = False,
    sources: Annotated[
        bool, typer.Option("--sources", help="Also print the basis of every value.")
    ] = False,
) -> None:
    """List the shipped materials: thickness, modulus, Poisson ratio, crease stiffness, K."""
    from foldopt import materials as mat
    from foldopt.units import MODEL_LIMIT, format_quantity

    lo, hi = (1e3 * x for x in mat.HAND_SIZES)
    rows = []
    for m in mat.table():
        k_lo, k_hi = mat.hand_sized_K(m)
        rows.append((m, k_lo, k_hi))
    if as_json:
        typer.echo(json.dumps([
            {
                "name": m.name,
                "description": m.description,
                **{key: {"value_si": getattr(m, key).si, "given": getattr(m, key).text,
                         "source": getattr(m, key).source,
                         "estimate": getattr(m, key).estimate} for key in mat.PROPERTIES},
                "bending_modulus_Nm": m.bending_modulus,
                "origami_length_m": m.origami_length,
                "K_hand_sized": [k_lo, k_hi],
            }
            for m, k_lo, k_hi in rows
        ]))
        return

    def shown(value, text: str) -> str:
        return f"{text}{' ~' if value.estimate else ''}"

    table = Table(header_style="bold", box=None, pad_edge=False)
    for name, justify in (("name", "left"), ("thickness", "right"), ("E", "right"),
                          ("nu", "right"), ("crease k (N*m/m)", "right"), ("B (N*m)", "right"),
                          ("B/k", "right"), (f"K, L = {lo:g}-{hi:g} mm", "right")):
        # the name is what a spec types: never cut it; in a narrow terminal the other
        # columns fold onto a second line rather than lose digits
        table.add_column(name, justify=justify, overflow="fold", no_wrap=name == "name",
                         min_width=max((len(m.name) for m, _, _ in rows), default=4)
                         if name == "name" else None)
    for m, k_lo, k_hi in rows:
        table.add_row(
            m.name,
            shown(m.thickness, format_quantity(m.thickness.si, "mm", 3)),
            shown(m.youngs_modulus, format_quantity(m.youngs_modulus.si, "GPa", 3)),
            shown(m.poisson_ratio, f"{m.poisson_ratio.si:g}"),
            shown(m.crease_stiffness, f"{m.crease_stiffness.si:.3g}"),
            f"{m.bending_modulus:.3g}",
            format_quantity(m.origami_length, "mm", 3),
            f"{k_lo:.3g}-{k_hi:.3g}",
        )
    out.print(table)
    out.print(escape(
        f"~ an estimate (a typical value or a reasoned guess; measure your own sheet where it "
        f"matters). B = E t^3 / (12 (1 - nu^2)); K = 8 k L / (B sin^2(gamma0/2)) at "
        f"gamma0 = {math.degrees(mat.HAND_GAMMA0):g} deg for a model length unit L from "
        f"{lo:g} to {hi:g} mm (the radius of a hand-sized circular crease). Use one with "
        f"`material: {{name: NAME, gamma0: 90 deg}}` and `units: {{length: mm}}`; "
        f"docs/units.md derives the mapping."), soft_wrap=True)
    out.print(escape(f"Note: {MODEL_LIMIT}."), soft_wrap=True)
    if sources:
        for m, _, _ in rows:
            out.print(f"\n[bold]{escape(m.name)}[/]: {escape(m.description)}")
            for key in mat.PROPERTIES:
                value = getattr(m, key)
                flag = " (estimate)" if value.estimate else ""
                out.print(escape(f"  {key} = {value.text}{flag}: {value.source}"), soft_wrap=True)


def register(app: typer.Typer) -> None:
    """Add the ``materials`` command to ``app``."""
    app.command("materials")(materials)
