//! The n-dimensional kernels on a GPU adapter (lavapipe in CI) against their CPU body: the same
//! samples through both, classes and margins compared, counts on whole grids, a negative
//! control, and the refusal of sizes a software adapter cannot run. Each check runs on the
//! layout `auto` picks (one invocation per sample at these sizes) and on the workgroup layout
//! (`on_both_gpu_layouts!`); large p and N, past what one invocation can do on a software
//! adapter, on both. On lavapipe in f64 (no fused multiply-adds) the GPU's classes and margins
//! are the CPU's bit for bit, and the comparison asserts that; other adapters get the margin
//! band.

#![allow(
    clippy::unwrap_used,
    reason = "test code: its helpers and per-backend bodies are not #[test] functions"
)]

#[macro_use]
mod common;
use common::{gpu, gpu_workgroup};
use gridmap::analysis::fullgrid::{NdVisit, run_full_grid};
use gridmap::kernels::backend::Backend;
use gridmap::kernels::class::{Class, Hull};
use gridmap::kernels::cpu::interior_nd::{InteriorNdParams, NdInput, NdTask};
use gridmap::physics::grid::{AxisTable, Grid};
use gridmap::physics::model::ModeSet;
use gridmap::physics::sampling::{continuous_point, continuous_vectors, gaussian_vectors, grid_point};
use gridmap::physics::units::Length;

fn grid(spacing: &str, dims: usize) -> Grid {
    Grid::new(Length::parse(spacing).unwrap(), Length::parse("800um").unwrap(), dims).unwrap()
}

/// Classes and margins of `m` samples on `backend`.
fn run(
    backend: &Backend,
    dims: usize,
    n: usize,
    m: usize,
    input: NdInput,
    data: &[f64],
    idx: &[u32],
) -> (Vec<u32>, Vec<f64>) {
    let task = NdTask::Classify { n: n as u32 };
    let params = InteriorNdParams::new(dims, n, m, input, task, Hull::Strict);
    let (mut codes, mut margins) = (vec![0u32; 2 * m], vec![0.0; m]);
    backend
        .interior_nd(&params, data, idx, &mut codes, &mut margins)
        .unwrap();
    (codes, margins)
}

/// Classes and margins of `m` samples from the kernels' CPU mirror
/// (`kernels::cpu::interior_nd::interior_nd`): what the GPU must match bit for bit. The CPU backend
/// runs `kernels::lp::interior_nd_certified`, whose `interior` margins are lower bounds.
fn run_mirror(dims: usize, n: usize, m: usize, input: NdInput, data: &[f64], idx: &[u32]) -> (Vec<u32>, Vec<f64>) {
    let task = NdTask::Classify { n: n as u32 };
    let params = InteriorNdParams::new(dims, n, m, input, task, Hull::Strict);
    let (mut codes, mut margins) = (vec![0u32; 2 * m], vec![0.0; m]);
    gridmap::kernels::cpu::interior_nd::interior_nd(&params, data, idx, &mut codes, &mut margins);
    (codes, margins)
}

/// Samples whose class differs between the two runs, and those among them whose CPU margin
/// lies outside the band `tol` around 0 (a disagreement there is a bug, not rounding).
fn compare(cpu: &(Vec<u32>, Vec<f64>), gpu: &(Vec<u32>, Vec<f64>), tol: f64) -> (usize, usize) {
    let m = cpu.1.len();
    let differ: Vec<usize> = (0..m).filter(|&s| cpu.0[2 * s] != gpu.0[2 * s]).collect();
    let outside_band = differ.iter().filter(|&&s| cpu.1[s].abs() > tol).count();
    (differ.len(), outside_band)
}

/// Whether `backend` is lavapipe (or llvmpipe) running the f64 kernels: there the GPU must
/// give the CPU body's classes and margins bit for bit.
fn bit_exact(backend: &Backend) -> bool {
    matches!(backend, Backend::Gpu(g) if g.ctx.software && g.ctx.f64)
}

