//! Trajectories under schedules of modes (`gridmap trajectory`): the closed-form runs of
//! `dynamics` from exact start states, their time samples for tables and figures, and the
//! report a program reads.

use crate::physics::dynamics::{Coefficients, Coord, Segment, Step, simulate};
use crate::physics::equilibria::{Equilibrium, Fraction, to_f64};
use crate::physics::model::{ModeSet, Physics};
use serde::Serialize;

/// One start state and what its schedule did.
#[derive(Clone, Debug)]
pub struct Run {
    /// The start state, exact.
    pub from: Vec<Fraction>,
    /// One closed-form segment per step of the schedule.
    pub segments: Vec<Segment>,
}

impl Run {
    /// The final state, exact where every coordinate settled on an equilibrium.
    pub fn end(&self) -> Vec<Coord> {
        self.segments.last().map(|s| s.end.clone()).unwrap_or_default()
    }

    /// The final state as an equilibrium in exact fractions, when it is one.
    pub fn end_exact(&self) -> Option<Equilibrium> {
        let end = self.end();
        let exact: Option<Vec<Fraction>> = end.iter().map(|c| c.exact).collect();
        exact.filter(|e| !e.is_empty()).map(Equilibrium)
    }
}

/// Several runs under the same physics.
#[derive(Clone, Debug)]
pub struct Trajectories {
    /// One run per start.
    pub runs: Vec<Run>,
    /// `A_{i,u}` for the modes `1..=max(max_mode, through)`.
    pub coefficients: Coefficients,
    /// The largest mode any schedule plays.
    pub max_mode: u32,
    /// Height H, um.
    pub height_um: f64,
}

impl Trajectories {
    /// Runs `schedules[i]` from `starts[i]` (one schedule may serve every start), listing the
    /// regions of attraction of modes `1..=through` each step passes. `physics` holds one
    /// energy per mode `1..=max(largest mode played, through)`.
    ///
    /// ```
    /// use gridmap::physics::dynamics::{Hold, Step};
    /// use gridmap::physics::equilibria::frac;
    /// use gridmap::physics::model::Physics;
    /// use gridmap::analysis::trajectory::Trajectories;
    /// // One energy per mode up to the largest played or listed (`through` = 3).
    /// let physics = Physics::with_defaults(2, 3).unwrap();
    /// let settle = vec![Step { mode: 1, hold: Hold::UntilSettled }];
    /// let t = Trajectories::simulate(&[vec![frac(1, 6), frac(1, 6)]], &[settle], &physics, 3);
    /// assert_eq!(t.runs[0].end_exact().unwrap().label(), "E1(1,1)");
    /// ```
    pub fn simulate(
        starts: &[Vec<Fraction>],
        schedules: &[Vec<Step>],
        physics: &Physics,
        through: u32,
    ) -> Trajectories {
        let max_mode = schedules
            .iter()
            .flat_map(|s| s.iter().map(|st| st.mode))
            .max()
            .unwrap_or(1);
        let top = max_mode.max(through).max(1);
        // `top` is in 1..=MAX_MODE: the modes and `through` were checked when parsed.
        let coefficients = ModeSet::first(top)
            .map(|m| Coefficients::new(physics, &m))
            .unwrap_or_else(|_| Coefficients::uniform(&vec![0.0; physics.particles.len()], 1));
        let runs = starts
            .iter()
            .enumerate()
            .map(|(i, x)| {
                let schedule = &schedules[if schedules.len() == 1 { 0 } else { i }];
                let start: Vec<Coord> = x.iter().map(|&f| Coord::exact(f)).collect();
                Run {
                    from: x.clone(),
                    segments: simulate(&start, schedule, &coefficients, through),
                }
            })
            .collect();
        Trajectories {
            runs,
            coefficients,
            max_mode,
            height_um: physics.height.micrometers(),
        }
    }

    /// The particle count p.
    pub fn particles(&self) -> usize {
        self.coefficients.particles()
    }

    /// What a program reads (`gridmap trajectory --json`).
    pub fn report(&self) -> TrajectoryReport {
        TrajectoryReport {
            particles: self.particles(),
            height_um: self.height_um,
            coefficients_per_s: (1..=self.max_mode)
                .map(|u| self.coefficients.of_mode(u).to_vec())
                .collect(),
            trajectories: self.runs.iter().map(RunReport::of).collect(),
        }
    }
}

