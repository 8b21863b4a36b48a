//! Mode fields from data: a lab's measured or simulated velocity profiles as the input of every
//! grid analysis, beside the paper's ideal sinusoids (DESIGN.md section 1; docs/fields.md
//! "Your own device").
//!
//! A tabulated field holds, per mode, the velocity `v_u(X)` of a reference particle at sample
//! positions `X` (um), read from a file (`read`), and interpolates it **linearly** between
//! samples. Linear, not a cubic: it preserves shape (no overshoot, so no sign change the data
//! do not have, and every equilibrium lies between two samples of opposite sign), it returns
//! the samples exactly at their own positions (the round trip through `field export` is exact),
//! its roots and travel times have closed forms (`dynamics`), and measured profiles are too
//! noisy for a higher order to add accuracy. Its error on a smooth field is at most
//! `h^2 / 8 max |v''|` for a sample step `h`.
//!
//! Particle `i` moves as `dX_i/dt = s_i v_u(X_i)` with `s_i = (a_i / a_ref)^2 Phi_i / Phi_1`: in a
//! 1-D standing wave the radiation force scales as `a^3 Phi` and the Stokes drag as `a`. The
//! local-controllability verdict is invariant under any nonzero factor per particle and any
//! positive factor per mode, so the kernels read the profiles normalised per mode
//! (`max |v_u| = 1`) from the same axis table as the ideal field, with no kernel change.
//! What does not carry over from the ideal field: the 8-fold symmetry of the grid (the fold is
//! off) and Lemma 2's exact degenerate lines, except `x1 = x2`, where both coordinates read
//! the same table entry and stay exactly collinear.

mod columns;
pub mod dynamics;
pub mod export;
pub mod graph;
pub mod read;
mod units;

use crate::physics::grid::{AxisTable, Grid};
use crate::physics::model::ModeSet;
use serde::Serialize;
use std::sync::Arc;

/// Two positions closer than this fraction of the local sample step count as the same sample
/// (grid points computed in a different unit than the file's land within rounding of them).
pub const SNAP_REL: f64 = 1e-9;

/// A normalised value this close to 0 is 0: the round-off of a simulation's exact zeros (a
/// node of the standing wave written as 1e-17) would otherwise make a flat hull look full.
/// Measured data are never this close to 0 by chance.
pub const ZERO_REL: f64 = 1e-12;

/// How far a field's x range may run past the channel's walls, as a fraction of the height
/// `H`: a few um of a cut line into the wall or a bin's offset. A wrong x unit moves the range
/// by a factor of 10 or more (mm read as um: 1000), far past this.
pub const RANGE_REL_TOL: f64 = 0.01;

crate::choice! {
    /// What the file's values are; each is turned into the reference particle's velocity.
    #[derive(Serialize)]
    #[serde(rename_all = "lowercase")]
    pub enum FieldQuantity ("field quantity") {
        Velocity = "velocity": "Velocity of the reference particle.",
        Force = "force": "Radiation force on the reference particle, divided by its Stokes drag `6 pi eta a`.",
        Potential = "potential": "Gorkov potential of the reference particle: force `-dU/dX`, then as a force.",
        Displacement = "displacement": "Displacement of the reference particle per actuation step of a given duration.",
    }
}

crate::choice! {
    /// What a grid point outside the measured range gets.
    #[derive(Serialize)]
    #[serde(rename_all = "lowercase")]
    pub enum Outside ("rule outside the measured range") {
        Refuse = "refuse": "Refuse the analysis, naming the measured range (no extrapolation).",
        Zero = "zero": "Velocity 0 there (the particle does not move).",
    }
}

