//! Motion on a tabulated field: each coordinate is a 1-D autonomous ODE `dX/dt = s v(X)`, with
//! `v` the linear interpolant of the samples and `s` the particle's scale
//! (`field::particle_scale`). On a segment where `v(X) = v_0 + m (X - X_0)`, the solution and
//! the travel time have closed forms:
//!
//! ```text
//! X(t) = X_0 + v_0 (exp(s m t) - 1) / m,     T(X_0 -> X_1) = ln(v(X_1) / v(X_0)) / (s m),
//! ```
//!
//! (`X_0 + s v_0 t` and `(X_1 - X_0) / (s v_0)` where `m = 0`), so positions and time windows
//! are exact for the interpolant: no time stepping. Equilibria are the interpolant's zeros,
//! found exactly on each segment whose ends change sign.

use super::Profile;
use serde::Serialize;

/// One zero of a profile.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Zero {
    /// Where it lies, um.
    pub x_um: f64,
    /// `v` decreases through it: stable for a positive particle scale.
    pub stable: bool,
    /// dv/dX there, 1/s (the segment's slope; the mean of both sides at a sample).
    pub slope_per_s: f64,
    /// With a std column: the band around the profile contains 0 at a neighbouring sample, so
    /// the sign change (and the equilibrium) is not established at one standard deviation.
    pub uncertain: bool,
    /// For a stable zero: its region of attraction, between the neighbouring unstable zeros
    /// (or the ends of the measured range), um.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub attracts_um: Option<(f64, f64)>,
}

impl Profile {
    /// Every zero of the interpolant, in increasing X. A run of zero samples counts once, at
    /// its middle; a zero sample between samples of the same sign is a touch, not a crossing,
    /// and is left out.
    pub fn zeros(&self) -> Vec<Zero> {
        // On the shape (velocity / peak, the zero rule applied): the signs are the velocity's,
        // and no difference of two samples can overflow.
        let (x, v) = (&self.x_um, &self.shape);
        let n = x.len();
        let mut out = Vec::new();
        let mut i = 0;
        while i + 1 < n {
            if v[i] != 0.0 && v[i + 1] != 0.0 {
                if (v[i] > 0.0) != (v[i + 1] > 0.0) {
                    let at = x[i] + (x[i + 1] - x[i]) * (v[i] / (v[i] - v[i + 1]));
                    out.push(self.zero_at(at, self.slope(i), i, i + 1));
                }
                i += 1;
                continue;
            }
            if v[i] == 0.0 && i == 0 || v[i + 1] == 0.0 {
                // A run of zero samples [a, b], between its nonzero neighbours.
                let a = if v[i] == 0.0 { i } else { i + 1 };
                let mut b = a;
                while b + 1 < n && v[b + 1] == 0.0 {
                    b += 1;
                }
                let before = a.checked_sub(1).map(|j| v[j]);
                let after = (b + 1 < n).then(|| v[b + 1]);
                let crosses = match (before, after) {
                    (Some(p), Some(q)) => (p > 0.0) != (q > 0.0),
                    _ => true,
                };
                if crosses {
                    let lo = a.saturating_sub(1);
                    let hi = (b + 1).min(n - 1);
                    let m = self.peak * ((v[hi] - v[lo]) / (x[hi] - x[lo]));
                    out.push(self.zero_at(0.5 * (x[a] + x[b]), m, lo, hi));
                }
                i = b + 1;
                continue;
            }
            i += 1;
        }
        self.attach_regions(&mut out);
        out
    }

    fn zero_at(&self, x_um: f64, slope: f64, lo: usize, hi: usize) -> Zero {
        let uncertain = self
            .std_um_s
            .as_ref()
            .is_some_and(|s| [lo, hi].iter().any(|&j| self.velocity_um_s[j].abs() <= s[j]));
        Zero {
            x_um,
            stable: slope < 0.0,
            slope_per_s: slope,
            uncertain,
            attracts_um: None,
        }
    }

