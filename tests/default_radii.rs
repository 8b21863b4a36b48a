//! One argument layer: every command that takes the physics defaults the radii the same way
//! (1 um, 2 um, then 1.5 um for every further particle), for any particle count, so a
//! command given no `--radii` never refuses radii the user did not type.

#![allow(
    clippy::unwrap_used,
    reason = "test code: its helpers and per-backend bodies are not #[test] functions"
)]

mod common;

use common::{gridmap_bin as gridmap, gridmap_json as json};

/// The main command's `A_i` (first mode) for `p` particles, without `--radii`.
fn map_coefficients(p: usize) -> Vec<f64> {
    let v = json(&["--particles", &p.to_string(), "--spacing", "200um", "--modes", "2"]);
    let particles = v["particles"].as_array().expect("particles in the map JSON");
    assert_eq!(particles.len(), p);
    particles
        .iter()
        .map(|q| q["coefficient_per_s"][0].as_f64().unwrap())
        .collect()
}

/// What eq. (4) over H gives for radius `a_um` under the defaults (0.17, 10 J/m^3,
/// 0.89 mPa s, 800 um), computed here from the formula.
fn expected(a_um: f64) -> f64 {
    let (a, h) = (a_um * 1e-6, 800e-6);
    std::f64::consts::PI * a * a * 0.17 * 10.0 / (2.0 * h * h * 0.89e-3)
}

#[test]
fn trajectory_with_four_or_five_particles_needs_no_radii() {
    for (p, from) in [(4, "1/6,1/6,1/3,1/5"), (5, "1/6,1/6,1/3,1/5,2/7")] {
        let v = json(&["trajectory", "--from", from, "--schedule", "1:until-settled"]);
        let a: Vec<f64> = v["coefficients_per_s"][0]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        assert_eq!(a.len(), p);
        assert_eq!(
            a,
            map_coefficients(p),
            "p = {p}: trajectory and map default radii differ"
        );
        for (i, r) in [1.0, 2.0, 1.5, 1.5, 1.5].iter().take(p).enumerate() {
            assert!(
                (a[i] - expected(*r)).abs() <= 1e-12 * expected(*r),
                "p = {p}, particle {i}: {}",
                a[i]
            );
        }
    }
}

#[test]
fn graph_with_three_particles_uses_the_same_defaults() {
    let v = json(&["graph", "--particles", "3", "--modes", "3"]);
    let a: Vec<f64> = v["coefficients_per_s"][0]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    assert_eq!(a, map_coefficients(3));
}

#[test]
fn a_contrast_list_of_the_wrong_length_names_contrast_not_radii() {
    let out = gridmap()
        .args([
            "trajectory",
            "--from",
            "1/6,1/6,1/3,1/5",
            "--schedule",
            "1:1s",
            "--contrast",
            "0.1,0.2",
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.starts_with("error: --contrast 0.1,0.2:"), "{err}");
    assert!(!err.contains("--radii"), "{err}");
    // Negative control: four radii for five particles is the user's mistake, and says so.
    let out = gridmap()
        .args([
            "trajectory",
            "--from",
            "1/6,1/6,1/3,1/5,2/7",
            "--schedule",
            "1:1s",
            "--radii",
            "1um,2um,1um,1um",
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.starts_with("error: --radii 1um,2um,1um,1um:"), "{err}");
}
