//! The README's and docs/maps.md's statements about the command line that no other test asserts:
//! the modes table (a regression guard over the binary: tests/oracle_lp.rs checks every cell of
//! every N against the independent oracle, so these counts follow from classes checked there), the
//! CPU fallback when a GPU run fails under `auto`, and the `precision` field of the JSON.

#![allow(
    clippy::unwrap_used,
    reason = "test code: its helpers and per-backend bodies are not #[test] functions"
)]

mod common;
use common::{gridmap_bin, gridmap_json};

#[test]
fn modes_table_of_the_readme() {
    // README and docs/maps.md "Results on the paper's grid": N, strict %, closed %.
    let table = [
        (3, "33.42", "33.86"),
        (4, "48.54", "48.80"),
        (5, "58.13", "58.42"),
        (6, "64.62", "64.78"),
        (8, "73.04", "73.32"),
        (10, "78.19", "78.48"),
        (11, "80.06", "80.31"),
        (12, "81.83", "81.86"),
        (15, "85.25", "85.25"),
        (20, "87.78", "88.35"),
    ];
    let v = gridmap_json(&["modes", "--from", "1", "--to", "20"]);
    let rows = v["rows"].as_array().unwrap();
    let pct = |r: &serde_json::Value, key: &str| format!("{:.2}", r[key].as_f64().unwrap());
    for (n, strict, closed) in table {
        let r = &rows[n - 1];
        assert_eq!(r["modes"], n);
        assert_eq!(
            (pct(r, "percent_strict"), pct(r, "percent_closed")),
            (strict.into(), closed.into()),
            "N = {n}"
        );
    }
    // N = 1 and 2 give no controllable cell; the closed count at N = 5 is 14,768; N = 11 is
    // the first to pass 80 % under either definition.
    for r in &rows[..2] {
        assert_eq!((r["interior"].as_u64(), r["boundary"].as_u64()), (Some(0), Some(0)));
    }
    assert_eq!(
        rows[4]["interior"].as_u64().unwrap() + rows[4]["boundary"].as_u64().unwrap(),
        14_768
    );
    assert_eq!(v["first_reaching_target"], 11);
    let first_closed = rows
        .iter()
        .find(|r| r["percent_closed"].as_f64().unwrap() >= 80.0)
        .unwrap();
    assert_eq!(first_closed["modes"], 11);
}

/// The software adapter's name when one opens (lavapipe), or `None` with a SKIPPED line (a
/// failure under GRIDMAP_REQUIRE_GPU=1).
fn adapter() -> Option<serde_json::Value> {
    let out = gridmap_bin().args(["adapters", "--json"]).output().unwrap();
    assert!(out.status.success());
    let list: Vec<serde_json::Value> = serde_json::from_slice(&out.stdout).unwrap();
    if list.is_empty() {
        if std::env::var("GRIDMAP_REQUIRE_GPU").as_deref() == Ok("1") {
            panic!("GRIDMAP_REQUIRE_GPU=1 but `gridmap adapters` lists none");
        }
        use std::io::Write;
        let _ = writeln!(std::io::stderr(), "SKIPPED: no GPU adapter");
        return None;
    }
    list.into_iter().next()
}

#[test]
fn a_failed_gpu_run_finishes_on_the_cpu_path_under_auto() {
    // docs/maps.md "What it computes": "If a GPU run fails under `auto`, the run finishes on the
    // CPU path and says so." A run that fails on the GPU for certain: one invocation per sample
    // for 44 vectors in R^20 passes a software adapter's loop limit (Mesa's 65,535 iterations),
    // which the host refuses. On a hardware adapter that run works, so there is nothing to
    // provoke.
    let Some(a) = adapter() else { return };
    if !a["device_type"].as_str().unwrap_or("").contains("cpu") {
        use std::io::Write;
        let _ = writeln!(
            std::io::stderr(),
            "SKIPPED: the GPU failure is provoked on a software adapter only"
        );
        return;
    }
    let name = a["name"].as_str().unwrap();
    let args = [
        "sweep",
        "--particles",
        "20",
        "--modes",
        "40-44",
        "--samples",
        "30",
        "--positions",
        "continuous",
        "--seed",
        "3",
        "--json",
    ];
    let run = |global: &[&str]| {
        let out = gridmap_bin().args(global).args(args).output().unwrap();
        (
            out.status.code(),
            String::from_utf8_lossy(&out.stderr).into_owned(),
            out.stdout,
        )
    };
    let (code, err, auto) = run(&["--adapter", name, "--nd-layout", "invocation"]);
    assert_eq!(code, Some(0), "{err}");
    assert!(
        err.contains("the GPU run failed") && err.contains("finishing on the CPU path"),
        "{err}"
    );
    let (_, _, cpu) = run(&["--backend", "cpu"]);
    assert_eq!(auto, cpu, "the fallback's numbers differ from the CPU path's");
    // Negative control: `--backend gpu` does not fall back; the same run fails.
    let (code, err, _) = run(&["--backend", "gpu", "--adapter", name, "--nd-layout", "invocation"]);
    assert_ne!(code, Some(0), "{err}");
    assert!(!err.contains("finishing on the CPU path"), "{err}");
}

#[test]
fn precision_field_names_f64_where_the_adapter_has_it() {
    // docs/maps.md "What it computes": the JSON `backend` names the precision: f64 where the
    // adapter has SHADER_F64, else f32 with a tolerance of 1e-5. The CPU path is f64 with
    // CROSS_REL_TOL.
    let cpu = gridmap_json(&["--backend", "cpu", "--modes", "5"]);
    assert_eq!(cpu["backend"]["precision"], "f64");
    assert_eq!(
        cpu["backend"]["cross_rel_tol"],
        gridmap::kernels::cpu::interior2d::CROSS_REL_TOL
    );
    let Some(a) = adapter() else { return };
    let name = a["name"].as_str().unwrap();
    let gpu = gridmap_json(&["--backend", "gpu", "--adapter", name, "--modes", "5"]);
    let (want, tol) = if a["shader_f64"] == true {
        ("f64", gridmap::kernels::cpu::interior2d::CROSS_REL_TOL)
    } else {
        ("f32", 1e-5)
    };
    assert_eq!(gpu["backend"]["precision"], want, "{}", gpu["backend"]);
    assert!((gpu["backend"]["cross_rel_tol"].as_f64().unwrap() - tol).abs() <= tol * 1e-6);
    assert_eq!(gpu["interior"], cpu["interior"]);
}

#[test]
fn continuous_p10_n20_is_near_one_minus_p_over_n() {
    // docs/reproduce.md (the reproduce report's continuous row): p = 10, N = 20 with positions
    // uniform in ]0, 1[, 3,000 samples, seed 1: 48.8 %, near 1 - p/N = 50 %. The share is the
    // program's own output (a regression guard); its 95 % Wilson interval must contain 1 - p/N and
    // must not contain the paper's 30 %.
    let v = gridmap_json(&[
        "--backend",
        "cpu",
        "sweep",
        "--particles",
        "10",
        "--modes",
        "20",
        "--samples",
        "3000",
        "--positions",
        "continuous",
        "--seed",
        "1",
    ]);
    let r = &v[0];
    assert_eq!(format!("{:.1}", r["percent"].as_f64().unwrap()), "48.8");
    let (lo, hi) = (r["wilson_low"].as_f64().unwrap(), r["wilson_high"].as_f64().unwrap());
    let one_minus = 100.0 * (1.0 - 10.0 / 20.0);
    assert!(lo <= one_minus && one_minus <= hi, "{lo}-{hi}");
    assert!(lo > 30.0, "{lo}");
}
