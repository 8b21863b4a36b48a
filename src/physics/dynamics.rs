//! The motion of the particles under one mode, in closed form (DESIGN.md section 1, from
//! Lemma 1), and what follows from it without time stepping: when a coordinate crosses a
//! cell border of another mode, which regions of attraction a trajectory passes through, and
//! how a schedule of modes moves a state.
//!
//! Under mode `u`, coordinate `x` obeys `dx/dt = A u sin(2 pi u x)` (eq. (11)). Inside the cell
//! `]j/u, (j+1)/u[` put `y = u x - j` in `]0, 1[`; then `dy/dt = A u^2 sin(2 pi y)` and
//! `d/dt tan(pi y) = 2 pi A u^2 tan(pi y)`, so
//!
//! ```text
//! tan(pi y(t)) = tan(pi y(0)) exp(s),   s = 2 pi A u^2 t.
//! ```
//!
//! With `A > 0` the coordinate settles at the cell centre `y = 1/2`, the stable equilibrium
//! `(2j+1)/(2u)`. Coordinates evolve independently, each with its own `A_i`.

use crate::physics::equilibria::{Fraction, RegionOfAttraction, frac, is_equilibrium_coordinate, to_f64};
use crate::physics::model::{ModeSet, Physics};
use std::f64::consts::PI;

/// A trajectory counts as settled once every coordinate is within this distance of its limit,
/// in scaled units (0.8 nm in an 800 um channel).
pub const SETTLE_TOL: f64 = 1e-6;

/// Two border crossings whose times differ by at most this fraction count as simultaneous:
/// the cube between them is held for no usable time, so it gives no switching edge.
/// Crossings that are simultaneous in exact arithmetic (equal `A_i` and mirrored or equal
/// starts) come out bit for bit equal, since every time is computed from exact fractions.
pub const TIE_REL_TOL: f64 = 1e-9;

/// `A_{i,u}` in 1/s for every particle `i` and every mode `u` of a set.
#[derive(Clone, Debug, PartialEq)]
pub struct Coefficients {
    modes: Vec<u32>,
    /// `values[j][i]` for the `j`-th mode.
    values: Vec<Vec<f64>>,
}

impl Coefficients {
    /// From the physics of eq. (4): `physics.energy` holds one value per mode of `modes`.
    pub fn new(physics: &Physics, modes: &ModeSet) -> Coefficients {
        Coefficients {
            modes: modes.modes().to_vec(),
            values: (0..modes.len())
                .map(|j| {
                    (0..physics.particles.len())
                        .map(|i| physics.coefficient(i, j))
                        .collect()
                })
                .collect(),
        }
    }

    /// The same `A_i` under every mode `1..=max_mode` (the paper's simplification).
    pub fn uniform(a: &[f64], max_mode: u32) -> Coefficients {
        Coefficients {
            modes: (1..=max_mode).collect(),
            values: vec![a.to_vec(); max_mode as usize],
        }
    }

    /// `A_{i,u}` of every particle under mode `u`; panics for a mode outside the set.
    pub fn of_mode(&self, u: u32) -> &[f64] {
        // Cannot fail for a caller that built the coefficients for every mode it plays, as
        // `simulate`, the graph and the trajectories do (their modes are checked when parsed).
        let j = self.modes.binary_search(&u).expect("mode in the coefficient set");
        &self.values[j]
    }

    /// The particle count p.
    pub fn particles(&self) -> usize {
        self.values.first().map_or(0, Vec::len)
    }
}

/// `ln tan(pi d)` for `d` in `]0, 1/2[`, accurate at both ends: near 1/2 it is evaluated as
/// `-ln tan(pi (1/2 - d))` (and `1/2 - d` is exact in floating point for `d >= 1/4`).
fn ln_tan_pi(d: f64) -> f64 {
    if d <= 0.25 {
        (PI * d).tan().ln()
    } else {
        -(PI * (0.5 - d)).tan().ln()
    }
}

