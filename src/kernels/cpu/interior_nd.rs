//! CPU body of the kernel `interior_nd` (p particles): where does 0 lie with respect to the
//! convex hull of N vectors in R^p, with the signed margin of DESIGN.md section 2.
//!
//! Written loop for loop, on flat arrays with explicit indices and no allocation once the
//! `Workspace` has grown to the problem's size, so that the WGSL kernel of the n-dimensional
//! test can follow it line by line (one tableau per sample in storage).
//!
//! Input layout: `vectors[j * dims + i]` is coordinate `i` of vector `j` (N rows of p), so the
//! vectors of the first `n` modes are a prefix of the slice.
//!
//! The test, in three steps:
//! 1. Each nonzero vector is scaled to unit Euclidean norm (its ray is all that matters), so
//!    the margin is comparable across points. Zero vectors stay zero.
//! 2. Rank, by Gaussian elimination with partial pivoting. Rank < p: `degenerate` (co F has
//!    no interior in R^p; the grid's degenerate hyperplanes give exact zeros here).
//! 3. The LP "maximise t subject to V lambda = 0, sum lambda = 1, lambda_j >= t". With
//!    `lambda = mu + t 1` and the centroid `c = V 1 / N`, it becomes
//!    `minimise sum mu subject to sum_j mu_j (v_j - c) = -c, mu >= 0`, and
//!    `t* = (1 - min sum mu) / N`. A dense two-phase simplex (artificial variables, Dantzig's
//!    rule with Bland's rule after a run of degenerate pivots, so it cannot cycle) solves it.
//!    Infeasible (0 outside the affine hull; always so for N = p independent vectors, which
//!    is decided without the LP): `outside` with margin minus infinity. Otherwise
//!    `t* > MARGIN_TOL` interior, `|t*| <= MARGIN_TOL` boundary, below that outside.
//!
//! These are the classes of the two-particle kernel `interior2d`, cell for cell (a test).
//!
//! Mirrors (same steps, constants, bindings 0..6; change all three together):
//! `shaders/interior_nd.wgsl` (one invocation per sample) and `shaders/interior_nd_wg.wgsl`,
//! each behind `shaders/interior_nd_common.wgsl` (their shared constants, class codes, uniform
//! block, bindings 0..6, `fetch` and `class_of_margin`)
//! (one workgroup per sample: the loops over rows and columns shared among 64 lanes, the
//! scans for pivots and entering/leaving variables as reductions with the same tie-breaks,
//! resumable across dispatches through a state buffer, bindings 7..9).
//! The dispatch entry `interior_nd` classifies a batch of samples, each by one invocation:
//!
//! Bindings:
//!   0: `InteriorNdParams` (uniform); 1: `vectors`: with `input == INPUT_VECTORS`, the vectors
//!   of every sample (`samples * stride * dims`, sample-major, rows of `dims`), with
//!   `input == INPUT_GRID` the axis table (`points * stride`, row `k - 1` = grid point k);
//!   2: `indices` (`INPUT_GRID`: `samples * dims` 1-based grid indices); 3: scratch (per
//!   invocation: unit vectors, elimination copy, tableau, pivot row: `scratch_len` reals);
//!   4: basis (per invocation `dims` u32); 5: codes out (two u32 per sample: the class of the
//!   first `n_hi` vectors, and with `search` the smallest controllable N or 0); 6: margins out
//!   (one real per sample, `INFEASIBLE_MARGIN` for minus infinity on the GPU).

use crate::kernels::class::{Class, Hull};
use crate::kernels::grow;
use bytemuck::{Pod, Zeroable};
use rayon::prelude::*;

/// An elimination pivot below this (the vectors have unit norm) counts as zero: the column
/// depends on the earlier ones. Exact degeneracies leave a few ulps; a genuinely full set
/// on the paper's grids leaves pivots many orders of magnitude above it.
pub const RANK_REL_TOL: f64 = 1e-10;
/// `|t*|` at or below this is the boundary (0 on the hull's surface). t* is at most 1/N.
pub const MARGIN_TOL: f64 = 1e-9;
/// A tableau entry at or below this does not serve as a pivot.
pub const PIVOT_TOL: f64 = 1e-11;
/// A reduced cost must be below minus this for its column to enter.
pub const COST_TOL: f64 = 1e-12;
/// Phase 1 ending with the artificials summing above this: the LP is infeasible.
pub const FEASIBILITY_TOL: f64 = 1e-9;
/// After this many pivots in a row that do not move, the simplex switches to Bland's rule.
pub const DEGENERATE_STREAK: u32 = 8;
/// A pivot whose step (ratio) is at most this does not move. Exact zero is not enough: one
/// rounding difference turns a zero step into 1e-17, and Dantzig's rule can then stall.
pub const DEGENERATE_STEP: f64 = 1e-12;
/// A cap on pivots per phase, as a multiple of rows + columns. Bland's rule terminates, so the
/// cap is only a guard; a test checks it is never reached.
pub const PIVOT_CAP_FACTOR: usize = 50;

