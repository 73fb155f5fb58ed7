"""What the single-result commands refuse about files (issue 18, an outside robustness
probe): outputs that would destroy an input or a user's file, FIFOs that would hang,
names over the system's limit, damaged result files, non-finite data, terminal escape
codes, Ctrl-C.

Every refusal is one line on stderr, exit 2, no traceback, nothing written. Cases that
could hang run the command in a subprocess with a time limit, so that a hang fails the
test instead of stopping the run. Damaged files are built with h5py from a good result.
"""

from __future__ import annotations

import dataclasses
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pytest
from typer.testing import CliRunner

from foldopt import paths
from foldopt.cli import app
from foldopt.store import ResultFileError, read_result, write_result

ROOT = Path(__file__).resolve().parents[1]
SPEC = ROOT / "configs" / "quarter_circle_natural.yaml"
CHEAP = ["--set", "basis.degree=2", "--set", "basis.nodes=16", "--set", "solver.grid_points=41"]
runner = CliRunner()


def cli(*args: str):
    return runner.invoke(app, [str(a) for a in args])


def sub(*args: str, timeout: float = 90.0, cwd=None) -> subprocess.CompletedProcess:
    """``foldopt ARGS`` in a subprocess; a hang past ``timeout`` fails the test."""
    try:
        return subprocess.run([sys.executable, "-m", "foldopt", *map(str, args)],
                              capture_output=True, text=True, timeout=timeout, cwd=cwd)
    except subprocess.TimeoutExpired:
        pytest.fail(f"foldopt {' '.join(map(str, args))} hung for {timeout} s")


