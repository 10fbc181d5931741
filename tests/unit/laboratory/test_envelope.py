"""The strength envelope: its fits against their closed forms, and biaxial tests of a
tiny specimen whose peaks grow with the confinement."""

import json
import math

import numpy as np
import pytest

from bemdem.errors import ModelError
from bemdem.laboratory import fit_hoek_brown, fit_mohr_coulomb, strength_envelope

R = 0.001


def test_mohr_coulomb_fit_recovers_phi_and_c():
    phi, c = math.radians(35.0), 12e6
    k = (1 + math.sin(phi)) / (1 - math.sin(phi))
    sc = 2 * c * math.cos(phi) / (1 - math.sin(phi))
    s3 = np.array([0.0, 5e6, 1e7, 2e7])
    fit = fit_mohr_coulomb(s3, sc + k * s3)
    assert fit["friction_angle"] == pytest.approx(35.0, rel=1e-9)
    assert fit["cohesion"] == pytest.approx(c, rel=1e-9)
    with pytest.raises(ModelError, match="do not grow"):
        fit_mohr_coulomb(s3, np.full(4, sc))


def test_hoek_brown_fit_recovers_m_i_and_sigma_ci():
    sci, mi = 2.0e8, 28.0
    s3 = np.array([0.0, 1e7, 2e7, 4e7])
    s1 = s3 + sci * np.sqrt(mi * s3 / sci + 1)
    fit = fit_hoek_brown(s3, s1)
    assert fit["m_i"] == pytest.approx(mi, rel=1e-9)
    assert fit["sigma_ci"] == pytest.approx(sci, rel=1e-9)


def test_biaxial_peaks_grow_with_the_confinement(tmp_path):
    model = {"name": "env", "plane": "strain",
             "materials": {"rock": {"E": 5.0e10, "nu": 0.2, "density": 2700.0}},
             "subdomains": {"s": {
                 "type": "dem", "material": "rock",
                 "region": {"polygon": [[0, 0], [1, 0], [1, 1], [0, 1]]},
                 "packing": {"kind": "random", "r_min": 0.8 * R, "r_max": 1.2 * R,
                             "seed": 1},
                 "bonds": {"law": "mohr_coulomb", "friction_angle": 30, "kn": "auto",
                           "kt": "auto", "tensile_strength": 1e7, "shear_strength": 3e7}}}}
    env = strength_envelope(model, "s", confinements=(4e6, 8e6), width=8, threads=1,
                            out=tmp_path)
    assert env.sigma_3[0] == 0 and sorted(env.sigma_3[1:]) == [4e6, 8e6]
    assert env.sigma_1[0] < env.sigma_1[1] < env.sigma_1[2]
    assert 10 < env.friction_angle < 70 and env.cohesion > 0 and env.m_i > 0
    saved = json.loads((tmp_path / "envelope.json").read_text())
    assert saved["friction_angle"] == env.friction_angle
    assert (tmp_path / "envelope.png").stat().st_size > 1000
