"""The output folder's policy (README, *Outputs*): one run at a time (the lock), another
run's results refused unless overwritten, and then only what its summary listed removed;
the summary written first as ``running``; the status of a DEM at rest."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

import bemdem
from bemdem.errors import ModelError
from bemdem.runner import events as ev
from bemdem.runner.kinds import _in_equilibrium
from bemdem.runner.outputs import LOCK, Outputs

FAST = ["output.vtk=false", "output.figures=false", "output.field=false"]


def _dead_pid() -> int:
    p = subprocess.Popen([sys.executable, "-c", "pass"])
    p.wait()
    return p.pid


def test_the_lock_holds_the_pid_refuses_a_second_run_and_goes_at_the_end(tmp_path):
    a, b = Outputs(tmp_path), Outputs(tmp_path)
    a.lock()
    assert (tmp_path / LOCK).read_text().split() == [str(os.getpid())]
    with pytest.raises(ModelError, match=rf"another bemdem run \(pid {os.getpid()}\)"):
        b.lock()
    a.unlock()
    assert not (tmp_path / LOCK).exists()
    b.lock()
    b.unlock()
    assert list(tmp_path.iterdir()) == []


def test_a_stale_lock_is_taken_over(tmp_path):
    (tmp_path / LOCK).write_text(f"{_dead_pid()}\n")
    out = Outputs(tmp_path)
    out.lock()
    assert (tmp_path / LOCK).read_text().split() == [str(os.getpid())]
    out.unlock()


def test_no_folder_no_lock(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    out = Outputs(None)
    out.lock()
    out.unlock()
    assert out.previous() is None and out.clear({"files": ["x"]}) == []
    assert list(tmp_path.iterdir()) == []


def test_a_run_refuses_a_folder_another_run_is_writing(tmp_path):
    holder = Outputs(tmp_path)
    holder.lock()
    model = bemdem.load_model("plate", FAST)
    with pytest.raises(ModelError, match="another bemdem run"):
        bemdem.run(model, out=tmp_path)
    assert [p.name for p in tmp_path.iterdir()] == [LOCK]  # nothing written
    holder.unlock()


def test_the_summary_is_written_first_as_running_with_the_folder_locked(tmp_path):
    seen = []

    def look(event):
        if isinstance(event, ev.PhaseStarted) and not seen:
            seen.append((json.loads((tmp_path / "summary.json").read_text())["status"],
                         (tmp_path / LOCK).read_text().strip()))

    result = bemdem.run(bemdem.load_model("plate", FAST), out=tmp_path, on_event=look)
    assert seen == [("running", str(os.getpid()))]
    assert result.status == "ok"
    assert json.loads((tmp_path / "summary.json").read_text())["status"] == "ok"
    assert not (tmp_path / LOCK).exists()


def test_another_runs_results_are_refused_and_overwritten_listed_files_only(tmp_path):
    model = bemdem.load_model("plate", FAST)
    first = bemdem.run(model, out=tmp_path)
    # what the earlier run listed (and a name that would leave the folder), beside
    # files that are not its own
    (tmp_path / "old_stage.csv").write_text("old\n")
    (tmp_path / "mine.txt").write_text("keep\n")
    (tmp_path.parent / "outside.txt").write_text("keep\n")
    (tmp_path / "state").mkdir()
    (tmp_path / "state" / "stages.json").write_text("{}")
    (tmp_path / "state" / "notes.txt").write_text("keep\n")
    summary = json.loads((tmp_path / "summary.json").read_text())
    summary["files"] += ["old_stage.csv", "../outside.txt", "/etc/hostname"]
    (tmp_path / "summary.json").write_text(json.dumps(summary))
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir() if p.is_file()}
    with pytest.raises(ModelError, match="--overwrite"):
        bemdem.run(model, out=tmp_path)
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir() if p.is_file()} == before
    again = bemdem.run(model, out=tmp_path, overwrite=True)
    assert again.status == "ok" and again.summary["files"] == first.summary["files"]
    names = {p.name for p in tmp_path.iterdir()}
    assert "old_stage.csv" not in names and {"mine.txt", "summary.json", "probes.csv"} <= names
    assert (tmp_path.parent / "outside.txt").exists()
    assert sorted(p.name for p in (tmp_path / "state").iterdir()) == ["notes.txt"]


def test_overwrite_and_resume_exclude_each_other(tmp_path):
    with pytest.raises(ModelError, match="give one of them"):
        bemdem.run(bemdem.load_model("tunnel"), out=tmp_path, resume=True, overwrite=True)


def test_resume_of_a_model_without_excavation_writes_nothing(tmp_path):
    bemdem.run(bemdem.load_model("plate", FAST), out=tmp_path)
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir()}
    with pytest.raises(ModelError, match="staged excavation"):
        bemdem.run(bemdem.load_model("plate", FAST), out=tmp_path, resume=True)
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir()} == before


@pytest.mark.parametrize("ratio,kinetic,strain,expected", [
    (1e-6, 1e-4, 1.0, True),
    (1e-6, 0.0, 0.0, True),      # unloaded and still
    (1e-6, 0.5, 1.0, False),     # balanced for an instant but moving fast
    (1e-2, 0.0, 1.0, False),     # unbalanced
])
def test_in_equilibrium_needs_the_ratio_and_rest(ratio, kinetic, strain, expected):
    last = {"unbalanced_ratio": ratio, "kinetic_energy": kinetic, "strain_energy": strain}
    assert _in_equilibrium(last) is expected
