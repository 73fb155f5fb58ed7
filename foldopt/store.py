"""HDF5 result files: atomic write, checked read.

Layout (``docs/contract.md``; the names are part of foldopt's contract):

- root attributes ``format = "foldopt-result"``, ``format_version``,
  ``foldopt_version``, ``created``, ``spec_yaml``, ``name``, ``mode``, ...
- ``/energy`` and ``/baseline/energy`` attributes: the four energies.
- ``/solution``: ``tau_coeffs``, ``gamma_coeffs``.
- ``/fields``: ``s``, ``tau``, ``gamma``, ``kappa_g``, ``kappa_n`` (+ geometry).
- ``/left``, ``/right``: ``beta``, ``v0``, ``v_exit``, ``kappa_p``,
  ``ruling_energy``, ``upsilon_exit`` (+ geometry).
- ``/optimizer`` attributes: ``success``, ``message``, ``iterations``,
  ``evaluations``, ``seconds``, ``constraint_margin``, ``margin_required``.
- root attribute ``status`` (``folded``, ``flat`` or ``not converged``) and
  ``/shape`` attributes (fold angle, torsion, planar deviation): derived from
  the data above (:meth:`Result.status`, :meth:`Configuration.shape`).
- ``/baseline`` repeats ``/solution``, ``/fields``, ``/left``, ``/right`` for
  the planar-uniform fold.
- root attribute ``unit_system`` (``"nondimensional"`` or ``"SI"``) and, for a
  spec with units, the ``/units`` group: its attributes are the length unit,
  the length scale, the material and the derived scales
  (:meth:`foldopt.units.UnitSystem.as_attrs`). The arrays stay nondimensional.
- format 2: root attribute ``crease_count``; ``/creases/<k>`` every crease (its
  attributes, and its fold laid out like the top level, with its ``baseline``);
  ``/strips/<k>`` every strip's rulings, exits and arrivals at the next crease.
  With several creases ``/energy`` and ``/baseline/energy`` are the pattern's; the
  other top-level names are crease 0's. Format 2.1: with several creases
  ``/shape`` and ``status`` are the whole pattern's (:meth:`Result.shape`, with
  ``tau_max_abs_crease``), and ``/creases/<k>/shape`` each crease's (its fold angle
  unsigned). Format 1.x files still read.
- a drawn crease (format 1.6): the ``/curve`` group, its attributes the source
  (``file``, ``source``, ``element``, ``unit``, ``smoothing``) and the fit
  (``fit_*``: :meth:`foldopt.curve_fit.FittedCurve.summary`), its dataset ``points``
  the drawn points (:class:`foldopt.result.DrawnCurve`).
"""

from __future__ import annotations

import contextlib
import io
import os
from collections.abc import Iterator
from datetime import datetime, timezone
from pathlib import Path

import h5py
import numpy as np
import scipy

from foldopt import __version__, h5format, paths
from foldopt.conventions import EXIT_EDGE
from foldopt.convergence import DegreeStudy
from foldopt.paths import atomic_path
from foldopt.result import (
    Configuration,
    CreaseResult,
    DrawnCurve,
    Energy,
    Fields,
    OptimizerReport,
    Result,
    SideResult,
    arrivals_on,
    pattern_creases,
    physical_units,
    strips,
)
from foldopt.units import UnitSystem

FORMAT = h5format.RESULT.name
#: the major version (``format_version``); the minor one is ``h5format.RESULT.version[1]``
FORMAT_VERSION = h5format.RESULT.version[0]

_FIELD_NAMES = ("s", "tau", "gamma", "kappa_g", "kappa_n", "crease_xy", "crease_xyz", "frame_xyz")
_SIDE_ARRAYS = (
    "beta",
    "v0",
    "inv_v0",
    "v_exit",
    "kappa_p",
    "ruling_energy",
    "upsilon_exit",
    "exit_through",
    "exit_xy",
    "exit_xyz",
    "ruling_xy",
    "ruling_xyz",
    "edge_xy",
)


class ResultFileError(ValueError):
    """A file that is not a readable foldopt result of this format version."""


def _write_energy(group: h5py.Group, energy: Energy) -> None:
    for key, value in energy.as_dict().items():
        group.attrs[key] = value


