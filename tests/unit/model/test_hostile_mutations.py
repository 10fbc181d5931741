"""Hostile mutations of the built-in examples (the issue "Nothing lost, nothing silent").

Every built-in example is parsed (``example_text`` + ``load_yaml``) and mutated by
hypothesis: numbers out of range, keys removed or renamed, values of the wrong type,
geometry moved.  For every mutant:

- ``bemdem check`` prints no traceback, no internal error, and exits 0 or 2;
- if check exits 2, ``bemdem run`` exits 2 with the same message, before anything is
  solved (the solvers are replaced by a stand-in that fails the test);
- if check exits 0 and the example is cheap to solve (kirsch, plate, horseshoe, without
  VTK, figures and field), ``bemdem run`` solves it and exits with a code from the
  README's table other than 2 (check found nothing, so nothing is bad input), with no
  traceback and no internal error.

Numeric mutations never make a model legitimately heavy: no small positive value is
generated (sizes, radii and spacings only grow, go to zero, negative, huge or NaN), and
the examples with a disc packing are checked on a coarser packing and mesh (the base the
mutations start from) so that a check stays cheap.  ``derandomize=True``: the same
mutants in every run (reproducible in CI); the failing mutant is printed by hypothesis
(``note``) as the example name and the YAML written.
"""

from __future__ import annotations

import copy
import math
import os
import tempfile
from contextlib import ExitStack
from pathlib import Path
from typing import Any
from unittest import mock

import pytest
import yaml
from hypothesis import HealthCheck, given, note, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from bemdem.cli import app
from bemdem.model.load import apply_overrides, example_text, list_examples, load_yaml

#: examples solved for real when check finds them valid
CHEAP = ("kirsch", "plate", "horseshoe")
NO_OUTPUT = ["output.vtk=false", "output.figures=false", "output.field=false"]
#: the base of the examples with discs: a coarse packing and mesh (check builds them)
COARSE = {
    "compression": ["subdomains.lower.dem.packing.radius=0.025",
                    "subdomains.lower.dem.region.polygon="
                    "[[0, 0], [0.5, 0], [0.5, 0.45], [0, 0.45]]"],
    "demfem_column": ["subdomains.lower.dem.packing.radius=0.025"],
    "dem_block": ["subdomains.block.packing.radius=0.05"],
    "tunnel": ["subdomains.near.dem.packing.radius=0.25", "subdomains.near.fem.size=1.0",
               "subdomains.far.boundary.0.size=1.0"],
}
EXAMPLES = sorted(name for name, _ in list_examples())
#: the documented exit codes (README "Exit codes")
EXIT_CODES = {0, 1, 2, 3, 130}
#: keys whose small positive values make a model heavy: never scaled down
SIZES = {"size", "radius", "inner", "outer", "spacing", "r_min", "r_max"}

#: mutants per family (BEMDEM_MUTANTS to search further: 80 per family took 90 s)
MUTANTS = int(os.environ.get("BEMDEM_MUTANTS", "40"))
#: mutants of the cheap examples alone, most of them valid and solved: (family, count)
SOLVED = (("geometry-moved", 10), ("numbers-out-of-range", 8))
SETTINGS = settings(max_examples=MUTANTS, deadline=None, derandomize=True, database=None,
                    suppress_health_check=[HealthCheck.too_slow,
                                           HealthCheck.function_scoped_fixture])

MISSING = object()


def base(name: str) -> dict[str, Any]:
    data = load_yaml(example_text(name), where=name)
    apply_overrides(data, COARSE.get(name, []))
    return data


BASES = {name: base(name) for name in EXAMPLES}


def nodes(data: Any, path: tuple = ()) -> list[tuple[tuple, Any]]:
    """Every (path, value) below the root, depth first."""
    out = []
    items = data.items() if isinstance(data, dict) else (
        enumerate(data) if isinstance(data, list) else ())
    for key, value in items:
        out.append(((*path, key), value))
        out.extend(nodes(value, (*path, key)))
    return out


def get(data: Any, path: tuple) -> Any:
    for key in path:
        data = data[key]
    return data


def put(data: Any, path: tuple, value: Any) -> None:
    parent = get(data, path[:-1])
    if value is MISSING:
        del parent[path[-1]]
    else:
        parent[path[-1]] = value


def is_number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def is_point(value: Any) -> bool:
    return (isinstance(value, list) and len(value) == 2 and all(map(is_number, value)))


def key_of(path: tuple) -> str:
    return next((k for k in reversed(path) if isinstance(k, str)), "")


# --------------------------------------------------------------------------- mutations