    fn attach_regions(&self, zeros: &mut [Zero]) {
        let (lo, hi) = self.range();
        let xs: Vec<(f64, bool)> = zeros.iter().map(|z| (z.x_um, z.stable)).collect();
        for (k, z) in zeros.iter_mut().enumerate() {
            if !z.stable {
                continue;
            }
            let left = xs[..k].iter().rev().find(|(_, s)| !s).map_or(lo, |&(x, _)| x);
            let right = xs[k + 1..].iter().find(|(_, s)| !s).map_or(hi, |&(x, _)| x);
            z.attracts_um = Some((left, right));
        }
    }

    /// The segment `[x_i, x_{i+1}]` a particle at `x` moving in direction `dir` (+1 / -1)
    /// travels on next.
    fn segment_ahead(&self, x: f64, dir: f64) -> Option<usize> {
        let (i, snapped) = self.locate(x)?;
        let last = self.x_um.len() - 1;
        match snapped {
            Some(j) if dir > 0.0 => (j < last).then_some(j),
            Some(j) => (j > 0).then(|| j - 1),
            None => Some(i),
        }
    }

    /// The position at time `t >= 0` from `x0` under velocity `scale * v(X)`, exact for the
    /// interpolant. A particle that reaches an end of the measured range stops there.
    pub fn flow(&self, x0: f64, scale: f64, t: f64) -> f64 {
        // On the shape (velocity / peak) with the time in units of 1 / peak: the same motion,
        // and no velocity past f64::MAX however large the field (a particle scale of 4 on a
        // peak of 1e308 um/s would overflow).
        let (mut x, mut left) = (x0, t * self.peak);
        loop {
            let Some(w) = self.shape_at(x).map(|v| scale * v) else {
                return x;
            };
            if w == 0.0 || left <= 0.0 {
                return x;
            }
            let dir = w.signum();
            let Some(i) = self.segment_ahead(x, dir) else {
                return x;
            };
            let (a, b) = (self.x_um[i], self.x_um[i + 1]);
            let m = scale * self.shape_slope(i);
            let end = if dir > 0.0 { b } else { a };
            let w_end = self.shape_towards(i, end, scale);
            let tau = if w_end * dir > 0.0 {
                segment_time(x, end, w, w_end, m)
            } else {
                f64::INFINITY
            };
            if tau >= left {
                let moved = if m == 0.0 {
                    w * left
                } else {
                    w * (m * left).exp_m1() / m
                };
                return (x + moved).clamp(a, b);
            }
            left -= tau;
            x = end;
        }
    }

    /// The time to go from `x0` to `x1` under `scale * v(X)`, exact for the interpolant;
    /// `None` when the flow does not carry `x0` to `x1` (wrong direction, or an equilibrium
    /// on the way).
    pub fn travel_time(&self, x0: f64, x1: f64, scale: f64) -> Option<f64> {
        if x0 == x1 {
            return Some(0.0);
        }
        // On the shape, in units of 1 / peak (see `flow`), divided by the peak at the end.
        let mut x = x0;
        let mut total = 0.0;
        let dir = (x1 - x0).signum();
        loop {
            let w = scale * self.shape_at(x)?;
            if w * dir <= 0.0 {
                return None;
            }
            let i = self.segment_ahead(x, dir)?;
            let (a, b) = (self.x_um[i], self.x_um[i + 1]);
            let m = scale * self.shape_slope(i);
            let end = if dir > 0.0 { b.min(x1) } else { a.max(x1) };
            let w_end = self.shape_towards(i, end, scale);
            if w_end * dir <= 0.0 {
                return None;
            }
            total += segment_time(x, end, w, w_end, m);
            if end == x1 {
                return Some(total / self.peak);
            }
            x = end;
        }
    }
}

