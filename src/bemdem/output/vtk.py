"""VTK output (``.vtu`` through meshio) that ParaView opens.

The boundary is written on its traction nodes, so that a corner carries one point per
side and the traction may jump there; quadratic elements are VTK ``line3`` cells
(meshio order: start, end, middle).
"""

from __future__ import annotations

from pathlib import Path

import meshio
import numpy as np

__all__ = ["write_boundary_vtk", "write_field_vtk", "principal_stresses"]


def principal_stresses(stress: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Algebraic major and minor principal stresses of ``[n, 3]`` (xx, yy, xy) stresses."""
    c = 0.5 * (stress[:, 0] + stress[:, 1])
    r = np.hypot(0.5 * (stress[:, 0] - stress[:, 1]), stress[:, 2])
    return c + r, c - r


def _xyz(p: np.ndarray) -> np.ndarray:
    return np.column_stack([p, np.zeros(len(p))])


def write_boundary_vtk(path: Path, mesh, u_nodes, t_tnodes, name: str = "") -> Path:
    """Boundary mesh with induced displacement ``u`` and total traction ``t`` (point data).

    Parameters
    ----------
    mesh : BoundaryMesh
    u_nodes : [N, 2] displacement at mesh nodes; t_tnodes : [Nt, 2] traction at traction nodes
    """
    pts = mesh.nodes[mesh.tnode_node]
    lin = mesh.nen == 2
    cells = []
    if np.any(lin):
        cells.append(("line", mesh.tconn[lin][:, :2]))
    if np.any(~lin):
        cells.append(("line3", mesh.tconn[~lin][:, [0, 2, 1]]))
    edge = np.concatenate([mesh.elem_name[lin], mesh.elem_name[~lin]])
    m = meshio.Mesh(
        _xyz(pts), cells,
        point_data={"u": _xyz(u_nodes[mesh.tnode_node]), "traction": _xyz(t_tnodes)},
        cell_data={"edge": [edge[: int(lin.sum())], edge[int(lin.sum()):]][: len(cells)]
                   if len(cells) == 2 else [edge]},
    )
    path = Path(path)
    meshio.write(path, m)
    return path


def write_field_vtk(path: Path, points, triangles, u, stress) -> Path:
    """A triangulated sample of the interior field: u, stress tensor and principal stresses."""
    s1, s3 = principal_stresses(stress)
    sig = np.zeros((len(points), 9))
    sig[:, 0], sig[:, 4] = stress[:, 0], stress[:, 1]
    sig[:, 1] = sig[:, 3] = stress[:, 2]
    m = meshio.Mesh(
        _xyz(points), [("triangle", triangles)],
        point_data={
            "u": _xyz(u), "stress": sig, "sxx": stress[:, 0], "syy": stress[:, 1],
            "sxy": stress[:, 2], "s_major": s1, "s_minor": s3,
        },
    )
    path = Path(path)
    meshio.write(path, m)
    return path
