//! Fields from data (docs/fields.md "Your own device"): the ideal field exported and read back
//! gives the ideal maps cell for cell, on every backend; a field that is not a sinusoid agrees
//! with checks that share nothing with the program (the clarabel + SVD oracle on vectors from the
//! analytic formula, a bisection on the formula for its equilibria, an RK4 integration for travel
//! times and a switching window); COMSOL's layout loads with its own units; every comparison has a
//! negative control.

#![allow(
    clippy::unwrap_used,
    reason = "test code: its helpers and per-backend bodies are not #[test] functions"
)]

#[macro_use]
mod common;
use common::oracle::lp_oracle;
use common::{gridmap_bin, gridmap_json, refuses};
use gridmap::analysis::map::{Visit, run_map, run_map_on};
use gridmap::analysis::sweep::{Method, SweepSpec, run_sweep, run_sweep_on};
use gridmap::field::export::{Export, Layout, Sampling};
use gridmap::field::read::{ReadOptions, parse_field};
use gridmap::field::{Field, Outside, Profile, Tabulated};
use gridmap::kernels::backend::Backend;
use gridmap::kernels::class::Class;
use gridmap::physics::grid::Grid;
use gridmap::physics::model::{ModeSet, Physics};
use gridmap::physics::units::Length;
use std::sync::Arc;

const H_UM: f64 = 800.0;

fn grid(spacing: &str) -> Grid {
    common::grid(spacing)
}

fn options() -> ReadOptions {
    ReadOptions {
        units: Default::default(),
        viscosity_pa_s: 0.89e-3,
        reference_radius_um: 1.0,
        outside: Outside::Refuse,
    }
}

fn load(text: &str) -> Field {
    Field::Tabulated(Arc::new(parse_field(text.as_bytes(), "test.csv", &options()).unwrap()))
}

/// The ideal field of modes 1..n exported at `spacing` in `layout`, read back.
fn exported(n: u32, spacing: &str, layout: Layout) -> Field {
    let physics = Physics::with_defaults(1, n as usize).unwrap();
    let sampling = Sampling::Spacing(Length::parse(spacing).unwrap());
    let table = Export::ideal(&physics, &ModeSet::first(n).unwrap(), sampling).unwrap();
    load(&table.text(layout, "test export"))
}

fn classes_on(backend: &Backend, g: &Grid, n: u32, field: &Field) -> Vec<u8> {
    let modes = ModeSet::first(n).unwrap();
    run_map_on(backend, g, &modes, field, Visit::Classes, &|_| {})
        .unwrap()
        .classes
        .unwrap()
}

fn round_trip_is_exact_for_n_1_to_20(backend: &Backend) {
    let g = grid("5um");
    for layout in [Layout::Wide, Layout::Long] {
        let field = exported(20, "5um", layout);
        for n in 1..=20 {
            let ideal = run_map(backend, &g, &ModeSet::first(n).unwrap(), Visit::Classes, &|_| {}).unwrap();
            let read = classes_on(backend, &g, n, &field);
            let bad = ideal.classes.unwrap().iter().zip(&read).filter(|(a, b)| a != b).count();
            assert_eq!(bad, 0, "{layout:?} N = {n}: {bad} cells differ");
        }
    }
    // Negative control: one mode reversed in the file is not the same field.
    let physics = Physics::with_defaults(1, 5).unwrap();
    let mut t = Export::ideal(
        &physics,
        &ModeSet::first(5).unwrap(),
        Sampling::Spacing(Length::from_um(5)),
    )
    .unwrap();
    t.velocity[2].iter_mut().for_each(|v| *v = -*v);
    let flipped = load(&t.text(Layout::Wide, "flipped"));
    let ideal = run_map(backend, &g, &ModeSet::first(5).unwrap(), Visit::Classes, &|_| {}).unwrap();
    let bad = ideal
        .classes
        .unwrap()
        .iter()
        .zip(&classes_on(backend, &g, 5, &flipped))
        .filter(|(a, b)| a != b)
        .count();
    assert!(bad > 1000, "a reversed mode changed only {bad} cells");
}

on_every_backend!(round_trip_is_exact_for_n_1_to_20);

#[test]
fn exported_at_1um_and_read_on_the_5um_grid() {
    let g = grid("5um");
    let fine = exported(20, "1um", Layout::Wide);
    // Off the samples too: exported at 3 um, 5 um grid points fall between samples (only every
    // third one is a sample), so the linear interpolant's error shows.
    let coarse = exported(20, "3um", Layout::Wide);
    for n in [5u32, 10, 20] {
        let ideal = run_map(&Backend::Cpu, &g, &ModeSet::first(n).unwrap(), Visit::Classes, &|_| {})
            .unwrap()
            .classes
            .unwrap();
        let agree = |f: &Field| {
            let c = classes_on(&Backend::Cpu, &g, n, f);
            ideal.iter().zip(&c).filter(|(a, b)| a == b).count() as f64 / c.len() as f64
        };
        let (a1, a3) = (agree(&fine), agree(&coarse));
        eprintln!(
            "N = {n}: exported at 1 um, {:.3} % of cells agree; at 3 um, {:.3} %",
            100.0 * a1,
            100.0 * a3
        );
        assert!(a1 >= 0.995, "N = {n}: {a1}");
        assert!(
            a3 < 1.0 || n < 10,
            "N = {n}: interpolating at 3 um changed nothing ({a3})"
        );
    }
}

/// The analytic field that is not a sinusoid: a 30 % second harmonic out of phase and a decay
/// away from the wall at X = 0, `v_u(x) = exp(-x / 0.6) (sin 2 pi u x + 0.3 sin(4 pi u x + 1))`
/// (x = X / H). The phase moves the zeros off the sinusoid's (an in-phase harmonic would keep
/// them: sin w + 0.3 sin 2w = sin w (1 + 0.6 cos w)), so x = 1/2 is no longer degenerate.
fn analytic(u: u32, x_um: f64) -> f64 {
    let x = x_um / H_UM;
    let w = std::f64::consts::TAU * u as f64 * x;
    (-x / 0.6).exp() * (w.sin() + 0.3 * (2.0 * w + 1.0).sin())
}

/// The analytic field sampled every `step_um` (0..=800 um) as a wide file, in um/s.
fn analytic_file(n: u32, step_um: f64) -> String {
    let mut text = String::from("# analytic test field\nx (um)");
    for u in 1..=n {
        text += &format!(",{u} (um/s)");
    }
    text.push('\n');
    let samples = (H_UM / step_um).round() as usize;
    for k in 0..=samples {
        let x = k as f64 * step_um;
        text += &x.to_string();
        for u in 1..=n {
            text += &format!(",{}", analytic(u, x));
        }
        text.push('\n');
    }
    text
}

