"""A BEM region as a coupling partner: its condensed interface answers each request."""

from __future__ import annotations

import time

import numpy as np

from bemdem.bem.region import BemRegion, CondensedInterface
from bemdem.coupling.protocol import DIRICHLET, NEUMANN, Condition, State
from bemdem.errors import SolverError

__all__ = ["BemPartner"]


class BemPartner:
    """A :class:`BemRegion` condensed once onto its interface edges (paper eqs. 13-22).

    Each request is then a dense product ``F = F0 + K u`` (Dirichlet) or solve
    ``K u = F - F0`` (Neumann); the boundary and interior are recovered only at the end
    (:meth:`solution`), as the paper notes after eq. 22.

    Parameters
    ----------
    region : the region; edges : interface key -> the edge name it runs along
    """

    def __init__(self, region: BemRegion, edges: dict[str, str]):
        self.name = region.name
        self.region = region
        self.edges = dict(edges)
        t0 = time.perf_counter()
        self.cond: CondensedInterface = region.condense(tuple(sorted(set(edges.values()))))
        self.condense_seconds = time.perf_counter() - t0
        pos = {int(n): k for k, n in enumerate(self.cond.nodes)}
        self._rows = {}
        for key, edge in self.edges.items():
            ids = _edge_nodes(region, edge)
            self._rows[key] = np.array([pos[int(i)] for i in ids])
        self._u = np.zeros((len(self.cond.nodes), 2))
        self._cost = {}
        self.net_removed = 0.0

    def reorder(self, key: str, order: np.ndarray) -> None:
        """List interface ``key``'s nodes in the order ``order`` (indices into them)."""
        self._rows[key] = self._rows[key][np.asarray(order)]

    def is_supported(self) -> bool:
        return bool(self.cond.supported)

    def interface_nodes(self, key: str) -> np.ndarray:
        return self.cond.points[self._rows[key]]

    def solve(self, conditions: dict[str, Condition]) -> dict[str, State]:
        t0 = time.perf_counter()
        nc = len(self.cond.nodes)
        kinds = {c.kind for c in conditions.values()}
        if kinds <= {DIRICHLET}:
            u = self._u.copy()
            for key, c in conditions.items():
                u[self._rows[key]] = c.values
            F = self.cond.forces(u)
        elif kinds <= {NEUMANN}:
            F = np.zeros((nc, 2))
            for key, c in conditions.items():
                F[self._rows[key]] = c.values
            if self.region.infinite:
                F = self._balanced(F)
            u = self.cond.displacements(F)
        else:
            u, F = self._mixed(conditions)
        self._u = u
        self._cost = {"seconds": time.perf_counter() - t0}
        if self.region.infinite:
            self._cost["net_force_removed"] = self.net_removed
        return {key: State(u[r].copy(), F[r].copy()) for key, r in self._rows.items()}

    def _mixed(self, conditions):
        """Some interfaces given u, others F: solve the partitioned ``F = F0 + K u``."""
        nc = len(self.cond.nodes)
        known_u = np.zeros((nc, 2), bool)
        u = np.zeros((nc, 2))
        F = np.zeros((nc, 2))
        for key, c in conditions.items():
            r = self._rows[key]
            if c.kind == DIRICHLET:
                known_u[r] = True
                u[r] = c.values
            else:
                F[r] = c.values
        ku = known_u.ravel()
        K, F0 = self.cond.K, self.cond.F0.ravel()
        uf = u.ravel().copy()
        rhs = F.ravel()[~ku] - F0[~ku] - K[np.ix_(~ku, ku)] @ uf[ku]
        uf[~ku] = np.linalg.solve(K[np.ix_(~ku, ~ku)], rhs)
        return uf.reshape(-1, 2), (F0 + K @ uf).reshape(-1, 2)

    def _balanced(self, F: np.ndarray) -> np.ndarray:
        """Interface forces on an infinite region less their net resultant.

        An infinite plane takes only self-equilibrated interface forces; a discrete partner
        (discs relaxed to a tolerance, a lattice in an annulus) hands a small resultant,
        which is spread evenly over the nodes and removed (recorded in ``net_removed``).
        More than 1% of the forces' magnitude is refused: the partner is not in
        equilibrium."""
        net = F.sum(axis=0) + self.cond.F0.sum(axis=0)
        scale = float(np.abs(F).sum() + np.abs(self.cond.F0).sum())
        if np.linalg.norm(net) > 1e-2 * scale:
            raise SolverError(
                f"the interface forces on infinite region '{self.name}' have a net resultant "
                f"{net.tolist()} N, {np.linalg.norm(net) / scale:.2g} of their magnitude: "
                "the neighbour is not in equilibrium")
        self.net_removed = float(np.linalg.norm(net))
        return F - net / len(F)

    def last_cost(self) -> dict:
        return dict(self._cost)

    def interface_keys(self) -> list[str]:
        """The keys of the interfaces the region is condensed onto."""
        return list(self._rows)

    def interface_rows(self, key: str) -> np.ndarray:
        """Rows of interface ``key``'s nodes in the condensed ``F = F0 + K u``
        (``cond.nodes``), in the order the interface lists them."""
        return self._rows[key].copy()

    def save_state(self) -> dict[str, np.ndarray]:
        """What a restored partner needs: the last interface displacements [nc, 2]."""
        return {"u": self._u.copy()}

    def restore_state(self, arrays: dict[str, np.ndarray]) -> None:
        """Put back a state from :meth:`save_state`."""
        u = np.asarray(arrays["u"], float)
        if u.shape != self._u.shape:
            raise SolverError(f"region '{self.name}': saved interface state has shape "
                              f"{u.shape}, expected {self._u.shape}")
        self._u = u.copy()

    def solution(self):
        """The full boundary solution for the last interface displacements."""
        return self.cond.recover(self._u)


def _edge_nodes(region: BemRegion, edge: str) -> np.ndarray:
    """Mesh node ids on the elements of ``edge``, ordered along it."""
    m = region.mesh
    els = m.elements_named([edge])
    ids = []
    for e in els:
        for a in m.conn[e]:
            if a >= 0 and int(a) not in ids:
                ids.append(int(a))
    return np.array(ids, dtype=np.int64)
