//! The 8-fold symmetry fold used for counts (reflection x_i -> 1 - x_i, Lemma 2 of the paper,
//! and the swap of the two particles) must give exactly the counts of visiting every cell.
//! Negative control: the map really is symmetric cell for cell, and a grid that x -> 1 - x
//! does not map onto itself is never folded.

mod common;
use common::{class_map, grid};
use gridmap::analysis::map::{Visit, run_map, run_mode_counts};
use gridmap::kernels::backend::Backend;
use gridmap::physics::model::ModeSet;

#[test]
fn folded_counts_equal_full_counts_for_every_prefix() {
    for spacing in ["5um", "10um", "4um", "2.5um", "16um", "3.2um"] {
        let g = grid(spacing);
        assert!(g.is_symmetric(), "{spacing}");
        let full = run_mode_counts(&Backend::Cpu, &g, 20, false, &|_| {}).unwrap();
        let folded = run_mode_counts(&Backend::Cpu, &g, 20, true, &|_| {}).unwrap();
        assert_eq!(full, folded, "{spacing}");
        for n in [3u32, 5, 20] {
            let modes = ModeSet::first(n).unwrap();
            let a = run_map(&Backend::Cpu, &g, &modes, Visit::Counts { fold: true }, &|_| {})
                .unwrap()
                .counts;
            let b = run_map(&Backend::Cpu, &g, &modes, Visit::Classes, &|_| {})
                .unwrap()
                .counts;
            assert_eq!(a, b, "{spacing} N {n}");
            assert_eq!(a, full[n as usize - 1], "{spacing} N {n}");
        }
    }
}

#[test]
fn the_map_is_symmetric_cell_for_cell() {
    let g = grid("5um");
    let p = g.points as usize;
    for n in [3u32, 5, 9, 20] {
        let map = class_map(&g, n);
        for i1 in 0..p {
            for i2 in 0..p {
                let c = map[i1 * p + i2];
                assert_eq!(c, map[i2 * p + i1], "swap, N {n} ({i1}, {i2})");
                assert_eq!(c, map[(p - 1 - i1) * p + i2], "reflect x1, N {n} ({i1}, {i2})");
                assert_eq!(c, map[i1 * p + (p - 1 - i2)], "reflect x2, N {n} ({i1}, {i2})");
            }
        }
    }
}

#[test]
fn asymmetric_grids_are_not_folded() {
    let g = grid("7um");
    assert!(!g.is_symmetric());
    assert!(!Visit::Counts { fold: true }.folds(&g));
    let full = run_mode_counts(&Backend::Cpu, &g, 12, false, &|_| {}).unwrap();
    let asked = run_mode_counts(&Backend::Cpu, &g, 12, true, &|_| {}).unwrap();
    assert_eq!(full, asked);
    // On this grid the map is not symmetric, so folding it would be wrong: make sure.
    let map = class_map(&g, 5);
    let p = g.points as usize;
    let asymmetric = (0..p)
        .flat_map(|i1| (0..p).map(move |i2| (i1, i2)))
        .filter(|&(i1, i2)| map[i1 * p + i2] != map[(p - 1 - i1) * p + i2])
        .count();
    assert!(asymmetric > 0);
}
