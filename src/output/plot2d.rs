//! Shared pieces of the state-space figures of global controllability: a square chart with
//! named axes, legends, a colour map and colour bar, and heatmaps painted pixel by pixel
//! under plotters' axes with markers drawn on top.

use super::figure::{FONT, ensure_font, plot_error};
use image::RgbImage;
use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use std::io;
use std::ops::Range;

pub type Area<'b> = DrawingArea<BitMapBackend<'b>, Shift>;
pub type Chart<'a, 'b> = ChartContext<'a, BitMapBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

pub fn rgb(c: [u8; 3]) -> RGBColor {
    RGBColor(c[0], c[1], c[2])
}

/// Ten distinguishable colours (matplotlib's tab10), for SCCs and trajectories.
pub const PALETTE: [[u8; 3]; 10] = [
    [31, 119, 180],
    [255, 127, 14],
    [44, 160, 44],
    [214, 39, 40],
    [148, 103, 189],
    [140, 86, 75],
    [227, 119, 194],
    [188, 189, 34],
    [23, 190, 207],
    [0, 0, 0],
];

/// Samples of the viridis colour map at t = 0, 1/8, ..., 1.
const VIRIDIS: [[u8; 3]; 9] = [
    [68, 1, 84],
    [72, 40, 120],
    [62, 73, 137],
    [49, 104, 142],
    [38, 130, 142],
    [31, 158, 137],
    [53, 183, 121],
    [110, 206, 88],
    [253, 231, 37],
];

/// Viridis (blue = low, yellow = high, as the paper's fig:pattern:k3), interpolated linearly.
pub fn viridis(t: f64) -> [u8; 3] {
    let t = if t.is_finite() { t.clamp(0.0, 1.0) } else { 0.0 };
    let f = t * 8.0;
    let i = (f.floor() as usize).min(7);
    let w = f - i as f64;
    let (a, b) = (VIRIDIS[i], VIRIDIS[i + 1]);
    std::array::from_fn(|c| (a[c] as f64 * (1.0 - w) + b[c] as f64 * w).round() as u8)
}

/// A chart of `x_range x y_range` with axes named `x_desc`, `y_desc` and a caption.
pub fn chart<'a, 'b>(
    area: &'a Area<'b>,
    caption: &str,
    x_range: Range<f64>,
    y_range: Range<f64>,
    (x_desc, y_desc): (&str, &str),
) -> io::Result<Chart<'a, 'b>> {
    let mut chart = ChartBuilder::on(area)
        .caption(caption, (FONT, 20))
        .margin(16)
        .x_label_area_size(50)
        .y_label_area_size(70)
        .build_cartesian_2d(x_range, y_range)
        .map_err(plot_error)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc(x_desc)
        .y_desc(y_desc)
        .label_style((FONT, 15))
        .axis_desc_style((FONT, 17))
        .draw()
        .map_err(plot_error)?;
    Ok(chart)
}

fn text(s: &str, x: i32, y: i32, size: u32) -> Text<'static, (i32, i32), String> {
    Text::new(s.to_string(), (x, y), (FONT, size).into_font())
}

/// Coloured markers with a line of text each, top-down from `y0`, then plain notes.
pub fn legend(area: &Area, title: &str, entries: &[([u8; 3], String)], notes: &[String], y0: i32) -> io::Result<()> {
    area.draw(&text(title, 10, y0 - 34, 18)).map_err(plot_error)?;
    for (i, (c, label)) in entries.iter().enumerate() {
        let y = y0 + 28 * i as i32;
        area.draw(&Rectangle::new([(10, y), (28, y + 18)], rgb(*c).filled()))
            .map_err(plot_error)?;
        area.draw(&text(label, 36, y + 1, 15)).map_err(plot_error)?;
    }
    let y1 = y0 + 28 * entries.len() as i32 + 20;
    for (i, n) in notes.iter().enumerate() {
        area.draw(&text(n, 10, y1 + 22 * i as i32, 14)).map_err(plot_error)?;
    }
    Ok(())
}

/// A vertical colour bar from `lo` (bottom) to `hi` (top) with five labelled ticks.
pub fn colour_bar(area: &Area, (lo, hi): (f64, f64), label: &str, top: i32, height: i32) -> io::Result<()> {
    let (x0, x1) = (20, 50);
    for py in 0..height {
        let t = 1.0 - py as f64 / (height - 1).max(1) as f64;
        area.draw(&Rectangle::new(
            [(x0, top + py), (x1, top + py + 1)],
            rgb(viridis(t)).filled(),
        ))
        .map_err(plot_error)?;
    }
    area.draw(&Rectangle::new([(x0, top), (x1, top + height)], BLACK.stroke_width(1)))
        .map_err(plot_error)?;
    for i in 0..=4 {
        let t = i as f64 / 4.0;
        let y = top + ((1.0 - t) * (height - 1) as f64).round() as i32;
        let v = lo + (hi - lo) * t;
        area.draw(&PathElement::new(vec![(x1, y), (x1 + 6, y)], BLACK))
            .map_err(plot_error)?;
        area.draw(&text(&format_tick(v), x1 + 10, y - 8, 14))
            .map_err(plot_error)?;
    }
    area.draw(&text(label, x0 - 6, top - 30, 16)).map_err(plot_error)?;
    Ok(())
}

