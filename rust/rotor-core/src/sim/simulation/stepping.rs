//! One control period of a [`Simulation`]: HHT substeps or the exact free-flight map, the
//! adaptive full model, amplifiers, spin dynamics and TDB statistics.

use super::*;

impl Simulation {
    pub(super) fn forces(&self) -> Forces<'_> {
        forces_of(&self.plant, &self.options, self.run.fault, self.applied_currents(), self.spin, &self.run.race, 0.0)
    }

    /// The currents the force laws see: the coil currents with an amplifier model, else the
    /// held commands.
    pub(super) fn applied_currents(&self) -> &[f64] {
        if self.run.coil.is_empty() { &self.run.currents } else { &self.run.coil }
    }

    /// Advances the amplifiers by h towards the held commands (nothing without amplifiers).
    pub(super) fn advance_amplifiers(&mut self, h: f64) {
        if self.run.coil.is_empty() {
            return;
        }
        let shared = &*self.shared;
        for (k, amp) in shared.amplifiers.iter().enumerate() {
            match amp {
                Some(a) => self.run.amp_state[k] = amplifier::advance(a, self.run.amp_state[k], self.run.currents[k], h),
                None => self.run.amp_state[k] = AmplifierState { current: self.run.currents[k], integral: 0.0 },
            }
            self.run.coil[k] = self.run.amp_state[k].current;
        }
    }

    pub(super) fn save_amplifiers(&mut self) {
        if !self.run.coil.is_empty() {
            self.amp_saved.copy_from_slice(&self.run.amp_state);
        }
    }

    pub(super) fn restore_amplifiers(&mut self) {
        if !self.run.coil.is_empty() {
            self.run.amp_state.copy_from_slice(&self.amp_saved);
            for (c, s) in self.run.coil.iter_mut().zip(&self.run.amp_state) {
                *c = s.current;
            }
        }
    }

    /// Amplifiers in steady state at the held commands (coil current = command), e.g. for a
    /// start levitated on static currents.
    pub(crate) fn settle_amplifiers(&mut self) {
        if self.run.coil.is_empty() {
            return;
        }
        let before = self.external_local(self.run.time);
        for (k, amp) in self.shared.amplifiers.iter().enumerate() {
            let i = self.run.currents[k];
            self.run.amp_state[k] = match amp {
                Some(a) => AmplifierState::steady(a, i),
                None => AmplifierState { current: i, integral: 0.0 },
            };
            self.run.coil[k] = i;
        }
        let delta = self.external_local(self.run.time) - before;
        self.hht.apply_local_force_jump(&mut self.run.state, &delta);
    }

    /// Whether the drive holds the speed now (spin dynamics with the hold-while-powered drive
    /// and the AMBs powered and controlled).
    pub(super) fn spin_held(&self) -> bool {
        match &self.shared.spin {
            None => true,
            Some(m) => m.params.drive == SpinDrive::HoldWhilePowered && self.run.fault == FaultMode::None,
        }
    }

    /// Rotation angle of the unbalance at time t ≥ the current time, and Ω̇.
    pub(super) fn unbalance_angle(&self, u: &Unbalance, t: f64) -> (f64, f64) {
        match &self.run.spin_state {
            None => (self.spin * t + u.phase, 0.0),
            Some(s) => (s.angle + s.speed * (t - self.run.time), s.acceleration),
        }
    }

    /// Spin update after an accepted step of length h (spin dynamics only): explicit in the
    /// torques at the end of the step, Ω₁ = Ω₀ + h (Σ R F_t + T_drive − c_w Ω₀|Ω₀|) / I_p; angle by
    /// the trapezoidal rule; D requantised once |Ω − Ω_q| > δ/2.
    pub(super) fn advance_spin(&mut self, h: f64) {
        let (Some(model), Some(mut st)) = (self.shared.spin, self.run.spin_state) else { return };
        let held = self.spin_held();
        let old = st.speed;
        if held {
            st.acceleration = 0.0;
        } else {
            let friction: f64 = self.last_forces.iter().zip(&self.shared.rotor.tdbs).map(|(f, t)| f.spin_torque(t)).sum();
            let external = model.params.drive_torque - model.params.windage_coefficient * old * old.abs();
            let torque = friction + external;
            st.acceleration = torque / model.inertia;
            st.speed = old + h * st.acceleration;
            // Work of the constant-over-the-step external torque on the turned angle.
            self.run.energy.spin_drive_j += external * 0.5 * h * (old + st.speed);
        }
        st.angle += 0.5 * h * (old + st.speed);
        self.spin = st.speed;
        if (st.speed - st.matrix_speed).abs() > 0.5 * model.quantum {
            st.matrix_speed = model.quantum * (st.speed / model.quantum).round();
            self.run.spin_state = Some(st);
            self.set_hht_spin(st.matrix_speed);
        } else {
            self.run.spin_state = Some(st);
        }
    }

    /// The speed of the matrices D = C + Ω G (Ω_q with spin dynamics, else Ω).
    pub(super) fn matrix_spin(&self) -> f64 {
        self.run.spin_state.map_or(self.spin, |s| s.matrix_speed)
    }

    /// State-independent local forces (linear-AMB current forces, unbalance) at time t.
    pub(super) fn external_local(&self, t: f64) -> DVector<f64> {
        let mut local = DVector::zeros(self.shared.local.len());
        self.write_external_local(t, &mut local);
        local
    }

    /// [`Simulation::external_local`] into a preallocated vector.
    pub(super) fn write_external_local(&self, t: f64, local: &mut DVector<f64>) {
        let layout = &self.shared.local;
        local.fill(0.0);
        if self.options.amb_model == AmbForceModel::Linear && self.run.fault == FaultMode::None {
            // k_i of the rotor file times the current entering the plant, α sat(i) (sim::plant).
            let (currents, plant) = (self.applied_currents(), &*self.plant);
            for (j, a) in plant.ambs.iter().enumerate() {
                for axis in 0..2 {
                    let k = 2 * j + axis;
                    local[layout.amb + k] = a.current_stiffness * plant.applied(k, saturate(a, currents[k]));
                }
            }
        }
        if let (Some(u), Some(o)) = (self.run.unbalance, layout.unbalance) {
            let amplitude = u.magnitude * self.spin * self.spin;
            let (angle, acceleration) = self.unbalance_angle(&u, t);
            local[o] += amplitude * angle.cos();
            local[o + 1] += amplitude * angle.sin();
            if acceleration != 0.0 {
                // Tangential part m e Ω̇ (−sin θ, cos θ) of a speed-varying unbalance.
                let tangential = u.magnitude * acceleration;
                local[o] -= tangential * angle.sin();
                local[o + 1] += tangential * angle.cos();
            }
        }
    }

    /// Gravity plus the state-independent local forces at time t, in generalised coordinates.
    pub(super) fn external(&self, t: f64) -> DVector<f64> {
        &self.shared.structure.gravity + self.shared.structure.local.transpose() * self.external_local(t)
    }

    /// Advances one control period. After a divergence every call returns the error again.
    pub fn step(&mut self) -> Result<(), RotorError> {
        if let Some(e) = &self.run.diverged {
            return Err(RotorError::Diverged { detail: e.clone() });
        }
        let model = self.options.model;
        let result = match model {
            ModelKind::Reduced { .. } if self.free_period() => Ok(()),
            ModelKind::Reduced { substeps, .. } => match self.modal_period(substeps) {
                Some(result) => result,
                None => {
                    self.sync_state();
                    let h = self.options.control_period / substeps as f64;
                    let t0 = self.run.time;
                    (1..=substeps).try_for_each(|k| self.substep(h, t0 + k as f64 * h))
                }
            },
            ModelKind::Full { tolerance } => {
                self.sync_state();
                self.adaptive_period(tolerance)
            }
        };
        if let Err(e) = result {
            let message = e.to_string();
            self.run.diverged = Some(message.clone());
            return Err(RotorError::Diverged { detail: message });
        }
        Ok(())
    }

    /// Integrates this control period with the exact free-flight map if that is enabled, the
    /// AMBs are linear and powered and the TDBs stay clear ([`super::free_flight`]). Returns
    /// false (nothing changed) otherwise.
    pub(super) fn free_period(&mut self) -> bool {
        // The map holds the speed and the currents constant over the period: not with a
        // varying speed or an amplifier model.
        if !(self.options.free_flight && self.run.fault == FaultMode::None && self.options.amb_model == AmbForceModel::Linear)
            || !self.run.coil.is_empty() || !self.spin_held()
        {
            return false;
        }
        if self.options.integrator == Integrator::Modal {
            if let Some(done) = self.modal_free_period() {
                return done;
            }
        }
        self.sync_state();
        let (spin, period) = (self.spin, self.options.control_period);
        let matrix_spin = self.matrix_spin();
        let key_spins = (spin.to_bits(), matrix_spin.to_bits());
        if !(self.free_flight.as_ref().is_some_and(|f| f.matches(spin, period)) && self.free_flight_key == key_spins) {
            let key = (spin.to_bits(), period.to_bits());
            if self.free_flight_failed == Some(key) {
                return false;
            }
            let maps = self.shared.free_flight.get_or_try_build((key_spins.0, key_spins.1, period.to_bits()), || self.build_free_flight());
            if maps.is_none() {
                self.free_flight_failed = Some(key);
            }
            self.free_flight = maps.map(|m| Box::new(FreeFlight::from_maps(m)));
            self.free_flight_key = key_spins;
        }
        let phasor = self.unbalance_phasor(self.run.time);
        let w = [phasor.re, phasor.im];
        // The map is built for the nominal k_i and is linear in the currents: it takes α sat(i).
        let currents = self.plant.applied_all(&self.run.currents);
        let Some(map) = self.free_flight.as_mut() else { return false };
        let Some((q, v)) = map.advance(&self.run.state.q, &self.run.state.v, w, &currents) else { return false };
        let (q, v) = (DVector::from_column_slice(q), DVector::from_column_slice(v));
        self.run.time += period;
        self.run.steps += 1;
        self.run.free_periods += 1;
        if let Some(st) = self.run.spin_state.as_mut() {
            st.angle += spin * period; // held speed
            st.acceleration = 0.0;
        }
        self.coast_races(period);
        self.set_state(q, v);
        // Zero TDB forces: statistics re-arm exactly as after an HHT step out of contact.
        for (i, f) in self.last_forces.iter().enumerate() {
            self.run.stats[i].update(f, self.options.impact_threshold);
        }
        true
    }

    /// The levitated period of `integrator = "modal"` on the modal state ([`crate::sim::modal_flight`]):
    /// `None` where that map does not apply or cannot be built (the dense map is used), else
    /// whether the period was taken (false: the TDBs may touch; the contact integrator goes on
    /// from the same modal state).
    fn modal_free_period(&mut self) -> Option<bool> {
        let ModelKind::Reduced { substeps, .. } = self.options.model else { return None };
        if self.has_rolling() {
            return None;
        }
        let period = self.options.control_period;
        let h = period / substeps as f64;
        let key = self.modal_key(h);
        self.sync_state_unless(key);
        self.ensure_modal(h)?;
        self.ensure_flight(key, period)?;
        let mut fl = self.flight.take().expect("ensure_flight succeeded");
        let t0 = self.run.time;
        match &self.run.modal {
            Some(m) => fl.zeta0.copy_from(&m.zeta),
            None => {
                let unbalance = self.unbalance_phasor(t0);
                fl.map.basis().to_modal(&self.run.state.q, &self.run.state.v, unbalance, &mut fl.zeta0);
            }
        }
        let accepted = fl.map.advance(&fl.zeta0, &self.plant.applied_all(&self.run.currents), self.unbalance_phasor(t0), &mut fl.work);
        if accepted {
            match &mut self.run.modal {
                Some(m) => m.zeta.copy_from(&fl.work.zeta),
                None => self.run.modal = Some(ModalState { key, zeta: fl.work.zeta.clone() }),
            }
        }
        self.flight = Some(fl);
        if !accepted {
            return Some(false);
        }
        self.run.time += period;
        self.run.steps += 1;
        self.run.free_periods += 1;
        if let Some(st) = self.run.spin_state.as_mut() {
            st.angle += self.spin * period; // held speed
            st.acceleration = 0.0;
        }
        self.refresh_tdb_forces();
        // Zero TDB forces: statistics re-arm exactly as after a step out of contact.
        for (i, f) in self.last_forces.iter().enumerate() {
            self.run.stats[i].update(f, self.options.impact_threshold);
        }
        Some(true)
    }

    /// Looks up (or builds) the modal free-flight map for the modal map `key` in use.
    fn ensure_flight(&mut self, key: ModalKey, period: f64) -> Option<()> {
        let fkey: FlightKey = (key, period.to_bits());
        if self.flight.as_ref().is_some_and(|f| f.key == fkey) {
            return Some(());
        }
        if self.flight_failed == Some(fkey) {
            return None;
        }
        let basis = self.modal.as_ref().filter(|m| m.key == key)?.map.clone();
        let clearance = self.shared.rotor.tdbs.iter().map(|t| t.clearance).collect();
        let spin = self.spin;
        let Some(map) = self.shared.modal_flight.get_or_try_build(fkey, || ModalFlight::new(basis, period, spin, clearance)) else {
            self.flight_failed = Some(fkey);
            return None;
        };
        let dim = 2 * self.shared.structure.n();
        self.flight = Some(Box::new(FlightUse { key: fkey, map, zeta0: DVector::zeros(dim), work: FlightWork::new(dim, self.tdb_u.len()) }));
        Some(())
    }

    /// The key of the modal map at the current speed and fault mode for steps of length h.
    fn modal_key(&self, h: f64) -> ModalKey {
        (self.spin.to_bits(), self.matrix_spin().to_bits(), fault_index(self.run.fault) as u64, h.to_bits())
    }

    /// Attaches the modal map `key` (a restored modal state's); `None` if it cannot be built.
    pub(super) fn attach_modal(&mut self, key: ModalKey) -> Option<()> {
        self.ensure_modal(f64::from_bits(key.3))?;
        let ok = self.modal.as_ref().is_some_and(|m| m.key == key) && self.run.modal.as_ref().is_some_and(|m| m.zeta.len() == 2 * self.shared.structure.n());
        ok.then_some(())
    }

    /// (q, q̇) of the modal state, if the state is modal.
    pub(super) fn modal_qv(&self) -> Option<(DVector<f64>, DVector<f64>)> {
        let ms = self.run.modal.as_ref()?;
        let mu = self.modal.as_ref().filter(|m| m.key == ms.key).expect("a modal state keeps its map attached");
        let dim = ms.zeta.len();
        let (mut x, mut work) = (DVector::zeros(dim), DVector::zeros(dim));
        mu.map.from_modal(&ms.zeta, self.unbalance_phasor(self.run.time), &mut x, &mut work);
        let n = dim / 2;
        Some((x.rows(0, n).into_owned(), x.rows(n, n).into_owned()))
    }

    /// Leaves the modal state (if it is): the physical state from ζ, with the HHT state made
    /// consistent with it.
    pub(super) fn sync_state(&mut self) {
        if let Some((q, v)) = self.modal_qv() {
            self.set_state(q, v);
        }
    }

    /// Leaves a modal state of another map than `key` (a new speed, fault mode or step).
    fn sync_state_unless(&mut self, key: ModalKey) {
        if self.run.modal.as_ref().is_some_and(|m| m.key != key) {
            self.sync_state();
        }
    }

    /// `tdb_u`, `tdb_w` and the sensors from the modal state.
    fn read_modal_outputs(&mut self) {
        let unbalance = self.unbalance_phasor(self.run.time);
        let ms = self.run.modal.as_ref().expect("modal state");
        let mu = self.modal.as_ref().filter(|m| m.key == ms.key).expect("a modal state keeps its map attached");
        let (out_t, unb_out) = mu.map.outputs_t();
        let n_c = self.tdb_u.len();
        for j in 0..n_c {
            self.tdb_u[j] = out_t.column(j).dot(&ms.zeta) + (unb_out[j] * unbalance).re;
            self.tdb_w[j] = out_t.column(n_c + j).dot(&ms.zeta) + (unb_out[n_c + j] * unbalance).re;
        }
        mu.map.sensors(&ms.zeta, unbalance, &mut self.modal_sensors);
    }

    pub(super) fn build_free_flight(&self) -> Option<FreeFlightMaps> {
        FreeFlightMaps::new(&self.period_model(FaultMode::None), self.spin, self.options.control_period)
    }

    /// The linear model of a control period in `fault` at the current D: K of that fault
    /// mode, and the held currents' force rows (k_i) only while powered (see
    /// write_external_local); the TDB rows and clearances.
    fn period_model(&self, fault: FaultMode) -> FreeFlightModel<'_> {
        let shared = &*self.shared;
        let (st, layout) = (&shared.structure, &shared.local);
        let channels = if fault == FaultMode::None { self.run.currents.len() } else { 0 };
        let amb_force_rows = DMatrix::from_fn(channels, st.n(), |k, j| st.local[(layout.amb + k, j)] * shared.rotor.ambs[k / 2].current_stiffness);
        FreeFlightModel {
            mass: &st.mass,
            damping: self.hht.damping(),
            stiffness: &shared.stiffness[fault_index(fault)],
            gravity: &st.gravity,
            amb_force_rows,
            unbalance_rows: layout.unbalance.map(|o| st.local.rows(o, 2).into_owned()),
            p_tdb: st.local.rows(layout.tdb, 2 * shared.rotor.tdbs.len()).into_owned(),
            clearance: shared.rotor.tdbs.iter().map(|t| t.clearance).collect(),
        }
    }

    /// Integrates this control period with the modal contact map ([`crate::sim::modal_step`],
    /// `integrator = "modal"`) where it applies: reduced model, linear AMBs, ideal currents,
    /// sleeve TDBs, a held speed. `None` (state unchanged) where it does not, where the map
    /// cannot be built, or where a contact iteration failed: the caller's HHT substeps then
    /// take the period (with their bisection).
    pub(super) fn modal_period(&mut self, substeps: usize) -> Option<Result<(), RotorError>> {
        if self.options.integrator != Integrator::Modal || self.options.amb_model != AmbForceModel::Linear
            || !self.run.coil.is_empty() || !self.spin_held() || self.has_rolling()
        {
            return None;
        }
        let h = self.options.control_period / substeps as f64;
        self.sync_state_unless(self.modal_key(h));
        self.ensure_modal(h)?;
        let saved = self.run.clone();
        match self.modal_substeps(h, substeps) {
            Ok(true) => Some(Ok(())),
            Ok(false) => {
                self.run = saved;
                self.refresh_tdb_forces();
                None
            }
            Err(e) => Some(Err(e)),
        }
    }

    /// Looks up (or builds) the modal map at the current speed, fault mode and step h.
    fn ensure_modal(&mut self, h: f64) -> Option<()> {
        let key = self.modal_key(h);
        if self.modal.as_ref().is_some_and(|m| m.key == key) {
            return Some(());
        }
        if self.modal_failed == Some(key) {
            return None;
        }
        let Some(map) = self.shared.modal.get_or_try_build(key, || self.build_modal(h)) else {
            self.modal_failed = Some(key);
            self.modal = None;
            return None;
        };
        let (dim, n_c) = (2 * self.shared.structure.n(), map.n_contact());
        let z = DVector::zeros;
        self.modal = Some(Box::new(ModalUse {
            key, map, zeta: z(dim), y: z(2 * n_c), const_input: z(dim), f_start: z(n_c), f_before: z(n_c), f_guess: z(n_c),
            contact: ContactWork::new(n_c),
        }));
        Some(())
    }

    fn build_modal(&self, h: f64) -> Option<ModalStepper> {
        let omega = 2.0 * std::f64::consts::PI * crate::sim::modal_step::SHIFT_HZ;
        let sensor_rows = self.shared.structure.local.rows(self.shared.local.sensor, 2 * self.shared.rotor.ambs.len()).into_owned();
        let mut model = ModalModel { linear: self.period_model(self.run.fault), shift: 0.0, spin: self.spin, sensor_rows };
        // Powered, the AMB stiffness makes K regular and the linear part is integrated exactly
        // out of contact; without it (or if that basis is ill-conditioned) the shift springs
        // remove the rigid-body modes, at the price of holding s u first-order too.
        if self.run.fault == FaultMode::None {
            if let Some(map) = ModalStepper::new(&model, h).ok().flatten() {
                return Some(map);
            }
        }
        let rotor = &self.shared.rotor;
        model.shift = rotor.total_mass() * omega * omega / rotor.tdbs.len().max(1) as f64;
        ModalStepper::new(&model, h).ok().flatten()
    }

    /// The unbalance force phasor m e Ω² e^{iθ(t)} (0 without unbalance), t ≥ the current time.
    fn unbalance_phasor(&self, t: f64) -> nalgebra::Complex<f64> {
        match (self.run.unbalance, self.shared.local.unbalance) {
            (Some(u), Some(_)) => {
                let a = u.magnitude * self.spin * self.spin;
                let angle = self.unbalance_angle(&u, t).0;
                nalgebra::Complex::new(a * angle.cos(), a * angle.sin())
            }
            _ => nalgebra::Complex::new(0.0, 0.0),
        }
    }

    /// The substeps of [`Simulation::modal_period`]; Ok(false) if a contact iteration failed
    /// (the state is then partly advanced: the caller restores it).
    fn modal_substeps(&mut self, h: f64, substeps: usize) -> Result<bool, RotorError> {
        let mut mu = self.modal.take().expect("ensure_modal succeeded");
        let result = self.modal_substeps_with(&mut mu, h, substeps);
        if matches!(result, Ok(true)) {
            // The state stays modal (no transform back): the next period goes on from ζ.
            match &mut self.run.modal {
                Some(m) => {
                    m.key = mu.key;
                    m.zeta.copy_from(&mu.zeta);
                }
                None => self.run.modal = Some(ModalState { key: mu.key, zeta: mu.zeta.clone() }),
            }
        }
        self.modal = Some(mu);
        if matches!(result, Ok(true)) {
            // The outputs and forces at the end state as a restored snapshot computes them.
            self.refresh_tdb_forces();
        }
        result
    }

    fn modal_substeps_with(&mut self, mu: &mut ModalUse, h: f64, substeps: usize) -> Result<bool, RotorError> {
        let n_c = mu.map.n_contact();
        let t0 = self.run.time;
        // A fresh iteration matrix per period: what a period computes depends only on the state
        // at its start, so a restored snapshot continues bitwise.
        mu.contact.forget_iteration_matrix();
        match self.run.modal.as_ref().filter(|m| m.key == mu.key) {
            // Modal already (tdb_u, tdb_w and the forces are current).
            Some(m) => mu.zeta.copy_from(&m.zeta),
            None => {
                mu.map.to_modal(&self.run.state.q, &self.run.state.v, self.unbalance_phasor(t0), &mut mu.zeta);
                self.read_tdb_state();
            }
        }
        // Built for the nominal k_i, linear in the currents: fed α sat(i) (sim::plant).
        mu.map.const_input(&self.plant.applied_all(&self.run.currents), &mut mu.const_input);
        // F̃ at the start: the contact law's forces at the state, plus s u.
        for (i, f) in self.last_forces.iter().enumerate() {
            mu.f_start[2 * i] = f.fx;
            mu.f_start[2 * i + 1] = f.fy;
        }
        mu.f_start.axpy(mu.map.shift(), &self.tdb_u, 1.0);
        let mut in_contact = self.last_forces.iter().any(|f| f.fx != 0.0 || f.fy != 0.0);
        let mut was_in_contact = false;
        let (tol, max_it) = (self.options.hht.newton_tolerance, self.options.hht.max_newton_iterations);
        // mu.zeta holds the running prediction (the state without the last end force, which
        // the next prediction carries; `finish` adds it at the end of the period).
        for k in 1..=substeps {
            let t = t0 + k as f64 * h;
            if k == 1 {
                mu.map.predict(&mut mu.zeta, &mu.const_input, &mu.f_start);
            } else {
                mu.map.predict_next(&mut mu.zeta, &mu.const_input, &mu.f_start);
            }
            mu.map.outputs(&mu.zeta, self.unbalance_phasor(t), &mut mu.y);
            let forces = forces_of(&self.plant, &self.options, self.run.fault, &self.run.currents, self.spin, &self.run.race, h);
            // Newton start: the last force, linearly extrapolated over two contact steps.
            if in_contact && was_in_contact {
                mu.f_guess.copy_from(&mu.f_start);
                mu.f_guess *= 2.0;
                mu.f_guess -= &mu.f_before;
            } else {
                mu.f_guess.copy_from(&mu.f_start);
            }
            let guess = in_contact.then_some(&mu.f_guess);
            let Some(iterations) = mu.map.end_force(&mu.y, guess, &forces, tol, max_it, &mut mu.contact) else {
                return Ok(false);
            };
            was_in_contact = in_contact;
            in_contact = iterations > 0;
            mu.map.correct_outputs(&mut mu.y, &mu.contact.f);
            std::mem::swap(&mut mu.f_before, &mut mu.f_start);
            mu.f_start.copy_from(&mu.contact.f);
            self.run.time = t;
            self.run.steps += 1;
            self.tdb_u.copy_from(&mu.y.rows(0, n_c));
            self.tdb_w.copy_from(&mu.y.rows(n_c, n_c));
            self.finish_step(h)?;
        }
        mu.map.finish(&mut mu.zeta, &mu.f_start);
        Ok(true)
    }

    /// One step to `t_end` of length h; updates statistics and checks divergence. If the
    /// contact iteration fails (it can at a grazing first touch, where the force law has a
    /// kink), the step is retried as two half steps, recursively down to h / 2^MAX_BISECTIONS;
    /// in normal operation the cost stays fixed.
    pub(super) fn substep(&mut self, h: f64, t_end: f64) -> Result<(), RotorError> {
        self.substep_bisecting(h, t_end, 0)
    }

    pub(super) fn substep_bisecting(&mut self, h: f64, t_end: f64, depth: u32) -> Result<(), RotorError> {
        self.save_amplifiers();
        self.advance_amplifiers(h);
        let mut f = std::mem::take(&mut self.f_local);
        self.write_external_local(t_end, &mut f);
        let shared = &*self.shared;
        let currents = if self.run.coil.is_empty() { &self.run.currents } else { &self.run.coil };
        let forces = forces_of(&self.plant, &self.options, self.run.fault, currents, self.spin, &self.run.race, h);
        let result = self.hht.step(&mut self.run.state, h, &shared.structure.gravity, &f, &forces);
        self.f_local = f;
        match result {
            Ok(_) => {
                self.run.time = t_end;
                self.run.steps += 1;
                self.after_step(h)
            }
            Err(_) if depth < MAX_BISECTIONS => {
                // The state is unchanged on error: redo the interval as two halves.
                self.restore_amplifiers();
                self.substep_bisecting(h / 2.0, t_end - h / 2.0, depth + 1)?;
                self.substep_bisecting(h / 2.0, t_end, depth + 1)
            }
            Err(e) => Err(e),
        }
    }

    pub(super) fn adaptive_period(&mut self, tolerance: f64) -> Result<(), RotorError> {
        let tc = self.options.control_period;
        let t_start = self.run.time;
        let mut done: u64 = 0; // in units of the finest level
        let total: u64 = 1 << MAX_LEVEL;
        let mut good_steps = 0;
        while done < total {
            let stride = 1u64 << (MAX_LEVEL - self.run.level);
            let h = tc / (1u64 << self.run.level) as f64;
            let t_end = t_start + tc * ((done + stride) as f64 / total as f64);
            self.save_amplifiers();
            self.advance_amplifiers(h);
            let f = self.external_local(t_end);
            let saved = self.run.state.clone();
            let shared = &*self.shared;
            let currents = if self.run.coil.is_empty() { &self.run.currents } else { &self.run.coil };
            let forces = forces_of(&self.plant, &self.options, self.run.fault, currents, self.spin, &self.run.race, h);
            let report = self.hht.step(&mut self.run.state, h, &shared.structure.gravity, &f, &forces);
            let accept = match &report {
                Ok(r) => r.local_error <= tolerance,
                Err(_) => false,
            };
            if !accept && self.run.level < MAX_LEVEL {
                self.run.state = saved;
                self.restore_amplifiers();
                self.run.level += 1;
                good_steps = 0;
                continue;
            }
            let last = report?.local_error;
            done += stride;
            self.run.time = t_end;
            self.run.steps += 1;
            self.after_step(h)?;
            good_steps += 1;
            // Coarsen when the error is well below the bound and the next step stays aligned.
            if last < 0.05 * tolerance && good_steps >= 4 && self.run.level > 0 && done % (stride * 2) == 0 {
                self.run.level -= 1;
                good_steps = 0;
            }
        }
        Ok(())
    }

    /// After an accepted step of length h: TDB forces (and race speeds) at the new state,
    /// statistics, dissipated energy, spin update, divergence check.
    pub(super) fn after_step(&mut self, h: f64) -> Result<(), RotorError> {
        self.read_tdb_state();
        self.finish_step(h)
    }

    /// [`Simulation::after_step`] once `tdb_u`, `tdb_w` hold the TDB displacements and
    /// velocities at the end of the step.
    pub(super) fn finish_step(&mut self, h: f64) -> Result<(), RotorError> {
        self.tdb_forces_now(h);
        if self.shared.spin.is_some() || self.run.race.iter().any(|&w| w != 0.0) || self.has_rolling() {
            let (p_friction, p_drag) = self.dissipation_powers();
            let e = &mut self.run.energy;
            e.friction_j += 0.5 * h * (e.last_power[0] + p_friction);
            e.race_drag_j += 0.5 * h * (e.last_power[1] + p_drag);
            e.last_power[0] = p_friction;
            e.last_power[1] = p_drag;
        }
        self.advance_spin(h);
        for (i, f) in self.last_forces.iter().enumerate() {
            self.run.stats[i].update(f, self.options.impact_threshold);
            let tdb = &self.shared.rotor.tdbs[i];
            let limit = self.options.divergence_penetration * tdb.clearance;
            if !(f.penetration < limit) {
                return Err(RotorError::Numerical {
                    what: "time integration",
                    detail: format!("runaway penetration {:e} m at {} (limit {limit:e} m)", f.penetration, tdb.name),
                });
            }
        }
        Ok(())
    }

    pub(super) fn has_rolling(&self) -> bool {
        self.shared.rotor.tdbs.iter().any(|t| matches!(t.kind, TdbKind::Rolling(_)))
    }

    /// Friction power −Σ F_t v_r and race drag power Σ T_drag ω at the current forces (W).
    pub(super) fn dissipation_powers(&self) -> (f64, f64) {
        let friction: f64 = self.last_forces.iter().map(TdbForce::slip_power).sum();
        let drag: f64 = self
            .shared
            .rotor
            .tdbs
            .iter()
            .zip(&self.last_forces)
            .zip(&self.run.race)
            .map(|((t, f), &w)| match &t.kind {
                TdbKind::Sleeve => 0.0,
                TdbKind::Rolling(r) => {
                    let coulomb = r.race_drag_torque + r.bearing_friction * f.normal * t.radius;
                    let omega_eps = (t.friction_velocity.abs() / t.radius).max(f64::MIN_POSITIVE);
                    (coulomb * (w / omega_eps).tanh() + r.race_viscous_drag * w) * w
                }
            })
            .sum();
        (friction, drag)
    }

    /// Races of rolling TDBs out of contact over τ (free-flight periods): drag only, backward Euler.
    pub(super) fn coast_races(&mut self, tau: f64) {
        if !self.has_rolling() {
            return;
        }
        let shared = &*self.shared;
        for (i, t) in shared.rotor.tdbs.iter().enumerate() {
            if let TdbKind::Rolling(r) = &t.kind {
                let none = normal_force(t, 0.0, 0.0, 0.0, 0.0);
                self.run.race[i] = race_speed_after(t, r, &none, self.spin, self.run.race[i], tau);
            }
        }
    }

    /// TDB forces at the current state (the TDB rows come first in Pₙ, see `new`).
    pub(super) fn refresh_tdb_forces(&mut self) {
        self.refresh_tdb_forces_after(0.0);
    }

    /// [`Simulation::refresh_tdb_forces`] at the end of a step of length h: rolling TDBs also
    /// advance their race speeds (h = 0: at the current race speeds).
    pub(super) fn refresh_tdb_forces_after(&mut self, h: f64) {
        if self.run.modal.is_some() {
            self.read_modal_outputs();
        } else {
            self.read_tdb_state();
        }
        self.tdb_forces_now(h);
    }

    /// `tdb_u`, `tdb_w` from the state.
    pub(super) fn read_tdb_state(&mut self) {
        let shared = &*self.shared;
        let p = &shared.structure.local;
        let first = shared.local.tdb;
        for k in 0..self.tdb_u.len() {
            let row = p.row(first + k);
            self.tdb_u[k] = row.tr_dot(&self.run.state.q);
            self.tdb_w[k] = row.tr_dot(&self.run.state.v);
        }
    }

    /// TDB forces (and race speeds after a step of length h) at `tdb_u`, `tdb_w`.
    pub(super) fn tdb_forces_now(&mut self, h: f64) {
        let plant = &*self.plant;
        for (i, t) in plant.tdbs.iter().enumerate() {
            let (u, w) = (&self.tdb_u, &self.tdb_w);
            self.last_forces[i] = match &t.kind {
                TdbKind::Sleeve => tdb_force(t, u[2 * i], u[2 * i + 1], w[2 * i], w[2 * i + 1], self.spin),
                TdbKind::Rolling(r) => {
                    let (f, race) = rolling_tdb_force(t, r, u[2 * i], u[2 * i + 1], w[2 * i], w[2 * i + 1], self.spin, self.run.race[i], h);
                    self.run.race[i] = race;
                    f
                }
            };
        }
    }

    // --- readers -------------------------------------------------------------------------
}
