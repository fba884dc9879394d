//! The shared model of a [`Simulation`] and the force laws the integrator evaluates.

use super::*;

/// The model data of a [`Simulation`] that no step, restart or fault changes: shared
/// read-only (one copy per batch of environments, whatever its size).
#[derive(Debug)]
pub(super) struct SharedModel {
    /// The rotor as built (its `unbalance` is the initial one; see [`Simulation::unbalance`]).
    pub(super) rotor: Rotor,
    pub(super) local: LocalDofs,
    pub(super) structure: Structure,
    /// Rows of P for the nonlinear local DoFs.
    pub(super) nonlinear_rows: Vec<usize>,
    /// K with the AMB negative stiffness of each fault mode, in [`fault_index`] order.
    pub(super) stiffness: [Arc<DMatrix<f64>>; 3],
    /// D = C + Ω G per spin speed (key: Ω bits), shared by the simulations at that speed.
    pub(super) damping: SharedCache<u64, DMatrix<f64>>,
    /// Free-flight period maps per (Ω, Ω of D, control period) bits.
    pub(super) free_flight: SharedCache<(u64, u64, u64), FreeFlightMaps>,
    /// Modal contact maps per [`ModalKey`].
    pub(super) modal: SharedCache<ModalKey, ModalStepper>,
    /// Modal free-flight maps per [`FlightKey`].
    pub(super) modal_flight: SharedCache<FlightKey, ModalFlight>,
    /// Spin dynamics, if the speed is a state.
    pub(super) spin: Option<SpinModel>,
    /// γ per AMB of `stiffness` (all ones: the rotor file's k_s; sim::plant).
    pub(super) negative_stiffness_scale: Vec<f64>,
    /// Unique per model (the HHT's stiffness key: its step matrices belong to one K).
    pub(super) id: u64,
    /// Amplifier of each current channel `[AMB₀ x, AMB₀ y, …]` (None: ideal currents).
    pub(super) amplifiers: Vec<Option<Amplifier>>,
}

/// A fresh [`SharedModel::id`].
pub(super) fn next_model_id() -> u64 {
    static NEXT: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    NEXT.fetch_add(1, std::sync::atomic::Ordering::Relaxed)
}

impl SharedModel {
    /// This model with the AMB negative stiffness scaled by γ per AMB: its own K per fault
    /// mode and empty caches (D, the period maps: built on use for this K); the rest shared
    /// by value. The rotor stays the rotor file's (the controllers' nominal model).
    pub(super) fn with_negative_stiffness(&self, options: &SimOptions, scale: &[f64]) -> Self {
        let mut scaled = self.rotor.clone();
        for (a, &g) in scaled.ambs.iter_mut().zip(scale) {
            a.displacement_stiffness *= g;
        }
        let stiffness = [FaultMode::None, FaultMode::PowerLoss, FaultMode::ControllerTrip]
            .map(|f| Arc::new(Simulation::stiffness_for(&scaled, options, &self.local, &self.structure, f)));
        Self {
            rotor: self.rotor.clone(),
            local: self.local.clone(),
            structure: self.structure.clone(),
            nonlinear_rows: self.nonlinear_rows.clone(),
            stiffness,
            damping: SharedCache::default(),
            free_flight: SharedCache::default(),
            modal: SharedCache::default(),
            modal_flight: SharedCache::default(),
            spin: self.spin,
            amplifiers: self.amplifiers.clone(),
            negative_stiffness_scale: scale.to_vec(),
            id: next_model_id(),
        }
    }

    /// The HHT's key of K in `fault`: the model and the fault mode.
    pub(super) fn stiffness_key(&self, fault: FaultMode) -> u64 {
        (self.id << 2) | fault_index(fault) as u64
    }

    fn damping_at(&self, spin: f64) -> Arc<DMatrix<f64>> {
        self.damping.get_or_build(spin.to_bits(), || self.structure.damping(spin))
    }
}

pub(super) fn fault_index(fault: FaultMode) -> usize {
    match fault {
        FaultMode::None => 0,
        FaultMode::PowerLoss => 1,
        FaultMode::ControllerTrip => 2,
    }
}

