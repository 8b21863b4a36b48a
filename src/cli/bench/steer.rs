//! The steering suite: controller decisions (independent states and along a tracked path)
//! and a 1,000-trial study.

use super::*;

/// Steering on the CPU: the median time of one controller decision (lp, one thread: the margin
/// and the LP at a random state toward a random target, as `gridmap controller` answers a
/// request, without the JSON), and the wall time of a 1,000-trial p = 2 study on every thread.
pub(super) fn steer_bench(args: &BenchArgs) -> Result<Vec<Entry>, AppError> {
    use gridmap::physics::sampling::Positions;
    use gridmap::steer::Model;
    use gridmap::steer::policy::{Objective, Policy};
    use gridmap::steer::simulate::{Mixing, Noise, Setup};
    use gridmap::steer::timing::Timing;
    use gridmap::steer::trials::{Study, Targets, run_cell};
    let failed = |e: &dyn std::fmt::Display| AppError::Failed(format!("steering benchmark failed: {e}"));
    let mut entries = Vec::new();
    for (p, n, decisions) in [(2usize, 10u32, 2000usize), (60, 600, 40)] {
        entries.extend(decision_latency(p, n, decisions)?);
    }
    let physics = gridmap::physics::model::Physics::with_defaults(2, 5).map_err(|e| failed(&e))?;
    let model = Model::ideal(&physics, &ModeSet::first(5).map_err(|e| failed(&e))?);
    let study = Study {
        setup: Setup {
            timing: Timing::fixed(0.2, 0.02),
            mixing: Mixing::Multiplex,
            tolerance_um: 5.0,
            timeout_s: 600.0,
            noise: Noise::default(),
        },
        positions: Positions::Continuous,
        grid: Grid::new(Length::from_um(5), Length::from_um(800), 2).map_err(crate::cli::error::failed)?,
        targets: Targets::SameSide,
        seed: 1,
        objective: Objective::Relaxed,
        trials: 1000,
    };
    let auto = Study {
        setup: Setup {
            timing: Timing::AUTO,
            ..study.setup.clone()
        },
        ..study.clone()
    };
    let exact = Study {
        objective: Objective::Fastest,
        ..auto.clone()
    };
    for (what, study) in [
        ("0.2 s steps, 20 ms sub-steps", &study),
        ("auto steps", &auto),
        ("auto steps, --objective fastest", &exact),
    ] {
        let (t, cell) = time(args.repeat, || {
            run_cell(study, &model, &model, Policy::Lp, (0, 1000), &|_| {})
        });
        entries.push(Entry {
            engine: "cpu".into(),
            what: format!(
                "steering study, p=2, N=5, 1,000 trials, lp, {what}, {} threads (S = {:.3}, mean {:.0} steps, {} stuck)",
                rayon::current_num_threads(),
                cell.successes as f64 / 1000.0,
                cell.success_steps as f64 / cell.successes.max(1) as f64,
                cell.stuck
            ),
            seconds: t.as_secs_f64(),
            rate: 1000.0 / t.as_secs_f64(),
            unit: "trials",
        });
    }
    if !args.json {
        for e in &entries {
            say!("{}: {} ({:.3e} {}/s)", e.what, short_time(e.seconds), e.rate, e.unit);
        }
    }
    Ok(entries)
}

