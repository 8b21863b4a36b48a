//! The controllability graph of section III on a tabulated field (`gridmap graph --field`),
//! built as `graph` builds it on the ideal field, from this field's equilibria and travel
//! times instead of `j / (2u)` and the closed form:
//!
//! - vertices: the assignable stable equilibria of modes `1..=N`, one stable zero of mode `k`
//!   per particle (stable for that particle: `s_i v'` < 0), equal points merged;
//! - Step 1: `p -> q` when `p` lies in the open box `R_k(q)`, the product of the regions of
//!   attraction of `q`'s coordinates under mode `k` (between the neighbouring unstable zeros);
//! - switching: from `p` play mode `u`; when the trajectory lies in `R_k(q)` during a window
//!   of positive length (`Profile::switching_window`), switching to `k` takes it to `q`.

use super::{FieldError, Tabulated};
use crate::analysis::graph::{Sccs, sccs_of};
use serde::Serialize;

/// The most vertices built on a field (the ideal graph's bound, `graph::MAX_VERTICES`).
pub const MAX_VERTICES: usize = 1_000_000;

/// Windows shorter than this fraction of their start count as no window (a tie).
pub const WINDOW_REL_TOL: f64 = 1e-9;

/// A vertex of the graph on a tabulated field: a point where every particle sits at a stable
/// zero of one mode's velocity.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FieldVertex {
    /// The smallest mode it is an equilibrium of, and the index (from 1, in increasing X)
    /// of the stable zero each coordinate sits at.
    pub mode: u32,
    /// Per coordinate, the index of its stable zero (see `mode`).
    pub cells: Vec<usize>,
    /// The positions, um.
    pub x_um: Vec<f64>,
}

/// Why an edge is there: Step 1 under `mode`, or a switch from `mode` to `switch_to` inside
/// the window `[enter_s, exit_s]` (`None`: for ever).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct FieldEdge {
    /// The vertex it leaves.
    pub from: usize,
    /// The vertex it reaches.
    pub to: usize,
    /// The mode held (for a switch, the first one).
    pub mode: u32,
    /// The mode switched to, for a switching edge.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub switch_to: Option<u32>,
    /// When the state enters the target's box under `switch_to`, s.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub enter_s: Option<f64>,
    /// When it leaves it, s (`None`: never).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub exit_s: Option<f64>,
}

/// A mode `k` and the box `R_k` of a vertex under it (one range per particle, um).
type ModeBox = (u32, Vec<(f64, f64)>);

/// The controllability graph on a tabulated field: the analogue of `G_N` with the measured
/// velocity profiles in place of eq. (4)'s sines.
pub struct FieldGraph {
    /// The vertices, by mode.
    pub vertices: Vec<FieldVertex>,
    /// For each vertex, per mode `k` it is an equilibrium of, its box `R_k`.
    boxes: Vec<Vec<ModeBox>>,
    /// The edges, Step 1 and switching.
    pub edges: Vec<FieldEdge>,
}

/// Why a graph is not built.
#[derive(Debug, thiserror::Error)]
pub enum FieldGraphError {
    /// The field lacks a mode or a profile.
    #[error(transparent)]
    Field(#[from] FieldError),
    /// More vertices (given) than `MAX_VERTICES`.
    #[error("{0} vertices, more than the {MAX_VERTICES} a graph may have: use fewer modes")]
    TooLarge(usize),
}

/// A stable zero of a particle's velocity (um) and its region of attraction (um).
type StableZero = (f64, (f64, f64));

/// Per mode `k` and particle: the stable zeros and their regions of attraction.
fn stable_sets(t: &Tabulated, k: u32, scales: &[f64]) -> Result<Vec<Vec<StableZero>>, FieldError> {
    let p = t.profile(k)?;
    let (lo, hi) = p.range();
    let zeros = p.zeros();
    Ok(scales
        .iter()
        .map(|&s| {
            let xs: Vec<(f64, bool)> = zeros.iter().map(|z| (z.x_um, s * z.slope_per_s < 0.0)).collect();
            (0..xs.len())
                .filter(|&i| xs[i].1)
                .map(|i| {
                    let left = xs[..i].iter().rev().find(|z| !z.1).map_or(lo, |z| z.0);
                    let right = xs[i + 1..].iter().find(|z| !z.1).map_or(hi, |z| z.0);
                    (xs[i].0, (left, right))
                })
                .collect()
        })
        .collect())
}

impl FieldGraph {
    /// The graph of modes `1..=n` with particle scales `scales`; switching edges if asked.
    pub fn build(t: &Tabulated, scales: &[f64], n: u32, switching: bool) -> Result<FieldGraph, FieldGraphError> {
        let mut vertices: Vec<FieldVertex> = Vec::new();
        let mut boxes: Vec<Vec<ModeBox>> = Vec::new();
        let mut index = std::collections::HashMap::new();
        for k in 1..=n {
            let sets = stable_sets(t, k, scales)?;
            let total: usize = sets.iter().map(Vec::len).product();
            if vertices.len() + total > MAX_VERTICES {
                return Err(FieldGraphError::TooLarge(vertices.len() + total));
            }
            let mut cells = vec![0usize; scales.len()];
            for flat in 0..total {
                let mut rest = flat;
                for (c, set) in cells.iter_mut().zip(&sets).rev() {
                    *c = rest % set.len();
                    rest /= set.len();
                }
                let x: Vec<f64> = cells.iter().zip(&sets).map(|(&c, set)| set[c].0).collect();
                let region: Vec<(f64, f64)> = cells.iter().zip(&sets).map(|(&c, set)| set[c].1).collect();
                let key: Vec<i64> = x.iter().map(|v| (v * 1e6).round() as i64).collect();
                let v = *index.entry(key).or_insert_with(|| {
                    vertices.push(FieldVertex {
                        mode: k,
                        cells: cells.iter().map(|c| c + 1).collect(),
                        x_um: x.clone(),
                    });
                    boxes.push(Vec::new());
                    vertices.len() - 1
                });
                boxes[v].push((k, region));
            }
        }
        let mut g = FieldGraph {
            vertices,
            boxes,
            edges: Vec::new(),
        };
        g.step_one();
        if switching {
            g.switching(t, scales, n)?;
        }
        Ok(g)
    }

