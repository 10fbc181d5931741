"""Validation of the DEM/FEM overlap (bridging domain, paper section 4.2) from the physics.

Bonded discs (DEM) overlap an explicit FEM zone; across the overlap the DEM weight alpha
falls from 1 to 0 and the FEM's ``1 - alpha`` rises, so that the overlap is neither twice
as stiff nor twice as heavy, and the discs whose centre is in the FEM zone are tied to the
FE field.  What is checked, each against a figure the physics fixes:

1. statics: a column's compliance is that of the homogeneous column (no double stiffness);
2. the unweighted overlap is too stiff by the overlap's share, ``L_o / (2 H)``;
3. a uniform strain passes through the overlap unchanged (patch test);
4. without damping the energy is kept (to the leapfrog's O(dt) oscillation) and the
   momentum exactly;
5. a pulse crosses from the FEM zone into the discs with little reflection, at the wave
   speed of each part;
6. the reactions of a displacement, applied as loads, give the displacement back.

Units SI; E = 100 GPa, rho = 2700 kg/m^3, plane strain, thickness 1 m.  Small loads (strain
about 1e-5) keep the discs' geometric non-linearity (their bonds follow the current
positions) below 1e-5 of the response.

The models are small (a few hundred discs) and run on one numba thread (fixture below): on
a shared two-core machine the parallel kernels' threads otherwise wait on each other and on
the other processes (a 0.3 s relaxation was seen to take 70 s).
"""

from __future__ import annotations

import functools

import numba
import numpy as np
import pytest
from scipy.integrate import quad

from bemdem.dem.driver import ramp_and_hold, run_to_equilibrium
from bemdem.dem.packing import Region2D
from bemdem.demfem.patch import uniform_strain_patch
from bemdem.model import validate_model
from bemdem.model.build_dem import build_dem
from bemdem.model.build_demfem import build_demfem
from bemdem.runner.single import run_demfem

E = 1.0e11
RHO = 2700.0
P = 1.0e6  # Pa: strain 1e-5
SQ3 = np.sqrt(3.0)


@pytest.fixture(autouse=True, scope="module")
def one_thread():
    before = numba.get_num_threads()
    numba.set_num_threads(1)
    yield
    numba.set_num_threads(before)


# --------------------------------------------------------------------------- models


def _model(sub: dict, nu: float = 0.0, name: str = "sub"):
    return validate_model({
        "name": "demfem-validation", "plane": "strain",
        "materials": {"rock": {"E": E, "nu": nu, "density": RHO}},
        "subdomains": {name: sub}, "output": {"vtk": False, "figures": False},
    })


def demfem(fem_poly, dem_poly, *, packing="square", r=0.0125, size=0.025, nu=0.0,
           weighting="linear", constraint="lagrange", penalty=1.0, damping="local",
           conditions=(), tol=1e-9, fem_names=None, dem_names=None):
    sub = {
        "type": "dem_fem", "material": "rock",
        "fem": {"boundary": {"polygon": [list(map(float, p)) for p in fem_poly]},
                "element": "quad4", "size": size},
        "dem": {"region": {"polygon": [list(map(float, p)) for p in dem_poly]},
                "packing": packing if isinstance(packing, dict) else {"kind": packing,
                                                                      "radius": r},
                "bonds": {"kn": "auto", "kt": "auto"},
                "damping": {"kind": damping, "coefficient": 0.7}},
        "overlap": {"weighting": weighting, "constraint": constraint, "penalty": penalty},
        "quasi_static": {"tolerance": tol},
        "conditions": list(conditions),
    }
    if fem_names:
        sub["fem"]["boundary"]["names"] = fem_names
    if dem_names:
        sub["dem"]["region"]["names"] = dem_names
    return build_demfem(_model(sub, nu), "sub")


def column(*, W=0.5, H=0.5, y_f=0.35, y_e=0.45, flush=0.0, **kw):
    """FEM zone ``[0, W] x [y_f, H]`` on top of discs in ``[-flush, W + flush] x [0, y_e]``;
    pressure P on top, roller base (``[null, 0]``), the FEM zone's left side a symmetry
    plane.  ``flush = r`` for a hexagonal lattice puts its material flush with the FEM
    zone's sides (see :func:`test_hexagonal_lattice_material_ends_at_its_edge_centres`)."""
    conditions = [{"on": "base", "displacement": [None, 0.0]},
                  {"on": "fleft", "displacement": [0.0, None]},
                  {"on": "top", "pressure": P}]
    a, b = -flush, W + flush
    return demfem([[0, y_f], [W, y_f], [W, H], [0, H]], [[a, 0], [b, 0], [b, y_e], [a, y_e]],
                  fem_names=["fem_end", "fright", "top", "fleft"],
                  dem_names=["base", "dright", "dem_end", "dleft"],
                  conditions=conditions, **kw)


@functools.cache
def solved_column(**kw):
    """A column relaxed to an unbalanced-force ratio of 1e-9 (cached: several tests)."""
    setup = column(**kw)
    run_demfem(setup)
    return setup


def top_displacement(setup) -> float:
    return float(setup.system.fem.u[setup.fem_edges["top"], 1].mean())


def row_mean(setup, y: float) -> float:
    """Mean u_y of the real discs whose centre is on the row at height y."""
    d = setup.sim.discs
    n = setup.n_real
    sel = np.abs(d.x0[:n, 1] - y) < 1e-9
    assert sel.sum() > 2, y
    return float(d.u[:n][sel, 1].mean())


def plane_strain_moduli(nu: float):
    """E' = E / (1 - nu^2) (uniaxial stress in plane strain) and lambda + 2 mu."""
    lam = E * nu / ((1 + nu) * (1 - 2 * nu))
    mu = E / (2 * (1 + nu))
    return E / (1 - nu**2), lam + 2 * mu


# --------------------------------------------------------------------------- 1. statics


@pytest.mark.parametrize("r, size", [(0.025, 0.05), (0.0125, 0.025)])
def test_square_column_has_the_compliance_of_the_homogeneous_column(r, size):
    """Square lattice, nu = 0 (kt = kn, E = kn / t): the lattice fills its region exactly
    (cells of 2r, the last row's cells end on the DEM region's end) and has E exactly, so
    the column 0.5 m high must shorten by p H / E whatever the overlap (0.35 to 0.45)
    does, if the weights split the stiffness without a gap or a double count."""
    setup = solved_column(packing="square", r=r, size=size)
    compliance = -top_displacement(setup) / P
    assert compliance / (0.5 / E) == pytest.approx(1.0, rel=5e-4)
    # and the lattice part below the overlap strains by p / E
    rows = r + 2 * r * np.arange(100)
    y1, y2 = rows[np.argmin(np.abs(rows - 0.1))], rows[np.argmin(np.abs(rows - 0.3))]
    strain = (row_mean(setup, y1) - row_mean(setup, y2)) / (y2 - y1)
    assert strain / (P / E) == pytest.approx(1.0, rel=5e-4)


