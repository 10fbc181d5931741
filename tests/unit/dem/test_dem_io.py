"""DEM set-up errors, outputs and the calibrate command."""

import meshio
import numpy as np
import pytest
from typer.testing import CliRunner

from bemdem.cli import app
from bemdem.dem.bonds import Bonds, ContactLaw
from bemdem.dem.calibrate import calibrate
from bemdem.dem.output import plot_damage, write_bonds_vtk, write_particles_vtk
from bemdem.dem.packing import Region2D, hexagonal_lattice
from bemdem.dem.simulation import Damping, Simulation
from bemdem.dem.state import Discs
from bemdem.errors import ModelError

R = 0.01


def test_overlap_beyond_the_bonding_tolerance_names_the_worst_pair():
    pos = np.array([[0.0, 0.0], [2 * R, 0.0], [4 * R - 3e-4, 0.0]])
    with pytest.raises(ModelError, match=r"particles 1 .* and 2 .* overlap by 0.0003"):
        Bonds.from_packing(pos, np.full(3, R), 1e6, 1e6, tolerance=1e-5)
    b = Bonds.from_packing(pos, np.full(3, R), 1e6, 1e6, tolerance=1e-3)
    assert b.n == 2


@pytest.mark.parametrize("bad", [{"radius": 0.0}, {"mass": -1.0}])
def test_non_positive_particle_properties_are_rejected(bad):
    kw = {"radius": R, "mass": 1.0}
    kw.update(bad)
    name = next(iter(bad))
    with pytest.raises(ModelError, match=name):
        Discs(np.zeros((2, 2)) + [[0, 0], [1, 0]], np.full(2, kw["radius"]),
              np.full(2, kw["mass"]), np.full(2, 1.0))


@pytest.mark.parametrize("key", ["kn", "kt", "tensile_strength", "shear_strength"])
def test_non_positive_stiffness_or_strength_is_rejected(key):
    kw = {"kn": 1.0, "kt": 1.0, key: 0.0}
    with pytest.raises(ModelError, match=key):
        ContactLaw(**kw)


def test_outputs_open_and_show_the_state(tmp_path):
    pk = hexagonal_lattice(Region2D.rectangle(0, 0, 0.2, 0.1), R)
    d = Discs.from_packing(pk.positions, pk.radii, 2700.0)
    law = ContactLaw(1e7, 3e6, tensile_strength=5.0)
    b = Bonds.from_packing(pk.positions, pk.radii, law.kn, law.kt, 1e-6)
    sim = Simulation(d, b, law, Damping("local", 0.5))
    left = pk.positions[:, 0] < 1.5 * R
    right = pk.positions[:, 0] > pk.positions[:, 0].max() - 0.5 * R
    d.fix[left] = 1
    d.fix[right] = 1
    d.vpres[right, 0] = 0.05
    sim.step(400)
    assert sim.bonds.counts()["broken_tension"] > 0
    p = meshio.read(write_particles_vtk(tmp_path / "p.vtu", sim))
    assert p.points.shape[0] == d.n
    assert np.allclose(p.point_data["displacement"][:, :2], d.u)
    bv = meshio.read(write_bonds_vtk(tmp_path / "b.vtu", sim))
    assert np.array_equal(bv.cell_data["state"][0], sim.bonds.state)
    png = plot_damage(tmp_path / "damage.png", sim)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_random_calibration_reaches_its_target_in_a_fresh_virtual_test():
    """Calibrate on one seed; the achieved figures are those of a fresh sample."""
    c = calibrate("random", 2e10, 0.15, 1.0, "strain", r_min=0.008, r_max=0.012, seed=1)
    assert c.checked.startswith("a fresh sample")
    assert c.achieved[0] == pytest.approx(2e10, rel=0.02)
    assert c.achieved[1] == pytest.approx(0.15, rel=0.02)


def test_calibrate_command():
    r = CliRunner().invoke(app, ["calibrate", "--packing", "hexagonal", "--E", "1e11",
                                 "--nu", "0"])
    assert r.exit_code == 0
    assert "5.7735e+10" in r.output
    r = CliRunner().invoke(app, ["calibrate", "--packing", "square", "--nu", "0.2"])
    assert r.exit_code == 2
    assert "nu = 0 only" in r.output
