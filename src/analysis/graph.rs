//! The controllability graph `G_N` of section III.B-C and its strongly connected components.
//!
//! Vertices: the distinct points of `E^N` (exact fractions). Step 1: an edge `p -> q`
//! (`p != q`) when `p` lies in the open cube `R_k(q)` of some mode `k <= N`: mode `k` alone
//! takes `p` to `q`. Switching edges generalise the paper's Step 2 (its four hand-added
//! "diagonal" edges): from `p` play mode `u`; whenever the closed-form trajectory is inside
//! an open cube `R_k(q)`, switching to `k` takes the state to `q`. Entry and exit times come
//! from `dynamics::passages`, without time stepping, so these edges depend on the `A_i`.

use crate::physics::dynamics::{Coefficients, Coord, passages};
use crate::physics::equilibria::{Equilibrium, RegionOfAttraction, assignable_equilibria, equilibria_bound, frac};
use petgraph::graph::{DiGraph, NodeIndex};
use serde::Serialize;
use std::collections::HashMap;

/// The largest graph built: `sum_k k^n` vertices (an upper bound on `|E^N|`). A million
/// vertices with `N` edges each and their SCCs fit in well under a gigabyte.
pub const MAX_VERTICES: u128 = 1_000_000;

/// The largest switching computation: vertices x `N^2` mode pairs x `n N` border crossings,
/// about a minute of CPU time.
pub const MAX_SWITCH_WORK: u128 = 20_000_000_000;

/// Why an edge is there (the first reason found, or for switching the longest window).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(tag = "via", rename_all = "lowercase")]
pub enum Witness {
    /// Step 1: `p` lies in `R_mode(q)`.
    Settle {
        /// The mode whose region of attraction holds `p`.
        mode: u32,
    },
    /// Mode `mode` from `p` holds the state in `R_switch_to(q)` from `enter_s` to `exit_s`
    /// seconds (`None`: for ever) after it is switched on.
    Switch {
        /// The mode switched on at `p`.
        mode: u32,
        /// The mode switched to, whose region `R(q)` the state passes through.
        switch_to: u32,
        /// When the state enters `R_switch_to(q)`, s.
        enter_s: f64,
        /// When it leaves it, s (`None`: never).
        exit_s: Option<f64>,
    },
    /// One of the four edges the paper adds by hand (fig:with-diag N9).
    Paper,
}

/// A directed edge `p -> q` of `G_N` and why it is there.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Edge {
    /// The vertex it leaves.
    pub from: usize,
    /// The vertex it reaches.
    pub to: usize,
    /// Why it is there.
    #[serde(flatten)]
    pub witness: Witness,
}

/// What to build.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GraphSpec {
    /// The mode count N: modes `1..=N`.
    pub modes: u32,
    /// The particle count p.
    pub particles: usize,
    /// Whether to add switching edges (beyond Step 1's).
    pub switching: bool,
    /// Whether to add the paper's four edges by hand (fig:with-diag N9).
    pub paper_edges: bool,
}

impl GraphSpec {
    /// Refuses a graph too large to build, naming its size.
    pub fn check_size(&self) -> Result<u128, GraphError> {
        let bound = equilibria_bound(self.modes, self.particles).unwrap_or(u128::MAX);
        if bound > MAX_VERTICES {
            return Err(GraphError::TooManyVertices {
                particles: self.particles,
                modes: self.modes,
                bound,
            });
        }
        let n = self.modes as u128;
        let work = bound * n * n * self.particles as u128 * n;
        if self.switching && work > MAX_SWITCH_WORK {
            return Err(GraphError::TooMuchSwitching {
                particles: self.particles,
                modes: self.modes,
                work,
            });
        }
        if self.paper_edges && (self.particles != 2 || self.modes < 6) {
            return Err(GraphError::PaperEdges {
                particles: self.particles,
                modes: self.modes,
            });
        }
        Ok(bound)
    }
}

