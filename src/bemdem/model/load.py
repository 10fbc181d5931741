"""Read a model from a YAML file or a built-in example, apply overrides, validate.

Every failure is a :class:`bemdem.errors.ModelError` whose message names the file, line or
dotted key (``subdomains.rock.boundary.0.size``) at fault.
"""

from __future__ import annotations

import copy
import re
import types
import typing
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, Literal, Union, get_args, get_origin

import yaml
from pydantic import BaseModel, ValidationError
from pydantic.fields import FieldInfo

from bemdem.errors import ModelError
from bemdem.model.schema import CHECK_ERROR_TYPE, Model

__all__ = [
    "EXAMPLES_DIR",
    "DEFAULT_EXAMPLE",
    "list_examples",
    "example_text",
    "example_path",
    "load_model",
    "load_yaml",
    "apply_overrides",
    "validate_model",
    "format_validation_error",
]

#: Folder of the built-in examples, one ``NAME.yaml`` each.
EXAMPLES_DIR = Path(__file__).parent / "examples"

#: Example used when no model is given.
DEFAULT_EXAMPLE = "compression"


# --------------------------------------------------------------------------- YAML


class _Loader(yaml.SafeLoader):
    """Safe loader with YAML 1.2 booleans and floats.

    PyYAML follows YAML 1.1, where the bare key ``on`` (used by conditions) is the boolean
    True and ``1e9`` is a string. Here only true/false are booleans and exponent floats
    need no dot. Duplicate mapping keys are an error.
    """


_BOOL_TAG = "tag:yaml.org,2002:bool"
_FLOAT_TAG = "tag:yaml.org,2002:float"
_Loader.yaml_implicit_resolvers = {
    first: [(tag, rx) for tag, rx in resolvers if tag != _BOOL_TAG]
    for first, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()
}
_Loader.add_implicit_resolver(
    _BOOL_TAG, re.compile(r"^(?:true|True|TRUE|false|False|FALSE)$"), list("tTfF")
)
_Loader.add_implicit_resolver(
    _FLOAT_TAG,
    re.compile(r"^[-+]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)[eE][-+]?[0-9]+$"),
    list("-+0123456789."),
)


def _construct_mapping(loader: _Loader, node: yaml.MappingNode, deep: bool = False) -> Any:
    loader.flatten_mapping(node)
    seen: dict[Any, yaml.Node] = {}
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=True)
        try:
            duplicate = key in seen
        except TypeError:  # unhashable key: let the base class report it
            break
        if duplicate:
            raise yaml.constructor.ConstructorError(
                "while constructing a mapping",
                node.start_mark,
                f"duplicate key {key!r} (first at line {seen[key].start_mark.line + 1})",
                key_node.start_mark,
            )
        seen[key] = key_node
    return loader.construct_mapping(node, deep=deep)


_Loader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping)

#: Most values (scalars, lists, mappings) a document's aliases may add to those it writes.
MAX_NODES = 100_000


def _children(node: yaml.Node) -> list[yaml.Node]:
    if isinstance(node, yaml.SequenceNode):
        return node.value
    if isinstance(node, yaml.MappingNode):
        return [n for pair in node.value for n in pair]
    return []


def _check_expansion(root: yaml.Node) -> None:
    """Refuse a document whose aliases add more than :data:`MAX_NODES` values to those it
    writes out, or that refers to itself (an alias inside its own anchor).

    An alias is the node of its anchor again, so the composed graph stays small while the
    value it stands for (what validation and error messages walk) grows as a product of
    the aliases' fan-outs: nine levels of nine aliases are 9^9 values.  Each node's
    expanded size is counted once (memoised) and capped, so the count is linear in the
    document's size.
    """
    seen: set[int] = set()
    todo = [root]
    while todo:
        node = todo.pop()
        if id(node) not in seen:
            seen.add(id(node))
            todo.extend(_children(node))
    cap = MAX_NODES + len(seen)
    sizes: dict[int, int] = {}
    active: set[int] = set()
    stack: list[tuple[yaml.Node, bool]] = [(root, False)]
    while stack:
        node, done = stack.pop()
        key = id(node)
        if done:
            active.discard(key)
            sizes[key] = size = min(1 + sum(sizes[id(c)] for c in _children(node)), cap + 1)
            if size > cap:
                raise yaml.constructor.ConstructorError(
                    None, None,
                    f"aliases expand the document by more than {MAX_NODES} values (an alias "
                    "bomb?); write the values out, or refer to fewer", node.start_mark)
        elif key in active:
            raise yaml.constructor.ConstructorError(
                None, None, "an alias refers to a value that contains it (a recursive "
                "structure)", node.start_mark)
        elif key not in sizes:
            active.add(key)
            stack.append((node, True))
            stack.extend((c, False) for c in reversed(_children(node)))