/// Nonlinear local forces: TDB contact, and AMBs when the bias-flux model is used.
pub(super) struct Forces<'a> {
    pub(super) tdbs: &'a [Tdb],
    pub(super) ambs: &'a [Amb],
    pub(super) spin: f64,
    /// Bias-flux AMB forces are nonlinear (rows after the TDB block); linear AMBs are external.
    pub(super) bias_flux: bool,
    pub(super) fault: FaultMode,
    /// Coil currents (the commands without amplifier model).
    pub(super) currents: &'a [f64],
    /// Race speeds of rolling TDBs at the start of the step (rad/s; unused for sleeves).
    pub(super) race: &'a [f64],
    /// Step length (s) for the implicit race update of rolling TDBs.
    pub(super) h: f64,
}

impl LocalForces for Forces<'_> {
    fn n_nonlinear(&self) -> usize {
        2 * self.tdbs.len() + if self.bias_flux { 2 * self.ambs.len() } else { 0 }
    }

    fn nonlinear(&self, u: &[f64], w: &[f64], f: &mut [f64]) {
        for (i, t) in self.tdbs.iter().enumerate() {
            let r = match &t.kind {
                TdbKind::Sleeve => tdb_force(t, u[2 * i], u[2 * i + 1], w[2 * i], w[2 * i + 1], self.spin),
                TdbKind::Rolling(re) => rolling_tdb_force(t, re, u[2 * i], u[2 * i + 1], w[2 * i], w[2 * i + 1], self.spin, self.race[i], self.h).0,
            };
            f[2 * i] = r.fx;
            f[2 * i + 1] = r.fy;
        }
        if self.bias_flux {
            let o = 2 * self.tdbs.len();
            for (j, a) in self.ambs.iter().enumerate() {
                for axis in 0..2 {
                    let k = o + 2 * j + axis;
                    f[k] = amb_force(a, AmbForceModel::BiasFlux, self.fault, u[k], self.currents[2 * j + axis]);
                }
            }
        }
    }
}

#[allow(clippy::too_many_arguments)]
/// The force laws of the simulated `plant` (its TDBs and current limits; crate::sim::plant).
pub(super) fn forces_of<'a>(plant: &'a Plant, options: &SimOptions, fault: FaultMode, currents: &'a [f64], spin: f64, race: &'a [f64], h: f64) -> Forces<'a> {
    Forces {
        tdbs: &plant.tdbs,
        ambs: &plant.ambs,
        spin,
        bias_flux: options.amb_model == AmbForceModel::BiasFlux,
        fault,
        currents,
        race,
        h,
    }
}

/// Spin speed as a state ([`SpinDynamics`]): the parameters and I_p resolved at build time.
#[derive(Debug, Clone, Copy)]
pub(super) struct SpinModel {
    pub(super) params: SpinDynamics,
    /// I_p (kg m²).
    pub(super) inertia: f64,
    /// Speed quantum δ of the matrices (rad/s).
    pub(super) quantum: f64,
}

impl Simulation {
    pub(super) fn set_hht_stiffness(&mut self, fault: FaultMode) {
        self.hht.set_stiffness(self.shared.stiffness[fault_index(fault)].clone(), self.shared.stiffness_key(fault));
    }

    /// Sets D = C + Ω G at Ω = `spin` (the matrix speed).
    pub(super) fn set_hht_spin(&mut self, spin: f64) {
        self.hht.set_damping(self.shared.damping_at(spin), spin.to_bits());
    }

    /// K in generalised coordinates with the linear AMB negative stiffness −k_s on the
    /// actuator DoFs (K − k_s Paᵀ Pa), as the fault mode requires.
    pub(super) fn stiffness_for(rotor: &Rotor, options: &SimOptions, local: &LocalDofs, s: &Structure, fault: FaultMode) -> DMatrix<f64> {
        let mut k = s.stiffness.clone();
        for (j, a) in rotor.ambs.iter().enumerate() {
            let ks = linear_negative_stiffness(a, options.amb_model, fault);
            if ks != 0.0 {
                for axis in 0..2 {
                    let row = s.local.row(local.amb + 2 * j + axis);
                    k -= row.transpose() * row * ks;
                }
            }
        }
        k
    }
}
