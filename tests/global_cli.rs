//! The global-controllability commands, run as the real binary: bad input is refused with one
//! line and exit code 2 before any output is written; the machine-readable outputs keep their
//! keys; the figures are written.

mod common;

use common::{gridmap_bin as gridmap, gridmap_json as json};
use std::fs;

fn is_png(path: &std::path::Path) -> bool {
    fs::read(path).is_ok_and(|b| b.starts_with(b"\x89PNG\r\n\x1a\n") && b.len() > 10_000)
}

#[test]
fn bad_input_is_one_line_exit_2_and_no_file() {
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("out.png");
    let p = png.to_str().unwrap();
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (
            vec!["trajectory", "--from", "0.2,0.3", "--schedule", "0:1s", "-o", p],
            "unknown mode '0'",
        ),
        (
            vec!["trajectory", "--from", "0.2,0.3", "--schedule", "x:1s", "-o", p],
            "unknown mode 'x'",
        ),
        (
            vec!["trajectory", "--from", "0.2,0.3", "--schedule", "2000:1s", "-o", p],
            "unknown mode",
        ),
        (
            vec!["trajectory", "--from", "0.2,0.3", "--schedule", "1:-2s", "-o", p],
            "negative duration",
        ),
        (
            vec!["trajectory", "--from", "0.2,0.3", "--schedule", "1:2parsecs", "-o", p],
            "unknown unit",
        ),
        (
            vec!["trajectory", "--from", "0.2,0.3", "--schedule", "1", "-o", p],
            "MODE:DURATION",
        ),
        (
            vec!["trajectory", "--from", "0,0.5", "--schedule", "1:1s", "-o", p],
            "]0, 1[",
        ),
        (
            vec!["trajectory", "--from", "1.2,0.3", "--schedule", "1:1s", "-o", p],
            "]0, 1[",
        ),
        (
            vec!["trajectory", "--from", "900um,0.3", "--schedule", "1:1s", "-o", p],
            "]0, 1[",
        ),
        (
            vec!["trajectory", "--from", "0.2,a", "--schedule", "1:1s", "-o", p],
            "not a number or fraction",
        ),
        (
            vec![
                "trajectory",
                "--from",
                "0.2,0.3",
                "--schedule",
                "1:1s",
                "--contrast",
                "-0.1",
                "-o",
                p,
            ],
            "--contrast",
        ),
        (vec!["graph", "--modes", "0", "-o", p], "--modes"),
        (
            vec!["graph", "--modes", "300", "--particles", "3", "-o", p],
            "2038522500 vertices",
        ),
        (
            vec!["graph", "--modes", "9", "--region", "0<x1<", "-o", p],
            "--region '0<x1<'",
        ),
        (vec!["graph", "--modes", "9", "--region", "x1 x2", "-o", p], "--region"),
        (vec!["graph", "--modes", "5", "--paper-edges", "-o", p], "--paper-edges"),
        (
            vec!["graph", "--modes", "5", "--particles", "4", "-o", p],
            "--particles",
        ),
        (vec!["graph", "--modes", "5", "--radii", "1um", "-o", p], "--radii"),
        (
            vec!["graph", "--modes", "5", "--particles", "3", "-o", p],
            "two particles",
        ),
        (vec!["potential", "--mode", "0", "-o", p], "--mode"),
        (vec!["hull", "--at", "0.5", "--modes", "3,4", "-o", p], "--at"),
        (vec!["hull", "--at", "0.3,0.2", "--modes", "3,0", "-o", p], "--modes"),
        (vec!["authority", "--modes", "0", "-o", p], "--modes"),
        (vec!["authority", "--spacing", "0.1um", "-o", p], "--spacing"),
    ];
    for (args, want) in cases {
        let out = gridmap().args(&args).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{args:?}: {err}");
        assert!(err.starts_with("error: "), "{args:?}: {err}");
        assert!(err.contains(want), "{args:?}: wanted '{want}' in {err}");
        assert!(!png.exists(), "{args:?} wrote a file");
    }
    // The folder holds nothing at all: no temporary either.
    assert_eq!(fs::read_dir(dir.path()).unwrap().count(), 0);
}

