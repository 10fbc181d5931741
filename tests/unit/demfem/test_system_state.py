"""A DEM/FEM system's saved state, restored into a fresh copy, continues as the original."""

from __future__ import annotations

import numpy as np
import pytest

from bemdem.demfem import DemFemSystem
from bemdem.demfem.overlap import rotation_operator
from bemdem.model import validate_model
from bemdem.model.build_demfem import build_demfem

E, RHO, P = 1.0e11, 2700.0, 1.0e6


def _setup(constraint: str):
    """A small column: FEM zone on top of a square lattice of discs, pressure on top."""
    sub = {
        "type": "dem_fem", "material": "rock",
        "fem": {"boundary": {"polygon": [[0, 0.1], [0.15, 0.1], [0.15, 0.2], [0, 0.2]],
                             "names": ["fem_end", "fright", "top", "fleft"]},
                "element": "quad4", "size": 0.025},
        "dem": {"region": {"polygon": [[0, 0], [0.15, 0], [0.15, 0.15], [0, 0.15]],
                           "names": ["base", "dright", "dem_end", "dleft"]},
                "packing": {"kind": "square", "radius": 0.0125},
                "bonds": {"kn": "auto", "kt": "auto"},
                "damping": {"kind": "local", "coefficient": 0.7}},
        "overlap": {"weighting": "linear", "constraint": constraint},
        "conditions": [{"on": "base", "displacement": [None, 0.0]},
                       {"on": "fleft", "displacement": [0.0, None]},
                       {"on": "top", "pressure": P}],
    }
    model = validate_model({
        "name": "state", "plane": "strain",
        "materials": {"rock": {"E": E, "nu": 0.0, "density": RHO}},
        "subdomains": {"sub": sub}, "output": {"vtk": False, "figures": False},
    })
    return build_demfem(model, "sub")


def _system(kind: str) -> DemFemSystem:
    if kind != "rotation":
        return _setup(kind).system
    s = _setup("lagrange").system  # the same system with the tied rotations tied too
    R = rotation_operator(s.fem.mesh, s.sim.discs.x0[s.tied])
    return DemFemSystem(s.sim, s.fem, s.N, s.tied, np.ones(len(s.tied)),
                        constraint="lagrange", dt=s.dt, bond_alpha=s.bond_alpha,
                        rotation_tie=R)


def _load(t: float) -> float:
    return min(1.0, t / 2e-4)


@pytest.mark.parametrize("kind", ["penalty", "lagrange", "rotation"])
def test_restored_system_continues_as_the_saved_one(kind):
    a = _system(kind)
    a.step(150, load=_load)
    a.base_p[0] = (1.0, -2.0)  # a held load, to be carried over
    saved = a.save_state()
    assert all(isinstance(v, np.ndarray) for v in saved.values())
    a.step(100, load=_load)
    expect = a.save_state()
    assert not np.allclose(expect["discs.u"], saved["discs.u"])  # the system moved

    b = _system(kind)
    b.restore_state(saved)
    assert (b.time, b.steps, b.fem.time) == (float(saved["sim.time"]),
                                             int(saved["sim.steps"]),
                                             float(saved["fem.time"]))
    b.step(100, load=_load)
    got = b.save_state()
    assert got.keys() == expect.keys()
    assert (b.steps, b.sim.time) == (a.steps, a.sim.time)
    for key in ("discs.u", "discs.v", "discs.theta", "discs.omega", "bonds.ft", "fem.u",
                "fem.v", "system.fc_p", "system.fc_n", "system.fc_m", "sim.work"):
        ref = np.abs(expect[key]).max(initial=0.0)
        assert np.abs(got[key] - expect[key]).max(initial=0.0) <= 1e-10 * ref + 1e-300, key
    assert np.array_equal(got["bonds.state"], expect["bonds.state"])


def test_a_state_without_the_rotation_moments_restores():
    """A state saved before the rotation tie's moments were kept has no ``system.fc_m``."""
    a = _system("lagrange")
    a.step(50, load=_load)
    saved = a.save_state()
    del saved["system.fc_m"]
    b = _system("lagrange")
    b.restore_state(saved)
    assert np.array_equal(b.fem.u, a.fem.u)
    assert np.array_equal(b.sim.discs.u, a.sim.discs.u)
