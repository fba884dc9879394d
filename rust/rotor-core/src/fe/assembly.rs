//! Global assembly of the rotor's linear matrices.

use super::dofs::{index, Dof, DOF_PER_NODE};
use super::{disc_element, shaft_element};
use crate::model::Rotor;
use nalgebra::DMatrix;
use serde::Serialize;

/// Global matrices of M q̈ + (C + Ω G) q̇ + K q = f, DoF order of [`super::dofs`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GlobalMatrices {
    /// Mass: shaft (with added mass) + discs (kg, kg m²).
    pub mass: DMatrix<f64>,
    /// Shaft stiffness only (N/m, N m/rad).
    pub shaft_stiffness: DMatrix<f64>,
    /// Shaft stiffness + linear supports.
    pub stiffness: DMatrix<f64>,
    /// Gyroscopic matrix, shaft + discs (multiply by Ω in rad/s).
    pub gyroscopic: DMatrix<f64>,
    /// Damping: α M + β K_shaft + supports' damping (N s/m).
    pub damping: DMatrix<f64>,
}

/// Assembles shaft elements (element k on nodes k, k+1), discs, supports and Rayleigh damping.
pub fn assemble(rotor: &Rotor) -> GlobalMatrices {
    let n = rotor.n_dof();
    let mut m = DMatrix::<f64>::zeros(n, n);
    let mut k_shaft = DMatrix::<f64>::zeros(n, n);
    let mut g = DMatrix::<f64>::zeros(n, n);

    for (k, e) in rotor.elements.iter().enumerate() {
        let o = DOF_PER_NODE * k;
        let (me, ke, ge) = (shaft_element::mass(e), shaft_element::stiffness(e), shaft_element::gyroscopic(e));
        for i in 0..8 {
            for j in 0..8 {
                m[(o + i, o + j)] += me[(i, j)];
                k_shaft[(o + i, o + j)] += ke[(i, j)];
                g[(o + i, o + j)] += ge[(i, j)];
            }
        }
    }
    for d in &rotor.discs {
        let o = DOF_PER_NODE * d.node;
        let (md, gd) = (disc_element::mass(d), disc_element::gyroscopic(d));
        for i in 0..4 {
            for j in 0..4 {
                m[(o + i, o + j)] += md[(i, j)];
                g[(o + i, o + j)] += gd[(i, j)];
            }
        }
    }

    let mut k = k_shaft.clone();
    let mut c = &m * rotor.damping.alpha + &k_shaft * rotor.damping.beta;
    for s in &rotor.supports {
        let (ix, iy) = (index(s.node, Dof::X), index(s.node, Dof::Y));
        k[(ix, ix)] += s.kxx;
        k[(iy, iy)] += s.kyy;
        c[(ix, ix)] += s.cxx;
        c[(iy, iy)] += s.cyy;
    }
    GlobalMatrices { mass: m, shaft_stiffness: k_shaft, stiffness: k, gyroscopic: g, damping: c }
}
