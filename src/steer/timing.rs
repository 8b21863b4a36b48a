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
//! The rule, for the modes a decision plays (weight above 0), with `v_i` particle `i`'s
//! velocity under the full-duty mix:
//! - a sub-step at most [`SUBSTEP_OF_RELAXATION`] of the fastest played mode's `tau_u`;
//! - a step whose largest displacement `max_i |v_i| step` is at most [`MOVE_OF_SCALE`] of the
//!   smallest played `l_u`, and no longer than [`LONGEST_STEP_S`] (a camera frame);
//! - at least as many sub-steps per step as modes in the mix, so that each can play.
//!
//! With automatic sub-steps the multiplexed mix is played by [`pieces`]: each mode its exact
//! share of the step, cut at its own relaxation time, so that a slow mode in a mix with a
//! fast one is not cut as finely (a step then costs O(p) per piece, and the pieces follow
//! the weights of the fast modes, not the fastest mode's rate alone). A given sub-step keeps
//! the duty-cycle accumulator (`policy::Multiplexer`), as hardware that switches on a fixed
//! clock plays it.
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
/// With automatic sub-steps no piece is longer than the step over this: a mix is played
/// interleaved, not as one mode after another (which would follow the modes' brackets, not
/// their average: at p = 2, N = 5 one piece per mode drove (100, 300) um into the degenerate
/// line x1 = x2).
pub const PIECES_PER_STEP: f64 = 10.0;
/// The longest automatic step, s (the old fixed default: a 5 Hz tracking frame).
pub const LONGEST_STEP_S: f64 = 0.2;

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

/// The rule's limits for the mix `weights` (full duty) of `model`'s modes, whose velocity at
/// the state is `velocity_um_s` per particle. `None` where nothing is played.
pub fn limits(model: &Model, weights: &[f64], velocity_um_s: &[f64]) -> Option<Limits> {
    let mut played = 0usize;
    let (mut rate, mut scale) = (0.0f64, f64::INFINITY);
    for (j, &w) in weights.iter().enumerate() {
        if w > 0.0 {
            played += 1;
            rate = rate.max(model.mode_rate(j));
            scale = scale.min(model.mode_scale_um(j));
        }
    }
    if played == 0 {
        return None;
    }
    let fastest = velocity_um_s.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let step = if fastest > 0.0 {
        (MOVE_OF_SCALE * scale / fastest).min(LONGEST_STEP_S)
    } else {
        LONGEST_STEP_S
    };
    let substep = if rate > 0.0 { SUBSTEP_OF_RELAXATION / rate } else { step };
    Some(Limits {
        step_s: step,
        substep_s: substep,
        substeps: played,
    })
}

/// The step to play, s: the given one, else the rule's longest (or [`LONGEST_STEP_S`] where
/// nothing is played).
pub fn step_of(timing: Timing, limits: Option<Limits>) -> f64 {
    timing
        .step_s
        .unwrap_or_else(|| limits.map_or(LONGEST_STEP_S, |l| l.step_s))
}

/// The sub-step for a step of `step_s`, s: the given one (the step cut into the nearest whole
/// number of them), else the step cut into enough sub-steps for the rule (at least one per
/// played mode).
pub fn substep_of(timing: Timing, limits: Option<Limits>, step_s: f64) -> f64 {
    let count = match (timing.substep_s, limits) {
        (Some(sub), _) => (step_s / sub).round().max(1.0),
        (None, Some(l)) => (step_s / l.substep_s).ceil().max(l.substeps as f64).max(1.0),
        (None, None) => 1.0,
    };
    step_s / count
}

/// How a step of `step_s` plays the mix `weights` with automatic sub-steps: each played mode
/// `j` its share `w_j step` in pieces of at most [`SUBSTEP_OF_RELAXATION`] of its own
/// relaxation time (a slow mode is not cut as finely as the fastest one) and at most the
/// step over [`PIECES_PER_STEP`], the pieces of all
/// modes interleaved evenly (in the order of their midpoints), the silence `1 - sum w` at
/// the end. Returns (mode index, seconds) in playing order, `None` for silence. Every mode
/// plays exactly its share of the step (no rounding to a common sub-step), and the pieces
/// number `sum_j ceil(w_j step max(r_j / 0.1, 10 / step))`, so the cost of a step follows the mix, not the
/// fastest mode of the set.
pub fn pieces(model: &Model, weights: &[f64], step_s: f64) -> Vec<(Option<usize>, f64)> {
    let mut keyed: Vec<(f64, usize, f64)> = Vec::new();
    let mut played = 0.0;
    for (j, &w) in weights.iter().enumerate() {
        if !(w > 0.0) {
            continue;
        }
        played += w;
        let share = w * step_s;
        let longest = piece_limit(model, j, step_s);
        let count = if longest > 0.0 && longest.is_finite() {
            (share / longest).ceil().clamp(1.0, 1e7) as usize
        } else {
            1
        };
        let piece = share / count as f64;
        keyed.extend((0..count).map(|c| ((c as f64 + 0.5) / count as f64, j, piece)));
    }
    keyed.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    let mut out: Vec<(Option<usize>, f64)> = keyed.into_iter().map(|(_, j, d)| (Some(j), d)).collect();
    let silence = (1.0 - played).max(0.0) * step_s;
    if silence > 0.0 {
        out.push((None, silence));
    }
    out
}

