//! The value parsers of the flags: each names what is wrong with the value, and clap adds the
//! flag. Also the typed values they return (lengths as typed, position lists, schedules).

use gridmap::physics::dynamics::{Hold, Step};
use gridmap::physics::equilibria::{Fraction, parse_fraction};
use gridmap::physics::model::Quantity;
use gridmap::physics::model::{MAX_MODE, ModeSet};
use gridmap::physics::units::{Length, ParseError, parse_number, parse_with_units};

/// A parse error of a constant of eq. (4); a number beyond what is read names the
/// quantity's range instead (`1e308` is no more an energy density than `1e7` is).
pub(crate) fn with_range(quantity: Quantity, e: ParseError) -> String {
    match e {
        ParseError::OutOfReach(text) => {
            let (lo, hi) = quantity.range();
            format!(
                "{} {text} is outside the physical range {lo:e}..{hi:e} {} this tool computes in",
                quantity.name(),
                quantity.unit()
            )
        }
        other => other.to_string(),
    }
}

/// The most particles a sampled command takes (the tableau of one test grows as p N).
pub const MAX_PARTICLES: u32 = 256;
/// The most particles of a full grid: even 3 points per axis give 3^16 = 4.3e7 cells.
pub const MAX_GRID_PARTICLES: u32 = 16;
/// The most samples per (p, N) of a sweep: 10^9 is hours of work already.
pub const MAX_SAMPLES: u64 = 1_000_000_000;

pub(crate) fn whole_number(s: &str, what: &str) -> Result<u64, String> {
    let v = parse_number(s).map_err(|_| format!("'{s}' is not a whole number of {what}"))?;
    if v.fract() != 0.0 || v < 0.0 {
        return Err(format!("'{s}' is not a whole number of {what}"));
    }
    if v >= u64::MAX as f64 {
        return Err(format!("{s} {what} is far too many"));
    }
    Ok(v as u64)
}

pub(crate) fn particle_count(s: &str) -> Result<u32, String> {
    let p = whole_number(s, "particles")?;
    if p == 0 {
        return Err("needs at least one particle".into());
    }
    if p > MAX_PARTICLES as u64 {
        return Err(format!("at most {MAX_PARTICLES} particles are supported, got {p}"));
    }
    Ok(p as u32)
}

pub(crate) fn map_particles(s: &str) -> Result<u32, String> {
    let p = particle_count(s)?;
    if p < 2 {
        return Err("a map needs at least two particles (its picture is over (x1, x2))".into());
    }
    if p > MAX_GRID_PARTICLES {
        return Err(format!(
            "a full grid of {p} particles has at least 3^{p} cells; at most {MAX_GRID_PARTICLES} particles (use `gridmap sweep` to sample more)"
        ));
    }
    Ok(p)
}

/// `A-B` or `A`, each checked by `one`.
pub(crate) fn range_of(s: &str, one: fn(&str) -> Result<u32, String>) -> Result<(u32, u32), String> {
    match s.split_once('-') {
        Some((a, b)) if !a.trim().is_empty() => {
            let (a, b) = (a.trim(), b.trim());
            if let (Ok(x), Ok(y)) = (a.parse::<u64>(), b.parse::<u64>())
                && x > y
            {
                return Err(format!("the range {s} runs backwards (write FROM-TO with FROM <= TO)"));
            }
            Ok((one(a)?, one(b)?))
        }
        _ => {
            let v = one(s.trim())?;
            Ok((v, v))
        }
    }
}

pub(crate) fn particle_range(s: &str) -> Result<(u32, u32), String> {
    range_of(s, particle_count)
}

pub(crate) fn mode_range(s: &str) -> Result<(u32, u32), String> {
    range_of(s, mode_count)
}

