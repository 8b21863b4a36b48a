//! `gridmap plan`: shortest-time schedules over the controllability graph, checked by running
//! them in closed form from the start (no snapping to the vertices), and the refusal of
//! targets no edge chain reaches.

#![allow(
    clippy::unwrap_used,
    reason = "test code: its helpers and per-backend bodies are not #[test] functions"
)]

mod common;

use common::{gridmap_bin as gridmap, gridmap_json as json};
use gridmap::analysis::graph::Sccs;
use gridmap::analysis::graph::{ControllabilityGraph, GraphSpec};
use gridmap::analysis::plan::{DEFAULT_TOLERANCE, Move, PlanError, Planner};
use gridmap::analysis::region::Region;
use gridmap::physics::dynamics::Coefficients;
use gridmap::physics::equilibria::{Equilibrium, Fraction, frac};
use gridmap::physics::model::{ModeSet, Physics};

/// G_N of the paper's two particles under the model's default physics, as `gridmap plan`
/// builds it, with its SCCs.
fn graph(n: u32, switching: bool) -> (ControllabilityGraph, Sccs, Coefficients) {
    let spec = GraphSpec {
        modes: n,
        particles: 2,
        switching,
        paper_edges: false,
    };
    let a = Coefficients::new(
        &Physics::with_defaults(2, n as usize).unwrap(),
        &ModeSet::first(n).unwrap(),
    );
    let g = ControllabilityGraph::build(spec, Some(&a)).unwrap();
    let sccs = g.sccs();
    (g, sccs, a)
}

fn planner(g: &(ControllabilityGraph, Sccs, Coefficients), tolerance: f64) -> Planner<'_> {
    Planner::new(&g.0, &g.1, &g.2, 800.0, tolerance)
}

const E3_11: [Fraction; 2] = [Fraction::new_raw(1, 6), Fraction::new_raw(1, 6)];

#[test]
fn n9_plans_to_every_lower_triangle_vertex_end_within_1e_9() {
    let g = graph(9, true);
    let triangle = Region::parse("triangle", 2).unwrap();
    let targets: Vec<&Equilibrium> = g.0.vertices.iter().filter(|v| triangle.contains(&v.0)).collect();
    assert!(targets.len() >= 20, "{}", targets.len());
    let planner = planner(&g, DEFAULT_TOLERANCE);
    for target in targets {
        let p = planner.plan(&E3_11, target, None).unwrap();
        let v = &p.verified;
        assert!(v.error < 1e-9, "{}: ends {:e} away", target.label(), v.error);
        assert!(v.reached && v.switches_inside, "{}: {v:?}", target.label());
        // Leaving the diagonal x1 = x2 takes a switching edge.
        assert!(p.hops.iter().any(|h| matches!(h.how, Move::Switch { .. })));
        let sum: f64 = p.schedule.iter().map(|s| s.duration_s).sum();
        assert!(
            (sum - p.total_time_s).abs() <= 1e-9 * sum,
            "{sum} vs {}",
            p.total_time_s
        );
        assert_eq!(p.schedule.last().unwrap().to, target.label());
    }
}

#[test]
fn the_looser_tolerance_ends_farther_away() {
    // Negative control for the 1e-9 check: the end error follows the per-hop tolerance.
    let g = graph(9, true);
    let target = Equilibrium::of_mode(6, &[3, 2]);
    let p = planner(&g, 1e-4).plan(&E3_11, &target, None).unwrap();
    assert!(p.verified.error > 1e-9, "{:e}", p.verified.error);
    assert!(p.verified.reached && p.verified.max_coordinate_error <= 2e-4);
    let tight = planner(&g, DEFAULT_TOLERANCE).plan(&E3_11, &target, None).unwrap();
    assert!(tight.total_time_s > p.total_time_s);
}

#[test]
fn more_edges_never_make_a_plan_slower() {
    // Inside the lower triangle (one SCC with Step-1 edges alone for N = 9) both graphs plan.
    let (g1, g2) = (graph(9, false), graph(9, true));
    let (step1, switching) = (planner(&g1, DEFAULT_TOLERANCE), planner(&g2, DEFAULT_TOLERANCE));
    let from = Equilibrium::of_mode(6, &[3, 1]);
    let triangle = Region::parse("triangle", 2).unwrap();
    let mut faster = 0;
    for target in g1.0.vertices.iter().filter(|v| triangle.contains(&v.0) && **v != from) {
        let a = step1.plan(&from.0, target, None).unwrap();
        let b = switching.plan(&from.0, target, None).unwrap();
        assert!(b.total_time_s <= a.total_time_s * (1.0 + 1e-12), "{}", target.label());
        assert!(a.verified.error < 1e-9 && b.verified.error < 1e-9);
        faster += usize::from(b.total_time_s < a.total_time_s * 0.999);
    }
    // Not vacuous: switching shortens some plans.
    assert!(faster > 0);
}

