//! Steering: what an experimenter does once the map says a configuration is controllable.
//! A camera tracks the particles, a controller picks the mode (or the mix of modes) to play for
//! a short step, the loop repeats (issue 15; docs/steering.md "Steering").
//!
//! - `Model`: the modes' velocity fields seen by each particle, ideal (`A_i u sin(2 pi u x)`,
//!   DESIGN.md section 1) or tabulated (`field::Tabulated`), with each mode's exact flow.
//! - `lp`: the fastest mix of modes that moves the state exactly toward a target.
//! - `policy`: the controllers (`lp`, `greedy`) and the duty-cycle multiplexer that turns a mix
//!   into one mode at a time, as hardware plays it.
//! - `simulate`: the closed loop against a plant (exact dynamics, Brownian motion, tracking
//!   noise, and a plant field that may differ from the controller's).
//! - `trials`: success rates over random start/target pairs, beside the controllable share R.

pub mod lp;
pub mod policy;
pub mod simulate;
pub mod timing;
pub mod trials;

use crate::field::{Field, FieldError, Tabulated, particle_scale};
use crate::physics::dynamics::{Coefficients, position, positions_by};
use crate::physics::model::{ModeSet, Physics};
use std::f64::consts::PI;
use std::sync::Arc;

/// Boltzmann's constant, J/K.
pub const BOLTZMANN: f64 = 1.380_649e-23;

/// The modes' velocities for a set of particles, and their exact flows.
#[derive(Clone, Debug)]
pub struct Model {
    height_um: f64,
    modes: Vec<u32>,
    kind: Kind,
}

/// The growths `e^s` of the modes' closed-form flows over one duration, kept between the
/// sub-steps of a step (`Model::flow_with`).
#[derive(Clone, Debug, Default)]
pub struct Growths {
    t: f64,
    particles: usize,
    known: Vec<bool>,
    values: Vec<f64>,
}

#[derive(Clone, Debug)]
enum Kind {
    /// `a[j][i]`: `A_{i,u}` (1/s, scaled coordinates) of particle `i` under the `j`-th mode.
    Ideal { a: Vec<Vec<f64>> },
    /// The reference particle's profiles, times `scales[i]` for particle `i`.
    Tabulated { table: Arc<Tabulated>, scales: Vec<f64> },
}

impl Model {
    /// The paper's field: particle `i` under mode `u` moves at `H A_{i,u} u sin(2 pi u X / H)`.
    pub fn ideal(physics: &Physics, modes: &ModeSet) -> Model {
        let c = Coefficients::new(physics, modes);
        Model {
            height_um: physics.height.micrometers(),
            modes: modes.modes().to_vec(),
            kind: Kind::Ideal {
                a: modes.modes().iter().map(|&u| c.of_mode(u).to_vec()).collect(),
            },
        }
    }

    /// The ideal field or a tabulated one (checked to cover the channel for every mode).
    pub fn new(field: &Field, physics: &Physics, modes: &ModeSet) -> Result<Model, FieldError> {
        let Some(t) = field.tabulated() else {
            return Ok(Model::ideal(physics, modes));
        };
        let Field::Tabulated(table) = field else { unreachable!() };
        let h = physics.height.micrometers();
        for &u in modes.modes() {
            field.check_channel(h, u)?;
        }
        Ok(Model {
            height_um: h,
            modes: modes.modes().to_vec(),
            kind: Kind::Tabulated {
                table: table.clone(),
                scales: (0..physics.particles.len())
                    .map(|i| particle_scale(physics, i, t.reference_radius_um))
                    .collect(),
            },
        })
    }

    /// The same model with only its first `n` modes (`n` at least 1, at most all).
    pub fn first(&self, n: usize) -> Model {
        let n = n.clamp(1, self.modes.len());
        Model {
            height_um: self.height_um,
            modes: self.modes[..n].to_vec(),
            kind: match &self.kind {
                Kind::Ideal { a } => Kind::Ideal { a: a[..n].to_vec() },
                other => other.clone(),
            },
        }
    }

    /// The channel height H, um.
    pub fn height_um(&self) -> f64 {
        self.height_um
    }

