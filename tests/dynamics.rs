//! The closed-form dynamics against a numerical integration of eq. (11) (to 1e-11), Lemma 1 (every mode
//! is a rescaled mode 1) and Lemma 2 (reflection symmetry about x_i = 1/2).

use gridmap::physics::dynamics::{Coefficients, Coord, Hold, Motion, Step, passages, position, simulate};
use gridmap::physics::equilibria::frac;
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use std::f64::consts::PI;

/// Dormand-Prince 5(4) with adaptive steps, written here for the tests only:
/// integrates the autonomous `dx/dt = f(x)` from `x0` over `[0, t]`.
fn rk45(f: impl Fn(f64) -> f64, x0: f64, t: f64, rtol: f64) -> f64 {
    const A: [[f64; 6]; 7] = [
        [0.0; 6],
        [1.0 / 5.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0, 0.0],
        [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0, 0.0],
        [
            19372.0 / 6561.0,
            -25360.0 / 2187.0,
            64448.0 / 6561.0,
            -212.0 / 729.0,
            0.0,
            0.0,
        ],
        [
            9017.0 / 3168.0,
            -355.0 / 33.0,
            46732.0 / 5247.0,
            49.0 / 176.0,
            -5103.0 / 18656.0,
            0.0,
        ],
        [
            35.0 / 384.0,
            0.0,
            500.0 / 1113.0,
            125.0 / 192.0,
            -2187.0 / 6784.0,
            11.0 / 84.0,
        ],
    ];
    const B4: [f64; 7] = [
        5179.0 / 57600.0,
        0.0,
        7571.0 / 16695.0,
        393.0 / 640.0,
        -92097.0 / 339200.0,
        187.0 / 2100.0,
        1.0 / 40.0,
    ];
    let (mut x, mut s, mut h) = (x0, 0.0, t / 1000.0);
    while s < t {
        h = h.min(t - s);
        let mut k = [0.0; 7];
        for i in 0..7 {
            let xi = x + h * (0..i).map(|j| A[i][j] * k[j]).sum::<f64>();
            k[i] = f(xi);
        }
        // First same as last: the fifth-order weights are the last stage's row.
        let x5 = x + h * (0..6).map(|i| A[6][i] * k[i]).sum::<f64>();
        let x4 = x + h * (0..7).map(|i| B4[i] * k[i]).sum::<f64>();
        let err = (x5 - x4).abs();
        let tol = rtol * x5.abs().max(1e-3);
        if err <= tol {
            s += h;
            x = x5;
        }
        let factor = if err == 0.0 { 5.0 } else { 0.9 * (tol / err).powf(0.2) };
        h *= factor.clamp(0.2, 5.0);
    }
    x
}

fn ode(u: u32, a: f64) -> impl Fn(f64) -> f64 {
    move |x| a * u as f64 * (2.0 * PI * u as f64 * x).sin()
}

/// The largest relative difference between `closed` and the integration over random starts,
/// modes, coefficients and times (up to about six time constants).
fn worst_relative_error(closed: impl Fn(f64, u32, f64, f64) -> f64, seed: u64) -> f64 {
    let mut rng = StdRng::seed_from_u64(seed);
    let mut worst: f64 = 0.0;
    for _ in 0..200 {
        let u = rng.random_range(1..=8u32);
        let a = 10f64.powf(rng.random_range(-3.0..-1.0));
        let x0: f64 = rng.random_range(0.001..0.999);
        let tau = 1.0 / (2.0 * PI * a * (u * u) as f64);
        let t = tau * rng.random_range(0.0..6.0);
        let want = rk45(ode(u, a), x0, t, 1e-13);
        let got = closed(x0, u, a, t);
        worst = worst.max((got - want).abs() / want.abs());
    }
    worst
}

/// The closed form and the integration agree to this (relative). docs/steering.md quotes the
/// measured worst case, 1.4e-12.
const AGREE: f64 = 1e-11;

#[test]
fn closed_form_matches_numerical_integration() {
    let worst = worst_relative_error(position, 1);
    assert!(worst < AGREE, "closed form vs RK45: {worst:e}");
    // docs/steering.md's figure (one seed, 200 cases): the worst difference is 1.4e-12.
    assert_eq!(format!("{worst:.1e}"), "1.4e-12", "README quotes 1.4e-12");
}

#[test]
fn a_perturbed_closed_form_fails_the_comparison() {
    // Negative control: a 1e-6 error in the rate must be caught.
    let worst = worst_relative_error(|x, u, a, t| position(x, u, a * (1.0 + 1e-6), t), 1);
    assert!(worst > AGREE, "the comparison cannot see a wrong rate: {worst:e}");
    // ... and so must a cell offset error of one part in 1e8.
    let worst = worst_relative_error(|x, u, a, t| position(x + 1e-8, u, a, t), 1);
    assert!(worst > AGREE, "the comparison cannot see a shifted start: {worst:e}");
    // ... and a rate off by 1e-9, at the tightened tolerance.
    let worst = worst_relative_error(|x, u, a, t| position(x, u, a * (1.0 + 1e-9), t), 1);
    assert!(worst > AGREE, "the comparison cannot see a rate off by 1e-9: {worst:e}");
}

