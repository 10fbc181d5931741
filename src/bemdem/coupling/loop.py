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
    """One interface as the loop sees it.

    Attributes
    ----------
    key : str
        The interface key.
    dirichlet, neumann : str
        The subdomains that receive displacements and forces on it.
    nodes : int
        Number of matched interface nodes.
    block : slice
        The interface's block of the unknown vector ``x`` (``2 * nodes`` entries).
    """

    key: str
    dirichlet: str
    neumann: str
    nodes: int
    block: slice


@dataclass(frozen=True, eq=False)
class _Measures:
    """What the convergence test (eq. 24) finds at the end of one iteration.

    Attributes
    ----------
    x_tilde : ndarray
        The displacements the Neumann sides computed, laid out as ``x``.
    residual : float
        Eq. 24 value ``|x_tilde - x| / |x_tilde|``.
    residual_norm : float
        ``|x_tilde - x|``.
    force_residual : float
        Action-reaction mismatch of the reported interface forces.
    converged : bool
        True if ``residual < tolerance`` (eq. 24).
    """

    x_tilde: np.ndarray
    residual: float
    residual_norm: float
    force_residual: float
    converged: bool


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
        Called with a dict after each partner solve and after each iteration; see Notes.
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

    Notes
    -----
    ``progress`` receives two kinds of event, as plain dicts with exactly these keys:

    After each partner solve (a partner skipped because its conditions did not change
    sends none):

    - ``"event"`` : str, ``"solve"``;
    - ``"iteration"`` : int, the coupling iteration, from 1;
    - ``"partner"`` : str, the name of the partner just solved;
    - ``"seconds"`` : float, wall-clock time of its ``solve()`` call [s].

    After each iteration, once its eq. 24 value is known and the divergence check has
    passed (the iteration that diverges sends none):

    - ``"event"`` : str, ``"iteration"``;
    - ``"iteration"`` : int, the coupling iteration, from 1;
    - ``"residual"`` : float, the eq. 24 value ``|x_tilde - x| / |x_tilde|`` (the entry
      of ``Result.residuals``);
    - ``"residual_norm"`` : float, ``|x_tilde - x|`` [m];
    - ``"force_residual"`` : float, the action-reaction mismatch
      ``|f_a + f_b| / max(|f_a|, |f_b|)`` (the entry of ``Result.force_residuals``);
    - ``"converged"`` : bool, ``residual < tolerance``: this is the last iteration;
    - ``"tolerance"`` : float, the eq. 24 tolerance;
    - ``"max_iterations"`` : int, the most iterations this call runs.

    An exception raised by ``progress`` ends the loop like a partner's failure
    (``status="failed"``, partial result attached).
    """
    interfaces = list(interfaces)
    tolerance, max_iterations, beta, node_tolerance = _parameters(
        tolerance, max_iterations, beta, node_tolerance
    )
    _check_accelerator(accelerator)
    slots, by_partner = _layout(partners, interfaces, sequence, node_tolerance)
    x = _initial(slots, initial)
    accelerator.new_step()
    loop = _Loop(
        partners=partners,
        sequence=sequence,
        accelerator=accelerator,
        tolerance=tolerance,
        max_iterations=max_iterations,
        beta=beta,
        progress=progress,
        slots=slots,
        by_partner=by_partner,
        x=x,
    )
    return loop.run()


@dataclass(eq=False)
class _Loop:
    """The state of one :func:`couple` call between and during its iterations.

    Each iteration runs the phases in turn: :meth:`solve_sequence` (conditions from the
    neighbours, solves, checked states), :meth:`convergence_test` (eq. 24),
    :meth:`record`, :meth:`check_divergence`, :meth:`report_iteration` and, unless
    converged, :meth:`accelerate` (eq. 25 or an accelerator).

    Attributes
    ----------
    partners, sequence, accelerator, tolerance, max_iterations, beta, progress
        As given to :func:`couple` (checked).
    slots : list of _Slot
        The interfaces in the order of ``x``.
    by_partner : dict of str to list of _Slot
        The interfaces of each partner.
    x : ndarray
        The current iterate: displacements handed to the Dirichlet sides.
    order : list of str
        The solve order.
    monitor : DivergenceMonitor
        The divergence check of the residual norms.
    latest : dict of (str, str) to State
        ``latest[(interface key, partner)]``: the state of the partner's last solve.
    previous : dict of str to dict of str to Condition
        The conditions of each partner's last solve.
    handed : dict of str to ndarray
        The force last handed to the Neumann side of each interface (``f_old`` of eq. 26).
    solves, costs, residuals, force_residuals, history
        The records that become the :class:`Result`.
    diverged : bool
        True once divergence has been detected (status ``"diverged"``, not ``"failed"``).
    """

    partners: Mapping[str, Partner]
    sequence: Sequence
    accelerator: Accelerator
    tolerance: float
    max_iterations: int
    beta: float
    progress: Callable[[dict], None] | None
    slots: list[_Slot]
    by_partner: dict[str, list[_Slot]]
    x: np.ndarray
    order: list[str] = field(init=False)
    monitor: DivergenceMonitor = field(init=False)
    latest: dict[tuple[str, str], State] = field(default_factory=dict)
    previous: dict[str, dict[str, Condition]] = field(default_factory=dict)
    handed: dict[str, np.ndarray] = field(default_factory=dict)
    solves: dict[str, int] = field(init=False)
    costs: dict[str, list[dict]] = field(init=False)
    residuals: list[float] = field(default_factory=list)
    force_residuals: list[float] = field(default_factory=list)
    history: list[dict] = field(default_factory=list)
    diverged: bool = False

    def __post_init__(self) -> None:
        self.monitor = DivergenceMonitor(name="coupling")
        self.order = list(self.sequence.solve_order)
        self.solves = {name: 0 for name in self.order}
        self.costs = {name: [] for name in self.order}

    def run(self) -> Result:
        """Iterate until eq. 24 holds or ``max_iterations`` have run.

        Returns
        -------
        Result
            Status ``"converged"`` or ``"max_iterations"``.

        Raises
        ------
        Exception
            Whatever a phase raises, with the partial :class:`Result` attached as
            ``err.result`` (status ``"diverged"`` or ``"failed"``).
        """
        try:
            for iteration in range(1, self.max_iterations + 1):
                if self.iterate(iteration):
                    return self.result(True, "converged")
        except Exception as err:
            self.attach_result(err)
            raise
        return self.result(False, "max_iterations")

    def iterate(self, iteration: int) -> bool:
        """Run one coupling iteration, ``x_tilde = H(x)``, and the update of ``x``.

        Parameters
        ----------
        iteration : int
            The iteration number, from 1.

        Returns
        -------
        bool
            True if eq. 24 holds (``x`` is then left as it is).
        """
        started = time.perf_counter()
        solved, skipped = self.solve_sequence(iteration)
        measures = self.convergence_test()
        self.record(iteration, measures, solved, skipped, started)
        self.check_divergence(iteration, measures)
        self.report_iteration(iteration, measures)
        if measures.converged:
            return True
        self.accelerate(iteration, measures.x_tilde)
        return False

    def solve_sequence(self, iteration: int) -> tuple[list[str], list[str]]:
        """Solve the partners once each, in the solve order, on their neighbours' latest states.

        A partner whose conditions equal those of its previous solve is skipped and its
        previous states are kept.

        Parameters
        ----------
        iteration : int
            The iteration number, from 1.

        Returns
        -------
        solved, skipped : list of str
            The partners solved and those skipped, in the solve order.
        """
        solved: list[str] = []
        skipped: list[str] = []
        for name in self.order:
            conditions = self.conditions(name)
            if _same(conditions, self.previous.get(name)):
                skipped.append(name)
                continue
            self.solve(iteration, name, conditions)
            solved.append(name)
        return solved, skipped

    def conditions(self, name: str) -> dict[str, Condition]:
        """The conditions of partner ``name`` on each of its interfaces.

        Parameters
        ----------
        name : str
            The partner.

        Returns
        -------
        dict of str to Condition
            The current iterate ``x`` where it is the Dirichlet side; the relaxed force of
            eq. 26 (:meth:`relaxed_force`) where it is the Neumann side.
        """
        conditions: dict[str, Condition] = {}
        for slot in self.by_partner[name]:
            if slot.dirichlet == name:
                values = self.x[slot.block].reshape(slot.nodes, 2).copy()
                conditions[slot.key] = Condition(DIRICHLET, values)
            else:
                conditions[slot.key] = Condition(NEUMANN, self.relaxed_force(slot).copy())
        return conditions

    def relaxed_force(self, slot: _Slot) -> np.ndarray:
        """The force for the Neumann side of ``slot``, eq. 26, remembered as ``f_old``.

        ``f_next = beta f_new + (1 - beta) f_old``, with ``f_new`` minus the Dirichlet
        side's latest reaction (action and reaction) and ``f_old`` the force handed in the
        previous iteration; ``f_new`` itself in the first iteration or for ``beta = 1``.

        Parameters
        ----------
        slot : _Slot
            The interface.

        Returns
        -------
        ndarray, shape [n, 2]
            The nodal forces exerted on the Neumann side [N/m].
        """
        f_new = -self.latest[(slot.key, slot.dirichlet)].f
        f_old = self.handed.get(slot.key)
        if f_old is None or self.beta == 1.0:
            f = f_new
        else:
            f = self.beta * f_new + (1.0 - self.beta) * f_old
        self.handed[slot.key] = f
        return f

    def solve(self, iteration: int, name: str, conditions: dict[str, Condition]) -> None:
        """Solve partner ``name``, keep its checked states and cost, report the solve.

        Parameters
        ----------
        iteration : int
            The iteration number, from 1.
        name : str
            The partner.
        conditions : dict of str to Condition
            Its conditions (:meth:`conditions`).

        Raises
        ------
        SolverError
            If the partner's answer is not a finite State of the right shape on each of
            its interfaces.
        """
        partner = self.partners[name]
        t0 = time.perf_counter()
        states = partner.solve(conditions)
        seconds = time.perf_counter() - t0
        for key, state in _checked(name, states, self.by_partner[name]).items():
            self.latest[(key, name)] = state
        self.previous[name] = conditions
        self.solves[name] += 1
        last_cost = getattr(partner, "last_cost", None)
        if callable(last_cost):
            cost = last_cost()
            if cost is not None:
                self.costs[name].append({"iteration": iteration, **dict(cost)})
        if self.progress is not None:
            self.progress(
                {"event": "solve", "iteration": iteration, "partner": name, "seconds": seconds}
            )

    def convergence_test(self) -> _Measures:
        """Eq. 24 on the Neumann sides' displacements, and the force mismatch.

        Returns
        -------
        _Measures
            ``x_tilde``, ``|x_tilde - x| / |x_tilde|``, ``|x_tilde - x|``, the
            action-reaction mismatch of the latest interface forces, and whether eq. 24
            holds.
        """
        empty = [np.zeros(0)]
        x_tilde = np.concatenate(
            [self.latest[(s.key, s.neumann)].u.ravel() for s in self.slots] or empty
        )
        f_d = [self.latest[(s.key, s.dirichlet)].f.ravel() for s in self.slots] or empty
        f_n = [self.latest[(s.key, s.neumann)].f.ravel() for s in self.slots] or empty
        residual = relative_change(x_tilde, self.x)
        return _Measures(
            x_tilde=x_tilde,
            residual=residual,
            residual_norm=float(np.linalg.norm(x_tilde - self.x)),
            force_residual=force_mismatch(np.concatenate(f_n), np.concatenate(f_d)),
            converged=residual < self.tolerance,
        )

    def record(
        self,
        iteration: int,
        measures: _Measures,
        solved: list[str],
        skipped: list[str],
        started: float,
    ) -> None:
        """Append the iteration to the residuals and the history of the Result.

        Parameters
        ----------
        iteration : int
            The iteration number, from 1.
        measures : _Measures
            The iteration's convergence test.
        solved, skipped : list of str
            The partners solved and skipped.
        started : float
            ``time.perf_counter()`` at the start of the iteration.
        """
        self.residuals.append(measures.residual)
        self.force_residuals.append(measures.force_residual)
        self.history.append(
            {
                "iteration": iteration,
                "residual": measures.residual,
                "residual_norm": measures.residual_norm,
                "force_residual": measures.force_residual,
                "solved": solved,
                "skipped": skipped,
                "seconds": time.perf_counter() - started,
            }
        )

    def check_divergence(self, iteration: int, measures: _Measures) -> None:
        """Stop on non-finite values or residual growth (:class:`DivergenceMonitor`).

        Parameters
        ----------
        iteration : int
            The iteration number, from 1.
        measures : _Measures
            The iteration's convergence test.

        Raises
        ------
        SolverError
            On divergence, with advice on relaxation; sets ``diverged``.
        """
        x_tilde = measures.x_tilde
        try:
            self.monitor.check(
                iteration, measures.residual_norm, x_tilde, scale=float(np.linalg.norm(x_tilde))
            )
        except SolverError as err:
            self.diverged = True
            raise SolverError(
                f"{err}; lower the relaxation (alpha, beta) or use an accelerator (Aitken, IQN-ILS)"
            ) from err

    def report_iteration(self, iteration: int, measures: _Measures) -> None:
        """Send the ``"iteration"`` event to ``progress`` (keys in :func:`couple`).

        Parameters
        ----------
        iteration : int
            The iteration number, from 1.
        measures : _Measures
            The iteration's convergence test.
        """
        if self.progress is None:
            return
        self.progress(
            {
                "event": "iteration",
                "iteration": iteration,
                "residual": measures.residual,
                "residual_norm": measures.residual_norm,
                "force_residual": measures.force_residual,
                "converged": measures.converged,
                "tolerance": self.tolerance,
                "max_iterations": self.max_iterations,
            }
        )

    def accelerate(self, iteration: int, x_tilde: np.ndarray) -> None:
        """Replace ``x`` by the accelerator's next iterate (eq. 25 for ``Constant``).

        Parameters
        ----------
        iteration : int
            The iteration number, from 1.
        x_tilde : ndarray
            The Neumann sides' displacements, ``H(x)``.

        Raises
        ------
        SolverError
            If the next iterate has the wrong shape or non-finite values; sets ``diverged``.
        """
        x_next = np.asarray(self.accelerator.update(self.x, x_tilde), dtype=np.float64).ravel()
        if x_next.shape != self.x.shape or not np.all(np.isfinite(x_next)):
            what = self.accelerator.to_dict().get("type", type(self.accelerator).__name__)
            self.diverged = True
            raise SolverError(
                f"coupling: accelerator {what!r} returned an iterate of shape "
                f"{x_next.shape} (expected {self.x.shape}) or with non-finite values at "
                f"iteration {iteration}"
            )
        self.x = x_next
        self.history[-1]["accelerator"] = self.accelerator.to_dict()

    def result(self, converged: bool, status: str) -> Result:
        """The :class:`Result` of the iterations run so far.

        Parameters
        ----------
        converged : bool
            Whether eq. 24 held.
        status : str
            ``"converged"``, ``"max_iterations"``, ``"diverged"`` or ``"failed"``.

        Returns
        -------
        Result
            Copies of the records; the states of the partners' last solves.
        """
        states: dict[str, dict[str, State]] = {}
        for (key, name), state in self.latest.items():
            states.setdefault(key, {})[name] = state
        return Result(
            converged=converged,
            iterations=len(self.history),
            residuals=list(self.residuals),
            force_residuals=list(self.force_residuals),
            states=states,
            solves=dict(self.solves),
            costs={k: list(v) for k, v in self.costs.items()},
            history=list(self.history),
            status=status,
            tolerance=self.tolerance,
            sequence=self.sequence.to_dict(),
            accelerator=self.accelerator.to_dict(),
        )

    def attach_result(self, err: Exception) -> None:
        """Attach the partial Result to ``err`` as ``err.result``, if it takes attributes.

        Parameters
        ----------
        err : Exception
            The error that ends the loop; status ``"diverged"`` if divergence was detected,
            else ``"failed"``.
        """
        status = "diverged" if self.diverged else "failed"
        try:
            err.result = self.result(False, status)
        except AttributeError:  # exceptions without a __dict__
            pass


def _parameters(tolerance, max_iterations, beta, node_tolerance) -> tuple[float, int, float, float]:
    """The loop's numeric parameters, checked.

    Returns
    -------
    tolerance, max_iterations, beta, node_tolerance
        As floats (``max_iterations`` as given); ModelError naming a bad one.
    """
    tolerance = _positive("tolerance", tolerance)
    if isinstance(max_iterations, bool) or not isinstance(max_iterations, int | np.integer):
        raise ModelError(f"coupling: max_iterations must be an integer, got {max_iterations!r}")
    if max_iterations < 1:
        raise ModelError(f"coupling: max_iterations = {max_iterations!r} must be >= 1")
    beta = _relaxation("coupling", "beta", beta)
    node_tolerance = _positive("node_tolerance", node_tolerance)
    return tolerance, max_iterations, beta, node_tolerance


def _check_accelerator(accelerator) -> None:
    """ModelError unless ``accelerator`` has ``update``, ``new_step`` and ``to_dict``."""
    for method in ("update", "new_step", "to_dict"):
        if not callable(getattr(accelerator, method, None)):
            raise ModelError(f"coupling: the accelerator {accelerator!r} has no {method}()")


def _positive(name: str, value) -> float:
    """``value`` as a float if it is a finite number > 0, else ModelError naming ``name``."""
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
    """Check partners, interfaces and sequence against each other; lay out ``x``.

    Parameters
    ----------
    partners, interfaces, sequence, node_tolerance
        As given to :func:`couple`.

    Returns
    -------
    slots : list of _Slot
        The interfaces, in the given order, with consecutive blocks of ``x``.
    by_partner : dict of str to list of _Slot
        The interfaces of each subdomain of the sequence.

    Raises
    ------
    ModelError
        If they do not fit together.
    """
    _check_partners(partners, sequence)
    _check_interface_keys(interfaces, sequence)
    position = {name: i for i, name in enumerate(sequence.solve_order)}
    slots: list[_Slot] = []
    by_partner: dict[str, list[_Slot]] = {name: [] for name in sequence.order}
    start = 0
    for itf in interfaces:
        d, n = _sides(partners, itf, sequence, position)
        count = _matched_nodes(partners, itf, node_tolerance)
        slot = _Slot(itf.key, d, n, count, slice(start, start + 2 * count))
        start += 2 * count
        slots.append(slot)
        by_partner[itf.a].append(slot)
        by_partner[itf.b].append(slot)
    return slots, by_partner


def _check_partners(partners: Mapping[str, Partner], sequence: Sequence) -> None:
    """ModelError unless the partners are the sequence's subdomains and implement Partner."""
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


