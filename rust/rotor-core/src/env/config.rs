//! Environment configuration: the one schema of every option of `RotorDrop`/`RotorLevitate`
//! (the task, the ranges sampled at each reset, the action mode, the reward weights, the
//! model), with its units, its defaults ([`EnvConfig::for_task`], one `impl Default`) and its
//! validation ([`EnvConfig::validate`], errors name the field as the user wrote it).
//!
//! Field names and units are the ones users type (`gymnasium.make("RotorDrop-v0",
//! speed_range_hz=(50, 150))`): Hz, g mm, degrees, s, m, N. Everything but the three scenario
//! ranges is already SI; those are converted to rad/s, kg m and rad at one place,
//! [`Scenario::si`]. The Python package reads this schema ([`EnvConfig::schema`]) for its
//! argument tables and passes keyword arguments through unchanged ([`EnvConfig::from_json`]).

use crate::error::RotorError;
use crate::forces::amb::FaultMode;
use crate::model::{Rotor, Unbalance};
use crate::sim::{ModelKind, SimOptions};
use crate::sim::options::Integrator;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Hz → rad/s.
pub const HZ: f64 = 2.0 * PI;
/// g mm → kg m.
pub const GMM: f64 = 1e-6;
/// Degrees → rad.
pub const DEG: f64 = PI / 180.0;
/// Integration step of the reduced model (s): the convergence study's 10 substeps of 100 µs
/// (docs/convergence.md); the substeps per control period are `round(T / h)`.
pub const INTEGRATION_STEP: f64 = 1e-5;

/// Which episode: catch-and-relevitate after a power loss, or lift from rest.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Task {
    /// Rotor at rest on the TDBs, AMBs powered from t = 0: lift to the axis and hold.
    Levitate,
    /// Rotor levitated at speed under the baseline; AMB fault for a sampled duration; power
    /// returns and the agent must catch and re-levitate it.
    #[default]
    Drop,
}

/// What the action means.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum ActionMode {
    /// Currents = action × i_max.
    #[default]
    Direct,
    /// Currents = baseline LQR currents + action × residual_scale × i_max.
    Residual,
}

/// A closed interval [lo, hi] sampled uniformly (lo = hi: a fixed value).
pub type Range = [f64; 2];

/// How a range is written: a number (a fixed value) or a pair [lo, hi] (schema only; the
/// values are read by [`range_arg`]).
#[derive(JsonSchema)]
#[serde(untagged)]
#[allow(dead_code)]
pub enum RangeArg {
    Fixed(f64),
    Pair([f64; 2]),
}

/// Serde for ranges: a number x reads as [x, x]; a pair as written (order checked by
/// validation).
pub mod range_arg {
    use super::Range;
    use serde::de::{self, SeqAccess, Visitor};
    use serde::{Deserializer, Serializer};

    struct RangeVisitor;

    impl<'de> Visitor<'de> for RangeVisitor {
        type Value = Range;
        fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
            f.write_str("a number or a pair (lo, hi)")
        }
        fn visit_f64<E: de::Error>(self, v: f64) -> Result<Range, E> {
            Ok([v, v])
        }
        fn visit_i64<E: de::Error>(self, v: i64) -> Result<Range, E> {
            Ok([v as f64; 2])
        }
        fn visit_u64<E: de::Error>(self, v: u64) -> Result<Range, E> {
            Ok([v as f64; 2])
        }
        fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Range, A::Error> {
            let lo: f64 = seq.next_element()?.ok_or_else(|| de::Error::invalid_length(0, &self))?;
            let hi: f64 = seq.next_element()?.ok_or_else(|| de::Error::invalid_length(1, &self))?;
            if seq.next_element::<f64>()?.is_some() {
                return Err(de::Error::invalid_length(3, &self));
            }
            Ok([lo, hi])
        }
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Range, D::Error> {
        d.deserialize_any(RangeVisitor)
    }

    pub fn serialize<S: Serializer>(r: &Range, s: S) -> Result<S::Ok, S::Error> {
        serde::Serialize::serialize(r, s)
    }

    /// The same for an optional range (a missing or null key: `None`).
    pub mod option {
        use super::{Range, RangeVisitor};
        use serde::{Deserializer, Serializer};

        pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Option<Range>, D::Error> {
            struct Opt;
            impl<'de> serde::de::Visitor<'de> for Opt {
                type Value = Option<Range>;
                fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                    f.write_str("a number, a pair (lo, hi) or null")
                }
                fn visit_none<E: serde::de::Error>(self) -> Result<Self::Value, E> {
                    Ok(None)
                }
                fn visit_unit<E: serde::de::Error>(self) -> Result<Self::Value, E> {
                    Ok(None)
                }
                fn visit_some<D: Deserializer<'de>>(self, d: D) -> Result<Self::Value, D::Error> {
                    d.deserialize_any(RangeVisitor).map(Some)
                }
            }
            d.deserialize_option(Opt)
        }

        pub fn serialize<S: Serializer>(r: &Option<Range>, s: S) -> Result<S::Ok, S::Error> {
            serde::Serialize::serialize(r, s)
        }
    }
}

/// Weights of the reward terms (formula at [`super::reward`]); all ≥ 0, dimensionless.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct RewardWeights {
    /// w_d: weight of the mean squared radial sensor displacement (per clearance²).
    pub displacement: f64,
    /// w_f: weight of the summed TDB peak forces (per 10 kN).
    pub force: f64,
    /// w_u: weight of the mean squared current (per i_max²).
    pub current: f64,
    /// w_l: reward of a levitated step.
    pub levitated: f64,
    /// Subtracted once when an episode ends catastrophically (divergence, force limit).
    pub termination_penalty: f64,
}

impl Default for RewardWeights {
    fn default() -> Self {
        Self { displacement: 1.0, force: 1.0, current: 0.1, levitated: 1.0, termination_penalty: 100.0 }
    }
}

/// The ranges sampled at each reset (user units); `reset(options=...)` may override any of
/// them for one episode ([`super::ResetOptions`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(default)]
pub struct Scenario {
    /// Spin speed range (Hz), up to 1 kHz.
    #[serde(with = "range_arg")]
    #[schemars(with = "RangeArg")]
    pub speed_range_hz: Range,
    /// Unbalance magnitude range (g mm) at the rotor file's [unbalance] node.
    #[serde(with = "range_arg")]
    #[schemars(with = "RangeArg")]
    pub unbalance_range_gmm: Range,
    /// Unbalance phase range (deg).
    #[serde(with = "range_arg")]
    #[schemars(with = "RangeArg")]
    pub phase_range_deg: Range,
    /// Duration range of the AMB fault (s); Drop only.
    #[serde(with = "range_arg")]
    #[schemars(with = "RangeArg")]
    pub power_loss_range_s: Range,
    /// The AMB fault of the Drop task: "power_loss" (all AMB forces zero) or
    /// "controller_trip" (bias on, control currents zero).
    pub fault_mode: FaultMode,
}

impl Default for Scenario {
    /// The Drop task's ranges.
    fn default() -> Self {
        Self {
            speed_range_hz: [50.0, 150.0],
            unbalance_range_gmm: [0.0, 1000.0],
            phase_range_deg: [0.0, 360.0],
            power_loss_range_s: [0.02, 0.2],
            fault_mode: FaultMode::PowerLoss,
        }
    }
}

/// A scenario's ranges in SI units (rad/s, kg m, rad, s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScenarioSi {
    pub speed: Range,
    pub unbalance: Range,
    pub phase: Range,
    pub power_loss: Range,
    pub fault: FaultMode,
}

