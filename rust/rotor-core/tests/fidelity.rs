//! Issue 20: spin speed as a state, rolling-element TDBs with race spin-up, power-amplifier
//! limits — against independent references (rigid-body inertia from the FE gyroscopic matrix,
//! the analytic spin-up of a race under a constant load, the first-order coil response, the
//! energy balance of a drop) and reduced vs full model with each effect on.

use nalgebra::DVector;
use rotor_core::fe::assemble;
use rotor_core::fe::dofs::{index, Dof};
use rotor_core::forces::amb::FaultMode;
use rotor_core::forces::tdb::{normal_force, rolling_tdb_force};
use rotor_core::model::{AmplifierSettings, RayleighDamping, RollingElement, Rotor, SpinDrive, SpinDynamics, TdbKind};
use rotor_core::presets;
use rotor_core::sim::hht::HhtParams;
use rotor_core::sim::{ModelKind, SimOptions, Simulation};
use std::f64::consts::PI;

fn paper() -> Rotor {
    presets::load("paper").unwrap()
}

/// I_p of a rigid rotor from the assembled gyroscopic matrix: e_xᵀ G e_y for the rigid tilts
/// about x (θx = 1, y = −z) and about y (θy = 1, x = z) — the gyroscopic moment of a rigid body
/// is I_p Ω θ̇, whatever the element formulation.
fn polar_inertia_from_g(rotor: &Rotor) -> f64 {
    let mats = assemble(rotor);
    let n = mats.gyroscopic.nrows();
    let z = rotor.node_positions();
    let (mut ex, mut ey) = (DVector::zeros(n), DVector::zeros(n));
    for (node, &zn) in z.iter().enumerate() {
        ex[index(node, Dof::ThetaX)] = 1.0;
        ex[index(node, Dof::Y)] = -zn;
        ey[index(node, Dof::ThetaY)] = 1.0;
        ey[index(node, Dof::X)] = zn;
    }
    (ex.transpose() * &mats.gyroscopic * ey)[(0, 0)]
}

#[test]
fn polar_inertia_equals_the_rigid_tilt_coefficient_of_g() {
    for name in ["paper", "ross-example", "uniform-beam"] {
        let rotor = presets::load(name).unwrap();
        let (from_g, model) = (polar_inertia_from_g(&rotor), rotor.polar_inertia());
        eprintln!("{name}: I_p {model} kg m^2, from G {from_g} (rel. diff {:e})", model / from_g - 1.0);
        // Measured 2.2e-16 (rounding of the FE sums).
        assert!((model / from_g - 1.0).abs() < 2e-15, "{name}: {model} vs {from_g}");
    }
}

/// Options of a drop with spin dynamics (reduced model), everything else default.
fn spin_options(rotor: &Rotor, speed_hz: f64, spin: SpinDynamics) -> SimOptions {
    SimOptions { spin: 2.0 * PI * speed_hz, spin_dynamics: Some(spin), ..SimOptions::for_rotor(rotor) }
}

/// Friction torque Σ R F_t recomputed from the reported force components and the TDB positions:
/// F_t = t · F with t = (−n_y, n_x).
fn friction_torque(sim: &Simulation) -> f64 {
    let u = sim.local_displacements();
    let o = sim.local_dofs().tdb;
    sim.rotor()
        .tdbs
        .iter()
        .zip(sim.tdb_forces())
        .enumerate()
        .map(|(i, (t, f))| {
            let (x, y) = (u[o + 2 * i], u[o + 2 * i + 1]);
            let r = x.hypot(y);
            let (nx, ny) = (x / r, y / r);
            t.radius * (-f.fx * ny + f.fy * nx)
        })
        .sum()
}

