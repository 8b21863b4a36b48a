//! The n-dimensional test as the CPU runs it: the LP of `kernels::cpu::interior_nd` (the WGSL
//! kernels' mirror, which stays line for line what the kernels do), with less work and with
//! certified verdicts.
//!
//! Against the mirror:
//! 1. **Early stop.** Phase 1 ends at a vertex with weights `lambda = mu + t 1`; phase 2 can
//!    only raise t. Where that vertex already has `t > MARGIN_TOL` the verdict is `interior`
//!    and the LP stops ([`MarginMode::Verdict`]); the margin reported is then that vertex's
//!    t, a lower bound on t* ([`Verdict::margin_is_bound`]). [`MarginMode::Exact`] runs
//!    phase 2 as the mirror does and reports t* itself.
//! 2. **Rank from the basis.** A phase-1 basis free of artificials is p independent columns,
//!    so the rank elimination runs only where an artificial stays basic or phase 1 finds the
//!    LP infeasible (there it tells `degenerate` from `outside`).
//! 3. **Certificates** (`kernels::lp::certificate`). An `interior` verdict is proven by weights
//!    `w > 0` with `V w = 0` on p independent vectors, an `outside` verdict by a direction y
//!    with `y . v_j < 0` for all j (from the LP's duals), both checked with rigorous
//!    floating-point bounds on the input vectors. A verdict whose certificate does not verify
//!    is [`Certainty::Uncertain`]: its class is still the floating-point one, and the callers
//!    count it apart. `boundary` (|t*| within the band) and `degenerate` (rank below p by the
//!    elimination's tolerance) are tolerance verdicts by definition ([`Certainty::Tolerance`]).
//!
//! 4. **The revised dual simplex** (`kernels::lp::dual_simplex`) for p >= [`DUAL_MIN_DIMS`]: one
//!    phase from the artificial basis, dual steepest edge, the constraint matrix read-only, the
//!    result re-checked on fresh factors; it reaches interior verdicts at the optimum (exact
//!    margin) and stops outside verdicts early (the margin an upper bound). Its verdict stands
//!    only where its certificate verifies; elsewhere (it gave up, or could not prove its
//!    verdict: the ill-conditioned band) the dense tableau solves the LP, so that every
//!    unproven verdict is the dense path's.
//! 5. **Balanced weights first** (`kernels::lp::projection`), in `MarginMode::Verdict` where
//!    [`tries_balance`] says: the least-squares weights nearest uniform, kept only where the
//!    basis-free certificate (`certificate::interior_from_gram`, which also proves rank p)
//!    verifies; then the verdict is `interior` with the smallest weight as its margin (a lower
//!    bound on t*), and no LP runs. Otherwise the LP decides as above.
//! 6. **The dense tableau's pivots** update the mu columns and the right-hand side only (the
//!    mirror's bits there); the duals of its outside verdicts come from fresh LU factors of the
//!    basis (`tableau_duals`) instead of the artificials' columns.
//!
//! The class is the LP's whether or not it is checked (the certificate only labels it). It is
//! the mirror's except where the skipped rank test would have said `degenerate`: a set whose
//! elimination pivots fall below `RANK_REL_TOL` but whose simplex reaches an interior vertex on
//! a full basis is `interior` here, either certified (then the mirror's `degenerate` was the
//! tolerance's artefact: the vectors as given do span R^p positively) or uncertain (the
//! ill-conditioned band, p = 60 with N = 61..64 or so). Every other verdict runs the rank test
//! as the mirror does, first. A verdict from balanced weights is proven, so it is the LP's
//! class wherever the LP is right (on every workload compared so far: docs/many-particles.md).

use super::certificate::{
    BalancedScratch, CertScratch, equal_level_direction, interior_from_gram, proves_interior, proves_interior_balanced,
    separates,
};
use super::dual_simplex::{DualWorkspace, Outcome, Problem};
use super::lu::{lu_factor, lu_solve};
use super::projection::{ProjectionScratch, balanced_weights};
use super::tableau::{drive_out_artificials, simplex};
use crate::kernels::class::Class;
use crate::kernels::cpu::interior_nd::{
    FEASIBILITY_TOL, MARGIN_TOL, PIVOT_CAP_FACTOR, class_of_margin, normalise, rank, setup_tableau,
};
use crate::kernels::grow;