def _check_interface_keys(interfaces: list[Interface], sequence: Sequence) -> None:
    """ModelError on a repeated interface key or a sequence condition on an unknown one."""
    keys = [itf.key for itf in interfaces]
    repeated = sorted({k for k in keys if keys.count(k) > 1})
    if repeated:
        raise ModelError(f"coupling: interface key(s) {_quoted(repeated)} used twice")
    unknown = sorted({k for k, _ in sequence.kinds} - set(keys))
    if unknown:
        raise ModelError(
            f"coupling: the sequence has conditions on unknown interface(s) {_quoted(unknown)}"
        )


def _sides(
    partners: Mapping[str, Partner],
    itf: Interface,
    sequence: Sequence,
    position: Mapping[str, int],
) -> tuple[str, str]:
    """The Dirichlet and the Neumann side of ``itf``.

    Parameters
    ----------
    partners : mapping of str to Partner
        The partners.
    itf : Interface
        The interface.
    sequence : Sequence
        The solving sequence.
    position : mapping of str to int
        Each subdomain's place in the solve order.

    Returns
    -------
    dirichlet, neumann : str
        The two sides.

    Raises
    ------
    ModelError
        If a side is unknown, the sides do not get one condition of each kind, or the
        Neumann side is solved before the Dirichlet side.
    """
    for side in itf.sides:
        if side not in partners:
            raise ModelError(f"coupling: interface {itf.key!r} names an unknown subdomain {side!r}")
    kinds = {side: sequence.kinds.get((itf.key, side)) for side in itf.sides}
    if sorted(map(str, kinds.values())) != sorted([DIRICHLET, NEUMANN]):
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
    return d, n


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
    """The first iterate ``x``: zero (paper) except on the interfaces ``initial`` gives.

    Raises
    ------
    ModelError
        On an unknown interface key or an array of the wrong shape.
    """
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
    """``value`` with numpy arrays and scalars as lists and Python numbers, keys as str."""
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
    """``names`` as a comma-separated list of reprs, for messages."""
    return ", ".join(repr(n) for n in names)
