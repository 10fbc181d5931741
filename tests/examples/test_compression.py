"""The paper's compression test (section 5), BEM upper half iterated with a DEM/FEM lower
half, in a reduced size (the full size belongs to the benchmarks)."""

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from bemdem.cli import app

# coarser than the paper (particles of radius 0.05 a) and a shorter protocol, so that CI
# stays quick; the physics asserted is the same: u_y = -p y / E
REDUCED = [
    "subdomains.upper.boundary.0.size=0.05",
    "subdomains.lower.fem.size=0.05",
    "subdomains.lower.fem.boundary.polygon=[[0,0.35],[0.5,0.35],[0.5,0.5],[0,0.5]]",
    "subdomains.lower.dem.region.polygon=[[0,0],[0.5,0],[0.5,0.45],[0,0.45]]",
    "subdomains.lower.dem.packing.radius=0.025",
    "subdomains.lower.quasi_static.ramp=0.002",
    "subdomains.lower.quasi_static.total=0.004",
]


def _run(tmp_path, extra=()):
    out = tmp_path / "out"
    args = ["run", "compression", "--out", str(out), "--quiet"]
    for item in [*REDUCED, *extra]:
        args += ["--set", item]
    r = CliRunner().invoke(app, args)
    summary = json.loads((out / "summary.json").read_text())
    return r, summary, out


@pytest.mark.parametrize("accelerator", ["iqn-ils"])
def test_compression_converges_to_the_uniaxial_solution(tmp_path, accelerator):
    r, s, out = _run(tmp_path, [f"coupling.accelerator={{type: {accelerator}}}"])
    assert r.exit_code == 0, r.output
    assert s["converged"] is True
    assert s["iterations"] <= 6
    assert s["residuals"][-1] < 1e-4
    assert s["sequence"]["solve_order"] == ["upper", "lower"]
    assert s["sequence"]["conditions"]["upper-lower:interface"] == {
        "upper": "dirichlet", "lower": "neumann"}
    # the paper reports a mean error of 0.02 %
    assert s["validation"]["mean_relative_error"] < 2e-4
    assert s["validation"]["max_relative_error"] < 1e-3
    rows = (out / "probes.csv").read_text().splitlines()
    assert len(rows) == 21
    for f in ("lower_particles.vtu", "lower_fem.vtu", "upper_boundary.vtu"):
        assert (out / f).is_file()


def test_not_converging_is_not_a_crash(tmp_path):
    r, s, out = _run(tmp_path, ["coupling.accelerator={type: constant, alpha: 0.3}",
                                "coupling.max_iterations=2"])
    assert r.exit_code == 3, r.output  # neither an input error (2) nor a failure (1)
    assert s["converged"] is False
    assert len(s["residuals"]) == 2
    assert (out / "probes.csv").is_file()


def test_condensed_mode_agrees_with_the_iteration(tmp_path):
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    r1, it, _ = _run(tmp_path / "a")
    r2, co, _ = _run(tmp_path / "b", ["coupling.mode=condensed"])
    assert r1.exit_code == 0 and r2.exit_code == 0, r2.output
    assert co["coupling"]["mode"] == "condensed" and co["converged"] is True
    assert co["coupling"]["subdomains"]["lower"]["steps"] > 0
    # both solve the same discrete problem: the results agree within the tolerance
    e1 = it["validation"]["mean_relative_error"]
    e2 = co["validation"]["mean_relative_error"]
    assert abs(e1 - e2) < 1e-4
    assert co["validation"]["max_relative_error"] < 1e-3


THREE = """
name: three
materials:
  rock: {E: 1.0e11, nu: 0.0, density: 2700.0}
subdomains:
  top:
    type: bem
    material: rock
    boundary:
      - polygon: [[0, 0.75], [0.5, 0.75], [0.5, 1.0], [0, 1.0]]
        names: [upper_joint, right, load, left]
        element: linear
        size: 0.05
    conditions: [{on: load, pressure: 5.0e7}]
  middle:
    type: bem
    material: rock
    boundary:
      - polygon: [[0, 0.5], [0.5, 0.5], [0.5, 0.75], [0, 0.75]]
        names: [lower_joint, right, upper_joint, left]
        element: linear
        size: 0.05
  base:
    type: dem_fem
    material: rock
    fem:
      boundary:
        polygon: [[0, 0.35], [0.5, 0.35], [0.5, 0.5], [0, 0.5]]
        names: [fem_end, right, lower_joint, left]
      size: 0.05
    dem:
      region:
        polygon: [[0, 0], [0.5, 0], [0.5, 0.45], [0, 0.45]]
        names: [bottom, right, dem_end, left]
      packing: {kind: square, radius: 0.025}
    quasi_static: {ramp: 0.002, total: 0.004}
    conditions: [{on: bottom, displacement: [0.0, 0.0]}]
interfaces:
  - {between: [top, middle], on: upper_joint}
  - {between: [middle, base], on: lower_joint}
coupling: {accelerator: {type: iqn-ils}, tolerance: 1.0e-5}
reference: {kind: uniaxial, base: 0.0, pressure: 5.0e7, material: rock}
output:
  probes: [{name: axis, points: [[0.25, 0.1], [0.25, 0.3], [0.25, 0.6], [0.25, 0.9]]}]
  vtk: false
  figures: false
"""


