//! Helpers shared by the integration tests.
#![allow(dead_code)]

pub mod oracle;
pub mod orbits;

/// One test body, every backend: `body(&Backend)` becomes `cpu::body` and `gpu::body`.
#[allow(unused_macros)]
macro_rules! on_every_backend {
    ($($body:ident),*) => {
        mod cpu {
            $(#[test] fn $body() { super::$body(&gridmap::backend::Backend::Cpu); })*
        }
        mod gpu {
            $(#[test] fn $body() { if let Some(b) = crate::common::gpu() { super::$body(&b); } })*
        }
    };
}

/// Test bodies again on the GPU with the n-dimensional kernel forced to one workgroup per
/// sample (`gpu_workgroup`), for bodies small enough for a software adapter at that layout.
#[allow(unused_macros)]
macro_rules! on_the_workgroup_layout {
    ($($body:ident),*) => {
        mod gpu_workgroup {
            $(#[test] fn $body() { if let Some(b) = crate::common::gpu_workgroup() { super::$body(&b); } })*
        }
    };
}

/// Test bodies on the GPU on both layouts of the n-dimensional kernel: the one `auto` picks
/// (`gpu::body`) and one workgroup per sample (`gpu_workgroup::body`).
#[allow(unused_macros)]
macro_rules! on_both_gpu_layouts {
    ($($body:ident),*) => {
        mod gpu {
            $(#[test] fn $body() { if let Some(b) = crate::common::gpu() { super::$body(&b); } })*
        }
        on_the_workgroup_layout!($($body),*);
    };
}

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
    let mut cmd = gridmap_bin();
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

/// The GPU backend shared by a test binary's GPU instances, or `None` with a SKIPPED line
/// (a failure under GRIDMAP_REQUIRE_GPU=1).
pub fn gpu() -> Option<Backend> {
    static GPU: std::sync::OnceLock<Option<Backend>> = std::sync::OnceLock::new();
    GPU.get_or_init(|| match gridmap::backend::GpuBackend::open(None, true) {
        Ok(g) => Some(Backend::Gpu(std::sync::Arc::new(g))),
        Err(why) => {
            if std::env::var("GRIDMAP_REQUIRE_GPU").as_deref() == Ok("1") {
                panic!("GRIDMAP_REQUIRE_GPU=1 but no GPU adapter opens: {why}");
            }
            {
                use std::io::Write;
                // Straight to stderr: the test harness captures eprintln!, and a skip must show.
                let _ = writeln!(std::io::stderr(), "SKIPPED: GPU tests, no adapter: {why}");
            }
            None
        }
    })
    .clone()
}

/// The GPU backend with the n-dimensional kernel forced to one workgroup per sample (a
/// second device on the same adapter), or `None` as for `gpu()`.
pub fn gpu_workgroup() -> Option<Backend> {
    static GPU: std::sync::OnceLock<Option<Backend>> = std::sync::OnceLock::new();
    GPU.get_or_init(|| {
        gpu()?;
        let g = gridmap::backend::GpuBackend::open(None, true).expect("opened once already");
        Some(Backend::Gpu(std::sync::Arc::new(
            g.with_nd_layout(gridmap::gpu::interior_nd::NdLayout::Workgroup),
        )))
    })
    .clone()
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

/// The Python peer (`shared/peers/paper_method.py`) when it and python3 with `modules` are
/// there; under `GRIDMAP_REQUIRE_PEER=1` their absence is a failure, else a loud skip.
pub fn python_peer(modules: &str) -> Option<std::path::PathBuf> {
    let path = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/peers/paper_method.py");
    let ok = path.exists()
        && std::process::Command::new("python3")
            .args(["-c", &format!("import {modules}")])
            .output()
            .map(|o| o.status.success())
            .unwrap_or(false);
    if ok {
        return Some(path);
    }
    if std::env::var("GRIDMAP_REQUIRE_PEER").as_deref() == Ok("1") {
        panic!(
            "GRIDMAP_REQUIRE_PEER=1 but the peer {} or python3 with {modules} is missing",
            path.display()
        );
    }
    // Straight to stderr: the test harness captures eprintln!, and a skip must show.
    use std::io::Write;
    let _ = writeln!(
        std::io::stderr(),
        "SKIPPED: python3 with {modules}, or {}, not found",
        path.display()
    );
    None
}
