"""kn: auto on a random packing: the calibrated springs give the target E and nu on an
independent sample twice as wide (the calibration's own sample is 80 mean diameters)."""

import numpy as np
import pytest

from bemdem.dem.bonds import Bonds
from bemdem.dem.calibrate import (
    CORE_DIAMETERS,
    SAMPLE_DIAMETERS,
    _from_lame,
    calibrate,
    lattice_calibration,
    network_lame,
)
from bemdem.dem.packing import Region2D, random_packing
from bemdem.errors import ModelError

R_MIN, R_MAX = 0.008, 0.012


def test_calibrated_springs_give_e_and_nu_on_a_sample_twice_as_wide():
    E, nu = 2e10, 0.25
    c = calibrate("random", E, nu, 1.0, "strain", r_min=R_MIN, r_max=R_MAX, seed=1)
    # the reported figures are a check on a fresh sample, not the fit
    assert c.checked.startswith("a fresh sample")
    assert c.achieved[0] == pytest.approx(E, rel=0.02)
    assert c.achieved[1] == pytest.approx(nu, rel=0.02)
    side = 2 * SAMPLE_DIAMETERS * (R_MIN + R_MAX)
    pk = random_packing(Region2D.rectangle(0, 0, side, side), R_MIN, R_MAX, seed=5)
    b = Bonds.from_packing(pk.positions, pk.radii, 1.0, 1.0, 0.05 * R_MIN, 1.0)
    lam, mu = network_lame(pk.positions, pk.radii, np.column_stack([b.i, b.j]), 1.0, c.kn,
                           c.kt, core=(side / 2, side / 2, CORE_DIAMETERS * (R_MIN + R_MAX)))
    E2, nu2 = _from_lame(lam, mu, "strain")
    assert E2 == pytest.approx(E, rel=0.03)
    assert nu2 == pytest.approx(nu, rel=0.03)


def test_the_lattice_refusal_says_what_to_use_and_a_small_kt_is_noted():
    with pytest.raises(ModelError, match="use a random packing.*or plane stress"):
        lattice_calibration("hexagonal", 1e10, 0.26, 1.0, "strain")
    with pytest.raises(ModelError, match="use a random packing") as err:
        lattice_calibration("hexagonal", 1e10, 0.34, 1.0, "stress")
    assert "or plane stress" not in str(err.value)
    # nu = 0.24 in plane strain: kt / kn = 0.04
    c = lattice_calibration("hexagonal", 1e10, 0.24, 1.0, "strain")
    assert c.kt / c.kn < 0.05
    assert len(c.notes) == 1 and "kt / kn = 0.04" in c.notes[0]
    assert lattice_calibration("hexagonal", 1e10, 0.2, 1.0, "strain").notes == ()
