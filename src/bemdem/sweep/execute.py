"""The cases on Dask: the client (an embedded cluster or an existing one), the task that
runs one case, submission, and the results as they come.

The embedded cluster is a :class:`distributed.LocalCluster` of worker processes, one per
core with one thread each, each holding one case at a time (``worker-saturation`` 1); a
worker dying mid-case lets the scheduler give the case to another worker once
(``allowed-failures`` 1), then the case is lost.  Every worker
imports bemdem once before its first case (:class:`_Prepare`, also on an existing
cluster) and every case runs numba on ``threads`` threads, so that workers do not fight
over the cores (distributed's nanny already sets ``OMP_NUM_THREADS=1`` and the BLAS
threads to 1 in the workers it spawns).
"""

from __future__ import annotations

import contextlib
import json
import logging
import os
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

from distributed import WorkerPlugin

from bemdem.errors import BemdemError, ModelError

__all__ = ["connect", "Connection", "Execution", "run_case", "ROW_FILE", "TOPIC",
           "CONNECT_TIMEOUT"]

#: the row a case's task writes into its folder (exact floats, for --resume)
ROW_FILE = "sweep_row.json"
#: the event topic a task announces its start on
TOPIC = "bemdem-sweep"
#: seconds to reach an existing scheduler before giving up
CONNECT_TIMEOUT = 5.0


class _Prepare(WorkerPlugin):
    """A worker plugin: bemdem (and numba) imported when the worker joins, before its
    first case, and numba's threads set; the embedded cluster's workers also ignore
    Ctrl-C (SIGINT reaches the whole process group: the client stops the sweep and closes
    the cluster)."""

    name = "bemdem-sweep-prepare"

    def __init__(self, threads: int = 1, ignore_interrupt: bool = False):
        self.threads = threads
        self.ignore_interrupt = ignore_interrupt

    def setup(self, worker) -> None:
        import numba

        import bemdem.runner.pipeline  # noqa: F401

        numba.set_num_threads(min(self.threads, numba.config.NUMBA_NUM_THREADS))
        if self.ignore_interrupt:
            import signal

            with contextlib.suppress(ValueError):  # not the main thread
                signal.signal(signal.SIGINT, signal.SIG_IGN)


def run_case(model, folder: str | None, case: str, threads: int = 1) -> dict:
    """The task of one case: :func:`bemdem.run` of ``model`` into ``folder`` (or in
    memory), its status, message, run time and headline results.

    A failure is a row with status ``failed`` and the message, never an exception, so that
    a failing case stops no other; with a folder, the row is also written as
    :data:`ROW_FILE` there.
    """
    import numba

    from bemdem.runner.pipeline import run
    from bemdem.sweep.headline import headline

    _announce(case)
    numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
    t0 = time.perf_counter()
    try:
        result = run(model, out=folder, quiet=True, overwrite=folder is not None)
        row = {"status": result.status, "message": result.summary.get("message"),
               **headline(result.summary, result.probes)}
    except BemdemError as exc:
        row = {"status": "failed", "message": str(exc)}
    except Exception as exc:
        row = {"status": "failed", "message": f"internal error: {type(exc).__name__}: {exc}"}
    row["seconds"] = time.perf_counter() - t0
    if folder is not None:
        path = Path(folder) / ROW_FILE
        tmp = path.with_suffix(".tmp")
        Path(folder).mkdir(parents=True, exist_ok=True)
        tmp.write_text(json.dumps(row, allow_nan=True))
        os.replace(tmp, path)
    return row


def _announce(case: str) -> None:
    try:
        from distributed import get_worker

        get_worker().log_event(TOPIC, {"case": case, "state": "started"})
    except (ImportError, ValueError):  # not on a worker (run directly)
        pass


@dataclass
class Connection:
    """A client and what the user is told about it.

    Attributes
    ----------
    client : the :class:`distributed.Client`
    where : ``an embedded cluster of 2 worker processes`` or ``tcp://host:port``
    dashboard : the dashboard's address, or None
    served : whether the dashboard is served (bokeh installed), else only its address
    workers, threads : the cluster's worker count and threads in total
    """

    client: object
    where: str
    dashboard: str | None
    served: bool
    workers: int
    threads: int


def _dashboard_served() -> bool:
    import importlib.util

    return importlib.util.find_spec("bokeh") is not None


