//! The physical model of the paper, section II: eq. (3)-(5).
//!
//! Under mode `u` particle `i` moves as `dx_i/dt = A_{i,u} u sin(2 pi u x_i)` in the scaled
//! coordinate `x_i = X_i / H`, with `A_{i,u} = c_{i,u} / H` and
//! `c_{i,u} = pi a_i^2 Phi_i E_{ac,u} / (2 H eta)` (eq. (4)).

use crate::units::Length;
use std::f64::consts::PI;

/// The largest mode number accepted: keeps the integer reduction `u * k * s mod M` inside
/// 32 bits for every grid the tool accepts (see `grid::MAX_PERIOD`).
pub const MAX_MODE: u32 = 1024;

/// The modes that may be played, sorted, distinct, each in `1..=MAX_MODE`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ModeSet(Vec<u32>);

impl ModeSet {
    /// Modes `1..=n`.
    pub fn first(n: u32) -> Result<ModeSet, String> {
        if n == 0 {
            return Err("needs at least one mode, got 0".into());
        }
        if n > MAX_MODE {
            return Err(format!("at most {MAX_MODE} modes are supported, got {n}"));
        }
        Ok(ModeSet((1..=n).collect()))
    }

    pub fn from_modes(mut modes: Vec<u32>) -> Result<ModeSet, String> {
        if let Some(&bad) = modes.iter().find(|&&u| u == 0 || u > MAX_MODE) {
            return Err(format!("mode numbers run from 1 to {MAX_MODE}, got {bad}"));
        }
        if modes.is_empty() {
            return Err("needs at least one mode".into());
        }
        modes.sort_unstable();
        modes.dedup();
        Ok(ModeSet(modes))
    }

    /// `1,3,5-9`: single modes and inclusive ranges, in any order; repeats are merged.
    pub fn parse_list(text: &str) -> Result<ModeSet, String> {
        let mut modes = Vec::new();
        for part in text.split(',') {
            let part = part.trim();
            let bad = || format!("'{part}' in '{text}' is neither a mode number nor a range like 5-9");
            match part.split_once('-') {
                Some((a, b)) => {
                    let (a, b): (u32, u32) = (
                        a.trim().parse().map_err(|_| bad())?,
                        b.trim().parse().map_err(|_| bad())?,
                    );
                    if a > b {
                        return Err(format!("range '{part}' in '{text}' runs backwards"));
                    }
                    if b > MAX_MODE {
                        return Err(format!("mode numbers run from 1 to {MAX_MODE}, got {b}"));
                    }
                    modes.extend(a..=b);
                }
                None => modes.push(part.parse().map_err(|_| bad())?),
            }
        }
        ModeSet::from_modes(modes)
    }

    pub fn modes(&self) -> &[u32] {
        &self.0
    }

    pub fn len(&self) -> usize {
        self.0.len()
    }

    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }

    /// `1-5` or `1,3,5-9`: the shortest list of runs.
    pub fn describe(&self) -> String {
        let mut parts = Vec::new();
        let mut i = 0;
        while i < self.0.len() {
            let mut j = i;
            while j + 1 < self.0.len() && self.0[j + 1] == self.0[j] + 1 {
                j += 1;
            }
            parts.push(if j > i {
                format!("{}-{}", self.0[i], self.0[j])
            } else {
                self.0[i].to_string()
            });
            i = j + 1;
        }
        parts.join(",")
    }
}

/// One particle of eq. (4).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Particle {
    pub radius: Length,
    /// Acoustic contrast factor Phi (dimensionless, either sign, nonzero).
    pub contrast: f64,
}

/// Defaults a user expects (DESIGN.md section 1).
pub mod defaults {
    pub const HEIGHT_UM: i64 = 800;
    pub const SPACING_UM: i64 = 5;
    pub const RADII_UM: [i64; 2] = [1, 2];
    /// Polystyrene-like particles in water.
    pub const CONTRAST: f64 = 0.17;
    /// Acoustic energy density of every mode, J/m^3.
    pub const ENERGY: f64 = 10.0;
    /// Water, Pa s.
    pub const VISCOSITY: f64 = 0.89e-3;
}

/// The device: channel, fluid, particles and the energy of each mode.
#[derive(Clone, Debug, PartialEq)]
pub struct Physics {
    pub height: Length,
    pub viscosity: f64,
    pub particles: Vec<Particle>,
    /// E_ac of each mode of the mode set, in the same order, J/m^3, positive.
    pub energy: Vec<f64>,
}

impl Physics {
    /// `A_{i,u}` of particle `i` under the `j`-th mode of the set, in 1/s (eq. (4) over H).
    pub fn coefficient(&self, i: usize, j: usize) -> f64 {
        let h = self.height.meters();
        let a = self.particles[i].radius.meters();
        PI * a * a * self.particles[i].contrast * self.energy[j] / (2.0 * h * h * self.viscosity)
    }

    /// The velocity field `f_u(x)` of eq. (12), 1/s in scaled coordinates, at `x` with
    /// sines `sines[i] = sin(2 pi u x_i)` already evaluated.
    pub fn velocity(&self, j: usize, mode: u32, sines: &[f64]) -> Vec<f64> {
        sines
            .iter()
            .enumerate()
            .map(|(i, s)| self.coefficient(i, j) * mode as f64 * s)
            .collect()
    }
}