def _construct_document(loader: _Loader, node: yaml.Node) -> Any:
    _check_expansion(node)
    return yaml.SafeLoader.construct_document(loader, node)


_Loader.construct_document = _construct_document


def _yaml_load(text: str, where: str) -> Any:
    try:
        return yaml.load(text, Loader=_Loader)  # _Loader is a SafeLoader subclass
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        at = f"{where}, line {mark.line + 1}, column {mark.column + 1}" if mark else where
        problem = exc.problem or exc.context or "invalid YAML"
        context = f" ({exc.context})" if exc.context and exc.problem else ""
        raise ModelError(f"{at}: YAML error: {problem}{context}") from None
    except yaml.YAMLError as exc:
        raise ModelError(f"{where}: YAML error: {exc}") from None


def load_yaml(text: str, where: str = "<string>") -> dict[str, Any]:
    """Parse model YAML text into a raw mapping.

    Parameters
    ----------
    text : str
        YAML text.
    where : str
        Name of the source, used in error messages.

    Returns
    -------
    dict
        The top-level mapping.

    Raises
    ------
    ModelError
        Invalid YAML (with line and column) or a top level that is not a mapping.
    """
    data = _yaml_load(text, where)
    if data is None:
        raise ModelError(f"{where}: the model file is empty")
    if not isinstance(data, dict):
        raise ModelError(f"{where}: the top level must be a mapping of keys, not {_kind(data)}")
    return data


def _kind(value: Any) -> str:
    if isinstance(value, dict):
        return "a mapping"
    if isinstance(value, list):
        return "a list"
    return f"the value {_fmt_value(value)}"


# --------------------------------------------------------------------------- examples


def _example_files() -> dict[str, Path]:
    folder = Path(EXAMPLES_DIR)
    if not folder.is_dir():
        return {}
    return {p.stem: p for p in sorted(folder.glob("*.yaml")) if p.is_file()}


def _builtins_text() -> str:
    names = sorted(_example_files())
    return ", ".join(names) if names else "(none)"


def list_examples() -> list[tuple[str, str]]:
    """Built-in examples.

    Returns
    -------
    list of (str, str)
        ``(name, description)`` sorted by name; the description is the file's first
        comment line, else the model's ``description`` or ``name``.
    """
    out = []
    for name, path in _example_files().items():
        out.append((name, _describe(path)))
    return out


def _describe(path: Path) -> str:
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError):
        return ""
    for line in text.splitlines():
        stripped = line.strip()
        if not stripped or stripped == "---":
            continue
        if stripped.startswith("#"):
            comment = stripped.lstrip("#").strip()
            if comment:
                return comment
            continue
        break
    try:
        data = yaml.load(text, Loader=_Loader)
    except yaml.YAMLError:
        return ""
    if isinstance(data, dict):
        for key in ("description", "name"):
            if isinstance(data.get(key), str) and data[key].strip():
                return data[key].strip().splitlines()[0]
    return ""


def example_path(name: str) -> Path:
    """Path of the built-in example ``name`` (``.yaml`` suffix optional).

    Raises
    ------
    ModelError
        No such example; the message lists the available ones.
    """
    files = _example_files()
    key = name[:-5] if name.endswith(".yaml") else name
    if key not in files:
        raise ModelError(f"no built-in example named {name!r}; built-ins: {_builtins_text()}")
    return files[key]


def example_text(name: str) -> str:
    """YAML text of the built-in example ``name``.

    Raises
    ------
    ModelError
        No such example; the message lists the available ones.
    """
    return _read(example_path(name))


def _read(path: Path) -> str:
    try:
        return path.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise ModelError(f"{path}: not a UTF-8 text file ({exc.reason})") from None
    except OSError as exc:
        raise ModelError(f"{path}: cannot read ({exc.strerror or exc})") from None


# --------------------------------------------------------------------------- overrides


def _parse_override(item: str) -> tuple[list[str], Any]:
    if "=" not in item:
        raise ModelError(f"override {item!r} must look like KEY=VALUE (e.g. thickness=2.0)")
    key, _, text = item.partition("=")
    key = key.strip()
    parts = key.split(".")
    if not key or any(not p for p in parts):
        raise ModelError(f"override {item!r}: bad key {key!r} (dotted path like a.b.0.c)")
    value = _yaml_load(text, f"override {item!r}") if text.strip() else None
    return parts, value


