//! `gridmap.Controller` (the `controller` command's decisions, in-process), `gridmap.steer`
//! (one closed-loop run, `steer::simulate::run`) and `gridmap.trajectory` (a schedule of
//! modes: `analysis::trajectory` on the ideal field, `field::dynamics` on a tabulated one).

use crate::edge::{Device, Duration, Len, Lens, Numbers, bad, choice, field_error, report, value_error};
use crate::field::{PyField, field_of};
use gridmap::field::particle_scale;
use gridmap::physics::dynamics::{Hold, SETTLE_TOL, Step};
use gridmap::physics::equilibria::Fraction;
use gridmap::physics::model::{MAX_MODE, ModeSet, Physics};
use gridmap::physics::sampling::stream;
use gridmap::physics::units::Length;
use gridmap::steer::Model;
use gridmap::steer::policy::{Controller, Multiplexer, Objective, Policy};
use gridmap::steer::simulate::{Mixing, Noise, Setup, run};
use gridmap::steer::timing::Timing;
use gridmap::steer::trials::stream_tag;
use numpy::ndarray::Array2;
use numpy::prelude::*;
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use std::collections::BTreeMap;

/// The physics and the model for `p` particles under modes `1..=n` on `field`.
fn model(
    device: &Device,
    height: &Len,
    field: &gridmap::field::Field,
    p: usize,
    n: u32,
) -> PyResult<(Physics, Model, ModeSet)> {
    let modes = ModeSet::first(n).map_err(|e| bad("modes", n, e))?;
    let physics = device.physics(height.length("height")?, p, modes.len())?;
    let model = Model::new(field, &physics, &modes).map_err(|e| field_error(field, e))?;
    Ok((physics, model, modes))
}

/// Positions from a list, a tuple or a 1-D array, um, into `out` (reused: no allocation
/// per decision).
fn positions_into(obj: &Bound<'_, PyAny>, out: &mut Vec<f64>) -> PyResult<()> {
    out.clear();
    if let Ok(list) = obj.cast::<PyList>() {
        for x in list.iter() {
            out.push(x.extract::<f64>()?);
        }
        return Ok(());
    }
    if let Ok(a) = obj.cast::<PyArray1<f64>>() {
        out.extend(a.readonly().as_array().iter());
        return Ok(());
    }
    out.extend(obj.extract::<Vec<f64>>()?);
    Ok(())
}

/// The closed-loop controller of `gridmap controller`, in-process: one decision per call.
#[pyclass(module = "gridmap._gridmap", name = "Controller")]
pub struct PyController {
    model: Model,
    policy: Policy,
    objective: Objective,
    timing: Timing,
    /// One controller (and multiplexer) per mode count asked for, as the command's server.
    per_n: BTreeMap<usize, (Controller, Multiplexer)>,
    seen: Vec<f64>,
    target: Vec<f64>,
}

