//! Trajectories in the (x1, x2) plane over the stable equilibria and the region-of-attraction
//! grid of the modes played (the paper's fig:u1,N3 and fig:steady_switch).

use super::figure::{ensure_font, plot_error};
use super::plot2d::{PALETTE, chart, legend, rgb};
use crate::analysis::trajectory::{Trajectories, sample};
use crate::physics::equilibria::Equilibrium;
use crate::physics::model::ModeSet;
use image::RgbImage;
use plotters::prelude::*;
use std::io;

/// One trajectory: its label and, per step, the mode and the sampled path.
pub struct Path {
    /// Its name in the legend.
    pub label: String,
    /// Per step: the mode and the sampled (x1, x2) path.
    pub segments: Vec<(u32, Vec<(f64, f64)>)>,
}

impl Path {
    /// The paths of every run, `samples` points per step, labelled by start and modes.
    pub fn of_runs(t: &Trajectories, samples: usize) -> Vec<Path> {
        t.runs
            .iter()
            .map(|run| Path {
                label: format!(
                    "from {} ({})",
                    Equilibrium(run.from.clone()).label(),
                    run.segments
                        .iter()
                        .map(|s| format!("u={}", s.mode))
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
                segments: run
                    .segments
                    .iter()
                    .map(|seg| {
                        (
                            seg.mode,
                            sample(seg, samples).into_iter().map(|(_, x)| (x[0], x[1])).collect(),
                        )
                    })
                    .collect(),
            })
            .collect()
    }
}

/// The modes whose equilibria and borders are drawn: those played, and `extra`.
pub fn modes_drawn(t: &Trajectories, extra: Option<&ModeSet>) -> Vec<u32> {
    let mut modes: Vec<u32> = t.runs.iter().flat_map(|r| r.segments.iter().map(|s| s.mode)).collect();
    modes.extend(extra.iter().flat_map(|m| m.modes().iter().copied()));
    modes.sort_unstable();
    modes.dedup();
    modes
}

/// Light colours for the cell borders and equilibria of each mode played.
const MODE_SHADES: [[u8; 3]; 4] = [[150, 150, 150], [230, 160, 90], [120, 170, 220], [150, 200, 130]];

/// Two-particle trajectories over the plane (`h_um` the height), with the cell borders of `modes`.
pub fn figure(paths: &[Path], modes: &[u32], h_um: f64) -> io::Result<RgbImage> {
    ensure_font();
    let (w, h) = (1160u32, 860u32);
    let mut buf = vec![255u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        let (left, right) = root.split_horizontally(850);
        let axes = ("x\u{2081} = X\u{2081}/H", "x\u{2082} = X\u{2082}/H");
        let list: Vec<String> = modes.iter().map(|u| u.to_string()).collect();
        let caption = format!("Trajectories over E_k and R_k, k = {}", list.join(", "));
        let mut c = chart(&left, &caption, 0.0..1.0, 0.0..1.0, axes)?;
        let mut entries = Vec::new();
        // Higher modes first, with smaller dots, so that the coarser grids stay visible on top.
        for (m, &k) in modes.iter().enumerate().rev() {
            let shade = MODE_SHADES[m % MODE_SHADES.len()];
            let style = rgb(shade).stroke_width(1);
            // Borders j/k of the regions of attraction R_k.
            for j in 1..k {
                let b = j as f64 / k as f64;
                c.draw_series([
                    PathElement::new(vec![(b, 0.0), (b, 1.0)], style),
                    PathElement::new(vec![(0.0, b), (1.0, b)], style),
                ])
                .map_err(plot_error)?;
            }
            let stable: Vec<(f64, f64)> = (1..=k)
                .flat_map(|i| {
                    (1..=k).map(move |j| ((2 * i - 1) as f64 / (2 * k) as f64, (2 * j - 1) as f64 / (2 * k) as f64))
                })
                .collect();
            let radius = 4 + 2 * (modes.len() - 1 - m) as i32;
            c.draw_series(stable.into_iter().map(|p| Circle::new(p, radius, rgb(shade).filled())))
                .map_err(plot_error)?;
            entries.insert(0, (shade, format!("E_{k} (dots), borders of R_{k} (lines)")));
        }
        for (i, path) in paths.iter().enumerate() {
            let colour = rgb(PALETTE[i % PALETTE.len()]);
            for (s, (_, pts)) in path.segments.iter().enumerate() {
                let style = if s % 2 == 0 {
                    colour.stroke_width(3)
                } else {
                    colour.mix(0.6).stroke_width(3)
                };
                c.draw_series(LineSeries::new(pts.iter().copied(), style))
                    .map_err(plot_error)?;
                if let Some(&p) = pts.first() {
                    let marker = if s == 0 {
                        Rectangle::new(
                            [(p.0 - 0.008, p.1 - 0.008), (p.0 + 0.008, p.1 + 0.008)],
                            colour.filled(),
                        )
                    } else {
                        Rectangle::new([(p.0 - 0.006, p.1 - 0.006), (p.0 + 0.006, p.1 + 0.006)], BLACK.filled())
                    };
                    c.draw_series([marker]).map_err(plot_error)?;
                }
            }
            if let Some(&p) = path.segments.last().and_then(|s| s.1.last()) {
                c.draw_series([Cross::new(p, 9, colour.stroke_width(3))])
                    .map_err(plot_error)?;
            }
            entries.push((PALETTE[i % PALETTE.len()], path.label.clone()));
        }
        let notes = vec![
            "square: start; black square: a switch".to_string(),
            "cross: final state".to_string(),
            "lighter line: every second step".to_string(),
            format!("H = {h_um} \u{b5}m"),
        ];
        legend(&right, "Legend", &entries, &notes, 90)?;
        root.present().map_err(plot_error)?;
    }
    // Cannot fail: `buf` was allocated above as exactly w * h * 3 bytes.
    Ok(RgbImage::from_raw(w, h, buf).expect("buffer sized for the image"))
}