/// One mode's profile: the reference particle's velocity at increasing positions.
///
/// It is held as a **shape** and a **peak**: `shape = v / peak` with `peak = max |v|` over the
/// samples, so `|shape| <= 1`. Everything that interpolates, differences or locates zeros works
/// on the shape and multiplies by the peak last, so that no intermediate overflows (two samples
/// of +-9e307 have a difference past `f64::MAX`) and the map, which reads the shape itself, is
/// the same whatever the field's scale. The **zero rule** is applied here, once: a sample or an
/// interpolated value whose shape is within `ZERO_REL` of 0 is exactly 0, for every analysis.
#[derive(Clone, Debug, PartialEq)]
pub struct Profile {
    /// The file's name for the mode (a number or a frequency such as `1.93MHz`).
    pub label: String,
    /// Sample positions, um, increasing.
    pub x_um: Vec<f64>,
    /// Private, with the shape and the peak computed from it once: see `velocity_um_s()`.
    velocity_um_s: Vec<f64>,
    /// `velocity / peak` at the samples, with the zero rule applied.
    shape: Vec<f64>,
    /// One standard deviation of the velocity per sample, where the file gives it.
    pub std_um_s: Option<Vec<f64>>,
    /// The largest |velocity| of the samples: the mode's normalisation.
    peak: f64,
}

/// Why a field cannot serve an analysis (the file's own errors are `read::FieldFileError`).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum FieldError {
    /// A mode past the field's columns.
    #[error("the field has {available} modes; mode {asked} was asked for")]
    NoSuchMode {
        /// The mode asked for.
        asked: u32,
        /// The field's number of modes.
        available: usize,
    },
    /// A grid point outside a profile's measured range (no extrapolation).
    #[error(
        "grid point {x_um} um lies outside the measured range {lo} um..{hi} um of mode '{label}' \
         (x read in {x_unit}; no extrapolation: give a field that covers the grid, or {outside} zero)",
        outside = crate::wording::FIELD_OUTSIDE
    )]
    OutsideRange {
        /// The point, um.
        x_um: f64,
        /// The range's start, um.
        lo: f64,
        /// Its end, um.
        hi: f64,
        /// The mode's label.
        label: String,
        /// The x unit read, and where from (`Tabulated::x_unit`).
        x_unit: String,
    },
    /// The field's x range runs past the channel's walls by more than `RANGE_REL_TOL` of the
    /// height: most likely a wrong x unit (or a wrong height).
    #[error(
        "the field's x runs over {lo} um..{hi} um (x read in {x_unit}), the channel over 0 um..{height_um} um \
         ({height} {height_um} um): they disagree by more than {pct} % of the height; check the x unit \
         (a header `x (um)`, COMSOL's `% Length unit`, or {units} x=um) or {height}",
        pct = RANGE_REL_TOL * 100.0,
        height = crate::wording::CHANNEL_HEIGHT,
        units = crate::wording::FIELD_UNITS
    )]
    PastTheWalls {
        /// The smallest x of the field's modes, um.
        lo: f64,
        /// The largest, um.
        hi: f64,
        /// The channel height, um.
        height_um: f64,
        /// The x unit read, and where from.
        x_unit: String,
    },
    /// A mode (its label) whose velocity is zero at every sample.
    #[error("mode '{0}' is zero everywhere: it moves nothing")]
    AllZero(String),
}

impl Profile {
    /// A profile from increasing positions and the velocities there (the caller checks the
    /// order and that the values are finite; `read` does). Samples within `ZERO_REL` times the
    /// peak |velocity| of 0 become exactly 0 (the zero rule).
    pub fn new(label: String, x_um: Vec<f64>, velocity_um_s: Vec<f64>, std_um_s: Option<Vec<f64>>) -> Profile {
        let peak = velocity_um_s.iter().fold(0.0, |m: f64, v| m.max(v.abs()));
        let shape = if peak > 0.0 {
            velocity_um_s.iter().map(|v| v / peak).collect()
        } else {
            vec![0.0; velocity_um_s.len()]
        };
        Profile::from_shape(label, x_um, velocity_um_s, shape, peak, std_um_s)
    }

    /// A profile from its samples and their shape (`velocity / peak`, computed by the caller
    /// without overflow); the zero rule applied to both.
    pub(crate) fn from_shape(
        label: String,
        x_um: Vec<f64>,
        mut velocity_um_s: Vec<f64>,
        mut shape: Vec<f64>,
        peak: f64,
        std_um_s: Option<Vec<f64>>,
    ) -> Profile {
        for (v, s) in velocity_um_s.iter_mut().zip(shape.iter_mut()) {
            if s.abs() <= ZERO_REL {
                (*v, *s) = (0.0, 0.0);
            }
        }
        Profile {
            label,
            x_um,
            velocity_um_s,
            shape,
            std_um_s,
            peak,
        }
    }

