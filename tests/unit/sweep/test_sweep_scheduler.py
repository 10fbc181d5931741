"""A sweep on an existing cluster: ``dask scheduler`` and ``dask worker`` started as
subprocesses and reached by ``bemdem sweep --scheduler`` give the results of the cases
run alone."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest
from typer.testing import CliRunner

import bemdem
from bemdem.cli import app
from bemdem.model.load import load_model
from bemdem.sweep.cases import expand
from bemdem.sweep.headline import headline

DASK = str(Path(sys.executable).with_name("dask"))
#: a coarse mesh: OpenBLAS factorises its small matrix on one thread in this process too, as
#: on the worker (whose BLAS runs on one thread); larger matrices agree to round-off only
#: unless the run alone has OPENBLAS_NUM_THREADS=1 as well (docs/sweep.md)
SETS = ["output.figures=false", "output.vtk=false", "subdomains.rock.boundary.0.size=1.0"]


@pytest.fixture(scope="module")
def address(tmp_path_factory):
    folder = tmp_path_factory.mktemp("dask")
    info = folder / "scheduler.json"
    common = ["--no-dashboard"]
    procs = [subprocess.Popen([DASK, "scheduler", "--port", "0", "--scheduler-file",
                               str(info), *common], cwd=folder, stdout=subprocess.DEVNULL,
                              stderr=subprocess.DEVNULL)]
    try:
        deadline = time.monotonic() + 60
        while not info.is_file() and time.monotonic() < deadline:
            time.sleep(0.1)
        assert info.is_file(), "the scheduler did not start"
        # no nanny, so that killing the worker ends it; the BLAS threads the nanny would set
        env = {**os.environ, "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1",
               "MKL_NUM_THREADS": "1"}
        procs.append(subprocess.Popen(
            [DASK, "worker", "--scheduler-file", str(info), "--no-nanny", "--nthreads", "1",
             *common], cwd=folder, env=env, stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL))
        yield json.loads(info.read_text())["address"]
    finally:
        for p in reversed(procs):
            p.kill()
            p.wait()


def test_a_sweep_on_a_separate_scheduler_and_worker_matches_the_cases_run_alone(address,
                                                                               tmp_path):
    out = tmp_path / "s"
    args = ["sweep", "kirsch", "--vary", "insitu_stress.sxx=[-5e6, -1e7]", "--out", str(out),
            "--scheduler", address]
    for s in SETS:
        args += ["--set", s]
    res = CliRunner().invoke(app, args)
    assert res.exit_code == 0, res.output
    assert f"on {address}" in res.output and "2 cases: 2 ok" in res.output
    df = pd.read_csv(out / "sweep.csv")
    for case, row in zip(expand("kirsch", {"insitu_stress.sxx": [-5e6, -1e7]}, sets=SETS),
                         df.to_dict("records"), strict=True):
        assert row["case"] == case.id and row["status"] == "ok"
        alone = bemdem.run(load_model("kirsch", SETS + case.set_options()))
        stored = json.loads((out / "cases" / case.id / "sweep_row.json").read_text())
        for key, value in headline(alone.summary, alone.probes).items():
            assert stored[key] == value or (math.isnan(stored[key]) and math.isnan(value)), key
