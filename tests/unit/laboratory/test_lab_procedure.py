"""The virtual laboratory on small specimens: elastic constants of a lattice, a brittle
peak, the Brazilian formula on a recorded force, platen agreement, reproducibility, bad
input, nothing written without ``out``."""

import numpy as np
import pytest

from bemdem.errors import ModelError
from bemdem.laboratory import COLUMNS, run_lab
from bemdem.laboratory.analysis import brazilian_strength

R = 0.001


def rock(kind="hexagonal", nu=0.2, tensile=None, shear=None, sub="dem"):
    packing = ({"kind": "random", "r_min": 0.8 * R, "r_max": 1.2 * R, "seed": 3}
               if kind == "random" else {"kind": kind, "radius": R})
    part = {"region": {"polygon": [[0, 0], [1, 0], [1, 1], [0, 1]]}, "packing": packing,
            "bonds": {"kn": "auto", "kt": "auto", "tensile_strength": tensile,
                      "shear_strength": shear}}
    if sub == "dem":
        subdomain = {"type": "dem", "material": "rock", **part}
    else:
        subdomain = {"type": "bem", "material": "rock",
                     "boundary": {"polygon": [[0, 0], [1, 0], [1, 1], [0, 1]]}}
    return {"name": "labrock", "plane": "strain",
            "materials": {"rock": {"E": 5.0e10, "nu": nu, "density": 2700.0}},
            "subdomains": {"s": subdomain}}


@pytest.fixture(scope="module")
def brittle():
    return run_lab("ucs", rock("random", tensile=2e7, shear=6e7), "s", width=10, threads=1)


def test_hexagonal_lattice_reproduces_the_calibrated_constants():
    res = run_lab("ucs", rock(), "s", width=16, threads=1)
    s = res.summary
    assert s["status"] == "no_peak" and s["bonds_broken"]["at_end"]["tension"] == 0
    inner = s["elastic_fit_interior"]       # mid-height gauge, Love-Weber stress
    assert inner["E"] == pytest.approx(5e10, rel=0.02)
    assert inner["nu"] == pytest.approx(0.2, rel=0.03)
    # the platens' nominal stress over the full width: the zigzag free sides carry
    # less (the width acts about one diameter narrower)
    assert s["nu"] == pytest.approx(0.2, rel=0.03)
    assert s["E"] == pytest.approx(5e10 * (1 - 1 / 16), rel=0.02)
    assert s["loading_rate"]["relative_difference_at_peak"] < 0.01


def test_square_lattice_nominal_modulus():
    res = run_lab("ucs", rock("square", nu=0.0), "s", width=8, threads=1)
    assert res.E == pytest.approx(5e10, rel=0.01)
    assert abs(res.nu) < 1e-3


def test_brittle_specimen_has_a_positive_peak_and_broken_bonds(brittle):
    s = brittle.summary
    assert brittle.status == "ok" and s["peak_found"] and s["stopped_by"] == "post_peak"
    assert s["peak_stress"] > 0
    c = brittle.curve
    assert list(c.columns) == list(COLUMNS)
    k = int(np.argmax(-c["axial_stress"].to_numpy()))
    assert s["peak_stress"] == pytest.approx(-c["axial_stress"].iloc[k])
    assert -c["axial_stress"].iloc[-1] < 0.7 * s["peak_stress"]
    end = s["bonds_broken"]["at_end"]
    assert end["tension"] + end["shear"] > 0
    ci = s["crack_initiation"]
    assert ci["stress"] is not None and 0 < ci["ratio"] <= 1
    assert s["loading_rate"]["ok"] and s["loading_rate"]["relative_difference_at_peak"] < 0.05
    assert 0 < s["E"] < 6e10 and s["specimen"]["discs"] == s["specimen"]["discs"]
    assert 0.5 < s["specimen"]["packing_fraction"] < 0.95


def test_same_seed_same_curve_other_seed_another(brittle):
    again = run_lab("ucs", rock("random", tensile=2e7, shear=6e7), "s", width=10, threads=1)
    np.testing.assert_array_equal(again.curve.to_numpy(), brittle.curve.to_numpy())
    other = run_lab("ucs", rock("random", tensile=2e7, shear=6e7), "s", width=10, seed=7,
                    threads=1)
    assert other.summary["peak_stress"] != brittle.summary["peak_stress"]


def test_brazilian_strength_from_the_recorded_force():
    res = run_lab("brazilian", rock("random", tensile=2e7, shear=6e7), "s", width=12,
                  threads=1)
    s = res.summary
    c = res.curve
    p = -0.5 * (c["force_top"] + c["force_bottom"]).to_numpy()   # compressive P, N
    k = int(np.argmax(p))
    D, t = s["specimen"]["width"], s["specimen"]["thickness"]
    assert s["peak_stress"] == pytest.approx(2 * p[k] / (np.pi * D * t))
    assert s["peak_stress"] == pytest.approx(float(brazilian_strength(p[k], D, t)))
    assert s["E"] is None and s["specimen"]["shape"] == "disc"
    assert s["loading_rate"]["relative_difference_at_peak"] < 0.05


def test_tension_pulls_and_biaxial_is_confined():
    ten = run_lab("tension", rock("hexagonal", tensile=2e7, shear=6e7), "s", width=8,
                  threads=1)
    assert ten.summary["peak_stress"] > 0 and ten.curve["axial_stress"].max() > 0
    assert ten.curve["axial_strain"].iloc[-1] > 0
    bi = run_lab("biaxial", rock("hexagonal", tensile=2e7, shear=6e7), "s", width=8,
                 confinement=5e6, threads=1)
    assert bi.summary["confinement"] == 5e6
    # the axial stress starts from the confinement
    assert bi.curve["axial_stress"].iloc[0] == pytest.approx(-5e6, rel=0.1)
    assert bi.summary["peak_stress"] > 5e6


def test_too_fast_a_loading_is_flagged():
    res = run_lab("ucs", rock("random", tensile=2e7, shear=6e7), "s", width=10,
                  velocity=2.0, threads=1)         # 100 times the quasi-static speed
    assert res.status == "unbalanced"
    assert not res.summary["loading_rate"]["ok"]
    assert "slow it down" in res.message


@pytest.mark.parametrize("kwargs,option", [
    ({"test": "shear"}, "TEST"),
    ({"subdomain": "nope"}, "--subdomain"),
    ({"model": rock(sub="bem")}, "--subdomain"),
    ({"confinement": 1e6}, "--confinement"),
    ({"width": -3.0}, "--width"),
    ({"width": 0.0}, "--width"),
])
def test_bad_input_names_the_option(kwargs, option):
    args = {"test": "ucs", "model": rock(), "subdomain": "s"}
    args.update(kwargs)
    test, model, sub = args.pop("test"), args.pop("model"), args.pop("subdomain")
    with pytest.raises(ModelError) as exc:
        run_lab(test, model, sub, **args)
    assert str(exc.value).startswith(option)


def test_nothing_written_without_out(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    res = run_lab("ucs", rock("square", nu=0.0), "s", width=4, strain_limit=1e-4, threads=1)
    assert res.files == [] and list(tmp_path.iterdir()) == []
    assert len(res.curve) > 10
