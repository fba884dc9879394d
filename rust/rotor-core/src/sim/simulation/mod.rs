//! Time-domain simulation of the rotor–AMB–TDB system: one object used by the CLI, the
//! scenarios and the environments. It owns the model (full or reduced), the integrator state,
//! the ZOH currents and fault mode, and per-TDB statistics. Split by concept:
//!
//! * `model`: the shared, immutable model (structure, stiffness per fault mode, damping per
//!   speed, free-flight maps) and the local force laws handed to the integrator;
//! * `state`: the time-varying state ([`SimState`], the snapshot) and restarts;
//! * `stepping`: one control period — HHT substeps or the exact free-flight map, the
//!   adaptive full model, amplifiers, spin dynamics, TDB statistics;
//! * this file: construction and the public accessors.

mod model;
mod state;
mod stepping;

use crate::sim::free_flight::{FreeFlight, FreeFlightMaps, FreeFlightModel};
use crate::sim::modal_flight::{FlightWork, ModalFlight};
use crate::sim::modal_step::{ContactWork, ModalModel, ModalStepper};
use crate::sim::options::Integrator;
use crate::sim::shared_cache::SharedCache;
use crate::sim::hht::{Hht, HhtState, LocalForces};
use crate::sim::options::{ModelKind, SimOptions};
use crate::sim::plant::{Plant, PlantVariation};
use crate::sim::reduction::craig_bampton;
use crate::sim::structure::{LocalDofs, Structure};
use crate::error::RotorError;
use crate::fe::assemble;
use crate::forces::amb::{amb_force, linear_negative_stiffness, saturate, AmbForceModel, FaultMode};
use crate::forces::amplifier::{self, AmplifierState};
use crate::forces::tdb::{normal_force, race_speed_after, rolling_tdb_force, tdb_force, TdbForce};
use crate::model::{Amb, Amplifier, RollingElement, Rotor, SpinDrive, SpinDynamics, Tdb, TdbKind, Unbalance};
use nalgebra::{DMatrix, DVector};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use std::sync::Arc;
use model::*;
pub use state::{EnergyLog, ModalState, SimSnapshot, SimState, SpinState, TdbStats};


/// A rotor simulation at constant spin (changed between episodes by [`Simulation::restart`]).
/// Cloning shares the immutable model (structure, reduction, stiffness variants, HHT model);
/// only the spin-dependent matrices, the state and the workspace are copied.
#[derive(Debug, Clone)]
pub struct Simulation {
    /// The model simulated: `nominal`, or one of the plant's own when its k_s differs
    /// ([`Simulation::set_plant`], sim::plant).
    shared: Arc<SharedModel>,
    /// The rotor file's model (shared with the batch).
    nominal: Arc<SharedModel>,
    options: SimOptions,
    /// Everything a step advances or a restart changes (what a snapshot holds).
    run: SimState,
    hht: Hht,
    /// State-independent local forces of the current substep (preallocated).
    f_local: DVector<f64>,
    /// TDB displacements and velocities (preallocated, 2 per TDB).
    tdb_u: DVector<f64>,
    tdb_w: DVector<f64>,
    /// Exact period map out of contact at the current spin (built on first use, shared).
    free_flight: Option<Box<FreeFlight>>,
    /// (Ω, period) bits for which the map could not be built (not retried).
    free_flight_failed: Option<(u64, u64)>,
    last_forces: Vec<TdbForce>,
    noise: Option<Normal<f64>>,
    /// Current spin speed Ω (rad/s): `options.spin` at constant speed, else `run.spin_state`'s.
    spin: f64,
    /// Saved amplifier states for rejected steps.
    amp_saved: Vec<AmplifierState>,
    /// (Ω, Ω of D) bits of the free-flight map in use.
    free_flight_key: (u64, u64),
    /// Modal contact integrator in use and its buffers (`integrator = "modal"`).
    modal: Option<Box<ModalUse>>,
    /// Key of a modal map that could not be built (not retried).
    modal_failed: Option<ModalKey>,
    /// Modal free-flight map in use and its buffers (`integrator = "modal"`).
    flight: Option<Box<FlightUse>>,
    /// Key of a modal free-flight map that could not be built (not retried).
    flight_failed: Option<FlightKey>,
    /// Noise-free sensor displacements while the state is modal (`run.modal`), else unused.
    modal_sensors: Vec<f64>,
    /// The simulated plant's AMB, sensor and TDB parameters (the rotor file's unless
    /// [`Simulation::set_plant`] changed them; not part of the snapshot).
    plant: Arc<Plant>,
}

