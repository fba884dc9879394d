//! One environment episode: reset sampling, fault schedule, stepping, observation, reward and
//! termination — the single place where the episode logic lives (single env, vector env and
//! CLI all drive [`Episode`], through [`super::Batch`]).
//!
//! Timeline of a Drop episode (times in whole control periods T):
//! 1. levitated on the static currents at the sampled speed with the sampled unbalance, the
//!    baseline controller running, for `settle_time`;
//! 2. AMB fault (`power_loss` or `controller_trip`) for the sampled duration: the rotor drops
//!    onto the TDBs and bounces/whirls; currents are zero;
//! 3. power returns: the baseline controller restarts from its initial state and the agent's
//!    actions act on the currents.
//!
//! With `power_loss_in_reset` (the default) phases 1–2 run inside `reset`, so the first
//! observation is the moment power returns and every step is one the agent controls. Without
//! it, `reset` returns at the start of phase 2 and the steps of phase 2 ignore the action
//! (power flag 0 in the observation).
//!
//! A Levitate episode starts at rest on the TDBs (static equilibrium under gravity, no spin in
//! the contact law; the spin is then applied) with power on.
//!
//! Randomness: one ChaCha8 stream per episode object, seeded by `reset(seed)` and continued by
//! `reset()` without a seed (Gymnasium's semantics). Each reset draws, in this order: speed,
//! unbalance magnitude, unbalance phase, power-loss duration, sensor-noise seed — always all
//! five, so overriding one range does not shift the others.

use super::config::{ActionMode, EnvConfig, Range, Scenario, Task};
use super::observation::{self, ObsInputs};
use super::reward::{reward_terms, RewardTerms};
use crate::control::LinearController;
use crate::error::RotorError;
use crate::forces::amb::FaultMode;
use crate::sim::{SimSnapshot, Simulation};
use nalgebra::DVector;
use rand::{Rng, RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::sync::Arc;

/// Overrides of the configured scenario for one reset (`reset(options=...)`).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ResetOptions {
    pub speed: Option<Range>,
    pub unbalance: Option<Range>,
    pub phase: Option<Range>,
    pub power_loss: Option<Range>,
    pub fault: Option<FaultMode>,
}

impl ResetOptions {
    pub fn apply(&self, base: &Scenario) -> Result<Scenario, RotorError> {
        let s = Scenario {
            speed: self.speed.unwrap_or(base.speed),
            unbalance: self.unbalance.unwrap_or(base.unbalance),
            phase: self.phase.unwrap_or(base.phase),
            power_loss: self.power_loss.unwrap_or(base.power_loss),
            fault: self.fault.unwrap_or(base.fault),
        };
        s.validate()?;
        Ok(s)
    }
}

/// The values drawn for one episode.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct EpisodeParams {
    /// Spin speed (rad/s).
    pub spin: f64,
    /// Unbalance magnitude (kg m).
    pub unbalance: f64,
    /// Unbalance phase (rad).
    pub phase: f64,
    /// Fault duration (s), rounded to whole control periods when applied.
    pub power_loss: f64,
    pub fault: FaultMode,
}

fn uniform(rng: &mut ChaCha8Rng, r: Range) -> f64 {
    let u: f64 = rng.random();
    r[0] + (r[1] - r[0]) * u
}

/// What one step (or reset) produced, besides the observation.
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct StepRecord {
    pub reward: f64,
    pub terms: RewardTerms,
    pub terminated: bool,
    /// Peak force of each TDB during the step (N).
    pub peak_forces: Vec<f64>,
    /// Rotor centre at each TDB at the end of the step (m).
    pub tdb_x: Vec<f64>,
    pub tdb_y: Vec<f64>,
    /// Rising crossings of 10 kN per TDB since the episode's first observation.
    pub impacts: Vec<u32>,
    /// The same, counted only after power returned.
    pub impacts_after_power: Vec<u32>,
    pub levitated: bool,
    pub power_on: bool,
    pub diverged: bool,
    /// Uninterrupted levitated time up to now (s).
    pub levitated_time: f64,
    /// Time since power returned (s; 0 while off).
    pub time_since_power: f64,
    pub is_success: bool,
}

