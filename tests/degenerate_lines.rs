//! DESIGN.md section 2, "Exact degeneracy": on x1 = 1/2, x2 = 1/2, x1 = x2 and x1 + x2 = 1 the
//! hull is flat, and the verdict must be `degenerate` exactly. Off those lines, for N >= 2,
//! modes 1 and 2 alone already span the plane (their cross product is
//! 2 sin(2 pi x1) sin(2 pi x2) (cos 2 pi x2 - cos 2 pi x1), nonzero there), so no other cell
//! may be degenerate: the test fails both if the exact zeros are lost and if the tolerance
//! swallows real cross products.

mod common;
use common::{class_map, grid, on_degenerate_line};
use gridmap::kernels::class::Class;

#[test]
fn degenerate_exactly_on_the_symmetry_lines_and_nowhere_else() {
    for spacing in ["5um", "4um", "2.5um", "7um", "10um", "3.2um"] {
        let g = grid(spacing);
        let p = g.points as usize;
        let mut on_lines = 0;
        for n in 1..=20 {
            let map = class_map(&g, n);
            for i1 in 0..p {
                for i2 in 0..p {
                    let class = Class::from_code(map[i1 * p + i2]);
                    let on_line = on_degenerate_line(&g, i1 as u64 + 1, i2 as u64 + 1);
                    if on_line || n == 1 {
                        assert_eq!(
                            class,
                            Class::Degenerate,
                            "spacing {spacing}, N {n}, cell ({}, {})",
                            i1 + 1,
                            i2 + 1
                        );
                    } else {
                        assert_ne!(
                            class,
                            Class::Degenerate,
                            "spacing {spacing}, N {n}, cell ({}, {})",
                            i1 + 1,
                            i2 + 1
                        );
                    }
                    on_lines += (on_line && n == 1) as usize;
                }
            }
        }
        if spacing == "5um" {
            // 4 lines of 159 cells meeting in one: 4 * 159 - 3.
            assert_eq!(on_lines, 633);
        }
    }
}

#[test]
fn no_interior_cell_below_three_modes() {
    // Dimension bound: 0 in int co F needs N >= n + 1 = 3 vectors.
    for spacing in ["5um", "2.5um", "7um"] {
        let g = grid(spacing);
        for n in 1..=2 {
            let map = class_map(&g, n);
            assert!(
                map.iter().all(|&c| Class::from_code(c) != Class::Interior),
                "spacing {spacing}, N {n}"
            );
        }
        // ...and N = 3 does give interior cells, so the check above can fail.
        assert!(class_map(&g, 3).iter().any(|&c| Class::from_code(c) == Class::Interior));
    }
}

#[test]
fn fine_grid_rows_on_the_lines_stay_degenerate() {
    // The 0.1 um grid (M = 8000) is too large to sweep whole here; check the rows through the
    // centre and the diagonal cells, where rounding would show first.
    let g = grid("0.1um");
    let modes = gridmap::physics::model::ModeSet::first(20).unwrap();
    let axis = gridmap::physics::grid::AxisTable::new(&g, &modes);
    let centre = g.period / 2;
    for k in (1..=g.points).step_by(7) {
        for (k1, k2) in [(centre, k), (k, centre), (k, k), (k, g.period - k)] {
            let class = gridmap::kernels::cpu::interior2d::interior2d_cell(axis.row(k1), axis.row(k2));
            assert_eq!(class, Class::Degenerate, "cell ({k1}, {k2})");
        }
        if k != centre && k + 1 != g.period - k {
            let class = gridmap::kernels::cpu::interior2d::interior2d_cell(axis.row(k), axis.row(k + 1));
            assert_ne!(class, Class::Degenerate, "cell ({k}, {})", k + 1);
        }
    }
}