/// The longest piece of mode `j` in a step of `step_s`: a tenth of its relaxation time, and
/// at most the step over [`PIECES_PER_STEP`].
fn piece_limit(model: &Model, j: usize, step_s: f64) -> f64 {
    (SUBSTEP_OF_RELAXATION / model.mode_rate(j)).min(step_s / PIECES_PER_STEP)
}

/// The shortest piece of [`pieces`] for the mix (what a reply reports as the sub-step), or
/// the step where nothing is played.
pub fn shortest_piece(model: &Model, weights: &[f64], step_s: f64) -> f64 {
    weights
        .iter()
        .enumerate()
        .filter(|(_, w)| **w > 0.0)
        .map(|(j, &w)| {
            let share = w * step_s;
            let longest = piece_limit(model, j, step_s);
            if longest > 0.0 && longest.is_finite() {
                share / (share / longest).ceil().max(1.0)
            } else {
                share
            }
        })
        .fold(step_s, f64::min)
}

/// Whether a step and sub-step keep within the rule's limits (a relative slack of 1e-9 for
/// rounding; always where nothing is played). A sub-step of 0 checks the step alone (the
/// automatic pieces keep within their modes' limits by construction).
pub fn within(limits: Option<Limits>, step_s: f64, substep_s: f64) -> bool {
    limits.is_none_or(|l| {
        let slack = 1.0 + 1e-9;
        step_s <= l.step_s * slack
            && (substep_s == 0.0
                || (substep_s <= l.substep_s * slack && (step_s / substep_s).round() as usize >= l.substeps))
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
        let v = [10.0, -40.0];
        let l = limits(&model, &w, &v).unwrap();
        assert_eq!(l.substeps, 2);
        assert!((l.substep_s - 0.1 / model.mode_rate(599)).abs() <= 1e-15);
        assert!((l.step_s - 0.1 * (800.0 / 1200.0) / 40.0).abs() <= 1e-15);
        // Mode 2 alone allows a step 300 times as long (capped at the frame).
        let mut low = vec![0.0; 600];
        low[1] = 1.0;
        let l2 = limits(&model, &low, &v).unwrap();
        assert!(l2.step_s > 100.0 * l.step_s || l2.step_s == LONGEST_STEP_S);
        // A given sub-step is kept; an auto one cuts the step into at least one per mode.
        let step = step_of(Timing::AUTO, Some(l));
        assert!(within(Some(l), step, substep_of(Timing::AUTO, Some(l), step)));
        let coarse = Timing::fixed(0.2, 0.02);
        assert!(!within(
            Some(l),
            step_of(coarse, Some(l)),
            substep_of(coarse, Some(l), 0.2)
        ));
        assert_eq!(limits(&model, &vec![0.0; 600], &v), None);
    }

    #[test]
    fn pieces_play_each_mode_its_exact_share_cut_at_its_own_relaxation_time() {
        let physics = Physics::with_defaults(2, 600).unwrap();
        let model = Model::ideal(&physics, &ModeSet::first(600).unwrap());
        let mut w = vec![0.0; 600];
        w[1] = 0.6;
        w[599] = 0.3;
        let step = 1e-3;
        let p = pieces(&model, &w, step);
        let total = |j: Option<usize>| p.iter().filter(|q| q.0 == j).map(|q| q.1).sum::<f64>();
        assert!((total(Some(1)) - 0.6 * step).abs() < 1e-15);
        assert!((total(Some(599)) - 0.3 * step).abs() < 1e-15);
        assert!((total(None) - 0.1 * step).abs() < 1e-15);
        // Mode 600 is cut at a tenth of its relaxation time, mode 2 (90000 times slower) not.
        let fast = p.iter().filter(|q| q.0 == Some(599)).count();
        let slow = p.iter().filter(|q| q.0 == Some(1)).count();
        let expected = (0.3 * step / piece_limit(&model, 599, step)).ceil() as usize;
        assert_eq!(fast, expected);
        assert!(fast > 1);
        // Mode 2 is cut at a tenth of the step only (0.6 of it: 6 pieces).
        assert_eq!(slow, 6);
        assert!(
            p.iter()
                .all(|q| q.0 != Some(599) || q.1 <= SUBSTEP_OF_RELAXATION / model.mode_rate(599))
        );
        assert!((shortest_piece(&model, &w, step) - 0.3 * step / fast as f64).abs() < 1e-18);
    }
}