/// The closed form inside one cell: `y(0) = y0` in `[0, 1]`, `s = 2 pi A u^2 t` (either sign).
/// Works on the distance `d = min(y, 1 - y)` to the nearer border, which obeys
/// `tan(pi d(t)) = tan(pi d0) exp(s)` on both halves of the cell (Lemma 2's reflection).
pub fn cell_flow(y0: f64, s: f64) -> f64 {
    by_nearer_border(y0, |d0| {
        let g = ln_tan_pi(d0) + s;
        // tan(pi d) = e^g; below 1 solve for d, above it for 1/2 - d (tan(pi (1/2 - d)) = e^-g).
        if g <= 0.0 {
            g.exp().atan() / PI
        } else {
            0.5 - (-g).exp().atan() / PI
        }
    })
}

/// A cell coordinate `y0` moved by `flow`, which maps the distance `d0` to the nearer border
/// (in `]0, 1/2[`) to its new distance: the borders and the middle stay where they are, and
/// the upper half is the lower one reflected.
#[inline(always)]
fn by_nearer_border(y0: f64, flow: impl FnOnce(f64) -> f64) -> f64 {
    if y0 <= 0.0 || y0 >= 1.0 || y0 == 0.5 {
        return y0;
    }
    let (d0, upper) = if y0 < 0.5 { (y0, false) } else { (1.0 - y0, true) };
    let d = flow(d0);
    if upper { 1.0 - d } else { d }
}

/// [`cell_flow`] with the growth `e^s` given instead of `s`: `tan(pi d) = tan(pi d0) e^s` as
/// a product, no logarithm, for a caller that plays the same `s` many times and computes its
/// exponential once (`steer::Model::flow_with`, a step's sub-steps). The same closed form; it
/// agrees with `cell_flow` to a few ulps (a test). `e^s` may overflow to infinity or vanish:
/// the limits are the borders' (1/2 and 0), as there.
pub fn cell_flow_by(y0: f64, growth: f64) -> f64 {
    by_nearer_border(y0, |d0| {
        // tan(pi d0), accurate at both ends (as `ln_tan_pi`), times the growth.
        let t = if d0 <= 0.25 {
            (PI * d0).tan() * growth
        } else {
            growth / (PI * (0.5 - d0)).tan()
        };
        // Below 1 solve for d, above it for 1/2 - d (tan(pi (1/2 - d)) = 1 / t).
        if t <= 1.0 {
            t.atan() / PI
        } else {
            0.5 - (1.0 / t).atan() / PI
        }
    })
}

/// [`position`] with the growth `e^s` of its cell flow given (`s = 2 pi a u^2 t`).
/// The scalar form of [`positions_by`], which the steering loop plays (and tests hold to this).
pub fn position_by(x0: f64, u: u32, growth: f64) -> f64 {
    in_cell(x0, u, |y| cell_flow_by(y, growth))
}

/// [`position_by`] for a whole state at once: every coordinate `x_um[i]` (um, in a channel
/// `height_um` high) moved under mode `u` with growth `growths[i]`, four at a time through
/// `wide`'s vectorised sine, cosine and arctangent (SIMD ports of Cephes' polynomial
/// approximations). The same closed form as `cell_flow_by`, operation for operation, except
/// that `tan(pi d0)` is `sin / cos` and that every branch is a lane select; the two agree to a few
/// ulps (a test holds the batch to the scalar form and `wide`'s functions to libm's on the
/// ranges used: `pi d0` in `]0, pi/4]`, arctangents of `[0, 1]`). Each coordinate takes the
/// same lane arithmetic wherever it sits in the state (the last group is padded), so a run
/// and its replay agree bit for bit.
pub fn positions_by(x_um: &mut [f64], u: u32, growths: &[f64], height_um: f64) {
    debug_assert_eq!(x_um.len(), growths.len());
    let mut xs = x_um.chunks_exact_mut(4);
    let mut gs = growths.chunks_exact(4);
    for (x, g) in (&mut xs).zip(&mut gs) {
        let moved = lanes_by([x[0], x[1], x[2], x[3]], [g[0], g[1], g[2], g[3]], u, height_um);
        x.copy_from_slice(&moved);
    }
    let (x, g) = (xs.into_remainder(), gs.remainder());
    if !x.is_empty() {
        // Padding lanes sit on a border (0 stays 0) with unit growth.
        let (mut xl, mut gl) = ([0.0; 4], [1.0; 4]);
        xl[..x.len()].copy_from_slice(x);
        gl[..g.len()].copy_from_slice(g);
        let moved = lanes_by(xl, gl, u, height_um);
        x.copy_from_slice(&moved[..x.len()]);
    }
}