@st.composite
def numbers_out_of_range(draw, data):
    """A number made negative, zero, huge, NaN-like or not a number at all."""
    paths = [p for p, v in nodes(data) if is_number(v)]
    path = draw(st.sampled_from(paths))
    value = get(data, path)
    choices: list[Any] = [0, -abs(value) - 1, -1e300, 1e300, "nan", ".nan", "NaN", "inf",
                          "-.inf", "1e999", float("nan"), float("inf"), "12abc"]
    if key_of(path) not in SIZES:
        choices += [-value, value * 1e6]
    elif value:
        choices += [value * 3]
    return path, draw(st.sampled_from(choices))


@st.composite
def keys_removed_or_renamed(draw, data):
    """A key of a mapping deleted, or renamed (a typo, another case, a trailing s)."""
    paths = [p for p, _ in nodes(data) if isinstance(p[-1], str)]
    path = draw(st.sampled_from(paths))
    how = draw(st.sampled_from(["remove", "typo", "upper", "plural", "drop-last"]))
    if how == "remove":
        return path, MISSING, None
    key = path[-1]
    new = {"typo": key + "x", "upper": key.upper(), "plural": key + "s",
           "drop-last": key[:-1] or "_"}[how]
    return path, MISSING, (*path[:-1], new)


@st.composite
def wrong_types(draw, data):
    """A value replaced by one of another type: a list for a number, a string for a
    mapping, a mapping for a list, null, a boolean, an empty list."""
    path = draw(st.sampled_from([p for p, _ in nodes(data)]))
    value = get(data, path)
    choices: list[Any] = [None, True, "oops", [], {"a": 1}, [1.0, 2.0], [[1.0]], -1]
    choices = [c for c in choices if type(c) is not type(value)]
    return path, draw(st.sampled_from(choices))


def _scaled(value: Any, factor: float) -> Any:
    return value * factor if is_number(value) else value


@st.composite
def geometry_moved(draw, data):
    """A vertex displaced, a circle or annulus radius changed (never below half), a probe
    point moved outside the model, into an opening or to a non-finite place."""
    polys = [(p, v) for p, v in nodes(data) if p[-1] == "polygon" and isinstance(v, list)]
    radii = [p for p, v in nodes(data) if p[-1] in ("radius", "inner", "outer")
             and is_number(v) and any(k in ("circle", "annulus", "excavation") for k in p
                                       if isinstance(k, str))]
    probes = [p for p, v in nodes(data) if "probes" in p and key_of(p) == "points"
              and is_point(v)]
    kinds = [k for k, have in (("vertex", polys), ("radius", radii), ("probe", probes)) if have]
    kind = draw(st.sampled_from(kinds))
    if kind == "vertex":
        path, poly = draw(st.sampled_from(polys))
        k = draw(st.integers(0, len(poly) - 1))
        span = max(max(abs(c) for c in pt) for pt in poly) or 1.0
        dx = draw(st.sampled_from([-1.5, -0.5, -0.1, 0.1, 0.5, 1.5])) * span
        dy = draw(st.sampled_from([-1.5, -0.5, 0.0, 0.5, 1.5])) * span
        moved = copy.deepcopy(poly)
        moved[k] = [moved[k][0] + dx, moved[k][1] + dy]
        if draw(st.booleans()):  # onto another vertex
            moved[k] = list(poly[(k + 2) % len(poly)])
        return path, moved
    if kind == "radius":
        path = draw(st.sampled_from(radii))
        factor = draw(st.sampled_from([-1.0, 0.0, 0.5, 0.8, 1.25, 2.0, 10.0]))
        return path, _scaled(get(data, path), factor)
    path = draw(st.sampled_from(probes))
    where = draw(st.sampled_from([[1.0e4, 1.0e4], [0.0, 0.0], [-1.0e6, 0.0], [0.25, -5.0],
                                  ["nan", 0.0], [float("inf"), 0.0], [0.0]]))
    return path, where


FAMILIES = {
    "numbers-out-of-range": numbers_out_of_range,
    "keys-removed-or-renamed": keys_removed_or_renamed,
    "wrong-types": wrong_types,
    "geometry-moved": geometry_moved,
}

#: known defects in files this test does not own (runner/build.py, other developers'):
#: (family, a fragment of the failure's message, the reason).  A mutant that fails with
#: the fragment is recorded and the search goes on; the family is then marked xfail with
#: the reason and the mutants that hit it.
KNOWN: list[tuple[str, str, str]] = []

COUNTS = {"checked": 0, "refused": 0, "run": 0}


def mutate(family: str, name: str, data: dict, mutation: tuple) -> dict:
    mutant = copy.deepcopy(data)
    if family == "keys-removed-or-renamed":
        path, _, renamed = mutation
        value = get(mutant, path)
        put(mutant, path, MISSING)
        if renamed is not None:
            put(mutant, renamed, value)
    else:
        path, value = mutation
        put(mutant, path, value)
    return mutant


