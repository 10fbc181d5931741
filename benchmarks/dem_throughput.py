"""DEM throughput on workload B of ``shared/bench/peers/README.md`` (the 2D bonded sheet).

N = n^2 discs of R = 0.0125 m on a square lattice of spacing d = 2R(1 - 1e-5), every
lattice pair bonded (unbreakable; 2 n (n - 1) bonds), each bond starting compressed by the
lattice overlap delta = 2R 1e-5 (25 N, as the peers' contacts), m = 4/3 pi R^3 2700 kg/m^3
(0.0221 kg) and I = 0.4 m R^2 as the peers' spheres, four walls overlapping the outer rows
by delta, the top wall moving down at 0.05 m/s, no gravity, kn = 1e8 N/m, kt = 0.3 kn,
mu = 0.5, dt = 2e-6 s, skin 0.1 R, local damping 0.2.  Timing covers the steps only, after
one warm-up step (and a few untimed calibration runs that pick the step count).

Prints the peers' columns ``code N contacts steps seconds particle_steps_per_s
contact_steps_per_s other_cpu_pct`` with ``code`` = bemdem (one thread) and bemdem-all (all
cores); other_cpu_pct is the CPU used by other processes during the timed steps in % of one
core (``/proc/stat`` busy time minus this process's CPU time, as ``run_peers.sh`` does).

``--peers`` runs the peers' ``run_peers.sh`` (workload B, LIGGGHTS only; ``--peers-all`` adds
Yade) in the same invocation, alternating with bemdem (bemdem, peers, bemdem, peers, ...,
bemdem), and prints the medians and bemdem's ratio to the fastest peer.  Without it the
ratios are against the peers' published medians (another invocation).
Run: ``python benchmarks/dem_throughput.py [--peers | --peers-all] [--repeats 2]
[--n 100 316] [--seconds 10]``.
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numba
import numpy as np

from bemdem.dem.bonds import Bonds, ContactLaw
from bemdem.dem.simulation import Damping, Simulation, Wall
from bemdem.dem.state import Discs

R = 0.0125
MASS = 4.0 / 3.0 * np.pi * R**3 * 2700.0  # 0.02209 kg, the peers' sphere mass
KN = 1e8
DT = 2e-6
V_TOP = 0.05

PEERS_DIR = Path(__file__).resolve().parents[2] / "shared" / "bench" / "peers"
# run_peers.sh's workload B step counts (n = 100, 316), chosen there for 10-15 s per run
PEER_STEPS = {
    ("liggghts", "hooke"): {100: 11000, 316: 1000},
    ("yade", "coh"): {100: 2400, 316: 160},
    ("yade", "frict"): {100: 3200, 316: 180},
}
# the same, as particle-steps/s (published medians), to size runs for other n
PEER_RATE = {("liggghts", "hooke"): 9e6, ("yade", "coh"): 1.5e6, ("yade", "frict"): 2e6}
# published medians of workload B (README "Measured (2026-12-13, this machine)", another
# invocation): code -> N -> (contacts, particle_steps_per_s, contact_steps_per_s)
PUBLISHED = {
    "yade-coh": {10000: (19800, 2.14e6, 4.2e6), 99856: (199080, 1.21e6, 2.4e6)},
    "yade-frict": {10000: (19776, 3.03e6, 6.0e6), 99856: (199080, 1.57e6, 3.1e6)},
    "liggghts-hooke": {10000: (19800, 9.5e6, 1.9e7), 99856: (199080, 8.7e6, 1.7e7)},
}
CLEAN_PCT = 10  # other_cpu_pct above this: something else ran (run_peers.sh's README)
COLUMNS = ("code", "N", "contacts", "steps", "seconds", "particle_steps_per_s",
           "contact_steps_per_s", "other_cpu_pct")


def sheet(n: int) -> Simulation:
    d = 2 * R * (1 - 1e-5)
    delta = 2 * R * 1e-5
    g = (np.arange(n) + 0.5) * d
    x, y = np.meshgrid(g, g, indexing="ij")
    pos = np.column_stack([x.ravel(), y.ravel()])
    idx = np.arange(n * n).reshape(n, n)
    pairs = np.vstack([np.column_stack([idx[:-1, :].ravel(), idx[1:, :].ravel()]),
                       np.column_stack([idx[:, :-1].ravel(), idx[:, 1:].ravel()])])
    m = np.full(n * n, MASS)
    discs = Discs(pos, np.full(n * n, R), m, 0.4 * m * R**2, thickness=2 * R)
    law = ContactLaw(kn=KN, kt=0.3 * KN, friction=0.5)
    bonds = Bonds.between(pos, pairs, law.kn, law.kt)
    # Rest length at touching (2R), not at the lattice spacing: every bond starts with the
    # lattice overlap delta, i.e. 25 N of compression, like the peers' contacts (Yade's
    # bonds and LIGGGHTS's hooke pairs), which balances the walls' 25 N on the outer rows.
    bonds.d0[:] = 2 * R
    wlo = 0.5 * d - R + delta
    whi = 0.5 * d + (n - 1) * d + R - delta
    walls = [Wall((wlo, 0.0), (1.0, 0.0)), Wall((whi, 0.0), (-1.0, 0.0)),
             Wall((0.0, wlo), (0.0, 1.0)), Wall((0.0, whi), (0.0, -1.0), (0.0, -V_TOP))]
    return Simulation(discs, bonds, law, Damping("local", 0.2), walls, dt=DT,
                      skin=0.1 * R)


def _stat_busy() -> float:
    """Busy CPU seconds of the whole machine (user nice system irq softirq steal)."""
    with open("/proc/stat") as f:
        fields = f.readline().split()
    ticks = sum(int(v) for v in fields[1:4] + fields[6:9])
    return ticks / os.sysconf("SC_CLK_TCK")


def overlapping(sim: Simulation) -> int:
    """Particle-particle pairs (bonded or not) whose discs overlap now."""
    pos = sim.discs.positions
    r = sim.discs.radius
    count = 0
    for i, j in ((sim.bonds.i, sim.bonds.j), (sim._ci, sim._cj)):
        dist = np.linalg.norm(pos[j] - pos[i], axis=1)
        count += int(np.count_nonzero(dist < r[i] + r[j]))
    return count


def measure(n: int, threads: int, seconds: float) -> dict:
    numba.set_num_threads(threads)
    sim = sheet(n)
    sim.step(1)
    steps = 20
    while True:
        t0 = time.perf_counter()
        sim.step(steps)
        el = time.perf_counter() - t0
        if el > 0.2 * seconds or steps > 10**7:
            break
        steps *= 4
    steps = max(int(steps * seconds / el), 1)
    rebuilds0 = sim.rebuilds
    b0, c0 = _stat_busy(), time.process_time()
    t0 = time.perf_counter()
    sim.step(steps)
    el = time.perf_counter() - t0
    b1, c1 = _stat_busy(), time.process_time()
    other = max(((b1 - b0) - (c1 - c0)) / el * 100, 0.0)
    contacts = sim.bonds.n
    return {"code": "", "N": n * n, "contacts": contacts, "steps": steps, "seconds": el,
            "particle_steps_per_s": n * n * steps / el,
            "contact_steps_per_s": contacts * steps / el, "other_cpu_pct": f"{other:.0f}",
            "note": f"intact_bonds={sim.bonds.counts()['intact']} "
                    f"overlapping_pairs_at_end={overlapping(sim)} "
                    f"top_wall_travel_mm={V_TOP * sim.time * 1e3:.2f} (all steps) "
                    f"rebuilds_timed={sim.rebuilds - rebuilds0} "
                    f"max_abs_v_end={np.abs(sim.discs.v).max():.3g}"}


def fmt(row: dict) -> str:
    """One line in ``run_peers.sh``'s format (``steps``, ``seconds`` None: ``-``)."""
    steps = "-" if row["steps"] is None else f"{row['steps']:d}"
    secs = "-" if row["seconds"] is None else f"{row['seconds']:.3f}"
    return (f"{row['code']:<15} {row['N']:>7d} {row['contacts']:>9.0f} {steps:>6} "
            f"{secs:>8} {row['particle_steps_per_s']:>21.4g} "
            f"{row['contact_steps_per_s']:>20.4g} {row['other_cpu_pct']:>14}")


