"""Tests for spec loading, validation and overrides (foldopt.spec)."""

from __future__ import annotations

import math
import textwrap

import pytest
import yaml

from foldopt.spec import (
    BasisSpec,
    SolverSpec,
    Spec,
    SpecError,
    apply_overrides,
    load_spec,
    parse_overrides,
    parse_spec,
    spec_from_yaml,
)

FULL = textwrap.dedent(
    """\
    name: fig09-quarter-circle-natural
    crease:
      kappa_g: 1/(1 + s**2)
      s: [0, pi/2]
    sheet:
      width_left: 0.8 + 0.1*s
      width_right: 0.5
    material:
      K: 50
      gamma0: pi/2
    fold:
      mode: natural
      gamma: [pi/2, 0.1]
      tau: 0.2
    basis:
      degree: 4
      nodes: 32
    solver:
      margin: 0.01
      maxiter: 50
      ftol: 1.0e-10
      grid_points: 101
    """
)

MINIMAL = {
    "crease": {"kappa_g": 1, "s": [0, "pi/2"]},
    "sheet": {"width": 0.8},
    "material": {"K": 50, "gamma0": "pi/2"},
}


def minimal(**sections) -> dict:
    """MINIMAL with some sections updated (a value None deletes the key)."""
    data = {key: dict(value) for key, value in MINIMAL.items()}
    for section, values in sections.items():
        if not isinstance(values, dict):
            data[section] = values
            continue
        target = data.setdefault(section, {})
        for key, value in values.items():
            if value is None:
                target.pop(key, None)
            else:
                target[key] = value
    return data


def error_of(data: dict, **kwargs) -> SpecError:
    with pytest.raises(SpecError) as info:
        parse_spec(data, **kwargs)
    return info.value


# --------------------------------------------------------------------------- valid specs


def test_full_spec_is_resolved():
    spec = spec_from_yaml(FULL)
    assert spec.name == "fig09-quarter-circle-natural"
    assert spec.crease.kappa_g.text == "1/(1 + s**2)"
    assert (spec.crease.s0, spec.crease.s1) == (0.0, math.pi / 2)
    assert spec.sheet.width_left(1.0) == pytest.approx(0.9)
    assert spec.sheet.width_right.is_constant
    assert spec.material.K == 50.0
    assert spec.material.gamma0 == math.pi / 2
    assert spec.fold.mode == "natural"
    assert spec.fold.gamma == (math.pi / 2, 0.1, 0.0, 0.0, 0.0)
    assert spec.fold.tau == (0.2, 0.0, 0.0, 0.0, 0.0)
    assert spec.basis == BasisSpec(degree=4, nodes=32)
    assert spec.solver == SolverSpec(margin=0.01, maxiter=50, ftol=1e-10, grid_points=101)


def test_full_spec_round_trips_through_yaml():
    spec = spec_from_yaml(FULL)
    text = spec.to_yaml()
    again = spec_from_yaml(text)
    assert again == spec
    assert again.to_yaml() == text
    # the YAML is complete plain data
    data = yaml.safe_load(text)
    assert data == spec.to_dict()
    assert set(data) == {"name", "crease", "sheet", "material", "fold", "basis", "solver"}
    assert data["crease"]["kappa_g"] == "1/(1 + s**2)"


@pytest.mark.parametrize(
    "overrides",
    [
        [],
        ["sheet.width=0.3 + s/10"],
        ["crease.kappa_g=2", "fold.mode=fixed", "fold.gamma=[1, 0.5, 0.25]"],
        ["crease.kappa_g=1.0e-3", "material.K=0.5"],
    ],
)
def test_round_trip_with_overrides_and_numbers(overrides):
    spec = spec_from_yaml(FULL, overrides)
    assert spec_from_yaml(spec.to_yaml()) == spec


