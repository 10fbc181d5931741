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
imposed on a boundary layer, measures in an interior window the mean stress by the
Love-Weber formula ``sigma_ij = (1 / A) sum_bonds f_i l_j`` (Potyondy & Cundall 2004,
eq. 10) and the strain by a least-squares fit of the discs' displacements, and finds the
ratio ``kt / kn`` that gives nu by Brent's method; ``kn`` then follows by linearity.  The
calibrated springs are checked on a second, independent sample.  The method, its size
dependence and the measured bias are in ``docs/packings.md``.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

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
    "network_elasticity",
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
        for random packings measured by the virtual test on ``checked``)
    checked : where ``achieved`` was measured ("the lattice formulas", a fresh sample)
    notes : warnings (a very small ``kt / kn``)
    packing : homogeneity and fabric of the calibration's sample
        (:func:`bemdem.dem.fabric.homogeneity`; None for the lattice formulas)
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
    checked: str = "the lattice formulas"
    notes: tuple[str, ...] = ()
    packing: dict | None = None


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
            other = ("; or plane stress, where it reaches nu < 1/3"
                     if plane == "strain" and nu < 1.0 / 3.0 else "")
            raise ModelError(
                f"a hexagonal lattice reaches {lo:g} < nu < {hi:.4g} in plane {plane} "
                f"(asked nu = {nu}): kt = kn (1 - 3 nu*) / (1 + nu*) would not be positive; "
                "use a random packing (packing: {kind: random, r_min: ..., r_max: ...}, "
                f"kn: auto), whose virtual test reaches nu = {nu}{other}"
            )
        kn = 2 * thickness * (mu + lam) / SQ3
        kt = 2 * thickness * (mu - lam) / SQ3
    return Calibration(kn, kt, kind, "lattice formula", E, nu, plane, thickness, (lo, hi),
                       lattice_moduli(kind, kn, kt, thickness, plane),
                       notes=_notes(kn, kt))


def network_stiffness(pos, radii, pairs, kn, kt, kr=None):
    """Sparse linearised stiffness ``[3n, 3n]`` of the bond network (u_x, u_y, theta).

    Each bond ``(i, j)`` with unit normal ``n`` (from i to j) and ``t = (-n_y, n_x)``
    stretches by ``g_n . u_e = n . (u_j - u_i)`` and slides by ``g_t . u_e = t . (u_j -
    u_i) - l_i theta_i - l_j theta_j`` over its dofs ``u_e = (u_i, u_j, theta_i,
    theta_j)``, with the lever arms of the contact point that splits the branch ``d`` in
    the ratio of the radii, ``l_i = d r_i / (r_i + r_j)``, ``l_j = d - l_i`` (as the DEM's
    kernels do; ``r_i`` for touching discs); its stiffness is ``k_n g_n g_n^T + k_t g_t
    g_t^T``, plus ``k_r g_r g_r^T`` with ``g_r . u_e = theta_j - theta_i`` for a bond
    that resists bending (``kr``: a flat joint's ``k_n h^2 (1 - 1 / N^2) / 3``,
    :meth:`~bemdem.dem.bonds.FlatJoint.bending_stiffness`; Potyondy 2012).  ``kn``,
    ``kt``, ``kr``: scalars or one value per bond (``kr`` None: no bending stiffness).
    Returns ``(K, g_n [b, 6], g_t [b, 6], dofs [b, 6])``."""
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
    if kr is not None:
        gr = np.zeros((b, 6))
        gr[:, 4], gr[:, 5] = -1.0, 1.0
        ke = ke + np.asarray(kr, float)[..., None, None] * gr[:, :, None] * gr[:, None, :]
    rows = np.repeat(dofs, 6, axis=1).ravel()
    cols = np.tile(dofs, (1, 6)).ravel()
    N = 3 * pos.shape[0]
    return sp.csr_matrix((ke.ravel(), (rows, cols)), shape=(N, N)), gn, gt, dofs


