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
//! `s = 1 / sum c` and `w = c s`: the shape of the n-dimensional test's LP, solved by the same
//! revised dual simplex (`kernels::lp::dual_simplex`) on the columns `f_u / S` with `S` the largest
//! |f_u|. Infeasible (a Farkas ray): `d` is not in the cone of the `f_u`, no mix moves the
//! state along `d` (`None`). Where the dual simplex gives up (never seen) the dense two-phase
//! tableau of `kernels::lp::interior_nd_certified` solves it (Dantzig's rule, Bland's after a
//! degenerate run, the artificials of phase 1 driven out).
//!
//! Checked against clarabel's interior-point solution in `tests/steer.rs`.

use crate::kernels::cpu::interior_nd::{FEASIBILITY_TOL, PIVOT_CAP_FACTOR};
use crate::kernels::lp::dual_simplex::{DualWorkspace, Outcome, Problem};
use crate::kernels::lp::tableau::{drive_out_artificials, simplex};

/// A mix of modes and the speed it moves the state at along the asked direction.
#[derive(Clone, Debug, PartialEq)]
pub struct Mix {
    /// Time fractions, one per mode, summing to 1.
    pub weights: Vec<f64>,
    /// `s`, um/s.
    pub speed_um_s: f64,
    /// Simplex pivots taken.
    pub pivots: usize,
    /// How far the mix's direction leaves the asked one: `|e|`, where the velocity is
    /// `speed (d - e) / (1 - d.e)` (0 for an exact mix, `relaxed_toward`).
    pub deviation: f64,
}

