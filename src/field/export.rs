//! The ideal field written in the input formats (`gridmap field export`): the velocity of the
//! reference particle (particle 1 of the physics), `H A_{1,u} u sin(2 pi u X / H)` um/s, at
//! sample positions chosen so that reading it back reproduces the ideal analyses exactly: the
//! sines are the exact ones of the grid (`grid::exact_sine_at`), and every number is written
//! in Rust's shortest form that reads back to the same `f64`.

use crate::physics::grid::exact_sine_at;
use crate::physics::model::{ModeSet, Physics};
use crate::physics::units::Length;
use serde::Serialize;
use std::fmt::Write;

crate::choice! {
    /// The file layouts `field export` writes (both are read by `--field`).
    #[derive(Serialize)]
    #[serde(rename_all = "lowercase")]
    pub enum Layout ("field file layout") {
        Wide = "wide": "`x (um),1 (um/s),2 (um/s),...`: one row per position.",
        Long = "long": "`mode,x (um),value (um/s)`: one row per (mode, position).",
    }
}

/// Where the samples lie: `X = k S` for `k = 0, 1, ...` while `X <= H` (the grid's points,
/// and the walls where they fall on the lattice), or `K` evenly spaced samples from wall to
/// wall.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Sampling {
    /// Every multiple of this spacing.
    Spacing(Length),
    /// This many samples, evenly spaced (at least two).
    Samples(u64),
}

/// The sample positions: `(k, num, den)` with the position `num / den` of the height, `k`
/// the multiple of the spacing (or the sample index).
pub fn positions(sampling: Sampling, height: Length) -> Option<Vec<(i64, i64, i64)>> {
    match sampling {
        Sampling::Samples(k) if k >= 2 => Some((0..k as i64).map(|i| (i, i, k as i64 - 1)).collect()),
        Sampling::Samples(_) => None,
        Sampling::Spacing(s) => {
            let (num, den) = s.ratio(&height)?;
            let (num, den) = (i64::try_from(num).ok()?, i64::try_from(den).ok()?);
            Some((0..=den / num).map(|k| (k, k * num, den)).collect())
        }
    }
}

/// The exported table: the rows of the ideal field.
pub struct Export {
    /// Sample positions, um.
    pub x_um: Vec<f64>,
    /// `velocity[j][k]`, um/s, for the `j`-th mode of the set at `x_um[k]`.
    pub velocity: Vec<Vec<f64>>,
    /// The modes of the set.
    pub modes: Vec<u32>,
}

impl Export {
    /// The ideal field of `physics` (particle 1) on the sampling.
    pub fn ideal(physics: &Physics, modes: &ModeSet, sampling: Sampling) -> Option<Export> {
        let height = physics.height;
        let samples = positions(sampling, height)?;
        let h_um = height.micrometers();
        let x_um = samples.iter().map(|&p| ideal_x_um(sampling, p, h_um)).collect();
        let velocity = modes
            .modes()
            .iter()
            .enumerate()
            .map(|(j, &u)| {
                let c = physics.coefficient(0, j) * u as f64 * h_um;
                samples.iter().map(|&(_, n, d)| c * exact_sine_at(n, d, u)).collect()
            })
            .collect();
        Some(Export {
            x_um,
            velocity,
            modes: modes.modes().to_vec(),
        })
    }

    /// The file's text in a layout, with a header saying what it is.
    pub fn text(&self, layout: Layout, about: &str) -> String {
        let mut out = String::new();
        for line in about.lines() {
            let _ = writeln!(out, "# {line}");
        }
        match layout {
            Layout::Wide => {
                out.push_str("x (um)");
                for u in &self.modes {
                    let _ = write!(out, ",{u} (um/s)");
                }
                out.push('\n');
                for (k, x) in self.x_um.iter().enumerate() {
                    let _ = write!(out, "{x}");
                    for v in &self.velocity {
                        let _ = write!(out, ",{}", v[k]);
                    }
                    out.push('\n');
                }
            }
            Layout::Long => {
                out.push_str("mode,x (um),value (um/s)\n");
                for (u, v) in self.modes.iter().zip(&self.velocity) {
                    for (x, v) in self.x_um.iter().zip(v) {
                        let _ = writeln!(out, "{u},{x},{v}");
                    }
                }
            }
        }
        out
    }
}

/// The position in um of a sample. For a spacing it is computed as the grid computes its
/// points (`k * spacing`), so that the two agree bit for bit.
fn ideal_x_um(sampling: Sampling, (k, num, den): (i64, i64, i64), h_um: f64) -> f64 {
    match sampling {
        Sampling::Spacing(s) => k as f64 * s.micrometers(),
        Sampling::Samples(_) => num as f64 * h_um / den as f64,
    }
}
