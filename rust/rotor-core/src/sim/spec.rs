//! The arguments of a simulation as users write them — `Simulation(rotor, ...)`, `drop(...)`,
//! the dropdown batch, the CLI — one schema ([`SimSpec`]): speeds in Hz, unbalance in g mm,
//! phases in degrees, everything else SI. [`SimSpec::options`] turns it into the core's
//! [`SimOptions`] for a rotor (the one place these units are converted) and checks every
//! value; errors name the argument.

use super::options::{Integrator, ModelKind, SimOptions};
use crate::error::RotorError;
use crate::forces::amb::AmbForceModel;
use crate::forces::loads::STANDARD_GRAVITY;
use crate::model::{Amplifier, AmplifierSettings, CurrentLoop, Rotor, SpinDrive, Unbalance};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Which model to integrate (see [`ModelKind`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum ModelName {
    /// Craig–Bampton model with fixed substeps (default).
    #[default]
    Reduced,
    /// Full-order FE model with adaptive, error-controlled steps.
    Full,
}

/// The amplifier model every AMB gets.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum AmplifierName {
    /// Ideal current tracking within the bus-voltage limit.
    Ideal,
    /// A PI current loop of `current_bandwidth_hz`.
    Pi,
}

/// Every argument of a simulation. Physics beyond the paper (spin-down, rolling TDBs,
/// amplifiers; docs/fidelity.md) is off by default (None / false), which keeps the rotor
/// file's settings — for the presets the paper's constant speed, sleeve TDBs and ideal
/// currents.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct SimSpec {
    /// Spin speed (Hz); the constant speed, or the initial one with `spin_down`.
    pub speed_hz: f64,
    /// "reduced" (Craig–Bampton, fixed substeps) or "full" (full-order FE model, adaptive
    /// error-controlled steps).
    pub model: ModelName,
    /// Reduced model: fixed-interface modes (None: 32, the convergence study's choice).
    pub modes: Option<usize>,
    /// Reduced model: integration steps per control period (None: 10).
    pub substeps: Option<usize>,
    /// Full model: local error bound per step on the TDB/AMB/sensor DoFs (m; None: 1e-9).
    pub tolerance: Option<f64>,
    /// AMB currents are held (zero-order hold) over this period (s); 1e-4 is 10 kHz.
    pub control_period: f64,
    /// "linear" (f = k_s x + k_i i) or "bias_flux" (nonlinear away from the centre).
    pub amb_model: AmbForceModel,
    /// Standard deviation of additive Gaussian sensor noise (m).
    pub sensor_noise: f64,
    /// Seed of the sensor-noise generator.
    pub seed: u64,
    /// Unbalance magnitude (g mm) at the rotor file's [unbalance] node; None: the rotor
    /// file's unbalance (if any).
    pub unbalance_gmm: Option<f64>,
    /// Unbalance phase (deg), used when `unbalance_gmm` is given.
    pub phase_deg: f64,
    /// Gravitational acceleration along −y (m/s²).
    pub gravity: f64,
    /// Reduced model, linear AMBs powered: integrate control periods that stay clear of the
    /// TDBs with their exact discretisation (docs/performance.md); contact periods always use
    /// HHT substeps.
    pub free_flight: bool,
    /// Reduced model, periods in or near contact: "hht" (HHT-α substeps on the whole state) or
    /// "modal" (exact exponential substeps in modal coordinates, the contact force held
    /// first-order and solved on the TDB DoFs; docs/performance.md). "modal" falls back to HHT
    /// with amplifiers, bias-flux AMBs, rolling TDBs or a free spin speed.
    pub integrator: Integrator,
    /// True: spin speed as a state, I_p dΩ/dt = Σ R F_t + T_drive − c_w Ω|Ω| (the rotor
    /// file's [spin] table or its defaults); false: constant speed; None: the rotor file's
    /// [spin] (if any).
    #[schemars(extend("group" = "effect"))]
    pub spin_down: Option<bool>,
    /// "hold_while_powered" (the drive holds the speed while the AMBs are powered; default)
    /// or "free".
    #[schemars(extend("group" = "effect"))]
    pub spin_drive: Option<SpinDrive>,
    /// Constant torque while the speed is free (N m; negative brakes).
    #[schemars(extend("group" = "effect"))]
    pub drive_torque: Option<f64>,
    /// Windage coefficient c_w (N m s²).
    #[schemars(extend("group" = "effect"))]
    pub windage: Option<f64>,
    /// Speed quantum of the gyroscopic matrices (rad/s; None: 0.1).
    #[schemars(extend("group" = "effect"))]
    pub speed_quantum: Option<f64>,
    /// Every sleeve TDB becomes a rolling-element TDB (inner-race inertia, drag; defaults for
    /// its journal radius).
    #[schemars(extend("group" = "effect"))]
    pub rolling_tdb: bool,
    /// "ideal" or "pi": L di/dt = v − R i, |v| ≤ bus_voltage for every AMB (None: the rotor
    /// file's amplifiers, if any).
    #[schemars(extend("group" = "effect"))]
    pub amplifier: Option<AmplifierName>,
    /// Bus voltage (V; None: 300).
    #[schemars(extend("group" = "effect"))]
    pub bus_voltage: Option<f64>,
    /// Coil inductance (H; None: k_i² / (2 k_s) per AMB, 36 mH for the paper).
    #[schemars(extend("group" = "effect"))]
    pub coil_inductance: Option<f64>,
    /// Coil resistance (Ω; None: 0.5).
    #[schemars(extend("group" = "effect"))]
    pub coil_resistance: Option<f64>,
    /// PI current-loop bandwidth (Hz; None: 2000), with amplifier "pi".
    #[schemars(extend("group" = "effect"))]
    pub current_bandwidth_hz: Option<f64>,
}

