//! Pictures of steering: one run's path over the two-particle local-controllability map, or
//! its coordinates against time (p > 2); and a study's success rate S against the
//! controllable share R and against 1 - p/N.

use super::figure::{BLUE, GREEN, RED, ensure_font, plot_error};
use super::map_png::{cell_colour, paint_cells, state_axes};
use super::plot2d::{PALETTE, chart, legend, rgb};
use crate::kernels::class::{Class, Hull};
use crate::physics::grid::Grid;
use crate::steer::simulate::Run;
use crate::steer::trials::CellReport;
use image::RgbImage;
use plotters::prelude::*;
use std::io;

/// What the figure says of the run.
pub struct RunLabels {
    /// The figure's title.
    pub title: String,
    /// Lines of notes beside the legend.
    pub notes: Vec<String>,
}

fn finish(w: u32, h: u32, buf: Vec<u8>) -> RgbImage {
    // Cannot fail: every caller allocates `buf` as exactly w * h * 3 bytes.
    RgbImage::from_raw(w, h, buf).expect("buffer sized for the image")
}

/// The path of a two-particle run in the (x1, x2) plane over the map of `classes` (strict
/// hull) on `grid`, with start, target and the tolerance box.
pub fn path_over_map(
    grid: &Grid,
    classes: &[u8],
    run: &Run,
    tolerance_um: f64,
    labels: &RunLabels,
) -> io::Result<RgbImage> {
    ensure_font();
    let (w, h) = (1180u32, 860u32);
    let mut buf = vec![255u8; (w * h * 3) as usize];
    let h_um = grid.height.micrometers();
    let plot_px;
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        let (left, right) = root.split_horizontally(850);
        plot_px = state_axes(&left, labels.title.clone(), h_um)?;
        let entries = [
            (GREEN, "locally controllable".to_string()),
            (RED, "not locally controllable".to_string()),
            (BLUE, "degenerate (no interior)".to_string()),
            ([0, 0, 0], "path (tracked each step)".to_string()),
            ([255, 255, 255], "start: circle, target: square".to_string()),
        ];
        legend(&right, "Legend", &entries, &labels.notes, 80)?;
        root.present().map_err(plot_error)?;
    }
    let p = grid.points as usize;
    paint_cells(&mut buf, w, plot_px.clone(), grid, |i1, i2| {
        cell_colour(Class::from_code(classes[i1 * p + i2]), Hull::Strict)
    });
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        let (xr, yr) = plot_px;
        let to_px = |x: &[f64]| {
            let px = xr.start as f64 + x[0] / h_um * (xr.end - xr.start) as f64;
            let py = yr.end as f64 - x[1] / h_um * (yr.end - yr.start) as f64;
            (px.round() as i32, py.round() as i32)
        };
        let mut points: Vec<(i32, i32)> = run.steps.iter().map(|s| to_px(&s.x_um)).collect();
        points.push(to_px(&run.end_um));
        root.draw(&PathElement::new(points, BLACK.stroke_width(2)))
            .map_err(plot_error)?;
        let (sx, sy) = to_px(&run.from_um);
        root.draw(&Circle::new((sx, sy), 7, WHITE.filled()))
            .map_err(plot_error)?;
        root.draw(&Circle::new((sx, sy), 7, BLACK.stroke_width(2)))
            .map_err(plot_error)?;
        let lo = to_px(&[run.to_um[0] - tolerance_um, run.to_um[1] - tolerance_um]);
        let hi = to_px(&[run.to_um[0] + tolerance_um, run.to_um[1] + tolerance_um]);
        let (tx, ty) = to_px(&run.to_um);
        let r = ((hi.0 - lo.0) / 2).max(5);
        root.draw(&Rectangle::new([(tx - r, ty - r), (tx + r, ty + r)], WHITE.filled()))
            .map_err(plot_error)?;
        root.draw(&Rectangle::new(
            [(tx - r, ty - r), (tx + r, ty + r)],
            BLACK.stroke_width(2),
        ))
        .map_err(plot_error)?;
        root.present().map_err(plot_error)?;
    }
    Ok(finish(w, h, buf))
}

