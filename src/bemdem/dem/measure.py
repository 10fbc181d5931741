"""Continuum quantities measured on a disc assembly."""

from __future__ import annotations

import numpy as np

from bemdem.dem.simulation import Simulation

__all__ = ["contact_forces", "mean_stress", "mean_stress_circle", "mean_displacement"]


def contact_forces(sim: Simulation, bond_weight: np.ndarray | None = None
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every active contact: first and second particle ids and the force on the first.

    Returns ``(i [c], j [c], f [c, 2])`` for bonds (intact or broken, non-zero force) and
    touching unbonded pairs, from the last step's force evaluation.  ``bond_weight`` [b]
    divides the bond forces (the bridging weights of an overlap: the full DEM force).
    """
    b = sim.bonds
    i = np.concatenate([b.i, sim._ci])
    j = np.concatenate([b.j, sim._cj])
    bf = sim._bf if bond_weight is None else sim._bf / bond_weight[:, None]
    f = np.vstack([bf, sim._cf])
    act = np.any(f != 0, axis=1)
    return i[act], j[act], f[act]


def mean_stress(sim: Simulation, inside, area: float) -> np.ndarray:
    """Love-Weber mean stress ``sigma = (1 / (A t)) sum_c f^c (x_j - x_i)`` [2, 2].

    Sums over the contacts whose contact point (midpoint of the centres) satisfies
    ``inside(points) -> bool``; ``f^c`` is the force on the first particle of the pair
    (towards the second in tension), so tension is positive (Potyondy & Cundall 2004,
    eq. 10; Bagi 1996).  The result is symmetrised.
    """
    i, j, f = contact_forces(sim)
    x = sim.discs.positions
    mid = 0.5 * (x[i] + x[j])
    sel = np.asarray(inside(mid), bool)
    s = np.einsum("ci,cj->ij", f[sel], (x[j] - x[i])[sel]) / (area * sim.discs.thickness)
    return 0.5 * (s + s.T)


def mean_stress_circle(sim: Simulation, center, radius: float,
                       area_per_particle: float | None = None,
                       bond_weight: np.ndarray | None = None,
                       counted: np.ndarray | None = None) -> np.ndarray:
    """Love-Weber mean stress of the discs whose centres lie in a measurement circle.

    Each contact counts half for each of its discs inside:
    ``sigma = (1 / (n_in a t)) sum_c w_c f^c (x_j - x_i)`` with ``a`` the area each disc
    represents (region area / number of discs), so that numerator and denominator count
    the same discs and a uniform state is measured without the bias of a cut through the
    contacts.  Without ``area_per_particle`` the circle's area is used instead.  Branch
    vectors are taken in the reference configuration (small strains, like the continuum
    models this is compared with).  ``bond_weight``: see :func:`contact_forces`;
    ``counted`` [n] bool: the discs that stand for material (not anchors).
    """
    c = np.asarray(center, float)
    x = sim.discs.x0
    inside = np.linalg.norm(x - c, axis=1) < radius
    if counted is not None:
        inside &= counted
    i, j, f = contact_forces(sim, bond_weight)
    w = 0.5 * (inside[i].astype(float) + inside[j].astype(float))
    n_in = int(np.count_nonzero(inside))
    if n_in == 0:
        return np.full((2, 2), np.nan)
    area = n_in * area_per_particle if area_per_particle is not None else np.pi * radius**2
    s = np.einsum("c,ci,cj->ij", w, f, x[j] - x[i]) / (area * sim.discs.thickness)
    return 0.5 * (s + s.T)


def mean_displacement(sim: Simulation, center, radius: float,
                      counted: np.ndarray | None = None) -> np.ndarray:
    """Displacement [2] at ``center`` from the discs whose centres lie within ``radius``.

    A linear field ``u(x) = a + B (x - center)`` is fitted to their displacements by least
    squares and ``a`` returned, so that a linear field is recovered exactly whatever the
    discs' arrangement in the circle (a plain mean would take the value at the discs'
    centroid).  With fewer than three discs, or collinear ones, the mean is returned.
    Positions are the reference ones; ``counted`` [n] bool restricts the discs used.
    """
    c = np.asarray(center, float)
    x = sim.discs.x0
    sel = np.linalg.norm(x - c, axis=1) < radius
    if counted is not None:
        sel &= counted
    if not np.any(sel):
        return np.full(2, np.nan)
    dx = x[sel] - c
    A = np.column_stack([np.ones(len(dx)), dx])
    if len(dx) >= 3 and np.linalg.matrix_rank(A) == 3:
        return np.linalg.lstsq(A, sim.discs.u[sel], rcond=None)[0][0]
    return sim.discs.u[sel].mean(axis=0)
