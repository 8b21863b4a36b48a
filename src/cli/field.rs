//! `gridmap field export` and `gridmap field show`: the ideal model in the input format, and a
//! field file's profiles and equilibria.

use super::args::{FieldArgs, FieldCommand, FieldExportArgs, FieldShowArgs};
use super::error::{AppError, usage};
use super::options::{Contrast, first_modes};
use super::{check_files, print_json, say, write_figure, write_file};
use crate::cli::preflight::Format;
use gridmap::field::dynamics::Zero;
use gridmap::field::export::{Export, Sampling};
use gridmap::field::{Field, FieldQuantity, Outside, Tabulated};
use gridmap::output::field_png;
use gridmap::physics::model::defaults;
use gridmap::physics::units::Length;
use serde::Serialize;
use std::io::Write;
use std::sync::Arc;

pub fn field_command(command: &FieldCommand) -> Result<(), AppError> {
    match command {
        FieldCommand::Export(args) => export_command(args),
        FieldCommand::Show(args) => show_command(args),
    }
}

fn export_command(args: &FieldExportArgs) -> Result<(), AppError> {
    let modes = match &args.mode_set {
        Some(set) => set.clone(),
        None => first_modes("--modes", args.modes)?,
    };
    let physics = args.physics.physics(1, modes.len(), Contrast::AnySign)?;
    let (sampling, flag, value) = match (&args.spacing, args.samples) {
        (_, Some(k)) => (Sampling::Samples(k), "--samples", k.to_string()),
        (Some(s), None) => (Sampling::Spacing(s.value), "--spacing", s.to_string()),
        (None, None) => (
            Sampling::Spacing(Length::from_um(defaults::SPACING_UM)),
            "--spacing",
            "5um".into(),
        ),
    };
    if let Sampling::Spacing(s) = sampling
        && !(s.is_positive() && s.ratio(&physics.height).is_some_and(|(n, d)| n <= d))
    {
        return Err(usage(
            flag,
            &value,
            format!("must be a positive length up to the channel height {}", physics.height),
        ));
    }
    check_files(&[("--output", Some(args.output.as_path()), Format::Stream)])?;
    let table = Export::ideal(&physics, &modes, sampling).ok_or_else(|| {
        usage(
            flag,
            &value,
            "is too fine a fraction of the channel height to sample exactly",
        )
    })?;
    let p = &physics.particles[0];
    let about = format!(
        "gridmap field export: the ideal field of the paper's eq. (11) - synthetic, not measured\n\
         velocity of the reference particle: radius {}, contrast {}, energy density {:?} J/m^3, viscosity {:e} Pa s, channel height {}\n\
         read it back with: gridmap --field FILE --field-radius {}",
        p.radius, p.contrast, physics.energy, physics.viscosity, physics.height, p.radius
    );
    let text = table.text(args.layout, &about);
    write_file(&args.output, |w| w.write_all(text.as_bytes()))?;
    eprintln!(
        "wrote modes {} at {} positions to {}",
        modes.describe(),
        table.x_um.len(),
        args.output.display()
    );
    Ok(())
}

/// `gridmap field show --json`.
#[derive(Serialize)]
struct ShowReport<'a> {
    source: String,
    quantity: FieldQuantity,
    reference_radius_um: f64,
    modes: Vec<ModeReport<'a>>,
}

#[derive(Serialize)]
struct ModeReport<'a> {
    label: &'a str,
    samples: usize,
    range_um: (f64, f64),
    peak_um_per_s: f64,
    equilibria: Vec<Zero>,
    x_um: &'a [f64],
    velocity_um_per_s: &'a [f64],
    #[serde(skip_serializing_if = "Option::is_none")]
    std_um_per_s: Option<&'a [f64]>,
    /// The reference particle's potential energy, J, zero at the first sample (-integral of
    /// the force 6 pi eta a v): minima at the stable equilibria.
    potential_j: Vec<f64>,
}