/// Each coordinate of a run against time, its target dashed (any number of particles; the
/// first ten in colour, the rest grey).
pub fn coordinates_over_time(run: &Run, h_um: f64, labels: &RunLabels) -> io::Result<RgbImage> {
    ensure_font();
    let (w, h) = (1180u32, 760u32);
    let mut buf = vec![255u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        let (left, right) = root.split_horizontally(880);
        let t_end = run.time_s.max(1e-9);
        let mut c = chart(
            &left,
            &labels.title,
            0.0..t_end,
            0.0..h_um,
            ("time (s)", "position (\u{b5}m)"),
        )?;
        let p = run.from_um.len();
        for i in 0..p {
            let colour = PALETTE.get(i).map_or(RGBColor(170, 170, 170), |&c| rgb(c));
            let mut line: Vec<(f64, f64)> = run.steps.iter().map(|s| (s.t_s, s.x_um[i])).collect();
            line.push((run.time_s, run.end_um[i]));
            c.draw_series(LineSeries::new(line, colour.stroke_width(2)))
                .map_err(plot_error)?;
            let target = run.to_um[i];
            let dashes = (0..40).map(|k| {
                let a = t_end * k as f64 / 40.0;
                PathElement::new(vec![(a, target), (a + t_end / 80.0, target)], colour.stroke_width(1))
            });
            c.draw_series(dashes).map_err(plot_error)?;
        }
        let entries: Vec<([u8; 3], String)> = (0..p.min(PALETTE.len()))
            .map(|i| (PALETTE[i], format!("particle {} (target dashed)", i + 1)))
            .collect();
        legend(&right, "Legend", &entries, &labels.notes, 80)?;
        root.present().map_err(plot_error)?;
    }
    Ok(finish(w, h, buf))
}

/// A study: S against R (left) and against 1 - p/N (right), one colour per policy, 95 %
/// Wilson intervals of S as bars, the line S = x dashed.
/// One panel of the trials figure: its area, caption, x axis and the x of a cell.
type Panel<'a, A> = (&'a A, String, &'static str, fn(&CellReport) -> f64);

/// The figure of a steering study: success rate against each cell's controllable share and
/// against `1 - p/N`, one colour per policy.
pub fn trials_figure(cells: &[CellReport], title: &str, notes: &[String]) -> io::Result<RgbImage> {
    ensure_font();
    let (w, h) = (1500u32, 700u32);
    let mut buf = vec![255u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        let (plots, right) = root.split_horizontally(1180);
        let (a, b) = plots.split_horizontally(590);
        let mut policies: Vec<_> = cells.iter().map(|c| c.cell.policy).collect();
        policies.dedup();
        policies.sort_by_key(|p| p.name());
        policies.dedup();
        let panels: [Panel<'_, _>; 2] = [
            (
                &a,
                format!("{title}: S against R"),
                "R, locally controllable share of the starts",
                |c| c.controllable,
            ),
            (&b, format!("{title}: S against 1 - p/N"), "1 - p/N", |c| {
                c.one_minus_p_over_n.max(0.0)
            }),
        ];
        for (area, caption, x_desc, x_of) in panels {
            let mut c = chart(area, &caption, 0.0..1.0, 0.0..1.0, (x_desc, "S, success rate"))?;
            let diagonal = (0..25).map(|k| {
                let s = k as f64 / 25.0;
                PathElement::new(
                    vec![(s, s), (s + 0.02, s + 0.02)],
                    RGBColor(120, 120, 120).stroke_width(1),
                )
            });
            c.draw_series(diagonal).map_err(plot_error)?;
            for (k, policy) in policies.iter().enumerate() {
                let colour = rgb(PALETTE[k % PALETTE.len()]);
                let mine: Vec<&CellReport> = cells.iter().filter(|c| c.cell.policy == *policy).collect();
                c.draw_series(mine.iter().map(|r| {
                    let x = x_of(r);
                    PathElement::new(
                        vec![(x, r.success_ci95.0), (x, r.success_ci95.1)],
                        colour.stroke_width(1),
                    )
                }))
                .map_err(plot_error)?;
                c.draw_series(
                    mine.iter()
                        .map(|r| Circle::new((x_of(r), r.success), 4, colour.filled())),
                )
                .map_err(plot_error)?;
            }
        }
        let entries: Vec<([u8; 3], String)> = policies
            .iter()
            .enumerate()
            .map(|(k, p)| (PALETTE[k % PALETTE.len()], format!("policy {}", p.name())))
            .collect();
        let mut all_notes = vec![
            "bars: 95 % Wilson interval of S".to_string(),
            "dashed: S = x".to_string(),
        ];
        all_notes.extend(notes.iter().cloned());
        legend(&right, "Legend", &entries, &all_notes, 80)?;
        root.present().map_err(plot_error)?;
    }
    Ok(finish(w, h, buf))
}
