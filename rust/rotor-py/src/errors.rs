//! Python exception tree and the mapping from core errors.
//!
//! RotorGymError (Exception)
//! ├── RotorFileError (also ValueError): a rotor file that cannot become a model
//! └── NumericalError (also ArithmeticError): an analysis that failed numerically
//!     └── SimulationDiverged: a time integration that diverged

use pyo3::exceptions::{PyArithmeticError, PyException, PyFileNotFoundError, PyOSError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyTuple;
use rotor_core::RotorError;

pyo3::create_exception!(_core, RotorGymError, PyException, "Base class of rotor_gym errors.");

/// Creates `class name(RotorGymError, base)` so users can catch either.
fn subclass<'py>(py: Python<'py>, name: &str, base: &Bound<'py, PyAny>, doc: &str) -> PyResult<Bound<'py, PyAny>> {
    let bases = PyTuple::new(py, [py.get_type::<RotorGymError>().into_any(), base.clone()])?;
    let dict = pyo3::types::PyDict::new(py);
    dict.set_item("__doc__", doc)?;
    dict.set_item("__module__", "rotor_gym")?;
    py.get_type::<pyo3::types::PyType>().call1((name, bases, dict))
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("RotorGymError", py.get_type::<RotorGymError>())?;
    let file_error = subclass(py, "RotorFileError", &py.get_type::<PyValueError>().into_any(),
        "A rotor file that cannot be turned into a model; the message names file, table, entry and key.")?;
    m.add("RotorFileError", file_error)?;
    let numerical = subclass(py, "NumericalError", &py.get_type::<PyArithmeticError>().into_any(),
        "An analysis failed numerically (e.g. a mass matrix that is not positive definite).")?;
    m.add("NumericalError", numerical.clone())?;
    let dict = pyo3::types::PyDict::new(py);
    dict.set_item("__doc__", "The time integration diverged (non-finite state or runaway penetration); the simulation stays stopped.")?;
    dict.set_item("__module__", "rotor_gym")?;
    let diverged = py.get_type::<pyo3::types::PyType>().call1(("SimulationDiverged", PyTuple::new(py, [numerical])?, dict))?;
    m.add("SimulationDiverged", diverged)?;
    Ok(())
}

/// Instantiates one of the module's exception classes by name.
pub fn raise_named(py: Python<'_>, class: &str, message: String) -> PyErr {
    match py
        .import("rotor_gym._core")
        .and_then(|m| m.getattr(class))
        .and_then(|c| c.call1((message.clone(),)))
    {
        Ok(instance) => PyErr::from_value(instance),
        Err(e) => e,
    }
}

/// Maps a core error to the matching Python exception.
pub fn to_py(err: RotorError) -> PyErr {
    Python::attach(|py| match err {
        RotorError::File(e) => raise_named(py, "RotorFileError", e.to_string()),
        RotorError::Io { ref source, .. } if source.kind() == std::io::ErrorKind::NotFound => {
            PyFileNotFoundError::new_err(err.to_string())
        }
        RotorError::Io { .. } => PyOSError::new_err(err.to_string()),
        RotorError::UnknownPreset { .. } | RotorError::InvalidArgument { .. } => PyValueError::new_err(err.to_string()),
        RotorError::Numerical { .. } => raise_named(py, "NumericalError", err.to_string()),
    })
}
