//! Active magnetic bearing force per axis (paper Eq. 4, DESIGN §2).
//!
//! Sign convention: the force acts ON THE ROTOR along the axis of the displacement x (m) of the
//! actuator node; a positive control current i (A) pushes towards +x.
//!
//! * Linearised (paper): f = k_s x + k_i i. k_s > 0 is destabilising (negative stiffness).
//! * Bias-flux (differential driving mode, two opposing electromagnets with bias i₀, gap g₀):
//!   f = k₀ [ (i₀ + i)² / (g₀ − x)² − (i₀ − i)² / (g₀ + x)² ], k₀ = k_i g₀² / (4 i₀).
//!   At the centre ∂f/∂i = 4 k₀ i₀ / g₀² = k_i and ∂f/∂x = 4 k₀ i₀² / g₀³ = k_i i₀ / g₀ = k_s
//!   (the rotor file enforces i₀/g₀ = k_s/k_i). Currents beyond ±i₀ switch one magnet off
//!   (a magnet cannot pull with negative current): each coil current is clamped at ≥ 0. The gap
//!   is clamped at 1 % of g₀ so that the force stays finite if the rotor reaches the stator.
//!
//! Fault modes: `PowerLoss` — no force at all (the paper's drop); `ControllerTrip` — bias stays,
//! control current is zero: f = k_s x (linear) or the bias-flux force at i = 0.

use crate::model::Amb;

/// Which AMB force law to use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum AmbForceModel {
    /// f = k_s x + k_i i: the paper's model; exact at the centre, no saturation of the flux.
    #[default]
    Linear,
    /// Differential bias-flux model; needs `air_gap` and `bias_current` in the rotor file.
    /// Nonlinear in x and i away from the centre.
    BiasFlux,
}

/// State of the AMB system.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum FaultMode {
    /// Amplifiers powered, controller running.
    #[default]
    #[serde(alias = "None")]
    None,
    /// All AMB forces zero (loss of power: the rotor drops onto the TDBs).
    #[serde(alias = "PowerLoss")]
    PowerLoss,
    /// Bias on, control currents zero: only the negative stiffness remains.
    #[serde(alias = "ControllerTrip")]
    ControllerTrip,
}

/// Clamps a commanded control current to |i| ≤ i_max (A). NaN commands become 0.
pub fn saturate(amb: &Amb, current: f64) -> f64 {
    if current.is_nan() {
        0.0
    } else {
        current.clamp(-amb.max_current, amb.max_current)
    }
}

/// Force (N) on the rotor along one axis at the actuator node.
pub fn amb_force(amb: &Amb, model: AmbForceModel, fault: FaultMode, displacement: f64, current: f64) -> f64 {
    let current = match fault {
        FaultMode::PowerLoss => return 0.0,
        FaultMode::ControllerTrip => 0.0,
        FaultMode::None => saturate(amb, current),
    };
    match model {
        AmbForceModel::Linear => amb.displacement_stiffness * displacement + amb.current_stiffness * current,
        AmbForceModel::BiasFlux => {
            let (g0, i0) = match (amb.air_gap, amb.bias_current) {
                (Some(g), Some(i)) => (g, i),
                // Validated at simulation build time; fall back to the linear law defensively.
                _ => return amb.displacement_stiffness * displacement + amb.current_stiffness * current,
            };
            let k0 = amb.current_stiffness * g0 * g0 / (4.0 * i0);
            let gap_pos = (g0 - displacement).max(0.01 * g0);
            let gap_neg = (g0 + displacement).max(0.01 * g0);
            let i_pos = (i0 + current).max(0.0);
            let i_neg = (i0 - current).max(0.0);
            k0 * (i_pos * i_pos / (gap_pos * gap_pos) - i_neg * i_neg / (gap_neg * gap_neg))
        }
    }
}

/// The part of the AMB force that is linear in the displacement, k_s (N/m), for a fault mode:
/// what the implicit integrators fold into the stiffness matrix (−k_s on the actuator DoFs).
pub fn linear_negative_stiffness(amb: &Amb, model: AmbForceModel, fault: FaultMode) -> f64 {
    match (model, fault) {
        (_, FaultMode::PowerLoss) | (AmbForceModel::BiasFlux, _) => 0.0,
        (AmbForceModel::Linear, _) => amb.displacement_stiffness,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn amb(air_gap: Option<f64>, bias: Option<f64>) -> Amb {
        Amb {
            name: "A".into(),
            node: 0,
            sensor_node: 0,
            displacement_stiffness: 7.5e6,
            current_stiffness: 735.0,
            max_current: 10.0,
            air_gap,
            bias_current: bias,
            amplifier: None,
        }
    }

    #[test]
    fn bias_flux_matches_linear_gains_at_centre() {
        let g0 = 6e-4;
        let a = amb(Some(g0), Some(7.5e6 / 735.0 * g0));
        let f = |x: f64, i: f64| amb_force(&a, AmbForceModel::BiasFlux, FaultMode::None, x, i);
        let (dx, di) = (1e-9, 1e-6);
        let ks = (f(dx, 0.0) - f(-dx, 0.0)) / (2.0 * dx);
        let ki = (f(0.0, di) - f(0.0, -di)) / (2.0 * di);
        assert!((ks - 7.5e6).abs() < 1e-5 * 7.5e6, "k_s {ks}");
        assert!((ki - 735.0).abs() < 1e-6 * 735.0, "k_i {ki}");
        assert_eq!(f(0.0, 0.0), 0.0);
        // Away from the centre the nonlinear law is stiffer than the linearisation.
        assert!(f(3e-4, 0.0) > 7.5e6 * 3e-4);
    }

    #[test]
    fn saturation_and_faults() {
        let a = amb(None, None);
        assert_eq!(amb_force(&a, AmbForceModel::Linear, FaultMode::None, 0.0, 50.0), 735.0 * 10.0);
        assert_eq!(amb_force(&a, AmbForceModel::Linear, FaultMode::PowerLoss, 1e-4, 5.0), 0.0);
        assert_eq!(amb_force(&a, AmbForceModel::Linear, FaultMode::ControllerTrip, 1e-4, 5.0), 7.5e6 * 1e-4);
        assert_eq!(saturate(&a, f64::NAN), 0.0);
    }
}
