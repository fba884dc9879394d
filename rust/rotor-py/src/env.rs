//! `EnvBatch`: the Rust batch of environments behind every Gymnasium env of the package.
//! The configuration arrives as a dict of SI values prepared by `rotor_gym/envs/config.py`;
//! values are validated by the core (errors name the field).

use crate::errors::{detached, to_py, Broken};
use crate::rotor::PyRotor;
use crate::simulation::{fault_from, matrix_from, vector_from};
use nalgebra::DVector;
use numpy::ndarray::{Array1, Array2};
use numpy::{IntoPyArray, PyArray2, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::exceptions::{PyKeyError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use rotor_core::control::LinearController;
use rotor_core::env::config::Range;
use rotor_core::env::{ActionMode, Autoreset, Batch, EnvConfig, ResetOptions, RewardWeights, Scenario, StepRecord, Task};
use rotor_core::model::Unbalance;
use rotor_core::sim::{ModelKind, SimOptions, Simulation};
use std::f64::consts::PI;
use std::sync::Mutex;

fn item<'py, T: FromPyObjectOwned<'py>>(d: &Bound<'py, PyDict>, key: &str) -> PyResult<T> {
    let v = d.get_item(key)?.ok_or_else(|| PyKeyError::new_err(format!("config: missing key '{key}'")))?;
    v.extract::<T>().map_err(|e| PyValueError::new_err(format!("config: key '{key}': {}", Into::<PyErr>::into(e))))
}

fn optional<'py, T: FromPyObjectOwned<'py>>(d: &Bound<'py, PyDict>, key: &str) -> PyResult<Option<T>> {
    match d.get_item(key)? {
        None => Ok(None),
        Some(v) if v.is_none() => Ok(None),
        Some(v) => v.extract::<T>().map(Some).map_err(|e| PyValueError::new_err(format!("options: key '{key}': {}", Into::<PyErr>::into(e)))),
    }
}

fn config_from(d: &Bound<'_, PyDict>) -> PyResult<EnvConfig> {
    let task = match item::<String>(d, "task")?.as_str() {
        "levitate" => Task::Levitate,
        "drop" => Task::Drop,
        other => return Err(PyValueError::new_err(format!("task: expected 'levitate' or 'drop', got '{other}'"))),
    };
    let action_mode = match item::<String>(d, "action_mode")?.as_str() {
        "direct" => ActionMode::Direct,
        "residual" => ActionMode::Residual,
        other => return Err(PyValueError::new_err(format!("action_mode: expected 'direct' or 'residual', got '{other}'"))),
    };
    let w: Bound<'_, PyDict> = item(d, "reward_weights")?;
    let config = EnvConfig {
        task,
        action_mode,
        scenario: Scenario {
            speed: item::<Range>(d, "speed_range")?,
            unbalance: item::<Range>(d, "unbalance_range")?,
            phase: item::<Range>(d, "phase_range")?,
            power_loss: item::<Range>(d, "power_loss_range")?,
            fault: fault_from(&item::<String>(d, "fault_mode")?)?,
        },
        control_period: item(d, "control_period")?,
        substeps: item(d, "substeps")?,
        modes: item(d, "modes")?,
        free_flight: item(d, "free_flight")?,
        settle_time: item(d, "settle_time")?,
        power_loss_in_reset: item(d, "power_loss_in_reset")?,
        residual_scale: item(d, "residual_scale")?,
        sensor_noise: item(d, "sensor_noise")?,
        levitated_tolerance: item(d, "levitated_tolerance")?,
        success_hold_time: item(d, "success_hold_time")?,
        force_limit: item(d, "force_limit")?,
        privileged: item(d, "privileged")?,
        reward: RewardWeights {
            displacement: item(&w, "displacement")?,
            force: item(&w, "force")?,
            current: item(&w, "current")?,
            levitated: item(&w, "levitated")?,
            termination_penalty: item(&w, "termination_penalty")?,
        },
    };
    config.validate().map_err(to_py)?;
    Ok(config)
}

fn reset_options_from(d: Option<&Bound<'_, PyDict>>) -> PyResult<ResetOptions> {
    let Some(d) = d else { return Ok(ResetOptions::default()) };
    Ok(ResetOptions {
        speed: optional(d, "speed_range")?,
        unbalance: optional(d, "unbalance_range")?,
        phase: optional(d, "phase_range")?,
        power_loss: optional(d, "power_loss_range")?,
        fault: optional::<String>(d, "fault_mode")?.map(|f| fault_from(&f)).transpose()?,
    })
}

/// A batch of environments (see `rotor_core::env`).
#[pyclass(name = "EnvBatch", module = "rotor_gym._core")]
pub struct PyEnvBatch {
    batch: Mutex<Batch>,
    broken: Broken,
}

impl PyEnvBatch {
    /// The batch; an error if an earlier internal error (panic) poisoned it.
    fn lock(&self, py: Python<'_>) -> PyResult<std::sync::MutexGuard<'_, Batch>> {
        self.broken.check(py, "this environment batch")?;
        Ok(self.batch.lock().unwrap_or_else(|p| p.into_inner()))
    }

    /// Runs core work on the batch with the GIL released; a panic raises InternalError and
    /// marks the batch unusable.
    fn run<T: Send>(&self, py: Python<'_>, what: &str, f: impl FnOnce(&mut Batch) -> T + Send) -> PyResult<T> {
        let mut batch = self.lock(py)?;
        let b: &mut Batch = &mut batch;
        let r = detached(py, what, || f(b));
        self.broken.track(py, r)
    }
}

fn per_env<'py, T: numpy::Element + Clone>(py: Python<'py>, n: usize, f: impl Fn(usize) -> T) -> Bound<'py, PyAny> {
    Array1::from_shape_fn(n, f).into_pyarray(py).into_any()
}

fn per_tdb<'py, T: numpy::Element + Clone>(py: Python<'py>, n: usize, k: usize, f: impl Fn(usize, usize) -> T) -> Bound<'py, PyAny> {
    Array2::from_shape_fn((n, k), |(i, j)| f(i, j)).into_pyarray(py).into_any()
}