/// How far a classification takes the LP.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MarginMode {
    /// Stop as soon as the class is decided (the margin of `interior` is a lower bound).
    Verdict,
    /// Always solve to the optimum: the margin is t* (as in the mirror).
    Exact,
}

/// Whether a verdict is proven.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Certainty {
    /// Its certificate verified with rigorous error bounds (or it holds exactly: fewer than p
    /// vectors are degenerate).
    Certified,
    /// `boundary` or `degenerate`: decided by a tolerance band, not by a certificate.
    Tolerance,
    /// An `interior` or `outside` verdict whose certificate did not verify: floating point
    /// cannot tell here.
    Uncertain,
    /// Not checked (the classification was asked for without certificates).
    Unchecked,
}

/// The verdict on one point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Verdict {
    /// Where 0 lies against the hull.
    pub class: Class,
    /// t* (or, where `margin_is_bound`, a bound on it toward zero: a lower bound for
    /// `interior`, an upper bound for `outside`); minus infinity where 0 is not in
    /// the affine hull; 0 for degenerate sets.
    pub margin: f64,
    /// Whether `margin` is a bound rather than t* itself.
    pub margin_is_bound: bool,
    /// Whether a certificate decided the class.
    pub certainty: Certainty,
}

impl Verdict {
    fn new(class: Class, margin: f64, certainty: Certainty) -> Verdict {
        Verdict {
            class,
            margin,
            margin_is_bound: false,
            certainty,
        }
    }

    /// Whether the verdict counts as decided (certified or a tolerance class).
    pub fn decided(&self) -> bool {
        matches!(self.certainty, Certainty::Certified | Certainty::Tolerance)
    }
}

/// What proves (or would prove) the last verdict: recorded by every classification, cheap
/// (O(p) numbers), and checked later by [`verify`] on the same vectors.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Evidence {
    kind: EvidenceKind,
    /// Mode count of the classification it belongs to.
    n: usize,
    /// `interior`: the vertex's t.
    t: f64,
    /// `interior`: the basic column of each row.
    basis: Vec<usize>,
    /// `interior`: the basic mu of each row; `outside`: the separating direction y.
    values: Vec<f64>,
    /// Whether the classification that recorded it verified it already (on its own vectors:
    /// the threshold search's walk then need not check it again).
    pub(super) proven: bool,
}

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(super) enum EvidenceKind {
    /// Nothing to check: the verdict holds exactly (fewer than p vectors).
    #[default]
    Exact,
    /// A tolerance class (`boundary`, `degenerate`).
    Tolerance,
    /// `interior` with weights from a basis.
    Interior,
    /// `outside` with a direction from the duals.
    Outside,
    /// `outside` for p independent vectors (the direction comes from a fresh factorisation).
    Square,
    /// An `interior` vertex with an artificial still basic: no basis to prove it on.
    Unprovable,
    /// `interior` with balanced weights (`kernels::lp::projection`): `values` holds all N of them, on
    /// the unit vectors (`certificate::proves_interior_balanced`).
    Weights,
}

impl Evidence {
    pub(super) fn set(&mut self, kind: EvidenceKind, n: usize) {
        self.kind = kind;
        self.n = n;
        self.proven = false;
    }
}