/// A duration: `0.2s`, `20ms`, `10min` (a bare number is seconds), positive and at most a year.
pub(crate) fn duration_arg(s: &str) -> Result<f64, String> {
    let v = parse_with_units(
        s,
        "s",
        &[("s", 1.0), ("ms", 1e-3), ("us", 1e-6), ("min", 60.0), ("h", 3600.0)],
    )
    .map_err(|e| e.to_string())?;
    if !(v > 0.0) {
        return Err(format!("a duration must be positive, got {s}"));
    }
    if v > MAX_HOLD_S {
        return Err(format!("'{s}' is longer than a year"));
    }
    Ok(v)
}

/// A duration or `auto` (`None`: from the physics, `steer::timing`).
pub(crate) fn auto_duration_arg(s: &str) -> Result<AutoDuration, String> {
    if s.trim().eq_ignore_ascii_case("auto") {
        return Ok(AutoDuration(None));
    }
    duration_arg(s)
        .map(|v| AutoDuration(Some(v)))
        .map_err(|e| format!("{e} (or auto)"))
}

/// A duration, or `None` for `auto`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AutoDuration(pub Option<f64>);

/// A temperature: `298K`, `25C` (a bare number is kelvin), above 0 K.
pub(crate) fn temperature_arg(s: &str) -> Result<f64, String> {
    let t = s.trim();
    let v = if let Some(c) = t.strip_suffix('C') {
        parse_number(c).map_err(|e| e.to_string())? + 273.15
    } else {
        parse_number(t.strip_suffix('K').unwrap_or(t)).map_err(|e| e.to_string())?
    };
    if !(v > 0.0 && v < 1e4) {
        return Err(format!("a temperature must be above 0 K (and below 10^4 K), got {s}"));
    }
    Ok(v)
}

pub(crate) fn sample_count(s: &str) -> Result<u64, String> {
    let n = whole_number(s, "samples")?;
    if n == 0 {
        return Err("needs at least one sample".into());
    }
    if n > MAX_SAMPLES {
        return Err(format!(
            "more than {} samples per count; at about 10^6 tests per second that is days of work",
            gridmap::output::figure::thousands(MAX_SAMPLES)
        ));
    }
    Ok(n)
}

pub(crate) fn shard(s: &str) -> Result<(u64, u64), String> {
    let (k, m) = s
        .split_once('/')
        .ok_or_else(|| format!("'{s}' is not K/M (part K of M)"))?;
    let parse = |t: &str| {
        t.trim()
            .parse::<u64>()
            .map_err(|_| format!("'{s}' is not K/M with whole numbers"))
    };
    let (k, m) = (parse(k)?, parse(m)?);
    if m == 0 || k == 0 || k > m {
        return Err(format!("part {k} of {m} does not exist: K runs from 1 to M"));
    }
    Ok((k, m))
}

/// A length as typed and its exact value: errors echo the text, not the normalised value.
#[derive(Clone, Debug)]
pub struct LengthArg {
    pub text: String,
    pub value: Length,
}

impl From<Length> for LengthArg {
    fn from(value: Length) -> LengthArg {
        LengthArg {
            text: value.to_string(),
            value,
        }
    }
}

impl std::fmt::Display for LengthArg {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.text)
    }
}

pub(crate) fn length_arg(s: &str) -> Result<LengthArg, String> {
    Ok(LengthArg {
        text: s.to_string(),
        value: Length::parse(s).map_err(|e| e.to_string())?,
    })
}

/// A number as typed and its value in SI units: errors echo the text.
#[derive(Clone, Debug)]
pub struct NumberArg {
    pub text: String,
    pub value: f64,
}

impl std::fmt::Display for NumberArg {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.text)
    }
}

pub(crate) fn viscosity_arg(s: &str) -> Result<NumberArg, String> {
    Ok(NumberArg {
        text: s.to_string(),
        value: viscosity(s)?,
    })
}

/// A comma-separated list of lengths, with the text as typed (errors echo it).
#[derive(Clone, Debug)]
pub struct LengthList {
    pub text: String,
    pub values: Vec<Length>,
}

pub(crate) fn length(s: &str) -> Result<Length, String> {
    Length::parse(s).map_err(|e| e.to_string())
}

