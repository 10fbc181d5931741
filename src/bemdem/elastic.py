"""Isotropic linear elasticity in 2D: plane strain and plane stress.

Plane stress is written as plane strain with the effective Poisson ratio
``nu* = nu / (1 + nu)`` and the same shear modulus ``G = E / (2 (1 + nu))``
(Barber, *Elasticity*, 3rd ed., 2010, section 3.3), so every formula below and every
kernel needs only ``G`` and ``nu*``.
"""

from dataclasses import dataclass

import numpy as np

from bemdem.errors import ModelError

__all__ = ["Elastic"]


@dataclass(frozen=True)
class Elastic:
    """Elastic constants of one material in a 2D state.

    Attributes
    ----------
    E : Young's modulus, Pa (> 0)
    nu : Poisson's ratio, in (-1, 0.5) for plane strain, (-1, 0.5] for plane stress
    plane : "strain" or "stress"
    """

    E: float
    nu: float
    plane: str = "strain"

    def __post_init__(self):
        if not (np.isfinite(self.E) and self.E > 0):
            raise ModelError(f"E must be positive (got {self.E})")
        upper_ok = self.nu < 0.5 if self.plane == "strain" else self.nu <= 0.5
        if not (self.nu > -1.0 and upper_ok):
            raise ModelError(
                f"nu must lie in (-1, 0.5{')' if self.plane == 'strain' else ']'} for plane "
                f"{self.plane} (got {self.nu})"
            )
        if self.plane not in ("strain", "stress"):
            raise ModelError(f"plane must be 'strain' or 'stress' (got {self.plane!r})")

    @property
    def G(self) -> float:
        """Shear modulus ``E / (2 (1 + nu))``."""
        return self.E / (2.0 * (1.0 + self.nu))

    @property
    def nu_eff(self) -> float:
        """Poisson ratio of the equivalent plane-strain problem (nu, or nu/(1+nu))."""
        return self.nu if self.plane == "strain" else self.nu / (1.0 + self.nu)

    def strain(self, sxx, syy, sxy):
        """In-plane strains (exx, eyy, exy tensorial) from stresses.

        ``eps_ij = (sigma_ij - nu* (sxx + syy) delta_ij) / (2 G)``.
        """
        G, v = self.G, self.nu_eff
        tr = np.asarray(sxx) + np.asarray(syy)
        return (sxx - v * tr) / (2 * G), (syy - v * tr) / (2 * G), np.asarray(sxy) / (2 * G)

    def stress(self, exx, eyy, exy):
        """In-plane stresses from strains, the inverse of :meth:`strain`.

        ``sigma_ij = 2 G (eps_ij + nu* / (1 - 2 nu*) (exx + eyy) delta_ij)``.
        """
        G, v = self.G, self.nu_eff
        lam = 2 * G * v / (1 - 2 * v)
        tr = np.asarray(exx) + np.asarray(eyy)
        return 2 * G * exx + lam * tr, 2 * G * eyy + lam * tr, 2 * G * np.asarray(exy)