/// Everything of an [`Episode`] that changes while it runs besides the simulation and the
/// controller state: one struct, so that a snapshot (mid-episode pickling) is this plus their
/// snapshots.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
struct RunState {
    rng: ChaCha8Rng,
    params: EpisodeParams,
    power_on: bool,
    /// Control periods until power returns (while off).
    power_off_left: u64,
    steps_since_power: u64,
    sensors: Vec<f64>,
    previous: Vec<f64>,
    command: Vec<f64>,
    elapsed: u64,
    levitated_steps: u64,
    impacts_before_power: Vec<u32>,
    diverged: bool,
    obs: Vec<f32>,
    record: StepRecord,
}

/// An [`Episode`]'s running state (mid-episode pickling): restored into an episode of the same
/// configuration, it continues bitwise as the original.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct EpisodeSnapshot {
    sim: SimSnapshot,
    baseline: Vec<f64>,
    run: RunState,
}

/// One environment.
#[derive(Debug, Clone)]
pub struct Episode {
    config: Arc<EnvConfig>,
    sim: Simulation,
    baseline: LinearController,
    max_current: Vec<f64>,
    clearance: f64,
    run: RunState,
}

impl Episode {
    /// `sim`: a reduced-model simulation with the config's control period and substeps;
    /// `baseline`: the LQR (sensors → currents) designed for that period.
    pub fn new(config: Arc<EnvConfig>, sim: Simulation, baseline: LinearController) -> Result<Self, RotorError> {
        config.validate()?;
        let rotor = sim.rotor();
        if rotor.ambs.is_empty() || rotor.tdbs.is_empty() {
            return Err(RotorError::InvalidArgument { name: "rotor", expected: "at least one [[amb]] and one [[tdb]] for an environment".into(), got: format!("{} AMBs, {} TDBs", rotor.ambs.len(), rotor.tdbs.len()) });
        }
        let p = 2 * rotor.ambs.len();
        if baseline.dimensions() != (p, p) {
            return Err(RotorError::InvalidArgument { name: "baseline", expected: format!("a controller with {p} sensor inputs and {p} current outputs"), got: format!("{:?}", baseline.dimensions()) });
        }
        if (sim.options().control_period - config.control_period).abs() > 1e-15 * config.control_period {
            return Err(RotorError::InvalidArgument { name: "control_period", expected: format!("the simulation's period {}", sim.options().control_period), got: config.control_period.to_string() });
        }
        let max_current: Vec<f64> = rotor.ambs.iter().flat_map(|a| [a.max_current, a.max_current]).collect();
        let clearance = rotor.tdbs.iter().map(|t| t.clearance).fold(f64::INFINITY, f64::min);
        let n_tdb = rotor.tdbs.len();
        let dim = observation::obs_dim(p, sim.structure().n(), config.privileged);
        Ok(Self {
            run: RunState {
                rng: ChaCha8Rng::seed_from_u64(0),
                params: EpisodeParams::default(),
                power_on: true,
                power_off_left: 0,
                steps_since_power: 0,
                sensors: vec![0.0; p],
                previous: vec![0.0; p],
                command: vec![0.0; p],
                elapsed: 0,
                levitated_steps: 0,
                impacts_before_power: vec![0; n_tdb],
                diverged: false,
                obs: vec![0.0; dim],
                record: StepRecord { peak_forces: vec![0.0; n_tdb], tdb_x: vec![0.0; n_tdb], tdb_y: vec![0.0; n_tdb], impacts: vec![0; n_tdb], impacts_after_power: vec![0; n_tdb], ..Default::default() },
            },
            max_current,
            clearance,
            config,
            sim,
            baseline,
        })
    }

    pub fn obs(&self) -> &[f32] {
        &self.run.obs
    }

