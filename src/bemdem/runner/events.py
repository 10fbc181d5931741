"""Typed events of a run, for a notebook, a GUI or the console to follow or stop it.

``bemdem.run(model, on_event=handler)`` calls ``handler(event)`` with each of these as the
run goes; a handler that raises :class:`StopRun` ends the run, which is then recorded with
``status: interrupted`` and keeps everything computed so far.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Event", "PhaseStarted", "PhaseFinished", "StageStarted", "StageFinished",
           "CouplingIteration", "PartnerSolved", "DemProgress", "Note", "StopRun"]


class StopRun(Exception):  # noqa: N818 (a request, not an error)
    """Raised by an ``on_event`` handler to stop the run at the next event."""


@dataclass(frozen=True)
class Event:
    """Base of every event."""


@dataclass(frozen=True)
class PhaseStarted(Event):
    """A phase of the run begins: ``phase`` is its timing key (``build``, ``solve``,
    ``dem``, ``condense``, ``coupling``, ``probes``, ``validation``, ``field``,
    ``output``, ``figures``), ``text`` says what it does."""

    phase: str
    text: str


@dataclass(frozen=True)
class PhaseFinished(Event):
    """A phase ended after ``seconds``."""

    phase: str
    text: str
    seconds: float


@dataclass(frozen=True)
class StageStarted(Event):
    """Stage ``stage`` (0-based) of ``stages`` of an excavation begins, with ``support``
    (the fraction of the support load left)."""

    stage: int
    stages: int
    support: float


@dataclass(frozen=True)
class StageFinished(Event):
    """A stage ended: its convergence, coupling iterations, seconds, the wall's radial
    displacement at the named points (m) and the bonds broken so far."""

    stage: int
    stages: int
    support: float
    converged: bool
    iterations: int
    seconds: float
    wall: dict
    broken_tension: int
    broken_shear: int


@dataclass(frozen=True)
class CouplingIteration(Event):
    """One coupling iteration's convergence test (paper eq. 24): ``residual`` against
    ``tolerance`` (None before there are two iterates), and the action-reaction mismatch
    ``force_residual``."""

    iteration: int
    residual: float | None
    tolerance: float | None
    force_residual: float | None = None


@dataclass(frozen=True)
class PartnerSolved(Event):
    """Subdomain ``partner`` was solved in coupling iteration ``iteration``."""

    iteration: int
    partner: str
    seconds: float


@dataclass(frozen=True)
class DemProgress(Event):
    """The explicit DEM (or DEM/FEM) loop's state: simulated ``time`` (s), ``step``, and
    the mean unbalanced-force ratio, with the ``target`` ratio of an equilibrium run (None
    for a timed ramp-and-hold, whose end is ``end_time``)."""

    time: float
    step: int
    unbalanced_ratio: float
    target: float | None = None
    end_time: float | None = None


@dataclass(frozen=True)
class Note(Event):
    """A remark worth showing (``text``)."""

    text: str
