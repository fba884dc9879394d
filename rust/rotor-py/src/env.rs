//! `EnvBatch`: the Rust batch of environments behind every Gymnasium env of the package.
//! The configuration arrives as the constructor's keyword arguments (user units) and becomes
//! the core's one schema, `rotor_core::env::EnvConfig`, which validates it (errors name the
//! argument).

use crate::errors::{detached, to_py, Broken};
use crate::rotor::PyRotor;
use crate::options;
use crate::simulation::{matrix_from, vector_from};
use nalgebra::DVector;
use numpy::ndarray::{Array1, Array2};
use numpy::{IntoPyArray, PyArray2, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::exceptions::{PyKeyError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use rotor_core::control::LinearController;
use rotor_core::env::{Autoreset, Batch, EnvConfig, ResetOptions, StepRecord, Task};
use rotor_core::sim::Simulation;
use std::f64::consts::PI;
use rotor_core::interrupt::Watch;
use rotor_core::RotorError;
use std::sync::{Mutex, TryLockError};

fn item<'py, T: FromPyObjectOwned<'py>>(d: &Bound<'py, PyDict>, key: &str) -> PyResult<T> {
    let v = d.get_item(key)?.ok_or_else(|| PyKeyError::new_err(format!("baseline: missing key '{key}'")))?;
    v.extract::<T>().map_err(|e| PyValueError::new_err(format!("baseline: key '{key}': {}", Into::<PyErr>::into(e))))
}

fn task_from(task: &str) -> PyResult<Task> {
    serde_json::from_value(serde_json::Value::String(task.into()))
        .map_err(|_| PyValueError::new_err(format!("task: expected 'levitate' or 'drop', got '{task}'")))
}

/// The configuration of `task` with the keyword arguments `kwargs` (user units, as the env
/// constructors take them), validated by the core.
fn config_from(task: &str, kwargs: Option<&Bound<'_, PyDict>>) -> PyResult<EnvConfig> {
    let overrides = kwargs.map(|d| options::object(d, "")).transpose()?.unwrap_or_default();
    EnvConfig::from_json(task_from(task)?, overrides).map_err(to_py)
}

fn reset_options_from(d: Option<&Bound<'_, PyDict>>) -> PyResult<ResetOptions> {
    let Some(d) = d else { return Ok(ResetOptions::default()) };
    ResetOptions::from_json(serde_json::Value::Object(options::object(d, "options")?)).map_err(|e| match e {
        RotorError::InvalidValue { name, detail } => PyValueError::new_err(format!("invalid argument 'options.{name}': {detail}")),
        e => to_py(e),
    })
}

/// The configuration as a dict in the schema's field order (JSON text keeps it).
fn config_dict<'py>(py: Python<'py>, config: &EnvConfig) -> PyResult<Bound<'py, PyAny>> {
    let text = serde_json::to_string(config).map_err(|e| PyValueError::new_err(e.to_string()))?;
    py.import("json")?.call_method1("loads", (text,))
}

/// `env_config(task, kwargs=None)`: the validated configuration of an env of `task`
/// ('drop' or 'levitate') with these constructor arguments, every argument present (dict,
/// user units). Unknown names raise TypeError, bad values ValueError naming the argument.
#[pyfunction]
#[pyo3(signature = (task, kwargs = None))]
pub fn env_config<'py>(py: Python<'py>, task: &str, kwargs: Option<&Bound<'py, PyDict>>) -> PyResult<Bound<'py, PyAny>> {
    config_dict(py, &config_from(task, kwargs)?)
}

/// `env_config_schema()`: JSON schema (text) of the env constructor arguments: types,
/// descriptions with units, RotorDrop defaults (`env_config('levitate')` has Levitate's).
#[pyfunction]
pub fn env_config_schema() -> String {
    EnvConfig::schema().to_string()
}