def _write_configuration(group: h5py.Group, config: Configuration) -> None:
    _write_energy(group.create_group("energy"), config.energy)
    sol = group.create_group("solution")
    sol.create_dataset("tau_coeffs", data=config.tau_coeffs)
    sol.create_dataset("gamma_coeffs", data=config.gamma_coeffs)
    fields = group.create_group("fields")
    for name in _FIELD_NAMES:
        fields.create_dataset(name, data=getattr(config.fields, name))
    for side_name in ("left", "right"):
        side = config.side(side_name)
        g = group.create_group(side_name)
        g.attrs["sigma"] = side.sigma
        for name in _SIDE_ARRAYS:
            g.create_dataset(name, data=getattr(side, name))


def _write_crease(group: h5py.Group, crease: CreaseResult, closed: bool) -> None:
    """``/creases/<k>`` (format 2): the crease's attributes, its fold laid out like the
    file's top level (``energy``, ``solution``, ``fields``, ``left``, ``right``) and its
    planar-uniform ``baseline``."""
    s = crease.solution.fields.s
    group.attrs.update({"index": int(crease.index), "assignment": crease.assignment,
                        "sign": int(crease.sign), "offset": float(crease.offset),
                        "K": float(crease.K), "gamma0": float(crease.gamma0),
                        "s0": float(s[0]), "s1": float(s[-1]), "closed": bool(closed)})
    _write_configuration(group, crease.solution)
    _write_configuration(group.create_group("baseline"), crease.baseline)
    shape = group.create_group("shape")  # derived (format 2.1), as the top-level /shape
    for key, value in crease.shape().items():
        shape.attrs[key] = value


def _write_strips(parent: h5py.Group, result: Result) -> None:
    """``/strips/<k>`` (format 2): every strip's rulings from the crease that spans it,
    where they start (``s``, ``origin_xy``, ``origin_xyz`` on that crease), their exits and,
    for a strip between creases, where each arrives at the next crease (``exit_crease``,
    its index, -1 for a ruling that leaves by an edge or an end; ``exit_s``, the arc
    length there, -1 where it does not arrive)."""
    cs = pattern_creases(result)
    for strip in strips(result):
        g = parent.create_group(str(strip.index))
        g.attrs.update({"index": strip.index, "crease": strip.crease, "side": strip.side,
                        "sigma": int(strip.rulings.sigma), "kind": strip.kind,
                        "bounded_by": np.array(strip.bounded_by, dtype=np.int64)})
        f = cs[strip.crease].solution.fields
        g.create_dataset("s", data=f.s)
        g.create_dataset("origin_xy", data=f.crease_xy)
        g.create_dataset("origin_xyz", data=f.crease_xyz)
        for name in _SIDE_ARRAYS:
            g.create_dataset(name, data=getattr(strip.rulings, name))
        n = f.s.size
        exit_crease, exit_s = np.full(n, -1, dtype=np.int64), np.full(n, -1.0)
        nxt = strip.bounded_by[1] if strip.side == "right" else -1
        if nxt >= 0:
            nf = cs[nxt].solution.fields
            arrived = strip.rulings.exit_through == EXIT_EDGE
            if np.any(arrived):
                at, _ = arrivals_on(nf.crease_xy, nf.s, strip.rulings.exit_xy[arrived])
                exit_crease[arrived], exit_s[arrived] = nxt, at
        g.create_dataset("exit_crease", data=exit_crease)
        g.create_dataset("exit_s", data=exit_s)


@contextlib.contextmanager
def atomic_hdf5(path: str | os.PathLike) -> Iterator[h5py.File]:
    """An HDF5 file built in memory, written to ``path`` atomically if the block succeeds.

    HDF5 itself never writes to the disk here: the finished file is one plain
    ``write()`` into a temporary file (:func:`atomic_path`). A full disk or an
    I/O error is then an ordinary ``OSError`` with nothing left behind, where
    HDF5 writing a file directly can fail messily on close (on a full disk it
    has been seen to crash the interpreter).
    """
    buffer = io.BytesIO()
    with h5py.File(buffer, "w") as f:
        yield f
    data = buffer.getbuffer()
    with atomic_path(path) as tmp, open(tmp, "wb") as fh:
        fh.write(data)


