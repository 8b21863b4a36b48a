//! Open-loop plans over the controllability graph (`gridmap plan`): the shortest-time
//! schedule of (mode, duration) from a start to a target equilibrium, found by Dijkstra
//! (petgraph's A* with a zero estimate) over `G_N`, then run from the start in closed form
//! to measure how close to the target it ends.
//!
//! Every edge costs time, each hop timed from its exact vertex:
//! - a Step-1 edge `p -> q` costs the time for every coordinate to come within the tolerance
//!   of `q` under the fastest mode `k` with `p` in `R_k(q)` (the graph keeps the first such
//!   mode as its witness; the same point can be an equilibrium of several modes);
//! - a switching edge (`Witness::Switch`: mode `u` from `p` holds the state in `R_k(q)` from
//!   `enter_s` to `exit_s`) costs the switch time plus the settling under `k` from where the
//!   state is then. The switch time is the fastest of `SWITCH_SAMPLES` evenly spaced times
//!   in the window without its first and last `SWITCH_MARGIN` (a window open for ever is cut
//!   at the time mode `u` takes to settle, past which waiting gains nothing);
//! - a start that is not a vertex first settles under one mode (the fastest, or the one
//!   asked for), a hop from an extra source vertex.
//!
//! The simulation does not snap the state to the vertices: each hop starts where the previous
//! one ended, within the tolerance of its vertex, so the end state's distance to the target is
//! a measurement, not a promise.

use crate::analysis::graph::{ControllabilityGraph, Sccs, Witness};
pub use crate::analysis::plan_report::{
    Components, HopReport, Move, Plan, PointReport, StepReport, Timing, Unreachable, Verification, scc,
};
use crate::analysis::region::{Region, report};
use crate::physics::dynamics::{Coefficients, Coord, Hold, Motion, Segment, Step, simulate};
use crate::physics::equilibria::{Equilibrium, Fraction, RegionOfAttraction};
use petgraph::graph::{DiGraph, NodeIndex};
use std::cell::OnceCell;
use std::time::Instant;

/// The default per-hop tolerance (scaled): every coordinate within `1e-10 H` of the hop's
/// equilibrium before the next mode is switched on. It leaves the end of N = 9 plans within
/// about `1e-10` of the target, and the drift of a coordinate started next to an unstable
/// equilibrium of the next mode far below a cell.
pub const DEFAULT_TOLERANCE: f64 = 1e-10;

/// The fraction of a switching window kept clear at each end: the switch happens well inside
/// the region of attraction, not on its border.
pub const SWITCH_MARGIN: f64 = 0.1;

/// How far, in per-hop tolerances, the end may lie from the target: each hop is timed from
/// its exact vertex, so the last one starts up to a tolerance off and may end slightly past it.
pub const END_SLACK: f64 = 2.0;

/// Candidate switch times per window.
pub const SWITCH_SAMPLES: usize = 65;

/// Why there is no plan.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum PlanError {
    /// The target is not a vertex of `G_N`.
    #[error("{label} {point} is not a vertex of G_{modes}: not a stable equilibrium of modes 1..{modes}")]
    NotAVertex {
        /// Its label.
        label: String,
        /// Its coordinates.
        point: String,
        /// The mode count N.
        modes: u32,
    },
    /// The mode asked for the first settle is not one of the graph's.
    #[error("mode {mode} is not in 1..{modes}")]
    NoSuchMode {
        /// The mode asked for.
        mode: u32,
        /// The graph's mode count N.
        modes: u32,
    },
    /// The start lies on a cell border of the mode asked for (an unstable equilibrium).
    #[error(
        "the start {point} lies on a cell border of mode {mode} (an unstable equilibrium of it): mode {mode} does not move it into a region of attraction"
    )]
    OnBorder {
        /// The start.
        point: String,
        /// The mode.
        mode: u32,
    },
    /// No chain of edges joins the start to the target.
    #[error("{0}")]
    Unreachable(Box<Unreachable>),
}

/// A vertex's label (`E6(3,2)`), or the coordinates of a point that is not one.
fn name(graph: &ControllabilityGraph, x: &[Fraction]) -> String {
    let e = Equilibrium(x.to_vec());
    if graph.find(&e).is_some() {
        e.label()
    } else {
        e.to_string()
    }
}

