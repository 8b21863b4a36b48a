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
use super::lp::{Workspace as LpWorkspace, fastest_toward};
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
        Lp = "lp": "The fastest mix of modes exactly toward the target (a linear program).",
        Greedy = "greedy": "The single mode whose exact one-step prediction lands nearest the target.",
    }
}

/// Which rule produced a decision.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Rule {
    /// The LP's mix, exactly toward the target.
    Exact,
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
    pub class: Class,
    /// Whether the seen state is locally controllable (`class` is `interior`).
    pub controllable: bool,
    /// The control authority, um/s: the speed available in every direction (the distance
    /// from 0 to the hull's boundary, `authority::authority`; 0 unless `interior`), for two
    /// particles; `None` for more (it needs the hull's facets). Unlike `margin`, which is on
    /// unit vectors, it is in physical units: the one to threshold on.
    pub authority_um_s: Option<f64>,
    /// Which rule chose what to play (the LP, its fallback, silence).
    pub rule: Rule,
}

/// A controller: the model it believes, the policy, the step, and its buffers.
#[derive(Clone, Debug)]
pub struct Controller {
    /// What the controller believes: the physics and the modes.
    pub model: Model,
    /// How it picks what to play.
    pub policy: Policy,
    /// The control step, s: one decision per step.
    pub step_s: f64,
    velocities: Vec<f64>,
    lp: LpWorkspace,
    nd: NdWorkspace,
}

/// Euclidean distance.
pub fn distance(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum::<f64>().sqrt()
}

impl Controller {
    /// A controller for `model` deciding once per `step_s` by `policy`, its accumulator empty.
    pub fn new(model: Model, policy: Policy, step_s: f64) -> Controller {
        Controller {
            model,
            policy,
            step_s,
            velocities: Vec::new(),
            lp: LpWorkspace::new(),
            nd: NdWorkspace::new(),
        }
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
        let verdict = classify(&self.velocities, p, n, MarginMode::Verdict, false, &mut self.nd);
        let (class, authority_um_s) = if p == 2 {
            let vectors: Vec<DVec2> = self
                .velocities
                .chunks_exact(2)
                .map(|v| DVec2::new(v[0], v[1]))
                .collect();
            (classify_vectors(vectors.iter().copied()), Some(authority(&vectors)))
        } else {
            (verdict.class, None)
        };
        let mut decision = Decision {
            weights: vec![0.0; n],
            speed_um_s: 0.0,
            margin: verdict.margin,
            margin_is_bound: verdict.margin_is_bound,
            class,
            controllable: class == Class::Interior,
            authority_um_s,
            rule: Rule::Arrived,
        };
        let dist = distance(seen_um, target_um);
        if dist == 0.0 {
            return decision;
        }
        match policy.unwrap_or(self.policy) {
            Policy::Lp => self.lp_rule(seen_um, target_um, dist, &mut decision),
            Policy::Greedy => self.greedy_rule(seen_um, target_um, dist, &mut decision),
        }
        decision
    }

    fn lp_rule(&mut self, seen: &[f64], target: &[f64], dist: f64, out: &mut Decision) {
        let p = seen.len();
        let n = out.weights.len();
        let d: Vec<f64> = seen.iter().zip(target).map(|(x, t)| (t - x) / dist).collect();
        if let Some(mix) = fastest_toward(&self.velocities, p, n, &d, &mut self.lp) {
            // One full step at speed s covers s * step; nearer than that, play a fraction.
            let duty = (dist / (mix.speed_um_s * self.step_s)).min(1.0);
            out.weights = mix.weights.iter().map(|w| w * duty).collect();
            out.speed_um_s = mix.speed_um_s;
            out.rule = Rule::Exact;
            return;
        }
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
            return;
        }
        out.weights[best.1] = (dist / (best.2 * self.step_s)).min(1.0);
        out.speed_um_s = best.2;
        out.rule = Rule::BestAngle;
    }

    fn greedy_rule(&mut self, seen: &[f64], target: &[f64], dist: f64, out: &mut Decision) {
        let mut best = (dist, usize::MAX);
        let mut x = seen.to_vec();
        for j in 0..out.weights.len() {
            x.copy_from_slice(seen);
            self.model.flow(j, &mut x, self.step_s);
            let e = distance(&x, target);
            if e < best.0 {
                best = (e, j);
            }
        }
        if best.1 == usize::MAX {
            out.rule = Rule::Stuck;
            return;
        }
        out.weights[best.1] = 1.0;
        out.speed_um_s = (dist - best.0) / self.step_s;
        out.rule = Rule::Greedy;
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
}