def check_finite(result: Result) -> None:
    """Raise ``ValueError`` naming the first array or number of ``result`` that is not
    finite (the contract: nothing in a result is NaN; ``v0`` alone may be +-inf)."""
    for config, where in ((result.solution, ""), (result.baseline, "baseline/")):
        _check_grid(config, where)
    rep = result.optimizer
    for key in ("seconds", "constraint_margin", "margin_required"):
        if not np.isfinite(getattr(rep, key)):
            raise ValueError(f"optimizer/{key} is {getattr(rep, key)}, not finite")
    for key in ("s0", "s1", "K", "gamma0"):
        if not np.isfinite(getattr(result, key)):
            raise ValueError(f"{key} is {getattr(result, key)}, not finite")


def write_result(result: Result, path: str | os.PathLike) -> Path:
    """Write ``result`` to ``path`` atomically (:func:`atomic_hdf5`); a result with a
    non-finite number (:func:`check_finite`) is refused with ``ValueError``, nothing
    written."""
    path = Path(path)
    if result.metadata.get("arrays") == "physical":
        raise ValueError("a result in physical units (in_physical_units) is for figures and "
                         "files; write the model's result")
    check_finite(result)
    with atomic_hdf5(path) as f:
        h5format.write_header(f.attrs, h5format.RESULT)
        f.attrs["foldopt_version"] = __version__
        f.attrs["created"] = datetime.now(timezone.utc).isoformat(timespec="seconds")
        f.attrs["spec_yaml"] = result.spec_yaml
        f.attrs["name"] = result.name
        f.attrs["mode"] = result.mode
        f.attrs["s0"] = result.s0
        f.attrs["s1"] = result.s1
        f.attrs["K"] = result.K
        f.attrs["gamma0"] = result.gamma0
        f.attrs["closed"] = bool(result.closed)
        f.attrs["numpy_version"] = np.__version__
        f.attrs["scipy_version"] = scipy.__version__
        system = physical_units(result)
        f.attrs["unit_system"] = "SI" if system is not None else "nondimensional"
        if system is not None:
            f.create_group("units").attrs.update(system.as_attrs())
        for key, value in result.metadata.items():
            if key not in f.attrs:
                f.attrs[key] = value
        basis = f.create_group("basis")
        for key, value in result.basis.items():
            basis.attrs[key] = value
        if result.degree is not None:
            study = f.create_group("degree")
            for key, value in result.degree.as_dict().items():
                study.attrs[key] = value
        if result.curve is not None:
            _write_curve(f.create_group("curve"), result.curve)
        _write_configuration(f, result.solution)
        _write_configuration(f.create_group("baseline"), result.baseline)
        # several creases: the top-level energies are the pattern's (its other names are
        # crease 0's); format 2: every crease and every strip, for one crease too
        _write_energy(f["energy"], result.energy)
        _write_energy(f["baseline"]["energy"], result.baseline_energy)
        creases = pattern_creases(result)
        f.attrs["crease_count"] = len(creases)
        group = f.create_group("creases")
        for crease in creases:
            _write_crease(group.create_group(str(crease.index)), crease, result.closed)
        _write_strips(f.create_group("strips"), result)
        opt = f.create_group("optimizer")
        rep = result.optimizer
        opt.attrs["success"] = bool(rep.success)
        opt.attrs["message"] = str(rep.message)
        opt.attrs["iterations"] = int(rep.iterations)
        opt.attrs["evaluations"] = int(rep.evaluations)
        opt.attrs["seconds"] = float(rep.seconds)
        opt.attrs["constraint_margin"] = float(rep.constraint_margin)
        opt.attrs["margin_required"] = float(rep.margin_required)
        # derived, for readers without foldopt (read_result recomputes them from the data)
        f.attrs["status"] = result.status
        shape = f.create_group("shape")
        for key, value in result.shape().items():
            shape.attrs[key] = value
        f.attrs["complete"] = True
    return path


_str = h5format.string


#: trailing shape of each array after its one row per grid point (none: 1-D)
_TRAILING = {"crease_xy": (2,), "crease_xyz": (3,), "frame_xyz": (3, 3), "exit_xy": (2,),
             "exit_xyz": (3,), "ruling_xy": (2,), "ruling_xyz": (3,), "edge_xy": (2,)}
#: arrays of integers (the others are floats)
_INTEGER = {"exit_through"}
#: arrays that may hold +-inf (never NaN): v0 is infinite where the rulings are parallel
_MAY_BE_INFINITE = {"v0"}
#: the most elements one array of a result may declare (:data:`h5format.MAX_ELEMENTS`)
MAX_ELEMENTS = h5format.MAX_ELEMENTS
_member = h5format.member


