//! Cross-section properties of a hollow circular Timoshenko beam.

use crate::model::ShaftElement;

/// Cowper's (1966) shear coefficient for a hollow circular section, as ROSS uses by default:
///
/// κ = 6 (1 + ν) (1 + r²)² / [ (7 + 6ν) (1 + r²)² + (20 + 12ν) r² ],  r = d_inner / d_outer.
///
/// Solid section (r = 0): κ = 6 (1 + ν) / (7 + 6ν) ≈ 0.886 for steel.
pub fn cowper_shear_coefficient(outer_diameter: f64, inner_diameter: f64, poisson: f64) -> f64 {
    let r2 = (inner_diameter / outer_diameter).powi(2);
    let s = (1.0 + r2).powi(2);
    6.0 * s * (1.0 + poisson) / (s * (7.0 + 6.0 * poisson) + r2 * (20.0 + 12.0 * poisson))
}

/// Shear-deformation parameter of a Timoshenko element (Friswell et al. 2010, §5.4):
/// φ = 12 E I / (κ G A L²). φ → 0 recovers the Euler–Bernoulli element.
pub fn shear_parameter(e: &ShaftElement) -> f64 {
    let kappa = cowper_shear_coefficient(
        e.outer_diameter,
        e.inner_diameter,
        e.material.poisson_ratio(),
    );
    12.0 * e.material.youngs_modulus * e.second_moment()
        / (kappa * e.material.shear_modulus * e.area() * e.length.powi(2))
}
