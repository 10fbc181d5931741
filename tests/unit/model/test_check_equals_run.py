"""``bemdem check`` refuses what ``bemdem run`` refuses, before any solve: both exit 2 with a
message naming the key path and no traceback (the issue "Nothing lost, nothing silent")."""

from __future__ import annotations

import builtins
import errno
import inspect
import io
import os
import subprocess
import time
from pathlib import Path

import pytest
from typer.testing import CliRunner

from bemdem.cli import app
from bemdem.coupling.accelerators import _TYPES
from bemdem.errors import ModelError
from bemdem.model.load import MAX_NODES, _fmt_value, load_model, load_yaml
from bemdem.model.schema import ACCELERATORS

REPO = Path(__file__).resolve().parents[3]


def _invoke(command: str, tmp_path: Path, model: str, sets: list[str]):
    args = [command, model]
    for item in sets:
        args += ["--set", item]
    if command == "run":
        args += ["--out", str(tmp_path / "out"), "--quiet"]
    return CliRunner().invoke(app, args)


def assert_refused(result, *fragments: str) -> None:
    assert result.exit_code == 2, result.output
    for fragment in fragments:
        assert fragment in result.stderr, f"{fragment!r} not in:\n{result.stderr}"
    for stream in (result.output, result.stderr):
        assert "Traceback" not in stream
        assert "internal error" not in stream
    assert isinstance(result.exception, SystemExit | None)


@pytest.fixture
def no_solve(monkeypatch):
    """Fail the test if anything is solved: a refusal must come before."""
    import bemdem.runner.coupled as coupled
    import bemdem.runner.single as single

    def solved(*args, **kwargs):
        raise AssertionError("a solve started before the model was refused")

    monkeypatch.setattr(single, "solve_bem", solved)
    monkeypatch.setattr(single, "run_dem", solved)
    monkeypatch.setattr(coupled, "solve_coupled", solved)


DEM_FLOATING = ["subdomains.block.conditions=[{on: top, pressure: 5.0e7}]"]

CASES = {
    # 2. DEM conditions as strict as BEM ones
    "dem-two-displacements-on-one-edge": (
        "dem_block", ["subdomains.block.conditions=[{on: base, displacement: [0, 0]}, "
                      "{on: base, displacement: [0, 1.0e-3]}, {on: top, pressure: 5.0e7}]"],
        ["subdomains.block.conditions.1.on",
         "edge name 'base' already has a displacement condition (conditions.0)"]),
    "demfem-two-displacements-on-one-edge": (
        "demfem_column", ["subdomains.lower.conditions=[{on: base, displacement: [0, 0]}, "
                          "{on: top, pressure: 5.0e7}, {on: base, displacement: [null, 0]}]"],
        ["subdomains.lower.conditions.2.on",
         "edge name 'base' already has a displacement condition (conditions.0)"]),
    "dem-floating": (
        "dem_block", DEM_FLOATING, ["subdomains.block:", "floats", "displacement"]),
    "demfem-floating": (
        "demfem_column", ["subdomains.lower.conditions=[{on: top, pressure: 5.0e7}]"],
        ["subdomains.lower:", "floats", "displacement"]),
    "displacement-on-an-interface-edge": (
        "compression", ["subdomains.upper.conditions=[{on: top, pressure: 5.0e7}, "
                        "{on: interface, displacement: [0, 0]}]"],
        ["subdomains.upper.conditions.1.on", "edge 'interface'", "interfaces.0",
         "'upper'", "'lower'"]),
    # 3. the accelerator, the reference, the snapshots, the excavation's in-situ stress
    "accelerator-type-typo": (
        "compression", ["coupling.accelerator={type: aitkin}"],
        ["coupling.accelerator.type", "unknown accelerator type", "'aitkin'",
         "constant, aitken, iqn-ils"]),
    "accelerator-unknown-key": (
        "compression", ["coupling.accelerator={type: iqn-ils, reus: 2}"],
        ["coupling.accelerator.reus", "unknown key for type 'iqn-ils'", "reuse"]),
    "accelerator-key-of-another-type": (
        "compression", ["coupling.accelerator={type: aitken, alpha: 0.5}"],
        ["coupling.accelerator.alpha", "unknown key for type 'aitken'", "initial"]),
    "accelerator-missing-key": (
        "compression", ["coupling.accelerator={type: constant}"],
        ["coupling.accelerator.alpha: required key missing"]),
    "accelerator-out-of-range": (
        "compression", ["coupling.accelerator={type: iqn-ils, filter_eps: 1.0}"],
        ["coupling.accelerator.filter_eps", "less than 1"]),
    "accelerator-negative-reuse": (
        "compression", ["coupling.accelerator={type: iqn-ils, reuse: -1}"],
        ["coupling.accelerator.reuse", "greater than or equal to 0"]),
    "accelerator-without-type": (
        "compression", ["coupling.accelerator={alpha: 0.5}"],
        ["coupling.accelerator.type: required key missing"]),
    "reference-material-missing": (
        "compression", ["reference.material=granite"],
        ["reference.material", "no material named 'granite'", "'rock'"]),
    "too-many-snapshots": (
        "dem_block", ["subdomains.block.snapshots=1000000"],
        ["subdomains.block.snapshots", "less than or equal to 1000"]),
    "interface-to-a-dem-subdomain": (
        "dem_block", ["subdomains.far={type: bem, region: infinite, material: rock, boundary: "
                      "{polygon: [[0, 0], [0.5, 0], [0.5, 0.5], [0, 0.5]], name: left}}",
                      "interfaces=[{between: [far, block], on: left}]"],
        ["interfaces.0.between", "type dem", "dem_fem"]),
    "excavation-without-insitu-stress": (
        "tunnel", ["insitu_stress.sxx=0", "insitu_stress.syy=0"],
        ["subdomains.near.excavation", "no insitu_stress"]),
}