def test_square_column_with_elements_finer_than_the_discs():
    """The same column with elements half the particle spacing (r = 0.025, size 0.025):
    the physics (the homogeneous column's p H / E) does not depend on the mesh.  (With
    the discs tied to the FE field at their centres it read 1.86% too compliant: the FE
    modes that vanish at the centres, nodes between two tied discs moving against the
    discs' nodes, were held by the FEM's weight alone and a uniform strain's ghost forces
    on them could not be removed; the discs are tied to the field's mean over their
    cells.)"""
    setup = solved_column(packing="square", r=0.025, size=0.025)
    assert -top_displacement(setup) / P / (0.5 / E) == pytest.approx(1.0, rel=5e-4)


@functools.cache
def hex_lattice_modulus(nu: float, flush: bool = False, pinned: bool = True) -> float:
    """Axial modulus of a hexagonal-lattice column (r = 0.0125 m) measured on a pure-DEM
    column 1 m high (``type: dem``, roller base, pressure P on top, the left side a
    symmetry plane unless ``pinned`` is False): the strain between two rows 0.39 m apart
    in the middle, far from both ends, averaged over the row.

    The region is ``[0, 0.5]`` wide, or with ``flush`` ``[-r, 0.5 + r]``; the modulus is
    the top's force per unit width of the lattice's material, which ends at the centres
    of the edge discs (``[r, 0.5 - r]``, or with ``flush`` ``[0, 0.5]``)."""
    r = 0.0125
    a, b = (-r, 0.5 + r) if flush else (0.0, 0.5)
    sub = {"type": "dem", "material": "rock",
           "region": {"polygon": [[a, 0], [b, 0], [b, 1.0], [a, 1.0]],
                      "names": ["base", "right", "top", "left"]},
           "packing": {"kind": "hexagonal", "radius": r},
           "bonds": {"kn": "auto", "kt": "auto"},
           "damping": {"kind": "local", "coefficient": 0.7},
           "quasi_static": {"tolerance": 1e-9},
           "conditions": [{"on": "base", "displacement": [None, 0.0]},
                          {"on": "top", "pressure": P}]
           + ([{"on": "left", "displacement": [0.0, None]}] if pinned else [])}
    setup = build_dem(_model(sub, nu), "sub")
    setup.sim.prescribe(setup.prescribed, 0.0)
    run_to_equilibrium(setup.sim, 1e-8, max_steps=200_000)
    d = setup.sim.discs
    ys = r + np.arange(8, 28, 18) * SQ3 * r  # rows 8 and 26 (same parity), 0.39 m apart
    u = [d.u[np.abs(d.x0[:, 1] - y) < 1e-9, 1].mean() for y in ys]
    material = (b - a) - 2 * r
    return float(P * (b - a) / material * (ys[1] - ys[0]) / (u[0] - u[1]))


@pytest.mark.parametrize("nu", [0.0, 0.2])
def test_hexagonal_lattice_column_modulus(nu):
    """Rows of 20 and 19 discs alternate across the 0.5 m width: the bonds between two
    rows sit at spacing r from 1.5 r to 0.5 - 1.5 r, each carrying a width r, so the
    lattice's material spans ``[r, 0.5 - r]``, 19/20 of the width: the column's modulus
    per unit of the region's width is 19/20 of the calibrated E' = E / (1 - nu^2), and
    per unit of its material's width E' itself."""
    Ep, _ = plane_strain_moduli(nu)
    assert hex_lattice_modulus(nu) == pytest.approx(Ep, rel=2e-3)


def test_hexagonal_lattice_material_ends_at_its_edge_centres():
    """A region a radius wider on each side (``[-r, 0.5 + r]``: rows of 21 and 20 discs)
    puts the material on ``[0, 0.5]``: at nu = 0 (kt = kn, where the affine field balances
    even the free edge discs) its modulus over that width is E to 1e-4.  At nu = 0.2
    (kt < kn) a free edge is not balanced by the affine field (an edge disc of a row of
    21 balances laterally at nu = 3 (kn - kt) / (5 kn + 3 kt), the bulk lattice at
    (kn - kt) / (3 kn + kt)): with both sides free the column is softer than E' (measured
    0.3%), with the left side a symmetry plane within 0.1%."""
    Ep0, _ = plane_strain_moduli(0.0)
    Ep2, _ = plane_strain_moduli(0.2)
    assert hex_lattice_modulus(0.0, flush=True, pinned=False) == pytest.approx(Ep0, rel=1e-4)
    assert hex_lattice_modulus(0.2, flush=True) == pytest.approx(Ep2, rel=1e-3)
    free = hex_lattice_modulus(0.2, flush=True, pinned=False) / Ep2
    assert 0.99 < free < 0.999


def _rows(r):
    return r + np.arange(round(1.0 / (SQ3 * r))) * SQ3 * r


def hex_segment(setup, r: float, E_D: float, nu: float):
    """Coupled hexagonal column: (measured, reference) shortening from the disc row next to
    y = 0.2 (in the DEM-only part, 0.15 below the FEM zone's end) to the top.

    Reference: over ``[y_a, y_f]`` the lattice's own modulus ``E_D`` (per unit width of the
    FEM zone); over the overlap the two in parallel, ``alpha E_D + (1 - alpha) E'`` with
    alpha linear from 1 at the FEM zone's end y_f to 0 where the lattice's material ends,
    ``y_m`` = the last row + half a row spacing (the discs do not reach the DEM region's
    end: the hexagonal rows leave a sliver); above ``y_m`` the FEM alone, E'.  Only the
    segment is compared: the discs' bottom row is anchored at the base by half-length
    bonds, which the pure-DEM column (held at the disc centres) does not have."""
    hrow = SQ3 * r
    Ep, _ = plane_strain_moduli(nu)
    rows = _rows(r)
    ja = int(np.argmin(np.abs(rows - 0.2))) // 2 * 2
    # the FEM zone's end as built (the builder moves it between two rows of discs)
    y_a, y_f, H = rows[ja], setup.fem_region.bounds()[1], 0.5
    y_m = rows[rows <= 0.45 - r + 1e-12].max() + hrow / 2
    L_o = y_m - y_f
    overlap = quad(lambda y: 1.0 / (E_D * (y_m - y) / L_o + Ep * (y - y_f) / L_o), y_f, y_m)[0]
    reference = P * ((y_f - y_a) / E_D + overlap + (H - y_m) / Ep)
    return row_mean(setup, y_a) - top_displacement(setup), reference


