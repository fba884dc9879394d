//! `Simulation` wrapper and the `drop` scenario. The keyword arguments become the core's one
//! schema of simulation arguments (`rotor_core::sim::SimSpec`), which checks them.

use crate::convert;
use crate::errors::{detached, guarded, raise_named, to_py, Broken};
use crate::rotor::PyRotor;
use nalgebra::{DMatrix, DVector};
use numpy::{PyArray1, PyReadonlyArray1, PyReadonlyArray2};
use rotor_core::control::LinearController;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use rotor_core::forces::amb::FaultMode;
use rotor_core::scenario::drop::{run_drop, DropReport};
use crate::options;
use rotor_core::sim::{ModelKind, Recording, SimSpec, Simulation};
use rotor_core::RotorError;
use std::sync::Mutex;

/// The simulation arguments `kwargs` (see `rotor_core::sim::SimSpec`) over `base`.
pub(crate) fn spec_from(base: &SimSpec, kwargs: Option<&Bound<'_, PyDict>>) -> PyResult<SimSpec> {
    let overrides = kwargs.map(|d| options::object(d, "")).transpose()?.unwrap_or_default();
    SimSpec::from_json(base, overrides).map_err(to_py)
}

/// `simulation_schema()`: JSON schema (text) of the arguments of `Simulation`, `drop` and the
/// dropdown (types, descriptions with units, `Simulation`'s defaults).
#[pyfunction]
pub fn simulation_schema() -> String {
    SimSpec::schema().to_string()
}

/// `simulation_defaults(drop=False)`: every simulation argument's default (dict), of
/// `Simulation` or (drop=True) of `drop` and the dropdown.
#[pyfunction]
#[pyo3(signature = (drop = false))]
pub fn simulation_defaults(py: Python<'_>, drop: bool) -> PyResult<Bound<'_, PyAny>> {
    let spec = if drop { SimSpec::drop_defaults() } else { SimSpec::default() };
    let text = serde_json::to_string(&spec).map_err(|e| PyValueError::new_err(e.to_string()))?;
    py.import("json")?.call_method1("loads", (text,))
}

pub(crate) fn fault_from(name: &str) -> PyResult<FaultMode> {
    match name {
        "none" => Ok(FaultMode::None),
        "power_loss" => Ok(FaultMode::PowerLoss),
        "controller_trip" => Ok(FaultMode::ControllerTrip),
        other => Err(PyValueError::new_err(format!("fault: expected 'none', 'power_loss' or 'controller_trip', got '{other}'"))),
    }
}

pub(crate) fn fault_name(f: FaultMode) -> &'static str {
    match f {
        FaultMode::None => "none",
        FaultMode::PowerLoss => "power_loss",
        FaultMode::ControllerTrip => "controller_trip",
    }
}

/// A time-domain simulation (one control period per `step`).
#[pyclass(name = "Simulation", module = "rotor_gym._core")]
pub struct PySimulation {
    inner: Mutex<(Simulation, Option<LinearController>)>,
    broken: Broken,
}

impl PySimulation {
    /// Runs `f` on the simulation, GIL held; a panic becomes RotorGymError and leaves the
    /// simulation unusable (InternalError, then RotorGymError on every later call).
    fn with<T>(&self, py: Python<'_>, f: impl FnOnce(&mut Simulation) -> T) -> PyResult<T> {
        let mut guard = self.lock_inner(py)?;
        let r = guarded(py, "the simulation", || Ok(f(&mut guard.0)));
        self.broken.track(py, r)
    }

    /// Runs `f` on the simulation and its controller with the GIL released (see `with`).
    fn detached_with_controller<T: Send>(&self, py: Python<'_>, what: &str,
                                         f: impl FnOnce(&mut Simulation, Option<&mut LinearController>) -> T + Send) -> PyResult<T> {
        let mut guard = self.lock_inner(py)?;
        let (sim, controller) = &mut *guard;
        let r = detached(py, what, || f(sim, controller.as_mut()));
        self.broken.track(py, r)
    }

