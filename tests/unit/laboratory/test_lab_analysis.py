"""The virtual laboratory's formulas: Brazilian strength, plane-strain conversion, the
elastic fit, crack initiation, platen agreement."""

import numpy as np
import pytest

from bemdem.laboratory import analysis as A


def test_brazilian_strength_is_2p_over_pi_d_t():
    assert A.brazilian_strength(1.0e5, 0.05, 0.02) == pytest.approx(2e5 / (np.pi * 0.05 * 0.02))
    np.testing.assert_allclose(A.brazilian_strength([0.0, np.pi], 2.0, 1.0), [0.0, 1.0])


@pytest.mark.parametrize("E,nu", [(5e10, 0.2), (1e9, 0.0), (3e10, 0.35)])
def test_in_plane_moduli_convert_back_to_the_material(E, nu):
    E2, nu2 = E / (1 - nu**2), nu / (1 - nu)  # plane strain
    assert A.in_plane_to_material(E2, nu2, "strain") == pytest.approx((E, nu))
    assert A.in_plane_to_material(E2, nu2, "stress") == pytest.approx((E2, nu2))


def test_elastic_fit_reads_a_linear_branch_before_the_peak():
    eps = np.linspace(0, 3e-3, 301)
    E2, nu2 = 4e10, 0.3
    stress = np.where(eps < 2e-3, E2 * eps, E2 * 2e-3 - 5e10 * (eps - 2e-3))
    peak = A.peak_index(stress)
    fit = A.elastic_fit(stress, eps, -nu2 * eps, peak, "strain")
    assert fit["E_plane"] == pytest.approx(E2)
    assert fit["nu_plane"] == pytest.approx(nu2)
    assert fit["nu"] == pytest.approx(nu2 / (1 + nu2))
    assert fit["E"] == pytest.approx(E2 * (1 - fit["nu"] ** 2))
    lo, hi = fit["stress_range"]
    assert lo >= 0.1 * stress[peak] and hi <= 0.5 * stress[peak]


def test_elastic_fit_with_too_few_records_gives_none():
    fit = A.elastic_fit(np.array([0.0, 1.0]), np.array([0.0, 1.0]), None, 1, "strain")
    assert fit["E"] is None and fit["nu"] is None


def test_crack_initiation_is_the_first_record_past_one_percent_of_the_peak_count():
    load = np.linspace(0, 100, 101)
    broken = np.zeros(101, int)
    broken[30:] = 1
    broken[60:] = 3
    broken[90:] = 400          # 1% of 400: 4 bonds, first reached at 90
    ci = A.crack_initiation(load, broken, 100)
    assert ci["bonds"] == 4 and ci["stress"] == pytest.approx(90.0)
    ci = A.crack_initiation(load, broken, 70)   # 3 at the peak: the first bond
    assert ci["bonds"] == 1 and ci["stress"] == pytest.approx(30.0)
    assert A.crack_initiation(load, np.zeros(101, int), 100)["stress"] is None


def test_relative_difference():
    assert A.relative_difference(-1.0, -1.02) == pytest.approx(0.02 / 1.01)
    assert A.relative_difference(0.0, 0.0) == 0.0


def test_the_elastic_window_ends_at_the_crack_initiation():
    """Linear (E', nu') up to 30% of the peak where bonds start to break, softer and
    dilating above: the window stops at the crack initiation and reads E', nu' exactly;
    the fixed 10-50% window reads a softer, more dilatant rock."""
    E2, nu2, peak_load = 4e10, 0.25, 1e8
    load = np.linspace(0, peak_load, 501)
    knee = 0.3 * peak_load
    eps = np.where(load <= knee, load / E2, knee / E2 + 2 * (load - knee) / E2)
    lat = -nu2 * np.minimum(load, knee) / E2 - 1.5 * np.maximum(load - knee, 0) / E2
    broken = np.where(load < knee, 0, 10 + (load - knee) / peak_load * 1000).astype(int)
    peak = len(load) - 1
    ci = A.crack_initiation(load, broken, peak)
    window = A.elastic_window(load, ci["index"], peak)
    assert window[0] == 0.1 and window[1] == pytest.approx(0.3, abs=0.01)
    fit = A.elastic_fit(load, eps, lat, peak, "stress", window)
    assert fit["E_plane"] == pytest.approx(E2, rel=1e-9)
    assert fit["nu_plane"] == pytest.approx(nu2, rel=1e-9)
    wide = A.elastic_fit(load, eps, lat, peak, "stress")
    assert wide["E_plane"] < 0.8 * E2 and wide["nu_plane"] > 1.5 * nu2
    # no crack before the peak: the whole window; a very early one: not below 20%
    assert A.elastic_window(load, None, peak) == A.ELASTIC_WINDOW
    assert A.elastic_window(load, 10, peak)[1] == A.SHORTEST_WINDOW