/// Every option of an environment (user units; see the module docs).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(default)]
pub struct EnvConfig {
    /// Set by the environment class, not an argument.
    #[serde(skip)]
    #[schemars(skip)]
    pub task: Task,
    /// "direct" (currents = action × i_max) or "residual" (baseline LQR + action ×
    /// residual_scale × i_max).
    pub action_mode: ActionMode,
    #[serde(flatten)]
    pub scenario: Scenario,
    /// The simulated plant's ranges (domain randomisation; nominal by default).
    #[serde(flatten)]
    pub randomisation: super::randomisation::Randomisation,
    /// Drop: simulate the fault inside reset (the episode starts when power returns) or as the
    /// first part of the episode (actions have no effect while the power is off).
    pub power_loss_in_reset: bool,
    /// Drop, with `power_loss_in_reset`: apply `force_limit_n` to the fault simulated inside
    /// reset too. A TDB force above the limit before power returns ends the simulation there;
    /// the first step then terminates with the penalty (power never returns) and reports that
    /// control period's peak TDB forces. Default false (RotorDrop-v0/-v1 unchanged: the limit
    /// applies from the first step on). The episode is lost either way — the limit is the
    /// catastrophic force — and stopping saves the simulation of a destroyed TDB, which at high
    /// speed and friction (dry whirl) costs up to minutes of bisected substeps.
    pub force_limit_in_reset: bool,
    /// Drop: levitated time under the baseline before the fault (s).
    pub settle_time_s: f64,
    /// Agent and baseline control period T (s), 1e-5 to 1e-2; currents are held over it
    /// (zero-order hold) and the model integrates it in round(T / 10 µs) steps.
    pub control_period_s: f64,
    /// Residual mode: the action's authority (fraction of i_max).
    pub residual_scale: f64,
    /// Sensor noise standard deviation (m).
    pub sensor_noise_m: f64,
    /// Levitated radius (fraction of the smallest TDB clearance c): every sensor's radial
    /// displacement below it, no TDB contact during the step, power on.
    pub levitated_tolerance: f64,
    /// Success (`is_success`): levitated without interruption for at least this long (s).
    pub success_hold_time_s: f64,
    /// A TDB force above this ends the episode (terminated, catastrophic) (N).
    pub force_limit_n: f64,
    /// Append the reduced model's state (q, q̇) to the observation (for asymmetric critics).
    pub privileged_obs: bool,
    /// Weights of the reward terms: a dict with any of displacement, force, current,
    /// levitated, termination_penalty.
    pub reward_weights: RewardWeights,
    /// Fixed-interface modes of the reduced model.
    pub modes: usize,
    /// Control periods clear of the TDBs use the exact period map (docs/performance.md;
    /// `crate::sim::free_flight`); false: HHT substeps always.
    pub exact_free_flight: bool,
    /// Integrator of the periods in or near contact: "hht" (HHT-α substeps, RotorDrop-v0) or
    /// "modal" (exact exponential substeps in modal coordinates with the contact solved on
    /// the TDB DoFs, RotorDrop-v1; docs/performance.md).
    pub integrator: Integrator,
    /// Reset bank size N (0: off). With N > 0 a reset without options restores one of N
    /// starts, drawn uniformly (with replacement) from the env's stream, instead of simulating
    /// settle and fault; entry i is exactly a direct reset with a fixed seed s_i, built once per
    /// process and shared by every env of the same configuration (docs/performance.md).
    pub reset_bank: usize,
    /// Directory of the reset bank's disk cache (None: memory only); entries are kept in
    /// `<dir>/<key>/<i>.json`, so a second process starts warm.
    pub reset_bank_dir: Option<String>,
}

impl Default for EnvConfig {
    /// `RotorDrop`'s defaults.
    fn default() -> Self {
        Self {
            task: Task::Drop,
            action_mode: ActionMode::Direct,
            scenario: Scenario::default(),
            randomisation: Default::default(),
            power_loss_in_reset: true,
            force_limit_in_reset: false,
            settle_time_s: 0.01,
            control_period_s: 1e-3,
            residual_scale: 0.2,
            sensor_noise_m: 1e-7,
            levitated_tolerance: 0.25,
            success_hold_time_s: 0.05,
            force_limit_n: 100e3,
            privileged_obs: false,
            reward_weights: RewardWeights::default(),
            modes: 32,
            exact_free_flight: true,
            integrator: Integrator::Hht,
            reset_bank: 0,
            reset_bank_dir: None,
        }
    }
}

fn check_range(name: &'static str, r: Range, min: f64, max: f64, unit: &str) -> Result<(), RotorError> {
    if !(r[0].is_finite() && r[1].is_finite() && r[0] >= min && r[0] <= r[1] && r[1] <= max) {
        return Err(RotorError::InvalidArgument {
            name,
            expected: format!("a number or a pair (lo, hi) with {min} <= lo <= hi <= {max} ({unit})"),
            got: format!("[{}, {}]", r[0], r[1]),
        });
    }
    Ok(())
}

