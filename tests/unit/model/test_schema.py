"""Schema, loading and overrides of the YAML model file."""

from __future__ import annotations

import copy
import textwrap
from pathlib import Path
from typing import Any

import pytest
import yaml
from hypothesis import given
from hypothesis import strategies as st
from pydantic import ValidationError

from bemdem.errors import BemdemError, ModelError
from bemdem.model import load
from bemdem.model.load import apply_overrides, load_model, load_yaml, validate_model
from bemdem.model.schema import (
    BemSubdomain,
    CircleCurve,
    Condition,
    KirschReference,
    LameReference,
    Model,
    PolygonCurve,
)

VALID_YAML = """\
# A square plate with a circular hole
name: plate-1
plane: strain
thickness: 1
materials:
  rock: {E: 10e9, nu: 0.25, density: 2700}
  soft: {E: 1e9, nu: 0.3}
insitu_stress: {sxx: -10e6, syy: -5e6}
subdomains:
  s:
    type: bem
    region: finite
    material: rock
    boundary:
      - polygon: [[0, 0], [4, 0], [4, 4], [0, 4]]
        names: [bottom, right, top, left]
        element: linear
        size: 0.5
      - circle: {center: [2, 2], radius: 0.5}
        name: hole
    conditions:
      - {on: bottom, displacement: [null, 0]}
      - {on: left, displacement: [0, null]}
      - {on: top, traction: [0, -1e6]}
      - {on: right, pressure: 2e6}
      - {on: hole, traction: [0, 0]}
  far:
    type: bem
    region: infinite
    material: soft
    boundary:
      polygon: [[0, 0], [4, 0], [4, 4], [0, 4]]
      name: hole
interfaces:
  - {between: [s, far], on: hole}
output:
  probes:
    - {name: line, points: [[1, 1], [3, 3]]}
  vtk: false
reference: {kind: kirsch, radius: 0.5, center: [2, 2]}
"""


@pytest.fixture
def raw() -> dict[str, Any]:
    return load_yaml(VALID_YAML)


def minimal() -> dict[str, Any]:
    return {
        "name": "m",
        "materials": {"rock": {"E": 1e9, "nu": 0.25}},
        "subdomains": {
            "s": {
                "type": "bem",
                "material": "rock",
                "boundary": [{"polygon": [[0, 0], [1, 0], [1, 1], [0, 1]]}],
            }
        },
    }


def problems(data: dict[str, Any]) -> str:
    with pytest.raises(ModelError) as info:
        validate_model(data)
    return str(info.value)


def write(tmp_path: Path, text: str, name: str = "model.yaml") -> Path:
    path = tmp_path / name
    path.write_text(textwrap.dedent(text), encoding="utf-8")
    return path


# --------------------------------------------------------------------------- valid models


def test_valid_model_fields(raw):
    m = validate_model(raw)
    assert m.name == "plate-1"
    assert m.plane == "strain"
    assert m.thickness == 1.0
    assert m.materials["rock"].E == 10e9
    assert m.materials["soft"].density is None
    assert (m.insitu_stress.sxx, m.insitu_stress.syy, m.insitu_stress.sxy) == (-10e6, -5e6, 0.0)
    s = m.subdomains["s"]
    assert isinstance(s, BemSubdomain)
    poly, circle = s.boundary
    assert isinstance(poly, PolygonCurve) and isinstance(circle, CircleCurve)
    assert poly.polygon[1] == (4.0, 0.0)
    assert poly.element == "linear" and poly.size == 0.5
    assert circle.circle.center == (2.0, 2.0) and circle.circle.radius == 0.5
    assert circle.element == "quadratic" and circle.size is None
    assert [c.kind for c in s.conditions] == [
        "displacement",
        "displacement",
        "traction",
        "pressure",
        "traction",
    ]
    assert s.conditions[0].displacement == (None, 0.0)
    assert s.edge_names() == {"bottom", "right", "top", "left", "hole"}
    assert m.subdomains["far"].region == "infinite"
    assert m.interfaces[0].between == ("s", "far")
    assert m.output.vtk is False and m.output.figures is True
    assert m.output.probes[0].points == [(1.0, 1.0), (3.0, 3.0)]
    assert isinstance(m.reference, KirschReference)
    assert m.reference.center == (2.0, 2.0)