/// Handles on the speed-dependent period maps of a simulation, with their cache keys (see
/// [`Simulation::shared_maps`], [`Simulation::adopt_maps`]).
#[derive(Debug, Clone, Default)]
pub struct SharedMaps {
    modal: Vec<(ModalKey, Arc<ModalStepper>)>,
    flight: Vec<(FlightKey, Arc<ModalFlight>)>,
    free_flight: Vec<((u64, u64, u64), Arc<FreeFlightMaps>)>,
    /// γ per AMB of the K the maps were built for (adopted only by a model with the same).
    negative_stiffness_scale: Vec<f64>,
}

impl SharedMaps {
    /// The maps' addresses (to tell whether two simulations use the very same maps).
    pub fn addresses(&self) -> Vec<usize> {
        let modal = self.modal.iter().map(|(_, m)| Arc::as_ptr(m) as usize);
        let flight = self.flight.iter().map(|(_, m)| Arc::as_ptr(m) as usize);
        modal.chain(flight).chain(self.free_flight.iter().map(|(_, m)| Arc::as_ptr(m) as usize)).collect()
    }
}

/// A [`ModalKey`] and the control period's bits: a modal free-flight map.
pub(super) type FlightKey = (ModalKey, u64);

/// A simulation's use of a [`ModalFlight`]: the shared map plus its own buffers.
#[derive(Debug, Clone)]
pub(super) struct FlightUse {
    pub(super) key: FlightKey,
    pub(super) map: Arc<ModalFlight>,
    /// ζ at the start of the period.
    pub(super) zeta0: DVector<f64>,
    pub(super) work: FlightWork,
}

/// (Ω, Ω of D, fault index, h) bits of a modal contact map.
pub(super) type ModalKey = (u64, u64, u64, u64);

/// A simulation's use of a [`ModalStepper`]: the shared map plus its own buffers.
#[derive(Debug, Clone)]
pub(super) struct ModalUse {
    pub(super) key: ModalKey,
    pub(super) map: Arc<ModalStepper>,
    pub(super) zeta: DVector<f64>,
    pub(super) y: DVector<f64>,
    pub(super) const_input: DVector<f64>,
    pub(super) f_start: DVector<f64>,
    /// The end force of the step before (extrapolated Newton start) and the start itself.
    pub(super) f_before: DVector<f64>,
    pub(super) f_guess: DVector<f64>,
    pub(super) contact: ContactWork,
}

impl FlightUse {
    fn heap_bytes(&self) -> usize {
        self.zeta0.len() * std::mem::size_of::<f64>() + self.work.heap_bytes() + self.map.heap_bytes(Arc::strong_count(&self.map))
    }
}

impl ModalUse {
    /// Own buffers plus this holder's share of the map.
    fn heap_bytes(&self) -> usize {
        let vectors = self.zeta.len() + self.y.len() + self.const_input.len() + self.f_start.len() + self.f_before.len() + self.f_guess.len();
        vectors * std::mem::size_of::<f64>() + self.contact.heap_bytes() + self.map.heap_bytes(Arc::strong_count(&self.map))
    }
}

/// Deepest step level of the adaptive full model: T_c / 2^20 ≈ 0.1 ns at 10 kHz.
pub(super) const MAX_LEVEL: u32 = 20;
/// Deepest bisection of a fixed step whose contact iteration failed (h / 1024).
pub(super) const MAX_BISECTIONS: u32 = 10;

