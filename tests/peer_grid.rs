//! gridmap's map against the Python peer's two methods (../shared/peers/paper_method.py),
//! run by `tests/peer/grid_peer.py` on gridmap's own grid points `x = k s / H` (the peer's
//! `grid` command only knows spacings that divide H):
//! - scipy's `Delaunay.find_simplex` (the paper's method, closed semantics), cell by cell,
//!   for every N = 1..20, on the 5 um grid and on the 7 um grid (s / M = 7 / 800, s != 1),
//!   on a deterministic subset of the cells (every 10th row and column: scipy's Delaunay
//!   costs about a millisecond a call; every cell with `--ignored`);
//! - the peer's strict mode (an LP per point through scipy's HiGHS), every cell of the
//!   paper's grid for N = 5: the 14,696 strict count has an external check.
//!
//! Each comparison has a negative control (the peer with mode 3 reversed). Skipped (loudly)
//! where python3 with numpy and scipy is missing, unless GRIDMAP_REQUIRE_PEER=1, as in CI.

#![allow(
    clippy::unwrap_used,
    reason = "test code: its helpers and per-backend bodies are not #[test] functions"
)]

mod common;
use gridmap::kernels::backend::Backend;
use gridmap::kernels::class::{Class, Hull};
use gridmap::physics::model::ModeSet;
use std::path::PathBuf;
use std::process::Command;

fn peer() -> Option<PathBuf> {
    common::python_peer("numpy, scipy.spatial, scipy.optimize")
}

/// The peer's verdict per N on the cells k1, k2 = 1, 1 + every, ... (k1 outer): '1' inside.
struct PeerRun {
    points: u64,
    cells: serde_json::Value,
}

fn run_peer(path: &PathBuf, method: &str, spacing_um: u64, modes: &[u32], every: u64, flip: Option<u32>) -> PeerRun {
    let driver = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/peer/grid_peer.py");
    let list: Vec<String> = modes.iter().map(u32::to_string).collect();
    let mut cmd = Command::new("python3");
    // One process per core already: no BLAS threads on top.
    cmd.env("OPENBLAS_NUM_THREADS", "1").env("OMP_NUM_THREADS", "1");
    cmd.arg(&driver).arg(path).args([
        method,
        &spacing_um.to_string(),
        "800",
        &list.join(","),
        &every.to_string(),
    ]);
    if let Some(u) = flip {
        cmd.env("GRID_PEER_FLIP_MODE", u.to_string());
    }
    let out = cmd.output().expect("python3 runs");
    assert!(
        out.status.success(),
        "peer failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("peer prints JSON");
    PeerRun {
        points: v["points"].as_u64().unwrap(),
        cells: v["cells"].clone(),
    }
}

/// gridmap's verdict under `hull` on the same cells, modes 1..=n, as '0'/'1'.
fn gridmap_cells(spacing: &str, n: u32, every: u64, hull: Hull) -> String {
    let g = common::grid(spacing);
    let out = gridmap::analysis::map::run_map(
        &Backend::Cpu,
        &g,
        &ModeSet::first(n).unwrap(),
        gridmap::analysis::map::Visit::Classes,
        &|_| {},
    )
    .unwrap();
    let classes = out.classes.unwrap();
    let p = g.points;
    let mut s = String::new();
    for k1 in (1..=p).step_by(every as usize) {
        for k2 in (1..=p).step_by(every as usize) {
            let class = Class::from_code(classes[((k1 - 1) * p + k2 - 1) as usize]);
            s.push(if hull.counts(class) { '1' } else { '0' });
        }
    }
    s
}

/// Cells (N, index) where the peer's Delaunay verdict differs from gridmap's closed one.
fn delaunay_disagreements(
    path: &PathBuf,
    spacing_um: u64,
    every: u64,
    flip: Option<u32>,
    modes: &[u32],
) -> Vec<(u32, usize)> {
    let spacing = format!("{spacing_um}um");
    let run = run_peer(path, "delaunay", spacing_um, modes, every, flip);
    let mut bad = Vec::new();
    for &n in modes {
        let ours = gridmap_cells(&spacing, n, every, Hull::Closed);
        let theirs = run.cells[n.to_string()].as_str().unwrap();
        assert_eq!(ours.len() as u64, run.points);
        bad.extend(
            ours.chars()
                .zip(theirs.chars())
                .enumerate()
                .filter(|(_, (a, b))| a != b)
                .map(|(i, _)| (n, i)),
        );
    }
    bad
}

const ALL_N: [u32; 20] = [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20];

#[test]
fn closed_verdicts_equal_scipy_delaunay_for_every_n_on_two_grids() {
    let Some(path) = peer() else { return };
    for spacing_um in [5, 7] {
        let bad = delaunay_disagreements(&path, spacing_um, 10, None, &ALL_N);
        assert!(
            bad.is_empty(),
            "{spacing_um} um: {} cells differ, first {:?}",
            bad.len(),
            &bad[..bad.len().min(10)]
        );
    }
    // Negative control: the peer with mode 3 reversed disagrees on many cells.
    let bad = delaunay_disagreements(&path, 5, 10, Some(3), &[5]);
    assert!(bad.len() > 20, "only {} cells see mode 3 reversed", bad.len());
}

#[test]
#[ignore = "every cell of both grids for N = 1..20: several CPU-minutes of scipy"]
fn closed_verdicts_equal_scipy_delaunay_on_every_cell() {
    let Some(path) = peer() else { return };
    for spacing_um in [5, 7] {
        let bad = delaunay_disagreements(&path, spacing_um, 1, None, &ALL_N);
        assert!(
            bad.is_empty(),
            "{spacing_um} um: {} cells differ, first {:?}",
            bad.len(),
            &bad[..bad.len().min(10)]
        );
    }
}

#[test]
fn strict_count_equals_the_peers_highs_lp() {
    let Some(path) = peer() else { return };
    // Every cell of the paper's grid, N = 5, through the peer's strict LP.
    let run = run_peer(&path, "strict", 5, &[5], 1, None);
    assert_eq!(run.points, 25_281);
    let theirs = run.cells["5"].as_str().unwrap();
    let ours = gridmap_cells("5um", 5, 1, Hull::Strict);
    let differ = ours.chars().zip(theirs.chars()).filter(|(a, b)| a != b).count();
    assert_eq!(differ, 0, "{differ} cells differ from the peer's strict verdict");
    assert_eq!(theirs.matches('1').count(), 14_696);
    // Negative controls: the comparison resolves strict from closed (the 72 boundary cells),
    // and sees mode 3 reversed in the peer.
    let closed = gridmap_cells("5um", 5, 1, Hull::Closed);
    assert_eq!(closed.matches('1').count(), 14_768);
    assert!(closed.chars().zip(theirs.chars()).filter(|(a, b)| a != b).count() == 72);
    let flipped = run_peer(&path, "strict", 5, &[5], 4, Some(3));
    let ours = gridmap_cells("5um", 5, 4, Hull::Strict);
    let differ = ours
        .chars()
        .zip(flipped.cells["5"].as_str().unwrap().chars())
        .filter(|(a, b)| a != b)
        .count();
    assert!(differ > 50, "only {differ} cells see mode 3 reversed");
}
