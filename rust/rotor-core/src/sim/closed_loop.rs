//! Closed-loop stepping: a discrete controller reads the sensors at the start of each control
//! period and commands the currents held (ZOH) over it.

use super::simulation::Simulation;
use crate::error::RotorError;
use crate::control::LinearController;
use nalgebra::DVector;

impl Simulation {
    /// One control period under `controller`: y = sensors, u = sat(controller(y)), step.
    pub fn step_controlled(&mut self, controller: &mut LinearController) -> Result<(), RotorError> {
        let y = DVector::from_vec(self.sensors());
        let u = controller.output(&y);
        self.set_currents(u.as_slice())?;
        let applied = DVector::from_column_slice(self.currents());
        controller.update(&y, &applied);
        self.step()
    }
}
