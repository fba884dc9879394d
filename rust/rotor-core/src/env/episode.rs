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
//! five, so overriding one range does not shift the others. The simulated plant (domain
//! randomisation, [`super::randomisation`]) is drawn from a second stream of the same seed, so
//! these five are the same with or without it.
//!
//! With `reset_bank = N > 0` ([`super::reset_bank`]) a reset without options instead draws an
//! entry index i uniform in [0, N) and a sensor-noise seed from that stream, restores entry i
//! (exactly a fresh episode's direct reset with seed s_i) and reseeds the simulation's noise
//! generator; options bypass the bank (a direct reset as above).

use super::config::{range_arg, ActionMode, RangeArg, EnvConfig, Range, Scenario, Task};
use super::observation::{self, ObsInputs};
use super::randomisation::{plant_stream, unseeded_plant_stream};
use super::reset_bank::ResetBank;
use super::reward::{reward_terms, RewardTerms};
use crate::control::LinearController;
use crate::error::RotorError;
use crate::forces::amb::FaultMode;
use crate::sim::{PlantVariation, SimSnapshot, Simulation};
use rand::{Rng, RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::sync::Arc;

/// Overrides of the configured scenario and plant ranges for one reset (`reset(options=...)`),
/// user units as in [`Scenario`] and [`super::Randomisation`]; a number fixes the value. The
/// aliases `speed_hz`, `unbalance_gmm`, `phase_deg`, `power_loss_s` and the plant's names
/// without `_range` (`amb_current_stiffness_scale`, `sensor_noise_m`, …) name the same ranges.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct ResetOptions {
    /// Spin speed (Hz).
    #[serde(alias = "speed_hz", with = "range_arg::option")]
    #[schemars(with = "Option<RangeArg>", extend("aliases" = ["speed_hz"]))]
    pub speed_range_hz: Option<Range>,
    /// Unbalance magnitude (g mm).
    #[serde(alias = "unbalance_gmm", with = "range_arg::option")]
    #[schemars(with = "Option<RangeArg>", extend("aliases" = ["unbalance_gmm"]))]
    pub unbalance_range_gmm: Option<Range>,
    /// Unbalance phase (deg).
    #[serde(alias = "phase_deg", with = "range_arg::option")]
    #[schemars(with = "Option<RangeArg>", extend("aliases" = ["phase_deg"]))]
    pub phase_range_deg: Option<Range>,
    /// Fault duration (s).
    #[serde(alias = "power_loss_s", with = "range_arg::option")]
    #[schemars(with = "Option<RangeArg>", extend("aliases" = ["power_loss_s"]))]
    pub power_loss_range_s: Option<Range>,
    /// "power_loss" or "controller_trip".
    pub fault_mode: Option<FaultMode>,
    /// Scale of the AMB current stiffness k_i (per AMB).
    #[serde(alias = "amb_current_stiffness_scale", with = "range_arg::option")]
    #[schemars(with = "Option<RangeArg>", extend("aliases" = ["amb_current_stiffness_scale"]))]
    pub amb_current_stiffness_scale_range: Option<Range>,
    /// Scale of the AMB current limit i_max (per AMB).
    #[serde(alias = "amb_max_current_scale", with = "range_arg::option")]
    #[schemars(with = "Option<RangeArg>", extend("aliases" = ["amb_max_current_scale"]))]
    pub amb_max_current_scale_range: Option<Range>,
    /// Sensor bias (m, per channel).
    #[serde(alias = "sensor_bias_m", with = "range_arg::option")]
    #[schemars(with = "Option<RangeArg>", extend("aliases" = ["sensor_bias_m"]))]
    pub sensor_bias_range_m: Option<Range>,
    /// Sensor-noise standard deviation (m).
    #[serde(alias = "sensor_noise_m", with = "range_arg::option")]
    #[schemars(with = "Option<RangeArg>", extend("aliases" = ["sensor_noise_m"]))]
    pub sensor_noise_range_m: Option<Range>,
    /// Scale of the TDB support stiffness k_t (per TDB).
    #[serde(alias = "tdb_support_stiffness_scale", with = "range_arg::option")]
    #[schemars(with = "Option<RangeArg>", extend("aliases" = ["tdb_support_stiffness_scale"]))]
    pub tdb_support_stiffness_scale_range: Option<Range>,
    /// Scale of the TDB support damping c_t (per TDB).
    #[serde(alias = "tdb_support_damping_scale", with = "range_arg::option")]
    #[schemars(with = "Option<RangeArg>", extend("aliases" = ["tdb_support_damping_scale"]))]
    pub tdb_support_damping_scale_range: Option<Range>,
    /// TDB dynamic friction coefficient mu_d (per TDB).
    #[serde(alias = "tdb_friction_dynamic", with = "range_arg::option")]
    #[schemars(with = "Option<RangeArg>", extend("aliases" = ["tdb_friction_dynamic"]))]
    pub tdb_friction_dynamic_range: Option<Range>,
    /// Scale of the AMB negative stiffness k_s (per AMB).
    #[serde(alias = "amb_negative_stiffness_scale", with = "range_arg::option")]
    #[schemars(with = "Option<RangeArg>", extend("aliases" = ["amb_negative_stiffness_scale"]))]
    pub amb_negative_stiffness_scale_range: Option<Range>,
}

impl ResetOptions {
    /// `options` (a JSON object, user units); errors name the key.
    pub fn from_json(options: serde_json::Value) -> Result<Self, RotorError> {
        super::config::from_value(options)
    }

    /// JSON schema of the options (with each range's `aliases`).
    pub fn schema() -> serde_json::Value {
        crate::schema::schema::<Self>()
    }

