"""Sweeps on a real LocalCluster (one worker process, shared by the module): a case's
results are bit-identical to the same case run alone, a failing case is recorded and
stops no other, seeds make a band, an interrupted sweep keeps its finished cases and
``--resume`` runs only the others."""

from __future__ import annotations

import json
import math
import os

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

import bemdem
from bemdem.cli import app
from bemdem.model.load import load_model
from bemdem.sweep import study
from bemdem.sweep.cases import expand
from bemdem.sweep.execute import ROW_FILE, Execution, connect
from bemdem.sweep.headline import headline

SETS = ["output.figures=false", "output.vtk=false"]
KIRSCH = {"insitu_stress.sxx": [-5e6, -1e7], "subdomains.rock.boundary.0.size": [1.0, 1e-3]}
RANDOM_BLOCK = {"subdomains.block.packing.kind": "random",
                "subdomains.block.packing.r_min": 0.02, "subdomains.block.packing.r_max": 0.03,
                "subdomains.block.quasi_static.ramp": 0.002,
                "subdomains.block.quasi_static.total": 0.004, "output.figures": False,
                "output.vtk": False}


@pytest.fixture(scope="module")
def conn():
    with connect(workers=1) as c:
        yield c


def _same(row: dict, expected: dict) -> None:
    """Every headline value of ``expected`` equal in ``row``, bit for bit (NaN as NaN)."""
    for key, value in expected.items():
        got = row[key]
        assert got == value or (math.isnan(got) and math.isnan(value)), (key, got, value)


def test_a_case_in_a_sweep_is_bit_identical_to_the_case_run_alone(conn, tmp_path):
    out = tmp_path / "s"
    df = bemdem.sweep("kirsch", KIRSCH, client=conn.client, overrides=SETS, out=out)
    assert len(df) == 4 and set(df.columns) >= {"case", "insitu_stress.sxx", "status",
                                                 "message", "seconds", "iterations"}
    cases = expand("kirsch", KIRSCH, sets=SETS)
    assert df["case"].tolist() == [c.id for c in cases]
    for case, row in zip(cases, df.to_dict("records"), strict=True):
        folder = out / "cases" / case.id
        if case.values["subdomains.rock.boundary.0.size"] == 1e-3:  # refused: memory
            assert row["status"] == "failed" and "memory" in row["message"]
            continue
        assert row["status"] == "ok" and row["seconds"] > 0
        alone = bemdem.run(load_model("kirsch", SETS + case.set_options()))
        _same(row, headline(alone.summary, alone.probes))
        assert "validation.wall.u_r_max_rel_error" in row and "probe.springline.0.uy" in row
        assert json.loads((folder / "summary.json").read_text())["status"] == "ok"
        cli_out = tmp_path / f"alone-{case.id}"
        args = ["run", "kirsch", "--quiet", "--out", str(cli_out)]
        for s in SETS + case.set_options():
            args += ["--set", s]
        assert CliRunner().invoke(app, args).exit_code == 0
        assert (folder / "probes.csv").read_bytes() == (cli_out / "probes.csv").read_bytes()
    back = pd.read_csv(out / "sweep.csv")
    num = [c for c in df.columns if c.startswith(("validation.", "probe."))]
    np.testing.assert_array_equal(back[num].to_numpy(float), df[num].to_numpy(float))
    assert (out / "sweep.png").stat().st_size > 0
    assert json.loads((out / "sweep.json").read_text())["cases"][0]["id"] == cases[0].id


@pytest.mark.slow  # the DEM's kernels compile in the worker when their cache is cold
def test_seeds_repeat_a_random_packing(conn, tmp_path):
    df = bemdem.sweep("dem_block", seeds=2, client=conn.client, overrides=RANDOM_BLOCK)
    assert df["seed"].tolist() == [0, 1] and (df["status"] == "ok").all()
    assert df["probe.axis.0.uy"].nunique() == 2  # two packings
    case = expand("dem_block", seeds=2, sets=RANDOM_BLOCK)[1]
    alone = bemdem.run(load_model("dem_block", {**RANDOM_BLOCK, **case.overrides}))
    _same(df.iloc[1].to_dict(), headline(alone.summary, alone.probes))
    from bemdem.sweep.figure import plot_sweep

    df2 = pd.concat([df.assign(thickness=1.0), df.assign(thickness=2.0)])
    assert plot_sweep(tmp_path / "band.png", df2, ["thickness"], "band") is not None


def test_an_interrupted_sweep_keeps_its_cases_and_resume_runs_the_others(conn, tmp_path,
                                                                         monkeypatch):
    out = tmp_path / "s"
    vary = {"insitu_stress.sxx": [-5e6, -1e7, -2e7]}
    done = study.SweepDisplay.done

    def stop_after_one(self, status, running):
        done(self, status, running)
        raise KeyboardInterrupt

    monkeypatch.setattr(study.SweepDisplay, "done", stop_after_one)
    with pytest.raises(KeyboardInterrupt):
        bemdem.sweep("kirsch", vary, client=conn.client, overrides=SETS, out=out)
    monkeypatch.undo()
    first = pd.read_csv(out / "sweep.csv")
    assert first["status"].tolist().count("ok") >= 1
    assert set(first["status"]) <= {"ok", "interrupted"}
    kept = {c: (out / "cases" / c / ROW_FILE).stat().st_mtime_ns
            for c in first.loc[first["status"] == "ok", "case"]}
    res = CliRunner().invoke(app, ["sweep", "--resume", str(out), "--scheduler",
                                   conn.client.scheduler.address, "--quiet"])
    assert res.exit_code == 0, res.output
    final = pd.read_csv(out / "sweep.csv")
    assert (final["status"] == "ok").all() and len(final) == 3
    for case, mtime in kept.items():  # not run again
        assert (out / "cases" / case / ROW_FILE).stat().st_mtime_ns == mtime
    res = CliRunner().invoke(app, ["sweep", "--resume", str(out), "--scheduler",
                                   "tcp://127.0.0.1:9"])
    assert res.exit_code == 0 and "3 of 3 cases finished" in res.output  # no cluster needed


def _die_once(marker):
    if not os.path.exists(marker):
        open(marker, "w").close()
        os._exit(1)
    return {"status": "ok", "message": None}


def _die_always():
    os._exit(1)


@pytest.mark.slow
def test_a_killed_worker_is_retried_once_then_the_case_is_lost(tmp_path):
    rows = {}
    with connect(workers=1) as c:
        for name, task, args in (("again", _die_once, (str(tmp_path / "m"),)),
                                 ("lost", _die_always, ())):
            ex = Execution(c.client)
            ex.futures[c.client.submit(task, *args, pure=False)] = name
            rows.update(ex.results())
    assert rows["again"]["status"] == "ok"
    assert rows["lost"]["status"] == "lost" and "died" in rows["lost"]["message"]