    pub fn record(&self) -> &StepRecord {
        &self.run.record
    }

    pub fn params(&self) -> &EpisodeParams {
        &self.run.params
    }

    pub fn config(&self) -> &EnvConfig {
        &self.config
    }

    /// Heap bytes owned by this episode alone (simulation state and spin-dependent matrices,
    /// controller state, buffers), and bytes of the model data it shares with the other
    /// episodes of its batch (reduced model, stiffness variants, controller gains).
    pub fn heap_bytes(&self) -> (usize, usize) {
        let (sim_own, sim_shared) = self.sim.heap_bytes();
        let (ctrl_own, ctrl_shared) = self.baseline.heap_bytes();
        let r = &self.run;
        let f = std::mem::size_of::<f64>();
        let own = (r.sensors.len() + r.previous.len() + r.command.len() + self.max_current.len()) * f
            + r.obs.len() * std::mem::size_of::<f32>()
            + (r.record.peak_forces.len() + r.record.tdb_x.len() + r.record.tdb_y.len()) * f;
        (sim_own + ctrl_own + own, sim_shared + ctrl_shared)
    }

    pub fn simulation(&self) -> &Simulation {
        &self.sim
    }

    /// Steps since the episode's first observation.
    pub fn elapsed(&self) -> u64 {
        self.run.elapsed
    }

    pub fn max_current(&self) -> &[f64] {
        &self.max_current
    }

    /// Smallest TDB clearance c (m), the observation's length scale.
    pub fn clearance(&self) -> f64 {
        self.clearance
    }

    /// Starts an episode (see the module docs). On a divergence during the reset phases the
    /// episode is flagged diverged and its first step ends it.
    pub fn reset(&mut self, seed: Option<u64>, options: &ResetOptions) -> Result<(), RotorError> {
        let scenario = options.apply(&self.config.scenario)?;
        if let Some(s) = seed {
            self.run.rng = ChaCha8Rng::seed_from_u64(s);
        }
        let rng = &mut self.run.rng;
        self.run.params = EpisodeParams {
            spin: uniform(rng, scenario.speed),
            unbalance: uniform(rng, scenario.unbalance),
            phase: uniform(rng, scenario.phase),
            power_loss: uniform(rng, scenario.power_loss),
            fault: scenario.fault,
        };
        let noise_seed = rng.next_u64();
        self.sim.restart(self.run.params.spin, Some((self.run.params.unbalance, self.run.params.phase)), noise_seed)?;
        self.baseline.reset();
        self.run.diverged = false;
        self.run.elapsed = 0;
        self.run.levitated_steps = 0;
        match self.config.task {
            Task::Levitate => {
                self.sim.rest_on_tdbs()?;
                self.sim.set_fault(FaultMode::None);
                self.read_sensors_fresh();
                self.power_returns();
            }
            Task::Drop => {
                self.sim.levitate_static()?;
                self.read_sensors_fresh();
                for _ in 0..self.config.periods(self.config.settle_time) {
                    let y = DVector::from_column_slice(&self.run.sensors);
                    let u = self.baseline.output(&y);
                    self.run.command.copy_from_slice(u.as_slice());
                    if !self.advance_command() {
                        break;
                    }
                    self.update_baseline(&y);
                }
                self.sim.set_fault(self.run.params.fault);
                self.run.power_on = false;
                self.run.power_off_left = self.config.periods(self.run.params.power_loss);
                if self.config.power_loss_in_reset {
                    while self.run.power_off_left > 0 && !self.run.diverged {
                        self.run.command.fill(0.0);
                        self.advance_command();
                        self.run.power_off_left -= 1;
                    }
                }
                if self.run.power_off_left == 0 {
                    self.power_returns();
                }
            }
        }
        self.run.impacts_before_power.fill(0);
        self.sim.reset_stats();
        self.sim.reset_window();
        self.fill_record(false);
        self.run.record.reward = 0.0;
        self.run.record.terms = RewardTerms::default();
        self.run.record.terminated = false;
        self.write_obs();
        Ok(())
    }

