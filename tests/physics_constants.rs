//! Every time in seconds and every speed in um/s rests on eq. (5),
//! `A_i = c_i / H = pi a_i^2 Phi_i E_ac / (2 H^2 eta)`. These tests compute it here, from the
//! SI values written out (not from the program's defaults), and hold the program to it:
//! the `coefficient_per_s` of the JSON, the closed-form entry and exit times of a region of
//! attraction, the settling times of fig:steady_switch, and the control authority
//! (docs/steering.md's 13.0 / 4.8 / 1.3 / 5.2 um/s), the last against a direct minimum over
//! directions that shares nothing with the program's convex hull.

mod common;
use common::{grid, gridmap_bin, gridmap_json};
use gridmap::analysis::authority::authority_map;
use gridmap::physics::dynamics::{Coefficients, Coord, Hold, Step, passages, simulate};
use gridmap::physics::equilibria::frac;
use gridmap::physics::model::{ModeSet, Particle, Physics};
use gridmap::physics::units::Length;
use std::f64::consts::PI;

// The defaults of DESIGN.md section 1, in SI units, written out here on purpose.
const H_M: f64 = 800e-6;
const ETA_PA_S: f64 = 0.89e-3;
const PHI: f64 = 0.17;
const E_J_PER_M3: f64 = 10.0;
const RADII_M: [f64; 2] = [1e-6, 2e-6];

/// Eq. (4) over H: `A = pi a^2 Phi E / (2 H^2 eta)`, 1/s.
fn coefficient(a_m: f64, phi: f64, e: f64, h_m: f64, eta: f64) -> f64 {
    PI * a_m * a_m * phi * e / (2.0 * h_m * h_m * eta)
}

fn default_a() -> [f64; 2] {
    RADII_M.map(|a| coefficient(a, PHI, E_J_PER_M3, H_M, ETA_PA_S))
}

