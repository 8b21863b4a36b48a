//! The global controllability analysis (`gridmap graph`): the graph `G_N` of the physics'
//! particles, its SCCs, regions checked against it, and the report a program reads.

use crate::physics::dynamics::Coefficients;
use crate::analysis::graph::{ControllabilityGraph, Edge, GraphError, GraphSpec, Sccs, Witness};
use crate::physics::model::{ModeSet, Physics};
use crate::analysis::region::{Region, RegionReport, report};
use serde::Serialize;
use std::time::Instant;

/// A built graph with its components and region reports.
#[derive(Clone, Debug)]
pub struct GraphAnalysis {
    pub graph: ControllabilityGraph,
    pub sccs: Sccs,
    pub regions: Vec<RegionReport>,
    /// `A_{i,u}` for modes `1..=N`.
    pub coefficients: Coefficients,
    /// Building the graph and its SCCs, ms.
    pub elapsed_ms: f64,
}

/// Edges by the reason they are there.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct EdgeCounts {
    pub step1: usize,
    pub switching: usize,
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

#[derive(Clone, Debug, Serialize)]
pub struct GraphReport<'a> {
    pub modes: u32,
    pub particles: usize,
    pub switching: bool,
    pub paper_edges: bool,
    pub vertex_count: usize,
    pub edge_count: usize,
    pub scc_count: usize,
    pub largest_scc: usize,
    pub near_ties: usize,
    pub elapsed_ms: f64,
    pub coefficients_per_s: Vec<Vec<f64>>,
    pub vertices: Vec<VertexReport>,
    pub edges: &'a [Edge],
    pub sccs: Vec<SccReport<'a>>,
    pub regions: &'a [RegionReport],
}

/// A vertex: its label `E_k(i, j)`, exact coordinates, and its SCC.
#[derive(Clone, Debug, Serialize)]
pub struct VertexReport {
    pub id: usize,
    pub label: String,
    pub x: Vec<String>,
    pub x_f64: Vec<f64>,
    pub scc: usize,
}

#[derive(Clone, Debug, Serialize)]
pub struct SccReport<'a> {
    pub id: usize,
    pub size: usize,
    pub members: &'a [usize],
}