#[test]
fn a_field_that_is_not_a_sinusoid_against_the_oracle() {
    let (n, g) = (5u32, grid("5um"));
    let field = load(&analytic_file(n, 1.0));
    let program = classes_on(&Backend::Cpu, &g, n, &field);
    let p = g.points as usize;
    let oracle = |flip: Option<u32>| -> Vec<Class> {
        use rayon::prelude::*;
        (0..p * p)
            .into_par_iter()
            .map(|c| {
                let (x1, x2) = (g.position_um((c / p) as u64 + 1), g.position_um((c % p) as u64 + 1));
                let v: Vec<f64> = (1..=n)
                    .flat_map(|u| {
                        let s = if flip == Some(u) { -1.0 } else { 1.0 };
                        [s * analytic(u, x1), s * analytic(u, x2)]
                    })
                    .collect();
                lp_oracle(&v, 2, true).class
            })
            .collect()
    };
    let want = oracle(None);
    let bad = want
        .iter()
        .zip(&program)
        .filter(|(w, c)| **w != Class::from_code(**c))
        .count();
    let mut pairs = std::collections::BTreeMap::new();
    for (i, (w, c)) in want.iter().zip(&program).enumerate() {
        if *w != Class::from_code(*c) {
            *pairs
                .entry((format!("{:?}", Class::from_code(*c)), format!("{w:?}")))
                .or_insert(0) += 1;
            if pairs.len() < 3 {
                eprintln!(
                    "cell {} {}: program {:?} oracle {w:?}",
                    i / p + 1,
                    i % p + 1,
                    Class::from_code(*c)
                );
            }
        }
    }
    eprintln!("{pairs:?}");
    let interior = program.iter().filter(|&&c| c == Class::Interior as u8).count();
    eprintln!(
        "non-sinusoidal field, N = 5: {interior} interior cells of {}; {bad} differ from the oracle",
        p * p
    );
    assert_eq!(bad, 0);
    // The diagonal x1 = x2 reads the same table entry twice: exactly degenerate.
    assert!((0..p).all(|i| program[i * p + i] == Class::Degenerate as u8));
    // The ideal field's other degenerate lines do not carry over: x1 = 1/2 is not degenerate.
    let mid = (0..p)
        .filter(|&i| program[79 * p + i] == Class::Degenerate as u8)
        .count();
    assert!(mid < p / 2, "x1 = 1/2 still degenerate in {mid} cells");
    // Negative control: the oracle on a reversed mode disagrees.
    let flipped = oracle(Some(2));
    let bad = flipped
        .iter()
        .zip(&program)
        .filter(|(w, c)| **w != Class::from_code(**c))
        .count();
    assert!(bad > 500, "a reversed mode changed only {bad} oracle verdicts");
}

/// Zeros of the analytic formula, by scanning at 0.01 um and bisecting each sign change.
fn analytic_zeros(u: u32) -> Vec<(f64, bool)> {
    let f = |x: f64| analytic(u, x);
    let mut out = Vec::new();
    let steps = 80_000;
    for k in 0..steps {
        let (a, b) = (k as f64 * H_UM / steps as f64, (k + 1) as f64 * H_UM / steps as f64);
        if f(a) == 0.0 {
            out.push((a, f(b) < 0.0));
            continue;
        }
        if f(a) * f(b) < 0.0 {
            let (mut lo, mut hi) = (a, b);
            for _ in 0..60 {
                let m = 0.5 * (lo + hi);
                if f(lo) * f(m) <= 0.0 { hi = m } else { lo = m }
            }
            out.push((0.5 * (lo + hi), f(a) > 0.0));
        }
    }
    if f(H_UM).abs() < 1e-12 && out.last().is_none_or(|z| (z.0 - H_UM).abs() > 1e-6) {
        out.push((H_UM, f(H_UM - 1e-3) < 0.0));
    }
    out
}

fn profile_of(field: &Field, u: u32) -> &Profile {
    field.tabulated().unwrap().profile(u).unwrap()
}

#[test]
fn equilibria_of_a_field_against_bisection_on_the_formula() {
    let field = load(&analytic_file(8, 1.0));
    // The walls are left out: the formula is 0 there up to round-off, of either sign.
    let inside = |x: f64| 1.0 < x && x < H_UM - 1.0;
    for u in 1..=8 {
        let found: Vec<_> = profile_of(&field, u)
            .zeros()
            .into_iter()
            .filter(|z| inside(z.x_um))
            .collect();
        let want: Vec<_> = analytic_zeros(u).into_iter().filter(|z| inside(z.0)).collect();
        assert_eq!(found.len(), want.len(), "mode {u}: {found:?} vs {want:?}");
        for (z, (x, stable)) in found.iter().zip(&want) {
            // Linear interpolation on 1 um samples: the root moves by under 0.01 um here.
            assert!((z.x_um - x).abs() < 0.01, "mode {u}: {} vs {x}", z.x_um);
            assert_eq!(z.stable, *stable, "mode {u} at {x}");
        }
    }
    // Negative control: the pure sinusoid's zeros are not this field's.
    let ideal = exported(8, "1um", Layout::Wide);
    let moved = (1..=8).any(|u| {
        let a: Vec<_> = profile_of(&ideal, u)
            .zeros()
            .into_iter()
            .filter(|z| inside(z.x_um))
            .collect();
        let b: Vec<_> = analytic_zeros(u).into_iter().filter(|z| inside(z.0)).collect();
        a.len() != b.len() || a.iter().zip(&b).any(|(z, (x, _))| (z.x_um - x).abs() > 0.01)
    });
    assert!(moved, "the second harmonic moved no equilibrium");
}

/// RK4 on the analytic formula `dX/dt = s v_u(X)` (um/s), stepping `dt` until `stop(t, x)`.
fn rk4(u: u32, scale: f64, x0: f64, dt: f64, t_end: f64, mut visit: impl FnMut(f64, f64)) {
    let f = |x: f64| scale * analytic(u, x);
    let (mut t, mut x) = (0.0, x0);
    while t < t_end {
        let k1 = f(x);
        let k2 = f(x + 0.5 * dt * k1);
        let k3 = f(x + 0.5 * dt * k2);
        let k4 = f(x + dt * k3);
        x += dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
        t += dt;
        visit(t, x);
    }
}

