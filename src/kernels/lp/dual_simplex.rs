//! A revised dual simplex for `minimise sum x subject to A x = b, x >= 0` (every cost 1), the
//! shape of both the n-dimensional test's LP (`kernels::lp::interior_nd_certified`) and the steering
//! policy's (`steer::lp`). CPU only: the WGSL kernels keep the dense two-phase tableau of
//! `kernels::cpu::interior_nd` (their mirror).
//!
//! Why a dual simplex. Give each row an artificial fixed at zero (bounds `[0, 0]`). The basis
//! of the artificials is then dual feasible (every structural reduced cost is its cost, 1)
//! and primal infeasible wherever `b != 0`, which is where a dual simplex starts: one phase,
//! no phase-1 objective. Each iteration takes the row whose basic variable is furthest out of
//! its bounds, weighted by dual steepest edge (`|x_r|^2 / |e_r B^-1|^2`, the weights kept
//! exactly: they fall out of the update of the explicit inverse), and the entering column from
//! a Harris two-pass ratio test (a tolerance `DUAL_TOL` on the reduced costs, the largest
//! pivot among the near ties).
//!
//! Why revised. `A` is read-only: an iteration is one pass over it (the pivot row
//! `alpha = e_r B^-1 A`), one column of it through the `m x m` inverse, and an `O(m^2)` update
//! of that inverse, against a rewrite of the whole `m x (n + m)` tableau in the dense form.
//!
//! Numerics. The inverse is updated in product form, so its error grows with the pivots. It is
//! refactored from the basis columns (LU with partial pivoting, the certificates'
//! `lu_factor`) every `REFACTOR_EVERY` pivots, on drift, and always before a result is returned: an optimum, an infeasible
//! row or an early stop is re-checked on fresh factors (primal values `B^-1 b`, duals
//! `1_B B^-1`, every reduced cost recomputed from `A`) and the iterations go on if it does
//! not hold there. What the callers build on the result is then checked again with rigorous
//! bounds (`kernels::lp::certificate`).
//!
//! Results:
//! - [`Outcome::Optimal`]: primal and dual feasible within the tolerances; the objective is
//!   `sum x_B`, the duals are [`DualWorkspace::duals`].
//! - [`Outcome::Infeasible`]: row `r` cannot be brought into its bounds: `y = sign e_r B^-1`
//!   has `y . A_j <= 0` for every column and `y . b > 0` (a Farkas ray, [`DualWorkspace::ray`]).
//! - [`Outcome::Above`]: the objective passed the caller's limit. The dual simplex keeps the
//!   duals feasible, so the objective only grows: the optimum is above the limit too, and
//!   the duals prove it (`y . A_j <= 1`, `y . b` above the limit).
//! - [`Outcome::Failed`]: the iteration cap or a singular basis: the caller falls back to the
//!   dense tableau (never seen in the tests; counted in `refactors`/`pivots` for benches).

/// A basic variable more than this out of its bounds is infeasible (the constraints' scale:
/// unit vectors, weights summing to at most 1).
pub const PRIMAL_TOL: f64 = 1e-9;
/// An artificial basic at more than this (in magnitude) is driven out. Far below
/// `PRIMAL_TOL`: an artificial left at 1e-10 relaxes its row by that much, and near-degenerate
/// sets have duals large enough (1e6 and more) to move the optimum by 1e-4 through it. One
/// that cannot be driven out (no entry of its row can pivot) and is within `PRIMAL_TOL` is left
/// basic (`stuck`): the callers treat a basic artificial as a possibly dependent row.
pub const ARTIFICIAL_TOL: f64 = 1e-13;
/// Reduced costs down to minus this count as nonnegative (the Harris tolerance).
pub const DUAL_TOL: f64 = 1e-9;
/// A pivot-row entry at or below this does not enter.
pub const ALPHA_TOL: f64 = 1e-11;
/// Pivots between two rebuilds of the inverse.
pub const REFACTOR_EVERY: usize = 128;
/// A Gauss-Jordan pivot below this (relative to the basis's largest entry) means a singular
/// basis.
const SINGULAR_TOL: f64 = 1e-13;
/// The most primal simplex pivots a warm start may take before it gives up and starts cold
/// (a cold solve of the steering LP at p = 60, N = 600 takes about 250). Along a steered
/// path at that size, with steps from the net motion (`steer::timing`), a cap of 120 let
/// half of the warm starts give up (290 pivots a decision on average, warm or cold); with
/// 400, 96 % start warm and a decision takes 180.
const PRIMAL_PHASE_PIVOTS: usize = 400;
/// Pivots after a rebuild during which the dual simplex pivots on although the pivot's two
/// computations (the entering column's entry and the pivot row's) disagree: so soon after a
/// rebuild the disagreement is the basis's conditioning, which fresh factors do not mend, and
/// rebuilding at each such pivot took one cold solve along the steering bench's p = 60 /
/// N = 600 path 397 rebuilds for 736 pivots (42 ms). Every exit is still taken on fresh
/// factors only.
const MISMATCH_GRACE: usize = 16;
/// How many times a result may fail its check on fresh factors before the solve gives up.
const RECHECKS: usize = 4;

use super::lu::{lu_factor_body, lu_solve, lu_solve_transposed};
use crate::kernels::grow;
use crate::kernels::simd::dot4 as dot;