def _array(group: h5py.Group, path: str, *, rows: int | None = None,
           ndim: int = 1) -> np.ndarray:
    """The numeric dataset at ``path``, checked before it is read: stored in the file
    (not virtual, no external storage), numeric, of a bounded size, with ``rows`` rows
    and its trailing shape (:data:`_TRAILING`); without ``rows``, ``ndim`` dimensions."""
    name = path.rsplit("/", 1)[-1]
    return h5format.dataset(group, path, kinds="iu" if name in _INTEGER else "fiu",
                            shape=None if rows is None else (rows, *_TRAILING.get(name, ())),
                            ndim=ndim if rows is None else None)


def _finite(array: np.ndarray, path: str) -> np.ndarray:
    """``array`` as floats, if every number in it is finite."""
    array = np.asarray(array, dtype=float)
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{path} is not finite")
    return array


_number = h5format.number
_flag = h5format.flag


def _count(attrs, key: str, where: str = "") -> int:
    """A whole-number attribute (``iterations``, ...): finite, integral, >= 0."""
    value = _number(attrs, key, where)
    if value != int(value) or value < 0:
        raise ValueError(f"{where}{key} is {value}, not a count")
    return int(value)


def _read_configuration(group: h5py.Group) -> Configuration:
    e = _member(group, "energy").attrs
    energy = Energy(*(_number(e, key, "energy/") for key in ("bending_left", "bending_right",
                                                               "crease")))
    s = _array(group, "fields/s")
    rows = s.shape[0]
    fields = Fields(**{name: _array(group, f"fields/{name}", rows=rows)
                       for name in _FIELD_NAMES})
    sides = {}
    for side_name in ("left", "right"):
        g = _member(group, side_name)
        sigma = _number(g.attrs, "sigma", f"{side_name}/")
        if sigma not in (1.0, -1.0):
            raise ValueError(f"{side_name}/sigma is {sigma}, not +1 or -1")
        sides[side_name] = SideResult(
            sigma=int(sigma),
            **{name: _array(group, f"{side_name}/{name}", rows=rows) for name in _SIDE_ARRAYS})
    return Configuration(
        tau_coeffs=_array(group, "solution/tau_coeffs"),
        gamma_coeffs=_array(group, "solution/gamma_coeffs"),
        energy=energy,
        fields=fields,
        left=sides["left"],
        right=sides["right"],
    )


def _check_grid(config: Configuration, where: str) -> None:
    """Every field and side array has one row per point of the 1-D, increasing ``s``
    grid, and every number is finite (``v0`` may be +-inf, never NaN)."""
    s = np.asarray(config.fields.s)
    if s.ndim != 1 or s.dtype.kind != "f" or s.size < 2:
        raise ValueError(f"{where}fields/s is not a 1-D float grid (shape {s.shape})")
    if not np.all(np.isfinite(s)):
        raise ValueError(f"{where}fields/s is not finite")
    if not np.all(np.diff(s) > 0):
        raise ValueError(f"{where}fields/s is not increasing")
    arrays = [(f"fields/{name}", getattr(config.fields, name)) for name in _FIELD_NAMES]
    for side_name in ("left", "right"):
        side = config.side(side_name)
        arrays += [(f"{side_name}/{name}", getattr(side, name)) for name in _SIDE_ARRAYS]
    for name, array in arrays:
        shape = np.shape(array)
        if not shape or shape[0] != s.size:
            raise ValueError(f"{where}{name} has shape {shape}, expected {s.size} rows")
        array = np.asarray(array)
        if array.dtype.kind not in "fiub":
            raise TypeError(f"{where}{name} holds {array.dtype} data, not numbers")
        if array.dtype.kind == "f":
            bad = np.isnan(array) if name.endswith("/v0") else ~np.isfinite(array)
            if bad.any():
                row = int(np.argwhere(bad)[0][0])
                raise ValueError(f"{where}{name} is not finite at s = {s[row]:.6g} "
                                 f"(row {row})")
    for name in ("tau_coeffs", "gamma_coeffs"):
        if not np.all(np.isfinite(getattr(config, name))):
            raise ValueError(f"{where}solution/{name} is not finite")
    for key, value in config.energy.as_dict().items():
        if not np.isfinite(value):
            raise ValueError(f"{where}energy/{key} is {value}, not finite")