#[pymethods]
impl PyController {
    #[new]
    #[pyo3(signature = (modes=5, particles=2, field=None, policy="lp", step=Duration::Text("auto".into()), height=Len::Um(800.0), radii=None, contrast=None, energy=None, viscosity=None, objective="relaxed"))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        modes: u32,
        particles: usize,
        field: Option<PyRef<'_, PyField>>,
        policy: &str,
        step: Duration,
        height: Len,
        radii: Option<Lens>,
        contrast: Option<Numbers>,
        energy: Option<Numbers>,
        viscosity: Option<crate::edge::Viscosity>,
        objective: &str,
    ) -> PyResult<PyController> {
        if particles == 0 || particles > 256 {
            return Err(bad("particles", particles, "must lie in 1..256"));
        }
        let policy = choice::<Policy>("policy", policy)?;
        let objective = choice::<Objective>("objective", objective)?;
        let field = field_of(field.as_deref());
        let (_, model, _) = model(
            &Device::new(radii, contrast, energy, viscosity),
            &height,
            &field,
            particles,
            modes,
        )?;
        Ok(PyController {
            model,
            policy,
            objective,
            timing: Timing {
                step_s: step.seconds_or_auto("step")?,
                substep_s: None,
            },
            per_n: BTreeMap::new(),
            seen: Vec::new(),
            target: Vec::new(),
        })
    }

    /// The decision for one step from the tracked positions toward the targets (um): the
    /// fields of the `controller` command's reply (`mode` from the duty-cycle multiplexer,
    /// `weights`, `speed_um_s`, `margin`, `margin_is_bound`, `class`, `controllable`,
    /// `authority_um_s`, `rule`, `step_s`, `substep_s`).
    /// `modes` uses only the first k modes, `policy` overrides the controller's for this call.
    #[pyo3(signature = (positions_um, targets_um, modes=None, policy=None))]
    fn decide<'py>(
        &mut self,
        py: Python<'py>,
        positions_um: &Bound<'py, PyAny>,
        targets_um: &Bound<'py, PyAny>,
        modes: Option<u32>,
        policy: Option<&str>,
    ) -> PyResult<Bound<'py, PyDict>> {
        positions_into(positions_um, &mut self.seen)?;
        positions_into(targets_um, &mut self.target)?;
        let p = self.model.particles();
        let h = self.model.height_um();
        for (name, v) in [("positions_um", &self.seen), ("targets_um", &self.target)] {
            if v.len() != p {
                return Err(value_error(format!(
                    "{name} has {} values; the controller steers {p} particles",
                    v.len()
                )));
            }
            if let Some(x) = v.iter().find(|x| !(x.is_finite() && **x >= 0.0 && **x <= h)) {
                return Err(value_error(format!(
                    "{name} holds {x}, not a position inside the channel (0..{h} um)"
                )));
            }
        }
        let all = self.model.modes().len();
        let n = match modes {
            None => all,
            Some(k) if k >= 1 && k as usize <= all => k as usize,
            Some(k) => return Err(bad("modes", k, format!("the controller holds modes 1..{all}"))),
        };
        let policy = policy.map(|s| choice::<Policy>("policy", s)).transpose()?;
        let (model, default, timing, objective) = (&self.model, self.policy, self.timing, self.objective);
        let (controller, mux) = self.per_n.entry(n).or_insert_with(|| {
            (
                Controller::new(model.first(n), default, timing).with_objective(objective),
                Multiplexer::new(),
            )
        });
        let d = controller.decide(&self.seen, &self.target, policy);
        let mode = mux.next(&d.weights).map(|j| controller.model.modes()[j]);
        use pyo3::intern;
        let out = PyDict::new(py);
        out.set_item(intern!(py, "mode"), mode)?;
        out.set_item(intern!(py, "weights"), PyList::new(py, &d.weights)?)?;
        out.set_item(intern!(py, "speed_um_s"), d.speed_um_s)?;
        out.set_item(intern!(py, "margin"), d.margin.is_finite().then_some(d.margin))?;
        out.set_item(intern!(py, "margin_is_bound"), d.margin_is_bound)?;
        out.set_item(intern!(py, "class"), d.class.map(|c| c.name()))?;
        out.set_item(intern!(py, "controllable"), d.controllable)?;
        out.set_item(intern!(py, "authority_um_s"), d.authority_um_s)?;
        out.set_item(intern!(py, "rule"), rule_name(py, d.rule))?;
        out.set_item(intern!(py, "step_s"), d.step_s)?;
        out.set_item(intern!(py, "substep_s"), d.substep_s)?;
        Ok(out)
    }

    /// Forgets the multiplexers' duty cycles and the LPs' warm bases (a fresh controller).
    fn reset(&mut self) {
        self.per_n.clear();
    }

    #[getter]
    fn modes(&self) -> Vec<u32> {
        self.model.modes().to_vec()
    }

    #[getter]
    fn particles(&self) -> usize {
        self.model.particles()
    }

    #[getter]
    fn policy(&self) -> &'static str {
        self.policy.name()
    }
}

/// The rule's name in its serde form (kebab-case), as the command's replies carry it.
fn rule_name(py: Python<'_>, r: gridmap::steer::policy::Rule) -> &Bound<'_, pyo3::types::PyString> {
    use gridmap::steer::policy::Rule;
    use pyo3::intern;
    match r {
        Rule::Exact => intern!(py, "exact"),
        Rule::Relaxed => intern!(py, "relaxed"),
        Rule::BestAngle => intern!(py, "best-angle"),
        Rule::Greedy => intern!(py, "greedy"),
        Rule::Stuck => intern!(py, "stuck"),
        Rule::Arrived => intern!(py, "arrived"),
    }
}

/// The result of `gridmap.steer`: the path over time and the run's report.
#[pyclass(module = "gridmap._gridmap", name = "SteerResult", frozen)]
pub struct SteerResult {
    /// Times (K + 1,), s: the start of each control step, then the end of the run.
    #[pyo3(get)]
    t_s: Py<PyArray1<f64>>,
    /// True positions (K + 1, p), um, at those times.
    #[pyo3(get)]
    x_um: Py<PyArray2<f64>>,
    /// What the controller saw at each step (K, p), um.
    #[pyo3(get)]
    seen_um: Py<PyArray2<f64>>,
    /// The weights decided at each step (K, N).
    #[pyo3(get)]
    weights: Py<PyArray2<f64>>,
    /// The command line's `steer --json` report of the run (reached, ending, time_s, ...).
    #[pyo3(get)]
    report: Py<PyAny>,
    /// The modes played in order as (mode, seconds), silence left out.
    #[pyo3(get)]
    schedule: Vec<(u32, f64)>,
    #[pyo3(get)]
    reached: bool,
}

#[pymethods]
impl SteerResult {
    fn __repr__(&self, py: Python<'_>) -> String {
        let t = self.t_s.bind(py).readonly();
        format!(
            "SteerResult(reached={}, steps={}, time_s={:?})",
            self.reached,
            t.len().saturating_sub(1),
            t.as_array().last()
        )
    }
}

fn matrix<'py>(py: Python<'py>, rows: &[Vec<f64>], width: usize) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let flat: Vec<f64> = rows.iter().flatten().copied().collect();
    let a = Array2::from_shape_vec((rows.len(), width), flat).map_err(crate::edge::runtime_error)?;
    Ok(a.into_pyarray(py))
}