/// Samples whose class code or margin bits differ between the two runs.
fn not_bit_identical(cpu: &(Vec<u32>, Vec<f64>), gpu: &(Vec<u32>, Vec<f64>)) -> Vec<usize> {
    (0..cpu.1.len())
        .filter(|&s| cpu.0[2 * s] != gpu.0[2 * s] || cpu.1[s].to_bits() != gpu.1[s].to_bits())
        .collect()
}

/// One configuration: (what, dims, n, input, data, indices).
type Configuration = (String, usize, usize, NdInput, Vec<f64>, Vec<u32>);

/// `m` points of the 5 um grid for p particles, with the axis table of modes 1..n.
fn grid_configuration(p: usize, n: u32, m: usize) -> Configuration {
    let g = grid("5um", 2);
    let axis = AxisTable::new(&g, &ModeSet::first(n).unwrap());
    let mut idx = vec![0u32; m * p];
    let mut k = vec![0u64; p];
    for s in 0..m {
        grid_point(8, p, s as u64, g.points, &mut k);
        for i in 0..p {
            idx[s * p + i] = k[i] as u32;
        }
    }
    (
        format!("grid p={p} N={n}"),
        p,
        n as usize,
        NdInput::GridIndices,
        axis.values,
        idx,
    )
}

fn configurations() -> Vec<Configuration> {
    let mut out = Vec::new();
    let m = 2000;
    for (p, n) in [(2usize, 5usize), (3, 8), (5, 12), (10, 20), (16, 34), (6, 13)] {
        let mut v = vec![0.0; m * n * p];
        for s in 0..m {
            gaussian_vectors(3, p, n, s as u64, &mut v[s * n * p..(s + 1) * n * p]);
        }
        out.push((format!("gaussian p={p} N={n}"), p, n, NdInput::Vectors, v, Vec::new()));
    }
    for p in [2usize, 3, 6, 10] {
        out.push(grid_configuration(p, 20, m));
    }
    let (p, n) = (6usize, 20usize);
    let mut v = vec![0.0; m * n * p];
    let mut x = vec![0.0; p];
    for s in 0..m {
        continuous_point(5, p, s as u64, &mut x);
        continuous_vectors(&x, n, &mut v[s * n * p..(s + 1) * n * p]);
    }
    out.push((format!("continuous p={p} N={n}"), p, n, NdInput::Vectors, v, Vec::new()));
    out
}

fn classes_agree_with_the_cpu_body(gpu: &Backend, configurations: Vec<Configuration>) {
    let tol = gpu.margin_tol();
    for (what, p, n, input, data, idx) in configurations {
        let m = match input {
            NdInput::GridIndices => idx.len() / p,
            NdInput::Vectors => data.len() / (n * p),
        };
        let cpu = run_mirror(p, n, m, input, &data, &idx);
        let got = run(gpu, p, n, m, input, &data, &idx);
        // The CPU path gives the mirror's classes.
        let path = run(&Backend::Cpu, p, n, m, input, &data, &idx);
        let classes = |r: &(Vec<u32>, Vec<f64>)| r.0.chunks(2).map(|c| c[0]).collect::<Vec<_>>();
        assert_eq!(classes(&path), classes(&cpu), "{what}: the CPU path's classes");
        if bit_exact(gpu) {
            let differ = not_bit_identical(&cpu, &got);
            assert!(
                differ.is_empty(),
                "{what}: {} of {m} samples not bit-identical: {:?}",
                differ.len(),
                &differ[..differ.len().min(10)]
            );
        }
        let (differ, outside_band) = compare(&cpu, &got, tol);
        if differ > 0 {
            // Shown with --nocapture: how far a run off lavapipe's f64 path is from the CPU.
            eprintln!("{what}: {differ} of {m} classes differ, {outside_band} outside the band {tol:e}");
        }
        assert!(differ * 1000 <= m, "{what}: {differ} of {m} classes differ");
        assert_eq!(
            outside_band, 0,
            "{what}: {outside_band} disagreements outside the margin band {tol:e}"
        );
        // The vectors' classes are not all one kind (the comparison has something to see).
        let kinds = (0..4).filter(|&c| cpu.0.chunks(2).any(|x| x[0] == c)).count();
        assert!(kinds >= 2, "{what}: only one class");
        // Margins agree within the band where both are finite.
        for s in 0..m {
            let (a, b) = (cpu.1[s], got.1[s]);
            if a.is_finite() || b.is_finite() {
                assert!(
                    (a - b).abs() <= tol,
                    "{what}: sample {s}: margin {a} on the CPU, {b} on the GPU"
                );
            }
        }
    }
}