/// How a solve ended (module docs).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Outcome {
    Optimal,
    Infeasible,
    Above,
    Failed,
}

/// Memory of one solver, grown to the largest problem seen, with the last basis.
#[derive(Clone, Debug, Default)]
pub struct DualWorkspace {
    m: usize,
    n: usize,
    /// The explicit inverse of the basis, row-major `m x m`.
    binv: Vec<f64>,
    /// `|row i of binv|^2`: the dual steepest-edge weights.
    weights: Vec<f64>,
    /// Values of the basic variables.
    pub xb: Vec<f64>,
    /// Reduced costs of the structural columns (those of basic columns are 0).
    d: Vec<f64>,
    /// The pivot row.
    alpha: Vec<f64>,
    /// The entering column through the inverse, and as it is in A.
    column: Vec<f64>,
    gathered: Vec<f64>,
    /// The basic variable of each row: `j < n` a column of A, `n + i` row i's artificial.
    pub basis: Vec<usize>,
    /// Per column of A, whether it is basic.
    basic: Vec<bool>,
    /// Per column of A, whether it is kept from entering (a warm start's dual infeasible
    /// columns, `solve_from`), and whether any is.
    masked: Vec<bool>,
    any_masked: bool,
    /// Per row, an artificial within `PRIMAL_TOL` that no column can replace (left basic).
    stuck: Vec<bool>,
    /// The LU factors of the basis (`m x m`) and their row permutation, from the last rebuild.
    lu: Vec<f64>,
    perm: Vec<usize>,
    /// Whether `binv` is the inverse of the current basis (false after a rebuild until a
    /// pivot needs it).
    inverse: bool,
    /// The duals of the last rebuild, `e_r B^-1` of the current pricing row, the last ray.
    pi: Vec<f64>,
    rho: Vec<f64>,
    ray: Vec<f64>,
    /// Pivots and rebuilds of the last solve, and how many of the pivots were a warm start's
    /// primal ones (`solve_from`).
    pub pivots: usize,
    pub primal_pivots: usize,
    pub refactors: usize,
}

/// The problem: `a` row-major `m x n` (`a[i * n + j]`), `b` of length m.
#[derive(Clone, Copy, Debug)]
pub struct Problem<'a> {
    pub a: &'a [f64],
    pub b: &'a [f64],
    pub m: usize,
    pub n: usize,
    /// `Some(s)` where the last `2 m` columns are `+s e_i, -s e_i` for each row i in turn
    /// (stored in `a` as well): the passes over A compute them from `y` directly
    /// ([`row_times_problem`]).
    pub signed_units: Option<f64>,
}

impl<'a> Problem<'a> {
    /// A problem whose columns are all stored and priced as they are (no signed units).
    pub fn dense(a: &'a [f64], b: &'a [f64], m: usize, n: usize) -> Problem<'a> {
        Problem {
            a,
            b,
            m,
            n,
            signed_units: None,
        }
    }
}

impl DualWorkspace {
    fn prepare(&mut self, m: usize, n: usize) {
        self.m = m;
        self.n = n;
        grow(&mut self.binv, m * m);
        grow(&mut self.lu, m * m);
        grow(&mut self.weights, m);
        grow(&mut self.xb, m);
        grow(&mut self.pi, m);
        grow(&mut self.rho, m);
        grow(&mut self.ray, m);
        grow(&mut self.d, n);
        grow(&mut self.alpha, n);
        grow(&mut self.column, m);
        grow(&mut self.gathered, m);
        self.perm.resize(m, 0);
        self.basis.resize(m, 0);
        self.basic.clear();
        self.basic.resize(n, false);
        self.masked.clear();
        self.masked.resize(n, false);
        self.any_masked = false;
        self.stuck.clear();
        self.stuck.resize(m, false);
        self.pivots = 0;
        self.primal_pivots = 0;
        self.refactors = 0;
    }

    /// The objective `sum x_B` over the structural basic variables.
    pub fn objective(&self) -> f64 {
        (0..self.m)
            .filter(|&i| self.basis[i] < self.n)
            .map(|i| self.xb[i])
            .sum()
    }

    /// Whether an artificial is still basic.
    pub fn artificial_basic(&self) -> bool {
        self.basis[..self.m].iter().any(|&j| j >= self.n)
    }

    /// The duals `y = 1_B B^-1` (structural basics cost 1, artificials 0) of the last result,
    /// from its fresh factors, into `y`.
    pub fn duals(&self, y: &mut [f64]) {
        y[..self.m].copy_from_slice(&self.pi[..self.m]);
    }

    /// The Farkas ray of an [`Outcome::Infeasible`] into `y`.
    pub fn ray(&self, y: &mut [f64]) {
        y[..self.m].copy_from_slice(&self.ray[..self.m]);
    }

    /// Solves from the artificial basis; stops early with [`Outcome::Above`] once the
    /// objective exceeds `limit` (infinity: never).
    pub fn solve(&mut self, lp: Problem, limit: f64, cap: usize) -> Outcome {
        self.prepare(lp.m, lp.n);
        self.cold(lp);
        self.iterate(lp, limit, cap)
    }

