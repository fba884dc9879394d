//! The linear part of the equation of motion in generalised coordinates, shared by the
//! full-order and the reduced model:
//!
//! M q̈ + D q̇ + K q = f_const + Pᵀ f_local,   D = C + Ω G,
//!
//! where f_local are the forces at the *local DoFs* (x and y at the TDB, AMB actuator, sensor
//! and unbalance nodes) and P (n_local × n) maps generalised coordinates to those physical DoFs
//! (u_local = P q). Full model: q is the physical DoF vector and P a selection; reduced model:
//! q are Craig–Bampton coordinates ([`super::reduction`]) and P the rows of the transformation T.

use crate::fe::dofs::{index, Dof};
use crate::fe::GlobalMatrices;
use crate::forces::loads::gravity;
use crate::model::Rotor;
use nalgebra::{DMatrix, DVector};

/// Physical DoFs where forces act or displacements are read, in a fixed order:
/// `[TDB₀ x, TDB₀ y, TDB₁ x, …, AMB₀ x, AMB₀ y, …, sensor₀ x, sensor₀ y, …, unbalance x, y]`.
#[derive(Debug, Clone, PartialEq)]
pub struct LocalDofs {
    /// Global physical DoF indices.
    pub dofs: Vec<usize>,
    /// Offset of the TDB block (2 per TDB).
    pub tdb: usize,
    /// Offset of the AMB actuator block (2 per AMB).
    pub amb: usize,
    /// Offset of the sensor block (2 per AMB).
    pub sensor: usize,
    /// Offset of the unbalance node block (2 DoFs), if any.
    pub unbalance: Option<usize>,
}

impl LocalDofs {
    pub fn new(rotor: &Rotor) -> Self {
        let mut dofs = Vec::new();
        let push_node = |node: usize, dofs: &mut Vec<usize>| {
            dofs.push(index(node, Dof::X));
            dofs.push(index(node, Dof::Y));
        };
        let tdb = 0;
        for t in &rotor.tdbs {
            push_node(t.node, &mut dofs);
        }
        let amb = dofs.len();
        for a in &rotor.ambs {
            push_node(a.node, &mut dofs);
        }
        let sensor = dofs.len();
        for a in &rotor.ambs {
            push_node(a.sensor_node, &mut dofs);
        }
        let unbalance = rotor.unbalance.map(|u| {
            let offset = dofs.len();
            push_node(u.node, &mut dofs);
            offset
        });
        Self { dofs, tdb, amb, sensor, unbalance }
    }

    pub fn len(&self) -> usize {
        self.dofs.len()
    }

    pub fn is_empty(&self) -> bool {
        self.dofs.is_empty()
    }

    /// Physical DoFs without repetitions (a node may carry several roles), in first-seen order.
    pub fn unique(&self) -> Vec<usize> {
        let mut seen = Vec::new();
        for &d in &self.dofs {
            if !seen.contains(&d) {
                seen.push(d);
            }
        }
        seen
    }
}

/// Linear second-order system in generalised coordinates.
#[derive(Debug, Clone)]
pub struct Structure {
    pub mass: DMatrix<f64>,
    /// Shaft + supports, without AMB negative stiffness (added per fault mode by the stepper).
    pub stiffness: DMatrix<f64>,
    /// Speed-independent damping C (supports, Rayleigh).
    pub base_damping: DMatrix<f64>,
    /// Gyroscopic matrix G (skew-symmetric), so that D = C + Ω G.
    pub gyroscopic: DMatrix<f64>,
    /// Gravity in generalised coordinates.
    pub gravity: DVector<f64>,
    /// u_local = P q.
    pub local: DMatrix<f64>,
    /// Full physical DoFs = `to_physical` q (identity for the full model, T for the reduced).
    pub to_physical: Option<DMatrix<f64>>,
}

impl Structure {
    /// The full-order model: q = all physical DoFs.
    pub fn full(mats: &GlobalMatrices, local: &LocalDofs, g: f64) -> Self {
        let n = mats.mass.nrows();
        let mut p = DMatrix::zeros(local.len(), n);
        for (row, &d) in local.dofs.iter().enumerate() {
            p[(row, d)] = 1.0;
        }
        Self {
            mass: mats.mass.clone(),
            stiffness: mats.stiffness.clone(),
            base_damping: mats.damping.clone(),
            gyroscopic: mats.gyroscopic.clone(),
            gravity: gravity(&mats.mass, g),
            local: p,
            to_physical: None,
        }
    }

    /// Projects the full matrices onto q_full = T q.
    pub fn projected(mats: &GlobalMatrices, local: &LocalDofs, g: f64, t: DMatrix<f64>) -> Self {
        let tt = t.transpose();
        let project = |a: &DMatrix<f64>| {
            let p = &tt * a * &t;
            (&p + p.transpose()) * 0.5
        };
        let base_damping = &tt * &mats.damping * &t;
        let gyroscopic = &tt * &mats.gyroscopic * &t;
        let mut p = DMatrix::zeros(local.len(), t.ncols());
        for (row, &d) in local.dofs.iter().enumerate() {
            p.row_mut(row).copy_from(&t.row(d));
        }
        Self {
            mass: project(&mats.mass),
            stiffness: project(&mats.stiffness),
            base_damping,
            gyroscopic,
            gravity: &tt * gravity(&mats.mass, g),
            local: p,
            to_physical: Some(t),
        }
    }

    /// D = C + Ω G at the spin speed Ω (rad/s).
    pub fn damping(&self, spin: f64) -> DMatrix<f64> {
        &self.base_damping + &self.gyroscopic * spin
    }

    pub fn n(&self) -> usize {
        self.mass.nrows()
    }

    /// Full physical DoF vector of generalised coordinates.
    pub fn physical(&self, q: &DVector<f64>) -> DVector<f64> {
        match &self.to_physical {
            None => q.clone(),
            Some(t) => t * q,
        }
    }
}
