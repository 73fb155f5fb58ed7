"""The summaries of a sweep: ``sweep.h5`` (N-D arrays on the grid) and ``summary.csv``.

Both are written whole from :class:`~foldopt.sweep.records.Records`, atomically
(the HDF5 file is built in memory: :func:`foldopt.store.atomic_hdf5`).

``sweep.h5`` (format ``foldopt-sweep``, version 2.2; 1.x, 2.0 and 2.1 files still read):
root attributes ``format``, ``format_version``, ``format_version_minor``,
``foldopt_version``, ``created``, ``name``, ``sweep_yaml`` (the grid),
``spec_yaml`` (the base spec), ``zip``, ``compact``, ``points``, ``done``,
``failed``, ``not_converged``; ``/axes/<key>`` one dimension scale per axis
(numbers, or strings for a non-numeric axis; attribute ``unit`` when the
values carry one, e.g. ``mm``) and ``/labels/<key>`` the labels
of its values (1.x: an attribute ``labels`` of ``/axes/<key>``, which cannot
hold more than about 4,000 labels); arrays of the sweep's shape (grid: one
dimension per axis, each with its scale attached; zip: one dimension, every
axis attached): ``/energy/<part>``, ``/baseline/energy/<part>``,
``reduction``, ``gamma_min``, ``gamma_max``, ``gamma_range``,
``upsilon_min``, ``beta_left_min``, ``beta_left_max``, ``beta_right_min``,
``beta_right_max``, ``iterations``, ``evaluations``, ``seconds`` (the
point's time in its worker), ``solve_seconds`` (the optimizer's),
``status`` (0 pending, 1 done, 2 not converged, 3 failed), ``outcome``
(``folded``, ``flat``, ``not converged``; empty for a pending or failed
point), ``gamma_mean``, ``tau_max_abs``, ``tau_max_abs_s`` (the shape,
:func:`foldopt.result.fold_shape`), ``degree`` (the basis degree),
``degree_energy_error``, ``degree_energy_error_relative``,
``degree_gamma_error``, ``degree_beta_error`` (the estimate of its truncation
error, :class:`foldopt.convergence.DegreeStudy`) and ``degree_converged`` (1 or
0; these five NaN where the point has no estimate: a fixed degree),
``energy_scale`` (joules per model energy unit, ``B/2``, of a spec with units;
NaN without: the energies above times it are joules; 2.2), ``warm``,
``file``, ``start``, ``message``; ``/tau_coeffs``, ``/gamma_coeffs`` with a
last dimension of coefficients (NaN-padded where the basis size varies);
``/t`` the normalized arc length ``(s - s0) / (s1 - s0)``;
``/left/beta_low``, ``/left/beta_high`` (and right) the smallest and largest
ruling angle over the finished points along ``/t``; ``/left/beta``,
``/right/beta`` every point's ruling angles along ``/t`` (not in a compact
sweep). NaN where a point has no result.
"""

from __future__ import annotations

import csv
import functools
import json
import math
import os
from collections.abc import Callable
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from foldopt import __version__, h5format
from foldopt.sweep.axes import MAX_POINTS
from foldopt.sweep.records import (
    _COLUMN,
    DEGREE_NUMBERS,
    DONE,
    ENERGY_PARTS,
    FAILED,
    NOT_CONVERGED,
    NUMBERS,
    SHAPE_NUMBERS,
    STATUS_CODES,
    Records,
)

SWEEP_FILE = "sweep.h5"
SUMMARY_FILE = "summary.csv"
SWEEP_FORMAT = h5format.SWEEP.name