fn default_physics(modes: usize) -> Physics {
    Physics {
        height: Length::from_um(800),
        viscosity: ETA_PA_S,
        particles: [1, 2]
            .map(|r| Particle {
                radius: Length::from_um(r),
                contrast: PHI,
            })
            .to_vec(),
        energy: vec![E_J_PER_M3; modes],
    }
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

#[test]
fn eq5_coefficients_at_the_defaults_from_first_principles() {
    let a = default_a();
    // The values a reader can check by hand: 4.69e-3 /s for 1 um, four times that for 2 um.
    assert!(rel(a[0], 4.688e-3) < 1e-3, "{}", a[0]);
    assert!(rel(a[1], 1.875e-2) < 1e-3, "{}", a[1]);
    // The binary's JSON, every mode (every mode has the same E_ac by default).
    let v = gridmap_json(&["--modes", "5"]);
    for (i, want) in a.iter().enumerate() {
        let per_mode = v["particles"][i]["coefficient_per_s"].as_array().unwrap();
        assert_eq!(per_mode.len(), 5);
        for got in per_mode {
            assert!(
                rel(got.as_f64().unwrap(), *want) < 1e-12,
                "particle {i}: {got} vs {want}"
            );
        }
    }
    // The library, through the dynamics' coefficient table.
    let c = Coefficients::new(&default_physics(3), &ModeSet::first(3).unwrap());
    for u in 1..=3 {
        for (i, &want) in a.iter().enumerate().take(2) {
            assert!(rel(c.of_mode(u)[i], want) < 1e-12);
        }
    }
    // A factor-of-H slip (A = c instead of c / H) would scale as 1/H, not 1/H^2: halving the
    // height must give exactly four times the coefficient.
    let half = gridmap_json(&["--modes", "5", "--height", "400um"]);
    let ratio = half["particles"][0]["coefficient_per_s"][0].as_f64().unwrap() / a[0];
    assert!((ratio - 4.0).abs() < 1e-12, "A(400 um) / A(800 um) = {ratio}");
}

#[test]
fn eq5_coefficients_follow_every_physical_flag() {
    // Radii 3 and 1.5 um, Phi 0.3, E 25 J/m^3, eta 1.2 mPa s, H 500 um.
    let v = gridmap_json(&[
        "--modes",
        "3",
        "--spacing",
        "10um",
        "--height",
        "500um",
        "--radii",
        "3um,1.5um",
        "--contrast",
        "0.3",
        "--energy",
        "25",
        "--viscosity",
        "1.2mPa.s",
    ]);
    for (i, a_m) in [3e-6, 1.5e-6].into_iter().enumerate() {
        let want = coefficient(a_m, 0.3, 25.0, 500e-6, 1.2e-3);
        let got = v["particles"][i]["coefficient_per_s"][0].as_f64().unwrap();
        assert!(rel(got, want) < 1e-12, "particle {i}: {got} vs {want}");
    }
}

#[test]
fn region_of_attraction_entry_and_exit_are_closed_form() {
    // u = 1 from E3(1,1) = (1/6, 1/6). In mode 1's cell ]0, 1[ the closed form (Lemma 1) is
    // tan(pi x(t)) = tan(pi x0) exp(2 pi A t). R3(1,2) = ]0, 1/3[ x ]1/3, 2/3[: the state
    // enters when particle 2 reaches 1/3 and leaves when particle 1 does (particle 2 only
    // nears 1/2, never 2/3). From 1/6 to 1/3, tan goes from 1/sqrt 3 to sqrt 3, a factor 3:
    // enter = ln 3 / (2 pi A_2), exit = ln 3 / (2 pi A_1).
    let a = default_a();
    let enter = 3f64.ln() / (2.0 * PI * a[1]);
    let exit = 3f64.ln() / (2.0 * PI * a[0]);
    // docs/steering.md "Global controllability": "inside R3(1,2) from 9.3 s to 37.3 s".
    assert_eq!(
        (format!("{enter:.1}"), format!("{exit:.1}")),
        ("9.3".into(), "37.3".into())
    );
    let c = Coefficients::new(&default_physics(3), &ModeSet::first(3).unwrap());
    let start = [Coord::exact(frac(1, 6)), Coord::exact(frac(1, 6))];
    let (list, _) = passages(&start, 1, c.of_mode(1), 3);
    let w = list.iter().find(|p| p.region.cells == [1, 2]).expect("passes R3(1,2)");
    assert!(rel(w.enter, enter) < 1e-12 && rel(w.exit, exit) < 1e-12, "{w:?}");
    // The binary's listing says the same.
    let out = gridmap_bin()
        .args([
            "trajectory",
            "--from",
            "1/6,1/6",
            "--schedule",
            "1:until-settled",
            "--through",
            "3",
        ])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8(out.stdout).unwrap();
    let line = format!("in R3(1,2) from {enter:.3} s to {exit:.3} s");
    assert!(text.contains(&line), "no '{line}' in\n{text}");
    // Negative control: a rate off by 1 % moves the printed window.
    let off = format!("in R3(1,2) from {:.3} s", enter / 1.01);
    assert!(!text.contains(&off));
}

#[test]
fn steady_switch_times_are_closed_form() {
    // fig:steady_switch: u = 2 from E3(1,3) = (1/6, 5/6) to E2(1,2), then u = 3 back. A
    // coordinate counts as settled within 1e-6 (scaled) of its limit; in cell coordinates
    // y = u x - (j - 1) that is 1/2 - u 1e-6, and tan(pi y) grows as exp(2 pi A u^2 t), so
    // the time from y0 (distance d0 = min(y0, 1 - y0) to the border) is
    //   t = (ln tan(pi (1/2 - u tol)) - ln tan(pi d0)) / (2 pi A u^2),
    // the slower particle (A_1) deciding. u = 2: y0 = 1/3; u = 3 from (1/4, 3/4): y0 = 3/4.
    let a = default_a();
    let tol = 1e-6;
    let settle =
        |u: f64, d0: f64, a: f64| ((PI * (0.5 - u * tol)).tan().ln() - (PI * d0).tan().ln()) / (2.0 * PI * a * u * u);
    let t2 = settle(2.0, 1.0 / 3.0, a[0]).max(settle(2.0, 1.0 / 3.0, a[1]));
    let t3 = settle(3.0, 0.25, a[0]).max(settle(3.0, 0.25, a[1]));
    // docs/steering.md "Global controllability": "in 97 s" and "in 44 s".
    assert_eq!((format!("{t2:.0}"), format!("{t3:.0}")), ("97".into(), "44".into()));
    let c = Coefficients::new(&default_physics(3), &ModeSet::first(3).unwrap());
    let start = [Coord::exact(frac(1, 6)), Coord::exact(frac(5, 6))];
    let steps = [2, 3].map(|mode| Step {
        mode,
        hold: Hold::UntilSettled,
    });
    let run = simulate(&start, &steps, &c, 3);
    assert!(rel(run[0].t1, t2) < 1e-9, "{} vs {t2}", run[0].t1);
    assert!(
        rel(run[1].t1 - run[1].t0, t3) < 1e-9,
        "{} vs {t3}",
        run[1].t1 - run[1].t0
    );
    assert_eq!(run[1].end, start.to_vec());
}

/// Physical mode vectors at grid cell (k1, k2), um/s, modes 1..=n: `H A_i u sin(2 pi u x_i)`
/// with A from eq. (5) computed here and the sines in plain f64.
fn vectors_um_per_s(k: [u64; 2], n: u64, step: u64, period: u64) -> Vec<[f64; 2]> {
    let a = default_a();
    (1..=n)
        .map(|u| {
            [0, 1].map(|i| {
                let s = (2.0 * PI * (u * k[i] * step) as f64 / period as f64).sin();
                H_M * 1e6 * a[i] * u as f64 * s
            })
        })
        .collect()
}

/// `min over unit d of max_j d . v_j`: positive exactly when 0 is inside co(v), and then the
/// radius of the largest disc about 0 inside it. The minimum of this maximum of sinusoids in
/// the angle of d lies where two of them cross (d normal to v_i - v_j) or at the bottom of
/// one (d = -v_j / |v_j|), so those directions are the only candidates: no hull is built.
fn min_over_directions(v: &[[f64; 2]]) -> f64 {
    let support = |d: [f64; 2]| {
        v.iter()
            .map(|w| d[0] * w[0] + d[1] * w[1])
            .fold(f64::NEG_INFINITY, f64::max)
    };
    let mut best = f64::INFINITY;
    for (i, p) in v.iter().enumerate() {
        let len = p[0].hypot(p[1]);
        if len > 0.0 {
            best = best.min(support([-p[0] / len, -p[1] / len]));
        }
        for q in &v[i + 1..] {
            let (dx, dy) = (q[0] - p[0], q[1] - p[1]);
            let len = dx.hypot(dy);
            if len > 0.0 {
                best = best
                    .min(support([-dy / len, dx / len]))
                    .min(support([dy / len, -dx / len]));
            }
        }
    }
    if best.is_finite() { best } else { 0.0 }
}

/// `values[(round((len - 1) q)]` of the sorted positive values: the quantile docs/steering.md
/// quotes.
fn quantile(sorted: &[f64], q: f64) -> f64 {
    sorted[((sorted.len() - 1) as f64 * q).round() as usize]
}

#[test]
fn authority_equals_a_direct_minimum_over_directions_on_every_cell() {
    let g = grid("5um");
    let n = 5;
    let program = authority_map(&g, &ModeSet::first(n as u32).unwrap(), &default_physics(n));
    let p = g.points as usize;
    let mut independent = vec![0.0; p * p];
    let mut bad = Vec::new();
    for k1 in 1..=g.points {
        for k2 in 1..=g.points {
            let v = vectors_um_per_s([k1, k2], n as u64, g.step, g.period);
            let scale = v.iter().map(|w| w[0].hypot(w[1])).fold(0.0, f64::max);
            let r = min_over_directions(&v);
            // A rounding error of the plain sines away from 0 counts as 0 (boundary, degenerate).
            let r = if r > 1e-9 * scale { r } else { 0.0 };
            let i = (k1 as usize - 1) * p + k2 as usize - 1;
            independent[i] = r;
            if (program[i] - r).abs() > 1e-9 * r.max(1.0) {
                bad.push((k1, k2, program[i], r));
            }
        }
    }
    assert!(
        bad.is_empty(),
        "{} cells differ, first {:?}",
        bad.len(),
        &bad[..bad.len().min(5)]
    );
    // docs/steering.md's figures (Authority), from the independent values: positive on 14,696
    // cells (the strict count of the map), max 13.0 um/s at (445, 600) um, median 4.8, 10th
    // percentile 1.3.
    let mut pos: Vec<f64> = independent.iter().copied().filter(|&r| r > 0.0).collect();
    pos.sort_by(f64::total_cmp);
    assert_eq!(pos.len(), 14_696);
    // The maximum sits on the four mirror images of one cell (Lemma 2: reflecting either
    // coordinate mirrors the hull); docs/steering.md names the one the program reports, (445, 600).
    let max = pos[pos.len() - 1];
    let at_max: Vec<[f64; 2]> = (0..p * p)
        .filter(|&i| independent[i] > max * (1.0 - 1e-9))
        .map(|i| [(i / p + 1) as f64 * 5.0, (i % p + 1) as f64 * 5.0])
        .collect();
    assert_eq!(at_max, [[355.0, 200.0], [355.0, 600.0], [445.0, 200.0], [445.0, 600.0]]);
    let figures = [pos[pos.len() - 1], quantile(&pos, 0.5), quantile(&pos, 0.1)].map(|x| format!("{x:.1}"));
    assert_eq!(figures, ["13.0", "4.8", "1.3"].map(String::from));
    // The binary's summary agrees with the independent values.
    let v = gridmap_json(&["authority", "--modes", "5"]);
    assert_eq!(v["controllable"], 14_696);
    for (key, want) in [
        ("max_um_per_s", pos[pos.len() - 1]),
        ("median_um_per_s", quantile(&pos, 0.5)),
        ("p10_um_per_s", quantile(&pos, 0.1)),
    ] {
        assert!(
            rel(v[key].as_f64().unwrap(), want) < 1e-9,
            "{key}: {} vs {want}",
            v[key]
        );
    }
    assert_eq!(v["argmax_um"], serde_json::json!([445.0, 600.0]));
    // Negative control: 1 % more energy in mode 5 (faster, same verdicts) must show.
    let mut louder = default_physics(n);
    louder.energy[4] *= 1.01;
    let perturbed = authority_map(&g, &ModeSet::first(n as u32).unwrap(), &louder);
    let differ = (0..p * p)
        .filter(|&i| (perturbed[i] - independent[i]).abs() > 1e-9 * independent[i].max(1.0))
        .count();
    assert!(differ > 1000, "only {differ} cells see the louder mode");
}

#[test]
fn hull_figure_authority_is_5_2_um_per_s() {
    // fig:example_cvxhull at (305, 120) um: modes 1..3 leave 0 outside, modes 1..4 give 5.2 um/s.
    let (k1, k2, step, period) = (61, 24, 1, 160); // 305 / 5, 120 / 5 on the 5 um grid
    let three = min_over_directions(&vectors_um_per_s([k1, k2], 3, step, period));
    let four = min_over_directions(&vectors_um_per_s([k1, k2], 4, step, period));
    assert!(three < 0.0, "modes 1..3: {three}");
    assert_eq!(format!("{four:.1}"), "5.2");
    let v = gridmap_json(&["hull", "--at", "305um,120um", "--modes", "3,4"]);
    let panels = v["panels"].as_array().unwrap();
    assert_eq!(panels[0]["class"], "outside");
    assert_eq!(panels[0]["authority_um_per_s"], 0.0);
    assert_eq!(panels[1]["class"], "interior");
    assert!(rel(panels[1]["authority_um_per_s"].as_f64().unwrap(), four) < 1e-9);
}