/// Scratch memory of one worker, grown to the largest problem seen.
#[derive(Clone, Debug, Default)]
pub struct Workspace {
    unit: Vec<f64>,
    elim: Vec<f64>,
    tableau: Vec<f64>,
    pivot_row: Vec<f64>,
    basis: Vec<usize>,
    /// Weights for the interior certificate.
    weights: Vec<f64>,
    cert: CertScratch,
    balanced_cert: BalancedScratch,
    /// The revised dual simplex's constraint matrix (`dims x n`, row-major), right-hand side
    /// and memory.
    matrix: Vec<f64>,
    rhs: Vec<f64>,
    /// A row permutation (the dense path's duals).
    perm: Vec<usize>,
    dual: DualWorkspace,
    projection: ProjectionScratch,
    /// Whether every verdict comes from an LP (default: no, balanced weights are tried first
    /// where [`tries_balance`] says; for comparisons).
    pub lp_only: bool,
    /// Verdicts taken from balanced weights, and tries that fell through to the LP, since the
    /// workspace was made.
    pub balanced: usize,
    /// Tries of balanced weights that fell through to the LP.
    pub balance_misses: usize,
    /// Interior vertices of an LP proven by the Gram matrix's check (not the basis's).
    pub gram_proofs: usize,
    /// LPs the dual simplex handed back to the dense tableau (cap, singular basis, or a
    /// verdict it could not prove), since the workspace was made.
    pub fallbacks: usize,
    /// Which LP algorithm runs (for comparisons; `Auto` by default).
    pub algorithm: Algorithm,
    /// Whether the threshold search gallops up from its lowest N before bisecting (default:
    /// no). Measured at p = 60, N = 61..600 it is 1.2x faster (7.3-7.5 ms a sample against
    /// 8.5-10.5; equal at p = 30 and p = 10), but it probes other N than the bisection, and
    /// where a `degenerate` verdict of the rank tolerance contradicts a certified `interior`
    /// one at another N the threshold found depends on which N were probed: on 1,000 samples
    /// at p = 60 at least three thresholds moved (one from 129 to 63), on 200 per p at
    /// p = 40..44 at least three. Until tolerance verdicts are reconciled with the
    /// certificates the default stays the bisection, whose thresholds are today's.
    pub gallop: bool,
    /// The evidence of the last classification.
    pub evidence: Evidence,
    /// Whether the last classification ran the rank elimination.
    rank_tested: bool,
    /// Pivots taken by the last LP (both phases), for tests and benchmarks.
    pub pivots: usize,
    /// Whether the last LP hit the pivot cap (never expected).
    pub capped: bool,
}

impl Workspace {
    /// An empty workspace, with the default settings.
    pub fn new() -> Workspace {
        Workspace::default()
    }

    fn prepare(&mut self, dims: usize, n: usize) {
        let width = n + dims + 1;
        grow(&mut self.unit, n * dims);
        grow(&mut self.elim, n * dims);
        grow(&mut self.tableau, (dims + 2) * width);
        grow(&mut self.pivot_row, width);
        grow(&mut self.weights, n);
        grow(&mut self.evidence.values, dims);
        grow(&mut self.matrix, dims * n);
        grow(&mut self.rhs, dims);
        if self.basis.len() < dims {
            self.basis.resize(dims, 0);
        }
        if self.evidence.basis.len() < dims {
            self.evidence.basis.resize(dims, 0);
        }
    }
}

/// Classifies the first `n` vectors of `vectors` (rows of `dims`), with its certificate
/// checked when `check` (otherwise `Certainty::Unchecked`, and `ws.evidence` holds what
/// [`verify`] can check later).
pub fn classify(vectors: &[f64], dims: usize, n: usize, mode: MarginMode, check: bool, ws: &mut Workspace) -> Verdict {
    let mut v = classify_unchecked(vectors, dims, n, mode, ws);
    // (A verdict of the dual simplex arrives certified: it was checked to be kept.)
    if check && v.certainty != Certainty::Certified {
        // The class is the LP's either way: the certificate only says whether it is proven.
        v.certainty = verify_own(vectors, dims, ws);
    }
    v
}

pub(super) fn classify_unchecked(
    vectors: &[f64],
    dims: usize,
    n: usize,
    mode: MarginMode,
    ws: &mut Workspace,
) -> Verdict {
    debug_assert!(vectors.len() >= n * dims && dims >= 1);
    ws.prepare(dims, n);
    ws.pivots = 0;
    ws.capped = false;
    ws.rank_tested = false;
    ws.projection.gram_of = None;
    let vectors = &vectors[..n * dims];
    normalise_wide(vectors, dims, &mut ws.unit[..n * dims]);
    if n < dims {
        ws.evidence.set(EvidenceKind::Exact, n);
        return Verdict::new(Class::Degenerate, 0.0, Certainty::Certified);
    }
    if n == dims {
        // p vectors: degenerate, or independent and then 0 is not in their affine hull.
        if rank(&ws.unit[..n * dims], dims, n, &mut ws.elim[..n * dims]) < dims {
            ws.evidence.set(EvidenceKind::Tolerance, n);
            return Verdict::new(Class::Degenerate, 0.0, Certainty::Tolerance);
        }
        ws.evidence.set(EvidenceKind::Square, n);
        return Verdict::new(Class::Outside, f64::NEG_INFINITY, Certainty::Unchecked);
    }
    solve(vectors, dims, n, mode, ws)
}

