"""The bonds' strength calibration on tiny specimens: both strengths scale with a common
factor of both bond strengths, a reachable target is recovered from elsewhere, an
unreachable UCS/BTS ratio is refused with the reachable range, a missing strength block
is named, the strength block's validation."""

import json

import pytest

from bemdem import load_model
from bemdem.errors import ModelError
from bemdem.laboratory import calibrate_strengths, run_lab

R = 0.001
WIDTH = 10


def rock(tensile=1.0e7, shear=1.0e7, strength=None):
    material = {"E": 5.0e10, "nu": 0.2, "density": 2700.0}
    if strength is not None:
        material["strength"] = strength
    return {"name": "calrock", "plane": "strain", "materials": {"rock": material},
            "subdomains": {"s": {
                "type": "dem", "material": "rock",
                "region": {"polygon": [[0, 0], [1, 0], [1, 1], [0, 1]]},
                "packing": {"kind": "random", "r_min": 0.8 * R, "r_max": 1.2 * R,
                            "seed": 1},
                "bonds": {"kn": "auto", "kt": "auto", "tensile_strength": tensile,
                          "shear_strength": shear}}}}


def strengths(model):
    return tuple(run_lab(t, model, "s", width=WIDTH, threads=1).peak_stress
                 for t in ("ucs", "brazilian"))


@pytest.fixture(scope="module")
def known():
    """UCS and BTS of sigma_t = c = 10 MPa (UCS/BTS about 4.2; 3.3 at c = sigma_t / 4)."""
    return strengths(rock())


def test_both_strengths_scale_with_both_bond_strengths(known):
    ucs2, bts2 = strengths(rock(2.0e7, 2.0e7))
    assert ucs2 / known[0] == pytest.approx(2.0, rel=0.04)
    assert bts2 / known[1] == pytest.approx(2.0, rel=0.04)


def test_calibration_recovers_a_reachable_target(known, tmp_path):
    ucs, bts = known
    # start elsewhere: half the tensile strength, a quarter of the ratio c / sigma_t
    res = calibrate_strengths(rock(5.0e6, 1.25e6, {"ucs": ucs, "tensile": bts}), "s",
                              width=WIDTH, tolerance=0.1, max_evaluations=6,
                              out=tmp_path, threads=1)
    assert res.converged, res.history
    assert res.achieved["ucs"]["mean"] == pytest.approx(ucs, rel=0.1)
    assert res.achieved["tensile"]["mean"] == pytest.approx(bts, rel=0.1)
    assert 2 <= res.evaluations <= 6 and res.lab_runs >= 2 * res.evaluations
    assert res.ratio > 0.25                  # the ratio moved toward the target's
    assert res.bonds["tensile_strength"] == pytest.approx(res.tensile_strength, rel=1e-3)
    saved = json.loads((tmp_path / "calibration.json").read_text())
    assert saved["target"]["ucs"] == ucs and saved["bonds"] == res.bonds


def test_an_unreachable_ratio_is_refused_with_the_reachable_range():
    # UCS/BTS = 40: the contact law at range 1 saturates near 9
    with pytest.raises(ModelError) as err:
        calibrate_strengths(rock(), "s", ucs=4.0e8, tensile=1.0e7, width=8,
                            ratio_bounds=(1.0, 10.0), max_evaluations=4, threads=1)
    msg = str(err.value)
    assert "materials.rock.strength" in msg and "UCS/BTS from" in msg
    assert "bonds.law: flat_joint" in msg and "bonds.range" in msg
    low, high = err.value.reachable
    assert 1 < low <= high < 40 and f"to {high:.3g} over c/sigma_t in [1, 10]" in msg
    assert len(err.value.history) <= 4


def test_a_missing_strength_block_names_the_key():
    with pytest.raises(ModelError, match=r"materials\.rock\.strength"):
        calibrate_strengths(rock(), "s")


def test_the_strength_block_is_validated():
    m = load_model(rock(strength={"ucs": 1.0e8, "tensile": 8.0e6, "friction_angle": 40}))
    assert m.materials["rock"].strength.tensile == 8.0e6
    for bad, key in (({"ucs": -1.0, "tensile": 1.0}, "strength.ucs"),
                     ({"ucs": 1.0e8, "tensile": 0.0}, "strength.tensile"),
                     ({"ucs": 1.0e6, "tensile": 2.0e6}, "strength.tensile"),
                     ({"ucs": 1.0e8}, "strength.tensile")):
        with pytest.raises(ModelError, match=rf"materials\.rock\.{key}"):
            load_model(rock(strength=bad))


def test_lab_tests_of_an_evaluation_run_on_dask_workers_with_the_same_results(known):
    """Two seeds: the four tests of an evaluation on two worker processes give the very
    numbers the tests run one after the other give."""
    ucs, bts = known
    m = rock(strength={"ucs": ucs, "tensile": bts})
    kw = dict(seeds=(1, 2), width=WIDTH, tolerance=0.5, max_evaluations=2, threads=1)
    here = calibrate_strengths(m, "s", workers=1, **kw)
    there = calibrate_strengths(m, "s", workers=2, **kw)
    assert here.evaluations == there.evaluations == 1
    assert there.history == here.history
    # the evaluation's four tests and the size check's two
    assert there.lab_runs == here.lab_runs == 6
    assert there.size_check == here.size_check


def test_size_check_tests_the_strengths_found_on_a_specimen_twice_as_wide(known):
    """Once converged, the strengths found are tested at twice the width on the first
    seed: its UCS and BTS are those of the wider specimen's own lab runs, the changes are
    relative to the calibration width's values for that seed, and the verdict is the 3%
    limit's; the note says it."""
    ucs, bts = known
    m = rock(strength={"ucs": ucs, "tensile": bts})
    res = calibrate_strengths(m, "s", seeds=(1,), width=WIDTH, tolerance=0.5,
                              max_evaluations=2, threads=1)
    sc = res.size_check
    assert res.converged and sc["width"] == 2 * WIDTH and sc["seed"] == 1
    strong = load_model(m, {"subdomains.s.bonds.tensile_strength": res.tensile_strength,
                            "subdomains.s.bonds.shear_strength": res.shear_strength})
    wide = [run_lab(t, strong, "s", width=2 * WIDTH, seed=1, threads=1).peak_stress
            for t in ("ucs", "brazilian")]
    assert sc["ucs"] == pytest.approx(wide[0], rel=1e-12)
    assert sc["tensile"] == pytest.approx(wide[1], rel=1e-12)
    assert sc["ucs_change"] == pytest.approx(wide[0] / res.achieved["ucs"]["values"][0] - 1)
    assert sc["representative"] == (max(abs(sc["ucs_change"]),
                                        abs(sc["tensile_change"])) <= 0.03)
    assert any(n.startswith("size check, seed 1") for n in res.notes)
    off = calibrate_strengths(m, "s", seeds=(1,), width=WIDTH, tolerance=0.5,
                              max_evaluations=2, threads=1, size_check=False)
    assert off.size_check is None and off.lab_runs == res.lab_runs - 2