def _wrap_single_boundaries(data: dict[str, Any]) -> None:
    # The schema accepts `boundary: {...}` for a one-curve list; make that explicit so that
    # an override path such as subdomains.s.boundary.0.size reaches the curve.
    subdomains = data.get("subdomains")
    if isinstance(subdomains, dict):
        for sub in subdomains.values():
            if isinstance(sub, dict) and isinstance(sub.get("boundary"), dict):
                sub["boundary"] = [sub["boundary"]]


def _override_items(overrides) -> list[tuple[str, list[str], Any]]:
    """(label, key path, value) of each override: ``KEY=VALUE`` strings (VALUE parsed as
    YAML) or a mapping of dotted keys to Python values."""
    if isinstance(overrides, Mapping):
        out = []
        for key, value in overrides.items():
            parts = str(key).split(".")
            if not key or any(not p for p in parts):
                raise ModelError(f"override {key!r}: bad key (dotted path like a.b.0.c)")
            out.append((f"{key}={value!r}", parts, value))
        return out
    if isinstance(overrides, str):
        overrides = [overrides]
    return [(item, *_parse_override(item)) for item in overrides]


def apply_overrides(data: dict[str, Any], overrides: Sequence[str] | Mapping[str, Any]
                    ) -> dict[str, Any]:
    """Set values in a raw model mapping, in place.

    Parameters
    ----------
    data : dict
        Raw mapping as read from YAML.
    overrides : sequence of str, or mapping
        ``KEY=VALUE`` items, or a mapping ``{KEY: value}``. KEY is a dotted path (list
        indices as integers, e.g. ``subdomains.rock.boundary.0.size``); a string VALUE is
        parsed as YAML (numbers, null, lists, mappings), a mapping's values are taken as
        they are. Missing mapping keys along the path are created.

    Returns
    -------
    dict
        ``data``.

    Raises
    ------
    ModelError
        No ``=``, a bad list index, or a path through a scalar; the message names the key.
    """
    items = _override_items(overrides)
    if items:
        _wrap_single_boundaries(data)
    for item, parts, value in items:
        node: Any = data
        for depth, part in enumerate(parts):
            here = ".".join(parts[: depth + 1])
            last = depth == len(parts) - 1
            if isinstance(node, dict):
                if last:
                    node[part] = value
                elif part not in node or node[part] is None:
                    node[part] = {}
                node = node[part]
            elif isinstance(node, list):
                try:
                    index = int(part)
                except ValueError:
                    index = None
                if index is None or not 0 <= index < len(node):
                    raise ModelError(
                        f"override {item!r}: {here}: no list item {part!r} "
                        f"({'.'.join(parts[:depth]) or 'top level'} has {len(node)} items, "
                        f"indices 0..{len(node) - 1})"
                    )
                if last:
                    node[index] = value
                node = node[index]
            else:
                parent = ".".join(parts[:depth])
                raise ModelError(
                    f"override {item!r}: {here}: {parent} is {_kind(node)}, not a mapping or list"
                )
    return data


# --------------------------------------------------------------------------- validation


_MESSAGES = {
    "missing": "required key missing",
    "extra_forbidden": "unknown key",
    "model_type": "must be a mapping of keys",
    "model_attributes_type": "must be a mapping of keys",
    "dict_type": "must be a mapping",
    "list_type": "must be a list",
    "tuple_type": "must be a list",
    "string_type": "must be a string",
    "bool_type": "must be true or false",
    "bool_parsing": "must be true or false",
    "float_type": "must be a number",
    "float_parsing": "must be a number",
    "finite_number": "must be a finite number",
    "string_too_short": "must not be empty",
}


def _message(err: dict[str, Any]) -> str:
    kind = err["type"]
    ctx = err.get("ctx") or {}
    if kind == CHECK_ERROR_TYPE:
        return str(ctx["detail"])
    if kind in _MESSAGES:
        return _MESSAGES[kind]
    if kind in ("too_short", "too_long") and "actual_length" in ctx:
        bound = ctx.get("min_length") if kind == "too_short" else ctx.get("max_length")
        side = "at least" if kind == "too_short" else "at most"
        unit = "item" if bound == 1 else "items"
        return f"needs {side} {bound} {unit} (has {ctx['actual_length']})"
    if kind == "union_tag_invalid":
        key = str(ctx.get("discriminator", "")).strip("'")
        return f"unknown {key} {ctx.get('tag')!r} (expected one of: {ctx.get('expected_tags')})"
    if kind == "union_tag_not_found":
        key = str(ctx.get("discriminator", "")).strip("'")
        return f"required key {key!r} missing"
    message = str(err["msg"])
    for prefix in ("Value error, ", "Assertion failed, "):
        if message.startswith(prefix):
            return message[len(prefix) :]
    if message.startswith("Input should be "):
        return "must be " + message[len("Input should be ") :]
    return message


