"""The run wing's small pieces, without a solver: the writer, the reporter, the console
printer and the kinds registry."""

from __future__ import annotations

import io

import pytest
from rich.console import Console

from bemdem.errors import ModelError
from bemdem.runner import events as ev
from bemdem.runner.kinds import BEM, DEM, DEM_FEM, KINDS, kind_of
from bemdem.runner.outputs import Outputs
from bemdem.runner.progress import ConsolePrinter, Reporter


def test_outputs_without_a_folder_write_nothing():
    calls = []
    out = Outputs(None)
    assert not out.enabled and not out.vtk and not out.figures
    assert out.write("a.csv", calls.append) is None
    out.json("summary.json", {"a": 1})
    assert calls == [] and out.files == []


def test_outputs_record_what_they_write_and_skip_what_the_model_turns_off(tmp_path):
    out = Outputs(tmp_path / "new", vtk=False, figures=True)
    assert (tmp_path / "new").is_dir()
    assert out.write("a.csv", lambda p: p.write_text("x") and p) == "a.csv"
    assert out.write("b.vtu", lambda p: p.write_text("x") and p, "vtk") is None
    assert out.write("c.png", lambda p: None, "figure") is None  # nothing to draw
    assert out.files == ["a.csv"] and not (tmp_path / "new" / "b.vtu").exists()
    out.rows("t.csv", [{"k": 1, "v": 2.5}, {"k": 2, "v": 3.5}])
    assert (tmp_path / "new" / "t.csv").read_text().splitlines() == ["k,v", "1,2.5", "2,3.5"]


def test_outputs_refuse_a_file_as_folder(tmp_path):
    f = tmp_path / "file"
    f.write_text("x")
    with pytest.raises(ModelError, match="not a folder"):
        Outputs(f)


def test_reporter_times_phases_and_emits_in_order():
    seen = []
    rep = Reporter([seen.append, None])
    with rep.phase("build", "building"):
        rep.note("hello")
    with rep.phase("build", "again"):
        pass
    assert [type(e) for e in seen] == [ev.PhaseStarted, ev.Note, ev.PhaseFinished,
                                       ev.PhaseStarted, ev.PhaseFinished]
    assert rep.timings["build"] == pytest.approx(seen[2].seconds + seen[4].seconds)


def test_stop_run_raised_by_a_subscriber_reaches_the_caller():
    def stop(event):
        raise ev.StopRun("enough")

    with pytest.raises(ev.StopRun, match="enough"):
        Reporter([stop]).dem_progress(1e-5)({"time": 0.1, "step": 10,
                                             "unbalanced_ratio": 1e-3})


def test_coupling_progress_turns_dicts_into_typed_events():
    seen = []
    cb = Reporter([seen.append]).coupling_progress(1e-4)
    cb({"event": "solve", "iteration": 1, "partner": "upper", "seconds": 0.5})
    cb({"event": "iteration", "iteration": 1, "residual": 0.3, "force_residual": 0.0,
        "tolerance": 1e-4})
    assert seen == [ev.PartnerSolved(1, "upper", 0.5),
                    ev.CouplingIteration(1, 0.3, 1e-4, 0.0)]


def test_console_printer_writes_plain_unwrapped_lines_to_a_pipe():
    buf = io.StringIO()
    printer = ConsolePrinter(Console(file=buf, width=40, force_terminal=False), interval=0)
    long = "a note that is much longer than forty characters, to be kept on one line"
    for e in (ev.PhaseStarted("coupling", "iterating"), ev.Note(long),
              ev.StageStarted(0, 5, 1.0),
              ev.CouplingIteration(3, 2.5e-5, 1e-4),
              ev.DemProgress(0.01, 200, 3e-4, target=1e-5),
              ev.PhaseFinished("coupling", "iterating", 1.5)):
        printer(e)
    lines = buf.getvalue().splitlines()
    assert lines[0] == "start iterating"
    assert long in lines
    assert "  iteration 3: residual (eq. 24) 2.5e-05 (tolerance 0.0001)" in lines
    assert any("stage 1 of 5" in ln and "unbalanced ratio 0.0003 (target 1e-05)" in ln
               for ln in lines)
    assert lines[-1] == "done iterating (1.50 s)"
    assert "\x1b" not in buf.getvalue()  # no terminal codes in a file


def test_kinds_are_registered_by_type():
    assert KINDS == {"bem": BEM, "dem": DEM, "dem_fem": DEM_FEM}
    with pytest.raises(TypeError, match="not a built subdomain"):
        kind_of(object())