impl Profile {
    /// The reference particle's potential energy at the samples, J, zero at the first sample:
    /// `U(X) = -integral F dX` with the force `F = 6 pi eta a v` (Stokes drag of a particle of
    /// radius `radius_um` in a fluid of viscosity `viscosity_pa_s`), by the trapezoid rule,
    /// which is exact for the linear interpolant. Minima are the stable equilibria.
    pub fn potential_j(&self, viscosity_pa_s: f64, radius_um: f64) -> Vec<f64> {
        let drag = 6.0 * std::f64::consts::PI * viscosity_pa_s * radius_um * 1e-6;
        let mut u = 0.0;
        let mut out = Vec::with_capacity(self.x_um.len());
        out.push(0.0);
        for i in 1..self.x_um.len() {
            let dx_m = (self.x_um[i] - self.x_um[i - 1]) * 1e-6;
            // Half of each, not half the sum: the sum of two samples near f64::MAX overflows.
            let f = (0.5 * self.velocity_um_s[i] + 0.5 * self.velocity_um_s[i - 1]) * 1e-6 * drag;
            u -= f * dx_m;
            out.push(u);
        }
        out
    }

    /// The switching window of this mode from the state `starts` (um), coordinate `i` moving
    /// at `scales[i] * v(X)`, into the box `region` (an open interval per coordinate, such as
    /// the region of attraction of another mode's equilibrium): the times `[enter, exit]`
    /// during which every coordinate lies inside, `exit` infinite where the state stays. It is
    /// what a switching edge of the controllability graph is made of: switching to the other
    /// mode inside the window sends the state to that equilibrium. `None` when the state never
    /// lies in the box.
    pub fn switching_window(&self, starts: &[f64], scales: &[f64], region: &[(f64, f64)]) -> Option<(f64, f64)> {
        let (mut enter, mut exit) = (0.0f64, f64::INFINITY);
        for ((&x, &s), &(a, b)) in starts.iter().zip(scales).zip(region) {
            let w = s * self.velocity_at(x)?;
            // On or outside a border, the coordinate must move toward the box.
            let (near, far) = if x <= a {
                if w <= 0.0 {
                    return None;
                }
                (Some(a), b)
            } else if x >= b {
                if w >= 0.0 {
                    return None;
                }
                (Some(b), a)
            } else if w >= 0.0 {
                (None, b)
            } else {
                (None, a)
            };
            if let Some(edge) = near {
                enter = enter.max(self.travel_time(x, edge, s)?);
            }
            exit = exit.min(self.travel_time(x, far, s).unwrap_or(f64::INFINITY));
        }
        (enter < exit).then_some((enter, exit))
    }
}

/// One step of a schedule on a tabulated field: positions in um, times in s.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FieldStep {
    /// The mode held.
    pub mode: u32,
    /// Its start time.
    pub t0_s: f64,
    /// Its end time.
    pub t1_s: f64,
    /// The positions at its start.
    pub start_um: Vec<f64>,
    /// The positions at its end.
    pub end_um: Vec<f64>,
    /// Per coordinate: the stable equilibrium it is heading to under this mode, if any.
    pub limit_um: Vec<Option<f64>>,
}

impl FieldStep {
    /// The state at absolute time `t` in `[t0, t1]`.
    pub fn state_at(&self, field: &super::Tabulated, scales: &[f64], t: f64) -> Vec<f64> {
        let p = field.profile(self.mode).expect("checked when simulated");
        self.start_um
            .iter()
            .zip(scales)
            .map(|(&x, &s)| p.flow(x, s, t - self.t0_s))
            .collect()
    }
}

impl Profile {
    /// The equilibrium a coordinate at `x` moving at `scale * v` tends to: the nearest zero
    /// ahead (`None` when it stands still or runs to an end of the measured range).
    pub fn limit(&self, x: f64, scale: f64) -> Option<f64> {
        let w = scale * self.velocity_at(x)?;
        if w == 0.0 {
            return Some(x);
        }
        let zeros = self.zeros();
        if w > 0.0 {
            zeros.iter().map(|z| z.x_um).find(|&z| z > x)
        } else {
            zeros.iter().map(|z| z.x_um).rev().find(|&z| z < x)
        }
    }
}