/// One closed-loop run from `start_um` to `target_um` (the command line's `gridmap steer`).
#[pyfunction]
#[pyo3(signature = (start_um, target_um, modes=5, policy="lp", step=Duration::Text("auto".into()), substep=Duration::Text("auto".into()), mixing="multiplex", tolerance=Len::Um(5.0), timeout=Duration::S(600.0), brownian=false, temperature=298.0, tracking_noise=Len::Um(0.0), seed=1, field=None, plant_field=None, height=Len::Um(800.0), radii=None, contrast=None, energy=None, viscosity=None, objective="relaxed"))]
#[allow(clippy::too_many_arguments)]
pub fn steer(
    py: Python<'_>,
    start_um: Vec<f64>,
    target_um: Vec<f64>,
    modes: u32,
    policy: &str,
    step: Duration,
    substep: Duration,
    mixing: &str,
    tolerance: Len,
    timeout: Duration,
    brownian: bool,
    temperature: f64,
    tracking_noise: Len,
    seed: u64,
    field: Option<PyRef<'_, PyField>>,
    plant_field: Option<PyRef<'_, PyField>>,
    height: Len,
    radii: Option<Lens>,
    contrast: Option<Numbers>,
    energy: Option<Numbers>,
    viscosity: Option<crate::edge::Viscosity>,
    objective: &str,
) -> PyResult<SteerResult> {
    let policy = choice::<Policy>("policy", policy)?;
    let mixing = choice::<Mixing>("mixing", mixing)?;
    let objective = choice::<Objective>("objective", objective)?;
    let p = start_um.len();
    if target_um.len() != p {
        return Err(bad(
            "target_um",
            format!("{target_um:?}"),
            format!("has {} coordinates, start_um has {p}", target_um.len()),
        ));
    }
    let h = height.um("height")?;
    for (name, v) in [("start_um", &start_um), ("target_um", &target_um)] {
        if let Some(x) = v.iter().find(|x| !(x.is_finite() && **x > 0.0 && **x < h)) {
            return Err(bad(
                name,
                x,
                format!("is not a position strictly inside the channel (0..{h} um)"),
            ));
        }
    }
    let device = Device::new(radii, contrast, energy, viscosity);
    let field = field_of(field.as_deref());
    let (physics, model, _) = model(&device, &height, &field, p, modes)?;
    let plant = match plant_field.as_deref() {
        None => model.clone(),
        Some(f) => Model::new(&f.field(), &physics, &ModeSet::first(modes).map_err(value_error)?)
            .map_err(|e| field_error(&f.field(), e))?,
    };
    let (step_s, substep_s, timeout_s) = (
        step.seconds_or_auto("step")?,
        substep.seconds_or_auto("substep")?,
        timeout.seconds("timeout")?,
    );
    if let (Some(step_s), Some(substep_s)) = (step_s, substep_s)
        && substep_s > step_s
    {
        return Err(bad(
            "substep",
            substep_s,
            format!("is longer than the control step ({step_s} s)"),
        ));
    }
    if let Some(step_s) = step_s {
        if step_s > timeout_s {
            return Err(bad(
                "timeout",
                timeout_s,
                format!("is shorter than one control step ({step_s} s)"),
            ));
        }
        if timeout_s / step_s > 1e7 {
            return Err(bad(
                "timeout",
                timeout_s,
                format!("is {:.0} control steps of {step_s} s; at most 10^7", timeout_s / step_s),
            ));
        }
    }
    if !(temperature > 0.0 && temperature < 1e4) {
        return Err(bad(
            "temperature",
            temperature,
            "a temperature must be above 0 K (and below 10^4 K)",
        ));
    }
    let diffusion = if brownian {
        physics
            .particles
            .iter()
            .map(|q| gridmap::steer::diffusion_um2_s(temperature, physics.viscosity, q.radius.micrometers()))
            .collect()
    } else {
        Vec::new()
    };
    let timing = Timing { step_s, substep_s };
    let setup = Setup {
        timing,
        mixing,
        tolerance_um: tolerance.um("tolerance")?,
        timeout_s,
        noise: Noise {
            diffusion_um2_s: diffusion,
            tracking_um: tracking_noise.um("tracking_noise")?,
        },
    };
    let mut controller = Controller::new(model.clone(), policy, timing).with_objective(objective);
    let mut rng = stream(seed, stream_tag::NOISE, p as u64, 0);
    let r = py.detach(|| run(&mut controller, &plant, &setup, &start_um, &target_um, &mut rng, true));
    let mut t: Vec<f64> = r.steps.iter().map(|s| s.t_s).collect();
    t.push(r.time_s);
    let mut x: Vec<Vec<f64>> = r.steps.iter().map(|s| s.x_um.clone()).collect();
    x.push(r.end_um.clone());
    let seen: Vec<Vec<f64>> = r.steps.iter().map(|s| s.seen_um.clone()).collect();
    let weights: Vec<Vec<f64>> = r.steps.iter().map(|s| s.decision.weights.clone()).collect();
    // The command line's `steer --json` report: these keys, then the run's own (flattened).
    let replay = r
        .schedule()
        .iter()
        .map(|(u, t)| format!("{u}:{t:e}s"))
        .collect::<Vec<_>>()
        .join(",");
    let mut rep = serde_json::json!({
        "policy": policy,
        "modes": modes,
        "mixing": mixing,
        // As the command line's report: the given duration in seconds as text, or "auto".
        "step": step_s.map_or("auto".to_string(), |v| v.to_string()),
        "substep": substep_s.map_or("auto".to_string(), |v| v.to_string()),
        "objective": objective,
        "tolerance_um": setup.tolerance_um,
        "brownian": brownian,
        "tracking_noise_um": setup.noise.tracking_um,
        "seed": seed,
        "steps": r.steps.len(),
        "schedule": r.schedule(),
        "replay": replay,
        "unreachable": plant.obstacles(&start_um, &target_um),
    });
    if let (Some(top), serde_json::Value::Object(run)) = (
        rep.as_object_mut(),
        serde_json::to_value(&r).map_err(crate::edge::runtime_error)?,
    ) {
        top.extend(run);
    }
    Ok(SteerResult {
        t_s: PyArray1::from_vec(py, t).unbind(),
        x_um: matrix(py, &x, p)?.unbind(),
        seen_um: matrix(py, &seen, p)?.unbind(),
        weights: matrix(py, &weights, modes as usize)?.unbind(),
        report: crate::edge::to_py(py, &rep)?,
        schedule: r.schedule(),
        reached: r.reached,
    })
}

