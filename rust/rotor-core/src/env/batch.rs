//! A batch of environments stepped in parallel (rayon): the native vector env, the SB3
//! adapter and the single env (a batch of one without autoreset) all run through here.
//!
//! A batch of one runs on the calling thread; larger batches on [`super::pool`].
//! Each env has its own random stream and state, so env i's trajectory depends only on its own
//! seed and actions: results are identical for any batch size and thread count.

use super::config::EnvConfig;
use super::episode::{Episode, EpisodeParams, EpisodeSnapshot, ResetOptions, StepRecord};
use super::pool::pool;
use crate::control::LinearController;
use crate::error::RotorError;
use crate::interrupt::Watch;
use crate::sim::{PlantVariation, Simulation};
use rayon::prelude::*;
use std::sync::Arc;

/// What happens after an episode ends.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Autoreset {
    /// Nothing: stepping on continues the ended episode (a single Gymnasium env).
    Disabled,
    /// Gymnasium's NEXT_STEP: the step after a done resets that env (action ignored) and
    /// returns the reset observation with reward 0, terminated = truncated = false.
    NextStep,
    /// Stable-baselines3: the done step already returns the next episode's first observation;
    /// the terminal one is kept in [`Batch::final_obs`].
    SameStep,
}

/// What a step reports for one env: the step's record and the episode's values. For an env
/// whose episode ended in a SAME_STEP batch step, this describes the terminal step (the
/// observation already belongs to the next episode).
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct EnvInfo {
    pub record: StepRecord,
    pub params: EpisodeParams,
    /// The episode's simulated plant (domain randomisation).
    #[serde(default)]
    pub plant: PlantVariation,
    /// Steps since the episode's first observation.
    pub elapsed: u64,
    /// Simulated time (s).
    pub time: f64,
    /// Applied currents (A).
    pub currents: Vec<f64>,
}

impl EnvInfo {
    fn capture(&mut self, env: &Episode) {
        self.record.clone_from(env.record());
        self.params = *env.params();
        self.plant.clone_from(env.plant());
        self.elapsed = env.elapsed();
        self.time = env.simulation().time();
        self.currents.clear();
        self.currents.extend_from_slice(env.simulation().currents());
    }
}

/// What a batch keeps per env besides the episode (serialised in snapshots).
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
struct SlotState {
    info: EnvInfo,
    pending_reset: bool,
    truncated: bool,
    /// This step was an autoreset (NEXT_STEP).
    was_reset: bool,
    /// SAME_STEP: the episode ended in this step; `final_obs` holds its last observation.
    has_final: bool,
    final_obs: Vec<f32>,
    /// DISABLED autoreset: the episode terminated; further steps return its terminal state
    /// frozen (reward 0, terminated) until a reset — the simulation does not go on and the
    /// termination penalty is paid once.
    #[serde(default)]
    ended: bool,
    /// Set until the env's first reset, and again after an interrupted step of the batch or
    /// an interrupted reset of this env (it may be half advanced): the batch refuses to step
    /// until every such env is reset.
    #[serde(default)]
    needs_reset: bool,
}

/// One env's snapshot: the episode's and the slot's state.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
struct SlotSnapshot {
    env: EpisodeSnapshot,
    #[serde(flatten)]
    state: SlotState,
}

#[derive(Debug, Clone)]
struct Slot {
    env: Episode,
    state: SlotState,
}

impl Slot {
    fn step(&mut self, action: &[f64], mode: Autoreset, max_steps: Option<u64>) {
        self.state.was_reset = false;
        self.state.has_final = false;
        self.state.truncated = false;
        if self.state.ended {
            self.state.info.record.reward = 0.0;
            self.state.info.record.terms = Default::default();
            return;
        }
        if self.state.pending_reset {
            self.state.pending_reset = false;
            self.state.was_reset = true;
            self.reset_quietly(None);
            self.state.info.capture(&self.env);
            return;
        }
        self.env.step(action);
        self.state.info.capture(&self.env);
        let terminated = self.env.record().terminated;
        self.state.truncated = !terminated && max_steps.is_some_and(|m| self.env.elapsed() >= m);
        if terminated || self.state.truncated {
            match mode {
                Autoreset::Disabled => self.state.ended = terminated,
                Autoreset::NextStep => self.state.pending_reset = true,
                Autoreset::SameStep => {
                    self.state.final_obs.copy_from_slice(self.env.obs());
                    self.state.has_final = true;
                    self.reset_quietly(None);
                }
            }
        }
    }

