"""The FE field's rotation at points (the operator of the rotation tie)."""

import numpy as np
import pytest

from bemdem.demfem.overlap import rotation_operator
from bemdem.errors import ModelError
from bemdem.fem.mesh import polygon_mesh


@pytest.mark.parametrize("kind", ["quad4", "tri3"])
def test_rotation_of_a_linear_field_is_exact_anywhere(kind):
    """For ``u = H x`` (any H: strain and rotation) the operator gives ``(H_yx - H_xy) / 2``
    at every point of a distorted mesh, to round-off; a pure strain gives zero."""
    mesh = polygon_mesh([[0.0, 0.0], [1.0, 0.1], [1.2, 0.9], [-0.1, 1.0]], 0.13, kind=kind)
    rng = np.random.default_rng(4)
    pts = rng.uniform(0.1, 0.8, (200, 2))
    R = rotation_operator(mesh, pts)
    for H in (rng.normal(size=(2, 2)), np.array([[1.0, 0.4], [0.4, -2.0]])):
        u = mesh.nodes @ H.T
        omega = R @ u.ravel()
        assert np.abs(omega - 0.5 * (H[1, 0] - H[0, 1])).max() < 1e-12 * np.abs(H).max()


def test_rotation_of_a_point_outside_the_mesh_is_refused():
    mesh = polygon_mesh([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]], 0.25)
    with pytest.raises(ModelError, match=r"\[2\.0, 0\.5\] lies outside"):
        rotation_operator(mesh, [[0.5, 0.5], [2.0, 0.5]])
