"""The saved state of a staged run, for ``bemdem run --resume DIR``.

After every completed stage the partners' mutable state (their public ``save_state()``),
the last interface displacements and the stage records are written to ``DIR/state/``:
``state.npz`` (arrays) and ``stages.json`` (the model and the records).  A resumed run
builds the model afresh, puts the state back (``restore_state``) and goes on with the next
stage.  The accelerator's history is not saved (IQN-ILS starts the next stage afresh), so a
resumed run agrees with an uninterrupted one to the coupling tolerance.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from bemdem.errors import ModelError

__all__ = ["STATE_DIR", "save_state", "load_state", "saved_model", "saved_stages",
           "stage_count"]

STATE_DIR = "state"


def save_state(folder: Path, model, loop) -> None:
    """Everything a resumed run needs after the last completed stage of ``loop`` (a
    :class:`~bemdem.runner.staged.StageLoop`)."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    arrays: dict[str, np.ndarray] = {}
    for name, p in loop.partners.items():
        for key, v in p.save_state().items():
            arrays[f"{name}.{key}"] = v
    for key, v in (loop.initial or {}).items():
        arrays[f"initial.{key}"] = v
    arrays["_stages"] = np.array(len(loop.records))  # ties the arrays to the records
    meta = {"model": model.model_dump(mode="json"), "install": loop.install,
            "stages": loop.records}
    tmp, tmp_meta = folder / "state.tmp.npz", folder / "stages.tmp.json"
    np.savez(tmp, **arrays)
    tmp_meta.write_text(json.dumps(meta, indent=1, default=float))
    tmp.replace(folder / "state.npz")
    tmp_meta.replace(folder / "stages.json")


def _physics(dump: dict) -> dict:
    """A model's dump less what a resumed run may change: the outputs and step limits."""
    d = json.loads(json.dumps(dump))
    d.pop("output", None)
    d.get("coupling", {}).pop("max_iterations", None)
    for sub in d.get("subdomains", {}).values():
        if isinstance(sub.get("quasi_static"), dict):
            sub["quasi_static"].pop("max_steps", None)
    return d


def saved_model(folder: Path):
    """The model a staged run saved in ``folder`` (for ``bemdem run --resume DIR``)."""
    from bemdem.model.schema import Model

    meta = Path(folder) / STATE_DIR / "stages.json"
    if not meta.is_file():
        raise ModelError(f"--resume {folder}: no saved stage there (expected "
                         f"{STATE_DIR}/stages.json); was it the output folder of a staged "
                         "excavation?")
    return Model.model_validate(json.loads(meta.read_text())["model"])


def stage_count(model) -> int | None:
    """How many stages the model's excavation has (None without an excavation)."""
    for sub in model.subdomains.values():
        exc = getattr(sub, "excavation", None)
        if exc is not None:
            return len(exc.stages)
    return None


def _meta(folder: Path, model) -> dict:
    """The saved ``stages.json`` of ``folder``, checked against ``model``."""
    state = Path(folder) / STATE_DIR
    meta_path, arr_path = state / "stages.json", state / "state.npz"
    if not (meta_path.is_file() and arr_path.is_file()):
        raise ModelError(f"--resume: no saved stage in {folder} (expected "
                         f"{STATE_DIR}/state.npz and {STATE_DIR}/stages.json); was it the "
                         "output folder of a staged excavation?")
    try:
        meta = json.loads(meta_path.read_text())
    except ValueError as exc:
        raise ModelError(f"--resume: {meta_path} is unreadable ({exc})") from None
    if _physics(meta["model"]) != _physics(model.model_dump(mode="json")):
        raise ModelError(f"--resume: the model differs from the one that ran in "
                         f"{folder}; resume with the same model file and --set options "
                         "(only output, coupling.max_iterations and quasi_static.max_steps "
                         "may change)")
    return meta


def saved_stages(folder: Path, model) -> list[dict]:
    """The records of the stages saved in ``folder`` (checked before a resumed run writes
    anything: a missing state or a different model raises ModelError)."""
    if stage_count(model) is None:
        raise ModelError("--resume continues a staged excavation; this model has none")
    return list(_meta(Path(folder), model)["stages"])


def load_state(folder: Path, model, loop) -> None:
    """Put the state saved in ``folder`` back into ``loop``'s partners (built afresh from
    the same model), and its records, installation and interface start into ``loop``."""
    meta = _meta(Path(folder), model)
    z = np.load(Path(folder) / STATE_DIR / "state.npz")
    if "_stages" in z.files and int(z["_stages"]) != len(meta["stages"]):
        raise ModelError(f"--resume: the state saved in {folder} is inconsistent (arrays "
                         f"after {int(z['_stages'])} stages, records of "
                         f"{len(meta['stages'])}): the run was stopped while saving; run it "
                         "again with --overwrite")
    for name, p in loop.partners.items():
        prefix = f"{name}."
        p.restore_state({k[len(prefix):]: z[k] for k in z.files if k.startswith(prefix)})
    initial = {k[len("initial."):]: z[k].copy() for k in z.files if k.startswith("initial.")}
    loop.install = meta["install"]
    loop.records = meta["stages"]
    loop.initial = initial or None
