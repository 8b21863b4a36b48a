//! The controllability graph against the paper's claims (section III.C), checked by
//! computation, and its invariants.

#![allow(
    clippy::unwrap_used,
    reason = "test code: its helpers and per-backend bodies are not #[test] functions"
)]

use gridmap::analysis::graph::{ControllabilityGraph, GraphSpec, Witness, paper_edges, vertex};
use gridmap::analysis::region::{Region, report};
use gridmap::physics::dynamics::Coefficients;
use gridmap::physics::equilibria::{Equilibrium, frac};
use gridmap::physics::model::{ModeSet, Particle, Physics};
use gridmap::physics::units::Length;

fn physics(radii_um: &[i64], modes: u32) -> Physics {
    Physics {
        height: Length::from_um(800),
        viscosity: 0.89e-3,
        particles: radii_um
            .iter()
            .map(|&r| Particle {
                radius: Length::from_um(r),
                contrast: 0.17,
            })
            .collect(),
        energy: vec![10.0; modes as usize],
    }
}

fn build(n: u32, radii_um: &[i64], switching: bool, paper: bool) -> ControllabilityGraph {
    let spec = GraphSpec {
        modes: n,
        particles: radii_um.len(),
        switching,
        paper_edges: paper,
    };
    let modes = ModeSet::first(n).unwrap();
    let a = Coefficients::new(&physics(radii_um, n), &modes);
    ControllabilityGraph::build(spec, Some(&a)).unwrap()
}

fn region_report(g: &ControllabilityGraph, text: &str) -> gridmap::analysis::region::RegionReport {
    report(g, &g.sccs(), &Region::parse(text, g.spec.particles).unwrap())
}

#[test]
fn n9_lower_triangle_is_one_scc_without_switching_edges() {
    let g = build(9, &[1, 2], false, false);
    let r = region_report(&g, "0<x1<1/2, x2<x1");
    assert!(r.vertices > 10, "{r:?}");
    assert!(r.one_scc, "the paper's claim fails: {r:?}");
    // One mode fewer, it does not hold: the claim is about N = 9, not any N.
    let g8 = build(8, &[1, 2], false, false);
    assert!(!region_report(&g8, "triangle").one_scc);
}

#[test]
fn middle_lines_are_invariant_with_and_without_switching() {
    for n in [6, 8, 9, 12] {
        for (switching, paper) in [(false, false), (true, false), (false, true)] {
            let g = build(n, &[1, 2], switching, paper);
            for line in ["x1-half", "x2-half"] {
                let r = region_report(&g, line);
                assert!(r.vertices > 0);
                assert!(r.invariant, "N={n} switching={switching} paper={paper}: {r:?}");
            }
        }
    }
    // Three particles too.
    let g = build(5, &[1, 2, 3], true, false);
    assert!(region_report(&g, "x3-half").invariant);
}

#[test]
fn diagonal_is_invariant_exactly_when_the_coefficients_agree() {
    for n in [6, 9] {
        // Step 1 never leaves the diagonal, whatever the A_i.
        assert!(region_report(&build(n, &[1, 2], false, false), "diagonal").invariant);
        // A_1 = A_2: neither do the switching edges.
        assert!(region_report(&build(n, &[2, 2], true, false), "diagonal").invariant);
        // A_1 != A_2: switching edges leave it (fig:u1,N3) — the negative control.
        let r = region_report(&build(n, &[1, 2], true, false), "diagonal");
        assert!(!r.invariant && r.edges_leaving > 0, "{r:?}");
    }
    // Three particles with equal radii keep their diagonal too.
    assert!(region_report(&build(4, &[1, 1, 1], true, false), "diagonal").invariant);
}

#[test]
fn switching_edges_contain_step_one_and_the_papers_hand_added_edges() {
    for n in [6, 8, 9, 12] {
        let plain = build(n, &[1, 2], false, false);
        let switching = build(n, &[1, 2], true, false);
        let set: std::collections::HashSet<(usize, usize)> = switching.edges.iter().map(|e| (e.from, e.to)).collect();
        assert!(plain.edges.iter().all(|e| set.contains(&(e.from, e.to))));
        assert!(switching.edges.len() > plain.edges.len());
        for (p, q) in paper_edges() {
            let (p, q) = (switching.find(&p).unwrap(), switching.find(&q).unwrap());
            assert!(set.contains(&(p, q)), "N={n}: paper edge {p} -> {q} missing");
        }
    }
    // The hand-added edges E_3(1,1) -> E_3(1,2) and E_6(3,3) -> E_6(3,2) are not Step 1 edges.
    let plain = build(9, &[1, 2], false, false);
    let e = |k, c: &[u32]| vertex(&plain, k, c).unwrap();
    assert!(!plain.has_edge(e(3, &[1, 1]), e(3, &[1, 2])));
    assert!(!plain.has_edge(e(6, &[3, 3]), e(6, &[3, 2])));
    // ... and the other two are.
    assert!(plain.has_edge(e(3, &[1, 2]), e(1, &[1, 1])));
    assert!(plain.has_edge(e(6, &[3, 2]), e(2, &[1, 1])));
}

