//! The closed loop, simulated: each control step the controller sees the state (with tracking
//! noise), decides, and the plant moves under what is played.
//!
//! Mixing, how a decision's weights become motion:
//! - `Multiplex` (what hardware does): the step is cut into sub-steps; each plays one mode, or
//!   nothing, chosen by the duty-cycle accumulator (`policy::Multiplexer`), through the mode's
//!   exact flow. As the sub-step shrinks this converges to the continuous mix (a test).
//! - `Continuous` (the averaging limit): the state follows `dx/dt = sum_u w_u f_u(x)` for the
//!   whole step, integrated by classical Runge-Kutta with at least 16 steps and at most 0.2 /
//!   (the mix's largest rate |dv/dX|) seconds each.
//!
//! The plant is a `Model` that may differ from the controller's (model error, `--plant-field`).
//! Brownian motion adds `sqrt(2 D h)` times a standard normal per particle per plant interval
//! `h` (a sub-step, or the whole step for the continuous mix), `D = k_B T / (6 pi eta a)`;
//! walls reflect. Every random number comes from one stream per run (`sampling::stream`), so
//! a seed gives the same run on every machine.

use super::policy::{Controller, Decision, Multiplexer, Rule, distance};
use super::timing::Timing;
use super::{Growths, Model};
use rand::rngs::StdRng;
use rand_distr::{Distribution, StandardNormal};
use serde::Serialize;

crate::choice! {
    /// How a mix of modes is played within a control step.
    #[derive(Serialize)]
    #[serde(rename_all = "lowercase")]
    pub enum Mixing ("mixing") {
        Multiplex = "multiplex": "One mode per sub-step, by duty-cycle accumulation (hardware).",
        Continuous = "continuous": "The weighted average of the modes' velocities (the limit of fast switching).",
    }
}

/// Noise in the loop.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Noise {
    /// Per particle, um^2/s; empty for no Brownian motion.
    pub diffusion_um2_s: Vec<f64>,
    /// Standard deviation of each tracked coordinate, um.
    pub tracking_um: f64,
}

impl Noise {
    /// Whether the run is noise-free (no Brownian motion, no tracking noise).
    pub fn is_off(&self) -> bool {
        self.diffusion_um2_s.iter().all(|&d| d == 0.0) && self.tracking_um == 0.0
    }
}

/// How a run is set up.
#[derive(Clone, Debug)]
pub struct Setup {
    /// The control step and the multiplexing sub-step: given, or from the physics
    /// (`steer::timing`) for the modes each decision plays. `run` gives it to the
    /// controller, which decides with it.
    pub timing: Timing,
    /// How a mix of modes is played within a step.
    pub mixing: Mixing,
    /// Reached when every particle is within this distance of its target, um.
    pub tolerance_um: f64,
    /// The run ends unreached after this long, s.
    pub timeout_s: f64,
    /// Brownian motion and tracking noise.
    pub noise: Noise,
}

/// One control step as recorded.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StepRecord {
    /// Time at the start of the step, s.
    pub t_s: f64,
    /// The true state at the start of the step, um.
    pub x_um: Vec<f64>,
    /// What the controller saw, um.
    pub seen_um: Vec<f64>,
    /// What the controller decided at the seen state.
    #[serde(flatten)]
    pub decision: Decision,
    /// What the plant played: (mode, seconds) per sub-step in order; mode 0 is silence.
    pub played: Vec<(u32, f64)>,
}

/// Why a run ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Ending {
    /// Every particle within the tolerance of its target.
    Reached,
    /// The timeout passed first.
    Timeout,
    /// Noise off and nothing moves the state closer (or the state stopped moving, or its
    /// distance to the target did not improve in `STALL_STEPS` steps).
    Stuck,
}

/// A simulated run.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Run {
    /// Whether every particle ended within the tolerance of its target.
    pub reached: bool,
    /// Why the run ended.
    pub ending: Ending,
    /// Control steps taken.
    pub control_steps: usize,
    /// Time of the end (the step at which the target was reached), s.
    pub time_s: f64,
    /// Length of the path in R^p, um (the sum of the plant's moves).
    pub path_length_um: f64,
    /// The start, um.
    pub from_um: Vec<f64>,
    /// The target, um.
    pub to_um: Vec<f64>,
    /// The true state at the end, um.
    pub end_um: Vec<f64>,
    /// The largest |x_i - target_i| at the end, um.
    pub end_error_um: f64,
    /// The smallest margin t* seen along the path (the controller's view; NaN, as the share
    /// below, where the controller makes no verdicts, `Controller::verdicts`).
    pub min_margin: f64,
    /// The share of steps at a locally controllable state.
    pub controllable_share: f64,
    /// Control steps whose given step or sub-step was longer than the physics rule allows
    /// for the modes played (`steer::timing`; 0 with automatic timing).
    pub steps_outside_rule: usize,
    /// The shortest and the longest control step played, s.
    pub step_range_s: (f64, f64),
    /// Every control step (kept by `run` only when asked to record; not in the JSON).
    #[serde(skip)]
    pub steps: Vec<StepRecord>,
}

