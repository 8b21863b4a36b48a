//! CSV tables: one row per cell (`x1_um,...,xp_um,class`), one row per sweep record, and one
//! row per time sample of a trajectory.

use crate::analysis::sweep::SweepRecord;
use crate::analysis::trajectory::{Trajectories, sample};
use crate::kernels::class::Class;
use crate::physics::grid::Grid;
use std::io::{self, Write};

/// The positions of one axis as [`write_cells`] writes them (micrometres, exact).
fn axis_positions(grid: &Grid) -> Vec<String> {
    (1..=grid.points)
        .map(|k| {
            grid.spacing
                .times(k)
                .map(|l| l.micrometers_exact())
                .unwrap_or_else(|| grid.position_um(k).to_string())
        })
        .collect()
}

/// An upper bound of the bytes [`write_cells`] writes for `grid` (exact but for the class
/// names, counted at the longest), to compare with the free space before any work.
pub fn cells_csv_bytes(grid: &Grid) -> u64 {
    let dims = grid.dims as u32;
    let header: u128 =
        (1..=grid.dims).map(|i| format!("x{i}_um,").len() as u128).sum::<u128>() + "class\n".len() as u128;
    let per_axis: u128 = axis_positions(grid).iter().map(|p| p.len() as u128 + 1).sum();
    let longest_class = Class::ALL.iter().map(|c| c.name().len()).max().unwrap_or(0) as u128 + 1;
    let points = grid.points as u128;
    // Each position of an axis appears in points^(dims - 1) rows; saturating past u128.
    let rows_per_value = points.checked_pow(dims.saturating_sub(1)).unwrap_or(u128::MAX);
    let cells = points.checked_pow(dims).unwrap_or(u128::MAX);
    let total = (dims as u128)
        .saturating_mul(rows_per_value)
        .saturating_mul(per_axis)
        .saturating_add(cells.saturating_mul(longest_class))
        .saturating_add(header);
    u64::try_from(total).unwrap_or(u64::MAX)
}

/// Cells in index order `sum_i (k_i - 1) points^(p - 1 - i)` (the last coordinate fastest).
pub fn write_cells(grid: &Grid, classes: &[u8], w: &mut impl Write) -> io::Result<()> {
    let dims = grid.dims;
    let header: Vec<String> = (1..=dims).map(|i| format!("x{i}_um")).collect();
    writeln!(w, "{},class", header.join(","))?;
    let p = grid.points;
    let pos = axis_positions(grid);
    let mut k = vec![0usize; dims];
    for &code in classes {
        for &ki in &k {
            write!(w, "{},", pos[ki])?;
        }
        writeln!(w, "{}", Class::from_code(code).name())?;
        for i in (0..dims).rev() {
            k[i] += 1;
            if k[i] < p as usize {
                break;
            }
            k[i] = 0;
        }
    }
    Ok(())
}

/// Writes a sweep's rows as CSV, with a header.
pub fn write_sweep(records: &[SweepRecord], w: &mut impl Write) -> io::Result<()> {
    writeln!(
        w,
        "particles,modes,samples,controllable,percent,wilson_low,wilson_high,seed,positions,hull"
    )?;
    for r in records {
        writeln!(
            w,
            "{},{},{},{},{},{},{},{},{},{}",
            r.particles,
            r.modes,
            r.samples,
            r.controllable,
            r.percent,
            r.wilson_low,
            r.wilson_high,
            r.seed,
            r.positions.name(),
            r.hull.name()
        )?;
    }
    Ok(())
}

/// `trajectory,segment,mode,t_s,x1..xn,x1_um..xn_um`, `samples` rows per step.
pub fn write_trajectories(t: &Trajectories, samples: usize, w: &mut impl Write) -> io::Result<()> {
    let n = t.particles();
    let xs: Vec<String> = (1..=n).map(|i| format!("x{i}")).collect();
    let us: Vec<String> = (1..=n).map(|i| format!("x{i}_um")).collect();
    writeln!(w, "trajectory,segment,mode,t_s,{},{}", xs.join(","), us.join(","))?;
    for (r, run) in t.runs.iter().enumerate() {
        for (s, seg) in run.segments.iter().enumerate() {
            for (time, x) in sample(seg, samples) {
                let a: Vec<String> = x.iter().map(|v| format!("{v:.12}")).collect();
                let b: Vec<String> = x.iter().map(|v| format!("{:.6}", v * t.height_um)).collect();
                writeln!(
                    w,
                    "{},{},{},{time:.9},{},{}",
                    r + 1,
                    s + 1,
                    seg.mode,
                    a.join(","),
                    b.join(",")
                )?;
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::physics::units::Length;

    #[test]
    fn the_size_estimate_bounds_the_written_size_closely() {
        for (spacing, dims) in [("5um", 2), ("50um", 3), ("0.7um", 1)] {
            let grid = Grid::new(Length::parse(spacing).unwrap(), Length::parse("800um").unwrap(), dims).unwrap();
            let cells = grid.cells().unwrap() as usize;
            let estimate = cells_csv_bytes(&grid);
            // Every class at its longest reaches the bound exactly; the shortest stays below.
            for (code, exact) in [(Class::Degenerate as u8, true), (Class::Outside as u8, false)] {
                let mut out = Vec::new();
                write_cells(&grid, &vec![code; cells], &mut out).unwrap();
                if exact {
                    assert_eq!(out.len() as u64, estimate, "{spacing} {dims}-D");
                } else {
                    assert!((out.len() as u64) < estimate, "{spacing} {dims}-D");
                }
            }
        }
    }
}