/// An edge of the search: from a vertex (`None`: the start, not a vertex) to a vertex.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Hop {
    from: Option<usize>,
    to: usize,
    how: Move,
    /// Durations of its one or two steps, s.
    durations: [f64; 2],
}

impl Hop {
    fn cost(&self) -> f64 {
        self.durations[0] + self.durations[1]
    }
}

fn motions(state: &[Coord], mode: u32, coefficients: &Coefficients) -> Vec<Motion> {
    state
        .iter()
        .zip(coefficients.of_mode(mode))
        .map(|(&c, &a)| Motion::new(c, mode, a))
        .collect()
}

/// The time (s) for every coordinate to come within `tol` of its equilibrium under `mode`.
pub fn settle_time(state: &[Coord], mode: u32, coefficients: &Coefficients, tol: f64) -> f64 {
    motions(state, mode, coefficients)
        .iter()
        .map(|m| m.settle_time(tol))
        .fold(0.0, f64::max)
}

fn exact(x: &[Fraction]) -> Vec<Coord> {
    x.iter().map(|&f| Coord::exact(f)).collect()
}

/// Whether the floating-point state lies in the open cube `R_k(cells)`.
fn inside(state: &[Coord], region: &RegionOfAttraction) -> bool {
    let k = region.mode as f64;
    state.iter().zip(&region.cells).all(|(c, &i)| {
        let z = c.value * k;
        z > (i - 1) as f64 && z < i as f64
    })
}

/// The fastest settle from `x` to vertex `q` over every mode whose region `R_k(q)` holds `x`.
fn best_settle(
    graph: &ControllabilityGraph,
    coefficients: &Coefficients,
    x: &[Fraction],
    q: usize,
    tol: f64,
) -> Option<(u32, f64)> {
    (1..=graph.spec.modes)
        .filter(|&k| RegionOfAttraction::containing(x, k).is_some_and(|r| graph.find(&r.equilibrium()) == Some(q)))
        .map(|k| (k, settle_time(&exact(x), k, coefficients, tol)))
        .min_by(|a, b| a.1.total_cmp(&b.1))
}

/// The switch time and the two durations of a switching edge (the rule in the module doc),
/// or `None` when no candidate time lies inside `region` (a window of no usable length).
fn best_switch(
    coefficients: &Coefficients,
    x: &[Fraction],
    (u, region): (u32, &RegionOfAttraction),
    (enter, exit): (f64, Option<f64>),
    tol: f64,
) -> Option<[f64; 2]> {
    let start = exact(x);
    let under_u = motions(&start, u, coefficients);
    // A window open for ever ends, for this purpose, when mode u has settled.
    let end = exit.unwrap_or_else(|| under_u.iter().map(|m| m.settle_time(tol)).fold(enter, f64::max));
    let w = end - enter;
    let (lo, hi) = (enter + SWITCH_MARGIN * w, end - SWITCH_MARGIN * w);
    (0..SWITCH_SAMPLES)
        .filter_map(|j| {
            let t = lo + (hi - lo) * j as f64 / (SWITCH_SAMPLES - 1) as f64;
            let at: Vec<Coord> = under_u.iter().map(|m| m.coord_at(t)).collect();
            // On a border (t = 0 from a vertex on one) mode k would hold the state there.
            inside(&at, region).then(|| [t, settle_time(&at, region.mode, coefficients, tol)])
        })
        .min_by(|a, b| (a[0] + a[1]).total_cmp(&(b[0] + b[1])))
}

/// What keeps a candidate region invariant.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Invariance {
    /// `x_i = 1/2`: a node of every mode.
    MiddleLine,
    /// `x_i <= 1/2` or `x_i >= 1/2`: no trajectory crosses the node at H/2.
    MiddleSide,
    /// A relation between two particles that Step-1 edges keep.
    Pair,
}