def test_round_trip(raw):
    m = validate_model(raw)
    for mode in ("python", "json"):
        again = Model.model_validate(m.model_dump(mode=mode))
        assert again == m
    assert Model.model_validate(m.model_dump(exclude_defaults=True)) == m
    assert Model.model_validate(yaml.safe_load(yaml.safe_dump(m.model_dump(mode="json")))) == m
    assert Model.model_validate_json(m.model_dump_json()) == m


def test_defaults():
    m = validate_model(minimal())
    assert m.plane == "strain" and m.thickness == 1.0
    assert m.insitu_stress.sxx == m.insitu_stress.syy == m.insitu_stress.sxy == 0.0
    assert m.interfaces == [] and m.reference is None
    assert m.output.probes == [] and m.output.vtk and m.output.figures
    s = m.subdomains["s"]
    assert s.region == "finite" and s.conditions == []
    curve = s.boundary[0]
    assert curve.element == "quadratic" and curve.size is None
    assert curve.edge_names() == ["boundary"] * 4


def test_single_mapping_boundary_is_wrapped():
    data = minimal()
    data["subdomains"]["s"]["boundary"] = {"circle": {"center": [0, 0], "radius": 2}}
    s = validate_model(data).subdomains["s"]
    assert len(s.boundary) == 1 and isinstance(s.boundary[0], CircleCurve)
    assert s.boundary[0].name == "circle"
    assert s.edge_names() == {"circle"}


def test_edge_names_name_and_names():
    curve = PolygonCurve(polygon=[(0, 0), (1, 0), (0, 1)], name="wall")
    assert curve.edge_names() == ["wall", "wall", "wall"]
    curve = PolygonCurve(polygon=[(0, 0), (1, 0), (0, 1)], names=["a", "b", "c"])
    assert curve.edge_names() == ["a", "b", "c"]


def test_ints_and_numeric_strings_are_floats():
    data = minimal()
    data["materials"]["rock"]["E"] = "2e9"
    m = validate_model(data)
    assert m.materials["rock"].E == 2e9 and isinstance(m.materials["rock"].E, float)
    assert isinstance(m.subdomains["s"].boundary[0].polygon[1][0], float)


def test_yaml_on_key_and_exponent_floats(tmp_path):
    # PyYAML (YAML 1.1) reads `on` as True and `1e9` as a string; the loader does not.
    path = write(
        tmp_path,
        """\
        name: m
        materials: {rock: {E: 1e9, nu: 0.2}}
        subdomains:
          s:
            type: bem
            material: rock
            boundary: {polygon: [[0, 0], [1, 0], [0, 1]], name: edge}
            conditions: [{on: edge, pressure: 1e6}]
        """,
    )
    m = load_model(path)
    assert m.subdomains["s"].conditions[0].on == "edge"
    assert m.subdomains["s"].conditions[0].pressure == 1e6
    # The schema also copes with data read by plain yaml.safe_load.
    m2 = Model.model_validate(yaml.safe_load(path.read_text()))
    assert m2 == m


def test_lame_reference():
    data = minimal()
    data["reference"] = {"kind": "lame", "inner": 1, "outer": 3, "p_inner": 5e6}
    ref = validate_model(data).reference
    assert isinstance(ref, LameReference)
    assert (ref.inner, ref.outer, ref.p_inner, ref.p_outer, ref.center) == (
        1.0,
        3.0,
        5e6,
        0.0,
        (0.0, 0.0),
    )


def test_displacement_with_traction_on_same_edge_allowed():
    data = minimal()
    data["subdomains"]["s"]["boundary"][0]["name"] = "e"
    data["subdomains"]["s"]["conditions"] = [
        {"on": "e", "displacement": [0, None]},
        {"on": "e", "traction": [0, 1]},
    ]
    assert len(validate_model(data).subdomains["s"].conditions) == 2


# --------------------------------------------------------------------------- rejections


