"""One explicit system of bonded discs and an overlapping FEM zone (paper section 4.2).

The DEM (paper eqs. 7-12) and the FEM zone (eq. 23) advance together with one time step
by central differences.  Particles whose centre lies in the FEM zone are tied to it,
``u_p = sum_I N_I(x_p) u_I``, by

- a penalty, ``f_p = -k_p g_p`` and ``f_I = sum_p N_I(x_p) k_p g_p`` with the gap
  ``g_p = u_p - sum_I N_I u_I`` (forces equal and opposite: momentum is kept), the
  stiffness ``k_p = kappa k_n 4 alpha_p (1 - alpha_p)`` vanishing where either model's
  weighted mass does so that it cannot make the scheme unstable (checked below); or
- Lagrange multipliers at the velocity level: after the trial update the impulses
  ``mu = A^-1 (v_p - N v_F)``, ``A = M_p^-1 + N M_F^-1 N^T`` (one sparse factorisation
  per pattern of fixed degrees of freedom), bring the velocities back onto the tie
  (the central-difference form of Xiao & Belytschko 2004, eq. 30).  With a rotation tie
  the tied particles' rotations follow the FE field's too, ``theta_p = R_p u`` (``R`` of
  :func:`bemdem.demfem.overlap.rotation_operator`), in the same projection: the impulses
  of a particle's translations and rotation are then solved together, ``A = M_p^-1 + C
  M_F^-1 C^T`` with ``C = [N_x; N_y; R]``.

Masses and stiffnesses are weighted by ``alpha`` (DEM) and ``1 - alpha`` (FEM), see
:mod:`bemdem.demfem.overlap`; that is done when the two models are built.
"""

from __future__ import annotations

from collections.abc import Callable

import numba
import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import splu

from bemdem.dem.simulation import Simulation
from bemdem.demfem import _kernels as K
from bemdem.errors import ModelError, SolverError
from bemdem.fem.explicit import FemModel

__all__ = ["DemFemSystem"]

_DENSE = 200  # tied particles up to which the tie matrix is inverted densely


class _Woodbury:
    """The tie's multiplier matrix ``A = D_p + N D_n N^T`` (``D_p``, ``D_n`` the inverse
    masses of the tied particles and of the FE nodes, one component) solved through the
    nodes, where they are fewer than the particles (elements coarser than the particles):

        A^-1 g = D_p^-1 g - D_p^-1 N_f C^-1 N_f^T D_p^-1 g,
        C = D_f^-1 + N_f^T D_p^-1 N_f

    (Sherman-Morrison-Woodbury; ``N_f`` the columns of the free nodes the tie reaches, a
    fixed node's inverse mass being zero).  ``C`` is as small as those nodes and dense;
    each step is then two sparse mat-vecs and one small dense one, where a sparse
    factorisation of ``A`` (its rows couple every particle of an element) costs a pair of
    triangular solves with some 75 000 entries on the tunnel example (0.18 ms a step of
    0.66).  Needs every tied particle free (``D_p > 0``).  The rotation tie's joint matrix
    (``N`` replaced by ``C = [N_x; N_y; R]`` on the node dofs) is solved the same way."""

    def __init__(self, inv_mp, Nf, Cinv):
        self.inv_mp = np.ascontiguousarray(inv_mp, dtype=np.float64)
        self.Cinv = np.ascontiguousarray(Cinv)
        # N_f and N_f^T as the kernel's CSR arrays (indptr, indices, data each)
        self.csr = tuple(np.ascontiguousarray(a) for m in (Nf, Nf.T.tocsr())
                         for a in (m.indptr.astype(np.int64), m.indices.astype(np.int64),
                                   m.data.astype(np.float64)))

    @classmethod
    def build(cls, N, inv_mp, inv_mn):
        if not np.all(inv_mp > 0):
            return None
        reach = np.zeros(N.shape[1], bool)
        reach[sp.csr_matrix(N).indices] = True
        cols = np.flatnonzero(reach & (inv_mn > 0))
        if len(cols) >= 0.25 * len(inv_mp) or len(cols) > 1000:
            return None  # the dense node matrix would cost more than the direct solve
        Nf = sp.csr_matrix(N)[:, cols].tocsr()
        C = sp.diags(1.0 / inv_mn[cols]) + Nf.T @ sp.diags(1.0 / inv_mp) @ Nf
        return cls(inv_mp, Nf, np.linalg.inv(C.toarray()))

    def solve(self, g):
        out = np.empty(len(self.inv_mp))
        K.woodbury_solve(np.ascontiguousarray(g, dtype=np.float64), self.inv_mp, *self.csr,
                         self.Cinv, out)
        return out
