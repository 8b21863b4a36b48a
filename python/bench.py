#!/usr/bin/env python3
"""The Python package's three benchmark rows, each beside its peer in the same run:

1. Controller.decide at p = 2 / N = 10 (timeit median per call) against `gridmap controller`
   over stdio (median round trip of one JSON line);
2. gridmap.map at N = 5 on the paper grid (median wall time, conversion to numpy included)
   against the same work in the Rust library in-process (`gridmap bench --suite grid`: run_map
   with per-cell classes, and counts only on the 8-fold domain);
3. gridmap.interior on (S, N, p) batches (default (1000, 600, 60); Gaussian vectors, and the
   acoustic workload of the sweep) against scipy's linprog
   (HiGHS), per core: linprog runs a subset of the sets on one core and is scaled to the batch;
   its verdicts are compared with gridmap's wherever both are certain.

    python python/bench.py --gridmap target/release/gridmap
"""

import argparse
import json
import os
import statistics
import subprocess
import time
import timeit
from pathlib import Path

import sys

import numpy as np

# The installed package, not the source folder beside this script.
sys.path = [p for p in sys.path if Path(p or ".").resolve() != Path(__file__).resolve().parent]
import gridmap  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def controller_row(cli, calls):
    rng = np.random.default_rng(1)
    states = [(list(rng.uniform(1, 799, 2)), list(rng.uniform(1, 799, 2))) for _ in range(1000)]
    c = gridmap.Controller(modes=10, particles=2)
    it = iter(range(10**12))

    def one():
        x, t = states[next(it) % 1000]
        c.decide(x, t)

    per = [t / calls for t in timeit.repeat(one, number=calls, repeat=7)]
    ours = statistics.median(per) * 1e6
    proc = subprocess.Popen([str(cli), "controller", "--modes", "10"], stdin=subprocess.PIPE,
                            stdout=subprocess.PIPE, text=True, bufsize=1)
    trips = []
    for k in range(3000):
        x, t = states[k % 1000]
        line = json.dumps({"positions_um": x, "targets_um": t}) + "\n"
        t0 = time.perf_counter()
        proc.stdin.write(line)
        proc.stdin.flush()
        proc.stdout.readline()
        trips.append(time.perf_counter() - t0)
    proc.stdin.close()
    proc.wait()
    peer = statistics.median(trips[100:]) * 1e6
    return ("Controller.decide, p = 2 / N = 10 (median per call)", f"{ours:.2f} us",
            "`gridmap controller` over stdio (median round trip)", f"{peer:.1f} us", f"{peer / ours:.1f}x faster")


def map_row(cli, repeat):
    def wall(**kw):
        gridmap.map(modes=5, backend="cpu", **kw)  # the thread pool started
        times = []
        for _ in range(max(repeat, 5) * 20):
            t0 = time.perf_counter()
            gridmap.map(modes=5, backend="cpu", **kw)
            times.append(time.perf_counter() - t0)
        return statistics.median(times) * 1e3

    # The same work in the Rust library, in-process and warm: `gridmap bench --suite grid`
    # (its median of 100 runs of run_map on the paper grid).
    out = subprocess.run([str(cli), "bench", "--suite", "grid", "--backend", "cpu", "--large-spacing", "5um",
                          "--repeat", str(repeat), "--json"], capture_output=True, text=True, check=True)
    rows = {r["workload"]: r["median_s"] * 1e3 for r in json.loads(out.stdout.splitlines()[0])["rows"]}
    peer_cells = rows["cpu: paper grid 159^2, N=5, per-cell classes"]
    peer_counts = rows["cpu: paper grid 159^2, N=5, counts, 8-fold"]
    ours_cells = wall(classes=True)
    ours_counts = wall(classes=False)
    return [
        ("gridmap.map N = 5, paper grid, every cell as a uint8 array (median wall)", f"{ours_cells:.3f} ms",
         "run_map in the library, per-cell classes (`gridmap bench --suite grid`)", f"{peer_cells:.3f} ms",
         f"{ours_cells / peer_cells:.2f}x the library's time"),
        ("gridmap.map N = 5, counts only (classes=False, 8-fold)", f"{ours_counts:.3f} ms",
         "run_map in the library, counts, 8-fold (same bench)", f"{peer_counts:.3f} ms",
         f"{ours_counts / peer_counts:.2f}x the library's time"),
    ]


def highs_margin(v):
    from scipy.optimize import linprog

    n, p = v.shape
    norms = np.linalg.norm(v, axis=1)
    u = v / np.where(norms > 0, norms, 1.0)[:, None]
    c = np.zeros(n + 1)
    c[-1] = -1.0
    a_eq = np.zeros((p + 1, n + 1))
    a_eq[:p, :n] = u.T
    a_eq[p, :n] = 1.0
    b_eq = np.zeros(p + 1)
    b_eq[p] = 1.0
    a_ub = np.hstack([-np.eye(n), np.ones((n, 1))])
    res = linprog(c, A_ub=a_ub, b_ub=np.zeros(n), A_eq=a_eq, b_eq=b_eq,
                  bounds=[(None, None)] * (n + 1), method="highs")
    return -np.inf if res.status == 2 else -res.fun


