r"""The coupling loop of paper section 4.3: solve the subdomains in turn until eq. 24 holds.

The unknown is the vector ``x`` of the interface displacements handed to the Dirichlet
sides, concatenated interface by interface in the order of the ``interfaces`` list (each
block the row-major flattening of an ``[n, 2]`` array).  One coupling iteration is the
fixed-point map ``x_tilde = H(x)``:

- the subdomains are solved once each, in the solve order (the solving-sequence array
  from the back to the front);
- a subdomain takes its conditions from its neighbours' latest states: on an interface
  where it is the Dirichlet side it receives the current iterate ``x``; where it is the
  Neumann side it receives minus the force its neighbour has just reported there (action
  and reaction), relaxed with ``beta`` (eq. 26);
- ``x_tilde`` collects the displacements the Neumann sides computed on their interfaces.

Convergence is eq. 24, ``|x_tilde - x| / |x_tilde| < tolerance``; otherwise the accelerator
gives the next iterate, ``x = accelerator.update(x, x_tilde)`` (eq. 25 for constant
relaxation).  The first iteration hands zero displacements to the Dirichlet sides (paper),
unless ``initial`` gives a starting guess.

"From the back to the front and back again"
--------------------------------------------
The paper runs "through the solving sequence array from the back to the front and back
again".  Here the way back is the transfer of the Neumann sides' displacements, through the
relaxation or accelerator, to the Dirichlet sides at the back of the array, which starts
the next pass; it carries no extra solves.  Literally re-solving on the way back would
solve the subdomain at the front of the array (the turning point) twice in a row with the
same input, solve the one at the back twice in a row across iterations, and hand the
intermediate ones unrelaxed displacements, so that an iteration would no longer be a map
of ``x`` alone that eq. 25 or an accelerator could relax.  The solving sequence guarantees
that on every interface the Dirichlet side is solved before the Neumann side, so one pass
uses only forces of the same pass: each partner is solved at most once per iteration.  A
partner whose conditions are identical to those of its previous solve is not solved again
and its previous states are reused (a subdomain without interfaces is solved once; a
Neumann side whose statically determinate neighbour hands it the same force every
iteration is solved once); partners are assumed to answer equal conditions equally.

Force relaxation (eq. 26): ``f_next = beta f_new + (1 - beta) f_old``, with ``f_new`` minus
the Dirichlet side's latest reaction and ``f_old`` the force handed to the Neumann side in
the previous iteration; the first iteration hands ``f_new``.  ``beta = 1`` (the default)
keeps ``H`` a map of ``x`` alone, which the accelerators assume.

The returned states are those of the partners' last solves: after convergence the Dirichlet
sides hold the last iterate ``x``, the Neumann sides the last ``x_tilde`` (within the
tolerance of each other).  Not converging within ``max_iterations`` is not an error
(``converged=False``); divergence raises :class:`~bemdem.errors.SolverError` with the
partial :class:`Result` attached as ``err.result``.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field

import numpy as np

from ..errors import ModelError, SolverError
from .accelerators import Accelerator, _relaxation
from .criteria import DivergenceMonitor, force_mismatch, relative_change
from .protocol import DIRICHLET, NEUMANN, Condition, Interface, Partner, State, as_nodal
from .sequence import Sequence

__all__ = ["Result", "couple"]


@dataclass(eq=False)
class Result:
    """Outcome of :func:`couple`: the final interface states and the iteration history.

    Attributes
    ----------
    converged : bool
        True if eq. 24 held within ``max_iterations``.
    iterations : int
        Number of coupling iterations run (each solves every partner once at most).
    residuals : list of float
        Eq. 24 value ``|x_tilde - x| / |x_tilde|`` of each iteration.
    force_residuals : list of float
        Action-reaction mismatch ``|f_a + f_b| / max(|f_a|, |f_b|)`` over all interfaces,
        from the forces the partners reported in each iteration (0 for ``beta = 1`` and
        partners that return the force they were given).
    states : dict of str to dict of str to State
        ``states[interface key][subdomain name]``: the state of the last solve, ``[n, 2]``.
    solves : dict of str to int
        Number of solves of each partner.
    costs : dict of str to list of dict
        ``last_cost()`` of each solve of each partner that provides it, with its iteration.
    history : list of dict
        One entry per iteration: ``iteration``, ``residual``, ``residual_norm``
        (``|x_tilde - x|``), ``force_residual``, ``solved``, ``skipped``, ``seconds`` and,
        after an update, ``accelerator`` (its ``to_dict()``).
    status : str
        ``"converged"``, ``"max_iterations"``, ``"diverged"`` (non-finite values or residual
        growth) or ``"failed"`` (a partner, the accelerator or ``progress`` raised).
    tolerance : float
        The eq. 24 tolerance used.
    sequence : dict
        ``Sequence.to_dict()`` of the solving sequence used.
    accelerator : dict
        ``to_dict()`` of the accelerator at the end.
    """

    converged: bool
    iterations: int
    residuals: list[float]
    force_residuals: list[float]
    states: dict[str, dict[str, State]]
    solves: dict[str, int]
    costs: dict[str, list[dict]]
    history: list[dict]
    status: str = "converged"
    tolerance: float = 0.0
    sequence: dict = field(default_factory=dict)
    accelerator: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        """JSON-ready summary (for ``summary.json``); states as maximum displacement and
        force resultant per interface side."""
        interfaces = {
            key: {
                name: {
                    "max_displacement": float(np.max(np.linalg.norm(s.u, axis=1), initial=0.0)),
                    "resultant_force": [float(v) for v in s.f.sum(axis=0)],
                }
                for name, s in sides.items()
            }
            for key, sides in self.states.items()
        }
        return _jsonable(
            {
                "converged": self.converged,
                "status": self.status,
                "iterations": self.iterations,
                "tolerance": self.tolerance,
                "residuals": self.residuals,
                "force_residuals": self.force_residuals,
                "solves": self.solves,
                "costs": self.costs,
                "history": self.history,
                "sequence": self.sequence,
                "accelerator": self.accelerator,
                "interfaces": interfaces,
            }
        )


@dataclass(frozen=True)
class _Slot:
    """One interface as the loop sees it: sides, node count and block of ``x``."""

    key: str
    dirichlet: str
    neumann: str
    nodes: int
    block: slice


def couple(
    partners: Mapping[str, Partner],
    interfaces: Iterable[Interface],
    sequence: Sequence,
    accelerator: Accelerator,
    tolerance: float = 1e-4,
    max_iterations: int = 50,
    beta: float = 1.0,
    progress: Callable[[dict], None] | None = None,
    *,
    initial: Mapping[str, np.ndarray] | None = None,
    node_tolerance: float = 1e-6,
) -> Result:
    """Iterate the partners to a coupled equilibrium (paper section 4.3, eqs. 24-26).

    Parameters
    ----------
    partners : mapping of str to Partner
        Every subdomain of ``sequence``, by name.
    interfaces : iterable of Interface
        The interfaces; their order fixes the layout of the unknown vector ``x``.
    sequence : Sequence
        The solving sequence (:func:`~bemdem.coupling.solving_sequence`): solve order and
        the Dirichlet and Neumann side of every interface.
    accelerator : Accelerator
        Relaxation or acceleration of the displacement iterate (``Constant`` for eq. 25,
        ``Aitken``, ``IQNILS``).  ``accelerator.new_step()`` is called first, so calling
        ``couple`` once per load step with the same accelerator lets IQN-ILS reuse columns.
    tolerance : float, optional
        Eq. 24 tolerance, > 0 (default ``1e-4``).
    max_iterations : int, optional
        Most coupling iterations, >= 1 (default 50).
    beta : float, optional
        Relaxation of the forces handed to the Neumann sides, eq. 26, ``0 < beta <= 1``
        (default 1: none).
    progress : callable, optional
        Called with a dict after each partner solve (``event="solve"``, ``iteration``,
        ``partner``, ``seconds``) and after each iteration (``event="iteration"``,
        ``iteration``, ``residual``, ``residual_norm``, ``force_residual``, ``converged``).
    initial : mapping of str to ndarray [n, 2], optional
        Starting displacements of the Dirichlet side of some interfaces (default zero, as
        in the paper), e.g. the previous load step's answer.
    node_tolerance : float, optional
        Matched interface nodes of the two sides may differ by this fraction of the
        interface's coordinate scale (default ``1e-6``).

    Returns
    -------
    Result
        ``converged=False`` (``status="max_iterations"``) if eq. 24 did not hold in time.

    Raises
    ------
    ModelError
        On bad parameters (named, e.g. ``beta``), partners that do not match the sequence
        or the interfaces, or interface nodes that do not match.
    SolverError
        On divergence (non-finite values or residual growth, see
        :class:`~bemdem.coupling.DivergenceMonitor`) or a partner's failure; the partial
        result is attached as ``err.result``.  Other errors raised by partners pass
        through, also with ``err.result`` attached.
    """
    interfaces = list(interfaces)
    tolerance = _positive("tolerance", tolerance)
    if isinstance(max_iterations, bool) or not isinstance(max_iterations, int | np.integer):
        raise ModelError(f"coupling: max_iterations must be an integer, got {max_iterations!r}")
    if max_iterations < 1:
        raise ModelError(f"coupling: max_iterations = {max_iterations!r} must be >= 1")
    beta = _relaxation("coupling", "beta", beta)
    node_tolerance = _positive("node_tolerance", node_tolerance)
    for method in ("update", "new_step", "to_dict"):
        if not callable(getattr(accelerator, method, None)):
            raise ModelError(f"coupling: the accelerator {accelerator!r} has no {method}()")

    slots, by_partner = _layout(partners, interfaces, sequence, node_tolerance)
    x = _initial(slots, initial)

    accelerator.new_step()
    monitor = DivergenceMonitor(name="coupling")
    order = list(sequence.solve_order)
    latest: dict[tuple[str, str], State] = {}
    previous: dict[str, dict[str, Condition]] = {}
    handed: dict[str, np.ndarray] = {}
    solves = {name: 0 for name in order}
    costs: dict[str, list[dict]] = {name: [] for name in order}
    residuals: list[float] = []
    force_residuals: list[float] = []
    history: list[dict] = []

    def result(converged: bool, status: str) -> Result:
        states: dict[str, dict[str, State]] = {}
        for (key, name), state in latest.items():
            states.setdefault(key, {})[name] = state
        return Result(
            converged=converged,
            iterations=len(history),
            residuals=list(residuals),
            force_residuals=list(force_residuals),
            states=states,
            solves=dict(solves),
            costs={k: list(v) for k, v in costs.items()},
            history=list(history),
            status=status,
            tolerance=tolerance,
            sequence=sequence.to_dict(),
            accelerator=accelerator.to_dict(),
        )

    diverged = False
    try:
        for iteration in range(1, max_iterations + 1):
            started = time.perf_counter()
            solved: list[str] = []
            skipped: list[str] = []
            for name in order:
                conditions: dict[str, Condition] = {}
                for slot in by_partner[name]:
                    if slot.dirichlet == name:
                        values = x[slot.block].reshape(slot.nodes, 2).copy()
                        conditions[slot.key] = Condition(DIRICHLET, values)
                    else:
                        f_new = -latest[(slot.key, slot.dirichlet)].f
                        f_old = handed.get(slot.key)
                        f = (
                            f_new
                            if f_old is None or beta == 1.0
                            else (beta * f_new + (1.0 - beta) * f_old)
                        )
                        handed[slot.key] = f
                        conditions[slot.key] = Condition(NEUMANN, f.copy())
                if _same(conditions, previous.get(name)):
                    skipped.append(name)
                    continue
                partner = partners[name]
                t0 = time.perf_counter()
                states = partner.solve(conditions)
                seconds = time.perf_counter() - t0
                for key, state in _checked(name, states, by_partner[name]).items():
                    latest[(key, name)] = state
                previous[name] = conditions
                solves[name] += 1
                solved.append(name)
                last_cost = getattr(partner, "last_cost", None)
                if callable(last_cost):
                    cost = last_cost()
                    if cost is not None:
                        costs[name].append({"iteration": iteration, **dict(cost)})
                if progress is not None:
                    progress(
                        {
                            "event": "solve",
                            "iteration": iteration,
                            "partner": name,
                            "seconds": seconds,
                        }
                    )

            x_tilde = np.concatenate(
                [latest[(s.key, s.neumann)].u.ravel() for s in slots] or [np.zeros(0)]
            )
            f_d = [latest[(s.key, s.dirichlet)].f.ravel() for s in slots] or [np.zeros(0)]
            f_n = [latest[(s.key, s.neumann)].f.ravel() for s in slots] or [np.zeros(0)]
            residual = relative_change(x_tilde, x)
            residual_norm = float(np.linalg.norm(x_tilde - x))
            force_residual = force_mismatch(np.concatenate(f_n), np.concatenate(f_d))
            residuals.append(residual)
            force_residuals.append(force_residual)
            converged = residual < tolerance
            history.append(
                {
                    "iteration": iteration,
                    "residual": residual,
                    "residual_norm": residual_norm,
                    "force_residual": force_residual,
                    "solved": solved,
                    "skipped": skipped,
                    "seconds": time.perf_counter() - started,
                }
            )
            try:
                monitor.check(
                    iteration, residual_norm, x_tilde, scale=float(np.linalg.norm(x_tilde))
                )
            except SolverError as err:
                diverged = True
                raise SolverError(
                    f"{err}; lower the relaxation (alpha, beta) or use an accelerator "
                    "(Aitken, IQN-ILS)"
                ) from err
            if progress is not None:
                progress(
                    {
                        "event": "iteration",
                        "iteration": iteration,
                        "residual": residual,
                        "residual_norm": residual_norm,
                        "force_residual": force_residual,
                        "converged": converged,
                    }
                )
            if converged:
                return result(True, "converged")
            x_next = np.asarray(accelerator.update(x, x_tilde), dtype=np.float64).ravel()
            if x_next.shape != x.shape or not np.all(np.isfinite(x_next)):
                what = accelerator.to_dict().get("type", type(accelerator).__name__)
                diverged = True
                raise SolverError(
                    f"coupling: accelerator {what!r} returned an iterate of shape "
                    f"{x_next.shape} (expected {x.shape}) or with non-finite values at "
                    f"iteration {iteration}"
                )
            x = x_next
            history[-1]["accelerator"] = accelerator.to_dict()
    except Exception as err:
        status = "diverged" if diverged else "failed"
        try:
            err.result = result(False, status)
        except AttributeError:  # exceptions without a __dict__
            pass
        raise
    return result(False, "max_iterations")


def _positive(name: str, value) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        raise ModelError(f"coupling: {name} must be a number, got {value!r}")
    if not (math.isfinite(value) and value > 0.0):
        raise ModelError(f"coupling: {name} = {value!r} must be finite and > 0")
    return float(value)


def _layout(
    partners: Mapping[str, Partner],
    interfaces: list[Interface],
    sequence: Sequence,
    node_tolerance: float,
) -> tuple[list[_Slot], dict[str, list[_Slot]]]:
    """Check partners, interfaces and sequence against each other; lay out ``x``."""
    names = set(sequence.order)
    if sorted(sequence.solve_order) != sorted(sequence.order):
        raise ModelError("coupling: the sequence's solve order is not a permutation of its array")
    missing = [n for n in sequence.order if n not in partners]
    extra = [n for n in partners if n not in names]
    if missing:
        raise ModelError(
            f"coupling: no partner for subdomain(s) {_quoted(missing)} of the sequence"
        )
    if extra:
        raise ModelError(f"coupling: partner(s) {_quoted(extra)} are not in the solving sequence")
    for key, partner in partners.items():
        if not isinstance(partner, Partner):
            raise ModelError(
                f"coupling: partner {key!r} does not implement the partner protocol (name, "
                "is_supported, interface_nodes, solve)"
            )
        if partner.name != key:
            raise ModelError(f"coupling: partner registered as {key!r} is named {partner.name!r}")

    keys = [itf.key for itf in interfaces]
    repeated = sorted({k for k in keys if keys.count(k) > 1})
    if repeated:
        raise ModelError(f"coupling: interface key(s) {_quoted(repeated)} used twice")
    unknown = sorted({k for k, _ in sequence.kinds} - set(keys))
    if unknown:
        raise ModelError(
            f"coupling: the sequence has conditions on unknown interface(s) {_quoted(unknown)}"
        )
    position = {name: i for i, name in enumerate(sequence.solve_order)}
    slots: list[_Slot] = []
    by_partner: dict[str, list[_Slot]] = {name: [] for name in sequence.order}
    start = 0
    for itf in interfaces:
        for side in itf.sides:
            if side not in partners:
                raise ModelError(
                    f"coupling: interface {itf.key!r} names an unknown subdomain {side!r}"
                )
        kinds = {side: sequence.kinds.get((itf.key, side)) for side in itf.sides}
        if sorted(map(str, kinds.values())) != [DIRICHLET, NEUMANN]:
            raise ModelError(
                f"coupling: interface {itf.key!r} needs one Dirichlet and one Neumann side in "
                f"the solving sequence, got {kinds}"
            )
        d = itf.a if kinds[itf.a] == DIRICHLET else itf.b
        n = itf.other(d)
        if position[d] > position[n]:
            raise ModelError(
                f"coupling: on interface {itf.key!r} the Neumann side {n!r} is solved before the "
                f"Dirichlet side {d!r}; build the sequence with solving_sequence()"
            )
        count = _matched_nodes(partners, itf, node_tolerance)
        slot = _Slot(itf.key, d, n, count, slice(start, start + 2 * count))
        start += 2 * count
        slots.append(slot)
        by_partner[itf.a].append(slot)
        by_partner[itf.b].append(slot)
    return slots, by_partner


def _matched_nodes(partners: Mapping[str, Partner], itf: Interface, tolerance: float) -> int:
    """Number of nodes of ``itf``; ModelError if the two sides' nodes do not match."""
    xy = {
        side: as_nodal(
            partners[side].interface_nodes(itf.key),
            f"interface {itf.key!r} nodes of subdomain {side!r}",
        )
        for side in itf.sides
    }
    a, b = xy[itf.a], xy[itf.b]
    if len(a) != len(b):
        raise ModelError(
            f"interface {itf.key!r}: subdomain {itf.a!r} has {len(a)} nodes but {itf.b!r} has "
            f"{len(b)}"
        )
    if len(a) == 0:
        raise ModelError(f"interface {itf.key!r} has no nodes")
    both = np.vstack([a, b])
    scale = max(float(np.ptp(both, axis=0).max()), float(np.abs(both).max()))
    gap = float(np.max(np.linalg.norm(a - b, axis=1)))
    if gap > tolerance * scale:
        raise ModelError(
            f"interface {itf.key!r}: the nodes of {itf.a!r} and {itf.b!r} do not match one to "
            f"one (largest distance {gap:.3e})"
        )
    return len(a)


