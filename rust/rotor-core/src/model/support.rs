use serde::Serialize;

/// Linear bearing at a node (for modal checks and comparisons with ROSS). Acts on x and y only.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Support {
    pub node: usize,
    /// Stiffness in x (N/m).
    pub kxx: f64,
    /// Stiffness in y (N/m).
    pub kyy: f64,
    /// Viscous damping in x (N s/m).
    pub cxx: f64,
    /// Viscous damping in y (N s/m).
    pub cyy: f64,
}