/// One HHT step per control period (h = 10 µs): the speed change of every step is h Σ R F_t / I_p
/// with the torque of the end-of-step forces and I_p of the gyroscopic matrix.
#[test]
fn spin_down_rate_equals_the_friction_torque_over_the_polar_inertia() {
    let rotor = paper();
    let inertia = polar_inertia_from_g(&rotor);
    let h = 1e-5;
    let options = SimOptions {
        control_period: h,
        model: ModelKind::Reduced { modes: 32, substeps: 1 },
        ..spin_options(&rotor, 50.0, SpinDynamics::default())
    };
    let mut sim = Simulation::new(&rotor, options).unwrap();
    sim.levitate_static().unwrap();
    sim.set_fault(FaultMode::PowerLoss);
    let (mut worst, mut in_contact, mut total) = (0.0f64, 0, 0.0);
    let omega0 = sim.spin();
    for _ in 0..5000 {
        let before = sim.spin();
        sim.step().unwrap();
        let expected = h * friction_torque(&sim) / inertia;
        let change = sim.spin() - before;
        total += expected;
        if expected != 0.0 {
            in_contact += 1;
        }
        // Round-off: the difference of two speeds of ~314 rad/s, and the torque's own rounding.
        let scale = 4.0 * f64::EPSILON * before.abs() + 1e-12 * expected.abs();
        worst = worst.max((change - expected).abs() / scale);
    }
    let lost = omega0 - sim.spin();
    eprintln!("50 ms at 50 Hz: {in_contact} steps in contact, speed lost {lost} rad/s ({} Hz), worst |dOmega - h T / I_p| / round-off scale {worst}", lost / (2.0 * PI));
    assert!(in_contact > 500 && lost > 0.0, "the rotor must have slid on the TDBs");
    assert!(((omega0 + total) / sim.spin() - 1.0).abs() < 1e-12);
    // Measured 0.10 of the round-off scale.
    assert!(worst <= 1.0, "speed change vs friction torque: {worst} x round-off");
}

/// Windage alone (no gravity, no AMB force, no unbalance: the rotor stays centred, out of
/// contact): I_p Ω̇ = −c_w Ω², Ω(t) = Ω₀ / (1 + c_w Ω₀ t / I_p).
#[test]
fn windage_spin_down_follows_the_analytic_decay() {
    let rotor = paper();
    let inertia = rotor.polar_inertia();
    let omega0 = 2.0 * PI * 100.0;
    // Speed halves in 1 s: c_w = I_p / (Ω₀ · 1 s).
    let cw = inertia / omega0;
    let spin = SpinDynamics { drive: SpinDrive::Free, windage_coefficient: cw, ..SpinDynamics::default() };
    let options = SimOptions { gravity: 0.0, unbalance: None, ..spin_options(&rotor, 100.0, spin) };
    let mut sim = Simulation::new(&rotor, options).unwrap();
    sim.set_fault(FaultMode::PowerLoss);
    let mut worst = 0.0f64;
    for k in 1..=2000 {
        sim.step().unwrap();
        let t = k as f64 * 1e-4;
        let exact = omega0 / (1.0 + cw * omega0 * t / inertia);
        worst = worst.max((sim.spin() / exact - 1.0).abs());
    }
    assert!(sim.tdb_forces().iter().all(|f| f.normal == 0.0));
    eprintln!("windage decay over 0.2 s: worst relative error {worst:e}, final {} Hz", sim.spin() / (2.0 * PI));
    // Explicit Euler in the torque, h = 10 µs: measured 1.5e-6 (first order in h).
    assert!(worst < 5e-6, "windage decay error {worst:e}");
}

