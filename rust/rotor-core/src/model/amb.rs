use serde::Serialize;

/// Radial active magnetic bearing (both axes), linearised as f = k_s x + k_i i per axis
/// (paper Eq. 4; differential driving mode). Used by the time-domain simulation; modal analysis
/// treats AMBs as absent (they act only in closed loop).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Amb {
    /// Unique name, e.g. `AMB-CD1`.
    pub name: String,
    /// Actuator node.
    pub node: usize,
    /// Displacement sensor node (non-collocated with the actuator).
    pub sensor_node: usize,
    /// Displacement (negative) stiffness factor k_s (N/m). Default 7.5e6 (paper Table 1).
    pub displacement_stiffness: f64,
    /// Current stiffness factor k_i (N/A). Default 735 (paper Table 1).
    pub current_stiffness: f64,
    /// Control-current saturation |i| ≤ i_max (A).
    pub max_current: f64,
    /// Nominal air gap g₀ (m) of the optional nonlinear bias-flux model.
    pub air_gap: Option<f64>,
    /// Bias current i₀ (A) of the optional nonlinear bias-flux model.
    pub bias_current: Option<f64>,
}

impl Amb {
    /// Paper Table 1 displacement stiffness factor (N/m).
    pub const DEFAULT_DISPLACEMENT_STIFFNESS: f64 = 7.5e6;
    /// Paper Table 1 current stiffness factor (N/A).
    pub const DEFAULT_CURRENT_STIFFNESS: f64 = 735.0;
}
