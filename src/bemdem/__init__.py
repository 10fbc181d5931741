"""bemdem: iterative BEM-DEM coupling for geotechnical simulation in 2D.

The far-field rock is a boundary element region (finite or infinite, with in-situ
stress); the near field will be bonded discrete elements under an overlapping explicit
FEM zone; the subdomains exchange nodal displacements and forces on their interfaces
(Malinowski, Karlis, Beer & Rojek, "Iterative coupling of boundary and discrete element
methods using an overlapping FEM zone").
"""

__version__ = "0.1.0"
