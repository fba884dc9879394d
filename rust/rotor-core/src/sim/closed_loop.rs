//! Closed-loop stepping: a discrete controller reads the sensors at the start of each control
//! period and commands the currents held (ZOH) over it.

use super::simulation::Simulation;
use crate::error::RotorError;
use crate::control::LinearController;

impl Simulation {
    /// One control period under `controller`: y = sensors, u = sat(controller(y)), step.
    pub fn step_controlled(&mut self, controller: &mut LinearController) -> Result<(), RotorError> {
        let y = self.sensors();
        let u = controller.output(&y);
        self.set_currents(u.as_slice())?;
        controller.update_from(&y, self.currents());
        self.step()
    }
}
