//! The controllers: given where the particles are seen and where they should go, what to play
//! for the next step.
//!
//! - `lp` (the Tampere group's linear program, in its fastest form): the mix of modes that
//!   moves the state exactly toward the target at the highest speed (`lp::fastest_toward`).
//!   Near the target the mix is scaled down so that one step covers the remaining distance;
//!   the rest of the step is silence. Where no mix moves exactly toward the target (the state
//!   is not locally controllable, or the target direction lies outside the cone of the
//!   modes), the stated fallback: the single mode with the best angle to the target direction
//!   (largest cosine; for two particles the best angle of any mix, since the cone's nearest
//!   direction is one of its edges), if it moves the state closer at all; otherwise nothing
//!   is played (`Rule::Stuck`).
//! - `greedy` (the Aalto group's rule): the single mode whose exact one-step prediction lands
//!   nearest the target; silence if none lands nearer than staying.
//!
//! `Multiplexer` turns weights into one mode (or silence) per sub-step with a duty-cycle
//! accumulator, as hardware that plays one frequency at a time does.

use super::Model;
use super::lp::{Workspace as LpWorkspace, cheapest_toward, relaxed_toward};
use super::timing::{LONGEST_STEP_S, Limits, Timing, any_mode_limits, limits, step_of, substep_of, within};
use crate::analysis::authority::authority;
use crate::kernels::class::Class;
use crate::kernels::cpu::interior2d::classify_vectors;
use crate::kernels::lp::interior_nd_certified::{MarginMode, Workspace as NdWorkspace, classify};
use glam::DVec2;
use serde::{Deserialize, Serialize};

crate::choice! {
    /// How the loop picks what to play.
    #[derive(Serialize, Deserialize)]
    #[serde(rename_all = "lowercase")]
    pub enum Policy ("steering policy") {
        Lp = "lp": "The fastest mix of modes toward the target, a linear program (what it optimises: --objective).",
        Greedy = "greedy": "The single mode whose exact one-step prediction lands nearest the target.",
    }
}

crate::choice! {
    /// What the `lp` policy's mix optimises.
    #[derive(Serialize, Deserialize)]
    #[serde(rename_all = "lowercase")]
    pub enum Objective ("LP objective") {
        Relaxed = "relaxed": "The fastest mix toward the target that may leave the exact direction at a cost per unit of deviation: crosses states where the exact direction crawls (two particles' vectors nearly parallel).",
        Fastest = "fastest": "The fastest mix exactly toward the target (every mode costs its time).",
        Coarse = "coarse": "The mix of least time times mode number per unit distance: prefers modes with large spatial scales H/(2u), so that a step may move far (fewer, longer automatic steps).",
    }
}

/// Which rule produced a decision.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Rule {
    /// The LP's mix, exactly toward the target.
    Exact,
    /// The relaxed LP's mix, toward the target but off its exact direction.
    Relaxed,
    /// The LP had no mix: the single mode with the best angle to the target.
    BestAngle,
    /// The greedy policy's choice.
    Greedy,
    /// Nothing moves the state closer: silence.
    Stuck,
    /// Already at the target: silence.
    Arrived,
}