#: ``status``: the point's state (done, not converged, failed, pending); ``outcome``:
#: what a finished point folds into (folded, flat, not converged: ``Result.status``)
CSV_COLUMNS = (
    "index", "file", "status", "outcome", "start", "energy_total", "bending_left",
    "bending_right", "crease", "baseline_total", "reduction", "gamma_min", "gamma_max",
    "gamma_range", "gamma_mean", "tau_max_abs", "tau_max_abs_s", "beta_left_min",
    "beta_left_max", "beta_right_min", "beta_right_max", "upsilon_min",
    "iterations", "evaluations", "seconds", "degree", "degree_energy_error",
    "degree_energy_error_relative", "degree_gamma_error", "degree_beta_error",
    "degree_converged", "energy_total_J", "baseline_total_J", "message",
)
#: The CSV columns from :data:`~foldopt.sweep.records.NUMBERS`, after the axis values.
_CSV_NUMBERS = ("energy/total", "energy/bending_left", "energy/bending_right",
                "energy/crease", "baseline/total", "reduction", "gamma_min", "gamma_max")
_CSV_AFTER_RANGE = (*SHAPE_NUMBERS, "beta_left_min", "beta_left_max", "beta_right_min",
                    "beta_right_max", "upsilon_min")


def _num(x: float) -> str:
    return "" if not math.isfinite(x) else repr(float(x))


def _integers(values) -> bool:
    """An axis of whole numbers as given (``creases.count=2,3``): written as such."""
    return all(isinstance(v, int) and not isinstance(v, bool) for v in values)


def _flag(x: float) -> str:
    """``true`` / ``false`` for 1 / 0, empty for NaN (no estimate)."""
    return "" if not math.isfinite(x) else ("true" if x else "false")


def write_summary_csv(path: Path, plan, records: Records) -> None:
    """One row per point, atomically, streamed to the file row by row (a sweep of 10,000
    points held its whole text three times over, about 17 MB, when it was built first)."""
    from foldopt.store import atomic_path

    cols = [_COLUMN[n] for n in _CSV_NUMBERS]
    after = [_COLUMN[n] for n in _CSV_AFTER_RANGE]
    lo, hi, sec = _COLUMN["gamma_min"], _COLUMN["gamma_max"], _COLUMN["seconds"]
    degree = _COLUMN["degree"]
    errors = [_COLUMN[n] for n in DEGREE_NUMBERS[1:-1]]
    converged = _COLUMN["degree_converged"]
    total, base, scale = (_COLUMN[n] for n in ("energy/total", "baseline/total",
                                               "energy_scale"))
    columns = [[str(v) for v in a.values] if _integers(a.values) else
               [_num(x) for x in a.numbers] if a.numbers is not None else a.labels
               for a in plan.axes]
    outcomes = records.outcomes()
    with atomic_path(path) as tmp, open(tmp, "w", encoding="utf-8") as out:
        writer = csv.writer(out, lineterminator="\n")
        writer.writerow([*CSV_COLUMNS[:5], *(a.key for a in plan.axes), *CSV_COLUMNS[5:]])
        for k, (stem, values) in enumerate(zip(plan.stems(), plan.per_point(columns),
                                               strict=True)):
            row = records.numbers[k].tolist()
            iterations, evaluations = records.counts[k].tolist()
            writer.writerow([
                k, f"{stem}.h5" if records.has_file[k] else "",
                records.code(k), outcomes[k], records.start[k], *values,
                *(_num(row[c]) for c in cols), _num(row[hi] - row[lo]),
                *(_num(row[c]) for c in after),
                iterations if iterations >= 0 else "", evaluations if evaluations >= 0 else "",
                _num(row[sec]), int(row[degree]) if math.isfinite(row[degree]) else "",
                *(_num(row[c]) for c in errors), _flag(row[converged]),
                _num(row[total] * row[scale]), _num(row[base] * row[scale]),
                records.message[k],
            ])


def _curves(records: Records, side: int) -> np.ndarray:
    t = records.band.t
    out = np.full((len(records), t.size), math.nan)
    for k, curves in (records.curves or {}).items():
        b = curves[side]
        out[k] = b if b.size == t.size else np.interp(t, np.linspace(0, 1, b.size), b)
    return out