/// Controller decisions at p particles and N modes: `decisions` independent states (every
/// LP cold), the margin alone on the same states, and as many along a tracked path (each
/// state 0.5 um from the last toward the target, the LP starting from the last basis).
fn decision_latency(p: usize, n: u32, decisions: usize) -> Result<Vec<Entry>, AppError> {
    use gridmap::physics::sampling::continuous_point;
    use gridmap::steer::Model;
    use gridmap::steer::policy::{Controller, Objective, Policy};
    use gridmap::steer::timing::Timing;
    let failed = |e: &dyn std::fmt::Display| AppError::Failed(format!("steering benchmark failed: {e}"));
    let mut entries = Vec::new();
    let physics = gridmap::physics::model::Physics::with_defaults(p, n as usize).map_err(|e| failed(&e))?;
    let modes = ModeSet::first(n).map_err(|e| failed(&e))?;
    let mut c = Controller::new(Model::ideal(&physics, &modes), Policy::Lp, Timing::fixed(0.2, 0.02));
    // Independent random states (every LP starts cold), then a tracked path: each state
    // 0.5 um from the last along the line to the target, as a tracking loop sees them
    // (the LP starts from the last basis).
    let (mut x, mut t) = (vec![0.0; p], vec![0.0; p]);
    let mut velocities = vec![0.0; p * n as usize];
    let mut ws = gridmap::kernels::lp::interior_nd_certified::Workspace::new();
    let (mut cold, mut margin) = (Vec::new(), Vec::new());
    for k in 0..decisions as u64 {
        continuous_point(11, p, k, &mut x);
        continuous_point(12, p, k, &mut t);
        let (xu, tu): (Vec<f64>, Vec<f64>) = (
            x.iter().map(|v| v * 800.0).collect(),
            t.iter().map(|v| v * 800.0).collect(),
        );
        c.reset();
        let start = Instant::now();
        std::hint::black_box(c.decide(&xu, &tu, None));
        cold.push(start.elapsed());
        c.model.velocities(&xu, &mut velocities);
        let start = Instant::now();
        std::hint::black_box(gridmap::kernels::lp::interior_nd_certified::classify(
            &velocities,
            p,
            n as usize,
            gridmap::kernels::lp::interior_nd_certified::MarginMode::Verdict,
            false,
            &mut ws,
        ));
        margin.push(start.elapsed());
    }
    // The tracked path: the closed loop itself (automatic steps, noise off) from the first
    // start toward its target, each decision timed where the loop makes it.
    let mut path = |objective: Objective| {
        let mut c = Controller::new(c.model.clone(), Policy::Lp, Timing::AUTO).with_objective(objective);
        // The same decisions without the verdict (what a study's steps cost): the same
        // states in the same order, so the same warm bases.
        let mut bare = c.clone().with_verdicts(false);
        continuous_point(11, p, 0, &mut x);
        continuous_point(12, p, 0, &mut t);
        let (mut xu, tu): (Vec<f64>, Vec<f64>) = (
            x.iter().map(|v| v * 800.0).collect(),
            t.iter().map(|v| v * 800.0).collect(),
        );
        let (mut times, mut bare_times, mut pivots, mut warm_starts) = (Vec::new(), Vec::new(), 0usize, 0usize);
        let mut mux = gridmap::steer::policy::Multiplexer::new();
        for _ in 0..decisions {
            let start = Instant::now();
            let d = std::hint::black_box(c.decide(&xu, &tu, None));
            times.push(start.elapsed());
            let start = Instant::now();
            std::hint::black_box(bare.decide(&xu, &tu, None));
            bare_times.push(start.elapsed());
            let (k, warm) = c.last_lp();
            pivots += k;
            warm_starts += warm as usize;
            let substeps = ((d.step_s / d.substep_s).round() as usize).max(1);
            for _ in 0..substeps {
                if let Some(j) = mux.next(&d.weights) {
                    c.model.flow(j, &mut xu, d.step_s / substeps as f64);
                }
            }
        }
        (times, bare_times, pivots as f64 / decisions as f64, warm_starts)
    };
    let mut rows = vec![("controller decision, independent states (relaxed)".to_string(), cold)];
    for objective in [Objective::Relaxed, Objective::Fastest, Objective::Coarse] {
        let (times, bare_times, pivots, hits) = path(objective);
        rows.push((
            format!(
                "controller decision along its own closed-loop path, --objective {} (auto steps; {pivots:.1} pivots per decision, {hits} warm starts)",
                objective.name()
            ),
            times,
        ));
        rows.push((
            format!(
                "of which without the verdict (the LP and the step rule, as a study decides), --objective {}",
                objective.name()
            ),
            bare_times,
        ));
    }
    rows.push(("of which the margin (independent states)".to_string(), margin));
    for (what, v) in rows {
        let m = median(v).as_secs_f64();
        entries.push(Entry {
            engine: "cpu".into(),
            what: format!("{what}, p={p}, N={n}, lp, 1 thread (median of {decisions})"),
            seconds: m,
            rate: 1.0 / m,
            unit: "decisions",
        });
    }
    Ok(entries)
}