impl Simulation {
    pub fn new(rotor: &Rotor, options: SimOptions) -> Result<Self, RotorError> {
        let invalid = |name: &'static str, expected: &str, got: String| RotorError::InvalidArgument { name, expected: expected.into(), got };
        if !(options.control_period.is_finite() && options.control_period > 0.0) {
            return Err(invalid("control_period", "a positive period in s", options.control_period.to_string()));
        }
        if !options.spin.is_finite() {
            return Err(invalid("spin", "a finite spin speed", options.spin.to_string()));
        }
        if !(options.sensor_noise >= 0.0 && options.sensor_noise.is_finite()) {
            return Err(invalid("sensor_noise", "a standard deviation in m, >= 0", options.sensor_noise.to_string()));
        }
        match options.model {
            ModelKind::Full { tolerance } if !(tolerance > 0.0) => {
                return Err(invalid("tolerance", "a positive local error bound in m", tolerance.to_string()));
            }
            ModelKind::Reduced { substeps, .. } if substeps == 0 => {
                return Err(invalid("substeps", "at least 1 substep per control period", "0".into()));
            }
            ModelKind::Reduced { substeps, .. } => {
                // Fixed steps must sample each revolution at least twice (|Ω| h < π), else the
                // unbalance force and gyroscopic coupling alias: the result would be meaningless.
                let h = options.control_period / substeps as f64;
                if options.spin.abs() * h >= std::f64::consts::PI {
                    return Err(invalid("spin", &format!("|spin| x step < pi (below {:.0} Hz for the step of {h:e} s)", 0.5 / h), format!("{} Hz", options.spin / (2.0 * std::f64::consts::PI))));
                }
            }
            _ => {}
        }
        if options.amb_model == AmbForceModel::BiasFlux {
            if let Some(a) = rotor.ambs.iter().find(|a| a.air_gap.is_none()) {
                return Err(invalid("amb_model", "'linear', or air_gap and bias_current for every [[amb]]", format!("'bias_flux' with AMB '{}' lacking them", a.name)));
            }
        }
        let mut rotor = rotor.clone();
        rotor.unbalance = options.unbalance;
        if options.rolling_tdbs {
            for t in &mut rotor.tdbs {
                if t.kind == TdbKind::Sleeve {
                    t.kind = TdbKind::Rolling(RollingElement::for_journal(t.radius));
                }
            }
        }
        if let Some(settings) = &options.amplifier {
            for a in &mut rotor.ambs {
                a.amplifier = Some(Amplifier::for_amb(a, settings));
            }
        }
        let spin_model = match options.spin_dynamics {
            None => None,
            Some(params) => {
                let inertia = params.polar_inertia.unwrap_or_else(|| rotor.polar_inertia());
                if !(inertia.is_finite() && inertia > 0.0) {
                    return Err(invalid("polar_inertia", "a positive polar inertia in kg m^2", inertia.to_string()));
                }
                if !(options.speed_quantum.is_finite() && options.speed_quantum > 0.0) {
                    return Err(invalid("speed_quantum", "a positive speed quantum in rad/s", options.speed_quantum.to_string()));
                }
                if !(params.drive_torque.is_finite() && params.windage_coefficient.is_finite() && params.windage_coefficient >= 0.0) {
                    return Err(invalid("spin_dynamics", "a finite drive torque and a windage coefficient >= 0", format!("{}, {}", params.drive_torque, params.windage_coefficient)));
                }
                Some(SpinModel { params, inertia, quantum: options.speed_quantum })
            }
        };
        for a in &rotor.ambs {
            if let Some(amp) = &a.amplifier {
                let ok = amp.inductance.is_finite() && amp.inductance > 0.0 && amp.resistance.is_finite() && amp.resistance >= 0.0
                    && amp.bus_voltage.is_finite() && amp.bus_voltage > 0.0
                    && match amp.current_loop { crate::model::CurrentLoop::Pi { bandwidth_hz } => bandwidth_hz.is_finite() && bandwidth_hz > 0.0, _ => true };
                if !ok {
                    return Err(invalid("amplifier", "L > 0 H, R >= 0 ohm, V_dc > 0 V (and a positive PI bandwidth)", format!("{amp:?} at AMB '{}'", a.name)));
                }
                if amp.resistance * a.max_current > amp.bus_voltage {
                    return Err(invalid("amplifier", "a bus voltage that can hold max_current (R x i_max <= V_dc)", format!("{} V for {} V at AMB '{}'", amp.bus_voltage, amp.resistance * a.max_current, a.name)));
                }
            }
        }
        let amplifiers: Vec<Option<Amplifier>> = rotor.ambs.iter().flat_map(|a| [a.amplifier, a.amplifier]).collect();
        let mats = assemble(&rotor);
        let local = LocalDofs::new(&rotor);
        let structure = match options.model {
            ModelKind::Full { .. } => Structure::full(&mats, &local, options.gravity),
            ModelKind::Reduced { modes, .. } => {
                let t = craig_bampton(&mats, &local.unique(), modes)?;
                Structure::projected(&mats, &local, options.gravity, t)
            }
        };
        let n_tdb = 2 * rotor.tdbs.len();
        let mut nonlinear_rows: Vec<usize> = (local.tdb..local.tdb + n_tdb).collect();
        if options.amb_model == AmbForceModel::BiasFlux {
            nonlinear_rows.extend(local.amb..local.amb + 2 * rotor.ambs.len());
        }
        let pn = DMatrix::from_fn(nonlinear_rows.len(), structure.n(), |i, j| structure.local[(nonlinear_rows[i], j)]);
        let fault = FaultMode::None;
        let stiffness = [FaultMode::None, FaultMode::PowerLoss, FaultMode::ControllerTrip]
            .map(|f| Arc::new(Self::stiffness_for(&rotor, &options, &local, &structure, f)));
        let damping = SharedCache::default();
        let d = damping.get_or_build(options.spin.to_bits(), || structure.damping(options.spin));
        let id = next_model_id();
        let mut hht = Hht::new(options.hht, structure.mass.clone(), d, options.spin.to_bits(), stiffness[fault_index(fault)].clone(),
                               (id << 2) | fault_index(fault) as u64, pn, structure.local.clone())?;
        hht.set_error_estimate(matches!(options.model, ModelKind::Full { .. }));
        let n = structure.n();
        let currents = vec![0.0; 2 * rotor.ambs.len()];
        let noise = (options.sensor_noise > 0.0).then(|| Normal::new(0.0, options.sensor_noise).expect("validated"));
        let n_local = local.len();
        let n_tdb_dofs = 2 * rotor.tdbs.len();
        let unbalance = rotor.unbalance;
        let has_amplifier = amplifiers.iter().any(Option::is_some);
        let n_channels = currents.len();
        let spin_state = spin_model.map(|_| SpinState {
            speed: options.spin,
            matrix_speed: options.spin,
            angle: unbalance.map_or(0.0, |u| u.phase),
            acceleration: 0.0,
        });
        let shared = Arc::new(SharedModel {
            negative_stiffness_scale: vec![1.0; rotor.ambs.len()],
            rotor: rotor.clone(), local, structure, nonlinear_rows, stiffness, damping, free_flight: SharedCache::default(), modal: SharedCache::default(),
            modal_flight: SharedCache::default(), spin: spin_model, amplifiers, id,
        });
        let mut sim = Self {
            run: SimState {
                state: HhtState::placeholder(n),
                time: 0.0,
                currents,
                fault,
                stats: vec![TdbStats { armed: true, ..Default::default() }; rotor.tdbs.len()],
                rng: ChaCha8Rng::seed_from_u64(options.seed),
                level: 0,
                steps: 0,
                diverged: None,
                unbalance,
                free_periods: 0,
                spin_state,
                race: vec![0.0; rotor.tdbs.len()],
                amp_state: if has_amplifier { vec![AmplifierState::default(); n_channels] } else { Vec::new() },
                coil: if has_amplifier { vec![0.0; n_channels] } else { Vec::new() },
                energy: EnergyLog::default(),
                modal: None,
            },
            hht,
            f_local: DVector::zeros(n_local),
            tdb_u: DVector::zeros(n_tdb_dofs),
            tdb_w: DVector::zeros(n_tdb_dofs),
            free_flight: None,
            free_flight_failed: None,
            last_forces: vec![TdbForce::default(); rotor.tdbs.len()],
            noise,
            spin: options.spin,
            amp_saved: if has_amplifier { vec![AmplifierState::default(); n_channels] } else { Vec::new() },
            free_flight_key: (0, 0),
            modal: None,
            modal_failed: None,
            plant: Arc::new(Plant::nominal(&rotor)),
            flight: None,
            flight_failed: None,
            modal_sensors: vec![0.0; 2 * rotor.ambs.len()],
            nominal: shared.clone(),
            shared,
            options,
        };
        sim.set_state(DVector::zeros(n), DVector::zeros(n));
        Ok(sim)
    }

