//! Physical quantities given on the command line, parsed exactly.
//!
//! Lengths are kept as exact decimals (`mantissa * 10^exp10` metres) so that the grid
//! spacing over the channel height is an exact rational: the sample points are then
//! `x = k * s / M` with integers `s`, `M`, which is what makes the degenerate lines exact
//! (DESIGN.md section 2, "Exact degeneracy").

use std::fmt;

/// A length in metres, `mantissa * 10^exp10`, exact.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Length {
    /// Signed so that a negative input can be reported by the caller with its flag.
    pub mantissa: i128,
    /// The power of ten.
    pub exp10: i32,
}

/// Units a length may carry, with their power of ten relative to the metre.
const LENGTH_UNITS: &[(&str, i32)] = &[
    ("m", 0),
    ("cm", -2),
    ("mm", -3),
    ("um", -6),
    ("\u{b5}m", -6),  // MICRO SIGN
    ("\u{3bc}m", -6), // GREEK SMALL LETTER MU
    ("nm", -9),
];

const LENGTH_HINT: &str = "write a length with its unit, e.g. 5um, 5\u{b5}m, 0.005mm or 5e-6m";

/// Why a number, a length or a fraction as typed is refused. Each says what was typed;
/// the command line puts the flag in front.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum ParseError {
    /// Not a number with a unit.
    #[error("'{0}' is not a length: {LENGTH_HINT}")]
    NotALength(String),
    /// A number without a unit.
    #[error("'{0}' has no unit: {LENGTH_HINT}")]
    NoUnit(String),
    /// A unit that is not a length's.
    #[error("unknown length unit '{unit}' in '{text}': use m, cm, mm, um (\u{b5}m) or nm")]
    UnknownLengthUnit {
        /// The unit.
        unit: String,
        /// The whole text.
        text: String,
    },
    /// More digits than an `i128` mantissa holds.
    #[error("'{0}' has too many digits")]
    TooManyDigits(String),
    /// Not a finite number.
    #[error("'{0}' is not a finite number")]
    NotANumber(String),
    /// A number in decimal syntax beyond what is read exactly: a magnitude past 10^300 (or
    /// below 10^-300), or more than 38 digits. The command line names the quantity's range.
    #[error("'{0}' is beyond the numbers read here (magnitudes 1e-300 to 1e300, at most 38 digits)")]
    OutOfReach(String),
    /// Not a number, where a bare number in SI units is taken.
    #[error("'{text}' is not a number in {si}")]
    NotANumberIn {
        /// The text.
        text: String,
        /// The SI unit.
        si: String,
    },
    /// A unit the quantity does not know.
    #[error("unknown unit '{unit}' in '{text}': use {known} (or a bare number in {si})")]
    UnknownUnit {
        /// The unit.
        unit: String,
        /// The whole text.
        text: String,
        /// The units it knows.
        known: String,
        /// Its SI unit.
        si: String,
    },
    /// Neither a number nor a fraction `a/b`.
    #[error("'{0}' is not a number or fraction like 0.25 or 1/6")]
    NotAFraction(String),
    /// More digits than an exact fraction holds.
    #[error("'{0}' has too many digits to hold exactly")]
    TooFine(String),
    /// A fraction with denominator zero.
    #[error("'{0}' divides by zero")]
    DividesByZero(String),
}

impl Length {
    /// `um` micrometres.
    pub fn from_um(um: i64) -> Length {
        Length {
            mantissa: um as i128,
            exp10: -6,
        }
    }

    pub(crate) fn meters(&self) -> f64 {
        self.mantissa as f64 * 10f64.powi(self.exp10)
    }

    /// The length in micrometres (rounded to f64).
    pub fn micrometers(&self) -> f64 {
        self.mantissa as f64 * 10f64.powi(self.exp10 + 6)
    }

