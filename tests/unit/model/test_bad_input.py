"""Bad models through ``bemdem run``: a non-zero exit, a message naming the culprit, no
traceback; and what is corrected rather than rejected (polygon orientation)."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from bemdem.cli import app

SQUARE = "[[0, 0], [1, 0], [1, 1], [0, 1]]"
SQUARE_NAMES = "[base, right, top, left]"
SUPPORTED = "[{on: base, displacement: [0, 0]}, {on: top, pressure: 1.0e6}]"


def plate_yaml(
    polygon: str = SQUARE,
    names: str = SQUARE_NAMES,
    material: str = "{E: 1.0e9, nu: 0.25}",
    plane: str = "strain",
    boundary: str | None = None,
    conditions: str = SUPPORTED,
    probes: str = "[[0.5, 0.5]]",
    extra: str = "",
) -> str:
    """A unit-square finite plate, fixed at the base, pressed on top; parts replaceable."""
    if boundary is None:
        boundary = f"[{{polygon: {polygon}, names: {names}, size: 0.25}}]"
    return f"""\
name: bad-plate
plane: {plane}
materials:
  rock: {material}
subdomains:
  plate:
    type: bem
    region: finite
    material: rock
    boundary: {boundary}
    conditions: {conditions}
output:
  vtk: false
  figures: false
  field: false
  probes: [{{name: p, points: {probes}}}]
{extra}"""


def hole_yaml(
    boundary: str = "{circle: {center: [0, 0], radius: 1}, name: wall, size: 0.5}",
    probes: str = "[[2, 0], [0, 3]]",
) -> str:
    """An excavation in an infinite region under in-situ stress."""
    return f"""\
name: bad-hole
materials:
  rock: {{E: 1.0e10, nu: 0.25}}
insitu_stress: {{sxx: -1.0e7, syy: -2.0e7}}
subdomains:
  rock:
    type: bem
    region: infinite
    material: rock
    boundary: {boundary}
output:
  vtk: false
  figures: false
  field: false
  probes: [{{name: p, points: {probes}}}]
"""


TWO_PLATES_WITH_INTERFACE = """\
name: two-plates
materials:
  rock: {E: 1.0e9, nu: 0.25}
subdomains:
  left:
    type: bem
    material: rock
    boundary: {polygon: [[0, 0], [1, 0], [1, 1], [0, 1]], names: [base, joint, top, side]}
    conditions: [{on: base, displacement: [0, 0]}]
  right:
    type: bem
    material: rock
    boundary: {polygon: [[1, 0], [2, 0], [2, 1], [1, 1]], names: [base, side, top, joint]}
    conditions: [{on: base, displacement: [0, 0]}]
