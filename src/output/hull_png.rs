//! The mode vectors f_u(x) at one state and their convex hull, one panel per mode count,
//! with the verdict (the paper's fig:example_cvxhull).

use super::figure::{FONT, ensure_font, plot_error};
use super::plot2d::{Area, PALETTE, chart, rgb};
use crate::kernels::class::Class;
use image::RgbImage;
use plotters::prelude::*;
use std::io;

pub use crate::analysis::authority::HullPanel as Panel;

/// The most panels one figure holds.
pub const MAX_PANELS: usize = 16;

/// `fig:example_cvxhull`: one panel per mode count, the mode vectors at `x` and their hull.
pub fn figure(panels: &[Panel], x: &[f64], h_um: f64) -> io::Result<RgbImage> {
    ensure_font();
    let side = 620u32;
    // A row of panels this wide is already past any screen, and keeps w * h * 3 in u32.
    if panels.is_empty() || panels.len() > MAX_PANELS {
        return Err(io::Error::new(
            io::ErrorKind::InvalidInput,
            format!("the figure takes 1 to {MAX_PANELS} panels, not {}", panels.len()),
        ));
    }
    let (w, h) = (side * panels.len() as u32, side + 70);
    let mut buf = vec![255u8; (w * h * 3) as usize];
    // One scale for every panel, so that they compare.
    let r = panels
        .iter()
        .flat_map(|p| p.vectors.iter().map(|v| v.abs().max_element()))
        .fold(0.0, f64::max)
        .max(f64::MIN_POSITIVE)
        * 1.2;
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        let (top, body) = root.split_vertically(60);
        top.draw(&Text::new(
            format!(
                "Mode vectors f_u(x) and co F(x) at x = ({:.4}, {:.4}) = ({:.1}, {:.1}) \u{b5}m",
                x[0],
                x[1],
                x[0] * h_um,
                x[1] * h_um
            ),
            (20, 18),
            (FONT, 22).into_font(),
        ))
        .map_err(plot_error)?;
        let areas = body.split_evenly((1, panels.len()));
        for (panel, area) in panels.iter().zip(&areas) {
            draw_panel(area, panel, r)?;
        }
        root.present().map_err(plot_error)?;
    }
    // Cannot fail: `buf` was allocated above as exactly w * h * 3 bytes.
    Ok(RgbImage::from_raw(w, h, buf).expect("buffer sized for the image"))
}

/// One panel: the axes, co F(x) (and the disc of speeds available in every direction where
/// it is locally controllable), the vectors, and 0 marked by the verdict's colour.
fn draw_panel(area: &Area<'_>, panel: &Panel, r: f64) -> io::Result<()> {
    let verdict = if panel.class == Class::Interior {
        format!(
            "locally controllable, {:.3} \u{b5}m/s in every direction",
            panel.authority
        )
    } else {
        format!("{}: not locally controllable", panel.class.name())
    };
    let caption = format!("N = {}: {verdict}", panel.modes);
    let axes = ("dx\u{2081}/dt (\u{b5}m/s)", "dx\u{2082}/dt (\u{b5}m/s)");
    let mut c = chart(area, &caption, -r..r, -r..r, axes)?;
    let grid = RGBColor(225, 225, 225);
    c.draw_series([
        PathElement::new(vec![(-r, 0.0), (r, 0.0)], grid),
        PathElement::new(vec![(0.0, -r), (0.0, r)], grid),
    ])
    .map_err(plot_error)?;
    if panel.hull.len() >= 3 {
        let pts: Vec<(f64, f64)> = panel.hull.iter().map(|v| (v.x, v.y)).collect();
        c.draw_series([Polygon::new(pts.clone(), RGBColor(46, 160, 67).mix(0.18).filled())])
            .map_err(plot_error)?;
        let mut closed = pts;
        closed.push(closed[0]);
        c.draw_series([PathElement::new(closed, RGBColor(46, 160, 67).stroke_width(2))])
            .map_err(plot_error)?;
    } else if panel.hull.len() == 2 {
        let pts: Vec<(f64, f64)> = panel.hull.iter().map(|v| (v.x, v.y)).collect();
        c.draw_series([PathElement::new(pts, RGBColor(46, 160, 67).stroke_width(2))])
            .map_err(plot_error)?;
    }
    if panel.class == Class::Interior {
        // The disc of radius `authority`: every velocity in it is available.
        let disc: Vec<(f64, f64)> = (0..=72)
            .map(|i| {
                let t = i as f64 / 72.0 * std::f64::consts::TAU;
                (panel.authority * t.cos(), panel.authority * t.sin())
            })
            .collect();
        c.draw_series([PathElement::new(disc, RGBColor(46, 160, 67).stroke_width(1))])
            .map_err(plot_error)?;
    }
    for (u, v) in panel.vectors.iter().enumerate() {
        let colour = rgb(PALETTE[u % PALETTE.len()]);
        c.draw_series([PathElement::new(vec![(0.0, 0.0), (v.x, v.y)], colour.stroke_width(3))])
            .map_err(plot_error)?;
        c.draw_series([Circle::new((v.x, v.y), 5, colour.filled())])
            .map_err(plot_error)?;
        c.draw_series([Text::new(
            format!("f{}", u + 1),
            (v.x + 0.03 * r, v.y + 0.03 * r),
            (FONT, 17).into_font(),
        )])
        .map_err(plot_error)?;
    }
    let origin = if panel.class == Class::Interior {
        RGBColor(46, 160, 67)
    } else {
        RGBColor(214, 39, 40)
    };
    c.draw_series([Cross::new((0.0, 0.0), 8, origin.stroke_width(3))])
        .map_err(plot_error)?;
    Ok(())
}
