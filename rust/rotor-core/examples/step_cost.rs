//! Scratch: cost per control period of the reduced model, levitated vs bouncing.
use rotor_core::sim::{ModelKind, SimOptions, Simulation};
use rotor_core::forces::amb::FaultMode;
fn main() {
    let rotor = rotor_core::presets::load("paper").unwrap();
    for modes in [16usize, 32] {
        let o = SimOptions { spin: 2.0 * std::f64::consts::PI * 50.0, model: ModelKind::Reduced { modes, substeps: 10 }, ..SimOptions::default() };
        let mut sim = Simulation::new(&rotor, o).unwrap();
        sim.levitate_static().unwrap();
        let t = std::time::Instant::now();
        for _ in 0..1000 { sim.step().unwrap(); }
        let lev = t.elapsed().as_secs_f64() / 1000.0;
        sim.set_fault(FaultMode::PowerLoss);
        for _ in 0..100 { sim.step().unwrap(); }
        let t = std::time::Instant::now();
        for _ in 0..2000 { sim.step().unwrap(); }
        let drop = t.elapsed().as_secs_f64() / 2000.0;
        println!("modes {modes}: levitated {:.1} us/period, in contact {:.1} us/period", lev * 1e6, drop * 1e6);
    }
}
