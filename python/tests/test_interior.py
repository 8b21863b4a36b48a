"""gridmap.interior against scipy.optimize.linprog (HiGHS) on the LP of DESIGN.md section 2:
maximise t subject to U lambda = 0, sum lambda = 1, lambda_j >= t, on unit vectors U."""

import numpy as np
import pytest
from scipy.optimize import linprog

import gridmap

BAND = 1e-8  # near the library's MARGIN_TOL (1e-9), at HiGHS's accuracy


def highs_margin(vectors):
    """t* by HiGHS, or -inf where the LP is infeasible (0 not in the affine hull)."""
    v = np.asarray(vectors, dtype=float)
    n, p = v.shape
    norms = np.linalg.norm(v, axis=1)
    u = v / np.where(norms > 0, norms, 1.0)[:, None]
    c = np.zeros(n + 1)
    c[-1] = -1.0  # maximise t
    a_eq = np.zeros((p + 1, n + 1))
    a_eq[:p, :n] = u.T
    a_eq[p, :n] = 1.0
    b_eq = np.zeros(p + 1)
    b_eq[p] = 1.0
    a_ub = np.hstack([-np.eye(n), np.ones((n, 1))])  # t - lambda_j <= 0
    res = linprog(c, A_ub=a_ub, b_ub=np.zeros(n), A_eq=a_eq, b_eq=b_eq,
                  bounds=[(None, None)] * (n + 1), method="highs")
    if res.status == 2:
        return -np.inf
    assert res.status == 0, res.message
    return -res.fun


def highs_verdict(vectors):
    v = np.asarray(vectors, dtype=float)
    if np.linalg.matrix_rank(v, tol=1e-10) < v.shape[1]:
        return "degenerate"
    t = highs_margin(v)
    return "interior" if t > BAND else "boundary" if t >= -BAND else "outside"


def mismatches(sets, result, margins):
    """Sets where both are certain (certified here, HiGHS's t* clear of the band) and the
    verdicts differ."""
    out = []
    for k, v in enumerate(sets):
        t = margins[k]
        if result.certified[k] and abs(t) > 1e-7:
            if result.verdicts[k] != highs_verdict(v):
                out.append(k)
    return out


def random_sets(rng, count):
    sets = []
    for _ in range(count):
        p = int(rng.integers(2, 9))
        n = int(rng.integers(p + 1, 3 * p + 2))
        sets.append(rng.standard_normal((n, p)))
    return sets


def test_random_sets_agree_with_highs():
    rng = np.random.default_rng(7)
    sets = random_sets(rng, 300)
    results = [gridmap.interior(v, margin="exact") for v in sets]
    verdicts = {r.verdicts[0] for r in results}
    assert {"interior", "outside"} <= verdicts
    for v, r in zip(sets, results):
        t = highs_margin(v)
        assert r.certified[0], v
        assert r.verdicts[0] == highs_verdict(v)
        if np.isfinite(t):
            assert r.margins[0] == pytest.approx(t, abs=1e-6)
        else:
            assert r.margins[0] == -np.inf


def test_a_batch_is_its_sets():
    rng = np.random.default_rng(3)
    batch = rng.standard_normal((200, 12, 5))
    r = gridmap.interior(batch)
    assert len(r) == 200 and r.codes.dtype == np.uint8 and not r.single
    for k in range(0, 200, 17):
        one = gridmap.interior(batch[k])
        assert one.single and one.verdicts == [r.verdicts[k]]
    margins = np.array([highs_margin(v) for v in batch])
    assert mismatches(batch, r, margins) == []
    # Verdict mode: interior margins are lower bounds on t*, outside ones upper bounds.
    ex = gridmap.interior(batch, margin="exact")
    assert (ex.codes == r.codes).all()
    inside = r.codes == 0
    assert (r.margins[inside] <= ex.margins[inside] + 1e-9).all()


def test_degenerate_and_boundary_sets():
    # Rank below p: vectors in a plane of R^3, positively spanning that plane.
    plane = np.array([[1, 0, 0], [0, 1, 0], [-1, -1, 0], [2, 1, 0.0]])
    assert gridmap.interior(plane).verdicts == ["degenerate"] == [highs_verdict(plane)]
    # Fewer vectors than dimensions: degenerate, certified (exact).
    few = np.eye(4)[:3]
    r = gridmap.interior(few)
    assert r.verdicts == ["degenerate"] and r.certified[0]
    # 0 on the hull's boundary: e1 and -e1 cancel, nothing points down.
    edge = np.array([[1, 0], [-1, 0], [0, 1], [1, 1.0]])
    r = gridmap.interior(edge, margin="exact")
    assert r.verdicts == ["boundary"] == [highs_verdict(edge)]
    assert not r.certified[0] and gridmap.CERTAINTY_NAMES[r.certainty[0]] == "tolerance"
    # A zero vector puts 0 in the hull: interior with a spanning set.
    zero = np.array([[1, 0], [0, 1], [-1, -1], [0, 0.0]])
    assert gridmap.interior(zero).verdicts == [highs_verdict(zero)]
    # p independent vectors: 0 is not in their affine hull.
    square = np.eye(3)
    assert gridmap.interior(square, margin="exact").verdicts == ["outside"]
    assert highs_margin(square) == -np.inf


def test_negative_control_half_space_sets_are_never_interior():
    rng = np.random.default_rng(11)
    sets = rng.standard_normal((100, 10, 4))
    sets[:, :, 0] = np.abs(sets[:, :, 0]) + 0.01  # every vector has x1 > 0
    r = gridmap.interior(sets)
    assert (r.codes == 2).all() and r.certified.all()
    # ... and the comparison catches a wrong verdict: flip one and it is found.
    class Flipped:
        certified = r.certified
        verdicts = ["interior"] + r.verdicts[1:]
    margins = np.array([highs_margin(v) for v in sets])
    assert mismatches(sets, Flipped, margins) == [0]


def test_bad_input_is_a_value_error():
    with pytest.raises(ValueError, match="shape"):
        gridmap.interior(np.zeros(5))
    with pytest.raises(ValueError, match="finite"):
        gridmap.interior(np.array([[1.0, np.nan], [0, 1], [-1, -1]]))
    with pytest.raises(ValueError, match="margin"):
        gridmap.interior(np.eye(3), margin="best")