def test_hexagonal_column_flush_has_the_compliance_of_the_homogeneous_column():
    """Hexagonal lattice, nu = 0, its material flush with the FEM zone (region ``[-r, 0.5 +
    r]``, FEM zone ``[0, 0.5]``): lattice and FEM are then the same homogeneous column
    (modulus E over the same width, test above), so the shortening above a disc row in
    the DEM-only part must be ``p (H - y) / E``, within 0.1% (measured 0.03%).  The
    weights are made consistent (the FEM zone's sides, a radius inside the DEM region,
    are shared boundaries, not ends)."""
    r = 0.0125
    setup = solved_column(packing="hexagonal", r=r, size=0.025, flush=r)
    assert any(n.startswith("overlap: bridging weights made consistent")
               for n in setup.system.notes), setup.system.notes
    rows = _rows(r)
    for y in rows[[4, 8, 10]]:
        measured = row_mean(setup, y) - top_displacement(setup)
        assert measured / (P * (0.5 - y) / E) == pytest.approx(1.0, rel=1e-3), y


def test_hexagonal_column_flush_has_the_compliance_of_its_parts():
    """nu = 0.2, flush as above: the lattice with both sides free is itself softer than E'
    (its free edges, test above), so the reference is its parts (:func:`hex_segment`, with
    the pure-DEM modulus of the same free-sided column): within 0.1% (measured 0.04%)."""
    r = 0.0125
    setup = solved_column(packing="hexagonal", r=r, size=0.025, nu=0.2, flush=r)
    E_D = hex_lattice_modulus(0.2, flush=True, pinned=False)
    measured, reference = hex_segment(setup, r, E_D, 0.2)
    assert measured / reference == pytest.approx(1.0, rel=1e-3)


def test_flush_note_names_each_bare_side():
    """A DEM region flush on its left (``[-r, W]``) and not on its right: the note names
    the right side alone; flush on both, no note."""
    r = 0.0125
    conditions = [{"on": "base", "displacement": [None, 0.0]},
                  {"on": "top", "pressure": P}]

    def notes(a, b):
        setup = demfem([[0, 0.35], [0.5, 0.35], [0.5, 0.5], [0, 0.5]],
                       [[a, 0], [b, 0], [b, 0.45], [a, 0.45]], packing="hexagonal", r=r,
                       size=0.025, fem_names=["fem_end", "fright", "top", "fleft"],
                       dem_names=["base", "dright", "dem_end", "dleft"],
                       conditions=conditions)
        return [n for n in setup.system.notes if "beyond the hexagonal" in n]

    one = notes(-r, 0.5)
    assert len(one) == 1 and "side at x = 0.5 m" in one[0], one
    assert notes(-r, 0.5 + r) == []


@pytest.mark.parametrize("nu", [0.0, 0.2])
def test_hexagonal_column_not_flush_is_softer_by_its_bare_strips(nu):
    """The same lattice in a region as wide as the FEM zone: its material ends a radius
    inside the zone's sides, so two strips of the overlap r wide carry the FEM's share
    ``1 - alpha`` alone, and the load of the FEM-only part's strips must turn into the
    narrower lattice.  Against its parts (the lattice's own modulus) the column is more
    compliant by about as much as a continuum of the two geometries solved by fine
    elements (``benchmarks/hex_column_continuum.py``: 0.39% at nu = 0, 0.49% at nu = 0.2;
    measured here 0.63% and 0.75%):
    between 0.4% and 1%, and the builder says so."""
    r = 0.0125
    setup = solved_column(packing="hexagonal", r=r, size=0.025, nu=nu)
    assert any("beyond the hexagonal lattice's material" in n for n in setup.system.notes), \
        setup.system.notes
    n = round(0.5 / (2 * r))  # discs to a long row
    E_D = hex_lattice_modulus(nu, pinned=False) * (n - 1) / n  # free sides, as coupled
    measured, reference = hex_segment(setup, r, E_D, nu)
    assert 0.004 < measured / reference - 1 < 0.01


def test_hexagonal_overlap_error_falls_with_the_particle_size():
    """The not-flush column's excess compliance is its bare strips', a radius wide: with
    the same overlap and discs of half the radius (and elements to match) it must fall,
    by at least half, and stay under 1% at r = 0.0125 (nu = 0, where the lattice's
    modulus per unit width of its region is E (n - 1) / n exactly, n discs to a row)."""
    errors = []
    for r, size in [(0.0125, 0.025), (0.00625, 0.0125)]:
        setup = solved_column(packing="hexagonal", r=r, size=size)
        n = round(0.5 / (2 * r))
        measured, reference = hex_segment(setup, r, E * (n - 1) / n, 0.0)
        errors.append(abs(measured / reference - 1))
    assert errors[0] < 1e-2
    assert errors[1] < 0.5 * errors[0], errors


def test_roller_base_lets_the_discs_spread():
    """A roller (``displacement: [null, 0]``) on the discs' base holds u_y only: with
    nu = 0.2 the column is in uniaxial stress, so the base row spreads laterally as much
    as a row half-way up (u_x = nu / (1 - nu) p / E' x in plane strain)."""
    setup = solved_column(packing="hexagonal", r=0.0125, size=0.025, nu=0.2)
    d = setup.sim.discs
    n = setup.n_real
    Ep, _ = plane_strain_moduli(0.2)
    expected = 0.2 / 0.8 * P / Ep  # lateral strain
    for y in (0.0125, 0.0125 + 8 * SQ3 * 0.0125):
        row = np.flatnonzero(np.abs(d.x0[:n, 1] - y) < 1e-9)
        slope = np.polyfit(d.x0[row, 0], d.u[row, 0], 1)[0]
        assert slope / expected == pytest.approx(1.0, rel=0.05), y


# --------------------------------------------------------------------------- 2. weighting


