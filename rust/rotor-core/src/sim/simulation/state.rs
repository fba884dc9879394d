//! The time-varying state of a [`Simulation`] (one struct, serialised as its snapshot),
//! TDB statistics, and restarts.

use super::*;

/// Running statistics of one TDB since the last [`Simulation::reset_stats`].
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct TdbStats {
    /// Largest force magnitude (N).
    pub peak_force: f64,
    /// Largest |f_x| (N).
    pub peak_fx: f64,
    /// Largest |f_y| (N).
    pub peak_fy: f64,
    /// Rising crossings of the impact threshold (10 kN by default); re-armed once the force
    /// falls below half the threshold, so one bounce counts once.
    pub impacts: u32,
    /// Largest force magnitude since the last [`Simulation::reset_window`] (N): the peak
    /// within one environment step.
    pub window_peak: f64,
    pub(super) armed: bool,
}

impl TdbStats {
    pub(super) fn update(&mut self, f: &TdbForce, threshold: f64) {
        let magnitude = f.fx.hypot(f.fy);
        self.peak_force = self.peak_force.max(magnitude);
        self.window_peak = self.window_peak.max(magnitude);
        self.peak_fx = self.peak_fx.max(f.fx.abs());
        self.peak_fy = self.peak_fy.max(f.fy.abs());
        if self.armed && magnitude > threshold {
            self.impacts += 1;
            self.armed = false;
        } else if !self.armed && magnitude < 0.5 * threshold {
            self.armed = true;
        }
    }
}

/// The time-varying spin state (only with spin dynamics).
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct SpinState {
    /// Ω (rad/s).
    pub speed: f64,
    /// Ω_q: the speed of the matrices D = C + Ω_q G (rad/s), |Ω − Ω_q| ≤ δ/2 once requantised.
    pub matrix_speed: f64,
    /// Rotation angle of the unbalance θ = φ + ∫ Ω dt (rad).
    pub angle: f64,
    /// Ω̇ of the last step (rad/s²).
    pub acceleration: f64,
}

/// Energy dissipated since the last [`Simulation::reset_stats`] (J), integrated over the
/// integration steps by the trapezoidal rule.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct EnergyLog {
    /// By the sliding friction at the TDBs: ∫ −F_t v_r dt.
    pub friction_j: f64,
    /// By the race drag of rolling TDBs: ∫ T_drag ω dt.
    pub race_drag_j: f64,
    /// Work of the drive torque and of the windage on the spin: ∫ (T_drive − c_w Ω|Ω|) Ω dt.
    pub spin_drive_j: f64,
    /// Powers at the last step end (W): friction, race drag.
    pub(super) last_power: [f64; 2],
}

/// The time-varying part of a [`Simulation`] (everything a restart changes or a step
/// advances), one struct held by the simulation and serialised as its snapshot; the model
/// itself is rebuilt from the rotor and options.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SimState {
    /// Generalised displacements, velocities and accelerations (HHT).
    pub(super) state: HhtState,
    /// t (s).
    pub(super) time: f64,
    /// Commanded (ZOH) currents [AMB₀ x, AMB₀ y, …] (A).
    pub(super) currents: Vec<f64>,
    pub(super) fault: FaultMode,
    /// Per-TDB statistics since the last reset.
    pub(super) stats: Vec<TdbStats>,
    /// Sensor-noise generator.
    pub(super) rng: ChaCha8Rng,
    /// Adaptive step level k (h = T_c / 2^k) of the full model.
    pub(super) level: u32,
    pub(super) steps: u64,
    pub(super) diverged: Option<String>,
    /// Current unbalance (restart may change it).
    pub(super) unbalance: Option<Unbalance>,
    /// Control periods integrated by the free-flight map.
    #[serde(default)]
    pub(super) free_periods: u64,
    /// Spin state (only with spin dynamics).
    #[serde(default)]
    pub(super) spin_state: Option<SpinState>,
    /// Race speed of each TDB (rad/s; 0 for sleeves).
    #[serde(default)]
    pub(super) race: Vec<f64>,
    /// Amplifier state per current channel (only with an amplifier model).
    #[serde(default, rename = "amplifiers")]
    pub(super) amp_state: Vec<AmplifierState>,
    /// Coil currents used by the force laws (with an amplifier model).
    #[serde(default)]
    pub(super) coil: Vec<f64>,
    #[serde(default)]
    pub(super) energy: EnergyLog,
    /// The state in modal coordinates, while the modal integrator carries it from period to
    /// period (`integrator = "modal"`); `state` is then stale and rebuilt from it on leaving.
    #[serde(default)]
    pub(super) modal: Option<ModalState>,
}