def _virtual_test(positions, radii, pairs, thickness: float, kn, kt,
                  layer: float | None = None, core=None,
                  kr=None) -> tuple[np.ndarray, np.ndarray]:
    """Stresses and strains of the three load cases of the virtual test (Voigt, [3, 3]).

    Returns ``(S, Eps)``: column k holds case k's mean stress ``(s_xx, s_yy, s_xy)`` and
    strain ``(e_xx, e_yy, 2 e_xy)`` in the interior window, as :func:`network_lame`
    describes.
    """
    pos = np.asarray(positions, float)
    r = np.asarray(radii, float)
    pairs = np.asarray(pairs, np.int64)
    if len(pairs) == 0:
        raise ModelError("the packing has no bonds")
    K, gn, gt, dofs = network_stiffness(pos, r, pairs, kn, kt, kr)
    layer = 4 * r.max() if layer is None else layer
    lo, hi = pos.min(axis=0), pos.max(axis=0)
    edge = np.any((pos - lo < layer) | (hi - pos < layer), axis=1)
    if core is not None:
        cc, rc = np.asarray(core[:2], float), float(core[2])
    if edge.all() or not edge.any():
        raise ModelError("the packing is too small for a virtual test (no interior discs)")
    fixed = np.zeros(3 * len(pos), bool)
    fixed[np.flatnonzero(edge)[:, None] * 3 + np.arange(3)] = True
    free = ~fixed
    Kff = K[free][:, free].tocsc()
    Kfb = K[free][:, fixed]
    # symmetric positive definite: a symmetric ordering, no pivoting (half the time of
    # the default COLAMD for the networks of a calibration)
    solve = spla.splu(Kff, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                      options={"SymmetricMode": True}).solve
    wlo, whi = lo + 2 * layer, hi - 2 * layer
    if np.any(whi <= wlo):
        raise ModelError("the packing is too small for a virtual test (no interior window)")
    mid = 0.5 * (pos[pairs[:, 0]] + pos[pairs[:, 1]])
    inner = np.all((mid >= wlo) & (mid < whi), axis=1)
    held = np.all((pos >= wlo) & (pos < whi), axis=1)
    w_area = float(np.prod(whi - wlo))
    if core is not None:
        rw = rc + layer
        if np.any(cc - rw <= wlo) or np.any(cc + rw >= whi):
            raise ModelError("the packing is too small for a virtual test (the core fills "
                             "the window)")
        inner &= np.linalg.norm(mid - cc, axis=1) >= rw
        held &= np.linalg.norm(pos - cc, axis=1) >= rw
        w_area -= np.pi * rw * rw
    if np.count_nonzero(held) < 3:
        raise ModelError("the packing is too small for a virtual test (no interior window)")
    center = 0.5 * (lo + hi)
    X = np.column_stack([np.ones(np.count_nonzero(held)), pos[held] - center])
    d = pos[pairs[:, 1]] - pos[pairs[:, 0]]
    nvec = d / np.linalg.norm(d, axis=1)[:, None]
    tvec = np.column_stack([-nvec[:, 1], nvec[:, 0]])
    kn_b = np.broadcast_to(np.asarray(kn, float), len(pairs))
    kt_b = np.broadcast_to(np.asarray(kt, float), len(pairs))
    e = 1e-4
    S = np.empty((3, 3))
    Eps = np.empty((3, 3))
    for k, eps in enumerate((np.array([[e, 0.0], [0.0, 0.0]]), np.array([[0.0, 0.0], [0.0, e]]),
                             np.array([[0.0, e], [e, 0.0]]))):
        u = np.zeros(3 * len(pos))
        ua = (pos - center) @ eps.T
        u[0::3], u[1::3] = ua[:, 0], ua[:, 1]
        u[free] = solve(-(Kfb @ u[fixed]))
        ue = u[dofs]
        dn = np.einsum("bk,bk->b", gn, ue)
        dt = np.einsum("bk,bk->b", gt, ue)
        f = (kn_b * dn)[:, None] * nvec + (kt_b * dt)[:, None] * tvec  # on j by i, negated
        sig = np.einsum("bi,bj->ij", f[inner], d[inner]) / (w_area * thickness)
        sig = 0.5 * (sig + sig.T)
        gx = np.linalg.lstsq(X, u[0::3][held], rcond=None)[0][1:]
        gy = np.linalg.lstsq(X, u[1::3][held], rcond=None)[0][1:]
        S[:, k] = sig[0, 0], sig[1, 1], sig[0, 1]
        Eps[:, k] = gx[0], gy[1], gx[1] + gy[0]
    return S, Eps