@pytest.mark.parametrize("command", ["check", "run"])
@pytest.mark.parametrize("case", list(CASES))
def test_check_refuses_what_run_refuses(tmp_path, no_solve, case, command):
    model, sets, fragments = CASES[case]
    assert_refused(_invoke(command, tmp_path, model, sets), *fragments)


# --------------------------------------------------------------------------- 1. probes

@pytest.mark.parametrize("command", ["check", "run"])
def test_probe_in_the_excavated_opening_is_refused(tmp_path, no_solve, command):
    """At the centre the run failed with a singular matrix after stage 0; at (0, 1) it
    wrote a NaN row; check passed both.  A point on the wall stays a probe."""
    sets = ["output.probes=[{name: inside, points: [[0.0, 2.3], [0.0, 0.0], [0.0, 2.0], "
            "[0.0, 1.0]]}]"]
    result = _invoke(command, tmp_path, "tunnel", sets)
    assert_refused(result, "output.probes.0.points.1 [0.0, 0.0] ('inside')",
                   "output.probes.0.points.3 [0.0, 1.0] ('inside')",
                   "in the opening excavated from subdomains.near")
    assert "points.0" not in result.stderr and "points.2" not in result.stderr


# --------------------------------------------------------------------------- 3. accelerators

@pytest.mark.parametrize("kind", list(_TYPES))
def test_accelerator_schema_matches_the_classes(kind):
    """The schema's keys and defaults are the constructor's, so nothing the class takes is
    refused and nothing it refuses passes."""
    params = inspect.signature(_TYPES[kind]).parameters
    fields = {k: f for k, f in ACCELERATORS[kind].model_fields.items() if k != "type"}
    assert set(fields) == set(params)
    for name, p in params.items():
        if p.default is inspect.Parameter.empty:
            assert fields[name].is_required(), name
        else:
            assert fields[name].default == p.default, name


def test_accelerator_keeps_only_the_keys_given():
    m = load_model("compression", ["coupling.accelerator={type: iqn-ils, reuse: 2}"])
    assert m.coupling.accelerator == {"type": "iqn-ils", "reuse": 2}
    m = load_model("compression", ["coupling.accelerator={type: constant, alpha: 0.3}"])
    assert m.coupling.accelerator == {"type": "constant", "alpha": 0.3}