#[test]
fn across_the_middle_line_is_refused_naming_both_components() {
    let g = graph(9, true);
    // E6(3,5) = (5/12, 3/4): across x2 = 1/2 from E3(1,1).
    let across = planner(&g, DEFAULT_TOLERANCE).plan(&E3_11, &Equilibrium::of_mode(6, &[3, 5]), None);
    let Err(PlanError::Unreachable(why)) = across else {
        panic!("planned across x2 = 1/2");
    };
    assert_eq!(why.invariant.as_deref(), Some("x2 <= 1/2"));
    assert_ne!(why.from_sccs, vec![why.to_scc]);
    let text = why.to_string();
    for part in ["E3(1,1)", "E6(3,5)", "no trajectory crosses the line x2 = 1/2", "SCC"] {
        assert!(text.contains(part), "{text}");
    }
    // Without switching edges the diagonal itself is the wall (Step 1 keeps x1 = x2).
    let g1 = graph(9, false);
    let off_diagonal = planner(&g1, DEFAULT_TOLERANCE).plan(&E3_11, &Equilibrium::of_mode(6, &[3, 2]), None);
    let Err(PlanError::Unreachable(why)) = off_diagonal else {
        panic!("left the diagonal with Step-1 edges");
    };
    assert_eq!(why.invariant.as_deref(), Some("x1 = x2"), "{why}");
}

#[test]
fn a_start_off_the_vertices_settles_first() {
    let g = graph(9, false);
    let from = [frac(3, 10), frac(1, 5)];
    assert!(g.0.find(&Equilibrium(from.to_vec())).is_none());
    let p = planner(&g, DEFAULT_TOLERANCE)
        .plan(&from, &Equilibrium::of_mode(6, &[3, 2]), None)
        .unwrap();
    assert_eq!(p.schedule[0].from, "(3/10, 1/5)");
    assert!(p.verified.error < 1e-9);
}

#[test]
fn the_cli_plan_replays_through_trajectory() {
    let out = json(&["plan", "--from", "E3(1,1)", "--to", "E6(3,2)", "--switching"]);
    let v = &out["verified"];
    assert!(v["error"].as_f64().unwrap() < 1e-9, "{v}");
    assert!(
        out["replay"]
            .as_str()
            .unwrap()
            .starts_with("gridmap trajectory --from 1/6,1/6 --schedule ")
    );
    let schedule = out["trajectory_schedule"].as_str().unwrap();
    let t = json(&["trajectory", "--from", "1/6,1/6", "--schedule", schedule]);
    let end = &t["trajectories"][0]["final"]["x"];
    for i in 0..2 {
        let (a, b) = (end[i].as_f64().unwrap(), v["end"][i].as_f64().unwrap());
        assert!((a - b).abs() < 1e-15, "replay ends at {a}, plan at {b}");
    }
    assert!((t["trajectories"][0]["t_final_s"].as_f64().unwrap() - out["total_time_s"].as_f64().unwrap()).abs() < 1e-9);
}

#[test]
fn the_cli_refuses_across_x2_half_with_exit_1_and_one_line() {
    let out = gridmap()
        .args(["plan", "--from", "E3(1,1)", "--to", "E6(3,5)", "--switching"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.starts_with("error: no plan from E3(1,1) to E6(3,5)"), "{err}");
    assert!(err.contains("x2 = 1/2") && err.contains("SCC"), "{err}");
    assert!(out.stdout.is_empty());
    // Negative control: the mirror target below the line is planned.
    let ok = gridmap()
        .args(["plan", "--from", "E3(1,1)", "--to", "E6(3,2)", "--switching"])
        .output()
        .unwrap();
    assert!(ok.status.success(), "{}", String::from_utf8_lossy(&ok.stderr));
    let text = String::from_utf8_lossy(&ok.stdout);
    assert!(text.contains("replay: gridmap trajectory --from 1/6,1/6"), "{text}");
}

#[test]
fn the_cli_writes_the_figure_and_csv_and_refuses_bad_input() {
    let dir = tempfile::tempdir().unwrap();
    let (png, csv) = (dir.path().join("plan.png"), dir.path().join("plan.csv"));
    let ok = gridmap()
        .args(["plan", "--from", "100um,300um", "--to", "E6(3,2)", "--switching", "-o"])
        .arg(&png)
        .arg("--csv")
        .arg(&csv)
        .output()
        .unwrap();
    assert!(ok.status.success(), "{}", String::from_utf8_lossy(&ok.stderr));
    assert!(std::fs::read(&png).unwrap().starts_with(b"\x89PNG"));
    let table = std::fs::read_to_string(&csv).unwrap();
    assert!(
        table.starts_with("step,mode,duration_s,t_start_s,t_end_s,from,to\n1,"),
        "{table}"
    );
    for (args, code, says) in [
        (vec!["--to", "E12(1,1)"], 2, "--to"),
        (vec!["--to", "E6(3,7)"], 2, "--to"),
        (vec!["--to", "0.3,0.2"], 2, "not a vertex"),
        (vec!["--to", "E6(3,2)", "--first-mode", "12"], 2, "--first-mode"),
        (vec!["--to", "E6(3,2)", "--tolerance", "0"], 2, "--tolerance"),
    ] {
        let out = gridmap()
            .args(["plan", "--from", "E3(1,1)"])
            .args(&args)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(code), "{args:?}: {err}");
        assert!(err.contains(says) && err.lines().count() == 1, "{args:?}: {err}");
    }
    let out = gridmap()
        .args(["--backend", "gpu", "plan", "--from", "E3(1,1)", "--to", "E6(3,2)"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("no GPU kernel"));
    // (3/10, 1/5): 1/5 lies on a border of mode 5.
    let out = gridmap()
        .args(["plan", "--from", "0.3,0.2", "--to", "E6(3,2)", "--first-mode", "5"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("border of mode 5"));
}
