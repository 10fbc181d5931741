"""``bemdem lab`` on the built-in ``dem_block`` example: files, table, exit codes."""

import json

import pandas as pd
import pytest
from typer.testing import CliRunner

from bemdem.cli import app
from bemdem.laboratory import COLUMNS

runner = CliRunner()
BRITTLE = ["--set", "subdomains.block.bonds.tensile_strength=5e7",
           "--set", "subdomains.block.bonds.shear_strength=1.5e8"]


def test_lab_ucs_writes_its_files(tmp_path):
    out = tmp_path / "ucs"
    res = runner.invoke(app, ["lab", "ucs", "dem_block", "--subdomain", "block", "--width",
                              "10", "--threads", "1", "--out", str(out), *BRITTLE])
    assert res.exit_code == 0, res.output
    assert "peak stress (MPa)" in res.output
    assert sorted(p.name for p in out.iterdir()) == ["lab.csv", "lab.json", "lab.png",
                                                      "lab_damage.png"]
    s = json.loads((out / "lab.json").read_text())
    for key in ("test", "peak_stress", "E", "nu", "crack_initiation", "bonds_broken",
                "loading_rate", "specimen", "confinement"):
        assert key in s
    assert s["test"] == "ucs" and s["peak_stress"] > 0 and s["confinement"] is None
    curve = pd.read_csv(out / "lab.csv")
    assert list(curve.columns) == list(COLUMNS) and len(curve) == s["records"]


@pytest.mark.parametrize("args,needle", [
    (["lab", "shear", "dem_block", "--subdomain", "block"], "TEST"),
    (["lab", "ucs", "dem_block", "--subdomain", "rock"], "--subdomain"),
    (["lab", "ucs", "kirsch", "--subdomain", "rock"], "dem or dem_fem"),
    (["lab", "ucs", "dem_block", "--subdomain", "block", "--confinement", "1e6"],
     "--confinement"),
    (["lab", "ucs", "dem_block", "--subdomain", "block", "--width", "-3"], "--width"),
])
def test_lab_bad_input_exits_2_without_traceback(args, needle, tmp_path):
    res = runner.invoke(app, [*args, "--out", str(tmp_path / "x")])
    assert res.exit_code == 2
    assert needle in res.output and "Traceback" not in res.output
    assert not (tmp_path / "x").exists()
