"""The tunnel example: staged excavation in an infinite BEM rock mass, against Kirsch.

The acceptance figures (issue 6) are asserted on the built-in example at full size; the
checks of the mechanism (interface radius, resume, condensed mode, cracking) on a coarser
version, whose discretisation error is larger (first order in the disc radius over the
tunnel radius, see docs/architecture.md) but whose comparisons are the same.
"""

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from bemdem.cli import app

COARSE = [
    "subdomains.near.dem.packing.radius=0.1",
    "output.vtk=false",
    "output.figures=false",
]
BRITTLE = [
    "subdomains.near.dem.bonds.tensile_strength=2.0e6",
    "subdomains.near.dem.bonds.shear_strength=6.0e6",
]


def _run(tmp_path, extra=(), name="out", resume=None):
    out = tmp_path / name
    # resuming without a model (and no --set) takes the model saved in the folder
    args = ["run", "--quiet"] if resume is not None and not extra else ["run", "tunnel",
                                                                         "--quiet"]
    args += ["--resume", str(resume)] if resume is not None else ["--out", str(out)]
    for item in extra:
        args += ["--set", item]
    r = CliRunner().invoke(app, args)
    target = resume if resume is not None else out
    summary = json.loads((target / "summary.json").read_text())
    return r, summary, target


def _grc(s, point="crown"):
    return np.array([[g["support"], g[point]] for g in s["excavation"]["grc"]])


@pytest.fixture(scope="module")
def full(tmp_path_factory):
    return _run(tmp_path_factory.mktemp("tunnel"), ["output.vtk=false"])


def _meets_kirsch(s, aim=0.02):
    """Issue 6's acceptance: 5% everywhere (wall, r = 1.5 a, near the wall), the final
    wall displacement within 2% of the elastic ground reaction's end point; and the aim,
    ``aim`` everywhere (measured at a / 50: 1.6 to 1.9% (K0 = 0.5), 2.1% (K0 = 1))."""
    v = s["validation"]
    assert v["wall"]["u_r_max_rel_error"] < min(0.05, aim)
    for ring in ("r=1.5a", "near_wall"):
        assert v[ring]["u_r_max_rel_error"] < min(0.05, aim)
        assert v[ring]["sigma_tt_max_rel_error"] < 0.05
        assert v[ring]["sigma_tt_max_rel_error"] < aim + 0.005
    for p in ("crown", "invert", "springline_left", "springline_right"):
        assert abs(v["wall"][p]["error_of_max"]) < 0.02
    assert v["wall"]["u_r_mean_rel_error"] < 0.02


def test_full_example_meets_kirsch(full):
    r, s, out = full
    assert r.exit_code == 0, r.output
    assert s["converged"] is True
    _meets_kirsch(s)
    for f in ("ground_reaction.csv", "damage_extent.csv", "probes.csv", "probes_stage0.csv",
              "probes_stage4.csv", "state/state.npz"):
        assert (out / f).is_file(), f


@pytest.mark.slow  # a study: the K0 = 1 case at full size (the coarse one guards it)
def test_full_example_hydrostatic_meets_kirsch(tmp_path):
    r, s, _ = _run(tmp_path, ["output.vtk=false", "output.figures=false",
                              "insitu_stress.sxx=-1.0e7"])
    assert r.exit_code == 0, r.output
    _meets_kirsch(s)
    w = s["validation"]["wall"]
    # K0 = 1: one ground reaction curve for the whole wall, within 2% at every named point
    for p in ("crown", "invert", "springline_left", "springline_right"):
        assert abs(w[p]["rel_error"]) < 0.02


def test_in_situ_state_stands_still_and_the_release_is_linear(full):
    _, s, _ = full
    ex = s["excavation"]
    assert ex["install"]["unbalanced_ratio"] < 1e-5
    g = _grc(s)
    final = g[-1, 1]
    assert abs(g[0, 1]) < 2e-3 * abs(final)  # full support: no induced displacement
    # elastic: u(s) = (1 - s) u(0)
    assert np.allclose(g[:, 1], (1 - g[:, 0]) * final, atol=5e-3 * abs(final))
    assert all(st["converged"] for st in ex["stages"])
    assert ex["iterations_per_stage"] and max(ex["iterations_per_stage"]) <= 15