#[test]
fn switching_witness_windows_are_real_passages() {
    let g = build(9, &[1, 2], true, false);
    let modes = ModeSet::first(9).unwrap();
    let a = Coefficients::new(&physics(&[1, 2], 9), &modes);
    let mut checked = 0;
    for e in &g.edges {
        if let Witness::Switch {
            mode,
            switch_to,
            enter_s,
            exit_s,
        } = e.witness
        {
            // Mid-window, the state under `mode` lies in the open cube R_{switch_to}(to).
            let t = match exit_s {
                Some(x) => 0.5 * (enter_s + x),
                None => enter_s * 2.0 + 1.0,
            };
            let from = &g.vertices[e.from];
            let to = g.vertices[e.to].as_f64();
            let k = switch_to as f64;
            for (i, x0) in from.as_f64().iter().enumerate() {
                let x = gridmap::physics::dynamics::position(*x0, mode, a.of_mode(mode)[i], t);
                let cell = (to[i] * k).floor();
                assert!(x * k > cell && x * k < cell + 1.0, "{e:?}: x{i} = {x}");
            }
            checked += 1;
        }
    }
    assert!(checked > 100);
}

#[test]
fn graph_is_symmetric_under_reflection() {
    // Lemma 2: x_i -> 1 - x_i maps trajectories, cubes and so edges onto each other.
    for switching in [false, true] {
        let g = build(8, &[1, 2], switching, false);
        let set: std::collections::HashSet<(usize, usize)> = g.edges.iter().map(|e| (e.from, e.to)).collect();
        let mirror = |v: usize, axis: usize| {
            let mut x = g.vertices[v].0.clone();
            x[axis] = frac(1, 1) - x[axis];
            g.find(&Equilibrium(x)).unwrap()
        };
        for axis in 0..2 {
            for &(p, q) in &set {
                assert!(set.contains(&(mirror(p, axis), mirror(q, axis))));
            }
        }
    }
}

#[test]
fn sizes_and_refusals() {
    let g = build(12, &[1, 2], false, false);
    assert_eq!(g.vertices.len(), 613);
    let s = g.sccs();
    assert_eq!(s.components.iter().map(Vec::len).sum::<usize>(), 613);
    let spec = GraphSpec {
        modes: 200,
        particles: 3,
        switching: false,
        paper_edges: false,
    };
    assert!(spec.check_size().unwrap_err().to_string().contains("404010000"));
    let spec = GraphSpec {
        modes: 5,
        particles: 2,
        switching: false,
        paper_edges: true,
    };
    assert!(spec.check_size().is_err());
}

/// 2 lcm(1..=n): every coordinate of `E^n` is an integer over it.
fn common_denominator(n: u32) -> u64 {
    let gcd = |mut a: u64, mut b: u64| {
        while b != 0 {
            (a, b) = (b, a % b);
        }
        a
    };
    2 * (1..=n as u64).fold(1, |l, k| l / gcd(l, k) * k)
}

/// `E^N` counted here, in integers over `common_denominator(N)`: the distinct points
/// `((2 i_1 - 1) / (2k), ..., (2 i_n - 1) / (2k))` for k <= N. Nothing of `equilibria.rs`.
fn vertices_by_integers(n: u32, particles: usize) -> std::collections::HashSet<Vec<u64>> {
    let d = common_denominator(n);
    let mut set = std::collections::HashSet::new();
    for k in 1..=n as u64 {
        for flat in 0..k.pow(particles as u32) {
            // The cells (i_1, ..., i_n) in 1..=k, as the digits of `flat` in base k.
            let point = (0..particles as u32).map(|j| {
                let i = flat / k.pow(j) % k + 1;
                (2 * i - 1) * d / (2 * k)
            });
            set.insert(point.collect::<Vec<u64>>());
        }
    }
    set
}

/// Step 1 edges counted here: p -> q when p lies in the open cube R_k(q), k <= N, q != p.
fn step_one_edges_by_integers(n: u32, particles: usize) -> usize {
    let d = common_denominator(n);
    let mut edges = std::collections::HashSet::new();
    for p in vertices_by_integers(n, particles) {
        for k in 1..=n as u64 {
            // Coordinate x = c / d lies strictly inside cell i of mode k iff c k is no multiple of d.
            if p.iter().any(|&c| (c * k) % d == 0) {
                continue;
            }
            let q: Vec<u64> = p.iter().map(|&c| (2 * (c * k / d) + 1) * d / (2 * k)).collect();
            if q != p {
                edges.insert((p.clone(), q));
            }
        }
    }
    edges.len()
}