/// [`verify`] on the workspace's own evidence (taken out and put back: no copy), for an
/// `interior` vertex first by the basis-free check on the unit vectors' Gram matrix where that
/// is cheaper than the basis's O(p^3) one: already computed (balanced weights were tried), or
/// `N <= 3 p` (the Gram matrix costs `p^2 N / 2` against some `3 p^3` for the basis's check).
/// At p = 60 / N = 80 (300 continuous samples) it proves 67 of the 89 interior vertices.
pub(super) fn verify_own(vectors: &[f64], dims: usize, ws: &mut Workspace) -> Certainty {
    // (Below GRAM_PROOF_MIN_DIMS the basis's check is as cheap: the paper's sweep, p <= 10.)
    let n = ws.evidence.n;
    if ws.evidence.kind == EvidenceKind::Interior
        && dims >= GRAM_PROOF_MIN_DIMS
        && (ws.projection.gram_of == Some((dims, n)) || n <= 3 * dims)
        && vertex_by_gram(vectors, dims, ws)
    {
        ws.gram_proofs += 1;
        ws.evidence.proven = true;
        return Certainty::Certified;
    }
    let mut evidence = std::mem::take(&mut ws.evidence);
    let certainty = verify(vectors, dims, &evidence, ws);
    evidence.proven = certainty == Certainty::Certified;
    ws.evidence = evidence;
    certainty
}

/// From this many dimensions on, LP interior vertices try the Gram matrix's check first.
const GRAM_PROOF_MIN_DIMS: usize = 40;

/// Whether the vertex in `ws.evidence` (weights `t + mu`) is proven interior by
/// `certificate::interior_from_gram` on the unit vectors of this classification.
fn vertex_by_gram(vectors: &[f64], dims: usize, ws: &mut Workspace) -> bool {
    let e = &ws.evidence;
    let n = e.n;
    ws.projection.ensure_gram(&ws.unit[..n * dims], dims, n);
    grow(&mut ws.weights, n);
    let w = &mut ws.weights[..n];
    w.fill(e.t);
    for i in 0..dims {
        w[e.basis[i]] += e.values[i];
    }
    interior_from_gram(
        vectors,
        &ws.unit[..n * dims],
        &ws.projection.gram,
        dims + 1,
        dims,
        n,
        &ws.weights[..n],
        &mut ws.balanced_cert,
    )
}

/// Checks `evidence` (recorded by a classification of the first `evidence.n` of `vectors`).
pub fn verify(vectors: &[f64], dims: usize, evidence: &Evidence, ws: &mut Workspace) -> Certainty {
    let n = evidence.n;
    let vectors = &vectors[..n * dims];
    let proven = match evidence.kind {
        EvidenceKind::Exact => return Certainty::Certified,
        EvidenceKind::Tolerance => return Certainty::Tolerance,
        EvidenceKind::Unprovable => false,
        EvidenceKind::Square => {
            equal_level_direction(vectors, dims, &mut ws.cert).is_some_and(|y| separates(vectors, dims, n, &y))
        }
        EvidenceKind::Outside => separates(vectors, dims, n, &evidence.values[..dims]),
        EvidenceKind::Weights => {
            proves_interior_balanced(vectors, dims, n, &evidence.values[..n], &mut ws.balanced_cert)
        }
        EvidenceKind::Interior => {
            grow(&mut ws.weights, n);
            let w = &mut ws.weights[..n];
            w.fill(evidence.t);
            for i in 0..dims {
                w[evidence.basis[i]] += evidence.values[i];
            }
            to_input_scale(vectors, dims, w);
            proves_interior(
                vectors,
                dims,
                n,
                &ws.weights[..n],
                &evidence.basis[..dims],
                &mut ws.cert,
            )
        }
    };
    if proven {
        Certainty::Certified
    } else {
        Certainty::Uncertain
    }
}