impl Run {
    /// The modes played in order as (mode, seconds), silence left out and repeats joined (the
    /// form `gridmap trajectory --schedule` takes). Replayed with the exact flows (noise off)
    /// they give the same end state up to rounding, which the flow can stretch: where a mix
    /// holds a particle between two modes that both push it away from their cell borders, the
    /// open-loop replay drifts from the closed-loop path (5e-5 um after 54 s for the paper's
    /// example; docs/steering.md "Steering"). `played` in order replays bit for bit.
    pub fn schedule(&self) -> Vec<(u32, f64)> {
        let mut out: Vec<(u32, f64)> = Vec::new();
        for &(u, t) in self.steps.iter().flat_map(|s| &s.played) {
            if u == 0 {
                continue;
            }
            match out.last_mut() {
                Some((v, total)) if *v == u => *total += t,
                _ => out.push((u, t)),
            }
        }
        out
    }
}

/// The most control steps a run takes before it ends as a timeout (automatic steps at a
/// thousand modes are tens of microseconds).
pub const MAX_CONTROL_STEPS: usize = 10_000_000;

/// Noise off, a run whose distance to the target has not improved by a hundredth of the
/// tolerance in this many control steps ends stuck (a limit cycle or a crawl that a timeout
/// would otherwise run out at automatic steps' cost).
pub const STALL_STEPS: usize = 5_000;

/// The largest per-particle distance.
pub fn max_error(x: &[f64], target: &[f64]) -> f64 {
    x.iter().zip(target).fold(0.0, |m, (a, b)| m.max((a - b).abs()))
}

/// The closed loop from `from_um` to `to_um`: `controller` decides on what it sees, `plant`
/// moves. `record` keeps every step (a trial keeps none).
pub fn run(
    controller: &mut Controller,
    plant: &Model,
    setup: &Setup,
    from_um: &[f64],
    to_um: &[f64],
    rng: &mut StdRng,
    record: bool,
) -> Run {
    controller.reset();
    // The setup's timing is what the run plays: the controller decides with it.
    controller.timing = setup.timing;
    let p = from_um.len();
    let h = plant.height_um();
    let mut x = from_um.to_vec();
    let mut seen = x.clone();
    let mut mux = Multiplexer::new();
    let mut growths = Growths::default();
    let mut t = 0.0;
    let mut length = 0.0;
    let mut min_margin = f64::INFINITY;
    let (mut steps, mut controllable) = (0usize, 0usize);
    let mut records = Vec::new();
    let (mut outside, mut shortest, mut longest) = (0usize, f64::INFINITY, 0.0f64);
    let quiet = setup.noise.is_off();
    // The stall rule (noise off): the best distance to the target must improve by a
    // hundredth of the tolerance within `STALL_STEPS` control steps.
    let (mut best, mut since_best) = (f64::INFINITY, 0usize);
    let ending = loop {
        if max_error(&x, to_um) <= setup.tolerance_um {
            break Ending::Reached;
        }
        if t >= setup.timeout_s || steps >= MAX_CONTROL_STEPS {
            break Ending::Timeout;
        }
        for i in 0..p {
            seen[i] = (x[i] + setup.noise.tracking_um * gauss(rng)).clamp(0.0, h);
        }
        let decision = controller.decide(&seen, to_um, None);
        min_margin = min_margin.min(decision.margin);
        controllable += decision.controllable as usize;
        outside += !decision.within_rule as usize;
        steps += 1;
        let step = decision.step_s;
        (shortest, longest) = (shortest.min(step), longest.max(step));
        let substeps = ((step / decision.substep_s).round() as usize).max(1);
        let sub = step / substeps as f64;
        let before = x.clone();
        let mut played: Vec<(u32, f64)> = Vec::new();
        // Each sub-step as played, unjoined: replayed in this order with the same flows, they
        // give the same state bit for bit.
        let mut add = |u: u32, dt: f64| played.push((u, dt));
        match setup.mixing {
            Mixing::Multiplex => {
                let mut start = x.clone();
                mux.play(&decision.weights, substeps, |j| {
                    start.copy_from_slice(&x);
                    match j {
                        Some(j) => {
                            plant.flow_with(j, &mut x, sub, &mut growths);
                            add(plant.modes()[j], sub);
                        }
                        None => add(0, sub),
                    }
                    brownian(&mut x, &setup.noise, sub, h, rng);
                    length += distance(&start, &x);
                });
            }
            Mixing::Continuous => {
                integrate_mix(plant, &decision.weights, &mut x, step);
                for (j, &w) in decision.weights.iter().enumerate() {
                    if w > 0.0 {
                        add(plant.modes()[j], w * step);
                    }
                }
                brownian(&mut x, &setup.noise, step, h, rng);
                length += distance(&before, &x);
            }
        }
        let now = distance(&x, to_um);
        if now < best - 0.01 * setup.tolerance_um {
            (best, since_best) = (now, 0);
        } else {
            since_best += 1;
        }
        let stuck = quiet && (decision.rule == Rule::Stuck || x == before || since_best >= STALL_STEPS);
        if record {
            records.push(StepRecord {
                t_s: t,
                x_um: before,
                seen_um: seen.clone(),
                decision,
                played,
            });
        }
        // A given step keeps time as a multiple of it (no drift of the sum).
        t = match setup.timing.step_s {
            Some(given) => steps as f64 * given,
            None => t + step,
        };
        if stuck {
            break Ending::Stuck;
        }
    };
    Run {
        reached: ending == Ending::Reached,
        ending,
        control_steps: steps,
        time_s: t,
        path_length_um: length,
        from_um: from_um.to_vec(),
        to_um: to_um.to_vec(),
        end_error_um: max_error(&x, to_um),
        end_um: x,
        min_margin: if controller.verdicts { min_margin } else { f64::NAN },
        controllable_share: if controller.verdicts {
            controllable as f64 / steps.max(1) as f64
        } else {
            f64::NAN
        },
        steps_outside_rule: outside,
        step_range_s: if steps == 0 { (0.0, 0.0) } else { (shortest, longest) },
        steps: records,
    }
}