def test_defaults():
    spec = parse_spec(MINIMAL, default_name="quarter")
    assert spec.name == "quarter"
    assert spec.fold.mode == "natural"
    # basis.degree: auto is the default: degrees 4, 8, 16, 32 (foldopt.convergence)
    assert spec.basis == BasisSpec(degree=4, nodes=64, auto=True, max_degree=32)
    assert spec.solver == SolverSpec(margin=1e-3, maxiter=300, ftol=1e-12, grid_points=401,
                                     time_limit=600.0, tolerance=1e-3, angle_tolerance=1e-2)
    assert spec.fold.gamma == (math.pi / 2,) + (0.0,) * 32  # coefficients up to the cap
    assert spec.fold.tau == (0.0,) * 33
    assert spec.sheet.width_left == spec.sheet.width_right
    assert spec.to_dict()["sheet"] == {"width": 0.8}
    assert parse_spec(MINIMAL).name == "foldopt"


def test_default_name_is_file_stem(tmp_path):
    path = tmp_path / "my-spec.yaml"
    path.write_text(yaml.safe_dump(MINIMAL))
    assert load_spec(path).name == "my-spec"
    odd = tmp_path / "odd name!.yaml"
    odd.write_text(yaml.safe_dump(MINIMAL))
    assert load_spec(odd).name == "odd_name_"


def test_null_sections_and_values_mean_defaults():
    spec = parse_spec(minimal(fold=None, basis={"degree": None}))
    assert spec.fold.mode == "natural"
    assert spec.basis.auto and spec.basis.degree == 4


def test_specs_are_frozen():
    spec = parse_spec(MINIMAL)
    with pytest.raises(AttributeError):
        spec.name = "other"  # type: ignore[misc]
    assert isinstance(spec, Spec)


# --------------------------------------------------------------------------- coefficients


@pytest.mark.parametrize(
    ("gamma", "expected"),
    [
        (1.0, (1.0, 0, 0, 0)),
        ("pi/3", (math.pi / 3, 0, 0, 0)),
        ([1.0], (1.0, 0, 0, 0)),
        ([1, "0.5", 0.25], (1.0, 0.5, 0.25, 0)),
        ([1, 2, 3, 4], (1.0, 2.0, 3.0, 4.0)),
    ],
)
def test_coefficient_padding(gamma, expected):
    spec = parse_spec(minimal(basis={"degree": 3}, fold={"gamma": gamma, "tau": [0.1, 0.2]}))
    assert spec.fold.gamma == pytest.approx(expected)
    assert len(spec.fold.gamma) == 4
    assert spec.fold.tau == pytest.approx((0.1, 0.2, 0, 0))
    assert all(isinstance(c, float) for c in spec.fold.gamma + spec.fold.tau)


def test_too_many_coefficients():
    error = error_of(minimal(basis={"degree": 2}, fold={"tau": [0, 0, 0, 0]}))
    assert error.key == "fold.tau"
    assert "at most 3" in str(error)


def test_degree_zero():
    spec = parse_spec(minimal(basis={"degree": 0}, fold={"gamma": 2.0}))
    assert spec.fold.gamma == (2.0,)
    assert spec.fold.tau == (0.0,)


# --------------------------------------------------------------------------- validation