SERIAL_BELOW = 20_000  # particles + FE nodes below which the kernels run on one thread


class DemFemSystem:
    """DEM and FEM advanced together, tied in their overlap.

    Parameters
    ----------
    sim : the (weighted) DEM; fem : the (weighted) FEM zone
    tie : [k, nodes] sparse ``N`` of the tied particles ``tied`` [k]
    alpha_tied : [k] the DEM weight at the tied particles (for the penalty)
    constraint : "penalty" or "lagrange"
    penalty : kappa, the penalty stiffness in bond stiffnesses (lowered, with a note, if it
        would cut the stable time step by more than 30 %)
    dt : time step (default ``safety`` times the critical step of the coupled system)
    bond_alpha : [b] the weights the bonds were scaled by (default 1)
    rotation_tie : [k, 2 nodes] ``R``, to tie the particles' rotations too (Lagrange only)

    Attributes
    ----------
    dt, dt_crit, time, steps; notes : list of adjustments made
    bond_alpha [b] : the bonds' bridging weights (their forces are that share of the DEM's)
    base_p [n, 2], base_n [nodes, 2] : loads held at full value (not ramped)
    """

    def __init__(self, sim: Simulation, fem: FemModel, tie: sp.csr_matrix, tied: np.ndarray,
                 alpha_tied: np.ndarray, constraint: str = "penalty", penalty: float = 1.0,
                 dt: float | None = None, safety: float = 0.8,
                 bond_alpha: np.ndarray | None = None,
                 rotation_tie: sp.csr_matrix | None = None):
        if constraint not in ("penalty", "lagrange"):
            raise ModelError(f"overlap.constraint must be penalty or lagrange "
                             f"(got {constraint!r})")
        if len(tied) == 0:
            raise ModelError("no particle lies in the overlap of the DEM region and the FEM "
                             "zone; make them overlap by a few particle diameters")
        if not penalty > 0:
            raise ModelError(f"overlap.penalty must be positive (got {penalty})")
        if rotation_tie is not None and constraint != "lagrange":
            raise ModelError("a rotation tie needs overlap.constraint: lagrange")
        self.R = None if rotation_tie is None else sp.csr_matrix(rotation_tie)
        self.sim, self.fem, self.constraint = sim, fem, constraint
        self.bond_alpha = np.ones(sim.bonds.n) if bond_alpha is None else bond_alpha
        self.tied = np.ascontiguousarray(tied, dtype=np.int64)
        tie = sp.csr_matrix(tie)
        self.N = tie
        self._ptr, self._idx = tie.indptr.astype(np.int64), tie.indices.astype(np.int64)
        self._val = tie.data.astype(np.float64)
        self.notes: list[str] = []
        self.base_p = np.zeros_like(sim.discs.u)
        self.base_n = np.zeros_like(fem.u)
        self._fc_p = np.zeros((len(self.tied), 2))
        self._fc_m = np.zeros(len(self.tied))
        self._fc_n = np.zeros_like(fem.u)
        dt0 = min(sim.dt_crit, fem.dt_crit)
        self.k_pen = np.zeros(len(self.tied))
        if constraint == "penalty":
            kn = float(np.mean(sim.bonds.kn)) if sim.bonds.n else sim.law.kn
            a = np.clip(alpha_tied, 0.0, 1.0)
            shape = 4.0 * a * (1.0 - a)
            kappa = float(penalty)
            while True:
                self.k_pen = kappa * kn * shape
                dt_c = self._penalty_step(dt0)
                if dt_c >= 0.7 * dt0 or kappa < 1e-6:
                    break
                kappa *= 0.5
            if kappa != penalty:
                self.notes.append(f"overlap penalty lowered from {penalty:g} to {kappa:g} bond "
                                  f"stiffnesses to keep the time step within 30% of the "
                                  f"uncoupled one ({dt_c:.4g} s vs {dt0:.4g} s)")
            self.penalty = kappa
            self.dt_crit = dt_c
        else:
            self.penalty = 0.0
            self.dt_crit = dt0  # a tie only removes modes: the bound of the parts holds
        if dt is None:
            dt = safety * self.dt_crit
        if not 0 < dt <= self.dt_crit:
            raise ModelError(f"time_step.dt = {dt:.4g} s is above the critical step "
                             f"{self.dt_crit:.4g} s of the DEM/FEM system (DEM "
                             f"{sim.dt_crit:.4g} s, FEM {fem.dt_crit:.4g} s)")
        self.dt = float(dt)
        sim.dt = fem.dt = self.dt
        self._lu_key = None
        self._last_scale = 0.0
        self.operators: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []

    def add_operator(self, ids: np.ndarray, F0: np.ndarray, Kc: np.ndarray) -> None:
        """Attach a condensed neighbour ``F = F0 + K u`` on the FE nodes ``ids`` (paper eqs.
        13-22, used as a boundary operator inside the explicit loop: the coupled problem
        then needs no outer iteration).  ``F0`` is ramped with the loads; ``K`` acts at
        once.  The time step is lowered if ``K`` would make it unstable (Gershgorin:
        ``lambda <= (2 / dt_crit)^2 + max_i sum_j |K_ij| / m_i``), with a note."""
        ids = np.ascontiguousarray(ids, dtype=np.int64)
        Kc = np.ascontiguousarray(Kc, dtype=np.float64)
        F0 = np.ascontiguousarray(np.asarray(F0, float).reshape(-1))
        if Kc.shape != (2 * len(ids), 2 * len(ids)) or F0.shape != (2 * len(ids),):
            raise ModelError(f"boundary operator: K {Kc.shape} and F0 {F0.shape} do not fit "
                             f"{len(ids)} nodes")
        self.operators.append((ids, F0, Kc))
        m = np.repeat(self.fem.mass[ids], 2)
        lam_k = float((np.abs(Kc).sum(axis=1) / m).max())
        dt_c = 2.0 / np.sqrt((2.0 / self.dt_crit) ** 2 + lam_k)
        if self.dt > 0.8 * dt_c:
            self.notes.append(f"time step lowered from {self.dt:.4g} s to {0.8 * dt_c:.4g} s "
                              "for the stiffness of the condensed neighbour")
            self.dt = 0.8 * dt_c
            self.sim.dt = self.fem.dt = self.dt
        self.dt_crit = dt_c

    # ------------------------------------------------------------------ set-up
    def _penalty_step(self, dt0: float) -> float:
        """Gershgorin: ``lambda_max <= max(lambda_DEM, lambda_FEM) + max_rows 2 k / m``
        over the penalty springs' rows (a particle: ``2 k_p / m_p``; a node:
        ``2 sum_p N_pI k_p / m_I``)."""
        lam0 = (2.0 / dt0) ** 2
        mp = self.sim.discs.mass[self.tied]
        rows_n = np.asarray(self.N.T @ self.k_pen).ravel()
        lam_pen = max(float((2 * self.k_pen / mp).max(initial=0)),
                      float((2 * rows_n / self.fem.mass).max(initial=0)))
        return 2.0 / np.sqrt(lam0 + lam_pen)

    def _factor(self):
        d, f = self.sim.discs, self.fem
        key = (d.fix[self.tied].tobytes(), f.fix.tobytes())
        if key == self._lu_key:
            return
        self._inv_mp = np.where(d.fix[self.tied, :2] != 0, 0.0,
                                1.0 / d.mass[self.tied, None])
        self._inv_mn = np.where(f.fix, 0.0, 1.0 / f.mass[:, None])
        self._lu = []
        if self.R is not None:
            self._factor_rotation()
            self._lu_key = key
            return
        for c in range(2):
            woodbury = _Woodbury.build(self.N, self._inv_mp[:, c], self._inv_mn[:, c])
            if woodbury is not None:
                self._lu.append((woodbury, None))
                continue
            A = (sp.diags(self._inv_mp[:, c]) + self.N @ sp.diags(self._inv_mn[:, c])
                 @ self.N.T).tocsc()
            dead = np.asarray(A.diagonal() <= 0).ravel()
            if np.any(dead):
                A = A + sp.diags(dead.astype(float)).tocsc()
            dead = dead if np.any(dead) else None
            if A.shape[0] <= _DENSE:
                # small ties: one dense inverse makes each step a mat-vec, cheaper than
                # two sparse triangular solves through Python
                self._lu.append((np.linalg.inv(A.toarray()), dead))
            else:
                self._lu.append((splu(A), dead))
        self._lu_key = key

    def _dense_tie(self):
        """``(A_x^-1, A_y^-1, live_x, live_y)`` when both components' multiplier matrices
        are inverted densely (for ``project_dense`` in ``demfem/_kernels.py``), else
        None."""
        if not all(isinstance(lu, np.ndarray) for lu, _ in self._lu):
            return None
        live = [np.ones(len(self.tied), np.bool_) if dead is None else ~dead
                for _, dead in self._lu]
        return self._lu[0][0], self._lu[1][0], live[0], live[1]

    def _factor_rotation(self):
        """The joint multiplier matrix of translations and rotations (see the module)."""
        d, k, nn = self.sim.discs, len(self.tied), self.fem.u.shape[0]
        # the tie governs a tied particle's rotation even where a condition prescribes it:
        # with a zero inverse inertia its row would constrain the FE field instead (rows of
        # several such particles in one element are dependent, the joint matrix singular),
        # and left out, its moment would not reach the nodes (the consistent weights count
        # on that: a patch test holding the tied rotations read 1e-4 off); _step releases
        # such fixes
        Nc = self.N.tocoo()
        C = sp.vstack([sp.csr_matrix((Nc.data, (Nc.row, 2 * Nc.col)), shape=(k, 2 * nn)),
                       sp.csr_matrix((Nc.data, (Nc.row, 2 * Nc.col + 1)), shape=(k, 2 * nn)),
                       self.R]).tocsr()
        inv_th = 1.0 / d.inertia[self.tied]
        self._inv_p3 = np.concatenate([self._inv_mp[:, 0], self._inv_mp[:, 1], inv_th])
        self._inv_n2 = self._inv_mn.ravel()
        self._C, self._CT = C, C.T.tocsr()
        self._dead3 = None
        self._lu3 = _Woodbury.build(C, self._inv_p3, self._inv_n2)
        if self._lu3 is not None:
            return
        A = (sp.diags(self._inv_p3) + C @ sp.diags(self._inv_n2) @ C.T).tocsc()
        dead = np.asarray(A.diagonal() <= 0).ravel()
        if np.any(dead):
            A = A + sp.diags(dead.astype(float)).tocsc()
        self._dead3 = dead if np.any(dead) else None
        self._lu3 = np.linalg.inv(A.toarray()) if A.shape[0] <= 3 * _DENSE else splu(A)

    def _project_rotation(self) -> None:
        """The velocity projection of translations and rotations together."""
        d, f, k, dt = self.sim.discs, self.fem, len(self.tied), self.dt
        t = self.tied
        gap = np.concatenate([d.v[t, 0], d.v[t, 1], d.omega[t]]) - self._C @ f.v.ravel()
        if self._dead3 is not None:
            gap[self._dead3] = 0.0
        mu = self._lu3 @ gap if isinstance(self._lu3, np.ndarray) else self._lu3.solve(gap)
        dv = self._inv_p3 * mu
        d.v[t, 0] -= dv[:k]
        d.v[t, 1] -= dv[k:2 * k]
        d.omega[t] -= dv[2 * k:]
        d.u[t, 0] -= dv[:k] * dt
        d.u[t, 1] -= dv[k:2 * k] * dt
        d.theta[t] -= dv[2 * k:] * dt
        fn = self._CT @ mu
        dvn = (self._inv_n2 * fn).reshape(-1, 2)
        f.v += dvn
        f.u += dvn * dt
        self._fc_p[:, 0] -= mu[:k] / dt
        self._fc_p[:, 1] -= mu[k:2 * k] / dt
        self._fc_m -= mu[2 * k:] / dt
        self._fc_n += fn.reshape(-1, 2) / dt

    # ------------------------------------------------------------------ state
    def save_state(self) -> dict[str, np.ndarray]:
        """Copies of everything that changes while the system runs.

        Returns
        -------
        dict of str to ndarray
            Flat keys, ready for ``numpy.savez``: the DEM's
            (:meth:`Simulation.save_state <bemdem.dem.simulation.Simulation.save_state>`:
            ``discs.u``, ``bonds.ft``, ``contacts.ft``, ``sim.time``, ``sim.steps``,
            ``sim.work``, ...), the FEM zone's under ``fem.`` (``fem.u``, ``fem.v``,
            ``fem.f0``, ``fem.sigma0``, ``fem.fix``, ``fem.vpres``, ``fem.f_ext``,
            ``fem.time``; :meth:`FemModel.save_state
            <bemdem.fem.explicit.FemModel.save_state>`), and the system's held loads and
            tie forces ``system.base_p``, ``system.base_n``, ``system.fc_p``,
            ``system.fc_n``, ``system.fc_m`` (the last step's constraint forces on the
            tied particles, the nodes and the tied rotations: the next step's
            predictor), the FE nodes a prescribed motion moves ``system.moving_n`` and
            the last load factor ``system.last_scale``.
        """
        out = self.sim.save_state()
        out.update({f"fem.{k}": v for k, v in self.fem.save_state().items()})
        out["system.base_p"] = self.base_p.copy()
        out["system.base_n"] = self.base_n.copy()
        out["system.fc_p"] = self._fc_p.copy()
        out["system.fc_n"] = self._fc_n.copy()
        out["system.fc_m"] = self._fc_m.copy()
        moving = getattr(self, "_moving_n", None)
        out["system.moving_n"] = (np.zeros(self.fem.u.shape, bool) if moving is None
                                  else moving.copy())
        out["system.last_scale"] = np.array(self._last_scale)
        return out

    def restore_state(self, arrays: dict[str, np.ndarray]) -> None:
        """Put back a state from :meth:`save_state` into a system built from the same model.

        Arrays are copied in (C-contiguous, of this system's dtypes) and the DEM's
        neighbour list is rebuilt; the system then continues as the saved one did, to
        round-off.  ``system.fc_m`` may be missing (a state saved without a rotation
        tie's moments: none were accumulated), and so may the entries of the prescribed
        motion and the load factor.

        Parameters
        ----------
        arrays : dict of str to ndarray
            As returned by :meth:`save_state` (or loaded back from ``numpy.savez``).

        Raises
        ------
        ModelError
            An array whose shape does not fit this system.
        """
        def put(current, key):
            new = np.ascontiguousarray(arrays[key], dtype=current.dtype)
            if new.shape != current.shape:
                raise ModelError(f"restore_state: '{key}' has shape {new.shape}, the model "
                                 f"{current.shape} (a state saved from another model?)")
            return new

        self.fem.restore_state({k[len("fem."):]: v for k, v in arrays.items()
                                if k.startswith("fem.")})
        self.base_p = put(self.base_p, "system.base_p")
        self.base_n = put(self.base_n, "system.base_n")
        self._fc_p = put(self._fc_p, "system.fc_p")
        self._fc_n = put(self._fc_n, "system.fc_n")
        if "system.fc_m" in arrays:
            self._fc_m = put(self._fc_m, "system.fc_m")
        else:
            self._fc_m = np.zeros_like(self._fc_m)
        if "system.moving_n" in arrays:
            moving = np.asarray(arrays["system.moving_n"], bool)
            self._moving_n = moving.copy() if moving.any() else None
        if "system.last_scale" in arrays:
            self._last_scale = float(np.asarray(arrays["system.last_scale"]))
        self.sim.restore_state(arrays)

    # ------------------------------------------------------------------ stepping
    @property
    def time(self) -> float:
        return self.sim.time

    @property
    def steps(self) -> int:
        return self.sim.steps

    def step(self, n: int = 1, load: float | Callable[[float], float] = 1.0) -> None:
        """Advance ``n`` steps; ``load`` scales the ramped loads (``f_ext`` of both parts).

        Systems of fewer than ``SERIAL_BELOW`` particles and nodes run the kernels on one
        thread: there the fork-join of a parallel kernel costs more than its work, and on
        a busy machine it waits for the slowest thread (benchmarks/README.md, "Figures
        quoted by docstrings").
        """
        small = self.sim.discs.n + self.fem.u.shape[0] < SERIAL_BELOW
        threads = numba.get_num_threads()
        if small and threads > 1:
            numba.set_num_threads(1)
        try:
            self._step(n, load)
        finally:
            if small and threads > 1:
                numba.set_num_threads(threads)

    def _step(self, n: int, load) -> None:
        sim, fem, d = self.sim, self.fem, self.sim.discs
        lagrange = self.constraint == "lagrange"
        if lagrange and self.R is not None and d.fix[self.tied, 2].any():
            # the tie governs the tied particles' rotations (see _factor_rotation): a
            # condition's fix would reset them every step and take energy out
            d.fix[self.tied, 2] = 0
            if not any(n.startswith("rotation conditions on tied") for n in self.notes):
                self.notes.append("rotation conditions on tied particles are left to the "
                                  "tie: their rotations follow the FE field's")
        dense = None
        if lagrange:
            self._factor()
            gap = np.zeros((len(self.tied), 2))
            if self.R is None:
                dense = self._dense_tie()
                g_x, g_y = np.zeros(len(self.tied)), np.zeros(len(self.tied))
        mu = np.empty((len(self.tied), 2))
        for k in range(n):
            s = float(load(sim.time)) if callable(load) else float(load)
            self._last_scale = s
            if lagrange:
                # the last step's tie forces as predictor: the parts then see the unbalanced
                # force of the coupled system, so local damping vanishes at equilibrium
                K.predictor(self.base_p, self.tied, self._fc_p, sim.f_add, self.base_n,
                            self._fc_n, fem.f_add)
                if self.R is not None:
                    sim.m_add[self.tied] = self._fc_m
            else:
                K.penalty_forces(d.u, self.tied, self._ptr, self._idx, self._val, fem.u,
                                 self.k_pen, self.base_p, self.base_n, sim.f_add, fem.f_add)
            for ids, F0, Kc in self.operators:
                K.boundary_operator(ids, F0, Kc, fem.u, s, fem.f_add)
            sim.step(1, load=s, check_every=1 << 30, check_end=(k + 1) % 200 == 0)
            fem.step(1, scale=s, check_finite=False)
            if lagrange and self.R is not None:
                self._project_rotation()
            elif dense is not None:
                K.project_dense(d.v, d.u, self.tied, self._ptr, self._idx, self._val, fem.v,
                                fem.u, dense[0], dense[1], dense[2], dense[3], self._inv_mp,
                                self._inv_mn, self.dt, self._fc_p, self._fc_n, g_x, g_y, mu)
            elif lagrange:
                K.tie_gaps(d.v, self.tied, self._ptr, self._idx, self._val, fem.v, gap)
                for c in range(2):
                    lu, dead = self._lu[c]
                    rhs = gap[:, c] if dead is None else np.where(dead, 0.0, gap[:, c])
                    mu[:, c] = lu @ rhs if isinstance(lu, np.ndarray) else lu.solve(rhs)
                K.apply_impulses(mu, self.tied, self._ptr, self._idx, self._val,
                                 self._inv_mp, self._inv_mn, self.dt, d.v, d.u, fem.v, fem.u,
                                 self._fc_p, self._fc_n)
        sim.check_finite()
        if not np.all(np.isfinite(fem.u)):
            raise SolverError(f"the FEM zone diverged by t = {sim.time:.6g} s; the state "
                              "reached is kept")

    def prescribe(self, prescribed: dict, duration: float) -> None:
        """Move degrees of freedom by a target over ``duration`` s, from where they are.

        ``prescribed``: ``{"dem": (mask [n, 2], target [n, 2]), "fem": (mask [nodes, 2],
        target [nodes, 2])}``, either part optional.
        """
        if prescribed.get("dem") is not None:
            self.sim.prescribe(prescribed["dem"], duration)
        fm = prescribed.get("fem")
        self._moving_n = None
        if fm is not None:
            mask, target = fm
            f = self.fem
            f.fix |= mask
            self._moving_n = mask.copy()
            if duration <= 0:
                f.u[mask] += target[mask]
                f.vpres[mask] = 0.0
            else:
                f.vpres[mask] = (target / duration)[mask]

    def hold(self) -> None:
        self.sim.hold()
        if getattr(self, "_moving_n", None) is not None:
            self.fem.vpres[self._moving_n] = 0.0

    # ------------------------------------------------------------------ diagnostics
    def gaps(self) -> np.ndarray:
        """Tie gaps ``u_p - N u`` of the tied particles [k, 2]."""
        out = np.zeros((len(self.tied), 2))
        K.tie_gaps(self.sim.discs.u, self.tied, self._ptr, self._idx, self._val, self.fem.u,
                   out)
        return out

    def kinetic_energy(self) -> float:
        return self.sim.discs.kinetic_energy() + self.fem.kinetic_energy()

    def strain_energy(self) -> float:
        """Bonds and contacts, FEM zone and penalty springs, J."""
        e = self.sim.strain_energy() + self.fem.strain_energy()
        if self.constraint == "penalty":
            e += K.penalty_energy(self.sim.discs.u, self.tied, self._ptr, self._idx,
                                  self._val, self.fem.u, self.k_pen)
        return float(e)

    def total_energy(self) -> float:
        return self.kinetic_energy() + self.strain_energy()

    def momentum(self) -> np.ndarray:
        return self.sim.discs.momentum() + (self.fem.mass[:, None] * self.fem.v).sum(axis=0)

    def residuals(self, include_fixed: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """Unbalanced forces of the coupled system at the last step: on the free particles
        [n, 2] and on the FE nodes [nodes, 2] (a tied particle's share moved to the nodes
        through ``N^T`` when the tie is a multiplier, and its moment through ``R^T`` when
        its rotation is tied too).  On prescribed node components they
        are zero, or with ``include_fixed`` minus the reactions there."""
        fem, sim = self.fem, self.sim
        r_n = self._last_scale * fem.f_ext - fem.f_int + fem.f_add
        r_p = sim.fvec.copy()
        if self.constraint == "lagrange":
            r_n += np.asarray(self.N.T @ r_p[self.tied])
            r_p[self.tied] = 0.0
            if self.R is not None:  # and the tied moments through R^T
                r_n += (self.R.T @ sim.mvec[self.tied]).reshape(-1, 2)
        if not include_fixed:
            r_n[fem.fix] = 0.0
        return r_p, r_n

    def unbalanced_ratio(self) -> float:
        """Mean unbalanced force over particles and nodes / mean bond or contact force."""
        r_p, r_n = self.residuals()
        d = self.sim.discs
        free_p = ~(d.fix[:, :2].astype(bool).all(axis=1))
        free_n = ~self.fem.fix.all(axis=1)
        res = np.concatenate([np.hypot(*r_p[free_p].T), np.hypot(*r_n[free_n].T)])
        mags = np.concatenate([np.linalg.norm(self.sim.bond_forces, axis=1),
                               np.linalg.norm(self.sim.contact_forces, axis=1)])
        mags = mags[mags > 0]
        mean_res = float(res.mean()) if res.size else 0.0
        if mags.size == 0:
            return 0.0 if mean_res == 0 else np.inf
        return mean_res / float(mags.mean())

    def diagnostics(self) -> dict:
        sim = self.sim
        return {
            "time": sim.time, "step": sim.steps,
            "kinetic_energy": self.kinetic_energy(),
            "strain_energy": self.strain_energy(),
            "external_work": float(sim.work.sum()),
            "unbalanced_ratio": self.unbalanced_ratio(),
            "bonds": sim.bonds.counts(),
            "contacts": int(np.count_nonzero(np.any(sim.contact_forces != 0, axis=1))),
            "max_tie_gap": float(np.abs(self.gaps()).max(initial=0.0)),
        }