def network_lame(positions, radii, pairs, thickness: float, kn: float, kt: float,
                 layer: float | None = None, core=None, kr=None) -> tuple[float, float]:
    """In-plane Lame constants ``(lambda_2, mu)`` of a bonded packing by a virtual test.

    The discs within ``layer`` (default two maximum diameters) of the packing's bounding
    box follow an affine displacement (no rotation); the rest are solved statically
    (:func:`network_stiffness`).  Three strains are applied (uniaxial strain along x and
    y, pure shear).  Stress and strain are both measured in the interior window, the
    bounding box less twice the layer: the Love-Weber mean stress ``sigma = (1 / (A t))
    sum_bonds f (x) l`` over the bonds whose midpoints lie in it (Potyondy & Cundall 2004,
    eq. 10), and the strain of the linear displacement field fitted by least squares to
    the discs whose centres lie in it (less, with ``core = (x, y, R)``, the disc of radius
    ``R + layer`` about ``(x, y)``: the discs there are solved with the rest but not
    measured, e.g. the stiffer core of a random packing about its seed, see
    :func:`calibrate`); the constants follow from the isotropic fit
    ``sigma = lambda_2 tr(eps) I + 2 mu eps`` over the three cases (9 equations).  The
    strain is measured, not taken as the one imposed: next to the imposed layer the
    assembly cannot relax, strains less and is stiffer, so that the imposed strain reads
    a modulus 3% too high on a sample of 40 to 160 diameters (``docs/packings.md``).
    Counting bonds by their midpoints biases the stress by about (bond length / window
    size) on a lattice, checked on the hexagonal lattice against its closed form
    (benchmarks/README.md, "Figures quoted by docstrings").
    """
    S, Eps = _virtual_test(positions, radii, pairs, thickness, kn, kt, layer, core, kr)
    tr = Eps[0] + Eps[1]
    A = np.concatenate([np.column_stack([tr, 2 * Eps[0]]), np.column_stack([tr, 2 * Eps[1]]),
                        np.column_stack([np.zeros(3), Eps[2]])])
    b = np.concatenate([S[0], S[1], S[2]])
    lam, mu = np.linalg.lstsq(A, b, rcond=None)[0]
    return float(lam), float(mu)


def network_elasticity(positions, radii, pairs, thickness: float, kn: float,
                       kt: float, layer: float | None = None, core=None,
                       kr=None) -> np.ndarray:
    """The in-plane stiffness ``C`` [3, 3] of a bonded packing (Voigt: ``(s_xx, s_yy,
    s_xy) = C (e_xx, e_yy, 2 e_xy)``), without assuming isotropy: ``C = S Eps^-1`` from the
    three cases of :func:`network_lame`.  An isotropic medium has ``C_11 = C_22 = lambda_2
    + 2 mu``, ``C_12 = lambda_2``, ``C_33 = mu`` and no coupling terms."""
    S, Eps = _virtual_test(positions, radii, pairs, thickness, kn, kt, layer, core, kr)
    C = S @ np.linalg.inv(Eps)
    return 0.5 * (C + C.T)


