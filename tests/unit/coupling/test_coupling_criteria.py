"""Tests of the convergence (eq. 24) and divergence criteria of the coupling loop."""

from __future__ import annotations

import numpy as np
import pytest

from bemdem.coupling import DivergenceMonitor, force_mismatch, relative_change
from bemdem.errors import ModelError, SolverError


def test_relative_change_is_eq_24():
    new, old = np.array([3.0, 4.0]), np.array([3.0, 3.0])
    assert relative_change(new, old) == pytest.approx(1.0 / 5.0)
    assert relative_change(new, new) == 0.0
    assert relative_change(np.ones(3), np.zeros(3)) == pytest.approx(1.0)


def test_relative_change_zero_new():
    zero = np.zeros(2)
    assert relative_change(zero, zero) == 0.0
    assert relative_change(zero, np.array([1e-3, 0.0])) == np.inf
    assert relative_change(zero, np.array([1e-3, 0.0]), scale=1.0) == pytest.approx(1e-3)
    # the scale only matters when |new| is smaller than it
    assert relative_change(np.array([2.0]), np.array([1.0]), scale=1e-9) == pytest.approx(0.5)


def test_relative_change_rejects_bad_input():
    with pytest.raises(ModelError, match="shape"):
        relative_change(np.zeros(2), np.zeros(3))
    with pytest.raises(ModelError, match="scale"):
        relative_change(np.zeros(2), np.zeros(2), scale=-1.0)


def test_force_mismatch():
    f = np.array([[1.0, 2.0], [-3.0, 0.5]])
    assert force_mismatch(f, -f) == 0.0
    assert force_mismatch(f, -0.9 * f) == pytest.approx(0.1)
    assert force_mismatch(np.zeros(2), np.zeros(2)) == 0.0


def test_divergence_by_growth_names_iteration():
    monitor = DivergenceMonitor(factor=1e4)
    for k, r in enumerate([1.0, 0.1, 1.0, 100.0], start=1):
        monitor.check(k, r)
    with pytest.raises(SolverError, match=r"iteration 5.*1e\+04|iteration 5"):
        monitor.check(5, 1001.0 * 1.0)  # > 1e4 x smallest (0.1)


def test_divergence_non_finite():
    monitor = DivergenceMonitor()
    with pytest.raises(SolverError, match="iteration 3"):
        monitor.check(3, float("nan"))
    with pytest.raises(SolverError, match="non-finite"):
        DivergenceMonitor().check(1, 1.0, np.array([0.0, np.inf]))


def test_divergence_floor_ignores_roundoff_noise():
    monitor = DivergenceMonitor(factor=1e4)
    monitor.check(1, 1.0, scale=1.0)
    monitor.check(2, 1e-17, scale=1.0)  # exact to roundoff
    monitor.check(3, 1e-9, scale=1.0)  # noise, not divergence
    with pytest.raises(SolverError):
        monitor.check(4, 1e-7, scale=1.0)


def test_divergence_monitor_rejects_bad_factor():
    with pytest.raises(ModelError, match="factor"):
        DivergenceMonitor(factor=1.0)
