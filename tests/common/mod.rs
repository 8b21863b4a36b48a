//! Helpers shared by the integration tests.
#![allow(dead_code)]

pub mod oracle;

use gridmap::backend::Backend;
use gridmap::grid::Grid;
use gridmap::model::ModeSet;
use gridmap::units::Length;

pub fn grid(spacing: &str) -> Grid {
    Grid::new(Length::parse(spacing).unwrap(), Length::parse("800um").unwrap(), 2).unwrap()
}

/// The class codes of every cell (`i1 * points + i2`) for modes 1..n.
pub fn class_map(grid: &Grid, n: u32) -> Vec<u8> {
    let out = gridmap::analysis::run_map(
        &Backend::Cpu,
        grid,
        &ModeSet::first(n).unwrap(),
        gridmap::analysis::Visit::Classes,
        &|_| {},
    )
    .unwrap();
    out.classes.unwrap()
}

/// `k1 / M` and friends as exact integer tests on the grid `x = k s / M`.
pub fn on_degenerate_line(grid: &Grid, k1: u64, k2: u64) -> bool {
    let (s, m) = (grid.step, grid.period);
    let (a, b) = (k1 * s, k2 * s);
    2 * a == m || 2 * b == m || a == b || a + b == m
}

/// Runs a failing command: exit 2, one "error:" line naming `needle`, no output written.
pub fn refuses(args: &[&str], needle: &str) {
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("map.png");
    let mut cmd = assert_cmd::Command::cargo_bin("gridmap").unwrap();
    cmd.args(args);
    // `wendel` writes no file; everything else is given one to (not) write.
    if args.first() != Some(&"wendel") {
        cmd.arg("-o").arg(&png);
    }
    let out = cmd.output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{args:?}: not one line: {err}");
    assert!(err.starts_with("error:"), "{args:?}: {err}");
    assert!(err.contains(needle), "{args:?}: {err} lacks {needle}");
    assert!(!png.exists(), "{args:?} wrote output");
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0, "{args:?} left files");
}