def test_hydrostatic_coarse_far_field_and_wall(tmp_path):
    """K0 = 1, discs of a / 20: the far field (BEM, r = 6 a and 8 a) carries Kirsch's
    u_r = p a^2 / (2 G r) within 2.5 % (measured 1.5 % for this placement of the lattice,
    -0.5 to +1.5 % over four; +6.2 % with the plain cut, see
    bemdem.demfem.insitu.wall_offset), the wall points within 3 %."""
    r, s, _ = _run(tmp_path, [*COARSE, "insitu_stress.sxx=-1.0e7"])
    assert r.exit_code == 0, r.output
    v = s["validation"]
    for p in ("crown", "invert", "springline_left", "springline_right"):
        assert abs(v["wall"][p]["rel_error"]) < 0.03
        line = v["radial"][p]
        for rr, u, uk in zip(line["r"], line["u_r"], line["u_r_kirsch"], strict=True):
            if rr >= 12.0:
                assert abs(u / uk - 1) < 0.025
    assert v["r=1.5a"]["u_r_max_rel_error"] < 0.03
    assert v["r=1.5a"]["sigma_tt_max_rel_error"] < 0.02


@pytest.mark.slow  # a study of the interface radius
def test_result_does_not_depend_on_the_interface_radius(tmp_path):
    """Interface at 2.5 a and at 5 a (FEM ring from 1.8 a out to it): the wall moves the
    same within 2 %."""
    walls = []
    for R, size in ((5.0, 0.35), (10.0, 0.5)):
        extra = [*COARSE, f"subdomains.far.boundary.0.circle.radius={R}",
                 f"subdomains.far.boundary.0.size={size}",
                 f"subdomains.near.fem.boundary.annulus.outer={R}",
                 f"subdomains.near.fem.size={size}"]
        r, s, _ = _run(tmp_path, extra, name=f"R{R}")
        assert r.exit_code == 0, r.output
        w = s["validation"]["wall"]
        walls.append(np.array([w[p]["u_r"] for p in ("crown", "springline_right")]))
    assert np.abs(walls[0] - walls[1]).max() < 0.02 * np.abs(walls[1]).max()


def test_condensed_mode_matches_iterative(tmp_path):
    _, it, _ = _run(tmp_path, COARSE, name="it")
    r, co, _ = _run(tmp_path, [*COARSE, "coupling.mode=condensed"], name="co")
    assert r.exit_code == 0, r.output
    assert co["converged"] is True
    assert co["excavation"]["iterations_per_stage"] == [0] + [1] * 4
    a, b = _grc(it), _grc(co)
    assert np.abs(a[:, 1] - b[:, 1]).max() < 2e-3 * np.abs(a[:, 1]).max()


def test_resume_continues_from_the_last_stage(tmp_path, monkeypatch):
    """Interrupted (Ctrl-C) after its third stage was saved, the run resumed with
    ``--resume DIR`` ends where the uninterrupted run does."""
    import bemdem.runner.excavation as tr
    from bemdem.model.load import load_model
    from bemdem.runner import run_model

    _, whole, _ = _run(tmp_path, COARSE, name="whole")
    real, calls = tr.wall_record, []

    def interrupted(setup):
        calls.append(1)
        if len(calls) == 3:  # stage 2's record: the run stops before saving stage 2
            raise KeyboardInterrupt
        return real(setup)

    monkeypatch.setattr(tr, "wall_record", interrupted)
    out = tmp_path / "cut"
    with pytest.raises(KeyboardInterrupt):
        run_model(load_model("tunnel", COARSE), out, quiet=True)
    monkeypatch.setattr(tr, "wall_record", real)
    saved = json.loads((out / "state" / "stages.json").read_text())
    assert [st["stage"] for st in saved["stages"]] == [0, 1]  # stage 2 was not finished
    r2, _, _ = _run(tmp_path, [*COARSE, "insitu_stress.sxx=-6.0e6"], resume=out)
    assert r2.exit_code == 2 and "differs" in r2.output
    r, resumed, _ = _run(tmp_path, (), resume=out)
    assert r.exit_code == 0, r.output
    assert [g["stage"] for g in resumed["excavation"]["grc"]] == [0, 1, 2, 3, 4]
    a, b = _grc(whole), _grc(resumed)
    assert np.abs(a[:, 1] - b[:, 1]).max() < 2e-3 * np.abs(a[:, 1]).max()