/// One step of a schedule: `(mode, seconds)`, `(mode, "2.5s")` or `(mode, "until-settled")`.
#[derive(FromPyObject)]
pub enum HoldArg {
    S(f64),
    Text(String),
}

fn parse_schedule(steps: Vec<(u32, HoldArg)>) -> PyResult<Vec<Step>> {
    if steps.is_empty() {
        return Err(bad("schedule", "[]", "needs at least one (mode, duration) step"));
    }
    steps
        .into_iter()
        .map(|(mode, hold)| {
            if mode == 0 || mode > MAX_MODE {
                return Err(bad("schedule", mode, format!("modes run from 1 to {MAX_MODE}")));
            }
            let hold = match hold {
                HoldArg::Text(t) if t == "until-settled" || t == "settle" => Hold::UntilSettled,
                HoldArg::Text(t) => Hold::For(Duration::Text(t).seconds("schedule")?),
                HoldArg::S(v) if v >= 0.0 && v.is_finite() => Hold::For(v),
                HoldArg::S(v) => {
                    return Err(bad(
                        "schedule",
                        v,
                        "a duration must be a non-negative number of seconds",
                    ));
                }
            };
            Ok(Step { mode, hold })
        })
        .collect()
}

/// The exact scaled position of `x` um in the channel of height `h`.
fn fraction(x: f64, h: &Length) -> PyResult<Fraction> {
    let l = Len::Um(x).length("start_um")?;
    match l.ratio(h) {
        Some((n, d)) if n > 0 && n < d && d <= i64::MAX as u128 => Ok(Fraction::new(n as i64, d as i64)),
        _ => Err(bad(
            "start_um",
            x,
            format!("is not a position strictly inside the channel (height {h})"),
        )),
    }
}

