"""Limits that hold on the machine, and notes that are not silent (the issue "Nothing lost,
nothing silent", items 8 and 10): a model estimated to need more memory than the machine
has is refused before anything is built (``--force`` goes on); notes reach the console;
messages name key paths, not the functions that raised them."""

from __future__ import annotations

import json
import time
from pathlib import Path

import pytest
from typer.testing import CliRunner

import bemdem
import bemdem.runner.build as rb
import bemdem.runner.pipeline  # noqa: F401  (imported before the timed refusals)
from bemdem.cli import app
from bemdem.errors import ModelError
from bemdem.model.load import list_examples, load_model
from bemdem.runner import events as ev

GB = 10**9
QUIET = ["output.vtk=false", "output.figures=false", "output.field=false"]


def _cli(*args: str):
    return CliRunner().invoke(app, list(args))


def _refused(result, *fragments: str) -> None:
    assert result.exit_code == 2, result.output
    for fragment in fragments:
        assert fragment in result.stderr, f"{fragment!r} not in:\n{result.stderr}"
    assert "Traceback" not in result.output and "internal error" not in result.stderr


@pytest.fixture
def machine_16gb(monkeypatch):
    """A machine with 16 GB available, whatever this one has."""
    monkeypatch.setattr(rb, "available_memory", lambda: 16 * GB)


@pytest.fixture
def nothing_built(monkeypatch):
    """Fail if a subdomain is built: the refusal must come first."""
    def built(*args, **kwargs):
        raise AssertionError("a subdomain was built before the model was refused")

    monkeypatch.setattr(rb, "build_regions", built)
    monkeypatch.setattr(rb, "build_dems", built)


# --------------------------------------------------------------------------- 8. memory

@pytest.mark.parametrize("command", ["check", "run"])
def test_tiny_bem_elements_are_refused_quickly(tmp_path, machine_16gb, nothing_built,
                                               command):
    """Size 1.5e-4 on `plate` ended in MemoryError (47.7 GiB for one matrix)."""
    args = [command, "plate", "--set", "subdomains.plate.boundary.0.size=1.5e-4"]
    if command == "run":
        args += ["--out", str(tmp_path / "out"), "--quiet"]
    t0 = time.perf_counter()
    result = _cli(*args)
    # nothing_built guards the point (refused before building); this bound only tells a
    # refusal from a build of minutes, loose enough for a busy machine
    assert time.perf_counter() - t0 < 30.0
    _refused(result, "subdomains.plate.boundary.0.size: subdomain 'plate' needs about "
             "205 GB of memory", "40004 nodes",
             "16 GB the machine has available", "--force")


@pytest.mark.parametrize("command", ["check", "run"])
def test_tiny_discs_are_refused_quickly(tmp_path, machine_16gb, nothing_built, command):
    """A radius of 6.2e-5 (1.9e7 discs) took 7.7 GB in `check` alone."""
    args = [command, "dem_block", "--set", "subdomains.block.packing.radius=6.2e-5"]
    if command == "run":
        args += ["--out", str(tmp_path / "out"), "--quiet"]
    t0 = time.perf_counter()
    result = _cli(*args)
    # nothing_built guards the point (refused before building); this bound only tells a
    # refusal from a build of minutes, loose enough for a busy machine
    assert time.perf_counter() - t0 < 30.0
    _refused(result, "subdomains.block.packing.radius: subdomain 'block' needs about "
             "22.2 GB of memory",
             "1.88e+07 discs", "16 GB the machine has available")


def test_random_packing_is_estimated_with_its_packing_fraction(machine_16gb):
    m = load_model("dem_block", ["subdomains.block.packing={kind: random, r_min: 2.0e-5, "
                                 "r_max: 4.0e-5}"])
    (est,) = rb.estimate_resources(m)
    n = 0.85 * 0.25 / (3.141592653589793 * (4 + 8 + 16) / 3 * 1e-10)
    assert f"about {n:.3g} discs" in est.what
    with pytest.raises(ModelError,
                       match="subdomains.block.packing.r_min: subdomain 'block' needs about"):
        rb.check_resources(m)


def test_the_whole_model_counts(monkeypatch):
    """Two subdomains under the limit each but not together: the larger is named."""
    m = load_model("compression")
    est = {e.name: e.bytes for e in rb.estimate_resources(m)}
    avail = int(max(est.values()) / 0.8) + 1  # each alone would fit
    with pytest.raises(ModelError, match=r"subdomains.upper.boundary.0.size: subdomain "
                       r"'upper' .* for the whole model"):
        rb.check_resources(m, available=avail)


def test_force_goes_on_past_the_limit(tmp_path, monkeypatch):
    monkeypatch.setattr(rb, "available_memory", lambda: 10**6)  # 1 MB: plate needs ~2 MB
    _refused(_cli("check", "plate"),
             "subdomains.plate.boundary.0.size: subdomain 'plate' needs about 1.86 MB")
    result = _cli("check", "plate", "--force")
    assert result.exit_code == 0, result.output
    assert "going on (--force)" in result.stdout
    m = load_model("plate", QUIET)
    with pytest.raises(ModelError, match="needs about"):
        bemdem.run(m)
    res = bemdem.run(m, force=True)
    assert res.summary["status"] == "ok"
    assert any("going on (--force)" in n for n in res.summary["notes"])