/// The regions tried, in order, as the reason a target is out of reach: the invariant lines
/// and half-spaces `x_i = 1/2`, `x_i <= 1/2`, `x_i >= 1/2` (every mode has a node at H/2),
/// then, for each pair, the diagonal `x_i = x_j`, the anti-diagonal `x_i + x_j = 1` and the
/// orders `x_i <= x_j`, `x_i >= x_j` (Step-1 edges keep them: every mode sends two particles
/// in one cell, or mirrored cells, to one equilibrium, or mirrored ones, and keeps their order).
fn invariant_candidates(particles: usize) -> Vec<(String, Invariance)> {
    let mut out = Vec::new();
    for i in 1..=particles {
        out.push((format!("x{i} = 1/2"), Invariance::MiddleLine));
        out.push((format!("x{i} <= 1/2"), Invariance::MiddleSide));
        out.push((format!("x{i} >= 1/2"), Invariance::MiddleSide));
    }
    for i in 1..=particles {
        for j in i + 1..=particles {
            for r in [
                format!("x{i} = x{j}"),
                format!("x{i} + x{j} = 1"),
                format!("x{i} <= x{j}"),
                format!("x{i} >= x{j}"),
            ] {
                out.push((r, Invariance::Pair));
            }
        }
    }
    out
}

/// Why the region `definition` is invariant, in words.
fn invariant_why(definition: &str, kind: Invariance, switching: bool, particles: usize) -> String {
    let axis = definition.split(' ').next().unwrap_or(definition);
    let line = if particles == 2 { "line" } else { "hyperplane" };
    match kind {
        Invariance::MiddleSide => format!(
            "every mode has a node at {axis} = 1/2 (H/2) in the ideal field, so no trajectory crosses the {line} {axis} = 1/2 (no edge leads out of {definition})"
        ),
        Invariance::MiddleLine => format!(
            "{axis} = 1/2 is a node of every mode (H/2) in the ideal field, so no trajectory leaves the {line} {axis} = 1/2"
        ),
        Invariance::Pair if switching => {
            format!("no edge leads out of {definition}, switching edges included (particles with equal A_i move alike)")
        }
        Invariance::Pair => format!(
            "no edge leads out of {definition}: every mode sends particles in one cell (or mirrored cells) to one equilibrium (or mirrored ones) and keeps their order; switching edges can leave it where the particles' A_i differ"
        ),
    }
}

impl PointReport {
    fn of(x: &[Fraction], graph: &ControllabilityGraph, h_um: f64) -> PointReport {
        let e = Equilibrium(x.to_vec());
        let v = e.as_f64();
        PointReport {
            label: name(graph, x),
            x_um: v.iter().map(|x| x * h_um).collect(),
            x: v,
            exact: e.exact(),
            vertex: graph.find(&e),
        }
    }
}

fn settle_hop(from: Option<usize>, to: usize, mode: u32, t: f64) -> Hop {
    Hop {
        from,
        to,
        how: Move::Settle { mode },
        durations: [t, 0.0],
    }
}

/// Plans over one graph: each edge is timed the first time a search reaches it, and the
/// times are kept for later plans.
pub struct Planner<'a> {
    graph: &'a ControllabilityGraph,
    sccs: &'a Sccs,
    coefficients: &'a Coefficients,
    height_um: f64,
    tolerance: f64,
    /// Per graph edge: its hop, or `None` where it cannot be timed (a paper edge, a window of
    /// no usable length).
    timed: Vec<OnceCell<Option<Hop>>>,
}

/// A search edge: a graph edge, or the start's first settle.
#[derive(Clone, Copy, Debug)]
enum Via {
    Graph(usize),
    Start(usize),
}