def header() -> str:
    return ("{:<15} {:>7} {:>9} {:>6} {:>8} {:>21} {:>20} {:>14}").format(*COLUMNS)


def run_bemdem(sizes, seconds: float) -> list[dict]:
    rows = []
    for code, threads in (("bemdem", 1), ("bemdem-all", numba.config.NUMBA_NUM_THREADS)):
        for n in sizes:
            row = measure(n, threads, seconds)
            row["code"] = code
            print(fmt(row), flush=True)
            print(f"#   {code} n={n}: {row['note']}", flush=True)
            rows.append(row)
    return rows


def peer_configs(sizes, seconds: float, with_yade: bool) -> str:
    models = [("liggghts", "hooke")]
    if with_yade:
        models += [("yade", "coh"), ("yade", "frict")]
    cfgs = []
    for code, model in models:
        for n in sizes:
            base = PEER_STEPS[(code, model)].get(n)
            if base is None:  # about 11 s at the published rate
                base = 11.0 * PEER_RATE[(code, model)] / (n * n)
            steps = max(int(round(base * seconds / 10.0)), 5)
            cfgs.append(f"{code} {model} {n} {steps}")
    return ";".join(cfgs)


def check_peers(with_yade: bool, peers_dir: Path) -> str | None:
    """Why the peers cannot run here, or None."""
    if not (peers_dir / "run_peers.sh").is_file():
        return f"{peers_dir / 'run_peers.sh'} not found (use --peers-dir)"
    missing = [b for b in (("liggghts", "yade") if with_yade else ("liggghts",))
               if shutil.which(b) is None]
    if missing:
        return (f"{' and '.join(missing)} not installed on this machine "
                f"(install with: apt-get update && apt-get install -y {' '.join(missing)})")
    return None


