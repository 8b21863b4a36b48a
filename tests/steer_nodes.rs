//! Issue 27, item 4: at the exact nodes of the modes the controller's verdict is `hull`'s
//! (exact sines there), for the ideal modes and for a field file made from their profiles;
//! off the nodes both agree on `interior`. Without the zero floor the rounding noise of the
//! sines at a node flips the verdict (checked below, so the comparison is not vacuous).
#![allow(
    clippy::unwrap_used,
    reason = "test code: its helpers and per-backend bodies are not #[test] functions"
)]

use assert_cmd::Command;
use glam::DVec2;
use gridmap::analysis::authority::hull_panels;
use gridmap::kernels::class::Class;
use gridmap::kernels::cpu::interior2d::classify_vectors;
use gridmap::physics::equilibria::{Fraction, frac};
use gridmap::physics::model::{ModeSet, Physics};
use gridmap::steer::Model;
use gridmap::steer::policy::{Controller, Policy};
use gridmap::steer::timing::Timing;
use serde_json::Value;
use std::collections::BTreeSet;

const MODES: u32 = 5;

fn gridmap() -> Command {
    Command::cargo_bin("gridmap").unwrap()
}

/// The nodes `X = k H / (2 u)` of modes 1..=5 inside the channel, as exact fractions of H.
fn nodes() -> Vec<Fraction> {
    let set: BTreeSet<Fraction> = (1..=MODES as i64)
        .flat_map(|u| (1..2 * u).map(move |k| frac(k, 2 * u)))
        .collect();
    set.into_iter().collect()
}

fn to_um(x: Fraction, h_um: f64) -> f64 {
    // k H / d with k H an exact integer product: the float nearest the node.
    (*x.numer() as f64 * h_um) / *x.denom() as f64
}

/// `hull --at`'s class (exact sines) at the exact state `x`.
fn hull_class(x: [Fraction; 2], physics: &Physics) -> Class {
    hull_panels(&x, &[MODES], physics)[0].class
}

/// States with both coordinates at nodes, and with one at a node and the other generic.
fn node_states() -> Vec<[Fraction; 2]> {
    let nodes = nodes();
    let generic = frac(123, 800);
    let mut out = Vec::new();
    for &a in &nodes {
        for &b in &nodes {
            out.push([a, b]);
        }
        out.push([a, generic]);
        out.push([generic, a]);
    }
    out
}

#[test]
fn the_controllers_verdict_is_hulls_at_every_exact_node_of_the_ideal_modes() {
    let physics = Physics::with_defaults(2, MODES as usize).unwrap();
    let h = physics.height.micrometers();
    let mut controller = Controller::new(
        Model::ideal(&physics, &ModeSet::first(MODES).unwrap()),
        Policy::Lp,
        Timing::fixed(0.2, 0.02),
    );
    let mut seen = BTreeSet::new();
    for x in node_states() {
        let want = hull_class(x, &physics);
        let at = [to_um(x[0], h), to_um(x[1], h)];
        let d = controller.decide(&at, &[350.0, 250.0], None);
        assert_eq!(d.class, Some(want), "at {at:?} um (x = {} , {})", x[0], x[1]);
        assert_eq!(d.controllable, want == Class::Interior, "at {at:?}");
        let authority = d.authority_um_s.expect("two particles have an authority");
        assert_eq!(authority > 0.0, want == Class::Interior, "at {at:?}: {authority}");
        seen.insert(want);
    }
    // The nodes hold every verdict but outside: degenerate lines, zero vectors, interiors.
    for class in [Class::Degenerate, Class::Boundary, Class::Interior] {
        assert!(seen.contains(&class), "{class:?} never came up: {seen:?}");
    }
}

