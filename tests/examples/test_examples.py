"""Every built-in example, end to end through the command line.

Each example is run once per module (``runs``) and the tests below read its outputs:
summary.json, probes.csv, the VTK files and (for kirsch only, figures are slow) the PNGs.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import meshio
import numpy as np
import pytest
from typer.testing import CliRunner

from bemdem.cli import app
from bemdem.model.load import list_examples, load_model

EXAMPLES = ("kirsch", "plate", "horseshoe")
PROBE_HEADER = ["probe", "x", "y", "ux", "uy", "sxx", "syy", "sxy"]
NO_FIGURES = ["--set", "output.figures=false"]
NO_OUTPUTS = [*NO_FIGURES, "--set", "output.vtk=false", "--set", "output.field=false"]
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


class Run:
    """One ``bemdem run`` and what it wrote."""

    def __init__(self, result, out: Path):
        self.result = result
        self.out = out

    @property
    def summary(self) -> dict:
        return json.loads((self.out / "summary.json").read_text(encoding="utf-8"))

    def probes(self) -> tuple[list[str], list[list[str]]]:
        with (self.out / "probes.csv").open(newline="") as f:
            rows = list(csv.reader(f))
        return rows[0], rows[1:]

    def probe_values(self, probe: str | None = None) -> np.ndarray:
        """[n, 7] x, y, ux, uy, sxx, syy, sxy of the rows of ``probe`` (all if None)."""
        _, rows = self.probes()
        return np.array([[float(v) for v in r[1:]] for r in rows if probe in (None, r[0])])


def _invoke(args: list[str], out: Path) -> Run:
    result = CliRunner().invoke(app, ["run", *args, "--out", str(out), "--quiet"])
    return Run(result, out)


def _ok(run: Run) -> Run:
    assert run.result.exit_code == 0, run.result.output
    assert run.result.exception is None or isinstance(run.result.exception, SystemExit)
    return run


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """``runs(name, *args)``: the run of ``name`` with extra CLI args, made once per module."""
    cache: dict[tuple[str, ...], Run] = {}

    def get(name: str | None, *args: str) -> Run:
        key = (name or "", *args)
        if key not in cache:
            out = tmp_path_factory.mktemp(f"{name or 'default'}-out")
            cache[key] = _invoke(([name] if name else []) + list(args), out)
        return cache[key]

    return get


def example_run(runs, name: str) -> Run:
    """The standard run of an example: figures for kirsch only (tested once), VTK always."""
    return runs(name) if name == "kirsch" else runs(name, *NO_FIGURES)


# --------------------------------------------------------------------------- listing


def test_builtin_examples_are_listed():
    assert {n for n, _ in list_examples()} >= set(EXAMPLES)
    result = CliRunner().invoke(app, ["examples"])
    assert result.exit_code == 0, result.output
    for name in EXAMPLES:
        assert name in result.stdout


@pytest.mark.parametrize("name", EXAMPLES)
def test_show_prints_the_example(name):
    result = CliRunner().invoke(app, ["show", name])
    assert result.exit_code == 0, result.output
    assert f"name: {name}" in result.stdout


# --------------------------------------------------------------------------- every example


@pytest.mark.parametrize("name", EXAMPLES)
def test_example_runs_ok(runs, name):
    run = _ok(example_run(runs, name))
    assert run.result.output == ""  # --quiet prints nothing on success
    summary = run.summary
    assert summary["status"] == "ok"
    assert summary["message"] is None
    assert summary["name"] == name
    assert summary["subdomains"]
    assert summary["timings"]["total"] > 0
    for f in summary["files"]:
        assert (run.out / f).is_file(), f
        assert (run.out / f).stat().st_size > 0, f
    assert "probes.csv" in summary["files"]


@pytest.mark.parametrize("name", EXAMPLES)
def test_example_probes_csv(runs, name):
    run = _ok(example_run(runs, name))
    model = load_model(name)
    header, rows = run.probes()
    assert header == PROBE_HEADER
    expected = [(p.name, pt) for p in model.output.probes for pt in p.points]
    assert len(rows) == len(expected)
    for row, (probe, (x, y)) in zip(rows, expected, strict=True):
        assert row[0] == probe
        assert float(row[1]) == pytest.approx(x, abs=1e-12)
        assert float(row[2]) == pytest.approx(y, abs=1e-12)
    assert np.all(np.isfinite(run.probe_values()))


@pytest.mark.parametrize("name", EXAMPLES)
def test_example_vtk(runs, name):
    run = _ok(example_run(runs, name))
    summary = run.summary
    for sub, info in summary["subdomains"].items():
        boundary = f"{sub}_boundary.vtu"
        assert boundary in summary["files"]
        mesh = meshio.read(run.out / boundary)
        n = len(mesh.points)
        assert n == info["traction_nodes"]
        for key in ("displacement", "traction"):
            assert key in mesh.point_data, key
            data = np.asarray(mesh.point_data[key])
            assert data.shape[0] == n
            assert np.all(np.isfinite(data))
        assert np.max(np.abs(mesh.point_data["displacement"])) > 0

        field = f"{sub}_field.vtu"
        assert field in summary["files"]
        mesh = meshio.read(run.out / field)
        n = len(mesh.points)
        assert n >= 100
        for key in ("displacement", "stress"):
            assert key in mesh.point_data, key
            assert np.asarray(mesh.point_data[key]).shape[0] == n
        assert np.all(np.isfinite(mesh.point_data["displacement"]))


@pytest.mark.parametrize("name", ["plate", "horseshoe"])
def test_no_figures_when_disabled(runs, name):
    run = _ok(example_run(runs, name))
    assert not [f for f in run.summary["files"] if f.endswith(".png")]
    assert not list(run.out.glob("*.png"))


def test_figures(runs):
    import matplotlib.image

    run = _ok(runs("kirsch"))
    files = run.summary["files"]
    pngs = [f for f in files if f.endswith(".png")]
    assert {"model.png", "rock_field.png", "probes.png", "kirsch.png"} <= set(pngs)
    for f in pngs:
        path = run.out / f
        assert path.read_bytes()[:8] == PNG_MAGIC, f
        image = matplotlib.image.imread(path)
        assert image.ndim == 3 and image.shape[0] > 50 and image.shape[1] > 50, f
    assert {p.name for p in run.out.glob("*.png")} == set(pngs)


# --------------------------------------------------------------------------- headline numbers


def test_kirsch_matches_the_analytic_solution(runs):
    run = _ok(runs("kirsch"))
    wall = run.summary["validation"]["wall"]
    assert run.summary["validation"]["kind"] == "kirsch"
    assert wall["u_r_max_rel_error"] < 1e-4
    assert wall["sigma_tt_max_rel_error"] < 1e-3


def test_kirsch_wall_stresses_from_probes(runs):
    # Kirsch at the wall (r = a): sigma_tt = sx + sy - 2 (sx - sy) cos(2 theta).
    run = _ok(runs("kirsch"))
    sx, sy = -1.0e7, -2.0e7
    springline = run.probe_values("springline")[0]  # (5, 0): theta = 0, sigma_tt = syy
    crown = run.probe_values("crown")[0]  # (0, 5): theta = 90 deg, sigma_tt = sxx
    assert springline[5] == pytest.approx(sx + sy - 2 * (sx - sy), rel=1e-3)
    assert crown[4] == pytest.approx(sx + sy + 2 * (sx - sy), rel=1e-3)


def test_plate_is_uniaxial(runs):
    p, E = 5.0e7, 1.0e11
    run = _ok(example_run(runs, "plate"))
    v = run.probe_values("axis")
    y, uy, syy = v[:, 1], v[:, 3], v[:, 5]
    assert len(y) == 11
    np.testing.assert_allclose(uy, -p * y / E, rtol=1e-9, atol=1e-9 * p * y.max() / E)
    np.testing.assert_allclose(syy, -p, rtol=1e-6)


# --------------------------------------------------------------------------- CLI behaviour


def test_run_without_model_runs_the_papers_compression_test(runs):
    run = _ok(runs(None, *NO_OUTPUTS))
    summary = run.summary
    assert summary["status"] == "ok"
    assert summary["name"] == "compression"
    assert summary["converged"] is True and summary["iterations"] <= 6
    assert summary["validation"]["kind"] == "uniaxial"
    # the paper reports 0.02 %; the issue aims at 0.005 %
    assert summary["validation"]["mean_relative_error"] < 5e-5


def test_set_changes_the_result(runs):
    # The excavation-induced displacement scales with 1/E.
    base = _ok(runs("kirsch"))
    stiff = _ok(runs("kirsch", *NO_OUTPUTS, "--set", "materials.rock.E=2e10"))
    assert stiff.summary["status"] == "ok"
    u0, u1 = base.probe_values(), stiff.probe_values()
    wall = 0  # springline (5, 0), on the wall
    assert u0[wall, 2] < 0
    assert u1[wall, 2] == pytest.approx(0.5 * u0[wall, 2], rel=1e-8)
    np.testing.assert_allclose(u1[:, 2:4], 0.5 * u0[:, 2:4], rtol=1e-8, atol=1e-15)
    # stresses do not depend on E for this traction-free hole
    np.testing.assert_allclose(u1[:, 4:], u0[:, 4:], rtol=1e-8, atol=1e-2)
    assert stiff.summary["validation"]["wall"]["u_r_max_rel_error"] < 1e-4


def test_same_model_twice_gives_identical_probes(runs, tmp_path):
    first = _ok(example_run(runs, "plate"))
    again = _ok(_invoke(["plate", *NO_FIGURES], tmp_path / "again"))
    assert (again.out / "probes.csv").read_bytes() == (first.out / "probes.csv").read_bytes()
