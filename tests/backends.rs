//! One test body, every backend: the same assertions run on the CPU path and on every GPU
//! adapter with f64 kernels (lavapipe in CI); the negative control and the exact degenerate
//! lines on the f32 ones too (GL llvmpipe in CI; their band comparison is `backends_f32.rs`). Where no adapter opens, the GPU instances say SKIPPED, unless
//! GRIDMAP_REQUIRE_GPU=1 (as in CI) makes that a failure. Parity: the GPU gives the class of
//! every cell exactly as the CPU body does; a negative control shows the comparison can fail.

#![allow(
    clippy::unwrap_used,
    reason = "test code: its helpers and per-backend bodies are not #[test] functions"
)]

#[macro_use]
mod common;
use common::{gpu, grid, on_degenerate_line};
use gridmap::analysis::map::{Visit, run_map, run_mode_counts};
use gridmap::kernels::backend::Backend;
use gridmap::kernels::class::{Class, Hull};
use gridmap::physics::grid::{AxisTable, Grid};
use gridmap::physics::model::ModeSet;

fn classes(backend: &Backend, g: &Grid, n: u32) -> Vec<u8> {
    run_map(backend, g, &ModeSet::first(n).unwrap(), Visit::Classes, &|_| {})
        .unwrap()
        .classes
        .unwrap()
}

#[test]
fn both_count_reductions_give_the_cpu_counts() {
    // The kernel's two ways of gathering counts (in workgroup memory for GPUs, per invocation
    // for software adapters), each built on whatever adapter is here, folded and not.
    let Some(Backend::Gpu(g)) = gpu() else { return };
    use gridmap::kernels::gpu::interior2d::{Dispatch, Interior2dKernel};
    for reduce in [true, false] {
        let kernel = Interior2dKernel::with_reduction(&g.ctx, reduce).unwrap();
        for (spacing, n) in [("5um", 5u32), ("4um", 20), ("7um", 3)] {
            let gr = grid(spacing);
            let axis = AxisTable::new(&gr, &ModeSet::first(n).unwrap());
            let want = run_map(
                &Backend::Cpu,
                &gr,
                &ModeSet::first(n).unwrap(),
                Visit::Counts { fold: false },
                &|_| {},
            )
            .unwrap()
            .counts;
            // Folding needs a symmetric grid (7 um is not: 800 / 7 is no integer).
            for fold in [false, true].into_iter().filter(|&f| !f || gr.is_symmetric()) {
                let how = Dispatch {
                    fold,
                    max_chunk_rows: Some(37),
                };
                let got = kernel
                    .run(&g.ctx, gr.points as usize, &axis, None, how, &|_| {})
                    .unwrap();
                assert_eq!(got, want, "{spacing} N={n} fold={fold} workgroup reduction={reduce}");
            }
        }
    }
}

// ---- bodies -------------------------------------------------------------------------------

fn body_degenerate_lines_are_exact(backend: &Backend) {
    for spacing in ["5um", "7um", "2.5um"] {
        let g = grid(spacing);
        let p = g.points as usize;
        for n in [1u32, 2, 3, 5, 12, 20] {
            let map = classes(backend, &g, n);
            for i1 in 0..p {
                for i2 in 0..p {
                    let degenerate = Class::from_code(map[i1 * p + i2]) == Class::Degenerate;
                    let want = n == 1 || on_degenerate_line(&g, i1 as u64 + 1, i2 as u64 + 1);
                    assert_eq!(degenerate, want, "{spacing} N {n} ({}, {})", i1 + 1, i2 + 1);
                }
            }
        }
    }
}