    fn step_one(&mut self) {
        let mut have = std::collections::HashSet::new();
        for (q, boxes) in self.boxes.iter().enumerate() {
            for (k, region) in boxes {
                for (p, v) in self.vertices.iter().enumerate() {
                    let inside = v.x_um.iter().zip(region).all(|(&x, &(a, b))| a < x && x < b);
                    if p != q && inside && have.insert((p, q)) {
                        self.edges.push(FieldEdge {
                            from: p,
                            to: q,
                            mode: *k,
                            switch_to: None,
                            enter_s: None,
                            exit_s: None,
                        });
                    }
                }
            }
        }
    }

    fn switching(&mut self, t: &Tabulated, scales: &[f64], n: u32) -> Result<(), FieldError> {
        let mut have: std::collections::HashSet<(usize, usize)> = self.edges.iter().map(|e| (e.from, e.to)).collect();
        for (p, v) in self.vertices.iter().enumerate() {
            for u in 1..=n {
                let profile = t.profile(u)?;
                for (q, boxes) in self.boxes.iter().enumerate() {
                    if p == q || have.contains(&(p, q)) {
                        continue;
                    }
                    let best = boxes
                        .iter()
                        .filter(|(k, _)| *k != u)
                        .filter_map(|(k, region)| profile.switching_window(&v.x_um, scales, region).map(|w| (*k, w)))
                        .filter(|(_, (a, b))| b - a > WINDOW_REL_TOL * a.max(1e-300))
                        .max_by(|x, y| (x.1.1 - x.1.0).total_cmp(&(y.1.1 - y.1.0)));
                    if let Some((k, (enter, exit))) = best {
                        have.insert((p, q));
                        self.edges.push(FieldEdge {
                            from: p,
                            to: q,
                            mode: u,
                            switch_to: Some(k),
                            enter_s: Some(enter),
                            exit_s: exit.is_finite().then_some(exit),
                        });
                    }
                }
            }
        }
        Ok(())
    }

    /// Strongly connected components, largest first.
    pub fn sccs(&self) -> Sccs {
        sccs_of(self.vertices.len(), self.edges.iter().map(|e| (e.from, e.to)))
    }

    /// Step-1 and switching edge counts.
    pub fn edge_counts(&self) -> (usize, usize) {
        let step = self.edges.iter().filter(|e| e.switch_to.is_none()).count();
        (step, self.edges.len() - step)
    }
}

/// `gridmap graph --field --json`.
#[derive(Serialize)]
pub struct FieldGraphReport<'a> {
    /// The field the graph was built on.
    pub field: super::FieldReport,
    /// The mode count N.
    pub modes: u32,
    /// The particle count p.
    pub particles: usize,
    /// Whether switching edges were added.
    pub switching: bool,
    /// Vertices of the graph.
    pub vertex_count: usize,
    /// Step-1 edges.
    pub step_one_edges: usize,
    /// Switching edges.
    pub switching_edges: usize,
    /// Strongly connected components.
    pub scc_count: usize,
    /// Vertices of the largest SCC.
    pub largest_scc: usize,
    /// The vertices.
    pub vertices: &'a [FieldVertex],
    /// The edges.
    pub edges: &'a [FieldEdge],
    /// The members of each SCC, largest first.
    pub sccs: Vec<Vec<usize>>,
}

impl FieldGraph {
    /// The report of the graph of modes `1..=n` of `t` for `particles` particles.
    pub fn report(&self, t: &Tabulated, n: u32, particles: usize, switching: bool) -> FieldGraphReport<'_> {
        let sccs = self.sccs();
        let (step, switch) = self.edge_counts();
        let modes = crate::physics::model::ModeSet::first(n)
            .unwrap_or_else(|_| crate::physics::model::ModeSet::first(1).expect("1 mode"));
        FieldGraphReport {
            field: t.report(&modes),
            modes: n,
            particles,
            switching,
            vertex_count: self.vertices.len(),
            step_one_edges: step,
            switching_edges: switch,
            scc_count: sccs.components.len(),
            largest_scc: sccs.largest(),
            vertices: &self.vertices,
            edges: &self.edges,
            sccs: sccs.components,
        }
    }
}