    /// The modes, in the order of the velocity layout.
    pub fn modes(&self) -> &[u32] {
        &self.modes
    }

    /// The number of particles p.
    pub fn particles(&self) -> usize {
        match &self.kind {
            Kind::Ideal { a } => a.first().map_or(0, Vec::len),
            Kind::Tabulated { scales, .. } => scales.len(),
        }
    }

    /// Whether the modes are the ideal sinusoids (no field file).
    pub fn is_ideal(&self) -> bool {
        matches!(self.kind, Kind::Ideal { .. })
    }

    /// Velocity (um/s) of particle `i` at `x_um` under the `j`-th mode, with noise-level
    /// values counted as zero (issue 27). The zero floor: for the ideal field the error bound
    /// of the evaluated sine, [`ideal_sine_error_bound`], times the amplitude `H |A_{i,u}| u`;
    /// for a tabulated field `field::ZERO_REL` (1e-12) times the mode's largest |velocity|
    /// (`Tabulated::velocity`). At an exact node the floating-point sine is about 1e-16, not 0,
    /// and the tests normalise vectors: without the floor that rounding noise becomes a unit
    /// vector of arbitrary direction and flips verdicts (`hull` evaluates the same states with
    /// exact sines).
    pub fn velocity(&self, j: usize, i: usize, x_um: f64) -> f64 {
        match &self.kind {
            Kind::Ideal { a } => {
                let u = self.modes[j] as f64;
                let theta = 2.0 * PI * u * x_um / self.height_um;
                let amplitude = self.height_um * a[j][i] * u;
                let s = theta.sin();
                if s.abs() <= ideal_sine_error_bound(theta) {
                    0.0
                } else {
                    amplitude * s
                }
            }
            // `new` checked that every mode covers the channel (or that outside is zero), and
            // positions stay inside it, so the lookup does not fail; a wall is still.
            Kind::Tabulated { table, scales } => scales[i] * table.velocity(self.modes[j], x_um).unwrap_or(0.0),
        }
    }

    /// Every mode's velocity at the state `x_um`: `out[j * p + i]` for particle `i` under the
    /// `j`-th mode (the layout of `kernels::cpu::interior_nd`).
    ///
    /// For the ideal field on consecutive modes (1..N, the usual set) each particle's sines
    /// come from one `sin_cos` and a rotation by its phase per mode, two products a mode
    /// instead of a sine of a phase up to 2 pi N (at p = 60 / N = 600 the 36,000 sines took
    /// 1.8 ms of a 7.7 ms decision). The rotation's error grows by a few eps a mode (below
    /// 1e-12 at N = 600); where its sine is under [`ROTATION_EXACT_BELOW`] the entry is
    /// [`Model::velocity`]'s own (the sine of the phase, with its node rule), so that a node
    /// is a zero as there.
    pub fn velocities(&self, x_um: &[f64], out: &mut [f64]) {
        let p = x_um.len();
        if let Kind::Ideal { a } = &self.kind
            && !self.modes.is_empty()
            && self.modes.windows(2).all(|w| w[1] == w[0] + 1)
        {
            let h = self.height_um;
            let first = self.modes[0] as f64;
            for (i, &x) in x_um.iter().enumerate() {
                let (s1, c1) = (2.0 * PI * x / h).sin_cos();
                let (mut s, mut c) = (2.0 * PI * first * x / h).sin_cos();
                for j in 0..self.modes.len() {
                    out[j * p + i] = if s.abs() < ROTATION_EXACT_BELOW {
                        self.velocity(j, i, x)
                    } else {
                        h * a[j][i] * self.modes[j] as f64 * s
                    };
                    (s, c) = (s * c1 + c * s1, c * c1 - s * s1);
                }
            }
            return;
        }
        for j in 0..self.modes.len() {
            for (i, &x) in x_um.iter().enumerate() {
                out[j * p + i] = self.velocity(j, i, x);
            }
        }
    }