/// `InteriorNdParams::input`: the vectors of each sample are given.
pub const INPUT_VECTORS: u32 = 0;
/// `InteriorNdParams::input`: grid indices, gathered from the axis table.
pub const INPUT_GRID: u32 = 1;
/// The margin the GPU writes for "minus infinity" (WGSL has no infinity literal).
pub const INFEASIBLE_MARGIN: f64 = -1e30;

/// Uniform block of `interior_nd` (WGSL `struct InteriorNdParams`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct InteriorNdParams {
    /// Particles p: the dimension of the vectors.
    pub dims: u32,
    /// Vectors stored per sample (`INPUT_VECTORS`) or per axis-table row (`INPUT_GRID`).
    pub stride: u32,
    /// Samples in this dispatch.
    pub samples: u32,
    /// `INPUT_VECTORS` or `INPUT_GRID`.
    pub input: u32,
    /// Nonzero: search the smallest N in `n_lo..=n_hi` whose first N vectors count under the
    /// hull (`first_controllable`); zero: classify the first `n_hi` vectors only.
    pub search: u32,
    /// The smallest N searched.
    pub n_lo: u32,
    /// The largest N (all the vectors classified).
    pub n_hi: u32,
    /// Nonzero: the closed hull counts (interior + boundary).
    pub closed: u32,
    /// Reals of scratch per invocation (`scratch_len(dims, n_hi)`).
    pub scratch_stride: u32,
    /// Padding to 48 bytes, a multiple of 16 as a uniform block needs.
    pub _pad: [u32; 3],
}

/// What binding 1 of `interior_nd` holds for a dispatch (`InteriorNdParams::input`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NdInput {
    /// Every sample's own vectors (`samples * stride * dims`; `INPUT_VECTORS`).
    Vectors,
    /// The axis table (`points * stride`), gathered through `samples * dims` 1-based grid
    /// indices in binding 2 (`INPUT_GRID`).
    GridIndices,
}

impl NdInput {
    /// The code the kernels read.
    pub const fn code(self) -> u32 {
        match self {
            NdInput::Vectors => INPUT_VECTORS,
            NdInput::GridIndices => INPUT_GRID,
        }
    }
}

/// Which vectors of each sample a dispatch decides on (`InteriorNdParams::search`, `n_lo`,
/// `n_hi`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NdTask {
    /// The class of the first `n` vectors.
    Classify {
        /// Vectors classified.
        n: u32,
    },
    /// The class of the first `hi` vectors, and the smallest N in `lo..=hi` whose first N
    /// vectors count under the hull (`first_controllable`).
    Search {
        /// The smallest N searched.
        lo: u32,
        /// The largest.
        hi: u32,
    },
}

impl InteriorNdParams {
    /// The dispatch parameters for `samples` samples of `stride` vectors in R^dims.
    pub fn new(
        dims: usize,
        stride: usize,
        samples: usize,
        input: NdInput,
        task: NdTask,
        hull: Hull,
    ) -> InteriorNdParams {
        let (search, n_lo, n_hi) = match task {
            NdTask::Classify { n } => (false, n, n),
            NdTask::Search { lo, hi } => (true, lo, hi),
        };
        InteriorNdParams {
            dims: dims as u32,
            stride: stride as u32,
            samples: samples as u32,
            input: input.code(),
            search: search as u32,
            n_lo,
            n_hi,
            closed: (hull == Hull::Closed) as u32,
            scratch_stride: scratch_len(dims, n_hi as usize) as u32,
            _pad: [0; 3],
        }
    }

    /// What binding 1 holds (any code but `INPUT_GRID` reads as vectors, as in the kernels).
    pub fn input(&self) -> NdInput {
        if self.input == INPUT_GRID {
            NdInput::GridIndices
        } else {
            NdInput::Vectors
        }
    }
}

