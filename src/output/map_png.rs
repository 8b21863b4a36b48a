//! The two-particle map as a picture (the paper's `fig:grid`): cells coloured by verdict over
//! (x1, x2) in micrometres, origin bottom-left, with title and legend; or the bare
//! one-pixel-per-cell map for scripts (`--raw`).

use super::figure::{BACKGROUND, BLUE, FONT, GREEN, RED, ensure_font, plot_error, thousands};
use crate::kernels::class::{Class, ClassCounts, Hull};
use crate::physics::grid::Grid;
use image::RgbImage;
use plotters::prelude::*;
use std::io;

/// Colour of a cell under the given hull.
pub fn cell_colour(class: Class, hull: Hull) -> [u8; 3] {
    if class == Class::Degenerate {
        BLUE
    } else if hull.counts(class) {
        GREEN
    } else {
        RED
    }
}

/// One pixel per cell; row 0 of the image is the largest x2, so the origin is bottom-left.
pub fn raw_map(grid: &Grid, classes: &[u8], hull: Hull) -> RgbImage {
    let p = grid.points as u32;
    RgbImage::from_fn(p, p, |col, row| {
        let (i1, i2) = (col as usize, (p - 1 - row) as usize);
        image::Rgb(cell_colour(Class::from_code(classes[i1 * p as usize + i2]), hull))
    })
}

/// What the figure says about the run.
pub struct MapLabels<'a> {
    /// The mode set, as text (`1-5`).
    pub modes: &'a str,
    /// The hull definition counted.
    pub hull: Hull,
    /// The run's counts.
    pub counts: ClassCounts,
}

/// The readable figure.
pub fn figure_map(grid: &Grid, classes: &[u8], labels: &MapLabels) -> io::Result<RgbImage> {
    ensure_font();
    let (w, h) = (1120u32, 860u32);
    let mut buf = vec![255u8; (w * h * 3) as usize];
    let h_um = grid.height.micrometers();
    let hull = labels.hull;
    let plot_px;
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        let (left, right) = root.split_horizontally(850);
        let title = format!(
            "Locally controllable states, modes {} ({} hull): {:.1} %",
            labels.modes,
            hull.name(),
            labels.counts.percent(hull)
        );
        plot_px = state_axes(&left, title, h_um)?;

        let under = if hull == Hull::Strict {
            "boundary counts as not controllable"
        } else {
            "boundary counts as controllable"
        };
        let total = labels.counts.total();
        let pct = |n: u64| 100.0 * n as f64 / total.max(1) as f64;
        let controllable = labels.counts.controllable(hull);
        let degenerate = labels.counts.get(Class::Degenerate);
        let not_controllable = total - controllable - degenerate;
        let entries = [
            (
                GREEN,
                "controllable".to_string(),
                format!("{} ({:.1} %)", thousands(controllable), pct(controllable)),
            ),
            (
                RED,
                "not controllable".to_string(),
                format!("{} ({:.1} %)", thousands(not_controllable), pct(not_controllable)),
            ),
            (
                BLUE,
                "degenerate (no interior)".to_string(),
                format!("{} ({:.1} %)", thousands(degenerate), pct(degenerate)),
            ),
        ];
        let text = |s: &str, x: i32, y: i32, size: u32| Text::new(s.to_string(), (x, y), (FONT, size).into_font());
        let y0 = 90;
        right.draw(&text("Legend", 10, y0 - 40, 19)).map_err(plot_error)?;
        for (i, (rgb, name, count)) in entries.iter().enumerate() {
            let y = y0 + 56 * i as i32;
            let colour = RGBColor(rgb[0], rgb[1], rgb[2]);
            right
                .draw(&Rectangle::new([(10, y), (32, y + 22)], colour.filled()))
                .map_err(plot_error)?;
            right.draw(&text(name, 42, y, 16)).map_err(plot_error)?;
            right.draw(&text(count, 42, y + 20, 14)).map_err(plot_error)?;
        }
        let notes = [
            format!("{} x {} = {} cells", grid.points, grid.points, thousands(total)),
            format!(
                "spacing {} \u{b5}m, height {} \u{b5}m",
                grid.spacing.micrometers_exact(),
                grid.height.micrometers_exact()
            ),
            format!("hull {}:", hull.name()),
            format!("  {under}"),
            format!("interior {}", thousands(labels.counts.get(Class::Interior))),
            format!("boundary {}", thousands(labels.counts.get(Class::Boundary))),
            format!("outside {}", thousands(labels.counts.get(Class::Outside))),
        ];
        for (i, note) in notes.iter().enumerate() {
            right
                .draw(&text(note, 10, y0 + 200 + 24 * i as i32, 14))
                .map_err(plot_error)?;
        }
        root.present().map_err(plot_error)?;
    }
    let p = grid.points as usize;
    paint_cells(&mut buf, w, plot_px, grid, |i1, i2| {
        cell_colour(Class::from_code(classes[i1 * p + i2]), hull)
    });
    // Cannot fail: `buf` was allocated above as exactly w * h * 3 bytes.
    Ok(RgbImage::from_raw(w, h, buf).expect("buffer sized for the image"))
}