fn check_positive(name: &'static str, v: f64, max: f64, unit: &str) -> Result<(), RotorError> {
    if !(v.is_finite() && v > 0.0 && v <= max) {
        return Err(RotorError::InvalidArgument { name, expected: format!("a positive value up to {max:e} ({unit})"), got: v.to_string() });
    }
    Ok(())
}

fn check_non_negative(name: &'static str, v: f64, max: f64, unit: &str) -> Result<(), RotorError> {
    if !(v.is_finite() && v >= 0.0 && v <= max) {
        return Err(RotorError::InvalidArgument { name, expected: format!("a value from 0 to {max:e} ({unit})"), got: v.to_string() });
    }
    Ok(())
}

/// Upper bounds where a larger value can only be a mistake (or would run for hours: every
/// second of power loss or settling is 1000 control periods of simulation in each reset).
/// Speed: 1 kHz keeps the spin per 10 µs integration step below 0.063 rad.
pub const MAX_SPEED_HZ: f64 = 1000.0;
/// 0.1 kg m.
pub const MAX_UNBALANCE_GMM: f64 = 1e5;
pub const MAX_DURATION_S: f64 = 10.0;
/// Control period (s): from one integration step (10 µs) to 10 ms.
pub const CONTROL_PERIOD_RANGE_S: [f64; 2] = [1e-5, 1e-2];
/// Reward weights beyond this overflow the reward of a bad step.
pub const MAX_REWARD_WEIGHT: f64 = 1e6;
/// Fixed-interface modes of the reduced model.
pub const MAX_MODES: usize = 1000;

fn scaled(r: Range, factor: f64) -> Range {
    [r[0] * factor, r[1] * factor]
}

impl Scenario {
    pub fn validate(&self) -> Result<(), RotorError> {
        check_range("speed_range_hz", self.speed_range_hz, 0.0, MAX_SPEED_HZ, "Hz")?;
        check_range("unbalance_range_gmm", self.unbalance_range_gmm, 0.0, MAX_UNBALANCE_GMM, "g mm")?;
        check_range("phase_range_deg", self.phase_range_deg, -5.7e7, 5.7e7, "deg")?;
        check_range("power_loss_range_s", self.power_loss_range_s, 0.0, MAX_DURATION_S, "s")?;
        if self.fault_mode == FaultMode::None {
            return Err(RotorError::InvalidArgument { name: "fault_mode", expected: "'power_loss' or 'controller_trip'".into(), got: "'none'".into() });
        }
        Ok(())
    }

    /// The ranges in SI units: the one place the env's user units are converted.
    pub fn si(&self) -> ScenarioSi {
        ScenarioSi {
            speed: scaled(self.speed_range_hz, HZ),
            unbalance: scaled(self.unbalance_range_gmm, GMM),
            phase: scaled(self.phase_range_deg, DEG),
            power_loss: self.power_loss_range_s,
            fault: self.fault_mode,
        }
    }
}

impl EnvConfig {
    /// The defaults of a task: `RotorDrop`'s ([`Default`]) or `RotorLevitate`'s (at rest, no
    /// unbalance, no fault).
    pub fn for_task(task: Task) -> Self {
        match task {
            Task::Drop => Self::default(),
            Task::Levitate => Self {
                task,
                scenario: Scenario { speed_range_hz: [0.0; 2], unbalance_range_gmm: [0.0; 2], power_loss_range_s: [0.0; 2], ..Scenario::default() },
                ..Self::default()
            },
        }
    }

    /// The task's defaults overridden by `overrides` (a JSON object of arguments, user units),
    /// validated. Errors name the argument: an unknown one ([`RotorError::UnknownArgument`]),
    /// a value of the wrong type ([`RotorError::InvalidValue`]) or out of range.
    pub fn from_json(task: Task, overrides: serde_json::Map<String, serde_json::Value>) -> Result<Self, RotorError> {
        // The flattened scenario's type errors carry no field path: read it alone first.
        from_value::<Scenario>(serde_json::Value::Object(overrides.clone()))?;
        from_value::<super::randomisation::Randomisation>(serde_json::Value::Object(overrides.clone()))?;
        let mut config = crate::schema::overlay(&Self::for_task(task), overrides)?;
        config.task = task;
        config.validate()?;
        Ok(config)
    }