/// Reals of scratch one invocation needs for `n` vectors in R^dims.
pub fn scratch_len(dims: usize, n: usize) -> usize {
    2 * n * dims + (dims + 2) * (n + dims + 1) + (n + dims + 1)
}

/// The smallest N in `lo..=hi` whose first N vectors count under `hull`, if any, and the
/// verdict on all `hi` vectors. The verdict only improves as vectors are added (monotone in
/// N), so a binary search finds it.
pub fn first_controllable(
    vectors: &[f64],
    dims: usize,
    lo: u32,
    hi: u32,
    hull: Hull,
    ws: &mut Workspace,
) -> (Verdict, Option<u32>) {
    let top = classify(vectors, dims, hi as usize, ws);
    // No set of N <= p vectors has 0 in its hull with full rank (dimension bound).
    let lo = lo.max(dims as u32 + 1);
    if lo > hi || !hull.counts(top.class) {
        return (top, None);
    }
    let (mut lo, mut hi) = (lo, hi);
    while lo < hi {
        let mid = lo + (hi - lo) / 2;
        if hull.counts(classify(vectors, dims, mid as usize, ws).class) {
            hi = mid;
        } else {
            lo = mid + 1;
        }
    }
    (top, Some(hi))
}

/// The `n_hi` vectors of `sample`, row-major: gathered from the axis table into `set` for grid
/// input (coordinate i of vector j is the axis value of point k_i, mode j), or the sample's
/// own rows of `vectors` otherwise (the kernels' load of one sample).
pub fn sample_vectors<'a>(
    params: &InteriorNdParams,
    vectors: &'a [f64],
    indices: &[u32],
    sample: usize,
    set: &'a mut [f64],
) -> &'a [f64] {
    let dims = params.dims as usize;
    let (stride, n) = (params.stride as usize, params.n_hi as usize);
    if params.input == INPUT_GRID {
        for i in 0..dims {
            let k = indices[sample * dims + i] as usize;
            for j in 0..n {
                set[j * dims + i] = vectors[(k - 1) * stride + j];
            }
        }
        set
    } else {
        &vectors[sample * stride * dims..(sample * stride + n) * dims]
    }
}

/// The dispatch: every sample of `params`, in parallel. `vectors` and `indices` as bindings 1
/// and 2; `codes` (2 per sample) and `margins` (1 per sample) as 5 and 6.
pub fn interior_nd(
    params: &InteriorNdParams,
    vectors: &[f64],
    indices: &[u32],
    codes: &mut [u32],
    margins: &mut [f64],
) {
    let dims = params.dims as usize;
    let n = params.n_hi as usize;
    let hull = if params.closed != 0 { Hull::Closed } else { Hull::Strict };
    codes[..2 * params.samples as usize]
        .par_chunks_mut(2)
        .zip(margins[..params.samples as usize].par_iter_mut())
        .enumerate()
        .for_each_init(
            || (Workspace::new(), vec![0.0; n * dims]),
            |(ws, set), (sample, (code, margin))| {
                let own = sample_vectors(params, vectors, indices, sample, set);
                let (verdict, first) = if params.search != 0 {
                    first_controllable(own, dims, params.n_lo, params.n_hi, hull, ws)
                } else {
                    (classify(own, dims, n, ws), None)
                };
                code[0] = verdict.class as u32;
                code[1] = first.unwrap_or(0);
                *margin = verdict.margin;
            },
        );
}

/// The verdict on one point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Verdict {
    /// Where 0 lies against the hull.
    pub class: Class,
    /// The LP optimum t* over the unit-normalised vectors: positive inside, 0 on the boundary,
    /// negative outside (minus infinity when 0 is not even in the affine hull); 0 for
    /// `degenerate` sets, which have no interior.
    pub margin: f64,
}

/// Scratch memory of one worker. It grows to the largest problem seen and is then reused.
#[derive(Clone, Debug, Default)]
pub struct Workspace {
    /// The normalised vectors, N rows of p.
    unit: Vec<f64>,
    /// Elimination copy for the rank.
    elim: Vec<f64>,
    /// The simplex tableau: p constraint rows, then the phase-2 and phase-1 objective rows;
    /// each row holds N mu columns, p artificial columns and the right-hand side.
    tableau: Vec<f64>,
    /// Copy of the pivot row.
    pivot_row: Vec<f64>,
    /// Basic variable of each constraint row.
    basis: Vec<usize>,
    /// Pivots taken by the last LP (both phases), for tests and benchmarks.
    pub pivots: usize,
    /// Whether the last LP hit the pivot cap (never expected).
    pub capped: bool,
}

