//! Measuring control: the success rate S of closed-loop runs between random start/target pairs,
//! beside the locally controllable share R of the same starts (the follow-up's study).
//!
//! Trial `k` of a (p, N) cell starts at the sweep's sample `k` (`sampling::continuous_point` or
//! `grid_point`, the streams of `gridmap sweep`), so R here is the sweep's R on the same
//! positions, and every N of a study sees the same pairs. Its target comes from a stream of its
//! own, and so does its noise. `Targets::SameSide` moves each target coordinate into the
//! interval of the start between common nodes of every mode (`Model::barrier_between`; for
//! modes 1..N the two halves of the channel), where a noise-free plant can take it at all;
//! `Targets::Anywhere` keeps them uniform. A trial succeeds when the loop reaches the target
//! within the timeout. Parts of a study (`shard_range`) merge by adding counts.

use super::Model;
use super::policy::{Controller, Objective, Policy};
use super::simulate::{Ending, Setup, run};
use crate::analysis::statistics::{Z_95, wilson_interval};
use crate::kernels::class::Class;
use crate::kernels::lp::interior_nd_certified::{MarginMode, Workspace as NdWorkspace, classify};
use crate::physics::grid::Grid;
use crate::physics::sampling::{Positions, continuous_point, grid_point, stream};
use rand::RngExt;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Stream tags of the trials (beside `sampling::stream_tag`).
pub mod stream_tag {
    /// The stream of the trials' targets.
    pub const TARGET: u64 = 101;
    /// The stream of the trials' noise (Brownian steps and tracking errors).
    pub const NOISE: u64 = 102;
}

crate::choice! {
    /// Where targets are drawn.
    #[derive(Serialize, Deserialize)]
    #[serde(rename_all = "kebab-case")]
    pub enum Targets ("target distribution") {
        SameSide = "same-side": "Uniform, then moved to the start's side of every common node of the modes.",
        Anywhere = "anywhere": "Uniform over the channel.",
    }
}

/// The start and target of trial `index` (um).
pub fn pair(
    model: &Model,
    positions: Positions,
    grid: &Grid,
    seed: u64,
    index: u64,
    targets: Targets,
) -> (Vec<f64>, Vec<f64>) {
    let p = model.particles();
    let h = model.height_um();
    let mut from = vec![0.0; p];
    match positions {
        Positions::Continuous => {
            continuous_point(seed, p, index, &mut from);
            from.iter_mut().for_each(|x| *x *= h);
        }
        Positions::Grid => {
            let mut k = vec![0u64; p];
            grid_point(seed, p, index, grid.points, &mut k);
            for (x, &ki) in from.iter_mut().zip(&k) {
                *x = grid.position_um(ki);
            }
        }
    }
    let mut rng = stream(seed, stream_tag::TARGET, p as u64, index);
    let mut to: Vec<f64> = (0..p).map(|_| rng.random::<f64>() * h).collect();
    if targets == Targets::SameSide {
        for (t, &x) in to.iter_mut().zip(&from) {
            *t = same_side(model, x, *t);
        }
    }
    (from, to)
}

/// `t` moved into the interval between common nodes that holds `x`, keeping its relative
/// place (so a uniform `t` stays uniform there).
fn same_side(model: &Model, x: f64, t: f64) -> f64 {
    let h = model.height_um();
    if model.barrier_between(x, t).is_none() {
        return t;
    }
    // The nodes around x, and around t.
    let around = |y: f64| {
        let lo = last_barrier_below(model, y);
        let hi = model.barrier_between(y, h).unwrap_or(h);
        (lo, hi)
    };
    let (a, b) = around(x);
    let (c, d) = around(t);
    a + (t - c) / (d - c) * (b - a)
}

fn last_barrier_below(model: &Model, y: f64) -> f64 {
    let mut lo = 0.0;
    while let Some(z) = model.barrier_between(lo, y) {
        lo = z;
    }
    lo
}