#[test]
fn travel_times_and_a_switching_window_against_an_ode_integration() {
    let field = load(&analytic_file(3, 0.5));
    let p1 = profile_of(&field, 1);
    // Mode 1 carries a particle from 100 um toward its stable equilibrium; time to 250 um.
    let stable = p1.zeros().into_iter().find(|z| z.stable).unwrap().x_um;
    assert!(stable > 250.0, "{stable}");
    let exact = p1.travel_time(100.0, 250.0, 1.0).unwrap();
    let mut hit = f64::NAN;
    rk4(1, 1.0, 100.0, 1e-3, 2.0 * exact, |t, x| {
        if hit.is_nan() && x >= 250.0 {
            hit = t;
        }
    });
    assert!(
        (hit - exact).abs() < 2e-3 * exact,
        "travel time {exact} s vs RK4 {hit} s"
    );
    // The switching window of mode 1 from (100, 300) um with scales (1, 4) (particle 2 of
    // twice the radius) into the region of attraction of a stable equilibrium of mode 3:
    // the times both coordinates lie inside it, from travel times and from RK4.
    let p3 = profile_of(&field, 3);
    let region = p3
        .zeros()
        .into_iter()
        .find(|z| z.stable && z.x_um > 300.0)
        .unwrap()
        .attracts_um
        .unwrap();
    let starts = [100.0, 300.0];
    let scales = [1.0, 4.0];
    let window = p1
        .switching_window(&starts, &scales, &[region, region])
        .expect("a window");
    let mut inside: Vec<f64> = Vec::new();
    let mut xs = starts;
    let dt = 1e-3;
    let t_end = if window.1.is_finite() {
        1.5 * window.1
    } else {
        2.0 * window.0
    };
    let mut t = 0.0;
    while t < t_end {
        for (x, s) in xs.iter_mut().zip(scales) {
            rk4(1, s, *x, dt, dt, |_, y| *x = y);
        }
        t += dt;
        if xs.iter().all(|x| region.0 < *x && *x < region.1) {
            inside.push(t);
        }
    }
    let (lo, hi) = (inside[0], *inside.last().unwrap());
    eprintln!("switching window into mode 3's region {region:?}: {window:?} s exact, RK4 [{lo:.4}, {hi:.4}] s");
    assert!((lo - window.0).abs() < 5e-3 * window.0.max(1.0), "{lo} vs {}", window.0);
    if window.1.is_finite() {
        assert!((hi - window.1).abs() < 5e-3 * window.1, "{hi} vs {}", window.1);
    } else {
        assert!(hi > t_end - 2.0 * dt, "left the region at {hi} s");
    }
    // Negative control: the window of the ideal field is not this one.
    let ideal = exported(3, "0.5um", Layout::Wide);
    let other = profile_of(&ideal, 1).switching_window(&starts, &scales, &[region, region]);
    assert!(
        other.is_none_or(|w| (w.0 - window.0).abs() > 0.05 * window.0),
        "{other:?}"
    );
}

#[test]
fn comsol_layout_loads_with_its_own_units() {
    // The ideal field as COMSOL exports a force cut line: % header with the length unit, a
    // column line with the unit and frequency of each expression, space separated.
    let n = 5u32;
    let mut text = String::from(
        "% Model:              chip.mph\n% Version:            COMSOL 6.1.0.252\n% Date:               Dec 14 2026, 10:00\n\
         % Dimension:          1\n% Nodes:              801\n% Expressions:        5\n\
         % Description:        Acoustic radiation force, x component\n% Length unit:        mm\n% x                       ",
    );
    for u in 1..=n {
        text += &format!("acpr.Frad_x (pN) @ f={:.4}E6    ", 0.9375 * u as f64);
    }
    text.push('\n');
    for k in 0..=160u64 {
        let x_mm = k as f64 * 0.005;
        text += &format!("{x_mm}");
        for u in 1..=n {
            // Force on the 1 um reference particle in water: 6 pi eta a v, in pN, of the ideal
            // velocity, with the exact sines of the grid.
            let v = gridmap::physics::grid::exact_sine_at(k as i64, 160, u);
            text += &format!("   {}", 2.5 * u as f64 * v);
        }
        text.push('\n');
    }
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("comsol.txt");
    std::fs::write(&path, &text).unwrap();
    let p = path.to_str().unwrap();
    let read = gridmap_json(&["--field", p, "--modes", "5"]);
    let ideal = gridmap_json(&["--modes", "5"]);
    for key in ["interior", "boundary", "outside", "degenerate"] {
        assert_eq!(read[key], ideal[key], "{key}");
    }
    assert_eq!(read["field"]["quantity"], "force");
    assert_eq!(read["field"]["modes"][0], "f=0.9375E6");
    assert_eq!(read["symmetry_fold"], false);
    // Negative control: mode 2 reversed in the file changes the counts.
    let flipped: String = text
        .lines()
        .map(|l| {
            if l.starts_with('%') {
                return format!("{l}\n");
            }
            let mut c: Vec<String> = l.split_whitespace().map(str::to_string).collect();
            c[2] = format!("{}", -c[2].parse::<f64>().unwrap());
            format!("{}\n", c.join(" "))
        })
        .collect();
    std::fs::write(&path, flipped).unwrap();
    let read = gridmap_json(&["--field", p, "--modes", "5"]);
    assert_ne!(read["interior"], ideal["interior"]);
}

