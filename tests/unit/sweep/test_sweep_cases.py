"""The cases of a sweep: expansion, validation before any run, ids, seeds; the refusals
that come before any case runs (no cluster is started here)."""

from __future__ import annotations

import time

import pytest
from typer.testing import CliRunner

from bemdem.cli import app
from bemdem.errors import ModelError
from bemdem.model.load import load_model
from bemdem.sweep.cases import case_id, expand, parse_vary, random_seeds
from bemdem.sweep.execute import connect
from bemdem.sweep.study import sweep

RANDOM_BLOCK = {"subdomains.block.packing.kind": "random",
                "subdomains.block.packing.r_min": 0.02,
                "subdomains.block.packing.r_max": 0.03}


def test_product_zip_and_labels():
    cases = expand("kirsch", {"insitu_stress.sxx": [-5e6, -1e7], "thickness": [1.0, 2.0]})
    assert [tuple(c.values.values()) for c in cases] == [
        (-5e6, 1.0), (-5e6, 2.0), (-1e7, 1.0), (-1e7, 2.0)]
    assert list(cases[0].values) == ["insitu_stress.sxx", "thickness"]
    zipped = expand("kirsch", {"insitu_stress.sxx": [-5e6, -1e7], "thickness": [1.0, 2.0]},
                    zip_=True)
    assert [c.values["thickness"] for c in zipped] == [1.0, 2.0]
    assert zipped[1].label() == "case 1 (insitu_stress.sxx=-10000000.0, thickness=2.0)"
    assert zipped[1].model.insitu_stress.sxx == -1e7 and zipped[1].model.thickness == 2.0


def test_a_case_resolves_as_run_with_set_does():
    sets = ["output.figures=false"]
    case = expand("kirsch", {"insitu_stress.sxx": [-5e6]}, sets=sets)[0]
    alone = load_model("kirsch", sets + case.set_options())
    assert case.model == alone and case.id == case_id(alone)
    assert len(case.id) == 12


def test_ids_differ_by_model_and_duplicates_are_refused():
    a, b = expand("kirsch", {"insitu_stress.sxx": [-5e6, -6e6]})
    assert a.id != b.id
    with pytest.raises(ModelError, match="case 1 .* is the same model as case 0"):
        expand("kirsch", {"insitu_stress.sxx": [-5e6, -5e6]})


def test_parse_vary_reads_yaml_lists():
    assert parse_vary(["insitu_stress.sxx=[-5e6, -1e7]", "a.b=[[1, 0], [1, 0.5, 0]]"]) == {
        "insitu_stress.sxx": [-5e6, -1e7], "a.b": [[1, 0], [1, 0.5, 0]]}
    for bad, match in (("nokey", "KEY=\\[v1"), ("=[1]", "KEY=\\[v1"), ("a..b=[1]", "dotted")):
        with pytest.raises(ModelError, match=match):
            parse_vary([bad])
    with pytest.raises(ModelError, match="given twice"):
        parse_vary(["a=[1]", "a=[2]"])


@pytest.mark.parametrize("vary, match", [
    ({"insitu_stress.sxx": [-5e6, "abc"]},
     r"(?s)case 1 \(insitu_stress.sxx=\"abc\"\).*insitu_stress.sxx: must be a number"),
    ({"insitu_stress.sxz": [1.0]}, r"(?s)case 0 .*insitu_stress.sxz: unknown key"),
    ({"insitu_stress.sxx": 5.0}, "must be a list"),
    ({"insitu_stress.sxx": []}, "no values"),
])
def test_a_bad_case_is_named_before_any_run(vary, match):
    with pytest.raises(ModelError, match=match):
        expand("kirsch", vary)


def test_zip_lists_of_different_lengths_are_refused():
    with pytest.raises(ModelError, match=r"same length \(insitu_stress.sxx: 2, thickness: 3\)"):
        expand("kirsch", {"insitu_stress.sxx": [-5e6, -1e7], "thickness": [1, 2, 3]}, zip_=True)


def test_seeds_offset_every_random_seed():
    sets = {**RANDOM_BLOCK, "subdomains.block.packing.seed": 7}
    cases = expand("dem_block", {"thickness": [1.0, 2.0]}, seeds=3, sets=sets)
    assert [(c.values["thickness"], c.seed) for c in cases] == [
        (1.0, 0), (1.0, 1), (1.0, 2), (2.0, 0), (2.0, 1), (2.0, 2)]
    assert [c.model.subdomains["block"].packing.seed for c in cases[:3]] == [7, 8, 9]
    assert random_seeds(cases[0].model) == {"subdomains.block.packing.seed": 7}
    assert len({c.id for c in cases}) == 6


def test_seeds_without_a_random_part_are_refused():
    with pytest.raises(ModelError, match="no random part to seed"):
        expand("kirsch", {"insitu_stress.sxx": [-5e6]}, seeds=2)
    with pytest.raises(ModelError, match="at least 1"):
        expand("dem_block", seeds=0, sets=RANDOM_BLOCK)


def test_a_key_set_and_varied_is_refused():
    with pytest.raises(ModelError, match="both set"):
        expand("kirsch", {"thickness": [1.0]}, sets=["thickness=2"])


def test_an_unreachable_scheduler_is_a_clear_error_within_seconds():
    t0 = time.perf_counter()
    with pytest.raises(ModelError, match="cannot reach a Dask scheduler"):
        with connect("tcp://127.0.0.1:9", timeout=1.0):
            pass
    assert time.perf_counter() - t0 < 30  # tells a refusal from a hang
    with pytest.raises(ModelError, match="--workers"):
        with connect(workers=0):
            pass


def test_folder_refusals_come_before_any_run(tmp_path):
    (tmp_path / "busy").mkdir()
    (tmp_path / "busy" / "x.txt").write_text("x")
    with pytest.raises(ModelError, match="not empty"):
        sweep("kirsch", {"thickness": [1.0]}, out=tmp_path / "busy")
    with pytest.raises(ModelError, match="no sweep there"):
        sweep(out=tmp_path / "busy", resume=True)
    with pytest.raises(ModelError, match="give no MODEL"):
        sweep("kirsch", out=tmp_path / "busy", resume=True)


def test_cli_refusals_exit_2_without_traceback(tmp_path):
    runner = CliRunner()
    res = runner.invoke(app, ["sweep", "kirsch", "--vary", "insitu_stress.sxx=[-5e6, abc]",
                              "--out", str(tmp_path / "s")])
    assert res.exit_code == 2, res.output
    assert "case 1" in res.output and "Traceback" not in res.output
    res = runner.invoke(app, ["sweep", "kirsch", "--vary", "thickness=[1, 2]", "--vary",
                              "insitu_stress.sxx=[-5e6]", "--zip", "--out", str(tmp_path / "s")])
    assert res.exit_code == 2 and "same length" in res.output
    assert not (tmp_path / "s").exists()