/// What a study runs.
#[derive(Clone, Debug)]
pub struct Study {
    /// How each run is set up (steps, mixing, tolerance, timeout, noise).
    pub setup: Setup,
    /// Where the starts are drawn (grid points or continuous).
    pub positions: Positions,
    /// The grid the starts are drawn from with grid positions.
    pub grid: Grid,
    /// Where the targets are drawn.
    pub targets: Targets,
    /// The seed of the trials' streams: the same seed gives the same trials.
    pub seed: u64,
    /// What the `lp` policy's mix optimises.
    pub objective: Objective,
    /// Trials per (p, N, policy) cell.
    pub trials: u64,
}

/// The counts of one (p, N, policy) cell over a range of trials. Read back from a part file,
/// a field this version does not know is refused (a merge would drop it).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Cell {
    /// The particle count p.
    pub particles: u32,
    /// The mode count N (modes 1..=N).
    pub modes: u32,
    /// The policy that steered.
    pub policy: Policy,
    /// Trials run.
    pub trials: u64,
    /// Trials that reached their target.
    pub successes: u64,
    /// Starts that are locally controllable (`interior`) under the N modes.
    pub controllable_starts: u64,
    /// Runs that ended stuck (noise off, nothing moves the state closer).
    pub stuck: u64,
    /// Control steps of the successes, summed (an integer, so that parts merge exactly).
    pub success_steps: u64,
    /// Simulated time of the successes, summed in whole microseconds (an integer, so that
    /// parts merge exactly; automatic steps differ in length).
    #[serde(default)]
    pub success_time_us: u64,
    /// Control steps, over every trial, whose given step or sub-step broke the physics rule
    /// (`steer::timing`; 0 with automatic timing).
    #[serde(default)]
    pub steps_outside_rule: u64,
    /// The given control step, s; `None` for automatic steps.
    pub step_s: Option<f64>,
}

impl Cell {
    /// The same cell (p, N, policy, step) with every count zero: what parts are added to.
    pub fn emptied(&self) -> Cell {
        Cell {
            trials: 0,
            successes: 0,
            controllable_starts: 0,
            stuck: 0,
            success_steps: 0,
            success_time_us: 0,
            steps_outside_rule: 0,
            ..self.clone()
        }
    }

    /// Adds another part's counts of the same cell (a shard of the trials).
    pub fn add(&mut self, other: &Cell) {
        self.trials += other.trials;
        self.successes += other.successes;
        self.controllable_starts += other.controllable_starts;
        self.stuck += other.stuck;
        self.success_steps += other.success_steps;
        self.success_time_us += other.success_time_us;
        self.steps_outside_rule += other.steps_outside_rule;
    }
}

/// Trials `[start, end)` of one cell: `controller_model` is what the controller believes,
/// `plant` what moves; `tick` is called with the number of trials finished.
#[allow(clippy::too_many_arguments)]
pub fn run_cell(
    study: &Study,
    controller_model: &Model,
    plant: &Model,
    policy: Policy,
    range: (u64, u64),
    tick: &(dyn Fn(u64) + Sync),
) -> Cell {
    let p = plant.particles();
    let n = controller_model.modes().len();
    let results: Vec<(bool, bool, Ending, u64, u64, u64)> = (range.0..range.1)
        .into_par_iter()
        .map_init(
            || {
                (
                    // A study counts endings, steps and time: no verdict per step.
                    Controller::new(controller_model.clone(), policy, study.setup.timing)
                        .with_objective(study.objective)
                        .with_verdicts(false),
                    NdWorkspace::new(),
                    vec![0.0; n * p],
                )
            },
            |(controller, nd, vel), k| {
                let (from, to) = pair(plant, study.positions, &study.grid, study.seed, k, study.targets);
                controller_model.velocities(&from, vel);
                let start_ok = classify(vel, p, n, MarginMode::Verdict, false, nd).class == Class::Interior;
                let mut rng = stream(study.seed, stream_tag::NOISE, p as u64, k);
                let r = run(controller, plant, &study.setup, &from, &to, &mut rng, false);
                tick(1);
                let time_us = (r.time_s * 1e6).round() as u64;
                (
                    r.reached,
                    start_ok,
                    r.ending,
                    r.control_steps as u64,
                    time_us,
                    r.steps_outside_rule as u64,
                )
            },
        )
        .collect();
    let mut cell = Cell {
        particles: p as u32,
        modes: n as u32,
        policy,
        trials: results.len() as u64,
        successes: 0,
        controllable_starts: 0,
        stuck: 0,
        success_steps: 0,
        success_time_us: 0,
        steps_outside_rule: 0,
        step_s: study.setup.timing.step_s,
    };
    for (reached, start_ok, ending, steps, time_us, outside) in results {
        cell.successes += reached as u64;
        cell.controllable_starts += start_ok as u64;
        cell.stuck += (ending == Ending::Stuck) as u64;
        cell.steps_outside_rule += outside;
        if reached {
            cell.success_steps += steps;
            cell.success_time_us += time_us;
        }
    }
    cell
}