/// `observation_layout(p, n_generalised=0, privileged=False)`: the observation's blocks (list
/// of dicts name, start, len, unit, normalised_by, description) for p AMB axes.
#[pyfunction]
#[pyo3(signature = (p, n_generalised = 0, privileged = false))]
pub fn observation_layout(py: Python<'_>, p: usize, n_generalised: usize, privileged: bool) -> PyResult<Bound<'_, PyAny>> {
    let text = serde_json::to_string(&rotor_core::env::observation::layout(p, n_generalised, privileged)).map_err(|e| PyValueError::new_err(e.to_string()))?;
    py.import("json")?.call_method1("loads", (text,))
}

/// `reset_options_schema()`: JSON schema (text) of `reset(options=...)`, with each range's
/// `aliases`.
#[pyfunction]
pub fn reset_options_schema() -> String {
    ResetOptions::schema().to_string()
}

/// A batch of environments (see `rotor_core::env`).
///
/// Thread safety: the batch is locked only with the GIL released (never while holding it), and a
/// whole `step`/`reset` — the core work and copying its results out — happens under one lock, so
/// calls from several Python threads are serialised and atomic, and cannot deadlock with the GIL.
#[pyclass(name = "EnvBatch", module = "rotor_gym._core")]
pub struct PyEnvBatch {
    batch: Mutex<Batch>,
    broken: Broken,
    num_envs: usize,
    obs_dim: usize,
    n_actions: usize,
    clearance: f64,
    max_current: Vec<f64>,
    n_generalised: usize,
    config: EnvConfig,
}

impl PyEnvBatch {
    /// Runs `f` on the locked batch with the GIL released; waits for another thread's call to
    /// finish (Ctrl-C still works while waiting). A panic raises InternalError and marks the
    /// batch unusable.
    fn with_batch<T: Send>(&self, py: Python<'_>, what: &str, f: impl FnOnce(&mut Batch) -> T + Send) -> PyResult<Result<T, RotorError>> {
        self.broken.check(py, "this environment batch")?;
        let r = detached(py, what, || {
            let mut guard = loop {
                match self.batch.try_lock() {
                    Ok(g) => break g,
                    Err(TryLockError::Poisoned(p)) => break p.into_inner(),
                    Err(TryLockError::WouldBlock) => {
                        if Watch::current().fired() {
                            return Err(RotorError::Interrupted { during: "waiting for another thread's call on this environment" });
                        }
                        std::thread::sleep(std::time::Duration::from_micros(100));
                    }
                }
            };
            Ok(f(&mut guard))
        });
        self.broken.track(py, r)
    }
}

/// One info entry of every env, copied out of the batch (built without the GIL).
enum Column {
    F64(Array1<f64>),
    I64(Array1<i64>),
    Bool(Array1<bool>),
    /// One row per env: per TDB, per AMB or per channel.
    F64PerTdb(Array2<f64>),
    I64PerTdb(Array2<i64>),
}

/// What `step`/`reset` return, copied out of the batch under its lock.
struct Outputs {
    obs: Array2<f32>,
    info: Vec<(&'static str, Column)>,
    reward: Array1<f64>,
    terminated: Array1<bool>,
    truncated: Array1<bool>,
    final_obs: Option<Array2<f32>>,
    has_final: Array1<bool>,
}

fn per_env<T: Clone>(n: usize, f: impl Fn(usize) -> T) -> Array1<T> {
    Array1::from_shape_fn(n, f)
}

fn per_tdb<T: Clone>(n: usize, k: usize, f: impl Fn(usize, usize) -> T) -> Array2<T> {
    Array2::from_shape_fn((n, k), |(i, j)| f(i, j))
}

fn outputs(batch: &Batch) -> Outputs {
    let n = batch.len();
    let k = batch.info(0).record.peak_forces.len();
    let r = |i: usize| -> &StepRecord { &batch.info(i).record };
    let p = |i: usize| batch.info(i).params;
    let d = |i: usize| &batch.info(i).plant;
    let n_amb = batch.n_actions() / 2;
    use Column::*;
    let info = vec![
        ("reward_displacement", F64(per_env(n, |i| r(i).terms.displacement))),
        ("reward_force", F64(per_env(n, |i| r(i).terms.force))),
        ("reward_current", F64(per_env(n, |i| r(i).terms.current))),
        ("reward_levitated", F64(per_env(n, |i| r(i).terms.levitated))),
        ("reward_termination", F64(per_env(n, |i| r(i).terms.termination))),
        ("tdb_force_n", F64PerTdb(per_tdb(n, k, |i, j| r(i).peak_forces[j]))),
        ("tdb_x_m", F64PerTdb(per_tdb(n, k, |i, j| r(i).tdb_x[j]))),
        ("tdb_y_m", F64PerTdb(per_tdb(n, k, |i, j| r(i).tdb_y[j]))),
        ("impacts", I64PerTdb(per_tdb(n, k, |i, j| r(i).impacts[j] as i64))),
        ("impacts_after_power", I64PerTdb(per_tdb(n, k, |i, j| r(i).impacts_after_power[j] as i64))),
        ("currents_a", F64PerTdb(per_tdb(n, batch.n_actions(), |i, j| batch.info(i).currents[j]))),
        ("levitated", Bool(per_env(n, |i| r(i).levitated))),
        ("power_on", Bool(per_env(n, |i| r(i).power_on))),
        ("diverged", Bool(per_env(n, |i| r(i).diverged))),
        ("is_success", Bool(per_env(n, |i| r(i).is_success))),
        ("levitated_time_s", F64(per_env(n, |i| r(i).levitated_time))),
        ("time_since_power_s", F64(per_env(n, |i| r(i).time_since_power))),
        ("time_s", F64(per_env(n, |i| batch.info(i).time))),
        ("elapsed_steps", I64(per_env(n, |i| batch.info(i).elapsed as i64))),
        ("speed_hz", F64(per_env(n, |i| p(i).spin / (2.0 * PI)))),
        ("unbalance_gmm", F64(per_env(n, |i| p(i).unbalance * 1e6))),
        ("phase_deg", F64(per_env(n, |i| p(i).phase.to_degrees()))),
        ("power_loss_s", F64(per_env(n, |i| p(i).power_loss))),
        ("reset_bank_entry", I64(per_env(n, |i| p(i).bank_entry.map_or(-1, |e| e as i64)))),
        // The simulated plant (domain randomisation; rotor_core::env::randomisation).
        ("amb_current_stiffness_scale", F64PerTdb(per_tdb(n, n_amb, |i, j| d(i).amb_current_stiffness_scale[j]))),
        ("amb_max_current_scale", F64PerTdb(per_tdb(n, n_amb, |i, j| d(i).amb_max_current_scale[j]))),
        ("amb_negative_stiffness_scale", F64PerTdb(per_tdb(n, n_amb, |i, j| d(i).amb_negative_stiffness_scale[j]))),
        ("sensor_bias_m", F64PerTdb(per_tdb(n, 2 * n_amb, |i, j| d(i).sensor_bias_m[j]))),
        ("sensor_noise_m", F64(per_env(n, |i| d(i).sensor_noise_m))),
        ("tdb_support_stiffness_scale", F64PerTdb(per_tdb(n, k, |i, j| d(i).tdb_support_stiffness_scale[j]))),
        ("tdb_support_damping_scale", F64PerTdb(per_tdb(n, k, |i, j| d(i).tdb_support_damping_scale[j]))),
        ("tdb_friction_dynamic", F64PerTdb(per_tdb(n, k, |i, j| d(i).tdb_friction_dynamic[j]))),
        ("autoreset", Bool(per_env(n, |i| batch.was_reset(i)))),
    ];
    let dim = batch.obs_dim();
    let has_final = per_env(n, |i| batch.final_obs(i).is_some());
    let final_obs = has_final.iter().any(|&h| h).then(|| Array2::from_shape_fn((n, dim), |(i, j)| batch.final_obs(i).map_or(0.0, |o| o[j])));
    Outputs {
        obs: Array2::from_shape_fn((n, dim), |(i, j)| batch.env(i).obs()[j]),
        info,
        reward: per_env(n, |i| r(i).reward),
        terminated: per_env(n, |i| !batch.was_reset(i) && r(i).terminated),
        truncated: per_env(n, |i| batch.truncated(i)),
        final_obs,
        has_final,
    }
}

fn info_dict<'py>(py: Python<'py>, columns: Vec<(&'static str, Column)>) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (key, column) in columns {
        match column {
            Column::F64(a) => d.set_item(key, a.into_pyarray(py))?,
            Column::I64(a) => d.set_item(key, a.into_pyarray(py))?,
            Column::Bool(a) => d.set_item(key, a.into_pyarray(py))?,
            Column::F64PerTdb(a) => d.set_item(key, a.into_pyarray(py))?,
            Column::I64PerTdb(a) => d.set_item(key, a.into_pyarray(py))?,
        }
    }
    Ok(d)
}

#[pymethods]
impl PyEnvBatch {
    /// `task`: 'drop' or 'levitate'; `config`: the constructor arguments (user units, see
    /// `env_config`); `baseline`: dict with the LQR matrices a, b_y, b_u, c, d, u0 for the
    /// config's control period; `autoreset`: 'disabled', 'next_step' or 'same_step'.
    #[new]
    #[pyo3(signature = (rotor, task, config, baseline, num_envs, autoreset, max_episode_steps = None))]
    #[allow(clippy::too_many_arguments)]
    fn new(py: Python<'_>, rotor: &PyRotor, task: &str, config: Option<&Bound<'_, PyDict>>, baseline: &Bound<'_, PyDict>, num_envs: usize,
           autoreset: &str, max_episode_steps: Option<u64>) -> PyResult<Self> {
        let config = config_from(task, config)?;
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
        let options = config.sim_options(&rotor.rotor);
        let core_config = config.clone();
        let batch = detached(py, "building the environment batch", || {
            let template = Simulation::new(&rotor.rotor, options)?;
            Batch::new(core_config, &template, &controller, num_envs, autoreset, max_episode_steps)
        })?.map_err(to_py)?;
        let (num_envs, obs_dim, n_actions) = (batch.len(), batch.obs_dim(), batch.n_actions());
        let (clearance, max_current) = (batch.env(0).clearance(), batch.env(0).max_current().to_vec());
        let n_generalised = batch.env(0).simulation().structure().n();
        Ok(Self { batch: Mutex::new(batch), broken: Broken::default(), num_envs, obs_dim, n_actions, clearance, max_current, n_generalised, config })
    }

    /// The observation's blocks for this batch (see `observation_layout`).
    #[getter]
    fn obs_layout<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let (p, n) = (self.n_actions, self.n_generalised);
        observation_layout(py, p, n, self.config.privileged_obs)
    }

    /// Integration substeps per control period (round(T / 10 µs)).
    #[getter]
    fn substeps(&self) -> usize {
        self.config.substeps()
    }

    /// The validated configuration (every argument, user units; see `env_config`).
    #[getter]
    fn config<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        config_dict(py, &self.config)
    }

    #[getter]
    fn num_envs(&self) -> usize {
        self.num_envs
    }

    #[getter]
    fn obs_dim(&self) -> usize {
        self.obs_dim
    }

    #[getter]
    fn n_actions(&self) -> usize {
        self.n_actions
    }

    /// Smallest TDB clearance (m): the observation's length scale.
    #[getter]
    fn clearance(&self) -> f64 {
        self.clearance
    }

    #[getter]
    fn max_current(&self) -> Vec<f64> {
        self.max_current.clone()
    }

    /// True before the first reset and after an interrupted step or reset: `step` is refused
    /// until a reset of every env.
    #[getter]
    fn needs_reset(&self, py: Python<'_>) -> PyResult<bool> {
        self.with_batch(py, "needs_reset", |b| b.needs_reset())?.map_err(to_py)
    }

    /// Heap bytes (matrix and vector payloads, no allocator overhead): dict per_env (owned
    /// by env 0 alone; every env owns the same amount) and shared (model data held once).
    fn heap_bytes<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let (own, shared) = self.with_batch(py, "heap_bytes", |b| b.env(0).heap_bytes())?.map_err(to_py)?;
        let d = PyDict::new(py);
        d.set_item("per_env", own)?;
        d.set_item("shared", shared)?;
        Ok(d)
    }

    /// The batch's running state (JSON text as bytes) for mid-episode pickling.
    fn snapshot<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, pyo3::types::PyBytes>> {
        let text = self.with_batch(py, "snapshot", |b| b.snapshot_json())?.map_err(to_py)?;
        Ok(pyo3::types::PyBytes::new(py, text.as_bytes()))
    }

    /// Restores `snapshot()` of a batch with the same configuration and size.
    fn restore(&self, py: Python<'_>, snapshot: &[u8]) -> PyResult<()> {
        let text = std::str::from_utf8(snapshot).map_err(|e| PyValueError::new_err(format!("snapshot: expected UTF-8 JSON bytes, got {e}")))?;
        self.with_batch(py, "restore", |b| b.restore_json(text))?.map_err(to_py)?.map_err(to_py)
    }

    /// Resets the envs where `mask` is true (all if None), reseeding env i with seeds[i] if
    /// given. Returns (obs, info).
    #[pyo3(signature = (seeds = None, mask = None, options = None))]
    fn reset<'py>(&self, py: Python<'py>, seeds: Option<Vec<u64>>, mask: Option<Vec<bool>>, options: Option<&Bound<'py, PyDict>>)
        -> PyResult<(Bound<'py, PyArray2<f32>>, Bound<'py, PyDict>)> {
        let options = reset_options_from(options)?;
        let out = self.with_batch(py, "reset", |b| b.reset(seeds.as_deref(), mask.as_deref(), &options).map(|_| outputs(b)))?
            .map_err(to_py)?.map_err(to_py)?;
        Ok((out.obs.into_pyarray(py), info_dict(py, out.info)?))
    }

    /// One step of every env; `actions` (num_envs, n_actions) float64, already checked finite.
    /// Returns (obs, reward, terminated, truncated, info); with autoreset 'same_step' info also
    /// holds `final_obs` (num_envs, obs_dim) and `has_final` (num_envs,).
    #[allow(clippy::type_complexity)]
    fn step<'py>(&self, py: Python<'py>, actions: PyReadonlyArray2<'py, f64>)
        -> PyResult<(Bound<'py, PyArray2<f32>>, Bound<'py, PyAny>, Bound<'py, PyAny>, Bound<'py, PyAny>, Bound<'py, PyDict>)> {
        let a: Vec<f64> = actions.as_array().iter().copied().collect();
        let out = self.with_batch(py, "step", |b| b.step(&a).map(|_| outputs(b)))?.map_err(to_py)?.map_err(to_py)?;
        let info = info_dict(py, out.info)?;
        if let Some(fin) = out.final_obs {
            info.set_item("final_obs", fin.into_pyarray(py))?;
        }
        info.set_item("has_final", out.has_final.into_pyarray(py))?;
        Ok((out.obs.into_pyarray(py), out.reward.into_pyarray(py).into_any(), out.terminated.into_pyarray(py).into_any(),
            out.truncated.into_pyarray(py).into_any(), info))
    }

    /// Test hook for the internal-error path: panics inside the batch's thread pool while the
    /// batch is locked, exactly where a bug in `step` would. Raises RotorGymError; the batch is
    /// unusable afterwards.
    fn _provoke_internal_error(&self, py: Python<'_>) -> PyResult<()> {
        self.with_batch(py, "step", |b| b.provoke_internal_error())?.map_err(to_py)
    }
}
