"""VTK output (``.vtu`` through meshio, ``.pvd`` collections) that ParaView opens.

Every file names a quantity the same way (SI units, tension positive):

=========================  ====================================================  ======
array                      meaning                                               unit
=========================  ====================================================  ======
``displacement``           3 components (x, y, 0)                                m
``traction``               3 components (x, y, 0), total traction on a boundary  Pa
``stress``                 9 components, the full 3x3 tensor row by row (xx,     Pa
                           xy, 0, xy, yy, 0, 0, 0, 0): ParaView's tensor
``stress_principal_max``   algebraically largest in-plane principal stress       Pa
``stress_principal_min``   algebraically smallest (the most compressive)         Pa
``velocity``               3 components (x, y, 0)                                m/s
``rotation``               rotation about z                                      rad
=========================  ====================================================  ======

The boundary is written on its traction nodes, so that a corner carries one point per
side and the traction may jump there; quadratic elements are VTK ``line3`` cells
(meshio order: start, end, middle).
"""

from __future__ import annotations

from pathlib import Path
from xml.etree import ElementTree as ET

import meshio
import numpy as np

__all__ = ["write_boundary_vtk", "write_field_vtk", "write_pvd", "principal_stresses",
           "stress_tensor", "stress_point_data"]


def principal_stresses(stress: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Algebraic in-plane principal stresses.

    Parameters
    ----------
    stress : ndarray, shape (n, 3)
        Components xx, yy, xy.

    Returns
    -------
    s_max, s_min : ndarray, shape (n,)
        Largest and smallest (most compressive, tension positive) principal stress.
    """
    stress = np.asarray(stress, float)
    c = 0.5 * (stress[:, 0] + stress[:, 1])
    r = np.hypot(0.5 * (stress[:, 0] - stress[:, 1]), stress[:, 2])
    return c + r, c - r


def stress_tensor(stress: np.ndarray) -> np.ndarray:
    """The ``[n, 9]`` full tensor (row by row) of ``[n, 3]`` (xx, yy, xy) plane stresses."""
    stress = np.asarray(stress, float)
    sig = np.zeros((len(stress), 9))
    sig[:, 0], sig[:, 4] = stress[:, 0], stress[:, 1]
    sig[:, 1] = sig[:, 3] = stress[:, 2]
    return sig


def stress_point_data(stress: np.ndarray) -> dict[str, np.ndarray]:
    """``stress``, ``stress_principal_max`` and ``stress_principal_min`` of ``[n, 3]``
    (xx, yy, xy) stresses, as written by every bemdem VTK file."""
    s1, s3 = principal_stresses(stress)
    return {"stress": stress_tensor(stress), "stress_principal_max": s1,
            "stress_principal_min": s3}


def _xyz(p: np.ndarray) -> np.ndarray:
    return np.column_stack([p, np.zeros(len(p))])


def write_boundary_vtk(path: Path, mesh, u_nodes, t_tnodes, name: str = "") -> Path:
    """Boundary mesh with its ``displacement`` and ``traction`` (point data).

    Parameters
    ----------
    path : Path
        The ``.vtu`` file to write.
    mesh : BoundaryMesh
        The boundary; one point per traction node.
    u_nodes : ndarray, shape (N, 2)
        Induced displacement at the mesh nodes, m.
    t_tnodes : ndarray, shape (Nt, 2)
        Total traction at the traction nodes, Pa.
    name : str, optional
        Unused; kept for callers that pass it.

    Returns
    -------
    Path
        ``path``. Cell data ``edge`` is the index of the edge's name in ``mesh.names``.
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
        point_data={"displacement": _xyz(u_nodes[mesh.tnode_node]),
                    "traction": _xyz(t_tnodes)},
        cell_data={"edge": [edge[: int(lin.sum())], edge[int(lin.sum()):]][: len(cells)]
                   if len(cells) == 2 else [edge]},
    )
    path = Path(path)
    meshio.write(path, m)
    return path


def write_field_vtk(path: Path, points, triangles, u, stress) -> Path:
    """A triangulated sample of the interior field.

    Parameters
    ----------
    path : Path
        The ``.vtu`` file to write.
    points : ndarray, shape (n, 2)
        Sample points, m.
    triangles : ndarray, shape (m, 3)
        Their triangles.
    u : ndarray, shape (n, 2)
        Displacement, m.
    stress : ndarray, shape (n, 3)
        Stress xx, yy, xy, Pa.

    Returns
    -------
    Path
        ``path``, with point data ``displacement``, ``stress`` (9 components),
        ``stress_principal_max`` and ``stress_principal_min``.
    """
    m = meshio.Mesh(
        _xyz(points), [("triangle", triangles)],
        point_data={"displacement": _xyz(u), **stress_point_data(stress)},
    )
    path = Path(path)
    meshio.write(path, m)
    return path


def write_pvd(path: Path, entries: list[tuple[float, str]]) -> Path:
    """A ParaView collection (``.pvd``) that plays files as time steps.

    Parameters
    ----------
    path : Path
        The ``.pvd`` file to write.
    entries : list of (float, str)
        Time value (e.g. the stage number or the time, s) and file name relative to the
        ``.pvd``'s folder, one per step; written in order of time.

    Returns
    -------
    Path
        ``path``.

    Notes
    -----
    Write one collection per part (particles, bonds, FEM zone, boundary) of a staged run
    and open it in ParaView: the time controls step through the stages.
    """
    root = ET.Element("VTKFile", type="Collection", version="0.1", byte_order="LittleEndian")
    coll = ET.SubElement(root, "Collection")
    for t, name in sorted(entries, key=lambda e: float(e[0])):
        ET.SubElement(coll, "DataSet", timestep=repr(float(t)), group="", part="0",
                      file=Path(name).as_posix())
    ET.indent(root)
    path = Path(path)
    ET.ElementTree(root).write(path, encoding="utf-8", xml_declaration=True)
    return path
