//! The modal contact integrator (`Integrator::Modal`, src/sim/modal_step.rs) against the
//! full-order reference and against HHT-α on the drop cases of tests/dynamics.rs.

use rotor_core::model::Unbalance;
use rotor_core::presets;
use rotor_core::scenario::drop::run_drop;
use rotor_core::sim::options::Integrator;
use rotor_core::sim::{ModelKind, SimOptions};
use std::f64::consts::PI;

#[test]
fn explore_50_hz() {
    let rotor = presets::load("paper").unwrap();
    let base = SimOptions { spin: 2.0 * PI * 50.0, unbalance: None, ..SimOptions::default() };
    let duration = 0.06;
    let tight = run_drop(&rotor, SimOptions { model: ModelKind::Full { tolerance: 1e-11 }, ..base.clone() }, duration).unwrap();
    let hht = run_drop(&rotor, SimOptions { model: ModelKind::REDUCED, ..base.clone() }, duration).unwrap();
    let modal = run_drop(&rotor, SimOptions { model: ModelKind::REDUCED, integrator: Integrator::Modal, ..base.clone() }, duration).unwrap();
    eprintln!("wall: full {:.3} hht {:.3} modal {:.3}; diverged {:?}", tight.wall_time_s, hht.wall_time_s, modal.wall_time_s, modal.diverged);
    for ((t, h), m) in tight.tdb.iter().zip(&hht.tdb).zip(&modal.tdb) {
        eprintln!("{}: full {:.1} N {} | hht {:.1} ({:e}) {} | modal {:.1} ({:e}) {}", t.name, t.peak_force_n, t.impacts_over_10kn,
            h.peak_force_n, h.peak_force_n / t.peak_force_n - 1.0, h.impacts_over_10kn, m.peak_force_n, m.peak_force_n / t.peak_force_n - 1.0, m.impacts_over_10kn);
    }
    for phase_deg in [0.0f64, 90.0, 180.0, 270.0] {
        let unbalance = Unbalance { node: 75, magnitude: 5e-4, phase: phase_deg.to_radians() };
        let base = SimOptions { spin: 2.0 * PI * 150.0, unbalance: Some(unbalance), ..SimOptions::default() };
        let duration = 0.02;
        let tight = run_drop(&rotor, SimOptions { model: ModelKind::Full { tolerance: 1e-11 }, ..base.clone() }, duration).unwrap();
        let hht = run_drop(&rotor, SimOptions { model: ModelKind::REDUCED, ..base.clone() }, duration).unwrap();
        let modal = run_drop(&rotor, SimOptions { model: ModelKind::REDUCED, integrator: Integrator::Modal, ..base }, duration).unwrap();
        for ((t, h), m) in tight.tdb.iter().zip(&hht.tdb).zip(&modal.tdb) {
            eprintln!("150 Hz {phase_deg}: {}: full {:.1} N {} | hht {:e} {} | modal {:e} {}", t.name, t.peak_force_n, t.impacts_over_10kn,
                h.peak_force_n / t.peak_force_n - 1.0, h.impacts_over_10kn, m.peak_force_n / t.peak_force_n - 1.0, m.impacts_over_10kn);
        }
    }
}