/// Why a graph is not built.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum GraphError {
    /// More vertices than `MAX_VERTICES`.
    #[error(
        "the graph for {particles} particles and {modes} modes has up to {bound} vertices (sum of k^{particles} for k <= {modes}), more than the {MAX_VERTICES} a run may build"
    )]
    TooManyVertices {
        /// The particle count p.
        particles: usize,
        /// The mode count N.
        modes: u32,
        /// The bound on the vertices.
        bound: u128,
    },
    /// Switching edges that take more than `MAX_SWITCH_WORK`.
    #[error(
        "switching edges for {particles} particles and {modes} modes take about {work} border crossings, more than the {MAX_SWITCH_WORK} a run may compute"
    )]
    TooMuchSwitching {
        /// The particle count p.
        particles: usize,
        /// The mode count N.
        modes: u32,
        /// The border crossings, about.
        work: u128,
    },
    /// The paper's edges asked for where they do not exist.
    #[error(
        "the paper's four edges join E_3 and E_6 points of two particles: they need 2 particles and 6 modes or more, got {particles} and {modes}"
    )]
    PaperEdges {
        /// The particle count p.
        particles: usize,
        /// The mode count N.
        modes: u32,
    },
    /// Switching edges asked for without the coefficients of modes `1..=N` (N given).
    #[error("switching edges need the coefficients A_i of modes 1..{0}")]
    MissingCoefficients(u32),
}

/// The paper's four extra edges: E_3(1,1) -> E_3(1,2), E_3(1,2) -> E_1(1,1),
/// E_6(3,3) -> E_6(3,2), E_6(3,2) -> E_2(1,1).
pub fn paper_edges() -> [(Equilibrium, Equilibrium); 4] {
    let e = Equilibrium::of_mode;
    [
        (e(3, &[1, 1]), e(3, &[1, 2])),
        (e(3, &[1, 2]), e(1, &[1, 1])),
        (e(6, &[3, 3]), e(6, &[3, 2])),
        (e(6, &[3, 2]), e(2, &[1, 1])),
    ]
}

/// The controllability graph `G_N`: the stable equilibria of modes `1..=N` as vertices, and
/// an edge `p -> q` where some mode (or a switch of modes) takes `p` to `q`.
#[derive(Clone, Debug)]
pub struct ControllabilityGraph {
    /// What was built.
    pub spec: GraphSpec,
    /// The vertices, by mode and then cells.
    pub vertices: Vec<Equilibrium>,
    /// The edges, each with its witness.
    pub edges: Vec<Edge>,
    /// Border-crossing groups merged as near-simultaneous while computing switching edges
    /// (`dynamics::TIE_REL_TOL`); nonzero means a cube was skipped that is held for less than
    /// that fraction of the time.
    pub near_ties: usize,
    /// `by_mode[k - 1][flat cells]`: the vertex `E_k(cells)`.
    by_mode: Vec<Vec<usize>>,
    index: HashMap<Equilibrium, usize>,
}

/// The row-major index of 1-based cells in `1..=k` per axis.
fn flat(cells: &[u32], k: u32) -> usize {
    cells.iter().fold(0usize, |acc, &c| acc * k as usize + (c - 1) as usize)
}

impl ControllabilityGraph {
    /// Builds `G_N`; `coefficients` (modes `1..=N`) are needed for switching edges only.
    pub fn build(spec: GraphSpec, coefficients: Option<&Coefficients>) -> Result<ControllabilityGraph, GraphError> {
        spec.check_size()?;
        let vertices = assignable_equilibria(spec.modes, spec.particles);
        let index: HashMap<Equilibrium, usize> = vertices.iter().cloned().zip(0..).collect();
        let by_mode = (1..=spec.modes)
            .map(|k| {
                let mut ids = Vec::new();
                let mut cells = vec![1u32; spec.particles];
                loop {
                    ids.push(index[&Equilibrium::of_mode(k, &cells)]);
                    if !crate::physics::equilibria::next_tuple(&mut cells, k) {
                        break ids;
                    }
                }
            })
            .collect();
        let mut g = ControllabilityGraph {
            spec,
            vertices,
            edges: Vec::new(),
            near_ties: 0,
            by_mode,
            index,
        };
        let mut seen: HashMap<(usize, usize), usize> = HashMap::new();
        // Step 1.
        for p in 0..g.vertices.len() {
            for k in 1..=spec.modes {
                if let Some(r) = RegionOfAttraction::containing(&g.vertices[p].0, k) {
                    let q = g.vertex_of(&r);
                    g.add(&mut seen, p, q, Witness::Settle { mode: k });
                }
            }
        }
        if spec.switching {
            let a = coefficients.ok_or(GraphError::MissingCoefficients(spec.modes))?;
            g.add_switching(&mut seen, a);
        }
        if spec.paper_edges {
            for (p, q) in paper_edges() {
                let (p, q) = (g.index[&p], g.index[&q]);
                g.add(&mut seen, p, q, Witness::Paper);
            }
        }
        Ok(g)
    }

    fn vertex_of(&self, r: &RegionOfAttraction) -> usize {
        self.by_mode[r.mode as usize - 1][flat(&r.cells, r.mode)]
    }

