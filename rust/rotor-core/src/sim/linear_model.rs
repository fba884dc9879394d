//! The linearised plant about the centred rotor with AMBs on (fault mode none), in the
//! simulation's generalised coordinates — the design model of model-based controllers:
//!
//!   M q̈ + D q̇ + (K − Σ k_s Paᵀ Pa) q = B i,   y = C q,
//!
//! with B = Paᵀ diag(k_i) (currents → forces at the actuator DoFs) and C = Ps (sensor DoFs).

use super::simulation::Simulation;
use crate::forces::amb::FaultMode;
use nalgebra::DMatrix;

#[derive(Debug, Clone)]
pub struct LinearModel {
    pub mass: DMatrix<f64>,
    /// Includes the AMB negative stiffness.
    pub stiffness: DMatrix<f64>,
    /// C + Ω G.
    pub damping: DMatrix<f64>,
    /// n × 2 n_amb: current (A) → generalised force.
    pub input: DMatrix<f64>,
    /// 2 n_amb × n: generalised coordinates → sensor signals (m).
    pub output: DMatrix<f64>,
}

impl Simulation {
    pub fn linear_model(&self) -> LinearModel {
        let s = self.structure();
        let local = self.local_dofs();
        let m = 2 * self.rotor().ambs.len();
        let mut input = DMatrix::zeros(s.n(), m);
        let mut output = DMatrix::zeros(m, s.n());
        for (j, a) in self.rotor().ambs.iter().enumerate() {
            for axis in 0..2 {
                let k = 2 * j + axis;
                input.column_mut(k).copy_from(&(s.local.row(local.amb + k).transpose() * a.current_stiffness));
                output.row_mut(k).copy_from(&s.local.row(local.sensor + k));
            }
        }
        LinearModel {
            mass: s.mass.clone(),
            stiffness: self.stiffness_with(FaultMode::None),
            damping: self.damping().clone(),
            input,
            output,
        }
    }
}