impl<'a> Planner<'a> {
    /// Plans over `graph` (its SCCs `sccs`, built with `coefficients` for modes `1..=N`),
    /// every hop held until each coordinate is within `tolerance` (scaled) of its vertex.
    pub fn new(
        graph: &'a ControllabilityGraph,
        sccs: &'a Sccs,
        coefficients: &'a Coefficients,
        height_um: f64,
        tolerance: f64,
    ) -> Planner<'a> {
        Planner {
            graph,
            sccs,
            coefficients,
            height_um,
            tolerance,
            timed: (0..graph.edges.len()).map(|_| OnceCell::new()).collect(),
        }
    }

    /// Graph edge `i`, timed as in the module doc.
    fn hop(&self, i: usize) -> Option<Hop> {
        *self.timed[i].get_or_init(|| {
            let (graph, tol) = (self.graph, self.tolerance);
            let e = &graph.edges[i];
            let x = &graph.vertices[e.from].0;
            match e.witness {
                Witness::Settle { .. } => best_settle(graph, self.coefficients, x, e.to, tol)
                    .map(|(k, t)| settle_hop(Some(e.from), e.to, k, t)),
                Witness::Switch {
                    mode,
                    switch_to,
                    enter_s,
                    exit_s,
                } => {
                    let region = RegionOfAttraction::containing(&graph.vertices[e.to].0, switch_to)?;
                    let d = best_switch(self.coefficients, x, (mode, &region), (enter_s, exit_s), tol)?;
                    Some(Hop {
                        from: Some(e.from),
                        to: e.to,
                        how: Move::Switch {
                            mode,
                            switch_to,
                            at_s: d[0],
                        },
                        durations: d,
                    })
                }
                // The paper's hand-drawn edges have no dynamics to time.
                Witness::Paper => None,
            }
        })
    }

    /// The first settles from `start` (under `first_mode`, or for a start that is not a
    /// vertex under each mode, the fastest per vertex reached), and the search's source:
    /// the start's vertex when it needs no first settle.
    fn first_settles(
        &self,
        start: &[Fraction],
        first_mode: Option<u32>,
    ) -> Result<(Vec<Hop>, Option<usize>), PlanError> {
        let graph = self.graph;
        let n = graph.spec.modes;
        let start_vertex = graph.find(&Equilibrium(start.to_vec()));
        let first: Vec<u32> = match first_mode {
            Some(k) if k < 1 || k > n => return Err(PlanError::NoSuchMode { mode: k, modes: n }),
            Some(k) => vec![k],
            None if start_vertex.is_some() => vec![],
            None => (1..=n).collect(),
        };
        let mut hops: Vec<Hop> = Vec::new();
        let mut source = start_vertex;
        for k in first {
            let region = RegionOfAttraction::containing(start, k);
            if region.is_none() && first_mode.is_some() {
                return Err(PlanError::OnBorder {
                    point: Equilibrium(start.to_vec()).to_string(),
                    mode: k,
                });
            }
            // The cube of mode k <= N holds one point of E_k: a vertex.
            let Some(q) = region.and_then(|r| graph.find(&r.equilibrium())) else {
                continue;
            };
            if Some(q) == start_vertex {
                // A stable equilibrium of mode k stays where it is.
                continue;
            }
            source = None;
            let t = settle_time(&exact(start), k, self.coefficients, self.tolerance);
            match hops.iter_mut().find(|h| h.to == q) {
                Some(h) if h.cost() <= t => {}
                Some(h) => *h = settle_hop(None, q, k, t),
                None => hops.push(settle_hop(None, q, k, t)),
            }
        }
        Ok((hops, source))
    }

    /// The shortest-time plan from `start` to `target`, run from the start to check it.
    ///
    /// ```
    /// use gridmap::physics::dynamics::Coefficients;
    /// use gridmap::physics::equilibria::{Equilibrium, frac};
    /// use gridmap::analysis::graph::{ControllabilityGraph, GraphSpec};
    /// use gridmap::physics::model::{ModeSet, Physics};
    /// use gridmap::analysis::plan::{DEFAULT_TOLERANCE, Planner};
    /// let spec = GraphSpec { modes: 9, particles: 2, switching: true, paper_edges: false };
    /// let a = Coefficients::new(&Physics::with_defaults(2, 9).unwrap(), &ModeSet::first(9).unwrap());
    /// let g = ControllabilityGraph::build(spec, Some(&a)).unwrap();
    /// let sccs = g.sccs();
    /// let planner = Planner::new(&g, &sccs, &a, 800.0, DEFAULT_TOLERANCE);
    /// let p = planner.plan(&[frac(1, 6), frac(1, 6)], &Equilibrium::of_mode(6, &[3, 2]), None).unwrap();
    /// assert!(p.verified.error < 1e-9);
    /// ```
    pub fn plan(&self, start: &[Fraction], target: &Equilibrium, first_mode: Option<u32>) -> Result<Plan, PlanError> {
        let (graph, sccs) = (self.graph, self.sccs);
        let goal = graph.find(target).ok_or_else(|| PlanError::NotAVertex {
            label: target.label(),
            point: target.to_string(),
            modes: graph.spec.modes,
        })?;
        let started = Instant::now();
        let (firsts, source) = self.first_settles(start, first_mode)?;
        let nv = graph.vertices.len();
        let mut g = DiGraph::<(), Via>::with_capacity(nv + 1, graph.edges.len() + firsts.len());
        for _ in 0..=nv {
            g.add_node(());
        }
        let node = |v: Option<usize>| NodeIndex::new(v.unwrap_or(nv));
        for (i, h) in firsts.iter().enumerate() {
            g.add_edge(node(None), node(Some(h.to)), Via::Start(i));
        }
        for (i, e) in graph.edges.iter().enumerate() {
            if e.witness != Witness::Paper {
                g.add_edge(node(Some(e.from)), node(Some(e.to)), Via::Graph(i));
            }
        }
        let hop = |via: Via| match via {
            Via::Start(i) => Some(firsts[i]),
            Via::Graph(i) => self.hop(i),
        };
        let found = petgraph::algo::astar(
            &g,
            node(source),
            |v| v == NodeIndex::new(goal),
            |e| hop(*e.weight()).map_or(f64::INFINITY, |h| h.cost()),
            |_| 0.0,
        )
        .filter(|(cost, _)| cost.is_finite());
        let search_ms = started.elapsed().as_secs_f64() * 1e3;
        let Some((_, path)) = found else {
            return Err(PlanError::Unreachable(Box::new(unreachable(
                graph, sccs, &firsts, source, start, goal,
            ))));
        };
        // At most one search edge joins two nodes (the graph's edges are distinct pairs, the
        // start's are one per vertex), so the node path names the edges.
        let used: Vec<Hop> = path
            .windows(2)
            .filter_map(|w| g.find_edge(w[0], w[1]).and_then(|e| hop(g[e])))
            .collect();
        let started = Instant::now();
        let mut p = realise(
            graph,
            self.coefficients,
            start,
            goal,
            &used,
            self.height_um,
            self.tolerance,
        );
        p.timing.search_ms = search_ms;
        p.timing.edges_timed = self.timed.iter().filter(|c| c.get().is_some()).count();
        p.timing.verify_ms = started.elapsed().as_secs_f64() * 1e3;
        // The start's component: its own, or that of the vertex it first settles into.
        let from_vertex = used.first().map_or(goal, |h| h.from.unwrap_or(h.to));
        let (a, b) = (sccs.of_vertex[from_vertex], sccs.of_vertex[goal]);
        p.components = Components {
            from_scc: a,
            from_scc_size: sccs.components[a].len(),
            to_scc: b,
            to_scc_size: sccs.components[b].len(),
            same: a == b,
            scc_count: sccs.components.len(),
        };
        Ok(p)
    }
}

