//! Validated options, the high layer over `args` (what was typed, barely checked). Each
//! builder checks its flags once, before any work, and turns a library error into a usage
//! error naming the flag and the value as typed. The library's own checks (`Grid::new`,
//! `Physics::new`, `GraphSpec::check_size`) are the only ones; this layer only names them.

use super::args::{ChannelArgs, FieldArgs, PhysicsArgs, Position, PositionList, SpacingArg, with_range};
use super::error::{AppError, usage};
use gridmap::analysis::graph::{GraphError, GraphSpec};
use gridmap::field::read::{ReadOptions, parse_units, read_field};
use gridmap::field::{Field, FieldError};
use gridmap::physics::equilibria::Fraction;
use gridmap::physics::grid::{Grid, GridError};
use gridmap::physics::model::{ModeSet, Physics, PhysicsError, Quantity, defaults};
use gridmap::physics::units::{Length, parse_number};
use std::sync::Arc;

/// The grid of `dims` particles, its errors under `--height` or `--spacing`.
pub fn grid(spacing: &SpacingArg, channel: &ChannelArgs, dims: usize) -> Result<Grid, AppError> {
    Grid::new(spacing.spacing.value, channel.height.value, dims).map_err(|e| match e {
        GridError::HeightNotPositive(_) => usage("--height", &channel.height, e),
        _ => usage("--spacing", &spacing.spacing, e),
    })
}

/// The modes of `--modes N`.
pub fn first_modes(flag: &str, n: u32) -> Result<ModeSet, AppError> {
    ModeSet::first(n).map_err(|why| usage(flag, n, why))
}

/// Which contrast factors a command accepts.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Contrast {
    /// Either sign: maps and speeds (the verdict does not depend on it).
    AnySign,
    /// Positive: the equilibria E_k and regions R_k of the paper assume pressure nodes.
    Positive,
}

impl PhysicsArgs {
    /// The radii as given, or the defaults for `particles` (1 um, 2 um, then 1.5 um): the
    /// same for every command and every particle count.
    pub fn radii(&self, particles: usize) -> Vec<Length> {
        match &self.radii {
            Some(list) => list.values.clone(),
            None => defaults::radii(particles),
        }
    }

    /// The device of `particles` particles under `modes` modes (one energy each).
    pub fn physics(&self, particles: usize, modes: usize, contrast: Contrast) -> Result<Physics, AppError> {
        let factors = number_list(&self.contrast)
            .map_err(|e| usage("--contrast", &self.contrast, with_range(Quantity::Contrast, e)))?;
        let energy =
            number_list(&self.energy).map_err(|e| usage("--energy", &self.energy, with_range(Quantity::Energy, e)))?;
        let radii = self.radii(particles);
        if radii.len() != particles {
            return Err(self.physics_error(PhysicsError::RadiusCount {
                particles,
                given: radii.len(),
            }));
        }
        let physics = Physics::new(
            self.channel.height.value,
            self.viscosity.value,
            &radii,
            &factors,
            &energy,
            modes,
        )
        .map_err(|e| self.physics_error(e))?;
        if contrast == Contrast::Positive
            && let Some(p) = physics.particles.iter().find(|p| p.contrast < 0.0)
        {
            return Err(usage(
                "--contrast",
                &self.contrast,
                format!(
                    "a negative contrast factor ({}) sends particles to the pressure antinodes; the equilibria E_k and regions R_k of the paper assume positive ones",
                    p.contrast
                ),
            ));
        }
        Ok(physics)
    }

    /// The flag and the value as typed for each way the device can be refused.
    fn physics_error(&self, e: PhysicsError) -> AppError {
        let radii = || match &self.radii {
            Some(list) => list.text.clone(),
            None => "(the default radii)".to_string(),
        };
        match e {
            PhysicsError::RadiusCount { .. } | PhysicsError::RadiusNotPositive(_) => usage("--radii", radii(), e),
            PhysicsError::ContrastCount { .. } | PhysicsError::ContrastZero => usage("--contrast", &self.contrast, e),
            PhysicsError::EnergyCount { .. } | PhysicsError::EnergyNotPositive(_) => usage("--energy", &self.energy, e),
            PhysicsError::ViscosityNotPositive(_) => usage("--viscosity", &self.viscosity, e),
            PhysicsError::OutOfRange { quantity, .. } => {
                let (flag, text) = match quantity {
                    Quantity::Viscosity => ("--viscosity", self.viscosity.text.clone()),
                    Quantity::Radius => ("--radii", radii()),
                    Quantity::Contrast => ("--contrast", self.contrast.clone()),
                    Quantity::Energy => ("--energy", self.energy.clone()),
                };
                usage(flag, text, e)
            }
            PhysicsError::HeightNotPositive(_) => usage("--height", &self.channel.height, e),
        }
    }
}

/// Comma-separated numbers.
fn number_list(text: &str) -> Result<Vec<f64>, gridmap::physics::units::ParseError> {
    text.split(',').map(parse_number).collect()
}

