"""Bonds between discs and the contact law's constants."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bemdem.errors import ModelError

__all__ = ["ContactLaw", "Bonds", "BOND_STATES"]

BOND_STATES = ("intact", "broken_tension", "broken_shear")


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

    def __post_init__(self):
        if self.c0 is None:
            self.c0 = np.zeros(self.i.shape[0])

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
    def from_packing(cls, positions, radii, kn, kt, tolerance: float) -> Bonds:
        """Bond every pair whose gap ``d - r_i - r_j`` is at most ``tolerance``.

        Raises
        ------
        ModelError
            If a pair overlaps by more than ``tolerance`` (the worst pair is named): such a
            packing would start with a bond pre-load the model does not intend.
        """
        from bemdem.dem.packing import contact_pairs

        if not tolerance >= 0:
            raise ModelError(f"bonding tolerance must be >= 0 (got {tolerance})")
        pos = np.asarray(positions, float)
        r = np.asarray(radii, float)
        pairs = contact_pairs(pos, r, tolerance)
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
        return Bonds(index[self.i[k]], index[self.j[k]], self.kn[k].copy(), self.kt[k].copy(),
                     self.d0[k].copy(), self.ft[k].copy(), self.state[k].copy(),
                     self.t_break[k].copy(), self.x_break[k].copy(), self.c0[k].copy())

    def counts(self) -> dict[str, int]:
        """Number of bonds in each state."""
        return {name: int(np.count_nonzero(self.state == k)) for k, name in enumerate(BOND_STATES)}
