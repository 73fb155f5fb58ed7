"""The plan of a sweep: the base spec, the axes and every point, named and checked.

Points are not stored: point ``k`` (C order of the grid; zip: the pair
number) is computed from the axes when asked for, so a plan of a million
points costs what its axes cost. Planning checks, before anything runs:

- the grid syntax and its size (:func:`~foldopt.sweep.axes.grid_size`);
- the base spec with ``--set`` applied, and that every axis key exists;
- every point whose coordinates differ from the first point's along at
  most one axis (each value of each axis, with the others at their first
  value; zip: every point), so a bad value is refused naming a real point;
- every point, when the sweep has at most :data:`FULL_CHECK_POINTS`.

In a larger sweep a combination of values that is invalid only together
(say ``basis.degree = 2`` with four ``fold.gamma`` coefficients) is found
when its point runs: a failed point with the spec's message.
"""

from __future__ import annotations

import difflib
import itertools
import json
import os
import re
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any, overload

from foldopt.conventions import is_valid_name
from foldopt.spec import (
    Spec,
    SpecError,
    apply_overrides,
    parse_overrides,
    parse_spec,
    with_overrides,
)
from foldopt.specfile import load_spec_file
from foldopt.sweep.axes import (
    Axis,
    SweepError,
    axis_length,
    check_zip,
    grid_size,
    make_axis,
    parse_grid,
)

#: Keys of the ``sweep:`` section of a spec file.
SWEEP_KEYS = ("grid", "zip", "out", "jobs", "warm", "compact")

#: Sweeps of at most this many points have every point's spec checked before they run.
FULL_CHECK_POINTS = 1_000

#: Point file stems longer than this make every point numbered (``p00012``).
MAX_STEM = 200


class Point:
    """One point of a sweep (made on demand by :class:`SweepPlan`).

    Attributes
    ----------
    index : position in C order of the grid (zip: the pair number).
    coords : index along each axis (zip: the same number for every axis).
    stem : file stem, from the parameter values, e.g. ``K=10_gamma0=0.785398``.
    """

    __slots__ = ("__dict__", "coords", "index", "plan", "stem")

    def __init__(self, plan: SweepPlan, index: int) -> None:
        self.plan = plan
        self.index = index
        self.coords = plan.coords(index)
        self.stem = plan.stem(index)

    @property
    def file(self) -> str:
        return f"{self.stem}.h5"

    @cached_property
    def spec(self) -> Spec:
        """The validated spec of this point (raises :class:`SweepError`)."""
        return self.plan.spec(self.index)

    @cached_property
    def spec_yaml(self) -> str:
        """Its resolved YAML (what a point file's ``spec_yaml`` must equal to be kept)."""
        return self.spec.to_yaml()

    def __repr__(self) -> str:
        return f"Point({self.index}, {self.stem!r})"


class PointList(Sequence[Point]):
    """The points of a plan, made when indexed or iterated."""

    def __init__(self, plan: SweepPlan) -> None:
        self._plan = plan

    def __len__(self) -> int:
        return self._plan.size

    @overload
    def __getitem__(self, k: int) -> Point: ...

    @overload
    def __getitem__(self, k: slice) -> list[Point]: ...

    def __getitem__(self, k):
        if isinstance(k, slice):
            return [Point(self._plan, i) for i in range(*k.indices(len(self)))]
        if not -len(self) <= k < len(self):
            raise IndexError(k)
        return Point(self._plan, k % len(self))

    def __iter__(self) -> Iterator[Point]:
        return (Point(self._plan, i) for i in range(len(self)))


def _safe(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9._+-]", "_", text, flags=re.ASCII) or "_"


def _point_name(base: str, stem: str, index: int) -> str:
    name = f"{base}.{stem.replace('=', '-')}"
    if is_valid_name(name):
        return name
    name = f"{base[:90]}.p{index:05d}"
    return name if is_valid_name(name) else f"sweep.p{index:05d}"