    /// The reference particle's velocity at the samples, um/s (the zero rule applied).
    pub fn velocity_um_s(&self) -> &[f64] {
        &self.velocity_um_s
    }

    /// The velocity at the samples over the peak, each in `[-1, 1]` (the zero rule applied):
    /// what the maps read.
    pub fn shape(&self) -> &[f64] {
        &self.shape
    }

    /// The same profile with every velocity (and std) times `factor` (the caller keeps the
    /// products finite).
    pub fn scaled(&self, factor: f64) -> Profile {
        let v = self.velocity_um_s.iter().map(|v| v * factor).collect();
        let s = self
            .std_um_s
            .as_ref()
            .map(|s| s.iter().map(|s| s * factor.abs()).collect());
        Profile::new(self.label.clone(), self.x_um.clone(), v, s)
    }

    /// The measured range, um.
    pub fn range(&self) -> (f64, f64) {
        (self.x_um[0], self.x_um[self.x_um.len() - 1])
    }

    /// Index `i` of the segment `[x_i, x_{i+1}]` holding `x`, and the snapped sample if `x`
    /// is one; `None` outside the range (beyond the snap distance).
    fn locate(&self, x: f64) -> Option<(usize, Option<usize>)> {
        let xs = &self.x_um;
        let n = xs.len();
        let i = xs.partition_point(|&v| v <= x).clamp(1, n - 1) - 1;
        let h = xs[i + 1] - xs[i];
        let snap = SNAP_REL * h;
        if (x - xs[i]).abs() <= snap {
            return Some((i, Some(i)));
        }
        if (xs[i + 1] - x).abs() <= snap {
            return Some((i, Some(i + 1)));
        }
        (xs[i] < x && x < xs[i + 1]).then_some((i, None))
    }

    /// The shape on segment `i` at `x` (linear, with the zero rule).
    fn shape_on(&self, i: usize, x: f64) -> f64 {
        let (x0, x1) = (self.x_um[i], self.x_um[i + 1]);
        let t = (x - x0) / (x1 - x0);
        let (s0, s1) = (self.shape[i], self.shape[i + 1]);
        let s = s0 + (s1 - s0) * t;
        if s.abs() <= ZERO_REL { 0.0 } else { s }
    }

    /// The normalised velocity (`velocity / peak`) at `x_um`: linear between samples, exact at
    /// them, with the zero rule; `None` outside the measured range.
    pub fn shape_at(&self, x_um: f64) -> Option<f64> {
        let (i, snapped) = self.locate(x_um)?;
        Some(match snapped {
            Some(j) => self.shape[j],
            None => self.shape_on(i, x_um),
        })
    }

    /// The reference particle's velocity at `x_um` (linear interpolation; exact at samples;
    /// the zero rule applied).
    pub fn velocity_at(&self, x_um: f64) -> Option<f64> {
        let (i, snapped) = self.locate(x_um)?;
        Some(match snapped {
            Some(j) => self.velocity_um_s[j],
            None => self.peak * self.shape_on(i, x_um),
        })
    }

    /// The standard deviation at `x_um`, where the file gives one.
    pub fn std_at(&self, x_um: f64) -> Option<f64> {
        let s = self.std_um_s.as_ref()?;
        let (i, snapped) = self.locate(x_um)?;
        if let Some(j) = snapped {
            return Some(s[j]);
        }
        let t = (x_um - self.x_um[i]) / (self.x_um[i + 1] - self.x_um[i]);
        // Both are >= 0, so their difference cannot overflow.
        Some(s[i] + (s[i + 1] - s[i]) * t)
    }

    /// The largest |velocity| of the samples: the mode's normalisation.
    pub fn peak(&self) -> f64 {
        self.peak
    }

    /// The slope of the shape on segment `i`, 1/um.
    fn shape_slope(&self, i: usize) -> f64 {
        (self.shape[i + 1] - self.shape[i]) / (self.x_um[i + 1] - self.x_um[i])
    }