/// The SCCs by brute force: the reachability closure of the program's edges (a breadth-first
/// search from every vertex), then v ~ w iff each reaches the other. Sorted, for comparison.
fn sccs_by_closure(g: &ControllabilityGraph) -> Vec<Vec<usize>> {
    let v = g.vertices.len();
    let mut out: Vec<Vec<usize>> = vec![Vec::new(); v];
    for e in &g.edges {
        out[e.from].push(e.to);
    }
    let reach: Vec<Vec<bool>> = (0..v)
        .map(|s| {
            let mut seen = vec![false; v];
            seen[s] = true;
            let mut stack = vec![s];
            while let Some(x) = stack.pop() {
                for &y in &out[x] {
                    if !seen[y] {
                        seen[y] = true;
                        stack.push(y);
                    }
                }
            }
            seen
        })
        .collect();
    let mut done = vec![false; v];
    let mut comps = Vec::new();
    for s in 0..v {
        if !done[s] {
            let c: Vec<usize> = (0..v).filter(|&w| reach[s][w] && reach[w][s]).collect();
            for &w in &c {
                done[w] = true;
            }
            comps.push(c);
        }
    }
    comps.sort();
    comps
}

fn sorted_components(g: &ControllabilityGraph) -> Vec<Vec<usize>> {
    let mut c: Vec<Vec<usize>> = g
        .sccs()
        .components
        .into_iter()
        .map(|mut c| {
            c.sort_unstable();
            c
        })
        .collect();
    c.sort();
    c
}

#[test]
fn graph_table_of_the_readme() {
    // docs/steering.md's table: N, vertices, then (edges, SCCs, largest SCC) for Step 1, with the
    // paper's four edges, and with every switching edge. The vertex and Step 1 edge counts are
    // computed independently here (integers); the SCCs against a brute-force closure of the
    // program's edges; the edge counts with switching or paper edges are the program's own
    // output (a regression guard: tests/graph.rs checks every switching window separately).
    let table = [
        (6, 85, [(340, 29, 8), (342, 28, 9), (944, 9, 18)]),
        (8, 197, [(1_156, 41, 15), (1_158, 39, 27), (4_312, 9, 43)]),
        (9, 269, [(1_820, 17, 20), (1_822, 16, 38), (7_532, 9, 58)]),
        (12, 613, [(5_732, 17, 54), (5_734, 16, 85), (32_316, 9, 139)]),
    ];
    for (n, vertices, rows) in table {
        assert_eq!(vertices_by_integers(n, 2).len(), vertices, "N = {n}: |E^N| by integers");
        assert_eq!(
            step_one_edges_by_integers(n, 2),
            rows[0].0,
            "N = {n}: Step 1 edges by integers"
        );
        for ((switching, paper), (edges, sccs, largest)) in
            [(false, false), (false, true), (true, false)].into_iter().zip(rows)
        {
            let g = build(n, &[1, 2], switching, paper);
            let s = g.sccs();
            let got = (g.vertices.len(), g.edges.len(), s.components.len(), s.largest());
            assert_eq!(
                got,
                (vertices, edges, sccs, largest),
                "N = {n} switching {switching} paper {paper}"
            );
            assert_eq!(sorted_components(&g), sccs_by_closure(&g), "N = {n}: Tarjan vs closure");
        }
    }
    // Negative control: removing one edge of a cycle must show in the comparison (some edge
    // inside an SCC is not redundant).
    let g = build(6, &[1, 2], false, false);
    let tarjan = sorted_components(&g);
    let of = g.sccs().of_vertex;
    let changed = (0..g.edges.len())
        .filter(|&i| of[g.edges[i].from] == of[g.edges[i].to])
        .any(|i| {
            let mut cut = g.clone();
            cut.edges.remove(i);
            sccs_by_closure(&cut) != tarjan
        });
    assert!(changed, "no single edge removal changes the SCCs");
}