    /// An autoreset cannot report an error to the caller (the same reset succeeded before);
    /// should it fail, the env is flagged diverged and its next step ends it.
    fn reset_quietly(&mut self, seed: Option<u64>) {
        if self.env.reset(seed, &ResetOptions::default()).is_err() {
            self.env.mark_diverged();
        }
    }
}

/// N environments sharing one configuration.
#[derive(Debug, Clone)]
pub struct Batch {
    slots: Vec<Slot>,
    autoreset: Autoreset,
    max_episode_steps: Option<u64>,
    n_actions: usize,
}

impl Batch {
    /// `template`: the simulation every env starts from (cloned); `baseline`: the LQR.
    pub fn new(
        config: EnvConfig,
        template: &Simulation,
        baseline: &LinearController,
        num_envs: usize,
        autoreset: Autoreset,
        max_episode_steps: Option<u64>,
    ) -> Result<Self, RotorError> {
        if num_envs == 0 {
            return Err(RotorError::InvalidArgument { name: "num_envs", expected: "at least 1".into(), got: "0".into() });
        }
        if max_episode_steps == Some(0) {
            return Err(RotorError::InvalidArgument { name: "max_episode_steps", expected: "at least 1 (or None)".into(), got: "0".into() });
        }
        let config = Arc::new(config);
        let first = Episode::new(config, template.clone(), baseline.clone())?;
        let dim = first.obs().len();
        let n_actions = first.max_current().len();
        let mut info = EnvInfo::default();
        info.capture(&first);
        let state = SlotState { info, pending_reset: false, truncated: false, was_reset: false, has_final: false, final_obs: vec![0.0; dim], ended: false, needs_reset: true };
        let slot = Slot { env: first, state };
        Ok(Self { slots: vec![slot; num_envs], autoreset, max_episode_steps, n_actions })
    }

    pub fn len(&self) -> usize {
        self.slots.len()
    }

    pub fn is_empty(&self) -> bool {
        self.slots.is_empty()
    }

    pub fn n_actions(&self) -> usize {
        self.n_actions
    }

    pub fn obs_dim(&self) -> usize {
        self.slots[0].env.obs().len()
    }

    pub fn env(&self, i: usize) -> &Episode {
        &self.slots[i].env
    }

    /// Resets the envs where `mask` is true (all if None); env i is reseeded with `seeds[i]` if
    /// seeds are given (the Python envs pass s + i for a seed s), else continues its stream.
    pub fn reset(&mut self, seeds: Option<&[u64]>, mask: Option<&[bool]>, options: &ResetOptions) -> Result<(), RotorError> {
        let n = self.slots.len();
        if let Some(m) = mask {
            if m.len() != n {
                return Err(RotorError::InvalidArgument { name: "reset_mask", expected: format!("{n} booleans"), got: format!("{}", m.len()) });
            }
        }
        if let Some(s) = seeds {
            if s.len() != n {
                return Err(RotorError::InvalidArgument { name: "seed", expected: format!("{n} seeds (one per env)"), got: format!("{}", s.len()) });
            }
        }
        options.apply(&self.slots[0].env.config().scenario)?;
        options.randomisation(&self.slots[0].env.config().randomisation)?.validate_for(self.slots[0].env.simulation().rotor())?;
        let watch = Watch::current();
        let reset = |(i, slot): (usize, &mut Slot)| -> Result<(), RotorError> {
            if mask.is_none_or(|m| m[i]) {
                slot.state.pending_reset = false;
                slot.state.was_reset = false;
                slot.state.has_final = false;
                slot.state.truncated = false;
                slot.state.ended = false;
                // Until it succeeds the env may be half reset.
                slot.state.needs_reset = true;
                watch.armed(|| slot.env.reset(seeds.map(|s| s[i]), options))?;
                slot.state.needs_reset = false;
                slot.state.info.capture(&slot.env);
            }
            Ok(())
        };
        if self.slots.len() == 1 {
            self.slots.iter_mut().enumerate().try_for_each(reset)
        } else {
            pool().install(|| self.slots.par_iter_mut().enumerate().try_for_each(reset))
        }
    }