/// Weights `lambda_j` on the unit vectors into weights `lambda_j / |v_j|` on the input vectors
/// (the unit vector is `v_j / |v_j|`, rounded).
fn to_input_scale(vectors: &[f64], dims: usize, w: &mut [f64]) {
    for (wj, v) in w.iter_mut().zip(vectors.chunks_exact(dims)) {
        let norm = v.iter().map(|x| x * x).sum::<f64>().sqrt();
        if norm > 0.0 {
            *wj /= norm;
        }
    }
}

/// Whether a verdict-mode classification of `n` vectors in `dims` dimensions tries balanced
/// weights (`kernels::lp::projection`) before the LP: from p = 40 at N >= 1.1 p, from p = 16 at
/// N >= 3 p. Measured per test on one thread (continuous samples; Gaussian sets in brackets),
/// LP alone : balanced first: p = 60 / N = 600 1.29 : 0.42 ms; N = 120 0.47 : 0.21; N = 100
/// 0.46 : 0.28; N = 85 0.40 : 0.42; N = 70 0.31 : 0.31; p = 40 / N = 80 0.31 : 0.16; p = 16 /
/// N = 48 0.017 : 0.014 (0.014 : 0.015); p = 30 / N = 64 0.067 : 0.065 (0.061 : 0.077, where
/// the weights are rarely all positive); p = 4 / N = 16 0.001 : 0.002. Near p the weights
/// succeed less often, but a miss leaves its Gram matrix to the LP's interior certificate
/// (`verify_own`). The gate depends on the size only, so the verdict and margin of a sample
/// do not depend on what else runs.
pub fn tries_balance(dims: usize, n: usize) -> bool {
    (dims >= DUAL_MIN_DIMS && 10 * n >= 11 * dims) || (dims >= 16 && n >= 3 * dims)
}

/// Which algorithm solves the LP.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Algorithm {
    /// The dual simplex from [`DUAL_MIN_DIMS`] dimensions on, the dense tableau below.
    #[default]
    Auto,
    /// Always the dense two-phase tableau (the kernels' algorithm).
    Dense,
    /// Always the revised dual simplex (the dense tableau only where it gives up).
    Dual,
}

/// From this many dimensions on, the LP runs on the revised dual simplex
/// (`kernels::lp::dual_simplex`); below, on the dense two-phase tableau, which is the kernels' own
/// algorithm and was as fast or faster there. Measured on 300 continuous samples, one thread,
/// dense : dual time per test: p = 10 / N = 20 1 : 1.13, p = 30 / N = 64 1 : 1.6, p = 40 /
/// N = 80 1.9 : 1, p = 40 / N = 400 1 : 1, p = 60 / N = 600 1.2 : 1.
pub const DUAL_MIN_DIMS: usize = 40;

/// The LP for `n > dims` (module docs), on the unit vectors in `ws.unit`.
///
/// A verdict of the dual simplex is kept only where its certificate verifies (it is returned
/// `Certified`); any other (uncertain, or a tolerance class) is replaced by the dense
/// tableau's. So every verdict is either proven or the dense path's own: in the
/// ill-conditioned band (p = 60, N = 61..70) the two algorithms' unproven verdicts differ
/// freely, and some of the dual's there contradict a certified verdict of the dense path.
fn solve(vectors: &[f64], dims: usize, n: usize, mode: MarginMode, ws: &mut Workspace) -> Verdict {
    if mode == MarginMode::Verdict && !ws.lp_only && tries_balance(dims, n) {
        if let Some(v) = solve_balanced(vectors, dims, n, ws) {
            ws.balanced += 1;
            return v;
        }
        ws.balance_misses += 1;
    }
    let dual = match ws.algorithm {
        Algorithm::Auto => dims >= DUAL_MIN_DIMS,
        Algorithm::Dense => false,
        Algorithm::Dual => true,
    };
    if dual {
        if let Some(mut v) = solve_dual(dims, n, mode, ws)
            && matches!(v.class, Class::Interior | Class::Outside)
        {
            v.certainty = verify_own(vectors, dims, ws);
            if v.certainty == Certainty::Certified {
                return v;
            }
        }
        ws.fallbacks += 1;
        // (The dense path runs its own rank test: the flag says a test ran, not its result.)
        ws.rank_tested = false;
    }
    solve_dense(dims, n, mode, ws)
}