fn gauss(rng: &mut StdRng) -> f64 {
    StandardNormal.sample(rng)
}

/// Brownian displacement over `dt`, reflected at the walls 0 and `h`.
fn brownian(x: &mut [f64], noise: &Noise, dt: f64, h: f64, rng: &mut StdRng) {
    if noise.diffusion_um2_s.is_empty() {
        return;
    }
    for (xi, &d) in x.iter_mut().zip(&noise.diffusion_um2_s) {
        let mut v = *xi + (2.0 * d * dt).sqrt() * gauss(rng);
        if v < 0.0 {
            v = -v;
        }
        if v > h {
            v = 2.0 * h - v;
        }
        *xi = v.clamp(0.0, h);
    }
}

/// `dx/dt = sum_j w_j f_j(x)` over `duration`, by classical Runge-Kutta.
pub fn integrate_mix(model: &Model, weights: &[f64], x: &mut [f64], duration: f64) {
    let rate = model.stiffness(weights);
    if rate == 0.0 {
        return;
    }
    let count = ((duration * rate / 0.2).ceil() as usize).clamp(16, 1_000_000);
    let dt = duration / count as f64;
    let p = x.len();
    let f = |y: &[f64], out: &mut [f64]| {
        for (i, o) in out.iter_mut().enumerate() {
            *o = weights
                .iter()
                .enumerate()
                .filter(|(_, w)| **w > 0.0)
                .map(|(j, w)| w * model.velocity(j, i, y[i]))
                .sum();
        }
    };
    let (mut k1, mut k2, mut k3, mut k4, mut y) =
        (vec![0.0; p], vec![0.0; p], vec![0.0; p], vec![0.0; p], vec![0.0; p]);
    for _ in 0..count {
        f(x, &mut k1);
        for i in 0..p {
            y[i] = x[i] + 0.5 * dt * k1[i];
        }
        f(&y, &mut k2);
        for i in 0..p {
            y[i] = x[i] + 0.5 * dt * k2[i];
        }
        f(&y, &mut k3);
        for i in 0..p {
            y[i] = x[i] + dt * k3[i];
        }
        f(&y, &mut k4);
        for i in 0..p {
            x[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
    }
}

/// Replays a schedule of (mode, seconds) with the model's exact flows from `from_um`, as
/// [`run`] plays them (`Model::flow_with`: a multiplexed run's sub-steps replay bit for bit).
pub fn replay(model: &Model, from_um: &[f64], schedule: &[(u32, f64)]) -> Vec<f64> {
    let mut x = from_um.to_vec();
    let mut growths = Growths::default();
    for &(u, t) in schedule {
        if let Some(j) = model.modes().iter().position(|&m| m == u) {
            model.flow_with(j, &mut x, t, &mut growths);
        }
    }
    x
}