def is_result_file(path: str | os.PathLike) -> bool:
    """Whether ``path`` is a regular file whose header says it is a foldopt result (the
    only kind of existing file ``solve -o`` replaces without ``--force``)."""
    try:
        paths.check_input(path)
        with h5py.File(path, "r") as f:
            return h5format.file_type(f.attrs) == FORMAT
    except (OSError, paths.PathError):
        return False


#: the fit's numbers in ``/curve``, as ``fit_<name>`` attributes, and their types
_FIT_KEYS = {"length": float, "closed": bool, "reoriented": bool, "smoothing": float,
             "residual_rms": float, "residual_max": float, "n_points": int, "modes": int,
             "parameter": str}


def _write_curve(group: h5py.Group, curve: DrawnCurve) -> None:
    """``/curve`` (format 1.6): a drawn crease's source, fit and points."""
    group.attrs["file"] = curve.file
    group.attrs["source"] = curve.source
    group.attrs["element"] = curve.element or ""  # "" : no element (a CSV, or one shape)
    group.attrs["unit"] = float(curve.unit)
    # NaN: no smoothing given, the fit chose it (fit_smoothing is the one used)
    group.attrs["smoothing"] = float("nan") if curve.smoothing is None else curve.smoothing
    for key, kind in _FIT_KEYS.items():
        group.attrs[f"fit_{key}"] = kind(curve.fit[key])
    group.create_dataset("points", data=np.asarray(curve.points, dtype=float))


def _read_curve(f: h5py.File) -> DrawnCurve | None:
    """``/curve``, or None (an expression crease, or a file before format 1.6); every
    attribute of its type (text, a finite number, a bool, a count), ``unit`` positive,
    ``smoothing`` a number or NaN (none given), ``points`` (k, 2) finite, k >= 2."""
    if not h5format.has(f, "curve"):
        return None
    g = _member(f, "curve")
    if not isinstance(g, h5py.Group):
        raise TypeError(f"curve is a {type(g).__name__}, not a group")
    a = g.attrs
    for key in ("file", "source", "element", "unit", "smoothing",
                *(f"fit_{key}" for key in _FIT_KEYS)):
        if key not in a:
            raise KeyError(f"curve/{key} is missing")
    unit = _number(a, "unit", "curve/")
    if unit <= 0:
        raise ValueError(f"curve/unit is {unit}, not a positive length")
    smoothing = a["smoothing"]
    if not (isinstance(smoothing, (float, np.floating)) and np.isnan(smoothing)):
        smoothing = _number(a, "smoothing", "curve/")
    readers = {str: lambda k: _str(a[k]), bool: lambda k: _flag(a, k, False),
               int: lambda k: _count(a, k, "curve/"), float: lambda k: _number(a, k, "curve/")}
    fit = {key: readers[kind](f"fit_{key}") for key, kind in _FIT_KEYS.items()}
    points = _finite(_array(f, "curve/points", ndim=2), "curve/points")
    if points.shape[1] != 2 or points.shape[0] < 2:
        raise ValueError(f"curve/points has shape {points.shape}, expected (k, 2) with k >= 2")
    return DrawnCurve(file=_str(a["file"]), source=_str(a["source"]),
                      element=_str(a["element"]) or None, unit=unit,
                      smoothing=None if np.isnan(smoothing) else float(smoothing), fit=fit,
                      points=points)


def _read_degree(f: h5py.File) -> DegreeStudy | None:
    """``/degree`` (format 1.4), or None where the file has no degree study."""
    if "degree" not in f:
        return None
    a = _member(f, "degree").attrs
    return DegreeStudy(
        auto=bool(a["auto"]), degree=int(a["degree"]), compared_with=int(a["compared_with"]),
        degrees=tuple(int(x) for x in np.atleast_1d(a["degrees"])),
        energies=tuple(float(x) for x in np.atleast_1d(a["energies"])),
        energy_error=float(a["energy_error"]),
        energy_error_relative=float(a["energy_error_relative"]),
        gamma_error=float(a["gamma_error"]), beta_error=float(a["beta_error"]),
        converged=bool(a["converged"]), tolerance=float(a["tolerance"]),
        angle_tolerance=float(a["angle_tolerance"]),
        seconds=(tuple(float(x) for x in np.atleast_1d(a["seconds"]))  # format 2.2
                 if "seconds" in a else ()))


