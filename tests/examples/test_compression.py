"""The paper's compression test (section 5), BEM upper half iterated with a DEM/FEM lower
half, in a reduced size (the full size belongs to the benchmarks)."""

import json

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
