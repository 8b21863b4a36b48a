//! Regions of the state space given as linear constraints, evaluated exactly on the vertices
//! of the controllability graph: `0<x1<1/2, x2<x1` (the paper's lower triangle), `x1=1/2`,
//! `x1+x2=1`, or a name. They let the paper's claims be checked by computation: how many
//! vertices a region holds, in how many SCCs, and whether any edge leaves it.

use crate::analysis::graph::{ControllabilityGraph, Sccs};
use crate::physics::equilibria::{Fraction, checked_add, checked_mul, parse_fraction, to_f64};
use serde::Serialize;

/// Regions with a name, and what they stand for (two particles; `diagonal` and the
/// `xi-half` lines take any number).
pub const NAMED: &[(&str, &str)] = &[
    ("triangle", "0<x1<1/2, x2<x1"),
    ("quarter", "0<x1<1/2, 0<x2<1/2"),
    ("x1-half", "x1=1/2"),
    ("x2-half", "x2=1/2"),
    ("x3-half", "x3=1/2"),
    ("anti-diagonal", "x1+x2=1"),
];

#[derive(Clone, Copy, Debug, PartialEq)]
enum Op {
    Less,
    LessEq,
    Equal,
}

/// `coeffs . x + constant  op  0`.
#[derive(Clone, Debug, PartialEq)]
struct Constraint {
    coeffs: Vec<Fraction>,
    constant: Fraction,
    op: Op,
}

/// A conjunction of linear constraints on `x1..xn`.
#[derive(Clone, Debug, PartialEq)]
pub struct Region {
    /// As given (a name is kept as given).
    pub text: String,
    /// The constraints spelled out.
    pub definition: String,
    constraints: Vec<Constraint>,
}

/// A linear form `coeffs . x + constant` while parsing.
#[derive(Clone, Debug)]
struct Linear {
    coeffs: Vec<Fraction>,
    constant: Fraction,
}

impl Linear {
    fn constant(c: Fraction, n: usize) -> Linear {
        Linear {
            coeffs: vec![Fraction::from_integer(0); n],
            constant: c,
        }
    }

    fn is_constant(&self) -> bool {
        self.coeffs.iter().all(|c| *c.numer() == 0)
    }

    /// `f` times the form, exactly; the forms' numbers are checked, as they come from the
    /// user and `Ratio`'s own operators panic past 64 bits.
    fn scale(mut self, f: Fraction) -> Result<Linear, RegionError> {
        for c in self.coeffs.iter_mut().chain(std::iter::once(&mut self.constant)) {
            *c = checked_mul(*c, f).ok_or_else(too_large)?;
        }
        Ok(self)
    }

    /// The form plus `sign` times `other`.
    fn add(mut self, other: &Linear, sign: i64) -> Result<Linear, RegionError> {
        let s = Fraction::from_integer(sign);
        let terms = self.coeffs.iter_mut().zip(&other.coeffs);
        for (c, o) in terms.chain(std::iter::once((&mut self.constant, &other.constant))) {
            *c = checked_mul(*o, s)
                .and_then(|o| checked_add(*c, o))
                .ok_or_else(too_large)?;
        }
        Ok(self)
    }
}

fn too_large() -> RegionError {
    RegionError::TooLarge
}

/// Why a region expression is refused; `at` says where in it.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum RegionError {
    /// A coefficient past 64-bit fractions.
    #[error("its numbers grow too large to compute exactly (past 64-bit fractions)")]
    TooLarge,
    /// `x` followed by something other than a coordinate number.
    #[error("'x{digits}' is not a coordinate: use x1..x{particles}")]
    NotACoordinate {
        /// What follows `x`.
        digits: String,
        /// The particle count p.
        particles: usize,
    },
    /// A character the syntax does not have there.
    #[error("unexpected '{0}'")]
    Unexpected(char),
    /// A division by zero or by a coordinate.
    #[error("can only divide by a nonzero number")]
    DivideByZero,
    /// A product of two coordinates.
    #[error("a product of two coordinates is not linear")]
    NotLinear,
    /// Something else where `what` was expected.
    #[error("expected {what} {at}")]
    Expected {
        /// What was expected.
        what: String,
        /// Where it was met.
        at: String,
    },
    /// No constraint and no name.
    #[error("the region is empty: give constraints like '0<x1<1/2, x2<x1' or a name")]
    Empty,
    /// A number that does not parse.
    #[error(transparent)]
    Number(#[from] crate::physics::units::ParseError),
}