/// The graph's size and edge options, named.
pub fn graph_spec(modes: u32, particles: usize, switching: bool, paper_edges: bool) -> Result<GraphSpec, AppError> {
    let spec = GraphSpec {
        modes,
        particles,
        switching,
        paper_edges,
    };
    spec.check_size().map_err(|e| match e {
        GraphError::PaperEdges { particles, modes } => usage(
            "--paper-edges",
            format!("with --modes {modes} --particles {particles}"),
            e,
        ),
        _ => usage("--modes", spec.modes, e),
    })?;
    Ok(spec)
}

/// The exact scaled state of `--from`/`--at`, each coordinate in `]0, 1[`.
pub fn state(flag: &str, given: &PositionList, height: Length) -> Result<Vec<Fraction>, AppError> {
    let mut out = Vec::new();
    for p in &given.items {
        let x = match p {
            Position::Scaled(f) => *f,
            Position::Physical(l) => match l.ratio(&height) {
                Some((n, d)) if n <= i64::MAX as u128 && d <= i64::MAX as u128 => Fraction::new(n as i64, d as i64),
                _ => {
                    return Err(usage(
                        flag,
                        &given.text,
                        format!("{l} is not a position inside the channel (height {height})"),
                    ));
                }
            },
        };
        if x <= Fraction::from_integer(0) || x >= Fraction::from_integer(1) {
            // A bare number past 1 was most likely meant as a length.
            let hint = match p {
                Position::Scaled(_) if x > Fraction::from_integer(1) => {
                    format!("; a length needs its unit, e.g. {x}um")
                }
                _ => String::new(),
            };
            return Err(usage(
                flag,
                &given.text,
                format!("every coordinate must lie strictly inside ]0, 1[ (between the walls), got {x}{hint}"),
            ));
        }
        out.push(x);
    }
    Ok(out)
}

/// `-o` draws the (X1, X2) plane (or the unit square): a picture of two particles only.
pub fn two_particle_picture(
    output: Option<&std::path::Path>,
    n: usize,
    plane: &str,
    json: bool,
) -> Result<(), AppError> {
    match output {
        Some(path) if n != 2 => Err(usage(
            "--output",
            path.display(),
            format!(
                "the picture is of the {plane}: it needs two particles, got {n}{}",
                if json { " (use --json)" } else { "" }
            ),
        )),
        _ => Ok(()),
    }
}

impl FieldArgs {
    /// The field of `--field`, read and converted to the reference particle's velocity, or the
    /// ideal field. `physics` gives the viscosity of a force's Stokes drag and the default
    /// reference radius (particle 1); without it, the defaults (water, 1 um).
    pub fn field(&self, physics: Option<&Physics>) -> Result<Field, AppError> {
        let Some(path) = &self.field else {
            return Ok(Field::Ideal);
        };
        let units = match &self.field_units {
            Some(text) => parse_units(text).map_err(|why| usage("--field-units", text, why))?,
            None => Default::default(),
        };
        let reference = match &self.field_radius {
            Some(r) if !r.value.is_positive() => return Err(usage("--field-radius", r, "a radius must be positive")),
            Some(r) => r.value.micrometers(),
            None => physics
                .map_or(defaults::radius(0), |p| p.particles[0].radius)
                .micrometers(),
        };
        let options = ReadOptions {
            units,
            viscosity_pa_s: physics.map_or(defaults::VISCOSITY, |p| p.viscosity),
            reference_radius_um: reference,
            outside: self.field_outside,
        };
        let table = read_field(path, &options).map_err(|e| AppError::Usage(format!("--field {e}")))?;
        // The x range against the channel, wherever the height is known here (the grid's
        // checks do it again where it comes with the grid).
        if let Some(p) = physics {
            table
                .check_height(p.height.micrometers())
                .map_err(|e| field_error(self, e))?;
        }
        Ok(Field::Tabulated(Arc::new(table)))
    }

    /// The field, checked against the grid and the mode set before any work.
    pub fn field_for(&self, physics: Option<&Physics>, grid: &Grid, modes: &ModeSet) -> Result<Field, AppError> {
        let field = self.field(physics)?;
        field.check_grid(grid, modes).map_err(|e| field_error(self, e))?;
        Ok(field)
    }
}

/// A field that cannot serve the analysis, named by its flag.
pub fn field_error(args: &FieldArgs, e: FieldError) -> AppError {
    let name = args.field.as_ref().map(|p| p.display().to_string()).unwrap_or_default();
    match e {
        FieldError::NoSuchMode { .. } => usage("--field", name, format!("{e}: ask for fewer modes")),
        _ => usage("--field", name, e),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_viscosity_default_text_is_the_default_value() {
        let parsed = super::super::args::viscosity(defaults::VISCOSITY_TEXT).unwrap();
        assert!((parsed - defaults::VISCOSITY).abs() <= 1e-18, "{parsed}");
    }
}