    /// Whether `step` is refused until some envs are reset (before their first reset, after an
    /// interrupted step or an interrupted reset).
    pub fn needs_reset(&self) -> bool {
        self.slots.iter().any(|s| s.state.needs_reset)
    }

    /// One step of every env; `actions` is row-major (num_envs × n_actions).
    pub fn step(&mut self, actions: &[f64]) -> Result<(), RotorError> {
        let m = self.n_actions;
        if actions.len() != self.slots.len() * m {
            return Err(RotorError::InvalidArgument { name: "actions", expected: format!("{} values ({} envs x {m})", self.slots.len() * m, self.slots.len()), got: format!("{}", actions.len()) });
        }
        if self.needs_reset() {
            return Err(RotorError::InvalidArgument { name: "step", expected: "a reset() first (before the first step, and after an interrupted step or reset)".into(), got: "step() without it".into() });
        }
        let (mode, max_steps) = (self.autoreset, self.max_episode_steps);
        // An interruption request stops the step between envs; the batch is then half stepped.
        let watch = Watch::current();
        let step = |slot: &mut Slot, a: &[f64]| {
            if watch.fired() {
                return Err(RotorError::Interrupted { during: "step" });
            }
            watch.armed(|| slot.step(a, mode, max_steps));
            Ok(())
        };
        let result = if self.slots.len() == 1 {
            step(&mut self.slots[0], actions)
        } else {
            let slots = &mut self.slots;
            pool().install(|| slots.par_iter_mut().zip(actions.par_chunks(m)).try_for_each(|(slot, a)| step(slot, a)))
        };
        // A request that arrived inside an env's step (e.g. in its autoreset) counts too.
        if result.is_err() || watch.fired() {
            self.slots.iter_mut().for_each(|s| s.state.needs_reset = true);
            return Err(RotorError::Interrupted { during: "step" });
        }
        Ok(())
    }

    /// The batch's running state as JSON (mid-episode pickling; floats round-trip exactly).
    pub fn snapshot_json(&self) -> String {
        let slots: Vec<SlotSnapshot> = self.slots.iter().map(|s| SlotSnapshot { env: s.env.snapshot(), state: s.state.clone() }).collect();
        serde_json::to_string(&slots).expect("snapshots serialise")
    }

    /// Restores [`Batch::snapshot_json`] of a batch with the same configuration and size.
    pub fn restore_json(&mut self, json: &str) -> Result<(), RotorError> {
        let slots: Vec<SlotSnapshot> = serde_json::from_str(json).map_err(|e| RotorError::InvalidArgument { name: "snapshot", expected: "a batch snapshot".into(), got: e.to_string() })?;
        if slots.len() != self.slots.len() {
            return Err(RotorError::InvalidArgument { name: "snapshot", expected: format!("{} envs", self.slots.len()), got: format!("{}", slots.len()) });
        }
        for (slot, s) in self.slots.iter_mut().zip(slots) {
            slot.env.restore(s.env)?;
            slot.state = s.state;
        }
        Ok(())
    }

    /// Env i's report of the last step or reset (see [`EnvInfo`]).
    pub fn info(&self, i: usize) -> &EnvInfo {
        &self.slots[i].state.info
    }

    pub fn truncated(&self, i: usize) -> bool {
        self.slots[i].state.truncated
    }

    pub fn was_reset(&self, i: usize) -> bool {
        self.slots[i].state.was_reset
    }

    /// SAME_STEP: the last observation of the episode that ended in this step, if one did.
    pub fn final_obs(&self, i: usize) -> Option<&[f32]> {
        let s = &self.slots[i];
        s.state.has_final.then_some(s.state.final_obs.as_slice())
    }

    /// Test hook of the bindings' internal-error path: panics in a worker of the batch's
    /// thread pool, as a bug inside `step` would. Never called by the library itself.
    #[doc(hidden)]
    pub fn provoke_internal_error(&mut self) {
        let last = self.slots.len().max(2) - 1;
        pool().install(|| (0..=last).into_par_iter().for_each(|i| assert!(i != last, "provoked internal error in env {i}")));
    }
}
