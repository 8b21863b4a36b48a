//! Helpers shared by the integration tests.

#![allow(
    clippy::unwrap_used,
    reason = "test code: its helpers and per-backend bodies are not #[test] functions"
)]
#![allow(dead_code)]

pub mod oracle;
pub mod orbits;

/// One test body, every backend: `body(&Backend)` becomes `cpu::body` and `gpu::body`, the
/// latter run on every adapter whose kernels are f64 (`gpus_f64`) in turn.
#[allow(unused_macros)]
macro_rules! on_every_backend {
    ($($body:ident),*) => {
        mod cpu {
            $(#[test] fn $body() { super::$body(&gridmap::kernels::backend::Backend::Cpu); })*
        }
        mod gpu {
            $(#[test] fn $body() { crate::common::on_each(&crate::common::gpus_f64(), super::$body); })*
        }
    };
}

/// Test bodies that hold in f32 too (negative controls, exact-in-f32 checks), on the adapters
/// whose kernels are f32 (`gpus_f32`; GL llvmpipe in CI), as `gpu_f32::body`: with
/// `on_every_backend!` each such body runs once on every adapter.
#[allow(unused_macros)]
macro_rules! on_the_f32_adapters {
    ($($body:ident),*) => {
        mod gpu_f32 {
            $(#[test] fn $body() { crate::common::on_each(&crate::common::gpus_f32(), super::$body); })*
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
/// (`gpu::body`, every f64 adapter) and one workgroup per sample (`gpu_workgroup::body`).
#[allow(unused_macros)]
macro_rules! on_both_gpu_layouts {
    ($($body:ident),*) => {
        mod gpu {
            $(#[test] fn $body() { crate::common::on_each(&crate::common::gpus_f64(), super::$body); })*
        }
        on_the_workgroup_layout!($($body),*);
    };
}

use gridmap::kernels::backend::Backend;
use gridmap::physics::grid::Grid;
use gridmap::physics::model::ModeSet;
use gridmap::physics::units::Length;

pub fn grid(spacing: &str) -> Grid {
    Grid::new(Length::parse(spacing).unwrap(), Length::parse("800um").unwrap(), 2).unwrap()
}

/// The class codes of every cell (`i1 * points + i2`) for modes 1..n.
pub fn class_map(grid: &Grid, n: u32) -> Vec<u8> {
    let out = gridmap::analysis::map::run_map(
        &Backend::Cpu,
        grid,
        &ModeSet::first(n).unwrap(),
        gridmap::analysis::map::Visit::Classes,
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

/// Prints a line past the test harness's capture (a skip must show).
pub fn say(text: &str) {
    use std::io::Write;
    let _ = writeln!(std::io::stderr(), "{text}");
}

fn require_gpu() -> bool {
    std::env::var("GRIDMAP_REQUIRE_GPU").as_deref() == Ok("1")
}

/// Every GPU adapter the GPU tests of this binary run on, opened once, each with its label
/// (`BACKEND NAME, PRECISION`), best first.
///
/// - `GRIDMAP_GPU_ADAPTERS=F1,F2,...`: exactly the adapters these `--adapter` filters name (the
///   best of each: `vulkan`, `gl`, `vulkan:nvidia`, ...); unset: every adapter found.
/// - `GRIDMAP_REQUIRE_GPU=1`: at least one adapter must open, and every filter of
///   `GRIDMAP_GPU_ADAPTERS` must name one that opens (CI: `vulkan,gl`); else a failure, not a
///   skip.
pub fn gpus() -> Vec<(String, Backend)> {
    static GPUS: std::sync::OnceLock<Vec<(String, Backend)>> = std::sync::OnceLock::new();
    GPUS.get_or_init(|| {
        let filters: Vec<String> = match std::env::var("GRIDMAP_GPU_ADAPTERS") {
            Ok(list) if !list.trim().is_empty() => list.split(',').map(|f| f.trim().to_string()).collect(),
            _ => gridmap::kernels::gpu::list_adapters()
                .iter()
                .map(|a| format!("{}:{}", a.backend, a.name))
                .collect(),
        };
        let mut out: Vec<(String, Backend)> = Vec::new();
        for f in &filters {
            match gridmap::kernels::backend::GpuBackend::open(Some(f), true) {
                Ok(g) => {
                    let label = format!(
                        "{} {}, {}",
                        g.ctx.adapter.backend,
                        g.ctx.adapter.name,
                        g.ctx.precision().0
                    );
                    if !out.iter().any(|(l, _)| *l == label) {
                        out.push((label, Backend::Gpu(std::sync::Arc::new(g))));
                    }
                }
                Err(why) if require_gpu() => {
                    panic!("GRIDMAP_REQUIRE_GPU=1 but no adapter --adapter {f} names opens: {why}")
                }
                Err(why) => say(&format!("SKIPPED: GPU tests on {f}: {why}")),
            }
        }
        if out.is_empty() {
            if require_gpu() {
                panic!("GRIDMAP_REQUIRE_GPU=1 but no GPU adapter opens");
            }
            say("SKIPPED: GPU tests, no adapter");
        }
        out
    })
    .clone()
}

fn is_f64(b: &Backend) -> bool {
    matches!(b, Backend::Gpu(g) if g.ctx.f64)
}

/// The adapters of `gpus()` whose kernels run in f64: the parity tests' (bit for bit on
/// lavapipe).
pub fn gpus_f64() -> Vec<(String, Backend)> {
    gpus().into_iter().filter(|(_, b)| is_f64(b)).collect()
}

/// The adapters of `gpus()` whose kernels run in f32 (no SHADER_F64, or GRIDMAP_FORCE_F32=1).
pub fn gpus_f32() -> Vec<(String, Backend)> {
    gpus().into_iter().filter(|(_, b)| !is_f64(b)).collect()
}

/// Runs `body` on every backend of `list`; a failure names the adapter it failed on.
pub fn on_each(list: &[(String, Backend)], body: impl Fn(&Backend)) {
    for (label, b) in list {
        if let Err(e) = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| body(b))) {
            let why = e
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| e.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_default();
            panic!("on {label}: {why}");
        }
    }
}

/// The first f64 adapter of `gpus()`, for the tests of one adapter's internals, or `None`
/// with a SKIPPED line.
pub fn gpu() -> Option<Backend> {
    let first = gpus_f64().into_iter().next().map(|(_, b)| b);
    if first.is_none() && !gpus().is_empty() {
        say("SKIPPED: this test needs an adapter with f64 kernels, and none is here");
    }
    first
}

/// `gpu()`'s adapter with the n-dimensional kernel forced to one workgroup per sample (a
/// second device on the same adapter), or `None` as for `gpu()`.
pub fn gpu_workgroup() -> Option<Backend> {
    static GPU: std::sync::OnceLock<Option<Backend>> = std::sync::OnceLock::new();
    GPU.get_or_init(|| {
        let Some(Backend::Gpu(first)) = gpu() else { return None };
        let a = &first.ctx.adapter;
        let g = gridmap::kernels::backend::GpuBackend::open(Some(&format!("{}:{}", a.backend, a.name)), true)
            .expect("opened once already");
        Some(Backend::Gpu(std::sync::Arc::new(g.with_nd_layout(
            gridmap::kernels::gpu::interior_nd::NdLayout::Workgroup,
        ))))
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