    /// `k` times this length, exactly (`None` past 128 bits).
    pub fn times(&self, k: u64) -> Option<Length> {
        Some(Length {
            mantissa: self.mantissa.checked_mul(k as i128)?,
            exp10: self.exp10,
        })
    }

    /// The value in micrometres as an exact decimal string, without trailing zeros.
    pub fn micrometers_exact(&self) -> String {
        exact_decimal(self.mantissa, self.exp10 + 6)
    }

    /// Whether the length is above zero.
    pub fn is_positive(&self) -> bool {
        self.mantissa > 0
    }

    /// `self / other` as a reduced fraction `(num, den)`, both positive.
    /// `None` when either is not positive or the exact values do not fit in 128 bits.
    pub fn ratio(&self, other: &Length) -> Option<(u128, u128)> {
        if !self.is_positive() || !other.is_positive() {
            return None;
        }
        let (mut num, mut den) = (self.mantissa as u128, other.mantissa as u128);
        let shift = self.exp10.checked_sub(other.exp10)?;
        let scale = 10u128.checked_pow(shift.unsigned_abs())?;
        if shift >= 0 {
            num = num.checked_mul(scale)?;
        } else {
            den = den.checked_mul(scale)?;
        }
        let g = num_integer::gcd(num, den);
        Some((num / g, den / g))
    }

    /// Parses `5um`, `5 um`, `5µm`, `0.005mm`, `5e-6m`. A bare number is refused with a
    /// message saying which unit to add.
    pub fn parse(text: &str) -> Result<Length, ParseError> {
        let (number, unit) = split_unit(text);
        let dec = Decimal::parse(number).ok_or_else(|| ParseError::NotALength(text.to_string()))?;
        if unit.is_empty() {
            return Err(ParseError::NoUnit(text.to_string()));
        }
        let &(_, unit_exp) =
            LENGTH_UNITS
                .iter()
                .find(|(name, _)| *name == unit)
                .ok_or_else(|| ParseError::UnknownLengthUnit {
                    unit: unit.to_string(),
                    text: text.to_string(),
                })?;
        Ok(Length {
            mantissa: dec.mantissa,
            exp10: dec
                .exp10
                .checked_add(unit_exp)
                .ok_or_else(|| ParseError::TooManyDigits(text.to_string()))?,
        })
    }
}

fn exponent_follows(rest: &str) -> bool {
    let rest = rest.strip_prefix(['+', '-']).unwrap_or(rest);
    rest.starts_with(|c: char| c.is_ascii_digit())
}

impl fmt::Display for Length {
    /// Micrometres, the unit of the paper, without trailing zeros.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}um", self.micrometers_exact())
    }
}

/// `mantissa * 10^exp10` written out exactly, e.g. `(25, -1)` as `2.5`.
pub fn exact_decimal(mantissa: i128, exp10: i32) -> String {
    let sign = if mantissa < 0 { "-" } else { "" };
    let digits = mantissa.unsigned_abs().to_string();
    if exp10 >= 0 {
        if mantissa == 0 {
            return "0".into();
        }
        return format!("{sign}{digits}{}", "0".repeat(exp10 as usize));
    }
    let frac_len = (-exp10) as usize;
    let padded = if digits.len() <= frac_len {
        format!("{}{digits}", "0".repeat(frac_len + 1 - digits.len()))
    } else {
        digits
    };
    let (int, frac) = padded.split_at(padded.len() - frac_len);
    let frac = frac.trim_end_matches('0');
    if frac.is_empty() {
        format!("{sign}{int}")
    } else {
        format!("{sign}{int}.{frac}")
    }
}

/// An exact decimal number `mantissa * 10^exp10`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Decimal {
    /// The digits, signed.
    pub mantissa: i128,
    /// The power of ten.
    pub exp10: i32,
}

