//! The assignable stable equilibria of the paper, section III.A, in exact rational arithmetic.
//!
//! Under mode `k` (and a positive contrast factor, `A_i > 0`) coordinate `x_i` settles at
//! `(2 i - 1) / (2 k)` inside its cell `](i - 1)/k, i/k[`; the cell borders `i/k` are
//! unstable. `E_k` is the product of those points, `R_k(i_1..i_n)` the open cube of cells
//! around `E_k(i_1..i_n)`, and `E^N` the union of `E_1..E_N`. Points of `E^N` coincide across
//! modes (`E_1(1,1) = E_3(2,2)`), so they are kept as reduced fractions: equality is exact.

use crate::physics::units::{Decimal, ParseError};
use num_rational::Ratio;
use std::fmt;

/// An exact scaled coordinate `x = X / H`.
pub type Fraction = Ratio<i64>;

/// The fraction `num / den`, reduced (panics for `den = 0`).
pub fn frac(num: i64, den: i64) -> Fraction {
    Ratio::new(num, den)
}

/// The value in f64: the numerator over the denominator, each converted to f64 first.
pub fn to_f64(x: Fraction) -> f64 {
    *x.numer() as f64 / *x.denom() as f64
}

/// `n / d` reduced, with a positive denominator, or `None` when it does not fit in `i64`
/// (or `d` is 0).
fn reduced(n: i128, d: i128) -> Option<Fraction> {
    if d == 0 {
        return None;
    }
    let g = num_integer::gcd(n.unsigned_abs(), d.unsigned_abs()) as i128;
    // g >= 1 (d != 0); g <= |d| < 2^127, so the casts and negations stay in range.
    let (mut n, mut d) = (n / g, d / g);
    if d < 0 {
        (n, d) = (-n, -d);
    }
    Some(Ratio::new_raw(i64::try_from(n).ok()?, i64::try_from(d).ok()?))
}

/// `a + b` exactly, `None` past 64 bits (`Ratio`'s own `+` panics or wraps there).
pub fn checked_add(a: Fraction, b: Fraction) -> Option<Fraction> {
    // |numer * denom| < 2^126 each, so the sum fits in i128.
    let (an, ad, bn, bd) = (
        *a.numer() as i128,
        *a.denom() as i128,
        *b.numer() as i128,
        *b.denom() as i128,
    );
    reduced(an * bd + bn * ad, ad * bd)
}

/// `a * b` exactly, `None` past 64 bits.
pub fn checked_mul(a: Fraction, b: Fraction) -> Option<Fraction> {
    let (an, ad, bn, bd) = (
        *a.numer() as i128,
        *a.denom() as i128,
        *b.numer() as i128,
        *b.denom() as i128,
    );
    reduced(an * bn, ad * bd)
}

/// `a / b` exactly, `None` past 64 bits or when `b` is 0.
pub fn checked_div(a: Fraction, b: Fraction) -> Option<Fraction> {
    let (an, ad, bn, bd) = (
        *a.numer() as i128,
        *a.denom() as i128,
        *b.numer() as i128,
        *b.denom() as i128,
    );
    reduced(an * bd, ad * bn)
}

/// `3/8`, `0.375`, `-1/2`: an exact fraction, or a message saying what is wrong.
pub fn parse_fraction(text: &str) -> Result<Fraction, ParseError> {
    let t = text.trim();
    let bad = || ParseError::NotAFraction(t.to_string());
    let decimal = |s: &str| -> Result<Fraction, ParseError> {
        let d = Decimal::parse(s.trim()).ok_or_else(bad)?;
        let too_fine = || ParseError::TooFine(t.to_string());
        let mantissa = i64::try_from(d.mantissa).map_err(|_| too_fine())?;
        if d.exp10 >= 0 {
            let scale = 10i64.checked_pow(d.exp10 as u32).ok_or_else(too_fine)?;
            Ok(Fraction::from_integer(
                mantissa.checked_mul(scale).ok_or_else(too_fine)?,
            ))
        } else {
            let scale = 10i64.checked_pow((-d.exp10) as u32).ok_or_else(too_fine)?;
            Ok(frac(mantissa, scale))
        }
    };
    match t.split_once('/') {
        Some((n, d)) => {
            let (n, d) = (decimal(n)?, decimal(d)?);
            if *d.numer() == 0 {
                return Err(ParseError::DividesByZero(t.to_string()));
            }
            checked_div(n, d).ok_or_else(|| ParseError::TooFine(t.to_string()))
        }
        None => decimal(t),
    }
}