/// Pixel ranges (x, y) of a plotting area.
pub type PlotPixels = (std::ops::Range<i32>, std::ops::Range<i32>);

/// The axes of a picture over the two-particle state space: x1 and x2 in micrometres from 0
/// to the channel height, with a title. Returns the plotting area's pixel range.
pub fn state_axes(
    area: &DrawingArea<BitMapBackend<'_>, plotters::coord::Shift>,
    title: String,
    h_um: f64,
) -> io::Result<PlotPixels> {
    let mut chart = ChartBuilder::on(area)
        .caption(title, (FONT, 22))
        .margin(16)
        .x_label_area_size(50)
        .y_label_area_size(64)
        .build_cartesian_2d(0f64..h_um, 0f64..h_um)
        .map_err(plot_error)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_label_formatter(&|v| format!("{v:.0}"))
        .y_label_formatter(&|v| format!("{v:.0}"))
        .x_desc("x\u{2081} (\u{b5}m)")
        .y_desc("x\u{2082} (\u{b5}m)")
        .label_style((FONT, 15))
        .axis_desc_style((FONT, 17))
        .draw()
        .map_err(plot_error)?;
    Ok(chart.plotting_area().get_pixel_range())
}

/// Paints every pixel of the plotting area `plot_px` of an RGB buffer `width` pixels wide with
/// `colour(i1, i2)` of the grid cell nearest the pixel's centre (0-based indices), and the
/// background between the last cell and the wall.
pub fn paint_cells(
    buf: &mut [u8],
    width: u32,
    plot_px: PlotPixels,
    grid: &Grid,
    colour: impl Fn(usize, usize) -> [u8; 3],
) {
    let (xr, yr) = plot_px;
    let (x0, x1, y0, y1) = (xr.start, xr.end, yr.start, yr.end);
    let h_um = grid.height.micrometers();
    let sp = grid.spacing.micrometers();
    let p = grid.points as i64;
    let index = |um: f64| -> Option<usize> {
        let k = (um / sp).round() as i64;
        (1..=p).contains(&k).then(|| (k - 1) as usize)
    };
    for py in y0..y1 {
        let x2 = h_um * (1.0 - (py - y0) as f64 / (y1 - y0) as f64) - 0.5 * h_um / (y1 - y0) as f64;
        for px in x0..x1 {
            let x1_um = h_um * ((px - x0) as f64 + 0.5) / (x1 - x0) as f64;
            let rgb = match (index(x1_um), index(x2)) {
                (Some(i1), Some(i2)) => colour(i1, i2),
                _ => BACKGROUND,
            };
            let o = ((py as u32 * width + px as u32) * 3) as usize;
            buf[o..o + 3].copy_from_slice(&rgb);
        }
    }
}