interfaces: [{between: [left, right], on: joint}]
output: {vtk: false, figures: false, field: false}
"""


def run(tmp_path: Path, text: str | None = None, *args: str, name: str = "model"):
    """``bemdem run`` of the YAML ``text`` (written to tmp_path) or of ``args`` alone."""
    model = []
    if text is not None:
        path = tmp_path / f"{name}.yaml"
        path.write_text(text, encoding="utf-8")
        model = [str(path)]
    out = tmp_path / f"{name}-out"
    return CliRunner().invoke(app, ["run", *model, *args, "--out", str(out), "--quiet"]), out


def assert_clean_failure(result, *fragments: str, code: int | None = 2) -> None:
    """Non-zero exit (``code`` if given), every fragment in stderr, no traceback."""
    assert result.exit_code != 0, result.output
    if code is not None:
        assert result.exit_code == code, result.output
    for fragment in fragments:
        assert fragment in result.stderr, f"{fragment!r} not in:\n{result.stderr}"
    for stream in (result.output, result.stderr):
        assert "Traceback" not in stream
        assert "internal error" not in stream
    assert isinstance(result.exception, SystemExit | None)


def probe_table(out: Path) -> np.ndarray:
    with (out / "probes.csv").open(newline="") as f:
        rows = list(csv.reader(f))[1:]
    return np.array([[float(v) for v in r[1:]] for r in rows])


def summary(out: Path) -> dict:
    return json.loads((out / "summary.json").read_text(encoding="utf-8"))


# --------------------------------------------------------------------------- rejected models

BAD_MODELS = {
    "bow-tie": (
        plate_yaml(polygon="[[0, 0], [2, 2], [2, 0], [0, 1]]"),
        ["subdomains.plate.boundary.0", "intersects itself", "'base'", "'top'"],
    ),
    "last-point-repeats-first": (
        plate_yaml(
            polygon="[[0, 0], [1, 0], [1, 1], [0, 1], [0, 0]]",
            names="[base, right, top, left, extra]",
        ),
        ["subdomains.plate.boundary.0.polygon.4", "repeats the first", "drop the last vertex"],
    ),
    "zero-length-edge": (
        plate_yaml(
            polygon="[[0, 0], [1, 0], [1, 0], [1, 1], [0, 1]]",
            names="[base, stub, right, top, left]",
        ),
        ["subdomains.plate.boundary.0.polygon.2", "zero-length edge", "[1.0, 0.0]"],
    ),
    "crossing-curves": (
        plate_yaml(
            boundary=f"[{{polygon: {SQUARE}, names: {SQUARE_NAMES}}}, "
            "{polygon: [[0.5, 0.5], [1.5, 0.5], [1.5, 0.8], [0.5, 0.8]], name: hole}]"
        ),
        ["subdomains.plate.boundary.0 and subdomains.plate.boundary.1 cross each other"],
    ),
    "two-disjoint-outer-curves": (
        plate_yaml(
            boundary=f"[{{polygon: {SQUARE}, names: {SQUARE_NAMES}}}, "
            "{polygon: [[2, 0], [3, 0], [3, 1], [2, 1]], name: other}]"
        ),
        [
            "subdomain 'plate'",
            "exactly one outer curve",
            "found 2",
            "subdomains.plate.boundary.0, subdomains.plate.boundary.1",
        ],
    ),
    "E-zero": (
        plate_yaml(material="{E: 0, nu: 0.25}"),
        ["materials.rock.E: must be greater than 0 (got 0)"],
    ),
    "E-negative": (
        plate_yaml(material="{E: -1.0e9, nu: 0.25}"),
        ["materials.rock.E: must be greater than 0", "-1000000000"],
    ),
    "nu-half-plane-strain": (
        plate_yaml(material="{E: 1.0e9, nu: 0.5}"),
        ["materials.rock.nu:", "-1 < nu < 0.5 in plane strain", "(got 0.5)"],
    ),
    "nu-minus-one": (
        plate_yaml(material="{E: 1.0e9, nu: -1}"),
        ["materials.rock.nu:", "-1 < nu", "(got -1.0)"],
    ),
    "nu-below-minus-one-plane-stress": (
        plate_yaml(material="{E: 1.0e9, nu: -1.5}", plane="stress"),
        ["materials.rock.nu:", "-1 < nu <= 0.5 in plane stress", "(got -1.5)"],
    ),
    "condition-on-unknown-edge": (
        plate_yaml(conditions="[{on: base, displacement: [0, 0]}, {on: roof, pressure: 1.0e6}]"),
        [
            "subdomains.plate.conditions.1.on:",
            "no edge named 'roof'",
            "edge names: 'base', 'left', 'right', 'top'",
        ],
    ),
    "unknown-top-level-key": (
        plate_yaml(extra="gravity: 9.81\n"),
        ["gravity: unknown key", "allowed: name,"],
    ),
    "unknown-nested-key": (
        plate_yaml(material="{E: 1.0e9, nu: 0.25, Young: 1.0e9}"),
        ["materials.rock.Young: unknown key", "allowed: E, nu, density, strength"],
    ),
    "string-for-E": (
        plate_yaml(material="{E: stiff, nu: 0.25}"),
        ["materials.rock.E: must be a number (got 'stiff')"],
    ),
    "probe-inside-the-excavation": (
        hole_yaml(probes="[[2, 0], [0.2, 0.1]]"),
        ["outside every region", "output.probes.0.points.1 [0.2, 0.1] ('p')"],
    ),
    "probe-outside-the-plate": (
        plate_yaml(probes="[[0.5, 0.5], [2, 2]]"),
        ["outside every region", "output.probes.0.points.1 [2.0, 2.0] ('p')"],
    ),
    "interface-nodes-do-not-match": (
        TWO_PLATES_WITH_INTERFACE.replace(
            "names: [base, side, top, joint]}", "names: [base, side, top, joint], size: 0.3}"),
        ["interface left-right:joint", "do not match", "unmatched on the first side"],
    ),
    "interface-naming-a-missing-subdomain": (
        TWO_PLATES_WITH_INTERFACE.replace("between: [left, right]", "between: [left, middle]"),
        ["interfaces.0.between", "no subdomain named 'middle'"],
    ),
    "interface-on-a-missing-edge": (
        TWO_PLATES_WITH_INTERFACE.replace("on: joint}]", "on: seam}]"),
        ["interfaces.0.on", "no edge named 'seam'"],
    ),
    "relaxation-out-of-range": (
        TWO_PLATES_WITH_INTERFACE + "coupling: {accelerator: {type: constant, alpha: 1.5}}\n",
        ["coupling.accelerator", "alpha"],
    ),
    "no-supported-subdomain": (
        TWO_PLATES_WITH_INTERFACE.replace("conditions: [{on: base, displacement: [0, 0]}]",
                                          "conditions: [{on: top, pressure: 1.0e6}]"),
        ["supported"],
    ),
    "beta-out-of-range": (
        TWO_PLATES_WITH_INTERFACE + "coupling: {beta: 0}\n",
        ["coupling.beta"],
    ),
}


@pytest.mark.parametrize("case", list(BAD_MODELS))
def test_bad_model_is_rejected(tmp_path, case):
    text, fragments = BAD_MODELS[case]
    result, _ = run(tmp_path, text)
    assert_clean_failure(result, *fragments)


def test_symmetric_bow_tie_is_reported_as_self_intersecting(tmp_path):
    result, _ = run(tmp_path, plate_yaml(polygon="[[0, 0], [1, 1], [1, 0], [0, 1]]"))
    assert_clean_failure(result, "subdomains.plate.boundary.0", "intersects itself")


def test_schema_errors_are_all_listed_with_the_file(tmp_path):
    text = plate_yaml(material="{E: -1, nu: 0.25, Young: 1}", extra="thickness: 0\n")
    result, _ = run(tmp_path, text)
    assert_clean_failure(
        result,
        str(tmp_path / "model.yaml"),
        "3 problems",
        "materials.rock.E: must be greater than 0 (got -1)",
        "materials.rock.Young: unknown key",
        "thickness: must be greater than 0 (got 0)",
    )


def test_nu_half_is_accepted_in_plane_stress(tmp_path):
    result, out = run(tmp_path, plate_yaml(material="{E: 1.0e9, nu: 0.5}", plane="stress"))
    assert result.exit_code == 0, result.output
    assert summary(out)["status"] == "ok"
    assert np.all(np.isfinite(probe_table(out)))


# --------------------------------------------------------------------------- floating region


FLOATING = plate_yaml(conditions="[{on: base, traction: [0, 1.0e6]}, {on: top, pressure: 1.0e6}]")


def test_floating_region_fails_and_names_the_subdomain(tmp_path):
    result, _ = run(tmp_path, FLOATING)
    assert_clean_failure(result, "floats", "subdomains.plate", "displacement")


def test_floating_region_check(tmp_path):
    path = tmp_path / "floating.yaml"
    path.write_text(FLOATING, encoding="utf-8")
    result = CliRunner().invoke(app, ["check", str(path)])
    assert_clean_failure(result, "subdomains.plate", "floats")


def test_failed_run_still_writes_the_summary(tmp_path):
    result, out = run(tmp_path, FLOATING)
    assert result.exit_code != 0
    s = summary(out)
    assert s["status"] == "failed"
    assert "floats" in s["message"] and "subdomains.plate" in s["message"]
    assert s["name"] == "bad-plate"
    assert "probes.csv" not in s["files"]


def test_geometry_error_in_run_writes_a_failed_summary(tmp_path):
    result, out = run(tmp_path, BAD_MODELS["bow-tie"][0])
    assert_clean_failure(result, "intersects itself")
    s = summary(out)
    assert s["status"] == "failed"
    assert "intersects itself" in s["message"]


# --------------------------------------------------------------------------- model source, --set


def test_nonexistent_model_file(tmp_path):
    missing = tmp_path / "nowhere" / "missing.yaml"
    result, out = run(tmp_path, None, str(missing))
    assert_clean_failure(result, "no file or built-in example named", str(missing))
    assert not out.exists()


def test_nonexistent_example_name(tmp_path):
    result, _ = run(tmp_path, None, "nosuch")
    assert_clean_failure(result, "'nosuch'", "built-ins: compression, dem_block, "
                         "demfem_column, horseshoe, kirsch, plate, tunnel")


def test_show_nonexistent_example():
    result = CliRunner().invoke(app, ["show", "nosuch"])
    assert_clean_failure(result, "no built-in example named 'nosuch'", "kirsch")


@pytest.mark.parametrize("item", ["materials.rock.E", "materials.rock.E 2e10", ""])
def test_malformed_set(tmp_path, item):
    result, out = run(tmp_path, plate_yaml(), "--set", item)
    assert_clean_failure(result, "KEY=VALUE", f"override {item!r}")
    assert not out.exists()


def test_set_to_a_wrong_type(tmp_path):
    result, _ = run(tmp_path, plate_yaml(), "--set", "materials.rock.E=stiff")
    assert_clean_failure(result, "materials.rock.E: must be a number (got 'stiff')")


# --------------------------------------------------------------------------- orientation


PROBES = "[[0.5, 0.5], [0.25, 0.75], [0.9, 0.1], [0.1, 0.95]]"


def assert_same_probes(a: np.ndarray, b: np.ndarray) -> None:
    assert a.shape == b.shape
    np.testing.assert_array_equal(a[:, :2], b[:, :2])
    for col in range(2, a.shape[1]):
        scale = np.max(np.abs(a[:, col]))
        np.testing.assert_allclose(b[:, col], a[:, col], rtol=1e-7, atol=1e-9 * scale)


def reversal_notes(out: Path) -> list[str]:
    return [n for n in summary(out)["notes"] if "reversed" in n]


def test_clockwise_finite_polygon_is_reversed(tmp_path):
    ccw_result, ccw = run(tmp_path, plate_yaml(probes=PROBES), name="ccw")
    # the same square listed clockwise, starting elsewhere; names follow their edges
    cw_text = plate_yaml(
        polygon="[[0, 1], [1, 1], [1, 0], [0, 0]]", names="[top, right, base, left]", probes=PROBES
    )
    cw_result, cw = run(tmp_path, cw_text, name="cw")
    assert ccw_result.exit_code == 0, ccw_result.output
    assert cw_result.exit_code == 0, cw_result.output
    assert reversal_notes(ccw) == []
    (note,) = reversal_notes(cw)
    assert "subdomains.plate.boundary.0" in note and "counter-clockwise" in note
    assert_same_probes(probe_table(ccw), probe_table(cw))
    assert np.max(np.abs(probe_table(cw)[:, 3])) > 0  # the top moved: the load was applied


def test_counter_clockwise_hole_of_infinite_region_is_reversed(tmp_path):
    square = "{{polygon: {}, name: wall, size: 0.25}}"
    probes = "[[2, 0], [0, 3], [1.5, 1.5]]"
    cw_result, cw = run(
        tmp_path,
        hole_yaml(boundary=square.format("[[-1, -1], [-1, 1], [1, 1], [1, -1]]"), probes=probes),
        name="cw",
    )
    ccw_result, ccw = run(
        tmp_path,
        hole_yaml(boundary=square.format("[[1, 1], [-1, 1], [-1, -1], [1, -1]]"), probes=probes),
        name="ccw",
    )
    assert cw_result.exit_code == 0, cw_result.output
    assert ccw_result.exit_code == 0, ccw_result.output
    assert reversal_notes(cw) == []
    (note,) = reversal_notes(ccw)
    assert "subdomains.rock.boundary.0" in note and "clockwise" in note
    assert_same_probes(probe_table(cw), probe_table(ccw))


# --------------------------------------------------------------------------- found while testing


def test_absurd_element_size_is_a_user_error(tmp_path):
    boundary = f"[{{polygon: {SQUARE}, names: {SQUARE_NAMES}, size: 1.0e-20}}]"
    result, _ = run(tmp_path, plate_yaml(boundary=boundary))
    assert_clean_failure(result, "subdomains.plate.boundary.0", "size")


def test_out_is_an_existing_file(tmp_path):
    target = tmp_path / "taken"
    target.write_text("not a folder", encoding="utf-8")
    path = tmp_path / "model.yaml"
    path.write_text(plate_yaml(), encoding="utf-8")
    result = CliRunner().invoke(app, ["run", str(path), "--out", str(target), "--quiet"])
    assert_clean_failure(result, str(target))


def test_probe_in_overlapping_subdomains_is_rejected(tmp_path):
    text = """
