//! Time steps from the physics (issue 27, item 1): how long a decision plays, and how long
//! each multiplexed sub-step, derived from the modes the decision plays.
//!
//! A mode `u` has two scales. In time, its relaxation time `tau_u = 1 / r_u`, with `r_u` its
//! largest rate |dv/dX| (`Model::mode_rate`; ideal `2 pi max_i |A_i,u| u^2`): a particle under
//! it alone closes most of the distance to its node in a few `tau_u`. In space, the distance
//! between its nodes `l_u = H / (2 u)` (`Model::mode_scale_um`): the velocity field turns over
//! within it. At p = 60 and N = 600 mode 600 relaxes in 0.02-0.09 ms and `l_600` is 0.67 um,
//! so the old fixed 0.2 s step with 20 ms sub-steps snapped every particle onto the played
//! mode's nodes.
//!
//! The rule, for the modes a decision plays (weight above 0), with `f_iu` mode `u`'s velocity
//! of particle `i` at the state:
//! - a step whose net displacement `max_i |sum_u w_u f_iu| step` is at most [`MOVE_OF_SCALE`]
//!   of the smallest played `l_u` (the mix's velocities hold over the step), and no longer
//!   than [`LONGEST_STEP_S`] (a camera frame);
//! - a sub-step at most [`SUBSTEP_OF_RELAXATION`] of the fastest played mode's `tau_u`, and
//!   short enough that `sqrt(sum_u f_iu^2) substep`, one sub-step of every played mode added
//!   as independent errors, is at most [`MOVE_OF_SCALE`] of the smallest `l_u` for every
//!   particle: the duty-cycle accumulator keeps each mode within about one sub-step of its
//!   share at every moment, and the modes' velocities have unrelated signs, so this is how
//!   far the multiplexed path strays from the averaged mix's;
//! - at least as many sub-steps per step as modes in the mix, so that each can play.
//!
//! The net velocity of a mix of hundreds of modes is a cancellation, a small fraction of the
//! modes' own speeds, so at p = 60 / N = 600 a step holds many cycles of the mix (about 200
//! sub-steps, of about 60 modes). An earlier rule bounded the step by the gross speed
//! `sum_u w_u |f_iu|` and played each mode about once a step; with the net speed and one
//! cycle a step, the pair of `tests/steer_scale.rs` ran away from its target, since a cycle
//! that long breaks the cancellation. Short sub-steps keep the cycles short, and the
//! decisions are fewer: in 0.05 s of simulated time trial 0 of the p = 60 / N = 600 study
//! went from 1,189 um (Euclidean) to 1,152 um in 124 decisions, against 3,610 decisions
//! (to 1,154 um) under the gross rule. With the sub-step bound as the sum `sum_u |f_iu|` (a
//! worst case, all errors aligned) rather than the root of the sum of squares, 0.5 s took 3.2
//! times as long (more sub-steps) and moved the state less (to 985 against 956 um). An
//! automatic step is cut into at most [`MOST_SUBSTEPS`] sub-steps, a bound on one step's
//! work.
//!
//! Automatic values are the rule's, capped at the old fixed defaults ([`LONGEST_STEP_S`],
//! [`LONGEST_SUBSTEP_S`]): where the rule allows more (a few low modes) the loop plays what
//! the fixed 0.2 s / 20 ms defaults played, and where it allows less (hundreds of modes) the
//! rule cuts both. Measured at p = 2..3, N = 3..12, 1,000 trials each: 11,718 successes
//! against the fixed values' 11,745, every cell within its Wilson interval. The step's
//! sub-steps are played by the duty-cycle accumulator (`policy::Multiplexer`), one mode per
//! sub-step through its closed-form flow (O(p) a sub-step), as hardware that switches on a
//! clock plays them. (A first version played each mode in pieces cut at its own relaxation
//! time, interleaved: it followed the averaged mix so closely that the LP's straight-line
//! mixes drove many p = 2 / N = 5 trials into the degenerate line x1 = x2, where the
//! exact-direction speed vanishes, and held them there until the timeout: S fell from 0.596
//! to 0.405 over 1,000 trials.)
//!
//! The greedy policy compares one-step predictions of every mode, so its auto step is the
//! rule for all the modes it may play (the fastest one's).
//!
//! Given values (`Timing { step_s: Some(..), .. }`) are played as given; a step or sub-step
//! longer than the rule allows is counted (`Decision::within_rule`, `Run::steps_outside_rule`)
//! so that the front ends can warn.

