"""A sweep from start to end: the cases expanded and validated, the folder claimed, the
cases run on Dask, the table and the figure written.

The folder of a sweep::

    DIR/sweep.json        the sweep: base model, varied values, seeds, the cases' ids
    DIR/cases/<id>/       each case's ordinary run outputs (and sweep_row.json)
    DIR/sweep.csv         one row per case (sweep.parquet too where pyarrow is installed)
    DIR/sweep.png         the headline results against the first varied key

``resume`` reads ``sweep.json`` back and runs only the cases whose folder holds no
finished run (:data:`~bemdem.sweep.table.FINISHED`).
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import pandas as pd

from bemdem.errors import ModelError
from bemdem.sweep.cases import Case, base_data, expand
from bemdem.sweep.execute import Execution, connect
from bemdem.sweep.progress import SweepDisplay
from bemdem.sweep.table import frame, stored_row, write_table

__all__ = ["sweep", "SPEC", "FIGURE", "CASES"]

SPEC = "sweep.json"
FIGURE = "sweep.png"
CASES = "cases"


def _spec(data: dict, vary: dict, seeds, zip_: bool, cases: list[Case]) -> dict:
    return {"model": data, "vary": vary, "seeds": seeds, "zip": zip_,
            "cases": [{"id": c.id, "index": c.index, "values": c.values, "seed": c.seed}
                      for c in cases]}


def _read_spec(folder: Path) -> dict:
    path = folder / SPEC
    try:
        spec = json.loads(path.read_text())
    except FileNotFoundError:
        raise ModelError(f"--resume {folder}: no sweep there (no {SPEC})") from None
    except (OSError, ValueError) as exc:
        raise ModelError(f"--resume {folder}: cannot read {SPEC} ({exc})") from None
    if not isinstance(spec, dict) or not isinstance(spec.get("model"), dict):
        raise ModelError(f"--resume {folder}: {SPEC} does not describe a sweep")
    return spec


def _claim(folder: Path) -> None:
    """Refuse a folder that holds a sweep or anything else."""
    if not folder.exists():
        return
    if not folder.is_dir():
        raise ModelError(f"--out {folder}: exists and is not a folder")
    if (folder / SPEC).is_file():
        raise ModelError(f"--out {folder}: holds a sweep already; continue it with "
                         f"bemdem sweep --resume {folder}, or choose another folder")
    if any(folder.iterdir()):
        raise ModelError(f"--out {folder}: the folder is not empty; choose a new or an "
                         "empty one")


def _saved_cases(folder: Path | None):
    """``(data, vary, seeds, zip, cases)`` of the sweep saved in ``folder``, its cases
    expanded again and checked against the ids saved."""
    if folder is None:
        raise ModelError("resume: give the sweep's folder (out=... / --resume DIR)")
    spec = _read_spec(folder)
    data, vary = spec["model"], spec.get("vary") or {}
    seeds, zip_ = spec.get("seeds"), bool(spec.get("zip"))
    cases = expand(data, vary, seeds, zip_)
    if [c.get("id") for c in spec.get("cases") or []] != [c.id for c in cases]:
        raise ModelError(f"--resume {folder}: the cases resolve to other models than those "
                         f"saved in {SPEC} (another bemdem version?); start a new sweep in "
                         "another folder")
    return data, vary, seeds, zip_, cases


def sweep(model: str | Path | Mapping | Any = None, vary: Mapping[str, Sequence] | None = None,
          seeds: int | None = None, client=None, *, zip: bool = False,
          overrides: Sequence[str] | Mapping[str, Any] = (), out: Path | str | None = None,
          scheduler: str | None = None, workers: int | None = None, resume: bool = False,
          threads: int = 1, quiet: bool = True) -> pd.DataFrame:
    """Run a parameter study or an ensemble on Dask; return its table.

    Parameters
    ----------
    model : the base model, as :func:`bemdem.load_model` takes it (a file, a built-in
        example's name, a mapping or a Model); None with ``resume``
    vary : dotted key -> list of values (``{"insitu_stress.sxx": [-5e6, -1e7]}``); the
        cases are the Cartesian product of the lists
    seeds : repeat every case with N seed offsets 0 .. N - 1, added to every seed of the
        model's random parts (packings of kind random, scattered bond strengths)
    client : a :class:`distributed.Client` to run on; otherwise ``scheduler`` or an
        embedded cluster
    zip : take the lists of ``vary`` side by side instead of their product
    overrides : ``--set`` overrides of the base model, applied before the varied values
    out : the sweep's folder (see the module's docstring); None writes nothing and runs
        every case in memory
    scheduler : address of an existing Dask scheduler (``tcp://host:port``)
    workers : worker processes of the embedded cluster (default: one per core)
    resume : continue the sweep saved in ``out``, running only its unfinished cases
    threads : numba threads per case
    quiet : print nothing; otherwise where the sweep runs, the dashboard and a progress
        bar (on stderr)

    Returns
    -------
    pandas.DataFrame
        One row per case (:mod:`bemdem.sweep.table`).

    Raises
    ------
    ModelError
        Before any case runs: a bad ``vary`` or ``seeds``, a case the schema refuses (the
        message names the case and the key), ``zip`` lists of different lengths, a folder
        refused, a scheduler not reached.  A case that fails does not raise: its row has
        the status and the message.
    KeyboardInterrupt
        After the table of the cases finished so far is written (the others
        ``interrupted``); ``resume`` continues.
    """
    folder = None if out is None else Path(out).resolve()
    if resume:
        if model is not None or vary or seeds is not None or overrides or zip:
            raise ModelError("--resume DIR continues the sweep saved in DIR: give no MODEL, "
                             "--vary, --seeds, --zip or --set")
        data, vary, seeds, zip, cases = _saved_cases(folder)
    else:
        data = base_data(model, overrides)
        cases = expand(model, vary, seeds, zip, overrides)
        if folder is not None:
            _claim(folder)
    rows: dict[str, dict] = {}
    if folder is not None and resume:
        for case in cases:
            row = stored_row(folder / CASES / case.id)
            if row is not None:
                rows[case.id] = row
    todo = [c for c in cases if c.id not in rows]
    display = SweepDisplay(len(todo), quiet)
    if resume:
        display.say(f"{folder}: {len(cases) - len(todo)} of {len(cases)} cases finished, "
                    f"{len(todo)} to run")
    if not todo:
        return _write(folder, cases, rows, vary, data)
    with connect(scheduler, workers, client, threads) as conn:
        if folder is not None:
            (folder / CASES).mkdir(parents=True, exist_ok=True)
            if not resume:
                (folder / SPEC).write_text(json.dumps(_spec(data, dict(vary or {}), seeds, zip,
                                                            cases), indent=1))
        try:
            _execute(conn, todo, rows, folder, threads, display)
        except KeyboardInterrupt:
            for case in todo:
                rows.setdefault(case.id, {"status": "interrupted",
                                          "message": "the sweep was interrupted"})
            _write(folder, cases, rows, vary, data)
            raise
    return _write(folder, cases, rows, vary, data)


def _execute(conn, todo: list[Case], rows: dict, folder: Path | None, threads: int,
             display: SweepDisplay) -> None:
    display.say(f"sweep of {len(todo)} case{'s' if len(todo) != 1 else ''} on "
                f"{conn.where} ({conn.workers} workers, {conn.threads} threads)")
    if conn.dashboard:
        display.say(f"dashboard: {conn.dashboard}" + (
            "" if conn.served else " (not served: install bokeh to see it)"))
    ex = Execution(conn.client, threads)
    try:
        for case in todo:
            ex.submit(case.id, case.model,
                      None if folder is None else str(folder / CASES / case.id))
        with display:
            for case_id, row in ex.results(on_tick=lambda: display.tick(ex.running())):
                rows[case_id] = row
                display.done(row.get("status"), ex.running())
    except BaseException:
        ex.cancel()
        raise


def _write(folder: Path | None, cases: list[Case], rows: dict, vary, data: dict
           ) -> pd.DataFrame:
    df = frame(cases, rows)
    if folder is not None:
        from bemdem.sweep.figure import plot_sweep

        write_table(folder, df)
        plot_sweep(folder / FIGURE, df, list(vary or {}), f"sweep of {data.get('name')}")
    return df
