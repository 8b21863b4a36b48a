//! The two heatmaps over the two-particle state space: the Gorkov potential of one mode
//! (the paper's fig:pattern:k3) and the control authority map (beyond the paper).

use super::plot2d::{Heatmap, heatmap, viridis};
use crate::analysis::authority::AuthoritySummary;
use crate::physics::grid::Grid;
use crate::physics::model::Physics;
use image::RgbImage;
use plotters::prelude::*;
use std::f64::consts::PI;
use std::io;

const AXES_UM: (&str, &str) = ("x\u{2081} (\u{b5}m)", "x\u{2082} (\u{b5}m)");

/// Not locally controllable: no authority.
const NONE: [u8; 3] = [205, 205, 205];

/// `U(x, u) = sum_i (3/2) V_i E_{ac,u} Phi_i cos(2 pi u x_i)` (section II.A), J, at scaled `x`.
pub fn gorkov_potential(physics: &Physics, mode: u32, x: &[f64]) -> f64 {
    let e = physics.energy[mode as usize - 1];
    physics
        .particles
        .iter()
        .zip(x)
        .map(|(p, &xi)| {
            let a = p.radius.meters();
            let volume = 4.0 / 3.0 * PI * a * a * a;
            1.5 * volume * e * p.contrast * (2.0 * PI * mode as f64 * xi).cos()
        })
        .sum()
}

/// The equilibria of mode `u` for one particle: where `sin(2 pi u x) = 0` in `[0, 1]`, split
/// into stable and unstable by the sign of the contrast factor (positive: the odd multiples
/// of `1/(2u)`, the pressure nodes; negative: the multiples of `1/u`).
fn equilibria_1d(mode: u32, contrast: f64) -> (Vec<f64>, Vec<f64>) {
    let (mut stable, mut unstable) = (Vec::new(), Vec::new());
    for m in 0..=2 * mode {
        let x = m as f64 / (2 * mode) as f64;
        if (m % 2 == 1) == (contrast > 0.0) {
            stable.push(x);
        } else {
            unstable.push(x);
        }
    }
    (stable, unstable)
}

/// fig:pattern:k3: the potential over `[0, H]^2` with a colour bar, stable equilibria as red
/// crosses and unstable ones (saddles and maxima) as blue circles.
pub fn potential_figure(physics: &Physics, mode: u32, pixels: u32) -> io::Result<RgbImage> {
    let h_um = physics.height.micrometers();
    // |U| <= sum_i |(3/2) V_i E Phi_i|, reached at the equilibria.
    let amplitude: f64 = (0..2)
        .map(|i| {
            let mut x = [0.25 / mode as f64; 2];
            x[i] = 0.0;
            gorkov_potential(physics, mode, &x).abs()
        })
        .sum();
    let lo = -amplitude;
    let (e1, e2) = (
        equilibria_1d(mode, physics.particles[0].contrast),
        equilibria_1d(mode, physics.particles[1].contrast),
    );
    let spec = Heatmap {
        caption: format!("Gorkov potential U(x, {mode}) of two particles"),
        range: h_um,
        axes: AXES_UM,
        bar: ((lo * 1e18, amplitude * 1e18), "U (aJ = 1e-18 J)".into()),
        legend: vec![
            ([214, 39, 40], "stable equilibria (crosses)".into()),
            ([40, 70, 200], "unstable equilibria (circles)".into()),
        ],
        notes: vec![
            format!("mode u = {mode}, H = {h_um} \u{b5}m"),
            format!(
                "radii {}, {}; contrast {}, {}",
                physics.particles[0].radius,
                physics.particles[1].radius,
                physics.particles[0].contrast,
                physics.particles[1].contrast
            ),
            format!("E_ac = {} J/m\u{b3}", physics.energy[mode as usize - 1]),
            "yellow: high, blue: low potential".into(),
            format!("{} x {} stable points (E_{mode})", e1.0.len(), e2.0.len()),
        ],
    };
    let scale = pixels as f64 / 600.0;
    heatmap(
        &spec,
        |x1, x2| {
            // Quantise to the requested resolution, then colour.
            let q = |v: f64| ((v / h_um * pixels as f64).floor() + 0.5) / pixels as f64;
            let u = gorkov_potential(physics, mode, &[q(x1), q(x2)]);
            viridis((u - lo) / (amplitude - lo).max(f64::MIN_POSITIVE))
        },
        |root, map| {
            let size = (7.0 * scale.clamp(0.7, 1.5)) as i32;
            for &a in &e1.0 {
                for &b in &e2.0 {
                    let p = map.to_px(a * h_um, b * h_um);
                    root.draw(&Cross::new(p, size, RGBColor(214, 39, 40).stroke_width(3)))
                        .map_err(super::figure::plot_error)?;
                }
            }
            let all = |e: &(Vec<f64>, Vec<f64>)| {
                let mut v: Vec<f64> = e.0.iter().chain(&e.1).copied().collect();
                v.sort_by(f64::total_cmp);
                v
            };
            for &a in &all(&e1) {
                for &b in &all(&e2) {
                    if e1.0.contains(&a) && e2.0.contains(&b) {
                        continue;
                    }
                    let p = map.to_px(a * h_um, b * h_um);
                    root.draw(&Circle::new(p, size - 2, RGBColor(40, 70, 200).stroke_width(2)))
                        .map_err(super::figure::plot_error)?;
                }
            }
            Ok(())
        },
    )
}

/// The authority map: viridis from 0 to the largest value, grey where not controllable.
pub fn authority_figure(grid: &Grid, values: &[f64], s: &AuthoritySummary, modes: &str) -> io::Result<RgbImage> {
    let h_um = grid.height.micrometers();
    let sp = grid.spacing.micrometers();
    let p = grid.points as i64;
    let spec = Heatmap {
        caption: format!("Control authority by mode mixing, modes {modes}"),
        range: h_um,
        axes: AXES_UM,
        bar: ((0.0, s.max_um_per_s), "speed in the worst direction (\u{b5}m/s)".into()),
        legend: vec![(NONE, "0: not locally controllable".into())],
        notes: vec![
            format!(
                "{} x {} grid, spacing {} \u{b5}m",
                grid.points,
                grid.points,
                grid.spacing.micrometers_exact()
            ),
            format!("controllable {:.1} % of cells", s.percent_controllable),
            match s.argmax_um {
                Some([x1, x2]) => format!("max {:.4} \u{b5}m/s at ({x1:.0}, {x2:.0}) \u{b5}m", s.max_um_per_s),
                None => "no controllable cell".into(),
            },
            format!("median {:.4}, p90 {:.4} \u{b5}m/s", s.median_um_per_s, s.p90_um_per_s),
            "distance from 0 to the boundary of co F(x)".into(),
        ],
    };
    let index = |um: f64| -> Option<usize> {
        let k = (um / sp).round() as i64;
        (1..=p).contains(&k).then(|| (k - 1) as usize)
    };
    heatmap(
        &spec,
        |x1, x2| match (index(x1), index(x2)) {
            (Some(i1), Some(i2)) => {
                let v = values[i1 * p as usize + i2];
                if v > 0.0 { viridis(v / s.max_um_per_s) } else { NONE }
            }
            _ => super::figure::BACKGROUND,
        },
        |_, _| Ok(()),
    )
}