#[test]
fn three_particle_graph_numbers() {
    // docs/steering.md: three particles, N = 9 (radii 1, 2, 1.5 um): 1,987 vertices; Step 1 13,352
    // edges, 267 SCCs; with switching 83,416 edges and 27 SCCs, the eight open octants of 198
    // vertices each and the pieces of the planes x_i = 1/2.
    assert_eq!(vertices_by_integers(9, 3).len(), 1_987);
    assert_eq!(step_one_edges_by_integers(9, 3), 13_352);
    let mut physics = physics(&[1, 2, 1], 9);
    physics.particles[2].radius = Length::parse("1.5um").unwrap();
    let a = Coefficients::new(&physics, &ModeSet::first(9).unwrap());
    let spec = |switching| GraphSpec {
        modes: 9,
        particles: 3,
        switching,
        paper_edges: false,
    };
    let plain = ControllabilityGraph::build(spec(false), Some(&a)).unwrap();
    assert_eq!((plain.vertices.len(), plain.edges.len()), (1_987, 13_352));
    assert_eq!(plain.sccs().components.len(), 267);
    assert_eq!(sorted_components(&plain), sccs_by_closure(&plain));
    let sw = ControllabilityGraph::build(spec(true), Some(&a)).unwrap();
    // The switching edge count is the program's own output (a regression guard).
    assert_eq!(sw.edges.len(), 83_416);
    let comps = sorted_components(&sw);
    assert_eq!(comps, sccs_by_closure(&sw));
    assert_eq!(comps.len(), 27);
    let octants: Vec<&Vec<usize>> = comps.iter().filter(|c| c.len() == 198).collect();
    assert_eq!(octants.len(), 8);
    let half = frac(1, 2);
    for c in octants {
        // One open octant: no vertex on a plane x_i = 1/2, every coordinate on one side.
        let side = |v: usize| g_side(&sw, v, half);
        assert!(c.iter().all(|&v| !sw.vertices[v].0.contains(&half)));
        assert!(c.iter().all(|&v| side(v) == side(c[0])));
    }
    // The other 19 components are the vertices on the planes.
    let rest: usize = comps.iter().filter(|c| c.len() != 198).map(Vec::len).sum();
    assert_eq!(rest, 1_987 - 8 * 198);
}

fn g_side(g: &ControllabilityGraph, v: usize, half: gridmap::physics::equilibria::Fraction) -> Vec<bool> {
    g.vertices[v].0.iter().map(|&x| x < half).collect()
}

#[test]
fn triangle_claim_by_mode_count_and_scc_counts() {
    // docs/steering.md: the N = 9 claim (one SCC) fails for N = 8, where the triangle's vertices
    // fall in 4 SCCs, and holds again for N = 12; the SCC count of the whole graph goes 29, 41,
    // 17, 17 for N = 6, 8, 9, 12 (Step 1), here by the brute-force closure.
    let tri = |n| region_report(&build(n, &[1, 2], false, false), "triangle");
    assert_eq!(tri(8).sccs, 4, "{:?}", tri(8));
    assert!(!tri(8).one_scc);
    assert!(tri(9).one_scc && tri(12).one_scc);
    assert_eq!(tri(9).vertices, 20);
    let counts: Vec<usize> = [6, 8, 9, 12]
        .iter()
        .map(|&n| sccs_by_closure(&build(n, &[1, 2], false, false)).len())
        .collect();
    assert_eq!(counts, [29, 41, 17, 17]);
}

#[test]
fn the_papers_four_edges_join_the_diagonal_to_one_triangle_only() {
    // The paper: with E_3(1,1) -> E_3(1,2), E_3(1,2) -> E_1(1,1), E_6(3,3) -> E_6(3,2) and
    // E_6(3,2) -> E_2(1,1) added, "the graph becomes strongly connected" in ]0,1/2[^2. By
    // computation it does not: E_3(1,2) = (1/6, 1/2) lies on the invariant line x2 = 1/2, so
    // only the E_6 pair links the diagonal, and only to the lower triangle.
    let g = build(9, &[1, 2], false, true);
    let quarter = region_report(&g, "quarter");
    assert_eq!((quarter.vertices, quarter.sccs), (58, 2), "{quarter:?}");
    let lower = region_report(&g, "0<x1<1/2, 0<x2, x2<=x1");
    let upper = region_report(&g, "0<x2<1/2, 0<x1, x1<x2");
    assert!(lower.one_scc && upper.one_scc);
    // docs/steering.md: {x2 <= x1} holds 38 of them, {x2 > x1} 20.
    assert_eq!((lower.vertices, upper.vertices), (38, 20));
    assert!(!region_report(&g, "0<x2<1/2, 0<x1, x1<=x2").one_scc);
    // With every switching edge the quarter is one SCC, and G_9 falls into 9 SCCs: the four
    // open quarters, the four half-lines x_i = 1/2 and the centre.
    let s = build(9, &[1, 2], true, false);
    assert!(region_report(&s, "quarter").one_scc);
    let sizes: Vec<usize> = s.sccs().components.iter().map(Vec::len).collect();
    assert_eq!(sizes, [58, 58, 58, 58, 9, 9, 9, 9, 1]);
    for half in ["x1-half", "x2-half"] {
        assert_eq!(region_report(&s, half).sccs, 3); // two half-lines and the centre
    }
}