def _initial(slots: list[_Slot], initial: Mapping[str, np.ndarray] | None) -> np.ndarray:
    x = np.zeros(slots[-1].block.stop if slots else 0)
    if not initial:
        return x
    by_key = {s.key: s for s in slots}
    for key, values in initial.items():
        if key not in by_key:
            raise ModelError(f"coupling: initial displacements given for unknown interface {key!r}")
        slot = by_key[key]
        arr = as_nodal(values, f"initial displacements on interface {key!r}")
        if arr.shape != (slot.nodes, 2):
            raise ModelError(
                f"coupling: initial displacements on interface {key!r} have shape {arr.shape}, "
                f"expected {(slot.nodes, 2)}"
            )
        x[slot.block] = arr.ravel()
    return x


def _checked(name: str, states, slots: list[_Slot]) -> dict[str, State]:
    """The partner's answer on its interfaces, as States; SolverError naming it if wrong."""
    if not isinstance(states, Mapping):
        raise SolverError(
            f"partner {name!r} returned {type(states).__name__}, not a dict of States"
        )
    out: dict[str, State] = {}
    for slot in slots:
        state = states.get(slot.key)
        if not isinstance(state, State):
            raise SolverError(f"partner {name!r} returned no State for interface {slot.key!r}")
        if state.u.shape != (slot.nodes, 2):
            raise SolverError(
                f"partner {name!r} returned shape {state.u.shape} on interface {slot.key!r}, "
                f"expected {(slot.nodes, 2)}"
            )
        if not (np.all(np.isfinite(state.u)) and np.all(np.isfinite(state.f))):
            raise SolverError(
                f"partner {name!r} returned non-finite values on interface {slot.key!r}"
            )
        out[slot.key] = state
    return out


def _same(conditions: dict[str, Condition], before: dict[str, Condition] | None) -> bool:
    """True if ``conditions`` equal ``before`` key by key, kind and value."""
    if before is None or conditions.keys() != before.keys():
        return False
    return all(
        c.kind == before[k].kind and np.array_equal(c.values, before[k].values)
        for k, c in conditions.items()
    )


def _jsonable(value):
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    return value


def _quoted(names: Iterable[str]) -> str:
    return ", ".join(repr(n) for n in names)
