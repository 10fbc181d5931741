"""Closed-form reference solutions of 2D linear elasticity.

Used by tests, examples and validation reports.  SI units, stresses tension positive,
points as float64 arrays of shape [n, 2], stresses returned as ``(sxx, syy, sxy)`` arrays
of shape [n] and displacements as arrays of shape [n, 2].  Plane strain by default; plane
stress (``plane="stress"``) substitutes ``nu -> nu / (1 + nu)`` at unchanged shear modulus
``G = E / (2 (1 + nu))``.

Modules
-------
kirsch
    Traction-free circular hole in an infinite plate under uniform far-field stress.
lame
    Thick-walled cylinder (annulus) under internal and external pressure.
uniform
    Homogeneous strain fields, Hooke's law in 2D, uniaxial bar.
kelvin
    Point force in an infinite plane (2D fundamental solution).
"""

from ._elastic import cartesian_to_polar_stress, cartesian_to_polar_vector, polar
from .kelvin import kelvin_displacement, kelvin_stress
from .kirsch import (
    kirsch_displacement,
    kirsch_polar_displacement,
    kirsch_polar_stress,
    kirsch_stress,
)
from .lame import lame_displacement, lame_polar_stress, lame_radial_displacement, lame_stress
from .uniform import (
    BarSolution,
    hooke_strain,
    hooke_stress,
    uniaxial_bar,
    uniform_strain_displacement,
)

__all__ = [
    "polar",
    "cartesian_to_polar_vector",
    "cartesian_to_polar_stress",
    "kirsch_stress",
    "kirsch_polar_stress",
    "kirsch_displacement",
    "kirsch_polar_displacement",
    "lame_stress",
    "lame_polar_stress",
    "lame_displacement",
    "lame_radial_displacement",
    "uniform_strain_displacement",
    "hooke_stress",
    "hooke_strain",
    "BarSolution",
    "uniaxial_bar",
    "kelvin_displacement",
    "kelvin_stress",
]
