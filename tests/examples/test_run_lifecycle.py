"""A run's life through the command line: interrupted (Ctrl-C), resumed, finished, not
converged, refused (issue "Nothing lost, nothing silent").  Small models: the tunnel with
discs of a / 20 in three stages (about 10 s), the plate."""

from __future__ import annotations

import json
import re

from typer.testing import CliRunner

from bemdem.cli import app

SMALL = ["subdomains.near.dem.packing.radius=0.1", "output.vtk=false",
         "output.figures=false", "subdomains.near.excavation.stages=[1.0, 0.5, 0.0]"]


def _cli(*args, sets=()):
    argv = list(args)
    for s in sets:
        argv += ["--set", s]
    return CliRunner().invoke(app, argv)


def _summary(folder):
    return json.loads((folder / "summary.json").read_text())


def _files(folder):
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*"))
            if p.is_file()}


def test_ctrl_c_keeps_everything_and_resume_finishes_then_leaves_the_run_alone(
        tmp_path, monkeypatch):
    import bemdem.runner.excavation as exc

    real, calls = exc.wall_record, []

    def interrupted(setup):
        calls.append(1)
        if len(calls) == 3:  # during stage 2, after stages 0 and 1 were saved
            raise KeyboardInterrupt
        return real(setup)

    monkeypatch.setattr(exc, "wall_record", interrupted)
    out = tmp_path / "T"
    r = _cli("run", "tunnel", "--quiet", "--out", str(out), sets=SMALL)
    monkeypatch.setattr(exc, "wall_record", real)
    assert r.exit_code == 130, r.output
    assert "Traceback" not in r.output
    lines = [ln for ln in r.output.splitlines() if ln.strip()]
    assert len(lines) == 1 and "interrupted" in lines[0]
    assert f"bemdem run --resume {out}" in lines[0]
    s = _summary(out)
    assert s["status"] == "interrupted"
    assert [st["stage"] for st in s["excavation"]["stages"]] == [0, 1]  # kept
    for f in ("probes_stage0.csv", "probes_stage1.csv", "ground_reaction.csv"):
        assert (out / f).is_file() and f in s["files"]
    assert not (out / ".bemdem.lock").exists()
    saved = json.loads((out / "state" / "stages.json").read_text())
    assert [st["stage"] for st in saved["stages"]] == [0, 1]

    r = _cli("run", "--quiet", "--resume", str(out))
    assert r.exit_code == 0, r.output
    s = _summary(out)
    assert s["status"] == "ok" and s["converged"] is True
    assert [g["stage"] for g in s["excavation"]["grc"]] == [0, 1, 2]
    # the stages written before the interruption are still listed
    for f in ("probes_stage0.csv", "probes_stage1.csv", "probes_stage2.csv", "probes.csv"):
        assert f in s["files"]

    # finished: reported, exit 0, every file byte for byte as it was
    before = _files(out)
    r = _cli("run", "--resume", str(out))
    assert r.exit_code == 0, r.output
    assert "finished" in r.output and "nothing to resume" in r.output
    assert _files(out) == before

    # and a new run there is refused without --overwrite
    r = _cli("run", "tunnel", "--quiet", "--out", str(out), sets=SMALL)
    assert r.exit_code == 2 and "--overwrite" in r.output, r.output
    assert _files(out) == before


def test_a_stage_that_does_not_converge_stops_the_run_and_can_be_resumed(tmp_path):
    out = tmp_path / "T"
    limit = ["coupling.max_iterations=3"]
    r = _cli("run", "tunnel", "--out", str(out), sets=[*SMALL, *limit])
    assert r.exit_code == 3, r.output
    s = _summary(out)
    assert s["status"] == "not_converged" and s["converged"] is False
    stages = s["excavation"]["stages"]
    assert [st["stage"] for st in stages] == [0, 1]  # stopped at stage 1
    assert not stages[-1]["converged"] and stages[-1]["iterations"] == 3
    assert "stage 1 did not converge in 3 iterations (limit 3 per stage)" in s["message"]
    assert "validation" not in s  # no comparison with Kirsch of a half-released opening
    assert "stage 1 did not converge in 3 iterations" in r.output
    assert not re.search(r"status\W+ok\b", r.output)  # the console says not_converged
    assert "not_converged" in r.output
    saved = json.loads((out / "state" / "stages.json").read_text())
    assert [st["stage"] for st in saved["stages"]] == [0]  # the last converged stage

    r = _cli("run", "tunnel", "--quiet", "--resume", str(out),
             sets=[*SMALL, "coupling.max_iterations=50"])
    assert r.exit_code == 0, r.output
    s = _summary(out)
    assert s["status"] == "ok" and s["converged"] is True
    assert [st["stage"] for st in s["excavation"]["stages"]] == [0, 1, 2]
    assert all(st["converged"] for st in s["excavation"]["stages"])


def test_ctrl_c_in_a_run_without_stages_keeps_its_results(tmp_path, monkeypatch):
    import bemdem.runner.pipeline as pipeline

    def interrupt(ctx):
        raise KeyboardInterrupt

    phases = list(pipeline.PHASES)
    phases[phases.index(pipeline.validate_phase)] = interrupt
    monkeypatch.setattr(pipeline, "PHASES", tuple(phases))
    out = tmp_path / "K"
    r = _cli("run", "kirsch", "--quiet", "--out", str(out),
             sets=["output.vtk=false", "output.figures=false"])
    assert r.exit_code == 130 and "Traceback" not in r.output, r.output
    assert len([ln for ln in r.output.splitlines() if ln.strip()]) == 1
    assert "--resume" not in r.output
    s = _summary(out)
    assert s["status"] == "interrupted" and "probes.csv" in s["files"]
    assert (out / "probes.csv").is_file() and not (out / ".bemdem.lock").exists()


def test_cli_overwrite_replaces_a_run(tmp_path):
    out = tmp_path / "P"
    sets = ["output.vtk=false", "output.figures=false"]
    assert _cli("run", "plate", "--quiet", "--out", str(out), sets=sets).exit_code == 0
    r = _cli("run", "plate", "--quiet", "--out", str(out), sets=sets)
    assert r.exit_code == 2 and "holds the results of another run" in r.output
    r = _cli("run", "plate", "--quiet", "--overwrite", "--out", str(out), sets=sets)
    assert r.exit_code == 0, r.output
    r = _cli("run", "--overwrite", "--resume", str(out))
    assert r.exit_code == 2


def test_a_coupled_run_that_does_not_converge_says_so(tmp_path):
    import bemdem

    res = bemdem.run(bemdem.load_model("compression", ["coupling.max_iterations=1",
                                                       "output.figures=false"]))
    assert res.status == "not_converged" and not res.ok
    assert res.summary["converged"] is False
    assert res.summary["message"] == "the coupling did not converge in 1 iterations (limit 1)"
