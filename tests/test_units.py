"""Real materials and sizes: units, the physical-to-model mapping, results, CLI and files.

The mapping (docs/units.md): lengths over ``L``, ``B = E t^3 / (12 (1 - nu^2))``,
crease law ``C (cos(gamma/2) - cos(gamma0/2))^2`` per length with
``C = 2 k / sin^2(gamma0/2)``, ``K = 4 C L / B``, energies ``(B/2) x`` the model's.
It is checked here against closed forms written out in the tests (the
planar-uniform cone), against an independent units library (pint, where
installed), and by scaling: the same fold in other units, at other sizes and
with another model length unit must give the same physics.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from typer.testing import CliRunner

from foldopt import units
from foldopt.result import in_physical_units, physical_units
from foldopt.spec import SpecError, spec_from_yaml

# The worked example's material (the polypropylene), written out here
T, E, NU, KC = 0.25e-3, 1.5e9, 0.42, 0.02
B_PP = E * T**3 / (12 * (1 - NU**2))


def physical_yaml(*, length="mm", radius=100.0, width=80.0, mode="natural", scale=None,
                  material=None, gamma0="90 deg", extra="", degree=6, nodes=64) -> str:
    """A quarter circle of ``radius`` (in ``length``), fold and material as asked."""
    material = material or (f"thickness: {T} m, youngs_modulus: {E} Pa, poisson_ratio: {NU}, "
                            f"crease_stiffness: {KC} N*m/m")
    scale_line = f", scale: {scale}" if scale is not None else ""
    return (
        f"name: pp\nunits: {{length: {length}{scale_line}}}\n"
        f"crease: {{kappa_g: 1/{radius!r}, s: [0, {radius!r}*pi/2]}}\n"
        f"sheet: {{width: {width!r}}}\n"
        f"material: {{{material}, gamma0: {gamma0}}}\n"
        f"fold: {{mode: {mode}{extra}}}\nbasis: {{degree: {degree}, nodes: {nodes}}}\n"
    )


def run(text: str):
    from foldopt.pipeline import run as solve

    return solve(spec_from_yaml(text))


# --------------------------------------------------------------------------------------
# Units parsing
# --------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def ureg():
    pint = pytest.importorskip("pint")
    return pint.UnitRegistry()


@pytest.mark.parametrize("text", [
    "0.25 mm", "1.5 GPa", "1.5GPa", "0.02 N*m/m", "20 mN*m/m", "0.02 N*m/(m*rad)",
    "90 deg", "1.2 rad", "3 um", "0.01 in", "10 psi", "2 kN/mm^2", "4 lbf", "5 mJ",
    "0.25mm", "1e-3 m", "2 N m / m",
])
def test_units_agree_with_pint(text, ureg):
    """Every unit and combination against pint (an independent units library)."""
    mine = units.parse_quantity(text)
    theirs = ureg.Quantity(text.replace("µ", "u")).to_base_units()
    assert mine.si == pytest.approx(float(theirs.magnitude), rel=1e-12)


def test_magnitudes_are_expressions_and_angles_convert():
    assert units.parse_quantity("50*pi mm").si == pytest.approx(0.05 * math.pi, rel=1e-15)
    assert units.quantity("90 deg", units.ANGLE, bare=1.0) == pytest.approx(math.pi / 2)
    assert units.quantity("pi/2", units.ANGLE, bare=1.0) == pytest.approx(math.pi / 2)
    assert units.quantity("90°", units.ANGLE, bare=1.0) == pytest.approx(math.pi / 2)
    assert units.parse_quantity("0.01 1/mm").si == pytest.approx(10.0)


@pytest.mark.parametrize("text, dims, words", [
    ("0.25 GPa", units.LENGTH, "is a pressure"),
    ("1 furlong", units.LENGTH, "unknown unit 'furlong'"),
    ("0.2 mm/", units.LENGTH, "ends too early"),
    ("1.5", units.PRESSURE, "needs a unit"),
    ("2 m**9", units.LENGTH, "power must be an integer"),
])
def test_unit_errors(text, dims, words):
    with pytest.raises(units.UnitError, match=words):
        units.quantity(text, dims, example="0.25 mm")


def test_grid_range_with_units():
    r = units.grid_range("0.1mm:0.5mm:5")
    assert r.values == ("0.1 mm", "0.2 mm", "0.3 mm", "0.4 mm", "0.5 mm")
    assert r.numbers == (0.1, 0.2, 0.3, 0.4, 0.5)
    assert units.grid_range("80 deg:120 deg:3").values == ("80.0 deg", "100.0 deg", "120.0 deg")
    assert units.grid_range("1:100:3") is None and units.grid_range("pi/4:pi/2:3") is None
    for bad in ("0.1mm:0.5GPa:3", "0.1mm:0.5mm:x", "0.1mm:0.5mm:0"):
        with pytest.raises(units.UnitError):
            units.grid_range(bad)
    # each value is what the spec accepts for the key
    for value in units.grid_range("0.1mm:0.5mm:3").values:
        spec_from_yaml(physical_yaml(), [f"material.thickness={value}"])


def test_energy_formatting():
    assert units.format_energy(8.2154e-3) == "8.215 mJ"
    assert units.format_energy(0.9232e-3) == "923.2 µJ"
    assert units.format_energy(2.5) == "2.5 J"


def test_solve_of_nondimensional_spec_imports_no_unit_machinery():
    """The CLI's import path stays light: no ezdxf, no material table, no pint."""
    code = ("import sys, foldopt.cli, foldopt.pipeline, foldopt.spec; "
            "print(sorted(m for m in ('ezdxf', 'pint', 'foldopt.materials', 'matplotlib') "
            "if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


# --------------------------------------------------------------------------------------
# The spec side
# --------------------------------------------------------------------------------------


def test_physical_spec_maps_to_the_model_by_the_documented_formulas():
    spec = spec_from_yaml(physical_yaml(scale="100 mm"))
    L = 0.1  # the model's length unit, metres
    C = 2 * KC / math.sin(math.pi / 4) ** 2
    assert spec.material.K == pytest.approx(4 * C * L / B_PP, rel=1e-14)
    assert spec.material.K == pytest.approx(8 * KC * L / (B_PP * 0.5), rel=1e-14)
    # the model problem is the paper's unit quarter circle, width 0.8
    assert spec.crease.s1 == pytest.approx(math.pi / 2) and spec.crease.s0 == 0
    assert float(spec.crease.kappa_g(0.3)) == pytest.approx(1.0)
    assert float(spec.sheet.width_left(0.3)) == pytest.approx(0.8)
    system = spec.units.system
    assert system.bending_modulus == pytest.approx(B_PP, rel=1e-14)
    assert system.energy_scale == pytest.approx(B_PP / 2)
    assert system.thickness_ratio == pytest.approx(0.25 / 80)
    # default length scale: the crease length
    default = spec_from_yaml(physical_yaml())
    assert default.units.system.length_scale == pytest.approx(50 * math.pi)
    assert default.crease.s1 == pytest.approx(1.0)
    assert default.material.K == pytest.approx(spec.material.K * math.pi / 2, rel=1e-13)


def test_physical_spec_round_trips_and_material_table():
    spec = spec_from_yaml(physical_yaml())
    assert spec_from_yaml(spec.to_yaml()) == spec
    named = spec_from_yaml(physical_yaml(material="name: polypropylene-0.25mm"))
    assert named.material.K == pytest.approx(spec.material.K, rel=1e-12)
    assert spec_from_yaml(named.to_yaml()) == named
    assert "name: polypropylene-0.25mm" in named.to_yaml()
    thicker = spec_from_yaml(physical_yaml(material="name: polypropylene-0.25mm"),
                             ["material.thickness=0.5mm"])
    assert thicker.material.K == pytest.approx(named.material.K / 8, rel=1e-12)
    # a tau start in 1/mm maps to the model's tau: times L
    tau = spec_from_yaml(physical_yaml(scale=100, extra=", tau: 0.001"))
    assert tau.fold.tau[0] == pytest.approx(0.1)
    assert spec_from_yaml(tau.to_yaml()) == tau


def test_units_in_spec_values_and_angles():
    text = physical_yaml().replace("width: 80.0", "width: 8 cm").replace(
        "s: [0, 100.0*pi/2]", "s: [0 mm, 0.05*pi m]")
    spec, plain = spec_from_yaml(text), spec_from_yaml(physical_yaml())
    assert spec.units.s1 == pytest.approx(50 * math.pi)
    assert float(spec.units.width_left(1.0)) == pytest.approx(80.0)
    assert spec.material.K == pytest.approx(plain.material.K, rel=1e-12)
    assert float(spec.sheet.width_left(0.5)) == pytest.approx(float(plain.sheet.width_left(0.5)))
    nondim = ("crease: {kappa_g: 1, s: [0, pi/2]}\nsheet: {width: 0.8}\n"
              "material: {K: 50, gamma0: 90 deg}\nfold: {gamma: 60 deg}\n")
    s = spec_from_yaml(nondim)
    assert s.material.gamma0 == pytest.approx(math.pi / 2) and s.units is None
    assert s.fold.gamma[0] == pytest.approx(math.pi / 3)


@pytest.mark.parametrize("change, key, words", [
    (("units: {length: mm}", "units: {length: furlong}"), "units.length", "length unit"),
    (("thickness: 0.00025 m", "thickness: 0.25 GPa"), "material.thickness", "is a pressure"),
    (("youngs_modulus: 1500000000.0 Pa", "youngs_modulus: 1.5"), "material.youngs_modulus",
     "needs a unit"),
    (("poisson_ratio: 0.42", "poisson_ratio: 0.7"), "material.poisson_ratio", "in \\(-1, 0.5\\)"),
    (("crease_stiffness: 0.02 N*m/m", "crease_stiffness: 0.02 N*m"), "material.crease_stiffness",
     "is an energy"),
    (("gamma0: 90 deg", "gamma0: 90 degs"), "material.gamma0", "unknown unit 'degs'"),
    (("gamma0: 90 deg", "gamma0: 90 mm"), "material.gamma0", "is a length"),
    (("units: {length: mm}\n", ""), "units.length", "required"),
    (("thickness: 0.00025 m", "K: 5, thickness: 0.00025 m"), "material.K", "not both"),
    (("width: 80.0", "width: 80 GPa"), "sheet.width", "is a pressure"),
])
def test_physical_spec_errors_name_the_key(change, key, words):
    text = physical_yaml()
    assert change[0] in text
    with pytest.raises(SpecError, match=words) as info:
        spec_from_yaml(text.replace(*change))
    assert info.value.key == key


def test_unknown_material_suggests_names():
    with pytest.raises(SpecError, match=r"did you mean 'polypropylene-0\.25mm'") as info:
        spec_from_yaml(physical_yaml(material="name: polypropylen"))
    assert info.value.key == "material.name"
    with pytest.raises(SpecError) as info:
        spec_from_yaml("units: {length: mm}\ncrease: {kappa_g: 0, s: [0, 1]}\n"
                       "sheet: {width: 1}\nmaterial: {K: 5, gamma0: 1}\n")
    assert info.value.key == "material.K"


def test_sweep_plan_varies_a_physical_key(tmp_path):
    """The sweep's planner accepts physical values (a comma list needs no wiring)."""
    from foldopt.sweep import plan_sweep

    path = tmp_path / "pp.yaml"
    path.write_text(physical_yaml(material="name: polypropylene-0.25mm"))
    plan = plan_sweep(path, ["material.thickness=0.2mm,0.4mm"])
    K = [p.spec.material.K for p in plan.points]
    assert K[0] == pytest.approx(8 * K[1], rel=1e-12)


# --------------------------------------------------------------------------------------
# Energies in joules against the closed form (planar-uniform cones)
# --------------------------------------------------------------------------------------


def cone_bending(length, radius, width, gamma):
    """Closed-form ``int kappa_p^2 dA`` of both flaps of a planar-uniform circular fold:
    ``(l / R) tan^2(gamma/2) ln((R + w) / (R - w))`` (dimensionless)."""
    ratio = (radius + width) / (radius - width)
    return length / radius * math.tan(gamma / 2) ** 2 * math.log(ratio)


@pytest.mark.parametrize("gamma_deg", [60.0, 90.0, 120.0])
def test_planar_uniform_energy_in_joules_is_the_closed_form(gamma_deg):
    R, w = 0.1, 0.08
    length = R * math.pi / 2
    g = math.radians(gamma_deg)
    result = run(physical_yaml(mode="fixed", extra=f", gamma: {gamma_deg} deg, tau: 0"))
    system = physical_units(result)
    joules = {k: system.energy(v) for k, v in result.energy.as_dict().items()}
    bending = B_PP / 2 * cone_bending(length, R, w, g)
    C = 2 * KC / math.sin(math.radians(45)) ** 2
    crease = C * length * (math.cos(g / 2) - math.cos(math.radians(45))) ** 2
    assert joules["bending_left"] + joules["bending_right"] == pytest.approx(bending, rel=1e-9)
    assert joules["crease"] == pytest.approx(crease, rel=1e-9, abs=1e-15)
    # the crease law's stiffness at gamma0 is k: (d^2/dgamma^2) C (cos(g/2) - c0)^2 = k
    h = 1e-4
    g0 = math.pi / 2

    def law(x):
        return C * (math.cos(x / 2) - math.cos(g0 / 2)) ** 2

    assert (law(g0 + h) - 2 * law(g0) + law(g0 - h)) / h**2 == pytest.approx(KC, rel=1e-6)


# --------------------------------------------------------------------------------------
# Scaling: the same physics in other units, at other sizes, with another model unit
# --------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def pp_mm():
    return in_physical_units(run(physical_yaml()))


def _energies(result):
    return np.array([result.energy.bending_left, result.energy.bending_right,
                     result.energy.crease])


def test_same_fold_in_metres_and_millimetres(pp_mm):
    metres = in_physical_units(run(physical_yaml(length="m", radius=0.1, width=0.08)))
    np.testing.assert_allclose(_energies(metres), _energies(pp_mm), rtol=1e-9)
    np.testing.assert_allclose(metres.solution.fields.crease_xyz * 1e3,
                               pp_mm.solution.fields.crease_xyz, rtol=0, atol=1e-9)
    np.testing.assert_allclose(metres.solution.fields.gamma, pp_mm.solution.fields.gamma,
                               atol=1e-10)


def test_same_fold_at_1_mm_and_1_m():
    """Radius 1 mm and 1 m: with the crease 1000 x softer at 1 m, the same K, so the
    same shape scaled by 1000 and the same energies (bending energy does not depend
    on size); with the sheet 1000 x stiffer instead (E x 1000), energies x 1000."""
    k = 2.0  # K of about 21 at 1 mm: a fold that stays folded

    def material(e, kc):
        return (f"thickness: {T} m, youngs_modulus: {e!r} Pa, poisson_ratio: {NU}, "
                f"crease_stiffness: {kc!r} N*m/m")

    small = in_physical_units(run(physical_yaml(radius=1.0, width=0.8, material=material(E, k))))
    big = in_physical_units(run(physical_yaml(radius=1000.0, width=800.0,
                                              material=material(E, k / 1000))))
    stiff = in_physical_units(run(physical_yaml(radius=1000.0, width=800.0,
                                                material=material(E * 1000, k))))
    assert 10 < physical_units(small).K == pytest.approx(physical_units(big).K, rel=1e-12)
    total = small.energy.total
    for r, factor in ((big, 1.0), (stiff, 1000.0)):
        assert r.energy.total == pytest.approx(factor * total, rel=1e-9)
        np.testing.assert_allclose(_energies(r), factor * _energies(small), rtol=0,
                                   atol=1e-6 * factor * total)
        np.testing.assert_allclose(r.solution.fields.crease_xyz,
                                   1000 * small.solution.fields.crease_xyz, atol=1e-3)
        np.testing.assert_allclose(r.solution.fields.gamma, small.solution.fields.gamma,
                                   atol=1e-6)


@pytest.mark.parametrize("scale", ["100 mm", "20 mm", "1 m"])
def test_model_length_unit_does_not_change_the_physics(pp_mm, scale):
    """Other model length units give other model problems (kappa_g, widths, K all
    change) but the same fold: the bending energy is scale-free and the crease
    energy scales with L in the core exactly as K = 4 C L / B says."""
    other = run(physical_yaml(scale=scale))
    assert other.K != pytest.approx(pp_mm.K)  # really another model problem
    other = in_physical_units(other)
    np.testing.assert_allclose(_energies(other), _energies(pp_mm), rtol=2e-6)
    np.testing.assert_allclose(other.solution.fields.gamma, pp_mm.solution.fields.gamma,
                               atol=2e-4)
    np.testing.assert_allclose(other.solution.fields.crease_xyz,
                               pp_mm.solution.fields.crease_xyz, atol=2e-3)  # mm


# --------------------------------------------------------------------------------------
# Result file, CLI
# --------------------------------------------------------------------------------------


def test_result_file_records_units(tmp_path, pp_mm):
    import h5py

    from foldopt.store import read_result, write_result

    model = run(physical_yaml(mode="fixed"))
    path = write_result(model, tmp_path / "pp.h5")
    with h5py.File(path) as f:
        assert f.attrs["unit_system"] == "SI"
        attrs = dict(f["units"].attrs)
        assert attrs["length_unit"] == "mm"
        assert attrs["bending_modulus"] == pytest.approx(B_PP, rel=1e-14)
        assert attrs["energy_scale"] == pytest.approx(B_PP / 2, rel=1e-14)
        assert attrs["K"] == pytest.approx(f.attrs["K"], rel=1e-14)
        assert "inextensible" in attrs["model"]
    back = read_result(path)
    assert back.units == physical_units(model)
    with pytest.raises(ValueError, match="physical units"):
        write_result(in_physical_units(model), tmp_path / "no.h5")


def test_nondimensional_result_file_says_so(tmp_path, synthetic_quarter_circle_h5):
    import h5py

    from foldopt.store import read_result

    with h5py.File(synthetic_quarter_circle_h5) as f:
        assert f.attrs["unit_system"] == "nondimensional" and "units" not in f
    result = read_result(synthetic_quarter_circle_h5)
    assert result.units is None and in_physical_units(result) is result
    assert "units" not in result.summary()


@pytest.fixture(scope="module")
def app():
    from foldopt.cli import app

    return app


def test_cli_solve_prints_joules_and_millimetres(tmp_path, app):
    spec = tmp_path / "pp.yaml"
    spec.write_text(physical_yaml(scale=100))
    out = tmp_path / "pp.h5"
    res = CliRunner().invoke(app, ["solve", str(spec), "-o", str(out), "-q"],
                             env={"COLUMNS": "200"})
    assert res.exit_code == 0, res.output
    assert "planar-uniform (mJ)" in res.output
    assert "lengths in mm" in res.output and "inextensible (zero-thickness)" in res.output
    # the planar-uniform total in mJ, from the closed form
    expected = B_PP / 2 * cone_bending(math.pi / 2 * 0.1, 0.1, 0.08, math.pi / 2) * 1e3
    assert f"{expected:.5g}" in res.output
    js = CliRunner().invoke(app, ["info", str(out), "--json"])
    summary = json.loads(js.output)
    assert summary["baseline_energy_J"]["total"] == pytest.approx(expected / 1e3, rel=1e-9)
    assert summary["units"]["length_unit"] == "mm"
    assert summary["energy_J"]["total"] == pytest.approx(
        summary["energy"]["total"] * B_PP / 2, rel=1e-12)


def test_cli_warns_for_a_thick_sheet_and_refuses_bad_units(tmp_path, app):
    spec = tmp_path / "thick.yaml"
    spec.write_text(physical_yaml(width=20.0, mode="fixed").replace(
        f"thickness: {T} m", "thickness: 2 mm"))
    res = CliRunner().invoke(app, ["solve", str(spec), "-o", str(tmp_path / "t.h5"), "-q"])
    assert res.exit_code == 0
    assert "warning:" in res.stderr and "thickness / narrowest width = 0.1" in res.stderr
    bad = tmp_path / "bad.yaml"
    bad.write_text(physical_yaml().replace(f"thickness: {T} m", "thickness: 0.25 GPa"))
    res = CliRunner().invoke(app, ["solve", str(bad), "-o", str(tmp_path / "b.h5")])
    assert res.exit_code == 2 and not (tmp_path / "b.h5").exists()
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "material.thickness" in lines[0]
    res = CliRunner().invoke(app, ["solve", str(spec), "--set", "units.length=furlong"])
    assert res.exit_code == 2 and "units.length" in res.stderr


def test_materials_command(app):
    from foldopt import materials

    res = CliRunner().invoke(app, ["materials"], env={"COLUMNS": "200"})
    assert res.exit_code == 0
    for m in materials.table():
        assert m.name in res.output
    assert "inextensible" in res.output
    # in a narrow terminal the names, which a spec types, are still whole
    res = CliRunner().invoke(app, ["materials"], env={"COLUMNS": "60"})
    for m in materials.table():
        assert m.name in res.output
    data = json.loads(CliRunner().invoke(app, ["materials", "--json"]).output)
    names = {d["name"] for d in data}
    assert {"paper-80gsm", "cardstock-0.3mm", "pet-mylar-0.125mm", "polypropylene-0.25mm",
            "aluminium-0.2mm", "steel-0.1mm"} <= names
    for d in data:
        for key in materials.PROPERTIES:
            assert d[key]["source"] and isinstance(d[key]["estimate"], bool)
        t, e, nu = (d[k]["value_si"] for k in ("thickness", "youngs_modulus", "poisson_ratio"))
        b = e * t**3 / (12 * (1 - nu**2))
        k = d["crease_stiffness"]["value_si"]
        lo, hi = d["K_hand_sized"]
        assert lo == pytest.approx(8 * k * 0.03 / (b * 0.5), rel=1e-12)
        assert hi == pytest.approx(10 * lo, rel=1e-12)
    assert "(estimate)" in CliRunner().invoke(app, ["materials", "--sources"]).output


# --------------------------------------------------------------------------------------
# Files and figures in the unit
# --------------------------------------------------------------------------------------


def test_svg_dxf_fold_are_true_size(tmp_path, app, pp_mm):
    import ezdxf

    from foldopt import export
    from foldopt.store import write_result

    h5 = write_result(run(physical_yaml(scale=100)), tmp_path / "pp.h5")
    svg, dxf, fold = tmp_path / "pp.svg", tmp_path / "pp.dxf", tmp_path / "pp.fold"
    res = CliRunner().invoke(app, ["export", str(h5), "--pattern", str(svg), "--dxf", str(dxf),
                                   "--fold", str(fold), "--mesh", str(tmp_path / "pp.obj")])
    assert res.exit_code == 0, res.output
    # the sheet: x from 0 to R + w = 180 mm, y from -w = -80 to R = 100 mm
    root = ET.parse(svg).getroot()
    width, height = (float(root.get(k).removesuffix("mm")) for k in ("width", "height"))
    vb = [float(v) for v in root.get("viewBox").split()]
    assert vb[2:] == pytest.approx([width, height]) and vb[:2] == [0, 0]  # 1 user unit = 1 mm
    assert width == pytest.approx(180 * 1.1, abs=1e-3) and height == pytest.approx(198, abs=1e-3)
    crease = root.find(".//{http://www.w3.org/2000/svg}path[@id='crease-path']").get("d")
    pts = np.array([[float(v) for v in p.split(",")] for p in crease[2:].split(" L ")])
    assert np.linalg.norm(pts[-1] - pts[0]) == pytest.approx(100 * math.sqrt(2), abs=1e-3)
    assert "mm" in root.find("{http://www.w3.org/2000/svg}desc").text
    doc = ezdxf.readfile(dxf)
    assert doc.header["$INSUNITS"] == 4
    msp = doc.modelspace()
    assert {e.dxf.layer for e in msp} == set(export.DXF_LAYERS)
    outline = np.array(msp.query('LWPOLYLINE[layer=="outline"]')[0].get_points("xy"))
    assert np.ptp(outline, axis=0) == pytest.approx([180, 180], abs=1e-6)
    line = np.array(msp.query('LWPOLYLINE[layer=="crease"]')[0].get_points("xy"))
    assert np.linalg.norm(line[-1] - line[0]) == pytest.approx(100 * math.sqrt(2), abs=1e-6)
    # the extents are those of every vertex drawn (ezdxf leaves them at +-1e20)
    drawn = np.concatenate(
        [np.array(e.get_points("xy")) for e in msp.query("LWPOLYLINE")]
        + [np.array([tuple(e.dxf.start)[:2], tuple(e.dxf.end)[:2]]) for e in msp.query("LINE")])
    assert tuple(doc.header["$EXTMIN"])[:2] == pytest.approx(tuple(drawn.min(axis=0)), abs=1e-9)
    assert tuple(doc.header["$EXTMAX"])[:2] == pytest.approx(tuple(drawn.max(axis=0)), abs=1e-9)
    data = json.loads(fold.read_text())
    assert data["frame_unit"] == "mm"
    assert np.ptp(np.array(data["vertices_coords"]), axis=0) == pytest.approx([180, 180],
                                                                           abs=1e-6)
    assert "# units: mm" in (tmp_path / "pp.obj").read_text()
    res = CliRunner().invoke(app, ["export", str(h5), "--pattern", str(svg), "--unit", "5"])
    assert res.exit_code == 2 and "true size" in res.stderr


def test_nondimensional_patterns_keep_their_scale(tmp_path, synthetic_quarter_circle):
    from foldopt import export

    path = export.write_pattern_dxf(synthetic_quarter_circle, tmp_path / "q.dxf", unit_mm=10)
    import ezdxf

    outline = np.array(ezdxf.readfile(path).modelspace().query(
        'LWPOLYLINE[layer=="outline"]')[0].get_points("xy"))
    assert np.ptp(outline, axis=0) == pytest.approx([18, 18], abs=1e-6)  # 1.8 units x 10 mm
    assert export.fold_data(synthetic_quarter_circle)["frame_unit"] == "unit"


def test_figures_label_axes_in_the_unit(pp_mm):
    from foldopt import plots

    fig = plots.rulings_figure(pp_mm)
    assert "mm" in fig.axes[1].get_xlabel() and "mm" in fig.axes[1].get_ylabel()
    fig = plots.fields_figure(pp_mm)
    assert fig.axes[0].get_ylabel().endswith("(1/mm)")
    assert fig.axes[1].get_xlabel() == "arc length s (mm)"
    fig = plots.folded_figure(pp_mm)
    assert fig.axes[0].get_zlabel() == "z (mm)"
    fig = plots.regression_figure(pp_mm)
    assert fig.axes[1].get_ylabel().endswith("(µJ/mm)")  # peak about 19 µJ/mm
    assert "J" in plots._energy_text(pp_mm)
    # the data are in mm: the flat sheet spans 180 mm
    x = np.concatenate([pp_mm.solution.left.edge_xy[:, 0], pp_mm.solution.right.edge_xy[:, 0]])
    assert np.ptp(x) == pytest.approx(180, abs=1e-6)


# --------------------------------------------------------------------------------------
# Several creases with units
# --------------------------------------------------------------------------------------

#: conftest's small pleat (radius 2, length 2, bands and spacing 0.3) at 50 mm per model
#: unit: radius 100 mm, length 100 mm, bands 15 mm, spacing 1.5 cm (a unit of its own)
PLEAT_MM = f"""
name: pleat_mm
units: {{length: mm, scale: 50}}
crease: {{kappa_g: 1/100, s: [0, 100]}}
sheet: {{width: 15}}
creases: {{count: 3, family: parallel, spacing: 1.5 cm}}
material: {{thickness: {T} m, youngs_modulus: {E} Pa, poisson_ratio: {NU},
           crease_stiffness: {KC} N*m/m, gamma0: 90 deg}}
fold: {{mode: natural}}
basis: {{degree: 2, nodes: 16}}
solver: {{grid_points: 41}}
"""


def test_pattern_with_units_is_the_model_pattern_at_its_size(tmp_path, app):
    """A pattern in millimetres is the nondimensional pattern with the material's K,
    scaled: the same model energies of every crease, positions x 50 mm, energies x B/2
    (the documented mapping), every crease's arc length and the SVG at true size."""
    from conftest import PLEAT

    from foldopt.result import crease_rows
    from foldopt.spec import parse_spec
    from foldopt.store import write_result

    spec = spec_from_yaml(PLEAT_MM)
    system = spec.units.system
    assert spec.creases.spacing == pytest.approx((0.3, 0.3), rel=1e-15)
    assert system.min_width == 15 and spec.units.spacing == pytest.approx((15, 15))
    assert spec_from_yaml(spec.to_yaml()) == spec  # the spacing written back as given
    mm = run(PLEAT_MM)
    model = dict(PLEAT, material={"K": system.K, "gamma0": "pi/2"})
    model["creases"] = {k: v for k, v in PLEAT["creases"].items() if k != "assignment"}
    nd = run(parse_spec(model).to_yaml())
    assert len(mm.creases) == 3
    for a, b in zip(mm.creases, nd.creases, strict=True):
        np.testing.assert_allclose(_energies(a.solution), _energies(b.solution), rtol=1e-9)
    shown = in_physical_units(mm)
    for a, b in zip(shown.creases, nd.creases, strict=True):
        assert a.offset == pytest.approx(50 * b.offset, rel=1e-12)
        np.testing.assert_allclose(a.solution.fields.crease_xyz,
                                   50 * b.solution.fields.crease_xyz, atol=1e-7)
        assert a.solution.energy.total == pytest.approx(
            B_PP / 2 * b.solution.energy.total, rel=1e-9)
    assert shown.energy.total == pytest.approx(B_PP / 2 * nd.energy.total, rel=1e-9)
    # radius-100 mm arc of 1 rad and its offsets 15 and 30 mm outwards
    assert [r["s1"] for r in crease_rows(shown)] == pytest.approx([100, 115, 130], rel=1e-9)

    h5 = write_result(mm, tmp_path / "p.h5")
    svg = tmp_path / "p.svg"
    out = CliRunner().invoke(app, ["export", str(h5), "--pattern", str(svg)])
    assert out.exit_code == 0, out.output
    root = ET.parse(svg).getroot()
    for k, length in enumerate((100, 115, 130)):
        d = root.find(f".//{{http://www.w3.org/2000/svg}}path[@id='crease-{k}']").get("d")
        pts = np.array([[float(v) for v in p.split(",")]
                        for p in d[2:].replace("Z", "").split(" L ")])
        assert np.linalg.norm(np.diff(pts, axis=0), axis=1).sum() == pytest.approx(
            length, rel=2e-3)  # a polyline through the arc
    out = CliRunner().invoke(app, ["info", str(h5)])
    assert out.exit_code == 0 and "creases (s in mm, tau in 1/mm)" in out.output
    assert "0..115" in out.output


def test_pattern_with_units_refuses_a_per_crease_K():
    with pytest.raises(SpecError, match="follows from the material") as info:
        spec_from_yaml(PLEAT_MM.replace("spacing: 1.5 cm", "spacing: 15, K: [1, 2, 3]"))
    assert info.value.key == "creases.K"
    with pytest.raises(SpecError, match="is a pressure") as info:
        spec_from_yaml(PLEAT_MM.replace("spacing: 1.5 cm", "spacing: 15 GPa"))
    assert info.value.key == "creases.spacing"