use super::Model;

/// The longest sub-step, as a fraction of the fastest played mode's relaxation time.
pub const SUBSTEP_OF_RELAXATION: f64 = 0.1;
/// The longest displacement of any particle in one step, as a fraction of the smallest played
/// mode's node spacing `H / (2 u)`.
pub const MOVE_OF_SCALE: f64 = 0.1;
/// The longest automatic step, s (the old fixed default: a 5 Hz tracking frame).
pub const LONGEST_STEP_S: f64 = 0.2;
/// The longest automatic sub-step, s (the old fixed default).
pub const LONGEST_SUBSTEP_S: f64 = 0.02;

/// The control step and the multiplexing sub-step: each given (s), or `None` for the rule.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Timing {
    /// The control step, s; `None`: from the rule.
    pub step_s: Option<f64>,
    /// The multiplexing sub-step, s; `None`: from the rule.
    pub substep_s: Option<f64>,
}

impl Timing {
    /// Both from the rule.
    pub const AUTO: Timing = Timing {
        step_s: None,
        substep_s: None,
    };

    /// Both given.
    pub fn fixed(step_s: f64, substep_s: f64) -> Timing {
        Timing {
            step_s: Some(step_s),
            substep_s: Some(substep_s),
        }
    }
}

/// What the rule allows for one mix.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Limits {
    /// The longest step, s.
    pub step_s: f64,
    /// The longest sub-step, s.
    pub substep_s: f64,
    /// The fewest sub-steps in a step (the modes in the mix).
    pub substeps: usize,
}

/// The most sub-steps an automatic step is cut into: where the net motion of a mix is slow
/// against the burst of its modes, the rule's step holds many cycles of the mix, and this
/// bounds the work (and the time without a new decision) of one step. A cap on cost, not a
/// part of the rule: a given step longer than it is not counted as outside the rule.
pub const MOST_SUBSTEPS: usize = 4096;

/// The rule's limits for the mix `weights` (full duty) of `model`'s modes, whose velocities
/// at the state are `velocities` (mode by mode, `p` particles each; `Model::velocities`).
/// `None` where nothing is played.
pub fn limits(model: &Model, weights: &[f64], velocities: &[f64], p: usize) -> Option<Limits> {
    let mut played = 0usize;
    let (mut rate, mut scale) = (0.0f64, f64::INFINITY);
    let (mut net, mut burst) = (vec![0.0; p], vec![0.0; p]);
    for (j, &w) in weights.iter().enumerate() {
        if w > 0.0 {
            played += 1;
            rate = rate.max(model.mode_rate(j));
            scale = scale.min(model.mode_scale_um(j));
            for ((n, b), &f) in net.iter_mut().zip(&mut burst).zip(&velocities[j * p..(j + 1) * p]) {
                *n += w * f;
                *b += f * f;
            }
        }
    }
    burst.iter_mut().for_each(|b| *b = b.sqrt());
    (played > 0).then(|| rule(played, rate, scale, largest(&net), largest(&burst)))
}

/// The rule's limits where any one of the modes may play a whole step (the greedy policy's
/// step and the silence's): the fastest mode's rate, the smallest scale, the largest speed of
/// any mode at the state, and a sub-step per mode.
pub fn any_mode_limits(model: &Model, velocities: &[f64], p: usize) -> Option<Limits> {
    let n = model.modes().len();
    if n == 0 {
        return None;
    }
    let rate = (0..n).fold(0.0f64, |m, j| m.max(model.mode_rate(j)));
    let scale = (0..n).fold(f64::INFINITY, |m, j| m.min(model.mode_scale_um(j)));
    let fastest = largest(&velocities[..n * p]);
    Some(rule(n, rate, scale, fastest, fastest))
}

fn largest(v: &[f64]) -> f64 {
    v.iter().fold(0.0f64, |m, x| m.max(x.abs()))
}

/// The rule from the played modes' count, fastest rate, smallest scale, and the largest net
/// and burst speeds of a particle (um/s).
fn rule(played: usize, rate: f64, scale: f64, net: f64, burst: f64) -> Limits {
    let step = if net > 0.0 {
        (MOVE_OF_SCALE * scale / net).min(LONGEST_STEP_S)
    } else {
        LONGEST_STEP_S
    };
    let by_motion = if burst > 0.0 {
        MOVE_OF_SCALE * scale / burst
    } else {
        f64::INFINITY
    };
    let by_relaxation = if rate > 0.0 {
        SUBSTEP_OF_RELAXATION / rate
    } else {
        f64::INFINITY
    };
    let substep = by_motion.min(by_relaxation);
    Limits {
        step_s: step,
        substep_s: if substep.is_finite() { substep } else { step },
        substeps: played,
    }
}