def _read_creases(f: h5py.File) -> tuple[CreaseResult, ...]:
    """``/creases`` of a format-2 file: every crease of a pattern, () for one crease (a
    single-crease result is read as one, from its top-level names)."""
    count = _number(f.attrs, "crease_count", "")
    if count != int(count) or not 1 <= count <= 64:
        raise ValueError(f"crease_count is {count}, not a number of creases")
    if count < 2:
        return ()
    out = []
    for k in range(int(count)):
        g = _member(f, f"creases/{k}")
        a = g.attrs
        solution, baseline = _read_configuration(g), _read_configuration(_member(g, "baseline"))
        _check_grid(solution, f"creases/{k}/")
        _check_grid(baseline, f"creases/{k}/baseline/")
        out.append(CreaseResult(int(a["index"]), _str(a["assignment"]), int(a["sign"]),
                                float(a["offset"]), float(a["K"]), float(a["gamma0"]),
                                solution, baseline))
    return tuple(out)


def read_result(path: str | os.PathLike) -> Result:
    """Read a result file (``foldopt-result`` format 2, or any 1.x), refusing others.

    Raises
    ------
    ResultFileError
        The file is missing, not HDF5, not a foldopt result, of another
        format version, or incomplete; the message says which.
    """
    try:
        path = paths.check_input(path)
    except paths.PathError as exc:
        raise ResultFileError(str(exc)) from None
    try:
        f = h5py.File(path, "r")
    except OSError as exc:
        raise ResultFileError(f"{path}: not an HDF5 file or truncated ({exc})") from None
    with f:
        try:
            major, _ = h5format.check_header(f.attrs, h5format.RESULT, path)
        except h5format.FormatError as exc:
            raise ResultFileError(str(exc)) from None
        try:
            solution = _read_configuration(f)
            baseline = _read_configuration(_member(f, "baseline"))
            _check_grid(solution, "")
            _check_grid(baseline, "baseline/")
            o = _member(f, "optimizer").attrs
            success = o["success"]
            if not isinstance(success, (bool, np.bool_)):
                raise TypeError(f"optimizer/success is {type(success).__name__}, not a bool")
            report = OptimizerReport(
                success=bool(success),
                message=_str(o["message"]),
                iterations=_count(o, "iterations", "optimizer/"),
                evaluations=_count(o, "evaluations", "optimizer/"),
                seconds=_number(o, "seconds", "optimizer/"),
                constraint_margin=_number(o, "constraint_margin", "optimizer/"),
                margin_required=_number(o, "margin_required", "optimizer/"),
            )
            known = {"format", "format_version", "format_version_minor", "spec_yaml", "name"}
            known |= {"mode"}
            known |= {"s0", "s1", "K", "gamma0", "complete", "unit_system", "closed",
                      "status", "crease_count"}
            metadata = {k: h5format.text(v) for k, v in f.attrs.items() if k not in known}
            if "basis" in f:
                basis = {k: (_str(v) if isinstance(v, (str, bytes)) else v.item())
                         for k, v in _member(f, "basis").attrs.items()}
            else:  # format 1.0: always Legendre on the crease's range
                basis = {"kind": "legendre", "s0": float(f.attrs["s0"]),
                         "s1": float(f.attrs["s1"]), "degree": solution.tau_coeffs.size - 1}
            units = UnitSystem.from_attrs(_member(f, "units").attrs) if "units" in f else None
            creases = _read_creases(f) if major >= 2 else ()
            if creases:  # the top-level names are crease 0's, but for the pattern's energies
                solution, baseline = creases[0].solution, creases[0].baseline
            return Result(
                name=_str(f.attrs["name"]),
                mode=_str(f.attrs["mode"]),
                s0=_number(f.attrs, "s0"),
                s1=_number(f.attrs, "s1"),
                K=_number(f.attrs, "K"),
                gamma0=_number(f.attrs, "gamma0"),
                closed=_flag(f.attrs, "closed", False),
                degree=_read_degree(f),
                curve=_read_curve(f),
                solution=solution,
                baseline=baseline,
                optimizer=report,
                spec_yaml=_str(f.attrs["spec_yaml"]),
                metadata=metadata,
                basis=basis,
                units=units,
                creases=creases,
            )
        except (KeyError, OSError, TypeError, ValueError, RuntimeError, AttributeError,
                OverflowError) as exc:
            # RuntimeError: h5py on a soft-link loop; ValueError includes UnicodeDecodeError
            raise ResultFileError(f"{path}: incomplete or damaged foldopt result ({exc})") from None
