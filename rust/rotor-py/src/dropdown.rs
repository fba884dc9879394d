//! Dropdown scenario bindings: one case, or a batch run in parallel with the GIL released.

use crate::errors::{detached, to_py};
use crate::rotor::PyRotor;
use crate::simulation::{matrix_from, recording_dict, spec_from, vector_from};
use nalgebra::DVector;
use numpy::{PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use rotor_core::control::LinearController;
use rotor_core::scenario::dropdown::{run_dropdowns, DropdownReport};
use rotor_core::sim::{SimOptions, SimSpec};

/// Controller matrices from a dict with keys a, b_y, b_u, c, d, u0 (numpy arrays).
fn controller_from(d: &Bound<'_, PyDict>) -> PyResult<LinearController> {
    let get = |k: &str| -> PyResult<Bound<'_, PyAny>> {
        d.get_item(k)?.ok_or_else(|| pyo3::exceptions::PyKeyError::new_err(format!("controller: missing '{k}'")))
    };
    let m = |k: &str| -> PyResult<_> { matrix_from(k, get(k)?.extract::<PyReadonlyArray2<'_, f64>>()?) };
    let a = m("a")?;
    let n = a.nrows();
    let u0 = vector_from("u0", get("u0")?.extract::<PyReadonlyArray1<'_, f64>>()?)?;
    LinearController::new(a, m("b_y")?, m("b_u")?, m("c")?, m("d")?, u0, DVector::zeros(n)).map_err(to_py)
}

fn report_dict<'py>(py: Python<'py>, r: &DropdownReport) -> PyResult<Bound<'py, PyDict>> {
    let json = serde_json::to_string(r).expect("report serialises");
    let d = py.import("json")?.call_method1("loads", (json,))?.cast_into::<PyDict>()?;
    d.get_item("levitation")?.expect("levitation").cast_into::<PyDict>()?.set_item("trace", recording_dict(py, &r.levitation.trace)?)?;
    d.set_item("drop_trace", recording_dict(py, &r.drop_trace)?)?;
    Ok(d)
}

/// Dropdown cases, each a dict {speed_hz, unbalance_gmm, phase_deg, controller}; run in
/// parallel. `kwargs`: the other simulation arguments (`SimSpec`, drop defaults). Returns one
/// dict per case (or raises the first error).
#[pyfunction]
#[pyo3(signature = (rotor, cases, levitation_s = 0.5, drop_s = 0.5, **kwargs))]
pub fn dropdown_batch<'py>(
    py: Python<'py>,
    rotor: &PyRotor,
    cases: Vec<Bound<'py, PyDict>>,
    levitation_s: f64,
    drop_s: f64,
    kwargs: Option<&Bound<'py, PyDict>>,
) -> PyResult<Vec<Bound<'py, PyDict>>> {
    let base = spec_from(&SimSpec::drop_defaults(), kwargs)?;
    let mut specs: Vec<(SimOptions, LinearController)> = Vec::with_capacity(cases.len());
    for case in &cases {
        let f = |k: &str| -> PyResult<f64> {
            case.get_item(k)?.ok_or_else(|| pyo3::exceptions::PyKeyError::new_err(format!("case: missing '{k}'")))?.extract()
        };
        let spec = SimSpec { speed_hz: f("speed_hz")?, unbalance_gmm: Some(f("unbalance_gmm")?), phase_deg: f("phase_deg")?, ..base.clone() };
        let o = spec.options(&rotor.rotor).map_err(to_py)?;
        let controller = controller_from(&case.get_item("controller")?.ok_or_else(|| pyo3::exceptions::PyKeyError::new_err("case: missing 'controller'"))?.cast_into::<PyDict>()?)?;
        specs.push((o, controller));
    }
    let results = detached(py, "dropdown_batch", || run_dropdowns(&rotor.rotor, &specs, levitation_s, drop_s))?;
    results.into_iter().map(|r| report_dict(py, &r.map_err(to_py)?)).collect()
}
