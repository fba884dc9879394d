//! Simulation options: all defaults in one `impl Default`.

use super::hht::HhtParams;
use crate::forces::amb::AmbForceModel;
use crate::forces::loads::STANDARD_GRAVITY;
use crate::model::{Rotor, Unbalance};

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
    /// substeps. Default true. Costs ≈ 145 KiB per simulation for the period map.
    pub free_flight: bool,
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
        }
    }
}

impl SimOptions {
    /// Defaults with the rotor file's unbalance.
    pub fn for_rotor(rotor: &Rotor) -> Self {
        Self { unbalance: rotor.unbalance, ..Self::default() }
    }
}
