//! `gridmap._gridmap`, the native module of the Python package `gridmap`: a thin caller of the
//! library, as the command line is (STYLE.md "A Rust core with a Python front"). Each function
//! converts at this edge (`edge`): Python values in, numpy arrays and dicts out, library
//! errors as Python exceptions in this package's words.

mod edge;
mod field;
mod interior;
mod maps;
mod steer;

use pyo3::prelude::*;

/// A library message in this package's words (for tests of the mapping).
#[pyfunction]
fn _keyworded(text: &str) -> String {
    edge::keyworded(text)
}

/// The library's words for options, `(name, words)`, for tests of the mapping.
#[pyfunction]
fn _wording() -> Vec<(&'static str, &'static str)> {
    gridmap::wording::ALL.to_vec()
}

#[pymodule]
fn _gridmap(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(maps::map, m)?)?;
    m.add_function(wrap_pyfunction!(maps::modes_table, m)?)?;
    m.add_function(wrap_pyfunction!(maps::sweep, m)?)?;
    m.add_function(wrap_pyfunction!(interior::interior, m)?)?;
    m.add_function(wrap_pyfunction!(steer::steer, m)?)?;
    m.add_function(wrap_pyfunction!(steer::trajectory, m)?)?;
    m.add_function(wrap_pyfunction!(_keyworded, m)?)?;
    m.add_function(wrap_pyfunction!(_wording, m)?)?;
    m.add_class::<field::PyField>()?;
    m.add_class::<maps::MapResult>()?;
    m.add_class::<interior::InteriorResult>()?;
    m.add_class::<steer::PyController>()?;
    m.add_class::<steer::SteerResult>()?;
    m.add_class::<steer::TrajectoryResult>()?;
    m.add("CLASS_NAMES", ["interior", "boundary", "outside", "degenerate"])?;
    m.add("CERTAINTY_NAMES", interior::CERTAINTY_NAMES)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