#[test]
fn the_cli_round_trip_gives_the_same_csv() {
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("f.csv");
    let out = gridmap_bin()
        .args([
            "field",
            "export",
            "--modes",
            "20",
            "--spacing",
            "5um",
            "--layout",
            "long",
            "-o",
        ])
        .arg(&f)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    for n in ["3", "20"] {
        let (a, b) = (dir.path().join("a.csv"), dir.path().join("b.csv"));
        assert!(
            gridmap_bin()
                .args(["--modes", n, "--csv"])
                .arg(&a)
                .output()
                .unwrap()
                .status
                .success()
        );
        assert!(
            gridmap_bin()
                .args(["--modes", n, "--field"])
                .arg(&f)
                .arg("--csv")
                .arg(&b)
                .output()
                .unwrap()
                .status
                .success()
        );
        assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap(), "N = {n}");
    }
    // modes, the p = 3 grid, authority: the same numbers on the exported field.
    let fp = f.to_str().unwrap();
    let ideal = gridmap_json(&["modes", "--to", "8"]);
    let read = gridmap_json(&["modes", "--to", "8", "--field", fp]);
    assert_eq!(ideal["rows"], read["rows"]);
    let ideal = gridmap_json(&["--particles", "3", "--spacing", "40um", "--modes", "6"]);
    let read = gridmap_json(&["--particles", "3", "--spacing", "40um", "--modes", "6", "--field", fp]);
    for key in ["interior", "boundary", "outside", "degenerate"] {
        assert_eq!(read[key], ideal[key], "p = 3: {key}");
    }
    let ideal = gridmap_json(&["hull", "--at", "305um,120um", "--modes", "3,4"]);
    let read = gridmap_json(&["hull", "--at", "305um,120um", "--modes", "3,4", "--field", fp]);
    for panel in 0..2 {
        let (a, b) = (&ideal["panels"][panel], &read["panels"][panel]);
        assert_eq!(a["class"], b["class"]);
        let (x, y) = (
            a["authority_um_per_s"].as_f64().unwrap(),
            b["authority_um_per_s"].as_f64().unwrap(),
        );
        assert!((x - y).abs() <= 1e-9 * x.max(1.0), "hull authority {x} vs {y}");
    }
    let ideal = gridmap_json(&["authority", "--modes", "5", "--spacing", "20um"]);
    let read = gridmap_json(&["authority", "--modes", "5", "--spacing", "20um", "--field", fp]);
    assert_eq!(ideal["controllable"], read["controllable"]);
    let rel = |k: &str| (ideal[k].as_f64().unwrap() - read[k].as_f64().unwrap()).abs() / ideal[k].as_f64().unwrap();
    assert!(
        rel("max_um_per_s") < 1e-9 && rel("mean_um_per_s") < 1e-9,
        "{ideal} vs {read}"
    );
}

#[test]
fn sweeps_on_the_exported_field() {
    let g = grid("5um");
    let spec = SweepSpec {
        particles: (2, 5),
        modes: (2, 12),
        samples: 400,
        seed: 3,
        positions: gridmap::physics::sampling::Positions::Grid,
        hull: gridmap::kernels::class::Hull::Strict,
        grid: g,
    };
    let field = exported(12, "5um", Layout::Wide);
    let ideal = run_sweep(&Backend::Cpu, &spec, (0, 400), Method::Threshold, &|_| {}).unwrap();
    let read = run_sweep_on(&Backend::Cpu, &spec, &field, (0, 400), Method::Threshold, &|_| {}).unwrap();
    assert_eq!(ideal, read);
    // Continuous positions interpolate between the 0.5 um samples: close to the exact sines.
    let spec = SweepSpec {
        positions: gridmap::physics::sampling::Positions::Continuous,
        ..spec
    };
    let fine = exported(12, "0.5um", Layout::Wide);
    let ideal = run_sweep(&Backend::Cpu, &spec, (0, 400), Method::Threshold, &|_| {}).unwrap();
    let read = run_sweep_on(&Backend::Cpu, &spec, &fine, (0, 400), Method::Threshold, &|_| {}).unwrap();
    let worst = ideal
        .iter()
        .zip(&read)
        .map(|(a, b)| a.controllable.abs_diff(b.controllable))
        .max()
        .unwrap();
    assert!(worst <= 4, "a continuous count moved by {worst} of 400");
}

#[test]
fn per_mode_scaling_leaves_the_map_and_a_reversed_mode_does_not() {
    let g = grid("8um");
    let field = load(&analytic_file(6, 2.0));
    let t = field.tabulated().unwrap();
    let scaled = |factor: &dyn Fn(usize) -> f64| {
        let mut t: Tabulated = t.clone();
        for (j, p) in t.profiles.iter_mut().enumerate() {
            *p = p.scaled(factor(j));
        }
        classes_on(&Backend::Cpu, &g, 6, &Field::Tabulated(Arc::new(t)))
    };
    let base = classes_on(&Backend::Cpu, &g, 6, &field);
    assert_eq!(base, scaled(&|j| 10f64.powi(j as i32 - 3) * 1.7));
    let changed = base
        .iter()
        .zip(scaled(&|j| if j == 1 { -1.0 } else { 1.0 }))
        .filter(|(a, b)| **a != *b)
        .count();
    assert!(changed > 100, "{changed}");
}

#[test]
fn field_show_lists_the_equilibria_and_draws() {
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("f.csv");
    std::fs::write(&f, analytic_file(3, 2.0)).unwrap();
    let png = dir.path().join("f.png");
    let out = gridmap_bin()
        .args(["field", "show"])
        .arg(&f)
        .arg("-o")
        .arg(&png)
        .arg("--json")
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let eq = v["modes"][2]["equilibria"].as_array().unwrap();
    let inside = |x: f64| 1.0 < x && x < H_UM - 1.0;
    let n = eq.iter().filter(|z| inside(z["x_um"].as_f64().unwrap())).count();
    assert_eq!(n, analytic_zeros(3).iter().filter(|z| inside(z.0)).count());
    assert!(image::open(&png).unwrap().width() > 500);
}