    /// JSON schema of the arguments (descriptions, types, `RotorDrop` defaults).
    pub fn schema() -> serde_json::Value {
        crate::schema::schema::<Self>()
    }

    pub fn validate(&self) -> Result<(), RotorError> {
        self.scenario.validate()?;
        self.randomisation.validate()?;
        let [lo, hi] = CONTROL_PERIOD_RANGE_S;
        if !(self.control_period_s >= lo * (1.0 - 1e-12) && self.control_period_s <= hi) {
            return Err(RotorError::InvalidArgument { name: "control_period_s", expected: format!("a period from {lo:e} to {hi:e} s"), got: self.control_period_s.to_string() });
        }
        if !(1..=MAX_MODES).contains(&self.modes) {
            return Err(RotorError::InvalidArgument { name: "modes", expected: format!("an integer from 1 to {MAX_MODES}"), got: self.modes.to_string() });
        }
        if self.reset_bank > super::reset_bank::MAX_ENTRIES {
            return Err(RotorError::InvalidArgument { name: "reset_bank", expected: format!("an integer from 0 (off) to {}", super::reset_bank::MAX_ENTRIES), got: self.reset_bank.to_string() });
        }
        if self.reset_bank_dir.as_deref().is_some_and(|d| d.trim().is_empty()) {
            return Err(RotorError::InvalidArgument { name: "reset_bank_dir", expected: "None or a directory path".into(), got: "an empty string".into() });
        }
        check_non_negative("settle_time_s", self.settle_time_s, MAX_DURATION_S, "s")?;
        check_non_negative("residual_scale", self.residual_scale, 10.0, "fraction of i_max")?;
        check_non_negative("sensor_noise_m", self.sensor_noise_m, 1e-3, "m")?;
        check_positive("levitated_tolerance", self.levitated_tolerance, 10.0, "fraction of the clearance")?;
        check_positive("force_limit_n", self.force_limit_n, 1e9, "N")?;
        check_non_negative("success_hold_time_s", self.success_hold_time_s, MAX_DURATION_S, "s")?;
        let w = &self.reward_weights;
        for (name, v) in [
            ("reward_weights.displacement", w.displacement),
            ("reward_weights.force", w.force),
            ("reward_weights.current", w.current),
            ("reward_weights.levitated", w.levitated),
            ("reward_weights.termination_penalty", w.termination_penalty),
        ] {
            check_non_negative(name, v, MAX_REWARD_WEIGHT, "dimensionless")?;
        }
        Ok(())
    }

    /// Whole control periods closest to a duration (at least 0).
    pub fn periods(&self, duration: f64) -> u64 {
        (duration / self.control_period_s).round().max(0.0) as u64
    }

    /// Integration substeps per control period: round(T / [`INTEGRATION_STEP`]), at least 1
    /// (ties to even).
    pub fn substeps(&self) -> usize {
        (self.control_period_s / INTEGRATION_STEP).round_ties_even().max(1.0) as usize
    }

    /// The simulation of one env of this configuration: the reduced model with the config's
    /// period, substeps, modes, noise and free-flight choice; the rotor file's unbalance node
    /// (magnitude and phase are drawn per episode) and spin table.
    pub fn sim_options(&self, rotor: &Rotor) -> SimOptions {
        SimOptions {
            control_period: self.control_period_s,
            model: ModelKind::Reduced { modes: self.modes, substeps: self.substeps() },
            sensor_noise: self.sensor_noise_m,
            free_flight: self.exact_free_flight,
            integrator: self.integrator,
            unbalance: rotor.unbalance.map(|u| Unbalance { magnitude: 0.0, ..u }),
            ..SimOptions::for_rotor(rotor)
        }
    }
}