@pytest.mark.parametrize("r, size", [(0.025, 0.05), (0.0125, 0.025)])
def test_unweighted_overlap_is_too_stiff_by_the_overlap_share(r, size):
    """Without weights the overlap (L_o = 0.1 m of H = 0.5 m) has the DEM's and the FEM's
    full stiffness in parallel, 2E: the column's compliance drops from H / E to
    (H - L_o / 2) / E, by L_o / (2 H) = 10%, if both carry strain over all of it.  Both
    surely do between the first and the last row of tied discs, r inside either end (the
    FEM zone's end is a free surface up to the first tied row, the discs' last half cells
    beyond the last one): the doubled length lies between L_o - 2 r and L_o, the drop
    between (L_o - 2 r) / (2 H) and L_o / (2 H).  (Measured: 6.25% for r = 0.025, 8.2% for
    r = 0.0125: L_o - 1.5 r.)  The weighted column is the homogeneous one (test above)."""
    weighted = -top_displacement(solved_column(packing="square", r=r, size=size)) / P
    unweighted = -top_displacement(solved_column(packing="square", r=r, size=size,
                                                 weighting="none")) / P
    drop = 1 - unweighted / weighted
    L_o, H = 0.1, 0.5
    assert (L_o - 2 * r) / (2 * H) < drop < L_o / (2 * H)


# --------------------------------------------------------------------------- 3. patch test


def _rotate(points, deg):
    c, s = np.cos(np.radians(deg)), np.sin(np.radians(deg))
    return np.asarray(points, float) @ np.array([[c, s], [-s, c]])


STRAIN = np.array([[1.0e-5, 0.3e-5], [0.3e-5, -0.5e-5]])  # symmetric: no rotation


def patch_block(deg, decimals=None, **kw):
    """A 0.4 x 0.4 block rotated by ``deg``: discs in local t in [0, 0.25], the FEM zone in
    t in [0.15, 0.4]; the overlap is the strip 0.15 < t < 0.25 (4 diameters of r = 0.0125).
    The structured mesh turns with the block, the lattice stays on the axes.  ``decimals``
    rounds the corners' coordinates, as a model file would."""
    dem = _rotate([[0, 0], [0.4, 0], [0.4, 0.25], [0, 0.25]], deg)
    fem = _rotate([[0, 0.15], [0.4, 0.15], [0.4, 0.4], [0, 0.4]], deg)
    if decimals is not None:
        dem, fem = np.round(dem, decimals), np.round(fem, decimals)
    return demfem(fem, dem, tol=1e-10, **kw)


def run_patch(setup, strain=STRAIN, band=0.05):
    """:func:`bemdem.demfem.patch.uniform_strain_patch` with this file's strain."""
    return uniform_strain_patch(setup, strain, band)


def test_patch_test_aligned_overlap_lagrange_is_exact():
    """Overlap parallel to the lattice rows and the element rows (deg = 0), the discs at
    the element centres: a uniform strain must come out uniform in every disc and node
    (to 1e-6 of max |u|: the relaxation's tolerance and the bonds' geometric
    non-linearity at strain 1e-5 are below that), with zero tie gaps."""
    setup = patch_block(0.0)
    err_p, err_n, scale = run_patch(setup)
    assert np.abs(setup.system.gaps()).max() < 1e-12 * scale
    assert err_p < 1e-6 and err_n < 1e-6, (err_p, err_n)


@pytest.mark.parametrize("packing", ["square", "hexagonal"])
def test_patch_test_inclined_overlap_lagrange_is_exact(packing):
    """The same block rotated by 30 degrees (the lattice stays on the axes, so the strip
    cuts it obliquely): uniform strain in, uniform strain out, to 1e-6 of max |u|.
    (With the midpoint weights alone the errors were 2e-3 at the discs and 3e-2 (square)
    or 5e-3 (hexagonal) at the nodes: the bridging domain's ghost forces; measured with
    the consistent weights: 1.3e-7 and 3.6e-7.)"""
    setup = patch_block(30.0, packing=packing)
    err_p, err_n, _ = run_patch(setup)
    assert err_p < 1e-6 and err_n < 1e-6, (err_p, err_n)


@pytest.mark.parametrize("deg, packing", [(17.0, "square"), (-40.0, "hexagonal"),
                                          (40.0, "square"), (50.0, "square"),
                                          (15.0, "hexagonal"),
                                          (np.degrees(np.arctan(1 / 3)), "square"),
                                          (np.degrees(np.arctan(2 / 3)), "square")])
def test_patch_test_other_orientations(deg, packing):
    """Whatever the angle at which the overlap cuts the lattice, the weights are made
    consistent (the weighted bonds' and the weighted FEM's shares of a uniform stress
    cancel at every interior node and disc) and a uniform strain passes unchanged, to
    1e-6 of max |u| (measured on 0 to 90 degrees in steps of 5 to 15: 6e-8 to 3.6e-7,
    except the square lattice at 45, below; the square lattice's minor row directions,
    atan(1/3) and atan(2/3), keep the mesh as given: laid on their rows, 0.63 r and 0.55 r
    apart, no correction was found)."""
    setup = patch_block(deg, packing=packing)
    assert any(n.startswith("overlap: bridging weights made consistent")
               for n in setup.system.notes), setup.system.notes
    err_p, err_n, _ = run_patch(setup)
    assert err_p < 1e-6 and err_n < 1e-6, (err_p, err_n)


@pytest.mark.parametrize("deg, packing, size", [
    (30.0, "square", 0.03), (40.0, "square", 0.03), (45.0, "square", 0.045),
    (0.0, "square", 0.03), (90.0, "square", 0.045), (0.0, "square", 0.02),
    (10.0, "hexagonal", 0.03), (0.0, "hexagonal", 0.03), (30.0, "hexagonal", 0.045)])
def test_patch_test_other_element_sizes_with_the_rotations_of_a_wide_band_held(deg, packing,
                                                                               size):
    """Elements of 1.2 and 1.8 particle diameters, the uniform strain imposed on a band 0.1
    wide (twice the usual: it holds tied discs' rotations at zero too).  The corrected
    weights balance every disc at the continuum's rotation (none, the strain being
    symmetric), so holding rotations disturbs nothing: uniform strain out to 1e-6 of max
    |u| and the tied discs unturned to 1e-3 of the strain (measured 4.8e-8 to 2.2e-7, and
    5e-7 to 2.2e-6 of the strain: the relaxation's tolerance).  With the rotations as
    unknowns of the correction, as before, the exact state had tied discs turned by up to
    0.24 gamma and this read 1e-5 to 3e-4 off.  A square lattice along its axes gets its
    element columns on the lattice's columns too (elements of 0.8, 1.2 and 1.8 diameters
    read 6e-6 to 3e-4 off with uniform columns, which the weights cannot correct)."""
    setup = patch_block(deg, packing=packing, size=size)
    if packing == "square" and deg in (0.0, 90.0):
        assert any("element columns on the lattice's columns" in n
                   for n in setup.system.notes), setup.system.notes
    assert any(n.startswith(("overlap: bridging weights made consistent",
                             "overlap: the bridging weights are consistent as they are"))
               for n in setup.system.notes), setup.system.notes
    err_p, err_n, _ = run_patch(setup, band=0.1)
    assert err_p < 1e-6 and err_n < 1e-6, (err_p, err_n)
    theta = setup.system.sim.discs.theta[setup.system.tied]
    assert np.abs(theta).max() < 1e-3 * np.abs(STRAIN).max(), np.abs(theta).max()