fn report(t: &Tabulated, viscosity_pa_s: f64) -> ShowReport<'_> {
    ShowReport {
        source: t.fingerprint(),
        quantity: t.quantity,
        reference_radius_um: t.reference_radius_um,
        modes: t
            .profiles
            .iter()
            .map(|p| ModeReport {
                label: &p.label,
                samples: p.x_um.len(),
                range_um: p.range(),
                peak_um_per_s: p.peak(),
                equilibria: p.zeros(),
                x_um: &p.x_um,
                velocity_um_per_s: p.velocity_um_s(),
                std_um_per_s: p.std_um_s.as_deref(),
                potential_j: p.potential_j(viscosity_pa_s, t.reference_radius_um),
            })
            .collect(),
    }
}

/// The file of `gridmap field show`, read as `--field` reads it, and the viscosity of its
/// potentials.
fn show_table(args: &FieldShowArgs) -> Result<(Arc<Tabulated>, f64), AppError> {
    let physics = args.physics.physics(1, 1, Contrast::AnySign)?;
    let field_args = FieldArgs {
        field: Some(args.file.clone()),
        field_units: args.field_units.clone(),
        field_radius: args.field_radius.clone(),
        field_outside: Outside::Refuse,
    };
    // The file is this command's argument, not a `--field` flag: its errors name the file.
    let read = field_args.field(Some(&physics)).map_err(|e| match e {
        AppError::Usage(m) => AppError::Usage(m.strip_prefix("--field ").map_or(m.clone(), str::to_string)),
        e => e,
    });
    let Field::Tabulated(t) = read? else {
        unreachable!("a file was given")
    };
    Ok((t, physics.viscosity))
}

/// What `gridmap field show --json` prints; `gridmap serve` shows uploaded fields here.
pub(crate) fn show_json(args: &FieldShowArgs) -> Result<serde_json::Value, AppError> {
    let (t, viscosity) = show_table(args)?;
    serde_json::to_value(report(&t, viscosity)).map_err(|e| AppError::Failed(format!("JSON output: {e}")))
}

fn show_command(args: &FieldShowArgs) -> Result<(), AppError> {
    args.physics.physics(1, 1, Contrast::AnySign)?;
    check_files(&[("--output", args.output.as_deref(), Format::Figure)])?;
    let (t, viscosity) = show_table(args)?;
    if let Some(path) = &args.output {
        let title = format!(
            "Mode profiles of {} ({} modes, {})",
            args.file.display(),
            t.profiles.len(),
            quantity_name(t.quantity)
        );
        write_figure(path, field_png::field_figure(&t, &title))?;
    }
    let r = report(&t, viscosity);
    if args.json {
        return print_json(&r);
    }
    say!(
        "{}: {} modes, {} converted to the velocity of a {} um reference particle",
        r.source,
        r.modes.len(),
        quantity_name(r.quantity),
        r.reference_radius_um
    );
    for m in &r.modes {
        let stable: Vec<String> = m
            .equilibria
            .iter()
            .filter(|z| z.stable)
            .map(|z| format!("{:.2}{}", z.x_um, if z.uncertain { "?" } else { "" }))
            .collect();
        say!(
            "  mode {:<12} {:>6} samples over {:.1}..{:.1} um, peak {:.4e} um/s, {} equilibria ({} stable: {} um)",
            m.label,
            m.samples,
            m.range_um.0,
            m.range_um.1,
            m.peak_um_per_s,
            m.equilibria.len(),
            stable.len(),
            stable.join(", ")
        );
    }
    if r.modes.iter().any(|m| m.equilibria.iter().any(|z| z.uncertain)) {
        say!("  ? = the sign change lies inside the std band: not established at one standard deviation");
    }
    if let Some(path) = &args.output {
        say!("wrote {}", path.display());
    }
    Ok(())
}

fn quantity_name(q: FieldQuantity) -> &'static str {
    match q {
        FieldQuantity::Velocity => "velocities",
        FieldQuantity::Force => "forces",
        FieldQuantity::Potential => "potentials",
        FieldQuantity::Displacement => "displacements per step",
    }
}