def test_three_subdomains_in_a_chain(tmp_path):
    path = tmp_path / "three.yaml"
    path.write_text(THREE)
    out = tmp_path / "out"
    r = CliRunner().invoke(app, ["run", str(path), "--out", str(out), "--quiet"])
    assert r.exit_code == 0, r.output
    s = json.loads((out / "summary.json").read_text())
    assert s["converged"] is True
    # only the DEM/FEM base is supported: it takes Neumann conditions, the middle region
    # Dirichlet below and (then supported) Neumann above, the top Dirichlet
    assert s["sequence"]["order"] == ["base", "middle", "top"]
    assert s["sequence"]["solve_order"] == ["top", "middle", "base"]
    cond = s["sequence"]["conditions"]
    assert cond["middle-base:lower_joint"] == {"middle": "dirichlet", "base": "neumann"}
    assert cond["top-middle:upper_joint"] == {"top": "dirichlet", "middle": "neumann"}
    assert s["validation"]["max_relative_error"] < 1e-4


def test_interface_with_a_quadratic_bem_edge_is_refused(tmp_path):
    path = tmp_path / "three.yaml"
    path.write_text(THREE.replace("element: linear\n        size: 0.05\n  base",
                                  "element: quadratic\n        size: 0.05\n  base"))
    r = CliRunner().invoke(app, ["run", str(path), "--out", str(tmp_path / "o"), "--quiet"])
    assert r.exit_code == 2
    assert "must have linear elements" in r.stderr and "subdomains.middle" in r.stderr


PLATE = """
name: plate-{tag}
materials:
  rock: {{E: {E}, nu: 0.0, density: 2700.0}}
subdomains:
  upper:
    type: bem
    material: rock
    boundary:
      - polygon: [[0, {h}], [{a}, {h}], [{a}, {top}], [0, {top}]]
        names: [interface, right, top, left]
        element: linear
        size: {size}
    conditions: [{{on: top, pressure: {p}}}]
  lower:
    type: dem_fem
    material: rock
    fem:
      boundary:
        polygon: [[0, {fem_end}], [{a}, {fem_end}], [{a}, {h}], [0, {h}]]
        names: [fem_end, right, interface, left]
      size: {size}
    dem:
      region:
        polygon: [[0, 0], [{a}, 0], [{a}, {dem_end}], [0, {dem_end}]]
        names: [base, right, dem_end, left]
      packing: {{kind: square, radius: {r}}}
    quasi_static: {{ramp: {ramp}, total: {total}}}
    conditions: [{{on: base, displacement: [0.0, 0.0]}}]
interfaces: [{{between: [upper, lower], on: interface}}]
reference: {{kind: uniaxial, base: 0.0, pressure: {p}, material: rock}}
output:
  probes: [{{name: axis, points: {points}}}]
  vtk: false
  figures: false
"""


@pytest.mark.parametrize("a, h, E, p, r", [
    (2.0, 1.3, 3.0e10, 2.0e6, 0.06),     # bigger plate, interface off the middle
    (0.4, 0.5, 7.0e10, 1.0e7, 0.0113),   # discs that do not divide the width or heights
])
def test_compression_holds_for_other_plates_loads_and_discs(tmp_path, a, h, E, p, r):
    """The coupled answer is the uniaxial one whatever the plate's size, the interface's
    height, the modulus, the load and the disc size: the square lattice takes the radius
    at which whole columns fill the width, the FEM zone's element rows are laid on the
    disc rows across the overlap."""
    top = 2 * a
    size = 2.0 * r * 1.05
    fem_end, dem_end = h - 8 * r, h - 2.5 * r
    pts = [[a / 2, y] for y in np.linspace(0.1 * top, top, 10)]
    c = 2 * r / np.sqrt(4 * E / (np.pi * 2700.0))  # time for a wave to cross one disc
    n_cross = 2 * top / (2 * r)
    total = 60 * n_cross * c
    text = PLATE.format(tag="x", a=a, h=h, top=top, E=E, p=p, r=r, size=size, fem_end=fem_end,
                        dem_end=dem_end, ramp=total / 2, total=total,
                        points=json.dumps(pts))
    path = tmp_path / "plate.yaml"
    path.write_text(text)
    out = tmp_path / "out"
    res = CliRunner().invoke(app, ["run", str(path), "--out", str(out), "--quiet"])
    assert res.exit_code == 0, res.output
    s = json.loads((out / "summary.json").read_text())
    assert s["converged"] is True
    # the paper: 2e-4; measured 1.7e-5 and 8e-6
    assert s["validation"]["mean_relative_error"] < 5e-5, s["validation"]


def test_a_failing_solve_keeps_what_was_computed(tmp_path, monkeypatch):
    """A DEM/FEM solve that fails (divergence) in the second iteration stops the run with a
    message; summary.json keeps the coupling history and the discs' state is written."""
    from bemdem.demfem.partner import DemFemPartner
    from bemdem.errors import SolverError

    solve = DemFemPartner.solve

    def failing(self, conditions):
        if self.solves == 1:
            raise SolverError("DEM diverged (injected)")
        return solve(self, conditions)

    monkeypatch.setattr(DemFemPartner, "solve", failing)
    r, s, out = _run(tmp_path)
    assert r.exit_code == 1, r.output
    assert s["status"] == "failed" and "injected" in s["message"]
    assert len(s["coupling"]["residuals"]) == 1
    assert (out / "lower_particles.vtu").is_file() and (out / "lower_fem.vtu").is_file()