    /// Solves from the basis `warm` (column indices, `m` of them): at once where it is dual
    /// feasible; otherwise first without its dual infeasible columns, then primal simplex
    /// pivots bring them in (`primal_to_dual_feasible`); where that fails, from the
    /// artificial basis. Returns the outcome and whether it started warm (`pivots`
    /// counts every pivot, those of a primal phase that gave up included).
    pub fn solve_from(&mut self, lp: Problem, warm: &[usize], limit: f64, cap: usize) -> (Outcome, bool) {
        self.prepare(lp.m, lp.n);
        let mut seen = vec![false; lp.n + lp.m];
        if warm.len() == lp.m
            && warm
                .iter()
                .all(|&j| j < lp.n + lp.m && !std::mem::replace(&mut seen[j], true))
        {
            self.basis[..lp.m].copy_from_slice(warm);
            for &j in warm {
                if j < lp.n {
                    self.basic[j] = true;
                }
            }
            let ok = self.refactor(lp);
            if ok && self.dual_feasible(lp.n) {
                return (self.iterate(lp, limit, cap), true);
            }
            if ok {
                // A few reduced costs below zero: the dual simplex without those columns
                // (the restricted LP's optimum, primal feasible), then primal pivots bring
                // them in. Any other ending of the restricted solve proves nothing about the
                // whole LP: start cold.
                let mut any = false;
                for j in 0..lp.n {
                    self.masked[j] = self.d[j] < -DUAL_TOL;
                    any |= self.masked[j];
                }
                self.any_masked = any;
                let restricted = self.iterate(lp, f64::INFINITY, cap);
                self.masked[..lp.n].fill(false);
                self.any_masked = false;
                if restricted == Outcome::Optimal && self.primal_to_dual_feasible(lp, cap) {
                    return (self.iterate(lp, limit, cap), true);
                }
            }
            self.basic.iter_mut().for_each(|b| *b = false);
            self.stuck.iter_mut().for_each(|b| *b = false);
        }
        self.cold(lp);
        (self.iterate(lp, limit, cap), false)
    }

    fn dual_feasible(&self, n: usize) -> bool {
        self.d[..n].iter().all(|&d| d >= -DUAL_TOL)
    }

    fn primal_feasible(&self) -> bool {
        (0..self.m).all(|i| {
            if self.basis[i] >= self.n {
                self.xb[i].abs() <= ARTIFICIAL_TOL
            } else {
                self.xb[i] >= -PRIMAL_TOL
            }
        })
    }

    /// From a warm basis that is primal but not dual feasible (the last optimum of a nearby
    /// problem: a few reduced costs have crossed zero), primal simplex pivots (Dantzig's
    /// entering column, the textbook ratio test with artificials fixed at zero) until every
    /// reduced cost is nonnegative on fresh factors; the dual simplex then takes over (and
    /// finds the optimum at once, or mends the rounding). `false` where the basis is not
    /// primal feasible, or the phase gives up (an unbounded ray, which costs of 1 rule out
    /// but rounding might fake, or `PRIMAL_PHASE_PIVOTS`): the caller starts cold.
    fn primal_to_dual_feasible(&mut self, lp: Problem, cap: usize) -> bool {
        let (m, n) = (lp.m, lp.n);
        let cap = cap.min(PRIMAL_PHASE_PIVOTS);
        let mut since = 0;
        // Whether the factors were rebuilt since the last pivot: a pivot that disagrees with
        // itself on fresh factors would disagree again after every rebuild (the same basis
        // gives the same factors), so the phase gives up instead of rebuilding forever.
        let mut fresh = false;
        loop {
            if !self.primal_feasible() {
                return false;
            }
            let mut q = usize::MAX;
            let mut best = -DUAL_TOL;
            for j in 0..n {
                if !self.basic[j] && self.d[j] < best {
                    best = self.d[j];
                    q = j;
                }
            }
            if q == usize::MAX {
                if since == 0 {
                    return true;
                }
                // Exit only on fresh factors: refactor and price again.
                if !self.refactor(lp) {
                    return false;
                }
                (since, fresh) = (0, true);
                continue;
            }
            if self.pivots >= cap {
                return false;
            }
            if since >= REFACTOR_EVERY {
                if !self.refactor(lp) {
                    return false;
                }
                (since, fresh) = (0, true);
                continue;
            }
            if !self.inverse {
                self.invert();
            }
            self.entering_column(lp, q);
            // Ratio test: the basic variable that reaches its bound first as column q grows
            // (an artificial at its fixed zero blocks at once; the largest pivot on ties).
            let mut row = usize::MAX;
            let (mut ratio, mut piv) = (f64::INFINITY, 0.0f64);
            for i in 0..m {
                let w = self.column[i];
                let (blocks, t) = if self.basis[i] >= n {
                    (w.abs() > ALPHA_TOL, 0.0)
                } else {
                    (w > ALPHA_TOL, self.xb[i].max(0.0) / w)
                };
                if blocks && (t < ratio || (t == ratio && w.abs() > piv.abs())) {
                    ratio = t;
                    row = i;
                    piv = w;
                }
            }
            if row == usize::MAX {
                return false;
            }
            // The pivot row through the inverse, as the dual simplex's pricing makes it.
            self.rho[..m].copy_from_slice(&self.binv[row * m..(row + 1) * m]);
            row_times_problem(&self.rho[..m], lp, &mut self.alpha[..n]);
            for &j in &self.basis[..m] {
                if j < n {
                    self.alpha[j] = 0.0;
                }
            }
            if (piv - self.alpha[q]).abs() > 1e-8 * (1.0 + piv.abs()) {
                if fresh || !self.refactor(lp) {
                    return false;
                }
                (since, fresh) = (0, true);
                continue;
            }
            self.pivot(row, q, piv, n);
            fresh = false;
            // A basic value within PRIMAL_TOL below zero enters column q at that (tiny) negative
            // value: clamped, the next refactor recomputes it exactly.
            if self.xb[row] < 0.0 {
                self.xb[row] = 0.0;
            }
            since += 1;
            self.pivots += 1;
            self.primal_pivots += 1;
        }
    }