/// An `interior` verdict from balanced weights, kept only where their certificate verifies;
/// `None` sends the caller to the LP. Its margin is the smallest weight: a lower bound on t*
/// (up to rounding), so `margin_is_bound`.
fn solve_balanced(vectors: &[f64], dims: usize, n: usize, ws: &mut Workspace) -> Option<Verdict> {
    let unit = &ws.unit[..n * dims];
    let low = balanced_weights(unit, dims, n, &mut ws.projection)?;
    let lambda = &ws.projection.weights[..n];
    // The certificate on the Gram matrix just computed (the evidence's own check recomputes it).
    if low <= 2.0 * MARGIN_TOL
        || !interior_from_gram(
            vectors,
            unit,
            &ws.projection.gram,
            dims + 1,
            dims,
            n,
            lambda,
            &mut ws.balanced_cert,
        )
    {
        return None;
    }
    let e = &mut ws.evidence;
    grow(&mut e.values, n);
    e.values[..n].copy_from_slice(lambda);
    e.t = low;
    e.set(EvidenceKind::Weights, n);
    Some(Verdict {
        margin_is_bound: true,
        ..Verdict::new(Class::Interior, low, Certainty::Certified)
    })
}

/// The LP on the revised dual simplex: `minimise sum mu subject to sum_j mu_j (u_j - c) = -c,
/// mu >= 0` (no row signs: its artificials are fixed at zero, so either sign of the right-hand
/// side is infeasible for them alike). `None` where the solver gave up (the caller falls back
/// to the dense tableau).
///
/// Its verdicts, against the dense path's:
/// - interior: always at the optimum, so the margin is t* itself (not a bound);
/// - outside, in `MarginMode::Verdict`: as soon as the objective passes `1 + N MARGIN_TOL`
///   (then t* < -MARGIN_TOL), with the margin an upper bound on t* (`margin_is_bound`); the
///   duals prove it (`y . u_j <= 1 - sum mu < 0`);
/// - infeasible: outside, with the solver's Farkas ray as the separating direction;
/// - the rank test runs where the dense path runs it (every verdict but interior on a basis
///   free of artificials).
fn solve_dual(dims: usize, n: usize, mode: MarginMode, ws: &mut Workspace) -> Option<Verdict> {
    let inv_n = 1.0 / n as f64;
    let unit = &ws.unit[..n * dims];
    let a = &mut ws.matrix[..dims * n];
    for i in 0..dims {
        let mut mean = 0.0;
        for j in 0..n {
            mean += unit[j * dims + i];
        }
        mean *= inv_n;
        ws.rhs[i] = -mean;
        for (j, x) in a[i * n..(i + 1) * n].iter_mut().enumerate() {
            *x = unit[j * dims + i] - mean;
        }
    }
    let lp = Problem::dense(&ws.matrix[..dims * n], &ws.rhs[..dims], dims, n);
    let limit = match mode {
        MarginMode::Verdict => 1.0 + n as f64 * MARGIN_TOL,
        MarginMode::Exact => f64::INFINITY,
    };
    let outcome = ws.dual.solve(lp, limit, PIVOT_CAP_FACTOR * (dims + n));
    ws.pivots += ws.dual.pivots;
    let artificial_basic = ws.dual.artificial_basic();
    let margin = (1.0 - ws.dual.objective()) * inv_n;
    match outcome {
        Outcome::Failed => None,
        Outcome::Infeasible => {
            if rank_deficient(dims, n, ws) {
                return Some(Verdict::new(Class::Degenerate, 0.0, Certainty::Tolerance));
            }
            ws.dual.ray(&mut ws.evidence.values[..dims]);
            ws.evidence.set(EvidenceKind::Outside, n);
            Some(Verdict::new(Class::Outside, f64::NEG_INFINITY, Certainty::Unchecked))
        }
        Outcome::Above => {
            if rank_deficient(dims, n, ws) {
                return Some(Verdict::new(Class::Degenerate, 0.0, Certainty::Tolerance));
            }
            ws.dual.duals(&mut ws.evidence.values[..dims]);
            ws.evidence.set(EvidenceKind::Outside, n);
            Some(Verdict {
                margin_is_bound: true,
                ..Verdict::new(Class::Outside, margin, Certainty::Unchecked)
            })
        }
        Outcome::Optimal => {
            let class = class_of_margin(margin);
            if (class != Class::Interior || artificial_basic) && rank_deficient(dims, n, ws) {
                return Some(Verdict::new(Class::Degenerate, 0.0, Certainty::Tolerance));
            }
            match class {
                Class::Interior => {
                    let e = &mut ws.evidence;
                    e.t = margin;
                    for i in 0..dims {
                        e.basis[i] = ws.dual.basis[i];
                        e.values[i] = ws.dual.xb[i];
                    }
                    let kind = if artificial_basic {
                        EvidenceKind::Unprovable
                    } else {
                        EvidenceKind::Interior
                    };
                    e.set(kind, n);
                }
                Class::Outside => {
                    ws.dual.duals(&mut ws.evidence.values[..dims]);
                    ws.evidence.set(EvidenceKind::Outside, n);
                }
                _ => {
                    ws.evidence.set(EvidenceKind::Tolerance, n);
                    return Some(Verdict::new(class, margin, Certainty::Tolerance));
                }
            }
            Some(Verdict::new(class, margin, Certainty::Unchecked))
        }
    }
}