    /// The lock, never waited for while holding the GIL (the holder may need the GIL to
    /// finish: that would deadlock): try, and if another thread has it, release the GIL for a
    /// moment and try again; Ctrl-C interrupts the wait.
    fn lock_inner(&self, py: Python<'_>) -> PyResult<std::sync::MutexGuard<'_, (Simulation, Option<LinearController>)>> {
        self.broken.check(py, "this simulation")?;
        loop {
            match self.inner.try_lock() {
                Ok(g) => return Ok(g),
                Err(std::sync::TryLockError::Poisoned(p)) => return Ok(p.into_inner()),
                Err(std::sync::TryLockError::WouldBlock) => {
                    py.check_signals()?;
                    py.detach(|| std::thread::sleep(std::time::Duration::from_micros(100)));
                }
            }
        }
    }
}

/// Diverged → SimulationDiverged (with the time), interrupted → KeyboardInterrupt, the rest as `to_py`.
fn sim_error(py: Python<'_>, e: RotorError, time: Option<f64>) -> PyErr {
    let at = time.map(|t| format!(" at t = {t:.6} s")).unwrap_or_default();
    match e {
        RotorError::Diverged { detail } => raise_named(py, "SimulationDiverged", format!("simulation diverged{at}: {detail}")),
        RotorError::Interrupted { .. } => crate::interrupt::interrupted(py, "Simulation.run"),
        e => to_py(e),
    }
}

pub(crate) fn matrix_from(name: &str, a: PyReadonlyArray2<'_, f64>) -> PyResult<DMatrix<f64>> {
    let v = a.as_array();
    let (r, c) = v.dim();
    if v.iter().any(|x| !x.is_finite()) {
        return Err(PyValueError::new_err(format!("{name}: expected finite values, got NaN or inf")));
    }
    Ok(DMatrix::from_fn(r, c, |i, j| v[(i, j)]))
}

pub(crate) fn vector_from(name: &str, a: PyReadonlyArray1<'_, f64>) -> PyResult<DVector<f64>> {
    let v = a.as_array();
    if v.iter().any(|x| !x.is_finite()) {
        return Err(PyValueError::new_err(format!("{name}: expected finite values, got NaN or inf")));
    }
    Ok(DVector::from_iterator(v.len(), v.iter().copied()))
}

#[pymethods]
impl PySimulation {
    /// `Simulation(rotor, **kwargs)`: the arguments of `rotor_core::sim::SimSpec`
    /// (`simulation_schema()`); unknown names raise TypeError, bad values ValueError.
    #[new]
    #[pyo3(signature = (rotor, **kwargs))]
    fn new(py: Python<'_>, rotor: &PyRotor, kwargs: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let o = spec_from(&SimSpec::default(), kwargs)?.options(&rotor.rotor).map_err(to_py)?;
        let sim = detached(py, "building the simulation", || Simulation::new(&rotor.rotor, o))?.map_err(to_py)?;
        Ok(Self { inner: Mutex::new((sim, None)), broken: Broken::default() })
    }

    /// Levitated at the centre on static currents; returns the currents (A).
    fn levitate_static<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let c = self.with(py, |s| s.levitate_static())?.map_err(to_py)?;
        Ok(convert::vector(py, c))
    }

    /// At rest on the TDBs, AMBs unpowered (static equilibrium).
    fn rest_on_tdbs(&self, py: Python<'_>) -> PyResult<()> {
        self.with(py, |s| s.rest_on_tdbs())?.map_err(to_py)
    }

    /// Control currents [AMB0 x, AMB0 y, ...] (A), saturated, held until the next call.
    fn set_currents(&self, py: Python<'_>, currents: Vec<f64>) -> PyResult<()> {
        self.with(py, |s| s.set_currents(&currents))?.map_err(to_py)
    }

    #[setter]
    fn set_fault(&self, py: Python<'_>, fault: &str) -> PyResult<()> {
        let f = fault_from(fault)?;
        self.with(py, |s| s.set_fault(f))?;
        Ok(())
    }

