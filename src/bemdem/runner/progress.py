"""The run's reporter: phase timings, events to the caller, and the console printer.

:class:`Reporter` times the phases of a run (``summary.json`` ``timings``) and hands
every :mod:`~bemdem.runner.events` event to the subscribers: the caller's ``on_event`` and,
unless quiet, a :class:`ConsolePrinter`.  On a terminal the printer shows a live status
line (the phase, the stage k of N, the DEM's unbalanced ratio against its target and an
estimate of the time left); written to a file or a pipe it prints plain, unwrapped lines
that can be grepped.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from contextlib import contextmanager

from bemdem.runner import events as ev

__all__ = ["Reporter", "ConsolePrinter"]


class Reporter:
    """Times phases and dispatches events.

    Parameters
    ----------
    subscribers : callables taking one event each; an ``on_event`` of the caller may raise
        :class:`~bemdem.runner.events.StopRun` to stop the run
    """

    def __init__(self, subscribers: list[Callable[[ev.Event], None]] | None = None):
        self.subscribers = [s for s in (subscribers or []) if s is not None]
        self.timings: dict[str, float] = {}

    def emit(self, event: ev.Event) -> None:
        """Hand ``event`` to every subscriber, in order."""
        for sub in self.subscribers:
            sub(event)

    def close(self) -> None:
        """The run is over (finished, failed or interrupted): subscribers with a
        ``close()`` (the console's live status line) tidy up."""
        for sub in self.subscribers:
            close = getattr(sub, "close", None)
            if callable(close):
                close()

    def note(self, text: str) -> None:
        """Emit a :class:`~bemdem.runner.events.Note`."""
        self.emit(ev.Note(text))

    @contextmanager
    def phase(self, key: str, text: str):
        """Time a phase under ``timings[key]`` (summed over repeats) and emit its start and
        end."""
        t0 = time.perf_counter()
        self.emit(ev.PhaseStarted(key, text))
        try:
            yield
        finally:
            dt = time.perf_counter() - t0
            self.timings[key] = self.timings.get(key, 0.0) + dt
        self.emit(ev.PhaseFinished(key, text, dt))

    def dem_progress(self, target: float | None = None, end_time: float | None = None
                     ) -> Callable[[dict], None]:
        """A callback for the DEM drivers' diagnostics that emits
        :class:`~bemdem.runner.events.DemProgress`."""

        def progress(diag: dict) -> None:
            self.emit(ev.DemProgress(float(diag["time"]), int(diag["step"]),
                                     float(diag["unbalanced_ratio"]), target, end_time))

        return progress

    def coupling_progress(self, tolerance: float | None) -> Callable[[dict], None]:
        """A callback for :func:`bemdem.coupling.couple`'s progress dictionaries that emits
        :class:`~bemdem.runner.events.CouplingIteration` and
        :class:`~bemdem.runner.events.PartnerSolved`."""

        def progress(d: dict) -> None:
            if "partner" in d:
                self.emit(ev.PartnerSolved(int(d.get("iteration", 0)), str(d["partner"]),
                                           float(d.get("seconds", 0.0))))
            elif d.get("event") == "iteration" or "residual" in d:
                r, fr = d.get("residual"), d.get("force_residual")
                self.emit(ev.CouplingIteration(
                    int(d.get("iteration", 0)), None if r is None else float(r),
                    d.get("tolerance", tolerance), None if fr is None else float(fr)))

        return progress


def _eta(seconds: float) -> str:
    if not math.isfinite(seconds) or seconds < 0:
        return "?"
    return f"{seconds:.0f} s" if seconds < 120 else f"{seconds / 60:.1f} min"


class ConsolePrinter:
    """Prints events on stderr: a live status on a terminal, plain lines otherwise.

    Parameters
    ----------
    console : a ``rich.console.Console`` (default: one on stderr)
    interval : seconds between two plain DEM progress lines when not on a terminal
    """

    def __init__(self, console=None, interval: float = 5.0):
        if console is None:
            from rich.console import Console

            console = Console(stderr=True, highlight=False)
        self.console = console
        self.live = bool(console.is_terminal)
        self.interval = interval
        self._status = None
        self._title = ""
        self._stage = ""
        self._t_stage0: float | None = None
        self._last_plain = 0.0

    def close(self) -> None:
        """Stop the live status line left by a phase that did not finish."""
        if self._status is not None:
            self._status.stop()
            self._status = None

    def _line(self, text: str) -> None:
        if self.live:
            self.console.print(text)
        else:
            self.console.print(text, markup=False, soft_wrap=True, highlight=False)

    def _update(self, text: str) -> None:
        if self._status is not None:
            self._status.update(f"{self._title}{self._stage}: {text}")
        elif time.monotonic() - self._last_plain >= self.interval:
            self._last_plain = time.monotonic()
            self._line(f"  {self._stage.strip(' ,')}{' ' if self._stage else ''}{text}")

    def __call__(self, event: ev.Event) -> None:
        if isinstance(event, ev.PhaseStarted):
            self._title = event.text
            if self.live:
                self._status = self.console.status(event.text)
                self._status.start()
            else:
                self._line(f"start {event.text}")
        elif isinstance(event, ev.PhaseFinished):
            if self._status is not None:
                self._status.stop()
                self._status = None
            done = "[green]done[/]" if self.live else "done"
            self._line(f"{done} {event.text} ({event.seconds:.2f} s)")
        elif isinstance(event, ev.StageStarted):
            if event.stage == 0 or self._t_stage0 is None:
                self._t_stage0 = time.monotonic()
                self._k0 = event.stage
            self._stage = f", stage {event.stage + 1} of {event.stages} " \
                          f"(support {event.support:.3g})"
            done = event.stage - self._k0
            if done > 0:
                left = (time.monotonic() - self._t_stage0) / done * (event.stages - event.stage)
                self._stage += f", about {_eta(left)} left"
            self._update("starting")
        elif isinstance(event, ev.StageFinished):
            w = event.wall
            self._line(
                f"  stage {event.stage + 1} of {event.stages}: support {event.support:.3g}, "
                f"{'converged' if event.converged else 'NOT converged'} in {event.iterations} "
                f"iteration(s), {event.seconds:.1f} s; crown u_r {w.get('crown', math.nan):.4g}"
                f" m, springline {w.get('springline_right', math.nan):.4g} m; bonds broken "
                f"{event.broken_tension} (tension) {event.broken_shear} (shear)")
        elif isinstance(event, ev.CouplingIteration):
            r = "-" if event.residual is None else f"{event.residual:.3g}"
            tol = "" if event.tolerance is None else f" (tolerance {event.tolerance:.3g})"
            self._line(f"  iteration {event.iteration}: residual (eq. 24) {r}{tol}")
        elif isinstance(event, ev.PartnerSolved):
            self._update(f"iteration {event.iteration}: solved '{event.partner}' "
                         f"({event.seconds:.2f} s)")
        elif isinstance(event, ev.DemProgress):
            goal = ""
            if event.target is not None:
                goal = f" (target {event.target:.2g})"
            elif event.end_time:
                goal = f" ({100 * event.time / event.end_time:.0f}% of the protocol)"
            self._update(f"DEM t = {event.time:.4g} s, step {event.step}, unbalanced ratio "
                         f"{event.unbalanced_ratio:.2g}{goal}")
        elif isinstance(event, ev.Note):
            # as written: a note's brackets ("[0.5, 0.5]") are not markup
            self.console.print(event.text, markup=False, soft_wrap=True, highlight=False)