#[test]
fn bad_field_files_are_refused_with_their_place() {
    let dir = tempfile::tempdir().unwrap();
    let file = |name: &str, text: &[u8]| {
        let p = dir.path().join(name);
        std::fs::write(&p, text).unwrap();
        p.to_str().unwrap().to_string()
    };
    let u = "x=um,value=um/s";
    let good_rows = "0,0\n200,1\n400,0\n600,-1\n800,0\n";
    let cases: Vec<(String, Vec<&str>, &str)> = vec![
        (
            file("dec.csv", b"0,1\n300,1\n200,1\n800,1\n"),
            vec!["--field-units", u],
            "dec.csv:3: x is not strictly increasing",
        ),
        (
            file("nan.csv", b"0,1\n300,NaN\n500,1\n800,1\n"),
            vec!["--field-units", u],
            "nan.csv:2:2",
        ),
        (
            file("rag.csv", b"0,1,1\n300,1\n500,1,1\n800,1,1\n"),
            vec!["--field-units", u],
            "rag.csv:2: 2 columns",
        ),
        (file("empty.csv", b""), vec!["--field-units", u], "no data rows"),
        (
            file("short.csv", b"0,1\n400,1\n800,1\n"),
            vec!["--field-units", u],
            "at least 4",
        ),
        (file("nounit.csv", good_rows.as_bytes()), vec![], "--field-units x=um"),
        (
            file(
                "twice.csv",
                b"mode,x (um),value (um/s)\n1,0,1\n1,400,1\n2,0,1\n1,800,1\n",
            ),
            vec![],
            "listed twice",
        ),
        (
            file("std.csv", b"mode,x (um),value (um/s),std (um/s)\n1,0,1,0\n1,400,1,-1\n"),
            vec![],
            "std.csv:3:4: std -1 is negative",
        ),
        (
            file("range.csv", b"0,0\n100,1\n200,0\n300,-1\n"),
            vec!["--field-units", u],
            "outside the measured range",
        ),
        (
            file("bin.dat", b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR"),
            vec!["--field-units", u],
            "binary",
        ),
        (
            file("few.csv", good_rows.as_bytes()),
            vec!["--field-units", u, "--modes", "3"],
            "the field has 1 modes",
        ),
    ];
    for (path, extra, needle) in &cases {
        let mut args = vec!["--field", path.as_str()];
        args.extend(extra.iter().copied());
        refuses(&args, needle);
    }
    refuses(
        &[
            "--field",
            &file("u.csv", good_rows.as_bytes()),
            "--field-units",
            "x=parsec",
        ],
        "--field-units x=parsec",
    );
    // A key given twice is refused (issue 29, item 4: the last one used to win silently);
    // the same keys once each are read (the control).
    refuses(
        &[
            "--field",
            &file("twice.csv", good_rows.as_bytes()),
            "--field-units",
            "value=um/s,x=um,x=mm",
        ],
        "the key 'x' is given twice",
    );
    assert!(
        gridmap::field::read::parse_units("value=um/s,x=um").is_ok(),
        "the same keys once each are read"
    );
    refuses(
        &[
            "--field",
            &dir.path().join("missing.csv").to_string_lossy(),
            "--field-units",
            u,
        ],
        "cannot read",
    );
    // A 1 GB file is refused by its size, before anything is read (a sparse file: no disk).
    let huge = dir.path().join("huge.csv");
    std::fs::File::create(&huge).unwrap().set_len(1 << 30).unwrap();
    refuses(
        &["--field", huge.to_str().unwrap(), "--field-units", u],
        "more than the 512 MB",
    );
    std::fs::remove_file(&huge).unwrap();
    // --field-outside zero takes the short range.
    let short = file("short_range.csv", b"0,0\n100,1\n200,0\n300,-1\n");
    let out = gridmap_bin()
        .args([
            "--field",
            &short,
            "--field-units",
            u,
            "--field-outside",
            "zero",
            "--modes",
            "1",
        ])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
}

#[test]
fn trajectories_on_the_exported_field_match_the_closed_form() {
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("f.csv");
    let out = gridmap_bin()
        .args(["field", "export", "--modes", "3", "--spacing", "0.5um", "-o"])
        .arg(&f)
        .output()
        .unwrap();
    assert!(out.status.success());
    let run = ["trajectory", "--from", "1/6,1/6", "--schedule", "1:20s,3:until-settled"];
    let ideal = gridmap_json(&run);
    let mut with_field = run.to_vec();
    with_field.extend(["--field", f.to_str().unwrap()]);
    let read = gridmap_json(&with_field);
    let um =
        |v: &serde_json::Value| -> Vec<f64> { v.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect() };
    let after_20s: Vec<f64> = um(&ideal["trajectories"][0]["segments"][0]["end"]["x"])
        .iter()
        .map(|x| x * H_UM)
        .collect();
    let field_20s = um(&read["trajectories"][0]["steps"][0]["end_um"]);
    let final_ideal: Vec<f64> = um(&ideal["trajectories"][0]["final"]["x"])
        .iter()
        .map(|x| x * H_UM)
        .collect();
    let final_field = um(&read["trajectories"][0]["final_um"]);
    for i in 0..2 {
        // Linear interpolation of the sines at 0.5 um: positions within 0.05 um.
        assert!(
            (after_20s[i] - field_20s[i]).abs() < 0.05,
            "{after_20s:?} vs {field_20s:?}"
        );
        assert!(
            (final_ideal[i] - final_field[i]).abs() < 1e-3,
            "{final_ideal:?} vs {final_field:?}"
        );
    }
    let (t_ideal, t_field) = (
        ideal["trajectories"][0]["t_final_s"].as_f64().unwrap(),
        read["trajectories"][0]["t_final_s"].as_f64().unwrap(),
    );
    assert!((t_ideal - t_field).abs() < 2e-3 * t_ideal, "{t_ideal} vs {t_field}");
    // Negative control: another schedule does not end there.
    let mut other = with_field.clone();
    other[4] = "1:20s,2:until-settled";
    let moved = gridmap_json(&other);
    let end = um(&moved["trajectories"][0]["final_um"]);
    assert!((end[1] - final_field[1]).abs() > 1.0, "{end:?}");
}

#[test]
fn the_graph_on_an_exported_field_is_the_ideal_graph() {
    // Samples at X = i H / 120: every equilibrium and region border j / (2k) of modes k <= 6
    // is a sample, an exact zero, so the field's equilibria are the ideal ones.
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("f.csv");
    let out = gridmap_bin()
        .args(["field", "export", "--modes", "6", "--samples", "121", "-o"])
        .arg(&f)
        .output()
        .unwrap();
    assert!(out.status.success());
    let fp = f.to_str().unwrap();
    for switching in [false, true] {
        let mut args = vec!["graph", "--modes", "6"];
        if switching {
            args.push("--switching");
        }
        let ideal = gridmap_json(&args);
        let mut with_field = args.clone();
        with_field.extend(["--field", fp]);
        let read = gridmap_json(&with_field);
        assert_eq!(read["vertex_count"], ideal["vertex_count"], "switching {switching}");
        let edges = read["step_one_edges"].as_u64().unwrap() + read["switching_edges"].as_u64().unwrap();
        eprintln!(
            "graph N = 6, switching {switching}: field {} vertices, {edges} edges, {} SCCs (largest {}); ideal {} / {} / {} ({})",
            read["vertex_count"],
            read["scc_count"],
            read["largest_scc"],
            ideal["vertex_count"],
            ideal["edge_count"],
            ideal["scc_count"],
            ideal["largest_scc"]
        );
        assert_eq!(edges, ideal["edge_count"].as_u64().unwrap(), "switching {switching}");
        assert_eq!(read["scc_count"], ideal["scc_count"], "switching {switching}");
        assert_eq!(read["largest_scc"], ideal["largest_scc"], "switching {switching}");
        // The same edges, vertex by vertex (matched by position to 1 nm).
        let at = |v: &serde_json::Value, key: &str, scale: f64| -> Vec<i64> {
            v[key]
                .as_array()
                .unwrap()
                .iter()
                .map(|x| (x.as_f64().unwrap() * scale * 1e3).round() as i64)
                .collect()
        };
        let edge_set =
            |g: &serde_json::Value, key: &str, scale: f64| -> std::collections::BTreeSet<(Vec<i64>, Vec<i64>)> {
                let vs: Vec<Vec<i64>> = g["vertices"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|v| at(v, key, scale))
                    .collect();
                g["edges"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|e| {
                        (
                            vs[e["from"].as_u64().unwrap() as usize].clone(),
                            vs[e["to"].as_u64().unwrap() as usize].clone(),
                        )
                    })
                    .collect()
            };
        assert_eq!(
            edge_set(&read, "x_um", 1.0),
            edge_set(&ideal, "x_f64", H_UM),
            "switching {switching}"
        );
    }
    // Negative control: the non-sinusoidal field's graph is another graph.
    let g = dir.path().join("g.csv");
    std::fs::write(&g, analytic_file(6, 1.0)).unwrap();
    let other = gridmap_json(&["graph", "--modes", "6", "--switching", "--field", g.to_str().unwrap()]);
    let ideal = gridmap_json(&["graph", "--modes", "6", "--switching"]);
    let edges = other["step_one_edges"].as_u64().unwrap() + other["switching_edges"].as_u64().unwrap();
    assert!(other["vertex_count"] != ideal["vertex_count"] || edges != ideal["edge_count"].as_u64().unwrap());
}

/// Issue 29, item 1: a square-wave profile per mode (0 at the walls, `+-v` elsewhere, the sign
/// of `sin(2 pi u X / H)`, 10 um bins), as a wide file in um/s.
fn square_wave_file(n: u32, v: f64, flip: Option<u32>) -> String {
    let mut text = String::from("x (um)");
    for u in 1..=n {
        text += &format!(",{u} (um/s)");
    }
    text.push('\n');
    for k in 0..=80u32 {
        text += &(10 * k).to_string();
        for u in 1..=n {
            // sin(2 pi u k / 80) >= 0 exactly where floor(2 u k / 80) is even.
            let sign = if (2 * u * k / 80) % 2 == 0 { 1.0 } else { -1.0 };
            let sign = if flip == Some(u) { -sign } else { sign };
            let value = if k == 0 || k == 80 { 0.0 } else { sign * v };
            text += &format!(",{value:e}");
        }
        text.push('\n');
    }
    text
}

#[test]
fn a_fields_scale_changes_no_verdict_and_subnormal_values_are_refused() {
    // Issue 29, item 1: at v = 9e307 an intermediate of the interpolation overflowed (two
    // samples +-v differ by more than f64::MAX) and the count moved (312 -> 156 interior cells
    // at N = 3 on this profile); the modes are now normalised when read.
    let g = grid("5um");
    let counts = |f: &Field| -> Vec<u8> { classes_on(&Backend::Cpu, &g, 3, f) };
    let interior = |c: &[u8]| c.iter().filter(|&&c| Class::from_code(c) == Class::Interior).count();
    let base = counts(&load(&square_wave_file(5, 1.0, None)));
    for v in [1e300, 1e307, 9e307] {
        let c = counts(&load(&square_wave_file(5, v, None)));
        eprintln!(
            "square wave, v = {v:e}: {} interior cells (v = 1: {})",
            interior(&c),
            interior(&base)
        );
        assert_eq!(c, base, "v = {v:e}: the classes moved");
    }
    assert!(interior(&base) > 0);
    // Negative control: the same profile with mode 2 reversed is another map.
    let flipped = counts(&load(&square_wave_file(5, 9e307, Some(2))));
    assert_ne!(flipped, base);

    // The graph and its switching windows at v = 9e307: the same graph, every time divided by v.
    let physics = Physics::with_defaults(2, 3).unwrap();
    let graph = |v: f64| {
        let field = load(&square_wave_file(5, v, None));
        let t = field.tabulated().unwrap().clone();
        let scales: Vec<f64> = (0..2)
            .map(|i| gridmap::field::particle_scale(&physics, i, t.reference_radius_um))
            .collect();
        gridmap::field::graph::FieldGraph::build(&t, &scales, 3, true).unwrap()
    };
    let (one, huge) = (graph(1.0), graph(9e307));
    assert_eq!(one.vertices, huge.vertices);
    assert_eq!(one.edges.len(), huge.edges.len());
    let mut windows = 0;
    for (a, b) in one.edges.iter().zip(&huge.edges) {
        assert_eq!((a.from, a.to, a.mode, a.switch_to), (b.from, b.to, b.mode, b.switch_to));
        if let (Some(x), Some(y)) = (a.enter_s, b.enter_s) {
            assert!(x > 0.0 && (y * 9e307 / x - 1.0).abs() < 1e-12, "enter {x} s vs {y} s");
            windows += 1;
        }
    }
    assert!(windows > 0, "no switching window was compared");

    // Subnormal values (the ideal profiles times 1e-320) keep a few bits only: refused, saying
    // so (they gave 8,456 interior cells at N = 3 against the ideal 8,448).
    let physics = Physics::with_defaults(1, 3).unwrap();
    let ideal = Export::ideal(
        &physics,
        &ModeSet::first(3).unwrap(),
        Sampling::Spacing(Length::from_um(5)),
    )
    .unwrap();
    let scaled = |factor: f64| {
        let mut t = Export {
            x_um: ideal.x_um.clone(),
            velocity: ideal.velocity.clone(),
            modes: ideal.modes.clone(),
        };
        t.velocity.iter_mut().flatten().for_each(|v| *v *= factor);
        t.text(Layout::Wide, "scaled")
    };
    let e = parse_field(scaled(1e-320).as_bytes(), "tiny.csv", &options()).unwrap_err();
    assert!(
        e.message.contains("subnormal") && e.message.contains("lose precision"),
        "{e}"
    );
    assert!(e.line > 0, "{e}");
    // Negative control: scaled by 1e-300 (normal numbers) the same classes as unscaled.
    let n3 = |text: String| classes_on(&Backend::Cpu, &g, 3, &load(&text));
    assert_eq!(n3(scaled(1e-300)), n3(scaled(1.0)));
}

/// `-sin(2 pi u X / H)` for modes 1..=3 every 5 um, as a simulation writes it in floating
/// point: the node at X = H is round-off (about +2.4e-16 u), not 0, and the walls are stable
/// (the velocity points into them). `nodes` overrides every mode's sample at X = 400 and 800.
fn node_rows(nodes: Option<f64>) -> Vec<(f64, [f64; 3])> {
    (0..=160)
        .map(|k| {
            let x = 5.0 * k as f64;
            let mut v = [1, 2, 3].map(|u| -(std::f64::consts::TAU * u as f64 * x / H_UM).sin());
            if let (Some(node), true) = (nodes, k == 80 || k == 160) {
                v = [node; 3];
            }
            (x, v)
        })
        .collect()
}

fn rows_file(rows: &[(f64, [f64; 3])]) -> String {
    let mut text = String::from("x (um),1 (um/s),2 (um/s),3 (um/s)\n");
    for (x, v) in rows {
        text += &format!("{x},{},{},{}\n", v[0], v[1], v[2]);
    }
    text
}

#[test]
fn zero_is_one_rule_in_the_map_the_graph_and_the_equilibria() {
    // Issue 29, item 2: a node sample written as 1.3e-16 instead of 0 changed the graph (12
    // vertices against 21) and dropped the stable equilibrium at the far wall, though the map
    // already counted it as 0. Now every path reads the profile's zero rule.
    let g = grid("5um");
    let physics = Physics::with_defaults(2, 3).unwrap();
    let view = |nodes: Option<f64>| {
        let field = load(&rows_file(&node_rows(nodes)));
        let t = field.tabulated().unwrap().clone();
        let scales: Vec<f64> = (0..2)
            .map(|i| gridmap::field::particle_scale(&physics, i, t.reference_radius_um))
            .collect();
        let graph = gridmap::field::graph::FieldGraph::build(&t, &scales, 3, true).unwrap();
        let zeros: Vec<Vec<(f64, bool)>> = t
            .profiles
            .iter()
            .map(|p| p.zeros().iter().map(|z| (z.x_um, z.stable)).collect())
            .collect();
        let edges: Vec<(usize, usize)> = graph.edges.iter().map(|e| (e.from, e.to)).collect();
        (zeros, graph.vertices, edges, classes_on(&Backend::Cpu, &g, 3, &field))
    };
    let exact = view(Some(0.0));
    // The far wall is a stable equilibrium of every mode, listed like the one at X = 0.
    for z in &exact.0 {
        assert_eq!(z.first(), Some(&(0.0, true)));
        assert_eq!(z.last(), Some(&(H_UM, true)), "{z:?}");
    }
    eprintln!("nodes exact 0: {} vertices, {} edges", exact.1.len(), exact.2.len());
    for node in [1e-16, -1e-16, 1.3e-16] {
        let moved = view(Some(node));
        assert_eq!(moved.0, exact.0, "equilibria with the nodes at {node:e}");
        assert_eq!(moved.1, exact.1, "graph vertices with the nodes at {node:e}");
        assert_eq!(moved.2, exact.2, "graph edges with the nodes at {node:e}");
        assert!(moved.3 == exact.3, "map with the nodes at {node:e}");
    }
    // As computed (the round-off of sin at the nodes): the same.
    let computed = view(None);
    assert_eq!((computed.0, computed.1), (exact.0.clone(), exact.1.clone()));
    // Negative control: a node sample that is not round-off (1e-3 of the peak, against the
    // neighbour's sign) moves the far wall's equilibrium off the wall, and the graph with it.
    let real = view(Some(-1e-3));
    assert_ne!(real.0, exact.0);
    assert_ne!(real.1, exact.1);
}

#[test]
fn field_show_lists_both_walls_alike() {
    // Issue 29, item 16: `field show` listed the equilibrium at the X = 0 wall (an exact 0)
    // but not the one at the far wall (the round-off of sin(2 pi u)). The file and its mirror
    // image (X -> H - X, v -> -v: the same physics seen from the other wall) list mirrored
    // equilibria.
    let dir = tempfile::tempdir().unwrap();
    let rows = node_rows(None);
    let mirror: Vec<(f64, [f64; 3])> = rows.iter().rev().map(|(x, v)| (H_UM - x, v.map(|v| -v))).collect();
    let show = |name: &str, rows: &[(f64, [f64; 3])]| -> Vec<Vec<(f64, bool)>> {
        let f = dir.path().join(name);
        std::fs::write(&f, rows_file(rows)).unwrap();
        let v = gridmap_json(&["field", "show", f.to_str().unwrap()]);
        v["modes"]
            .as_array()
            .unwrap()
            .iter()
            .map(|m| {
                m["equilibria"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|z| (z["x_um"].as_f64().unwrap(), z["stable"].as_bool().unwrap()))
                    .collect()
            })
            .collect()
    };
    let (a, b) = (show("a.csv", &rows), show("mirror.csv", &mirror));
    for (za, zb) in a.iter().zip(&b) {
        let back: Vec<(f64, bool)> = zb.iter().rev().map(|&(x, s)| (H_UM - x, s)).collect();
        assert_eq!(za.len(), back.len(), "{za:?} vs mirrored {back:?}");
        for ((xa, sa), (xb, sb)) in za.iter().zip(&back) {
            assert!((xa - xb).abs() < 1e-9 && sa == sb, "{za:?} vs mirrored {back:?}");
        }
        assert_eq!((za[0], *za.last().unwrap()), ((0.0, true), (H_UM, true)));
    }
    // Negative control: a far-wall sample that is a real velocity (1 % of the peak, into the
    // wall) is no equilibrium there.
    let mut pushed = rows.clone();
    pushed.last_mut().unwrap().1 = [0.01; 3];
    let c = show("pushed.csv", &pushed);
    assert!(c.iter().all(|z| z.last().unwrap().0 < H_UM), "{c:?}");
}

#[test]
fn an_x_unit_that_disagrees_with_the_height_is_refused() {
    // Issue 29, item 3: um numbers under `x (mm)` or COMSOL's `% Length unit: mm` were read as
    // a 0..800,000 um field and the map came out all degenerate, without a word.
    let dir = tempfile::tempdir().unwrap();
    let file = |name: &str, text: String| {
        let p = dir.path().join(name);
        std::fs::write(&p, text).unwrap();
        p.to_str().unwrap().to_string()
    };
    let table = |sep: &str| -> String {
        (0..=16)
            .map(|k| format!("{}{sep}{}\n", 50 * k, analytic(1, 50.0 * k as f64)))
            .collect()
    };
    let rows = table(",");
    let header = file("mm.csv", format!("x (mm),v (um/s)\n{rows}"));
    let comsol = file(
        "comsol.txt",
        format!(
            "% Model: chip.mph\n% Length unit: mm\n% x   v (um/s) @ f=1e6\n{}",
            table("   ")
        ),
    );
    for f in [&header, &comsol] {
        for command in [
            vec!["--modes", "1"],
            vec!["graph", "--modes", "1"],
            vec!["trajectory", "--from", "1/3,1/4", "--schedule", "1:1s"],
        ] {
            let mut args = command.clone();
            args.extend(["--field", f.as_str()]);
            refuses(
                &args,
                "the field's x runs over 0 um..800000 um (x read in mm, from the file), the channel over 0 um..800 um (--height 800 um)",
            );
        }
    }
    // `field show` refuses it too, naming its file argument (it has no --field flag).
    refuses(
        &["field", "show", &header],
        "mm.csv: the field's x runs over 0 um..800000 um (x read in mm, from the file)",
    );
    let out = gridmap_bin().args(["field", "show", &header]).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.starts_with("error: ") && !err.contains("--field "), "{err}");
    // Given by --field-units, the message names it.
    let bare = file("bare.csv", rows.clone());
    refuses(
        &["--field", &bare, "--field-units", "x=m,value=um/s", "--modes", "1"],
        "x read in m, from --field-units",
    );
    // Controls: the same numbers in um are read; in mm with a channel of 800 mm too.
    let um = file("um.csv", format!("x (um),v (um/s)\n{rows}"));
    gridmap_json(&["--field", &um, "--modes", "1"]);
    gridmap_json(&["graph", "--field", &header, "--modes", "1", "--height", "800mm"]);
    // A field within the tolerance (1 % of H) past the walls is read; 2 % is not.
    let shifted = |dx: f64| {
        let rows: String = (0..=16)
            .map(|k| format!("{},{}\n", 50.0 * k as f64 * (1.0 + dx), analytic(1, 50.0 * k as f64)))
            .collect();
        format!("x (um),v (um/s)\n{rows}")
    };
    gridmap_json(&["--field", &file("in.csv", shifted(0.005)), "--modes", "1"]);
    refuses(
        &["--field", &file("out.csv", shifted(0.02)), "--modes", "1"],
        "disagree by more than 1 % of the height",
    );
}