#[test]
fn off_the_nodes_hull_and_the_controller_agree_on_interior() {
    // Negative control: the same states nudged by 0.5 um and 0.25 um are off every node and
    // line of the modes; there both say interior, so the agreement above is not "never
    // interior".
    let physics = Physics::with_defaults(2, MODES as usize).unwrap();
    let h = physics.height.micrometers();
    let mut controller = Controller::new(
        Model::ideal(&physics, &ModeSet::first(MODES).unwrap()),
        Policy::Lp,
        Timing::fixed(0.2, 0.02),
    );
    let (dx, dy) = (frac(1, 1600), frac(1, 3200));
    let (mut interior, mut total) = (0, 0);
    for x in node_states() {
        let nudged = [x[0] + dx, x[1] + dy];
        if nudged[0] >= frac(1, 1) || nudged[1] >= frac(1, 1) {
            continue;
        }
        let want = hull_class(nudged, &physics);
        let at = [to_um(x[0], h) + 0.5, to_um(x[1], h) + 0.25];
        let d = controller.decide(&at, &[350.0, 250.0], None);
        assert_eq!(d.class, Some(want), "at {at:?} um");
        total += 1;
        interior += (want == Class::Interior) as usize;
    }
    assert!(interior * 2 > total, "{interior} of {total} nudged states interior");
    // The issue's two states, nudged: interior for both.
    for at in [[200.5, 600.25], [100.5, 300.25]] {
        let d = controller.decide(&at, &[350.0, 250.0], None);
        assert_eq!(d.class, Some(Class::Interior), "at {at:?}");
        assert!(d.authority_um_s.unwrap() > 0.0);
    }
}

#[test]
fn without_the_zero_floor_the_noise_at_a_node_flips_the_verdict() {
    // The raw floating-point sines (no floor) at the issue's states: the noise vectors make
    // the hull look full, where the exact sines say degenerate and boundary.
    let physics = Physics::with_defaults(2, MODES as usize).unwrap();
    let h = physics.height.micrometers();
    let raw = |at: [f64; 2]| {
        let vectors: Vec<DVec2> = (1..=MODES)
            .map(|u| {
                let s = |x: f64| (2.0 * std::f64::consts::PI * u as f64 * x / h).sin();
                DVec2::new(s(at[0]), s(at[1]))
            })
            .collect();
        classify_vectors(vectors)
    };
    let flipped = [[200.0, 600.0], [100.0, 300.0]]
        .into_iter()
        .filter(|&at| raw(at) != hull_class([frac(at[0] as i64, 800), frac(at[1] as i64, 800)], &physics))
        .count();
    assert!(
        flipped >= 1,
        "the raw sines agree with hull at both states: the floor is untested"
    );
}

/// The ideal field of modes 1..5 at 1 um as a simulation writes it, its velocities times
/// `factor`: `gridmap field export`'s profiles (exact zeros at the nodes), with each exact
/// zero replaced by the floating-point `peak_u sin(2 pi u X / H)` there, the rounding noise
/// (about 1e-15 um/s) a solver's output holds at a node.
fn exported_field(dir: &std::path::Path, name: &str, factor: f64) -> std::path::PathBuf {
    let ideal = dir.join("ideal.csv");
    let out = gridmap()
        .args(["field", "export", "--modes", "5", "--spacing", "1um", "-o"])
        .arg(&ideal)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = std::fs::read_to_string(&ideal).unwrap();
    let is_row = |l: &&str| l.starts_with(|c: char| c.is_ascii_digit());
    let rows: Vec<Vec<f64>> = text
        .lines()
        .filter(is_row)
        .map(|l| l.split(',').map(|v| v.trim().parse::<f64>().unwrap()).collect())
        .collect();
    let peak: Vec<f64> = (1..=MODES as usize)
        .map(|u| rows.iter().fold(0.0f64, |m, r| m.max(r[u].abs())))
        .collect();
    let mut noisy = 0;
    let lines: Vec<String> = text
        .lines()
        .map(|l| {
            if !is_row(&l) {
                return l.to_string();
            }
            let r: Vec<f64> = l.split(',').map(|v| v.trim().parse::<f64>().unwrap()).collect();
            let x = r[0];
            std::iter::once(l.split(',').next().unwrap().to_string())
                .chain((1..r.len()).map(|u| {
                    let mut v = r[u];
                    if v == 0.0 {
                        v = peak[u - 1] * (2.0 * std::f64::consts::PI * u as f64 * x / 800.0).sin();
                        noisy += (v != 0.0) as usize;
                    }
                    format!("{:e}", v * factor)
                }))
                .collect::<Vec<_>>()
                .join(",")
        })
        .collect();
    assert!(noisy > 10, "the export had no zeros to make noisy");
    let path = dir.join(name);
    std::fs::write(&path, lines.join("\n") + "\n").unwrap();
    path
}

fn hull_field_class(at: [f64; 2], field: &std::path::Path) -> (String, f64) {
    let out = gridmap()
        .args([
            "hull",
            "--at",
            &format!("{}um,{}um", at[0], at[1]),
            "--modes",
            "5",
            "--json",
            "--field",
        ])
        .arg(field)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    let panel = &v["panels"][0];
    (
        panel["class"].as_str().unwrap().to_string(),
        panel["authority_um_per_s"].as_f64().unwrap(),
    )
}

