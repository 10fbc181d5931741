"""Interface condensation F = F0 + K u (paper eqs. 13-22)."""

import numpy as np
import pytest

from bemdem.errors import SolverError
from conftest import circle, observed_order, polygon, region

SQUARE = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]
NAMES = ("bottom", "right", "top", "left")


def _nodes_of(reg, name):
    m = reg.mesh
    els = m.elements_named([name])
    return np.unique(m.conn[els][m.conn[els] >= 0])


@pytest.mark.parametrize("element", ["linear", "quadratic"])
def test_condensed_equals_full_solve_finite(element):
    T = (2e6, -7e6)
    curves = [polygon(SQUARE, NAMES, element, 0.15)]
    full = region(curves, nu=0.2, conditions={"bottom": {"displacement": (0, 0)},
                                              "top": {"traction": T},
                                              "right": {"pressure": 1e6}})
    sol = full.solve()
    nodes, F = full.nodal_forces(sol, ["top"])
    cond = region(curves, nu=0.2, conditions={"bottom": {"displacement": (0, 0)},
                                              "right": {"pressure": 1e6}}).condense(["top"])
    assert np.array_equal(cond.nodes, nodes)
    scale_u = np.abs(sol.u).max()
    u_c = cond.displacements(F)
    assert np.abs(u_c - sol.u[nodes]).max() < 1e-9 * scale_u
    assert np.abs(cond.forces(sol.u[nodes]) - F).max() < 1e-9 * np.abs(F).max()
    rec = cond.recover(u_c)
    assert np.abs(rec.u - sol.u).max() < 1e-9 * scale_u
    assert np.abs(rec.t - sol.t).max() < 1e-8 * 7e6


def test_condensed_equals_full_solve_infinite_with_insitu():
    insitu = (-5e6, -12e6, 2e6)
    curves = [circle((1.0, 2.0), 1.5, "wall", size=0.2)]
    full = region(curves, infinite=True, insitu=insitu, conditions={"wall": {"pressure": 3e6}})
    sol = full.solve()
    nodes, F = full.nodal_forces(sol, ["wall"])
    cond = region(curves, infinite=True, insitu=insitu).condense(["wall"])
    u_c = cond.displacements(F)
    diff = u_c - sol.u[nodes]
    scale = np.abs(sol.u).max()
    # the traction solve lets the discrete (round-off to O(h^p)) net traction act through
    # ln r; the condensed inverse holds the net force at zero and u(infinity) = 0: they
    # differ by a rigid translation of discretisation size only
    assert np.abs(diff - diff.mean(axis=0)).max() < 1e-9 * scale
    assert np.abs(diff.mean(axis=0)).max() < 1e-5 * scale
    assert np.abs(cond.forces(u_c) - F).max() < 1e-9 * np.abs(F).max()
    assert cond.supported


