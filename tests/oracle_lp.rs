//! The two-particle cone sweep against an independent general-dimension check: the rank of
//! the vectors by SVD (nalgebra) and the signed margin LP of DESIGN.md section 2 solved by a
//! library interior-point solver (clarabel):
//!
//!   maximise t  subject to  sum_j lambda_j v_j = 0,  sum_j lambda_j = 1,  lambda_j >= t,
//!
//! on unit vectors (zero vectors kept as zero). t* > 0: interior, t* = 0: boundary, t* < 0
//! or infeasible: outside; rank < 2: degenerate. Every cell of the 159 x 159 grid, for every
//! N = 1..20, must agree. A negative control shows the comparison can fail.
//!
//! The oracle does not share the program's sine table: its vectors are `sin(2 pi u k s / M)`
//! in plain f64 (no canonical representative; only the zeros found by exact integers), so a
//! bug in `exact_sine` or `Grid::residue` shows here. Plain sines are a rounding error off
//! the degenerate lines, which the oracle's SVD tolerance absorbs; those lines are also
//! checked by exact integers (`common::on_degenerate_line`). Both functions the program uses are
//! held to it: `interior2d_cell` (the map's) and `interior2d_cell_prefixes` (the mode table's).

#![allow(
    clippy::unwrap_used,
    reason = "test code: its helpers and per-backend bodies are not #[test] functions"
)]

mod common;
use common::grid;
use common::oracle::{lp_oracle, plain_sine};
use gridmap::kernels::class::Class;
use gridmap::kernels::cpu::interior2d::{interior2d_cell, interior2d_cell_prefixes};
use gridmap::physics::grid::{AxisTable, Grid};
use gridmap::physics::model::ModeSet;
use rayon::prelude::*;

fn oracle(vectors: &[f64]) -> Class {
    lp_oracle(vectors, 2, true).class
}

/// `sin(2 pi u x_k)` at grid point `k` for modes 1..=n, from the plain f64 formula
/// (`common::oracle::plain_sine`): nothing of the program's sine table.
fn plain_sines(g: &Grid, k: u64, n: usize) -> Vec<f64> {
    (1..=n as u64).map(|u| plain_sine(u, k, g.step, g.period)).collect()
}

/// Cells (N, k1, k2) where the sweep and the oracle disagree, with `perturb` applied to the
/// vectors the sweep sees. Per cell and N, the prefix sweep, the single-cell function on the
/// first N modes and (for N >= 2) the exact-integer degenerate lines must all give the
/// oracle's class.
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
            let (axis, g) = (&axis, &g);
            let perturb = &perturb;
            (1..=g.points).flat_map(move |k2| {
                let (mut a, mut b) = (axis.row(k1).to_vec(), axis.row(k2).to_vec());
                let (p1, p2) = (plain_sines(g, k1, n), plain_sines(g, k2, n));
                let vectors: Vec<f64> = p1.iter().zip(&p2).flat_map(|(&x, &y)| [x, y]).collect();
                perturb(&mut a, &mut b);
                let mut sweep = vec![Class::Degenerate; n];
                interior2d_cell_prefixes(&a, &b, &mut sweep);
                let on_line = common::on_degenerate_line(g, k1, k2);
                (1..=n).filter_map(move |j| {
                    let want = oracle(&vectors[..2 * j]);
                    let single = interior2d_cell(&a[..j], &b[..j]);
                    // Two or more modes span the plane exactly off the lines (DESIGN.md section 2).
                    let lines_agree = j == 1 || (want == Class::Degenerate) == on_line;
                    let got = if single != sweep[j - 1] { single } else { sweep[j - 1] };
                    (sweep[j - 1] != want || single != want || !lines_agree).then_some((j, k1, k2, got, want))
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