# --------------------------------------------------------------------------- 3. --out

def _read_only(monkeypatch, folder: Path) -> None:
    """Make ``folder`` read-only for this process (permissions do not bind root)."""
    root = os.path.realpath(folder) + os.sep

    def under(path) -> bool:
        try:
            return os.path.realpath(os.fsdecode(path)).startswith(root)
        except TypeError:
            return False

    real_open, real_os_open, real_mkdir = builtins.open, os.open, os.mkdir

    def denied(path):
        return PermissionError(errno.EACCES, "Permission denied", os.fsdecode(path))

    def fake_open(file, mode="r", *args, **kwargs):
        if any(c in mode for c in "wax+") and under(file):
            raise denied(file)
        return real_open(file, mode, *args, **kwargs)

    def fake_os_open(path, flags, *args, **kwargs):
        if flags & (os.O_WRONLY | os.O_RDWR | os.O_CREAT) and under(path):
            raise denied(path)
        return real_os_open(path, flags, *args, **kwargs)

    def fake_mkdir(path, *args, **kwargs):
        if under(path):
            raise denied(path)
        return real_mkdir(path, *args, **kwargs)

    monkeypatch.setattr(builtins, "open", fake_open)
    monkeypatch.setattr(io, "open", fake_open)
    monkeypatch.setattr(os, "open", fake_os_open)
    monkeypatch.setattr(os, "mkdir", fake_mkdir)


def test_check_out_finds_a_folder_that_cannot_be_written(tmp_path, monkeypatch):
    from bemdem.runner.build import check_out

    ok = tmp_path / "a" / "b"
    assert check_out(ok) == ok and ok.is_dir() and list(ok.iterdir()) == []
    taken = tmp_path / "file"
    taken.write_text("x", encoding="utf-8")
    with pytest.raises(ModelError, match="--out .*file: exists and is not a folder"):
        check_out(taken)
    with pytest.raises(ModelError, match="--out .*file/sub: cannot create the folder"):
        check_out(taken / "sub")
    ro = tmp_path / "ro"
    ro.mkdir()
    _read_only(monkeypatch, ro)
    with pytest.raises(ModelError, match="--out .*ro: cannot write into the folder"):
        check_out(ro)
    with pytest.raises(ModelError, match="--out .*sub: cannot create the folder"):
        check_out(ro / "sub")


@pytest.mark.parametrize("sub", ["", "new"])
def test_run_into_a_read_only_out_fails_before_the_solve(tmp_path, monkeypatch, no_solve, sub):
    """Documents the run's behaviour (cli.py and runner/pipeline.py, outputs.py: not this
    file's to change): a read-only --out, or a folder that cannot be created in one, is
    refused naming --out before anything is solved (the folder's lock is created first).
    Before that lock, a read-only folder was found when the summary was written, after the
    solve; :func:`bemdem.runner.build.check_out` is the test for a caller without it."""
    from bemdem.runner.outputs import Outputs

    if not hasattr(Outputs, "lock"):
        pytest.xfail("without the output folder's lock, a read-only --out is found after "
                     "the solve")
    ro = tmp_path / "ro"
    ro.mkdir()
    _read_only(monkeypatch, ro)
    result = CliRunner().invoke(app, ["run", "kirsch", "--out", str(ro / sub), "--quiet"])
    assert_refused(result, "--out")


# --------------------------------------------------------------------------- 4. alias bombs

BOMB = """\
name: bomb
a: &a ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]
b: &b [*a, *a, *a, *a, *a, *a, *a, *a, *a]
c: &c [*b, *b, *b, *b, *b, *b, *b, *b, *b]
d: &d [*c, *c, *c, *c, *c, *c, *c, *c, *c]
e: &e [*d, *d, *d, *d, *d, *d, *d, *d, *d]
f: &f [*e, *e, *e, *e, *e, *e, *e, *e, *e]
g: &g [*f, *f, *f, *f, *f, *f, *f, *f, *f]
h: &h [*g, *g, *g, *g, *g, *g, *g, *g, *g]
i: &i [*h, *h, *h, *h, *h, *h, *h, *h, *h]
materials: {rock: {E: 1.0e9, nu: 0.25}}
subdomains: {}
description: *i
"""