def _fmt_pieces(value: Any, budget: int):
    """The text of ``value`` in pieces, lists and mappings walked lazily, so that a huge
    value is never formatted whole (``budget``: about how many characters are wanted)."""
    if value is None:
        yield "null"
    elif isinstance(value, bool):
        yield "true" if value else "false"
    elif isinstance(value, list | tuple):
        yield "["
        for k, v in enumerate(value):
            if k:
                yield ", "
            yield from _fmt_pieces(v, budget)
        yield "]"
    elif isinstance(value, dict):
        yield "{"
        for k, (key, v) in enumerate(value.items()):
            if k:
                yield ", "
            yield from _fmt_pieces(key, budget)
            yield ": "
            yield from _fmt_pieces(v, budget)
        yield "}"
    elif isinstance(value, str) and len(value) > budget:
        yield repr(value[: budget + 1])[:-1]  # no closing quote: it is cut
    else:
        yield repr(value)


def _fmt_value(value: Any, limit: int = 60) -> str:
    text = ""
    for piece in _fmt_pieces(value, limit):
        text += piece
        if len(text) > limit:
            return text[: limit - 3] + "..."
    return text


def _unwrap(tp: Any) -> tuple[Any, list[Any]]:
    """Strip Annotated and Optional; return (type, metadata)."""
    meta: list[Any] = []
    while True:
        origin = get_origin(tp)
        if origin is typing.Annotated:
            args = get_args(tp)
            tp, meta = args[0], meta + list(tp.__metadata__)
        elif origin in (Union, types.UnionType):
            members = [a for a in get_args(tp) if a is not type(None)]
            if len(members) == 1:
                tp = members[0]
            else:
                return tp, meta
        else:
            return tp, meta


def _tags(tp: Any, meta: list[Any]) -> dict[str, Any] | None:
    """Tag -> member type if tp is a discriminated union (or a one-member one)."""
    discriminator = None
    for m in meta:
        if isinstance(m, FieldInfo) and m.discriminator is not None:
            discriminator = m.discriminator
        elif type(m).__name__ == "Discriminator":
            discriminator = m
    if discriminator is None:
        return None
    origin = get_origin(tp)
    members = get_args(tp) if origin in (Union, types.UnionType) else (tp,)
    tags: dict[str, Any] = {}
    for member in members:
        inner, inner_meta = _unwrap(member)
        tag = next((m.tag for m in inner_meta if type(m).__name__ == "Tag"), None)
        if tag is None and isinstance(discriminator, str):
            field = getattr(inner, "model_fields", {}).get(discriminator)
            if field is not None and get_origin(field.annotation) is Literal:
                for value in get_args(field.annotation):
                    tags[str(value)] = inner
            continue
        if tag is not None:
            tags[tag] = inner
    return tags


def _walk(loc: Sequence[str | int]) -> tuple[list[str | int], Any]:
    """Follow a pydantic error location through the schema types.

    Returns the location without union-tag segments and the type reached (None if lost).
    """
    path: list[str | int] = []
    tp: Any = Model
    for seg in loc:
        if tp is None:
            path.append(seg)
            continue
        tp, meta = _unwrap(tp)
        tags = _tags(tp, meta)
        if tags is not None and isinstance(seg, str) and seg in tags:
            tp = tags[seg]
            continue
        path.append(seg)
        origin = get_origin(tp)
        if isinstance(tp, type) and issubclass(tp, BaseModel):
            field = tp.model_fields.get(seg) if isinstance(seg, str) else None
            tp = field.annotation if field is not None else None
            if field is not None and field.discriminator is not None:
                tp = typing.Annotated[tp, field]
        elif origin is list:
            tp = get_args(tp)[0]
        elif origin is dict:
            tp = get_args(tp)[1]
        elif origin is tuple:
            args = get_args(tp)
            tp = args[seg] if isinstance(seg, int) and seg < len(args) else None
        else:
            tp = None
    return path, tp


