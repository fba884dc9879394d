//! `rotor_gym._core`: thin pyo3 bindings of `rotor-core`. Python-facing conveniences (presets,
//! result dataclasses) live in the `rotor_gym` package; this crate only wraps and converts.

mod convert;
mod dropdown;
mod env;
mod errors;
mod interrupt;
mod options;
mod rotor;
mod simulation;

use pyo3::prelude::*;

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    errors::register(m)?;
    m.add_class::<rotor::PyRotor>()?;
    m.add_class::<simulation::PySimulation>()?;
    m.add_class::<env::PyEnvBatch>()?;
    m.add_function(wrap_pyfunction!(simulation::drop, m)?)?;
    m.add_function(wrap_pyfunction!(env::env_config, m)?)?;
    m.add_function(wrap_pyfunction!(env::observation_layout, m)?)?;
    m.add("OBS_LIMIT", rotor_core::env::observation::OBS_LIMIT as f64)?;
    m.add("SPIN_REFERENCE_HZ", rotor_core::env::observation::SPIN_REFERENCE_HZ)?;
    m.add_function(wrap_pyfunction!(simulation::simulation_schema, m)?)?;
    m.add_function(wrap_pyfunction!(simulation::simulation_defaults, m)?)?;
    m.add_function(wrap_pyfunction!(env::env_config_schema, m)?)?;
    m.add_function(wrap_pyfunction!(env::reset_options_schema, m)?)?;
    m.add_function(wrap_pyfunction!(dropdown::dropdown_batch, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