@pytest.mark.parametrize(
    ("edit", "expected"),
    [
        (lambda d: d.pop("name"), "name: required key missing"),
        (lambda d: d.update(name=""), "name: must not be empty"),
        (lambda d: d.update(name="a b"), "name: only letters"),
        (lambda d: d.update(name="a/b"), "(got 'a/b')"),
        (lambda d: d.update(name=".."), "name: must not be only dots"),
        (lambda d: d.update(plane="plain"), "plane: must be 'strain' or 'stress' (got 'plain')"),
        (lambda d: d.update(thickness=0), "thickness: must be greater than 0 (got 0)"),
        (lambda d: d.update(materials={}), "materials: needs at least 1 item"),
        (lambda d: d["materials"]["rock"].update(E=-1), "materials.rock.E: must be greater than 0"),
        (lambda d: d["materials"]["rock"].update(E=True), "materials.rock.E: expected a number"),
        (lambda d: d["materials"]["rock"].update(E="x"), "materials.rock.E: must be a number"),
        (lambda d: d["materials"]["rock"].update(E=float("inf")), "materials.rock.E: must be"),
        (lambda d: d["materials"]["rock"].pop("nu"), "materials.rock.nu: required key missing"),
        (
            lambda d: d["materials"]["rock"].update(density=0),
            "materials.rock.density: must be greater than 0",
        ),
        (
            lambda d: d["materials"]["rock"].update(colour="red"),
            "materials.rock.colour: unknown key (allowed: E, nu, density, strength)",
        ),
        (lambda d: d.update(colour=1), "colour: unknown key"),
        (lambda d: d.update(insitu_stress={"szz": 1}), "insitu_stress.szz: unknown key"),
        (lambda d: d.update(subdomains={}), "subdomains: needs at least 1 item"),
        (lambda d: d["subdomains"]["s"].pop("type"), "subdomains.s: required key 'type' missing"),
        (
            lambda d: d["subdomains"]["s"].update(type="fem"),
            "subdomains.s: unknown type 'fem'",
        ),
        (
            lambda d: d["subdomains"]["s"].update(foo=1),
            "subdomains.s.foo: unknown key (allowed: type, region, material, boundary, conditions)",
        ),
        (
            lambda d: d["subdomains"]["s"].update(region="half"),
            "subdomains.s.region: must be 'finite' or 'infinite'",
        ),
        (
            lambda d: d["subdomains"]["s"].update(material="clay"),
            "subdomains.s.material: no material named 'clay'; materials: 'rock' (got 'clay')",
        ),
        (
            lambda d: d["subdomains"]["s"].update(boundary=[]),
            "subdomains.s.boundary: needs at least 1 item",
        ),
        (
            lambda d: d["subdomains"]["s"]["boundary"][0].update(size=-0.1),
            "subdomains.s.boundary.0.size: must be greater than 0 (got -0.1)",
        ),
        (
            lambda d: d["subdomains"]["s"]["boundary"][0].update(element="cubic"),
            "subdomains.s.boundary.0.element: must be 'quadratic' or 'linear'",
        ),
        (
            lambda d: d["subdomains"]["s"]["boundary"][0].update(radius=1),
            "subdomains.s.boundary.0.radius: unknown key",
        ),
        (
            lambda d: d["subdomains"]["s"]["boundary"][0].update(polygon=[[0, 0], [1, 0]]),
            "subdomains.s.boundary.0.polygon: needs at least 3 items (has 2)",
        ),
        (
            lambda d: d["subdomains"]["s"]["boundary"][0]["polygon"].__setitem__(1, [1, 0, 0]),
            "subdomains.s.boundary.0.polygon.1: needs at most 2 items",
        ),
        (
            lambda d: d["subdomains"]["s"]["boundary"][0]["polygon"].__setitem__(2, ["a", 0]),
            "subdomains.s.boundary.0.polygon.2.0: must be a number (got 'a')",
        ),
        (
            lambda d: d["subdomains"]["s"]["boundary"][0]["polygon"].append([0, 0]),
            "subdomains.s.boundary.0.polygon.4: the last vertex repeats the first",
        ),
        (
            lambda d: d["subdomains"]["s"]["boundary"][0]["polygon"].insert(1, [0, 0]),
            "subdomains.s.boundary.0.polygon.1: vertex 1 repeats vertex 0",
        ),
        (
            lambda d: d["subdomains"]["s"]["boundary"][0].update(names=["a", "b"]),
            "subdomains.s.boundary.0.names: needs one name per edge: the polygon has 4 edges",
        ),
        (
            lambda d: d["subdomains"]["s"]["boundary"][0].update(names=list("abcd"), name="x"),
            "subdomains.s.boundary.0.names: give either `names`",
        ),
        (
            lambda d: d["subdomains"]["s"]["boundary"].append({"square": 1}),
            "subdomains.s.boundary.1: a boundary curve needs exactly one of the keys",
        ),
        (
            lambda d: d["subdomains"]["s"]["boundary"].append(
                {"polygon": [[0, 0], [1, 0], [0, 1]], "circle": {"center": [0, 0], "radius": 1}}
            ),
            "subdomains.s.boundary.1: a boundary curve needs exactly one of the keys",
        ),
        (
            lambda d: d["subdomains"]["s"]["boundary"].append({"circle": {"center": [0, 0]}}),
            "subdomains.s.boundary.1.circle.radius: required key missing",
        ),
        (
            lambda d: d["subdomains"]["s"]["boundary"].append(
                {"circle": {"center": [0, 0], "radius": 0}}
            ),
            "subdomains.s.boundary.1.circle.radius: must be greater than 0 (got 0)",
        ),
        (
            lambda d: d["subdomains"]["s"]["boundary"].append(
                {"circle": {"center": [0, 0], "radius": 1}, "names": ["a"]}
            ),
            "subdomains.s.boundary.1.names: unknown key (allowed: circle, name, element, size)",
        ),
        (
            lambda d: d["subdomains"]["s"].update(conditions=[{"on": "boundary"}]),
            "subdomains.s.conditions.0: needs exactly one of `traction`, `displacement`, "
            "`pressure`",
        ),
        (
            lambda d: d["subdomains"]["s"].update(
                conditions=[{"on": "boundary", "traction": [0, 0], "pressure": 1}]
            ),
            "subdomains.s.conditions.0.pressure: give exactly one of",
        ),
        (
            lambda d: d["subdomains"]["s"].update(
                conditions=[{"on": "boundary", "displacement": [None, None]}]
            ),
            "subdomains.s.conditions.0.displacement: both components are null",
        ),
        (
            lambda d: d["subdomains"]["s"].update(conditions=[{"on": "boundary", "traction": [0]}]),
            "subdomains.s.conditions.0.traction: needs 2 items (has 1) (got [0])",
        ),
        (
            lambda d: d["subdomains"]["s"].update(
                conditions=[{"on": "boundary", "pressure": 1, "shear": 2}]
            ),
            "subdomains.s.conditions.0.shear: unknown key "
            "(allowed: on, traction, displacement, pressure)",
        ),
        (
            lambda d: d["subdomains"]["s"].update(conditions=[{"on": "top", "pressure": 1}]),
            "subdomains.s.conditions.0.on: no edge named 'top' in this subdomain; "
            "edge names: 'boundary' (got 'top')",
        ),
        (
            lambda d: d["subdomains"]["s"].update(
                conditions=[
                    {"on": "boundary", "displacement": [0, None]},
                    {"on": "boundary", "displacement": [None, 0]},
                ]
            ),
            "subdomains.s.conditions.1.on: edge name 'boundary' already has a displacement "
            "condition (conditions.0)",
        ),
        (
            lambda d: d["subdomains"]["s"].update(
                conditions=[
                    {"on": "boundary", "traction": [0, 1]},
                    {"on": "boundary", "pressure": 1},
                ]
            ),
            "subdomains.s.conditions.1.on: edge name 'boundary' already has a traction or "
            "pressure condition (conditions.0)",
        ),
        (
            lambda d: d.update(interfaces=[{"between": ["s", "t"], "on": "boundary"}]),
            "interfaces.0.between: no subdomain named 't'; subdomains: 's'",
        ),
        (
            lambda d: d.update(interfaces=[{"between": ["s", "s"], "on": "boundary"}]),
            "interfaces.0.between: an interface joins two different subdomains (got ['s', 's'])",
        ),
        (
            lambda d: d.update(interfaces=[{"between": ["s"], "on": "boundary"}]),
            "interfaces.0.between: needs 2 items (has 1)",
        ),
        (
            lambda d: d.update(interfaces=[{"between": ["s", "t"]}]),
            "interfaces.0.on: required key missing",
        ),
        (
            lambda d: d.update(output={"probes": [{"name": "p", "points": []}]}),
            "output.probes.0.points: needs at least 1 item (has 0)",
        ),
        (
            lambda d: d.update(
                output={
                    "probes": [{"name": "p", "points": [[0, 0]]}, {"name": "p", "points": [[1, 0]]}]
                }
            ),
            "output.probes.1.name: duplicate probe name (also probes.0) (got 'p')",
        ),
        (lambda d: d.update(output={"vtk": "maybe"}), "output.vtk: must be true or false"),
        (lambda d: d.update(output={"png": True}), "output.png: unknown key"),
        (
            lambda d: d.update(reference={"kind": "kirsch"}),
            "reference.radius: required key missing",
        ),
        (
            lambda d: d.update(reference={"kind": "kirsch", "radius": 1, "inner": 1}),
            "reference.inner: unknown key (allowed: kind, center, radius)",
        ),
        (
            lambda d: d.update(reference={"kind": "lame", "inner": 2, "outer": 1}),
            "reference.outer: must be greater than inner (2) (got 1.0)",
        ),
        (lambda d: d.update(reference={"kind": "lame", "inner": 2}), "reference.outer: required"),
        (lambda d: d.update(reference={"kind": "mindlin"}), "reference: unknown kind 'mindlin'"),
        (lambda d: d.update(reference={"radius": 1}), "reference: required key 'kind' missing"),
    ],
)
def test_rejections_name_the_key(edit, expected):
    data = minimal()
    edit(data)
    message = problems(data)
    assert expected in message