/// Runs a schedule from `start_um` on a tabulated field, coordinate `i` at `scales[i]` times
/// the reference velocity, exactly for the interpolant. `until-settled` holds a mode until
/// every coordinate is within `settle_um` of the equilibrium it tends to, which the state then
/// is; a coordinate that runs to the end of the measured range stops there.
pub fn simulate(
    field: &super::Tabulated,
    scales: &[f64],
    start_um: &[f64],
    schedule: &[crate::physics::dynamics::Step],
    settle_um: f64,
) -> Result<Vec<FieldStep>, super::FieldError> {
    use crate::physics::dynamics::Hold;
    let mut state = start_um.to_vec();
    let mut t = 0.0;
    let mut out = Vec::with_capacity(schedule.len());
    for step in schedule {
        let p = field.profile(step.mode)?;
        for &x in &state {
            field.velocity(step.mode, x)?;
        }
        let limits: Vec<Option<f64>> = state.iter().zip(scales).map(|(&x, &s)| p.limit(x, s)).collect();
        let (duration, end) = match step.hold {
            Hold::For(d) => (d, state.iter().zip(scales).map(|(&x, &s)| p.flow(x, s, d)).collect()),
            Hold::UntilSettled => {
                let mut longest = 0.0f64;
                let mut end = Vec::with_capacity(state.len());
                for ((&x, &s), limit) in state.iter().zip(scales).zip(&limits) {
                    match limit {
                        Some(z) if (z - x).abs() > settle_um => {
                            let near = z - settle_um * (z - x).signum();
                            longest = longest.max(p.travel_time(x, near, s).unwrap_or(0.0));
                            end.push(*z);
                        }
                        Some(z) => end.push(*z),
                        None => {
                            let (lo, hi) = p.range();
                            let wall = if s * p.velocity_at(x).unwrap_or(0.0) > 0.0 {
                                hi
                            } else {
                                lo
                            };
                            longest = longest.max(p.travel_time(x, wall, s).unwrap_or(0.0));
                            end.push(wall);
                        }
                    }
                }
                (longest, end)
            }
        };
        out.push(FieldStep {
            mode: step.mode,
            t0_s: t,
            t1_s: t + duration,
            start_um: state.clone(),
            end_um: end.clone(),
            limit_um: limits,
        });
        t += duration;
        state = end;
    }
    Ok(out)
}

impl Profile {
    /// `scale` times the shape at `end` on segment `i`: the sample's own value where `end` is
    /// a sample, so that an exact zero stays exactly 0 (an equilibrium is never reached in
    /// finite time, whatever the rounding on the way); elsewhere the interpolant.
    fn shape_towards(&self, i: usize, end: f64, scale: f64) -> f64 {
        if end == self.x_um[i] {
            scale * self.shape[i]
        } else if end == self.x_um[i + 1] {
            scale * self.shape[i + 1]
        } else {
            scale * self.shape_on(i, end)
        }
    }
}