    fn add(&mut self, seen: &mut HashMap<(usize, usize), usize>, p: usize, q: usize, witness: Witness) {
        if p == q {
            return;
        }
        match seen.get(&(p, q)) {
            None => {
                seen.insert((p, q), self.edges.len());
                self.edges.push(Edge {
                    from: p,
                    to: q,
                    witness,
                });
            }
            Some(&i) => {
                // Keep the longest switching window as the witness; Step-1 edges stay Step 1.
                let window = |w: &Witness| match *w {
                    Witness::Switch { enter_s, exit_s, .. } => Some(exit_s.unwrap_or(f64::INFINITY) - enter_s),
                    _ => None,
                };
                if let (Some(old), Some(new)) = (window(&self.edges[i].witness), window(&witness))
                    && new > old
                {
                    self.edges[i].witness = witness;
                }
            }
        }
    }

    fn add_switching(&mut self, seen: &mut HashMap<(usize, usize), usize>, coefficients: &Coefficients) {
        let n = self.spec.modes;
        for p in 0..self.vertices.len() {
            let start: Vec<Coord> = self.vertices[p].0.iter().map(|&x| Coord::exact(x)).collect();
            for u in 1..=n {
                let a = coefficients.of_mode(u);
                for k in 1..=n {
                    let (list, ties) = passages(&start, u, a, k);
                    self.near_ties += ties;
                    for pass in list {
                        let q = self.vertex_of(&pass.region);
                        let witness = if u == k {
                            Witness::Settle { mode: k }
                        } else {
                            Witness::Switch {
                                mode: u,
                                switch_to: k,
                                enter_s: pass.enter,
                                exit_s: pass.exit.is_finite().then_some(pass.exit),
                            }
                        };
                        self.add(seen, p, q, witness);
                    }
                }
            }
        }
    }

    /// The vertex at `e`, if `e` is a point of `E^N`.
    pub fn find(&self, e: &Equilibrium) -> Option<usize> {
        self.index.get(e).copied()
    }

    /// Whether the edge `p -> q` is there.
    pub fn has_edge(&self, p: usize, q: usize) -> bool {
        self.edges.iter().any(|e| e.from == p && e.to == q)
    }

    /// Strongly connected components by Tarjan's algorithm (petgraph).
    pub fn sccs(&self) -> Sccs {
        sccs_of(self.vertices.len(), self.edges.iter().map(|e| (e.from, e.to)))
    }
}

/// Strongly connected components of a graph on `vertices` vertices by Tarjan's algorithm
/// (petgraph), largest first.
pub fn sccs_of(vertices: usize, edges: impl Iterator<Item = (usize, usize)>) -> Sccs {
    {
        let mut g = DiGraph::<(), ()>::with_capacity(vertices, 0);
        for _ in 0..vertices {
            g.add_node(());
        }
        for (from, to) in edges {
            g.add_edge(NodeIndex::new(from), NodeIndex::new(to), ());
        }
        let mut components: Vec<Vec<usize>> = petgraph::algo::tarjan_scc(&g)
            .into_iter()
            .map(|c| {
                let mut m: Vec<usize> = c.into_iter().map(NodeIndex::index).collect();
                m.sort_unstable();
                m
            })
            .collect();
        // Largest first, ties by the first member: a stable numbering for the outputs.
        components.sort_by(|a, b| b.len().cmp(&a.len()).then(a[0].cmp(&b[0])));
        let mut of_vertex = vec![0; vertices];
        for (c, members) in components.iter().enumerate() {
            for &v in members {
                of_vertex[v] = c;
            }
        }
        Sccs { components, of_vertex }
    }
}

/// The SCCs, largest first, and the component of each vertex.
#[derive(Clone, Debug, PartialEq)]
pub struct Sccs {
    /// The members of each SCC, increasing.
    pub components: Vec<Vec<usize>>,
    /// The SCC of each vertex (an index into `components`).
    pub of_vertex: Vec<usize>,
}

impl Sccs {
    /// The number of vertices of the largest SCC (0 for no vertex).
    pub fn largest(&self) -> usize {
        self.components.first().map_or(0, Vec::len)
    }
}

/// The vertex `E_k(cells)`, if `k <= N`.
pub fn vertex(graph: &ControllabilityGraph, k: u32, cells: &[u32]) -> Option<usize> {
    graph.find(&Equilibrium::of_mode(k, cells))
}

/// `x_i = 1/2` for some `i`.
pub fn on_middle_line(e: &Equilibrium) -> bool {
    e.0.contains(&frac(1, 2))
}