def test_interface_edge_must_exist_in_both():
    data = minimal()
    data["subdomains"]["t"] = copy.deepcopy(data["subdomains"]["s"])
    data["subdomains"]["t"]["boundary"][0]["name"] = "other"
    data["interfaces"] = [{"between": ["s", "t"], "on": "boundary"}]
    message = problems(data)
    assert "interfaces.0.on: subdomain 't' has no edge named 'boundary'" in message
    data["interfaces"] = [{"between": ["s", "t"], "on": "other"}]
    assert "interfaces.0.on: subdomain 's' has no edge named 'other'" in problems(data)


@pytest.mark.parametrize(
    ("plane", "nu", "ok"),
    [
        ("strain", 0.49, True),
        ("strain", 0.5, False),
        ("strain", -0.99, True),
        ("strain", -1.0, False),
        ("stress", 0.5, True),
        ("stress", 0.51, False),
        ("stress", -1.0, False),
        ("stress", -0.5, True),
    ],
)
def test_nu_limits_depend_on_plane(plane, nu, ok):
    data = minimal()
    data["plane"] = plane
    data["materials"]["rock"]["nu"] = nu
    if ok:
        assert validate_model(data).materials["rock"].nu == nu
    else:
        message = problems(data)
        assert "materials.rock.nu: Poisson's ratio must satisfy" in message
        assert f"in plane {plane}" in message
        assert f"(got {nu})" in message