@pytest.mark.parametrize("deg, packing, decimals", [(60.0, "hexagonal", None),
                                                    (30.0, "hexagonal", 6),
                                                    (45.0, "square", 6)])
def test_rotated_zone_gets_element_rows_on_the_lattice_rows(deg, packing, decimals):
    """A rotated rectangular FEM zone whose end runs along rows of the lattice (a hexagonal
    lattice's at 60 and 30 degrees, a square one's diagonals at 45), its corners' rounded
    to micrometres or not, is meshed like the axis-aligned one: its end moved between two
    rows of discs, one row of discs per element row across the overlap, each at its row's
    middle (to the rounding)."""
    setup = patch_block(deg, decimals=decimals, packing=packing)
    assert any("element rows laid on the rows of discs" in n for n in setup.system.notes)
    c, s_ = np.cos(np.radians(deg)), np.sin(np.radians(deg))
    normal = np.array([-s_, c])  # the block's local t axis
    x = setup.sim.discs.x0[setup.system.tied]
    t_discs = np.unique(np.round(x @ normal, 5))
    t_nodes = np.unique(np.round(setup.mesh.nodes @ normal, 5))
    inside = t_discs[(t_discs > t_nodes.min()) & (t_discs < 0.25)]
    levels = t_nodes[t_nodes < 0.25 + 0.03]
    mids = 0.5 * (levels[1:] + levels[:-1])
    assert np.abs(inside[:, None] - mids[None, :]).min(axis=1).max() < 2e-5


def test_patch_test_square_lattice_at_45_degrees_ties_the_rotations():
    """A square lattice at 45 degrees to the overlap with elements of one diameter: with
    the translations tied alone the minimum-norm correction balances every row but has
    bond weights down to -0.45 and an indefinite coupled stiffness (-5.8e-5 of its
    largest eigenvalue), and the plain weights read 7.5e-4 at the discs and 3.0e-3 at the
    nodes.  The tied discs' moments must then balance disc by disc; with their rotations
    tied to the FE field's as well, the moments reach the nodes and the correction is
    stable (bond weights 0.22 to 0.89): uniform strain out to 1e-6 of max |u| (measured
    1.6e-7 and 1.8e-7)."""
    setup = patch_block(45.0, packing="square")
    notes = setup.system.notes
    assert any("rotations follow the FE field's" in n for n in notes), notes
    assert any(n.startswith("overlap: bridging weights made consistent") for n in notes)
    err_p, err_n, _ = run_patch(setup)
    assert err_p < 1e-6 and err_n < 1e-6, (err_p, err_n)
    d, R = setup.system.sim.discs, setup.system.R
    assert np.abs(d.theta[setup.system.tied] - R @ setup.system.fem.u.ravel()).max() < 1e-15


def test_rotation_tie_governs_prescribed_rotations_of_tied_discs():
    """The tie governs a tied disc's rotation even where a condition prescribes it (with
    a zero inverse inertia its row would constrain the FE field, and rows of several such
    discs in one element would make the joint matrix singular; a fix kept in the DEM step
    would reset the rotations every step, against the tie): with
    every tied disc's rotation fixed, the fixes are released with a note, and the
    undamped drifting block keeps its energy (as in the test below), stays bounded and
    keeps its translations and rotations tied."""
    setup = patch_block(45.0, packing="square", damping="none")
    system = setup.system
    assert system.R is not None
    d, fem, t = system.sim.discs, system.fem, system.tied
    d.fix[t, 2] = 1
    d.vpres[t, 2] = 0.0
    fem.v[:] = 1e-3 * np.random.default_rng(1).normal(size=fem.v.shape) + [0.2, -0.1]
    d.v[t] = system.N @ fem.v
    d.omega[t] = system.R @ fem.v.ravel()
    d.v[np.setdiff1d(np.arange(setup.n_real), t)] = [0.2, -0.1]
    d.v[setup.n_real:] = 0.0
    v0 = np.abs(fem.v).max()
    _assert_energy_and_momentum_kept(system, blocks=4, steps=50)
    assert not d.fix[t, 2].any()
    assert any(n.startswith("rotation conditions on tied") for n in system.notes)
    assert np.abs(fem.v).max() < 10 * v0
    assert np.abs(d.v[t] - system.N @ fem.v).max() < 1e-10 * v0
    assert np.abs(d.omega[t] - system.R @ fem.v.ravel()).max() < 1e-10 * np.abs(d.omega[t]).max()


def test_rotation_tie_balances_the_tied_moments_at_equilibrium():
    """With the rotations tied, a tied disc's moment belongs to the nodes (``R^T m``, which
    the unbalanced ratio now counts): in the relaxed patch block it is balanced there
    (measured 2e-11 of the mean bond force, against 1.9e-10 for the nodes' whole
    residual)."""
    setup = patch_block(45.0, packing="square")
    run_patch(setup)
    system = setup.system
    m = (system.R.T @ system.sim.mvec[system.tied]).reshape(-1, 2)
    m[system.fem.fix] = 0.0
    bf = np.linalg.norm(system.sim._bf, axis=1)
    assert np.abs(m).max() < 1e-8 * bf[bf > 0].mean()


def test_rotation_tie_keeps_energy_and_momentum():
    """The 45-degree block, its rotations tied, free and undamped: energy within 1% over
    4000 steps and momentum to round-off, like the translation tie (the rotation rows of
    ``R`` sum to zero over the nodes: the tie's impulses on the nodes have no resultant)."""
    setup = patch_block(45.0, packing="square", damping="none")
    system = setup.system
    assert system.R is not None
    d, fem = system.sim.discs, system.fem
    rng = np.random.default_rng(5)
    fem.v[:] = rng.normal(0.0, 1.0, fem.v.shape) * 1e-3 + [0.2, -0.1]
    d.v[system.tied] = system.N @ fem.v
    d.omega[system.tied] = system.R @ fem.v.ravel()
    d.v[np.setdiff1d(np.arange(setup.n_real), system.tied)] = [0.2, -0.1]
    d.v[setup.n_real:] = 0.0
    _assert_energy_and_momentum_kept(system)


