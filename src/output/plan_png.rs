//! A plan over the controllability graph (`gridmap plan -o`): the simulated path in the
//! (X1, X2) plane in um, one colour per step, with the start, the equilibria visited and the
//! target marked and labelled.

use super::figure::{FONT, ensure_font, plot_error};
use super::plot2d::{PALETTE, chart, legend, rgb};
use crate::analysis::plan::Plan;
use crate::analysis::trajectory::sample;
use image::RgbImage;
use plotters::prelude::*;
use std::io;

/// Samples per step of the drawn path.
const SAMPLES: usize = 300;

/// The figure of a two-particle plan: its path over the plane.
pub fn figure(plan: &Plan) -> io::Result<RgbImage> {
    ensure_font();
    let (w, h) = (1160u32, 860u32);
    let h_um = plan.height_um;
    let mut buf = vec![255u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        let (left, right) = root.split_horizontally(850);
        let caption = format!(
            "Plan over G_{}{}: {} -> {} in {:.1} s",
            plan.modes,
            if plan.switching { " (switching)" } else { "" },
            plan.from.label,
            plan.to.label,
            plan.total_time_s
        );
        let axes = ("X\u{2081} (\u{b5}m)", "X\u{2082} (\u{b5}m)");
        let mut c = chart(&left, &caption, 0.0..h_um, 0.0..h_um, axes)?;
        let faint = RGBColor(200, 200, 200).stroke_width(1);
        let mid = h_um / 2.0;
        c.draw_series([
            PathElement::new(vec![(mid, 0.0), (mid, h_um)], faint),
            PathElement::new(vec![(0.0, mid), (h_um, mid)], faint),
        ])
        .map_err(plot_error)?;
        let mut entries = Vec::new();
        for (s, (seg, step)) in plan.segments.iter().zip(&plan.schedule).enumerate() {
            let colour = PALETTE[s % PALETTE.len()];
            let pts: Vec<(f64, f64)> = sample(seg, SAMPLES)
                .into_iter()
                .map(|(_, x)| (x[0] * h_um, x[1] * h_um))
                .collect();
            c.draw_series(LineSeries::new(pts, rgb(colour).stroke_width(3)))
                .map_err(plot_error)?;
            entries.push((
                colour,
                format!(
                    "step {}: mode {} for {:.2} s, to {}",
                    s + 1,
                    step.mode,
                    step.duration_s,
                    step.to
                ),
            ));
        }
        let font = (FONT, 15).into_font();
        let mark = |p: &[f64], label: String, size: i32, filled: bool| {
            let style = if filled { BLACK.filled() } else { BLACK.stroke_width(2) };
            EmptyElement::at((p[0], p[1])) + Circle::new((0, 0), size, style) + Text::new(label, (8, -18), font.clone())
        };
        let mut marks = vec![mark(&plan.from.x_um, format!("start {}", plan.from.label), 6, true)];
        for hop in &plan.hops {
            marks.push(mark(&hop.to_um, hop.to.clone(), 5, false));
        }
        c.draw_series(marks).map_err(plot_error)?;
        let t = &plan.to.x_um;
        c.draw_series([Cross::new((t[0], t[1]), 10, RED.stroke_width(3))])
            .map_err(plot_error)?;
        let notes = vec![
            "filled dot: start; circles: equilibria visited".to_string(),
            format!("red cross: target {}", plan.to.label),
            format!("simulated end {:.1e} um from it", plan.verified.error_um),
            "grey lines: X_i = H/2, a node of every mode".to_string(),
            format!("H = {h_um} \u{b5}m"),
        ];
        legend(&right, "Schedule", &entries, &notes, 90)?;
        root.present().map_err(plot_error)?;
    }
    // Cannot fail: `buf` was allocated above as exactly w * h * 3 bytes.
    Ok(RgbImage::from_raw(w, h, buf).expect("buffer sized for the image"))
}
