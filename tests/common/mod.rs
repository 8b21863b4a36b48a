//! Helpers shared by the integration tests.
#![allow(dead_code)]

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

/// The real binary.
pub fn gridmap_bin() -> assert_cmd::Command {
    assert_cmd::Command::cargo_bin("gridmap").unwrap()
}

/// Runs the binary with `args` and `--json`, expecting success; the parsed output.
pub fn gridmap_json(args: &[&str]) -> serde_json::Value {
    let out = gridmap_bin().args(args).arg("--json").output().unwrap();
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}