def test_every_problem_on_its_own_line():
    data = minimal()
    data["materials"]["rock"]["E"] = 0
    data["subdomains"]["s"]["foo"] = 1
    data["subdomains"]["s"]["boundary"][0]["size"] = 0
    message = problems(data)
    lines = message.splitlines()
    assert lines[0] == "model: 3 problems:"
    assert sorted(lines[1:]) == sorted(
        [
            "materials.rock.E: must be greater than 0 (got 0)",
            "subdomains.s.foo: unknown key (allowed: type, region, material, boundary, "
            "conditions) (got 1)",
            "subdomains.s.boundary.0.size: must be greater than 0 (got 0)",
        ]
    )
    # No pydantic union-tag segments in the paths.
    assert ".bem." not in message and ".polygon." not in message


def test_tag_segments_dropped_for_circle_and_reference():
    data = minimal()
    data["subdomains"]["s"]["boundary"] = {"circle": {"center": [0, "x"], "radius": 1}}
    data["reference"] = {"kind": "kirsch", "radius": -1}
    message = problems(data)
    assert "subdomains.s.boundary.0.circle.center.1: must be a number (got 'x')" in message
    assert "reference.radius: must be greater than 0 (got -1)" in message
    assert ".kirsch." not in message


def test_cross_checks_located_in_raw_validation_error():
    # Used without load.py, the cross-field checks still carry their location.
    data = minimal()
    data["materials"]["rock"]["nu"] = 0.5
    with pytest.raises(ValidationError) as info:
        Model.model_validate(data)
    (err,) = info.value.errors()
    assert err["loc"] == ("materials", "rock", "nu")
    assert err["input"] == 0.5


def test_condition_needs_one_kind_directly():
    with pytest.raises(ValidationError):
        Condition(on="x")
    assert Condition(on="x", pressure=1).kind == "pressure"


def test_model_error_is_bemdem_error():
    assert issubclass(ModelError, BemdemError)


# --------------------------------------------------------------------------- loading