    /// The state after `t` seconds of the `j`-th mode alone, exact (closed form for the ideal
    /// field, exact for the interpolant of a tabulated one).
    pub fn flow(&self, j: usize, x_um: &mut [f64], t: f64) {
        match &self.kind {
            Kind::Ideal { a } => {
                let h = self.height_um;
                for (i, x) in x_um.iter_mut().enumerate() {
                    *x = position(*x / h, self.modes[j], a[j][i], t) * h;
                }
            }
            Kind::Tabulated { table, scales } => {
                // `new` checked that the mode exists.
                let profile = table.profile(self.modes[j]).expect("mode checked by Model::new");
                for (i, x) in x_um.iter_mut().enumerate() {
                    *x = profile.flow(*x, scales[i], t);
                }
            }
        }
    }

    /// [`Model::flow`] for a caller that plays its modes many times for the same `t` (a step's
    /// sub-steps): each ideal mode's growths `e^s` over `t`, one per particle, are computed the
    /// first time it plays that `t` and kept in `growths` (the product form of the closed form,
    /// `physics::dynamics::cell_flow_by`: a tangent and an arctangent per particle, where
    /// `flow` also takes a logarithm and an exponential), and the state moves four particles
    /// at a time (`physics::dynamics::positions_by`, SIMD lanes). Tabulated fields flow as in
    /// `flow`.
    pub fn flow_with(&self, j: usize, x_um: &mut [f64], t: f64, growths: &mut Growths) {
        let Kind::Ideal { a } = &self.kind else {
            return self.flow(j, x_um, t);
        };
        let (p, n) = (x_um.len(), self.modes.len());
        if growths.t != t || growths.known.len() != n || growths.particles != p {
            growths.t = t;
            growths.particles = p;
            growths.known.clear();
            growths.known.resize(n, false);
            growths.values.resize(n * p, 0.0);
        }
        let u = self.modes[j];
        let values = &mut growths.values[j * p..(j + 1) * p];
        if !growths.known[j] {
            let uf = u as f64;
            for (g, &aij) in values.iter_mut().zip(&a[j]) {
                // s as `physics::dynamics::position` forms it.
                *g = (2.0 * PI * aij * uf * uf * t).exp();
            }
            growths.known[j] = true;
        }
        positions_by(x_um, u, values, self.height_um);
    }

    /// The largest rate |d v / d X| (1/s) of the mix `weights` over the channel, an upper
    /// bound on how fast nearby trajectories separate: it sets the integration step of the
    /// continuous mix.
    pub fn stiffness(&self, weights: &[f64]) -> f64 {
        weights
            .iter()
            .enumerate()
            .filter(|(_, w)| **w > 0.0)
            .map(|(j, w)| w * self.mode_rate(j))
            .sum()
    }

    /// The `j`-th mode's largest rate |d v / d X| over the channel and the particles, 1/s: its
    /// relaxation time is the inverse. Ideal: `2 pi max_i |A_i,u| u^2` (the closed form's
    /// exponent per second, `physics::dynamics::position`); tabulated: the largest slope of
    /// the interpolant times the largest particle scale.
    pub fn mode_rate(&self, j: usize) -> f64 {
        match &self.kind {
            Kind::Ideal { a } => {
                let u = self.modes[j] as f64;
                let amax = a[j].iter().fold(0.0f64, |m, v| m.max(v.abs()));
                2.0 * PI * amax * u * u
            }
            Kind::Tabulated { table, scales } => {
                let smax = scales.iter().fold(0.0f64, |m, v| m.max(v.abs()));
                table.profile(self.modes[j]).map_or(0.0, |p| smax * p.max_slope())
            }
        }
    }

    /// The `j`-th mode's spatial scale, um: the distance `H / (2 u)` between its nodes (for a
    /// tabulated field too, where mode `u` is the `u`-th resonance of the channel).
    pub fn mode_scale_um(&self, j: usize) -> f64 {
        self.height_um / (2.0 * self.modes[j] as f64)
    }