    /// Commanded control currents, `[AMB₀ x, AMB₀ y, AMB₁ x, …]` (A); saturated at ±i_max and
    /// held until the next call (zero-order hold). NaN commands count as 0.
    pub fn set_currents(&mut self, currents: &[f64]) -> Result<(), RotorError> {
        if currents.len() != self.run.currents.len() {
            return Err(RotorError::InvalidArgument { name: "currents", expected: format!("{} values (x, y per AMB)", self.run.currents.len()), got: format!("{} values", currents.len()) });
        }
        // The HHT memory term holds f at the current time; keep it consistent with the new ZOH
        // (a modal state has no HHT state: it is rebuilt from the physical one on leaving).
        let hht_state = self.run.modal.is_none();
        let before = hht_state.then(|| self.external_local(self.run.time));
        for (j, a) in self.plant.ambs.iter().enumerate() {
            for axis in 0..2 {
                self.run.currents[2 * j + axis] = saturate(a, currents[2 * j + axis]);
            }
        }
        if let Some(before) = before {
            let delta = self.external_local(self.run.time) - before;
            self.hht.apply_local_force_jump(&mut self.run.state, &delta);
        }
        Ok(())
    }

    /// Switches the AMB fault mode (takes effect immediately).
    pub fn set_fault(&mut self, fault: FaultMode) {
        if fault != self.run.fault {
            self.sync_state();
            self.run.fault = fault;
            if fault != FaultMode::None {
                // Power loss or trip: the amplifiers stop driving (coils de-energised); they
                // restart from zero current when the fault ends.
                self.run.amp_state.iter_mut().for_each(|a| *a = AmplifierState::default());
                self.run.coil.iter_mut().for_each(|c| *c = 0.0);
            }
            self.set_hht_stiffness(fault);
            let (q, v) = (self.run.state.q.clone(), self.run.state.v.clone());
            self.set_state(q, v);
        }
    }