@pytest.mark.parametrize("command", ["check", "run"])
def test_alias_bomb_is_refused_quickly(tmp_path, command):
    path = tmp_path / "bomb.yaml"
    path.write_text(BOMB, encoding="utf-8")
    t0 = time.perf_counter()
    result = _invoke(command, tmp_path, str(path), [])
    # a bound that tells a refusal (about a second) from the hang it guards against
    # (minutes), loose enough for a busy machine: speed itself is not asserted in tests
    assert time.perf_counter() - t0 < 30.0
    assert_refused(result, str(path), "line 7", "aliases expand the document",
                   str(MAX_NODES))


def test_alias_bomb_in_an_override_is_refused():
    levels = [f"{c}: &{c} [{', '.join([f'*{p}'] * 10)}]"
              for p, c in zip("abcde", "bcdef", strict=True)]
    aliases = "{a: &a [1, 1, 1, 1, 1, 1, 1, 1, 1, 1], " + ", ".join(levels) + "}"
    with pytest.raises(ModelError, match="override.*aliases expand the document"):
        load_model("kirsch", [f"description={aliases}"])


def test_recursive_alias_is_refused():
    with pytest.raises(ModelError, match="line 2.*refers to a value that contains it"):
        load_yaml("name: r\na: &a [1, *a]\n")


def test_aliases_and_large_documents_within_the_limit_load():
    data = load_yaml("name: ok\na: &a [1, [2, 3]]\nb: *a\nc: {<<: {x: 1}, y: 2}\n")
    assert data["b"] == [1, [2, 3]] and data["c"] == {"x": 1, "y": 2}
    # written out (no alias), a document may be larger than the aliases' limit
    big = "name: big\npoints: [" + ", ".join(["0"] * (MAX_NODES + 10)) + "]\n"
    assert len(load_yaml(big)["points"]) == MAX_NODES + 10


def test_value_in_a_message_is_cut_without_being_expanded():
    value: list = ["lol"] * 9
    for _ in range(8):  # 9^9 strings, shared: formatting it whole would take minutes
        value = [value] * 9
    t0 = time.perf_counter()
    text = _fmt_value(value)
    assert time.perf_counter() - t0 < 10.0  # formatting it whole would take minutes
    assert len(text) == 60 and text.startswith("[[[[[[[[['lol', 'lol'") and text.endswith("...")
    assert _fmt_value({"k": "x" * 10**7}).startswith("{'k': 'xxx")
    assert _fmt_value([1.0, None, True]) == "[1.0, null, true]"


# --------------------------------------------------------------------------- 5. .ci/run

@pytest.mark.parametrize("fail", [False, True])
def test_ci_script_removes_its_virtual_environment(tmp_path, fail):
    """.ci/run with stand-ins for python3, pip, ruff and pytest: the temporary folder it
    made goes, whether the run passes or fails."""
    bin_ = tmp_path / "bin"
    bin_.mkdir()
    activate = "python() { :; }\nruff() { " + ("return 1" if fail else ":") + "; }\n"
    (bin_ / "python3").write_text(
        "#!/usr/bin/env bash\n# python3 -m venv DIR\nmkdir -p \"$3/bin\"\n"
        f"cat > \"$3/bin/activate\" <<'EOF'\n{activate}EOF\n", encoding="utf-8")
    (bin_ / "python3").chmod(0o755)
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    env = {**os.environ, "PATH": f"{bin_}{os.pathsep}{os.environ['PATH']}", "TMPDIR": str(tmp)}
    done = subprocess.run(["bash", str(REPO / ".ci" / "run")], env=env, capture_output=True,
                          text=True, timeout=60)
    assert (done.returncode != 0) == fail, done.stderr
    assert list(tmp.iterdir()) == []
