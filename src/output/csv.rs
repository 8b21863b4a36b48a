//! One row per cell: `x1_um,x2_um,class`.

use crate::class::Class;
use crate::grid::Grid;
use std::io::{self, Write};

pub fn write_cells(grid: &Grid, classes: &[u8], w: &mut impl Write) -> io::Result<()> {
    writeln!(w, "x1_um,x2_um,class")?;
    let p = grid.points;
    let pos: Vec<String> = (1..=p)
        .map(|k| {
            grid.spacing
                .times(k)
                .map(|l| l.micrometers_exact())
                .unwrap_or_else(|| grid.position_um(k).to_string())
        })
        .collect();
    for i1 in 0..p as usize {
        for i2 in 0..p as usize {
            let class = Class::from_code(classes[i1 * p as usize + i2]);
            writeln!(w, "{},{},{}", pos[i1], pos[i2], class.name())?;
        }
    }
    Ok(())
}
