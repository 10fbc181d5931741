"""Structured meshes of quadrilaterals (quad4) or triangles (tri3)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bemdem.errors import ModelError

__all__ = ["FemMesh", "rectangle_mesh", "annulus_mesh"]


@dataclass
class FemMesh:
    """Nodes ``[n, 2]`` and element connectivity ``[e, 4]`` (quad4, counter-clockwise) or
    ``[e, 3]`` (tri3); ``kind`` is "quad4" or "tri3"."""

    nodes: np.ndarray
    elements: np.ndarray
    kind: str

    def areas(self) -> np.ndarray:
        """Signed element areas (positive for counter-clockwise elements)."""
        x = self.nodes[self.elements]
        return 0.5 * np.sum(x[:, :, 0] * np.roll(x[:, :, 1], -1, axis=1)
                            - np.roll(x[:, :, 0], -1, axis=1) * x[:, :, 1], axis=1)


def _grid(nx: int, ny: int, kind: str):
    ids = np.arange((nx + 1) * (ny + 1)).reshape(ny + 1, nx + 1)
    a, b = ids[:-1, :-1].ravel(), ids[:-1, 1:].ravel()
    c, d = ids[1:, 1:].ravel(), ids[1:, :-1].ravel()
    if kind == "quad4":
        return np.column_stack([a, b, c, d])
    if kind == "tri3":
        return np.vstack([np.column_stack([a, b, c]), np.column_stack([a, c, d])])
    raise ModelError(f"element must be quad4 or tri3 (got {kind!r})")


def rectangle_mesh(x0, y0, x1, y1, size: float, kind: str = "quad4") -> FemMesh:
    """A structured mesh of the rectangle with elements of about ``size``."""
    if not (x1 > x0 and y1 > y0 and size > 0):
        raise ModelError("rectangle_mesh needs x1 > x0, y1 > y0 and size > 0")
    nx = max(1, int(np.ceil((x1 - x0) / size - 1e-9)))
    ny = max(1, int(np.ceil((y1 - y0) / size - 1e-9)))
    gx, gy = np.meshgrid(np.linspace(x0, x1, nx + 1), np.linspace(y0, y1, ny + 1))
    return FemMesh(np.column_stack([gx.ravel(), gy.ravel()]), _grid(nx, ny, kind), kind)


def annulus_mesh(center, inner: float, outer: float, size: float,
                 kind: str = "quad4") -> FemMesh:
    """A structured mesh of an annulus (rings by ``size``, sectors of about ``size``)."""
    if not (outer > inner > 0 and size > 0):
        raise ModelError("annulus_mesh needs outer > inner > 0 and size > 0")
    nr = max(1, int(np.ceil((outer - inner) / size - 1e-9)))
    nt = max(8, int(np.ceil(2 * np.pi * outer / size - 1e-9)))
    r = np.linspace(inner, outer, nr + 1)
    th = 2 * np.pi * np.arange(nt) / nt
    R, T = np.meshgrid(r, th, indexing="ij")
    nodes = np.asarray(center, float) + np.column_stack(
        [(R * np.cos(T)).ravel(), (R * np.sin(T)).ravel()])
    ids = np.arange((nr + 1) * nt).reshape(nr + 1, nt)
    a, b = ids[:-1, :].ravel(), np.roll(ids[:-1, :], -1, axis=1).ravel()
    c, d = np.roll(ids[1:, :], -1, axis=1).ravel(), ids[1:, :].ravel()
    # counter-clockwise: inner ring a -> outer d ... order (a, d, c, b) runs CCW in (r, theta)
    quads = np.column_stack([a, b, c, d])
    mesh = FemMesh(nodes, quads, "quad4")
    if np.any(mesh.areas() < 0):
        quads = quads[:, ::-1]
    if kind == "tri3":
        quads = np.vstack([quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]])
    elif kind != "quad4":
        raise ModelError(f"element must be quad4 or tri3 (got {kind!r})")
    return FemMesh(nodes, quads, kind)