pub use crate::schema::from_value;

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn overrides(v: serde_json::Value) -> serde_json::Map<String, serde_json::Value> {
        v.as_object().unwrap().clone()
    }

    #[test]
    fn no_arguments_give_the_task_defaults() {
        for task in [Task::Drop, Task::Levitate] {
            assert_eq!(EnvConfig::from_json(task, overrides(json!({}))).unwrap(), EnvConfig::for_task(task));
        }
        assert_eq!(EnvConfig::for_task(Task::Levitate).scenario.speed_range_hz, [0.0, 0.0]);
    }

    #[test]
    fn arguments_override_and_a_number_fixes_a_range() {
        let c = EnvConfig::from_json(Task::Drop, overrides(json!({
            "speed_range_hz": 120, "power_loss_range_s": [0.05, 0.1], "action_mode": "residual",
            "fault_mode": "controller_trip", "reward_weights": {"force": 2.5}, "modes": 20,
        }))).unwrap();
        assert_eq!(c.scenario.speed_range_hz, [120.0, 120.0]);
        assert_eq!(c.scenario.power_loss_range_s, [0.05, 0.1]);
        assert_eq!(c.action_mode, ActionMode::Residual);
        assert_eq!(c.scenario.fault_mode, FaultMode::ControllerTrip);
        assert_eq!(c.reward_weights, RewardWeights { force: 2.5, ..RewardWeights::default() });
        assert_eq!(c.modes, 20);
        // The other fields keep the defaults.
        assert_eq!(c.settle_time_s, EnvConfig::default().settle_time_s);
    }

    #[test]
    fn errors_name_the_argument() {
        let err = |v: serde_json::Value| EnvConfig::from_json(Task::Drop, overrides(v)).unwrap_err().to_string();
        let e = err(json!({"speed_range": [1, 2]}));
        assert!(e.contains("unexpected keyword argument 'speed_range'") && e.contains("speed_range_hz"), "{e}");
        let e = err(json!({"settle_time_s": true}));
        assert!(e.contains("'settle_time_s'") && e.contains("boolean"), "{e}");
        let e = err(json!({"modes": 2.5}));
        assert!(e.contains("'modes'"), "{e}");
        let e = err(json!({"privileged_obs": "no"}));
        assert!(e.contains("'privileged_obs'"), "{e}");
        let e = err(json!({"reward_weights": {"forse": 1}}));
        assert!(e.contains("reward_weights") && e.contains("forse"), "{e}");
        let e = err(json!({"speed_range_hz": [150, 50]}));
        assert!(e.contains("'speed_range_hz'") && e.contains("(Hz)"), "{e}");
        let e = err(json!({"speed_range_hz": [1, 2, 3]}));
        assert!(e.contains("'speed_range_hz'"), "{e}");
        let e = err(json!({"fault_mode": "none"}));
        assert!(e.contains("'fault_mode'"), "{e}");
        let e = err(json!({"control_period_s": 0.1}));
        assert!(e.contains("'control_period_s'"), "{e}");
    }

    /// Every argument is in the schema with a description and its default; the schema's
    /// properties are exactly the arguments.
    #[test]
    fn the_schema_documents_every_argument() {
        let schema = EnvConfig::schema();
        let props = schema["properties"].as_object().unwrap();
        let defaults = serde_json::to_value(EnvConfig::default()).unwrap();
        let args = defaults.as_object().unwrap();
        let mut a: Vec<_> = args.keys().collect();
        let mut p: Vec<_> = props.keys().collect();
        a.sort();
        p.sort();
        assert_eq!(a, p);
        for (k, v) in props {
            assert!(v["description"].as_str().is_some_and(|d| d.len() > 10), "{k} undocumented: {v}");
        }
    }

    /// The SI conversion of the ranges (the one place): Hz · 2π, g mm · 1e-6, deg · π/180.
    #[test]
    fn scenario_si_converts_the_user_units() {
        let s = Scenario::default().si();
        assert_eq!(s.speed, [50.0 * 2.0 * PI, 150.0 * 2.0 * PI]);
        assert_eq!(s.unbalance, [0.0, 1e-3]);
        assert_eq!(s.phase, [0.0, 2.0 * PI]);
        assert_eq!(s.power_loss, [0.02, 0.2]);
    }

    #[test]
    fn substeps_round_the_period_to_integration_steps() {
        let c = |t: f64| EnvConfig { control_period_s: t, ..EnvConfig::default() }.substeps();
        assert_eq!(c(1e-3), 100);
        assert_eq!(c(1e-4), 10);
        assert_eq!(c(1e-5), 1);
        assert_eq!(c(2.5e-5), 2); // ties to even, as Python's round()
    }
}