#[derive(Clone, Debug, PartialEq)]
enum Token {
    Number(String),
    Var(usize),
    Sym(&'static str),
}

fn tokens(text: &str, n: usize) -> Result<Vec<Token>, RegionError> {
    let chars: Vec<char> = text.chars().collect();
    let mut out = Vec::new();
    let mut i = 0;
    while i < chars.len() {
        let c = chars[i];
        if c.is_whitespace() {
            i += 1;
        } else if c.is_ascii_digit() || c == '.' {
            let s = i;
            while i < chars.len() && (chars[i].is_ascii_digit() || chars[i] == '.') {
                i += 1;
            }
            out.push(Token::Number(chars[s..i].iter().collect()));
            // `2x1`, `2(x1 - x2)`: a number written against what follows multiplies it.
            if i < chars.len() && (chars[i] == 'x' || chars[i] == '(') {
                out.push(Token::Sym("*"));
            }
        } else if c == 'x' {
            let s = i + 1;
            i += 1;
            while i < chars.len() && chars[i].is_ascii_digit() {
                i += 1;
            }
            let digits: String = chars[s..i].iter().collect();
            match digits.parse::<usize>() {
                Ok(v) if (1..=n).contains(&v) => out.push(Token::Var(v - 1)),
                _ => {
                    return Err(RegionError::NotACoordinate {
                        digits: digits.to_string(),
                        particles: n,
                    });
                }
            }
        } else {
            let two: String = chars[i..(i + 2).min(chars.len())].iter().collect();
            let sym = ["<=", ">=", "=="].into_iter().find(|s| *s == two).or_else(|| {
                ["<", ">", "=", "+", "-", "*", "/", "(", ")", ","]
                    .into_iter()
                    .find(|s| s.starts_with(c))
            });
            match sym {
                Some(s) => {
                    i += s.len();
                    out.push(Token::Sym(s));
                }
                None => return Err(RegionError::Unexpected(c)),
            }
        }
    }
    Ok(out)
}

struct Parser<'a> {
    toks: &'a [Token],
    pos: usize,
    n: usize,
}

impl Parser<'_> {
    fn peek_sym(&self) -> Option<&'static str> {
        match self.toks.get(self.pos) {
            Some(Token::Sym(s)) => Some(s),
            _ => None,
        }
    }

    fn where_(&self) -> String {
        match self.toks.get(self.pos) {
            None => "at the end".into(),
            Some(Token::Number(s)) => format!("at '{s}'"),
            Some(Token::Var(v)) => format!("at 'x{}'", v + 1),
            Some(Token::Sym(s)) => format!("at '{s}'"),
        }
    }

    /// expr := ['-'] term (('+' | '-') term)*
    fn expr(&mut self) -> Result<Linear, RegionError> {
        let mut sign = 1;
        if self.peek_sym() == Some("-") {
            self.pos += 1;
            sign = -1;
        }
        let mut acc = self.term()?.scale(Fraction::from_integer(sign))?;
        while let Some(s @ ("+" | "-")) = self.peek_sym() {
            self.pos += 1;
            let t = self.term()?;
            acc = acc.add(&t, if s == "+" { 1 } else { -1 })?;
        }
        Ok(acc)
    }

    /// term := factor (('*' | '/') factor)*, with at most one non-constant factor
    /// (and never dividing by one): the forms stay linear.
    fn term(&mut self) -> Result<Linear, RegionError> {
        let mut acc = self.factor()?;
        loop {
            let divide = match self.peek_sym() {
                Some("*") => false,
                Some("/") => true,
                _ => return Ok(acc),
            };
            self.pos += 1;
            let f = self.factor()?;
            if divide {
                if !f.is_constant() || *f.constant.numer() == 0 {
                    return Err(RegionError::DivideByZero);
                }
                acc = acc.scale(
                    crate::physics::equilibria::checked_div(Fraction::from_integer(1), f.constant)
                        .ok_or_else(too_large)?,
                )?;
            } else {
                acc = Self::product(acc, f)?;
            }
        }
    }

    fn product(a: Linear, b: Linear) -> Result<Linear, RegionError> {
        if a.is_constant() {
            b.scale(a.constant)
        } else if b.is_constant() {
            a.scale(b.constant)
        } else {
            Err(RegionError::NotLinear)
        }
    }

    /// factor := number | x<i> | '(' expr ')'
    fn factor(&mut self) -> Result<Linear, RegionError> {
        let here = self.where_();
        match self.toks.get(self.pos).cloned() {
            Some(Token::Number(s)) => {
                self.pos += 1;
                Ok(Linear::constant(parse_fraction(&s)?, self.n))
            }
            Some(Token::Var(v)) => {
                self.pos += 1;
                let mut l = Linear::constant(Fraction::from_integer(0), self.n);
                l.coeffs[v] = Fraction::from_integer(1);
                Ok(l)
            }
            Some(Token::Sym("(")) => {
                self.pos += 1;
                let e = self.expr()?;
                if self.peek_sym() != Some(")") {
                    return Err(RegionError::Expected {
                        what: "')'".into(),
                        at: self.where_(),
                    });
                }
                self.pos += 1;
                Ok(e)
            }
            _ => Err(RegionError::Expected {
                what: format!("a number or x1..x{}", self.n),
                at: here,
            }),
        }
    }
}