/// The schedule of the hops, its simulation from the start, and the reports.
fn realise(
    graph: &ControllabilityGraph,
    coefficients: &Coefficients,
    start: &[Fraction],
    goal: usize,
    used: &[Hop],
    height_um: f64,
    tol: f64,
) -> Plan {
    let label = |v: Option<usize>| match v {
        Some(v) => graph.vertices[v].label(),
        None => name(graph, start),
    };
    let schedule = Schedule::of(graph, used, &label);
    let segments = simulate(&exact(start), &schedule.steps, coefficients, 0);
    let target = &graph.vertices[goal];
    let verified = verify(graph, &schedule, &segments, start, target, height_um, tol);
    let trajectory_schedule = schedule
        .rows
        .iter()
        .map(|r| format!("{}:{}s", r.mode, r.duration_s))
        .collect::<Vec<_>>()
        .join(",");
    Plan {
        modes: graph.spec.modes,
        particles: graph.spec.particles,
        switching: graph.spec.switching,
        tolerance: tol,
        height_um,
        from: PointReport::of(start, graph, height_um),
        to: PointReport::of(&target.0, graph, height_um),
        // Filled in by `plan`, which holds the SCCs.
        components: Components::default(),
        hops: used
            .iter()
            .map(|h| HopReport {
                from: label(h.from),
                to: label(Some(h.to)),
                to_um: graph.vertices[h.to].as_f64().iter().map(|x| x * height_um).collect(),
                how: h.how,
                time_s: h.cost(),
            })
            .collect(),
        total_time_s: schedule.total_s,
        schedule: schedule.rows,
        trajectory_schedule,
        replay: String::new(),
        verified,
        timing: Timing::default(),
        segments,
    }
}