@pytest.mark.parametrize(
    ("data", "key", "fragment"),
    [
        (minimal(material={"gamma0": 3.5}), "material.gamma0", "must be in (0, pi), got 3.5"),
        (minimal(material={"gamma0": 0}), "material.gamma0", "must be in (0, pi)"),
        (minimal(material={"gamma0": "pi"}), "material.gamma0", "must be in (0, pi)"),
        (minimal(material={"K": -1}), "material.K", "must be >= 0"),
        (minimal(material={"K": None}), "material.K", "required"),
        (minimal(material={"gamma0": None}), "material.gamma0", "required"),
        (minimal(material={"K": [1, 2]}), "material.K", "must be a number"),
        (minimal(material={"K": True}), "material.K", "boolean"),
        (minimal(material={"K": float("inf")}), "material.K", "finite"),
        (minimal(material={"K": float("nan")}), "material.K", "finite"),
        (minimal(material={"K": "1/0"}), "material.K", "not finite"),
        (minimal(material={"K": "s"}), "material.K", "unknown name 's'"),
        (minimal(material=[1, 2]), "material", "must be a mapping"),
        (minimal(crease={"kappa_g": None}), "crease.kappa_g", "required"),
        (minimal(crease={"kappa_g": "x"}), "crease.kappa_g", "unknown name 'x' (allowed: s, pi"),
        (minimal(crease={"kappa_g": "s.__class__"}), "crease.kappa_g", "__class__"),
        (minimal(crease={"kappa_g": [1]}), "crease.kappa_g", "must be a number or an expression"),
        (minimal(crease={"kappa_g": "1/s"}), "crease.kappa_g", "not finite at s = 0"),
        (minimal(crease={"s": None}), "crease.s", "required"),
        (minimal(crease={"s": [1, 0]}), "crease.s", "greater than the start"),
        (minimal(crease={"s": [1, 1]}), "crease.s", "greater than the start"),
        (minimal(crease={"s": [0, 1, 2]}), "crease.s", "two numbers"),
        (minimal(crease={"s": 1}), "crease.s", "two numbers"),
        (minimal(crease={"s": [0, "t"]}), "crease.s", "unknown name 't'"),
        (minimal(crease={"s": [0, True]}), "crease.s", "boolean"),
        (minimal(sheet={"width": -0.5}), "sheet.width", "must be > 0, got -0.5"),
        (minimal(sheet={"width": 0}), "sheet.width", "must be > 0"),
        (minimal(sheet={"width": "1 - s"}), "sheet.width", "at s = 1.0053"),
        (minimal(sheet={"width": "log(s)"}), "sheet.width", "not finite at s = 0"),
        (minimal(sheet={"width": "y"}), "sheet.width", "unknown name 'y'"),
        (minimal(sheet={"width": None}), "sheet.width", "required"),
        (
            minimal(sheet={"width": None, "width_left": 1, "width_right": "s - 1"}),
            "sheet.width_right",
            "must be > 0",
        ),
        (minimal(sheet={"width": None, "width_left": 1}), "sheet.width_right", "required"),
        (minimal(sheet={"width": None, "width_right": 1}), "sheet.width_left", "required"),
        (minimal(sheet={"width_left": 0.5}), "sheet.width", "not both"),
        (minimal(sheet={"width_right": 0.5}), "sheet.width", "not both"),
        (minimal(fold={"mode": "natrual"}), "fold.mode", "did you mean 'natural'?"),
        (minimal(fold={"mode": 3}), "fold.mode", "must be one of natural, uniform, fixed"),
        (minimal(fold={"gamma": {"a": 1}}), "fold.gamma", "must be a number"),
        (minimal(fold={"gamma": []}), "fold.gamma", "non-empty"),
        (minimal(fold={"tau": [0, "s"]}), "fold.tau[1]", "unknown name 's'"),
        (minimal(fold={"tau": [0, False]}), "fold.tau[1]", "boolean"),
        (minimal(basis={"degree": -1}), "basis.degree", ">= 0"),
        (minimal(basis={"degree": 2.5}), "basis.degree", "integer"),
        (minimal(basis={"degree": True}), "basis.degree", "integer"),
        (minimal(basis={"nodes": 7}), "basis.nodes", ">= 8"),
        (minimal(basis={"degree": 10**6}), "basis.degree", "<= "),
        (minimal(solver={"margin": -1e-3}), "solver.margin", ">= 0"),
        (minimal(solver={"maxiter": 0}), "solver.maxiter", ">= 1"),
        (minimal(solver={"maxiter": "300"}), "solver.maxiter", "integer"),
        (minimal(solver={"ftol": 0}), "solver.ftol", "> 0"),
        (minimal(solver={"grid_points": 2}), "solver.grid_points", ">= 3"),
        (minimal(name="has space"), "name", "letters, digits"),
        (minimal(name="../escape"), "name", "letters, digits"),
        (minimal(name=".hidden"), "name", "letters, digits"),
        (minimal(name=12), "name", "must be a string"),
        (minimal(name=""), "name", "letters, digits"),
    ],
)
def test_validation_rule(data, key, fragment):
    error = error_of(data)
    assert error.key == key
    assert str(error).startswith(f"{key}: ")
    assert fragment in str(error)
    assert isinstance(error, ValueError)


def test_gamma0_message_exactly():
    assert str(error_of(minimal(material={"gamma0": 3.5}))) == (
        "material.gamma0: must be in (0, pi), got 3.5"
    )


