"""Elastic tunnel: DEM-only boxes of 5a to 15a against the coupled BEM/DEM-FEM model.

The problem is the coupled ``tunnel`` model (a circular opening of radius ``a = 2 m`` in an
elastic rock, E = 10 GPa, nu = 0.2, plane strain, under the in-situ stress
``s_xx = -5 MPa``, ``s_yy = -10 MPa``, excavated by releasing the support of the removed
discs).  The induced radial displacement of the wall discs is compared with Kirsch's
solution.  Two ways to model the rock mass around the opening are timed:

``box``
    Bonded discs only, in a square box of side ``L`` centred on the opening ("a box of
    5a" means ``L = 5 a``, the side length, so its edge lies ``2.5 a`` from the centre).
    The discs are the coupled model's: the same hexagonal lattice (same radius, a lattice
    point at the opening's centre as the coupled builder puts it, and the opening cut as it
    cuts it, :func:`bemdem.demfem.insitu.wall_offset`, so that the wall discs are the
    same), the bond stiffnesses
    ``kn``, ``kt`` of :func:`bemdem.dem.calibrate.lattice_calibration`, unbreakable bonds,
    the same local damping and the same equilibrium ratio.  The in-situ stress ``sigma_0``
    is installed as in the coupled model (:func:`bemdem.demfem.insitu.prestrain_bonds`,
    every bond loaded with the affine pre-strain ``D^-1 sigma_0``).  The discs of the outer
    rows then miss their outside neighbours: each is held by the opposite of the resultant
    force (and moment) of its pre-strained bonds, the traction ``sigma_0 n`` of the rock
    outside lumped on the edge discs, as dead loads that stay constant while the box
    deforms (``Simulation.f_add``, unscaled; the moments in ``Discs.m_ext`` at load 1).
    The opening is excavated (:func:`bemdem.demfem.insitu.excavate`); the removed discs'
    pre-strain forces on the wall become a held support load; the box is relaxed at full
    support (this only takes up the cut bonds' moments: the largest displacement it makes
    is reported as ``install_um``), that state becomes the reference (as
    :func:`bemdem.demfem.insitu.rebase` does), and the support is then released in one go
    and the box relaxed to equilibrium again.  Held by dead loads alone the box would
    float, and its rigid rotation is unstable: the DEM is geometrically exact, the bonds'
    pre-stress turns with the discs while the dead loads do not, so that a rotation by
    ``theta`` releases ``theta^2 / 2 |tr sigma_0| A t`` of the loads' potential (for
    compressive ``sigma_0``).  Unpinned, the 5a box rotated away (max |u| of metres after
    2e5 steps).  The box is therefore pinned as the symmetry of the problem allows
    (``s_xy = 0``): ``u_y = 0`` at the edge discs nearest the x axis, ``u_x = 0`` at those
    nearest the y axis; their reactions are reported (``pin_reaction``, against the largest
    edge load: 0.2% for the 10a box at ratio 1e-7, up to 9% at 1e-5, short of equilibrium).  The
    mean displacement of the edge discs (``translation_um``) is still subtracted before the
    wall is measured (a rigid rotation about the centre has no radial component).

``coupled``
    The coupled model itself (infinite BEM, FEM overlap, the DEM annulus to 2.2 a), built
    and run in process with :func:`bemdem.runner.staged.run_stages`, its support released in
    the model's stages.  The model is the built-in ``tunnel`` example when there is one,
    else the copy below (``--model`` picks another file); everything the boxes need
    (material, stress, radius, lattice origin, opening, damping, tolerance) is read from it.

Figures (one row per model)
---------------------------
particles : discs after the excavation (the coupled row also counts, in the notes, its FE
    nodes and BEM elements)
steps : explicit steps of the whole run (installation at full support plus the release)
seconds : wall time of the whole build and solve (packing, bonding, pre-strain, all
    relaxations; for the coupled model also meshing, BEM assembly and the coupling
    iterations).  numba kernels are compiled and loaded before the first timing.  The
    machine is shared: each row gives the one-minute load average before it ran; read
    the times as +-20% at best when it is above the number of threads.  With numba's
    default of one thread per core, a busy core makes the parallel kernels far slower
    (16 times for the fixed 5a box beside one other busy process): on a shared machine
    use ``--threads 1``
wall_error : ``max |u_r - u_K| / max |u_K|`` over the wall discs
    (:func:`bemdem.runner.opening.wall_error`)
crown_err, springline_err : relative error of the mean ``u_r`` of the wall discs within 8
    degrees of the crown and invert (90, 270), and of the two springlines (0, 180),
    against Kirsch's mean at the same discs.  The springline value is small (K0 = 0.5), so
    its relative error is large for every model

The speed ratio is the box's wall time over the coupled model's, for the smallest box
whose wall error is at most the coupled model's (the issue asks for a factor of at least
10 against the largest box when the coupled model reaches its accuracy).

Usage
-----
``python benchmarks/tunnel_full_dem.py [--sizes 5 7.5 10 12.5 15] [--coupled-only |
--boxes-only] [--fixed] [--ratio R] [--threads N] [--json FILE]``

``--fixed`` adds a box of the smallest size with its edge discs fixed instead of loaded
(the other classic truncation, stiff where the loaded box is soft); ``--ratio`` overrides
the equilibrium ratio of the boxes (to check that the error does not come from stopping
early).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

import numba
import numpy as np

from bemdem.dem.bonds import Bonds, ContactLaw
from bemdem.dem.calibrate import lattice_calibration
from bemdem.dem.driver import run_to_equilibrium
from bemdem.dem.packing import Region2D, hexagonal_lattice
from bemdem.dem.simulation import Damping, Simulation
from bemdem.dem.state import Discs
from bemdem.demfem.insitu import affine_bond_forces, excavate, prestrain_bonds, strain_of
from bemdem.elastic import Elastic

try:
    from bemdem.demfem.insitu import wall_offset
except ImportError:  # older bemdem: the discs are cut at the opening's boundary
    wall_offset = None
from bemdem.model.load import load_model
from bemdem.runner.opening import kirsch_wall, points_at_angles, wall_displacements, wall_error

#: the coupled model, used when there is no built-in ``tunnel`` example
TUNNEL_YAML = """\
name: tunnel
plane: strain
materials:
  rock: {E: 1.0e10, nu: 0.2, density: 2600.0}