/// A race pressed by a constant normal force against a journal turning at Ω: from rest it
/// accelerates at (R μ_d F_c − μ_b F_n R) / I_race (sliding at μ_d) until the slip vanishes;
/// the time to bring the slip down to 0.2 m/s (μ = μ_d there to 1e-11) is
/// t* = I_race (Ω R − 0.2 m/s) / (R (R μ_d F_c − μ_b F_n R)). Stepped at 10 µs by the simulation's
/// implicit race update.
#[test]
fn race_spin_up_time_matches_the_analytic_value() {
    let rotor = paper();
    let mut tdb = rotor.tdbs[1].clone();
    let re = RollingElement::for_journal(tdb.radius);
    tdb.kind = TdbKind::Rolling(re);
    let spin = 2.0 * PI * 50.0;
    // Journal centre pressed 30 µm into the race at the bottom, at rest.
    let y = -(tdb.clearance + 30e-6);
    let contact = normal_force(&tdb, 0.0, y, 0.0, 0.0);
    let (f_c, f_n) = (contact.contact_normal(), contact.normal());
    let radius = tdb.radius;
    let rate = (radius * tdb.friction_dynamic * f_c - re.bearing_friction * f_n * radius) / re.race_inertia;
    let slip_end = 0.2;
    let t_exact = (spin * radius - slip_end) / radius / rate;
    let h = 1e-5;
    let (mut race, mut t, mut t_cross) = (0.0, 0.0, None);
    let mut slip_before = spin * radius;
    for _ in 0..1_000_000 {
        let (f, next) = rolling_tdb_force(&tdb, &re, 0.0, y, 0.0, 0.0, spin, race, h);
        race = next;
        t += h;
        if f.sliding_velocity <= slip_end && t_cross.is_none() {
            // Linear interpolation inside the step.
            t_cross = Some(t - h * (slip_end - f.sliding_velocity) / (slip_before - f.sliding_velocity));
        }
        slip_before = f.sliding_velocity;
        if t > 2.0 * t_exact {
            break;
        }
    }
    let t_cross = t_cross.expect("the race spins up");
    let slip_final = spin * radius - race * radius;
    eprintln!("F_c {f_c:.0} N, F_n {f_n:.0} N, I_race {} kg m^2: spin-up to 0.2 m/s slip in {t_cross} s (analytic {t_exact} s, rel. {:e}); slip after 2 t* {slip_final:e} m/s",
        re.race_inertia, t_cross / t_exact - 1.0);
    // Measured −2.8e-6: the regularised race drag (tanh(ω/ω_ε) < 1 in the first step, ω_ε = v_g/R)
    // removes 2.5e-6 of the spin-up impulse.
    assert!((t_cross / t_exact - 1.0).abs() < 1e-5, "spin-up {t_cross} s vs {t_exact} s");
    // Then the race rolls with the journal: the slip settles where μ(v_r) R F_c balances the
    // bearing friction, a fraction of v_g.
    assert!(slip_final.abs() < tdb.friction_velocity, "residual slip {slip_final} m/s");
}

/// Undamped rotor (no Rayleigh, support or contact damping), HHT α = 0: in a drop with spin
/// dynamics the only loss is the sliding friction, so the total energy — lateral kinetic,
/// strain, gravity, contact, spin (½ I_p Ω²) and race (½ I_race ω²) — falls by exactly the
/// friction (and race drag) work.
fn energy_balance(rolling: bool) -> (f64, f64) {
    let mut rotor = paper();
    rotor.damping = RayleighDamping { alpha: 0.0, beta: 0.0 };
    for t in &mut rotor.tdbs {
        t.support_damping = 0.0;
        t.contact_parameter = 0.0;
        if rolling {
            t.kind = TdbKind::Rolling(RollingElement::for_journal(t.radius));
        }
    }
    let inertia = polar_inertia_from_g(&rotor);
    let options = SimOptions {
        model: ModelKind::Reduced { modes: 24, substeps: 20 },
        hht: HhtParams { alpha: 0.0, ..HhtParams::default() },
        ..spin_options(&rotor, 50.0, SpinDynamics::default())
    };
    let mut sim = Simulation::new(&rotor, options).unwrap();
    sim.levitate_static().unwrap();
    sim.set_fault(FaultMode::PowerLoss);
    sim.reset_stats();
    let race_inertia: Vec<f64> = rotor.tdbs.iter().map(|t| match t.kind { TdbKind::Rolling(r) => r.race_inertia, TdbKind::Sleeve => 0.0 }).collect();
    let energy = |sim: &Simulation| {
        let s = sim.structure();
        let (q, v) = sim.generalised_state();
        let kinetic = 0.5 * (v.transpose() * &s.mass * &v)[(0, 0)];
        let strain = 0.5 * (q.transpose() * sim.current_stiffness() * &q)[(0, 0)];
        let potential = -(s.gravity.transpose() * &q)[(0, 0)];
        let contact: f64 = sim.tdb_forces().iter().zip(&sim.rotor().tdbs).map(|(f, t)| {
            let r = f.penetration.max(0.0);
            0.5 * t.support_stiffness * r * r + t.contact_stiffness * r.powf(t.contact_exponent + 1.0) / (t.contact_exponent + 1.0)
        }).sum();
        let spin = 0.5 * inertia * sim.spin() * sim.spin();
        let races: f64 = sim.race_speeds().iter().zip(&race_inertia).map(|(w, i)| 0.5 * i * w * w).sum();
        kinetic + strain + potential + contact + spin + races
    };
    let e0 = energy(&sim);
    sim.step_n(1500);
    let log = sim.energy_log();
    let lost = e0 - energy(&sim);
    let dissipated = log.friction_j + log.race_drag_j;
    eprintln!("rolling {rolling}: energy lost {lost} J, friction {} J + race drag {} J (rel. diff {:e}); speed {} Hz, races {:?} rad/s",
        log.friction_j, log.race_drag_j, lost / dissipated - 1.0, sim.spin() / (2.0 * PI), sim.race_speeds());
    (lost, dissipated)
}

