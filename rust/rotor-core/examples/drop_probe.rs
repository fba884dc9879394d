//! Scratch: run the paper drop with the reduced and full models.
use rotor_core::sim::{ModelKind, SimOptions};
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let speed_hz: f64 = args.get(1).map(|s| s.parse().unwrap()).unwrap_or(50.0);
    let dur: f64 = args.get(2).map(|s| s.parse().unwrap()).unwrap_or(0.1);
    let which = args.get(3).cloned().unwrap_or("reduced".into());
    let unb_gmm: f64 = args.get(4).map(|s| s.parse().unwrap()).unwrap_or(0.0);
    let rotor = rotor_core::presets::load("paper").unwrap();
    let mut o = SimOptions::for_rotor(&rotor);
    o.spin = speed_hz * 2.0 * std::f64::consts::PI;
    o.unbalance = if unb_gmm > 0.0 { rotor.unbalance.map(|u| rotor_core::model::Unbalance { magnitude: unb_gmm * 1e-6, ..u }) } else { None };
    o.model = match which.as_str() { "full" => ModelKind::FULL, _ => ModelKind::REDUCED };
    if let Some(m) = args.get(5) { if let ModelKind::Reduced{..} = o.model { o.model = ModelKind::Reduced { modes: m.parse().unwrap(), substeps: args.get(6).map(|s| s.parse().unwrap()).unwrap_or(10) }; } }
    let r = rotor_core::scenario::drop::run_drop(&rotor, o, dur).unwrap();
    println!("{}", serde_json::to_string(&r).unwrap());
}