fn format_tick(v: f64) -> String {
    let a = v.abs();
    if a == 0.0 {
        "0".into()
    } else if !(1e-3..1e4).contains(&a) {
        format!("{v:.2e}")
    } else if a >= 100.0 {
        format!("{v:.0}")
    } else if a >= 1.0 {
        format!("{v:.2}")
    } else {
        format!("{v:.4}")
    }
}

/// Maps chart coordinates to pixels of the plotting area (origin bottom-left).
#[derive(Clone, Debug)]
pub struct PixelMap {
    pub px: Range<i32>,
    pub py: Range<i32>,
    pub x: Range<f64>,
    pub y: Range<f64>,
}

impl PixelMap {
    pub fn to_px(&self, x: f64, y: f64) -> (i32, i32) {
        let fx = (x - self.x.start) / (self.x.end - self.x.start);
        let fy = (y - self.y.start) / (self.y.end - self.y.start);
        (
            self.px.start + (fx * (self.px.end - self.px.start) as f64).round() as i32,
            self.py.end - (fy * (self.py.end - self.py.start) as f64).round() as i32,
        )
    }

    /// The chart coordinates of a pixel's centre.
    pub fn chart_at(&self, px: i32, py: i32) -> (f64, f64) {
        let fx = ((px - self.px.start) as f64 + 0.5) / (self.px.end - self.px.start) as f64;
        let fy = ((self.py.end - 1 - py) as f64 + 0.5) / (self.py.end - self.py.start) as f64;
        (
            self.x.start + fx * (self.x.end - self.x.start),
            self.y.start + fy * (self.y.end - self.y.start),
        )
    }
}

/// What a heatmap figure shows.
pub struct Heatmap<'a> {
    pub caption: String,
    /// Both axes run over `0..range` (in `unit`).
    pub range: f64,
    pub axes: (&'a str, &'a str),
    /// Colour bar: value range and label.
    pub bar: ((f64, f64), String),
    pub legend: Vec<([u8; 3], String)>,
    pub notes: Vec<String>,
}

/// A square heatmap: `colour(x1, x2)` per pixel of the plotting area, axes, colour bar and
/// legend; then `overlay` draws on the whole image in pixel coordinates.
pub fn heatmap(
    spec: &Heatmap,
    colour: impl Fn(f64, f64) -> [u8; 3] + Sync,
    overlay: impl FnOnce(&Area, &PixelMap) -> io::Result<()>,
) -> io::Result<RgbImage> {
    ensure_font();
    let (w, h) = (1160u32, 860u32);
    let mut buf = vec![255u8; (w * h * 3) as usize];
    let map;
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        let (left, right) = root.split_horizontally(850);
        let c = chart(&left, &spec.caption, 0.0..spec.range, 0.0..spec.range, spec.axes)?;
        let (px, py) = c.plotting_area().get_pixel_range();
        map = PixelMap {
            px,
            py,
            x: 0.0..spec.range,
            y: 0.0..spec.range,
        };
        colour_bar(&right, spec.bar.0, &spec.bar.1, 80, 420)?;
        legend(&right, "", &spec.legend, &spec.notes, 560)?;
        root.present().map_err(plot_error)?;
    }
    for py in map.py.clone() {
        for px in map.px.clone() {
            let (x1, x2) = map.chart_at(px, py);
            let o = ((py as u32 * w + px as u32) * 3) as usize;
            buf[o..o + 3].copy_from_slice(&colour(x1, x2));
        }
    }
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        overlay(&root, &map)?;
        root.present().map_err(plot_error)?;
    }
    // Cannot fail: `buf` was allocated above as exactly w * h * 3 bytes.
    Ok(RgbImage::from_raw(w, h, buf).expect("buffer sized for the image"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn viridis_ends_and_pixel_map_round_trips() {
        assert_eq!(viridis(0.0), [68, 1, 84]);
        assert_eq!(viridis(1.0), [253, 231, 37]);
        assert_eq!(viridis(f64::NAN), [68, 1, 84]);
        let m = PixelMap {
            px: 100..500,
            py: 50..450,
            x: 0.0..1.0,
            y: 0.0..1.0,
        };
        assert_eq!(m.to_px(0.0, 0.0), (100, 450));
        assert_eq!(m.to_px(1.0, 1.0), (500, 50));
        let (x, y) = m.chart_at(100, 449);
        assert!(x < 0.01 && y < 0.01);
    }
}