    /// Handles on the speed-dependent period maps this simulation holds (modal bases and maps,
    /// free-flight maps): while a handle lives, simulations at the same speed find the map in
    /// the shared caches instead of building it again (bitwise the same map).
    pub fn shared_maps(&self) -> SharedMaps {
        let mut out = SharedMaps { negative_stiffness_scale: self.shared.negative_stiffness_scale.clone(), ..Default::default() };
        if let Some(m) = &self.modal {
            out.modal.push((m.key, m.map.clone()));
        }
        if let Some(f) = &self.flight {
            out.modal.push((f.key.0, f.map.basis().clone()));
            out.flight.push((f.key, f.map.clone()));
        }
        if let Some(f) = &self.free_flight {
            let (spin, matrix_spin) = self.free_flight_key;
            out.free_flight.push(((spin, matrix_spin, self.options.control_period.to_bits()), f.shared_maps()));
        }
        out
    }

    /// Offers `maps` (taken from a simulation of the same rotor and options) to this
    /// simulation's shared caches, so that it uses them instead of building its own at their
    /// speeds; they are bitwise what it would build.
    pub fn adopt_maps(&self, maps: &SharedMaps) {
        let shared = &*self.shared;
        if maps.negative_stiffness_scale != shared.negative_stiffness_scale {
            return; // maps of another K (a plant with another k_s)
        }
        maps.modal.iter().for_each(|(k, m)| shared.modal.adopt(*k, m));
        maps.flight.iter().for_each(|(k, m)| shared.modal_flight.adopt(*k, m));
        maps.free_flight.iter().for_each(|(k, m)| shared.free_flight.adopt(*k, m));
    }