/// Info of every env as a dict of fresh arrays.
fn info_dict<'py>(py: Python<'py>, batch: &Batch) -> PyResult<Bound<'py, PyDict>> {
    let n = batch.len();
    let k = batch.info(0).record.peak_forces.len();
    let r = |i: usize| -> &StepRecord { &batch.info(i).record };
    let d = PyDict::new(py);
    d.set_item("reward_displacement", per_env(py, n, |i| r(i).terms.displacement))?;
    d.set_item("reward_force", per_env(py, n, |i| r(i).terms.force))?;
    d.set_item("reward_current", per_env(py, n, |i| r(i).terms.current))?;
    d.set_item("reward_levitated", per_env(py, n, |i| r(i).terms.levitated))?;
    d.set_item("reward_termination", per_env(py, n, |i| r(i).terms.termination))?;
    d.set_item("tdb_force_n", per_tdb(py, n, k, |i, j| r(i).peak_forces[j]))?;
    d.set_item("tdb_x_m", per_tdb(py, n, k, |i, j| r(i).tdb_x[j]))?;
    d.set_item("tdb_y_m", per_tdb(py, n, k, |i, j| r(i).tdb_y[j]))?;
    d.set_item("impacts", per_tdb(py, n, k, |i, j| r(i).impacts[j] as i64))?;
    d.set_item("impacts_after_power", per_tdb(py, n, k, |i, j| r(i).impacts_after_power[j] as i64))?;
    d.set_item("currents_a", per_tdb(py, n, batch.n_actions(), |i, j| batch.info(i).currents[j]))?;
    d.set_item("levitated", per_env(py, n, |i| r(i).levitated))?;
    d.set_item("power_on", per_env(py, n, |i| r(i).power_on))?;
    d.set_item("diverged", per_env(py, n, |i| r(i).diverged))?;
    d.set_item("is_success", per_env(py, n, |i| r(i).is_success))?;
    d.set_item("levitated_time_s", per_env(py, n, |i| r(i).levitated_time))?;
    d.set_item("time_since_power_s", per_env(py, n, |i| r(i).time_since_power))?;
    d.set_item("time_s", per_env(py, n, |i| batch.info(i).time))?;
    d.set_item("elapsed_steps", per_env(py, n, |i| batch.info(i).elapsed as i64))?;
    d.set_item("speed_hz", per_env(py, n, |i| batch.info(i).params.spin / (2.0 * PI)))?;
    d.set_item("unbalance_gmm", per_env(py, n, |i| batch.info(i).params.unbalance * 1e6))?;
    d.set_item("phase_deg", per_env(py, n, |i| batch.info(i).params.phase.to_degrees()))?;
    d.set_item("power_loss_s", per_env(py, n, |i| batch.info(i).params.power_loss))?;
    d.set_item("autoreset", per_env(py, n, |i| batch.was_reset(i)))?;
    Ok(d)
}