    /// One control period under `action` (length 2 n_amb, clipped to [−1, 1]; NaN counts as 0).
    pub fn step(&mut self, action: &[f64]) {
        if self.run.diverged {
            // Diverged in the reset phases (or stepped on after the end): end with the penalty.
            self.run.record.terms = RewardTerms { termination: -self.config.reward.termination_penalty, ..Default::default() };
            self.run.record.reward = self.run.record.terms.total();
            self.run.record.terminated = true;
            self.run.record.diverged = true;
            return;
        }
        let powered = self.run.power_on;
        let y = DVector::from_column_slice(&self.run.sensors);
        if powered {
            let scale = match self.config.action_mode {
                ActionMode::Direct => 1.0,
                ActionMode::Residual => self.config.residual_scale,
            };
            for (k, c) in self.run.command.iter_mut().enumerate() {
                let a = action.get(k).copied().unwrap_or(0.0);
                let a = if a.is_nan() { 0.0 } else { a.clamp(-1.0, 1.0) };
                *c = a * scale * self.max_current[k];
            }
            if self.config.action_mode == ActionMode::Residual {
                let u = self.baseline.output(&y);
                for (c, b) in self.run.command.iter_mut().zip(u.iter()) {
                    *c += b;
                }
            }
        } else {
            self.run.command.fill(0.0);
        }
        let ok = self.advance_command();
        if ok && powered && self.config.action_mode == ActionMode::Residual {
            self.update_baseline(&y);
        }
        self.run.elapsed += 1;
        if powered {
            self.run.steps_since_power += 1;
        } else {
            self.run.power_off_left = self.run.power_off_left.saturating_sub(1);
            if self.run.power_off_left == 0 {
                self.power_returns();
            }
        }
        self.fill_record(powered);
        self.write_obs();
    }

    pub fn snapshot(&self) -> EpisodeSnapshot {
        EpisodeSnapshot { sim: self.sim.snapshot(), baseline: self.baseline.state().iter().copied().collect(), run: self.run.clone() }
    }

    /// Restores a snapshot of an episode with the same configuration and rotor.
    pub fn restore(&mut self, s: EpisodeSnapshot) -> Result<(), RotorError> {
        let (r, mine) = (&s.run, &self.run);
        if r.obs.len() != mine.obs.len() || r.sensors.len() != mine.sensors.len() || r.impacts_before_power.len() != mine.impacts_before_power.len() {
            return Err(RotorError::InvalidArgument { name: "snapshot", expected: "a snapshot of this environment (observation and sensor sizes)".into(), got: "a different one".into() });
        }
        self.sim.restore(s.sim)?;
        self.baseline.set_state(&s.baseline)?;
        self.run = s.run;
        Ok(())
    }

    /// Flags the episode diverged (e.g. a failed autoreset): its next step ends it.
    pub fn mark_diverged(&mut self) {
        self.run.diverged = true;
    }

    /// Power comes back: fault cleared, baseline restarted, after-power statistics restarted.
    fn power_returns(&mut self) {
        self.sim.set_fault(FaultMode::None);
        self.baseline.reset();
        self.run.power_on = true;
        self.run.steps_since_power = 0;
        for (before, s) in self.run.impacts_before_power.iter_mut().zip(self.sim.tdb_stats()) {
            *before += s.impacts;
        }
        self.sim.reset_stats();
    }

    fn read_sensors_fresh(&mut self) {
        self.run.sensors = self.sim.sensors();
        self.run.previous.copy_from_slice(&self.run.sensors);
    }