def random_calibration(positions, radii, pairs, E: float, nu: float,
                       thickness: float = 1.0, plane: str = "strain",
                       kind: str = "random", check=None, core=None,
                       joint: tuple[int, float] | None = None) -> Calibration:
    """``kn``, ``kt`` of a bonded packing by virtual tests (:func:`network_lame`).

    ``nu`` of the assembly depends on ``kappa = kt / kn`` alone and falls as it grows;
    Brent's method on ``ln kappa`` in ``[ln 1e-3, ln 1e3]`` finds the ratio that gives
    the target (``ln kappa`` to 1e-3, nu to about 1e-4); ``kn`` then follows from ``mu``,
    linear in the springs.  ``core``: see :func:`network_lame`.  ``joint = (elements,
    width)``: flat-jointed bonds, whose bending stiffness ``k_r`` grows with ``k_n``
    (:func:`bending_ratio`), counted in every virtual test.
    ``check``: another packing ``(positions, radii, pairs)`` of the same statistics, on
    which the calibrated springs are measured for :attr:`Calibration.achieved` (a fresh
    sample, not the one fitted); without it, the fitted sample's own values.

    Raises
    ------
    ModelError
        If ``nu`` lies outside the range the packing reaches for ``kt / kn`` in
        [1e-3, 1e3] (the range is in the message).
    """
    from scipy.optimize import brentq

    lam_t, mu_t = target_lame(E, nu, plane)

    rho = bending_ratio(radii, pairs, joint)

    def nu_of(kappa):
        lam, mu = network_lame(positions, radii, pairs, thickness, 1.0, kappa, core=core,
                               kr=rho)
        return _from_lame(lam, mu, plane)[1], lam, mu

    lo_k, hi_k = 1e-3, 1e3
    nu_hi = nu_of(lo_k)[0]
    nu_lo = nu_of(hi_k)[0]
    if not (nu_lo < nu < nu_hi):
        raise ModelError(
            f"this packing reaches {nu_lo:.3f} < nu < {nu_hi:.3f} in plane {plane} "
            f"(asked nu = {nu})"
        )
    last = {}

    def f(log_k):
        last[log_k] = nu_of(np.exp(log_k))
        return last[log_k][0] - nu

    log_k = brentq(f, np.log(lo_k), np.log(hi_k), xtol=1e-3, rtol=1e-6)
    kappa = float(np.exp(log_k))
    _, lam1, mu1 = last[log_k] if log_k in last else nu_of(kappa)
    kn = mu_t / mu1
    kt = kappa * kn
    if check is None:
        achieved = _from_lame(lam1 * kn, mu1 * kn, plane)
        checked = "the fitted sample itself"
    else:
        rho2 = bending_ratio(check[1], check[2], joint)
        lam2, mu2 = network_lame(*check, thickness, kn, kt, core=core,
                                 kr=None if rho2 is None else kn * rho2)
        achieved = _from_lame(lam2, mu2, plane)
        checked = f"a fresh sample of {len(check[0])} discs"
    return Calibration(kn, kt, kind, "virtual test", E, nu, plane, thickness,
                       (nu_lo, nu_hi), achieved, checked, _notes(kn, kt))


def bending_ratio(radii, pairs, joint: tuple[int, float] | None):
    """``k_r / k_n`` [b] of flat-jointed bonds of ``joint = (elements N, width w)``:
    ``h^2 (1 - 1 / N^2) / 3`` with ``h = w min(r_i, r_j)`` (the face of N equal elements,
    :meth:`~bemdem.dem.bonds.FlatJoint.bending_stiffness`); None without a joint."""
    if joint is None:
        return None
    from bemdem.dem.bonds import FlatJoint

    pairs = np.asarray(pairs, np.int64)
    face = FlatJoint.intact(0, int(joint[0]), float(joint[1]))
    return face.bending_stiffness(1.0, np.asarray(radii, float), pairs[:, 0], pairs[:, 1])


SMALL_KT = 0.05


def _notes(kn: float, kt: float) -> tuple[str, ...]:
    """The warnings of a calibration: ``kt / kn`` below :data:`SMALL_KT`."""
    if kt / kn >= SMALL_KT:
        return ()
    return (f"kt / kn = {kt / kn:.3g} is very small (below {SMALL_KT:g}): the bonds hardly "
            "resist sliding, so the assembly's shear stiffness and strength hang on a few "
            "bonds and a cracking run slides along the packing's contact lines; a random "
            "packing reaches this nu with a larger kt / kn, or use plane stress or a "
            "smaller nu",)