    /// Column `q` of the constraints through the inverse, into `column` (gathered once into
    /// `gathered`: A is row-major, its columns strided). Inlined, so that it takes the
    /// target features of the loop that calls it.
    #[inline(always)]
    fn entering_column(&mut self, lp: Problem, q: usize) {
        let (m, n) = (lp.m, lp.n);
        for (k, g) in self.gathered[..m].iter_mut().enumerate() {
            *g = lp.a[k * n + q];
        }
        for i in 0..m {
            self.column[i] = dot(&self.binv[i * m..(i + 1) * m], &self.gathered[..m]);
        }
    }

    fn cold(&mut self, lp: Problem) {
        let (m, n) = (lp.m, lp.n);
        self.binv[..m * m].fill(0.0);
        for i in 0..m {
            self.binv[i * m + i] = 1.0;
            self.weights[i] = 1.0;
            self.basis[i] = n + i;
            self.xb[i] = lp.b[i];
        }
        self.pi[..m].fill(0.0);
        self.d[..n].fill(1.0);
        self.inverse = true;
    }

    /// How far row i's basic variable is out of its bounds (signed; 0 inside).
    fn infeasibility(&self, i: usize) -> f64 {
        let x = self.xb[i];
        if self.basis[i] >= self.n {
            // An artificial: fixed at zero.
            if x.abs() > ARTIFICIAL_TOL && !self.stuck[i] {
                x
            } else {
                0.0
            }
        } else if x < -PRIMAL_TOL {
            x
        } else {
            0.0
        }
    }