pub(crate) fn length_list(s: &str) -> Result<LengthList, String> {
    let values = s
        .split(',')
        .map(Length::parse)
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| e.to_string())?;
    Ok(LengthList {
        text: s.to_string(),
        values,
    })
}

pub(crate) fn mode_count(s: &str) -> Result<u32, String> {
    match s.trim().parse::<i64>() {
        Ok(n) if (1..=MAX_MODE as i64).contains(&n) => Ok(n as u32),
        Ok(n) if n < 1 => Err(format!("needs a whole number of modes from 1 to {MAX_MODE}, got {n}")),
        Ok(n) => Err(format!("at most {MAX_MODE} modes are supported, got {n}")),
        Err(_) => Err(format!("'{s}' is not a whole number of modes")),
    }
}

pub(crate) fn mode_list(s: &str) -> Result<ModeSet, String> {
    ModeSet::parse_list(s).map_err(|e| e.to_string())
}

pub(crate) fn percent(s: &str) -> Result<f64, String> {
    let v = parse_number(s).map_err(|e| e.to_string())?;
    if (0.0..=100.0).contains(&v) {
        Ok(v)
    } else {
        Err(format!("a percentage runs from 0 to 100, got {s}"))
    }
}

pub(crate) fn viscosity(s: &str) -> Result<f64, String> {
    let v = parse_with_units(s, "Pa s", &[("Pas", 1.0), ("mPas", 1e-3), ("cP", 1e-3), ("P", 0.1)])
        .map_err(|e| with_range(Quantity::Viscosity, e))?;
    if v > 0.0 {
        Ok(v)
    } else {
        Err(format!("viscosity must be positive, got {s}"))
    }
}

/// A coordinate as given: scaled (`1/6`, `0.25`) or a length (`200um`), resolved against H.
#[derive(Clone, Debug)]
pub enum Position {
    Scaled(Fraction),
    Physical(Length),
}

/// A state as typed: its coordinates, and the text (errors echo it).
#[derive(Clone, Debug)]
pub struct PositionList {
    pub text: String,
    pub items: Vec<Position>,
}

pub(crate) fn position_list(s: &str) -> Result<PositionList, String> {
    s.split(',')
        .map(|part| {
            let t = part.trim();
            if t.ends_with('m') {
                Length::parse(t).map(Position::Physical)
            } else {
                parse_fraction(t).map(Position::Scaled)
            }
        })
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| e.to_string())
        .map(|items| PositionList {
            text: s.to_string(),
            items,
        })
}

/// `1:2.0s,3:until-settled`.
#[derive(Clone, Debug)]
pub struct Schedule {
    pub text: String,
    pub steps: Vec<Step>,
}

/// The longest a step may hold its mode: a year, far past any settling time.
pub const MAX_HOLD_S: f64 = 3.15e7;

pub(crate) fn schedule(s: &str) -> Result<Schedule, String> {
    let mut steps = Vec::new();
    for part in s.split(',') {
        let part = part.trim();
        let (mode, hold) = part
            .split_once(':')
            .ok_or_else(|| format!("'{part}' is not MODE:DURATION (like 1:2.5s or 3:until-settled)"))?;
        let mode = match mode.trim().parse::<i64>() {
            Ok(u) if (1..=MAX_MODE as i64).contains(&u) => u as u32,
            _ => {
                return Err(format!(
                    "unknown mode '{}' in '{part}': modes run from 1 to {MAX_MODE}",
                    mode.trim()
                ));
            }
        };
        let hold = match hold.trim() {
            "until-settled" | "settle" => Hold::UntilSettled,
            d => {
                let v = parse_with_units(d, "s", &[("s", 1.0), ("ms", 1e-3), ("min", 60.0), ("h", 3600.0)])
                    .map_err(|e| e.to_string())?;
                if v < 0.0 {
                    return Err(format!("negative duration '{d}' in '{part}'"));
                }
                if v > MAX_HOLD_S {
                    return Err(format!(
                        "duration '{d}' in '{part}' is longer than a year ({MAX_HOLD_S:.3e} s); use until-settled to wait for the equilibrium"
                    ));
                }
                Hold::For(v)
            }
        };
        steps.push(Step { mode, hold });
    }
    Ok(Schedule {
        text: s.to_string(),
        steps,
    })
}