/// The stable coordinate of cell `i` (1-based) of mode `k`: `(2 i - 1) / (2 k)`.
pub fn stable_coordinate(k: u32, i: u32) -> Fraction {
    frac(2 * i as i64 - 1, 2 * k as i64)
}

/// The cell of mode `k` holding `x` (1-based `i` with `x` in `](i-1)/k, i/k[`), or `None`
/// when `x` lies on a border `i/k` (an unstable equilibrium of mode `k`, or a wall).
pub fn cell_of(x: Fraction, k: u32) -> Option<u32> {
    let z = x * Fraction::from_integer(k as i64);
    if z.is_integer() || z <= Fraction::from_integer(0) || z >= Fraction::from_integer(k as i64) {
        None
    } else {
        Some(z.floor().to_integer() as u32 + 1)
    }
}

/// Whether `x` is an equilibrium of mode `u` (`sin(2 pi u x) = 0`: `2 u x` a whole number).
pub fn is_equilibrium_coordinate(x: Fraction, u: u32) -> bool {
    (x * Fraction::from_integer(2 * u as i64)).is_integer()
}

/// A point of `E^N`: exact coordinates in `]0, 1[`.
#[derive(Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Equilibrium(pub Vec<Fraction>);

impl Equilibrium {
    /// `E_k(i_1, ..., i_n)`.
    pub fn of_mode(k: u32, cells: &[u32]) -> Equilibrium {
        Equilibrium(cells.iter().map(|&i| stable_coordinate(k, i)).collect())
    }

    /// The smallest mode `k` with this point in `E_k`, and its cell indices: every
    /// coordinate is `(2 i - 1)/(2 k)`, i.e. `2 k x` is odd.
    pub fn first_mode(&self) -> Option<(u32, Vec<u32>)> {
        // With x = a/b reduced, 2 k x is odd iff 2 k / b is odd: k = (b/2) m with m odd. A common
        // k exists iff every b/2 has the same power of two, and then it is their lcm.
        let mut k: i64 = 1;
        for x in &self.0 {
            let d = *x.denom();
            if d % 2 != 0 {
                return None;
            }
            k = num_integer::lcm(k, d / 2);
        }
        let cells: Option<Vec<u32>> = self
            .0
            .iter()
            .map(|&x| {
                let z = x * Fraction::from_integer(2 * k);
                (z.is_integer() && z.to_integer() % 2 == 1).then(|| ((z.to_integer() + 1) / 2) as u32)
            })
            .collect();
        cells.map(|c| (k as u32, c))
    }

    /// The coordinates as f64.
    pub fn as_f64(&self) -> Vec<f64> {
        self.0.iter().map(|&x| to_f64(x)).collect()
    }

    /// The paper's name, `E_3(1,2)`, with the smallest mode.
    pub fn label(&self) -> String {
        match self.first_mode() {
            Some((k, cells)) => {
                let idx: Vec<String> = cells.iter().map(|i| i.to_string()).collect();
                format!("E{k}({})", idx.join(","))
            }
            None => self.to_string(),
        }
    }

    /// The coordinates as `1/6`, `1/2`.
    pub fn exact(&self) -> Vec<String> {
        self.0.iter().map(|x| x.to_string()).collect()
    }
}

impl fmt::Display for Equilibrium {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "({})", self.exact().join(", "))
    }
}

/// `R_k(i_1, ..., i_n)`: the open cube `prod ](i_j - 1)/k, i_j/k[`, the region of attraction
/// of `E_k(i_1, ..., i_n)` under mode `k` (section III.A).
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct RegionOfAttraction {
    /// The mode k.
    pub mode: u32,
    /// 1-based cell indices.
    pub cells: Vec<u32>,
}

impl RegionOfAttraction {
    /// The cube of mode `k` holding `x`, or `None` when a coordinate lies on a border.
    pub fn containing(x: &[Fraction], k: u32) -> Option<RegionOfAttraction> {
        let cells: Option<Vec<u32>> = x.iter().map(|&c| cell_of(c, k)).collect();
        cells.map(|cells| RegionOfAttraction { mode: k, cells })
    }

    /// `E_k(i_1, ..., i_n)`, the equilibrium the cube attracts to.
    pub fn equilibrium(&self) -> Equilibrium {
        Equilibrium::of_mode(self.mode, &self.cells)
    }

    /// `R6(3,2)`.
    pub fn label(&self) -> String {
        let idx: Vec<String> = self.cells.iter().map(|i| i.to_string()).collect();
        format!("R{}({})", self.mode, idx.join(","))
    }
}

