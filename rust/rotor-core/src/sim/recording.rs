//! Time series of a simulation, sampled once per control period.

use super::simulation::Simulation;
use crate::error::RotorError;
use crate::control::LinearController;
use serde::Serialize;

/// Samples at t₀ and after every control period. Per-TDB and per-sensor series are stored
/// row by row: `tdb_fx[k][i]` is TDB i at sample k.
#[derive(Debug, Clone, Default, Serialize)]
pub struct Recording {
    pub time_s: Vec<f64>,
    /// Sensor signals `[S₀ x, S₀ y, …]` (m), with noise if configured.
    pub sensors_m: Vec<Vec<f64>>,
    /// Currents held (A).
    pub currents_a: Vec<Vec<f64>>,
    /// TDB node displacement x, y (m).
    pub tdb_x_m: Vec<Vec<f64>>,
    pub tdb_y_m: Vec<Vec<f64>>,
    /// Force of each TDB on the rotor (N).
    pub tdb_fx_n: Vec<Vec<f64>>,
    pub tdb_fy_n: Vec<Vec<f64>>,
    /// Penetration r_e = |r| − c (m).
    pub tdb_penetration_m: Vec<Vec<f64>>,
    /// Spin speed Ω (rad/s): constant unless the speed is a state.
    pub spin_rad_s: Vec<f64>,
    /// Race speed of each TDB (rad/s; 0 for sleeves).
    pub race_rad_s: Vec<Vec<f64>>,
    /// Coil currents (A): the amplifier outputs, or the held currents without amplifier model.
    pub coil_currents_a: Vec<Vec<f64>>,
}

impl Recording {
    /// Appends the current state of `sim`.
    pub fn sample(&mut self, sim: &mut Simulation) {
        self.time_s.push(sim.time());
        self.sensors_m.push(sim.sensors());
        self.currents_a.push(sim.currents().to_vec());
        let u = sim.tdb_displacements();
        self.tdb_x_m.push(u.iter().step_by(2).copied().collect());
        self.tdb_y_m.push(u.iter().skip(1).step_by(2).copied().collect());
        let f = sim.tdb_forces();
        self.tdb_fx_n.push(f.iter().map(|f| f.fx).collect());
        self.tdb_fy_n.push(f.iter().map(|f| f.fy).collect());
        self.tdb_penetration_m.push(f.iter().map(|f| f.penetration).collect());
        self.spin_rad_s.push(sim.spin());
        self.race_rad_s.push(sim.race_speeds().to_vec());
        self.coil_currents_a.push(sim.coil_currents().to_vec());
    }

    pub fn len(&self) -> usize {
        self.time_s.len()
    }

    pub fn is_empty(&self) -> bool {
        self.time_s.is_empty()
    }
}

impl Simulation {
    /// Runs `periods` control periods — under `controller` if given, else with the currents
    /// held — recording the initial state and every period. Stops early at a divergence and
    /// returns what was recorded with the error; checks for an interruption request
    /// ([`crate::interrupt`]) before every period.
    pub fn run_recorded(&mut self, periods: usize, mut controller: Option<&mut LinearController>) -> (Recording, Option<RotorError>) {
        let mut rec = Recording::default();
        rec.sample(self);
        for _ in 0..periods {
            if crate::interrupt::check("simulation").is_err() {
                return (rec, Some(RotorError::Interrupted { during: "the simulation" }));
            }
            let result = match controller.as_deref_mut() {
                Some(c) => self.step_controlled(c),
                None => self.step(),
            };
            if let Err(e) = result {
                return (rec, Some(e));
            }
            rec.sample(self);
        }
        (rec, None)
    }
}
