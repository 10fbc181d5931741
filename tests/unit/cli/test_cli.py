"""Command line: exit codes and messages (the real runner and examples are not needed)."""

from __future__ import annotations

import sys
import types
from pathlib import Path
from typing import Any

import pytest
from typer.testing import CliRunner

from bemdem import __version__
from bemdem.cli import app
from bemdem.errors import GeometryError
from bemdem.model import load

MODEL = """\
# Plate for the CLI tests
name: cli-plate
materials:
  rock: {E: 1e9, nu: 0.25}
subdomains:
  s:
    type: bem
    material: rock
    boundary:
      polygon: [[0, 0], [1, 0], [1, 1], [0, 1]]
      names: [bottom, right, top, left]
    conditions:
      - {on: bottom, displacement: [0, 0]}
      - {on: top, traction: [0, -1e6]}
"""


@pytest.fixture
def cli() -> CliRunner:
    return CliRunner()


@pytest.fixture
def examples_dir(tmp_path, monkeypatch) -> Path:
    folder = tmp_path / "examples"
    folder.mkdir()
    (folder / "plate.yaml").write_text(MODEL, encoding="utf-8")
    (folder / "kirsch.yaml").write_text(
        MODEL.replace("# Plate for the CLI tests", "# Kirsch hole").replace("cli-plate", "kirsch"),
        encoding="utf-8",
    )
    (folder / "compression.yaml").write_text(
        MODEL.replace("# Plate for the CLI tests", "# Compression test")
        .replace("cli-plate", "compression"), encoding="utf-8")
    monkeypatch.setattr(load, "EXAMPLES_DIR", folder)
    return folder


@pytest.fixture
def model_file(tmp_path) -> Path:
    path = tmp_path / "plate.yaml"
    path.write_text(MODEL, encoding="utf-8")
    return path


@pytest.fixture
def fake_runner(monkeypatch):
    """Stand-in for bemdem.runner that records its calls."""
    calls: list[dict[str, Any]] = []
    module = types.ModuleType("bemdem.runner")
    module.summary = {"status": "ok", "elements": 40, "max_displacement": 1.5e-3}

    def run_model(model, out_dir, quiet, resume=False):
        calls.append({"model": model, "out_dir": out_dir, "quiet": quiet})
        return dict(module.summary)

    module.run_model = run_model
    module.calls = calls
    monkeypatch.setitem(sys.modules, "bemdem.runner", module)
    return module


def no_traceback(result) -> None:
    assert "Traceback" not in result.output
    assert "Traceback" not in result.stderr


def test_version(cli):
    result = cli.invoke(app, ["--version"])
    assert result.exit_code == 0
    assert __version__ in result.stdout


def test_help_lists_commands(cli):
    result = cli.invoke(app, ["--help"])
    assert result.exit_code == 0
    for command in ("run", "check", "examples", "show"):
        assert command in result.stdout


# --------------------------------------------------------------------------- bad input


def test_run_unknown_example(cli, examples_dir):
    result = cli.invoke(app, ["run", "nothing-here"])
    assert result.exit_code == 2
    assert "no file or built-in example named 'nothing-here'" in result.stderr
    assert "built-ins: compression, kirsch, plate" in result.stderr
    no_traceback(result)


def test_run_schema_error(cli, model_file):
    result = cli.invoke(app, ["run", str(model_file), "--set", "materials.rock.E=-1"])
    assert result.exit_code == 2
    assert "materials.rock.E: must be greater than 0 (got -1)" in result.stderr
    assert str(model_file) in result.stderr
    no_traceback(result)


def test_run_unknown_key(cli, model_file):
    result = cli.invoke(app, ["run", str(model_file), "--set", "subdomains.s.foo=1"])
    assert result.exit_code == 2
    assert "subdomains.s.foo: unknown key" in result.stderr
    no_traceback(result)