/// Four lanes of [`positions_by`]: `in_cell`, `by_nearer_border` and `cell_flow_by` with
/// their branches as selects.
#[inline(always)]
fn lanes_by(x_um: [f64; 4], growth: [f64; 4], u: u32, height_um: f64) -> [f64; 4] {
    use wide::f64x4;
    let (zero, one, half, pi) = (f64x4::ZERO, f64x4::ONE, f64x4::splat(0.5), f64x4::splat(PI));
    let (uf, h, g) = (f64x4::splat(u as f64), f64x4::splat(height_um), f64x4::from(growth));
    let z = uf * (f64x4::from(x_um) / h);
    let j = z.floor();
    let y0 = z - j;
    let fixed = y0.simd_le(zero) | y0.simd_ge(one) | y0.simd_eq(half);
    let upper = y0.simd_gt(half);
    let d0 = upper.select(one - y0, y0);
    // tan(pi d0) from the nearer end: below 1/4 directly, above it as 1 / tan(pi (1/2 - d0)).
    let near = d0.simd_le(f64x4::splat(0.25));
    let (sin, cos) = (pi * near.select(d0, half - d0)).sin_cos();
    let t = near.select(sin / cos * g, g / (sin / cos));
    // Below 1 solve for d, above it for 1/2 - d.
    let below = t.simd_le(one);
    let angle = below.select(t, one / t).atan() / pi;
    let d = below.select(angle, half - angle);
    let y = fixed.select(y0, upper.select(one - d, d));
    ((j + y) / uf * h).to_array()
}

/// A coordinate `x0` moved within its cell of mode `u` by `flow` (on the cell's own
/// coordinate in `[0, 1]`).
#[inline(always)]
fn in_cell(x0: f64, u: u32, flow: impl FnOnce(f64) -> f64) -> f64 {
    let uf = u as f64;
    let z = uf * x0;
    let j = z.floor();
    (j + flow(z - j)) / uf
}

/// Coordinate `x0` after time `t` (s) under mode `u` with coefficient `a` (1/s): the
/// closed-form solution of eq. (11).
pub fn position(x0: f64, u: u32, a: f64, t: f64) -> f64 {
    let uf = u as f64;
    let s = 2.0 * PI * a * uf * uf * t;
    in_cell(x0, u, |y| cell_flow(y, s))
}

/// One coordinate of a state: its value, and the exact fraction it equals while it has not
/// moved (an equilibrium, or a start given exactly). Exactness decides, without rounding,
/// whether a coordinate sits on an equilibrium or a cell border.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Coord {
    /// The value, scaled (`x = X / H`).
    pub value: f64,
    /// The exact fraction it equals, while it has not moved.
    pub exact: Option<Fraction>,
}

impl Coord {
    /// A coordinate at the exact fraction `x`.
    pub fn exact(x: Fraction) -> Coord {
        Coord {
            value: to_f64(x),
            exact: Some(x),
        }
    }

    /// A coordinate at `value`, not known exactly.
    pub fn float(value: f64) -> Coord {
        Coord { value, exact: None }
    }

    /// `floor(k x)`, and whether `k x` is a whole number (x on a border of mode `k`).
    fn scaled_floor(&self, k: u32) -> (i64, bool) {
        match self.exact {
            Some(r) => {
                let z = r * Fraction::from_integer(k as i64);
                (z.floor().to_integer(), z.is_integer())
            }
            None => {
                let z = self.value * k as f64;
                (z.floor() as i64, z == z.floor())
            }
        }
    }
}