/// The state as modal coordinates ζ of the modal map `key` (see [`crate::sim::modal_step`]):
/// [q; q̇] = T (ζ + Re(X a e^{iθ(t)})).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ModalState {
    pub(super) key: ModalKey,
    pub(super) zeta: DVector<f64>,
}

/// A [`Simulation`]'s snapshot: its state and the speed it was restarted at. Restoring it into
/// a simulation of the same rotor and options continues bitwise as the original would.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SimSnapshot {
    /// `options.spin` (rad/s): the constant (or initial) speed of the last restart.
    pub(super) spin: f64,
    /// (Nested, not flattened: serde's flattening cannot carry the generator's u128 state.)
    pub(super) run: SimState,
}

impl Simulation {
    /// Sets the generalised state (q, q̇) and recomputes the consistent acceleration.
    pub fn set_state(&mut self, q: DVector<f64>, v: DVector<f64>) {
        self.run.modal = None;
        let f = self.external(self.run.time);
        self.run.state = self.hht.initial_state(q, v, &f, &self.forces());
        self.refresh_tdb_forces();
    }

    /// Back to t = 0 at rest at the origin for a new episode: spin Ω (rad/s), unbalance
    /// (magnitude kg m and phase rad at the rotor file's [unbalance] node), sensor-noise seed;
    /// currents zero, no fault, statistics cleared. The model (reduction, factorisations of
    /// speed-independent parts) is kept; D = C + Ω G is rebuilt.
    pub fn restart(&mut self, spin: f64, unbalance: Option<(f64, f64)>, noise_seed: u64) -> Result<(), RotorError> {
        if !spin.is_finite() {
            return Err(RotorError::InvalidArgument { name: "spin", expected: "a finite spin speed".into(), got: spin.to_string() });
        }
        self.run.unbalance = match (unbalance, self.shared.local.unbalance) {
            (None, _) => None,
            (Some((magnitude, _)), None) if magnitude == 0.0 => None,
            (Some((magnitude, phase)), Some(_)) => {
                if !(magnitude.is_finite() && magnitude >= 0.0 && phase.is_finite()) {
                    return Err(RotorError::InvalidArgument { name: "unbalance", expected: "a finite magnitude >= 0 kg m and a finite phase".into(), got: format!("{magnitude}, {phase}") });
                }
                let node = self.options.unbalance.map(|u| u.node).expect("unbalance node exists when its local DoFs do");
                Some(Unbalance { node, magnitude, phase })
            }
            (Some((magnitude, _)), None) => {
                return Err(RotorError::InvalidArgument { name: "unbalance", expected: "an [unbalance] entry in the rotor file naming the node".into(), got: format!("{magnitude} kg m on a rotor without one") });
            }
        };
        self.run.modal = None; // the state is reset below
        self.options.spin = spin;
        self.spin = spin;
        self.set_hht_spin(spin);
        if self.shared.spin.is_some() {
            let angle = self.run.unbalance.map_or(0.0, |u| u.phase);
            self.run.spin_state = Some(SpinState { speed: spin, matrix_speed: spin, angle, acceleration: 0.0 });
        }
        self.run.race.iter_mut().for_each(|w| *w = 0.0);
        self.run.time = 0.0;
        self.run.currents.iter_mut().for_each(|c| *c = 0.0);
        self.run.amp_state.iter_mut().for_each(|a| *a = AmplifierState::default());
        self.run.coil.iter_mut().for_each(|c| *c = 0.0);
        self.set_fault(FaultMode::None);
        self.reset_stats();
        self.run.rng = ChaCha8Rng::seed_from_u64(noise_seed);
        self.run.level = 0;
        self.run.diverged = None;
        let n = self.shared.structure.n();
        self.set_state(DVector::zeros(n), DVector::zeros(n));
        Ok(())
    }

