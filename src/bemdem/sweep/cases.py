"""The cases of a sweep: the varied values expanded, every case validated, each one named
by the hash of its resolved model.

A case is the base model (a file, an example, a mapping or a :class:`~bemdem.Model`, with
its ``--set`` overrides) with one value of every varied key and, with ``seeds``, one
offset added to every seed of the model's random parts.  Each case resolves exactly as
``bemdem run MODEL --set ...`` resolves the same overrides, so that it can be run alone.
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from bemdem.errors import ModelError
from bemdem.model.load import apply_overrides, example_text, load_model, load_yaml
from bemdem.model.schema import Model

__all__ = ["Case", "expand", "parse_vary", "base_data", "case_id", "random_seeds",
           "format_value"]


@dataclass
class Case:
    """One run of a sweep.

    Attributes
    ----------
    index : position in the sweep (0-based)
    values : varied key -> its value in this case
    seed : the seed offset (``None`` without ``seeds``)
    overrides : every override of the case beyond the base (dotted key -> value), the
        seeds' included
    model : the resolved model
    id : :func:`case_id` of ``model``
    """

    index: int
    values: dict[str, Any]
    seed: int | None
    overrides: dict[str, Any] = field(default_factory=dict)
    model: Model | None = None
    id: str = ""

    def label(self) -> str:
        """``case 3 (insitu_stress.sxx=-5000000.0, seed 1)``."""
        parts = [f"{k}={format_value(v)}" for k, v in self.values.items()]
        if self.seed is not None:
            parts.append(f"seed {self.seed}")
        return f"case {self.index}" + (f" ({', '.join(parts)})" if parts else "")

    def set_options(self) -> list[str]:
        """The case's overrides as ``--set KEY=VALUE`` items (values as JSON, which YAML
        reads back as the same values)."""
        return [f"{k}={json.dumps(v)}" for k, v in self.overrides.items()]


def format_value(value: Any) -> str:
    """A varied value as a short text (JSON; a float as Python writes it)."""
    if isinstance(value, float):
        return repr(value)
    return json.dumps(value)


def parse_vary(items: Sequence[str]) -> dict[str, list]:
    """``KEY=[v1, v2, ...]`` items (``--vary``) into ``{KEY: [v1, v2, ...]}``.

    The list is read as YAML, as ``--set`` reads its values.

    Raises
    ------
    ModelError
        No ``=``, a bad key, a value that is not a non-empty list, or a key given twice.
    """
    out: dict[str, list] = {}
    for item in items:
        key, eq, text = item.partition("=")
        key = key.strip()
        if not eq or not key or any(not p for p in key.split(".")):
            raise ModelError(f"--vary {item!r}: must look like KEY=[v1, v2, ...] with KEY a "
                             "dotted path (e.g. insitu_stress.sxx=[-5e6, -1e7])")
        try:
            values = load_yaml(f"values: {text}", f"--vary {item!r}")["values"]
        except ModelError as exc:
            raise ModelError(f"--vary {item!r}: the values are not valid YAML "
                             f"({exc})") from None
        if key in out:
            raise ModelError(f"--vary {key}: given twice")
        out[key] = values
    return out


def _check_vary(vary: Mapping[str, Any], zip_: bool) -> dict[str, list]:
    checked: dict[str, list] = {}
    for key, values in vary.items():
        key = str(key)
        if not key or any(not p for p in key.split(".")):
            raise ModelError(f"vary: bad key {key!r} (a dotted path like insitu_stress.sxx)")
        if isinstance(values, str | bytes) or not isinstance(values, Sequence):
            raise ModelError(f"vary {key}: the values must be a list (got "
                             f"{format_value(values)}); one value is [v]")
        if not values:
            raise ModelError(f"vary {key}: no values")
        checked[key] = list(values)
    if zip_ and len({len(v) for v in checked.values()}) > 1:
        lengths = ", ".join(f"{k}: {len(v)}" for k, v in checked.items())
        raise ModelError(f"--zip takes the lists side by side, so they must have the same "
                         f"length ({lengths})")
    return checked


def base_data(source: str | Path | Mapping | Model | None,
              sets: Sequence[str] | Mapping[str, Any] = ()) -> dict:
    """The raw mapping of the base model, ``sets`` applied (what ``load_model`` would
    validate): a file's or a built-in example's YAML, a mapping as it is, a Model dumped.

    Raises
    ------
    ModelError
        As :func:`bemdem.load_model` does, for an unknown source or a bad override.
    """
    if isinstance(source, Model):
        data = source.model_dump(mode="json")
    elif isinstance(source, Mapping):
        data = copy.deepcopy(dict(source))
    else:
        path = Path(source) if source is not None else None
        if path is not None and path.is_dir():
            raise ModelError(f"MODEL {source} is a directory; give a YAML file or a built-in "
                             "example name")
        if path is not None and path.is_file():
            try:
                text = path.read_text(encoding="utf-8")
            except (OSError, UnicodeDecodeError) as exc:
                raise ModelError(f"{path}: cannot read ({exc})") from None
            data = load_yaml(text, str(path))
        else:
            from bemdem.model.load import DEFAULT_EXAMPLE

            name = DEFAULT_EXAMPLE if source is None else str(source)
            data = load_yaml(example_text(name), f"built-in example {name!r}")
    return apply_overrides(data, sets)


def case_id(model: Model) -> str:
    """The first 12 hex digits of the SHA-256 of the resolved model (its JSON, keys
    sorted): two cases share an id exactly when they are the same model."""
    text = json.dumps(model.model_dump(mode="json"), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:12]


def random_seeds(model: Model) -> dict[str, int]:
    """Dotted key -> value of every seed of the model's random parts: each random
    packing's ``seed`` and, where the bond strengths scatter, ``bonds.strength_seed``."""
    seeds: dict[str, int] = {}
    for name, sub in model.subdomains.items():
        if sub.type == "dem":
            prefix, part = f"subdomains.{name}", sub
        elif sub.type == "dem_fem":
            prefix, part = f"subdomains.{name}.dem", sub.dem
        else:
            continue
        if part.packing.kind == "random":
            seeds[f"{prefix}.packing.seed"] = int(part.packing.seed)
        if part.bonds.strength_scatter > 0:
            seeds[f"{prefix}.bonds.strength_seed"] = int(part.bonds.strength_seed)
    return seeds


