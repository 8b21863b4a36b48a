//! `gridmap.Field`: a measured or simulated field, read from a file (`field::read::read_field`)
//! or given as arrays (`field::read::from_columns`), for every analysis's `field=`.

use crate::edge::{Len, bad, file_not_found, keyworded, report, value_error};
use gridmap::field::read::{ReadOptions, from_columns, parse_units, read_field, value_unit};
use gridmap::field::{Field, FieldQuantity, Outside, Tabulated};
use gridmap::physics::model::defaults;
use numpy::prelude::*;
use numpy::{PyArray1, PyReadonlyArrayDyn};
use pyo3::prelude::*;
use std::sync::Arc;

/// A mode field from data: per mode, the reference particle's velocity at sample positions
/// (um), interpolated linearly. Modes are its columns, numbered from 1.
#[pyclass(module = "gridmap._gridmap", name = "Field", frozen)]
#[derive(Clone)]
pub struct PyField {
    pub table: Arc<Tabulated>,
}

impl PyField {
    pub fn field(&self) -> Field {
        Field::Tabulated(self.table.clone())
    }
}

/// `field=`: `None` for the paper's ideal sinusoids, or a `Field`.
pub fn field_of(field: Option<&PyField>) -> Field {
    field.map_or(Field::Ideal, PyField::field)
}

fn options(
    units: &str,
    radius: Option<&Len>,
    viscosity: Option<&crate::edge::Viscosity>,
    outside: &str,
) -> PyResult<ReadOptions> {
    let units = parse_units(units).map_err(|why| bad("units", format!("{units:?}"), why))?;
    let reference = match radius {
        None => defaults::radius(0).micrometers(),
        Some(r) => {
            let um = r.um("radius")?;
            if !(um > 0.0) {
                return Err(bad("radius", um, "a radius must be positive"));
            }
            um
        }
    };
    Ok(ReadOptions {
        units,
        viscosity_pa_s: crate::edge::Viscosity::or_default(viscosity)?,
        reference_radius_um: reference,
        outside: crate::edge::choice::<Outside>("outside", outside)?,
    })
}

#[pymethods]
impl PyField {
    /// Reads a field file: a wide table (x, then one column per mode; COMSOL's cut-line export
    /// is one) or a long CSV (mode,x,value[,std]). `units` gives what the header does not
    /// (`"x=um,value=um/s"`, `value=pN`, `value=fJ`, `value=um/step,step=0.2s`); `radius` is
    /// the reference particle's (default 1 um); `outside` is `"refuse"` or `"zero"`.
    #[staticmethod]
    #[pyo3(signature = (path, units="", radius=None, viscosity=None, outside="refuse"))]
    fn read(
        path: std::path::PathBuf,
        units: &str,
        radius: Option<Len>,
        viscosity: Option<crate::edge::Viscosity>,
        outside: &str,
    ) -> PyResult<PyField> {
        let opts = options(units, radius.as_ref(), viscosity.as_ref(), outside)?;
        match read_field(&path, &opts) {
            Ok(t) => Ok(PyField { table: Arc::new(t) }),
            Err(e) if !path.exists() => Err(file_not_found(e)),
            Err(e) => Err(value_error(e)),
        }
    }