class _Writer:
    """Datasets of the sweep's shape, with the axes' scales attached."""

    def __init__(self, f, plan) -> None:
        import h5py

        self.f, self.plan, self.shape = f, plan, plan.shape
        self.scales = []
        for a in plan.axes:
            if a.numbers is not None:
                ds = f.create_dataset(f"axes/{a.key}", data=np.array(a.numbers, dtype=float))
            else:
                ds = f.create_dataset(f"axes/{a.key}", data=list(a.labels),
                                      dtype=h5py.string_dtype())
            f.create_dataset(f"labels/{a.key}", data=list(a.labels), dtype=h5py.string_dtype())
            ds.attrs["key"] = a.key
            if a.unit is not None:  # the numbers' unit (values such as "0.1 mm")
                ds.attrs["unit"] = a.unit
            ds.make_scale(a.key)
            self.scales.append(ds)

    def put(self, name: str, flat: np.ndarray, **kw) -> Any:
        data = flat.reshape(self.shape + flat.shape[1:])
        ds = self.f.create_dataset(name, data=data, **kw)
        if self.plan.zipped:
            ds.dims[0].label = "point"
            for sc in self.scales:
                ds.dims[0].attach_scale(sc)
        else:
            for d, (a, sc) in enumerate(zip(self.plan.axes, self.scales, strict=True)):
                ds.dims[d].label = a.key
                ds.dims[d].attach_scale(sc)
        return ds


def _text_column(records: Records, fn: Callable[[int], str]) -> np.ndarray:
    data = np.empty(len(records), dtype=object)
    for k in range(len(records)):
        data[k] = fn(k)
    return data


def write_sweep_h5(path: Path, plan, records: Records) -> None:
    """The summary file (layout in the module docstring), atomically."""
    import h5py

    from foldopt.store import atomic_hdf5

    num = records.numbers
    with atomic_hdf5(path) as f:
        h5format.write_header(f.attrs, h5format.SWEEP)
        f.attrs["foldopt_version"] = __version__
        f.attrs["created"] = datetime.now(timezone.utc).isoformat(timespec="seconds")
        f.attrs["name"] = plan.name
        f.attrs["sweep_yaml"] = yaml.safe_dump(plan.definition(), sort_keys=False)
        f.attrs["spec_yaml"] = plan.base_yaml
        f.attrs["zip"] = bool(plan.zipped)
        f.attrs["compact"] = bool(records.compact)
        f.attrs["points"] = len(records)
        for status in (DONE, FAILED, NOT_CONVERGED):
            f.attrs[status.replace(" ", "_")] = records.count(status)
        w = _Writer(f, plan)
        for part in ENERGY_PARTS:
            w.put(f"energy/{part}", num[:, _COLUMN[f"energy/{part}"]])
            w.put(f"baseline/energy/{part}", num[:, _COLUMN[f"baseline/{part}"]])
        for name in ("reduction", "gamma_min", "gamma_max"):
            w.put(name, num[:, _COLUMN[name]])
        w.put("gamma_range", num[:, _COLUMN["gamma_max"]] - num[:, _COLUMN["gamma_min"]])
        for name in ("upsilon_min", "beta_left_min", "beta_left_max", "beta_right_min",
                     "beta_right_max", "solve_seconds", "seconds", *SHAPE_NUMBERS,
                     *DEGREE_NUMBERS, "energy_scale"):
            w.put(name, num[:, _COLUMN[name]])
        w.put("iterations", records.counts[:, 0])
        w.put("evaluations", records.counts[:, 1])
        w.put("status", records.status).attrs["codes"] = json.dumps(STATUS_CODES)
        w.put("warm", np.array([s.startswith("warm") for s in records.start], dtype=bool))
        text = h5py.string_dtype()
        stems = list(plan.stems())
        w.put("file", _text_column(records, lambda k: f"{stems[k]}.h5"
                                   if records.has_file[k] else ""), dtype=text)
        w.put("start", _text_column(records, lambda k: records.start[k]), dtype=text)
        outcomes = records.outcomes()
        w.put("outcome", _text_column(records, lambda k: outcomes[k]), dtype=text)
        w.put("message", _text_column(records, lambda k: records.message[k]), dtype=text)
        for which, name in enumerate(("tau_coeffs", "gamma_coeffs")):
            w.put(name, records.coeffs.table(which)).dims[len(w.shape)].label = "coefficient"
        if records.band.count:
            _write_rulings(f, w, records)