impl Default for SimSpec {
    fn default() -> Self {
        Self {
            speed_hz: 0.0,
            model: ModelName::Reduced,
            modes: None,
            substeps: None,
            tolerance: None,
            control_period: SimOptions::default().control_period,
            amb_model: AmbForceModel::Linear,
            sensor_noise: 0.0,
            seed: 0,
            unbalance_gmm: None,
            phase_deg: 0.0,
            gravity: STANDARD_GRAVITY,
            free_flight: true,
            integrator: Integrator::Hht,
            spin_down: None,
            spin_drive: None,
            drive_torque: None,
            windage: None,
            speed_quantum: None,
            rolling_tdb: false,
            amplifier: None,
            bus_voltage: None,
            coil_inductance: None,
            coil_resistance: None,
            current_bandwidth_hz: None,
        }
    }
}

fn invalid(name: &'static str, expected: &str, got: impl ToString) -> RotorError {
    RotorError::InvalidArgument { name, expected: expected.into(), got: got.to_string() }
}

impl SimSpec {
    /// The defaults of a drop (`drop`, `dropdown`): 50 Hz, no unbalance.
    pub fn drop_defaults() -> Self {
        Self { speed_hz: 50.0, unbalance_gmm: Some(0.0), ..Self::default() }
    }

    /// `base` overridden by keyword arguments (see [`crate::schema::overlay`]).
    pub fn from_json(base: &Self, overrides: serde_json::Map<String, serde_json::Value>) -> Result<Self, RotorError> {
        crate::schema::overlay(base, overrides)
    }

    pub fn schema() -> serde_json::Value {
        crate::schema::schema::<Self>()
    }

    /// The core options for `rotor`, every value checked.
    pub fn options(&self, rotor: &Rotor) -> Result<SimOptions, RotorError> {
        let model = match self.model {
            ModelName::Reduced => {
                let ModelKind::Reduced { modes, substeps } = ModelKind::REDUCED else { unreachable!() };
                ModelKind::Reduced { modes: self.modes.unwrap_or(modes), substeps: self.substeps.unwrap_or(substeps) }
            }
            ModelName::Full => {
                let ModelKind::Full { tolerance } = ModelKind::FULL else { unreachable!() };
                ModelKind::Full { tolerance: self.tolerance.unwrap_or(tolerance) }
            }
        };
        if !(self.gravity.is_finite() && self.gravity >= 0.0) {
            return Err(invalid("gravity", "an acceleration in m/s^2, >= 0", self.gravity));
        }
        let file_unbalance = rotor.unbalance;
        let unbalance = match self.unbalance_gmm {
            // None: the rotor file's unbalance (if any).
            None => file_unbalance,
            Some(g) if !(g.is_finite() && g >= 0.0) => return Err(invalid("unbalance_gmm", "an unbalance in g mm, >= 0", g)),
            Some(g) if g == 0.0 => None,
            Some(g) => {
                let node = file_unbalance
                    .map(|u| u.node)
                    .ok_or_else(|| invalid("unbalance_gmm", "a rotor file with an [unbalance] table (to say at which node it sits)", "none"))?;
                if !self.phase_deg.is_finite() {
                    return Err(invalid("phase_deg", "a finite phase in degrees", self.phase_deg));
                }
                Some(Unbalance { node, magnitude: g * 1e-6, phase: self.phase_deg.to_radians() })
            }
        };
        let mut o = SimOptions {
            spin: self.speed_hz * 2.0 * PI,
            model,
            control_period: self.control_period,
            amb_model: self.amb_model,
            sensor_noise: self.sensor_noise,
            seed: self.seed,
            gravity: self.gravity,
            unbalance,
            free_flight: self.free_flight,
            integrator: self.integrator,
            ..SimOptions::default()
        };
        self.apply_effects(&mut o, rotor)?;
        Ok(o)
    }