name: overlap
materials:
  rock: {E: 1.0e10, nu: 0.25}
insitu_stress: {sxx: -1.0e7, syy: -1.0e7}
subdomains:
  far:
    type: bem
    region: infinite
    material: rock
    boundary: [{circle: {center: [0, 0], radius: 1.0}, name: wall, size: 0.3}]
  plate:
    type: bem
    material: rock
    boundary: [{polygon: [[3, 3], [5, 3], [5, 5], [3, 5]], name: side, size: 0.5}]
    conditions: [{on: side, displacement: [0, 0]}]
output:
  probes: [{name: p, points: [[4.0, 4.0]]}]
"""
    result, _ = run(tmp_path, text)
    assert_clean_failure(result, "output.probes.0.points.0", "overlap", "'far'", "'plate'")


# ------------------------------------------------------------------ staged excavation

@pytest.mark.parametrize("sets,fragments", [
    (["subdomains.near.excavation.circle.radius=4.6"],
     ("excavation leaves the DEM region",)),
    (["subdomains.near.excavation.circle.radius=4.2"],
     ("excavation reaches into the FEM zone",)),
    (["subdomains.far.boundary.0.circle.radius=5.0", "output.probes=[]"],
     ("runs inside the FEM zone", "interface")),
    (["subdomains.near.excavation.stages=[1.0, 0.5, 0.2]"],
     ("must end at zero support", "full: false")),
    (["subdomains.near.excavation.stages=[1.0, 0.5, 0.7, 0.0]"],
     ("must decrease",)),
    (["subdomains.near.excavation.stages=[1.0, 1.5, 0.0]"],
     ("[0, 1]",)),
    (["insitu_stress.sxx=0", "insitu_stress.syy=0"],
     ("no insitu_stress", "release nothing")),
    (["subdomains.far.region=finite"],
     ("not coupled to an infinite BEM region", "without bounds")),
    (["subdomains.near.excavation.polygon=[[0,0],[1,0],[0,1]]"],
     ("exactly one of `circle` and `polygon`",)),
])
def test_bad_excavation_is_rejected(tmp_path, sets, fragments):
    args = ["tunnel"]
    for item in sets:
        args += ["--set", item]
    result, _ = run(tmp_path, None, *args)
    assert_clean_failure(result, *fragments)


def test_resume_without_a_saved_state(tmp_path):
    result = CliRunner().invoke(app, ["run", "--resume", str(tmp_path), "--quiet"])
    assert_clean_failure(result, "no saved stage there")