insitu_stress: {sxx: -5.0e6, syy: -1.0e7, sxy: 0.0}
subdomains:
  far:
    type: bem
    region: infinite
    material: rock
    boundary:
      - circle: {center: [0, 0], radius: 6.0}
        name: joint
        element: linear
        size: 0.4
  near:
    type: dem_fem
    material: rock
    fem:
      boundary: {annulus: {center: [0, 0], inner: 3.6, outer: 6.0}, names: [fem_end, joint]}
      size: 0.4
    dem:
      region: {annulus: {center: [0, 0], inner: 0.0, outer: 4.4}, names: [centre, dem_end]}
      packing: {kind: hexagonal, radius: 0.1}
    excavation: {circle: {center: [0, 0], radius: 2.0}, stages: [1.0, 0.5, 0.0]}
    quasi_static: {tolerance: 1.0e-5}
interfaces: [{between: [far, near], on: joint}]
output: {vtk: false, figures: false}
"""

WINDOW_DEG = 8.0
COLUMNS = ("model", "L/a", "particles", "steps", "seconds", "wall_error", "crown_err",
           "springline_err", "install_um", "load_avg")


def load_tunnel(source: str | None, overrides):
    """The coupled model: ``source``, else the built-in ``tunnel`` example, else the copy."""
    if source is not None:
        return load_model(source, overrides)
    try:
        return load_model("tunnel", overrides)
    except Exception:  # no such example (yet)
        path = Path(tempfile.mkdtemp(prefix="tunnel_full_dem_")) / "tunnel.yaml"
        path.write_text(TUNNEL_YAML)
        return load_model(path, overrides)


def problem_of(model) -> dict:
    """Everything the boxes take from the coupled model."""
    names = [n for n, s in model.subdomains.items()
             if s.type == "dem_fem" and s.excavation is not None]
    if len(names) != 1:
        raise SystemExit("the model needs exactly one dem_fem subdomain with an excavation")
    name = names[0]
    spec = model.subdomains[name]
    if spec.dem.packing.kind != "hexagonal" or spec.excavation.circle is None:
        raise SystemExit("the boxes need a hexagonal packing and a circular opening")
    mat = model.materials[spec.material]
    r = float(spec.dem.packing.radius)
    s0 = model.insitu_stress
    qs = spec.quasi_static
    return {
        "name": name, "E": float(mat.E), "nu": float(mat.nu), "density": float(mat.density),
        "plane": model.plane, "thickness": float(model.thickness), "radius": r,
        # the coupled builder puts a lattice point at the opening's centre
        "origin": tuple(float(v) for v in spec.excavation.circle.center),
        "center": np.asarray(spec.excavation.circle.center, float),
        "a": float(spec.excavation.circle.radius),
        "insitu": np.array([float(s0.sxx), float(s0.syy), float(s0.sxy)]),
        "damping": (spec.dem.damping.kind, float(spec.dem.damping.coefficient)),
        "ratio": float(qs.tolerance) if qs.tolerance is not None else 1e-5,
        "max_steps": int(qs.max_steps),
        "tolerance": (float(spec.dem.bonds.tolerance) if spec.dem.bonds.tolerance is not None
                      else 0.05 * r),
    }


def measure(x, u, wall, p) -> dict:
    """Wall error and the crown / springline errors of displacements ``u`` at ``x``."""
    xw, c = x[wall], p["center"]
    ur = wall_displacements(xw, u[wall], c)
    uk = kirsch_wall(xw, c, p["a"], p["insitu"], p["E"], p["nu"], p["plane"])
    sel = points_at_angles(xw, c, [0.0, 90.0, 180.0, 270.0], WINDOW_DEG)
    spring = np.concatenate([sel[0], sel[2]])
    crown = np.concatenate([sel[1], sel[3]])
    return {"wall_error": wall_error(ur, uk),
            "crown_err": float(ur[crown].mean() / uk[crown].mean() - 1),
            "springline_err": float(ur[spring].mean() / uk[spring].mean() - 1),
            "wall_discs": int(len(wall)),
            "ur_crown_mm": float(1e3 * ur[crown].mean()),
            "uk_crown_mm": float(1e3 * uk[crown].mean()),
            "ur_spring_mm": float(1e3 * ur[spring].mean()),
            "uk_spring_mm": float(1e3 * uk[spring].mean())}


def _rebase(sim: Simulation) -> float:
    """The DEM half of :func:`bemdem.demfem.insitu.rebase`."""
    d = sim.discs
    moved = float(np.abs(d.u).max(initial=0.0))
    d.x0 = np.ascontiguousarray(d.x0 + d.u)
    for arr in (d.u, d.v, d.theta, d.omega, sim.work):
        arr[:] = 0.0
    return moved


def box(size: float, p: dict, fixed: bool = False, ratio: float | None = None,
        max_steps: int | None = None) -> dict:
    """Build and solve the DEM-only box of side ``size * a``; see the module docstring."""
    t0 = time.perf_counter()
    a, r, c = p["a"], p["radius"], p["center"]
    half = 0.5 * size * a
    region = Region2D.rectangle(c[0] - half, c[1] - half, c[0] + half, c[1] + half)
    pk = hexagonal_lattice(region, r, origin=p["origin"])
    pos, radii = pk.positions, pk.radii
    cal = lattice_calibration("hexagonal", p["E"], p["nu"], p["thickness"], p["plane"])
    bonds = Bonds.from_packing(pos, radii, cal.kn, cal.kt, p["tolerance"])
    strain0 = strain_of(p["insitu"], Elastic(p["E"], p["nu"], p["plane"]))
    prestrain_bonds(pos, bonds, strain0)
    n = len(pos)
    # resultant of the pre-strained bonds on each disc: nil inside, the missing outside
    # rock's traction on the outer rows
    f = affine_bond_forces(pos, bonds.i, bonds.j, bonds.kn, bonds.kt, strain0)
    res = np.zeros((n, 2))
    np.add.at(res, bonds.i, f)
    np.add.at(res, bonds.j, -f)
    lever = 0.5 * np.linalg.norm(pos[bonds.j] - pos[bonds.i], axis=1)  # l_i = l_j, equal radii
    mom = np.zeros(n)
    np.add.at(mom, bonds.i, lever * bonds.ft)
    np.add.at(mom, bonds.j, lever * bonds.ft)
    coord = np.bincount(bonds.i, minlength=n) + np.bincount(bonds.j, minlength=n)
    edge = coord < 6  # before the excavation only the outer rows miss neighbours
    scale = np.abs(f).max()
    inner_residual = float(np.abs(res[~edge]).max(initial=0.0) / scale)

    opening = Region2D.annulus(tuple(c), 0.0, a)
    offset = 0.0
    if wall_offset is not None:  # cut as the coupled builder does
        offset = wall_offset(pos, bonds, opening, 2.0 * r)
        keep, kept, wall, support = excavate(pos, radii, bonds, opening, strain0,
                                             offset=offset)
    else:
        keep, kept, wall, support = excavate(pos, radii, bonds, opening, strain0)
    discs = Discs.from_packing(pos[keep], radii[keep], p["density"], p["thickness"])
    law = ContactLaw(cal.kn, cal.kt)  # infinite strengths: the bonds never break
    sim = Simulation(discs, kept, law, Damping(*p["damping"]))
    outer = edge[keep]
    pins = np.zeros(0, dtype=np.int64)
    if fixed:
        discs.fix[outer, :2] = 1
    else:
        sim.f_add[outer] = -res[keep][outer]
        discs.m_ext[outer] = -mom[keep][outer]
        # dead loads make the floating box's rigid rotation unstable (a rotation by theta
        # releases theta^2 / 2 |tr sigma_0| A t of their potential): pin u_y of the edge
        # discs nearest the x axis, u_x of those nearest the y axis (zero by symmetry)
        x = discs.x0 - c
        ids = np.flatnonzero(outer)
        pins = np.array([ids[np.argmin(np.hypot(x[ids, 0] - sx * half, x[ids, 1] - sy * half))]
                         for sx, sy in ((1, 0), (-1, 0), (0, 1), (0, -1))])
        discs.fix[pins[:2], 1] = 1
        discs.fix[pins[2:], 0] = 1
    sim.f_add[wall] += support
    tol = p["ratio"] if ratio is None else ratio
    cap = p["max_steps"] if max_steps is None else max_steps
    run_to_equilibrium(sim, tol, max_steps=cap)
    install_steps = sim.steps
    moved = _rebase(sim)
    sim.f_add[wall] -= support
    hist = run_to_equilibrium(sim, tol, max_steps=cap)
    seconds = time.perf_counter() - t0
    pin_reaction = 0.0
    if pins.size:  # reactions of the pins against the largest edge load
        b = sim._bf
        tot = sim.f_add.copy()
        np.add.at(tot, kept.i, b)
        np.add.at(tot, kept.j, -b)
        react = np.concatenate([tot[pins[:2], 1], tot[pins[2:], 0]])
        pin_reaction = float(np.abs(react).max() / np.abs(sim.f_add[outer]).max())
    u = discs.u - (0.0 if fixed else discs.u[outer].mean(axis=0))
    out = {"model": "box-fixed" if fixed else "box", "L/a": size, "particles": discs.n,
           "bonds": kept.n, "steps": sim.steps, "install_steps": install_steps,
           "seconds": seconds, "install_um": 1e6 * moved,
           "translation_um": 0.0 if fixed else float(1e6 * np.linalg.norm(
               discs.u[outer].mean(axis=0))),
           "edge_discs": int(outer.sum()), "inner_residual": inner_residual,
           "pin_reaction": pin_reaction, "cut_offset_mm": 1e3 * offset,
           "final_ratio": float(hist.rows[-1]["unbalanced_ratio"]), "ratio": tol}
    out.update(measure(discs.x0, u, wall, p))
    return out


def coupled(model, p: dict, out_dir: Path, label: str = "coupled") -> dict:
    """Build and run the coupled model in process (as ``bemdem run`` does)."""
    from bemdem.model.build import build_dems, build_regions
    from bemdem.runner.build import interface_divisions
    from bemdem.runner.coupled import build_partners
    from bemdem.runner.staged import StageLoop, run_stages

    t0 = time.perf_counter()
    regions = build_regions(model)
    dems = build_dems(model, interface_divisions(model, regions))
    setup = dems[p["name"]]
    partners, ifaces = build_partners(model, regions, dems)
    res = run_stages(StageLoop(model, p["name"], setup, partners, ifaces))
    seconds = time.perf_counter() - t0
    d, n = setup.system.sim.discs, setup.n_real
    steps = int(res["install"]["steps"]) + sum(int(s["steps"]) for s in res["stages"])
    out = {"model": label, "L/a": None, "particles": n, "steps": steps,
           "seconds": seconds, "install_um": 1e6 * float(res["install"]["max_displacement"]),
           "fe_nodes": int(setup.mesh.nodes.shape[0]),
           "bem_elements": int(sum(reg.mesh.n_elements for reg in regions.values())),
           "iterations": [int(s.get("iterations", 0)) for s in res["stages"]],
           "converged": all(bool(s.get("converged")) for s in res["stages"])}
    out.update(measure(d.x0[:n], d.u[:n], setup.excavation.wall, p))
    return out


def warm_up(p: dict) -> None:
    """Compile / load the DEM kernels (numba's cache) outside the timings."""
    q = dict(p, max_steps=200)
    try:
        box(2.5, q, max_steps=200)
    except Exception:  # the tiny box need not reach equilibrium
        pass


def fmt(row: dict) -> str:
    vals = []
    for c in COLUMNS:
        v = row.get(c)
        if v is None:
            vals.append("-")
        elif c in ("wall_error", "crown_err", "springline_err"):
            vals.append(f"{v:+.4f}" if c != "wall_error" else f"{v:.4f}")
        elif c in ("seconds", "load_avg", "install_um"):
            vals.append(f"{v:.2f}")
        elif c == "L/a":
            vals.append(f"{v:g}")
        else:
            vals.append(str(v))
    return " ".join(f"{v:>14}" for v in vals)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=float, nargs="+", default=[5, 7.5, 10, 12.5, 15],
                    help="box sides in opening radii a (default 5 7.5 10 12.5 15)")
    g = ap.add_mutually_exclusive_group()
    g.add_argument("--coupled-only", action="store_true")
    g.add_argument("--boxes-only", action="store_true")
    ap.add_argument("--fixed", action="store_true",
                    help="also a box of the smallest size with its edge discs fixed")
    ap.add_argument("--ratio", type=float, default=None,
                    help="equilibrium ratio of the boxes (default: the coupled model's)")
    ap.add_argument("--model", default=None, help="coupled model file (default: tunnel)")
    ap.add_argument("--set", dest="overrides", action="append", default=[],
                    metavar="KEY=VALUE", help="override a value of the coupled model")
    ap.add_argument("--threads", type=int, default=None,
                    help="numba threads (default: numba's, usually all cores)")
    ap.add_argument("--json", type=Path, default=None, help="write the rows to this file")
    args = ap.parse_args(argv)
    if args.threads:
        numba.set_num_threads(args.threads)
    model = load_tunnel(args.model, args.overrides)
    p = problem_of(model)
    print(f"a = {p['a']:g} m, disc radius {p['radius']:g} m, E = {p['E']:.3g} Pa, "
          f"nu = {p['nu']:g}, in-situ {p['insitu'].tolist()} Pa, equilibrium ratio "
          f"{p['ratio']:g}; numba threads {numba.get_num_threads()}, {os.cpu_count()} cpus",
          flush=True)
    warm_up(p)
    print(" ".join(f"{c:>14}" for c in COLUMNS), flush=True)
    rows = []

    def run(fn, *a, **k):
        la = os.getloadavg()[0]
        row = fn(*a, **k)
        row["load_avg"] = la
        rows.append(row)
        print(fmt(row), flush=True)
        if args.json:  # after every row, so that a failure later keeps what was measured
            args.json.write_text(json.dumps(rows, indent=1, default=float))
        return row

    if not args.coupled_only:
        for s in args.sizes:
            run(box, s, p, ratio=args.ratio)
        if args.fixed:
            run(box, min(args.sizes), p, fixed=True, ratio=args.ratio)
    if not args.boxes_only:
        # the boxes release the support in one go: so does the first coupled row
        # (iterated to eq. 24, and with the BEM condensed into the explicit loop); the
        # model's own stages follow
        one = ["subdomains.{}.excavation.stages=[1.0, 0.0]".format(p["name"])]
        variants = [("coupled", load_tunnel(args.model, [*args.overrides, *one])),
                    ("condensed", load_tunnel(args.model, [*args.overrides, *one,
                                                           "coupling.mode=condensed"])),
                    ("coupled-staged", model)]
        for label, m in variants:
            with tempfile.TemporaryDirectory(prefix="tunnel_coupled_") as tmp:
                run(coupled, m, p, Path(tmp), label)
    for row in rows:
        extra = {k: v for k, v in row.items() if k not in COLUMNS}
        print(f"  {row['model']} {row['L/a'] if row['L/a'] is not None else ''}: "
              + ", ".join(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}"
                          for k, v in extra.items()))
    cp = next((r for r in rows if r["model"] == "coupled"), None)
    fast = min((r for r in rows if r["model"] in ("coupled", "condensed")),
               key=lambda r: r["seconds"], default=None)
    boxes = [r for r in rows if r["model"] == "box"]
    if cp and boxes:
        good = [b for b in boxes if b["wall_error"] <= cp["wall_error"]]
        if good:
            b = min(good, key=lambda r: r["L/a"])
            print(f"smallest box as accurate as the coupled model: L = {b['L/a']:g} a, "
                  f"{b['seconds']:.1f} s against {cp['seconds']:.1f} s: ratio "
                  f"{b['seconds'] / cp['seconds']:.1f}")
        else:
            print(f"no box reaches the coupled model's wall error {cp['wall_error']:.4f}")
        big = max(boxes, key=lambda r: r["L/a"])
        for r in (cp, fast):
            verdict = "reaches" if r["wall_error"] <= big["wall_error"] else "does not reach"
            print(f"largest box L = {big['L/a']:g} a: wall error {big['wall_error']:.4f}, "
                  f"{big['seconds']:.1f} s; {r['model']} {verdict} its accuracy "
                  f"({r['wall_error']:.4f}) in {r['seconds']:.1f} s, time ratio "
                  f"{big['seconds'] / r['seconds']:.1f}")


if __name__ == "__main__":
    sys.exit(main())