def test_kappa_g_unknown_name_message():
    message = str(error_of(minimal(crease={"kappa_g": "x"})))
    assert message.startswith("crease.kappa_g: unknown name 'x' (allowed: s, pi, e, sin, ")


def test_missing_required_sections():
    assert error_of({"sheet": {"width": 1}, "material": {"K": 1, "gamma0": 1}}).key == (
        "crease.kappa_g"
    )
    assert error_of(minimal(sheet=None)).key == "sheet.width"
    assert error_of(minimal(material=None)).key == "material.K"


def test_spec_not_a_mapping():
    for data in ([1, 2], "text", None, 3):
        error = error_of(data)  # type: ignore[arg-type]
        assert error.key == ""
        assert "mapping" in str(error)


def test_constant_expressions_allowed_in_numbers():
    spec = parse_spec(minimal(material={"K": "2*pi", "gamma0": "acos(0)"}, crease={"s": ["-1", 1]}))
    assert spec.material.K == pytest.approx(2 * math.pi)
    assert spec.material.gamma0 == pytest.approx(math.pi / 2)
    assert spec.crease.s0 == -1.0


# --------------------------------------------------------------------------- unknown keys


@pytest.mark.parametrize(
    ("data", "message"),
    [
        (
            minimal(sheet={"widht": 1, "width": None}),
            "sheet.widht: unknown key; did you mean 'width'?",
        ),
        (minimal(material={"k": 1}), "material.k: unknown key; did you mean 'K'?"),
        (minimal(crease={"kapa_g": 1}), "crease.kapa_g: unknown key; did you mean 'kappa_g'?"),
        (minimal(solver={"max_iter": 3}), "solver.max_iter: unknown key; did you mean 'maxiter'?"),
        (minimal(basis={"zzz": 3}), "basis.zzz: unknown key; expected one of: degree, nodes"),
        ({**MINIMAL, "materials": {}}, "materials: unknown key; did you mean 'material'?"),
        ({**MINIMAL, 1: 2}, "1: unknown key; expected one of: name, crease"),
    ],
)
def test_unknown_keys_suggest(data, message):
    assert str(error_of(data)).startswith(message)


# --------------------------------------------------------------------------- overrides


def test_parse_overrides_values_are_yaml():
    assert parse_overrides(
        ["material.K=10", "crease.s=[0, pi/2]", "crease.kappa_g=1/(1+s)", "fold.mode = uniform"]
    ) == [
        ("material.K", 10),
        ("crease.s", [0, "pi/2"]),
        ("crease.kappa_g", "1/(1+s)"),
        ("fold.mode", "uniform"),
    ]
    assert parse_overrides(["name=a=b"]) == [("name", "a=b")]
    assert isinstance(parse_overrides(["material.K=10"])[0][1], int)


@pytest.mark.parametrize("item", ["material.K", "=3", "material.K=", "a..b=1", "crease.s=[0, 1"])
def test_malformed_overrides(item):
    with pytest.raises(SpecError):
        parse_overrides([item])


def test_apply_overrides_does_not_modify_input():
    data = minimal()
    result = apply_overrides(data, [("material.K", 10), ("basis.degree", 3)])
    assert result["material"]["K"] == 10
    assert result["basis"] == {"degree": 3}
    assert data == minimal()


def test_overrides_int_list_and_expression():
    spec = spec_from_yaml(
        FULL,
        ["material.K=10", "crease.s=[0, pi]", "crease.kappa_g=cos(s)", "fold.mode=uniform"],
    )
    assert spec.material.K == 10.0
    assert spec.crease.s1 == math.pi
    assert spec.crease.kappa_g.text == "cos(s)"
    assert spec.fold.mode == "uniform"
    # the resolved YAML carries the overrides
    assert "cos(s)" in spec.to_yaml()


@pytest.mark.parametrize(
    ("item", "key", "fragment"),
    [
        ("material.k=10", "material.k", "did you mean 'K'?"),
        ("materail.K=10", "materail", "did you mean 'material'?"),
        ("sheet.widht=1", "sheet.widht", "did you mean 'width'?"),
        ("material.K.x=1", "material.K.x", "not a section"),
        ("name.x=1", "name.x", "not a section"),
    ],
)
def test_override_unknown_path(item, key, fragment):
    with pytest.raises(SpecError) as info:
        spec_from_yaml(FULL, [item])
    assert info.value.key == key
    assert fragment in str(info.value)