impl Decimal {
    /// Plain decimal syntax: `-12.5`, `5e-6`, `.5`. No `inf`, no `nan`.
    pub fn parse(s: &str) -> Option<Decimal> {
        let (neg, body) = match s.strip_prefix('-') {
            Some(rest) => (true, rest),
            None => (false, s.strip_prefix('+').unwrap_or(s)),
        };
        let (mant, exp) = match body.find(['e', 'E']) {
            Some(i) => (&body[..i], Some(&body[i + 1..])),
            None => (body, None),
        };
        let (int_part, frac_part) = match mant.find('.') {
            Some(i) => (&mant[..i], &mant[i + 1..]),
            None => (mant, ""),
        };
        if int_part.is_empty() && frac_part.is_empty() {
            return None;
        }
        if !int_part.chars().chain(frac_part.chars()).all(|c| c.is_ascii_digit()) {
            return None;
        }
        let mut mantissa: i128 = 0;
        for c in int_part.chars().chain(frac_part.chars()) {
            mantissa = mantissa.checked_mul(10)?.checked_add(c.to_digit(10)? as i128)?;
        }
        let mut exp10 = -i32::try_from(frac_part.len()).ok()?;
        if let Some(e) = exp {
            let e: i32 = e.parse().ok()?;
            // `unsigned_abs`: `i32::MIN.abs()` would overflow.
            if e.unsigned_abs() > 300 {
                return None;
            }
            exp10 = exp10.checked_add(e)?;
        }
        Some(Decimal {
            mantissa: if neg { -mantissa } else { mantissa },
            exp10,
        })
    }

    /// The value as the nearest f64 (its decimal text parsed).
    pub fn value(&self) -> f64 {
        format!("{}e{}", self.mantissa, self.exp10).parse().unwrap_or(f64::NAN)
    }
}

/// A plain finite number (contrast factors); `nan`, `inf` and garbage are refused, and a
/// number beyond what [`Decimal`] holds (`1e308`) is [`ParseError::OutOfReach`].
pub fn parse_number(text: &str) -> Result<f64, ParseError> {
    let t = text.trim();
    match Decimal::parse(t).map(|d| d.value()) {
        Some(v) if v.is_finite() => Ok(v),
        Some(_) => Err(ParseError::OutOfReach(text.to_string())),
        None if is_decimal_syntax(t) => Err(ParseError::OutOfReach(text.to_string())),
        None => Err(ParseError::NotANumber(text.to_string())),
    }
}

/// Whether `t` is a number in plain decimal syntax (digits, a point, an exponent), which
/// `inf` and `nan` are not.
fn is_decimal_syntax(t: &str) -> bool {
    t.parse::<f64>().is_ok()
        && t.chars()
            .all(|c| c.is_ascii_digit() || matches!(c, '.' | 'e' | 'E' | '+' | '-'))
}

/// `text` split into its number and its unit (both trimmed): the unit starts at the first
/// letter that is not an exponent's `e` (`1e-3mm` is `1e-3` and `mm`).
fn split_unit(text: &str) -> (&str, &str) {
    let t = text.trim();
    let split = t
        .char_indices()
        .find(|&(i, c)| c.is_alphabetic() && !((c == 'e' || c == 'E') && exponent_follows(&t[i + 1..])))
        .map(|(i, _)| i)
        .unwrap_or(t.len());
    (t[..split].trim(), t[split..].trim())
}

