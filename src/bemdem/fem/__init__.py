"""Explicit dynamic finite elements for the zone that carries the DEM to the BEM
(paper section 4.2, eq. 23): plane bilinear quadrilaterals and linear triangles."""

from bemdem.fem.explicit import FemModel
from bemdem.fem.mesh import FemMesh, annulus_mesh, rectangle_mesh

__all__ = ["FemMesh", "rectangle_mesh", "annulus_mesh", "FemModel"]
