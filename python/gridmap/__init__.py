"""gridmap from Python: controllability of multi-modal acoustic particle manipulation.

A thin front over the Rust library (the same functions the ``gridmap`` command line calls):
numpy arrays in and out, lengths as floats in micrometres or strings with their unit
(``"5um"``, ``"0.8mm"``), durations as floats in seconds or strings (``"0.2s"``, ``"20ms"``).

- :func:`map` -- the two-particle map of the paper's fig:grid (class codes per cell);
- :func:`modes_table` -- the controllable percentage against the mode count N;
- :func:`sweep` -- sampled percentages over particle and mode counts (records for pandas);
- :func:`interior` -- the certified test "0 in the interior of the convex hull" for any
  vectors: positive spanning sets, grasp force closure, reachability cones, not only acoustics;
- :class:`Field` -- measured or simulated mode fields, from a file or from arrays;
- :class:`Controller`, :func:`steer`, :func:`trajectory` -- closed-loop decisions and motion.

Long calls release the GIL and take ``progress=``: a callable ``f(done, total)``, or ``True``
for a bar on stderr (tqdm's where it is installed).
"""

from __future__ import annotations

import sys as _sys

from . import _gridmap
from ._gridmap import (
    CERTAINTY_NAMES,
    CLASS_NAMES,
    Controller,
    Field,
    InteriorResult,
    MapResult,
    SteerResult,
    TrajectoryResult,
    __version__,
    steer,
    trajectory,
)

__all__ = [
    "CERTAINTY_NAMES",
    "CLASS_NAMES",
    "Controller",
    "Field",
    "InteriorResult",
    "MapResult",
    "SteerResult",
    "TrajectoryResult",
    "interior",
    "map",
    "modes_table",
    "steer",
    "sweep",
    "trajectory",
]


def _progress(progress, what):
    """``progress=`` as the native functions take it: ``None`` or a callable ``f(done, total)``."""
    if progress is None or progress is False:
        return None
    if callable(progress):
        return progress
    try:
        from tqdm.auto import tqdm  # type: ignore[import-not-found]
    except ImportError:
        tqdm = None
    state = {"bar": None}

    def tick(done, total):
        if tqdm is not None:
            if state["bar"] is None:
                state["bar"] = tqdm(total=total, desc=what)
            bar = state["bar"]
            bar.update(done - bar.n)
            if done >= total:
                bar.close()
            return
        width = 40
        filled = width * done // max(total, 1)
        end = "\n" if done >= total else ""
        _sys.stderr.write(f"\r{what} [{'#' * filled}{'.' * (width - filled)}] {100 * done // max(total, 1):3d}%{end}")
        _sys.stderr.flush()

    return tick


def map(modes=5, spacing=5.0, height=800.0, radii=None, hull="strict", field=None, backend="auto",
        adapter=None, classes=True, fold=True, contrast=None, energy=None, viscosity=None,
        progress=None):
    """The two-particle map of the paper's fig:grid: every cell of the (x1, x2) grid classified.

    ``modes`` is N (modes 1..N) or a list of modes; ``spacing`` and ``height`` are lengths;
    ``hull`` is "strict" (0 in the interior: the paper's eq. (13)) or "closed"; ``field`` a
    :class:`Field` (default: the paper's ideal sinusoids); ``backend`` "auto", "cpu" or "gpu".
    ``classes=False`` counts only (and folds the grid's 8-fold symmetry when ``fold``).

    Returns a :class:`MapResult`: ``classes`` (a (P, P) uint8 array, ``classes[i1, i2]`` for
    particle 1 at ``x_um[i1]`` and particle 2 at ``x_um[i2]``; codes 0 interior, 1 boundary,
    2 outside, 3 degenerate as in ``CLASS_NAMES``), ``counts``, ``percent``, ``x_um`` and
    ``summary`` (the command line's ``--json``).
    """
    return _gridmap.map(modes, spacing, height, radii, hull, field, backend, adapter, classes, fold,
                        contrast, energy, viscosity, _progress(progress, "classifying"))


def modes_table(to=20, start=1, spacing=5.0, height=800.0, hull="strict", target=80.0, field=None,
                fold=True, progress=None):
    """The percentage against the mode count: one dict per N in ``start..to`` (modes,
    interior, boundary, outside, degenerate, controllable, percent, percent_strict,
    percent_closed), as ``gridmap modes --json`` rows; ``pandas.DataFrame`` takes the list."""
    return _gridmap.modes_table(to, start, spacing, height, hull, target, field, fold,
                                _progress(progress, "classifying"))


def sweep(particles=(2, 10), modes=(2, 20), samples=3000, positions="continuous", seed=1,
          hull="strict", spacing=5.0, height=800.0, field=None, backend="auto", adapter=None,
          direct=False, progress=None):
    """The sampled sweep over particle counts p and mode counts N (``gridmap sweep``).

    ``particles`` and ``modes`` are a count, a ``(from, to)`` pair or ``"from-to"``;
    ``positions`` "continuous" (uniform in ]0, H[) or "grid" (grid points). Returns one dict
    per (p, N) with the command line's ``sweep --json`` keys: particles (p), modes (N),
    samples, controllable, percent (R), wilson_low and wilson_high (its 95 % interval), seed,
    positions, hull, radii_um and uncertain (verdicts no certificate decided).
    ``pandas.DataFrame(records)`` takes them as they are.
    """
    return _gridmap.sweep(particles, modes, samples, positions, seed, hull, spacing, height, field,
                          backend, adapter, direct, _progress(progress, "sampling"))


def interior(vectors, margin="verdict", certify=True):
    """Whether 0 lies in the interior of the convex hull of each set of vectors -- equivalently,
    whether the vectors positively span R^p (rank p and a strictly positive combination equal
    to 0).

    ``vectors`` is an (N, p) array for one set of N vectors in R^p, or (S, N, p) for S sets.
    The test is the library's certified LP (DESIGN.md section 2: maximise t subject to
    V lambda = 0, sum lambda = 1, lambda_j >= t, on unit vectors): an ``interior`` verdict is
    proven by strictly positive weights, an ``outside`` one by a separating direction, both
    checked with rigorous floating-point bounds (``certified``); ``boundary`` and
    ``degenerate`` are decided by tolerance bands. Batches run in parallel, the GIL released.

    This is useful beyond acoustics: positive spanning sets (direct-search optimisation),
    force closure of a grasp (contact wrenches positively spanning wrench space), whether a
    set of control directions reaches every neighbouring state, whether a point lies inside a
    polytope given by its vertices (subtract the point).

    ``margin="exact"`` solves every LP to its optimum t*; the default "verdict" stops once
    the class is decided (``margin_is_bound`` then says which margins are bounds toward 0).
    Returns an :class:`InteriorResult` with ``codes``, ``verdicts``, ``interior``,
    ``margins``, ``margin_is_bound``, ``certified`` and ``certainty``.
    """
    import numpy as np

    return _gridmap.interior(np.ascontiguousarray(vectors, dtype=np.float64), margin, certify)
