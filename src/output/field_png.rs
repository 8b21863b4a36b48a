//! `gridmap field show`: every mode's profile of a tabulated field, each scaled to its own peak
//! (the legend gives the peak in um/s), with its std band where the file has one, and its
//! equilibria on the axis: stable filled, unstable hollow, uncertain (inside the band) crossed.

use super::figure::{FONT, ensure_font, plot_error};
use super::sweep_png::LINE_COLOURS;
use crate::field::Tabulated;
use image::RgbImage;
use plotters::prelude::*;
use std::io;

/// The most modes drawn with their own legend entry; further ones are drawn, not named.
const LEGEND_MODES: usize = 12;

/// The figure of a tabulated field's profiles.
pub fn field_figure(field: &Tabulated, title: &str) -> io::Result<RgbImage> {
    ensure_font();
    let (w, h) = (1200u32, 750u32);
    let mut buf = vec![255u8; (w * h * 3) as usize];
    let lo = field.profiles.iter().map(|p| p.range().0).fold(f64::INFINITY, f64::min);
    let hi = field
        .profiles
        .iter()
        .map(|p| p.range().1)
        .fold(f64::NEG_INFINITY, f64::max);
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        let mut chart = ChartBuilder::on(&root)
            .caption(title, (FONT, 20))
            .margin(18)
            .x_label_area_size(72)
            .y_label_area_size(64)
            .build_cartesian_2d(lo..hi.max(lo + 1e-9), -1.25f64..1.25f64)
            .map_err(plot_error)?;
        chart
            .configure_mesh()
            .x_desc("position X in the channel (um)")
            .y_desc("velocity / the mode's peak (reference particle)")
            .label_style((FONT, 15))
            .axis_desc_style((FONT, 17))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()
            .map_err(plot_error)?;
        chart
            .draw_series(LineSeries::new([(lo, 0.0), (hi, 0.0)], BLACK.stroke_width(1)))
            .map_err(plot_error)?;
        for (j, p) in field.profiles.iter().enumerate() {
            let colour = LINE_COLOURS[j % LINE_COLOURS.len()];
            let peak = p.peak().max(f64::MIN_POSITIVE);
            if let Some(std) = &p.std_um_s {
                let upper = p
                    .x_um
                    .iter()
                    .zip(p.velocity_um_s())
                    .zip(std)
                    .map(|((&x, &v), &s)| (x, (v + s) / peak));
                let lower = p
                    .x_um
                    .iter()
                    .zip(p.velocity_um_s())
                    .zip(std)
                    .map(|((&x, &v), &s)| (x, (v - s) / peak));
                let band: Vec<(f64, f64)> = upper.chain(lower.rev()).collect();
                chart
                    .draw_series([Polygon::new(band, colour.mix(0.18).filled())])
                    .map_err(plot_error)?;
            }
            let line = p.x_um.iter().zip(p.velocity_um_s()).map(|(&x, &v)| (x, v / peak));
            let series = chart
                .draw_series(LineSeries::new(line, colour.stroke_width(2)))
                .map_err(plot_error)?;
            if j < LEGEND_MODES {
                series
                    .label(format!("{} (peak {:.3} um/s)", p.label, p.peak()))
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 22, y)], colour.stroke_width(2)));
            }
            for z in p.zeros() {
                let at = (z.x_um, 0.0);
                if z.uncertain {
                    chart
                        .draw_series([Cross::new(at, 6, colour.stroke_width(2))])
                        .map_err(plot_error)?;
                } else if z.stable {
                    chart
                        .draw_series([Circle::new(at, 5, colour.filled())])
                        .map_err(plot_error)?;
                } else {
                    chart
                        .draw_series([Circle::new(at, 5, colour.stroke_width(2))])
                        .map_err(plot_error)?;
                }
            }
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.9))
            .border_style(BLACK)
            .label_font((FONT, 14))
            .draw()
            .map_err(plot_error)?;
        let note = "equilibria on the axis: filled = stable, hollow = unstable, cross = inside the std band";
        root.draw(&Text::new(note, (80, h as i32 - 17), (FONT, 13)))
            .map_err(plot_error)?;
        root.present().map_err(plot_error)?;
    }
    // Cannot fail: `buf` was allocated above as exactly w * h * 3 bytes.
    Ok(RgbImage::from_raw(w, h, buf).expect("buffer sized for the image"))
}
