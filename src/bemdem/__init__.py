"""bemdem: iterative BEM-DEM coupling for geotechnical simulation in 2D.

The far-field rock is a boundary element region (finite or infinite, with in-situ
stress); the near field will be bonded discrete elements under an overlapping explicit
FEM zone; the subdomains exchange nodal displacements and forces on their interfaces
(Malinowski, Karlis, Beer & Rojek, "Iterative coupling of boundary and discrete element
methods using an overlapping FEM zone").
"""

import os as _os

import numba as _numba

# Prefer OpenMP for numba's parallel kernels: the TBB layer, where installed, was measured
# here to slow down steadily over thousands of short parallel calls (17 us growing past
# 600 us per call), which explicit time stepping makes (see docs/architecture.md).
if "NUMBA_THREADING_LAYER" not in _os.environ and "NUMBA_THREADING_LAYER_PRIORITY" not in (
    _os.environ
):
    _numba.config.THREADING_LAYER_PRIORITY = ["omp", "workqueue", "tbb"]

__version__ = "0.1.0"