def _combinations(vary: dict[str, list], zip_: bool) -> list[dict[str, Any]]:
    keys = list(vary)
    if not keys:
        return [{}]
    rows = zip(*vary.values(), strict=True) if zip_ else itertools.product(*vary.values())
    return [dict(zip(keys, row, strict=True)) for row in rows]


def _resolve(data: dict, overrides: dict[str, Any], label: str) -> Model:
    try:
        return load_model(data, overrides)
    except ModelError as exc:
        raise ModelError(f"{label}: {exc}") from None


def expand(source: str | Path | Mapping | Model | None, vary: Mapping[str, Any] | None = None,
           seeds: int | None = None, zip_: bool = False,
           sets: Sequence[str] | Mapping[str, Any] = ()) -> list[Case]:
    """Every case of a sweep, each resolved and validated, before any is run.

    Parameters
    ----------
    source : the base model, as :func:`bemdem.load_model` takes it
    vary : dotted key -> list of values; the cases are their Cartesian product, or, with
        ``zip_``, the lists taken side by side
    seeds : repeat every case with the seed offsets 0 .. seeds - 1, added to every seed of
        the model's random parts (:func:`random_seeds`)
    sets : overrides of the base model (``--set``), applied before the varied values

    Returns
    -------
    list of Case

    Raises
    ------
    ModelError
        A bad ``vary`` or ``seeds``; ``--zip`` lists of different lengths; a case whose
        model the schema refuses (the message names the case, its values and the key);
        ``seeds`` for a case with no random part; two cases that are the same model.
    """
    checked = _check_vary(vary or {}, zip_)
    if seeds is not None and (isinstance(seeds, bool) or not isinstance(seeds, int)
                              or seeds < 1):
        raise ModelError(f"--seeds must be a whole number of at least 1 (got {seeds!r})")
    set_keys = _set_keys(sets)
    both = [k for k in checked if k in set_keys]
    if both:
        raise ModelError(f"{', '.join(both)}: both set (--set) and varied (--vary); give "
                         "one of them")
    data = base_data(source, sets)
    cases: list[Case] = []
    for values in _combinations(checked, zip_):
        label = Case(len(cases), values, None).label()
        model = _resolve(data, values, label)
        if seeds is None:
            cases.append(Case(len(cases), values, None, dict(values), model))
            continue
        base_seeds = random_seeds(model)
        if not base_seeds:
            raise ModelError(
                f"--seeds: {label}: the model has no random part to seed (no packing "
                "with kind: random, no bonds.strength_scatter); vary something else")
        clash = [k for k in base_seeds if k in checked]
        if clash:
            raise ModelError(f"--seeds sets {', '.join(clash)}, which --vary varies too; "
                             "give one of them")
        for k in range(seeds):
            overrides = {**values, **{key: s + k for key, s in base_seeds.items()}}
            case = Case(len(cases), values, k, overrides)
            case.model = _resolve(data, overrides, case.label())
            cases.append(case)
    seen: dict[str, Case] = {}
    for case in cases:
        case.id = case_id(case.model)
        if case.id in seen:
            raise ModelError(f"{case.label()} is the same model as {seen[case.id].label()}; "
                             "give each value once")
        seen[case.id] = case
    return cases


def _set_keys(sets: Sequence[str] | Mapping[str, Any]) -> set[str]:
    if isinstance(sets, Mapping):
        return {str(k) for k in sets}
    if isinstance(sets, str):
        sets = [sets]
    return {item.partition("=")[0].strip() for item in sets}
