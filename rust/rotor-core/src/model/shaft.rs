use super::Material;
use serde::Serialize;

/// One cylindrical (optionally hollow) shaft element joining nodes `k` and `k + 1`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ShaftElement {
    /// Element length L (m).
    pub length: f64,
    /// Outer diameter (m).
    pub outer_diameter: f64,
    /// Inner diameter (m); 0 for a solid section.
    pub inner_diameter: f64,
    /// Non-structural mass per length (kg/m): motor laminations, windings, sleeves. Adds mass and
    /// rotary inertia, no stiffness (see [`crate::fe::shaft_element`] for its distribution).
    pub added_mass_per_length: f64,
    pub material: Material,
}

impl ShaftElement {
    /// Cross-section area A = π (D² − d²) / 4 (m²).
    pub fn area(&self) -> f64 {
        std::f64::consts::PI * (self.outer_diameter.powi(2) - self.inner_diameter.powi(2)) / 4.0
    }

    /// Second moment of area about a diameter I = π (D⁴ − d⁴) / 64 (m⁴).
    pub fn second_moment(&self) -> f64 {
        std::f64::consts::PI * (self.outer_diameter.powi(4) - self.inner_diameter.powi(4)) / 64.0
    }

    /// Structural mass ρ A L (kg), without the added mass.
    pub fn shaft_mass(&self) -> f64 {
        self.material.density * self.area() * self.length
    }

    /// Total element mass (kg): shaft plus added mass.
    pub fn total_mass(&self) -> f64 {
        self.shaft_mass() + self.added_mass_per_length * self.length
    }
}