    /// A point strictly between `a_um` and `b_um` where every mode of the model is still (a
    /// node of all of them): no mix of modes moves a particle across it. The ideal field's
    /// common nodes are `X = k H / (2 g)`, `g` the greatest common divisor of the modes (for
    /// modes 1..N, the channel's middle `H / 2`). For a tabulated field, the zeros of the first
    /// mode where every other mode's velocity is exactly 0 too.
    pub fn barrier_between(&self, a_um: f64, b_um: f64) -> Option<f64> {
        let (lo, hi) = if a_um < b_um { (a_um, b_um) } else { (b_um, a_um) };
        match &self.kind {
            Kind::Ideal { .. } => {
                let g = self.modes.iter().fold(0u32, |g, &u| num_integer::gcd(g, u)) as f64;
                let step = self.height_um / (2.0 * g);
                let first = (lo / step).floor() + 1.0;
                let x = first * step;
                (x < hi && x < self.height_um).then_some(x)
            }
            Kind::Tabulated { table, .. } => {
                let first = table.profile(self.modes[0]).ok()?;
                first.zeros().into_iter().map(|z| z.x_um).find(|&x| {
                    x > lo
                        && x < hi
                        && self.modes[1..]
                            .iter()
                            .all(|&u| table.velocity(u, x).map_or(true, |v| v == 0.0))
                })
            }
        }
    }
}

impl Model {
    /// Whether particles `i` and `k` move alike under every mode (equal radius and contrast):
    /// then `x_i = x_k` is invariant, and for the ideal field `x_i + x_k = H` too.
    fn alike(&self, i: usize, k: usize) -> bool {
        match &self.kind {
            Kind::Ideal { a } => a.iter().all(|row| row[i] == row[k]),
            Kind::Tabulated { scales, .. } => scales[i] == scales[k],
        }
    }

    /// Why no noise-free trajectory goes from `from_um` to `to_um`, one sentence per reason:
    /// a node of every mode between a particle's start and target (`barrier_between`), or two
    /// particles that move alike and would have to change order (or, in the ideal field, cross
    /// their mirror line `x_i + x_k = H`): both sets are invariant under every mode, so no
    /// schedule crosses them. Empty where none of these applies (which does not prove the
    /// target reachable).
    pub fn obstacles(&self, from_um: &[f64], to_um: &[f64]) -> Vec<String> {
        let mut out = Vec::new();
        for (i, (&a, &b)) in from_um.iter().zip(to_um).enumerate() {
            if let Some(x) = self.barrier_between(a, b) {
                out.push(format!(
                    "particle {} must cross {x} um, a node of every mode played: no mix of modes moves it across",
                    i + 1
                ));
            }
        }
        let h = self.height_um;
        let side = |v: f64| {
            if v > 0.0 {
                1
            } else if v < 0.0 {
                -1
            } else {
                0
            }
        };
        for i in 0..from_um.len() {
            for k in i + 1..from_um.len() {
                if !self.alike(i, k) {
                    continue;
                }
                if side(from_um[i] - from_um[k]) != side(to_um[i] - to_um[k]) {
                    out.push(format!(
                        "particles {} and {} move alike (same radius and contrast), so they keep their order (x{} - x{} keeps its sign)",
                        i + 1,
                        k + 1,
                        i + 1,
                        k + 1
                    ));
                }
                if self.is_ideal() && side(from_um[i] + from_um[k] - h) != side(to_um[i] + to_um[k] - h) {
                    out.push(format!(
                        "particles {} and {} move alike, so they stay on their side of the mirror line x{} + x{} = {h} um",
                        i + 1,
                        k + 1,
                        i + 1,
                        k + 1
                    ));
                }
            }
        }
        out
    }
}

/// Below this |sine| [`Model::velocities`] takes the sine of the phase itself, not the
/// rotation's (near a node the rotation's absolute error, some 1e-13, would be a relative one).
pub const ROTATION_EXACT_BELOW: f64 = 1e-3;

/// A bound on `|fl(sin(fl(2 pi u X / H))) - sin(2 pi u X' / H)|` for the phase `theta`
/// computed as `Model::velocity` does, where `X'` is any real position the float `X` rounds
/// (a node such as `H / 3` is not a float): three roundings of the phase (`2 pi u`, `* X`,
/// `/ H`) and `PI`'s own error are at most `2 eps theta`, the position's rounding
/// `eps theta / 2`, the sine's at most `eps`, with `eps = f64::EPSILON`; stated with margin as
/// `(3 theta + 1) eps`. A sine this small cannot be told from a node: it counts as 0.
pub fn ideal_sine_error_bound(theta: f64) -> f64 {
    (3.0 * theta.abs() + 1.0) * f64::EPSILON
}