def batch_of(shape, workload, rng):
    """S sets of N vectors in R^p: Gaussian, or the acoustic workload of the library's sweep
    (`v_u(x)_i = u sin(2 pi u x_i)`, x uniform in ]0, 1[^p, modes u = 1..N), which mixes
    interior and outside verdicts."""
    s, n, p = shape
    if workload == "gaussian":
        return rng.standard_normal(shape)
    u = np.arange(1, n + 1)[None, :, None]
    x = rng.random((s, 1, p))
    return u * np.sin(2 * np.pi * u * x)


def interior_row(shape, subset, workload):
    s, n, p = shape
    rng = np.random.default_rng(5)
    batch = batch_of(shape, workload, rng)
    t0 = time.perf_counter()
    r = gridmap.interior(batch)
    wall = time.perf_counter() - t0
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    ours_core = wall * cores  # core-seconds for the batch (every core busy)
    idx = rng.choice(s, size=min(subset, s), replace=False)
    t0 = time.perf_counter()
    margins = [highs_margin(batch[k]) for k in idx]
    highs = time.perf_counter() - t0
    highs_batch = highs * s / len(idx)
    agree = disagree = 0
    for k, t in zip(idx, margins):
        if r.certified[k] and abs(t) > 1e-7:
            hv = "interior" if t > 0 else "outside"
            agree += r.verdicts[k] == hv
            disagree += r.verdicts[k] != hv
    verdicts = {v: r.verdicts.count(v) for v in set(r.verdicts)}
    interior_row.per_set_core_ms[workload] = 1e3 * ours_core / s
    return (f"gridmap.interior on ({s}, {n}, {p}) {workload}, per core ({cores} cores, wall {wall:.2f} s; {verdicts})",
            f"{ours_core:.2f} core-s",
            f"scipy linprog (HiGHS), {len(idx)} sets on one core scaled to {s} "
            f"({agree} verdicts equal, {disagree} differ, where both certain)",
            f"{highs_batch:.1f} core-s", f"{highs_batch / ours_core:.1f}x faster")


interior_row.per_set_core_ms = {}


def tuned_highs_row(shape, samples):
    """`shared/peers/highs_tuned.py` (highspy's dual simplex on the compact LP, presolve off,
    one thread) on the acoustic workload, against gridmap's time per set and core on it."""
    peer = ROOT.parent / "shared/peers/highs_tuned.py"
    if not peer.is_file():
        peer = ROOT / "shared/peers/highs_tuned.py"
    try:
        import highspy  # noqa: F401
    except ImportError:
        return None
    if not peer.is_file() or "acoustic" not in interior_row.per_set_core_ms:
        return None
    s, n, p = shape
    out = subprocess.run([sys.executable, str(peer), "--particles", str(p), "--modes", str(n),
                          "--samples", str(samples)], capture_output=True, text=True, check=True)
    ms = json.loads(out.stdout)["ms_per_test"]
    ours = interior_row.per_set_core_ms["acoustic"]
    return (f"gridmap.interior, acoustic p = {p} / N = {n}, per set and core", f"{ours:.2f} ms",
            f"highspy tuned (shared/peers/highs_tuned.py, {samples} sets, one thread)", f"{ms:.1f} ms",
            f"{ms / ours:.1f}x faster")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--gridmap", type=Path, default=None, help="the command-line binary (default: a build in target/)")
    ap.add_argument("--calls", type=int, default=20000)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--shape", default="1000,600,60")
    ap.add_argument("--subset", type=int, default=20)
    args = ap.parse_args()
    cli = args.gridmap
    if cli is None:
        for c in (ROOT / "target/release/gridmap", ROOT / "python/target/release/gridmap", ROOT / "target/debug/gridmap"):
            if c.is_file():
                cli = c
                break
    rows = [controller_row(cli, args.calls), *map_row(cli, args.repeat),
            *(interior_row(tuple(int(v) for v in args.shape.split(",")), args.subset, w)
              for w in ("gaussian", "acoustic"))]
    tuned = tuned_highs_row(tuple(int(v) for v in args.shape.split(",")), args.subset)
    if tuned:
        rows.append(tuned)
    print(f"gridmap {gridmap.__version__}, CLI {cli}")
    print("| gridmap from Python | time | peer (same run) | time | ratio |")
    print("|---|---|---|---|---|")
    for row in rows:
        print("| " + " | ".join(row) + " |")


if __name__ == "__main__":
    main()
