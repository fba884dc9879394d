//! Wall time of the paper drop (150 Hz, 500 g mm, 0.5 s, reduced model) with each integrator:
//! `cargo run --release --example drop_timing [hht|modal] [repeats]`.
use rotor_core::model::Unbalance;
use rotor_core::presets;
use rotor_core::scenario::drop::run_drop;
use rotor_core::sim::options::Integrator;
use rotor_core::sim::SimOptions;
use std::f64::consts::PI;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let integrator = match args.get(1).map(String::as_str) {
        Some("hht") => Integrator::Hht,
        _ => Integrator::Modal,
    };
    let repeats: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(1);
    let rotor = presets::load("paper").unwrap();
    let unbalance = Unbalance { node: 75, magnitude: 5e-4, phase: 0.0 };
    let options = SimOptions { spin: 2.0 * PI * 150.0, unbalance: Some(unbalance), integrator, ..SimOptions::default() };
    for _ in 0..repeats {
        let r = run_drop(&rotor, options.clone(), 0.5).unwrap();
        let peaks: Vec<String> = r.tdb.iter().map(|t| format!("{:.0} N/{}", t.peak_force_n, t.impacts_over_10kn)).collect();
        println!("{integrator:?}: wall {:.3} s = {:.2}x real time, steps {}, {}", r.wall_time_s, 0.5 / r.wall_time_s, r.steps, peaks.join(", "));
    }
}
