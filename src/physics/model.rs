//! The physical model of the paper, section II: eq. (3)-(5).
//!
//! Under mode `u` particle `i` moves as `dx_i/dt = A_{i,u} u sin(2 pi u x_i)` in the scaled
//! coordinate `x_i = X_i / H`, with `A_{i,u} = c_{i,u} / H` and
//! `c_{i,u} = pi a_i^2 Phi_i E_{ac,u} / (2 H eta)` (eq. (4)).

use crate::physics::units::Length;
use std::f64::consts::PI;

/// The largest mode number accepted: keeps the integer reduction `u * k * s mod M` inside
/// 32 bits for every grid the tool accepts (see `grid::MAX_PERIOD`).
pub const MAX_MODE: u32 = 1024;

/// The modes that may be played, sorted, distinct, each in `1..=MAX_MODE`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ModeSet(Vec<u32>);

/// Why a set of modes is refused.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum ModeSetError {
    /// No mode at all.
    #[error("needs at least one mode, got 0")]
    None,
    /// More than `MAX_MODE` modes (the count asked for).
    #[error("at most {MAX_MODE} modes are supported, got {0}")]
    TooMany(u32),
    /// A mode number outside `1..=MAX_MODE`.
    #[error("mode numbers run from 1 to {MAX_MODE}, got {0}")]
    OutOfRange(u32),
    /// A part of the list that is neither a number nor a range.
    #[error("'{part}' in '{text}' is neither a mode number nor a range like 5-9")]
    NotAMode {
        /// The part.
        part: String,
        /// The whole list.
        text: String,
    },
    /// A range `a-b` with `a > b`.
    #[error("range '{part}' in '{text}' runs backwards")]
    Backwards {
        /// The range.
        part: String,
        /// The whole list.
        text: String,
    },
}

impl ModeSet {
    /// Modes `1..=n`.
    pub fn first(n: u32) -> Result<ModeSet, ModeSetError> {
        if n == 0 {
            return Err(ModeSetError::None);
        }
        if n > MAX_MODE {
            return Err(ModeSetError::TooMany(n));
        }
        Ok(ModeSet((1..=n).collect()))
    }

    /// The set of `modes` (any order, repeats merged), each in `1..=MAX_MODE`.
    pub fn from_modes(mut modes: Vec<u32>) -> Result<ModeSet, ModeSetError> {
        if let Some(&bad) = modes.iter().find(|&&u| u == 0 || u > MAX_MODE) {
            return Err(ModeSetError::OutOfRange(bad));
        }
        if modes.is_empty() {
            return Err(ModeSetError::None);
        }
        modes.sort_unstable();
        modes.dedup();
        Ok(ModeSet(modes))
    }

    /// `1,3,5-9`: single modes and inclusive ranges, in any order; repeats are merged.
    ///
    /// ```
    /// let set = gridmap::physics::model::ModeSet::parse_list("9,1,3-5").unwrap();
    /// assert_eq!(set.modes(), &[1, 3, 4, 5, 9]);
    /// assert_eq!(set.describe(), "1,3-5,9");
    /// ```
    pub fn parse_list(text: &str) -> Result<ModeSet, ModeSetError> {
        let mut modes = Vec::new();
        for part in text.split(',') {
            let part = part.trim();
            let bad = || ModeSetError::NotAMode {
                part: part.to_string(),
                text: text.to_string(),
            };
            match part.split_once('-') {
                Some((a, b)) => {
                    let (a, b): (u32, u32) = (
                        a.trim().parse().map_err(|_| bad())?,
                        b.trim().parse().map_err(|_| bad())?,
                    );
                    if a > b {
                        return Err(ModeSetError::Backwards {
                            part: part.to_string(),
                            text: text.to_string(),
                        });
                    }
                    if b > MAX_MODE {
                        return Err(ModeSetError::OutOfRange(b));
                    }
                    modes.extend(a..=b);
                }
                None => modes.push(part.parse().map_err(|_| bad())?),
            }
        }
        ModeSet::from_modes(modes)
    }

    /// The modes, increasing.
    pub fn modes(&self) -> &[u32] {
        &self.0
    }

    /// The number of modes N.
    pub fn len(&self) -> usize {
        self.0.len()
    }

    /// Whether the set is empty (a validated set never is).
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
    /// Radius a of the particle.
    pub radius: Length,
    /// Acoustic contrast factor Phi (dimensionless, either sign, nonzero).
    pub contrast: f64,
}

/// Defaults a user expects (DESIGN.md section 1). Every command takes them from here.
pub mod defaults {
    use crate::physics::units::Length;

