"""Bad ``type: dem_fem`` input: a clear ModelError naming the key or object at fault.

Through ``bemdem run`` (exit code 2, the message on stderr, no traceback) where the
failure is one of the model, and through :func:`build_demfem` for what the system
corrects with a note (an unstable penalty) rather than rejects.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
from typer.testing import CliRunner

from bemdem.cli import app
from bemdem.errors import ModelError
from bemdem.model import load_yaml, validate_model
from bemdem.model.build_demfem import build_demfem

COLUMN_FEM = "[[0, 0.35], [0.2, 0.35], [0.2, 0.5], [0, 0.5]]"
COLUMN_DEM = "[[0, 0], [0.2, 0], [0.2, 0.45], [0, 0.45]]"


def demfem_yaml(fem: str = COLUMN_FEM, dem: str = COLUMN_DEM, fem_extra: str = "",
                dem_extra: str = "", overlap: str = "{weighting: linear, constraint: lagrange}",
                conditions: str = "[{on: base, displacement: [0.0, 0.0]}, "
                                  "{on: top, pressure: 1.0e6}]",
                extra: str = "") -> str:
    """A 0.2 m wide column: discs (r = 0.0125 m) below y = 0.45, FEM zone above 0.35."""
    return f"""\
name: bad-demfem
materials:
  rock: {{E: 1.0e11, nu: 0.0, density: 2700.0}}
subdomains:
  col:
    type: dem_fem
    material: rock
    fem:
      boundary: {{polygon: {fem}, names: [fem_end, fright, top, fleft]}}
      element: quad4
      size: 0.025{fem_extra}
    dem:
      region: {{polygon: {dem}, names: [base, dright, dem_end, dleft]}}
      packing: {{kind: square, radius: 0.0125}}{dem_extra}
    overlap: {overlap}
    quasi_static: {{tolerance: 1.0e-6}}
    conditions: {conditions}{extra}