/// The hops as steps to simulate and rows to report, with where each hop ends and the
/// region each switch aims for.
struct Schedule {
    steps: Vec<Step>,
    rows: Vec<StepReport>,
    /// The time at the end of the last step.
    total_s: f64,
    /// Per hop: the index in `steps` of its last step, and its vertex.
    hop_ends: Vec<(usize, usize)>,
    /// Per switch: the index in `steps` of the step switched from, and the region aimed for.
    switches: Vec<(usize, Option<RegionOfAttraction>)>,
}

impl Schedule {
    /// One step per mode played: a settle is one, a switch two (the mode until the switch,
    /// then the mode that settles); `label` names a vertex (`None`: the start).
    fn of(graph: &ControllabilityGraph, used: &[Hop], label: &dyn Fn(Option<usize>) -> String) -> Schedule {
        let mut s = Schedule {
            steps: Vec::new(),
            rows: Vec::new(),
            total_s: 0.0,
            hop_ends: Vec::new(),
            switches: Vec::new(),
        };
        for h in used {
            match h.how {
                Move::Settle { mode } => s.push(mode, h.durations[0], label(h.from), label(Some(h.to))),
                Move::Switch { mode, switch_to, .. } => {
                    let r = RegionOfAttraction::containing(&graph.vertices[h.to].0, switch_to);
                    let region = r.as_ref().map_or_else(String::new, |r| r.label());
                    s.push(mode, h.durations[0], label(h.from), region.clone());
                    s.switches.push((s.steps.len() - 1, r));
                    s.push(switch_to, h.durations[1], region, label(Some(h.to)));
                }
            }
            s.hop_ends.push((s.steps.len() - 1, h.to));
        }
        s
    }

    /// Plays `mode` for `d` seconds, from the point or region `from` to `to`.
    fn push(&mut self, mode: u32, d: f64, from: String, to: String) {
        self.steps.push(Step {
            mode,
            hold: Hold::For(d),
        });
        self.rows.push(StepReport {
            mode,
            duration_s: d,
            t_start_s: self.total_s,
            t_end_s: self.total_s + d,
            from,
            to,
        });
        self.total_s += d;
    }
}

/// The check of a simulated schedule: where it ends against the target, each hop's end
/// against its vertex, and each switch against its region.
fn verify(
    graph: &ControllabilityGraph,
    schedule: &Schedule,
    segments: &[Segment],
    start: &[Fraction],
    target: &Equilibrium,
    height_um: f64,
    tol: f64,
) -> Verification {
    let distance = |a: &[Coord], b: &Equilibrium| {
        a.iter()
            .zip(b.as_f64())
            .map(|(c, x)| (c.value - x).powi(2))
            .sum::<f64>()
            .sqrt()
    };
    let end: Vec<Coord> = segments.last().map_or_else(|| exact(start), |s| s.end.clone());
    let error = distance(&end, target);
    let max_coordinate_error = end
        .iter()
        .zip(target.as_f64())
        .map(|(c, x)| (c.value - x).abs())
        .fold(0.0, f64::max);
    let hop_errors = schedule
        .hop_ends
        .iter()
        .map(|&(s, v)| distance(&segments[s].end, &graph.vertices[v]))
        .collect();
    let switches_inside = schedule
        .switches
        .iter()
        .all(|(s, r)| r.as_ref().is_some_and(|r| inside(&segments[*s].end, r)));
    let end_x: Vec<f64> = end.iter().map(|c| c.value).collect();
    Verification {
        end_um: end_x.iter().map(|x| x * height_um).collect(),
        end: end_x,
        error,
        error_um: error * height_um,
        max_coordinate_error,
        reached: max_coordinate_error <= END_SLACK * tol,
        hop_errors,
        switches_inside,
    }
}