/// `--connections`: a count of at least one.
pub(crate) fn connection_count(s: &str) -> Result<u64, String> {
    match whole_number(s, "connections")? {
        0 => Err("the controller serves at least one connection: give 1 or more".to_string()),
        k => Ok(k),
    }
}

pub(crate) fn robust_k(text: &str) -> Result<f64, String> {
    let k = parse_number(text).map_err(|e| e.to_string())?;
    if !(0.0..=1e6).contains(&k) {
        return Err(format!("'{text}' is not a number of standard deviations in 0..1e6"));
    }
    Ok(k)
}

/// A start or target of `gridmap plan`: an equilibrium label or a state.
#[derive(Clone, Debug)]
pub enum PlanPoint {
    /// `E6(3,2)`.
    Label(String, gridmap::physics::equilibria::Equilibrium),
    State(PositionList),
}

pub(crate) fn plan_point(s: &str) -> Result<PlanPoint, String> {
    if s.trim_start().starts_with(['E', 'e']) {
        gridmap::analysis::plan::parse_label(s).map(|e| PlanPoint::Label(s.trim().to_string(), e))
    } else {
        position_list(s).map(PlanPoint::State)
    }
}

pub(crate) fn plan_tolerance(s: &str) -> Result<f64, String> {
    let v = parse_number(s).map_err(|e| e.to_string())?;
    if !(1e-14..=1e-3).contains(&v) {
        return Err(format!(
            "a tolerance is a fraction of H from 1e-14 (near the rounding of the coordinates) to 1e-3, got {s}"
        ));
    }
    Ok(v)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Text near what the parsers take: digits, units, separators, signs, exponents.
    fn near_miss() -> impl Strategy<Value = String> {
        proptest::collection::vec(
            prop_oneof![
                "[0-9]{1,25}",
                Just("-".to_string()),
                Just("/".to_string()),
                Just(":".to_string()),
                Just(",".to_string()),
                Just(".".to_string()),
                Just("e".to_string()),
                Just("e-400".to_string()),
                Just("um".to_string()),
                Just("s".to_string()),
                Just("until-settled".to_string()),
                Just("18446744073709551615".to_string()),
                Just("340282366920938463463374607431768211456".to_string()),
                ".{0,3}",
            ],
            0..8,
        )
        .prop_map(|parts| parts.concat())
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(2000))]

        /// Every parser of the command line answers `Err` to nonsense, never a panic.
        #[test]
        fn cli_parsers_never_panic(text in prop_oneof![near_miss(), ".{0,40}"]) {
            let _ = schedule(&text);
            let _ = shard(&text);
            let _ = position_list(&text);
            let _ = particle_range(&text);
            let _ = mode_range(&text);
            let _ = sample_count(&text);
            let _ = mode_count(&text);
            let _ = map_particles(&text);
            let _ = percent(&text);
            let _ = viscosity(&text);
            let _ = length_list(&text);
            let _ = length_arg(&text);
            let _ = mode_list(&text);
        }
    }

    #[test]
    fn the_parsers_accept_what_the_help_shows() {
        assert_eq!(shard("2/5"), Ok((2, 5)));
        assert!(shard("0/5").is_err() && shard("6/5").is_err() && shard("1/0").is_err());
        assert_eq!(schedule("1:2.5s,3:until-settled").unwrap().steps.len(), 2);
        assert!(schedule("1:1e300s").is_err());
        assert_eq!(particle_range("2-10"), Ok((2, 10)));
        assert!(particle_range("10-2").is_err());
        assert_eq!(position_list("1/6,240um").unwrap().items.len(), 2);
    }
}
