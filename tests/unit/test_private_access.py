"""Partners talk through their public members: no module reads another object's
underscored attributes."""

from __future__ import annotations

import ast
from pathlib import Path

import bemdem

SRC = Path(bemdem.__file__).resolve().parent


def _private(attr: str) -> bool:
    return attr.startswith("_") and not attr.startswith("__")


def _violations(path: Path) -> list[str]:
    """``file:line: expression`` of each access to an underscored attribute of an object
    other than ``self`` or ``cls`` (attributes, and ``getattr``/``setattr``/``hasattr``
    with a constant name)."""
    tree = ast.parse(path.read_text(), filename=str(path))
    rel = path.relative_to(SRC.parent)
    out = []
    for node in ast.walk(tree):
        target = name = None
        if isinstance(node, ast.Attribute) and _private(node.attr):
            target, name = node.value, node.attr
        elif (isinstance(node, ast.Call) and isinstance(node.func, ast.Name)
              and node.func.id in ("getattr", "setattr", "hasattr") and len(node.args) > 1
              and isinstance(node.args[1], ast.Constant)
              and isinstance(node.args[1].value, str) and _private(node.args[1].value)):
            target, name = node.args[0], node.args[1].value
        if name is None:
            continue
        if isinstance(target, ast.Name) and target.id in ("self", "cls"):
            continue
        out.append(f"{rel}:{node.lineno}: {ast.unparse(target)}.{name}")
    return out


def test_no_module_reads_another_objects_private_attributes():
    found = [v for path in sorted(SRC.rglob("*.py")) for v in _violations(path)]
    assert not found, "private attributes read from outside:\n" + "\n".join(found)