fn nd_classes_agree_with_the_cpu_body(gpu: &Backend) {
    classes_agree_with_the_cpu_body(gpu, configurations());
}

/// Sizes past what one invocation can run on a software adapter: Gaussian, continuous
/// positions (with the threshold search's probes) and grid points.
fn large_configurations() -> Vec<Configuration> {
    let mut out = Vec::new();
    for (p, n, m, kind) in [
        (18usize, 38usize, 200usize, "gaussian"),
        (24, 60, 100, "gaussian"),
        (40, 100, 40, "continuous"),
        (60, 200, 12, "continuous"),
    ] {
        let mut v = vec![0.0; m * n * p];
        let mut x = vec![0.0; p];
        for s in 0..m {
            let own = &mut v[s * n * p..(s + 1) * n * p];
            if kind == "gaussian" {
                gaussian_vectors(9, p, n, s as u64, own);
            } else {
                continuous_point(9, p, s as u64, &mut x);
                continuous_vectors(&x, n, own);
            }
        }
        out.push((format!("{kind} p={p} N={n}"), p, n, NdInput::Vectors, v, Vec::new()));
    }
    out.push(grid_configuration(20, 60, 60));
    out
}

#[test]
fn gpu_nd_large_tests_agree_with_the_cpu_body_on_both_layouts() {
    let Some(auto) = gpu() else { return };
    let wg = gpu_workgroup().unwrap();
    // Under auto these go to the workgroup layout where one invocation cannot run them.
    classes_agree_with_the_cpu_body(&auto, large_configurations());
    classes_agree_with_the_cpu_body(&wg, large_configurations()[..2].to_vec());
    // The largest size the issue names, p = 64, N = 1024 (every lane busy, steps per dispatch
    // at their fewest on a software adapter): the same verdicts and margins.
    let (p, n, m) = (64usize, 1024usize, 2usize);
    let mut v = vec![0.0; m * n * p];
    let mut x = vec![0.0; p];
    for s in 0..m {
        continuous_point(21, p, s as u64, &mut x);
        continuous_vectors(&x, n, &mut v[s * n * p..(s + 1) * n * p]);
    }
    let cpu = run_mirror(p, n, m, NdInput::Vectors, &v, &[]);
    let got = run(&auto, p, n, m, NdInput::Vectors, &v, &[]);
    assert_eq!(cpu.0, got.0, "p=64 N=1024 codes");
    if bit_exact(&auto) {
        assert!(
            not_bit_identical(&cpu, &got).is_empty(),
            "p=64 N=1024 margins {cpu:?} {got:?}"
        );
    }
    for s in 0..m {
        assert!(
            cpu.1[s] > 0.0 && (cpu.1[s] - got.1[s]).abs() <= auto.margin_tol(),
            "p=64 N=1024 margins {cpu:?} {got:?}"
        );
    }
}