impl Region {
    /// A name from `NAMED`, `diagonal`, or constraints separated by commas, each a chain of
    /// comparisons (`<`, `<=`, `>`, `>=`, `=`) between linear expressions in `x1..xn`.
    pub fn parse(text: &str, particles: usize) -> Result<Region, RegionError> {
        let name = text.trim();
        let definition = if name == "diagonal" {
            (1..=particles).map(|i| format!("x{i}")).collect::<Vec<_>>().join("=")
        } else if let Some((_, d)) = NAMED.iter().find(|(n, _)| *n == name) {
            d.to_string()
        } else {
            name.to_string()
        };
        if definition.is_empty() {
            return Err(RegionError::Empty);
        }
        let toks = tokens(&definition, particles)?;
        let mut p = Parser {
            toks: &toks,
            pos: 0,
            n: particles,
        };
        let mut constraints = Vec::new();
        loop {
            let mut left = p.expr()?;
            let mut compared = false;
            while let Some(op @ ("<" | "<=" | ">" | ">=" | "=" | "==")) = p.peek_sym() {
                p.pos += 1;
                let right = p.expr()?;
                // left op right  ->  (left - right) op' 0 with op' in {<, <=, =}
                let (form, op) = match op {
                    "<" => (left.clone().add(&right, -1)?, Op::Less),
                    "<=" => (left.clone().add(&right, -1)?, Op::LessEq),
                    ">" => (right.clone().add(&left, -1)?, Op::Less),
                    ">=" => (right.clone().add(&left, -1)?, Op::LessEq),
                    _ => (left.clone().add(&right, -1)?, Op::Equal),
                };
                constraints.push(Constraint {
                    coeffs: form.coeffs,
                    constant: form.constant,
                    op,
                });
                left = right;
                compared = true;
            }
            if !compared {
                return Err(RegionError::Expected {
                    what: "a comparison (<, <=, >, >=, =)".into(),
                    at: p.where_(),
                });
            }
            match p.peek_sym() {
                None if p.pos == toks.len() => break,
                Some(",") => p.pos += 1,
                _ => {
                    return Err(RegionError::Expected {
                        what: "',' between constraints".into(),
                        at: p.where_(),
                    });
                }
            }
        }
        Ok(Region {
            text: name.to_string(),
            definition,
            constraints,
        })
    }

    /// Whether `x` satisfies every constraint, exactly. Should a value not fit in 64-bit
    /// fractions (coefficients of 19 digits against fine coordinates), that constraint is
    /// evaluated in floating point instead of panicking.
    pub fn contains(&self, x: &[Fraction]) -> bool {
        self.constraints.iter().all(|c| {
            let exact = c
                .coeffs
                .iter()
                .zip(x)
                .try_fold(c.constant, |acc, (a, b)| checked_add(acc, checked_mul(*a, *b)?));
            let sign = match exact {
                Some(v) => v.numer().signum() as f64,
                None => {
                    let v = c
                        .coeffs
                        .iter()
                        .zip(x)
                        .fold(to_f64(c.constant), |acc, (a, b)| acc + to_f64(*a) * to_f64(*b));
                    if v == 0.0 { 0.0 } else { v.signum() }
                }
            };
            match c.op {
                Op::Less => sign < 0.0,
                Op::LessEq => sign <= 0.0,
                Op::Equal => sign == 0.0,
            }
        })
    }
}

