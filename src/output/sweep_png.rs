//! The multi-particle sweep as the paper's `fig:multiple_part`: the controllable percentage
//! against the number of modes, one line per particle count, the 95 % Wilson bounds dashed.

use super::figure::{FONT, ensure_font, plot_error};
use crate::analysis::sweep::SweepRecord;
use image::RgbImage;
use plotters::prelude::*;
use std::io;

/// A colour per line, distinguishable for up to ten particle counts, then repeating.
pub(crate) const LINE_COLOURS: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

/// The figure; `title_note` goes under the title (samples, seed, positions).
pub fn sweep_figure(records: &[SweepRecord], title_note: &str) -> io::Result<RgbImage> {
    ensure_font();
    let (w, h) = (1100u32, 760u32);
    let mut buf = vec![255u8; (w * h * 3) as usize];
    let n_lo = records.iter().map(|r| r.modes).min().unwrap_or(1);
    let n_hi = records.iter().map(|r| r.modes).max().unwrap_or(2).max(n_lo + 1);
    let mut particles: Vec<u32> = records.iter().map(|r| r.particles).collect();
    particles.dedup();
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        let mut chart = ChartBuilder::on(&root)
            .caption(
                format!("Locally controllable samples against the number of modes ({title_note})"),
                (FONT, 20),
            )
            .margin(18)
            .x_label_area_size(50)
            .y_label_area_size(64)
            .build_cartesian_2d(n_lo as f64 - 0.3..n_hi as f64 + 0.3, 0f64..100f64)
            .map_err(plot_error)?;
        chart
            .configure_mesh()
            .x_labels((n_hi - n_lo + 1).min(25) as usize)
            .x_label_formatter(&|v| format!("{v:.0}"))
            .y_label_formatter(&|v| format!("{v:.0}"))
            .x_desc("modes N (modes 1..N played)")
            .y_desc("locally controllable (%), 95 % Wilson bounds dashed")
            .label_style((FONT, 15))
            .axis_desc_style((FONT, 17))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()
            .map_err(plot_error)?;
        for (i, &p) in particles.iter().enumerate() {
            let colour = LINE_COLOURS[i % LINE_COLOURS.len()];
            let rows: Vec<&SweepRecord> = records.iter().filter(|r| r.particles == p).collect();
            let line = |f: fn(&SweepRecord) -> f64| rows.iter().map(move |r| (r.modes as f64, f(r)));
            chart
                .draw_series(LineSeries::new(line(|r| r.percent), colour.stroke_width(2)))
                .map_err(plot_error)?
                .label(format!("p = {p}"))
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 22, y)], colour.stroke_width(2)));
            chart
                .draw_series(line(|r| r.percent).map(|pt| Circle::new(pt, 3, colour.filled())))
                .map_err(plot_error)?;
            for bound in [(|r: &SweepRecord| r.wilson_low) as fn(&SweepRecord) -> f64, |r| {
                r.wilson_high
            }] {
                chart
                    .draw_series(DashedLineSeries::new(line(bound), 6, 4, colour.stroke_width(1)))
                    .map_err(plot_error)?;
            }
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font((FONT, 15))
            .draw()
            .map_err(plot_error)?;
        root.present().map_err(plot_error)?;
    }
    // Cannot fail: `buf` was allocated above as exactly w * h * 3 bytes.
    Ok(RgbImage::from_raw(w, h, buf).expect("buffer sized for the image"))
}
