//! The controllability graph against the paper's claims (section III.C), checked by
//! computation, and its invariants.

use gridmap::dynamics::Coefficients;
use gridmap::equilibria::{Equilibrium, frac};
use gridmap::graph::{ControllabilityGraph, GraphSpec, Witness, paper_edges, vertex};
use gridmap::model::{ModeSet, Particle, Physics};
use gridmap::region::{Region, report};
use gridmap::units::Length;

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

fn region_report(g: &ControllabilityGraph, text: &str) -> gridmap::region::RegionReport {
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
                let x = gridmap::dynamics::position(*x0, mode, a.of_mode(mode)[i], t);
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

/// Not an assertion: the numbers for the report, printed with `--nocapture`.
#[test]
fn print_graph_numbers() {
    for n in [6, 8, 9, 12] {
        for (sw, paper) in [(false, false), (false, true), (true, false)] {
            let g = build(n, &[1, 2], sw, paper);
            let s = g.sccs();
            let quarter = region_report(&g, "quarter");
            let tri = region_report(&g, "triangle");
            eprintln!(
                "N={n} switching={sw} paper={paper}: V={} E={} SCC={} largest={} ties={} | quarter V={} sccs={} | triangle V={} sccs={}",
                g.vertices.len(),
                g.edges.len(),
                s.components.len(),
                s.largest(),
                g.near_ties,
                quarter.vertices,
                quarter.sccs,
                tri.vertices,
                tri.sccs
            );
        }
    }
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
    assert!(region_report(&g, "0<x1<1/2, 0<x2, x2<=x1").one_scc);
    assert!(region_report(&g, "0<x2<1/2, 0<x1, x1<x2").one_scc);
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