def _no_crash(result, command: str) -> None:
    for stream in (result.output, result.stderr):
        assert "Traceback" not in stream, f"{command}: {stream}"
        assert "internal error" not in stream, f"{command}: {stream}"
    assert result.exit_code in EXIT_CODES, f"{command}: exit {result.exit_code}"
    assert isinstance(result.exception, SystemExit | None), f"{command}: {result.exception!r}"


def _solved(*args, **kwargs):
    raise AssertionError("a solve started for a model that check refused")


def _no_solve(stack: ExitStack) -> None:
    """Replace what solves (a BEM system, a DEM step, a coupled partner) by a failure: a
    model that check refused must be refused by run before any of them."""
    from bemdem.bem.partner import BemPartner
    from bemdem.bem.region import BemRegion
    from bemdem.dem.simulation import Simulation
    from bemdem.demfem.partner import DemFemPartner
    from bemdem.demfem.system import DemFemSystem

    for owner, attr in ((BemRegion, "solve"), (BemPartner, "solve"), (Simulation, "step"),
                        (DemFemSystem, "step"), (DemFemPartner, "solve"),
                        (DemFemPartner, "install")):
        stack.enter_context(mock.patch.object(owner, attr, _solved))


def check_and_run(name: str, mutant: dict) -> None:
    """The properties of the module docstring for one mutant."""
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "mutant.yaml"
        text = yaml.safe_dump(mutant, sort_keys=False)
        note(f"example {name}, mutant:\n{text}")
        path.write_text(text, encoding="utf-8")
        runner = CliRunner()
        checked = runner.invoke(app, ["check", str(path)])
        COUNTS["checked"] += 1
        _no_crash(checked, "check")
        assert checked.exit_code in (0, 2), checked.output
        out = ["--out", str(Path(tmp) / "out"), "--quiet"]
        if checked.exit_code == 2:
            COUNTS["refused"] += 1
            assert checked.stderr.startswith("error: "), checked.stderr
            with ExitStack() as stack:
                _no_solve(stack)
                ran = runner.invoke(app, ["run", str(path), *out])
            _no_crash(ran, "run")
            assert ran.exit_code == 2, f"check refused, run exit {ran.exit_code}: {ran.stderr}"
            assert ran.stderr == checked.stderr
        elif name in CHEAP:
            sets = [a for s in NO_OUTPUT for a in ("--set", s)]
            ran = runner.invoke(app, ["run", str(path), *out, *sets])
            COUNTS["run"] += 1
            _no_crash(ran, "run")
            assert ran.exit_code != 2, f"check passed, run refused: {ran.stderr}"


def _known(family: str, failure: str) -> str | None:
    for fam, fragment, reason in KNOWN:
        if fam == family and fragment in failure:
            return reason
    return None


CASES = [(family, EXAMPLES, MUTANTS) for family in FAMILIES] + [
    (family, CHEAP, count) for family, count in SOLVED]


@pytest.mark.parametrize("family, examples, count", CASES,
                         ids=[f"{f}-{'all' if e is EXAMPLES else 'cheap'}" for f, e, _ in CASES])
def test_mutants_are_refused_cleanly_and_check_agrees_with_run(family, examples, count):
    hits: dict[str, list[str]] = {}

    @settings(SETTINGS, max_examples=count)
    @given(st.data())
    def inner(data):
        name = data.draw(st.sampled_from(examples), label="example")
        mutation = data.draw(FAMILIES[family](BASES[name]), label="mutation")
        try:
            check_and_run(name, mutate(family, name, BASES[name], mutation))
        except AssertionError as exc:
            reason = _known(family, str(exc))
            if reason is None:
                raise
            hits.setdefault(reason, []).append(f"{name}: {mutation!r}"[:200])

    inner()
    if hits:
        pytest.xfail("; ".join(f"{reason} (mutants: {'; '.join(found[:3])})"
                               for reason, found in hits.items()))


def test_a_vertex_at_1e300_is_refused_naming_it():
    polygon = "[[-1e300, 0], [0.5, 0], [0.5, 1], [0, 1]]"
    result = CliRunner().invoke(app, ["check", "plate", "--set",
                                      f"subdomains.plate.boundary.0.polygon={polygon}"])
    _no_crash(result, "check")
    assert result.exit_code == 2 and "subdomains.plate.boundary.0" in result.stderr


def test_the_mutations_start_from_valid_models():
    """Every base is valid (else every mutant would be refused for the base's fault)."""
    with tempfile.TemporaryDirectory() as tmp:
        for name, data in BASES.items():
            path = Path(tmp) / f"{name}.yaml"
            path.write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")
            result = CliRunner().invoke(app, ["check", str(path)])
            assert result.exit_code == 0, (name, result.output)
            assert math.isfinite(len(result.output))


def test_counts(capsys):
    """Reports how many mutants were checked, refused and run (with ``-s``)."""
    with capsys.disabled():
        print(f"\nhostile mutations: {COUNTS}")
