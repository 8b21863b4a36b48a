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

use crate::cpu::interior_nd::{FEASIBILITY_TOL, PIVOT_CAP_FACTOR, PIVOT_TOL, pivot};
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

/// Buffers of the LP, grown to the largest problem seen, and the last optimal basis: the next
/// solve starts from it where it is still feasible (a warm start; a tracking loop's next state
/// is near its last, so the basis often stays optimal).
#[derive(Default, Debug, Clone)]
pub struct Workspace {
    tableau: Vec<f64>,
    pivot_row: Vec<f64>,
    basis: Vec<usize>,
    /// The columns of the last optimal basis (all structural), with the problem's size.
    warm: Option<(usize, usize, Vec<usize>)>,
    /// Whether the last solve started warm.
    pub started_warm: bool,
    /// Warm starts tried and those that held: where most fail (fast-varying high modes, whose
    /// basis does not survive the step), the workspace stops trying, since a failed try costs
    /// up to p pivots before the cold start.
    tries: u32,
    hits: u32,
}

impl Workspace {
    pub fn new() -> Workspace {
        Workspace::default()
    }

    /// Forgets the last basis: the next solve starts cold (a new run, so that its result does
    /// not depend on what the workspace solved before).
    pub fn forget(&mut self) {
        self.warm = None;
        self.tries = 0;
        self.hits = 0;
    }

    fn worth_trying(&self) -> bool {
        self.tries < 4 || 2 * self.hits >= self.tries
    }
}

/// Pivots the columns of `warm` into the basis of a fresh tableau (rows whose basic variable is
/// still an artificial, largest pivot first). `false` where a column has no usable pivot or
/// the basic solution is infeasible: the caller starts cold.
fn start_warm(tab: &mut [f64], ws_rows: (&mut [f64], &mut [usize]), dims: usize, n: usize, warm: &[usize]) -> bool {
    let (pivot_row, basis) = ws_rows;
    let width = n + dims + 1;
    let rhs = width - 1;
    for &j in warm {
        let mut best = PIVOT_TOL;
        let mut row = usize::MAX;
        for i in 0..dims {
            let a = tab[i * width + j].abs();
            if basis[i] >= n && a > best {
                best = a;
                row = i;
            }
        }
        if row == usize::MAX {
            return false;
        }
        pivot(tab, pivot_row, dims + 2, width, row, j);
        basis[row] = j;
    }
    (0..dims).all(|i| tab[i * width + rhs] >= -FEASIBILITY_TOL)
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
    ws.pivot_row.resize(width, 0.0);
    ws.basis.resize(dims, 0);
    let warm = ws.warm.take().filter(|w| w.0 == dims && w.1 == n && ws.worth_trying());
    if let Some((_, _, columns)) = &warm {
        fill_tableau(f, dims, n, d, scale, ws);
        let tab = &mut ws.tableau[..];
        ws.tries += 1;
        if start_warm(tab, (&mut ws.pivot_row, &mut ws.basis), dims, n, columns) {
            ws.hits += 1;
            ws.started_warm = true;
            let cap = PIVOT_CAP_FACTOR * (dims + n);
            let (p2, _) = simplex(tab, &mut ws.pivot_row, &mut ws.basis, dims, width, phase2, n, cap);
            return finish(ws, dims, n, scale, dims + p2);
        }
    }
    ws.started_warm = false;
    fill_tableau(f, dims, n, d, scale, ws);
    let tab = &mut ws.tableau[..];
    let cap = PIVOT_CAP_FACTOR * (dims + n);
    let (p1, _) = simplex(tab, &mut ws.pivot_row, &mut ws.basis, dims, width, phase1, n, cap);
    if -tab[phase1 * width + rhs] > FEASIBILITY_TOL {
        return None;
    }
    let mut pivots = p1;
    drive_out_artificials(tab, &mut ws.pivot_row, &mut ws.basis, dims, n, &mut pivots);
    let (p2, _) = simplex(tab, &mut ws.pivot_row, &mut ws.basis, dims, width, phase2, n, cap);
    finish(ws, dims, n, scale, pivots + p2)
}

/// The initial tableau: the rows `F c / S = d` (signed so that the right-hand side is >= 0)
/// with their artificials basic, the phase-2 row (minimise sum c) and the phase-1 row.
fn fill_tableau(f: &[f64], dims: usize, n: usize, d: &[f64], scale: f64, ws: &mut Workspace) {
    let width = n + dims + 1;
    let rhs = width - 1;
    let (phase2, phase1) = (dims, dims + 1);
    ws.tableau.clear();
    ws.tableau.resize((dims + 2) * width, 0.0);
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
}

/// The mix of the optimal tableau; remembers its basis for the next solve.
fn finish(ws: &mut Workspace, dims: usize, n: usize, scale: f64, pivots: usize) -> Option<Mix> {
    let width = n + dims + 1;
    let rhs = width - 1;
    let tab = &ws.tableau[..];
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
    if ws.basis.iter().all(|&b| b < n) {
        ws.warm = Some((dims, n, ws.basis.clone()));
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
    fn a_warm_start_finds_the_cold_optimum() {
        // Nearby problems, as a tracking loop asks them: warm and cold give the same speed.
        let mut warm = Workspace::new();
        let mut starts = 0;
        for k in 0..200 {
            let e = k as f64 * 1e-3;
            let f = [
                1.0 + e,
                0.1,
                -0.9,
                0.4 - e,
                0.2,
                -1.0,
                0.3 + e,
                0.8,
                -0.5,
                -0.5 + e,
                0.7,
                -0.2,
            ];
            let d = [(0.6f64 + e).cos(), (0.6f64 + e).sin()];
            let a = fastest_toward(&f, 2, 6, &d, &mut warm).unwrap();
            starts += warm.started_warm as usize;
            let b = fastest_toward(&f, 2, 6, &d, &mut Workspace::new()).unwrap();
            assert!((a.speed_um_s - b.speed_um_s).abs() <= 1e-12 * b.speed_um_s, "{k}");
        }
        assert!(starts > 150, "{starts}");
    }

    #[test]
    fn a_direction_outside_the_cone_has_no_mix() {
        let f = [1.0, 0.0, 0.0, 1.0];
        assert!(fastest_toward(&f, 2, 2, &[-1.0, 0.0], &mut Workspace::new()).is_none());
        assert!(fastest_toward(&f, 2, 2, &[1.0, 0.0], &mut Workspace::new()).is_some());
    }
}