    /// Channel height H, um.
    pub const HEIGHT_UM: i64 = 800;
    /// Grid spacing, um.
    pub const SPACING_UM: i64 = 5;
    /// Radii of the first two particles, um.
    pub const RADII_UM: [i64; 2] = [1, 2];
    /// The radius of every particle after the first two, in tenths of a um (1.5 um).
    pub const FURTHER_RADIUS_DECI_UM: i64 = 15;
    /// Polystyrene-like particles in water.
    pub const CONTRAST: f64 = 0.17;
    /// Acoustic energy density of every mode, J/m^3.
    pub const ENERGY: f64 = 10.0;
    /// Water, Pa s.
    pub const VISCOSITY: f64 = 0.89e-3;
    /// The same, as `--viscosity` shows and parses it (a test holds the two equal).
    pub const VISCOSITY_TEXT: &str = "0.89mPa.s";

    /// The default radius of particle `i` (from 0): 1 um, 2 um, then 1.5 um for every further one.
    pub fn radius(i: usize) -> Length {
        match RADII_UM.get(i) {
            Some(&um) => Length::from_um(um),
            None => Length {
                mantissa: FURTHER_RADIUS_DECI_UM as i128,
                exp10: -7,
            },
        }
    }

    /// The default radii of `particles` particles.
    pub fn radii(particles: usize) -> Vec<Length> {
        (0..particles).map(radius).collect()
    }

    /// The default channel height H.
    pub fn height() -> Length {
        Length::from_um(HEIGHT_UM)
    }
}

/// Why a device of eq. (4) is refused; each names the quantity, so that the command line can
/// put the right flag in front.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum PhysicsError {
    /// Not one radius per particle.
    #[error("needs one radius per particle ({particles}), got {given}")]
    RadiusCount {
        /// The particle count.
        particles: usize,
        /// The radii given.
        given: usize,
    },
    /// A radius that is not positive.
    #[error("radii must be positive, got {0}")]
    RadiusNotPositive(Length),
    /// Neither one contrast factor nor one per particle.
    #[error("needs one value or one per particle ({particles}), got {given}")]
    ContrastCount {
        /// The particle count.
        particles: usize,
        /// The factors given.
        given: usize,
    },
    /// A contrast factor of zero.
    #[error("a contrast factor of 0 means the particle does not move; give a nonzero value")]
    ContrastZero,
    /// Neither one energy density nor one per mode.
    #[error("needs one value or one per mode ({modes}), got {given}")]
    EnergyCount {
        /// The mode count.
        modes: usize,
        /// The densities given.
        given: usize,
    },
    /// An energy density that is not positive.
    #[error("acoustic energy densities must be positive, got {0}")]
    EnergyNotPositive(f64),
    /// A viscosity that is not positive.
    #[error("viscosity must be positive, got {0}")]
    ViscosityNotPositive(f64),
    /// A constant outside its physical range ([`ranges`]).
    #[error(
        "{} {value:e} {} is outside the physical range {:e}..{:e} this tool computes in",
        quantity.name(),
        quantity.unit(),
        range.0,
        range.1
    )]
    OutOfRange {
        /// Which constant.
        quantity: Quantity,
        /// Its value.
        value: f64,
        /// The range of its absolute value.
        range: (f64, f64),
    },
    /// A channel height that is not positive.
    #[error("the channel height must be positive")]
    HeightNotPositive(Length),
}

/// Physical ranges of the constants: beyond them the speeds of eq. (4) leave what f64
/// represents well (a viscosity of 1e-200 Pa s overflows them), and no device is there.
pub mod ranges {
    /// Pa s: from gases (about 1e-5) to pastes.
    pub const VISCOSITY: (f64, f64) = (1e-6, 1e3);
    /// J/m^3: acoustofluidic devices run at about 1-1000.
    pub const ENERGY: (f64, f64) = (1e-6, 1e6);
    /// |Phi|: up to gas bubbles, whose contrast is large and negative.
    pub const CONTRAST: (f64, f64) = (1e-6, 1e5);
    /// um: from nanoparticles to millimetre beads.
    pub const RADIUS_UM: (f64, f64) = (1e-3, 1e3);
}

/// A physical constant of eq. (4).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Quantity {
    /// The fluid's dynamic viscosity eta, Pa s.
    Viscosity,
    /// A particle's radius a, um.
    Radius,
    /// A particle's acoustic contrast factor Phi.
    Contrast,
    /// A mode's acoustic energy density E_ac, J/m^3.
    Energy,
}

