"""Bonds between discs, their strengths, and the contact law's constants.

Two bond laws break a bond (:data:`BOND_LAWS`); both are elastic and perfectly brittle,
and a broken bond is a frictional contact of the same pair:

- ``contact`` (Onate & Rojek 2004): broken in tension when ``f_n > R_n``, in shear when
  ``|f_t| > R_t``;
- ``mohr_coulomb``: the shear strength grows with the bond's compression,
  ``|f_t| > R_t + tan(phi_b) max(-f_n, 0)`` (cohesion ``c = R_t / A`` and bond friction
  angle ``phi_b``; Scholtès & Donzé 2013, the JCFPM of Yade, after Potyondy & Cundall
  2004's remark that a shear strength independent of the normal force caps the ratio of
  compressive to tensile strength), with the same tensile cut-off;
- ``flat_joint`` (Potyondy 2012, in 2D): the bond is a face cut into elements
  (:class:`FlatJoint`) that carry force and moment, each breaking by the Mohr-Coulomb
  criterion on its share of the strengths; a broken element keeps resisting closure, so
  broken faces under compression keep interlocking.

Strengths are given as stresses and become forces on each bond's own section
``A = 2 min(r_i, r_j) t`` (:func:`bond_areas`), optionally scattered bond by bond
(:func:`strength_factors`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bemdem.errors import ModelError

__all__ = ["ContactLaw", "Bonds", "FlatJoint", "BOND_STATES", "BOND_LAWS", "bond_areas",
           "strength_factors"]

BOND_STATES = ("intact", "broken_tension", "broken_shear")

#: the bond laws (see the module docstring)
BOND_LAWS = ("contact", "mohr_coulomb", "flat_joint")


def bond_areas(radii: np.ndarray, i: np.ndarray, j: np.ndarray, thickness: float
               ) -> np.ndarray:
    """Section of each bond ``A = 2 min(r_i, r_j) t`` [b], m^2: the width of the
    smaller disc, as PFC's parallel bond (radius ``min(R_A, R_B)``, Potyondy & Cundall
    2004) and Yade's JCFPM (Scholtès & Donzé 2013) take it."""
    r = np.asarray(radii, float)
    return 2.0 * np.minimum(r[i], r[j]) * float(thickness)


def strength_factors(n: int, cv: float, seed: int = 0) -> np.ndarray:
    """Factors [n] of mean 1 and coefficient of variation ``cv`` for the bonds'
    strengths: Weibull-distributed (the weakest-link statistics of brittle solids,
    Weibull 1951), with the modulus ``m`` whose coefficient of variation is ``cv``,
    ``cv^2 = Gamma(1 + 2/m) / Gamma(1 + 1/m)^2 - 1``; ``cv = 0`` gives ones.  Seeded:
    the same seed gives the same factors."""
    if not 0 <= cv < 1:
        raise ModelError(f"strength scatter cv must be in [0, 1) (got {cv})")
    if cv == 0 or n == 0:
        return np.ones(n)
    from scipy.optimize import brentq
    from scipy.special import gamma

    def cv_of(m):
        return np.sqrt(gamma(1 + 2 / m) / gamma(1 + 1 / m) ** 2 - 1) - cv

    m = brentq(cv_of, 0.2, 1e4)
    x = np.random.default_rng(seed).weibull(m, n)
    return x / gamma(1 + 1 / m)


@dataclass(frozen=True)
class ContactLaw:
    """Constants of the bonded and frictional contact (Onate & Rojek 2004).

    Attributes
    ----------
    kn, kt : normal and tangential spring stiffness, N/m (> 0)
    tensile_strength, shear_strength : bond strengths as forces, N (``inf``: never breaks)
    friction : Coulomb coefficient mu of unbonded contacts (>= 0)
    """

    kn: float
    kt: float
    tensile_strength: float = np.inf
    shear_strength: float = np.inf
    friction: float = 0.5

    def __post_init__(self):
        for name in ("kn", "kt", "tensile_strength", "shear_strength"):
            val = getattr(self, name)
            if not val > 0:
                raise ModelError(f"{name} must be positive (got {val})")
        if not (self.friction >= 0 and np.isfinite(self.friction)):
            raise ModelError(f"friction must be >= 0 (got {self.friction})")