/// The controller's replies, one per state, on `field` (or the ideal modes).
fn controller_replies(states: &[[f64; 2]], field: Option<&std::path::Path>) -> Vec<Value> {
    let input: String = states
        .iter()
        .map(|s| format!("{{\"positions_um\":[{},{}],\"targets_um\":[350,250]}}\n", s[0], s[1]))
        .collect();
    let mut cmd = gridmap();
    cmd.args(["controller", "--modes", "5"]);
    if let Some(f) = field {
        cmd.arg("--field").arg(f);
    }
    let out = cmd.write_stdin(input).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8(out.stdout).unwrap();
    let replies: Vec<Value> = text.lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    assert_eq!(replies.len(), states.len());
    replies
}

#[test]
fn on_a_field_file_hull_and_the_controller_say_the_exact_verdict_at_the_nodes() {
    // The nodes that are samples of the 1 um export: there the file holds the sines' rounding
    // noise (or its negative, signs flipped), which must count as zero. (Before the zero floor
    // `hull --field` said interior, authority 0.0000 um/s, at (200, 600) um on this file.)
    let dir = tempfile::tempdir().unwrap();
    let physics = Physics::with_defaults(2, MODES as usize).unwrap();
    assert_eq!(
        physics.height.micrometers(),
        800.0,
        "the noise below is written for H = 800 um"
    );
    let at_nodes = [80, 100, 200, 240, 300, 400, 600, 700];
    let mut states = Vec::new();
    for (i, &a) in at_nodes.iter().enumerate() {
        for &b in &at_nodes[i..] {
            states.push([a, b]);
        }
    }
    let exact: Vec<Class> = states
        .iter()
        .map(|s| hull_class([frac(s[0], 800), frac(s[1], 800)], &physics))
        .collect();
    let um: Vec<[f64; 2]> = states.iter().map(|s| [s[0] as f64, s[1] as f64]).collect();
    // Off the nodes (negative control): interior on the field for both.
    let nudged = [[200.5, 600.25], [100.5, 300.25]];
    for (name, factor) in [("same.csv", 1.0), ("flipped.csv", -1.0)] {
        let field = exported_field(dir.path(), name, factor);
        let replies = controller_replies(&um, Some(&field));
        for ((at, want), reply) in um.iter().zip(&exact).zip(&replies) {
            let want = want.name();
            let (hull, authority) = hull_field_class(*at, &field);
            assert_eq!(hull, want, "{name}: hull --field at {at:?}");
            assert_eq!(
                reply["class"].as_str().unwrap(),
                want,
                "{name}: controller at {at:?}: {reply}"
            );
            assert_eq!(
                authority > 0.0,
                want == "interior",
                "{name} at {at:?}: authority {authority}"
            );
        }
        for (at, reply) in nudged.iter().zip(controller_replies(&nudged, Some(&field))) {
            let (hull, authority) = hull_field_class(*at, &field);
            assert_eq!(hull, "interior", "{name}: hull --field at {at:?}");
            assert!(authority > 0.0);
            assert_eq!(reply["class"], "interior", "{name}: controller at {at:?}");
            assert!(reply["authority_um_s"].as_f64().unwrap() > 0.0);
        }
    }
}

#[test]
fn the_issues_states_get_hulls_verdicts_from_the_controller() {
    // `hull --at 200um,600um --modes 5` says degenerate, (100, 300) boundary.
    let replies = controller_replies(&[[200.0, 600.0], [100.0, 300.0], [200.5, 600.25]], None);
    let hull = |at: &str| {
        let out = gridmap()
            .args(["hull", "--at", at, "--modes", "5", "--json"])
            .output()
            .unwrap();
        let v: Value = serde_json::from_slice(&out.stdout).unwrap();
        v["panels"][0]["class"].as_str().unwrap().to_string()
    };
    for (reply, at) in replies.iter().zip(["200um,600um", "100um,300um", "200.5um,600.25um"]) {
        assert_eq!(reply["class"].as_str().unwrap(), hull(at), "{at}: {reply}");
        let interior = reply["class"] == "interior";
        assert_eq!(reply["controllable"], interior);
        assert_eq!(reply["authority_um_s"].as_f64().unwrap() > 0.0, interior, "{reply}");
    }
    assert_eq!(replies[0]["class"], "degenerate");
    assert_eq!(replies[1]["class"], "boundary");
    assert_eq!(replies[2]["class"], "interior");
}
