//! `gridmap.interior`: the certified n-dimensional test (`kernels::lp::interior_nd_certified`)
//! on any vectors, one set or a batch, in parallel with one workspace per thread.

use crate::edge::{bad, runtime_error};
use gridmap::kernels::class::Class;
use gridmap::kernels::lp::interior_nd_certified::{Certainty, MarginMode, Verdict, Workspace, classify};
use numpy::ndarray::Array1;
use numpy::prelude::*;
use numpy::{PyArray1, PyReadonlyArrayDyn};
use pyo3::prelude::*;
use rayon::prelude::*;

/// Certainty codes, as `InteriorResult.certainty` holds them.
pub const CERTAINTY_NAMES: [&str; 4] = ["certified", "tolerance", "uncertain", "unchecked"];

fn certainty_code(c: Certainty) -> u8 {
    match c {
        Certainty::Certified => 0,
        Certainty::Tolerance => 1,
        Certainty::Uncertain => 2,
        Certainty::Unchecked => 3,
    }
}

/// The verdicts on a batch of S vector sets (S = 1 for one set given as `(N, p)`).
#[pyclass(module = "gridmap._gridmap", name = "InteriorResult", frozen)]
pub struct InteriorResult {
    /// Class codes (S,), uint8: 0 interior, 1 boundary, 2 outside, 3 degenerate.
    #[pyo3(get)]
    codes: Py<PyArray1<u8>>,
    /// t* of the LP on the unit vectors (S,), or a bound on it where `margin_is_bound`;
    /// -inf where 0 is not in the affine hull, 0 for degenerate sets.
    #[pyo3(get)]
    margins: Py<PyArray1<f64>>,
    #[pyo3(get)]
    margin_is_bound: Py<PyArray1<bool>>,
    /// Whether each verdict's certificate verified with rigorous floating-point bounds (or
    /// it holds exactly). `boundary` and `degenerate` are tolerance verdicts: never certified.
    #[pyo3(get)]
    certified: Py<PyArray1<bool>>,
    /// Certainty codes (S,): 0 certified, 1 tolerance, 2 uncertain, 3 unchecked.
    #[pyo3(get)]
    certainty: Py<PyArray1<u8>>,
    /// Whether the input was one set `(N, p)` rather than a batch.
    #[pyo3(get)]
    single: bool,
}

#[pymethods]
impl InteriorResult {
    /// `codes == 0`: 0 lies in the interior of the convex hull (the vectors positively span
    /// R^p).
    #[getter]
    fn interior<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<bool>> {
        let codes = self.codes.bind(py).readonly();
        let v: Vec<bool> = codes.as_array().iter().map(|&c| c == 0).collect();
        PyArray1::from_vec(py, v)
    }

    /// The class names, one per set.
    #[getter]
    fn verdicts(&self, py: Python<'_>) -> Vec<&'static str> {
        let codes = self.codes.bind(py).readonly();
        codes.as_array().iter().map(|&c| Class::from_code(c).name()).collect()
    }

    fn __len__(&self, py: Python<'_>) -> usize {
        self.codes.bind(py).len()
    }

    fn __repr__(&self, py: Python<'_>) -> String {
        let v = self.verdicts(py);
        if self.single {
            format!("InteriorResult({:?})", v[0])
        } else {
            let count = |name: &str| v.iter().filter(|&&x| x == name).count();
            format!(
                "InteriorResult({} sets: interior {}, boundary {}, outside {}, degenerate {})",
                v.len(),
                count("interior"),
                count("boundary"),
                count("outside"),
                count("degenerate")
            )
        }
    }
}

/// The certified test of "0 in the interior of the convex hull" for each set of vectors.
#[pyfunction]
#[pyo3(signature = (vectors, margin="verdict", certify=true))]
pub fn interior(
    py: Python<'_>,
    vectors: PyReadonlyArrayDyn<'_, f64>,
    margin: &str,
    certify: bool,
) -> PyResult<InteriorResult> {
    let mode = match margin {
        "verdict" => MarginMode::Verdict,
        "exact" => MarginMode::Exact,
        other => {
            return Err(bad(
                "margin",
                format!("{other:?}"),
                "expected \"verdict\" (stop once decided) or \"exact\" (t* itself)",
            ));
        }
    };
    let shape = vectors.shape().to_vec();
    let (single, s, n, p) = match shape[..] {
        [n, p] => (true, 1, n, p),
        [s, n, p] => (false, s, n, p),
        _ => {
            return Err(bad(
                "vectors",
                format!("an array of shape {shape:?}"),
                "must be (N, p) for one set or (S, N, p) for a batch",
            ));
        }
    };
    if p == 0 {
        return Err(bad(
            "vectors",
            format!("an array of shape {shape:?}"),
            "the vectors need at least one coordinate",
        ));
    }
    let owned;
    let data: &[f64] = match vectors.as_slice() {
        Ok(d) => d,
        Err(_) => {
            owned = vectors.as_array().iter().copied().collect::<Vec<f64>>();
            &owned
        }
    };
    if let Some(bad_value) = data.iter().find(|v| !v.is_finite()) {
        return Err(bad("vectors", bad_value, "every coordinate must be finite"));
    }
    let verdicts: Vec<Verdict> = py.detach(|| {
        let one = |ws: &mut Workspace, k: usize| {
            let set = &data[k * n * p..(k + 1) * n * p];
            classify(set, p, n, mode, certify, ws)
        };
        if s == 1 {
            vec![one(&mut Workspace::new(), 0)]
        } else {
            (0..s).into_par_iter().map_init(Workspace::new, one).collect()
        }
    });
    if verdicts.len() != s {
        return Err(runtime_error("the test returned the wrong number of verdicts"));
    }
    let codes: Array1<u8> = verdicts.iter().map(|v| v.class as u8).collect();
    let margins: Array1<f64> = verdicts.iter().map(|v| v.margin).collect();
    let bound: Array1<bool> = verdicts.iter().map(|v| v.margin_is_bound).collect();
    let certified: Array1<bool> = verdicts.iter().map(|v| v.certainty == Certainty::Certified).collect();
    let certainty: Array1<u8> = verdicts.iter().map(|v| certainty_code(v.certainty)).collect();
    Ok(InteriorResult {
        codes: codes.into_pyarray(py).unbind(),
        margins: margins.into_pyarray(py).unbind(),
        margin_is_bound: bound.into_pyarray(py).unbind(),
        certified: certified.into_pyarray(py).unbind(),
        certainty: certainty.into_pyarray(py).unbind(),
        single,
    })
}