/// `min(y, 1 - y)` with `y = u x - cell`, rounded once from the exact value, so that mirrored
/// points (`x` and `1 - x`) get bit-identical distances and hence crossing times.
fn border_distance(x: Fraction, mode: u32, cell: i64) -> f64 {
    let y = x * Fraction::from_integer(mode as i64) - Fraction::from_integer(cell);
    to_f64(y.min(Fraction::from_integer(1) - y))
}

/// One coordinate under one mode, `A > 0`: where it starts, which cell it is in, and the
/// equilibrium it settles at.
#[derive(Clone, Copy, Debug)]
pub struct Motion {
    /// The start.
    pub start: Coord,
    /// The mode played.
    pub mode: u32,
    /// `A_{i,u}`, 1/s.
    pub a: f64,
    /// `floor(u x0)`: the cell `]j/u, (j+1)/u[` (0-based).
    pub cell: i64,
    /// Distance from the start to the nearer border of the cell, in cell units (`]0, 1/2]`).
    d0: f64,
    /// The stable equilibrium reached, or `None` when the start is an equilibrium of the mode
    /// (stable or not) and stays.
    pub target: Option<Fraction>,
}

impl Motion {
    /// The motion from `start` under mode `mode` with coefficient `a > 0` (eq. (4)'s `A_{i,u}`).
    pub fn new(start: Coord, mode: u32, a: f64) -> Motion {
        debug_assert!(a > 0.0, "the closed form of a Motion assumes A > 0");
        let (cell, _) = start.scaled_floor(mode);
        let stays = match start.exact {
            Some(r) => is_equilibrium_coordinate(r, mode),
            None => {
                let y = start.value * mode as f64 - cell as f64;
                y == 0.0 || y == 0.5
            }
        };
        let d0 = match start.exact {
            Some(r) => border_distance(r, mode, cell),
            None => {
                let y0 = Self::cell_position(start, mode, cell);
                y0.min(1.0 - y0)
            }
        };
        Motion {
            start,
            mode,
            a,
            cell,
            d0,
            target: (!stays).then(|| frac(2 * cell + 1, 2 * mode as i64)),
        }
    }

    /// `u x - j`, exactly when `x` is exact.
    fn cell_position(x: Coord, mode: u32, cell: i64) -> f64 {
        match x.exact {
            Some(r) => to_f64(r * Fraction::from_integer(mode as i64) - Fraction::from_integer(cell)),
            None => x.value * mode as f64 - cell as f64,
        }
    }

    /// `2 pi A u^2`: the rate of `ln tan(pi d)`.
    fn rate(&self) -> f64 {
        2.0 * PI * self.a * (self.mode as f64).powi(2)
    }

    /// +1 moving up, -1 down, 0 staying.
    pub fn direction(&self) -> i32 {
        match self.target {
            None => 0,
            Some(e) if to_f64(e) > self.start.value => 1,
            Some(_) => -1,
        }
    }

    /// The position at time `t` (s).
    pub fn at(&self, t: f64) -> f64 {
        if self.target.is_none() {
            return self.start.value;
        }
        let u = self.mode as f64;
        let y0 = Self::cell_position(self.start, self.mode, self.cell);
        (self.cell as f64 + cell_flow(y0, self.rate() * t)) / u
    }

    /// The coordinate after time `t`: exact while it stays, and its exact limit for `t = inf`.
    pub fn coord_at(&self, t: f64) -> Coord {
        match self.target {
            None => self.start,
            Some(e) if t.is_infinite() => Coord::exact(e),
            Some(_) => Coord::float(self.at(t)),
        }
    }

