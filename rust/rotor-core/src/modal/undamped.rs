use super::{stiffness_mass_scale, to_faer, RIGID_BODY_RELATIVE};
use crate::error::RotorError;
use crate::fe::GlobalMatrices;
use nalgebra::DMatrix;
use std::f64::consts::PI;

/// Undamped, non-rotating modes: K φ = ω² M φ.
#[derive(Debug, Clone)]
pub struct UndampedModes {
    /// Natural frequencies (Hz), ascending, rigid-body modes excluded. Both members of a
    /// degenerate x/y pair are listed.
    pub frequencies_hz: Vec<f64>,
    /// Rigid-body "frequencies" (Hz, signed √ω²: round-off around zero).
    pub rigid_body_hz: Vec<f64>,
    /// Mass-normalised mode shapes (n_dof × frequencies), φᵀ M φ = 1.
    pub shapes: DMatrix<f64>,
}

/// Shift of the shift-invert reduction, relative to the stiffness/mass scale (see [`undamped`]).
const SHIFT_RELATIVE: f64 = 1e-6;

/// Solves K φ = ω² M φ for the lowest `modes` elastic modes.
///
/// Shift-invert reduction: with K_σ = K + σ M = L Lᵀ (positive definite for σ > 0, also for a
/// free-free rotor) the symmetric problem (L⁻¹ M L⁻ᵀ) y = μ y has μ = 1 / (ω² + σ) and
/// φ = L⁻ᵀ y. Reducing with the Cholesky factor of M instead would amplify round-off by the
/// condition number of M — large for rotors with thick short elements next to thin ones —
/// and smear the rigid-body modes over several hertz; here the low modes are the largest μ
/// and are computed to full relative accuracy.
///
/// `include_supports = false` uses the shaft stiffness only (free-free).
pub fn undamped(mats: &GlobalMatrices, include_supports: bool, modes: usize) -> Result<UndampedModes, RotorError> {
    let k = if include_supports { &mats.stiffness } else { &mats.shaft_stiffness };
    let m = &mats.mass;
    let scale = stiffness_mass_scale(k, m);
    let shift = SHIFT_RELATIVE * scale;
    let chol = (k + m * shift).cholesky().ok_or_else(|| RotorError::Numerical {
        what: "undamped modal analysis",
        detail: "K + σM is not positive definite (negative stiffness, or a DoF without mass?)".into(),
    })?;
    let l = chol.l();
    let x = l.solve_lower_triangular(m).expect("L is non-singular"); // L⁻¹ M
    let mut a = l.solve_lower_triangular(&x.transpose()).expect("L is non-singular"); // L⁻¹ M L⁻ᵀ
    a = (&a + a.transpose()) * 0.5;
    let eig = to_faer(&a)
        .self_adjoint_eigen(faer::Side::Lower)
        .map_err(|e| RotorError::Numerical { what: "undamped modal analysis", detail: format!("{e:?}") })?;
    let mu = eig.S().column_vector();
    let vectors = eig.U();

    // Largest μ first = lowest ω² first.
    let mut order: Vec<usize> = (0..mu.nrows()).filter(|&i| mu[i] > 0.0).collect();
    order.sort_by(|&a, &b| mu[b].total_cmp(&mu[a]));
    let threshold = RIGID_BODY_RELATIVE * scale;
    let to_hz = |w2: f64| w2.signum() * w2.abs().sqrt() / (2.0 * PI);
    let mut rigid_body_hz = Vec::new();
    let mut elastic = Vec::new();
    for i in order {
        let w2 = 1.0 / mu[i] - shift;
        if w2.abs() < threshold {
            rigid_body_hz.push(to_hz(w2));
        } else if elastic.len() < modes {
            elastic.push((i, w2));
        }
    }
    let n = a.nrows();
    let y = DMatrix::from_fn(n, elastic.len(), |r, c| vectors[(r, elastic[c].0)]);
    let mut shapes = l.transpose().solve_upper_triangular(&y).expect("L is non-singular");
    // φ = L⁻ᵀ y has φᵀ K_σ φ = 1; rescale to φᵀ M φ = 1 (φᵀ M φ = μ).
    for (c, &(i, _)) in elastic.iter().enumerate() {
        shapes.column_mut(c).scale_mut(1.0 / mu[i].sqrt());
    }
    Ok(UndampedModes {
        frequencies_hz: elastic.iter().map(|&(_, w2)| to_hz(w2)).collect(),
        rigid_body_hz,
        shapes,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::presets;

    #[test]
    fn shapes_are_mass_normalised_eigenvectors() {
        let mats = crate::fe::assemble(&presets::load("ross-example").unwrap());
        let u = undamped(&mats, true, 6).unwrap();
        for (c, f) in u.frequencies_hz.iter().enumerate() {
            let phi = u.shapes.column(c);
            let w2 = (2.0 * PI * f).powi(2);
            let residual = (&mats.stiffness * phi - &mats.mass * phi * w2).norm() / (&mats.stiffness * phi).norm();
            assert!(residual < 1e-8, "mode {c}: residual {residual:e}");
            assert!(((phi.transpose() * &mats.mass * phi)[(0, 0)] - 1.0).abs() < 1e-9);
        }
    }
}