/// Time from `x` to `end` on a segment where the velocity is `w + m (X - x)`, `w_end` at `end`,
/// both of the same sign.
fn segment_time(x: f64, end: f64, w: f64, w_end: f64, m: f64) -> f64 {
    if m == 0.0 || (m * (end - x) / w).abs() < 1e-12 {
        // Constant velocity, or so nearly that the logarithm would lose its digits.
        // Half of each, not half the sum, which overflows near f64::MAX.
        (end - x) / (0.5 * w + 0.5 * w_end)
    } else {
        (w_end / w).ln() / m
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn profile(x: &[f64], v: &[f64], std: Option<&[f64]>) -> Profile {
        Profile::new("t".into(), x.to_vec(), v.to_vec(), std.map(|s| s.to_vec()))
    }

    #[test]
    fn zeros_are_located_exactly_with_stability_and_regions() {
        // + to - at 15 (stable), - to + at 32.5 (unstable), + to - at 45 (stable).
        let p = profile(
            &[0.0, 10.0, 20.0, 30.0, 40.0, 50.0],
            &[0.0, 2.0, -2.0, -1.0, 3.0, -3.0],
            None,
        );
        let z = p.zeros();
        let xs: Vec<f64> = z.iter().map(|z| z.x_um).collect();
        // The zero sample at 0 is a wall (an unstable end), then the three crossings.
        assert_eq!(xs, vec![0.0, 15.0, 32.5, 45.0]);
        assert_eq!(
            z.iter().map(|z| z.stable).collect::<Vec<_>>(),
            vec![false, true, false, true]
        );
        assert_eq!(z[1].attracts_um, Some((0.0, 32.5)));
        assert_eq!(z[3].attracts_um, Some((32.5, 50.0)));
        assert!(z.iter().all(|z| !z.uncertain));
    }

    #[test]
    fn potential_falls_toward_stable_equilibria() {
        // v = 1 - X / 10 (um/s): stable at 10; U has its minimum there.
        let x: Vec<f64> = (0..=20).map(f64::from).collect();
        let v: Vec<f64> = x.iter().map(|x| 1.0 - x / 10.0).collect();
        let u = profile(&x, &v, None).potential_j(1e-3, 1.0);
        let min = (0..u.len()).min_by(|&a, &b| u[a].total_cmp(&u[b])).unwrap();
        assert_eq!(min, 10);
        // U(20) = U(0) by symmetry of the linear force about 10.
        assert!((u[20] - u[0]).abs() < 1e-12 * u[10].abs());
    }

    #[test]
    fn zeros_inside_the_std_band_are_flagged() {
        let p = profile(
            &[0.0, 1.0, 2.0, 3.0],
            &[1.0, 0.1, -1.0, -2.0],
            Some(&[0.1, 0.2, 0.1, 0.1]),
        );
        let z = p.zeros();
        assert_eq!(z.len(), 1);
        assert!(z[0].uncertain);
        let sure = profile(
            &[0.0, 1.0, 2.0, 3.0],
            &[1.0, 0.5, -1.0, -2.0],
            Some(&[0.1, 0.2, 0.1, 0.1]),
        );
        assert!(!sure.zeros()[0].uncertain);
    }

    #[test]
    fn flow_and_travel_time_agree_and_stop_at_equilibria() {
        let p = profile(&[0.0, 10.0, 20.0, 30.0], &[1.0, 3.0, -1.0, -2.0], None);
        // Constant-slope stretch 0..10: v = 1 + 0.2 X, so T(0 -> 10) = ln(3) / 0.2.
        let t = p.travel_time(0.0, 10.0, 1.0).unwrap();
        assert!((t - 3f64.ln() / 0.2).abs() < 1e-12);
        assert!((p.flow(0.0, 1.0, t) - 10.0).abs() < 1e-9);
        // Across a sample: the times add.
        let t2 = p.travel_time(0.0, 12.0, 1.0).unwrap();
        assert!((p.flow(0.0, 1.0, t2) - 12.0).abs() < 1e-9);
        // The stable zero at 17.5 is never reached or passed.
        assert_eq!(p.travel_time(0.0, 17.5, 1.0), None);
        assert_eq!(p.travel_time(0.0, 25.0, 1.0), None);
        let far = p.flow(0.0, 1.0, 1e3);
        assert!(far <= 17.5 && 17.5 - far < 1e-6, "{far}");
        let near = p.flow(0.0, 1.0, 10.0);
        assert!(near > 10.0 && near < 17.5, "{near}");
        // A negative scale reverses the flow.
        assert_eq!(p.travel_time(10.0, 0.0, 1.0), None);
        assert!(p.travel_time(10.0, 0.0, -1.0).is_some());
    }
}