    /// Compiled for the CPU's widest vector unit where it has AVX2 (`iterate_body` and what it
    /// inlines).
    fn iterate(&mut self, lp: Problem, limit: f64, cap: usize) -> Outcome {
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
                // SAFETY: the CPU has AVX2 and FMA (checked just above).
                return unsafe { self.iterate_avx2(lp, limit, cap) };
            }
        }
        self.iterate_body(lp, limit, cap)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn iterate_avx2(&mut self, lp: Problem, limit: f64, cap: usize) -> Outcome {
        self.iterate_body(lp, limit, cap)
    }

    /// The next step from the current factors: an exit, or the row and column to pivot on
    /// (the pivot row in `alpha`, `e_r B^-1` in `rho`).
    #[inline(always)]
    fn next_step(&mut self, lp: Problem, limit: f64) -> Step {
        let (m, n) = (lp.m, lp.n);
        if limit.is_finite() && self.objective() > limit {
            return Step::Exit(Outcome::Above);
        }
        // Pricing: dual steepest edge.
        let mut row = usize::MAX;
        let mut best = 0.0;
        for i in 0..m {
            let e = self.infeasibility(i);
            if e != 0.0 {
                let score = e * e / self.weights[i];
                if score > best {
                    best = score;
                    row = i;
                }
            }
        }
        if row == usize::MAX {
            return Step::Exit(Outcome::Optimal);
        }
        let sign = if self.xb[row] > 0.0 { 1.0 } else { -1.0 };
        if self.inverse {
            self.rho[..m].copy_from_slice(&self.binv[row * m..(row + 1) * m]);
        } else {
            self.rho[..m].fill(0.0);
            self.rho[row] = 1.0;
            lu_solve_transposed(
                &self.lu[..m * m],
                &self.perm[..m],
                m,
                &mut self.rho[..m],
                &mut self.column[..m],
            );
        }
        row_times_problem(&self.rho[..m], lp, &mut self.alpha[..n]);
        // Basic columns never enter (their entries are 0, or 1 for the leaving column, up
        // to rounding): zeroed, so that the passes below need no test of basic-ness.
        for &j in &self.basis[..m] {
            if j < n {
                self.alpha[j] = 0.0;
            }
        }
        if self.any_masked {
            for (a, &masked) in self.alpha[..n].iter_mut().zip(&self.masked[..n]) {
                if masked {
                    *a = 0.0;
                }
            }
        }
        match self.ratio_test(n, sign) {
            Some(q) => Step::Pivot(row, q),
            None if self.basis[row] >= n && self.xb[row].abs() <= PRIMAL_TOL => {
                // An artificial within tolerance that no column replaces: left basic.
                self.stuck[row] = true;
                Step::Again
            }
            None => {
                for (y, r) in self.ray[..m].iter_mut().zip(&self.rho[..m]) {
                    *y = sign * r;
                }
                Step::Exit(Outcome::Infeasible)
            }
        }
    }

    #[inline(always)]
    fn iterate_body(&mut self, lp: Problem, limit: f64, cap: usize) -> Outcome {
        let n = lp.n;
        // Whether the factors are fresh (nothing pivoted since the last rebuild, or the exact
        // identity of the cold start): an exit is taken only on fresh factors.
        let mut fresh = true;
        let mut since = 0;
        let mut rechecks = 0;
        loop {
            if self.pivots >= cap {
                return Outcome::Failed;
            }
            if since >= REFACTOR_EVERY {
                if !self.refactor(lp) {
                    return Outcome::Failed;
                }
                fresh = true;
                since = 0;
            }
            let (row, q) = match self.next_step(lp, limit) {
                Step::Pivot(row, q) => (row, q),
                Step::Again => continue,
                Step::Exit(outcome) if fresh => return outcome,
                Step::Exit(_) => {
                    rechecks += 1;
                    if rechecks > RECHECKS || !self.refactor(lp) {
                        return Outcome::Failed;
                    }
                    fresh = true;
                    since = 0;
                    continue;
                }
            };
            if !self.inverse {
                self.invert();
            }
            // The entering column through the inverse (column q gathered once: A is row-major,
            // its columns strided); its row-r entry is the pivot, and must agree with the pivot
            // row's (otherwise the factors have drifted: rebuild).
            self.entering_column(lp, q);
            let piv = self.column[row];
            if (piv - self.alpha[q]).abs() > 1e-8 * (1.0 + piv.abs()) && !fresh && since >= MISMATCH_GRACE {
                if !self.refactor(lp) {
                    return Outcome::Failed;
                }
                fresh = true;
                since = 0;
                continue;
            }
            self.pivot(row, q, piv, n);
            fresh = false;
            since += 1;
            self.pivots += 1;
        }
    }

    /// Harris's two passes over the candidates (`sign alpha_j > ALPHA_TOL`; basic columns have
    /// `alpha_j = 0`): the smallest ratio with the reduced costs relaxed by `DUAL_TOL`, then the
    /// largest pivot among the columns within it (the first such column on ties). Each pass
    /// keeps four independent lanes (no loop-carried chain; the result is the serial one).
    #[inline(always)]
    fn ratio_test(&self, n: usize, sign: f64) -> Option<usize> {
        let (alpha, d) = (&self.alpha[..n], &self.d[..n]);
        // max(d, 0) as a select (no NaN here), which compiles to one instruction.
        let positive = |d: f64| if d > 0.0 { d } else { 0.0 };
        let mut bounds = [f64::INFINITY; 4];
        let (ac, dc) = (alpha.chunks_exact(4), d.chunks_exact(4));
        let (ar, dr) = (ac.remainder(), dc.remainder());
        for (a4, d4) in ac.zip(dc) {
            for k in 0..4 {
                let a = sign * a4[k];
                let r = (positive(d4[k]) + DUAL_TOL) / a;
                bounds[k] = if (a > ALPHA_TOL) & (r < bounds[k]) {
                    r
                } else {
                    bounds[k]
                };
            }
        }
        for (k, (&a, &d)) in ar.iter().zip(dr).enumerate() {
            let a = sign * a;
            let r = (positive(d) + DUAL_TOL) / a;
            bounds[k] = if (a > ALPHA_TOL) & (r < bounds[k]) {
                r
            } else {
                bounds[k]
            };
        }
        let bound = bounds[0].min(bounds[1]).min(bounds[2].min(bounds[3]));
        if !bound.is_finite() {
            return None;
        }
        let mut largest = [0.0f64; 4];
        let mut at = [usize::MAX; 4];
        let mut lane = |j: usize, k: usize, a: f64, d: f64| {
            let a = sign * a;
            let take = (a > ALPHA_TOL) & (positive(d) <= bound * a) & (a > largest[k]);
            largest[k] = if take { a } else { largest[k] };
            at[k] = if take { j } else { at[k] };
        };
        for (c, (a4, d4)) in alpha.chunks_exact(4).zip(d.chunks_exact(4)).enumerate() {
            for k in 0..4 {
                lane(4 * c + k, k, a4[k], d4[k]);
            }
        }
        let tail = n - ar.len();
        for (k, (&a, &d)) in ar.iter().zip(dr).enumerate() {
            lane(tail + k, k, a, d);
        }
        let mut q = usize::MAX;
        let mut best = 0.0;
        for k in 0..4 {
            if at[k] != usize::MAX && (largest[k] > best || (largest[k] == best && at[k] < q)) {
                best = largest[k];
                q = at[k];
            }
        }
        (q != usize::MAX).then_some(q)
    }

    /// Column `q` enters at row `r` (pivot `piv`): primal values, reduced costs, the inverse
    /// and its row weights.
    #[inline(always)]
    fn pivot(&mut self, r: usize, q: usize, piv: f64, n: usize) {
        let m = self.m;
        let theta_p = self.xb[r] / piv;
        for i in 0..m {
            self.xb[i] -= theta_p * self.column[i];
        }
        self.xb[r] = theta_p;
        let theta_d = self.d[q] / self.alpha[q];
        // (The pivot row is zero on the basic columns: their reduced costs stay 0.)
        for (d, a) in self.d[..n].iter_mut().zip(&self.alpha[..n]) {
            *d -= theta_d * *a;
        }
        self.d[q] = 0.0;
        let leaving = self.basis[r];
        if leaving < n {
            self.basic[leaving] = false;
            self.d[leaving] = -theta_d;
        }
        self.basis[r] = q;
        self.basic[q] = true;
        let (before, rest) = self.binv[..m * m].split_at_mut(r * m);
        let (pivot_row, after) = rest.split_at_mut(m);
        let inv = 1.0 / piv;
        pivot_row.iter_mut().for_each(|x| *x *= inv);
        self.weights[r] = dot(pivot_row, pivot_row);
        for (i, row) in before.chunks_exact_mut(m).chain(after.chunks_exact_mut(m)).enumerate() {
            let i = if i < r { i } else { i + 1 };
            let f = self.column[i];
            if f != 0.0 {
                self.weights[i] = update_and_square(row, pivot_row, f);
            }
        }
    }

    /// Factors the basis afresh (LU with partial pivoting, `P B = L U`), then the primal values
    /// `B^-1 b`, the duals `B^-T 1_B` and every reduced cost from them. The explicit inverse is
    /// rebuilt only when a pivot needs it ([`Self::invert`]). `false` where the basis is
    /// singular.
    #[inline(always)]
    fn refactor(&mut self, lp: Problem) -> bool {
        let (m, n) = (lp.m, lp.n);
        let lu = &mut self.lu[..m * m];
        let mut scale = 0.0f64;
        for (c, &j) in self.basis[..m].iter().enumerate() {
            for i in 0..m {
                let v = if j < n {
                    lp.a[i * n + j]
                } else if j - n == i {
                    1.0
                } else {
                    0.0
                };
                lu[i * m + c] = v;
                scale = scale.max(v.abs());
            }
        }
        // P B = L U (the certificates' factorisation), then a relative test of the pivots.
        if !lu_factor_body(lu, &mut self.perm[..m], m) || (0..m).any(|c| !(lu[c * m + c].abs() > SINGULAR_TOL * scale))
        {
            return false;
        }
        let lu = &self.lu[..m * m];
        let perm = &self.perm[..m];
        self.xb[..m].copy_from_slice(&lp.b[..m]);
        lu_solve(lu, perm, m, &mut self.xb[..m], &mut self.column[..m]);
        for (c, &j) in self.basis[..m].iter().enumerate() {
            self.pi[c] = if j < n { 1.0 } else { 0.0 };
        }
        lu_solve_transposed(lu, perm, m, &mut self.pi[..m], &mut self.column[..m]);
        row_times_problem(&self.pi[..m], lp, &mut self.alpha[..n]);
        for j in 0..n {
            self.d[j] = if self.basic[j] { 0.0 } else { 1.0 - self.alpha[j] };
        }
        self.inverse = false;
        self.refactors += 1;
        true
    }

    /// The explicit inverse (and its row weights) from the factors: row r is `B^-T e_r`.
    #[inline(always)]
    fn invert(&mut self) {
        let m = self.m;
        for r in 0..m {
            let row = &mut self.binv[r * m..(r + 1) * m];
            row.fill(0.0);
            row[r] = 1.0;
            lu_solve_transposed(&self.lu[..m * m], &self.perm[..m], m, row, &mut self.column[..m]);
            self.weights[r] = dot(row, row);
        }
        self.inverse = true;
    }
}

