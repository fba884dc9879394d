//! Scratch: print the modes of a preset (not part of the API).
fn main() {
    let name = std::env::args().nth(1).unwrap_or("paper".into());
    let speed_hz: f64 = std::env::args().nth(2).map(|s| s.parse().unwrap()).unwrap_or(0.0);
    let r = rotor_core::presets::load(&name).unwrap();
    let m = rotor_core::fe::assemble(&r);
    let t = std::time::Instant::now();
    let res = rotor_core::modal::damped(&m, speed_hz * 2.0 * std::f64::consts::PI, 1000).unwrap();
    println!("{} dof, mass {:.2} kg, damped eig {:?}", r.n_dof(), r.total_mass(), t.elapsed());
    for md in res.modes.iter().take(12) { println!("{:10.3} {:10.3} {:.4} {:?}", md.frequency_hz, md.damped_frequency_hz, md.damping_ratio, md.whirl); }
    let mid: Vec<_> = res.modes.iter().filter(|m| m.damping_ratio >= 0.5).map(|m| m.damped_frequency_hz).collect();
    println!("modes with 0.5<=zeta<0.707: {} lowest damped {:?}", mid.len(), mid.iter().cloned().fold(f64::INFINITY, f64::min));
    println!("overdamped {} rigid {}", res.overdamped.len(), res.rigid_body.len());
    let u = rotor_core::modal::undamped(&m, false, 12).unwrap();
    println!("undamped free-free {:?} rigid {:?}", u.frequencies_hz, u.rigid_body_hz);
}