fn obs_array<'py>(py: Python<'py>, batch: &Batch) -> Bound<'py, PyArray2<f32>> {
    Array2::from_shape_fn((batch.len(), batch.obs_dim()), |(i, j)| batch.env(i).obs()[j]).into_pyarray(py)
}

#[pymethods]
impl PyEnvBatch {
    /// `config`: dict of SI values (see rotor_gym/envs/config.py); `baseline`: dict with the
    /// LQR matrices a, b_y, b_u, c, d, u0 for the config's control period; `autoreset`:
    /// 'disabled', 'next_step' or 'same_step'.
    #[new]
    #[pyo3(signature = (rotor, config, baseline, num_envs, autoreset, max_episode_steps = None))]
    fn new(py: Python<'_>, rotor: &PyRotor, config: &Bound<'_, PyDict>, baseline: &Bound<'_, PyDict>, num_envs: usize, autoreset: &str,
           max_episode_steps: Option<u64>) -> PyResult<Self> {
        let config = config_from(config)?;
        let autoreset = match autoreset {
            "disabled" => Autoreset::Disabled,
            "next_step" => Autoreset::NextStep,
            "same_step" => Autoreset::SameStep,
            other => return Err(PyValueError::new_err(format!("autoreset: expected 'disabled', 'next_step' or 'same_step', got '{other}'"))),
        };
        let m = |key: &str| -> PyResult<nalgebra::DMatrix<f64>> { matrix_from(key, item::<PyReadonlyArray2<'_, f64>>(baseline, key)?) };
        let u0 = vector_from("u0", item::<PyReadonlyArray1<'_, f64>>(baseline, "u0")?)?;
        let a = m("a")?;
        let n = a.nrows();
        let controller = LinearController::new(a, m("b_y")?, m("b_u")?, m("c")?, m("d")?, u0, DVector::zeros(n)).map_err(to_py)?;
        let options = SimOptions {
            control_period: config.control_period,
            model: ModelKind::Reduced { modes: config.modes, substeps: config.substeps },
            sensor_noise: config.sensor_noise,
            free_flight: config.free_flight,
            // Magnitude and phase are set per episode; the node comes from the rotor file.
            unbalance: rotor.rotor.unbalance.map(|u| Unbalance { magnitude: 0.0, ..u }),
            ..SimOptions::for_rotor(&rotor.rotor)
        };
        let batch = detached(py, "building the environment batch", || {
            let template = Simulation::new(&rotor.rotor, options)?;
            Batch::new(config, &template, &controller, num_envs, autoreset, max_episode_steps)
        })?.map_err(to_py)?;
        Ok(Self { batch: Mutex::new(batch), broken: Broken::default() })
    }

    #[getter]
    fn num_envs(&self, py: Python<'_>) -> PyResult<usize> {
        Ok(self.lock(py)?.len())
    }

    #[getter]
    fn obs_dim(&self, py: Python<'_>) -> PyResult<usize> {
        Ok(self.lock(py)?.obs_dim())
    }

    #[getter]
    fn n_actions(&self, py: Python<'_>) -> PyResult<usize> {
        Ok(self.lock(py)?.n_actions())
    }

    /// Smallest TDB clearance (m): the observation's length scale.
    #[getter]
    fn clearance(&self, py: Python<'_>) -> PyResult<f64> {
        Ok(self.lock(py)?.env(0).clearance())
    }

    #[getter]
    fn max_current(&self, py: Python<'_>) -> PyResult<Vec<f64>> {
        Ok(self.lock(py)?.env(0).max_current().to_vec())
    }

    /// Heap bytes (matrix and vector payloads, no allocator overhead): dict per_env (owned
    /// by env 0 alone; every env owns the same amount) and shared (model data held once).
    fn heap_bytes<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let (own, shared) = self.lock(py)?.env(0).heap_bytes();
        let d = PyDict::new(py);
        d.set_item("per_env", own)?;
        d.set_item("shared", shared)?;
        Ok(d)
    }

    /// The batch's running state (JSON text as bytes) for mid-episode pickling.
    fn snapshot<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, pyo3::types::PyBytes>> {
        let text = self.run(py, "snapshot", |b| b.snapshot_json())?;
        Ok(pyo3::types::PyBytes::new(py, text.as_bytes()))
    }

    /// Restores `snapshot()` of a batch with the same configuration and size.
    fn restore(&self, py: Python<'_>, snapshot: &[u8]) -> PyResult<()> {
        let text = std::str::from_utf8(snapshot).map_err(|e| PyValueError::new_err(format!("snapshot: expected UTF-8 JSON bytes, got {e}")))?;
        self.run(py, "restore", |b| b.restore_json(text))?.map_err(to_py)
    }

    /// Resets the envs where `mask` is true (all if None), reseeding env i with seeds[i] if
    /// given. Returns (obs, info).
    #[pyo3(signature = (seeds = None, mask = None, options = None))]
    fn reset<'py>(&self, py: Python<'py>, seeds: Option<Vec<u64>>, mask: Option<Vec<bool>>, options: Option<&Bound<'py, PyDict>>)
        -> PyResult<(Bound<'py, PyArray2<f32>>, Bound<'py, PyDict>)> {
        let options = reset_options_from(options)?;
        self.run(py, "reset", |b| b.reset(seeds.as_deref(), mask.as_deref(), &options))?.map_err(to_py)?;
        let batch = self.lock(py)?;
        Ok((obs_array(py, &batch), info_dict(py, &batch)?))
    }

    /// One step of every env; `actions` (num_envs, n_actions) float64, already checked finite.
    /// Returns (obs, reward, terminated, truncated, info); with autoreset 'same_step' info also
    /// holds `final_obs` (num_envs, obs_dim) and `has_final` (num_envs,).
    #[allow(clippy::type_complexity)]
    fn step<'py>(&self, py: Python<'py>, actions: PyReadonlyArray2<'py, f64>)
        -> PyResult<(Bound<'py, PyArray2<f32>>, Bound<'py, PyAny>, Bound<'py, PyAny>, Bound<'py, PyAny>, Bound<'py, PyDict>)> {
        let a: Vec<f64> = actions.as_array().iter().copied().collect();
        self.run(py, "step", |b| b.step(&a))?.map_err(to_py)?;
        let batch = self.lock(py)?;
        let n = batch.len();
        let info = info_dict(py, &batch)?;
        let dim = batch.obs_dim();
        let has_final: Vec<bool> = (0..n).map(|i| batch.final_obs(i).is_some()).collect();
        if has_final.iter().any(|&h| h) {
            let fin = Array2::from_shape_fn((n, dim), |(i, j)| batch.final_obs(i).map_or(0.0, |o| o[j]));
            info.set_item("final_obs", fin.into_pyarray(py))?;
        }
        info.set_item("has_final", per_env(py, n, |i| has_final[i]))?;
        let reward = per_env(py, n, |i| batch.info(i).record.reward);
        let terminated = per_env(py, n, |i| !batch.was_reset(i) && batch.info(i).record.terminated);
        let truncated = per_env(py, n, |i| batch.truncated(i));
        Ok((obs_array(py, &batch), reward, terminated, truncated, info))
    }

    /// Test hook for the internal-error path: panics inside the batch's thread pool while the
    /// batch is locked, exactly where a bug in `step` would. Raises RotorGymError; the batch is
    /// unusable afterwards.
    fn _provoke_internal_error(&self, py: Python<'_>) -> PyResult<()> {
        self.run(py, "step", |b| b.provoke_internal_error())
    }
}
