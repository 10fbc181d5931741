"""The compaction generator (bemdem.dem.compaction): discs grown to jamming in a periodic
box and cut to the region.  Random positions in a periodic box have no preferred point or
direction, so the packing must be homogeneous and isotropic where the advancing front,
grown from a seed, is not; the radii are the draws of ``default_rng(seed)``, uniform; the
discs lie wholly inside the region and do not overlap, as every generator's."""

import numpy as np
import pytest
from scipy.stats import kstest

from bemdem.dem.compaction import CONTACT_GAP, compact_periodic, compaction_packing
from bemdem.dem.fabric import LIMITS, homogeneity
from bemdem.dem.packing import Region2D, contact_pairs, mean_coordination, random_packing
from bemdem.errors import ModelError
from bemdem.model import load_model

R_MIN, R_MAX = 0.008, 0.012
D = R_MIN + R_MAX


def overlap(pk):
    """Deepest ``r_i + r_j - |x_i - x_j|`` over the pairs within 1e-9 r_min, relative to
    r_min (negative: no pair closer than that)."""
    p = contact_pairs(pk.positions, pk.radii, 1e-9 * pk.radii.min())
    if len(p) == 0:
        return -np.inf
    d = np.hypot(*(pk.positions[p[:, 0]] - pk.positions[p[:, 1]]).T)
    return float(np.max(pk.radii[p[:, 0]] + pk.radii[p[:, 1]] - d) / pk.radii.min())


def test_the_same_seed_gives_the_same_packing_bit_for_bit():
    reg = Region2D.annulus((1.0, -2.0), 3.0, 12.0)
    a = random_packing(reg, 0.5, 1.0, seed=11, generator="compaction")
    b = random_packing(reg, 0.5, 1.0, seed=11, generator="compaction")
    c = random_packing(reg, 0.5, 1.0, seed=12, generator="compaction")
    assert a.kind == "random"
    assert np.array_equal(a.positions, b.positions) and np.array_equal(a.radii, b.radii)
    assert len(a) != len(c) or not np.array_equal(a.positions, c.positions)


def test_the_radii_are_the_draws_and_uniform():
    """The box holds the first n draws of default_rng(seed).uniform(r_min, r_max) in order;
    the discs kept in the region are uniform by Kolmogorov-Smirnov."""
    box = compact_periodic(0.5, 1.0, 40.0, 40.0, seed=4)
    draws = np.random.default_rng(4).uniform(0.5, 1.0, size=len(box.radii))
    assert np.array_equal(box.radii, draws)
    pk = random_packing(Region2D.rectangle(0, 0, 60, 60), 0.5, 1.0, seed=5,
                        generator="compaction")
    assert np.all((pk.radii >= 0.5) & (pk.radii <= 1.0))
    assert kstest((pk.radii - 0.5) / 0.5, "uniform").pvalue > 0.01
    se = 0.5 / np.sqrt(12.0 * len(pk))
    assert abs(pk.radii.mean() - 0.75) < 4 * se


@pytest.mark.parametrize("region", [
    Region2D.rectangle(-5.0, 2.0, 35.0, 22.0),
    Region2D.annulus((0.0, 0.0), 6.0, 18.0),
    Region2D(np.array([[0, 0], [30, 0], [30, 30], [15, 12], [0, 30]], float),
             (np.array([[4.0, 4.0], [10.0, 4.0], [7.0, 9.0]]),)),
], ids=["rectangle", "annulus", "concave-with-hole"])
def test_discs_lie_wholly_inside_touch_two_and_do_not_overlap(region):
    """The front's guarantee (centre at distance >= radius from the boundary), overlaps
    below 1e-9 r_min (the deepest one is scaled to nil), every disc touching at least two
    others within CONTACT_GAP r_min (the jammed contacts, rattlers seated in their cages)."""
    pk = random_packing(region, 0.5, 1.0, seed=2, generator="compaction")
    assert np.all(region.contains(pk.positions, pk.radii))
    assert overlap(pk) <= 1e-9
    deg = np.bincount(contact_pairs(pk.positions, pk.radii, CONTACT_GAP * 0.5).ravel(),
                      minlength=len(pk))
    assert deg.min() >= 2
    assert pk.packing_fraction(region) > 0.6  # a looser layer along the cut (docs)


def test_the_jammed_box_reaches_its_fraction_with_small_overlaps():
    """Jammed at a pressure of about 3e-5 (k / r_max): packing fraction 0.835-0.845 in the
    periodic box, the deepest overlap below 1e-3 r_min (the largest gap the final scaling
    opens between force-bearing contacts), a few percent rattlers."""
    box = compact_periodic(R_MIN, R_MAX, 50 * D, 50 * D, seed=3)
    assert 0.83 < box.fraction < 0.85, box.fraction
    assert box.max_overlap < 1e-3 * R_MIN
    assert box.rattlers < 0.1 * len(box.radii)
    assert box.loose <= 0.002 * len(box.radii)
    assert 1.5e-5 <= box.pressure <= 6e-5


