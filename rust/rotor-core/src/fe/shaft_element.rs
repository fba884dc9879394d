//! Timoshenko shaft element: mass, stiffness and gyroscopic matrices (8 × 8).
//!
//! Formulation: Nelson (1980), "A finite rotating shaft element using Timoshenko beam theory";
//! matrices as in Friswell, Penny, Garvey & Lees, *Dynamics of Rotating Machines* (2010), §5.4,
//! with shear parameter φ = 12 E I / (κ G A L²) ([`super::section::shear_parameter`]). Identical
//! to ROSS's `ShaftElement` for cylindrical elements (tested against ROSS 2.3.0 matrices).
//!
//! Each matrix is written once for a planar beam with DoFs `[w0, ψ0, w1, ψ1]` (ψ = dw/dz) and
//! placed in the x–z and y–z planes by the sign map of [`super::dofs`] (ψ = +θy, ψ = −θx).
//!
//! Added mass per length m′ (laminations, windings) is distributed like the shaft's own mass:
//! translational and rotary inertia (and so the gyroscopic matrix) are scaled by
//! 1 + m′ / (ρ A). This assumes the added mass has the section's radius of gyration; it adds no
//! stiffness.

use super::dofs::{PLANE_XZ, PLANE_YZ};
use super::section::shear_parameter;
use crate::model::ShaftElement;
use nalgebra::{SMatrix, Matrix4};

pub type Matrix8 = SMatrix<f64, 8, 8>;

/// Factor 1 + m′/(ρA) by which the added mass scales the element's inertia.
fn inertia_scale(e: &ShaftElement) -> f64 {
    1.0 + e.added_mass_per_length / (e.material.density * e.area())
}

/// Planar translational (consistent) mass per ρAL: Friswell eq. (5.106).
fn planar_translational_mass(l: f64, phi: f64) -> Matrix4<f64> {
    let a = 312.0 + 588.0 * phi + 280.0 * phi * phi;
    let b = (44.0 + 77.0 * phi + 35.0 * phi * phi) * l;
    let c = 108.0 + 252.0 * phi + 140.0 * phi * phi;
    let d = -(26.0 + 63.0 * phi + 35.0 * phi * phi) * l;
    let e = (8.0 + 14.0 * phi + 7.0 * phi * phi) * l * l;
    let f = -(6.0 + 14.0 * phi + 7.0 * phi * phi) * l * l;
    #[rustfmt::skip]
    let m = Matrix4::new(
        a,  b,  c,  d,
        b,  e, -d,  f,
        c, -d,  a, -b,
        d,  f, -b,  e,
    );
    m / (840.0 * (1.0 + phi).powi(2))
}

/// Planar rotation-field matrix R = ∫ Nψᵀ Nψ dz (units of length): rotary inertia is ρ I R and
/// the gyroscopic matrix is built from 2 ρ I R. Friswell eq. (5.107).
fn planar_rotation_integral(l: f64, phi: f64) -> Matrix4<f64> {
    let a = 36.0;
    let b = (3.0 - 15.0 * phi) * l;
    let e = (4.0 + 5.0 * phi + 10.0 * phi * phi) * l * l;
    let f = (-1.0 - 5.0 * phi + 5.0 * phi * phi) * l * l;
    #[rustfmt::skip]
    let m = Matrix4::new(
         a,  b, -a,  b,
         b,  e, -b,  f,
        -a, -b,  a, -b,
         b,  f, -b,  e,
    );
    m / (30.0 * l * (1.0 + phi).powi(2))
}

/// Planar bending stiffness with shear: Friswell eq. (5.105).
fn planar_stiffness(l: f64, phi: f64, ei: f64) -> Matrix4<f64> {
    let a = 12.0;
    let b = 6.0 * l;
    let e = (4.0 + phi) * l * l;
    let f = (2.0 - phi) * l * l;
    #[rustfmt::skip]
    let k = Matrix4::new(
         a,  b, -a,  b,
         b,  e, -b,  f,
        -a, -b,  a, -b,
         b,  f, -b,  e,
    );
    k * (ei / (l.powi(3) * (1.0 + phi)))
}

/// Adds `scale · Tpᵀ P Tq` to `out`, where Tp, Tq map element DoFs to planar DoFs.
fn add_planar(out: &mut Matrix8, p: &Matrix4<f64>, rows: &[(usize, f64); 4], cols: &[(usize, f64); 4], scale: f64) {
    for (i, &(ri, si)) in rows.iter().enumerate() {
        for (j, &(cj, sj)) in cols.iter().enumerate() {
            out[(ri, cj)] += scale * si * sj * p[(i, j)];
        }
    }
}

/// Consistent mass matrix (translational + rotary inertia), kg and kg·m units per DoF.
pub fn mass(e: &ShaftElement) -> Matrix8 {
    let phi = shear_parameter(e);
    let s = inertia_scale(e);
    let rho = e.material.density;
    let mt = planar_translational_mass(e.length, phi) * (rho * e.area() * e.length * s);
    let mr = planar_rotation_integral(e.length, phi) * (rho * e.second_moment() * s);
    let planar = mt + mr;
    let mut m = Matrix8::zeros();
    add_planar(&mut m, &planar, &PLANE_XZ, &PLANE_XZ, 1.0);
    add_planar(&mut m, &planar, &PLANE_YZ, &PLANE_YZ, 1.0);
    m
}

/// Stiffness matrix (bending with shear deformation).
pub fn stiffness(e: &ShaftElement) -> Matrix8 {
    let phi = shear_parameter(e);
    let planar = planar_stiffness(e.length, phi, e.material.youngs_modulus * e.second_moment());
    let mut k = Matrix8::zeros();
    add_planar(&mut k, &planar, &PLANE_XZ, &PLANE_XZ, 1.0);
    add_planar(&mut k, &planar, &PLANE_YZ, &PLANE_YZ, 1.0);
    k
}

/// Gyroscopic matrix G (multiply by the spin Ω in rad/s). Skew-symmetric.
///
/// From the polar kinetic energy per length, ½ I_p′ (Ω² − 2Ω θ̇x θy) with I_p′ = 2 ρ I:
/// G = I_p′ ∫ (Nθxᵀ Nθy − Nθyᵀ Nθx) dz, with θy = ψ_xz and θx = −ψ_yz. This gives
/// G[θx, θy] > 0, the same sign as a disc's G[θx, θy] = +I_p.
pub fn gyroscopic(e: &ShaftElement) -> Matrix8 {
    let phi = shear_parameter(e);
    let polar_per_length = 2.0 * e.material.density * e.second_moment() * inertia_scale(e);
    let r = planar_rotation_integral(e.length, phi);
    let mut g = Matrix8::zeros();
    // θx = −ψ_yz, so Nθx = −Nψ T_yz and Nθy = Nψ T_xz:
    // G = I_p′ (T_xzᵀ R T_yz − T_yzᵀ R T_xz).
    add_planar(&mut g, &r, &PLANE_XZ, &PLANE_YZ, polar_per_length);
    add_planar(&mut g, &r, &PLANE_YZ, &PLANE_XZ, -polar_per_length);
    g
}