/// A cell's rates with 95 % Wilson intervals.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CellReport {
    /// The counts.
    #[serde(flatten)]
    pub cell: Cell,
    /// S, the success rate.
    pub success: f64,
    /// The 95 % Wilson interval of `success`.
    pub success_ci95: (f64, f64),
    /// R, the locally controllable share of the starts.
    pub controllable: f64,
    /// The 95 % Wilson interval of `controllable`.
    pub controllable_ci95: (f64, f64),
    /// 1 - p/N, the follow-up's noise-free estimate of S.
    pub one_minus_p_over_n: f64,
    /// Mean time of the successes, s (simulated).
    pub mean_success_time_s: Option<f64>,
    /// Mean number of control steps of the successes.
    pub mean_success_steps: Option<f64>,
}

impl CellReport {
    /// The rates and intervals of `cell`.
    pub fn new(cell: &Cell) -> CellReport {
        let n = cell.trials.max(1) as f64;
        CellReport {
            success: cell.successes as f64 / n,
            success_ci95: wilson_interval(cell.successes, cell.trials, Z_95),
            controllable: cell.controllable_starts as f64 / n,
            controllable_ci95: wilson_interval(cell.controllable_starts, cell.trials, Z_95),
            one_minus_p_over_n: 1.0 - cell.particles as f64 / cell.modes as f64,
            mean_success_time_s: (cell.successes > 0)
                .then(|| cell.success_time_us as f64 * 1e-6 / cell.successes as f64),
            mean_success_steps: (cell.successes > 0).then(|| cell.success_steps as f64 / cell.successes as f64),
            cell: cell.clone(),
        }
    }
}

/// Pearson's correlation coefficient of paired values (`None` for fewer than 3 pairs or no
/// spread).
pub fn correlation(pairs: &[(f64, f64)]) -> Option<f64> {
    let n = pairs.len() as f64;
    if pairs.len() < 3 {
        return None;
    }
    let (mx, my) = (
        pairs.iter().map(|p| p.0).sum::<f64>() / n,
        pairs.iter().map(|p| p.1).sum::<f64>() / n,
    );
    let (mut sxy, mut sxx, mut syy) = (0.0, 0.0, 0.0);
    for &(x, y) in pairs {
        sxy += (x - mx) * (y - my);
        sxx += (x - mx) * (x - mx);
        syy += (y - my) * (y - my);
    }
    (sxx > 0.0 && syy > 0.0).then(|| sxy / (sxx * syy).sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::physics::model::{ModeSet, Physics};

    #[test]
    fn same_side_targets_stay_on_the_start_side_and_keep_their_place() {
        let physics = Physics::with_defaults(2, 5).unwrap();
        let m = Model::ideal(&physics, &ModeSet::first(5).unwrap());
        assert_eq!(same_side(&m, 100.0, 600.0), 200.0);
        assert_eq!(same_side(&m, 700.0, 100.0), 500.0);
        assert_eq!(same_side(&m, 100.0, 300.0), 300.0);
    }

    #[test]
    fn correlation_of_a_line_is_one_and_of_its_mirror_minus_one() {
        let up: Vec<_> = (0..5).map(|i| (i as f64, 2.0 * i as f64 + 1.0)).collect();
        let down: Vec<_> = (0..5).map(|i| (i as f64, -(i as f64))).collect();
        assert!((correlation(&up).unwrap() - 1.0).abs() < 1e-12);
        assert!((correlation(&down).unwrap() + 1.0).abs() < 1e-12);
    }
}
