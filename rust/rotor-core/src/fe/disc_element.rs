//! Rigid disc at a node: mass and gyroscopic matrices (4 × 4, node DoFs `[x, y, θx, θy]`).
//! Friswell et al. (2010) §5.3; same as ROSS's `DiskElement`.

use crate::model::Disc;
use nalgebra::Matrix4;

/// M = diag(m, m, I_d, I_d).
pub fn mass(d: &Disc) -> Matrix4<f64> {
    Matrix4::from_diagonal(&nalgebra::Vector4::new(d.mass, d.mass, d.diametral_inertia, d.diametral_inertia))
}

/// G with G[θx, θy] = +I_p, G[θy, θx] = −I_p (multiply by Ω in rad/s).
pub fn gyroscopic(d: &Disc) -> Matrix4<f64> {
    let mut g = Matrix4::zeros();
    g[(2, 3)] = d.polar_inertia;
    g[(3, 2)] = -d.polar_inertia;
    g
}
