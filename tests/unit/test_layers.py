"""The house reads top-down: imports point downward only.

Layers, top to bottom: ``cli``; the API (``bemdem/__init__``); ``runner``; ``model`` and
``output``; the methods ``bem``, ``dem``, ``fem``, ``demfem``; ``coupling`` (its protocol
sits below the partners on purpose), ``analytic``; the shared leaves ``elastic``,
``errors``.  A module may import its own layer or any layer below, never one above.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[2] / "src" / "bemdem"

#: rank of each top-level part of the package: a module imports only parts of lower or
#: equal rank (methods may use each other: the DEM/FEM is made of the DEM and the FEM)
RANK = {
    "cli": 7, "__init__": 6, "runner": 5, "laboratory": 5, "sweep": 5, "model": 4, "output": 4,
    "demfem": 3, "bem": 3, "dem": 3, "fem": 3,
    "coupling": 2, "analytic": 2, "output.vtk": 2, "output.tables": 2,
    "elastic": 1, "errors": 1,
}


def _part(module: str) -> str | None:
    """The layer of a module path (``output.vtk`` and ``output.tables`` are shared writers
    below the methods; the figures are above them)."""
    parts = module.split(".")
    if parts[0] != "bemdem" or module in ("bemdem", "bemdem.__version__"):
        return None  # the package itself (its version) is imported by everything
    if len(parts) > 2 and ".".join(parts[1:3]) in RANK:
        return ".".join(parts[1:3])
    return parts[1]


def _imports(path: Path):
    tree = ast.parse(path.read_text())
    rel = path.relative_to(SRC.parent).with_suffix("")
    here = list(rel.parts)
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield node.lineno, alias.name
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = here[: len(here) - node.level]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            yield node.lineno, mod
            for alias in node.names:  # `from bemdem import dem_run` names a module
                yield node.lineno, f"{mod}.{alias.name}"


def _modules():
    return sorted(p for p in SRC.rglob("*.py"))


def test_every_part_has_a_rank():
    parts = {p.relative_to(SRC).parts[0].removesuffix(".py") for p in _modules()}
    assert parts <= set(RANK), parts - set(RANK)


@pytest.mark.parametrize("path", _modules(), ids=lambda p: str(p.relative_to(SRC)))
def test_imports_point_downward(path):
    rel = path.relative_to(SRC).with_suffix("").parts
    me = ".".join(rel[:2]) if ".".join(rel[:2]) in RANK else rel[0]
    bad = []
    for line, mod in _imports(path):
        part = _part(mod)
        if part is None or part not in RANK:
            continue
        if RANK[part] > RANK[me]:
            bad.append(f"line {line}: {mod} ({part}) is above {me}")
    assert not bad, "\n".join(bad)
