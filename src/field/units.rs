//! The units of a field file's columns: a length unit for x, and a value unit that says the
//! quantity (a speed `um/s`, a force `pN`, a potential energy `J`, a displacement per step
//! `um/step`), from the file's header or `--field-units`. Re-exported by [`super::read`].

use super::FieldQuantity;

/// A value unit: what the quantity is and its factor to the base unit (um/s, N, J, um).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ValueUnit {
    /// What the values are (velocity, force, potential, displacement).
    pub quantity: FieldQuantity,
    /// The factor from the unit to the quantity's base unit.
    pub factor: f64,
}

/// Units given on the command line (`--field-units`).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FieldUnits {
    /// um per unit of x.
    pub x_um: Option<f64>,
    /// The value unit, where the file does not give it.
    pub value: Option<ValueUnit>,
    /// Duration of one actuation step, s (for displacements).
    pub step_s: Option<f64>,
}

const LENGTHS: &[(&str, f64)] = &[
    ("m", 1e6),
    ("cm", 1e4),
    ("mm", 1e3),
    ("um", 1.0),
    ("\u{b5}m", 1.0),
    ("\u{3bc}m", 1.0),
    ("micron", 1.0),
    ("nm", 1e-3),
];
const SI_PREFIXES: &[(&str, f64)] = &[
    ("", 1.0),
    ("m", 1e-3),
    ("u", 1e-6),
    ("\u{b5}", 1e-6),
    ("\u{3bc}", 1e-6),
    ("n", 1e-9),
    ("p", 1e-12),
    ("f", 1e-15),
    ("a", 1e-18),
    ("z", 1e-21),
];
const DURATIONS: &[(&str, f64)] = &[("s", 1.0), ("ms", 1e-3), ("us", 1e-6), ("\u{b5}s", 1e-6)];

fn lookup(table: &[(&str, f64)], unit: &str) -> Option<f64> {
    table.iter().find(|(u, _)| *u == unit).map(|&(_, f)| f)
}

/// um per unit of a length unit (`m`, `mm`, `um`, `µm`, `nm`).
pub fn length_unit(unit: &str) -> Option<f64> {
    lookup(LENGTHS, unit.trim())
}

/// The name of a length unit from its size in um (`mm` for 1000), or the size itself.
pub fn length_name(um: f64) -> String {
    LENGTHS
        .iter()
        .find(|&&(_, f)| f == um)
        .map_or_else(|| format!("units of {um} um"), |(u, _)| u.to_string())
}

/// A value unit: `um/s` (velocity), `pN` (force), `J` (potential), `um/step` (displacement).
pub fn value_unit(unit: &str) -> Option<ValueUnit> {
    let unit = unit.trim();
    if let Some((len, per)) = unit.split_once('/') {
        let factor = length_unit(len)?;
        return match per.trim() {
            "s" => Some(ValueUnit {
                quantity: FieldQuantity::Velocity,
                factor,
            }),
            "step" => Some(ValueUnit {
                quantity: FieldQuantity::Displacement,
                factor,
            }),
            _ => None,
        };
    }
    let (stem, quantity) = match unit.chars().last()? {
        'N' => (&unit[..unit.len() - 1], FieldQuantity::Force),
        'J' => (&unit[..unit.len() - 1], FieldQuantity::Potential),
        _ => return None,
    };
    lookup(SI_PREFIXES, stem).map(|factor| ValueUnit { quantity, factor })
}

/// Parses `--field-units x=um,value=um/s[,step=0.1s]`.
pub fn parse_units(text: &str) -> Result<FieldUnits, String> {
    let mut units = FieldUnits::default();
    let mut seen: Vec<&str> = Vec::new();
    for part in text.split(',').map(str::trim).filter(|p| !p.is_empty()) {
        let (key, unit) = part
            .split_once('=')
            .ok_or_else(|| format!("'{part}' is not KEY=UNIT (keys: x, value, step)"))?;
        // A key given twice would leave the last one standing unseen: refused, naming it.
        if seen.contains(&key.trim()) {
            return Err(format!(
                "the key '{}' is given twice: give each of x, value, step once",
                key.trim()
            ));
        }
        seen.push(key.trim());
        match key.trim() {
            "x" => units.x_um = Some(length_unit(unit).ok_or_else(|| format!("unknown length unit '{unit}' for x: use m, mm, um or nm"))?),
            "value" => units.value = Some(value_unit(unit).ok_or_else(|| format!("unknown value unit '{unit}': use a speed (um/s), a force (pN, N), a potential (J, fJ) or a displacement per step (um/step)"))?),
            "step" => units.step_s = Some(duration(unit).ok_or_else(|| format!("'{unit}' is not a positive duration like 0.1s or 200ms"))?),
            other => return Err(format!("unknown key '{other}' in '{part}' (keys: x, value, step)")),
        }
    }
    Ok(units)
}

fn duration(text: &str) -> Option<f64> {
    let text = text.trim();
    let split = text.find(|c: char| c.is_alphabetic() || c == '\u{b5}')?;
    let (number, unit) = text.split_at(split);
    let v: f64 = number.trim().parse().ok()?;
    let v = v * lookup(DURATIONS, unit)?;
    (v.is_finite() && v > 0.0).then_some(v)
}