    /// The slope dv/dX of the interpolant on segment `i`, 1/s (from the shape, times the peak).
    pub(crate) fn slope(&self, i: usize) -> f64 {
        self.peak * self.shape_slope(i)
    }

    /// The largest slope |dv/dX| of the interpolant, 1/s.
    pub fn max_slope(&self) -> f64 {
        (0..self.x_um.len() - 1).fold(0.0, |m: f64, i| m.max(self.slope(i).abs()))
    }
}

/// A field read from data.
#[derive(Clone, Debug)]
pub struct Tabulated {
    /// Where it came from (the file name), for reports.
    pub source: String,
    /// What the file held.
    pub quantity: FieldQuantity,
    /// One profile per mode, in the file's order (mode `u` is `profiles[u - 1]`).
    pub profiles: Vec<Profile>,
    /// The reference particle's radius, um (the particle the profiles describe).
    pub reference_radius_um: f64,
    /// What the velocity is outside a profile's range.
    pub outside: Outside,
    /// The x unit read and where it came from (`mm, from the file`), for messages; not part of
    /// the data (two fields with equal data are equal whatever it says).
    pub x_unit: String,
}

impl PartialEq for Tabulated {
    fn eq(&self, other: &Tabulated) -> bool {
        (
            &self.source,
            self.quantity,
            &self.profiles,
            self.reference_radius_um,
            self.outside,
        ) == (
            &other.source,
            other.quantity,
            &other.profiles,
            other.reference_radius_um,
            other.outside,
        )
    }
}

impl Tabulated {
    /// The profile of `mode` (from 1).
    pub fn profile(&self, mode: u32) -> Result<&Profile, FieldError> {
        self.profiles
            .get((mode as usize).wrapping_sub(1))
            .ok_or(FieldError::NoSuchMode {
                asked: mode,
                available: self.profiles.len(),
            })
    }

    /// The value `at` gives inside the measured range of `mode`, or the `outside` rule's.
    fn inside(&self, mode: u32, x_um: f64, at: impl Fn(&Profile) -> Option<f64>) -> Result<f64, FieldError> {
        let p = self.profile(mode)?;
        match (at(p), self.outside) {
            (Some(v), _) => Ok(v),
            (None, Outside::Zero) => Ok(0.0),
            (None, Outside::Refuse) => {
                let (lo, hi) = p.range();
                Err(FieldError::OutsideRange {
                    x_um,
                    lo,
                    hi,
                    label: p.label.clone(),
                    x_unit: self.x_unit.clone(),
                })
            }
        }
    }

    /// The velocity of mode `mode` (1-based column) at `x_um`, with the `outside` rule and the
    /// zero rule of `Profile` (within `ZERO_REL` times the mode's peak |velocity| of 0 it is
    /// 0): a node written as 1e-17, or as -1e-17 in a file with flipped signs, is still, not a
    /// vector of arbitrary direction.
    pub fn velocity(&self, mode: u32, x_um: f64) -> Result<f64, FieldError> {
        self.inside(mode, x_um, |p| p.velocity_at(x_um))
    }

    /// Normalised value of a mode (`max |v| = 1` over its samples) at `x_um`, read from the
    /// profile's shape (no division here, so the same at any scale of the field); within
    /// `ZERO_REL` of 0 it is 0.
    pub fn normalised(&self, mode: u32, x_um: f64) -> Result<f64, FieldError> {
        let p = self.profile(mode)?;
        if p.peak() == 0.0 {
            return Err(FieldError::AllZero(p.label.clone()));
        }
        self.inside(mode, x_um, |p| p.shape_at(x_um))
    }

    /// The file's name with a fingerprint of the data (FNV-1a over every number's bits), so
    /// that parts of a sharded sweep on different fields are not merged.
    pub fn fingerprint(&self) -> String {
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        let mut eat = |v: f64| {
            for b in v.to_bits().to_le_bytes() {
                h = (h ^ b as u64).wrapping_mul(0x0100_0000_01b3);
            }
        };
        for p in &self.profiles {
            p.x_um.iter().chain(&p.velocity_um_s).for_each(|&v| eat(v));
        }
        // The file's name without its folder: parts of one sweep may see it at other paths.
        let name = std::path::Path::new(&self.source)
            .file_name()
            .map_or(self.source.clone(), |n| n.to_string_lossy().into_owned());
        format!("{name} ({} modes, {h:016x})", self.profiles.len())
    }