def test_run_bad_override(cli, model_file):
    result = cli.invoke(app, ["run", str(model_file), "--set", "thickness"])
    assert result.exit_code == 2
    assert "KEY=VALUE" in result.stderr
    no_traceback(result)
    result = cli.invoke(app, ["run", str(model_file), "--set", "subdomains.s.boundary.3.size=1"])
    assert result.exit_code == 2
    assert "subdomains.s.boundary.3" in result.stderr


def test_yaml_error_exit_2(cli, tmp_path):
    path = tmp_path / "broken.yaml"
    path.write_text("name: [x\n", encoding="utf-8")
    result = cli.invoke(app, ["check", str(path)])
    assert result.exit_code == 2
    assert "YAML error" in result.stderr and "line" in result.stderr
    no_traceback(result)


def test_long_error_lines_are_not_wrapped(cli, model_file):
    key = "subdomains.s.conditions.1.on"
    result = cli.invoke(app, ["check", str(model_file), "--set", f"{key}=a_rather_long_edge_name"])
    assert result.exit_code == 2
    line = next(ln for ln in result.stderr.splitlines() if ln.startswith(key))
    assert "edge names: 'bottom', 'left', 'right', 'top'" in line


# --------------------------------------------------------------------------- run


def test_run_ok_default_out_dir(cli, model_file, fake_runner, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    result = cli.invoke(app, ["run", str(model_file)])
    assert result.exit_code == 0, result.output
    (call,) = fake_runner.calls
    assert call["out_dir"] == Path("bemdem-out") / "cli-plate"
    assert call["quiet"] is False
    assert call["model"].name == "cli-plate"
    assert "outputs in" in result.stdout and "cli-plate" in result.stdout
    assert "max_displacement" in result.stdout and "40" in result.stdout


def test_run_out_set_quiet(cli, model_file, fake_runner, tmp_path):
    out = tmp_path / "results"
    result = cli.invoke(
        app, ["run", str(model_file), "--out", str(out), "--set", "thickness=2", "--quiet"]
    )
    assert result.exit_code == 0, result.output
    (call,) = fake_runner.calls
    assert call["out_dir"] == out and call["quiet"] is True
    assert call["model"].thickness == 2.0
    assert result.stdout == ""


def test_run_default_example(cli, examples_dir, fake_runner):
    result = cli.invoke(app, ["run", "--quiet"])
    assert result.exit_code == 0, result.output
    assert fake_runner.calls[0]["model"].name == "compression"


def test_run_repeatable_set(cli, model_file, fake_runner):
    result = cli.invoke(
        app, ["run", str(model_file), "-q", "--set", "thickness=3", "--set", "name=other"]
    )
    assert result.exit_code == 0, result.output
    model = fake_runner.calls[0]["model"]
    assert model.thickness == 3.0 and model.name == "other"


def test_run_failed_status_exit_1(cli, model_file, fake_runner):
    fake_runner.summary = {"status": "failed", "message": "solver diverged"}
    result = cli.invoke(app, ["run", str(model_file)])
    assert result.exit_code == 1
    assert "solver diverged" in result.stderr
    no_traceback(result)


def test_run_bemdem_error_from_runner_exit_2(cli, model_file, fake_runner):
    def boom(model, out_dir, quiet, resume=False):
        raise GeometryError("subdomains.s.boundary.0: polygon intersects itself")

    fake_runner.run_model = boom
    result = cli.invoke(app, ["run", str(model_file)])
    assert result.exit_code == 2
    assert "polygon intersects itself" in result.stderr
    no_traceback(result)


def test_internal_error_exit_1(cli, model_file, fake_runner, monkeypatch):
    def boom(model, out_dir, quiet, resume=False):
        raise ZeroDivisionError("division by zero")

    fake_runner.run_model = boom
    monkeypatch.delenv("BEMDEM_DEBUG", raising=False)
    result = cli.invoke(app, ["run", str(model_file)])
    assert result.exit_code == 1
    assert "internal error" in result.stderr and "division by zero" in result.stderr
    no_traceback(result)


def test_internal_error_traceback_with_debug(cli, model_file, fake_runner):
    def boom(model, out_dir, quiet, resume=False):
        raise ZeroDivisionError("division by zero")

    fake_runner.run_model = boom
    result = cli.invoke(app, ["run", str(model_file)], env={"BEMDEM_DEBUG": "1"})
    assert result.exit_code == 1
    assert "Traceback" in result.stderr


# --------------------------------------------------------------------------- check


def test_check_ok_with_the_real_builder(cli, model_file):
    result = cli.invoke(app, ["check", str(model_file)])
    assert result.exit_code == 0, result.output
    assert "ok" in result.stdout and "cli-plate" in result.stdout


def test_check_runs_check_model_notes(cli, model_file, monkeypatch):
    module = types.ModuleType("bemdem.runner.build")
    module.check_model = lambda model: [f"{model.name}: 4 edges", "size chosen: 0.1 m"]
    monkeypatch.setitem(sys.modules, "bemdem.runner.build", module)
    result = cli.invoke(app, ["check", str(model_file)])
    assert result.exit_code == 0, result.output
    assert "cli-plate: 4 edges" in result.stdout and "size chosen: 0.1 m" in result.stdout
    assert "2 note(s)" in result.stdout


def test_check_builder_error_exit_2(cli, model_file, monkeypatch):
    module = types.ModuleType("bemdem.runner.build")

    def check_model(model):
        raise GeometryError("subdomains.s.boundary.0: curve is open")

    module.check_model = check_model
    monkeypatch.setitem(sys.modules, "bemdem.runner.build", module)
    result = cli.invoke(app, ["check", str(model_file)])
    assert result.exit_code == 2
    assert "curve is open" in result.stderr
    no_traceback(result)


def test_check_set_error(cli, model_file):
    result = cli.invoke(app, ["check", str(model_file), "--set", "plane=plain"])
    assert result.exit_code == 2
    assert "plane: must be 'strain' or 'stress' (got 'plain')" in result.stderr


def test_check_builtin_example(cli, examples_dir):
    result = cli.invoke(app, ["check", "plate"])
    assert result.exit_code == 0, result.output


# --------------------------------------------------------------------------- examples / show


def test_examples_table(cli, examples_dir):
    result = cli.invoke(app, ["examples"])
    assert result.exit_code == 0, result.output
    assert "kirsch" in result.stdout and "Kirsch hole" in result.stdout
    assert "plate" in result.stdout and "Plate for the CLI tests" in result.stdout


def test_examples_empty(cli, tmp_path, monkeypatch):
    monkeypatch.setattr(load, "EXAMPLES_DIR", tmp_path / "none")
    result = cli.invoke(app, ["examples"])
    assert result.exit_code == 0
    assert "no built-in examples" in result.stdout


def test_show_prints_yaml(cli, examples_dir):
    result = cli.invoke(app, ["show", "plate"])
    assert result.exit_code == 0, result.output
    assert result.stdout == MODEL


def test_show_unknown(cli, examples_dir):
    result = cli.invoke(app, ["show", "nope"])
    assert result.exit_code == 2
    assert "no built-in example named 'nope'" in result.stderr
    assert "compression, kirsch, plate" in result.stderr
    no_traceback(result)


def test_calibrate_strengths_needs_model_and_subdomain(cli):
    result = cli.invoke(app, ["calibrate", "dem_block"])
    assert result.exit_code == 2
    assert "give MODEL and --subdomain NAME together" in result.stderr
    no_traceback(result)
    result = cli.invoke(app, ["calibrate", "kirsch", "--subdomain", "rock"])
    assert result.exit_code == 2 and "dem or dem_fem subdomain" in result.stderr
    no_traceback(result)


def test_envelope_refuses_bad_confinements_and_subdomains(cli):
    result = cli.invoke(app, ["envelope", "dem_block", "--subdomain", "block",
                              "--confinements", "1e6,abc"])
    assert result.exit_code == 2 and "--confinements" in result.stderr
    no_traceback(result)
    result = cli.invoke(app, ["envelope", "kirsch", "--subdomain", "rock"])
    assert result.exit_code == 2 and "dem or dem_fem subdomain" in result.stderr
    no_traceback(result)