def _dotted(path: Sequence[str | int]) -> str:
    return ".".join(str(p) for p in path) or "(top level)"


def format_validation_error(exc: ValidationError) -> str:
    """One line per problem: ``path.to.key: message (got VALUE)``.

    Parameters
    ----------
    exc : pydantic.ValidationError
        Error raised by ``Model.model_validate``.

    Returns
    -------
    str
    """
    lines = []
    for err in exc.errors(include_url=False):
        kind = err["type"]
        loc = err["loc"]
        path, tp = _walk(loc)
        message = _message(err)
        if kind == "union_tag_not_found":
            tags = _tags(*_unwrap(tp)) if tp is not None else None
            if tags:
                message += f" (one of: {', '.join(sorted(tags))})"
        if kind == "extra_forbidden":
            parent = _unwrap(_walk(loc[:-1])[1])[0]
            if isinstance(parent, type) and issubclass(parent, BaseModel):
                message += f" (allowed: {', '.join(parent.model_fields)})"
        value = err.get("input")
        if path and path[-1] == "[key]":  # a mapping key of the wrong type
            path = path[:-1]
            message = f"key {message}"
        if kind == "missing" and path and isinstance(path[-1], int):
            # A short tuple (point, traction...) reports each missing item; say it once.
            path = path[:-1]
            parent = _unwrap(_walk(loc[:-1])[1])[0]
            size = len(get_args(parent)) if get_origin(parent) is tuple else None
            have = len(value) if isinstance(value, list | tuple) else None
            message = f"needs {size} items" if size else "item missing"
            if have is not None:
                message += f" (has {have})"
            kind = "short_tuple"
        show_value = kind not in (
            "missing",
            "extra_forbidden",
            "union_tag_not_found",
            "union_tag_invalid",
        ) and not isinstance(value, dict | BaseModel)
        if kind == "extra_forbidden" and not isinstance(value, dict | list):
            show_value = True
        got = f" (got {_fmt_value(value)})" if show_value else ""
        line = f"{_dotted(path)}: {message}{got}"
        if line not in lines:
            lines.append(line)
    return "\n".join(lines)


def validate_model(data: Any, where: str = "model") -> Model:
    """Validate a raw mapping into a :class:`Model`.

    Raises
    ------
    ModelError
        With every problem on its own line (see :func:`format_validation_error`).
    """
    try:
        return Model.model_validate(data)
    except ValidationError as exc:
        body = format_validation_error(exc)
        n = len(body.splitlines())
        head = f"{where}: {n} problem{'s' if n != 1 else ''}:"
        raise ModelError(head + "\n" + body) from None


def load_model(source: str | Path | Mapping | Model | None = None,
               overrides: Sequence[str] | Mapping[str, Any] | None = ()) -> Model:
    """Read, override and validate a model.

    Parameters
    ----------
    source : str, Path, mapping, Model or None
        A YAML file path, the name of a built-in example, the model as a mapping (as the
        YAML would read), or a Model (copied); None means :data:`DEFAULT_EXAMPLE`.
    overrides : sequence of str, or mapping
        ``KEY=VALUE`` items, or ``{KEY: value}``, applied to the raw mapping before
        validation (see :func:`apply_overrides`).

    Returns
    -------
    Model

    Raises
    ------
    ModelError
        Unknown source, unreadable file, YAML error (with line), bad override, or
        validation problems (one ``dotted.key: message (got VALUE)`` line each).
    """
    overrides = () if overrides is None else overrides
    if isinstance(source, Model):
        source = source.model_dump(mode="json")
    if isinstance(source, Mapping):
        data = copy.deepcopy(dict(source))
        apply_overrides(data, overrides)
        return validate_model(data, "model")
    if source is None:
        source = DEFAULT_EXAMPLE
    path = Path(source)
    if path.is_dir():
        raise ModelError(f"MODEL {source} is a directory; give a YAML file or a built-in "
                         "example name")
    if path.is_file():
        where = str(path)
        text = _read(path)
    else:
        files = _example_files()
        key = str(source)
        key = key[:-5] if key.endswith(".yaml") and key[:-5] in files else key
        if key not in files:
            raise ModelError(
                f"no file or built-in example named {str(source)!r}; built-ins: {_builtins_text()}"
            )
        where = f"built-in example {key!r}"
        text = _read(files[key])
    data = load_yaml(text, where)
    apply_overrides(data, overrides)
    return validate_model(data, where)