/// The result of `gridmap.trajectory`: positions over time.
#[pyclass(module = "gridmap._gridmap", name = "TrajectoryResult", frozen)]
pub struct TrajectoryResult {
    /// Times (T,), s.
    #[pyo3(get)]
    t_s: Py<PyArray1<f64>>,
    /// Positions (T, p), um.
    #[pyo3(get)]
    x_um: Py<PyArray2<f64>>,
    /// The mode playing at each sample (T,).
    #[pyo3(get)]
    mode: Py<PyArray1<u32>>,
    /// The command line's `trajectory --json` report of the run (ideal field; on a
    /// tabulated field its steps).
    #[pyo3(get)]
    report: Py<PyAny>,
}

/// The motion of the particles from `start_um` under a schedule of modes (the command line's
/// `gridmap trajectory`), sampled `samples` times per step.
#[pyfunction]
#[pyo3(signature = (start_um, schedule, samples=400, field=None, height=Len::Um(800.0), radii=None, contrast=None, energy=None, viscosity=None))]
#[allow(clippy::too_many_arguments)]
pub fn trajectory(
    py: Python<'_>,
    start_um: Vec<f64>,
    schedule: Vec<(u32, HoldArg)>,
    samples: usize,
    field: Option<PyRef<'_, PyField>>,
    height: Len,
    radii: Option<Lens>,
    contrast: Option<Numbers>,
    energy: Option<Numbers>,
    viscosity: Option<crate::edge::Viscosity>,
) -> PyResult<TrajectoryResult> {
    if !(2..=100_000).contains(&samples) {
        return Err(bad("samples", samples, "must lie in 2..100000"));
    }
    let steps = parse_schedule(schedule)?;
    let p = start_um.len();
    if p == 0 {
        return Err(bad("start_um", "[]", "needs at least one coordinate"));
    }
    let hl = height.length("height")?;
    let h = hl.micrometers();
    let start: Vec<Fraction> = start_um.iter().map(|&x| fraction(x, &hl)).collect::<PyResult<_>>()?;
    let max_mode = steps.iter().map(|s| s.mode).max().unwrap_or(1);
    let device = Device::new(radii, contrast, energy, viscosity);
    let physics = device.physics(hl, p, max_mode as usize)?;
    if let Some(q) = physics.particles.iter().find(|q| q.contrast < 0.0) {
        return Err(bad(
            "contrast",
            q.contrast,
            "a negative contrast factor sends particles to the pressure antinodes; trajectories assume positive ones",
        ));
    }
    let (mut t, mut x, mut m) = (Vec::new(), Vec::new(), Vec::new());
    let field = field_of(field.as_deref());
    let rep = match field.tabulated() {
        None => {
            let tr = py.detach(|| {
                gridmap::analysis::trajectory::Trajectories::simulate(&[start], &[steps], &physics, max_mode)
            });
            for seg in &tr.runs[0].segments {
                for (time, state) in gridmap::analysis::trajectory::sample(seg, samples) {
                    t.push(time);
                    x.push(state.iter().map(|v| v * h).collect::<Vec<f64>>());
                    m.push(seg.mode);
                }
            }
            report(py, &tr.report())?
        }
        Some(table) => {
            let scales: Vec<f64> = (0..p)
                .map(|i| particle_scale(&physics, i, table.reference_radius_um))
                .collect();
            let from: Vec<f64> = start
                .iter()
                .map(|&f| gridmap::physics::equilibria::to_f64(f) * h)
                .collect();
            let run = gridmap::field::dynamics::simulate(table, &scales, &from, &steps, SETTLE_TOL * h)
                .map_err(|e| field_error(&field, e))?;
            for s in &run {
                let k = if s.t1_s > s.t0_s { samples } else { 1 };
                for j in 0..k {
                    let time = if k == 1 {
                        s.t0_s
                    } else {
                        s.t0_s + (s.t1_s - s.t0_s) * j as f64 / (k - 1) as f64
                    };
                    t.push(time);
                    x.push(s.state_at(table, &scales, time));
                    m.push(s.mode);
                }
            }
            report(py, &run)?
        }
    };
    Ok(TrajectoryResult {
        t_s: PyArray1::from_vec(py, t).unbind(),
        x_um: matrix(py, &x, p)?.unbind(),
        mode: PyArray1::from_vec(py, m).unbind(),
        report: rep,
    })
}
