//! Steering (issue 15): the LP policy against clarabel, the closed loop's claims (reached,
//! not reachable, replay), mixing limits, the trials' R against the sweep's, shard merging,
//! and the controller's protocol.

#![allow(
    clippy::unwrap_used,
    reason = "test code: its helpers and per-backend bodies are not #[test] functions"
)]

use assert_cmd::Command;
use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettingsBuilder, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus, ZeroConeT};
use gridmap::physics::model::{ModeSet, Physics};
use gridmap::physics::sampling::stream;
use gridmap::steer::Model;
use gridmap::steer::lp::{Workspace, fastest_toward};
use gridmap::steer::policy::{Controller, Policy};
use gridmap::steer::simulate::{Mixing, Noise, Setup, run};
use gridmap::steer::timing::Timing;
use rand::RngExt;
use serde_json::Value;

fn gridmap() -> Command {
    Command::cargo_bin("gridmap").unwrap()
}

fn json_of(args: &[&str]) -> Value {
    let out = gridmap().args(args).output().unwrap();
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

/// `steer --json`'s report, whether or not the target was reached: exit 0 when it was, 1
/// when not (issue 27).
fn steer_json(args: &[&str]) -> Value {
    let out = gridmap().args(args).output().unwrap();
    let v: Value = serde_json::from_slice(&out.stdout)
        .unwrap_or_else(|e| panic!("{args:?}: {e}: {}", String::from_utf8_lossy(&out.stderr)));
    let want = if v["reached"] == true { 0 } else { 1 };
    assert_eq!(
        out.status.code(),
        Some(want),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    v
}

/// clarabel's `max s subject to F w = s d, sum w = 1, w >= 0` (s free): the optimum s, or
/// `None` where it reports the problem infeasible.
fn clarabel_speed(f: &[f64], dims: usize, n: usize, d: &[f64]) -> Option<f64> {
    // x = (w_1..w_n, s).
    let mut rows: Vec<Vec<f64>> = Vec::new();
    for i in 0..dims {
        rows.push((0..n).map(|j| f[j * dims + i]).chain([-d[i]]).collect());
    }
    rows.push((0..n).map(|_| 1.0).chain([0.0]).collect());
    for j in 0..n {
        rows.push((0..=n).map(|k| if k == j { -1.0 } else { 0.0 }).collect());
    }
    let a = CscMatrix::from(rows.iter());
    let mut b = vec![0.0; dims + 1 + n];
    b[dims] = 1.0;
    let q: Vec<f64> = (0..=n).map(|k| if k == n { -1.0 } else { 0.0 }).collect();
    let p = CscMatrix::<f64>::zeros((n + 1, n + 1));
    let cones = [ZeroConeT(dims + 1), NonnegativeConeT(n)];
    let settings = DefaultSettingsBuilder::default().verbose(false).build().unwrap();
    let mut solver = DefaultSolver::new(&p, &q, &a, &b, &cones, settings).unwrap();
    solver.solve();
    match solver.solution.status {
        SolverStatus::Solved | SolverStatus::AlmostSolved => Some(solver.solution.x[n]),
        SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => None,
        other => panic!("clarabel failed: {other:?}"),
    }
}

#[test]
fn the_lp_policy_finds_clarabels_fastest_mix() {
    let mut ws = Workspace::new();
    let (mut agree, mut none_both, mut skipped) = (0, 0, 0);
    for k in 0..600u64 {
        let mut rng = stream(7, 900, 0, k);
        let dims = 2 + (k % 5) as usize;
        let n = dims + (rng.random::<u64>() % 14) as usize;
        let f: Vec<f64> = (0..n * dims).map(|_| rng.random::<f64>() * 2.0 - 1.0).collect();
        let d: Vec<f64> = (0..dims).map(|_| rng.random::<f64>() * 2.0 - 1.0).collect();
        let len = d.iter().map(|x| x * x).sum::<f64>().sqrt();
        let d: Vec<f64> = d.iter().map(|x| x / len).collect();
        let ours = fastest_toward(&f, dims, n, &d, &mut ws);
        let theirs = clarabel_speed(&f, dims, n, &d);
        match (ours, theirs) {
            (Some(mix), Some(s)) if s > 1e-6 => {
                assert!(
                    (mix.speed_um_s - s).abs() <= 1e-6 * s.max(1.0),
                    "case {k}: {} vs {s}",
                    mix.speed_um_s
                );
                // The weights are a mix that moves exactly along d at that speed.
                let total: f64 = mix.weights.iter().sum();
                assert!((total - 1.0).abs() < 1e-9 && mix.weights.iter().all(|&w| w >= 0.0));
                for i in 0..dims {
                    let v: f64 = (0..n).map(|j| mix.weights[j] * f[j * dims + i]).sum();
                    assert!((v - mix.speed_um_s * d[i]).abs() < 1e-9, "case {k}");
                }
                agree += 1;
            }
            (None, None) => none_both += 1,
            (None, Some(s)) if s < -1e-6 => none_both += 1,
            (_, Some(s)) if s.abs() <= 1e-6 => skipped += 1,
            (ours, theirs) => panic!("case {k}: ours {ours:?}, clarabel {theirs:?}"),
        }
    }
    // Both kinds occur, so the comparison is not vacuous on either side.
    assert!(
        agree > 200 && none_both > 50,
        "agree {agree}, neither {none_both}, skipped {skipped}"
    );
}

#[test]
fn a_mix_scaled_away_from_the_optimum_is_told_apart_by_the_oracle() {
    // Negative control: the comparison above would catch a speed 1 % off.
    let f = [1.0, 0.2, -0.9, 0.4, 0.1, -1.0, 0.3, 0.8];
    let d = [0.6, 0.8];
    let s = clarabel_speed(&f, 2, 4, &d).unwrap();
    let ours = fastest_toward(&f, 2, 4, &d, &mut Workspace::new()).unwrap().speed_um_s;
    assert!((ours - s).abs() <= 1e-6 * s);
    assert!((1.01 * ours - s).abs() > 1e-6 * s);
}

fn paper_model(n: u32) -> Model {
    Model::ideal(
        &Physics::with_defaults(2, n as usize).unwrap(),
        &ModeSet::first(n).unwrap(),
    )
}

fn quiet(mixing: Mixing, step: f64, substep: f64, timeout: f64) -> Setup {
    Setup {
        timing: Timing::fixed(step, substep),
        mixing,
        tolerance_um: 5.0,
        timeout_s: timeout,
        noise: Noise::default(),
    }
}

#[test]
fn multiplexing_converges_to_the_continuous_mix_as_the_substep_shrinks() {
    let model = paper_model(5);
    let (from, to) = ([100.0, 300.0], [300.0, 200.0]);
    let one_step = |mixing, substep| {
        let mut c = Controller::new(model.clone(), Policy::Lp, Timing::fixed(0.2, 0.02));
        let mut rng = stream(1, 0, 0, 0);
        run(
            &mut c,
            &model,
            &quiet(mixing, 0.2, substep, 0.2),
            &from,
            &to,
            &mut rng,
            false,
        )
        .end_um
    };
    let continuous = one_step(Mixing::Continuous, 0.2);
    let errors: Vec<f64> = [0.2, 0.02, 0.002, 0.0002]
        .iter()
        .map(|&sub| {
            let x = one_step(Mixing::Multiplex, sub);
            (0..2).map(|i| (x[i] - continuous[i]).abs()).fold(0.0, f64::max)
        })
        .collect();
    // The state moved (so the comparison is not of two standing states) ...
    assert!((continuous[0] - from[0]).abs() > 1.0, "{continuous:?}");
    // ... and each tenfold finer sub-step brings the multiplexed state nearer.
    for w in errors.windows(2) {
        assert!(w[1] < w[0], "{errors:?}");
    }
    assert!(errors[3] < 0.05 && errors[0] > 10.0 * errors[3], "{errors:?}");
}

#[test]
fn the_paper_defaults_reach_a_reachable_target_and_the_path_replays() {
    let v = json_of(&[
        "steer",
        "--from",
        "100um,300um",
        "--to",
        "300um,200um",
        "--modes",
        "5",
        "--json",
    ]);
    assert_eq!(v["reached"], true, "{v}");
    assert!(v["end_error_um"].as_f64().unwrap() <= 5.0);
    assert!(v["unreachable"].as_array().unwrap().is_empty());
    // Replay the modes played through `gridmap trajectory` (its own closed-form code path, in
    // scaled coordinates, with each run of a mode in one piece). Rounding differs between the
    // two, and the flow near a cell border stretches it (about 5e-5 um after 54 s here), so
    // the states agree to a nanometre, not to the last bit.
    let replay = v["replay"].as_str().unwrap();
    let t = json_of(&["trajectory", "--from", "100um,300um", "--schedule", replay, "--json"]);
    let end = &t["trajectories"][0]["final"]["x"];
    for i in 0..2 {
        let ours = v["end_um"][i].as_f64().unwrap();
        let theirs = end[i].as_f64().unwrap() * 800.0;
        assert!((ours - theirs).abs() < 1e-3, "particle {i}: {ours} vs {theirs}");
    }
    // Negative control: the schedule without its last five runs ends farther off than the
    // tolerance above. (Not its first: the flows contract, so that a start 20 ms early is
    // forgotten to 2e-5 um by the end.)
    let runs: Vec<&str> = replay.split(',').collect();
    let rest = runs[..runs.len() - 5].join(",");
    let t = json_of(&["trajectory", "--from", "100um,300um", "--schedule", &rest, "--json"]);
    let moved = (0..2)
        .map(|i| {
            (v["end_um"][i].as_f64().unwrap() - t["trajectories"][0]["final"]["x"][i].as_f64().unwrap() * 800.0).abs()
        })
        .fold(0.0, f64::max);
    assert!(moved > 1e-3, "{moved}");
}

#[test]
fn a_target_across_the_middle_is_not_claimed_reached() {
    // The issue's own example: particle 1 from 100 um to 500 um crosses H/2 = 400 um, a node
    // of every mode; and the x2 = 1/2 case. Noise off: no controller gets there.
    for (from, to, particle) in [("100um,300um", "500um,200um", 1), ("100um,300um", "100um,500um", 2)] {
        for policy in ["lp", "greedy"] {
            let v = steer_json(&[
                "steer",
                "--from",
                from,
                "--to",
                to,
                "--modes",
                "5",
                "--policy",
                policy,
                "--timeout",
                "60s",
                "--json",
            ]);
            assert_eq!(v["reached"], false, "{from} -> {to}, {policy}: {v}");
            let why = v["unreachable"][0].as_str().unwrap();
            assert!(why.contains(&format!("particle {particle} must cross 400 um")), "{why}");
        }
    }
}

#[test]
fn greedy_either_reaches_or_says_it_is_stuck_and_the_csv_has_every_step() {
    // Greedy plays whole steps of one mode: it can stop short where no single mode's step
    // lands nearer. Then it must say so, not claim success.
    let g = steer_json(&[
        "steer",
        "--from",
        "100um,300um",
        "--to",
        "300um,200um",
        "--policy",
        "greedy",
        "--json",
    ]);
    let err = g["end_error_um"].as_f64().unwrap();
    match g["ending"].as_str().unwrap() {
        "reached" => assert!(err <= 5.0),
        "stuck" | "timeout" => assert!(err > 5.0 && g["reached"] == false, "{g}"),
        other => panic!("{other}"),
    }
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("steps.csv");
    let v = json_of(&[
        "steer",
        "--from",
        "100um,300um",
        "--to",
        "300um,200um",
        "--csv",
        csv.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(v["reached"], true, "{v}");
    let text = std::fs::read_to_string(&csv).unwrap();
    let rows = text.lines().count();
    // A header, one row per control step, the end row.
    assert_eq!(rows as u64, v["steps"].as_u64().unwrap() + 2);
    assert!(
        text.lines()
            .next()
            .unwrap()
            .starts_with("step,t_s,x1_um,x2_um,seen1_um")
    );
}

#[test]
fn brownian_runs_are_deterministic_for_a_seed_and_differ_across_seeds() {
    let args = |seed: &'static str| {
        json_of(&[
            "steer",
            "--from",
            "100um,300um",
            "--to",
            "300um,200um",
            "--brownian",
            "on",
            "--tracking-noise",
            "0.5um",
            "--seed",
            seed,
            "--json",
        ])
    };
    let (a, b, c) = (args("3"), args("3"), args("4"));
    assert_eq!(a["end_um"], b["end_um"]);
    assert_ne!(a["end_um"], c["end_um"]);
}

#[test]
fn trials_measure_r_on_the_sweeps_positions_and_shards_merge_exactly() {
    let dir = tempfile::tempdir().unwrap();
    let base = [
        "steer",
        "--trials",
        "60",
        "--particles",
        "2",
        "--modes",
        "3-5",
        "--policy",
        "lp,greedy",
        "--timeout",
        "120s",
    ];
    let whole = json_of(&[&base[..], &["--json"]].concat());
    let cells = whole["cells"].as_array().unwrap();
    assert_eq!(cells.len(), 6);
    // R is the sweep's controllable share on the same positions (continuous, same seed).
    let part = dir.path().join("sweep.json");
    let out = gridmap()
        .args([
            "sweep",
            "--particles",
            "2",
            "--modes",
            "3-5",
            "--samples",
            "60",
            "--positions",
            "continuous",
        ])
        .args(["--shard", "1/1", "-o", part.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let sweep: Value = serde_json::from_str(&std::fs::read_to_string(&part).unwrap()).unwrap();
    let counts = sweep["counts"].as_array().unwrap();
    for cell in cells.iter().filter(|c| c["policy"] == "lp") {
        let n = cell["modes"].as_u64().unwrap();
        // Rows are (particles, modes, samples, controllable).
        let row = counts.iter().find(|r| r[1].as_u64() == Some(n)).unwrap();
        assert_eq!(cell["controllable_starts"], row[3], "N = {n}: {row}");
    }
    // Two parts merge into the unsharded counts.
    let mut parts = Vec::new();
    for k in ["1/2", "2/2"] {
        let path = dir.path().join(format!("part{}.json", &k[..1]));
        let out = gridmap()
            .args(base)
            .args(["--shard", k, "-o", path.to_str().unwrap()])
            .output()
            .unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        parts.push(path);
    }
    let merged = dir.path().join("merged.json");
    let out = gridmap()
        .arg("merge")
        .args(&parts)
        .args(["-o", merged.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    // Byte for byte what the unsharded study prints with --json.
    let m: Value = serde_json::from_str(&std::fs::read_to_string(&merged).unwrap()).unwrap();
    assert_eq!(m, whole);
    // Negative control: the comparison sees another seed.
    let other = json_of(&[&base[..], &["--seed", "2", "--json"]].concat());
    assert_ne!(other, whole);
    // A part given twice is refused.
    let out = gridmap()
        .arg("merge")
        .args([&parts[0], &parts[0]])
        .args(["-o", merged.to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn the_controller_answers_every_line_and_keeps_serving_after_bad_ones() {
    let input = [
        r#"{"positions_um": [100, 300], "targets_um": [300, 200], "id": 1}"#,
        "garbage",
        r#"{"positions_um": [100], "targets_um": [300, 200]}"#,
        "",
        r#"{"positions_um": [100, 300], "targets_um": [300, 200], "policy": "greedy", "modes": 3}"#,
        r#"{"positions_um": [100, 300], "targets_um": [300, 900]}"#,
        r#"{"positions_um": [100, 300], "targets_um": [300, 200]}"#,
    ]
    .join("\n")
        + "\n";
    let out = gridmap()
        .args(["controller", "--modes", "5"])
        .write_stdin(input)
        .output()
        .unwrap();
    assert!(out.status.success());
    let replies: Vec<Value> = String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(replies.len(), 7);
    let errors: Vec<bool> = replies.iter().map(|r| r.get("error").is_some()).collect();
    assert_eq!(errors, [false, true, true, true, false, true, false]);
    assert_eq!(replies[0]["id"], 1);
    // (100, 300) um is a node of mode 4 for both particles: `hull` says boundary (issue 27;
    // this line said controllable while the rounding noise of sin(pi) counted as a vector).
    assert_eq!(replies[0]["class"], "boundary");
    assert_eq!(replies[0]["controllable"], false);
    assert!(replies[0]["mode"].as_u64().is_some_and(|u| (1..=5).contains(&u)));
    assert_eq!(replies[4]["weights"].as_array().unwrap().len(), 3);
    assert!(replies[5]["error"].as_str().unwrap().contains("targets_um"));
}

fn python_track_loop(extra: &[&str]) -> Value {
    let bin = assert_cmd::cargo::cargo_bin("gridmap");
    let out = std::process::Command::new("python3")
        .arg(concat!(env!("CARGO_MANIFEST_DIR"), "/examples/track_loop.py"))
        .args(["--gridmap", bin.to_str().unwrap()])
        .args(extra)
        .output()
        .expect("python3 runs the shipped client");
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{text}\n{}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_str(text.trim()).unwrap()
}

#[test]
fn the_python_tracking_loop_runs_ten_thousand_requests_without_an_error() {
    let s = python_track_loop(&["--requests", "10000", "--malformed", "100"]);
    assert_eq!(s["good_request_errors"], 0, "{s}");
    assert_eq!(s["malformed_answered_with_error"], 100, "{s}");
    assert!(s["targets_reached"].as_u64().unwrap() > 0, "{s}");
}

#[test]
fn the_tracking_loop_over_loopback_tcp() {
    // Loopback only, one connection, a bounded number of requests.
    let s = python_track_loop(&["--tcp", "--requests", "500", "--malformed", "10"]);
    assert_eq!(s["transport"], "tcp");
    assert_eq!(s["good_request_errors"], 0, "{s}");
    assert_eq!(s["malformed_answered_with_error"], 10, "{s}");
}

#[test]
fn the_recorded_schedule_replays_to_the_same_end_state_in_the_library() {
    let model = paper_model(5);
    let mut c = Controller::new(model.clone(), Policy::Lp, Timing::fixed(0.2, 0.02));
    let mut rng = stream(1, 0, 0, 0);
    let r = run(
        &mut c,
        &model,
        &quiet(Mixing::Multiplex, 0.2, 0.02, 600.0),
        &[100.0, 300.0],
        &[300.0, 200.0],
        &mut rng,
        true,
    );
    assert!(r.reached);
    // Sub-step by sub-step, bit for bit.
    let played: Vec<(u32, f64)> = r.steps.iter().flat_map(|s| s.played.iter().copied()).collect();
    assert_eq!(gridmap::steer::simulate::replay(&model, &r.from_um, &played), r.end_um);
    // The joined schedule: the same up to rounding stretched by the flow.
    let end = gridmap::steer::simulate::replay(&model, &r.from_um, &r.schedule());
    let gap = (0..2).map(|i| (end[i] - r.end_um[i]).abs()).fold(0.0, f64::max);
    assert!(gap < 1e-3, "{gap}");
    // Negative control: one sub-step left out ends elsewhere.
    let short = gridmap::steer::simulate::replay(&model, &r.from_um, &played[1..]);
    assert_ne!(short, r.end_um);
}

/// The ideal field of modes 1..5 exported at 1 um, its velocities times `factor`.
fn exported_field(dir: &std::path::Path, name: &str, factor: f64) -> std::path::PathBuf {
    let ideal = dir.join("ideal.csv");
    let out = gridmap()
        .args([
            "field",
            "export",
            "--modes",
            "5",
            "--spacing",
            "1um",
            "-o",
            ideal.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = std::fs::read_to_string(&ideal).unwrap();
    let scaled: Vec<String> = text
        .lines()
        .map(|l| {
            if !l.starts_with(|c: char| c.is_ascii_digit()) {
                return l.to_string();
            }
            let mut cells = l.split(',');
            let x = cells.next().unwrap().to_string();
            std::iter::once(x)
                .chain(cells.map(|v| format!("{}", v.trim().parse::<f64>().unwrap() * factor)))
                .collect::<Vec<_>>()
                .join(",")
        })
        .collect();
    let path = dir.join(name);
    std::fs::write(&path, scaled.join("\n") + "\n").unwrap();
    path
}

#[test]
fn a_plant_on_another_field_is_model_error_the_loop_absorbs() {
    let dir = tempfile::tempdir().unwrap();
    let same = exported_field(dir.path(), "same.csv", 1.0);
    let weak = exported_field(dir.path(), "weak.csv", 0.6);
    let base = ["steer", "--from", "100um,300um", "--to", "300um,200um", "--json"];
    let ideal = json_of(&base);
    let time = |v: &Value| v["time_s"].as_f64().unwrap();
    // The plant on the exported ideal field (linear between 1 um samples): the same run, up to
    // the interpolation.
    let matched = json_of(&[&base[..], &["--plant-field", same.to_str().unwrap()]].concat());
    assert_eq!(matched["reached"], true);
    assert!(
        (time(&matched) - time(&ideal)).abs() <= 0.05 * time(&ideal),
        "{} vs {}",
        time(&matched),
        time(&ideal)
    );
    // A plant 40 % weaker than the controller believes: still reached in closed loop, later,
    // and slower along its path (the loop's paths differ, so the time alone is a weak
    // measure: with automatic steps 101 s against 94 s, mean speeds 16.8 and 22.9 um/s).
    let slow = json_of(&[&base[..], &["--plant-field", weak.to_str().unwrap()]].concat());
    assert_eq!(slow["reached"], true, "{slow}");
    assert!(time(&slow) > time(&ideal), "{} vs {}", time(&slow), time(&ideal));
    let speed = |v: &Value| v["path_length_um"].as_f64().unwrap() / time(v);
    assert!(
        speed(&slow) < 0.85 * speed(&ideal),
        "{} vs {}",
        speed(&slow),
        speed(&ideal)
    );
    // The controller on the field too (both tabulated).
    let both = json_of(&[&base[..], &["--field", same.to_str().unwrap()]].concat());
    assert_eq!(both["reached"], true);
    // A bad plant file is refused with the flag's name.
    let out = gridmap()
        .args(&base[..5])
        .args(["--plant-field", dir.path().join("missing.csv").to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&out.stderr).starts_with("error: --plant-field"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn the_python_client_finds_the_build_or_says_what_to_pass() {
    // Issue 29, item 14: the client looked for `gridmap` on PATH only and died with a traceback.
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/track_loop.py");
    let bad = std::process::Command::new("python3")
        .arg(script)
        .args(["--gridmap", "/nonexistent/gridmap", "--requests", "5"])
        .output()
        .expect("python3 runs the shipped client");
    let err = String::from_utf8_lossy(&bad.stderr);
    assert_eq!(bad.status.code(), Some(2), "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "not one line: {err}");
    assert!(err.contains("--gridmap") && !err.contains("Traceback"), "{err}");
    // Control: with no --gridmap and no gridmap on PATH it runs this checkout's build.
    // The interpreter itself, not a shim on PATH (pyenv's need bash from PATH).
    let exe = std::process::Command::new("python3")
        .args(["-c", "import sys; print(sys.executable)"])
        .output()
        .unwrap();
    let python = String::from_utf8_lossy(&exe.stdout).trim().to_string();
    let out = std::process::Command::new(python)
        .arg(script)
        .args(["--requests", "20", "--malformed", "2"])
        .env("PATH", "")
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: Value = serde_json::from_str(String::from_utf8_lossy(&out.stdout).trim()).unwrap();
    assert_eq!(v["good_request_errors"], 0, "{v}");
}

#[test]
fn a_controller_without_verdicts_decides_and_moves_the_same() {
    // A study turns the per-step verdict off (`Controller::verdicts`): nothing it plays may
    // change, only the verdict's fields go.
    let model = paper_model(5);
    let setup = quiet(Mixing::Multiplex, 0.2, 0.02, 600.0);
    let go = |verdicts: bool| {
        let mut c = Controller::new(model.clone(), Policy::Lp, Timing::fixed(0.2, 0.02));
        c.verdicts = verdicts;
        let mut rng = stream(1, 0, 0, 0);
        run(&mut c, &model, &setup, &[100.0, 300.0], &[300.0, 200.0], &mut rng, true)
    };
    let (with, without) = (go(true), go(false));
    assert!(with.reached && without.reached);
    assert_eq!(with.end_um, without.end_um);
    assert_eq!(with.control_steps, without.control_steps);
    for (a, b) in with.steps.iter().zip(&without.steps) {
        assert_eq!(
            (&a.decision.weights, a.decision.rule),
            (&b.decision.weights, b.decision.rule)
        );
        assert_eq!(b.decision.class, None);
        assert!(b.decision.margin.is_nan() && !b.decision.controllable);
    }
    // The control: with verdicts every step has a class and a margin.
    assert!(
        with.steps
            .iter()
            .all(|s| s.decision.class.is_some() && !s.decision.margin.is_nan())
    );
    assert!(without.controllable_share.is_nan() && with.controllable_share > 0.0);
}