    /// Control periods integrated by the exact free-flight map so far (the rest used HHT).
    pub fn free_periods(&self) -> u64 {
        self.run.free_periods
    }

    /// The rotor as built; its `unbalance` is the one at construction (see [`Simulation::unbalance`]).
    pub fn rotor(&self) -> &Rotor {
        &self.shared.rotor
    }

    /// The unbalance simulated now (restart may have changed it).
    pub fn unbalance(&self) -> Option<Unbalance> {
        self.run.unbalance
    }

    /// D = C + Ω G at the current spin, in generalised coordinates.
    pub fn damping(&self) -> &DMatrix<f64> {
        self.hht.damping()
    }

    /// Heap bytes owned by this simulation alone, and bytes of the model data it shares with
    /// its clones (structure, reduction, stiffness variants, HHT model), as
    /// (own, shared). Counts the matrix and vector payloads, not allocator overhead.
    pub fn heap_bytes(&self) -> (usize, usize) {
        let f = std::mem::size_of::<f64>();
        let s = &self.run.state;
        let own_vectors = s.q.len() + s.v.len() + s.a.len() + s.q.len() + s.nonlinear_forces.len()
            + self.f_local.len() + self.tdb_u.len() + self.tdb_w.len() + self.run.currents.len();
        let own = own_vectors * f + self.hht.own_heap_bytes() + self.free_flight.as_ref().map_or(0, |m| m.heap_bytes())
            + self.modal.as_ref().map_or(0, |m| m.heap_bytes()) + self.flight.as_ref().map_or(0, |f| f.heap_bytes())
            + self.run.modal.as_ref().map_or(0, |m| m.zeta.len() * f) + self.modal_sensors.len() * f
            + self.run.stats.len() * std::mem::size_of::<TdbStats>() + self.last_forces.len() * std::mem::size_of::<TdbForce>();
        let st = &self.shared.structure;
        let structure = st.mass.len() + st.stiffness.len() + st.base_damping.len() + st.gyroscopic.len() + st.gravity.len()
            + st.local.len() + st.to_physical.as_ref().map_or(0, |t| t.len());
        let stiffness: usize = self.shared.stiffness.iter().map(|k| k.len()).sum();
        (own, (structure + stiffness) * f + self.hht.shared_heap_bytes())
    }

    pub fn options(&self) -> &SimOptions {
        &self.options
    }

    /// Simulated time (s).
    pub fn time(&self) -> f64 {
        self.run.time
    }

    /// Integration steps taken so far.
    pub fn steps(&self) -> u64 {
        self.run.steps
    }

    pub fn fault(&self) -> FaultMode {
        self.run.fault
    }

    /// Saturated currents currently held (A).
    pub fn currents(&self) -> &[f64] {
        &self.run.currents
    }

    /// Generalised state (q, q̇) — physical DoFs for the full model.
    pub fn generalised_state(&self) -> (DVector<f64>, DVector<f64>) {
        self.modal_qv().unwrap_or_else(|| (self.run.state.q.clone(), self.run.state.v.clone()))
    }

    /// Physical displacements and velocities of every DoF (reconstructed for the reduced model).
    pub fn physical_state(&self) -> (DVector<f64>, DVector<f64>) {
        let (q, v) = self.generalised_state();
        (self.shared.structure.physical(&q), self.shared.structure.physical(&v))
    }

    /// Displacements at the local DoFs (order of [`LocalDofs`]).
    pub fn local_displacements(&self) -> DVector<f64> {
        match self.modal_qv() {
            Some((q, _)) => &self.shared.structure.local * q,
            None => &self.shared.structure.local * &self.run.state.q,
        }
    }

