//! The p-particle map (p > 2) as a picture: over (x1, x2), the share of cells that are locally
//! controllable across the other coordinates x3..xp, as a heat map with a colour bar.

use super::figure::{FONT, ensure_font, plot_error, thousands};
use super::map_png::{paint_cells, state_axes};
use crate::kernels::class::{ClassCounts, Hull};
use crate::physics::grid::Grid;
use image::RgbImage;
use plotters::prelude::*;
use std::io;

/// Viridis at five stops; linear in between.
const RAMP: [[f64; 3]; 5] = [
    [68.0, 1.0, 84.0],
    [59.0, 82.0, 139.0],
    [33.0, 145.0, 140.0],
    [94.0, 201.0, 98.0],
    [253.0, 231.0, 37.0],
];

/// Colour of a share in [0, 1].
pub fn ramp(share: f64) -> [u8; 3] {
    let t = share.clamp(0.0, 1.0) * (RAMP.len() - 1) as f64;
    let i = (t.floor() as usize).min(RAMP.len() - 2);
    let f = t - i as f64;
    let mut out = [0u8; 3];
    for c in 0..3 {
        out[c] = (RAMP[i][c] + f * (RAMP[i + 1][c] - RAMP[i][c])).round() as u8;
    }
    out
}

/// What the figure of a p-dimensional map's (x1, x2) plane says about the run.
pub struct FractionLabels<'a> {
    /// The mode set, as text (`1-5`).
    pub modes: &'a str,
    /// The hull definition counted.
    pub hull: Hull,
    /// The run's counts.
    pub counts: ClassCounts,
}

/// `plane[(k1 - 1) * points + k2 - 1]`: the counts over the other coordinates at (k1, k2).
pub fn fraction_map(grid: &Grid, plane: &[ClassCounts], labels: &FractionLabels) -> io::Result<RgbImage> {
    ensure_font();
    let (w, h) = (1080u32, 860u32);
    let mut buf = vec![255u8; (w * h * 3) as usize];
    let h_um = grid.height.micrometers();
    let hull = labels.hull;
    let p = grid.dims;
    let plot_px;
    let bar_px;
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        let (left, right) = root.split_horizontally(850);
        let others = if p == 3 {
            "x\u{2083}".to_string()
        } else {
            format!("x\u{2083}..x{p}")
        };
        let title = format!(
            "{p} particles, modes {} ({} hull): {:.1} % controllable",
            labels.modes,
            hull.name(),
            labels.counts.percent(hull)
        );
        plot_px = state_axes(&left, title, h_um)?;
        // Colour bar: 0 % at the bottom, 100 % at the top.
        let mut bar = ChartBuilder::on(&right)
            .margin_top(56)
            .margin_bottom(66)
            .margin_right(130)
            .y_label_area_size(0)
            .right_y_label_area_size(50)
            .build_cartesian_2d(0f64..1f64, 0f64..100f64)
            .map_err(plot_error)?;
        bar.configure_mesh()
            .disable_mesh()
            .disable_x_axis()
            .y_label_formatter(&|v| format!("{v:.0}"))
            .label_style((FONT, 14))
            .draw()
            .map_err(plot_error)?;
        bar_px = bar.plotting_area().get_pixel_range();
        let text = |s: &str, x: i32, y: i32, size: u32| Text::new(s.to_string(), (x, y), (FONT, size).into_font());
        right
            .draw(&text(&format!("% of {others} controllable"), 4, 24, 14))
            .map_err(plot_error)?;
        right
            .draw(&text(
                &format!("{}^{p} = {} cells", grid.points, thousands(labels.counts.total())),
                4,
                h as i32 - 52,
                13,
            ))
            .map_err(plot_error)?;
        right
            .draw(&text(
                &format!("spacing {} \u{b5}m", grid.spacing.micrometers_exact()),
                4,
                h as i32 - 34,
                13,
            ))
            .map_err(plot_error)?;
        root.present().map_err(plot_error)?;
    }
    let (bx, by) = bar_px;
    for py in by.clone() {
        let share = 1.0 - (py - by.start) as f64 / (by.end - by.start).max(1) as f64;
        for px in bx.clone() {
            let o = ((py as u32 * w + px as u32) * 3) as usize;
            buf[o..o + 3].copy_from_slice(&ramp(share));
        }
    }
    let pts = grid.points as usize;
    paint_cells(&mut buf, w, plot_px, grid, |i1, i2| {
        let c = &plane[i1 * pts + i2];
        ramp(c.controllable(hull) as f64 / c.total().max(1) as f64)
    });
    // Cannot fail: `buf` was allocated above as exactly w * h * 3 bytes.
    Ok(RgbImage::from_raw(w, h, buf).expect("buffer sized for the image"))
}
