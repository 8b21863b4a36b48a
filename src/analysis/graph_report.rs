//! The global controllability analysis (`gridmap graph`): the graph `G_N` of the physics'
//! particles, its SCCs, regions checked against it, and the report a program reads.

use crate::analysis::graph::{ControllabilityGraph, Edge, GraphError, GraphSpec, Sccs, Witness};
use crate::analysis::region::{Region, RegionReport, report};
use crate::physics::dynamics::Coefficients;
use crate::physics::model::{ModeSet, Physics};
use serde::Serialize;
use std::time::Instant;

/// A built graph with its components and region reports.
#[derive(Clone, Debug)]
pub struct GraphAnalysis {
    /// The graph `G_N`.
    pub graph: ControllabilityGraph,
    /// Its SCCs.
    pub sccs: Sccs,
    /// Each region checked against it.
    pub regions: Vec<RegionReport>,
    /// `A_{i,u}` for modes `1..=N`.
    pub coefficients: Coefficients,
    /// Building the graph and its SCCs, ms.
    pub elapsed_ms: f64,
}

/// Edges by the reason they are there.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct EdgeCounts {
    /// Step-1 edges (`Witness::Settle`).
    pub step1: usize,
    /// Switching edges.
    pub switching: usize,
    /// The paper's hand-added edges.
    pub paper: usize,
}

impl GraphAnalysis {
    /// Builds `G_N` for `spec` (the particles' `A_i` from `physics`, which holds one energy
    /// per mode `1..=N`) and checks each region against it.
    ///
    /// ```
    /// use gridmap::analysis::graph::GraphSpec;
    /// use gridmap::analysis::graph_report::GraphAnalysis;
    /// use gridmap::physics::model::Physics;
    /// use gridmap::analysis::region::Region;
    /// let spec = GraphSpec { modes: 9, particles: 2, switching: false, paper_edges: false };
    /// let physics = Physics::with_defaults(2, 9).unwrap();
    /// let triangle = Region::parse("triangle", 2).unwrap();
    /// let g = GraphAnalysis::run(spec, &physics, &[triangle]).unwrap();
    /// assert!(g.regions[0].one_scc);
    /// ```
    pub fn run(spec: GraphSpec, physics: &Physics, regions: &[Region]) -> Result<GraphAnalysis, GraphError> {
        spec.check_size()?;
        let modes = ModeSet::first(spec.modes).map_err(|_| GraphError::MissingCoefficients(spec.modes))?;
        let coefficients = Coefficients::new(physics, &modes);
        let started = Instant::now();
        let graph = ControllabilityGraph::build(spec, Some(&coefficients))?;
        let sccs = graph.sccs();
        let elapsed_ms = started.elapsed().as_secs_f64() * 1e3;
        let regions = regions.iter().map(|r| report(&graph, &sccs, r)).collect();
        Ok(GraphAnalysis {
            graph,
            sccs,
            regions,
            coefficients,
            elapsed_ms,
        })
    }

    /// The edges of the graph by the reason they are there.
    pub fn edge_counts(&self) -> EdgeCounts {
        let count = |f: fn(&Witness) -> bool| self.graph.edges.iter().filter(|e| f(&e.witness)).count();
        EdgeCounts {
            step1: count(|w| matches!(w, Witness::Settle { .. })),
            switching: count(|w| matches!(w, Witness::Switch { .. })),
            paper: count(|w| matches!(w, Witness::Paper)),
        }
    }

    /// What a program reads (`gridmap graph --json`).
    pub fn report(&self) -> GraphReport<'_> {
        let spec = &self.graph.spec;
        GraphReport {
            modes: spec.modes,
            particles: spec.particles,
            switching: spec.switching,
            paper_edges: spec.paper_edges,
            vertex_count: self.graph.vertices.len(),
            edge_count: self.graph.edges.len(),
            scc_count: self.sccs.components.len(),
            largest_scc: self.sccs.largest(),
            near_ties: self.graph.near_ties,
            elapsed_ms: self.elapsed_ms,
            coefficients_per_s: (1..=spec.modes)
                .map(|u| self.coefficients.of_mode(u).to_vec())
                .collect(),
            vertices: self
                .graph
                .vertices
                .iter()
                .enumerate()
                .map(|(i, v)| VertexReport {
                    id: i,
                    label: v.label(),
                    x: v.exact(),
                    x_f64: v.as_f64(),
                    scc: self.sccs.of_vertex[i],
                })
                .collect(),
            edges: &self.graph.edges,
            sccs: self
                .sccs
                .components
                .iter()
                .enumerate()
                .map(|(i, m)| SccReport {
                    id: i,
                    size: m.len(),
                    members: m,
                })
                .collect(),
            regions: &self.regions,
        }
    }
}

/// `gridmap graph --json`: the graph, its SCCs and its regions.
#[derive(Clone, Debug, Serialize)]
pub struct GraphReport<'a> {
    /// The mode count N.
    pub modes: u32,
    /// The particle count p.
    pub particles: usize,
    /// Whether switching edges were added.
    pub switching: bool,
    /// Whether the paper's edges were added.
    pub paper_edges: bool,
    /// Vertices of `G_N`.
    pub vertex_count: usize,
    /// Edges of `G_N`.
    pub edge_count: usize,
    /// Strongly connected components.
    pub scc_count: usize,
    /// Vertices of the largest SCC.
    pub largest_scc: usize,
    /// Border-crossing groups merged as near-simultaneous (`ControllabilityGraph::near_ties`).
    pub near_ties: usize,
    /// Building the graph and its SCCs, ms.
    pub elapsed_ms: f64,
    /// `A_{i,u}` of eq. (5), per particle and mode, 1/s.
    pub coefficients_per_s: Vec<Vec<f64>>,
    /// The vertices.
    pub vertices: Vec<VertexReport>,
    /// The edges.
    pub edges: &'a [Edge],
    /// The SCCs, largest first.
    pub sccs: Vec<SccReport<'a>>,
    /// Each region checked against the graph.
    pub regions: &'a [RegionReport],
}

/// A vertex: its label `E_k(i, j)`, exact coordinates, and its SCC.
#[derive(Clone, Debug, Serialize)]
pub struct VertexReport {
    /// Its index in `vertices`.
    pub id: usize,
    /// `E6(3,2)`.
    pub label: String,
    /// Exact coordinates (fractions as text).
    pub x: Vec<String>,
    /// The same as floating point.
    pub x_f64: Vec<f64>,
    /// Its SCC.
    pub scc: usize,
}

/// One SCC: its id, size and vertices.
#[derive(Clone, Debug, Serialize)]
pub struct SccReport<'a> {
    /// Its id (its index, largest first).
    pub id: usize,
    /// Its number of vertices.
    pub size: usize,
    /// Its vertices, increasing.
    pub members: &'a [usize],
}
