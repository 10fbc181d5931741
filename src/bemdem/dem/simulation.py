"""The explicit DEM solver: neighbour lists, contact forces, central differences.

One :class:`Simulation` owns a :class:`~bemdem.dem.state.Discs` state, its
:class:`~bemdem.dem.bonds.Bonds`, the unbonded neighbour pairs (rebuilt by a cell list
with a skin when a particle has moved half the skin since the last build) and the time.
Each step computes the bond and pair forces (numba, in parallel over contacts), then
sums them per particle and advances it by paper eqs. 7-12 (in parallel over particles).
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass

import numpy as np

from bemdem.dem import _kernels as K
from bemdem.dem.bonds import Bonds, ContactLaw
from bemdem.dem.state import Discs
from bemdem.errors import ModelError, SolverError

__all__ = ["BOND_STATE", "DISC_STATE", "Damping", "Simulation", "Wall", "interrupt_of",
           "keyboard_interrupts"]


def interrupt_of(exc: BaseException) -> KeyboardInterrupt | None:
    """The :class:`KeyboardInterrupt` behind ``exc`` (its cause or context chain), if any.

    Ctrl-C that arrives while a numba kernel runs can surface as ``SystemError:
    CPUDispatcher(<function ...>) returned a result with an exception set``, the
    ``KeyboardInterrupt`` its cause (CPython's check of a C function's result): it is an
    interruption, not an internal error.
    """
    seen: set[int] = set()
    cur: BaseException | None = exc
    while cur is not None and id(cur) not in seen:
        if isinstance(cur, KeyboardInterrupt):
            return cur
        seen.add(id(cur))
        cur = cur.__cause__ or cur.__context__
    return None


@contextmanager
def keyboard_interrupts() -> Iterator[None]:
    """Re-raise a ``SystemError`` that wraps Ctrl-C (see :func:`interrupt_of`) as the
    :class:`KeyboardInterrupt` it is, so that a run stopped inside a kernel ends as
    interrupted (exit code 130), not with an internal error."""
    try:
        yield
    except SystemError as exc:
        if interrupt_of(exc) is None:
            raise
        raise KeyboardInterrupt(f"interrupted in a kernel ({exc})") from exc


def _interruptible(method):
    @functools.wraps(method)
    def wrapper(*args, **kwargs):
        with keyboard_interrupts():
            return method(*args, **kwargs)

    return wrapper


@dataclass(frozen=True)
class Damping:
    """Energy dissipation for quasi-static or dynamic runs.

    ``kind``:

    - ``"local"``: Cundall's non-viscous damping, ``F_d = F - alpha |F| sign(v)`` per degree
      of freedom (Cundall 1987), ``coefficient`` = alpha in [0, 1);
    - ``"viscous"``: contact dashpots ``c = 2 xi sqrt(m_eff k)`` in parallel with both
      springs, ``coefficient`` = the damping ratio xi >= 0;
    - ``"none"``.
    """

    kind: str = "local"
    coefficient: float = 0.7

    def __post_init__(self):
        if self.kind not in ("local", "viscous", "none"):
            raise ModelError(f"damping kind must be local, viscous or none (got {self.kind!r})")
        if self.kind == "local" and not 0 <= self.coefficient < 1:
            raise ModelError(
                f"local damping coefficient must be in [0, 1) (got {self.coefficient})"
            )
        if self.kind == "viscous" and not self.coefficient >= 0:
            raise ModelError(f"viscous damping ratio must be >= 0 (got {self.coefficient})")


@dataclass
class Wall:
    """A straight rigid wall through ``point`` with unit ``normal`` pointing into the domain,
    moving at ``velocity``; linear spring contact with Coulomb friction."""

    point: tuple[float, float]
    normal: tuple[float, float]
    velocity: tuple[float, float] = (0.0, 0.0)


DISC_STATE = ("x0", "u", "v", "theta", "omega", "fix", "vpres", "f_ext", "m_ext")
BOND_STATE = ("d0", "ft", "state", "t_break", "x_break", "c0")
JOINT_STATE = ("state", "ft", "rot")


def _restored(current: np.ndarray, saved, key: str) -> np.ndarray:
    """``saved`` as a C-contiguous array of ``current``'s dtype, checked for its shape."""
    out = np.ascontiguousarray(saved, dtype=current.dtype)
    if out.shape != current.shape:
        raise ModelError(f"restore_state: '{key}' has shape {out.shape}, the model "
                         f"{current.shape} (a state saved from another model?)")
    return out