@dataclass
class FlatJoint:
    """The elements of flat-jointed bonds (Potyondy 2012; kernel
    ``flat_joint_forces`` in ``dem/_kernels.py``).

    Attributes
    ----------
    width : face half-width over the smaller radius, ``h = width min(r_i, r_j)``
    state : [b, N] int8 element states (0 intact, 1 broken in tension, 2 in shear)
    ft : [b, N] element shear forces, N
    rot : [b] relative rotation ``theta_j - theta_i`` since bonding, rad
    """

    width: float
    state: np.ndarray
    ft: np.ndarray
    rot: np.ndarray

    @classmethod
    def intact(cls, n_bonds: int, elements: int, width: float = 1.0) -> FlatJoint:
        """``elements`` intact elements per bond, no shear and no rotation."""
        if not (int(elements) == elements and elements >= 1):
            raise ModelError(f"a flat joint needs at least one element (got {elements})")
        if not width > 0:
            raise ModelError(f"flat-joint width must be positive (got {width})")
        b, e = int(n_bonds), int(elements)
        return cls(float(width), np.zeros((b, e), np.int8), np.zeros((b, e)), np.zeros(b))

    @property
    def elements(self) -> int:
        return self.state.shape[1]

    def half_widths(self, radii, i, j) -> np.ndarray:
        """Face half-width ``h`` of each bond [b], m."""
        r = np.asarray(radii, float)
        return self.width * np.minimum(r[i], r[j])

    def bending_stiffness(self, kn, radii, i, j) -> np.ndarray:
        """``k_r = (k_n / N) sum_e s_e^2 = k_n h^2 (1 - 1 / N^2) / 3`` [b], N m / rad: the
        moment per unit relative rotation of a face of N equal elements."""
        n = self.elements
        return np.asarray(kn, float) * self.half_widths(radii, i, j) ** 2 * (1 - 1 / n**2) / 3

    def subset(self, keep: np.ndarray) -> FlatJoint:
        return FlatJoint(self.width, self.state[keep].copy(), self.ft[keep].copy(),
                         self.rot[keep].copy())

    def broken(self) -> dict[str, int]:
        """Number of broken elements by mode."""
        return {"tension": int(np.count_nonzero(self.state == 1)),
                "shear": int(np.count_nonzero(self.state == 2))}


