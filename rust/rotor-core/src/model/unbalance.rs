use serde::Serialize;

/// Mass unbalance at a node: force m e ω² in the rotating direction ωt + phase.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, serde::Deserialize)]
pub struct Unbalance {
    pub node: usize,
    /// Unbalance magnitude m e (kg m); 500 g mm = 5e-4 kg m.
    pub magnitude: f64,
    /// Phase θ at t = 0 (rad), measured from +x towards +y.
    pub phase: f64,
}