def test_load_file_and_unknown_source(tmp_path, monkeypatch):
    monkeypatch.setattr(load, "EXAMPLES_DIR", tmp_path / "examples")
    path = write(tmp_path, VALID_YAML)
    assert load_model(path).name == "plate-1"
    assert load_model(str(path)).name == "plate-1"
    with pytest.raises(ModelError, match="no file or built-in example named 'nothing'"):
        load_model("nothing")


def test_load_builtin_and_default(tmp_path, monkeypatch):
    examples = tmp_path / "examples"
    examples.mkdir()
    (examples / "kirsch.yaml").write_text(VALID_YAML.replace("plate-1", "kirsch"))
    (examples / "other.yaml").write_text(VALID_YAML.replace("plate-1", "other"))
    monkeypatch.setattr(load, "EXAMPLES_DIR", examples)
    monkeypatch.setattr(load, "DEFAULT_EXAMPLE", "kirsch")
    monkeypatch.chdir(tmp_path)
    assert load_model(None).name == "kirsch"
    assert load_model("other").name == "other"
    assert load_model("other", ["name=renamed"]).name == "renamed"
    with pytest.raises(ModelError, match="built-ins: kirsch, other"):
        load_model("missing")
    assert load.list_examples() == [
        ("kirsch", "A square plate with a circular hole"),
        ("other", "A square plate with a circular hole"),
    ]
    assert load.example_text("other").startswith("# A square plate")
    with pytest.raises(ModelError, match="no built-in example named 'x'; built-ins: kirsch, other"):
        load.example_text("x")


def test_list_examples_falls_back_to_description_or_name(tmp_path, monkeypatch):
    monkeypatch.setattr(load, "EXAMPLES_DIR", tmp_path)
    (tmp_path / "a.yaml").write_text("name: alpha\ndescription: the first\n")
    (tmp_path / "b.yaml").write_text("name: beta\n")
    (tmp_path / "c.yaml").write_text("name: [unclosed\n")
    (tmp_path / "notes.txt").write_text("# not an example\n")
    assert load.list_examples() == [("a", "the first"), ("b", "beta"), ("c", "")]


def test_examples_dir_missing(tmp_path, monkeypatch):
    monkeypatch.setattr(load, "EXAMPLES_DIR", tmp_path / "nope")
    assert load.list_examples() == []
    with pytest.raises(ModelError, match=r"built-ins: \(none\)"):
        load_model(None)


def test_yaml_error_names_file_and_line(tmp_path):
    path = write(tmp_path, "name: m\nmaterials:\n  rock: {E: 1, nu: 0.2\nsubdomains: {}\n")
    with pytest.raises(ModelError) as info:
        load_model(path)
    message = str(info.value)
    assert str(path) in message and "line " in message and "YAML error" in message


def test_yaml_duplicate_key(tmp_path):
    path = write(tmp_path, "name: m\nname: n\n")
    with pytest.raises(ModelError, match=r"line 2.*duplicate key 'name' \(first at line 1\)"):
        load_model(path)


@pytest.mark.parametrize(
    ("text", "match"),
    [("", "empty"), ("- a\n- b\n", "top level must be a mapping"), ("3\n", "mapping")],
)
def test_top_level_not_a_mapping(tmp_path, text, match):
    with pytest.raises(ModelError, match=match):
        load_model(write(tmp_path, text))


def test_validation_error_names_file(tmp_path):
    path = write(tmp_path, VALID_YAML.replace("E: 1e9", "E: -1e9"))
    with pytest.raises(ModelError) as info:
        load_model(path)
    lines = str(info.value).splitlines()
    assert lines[0] == f"{path}: 1 problem:"
    assert lines[1] == "materials.soft.E: must be greater than 0 (got -1000000000.0)"


# --------------------------------------------------------------------------- overrides


def test_overrides_nested_list_index_and_types(raw):
    apply_overrides(
        raw,
        [
            "thickness=2",
            "materials.rock.nu=0.3",
            "subdomains.s.boundary.0.size=0.1",
            "subdomains.s.boundary.1.circle.center=[1, 1]",
            "subdomains.s.conditions.0.displacement=[0, null]",
            "reference=null",
            "output.vtk=true",
            "description=a=b",
        ],
    )
    m = validate_model(raw)
    assert m.thickness == 2.0
    assert m.materials["rock"].nu == 0.3
    assert m.subdomains["s"].boundary[0].size == 0.1
    assert m.subdomains["s"].boundary[1].circle.center == (1.0, 1.0)
    assert m.subdomains["s"].conditions[0].displacement == (0.0, None)
    assert m.reference is None
    assert m.output.vtk is True
    assert m.description == "a=b"