def calibrate(kind: str, E: float, nu: float, thickness: float = 1.0, plane: str = "strain",
              r_min: float | None = None, r_max: float | None = None, seed: int = 0,
              bond_gap: float = 0.05, sample_diameters: float | None = None,
              bond_range: float = 1.0, radius: float | None = None,
              joint: tuple[int, float] | None = None,
              generator: str = "front") -> Calibration:
    """``kn``, ``kt`` for a packing kind: the lattice formulas, or for ``random`` a virtual
    test on a square sample of ``sample_diameters`` (default :data:`SAMPLE_DIAMETERS`,
    40 for a lattice) mean diameters packed with radii in [``r_min``, ``r_max``] (seeded)
    and measured outside its core, the disc of :data:`CORE_DIAMETERS` about the seed of
    its advancing front (the square's centre), which is stiffer than the rest (with
    ``generator="compaction"``, :mod:`bemdem.dem.compaction`, the whole window: it has
    no seed); bonded
    where the gap is below ``bond_gap * r_min`` or the distance below ``bond_range (r_i +
    r_j)`` (:meth:`Bonds.from_packing`).  A lattice with ``bond_range`` > 1 (of
    ``radius``) bonds more than its nearest neighbours, which its formulas do not count:
    it takes the virtual test too, and so do flat-jointed bonds (``joint = (elements,
    width)``), whose bending stiffness the formulas leave out.  A random packing's
    calibration is checked on a second sample of the same size packed with ``seed +
    CHECK_SEED``: :attr:`Calibration.achieved` is what that sample reads, not the fit;
    :attr:`Calibration.packing` tells how homogeneous and isotropic the first one is.
    What ``kn: auto`` in a model file and ``bemdem calibrate`` use."""
    from bemdem.dem.bonds import Bonds
    from bemdem.dem.fabric import homogeneity
    from bemdem.dem.packing import Region2D, hexagonal_lattice, random_packing, square_lattice

    if kind in ("square", "hexagonal") and bond_range <= 1.0 and joint is None:
        return lattice_calibration(kind, E, nu, thickness, plane)
    if kind not in ("square", "hexagonal", "random"):
        raise ModelError(f"unknown packing kind {kind!r} (square, hexagonal or random)")
    if kind == "random":
        if r_min is None or r_max is None:
            raise ModelError("a random packing needs r_min and r_max to calibrate")
        side = (SAMPLE_DIAMETERS if sample_diameters is None else sample_diameters) * (
            r_min + r_max)
        region = Region2D.rectangle(0.0, 0.0, side, side)
        r_small = r_min
        core = (None if generator == "compaction"
                else (0.5 * side, 0.5 * side, CORE_DIAMETERS * (r_min + r_max)))

        def sample(s):
            pk = random_packing(region, r_min, r_max, seed=s, generator=generator)
            bonds = Bonds.from_packing(pk.positions, pk.radii, 1.0, 1.0, bond_gap * r_small,
                                       bond_range)
            return pk.positions, pk.radii, np.column_stack([bonds.i, bonds.j])

        first = sample(seed)
        cal = random_calibration(*first, E, nu, thickness, plane, kind,
                                 check=sample(seed + CHECK_SEED), core=core, joint=joint)
        return replace(cal, packing=homogeneity(*first))
    if radius is None:
        raise ModelError("a lattice with a bond range above 1 or flat-jointed bonds needs its "
                         "radius to calibrate")
    side = (40.0 if sample_diameters is None else sample_diameters) * 2 * radius
    region = Region2D.rectangle(0.0, 0.0, side, side)
    pk = (square_lattice if kind == "square" else hexagonal_lattice)(region, radius)
    bonds = Bonds.from_packing(pk.positions, pk.radii, 1.0, 1.0, bond_gap * radius, bond_range)
    pairs = np.column_stack([bonds.i, bonds.j])
    return random_calibration(pk.positions, pk.radii, pairs, E, nu, thickness, plane, kind,
                              joint=joint)


#: the check sample of a random calibration is packed with the seed plus this
CHECK_SEED = 7919
#: side of a random calibration's sample, mean diameters: twice as wide reads within 1%
#: (docs/packings.md)
SAMPLE_DIAMETERS = 80.0
#: radius of the core about the front's seed left out of the measure, mean diameters
CORE_DIAMETERS = 20.0
