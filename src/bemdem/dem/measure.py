"""Continuum quantities measured on a disc assembly."""

from __future__ import annotations

import numpy as np

from bemdem.dem.simulation import Simulation

__all__ = ["contact_forces", "mean_stress", "mean_stress_circle", "mean_displacement",
           "disc_stress", "packing_fraction"]


def contact_forces(sim: Simulation, bond_weight: np.ndarray | None = None
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every active contact: first and second particle ids and the force on the first.

    Returns ``(i [c], j [c], f [c, 2])`` for bonds (intact or broken, non-zero force) and
    touching unbonded pairs, from the last step's force evaluation.  ``bond_weight`` [b]
    divides the bond forces (the bridging weights of an overlap: the full DEM force).
    """
    b = sim.bonds
    ci, cj = sim.contact_pairs
    i = np.concatenate([b.i, ci])
    j = np.concatenate([b.j, cj])
    bf = sim.bond_forces
    if bond_weight is not None:
        bf = bf / np.asarray(bond_weight, float)[:, None]
    f = np.vstack([bf, sim.contact_forces])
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


def packing_fraction(x: np.ndarray, radius: np.ndarray, gap: float = 1.0) -> float:
    """Fraction of the assembly's area covered by discs, from its Delaunay triangles.

    The centres are triangulated and the triangles whose edges are all shorter than
    ``(1 + gap) (r_i + r_j)`` kept (so that openings and concave boundaries do not count);
    ``phi = sum (theta_k r_k^2 / 2) / sum A_tri`` with ``theta_k`` the triangle's angle at
    disc ``k`` (the disc sectors it holds).  A hexagonal lattice of touching discs gives
    ``pi / (2 sqrt 3) = 0.9069`` exactly.

    Parameters
    ----------
    x : ndarray, shape (n, 2)
        Centres, m.
    radius : ndarray, shape (n,)
        Radii, m.
    gap : float, optional
        Longest kept edge, as a fraction of the two radii's sum beyond touching.

    Returns
    -------
    float
        The packing fraction; ``pi / (2 sqrt 3)`` when no triangle is kept (fewer than
        three discs, or all collinear).
    """
    from scipy.spatial import Delaunay, QhullError

    x = np.asarray(x, float)
    r = np.asarray(radius, float)
    hexagonal = np.pi / (2.0 * np.sqrt(3.0))
    if len(x) < 3:
        return hexagonal
    try:
        tri = Delaunay(x).simplices
    except QhullError:
        return hexagonal
    p = x[tri]                                       # [t, 3, 2]
    e = np.roll(p, -1, axis=1) - p                   # edge k: vertex k -> k+1
    length = np.linalg.norm(e, axis=2)
    rs = r[tri] + np.roll(r[tri], -1, axis=1)
    keep = np.all(length < (1.0 + gap) * rs, axis=1)
    if not np.any(keep):
        return hexagonal
    p, e, rt = p[keep], e[keep], r[tri[keep]]
    a = 0.5 * np.abs(e[:, 0, 0] * e[:, 2, 1] - e[:, 0, 1] * e[:, 2, 0])
    # angle at vertex k between the edges to k+1 and to k-1
    u, w = e, -np.roll(e, 1, axis=1)
    cos = np.sum(u * w, axis=2) / (np.linalg.norm(u, axis=2) * np.linalg.norm(w, axis=2))
    theta = np.arccos(np.clip(cos, -1.0, 1.0))
    return float(np.sum(0.5 * theta * rt**2) / np.sum(a))


def disc_stress(sim: Simulation, area: float | np.ndarray | None = None,
                bond_weight: np.ndarray | None = None,
                packing: float | None = None) -> np.ndarray:
    """Love-Weber stress of each disc, ``[n, 3]`` (xx, yy, xy), Pa, tension positive.

    ``sigma_p = 1 / (A_p t) sum_c (x_c - x_p) (x) f_c`` over the disc's bonds and
    touching unbonded pairs, with ``f_c`` the force on disc ``p`` at its contact point
    ``x_c``, ``A_p`` the disc's share of the assembly's area and ``t`` the thickness
    (Love 1927; Weber 1966; Bagi 1996, the static average stress of a granular
    assembly).  The contact point lies on the line of centres and splits it in the ratio
    of the radii, so that the stresses of all the discs, times their areas, add up to
    the assembly's mean stress of :func:`mean_stress` (``sum_c f_c (x) (x_j - x_i)``).
    Branch vectors are the reference ones (small strains, like :func:`mean_stress_circle`);
    the result is symmetrised.  Wall contacts are not counted.

    Parameters
    ----------
    sim : Simulation
        The assembly after a step (its :attr:`~Simulation.bond_forces` and
        :attr:`~Simulation.contact_forces`).
    area : float or ndarray of shape (n,), optional
        Area each disc stands for, m^2: e.g. the packing region's area divided by the
        number of discs.  By default ``pi r_p^2 / phi`` with ``phi`` the packing fraction
        (``packing``, else estimated by :func:`packing_fraction`).
    bond_weight : ndarray, shape (nb,), optional
        Divides the bond forces (the bridging weights of an overlap: the full DEM force),
        as in :func:`contact_forces`.
    packing : float, optional
        Packing fraction for the default ``area``.

    Returns
    -------
    ndarray, shape (n, 3)
        The disc stresses; the disc without any contact has zero stress.
    """
    d = sim.discs
    n = d.n
    x, r = np.asarray(d.x0, float), np.asarray(d.radius, float)
    if area is None:
        phi = packing if packing is not None else packing_fraction(x, r)
        area = np.pi * r**2 / phi
    area = np.broadcast_to(np.asarray(area, float), (n,))
    i, j, f = contact_forces(sim, bond_weight)
    branch = x[j] - x[i]
    share = (r[i] / (r[i] + r[j]))[:, None]
    li, lj = share * branch, (share - 1.0) * branch   # x_c - x_i and x_c - x_j
    s = np.zeros((n, 3))
    for lv, fv, p in ((li, f, i), (lj, -f, j)):
        np.add.at(s, p, np.column_stack([lv[:, 0] * fv[:, 0], lv[:, 1] * fv[:, 1],
                                         0.5 * (lv[:, 0] * fv[:, 1] + lv[:, 1] * fv[:, 0])]))
    return s / (area * d.thickness)[:, None]