/// The step to play, s: the given one, else the rule's longest, at most [`MOST_SUBSTEPS`]
/// automatic sub-steps long (or [`LONGEST_STEP_S`] where nothing is played).
pub fn step_of(timing: Timing, limits: Option<Limits>) -> f64 {
    timing.step_s.unwrap_or_else(|| {
        limits.map_or(LONGEST_STEP_S, |l| {
            l.step_s.min(MOST_SUBSTEPS as f64 * l.substep_s.min(LONGEST_SUBSTEP_S))
        })
    })
}

/// The sub-step for a step of `step_s`, s: the given one (the step cut into the nearest whole
/// number of them), else the step cut into enough sub-steps for the rule and for
/// [`LONGEST_SUBSTEP_S`] (at least one per played mode).
pub fn substep_of(timing: Timing, limits: Option<Limits>, step_s: f64) -> f64 {
    let count = match (timing.substep_s, limits) {
        (Some(sub), _) => (step_s / sub).round().max(1.0),
        (None, Some(l)) => (step_s / l.substep_s.min(LONGEST_SUBSTEP_S))
            .ceil()
            .max(l.substeps as f64)
            .max(1.0),
        (None, None) => 1.0,
    };
    step_s / count
}

/// Whether a step and sub-step keep within the rule's limits (a relative slack of 1e-9 for
/// rounding; always where nothing is played).
pub fn within(limits: Option<Limits>, step_s: f64, substep_s: f64) -> bool {
    limits.is_none_or(|l| {
        let slack = 1.0 + 1e-9;
        step_s <= l.step_s * slack
            && substep_s <= l.substep_s * slack
            && (step_s / substep_s).round() as usize >= l.substeps
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::physics::model::{ModeSet, Physics};

    #[test]
    fn the_rule_follows_the_fastest_played_mode() {
        let physics = Physics::with_defaults(2, 600).unwrap();
        let model = Model::ideal(&physics, &ModeSet::first(600).unwrap());
        let mut w = vec![0.0; 600];
        w[1] = 0.5;
        w[599] = 0.5;
        // Velocities mode by mode: modes 2 and 600 push particle 2 opposite ways.
        let mut v = vec![0.0; 1200];
        v[2..4].copy_from_slice(&[10.0, -40.0]);
        v[1198..1200].copy_from_slice(&[10.0, 40.0]);
        let l = limits(&model, &w, &v, 2).unwrap();
        assert_eq!(l.substeps, 2);
        // The step from the net motion (10 um/s: particle 2's shares cancel), the sub-step
        // from the burst of one sub-step of each mode (80 um/s) or the relaxation time.
        let scale = 800.0 / 1200.0;
        assert!((l.step_s - 0.1 * scale / 10.0).abs() <= 1e-15);
        let burst = 0.1 * scale / 80.0;
        assert!((l.substep_s - burst.min(0.1 / model.mode_rate(599))).abs() <= 1e-15);
        // Control: the same speeds without the cancellation give a step 4 times as short.
        v[1199] = -40.0;
        let unbalanced = limits(&model, &w, &v, 2).unwrap();
        assert!((unbalanced.step_s - 0.1 * scale / 40.0).abs() <= 1e-15);
        // Mode 2 alone allows a step 300 times as long (capped at the frame).
        let mut low = vec![0.0; 600];
        low[1] = 1.0;
        let l2 = limits(&model, &low, &v, 2).unwrap();
        assert!(l2.step_s > 100.0 * unbalanced.step_s || l2.step_s == LONGEST_STEP_S);
        // A given sub-step is kept; an auto one cuts the step into at least one per mode.
        let step = step_of(Timing::AUTO, Some(l));
        assert!(within(Some(l), step, substep_of(Timing::AUTO, Some(l), step)));
        let coarse = Timing::fixed(0.2, 0.02);
        assert!(!within(
            Some(l),
            step_of(coarse, Some(l)),
            substep_of(coarse, Some(l), 0.2)
        ));
        assert_eq!(limits(&model, &vec![0.0; 600], &v, 2), None);
    }
}