    /// The time (s) at which the coordinate is at `x`, for `x` strictly between the start and
    /// the target: `t = (ln tan(pi d_x) - ln tan(pi d_0)) / (2 pi A u^2)`.
    pub fn time_to(&self, x: Fraction) -> f64 {
        let d = border_distance(x, self.mode, self.cell);
        ((ln_tan_pi(d) - ln_tan_pi(self.d0)) / self.rate()).max(0.0)
    }

    /// The time (s) after which the coordinate stays within `tol` (scaled) of its target.
    pub fn settle_time(&self, tol: f64) -> f64 {
        if self.target.is_none() {
            return 0.0;
        }
        let d = 0.5 - self.mode as f64 * tol;
        if self.d0 >= d {
            0.0
        } else {
            (ln_tan_pi(d) - ln_tan_pi(self.d0)) / self.rate()
        }
    }

    /// The cell of mode `k` (0-based) the coordinate is in just after t = 0, and every border
    /// of mode `k` it crosses on the way to its target: `(time, cell entered)` in order.
    /// `None` when it stays on a border of mode `k` for ever (no cube of mode `k` is visited).
    pub fn crossings(&self, k: u32) -> Option<(i64, Vec<(f64, i64)>)> {
        let (floor, on_border) = self.start.scaled_floor(k);
        let dir = self.direction();
        let Some(target) = self.target else {
            return (!on_border).then(|| (floor, Vec::new()));
        };
        let kt = target * Fraction::from_integer(k as i64);
        let border = |m: i64| frac(m, k as i64);
        if dir > 0 {
            let first = floor + 1;
            let last = kt.ceil().to_integer() - 1;
            Some((floor, (first..=last).map(|m| (self.time_to(border(m)), m)).collect()))
        } else {
            let first = if on_border { floor - 1 } else { floor };
            let last = kt.floor().to_integer() + 1;
            let cells = (last..=first).rev().map(|m| (self.time_to(border(m)), m - 1)).collect();
            Some((if on_border { floor - 1 } else { floor }, cells))
        }
    }
}

/// A stretch of time during which a trajectory stays in one region of attraction.
#[derive(Clone, Debug, PartialEq)]
pub struct Passage {
    /// The region (of attraction of some mode).
    pub region: RegionOfAttraction,
    /// Seconds after the mode was switched on.
    pub enter: f64,
    /// `inf` when the trajectory never leaves.
    pub exit: f64,
}

/// Every region of attraction of mode `k` that the trajectory from `start` under mode `u`
/// passes through, in order, with its entry and exit times; and how many groups of border
/// crossings were merged as near-simultaneous (`TIE_REL_TOL`) without being exactly equal.
/// Switching to `k` while inside `R_k(q)` takes the state to `q` (section III.B, Step 2).
pub fn passages(start: &[Coord], u: u32, a: &[f64], k: u32) -> (Vec<Passage>, usize) {
    let mut cells = Vec::with_capacity(start.len());
    let mut events: Vec<(f64, usize, i64)> = Vec::new();
    for (i, (&c, &ai)) in start.iter().zip(a).enumerate() {
        match Motion::new(c, u, ai).crossings(k) {
            None => return (Vec::new(), 0),
            Some((cell, list)) => {
                cells.push(cell);
                events.extend(list.into_iter().map(|(t, m)| (t, i, m)));
            }
        }
    }
    events.sort_by(|x, y| x.0.total_cmp(&y.0));
    let region = |cells: &[i64]| RegionOfAttraction {
        mode: k,
        cells: cells.iter().map(|&c| c as u32 + 1).collect(),
    };
    let mut out = Vec::new();
    let mut near_ties = 0;
    let mut enter = 0.0;
    let mut e = 0;
    while e < events.len() {
        let t = events[e].0;
        let mut end = e + 1;
        while end < events.len() && events[end].0 - t <= TIE_REL_TOL * events[end].0.abs() {
            end += 1;
        }
        if end - e > 1 && events[e..end].iter().any(|ev| ev.0 != t) {
            near_ties += 1;
        }
        out.push(Passage {
            region: region(&cells),
            enter,
            exit: t,
        });
        for &(_, i, m) in &events[e..end] {
            cells[i] = m;
        }
        enter = events[end - 1].0;
        e = end;
    }
    out.push(Passage {
        region: region(&cells),
        enter,
        exit: f64::INFINITY,
    });
    (out, near_ties)
}

