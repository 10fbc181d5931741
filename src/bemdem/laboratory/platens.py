"""Rigid platens that load a specimen, and what they measure.

Two kinds, both moving at a constant velocity along y:

- :class:`LayerPlatens` (rectangles: ``ucs``, ``biaxial``, ``tension``): the layer of
  discs next to the top edge and the one next to the bottom edge are the platens.  Their
  y velocity is prescribed (``Simulation.prescribe``); x stays free (a frictionless
  platen: the specimen's ends spread freely) except at the disc nearest the middle of
  each layer, held in x so that the specimen cannot slide off.  The discs of a layer
  are bonded to the specimen, so the same platens push (compression) or pull
  (tension: glued platens).  The force on a platen is the sum of the bond and contact
  forces the rest of the specimen exerts on its discs (numpy, per record).
- :class:`WallPlatens` (the ``brazilian`` disc): two straight rigid walls of
  :class:`~bemdem.dem.simulation.Simulation`, touching the highest and lowest disc at the
  start, with the discs' contact law (``kn``, ``kt``, friction).  The force on a wall is
  ``sum kn max(0, r_i - (x_i - p) . n)`` over the discs, the wall's point ``p`` moving
  with it.

Forces are the axial load each platen applies to the specimen, N, tension positive (the
y component at the top platen, minus it at the bottom one), so that for a quasi-static
test both agree.
"""

from __future__ import annotations

import numpy as np

from bemdem.dem.measure import contact_forces
from bemdem.dem.simulation import Simulation, Wall

__all__ = ["LayerPlatens", "WallPlatens", "set_force"]


def set_force(sim: Simulation, members: np.ndarray) -> np.ndarray:
    """Force [2] that the discs outside ``members`` [n] bool exert on the discs inside, N,
    through bonds (intact or broken) and unbonded contacts, from the last step."""
    b = sim.bonds
    w = members[b.i].astype(float) - members[b.j].astype(float)
    f = w @ sim.bond_forces
    ci, cj = sim.contact_pairs
    if ci.size:
        wc = members[ci].astype(float) - members[cj].astype(float)
        f = f + wc @ sim.contact_forces
    return f


class LayerPlatens:
    """The top and bottom disc layers of a rectangle as platens.

    Parameters
    ----------
    sim : Simulation
    top, bottom : int arrays, the discs of each platen
    left, right : int arrays, the side layers (lateral strain)
    cell : area each disc stands for, m^2 (the interior gauge's Love-Weber stress)
    """

    def __init__(self, sim: Simulation, top, bottom, left, right, cell: float | None = None):
        n = sim.discs.n
        self.sim = sim
        self.top = np.asarray(top, np.int64)
        self.bottom = np.asarray(bottom, np.int64)
        self.left = np.setdiff1d(left, np.concatenate([self.top, self.bottom]))
        self.right = np.setdiff1d(right, np.concatenate([self.top, self.bottom]))
        if self.left.size == 0 or self.right.size == 0:  # a very short specimen
            self.left, self.right = np.asarray(left), np.asarray(right)
        self.in_top = np.zeros(n, bool)
        self.in_top[self.top] = True
        self.in_bottom = np.zeros(n, bool)
        self.in_bottom[self.bottom] = True
        x0 = sim.discs.x0
        self.gauge_length = float(x0[self.top, 1].mean() - x0[self.bottom, 1].mean())
        self.span = float(x0[self.right, 0].mean() - x0[self.left, 0].mean())
        # the interior gauge: the middle half of the height, the middle 80% of the width
        lo, hi = x0.min(axis=0), x0.max(axis=0)
        ext = hi - lo
        self.window = ((x0[:, 0] >= lo[0] + 0.1 * ext[0]) & (x0[:, 0] <= hi[0] - 0.1 * ext[0])
                       & (x0[:, 1] >= lo[1] + 0.25 * ext[1])
                       & (x0[:, 1] <= hi[1] - 0.25 * ext[1]))
        xs = x0[self.window]
        design = np.column_stack([np.ones(len(xs)), xs - xs.mean(axis=0)])
        self._fit = np.linalg.pinv(design)          # [3, m]: u = a + B (x - xc)
        self.cell = float(cell) if cell is not None else float(
            ext[0] * ext[1] / max(len(x0), 1))
        self.reset()

    def reset(self) -> None:
        """Take the current state as the reference of the strains."""
        u = self.sim.discs.u
        self._u0 = u.copy()

    def gauge(self) -> tuple[float, float, float]:
        """Interior gauge (strain gauges at mid-height, away from the platens' and the free
        sides' boundary layers): axial and lateral strain of a least-squares linear
        displacement field ``u = a + B x`` over the discs in the middle half of the height
        and the middle 80% of the width (since :meth:`reset`), and their Love-Weber axial
        stress ``sigma_yy = sum_c w_c f_y l_y / (n a t)``, each contact counted half for
        each of its discs in the window (``w_c``), ``n`` those discs, ``a`` the area a disc
        stands for (Potyondy & Cundall 2004, eq. 10; as
        :func:`bemdem.dem.measure.mean_stress_circle`).  Tension positive."""
        d = self.sim.discs
        coef = self._fit @ (d.u - self._u0)[self.window]
        i, j, f = contact_forces(self.sim)
        w = 0.5 * (self.window[i].astype(float) + self.window[j].astype(float))
        ly = d.x0[j, 1] - d.x0[i, 1]
        n_in = int(np.count_nonzero(self.window))
        syy = float(np.sum(w * f[:, 1] * ly)) / (n_in * self.cell * d.thickness)
        return float(coef[2, 1]), float(coef[1, 0]), syy

    def start(self, velocity: float) -> None:
        """Move the top platen at ``+velocity`` in y, the bottom one at ``-velocity``
        (negative: towards each other), until the run ends; hold the middle disc of each
        in x."""
        n = self.sim.discs.n
        mask = np.zeros((n, 2), bool)
        target = np.zeros((n, 2))
        mask[self.top, 1] = mask[self.bottom, 1] = True
        x0 = self.sim.discs.x0
        for ids in (self.top, self.bottom):
            mid = ids[np.argmin(np.abs(x0[ids, 0] - x0[ids, 0].mean()))]
            mask[mid, 0] = True
        self.sim.discs.v[mask] = 0.0
        target[self.top, 1] = velocity
        target[self.bottom, 1] = -velocity
        self.sim.prescribe((mask, target), 1.0)  # velocity = target / 1 s

    def forces(self) -> tuple[float, float]:
        """Axial loads (top, bottom) the platens apply, N, tension positive."""
        ft = set_force(self.sim, self.in_top)
        fb = set_force(self.sim, self.in_bottom)
        return float(-ft[1]), float(fb[1])

    def strains(self) -> tuple[float, float]:
        """Axial and lateral strain since :meth:`reset`, tension positive: the platens'
        approach over their initial centre distance, and the side layers' mean x
        displacement difference over their centre distance."""
        du = self.sim.discs.u - self._u0
        ea = (du[self.top, 1].mean() - du[self.bottom, 1].mean()) / self.gauge_length
        el = (du[self.right, 0].mean() - du[self.left, 0].mean()) / self.span
        return float(ea), float(el)