    /// Displacements of the TDB centres `[TDB₀ x, TDB₀ y, …]` (m).
    pub fn tdb_displacements(&self) -> Vec<f64> {
        if self.run.modal.is_some() {
            // Kept current by every modal period (see `read_modal_outputs`).
            return self.tdb_u.as_slice().to_vec();
        }
        let u = self.local_displacements();
        u.as_slice()[self.shared.local.tdb..self.shared.local.tdb + self.tdb_u.len()].to_vec()
    }

    /// Sensor signals `[S₀ x, S₀ y, S₁ x, …]` (m), with noise if configured.
    pub fn sensors(&mut self) -> Vec<f64> {
        let mut out: Vec<f64> = if self.run.modal.is_some() {
            self.modal_sensors.clone()
        } else {
            let u = self.local_displacements();
            let n = 2 * self.shared.rotor.ambs.len();
            (0..n).map(|k| u[self.shared.local.sensor + k]).collect()
        };
        self.plant.add_bias(&mut out);
        if let Some(noise) = self.noise {
            for v in &mut out {
                *v += noise.sample(&mut self.run.rng);
            }
        }
        out
    }

    /// Sets the simulated plant ([`crate::sim::plant`]): AMB current gains and limits, sensor
    /// bias and noise level, TDB support stiffness, damping and μ_d, relative to the rotor file
    /// (which stays the nominal model). Takes effect at once (the state is kept, its
    /// acceleration recomputed); the held currents are re-saturated at the new limits. Not
    /// part of [`Simulation::snapshot`]: set it again after a restore. Linear AMB model only
    /// when a current gain differs from 1.
    pub fn set_plant(&mut self, variation: &PlantVariation) -> Result<(), RotorError> {
        let plant = Plant::new(&self.shared.rotor, variation)?;
        if !plant.unit_gain && self.options.amb_model != AmbForceModel::Linear {
            return Err(RotorError::InvalidArgument { name: "amb_current_stiffness_scale", expected: "1 with the bias-flux AMB model (its k_i also sets k_s)".into(), got: format!("{:?}", variation.amb_current_stiffness_scale) });
        }
        if !plant.nominal_negative_stiffness() && self.options.amb_model != AmbForceModel::Linear {
            return Err(RotorError::InvalidArgument { name: "amb_negative_stiffness_scale", expected: "1 with the bias-flux AMB model (its k_s follows from k_i, air gap and bias current)".into(), got: format!("{:?}", plant.negative_stiffness_scale) });
        }
        if !(variation.sensor_noise_m.is_finite() && variation.sensor_noise_m >= 0.0) {
            return Err(RotorError::InvalidArgument { name: "sensor_noise_m", expected: "a standard deviation >= 0 in m".into(), got: variation.sensor_noise_m.to_string() });
        }
        if *self.plant != plant {
            // (From a modal state too: `run.state` is stale there; read with the old model.)
            let (q, v) = self.generalised_state();
            let new_model = plant.negative_stiffness_scale != self.shared.negative_stiffness_scale;
            self.plant = Arc::new(plant);
            if new_model {
                self.use_model_of_plant();
            }
            let held = self.run.currents.clone();
            self.set_currents(&held)?;
            self.set_state(q, v);
        }
        self.noise = (variation.sensor_noise_m > 0.0).then(|| Normal::new(0.0, variation.sensor_noise_m).expect("validated"));
        Ok(())
    }

    /// Switches to the model of the plant's k_s: the nominal (shared) one, or a model of this
    /// simulation's own ([`SharedModel::with_negative_stiffness`]). Every period map and the
    /// HHT step matrices of the old K are dropped; the caller sets the state again.
    fn use_model_of_plant(&mut self) {
        self.shared = if self.plant.nominal_negative_stiffness() {
            self.nominal.clone()
        } else {
            Arc::new(self.nominal.with_negative_stiffness(&self.options, &self.plant.negative_stiffness_scale))
        };
        self.free_flight = None;
        self.free_flight_failed = None;
        self.free_flight_key = (0, 0);
        self.modal = None;
        self.modal_failed = None;
        self.flight = None;
        self.flight_failed = None;
        self.set_hht_stiffness(self.run.fault);
        // D from this model's cache (the same matrix: D does not depend on k_s).
        let spin = self.matrix_spin();
        self.set_hht_spin(spin);
    }