def test_compaction_is_homogeneous_and_isotropic_where_the_front_is_not():
    """An 80-diameter square: the front's coordination falls away from its seed (radial
    trend beyond LIMITS and three standard errors), the compaction has no trend and no
    anisotropy; its packing fraction and coordination (bonds within 5% of r_min) are
    within bounds (measured 0.838-0.840 and 4.33-4.35, docs/packings.md)."""
    side = 80 * D
    reg = Region2D.rectangle(0, 0, side, side)
    front = random_packing(reg, R_MIN, R_MAX, seed=1)
    pf = contact_pairs(front.positions, front.radii, 0.05 * R_MIN)
    hf = homogeneity(front.positions, front.radii, pf)
    assert not hf["homogeneous"]
    assert abs(hf["coordination"]["radial"]) > LIMITS["z_change"]
    pk = random_packing(reg, R_MIN, R_MAX, seed=1, generator="compaction")
    pairs = contact_pairs(pk.positions, pk.radii, 0.05 * R_MIN)
    h = homogeneity(pk.positions, pk.radii, pairs)
    assert h["homogeneous"], h
    assert h["isotropic"], h
    assert h["fabric"]["anisotropy_net"] < LIMITS["anisotropy"]
    assert h["fabric"]["local_anisotropy"] < LIMITS["local_anisotropy"]
    assert 0.83 < h["packing_fraction"]["mean"] < 0.85
    assert 4.2 < h["coordination"]["mean"] < 4.5
    assert 4.0 < mean_coordination(len(pk), pairs) < 4.5


def test_compaction_box_and_cut():
    """The periodic box covers the region's bounding box and its margin; the cut keeps
    every disc of the box wholly inside the region that has two partners."""
    reg = Region2D.rectangle(0, 0, 20, 10)
    pk, box = compaction_packing(reg, 0.5, 1.0, seed=7)
    x0, y0, w, h = box.box
    assert x0 <= -4.0 and y0 <= -4.0 and x0 + w >= 24.0 and y0 + h >= 14.0
    inside = reg.contains(box.positions, box.radii)
    assert len(pk) <= np.count_nonzero(inside)
    assert len(pk) >= 0.9 * np.count_nonzero(inside)


def test_generator_errors():
    reg = Region2D.rectangle(0, 0, 10, 10)
    with pytest.raises(ModelError, match="generator = 'grow' must be one of"):
        random_packing(reg, 0.5, 1.0, generator="grow")
    with pytest.raises(ModelError, match="sides = 'after' applies to the front"):
        random_packing(reg, 0.5, 1.0, sides="after", generator="compaction")
    with pytest.raises(ModelError, match="no disc with radius in"):
        random_packing(reg, 6.0, 7.0, generator="compaction")
    with pytest.raises(ModelError, match="below target_fraction = 0.95"):
        random_packing(Region2D.rectangle(0, 0, 30, 30), 0.5, 1.0, target_fraction=0.95,
                       generator="compaction")


def _model(packing):
    return {
        "name": "g", "plane": "strain",
        "materials": {"rock": {"E": 1e9, "nu": 0.2, "density": 2600.0}},
        "subdomains": {"block": {
            "type": "dem", "material": "rock",
            "region": {"polygon": [[0, 0], [0.4, 0], [0.4, 0.4], [0, 0.4]],
                       "names": ["b", "r", "t", "l"]},
            "packing": packing,
            "bonds": {"kn": 1e9, "kt": 3e8},
        }},
        "output": {"vtk": False, "figures": False},
    }


def test_packing_generator_key():
    """``packing.generator: compaction`` builds the compaction's packing; a lattice given
    a generator is refused at the key."""
    from bemdem.model.build_dem import build_dem

    spec = {"kind": "random", "r_min": 0.008, "r_max": 0.012, "seed": 3}
    m = load_model(_model({**spec, "generator": "compaction"}))
    assert m.subdomains["block"].packing.generator == "compaction"
    setup = build_dem(m, "block")
    reg = Region2D.rectangle(0, 0, 0.4, 0.4)
    pk = random_packing(reg, 0.008, 0.012, seed=3, generator="compaction")
    assert np.array_equal(setup.packing.positions, pk.positions)
    assert setup.packing.kind == "random"
    assert load_model(_model(spec)).subdomains["block"].packing.generator == "front"
    with pytest.raises(ModelError, match="generator"):
        load_model(_model({"kind": "hexagonal", "radius": 0.01, "generator": "compaction"}))
