"""The BEM region as a coupling partner: Dirichlet and Neumann answers of the condensed
interface (paper eqs. 13-22) against the Kelvin solution of a pressurised hole."""

import numpy as np
import pytest
from tests.conftest import circle, region

from bemdem.bem.partner import BemPartner
from bemdem.coupling import Condition
from bemdem.errors import SolverError

A, P, E, NU = 1.0, 1.0e6, 1.0e10, 0.25


def _partner():
    reg = region([circle((0, 0), A, "wall", element="linear", size=0.05)], E=E, nu=NU,
                 infinite=True)
    return BemPartner(reg, {"k": "wall"})


def _pressure_forces(x):
    """Consistent nodal forces of a pressure P on the hole's wall (on the region), for the
    linear polygon through the nodes ``x`` ordered around the hole."""
    n = len(x)
    f = np.zeros((n, 2))
    for i in range(n):
        a, b = x[i], x[(i + 1) % n]
        L = np.linalg.norm(b - a)
        nrm = -(a + b) / np.linalg.norm(a + b)  # into the hole: the region's outward normal
        f[i] += -P * nrm * L / 2
        f[(i + 1) % n] += -P * nrm * L / 2
    return f


def test_neumann_answer_is_kelvins_hole_and_a_small_net_force_is_removed():
    p = _partner()
    x = p.interface_nodes("k")
    order = np.argsort(np.arctan2(x[:, 1], x[:, 0]))
    f = np.zeros_like(x)
    f[order] = _pressure_forces(x[order])
    u = p.solve({"k": Condition("neumann", f)})["k"].u
    G = E / (2 * (1 + NU))
    ur = np.sum(u * x, axis=1) / A
    assert ur == pytest.approx(P * A / (2 * G), rel=2e-3)
    # a net resultant of 1e-4 of the forces' magnitude is spread out and removed
    per_node = 1e-4 * np.abs(f).sum() / len(f) ** 2 * np.array([1.0, 0.5])
    u2 = p.solve({"k": Condition("neumann", f + per_node)})["k"].u
    assert p.net_removed == pytest.approx(np.linalg.norm(per_node) * len(f), rel=1e-3)
    # the same self-equilibrated forces: the same answer, to the solve's round-off
    np.testing.assert_allclose(u2, u, atol=1e-7 * np.abs(u).max())
    # the Dirichlet answer for that displacement gives the forces back
    back = p.solve({"k": Condition("dirichlet", u)})["k"].f
    np.testing.assert_allclose(back, f, atol=1e-6 * np.abs(f).max())


def test_an_unbalanced_neighbour_is_refused():
    p = _partner()
    x = p.interface_nodes("k")
    f = np.zeros_like(x)
    f[:, 0] = 1e3  # all in one direction: nothing balances it
    with pytest.raises(SolverError, match="net resultant"):
        p.solve({"k": Condition("neumann", f)})