fn body_counts_agree_with_classes_and_folds(backend: &Backend) {
    for spacing in ["5um", "4um"] {
        let g = grid(spacing);
        let reference = run_mode_counts(&Backend::Cpu, &g, 20, false, &|_| {}).unwrap();
        for n in [3u32, 5, 11, 20] {
            let modes = ModeSet::first(n).unwrap();
            let full = run_map(backend, &g, &modes, Visit::Classes, &|_| {}).unwrap();
            let counted = run_map(backend, &g, &modes, Visit::Counts { fold: false }, &|_| {}).unwrap();
            let folded = run_map(backend, &g, &modes, Visit::Counts { fold: true }, &|_| {}).unwrap();
            let mut from_classes = gridmap::kernels::class::ClassCounts::default();
            for &c in full.classes.as_ref().unwrap() {
                from_classes.add(Class::from_code(c));
            }
            assert_eq!(full.counts, from_classes, "{spacing} N {n}");
            assert_eq!(counted.counts, from_classes, "{spacing} N {n}");
            assert_eq!(folded.counts, from_classes, "{spacing} N {n}");
            assert_eq!(from_classes, reference[n as usize - 1], "{spacing} N {n}");
            for hull in [Hull::Strict, Hull::Closed] {
                assert_eq!(
                    folded.counts.controllable(hull),
                    reference[n as usize - 1].controllable(hull)
                );
            }
        }
    }
}

on_every_backend!(
    body_degenerate_lines_are_exact,
    body_counts_agree_with_classes_and_folds
);

// The degenerate lines are exact in f32 too (the sine table is exact there).
on_the_f32_adapters!(body_degenerate_lines_are_exact);

// ---- parity -------------------------------------------------------------------------------

#[test]
fn gpu_classes_equal_cpu_classes_on_every_cell() {
    let Some(gpu) = gpu() else { return };
    for (spacing, modes) in [
        ("5um", (1..=20).collect::<Vec<u32>>()),
        ("4um", vec![3, 5, 20]),
        ("7um", vec![3, 5, 20]),
        ("2.5um", vec![5, 20]),
    ] {
        let g = grid(spacing);
        for n in modes {
            let (a, b) = (classes(&Backend::Cpu, &g, n), classes(&gpu, &g, n));
            let diff = a.iter().zip(&b).filter(|(x, y)| x != y).count();
            assert_eq!(diff, 0, "{spacing} N {n}: {diff} cells differ");
        }
    }
}

#[test]
fn gpu_chunks_join_up() {
    let Some(Backend::Gpu(gpu)) = gpu() else { return };
    let g = grid("5um");
    let p = g.points as usize;
    let modes = ModeSet::first(7).unwrap();
    let axis = AxisTable::new(&g, &modes);
    let want = classes(&Backend::Cpu, &g, 7);
    for chunk in [1u64, 7, 64, 158] {
        let mut got = vec![0u8; p * p];
        let counts = gpu.interior2d_chunked(p, &axis, Some(&mut got), false, chunk).unwrap();
        assert_eq!(got, want, "chunks of {chunk} rows");
        let folded = gpu.interior2d_chunked(p, &axis, None, true, chunk).unwrap();
        assert_eq!(folded, counts, "folded, chunks of {chunk} rows");
    }
}

#[test]
fn negative_control_parity_catches_a_perturbed_kernel_input() {
    // On every adapter, f32 ones too.
    common::on_each(&common::gpus(), negative_control_parity);
}

fn negative_control_parity(backend: &Backend) {
    let Backend::Gpu(gpu) = backend else { unreachable!() };
    let g = grid("5um");
    let p = g.points as usize;
    let modes = ModeSet::first(5).unwrap();
    let mut axis = AxisTable::new(&g, &modes);
    let want = classes(&Backend::Cpu, &g, 5);
    // Reverse mode 3 on the GPU's input only.
    for k in 0..p {
        axis.values[k * 5 + 2] = -axis.values[k * 5 + 2];
    }
    let mut got = vec![0u8; p * p];
    gpu.interior2d_chunked(p, &axis, Some(&mut got), false, 1 << 20)
        .unwrap();
    let diff = got.iter().zip(&want).filter(|(x, y)| x != y).count();
    assert!(diff > 100, "only {diff} cells differ");
}