/// The diffusion coefficient `k_B T / (6 pi eta a)` of a sphere of radius `radius_um`, um^2/s.
pub fn diffusion_um2_s(temperature_k: f64, viscosity_pa_s: f64, radius_um: f64) -> f64 {
    BOLTZMANN * temperature_k / (6.0 * PI * viscosity_pa_s * radius_um * 1e-6) * 1e12
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rotated_sines_are_the_phases_sines_and_nodes_stay_zero() {
        let physics = Physics::with_defaults(3, 600).unwrap();
        // Particle 1 at H/4 (a node of every even mode), the others off every node.
        let x = [200.0, 123.456789, 777.7];
        let (p, n) = (3usize, 600usize);
        let direct = |model: &Model, out: &mut [f64]| {
            for j in 0..model.modes().len() {
                for i in 0..p {
                    out[j * p + i] = model.velocity(j, i, x[i]);
                }
            }
        };
        let model = Model::ideal(&physics, &ModeSet::first(600).unwrap());
        let (mut fast, mut slow) = (vec![0.0; p * n], vec![0.0; p * n]);
        model.velocities(&x, &mut fast);
        direct(&model, &mut slow);
        let largest = slow.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let mut zeros = 0;
        for (a, b) in fast.iter().zip(&slow) {
            assert!((a - b).abs() <= 1e-11 * largest, "{a} vs {b}");
            if *b == 0.0 {
                assert_eq!(*a, 0.0);
                zeros += 1;
            }
        }
        assert!(zeros >= 300, "{zeros}");
        // Not bit for bit (the rotation is not the sine): the comparison can fail.
        assert!(fast.iter().zip(&slow).any(|(a, b)| a != b));
        // Negative control: a set with a gap takes the direct sines, bit for bit.
        let gapped = Model::ideal(&physics, &ModeSet::from_modes(vec![1, 2, 5]).unwrap());
        let (mut fast, mut slow) = (vec![0.0; p * 3], vec![0.0; p * 3]);
        gapped.velocities(&x, &mut fast);
        for j in 0..3 {
            for i in 0..p {
                slow[j * p + i] = gapped.velocity(j, i, x[i]);
            }
        }
        assert_eq!(fast, slow);
    }

    #[test]
    fn brownian_step_of_a_micron_particle_in_water_is_a_third_of_a_micron() {
        // The figure: about 0.3 um per 0.2 s step for a 1 um particle in water.
        let d = diffusion_um2_s(298.0, 0.89e-3, 1.0);
        let rms = (2.0 * d * 0.2).sqrt();
        assert!((0.25..0.35).contains(&rms), "{rms}");
    }

    #[test]
    fn the_ideal_barrier_is_the_middle_for_modes_from_one_and_finer_for_even_sets() {
        let physics = Physics::with_defaults(2, 5).unwrap();
        let m = Model::ideal(&physics, &ModeSet::first(5).unwrap());
        assert_eq!(m.barrier_between(100.0, 500.0), Some(400.0));
        assert_eq!(m.barrier_between(100.0, 300.0), None);
        assert_eq!(m.barrier_between(500.0, 700.0), None);
        let even = Model::ideal(
            &Physics::with_defaults(2, 2).unwrap(),
            &ModeSet::parse_list("2,4").unwrap(),
        );
        assert_eq!(even.barrier_between(100.0, 300.0), Some(200.0));
    }

    #[test]
    fn the_ideal_flow_moves_along_the_velocity() {
        let physics = Physics::with_defaults(2, 3).unwrap();
        let m = Model::ideal(&physics, &ModeSet::first(3).unwrap());
        let x0 = [100.0, 300.0];
        let mut v = [0.0; 6];
        m.velocities(&x0, &mut v);
        let dt = 1e-4;
        for j in 0..3 {
            let mut x = x0;
            m.flow(j, &mut x, dt);
            for i in 0..2 {
                let numeric = (x[i] - x0[i]) / dt;
                assert!((numeric - v[j * 2 + i]).abs() <= 1e-3 * v[j * 2 + i].abs() + 1e-9);
            }
        }
    }
}