#[test]
fn motion_matches_position_and_integration_on_exact_starts() {
    // The exact-start path (Motion) agrees with the float one and with the integration.
    let a = 0.01;
    for (num, den) in [(1, 6), (5, 12), (2, 7), (9, 10)] {
        for u in 1..=6 {
            let m = Motion::new(Coord::exact(frac(num, den)), u, a);
            let x0 = num as f64 / den as f64;
            if (2 * u as i64 * num) % den == 0 {
                // An equilibrium of u (1/6 under u = 3 or 6): the exact start stays for ever,
                // where a rounded one drifts off an unstable border.
                assert_eq!(m.at(1e4), x0, "{num}/{den} u={u}");
                continue;
            }
            for t in [0.0, 1.0, 10.0, 100.0] {
                let want = rk45(ode(u, a), x0, t, 1e-13);
                assert!((m.at(t) - want).abs() <= 1e-9 * want, "{num}/{den} u={u} t={t}");
                assert!((m.at(t) - position(x0, u, a, t)).abs() <= 1e-12);
            }
        }
    }
}

#[test]
fn lemma_1_every_mode_is_a_rescaled_mode_one() {
    // X^u(t, x0) = (p + X^1(q t, r)) / u, p = floor(u x0), r = u x0 - p, q = u^2 A_u / A_1.
    let mut rng = StdRng::seed_from_u64(2);
    for _ in 0..2000 {
        let u = rng.random_range(1..=12u32);
        let (a1, au) = (rng.random_range(0.001..0.1), rng.random_range(0.001..0.1));
        let x0: f64 = rng.random_range(0.0..1.0);
        let t = rng.random_range(0.0..200.0);
        let p = (u as f64 * x0).floor();
        let r = u as f64 * x0 - p;
        let q = (u * u) as f64 * au / a1;
        let want = (p + position(r, 1, a1, q * t)) / u as f64;
        assert!((position(x0, u, au, t) - want).abs() < 1e-12, "u={u} x0={x0} t={t}");
    }
}

#[test]
fn lemma_2_reflection_symmetry_about_one_half() {
    // Property: the trajectory from 1 - x0 is the mirror of the one from x0, under every mode
    // (the lemma states it for u = 1; x -> 1 - x maps the cells of every mode onto each other).
    let mut rng = StdRng::seed_from_u64(3);
    for _ in 0..5000 {
        let u = rng.random_range(1..=10u32);
        let a = rng.random_range(0.001..0.1);
        let x0: f64 = rng.random_range(0.0..1.0);
        let t = rng.random_range(0.0..500.0);
        let (x, y) = (position(x0, u, a, t), position(1.0 - x0, u, a, t));
        assert!((x + y - 1.0).abs() < 1e-12, "u={u} x0={x0} t={t}: {x} + {y}");
    }
    // On exact starts the symmetry is bit for bit, so mirrored states pass through mirrored
    // regions of attraction at the same times.
    for (num, den) in [(1, 6), (5, 12), (1, 10)] {
        for u in 1..=4 {
            for k in 1..=9 {
                let a = [0.01, 0.04];
                let s = [Coord::exact(frac(num, den)), Coord::exact(frac(1, 3))];
                let m = [Coord::exact(frac(den - num, den)), Coord::exact(frac(1, 3))];
                let (p, _) = passages(&s, u, &a, k);
                let (q, _) = passages(&m, u, &a, k);
                assert_eq!(p.len(), q.len());
                for (p, q) in p.iter().zip(&q) {
                    assert_eq!((p.enter, p.exit), (q.enter, q.exit));
                    assert_eq!(p.region.cells[0], k + 1 - q.region.cells[0]);
                    assert_eq!(p.region.cells[1], q.region.cells[1]);
                }
            }
        }
    }
}

#[test]
fn schedules_switch_and_settle() {
    // fig:steady_switch: u = 2 takes E_3(1,3) to E_2(1,2), u = 3 brings it back, exactly.
    let a = Coefficients::uniform(&[0.004, 0.016], 3);
    let start = [Coord::exact(frac(1, 6)), Coord::exact(frac(5, 6))];
    let steps = [
        Step {
            mode: 2,
            hold: Hold::UntilSettled,
        },
        Step {
            mode: 3,
            hold: Hold::UntilSettled,
        },
    ];
    let run = simulate(&start, &steps, &a, 3);
    assert_eq!(run[0].end, vec![Coord::exact(frac(1, 4)), Coord::exact(frac(3, 4))]);
    assert_eq!(run[1].end, start.to_vec());
    assert!(run[0].t1 > 0.0 && run[1].t1 > run[0].t1);
    // fig:u1,N3: u = 1 from E_3(1,1), switched to 3 inside R_3(1,2), ends at E_3(1,2).
    let start = [Coord::exact(frac(1, 6)), Coord::exact(frac(1, 6))];
    let (list, _) = passages(&start, 1, a.of_mode(1), 3);
    let window = list.iter().find(|p| p.region.cells == [1, 2]).expect("passes R_3(1,2)");
    let t = 0.5 * (window.enter + window.exit);
    let run = simulate(
        &start,
        &[
            Step {
                mode: 1,
                hold: Hold::For(t),
            },
            Step {
                mode: 3,
                hold: Hold::UntilSettled,
            },
        ],
        &a,
        3,
    );
    assert_eq!(run[1].end, vec![Coord::exact(frac(1, 6)), Coord::exact(frac(1, 2))]);
    // Switched too late (after the exit), it ends at E_1(1,1) instead.
    let late = simulate(
        &start,
        &[
            Step {
                mode: 1,
                hold: Hold::For(window.exit * 1.01),
            },
            Step {
                mode: 3,
                hold: Hold::UntilSettled,
            },
        ],
        &a,
        3,
    );
    assert_eq!(late[1].end, vec![Coord::exact(frac(1, 2)), Coord::exact(frac(1, 2))]);
}