def test_override_creates_missing_keys(raw):
    apply_overrides(raw, ["materials.clay.E=5e8", "materials.clay.nu=0.35", "insitu_stress.sxy=1"])
    m = validate_model(raw)
    assert m.materials["clay"].E == 5e8 and m.materials["clay"].nu == 0.35
    assert m.insitu_stress.sxy == 1.0
    data = minimal()
    apply_overrides(data, ["output.probes=[{name: p, points: [[0, 0]]}]", "output.figures=false"])
    m = validate_model(data)
    assert m.output.probes[0].name == "p" and m.output.figures is False


def test_override_through_single_mapping_boundary(raw):
    apply_overrides(raw, ["subdomains.far.boundary.0.size=0.25"])
    assert validate_model(raw).subdomains["far"].boundary[0].size == 0.25


def test_override_empty_value_is_null(raw):
    apply_overrides(raw, ["reference="])
    assert validate_model(raw).reference is None


def test_override_value_is_yaml_with_on_key():
    data = minimal()
    apply_overrides(data, ["subdomains.s.conditions=[{on: boundary, pressure: 1e6}]"])
    assert validate_model(data).subdomains["s"].conditions[0].on == "boundary"


@pytest.mark.parametrize(
    ("item", "match"),
    [
        ("thickness", "must look like KEY=VALUE"),
        ("=3", "bad key"),
        ("a..b=3", "bad key"),
        ("subdomains.s.boundary.5.size=1", r"subdomains\.s\.boundary\.5: no list item '5'"),
        ("subdomains.s.boundary.x.size=1", r"subdomains\.s\.boundary\.x: no list item 'x'"),
        ("subdomains.s.boundary.-1.size=1", "no list item '-1'"),
        ("thickness.value=3", r"thickness\.value: thickness is the value 1"),
        ("name.x.y=3", r"name\.x: name is the value 'plate-1'"),
        ("materials.rock=[oops", "YAML error"),
    ],
)
def test_override_errors_name_the_key(raw, item, match):
    with pytest.raises(ModelError, match=match):
        apply_overrides(raw, [item])


def test_override_then_validation_error_names_key(tmp_path):
    path = write(tmp_path, VALID_YAML)
    with pytest.raises(ModelError, match=r"subdomains\.s\.boundary\.0\.size: must be greater"):
        load_model(path, ["subdomains.s.boundary.0.size=-1"])
    with pytest.raises(ModelError, match=r"subdomains\.s\.foo: unknown key"):
        load_model(path, ["subdomains.s.foo=1"])


def test_null_sections_read_as_defaults(tmp_path):
    path = write(
        tmp_path,
        """\
        name: m
        materials: {rock: {E: 1e9, nu: 0.2}}
        insitu_stress:
        interfaces:
        output:
        subdomains:
          s:
            type: bem
            material: rock
            boundary: {circle: {center: [0, 0], radius: 1}}
            conditions:
        """,
    )
    m = load_model(path)
    assert m.insitu_stress.sxx == 0.0 and m.output.vtk and m.interfaces == []
    assert m.subdomains["s"].conditions == []


def test_odd_values_messages():
    data = minimal()
    data["materials"][1] = {"E": 1, "nu": 0.1}
    assert "materials.1: key must be a string (got 1)" in problems(data)
    data = minimal()
    data["subdomains"]["s"] = 3
    assert "subdomains.s: must be a mapping of keys (got 3)" in problems(data)
    data = minimal()
    data["subdomains"]["s"]["boundary"] = {"circle": {"center": [], "radius": 1}, "name": ""}
    message = problems(data)
    assert "subdomains.s.boundary.0.circle.center: needs 2 items (has 0) (got [])" in message
    assert "subdomains.s.boundary.0.name: must not be empty (got '')" in message
    assert message.count("circle.center") == 1


@given(st.floats(min_value=1e-300, max_value=1e300, allow_nan=False, allow_infinity=False))
def test_override_float_text_round_trips(x):
    data = minimal()
    apply_overrides(data, [f"thickness={x!r}", f"materials.rock.E={x:e}"])
    m = validate_model(data)
    assert m.thickness == x
    assert m.materials["rock"].E == float(f"{x:e}")
