//! External loads: gravity and mass unbalance, as global force vectors (DoF order of
//! [`crate::fe::dofs`]).

use crate::fe::dofs::{index, Dof, DOF_PER_NODE};
use crate::model::Unbalance;
use nalgebra::{DMatrix, DVector};

/// Standard gravity (m/s²), acting along −y.
pub const STANDARD_GRAVITY: f64 = 9.80665;

/// Consistent gravity load f_g = −g M u_y, u_y the rigid unit translation in y (1 on every y
/// DoF). For a consistent mass matrix this is exactly the work-equivalent nodal load of the
/// distributed weight (shaft, added mass and discs), including the nodal moments of each element.
pub fn gravity(mass: &DMatrix<f64>, g: f64) -> DVector<f64> {
    let n = mass.nrows();
    let uy = DVector::from_fn(n, |i, _| if i % DOF_PER_NODE == Dof::Y as usize { 1.0 } else { 0.0 });
    -(mass * uy) * g
}

/// Unbalance force at time t (s) and spin Ω (rad/s): m e Ω² (cos(Ωt + θ), sin(Ωt + θ)) at the node
/// (paper Eq. 3; rotation from +x towards +y, the spin direction). Adds into `f`.
pub fn add_unbalance(f: &mut DVector<f64>, u: &Unbalance, spin: f64, t: f64) {
    let amplitude = u.magnitude * spin * spin;
    let angle = spin * t + u.phase;
    f[index(u.node, Dof::X)] += amplitude * angle.cos();
    f[index(u.node, Dof::Y)] += amplitude * angle.sin();
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gravity_sums_to_weight() {
        let rotor = crate::presets::load("paper").unwrap();
        let m = crate::fe::assemble(&rotor).mass;
        let f = gravity(&m, STANDARD_GRAVITY);
        let fy: f64 = (0..f.len()).filter(|i| i % 4 == 1).map(|i| f[i]).sum();
        let fx: f64 = (0..f.len()).filter(|i| i % 4 == 0).map(|i| f[i]).sum();
        let weight = rotor.total_mass() * STANDARD_GRAVITY;
        assert!((fy + weight).abs() < 1e-9 * weight, "{fy} vs {weight}");
        assert_eq!(fx, 0.0);
    }
}
