//! The reports of `gridmap plan` (`Plan` and its parts, `Unreachable`), built by
//! [`crate::analysis::plan`] and re-exported there.

use crate::physics::dynamics::Segment;
use serde::Serialize;

/// The refusal of a target that no chain of edges reaches, with the components of both ends
/// and the region that no edge leaves.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Unreachable {
    /// The start's label.
    pub from: String,
    /// The target's label.
    pub to: String,
    /// The SCCs (ids as in `gridmap graph --json`) the start is in or first settles into.
    pub from_sccs: Vec<usize>,
    /// The number of vertices of each of `from_sccs`.
    pub from_scc_sizes: Vec<usize>,
    /// The vertices a start that is not one first settles into (none for a vertex).
    pub first_settles: Vec<String>,
    /// The SCC of the target.
    pub to_scc: usize,
    /// Its number of vertices.
    pub to_scc_size: usize,
    /// Vertices reachable from the start.
    pub reachable: usize,
    /// A region holding the start (or every vertex it first settles into) but not the
    /// target that no edge leaves, if one of the candidates is (the lines and half-planes of
    /// x_i = 1/2, then diagonals and orders).
    pub invariant: Option<String>,
    /// Why no chain of edges joins them, in a sentence.
    pub why: String,
}

impl std::fmt::Display for Unreachable {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let sccs: Vec<String> = self
            .from_sccs
            .iter()
            .zip(&self.from_scc_sizes)
            .map(|(&c, &s)| scc(c, s))
            .collect();
        write!(
            f,
            "no plan from {} to {}: the start {} and the target in {}, and no chain of edges joins them: {}",
            self.from,
            self.to,
            if self.first_settles.is_empty() {
                format!("is in {}", sccs.join(", "))
            } else {
                format!(
                    "first settles into {}, in {},",
                    self.first_settles.join(", "),
                    sccs.join(", ")
                )
            },
            scc(self.to_scc, self.to_scc_size),
            self.why
        )
    }
}

/// `SCC 3 (20 vertices)`.
pub fn scc(id: usize, size: usize) -> String {
    format!("SCC {id} ({size} vert{})", if size == 1 { "ex" } else { "ices" })
}

/// One move through the graph.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(tag = "via", rename_all = "lowercase")]
pub enum Move {
    /// Hold `mode` until settled.
    Settle {
        /// The mode held.
        mode: u32,
    },
    /// Hold `mode` for `at_s`, then `switch_to` until settled.
    Switch {
        /// The mode held first.
        mode: u32,
        /// The mode switched to.
        switch_to: u32,
        /// The time of the switch, s.
        at_s: f64,
    },
}

/// A plan and its check.
#[derive(Clone, Debug, Serialize)]
pub struct Plan {
    /// The mode count N of the graph `G_N`.
    pub modes: u32,
    /// The particle count p.
    pub particles: usize,
    /// Whether the graph has switching edges.
    pub switching: bool,
    /// The per-hop tolerance (scaled).
    pub tolerance: f64,
    /// Height H, um.
    pub height_um: f64,
    /// The start.
    pub from: PointReport,
    /// The target.
    pub to: PointReport,
    /// The components of the start and of the target.
    pub components: Components,
    /// The graph edges used, in order (the first from the start when it is not a vertex).
    pub hops: Vec<HopReport>,
    /// The schedule: one step per mode played.
    pub schedule: Vec<StepReport>,
    /// The schedule's length, s.
    pub total_time_s: f64,
    /// The schedule as `mode:duration` pairs, comma-separated (`7:14.19s,5:6.56s`), the syntax
    /// schedules are parsed in (`physics::dynamics`), to replay from `from.exact`.
    pub trajectory_schedule: String,
    /// A command that replays it, for a front end that has one to fill in (the command line
    /// writes its `gridmap trajectory` call); empty as the library returns it.
    pub replay: String,
    /// The check of the schedule by closed-form simulation.
    pub verified: Verification,
    /// How long the planning took.
    pub timing: Timing,
    /// The simulated steps, for figures.
    #[serde(skip)]
    pub segments: Vec<Segment>,
}

/// A start or target of a plan.
#[derive(Clone, Debug, Serialize)]
pub struct PointReport {
    /// `E6(3,2)`, or the coordinates when not an equilibrium.
    pub label: String,
    /// The scaled coordinates `x_i = X_i / H`.
    pub x: Vec<f64>,
    /// The same, exact (fractions as text).
    pub exact: Vec<String>,
    /// The positions `X_i`, um.
    pub x_um: Vec<f64>,
    /// Its vertex id, if it is one.
    pub vertex: Option<usize>,
}

/// The strongly connected components of a plan's ends in `G_N`.
#[derive(Clone, Debug, Default, Serialize)]
pub struct Components {
    /// SCC ids (as in `gridmap graph --json`) of the start (or of where it first settles)
    /// and of the target.
    pub from_scc: usize,
    /// The number of vertices of `from_scc`.
    pub from_scc_size: usize,
    /// The SCC of the target.
    pub to_scc: usize,
    /// The number of vertices of `to_scc`.
    pub to_scc_size: usize,
    /// Both in one SCC: the target can be left and come back to.
    pub same: bool,
    /// The graph's number of SCCs.
    pub scc_count: usize,
}

/// One edge of a plan.
#[derive(Clone, Debug, Serialize)]
pub struct HopReport {
    /// The label of the vertex (or the start) it leaves.
    pub from: String,
    /// The label of the vertex it reaches.
    pub to: String,
    /// The vertex reached, in um.
    pub to_um: Vec<f64>,
    /// How: a settle, or a switch.
    #[serde(flatten)]
    pub how: Move,
    /// Its time, s.
    pub time_s: f64,
}

/// One step of a plan's schedule: a mode played for a time.
#[derive(Clone, Debug, Serialize)]
pub struct StepReport {
    /// The mode played.
    pub mode: u32,
    /// For how long, s.
    pub duration_s: f64,
    /// When it starts, s from the start of the schedule.
    pub t_start_s: f64,
    /// When it ends, s.
    pub t_end_s: f64,
    /// Where it starts: an equilibrium label, or the region of attraction switched in.
    pub from: String,
    /// Where it ends: an equilibrium label, or the region of attraction switched in.
    pub to: String,
}

/// The check of a plan: its schedule simulated in closed form from the start.
#[derive(Clone, Debug, Serialize)]
pub struct Verification {
    /// The end state of the closed-form simulation of the schedule from the start.
    pub end: Vec<f64>,
    /// The same, um.
    pub end_um: Vec<f64>,
    /// Euclidean distance to the target, scaled and in um.
    pub error: f64,
    /// The same, um.
    pub error_um: f64,
    /// The largest coordinate difference to the target.
    pub max_coordinate_error: f64,
    /// Every coordinate within `END_SLACK` times the tolerance of the target.
    pub reached: bool,
    /// Distance to each hop's vertex at the end of the hop.
    pub hop_errors: Vec<f64>,
    /// Every switch happened inside the region of attraction it aimed for.
    pub switches_inside: bool,
}

/// How long the parts of planning took.
#[derive(Clone, Debug, Default, Serialize)]
pub struct Timing {
    /// Building the graph and its SCCs, ms (filled in by the caller that built it).
    pub graph_ms: f64,
    /// Timing the edges the search reached and the Dijkstra search, ms.
    pub search_ms: f64,
    /// Graph edges timed so far (each once, when a search first reaches it).
    pub edges_timed: usize,
    /// Simulating the schedule and checking it, ms.
    pub verify_ms: f64,
}