    pub fn apply(&self, base: &Scenario) -> Result<Scenario, RotorError> {
        let s = Scenario {
            speed_range_hz: self.speed_range_hz.unwrap_or(base.speed_range_hz),
            unbalance_range_gmm: self.unbalance_range_gmm.unwrap_or(base.unbalance_range_gmm),
            phase_range_deg: self.phase_range_deg.unwrap_or(base.phase_range_deg),
            power_loss_range_s: self.power_loss_range_s.unwrap_or(base.power_loss_range_s),
            fault_mode: self.fault_mode.unwrap_or(base.fault_mode),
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
    /// The reset-bank entry this episode started from (None: a direct reset).
    #[serde(default)]
    pub bank_entry: Option<u64>,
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
    /// The plant stream ([`super::randomisation`]).
    #[serde(default = "unseeded_plant_stream")]
    plant_rng: ChaCha8Rng,
    /// The simulated plant of this episode (empty in snapshots from before it existed: the
    /// nominal plant).
    #[serde(default)]
    plant: PlantVariation,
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
    /// The peak TDB forces of the control period in reset that exceeded the force limit
    /// (`force_limit_in_reset`; empty: none did).
    #[serde(default)]
    over_limit_in_reset: Vec<f64>,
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
    /// The shared reset bank (`reset_bank > 0`).
    bank: Option<Arc<ResetBank>>,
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
        if (sim.options().control_period - config.control_period_s).abs() > 1e-15 * config.control_period_s {
            return Err(RotorError::InvalidArgument { name: "control_period", expected: format!("the simulation's period {}", sim.options().control_period), got: config.control_period_s.to_string() });
        }
        let max_current: Vec<f64> = rotor.ambs.iter().flat_map(|a| [a.max_current, a.max_current]).collect();
        let clearance = rotor.tdbs.iter().map(|t| t.clearance).fold(f64::INFINITY, f64::min);
        let n_tdb = rotor.tdbs.len();
        config.randomisation.validate_for(rotor)?;
        let dim = observation::obs_dim(p, sim.structure().n(), config.privileged_obs);
        let plant = PlantVariation::nominal(rotor, config.sensor_noise_m);
        let mut episode = Self {
            run: RunState {
                rng: ChaCha8Rng::seed_from_u64(0),
                params: EpisodeParams::default(),
                plant_rng: unseeded_plant_stream(),
                plant,
                power_on: true,
                power_off_left: 0,
                steps_since_power: 0,
                sensors: vec![0.0; p],
                previous: vec![0.0; p],
                command: vec![0.0; p],
                elapsed: 0,
                levitated_steps: 0,
                impacts_before_power: vec![0; n_tdb],
                over_limit_in_reset: Vec::new(),
                diverged: false,
                obs: vec![0.0; dim],
                record: StepRecord { peak_forces: vec![0.0; n_tdb], tdb_x: vec![0.0; n_tdb], tdb_y: vec![0.0; n_tdb], impacts: vec![0; n_tdb], impacts_after_power: vec![0; n_tdb], ..Default::default() },
            },
            max_current,
            clearance,
            config,
            sim,
            baseline,
            bank: None,
        };
        if episode.config.reset_bank > 0 {
            let dir = episode.config.reset_bank_dir.clone();
            episode.bank = Some(ResetBank::shared(&episode, episode.config.reset_bank, dir.as_deref())?);
        }
        Ok(episode)
    }

    /// The baseline controller (its state: that of the last reset or step).
    pub fn baseline(&self) -> &LinearController {
        &self.baseline
    }

    /// The shared reset bank, if `reset_bank > 0`.
    pub fn reset_bank(&self) -> Option<&Arc<ResetBank>> {
        self.bank.as_ref()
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

    /// The simulated plant of this episode (domain randomisation; nominal by default).
    pub fn plant(&self) -> &PlantVariation {
        &self.run.plant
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
        let scenario = options.apply(&self.config.scenario)?.si();
        let randomisation = options.randomisation(&self.config.randomisation)?;
        randomisation.validate_for(self.sim.rotor())?;
        if let Some(s) = seed {
            self.run.rng = ChaCha8Rng::seed_from_u64(s);
            self.run.plant_rng = plant_stream(s);
        }
        if let Some(bank) = self.bank.clone() {
            if *options == ResetOptions::default() {
                return self.reset_from_bank(&bank);
            }
        }
        let rng = &mut self.run.rng;
        self.run.params = EpisodeParams {
            spin: uniform(rng, scenario.speed),
            unbalance: uniform(rng, scenario.unbalance),
            phase: uniform(rng, scenario.phase),
            power_loss: uniform(rng, scenario.power_loss),
            fault: scenario.fault,
            bank_entry: None,
        };
        let noise_seed = rng.next_u64();
        self.run.plant = randomisation.draw(&mut self.run.plant_rng, self.sim.rotor(), self.config.sensor_noise_m);
        self.sim.restart(self.run.params.spin, Some((self.run.params.unbalance, self.run.params.phase)), noise_seed)?;
        self.sim.set_plant(&self.run.plant)?;
        self.baseline.reset();
        self.run.diverged = false;
        self.run.over_limit_in_reset.clear();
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
                for _ in 0..self.config.periods(self.config.settle_time_s) {
                    crate::interrupt::check("reset")?;
                    self.baseline.output_into(&self.run.sensors, &mut self.run.command);
                    if !self.advance_command() {
                        break;
                    }
                    self.update_baseline();
                }
                self.sim.set_fault(self.run.params.fault);
                self.run.power_on = false;
                self.run.power_off_left = self.config.periods(self.run.params.power_loss);
                if self.config.power_loss_in_reset {
                    while self.run.power_off_left > 0 && !self.run.diverged {
                        crate::interrupt::check("reset")?;
                        self.run.command.fill(0.0);
                        self.advance_command();
                        self.run.power_off_left -= 1;
                        let stats = self.sim.tdb_stats();
                        if self.config.force_limit_in_reset && stats.iter().any(|s| s.window_peak > self.config.force_limit_n) {
                            self.run.over_limit_in_reset = stats.iter().map(|s| s.window_peak).collect();
                            break;
                        }
                    }
                }
                if self.run.power_off_left == 0 && self.run.over_limit_in_reset.is_empty() {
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

    /// A banked reset: entry i (uniform in [0, N) from the env's stream) restored, the env's
    /// stream kept, the sensor noise reseeded from it.
    fn reset_from_bank(&mut self, bank: &ResetBank) -> Result<(), RotorError> {
        let i = self.run.rng.random_range(0..bank.len() as u64);
        let noise_seed = self.run.rng.next_u64();
        let entry = bank.entry(i as usize)?;
        let rng = self.run.rng.clone();
        // The entry's period maps (if built in this process) go to this env's caches first: no
        // eigen-decomposition at its speed (bitwise the maps it would build).
        if let Some(maps) = bank.entry_maps(i as usize) {
            // The entry's plant first: a k_s of its own means a model of its own, and the maps
            // go to that model's caches (adopt_maps takes only maps of the same K).
            self.sim.set_plant(&self.plant_of(&entry))?;
            self.sim.adopt_maps(maps);
        }
        // The entry's plant (and plant stream) come with it: the state is exactly its seed's.
        self.restore((*entry).clone())?;
        self.sim.reseed_noise(noise_seed);
        self.run.rng = rng;
        self.run.params.bank_entry = Some(i);
        Ok(())
    }

    /// One control period under `action` (length 2 n_amb, clipped to [−1, 1]; NaN counts as 0).
    pub fn step(&mut self, action: &[f64]) {
        if self.run.diverged || !self.run.over_limit_in_reset.is_empty() {
            // Diverged or over the force limit in the reset phases (or stepped on after the
            // end): end with the penalty.
            self.run.record.terms = RewardTerms { termination: -self.config.reward_weights.termination_penalty, ..Default::default() };
            self.run.record.reward = self.run.record.terms.total();
            self.run.record.terminated = true;
            self.run.record.diverged = self.run.diverged;
            if !self.run.over_limit_in_reset.is_empty() {
                self.run.record.peak_forces.copy_from_slice(&self.run.over_limit_in_reset);
            }
            return;
        }
        let powered = self.run.power_on;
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
                self.baseline.add_output_to(&self.run.sensors, &mut self.run.command);
            }
        } else {
            self.run.command.fill(0.0);
        }
        let ok = self.advance_command();
        if ok && powered && self.config.action_mode == ActionMode::Residual {
            self.update_baseline();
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

    /// The plant of a snapshot, completed for snapshots from before a parameter existed (no
    /// plant at all, or no k_s scale: the nominal values).
    fn plant_of(&self, s: &EpisodeSnapshot) -> PlantVariation {
        let mut plant = s.run.plant.clone();
        if plant == PlantVariation::default() {
            plant = PlantVariation::nominal(self.sim.rotor(), self.config.sensor_noise_m);
        }
        if plant.amb_negative_stiffness_scale.is_empty() {
            plant.amb_negative_stiffness_scale = vec![1.0; self.sim.rotor().ambs.len()];
        }
        plant
    }

    /// Restores a snapshot of an episode with the same configuration and rotor.
    pub fn restore(&mut self, mut s: EpisodeSnapshot) -> Result<(), RotorError> {
        let (r, mine) = (&s.run, &self.run);
        if r.obs.len() != mine.obs.len() || r.sensors.len() != mine.sensors.len() || r.impacts_before_power.len() != mine.impacts_before_power.len() {
            return Err(RotorError::InvalidArgument { name: "snapshot", expected: "a snapshot of this environment (observation and sensor sizes)".into(), got: "a different one".into() });
        }
        s.run.plant = self.plant_of(&s);
        // The plant first: the simulation's restore then overwrites the whole state, so the
        // restored episode continues bitwise (set_plant recomputes the acceleration).
        self.sim.set_plant(&s.run.plant)?;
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
        self.sim.split_stats();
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

    /// The baseline's state update after a period that `advance_command` took: its input is
    /// the period's starting measurement, which that call moved to `run.previous`.
    fn update_baseline(&mut self) {
        self.baseline.update_from(&self.run.previous, self.sim.currents());
    }

    /// Info, reward and termination of the step just taken (`powered`: power was on during it).
    fn fill_record(&mut self, powered: bool) {
        let c = self.clearance;
        let tol = self.config.levitated_tolerance * c;
        let u = self.sim.tdb_displacements();
        let stats = self.sim.tdb_stats();
        let r = &mut self.run.record;
        let mut contact = false;
        for (k, s) in stats.iter().enumerate() {
            r.peak_forces[k] = s.window_peak;
            contact |= s.window_peak > 0.0;
            r.tdb_x[k] = u[2 * k];
            r.tdb_y[k] = u[2 * k + 1];
            r.impacts_after_power[k] = if self.run.power_on { s.impacts } else { 0 };
            r.impacts[k] = self.run.impacts_before_power[k] + s.impacts;
        }
        let centred = self.run.sensors.chunks(2).all(|xy| xy[0].hypot(xy[1]) < tol);
        r.levitated = powered && !self.run.diverged && !contact && centred;
        self.run.levitated_steps = if r.levitated { self.run.levitated_steps + 1 } else { 0 };
        r.levitated_time = self.run.levitated_steps as f64 * self.config.control_period_s;
        r.is_success = r.levitated && r.levitated_time + 1e-12 >= self.config.success_hold_time_s;
        r.power_on = self.run.power_on;
        r.diverged = self.run.diverged;
        r.time_since_power = if self.run.power_on { self.run.steps_since_power as f64 * self.config.control_period_s } else { 0.0 };
        r.terms = reward_terms(&self.config.reward_weights, &self.run.sensors, c, &r.peak_forces, self.sim.currents(), &self.max_current, r.levitated);
        let over_limit = r.peak_forces.iter().any(|&f| f > self.config.force_limit_n);
        r.terminated = self.run.diverged || over_limit;
        if r.terminated {
            r.terms.termination = -self.config.reward_weights.termination_penalty;
        }
        r.reward = r.terms.total();
        if !r.reward.is_finite() {
            r.terms = RewardTerms { termination: -self.config.reward_weights.termination_penalty, ..Default::default() };
            r.reward = r.terms.total();
            r.terminated = true;
            r.diverged = true;
            self.run.diverged = true;
        }
    }

    fn write_obs(&mut self) {
        // (The state is computed only for the privileged observation: it may be modal.)
        let state = self.config.privileged_obs.then(|| self.sim.generalised_state());
        let inputs = ObsInputs {
            sensors: &self.run.sensors,
            previous_sensors: &self.run.previous,
            currents: self.sim.currents(),
            max_current: &self.max_current,
            // The simulation's speed: the episode's constant speed, or the spin state when the
            // rotor file makes the speed a state ([spin]).
            spin: self.sim.spin(),
            power_on: self.run.power_on,
            time_since_power: self.run.steps_since_power as f64 * self.config.control_period_s,
            control_period: self.config.control_period_s,
            clearance: self.clearance,
            state: state.as_ref().map(|(q, v)| (q.as_slice(), v.as_slice())),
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
                self.run.record.terms.termination = -self.config.reward_weights.termination_penalty;
                self.run.record.reward = self.run.record.terms.total();
            }
        }
    }
}

#[cfg(test)]
mod tests {
    //! Episode logic against independent bookkeeping: the fault schedule, actions while the power
    //! is off, the impact split at power return, the force-limit termination, controller trips.

    use super::*;
    use crate::fe::dofs::{index, Dof};
    use crate::forces::loads::STANDARD_GRAVITY;
    use crate::presets;
    use nalgebra::{DMatrix, DVector};

    const T: f64 = 1e-3;
    /// Index of the power flag in the observation (p = 6 axes): 3p + 1.
    const POWER_FLAG: usize = 19;

    /// A Drop config at 50 Hz without unbalance, direct actions, no sensor noise, the fault
    /// lasting `power_loss` s, settle 10 ms.
    fn config(power_loss_in_reset: bool, power_loss: f64, fault: FaultMode) -> EnvConfig {
        EnvConfig {
            task: Task::Drop,
            scenario: Scenario { speed_range_hz: [50.0; 2], unbalance_range_gmm: [0.0; 2], phase_range_deg: [0.0; 2], power_loss_range_s: [power_loss; 2], fault_mode: fault },
            control_period_s: T,
            power_loss_in_reset,
            sensor_noise_m: 0.0,
            ..EnvConfig::default()
        }
    }

    /// An episode of the paper rotor whose baseline is static: it outputs the static levitation
    /// currents u₀ (no feedback), which hold the exact equilibrium during the settle phase.
    fn episode(config: EnvConfig) -> Episode {
        episode_of(presets::load("paper").unwrap(), config)
    }

    fn episode_of(rotor: crate::model::Rotor, config: EnvConfig) -> Episode {
        let sim = Simulation::new(&rotor, config.sim_options(&rotor)).unwrap();
        let u0 = sim.clone().levitate_static().unwrap();
        let p = u0.len();
        let baseline = LinearController::new(
            DMatrix::zeros(0, 0),
            DMatrix::zeros(0, p),
            DMatrix::zeros(0, p),
            DMatrix::zeros(p, 0),
            DMatrix::zeros(p, p),
            DVector::from_vec(u0),
            DVector::zeros(0),
        )
        .unwrap();
        Episode::new(Arc::new(config), sim, baseline).unwrap()
    }

    fn reset(ep: &mut Episode) {
        ep.reset(Some(3), &ResetOptions::default()).unwrap();
    }

    /// Mid-episode snapshots (through JSON, as pickling does) continue bitwise with the modal
    /// integrator (RotorDrop-v1), restored into a new episode and into the episode itself.
    #[test]
    fn modal_episode_snapshot_continues_bitwise() {
        let action = |k: usize| -> Vec<f64> { (0..6).map(|j| 0.3 * ((k * 5 + j) as f64).sin()).collect() };
        for seed in [3u64, 12] {
            let c = EnvConfig { integrator: crate::sim::options::Integrator::Modal, ..EnvConfig::default() };
            let mut a = episode(c.clone());
            a.reset(Some(seed), &ResetOptions::default()).unwrap();
            for k in 0..3 {
                a.step(&action(k));
            }
            let mut b = episode(c);
            let json = serde_json::to_string(&a.snapshot()).unwrap();
            b.restore(serde_json::from_str(&json).unwrap()).unwrap();
            let mut a2 = a.clone();
            a2.restore(a.snapshot()).unwrap();
            for k in 3..8 {
                a.step(&action(k));
                b.step(&action(k));
                a2.step(&action(k));
                assert_eq!(a.obs(), b.obs(), "seed {seed}, step {k}: restored into a new episode");
                assert_eq!(a.record().reward.to_bits(), b.record().reward.to_bits(), "seed {seed}, step {k}");
                assert_eq!(a.record().reward.to_bits(), a2.record().reward.to_bits(), "seed {seed}, step {k}: restored into itself");
            }
        }
    }

    /// The fault lasts round(power_loss / T) control periods, in the episode and inside reset.
    #[test]
    fn fault_lasts_the_rounded_number_of_control_periods() {
        for (power_loss, periods) in [(0.0234, 23u64), (0.0236, 24), (0.0004, 0)] {
            let mut ep = episode(config(false, power_loss, FaultMode::PowerLoss));
            reset(&mut ep);
            assert_eq!(ep.params().power_loss, power_loss);
            assert!((ep.simulation().time() - 0.01).abs() < 1e-12, "settle 10 ms: {}", ep.simulation().time());
            let mut off = 0u64;
            while !ep.record().power_on {
                assert_eq!(ep.obs()[POWER_FLAG], 0.0);
                assert_eq!(ep.simulation().fault(), FaultMode::PowerLoss);
                assert_eq!(ep.record().time_since_power, 0.0);
                ep.step(&[1.0; 6]);
                assert!(ep.simulation().currents().iter().all(|&i| i == 0.0), "no current while the power is off");
                off += 1;
                assert!(off <= 1000, "power never returned");
            }
            assert_eq!(off, periods, "power loss {power_loss} s");
            assert_eq!(ep.simulation().fault(), FaultMode::None);
            assert_eq!(ep.obs()[POWER_FLAG], 1.0);
            assert!((ep.simulation().time() - (0.01 + periods as f64 * T)).abs() < 1e-12);
            assert_eq!(ep.record().time_since_power, 0.0);
            ep.step(&[0.0; 6]);
            assert!((ep.record().time_since_power - T).abs() < 1e-15);

            // Inside reset: the first observation is the moment power returns.
            let mut inside = episode(config(true, power_loss, FaultMode::PowerLoss));
            reset(&mut inside);
            assert!(inside.record().power_on && inside.elapsed() == 0);
            assert!((inside.simulation().time() - (0.01 + periods as f64 * T)).abs() < 1e-12, "{}", inside.simulation().time());
        }
    }

    /// Without `power_loss_in_reset` the fault steps ignore the action: +1, −1 and NaN give
    /// bitwise the same steps, which are the steps that reset runs inside itself; from the first
    /// powered step on the action acts.
    #[test]
    fn actions_are_ignored_while_the_power_is_off() {
        let cfg = config(false, 0.0234, FaultMode::PowerLoss);
        let mut eps: Vec<Episode> = (0..3).map(|_| episode(cfg.clone())).collect();
        eps.iter_mut().for_each(reset);
        let actions = [[1.0; 6], [-1.0; 6], [f64::NAN; 6]];
        for _ in 0..23 {
            for (ep, a) in eps.iter_mut().zip(&actions) {
                assert!(!ep.record().power_on);
                ep.step(a);
            }
            for ep in &eps[1..] {
                assert_eq!(ep.obs(), eps[0].obs());
                assert_eq!(ep.simulation().generalised_state(), eps[0].simulation().generalised_state());
                assert_eq!(ep.record(), eps[0].record());
            }
        }
        assert!(eps.iter().all(|ep| ep.record().power_on));
        // The same fault inside reset: its first observation is the one after the 23rd step.
        let mut inside = episode(config(true, 0.0234, FaultMode::PowerLoss));
        reset(&mut inside);
        assert_eq!(inside.obs(), eps[0].obs());
        assert_eq!(inside.simulation().generalised_state(), eps[0].simulation().generalised_state());
        // Powered: the action sets the currents (direct mode: action × i_max; NaN counts as 0).
        for (ep, a) in eps.iter_mut().zip(&actions) {
            ep.step(a);
        }
        assert_eq!(eps[0].simulation().currents(), &[10.0; 6]);
        assert_eq!(eps[1].simulation().currents(), &[-10.0; 6]);
        assert_eq!(eps[2].simulation().currents(), &[0.0; 6]);
        assert_ne!(eps[0].obs(), eps[1].obs());
    }

    /// Impacts above 10 kN split at power return: `impacts` counts from the episode's first
    /// observation, `impacts_after_power` from power return (0 while off), checked every step
    /// against a twin simulation stepped with the same currents whose counter is never reset;
    /// the step's peak forces against the twin's. Returns the impacts before and after.
    fn check_impact_split(power_loss: f64, steps: usize) -> (u32, u32) {
        let mut ep = episode(config(false, power_loss, FaultMode::PowerLoss));
        reset(&mut ep);
        let mut twin = ep.simulation().clone();
        let zero = [0.0; 6];
        let return_step = (power_loss / T).round() as usize - 1;
        let mut at_return: Option<Vec<u32>> = None;
        for step in 0..steps {
            ep.step(&zero);
            twin.set_currents(&zero).unwrap();
            twin.reset_window();
            twin.step().unwrap();
            let total: Vec<u32> = twin.tdb_stats().iter().map(|s| s.impacts).collect();
            let peaks: Vec<f64> = twin.tdb_stats().iter().map(|s| s.window_peak).collect();
            let r = ep.record();
            assert_eq!(r.peak_forces, peaks, "step {step}: the step's peak TDB forces");
            assert_eq!(r.impacts, total, "step {step}: impacts since the first observation");
            if r.power_on && at_return.is_none() {
                assert_eq!(step, return_step, "power returns after round(power_loss / T) periods");
                twin.set_fault(FaultMode::None);
                at_return = Some(total.clone());
            }
            let expected: Vec<u32> = match &at_return {
                Some(before) => total.iter().zip(before).map(|(t, b)| t - b).collect(),
                None => vec![0; 3],
            };
            assert_eq!(r.impacts_after_power, expected, "step {step}: impacts after power returned");
        }
        let before: u32 = at_return.unwrap().iter().sum();
        let after: u32 = ep.record().impacts_after_power.iter().sum();
        eprintln!("power loss {power_loss} s: impacts before power return {before}, after {after}, per TDB {:?} / {:?}",
            ep.record().impacts, ep.record().impacts_after_power);
        (before, after)
    }

    /// Power returns after 27 ms, in a contact-free period between bounces (measured: no TDB
    /// force during periods 27–29, the previous bounce below 5 kN, i.e. the counter re-armed).
    #[test]
    fn impacts_split_before_and_after_power_return() {
        let (before, after) = check_impact_split(0.027, 130);
        assert!(before >= 1 && after >= 1, "impacts on both sides of the power return ({before}, {after})");
    }

    /// Power returns after 40 ms, during a bounce (11.8 kN at TDB-CD1 in period 40). Fails on
    /// 999915e: `power_returns` (inside `step`, before `fill_record`) calls `reset_stats`, which
    /// (1) zeroes the window peaks, so the step reports no TDB force (reward force term and
    /// force-limit check miss the bounce), and (2) re-arms the impact counter while the force is
    /// above 10 kN, so that bounce counts again after power return (CD1: `impacts` 7 where the
    /// simulation counted 6, `impacts_after_power` 1 where 0 bounces started after the return).
    #[test]
    fn power_return_during_a_bounce_keeps_the_step_forces_and_counts_the_bounce_once() {
        check_impact_split(0.04, 140);
    }

    /// `force_limit_in_reset`: the drop simulated in reset stops at the first control period
    /// whose peak TDB force exceeds the limit — the period at which the same drop, stepped
    /// through the episode, would terminate — and the first step terminates with the penalty
    /// and that period's peaks, power never on; below the limit it changes nothing, and by
    /// default the reset runs the whole fault.
    #[test]
    fn force_limit_in_reset_ends_the_drop_where_the_limit_is_exceeded() {
        let limit = 15e3;
        // The drop stepped through the episode (power off for the first 40 periods).
        let mut stepped = episode(config(false, 0.04, FaultMode::PowerLoss));
        reset(&mut stepped);
        let mut over = None;
        for k in 0..40 {
            stepped.step(&[0.0; 6]);
            if over.is_none() && stepped.record().peak_forces.iter().any(|&p| p > limit) {
                over = Some((k, stepped.record().peak_forces.clone()));
            }
        }
        let (k, peaks) = over.expect("the 40 ms drop exceeds 15 kN");
        assert!(k > 0, "contact after the first period");
        let mut limited = episode(EnvConfig { force_limit_n: limit, force_limit_in_reset: true, ..config(true, 0.04, FaultMode::PowerLoss) });
        reset(&mut limited);
        assert!(!limited.record().power_on);
        limited.step(&[0.0; 6]);
        let r = limited.record();
        assert!(r.terminated && !r.diverged && !r.power_on);
        assert_eq!(r.terms.termination, -limited.config().reward_weights.termination_penalty);
        assert_eq!(r.peak_forces, peaks, "the peaks of period {k}, as the stepped drop had them");
        // A snapshot of the ended reset still ends at its first step.
        let mut restored = episode(EnvConfig { force_limit_n: limit, force_limit_in_reset: true, ..config(true, 0.04, FaultMode::PowerLoss) });
        reset(&mut restored);
        let snap = limited.snapshot();
        restored.restore(serde_json::from_str(&serde_json::to_string(&snap).unwrap()).unwrap()).unwrap();
        restored.step(&[0.0; 6]);
        assert!(restored.record().terminated);
        // Default (off), or a limit never reached: power returns after the whole fault.
        for cfg in [EnvConfig { force_limit_n: limit, ..config(true, 0.04, FaultMode::PowerLoss) },
                    EnvConfig { force_limit_in_reset: true, ..config(true, 0.04, FaultMode::PowerLoss) }] {
            let mut ep = episode(cfg);
            reset(&mut ep);
            assert!(ep.record().power_on);
        }
    }

    /// A TDB force above `force_limit` in a step terminates it with the penalty; the limit does
    /// not change the trajectory.
    #[test]
    fn force_limit_terminates_the_step_that_exceeds_it() {
        let limit = 15e3;
        let mut limited = episode(EnvConfig { force_limit_n: limit, ..config(false, 0.04, FaultMode::PowerLoss) });
        let mut free = episode(config(false, 0.04, FaultMode::PowerLoss));
        reset(&mut limited);
        reset(&mut free);
        let penalty = limited.config().reward_weights.termination_penalty;
        let (mut terminated, mut below) = (0, 0);
        for step in 0..80 {
            limited.step(&[0.0; 6]);
            free.step(&[0.0; 6]);
            let (r, f) = (limited.record(), free.record());
            assert_eq!(r.peak_forces, f.peak_forces, "step {step}");
            let over = r.peak_forces.iter().any(|&p| p > limit);
            assert_eq!(r.terminated, over, "step {step}: peaks {:?}", r.peak_forces);
            assert!(!f.terminated && !f.diverged && !r.diverged);
            if over {
                terminated += 1;
                assert_eq!(r.terms.termination, -penalty);
                assert_eq!(r.reward, f.reward - penalty);
            } else {
                assert_eq!(r.terms.termination, 0.0);
                assert_eq!(r.reward, f.reward);
                below += u32::from(r.peak_forces.iter().any(|&p| p > 0.0));
            }
        }
        eprintln!("force limit {limit} N: {terminated} steps over, {below} steps in contact below");
        assert!(terminated >= 1 && below >= 1);
    }

    /// `controller_trip`: the bias stays, the control currents are zero, so the AMBs pull with
    /// their negative stiffness k_s: resting on the TDBs at the end of a long trip (no spin), the
    /// TDBs carry m g − Σ k_s y_amb (y_amb < 0 at the actuator nodes), against m g after a
    /// power loss. Rayleigh α raised to 200 1/s so that the bouncing dies out within the 0.3 s
    /// trip (with the preset's α = 1 the rotor still moves at 2 cm/s); at rest damping exerts no
    /// force, so the balance does not depend on it.
    #[test]
    fn controller_trip_episodes_keep_the_negative_stiffness() {
        let rest = |fault: FaultMode| {
            let mut cfg = config(false, 0.3, fault);
            cfg.scenario.speed_range_hz = [0.0; 2];
            let mut rotor = presets::load("paper").unwrap();
            rotor.damping.alpha = 200.0;
            let mut ep = episode_of(rotor, cfg);
            reset(&mut ep);
            for _ in 0..299 {
                assert!(!ep.record().power_on && ep.obs()[POWER_FLAG] == 0.0);
                assert_eq!(ep.simulation().fault(), fault);
                ep.step(&[1.0; 6]);
                assert!(ep.simulation().currents().iter().all(|&i| i == 0.0));
            }
            assert!(!ep.record().power_on, "the 300th step returns the power");
            let sim = ep.simulation();
            let lift: f64 = sim.tdb_forces().iter().map(|f| f.fy).sum();
            let (q, v) = sim.physical_state();
            let pull: f64 = sim.rotor().ambs.iter().map(|a| a.displacement_stiffness * q[index(a.node, Dof::Y)]).sum();
            let speed = v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
            (lift, pull, speed, sim.rotor().total_mass() * STANDARD_GRAVITY)
        };
        let (lift_trip, pull, speed_trip, weight) = rest(FaultMode::ControllerTrip);
        let (lift_loss, _, speed_loss, _) = rest(FaultMode::PowerLoss);
        eprintln!("controller trip: TDBs {lift_trip} N = m g {weight} N - k_s y {pull} N? ({:e}); power loss: {lift_loss} N ({:e}); max |v| {speed_trip:e}, {speed_loss:e} m/s",
            lift_trip / (weight - pull) - 1.0, lift_loss / weight - 1.0);
        assert!(pull < -0.5 * weight, "the AMBs pull the rotor down ({pull} N)");
        // Measured 9.5e-10 and 6.0e-10 (residual motion 9e-11 m/s).
        assert!((lift_trip / (weight - pull) - 1.0).abs() < 5e-9);
        assert!((lift_loss / weight - 1.0).abs() < 5e-9);
    }

    // ---- The reset bank (issue 13) ----

    use super::super::reset_bank::{entry_seed, BankKey};
    use super::super::{Autoreset, Batch};
    use rayon::prelude::*;

    /// Drop at 40-60 Hz with unbalance and 20-30 ms faults, static baseline, sensor noise
    /// `noise`; settle 10 ms.
    fn bank_config(n: usize, noise: f64) -> EnvConfig {
        EnvConfig {
            task: Task::Drop,
            scenario: Scenario { speed_range_hz: [40.0, 60.0], unbalance_range_gmm: [0.0, 500.0], phase_range_deg: [0.0, 360.0], power_loss_range_s: [0.02, 0.03], fault_mode: FaultMode::PowerLoss },
            control_period_s: T,
            sensor_noise_m: noise,
            reset_bank: n,
            ..EnvConfig::default()
        }
    }

    fn bits(obs: &[f32]) -> Vec<u32> {
        obs.iter().map(|x| x.to_bits()).collect()
    }

    fn json<T: serde::Serialize>(x: &T) -> String {
        serde_json::to_string(x).unwrap()
    }

    /// The snapshot with both random streams (env and sensor noise) blanked.
    fn without_streams(mut s: EpisodeSnapshot) -> serde_json::Value {
        s.run.rng = ChaCha8Rng::seed_from_u64(0);
        s.run.params.bank_entry = None;
        let mut v = serde_json::to_value(&s).unwrap();
        v["sim"]["run"]["rng"] = serde_json::Value::Null;
        v
    }

    /// Entry i is bitwise a fresh episode's direct reset with seed s_i (snapshot, observation,
    /// record, params, state); the banked env draws i and the noise seed from its own stream
    /// (reset(seed) reseeds it, reset() continues it) and reseeds the sensor noise with it.
    #[test]
    fn a_bank_entry_is_the_direct_reset_with_its_seed() {
        let n = 4u64;
        let mut banked = episode(bank_config(n as usize, 1e-7));
        let bank = banked.reset_bank().expect("reset_bank = 4 makes a bank").clone();
        assert_eq!(bank.len(), 4);
        let mut stream = ChaCha8Rng::seed_from_u64(11);
        for k in 0..6 {
            let seed = (k == 0).then_some(11);
            banked.reset(seed, &ResetOptions::default()).unwrap();
            let i = stream.random_range(0..n);
            let noise_seed = stream.next_u64();
            assert_eq!(banked.params().bank_entry, Some(i), "reset {k}: the entry drawn from the env's stream");
            assert_eq!(banked.run.rng, stream, "reset {k}: the env's stream continues after the draw");
            let mut direct = episode(bank_config(0, 1e-7));
            assert!(direct.reset_bank().is_none());
            direct.reset(Some(entry_seed(i)), &ResetOptions::default()).unwrap();
            assert_eq!(json(&*bank.entry(i as usize).unwrap()), json(&direct.snapshot()), "entry {i} = direct reset with seed s_{i}");
            assert_eq!(bits(banked.obs()), bits(direct.obs()));
            assert_eq!(banked.record(), direct.record());
            assert_eq!(EpisodeParams { bank_entry: None, ..*banked.params() }, *direct.params());
            assert_eq!(banked.simulation().generalised_state(), direct.simulation().generalised_state());
            assert_eq!(without_streams(banked.snapshot()), without_streams(direct.snapshot()));
            let noise = serde_json::to_value(banked.simulation().snapshot()).unwrap()["run"]["rng"].clone();
            assert_eq!(noise, serde_json::to_value(ChaCha8Rng::seed_from_u64(noise_seed)).unwrap(), "sensor noise reseeded from the env's stream");
        }
        assert!(bank.filled() <= 4 && bank.builds() <= bank.filled());
    }

    /// Without sensor noise a banked episode then runs bitwise as the direct one: the restore is
    /// complete (simulation, baseline state, episode state).
    #[test]
    fn a_banked_episode_steps_as_the_direct_one() {
        let mut banked = episode(EnvConfig { action_mode: ActionMode::Residual, ..bank_config(2, 0.0) });
        banked.reset(Some(5), &ResetOptions::default()).unwrap();
        let i = banked.params().bank_entry.unwrap();
        let mut direct = episode(EnvConfig { action_mode: ActionMode::Residual, ..bank_config(0, 0.0) });
        direct.reset(Some(entry_seed(i)), &ResetOptions::default()).unwrap();
        for step in 0..20 {
            let a = [0.3 * (step as f64 * 0.7).sin(); 6];
            banked.step(&a);
            direct.step(&a);
            assert_eq!(bits(banked.obs()), bits(direct.obs()), "step {step}");
            assert_eq!(banked.record(), direct.record(), "step {step}");
        }
    }

    /// A bank entry keeps its period maps alive, so an episode restored from it uses those very
    /// maps (no eigen-decomposition at its speed) and still steps bitwise as the direct reset;
    /// also when the entry's plant has a k_s of its own (a model of its own, sim::plant).
    #[test]
    fn banked_episodes_reuse_the_maps_the_entry_keeps() {
        let own_ks = Randomisation { amb_negative_stiffness_scale_range: [0.9, 1.1], ..Randomisation::default() };
        for randomisation in [Randomisation::default(), own_ks] {
            let modal = |n| EnvConfig { action_mode: ActionMode::Residual, integrator: crate::sim::options::Integrator::Modal, randomisation, ..bank_config(n, 0.0) };
            let mut first = episode(modal(2));
            first.reset(Some(5), &ResetOptions::default()).unwrap();
            let i = first.params().bank_entry.unwrap() as usize;
            let bank = first.reset_bank().unwrap().clone();
            let kept = bank.entry_maps(i).expect("built in this process").addresses();
            assert!(kept.len() >= 3, "the entry keeps its modal maps (contact, flight and its basis): {}", kept.len());
            // A new env of the same configuration (its own model and caches) shares the bank.
            let mut banked = episode(modal(2));
            banked.reset(Some(5), &ResetOptions::default()).unwrap();
            assert_eq!(banked.params().bank_entry, Some(i as u64));
            assert_eq!(banked.plant().amb_negative_stiffness_scale != vec![1.0; 3], randomisation != Randomisation::default());
            let mut direct = episode(modal(0));
            direct.reset(Some(entry_seed(i as u64)), &ResetOptions::default()).unwrap();
            for step in 0..40 {
                banked.step(&[0.0; 6]);
                direct.step(&[0.0; 6]);
                assert_eq!(bits(banked.obs()), bits(direct.obs()), "step {step}");
            }
            let used = banked.simulation().shared_maps().addresses();
            assert!(used.iter().any(|p| kept.contains(p)), "the banked episode runs on a map the entry kept");
        }
    }

    /// Reset options bypass the bank: the reset is the direct one.
    #[test]
    fn reset_options_bypass_the_bank() {
        let options = ResetOptions { power_loss_range_s: Some([0.025; 2]), ..Default::default() };
        let mut banked = episode(bank_config(3, 1e-7));
        let mut direct = episode(bank_config(0, 1e-7));
        banked.reset(Some(9), &options).unwrap();
        direct.reset(Some(9), &options).unwrap();
        assert_eq!(banked.params().bank_entry, None);
        assert_eq!(json(&banked.snapshot()), json(&direct.snapshot()));
        assert_eq!(bits(banked.obs()), bits(direct.obs()));
    }

    /// Eight envs sharing a fresh bank of 3 entries, reset twice each (seeded, then continued)
    /// in parallel on `threads` threads (`reverse`: in the opposite order): every env's state.
    fn banked_resets(threads: usize, reverse: bool) -> (Vec<String>, usize, usize) {
        let mut template = episode(bank_config(3, 1e-7));
        template.bank = None;
        let bank = super::super::ResetBank::create(&template, BankKey::of(&template), 3, None).unwrap();
        let mut eps: Vec<Episode> = (0..8).map(|_| Episode { bank: Some(bank.clone()), ..template.clone() }).collect();
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| {
            let run = |(k, e): (usize, &mut Episode)| {
                e.reset(Some(100 + k as u64), &ResetOptions::default()).unwrap();
                e.reset(None, &ResetOptions::default()).unwrap();
            };
            if reverse {
                eps.par_iter_mut().enumerate().rev().for_each(run);
            } else {
                eps.par_iter_mut().enumerate().for_each(run);
            }
        });
        (eps.iter().map(|e| json(&e.snapshot())).collect(), bank.filled(), bank.builds())
    }

    /// Bank results do not depend on the thread count or on which env built an entry; each
    /// entry is built once.
    #[test]
    fn bank_results_do_not_depend_on_the_threads() {
        let (one, filled, builds) = banked_resets(1, false);
        assert_eq!(builds, filled, "each entry built once");
        let (two, filled2, builds2) = banked_resets(2, true);
        assert_eq!(builds2, filled2, "each entry built once with two threads racing");
        assert_eq!(one, two);
    }

    /// Env i of a batch of any size, sharing the process's bank, is the same as alone.
    #[test]
    fn bank_results_do_not_depend_on_the_batch_size() {
        let cfg = bank_config(3, 1e-7);
        let rotor = presets::load("paper").unwrap();
        let ep = episode_of(rotor.clone(), cfg.clone());
        let sim = Simulation::new(&rotor, cfg.sim_options(&rotor)).unwrap();
        let lone = |seeds: &[u64], pos: usize| {
            let mut b = Batch::new(cfg.clone(), &sim, &ep.baseline, seeds.len(), Autoreset::NextStep, Some(3)).unwrap();
            b.reset(Some(seeds), None, &ResetOptions::default()).unwrap();
            assert!(b.info(pos).params.bank_entry.is_some());
            let mut out = vec![(bits(b.env(pos).obs()), json(b.info(pos)))];
            for step in 0..8 {
                let a: Vec<f64> = (0..seeds.len()).flat_map(|_| (0..6).map(move |k| ((k + step) as f64).sin())).collect();
                b.step(&a).unwrap();
                out.push((bits(b.env(pos).obs()), json(b.info(pos))));
            }
            out
        };
        assert_eq!(lone(&[40, 41, 42], 2), lone(&[42], 0));
        assert_eq!(lone(&[40, 41, 42], 0), lone(&[40], 0));
    }

    /// The disk cache: a second bank of the key reads the first one's entries (bitwise the same,
    /// no build); a damaged entry is rebuilt.
    #[test]
    fn the_bank_disk_cache_is_read_back_and_damaged_entries_are_rebuilt() {
        let dir = std::env::temp_dir().join(format!("rotor-bank-test-{}", std::process::id()));
        let mut template = episode(bank_config(2, 1e-7));
        template.bank = None;
        let key = BankKey::of(&template);
        let sub = dir.join(&key.hash);
        let first = super::super::ResetBank::create(&template, key.clone(), 2, Some(sub.clone())).unwrap();
        let (e0, e1) = (first.entry(0).unwrap(), first.entry(1).unwrap());
        assert_eq!(first.builds(), 2);
        assert!(sub.join("0.json").exists() && sub.join("1.json").exists() && sub.join("key.txt").exists());
        std::fs::write(sub.join("1.json"), b"{not json").unwrap();
        let second = super::super::ResetBank::create(&template, key, 2, Some(sub.clone())).unwrap();
        assert_eq!(json(&*second.entry(0).unwrap()), json(&*e0));
        assert_eq!(second.builds(), 0, "entry 0 read from disk");
        assert_eq!(json(&*second.entry(1).unwrap()), json(&*e1));
        assert_eq!(second.builds(), 1, "the damaged entry 1 rebuilt");
        // Another configuration has another key (and directory).
        let other = episode(EnvConfig { settle_time_s: 0.02, ..bank_config(2, 1e-7) });
        assert_ne!(BankKey::of(&other).hash, BankKey::of(&template).hash);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// Envs of one configuration share one bank in the process; N and the key select it.
    #[test]
    fn envs_of_one_configuration_share_the_bank() {
        let a = episode(bank_config(5, 1e-7));
        let b = episode(bank_config(5, 1e-7));
        let c = episode(bank_config(6, 1e-7));
        let d = episode(EnvConfig { force_limit_n: 50e3, ..bank_config(5, 1e-7) });
        assert!(Arc::ptr_eq(a.reset_bank().unwrap(), b.reset_bank().unwrap()));
        assert!(!Arc::ptr_eq(a.reset_bank().unwrap(), c.reset_bank().unwrap()));
        assert!(!Arc::ptr_eq(a.reset_bank().unwrap(), d.reset_bank().unwrap()));
    }

    // ---- Domain randomisation (issue 15) ----

    use super::super::Randomisation;

    /// Drop at 40-60 Hz with unbalance, 20-40 ms faults, sensor noise 1e-7 m, randomisation
    /// `r`.
    fn dr_config(r: Randomisation, integrator: crate::sim::options::Integrator) -> EnvConfig {
        EnvConfig {
            task: Task::Drop,
            scenario: Scenario { speed_range_hz: [40.0, 60.0], unbalance_range_gmm: [0.0, 500.0], phase_range_deg: [0.0, 360.0], power_loss_range_s: [0.02, 0.04], fault_mode: FaultMode::PowerLoss },
            control_period_s: T,
            sensor_noise_m: 1e-7,
            randomisation: r,
            integrator,
            ..EnvConfig::default()
        }
    }

    fn wide() -> Randomisation {
        Randomisation {
            amb_current_stiffness_scale_range: [0.9, 1.1],
            amb_max_current_scale_range: [0.8, 1.2],
            sensor_bias_range_m: [-1e-5, 1e-5],
            sensor_noise_range_m: Some([0.0, 3e-7]),
            tdb_support_stiffness_scale_range: [0.7, 1.3],
            tdb_support_damping_scale_range: [0.7, 1.3],
            tdb_friction_dynamic_range: Some([0.05, 0.2]),
            amb_negative_stiffness_scale_range: [0.9, 1.1],
        }
    }

    /// Explicitly nominal ranges (every range degenerate at the nominal value, the noise range
    /// at `sensor_noise_m`, μ_d at the rotor file's 0.1) run bitwise as the defaults, HHT and
    /// modal: observations, records and snapshots over resets and steps.
    #[test]
    fn explicitly_nominal_ranges_are_bitwise_the_defaults() {
        use crate::sim::options::Integrator;
        let nominal = Randomisation { sensor_noise_range_m: Some([1e-7; 2]), tdb_friction_dynamic_range: Some([0.1; 2]), ..Randomisation::default() };
        for integrator in [Integrator::Hht, Integrator::Modal] {
            let mut a = episode(dr_config(Randomisation::default(), integrator));
            let mut b = episode(dr_config(nominal, integrator));
            for k in 0..2 {
                let seed = (k == 0).then_some(21);
                a.reset(seed, &ResetOptions::default()).unwrap();
                b.reset(seed, &ResetOptions::default()).unwrap();
                assert_eq!(bits(a.obs()), bits(b.obs()));
                for step in 0..15 {
                    let act = [0.2 * (step as f64).sin(); 6];
                    a.step(&act);
                    b.step(&act);
                    assert_eq!(bits(a.obs()), bits(b.obs()), "{integrator:?} reset {k} step {step}");
                    assert_eq!(a.record(), b.record());
                }
                assert_eq!(json(&a.snapshot()), json(&b.snapshot()));
            }
        }
    }

    /// The plant draws do not move the episode's own: speed, unbalance, phase, fault duration
    /// (and the sensor-noise seed) are those of the nominal env, for seeded and continued resets.
    #[test]
    fn the_plant_stream_is_separate() {
        let mut a = episode(dr_config(Randomisation::default(), Default::default()));
        let mut b = episode(dr_config(wide(), Default::default()));
        for k in 0..3 {
            let seed = (k == 0).then_some(5);
            a.reset(seed, &ResetOptions::default()).unwrap();
            b.reset(seed, &ResetOptions::default()).unwrap();
            assert_eq!(a.params(), b.params(), "reset {k}");
            assert_eq!(a.run.rng, b.run.rng, "reset {k}: the episode stream is where the nominal env's is");
            assert_ne!(a.plant(), b.plant());
        }
    }

    /// Drawn plants lie in the ranges, reset(seed) repeats them, reset options fix a value, and
    /// the simulation integrates the drawn plant.
    #[test]
    fn the_plant_is_drawn_in_its_ranges_and_fixed_by_options() {
        let mut ep = episode(dr_config(wide(), Default::default()));
        let mut seen = Vec::new();
        for k in 0..4 {
            ep.reset((k == 0).then_some(8), &ResetOptions::default()).unwrap();
            let p = ep.plant().clone();
            assert!(p.amb_current_stiffness_scale.iter().all(|&x| (0.9..=1.1).contains(&x)));
            assert!(p.tdb_friction_dynamic.iter().all(|&x| (0.05..=0.2).contains(&x)));
            assert!(p.amb_negative_stiffness_scale.iter().all(|&x| (0.9..=1.1).contains(&x) && x != 1.0));
            let (ambs, gain, tdbs, bias) = ep.simulation().plant();
            assert_eq!(ambs[1].displacement_stiffness, ep.simulation().rotor().ambs[1].displacement_stiffness * p.amb_negative_stiffness_scale[1]);
            assert_eq!(gain[2], p.amb_current_stiffness_scale[1]);
            assert_eq!(ambs[0].max_current, ep.simulation().rotor().ambs[0].max_current * p.amb_max_current_scale[0]);
            assert_eq!(tdbs[1].support_stiffness, ep.simulation().rotor().tdbs[1].support_stiffness * p.tdb_support_stiffness_scale[1]);
            assert_eq!(tdbs[2].friction_dynamic, p.tdb_friction_dynamic[2]);
            assert_eq!(bias, p.sensor_bias_m.as_slice());
            seen.push(p);
        }
        ep.reset(Some(8), &ResetOptions::default()).unwrap();
        assert_eq!(*ep.plant(), seen[0], "reset(seed) draws the same plant again");
        let options = ResetOptions { amb_current_stiffness_scale_range: Some([1.05; 2]), tdb_friction_dynamic_range: Some([0.15; 2]), sensor_noise_range_m: Some([2e-7; 2]), ..Default::default() };
        ep.reset(Some(8), &options).unwrap();
        assert_eq!(ep.plant().amb_current_stiffness_scale, vec![1.05; 3]);
        assert_eq!(ep.plant().tdb_friction_dynamic, vec![0.15; 3]);
        assert_eq!(ep.plant().sensor_noise_m, 2e-7);
        assert_eq!(ep.plant().tdb_support_stiffness_scale, seen[0].tdb_support_stiffness_scale, "the other draws unchanged");
        let bad = ResetOptions { tdb_support_damping_scale_range: Some([1.2, 1.1]), ..Default::default() };
        let e = ep.reset(None, &bad).unwrap_err().to_string();
        assert!(e.contains("tdb_support_damping_scale_range"), "{e}");
    }

    /// Snapshots carry the plant: restored into a fresh (nominal) episode, a randomised episode
    /// continues bitwise.
    #[test]
    fn a_randomised_snapshot_continues_bitwise() {
        let mut a = episode(dr_config(wide(), Default::default()));
        a.reset(Some(2), &ResetOptions::default()).unwrap();
        for k in 0..3 {
            a.step(&[0.1 * k as f64; 6]);
        }
        let mut b = episode(dr_config(wide(), Default::default()));
        b.restore(serde_json::from_str(&json(&a.snapshot())).unwrap()).unwrap();
        assert_eq!(b.simulation().plant().2, a.simulation().plant().2);
        for k in 3..10 {
            a.step(&[0.1 * k as f64; 6]);
            b.step(&[0.1 * k as f64; 6]);
            assert_eq!(bits(a.obs()), bits(b.obs()), "step {k}");
            assert_eq!(a.record(), b.record());
        }
    }

    /// The randomised plant changes the dynamics: a stiffer TDB support or a larger μ_d changes
    /// the peak TDB forces of the same drop (same seed, zero actions), and with the nominal
    /// values fixed by options the drop is the default one.
    #[test]
    fn a_randomised_plant_changes_the_drop() {
        let peaks = |options: ResetOptions| {
            let mut ep = episode(config(false, 0.04, FaultMode::PowerLoss));
            ep.reset(Some(3), &options).unwrap();
            let mut peak = [0.0f64; 3];
            for _ in 0..40 {
                ep.step(&[0.0; 6]);
                for (p, f) in peak.iter_mut().zip(&ep.record().peak_forces) {
                    *p = p.max(*f);
                }
            }
            peak
        };
        let nominal = peaks(ResetOptions::default());
        let fixed = peaks(ResetOptions { tdb_support_stiffness_scale_range: Some([1.0; 2]), tdb_friction_dynamic_range: Some([0.1; 2]), ..Default::default() });
        let stiff = peaks(ResetOptions { tdb_support_stiffness_scale_range: Some([1.3; 2]), ..Default::default() });
        let rough = peaks(ResetOptions { tdb_friction_dynamic_range: Some([0.2; 2]), speed_range_hz: Some([50.0; 2]), ..Default::default() });
        eprintln!("peak TDB forces (N): nominal {nominal:?}, k_t x 1.3 {stiff:?}, mu_d 0.2 {rough:?}");
        assert_eq!(nominal, fixed);
        // Measured: k_t x 1.3 raises the peaks by 0.7-2.5 % (the Hertz contact carries most of
        // the load), mu_d 0.2 by 0.6-1.0 % (the friction adds a tangential part).
        for k in 0..3 {
            assert!(stiff[k] > 1.005 * nominal[k], "TDB {k}: a stiffer support gives a harder impact");
            assert!(rough[k] > 1.003 * nominal[k], "TDB {k}: more friction, a larger force");
        }
    }
}