def _write_rulings(f, w: _Writer, records: Records) -> None:
    band = records.band
    ts = f.create_dataset("t", data=band.t)
    ts.make_scale("t")
    last = len(w.shape)
    for i, side in enumerate(("left", "right")):
        for name, data in (("beta_low", band.low[side]), ("beta_high", band.high[side])):
            ds = f.create_dataset(f"{side}/{name}", data=data)
            ds.dims[0].label = "t"
            ds.dims[0].attach_scale(ts)
        if records.curves is not None:
            ds = w.put(f"{side}/beta", _curves(records, i))
            ds.dims[last].label = "t"
            ds.dims[last].attach_scale(ts)


def is_sweep_file(path: str | os.PathLike) -> bool:
    """Whether ``path`` is a ``sweep.h5`` summary (and not a result file)."""
    return h5format.is_kind(path, h5format.SWEEP)


@dataclass(frozen=True)
class SweepData:
    """A ``sweep.h5`` read back (for plots)."""

    name: str
    zipped: bool
    axes: tuple[tuple[str, np.ndarray | None, tuple[str, ...]], ...]
    arrays: dict[str, np.ndarray]
    t: np.ndarray | None
    beta_left: np.ndarray | None
    beta_right: np.ndarray | None
    #: per side, the smallest and largest ruling angle over the finished points along t
    band: dict[str, tuple[np.ndarray, np.ndarray]] | None = None
    compact: bool = False
    base_yaml: str = ""
    version: tuple[int, int] = h5format.SWEEP.version
    #: the unit of an axis's numbers, by key, for axes whose values carry one
    units: dict[str, str] = field(default_factory=dict)

    def energy_unit(self) -> tuple[float, str] | None:
        """Where the sweep's spec has units (``energy_scale``, format 2.2): the unit its
        energies read best in, as ``(joules, name)`` (``(1e-3, "mJ")``); else None (the
        energies are nondimensional: comparable only where ``B`` does not vary)."""
        return self._energy_unit

    @functools.cached_property
    def _energy_unit(self) -> tuple[float, str] | None:
        from foldopt.units import energy_unit

        scale = self.arrays.get("energy_scale")
        if scale is None or not np.isfinite(scale).any():
            return None
        joules = np.abs(np.asarray(self.arrays["energy/total"], float) * scale)
        return energy_unit(float(np.nanmax(joules)) if np.isfinite(joules).any() else 1.0)

    def energy_label(self, word: str) -> str:
        """``word`` with the energies' unit where the sweep has one (``E total (mJ)``)."""
        unit = self.energy_unit()
        return word if unit is None else f"{word} ({unit[1]})"

    def energy(self, name: str) -> np.ndarray:
        """The energy array ``name`` (``energy/total``, ``baseline/total``, ...) in
        :meth:`energy_unit`'s unit where the sweep has one, else nondimensional."""
        values = np.asarray(self.arrays[name], float)
        unit = self.energy_unit()
        return values if unit is None else values * self.arrays["energy_scale"] / unit[0]

    def axis_label(self, k: int) -> str:
        """Axis ``k``'s key, with its unit if it has one: ``material.thickness (mm)``."""
        key = self.axes[k][0]
        return f"{key} ({self.units[key]})" if key in self.units else key


_ARRAYS = ("reduction", "gamma_min", "gamma_max", "gamma_range", "upsilon_min", "status")
#: statuses of a point with a result (its energies are numbers, never NaN)
_WITH_RESULT = (STATUS_CODES[DONE], STATUS_CODES[NOT_CONVERGED])