@dataclass
class Bonds:
    """Bonds as structure-of-arrays; a broken bond stays as a frictional contact.

    Attributes
    ----------
    i, j : [b] int64 particle ids (i < j)
    kn, kt : [b] spring stiffnesses, N/m
    d0 : [b] centre distance at bonding (the bond is stress-free there), m
    ft : [b] tangential spring force, N
    state : [b] int8, 0 intact, 1 broken in tension, 2 broken in shear
    t_break : [b] time of breaking (nan while intact), s
    x_break : [b, 2] contact point at breaking, m
    c0 : [b] overlap the contact keeps after breaking, m: the compressive part of an
        installed pre-strain (an in-situ stress), so that a bond broken in shear under
        compression still pushes (default 0)
    tensile, cohesion : [b] the bond's tensile strength ``R_n`` and shear strength at zero
        normal force ``R_t``, N (``inf`` never breaks; default: the contact law's)
    tan_phi : [b] ``tan(phi_b)`` of the ``mohr_coulomb`` and ``flat_joint`` laws (0 for
        ``contact``)
    joint : the elements of flat-jointed bonds (``None``: the bonds break as a whole, by
        the ``contact`` or ``mohr_coulomb`` law); ``state`` then records each bond's first
        element break
    """

    i: np.ndarray
    j: np.ndarray
    kn: np.ndarray
    kt: np.ndarray
    d0: np.ndarray
    ft: np.ndarray
    state: np.ndarray
    t_break: np.ndarray
    x_break: np.ndarray
    c0: np.ndarray | None = None
    tensile: np.ndarray | None = None
    cohesion: np.ndarray | None = None
    tan_phi: np.ndarray | None = None
    joint: FlatJoint | None = None

    def __post_init__(self):
        if self.c0 is None:
            self.c0 = np.zeros(self.i.shape[0])

    def set_strengths(self, tensile, cohesion, tan_phi=0.0) -> None:
        """Per-bond strengths (forces, N; scalars broadcast) and ``tan(phi_b)``."""
        b = self.n
        for name, v in (("tensile", tensile), ("cohesion", cohesion), ("tan_phi", tan_phi)):
            a = np.ascontiguousarray(np.broadcast_to(np.asarray(v, float), (b,)), float).copy()
            ok = a >= 0 if name == "tan_phi" else a > 0
            if not np.all(ok):
                raise ModelError(f"bond {name} must be positive (got {a[~ok][0]})")
            setattr(self, name, a)

    def strengths_from(self, law: ContactLaw) -> None:
        """Fill strengths not set yet with the law's (uniform) ones."""
        if self.tensile is None or self.cohesion is None or self.tan_phi is None:
            self.set_strengths(law.tensile_strength if self.tensile is None else self.tensile,
                               law.shear_strength if self.cohesion is None else self.cohesion,
                               0.0 if self.tan_phi is None else self.tan_phi)

    @classmethod
    def between(cls, positions, pairs, kn, kt) -> Bonds:
        """Bonds for ``pairs`` [b, 2], stress-free at the current distances."""
        pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
        i, j = np.minimum(pairs[:, 0], pairs[:, 1]), np.maximum(pairs[:, 0], pairs[:, 1])
        if np.any(i == j):
            raise ModelError("a bond joins a particle to itself")
        b = len(i)
        d0 = np.linalg.norm(positions[j] - positions[i], axis=1)
        if np.any(d0 <= 0):
            k = int(np.flatnonzero(d0 <= 0)[0])
            raise ModelError(f"particles {i[k]} and {j[k]} coincide")
        kn_a = np.broadcast_to(np.asarray(kn, float), (b,)).copy()
        kt_a = np.broadcast_to(np.asarray(kt, float), (b,)).copy()
        return cls(i, j, kn_a, kt_a, d0, np.zeros(b), np.zeros(b, dtype=np.int8),
                   np.full(b, np.nan), np.full((b, 2), np.nan))

    @classmethod
    def from_packing(cls, positions, radii, kn, kt, tolerance: float,
                     bond_range: float = 1.0) -> Bonds:
        """Bond every pair whose gap ``d - r_i - r_j`` is at most ``tolerance``, or, with
        an interaction range ``bond_range`` > 1, whose distance is at most
        ``bond_range (r_i + r_j)`` (Scholtès & Donzé 2013: bonds beyond the touching
        neighbours raise the coordination and the interlocking of the grains).

        Raises
        ------
        ModelError
            If a pair overlaps by more than ``tolerance`` (the worst pair is named): such a
            packing would start with a bond pre-load the model does not intend.
        """
        from bemdem.dem.packing import contact_pairs

        if not tolerance >= 0:
            raise ModelError(f"bonding tolerance must be >= 0 (got {tolerance})")
        if not bond_range >= 1:
            raise ModelError(f"bond range must be >= 1 (got {bond_range})")
        pos = np.asarray(positions, float)
        r = np.asarray(radii, float)
        reach = max(float(tolerance), (bond_range - 1.0) * 2.0 * float(r.max(initial=0.0)))
        pairs = contact_pairs(pos, r, reach)
        if len(pairs) and reach > tolerance:
            d = np.linalg.norm(pos[pairs[:, 1]] - pos[pairs[:, 0]], axis=1)
            rs = r[pairs[:, 0]] + r[pairs[:, 1]]
            pairs = pairs[(d - rs <= tolerance) | (d <= bond_range * rs)]
        if len(pairs):
            gap = np.linalg.norm(pos[pairs[:, 1]] - pos[pairs[:, 0]], axis=1) - r[
                pairs[:, 0]] - r[pairs[:, 1]]
            w = int(np.argmin(gap))
            if gap[w] < -tolerance:
                a, b = pairs[w]
                raise ModelError(
                    f"particles {a} at {pos[a].tolist()} and {b} at {pos[b].tolist()} overlap "
                    f"by {-gap[w]:.3g} m, more than the bonding tolerance {tolerance:.3g} m "
                    f"({int(np.count_nonzero(gap < -tolerance))} pair(s) overlap so)"
                )
        return cls.between(pos, pairs, kn, kt)

    @property
    def n(self) -> int:
        return self.i.shape[0]

    def subset(self, keep: np.ndarray, index: np.ndarray) -> Bonds:
        """The bonds ``keep`` [b] bool, their particles renumbered by ``index`` (old id ->
        new id)."""
        k = np.asarray(keep, bool)

        def part(a):
            return None if a is None else a[k].copy()

        return Bonds(index[self.i[k]], index[self.j[k]], self.kn[k].copy(), self.kt[k].copy(),
                     self.d0[k].copy(), self.ft[k].copy(), self.state[k].copy(),
                     self.t_break[k].copy(), self.x_break[k].copy(), self.c0[k].copy(),
                     part(self.tensile), part(self.cohesion), part(self.tan_phi),
                     None if self.joint is None else self.joint.subset(k))

    def counts(self) -> dict[str, int]:
        """Number of bonds in each state."""
        return {name: int(np.count_nonzero(self.state == k)) for k, name in enumerate(BOND_STATES)}