def test_brittle_bonds_crack_at_the_springline_and_reproducibly(tmp_path):
    r, s, _ = _run(tmp_path, [*COARSE, *BRITTLE], name="b1")
    assert r.exit_code in (0, 3), r.output
    d = s["excavation"]["damage"]
    assert d["bonds"]["broken_tension"] + d["bonds"]["broken_shear"] > 0
    # where: more breaks within 30 degrees of the springlines than of the crown and invert
    import csv

    rows = list(csv.DictReader(open(tmp_path / "b1" / "damage_extent.csv")))
    mid = np.array([(float(q["angle_from"]) + float(q["angle_to"])) / 2 for q in rows])
    n = np.array([int(q["broken_tension"]) + int(q["broken_shear"]) for q in rows])
    spring = (np.abs(mid) < 30) | (np.abs(np.abs(mid) - 180) < 30)
    crown = np.abs(np.abs(mid) - 90) < 30
    assert n[spring].sum() > 2 * n[crown].sum()
    _, el, _ = _run(tmp_path, COARSE, name="el")
    assert abs(_grc(s, "springline_right")[-1, 1]) > abs(_grc(el, "springline_right")[-1, 1])
    _, s2, _ = _run(tmp_path, [*COARSE, *BRITTLE], name="b2")
    assert s2["excavation"]["damage"]["bonds"] == d["bonds"]
    assert np.array_equal(_grc(s2), _grc(s))


def test_every_part_is_written_per_stage_and_opens(tmp_path):
    import meshio

    r, s, out = _run(tmp_path, ["subdomains.near.dem.packing.radius=0.1",
                                "subdomains.near.excavation.stages=[1.0, 0.0]"])
    assert r.exit_code == 0, r.output
    for k in (0, 1):
        for part in ("far_boundary", "near_particles", "near_bonds", "near_fem"):
            m = meshio.read(out / f"{part}_stage{k}.vtu")
            assert len(m.points) > 0
        assert (out / f"probes_stage{k}.csv").is_file()
    # every probe has a value at every stage, the BEM region's too, and the last stage's
    # are the run's
    import csv

    last = list(csv.DictReader(open(out / "probes_stage1.csv")))
    final = list(csv.DictReader(open(out / "probes.csv")))
    assert len(last) == len(final) > 0
    for a, b in zip(last, final, strict=True):
        assert np.isfinite([float(a[c]) for c in ("ux", "uy", "sxx", "syy", "sxy")]).all(), a
        assert float(a["uy"]) == pytest.approx(float(b["uy"]), rel=1e-9, abs=1e-15)
    for f in ("ground_reaction.png", "wall.png", "radial.png", "damage.png",
              "displacement.png"):
        assert (out / f).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", f


def test_horseshoe_opening_is_excavated(tmp_path):
    """A polygonal opening: excavated and released like a circle (no Kirsch check); the
    wall converges inwards, most at the flat invert, monotonically with the release."""
    horseshoe = ("subdomains.near.excavation={polygon: [[-2,-1.5],[2,-1.5],[2,0.5],[1.4,1.6],"
                 "[0,2],[-1.4,1.6],[-2,0.5]], stages: [1.0, 0.5, 0.0]}")
    r, s, out = _run(tmp_path, [*COARSE, horseshoe, "output.figures=true"])
    assert r.exit_code == 0, r.output
    assert s["converged"] is True and "validation" not in s
    g = np.array([[row[p] for p in ("crown", "invert", "springline_left")]
                  for row in s["excavation"]["grc"]])
    assert np.all(np.diff(g, axis=0) < 0)  # inwards, more at each stage
    assert abs(g[-1, 1]) > abs(g[-1, 0])  # the flat invert moves most
    assert (out / "ground_reaction.png").is_file() and not (out / "wall.png").exists()


def test_random_packing_release_is_linear_from_the_first_stage(tmp_path):
    """A random packing (radii a/28 to a/17): installed with the pre-strain matched to its
    own relaxed stiffness, the discs carry sigma_0 on average, so letting the interface go
    to the BEM in the first stage releases little but the support's 30%: at every probe
    (discs, FEM zone and BEM region) the first stage moves as much as the second, which
    releases the same 30%, to 3% of the largest move (measured 2.3%: what is left is the
    packing's local scatter about sigma_0; with the calibration's plain pre-strain 4.6%,
    the far field's first move 14% larger than its second; a hexagonal lattice 0.6%)."""
    import csv

    rnd = ["subdomains.near.dem.packing.kind=random", "subdomains.near.dem.packing.r_min=0.07",
           "subdomains.near.dem.packing.r_max=0.12", "subdomains.near.dem.packing.radius=null"]
    r, s, out = _run(tmp_path, [*COARSE[1:], *rnd])
    assert r.exit_code == 0, r.output
    assert [g["support"] for g in s["excavation"]["grc"]][:3] == [1.0, 0.7, 0.4]
    u = [np.array([[float(row["ux"]), float(row["uy"])]
                   for row in csv.DictReader(open(out / f"probes_stage{k}.csv"))])
         for k in range(3)]
    first, second = u[1] - u[0], u[2] - u[1]
    assert np.isfinite(first).all()
    assert np.abs(first - second).max() < 0.03 * np.abs(second).max()
