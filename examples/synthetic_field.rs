//! Writes `out/example_field.csv`: a SYNTHETIC "measured" field for docs/fields.md "Your own
//! device", in the long layout a particle-tracking lab would produce (mode label as the frequency,
//! position, mean velocity of the reference particle per bin, and its spread).
//!
//! The profile is not measured: it is the ideal mode with a 30 % second harmonic out of phase,
//! a decay away from the wall at X = 0, and Gaussian scatter of 4 % of the mode's peak plus
//! 0.02 um/s, drawn from a fixed seed (the file is the same on every run).
//!
//!     cargo run --release --example synthetic_field [-- out/example_field.csv]

use rand::SeedableRng;
use rand::rngs::StdRng;
use rand_distr::{Distribution, Normal};
use std::fmt::Write;

fn main() -> std::io::Result<()> {
    let path = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "out/example_field.csv".into());
    let (height_um, bin_um, modes) = (800.0, 10.0, 8u32);
    // Half-wave resonances of an 800 um water channel: f_u = u c / (2 H), c = 1480 m/s.
    let frequency_mhz = |u: u32| u as f64 * 1480.0 / (2.0 * height_um * 1e-6) / 1e6;
    let mut rng = StdRng::seed_from_u64(2026);
    let mut text = String::from(
        "# SYNTHETIC example field (not measured): written by examples/synthetic_field.rs\n\
         # mean velocity of a 1 um reference particle per 10 um bin, and its standard deviation\n\
         # ideal modes with a 30 % out-of-phase second harmonic, a wall decay and 4 % scatter\n\
         mode,x (um),value (um/s),std (um/s)\n",
    );
    for u in 1..=modes {
        let peak = 1.5 * u as f64;
        let scatter = 0.04 * peak + 0.02;
        let noise = Normal::new(0.0, scatter).expect("a positive spread");
        let bins = (height_um / bin_um) as usize;
        for k in 0..=bins {
            let x = k as f64 * bin_um / height_um;
            let w = std::f64::consts::TAU * u as f64 * x;
            let v = peak * (-x / 0.6).exp() * (w.sin() + 0.3 * (2.0 * w + 1.0).sin());
            let measured = v + noise.sample(&mut rng);
            let _ = writeln!(
                text,
                "{:.3}MHz,{},{:.5},{:.5}",
                frequency_mhz(u),
                k as f64 * bin_um,
                measured,
                scatter
            );
        }
    }
    std::fs::write(&path, text)?;
    eprintln!("wrote {path}");
    Ok(())
}
