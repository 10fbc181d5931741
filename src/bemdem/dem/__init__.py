"""Discrete element method: bonded rigid discs (paper section 3).

Usable alone: make a packing (:mod:`.packing`), bond it, calibrate the springs
(:mod:`.calibrate`), run it (:class:`Simulation`, :mod:`.driver`) and measure it
(:mod:`.measure`).
"""

from bemdem.dem.bonds import BOND_STATES, Bonds, ContactLaw
from bemdem.dem.calibrate import Calibration, lattice_calibration, random_calibration
from bemdem.dem.driver import History, ramp_and_hold, run_to_equilibrium
from bemdem.dem.simulation import Damping, Simulation, Wall
from bemdem.dem.state import Discs

__all__ = [
    "BOND_STATES", "Bonds", "ContactLaw", "Calibration", "lattice_calibration",
    "random_calibration", "History", "ramp_and_hold", "run_to_equilibrium", "Damping",
    "Simulation", "Wall", "Discs",
]