/// What to play for one step.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Decision {
    /// Fraction of the step each mode plays (in the model's mode order); the rest is silence.
    pub weights: Vec<f64>,
    /// The speed toward the target of the full-step mix (before scaling down near the
    /// target), um/s; the component along the target direction for single-mode rules.
    pub speed_um_s: f64,
    /// The signed margin t* of the n-dimensional test at the seen state (DESIGN.md section 2),
    /// NaN where the controller makes no verdicts ([`Controller::verdicts`]),
    /// or, where `margin_is_bound`, a bound on it toward zero: a lower bound for a locally
    /// controllable state, an upper bound (t* at most this, below zero) for one that is not
    /// (the test stops once the verdict is certain,
    /// `kernels::lp::interior_nd_certified::MarginMode::Verdict`).
    pub margin: f64,
    /// Whether `margin` is a bound on t* rather than t* itself.
    pub margin_is_bound: bool,
    /// Where 0 lies with respect to the hull of the mode vectors at the seen state. For two
    /// particles the class of `cpu::interior2d::classify_vectors`, the test `gridmap hull`
    /// runs (exact on the degenerate lines); otherwise the n-dimensional test's. The vectors
    /// are `Model::velocities`, noise-level values zeroed (the zero floor of `Model::velocity`).
    /// `None` where the controller makes no verdicts ([`Controller::verdicts`]).
    pub class: Option<Class>,
    /// Whether the seen state is locally controllable (`class` is `interior`; false without
    /// a verdict).
    pub controllable: bool,
    /// The control authority, um/s: the speed available in every direction (the distance
    /// from 0 to the hull's boundary, `authority::authority`; 0 unless `interior`), for two
    /// particles; `None` for more (it needs the hull's facets). Unlike `margin`, which is on
    /// unit vectors, it is in physical units: the one to threshold on.
    pub authority_um_s: Option<f64>,
    /// Which rule chose what to play (the LP, its fallback, silence).
    pub rule: Rule,
    /// How long to play the weights, s: the given control step, or the one from the physics
    /// (`steer::timing`) for the modes played.
    pub step_s: f64,
    /// How long each multiplexed sub-step lasts, s (the step cut into a whole number of them).
    pub substep_s: f64,
    /// Whether `step_s` and `substep_s` keep within the physics rule for the modes played
    /// (always for automatic timing; a given step or sub-step may not).
    pub within_rule: bool,
}

/// A controller: the model it believes, the policy, the timing, and its buffers.
#[derive(Clone, Debug)]
pub struct Controller {
    /// What the controller believes: the physics and the modes.
    pub model: Model,
    /// How it picks what to play.
    pub policy: Policy,
    /// The control step and sub-step, given or from the physics (`steer::timing`).
    pub timing: Timing,
    /// What the `lp` policy's mix optimises.
    pub objective: Objective,
    /// Whether each decision classifies the seen state (`Decision::class`, `margin`,
    /// `authority_um_s`); on by default. No rule's choice depends on it: a study that reads
    /// neither turns it off (`trials::run_cell`), so that its decisions skip the
    /// n-dimensional test (at p = 60 / N = 600, 17 % of trial 0's time). See
    /// [`Controller::with_verdicts`].
    pub verdicts: bool,
    velocities: Vec<f64>,
    costs: Vec<f64>,
    lp: LpWorkspace,
    lp_pivots: usize,
    lp_totals: (usize, usize, usize),
    nd: NdWorkspace,
}

/// The relaxed objective's cost of a unit of deviation from the exact direction, in units of
/// the time per unit distance at the fastest mode's speed (`lp::relaxed_toward`): the exact
/// mix is kept unless it is more than about a thousand times slower than the fastest mode.
/// Measured at p = 2..3, N = 3..12 (1,000 trials each, same seeds): 10 loses S at N = 3..5,
/// 100 and 1,000 win in every row, 1,000 most (docs/steering.md).
pub const DEVIATION_COST: f64 = 1000.0;

/// A deviation below this (on the unit direction) is the LP's rounding: the mix is exact.
const DEVIATION_FLOOR: f64 = 1e-9;

/// Euclidean distance.
pub fn distance(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum::<f64>().sqrt()
}

impl Controller {
    /// A controller for `model` deciding by `policy` with `timing`, the relaxed mix (see
    /// [`Controller::with_objective`]), its accumulator empty.
    pub fn new(model: Model, policy: Policy, timing: Timing) -> Controller {
        Controller {
            model,
            policy,
            timing,
            objective: Objective::Relaxed,
            verdicts: true,
            velocities: Vec::new(),
            costs: Vec::new(),
            lp: LpWorkspace::new(),
            lp_pivots: 0,
            lp_totals: (0, 0, 0),
            nd: NdWorkspace::new(),
        }
    }