class Simulation:
    """Explicit dynamics of bonded discs.

    Parameters
    ----------
    discs : the particle state (modified in place as the simulation runs)
    bonds : the bonds (modified in place: tangential forces, breaks)
    law : spring constants, default strengths (for bonds without their own, see
        :meth:`Bonds.set_strengths`) and friction; unbonded pairs use ``law.kn``, ``law.kt``
    damping : local (default, alpha = 0.7), viscous or none
    walls : optional rigid walls (same kn, kt and friction as the particles)
    dt : time step; default ``safety * dt_crit``; a step above ``dt_crit`` is refused
    safety : fraction of the critical step used by default
    skin : neighbour-list skin, m (default a tenth of the mean radius)
    """

    def __init__(self, discs: Discs, bonds: Bonds, law: ContactLaw,
                 damping: Damping | None = None, walls=(), dt: float | None = None,
                 safety: float = 0.8, skin: float | None = None):
        self.discs = discs
        self.bonds = bonds
        self.law = law
        bonds.strengths_from(law)
        self.damping = damping or Damping()
        self.walls = list(walls)
        self.time = 0.0
        self.steps = 0
        self.skin = float(skin) if skin is not None else 0.1 * float(np.mean(discs.radius))
        if not self.skin > 0:
            raise ModelError(f"neighbour skin must be positive (got {self.skin})")
        n = discs.n
        self._wall_arr = np.zeros((len(self.walls), 5))
        self._wall_ft = np.zeros((n, len(self.walls)))
        self._sync_walls()
        self._bptr, self._bid, self._bsgn = K.incidence(n, bonds.i, bonds.j)
        self._bpartner = K.partners(n, self._bptr, self._bid, self._bsgn, bonds.i, bonds.j)
        nb = bonds.n
        self._bf = np.zeros((nb, 2))
        self._bmi = np.zeros(nb)
        self._bmj = np.zeros(nb)
        self._ci = np.zeros(0, dtype=np.int64)
        self._cj = np.zeros(0, dtype=np.int64)
        self._cft = np.zeros(0)
        self._cptr_first = np.zeros(n + 1, dtype=np.int64)
        self.rebuilds = 0
        self._hold_at = -1
        self._rebuild()
        self.fvec = np.zeros((n, 2))
        self.mvec = np.zeros(n)
        self.f_add = np.zeros((n, 2))
        self.m_add = np.zeros(n)
        self.work = np.zeros(n)
        self._drift = np.zeros(n)
        self.dt_crit = self.critical_time_step()
        if dt is None:
            if not np.isfinite(self.dt_crit):
                raise ModelError(
                    "no bond, contact or wall to estimate the critical time step from; give dt"
                )
            dt = safety * self.dt_crit
        if not dt > 0:
            raise ModelError(f"time step must be positive (got {dt})")
        if dt > self.dt_crit:
            raise ModelError(
                f"time step {dt:.4g} s is above the critical step {self.dt_crit:.4g} s "
                f"(stiffest contact kn = {max(bonds.kn.max(initial=0), law.kn):.4g} N/m, "
                f"lightest particle {discs.mass.min():.4g} kg); use dt <= {self.dt_crit:.4g}"
            )
        self.dt = float(dt)

    # -------------------------------------------------------------- neighbours
    def _sync_walls(self):
        for k, w in enumerate(self.walls):
            nrm = np.asarray(w.normal, float)
            nrm = nrm / np.linalg.norm(nrm)
            self._wall_arr[k, :2] = w.point
            self._wall_arr[k, 2:4] = nrm
            self._wall_arr[k, 4] = np.dot(w.velocity, [-nrm[1], nrm[0]])

    @_interruptible
    def _rebuild(self):
        d = self.discs
        ci, cj, ft, ptr = K.neighbour_pairs(
            d.positions, d.radius, self.skin, self._bptr, self._bpartner,
            self._cptr_first, self._cj, self._cft,
        )
        self._ci, self._cj, self._cft, self._cptr_first = ci, cj, ft, ptr
        self._cptr, self._cid, self._csgn = K.incidence(d.n, ci, cj)
        nc = ci.shape[0]
        self._cf = np.zeros((nc, 2))
        self._cmi = np.zeros(nc)
        self._cmj = np.zeros(nc)
        self._x_build = d.u.copy()
        self.rebuilds += 1

    def rebuild_neighbours(self) -> None:
        """Rebuild the list of unbonded neighbour pairs from the current positions.

        Pairs whose centres are closer than the sum of their radii plus the skin enter
        the list; a pair kept from the previous list keeps its tangential force.  The
        contact forces are reset to zero (the next :meth:`step` recomputes them).  Call it
        after the positions change other than through :meth:`step` (e.g. a restored
        state).
        """
        self._rebuild()

    @property
    def bond_forces(self) -> np.ndarray:
        """Force of each bond on its first particle ``bonds.i`` ``[nb, 2]``, N, global frame.

        The second particle ``bonds.j`` receives the opposite force.  Broken bonds carry
        their compressive contact force (zero when apart).  The array is the one the
        last :meth:`step` wrote (read-only view).
        """
        view = self._bf.view()
        view.flags.writeable = False
        return view

    @property
    def contact_pairs(self) -> tuple[np.ndarray, np.ndarray]:
        """The current unbonded neighbour pairs ``(ci, cj)``, two int arrays ``[nc]``.

        The list holds every pair within the neighbour skin, touching or not; it changes
        at each neighbour rebuild.  Row ``c`` of :attr:`contact_forces` belongs to the
        pair ``(ci[c], cj[c])``.
        """
        ci = self._ci.view()
        cj = self._cj.view()
        ci.flags.writeable = False
        cj.flags.writeable = False
        return ci, cj

    @property
    def contact_forces(self) -> np.ndarray:
        """Force of each unbonded pair on its first particle ``ci`` ``[nc, 2]``, N, global frame.

        The second particle ``cj`` receives the opposite force; pairs not in contact have
        zero force.  Rows follow :attr:`contact_pairs`; the array is the one the last
        :meth:`step` wrote (zero right after a neighbour rebuild; read-only view).
        """
        view = self._cf.view()
        view.flags.writeable = False
        return view

    @property
    def pairs(self) -> np.ndarray:
        """Current unbonded neighbour pairs ``[c, 2]`` (within the skin; touching or not)."""
        return np.column_stack([self._ci, self._cj])

    # -------------------------------------------------------------- state
    def save_state(self) -> dict[str, np.ndarray]:
        """Copies of everything that changes while the simulation runs.

        Returns
        -------
        dict of str to ndarray
            Flat keys: ``discs.<a>`` for ``a`` in :data:`DISC_STATE` and ``discs.moving``
            (the degrees of freedom :meth:`prescribe` moves), ``bonds.<a>`` for ``a`` in
            :data:`BOND_STATE` (and ``bonds.joint.<a>`` for ``a`` in :data:`JOINT_STATE`
            for flat joints), the unbonded pairs with their tangential spring forces
            ``contacts.i``, ``contacts.j``, ``contacts.ft``, the walls ``walls.state``
            (point, normal, tangential speed) and ``walls.ft``, and the clock and work
            ``sim.time``, ``sim.steps``, ``sim.hold_at``, ``sim.work`` (0-d arrays for the
            scalars), ready for ``numpy.savez``.
        """
        d, b = self.discs, self.bonds
        out = {f"discs.{a}": getattr(d, a).copy() for a in DISC_STATE}
        moving = getattr(self, "_moving", None)
        out["discs.moving"] = np.zeros((d.n, 2), bool) if moving is None else moving.copy()
        out.update({f"bonds.{a}": getattr(b, a).copy() for a in BOND_STATE})
        if b.joint is not None:
            out.update({f"bonds.joint.{a}": getattr(b.joint, a).copy() for a in JOINT_STATE})
        out["contacts.i"] = self._ci.copy()
        out["contacts.j"] = self._cj.copy()
        out["contacts.ft"] = self._cft.copy()
        out["walls.state"] = self._wall_arr.copy()
        out["walls.ft"] = self._wall_ft.copy()
        out["sim.time"] = np.array(self.time)
        out["sim.steps"] = np.array(self.steps, dtype=np.int64)
        out["sim.hold_at"] = np.array(self._hold_at, dtype=np.int64)
        out["sim.work"] = self.work.copy()
        return out

    def restore_state(self, arrays: dict[str, np.ndarray]) -> None:
        """Put back a state from :meth:`save_state` of a simulation of the same model.

        The arrays are copied in (C-contiguous, of this simulation's dtypes) and the
        neighbour list is rebuilt (:meth:`rebuild_neighbours`), the saved pairs' tangential
        spring forces carried over; the simulation then continues as the saved one did,
        to round-off (the pair list may be ordered differently).  The contact, wall and
        motion entries are optional (a state without them starts with none).

        Raises
        ------
        ModelError
            An array whose shape does not fit this model.
        """
        d, b = self.discs, self.bonds
        for part, obj, names in (("discs", d, DISC_STATE), ("bonds", b, BOND_STATE)):
            for a in names:
                key = f"{part}.{a}"
                setattr(obj, a, _restored(getattr(obj, a), arrays[key], key))
        if b.joint is not None:
            for a in JOINT_STATE:
                key = f"bonds.joint.{a}"
                setattr(b.joint, a, _restored(getattr(b.joint, a), arrays[key], key))
        if "discs.moving" in arrays:
            moving = np.asarray(arrays["discs.moving"], bool)
            self._moving = moving.copy() if moving.any() else None
        if "walls.state" in arrays:
            self._wall_arr = _restored(self._wall_arr, arrays["walls.state"], "walls.state")
            self._wall_ft = _restored(self._wall_ft, arrays["walls.ft"], "walls.ft")
        if "contacts.i" in arrays:
            ci = np.ascontiguousarray(arrays["contacts.i"], dtype=np.int64)
            self._ci = ci
            self._cj = np.ascontiguousarray(arrays["contacts.j"], dtype=np.int64)
            self._cft = np.ascontiguousarray(arrays["contacts.ft"], dtype=np.float64)
            ptr = np.zeros(d.n + 1, dtype=np.int64)
            np.cumsum(np.bincount(ci, minlength=d.n), out=ptr[1:])
            self._cptr_first = ptr  # CSR by first particle: the pairs are grouped by ci
        else:
            self._ci = np.zeros(0, dtype=np.int64)
            self._cj = np.zeros(0, dtype=np.int64)
            self._cft = np.zeros(0)
            self._cptr_first = np.zeros(d.n + 1, dtype=np.int64)
        self.time = float(np.asarray(arrays["sim.time"]))
        self.steps = int(np.asarray(arrays["sim.steps"]))
        if "sim.hold_at" in arrays:
            self._hold_at = int(np.asarray(arrays["sim.hold_at"]))
        self.work = _restored(self.work, arrays["sim.work"], "sim.work")
        self.rebuild_neighbours()

    # -------------------------------------------------------------- stepping
    def critical_time_step(self) -> float:
        """``2 / omega_max`` with omega_max^2 bounded by Gershgorin on ``M^-1 K``.

        Bonds and unbonded neighbour pairs count as springs ``kn``, ``kt``; each wall adds
        its normal and tangential springs.  The bound is exact for a uniform chain
        (``dt = sqrt(m / k)``).  With viscous damping of ratio xi the central-difference limit
        of a damped oscillator with half-step velocities, ``(sqrt(1 + xi^2) - xi) 2 / omega``,
        is used, with the ratio raised to ``xi sqrt(z)`` for the most connected disc (z
        contacts), whose dashpots all act on its fastest modes.
        """
        d, b = self.discs, self.bonds
        kr = (np.zeros(b.n) if b.joint is None
              else b.joint.bending_stiffness(b.kn, d.radius, b.i, b.j))
        lam = K.critical_step_bound(
            d.x0, d.u, d.radius, d.mass, d.inertia, b.i, b.j, b.kn, b.kt, kr, b.state,
            self._ci, self._cj, self.law.kn, self.law.kt, self.law.kn, self.law.kt,
            len(self.walls),
        )
        if not lam > 0:
            return np.inf
        dt = 2.0 / np.sqrt(lam)
        if self.damping.kind == "viscous":
            # the dashpots of all z contacts of a disc act on its fastest mode together:
            # its damping ratio is up to xi sqrt(z / 2) for translation (equal masses,
            # m_eff = m / 2), and sqrt(2) more for the rotation of a disc (I / r^2 = m / 2)
            z = np.diff(self._bptr) + np.diff(self._cptr)
            xi = self.damping.coefficient * np.sqrt(max(int(z.max(initial=1)), 1))
            dt *= np.sqrt(1.0 + xi * xi) - xi
        return float(dt)

    @_interruptible
    def step(self, n: int = 1, load: float | Callable[[float], float] = 1.0,
             check_every: int = 100, check_end: bool = True) -> None:
        """Advance ``n`` steps.

        ``load`` scales the external forces: a number, or a function of time (e.g. a
        ramp).  Every ``check_every`` steps and at the end (unless ``check_end`` is false:
        the caller checks) the state is checked for NaN.  Ctrl-C in a kernel raises
        :class:`KeyboardInterrupt` (see :func:`keyboard_interrupts`).
        """
        d, b, law = self.discs, self.bonds, self.law
        fj = b.joint
        alpha = self.damping.coefficient if self.damping.kind == "local" else 0.0
        xi = self.damping.coefficient if self.damping.kind == "viscous" else 0.0
        scale_of = load if callable(load) else (lambda _t, s=float(load): s)
        half_skin = 0.5 * self.skin
        for k in range(n):
            if fj is None:
                K.bond_forces(d.x0, d.u, d.v, d.omega, d.radius, d.mass, b.i, b.j, b.kn,
                              b.kt, b.d0, b.c0, b.ft, b.state, b.tensile, b.cohesion,
                              b.tan_phi, law.friction, xi, xi, self.time, self.dt, self._bf,
                              self._bmi, self._bmj, b.t_break, b.x_break)
            else:
                K.flat_joint_forces(d.x0, d.u, d.v, d.omega, d.radius, d.mass, b.i, b.j,
                                    b.kn, b.kt, b.d0, b.state, b.tensile, b.cohesion,
                                    b.tan_phi, law.friction, xi, xi, self.time, self.dt,
                                    fj.width, fj.state, fj.ft, fj.rot, self._bf, self._bmi,
                                    self._bmj, b.t_break, b.x_break)
            if self._ci.shape[0]:
                K.pair_forces(d.x0, d.u, d.v, d.omega, d.radius, d.mass, self._ci, self._cj,
                              law.kn, law.kt, self._cft, law.friction, xi, xi, self.dt,
                              self._cf, self._cmi, self._cmj)
            K.integrate(d.x0, d.u, d.v, d.theta, d.omega, d.radius, d.mass, d.inertia, d.fix,
                        d.vpres, d.f_ext, d.m_ext, float(scale_of(self.time)), self.f_add,
                        self.m_add, self._bptr,
                        self._bid, self._bsgn, self._bf, self._bmi, self._bmj, self._cptr,
                        self._cid, self._csgn, self._cf, self._cmi, self._cmj, self._wall_arr,
                        self._wall_ft, law.kn, law.kt, law.friction, alpha, self.dt,
                        self._x_build, self.fvec, self.mvec, self.work, self._drift)
            self.time += self.dt
            self.steps += 1
            if self.steps == self._hold_at:
                self.hold()
            if self.walls:
                for w in range(len(self.walls)):
                    vel = self.walls[w].velocity
                    self._wall_arr[w, 0] += vel[0] * self.dt
                    self._wall_arr[w, 1] += vel[1] * self.dt
            drift = self._drift.max()
            if not drift <= half_skin:  # also catches NaN at the step it appears
                if not np.isfinite(drift):
                    self._check_finite()
                self._rebuild()
            if (k + 1) % check_every == 0 or (check_end and k == n - 1):
                self._check_finite()

    def prescribe(self, prescribed: tuple[np.ndarray, np.ndarray], duration: float) -> None:
        """Move the degrees of freedom ``mask`` [n, 2] by ``target`` [n, 2] from where they
        are, at a constant velocity over ``duration`` s; :meth:`hold` stops them.  With
        ``duration <= 0`` they move in one step and are then held: the bonds' tangential
        springs are incremental (``f_t += k_t v_t dt``) and must see the motion."""
        mask, target = prescribed
        d = self.discs
        d.fix[:, :2] |= mask.astype(np.int8)
        self._moving = mask.copy()
        if duration <= 0:
            d.vpres[:, :2][mask] = (target / self.dt)[mask]
            self._hold_at = self.steps + 1
        else:
            d.vpres[:, :2][mask] = (target / duration)[mask]

    def hold(self) -> None:
        """Stop the motion started by :meth:`prescribe` (the degrees of freedom stay fixed)."""
        mask = getattr(self, "_moving", None)
        if mask is not None:
            self.discs.vpres[:, :2][mask] = 0.0

    def total_energy(self) -> float:
        """Kinetic plus strain energy, J."""
        return self.discs.kinetic_energy() + self.strain_energy()

    def check_finite(self) -> None:
        """Raise :class:`SolverError` if a particle's displacement or velocity is not finite.

        Raises
        ------
        SolverError
            Naming the first such particle, the step and the time; the state is kept.
        """
        self._check_finite()

    def _check_finite(self):
        d = self.discs
        bad = ~np.isfinite(d.u).all(axis=1) | ~np.isfinite(d.v).all(axis=1)
        if np.any(bad):
            p = int(np.flatnonzero(bad)[0])
            raise SolverError(
                f"DEM diverged at step {self.steps} (t = {self.time:.6g} s): particle {p} has "
                "non-finite displacement or velocity; the state reached is kept"
            )

    # -------------------------------------------------------------- diagnostics
    def strain_energy(self) -> float:
        """Elastic energy stored in bond and contact springs, J."""
        d, b, law = self.discs, self.bonds, self.law
        fj = b.joint
        if fj is None:
            return float(K.strain_energy(d.x0, d.u, d.v, d.omega, d.radius, b.i, b.j, b.kn,
                                         b.kt, b.d0, b.c0, b.ft, b.state, self._ci, self._cj,
                                         law.kn, law.kt, self._cft, law.friction, self.dt))
        none = np.zeros(0, dtype=np.int64)
        contacts = K.strain_energy(d.x0, d.u, d.v, d.omega, d.radius, none, none, b.kn, b.kt,
                                   b.d0, b.c0, b.ft, b.state, self._ci, self._cj, law.kn,
                                   law.kt, self._cft, law.friction, self.dt)
        joints = K.flat_joint_energy(d.x0, d.u, d.v, d.omega, d.radius, b.i, b.j, b.kn, b.kt,
                                     b.d0, law.friction, self.dt, fj.width, fj.state, fj.ft,
                                     fj.rot)
        return float(contacts + joints)

    @property
    def fres(self) -> np.ndarray:
        """Magnitude of the unbalanced force on each particle [n] (free components)."""
        return np.hypot(self.fvec[:, 0], self.fvec[:, 1])

    def unbalanced_ratio(self) -> float:
        """Mean unbalanced force over free particles / mean contact force magnitude."""
        free = ~(self.discs.fix[:, :2].astype(bool).all(axis=1))
        mean_res = float(self.fres[free].mean()) if np.any(free) else 0.0
        mags = np.concatenate([np.linalg.norm(self._bf, axis=1),
                               np.linalg.norm(self._cf, axis=1)])
        mags = mags[mags > 0]
        if mags.size == 0:
            return 0.0 if mean_res == 0 else np.inf
        return mean_res / float(mags.mean())

    def diagnostics(self) -> dict:
        """Energies, work of external forces, unbalanced-force ratio and bond counts."""
        return {
            "time": self.time, "step": self.steps,
            "kinetic_energy": self.discs.kinetic_energy(),
            "strain_energy": self.strain_energy(),
            "external_work": float(self.work.sum()),
            "unbalanced_ratio": self.unbalanced_ratio(),
            "bonds": self.bonds.counts(),
            "contacts": int(np.count_nonzero(np.any(self._cf != 0, axis=1))),
        }