output: {{vtk: false, figures: false}}
"""


def run(tmp_path: Path, text: str):
    path = tmp_path / "model.yaml"
    path.write_text(text, encoding="utf-8")
    out = tmp_path / "out"
    return CliRunner().invoke(app, ["run", str(path), "--out", str(out), "--quiet"]), out


def assert_clean_failure(result, *fragments: str) -> None:
    """Exit code 2, every fragment in stderr, no traceback."""
    assert result.exit_code == 2, result.output
    for fragment in fragments:
        assert fragment in result.stderr, f"{fragment!r} not in:\n{result.stderr}"
    for stream in (result.output, result.stderr):
        assert "Traceback" not in stream
        assert "internal error" not in stream
    assert isinstance(result.exception, SystemExit | None)


def build(text: str):
    return build_demfem(validate_model(load_yaml(text)), "col")


BAD = {
    # the FEM zone sits above the discs' region with a gap between them
    "regions-apart": (
        dict(fem="[[0, 0.6], [0.2, 0.6], [0.2, 0.8], [0, 0.8]]"),
        ["subdomains.col.overlap:", "the DEM region and the FEM zone do not overlap"],
    ),
    # the overlap y in [0.44, 0.45] is thinner than a radius: the top row of centres is at
    # y = 0.4375, below it, so no particle can be tied
    "overlap-without-centres": (
        dict(fem="[[0, 0.44], [0.2, 0.44], [0.2, 0.6], [0, 0.6]]"),
        ["subdomains.col:", "no particle centre lies in the overlap"],
    ),
    # the FEM zone is a window inside the discs' region: the DEM has no end inside it, so
    # its weight cannot fall to zero
    "dem-does-not-end-in-fem": (
        dict(fem="[[0.05, 0.2], [0.15, 0.2], [0.15, 0.3], [0.05, 0.3]]",
             conditions="[{on: base, displacement: [0.0, 0.0]}]"),
        ["subdomains.col.overlap:", "the DEM region does not end inside the FEM zone"],
    ),
    # the FEM zone covers all the discs: the FEM has no end inside the DEM region
    "fem-does-not-end-in-dem": (
        dict(fem="[[-0.05, -0.05], [0.25, -0.05], [0.25, 0.6], [-0.05, 0.6]]",
             conditions="[{on: top, pressure: 1.0e6}]"),
        ["subdomains.col.overlap:", "the FEM zone does not end inside the DEM region"],
    ),
    "condition-on-unknown-edge": (
        dict(conditions="[{on: base, displacement: [0.0, 0.0]}, {on: roof, pressure: 1.0e6}]"),
        ["subdomains.col.conditions.1.on:", "neither mesh has an edge named 'roof'",
         "edge names: 'base', 'dem_end', 'dleft', 'dright', 'fem_end', 'fleft', 'fright', "
         "'top'"],
    ),
    "unknown-key-under-fem": (
        dict(fem_extra="\n      sizes: 0.05"),
        ["subdomains.col.fem.sizes: unknown key"],
    ),
    "unknown-key-under-dem": (
        dict(dem_extra="\n      damp: 0.7"),
        ["subdomains.col.dem.damp: unknown key"],
    ),
    "unknown-key-under-overlap": (
        dict(overlap="{weighting: linear, constrain: lagrange}"),
        ["subdomains.col.overlap.constrain: unknown key"],
    ),
    "bad-weighting": (
        dict(overlap="{weighting: cubic}"),
        ["subdomains.col.overlap.weighting:", "'linear'", "'smooth'", "'none'"],
    ),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_demfem_model_is_refused_naming_the_culprit(tmp_path, case):
    kwargs, fragments = BAD[case]
    result, _ = run(tmp_path, demfem_yaml(**kwargs))
    assert_clean_failure(result, *fragments)


def test_time_step_above_the_critical_one_is_refused_naming_both(tmp_path):
    result, _ = run(tmp_path, demfem_yaml(extra="\n    time_step: {dt: 1.0e-3}"))
    assert_clean_failure(result, "subdomains.col", "time_step.dt = 0.001 s is above the "
                         "critical step")
    crit = re.search(r"critical step ([0-9.e+-]+) s", result.stderr)
    assert crit is not None, result.stderr
    # the bound of the DEM part: sqrt(m / kn) = 3.6e-6 s for these discs (m = rho pi r^2 t,
    # kn = E t), divided by the Gershgorin row sum over four bonds and the rotations
    assert 5e-7 < float(crit.group(1)) < 3.6e-6


def test_time_step_above_the_critical_one_names_the_key(tmp_path):
    """The refusal names the key to change, ``time_step.dt``, as schema errors do."""
    result, _ = run(tmp_path, demfem_yaml(extra="\n    time_step: {dt: 1.0e-3}"))
    assert_clean_failure(result, "time_step.dt")


def test_unstable_penalty_is_lowered_with_a_note(tmp_path):
    text = demfem_yaml(overlap="{weighting: linear, constraint: penalty, penalty: 1000.0}")
    setup = build(text)
    system = setup.system
    assert system.penalty < 1000.0
    assert any("overlap penalty lowered from 1000 to" in n for n in system.notes), system.notes
    # what the note promises: the step stays within 30% of the uncoupled parts' bound
    dt0 = min(system.sim.dt_crit, system.fem.dt_crit)
    assert 0.7 * dt0 <= system.dt_crit <= dt0
    # a stable penalty is kept as given, without a note
    kept = build(demfem_yaml(overlap="{weighting: linear, constraint: penalty, "
                                     "penalty: 0.5}")).system
    assert kept.penalty == 0.5 and not [n for n in kept.notes if "penalty" in n]
    # and the run records the note in summary.json
    result, out = run(tmp_path, text)
    assert result.exit_code == 0, result.output
    summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    notes = summary["subdomains"]["col"]["notes"]
    assert any("overlap penalty lowered from 1000" in n for n in notes), notes


def test_good_column_builds(tmp_path):
    """The template itself is valid (so the failures above are the edits')."""
    setup = build(demfem_yaml())
    assert setup.n_real == 8 * 18 and len(setup.system.tied) == 8 * 4


def test_penalty_must_be_positive():
    with pytest.raises(ModelError, match=r"subdomains\.col\.overlap\.penalty"):
        validate_model(load_yaml(demfem_yaml(overlap="{constraint: penalty, penalty: 0}")))