#[test]
fn gpu_nd_workgroup_layout_search_matches_the_cpu_body() {
    // The threshold search: every probe is a classification of its own, resumed across
    // dispatches; the smallest controllable N must come out as on the CPU.
    let Some(wg) = gpu_workgroup() else { return };
    let (what, p, n, input, data, idx) = large_configurations().swap_remove(2);
    let m = data.len() / (n * p);
    let task = NdTask::Search {
        lo: p as u32 + 1,
        hi: n as u32,
    };
    let params = InteriorNdParams::new(p, n, m, input, task, Hull::Strict);
    let mut out = Vec::new();
    for b in [None, Some(&wg)] {
        let (mut codes, mut margins) = (vec![0u32; 2 * m], vec![0.0; m]);
        match b {
            // The kernels' CPU mirror.
            None => gridmap::kernels::cpu::interior_nd::interior_nd(&params, &data, &idx, &mut codes, &mut margins),
            Some(b) => b.interior_nd(&params, &data, &idx, &mut codes, &mut margins).unwrap(),
        }
        out.push(codes);
    }
    assert_eq!(out[0], out[1], "{what}");
    // The CPU path finds the mirror's thresholds, except where it proves a set interior that
    // the mirror's rank tolerance calls degenerate (a lower threshold, certified) or where
    // its verdicts near the threshold are uncertain (a nonempty span).
    let (mut codes, mut margins, mut spans) = (vec![0u32; 2 * m], vec![0.0; m], vec![0u32; 2 * m]);
    assert!(
        Backend::Cpu
            .interior_nd_certified(&params, &data, &idx, &mut codes, &mut margins, &mut spans)
            .unwrap()
    );
    for s in 0..m {
        let (mirror, path) = (out[0][2 * s + 1], codes[2 * s + 1]);
        let explained = spans[2 * s] < spans[2 * s + 1] || (path != 0 && (mirror == 0 || path < mirror));
        assert!(
            mirror == path || explained,
            "{what}: sample {s}: threshold {path}, the mirror's {mirror}"
        );
    }
    let found: Vec<u32> = out[0].chunks(2).map(|c| c[1]).filter(|&f| f > 0).collect();
    assert!(
        found.len() >= 3 && found.iter().any(|&f| f != found[0]),
        "{what}: {found:?}"
    );
}
fn nd_counts_equal_on_the_2d_and_3d_grids(gpu: &Backend) {
    // Every cell, and (below) one per symmetry orbit.
    for (spacing, dims, modes) in [("5um", 2usize, vec![3u32, 5, 10, 20]), ("20um", 3, vec![3, 5, 9])] {
        let g = grid(spacing, dims);
        for n in modes {
            let m = ModeSet::first(n).unwrap();
            let a = run_full_grid(&Backend::Cpu, &g, &m, NdVisit::Counts { fold: false }, &|_| {}).unwrap();
            let b = run_full_grid(gpu, &g, &m, NdVisit::Counts { fold: false }, &|_| {}).unwrap();
            assert_eq!(a.counts, b.counts, "{spacing} p={dims} N={n}");
        }
    }
    // The 2-D counts through the n-D kernel are the paper's.
    let g = grid("5um", 2);
    let b = run_full_grid(
        gpu,
        &g,
        &ModeSet::first(5).unwrap(),
        NdVisit::Counts { fold: true },
        &|_| {},
    )
    .unwrap();
    assert_eq!(
        (b.counts.get(Class::Interior), b.counts.controllable(Hull::Closed)),
        (14_696, 14_768)
    );
    for (spacing, dims, n) in [("5um", 2usize, 5u32), ("5um", 2, 20), ("20um", 3, 5)] {
        let g = grid(spacing, dims);
        let m = ModeSet::first(n).unwrap();
        let a = run_full_grid(&Backend::Cpu, &g, &m, NdVisit::Counts { fold: true }, &|_| {}).unwrap();
        let b = run_full_grid(gpu, &g, &m, NdVisit::Counts { fold: true }, &|_| {}).unwrap();
        assert_eq!(a.counts, b.counts, "{spacing} p={dims} N={n}");
    }
}

