"""VTK array names (read back with meshio), ParaView collections and per-disc stress."""

from __future__ import annotations

from types import SimpleNamespace as NS
from xml.etree import ElementTree as ET

import meshio
import numpy as np
import pytest

from bemdem.dem.bonds import Bonds, ContactLaw
from bemdem.dem.measure import contact_forces, disc_stress, packing_fraction
from bemdem.dem.output import write_bonds_vtk, write_particles_vtk
from bemdem.dem.packing import Region2D, hexagonal_lattice
from bemdem.dem.simulation import Damping, Simulation
from bemdem.dem.state import Discs
from bemdem.output.vtk import write_boundary_vtk, write_field_vtk, write_pvd

R = 0.01
STRESS = {"stress", "stress_principal_max", "stress_principal_min"}


def _pulled_block():
    """A bonded hexagonal block pulled apart: some bonds broken, the rest stretched."""
    pk = hexagonal_lattice(Region2D.rectangle(0, 0, 0.2, 0.1), R)
    d = Discs.from_packing(pk.positions, pk.radii, 2700.0)
    law = ContactLaw(1e7, 3e6, tensile_strength=30.0)
    b = Bonds.from_packing(pk.positions, pk.radii, law.kn, law.kt, 1e-6)
    sim = Simulation(d, b, law, Damping("local", 0.5))
    left = pk.positions[:, 0] < 1.5 * R
    right = pk.positions[:, 0] > pk.positions[:, 0].max() - 0.5 * R
    d.fix[left] = 1
    d.fix[right] = 1
    d.vpres[right, 0] = 0.05
    sim.step(100)
    return sim, left, right


@pytest.fixture(scope="module")
def block():
    return _pulled_block()


def test_field_file_names(tmp_path):
    pts = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    s = np.array([[1.0, -2.0, 0.5]] * 3)
    m = meshio.read(write_field_vtk(tmp_path / "f.vtu", pts, np.array([[0, 1, 2]]),
                                   0.1 * pts, s))
    assert set(m.point_data) == {"displacement"} | STRESS
    assert m.point_data["displacement"].shape == (3, 3)
    sig = m.point_data["stress"]
    assert sig.shape == (3, 9)
    assert np.allclose(sig[0].reshape(3, 3), [[1.0, 0.5, 0], [0.5, -2.0, 0], [0, 0, 0]])
    c, r = -0.5, np.hypot(1.5, 0.5)
    assert np.allclose(m.point_data["stress_principal_max"], c + r)
    assert np.allclose(m.point_data["stress_principal_min"], c - r)


def test_boundary_file_names(tmp_path):
    mesh = NS(nodes=np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]]),
              tnode_node=np.array([0, 1, 1, 2]), nen=np.array([2, 2]),
              tconn=np.array([[0, 1, -1], [2, 3, -1]]), elem_name=np.array([0, 1]))
    u = np.array([[0.0, 0.0], [1e-3, 0.0], [0.0, 2e-3]])
    t = np.arange(8.0).reshape(4, 2)
    m = meshio.read(write_boundary_vtk(tmp_path / "b.vtu", mesh, u, t))
    assert set(m.point_data) == {"displacement", "traction"}
    assert np.allclose(m.point_data["displacement"][:, :2], u[mesh.tnode_node])
    assert np.allclose(m.point_data["traction"][:, :2], t)


def test_particle_and_bond_file_names(tmp_path, block):
    sim, left, right = block
    n = sim.discs.n
    exc = np.zeros(n, bool)
    exc[::7] = True
    m = meshio.read(write_particles_vtk(tmp_path / "p.vtu", sim, anchor=left, wall=right,
                                        excavated=exc))
    assert set(m.point_data) == ({"displacement", "velocity", "rotation", "angular_velocity",
                                  "radius", "unbalanced_force", "anchor", "wall",
                                  "excavated"} | STRESS)
    assert m.point_data["anchor"].dtype == np.int8
    assert np.array_equal(m.point_data["excavated"], exc.astype(np.int8))
    assert m.point_data["stress"].shape == (n, 9)
    assert np.allclose(m.point_data["stress"][:, [0, 4, 1]], disc_stress(sim))
    # no flag given, no flag written; a flag of the wrong length is refused
    plain = meshio.read(write_particles_vtk(tmp_path / "q.vtu", sim))
    assert not {"tied", "anchor", "wall", "excavated"} & set(plain.point_data)
    with pytest.raises(ValueError, match="tied"):
        write_particles_vtk(tmp_path / "r.vtu", sim, tied=np.ones(n - 1, bool))

    b = meshio.read(write_bonds_vtk(tmp_path / "b.vtu", sim))
    assert set(b.cell_data) == {"state", "normal_force", "tangential_force", "break_time"}
    tb = b.cell_data["break_time"][0]
    state = b.cell_data["state"][0]
    assert np.all(np.isfinite(tb))
    assert np.any(state != 0)
    assert np.all(tb[state == 0] == -1.0) and np.all(tb[state != 0] >= 0.0)


