//! Steering at the follow-up's size (issue 27): 60 particles, modes 1..600. With the control
//! step and the sub-steps from the physics (`steer::timing`, `Timing::AUTO`) a pair reaches
//! its target; with the old fixed 0.2 s step and 20 ms sub-steps the same pair does not (every
//! sub-step snaps the particles onto the played mode's nodes): the negative control.
#![allow(clippy::unwrap_used, reason = "a test: a failure is the message")]

use gridmap::physics::model::{ModeSet, Physics};
use gridmap::physics::sampling::{continuous_point, stream, sweep_radii_um};
use gridmap::physics::units::Length;
use gridmap::steer::Model;
use gridmap::steer::policy::{Controller, Policy};
use gridmap::steer::simulate::{Ending, Mixing, Noise, Setup, run};
use gridmap::steer::timing::Timing;

const P: usize = 60;
const N: u32 = 600;

fn model() -> Model {
    let radii: Vec<Length> = sweep_radii_um(1, P)
        .iter()
        .map(|r| Length::parse(&format!("{r:.9}um")).unwrap())
        .collect();
    let physics = Physics::new(
        gridmap::physics::model::defaults::height(),
        gridmap::physics::model::defaults::VISCOSITY,
        &radii,
        &[gridmap::physics::model::defaults::CONTRAST],
        &[gridmap::physics::model::defaults::ENERGY],
        N as usize,
    )
    .unwrap();
    Model::ideal(&physics, &ModeSet::first(N).unwrap())
}

/// A start (the sweep's continuous sample 0, kept off the middle node) and a target 2 um
/// from it per particle, toward the middle of its half: a short trip, so that the test stays
/// within seconds, that still takes thousands of pieces of hundreds of modes.
fn pair() -> (Vec<f64>, Vec<f64>) {
    let mut x = vec![0.0; P];
    continuous_point(1, P, 0, &mut x);
    let from: Vec<f64> = x.iter().map(|v| (v * 800.0).clamp(20.0, 780.0)).collect();
    let from: Vec<f64> = from
        .iter()
        .map(|&v| if (v - 400.0).abs() < 20.0 { v - 40.0 } else { v })
        .collect();
    let to = from
        .iter()
        .map(|&v| {
            let centre = if v < 400.0 { 200.0 } else { 600.0 };
            v + 2.0f64.copysign(centre - v)
        })
        .collect();
    (from, to)
}

fn steer(timing: Timing) -> gridmap::steer::simulate::Run {
    let model = model();
    let (from, to) = pair();
    let setup = Setup {
        timing,
        mixing: Mixing::Multiplex,
        tolerance_um: 0.5,
        timeout_s: 60.0,
        noise: Noise::default(),
    };
    let mut c = Controller::new(model.clone(), Policy::Lp, timing);
    let mut rng = stream(1, 0, P as u64, 0);
    run(&mut c, &model, &setup, &from, &to, &mut rng, false)
}

#[test]
fn sixty_particles_under_six_hundred_modes_reach_their_target_with_automatic_steps() {
    let r = steer(Timing::AUTO);
    assert!(
        r.reached,
        "{:?} after {} steps, error {} um",
        r.ending, r.control_steps, r.end_error_um
    );
    assert!(r.end_error_um <= 0.5);
    assert_eq!(r.steps_outside_rule, 0);
    // Automatic steps are far below the old 0.2 s where modes near 600 play.
    assert!(r.step_range_s.0 < 1e-2, "{:?}", r.step_range_s);
}

#[test]
fn the_old_fixed_step_does_not_reach_the_same_target() {
    let r = steer(Timing::fixed(0.2, 0.02));
    assert!(!r.reached, "reached in {} steps", r.control_steps);
    assert!(matches!(r.ending, Ending::Stuck | Ending::Timeout));
    assert!(r.steps_outside_rule > 0);
}

/// The controller's decisions along its own closed loop (the path `gridmap bench --suite
/// steer` times: start and target from `continuous_point` with seeds 11 and 12, 40 decisions
/// per objective, each step's sub-steps played by the multiplexer). A warm start once met a
/// pivot that disagreed with itself on freshly rebuilt factors there and rebuilt them forever
/// (the bench never ended); now it gives up and the decision starts cold.
#[test]
fn decisions_along_the_closed_loop_path_end() {
    use gridmap::physics::sampling::continuous_point;
    use gridmap::steer::policy::{Multiplexer, Objective};
    let physics = Physics::with_defaults(P, N as usize).unwrap();
    let model = Model::ideal(&physics, &ModeSet::first(N).unwrap());
    for objective in [Objective::Relaxed, Objective::Fastest, Objective::Coarse] {
        let mut c = Controller::new(model.clone(), Policy::Lp, Timing::AUTO).with_objective(objective);
        let (mut x, mut t) = (vec![0.0; P], vec![0.0; P]);
        continuous_point(11, P, 0, &mut x);
        continuous_point(12, P, 0, &mut t);
        let (mut xu, tu): (Vec<f64>, Vec<f64>) = (
            x.iter().map(|v| v * 800.0).collect(),
            t.iter().map(|v| v * 800.0).collect(),
        );
        let before = gridmap::steer::policy::distance(&xu, &tu);
        let mut mux = Multiplexer::new();
        for _ in 0..40 {
            let d = c.decide(&xu, &tu, None);
            assert!(d.weights.iter().all(|w| w.is_finite() && *w >= 0.0));
            let substeps = ((d.step_s / d.substep_s).round() as usize).max(1);
            for _ in 0..substeps {
                if let Some(j) = mux.next(&d.weights) {
                    model.flow(j, &mut xu, d.step_s / substeps as f64);
                }
            }
        }
        // Control: the decisions steer (the state came nearer its target).
        assert!(gridmap::steer::policy::distance(&xu, &tu) < before, "{objective:?}");
    }
}