trait StepN {
    fn step_n(&mut self, n: usize);
}

impl StepN for Simulation {
    fn step_n(&mut self, n: usize) {
        for _ in 0..n {
            self.step().unwrap();
        }
    }
}

#[test]
fn drop_energy_balance_sleeve() {
    let (lost, dissipated) = energy_balance(false);
    assert!(dissipated > 100.0, "friction work {dissipated} J");
    // Measured 1.8e-6 (2009 J over 0.15 s at 50 Hz).
    assert!((lost / dissipated - 1.0).abs() < 1e-5, "energy lost {lost} J vs friction work {dissipated} J");
}

#[test]
fn drop_energy_balance_rolling() {
    let (lost, dissipated) = energy_balance(true);
    assert!(dissipated > 100.0, "friction work {dissipated} J");
    // Measured 1.24e-4 (1094 J): the backward-Euler race update dissipates ½ I_race Δω² per step
    // on top of the modelled losses.
    assert!((lost / dissipated - 1.0).abs() < 5e-4, "energy lost {lost} J vs friction work {dissipated} J");
}

/// Levitated on static currents with the ideal amplifier loop, then one current command is
/// stepped by +4 A: the coil current follows the full-voltage first-order solution
/// i(t) = V/R + (i₀ − V/R) e^{−R t / L} until it reaches the command, and holds it.
#[test]
fn amplifier_slews_the_coil_current_in_the_simulation() {
    let rotor = paper();
    let settings = AmplifierSettings::default();
    let options = SimOptions { amplifier: Some(settings), spin: 2.0 * PI * 50.0, ..SimOptions::for_rotor(&rotor) };
    let mut sim = Simulation::new(&rotor, options).unwrap();
    let i0 = sim.levitate_static().unwrap();
    assert_eq!(sim.coil_currents(), &i0[..], "levitated: coils at the static currents");
    let mut command = i0.clone();
    command[1] += 4.0;
    sim.set_currents(&command).unwrap();
    let amb = &rotor.ambs[0];
    let (l, r, v) = (amb.current_stiffness.powi(2) / (2.0 * amb.displacement_stiffness), settings.resistance, settings.bus_voltage);
    let t_reach = (l / r) * ((i0[1] - v / r) / (command[1] - v / r)).ln();
    let mut worst = 0.0f64;
    for k in 1..=40 {
        sim.step().unwrap();
        let t = k as f64 * 1e-4;
        let exact = if t < t_reach { v / r + (i0[1] - v / r) * (-r * t / l).exp() } else { command[1] };
        worst = worst.max((sim.coil_currents()[1] - exact).abs());
        assert_eq!(sim.coil_currents()[0], i0[0], "other channels hold");
    }
    eprintln!("coil current step +4 A: reached in {t_reach:e} s (L = {l} H), worst error {worst:e} A");
    // Measured 1.1e-12 A (rounding of the exponential chained over 400 substeps).
    assert!(worst < 1e-11, "coil current vs first-order solution: {worst:e} A");
    assert!(t_reach > 4e-4, "the slew must take several control periods");
}

