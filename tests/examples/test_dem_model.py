"""`type: dem` subdomains through the command line."""

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from bemdem.cli import app

BLOCK = """
name: small-block
materials:
  rock: {{E: 1.0e10, nu: {nu}, density: 2700.0}}
subdomains:
  block:
    type: dem
    material: rock
    region: {{polygon: [[0, 0], [0.2, 0], [0.2, 0.2], [0, 0.2]], names: [base, right, top, left]}}
    packing: {packing}
    bonds: {{kn: auto, kt: auto{strength}}}
    quasi_static: {qs}
    conditions:
      - {{on: base, displacement: [null, 0.0]}}
      - {{on: left, displacement: [0.0, null]}}
      - {{on: top, pressure: 1.0e6}}
output:
  probes: [{{name: c, points: [[0.1, 0.1]]}}]
  measure_radius: 0.05
  figures: {figures}
"""


def run(tmp_path, *, nu=0.0, packing="{kind: hexagonal, radius: 0.005}", strength="",
        qs="{tolerance: 1.0e-5}", figures="false", name="m"):
    path = tmp_path / f"{name}.yaml"
    path.write_text(BLOCK.format(nu=nu, packing=packing, strength=strength, qs=qs,
                                 figures=figures))
    out = tmp_path / f"out-{name}"
    r = CliRunner().invoke(app, ["run", str(path), "--out", str(out), "--quiet"])
    return r, out


def probes(out):
    rows = (out / "probes.csv").read_text().splitlines()
    return np.array([[float(v) for v in row.split(",")[1:]] for row in rows[1:]])


@pytest.mark.parametrize("nu", [0.0, 0.2])
def test_uniaxial_block_carries_the_pressure_with_the_calibrated_modulus(tmp_path, nu):
    r, out = run(tmp_path, nu=nu)
    assert r.exit_code == 0, r.output
    s = json.loads((out / "summary.json").read_text())
    sub = s["subdomains"]["block"]
    assert sub["calibration"]["method"] == "lattice formula"
    assert sub["final"]["unbalanced_ratio"] < 1e-5
    p = probes(out)
    syy = p[0, 5]
    # the lattice fills the 0.2 m width with 20 and 19 discs in alternate rows (0.195 m on
    # average), so the pressure over 0.2 m is carried as 1.026 MPa in the discs
    assert syy == pytest.approx(-1e6 * 0.2 / 0.195, rel=0.01)
    for f in ("block_particles.vtu", "block_bonds.vtu", "block_history.csv", "probes.csv"):
        assert (out / f).exists()


def test_random_packing_is_reproducible_and_calibrated_by_a_virtual_test(tmp_path):
    pk = "{kind: random, r_min: 0.003, r_max: 0.005, seed: 3}"
    r1, o1 = run(tmp_path, packing=pk, name="a")
    r2, o2 = run(tmp_path, packing=pk, name="b")
    assert r1.exit_code == 0 and r2.exit_code == 0, r1.output
    assert (o1 / "probes.csv").read_text() == (o2 / "probes.csv").read_text()
    s = json.loads((o1 / "summary.json").read_text())["subdomains"]["block"]
    assert s["calibration"]["method"] == "virtual test"
    assert s["packing_fraction"] >= 0.8 and s["coordination"] >= 3.5


def test_weak_bonds_break_and_the_damage_is_drawn(tmp_path):
    r, out = run(tmp_path, strength=", tensile_strength: 1.0e4, shear_strength: 1.0e4",
                 qs="{ramp: 0.002, total: 0.003}", figures="true")
    assert r.exit_code == 0, r.output
    s = json.loads((out / "summary.json").read_text())["subdomains"]["block"]
    broken = s["bonds_by_state"]["broken_tension"] + s["bonds_by_state"]["broken_shear"]
    assert broken > 0
    summary = json.loads((out / "summary.json").read_text())
    if not s["in_equilibrium"]:
        assert any("not in equilibrium" in n for n in summary["notes"])
    assert (out / "block_damage.png").read_bytes()[:4] == b"\x89PNG"


@pytest.mark.parametrize("packing,fragment", [
    ("{kind: hexagonal}", "radius"),
    ("{kind: random, r_min: 0.005}", "r_max"),
    ("{kind: hexagonal, radius: 1.0}", "packing"),
])
def test_bad_dem_input_names_the_key(tmp_path, packing, fragment):
    r, _ = run(tmp_path, packing=packing)
    assert r.exit_code == 2
    assert fragment in r.output and "Traceback" not in r.output


def test_nu_beyond_the_lattice_is_refused_with_its_range(tmp_path):
    r, _ = run(tmp_path, nu=0.3)
    assert r.exit_code == 2
    assert "nu < 0.25" in r.output and "bonds.kn" in r.output


def test_builtin_dem_block_example(tmp_path):
    """The paper's lower half-plate as discs: the ramped pressure arrives in the bulk."""
    out = tmp_path / "out"
    r = CliRunner().invoke(app, ["run", "dem_block", "--out", str(out), "--quiet",
                                 "--set", "output.figures=false"])
    assert r.exit_code == 0, r.output
    p = probes(out)
    # 20 and 19 discs of diameter 0.025 m in alternate rows carry the 0.5 m wide load
    expected = -5e7 * 0.5 / (19.5 * 0.025)
    assert p[1:3, 5] == pytest.approx([expected, expected], rel=0.02)
    # nu = 0: axial strain p / E between the two middle probes
    strain = (p[2, 3] - p[1, 3]) / 0.1
    assert strain == pytest.approx(expected / 1e11, rel=0.03)


def test_slanted_edge_loads_the_whole_staircase(tmp_path):
    """A hexagonal lattice under a slanted edge: the loaded discs cover the edge without
    holes wider than two diameters, and their forces sum to t * length * thickness."""
    from bemdem.model.build_dem import build_dem
    from bemdem.model.load import load_model

    text = """
name: slant
materials: {rock: {E: 1.0e9, nu: 0.1, density: 2000.0}}
subdomains:
  t:
    type: dem
    material: rock
    region: {polygon: [[0, 0], [2, 0], [1.2, 1], [0, 1]], names: [base, slant, top, left]}
    packing: {kind: hexagonal, radius: 0.05}
    conditions: [{on: slant, traction: [-1.0e5, 0.0]}]
"""
    path = tmp_path / "m.yaml"
    path.write_text(text)
    setup = build_dem(load_model(str(path)), "t")
    f = setup.sim.discs.f_ext
    loaded = np.flatnonzero(np.abs(f[:, 0]) > 0)
    length = np.hypot(0.8, 1.0)
    assert f[:, 0].sum() == pytest.approx(-1e5 * length, rel=1e-9)
    x = setup.sim.discs.x0[loaded]
    along = np.sort((x - [2.0, 0.0]) @ (np.array([-0.8, 1.0]) / length))
    assert np.diff(along).max() < 4 * 0.05