    /// The same controller with the `lp` policy optimising `objective`.
    pub fn with_objective(mut self, objective: Objective) -> Controller {
        self.objective = objective;
        self.costs = match objective {
            Objective::Fastest | Objective::Relaxed => Vec::new(),
            Objective::Coarse => self.model.modes().iter().map(|&u| u as f64).collect(),
        };
        self
    }

    /// The same controller with its per-decision verdicts on or off ([`Controller::verdicts`]).
    pub fn with_verdicts(mut self, verdicts: bool) -> Controller {
        self.verdicts = verdicts;
        self
    }

    /// Simplex pivots of the last LP solve, and whether it started from the last basis.
    pub fn last_lp(&self) -> (usize, bool) {
        (self.lp_pivots, self.lp.started_warm)
    }

    /// Over every LP decision since the controller was made: the decisions, their simplex
    /// pivots, and how many started from the last basis.
    pub fn lp_totals(&self) -> (usize, usize, usize) {
        self.lp_totals
    }

    /// Forgets what earlier decisions leave behind (the LP's warm basis), so that a new run
    /// does not depend on the runs before it.
    pub fn reset(&mut self) {
        self.lp.forget();
    }

    /// The decision for a step from the seen state `seen_um` toward `target_um`, under the
    /// controller's policy (or `policy` where given).
    pub fn decide(&mut self, seen_um: &[f64], target_um: &[f64], policy: Option<Policy>) -> Decision {
        let p = seen_um.len();
        let n = self.model.modes().len();
        self.velocities.resize(n * p, 0.0);
        self.model.velocities(seen_um, &mut self.velocities);
        let (mut class, mut authority_um_s, mut margin, mut margin_is_bound) = (None, None, f64::NAN, false);
        if self.verdicts {
            let verdict = classify(&self.velocities, p, n, MarginMode::Verdict, false, &mut self.nd);
            (margin, margin_is_bound) = (verdict.margin, verdict.margin_is_bound);
            class = Some(verdict.class);
            if p == 2 {
                let vectors: Vec<DVec2> = self
                    .velocities
                    .chunks_exact(2)
                    .map(|v| DVec2::new(v[0], v[1]))
                    .collect();
                class = Some(classify_vectors(vectors.iter().copied()));
                authority_um_s = Some(authority(&vectors));
            }
        }
        let mut decision = Decision {
            weights: vec![0.0; n],
            speed_um_s: 0.0,
            margin,
            margin_is_bound,
            class,
            controllable: class == Some(Class::Interior),
            authority_um_s,
            rule: Rule::Arrived,
            step_s: 0.0,
            substep_s: 0.0,
            within_rule: true,
        };
        let dist = distance(seen_um, target_um);
        let limits = if dist == 0.0 {
            None
        } else {
            match policy.unwrap_or(self.policy) {
                Policy::Lp => self.lp_rule(seen_um, target_um, dist, &mut decision),
                Policy::Greedy => self.greedy_rule(seen_um, target_um, dist, &mut decision),
            }
        };
        if limits.is_none() && self.timing.step_s.is_none() {
            // Nothing is played: silence for the shortest step the rule allows any mode, so
            // that a noisy loop looks again soon.
            decision.step_s = self.all_modes_limits(seen_um).map_or(LONGEST_STEP_S, |l| l.step_s);
        } else {
            decision.step_s = step_of(self.timing, limits);
        }
        decision.substep_s = substep_of(self.timing, limits, decision.step_s);
        decision.within_rule = within(limits, decision.step_s, decision.substep_s);
        decision
    }

    /// The rule's limits where any one mode may play the step (the greedy policy's step, and
    /// the silence's), at the seen state.
    fn all_modes_limits(&self, seen: &[f64]) -> Option<Limits> {
        any_mode_limits(&self.model, &self.velocities, seen.len())
    }