def test_consistent_weights_keep_the_system_elastic_and_conservative():
    """The corrections are elastic (a symmetric stiffness, bond weights positive): the
    inclined block, free and undamped, keeps its energy within 1% over 4000 steps and its
    momentum to round-off, like the aligned one (section 4)."""
    setup = patch_block(30.0, packing="hexagonal", damping="none")
    system = setup.system
    assert system.fem.alpha == 0.0
    assert np.all(system.bond_alpha > 0)
    d, fem = system.sim.discs, system.fem
    rng = np.random.default_rng(3)
    fem.v[:] = rng.normal(0.0, 1.0, fem.v.shape) * 1e-3 + [0.2, -0.1]
    d.v[system.tied] = system.N @ fem.v
    d.v[np.setdiff1d(np.arange(setup.n_real), system.tied)] = [0.2, -0.1]
    d.v[setup.n_real:] = 0.0
    _assert_energy_and_momentum_kept(system)


def _random_block(deg, seed, weighting="linear"):
    """The patch block of :func:`patch_block` with a random packing (radii 0.008 to
    0.014 m, nu = 0.2)."""
    dem = _rotate([[0, 0], [0.4, 0], [0.4, 0.25], [0, 0.25]], deg)
    fem = _rotate([[0, 0.15], [0.4, 0.15], [0.4, 0.4], [0, 0.4]], deg)
    pk = {"kind": "random", "r_min": 0.008, "r_max": 0.014, "seed": seed}
    return demfem(fem, dem, packing=pk, nu=0.2, weighting=weighting), dem, pk


def _rms(e):
    return float(np.sqrt(np.mean(np.sum(e**2, axis=1))))


@pytest.mark.parametrize("deg, seed", [(0.0, 0), (30.0, 1)])
def test_patch_test_random_packing_adds_nothing_to_its_own_scatter(deg, seed):
    """A random packing does not deform affinely under a uniform strain (its own discs
    scatter about it: 1.4% to 2% rms of max |u| here), so the patch test cannot be exact;
    what the overlap must not do is add to that.  The random block (the patch test's, a
    uniform strain on a band 0.05 wide along the outer boundary) is compared with the
    discs alone in the same region with the same band held: the coupled discs' rms
    deviation from the uniform strain must not exceed the discs-alone one by more than a
    quarter (measured 1.05 and 1.10), the FE nodes beyond the overlap must follow it
    better than the discs do (measured 0.26% and 1.2% rms against 1.4% and 2.0%), and
    better than with an unweighted overlap (0.64% and 2.2%)."""
    setup, dem, pk = _random_block(deg, seed)
    _, _, scale = run_patch(setup)
    d, n, X = setup.system.sim.discs, setup.n_real, setup.mesh.nodes
    coupled = _rms(d.u[:n] - d.x0[:n] @ STRAIN.T) / scale
    t_nodes = _rotate(X, -deg)[:, 1] if deg else X[:, 1]
    beyond = t_nodes > 0.25 + 1e-9
    fe = _rms(setup.system.fem.u[beyond] - X[beyond] @ STRAIN.T) / scale
    unweighted, _, _ = _random_block(deg, seed, weighting="none")
    _, _, scale_u = run_patch(unweighted)
    fe_none = _rms(unweighted.system.fem.u[beyond] - X[beyond] @ STRAIN.T) / scale_u
    sub = {"type": "dem", "material": "rock",
           "region": {"polygon": [list(map(float, p)) for p in dem]}, "packing": pk,
           "bonds": {"kn": "auto", "kt": "auto"},
           "damping": {"kind": "local", "coefficient": 0.7},
           "quasi_static": {"tolerance": 1e-9}, "conditions": []}
    alone = build_dem(_model(sub, 0.2), "sub")
    sim, da = alone.sim, alone.sim.discs
    held = ~Region2D(np.asarray(dem)).contains(da.x0, margin=0.05)
    da.fix[held, 2] = 1
    ramp_and_hold(sim, 200 * sim.dt, 200 * sim.dt,
                  prescribed=(np.repeat(held[:, None], 2, 1), da.x0 @ STRAIN.T))
    run_to_equilibrium(sim, 1e-9, max_steps=300_000)
    own = _rms(da.u - da.x0 @ STRAIN.T) / np.abs(da.x0 @ STRAIN.T).max()
    assert coupled < 1.25 * own, (coupled, own)
    assert fe < own, (fe, own)
    assert fe < fe_none, (fe, fe_none)


def test_patch_test_inclined_overlap_lagrange_keeps_the_tie():
    """Whatever the field, the multipliers hold every tied disc on the FE field (gaps at
    round-off) and the relaxed state is in equilibrium."""
    setup = patch_block(30.0)
    _, _, scale = run_patch(setup)
    assert np.abs(setup.system.gaps()).max() < 1e-12 * scale
    assert setup.system.unbalanced_ratio() < 1e-10


def test_patch_test_penalty_error_falls_with_the_penalty():
    """A penalty tie lets the discs part from the FE field by the gap g = f / k_p that
    carries the load share across the weights, so a uniform strain does not pass exactly;
    the error must fall as the penalty kappa rises (kappa = 1, 2, 4; the largest the
    stability bound allows here), the multipliers' limit being exact (aligned block).
    The gaps are largest at the overlap's ends, where k_p ~ alpha (1 - alpha) vanishes:
    a boundary layer, so they fall like kappa^-1/2 there, not like 1 / kappa (measured,
    with the element rows on the disc rows: 2.7%, 1.9%, 1.4% for the gaps and the discs,
    1.4%, 1.1%, 0.8% for the nodes: factors 1.3 to 1.4 per doubling)."""
    errors = []
    for kappa in (1.0, 2.0, 4.0):
        setup = patch_block(0.0, constraint="penalty", penalty=kappa)
        assert setup.system.penalty == kappa  # not lowered: the comparison is clean
        err_p, err_n, scale = run_patch(setup)
        errors.append((np.abs(setup.system.gaps()).max() / scale, err_p, err_n))
    errors = np.array(errors)
    assert np.all(errors[0] > 1e-3)  # a penalty is not a multiplier
    assert np.all(np.diff(errors, axis=0) < 0)
    # close to the boundary layer's kappa^-1/2: at least a factor 1.25 per doubling
    assert np.all(errors[1:] < errors[:-1] / 1.25)