    #[getter]
    fn fault(&self, py: Python<'_>) -> PyResult<&'static str> {
        self.with(py, |s| fault_name(s.fault()))
    }

    /// The linearised plant about the centred rotor with AMBs on, in the simulation's
    /// generalised coordinates: dict M, K (incl. AMB negative stiffness), D (C + Omega G),
    /// B (n x 2 n_amb, currents -> forces), C (2 n_amb x n, coordinates -> sensors).
    fn linear_model<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let lm = self.with(py, |s| s.linear_model())?;
        let d = PyDict::new(py);
        d.set_item("M", convert::matrix(py, &lm.mass))?;
        d.set_item("K", convert::matrix(py, &lm.stiffness))?;
        d.set_item("D", convert::matrix(py, &lm.damping))?;
        d.set_item("B", convert::matrix(py, &lm.input))?;
        d.set_item("C", convert::matrix(py, &lm.output))?;
        Ok(d)
    }

    /// The model the simulation integrates, in its generalised coordinates q (for independent
    /// re-implementations such as `rotor_gym.crosscheck`): dict M, K (with the AMB negative
    /// stiffness of the current fault mode), D (C + Omega G), gravity (generalised load), P
    /// (local DoFs x generalised: u_local = P q), layout offsets tdb/amb/sensor/unbalance into the
    /// local DoFs, unbalance_magnitude (kg m) and unbalance_phase (rad), q and v (current state), nonlinear_rows (local rows with state-dependent forces),
    /// spin (rad/s), time (s), hht_alpha, control_period (s), substeps (reduced model; 0 for full).
    fn model_data<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        self.with(py, |s| -> PyResult<()> {
            let st = s.structure();
            let local = s.local_dofs();
            d.set_item("M", convert::matrix(py, &st.mass))?;
            d.set_item("K", convert::matrix(py, s.current_stiffness()))?;
            d.set_item("D", convert::matrix(py, s.damping()))?;
            d.set_item("gravity", convert::vector(py, st.gravity.as_slice().to_vec()))?;
            d.set_item("P", convert::matrix(py, &st.local))?;
            d.set_item("tdb", local.tdb)?;
            d.set_item("amb", local.amb)?;
            d.set_item("sensor", local.sensor)?;
            d.set_item("unbalance", local.unbalance)?;
            let u = s.unbalance();
            d.set_item("unbalance_magnitude", u.map_or(0.0, |u| u.magnitude))?;
            d.set_item("unbalance_phase", u.map_or(0.0, |u| u.phase))?;
            let (q, v) = s.generalised_state();
            d.set_item("q", convert::vector(py, q.as_slice().to_vec()))?;
            d.set_item("v", convert::vector(py, v.as_slice().to_vec()))?;
            d.set_item("nonlinear_rows", s.nonlinear_local_rows().to_vec())?;
            d.set_item("spin", s.options().spin)?;
            d.set_item("time", s.time())?;
            d.set_item("hht_alpha", s.options().hht.alpha)?;
            d.set_item("control_period", s.options().control_period)?;
            let substeps = match s.options().model {
                ModelKind::Reduced { substeps, .. } => substeps,
                ModelKind::Full { .. } => 0,
            };
            d.set_item("substeps", substeps)?;
            d.set_item("integrator", match s.options().integrator {
                rotor_core::sim::options::Integrator::Hht => "hht",
                rotor_core::sim::options::Integrator::Modal => "modal",
            })?;
            Ok(())
        })??;
        Ok(d)
    }

    /// Installs a discrete controller u = C x + D y + u0, x+ = A x + B_y y + B_u (sat(u) - u0)
    /// that `step` then runs every control period (y = sensors, u = currents).
    #[pyo3(signature = (a, b_y, b_u, c, d, u0, x0 = None))]
    #[allow(clippy::too_many_arguments)]
    fn set_controller(
        &self,
        py: Python<'_>,
        a: PyReadonlyArray2<'_, f64>,
        b_y: PyReadonlyArray2<'_, f64>,
        b_u: PyReadonlyArray2<'_, f64>,
        c: PyReadonlyArray2<'_, f64>,
        d: PyReadonlyArray2<'_, f64>,
        u0: PyReadonlyArray1<'_, f64>,
        x0: Option<PyReadonlyArray1<'_, f64>>,
    ) -> PyResult<()> {
        let a = matrix_from("a", a)?;
        let n = a.nrows();
        let x0 = match x0 {
            Some(x) => vector_from("x0", x)?,
            None => DVector::zeros(n),
        };
        let controller = LinearController::new(a, matrix_from("b_y", b_y)?, matrix_from("b_u", b_u)?, matrix_from("c", c)?,
            matrix_from("d", d)?, vector_from("u0", u0)?, x0).map_err(to_py)?;
        let expected = self.with(py, |s| s.currents().len())?;
        if controller.dimensions() != (expected, expected) {
            return Err(PyValueError::new_err(format!(
                "controller: expected {expected} sensor inputs and {expected} current outputs, got {:?}", controller.dimensions())));
        }
        self.lock_inner(py)?.1 = Some(controller);
        Ok(())
    }

    /// Removes the controller (currents stay as last commanded).
    fn clear_controller(&self, py: Python<'_>) -> PyResult<()> {
        self.lock_inner(py)?.1 = None;
        Ok(())
    }

    /// Advances `periods` control periods with the GIL released (under the controller, if one
    /// is set). Raises SimulationDiverged.
    #[pyo3(signature = (periods = 1))]
    fn step(&self, py: Python<'_>, periods: usize) -> PyResult<()> {
        let result = self.detached_with_controller(py, "Simulation.step", |s, mut c| {
            (0..periods).try_for_each(|_| {
                if rotor_core::interrupt::check("Simulation.step").is_err() {
                    return Err(RotorError::Interrupted { during: "Simulation.step" });
                }
                match c.as_deref_mut() {
                    Some(ctrl) => s.step_controlled(ctrl),
                    None => s.step(),
                }
            })
        })?;
        result.map_err(|e| sim_error(py, e, None))
    }

    /// Runs `periods` control periods (GIL released) and returns the recording: dict of arrays
    /// time_s (N,), sensors_m, currents_a (N, 2 n_amb), tdb_x_m, tdb_y_m, tdb_fx_n, tdb_fy_n,
    /// tdb_penetration_m (N, n_tdb), N = periods + 1. Raises SimulationDiverged.
    fn run<'py>(&self, py: Python<'py>, periods: usize) -> PyResult<Bound<'py, PyDict>> {
        let (rec, error) = self.detached_with_controller(py, "Simulation.run", |s, c| s.run_recorded(periods, c))?;
        if let Some(e) = error {
            return Err(sim_error(py, e, rec.time_s.last().copied()));
        }
        recording_dict(py, &rec)
    }

    #[getter]
    fn time(&self, py: Python<'_>) -> PyResult<f64> {
        self.with(py, |s| s.time())
    }

    #[getter]
    fn steps(&self, py: Python<'_>) -> PyResult<u64> {
        self.with(py, |s| s.steps())
    }

    /// Control periods integrated by the exact free-flight map.
    #[getter]
    fn free_periods(&self, py: Python<'_>) -> PyResult<u64> {
        self.with(py, |s| s.free_periods())
    }

    /// Spin speed now (rad/s): constant, or the spin state with spin dynamics.
    #[getter]
    fn spin(&self, py: Python<'_>) -> PyResult<f64> {
        self.with(py, |s| s.spin())
    }

    /// Polar inertia of the spin dynamics (kg m^2), None at constant speed.
    #[getter]
    fn spin_inertia(&self, py: Python<'_>) -> PyResult<Option<f64>> {
        self.with(py, |s| s.spin_inertia())
    }

    /// Race speed of each TDB (rad/s; 0 for sleeves).
    #[getter]
    fn race_speeds<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        Ok(convert::vector(py, self.with(py, |s| s.race_speeds().to_vec())?))
    }

    /// Coil currents (A): amplifier outputs, or the held currents without amplifier model.
    #[getter]
    fn coil_currents<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        Ok(convert::vector(py, self.with(py, |s| s.coil_currents().to_vec())?))
    }

    /// Energy dissipated since the statistics were reset (J): dict friction_j, race_drag_j,
    /// spin_drive_j (work of drive torque and windage); integrated only with spin dynamics or
    /// rolling TDBs.
    fn energy_log<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let e = self.with(py, |s| s.energy_log())?;
        let d = PyDict::new(py);
        d.set_item("friction_j", e.friction_j)?;
        d.set_item("race_drag_j", e.race_drag_j)?;
        d.set_item("spin_drive_j", e.spin_drive_j)?;
        Ok(d)
    }

    /// Saturated currents held (A).
    #[getter]
    fn currents<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        Ok(convert::vector(py, self.with(py, |s| s.currents().to_vec())?))
    }

    /// Sensor signals [S0 x, S0 y, ...] (m), with noise if configured.
    fn sensors<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        Ok(convert::vector(py, self.with(py, |s| s.sensors())?))
    }

    /// Physical displacements and velocities of every DoF (m, rad; m/s, rad/s).
    fn state<'py>(&self, py: Python<'py>) -> PyResult<(Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>)> {
        let (q, v) = self.with(py, |s| s.physical_state())?;
        Ok((convert::vector(py, q.as_slice().to_vec()), convert::vector(py, v.as_slice().to_vec())))
    }

    /// Force of each TDB on the rotor now: list of dicts (name, fx, fy, normal, contact_normal,
    /// friction, penetration, sliding_velocity), SI units.
    fn tdb_forces<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let (names, forces): (Vec<String>, Vec<_>) =
            self.with(py, |s| (s.rotor().tdbs.iter().map(|t| t.name.clone()).collect(), s.tdb_forces().to_vec()))?;
        let list = PyList::empty(py);
        for (name, f) in names.iter().zip(forces) {
            let d = PyDict::new(py);
            d.set_item("name", name)?;
            d.set_item("fx", f.fx)?;
            d.set_item("fy", f.fy)?;
            d.set_item("normal", f.normal)?;
            d.set_item("contact_normal", f.contact_normal)?;
            d.set_item("friction", f.friction)?;
            d.set_item("penetration", f.penetration)?;
            d.set_item("sliding_velocity", f.sliding_velocity)?;
            list.append(d)?;
        }
        Ok(list)
    }
}

