//! DESIGN.md section 2, "Invariance": scaling coordinate i of every vector by A_i (any sign)
//! and each vector by a positive number (u E_{ac,u}) does not change where 0 lies relative to
//! the hull. The grid kernel works on the bare sines; here the physical velocity vectors
//! f_u(x) of eq. (12), built from random radii, contrast factors of either sign and per-mode
//! energies, go through the general classifier and must give the same map, cell for cell.
//! Negative control: flipping the sign of one mode's vector (not an allowed transformation)
//! must change the map.

mod common;
use common::{class_map, grid};
use glam::DVec2;
use gridmap::kernels::class::Class;
use gridmap::kernels::cpu::interior2d::classify_vectors;
use gridmap::physics::grid::{AxisTable, Grid};
use gridmap::physics::model::{ModeSet, Particle, Physics};
use gridmap::physics::units::Length;
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};

fn physical_map(g: &Grid, physics: &Physics, modes: &ModeSet, flip_mode: Option<usize>) -> Vec<u8> {
    let axis = AxisTable::new(g, modes);
    let p = g.points;
    let mut out = Vec::with_capacity((p * p) as usize);
    for k1 in 1..=p {
        for k2 in 1..=p {
            let (a, b) = (axis.row(k1), axis.row(k2));
            let vectors = modes.modes().iter().enumerate().map(|(j, &u)| {
                let f = physics.velocity(j, u, &[a[j], b[j]]);
                let sign = if flip_mode == Some(j) { -1.0 } else { 1.0 };
                DVec2::new(f[0], f[1]) * sign
            });
            out.push(classify_vectors(vectors) as u8);
        }
    }
    out
}

fn random_physics(rng: &mut StdRng, n_modes: usize) -> Physics {
    let radius = |rng: &mut StdRng| Length {
        mantissa: rng.random_range(100..10_000),
        exp10: -9,
    };
    let contrast = |rng: &mut StdRng| {
        let c: f64 = rng.random_range(0.01..1.0);
        if rng.random_bool(0.5) { -c } else { c }
    };
    Physics {
        height: Length::from_um(800),
        viscosity: rng.random_range(1e-4..1e-2),
        particles: (0..2)
            .map(|_| Particle {
                radius: radius(rng),
                contrast: contrast(rng),
            })
            .collect(),
        energy: (0..n_modes).map(|_| 10f64.powf(rng.random_range(-1.0..3.0))).collect(),
    }
}

#[test]
fn radii_contrast_and_energies_do_not_change_the_map() {
    let mut rng = StdRng::seed_from_u64(20261213);
    let g = grid("5um");
    for n in [3u32, 5, 8, 13, 20] {
        let modes = ModeSet::first(n).unwrap();
        let reference = class_map(&g, n);
        for trial in 0..4 {
            let physics = random_physics(&mut rng, n as usize);
            let map = physical_map(&g, &physics, &modes, None);
            let diff = map.iter().zip(&reference).filter(|(a, b)| a != b).count();
            assert_eq!(diff, 0, "N {n}, trial {trial}: {diff} cells differ under {physics:?}");
        }
    }
}

#[test]
fn negative_control_reversing_one_mode_changes_the_map() {
    let mut rng = StdRng::seed_from_u64(7);
    let g = grid("5um");
    let modes = ModeSet::first(5).unwrap();
    let reference = class_map(&g, 5);
    let physics = random_physics(&mut rng, 5);
    for j in 0..5 {
        let map = physical_map(&g, &physics, &modes, Some(j));
        let diff = map.iter().zip(&reference).filter(|(a, b)| a != b).count();
        assert!(diff > 100, "flipping mode {} changed only {diff} cells", j + 1);
        // Flipping a vector never touches the rank: degenerate cells stay degenerate.
        for (a, b) in map.iter().zip(&reference) {
            assert_eq!(*a == Class::Degenerate as u8, *b == Class::Degenerate as u8);
        }
    }
}