def _numbers(f, path: str, shape: tuple, kinds: str = "fiu") -> np.ndarray:
    """A numeric dataset of ``shape``: numbers or NaN (no result), never +-inf."""
    data = h5format.dataset(f, path, kinds=kinds, shape=shape)
    if data.dtype.kind == "f" and np.isinf(data).any():
        raise ValueError(f"{path} holds an infinite number")
    return data


def _definition(f) -> dict:
    """``sweep_yaml``: text, of a bounded size, read by the spec's hardened YAML loader,
    a mapping whose ``grid`` maps each axis's key to its values."""
    from foldopt.spec import MAX_SPEC_BYTES, _yaml_load

    if "sweep_yaml" not in f.attrs:
        raise KeyError("sweep_yaml is missing")
    text = h5format.string(f.attrs["sweep_yaml"])
    if len(text) > MAX_SPEC_BYTES:
        raise ValueError(f"sweep_yaml is longer than {MAX_SPEC_BYTES} characters")
    definition = _yaml_load(text, "sweep_yaml")
    grid = definition.get("grid") if isinstance(definition, dict) else None
    if not isinstance(grid, dict) or not grid:
        raise ValueError(f"sweep_yaml is {type(definition).__name__}, not a sweep definition "
                         "(a mapping with a grid of axes)")
    for key in grid:
        if not isinstance(key, str) or not key or "/" in key:
            raise ValueError(f"sweep_yaml: the grid key {key!r} is not an axis name")
    return definition


def _read_axes(f, keys: list[str], major: int, zipped: bool):
    """Every axis (key, numbers or None, labels) and the unit of those that have one, with
    ``/axes`` holding exactly the grid's axes; and the sweep's shape."""
    import h5py

    group = h5format.member(f, "axes")
    if not isinstance(group, h5py.Group):
        raise TypeError(f"axes is a {type(group).__name__}, not a group")
    stored = sorted(group)
    if stored != sorted(keys):
        raise ValueError(f"/axes holds {stored}, but the grid (sweep_yaml) has {keys}")
    axes, units, lengths = [], {}, []
    for key in keys:
        ds = h5format.member(f, f"axes/{key}")
        numeric = isinstance(ds, h5py.Dataset) and ds.dtype.kind == "f"
        values = h5format.dataset(f, f"axes/{key}", kinds="f" if numeric else "text", ndim=1)
        if numeric and not np.all(np.isfinite(values)):
            raise ValueError(f"axes/{key} is not finite")
        n = values.shape[0]
        if major == 1:
            raw = ds.attrs["labels"]
            if not isinstance(raw, np.ndarray) or raw.shape != (n,) or raw.dtype.kind not in "OSU":
                raise ValueError(f"axes/{key}: its labels are not {n} strings")
            labels = tuple(h5format.string(x) for x in raw)
        else:
            labels = tuple(h5format.dataset(f, f"labels/{key}", kinds="text", shape=(n,)))
        axes.append((str(key), values if numeric else None, labels))
        if "unit" in ds.attrs:
            units[str(key)] = h5format.string(ds.attrs["unit"])
        lengths.append(n)
    if zipped and len(set(lengths)) != 1:
        raise ValueError(f"a zipped sweep's axes have different lengths {lengths}")
    shape = (lengths[0],) if zipped else tuple(lengths)
    size = math.prod(shape)
    if not 1 <= size <= MAX_POINTS:
        raise ValueError(f"the axes make {size} points; a sweep has 1 to {MAX_POINTS}")
    return axes, units, shape