/// The distinct points of `E^N` in `n` dimensions, in order of first appearance (mode `k`
/// ascending, then cells in lexicographic order), each with the first mode that has it.
pub fn assignable_equilibria(modes: u32, particles: usize) -> Vec<Equilibrium> {
    let mut seen = std::collections::HashSet::new();
    let mut out = Vec::new();
    for k in 1..=modes {
        let mut cells = vec![1u32; particles];
        loop {
            let e = Equilibrium::of_mode(k, &cells);
            if seen.insert(e.clone()) {
                out.push(e);
            }
            if !next_tuple(&mut cells, k) {
                break;
            }
        }
    }
    out
}

/// Steps `cells` (each in `1..=k`) to the next tuple in lexicographic order, last index
/// fastest; false after the last one.
pub fn next_tuple(cells: &mut [u32], k: u32) -> bool {
    for j in (0..cells.len()).rev() {
        if cells[j] < k {
            cells[j] += 1;
            cells[j + 1..].fill(1);
            return true;
        }
    }
    false
}

/// An upper bound on `|E^N|` for `n` particles, `sum_k k^n`, computed without building it
/// (`None` past `u128`).
pub fn equilibria_bound(modes: u32, particles: usize) -> Option<u128> {
    (1..=modes as u128).try_fold(0u128, |acc, k| acc.checked_add(k.checked_pow(particles as u32)?))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fractions_parse_exactly() {
        assert_eq!(parse_fraction("1/6").unwrap(), frac(1, 6));
        assert_eq!(parse_fraction("0.25").unwrap(), frac(1, 4));
        assert_eq!(parse_fraction(" 2.5/10 ").unwrap(), frac(1, 4));
        assert_eq!(parse_fraction("5e-1").unwrap(), frac(1, 2));
        assert!(parse_fraction("1/0").unwrap_err().to_string().contains("zero"));
        assert!(parse_fraction("a").is_err());
        assert!(parse_fraction("1/2/3").is_err());
        // `Ratio`'s own division negates i64::MIN here (a panic before).
        assert!(
            parse_fraction("1/-9223372036854775808")
                .unwrap_err()
                .to_string()
                .contains("too many digits")
        );
        assert_eq!(parse_fraction("-9223372036854775808/2").unwrap(), frac(-(1 << 62), 1));
    }

    #[test]
    fn cells_and_labels() {
        assert_eq!(cell_of(frac(1, 6), 3), Some(1));
        assert_eq!(cell_of(frac(1, 3), 3), None);
        assert_eq!(cell_of(frac(1, 2), 2), None);
        assert_eq!(cell_of(frac(1, 2), 3), Some(2));
        assert!(is_equilibrium_coordinate(frac(1, 2), 2));
        assert!(!is_equilibrium_coordinate(frac(1, 3), 2));
        let e = Equilibrium(vec![frac(1, 2), frac(1, 2)]);
        assert_eq!(e.label(), "E1(1,1)");
        assert_eq!(Equilibrium::of_mode(3, &[2, 2]), e);
        assert_eq!(Equilibrium::of_mode(6, &[3, 2]).label(), "E6(3,2)");
        assert_eq!(Equilibrium(vec![frac(1, 6), frac(1, 2)]).label(), "E3(1,2)");
        // 1/4 needs an even mode, 1/6 an odd multiple of 3: no single mode has both.
        assert_eq!(Equilibrium(vec![frac(1, 4), frac(1, 6)]).first_mode(), None);
        assert_eq!(Equilibrium(vec![frac(1, 4), frac(1, 12)]).label(), "E6(2,1)");
    }

    #[test]
    fn counts_of_distinct_equilibria() {
        // 1D: the odd multiples of 1/(2k) over k <= N.
        assert_eq!(assignable_equilibria(1, 2).len(), 1);
        assert_eq!(assignable_equilibria(2, 2).len(), 5);
        assert_eq!(assignable_equilibria(3, 2).len(), 5 + 8);
        assert_eq!(assignable_equilibria(12, 2).len(), 613);
        for n in 1..=12 {
            let all = assignable_equilibria(n, 2);
            assert!(all.len() as u128 <= equilibria_bound(n, 2).unwrap());
            for e in &all {
                let (k, cells) = e.first_mode().unwrap();
                assert_eq!(&Equilibrium::of_mode(k, &cells), e);
                assert!(k <= n);
            }
        }
        assert_eq!(equilibria_bound(3, 3), Some(36));
    }
}
