"""The explicit FEM zone against closed forms: patch test, bar, wave speed, time step."""

import numpy as np
import pytest

from bemdem.elastic import Elastic
from bemdem.errors import ModelError
from bemdem.fem import FemModel, annulus_mesh, rectangle_mesh


@pytest.mark.parametrize("kind", ["quad4", "tri3"])
@pytest.mark.parametrize("plane", ["strain", "stress"])
def test_patch_test_on_a_distorted_mesh(kind, plane):
    """A linear displacement field: zero force at interior nodes, exact constant stress."""
    m = rectangle_mesh(0, 0, 2, 1, 0.25, kind)
    rng = np.random.default_rng(0)
    x = m.nodes
    inner = (x[:, 0] > 1e-9) & (x[:, 0] < 2 - 1e-9) & (x[:, 1] > 1e-9) & (x[:, 1] < 1 - 1e-9)
    m.nodes[inner] += rng.uniform(-0.05, 0.05, (inner.sum(), 2))
    mat = Elastic(1e9, 0.3, plane)
    f = FemModel(m, mat, 2000.0)
    ex, ey, exy = 1e-3, -2e-4, 2.5e-4
    f.u[:] = np.column_stack([ex * m.nodes[:, 0] + exy * m.nodes[:, 1],
                              ey * m.nodes[:, 1] + exy * m.nodes[:, 0]])
    F = f.internal_forces()
    assert np.abs(F[inner]).max() < 1e-9 * np.abs(F).max()
    assert np.allclose(f.stresses(), mat.stress(ex, ey, exy), rtol=1e-10)


def test_uniaxial_bar_reaches_the_closed_form_by_dynamic_relaxation():
    """Plane stress bar, left end on rollers, end load: u_tip = F L / (E A)."""
    L, H, E = 2.0, 0.2, 1e9
    m = rectangle_mesh(0, 0, L, H, 0.1, "quad4")
    f = FemModel(m, Elastic(E, 0.25, "stress"), 2000.0, damping=0.7)
    left = m.nodes[:, 0] < 1e-9
    right = m.nodes[:, 0] > L - 1e-9
    f.fix[left, 0] = True
    f.fix[np.flatnonzero(left)[0], 1] = True
    s = 1e6
    ys = np.sort(m.nodes[right, 1])
    trib = np.diff(np.concatenate([[0], 0.5 * (ys[1:] + ys[:-1]), [H]]))
    order = np.argsort(m.nodes[right, 1])
    f.f_ext[np.flatnonzero(right)[order], 0] = s * trib
    for _ in range(200):
        f.step(100)
        if np.abs(f.v).max() < 1e-12 * s / E / f.dt:
            break
    tip = f.u[right, 0].mean()
    assert tip == pytest.approx(s * L / E, rel=1e-4)
    assert f.stresses()[:, 0] == pytest.approx(np.full(len(m.elements), s), rel=1e-4)


@pytest.mark.parametrize("kind", ["quad4", "tri3"])
def test_p_wave_travels_at_the_constrained_modulus_speed(kind):
    """Rollers on both long sides (1D strain): c = sqrt((lambda + 2 mu) / rho)."""
    L, H, E, nu, rho = 10.0, 0.1, 1e9, 0.25, 2000.0
    m = rectangle_mesh(0, 0, L, H, 0.05, kind)
    mat = Elastic(E, nu, "strain")
    f = FemModel(m, mat, rho, safety=0.5)
    x = m.nodes
    f.fix[:, 1] = True
    left = x[:, 0] < 1e-9
    f.fix[left, 0] = True
    f.vpres[left, 0] = 1e-3
    G = mat.G
    lam = 2 * G * nu / (1 - 2 * nu)
    c = np.sqrt((lam + 2 * G) / rho)
    probe = np.flatnonzero(np.isclose(x[:, 0], 6.0))
    t_arrive = None
    while f.time < 1.5 * 6.0 / c:
        f.step(5)
        if t_arrive is None and f.v[probe, 0].mean() > 0.5e-3:
            t_arrive = f.time
    assert 6.0 / t_arrive == pytest.approx(c, rel=0.02)


def test_time_step_above_critical_is_refused_and_below_is_stable():
    m = rectangle_mesh(0, 0, 1, 1, 0.1)
    f = FemModel(m, Elastic(1e9, 0.3), 2000.0)
    with pytest.raises(ModelError, match="critical step"):
        FemModel(m, Elastic(1e9, 0.3), 2000.0, dt=1.01 * f.dt_crit)
    g = FemModel(m, Elastic(1e9, 0.3), 2000.0, dt=0.99 * f.dt_crit)
    g.u[:] = np.random.default_rng(1).normal(0, 1e-6, g.u.shape)
    g.step(3000)
    assert np.abs(g.u).max() < 1e-4


def test_annulus_mesh_is_valid_and_conserves_area():
    for kind in ("quad4", "tri3"):
        m = annulus_mesh((1.0, -1.0), 1.0, 3.0, 0.1, kind)
        a = m.areas()
        assert np.all(a > 0)
        assert a.sum() == pytest.approx(np.pi * (9 - 1), rel=2e-3)


@pytest.mark.parametrize("kind", ["quad4", "tri3"])
def test_stress_anywhere_in_an_element_is_the_uniform_state(kind):
    """Under a linear displacement field every point of every element has the stress
    D eps (plane strain Hooke), including at off-centre local coordinates of a quad4."""
    mesh = rectangle_mesh(0, 0, 2, 1, 0.25, kind)
    mesh.nodes[:, 0] += 0.05 * np.sin(3 * mesh.nodes[:, 1])  # distorted elements
    fem = FemModel(mesh, Elastic(3e10, 0.3, "strain"), 2500.0)
    eps = np.array([[1e-4, 3e-5], [3e-5, -2e-4]])
    fem.u[:] = mesh.nodes @ eps.T
    rng = np.random.default_rng(0)
    el = rng.integers(0, len(mesh.elements), 20)
    nat = rng.uniform(-0.9, 0.9, (20, 2))
    s = fem.stress_at(el, nat)
    lam, G = 3e10 * 0.3 / (1.3 * 0.4), 3e10 / 2.6
    tr = eps[0, 0] + eps[1, 1]
    want = [lam * tr + 2 * G * eps[0, 0], lam * tr + 2 * G * eps[1, 1], 2 * G * eps[0, 1]]
    np.testing.assert_allclose(s, np.tile(want, (20, 1)), rtol=1e-9, atol=1e-9 * abs(want[1]))


def test_assembled_stiffness_gives_the_internal_forces():
    """``stiffness_matrix() u`` is the kernels' ``K u`` for any displacement (weights
    included), and it is symmetric."""
    mesh = rectangle_mesh(0.0, 0.0, 1.0, 0.6, 0.2, "quad4")
    fem = FemModel(mesh, Elastic(1e10, 0.25, "strain"), 2600.0,
                   weight=lambda p: 0.3 + 0.7 * p[:, 0])
    u = np.random.default_rng(1).normal(size=mesh.nodes.shape)
    K = fem.stiffness_matrix()
    assert np.allclose(K @ u.ravel(), fem.internal_forces(u).ravel(), rtol=1e-12,
                       atol=1e-12 * np.abs(K).max())
    assert abs(K - K.T).max() < 1e-9 * abs(K).max()