def test_override_invalid_value_is_validated():
    with pytest.raises(SpecError) as info:
        spec_from_yaml(FULL, ["material.gamma0=4"])
    assert info.value.key == "material.gamma0"


@pytest.mark.parametrize(
    ("items", "blamed", "key"),
    [
        (["material.K=3", "materail.K=10"], "materail.K=10", "materail"),  # unknown path
        (["material.gamma0=4"], "material.gamma0=4", "material.gamma0"),  # invalid value
        (["material.gamma0=1", "material.gamma0=4"], "material.gamma0=4", "material.gamma0"),
        (["material.K=abc"], "material.K=abc", "material.K"),  # not a number
        (["material.K"], "material.K", ""),  # malformed
        (["material.K=[1"], "material.K=[1", "material.K"),  # not YAML
        (["sheet.width=-1"], "sheet.width=-1", "sheet.width"),
        (["material={K: 1}"], "material={K: 1}", "material.gamma0"),  # a whole section
        (["fold.tau=[0, x]"], "fold.tau=[0, x]", "fold.tau[1]"),  # an item of a list
    ],
)
def test_override_problems_name_the_override(items, blamed, key):
    with pytest.raises(SpecError) as info:
        spec_from_yaml(FULL, items)
    error = info.value
    assert (error.override, error.key) == (blamed, key)
    assert str(error).startswith(f"override {blamed!r}: ")
    assert error.where("fold.yaml").startswith(f"--set {blamed}: ")


@pytest.mark.parametrize("text", [FULL.replace("K: 50", "K: -1"), "crease: [1]\n"])
def test_spec_problems_are_not_blamed_on_overrides(text):
    with pytest.raises(SpecError) as info:  # the spec's own error, an override elsewhere
        spec_from_yaml(text, ["basis.degree=3"])
    assert info.value.override is None
    assert info.value.where("fold.yaml").startswith("fold.yaml: ")
    assert not str(info.value).startswith("override")


def test_override_creates_sections_and_replaces_whole_sections():
    data = apply_overrides({}, parse_overrides(["solver.maxiter=5", "crease={kappa_g: 1}"]))
    assert data == {"solver": {"maxiter": 5}, "crease": {"kappa_g": 1}}


def test_override_width_replaces_sides_and_side_splits_width():
    spec = spec_from_yaml(FULL, ["sheet.width=0.25"])
    assert spec.sheet.width_left.text == spec.sheet.width_right.text == "0.25"
    spec = parse_spec(apply_overrides(MINIMAL, [("sheet.width_left", 0.3)]))
    assert spec.sheet.width_left.text == "0.3"
    assert spec.sheet.width_right.text == "0.8"


def test_apply_overrides_accepts_strings():
    assert apply_overrides(MINIMAL, ["material.K=3"])["material"]["K"] == 3


# --------------------------------------------------------------------------- files


def test_load_spec_with_overrides(tmp_path):
    path = tmp_path / "fold.yaml"
    path.write_text(FULL)
    spec = load_spec(path, ["material.K=10"])
    assert spec.material.K == 10.0
    assert spec.name == "fig09-quarter-circle-natural"


def test_missing_file(tmp_path):
    path = tmp_path / "absent.yaml"
    with pytest.raises(SpecError) as info:
        load_spec(path)
    assert info.value.key == ""
    assert str(path) in str(info.value)


def test_yaml_syntax_error_names_line(tmp_path):
    path = tmp_path / "broken.yaml"
    path.write_text("crease:\n  kappa_g: 1\n  s: [0, 1\nsheet: {width: 1}\n")
    with pytest.raises(SpecError) as info:
        load_spec(path)
    assert "line 4" in str(info.value)
    assert str(path) in str(info.value)


@pytest.mark.parametrize("text", ["", "- 1\n- 2\n", "just text\n"])
def test_yaml_not_a_mapping(tmp_path, text):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(SpecError, match="mapping"):
        load_spec(path)