#[test]
fn graph_json_has_the_promised_keys_and_the_papers_sizes() {
    let v = json(&["graph", "--modes", "12", "--region", "triangle", "--region", "x1=1/2"]);
    for key in [
        "vertices",
        "edges",
        "sccs",
        "largest_scc",
        "vertex_count",
        "edge_count",
        "scc_count",
        "regions",
    ] {
        assert!(v.get(key).is_some(), "missing {key}");
    }
    assert_eq!(v["vertex_count"], 613);
    assert_eq!(v["vertices"].as_array().unwrap().len(), 613);
    assert_eq!(
        v["edges"].as_array().unwrap().len() as u64,
        v["edge_count"].as_u64().unwrap()
    );
    let sccs = v["sccs"].as_array().unwrap();
    let members: u64 = sccs.iter().map(|s| s["members"].as_array().unwrap().len() as u64).sum();
    assert_eq!(members, 613);
    assert_eq!(sccs[0]["size"], v["largest_scc"]);
    assert_eq!(v["vertices"][0]["label"], "E1(1,1)");
    assert_eq!(v["vertices"][0]["x"], serde_json::json!(["1/2", "1/2"]));
    assert_eq!(v["edges"][0]["via"], "settle");
    assert_eq!(v["regions"][0]["one_scc"], true);
    assert_eq!(v["regions"][1]["invariant"], true);

    let s = json(&["graph", "--modes", "9", "--switching"]);
    assert_eq!(s["scc_count"], 9);
    assert!(s["edges"].as_array().unwrap().iter().any(|e| e["via"] == "switch"));
    let three = json(&["graph", "--modes", "4", "--particles", "3", "--switching"]);
    assert_eq!(three["vertices"][0]["x"].as_array().unwrap().len(), 3);
}

#[test]
fn trajectory_reaches_e3_1_2_when_switched_inside_r3_1_2() {
    // fig:u1,N3: find the window from the command's own report, then switch inside it.
    let v = json(&[
        "trajectory",
        "--from",
        "1/6,1/6",
        "--schedule",
        "1:until-settled",
        "--through",
        "3",
    ]);
    let passages = v["trajectories"][0]["segments"][0]["passages"].as_array().unwrap();
    let w = passages
        .iter()
        .find(|p| p["region"] == "R3(1,2)")
        .expect("passes R3(1,2)");
    let (a, b) = (w["enter_s"].as_f64().unwrap(), w["exit_s"].as_f64().unwrap());
    assert!(0.0 < a && a < b);
    let schedule = format!("1:{}s,3:until-settled", 0.5 * (a + b));
    let v = json(&["trajectory", "--from", "1/6,1/6", "--schedule", &schedule]);
    let last = &v["trajectories"][0]["final"];
    assert_eq!(last["exact"], serde_json::json!(["1/6", "1/2"]));
    // A start given in micrometres is the same exact fraction.
    let um = json(&["trajectory", "--from", "200um,600um", "--schedule", "1:1s"]);
    assert_eq!(um["trajectories"][0]["from_exact"], serde_json::json!(["1/4", "3/4"]));
}

#[test]
fn trajectory_csv_and_figures_are_written() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("t.csv");
    let png = dir.path().join("t.png");
    let out = gridmap()
        .args([
            "trajectory",
            "--from",
            "1/6,5/6",
            "--schedule",
            "2:until-settled,3:until-settled",
        ])
        .args([
            "--samples",
            "50",
            "--csv",
            csv.to_str().unwrap(),
            "-o",
            png.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(
        text.contains("E2(1,2)") && text.contains("final state") && text.contains("E3(1,3)"),
        "{text}"
    );
    let body = fs::read_to_string(&csv).unwrap();
    let mut lines = body.lines();
    assert_eq!(lines.next(), Some("trajectory,segment,mode,t_s,x1,x2,x1_um,x2_um"));
    assert_eq!(lines.count(), 100);
    assert!(is_png(&png));
    for (args, name) in [
        (vec!["potential", "--mode", "3"], "p.png"),
        (vec!["hull", "--at", "305um,120um", "--modes", "3,4"], "h.png"),
        (vec!["graph", "--modes", "6", "--switching"], "g.png"),
        (vec!["authority", "--modes", "3", "--spacing", "20um"], "a.png"),
    ] {
        let path = dir.path().join(name);
        gridmap().args(&args).arg("-o").arg(&path).assert().success();
        assert!(is_png(&path), "{args:?}");
    }
}

#[test]
fn hull_and_authority_agree_with_the_map() {
    let h = json(&["hull", "--at", "305um,120um", "--modes", "3,4"]);
    assert_eq!(h["panels"][0]["class"], "outside");
    assert_eq!(h["panels"][1]["class"], "interior");
    assert!(h["panels"][1]["authority_um_per_s"].as_f64().unwrap() > 0.0);
    assert_eq!(h["panels"][0]["authority_um_per_s"], 0.0);
    // On a degenerate line: no interior, whatever N.
    let d = json(&["hull", "--at", "1/2,1/3", "--modes", "9"]);
    assert_eq!(d["panels"][0]["class"], "degenerate");
    // Positive authority exactly on the map's strict-interior cells.
    let a = json(&["authority", "--modes", "5"]);
    let m = json(&["--modes", "5"]);
    assert_eq!(a["controllable"], m["interior"]);
    assert_eq!(a["points"], 25_281);
    let hist: u64 = a["histogram"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_u64().unwrap())
        .sum();
    assert_eq!(hist, a["controllable"].as_u64().unwrap());
    assert!(a["max_um_per_s"].as_f64().unwrap() >= a["p90_um_per_s"].as_f64().unwrap());
}