/// The refusal: both components, and the first candidate region that holds the start and its
/// first settles but not the target and that no edge leaves.
fn unreachable(
    graph: &ControllabilityGraph,
    sccs: &Sccs,
    hops: &[Hop],
    source: Option<usize>,
    start: &[Fraction],
    goal: usize,
) -> Unreachable {
    let firsts: Vec<usize> = match source {
        Some(v) => vec![v],
        None => hops.iter().filter(|h| h.from.is_none()).map(|h| h.to).collect(),
    };
    let mut from_sccs: Vec<usize> = firsts.iter().map(|&v| sccs.of_vertex[v]).collect();
    from_sccs.sort_unstable();
    from_sccs.dedup();
    let reachable = {
        let mut seen = vec![false; graph.vertices.len()];
        let mut stack = firsts.clone();
        while let Some(v) = stack.pop() {
            if !std::mem::replace(&mut seen[v], true) {
                stack.extend(graph.edges.iter().filter(|e| e.from == v).map(|e| e.to));
            }
        }
        seen.iter().filter(|s| **s).count()
    };
    let target = &graph.vertices[goal];
    let invariant = invariant_candidates(graph.spec.particles)
        .into_iter()
        .find(|(text, _)| {
            Region::parse(text, graph.spec.particles).is_ok_and(|r| {
                firsts.iter().all(|&v| r.contains(&graph.vertices[v].0))
                    && !r.contains(&target.0)
                    && report(graph, sccs, &r).invariant
            })
        });
    let why = match &invariant {
        Some((d, kind)) => invariant_why(d, *kind, graph.spec.switching, graph.spec.particles),
        None => format!(
            "the {reachable} vertices reachable from the start do not include it{}",
            if graph.spec.switching {
                ""
            } else {
                " (switching edges may join them)"
            }
        ),
    };
    Unreachable {
        from: name(graph, start),
        to: target.label(),
        from_scc_sizes: from_sccs.iter().map(|&c| sccs.components[c].len()).collect(),
        from_sccs,
        first_settles: if source.is_none() {
            firsts.iter().map(|&v| graph.vertices[v].label()).collect()
        } else {
            Vec::new()
        },
        to_scc: sccs.of_vertex[goal],
        to_scc_size: sccs.components[sccs.of_vertex[goal]].len(),
        reachable,
        invariant: invariant.map(|(d, _)| d),
        why,
    }
}

/// `E6(3,2)` (or `E_6(3,2)`): mode 6, cells 3 and 2, each in `1..=6`.
pub fn parse_label(text: &str) -> Result<Equilibrium, String> {
    let t = text.trim();
    let bad = || format!("'{t}' is not an equilibrium label like E6(3,2)");
    let body = t.strip_prefix(['E', 'e']).ok_or_else(bad)?;
    let body = body.strip_prefix('_').unwrap_or(body);
    let (k, rest) = body.split_once('(').ok_or_else(bad)?;
    let cells = rest.strip_suffix(')').ok_or_else(bad)?;
    let k: u32 = k.trim().parse().map_err(|_| bad())?;
    let cells: Vec<u32> = cells
        .split(',')
        .map(|c| c.trim().parse::<u32>().map_err(|_| bad()))
        .collect::<Result<_, _>>()?;
    if k == 0 || k > crate::physics::model::MAX_MODE {
        return Err(format!(
            "'{t}': mode {k} is not in 1..{}",
            crate::physics::model::MAX_MODE
        ));
    }
    if let Some(c) = cells.iter().find(|&&c| c == 0 || c > k) {
        return Err(format!("'{t}': cell {c} is not in 1..{k} (mode {k} has {k} cells)"));
    }
    Ok(Equilibrium::of_mode(k, &cells))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn labels_parse_to_their_equilibrium() {
        assert_eq!(parse_label("E6(3,2)").unwrap(), Equilibrium::of_mode(6, &[3, 2]));
        assert_eq!(parse_label(" E_3(1, 1)").unwrap().label(), "E3(1,1)");
        for bad in ["E6(7,1)", "E0(1,1)", "6(3,2)", "E6(3,2", "E6(a,2)", "E(1,1)"] {
            assert!(parse_label(bad).is_err(), "{bad}");
        }
    }
}