    /// Checks the field's x range against the channel `[0, H]` (`H = height_um`): every
    /// mode's samples must lie inside it to within `RANGE_REL_TOL` of `H`. A range past the
    /// walls is refused, naming both ranges and the x unit read: an x unit read wrong (mm
    /// numbers under a `% Length unit: um` line, um numbers under `x (m)`) moves it by a
    /// factor of 10 or more. A range that covers less of the channel is left to the outside
    /// rule (refused where a grid point or sample falls outside it, unless it is zero).
    pub fn check_height(&self, height_um: f64) -> Result<(), FieldError> {
        let lo = self.profiles.iter().map(|p| p.range().0).fold(f64::INFINITY, f64::min);
        let hi = self
            .profiles
            .iter()
            .map(|p| p.range().1)
            .fold(f64::NEG_INFINITY, f64::max);
        let tol = RANGE_REL_TOL * height_um;
        if lo < -tol || hi > height_um + tol {
            return Err(FieldError::PastTheWalls {
                lo,
                hi,
                height_um,
                x_unit: self.x_unit.clone(),
            });
        }
        Ok(())
    }

    /// Mode labels of a set (the file's names).
    pub fn labels(&self, modes: &ModeSet) -> Vec<String> {
        modes
            .modes()
            .iter()
            .map(|&u| self.profile(u).map(|p| p.label.clone()).unwrap_or_default())
            .collect()
    }
}

/// What a report says of the field it ran on.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FieldReport {
    /// The file, with a fingerprint of its data.
    pub source: String,
    /// What the file held.
    pub quantity: FieldQuantity,
    /// The file's labels of the modes played, in order.
    pub modes: Vec<String>,
    /// The reference particle's radius, um.
    pub reference_radius_um: f64,
    /// What the velocity is outside the measured range.
    pub outside: Outside,
    /// Always false: a tabulated field is never folded.
    pub symmetry_fold: bool,
}

impl Tabulated {
    /// The report of the field for the modes `modes` played.
    pub fn report(&self, modes: &ModeSet) -> FieldReport {
        FieldReport {
            source: self.fingerprint(),
            quantity: self.quantity,
            modes: self.labels(modes),
            reference_radius_um: self.reference_radius_um,
            outside: self.outside,
            symmetry_fold: false,
        }
    }
}

/// Where the mode values of an analysis come from.
#[derive(Clone, Debug, PartialEq, Default)]
pub enum Field {
    /// The paper's `sin(2 pi u x)`, evaluated exactly on grids.
    #[default]
    Ideal,
    /// A measured or simulated field; modes are its columns, numbered from 1.
    Tabulated(Arc<Tabulated>),
}

impl Field {
    /// The tabulated field, unless it is the ideal one.
    pub fn tabulated(&self) -> Option<&Tabulated> {
        match self {
            Field::Ideal => None,
            Field::Tabulated(t) => Some(t),
        }
    }

    /// Whether the grid's symmetries (the fold, Lemma 2's degenerate lines) hold exactly.
    pub fn is_ideal(&self) -> bool {
        matches!(self, Field::Ideal)
    }

    /// The axis table of a grid under a mode set: exact sines for the ideal field, the
    /// normalised interpolated profiles for a tabulated one.
    pub fn axis_table(&self, grid: &Grid, modes: &ModeSet) -> Result<AxisTable, FieldError> {
        let Some(t) = self.tabulated() else {
            return Ok(AxisTable::new(grid, modes));
        };
        let mut values = Vec::with_capacity(grid.points as usize * modes.len());
        for k in 1..=grid.points {
            let x = grid.position_um(k);
            for &u in modes.modes() {
                values.push(t.normalised(u, x)?);
            }
        }
        Ok(AxisTable {
            n_modes: modes.len(),
            values,
            symmetric: false,
        })
    }

