"""Micro-macro calibration: spring stiffnesses ``kn``, ``kt`` from a target ``E``, ``nu``.

The bonded assembly is a 2D elastic medium of thickness ``t``; its in-plane Lame
constants ``lambda_2``, ``mu`` must equal those of the continuum it replaces:
``lambda_2 = E nu / ((1 + nu)(1 - 2 nu))`` in plane strain, ``E nu / (1 - nu^2)`` in
plane stress, and ``mu = E / (2 (1 + nu))`` in both.

Regular lattices (homogeneous strain is an equilibrium of a Bravais lattice, and the
particles then rotate with the continuum, so the energy per particle follows from the
bond directions alone):

- hexagonal (triangular, 6 neighbours at ``L = 2r``, cell area ``sqrt(3) L^2 / 2``):
  ``lambda_2 = sqrt(3) (kn - kt) / (4 t)``, ``mu = sqrt(3) (kn + kt) / (4 t)``, hence
  ``kn = 2 t (mu + lambda_2) / sqrt(3)``, ``kt = 2 t (mu - lambda_2) / sqrt(3)``; kt > 0
  needs ``lambda_2 < mu``: nu < 1/4 in plane strain, nu < 1/3 in plane stress
  (cf. Griffiths & Mustoe 2001, Int. J. Numer. Meth. Eng. 50:1759-1775);
- square (4 neighbours, cell ``L^2``): ``C11 = kn / t``, ``C12 = 0``, ``C66 = kt / (2 t)``;
  isotropic only for ``kt = kn``, which gives nu = 0 and ``E = kn / t``.

Random packings have no closed form: a *virtual test* solves the static bond network
(3 degrees of freedom per disc, the same springs as the DEM) with an affine displacement
imposed on a boundary layer, measures the mean stress by the Love-Weber formula
``sigma_ij = (1 / A) sum_bonds f_i l_j`` (Potyondy & Cundall 2004, eq. 10), and finds
the ratio ``kt / kn`` that gives nu by bisection; ``kn`` then follows by linearity.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from bemdem.errors import ModelError

__all__ = [
    "Calibration",
    "network_stiffness",
    "target_lame",
    "lattice_calibration",
    "lattice_moduli",
    "nu_range",
    "network_lame",
    "random_calibration",
    "calibrate",
]

SQ3 = np.sqrt(3.0)


@dataclass(frozen=True)
class Calibration:
    """Result of a calibration (SI units).

    Attributes
    ----------
    kn, kt : spring stiffnesses, N/m
    kind : packing kind; method : "lattice formula" or "virtual test"
    E, nu, plane, thickness : the target
    nu_range : (lowest, highest) Poisson ratio the packing can reach in this plane state
    achieved : (E, nu) of the calibrated assembly (equal to the target for the formulas;
        measured by the virtual test for random packings)
    """

    kn: float
    kt: float
    kind: str
    method: str
    E: float
    nu: float
    plane: str
    thickness: float
    nu_range: tuple[float, float]
    achieved: tuple[float, float]


def target_lame(E: float, nu: float, plane: str = "strain") -> tuple[float, float]:
    """In-plane Lame constants ``(lambda_2, mu)`` of the continuum."""
    if not E > 0:
        raise ModelError(f"E must be positive (got {E})")
    mu = E / (2 * (1 + nu))
    lam = E * nu / ((1 + nu) * (1 - 2 * nu)) if plane == "strain" else E * nu / (1 - nu**2)
    return lam, mu


def _from_lame(lam: float, mu: float, plane: str) -> tuple[float, float]:
    """(E, nu) of the continuum whose in-plane Lame constants are (lam, mu)."""
    if plane == "strain":
        nu = lam / (2 * (lam + mu))
    else:
        nu = lam / (lam + 2 * mu)
    return 2 * mu * (1 + nu), nu


def nu_range(kind: str, plane: str = "strain") -> tuple[float, float]:
    """Poisson ratios a packing can reach (open at the top for the hexagonal lattice)."""
    if kind == "square":
        return 0.0, 0.0
    if kind == "hexagonal":
        return -1.0, 0.25 if plane == "strain" else 1.0 / 3.0
    raise ModelError(f"no closed-form range for packing {kind!r}; use random_calibration")


def lattice_moduli(kind: str, kn: float, kt: float, thickness: float = 1.0,
                   plane: str = "strain") -> tuple[float, float]:
    """(E, nu) of a regular lattice with springs ``kn``, ``kt`` (the inverse formulas)."""
    t = thickness
    if kind == "hexagonal":
        lam, mu = SQ3 * (kn - kt) / (4 * t), SQ3 * (kn + kt) / (4 * t)
    elif kind == "square":
        if not np.isclose(kt, kn, rtol=1e-12):
            raise ModelError("a square lattice is isotropic only with kt = kn")
        lam, mu = 0.0, kn / (2 * t)
    else:
        raise ModelError(f"unknown lattice {kind!r} (square or hexagonal)")
    return _from_lame(lam, mu, plane)


def lattice_calibration(kind: str, E: float, nu: float, thickness: float = 1.0,
                        plane: str = "strain") -> Calibration:
    """``kn``, ``kt`` of a square or hexagonal lattice for the target ``E``, ``nu``.

    Raises
    ------
    ModelError
        If ``nu`` is outside what the lattice can reach (its range is in the message).
    """
    if not thickness > 0:
        raise ModelError(f"thickness must be positive (got {thickness})")
    lam, mu = target_lame(E, nu, plane)
    lo, hi = nu_range(kind, plane)
    if kind == "square":
        if abs(nu) > 1e-12:
            raise ModelError(
                f"a square lattice has nu = 0 only (asked nu = {nu}); use a hexagonal "
                f"lattice (nu < {nu_range('hexagonal', plane)[1]:.4g} in plane {plane}) or a "
                "random packing"
            )
        kn = kt = 2 * thickness * mu
    else:
        if not (lo < nu < hi):
            raise ModelError(
                f"a hexagonal lattice reaches {lo:g} < nu < {hi:.4g} in plane {plane} "
                f"(asked nu = {nu}): kt = kn (1 - 3 nu*) / (1 + nu*) would not be positive"
            )
        kn = 2 * thickness * (mu + lam) / SQ3
        kt = 2 * thickness * (mu - lam) / SQ3
    return Calibration(kn, kt, kind, "lattice formula", E, nu, plane, thickness, (lo, hi),
                       lattice_moduli(kind, kn, kt, thickness, plane))


def network_stiffness(pos, radii, pairs, kn, kt):
    """Sparse linearised stiffness ``[3n, 3n]`` of the bond network (u_x, u_y, theta).

    Each bond ``(i, j)`` with unit normal ``n`` (from i to j) and ``t = (-n_y, n_x)``
    stretches by ``g_n . u_e = n . (u_j - u_i)`` and slides by ``g_t . u_e = t . (u_j -
    u_i) - l_i theta_i - l_j theta_j`` over its dofs ``u_e = (u_i, u_j, theta_i,
    theta_j)``, with the lever arms of the contact point that splits the branch ``d`` in
    the ratio of the radii, ``l_i = d r_i / (r_i + r_j)``, ``l_j = d - l_i`` (as the DEM's
    kernels do; ``r_i`` for touching discs); its stiffness is ``k_n g_n g_n^T + k_t g_t
    g_t^T``.  ``kn``, ``kt``: scalars or one value per bond.  Returns ``(K, g_n [b, 6],
    g_t [b, 6], dofs [b, 6])``."""
    i, j = pairs[:, 0], pairs[:, 1]
    d = pos[j] - pos[i]
    dist = np.linalg.norm(d, axis=1)
    n = d / dist[:, None]
    t = np.column_stack([-n[:, 1], n[:, 0]])
    b = len(i)
    dofs = np.column_stack([3 * i, 3 * i + 1, 3 * j, 3 * j + 1, 3 * i + 2, 3 * j + 2])
    gn = np.column_stack([-n, n, np.zeros((b, 2))])
    li = dist * radii[i] / (radii[i] + radii[j])
    gt = np.column_stack([-t, t, -li, -(dist - li)])
    kn = np.asarray(kn, float)[..., None, None]
    kt = np.asarray(kt, float)[..., None, None]
    ke = kn * gn[:, :, None] * gn[:, None, :] + kt * gt[:, :, None] * gt[:, None, :]
    rows = np.repeat(dofs, 6, axis=1).ravel()
    cols = np.tile(dofs, (1, 6)).ravel()
    N = 3 * pos.shape[0]
    return sp.csr_matrix((ke.ravel(), (rows, cols)), shape=(N, N)), gn, gt, dofs


def network_lame(positions, radii, pairs, thickness: float, kn: float, kt: float,
                 layer: float | None = None) -> tuple[float, float]:
    """In-plane Lame constants ``(lambda_2, mu)`` of a bonded packing by a virtual test.

    The discs within ``layer`` (default two maximum diameters) of the packing's bounding
    box follow an affine displacement (no rotation); the rest are solved statically.
    Three strains are applied (uniaxial strain along x and y, pure shear); the Love-Weber
    mean stress over the bonds whose midpoints lie in the interior window (the bounding
    box less twice the layer), divided by its area times ``thickness``, gives the
    constants by an isotropic least-squares fit.  Counting bonds by their midpoints biases
    the result by about (bond length / window size), checked on the hexagonal lattice
    against its closed form (benchmarks/README.md, "Figures quoted by docstrings").
    """
    pos = np.asarray(positions, float)
    r = np.asarray(radii, float)
    pairs = np.asarray(pairs, np.int64)
    if len(pairs) == 0:
        raise ModelError("the packing has no bonds")
    K, gn, gt, dofs = network_stiffness(pos, r, pairs, kn, kt)
    layer = 4 * r.max() if layer is None else layer
    lo, hi = pos.min(axis=0), pos.max(axis=0)
    edge = np.any((pos - lo < layer) | (hi - pos < layer), axis=1)
    if edge.all() or not edge.any():
        raise ModelError("the packing is too small for a virtual test (no interior discs)")
    fixed = np.zeros(3 * len(pos), bool)
    fixed[np.flatnonzero(edge)[:, None] * 3 + np.arange(3)] = True
    free = ~fixed
    Kff = K[free][:, free].tocsc()
    Kfb = K[free][:, fixed]
    solve = spla.factorized(Kff)
    mid = 0.5 * (pos[pairs[:, 0]] + pos[pairs[:, 1]])
    wlo, whi = lo + 2 * layer, hi - 2 * layer
    if np.any(whi <= wlo):
        raise ModelError("the packing is too small for a virtual test (no interior window)")
    inner = np.all((mid >= wlo) & (mid < whi), axis=1)
    w_area = float(np.prod(whi - wlo))
    e = 1e-4
    stresses = []
    center = 0.5 * (lo + hi)
    for eps in (np.array([[e, 0.0], [0.0, 0.0]]), np.array([[0.0, 0.0], [0.0, e]]),
                np.array([[0.0, e], [e, 0.0]])):
        u = np.zeros(3 * len(pos))
        ua = (pos - center) @ eps.T
        u[0::3], u[1::3] = ua[:, 0], ua[:, 1]
        u[free] = solve(-(Kfb @ u[fixed]))
        ue = u[dofs]
        dn = np.einsum("bk,bk->b", gn, ue)
        dt = np.einsum("bk,bk->b", gt, ue)
        d = pos[pairs[:, 1]] - pos[pairs[:, 0]]
        nvec = d / np.linalg.norm(d, axis=1)[:, None]
        tvec = np.column_stack([-nvec[:, 1], nvec[:, 0]])
        f = (kn * dn)[:, None] * nvec + (kt * dt)[:, None] * tvec  # force on j by i, negated
        sig = np.einsum("bi,bj->ij", f[inner], d[inner]) / (w_area * thickness)
        stresses.append(0.5 * (sig + sig.T))
    s1, s2, s3 = stresses
    # isotropic fit: s1 = [[l+2m, 0],[0, l]] e, s2 = [[l, 0],[0, l+2m]] e, s3 = [[0,2m],[2m,0]] e
    A = np.array([[1, 2], [1, 0], [1, 0], [1, 2], [0, 2], [0, 2]], float) * e
    bvec = np.array([s1[0, 0], s1[1, 1], s2[0, 0], s2[1, 1], s3[0, 1], s3[1, 0]])
    lam, mu = np.linalg.lstsq(A, bvec, rcond=None)[0]
    return float(lam), float(mu)


def random_calibration(positions, radii, pairs, E: float, nu: float,
                       thickness: float = 1.0, plane: str = "strain",
                       kind: str = "random") -> Calibration:
    """``kn``, ``kt`` of a bonded packing by virtual tests (bisection on ``kt / kn``).

    Raises
    ------
    ModelError
        If ``nu`` lies outside the range the packing reaches for ``kt / kn`` in
        [1e-3, 1e3] (the range is in the message).
    """
    lam_t, mu_t = target_lame(E, nu, plane)

    def nu_of(kappa):
        lam, mu = network_lame(positions, radii, pairs, thickness, 1.0, kappa)
        return _from_lame(lam, mu, plane)[1], lam, mu

    lo_k, hi_k = 1e-3, 1e3
    nu_hi = nu_of(lo_k)[0]
    nu_lo = nu_of(hi_k)[0]
    if not (nu_lo < nu < nu_hi):
        raise ModelError(
            f"this packing reaches {nu_lo:.3f} < nu < {nu_hi:.3f} in plane {plane} "
            f"(asked nu = {nu})"
        )
    a, b = np.log(lo_k), np.log(hi_k)
    for _ in range(60):
        mid = 0.5 * (a + b)
        if nu_of(np.exp(mid))[0] > nu:
            a = mid
        else:
            b = mid
        if b - a < 1e-10:
            break
    kappa = float(np.exp(0.5 * (a + b)))
    _, lam1, mu1 = nu_of(kappa)
    kn = mu_t / mu1
    achieved = _from_lame(lam1 * kn, mu1 * kn, plane)
    return Calibration(kn, kappa * kn, kind, "virtual test", E, nu, plane, thickness,
                       (nu_lo, nu_hi), achieved)


def calibrate(kind: str, E: float, nu: float, thickness: float = 1.0, plane: str = "strain",
              r_min: float | None = None, r_max: float | None = None, seed: int = 0,
              bond_gap: float = 0.05, sample_diameters: float = 40.0,
              bond_range: float = 1.0, radius: float | None = None) -> Calibration:
    """``kn``, ``kt`` for a packing kind: the lattice formulas, or for ``random`` a virtual
    test on a square sample of ``sample_diameters`` mean diameters packed with radii in
    [``r_min``, ``r_max``] (seeded), bonded where the gap is below ``bond_gap * r_min`` or
    the distance below ``bond_range (r_i + r_j)`` (:meth:`Bonds.from_packing`).  A lattice
    with ``bond_range`` > 1 (of ``radius``) bonds more than its nearest neighbours, which
    its formulas do not count: it takes the virtual test too.  What ``kn: auto`` in a
    model file and ``bemdem calibrate`` use."""
    from bemdem.dem.bonds import Bonds
    from bemdem.dem.packing import Region2D, hexagonal_lattice, random_packing, square_lattice

    if kind in ("square", "hexagonal") and bond_range <= 1.0:
        return lattice_calibration(kind, E, nu, thickness, plane)
    if kind not in ("square", "hexagonal", "random"):
        raise ModelError(f"unknown packing kind {kind!r} (square, hexagonal or random)")
    if kind == "random":
        if r_min is None or r_max is None:
            raise ModelError("a random packing needs r_min and r_max to calibrate")
        side = sample_diameters * (r_min + r_max)
        region = Region2D.rectangle(0.0, 0.0, side, side)
        pk = random_packing(region, r_min, r_max, seed=seed)
        r_small = r_min
    else:
        if radius is None:
            raise ModelError("a lattice with a bond range above 1 needs its radius to "
                             "calibrate")
        side = sample_diameters * 2 * radius
        region = Region2D.rectangle(0.0, 0.0, side, side)
        pk = (square_lattice if kind == "square" else hexagonal_lattice)(region, radius)
        r_small = radius
    bonds = Bonds.from_packing(pk.positions, pk.radii, 1.0, 1.0, bond_gap * r_small,
                               bond_range)
    pairs = np.column_stack([bonds.i, bonds.j])
    return random_calibration(pk.positions, pk.radii, pairs, E, nu, thickness, plane, kind)