def run_peers(cfgs: str, peers_dir: Path) -> list[dict]:
    """One ``WORKLOAD=B run_peers.sh 1`` in a copy of the peers' folder; its result rows."""
    with tempfile.TemporaryDirectory(prefix="bemdem-peers-") as tmp:
        work = Path(tmp) / "peers"
        shutil.copytree(peers_dir, work, ignore=shutil.ignore_patterns("results"))
        for p in [work, *work.rglob("*")]:  # the source is read-only; make the copy writable
            p.chmod(p.stat().st_mode | 0o200)
        env = dict(os.environ, WORKLOAD="B", PEERS_CONFIGS=cfgs, TMPDIR=tmp)
        proc = subprocess.run(["bash", str(work / "run_peers.sh"), "1"], cwd=work, env=env,
                              capture_output=True, text=True, check=False)
        rows = []
        for line in proc.stdout.splitlines():
            f = line.split()
            if line.startswith("#"):
                if "FAILED" in line or "MISSING" in line:
                    print(f"# peers: {line.lstrip('# ')}", flush=True)
                continue
            if len(f) != 8 or f[0] == "code":
                continue
            row = {"code": f[0], "N": int(f[1]), "contacts": float(f[2]), "steps": int(f[3]),
                   "seconds": float(f[4]), "particle_steps_per_s": float(f[5]),
                   "contact_steps_per_s": float(f[6]), "other_cpu_pct": f[7]}
            print(fmt(row), flush=True)
            rows.append(row)
        if proc.returncode != 0 or not rows:
            sys.exit(f"dem_throughput: run_peers.sh failed (exit {proc.returncode}):\n"
                     f"{proc.stdout[-2000:]}\n{proc.stderr[-2000:]}")
        return rows


def medians(rows: list[dict]) -> dict[tuple[str, int], dict]:
    """Medians per (code, N) over the clean runs (other_cpu_pct <= CLEAN_PCT), or over all
    runs when none is clean; ``runs`` = "used/total", other_cpu_pct = the largest used."""
    groups: dict[tuple[str, int], list[dict]] = {}
    for r in rows:
        groups.setdefault((r["code"], r["N"]), []).append(r)
    out = {}
    for key, all_rs in groups.items():
        rs = [r for r in all_rs if int(r["other_cpu_pct"]) <= CLEAN_PCT] or all_rs
        med = {k: statistics.median(r[k] for r in rs)
               for k in ("contacts", "seconds", "particle_steps_per_s", "contact_steps_per_s")}
        med.update(code=key[0], N=key[1], steps=int(statistics.median(r["steps"] for r in rs)),
                   other_cpu_pct=str(max(int(r["other_cpu_pct"]) for r in rs)),
                   runs=f"{len(rs)}/{len(all_rs)}")
        out[key] = med
    return out


