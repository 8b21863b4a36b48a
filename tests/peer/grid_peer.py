#!/usr/bin/env python3
"""The peer's methods (../shared/peers/paper_method.py) on any two-particle grid, for the tests.

paper_method.py's own `grid` command puts the points at k / round(H / s), which is the grid
only when s divides H; this driver imports the peer's `mode_vectors` and `strict_interior`
and runs them on x = k s / H (k = 1, 2, ... while k s < H), as gridmap's grid is.

  grid_peer.py PEER delaunay SPACING_UM HEIGHT_UM N1,N2,... [EVERY]   closed (Delaunay.find_simplex)
  grid_peer.py PEER strict   SPACING_UM HEIGHT_UM N1,N2,... [EVERY]   strict (the peer's HiGHS LP)

SPACING_UM and HEIGHT_UM are integers. EVERY (default 1) keeps grid indices k1, k2 = 1,
1 + EVERY, 1 + 2 EVERY, ...: a deterministic subset. Prints one JSON object: the cells
visited, the count per N, and per N the verdict of every visited cell (k1 outer, k2 inner)
as a string of 0 and 1.
GRID_PEER_FLIP_MODE=u reverses mode u's vector everywhere (for negative controls).
The grid's rows are shared out over one process per core.
"""
import importlib.util, json, multiprocessing, os, sys
import numpy as np

_PEER = None


def peer(path):
    global _PEER
    if _PEER is None:
        spec = importlib.util.spec_from_file_location("paper_method", path)
        _PEER = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(_PEER)
    return _PEER


def row_verdicts(job):
    path, method, modes, flip, x1, xs = job
    pm = peer(path)
    if method == "delaunay":
        from scipy.spatial import Delaunay
    inside_row = {n: [] for n in modes}
    for x2 in xs:
        v_all = pm.mode_vectors(np.array([x1, x2]), max(modes))
        if flip:
            v_all[flip - 1] = -v_all[flip - 1]
        for n in modes:
            v = v_all[:n]
            if method == "delaunay":
                # The peer's test, line for line as in paper_method.grid.
                try:
                    inside = Delaunay(v).find_simplex(np.zeros(2)) >= 0
                except Exception:  # flat hull: Qhull refuses it
                    inside = False
            else:
                inside = pm.strict_interior(v)
            inside_row[n].append("1" if inside else "0")
    return inside_row


def main():
    path, method = sys.argv[1], sys.argv[2]
    s, h = int(sys.argv[3]), int(sys.argv[4])
    modes = [int(n) for n in sys.argv[5].split(",")]
    if method not in ("delaunay", "strict"):
        sys.exit(f"unknown method {method}")
    flip = int(os.environ.get("GRID_PEER_FLIP_MODE", "0"))
    every = int(sys.argv[6]) if len(sys.argv) > 6 else 1
    xs = [k * s / h for k in range(1, h, every) if k * s < h]
    jobs = [(path, method, modes, flip, x1, xs) for x1 in xs]
    with multiprocessing.Pool(os.cpu_count() or 1) as pool:
        rows = pool.map(row_verdicts, jobs, chunksize=2)
    cells = {str(n): "".join("".join(r[n]) for r in rows) for n in modes}
    counts = {n: c.count("1") for n, c in cells.items()}
    print(json.dumps({"points": len(xs) ** 2, "counts": counts, "cells": cells}))


if __name__ == "__main__":
    main()
