//! Python exception tree and the mapping from core errors.
//!
//! RotorGymError (Exception)
//! ├── RotorFileError (also ValueError): a rotor file that cannot become a model
//! ├── NumericalError (also ArithmeticError): an analysis that failed numerically
//! │   └── SimulationDiverged: a time integration that diverged
//! └── InternalError (also RuntimeError): a Rust panic (a bug), caught at the boundary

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
    let internal = subclass(py, "InternalError", &py.get_type::<pyo3::exceptions::PyRuntimeError>().into_any(),
        "A Rust panic (a bug in rotor_gym) caught at the Python boundary; the object that raised it is unusable afterwards.")?;
    m.add("InternalError", internal)?;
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
        RotorError::UnknownPreset { .. } | RotorError::InvalidArgument { .. } | RotorError::InvalidValue { .. } => PyValueError::new_err(err.to_string()),
        RotorError::UnknownArgument { .. } => pyo3::exceptions::PyTypeError::new_err(err.to_string()),
        RotorError::Numerical { .. } => raise_named(py, "NumericalError", err.to_string()),
        RotorError::Diverged { .. } => raise_named(py, "SimulationDiverged", err.to_string()),
        RotorError::Interrupted { during } => crate::interrupt::interrupted(py, during),
    })
}

/// The message of a caught panic payload.
fn panic_message(payload: &(dyn std::any::Any + Send)) -> String {
    payload
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "unknown panic payload".into())
}

/// `InternalError` for a Rust panic: an internal error (a bug), never an abort.
pub fn internal_error(py: Python<'_>, what: &str, payload: &(dyn std::any::Any + Send)) -> PyErr {
    raise_named(py, "InternalError", format!(
        "internal error in {what}: {} (this is a bug in rotor_gym; please report it with the inputs that caused it)",
        panic_message(payload)))
}

/// Runs `f` (core work) with the GIL released and maps a panic — including one raised in a rayon
/// worker, which rayon re-raises in the calling thread — to [`internal_error`]. Every binding
/// that calls into the core goes through this or [`guarded`], so no panic reaches Python as
/// pyo3's `PanicException` (a `BaseException` that `except Exception` does not catch).
/// Called from Python's main thread, the work is armed for Ctrl-C ([`crate::interrupt`]):
/// the core's long loops then stop with `RotorError::Interrupted`, which [`to_py`] turns into
/// `KeyboardInterrupt`.
pub fn detached<T: Send>(py: Python<'_>, what: &str, f: impl FnOnce() -> T + Send) -> PyResult<T> {
    let watch = crate::interrupt::watch_for_call(py);
    py.detach(|| std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| watch.armed(f)))).map_err(|p| internal_error(py, what, &*p))
}

/// [`detached`] for core work that cannot stop itself (a dense eigen solve): it runs on its
/// own thread while the caller waits; on Ctrl-C the caller returns `KeyboardInterrupt` at once
/// and the abandoned computation finishes in the background, its result dropped.
pub fn detached_abandonable<T: Send + 'static>(py: Python<'_>, what: &str, f: impl FnOnce() -> T + Send + 'static) -> PyResult<T> {
    let watch = crate::interrupt::watch_for_call(py);
    let (tx, rx) = std::sync::mpsc::channel();
    let spawned = std::thread::Builder::new().name("rotor-gym-work".into()).spawn(move || {
        let _ = tx.send(std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)));
    });
    if spawned.is_err() {
        return Err(raise_named(py, "RotorGymError", format!("{what}: cannot start a worker thread")));
    }
    let outcome = py.detach(move || loop {
        match rx.recv_timeout(std::time::Duration::from_millis(20)) {
            Ok(r) => break Some(r),
            Err(std::sync::mpsc::RecvTimeoutError::Timeout) if watch.fired() => break None,
            Err(std::sync::mpsc::RecvTimeoutError::Timeout) => continue,
            Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => break Some(Err(Box::new("worker thread ended without a result") as Box<dyn std::any::Any + Send>)),
        }
    });
    match outcome {
        None => Err(crate::interrupt::interrupted(py, what)),
        Some(Ok(v)) => Ok(v),
        Some(Err(p)) => Err(internal_error(py, what, &*p)),
    }
}

/// [`detached`] without releasing the GIL (for work that needs Python objects).
pub fn guarded<T>(py: Python<'_>, what: &str, f: impl FnOnce() -> PyResult<T>) -> PyResult<T> {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)).unwrap_or_else(|p| Err(internal_error(py, what, &*p)))
}

/// Marks a binding object unusable after an internal error (its state may be half-updated).
#[derive(Debug, Default)]
pub struct Broken(std::sync::atomic::AtomicBool);

impl Broken {
    /// An error if an earlier internal error broke the object (`what` names it).
    pub fn check(&self, py: Python<'_>, what: &str) -> PyResult<()> {
        if self.0.load(std::sync::atomic::Ordering::Relaxed) {
            return Err(raise_named(py, "RotorGymError", format!(
                "{what} is unusable after an earlier internal error (its state may be inconsistent); create a new one")));
        }
        Ok(())
    }

    /// Passes `r` through, remembering an internal error.
    pub fn track<T>(&self, py: Python<'_>, r: PyResult<T>) -> PyResult<T> {
        if let Err(e) = &r {
            if e.get_type(py).name().is_ok_and(|n| n == "InternalError") {
                self.0.store(true, std::sync::atomic::Ordering::Relaxed);
            }
        }
        r
    }
}