#[test]
fn spreadsheet_variants_are_read_or_named() {
    // Issue 29, item 6: a byte-order mark in front of COMSOL's lines, semicolon-separated CSV,
    // quoted header cells and CR-only line endings are the same field as the plain file.
    let plain = analytic_file(3, 20.0);
    let want = parse_field(plain.as_bytes(), "f.csv", &options()).unwrap();
    let quote = |l: &str| l.split(',').map(|c| format!("\"{c}\"")).collect::<Vec<_>>().join(",");
    let variants = [
        ("bom", format!("\u{feff}{plain}")),
        ("semicolons", plain.replace(',', ";")),
        (
            "quoted header",
            plain
                .lines()
                .map(|l| if l.starts_with('x') { quote(l) } else { l.to_string() })
                .collect::<Vec<_>>()
                .join("\n"),
        ),
        (
            "quoted cells",
            plain
                .lines()
                .map(|l| if l.starts_with('#') { l.to_string() } else { quote(l) })
                .collect::<Vec<_>>()
                .join("\n"),
        ),
        ("CR only", plain.replace('\n', "\r")),
        ("CRLF", plain.replace('\n', "\r\n")),
    ];
    for (what, text) in &variants {
        let got = parse_field(text.as_bytes(), "f.csv", &options()).unwrap_or_else(|e| panic!("{what}: {e}"));
        assert_eq!(got, want, "{what}");
    }
    // COMSOL's export with a BOM: its % lines are comments, its units read.
    let comsol = "% Model: chip.mph\n% Length unit: um\n% x   v (um/s) @ f=1e6   v (um/s) @ f=2e6\n0 0 0\n10 1 2\n20 0 0\n30 -1 -2\n";
    let a = parse_field(comsol.as_bytes(), "c.txt", &options()).unwrap();
    let b = parse_field(format!("\u{feff}{comsol}").as_bytes(), "c.txt", &options()).unwrap();
    assert_eq!(a, b);
    assert_eq!(b.profiles[1].label, "f=2e6");
    // Negative control: a changed value is another field.
    let changed = plain.replacen("\n20,", "\n20.5,", 1);
    assert_ne!(changed, plain);
    assert_ne!(parse_field(changed.as_bytes(), "f.csv", &options()).unwrap(), want);
    // Decimal commas are named, at their line and column.
    let e = parse_field(b"x (um);v (um/s)\n0;0\n10;0,5\n20;0\n30;-1\n", "d.csv", &options()).unwrap_err();
    assert_eq!((e.line, e.column), (3, 2), "{e}");
    assert!(e.message.contains("decimal comma"), "{e}");
}