def test_pvd_lists_the_files_as_time_steps(tmp_path):
    p = write_pvd(tmp_path / "particles.pvd",
                  [(1.0, "m_particles_stage1.vtu"), (0.0, "m_particles_stage0.vtu"),
                   (2.5, "sub/m_particles_stage2.vtu")])
    root = ET.parse(p).getroot()
    assert root.tag == "VTKFile" and root.get("type") == "Collection"
    ds = root.find("Collection").findall("DataSet")
    assert [d.get("file") for d in ds] == ["m_particles_stage0.vtu",
                                           "m_particles_stage1.vtu",
                                           "sub/m_particles_stage2.vtu"]
    assert [float(d.get("timestep")) for d in ds] == [0.0, 1.0, 2.5]
    assert p.read_text().startswith("<?xml")


def _pair(f, r=(1.0, 1.0), x=((0.0, 0.0), (2.0, 0.0))):
    """Two discs and one bond with force ``f`` on the first: a stand-in Simulation."""
    return NS(discs=NS(n=2, x0=np.array(x, float), radius=np.array(r, float),
                       thickness=0.5),
              bonds=NS(i=np.array([0]), j=np.array([1])),
              bond_forces=np.array([f], float),
              contact_pairs=(np.zeros(0, int), np.zeros(0, int)),
              contact_forces=np.zeros((0, 2)))


def test_disc_stress_of_a_pulled_pair_is_tension_on_both():
    s = disc_stress(_pair([3.0, 0.0]), area=np.pi)
    # branch 1 m times force 3 N over area pi m^2 and thickness 0.5 m
    assert np.allclose(s, [[3.0 / (0.5 * np.pi), 0.0, 0.0]] * 2)
    s = disc_stress(_pair([-3.0, 0.0]), area=2.0)
    assert np.allclose(s[:, 0], -3.0)


def test_disc_stress_splits_the_branch_by_the_radii():
    s = disc_stress(_pair([0.0, 4.0], r=(1.0, 3.0), x=((0.0, 0.0), (4.0, 0.0))), area=1.0)
    # sxy = (l_x f_y) / 2 (symmetrised) / (A t); branches 1 m and 3 m
    assert np.allclose(s[:, 2], [0.5 * 1.0 * 4.0 / 0.5, 0.5 * 3.0 * 4.0 / 0.5])


def test_disc_stresses_add_up_to_the_assembly_mean(block):
    sim = block[0]
    area = np.linspace(1.0, 2.0, sim.discs.n) * 1e-4
    s = disc_stress(sim, area)
    i, j, f = contact_forces(sim)
    x = sim.discs.x0
    total = np.einsum("ci,cj->ij", f, x[j] - x[i]) / sim.discs.thickness
    total = 0.5 * (total + total.T)
    ours = np.sum(area[:, None] * s, axis=0)
    assert np.allclose(ours, [total[0, 0], total[1, 1], total[0, 1]], rtol=1e-12,
                       atol=1e-12 * np.abs(total).max())
    assert np.any(s[:, 0] > 0)   # pulled along x: tension


def test_packing_fraction_of_a_hexagonal_lattice():
    pk = hexagonal_lattice(Region2D.rectangle(0, 0, 0.3, 0.2), R)
    assert packing_fraction(pk.positions, pk.radii) == pytest.approx(np.pi / (2 * np.sqrt(3)))
    # an opening does not count
    keep = np.linalg.norm(pk.positions - [0.15, 0.1], axis=1) > 0.05
    assert packing_fraction(pk.positions[keep], pk.radii[keep]) == pytest.approx(
        np.pi / (2 * np.sqrt(3)))