fn negative_control(gpu: &Backend) {
    let (what, p, n, input, data, idx) = configurations().swap_remove(2);
    let m = 2000;
    let cpu = run_mirror(p, n, m, input, &data, &idx);
    // The GPU sees every sample's first vector reversed.
    let mut flipped = data.clone();
    for s in 0..m {
        for i in 0..p {
            flipped[s * n * p + i] = -flipped[s * n * p + i];
        }
    }
    let got = run(gpu, p, n, m, input, &flipped, &idx);
    let (differ, outside_band) = compare(&cpu, &got, gpu.margin_tol());
    assert!(differ > 100 && outside_band > 100, "{what}: only {differ} differ");
    // And the bit-for-bit comparison sees it too.
    assert!(not_bit_identical(&cpu, &got).len() >= differ, "{what}");
}

on_both_gpu_layouts!(
    nd_classes_agree_with_the_cpu_body,
    nd_counts_equal_on_the_2d_and_3d_grids,
    negative_control
);
on_the_f32_adapters!(negative_control);

#[test]
fn gpu_nd_refuses_bindings_that_do_not_match_the_params() {
    // The kernels run without bounds checks, so the host checks what they will index.
    let Some(gpu) = gpu() else { return };
    let (_, p, n, input, data, mut idx) = grid_configuration(3, 20, 10);
    let task = NdTask::Classify { n: n as u32 };
    let params = InteriorNdParams::new(p, n, 10, input, task, Hull::Strict);
    let (mut codes, mut margins) = (vec![0u32; 20], vec![0.0; 10]);
    assert!(gpu.interior_nd(&params, &data, &idx, &mut codes, &mut margins).is_ok());
    let points = (data.len() / n) as u32;
    for bad in [0, points + 1] {
        idx[7] = bad;
        let err = gpu
            .interior_nd(&params, &data, &idx, &mut codes, &mut margins)
            .unwrap_err()
            .to_string();
        assert!(err.contains(&format!("grid index {bad}")), "{err}");
    }
    let short = InteriorNdParams::new(p, n, 10, NdInput::Vectors, task, Hull::Strict);
    let err = gpu
        .interior_nd(&short, &data[..100], &[], &mut codes, &mut margins)
        .unwrap_err()
        .to_string();
    assert!(err.contains("values for 10 samples"), "{err}");
    let mut thin = params;
    thin.scratch_stride -= 1;
    let err = gpu
        .interior_nd(&thin, &data, &idx, &mut codes, &mut margins)
        .unwrap_err()
        .to_string();
    assert!(err.contains("scratch stride"), "{err}");
}

#[test]
fn software_adapters_refuse_tests_past_their_loop_limit() {
    let Some(gpu) = gpu() else { return };
    let Backend::Gpu(g) = &gpu else { unreachable!() };
    if !g.ctx.software {
        return;
    }
    use gridmap::kernels::gpu::interior_nd::{NdLayout, WG_MAX_DIMS, fits, layout_for};
    // One invocation cannot run p = 30, N = 64 here; the workgroup layout can, and auto takes it.
    let err = fits(&g.ctx.caps, NdLayout::Invocation, 30, 64).unwrap_err().to_string();
    assert!(err.contains("65,535"), "{err}");
    assert_eq!(layout_for(&g.ctx.caps, NdLayout::Auto, 30, 64), Ok(NdLayout::Workgroup));
    assert_eq!(
        layout_for(&g.ctx.caps, NdLayout::Auto, 10, 20),
        Ok(NdLayout::Invocation)
    );
    assert!(gpu.nd_fits(30, 64).is_ok());
    // Past both: more particles than the workgroup layout holds.
    let p = WG_MAX_DIMS + 2;
    let err = gpu.nd_fits(p, 2 * p).unwrap_err().to_string();
    assert!(err.contains("at most 128 particles"), "{err}");
    // And the run itself refuses rather than returning wrong verdicts.
    let (p, n) = (p as usize, 2 * p as usize);
    let v = vec![1.0; p * n];
    let task = NdTask::Classify { n: n as u32 };
    let params = InteriorNdParams::new(p, n, 1, NdInput::Vectors, task, Hull::Strict);
    let (mut c, mut mg) = (vec![0u32; 2], vec![0.0; 1]);
    assert!(gpu.interior_nd(&params, &v, &[], &mut c, &mut mg).is_err());
}