def test_penalty_tie_adds_a_compliance_inversely_proportional_to_the_penalty():
    """In the column the penalty springs k_p = kappa kn 4 alpha (1 - alpha) carry the load
    share from the FEM into the discs in series with the rest: the column is more
    compliant than the homogeneous one (multipliers) by an excess inversely proportional
    to kappa (kappa = 1, 2, 4: halving the excess each time, within 5%)."""
    exact = 0.5 / E
    excess = []
    for kappa in (1.0, 2.0, 4.0):
        setup = solved_column(packing="square", r=0.0125, size=0.025, constraint="penalty",
                              penalty=kappa)
        assert setup.system.penalty == kappa
        excess.append(-top_displacement(setup) / P / exact - 1)
    assert excess[0] > 0
    assert excess[0] / excess[1] == pytest.approx(2.0, rel=0.05)
    assert excess[1] / excess[2] == pytest.approx(2.0, rel=0.05)


# --------------------------------------------------------------------------- 4. conservation


def _free_block(constraint):
    return demfem([[0, 0.15], [0.3, 0.15], [0.3, 0.3], [0, 0.3]],
                  [[0, 0], [0.3, 0], [0.3, 0.2], [0, 0.2]], damping="none",
                  constraint=constraint)


@pytest.mark.parametrize("constraint", ["lagrange", "penalty"])
def test_free_block_keeps_energy_and_momentum(constraint):
    """A free block (no support, no load, no damping: the FEM zone then has none either)
    given a translation plus a smooth velocity field (tied discs on the FE field's): over
    4000 steps the total energy stays within 1% (the kinetic energy uses half-step
    velocities: an O(dt) oscillation, no drift) and the momentum at its initial value to
    round-off (all forces, ties included, are equal and opposite)."""
    setup = _free_block(constraint)
    system = setup.system
    assert system.fem.alpha == 0.0
    d, fem = system.sim.discs, system.fem

    def field(x):
        return np.column_stack([0.3 + 0.5 * np.sin(np.pi * x[:, 1] / 0.3),
                                -0.2 + 0.4 * np.cos(np.pi * x[:, 0] / 0.3)
                                * np.sin(np.pi * x[:, 1] / 0.3)])

    d.v[:] = field(d.x0)
    fem.v[:] = field(setup.mesh.nodes)
    d.v[system.tied] = system.N @ fem.v
    _assert_energy_and_momentum_kept(system)


# --------------------------------------------------------------------------- 5. waves

C_FEM = np.sqrt(E / RHO)  # nu = 0: E' = E
# the square lattice's long-wave speed: a chain of masses m = rho pi r^2 t and springs
# kn = E t at spacing 2 r, c = 2 r sqrt(kn / m) = sqrt(4 E / (pi rho)); the discs' mass
# is that of the disc, not of its square cell, so the lattice is lighter than the
# continuum (pi / 4) and faster by 2 / sqrt(pi)
C_DEM = np.sqrt(4 * E / (np.pi * RHO))


def _pulse_run(weighting="linear", constraint="lagrange", width_diam=10):
    """A column 0.1 m wide: discs in y < 1.5, FEM zone in y > 1.4 (overlap 4 diameters),
    free everywhere, no damping.  A compressive strain pulse (cos^2, ``width_diam``
    diameters long, peak strain 1e-5) travelling down, u = f(y + c t), starts in the
    FEM-only part centred at y = 2.  Returns the initial energy, the energy left in the
    FEM-only part (y > 1.5) once the pulse has passed the overlap, and the peak-velocity
    times at two FE node rows and at two disc rows."""
    r = 0.0125
    setup = demfem([[0, 1.4], [0.1, 1.4], [0.1, 2.5], [0, 2.5]],
                   [[0, 0], [0.1, 0], [0.1, 1.5], [0, 1.5]], damping="none",
                   weighting=weighting, constraint=constraint)
    system = setup.system
    d, fem, X = system.sim.discs, system.fem, setup.mesh.nodes
    w, y0, eps0 = width_diam * 2 * r, 2.0, 1e-5

    def strain(xi):
        z = (xi - y0) / w
        return np.where(np.abs(z) < 0.5, -eps0 * np.cos(np.pi * z) ** 2, 0.0)

    def disp(xi):
        z = np.clip((xi - y0) / w, -0.5, 0.5)
        return -eps0 * w * ((z + 0.5) / 2 + np.sin(2 * np.pi * z) / (4 * np.pi))

    fem.u[:, 1] = disp(X[:, 1])
    fem.v[:, 1] = C_FEM * strain(X[:, 1] - C_FEM * system.dt / 2)  # v at t = -dt/2
    e0 = system.total_energy()
    nodes_only = X[:, 1] > 1.5 + 1e-9
    elems_only = np.all(X[setup.mesh.elements][:, :, 1] > 1.5 - 1e-9, axis=1)

    def fem_only_energy():
        ue = fem.u[setup.mesh.elements[elems_only]].reshape(int(elems_only.sum()), -1)
        return (0.5 * np.sum(fem.mass[nodes_only, None] * fem.v[nodes_only] ** 2)
                + 0.5 * np.einsum("ei,eij,ej->", ue, fem.Ke[elems_only], ue))

    n = setup.n_real
    probes = {"f1": np.flatnonzero(np.abs(X[:, 1] - 1.9) < 1e-9),
              "f2": np.flatnonzero(np.abs(X[:, 1] - 1.6) < 1e-9),
              "d1": np.flatnonzero(np.abs(d.x0[:n, 1] - 1.0125) < 1e-9),
              "d2": np.flatnonzero(np.abs(d.x0[:n, 1] - 0.5125) < 1e-9)}
    hist = {k: [] for k in probes}
    t, left = [], []
    t_passed = (y0 + 0.7 * w - 1.4) / C_FEM  # the pulse's tail is past the overlap
    t_end = 3.2e-4  # before the reflection off the free base comes back up
    while system.time < t_end:
        system.step(1)
        t.append(system.time)
        for k, ids in probes.items():
            v = d.v[ids, 1] if k[0] == "d" else fem.v[ids, 1]
            hist[k].append(-v.mean())
        if system.time > t_passed and system.steps % 10 == 0:
            left.append(fem_only_energy())
    t = np.array(t)

    def peak(v):
        v = np.array(v)
        i = int(np.argmax(v))
        a, b, c = v[i - 1], v[i], v[i + 1]
        return t[i] + 0.5 * (a - c) / (a - 2 * b + c) * system.dt

    times = {k: peak(h) for k, h in hist.items()}
    return e0, np.array(left), times


