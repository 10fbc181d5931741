"""``auto`` bond laws and strengths: refused without targets, refused by the builder,
calibrated once by the laboratory and read from the cache after, the law chosen simplest
first; and a real calibration of a tiny specimen used by ``check`` and the lab."""

from __future__ import annotations

import json

import pytest

from bemdem import load_model
from bemdem.errors import ModelError
from bemdem.laboratory import auto as auto_module
from bemdem.laboratory import calibrate as cal_module
from bemdem.laboratory import resolve_strengths, run_lab
from bemdem.model.build_dem import build_dem
from bemdem.runner.build import check_model

R = 0.001


def rock(bonds=None, strength=None, E=5.0e10):
    material = {"E": E, "nu": 0.2, "density": 2700.0}
    if strength is not None:
        material["strength"] = strength
    b = {"kn": "auto", "kt": "auto", "tensile_strength": "auto", "shear_strength": "auto"}
    b.update(bonds or {})
    return {"name": "autorock", "plane": "strain", "materials": {"rock": material},
            "subdomains": {"s": {
                "type": "dem", "material": "rock",
                "region": {"polygon": [[0, 0], [0.03, 0], [0.03, 0.03], [0, 0.03]],
                           "names": ["base", "right", "top", "left"]},
                "conditions": [{"on": "base", "displacement": [0.0, 0.0]}],
                "packing": {"kind": "random", "r_min": 0.8 * R, "r_max": 1.2 * R,
                            "seed": 1},
                "bonds": b}}}


STRENGTH = {"ucs": 8.0e7, "tensile": 1.0e7, "seeds": 1, "width": 8}


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("BEMDEM_CACHE", str(tmp_path))
    return tmp_path / "strengths"


@pytest.mark.parametrize("key", ["law", "tensile_strength", "shear_strength"])
def test_auto_without_a_strength_block_names_the_missing_key(key):
    bonds = {"tensile_strength": 1e7, "shear_strength": 1e7, key: "auto"}
    with pytest.raises(ModelError, match=r"materials\.rock\.strength.*missing.*" + key):
        load_model(rock(bonds))


def test_the_builder_refuses_bonds_not_yet_calibrated():
    with pytest.raises(ModelError, match="auto is calibrated by the laboratory"):
        build_dem(load_model(rock(strength=STRENGTH)), "s")


class _Fake:
    """Stands for the laboratory: records the calls, returns a converged calibration."""

    def __init__(self):
        self.calls = []

    def __call__(self, model, name, **kw):
        self.calls.append((model, name, kw))
        law = "contact"
        return cal_module.StrengthCalibration(
            subdomain=name, material="rock", law=law, range=1.0,
            target={"ucs": 8e7, "tensile": 1e7, "ratio": 8.0, "friction_angle": None},
            achieved={"ucs": {"mean": 8.1e7, "error": 0.0125},
                      "tensile": {"mean": 0.99e7, "error": -0.01}, "ratio": 8.2,
                      "E": None, "nu": None},
            tensile_strength=2.5e7, shear_strength=7.5e7, ratio=3.0, converged=True,
            evaluations=2, lab_runs=4, seconds=1.0, reachable=(8.0, 8.2), tolerance=0.05,
            seeds=(1,), width=8.0,
            bonds={"law": law, "range": 1.0, "tensile_strength": 2.5e7,
                   "shear_strength": 7.5e7})


def test_resolve_calibrates_once_then_reads_the_cache(cache, monkeypatch):
    fake = _Fake()
    monkeypatch.setattr(auto_module, "calibrate_strengths", fake)
    first = resolve_strengths(rock(strength=STRENGTH))
    assert len(fake.calls) == 1 and first.cached == {"s": False}
    assert fake.calls[0][2]["seeds"] == (1,) and fake.calls[0][2]["width"] == 8
    b = first.model.subdomains["s"].bonds
    assert (b.law, b.tensile_strength, b.shear_strength) == ("contact", 2.5e7, 7.5e7)
    assert len(list(cache.glob("*.json"))) == 1
    again = resolve_strengths(rock(strength=STRENGTH))
    assert len(fake.calls) == 1 and again.cached == {"s": True}
    assert again.model.subdomains["s"].bonds.tensile_strength == 2.5e7
    assert "cached" in again.notes[0] and "UCS 8.1e+07 Pa (+1.2%)" in again.notes[0]
    # the packing seed is not in the key (the calibration averages its own seeds) ...
    other_seed = rock(strength=STRENGTH)
    other_seed["subdomains"]["s"]["packing"]["seed"] = 9
    resolve_strengths(other_seed)
    assert len(fake.calls) == 1
    # ... but the material is
    resolve_strengths(rock(strength=STRENGTH, E=6.0e10))
    assert len(fake.calls) == 2 and len(list(cache.glob("*.json"))) == 2


def test_an_unconverged_calibration_stops_with_its_best(cache, monkeypatch):
    fake = _Fake()
    monkeypatch.setattr(auto_module, "calibrate_strengths", fake)
    resolve_strengths(rock(strength=STRENGTH))
    path = next(cache.glob("*.json"))
    saved = json.loads(path.read_text())
    saved["converged"] = False
    path.write_text(json.dumps(saved))
    with pytest.raises(ModelError, match=r"subdomains\.s\.bonds: .*did not reach"):
        resolve_strengths(rock(strength=STRENGTH))


def test_law_auto_tries_the_simplest_law_that_can_reach_the_ratio(monkeypatch):
    """UCS/BTS = 20 at range 1.2: the contact and Mohr-Coulomb laws' measured reach is
    below 16, so the flat joint is tried first; at UCS/BTS = 6 the contact law."""
    tried = []
    real = cal_module.calibrate_strengths

    def spy(model, name, **kw):
        spec = model.subdomains[name].bonds
        if spec.law == "auto":
            return real(model, name, **kw)
        tried.append((spec.law, spec.friction_angle))
        raise ModelError("x")  # stop there

    monkeypatch.setattr(cal_module, "calibrate_strengths", spy)
    for ratio, first in ((20.0, ("flat_joint", 45.0)), (6.0, ("contact", 0.0))):
        tried.clear()
        m = rock({"law": "auto", "range": 1.2},
                 {"ucs": ratio * 1e7, "tensile": 1e7, "seeds": 1, "width": 8})
        with pytest.raises(ModelError):
            real(m, "s")
        assert tried == [first]


def test_a_real_calibration_serves_check_and_the_lab(cache):
    """A tiny specimen: the target is what the lab measures at sigma_t = 10 MPa,
    c = 3 sigma_t (the calibration's starting ratio), so the search needs only the
    scaling; ``check`` calibrates and caches, the lab then reads the cache."""
    fixed = rock({"tensile_strength": 1e7, "shear_strength": 3e7})
    ucs, bts = (run_lab(t, fixed, "s", width=8, threads=1).peak_stress
                for t in ("ucs", "brazilian"))
    m = load_model(rock(strength={"ucs": ucs, "tensile": bts, "seeds": 1, "width": 8}))
    notes = check_model(m)
    assert any("bonds calibrated" in n and "in " in n for n in notes), notes
    saved = json.loads(next(cache.glob("*.json")).read_text())
    assert saved["converged"] and saved["tensile_strength"] == pytest.approx(1e7, rel=0.06)
    res = run_lab("ucs", m, "s", width=8, threads=1)
    assert res.peak_stress == pytest.approx(ucs, rel=0.05)
    assert len(list(cache.glob("*.json"))) == 1
