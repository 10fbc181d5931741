"""A run's headline results by model kind, the sweep's table and its figure (no
cluster)."""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd

from bemdem.sweep.cases import expand
from bemdem.sweep.execute import ROW_FILE
from bemdem.sweep.figure import plot_sweep, quantities
from bemdem.sweep.headline import headline
from bemdem.sweep.table import frame, stored_row

EXCAVATION = {
    "status": "ok",
    "subdomains": {"near": {"bonds_by_state": {"broken_tension": 3, "broken_shear": 1}}},
    "excavation": {
        "iterations_per_stage": [0, 7, 6],
        "stages": [{"wall": {"crown": 0.0, "crown_angle": 90.0}},
                   {"wall": {"crown": -1e-3, "crown_angle": 90.0, "invert": -1.1e-3}}],
        "grc": [{"stage": 0, "support": 1.0, "crown": 0.0},
                {"stage": 1, "support": 0.0, "crown": -1e-3}],
        "damage": {"max_depth": 0.25, "bonds": {"broken_tension": 3, "broken_shear": 1}},
    },
}


def test_headline_of_an_excavation():
    h = headline(EXCAVATION)
    assert h["iterations"] == 13.0
    assert h["wall.crown"] == -1e-3 and h["wall.invert"] == -1.1e-3
    assert "wall.crown_angle" not in h
    assert h["grc.1.support"] == 0.0 and h["grc.1.crown"] == -1e-3
    assert (h["damage.max_depth"], h["damage.broken_tension"], h["damage.broken_shear"]) == (
        0.25, 3.0, 1.0)
    assert "near.broken_tension" not in h  # the excavation's damage says it


def test_headline_of_validation_probes_and_a_dem_alone():
    probes = pd.DataFrame({"probe": ["a", "a", "b"], "x": [0, 1, 2], "y": [0, 0, 0],
                           "ux": [1.0, 2.0, 3.0], "uy": [0.0] * 3, "sxx": [0.0] * 3,
                           "syy": [0.0] * 3, "sxy": [0.0] * 3})
    h = headline({"iterations": 4, "validation": {"kind": "uniaxial",
                                                  "mean_relative_error": 1e-3},
                  "subdomains": {"block": {"bonds_by_state": {"broken_tension": 2,
                                                              "broken_shear": 0}}}}, probes)
    assert h["iterations"] == 4.0 and h["validation.mean_relative_error"] == 1e-3
    assert h["block.broken_tension"] == 2.0
    assert (h["probe.a.1.ux"], h["probe.b.0.ux"]) == (2.0, 3.0)
    assert math.isnan(headline({})["iterations"])


def test_the_table_and_a_row_read_back(tmp_path):
    cases = expand("kirsch", {"insitu_stress.sxx": [-5e6, -1e7]})
    df = frame(cases, {cases[0].id: {"status": "ok", "message": None, "seconds": 1.5,
                                     "iterations": math.nan, "wall.crown": -1e-3}})
    assert df["status"].tolist() == ["ok", "pending"]
    assert list(df.columns[:7]) == ["case", "index", "insitu_stress.sxx", "status",
                                    "message", "seconds", "iterations"]
    folder = tmp_path / "c"
    folder.mkdir()
    (folder / "summary.json").write_text(json.dumps({"status": "running"}))
    assert stored_row(folder) is None  # not finished: run again
    (folder / "summary.json").write_text(json.dumps({**EXCAVATION,
                                                     "timings": {"total": 2.0}}))
    assert stored_row(folder)["wall.crown"] == -1e-3  # no row file: from the summary
    (folder / ROW_FILE).write_text(json.dumps({"status": "ok", "wall.crown": 0.1 + 0.2}))
    assert stored_row(folder)["wall.crown"] == 0.1 + 0.2


def test_the_figure_has_a_line_per_other_value_and_seeds_as_a_band(tmp_path):
    rng = np.random.default_rng(1)
    rows = [{"status": "ok", "K0": k0, "depth": d, "seed": s,
             "wall.crown": -1e-3 * d * (1 + k0) * (1 + 0.05 * rng.standard_normal()),
             "iterations": 7.0}
            for k0 in (0.5, 1.0, 1.5) for d in (100, 200) for s in range(3)]
    rows.append({"status": "failed", "K0": 2.0, "depth": 100, "seed": 0})
    df = pd.DataFrame(rows)
    assert quantities(df)[0] == "wall.crown"
    assert plot_sweep(tmp_path / "f.png", df, ["K0", "depth"], "t").stat().st_size > 0
    assert plot_sweep(tmp_path / "g.png", df[df.status == "failed"], ["K0"], "t") is None