#[test]
fn header_errors_are_in_words() {
    // Issue 29, item 7: Rust's debug text (`Some("pN")`, `None`) in the messages.
    let rows = "0,0,1\n200,1,1\n400,0,1\n600,-1,1\n800,0,1\n";
    let read = |header: &str| parse_field(format!("{header}\n{rows}").as_bytes(), "h.csv", &options());
    let e = read("x (um),1 (um/s),particle").unwrap_err();
    assert_eq!((e.line, e.column), (1, 3), "{e}");
    assert!(e.message.contains("read only in the long layout"), "{e}");
    let e = read("x (um),1 (um/s),2 (pN)").unwrap_err();
    assert!(
        e.message
            .contains("column '2' is in 'pN', the first value column is in 'um/s'"),
        "{e}"
    );
    let e = read("x (um),1 (um/s),2").unwrap_err();
    assert!(e.message.contains("column '2' has no unit"), "{e}");
    let long = "mode,x (um),value (um/s),std (pN)\n1,0,1,0\n";
    let e = parse_field(long.as_bytes(), "l.csv", &options()).unwrap_err();
    assert!(
        e.message
            .contains("column 'std' is in 'pN', the value column is in 'um/s'"),
        "{e}"
    );
    for e in [
        read("x (um),1 (um/s),2 (pN)"),
        read("x (um),1 (um/s),particle"),
        read("x (um),1 (um/s),2"),
    ] {
        let m = e.unwrap_err().message;
        assert!(!m.contains("Some(") && !m.contains("None"), "{m}");
    }
    // Control: the same rows with one unit for every column are read.
    read("x (um),1 (um/s),2 (um/s)").unwrap();
}