/// What [`DualWorkspace::next_step`] found.
enum Step {
    Exit(Outcome),
    Pivot(usize, usize),
    /// Price again (a row was set aside).
    Again,
}

/// `row -= f pivot_row`, returning `|row|^2` summed as `simd::dot4` sums it (one pass instead of
/// two: the same bits).
#[inline(always)]
fn update_and_square(row: &mut [f64], pivot_row: &[f64], f: f64) -> f64 {
    let mut acc = [0.0; 4];
    let (rc, pc) = (row.chunks_exact_mut(4), pivot_row.chunks_exact(4));
    let tail = rc.len() * 4;
    for (a, b) in rc.zip(pc) {
        for k in 0..4 {
            a[k] -= f * b[k];
            acc[k] += a[k] * a[k];
        }
    }
    let mut s = (acc[0] + acc[1]) + (acc[2] + acc[3]);
    for (a, b) in row[tail..].iter_mut().zip(&pivot_row[tail..]) {
        *a -= f * *b;
        s += *a * *a;
    }
    s
}

/// `out = y^T A` for an LP's matrix: one pass over A, row by row (rows whose `y_i` is 0
/// skipped: the early inverses are sparse), in the CPU's widest vector unit; where the problem
/// ends in signed unit columns (`Problem::signed_units`) those are `+-s y_i` at once instead of
/// a pass over their zeros (the same values, bit for bit: the dense pass adds exact zeros).
pub fn row_times_problem(y: &[f64], lp: Problem, out: &mut [f64]) {
    match lp.signed_units {
        None => row_times_columns(y, lp.a, lp.n, lp.n, out),
        Some(s) => {
            let dense = lp.n - 2 * lp.m;
            row_times_columns(y, lp.a, lp.n, dense, out);
            for (i, &yi) in y[..lp.m].iter().enumerate() {
                let (plus, minus) = if yi != 0.0 { (yi * s, yi * -s) } else { (0.0, 0.0) };
                out[dense + 2 * i] = plus;
                out[dense + 2 * i + 1] = minus;
            }
        }
    }
}

