//! The package's edge: Python values in (lengths, durations, ranges, names), Python exceptions
//! out, the library's words for options turned into this package's keyword arguments, and the
//! progress callback. Nothing here computes what the library computes.

use gridmap::choice::Choice;
use gridmap::field::{Field, FieldError};
use gridmap::physics::grid::{Grid, GridError};
use gridmap::physics::model::{ModeSet, Physics, PhysicsError, Quantity, defaults};
use gridmap::physics::units::{Length, parse_with_units};
use pyo3::exceptions::{PyFileNotFoundError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use std::sync::Mutex;
use std::sync::atomic::{AtomicU64, Ordering};

/// A library message in this package's words: each of the library's names for an option
/// (`gridmap::wording`) becomes the keyword argument that sets it (the command line's
/// `cli::error::flagged` does the same with its flags). Applied once, where errors are raised.
pub fn keyworded(text: &str) -> String {
    use gridmap::wording::*;
    let words: [(&str, &str); 9] = [
        (CPU_BACKEND, "backend=\"cpu\""),
        (GPU_BACKEND, "backend=\"gpu\""),
        (ADAPTER_FILTER, "adapter="),
        (FIELD_UNITS, "units="),
        (FIELD_OUTSIDE, "outside="),
        (CHANNEL_HEIGHT, "height="),
        (SWITCHING, "switching edges (switching=True)"),
        (QUICK, "quick=True"),
        (SWEEP_PART, "a part of a sharded sweep (shard=)"),
    ];
    words.iter().fold(text.to_string(), |t, (w, k)| t.replace(w, k))
}

pub fn value_error(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(keyworded(&e.to_string()))
}

pub fn runtime_error(e: impl std::fmt::Display) -> PyErr {
    PyRuntimeError::new_err(keyworded(&e.to_string()))
}

pub fn file_not_found(e: impl std::fmt::Display) -> PyErr {
    PyFileNotFoundError::new_err(keyworded(&e.to_string()))
}

/// `keyword=value: why`, the one shape of this package's argument errors.
pub fn bad(keyword: &str, value: impl std::fmt::Display, why: impl std::fmt::Display) -> PyErr {
    value_error(format!("{keyword}={value}: {why}"))
}

/// A named choice (`"strict"`, `"cpu"`, `"lp"`), parsed by the library's `FromStr`.
pub fn choice<T: Choice + std::str::FromStr>(keyword: &str, text: &str) -> PyResult<T>
where
    T::Err: std::fmt::Display,
{
    text.parse::<T>().map_err(|e| bad(keyword, format!("{text:?}"), e))
}

/// A length: a number in micrometres or a string with its unit (`"5um"`, `"0.8mm"`).
#[derive(FromPyObject, Clone, Debug)]
pub enum Len {
    Um(f64),
    Text(String),
}

impl Len {
    pub fn length(&self, keyword: &str) -> PyResult<Length> {
        match self {
            Len::Text(t) => Length::parse(t).map_err(|e| bad(keyword, format!("{t:?}"), e)),
            Len::Um(v) if !v.is_finite() => Err(bad(keyword, v, "a length must be a finite number of micrometres")),
            // Rust prints the shortest decimal that reads back as this f64: exact.
            Len::Um(v) => Length::parse(&format!("{v}um")).map_err(|e| bad(keyword, v, e)),
        }
    }

    pub fn um(&self, keyword: &str) -> PyResult<f64> {
        self.length(keyword).map(|l| l.micrometers())
    }
}

/// A duration: a number of seconds or a string with its unit (`"0.2s"`, `"20ms"`).
#[derive(FromPyObject, Clone, Debug)]
pub enum Duration {
    S(f64),
    Text(String),
}

pub const DURATION_UNITS: [(&str, f64); 5] = [("s", 1.0), ("ms", 1e-3), ("us", 1e-6), ("min", 60.0), ("h", 3600.0)];

impl Duration {
    /// Seconds, positive.
    /// `None` for `"auto"` (from the physics, `steer::timing`), else the duration.
    pub fn seconds_or_auto(&self, keyword: &str) -> PyResult<Option<f64>> {
        match self {
            Duration::Text(t) if t.trim().eq_ignore_ascii_case("auto") => Ok(None),
            _ => self.seconds(keyword).map(Some),
        }
    }

    pub fn seconds(&self, keyword: &str) -> PyResult<f64> {
        let v = match self {
            Duration::S(v) => *v,
            Duration::Text(t) => {
                parse_with_units(t, "s", &DURATION_UNITS).map_err(|e| bad(keyword, format!("{t:?}"), e))?
            }
        };
        if !(v > 0.0 && v.is_finite()) {
            return Err(bad(keyword, v, "a duration must be a positive number of seconds"));
        }
        Ok(v)
    }
}

/// A count or an inclusive range: `5`, `(2, 10)` or `"2-10"`.
#[derive(FromPyObject, Clone, Debug)]
pub enum Range {
    One(u32),
    Pair((u32, u32)),
    Text(String),
}

impl Range {
    pub fn bounds(&self, keyword: &str, lo: u32, hi: u32) -> PyResult<(u32, u32)> {
        let (a, b) = match self {
            Range::One(v) => (*v, *v),
            Range::Pair(p) => *p,
            Range::Text(t) => {
                let parse = |s: &str| {
                    s.trim()
                        .parse::<u32>()
                        .map_err(|_| bad(keyword, format!("{t:?}"), "not N or FROM-TO"))
                };
                match t.split_once('-') {
                    Some((x, y)) => (parse(x)?, parse(y)?),
                    None => {
                        let v = parse(t)?;
                        (v, v)
                    }
                }
            }
        };
        if a > b {
            return Err(bad(keyword, format!("({a}, {b})"), "the range runs backwards"));
        }
        if a < lo || b > hi {
            return Err(bad(keyword, format!("({a}, {b})"), format!("must lie in {lo}..{hi}")));
        }
        Ok((a, b))
    }
}

/// Modes: `N` for modes `1..=N`, or a list of mode numbers.
#[derive(FromPyObject, Clone, Debug)]
pub enum Modes {
    First(u32),
    List(Vec<u32>),
}

impl Modes {
    pub fn set(&self) -> PyResult<ModeSet> {
        match self {
            Modes::First(n) => ModeSet::first(*n).map_err(|e| bad("modes", n, e)),
            Modes::List(v) => ModeSet::from_modes(v.clone()).map_err(|e| bad("modes", format!("{v:?}"), e)),
        }
    }
}

/// A number or one number per particle (or mode).
#[derive(FromPyObject, Clone, Debug)]
pub enum Numbers {
    One(f64),
    Many(Vec<f64>),
}

impl Numbers {
    fn values(&self) -> Vec<f64> {
        match self {
            Numbers::One(v) => vec![*v],
            Numbers::Many(v) => v.clone(),
        }
    }
}

/// A dynamic viscosity: a number in Pa s, or a string with its unit (`"0.89mPa.s"`, `"1cP"`).
#[derive(FromPyObject, Clone, Debug)]
pub enum Viscosity {
    PaS(f64),
    Text(String),
}

/// The command line's viscosity units (`cli::args::viscosity`).
pub const VISCOSITY_UNITS: [(&str, f64); 4] = [("Pas", 1.0), ("mPas", 1e-3), ("cP", 1e-3), ("P", 0.1)];

impl Viscosity {
    pub fn pa_s(&self) -> PyResult<f64> {
        let v = match self {
            Viscosity::PaS(v) => *v,
            Viscosity::Text(t) => {
                parse_with_units(t, "Pa s", &VISCOSITY_UNITS).map_err(|e| bad("viscosity", format!("{t:?}"), e))?
            }
        };
        if !(v > 0.0 && v.is_finite()) {
            return Err(bad("viscosity", v, "viscosity must be positive"));
        }
        Ok(v)
    }

    /// The default viscosity as the command line reads its default text
    /// (`defaults::VISCOSITY_TEXT`), so that both fronts compute with the same bits.
    pub fn default_pa_s() -> f64 {
        parse_with_units(defaults::VISCOSITY_TEXT, "Pa s", &VISCOSITY_UNITS).unwrap_or(defaults::VISCOSITY)
    }

    pub fn or_default(v: Option<&Viscosity>) -> PyResult<f64> {
        v.map_or(Ok(Viscosity::default_pa_s()), Viscosity::pa_s)
    }
}

/// Lengths, one per particle.
#[derive(FromPyObject, Clone, Debug)]
pub enum Lens {
    Many(Vec<Len>),
    Text(String),
}

/// The device's parameters as given (`None`: the library's defaults).
#[derive(Clone, Debug, Default)]
pub struct Device {
    pub radii: Option<Lens>,
    pub contrast: Option<Numbers>,
    pub energy: Option<Numbers>,
    pub viscosity: Option<Viscosity>,
}

impl Device {
    pub fn new(
        radii: Option<Lens>,
        contrast: Option<Numbers>,
        energy: Option<Numbers>,
        viscosity: Option<Viscosity>,
    ) -> Device {
        Device {
            radii,
            contrast,
            energy,
            viscosity,
        }
    }

    /// The radii as given, or the defaults for `particles` (as the command line's).
    pub fn radii(&self, particles: usize) -> PyResult<Vec<Length>> {
        match &self.radii {
            None => Ok(defaults::radii(particles)),
            Some(Lens::Many(v)) => v.iter().map(|l| l.length("radii")).collect(),
            Some(Lens::Text(t)) => t
                .split(',')
                .map(|s| Len::Text(s.trim().to_string()).length("radii"))
                .collect(),
        }
    }

    /// The device of eq. (4) for `particles` particles under `modes` modes.
    pub fn physics(&self, height: Length, particles: usize, modes: usize) -> PyResult<Physics> {
        let radii = self.radii(particles)?;
        let contrast = self.contrast.as_ref().map_or(vec![defaults::CONTRAST], Numbers::values);
        let energy = self.energy.as_ref().map_or(vec![defaults::ENERGY], Numbers::values);
        let viscosity = Viscosity::or_default(self.viscosity.as_ref())?;
        if radii.len() != particles {
            return Err(self.physics_error(PhysicsError::RadiusCount {
                particles,
                given: radii.len(),
            }));
        }
        Physics::new(height, viscosity, &radii, &contrast, &energy, modes).map_err(|e| self.physics_error(e))
    }

    fn physics_error(&self, e: PhysicsError) -> PyErr {
        let shown = |v: &Option<Numbers>| {
            v.as_ref()
                .map_or("(the default)".to_string(), |n| format!("{:?}", n.values()))
        };
        let radii = match &self.radii {
            None => "(the default radii)".to_string(),
            Some(Lens::Text(t)) => format!("{t:?}"),
            Some(Lens::Many(v)) => format!("{v:?}"),
        };
        let viscosity = self
            .viscosity
            .as_ref()
            .map_or("(the default)".to_string(), |v| format!("{v:?}"));
        match e {
            PhysicsError::RadiusCount { .. } | PhysicsError::RadiusNotPositive(_) => bad("radii", radii, e),
            PhysicsError::ContrastCount { .. } | PhysicsError::ContrastZero => {
                bad("contrast", shown(&self.contrast), e)
            }
            PhysicsError::EnergyCount { .. } | PhysicsError::EnergyNotPositive(_) => {
                bad("energy", shown(&self.energy), e)
            }
            PhysicsError::ViscosityNotPositive(_) => bad("viscosity", viscosity, e),
            PhysicsError::OutOfRange { quantity, .. } => match quantity {
                Quantity::Viscosity => bad("viscosity", viscosity, e),
                Quantity::Radius => bad("radii", radii, e),
                Quantity::Contrast => bad("contrast", shown(&self.contrast), e),
                Quantity::Energy => bad("energy", shown(&self.energy), e),
            },
            PhysicsError::HeightNotPositive(h) => bad("height", h, e),
        }
    }
}

/// The grid of `dims` particles, its errors under `height=` or `spacing=`.
pub fn grid(spacing: &Len, height: &Len, dims: usize) -> PyResult<Grid> {
    let (s, h) = (spacing.length("spacing")?, height.length("height")?);
    Grid::new(s, h, dims).map_err(|e| match e {
        GridError::HeightNotPositive(_) => bad("height", h, e),
        _ => bad("spacing", s, e),
    })
}

/// A field that cannot serve the analysis, named by its keyword.
pub fn field_error(field: &Field, e: FieldError) -> PyErr {
    let name = field.tabulated().map(|t| t.source.clone()).unwrap_or_default();
    match e {
        FieldError::NoSuchMode { .. } => bad("field", name, format!("{e}: ask for fewer modes")),
        _ => bad("field", name, e),
    }
}

/// A JSON value (a library report) as Python objects: dicts, lists, numbers, strings, None.
pub fn to_py(py: Python<'_>, v: &serde_json::Value) -> PyResult<Py<PyAny>> {
    use serde_json::Value;
    Ok(match v {
        Value::Null => py.None(),
        Value::Bool(b) => b.into_pyobject(py)?.to_owned().into_any().unbind(),
        Value::Number(n) => match (n.as_u64(), n.as_i64()) {
            (Some(u), _) => u.into_pyobject(py)?.into_any().unbind(),
            (None, Some(i)) => i.into_pyobject(py)?.into_any().unbind(),
            _ => n.as_f64().unwrap_or(f64::NAN).into_pyobject(py)?.into_any().unbind(),
        },
        Value::String(s) => s.into_pyobject(py)?.into_any().unbind(),
        Value::Array(a) => {
            let list = PyList::empty(py);
            for x in a {
                list.append(to_py(py, x)?)?;
            }
            list.into_any().unbind()
        }
        Value::Object(o) => {
            let d = PyDict::new(py);
            for (k, x) in o {
                d.set_item(k, to_py(py, x)?)?;
            }
            d.into_any().unbind()
        }
    })
}

/// A serialisable report as a Python dict (the same keys and values as the command line's
/// `--json`).
pub fn report(py: Python<'_>, value: &impl serde::Serialize) -> PyResult<Py<PyAny>> {
    let v = serde_json::to_value(value).map_err(runtime_error)?;
    to_py(py, &v)
}

/// A progress callback `f(done, total)`, called from the library's worker threads about a
/// hundred times per run (the GIL taken for each call), with `done` never going back: the
/// calls are made one at a time, and a worker whose count was overtaken while it waited
/// skips its call. Its exceptions are reported as unraisable and do not stop the run.
pub struct Progress {
    callback: Option<Py<PyAny>>,
    total: u64,
    done: AtomicU64,
    next: AtomicU64,
    /// The last `done` handed to the callback; held while it is called.
    reported: Mutex<u64>,
}

impl Progress {
    pub fn new(callback: Option<Py<PyAny>>, total: u64) -> Progress {
        Progress {
            callback,
            total,
            done: AtomicU64::new(0),
            next: AtomicU64::new(0),
            reported: Mutex::new(0),
        }
    }

    pub fn tick(&self, n: u64) {
        let Some(cb) = &self.callback else { return };
        let done = self.done.fetch_add(n, Ordering::Relaxed) + n;
        if done < self.next.load(Ordering::Relaxed) || done >= self.total {
            return;
        }
        // A worker that finds another one reporting goes back to work rather than wait.
        let Ok(mut reported) = self.reported.try_lock() else {
            return;
        };
        if done <= *reported {
            return;
        }
        *reported = done;
        self.next.store(done + (self.total / 100).max(1), Ordering::Relaxed);
        Self::call(cb, done, self.total);
    }

    /// The last call, `f(total, total)`, once the work is done.
    pub fn finish(&self) {
        if let Some(cb) = &self.callback {
            Self::call(cb, self.total, self.total);
        }
    }

    fn call(cb: &Py<PyAny>, done: u64, total: u64) {
        Python::attach(|py| {
            if let Err(e) = cb.call1(py, (done, total)) {
                e.write_unraisable(py, Some(cb.bind(py)));
            }
        });
    }
}