@functools.cache
def pulse(weighting="linear", constraint="lagrange"):
    return _pulse_run(weighting, constraint)


@pytest.mark.parametrize("constraint", ["lagrange", "penalty"])
def test_pulse_crosses_into_the_discs_without_reflection(constraint):
    """The pulse (10 diameters long) leaves the FEM zone: what stays behind in the FEM-only
    part is the reflected energy.  An abrupt interface between the FEM (impedance
    sqrt(E rho)) and the lighter lattice (sqrt(E rho pi / 4)) would reflect
    ((1 - z) / (1 + z))^2 = 0.36% (z = sqrt(pi / 4)); the graded overlap must not add
    much to that: under 1%."""
    e0, left, _ = pulse("linear", constraint)
    assert left.size > 5
    assert left.max() / e0 < 0.01


def test_unweighted_overlap_reflects_the_pulse():
    """Unweighted, the overlap is twice as stiff and twice as heavy (an impedance twice the
    FEM's over 4 diameters): it reflects a good part of the pulse, over 10%."""
    e0, left, _ = pulse("none", "lagrange")
    assert left.max() / e0 > 0.1


def test_pulse_travels_at_the_wave_speed_of_each_part():
    """Peak-velocity times at two FE node rows (y = 1.9, 1.6) and two disc rows (1.0125,
    0.5125) give the speeds: the FEM's sqrt(E / rho) and the lattice's sqrt(4 E / (pi
    rho)), within 2% (a pulse of 10 diameters is slowed by the dispersion of both grids,
    about 1.4%)."""
    _, _, times = pulse("linear", "lagrange")
    c_f = 0.3 / (times["f2"] - times["f1"])
    c_d = 0.5 / (times["d2"] - times["d1"])
    assert c_f == pytest.approx(C_FEM, rel=0.02)
    assert c_d == pytest.approx(C_DEM, rel=0.02)


# --------------------------------------------------------------------------- 6. round trip


def _round_trip_column(top_condition, constraint):
    conditions = [{"on": "base", "displacement": [0.0, 0.0]}]
    if top_condition:
        conditions.append(top_condition)
    return demfem([[0, 0.35], [0.5, 0.35], [0.5, 0.5], [0, 0.5]],
                  [[0, 0], [0.5, 0], [0.5, 0.45], [0, 0.45]],
                  fem_names=["fem_end", "fright", "top", "fleft"],
                  dem_names=["base", "dright", "dem_end", "dleft"],
                  conditions=conditions, constraint=constraint, tol=1e-9)


@pytest.mark.parametrize("constraint", ["lagrange", "penalty"])
def test_reactions_of_a_displacement_give_it_back_as_loads(constraint):
    """Push the top FE nodes down by delta (u_y only), relax, read the reactions (minus the
    nodes' residual K u - f on the prescribed components); on a fresh build apply them as
    nodal loads: the top comes back to delta, within 1e-4 (both ties: the round trip
    holds whatever the tie's own compliance).  With multipliers the total reaction is the
    homogeneous column's E W delta / H (the compliance test, from the other side)."""
    delta = -5.0e-6
    first = _round_trip_column({"on": "top", "displacement": [None, delta]}, constraint)
    run_demfem(first)
    fem = first.system.fem
    top = first.fem_edges["top"]
    reaction = fem.internal_forces() - fem.f_ext - fem.f_add
    if constraint == "lagrange":
        assert reaction[top, 1].sum() == pytest.approx(E * 0.5 * delta / 0.5, rel=5e-4)
    second = _round_trip_column(None, constraint)
    second.system.fem.f_ext[top] = reaction[top]
    run_demfem(second)
    u = second.system.fem.u[top]
    assert np.abs(u[:, 1] - delta).max() < 1e-4 * abs(delta)
    assert np.abs(u[:, 0]).max() < 1e-4 * abs(delta)


# --------------------------------------------------------------------------- protocol


def test_equilibrium_does_not_depend_on_the_protocol():
    """Linear elasticity has one equilibrium whatever the path: shearing the column (the
    discs' base moved sideways by 1e-6 m, the FE top held) must end in the same state
    whether the displacement is applied at once and relaxed (``quasi_static.tolerance``)
    or ramped over 2000 steps and then relaxed."""
    conditions = [{"on": "base", "displacement": [1.0e-6, 0.0]},
                  {"on": "top", "displacement": [0.0, 0.0]}]

    def build():
        return demfem([[0, 0.35], [0.5, 0.35], [0.5, 0.5], [0, 0.5]],
                      [[0, 0], [0.5, 0], [0.5, 0.45], [0, 0.45]],
                      fem_names=["fem_end", "fright", "top", "fleft"],
                      dem_names=["base", "dright", "dem_end", "dleft"],
                      conditions=conditions, tol=1e-8)

    at_once, ramped = build(), build()
    at_once.system.prescribe(at_once.prescribed, 0.0)  # what quasi_static.tolerance does
    n_ramp = 2000
    ramp_and_hold(ramped.system, n_ramp * ramped.system.dt, n_ramp * ramped.system.dt,
                  prescribed=ramped.prescribed)
    for s in (at_once, ramped):  # the same relaxation for both, 30000 steps in all
        s.system.step(30_000 - s.system.steps)
    assert ramped.system.unbalanced_ratio() < 1e-6
    mid = 0.2125  # a row of discs half-way up: u_x about 0.6e-6 m in simple shear
    u1 = [s.sim.discs.u[:s.n_real][np.abs(s.sim.discs.x0[:s.n_real, 1] - mid) < 1e-9, 0].mean()
          for s in (at_once, ramped)]
    assert u1[1] > 3e-7  # the ramped column shears
    assert u1[0] == pytest.approx(u1[1], rel=1e-3)


def _assert_energy_and_momentum_kept(system, blocks: int = 40, steps: int = 100):
    """Undamped: the total energy stays within 1% and the momentum to 1e-10 over
    ``blocks`` x ``steps`` steps from the state set up by the caller."""
    p0 = system.momentum().copy()
    system.step(1)
    e0 = system.total_energy()
    energy, momentum = [], []
    for _ in range(blocks):
        system.step(steps)
        energy.append(system.total_energy())
        momentum.append(system.momentum().copy())
    assert np.abs(np.array(energy) / e0 - 1).max() < 0.01
    assert np.abs(np.array(momentum) - p0).max() < 1e-10 * np.abs(p0).max()