/// Reduced (32 modes, 10 substeps) vs full model (1e-11 m) on the first 60 ms of the 50 Hz drop
/// without unbalance — the window where the reference's own impact count is converged (see
/// `reduced_model_matches_full_model_on_the_50_hz_drop` in dynamics.rs) — with each effect on:
/// peak force per TDB, impacts, and the effect's own state (speed lost, race speeds).
fn reduced_vs_full(configure: impl Fn(&mut SimOptions)) -> (Vec<(f64, f64)>, Vec<(u32, u32)>, rotor_core::scenario::drop::DropReport, rotor_core::scenario::drop::DropReport) {
    use rotor_core::scenario::drop::run_drop;
    let rotor = paper();
    let mut base = SimOptions { spin: 2.0 * PI * 50.0, unbalance: None, ..SimOptions::default() };
    configure(&mut base);
    let full = run_drop(&rotor, SimOptions { model: ModelKind::Full { tolerance: 1e-11 }, ..base.clone() }, 0.06).unwrap();
    let reduced = run_drop(&rotor, SimOptions { model: ModelKind::REDUCED, ..base }, 0.06).unwrap();
    let peaks = full.tdb.iter().zip(&reduced.tdb).map(|(f, r)| (f.peak_force_n, r.peak_force_n)).collect();
    let impacts = full.tdb.iter().zip(&reduced.tdb).map(|(f, r)| (f.impacts_over_10kn, r.impacts_over_10kn)).collect();
    (peaks, impacts, full, reduced)
}

#[test]
fn reduced_matches_full_with_spin_down() {
    let (peaks, impacts, full, reduced) = reduced_vs_full(|o| o.spin_dynamics = Some(SpinDynamics::default()));
    let (f, r) = (full.spin.unwrap(), reduced.spin.unwrap());
    let lost_error = r.speed_lost_hz / f.speed_lost_hz - 1.0;
    eprintln!("spin-down: speed lost full {} Hz, reduced {} Hz ({lost_error:e}); peaks {peaks:?}, impacts {impacts:?}", f.speed_lost_hz, r.speed_lost_hz);
    assert!(f.speed_lost_hz > 0.1, "the window must spin the rotor down");
    // Measured 1.6e-3 (0.1368 Hz lost in 60 ms); the reference's own error is 1.5e-4 (1e-11 vs
    // 1e-12 m) and 3.4e-4 (1e-10 vs 1e-11 m).
    assert!(lost_error.abs() < 5e-3, "speed lost: reduced {} Hz vs full {} Hz", r.speed_lost_hz, f.speed_lost_hz);
    for (k, ((pf, pr), (i_f, i_r))) in peaks.iter().zip(&impacts).enumerate() {
        // Measured −4.2e-4, −3.8e-5, +5.1e-4: the constant-speed values (the peaks come before
        // the speed has changed much).
        assert!((pr / pf - 1.0).abs() < 2e-3, "TDB {k}: reduced {pr} N vs full {pf} N");
        assert_eq!(i_f, i_r, "TDB {k}: impacts");
    }
}