/// Recording → dict of fresh 2-D arrays (samples × channels) plus `time_s`.
pub(crate) fn recording_dict<'py>(py: Python<'py>, r: &Recording) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("time_s", convert::vector(py, r.time_s.clone()))?;
    for (key, rows) in [
        ("sensors_m", &r.sensors_m),
        ("currents_a", &r.currents_a),
        ("tdb_x_m", &r.tdb_x_m),
        ("tdb_y_m", &r.tdb_y_m),
        ("tdb_fx_n", &r.tdb_fx_n),
        ("tdb_fy_n", &r.tdb_fy_n),
        ("tdb_penetration_m", &r.tdb_penetration_m),
        ("race_rad_s", &r.race_rad_s),
        ("coil_currents_a", &r.coil_currents_a),
    ] {
        d.set_item(key, convert::rows(py, rows))?;
    }
    d.set_item("spin_rad_s", convert::vector(py, r.spin_rad_s.clone()))?;
    Ok(d)
}

fn report_dict<'py>(py: Python<'py>, r: &DropReport) -> PyResult<Bound<'py, PyDict>> {
    let json = serde_json::to_string(r).expect("report serialises");
    let d = py.import("json")?.call_method1("loads", (json,))?.cast_into::<PyDict>()?;
    d.set_item("trace", recording_dict(py, &r.trace)?)?;
    Ok(d)
}

/// Drop from static levitation at t = 0 (see rotor_gym.drop): `duration` s after the power
/// loss; `kwargs` the simulation arguments (`SimSpec`, drop defaults: 50 Hz, no unbalance).
#[pyfunction]
#[pyo3(signature = (rotor, duration = 0.5, **kwargs))]
pub fn drop<'py>(py: Python<'py>, rotor: &PyRotor, duration: f64, kwargs: Option<&Bound<'py, PyDict>>) -> PyResult<Bound<'py, PyDict>> {
    let o = spec_from(&SimSpec::drop_defaults(), kwargs)?.options(&rotor.rotor).map_err(to_py)?;
    let report = detached(py, "drop", || run_drop(&rotor.rotor, o, duration))?.map_err(to_py)?;
    report_dict(py, &report)
}
