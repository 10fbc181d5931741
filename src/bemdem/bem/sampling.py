"""A triangulated sample of a region's domain, for field plots and VTK."""

from __future__ import annotations

import matplotlib.tri as mtri
import numpy as np

from bemdem.bem.interior import INSIDE, classify_points, dist_to_boundary
from bemdem.bem.region import BemRegion

__all__ = ["field_grid"]


def field_grid(region: BemRegion, n_points: int = 2500) -> tuple[np.ndarray, np.ndarray]:
    """Grid points inside the region plus its boundary nodes, and a triangulation.

    A finite region is sampled over its bounding box; an infinite one over the box of its
    curves enlarged by their extent on every side.  Triangles whose centroid lies outside
    the region (in holes, in the excavation) are dropped.

    Returns
    -------
    points : [n, 2]; triangles : [m, 3] int64
    """
    nodes = region.mesh.nodes
    lo, hi = nodes.min(axis=0), nodes.max(axis=0)
    ext = hi - lo
    if region.infinite:
        lo, hi = lo - ext, hi + ext
        ext = hi - lo
    h = np.sqrt(ext[0] * ext[1] / n_points)
    nx = max(int(np.ceil(ext[0] / h)), 2)
    ny = max(int(np.ceil(ext[1] / h)), 2)
    gx, gy = np.meshgrid(np.linspace(lo[0], hi[0], nx + 1), np.linspace(lo[1], hi[1], ny + 1))
    grid = np.column_stack([gx.ravel(), gy.ravel()])
    grid = grid[classify_points(region, grid) == INSIDE]
    # keep grid points off the boundary by a fraction of the spacing (nodes cover it)
    grid = grid[dist_to_boundary(region, grid) > 0.25 * h]
    pts = np.vstack([nodes, grid])
    tri = mtri.Triangulation(pts[:, 0], pts[:, 1])
    cen = pts[tri.triangles].mean(axis=1)
    keep = classify_points(region, cen) == INSIDE
    return pts, tri.triangles[keep].astype(np.int64)
