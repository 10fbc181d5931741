"""State of a disc assembly as structure-of-arrays."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from bemdem.errors import ModelError

__all__ = ["Discs"]


@dataclass
class Discs:
    """Rigid discs of thickness ``t`` (paper section 3, eqs. 4-6).

    Attributes
    ----------
    x0 : [n, 2] initial centre positions, m
    u : [n, 2] displacements, m (positions are ``x0 + u``)
    v : [n, 2] velocities at the last half step, m/s
    theta : [n] rotations, rad; omega : [n] angular velocities, rad/s
    radius : [n] m; mass : [n] kg (``rho pi r^2 t``); inertia : [n] kg m^2 (``m r^2 / 2``)
    fix : [n, 3] int8, 1 where x, y or the rotation follows ``vpres`` instead of the forces
    vpres : [n, 3] prescribed velocities (vx, vy, omega) of the fixed degrees of freedom
    f_ext : [n, 2] external forces, N (the coupling writes these); m_ext : [n] moments, N m
    thickness : disc thickness t, m
    """

    x0: np.ndarray
    radius: np.ndarray
    mass: np.ndarray
    inertia: np.ndarray
    thickness: float = 1.0
    u: np.ndarray = field(default=None)
    v: np.ndarray = field(default=None)
    theta: np.ndarray = field(default=None)
    omega: np.ndarray = field(default=None)
    fix: np.ndarray = field(default=None)
    vpres: np.ndarray = field(default=None)
    f_ext: np.ndarray = field(default=None)
    m_ext: np.ndarray = field(default=None)

    def __post_init__(self):
        n = self.x0.shape[0]
        self.x0 = np.ascontiguousarray(self.x0, dtype=np.float64)
        for name, shape in (("u", (n, 2)), ("v", (n, 2)), ("theta", (n,)), ("omega", (n,)),
                            ("vpres", (n, 3)), ("f_ext", (n, 2)), ("m_ext", (n,))):
            if getattr(self, name) is None:
                setattr(self, name, np.zeros(shape))
        if self.fix is None:
            self.fix = np.zeros((n, 3), dtype=np.int8)
        for name in ("radius", "mass", "inertia"):
            a = np.ascontiguousarray(getattr(self, name), dtype=np.float64)
            bad = np.flatnonzero(~(a > 0) | ~np.isfinite(a))
            if bad.size:
                raise ModelError(
                    f"particle {int(bad[0])}: {name} must be positive (got {a[bad[0]]:g}); "
                    f"{bad.size} particle(s) affected"
                )
            setattr(self, name, a)

    @classmethod
    def from_packing(cls, positions, radii, density: float, thickness: float = 1.0) -> Discs:
        """Discs of uniform ``density`` (kg/m^3): ``m = rho pi r^2 t``, ``I = m r^2 / 2``."""
        if not (density > 0 and np.isfinite(density)):
            raise ModelError(f"density must be positive (got {density})")
        if not thickness > 0:
            raise ModelError(f"thickness must be positive (got {thickness})")
        r = np.asarray(radii, dtype=np.float64)
        m = density * np.pi * r**2 * thickness
        return cls(np.asarray(positions, float), r, m, 0.5 * m * r**2, float(thickness))

    @property
    def n(self) -> int:
        return self.x0.shape[0]

    @property
    def positions(self) -> np.ndarray:
        """Current centres ``x0 + u`` [n, 2]."""
        return self.x0 + self.u

    def momentum(self) -> np.ndarray:
        """Linear momentum ``sum m v`` [2]."""
        return (self.mass[:, None] * self.v).sum(axis=0)

    def kinetic_energy(self) -> float:
        """``sum (m |v|^2 + I omega^2) / 2`` at the half-step velocities."""
        return float(0.5 * np.sum(self.mass * np.sum(self.v**2, axis=1))
                     + 0.5 * np.sum(self.inertia * self.omega**2))