impl Workspace {
    /// An empty workspace.
    pub fn new() -> Workspace {
        Workspace::default()
    }

    fn prepare(&mut self, dims: usize, n: usize) {
        let width = n + dims + 1;
        grow(&mut self.unit, n * dims);
        grow(&mut self.elim, n * dims);
        grow(&mut self.tableau, (dims + 2) * width);
        grow(&mut self.pivot_row, width);
        if self.basis.len() < dims {
            self.basis.resize(dims, 0);
        }
    }
}

/// Classifies the first `n` vectors of `vectors` (rows of `dims`).
pub fn classify(vectors: &[f64], dims: usize, n: usize, ws: &mut Workspace) -> Verdict {
    debug_assert!(vectors.len() >= n * dims && dims >= 1);
    ws.prepare(dims, n);
    normalise(&vectors[..n * dims], dims, &mut ws.unit[..n * dims]);
    if n < dims || rank(&ws.unit[..n * dims], dims, n, &mut ws.elim[..n * dims]) < dims {
        ws.pivots = 0;
        ws.capped = false;
        return Verdict {
            class: Class::Degenerate,
            margin: 0.0,
        };
    }
    if n == dims {
        // p independent vectors: V lambda = 0 forces lambda = 0, so sum lambda = 1 is out of
        // reach and 0 is not even in the affine hull. Decided here, exactly: for a nearly
        // singular (though full-rank) set the LP would see an almost-feasible system.
        ws.pivots = 0;
        ws.capped = false;
        return Verdict {
            class: Class::Outside,
            margin: f64::NEG_INFINITY,
        };
    }
    let margin = max_margin(dims, n, ws);
    Verdict {
        class: class_of_margin(margin),
        margin,
    }
}

/// The class of a full-rank set with LP optimum `margin`.
pub fn class_of_margin(margin: f64) -> Class {
    if margin > MARGIN_TOL {
        Class::Interior
    } else if margin >= -MARGIN_TOL {
        Class::Boundary
    } else {
        Class::Outside
    }
}

/// Scales every nonzero row to unit Euclidean norm.
#[inline(always)]
pub(crate) fn normalise(src: &[f64], dims: usize, dst: &mut [f64]) {
    let n = src.len() / dims;
    for j in 0..n {
        let row = j * dims;
        let mut norm2 = 0.0;
        for i in 0..dims {
            norm2 += src[row + i] * src[row + i];
        }
        let scale = if norm2 > 0.0 { 1.0 / norm2.sqrt() } else { 0.0 };
        for i in 0..dims {
            dst[row + i] = src[row + i] * scale;
        }
    }
}

/// Rank of the `n x dims` matrix `a` (unit rows), destroying `elim`.
#[inline(always)]
pub(crate) fn rank(a: &[f64], dims: usize, n: usize, elim: &mut [f64]) -> usize {
    elim.copy_from_slice(a);
    let mut rank = 0;
    for c in 0..dims {
        let mut best = 0.0;
        let mut best_row = rank;
        for r in rank..n {
            let x = elim[r * dims + c].abs();
            if x > best {
                best = x;
                best_row = r;
            }
        }
        if best <= RANK_REL_TOL {
            continue;
        }
        if best_row != rank {
            for k in c..dims {
                elim.swap(best_row * dims + k, rank * dims + k);
            }
        }
        // (The pivot row and the rows below it as slices: the same updates, vectorisable.)
        let (head, below) = elim[..n * dims].split_at_mut((rank + 1) * dims);
        let pivot_row = &head[rank * dims..];
        let pivot = pivot_row[c];
        for row in below.chunks_exact_mut(dims) {
            let f = row[c] / pivot;
            if f != 0.0 {
                for (x, &y) in row[c + 1..].iter_mut().zip(&pivot_row[c + 1..]) {
                    *x -= f * y;
                }
            }
            row[c] = 0.0;
        }
        rank += 1;
        if rank == n {
            break;
        }
    }
    rank
}

