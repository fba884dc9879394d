use serde::Serialize;

/// Rigid disc (impeller, hub, coupling half) attached at a node.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Disc {
    pub node: usize,
    /// Mass m (kg).
    pub mass: f64,
    /// Polar moment of inertia I_p about the shaft axis (kg m²).
    pub polar_inertia: f64,
    /// Diametral moment of inertia I_d about a diameter through the disc centre (kg m²).
    pub diametral_inertia: f64,
}