@pytest.mark.parametrize("radius", [0.5, 1.284, 5.0, 50.0])
def test_infinite_region_stiffness_is_positive_and_unit_free(radius):
    """Rigid translations of a hole wall in an infinite plane cost no force (2D); the
    other modes are positive, whatever the size (no degenerate scale) and the unit."""
    def stiffness(scale):
        reg = region([circle((0, 0), radius * scale, "wall", size=radius * scale / 8)],
                     infinite=True)
        return reg.condense(["wall"]).K

    Km = stiffness(1.0)
    Kmm = stiffness(1000.0)  # the same hole in millimetres: K in N/mm per unit thickness
    assert np.allclose(Kmm, Km, rtol=0, atol=1e-9 * np.abs(Km).max())
    ev = np.sort(np.linalg.eigvalsh(0.5 * (Km + Km.T)))
    assert np.abs(ev[:2]).max() < 1e-8 * ev[-1]
    assert ev[2] > 1e-3 * ev[-1]
    translation = np.tile([1.0, 0.0], Km.shape[0] // 2)
    assert np.abs(Km @ translation).max() < 1e-9 * np.abs(Km).max()


def test_displaced_lining_in_infinite_region_has_zero_net_force():
    """A hole wall given a uniform displacement: the whole plane translates with it."""
    reg = region([circle((0, 0), 5.0, "wall", size=0.5)], infinite=True,
                 conditions={"wall": {"displacement": (1e-3, -2e-3)}})
    sol = reg.solve()
    assert np.abs(reg.total_traction(sol)).max() < 1e-6 * reg.material.E * 1e-3 / 5.0
    assert sol.u_inf == pytest.approx([1e-3, -2e-3], rel=1e-9)


def test_fixed_interface_in_insitu_stress_carries_the_insitu_forces():
    """With the wall held (u = 0), nothing is induced: F0 is the in-situ traction's forces."""
    insitu = (-5e6, -12e6, 2e6)
    reg = region([circle((0, 0), 1.0, "wall", size=0.2)], infinite=True, insitu=insitu)
    cond = reg.condense(["wall"])
    s0 = np.array([[insitu[0], insitu[2]], [insitu[2], insitu[1]]])
    m = reg.mesh
    Mx = reg.consistent_matrix(np.arange(m.n_elements))
    expected = (Mx @ (reg._tnode_normals @ s0.T))[cond.nodes]
    assert np.abs(cond.F0 - expected).max() < 1e-6 * np.abs(expected).max()


@pytest.mark.parametrize("element,weights", [("linear", [0.5, 1.0]),
                                             ("quadratic", [1 / 6, 4 / 6, 2 / 6])])
def test_uniform_traction_gives_exact_consistent_nodal_forces(element, weights):
    """nu = 0, base held, top loaded: the interface (base) carries the uniform stress."""
    p, h = 4e6, 0.25
    reg = region([polygon(SQUARE, NAMES, element, h)], nu=0.0,
                 conditions={"top": {"pressure": p}})
    cond = reg.condense(["bottom"])
    Fy = cond.F0[:, 1]
    x = cond.points[:, 0]
    ends = np.isclose(x, 0.0) | np.isclose(x, 1.0)
    n_el = int(round(1.0 / h))
    assert len(Fy) == (n_el + 1 if element == "linear" else 2 * n_el + 1)
    assert np.allclose(Fy[ends], weights[0] * p * h, rtol=1e-8)
    if element == "linear":
        assert np.allclose(Fy[~ends], p * h, rtol=1e-8)
    else:
        order = np.argsort(x)
        inner = Fy[order][1:-1]
        assert np.allclose(inner[0::2], 4 / 6 * p * h, rtol=1e-8)
        assert np.allclose(inner[1::2], 2 / 6 * p * h, rtol=1e-8)
    assert np.abs(cond.F0[:, 0]).max() < 1e-8 * p * h
    assert Fy.sum() == pytest.approx(p * 1.0, rel=1e-10)


@pytest.mark.parametrize("infinite,order", [(False, 1.5), (True, 3.0)])
def test_stiffness_symmetric_within_discretisation_and_positive_definite(infinite, order):
    """Collocation makes K unsymmetric entry by entry at the element scale (a few per cent
    near the diagonal, whatever h); on smooth interface modes its asymmetry vanishes with
    refinement at an observed order, and its symmetric part is positive definite (but for
    the two free translations of an infinite region)."""
    sizes = np.array([0.2, 0.1, 0.05])
    asym = []
    for h in sizes:
        if infinite:
            reg = region([circle((0, 0), 1.0, "wall", size=h)], infinite=True)
            cond = reg.condense(["wall"])
            s = np.arctan2(cond.points[:, 1], cond.points[:, 0])
            funcs = [f(m * s) for m in range(1, 5) for f in (np.cos, np.sin)]
        else:
            reg = region([polygon(SQUARE, NAMES, size=h)],
                         conditions={"bottom": {"displacement": (0, 0)}})
            cond = reg.condense(["top"])
            funcs = [np.cos(m * np.pi * cond.points[:, 0]) for m in range(4)]
        modes = []
        for f in funcs:
            for comp in range(2):
                u = np.zeros((len(f), 2))
                u[:, comp] = f
                modes.append(u.ravel())
        V = np.array(modes).T
        Kc = cond.K
        Kr = V.T @ Kc @ V
        asym.append(np.abs(Kr - Kr.T).max() / np.abs(Kr).max())
        ev = np.sort(np.linalg.eigvalsh(0.5 * (Kc + Kc.T)))
        n_free = 2 if infinite else 0  # rigid translations of an infinite plane cost nothing
        assert np.abs(ev[:n_free]).max(initial=0) < 1e-8 * ev[-1]
        assert ev[n_free] > 0
        assert cond.supported
    assert observed_order(sizes, asym) >= order
    assert asym[-1] < 1e-2


def test_floating_without_interface_gives_rigid_modes_and_refuses_forces():
    reg = region([polygon(SQUARE, NAMES, size=0.2)], conditions={"top": {"pressure": 1e6}})
    cond = reg.condense(["bottom"])
    assert not cond.supported
    ev = np.sort(np.abs(np.linalg.eigvalsh(0.5 * (cond.K + cond.K.T))))
    assert ev[2] < 1e-3 * ev[-1]
    assert ev[3] > 1e-2 * ev[-1]
    with pytest.raises(SolverError, match="floats"):
        cond.displacements(cond.F0)
    # the Dirichlet direction works: forces for given displacements
    assert np.all(np.isfinite(cond.forces(np.zeros_like(cond.F0))))
