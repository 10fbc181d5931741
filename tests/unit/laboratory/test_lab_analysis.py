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