/// `out[..cols] = y^T A[.., ..cols]` for `A` row-major with rows of `stride` (`cols` of them
/// read).
fn row_times_columns(y: &[f64], a: &[f64], stride: usize, cols: usize, out: &mut [f64]) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx512f") {
            // SAFETY: the CPU has AVX-512F (checked just above).
            return unsafe { row_times_columns_avx512(y, a, stride, cols, out) };
        }
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
            // SAFETY: the CPU has AVX2 and FMA (checked just above).
            return unsafe { row_times_columns_avx2(y, a, stride, cols, out) };
        }
    }
    row_times_columns_portable(y, a, stride, cols, out);
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn row_times_columns_avx512(y: &[f64], a: &[f64], stride: usize, cols: usize, out: &mut [f64]) {
    row_times_columns_portable(y, a, stride, cols, out);
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn row_times_columns_avx2(y: &[f64], a: &[f64], stride: usize, cols: usize, out: &mut [f64]) {
    row_times_columns_portable(y, a, stride, cols, out);
}

#[inline(always)]
fn row_times_columns_portable(y: &[f64], a: &[f64], stride: usize, cols: usize, out: &mut [f64]) {
    let out = &mut out[..cols];
    out.fill(0.0);
    let row = |i: usize| &a[i * stride..i * stride + cols];
    // The rows with y_i != 0, four at a time: each pass over `out` adds four rows (one load
    // and one store of `out` per four products, where a row at a time stores once per product).
    let mut rows = [0usize; 4];
    let mut k = 0;
    for (i, &yi) in y.iter().enumerate() {
        if yi != 0.0 {
            rows[k] = i;
            k += 1;
            if k == 4 {
                let [r0, r1, r2, r3] = rows;
                let (y0, y1, y2, y3) = (y[r0], y[r1], y[r2], y[r3]);
                let (a0, a1, a2, a3) = (row(r0), row(r1), row(r2), row(r3));
                for j in 0..cols {
                    out[j] += (y0 * a0[j] + y1 * a1[j]) + (y2 * a2[j] + y3 * a3[j]);
                }
                k = 0;
            }
        }
    }
    for &i in &rows[..k] {
        let yi = y[i];
        for (o, x) in out.iter_mut().zip(row(i)) {
            *o += yi * *x;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A small deterministic generator (the tests' own; no dependency).
    fn lcg(state: &mut u64) -> f64 {
        *state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((*state >> 11) as f64) / ((1u64 << 53) as f64) - 0.5
    }

    #[test]
    fn signed_unit_columns_price_as_the_dense_pass_does() {
        // The steering LP's deviation columns +-e_i / lambda: computed from y directly, bit for
        // bit the dense pass's values (zeros in y included).
        let mut s = 11u64;
        for trial in 0..50 {
            let m = 1 + trial % 13;
            let dense = m + trial % 17;
            let n = dense + 2 * m;
            let unit = 1.0 / 1000.0;
            let mut a: Vec<f64> = (0..m * n).map(|_| lcg(&mut s)).collect();
            for i in 0..m {
                for j in dense..n {
                    a[i * n + j] = 0.0;
                }
                a[i * n + dense + 2 * i] = unit;
                a[i * n + dense + 2 * i + 1] = -1.0 / 1000.0;
            }
            let y: Vec<f64> = (0..m).map(|i| if i % 3 == 1 { 0.0 } else { lcg(&mut s) }).collect();
            let b = vec![0.0; m];
            let lp = Problem::dense(&a, &b, m, n);
            let (mut full, mut units) = (vec![0.0; n], vec![0.0; n]);
            row_times_problem(&y, lp, &mut full);
            row_times_problem(
                &y,
                Problem {
                    signed_units: Some(unit),
                    ..lp
                },
                &mut units,
            );
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&full), bits(&units), "trial {trial}");
            // The control: another scale is seen.
            if y.iter().any(|&v| v != 0.0) {
                row_times_problem(
                    &y,
                    Problem {
                        signed_units: Some(unit * 1.5),
                        ..lp
                    },
                    &mut units,
                );
                assert_ne!(bits(&full), bits(&units), "trial {trial}");
            }
        }
    }

    #[test]
    fn a_small_lp_by_hand() {
        // x1 + x2 = 1, x1 - x2 = 0.5: x = (0.75, 0.25) with objective 1 (the only solution).
        let a = [1.0, 1.0, 1.0, -1.0];
        let b = [1.0, 0.5];
        let mut ws = DualWorkspace::default();
        let out = ws.solve(Problem::dense(&a, &b, 2, 2), f64::INFINITY, 100);
        assert_eq!(out, Outcome::Optimal);
        assert!((ws.objective() - 1.0).abs() < 1e-12);
        // x1 + x2 = -1 has no nonnegative solution: the ray y = -1 has y.A <= 0, y.b > 0.
        let out = ws.solve(Problem::dense(&[1.0, 1.0], &[-1.0], 1, 2), f64::INFINITY, 100);
        assert_eq!(out, Outcome::Infeasible);
        let mut y = [0.0];
        ws.ray(&mut y);
        assert!(y[0] < 0.0, "{y:?}");
    }

    #[test]
    fn a_warm_start_from_a_nearby_problems_basis_finds_the_cold_optimum() {
        // As a tracking loop asks them: the last optimum's basis on a perturbed matrix and
        // right-hand side is often neither primal nor dual feasible; the masked dual solve and
        // the primal pivots must still end at the cold solve's optimum.
        let mut s = 3u64;
        let (mut compared, mut mended, mut moved) = (0, 0, 0);
        for trial in 0..300 {
            let m = 3 + trial % 12;
            let n = 3 * m + (trial * 7) % 30;
            let a: Vec<f64> = (0..m * n).map(|_| lcg(&mut s)).collect();
            // b in the cone of the first m columns' positive mix: feasible.
            let b: Vec<f64> = (0..m).map(|i| (0..m).map(|j| a[i * n + j] * 0.5).sum()).collect();
            let mut ws = DualWorkspace::default();
            if ws.solve(Problem::dense(&a, &b, m, n), f64::INFINITY, 10_000) != Outcome::Optimal {
                continue;
            }
            let basis = ws.basis[..m].to_vec();
            let before = ws.objective();
            let eps = 0.02 * (1 + trial % 5) as f64;
            let a2: Vec<f64> = a.iter().map(|v| v + eps * lcg(&mut s)).collect();
            let b2: Vec<f64> = b.iter().map(|v| v + eps * lcg(&mut s)).collect();
            let lp = Problem::dense(&a2, &b2, m, n);
            let mut cold = DualWorkspace::default();
            let expected = cold.solve(lp, f64::INFINITY, 10_000);
            let mut warm = DualWorkspace::default();
            let (got, was_warm) = warm.solve_from(lp, &basis, f64::INFINITY, 10_000);
            assert_eq!(got, expected, "trial {trial}");
            if expected == Outcome::Optimal {
                assert!(
                    (warm.objective() - cold.objective()).abs() < 1e-9 * (1.0 + cold.objective()),
                    "trial {trial}: warm {} cold {}",
                    warm.objective(),
                    cold.objective()
                );
                compared += 1;
                mended += (was_warm && warm.primal_pivots > 0) as usize;
                // The control: the perturbation changed the optimum, so agreeing is not
                // just finding the old one again.
                moved += ((cold.objective() - before).abs() > 1e-6) as usize;
            }
        }
        assert!(
            compared > 150 && mended > 60 && moved > 150,
            "{compared} {mended} {moved}"
        );
    }

    #[test]
    fn random_lps_meet_their_optimality_conditions_and_warm_starts_agree() {
        let mut s = 7u64;
        let (mut optimal, mut infeasible) = (0, 0);
        for trial in 0..300 {
            let m = 2 + trial % 9;
            let n = m + 1 + (trial * 7) % 40;
            let a: Vec<f64> = (0..m * n).map(|_| lcg(&mut s)).collect();
            let b: Vec<f64> = (0..m).map(|_| lcg(&mut s)).collect();
            let lp = Problem::dense(&a, &b, m, n);
            let mut ws = DualWorkspace::default();
            match ws.solve(lp, f64::INFINITY, 10_000) {
                Outcome::Optimal => {
                    optimal += 1;
                    // Primal: A x = b, x >= 0, no artificial left at a nonzero value.
                    let mut x = vec![0.0; n];
                    for i in 0..m {
                        let j = ws.basis[i];
                        if j < n {
                            x[j] = ws.xb[i];
                            assert!(ws.xb[i] >= -PRIMAL_TOL);
                        } else {
                            assert!(ws.xb[i].abs() <= PRIMAL_TOL);
                        }
                    }
                    for i in 0..m {
                        let r: f64 = (0..n).map(|j| a[i * n + j] * x[j]).sum::<f64>() - b[i];
                        assert!(r.abs() < 1e-9, "trial {trial} row {i}: {r}");
                    }
                    // Dual: y.A_j <= 1, y.b = objective (strong duality).
                    let mut y = vec![0.0; m];
                    ws.duals(&mut y);
                    for j in 0..n {
                        let yj: f64 = (0..m).map(|i| y[i] * a[i * n + j]).sum();
                        assert!(yj <= 1.0 + 1e-8, "trial {trial} column {j}: {yj}");
                    }
                    let yb: f64 = y.iter().zip(&b).map(|(p, q)| p * q).sum();
                    assert!((yb - ws.objective()).abs() < 1e-8 * (1.0 + yb.abs()), "trial {trial}");
                    // From its own optimal basis, a warm start takes no pivot.
                    let basis = ws.basis[..m].to_vec();
                    let objective = ws.objective();
                    let mut warm = DualWorkspace::default();
                    let (out, was_warm) = warm.solve_from(lp, &basis, f64::INFINITY, 10_000);
                    assert_eq!((out, was_warm, warm.pivots), (Outcome::Optimal, true, 0));
                    assert!((warm.objective() - objective).abs() < 1e-10);
                }
                Outcome::Infeasible => {
                    infeasible += 1;
                    let mut y = vec![0.0; m];
                    ws.ray(&mut y);
                    for j in 0..n {
                        let yj: f64 = (0..m).map(|i| y[i] * a[i * n + j]).sum();
                        assert!(yj <= 1e-9, "trial {trial} column {j}: {yj}");
                    }
                    let yb: f64 = y.iter().zip(&b).map(|(p, q)| p * q).sum();
                    assert!(yb > 0.0, "trial {trial}");
                }
                other => panic!("trial {trial}: {other:?}"),
            }
        }
        // Both kinds occur (the checks above are not vacuous).
        assert!(optimal > 50 && infeasible > 20, "{optimal} {infeasible}");
    }
}