    /// One control period holding `self.run.command` (A): integrate, read the sensors. Returns
    /// false (and flags the episode) on divergence.
    fn advance_command(&mut self) -> bool {
        if self.run.diverged {
            return false;
        }
        if self.sim.set_currents(&self.run.command).is_err() {
            self.run.diverged = true;
            return false;
        }
        self.sim.reset_window();
        if self.sim.step().is_err() {
            self.run.diverged = true;
            return false;
        }
        let y = self.sim.sensors();
        if y.iter().any(|v| !v.is_finite()) {
            self.run.diverged = true;
            return false;
        }
        self.run.previous.copy_from_slice(&self.run.sensors);
        self.run.sensors = y;
        true
    }

    fn update_baseline(&mut self, y: &DVector<f64>) {
        let applied = DVector::from_column_slice(self.sim.currents());
        self.baseline.update(y, &applied);
    }

    /// Info, reward and termination of the step just taken (`powered`: power was on during it).
    fn fill_record(&mut self, powered: bool) {
        let c = self.clearance;
        let tol = self.config.levitated_tolerance * c;
        let tdb0 = self.sim.local_dofs().tdb;
        let u = self.sim.local_displacements();
        let stats = self.sim.tdb_stats();
        let r = &mut self.run.record;
        let mut contact = false;
        for (k, s) in stats.iter().enumerate() {
            r.peak_forces[k] = s.window_peak;
            contact |= s.window_peak > 0.0;
            r.tdb_x[k] = u[tdb0 + 2 * k];
            r.tdb_y[k] = u[tdb0 + 2 * k + 1];
            r.impacts_after_power[k] = if self.run.power_on { s.impacts } else { 0 };
            r.impacts[k] = self.run.impacts_before_power[k] + s.impacts;
        }
        let centred = self.run.sensors.chunks(2).all(|xy| xy[0].hypot(xy[1]) < tol);
        r.levitated = powered && !self.run.diverged && !contact && centred;
        self.run.levitated_steps = if r.levitated { self.run.levitated_steps + 1 } else { 0 };
        r.levitated_time = self.run.levitated_steps as f64 * self.config.control_period;
        r.is_success = r.levitated && r.levitated_time + 1e-12 >= self.config.success_hold_time;
        r.power_on = self.run.power_on;
        r.diverged = self.run.diverged;
        r.time_since_power = if self.run.power_on { self.run.steps_since_power as f64 * self.config.control_period } else { 0.0 };
        r.terms = reward_terms(&self.config.reward, &self.run.sensors, c, &r.peak_forces, self.sim.currents(), &self.max_current, r.levitated);
        let over_limit = r.peak_forces.iter().any(|&f| f > self.config.force_limit);
        r.terminated = self.run.diverged || over_limit;
        if r.terminated {
            r.terms.termination = -self.config.reward.termination_penalty;
        }
        r.reward = r.terms.total();
        if !r.reward.is_finite() {
            r.terms = RewardTerms { termination: -self.config.reward.termination_penalty, ..Default::default() };
            r.reward = r.terms.total();
            r.terminated = true;
            r.diverged = true;
            self.run.diverged = true;
        }
    }

    fn write_obs(&mut self) {
        let (q, v) = self.sim.generalised_state();
        let inputs = ObsInputs {
            sensors: &self.run.sensors,
            previous_sensors: &self.run.previous,
            currents: self.sim.currents(),
            max_current: &self.max_current,
            spin: self.run.params.spin,
            power_on: self.run.power_on,
            time_since_power: self.run.steps_since_power as f64 * self.config.control_period,
            control_period: self.config.control_period,
            clearance: self.clearance,
            state: self.config.privileged.then(|| (q.as_slice(), v.as_slice())),
        };
        let mut fresh = vec![0.0f32; self.run.obs.len()];
        if observation::write(&inputs, &mut fresh) {
            self.run.obs = fresh;
        } else {
            // Keep the last finite observation; the episode ends.
            self.run.diverged = true;
            self.run.record.diverged = true;
            if !self.run.record.terminated {
                self.run.record.terminated = true;
                self.run.record.terms.termination = -self.config.reward.termination_penalty;
                self.run.record.reward = self.run.record.terms.total();
            }
        }
    }
}