@dataclass(frozen=True)
class SweepPlan:
    """A checked sweep: the base spec, the axes, and how it was asked for.

    ``base`` is the spec mapping with ``--set`` applied (without its ``sweep``
    section); point ``k`` is ``base`` with :meth:`pairs` ``(k)`` applied.
    """

    name: str
    axes: tuple[Axis, ...]
    zipped: bool
    base: Mapping[str, Any]
    base_yaml: str
    options: Mapping[str, Any] = field(default_factory=dict)
    source: str = ""
    #: the most output grid points of any point (``solver.grid_points``)
    grid_points: int = 401
    #: the spec file's folder: relative file names in the spec (``crease.curve.file``)
    #: are read from there, as by ``foldopt solve``
    base_dir: str | None = None

    @cached_property
    def size(self) -> int:
        return grid_size({a.key: len(a) for a in self.axes}, self.zipped)

    @property
    def shape(self) -> tuple[int, ...]:
        if self.zipped:
            return (len(self.axes[0]),)
        return tuple(len(a) for a in self.axes)

    @cached_property
    def points(self) -> PointList:
        return PointList(self)

    def definition(self) -> dict[str, Any]:
        """The sweep as plain data (stored in ``sweep.h5``)."""
        return {
            "name": self.name,
            "zip": self.zipped,
            "grid": {a.key: list(a.values) for a in self.axes},
        }

    def coords(self, k: int) -> tuple[int, ...]:
        if self.zipped:
            return (k,) * len(self.axes)
        out = []
        for n in reversed(self.shape):
            k, c = divmod(k, n)
            out.append(c)
        return tuple(reversed(out))

    @cached_property
    def _stem_parts(self) -> tuple[tuple[str, ...], tuple[tuple[str, ...], ...], bool]:
        """Names, file-safe labels per axis, and whether points are numbered instead."""
        leaves = [a.leaf for a in self.axes]
        names = leaves if len(set(leaves)) == len(leaves) else [a.key for a in self.axes]
        safe = tuple(tuple(_safe(label.replace(" ", "") if a.unit else label)
                           for label in a.labels) for a in self.axes)  # 0.1mm
        if self.zipped:  # distinct and short enough, point by point
            stems = {tuple(s[i] for s in safe) for i in range(self.size)}
            numbered = len(stems) < self.size
            longest = max(sum(len(s[i]) for s in safe) for i in range(self.size))
        else:  # every combination exists: distinct per axis, and the longest one
            numbered = any(len(set(s)) < len(s) for s in safe)
            longest = sum(max(len(x) for x in s) for s in safe)
        longest += sum(len(n) + 1 for n in names) + len(names) - 1
        return tuple(names), safe, numbered or longest > MAX_STEM

    def stem(self, k: int) -> str:
        names, safe, numbered = self._stem_parts
        if numbered:
            return f"p{k:05d}"
        return "_".join(f"{n}={s[i]}" for n, s, i in zip(names, safe, self.coords(k),
                                                           strict=True))

    def stems(self) -> Iterator[str]:
        """Every point's stem, in index order (a microsecond a point)."""
        names, safe, numbered = self._stem_parts
        if numbered:
            return (f"p{k:05d}" for k in range(self.size))
        parts = [[f"{n}={x}" for x in s] for n, s in zip(names, safe, strict=True)]
        return ("_".join(c) for c in self.per_point(parts))

    def label_rows(self) -> Iterator[tuple[str, ...]]:
        """Every point's axis labels, in index order."""
        return self.per_point([a.labels for a in self.axes])

    def per_point(self, per_axis: Sequence[Sequence[Any]]) -> Iterator[tuple[Any, ...]]:
        """One item per axis, combined point by point in index order (C order; zip: pairs)."""
        return zip(*per_axis, strict=True) if self.zipped else itertools.product(*per_axis)

    def where(self, k: int) -> str:
        """Point ``k`` for messages: ``material.K=10, sheet.width=0.3``."""
        return ", ".join(f"{a.key}={a.labels[i]}"
                         for a, i in zip(self.axes, self.coords(k), strict=True))

    def pairs(self, k: int) -> list[tuple[str, Any]]:
        """The overrides that make point ``k`` from the base spec (its name included)."""
        pairs = [(a.key, a.values[i]) for a, i in zip(self.axes, self.coords(k), strict=True)]
        pairs.append(("name", _point_name(self.name, self.stem(k), k)))
        return pairs

    def key(self, k: int) -> str:
        """Point ``k``'s overrides as JSON text: with the base spec, what makes the point."""
        return json.dumps(self.pairs(k), separators=(",", ":"))

    def spec(self, k: int) -> Spec:
        """The validated spec of point ``k``."""
        try:
            return parse_spec(apply_overrides(self.base, self.pairs(k)), default_name=self.name,
                              base_dir=None if self.base_dir is None else Path(self.base_dir))
        except SpecError as exc:
            raise SweepError(f"{self.source}: point {self.where(k)}: {exc}") from None

    def index(self, coords: Sequence[int]) -> int:
        if self.zipped:
            return int(coords[0])
        k = 0
        for c, n in zip(coords, self.shape, strict=True):
            k = k * n + int(c)
        return k