    /// A fresh sensor-noise generator seeded with `seed`, as [`Simulation::restart`] seeds it.
    pub fn reseed_noise(&mut self, seed: u64) {
        self.run.rng = ChaCha8Rng::seed_from_u64(seed);
    }

    pub fn snapshot(&self) -> SimSnapshot {
        SimSnapshot { spin: self.options.spin, run: self.run.clone() }
    }

    /// Restores a [`SimSnapshot`] taken from a simulation of the same rotor and options.
    pub fn restore(&mut self, snapshot: SimSnapshot) -> Result<(), RotorError> {
        let SimSnapshot { spin, run: mut s } = snapshot;
        let n = self.shared.structure.n();
        let mine = &self.run;
        if s.state.q.len() != n || s.currents.len() != mine.currents.len() || s.stats.len() != mine.stats.len()
            || (s.unbalance.is_some() && self.shared.local.unbalance.is_none())
        {
            return Err(RotorError::InvalidArgument { name: "snapshot", expected: format!("a snapshot of this model ({n} coordinates)"), got: format!("{} coordinates", s.state.q.len()) });
        }
        if (s.spin_state.is_some() && self.shared.spin.is_none())
            || (!s.race.is_empty() && s.race.len() != mine.race.len())
            || (!s.amp_state.is_empty() && s.amp_state.len() != mine.amp_state.len())
        {
            return Err(RotorError::InvalidArgument { name: "snapshot", expected: "a snapshot of a simulation with the same options (spin dynamics, TDB kinds, amplifiers)".into(), got: "another configuration".into() });
        }
        // Older snapshots (or other options) may lack the optional parts: fill them as a
        // restart would.
        s.spin_state = match (self.shared.spin, s.spin_state) {
            (Some(_), Some(st)) => Some(st),
            (Some(_), None) => Some(SpinState { speed: spin, matrix_speed: spin, angle: s.unbalance.map_or(0.0, |u| u.phase), acceleration: 0.0 }),
            (None, _) => None,
        };
        if s.race.is_empty() {
            s.race = vec![0.0; mine.race.len()];
        }
        if mine.amp_state.is_empty() {
            s.amp_state.clear();
            s.coil = mine.coil.clone();
        } else {
            if s.amp_state.is_empty() {
                s.amp_state = vec![AmplifierState::default(); mine.amp_state.len()];
            }
            s.coil = s.amp_state.iter().map(|a| a.current).collect();
        }
        self.options.spin = spin;
        self.spin = s.spin_state.map_or(spin, |st| st.speed);
        self.run = s;
        let matrix_spin = self.matrix_spin();
        self.set_hht_spin(matrix_spin);
        self.set_hht_stiffness(self.run.fault);
        if let Some(key) = self.run.modal.as_ref().map(|m| m.key) {
            // The state is modal: attach its map (rebuilt bitwise if no holder has it).
            if self.attach_modal(key).is_none() {
                return Err(RotorError::InvalidArgument { name: "snapshot", expected: "a snapshot whose modal map this simulation can build".into(), got: format!("{key:?}") });
            }
        }
        self.refresh_tdb_forces();
        Ok(())
    }

    /// Starts a new window for [`TdbStats::window_peak`].
    pub fn reset_window(&mut self) {
        for s in &mut self.run.stats {
            s.window_peak = 0.0;
        }
    }

    pub fn reset_stats(&mut self) {
        for s in &mut self.run.stats {
            *s = TdbStats { armed: true, ..Default::default() };
        }
        self.run.energy = EnergyLog::default();
        if self.shared.spin.is_some() || self.has_rolling() {
            let (p_friction, p_drag) = self.dissipation_powers();
            self.run.energy.last_power = [p_friction, p_drag];
        }
    }

    /// Starts new statistics mid-run (e.g. at power return) without disturbing the bounce in
    /// progress: peaks and impact counts restart, but the current step's window peak and the
    /// impact counter's arming are kept, so a bounce above the threshold at this moment is not
    /// counted a second time and the step still reports its force.
    pub fn split_stats(&mut self) {
        for s in &mut self.run.stats {
            *s = TdbStats { armed: s.armed, window_peak: s.window_peak, ..Default::default() };
        }
    }
}