    /// Normalised mode values at continuous scaled positions `x` (in `]0, 1[`, times the
    /// channel height `height_um`), modes `1..=n`, rows of `x.len()` (the layout of
    /// `kernels::cpu::interior_nd`).
    pub fn continuous_vectors(&self, x: &[f64], height_um: f64, n: usize, out: &mut [f64]) -> Result<(), FieldError> {
        let Some(t) = self.tabulated() else {
            crate::physics::sampling::continuous_vectors(x, n, out);
            return Ok(());
        };
        let dims = x.len();
        for u in 1..=n {
            for (i, &xi) in x.iter().enumerate() {
                out[(u - 1) * dims + i] = t.normalised(u as u32, xi * height_um)?;
            }
        }
        Ok(())
    }

    /// Checks that every mode of the set exists and covers every grid point.
    pub fn check_grid(&self, grid: &Grid, modes: &ModeSet) -> Result<(), FieldError> {
        let Some(t) = self.tabulated() else {
            return Ok(());
        };
        t.check_height(grid.height.micrometers())?;
        for &u in modes.modes() {
            for k in [1, grid.points] {
                t.normalised(u, grid.position_um(k))?;
            }
        }
        Ok(())
    }

    /// Checks that every mode of `1..=n` exists and covers the open channel `]0, H[`.
    pub fn check_channel(&self, height_um: f64, n: u32) -> Result<(), FieldError> {
        let Some(t) = self.tabulated() else {
            return Ok(());
        };
        t.check_height(height_um)?;
        for u in 1..=n {
            let p = t.profile(u)?;
            let (lo, hi) = p.range();
            if t.outside == Outside::Refuse && (lo > 0.0 || hi < height_um) {
                let x_um = if lo > 0.0 { 0.0 } else { height_um };
                let (label, x_unit) = (p.label.clone(), t.x_unit.clone());
                return Err(FieldError::OutsideRange {
                    x_um,
                    lo,
                    hi,
                    label,
                    x_unit,
                });
            }
            t.normalised(u, lo)?;
        }
        Ok(())
    }
}

/// The velocity scale of particle `i` relative to the reference particle:
/// `(a_i / a_ref)^2 Phi_i / Phi_1` (radiation force ~ a^3 Phi, Stokes drag ~ a).
pub fn particle_scale(physics: &crate::physics::model::Physics, i: usize, reference_radius_um: f64) -> f64 {
    let p = &physics.particles[i];
    let r = p.radius.micrometers() / reference_radius_um;
    r * r * p.contrast / physics.particles[0].contrast
}

#[cfg(test)]
mod tests {
    use super::*;

    fn profile(x: &[f64], v: &[f64]) -> Profile {
        Profile::new("1".into(), x.to_vec(), v.to_vec(), None)
    }

    #[test]
    fn linear_interpolation_is_exact_at_samples_and_refuses_outside() {
        let p = profile(&[0.0, 10.0, 20.0], &[0.0, 4.0, -2.0]);
        assert_eq!(p.velocity_at(10.0), Some(4.0));
        assert_eq!(p.velocity_at(10.0 + 1e-12), Some(4.0));
        assert_eq!(p.velocity_at(5.0), Some(2.0));
        assert_eq!(p.velocity_at(15.0), Some(1.0));
        assert_eq!(p.velocity_at(20.0), Some(-2.0));
        assert_eq!(p.velocity_at(20.5), None);
        assert_eq!(p.velocity_at(-0.5), None);
    }

    #[test]
    fn outside_rule_and_missing_modes_are_reported() {
        let t = Tabulated {
            source: "t".into(),
            quantity: FieldQuantity::Velocity,
            profiles: vec![profile(&[10.0, 20.0, 30.0, 40.0], &[1.0, 2.0, -1.0, 0.5])],
            reference_radius_um: 1.0,
            outside: Outside::Refuse,
            x_unit: "um".into(),
        };
        assert!(matches!(t.velocity(1, 5.0), Err(FieldError::OutsideRange { .. })));
        assert!(matches!(
            t.velocity(2, 15.0),
            Err(FieldError::NoSuchMode { asked: 2, .. })
        ));
        assert_eq!(t.normalised(1, 20.0), Ok(1.0));
        let zero = Tabulated {
            outside: Outside::Zero,
            ..t
        };
        assert_eq!(zero.velocity(1, 5.0), Ok(0.0));
    }
}
