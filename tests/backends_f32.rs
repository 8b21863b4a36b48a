//! The f32 kernels, which every GPU without SHADER_F64 runs (most laptop, AMD, Intel and
//! Apple GPUs), executed here on lavapipe by forcing them (`GRIDMAP_FORCE_F32=1`, read when
//! the device opens). Held to the CPU's f64 body: on the two-particle grid the degenerate
//! cells, which the exact sine table makes exact in f32 too, agree cell for cell and the rest
//! differ on at most 1 % of the cells; in n-D every disagreement lies within the f32 build's
//! stated margin band of the CPU's verdict. The disagreement counts are printed.

mod common;

use gridmap::analysis::{Visit, run_map};
use gridmap::backend::{Backend, GpuBackend};
use gridmap::class::Class;
use gridmap::class::Hull;
use gridmap::cpu::interior_nd::{InteriorNdParams, NdInput, NdTask};
use gridmap::model::ModeSet;
use gridmap::sampling::gaussian_vectors;

fn say(text: String) {
    use std::io::Write;
    let _ = writeln!(std::io::stderr(), "{text}");
}

/// One test body: the environment is set once, before any other thread of this binary reads
/// it, and the device opens once.
#[test]
fn f32_kernels_agree_with_the_cpu_within_their_band() {
    // SAFETY: this file's only test; no other thread of the process reads the environment yet.
    unsafe { std::env::set_var("GRIDMAP_FORCE_F32", "1") };
    let gpu = match GpuBackend::open(None, true) {
        Ok(g) => Backend::Gpu(std::sync::Arc::new(g)),
        Err(why) => {
            if std::env::var("GRIDMAP_REQUIRE_GPU").as_deref() == Ok("1") {
                panic!("GRIDMAP_REQUIRE_GPU=1 but no GPU adapter opens: {why}");
            }
            say(format!("SKIPPED: f32 GPU tests, no adapter: {why}"));
            return;
        }
    };
    assert_eq!(
        gpu.info().precision,
        "f32",
        "GRIDMAP_FORCE_F32 did not select the f32 kernels"
    );
    two_particle_grid(&gpu);
    gaussian_sets(&gpu);
}

fn two_particle_grid(gpu: &Backend) {
    let g = common::grid("5um");
    let mut total = 0;
    for n in 1..=20 {
        let modes = ModeSet::first(n).unwrap();
        let cpu = run_map(&Backend::Cpu, &g, &modes, Visit::Classes, &|_| {}).unwrap();
        let got = run_map(gpu, &g, &modes, Visit::Classes, &|_| {}).unwrap();
        let (a, b) = (cpu.classes.unwrap(), got.classes.unwrap());
        let degenerate = Class::Degenerate as u8;
        let mut differ = 0;
        for (i, (&x, &y)) in a.iter().zip(&b).enumerate() {
            if x == degenerate || y == degenerate {
                assert_eq!(x, y, "N = {n}, cell {i}: a degenerate verdict differs in f32");
            } else if x != y {
                differ += 1;
            }
        }
        assert!(
            differ * 100 <= a.len(),
            "N = {n}: {differ} of {} cells differ in f32",
            a.len()
        );
        total += differ;
    }
    say(format!(
        "f32 2-D: {total} cell verdicts of 20 x 25,281 differ from the CPU's f64"
    ));
    // Negative control: a different mode count is seen as different.
    let m5 = run_map(gpu, &g, &ModeSet::first(5).unwrap(), Visit::Classes, &|_| {}).unwrap();
    let m6 = run_map(&Backend::Cpu, &g, &ModeSet::first(6).unwrap(), Visit::Classes, &|_| {}).unwrap();
    assert_ne!(m5.classes, m6.classes);
}

fn gaussian_sets(gpu: &Backend) {
    let band = gpu.margin_tol();
    let m = 2000;
    for (p, n) in [(2usize, 5usize), (3, 8), (5, 12), (10, 20), (6, 13)] {
        let mut v = vec![0.0; m * n * p];
        for s in 0..m {
            gaussian_vectors(3, p, n, s as u64, &mut v[s * n * p..(s + 1) * n * p]);
        }
        let task = NdTask::Classify { n: n as u32 };
        let params = InteriorNdParams::new(p, n, m, NdInput::Vectors, task, Hull::Strict);
        let run = |b: &Backend| {
            let (mut codes, mut margins) = (vec![0u32; 2 * m], vec![0.0; m]);
            b.interior_nd(&params, &v, &[], &mut codes, &mut margins).unwrap();
            (codes, margins)
        };
        let (cpu, got) = (run(&Backend::Cpu), run(gpu));
        let mut differ = 0;
        for s in 0..m {
            if cpu.0[2 * s] != got.0[2 * s] {
                differ += 1;
                assert!(
                    cpu.1[s].abs() <= band,
                    "p = {p}, N = {n}, sample {s}: classes differ with the CPU margin {} outside the band {band:e}",
                    cpu.1[s]
                );
            }
        }
        let kinds = (0..4).filter(|&c| cpu.0.chunks(2).any(|x| x[0] == c)).count();
        assert!(kinds >= 2, "p = {p}, N = {n}: only one class to compare");
        say(format!(
            "f32 n-D p = {p}, N = {n}: {differ} of {m} classes differ, all within the band {band:e}"
        ));
    }
}