/// The LP optimum t* for the normalised vectors in `ws.unit` (module docs, step 3).
fn max_margin(dims: usize, n: usize, ws: &mut Workspace) -> f64 {
    let width = n + dims + 1;
    let rhs = width - 1;
    let (phase2, phase1) = (dims, dims + 1);
    let tab = &mut ws.tableau[..(dims + 2) * width];
    setup_tableau(&ws.unit[..n * dims], dims, n, tab, &mut ws.basis[..dims]);
    let inv_n = 1.0 / n as f64;
    ws.pivots = 0;
    ws.capped = false;
    let cap = PIVOT_CAP_FACTOR * (dims + n);
    let (p1, c1) = simplex(tab, &mut ws.pivot_row, &mut ws.basis, dims, width, phase1, n, cap);
    ws.pivots += p1;
    ws.capped |= c1;
    if -tab[phase1 * width + rhs] > FEASIBILITY_TOL {
        return f64::NEG_INFINITY;
    }
    // Artificials still basic (at zero): swap them for a mu column of their row if it has one;
    // a row without one is redundant and never limits a ratio.
    for i in 0..dims {
        if ws.basis[i] < n {
            continue;
        }
        let mut best = PIVOT_TOL;
        let mut col = usize::MAX;
        for j in 0..n {
            let x = tab[i * width + j].abs();
            if x > best {
                best = x;
                col = j;
            }
        }
        if col != usize::MAX {
            pivot(tab, &mut ws.pivot_row, dims + 2, width, i, col);
            ws.basis[i] = col;
            ws.pivots += 1;
        }
    }
    let (p2, c2) = simplex(tab, &mut ws.pivot_row, &mut ws.basis, dims, width, phase2, n, cap);
    ws.pivots += p2;
    ws.capped |= c2;
    let sum_mu = -tab[phase2 * width + rhs];
    (1.0 - sum_mu) * inv_n
}

/// The initial tableau of the LP for the unit vectors `unit` (module docs, step 3): the
/// constraint rows with their artificials basic, the phase-2 and the phase-1 objective rows.
/// Also the CPU path's (`kernels::lp::interior_nd_certified`) first step.
pub(crate) fn setup_tableau(unit: &[f64], dims: usize, n: usize, tab: &mut [f64], basis: &mut [usize]) {
    let width = n + dims + 1;
    let rhs = width - 1;
    let (phase2, phase1) = (dims, dims + 1);
    tab.fill(0.0);
    let inv_n = 1.0 / n as f64;
    for i in 0..dims {
        let mut mean = 0.0;
        for j in 0..n {
            mean += unit[j * dims + i];
        }
        mean *= inv_n;
        // Row i: sum_j mu_j (v_ji - c_i) = -c_i, signed so that the right-hand side is >= 0.
        let sign = if mean > 0.0 { -1.0 } else { 1.0 };
        for j in 0..n {
            tab[i * width + j] = sign * (unit[j * dims + i] - mean);
        }
        tab[i * width + n + i] = 1.0;
        tab[i * width + rhs] = -sign * mean;
        basis[i] = n + i;
    }
    for j in 0..n {
        // Phase 2 minimises sum mu; phase 1 the sum of the artificials, priced out of the basis.
        tab[phase2 * width + j] = 1.0;
        let mut s = 0.0;
        for i in 0..dims {
            s += tab[i * width + j];
        }
        tab[phase1 * width + j] = -s;
    }
    let mut b = 0.0;
    for i in 0..dims {
        b += tab[i * width + rhs];
    }
    tab[phase1 * width + rhs] = -b;
}

/// Minimises the objective in row `obj` over the first `cols` columns. Returns the pivots
/// taken and whether the cap stopped it.
#[allow(clippy::too_many_arguments)]
pub(crate) fn simplex(
    tab: &mut [f64],
    pivot_row: &mut [f64],
    basis: &mut [usize],
    rows: usize,
    width: usize,
    obj: usize,
    cols: usize,
    cap: usize,
) -> (usize, bool) {
    let rhs = width - 1;
    let mut streak = 0;
    for taken in 0..cap {
        let bland = streak >= DEGENERATE_STREAK;
        let mut col = usize::MAX;
        let mut best = -COST_TOL;
        for j in 0..cols {
            let d = tab[obj * width + j];
            if d < best {
                col = j;
                if bland {
                    break;
                }
                best = d;
            }
        }
        if col == usize::MAX {
            return (taken, false);
        }
        // Ratio test; ties go to the smallest basic index (Bland's leaving rule).
        let mut row = usize::MAX;
        let mut best_ratio = f64::INFINITY;
        for i in 0..rows {
            let a = tab[i * width + col];
            if a > PIVOT_TOL {
                let ratio = (tab[i * width + rhs] / a).max(0.0);
                if ratio < best_ratio || (ratio == best_ratio && basis[i] < basis[row]) {
                    best_ratio = ratio;
                    row = i;
                }
            }
        }
        if row == usize::MAX {
            // Unbounded: cannot happen (both objectives are bounded below by 0).
            return (taken, false);
        }
        streak = if best_ratio <= DEGENERATE_STEP { streak + 1 } else { 0 };
        pivot(tab, pivot_row, rows + 2, width, row, col);
        basis[row] = col;
    }
    (cap, true)
}