class WallPlatens:
    """Two horizontal rigid walls squeezing a disc specimen (Brazilian test).

    ``build(sim)`` returns a new :class:`Simulation` of the same discs and bonds with the
    two walls; the walls stand still until :meth:`start`.
    """

    def __init__(self, sim: Simulation):
        d = sim.discs
        x = d.positions
        self.top_y = float(np.max(x[:, 1] + d.radius))
        self.bottom_y = float(np.min(x[:, 1] - d.radius))
        self.diameter = self.top_y - self.bottom_y
        cy = 0.5 * (self.top_y + self.bottom_y)
        band = np.abs(x[:, 1] - cy) < 2.0 * float(d.radius.max())
        xs = np.where(band, x[:, 0], np.nan)
        rmax = float(d.radius.max())
        self.left = np.flatnonzero(band & (xs <= np.nanmin(xs) + rmax))
        self.right = np.flatnonzero(band & (xs >= np.nanmax(xs) - rmax))
        self.span = float(x[self.right, 0].mean() - x[self.left, 0].mean())
        self.velocity = 0.0
        self.t0 = 0.0
        self.walls = [Wall((0.0, self.top_y), (0.0, -1.0)),
                      Wall((0.0, self.bottom_y), (0.0, 1.0))]
        self.sim = Simulation(d, sim.bonds, sim.law, sim.damping, walls=self.walls,
                              safety=sim.dt / sim.dt_crit * 0.999, skin=sim.skin)
        self.reset()

    def reset(self) -> None:
        self._u0 = self.sim.discs.u.copy()
        self._y0 = self._wall_y()

    def _wall_y(self) -> tuple[float, float]:
        dy = self.velocity * (self.sim.time - self.t0)
        return self.top_y + dy, self.bottom_y - dy

    def start(self, velocity: float) -> None:
        """Move the top wall at ``+velocity`` in y, the bottom one at ``-velocity``; hold
        the highest and the lowest disc in x (on the loading diameter, where the
        displacement is vertical by symmetry), so that the disc cannot roll or squirt
        out sideways between two off-centre contacts."""
        d = self.sim.discs
        y = d.x0[:, 1] + d.u[:, 1]
        mask = np.zeros((d.n, 2), bool)
        mask[[int(np.argmax(y + d.radius)), int(np.argmin(y - d.radius))], 0] = True
        d.v[mask] = 0.0
        self.sim.prescribe((mask, np.zeros((d.n, 2))), 1.0)
        self.velocity = float(velocity)
        self.t0 = self.sim.time
        self.walls[0].velocity = (0.0, self.velocity)
        self.walls[1].velocity = (0.0, -self.velocity)

    def forces(self) -> tuple[float, float]:
        """Axial loads (top, bottom) the walls apply, N, tension positive (so ``-P``)."""
        d = self.sim.discs
        y = d.x0[:, 1] + d.u[:, 1]
        top, bottom = self._wall_y()
        kn = self.sim.law.kn
        p_top = kn * np.sum(np.maximum(0.0, d.radius - (top - y)))
        p_bot = kn * np.sum(np.maximum(0.0, d.radius - (y - bottom)))
        return -float(p_top), -float(p_bot)

    def strains(self) -> tuple[float, float]:
        """Axial strain (the walls' approach over the diameter) and lateral strain (the
        horizontal diameter's change: the discs at its ends), tension positive."""
        top, bottom = self._wall_y()
        ea = ((top - self._y0[0]) - (bottom - self._y0[1])) / self.diameter
        du = self.sim.discs.u - self._u0
        el = (du[self.right, 0].mean() - du[self.left, 0].mean()) / self.span
        return float(ea), float(el)