/// What the graph says about a region.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RegionReport {
    /// The region's name, or its text.
    pub region: String,
    /// Its constraints, as parsed.
    pub definition: String,
    /// Vertices inside.
    pub vertices: usize,
    /// Distinct SCCs (of the whole graph) those vertices fall in.
    pub sccs: usize,
    /// All of them mutually reachable (and at least one).
    pub one_scc: bool,
    /// The most vertices of the region in one SCC.
    pub largest: usize,
    /// Edges from a vertex inside to one outside.
    pub edges_leaving: usize,
    /// No edge leaves: the region is invariant under the graph's moves.
    pub invariant: bool,
}

/// What the graph says about `region`: its vertices, their SCCs and the edges leaving it.
pub fn report(graph: &ControllabilityGraph, sccs: &Sccs, region: &Region) -> RegionReport {
    let inside: Vec<bool> = graph.vertices.iter().map(|v| region.contains(&v.0)).collect();
    let mut per_scc: std::collections::HashMap<usize, usize> = std::collections::HashMap::new();
    for (v, _) in inside.iter().enumerate().filter(|(_, i)| **i) {
        *per_scc.entry(sccs.of_vertex[v]).or_default() += 1;
    }
    let edges_leaving = graph.edges.iter().filter(|e| inside[e.from] && !inside[e.to]).count();
    let vertices = inside.iter().filter(|i| **i).count();
    RegionReport {
        region: region.text.clone(),
        definition: region.definition.clone(),
        vertices,
        sccs: per_scc.len(),
        one_scc: per_scc.len() == 1,
        largest: per_scc.values().copied().max().unwrap_or(0),
        edges_leaving,
        invariant: edges_leaving == 0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::physics::equilibria::frac;

    fn r(s: &str) -> Region {
        Region::parse(s, 2).unwrap()
    }

    #[test]
    fn constraints_evaluate_exactly() {
        let t = r("0<x1<1/2, x2<x1");
        assert!(t.contains(&[frac(1, 4), frac(1, 6)]));
        assert!(!t.contains(&[frac(1, 4), frac(1, 4)]));
        assert!(!t.contains(&[frac(1, 2), frac(1, 6)]));
        assert_eq!(r("triangle").constraints, t.constraints);
        assert!(r("x1=1/2").contains(&[frac(1, 2), frac(1, 3)]));
        assert!(r("diagonal").contains(&[frac(1, 3), frac(2, 6)]));
        assert!(r("x1 + x2 = 1").contains(&[frac(1, 6), frac(5, 6)]));
        assert!(r("2x1 - x2 >= 0.5").contains(&[frac(1, 2), frac(1, 2)]));
        assert!(!r("2*(x1 - x2) > 1/2").contains(&[frac(1, 2), frac(1, 4)]));
        assert!(r("x1/2 <= 1/4").contains(&[frac(1, 2), frac(1, 4)]));
        let three = Region::parse("diagonal", 3).unwrap();
        assert!(three.contains(&[frac(1, 6), frac(1, 6), frac(1, 6)]));
        assert!(!three.contains(&[frac(1, 6), frac(1, 6), frac(1, 2)]));
    }

    #[test]
    fn malformed_regions_say_what_is_wrong() {
        for (bad, why) in [
            ("0<x1<", "expected a number"),
            ("x3<1", "x1..x2"),
            ("x1", "expected a comparison"),
            ("x1*x2<1", "not linear"),
            ("x1<1 x2<1", "expected ','"),
            ("x1 ? 1", "unexpected '?'"),
            ("x1/x2<1", "divide"),
            ("", "empty"),
            ("(x1<1", "expected ')'"),
            // Each overflowed a 64-bit `Ratio` operator (a panic before).
            ("9223372036854775807x1 + 9223372036854775807x1 < 0", "too large"),
            ("x1 < 4611686018427387904 * 4", "too large"),
            ("x1 / 0.000000000000000001 * 10 < 1", "too large"),
        ] {
            let e = Region::parse(bad, 2).unwrap_err().to_string();
            assert!(e.contains(why), "{bad}: {e}");
        }
    }
}