@contextlib.contextmanager
def connect(scheduler: str | None = None, workers: int | None = None, client=None,
            threads: int = 1, timeout: float = CONNECT_TIMEOUT) -> Iterator[Connection]:
    """A client for the sweep, closed afterwards unless it was given.

    Parameters
    ----------
    scheduler : address of an existing scheduler (``tcp://host:port``); None starts an
        embedded :class:`distributed.LocalCluster`
    workers : the embedded cluster's worker processes (default: one per core)
    client : a :class:`distributed.Client` to use as it is (neither closed nor changed
        but for the worker plugin)
    threads : numba threads per case
    timeout : seconds to reach ``scheduler``

    Raises
    ------
    ModelError
        An address that is not one, or a scheduler not reached within ``timeout``;
        ``workers`` below 1 or with ``scheduler``.
    """
    from distributed import Client

    if client is not None:
        yield _connection(client, "the given client")
        return
    if scheduler is not None:
        if workers is not None:
            raise ModelError("--workers sizes the embedded cluster; an existing one "
                             "(--scheduler) has the workers it has")
        try:
            c = Client(scheduler, timeout=timeout)
        except (OSError, TimeoutError, ValueError, TypeError) as exc:
            raise ModelError(f"--scheduler {scheduler}: cannot reach a Dask scheduler there "
                             f"within {timeout:g} s ({type(exc).__name__}: {exc}); "
                             "check the address (tcp://HOST:PORT) and that the scheduler "
                             "runs") from None
        try:
            yield _connection(c, scheduler)
        finally:
            c.close()
        return
    n = (os.cpu_count() or 1) if workers is None else workers
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise ModelError(f"--workers must be a whole number of at least 1 (got {workers!r})")
    import dask
    from distributed import LocalCluster

    with dask.config.set({"distributed.scheduler.allowed-failures": 1,
                          "distributed.scheduler.worker-saturation": 1.0}):
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                               silence_logs=logging.ERROR)
    try:
        c = Client(cluster)
        try:
            yield _connection(c, f"an embedded cluster of {n} worker process"
                              f"{'es' if n != 1 else ''}", cluster.dashboard_link, threads,
                              embedded=True)
        finally:
            c.close()
    finally:
        cluster.close()


def _connection(client, where: str, dashboard: str | None = None, threads: int = 1,
                embedded: bool = False) -> Connection:
    client.register_plugin(_Prepare(threads, ignore_interrupt=embedded))
    if dashboard is None:
        with contextlib.suppress(Exception):
            dashboard = client.dashboard_link
    info = client.nthreads()
    return Connection(client, where, dashboard, _dashboard_served(), len(info),
                      sum(info.values()))


class Execution:
    """The cases submitted to a client, and their rows as they finish.

    Parameters
    ----------
    client : a :class:`distributed.Client`
    threads : numba threads per case
    """

    def __init__(self, client, threads: int = 1):
        self.client = client
        self.threads = threads
        self.futures: dict = {}
        self.started: set[str] = set()
        self.finished: set[str] = set()
        self.lock = threading.Lock()
        self.subscribed = False
        with contextlib.suppress(Exception):
            client.subscribe_topic(TOPIC, self._on_event)
            self.subscribed = True

    def _on_event(self, event) -> None:
        msg = event[1] if isinstance(event, tuple) and len(event) == 2 else event
        if isinstance(msg, dict) and msg.get("state") == "started":
            with self.lock:
                self.started.add(str(msg.get("case")))

    def submit(self, case: str, model, folder: str | None) -> None:
        """Submit one case (retried once by the scheduler if its task raises)."""
        future = self.client.submit(run_case, model, folder, case, self.threads,
                                    key=f"bemdem-case-{case}-{time.time_ns()}", pure=False,
                                    retries=1)
        self.futures[future] = case

    def running(self) -> int:
        """Cases started and not finished (announced by their tasks); without the events,
        the cases the cluster's threads can hold."""
        with self.lock:
            if self.subscribed and self.started:
                return len(self.started - self.finished)
        pending = len(self.futures) - len(self.finished)
        return min(pending, sum(self.client.nthreads().values()))

    def results(self, tick: float = 0.5,
                on_tick: Callable[[], None] | None = None) -> Iterator[tuple[str, dict]]:
        """``(case, row)`` of each case as it finishes; ``on_tick`` is called at least
        every ``tick`` seconds while waiting.  A case whose workers died is ``lost``."""
        from distributed import as_completed

        queue = as_completed(list(self.futures))
        last = time.monotonic()
        while not queue.is_empty():
            done = queue.next_batch(block=False) if queue.has_ready() else []
            for future in done:
                case = self.futures[future]
                with self.lock:
                    self.finished.add(case)
                yield case, _row_of(future)
            if on_tick is not None and time.monotonic() - last >= tick:
                on_tick()
                last = time.monotonic()
            if not done:
                time.sleep(0.05)

    def cancel(self) -> None:
        """Cancel every case not finished."""
        with contextlib.suppress(Exception):
            self.client.cancel([f for f, c in self.futures.items() if c not in self.finished])


def _row_of(future) -> dict:
    if future.status == "finished":
        return future.result()
    if future.status == "cancelled":
        return {"status": "interrupted", "message": "cancelled"}
    exc = future.exception()
    name = type(exc).__name__
    if name == "KilledWorker":
        return {"status": "lost", "message": "the worker running it died, and again on its "
                "retry (killed, or out of memory?)"}
    return {"status": "failed", "message": f"{name}: {exc}"}