/// How long a mode is held.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Hold {
    /// Seconds.
    For(f64),
    /// Until every coordinate is within `SETTLE_TOL` of its equilibrium; the state is then
    /// taken to be that equilibrium, exactly.
    UntilSettled,
}

/// One step of a schedule: a mode and how long it is held.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Step {
    /// The mode played.
    pub mode: u32,
    /// How long.
    pub hold: Hold,
}

/// One step of a simulated schedule.
#[derive(Clone, Debug)]
pub struct Segment {
    /// The mode played.
    pub mode: u32,
    /// Time (s) at which the mode was switched on, and off.
    pub t0: f64,
    /// ... and off.
    pub t1: f64,
    /// Each coordinate's motion.
    pub motions: Vec<Motion>,
    /// The state at `t1`.
    pub end: Vec<Coord>,
    /// Regions of attraction of modes `1..=through` entered before the mode is switched off,
    /// with times relative to `t0`.
    pub passages: Vec<Passage>,
}

impl Segment {
    /// The state at absolute time `t` in `[t0, t1]`.
    pub fn state_at(&self, t: f64) -> Vec<f64> {
        self.motions.iter().map(|m| m.at(t - self.t0)).collect()
    }
}

/// Runs `schedule` from `start`; `through` bounds the modes whose regions of attraction are
/// listed for each step. Every mode of the schedule must be in `coefficients`.
pub fn simulate(start: &[Coord], schedule: &[Step], coefficients: &Coefficients, through: u32) -> Vec<Segment> {
    let mut state = start.to_vec();
    let mut t = 0.0;
    let mut out = Vec::with_capacity(schedule.len());
    for step in schedule {
        let a = coefficients.of_mode(step.mode);
        let motions: Vec<Motion> = state
            .iter()
            .zip(a)
            .map(|(&c, &ai)| Motion::new(c, step.mode, ai))
            .collect();
        let (duration, end) = match step.hold {
            Hold::For(d) => (d, motions.iter().map(|m| m.coord_at(d)).collect::<Vec<_>>()),
            Hold::UntilSettled => (
                motions.iter().map(|m| m.settle_time(SETTLE_TOL)).fold(0.0, f64::max),
                motions.iter().map(|m| m.coord_at(f64::INFINITY)).collect(),
            ),
        };
        let mut listed = Vec::new();
        for k in 1..=through {
            let (list, _) = passages(&state, step.mode, a, k);
            // A step of zero length still lists the region it starts in.
            listed.extend(list.into_iter().filter(|p| p.enter < duration.max(f64::MIN_POSITIVE)));
        }
        out.push(Segment {
            mode: step.mode,
            t0: t,
            t1: t + duration,
            motions,
            end: end.clone(),
            passages: listed,
        });
        t += duration;
        state = end;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_product_form_agrees_with_the_logarithmic_one() {
        // Over the cell and over growths from vanishing to overflowing: a few ulps of the
        // cell (or both at the same border).
        let mut worst = 0.0f64;
        for k in 1..2000 {
            let y = k as f64 / 2000.0 + 1e-7 * (k % 7) as f64;
            for s in [-800.0, -40.0, -3.0, -0.1, -1e-9, 0.0, 1e-9, 0.2, 2.5, 35.0, 800.0] {
                let (a, b) = (cell_flow(y, s), cell_flow_by(y, f64::exp(s)));
                worst = worst.max((a - b).abs());
            }
        }
        assert!(worst < 1e-14, "{worst:e}");
        // The control: a growth off by one part in 1e6 is seen.
        assert!((cell_flow(0.3, 0.5) - cell_flow_by(0.3, f64::exp(0.5) * (1.0 + 1e-6))).abs() > 1e-9);
        for g in [0.0, f64::INFINITY] {
            for y in [0.0, 0.5, 1.0] {
                assert_eq!(cell_flow_by(y, g), y);
            }
        }
        assert_eq!(cell_flow_by(0.2, f64::INFINITY), 0.5);
        assert_eq!(cell_flow_by(0.2, 0.0), 0.0);
    }

    #[test]
    fn the_batch_flow_agrees_with_the_scalar_one() {
        // Every coordinate of a state through `positions_by` against `position_by` one at a
        // time: the cells of several modes, growths from vanishing to overflowing, the borders,
        // the middles and the quarter points (where the tangent switches ends), and a state
        // whose length is not a multiple of four.
        let h = 800.0;
        let mut worst = 0.0f64;
        let mut compared = 0usize;
        for u in [1u32, 2, 7, 157, 600] {
            let cell = h / u as f64;
            let mut x: Vec<f64> = (0..4001)
                .map(|k| (k as f64 / 4000.0) * h * (1.0 - 1e-12) + 1e-9 * (k % 5) as f64)
                .collect();
            x.extend([0.0, h, 0.25 * cell, 0.5 * cell, 0.75 * cell, cell, 1.5 * cell]);
            for s in [-800.0, -35.0, -1.0, -1e-9, 0.0, 1e-9, 0.3, 4.0, 40.0, 800.0] {
                let growths: Vec<f64> = (0..x.len())
                    .map(|i| f64::exp(s * (1.0 + 0.01 * (i % 3) as f64)))
                    .collect();
                let mut batch = x.clone();
                positions_by(&mut batch, u, &growths, h);
                for ((&x0, &g), &b) in x.iter().zip(&growths).zip(&batch) {
                    let scalar = position_by(x0 / h, u, g) * h;
                    // In ulps of the coordinate (or of its cell, near 0): one ulp of the cell
                    // coordinate may round `j + y` to a neighbour.
                    worst = worst.max((b - scalar).abs() / (f64::EPSILON * scalar.abs().max(cell)));
                    compared += 1;
                }
            }
        }
        assert!(compared > 200_000);
        assert!(worst <= 4.0, "worst {worst} ulps");
        // Fixed points stay put exactly, and the limits of the growth are the borders'.
        let mut fixed = vec![0.0, 400.0, 200.0, 800.0, 600.0];
        positions_by(&mut fixed, 2, &[5.0; 5], h);
        assert_eq!(fixed, vec![0.0, 400.0, 200.0, 800.0, 600.0]);
        let mut ends = vec![10.0, 10.0, 790.0];
        positions_by(&mut ends, 1, &[f64::INFINITY, 0.0, 0.0], h);
        assert_eq!(ends, vec![400.0, 0.0, 800.0]);
        // The control: one part in 1e9 of growth is seen.
        let (mut a, mut b) = (vec![123.0], vec![123.0]);
        positions_by(&mut a, 3, &[2.0], h);
        positions_by(&mut b, 3, &[2.0 * (1.0 + 1e-9)], h);
        assert!((a[0] - b[0]).abs() > 1e-10, "{:e}", a[0] - b[0]);
    }

    #[test]
    fn the_vectorised_tangent_and_arctangent_match_libm_on_their_ranges() {
        // `wide`'s sine / cosine over ]0, pi/4] and arctangent over [0, 1], the ranges the
        // batch flow evaluates, against std's (libm's) in ulps of the result.
        use wide::f64x4;
        let ulps = |a: f64, b: f64| (a - b).abs() / (f64::EPSILON * b.abs().max(f64::MIN_POSITIVE));
        let worst = |f: &dyn Fn(f64x4) -> f64x4, g: &dyn Fn(f64) -> f64, from: f64, to: f64| {
            let mut worst = 0.0f64;
            for k in 0..50_000 {
                let xs: [f64; 4] = std::array::from_fn(|l| from + (to - from) * ((4 * k + l) as f64 + 0.5) / 200_000.0);
                for (x, y) in xs.iter().zip(f(f64x4::from(xs)).to_array()) {
                    worst = worst.max(ulps(y, g(*x)));
                }
            }
            worst
        };
        let tan = |x: f64x4| {
            let (s, c) = x.sin_cos();
            s / c
        };
        let (t, a) = (
            worst(&tan, &f64::tan, 1e-300, std::f64::consts::FRAC_PI_4),
            worst(&|x: f64x4| x.atan(), &f64::atan, 0.0, 1.0),
        );
        assert!(t <= 4.0 && a <= 4.0, "tan {t} ulps, atan {a} ulps");
        // The control: the same check on single precision's tangent fails.
        let single = |x: f64x4| f64x4::from(x.to_array().map(|v| (v as f32).tan() as f64));
        assert!(worst(&single, &f64::tan, 0.1, 0.7) > 1e6);
    }

    #[test]
    fn flow_fixes_equilibria_and_borders() {
        for s in [-5.0, 0.0, 3.0] {
            assert_eq!(cell_flow(0.5, s), 0.5);
            assert_eq!(cell_flow(0.0, s), 0.0);
            assert_eq!(cell_flow(1.0, s), 1.0);
        }
        assert_eq!(cell_flow(0.2, 0.0), 0.2);
        assert!(cell_flow(0.2, 1.0) > 0.2 && cell_flow(0.2, 1.0) < 0.5);
        assert!(cell_flow(0.8, 1.0) < 0.8 && cell_flow(0.8, 1.0) > 0.5);
        assert!((cell_flow(0.2, 60.0) - 0.5).abs() < 1e-20);
    }

    #[test]
    fn crossing_times_land_on_the_border() {
        let m = Motion::new(Coord::exact(frac(1, 6)), 1, 0.01);
        let t = m.time_to(frac(1, 3));
        assert!((m.at(t) - 1.0 / 3.0).abs() < 1e-14);
        let (cell, list) = m.crossings(3).unwrap();
        assert_eq!(cell, 0);
        assert_eq!(list.len(), 1);
        assert_eq!(list[0].1, 1);
        // From 5/6 down under mode 1: crosses 2/3 only (1/2 is the limit, never reached).
        let m = Motion::new(Coord::exact(frac(5, 6)), 1, 0.01);
        let (cell, list) = m.crossings(6).unwrap();
        assert_eq!(cell, 4);
        assert_eq!(list.iter().map(|x| x.1).collect::<Vec<_>>(), vec![3]);
        // A start on a border of k moves off it into the cell toward its target.
        let m = Motion::new(Coord::exact(frac(1, 3)), 1, 0.01);
        assert_eq!(m.crossings(3).unwrap(), (1, vec![]));
        let m = Motion::new(Coord::exact(frac(1, 3)), 2, 0.01);
        assert_eq!(m.crossings(3).unwrap().0, 0);
        // An equilibrium of u on a border of k never enters a cube of k.
        assert_eq!(Motion::new(Coord::exact(frac(1, 2)), 2, 0.01).crossings(2), None);
    }

    #[test]
    fn paper_trajectory_passes_through_r3_1_2() {
        // fig:u1,N3: u = 1 from E_3(1,1) with A_2 = 4 A_1 passes through R_3(1,2).
        let start = [Coord::exact(frac(1, 6)), Coord::exact(frac(1, 6))];
        let (list, ties) = passages(&start, 1, &[0.01, 0.04], 3);
        assert_eq!(ties, 0);
        let labels: Vec<String> = list.iter().map(|p| p.region.label()).collect();
        assert_eq!(labels, ["R3(1,1)", "R3(1,2)", "R3(2,2)"]);
        // Equal coefficients: both cross 1/3 at the same instant, R_3(1,2) is skipped.
        let (list, _) = passages(&start, 1, &[0.01, 0.01], 3);
        let labels: Vec<String> = list.iter().map(|p| p.region.label()).collect();
        assert_eq!(labels, ["R3(1,1)", "R3(2,2)"]);
    }
}