def read_sweep_spec(path: str | os.PathLike) -> tuple[dict, dict, str]:
    """Read a spec file that may carry a ``sweep:`` section (the hardened spec reader).

    Returns
    -------
    (spec mapping without ``sweep``, the ``sweep`` section, the YAML text)

    Raises
    ------
    SweepError
        The file cannot be read or is not a YAML mapping, or the ``sweep``
        section has unknown keys.
    """
    file = Path(path)
    try:
        data, text = load_spec_file(file)
    except SpecError as exc:
        raise SweepError(str(exc)) from None
    if data is None:
        data = {}
    if not isinstance(data, Mapping):
        raise SweepError(f"{file}: the spec must be a YAML mapping of sections")
    data = dict(data)
    section = data.pop("sweep", None) or {}
    if not isinstance(section, Mapping):
        raise SweepError(f"{file}: sweep: must be a mapping with grid (and zip, out, jobs, "
                         f"warm, compact)")
    for key in section:
        if key not in SWEEP_KEYS:
            close = difflib.get_close_matches(str(key), SWEEP_KEYS, n=1)
            hint = f"; did you mean {close[0]!r}?" if close else \
                f"; expected one of: {', '.join(SWEEP_KEYS)}"
            raise SweepError(f"{file}: sweep.{key}: unknown key{hint}")
    grid = section.get("grid") or {}
    if not isinstance(grid, Mapping):
        raise SweepError(f"{file}: sweep.grid: must map spec keys to value lists, "
                         f"e.g. {{material.K: [1, 10, 100]}}")
    return data, dict(section), text


def _axes(section: Mapping, grids: Sequence[str], zipped: bool) -> tuple[Axis, ...]:
    """The axes: the spec file's ``sweep.grid``, then ``--grid`` (replacing a key given
    there); the grid's size is checked from the axes' lengths before any is built."""
    given: dict[str, Any] = {str(k).strip(): v for k, v in (section.get("grid") or {}).items()}
    for item in grids:
        if "=" not in item:
            parse_grid(item)  # the message
        key, _, text = item.partition("=")
        given[key.strip()] = text  # replaces a key of the spec file, in its place
    if not given:
        raise SweepError("nothing to sweep: give --grid KEY=LIST (or a sweep: grid: section)")
    grid_size({k: axis_length(k, v) for k, v in given.items()}, zipped)
    axes = tuple(make_axis(k, v) for k, v in given.items())
    if zipped:
        check_zip(axes)
    return axes


def checked_points(plan: SweepPlan) -> Iterator[int]:
    """The points checked before the sweep runs (see the module docstring)."""
    if plan.size <= FULL_CHECK_POINTS or plan.zipped:
        yield from range(plan.size)  # zip: the points are the "cross" already
        return
    yield 0
    for d, n in enumerate(plan.shape):
        coords = [0] * len(plan.shape)
        for i in range(1, n):
            coords[d] = i
            yield plan.index(coords)


def _grid_points(base: Spec, axes: Sequence[Axis]) -> int:
    for a in axes:
        if a.key == "solver.grid_points" and a.numbers is not None:
            return max(3, int(max(a.numbers)))
    return base.solver.grid_points


def plan_sweep(
    spec_path: str | os.PathLike,
    grids: Sequence[str] = (),
    *,
    zipped: bool | None = None,
    overrides: Sequence[str] = (),
) -> SweepPlan:
    """Check a sweep: the base spec, the grids and the points' specs (module docstring).

    ``grids`` (``--grid KEY=LIST``) add to the spec file's ``sweep.grid`` and
    replace a key given there. ``overrides`` (``--set``) change the base spec.

    Raises
    ------
    SweepError
        Naming the grid or the point and the key; nothing has run.
    """
    path = Path(spec_path)
    base, section, _ = read_sweep_spec(path)
    if zipped is None:
        zipped = bool(section.get("zip", False))
    axes = _axes(section, grids, zipped)
    try:
        base_spec = with_overrides(base, list(overrides), default_name=path.stem,
                                   base_dir=path.parent)
        base = apply_overrides(base, parse_overrides(list(overrides)))
    except SpecError as exc:
        raise SweepError(exc.where(str(path))) from None
    for a in axes:
        try:
            apply_overrides(base, [(a.key, a.values[0])])
        except SpecError as exc:
            raise SweepError(f"--grid {a.key}: {exc.problem}") from None
    options = {k: section[k] for k in ("out", "jobs", "warm", "compact") if k in section}
    plan = SweepPlan(name=base_spec.name, axes=axes, zipped=zipped, base=base,
                     base_yaml=base_spec.to_yaml(), options=options, source=str(path),
                     grid_points=_grid_points(base_spec, axes),
                     base_dir=str(path.parent.resolve()))
    for k in checked_points(plan):
        plan.spec(k)
    return plan
