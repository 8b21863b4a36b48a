//! The fastest mix toward a direction: the `lp` policy's linear program.
//!
//! Playing mode `u` a fraction `w_u` of the time moves the state at `sum_u w_u f_u(x)`
//! (velocities in um/s, one vector of R^p per mode). The fastest motion exactly along a unit
//! direction `d` is
//!
//! ```text
//! maximise s  subject to  sum_u w_u f_u = s d,  sum_u w_u = 1,  w >= 0.
//! ```
//!
//! With `c = w / s` it is the standard form `minimise sum c subject to F c = d, c >= 0`, so
//! `s = 1 / sum c` and `w = c s`. The same dense two-phase simplex as the n-dimensional test
//! solves it (`cpu::interior_nd_certified`: Dantzig's rule, Bland's after a degenerate run, the
//! artificials of phase 1 driven out), on the columns `f_u / S` with `S` the largest |f_u|.
//! Phase 1 left with artificials above `FEASIBILITY_TOL`: `d` is not in the cone of the
//! `f_u`, no mix moves the state along `d` (`None`).
//!
//! Checked against clarabel's interior-point solution in `tests/steer.rs`.

use crate::cpu::interior_nd::{FEASIBILITY_TOL, PIVOT_CAP_FACTOR};
use crate::cpu::interior_nd_certified::{drive_out_artificials, simplex};

/// A mix of modes and the speed it moves the state at along the asked direction.
#[derive(Clone, Debug, PartialEq)]
pub struct Mix {
    /// Time fractions, one per mode, summing to 1.
    pub weights: Vec<f64>,
    /// `s`, um/s.
    pub speed_um_s: f64,
    /// Simplex pivots taken.
    pub pivots: usize,
}

/// Buffers of the LP, grown to the largest problem seen.
#[derive(Default, Debug, Clone)]
pub struct Workspace {
    tableau: Vec<f64>,
    pivot_row: Vec<f64>,
    basis: Vec<usize>,
}

impl Workspace {
    pub fn new() -> Workspace {
        Workspace::default()
    }
}

/// The fastest mix of the `n` velocities `f` (`f[j * dims + i]`) along the unit vector `d`,
/// or `None` where no mix moves the state along `d` (or every velocity is zero).
pub fn fastest_toward(f: &[f64], dims: usize, n: usize, d: &[f64], ws: &mut Workspace) -> Option<Mix> {
    let scale = (0..n)
        .map(|j| f[j * dims..(j + 1) * dims].iter().map(|v| v * v).sum::<f64>().sqrt())
        .fold(0.0, f64::max);
    if !(scale > 0.0) || n == 0 {
        return None;
    }
    let width = n + dims + 1;
    let rhs = width - 1;
    let (phase2, phase1) = (dims, dims + 1);
    ws.tableau.clear();
    ws.tableau.resize((dims + 2) * width, 0.0);
    ws.pivot_row.resize(width, 0.0);
    ws.basis.resize(dims, 0);
    let tab = &mut ws.tableau[..];
    for i in 0..dims {
        // Row i: sum_j c_j f_ji / S = d_i, signed so that the right-hand side is >= 0.
        let sign = if d[i] < 0.0 { -1.0 } else { 1.0 };
        for j in 0..n {
            tab[i * width + j] = sign * f[j * dims + i] / scale;
        }
        tab[i * width + n + i] = 1.0;
        tab[i * width + rhs] = sign * d[i];
        ws.basis[i] = n + i;
    }
    for j in 0..n {
        tab[phase2 * width + j] = 1.0;
        tab[phase1 * width + j] = -(0..dims).map(|i| tab[i * width + j]).sum::<f64>();
    }
    tab[phase1 * width + rhs] = -(0..dims).map(|i| tab[i * width + rhs]).sum::<f64>();
    let cap = PIVOT_CAP_FACTOR * (dims + n);
    let (p1, _) = simplex(tab, &mut ws.pivot_row, &mut ws.basis, dims, width, phase1, n, cap);
    if -tab[phase1 * width + rhs] > FEASIBILITY_TOL {
        return None;
    }
    let mut pivots = p1;
    drive_out_artificials(tab, &mut ws.pivot_row, &mut ws.basis, dims, n, &mut pivots);
    let (p2, _) = simplex(tab, &mut ws.pivot_row, &mut ws.basis, dims, width, phase2, n, cap);
    pivots += p2;
    let mut c = vec![0.0; n];
    for (i, &b) in ws.basis.iter().enumerate() {
        if b < n {
            c[b] = tab[i * width + rhs].max(0.0);
        }
    }
    let sum: f64 = c.iter().sum();
    if !(sum > 0.0) {
        return None;
    }
    Some(Mix {
        weights: c.iter().map(|v| v / sum).collect(),
        speed_um_s: scale / sum,
        pivots,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_opposite_pairs_give_the_exact_mix() {
        // f = (1,0), (-1,0), (0,2), (0,-2): toward (1,1)/sqrt2 the fastest mix plays
        // (1,0) and (0,2) with w = (2/3, 1/3): velocity (2/3, 2/3), speed 2 sqrt2 / 3.
        let f = [1.0, 0.0, -1.0, 0.0, 0.0, 2.0, 0.0, -2.0];
        let r = 0.5f64.sqrt();
        let mix = fastest_toward(&f, 2, 4, &[r, r], &mut Workspace::new()).unwrap();
        assert!((mix.weights[0] - 2.0 / 3.0).abs() < 1e-12, "{mix:?}");
        assert!((mix.weights[2] - 1.0 / 3.0).abs() < 1e-12);
        assert!((mix.speed_um_s - 2.0 * 2f64.sqrt() / 3.0).abs() < 1e-12);
    }

    #[test]
    fn a_direction_outside_the_cone_has_no_mix() {
        let f = [1.0, 0.0, 0.0, 1.0];
        assert!(fastest_toward(&f, 2, 2, &[-1.0, 0.0], &mut Workspace::new()).is_none());
        assert!(fastest_toward(&f, 2, 2, &[1.0, 0.0], &mut Workspace::new()).is_some());
    }
}