    /// The step for a mix moving at `speed` toward a target `dist` away: the given one or the
    /// rule's; and the duty that covers the remaining distance (1 unless nearer than a step).
    fn step_and_duty(&self, limits: Option<Limits>, speed: f64, dist: f64) -> f64 {
        let step = step_of(self.timing, limits);
        (dist / (speed * step)).min(1.0)
    }

    fn lp_rule(&mut self, seen: &[f64], target: &[f64], dist: f64, out: &mut Decision) -> Option<Limits> {
        let p = seen.len();
        let n = out.weights.len();
        let d: Vec<f64> = seen.iter().zip(target).map(|(x, t)| (t - x) / dist).collect();
        let mix = match self.objective {
            Objective::Relaxed => relaxed_toward(&self.velocities, p, n, &d, DEVIATION_COST, &mut self.lp),
            _ => cheapest_toward(&self.velocities, p, n, &d, &self.costs, &mut self.lp),
        };
        if let Some(mix) = mix {
            self.lp_pivots = mix.pivots;
            self.lp_totals.0 += 1;
            self.lp_totals.1 += mix.pivots;
            self.lp_totals.2 += self.lp.started_warm as usize;
            let lim = limits(&self.model, &mix.weights, &self.velocities, p);
            // One full step at speed s covers s * step; nearer than that, play a fraction.
            let duty = self.step_and_duty(lim, mix.speed_um_s, dist);
            out.weights = mix.weights.iter().map(|w| w * duty).collect();
            out.speed_um_s = mix.speed_um_s;
            out.rule = if mix.deviation > DEVIATION_FLOOR {
                Rule::Relaxed
            } else {
                Rule::Exact
            };
            return lim;
        }
        self.lp_pivots = 0;
        // Fallback: the single mode with the largest cosine to d, if it is positive.
        let mut best = (0.0, usize::MAX, 0.0);
        for j in 0..n {
            let v = &self.velocities[j * p..(j + 1) * p];
            let norm = v.iter().map(|a| a * a).sum::<f64>().sqrt();
            let along: f64 = v.iter().zip(&d).map(|(a, b)| a * b).sum();
            if norm > 0.0 && along / norm > best.0 {
                best = (along / norm, j, along);
            }
        }
        if best.1 == usize::MAX {
            out.rule = Rule::Stuck;
            return None;
        }
        let mut one = vec![0.0; n];
        one[best.1] = 1.0;
        let lim = limits(&self.model, &one, &self.velocities, p);
        out.weights[best.1] = self.step_and_duty(lim, best.2, dist);
        out.speed_um_s = best.2;
        out.rule = Rule::BestAngle;
        lim
    }

    fn greedy_rule(&mut self, seen: &[f64], target: &[f64], dist: f64, out: &mut Decision) -> Option<Limits> {
        // Every mode's prediction over one common step: the rule for all of them at once.
        let lim = self.all_modes_limits(seen);
        let step = step_of(self.timing, lim);
        let mut best = (dist, usize::MAX);
        let mut x = seen.to_vec();
        for j in 0..out.weights.len() {
            x.copy_from_slice(seen);
            self.model.flow(j, &mut x, step);
            let e = distance(&x, target);
            if e < best.0 {
                best = (e, j);
            }
        }
        if best.1 == usize::MAX {
            out.rule = Rule::Stuck;
            return None;
        }
        out.weights[best.1] = 1.0;
        out.speed_um_s = (dist - best.0) / step;
        out.rule = Rule::Greedy;
        lim
    }
}

/// The duty-cycle accumulator of a one-frequency-at-a-time source: each sub-step every mode
/// (and silence) gains its weight, the largest credit plays and pays 1. Over many sub-steps
/// each mode plays its weight's share of the time, with no drift.
#[derive(Clone, Debug, Default)]
pub struct Multiplexer {
    /// Credit of each mode, then of silence.
    credit: Vec<f64>,
}