/// A quantity with an optional unit from `units` (name, factor to the SI unit); a bare
/// number is taken in the SI unit `si`.
pub fn parse_with_units(text: &str, si: &str, units: &[(&str, f64)]) -> Result<f64, ParseError> {
    let (number, unit) = split_unit(text);
    let value = parse_number(number).map_err(|e| match e {
        ParseError::OutOfReach(_) => ParseError::OutOfReach(text.to_string()),
        _ => ParseError::NotANumberIn {
            text: text.to_string(),
            si: si.to_string(),
        },
    })?;
    if unit.is_empty() {
        return Ok(value);
    }
    let compact: String = unit
        .chars()
        .filter(|c| !c.is_whitespace() && *c != '*' && *c != '.' && *c != '\u{b7}')
        .collect();
    units
        .iter()
        .find(|(name, _)| *name == compact)
        .map(|&(_, factor)| value * factor)
        .ok_or_else(|| ParseError::UnknownUnit {
            unit: unit.to_string(),
            text: text.to_string(),
            known: units.iter().map(|(n, _)| *n).collect::<Vec<_>>().join(", "),
            si: si.to_string(),
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lengths_in_every_unit_are_exact() {
        let five = Length::parse("5um").unwrap();
        for s in [
            "5um",
            "5 um",
            "5\u{b5}m",
            "5\u{3bc}m",
            "0.005mm",
            "5e-6m",
            "5E-6 m",
            "5000nm",
            "0.0005cm",
        ] {
            let l = Length::parse(s).unwrap();
            assert_eq!(l.ratio(&five), Some((1, 1)), "{s}");
        }
        let h = Length::parse("800um").unwrap();
        assert_eq!(five.ratio(&h), Some((1, 160)));
        assert_eq!(Length::parse("2.5um").unwrap().ratio(&h), Some((1, 320)));
        assert_eq!(Length::parse("7um").unwrap().ratio(&h), Some((7, 800)));
    }

    #[test]
    fn numbers_past_the_exponent_limit_are_out_of_reach_not_garbage() {
        for t in [
            "1e308",
            "-1e308",
            "1e-308",
            "123456789012345678901234567890123456789012",
        ] {
            assert_eq!(parse_number(t), Err(ParseError::OutOfReach(t.to_string())), "{t}");
        }
        // Control: in reach, and garbage stays garbage.
        assert_eq!(parse_number("1e300"), Ok(1e300));
        for t in ["inf", "nan", "-inf", "1e", "x"] {
            assert_eq!(parse_number(t), Err(ParseError::NotANumber(t.to_string())), "{t}");
        }
    }

    #[test]
    fn exact_decimals() {
        assert_eq!(exact_decimal(25, -1), "2.5");
        assert_eq!(exact_decimal(5, 0), "5");
        assert_eq!(exact_decimal(5, 2), "500");
        assert_eq!(exact_decimal(3, -3), "0.003");
        assert_eq!(exact_decimal(30, -1), "3");
        assert_eq!(
            Length::parse("0.1um").unwrap().times(3).unwrap().micrometers_exact(),
            "0.3"
        );
        assert_eq!(Length::parse("5e-6m").unwrap().to_string(), "5um");
    }

    #[test]
    fn bad_lengths_say_why() {
        assert!(Length::parse("5").unwrap_err().to_string().contains("no unit"));
        assert!(
            Length::parse("5parsec")
                .unwrap_err()
                .to_string()
                .contains("unknown length unit 'parsec'")
        );
        assert!(Length::parse("abc").unwrap_err().to_string().contains("not a length"));
        assert!(Length::parse("nan").unwrap_err().to_string().contains("not a length"));
        assert!(Length::parse("").is_err());
        assert!(!Length::parse("0um").unwrap().is_positive());
        assert!(!Length::parse("-1mm").unwrap().is_positive());
    }

    #[test]
    fn numbers_refuse_nan_and_inf() {
        assert_eq!(parse_number("0.17").unwrap(), 0.17);
        assert_eq!(parse_number("-0.5").unwrap(), -0.5);
        assert!(parse_number("nan").is_err());
        assert!(parse_number("inf").is_err());
        assert!(parse_number("1e999").is_err());
    }

    #[test]
    fn units_convert() {
        let visc = [("Pas", 1.0), ("mPas", 1e-3)];
        assert!((parse_with_units("0.89mPa s", "Pa s", &visc).unwrap() - 0.89e-3).abs() < 1e-18);
        assert_eq!(parse_with_units("1e-3", "Pa s", &visc).unwrap(), 1e-3);
        assert!(parse_with_units("1 furlong", "Pa s", &visc).is_err());
    }
}
