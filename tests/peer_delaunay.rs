//! The closed count equals what a Delaunay point-in-hull test reports (the paper's method and
//! its 58.4 % for N = 5): the Python peer in ../shared/peers/ (scipy's Delaunay.find_simplex)
//! runs on the same grid and its count must match `--hull closed` exactly; the strict count
//! must be below it. Skipped (loudly) where python3 with scipy is missing, unless
//! GRIDMAP_REQUIRE_PEER=1, as in CI, turns the skip into a failure.

#![allow(
    clippy::unwrap_used,
    reason = "test code: its helpers and per-backend bodies are not #[test] functions"
)]

mod common;
use gridmap::kernels::class::Hull;
use gridmap::physics::model::ModeSet;
use std::path::PathBuf;
use std::process::Command;

fn peer() -> Option<PathBuf> {
    common::python_peer("numpy, scipy.spatial")
}

fn peer_count(path: &PathBuf, modes: u32) -> u64 {
    let out = Command::new("python3")
        .arg(path)
        .args([
            "grid",
            "--modes",
            &modes.to_string(),
            "--spacing-um",
            "5",
            "--height-um",
            "800",
        ])
        .output()
        .expect("python3 runs");
    assert!(
        out.status.success(),
        "peer failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("peer prints JSON");
    assert_eq!(v["points"], 25_281);
    v["controllable"].as_u64().unwrap()
}

#[test]
fn closed_count_equals_scipy_delaunay() {
    let Some(path) = peer() else { return };
    let g = common::grid("5um");
    for n in [3u32, 5, 10] {
        let out = gridmap::analysis::map::run_map(
            &gridmap::kernels::backend::Backend::Cpu,
            &g,
            &ModeSet::first(n).unwrap(),
            gridmap::analysis::map::Visit::Counts { fold: false },
            &|_| {},
        )
        .unwrap();
        let want = peer_count(&path, n);
        assert_eq!(out.counts.controllable(Hull::Closed), want, "N = {n}");
        assert!(
            out.counts.controllable(Hull::Strict) < want,
            "N = {n}: the strict count must be below the closed one"
        );
        if n == 5 {
            // The paper's figure: 58.4 %.
            assert_eq!(format!("{:.1}", out.counts.percent(Hull::Closed)), "58.4");
        }
    }
}