impl Multiplexer {
    /// An accumulator with no mode played yet.
    pub fn new() -> Multiplexer {
        Multiplexer::default()
    }

    /// The mode index to play for the next sub-step under `weights`, or `None` for silence.
    pub fn next(&mut self, weights: &[f64]) -> Option<usize> {
        let n = weights.len();
        self.credit.resize(n + 1, 0.0);
        let silence = (1.0 - weights.iter().sum::<f64>()).max(0.0);
        for (credit, w) in self.credit.iter_mut().zip(weights.iter().chain([&silence])) {
            *credit += w;
        }
        // The largest credit; ties go to the lowest mode (silence last).
        let mut best = 0;
        for j in 1..=n {
            if self.credit[j] > self.credit[best] {
                best = j;
            }
        }
        self.credit[best] -= 1.0;
        (best < n).then_some(best)
    }

    /// Plays `count` sub-steps of `weights`, calling `play` with each one's mode index (or
    /// `None` for silence): the same choices as `count` calls of [`Multiplexer::next`], found
    /// among the modes that can win. Credits sum to zero, so after a sub-step's gains the
    /// largest is above zero and a mode of weight 0 whose credit is at most 0 never plays;
    /// the others are listed once per step, in mode order (ties still go to the lowest).
    pub fn play(&mut self, weights: &[f64], count: usize, mut play: impl FnMut(Option<usize>)) {
        let n = weights.len();
        self.credit.resize(n + 1, 0.0);
        let silence = (1.0 - weights.iter().sum::<f64>()).max(0.0);
        let mut live: Vec<(usize, f64)> = (0..n)
            .filter(|&j| weights[j] > 0.0 || self.credit[j] > 0.0)
            .map(|j| (j, weights[j]))
            .collect();
        live.push((n, silence));
        for _ in 0..count {
            let mut best = 0;
            for (k, &(j, w)) in live.iter().enumerate() {
                self.credit[j] += w;
                if self.credit[j] > self.credit[live[best].0] {
                    best = k;
                }
            }
            let j = live[best].0;
            self.credit[j] -= 1.0;
            play((j < n).then_some(j));
        }
    }

    /// Forgets what was played: the next mix starts from an empty accumulator.
    pub fn reset(&mut self) {
        self.credit.clear();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_multiplexer_plays_each_weight_its_share() {
        let mut m = Multiplexer::new();
        let w = [0.5, 0.3];
        let mut counts = [0usize; 3];
        for _ in 0..1000 {
            match m.next(&w) {
                Some(j) => counts[j] += 1,
                None => counts[2] += 1,
            }
        }
        assert_eq!(counts, [500, 300, 200]);
    }

    #[test]
    fn playing_a_step_chooses_what_the_sub_steps_one_by_one_choose() {
        // Mixes that change between steps, with modes dropped that still hold credit.
        let mixes: [&[f64]; 4] = [
            &[0.5, 0.3, 0.0, 0.1],
            &[0.0, 0.2, 0.7, 0.0],
            &[0.25; 4],
            &[0.0, 0.0, 0.0, 0.9],
        ];
        let (mut one, mut all) = (Multiplexer::new(), Multiplexer::new());
        let (mut a, mut b) = (Vec::new(), Vec::new());
        for round in 0..30 {
            let w = mixes[round % 4];
            let count = 3 + round % 7;
            for _ in 0..count {
                a.push(one.next(w));
            }
            all.play(w, count, |j| b.push(j));
        }
        assert_eq!(a, b);
        assert!(a.contains(&None) && a.contains(&Some(2)));
        // Control: another mix gives another sequence.
        let mut other = Multiplexer::new();
        let mut c = Vec::new();
        for round in 0..30 {
            other.play(mixes[(round + 1) % 4], 3 + round % 7, |j| c.push(j));
        }
        assert_ne!(a, c);
    }
}