def _read(f, path: Path) -> SweepData:
    """Every name a reader uses, checked (``h5format``'s accessors, as the result reader)
    before it is used: types, shapes against the axes, sizes, finiteness."""
    major, minor = h5format.check_header(f.attrs, h5format.SWEEP, path)
    definition = _definition(f)
    zipped = h5format.flag(f.attrs, "zip", False)
    axes, units, shape = _read_axes(f, list(definition["grid"]), major, zipped)
    arrays = {name: _numbers(f, name, shape, "iu" if name == "status" else "fiu")
              for name in _ARRAYS}
    if not np.isin(arrays["status"], list(STATUS_CODES.values())).all():
        raise ValueError(f"status holds codes other than {sorted(STATUS_CODES.values())}")
    with_result = np.isin(arrays["status"], _WITH_RESULT)
    for part in ENERGY_PARTS:
        for name, where in ((f"energy/{part}", f"energy/{part}"),
                            (f"baseline/{part}", f"baseline/energy/{part}")):
            arrays[name] = _numbers(f, where, shape)
            if np.isnan(arrays[name][with_result]).any():
                raise ValueError(f"{where} is NaN at a point with a result")
    for name in ("file", "message", "outcome"):  # result file, failure message, outcome
        if h5format.has(f, name):
            arrays[name] = h5format.dataset(f, name, kinds="text", shape=shape)
    for name in (*SHAPE_NUMBERS, *DEGREE_NUMBERS, "energy_scale"):
        if h5format.has(f, name):
            arrays[name] = _numbers(f, name, shape)
    t = None
    if h5format.has(f, "t"):
        t = h5format.dataset(f, "t", kinds="f", ndim=1)
        if not np.all(np.isfinite(t)):
            raise ValueError("t is not finite")
    curves, band = {"left": None, "right": None}, None
    for side in ("left", "right"):
        if h5format.has(f, f"{side}/beta"):
            if t is None:
                raise KeyError(f"{side}/beta is along t, and t is missing")
            curves[side] = _numbers(f, f"{side}/beta", (*shape, t.size))
    if h5format.has(f, "left/beta_low"):
        if t is None:
            raise KeyError("left/beta_low is along t, and t is missing")
        band = {s: (_numbers(f, f"{s}/beta_low", t.shape), _numbers(f, f"{s}/beta_high", t.shape))
                for s in ("left", "right")}
    spec_yaml = h5format.string(f.attrs["spec_yaml"]) if "spec_yaml" in f.attrs else ""
    return SweepData(
        name=h5format.string(f.attrs["name"]), zipped=zipped, axes=tuple(axes),
        arrays=arrays, t=t, beta_left=curves["left"], beta_right=curves["right"], band=band,
        compact=h5format.flag(f.attrs, "compact", False), base_yaml=spec_yaml,
        version=(major, minor), units=units)


def read_sweep(path: str | os.PathLike) -> SweepData:
    """Read ``sweep.h5`` (format version 1 or 2). Raises ``ValueError`` for a file that
    is not one, or is damaged (one line naming what is wrong)."""
    path = Path(path)
    with h5format.open_file(path, ValueError) as f:
        try:
            return _read(f, path)
        except h5format.FormatError:
            raise
        except (KeyError, OSError, TypeError, ValueError, RuntimeError, AttributeError,
                OverflowError, yaml.YAMLError) as exc:
            # ValueError includes the YAML loader's SpecError and UnicodeDecodeError
            message = exc.args[0] if isinstance(exc, KeyError) and exc.args else exc
            raise ValueError(f"{path}: incomplete or damaged foldopt sweep summary "
                             f"({type(exc).__name__}: {message})") from None


def read_header(path: Path) -> tuple[str, bool] | None:
    """The base spec and the ``compact`` flag of the sweep summary ``path``, or ``None``
    if it is not a readable one."""
    if not is_sweep_file(path):
        return None
    try:
        data = read_sweep(path)
    except ValueError:
        return None
    return data.base_yaml, data.compact


__all__ = ["CSV_COLUMNS", "NUMBERS", "SUMMARY_FILE", "SWEEP_FILE", "SWEEP_FORMAT", "SweepData",
           "is_sweep_file", "read_header", "read_sweep", "write_summary_csv", "write_sweep_h5"]
