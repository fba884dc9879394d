//! Simulation options: all defaults in one `impl Default`.

use super::hht::HhtParams;
use crate::forces::amb::AmbForceModel;
use crate::forces::loads::STANDARD_GRAVITY;
use crate::model::{AmplifierSettings, Rotor, SpinDynamics, Unbalance};

/// Which model to integrate. Both use the same HHT-α integrator and force laws.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ModelKind {
    /// Full-order FE model (4 DoF per node), adaptive step sizes h = T_c / 2^k chosen by the
    /// local error estimate; the accuracy reference. Cost ∝ n² per step (n = 304 for `paper`).
    Full {
        /// Local error bound per step on the local DoFs (m).
        tolerance: f64,
    },
    /// Craig–Bampton model (boundary = local DoFs, plus `modes` fixed-interface modes) with a
    /// fixed number of substeps per control period: fixed cost, suitable for batches.
    Reduced { modes: usize, substeps: usize },
}

impl ModelKind {
    /// Default full-order reference: 1e-9 m local error per step.
    pub const FULL: ModelKind = ModelKind::Full { tolerance: 1e-9 };
    /// Default reduced model, chosen by the convergence study (docs/convergence.md).
    pub const REDUCED: ModelKind = ModelKind::Reduced { modes: 32, substeps: 10 };
}

/// Integrator of the reduced model's control periods that the free-flight map does not take
/// (contact, or the map off).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Integrator {
    /// HHT-α substeps on the whole reduced state, contact Newton on the local DoFs
    /// ([`super::hht`]).
    #[default]
    Hht,
    /// Exact exponential steps in modal coordinates with the contact force held first-order
    /// over each substep and solved on the TDB DoFs ([`super::modal_step`]); periods it cannot
    /// take (amplifiers, bias-flux AMBs, rolling TDBs, a varying speed, an ill-conditioned
    /// eigenbasis, a failed contact iteration) fall back to HHT.
    Modal,
}

/// Options of a [`super::Simulation`].
#[derive(Debug, Clone, PartialEq)]
pub struct SimOptions {
    /// Constant spin speed Ω (rad/s, about +z).
    pub spin: f64,
    pub model: ModelKind,
    /// Control period T_c (s): AMB currents are held (zero-order hold) over one period.
    /// Default 1e-4 s (10 kHz).
    pub control_period: f64,
    pub amb_model: AmbForceModel,
    /// Standard deviation of additive Gaussian sensor noise (m). Default 0.
    pub sensor_noise: f64,
    /// Seed of the sensor-noise generator.
    pub seed: u64,
    /// Gravitational acceleration along −y (m/s²). Default 9.80665.
    pub gravity: f64,
    /// Unbalance used by the simulation (the rotor file's by default, see [`SimOptions::for_rotor`]).
    pub unbalance: Option<Unbalance>,
    pub hht: HhtParams,
    /// Impacts are counted when a TDB force rises through this level (N). Default 10 kN (paper).
    pub impact_threshold: f64,
    /// A penetration beyond this many clearances counts as divergence. Default 50.
    pub divergence_penetration: f64,
    /// Reduced model, linear AMBs, fault mode none: integrate a control period that stays clear
    /// of the TDBs with its exact discretisation ([`super::free_flight`]) instead of HHT
    /// substeps. Default true. Costs ≈ 145 KiB per simulation for the period map. Not used
    /// while the speed varies (spin dynamics with the drive off) or with an amplifier model
    /// (both change the inputs within a period).
    pub free_flight: bool,
    /// Spin speed as a state (issue 20; model, equations and sources at [`SpinDynamics`]):
    /// `spin` is then the initial speed. `None` (default): constant speed `spin`, the paper's
    /// assumption. [`SimOptions::for_rotor`] takes the rotor file's `[spin]` table.
    pub spin_dynamics: Option<SpinDynamics>,
    /// Speed quantum δ (rad/s) of the speed-dependent matrices with spin dynamics: D = C + Ω_q G
    /// with Ω_q = δ round(Ω/δ), re-set (and the HHT iteration matrices rebuilt, shared between
    /// simulations at the same Ω_q) when |Ω − Ω_q| exceeds δ/2, so the gyroscopic moments are
    /// those of a speed within δ/2 of the true one: a relative error ≤ δ/(2Ω), 1.6e-4 at 50 Hz
    /// for the default δ = 0.1 rad/s. The initial speed is used exactly until the first
    /// requantisation. The unbalance force, its angle and the friction use the exact Ω.
    pub speed_quantum: f64,
    /// Every sleeve TDB of the rotor becomes a rolling-element TDB with the defaults of
    /// [`crate::model::RollingElement::for_journal`] (rolling TDBs of the rotor file keep their
    /// parameters). Default false.
    pub rolling_tdbs: bool,
    /// Amplifier model for every AMB, replacing the rotor file's (`[[amb]]` keys `inductance`,
    /// `resistance`, `bus_voltage`, `current_loop`); the inductance defaults per AMB to
    /// [`crate::model::Amplifier::default_inductance`]. `None` (default): the rotor file's
    /// amplifiers, if any (ideal currents otherwise).
    pub amplifier: Option<AmplifierSettings>,
    /// Integrator of the reduced model's non-free-flight periods. Default [`Integrator::Hht`].
    pub integrator: Integrator,
}

impl Default for SimOptions {
    fn default() -> Self {
        Self {
            spin: 0.0,
            model: ModelKind::REDUCED,
            control_period: 1e-4,
            amb_model: AmbForceModel::Linear,
            sensor_noise: 0.0,
            seed: 0,
            gravity: STANDARD_GRAVITY,
            unbalance: None,
            hht: HhtParams::default(),
            impact_threshold: 10e3,
            divergence_penetration: 50.0,
            free_flight: true,
            spin_dynamics: None,
            speed_quantum: 0.1,
            rolling_tdbs: false,
            amplifier: None,
            integrator: Integrator::Hht,
        }
    }
}

impl SimOptions {
    /// Defaults with the rotor file's unbalance and spin dynamics (`[spin]`).
    pub fn for_rotor(rotor: &Rotor) -> Self {
        Self { unbalance: rotor.unbalance, spin_dynamics: rotor.spin, ..Self::default() }
    }
}