def refused(done, *needles: str) -> None:
    """Exit 2 with one line ``error: ...`` (containing ``needles``) and no traceback."""
    text = done.stderr if isinstance(done, subprocess.CompletedProcess) else done.output
    code = done.returncode if isinstance(done, subprocess.CompletedProcess) else done.exit_code
    assert code == 2, (code, text[-2000:])
    assert "Traceback" not in text
    lines = [line for line in text.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("error:"), text
    for needle in needles:
        assert needle in text, text


@pytest.fixture
def good(tmp_path, synthetic_quarter_circle_h5) -> Path:
    path = tmp_path / "good.h5"
    shutil.copy(synthetic_quarter_circle_h5, path)
    return path


def files(folder: Path) -> set[str]:
    return {p.name for p in folder.iterdir()}


# --- files destroyed or replaced -------------------------------------------------------

def test_solve_refuses_to_write_over_its_own_spec(tmp_path):
    spec = tmp_path / "spec.h5"  # a YAML spec with a result's ending: -o spec.h5 is the spec
    spec.write_text(SPEC.read_text())
    refused(cli("solve", spec, "-o", spec, *CHEAP), "also an input")
    assert spec.read_text() == SPEC.read_text()
    refused(cli("solve", SPEC, "-o", tmp_path / "spec.yaml", *CHEAP), "ending in .h5")


def test_export_refuses_to_write_over_its_input(good):
    before = good.read_bytes()
    refused(cli("export", good, "--fold", good), "also an input")
    refused(cli("export", good, "--mesh", good.with_suffix(".obj"), "--fold", good),
            "also an input")
    assert good.read_bytes() == before
    assert not good.with_suffix(".obj").exists()  # nothing written before the refusal


def test_solve_leaves_a_users_hdf5_file_alone_unless_forced(tmp_path, good):
    mine = tmp_path / "data.h5"
    with h5py.File(mine, "w") as f:
        f["measurements"] = np.arange(5.0)
    before = mine.read_bytes()
    refused(cli("solve", SPEC, "-o", mine, *CHEAP), "not a file foldopt wrote", "--force")
    assert mine.read_bytes() == before
    notes = tmp_path / "notes.h5"
    notes.write_text("my notes\n")
    refused(cli("solve", SPEC, "-o", notes, *CHEAP), "--force")
    assert notes.read_text() == "my notes\n"
    # a foldopt result is replaced without --force, and a user's file with it
    assert cli("solve", SPEC, "-o", good, "-q", *CHEAP).exit_code == 0
    assert read_result(good).name == "quarter_circle_natural"
    assert cli("solve", SPEC, "-o", mine, "-q", "--force", *CHEAP).exit_code == 0
    assert read_result(mine).name == "quarter_circle_natural"


def test_outputs_onto_links_and_non_regular_files_are_refused(tmp_path, good):
    link = tmp_path / "link.h5"
    link.symlink_to(good)
    before = good.read_bytes()
    refused(cli("solve", SPEC, "-o", link, *CHEAP), "symbolic link")
    assert link.is_symlink() and good.read_bytes() == before
    obj_link = tmp_path / "mesh.obj"
    obj_link.symlink_to(tmp_path / "elsewhere.obj")
    refused(cli("export", good, "--mesh", obj_link), "symbolic link")
    assert not (tmp_path / "elsewhere.obj").exists()
    os.mkfifo(tmp_path / "pipe.h5")
    refused(cli("solve", SPEC, "-o", tmp_path / "pipe.h5", *CHEAP), "FIFO")
    assert Path(tmp_path / "pipe.h5").is_fifo()
    with pytest.raises(paths.PathError, match="character device"):
        paths.check_output("/dev/null")
    with pytest.raises(paths.PathError, match="folder"):
        paths.check_output(tmp_path)


# --- FIFOs never hang ------------------------------------------------------------------

@pytest.mark.parametrize("command", [
    ["info", "{fifo}"], ["info", "--json", "{fifo}"], ["plot", "{fifo}"],
    ["plot", "{good}", "{fifo}"], ["export", "{fifo}", "--mesh", "{tmp}/m.obj"],
    ["report", "{fifo}"],
    ["export", "{good}", "--mesh", "{fifo_obj}"], ["export", "{good}", "--fold", "{fifo_fold}"],
    ["export", "{good}", "--pattern", "{fifo_svg}"], ["plot", "{good}", "--out", "{fifo}"],
    ["report", "{good}", "-o", "{fifo_html}"], ["report", "{good}"],
], ids=lambda c: " ".join(c))
def test_a_fifo_is_refused_at_once(tmp_path, good, command):
    names = {"fifo": "pipe.h5", "fifo_obj": "pipe.obj", "fifo_fold": "pipe.fold",
             "fifo_svg": "pipe.svg", "fifo_html": "pipe.html",
             "fifo_page": "good.html"}  # the default page of good.h5
    for name in names.values():
        os.mkfifo(tmp_path / name)
    values = {key: tmp_path / name for key, name in names.items()}
    args = [a.format(good=good, tmp=tmp_path, **values) for a in command]
    before = files(tmp_path)
    refused(sub(*args, timeout=30), "FIFO")
    assert files(tmp_path) == before


# --- names over the system's limit ------------------------------------------------------

@pytest.mark.parametrize("command", [
    ["solve", str(SPEC), "-o", "{long}.h5", *CHEAP], ["info", "{long}.h5"],
    ["info", "--json", "{long}.h5"], ["export", "{long}.h5", "--mesh", "m.obj"],
    ["export", "{good}", "--mesh", "{long}.obj"], ["plot", "{good}", "--out", "{long}"],
    ["plot", "{long}.h5"], ["report", "{long}.h5"],
], ids=lambda c: " ".join(a[:12] for a in c[:3]))
def test_a_name_over_the_system_limit_is_one_line(tmp_path, good, command):
    long = "x" * 300
    args = [a.format(long=tmp_path / long, good=good) for a in command]
    before = files(tmp_path)
    refused(cli(*args), "longer than the system allows")
    assert files(tmp_path) == before


# --- damaged result files ---------------------------------------------------------------

def _damage(path: Path, how: str, tmp_path: Path) -> None:
    with h5py.File(path, "r+") as f:
        if how == "iterations inf":
            f["optimizer"].attrs["iterations"] = np.inf
        elif how == "1-D frame":
            n = f["fields/s"].shape[0]
            del f["fields/frame_xyz"]
            f["fields/frame_xyz"] = np.zeros(n)
        elif how == "reference for a float":
            f.attrs["K"] = f["fields/s"].ref
        elif how == "reference array for a field":
            n = f["fields/s"].shape[0]
            del f["fields/tau"]
            f.create_dataset("fields/tau", (n,), dtype=h5py.ref_dtype)
        elif how == "strings in a numeric field":
            n = f["fields/s"].shape[0]
            del f["left/beta"]
            f["left/beta"] = np.array(["0.5"] * n, dtype=object)
        elif how == "huge declared size":
            del f["fields/tau"]
            f.create_dataset("fields/tau", shape=(10**10,), dtype="f8", chunks=(1024,))
        elif how == "NaN in v_exit":
            data = f["left/v_exit"][()]
            data[3] = np.nan
            f["left/v_exit"][...] = data
        elif how == "NaN in the exit points":
            data = f["right/exit_xyz"][()]
            data[0] = np.nan
            f["right/exit_xyz"][...] = data
        elif how == "inf energy":
            f["energy"].attrs["crease"] = np.inf
        elif how == "NaN margin":
            f["optimizer"].attrs["constraint_margin"] = np.nan
        elif how == "s not increasing":
            data = f["fields/s"][()]
            f["fields/s"][...] = data[::-1]
        else:
            raise AssertionError(how)


DAMAGES = ["iterations inf", "1-D frame", "reference for a float",
           "reference array for a field", "strings in a numeric field", "huge declared size",
           "NaN in v_exit", "NaN in the exit points", "inf energy", "NaN margin",
           "s not increasing"]


@pytest.mark.parametrize("how", DAMAGES)
def test_a_damaged_result_is_refused_by_every_reader(tmp_path, good, how):
    _damage(good, how, tmp_path)
    with pytest.raises(ResultFileError, match="damaged"):
        read_result(good)
    before = files(tmp_path)
    refused(cli("info", good), "damaged")
    refused(cli("info", "--json", good), "damaged")
    refused(cli("export", good, "--mesh", tmp_path / "m.obj", "--fold", tmp_path / "m.fold"),
            "damaged")
    refused(cli("plot", good, "--out", tmp_path), "damaged")
    assert files(tmp_path) == before


def test_plot_of_a_good_and_a_damaged_file_writes_nothing(tmp_path, good):
    bad = tmp_path / "bad.h5"
    shutil.copy(good, bad)
    _damage(bad, "NaN in v_exit", tmp_path)
    out = tmp_path / "figures"
    refused(cli("plot", good, bad, "--each", "--out", out), "not finite")
    assert not out.exists() or not list(out.iterdir())


@pytest.mark.parametrize("kind", ["external link", "virtual dataset", "soft link out"])
def test_links_out_of_the_file_are_refused_without_hanging(tmp_path, good, kind):
    os.mkfifo(tmp_path / "pipe.h5")
    with h5py.File(good, "r+") as f:
        n = f["fields/s"].shape[0]
        del f["fields/tau"]
        if kind == "external link":
            f["fields/tau"] = h5py.ExternalLink(str(tmp_path / "pipe.h5"), "/tau")
        elif kind == "virtual dataset":
            layout = h5py.VirtualLayout(shape=(n,), dtype="f8")
            layout[:] = h5py.VirtualSource(str(tmp_path / "pipe.h5"), "tau", shape=(n,))
            f.create_virtual_dataset("fields/tau", layout, fillvalue=0.0)
        else:
            f["fields/tau"] = h5py.SoftLink("/no/such/thing")
    for command in (["info", good], ["info", "--json", good],
                    ["export", good, "--mesh", tmp_path / "m.obj"], ["plot", good]):
        refused(sub(*command, timeout=30), "fields/tau")
    assert not (tmp_path / "m.obj").exists()


def test_escape_codes_in_a_file_are_printed_escaped(good):
    with h5py.File(good, "r+") as f:
        f.attrs["name"] = "evil\x1b]0;owned\x07\x1b[2J"
        f["optimizer"].attrs["message"] = "done\x1b[31m red \x9b2J"
    done = cli("info", good)
    assert done.exit_code == 0, done.output
    assert "\x1b" not in done.output and "\x07" not in done.output and "\x9b" not in done.output
    assert "evil\\x1b]0;owned\\x07\\x1b[2J" in done.output
    assert "done\\x1b[31m red \\x9b2J" in done.output
    summary = json.loads(cli("info", "--json", good).output)
    assert summary["name"] == "evil\x1b]0;owned\x07\x1b[2J"  # JSON escapes it itself


# --- non-finite results are never written ----------------------------------------------

def test_the_writer_refuses_non_finite_arrays(tmp_path, synthetic_quarter_circle):
    r = synthetic_quarter_circle
    kappa = r.solution.fields.kappa_g.copy()
    kappa[0] = np.nan
    fields = dataclasses.replace(r.solution.fields, kappa_g=kappa)
    bad = dataclasses.replace(r, solution=dataclasses.replace(r.solution, fields=fields))
    with pytest.raises(ValueError, match="fields/kappa_g is not finite at s = 0"):
        write_result(bad, tmp_path / "bad.h5")
    assert files(tmp_path) == set()


def test_solve_writes_nothing_when_the_result_is_not_finite(tmp_path, monkeypatch,
                                                            synthetic_quarter_circle):
    r = synthetic_quarter_circle
    beta = r.solution.left.beta.copy()
    beta[-1] = np.inf
    left = dataclasses.replace(r.solution.left, beta=beta)
    bad = dataclasses.replace(r, solution=dataclasses.replace(r.solution, left=left))
    import foldopt.pipeline

    monkeypatch.setattr(foldopt.pipeline, "run", lambda *a, **k: bad)
    refused(cli("solve", SPEC, "-o", tmp_path / "r.h5", *CHEAP), "left/beta is not finite")
    assert files(tmp_path) == set()


def test_sqrt_from_zero_is_one_clear_line_without_warnings(tmp_path):
    """Regression guard (already true on main: the kink check in foldopt/spec.py refuses
    it): ``kappa_g = sqrt(s)`` from s = 0 is refused with one line, no RuntimeWarning."""
    done = sub("solve", SPEC, "-o", tmp_path / "r.h5", "-q", "--set", "crease.kappa_g=sqrt(s)",
               "--set", "crease.s=[0, 1]", timeout=120)
    refused(done, "crease.kappa_g is not smooth")
    assert "Warning" not in done.stderr
    assert files(tmp_path) == set()


# --- Ctrl-C ----------------------------------------------------------------------------

def test_ctrl_c_during_solve_exits_130_with_one_line_and_nothing_written(tmp_path):
    out = tmp_path / "r.h5"
    proc = subprocess.Popen(
        [sys.executable, "-m", "foldopt", "solve", str(SPEC), "-o", str(out),
         "--set", "basis.degree=40", "--set", "basis.nodes=2048"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=tmp_path)
    time.sleep(12.0)  # past the imports and into the solve (which takes far longer)
    assert proc.poll() is None, proc.communicate()
    proc.send_signal(signal.SIGINT)
    try:
        _, stderr = proc.communicate(timeout=60)
    except subprocess.TimeoutExpired:
        proc.kill()
        pytest.fail("solve did not stop within 60 s of Ctrl-C")
    assert proc.returncode == 130, (proc.returncode, stderr)
    lines = [line for line in stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and "interrupted" in lines[0], stderr
    assert "Traceback" not in stderr
    assert files(tmp_path) == set()


# --- export: whole files or none ------------------------------------------------------

@pytest.fixture(scope="module")
def pattern_h5(tmp_path_factory) -> Path:
    """A real result of several creases (the curved pleat, given fold: 4 s)."""
    path = tmp_path_factory.mktemp("pattern") / "pleat.h5"
    done = sub("solve", ROOT / "configs" / "curved_pleat.yaml", "-q", "-o", path,
               "--set", "fold.mode=fixed", "--set", "basis.degree=2", "--set", "basis.nodes=16",
               "--set", "solver.grid_points=81", timeout=180)
    assert done.returncode == 0, done.stderr
    return path


class _Stop(OSError):
    """The injected failure: a disk that fills up half-way through a file."""


def _fail_mid_write(monkeypatch, suffix: str, exc: BaseException, size: int = 800) -> None:
    """Make the writer of ``suffix`` files write ``size`` bytes of its file, then raise
    ``exc``."""
    import pathlib
    import xml.etree.ElementTree as ET

    import ezdxf.document

    from foldopt import export as ex

    def partial(target) -> None:
        with open(target, "w", encoding="utf-8") as fh:
            fh.write("p" * size)
        raise exc

    if suffix in ex.MESH_FORMATS:
        def writer(mesh, fh, *args):
            fh.write("v" * size)
            fh.flush()
            raise exc
        monkeypatch.setattr(ex, f"_write_{suffix[1:]}", writer)
    elif suffix == ".svg":
        monkeypatch.setattr(ET.ElementTree, "write", lambda self, target, **kw: partial(target))
    elif suffix == ".dxf":
        monkeypatch.setattr(ezdxf.document.Drawing, "saveas",
                            lambda self, target, *a, **kw: partial(target))
    else:
        monkeypatch.setattr(pathlib.Path, "write_text", lambda self, *a, **kw: partial(self))


#: (option, file name, result): every kind of file ``export`` writes, of one crease and of
#: a pattern of several
EXPORTS = [("--mesh", "m.obj", "one"), ("--mesh", "m.stl", "one"), ("--mesh", "m.ply", "one"),
           ("--pattern", "p.svg", "one"), ("--pattern", "p.dxf", "one"),
           ("--dxf", "d.dxf", "one"), ("--fold", "f.fold", "one"),
           ("--mesh", "m.obj", "pattern"), ("--pattern", "p.svg", "pattern"),
           ("--fold", "f.fold", "pattern")]


@pytest.mark.parametrize("exc", ["disk full", "Ctrl-C"])
@pytest.mark.parametrize(("option", "name", "which"), EXPORTS)
def test_an_export_that_fails_mid_write_leaves_no_file(tmp_path, monkeypatch, good, pattern_h5,
                                                      option, name, which, exc):
    """Issue 18: an export that fails half-way (a full disk, Ctrl-C) leaves neither its
    file nor a temporary, and a file it would have replaced is as it was."""
    source = good if which == "one" else pattern_h5
    out = tmp_path / "out"
    out.mkdir()
    error = _Stop(28, "No space left on device") if exc == "disk full" else KeyboardInterrupt()
    _fail_mid_write(monkeypatch, Path(name).suffix, error)
    done = cli("export", source, option, out / name)
    assert done.exit_code == (2 if exc == "disk full" else 130), done.output
    assert "Traceback" not in done.output
    assert files(out) == set()
    (out / name).write_bytes(b"the user's old file")
    done = cli("export", source, option, out / name)
    assert done.exit_code != 0
    assert files(out) == {name}
    assert (out / name).read_text() == "the user's old file"


def test_an_export_of_several_files_writes_all_or_none(tmp_path, monkeypatch, good):
    """Issue 18: ``--mesh --pattern --fold`` with the last one failing leaves none of the
    new files (the mesh and the SVG were finished first) and the old ones untouched."""
    _fail_mid_write(monkeypatch, ".fold", _Stop(28, "No space left on device"))
    args = ["--mesh", tmp_path / "m.obj", "--pattern", tmp_path / "p.svg",
            "--fold", tmp_path / "f.fold"]
    before = files(tmp_path)
    refused(cli("export", good, *args), "could not write")
    assert files(tmp_path) == before
    (tmp_path / "p.svg").write_bytes(b"old pattern")
    refused(cli("export", good, *args), "could not write")
    assert files(tmp_path) == before | {"p.svg"}
    assert (tmp_path / "p.svg").read_text() == "old pattern"
    monkeypatch.undo()
    done = cli("export", good, *args)  # and without the failure: all three, replacing p.svg
    assert done.exit_code == 0, done.output
    assert files(tmp_path) == before | {"m.obj", "p.svg", "f.fold"}
    assert (tmp_path / "p.svg").read_text().startswith("<?xml")


def test_written_together_puts_back_what_it_replaced_when_a_rename_fails(tmp_path,
                                                                        monkeypatch):
    """The last step of an export of several files renames each onto its target; a
    rename that fails puts back the files already renamed (the old one, or none)."""
    (tmp_path / "b.txt").write_text("old b")
    real = os.replace

    def replace(src, dst):
        if Path(dst).name == "c.txt":
            raise _Stop(5, "Input/output error")
        real(src, dst)

    monkeypatch.setattr(paths.os, "replace", replace)
    with pytest.raises(_Stop), paths.written_together():
        for name in ("a.txt", "b.txt", "c.txt"):
            with paths.atomic_path(tmp_path / name) as tmp:
                tmp.write_text(f"new {name}")
    assert files(tmp_path) == {"b.txt"}
    assert (tmp_path / "b.txt").read_text() == "old b"


# --- Ctrl-C in every command ----------------------------------------------------------

SWEEP_SPEC = """\
name: cheap
crease: {kappa_g: 1, s: [0, pi/2]}
sheet: {width: 0.5}
material: {K: 10, gamma0: pi/2}
fold: {mode: uniform}
basis: {degree: 2, nodes: 16}
solver: {grid_points: 41}
"""


@pytest.fixture(scope="module")
def sweep_h5(tmp_path_factory) -> Path:
    """The sweep.h5 of a real 2 x 2 sweep (a grid of two axes, 4 cheap points)."""
    folder = tmp_path_factory.mktemp("sweep")
    spec = folder / "cheap.yaml"
    spec.write_text(SWEEP_SPEC)
    done = cli("sweep", spec, "--grid", "sheet.width=0.3,0.4", "--grid",
               "material.K=10,20", "--jobs", "1", "--out", folder / "out", "-q")
    assert done.exit_code == 0, done.output
    return folder / "out" / "sweep.h5"


def _one_interrupted_line(text: str, *context) -> None:
    lines = [line for line in text.splitlines() if line.strip()]
    assert lines == ["error: interrupted (Ctrl-C)"], (*context, text[-2000:])


def _interrupting(monkeypatch, target: str) -> None:
    def stop(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(target, stop)


#: each command, and a function inside its work that Ctrl-C is made to stop
INTERRUPTED_COMMANDS = {
    "info": (["info", "{good}"], "foldopt.store.read_result"),
    "info --json": (["info", "--json", "{good}"], "foldopt.result.Result.summary"),
    "plot": (["plot", "{good}", "--out", "{out}"], "foldopt.plots.plot_files"),
    "export": (["export", "{good}", "--mesh", "{out}/m.obj"], "foldopt.export.build_mesh"),
    "report": (["report", "{good}", "-o", "{out}/r.html"], "foldopt.cli_report.write_page"),
    "plot-sweep": (["plot-sweep", "{sweep}", "--out", "{out}"],
                   "foldopt.plots_sweep.plot_sweep_file"),
    "materials": (["materials"], "foldopt.materials.table"),
}


@pytest.mark.parametrize("command", list(INTERRUPTED_COMMANDS))
def test_ctrl_c_in_any_command_is_one_line_and_exit_130(tmp_path, monkeypatch, good, sweep_h5,
                                                        command):
    """Issue 18: Ctrl-C in a command other than ``solve`` exits 130 with one line on stderr
    (Typer alone exits 130 saying nothing; older click said "Aborted!" with exit 1)."""
    args, target = INTERRUPTED_COMMANDS[command]
    out = tmp_path / "out"
    out.mkdir()
    _interrupting(monkeypatch, target)
    done = cli(*[a.format(good=good, out=out, sweep=sweep_h5) for a in args])
    assert done.exit_code == 130, done.output
    _one_interrupted_line(done.output)
    assert files(out) == set()


@pytest.mark.parametrize("jobs", ["1", "2"])
def test_ctrl_c_while_a_figure_is_saved_leaves_none(tmp_path, monkeypatch, good, jobs):
    """Ctrl-C while ``plot`` saves its rulings figure (in one process, or in one of two
    worker processes): none of the figures is left, nor a temporary. The interrupt comes
    from the call that writes the PNG's bytes (``figure_files.save_figure`` stores them
    through Pillow), after half a file is written."""
    from PIL import Image

    real = Image.Image.save
    hit = []

    def save(self, target, *args, **kwargs):
        if "_rulings" in str(target):
            hit.append(target)
            with open(target, "wb") as fh:
                fh.write(b"half a png")
            raise KeyboardInterrupt
        return real(self, target, *args, **kwargs)

    monkeypatch.setattr(Image.Image, "save", save)
    done = cli("plot", good, "--out", tmp_path / "figures", "--jobs", jobs)
    assert hit or jobs == "2", "the PNG was not written through Image.save"
    assert done.exit_code == 130, done.output
    _one_interrupted_line(done.output)
    assert not list((tmp_path / "figures").iterdir())


def test_ctrl_c_in_a_weakref_callback_is_raised_again(monkeypatch):
    """Found by the random-moment test below: SIGINT landing in a weak-reference callback
    (matplotlib has many) was printed as "Exception ignored in ..." and the command went
    on to exit 0. The entry point's hook raises it again in ordinary code."""
    import weakref

    from foldopt import launch

    monkeypatch.setattr(sys, "unraisablehook", launch._unraisable(sys.unraisablehook))

    class Thing:
        pass

    def callback(ref):
        raise KeyboardInterrupt

    thing = Thing()
    ref = weakref.ref(thing, callback)
    with pytest.raises(KeyboardInterrupt):
        del thing  # the callback's KeyboardInterrupt is unraisable here
        time.sleep(2.0)  # ... and raised again within 0.01 s
    assert ref() is None


def _interrupt_at(args: list, delay: float) -> tuple[int | None, str]:
    """``foldopt ARGS`` sent SIGINT after ``delay`` s: (exit code, stderr), or (None, stderr)
    if it had finished first."""
    proc = subprocess.Popen([sys.executable, "-m", "foldopt", *map(str, args)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    time.sleep(delay)
    finished = proc.poll() is not None
    if not finished:
        proc.send_signal(signal.SIGINT)
    try:
        _, stderr = proc.communicate(timeout=60)
    except subprocess.TimeoutExpired:
        proc.kill()
        pytest.fail(f"foldopt {args[0]} did not stop within 60 s of Ctrl-C")
    return (None if finished else proc.returncode), stderr


def test_ctrl_c_at_a_random_moment_of_start_up_or_work(tmp_path, good, sweep_h5):
    """SIGINT at a random moment from 0.4 s (past Python's own start-up, into the imports
    of the command line, numpy, h5py, matplotlib) to the end of the command: exit 130 (as
    the shell reports it: Python may end by re-raising SIGINT after the line) with one
    line, no traceback, no file written; or, when the signal comes after the work, exit 0
    with nothing on stderr (Ctrl-C in Python's teardown is ignored). A Ctrl-C that lands
    in a weak-reference callback is raised again (``foldopt.launch``), never lost with an
    "Exception ignored" message. ``FOLDOPT_ROBUSTNESS_SCALE`` runs more."""
    rng = np.random.default_rng(SEED + 18)
    out = tmp_path / "out"
    commands = [["info", good], ["plot", good, "--out", out], ["export", good, "--mesh",
                out / "m.obj", "--fold", out / "m.fold"], ["report", good, "-o", out / "r.html"],
                ["plot-sweep", sweep_h5, "--out", out], ["materials"]]
    counts = {"interrupted_commands": 0, "interrupts_after_the_end": 0}
    for trial in range(len(commands) * SCALE):
        args = commands[trial % len(commands)]
        out.mkdir(exist_ok=True)
        delay = float(rng.uniform(0.4, 3.0))
        code, stderr = _interrupt_at(args, delay)
        if code is None or code == 0:  # done before the signal (0: it came in the teardown)
            assert code is None or stderr == "", (args[0], stderr[-2000:])
            counts["interrupts_after_the_end"] += 1
        else:
            counts["interrupted_commands"] += 1
            assert code in (130, -signal.SIGINT), (args[0], code, stderr[-2000:])
            assert "Traceback" not in stderr, stderr[-2000:]
            _one_interrupted_line(stderr, args[0], code, delay)
            assert files(out) == set(), args
        shutil.rmtree(out)
    _log(counts)


# --- damaged sweep summaries (issue 18 item 10, the sweep half) ------------------------

def _replace(f: h5py.File, name: str, **kw) -> None:
    """``name`` recreated with ``kw`` (``data=...``, or ``shape``/``dtype``/...)."""
    del f[name]
    f.create_dataset(name, **kw)


def _damage_sweep(path: Path, how: str, tmp_path: Path) -> None:
    with h5py.File(path, "r+") as f:
        shape = f["reduction"].shape
        if how == "no sweep_yaml":
            del f.attrs["sweep_yaml"]
        elif how == "no axes":
            del f["axes"]
        elif how == "no labels":
            del f["labels"]
        elif how == "sweep_yaml a list":
            f.attrs["sweep_yaml"] = "- sheet.width\n- material.K\n"
        elif how == "sweep_yaml invalid YAML":
            f.attrs["sweep_yaml"] = "grid: {sheet.width: [0.3, 0.4\n"
        elif how == "sweep_yaml a number":
            f.attrs["sweep_yaml"] = 7.0
        elif how == "sweep_yaml an alias bomb":
            f.attrs["sweep_yaml"] = ("a: &a [x, x, x, x, x, x, x, x, x, x]\n" + "".join(
                f"{c}: &{c} [*{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}]\n"
                for p, c in zip("abcdefgh", "bcdefghi", strict=True)) + "grid: {sheet.width: *i}\n")
        elif how == "extra grid axis":
            grid = h5py_text(f.attrs["sweep_yaml"])
            f.attrs["sweep_yaml"] = grid + "  sheet.width_left: [0.1]\n"
        elif how == "strings in a numeric field":
            _replace(f, "energy/total", data=np.full(shape, "1.5", dtype=object),
                     dtype=h5py.string_dtype())
        elif how == "references in a numeric field":
            _replace(f, "reduction", shape=shape, dtype=h5py.ref_dtype)
        elif how == "an extra dimension":
            _replace(f, "gamma_max", data=np.zeros((*shape, 2)))
        elif how == "1e10 rows":
            _replace(f, "upsilon_min", shape=(10**10,), dtype="f8", chunks=(4096,))
        elif how == "1e10 labels":
            _replace(f, "labels/material.K", shape=(10**10,), dtype=h5py.string_dtype(),
                     chunks=(4096,))
        elif how == "inf energy":
            data = f["energy/crease"][()]
            data.flat[0] = np.inf
            f["energy/crease"][...] = data
        elif how == "NaN energy of a finished point":
            data = f["baseline/energy/total"][()]
            data.flat[1] = np.nan
            f["baseline/energy/total"][...] = data
        elif how == "unknown status":
            data = f["status"][()]
            data.flat[0] = 7
            f["status"][...] = data
        elif how == "rulings of the wrong length":
            _replace(f, "left/beta", data=np.zeros((*shape, 3)))
        elif how == "labels of the wrong length":
            _replace(f, "labels/sheet.width", data=["0.3"], dtype=h5py.string_dtype())
        elif how == "zip a string":
            f.attrs["zip"] = "no"
        elif how == "axis of NaN":
            _replace(f, "axes/sheet.width", data=np.array([np.nan, 0.4]))
        else:
            raise AssertionError(how)


def h5py_text(value) -> str:
    return value.decode() if isinstance(value, bytes) else str(value)


SWEEP_DAMAGES = ["no sweep_yaml", "no axes", "no labels", "sweep_yaml a list",
                 "sweep_yaml invalid YAML", "sweep_yaml a number", "sweep_yaml an alias bomb",
                 "extra grid axis", "strings in a numeric field",
                 "references in a numeric field", "an extra dimension", "1e10 rows",
                 "1e10 labels", "inf energy", "NaN energy of a finished point",
                 "unknown status", "rulings of the wrong length", "labels of the wrong length",
                 "zip a string", "axis of NaN"]


@pytest.mark.parametrize("how", SWEEP_DAMAGES)
def test_a_damaged_sweep_summary_is_refused_by_every_reader(tmp_path, sweep_h5, how):
    """Issue 18 item 10: ``sweep.h5`` damaged in one name, header intact: ``read_sweep``
    refuses it, ``plot-sweep``, ``plot`` and ``info`` exit 2 with one line and write
    nothing (before: ``KeyError``/``TypeError``/``ArrayMemoryError`` tracebacks, figures
    of infinite energies, or ``info`` printing counts from a file it never checked)."""
    path = tmp_path / "sweep.h5"
    shutil.copy(sweep_h5, path)
    _damage_sweep(path, how, tmp_path)
    from foldopt.sweep import read_sweep

    with pytest.raises(ValueError, match="damaged"):
        read_sweep(path)
    out = tmp_path / "figures"
    refused(cli("plot-sweep", path, "--out", out), "damaged")
    refused(cli("plot", path, "--out", out), "damaged")
    refused(cli("info", path), "damaged")
    refused(cli("info", "--json", path), "damaged")
    assert not out.exists() or not list(out.iterdir())


@pytest.mark.parametrize("kind", ["external link", "virtual dataset", "soft link out"])
def test_links_out_of_a_sweep_summary_are_refused_without_hanging(tmp_path, sweep_h5, kind):
    """A sweep summary whose ``reduction`` is a link to a FIFO (or a virtual dataset
    reading one) hung ``plot-sweep`` and ``info``; now one line, exit 2."""
    path = tmp_path / "sweep.h5"
    shutil.copy(sweep_h5, path)
    os.mkfifo(tmp_path / "pipe.h5")
    with h5py.File(path, "r+") as f:
        shape = f["reduction"].shape
        del f["reduction"]
        if kind == "external link":
            f["reduction"] = h5py.ExternalLink(str(tmp_path / "pipe.h5"), "/reduction")
        elif kind == "virtual dataset":
            layout = h5py.VirtualLayout(shape=shape, dtype="f8")
            layout[...] = h5py.VirtualSource(str(tmp_path / "pipe.h5"), "reduction",
                                             shape=shape)
            f.create_virtual_dataset("reduction", layout, fillvalue=0.0)
        else:
            f["reduction"] = h5py.SoftLink("/no/such/thing")
    for command in (["plot-sweep", path, "--out", tmp_path / "figures"], ["info", path]):
        refused(sub(*command, timeout=30), "reduction")
    assert not (tmp_path / "figures").exists()


# --- damaged /curve (a drawn crease's source and fit) -------------------------------------


@pytest.fixture
def drawn(tmp_path, synthetic_quarter_circle) -> Path:
    """A result of a drawn crease: the quarter circle with a ``/curve`` group (its drawn
    points on the arc, the fit's numbers as a fit of them would give)."""
    from foldopt.result import DrawnCurve

    t = np.linspace(0.0, np.pi / 2, 12)
    fit = {"length": np.pi / 2, "closed": False, "reoriented": False, "smoothing": 1e-6,
           "residual_rms": 1e-5, "residual_max": 3e-5, "n_points": 12, "modes": 8,
           "parameter": "arc length"}
    curve = DrawnCurve(file="/drawings/quarter.csv", source="csv", element=None, unit=1.0,
                       smoothing=None, fit=fit, points=np.column_stack([np.cos(t), np.sin(t)]))
    path = tmp_path / "drawn.h5"
    write_result(dataclasses.replace(synthetic_quarter_circle, curve=curve), path)
    return path


def _damage_curve(path: Path, how: str) -> None:
    with h5py.File(path, "r+") as f:
        g, points = f["curve"], f["curve/points"][()]
        if how == "NaN in the drawn points":
            points[3, 1] = np.nan
            del g["points"]
            g["points"] = points
        elif how == "points of three columns":
            del g["points"]
            g["points"] = np.column_stack([points, points[:, 0]])
        elif how == "points 1-D":
            del g["points"]
            g["points"] = points[:, 0]
        elif how == "one drawn point":
            del g["points"]
            g["points"] = points[:1]
        elif how == "points as text":
            del g["points"]
            g["points"] = np.array([["1", "2"]] * 4, dtype=h5py.string_dtype())
        elif how == "no points":
            del g["points"]
        elif how == "missing file name":
            del g.attrs["file"]
        elif how == "file name a number":
            g.attrs["file"] = 3.0
        elif how == "unit as text":
            g.attrs["unit"] = "1"
        elif how == "unit NaN":
            g.attrs["unit"] = np.nan
        elif how == "unit 0":
            g.attrs["unit"] = 0.0
        elif how == "smoothing as text":
            g.attrs["smoothing"] = "0.5"
        elif how == "fit_closed as text":
            g.attrs["fit_closed"] = "no"
        elif how == "fit_n_points 2.5":
            g.attrs["fit_n_points"] = 2.5
        elif how == "fit_length inf":
            g.attrs["fit_length"] = np.inf
        elif how == "fit_residual_rms a reference":
            g.attrs["fit_residual_rms"] = f["fields/s"].ref
        elif how == "missing fit_parameter":
            del g.attrs["fit_parameter"]
        elif how == "curve a dataset":
            del f["curve"]
            f["curve"] = np.zeros(3)
        elif how == "curve a link out":
            del f["curve"]
            f["curve"] = h5py.ExternalLink("elsewhere.h5", "/curve")
        else:
            raise AssertionError(how)


CURVE_DAMAGES = ["NaN in the drawn points", "points of three columns", "points 1-D",
                 "one drawn point", "points as text", "no points", "missing file name",
                 "file name a number", "unit as text", "unit NaN", "unit 0",
                 "smoothing as text", "fit_closed as text", "fit_n_points 2.5",
                 "fit_length inf", "fit_residual_rms a reference", "missing fit_parameter",
                 "curve a dataset", "curve a link out"]


def test_the_drawn_curve_reads_back(drawn):
    curve = read_result(drawn).curve
    assert curve is not None and curve.name == "quarter.csv" and curve.points.shape == (12, 2)
    assert curve.smoothing is None and curve.fit["closed"] is False


@pytest.mark.parametrize("how", CURVE_DAMAGES)
def test_a_damaged_curve_group_is_refused_by_every_reader(tmp_path, drawn, how):
    """Issue 18: ``/curve`` (a drawn crease, result format 1.6 on) damaged in one name:
    refused as damaged, one line, exit 2, nothing written (before: text read as a number,
    ``"no"`` read as True, a (k, 3) array of points drawn, a NaN unit accepted)."""
    _damage_curve(drawn, how)
    with pytest.raises(ResultFileError, match="damaged"):
        read_result(drawn)
    out = tmp_path / "out"
    refused(cli("info", drawn), "damaged")
    refused(cli("export", drawn, "--pattern", out / "p.svg"), "damaged")
    refused(cli("plot", drawn, "--out", out), "damaged")
    assert not out.exists() or not list(out.iterdir())


# --- random damage (the long run multiplies the count: docs/dev/robustness_run.py) -------

SCALE = max(1, int(os.environ.get("FOLDOPT_ROBUSTNESS_SCALE", "1")))
SEED = int(os.environ.get("FOLDOPT_ROBUSTNESS_SEED", "11"))


def _log(record: dict) -> None:
    log = os.environ.get("FOLDOPT_ROBUSTNESS_LOG")
    if log:
        with open(log, "a", encoding="utf-8") as fh:
            fh.write(json.dumps({"module": "file_guards", **record}) + "\n")


def _bad_values(rng: np.random.Generator, f: h5py.File, shape: tuple,
                reference: str = "fields/s") -> list:
    n = int(np.prod(shape)) if shape else 1
    nan = np.full(shape, 1.0)
    nan.flat[int(rng.integers(n))] = rng.choice([np.nan, np.inf, -np.inf])
    text = np.array(["x"] * max(n, 1), dtype=h5py.string_dtype())
    return [nan, np.zeros(shape[:1]), np.zeros((*shape, 2)), text,
            np.zeros(shape, dtype="complex128"), f[reference].ref, "text", np.inf, np.nan,
            -1.0, 1e300, np.zeros(shape, dtype=[("a", "f8")]) if shape else b"\xff\xfe",
            h5py.SoftLink("/nowhere"), h5py.ExternalLink("other.h5", "/x"), "huge"]


def _random_damage(rng: np.random.Generator, path: Path, within: str = "") -> str:
    """Replace one dataset or attribute of the file (under the group ``within``, "" the
    whole file) with a value of the wrong kind."""
    with h5py.File(path, "r+") as f:
        datasets, attributes = [], []
        top = f[within] if within else f
        top.visititems(lambda name, obj: datasets.append(f"{within}/{name}".lstrip("/"))
                       if isinstance(obj, h5py.Dataset) else None)
        groups = [within] if within else ["", *[n for n in f if isinstance(f[n], h5py.Group)],
                                          *[g for g in ("baseline/energy", "left", "right")
                                            if g in f]]
        for name in groups:
            attributes += [(name, key) for key in (f[name] if name else f).attrs
                           if key not in ("CLASS", "NAME", "REFERENCE_LIST", "DIMENSION_LIST")]
        if rng.random() < 0.6:
            name = datasets[int(rng.integers(len(datasets)))]
            shape = f[name].shape
            value = _bad_values(rng, f, shape, datasets[0])[int(rng.integers(15))]
            del f[name]
            if isinstance(value, str) and value == "huge":
                f.create_dataset(name, shape=(10**11,), dtype="f8", chunks=(4096,))
            else:
                f[name] = value
            return f"dataset {name}: {type(value).__name__}"
        group, key = attributes[int(rng.integers(len(attributes)))]
        target = (f[group] if group else f).attrs
        if key in ("format", "format_version"):
            key = "name"
        value = _bad_values(rng, f, (), datasets[0])[int(rng.integers(11))]
        target[key] = value
        return f"attribute {group}/{key}: {value!r}"[:120]


def _no_nan_json(text: str):
    def refuse(name):
        raise ValueError(f"{name} in JSON")
    return json.loads(text, parse_constant=refuse)


def test_random_damage_is_refused_or_read_whole(tmp_path, synthetic_quarter_circle_h5):
    """``read_result`` on a file with one random damage: a ``ResultFileError`` or a
    result with every number finite; ``info --json`` on it: exit 2 with one line, or
    valid JSON without NaN. Never another exception (a traceback)."""
    rng = np.random.default_rng(SEED)
    counts = {"damaged_result_files": 0, "damaged_refused": 0, "damaged_read": 0,
              "damaged_cli_checked": 0}
    for trial in range(40 * SCALE):
        path = tmp_path / f"d{trial}.h5"
        shutil.copy(synthetic_quarter_circle_h5, path)
        what = _random_damage(rng, path)
        counts["damaged_result_files"] += 1
        try:
            result = read_result(path)
        except ResultFileError:
            counts["damaged_refused"] += 1
        else:
            counts["damaged_read"] += 1
            from foldopt.store import check_finite

            check_finite(result)  # what was read is whole
        if trial % 4 == 0:
            done = cli("info", "--json", path)
            counts["damaged_cli_checked"] += 1
            assert done.exit_code in (0, 2), (what, done.output[-2000:])
            if done.exit_code == 0:
                _no_nan_json(done.output)
            else:
                refused(done)
        path.unlink()
    _log(counts)
    assert counts["damaged_refused"] > 0


def test_random_damage_of_curve_is_refused_or_read_whole(tmp_path, drawn):
    """The same for one random name of ``/curve``: refused, or read with every number of
    the curve finite and its points (k, 2)."""
    rng = np.random.default_rng(SEED + 4)
    counts = {"damaged_curve_files": 0, "damaged_curve_refused": 0, "damaged_curve_read": 0}
    for trial in range(20 * SCALE):
        path = tmp_path / f"c{trial}.h5"
        shutil.copy(drawn, path)
        what = _random_damage(rng, path, within="curve")
        counts["damaged_curve_files"] += 1
        try:
            curve = read_result(path).curve
        except ResultFileError:
            counts["damaged_curve_refused"] += 1
        else:
            counts["damaged_curve_read"] += 1
            assert curve.points.ndim == 2 and curve.points.shape[1] == 2, what
            assert np.isfinite(curve.points).all() and np.isfinite(curve.unit), what
            assert all(np.isfinite(v) for v in curve.fit.values()
                       if not isinstance(v, str)), what
        path.unlink()
    _log(counts)
    assert counts["damaged_curve_refused"] > 0


def test_random_damage_of_a_sweep_summary_is_refused_or_read_whole(tmp_path, sweep_h5):
    """One random dataset or attribute of a real ``sweep.h5`` replaced by a value of the
    wrong kind: ``read_sweep`` refuses it (``ValueError``) or reads arrays of the sweep's
    shape without an infinite number; ``info --json`` exits 2 with one line or prints
    JSON; every fifth file also goes through ``plot-sweep`` (exit 0 or 2, one line)."""
    from foldopt.sweep import read_sweep

    rng = np.random.default_rng(SEED + 10)
    counts = {"damaged_sweep_files": 0, "damaged_sweep_refused": 0, "damaged_sweep_read": 0}
    for trial in range(20 * SCALE):
        path = tmp_path / f"s{trial}" / "sweep.h5"
        path.parent.mkdir()
        shutil.copy(sweep_h5, path)
        what = _random_damage(rng, path)
        counts["damaged_sweep_files"] += 1
        try:
            data = read_sweep(path)
        except ValueError:
            counts["damaged_sweep_refused"] += 1
        else:
            counts["damaged_sweep_read"] += 1
            shape = data.arrays["status"].shape
            for name, array in data.arrays.items():
                assert array.shape[:len(shape)] == shape, (what, name)
                if array.dtype.kind == "f":
                    assert not np.isinf(array).any(), (what, name)
        done = cli("info", "--json", path)
        assert done.exit_code in (0, 2), (what, done.output[-2000:])
        if done.exit_code == 0:
            _no_nan_json(done.output)
        else:
            refused(done)
        if trial % 5 == 0:
            done = cli("plot-sweep", path, "--out", path.parent / "figures")
            assert done.exit_code in (0, 2), (what, done.output[-2000:])
            if done.exit_code == 2:
                refused(done)
        shutil.rmtree(path.parent)
    _log(counts)
    assert counts["damaged_sweep_refused"] > 0


def test_exports_failing_at_random_leave_nothing(tmp_path, monkeypatch, good, pattern_h5):
    """Random exports (one to four files of a random kind, of one crease or a pattern),
    one of them failing after a random number of bytes with a full disk or Ctrl-C: no
    new file, no temporary, the files already there unchanged."""
    rng = np.random.default_rng(SEED + 1)
    counts = {"exports_failed_at_random": 0}
    kinds = {"one": [("--mesh", ".obj"), ("--mesh", ".stl"), ("--mesh", ".ply"),
                     ("--pattern", ".svg"), ("--dxf", ".dxf"), ("--fold", ".fold")],
             "pattern": [("--mesh", ".obj"), ("--mesh", ".ply"), ("--pattern", ".svg"),
                         ("--fold", ".fold")]}
    for trial in range(8 * SCALE):
        which = "one" if trial % 2 == 0 else "pattern"
        chosen = {}
        for _ in range(int(rng.integers(1, 5))):
            option, suffix = kinds[which][int(rng.integers(len(kinds[which])))]
            chosen[option] = suffix  # an option once
        failing = list(chosen.values())[int(rng.integers(len(chosen)))]
        size = int(rng.integers(1, 5000))
        error = _Stop(28, "No space left on device") if rng.random() < 0.5 else \
            KeyboardInterrupt()
        folder = tmp_path / f"e{trial}"
        folder.mkdir()
        old = {}
        for option, suffix in chosen.items():
            if rng.random() < 0.3:  # a file of the user there already
                name = f"{option[2:]}{suffix}"
                (folder / name).write_bytes(f"old {name}".encode())
                old[name] = f"old {name}".encode()
        with monkeypatch.context() as m:
            _fail_mid_write(m, failing, error, size)
            done = cli("export", good if which == "one" else pattern_h5,
                       *[x for option, suffix in chosen.items()
                         for x in (option, folder / f"{option[2:]}{suffix}")])
        assert done.exit_code in (2, 130), done.output
        assert "Traceback" not in done.output
        assert {p.name: p.read_bytes() for p in folder.iterdir()} == old, (chosen, failing)
        counts["exports_failed_at_random"] += 1
    _log(counts)
