"""The DEM/FEM subdomain: bonded discs tied to an overlapping explicit FEM zone
(paper section 4.2)."""

from bemdem.demfem.assemble import weighted_system
from bemdem.demfem.overlap import Bridging, shape_functions, tie_operator
from bemdem.demfem.system import DemFemSystem

__all__ = ["Bridging", "DemFemSystem", "shape_functions", "tie_operator", "weighted_system"]