#[test]
fn reduced_matches_full_with_rolling_tdbs() {
    let (peaks, impacts, full, reduced) = reduced_vs_full(|o| o.rolling_tdbs = true);
    for (k, (((pf, pr), (i_f, i_r)), (tf, tr))) in peaks.iter().zip(&impacts).zip(full.tdb.iter().zip(&reduced.tdb)).enumerate() {
        let (wf, wr) = (tf.final_race_speed_hz.unwrap(), tr.final_race_speed_hz.unwrap());
        eprintln!("rolling, TDB {k}: peak full {pf:.1} N reduced {pr:.1} N ({:e}), impacts {i_f}/{i_r}, race speed full {wf} Hz reduced {wr} Hz ({:e})", pr / pf - 1.0, wr / wf - 1.0);
        assert!(wf > 1.0, "TDB {k}: the race must have spun up");
        // Measured −8.4e-4, +4.2e-3, −1.9e-3 (races at 16–18 Hz after 60 ms); the reference's own
        // error (1e-11 vs 1e-12 m, spin-down on as well) is 7e-6, 2.6e-4, 4.4e-4.
        assert!((wr / wf - 1.0).abs() < 1.5e-2, "TDB {k}: race speed reduced {wr} Hz vs full {wf} Hz");
        assert!((pr / pf - 1.0).abs() < 2e-3, "TDB {k}: reduced {pr} N vs full {pf} N");
        assert_eq!(i_f, i_r, "TDB {k}: impacts");
    }
}

/// Amplifier (ideal loop) on: levitated on static currents, the AMB-CD1 y command is stepped by
/// +3 A and held; without a controller the rotor then moves off the centre (and the AMBs'
/// negative stiffness makes it diverge slowly). Sensor histories over 8 ms, reduced vs full.
#[test]
fn reduced_matches_full_with_the_amplifier() {
    let rotor = paper();
    let run = |model: ModelKind| -> Vec<Vec<f64>> {
        let options = SimOptions { model, spin: 2.0 * PI * 50.0, unbalance: None, amplifier: Some(AmplifierSettings::default()), ..SimOptions::default() };
        let mut sim = Simulation::new(&rotor, options).unwrap();
        let mut command = sim.levitate_static().unwrap();
        command[1] += 3.0;
        sim.set_currents(&command).unwrap();
        (0..80).map(|_| {
            sim.step().unwrap();
            sim.sensors()
        }).collect()
    };
    let (full, reduced) = (run(ModelKind::Full { tolerance: 1e-11 }), run(ModelKind::REDUCED));
    let scale = full.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
    let diff = full.iter().flatten().zip(reduced.iter().flatten()).fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
    eprintln!("amplifier step: sensors move up to {scale:e} m, reduced vs full max difference {diff:e} m ({:e})", diff / scale);
    assert!(scale > 1e-6, "the step must move the rotor");
    // Measured 1.9e-4 of the 0.2 mm motion.
    assert!(diff < 1e-3 * scale, "reduced vs full: {diff:e} m of {scale:e} m");
}

/// The new states (speed, matrix speed, unbalance angle, race speeds, amplifier currents and
/// integrators, energy log) are part of the snapshot: a restored simulation continues bitwise.
#[test]
fn snapshot_restores_the_new_states_bitwise() {
    let rotor = paper();
    let options = SimOptions {
        spin: 2.0 * PI * 100.0,
        spin_dynamics: Some(SpinDynamics { drive: SpinDrive::Free, windage_coefficient: 1e-4, ..SpinDynamics::default() }),
        rolling_tdbs: true,
        amplifier: Some(AmplifierSettings { current_loop: rotor_core::model::CurrentLoop::Pi { bandwidth_hz: 1500.0 }, ..AmplifierSettings::default() }),
        ..SimOptions::for_rotor(&rotor)
    };
    let mut sim = Simulation::new(&rotor, options.clone()).unwrap();
    let mut command = sim.levitate_static().unwrap();
    command[3] += 2.0;
    sim.set_currents(&command).unwrap();
    sim.step_n(30);
    sim.set_fault(FaultMode::PowerLoss);
    sim.step_n(100);
    let snap = sim.snapshot();
    sim.step_n(100);
    let mut twin = Simulation::new(&rotor, options).unwrap();
    twin.restore(snap).unwrap();
    twin.step_n(100);
    assert!(sim.race_speeds().iter().any(|&w| w > 0.0), "the races must be turning");
    assert_eq!(sim.snapshot(), twin.snapshot());
    assert_eq!(sim.spin().to_bits(), twin.spin().to_bits());
    assert_eq!(sim.generalised_state(), twin.generalised_state());
}