/// Buffers of the LP, grown to the largest problem seen, and the last optimal basis: the next
/// solve starts from it where it is still feasible (a warm start; a tracking loop's next state
/// is near its last, so the basis often stays optimal).
#[derive(Default, Debug, Clone)]
pub struct Workspace {
    /// `F / S`, row-major `dims x n`, and the dual simplex's memory.
    matrix: Vec<f64>,
    dual: DualWorkspace,
    /// Solves the dual simplex handed to the dense tableau.
    pub fallbacks: usize,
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
    /// An empty workspace; it grows to the largest problem it solves.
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

/// The fastest mix of the `n` velocities `f` (`f[j * dims + i]`) along the unit vector `d`,
/// or `None` where no mix moves the state along `d` (or every velocity is zero).
pub fn fastest_toward(f: &[f64], dims: usize, n: usize, d: &[f64], ws: &mut Workspace) -> Option<Mix> {
    cheapest_toward(f, dims, n, d, &[], ws)
}

/// The mix along `d` of least cost per unit distance, where playing mode `j` for one second
/// costs `cost[j]` (all 1 where `cost` is empty: the fastest mix). With `c = w / s` the LP is
/// `minimise sum cost_j c_j subject to F c = d, c >= 0`, which is the fastest-mix LP on the
/// columns `f_j / cost_j` (`y_j = cost_j c_j`); the weights are `c` normalised to sum 1, the
/// speed `1 / sum c`. A cost growing with the mode number `u` prefers modes with large
/// spatial scales (`policy::Objective::Coarse`).
pub fn cheapest_toward(f: &[f64], dims: usize, n: usize, d: &[f64], cost: &[f64], ws: &mut Workspace) -> Option<Mix> {
    solve_toward(f, dims, n, d, cost, None, ws)
}

/// The mix toward `d` of least time per unit distance where the motion may leave the exact
/// direction, each unit of deviation (on the unit vector `d`, per coordinate) costing
/// `deviation_cost` times the time per unit distance of a mix at the speed of the fastest
/// mode: `minimise sum c + lambda sum (e+ + e-) subject to F c / S + e+ - e- = d`, with
/// `lambda = deviation_cost` on the columns scaled by `S`. Always feasible (all deviation is
/// no motion, `None`). Where the exact direction is cheap its mix is the exact one; near a
/// state where it needs a large cancellation (two particles whose vectors become parallel,
/// as at `x_i = x_k`) the mix moves along what the modes give instead of crawling. The
/// weights are those of `c`; `speed_um_s` is the speed along `d`, and `deviation` is `|e|`.
pub fn relaxed_toward(
    f: &[f64],
    dims: usize,
    n: usize,
    d: &[f64],
    deviation_cost: f64,
    ws: &mut Workspace,
) -> Option<Mix> {
    solve_toward(f, dims, n, d, &[], Some(deviation_cost), ws)
}

fn solve_toward(
    f: &[f64],
    dims: usize,
    n: usize,
    d: &[f64],
    cost: &[f64],
    deviation_cost: Option<f64>,
    ws: &mut Workspace,
) -> Option<Mix> {
    let k = |j: usize| cost.get(j).copied().unwrap_or(1.0);
    let scale = (0..n)
        .map(|j| f[j * dims..(j + 1) * dims].iter().map(|v| v * v).sum::<f64>().sqrt() / k(j))
        .fold(0.0, f64::max);
    if !(scale > 0.0) || n == 0 {
        return None;
    }
    // The deviation columns +-e_i / lambda after the modes' (none for an exact direction).
    let cols = n + deviation_cost.map_or(0, |_| 2 * dims);
    ws.matrix.clear();
    ws.matrix.resize(dims * cols, 0.0);
    for i in 0..dims {
        for j in 0..n {
            ws.matrix[i * cols + j] = f[j * dims + i] / (scale * k(j));
        }
        if let Some(lambda) = deviation_cost {
            ws.matrix[i * cols + n + 2 * i] = 1.0 / lambda;
            ws.matrix[i * cols + n + 2 * i + 1] = -1.0 / lambda;
        }
    }
    let lp = Problem {
        a: &ws.matrix,
        b: &d[..dims],
        m: dims,
        n: cols,
        // The deviation columns +-e_i / lambda.
        signed_units: deviation_cost.map(|lambda| 1.0 / lambda),
    };
    let cap = PIVOT_CAP_FACTOR * (dims + cols);
    let warm = ws
        .warm
        .take()
        .filter(|w| w.0 == dims && w.1 == cols && ws.worth_trying());
    let (outcome, started_warm) = match &warm {
        Some((_, _, columns)) => {
            ws.tries += 1;
            let (outcome, held) = ws.dual.solve_from(lp, columns, f64::INFINITY, cap);
            ws.hits += held as u32;
            (outcome, held)
        }
        None => (ws.dual.solve(lp, f64::INFINITY, cap), false),
    };
    ws.started_warm = started_warm;
    match outcome {
        Outcome::Optimal => {
            let mut c = vec![0.0; n];
            // The deviation e = e+ - e- on the unit direction.
            let mut e = vec![0.0; dims];
            for (i, &b) in ws.dual.basis.iter().enumerate() {
                let v = ws.dual.xb[i].max(0.0);
                if b < n {
                    c[b] = v;
                } else if b < cols {
                    let lambda = deviation_cost.unwrap_or(1.0);
                    let sign = if (b - n).is_multiple_of(2) { 1.0 } else { -1.0 };
                    e[(b - n) / 2] += sign * v / lambda;
                }
            }
            if ws.dual.basis.iter().all(|&b| b < cols) {
                ws.warm = Some((dims, cols, ws.dual.basis.clone()));
            }
            let mut mix = mix_of(uncost(c, k), scale, ws.dual.pivots)?;
            // F c / S = d - e: the speed along d is that of the exact part times 1 - d.e.
            let along = 1.0 - e.iter().zip(d).map(|(a, b)| a * b).sum::<f64>();
            mix.deviation = e.iter().map(|v| v * v).sum::<f64>().sqrt();
            if mix.deviation > 0.0 {
                mix.speed_um_s *= along;
                if !(mix.speed_um_s > 0.0) {
                    return None;
                }
            }
            Some(mix)
        }
        Outcome::Infeasible | Outcome::Above => None,
        Outcome::Failed if cost.is_empty() => {
            ws.fallbacks += 1;
            fastest_toward_dense(f, dims, n, d, scale, ws)
        }
        Outcome::Failed => {
            // The dense tableau solves the unit-cost form: give it the costed columns.
            ws.fallbacks += 1;
            let costed: Vec<f64> = (0..n * dims).map(|e| f[e] / k(e / dims)).collect();
            fastest_toward_dense(&costed, dims, n, d, scale, ws).and_then(|m| {
                // The dense mix is y / sum y with speed scale / sum y: y back from both.
                let total = scale / m.speed_um_s;
                let y = m.weights.iter().map(|w| w * total).collect();
                mix_of(uncost(y, k), scale, m.pivots)
            })
        }
    }
}

/// `c_j = y_j / cost_j`: the solution on the costed columns back on the velocities.
fn uncost(y: Vec<f64>, k: impl Fn(usize) -> f64) -> Vec<f64> {
    y.into_iter().enumerate().map(|(j, v)| v / k(j)).collect()
}

/// The same LP on the dense two-phase tableau (the dual simplex's fallback).
fn fastest_toward_dense(f: &[f64], dims: usize, n: usize, d: &[f64], scale: f64, ws: &mut Workspace) -> Option<Mix> {
    let width = n + dims + 1;
    let rhs = width - 1;
    let (phase2, phase1) = (dims, dims + 1);
    ws.pivot_row.resize(width, 0.0);
    ws.basis.resize(dims, 0);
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
    if ws.basis.iter().all(|&b| b < n) {
        ws.warm = Some((dims, n, ws.basis.clone()));
    }
    mix_of(c, scale, pivots)
}

/// The mix of the optimal `c` (`None` where it is all zero).
fn mix_of(c: Vec<f64>, scale: f64, pivots: usize) -> Option<Mix> {
    let sum: f64 = c.iter().sum();
    if !(sum > 0.0) {
        return None;
    }
    Some(Mix {
        weights: c.iter().map(|v| v / sum).collect(),
        speed_um_s: scale / sum,
        pivots,
        deviation: 0.0,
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

    /// A reproducible stream of uniform values in [-0.5, 0.5[ (a 64-bit LCG from `seed`).
    fn uniform(seed: u64) -> impl FnMut() -> f64 {
        let mut state = seed;
        move || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((state >> 11) as f64) / ((1u64 << 53) as f64) - 0.5
        }
    }

    #[test]
    fn the_dual_simplex_and_the_dense_tableau_agree() {
        let mut next = uniform(11);
        let (mut both, mut neither) = (0, 0);
        for trial in 0..400 {
            let dims = 2 + trial % 6;
            let n = 1 + (trial * 5) % 30;
            let f: Vec<f64> = (0..n * dims).map(|_| next()).collect();
            let raw: Vec<f64> = (0..dims).map(|_| next()).collect();
            let len = raw.iter().map(|x| x * x).sum::<f64>().sqrt();
            let d: Vec<f64> = raw.iter().map(|x| x / len).collect();
            let dual = fastest_toward(&f, dims, n, &d, &mut Workspace::new());
            let scale = (0..n)
                .map(|j| f[j * dims..(j + 1) * dims].iter().map(|v| v * v).sum::<f64>().sqrt())
                .fold(0.0, f64::max);
            let dense = fastest_toward_dense(&f, dims, n, &d, scale, &mut Workspace::new());
            match (dual, dense) {
                (Some(a), Some(b)) => {
                    both += 1;
                    assert!(
                        (a.speed_um_s - b.speed_um_s).abs() <= 1e-9 * b.speed_um_s,
                        "{trial}: {a:?} {b:?}"
                    );
                }
                (None, None) => neither += 1,
                (a, b) => panic!("{trial}: dual {a:?}, dense {b:?}"),
            }
        }
        assert!(both > 50 && neither > 50, "{both} {neither}");
    }

    #[test]
    fn at_sixty_particles_and_six_hundred_modes_both_algorithms_agree() {
        // Velocities shaped like the ideal field's (mode u scaled by u, particles by their
        // own factor) at five random states, toward five random targets.
        let (dims, n) = (60usize, 600usize);
        for k in 0..5u64 {
            let (mut x, mut t) = (vec![0.0; dims], vec![0.0; dims]);
            crate::physics::sampling::continuous_point(1, dims, k, &mut x);
            crate::physics::sampling::continuous_point(2, dims, k, &mut t);
            let mut f = vec![0.0; dims * n];
            crate::physics::sampling::continuous_vectors(&x, n, &mut f);
            for u in 0..n {
                for i in 0..dims {
                    f[u * dims + i] *= (u + 1) as f64 * (1.0 + i as f64 / 60.0);
                }
            }
            let len = t.iter().zip(&x).map(|(a, b)| (a - b) * (a - b)).sum::<f64>().sqrt();
            let d: Vec<f64> = t.iter().zip(&x).map(|(a, b)| (a - b) / len).collect();
            let mut ws = Workspace::new();
            let dual = fastest_toward(&f, dims, n, &d, &mut ws).expect("interior: every direction has a mix");
            let scale = (0..n)
                .map(|j| f[j * dims..(j + 1) * dims].iter().map(|q| q * q).sum::<f64>().sqrt())
                .fold(0.0, f64::max);
            let dense = fastest_toward_dense(&f, dims, n, &d, scale, &mut Workspace::new()).unwrap();
            assert!(
                (dual.speed_um_s - dense.speed_um_s).abs() <= 1e-9 * dense.speed_um_s,
                "{k}"
            );
            assert_eq!(ws.fallbacks, 0);
        }
    }

    /// The velocity of `mix` (its weights over the columns of `f`).
    fn velocity(f: &[f64], dims: usize, mix: &Mix) -> Vec<f64> {
        (0..dims)
            .map(|i| mix.weights.iter().enumerate().map(|(j, w)| w * f[j * dims + i]).sum())
            .collect()
    }

    #[test]
    fn a_costly_deviation_keeps_the_exact_mix() {
        // Random problems with an exact mix: at a deviation cost far above the exact mix's
        // time the relaxed LP gives that mix (same speed, no deviation).
        let mut next = uniform(5);
        let mut compared = 0;
        for trial in 0..300 {
            let dims = 2 + trial % 4;
            let n = dims + 2 + trial % 12;
            let f: Vec<f64> = (0..n * dims).map(|_| next()).collect();
            let raw: Vec<f64> = (0..dims).map(|_| next()).collect();
            let len = raw.iter().map(|x| x * x).sum::<f64>().sqrt();
            let d: Vec<f64> = raw.iter().map(|x| x / len).collect();
            let Some(exact) = fastest_toward(&f, dims, n, &d, &mut Workspace::new()) else {
                continue;
            };
            if exact.speed_um_s < 1e-3 {
                continue;
            }
            let relaxed = relaxed_toward(&f, dims, n, &d, 1e7, &mut Workspace::new()).unwrap();
            assert!(relaxed.deviation < 1e-9, "{trial}: {relaxed:?}");
            assert!(
                (relaxed.speed_um_s - exact.speed_um_s).abs() <= 1e-9 * exact.speed_um_s,
                "{trial}: {relaxed:?} {exact:?}"
            );
            compared += 1;
        }
        assert!(compared > 100, "{compared}");
    }

    #[test]
    fn a_relaxed_mix_crosses_where_the_exact_one_crawls() {
        // Two nearly opposite modes, toward d = (0, 1), 5.7 degrees from the first: the exact
        // mix cancels them (speed 0.0005, as two particles whose vectors become parallel). A
        // deviation costing 10 plays the first mode alone, leaving d by 0.1 and moving at 1
        // along it; a deviation costing 1e6 keeps the exact mix (the negative control).
        let f = [0.1, 1.0, -0.1, -0.999];
        let d = [0.0, 1.0];
        let exact = fastest_toward(&f, 2, 2, &d, &mut Workspace::new()).unwrap();
        assert!((exact.speed_um_s - 0.0005).abs() < 1e-12, "{exact:?}");
        let cheap = relaxed_toward(&f, 2, 2, &d, 10.0, &mut Workspace::new()).unwrap();
        assert!(cheap.weights[0] > 0.999, "{cheap:?}");
        assert!((cheap.deviation - 0.1).abs() < 1e-9, "{cheap:?}");
        assert!((cheap.speed_um_s - 1.0).abs() < 1e-9, "{cheap:?}");
        // The reported speed is the mix's velocity along d.
        let v = velocity(&f, 2, &cheap);
        assert!(
            (v[0] * d[0] + v[1] * d[1] - cheap.speed_um_s).abs() < 1e-12,
            "{v:?} {cheap:?}"
        );
        let costly = relaxed_toward(&f, 2, 2, &d, 1e6, &mut Workspace::new()).unwrap();
        assert!(costly.deviation < 1e-9, "{costly:?}");
        assert!(
            (costly.speed_um_s - exact.speed_um_s).abs() < 1e-12,
            "{costly:?} {exact:?}"
        );
    }

    #[test]
    fn a_relaxed_mix_may_leave_the_cone_but_never_moves_backwards() {
        // (1,0) and (0,1) toward 100 degrees: no exact mix (it would need -x). Deviating
        // along x by cos 80 degrees, mode 2 moves at sin 80 degrees along d. When a unit of
        // deviation costs less than what any motion saves (0.5 here), nothing is played.
        let f = [1.0, 0.0, 0.0, 1.0];
        let t = 100f64.to_radians();
        let d = [t.cos(), t.sin()];
        assert!(fastest_toward(&f, 2, 2, &d, &mut Workspace::new()).is_none());
        let mix = relaxed_toward(&f, 2, 2, &d, 10.0, &mut Workspace::new()).unwrap();
        assert!(mix.weights[1] > 0.999, "{mix:?}");
        assert!((mix.speed_um_s - t.sin()).abs() < 1e-12, "{mix:?}");
        assert!((mix.deviation - t.cos().abs()).abs() < 1e-12, "{mix:?}");
        assert!(relaxed_toward(&f, 2, 2, &d, 0.5, &mut Workspace::new()).is_none());
        // Straight away from both modes nothing moves the state closer: no mix at any cost.
        assert!(relaxed_toward(&f, 2, 2, &[-0.6, -0.8], 1e6, &mut Workspace::new()).is_none());
    }

    #[test]
    fn a_direction_outside_the_cone_has_no_mix() {
        let f = [1.0, 0.0, 0.0, 1.0];
        assert!(fastest_toward(&f, 2, 2, &[-1.0, 0.0], &mut Workspace::new()).is_none());
        assert!(fastest_toward(&f, 2, 2, &[1.0, 0.0], &mut Workspace::new()).is_some());
    }
}
