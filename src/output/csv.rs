//! CSV tables: one row per cell (`x1_um,...,xp_um,class`), one row per sweep record, and one
//! row per time sample of a trajectory.

use crate::class::Class;
use crate::grid::Grid;
use crate::sweep::SweepRecord;
use crate::trajectory::{Trajectories, sample};
use std::io::{self, Write};

/// Cells in index order `sum_i (k_i - 1) points^(p - 1 - i)` (the last coordinate fastest).
pub fn write_cells(grid: &Grid, classes: &[u8], w: &mut impl Write) -> io::Result<()> {
    let dims = grid.dims;
    let header: Vec<String> = (1..=dims).map(|i| format!("x{i}_um")).collect();
    writeln!(w, "{},class", header.join(","))?;
    let p = grid.points;
    let pos: Vec<String> = (1..=p)
        .map(|k| {
            grid.spacing
                .times(k)
                .map(|l| l.micrometers_exact())
                .unwrap_or_else(|| grid.position_um(k).to_string())
        })
        .collect();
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