impl Quantity {
    /// Its name in messages (`contrast factor`).
    pub fn name(self) -> &'static str {
        match self {
            Quantity::Viscosity => "viscosity",
            Quantity::Radius => "radius",
            Quantity::Contrast => "contrast factor",
            Quantity::Energy => "energy density",
        }
    }

    /// The unit its value is given in.
    pub fn unit(self) -> &'static str {
        match self {
            Quantity::Viscosity => "Pa s",
            Quantity::Radius => "um",
            Quantity::Contrast => "(absolute value)",
            Quantity::Energy => "J/m^3",
        }
    }

    /// Its range (of the absolute value).
    pub fn range(self) -> (f64, f64) {
        match self {
            Quantity::Viscosity => ranges::VISCOSITY,
            Quantity::Radius => ranges::RADIUS_UM,
            Quantity::Contrast => ranges::CONTRAST,
            Quantity::Energy => ranges::ENERGY,
        }
    }
}

fn check_range(quantity: Quantity, value: f64) -> Result<(), PhysicsError> {
    let range = quantity.range();
    if (range.0..=range.1).contains(&value.abs()) {
        Ok(())
    } else {
        Err(PhysicsError::OutOfRange { quantity, value, range })
    }
}

/// One value for all, or one per item.
fn one_or_each(values: &[f64], count: usize) -> Option<Vec<f64>> {
    match values.len() {
        1 => Some(vec![values[0]; count]),
        n if n == count => Some(values.to_vec()),
        _ => None,
    }
}

/// The device: channel, fluid, particles and the energy of each mode.
#[derive(Clone, Debug, PartialEq)]
pub struct Physics {
    /// Channel height H.
    pub height: Length,
    /// Dynamic viscosity eta of the fluid, Pa s.
    pub viscosity: f64,
    /// The particles, in order.
    pub particles: Vec<Particle>,
    /// E_ac of each mode of the mode set, in the same order, J/m^3, positive.
    pub energy: Vec<f64>,
}

impl Physics {
    /// The device of eq. (4), validated: one radius per particle (positive), contrast factors
    /// (one for all or one per particle, nonzero), mode energies (one for all or one per mode,
    /// positive), a positive viscosity and height.
    pub fn new(
        height: Length,
        viscosity: f64,
        radii: &[Length],
        contrast: &[f64],
        energy: &[f64],
        modes: usize,
    ) -> Result<Physics, PhysicsError> {
        let particles = radii.len();
        if !height.is_positive() {
            return Err(PhysicsError::HeightNotPositive(height));
        }
        if !(viscosity > 0.0) {
            return Err(PhysicsError::ViscosityNotPositive(viscosity));
        }
        check_range(Quantity::Viscosity, viscosity)?;
        if let Some(&bad) = radii.iter().find(|r| !r.is_positive()) {
            return Err(PhysicsError::RadiusNotPositive(bad));
        }
        for r in radii {
            check_range(Quantity::Radius, r.micrometers())?;
        }
        let contrast = one_or_each(contrast, particles).ok_or(PhysicsError::ContrastCount {
            particles,
            given: contrast.len(),
        })?;
        if contrast.contains(&0.0) {
            return Err(PhysicsError::ContrastZero);
        }
        for &c in &contrast {
            check_range(Quantity::Contrast, c)?;
        }
        if let Some(&bad) = energy.iter().find(|&&e| !(e > 0.0)) {
            return Err(PhysicsError::EnergyNotPositive(bad));
        }
        for &e in energy {
            check_range(Quantity::Energy, e)?;
        }
        let energy = one_or_each(energy, modes).ok_or(PhysicsError::EnergyCount {
            modes,
            given: energy.len(),
        })?;
        Ok(Physics {
            height,
            viscosity,
            particles: radii
                .iter()
                .zip(&contrast)
                .map(|(&radius, &contrast)| Particle { radius, contrast })
                .collect(),
            energy,
        })
    }

    /// `particles` particles with the default radii and contrast, `modes` modes of the
    /// default energy, water, the default channel.
    ///
    /// ```
    /// let p = gridmap::physics::model::Physics::with_defaults(3, 5).unwrap();
    /// assert_eq!(p.particles[2].radius.to_string(), "1.5um");
    /// ```
    pub fn with_defaults(particles: usize, modes: usize) -> Result<Physics, PhysicsError> {
        Physics::new(
            defaults::height(),
            defaults::VISCOSITY,
            &defaults::radii(particles),
            &[defaults::CONTRAST],
            &[defaults::ENERGY],
            modes,
        )
    }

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