def test_duplicate_keys_refused():
    with pytest.raises(SpecError, match="duplicate key 'K'"):
        spec_from_yaml(FULL.replace("K: 50", "K: 50\n  K: 60"))


def test_override_values_are_yaml_1_2_numbers():
    """'1:30' must not become the YAML 1.1 base-60 integer 90; '1e-3' is a float."""
    from foldopt.spec import parse_overrides

    assert parse_overrides(["material.K=1:30"]) == [("material.K", "1:30")]
    assert parse_overrides(["solver.margin=1e-3"]) == [("solver.margin", 0.001)]


@pytest.mark.parametrize(("item", "key"), [("sheet.width=0.8 mm", "sheet.width"),
                                           ("crease.kappa_g=0.01 1/mm", "crease.kappa_g"),
                                           ("crease.s=[0, 10 mm]", "crease.s")])
def test_a_unit_in_a_spec_without_units_says_so(item, key):
    """``0.8 mm`` where the spec has no ``units:``: refused, saying why (it read as an
    expression's syntax error at column 5)."""
    with pytest.raises(SpecError) as info:
        spec_from_yaml(FULL, [item])
    assert info.value.key == key and "has a unit, but this spec has no units:" in str(
        info.value)
    with pytest.raises(SpecError, match="invalid syntax"):  # not a quantity: as before
        spec_from_yaml(FULL, ["sheet.width=0.8 s +"])
    with pytest.raises(SpecError, match="has a unit that is not a length"):  # not a length
        spec_from_yaml(FULL, ["sheet.width=2 GPa"])
    with pytest.raises(SpecError) as plain:  # no unit: the number's own error, keyed once
        spec_from_yaml(FULL, ["crease.s=[0, pi/2 +]"])
    assert str(plain.value).count("crease.s:") == 1 and "invalid syntax" in str(plain.value)


@pytest.mark.parametrize(("item", "key"), [("material.K=2 N", "material.K"),
                                           ("material.K=2 mm", "material.K"),
                                           ("fold.tau=[0, 0.01 1/mm]", "fold.tau[1]")])
def test_a_unit_on_a_number_of_a_spec_without_units_says_so(item, key):
    """``material.K`` and ``fold.tau`` with a unit in a spec without ``units:``: refused
    saying so (they read as a syntax error at column 3)."""
    with pytest.raises(SpecError) as info:
        spec_from_yaml(FULL, [item])
    assert info.value.key == key and "invalid syntax" not in str(info.value)
    assert "has a unit" in str(info.value) and "docs/units.md" in str(info.value)
    if key == "material.K":  # whatever its unit: K has none (not "add units: {length}")
        assert "K is a number" in str(info.value) and "length" not in str(info.value)


def test_torsion_with_a_unit_in_a_spec_with_units():
    """With ``units: {length: mm}``, a ``fold.tau`` coefficient is per millimetre: ``0.01``,
    ``0.01 1/mm`` and ``10 1/m`` are the same start; a length is refused."""
    from pathlib import Path

    text = (Path(__file__).parents[1] / "configs" / "polypropylene_quarter_circle.yaml"
            ).read_text()
    taus = [spec_from_yaml(text, [f"fold.tau=[0, {value}]"]).fold.tau
            for value in ("0.01", "0.01 1/mm", "10 1/m")]
    assert taus[0][1] != 0 and taus[1] == pytest.approx(taus[0], rel=1e-14)
    assert taus[2] == pytest.approx(taus[0], rel=1e-14)
    with pytest.raises(SpecError, match=r"fold.tau\[1\]: '1 mm' is a length, expected an "
                                        r"inverse length"):
        spec_from_yaml(text, ["fold.tau=[0, 1 mm]"])


def test_a_problem_is_blamed_on_the_override_of_its_key_only():
    from foldopt.spec import _same_entry

    assert _same_entry("fold.tau[1]", "fold.tau") and _same_entry("crease.curve.file",
                                                                   "crease.curve")
    assert _same_entry("material.K", "material") and _same_entry("material.K", "material.K")
    assert not _same_entry("sheet.width_left", "sheet.width")  # another key, same prefix
    assert not _same_entry("material.K", "material.Kx") and not _same_entry("", "material")
