"""The Python API: ``bemdem.run(bemdem.load_model(...))`` returns in memory what ``bemdem
run`` writes.

Every built-in example (coarser discs and shorter protocols where the full one is slow)
runs once through the command line into a folder; the same model then runs through
``bemdem.run`` with and without a folder.  The Result's summary, probes, per-stage probes
and arrays must equal what the files hold, and a run without a folder writes nothing.
"""

from __future__ import annotations

import json

import meshio
import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

import bemdem
from bemdem.cli import app
from bemdem.errors import ModelError
from bemdem.model.load import list_examples

#: per example, overrides that keep it small (the answers are not what is tested here)
REDUCED = {
    "kirsch": [],
    "plate": [],
    "horseshoe": [],
    "dem_block": ["subdomains.block.packing.radius=0.025",
                  "subdomains.block.quasi_static.ramp=0.002",
                  "subdomains.block.quasi_static.total=0.004"],
    "demfem_column": [],
    "compression": [],
    "tunnel": ["subdomains.near.dem.packing.radius=0.1", "output.field=false",
               "subdomains.near.excavation.stages=[1.0, 0.5, 0.0]"],
}
NO_FIGURES = ["output.figures=false"]


def test_every_example_is_covered():
    assert {name for name, _ in list_examples()} == set(REDUCED)


def _cli(name, sets, out):
    args = ["run", name, "--out", str(out), "--quiet"]
    for s in sets:
        args += ["--set", s]
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 0, result.output
    return json.loads((out / "summary.json").read_text())


def _jsonable(d):
    """``d`` as summary.json holds it (NaN written as null)."""
    def plain(v):
        if isinstance(v, dict):
            return {k: plain(x) for k, x in v.items()}
        if isinstance(v, list | tuple):
            return [plain(x) for x in v]
        if isinstance(v, float) and v != v:
            return None
        return v
    return plain(json.loads(json.dumps(d, default=float)))


def _without_timings(summary: dict) -> dict:
    s = _jsonable(summary)
    for key in ("timings", "started", "versions"):
        s.pop(key, None)
    for sub in s.get("subdomains", {}).values():
        for key in ("timings", "condense_seconds"):
            sub.pop(key, None)
    s.pop("coupling", None)  # holds seconds per solve
    exc = s.get("excavation")
    if exc:
        for st in exc["stages"]:
            st.pop("seconds", None)
        exc.get("install", {}).pop("seconds", None)
    return s


def _csv(path) -> pd.DataFrame:
    return pd.read_csv(path, keep_default_na=True)


def _same_table(a: pd.DataFrame, b: pd.DataFrame):
    assert list(a.columns) == list(b.columns)
    assert a["probe"].tolist() == b["probe"].tolist()
    num = [c for c in a.columns if c != "probe"]
    np.testing.assert_allclose(a[num].to_numpy(float), b[num].to_numpy(float),
                               rtol=1e-9, atol=1e-300)


def _check_arrays(result, out, summary):
    for name, arrays in result.subdomains.items():
        if arrays.type == "bem":
            mesh = meshio.read(out / f"{name}_boundary.vtu")
            np.testing.assert_allclose(mesh.points[:, :2], arrays["traction_points"])
            np.testing.assert_allclose(mesh.point_data["traction"][:, :2], arrays["traction"])
            node = np.argmin(np.linalg.norm(
                arrays["nodes"][None] - arrays["traction_points"][:, None], axis=2), axis=1)
            np.testing.assert_allclose(mesh.point_data["displacement"][:, :2],
                                       arrays["u"][node])
            continue
        mesh = meshio.read(out / f"{name}_particles.vtu")
        np.testing.assert_allclose(mesh.points[:, :2], arrays["positions"])
        for key in ("displacement", "velocity"):
            np.testing.assert_allclose(mesh.point_data[key][:, :2], arrays[key])
        np.testing.assert_allclose(mesh.point_data["rotation"], arrays["rotation"])
        np.testing.assert_allclose(mesh.point_data["radius"], arrays["radius"])
        s = mesh.point_data["stress"].reshape(-1, 9)
        np.testing.assert_allclose(s[:, [0, 4, 1]], arrays["stress"], rtol=1e-9,
                                   atol=1e-9 * np.abs(arrays["stress"]).max())
        bonds = meshio.read(out / f"{name}_bonds.vtu")
        np.testing.assert_array_equal(bonds.cells_dict["line"], arrays["bonds"])
        np.testing.assert_array_equal(bonds.cell_data["state"][0], arrays["bond_state"])
        np.testing.assert_allclose(bonds.cell_data["normal_force"][0],
                                   arrays["bond_normal_force"])
        assert summary["subdomains"][name]["bonds"] == len(arrays["bonds"])
        if arrays.type == "dem_fem":
            fem = meshio.read(out / f"{name}_fem.vtu")
            np.testing.assert_allclose(fem.points[:, :2], arrays["fem_nodes"])
            np.testing.assert_allclose(fem.point_data["displacement"][:, :2],
                                       arrays["fem_displacement"])
            sig = fem.cell_data["stress"][0].reshape(-1, 9)
            np.testing.assert_allclose(sig[:, [0, 4, 1]], arrays["fem_stress"], rtol=1e-9,
                                       atol=1e-9 * np.abs(arrays["fem_stress"]).max())