    /// The simulated plant's parameters: (AMBs with their current limits, current gain per
    /// channel, TDBs, sensor bias per channel).
    pub fn plant(&self) -> (&[Amb], &[f64], &[Tdb], &[f64]) {
        let p = &*self.plant;
        (&p.ambs, &p.current_gain, &p.tdbs, &p.sensor_bias)
    }

    /// Sensor velocities (m/s), noise-free.
    pub fn sensor_velocities(&self) -> Vec<f64> {
        let w = &self.shared.structure.local * self.generalised_state().1;
        (0..2 * self.shared.rotor.ambs.len()).map(|k| w[self.shared.local.sensor + k]).collect()
    }

    /// Forces of each TDB on the rotor at the current state.
    pub fn tdb_forces(&self) -> &[TdbForce] {
        &self.last_forces
    }

    pub fn tdb_stats(&self) -> &[TdbStats] {
        &self.run.stats
    }

    /// Current spin speed Ω (rad/s): the constant `options.spin`, or the spin state.
    pub fn spin(&self) -> f64 {
        self.spin
    }

    /// Spin state (speed, matrix speed, angle, acceleration); `None` at constant speed.
    pub fn spin_state(&self) -> Option<SpinState> {
        self.run.spin_state
    }

    /// Polar inertia I_p used by the spin dynamics (kg m²), if the speed is a state.
    pub fn spin_inertia(&self) -> Option<f64> {
        self.shared.spin.map(|m| m.inertia)
    }

    /// Race speeds of the TDBs (rad/s; 0 for sleeves).
    pub fn race_speeds(&self) -> &[f64] {
        &self.run.race
    }

    /// Coil currents `[AMB₀ x, AMB₀ y, …]` (A): the amplifier outputs, or the held commands
    /// without amplifier model.
    pub fn coil_currents(&self) -> &[f64] {
        self.applied_currents()
    }

    /// Energy dissipated since the last [`Simulation::reset_stats`] (only integrated with spin
    /// dynamics or rolling TDBs; zero otherwise).
    pub fn energy_log(&self) -> EnergyLog {
        self.run.energy
    }

    /// Local DoF layout.
    pub fn local_dofs(&self) -> &LocalDofs {
        &self.shared.local
    }

    /// The linear structure (M, K, C, G, P, …); D at the current spin is [`Simulation::damping`].
    pub fn structure(&self) -> &Structure {
        &self.shared.structure
    }

    pub(crate) fn nonlinear_rows(&self) -> &[usize] {
        &self.shared.nonlinear_rows
    }

    /// Nonlinear local forces of a non-rotating rotor at rest (zero velocity, no spin, so no
    /// friction) at the local displacements `u_local`.
    pub(crate) fn static_nonlinear_forces_at(&self, u_local: &DVector<f64>) -> Vec<f64> {
        let u: Vec<f64> = self.shared.nonlinear_rows.iter().map(|&r| u_local[r]).collect();
        let w = vec![0.0; u.len()];
        let mut f = vec![0.0; u.len()];
        let no_race = vec![0.0; self.run.race.len()];
        let forces = Forces { spin: 0.0, race: &no_race, ..self.forces() };
        forces.nonlinear(&u, &w, &mut f);
        f
    }

    /// Stiffness with the AMB negative stiffness of a fault mode (generalised coordinates).
    pub(crate) fn stiffness_with(&self, fault: FaultMode) -> DMatrix<f64> {
        (*self.shared.stiffness[fault_index(fault)]).clone()
    }

    /// Stiffness integrated now: K with the AMB negative stiffness of the current fault mode.
    pub fn current_stiffness(&self) -> &DMatrix<f64> {
        self.hht.stiffness()
    }

    /// Rows of the local DoFs with state-dependent forces (TDBs, and AMBs for bias flux).
    pub fn nonlinear_local_rows(&self) -> &[usize] {
        &self.shared.nonlinear_rows
    }
}
