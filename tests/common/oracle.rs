//! The independent oracle of the local-controllability test: rank by SVD (nalgebra) and the
//! signed-margin LP of DESIGN.md section 2 solved by a library interior-point solver
//! (clarabel), used only in tests:
//!
//!   maximise t  subject to  sum_j lambda_j v_j = 0,  sum_j lambda_j = 1,  lambda_j >= t,
//!
//! on unit vectors (zero vectors kept as zero). t* > 0: interior, t* = 0: boundary, t* < 0
//! or infeasible: outside; rank < p: degenerate.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettingsBuilder, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus, ZeroConeT};
use gridmap::kernels::class::Class;
use nalgebra::DMatrix;

/// Margins within this band of 0 count as boundary.
pub const LP_TOL: f64 = 1e-7;
/// Singular values below this (unit vectors) count as zero.
pub const SVD_RANK_TOL: f64 = 1e-10;

/// The oracle's verdict: the class and, for full-rank feasible sets, the margin t*.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OracleVerdict {
    pub class: Class,
    pub margin: Option<f64>,
}

/// `vectors`: rows of `dims`. With `dedup`, each direction enters once: repeats change neither
/// the hull's interior nor the margin's sign (they do change its value), and they make the LP
/// degenerate.
pub fn lp_oracle(vectors: &[f64], dims: usize, dedup: bool) -> OracleVerdict {
    let n = vectors.len() / dims;
    let m = DMatrix::from_fn(dims, n, |r, c| vectors[c * dims + r]);
    if n == 0 || m.rank(SVD_RANK_TOL) < dims {
        return OracleVerdict {
            class: Class::Degenerate,
            margin: None,
        };
    }
    let mut unit: Vec<Vec<f64>> = Vec::with_capacity(n);
    for j in 0..n {
        let v = &vectors[j * dims..(j + 1) * dims];
        let len = v.iter().map(|x| x * x).sum::<f64>().sqrt();
        let u: Vec<f64> = v.iter().map(|x| if len == 0.0 { 0.0 } else { x / len }).collect();
        if !dedup || !unit.contains(&u) {
            unit.push(u);
        }
    }
    let n = unit.len();
    // [V; 1^T] lambda = (0, .., 0, 1) must be consistent, or the LP is infeasible and 0 is
    // outside: consistent iff appending the right-hand side does not raise the rank.
    let eq = DMatrix::from_fn(dims + 1, n, |r, c| if r < dims { unit[c][r] } else { 1.0 });
    let aug = DMatrix::from_fn(dims + 1, n + 1, |r, c| {
        if c < n {
            eq[(r, c)]
        } else if r == dims {
            1.0
        } else {
            0.0
        }
    });
    if aug.rank(SVD_RANK_TOL) > eq.rank(SVD_RANK_TOL) {
        return OracleVerdict {
            class: Class::Outside,
            margin: None,
        };
    }
    // x = (lambda_1..lambda_n, t); minimise -t.
    let mut rows: Vec<Vec<f64>> = Vec::new();
    for r in 0..dims {
        rows.push(unit.iter().map(|v| v[r]).chain([0.0]).collect());
    }
    rows.push((0..n).map(|_| 1.0).chain([0.0]).collect());
    for j in 0..n {
        // b - A x = lambda_j - t >= 0
        rows.push(
            (0..=n)
                .map(|i| {
                    if i == j {
                        -1.0
                    } else if i == n {
                        1.0
                    } else {
                        0.0
                    }
                })
                .collect(),
        );
    }
    let a = CscMatrix::from(rows.iter());
    let mut b = vec![0.0; dims + 1 + n];
    b[dims] = 1.0;
    let q: Vec<f64> = (0..=n).map(|i| if i == n { -1.0 } else { 0.0 }).collect();
    let p = CscMatrix::<f64>::zeros((n + 1, n + 1));
    let cones = [ZeroConeT(dims + 1), NonnegativeConeT(n)];
    let settings = DefaultSettingsBuilder::default().verbose(false).build().unwrap();
    let mut solver = DefaultSolver::new(&p, &q, &a, &b, &cones, settings).unwrap();
    solver.solve();
    let sol = &solver.solution;
    match sol.status {
        SolverStatus::Solved | SolverStatus::AlmostSolved => {
            let margin = sol.x[n];
            let class = if margin > LP_TOL {
                Class::Interior
            } else if margin >= -LP_TOL {
                Class::Boundary
            } else {
                Class::Outside
            };
            OracleVerdict {
                class,
                margin: Some(margin),
            }
        }
        SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => OracleVerdict {
            class: Class::Outside,
            margin: None,
        },
        other => panic!("LP failed: {other:?} on {vectors:?}"),
    }
}

/// `sin(2 pi u k s / M)` for the oracle, without the program's sine table: the plain f64
/// formula, except that the zeros (`2 u k s` a multiple of `M`) are found by exact integers.
/// A rounding error of 1e-16 where the sine is 0 would otherwise become a whole direction
/// once the oracle normalises the vector (a zero vector is `boundary`; a tiny one is not).
pub fn plain_sine(u: u64, k: u64, step: u64, period: u64) -> f64 {
    let r = (u as u128 * k as u128 * step as u128) % period as u128;
    if (2 * r).is_multiple_of(period as u128) {
        0.0
    } else {
        (std::f64::consts::TAU * r as f64 / period as f64).sin()
    }
}