/// The LP on the dense two-phase tableau of the mirror (module docs).
fn solve_dense(dims: usize, n: usize, mode: MarginMode, ws: &mut Workspace) -> Verdict {
    let width = n + dims + 1;
    let rhs = width - 1;
    let (phase2, phase1) = (dims, dims + 1);
    let inv_n = 1.0 / n as f64;
    let tab = &mut ws.tableau[..(dims + 2) * width];
    setup_tableau(&ws.unit[..n * dims], dims, n, tab, &mut ws.basis[..dims]);
    let cap = PIVOT_CAP_FACTOR * (dims + n);
    let (p1, c1) = simplex(tab, &mut ws.pivot_row, &mut ws.basis, dims, width, phase1, n, cap);
    ws.pivots += p1;
    ws.capped |= c1;
    let infeasible = -tab[phase1 * width + rhs] > FEASIBILITY_TOL;
    let artificial_basic = ws.basis[..dims].iter().any(|&b| b >= n);
    if (infeasible || artificial_basic) && rank_deficient(dims, n, ws) {
        return Verdict::new(Class::Degenerate, 0.0, Certainty::Tolerance);
    }
    let tab = &ws.tableau[..(dims + 2) * width];
    if infeasible {
        // The phase-1 duals: a direction separating 0 from the hull.
        tableau_duals(ws, dims, n, true);
        return Verdict::new(Class::Outside, f64::NEG_INFINITY, Certainty::Unchecked);
    }
    let t1 = (1.0 + tab[phase2 * width + rhs]) * inv_n;
    if mode == MarginMode::Verdict && !artificial_basic && t1 > MARGIN_TOL {
        record_vertex(ws, dims, n, t1);
        return Verdict {
            margin_is_bound: true,
            ..Verdict::new(Class::Interior, t1, Certainty::Unchecked)
        };
    }
    let tab = &mut ws.tableau[..(dims + 2) * width];
    drive_out_artificials(tab, &mut ws.pivot_row, &mut ws.basis, dims, n, &mut ws.pivots);
    let (p2, c2) = simplex(tab, &mut ws.pivot_row, &mut ws.basis, dims, width, phase2, n, cap);
    ws.pivots += p2;
    ws.capped |= c2;
    let margin = (1.0 + tab[phase2 * width + rhs]) * inv_n;
    let class = class_of_margin(margin);
    // Only an interior verdict stands without the rank test (its basis, and its certificate,
    // show p independent vectors); the others are the mirror's, degenerate first.
    if class != Class::Interior && !ws.rank_tested && rank_deficient(dims, n, ws) {
        return Verdict::new(Class::Degenerate, 0.0, Certainty::Tolerance);
    }
    match class {
        Class::Interior => record_vertex(ws, dims, n, margin),
        Class::Outside => {
            // The phase-2 duals: y . u_j <= N t* < 0 for every j.
            tableau_duals(ws, dims, n, false);
        }
        _ => {
            ws.evidence.set(EvidenceKind::Tolerance, n);
            return Verdict::new(class, margin, Certainty::Tolerance);
        }
    }
    Verdict::new(class, margin, Certainty::Unchecked)
}

