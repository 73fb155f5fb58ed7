"""What a report page draws, as plain data built from a result (numpy only).

A :class:`Scene` is lists of things, so that a result with several creases or
closed creases (more strips, more ruling families) adds items, not kinds:

- :class:`RuledSurface`: one developable piece swept by the rulings of one
  family, as a structured grid (rows = rulings, columns = points along each
  ruling from the crease to its exit), folded and flat, with the value of
  every colour field at every vertex;
- :class:`FlatPiece`: a piece of the sheet that no ruling reaches (it stays
  planar: curvature and ruling energy 0), as a fan polygon;
- :class:`Crease`: a crease polyline, folded and flat, with the ruling
  families that start on it (one per side) sampled at every grid point, which
  is what the hover link marks;
- the flat outline of the sheet.

The colour fields [Badger 2019; ``docs/geometry.md``]: along the ruling at
``s``, at distance ``v`` from the crease, the normalized coordinate is
``Upsilon = 1 - v / v0`` (Eq. 11, written with the always finite ``1 / v0``),
the principal curvature is ``kappa_p(s, v) = kappa_p(s) / Upsilon``, and the
ruling energy ``e_R(s)`` (Eq. 23) is one number per ruling.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from foldopt.conventions import SIDES
from foldopt.export import MV_WORDS, build_mesh, ruling_indices, sheet_loops
from foldopt.report.labels import DENSITY, MODEL, PageUnits
from foldopt.result import Configuration, Result, pattern_creases, strips

#: The colour fields a surface carries: key -> (title, kind). ``kind`` picks the
#: colour scale: "signed" (diverging, symmetric about 0), "positive" (from 0),
#: "upsilon" (from 0, low values are the ones to look at), "side" (one colour each).
COLOR_FIELDS: dict[str, tuple[str, str]] = {
    "kappa": ("principal curvature κ_p(s, v)", "signed"),
    "ruling_energy": ("ruling energy e_R(s)", "positive"),
    "upsilon": ("Υ = 1 - v/v0", "upsilon"),
    "side": ("side", "side"),
}

#: Points per ruling of the surface grid (crease to exit).
SEGMENTS = 8


@dataclass(frozen=True)
class RuledSurface:
    """One ruled (developable) piece of the sheet as a structured grid.

    ``xyz[i, j]`` (folded) and ``xy[i, j]`` (flat) are the same material point,
    on ruling ``i`` at ``v = j / (k - 1) * v_exit``; ruling ``i`` starts at grid
    point ``index[i]`` of crease ``crease``. ``values[field]`` is ``(m, k)``.
    """

    label: str
    crease: int
    side: int
    index: np.ndarray
    xyz: np.ndarray
    xy: np.ndarray
    values: dict[str, np.ndarray]


@dataclass(frozen=True)
class FlatPiece:
    """A planar piece no ruling reaches: polygon ``xyz``/``xy``, vertex 0 the fan apex."""

    label: str
    side: int
    xyz: np.ndarray
    xy: np.ndarray

    @property
    def values(self) -> dict[str, float]:
        """The colour fields of a planar piece: no bending (``Upsilon`` shown as 1)."""
        return {"kappa": 0.0, "ruling_energy": 0.0, "upsilon": 1.0, "side": float(self.side)}


@dataclass(frozen=True)
class RulingFamily:
    """The rulings of one side of a crease at every grid point: segments ``a -> b``;
    they span strip ``strip`` of the sheet, of ``kind`` ``"band"`` or ``"between"``
    (:class:`foldopt.result.Strip`; a single crease: two bands, its sides)."""

    label: str
    side: int
    strip: int
    kind: str
    a_xyz: np.ndarray
    b_xyz: np.ndarray
    a_xy: np.ndarray
    b_xy: np.ndarray


@dataclass(frozen=True)
class Crease:
    """A crease polyline on its grid ``s``, folded and flat, with its ruling families;
    ``assignment`` ``"M"`` (mountain) or ``"V"`` (valley)
    (:func:`foldopt.result.pattern_creases`)."""

    label: str
    assignment: str
    s: np.ndarray
    xyz: np.ndarray
    xy: np.ndarray
    families: tuple[RulingFamily, ...]


@dataclass(frozen=True)
class Scene:
    """Everything a page draws of one configuration."""

    surfaces: tuple[RuledSurface, ...]
    pieces: tuple[FlatPiece, ...]
    creases: tuple[Crease, ...]
    outlines_xy: tuple[np.ndarray, ...]

    def points_xyz(self) -> np.ndarray:
        """Every folded point drawn (for the extent of a view)."""
        parts = [s.xyz.reshape(-1, 3) for s in self.surfaces]
        parts += [p.xyz for p in self.pieces] + [c.xyz for c in self.creases]
        return np.concatenate(parts)


def surface_values(config: Configuration, side_name: str, index: np.ndarray,
                   t: np.ndarray, units: PageUnits = MODEL) -> dict[str, np.ndarray]:
    """The colour fields on the grid ``(index, t)``, ``v = t * v_exit`` (see module doc);
    the ruling energy in the unit ``units`` names (the rest is as ``config`` has it)."""
    side = config.side(side_name)
    v = side.v_exit[index][:, None] * t[None, :]
    upsilon = 1.0 - v * side.inv_v0[index][:, None]
    with np.errstate(divide="ignore", invalid="ignore"):
        kappa = side.kappa_p[index][:, None] / upsilon
    energy = np.broadcast_to(units.shown(DENSITY, side.ruling_energy[index])[:, None], v.shape)
    return {
        "kappa": kappa,
        "ruling_energy": np.array(energy),
        "upsilon": upsilon,
        "side": np.full(v.shape, float(SIDES.index(side_name))),
    }


def _flat_pieces(result: Result, which: str) -> list[FlatPiece]:
    """The planar end pieces of :func:`foldopt.export.build_mesh` (of every strip:
    :func:`foldopt.export_pattern.build_pattern_mesh`), as fan polygons (a closed crease
    has no ends, so none)."""
    if result.closed:
        return []
    if result.creases:
        from foldopt.export_pattern import build_pattern_mesh

        mesh = build_pattern_mesh(result, rulings=2, segments=1, planar=True,
                                  configuration=which)
    else:
        mesh = build_mesh(result, rulings=2, segments=1, planar=True, configuration=which)
    faces, sides = mesh.faces[mesh.planar], mesh.side[mesh.planar]
    pieces = []
    apex = faces.min(axis=1)  # every fan triangle is (apex, apex + j, apex + j + 1)
    for a in np.unique(apex):
        verts = np.unique(faces[apex == a])
        side = int(sides[apex == a][0])
        pieces.append(FlatPiece(label=f"{SIDES[side]} planar", side=side,
                                xyz=mesh.xyz[verts], xy=mesh.xy[verts]))
    return pieces


def scene_from_result(result: Result, which: str = "solution", *,
                      rows: int | None = None, segments: int = SEGMENTS,
                      units: PageUnits = MODEL) -> Scene:
    """The scene of ``result.solution`` (or ``which="baseline"``): one surface per strip
    of the sheet (:func:`foldopt.result.strips`; a single crease: its left and right
    side), one crease per crease of the pattern, each with the ruling families that
    start on it.

    ``rows`` rulings per strip make the surface grid (default: every grid point);
    the creases and their ruling families are always sampled at every grid point.
    Positions are in ``result``'s units (:func:`foldopt.result.in_physical_units` for
    real ones); ``units`` picks the unit the ruling energy is shown in.
    """
    cs = pattern_creases(result)
    single = not result.creases
    t = np.linspace(0.0, 1.0, segments + 1)
    surfaces: list[RuledSurface] = []
    families: list[list[RulingFamily]] = [[] for _ in cs]
    for st in strips(result, which):
        config: Configuration = getattr(cs[st.crease], which)
        f, side, k = config.fields, st.rulings, SIDES.index(st.side)
        index = ruling_indices(len(f.s), rows)
        v = side.v_exit[index][:, None, None] * t[None, :, None]
        label = st.side if single else f"strip {st.index}"
        surfaces.append(RuledSurface(
            label=label, crease=st.crease, side=k, index=index,
            xyz=f.crease_xyz[index][:, None, :] + v * side.ruling_xyz[index][:, None, :],
            xy=f.crease_xy[index][:, None, :] + v * side.ruling_xy[index][:, None, :],
            values=surface_values(config, st.side, index, t, units),
        ))
        families[st.crease].append(RulingFamily(
            label=label, side=k, strip=st.index, kind=st.kind,
            a_xyz=f.crease_xyz, b_xyz=f.crease_xyz + side.v_exit[:, None] * side.ruling_xyz,
            a_xy=f.crease_xy, b_xy=f.crease_xy + side.v_exit[:, None] * side.ruling_xy,
        ))
    creases = []
    for c, fam in zip(cs, families, strict=True):
        f = getattr(c, which).fields
        word = MV_WORDS[c.assignment]
        creases.append(Crease(label=f"crease ({word} seen from +z)" if single
                              else f"crease {c.index} ({word})", assignment=c.assignment,
                              s=f.s, xyz=f.crease_xyz, xy=f.crease_xy, families=tuple(fam)))
    if single:
        outlines = sheet_loops(getattr(result, which), closed=result.closed)
    else:
        from foldopt.export_pattern import pattern_outline

        outlines = pattern_outline(result)
    return Scene(surfaces=tuple(surfaces), pieces=tuple(_flat_pieces(result, which)),
                 creases=tuple(creases), outlines_xy=tuple(outlines))


def color_range(field: str, scenes: Sequence[Scene], *, percentile: float = 99.0
                ) -> tuple[float, float]:
    """The colour range of ``field`` over ``scenes``: robust (a percentile of the
    vertex values, so that a few points near an edge of regression, where
    ``kappa_p / Upsilon`` grows without bound, do not wash out the rest)."""
    kind = COLOR_FIELDS[field][1]
    if kind == "side":
        return 0.0, 1.0
    values = [np.ravel(s.values[field]) for sc in scenes for s in sc.surfaces]
    values += [np.array([p.values[field]]) for sc in scenes for p in sc.pieces]
    v = np.concatenate(values) if values else np.zeros(1)
    v = v[np.isfinite(v)]
    if v.size == 0:
        v = np.zeros(1)
    if kind == "signed":
        top = float(np.percentile(np.abs(v), percentile))
        top = top if top > 0 else 1.0
        if v.min() >= 0:
            return 0.0, top
        if v.max() <= 0:
            return -top, 0.0
        return -top, top
    top = float(np.percentile(v, percentile))
    lo = 0.0 if kind in ("positive", "upsilon") else float(v.min())
    return lo, top if top > lo else lo + 1.0