/// `samples` evenly spaced times over a step, ends included, with the state at each; a step
/// held for no time is one sample.
pub fn sample(segment: &Segment, samples: usize) -> Vec<(f64, Vec<f64>)> {
    if segment.t1 <= segment.t0 {
        return vec![(segment.t0, segment.state_at(segment.t0))];
    }
    let m = samples.max(2);
    (0..m)
        .map(|s| {
            let t = segment.t0 + (segment.t1 - segment.t0) * s as f64 / (m - 1) as f64;
            (t, segment.state_at(t))
        })
        .collect()
}

/// `gridmap trajectory --json`: every run and the coefficients it ran under.
#[derive(Clone, Debug, Serialize)]
pub struct TrajectoryReport {
    /// The particle count p.
    pub particles: usize,
    /// Height H, um.
    pub height_um: f64,
    /// `A_{i,u}` for `u = 1..=` the largest mode played.
    pub coefficients_per_s: Vec<Vec<f64>>,
    /// One report per run.
    pub trajectories: Vec<RunReport>,
}

/// A state: scaled coordinates, and each as an exact fraction where it is one.
#[derive(Clone, Debug, Serialize)]
pub struct StateReport {
    /// Scaled coordinates `x_i = X_i / H`.
    pub x: Vec<f64>,
    /// Each as a fraction (text) where it is exact.
    pub exact: Vec<Option<String>>,
}

impl StateReport {
    fn of(c: &[Coord]) -> StateReport {
        StateReport {
            x: c.iter().map(|c| c.value).collect(),
            exact: c.iter().map(|c| c.exact.map(|f| f.to_string())).collect(),
        }
    }
}

/// One run: its start, its steps and where it ends.
#[derive(Clone, Debug, Serialize)]
pub struct RunReport {
    /// The start, scaled.
    pub from: Vec<f64>,
    /// The start, exact (fractions as text).
    pub from_exact: Vec<String>,
    /// One per step of the schedule.
    pub segments: Vec<SegmentReport>,
    /// The state at the end of the schedule.
    #[serde(rename = "final")]
    pub final_state: StateReport,
    /// The schedule's end time, s.
    pub t_final_s: f64,
}

impl RunReport {
    fn of(run: &Run) -> RunReport {
        RunReport {
            from: run.from.iter().map(|f| to_f64(*f)).collect(),
            from_exact: run.from.iter().map(|f| f.to_string()).collect(),
            segments: run.segments.iter().map(SegmentReport::of).collect(),
            final_state: StateReport::of(&run.end()),
            t_final_s: run.segments.last().map_or(0.0, |s| s.t1),
        }
    }
}

/// One step of a run: a mode held from `t0_s` to `t1_s` (eq. (4) in closed form).
#[derive(Clone, Debug, Serialize)]
pub struct SegmentReport {
    /// The mode held.
    pub mode: u32,
    /// Its start time, s.
    pub t0_s: f64,
    /// Its end time, s.
    pub t1_s: f64,
    /// The state at its start, scaled.
    pub start: Vec<f64>,
    /// The state at its end.
    pub end: StateReport,
    /// The regions of attraction it passes through.
    pub passages: Vec<PassageReport>,
}

impl SegmentReport {
    fn of(seg: &Segment) -> SegmentReport {
        SegmentReport {
            mode: seg.mode,
            t0_s: seg.t0,
            t1_s: seg.t1,
            start: seg.motions.iter().map(|m| m.start.value).collect(),
            end: StateReport::of(&seg.end),
            passages: seg
                .passages
                .iter()
                .map(|p| PassageReport {
                    region: p.region.label(),
                    equilibrium: p.region.equilibrium().label(),
                    enter_s: seg.t0 + p.enter,
                    exit_s: p.exit.is_finite().then_some(seg.t0 + p.exit),
                })
                .collect(),
        }
    }
}

/// A region of attraction entered during a step: switching to its mode there reaches its
/// equilibrium. Times are absolute; no exit time while the step still holds it at its end.
#[derive(Clone, Debug, Serialize)]
pub struct PassageReport {
    /// The region's label.
    pub region: String,
    /// The label of its equilibrium.
    pub equilibrium: String,
    /// When the state enters it, s.
    pub enter_s: f64,
    /// When it leaves, s (`None`: still inside at the end of the step).
    pub exit_s: Option<f64>,
}