/// Gauss-Jordan pivot on (`r`, `c`) over all `rows_total` rows.
pub(crate) fn pivot(tab: &mut [f64], pivot_row: &mut [f64], rows_total: usize, width: usize, r: usize, c: usize) {
    let inv = 1.0 / tab[r * width + c];
    for k in 0..width {
        pivot_row[k] = tab[r * width + k] * inv;
        tab[r * width + k] = pivot_row[k];
    }
    tab[r * width + c] = 1.0;
    for i in 0..rows_total {
        if i == r {
            continue;
        }
        let f = tab[i * width + c];
        if f != 0.0 {
            for k in 0..width {
                tab[i * width + k] -= f * pivot_row[k];
            }
            tab[i * width + c] = 0.0;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn verdict(vs: &[&[f64]]) -> Verdict {
        let dims = vs[0].len();
        let flat: Vec<f64> = vs.iter().flat_map(|v| v.iter().copied()).collect();
        classify(&flat, dims, vs.len(), &mut Workspace::new())
    }

    #[test]
    fn small_cases_by_hand() {
        // The simplex around 0 in the plane: interior, margin 1/3 for equal weights.
        let v = verdict(&[&[1.0, 0.0], &[-0.5, 0.75f64.sqrt()], &[-0.5, -0.75f64.sqrt()]]);
        assert_eq!(v.class, Class::Interior);
        assert!((v.margin - 1.0 / 3.0).abs() < 1e-12, "{v:?}");
        // A zero vector with a spanning pair that is not positively spanning: boundary.
        assert_eq!(verdict(&[&[1.0, 0.0], &[0.0, 1.0], &[0.0, 0.0]]).class, Class::Boundary);
        // Opposite pair plus one side: boundary.
        assert_eq!(
            verdict(&[&[1.0, 0.0], &[-1.0, 0.0], &[0.0, 1.0]]).class,
            Class::Boundary
        );
        // A cone: outside.
        assert_eq!(verdict(&[&[1.0, 0.0], &[1.0, 1.0], &[0.0, 1.0]]).class, Class::Outside);
        // On a line: degenerate even though lambda > 0 exists.
        assert_eq!(verdict(&[&[1.0, 2.0], &[-2.0, -4.0]]).class, Class::Degenerate);
        // Fewer vectors than dimensions.
        assert_eq!(verdict(&[&[1.0, 0.0, 0.0], &[-1.0, 0.0, 0.0]]).class, Class::Degenerate);
        // p independent vectors: outside, never interior (dimension bound).
        let v = verdict(&[&[1.0, 0.0, 0.0], &[0.0, 1.0, 0.0], &[-1.0, -1.0, 1e-9]]);
        assert_eq!((v.class, v.margin), (Class::Outside, f64::NEG_INFINITY));
        // Full rank, affine hull missing 0: outside at minus infinity.
        let v = verdict(&[&[1.0, 0.0], &[1.0, 1.0]]);
        assert_eq!((v.class, v.margin), (Class::Outside, f64::NEG_INFINITY));
        // The cross-polytope in R^3: interior, margin 1/6.
        let v = verdict(&[
            &[1.0, 0.0, 0.0],
            &[-1.0, 0.0, 0.0],
            &[0.0, 1.0, 0.0],
            &[0.0, -1.0, 0.0],
            &[0.0, 0.0, 1.0],
            &[0.0, 0.0, -1.0],
        ]);
        assert_eq!(v.class, Class::Interior);
        assert!((v.margin - 1.0 / 6.0).abs() < 1e-12, "{v:?}");
    }
}
