"""Patch tests: states that the element interpolation holds exactly come out exact."""

import numpy as np
import pytest

from bemdem.bem.interior import evaluate
from conftest import polygon, region

SQUARE = [[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [0.0, 1.0]]
NAMES = ("bottom", "right", "top", "left")


@pytest.mark.parametrize("element", ["linear", "quadratic"])
@pytest.mark.parametrize("plane", ["strain", "stress"])
def test_constant_stress_mixed_conditions(element, plane):
    """Rollers on two sides, tractions on the others: a biaxial homogeneous state."""
    E, nu = 3e10, 0.3
    sxx, syy = 2e6, -5e6
    reg = region(
        [polygon(SQUARE, NAMES, element, 0.3)], E=E, nu=nu, plane=plane,
        conditions={
            "left": {"displacement": (0.0, None)},
            "bottom": {"displacement": (None, 0.0)},
            "right": {"traction": (sxx, 0.0)},
            "top": {"traction": (0.0, syy)},
        },
    )
    exx, eyy, _ = reg.material.strain(sxx, syy, 0.0)
    sol = reg.solve()
    x = reg.mesh.nodes
    exact = np.column_stack([exx * x[:, 0], eyy * x[:, 1]])
    assert np.abs(sol.u - exact).max() <= 1e-9 * np.abs(exact).max()
    pts = np.array([[1.0, 0.5], [0.1, 0.9], [1.99, 0.01], [2.0, 0.5], [0.0, 0.0], [1.0, 1e-7]])
    u, s, _ = evaluate(reg, sol, pts)
    assert np.allclose(u, np.column_stack([exx * pts[:, 0], eyy * pts[:, 1]]), rtol=0,
                       atol=1e-9 * np.abs(exact).max())
    assert np.allclose(s, [[sxx, syy, 0.0]] * len(pts), rtol=0, atol=1e-7 * abs(syy))


@pytest.mark.parametrize("element", ["linear", "quadratic"])
def test_fixed_base_double_dirichlet_corner(element):
    """Base fixed, one side on rollers: the corner has unknown tractions on both sides."""
    E, p = 1e11, 5e7
    reg = region(
        [polygon(SQUARE, NAMES, element, 0.25)], E=E, nu=0.0,
        conditions={
            "bottom": {"displacement": (0.0, 0.0)},
            "left": {"displacement": (0.0, None)},
            "top": {"pressure": p},
        },
    )
    sol = reg.solve()
    x = reg.mesh.nodes
    scale = p / E
    assert np.allclose(sol.u[:, 1], -p * x[:, 1] / E, rtol=0, atol=1e-9 * scale)
    assert np.allclose(sol.u[:, 0], 0.0, atol=1e-9 * scale)
    bottom = reg.mesh.tconn[reg.mesh.elem_name == reg.mesh.names.index("bottom")]
    assert np.allclose(reg.total_traction(sol)[bottom[bottom >= 0]], [0.0, p], atol=1e-6 * p)
    left = reg.mesh.tconn[reg.mesh.elem_name == reg.mesh.names.index("left")]
    assert np.allclose(reg.total_traction(sol)[left[left >= 0]], 0.0, atol=1e-6 * p)


@pytest.mark.parametrize("infinite", [False, True])
def test_rigid_translation_gives_zero_stress(infinite):
    """Every edge displaced by the same vector: no stress anywhere (finite region);
    an infinite region with a displaced hole wall is not rigid, so only the finite case
    is a rigid motion, and the infinite one checks the traction-free far field instead."""
    if infinite:
        reg = region([polygon(SQUARE, NAMES, size=0.25)], infinite=True)
        sol = reg.solve()
        assert np.abs(sol.u).max() == 0.0 and np.abs(sol.t).max() == 0.0
        return
    d = (1e-3, -2e-3)
    reg = region([polygon(SQUARE, NAMES, size=0.25)],
                 conditions={n: {"displacement": d} for n in NAMES})
    sol = reg.solve()
    assert np.abs(sol.t).max() < 1e-8 * reg.material.E * 1e-3
    u, s, _ = evaluate(reg, sol, [[1.0, 0.5], [0.05, 0.05], [2.0, 1.0]])
    assert np.allclose(u, d, atol=1e-12)
    assert np.abs(s).max() < 1e-8 * reg.material.E * 1e-3
