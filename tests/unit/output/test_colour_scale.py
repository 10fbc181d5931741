"""Colour maps, ranges and clipping of stress maps; log-axis series of convergence.png."""

from __future__ import annotations

from types import SimpleNamespace as NS

import matplotlib.image as mpimg
import numpy as np
import pytest

from bemdem.output.figures import colour_scale, log_series, plot_convergence, plot_field

RNG = np.random.default_rng(3)


def test_a_field_that_changes_sign_is_diverging_and_centred_on_zero():
    cs = colour_scale(np.linspace(-3.0, 10.0, 101))
    assert cs.diverging and cs.cmap == "RdBu_r"
    assert cs.vmin == -cs.vmax == -10.0
    assert (cs.lo, cs.hi) == (-3.0, 10.0)
    assert not cs.clipped and cs.extend == "neither"
    assert cs.label("sxx", "MPa") == "sxx (MPa)"


@pytest.mark.parametrize("sign, cmap", [(-1.0, "Blues_r"), (1.0, "Reds")])
def test_a_field_of_one_sign_is_sequential(sign, cmap):
    cs = colour_scale(sign * np.linspace(1.0, 50.0, 101))
    assert not cs.diverging and cs.cmap == cmap
    assert (cs.vmin, cs.vmax) == (cs.lo, cs.hi)


def test_round_off_of_the_other_sign_does_not_make_it_diverging():
    v = np.append(-np.linspace(0.0, 50.0, 100), 1e-9)
    assert colour_scale(v).cmap == "Blues_r"


def test_a_field_uniform_to_round_off_is_drawn_uniform_at_its_value():
    v = -50.0 + 1e-8 * RNG.standard_normal(500)
    cs = colour_scale(v)
    assert cs.uniform and cs.value == pytest.approx(-50.0)
    assert cs.label("syy", "MPa") == "syy (uniform -50 MPa)"
    # a component that should be zero, noisy at round-off of the problem's stress
    cs = colour_scale(0.02e-6 * RNG.standard_normal(500), reference=50.0)
    assert cs.uniform and cs.value == 0.0
    assert "uniform 0 MPa" in cs.label("sxx", "MPa")
    # the same noise alone is a field (nothing says it is round-off)
    assert not colour_scale(0.02e-6 * RNG.standard_normal(500)).uniform


def test_singular_peaks_are_clipped_and_said_so():
    x = np.linspace(0.0, 1.0, 2000)
    v = -10.0 - 5.0 * x
    v[:5] = [-400.0, -250.0, -120.0, -80.0, -60.0]          # a corner
    cs = colour_scale(v)
    assert cs.clip_low and not cs.clip_high and cs.extend == "min"
    assert cs.lo == pytest.approx(np.percentile(v, 1.0))
    assert cs.hi == v.max()
    assert cs.label("syy", "MPa") == "syy (MPa), clipped to 1-99th percentile"


def test_a_smooth_concentration_is_not_clipped():
    """Kirsch's hoop stress around a hole: 3 p at the wall, decaying as a^2 / r^2."""
    g = np.linspace(-15.0, 15.0, 120)
    x, y = np.meshgrid(g, g)
    r2 = x**2 + y**2
    out = r2 > 25.0
    stt = -10.0 * (1 + 2 * 25.0 / r2[out])          # -30 at the wall, -10 far away
    cs = colour_scale(stt)
    assert not cs.clipped
    assert (cs.lo, cs.hi) == (stt.min(), stt.max())


def test_log_series():
    assert log_series([0.0, 0.0]) == (None, "all zero")
    assert log_series([-1.0, 0.0])[0] is None
    v, note = log_series([1e-2, 0.0, 1e-4])
    assert np.isnan(v[1]) and v[0] == 1e-2 and note == "1 zero value not shown"
    assert log_series([1.0, 0.5]) == (pytest.approx([1.0, 0.5]), "")


def test_convergence_with_an_all_zero_series(tmp_path):
    with np.errstate(all="raise"):
        p = plot_convergence(tmp_path / "c.png", [1e-1, 1e-3, 1e-7], [0.0, 0.0, 0.0], 1e-6,
                             "t")
    assert mpimg.imread(p).ndim == 3


def test_field_figure_with_uniform_and_singular_panels(tmp_path):
    g = np.linspace(0.0, 1.0, 21)
    x, y = np.meshgrid(g, g)
    pts = np.column_stack([x.ravel(), y.ravel()])
    import matplotlib.tri as mtri

    tri = mtri.Triangulation(pts[:, 0], pts[:, 1]).triangles
    u = np.column_stack([1e-3 * pts[:, 0], np.zeros(len(pts))])
    s = np.column_stack([1e-2 * RNG.standard_normal(len(pts)), np.full(len(pts), -5e7),
                         1e6 * (pts[:, 0] - 0.5)])
    s[0, 2] = 1e9
    p = plot_field(tmp_path / "f.png", "block", NS(mesh=NS(n_elements=0)), NS(u=None), pts,
                   tri, u, s)
    assert mpimg.imread(p).shape[0] > 100


def test_profile_with_an_exact_match_has_no_log_of_zero(tmp_path):
    from bemdem.output.figures import plot_profile

    y = np.linspace(0.0, 1.0, 5)
    with np.errstate(all="raise"):
        p = plot_profile(tmp_path / "p.png", y, -1e-3 * y, y, -1e-3 * y, "exact")
    assert mpimg.imread(p).ndim == 3
