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

__all__ = ["STATE_DIR", "save_state", "load_state", "saved_model"]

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
    tmp = folder / "state.tmp.npz"
    np.savez(tmp, **arrays)
    tmp.replace(folder / "state.npz")
    meta = {"model": model.model_dump(mode="json"), "install": loop.install,
            "stages": loop.records}
    (folder / "stages.json").write_text(json.dumps(meta, indent=1, default=float))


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


def load_state(folder: Path, model, loop) -> None:
    """Put the state saved in ``folder`` back into ``loop``'s partners (built afresh from
    the same model), and its records, installation and interface start into ``loop``."""
    folder = Path(folder) / STATE_DIR
    meta_path, arr_path = folder / "stages.json", folder / "state.npz"
    if not (meta_path.is_file() and arr_path.is_file()):
        raise ModelError(f"--resume: no saved stage in {folder.parent} (expected "
                         f"{STATE_DIR}/state.npz and {STATE_DIR}/stages.json)")
    meta = json.loads(meta_path.read_text())
    if _physics(meta["model"]) != _physics(model.model_dump(mode="json")):
        raise ModelError(f"--resume: the model differs from the one that ran in "
                         f"{folder.parent}; resume with the same model file and --set options "
                         "(only output, coupling.max_iterations and quasi_static.max_steps "
                         "may change)")
    z = np.load(arr_path)
    for name, p in loop.partners.items():
        prefix = f"{name}."
        p.restore_state({k[len(prefix):]: z[k] for k in z.files if k.startswith(prefix)})
    initial = {k[len("initial."):]: z[k].copy() for k in z.files if k.startswith("initial.")}
    loop.install = meta["install"]
    loop.records = meta["stages"]
    loop.initial = initial or None