@pytest.mark.parametrize("name", [n for n, _ in list_examples()])
def test_builtin_examples_are_within_the_limits(name):
    """Every example needs well under what a laptop has, with no note from the check."""
    m = load_model(name)
    assert sum(e.bytes for e in rb.estimate_resources(m)) < 50e6
    assert rb.check_resources(m, available=GB) == []


def test_available_memory_falls_back_to_sysconf(monkeypatch):
    import builtins

    real_open = builtins.open

    def no_proc(file, *args, **kwargs):
        if str(file) == "/proc/meminfo":
            raise FileNotFoundError(file)
        return real_open(file, *args, **kwargs)

    monkeypatch.setattr(builtins, "open", no_proc)
    assert rb.available_memory() > 0


# --------------------------------------------------------------------------- 10. notes

AUTO_SIZE = "subdomains.plate.boundary.0.size=null"  # the builder chooses: a note


def test_notes_are_printed_by_a_run_and_not_by_a_quiet_one(tmp_path):
    result = _cli("run", "plate", "--set", AUTO_SIZE, *sum((["--set", s] for s in QUIET), []),
                  "--out", str(tmp_path / "a"))
    assert result.exit_code == 0, result.output
    assert "note: plate: subdomains.plate.boundary.0: element size chosen as" in result.stderr
    notes = json.loads((tmp_path / "a" / "summary.json").read_text())["notes"]
    assert notes and all(f"note: {n}" in result.stderr for n in notes)
    quiet = _cli("run", "plate", "--set", AUTO_SIZE, *sum((["--set", s] for s in QUIET), []),
                 "--out", str(tmp_path / "b"), "--quiet")
    assert quiet.exit_code == 0 and quiet.output == "" and quiet.stderr == ""


def test_every_note_is_an_event_once():
    seen = []
    res = bemdem.run(load_model("plate", [AUTO_SIZE, *QUIET]),
                     on_event=lambda e: seen.append(e.text) if isinstance(e, ev.Note) else None)
    assert res.summary["notes"]
    assert seen == [f"note: {n}" for n in res.summary["notes"]]


def test_tensile_insitu_stress_has_a_note():
    result = _cli("check", "kirsch", "--set", "insitu_stress.sxx=1.0e7")
    assert result.exit_code == 0, result.output
    assert "note: insitu_stress.sxx = 1e+07 Pa is tensile" in result.stdout
    assert "tension-positive" in result.stdout and "Examine2D" in result.stdout
    assert "insitu_stress.syy" not in result.stdout  # -2e7: compressive, no note
    assert "tensile" not in _cli("check", "kirsch").stdout


@pytest.mark.parametrize("sets, fragment", [
    ("subdomains.block.packing.radius=1.0",
     "subdomains.block.packing: no disc of radius 1.0 fits in the region"),
    ("subdomains.block.packing={kind: random, r_min: 1.0, r_max: 2.0}",
     "subdomains.block.packing: no disc with radius in [1.0, 2.0] fits"),
    ("subdomains.block.packing={kind: square, radius: 1.0}",  # one disc: no bond
     "subdomains.block.time_step: no bond, contact or wall to estimate the critical time "
     "step from; give dt (1 disc(s), 0 bond(s) in the packing)"),
    ("subdomains.block.region.polygon=[[0, 0], [0.5, 0.5], [0.5, 0], [0, 0.5]]",
     "subdomains.block.region: the outer polygon is self-intersecting"),
])
def test_packing_messages_name_key_paths_not_functions(sets, fragment):
    result = _cli("check", "dem_block", "--set", sets)
    _refused(result, fragment)
    for name in ("hexagonal_lattice", "square_lattice", "random_packing", "Region2D"):
        assert name not in result.stderr


def test_keyed_strips_the_function_name():
    from bemdem.model.build_dem import keyed

    assert str(keyed("subdomains.x.region", ModelError("Region2D.annulus: bad"))) == \
        "subdomains.x.region: bad"
    assert str(keyed("subdomains.x.fem", ModelError("holes are not supported"))) == \
        "subdomains.x.fem: holes are not supported"


@pytest.mark.parametrize("command", ["check", "run"])
def test_a_directory_as_model_says_so(tmp_path, command):
    folder = tmp_path / "some_dir"
    folder.mkdir()
    args = [command, f"{folder}/"] + (["--out", str(tmp_path / "o"), "--quiet"]
                                      if command == "run" else [])
    _refused(_cli(*args), f"MODEL {folder}/ is a directory; give a YAML file or a "
             "built-in example name")


def test_resuming_with_a_different_model_says_it_differs(tmp_path):
    """Without running the excavation: a saved state of the tunnel, resumed with another
    in-situ stress."""
    state = Path(tmp_path) / "state"
    state.mkdir()
    (state / "stages.json").write_text(json.dumps(
        {"model": load_model("tunnel").model_dump(mode="json"), "stages": []}))
    (state / "state.npz").write_bytes(b"")
    result = _cli("run", "tunnel", "--set", "insitu_stress.sxx=-2.0e7", "--resume",
                  str(tmp_path), "--quiet")
    _refused(result, "--resume: the model differs from the one that ran in")


def test_a_note_is_printed_as_written_on_a_terminal():
    import io

    from rich.console import Console

    from bemdem.runner.progress import ConsolePrinter

    buf = io.StringIO()
    printer = ConsolePrinter(Console(file=buf, force_terminal=True, width=200))
    printer(ev.Note("note: point [0.5, 0.5] and [bold]x[/bold]"))
    assert "note: point [0.5, 0.5] and [bold]x[/bold]" in buf.getvalue()