def print_ratios(med: dict, peers: dict[int, tuple[str, float]], label: str) -> None:
    print(f"# ratio of contact_steps_per_s to the fastest peer ({label}):")
    for (code, n_part), m in sorted(med.items(), key=lambda kv: (kv[0][1], kv[0][0])):
        if not code.startswith("bemdem") or n_part not in peers:
            continue
        pname, prate = peers[n_part]
        print(f"#   N={n_part:<6d} {code:<11} / {pname:<15} = "
              f"{m['contact_steps_per_s']:.4g} / {prate:.4g} = "
              f"{m['contact_steps_per_s'] / prate:.3f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--n", type=int, nargs="*", default=[100, 316])
    ap.add_argument("--seconds", type=float, default=10.0,
                    help="timed seconds per bemdem run; the peers' step counts scale with it "
                         "(10: run_peers.sh's own counts)")
    ap.add_argument("--repeats", type=int, default=2,
                    help="peer rounds (with --peers); bemdem runs one round more, before, "
                         "between and after them")
    ap.add_argument("--peers", action="store_true",
                    help="run LIGGGHTS (run_peers.sh, workload B) in the same invocation")
    ap.add_argument("--peers-all", action="store_true", help="like --peers, with Yade too")
    ap.add_argument("--peers-dir", type=Path, default=PEERS_DIR)
    args = ap.parse_args()
    if args.repeats < 1:
        ap.error("--repeats must be >= 1")
    with_peers = args.peers or args.peers_all
    if with_peers:
        why = check_peers(args.peers_all, args.peers_dir)
        if why:
            print(f"dem_throughput: --peers cannot run: {why}.\nWithout --peers this script "
                  "prints the peers' published medians (another invocation) and the ratios "
                  "against those.", file=sys.stderr)
            sys.exit(2)
    cfgs = peer_configs(args.n, args.seconds, args.peers_all) if with_peers else ""

    sheet(4).step(2)  # compile outside the timings
    t_start = time.time()
    print(f"# {time.strftime('%Y-%m-%dT%H:%M:%SZ', time.gmtime())} host={os.uname().nodename} "
          f"cpus={os.cpu_count()} load={' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    print("# workload B (bonded sheet, 2D square lattice, N = n^2, contacts 2n(n-1)); "
          f"bemdem-all = {numba.config.NUMBA_NUM_THREADS} numba threads")
    if with_peers:
        print(f"# peers: WORKLOAD=B PEERS_CONFIGS=\"{cfgs}\" run_peers.sh 1, "
              f"{args.repeats} round(s), alternating with bemdem")
    print(header(), flush=True)
    rows = []
    bemdem_rounds = args.repeats + 1 if with_peers else args.repeats
    for k in range(bemdem_rounds):
        print(f"# round {k + 1}: bemdem", flush=True)
        rows += run_bemdem(args.n, args.seconds)
        if with_peers and k < args.repeats:
            print(f"# round {k + 1}: peers", flush=True)
            rows += run_peers(cfgs, args.peers_dir)
    print(f"# total {time.time() - t_start:.0f} s")

    med = medians(rows)
    print(f"\n# medians over the clean runs above (other_cpu_pct <= {CLEAN_PCT}; all runs if "
          "none is clean); runs = used/total; other_cpu_pct = the largest used")
    print(f"{header()} {'runs':>5}")
    for key in sorted(med, key=lambda k: (k[0].startswith("bemdem") is False, k[0], k[1])):
        print(f"{fmt(med[key])} {med[key]['runs']:>5}")
    left_out = sum(int(t) - int(u) for u, t in (m["runs"].split("/") for m in med.values()))
    if left_out:
        print(f"# {left_out} run(s) with other_cpu_pct > {CLEAN_PCT} (something else ran) "
              "left out of the medians")
    dirty = [k for k, m in med.items() if int(m["other_cpu_pct"]) > CLEAN_PCT]
    if dirty:
        print(f"# WARNING: no clean run for {', '.join(f'{c} N={n}' for c, n in dirty)}: "
              "those medians are suspect")

    published_best = {n_part: max(((c, v[n_part][2]) for c, v in PUBLISHED.items()
                                   if n_part in v), key=lambda cv: cv[1])
                      for n_part in (10000, 99856)}
    if with_peers:
        best: dict[int, tuple[str, float]] = {}
        for (code, n_part), m in med.items():
            if not code.startswith("bemdem") and (
                    n_part not in best or m["contact_steps_per_s"] > best[n_part][1]):
                best[n_part] = (code, m["contact_steps_per_s"])
        print_ratios(med, best, "same invocation, medians")
    else:
        print("\n# peers' published medians (published, other invocation: "
              "shared/bench/peers/README.md, 2026-12-13), not run here:")
        print(header())
        for code, by_n in PUBLISHED.items():
            for n_part, (c, ps, cs) in by_n.items():
                print(fmt({"code": code, "N": n_part, "contacts": c, "steps": None,
                           "seconds": None, "particle_steps_per_s": ps,
                           "contact_steps_per_s": cs, "other_cpu_pct": "-"}))
        print_ratios(med, published_best, "published, other invocation")


if __name__ == "__main__":
    main()