    /// A field from arrays: `x_um` (S,) increasing positions in um, `values` (S,) for one mode
    /// or (S, N) with one column per mode (the layout of a wide file read with
    /// `numpy.loadtxt`), in the base unit of `quantity` ("velocity" um/s, "force" N,
    /// "potential" J, "displacement" um per step, with `step`) or in `unit` ("pN", "um/s",
    /// "fJ", ...); `std` the same shape as `values`. The checks and conversions are a file's.
    #[staticmethod]
    #[pyo3(signature = (x_um, values, quantity="velocity", std=None, unit=None, labels=None, step=None, radius=None, viscosity=None, outside="refuse", name="arrays"))]
    #[allow(clippy::too_many_arguments)]
    fn from_arrays(
        x_um: PyReadonlyArrayDyn<'_, f64>,
        values: PyReadonlyArrayDyn<'_, f64>,
        quantity: &str,
        std: Option<PyReadonlyArrayDyn<'_, f64>>,
        unit: Option<&str>,
        labels: Option<Vec<String>>,
        step: Option<crate::edge::Duration>,
        radius: Option<Len>,
        viscosity: Option<crate::edge::Viscosity>,
        outside: &str,
        name: &str,
    ) -> PyResult<PyField> {
        let mut opts = options("", radius.as_ref(), viscosity.as_ref(), outside)?;
        if let Some(s) = &step {
            opts.units.step_s = Some(s.seconds("step")?);
        }
        let unit = match unit {
            Some(u) => value_unit(u).ok_or_else(|| {
                bad(
                    "unit",
                    format!("{u:?}"),
                    "use a speed (um/s), a force (pN, N), a potential (J, fJ) or a displacement per step (um/step)",
                )
            })?,
            None => gridmap::field::read::ValueUnit {
                quantity: crate::edge::choice::<FieldQuantity>("quantity", quantity)?,
                factor: 1.0,
            },
        };
        if x_um.ndim() != 1 {
            return Err(bad(
                "x_um",
                format!("an array of shape {:?}", x_um.shape()),
                "must be one-dimensional",
            ));
        }
        let x: Vec<f64> = x_um.as_array().iter().copied().collect();
        let columns = |a: &PyReadonlyArrayDyn<'_, f64>, what: &str| -> PyResult<Vec<Vec<f64>>> {
            let a = a.as_array();
            match a.ndim() {
                1 => Ok(vec![a.iter().copied().collect()]),
                2 => Ok((0..a.shape()[1])
                    .map(|j| (0..a.shape()[0]).map(|i| a[[i, j]]).collect())
                    .collect()),
                _ => Err(bad(
                    what,
                    format!("an array of shape {:?}", a.shape()),
                    "must be (S,) or (S, N)",
                )),
            }
        };
        let cols = columns(&values, "values")?;
        let std = std.as_ref().map(|s| columns(s, "std")).transpose()?;
        from_columns(name, &x, &cols, std.as_deref(), labels, unit, &opts)
            .map(|t| PyField { table: Arc::new(t) })
            .map_err(value_error)
    }

    /// Number of modes (columns).
    #[getter]
    fn modes(&self) -> usize {
        self.table.profiles.len()
    }

    /// The modes' labels, as the file names them.
    #[getter]
    fn labels(&self) -> Vec<String> {
        self.table.profiles.iter().map(|p| p.label.clone()).collect()
    }

    /// What the values were: "velocity", "force", "potential" or "displacement".
    #[getter]
    fn quantity(&self) -> &'static str {
        self.table.quantity.name()
    }

    #[getter]
    fn source(&self) -> String {
        self.table.source.clone()
    }

    #[getter]
    fn reference_radius_um(&self) -> f64 {
        self.table.reference_radius_um
    }

    /// Sample positions of mode `mode` (1-based), um.
    fn x_um<'py>(&self, py: Python<'py>, mode: u32) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let p = self.table.profile(mode).map_err(value_error)?;
        Ok(PyArray1::from_slice(py, &p.x_um))
    }

    /// The reference particle's velocity at the samples of mode `mode`, um/s.
    fn velocity_um_s<'py>(&self, py: Python<'py>, mode: u32) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let p = self.table.profile(mode).map_err(value_error)?;
        Ok(PyArray1::from_slice(py, p.velocity_um_s()))
    }

    /// The velocity of mode `mode` at positions `x_um` (linear interpolation; the outside rule
    /// beyond the samples).
    fn velocity<'py>(&self, py: Python<'py>, mode: u32, x_um: Vec<f64>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let v: Vec<f64> = x_um
            .iter()
            .map(|&x| self.table.velocity(mode, x))
            .collect::<Result<_, _>>()
            .map_err(value_error)?;
        Ok(PyArray1::from_vec(py, v))
    }

    /// What a report says of the field on modes `1..=modes` (the command line's `field`
    /// key).
    #[pyo3(signature = (modes=None))]
    fn report(&self, py: Python<'_>, modes: Option<u32>) -> PyResult<Py<PyAny>> {
        let n = modes.unwrap_or(self.table.profiles.len() as u32);
        let set = gridmap::physics::model::ModeSet::first(n).map_err(|e| bad("modes", n, e))?;
        report(py, &self.table.report(&set))
    }

    /// Equal data: the same profiles, quantity, reference radius and outside rule (the source
    /// name aside).
    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        let Ok(o) = other.cast::<PyField>() else { return false };
        let (a, b) = (&*self.table, &*o.get().table);
        a.profiles == b.profiles
            && a.quantity == b.quantity
            && a.reference_radius_um == b.reference_radius_um
            && a.outside == b.outside
    }

    fn __repr__(&self) -> String {
        keyworded(&format!(
            "Field({}: {} modes, {}, reference radius {} um)",
            self.table.source,
            self.table.profiles.len(),
            self.table.quantity.name(),
            self.table.reference_radius_um
        ))
    }
}