def _same_json(a: dict, b: dict):
    """Equal as summary.json would hold them."""
    assert _jsonable(a) == _jsonable(b)


@pytest.mark.parametrize("name", sorted(REDUCED))
def test_result_reproduces_the_files_the_cli_writes(name, tmp_path, monkeypatch):
    """``bemdem.run(model)`` (no folder) against ``bemdem run`` of the same model."""
    sets = [*REDUCED[name], *NO_FIGURES]
    cli_out = tmp_path / "cli"
    summary = _cli(name, sets, cli_out)
    empty = tmp_path / "cwd"
    empty.mkdir()
    monkeypatch.chdir(empty)
    result = bemdem.run(bemdem.load_model(name, sets))
    assert isinstance(result, bemdem.Result) and result.ok, result.summary.get("message")
    assert list(empty.iterdir()) == [] and result.out is None
    assert result.summary["files"] == []
    mine, theirs = _without_timings(result.summary), _without_timings(summary)
    mine.pop("files"), theirs.pop("files")
    _same_json(mine, theirs)
    if (cli_out / "probes.csv").exists():
        _same_table(result.probes, _csv(cli_out / "probes.csv"))
    else:
        assert result.probes is None
    assert len(result.stages) == len((summary.get("excavation") or {}).get("stages", []))
    for stage in result.stages:
        path = cli_out / f"probes_stage{stage['stage']}.csv"
        assert path.exists() == (stage["probes"] is not None)
        if stage["probes"] is not None:
            _same_table(stage["probes"], _csv(path))
    assert set(result.subdomains) == set(summary["subdomains"])
    _check_arrays(result, cli_out, summary)


@pytest.mark.parametrize("name", ["kirsch", "demfem_column"])
def test_run_into_a_folder_writes_what_the_cli_writes(name, tmp_path):
    sets = [*REDUCED[name]]
    summary = _cli(name, sets, tmp_path / "cli")
    result = bemdem.run(bemdem.load_model(name, sets), out=tmp_path / "api")
    assert sorted(p.name for p in (tmp_path / "api").iterdir()) == sorted(
        p.name for p in (tmp_path / "cli").iterdir())
    assert result.summary["files"] == summary["files"]
    _same_json(_jsonable(result.summary),
               json.loads((tmp_path / "api" / "summary.json").read_text()))
    _same_table(result.probes, _csv(tmp_path / "api" / "probes.csv"))


def test_evaluate_matches_the_probes_and_is_nan_outside():
    result = bemdem.run(bemdem.load_model("kirsch", NO_FIGURES))
    pts = result.probes[["x", "y"]].to_numpy()
    u, s = result.evaluate(pts)
    np.testing.assert_allclose(u, result.probes[["ux", "uy"]].to_numpy(), rtol=1e-12)
    np.testing.assert_allclose(s, result.probes[["sxx", "syy", "sxy"]].to_numpy(),
                               rtol=1e-12, atol=1e-6)
    u0, s0 = result.evaluate([[0.0, 0.0]])  # inside the tunnel: no rock
    assert np.all(np.isnan(u0)) and np.all(np.isnan(s0))
    with pytest.raises(ValueError, match=r"\[n, 2\]"):
        result.evaluate([1.0, 2.0, 3.0])


def test_load_model_takes_a_dict_of_overrides_and_a_mapping():
    a = bemdem.load_model("kirsch", {"materials.rock.E": 3.0e10,
                                     "subdomains.rock.boundary.0.size": 0.5})
    b = bemdem.load_model("kirsch", ["materials.rock.E=3e10",
                                     "subdomains.rock.boundary.0.size=0.5"])
    assert a == b and float(a.materials["rock"].E) == 3.0e10
    c = bemdem.load_model(a.model_dump(mode="json"))
    assert c == a
    with pytest.raises(ModelError, match="materials.rock.E"):
        bemdem.load_model("kirsch", {"materials.rock.E": -1.0})


def test_events_follow_and_stop_a_run(tmp_path):
    from bemdem.runner import events as ev

    seen = []
    model = bemdem.load_model("compression", [*REDUCED["compression"], *NO_FIGURES])
    result = bemdem.run(model, on_event=seen.append)
    kinds = {type(e) for e in seen}
    assert {ev.PhaseStarted, ev.PhaseFinished, ev.CouplingIteration, ev.DemProgress} <= kinds
    its = [e for e in seen if isinstance(e, ev.CouplingIteration)]
    assert [e.iteration for e in its] == list(range(1, result.summary["iterations"] + 1))
    assert all(e.tolerance == pytest.approx(1e-4) for e in its)

    def stop(event):
        if isinstance(event, ev.CouplingIteration):
            raise bemdem.StopRun("enough")

    stopped = bemdem.run(model, out=tmp_path / "stopped", on_event=stop)
    assert stopped.status == "interrupted" and stopped.summary["message"] == "enough"
    written = json.loads((tmp_path / "stopped" / "summary.json").read_text())
    assert written["status"] == "interrupted"