/// The rank elimination of the mirror: whether the unit vectors span less than R^p (then the
/// evidence is a tolerance verdict's).
fn rank_deficient(dims: usize, n: usize, ws: &mut Workspace) -> bool {
    ws.rank_tested = true;
    let deficient = rank_wide(&ws.unit[..n * dims], dims, n, &mut ws.elim[..n * dims]) < dims;
    if deficient {
        ws.evidence.set(EvidenceKind::Tolerance, n);
    }
    deficient
}

crate::kernels::simd::wide! {
    /// The mirror's normalisation, compiled for the CPU's vector unit (the same bits).
    fn normalise_wide => normalise(src: &[f64], dims: usize, dst: &mut [f64]) -> ()
}

crate::kernels::simd::wide! {
    /// The mirror's rank elimination, compiled for the CPU's vector unit (the same bits).
    fn rank_wide => rank(a: &[f64], dims: usize, n: usize, elim: &mut [f64]) -> usize
}

/// Records the current vertex (basis, basic mu, t) as the evidence of `interior`.
fn record_vertex(ws: &mut Workspace, dims: usize, n: usize, t: f64) {
    let width = n + dims + 1;
    let e = &mut ws.evidence;
    e.t = t;
    let mut provable = true;
    for i in 0..dims {
        provable &= ws.basis[i] < n;
        e.basis[i] = ws.basis[i];
        e.values[i] = ws.tableau[i * width + width - 1];
    }
    let kind = if provable {
        EvidenceKind::Interior
    } else {
        EvidenceKind::Unprovable
    };
    e.set(kind, n);
}

/// The evidence of an `outside` verdict of the dense tableau: the duals of its constraint rows
/// at the current basis, `B^T pi = c_B` (phase 1: the artificials cost 1; phase 2: the mu
/// columns do), as the direction `y = S pi` in the coordinates of the vectors (row i of the
/// tableau is signed by `S_ii`, as `setup_tableau` does). Solved on fresh LU factors of the
/// basis's initial columns, since the pivots keep the artificials' columns (where the mirror
/// reads its duals) out of date. A singular basis leaves nothing to check (`Unprovable`).
fn tableau_duals(ws: &mut Workspace, dims: usize, n: usize, phase1: bool) {
    let unit = &ws.unit[..n * dims];
    let inv_n = 1.0 / n as f64;
    let mean = &mut ws.rhs[..dims];
    mean.fill(0.0);
    for u in unit.chunks_exact(dims) {
        for (m, &x) in mean.iter_mut().zip(u) {
            *m += x;
        }
    }
    mean.iter_mut().for_each(|m| *m *= inv_n);
    let sign = |m: f64| if m > 0.0 { -1.0 } else { 1.0 };
    // B^T row-major: row k is the initial column of the k-th basic variable.
    let bt = &mut ws.elim[..dims * dims];
    let y = &mut ws.evidence.values[..dims];
    for (k, &j) in ws.basis[..dims].iter().enumerate() {
        let row = &mut bt[k * dims..(k + 1) * dims];
        for i in 0..dims {
            row[i] = if j < n {
                sign(mean[i]) * (unit[j * dims + i] - mean[i])
            } else if j - n == i {
                1.0
            } else {
                0.0
            };
        }
        y[k] = if (j >= n) == phase1 { 1.0 } else { 0.0 };
    }
    grow(&mut ws.perm, dims);
    if !lu_factor(bt, &mut ws.perm[..dims], dims) {
        ws.evidence.set(EvidenceKind::Unprovable, n);
        return;
    }
    lu_solve(bt, &ws.perm[..dims], dims, y, &mut ws.pivot_row[..dims]);
    for i in 0..dims {
        y[i] *= sign(mean[i]);
    }
    ws.evidence.set(EvidenceKind::Outside, n);
}

#[cfg(test)]
#[path = "interior_nd_certified_tests.rs"]
mod tests;