    /// The physics beyond the paper (spin dynamics, rolling TDBs, amplifiers).
    fn apply_effects(&self, o: &mut SimOptions, rotor: &Rotor) -> Result<(), RotorError> {
        let spin_overrides = self.spin_drive.is_some() || self.drive_torque.is_some() || self.windage.is_some() || self.speed_quantum.is_some();
        let on = match self.spin_down {
            Some(false) if spin_overrides => {
                return Err(invalid("spin_down", "no spin_drive, drive_torque, windage or speed_quantum with spin_down=False (they need the speed as a state)", "False"));
            }
            Some(on) => on,
            None => rotor.spin.is_some() || spin_overrides,
        };
        o.spin_dynamics = if on {
            let mut sd = rotor.spin.unwrap_or_default();
            if let Some(d) = self.spin_drive {
                sd.drive = d;
            }
            if let Some(t) = self.drive_torque {
                if !t.is_finite() {
                    return Err(invalid("drive_torque", "a finite torque in N m", t));
                }
                sd.drive_torque = t;
            }
            if let Some(c) = self.windage {
                if !(c.is_finite() && c >= 0.0) {
                    return Err(invalid("windage", "a windage coefficient in N m s^2, >= 0", c));
                }
                sd.windage_coefficient = c;
            }
            Some(sd)
        } else {
            None
        };
        if let Some(q) = self.speed_quantum {
            if !(q.is_finite() && q > 0.0) {
                return Err(invalid("speed_quantum", "a positive speed quantum in rad/s", q));
            }
            o.speed_quantum = q;
        }
        o.rolling_tdbs = self.rolling_tdb;
        let amp_overrides = self.bus_voltage.is_some() || self.coil_inductance.is_some() || self.coil_resistance.is_some() || self.current_bandwidth_hz.is_some();
        let current_loop = match (self.amplifier, amp_overrides) {
            (None, false) => return Ok(()),
            (None | Some(AmplifierName::Ideal), _) => {
                if self.current_bandwidth_hz.is_some() {
                    return Err(invalid("current_bandwidth_hz", "no bandwidth unless amplifier='pi'", "a bandwidth"));
                }
                CurrentLoop::Ideal
            }
            (Some(AmplifierName::Pi), _) => CurrentLoop::Pi { bandwidth_hz: self.current_bandwidth_hz.unwrap_or(Amplifier::DEFAULT_BANDWIDTH_HZ) },
        };
        let positive = |name: &'static str, v: Option<f64>| -> Result<Option<f64>, RotorError> {
            match v {
                Some(x) if !(x.is_finite() && x > 0.0) => Err(invalid(name, "a positive value", x)),
                _ => Ok(v),
            }
        };
        let resistance = self.coil_resistance.unwrap_or(Amplifier::DEFAULT_RESISTANCE);
        if !(resistance.is_finite() && resistance >= 0.0) {
            return Err(invalid("coil_resistance", "a resistance in ohm, >= 0", resistance));
        }
        o.amplifier = Some(AmplifierSettings {
            inductance: positive("coil_inductance", self.coil_inductance)?,
            resistance,
            bus_voltage: positive("bus_voltage", self.bus_voltage)?.unwrap_or(Amplifier::DEFAULT_BUS_VOLTAGE),
            current_loop,
        });
        positive("current_bandwidth_hz", self.current_bandwidth_hz)?;
        Ok(())
    }
}
