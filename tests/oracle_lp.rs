//! The two-particle cone sweep against an independent general-dimension check: the rank of
//! the vectors by SVD (nalgebra) and the signed margin LP of DESIGN.md section 2 solved by a
//! library interior-point solver (clarabel):
//!
//!   maximise t  subject to  sum_j lambda_j v_j = 0,  sum_j lambda_j = 1,  lambda_j >= t,
//!
//! on unit vectors (zero vectors kept as zero). t* > 0: interior, t* = 0: boundary, t* < 0
//! or infeasible: outside; rank < 2: degenerate. Every cell of the 159 x 159 grid, for every
//! N = 1..20, must agree. A negative control shows the comparison can fail.

mod common;
use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettingsBuilder, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus, ZeroConeT};
use common::grid;
use gridmap::class::Class;
use gridmap::cpu::interior2d::interior2d_cell_prefixes;
use gridmap::grid::AxisTable;
use gridmap::model::ModeSet;
use nalgebra::DMatrix;
use rayon::prelude::*;

/// Margins within this band of 0 count as boundary.
const LP_TOL: f64 = 1e-7;

fn oracle(vectors: &[[f64; 2]]) -> Class {
    let n = vectors.len();
    let m = DMatrix::from_fn(2, n, |r, c| vectors[c][r]);
    if m.rank(1e-10) < 2 {
        return Class::Degenerate;
    }
    // Unit vectors, each direction once: repeats change neither the hull's interior nor the
    // sign of the margin, and they make the LP degenerate.
    let mut unit: Vec<[f64; 2]> = Vec::with_capacity(n);
    for v in vectors {
        let len = v[0].hypot(v[1]);
        let u = if len == 0.0 {
            [0.0, 0.0]
        } else {
            [v[0] / len, v[1] / len]
        };
        if !unit.contains(&u) {
            unit.push(u);
        }
    }
    let n = unit.len();
    // The equality constraints [V; 1^T] lambda = (0, 0, 1) must be consistent, or the LP is
    // infeasible and 0 is outside: consistent iff appending the right-hand side as a column
    // does not raise the rank (singular values by SVD).
    let eq = DMatrix::from_fn(3, n, |r, c| if r < 2 { unit[c][r] } else { 1.0 });
    let aug = DMatrix::from_fn(3, n + 1, |r, c| {
        if c < n {
            eq[(r, c)]
        } else if r == 2 {
            1.0
        } else {
            0.0
        }
    });
    if aug.rank(1e-10) > eq.rank(1e-10) {
        return Class::Outside;
    }
    // x = (lambda_1..lambda_n, t); minimise -t.
    let mut rows: Vec<Vec<f64>> = Vec::new();
    for r in 0..2 {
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
    let mut b = vec![0.0; 3 + n];
    b[2] = 1.0;
    let q: Vec<f64> = (0..=n).map(|i| if i == n { -1.0 } else { 0.0 }).collect();
    let p = CscMatrix::<f64>::zeros((n + 1, n + 1));
    let cones = [ZeroConeT(3), NonnegativeConeT(n)];
    let settings = DefaultSettingsBuilder::default().verbose(false).build().unwrap();
    let mut solver = DefaultSolver::new(&p, &q, &a, &b, &cones, settings).unwrap();
    solver.solve();
    let sol = &solver.solution;
    match sol.status {
        SolverStatus::Solved | SolverStatus::AlmostSolved => {
            let margin = sol.x[n];
            if margin > LP_TOL {
                Class::Interior
            } else if margin >= -LP_TOL {
                Class::Boundary
            } else {
                Class::Outside
            }
        }
        SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => Class::Outside,
        other => panic!("LP failed: {other:?} on {vectors:?}"),
    }
}

/// Cells (N, k1, k2) where the sweep and the oracle disagree, with `perturb` applied to the
/// vectors the sweep sees.
fn disagreements(
    spacing: &str,
    max_n: u32,
    perturb: impl Fn(&mut Vec<f64>, &mut Vec<f64>) + Sync,
) -> Vec<(usize, u64, u64, Class, Class)> {
    let g = grid(spacing);
    let modes = ModeSet::first(max_n).unwrap();
    let axis = AxisTable::new(&g, &modes);
    let n = max_n as usize;
    (1..=g.points)
        .into_par_iter()
        .flat_map_iter(|k1| {
            let axis = &axis;
            let perturb = &perturb;
            (1..=g.points).flat_map(move |k2| {
                let (mut a, mut b) = (axis.row(k1).to_vec(), axis.row(k2).to_vec());
                let vectors: Vec<[f64; 2]> = a.iter().zip(&b).map(|(&x, &y)| [x, y]).collect();
                perturb(&mut a, &mut b);
                let mut sweep = vec![Class::Degenerate; n];
                interior2d_cell_prefixes(&a, &b, &mut sweep);
                (1..=n).filter_map(move |j| {
                    let want = oracle(&vectors[..j]);
                    (sweep[j - 1] != want).then_some((j, k1, k2, sweep[j - 1], want))
                })
            })
        })
        .collect()
}

#[test]
fn cone_sweep_agrees_with_lp_and_svd_on_every_cell_for_n_1_to_20() {
    let bad = disagreements("5um", 20, |_, _| {});
    assert!(
        bad.is_empty(),
        "{} disagreements, first: {:?}",
        bad.len(),
        &bad[..bad.len().min(10)]
    );
}

#[test]
fn cone_sweep_agrees_with_lp_on_other_spacings() {
    for spacing in ["7um", "16um"] {
        let bad = disagreements(spacing, 12, |_, _| {});
        assert!(
            bad.is_empty(),
            "{spacing}: {} disagreements, first: {:?}",
            bad.len(),
            &bad[..bad.len().min(10)]
        );
    }
}

#[test]
fn negative_control_a_perturbed_sweep_disagrees() {
    // Reversing mode 3's vector in the sweep only: the comparison must notice.
    let bad = disagreements("16um", 8, |a, b| {
        a[2] = -a[2];
        b[2] = -b[2];
    });
    assert!(bad.len() > 50, "only {} disagreements", bad.len());
}
