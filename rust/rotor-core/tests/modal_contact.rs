//! The modal contact integrator (`Integrator::Modal`, src/sim/modal_step.rs) against the
//! full-order reference on the drop cases of tests/dynamics.rs (same windows, same bounds as the
//! HHT reduced model there), and its snapshot continuation.

use rotor_core::forces::amb::FaultMode;
use rotor_core::model::Unbalance;
use rotor_core::presets;
use rotor_core::scenario::drop::run_drop;
use rotor_core::sim::options::Integrator;
use rotor_core::sim::{ModelKind, SimOptions, Simulation};
use std::f64::consts::PI;

fn modal(base: &SimOptions) -> SimOptions {
    SimOptions { model: ModelKind::REDUCED, integrator: Integrator::Modal, ..base.clone() }
}

/// 50 Hz drop, first 60 ms (where the reference's impact count is converged). Measured (peak
/// per TDB vs full at 1e-11 m): −4.3e-4 (CD1), −3.8e-5 (CD2), +5.9e-4 (ES) — HHT's −4.2e-4,
/// −3.8e-5, +5.1e-4: both are the reduction's error, not the integrator's.
#[test]
fn modal_integrator_matches_the_full_model_on_the_50_hz_drop() {
    let rotor = presets::load("paper").unwrap();
    let base = SimOptions { spin: 2.0 * PI * 50.0, unbalance: None, ..SimOptions::default() };
    let duration = 0.06;
    let tight = run_drop(&rotor, SimOptions { model: ModelKind::Full { tolerance: 1e-11 }, ..base.clone() }, duration).unwrap();
    let m = run_drop(&rotor, modal(&base), duration).unwrap();
    assert!(m.diverged.is_none());
    for ((t, r), tolerance) in tight.tdb.iter().zip(&m.tdb).zip([1.5e-3, 2e-4, 2e-3]) {
        let error = r.peak_force_n / t.peak_force_n - 1.0;
        eprintln!("{}: full {:.1} N {} impacts, modal {:.1} N {} impacts ({error:e})", t.name, t.peak_force_n, t.impacts_over_10kn, r.peak_force_n, r.impacts_over_10kn);
        assert!(error.abs() <= tolerance, "{}: modal {} N vs full {} N", t.name, r.peak_force_n, t.peak_force_n);
        assert_eq!(r.impacts_over_10kn, t.impacts_over_10kn, "{}: impacts", t.name);
    }
    assert!(tight.tdb.iter().map(|t| t.impacts_over_10kn).sum::<u32>() >= 10);
}

/// 150 Hz, 500 g mm at four phases, first 20 ms (the first impact of every TDB). Measured: at
/// most 6.3e-4 (phase 180°, CD1), impacts equal.
#[test]
fn modal_integrator_matches_the_full_model_on_the_first_impacts_at_150_hz() {
    let rotor = presets::load("paper").unwrap();
    for phase_deg in [0.0f64, 90.0, 180.0, 270.0] {
        let unbalance = Unbalance { node: 75, magnitude: 5e-4, phase: phase_deg.to_radians() };
        let base = SimOptions { spin: 2.0 * PI * 150.0, unbalance: Some(unbalance), ..SimOptions::default() };
        let duration = 0.02;
        let tight = run_drop(&rotor, SimOptions { model: ModelKind::Full { tolerance: 1e-11 }, ..base.clone() }, duration).unwrap();
        let m = run_drop(&rotor, modal(&base), duration).unwrap();
        for (t, r) in tight.tdb.iter().zip(&m.tdb) {
            let error = r.peak_force_n / t.peak_force_n - 1.0;
            eprintln!("150 Hz, phase {phase_deg}°, {}: full {:.1} N, modal {:.1} N ({error:e}), impacts {} / {}", t.name, t.peak_force_n, r.peak_force_n, t.impacts_over_10kn, r.impacts_over_10kn);
            assert!(error.abs() < 2e-3, "phase {phase_deg}°, {}: modal {} N vs full {} N", t.name, r.peak_force_n, t.peak_force_n);
            assert_eq!(r.impacts_over_10kn, t.impacts_over_10kn, "phase {phase_deg}°, {}: impacts", t.name);
            assert!(t.impacts_over_10kn >= 1);
        }
    }
}

/// Out of contact the modal substeps integrate the linear model exactly: a levitated rotor on
/// static currents (free-flight map off, so every period takes the modal path) with 300 g mm
/// at 120 Hz reaches the same steady orbit as HHT to the HHT's own period error, and the
/// modal result does not change when the substeps are halved (exact linear part: only the
/// contact hold depends on h, and there is no contact).
#[test]
fn modal_substeps_are_exact_out_of_contact() {
    let rotor = presets::load("paper").unwrap();
    let unbalance = Unbalance { node: 75, magnitude: 3e-4, phase: 0.3 };
    let run = |integrator, substeps| {
        let options = SimOptions { spin: 2.0 * PI * 120.0, unbalance: Some(unbalance), free_flight: false, integrator,
                                   model: ModelKind::Reduced { modes: 32, substeps }, ..SimOptions::default() };
        let mut sim = Simulation::new(&rotor, options).unwrap();
        sim.levitate_static().unwrap();
        // Static currents only: the open loop is unstable, so keep it short (5 ms).
        for _ in 0..50 {
            sim.step().unwrap();
        }
        sim.local_displacements()
    };
    let (m10, m5, h10) = (run(Integrator::Modal, 10), run(Integrator::Modal, 5), run(Integrator::Hht, 10));
    let scale = m10.amax();
    let d_h = (&m10 - &m5).amax() / scale;
    let d_hht = (&m10 - &h10).amax() / scale;
    eprintln!("modal 10 vs 5 substeps {d_h:e}, modal vs HHT {d_hht:e} (scale {scale:e} m)");
    assert!(scale > 1e-7, "the rotor must move: {scale:e}");
    assert!(d_h < 1e-9, "the linear part is exact: {d_h:e}");
    assert!(d_hht < 1e-3 && d_hht > 10.0 * d_h, "HHT differs by its period error: {d_hht:e}");
}

/// A snapshot taken mid-drop (in contact) and restored into a fresh simulation continues
/// bitwise as the original.
#[test]
fn modal_snapshot_continues_bitwise() {
    let rotor = presets::load("paper").unwrap();
    let unbalance = Unbalance { node: 75, magnitude: 5e-4, phase: 1.0 };
    let options = SimOptions { spin: 2.0 * PI * 140.0, unbalance: Some(unbalance), integrator: Integrator::Modal, ..SimOptions::default() };
    let mut a = Simulation::new(&rotor, options.clone()).unwrap();
    a.levitate_static().unwrap();
    a.set_fault(FaultMode::PowerLoss);
    for _ in 0..150 {
        a.step().unwrap();
    }
    assert!(a.tdb_forces().iter().any(|f| f.normal > 0.0) || a.tdb_stats().iter().any(|s| s.impacts > 0), "in or after contact");
    let snap = a.snapshot();
    let mut b = Simulation::new(&rotor, options).unwrap();
    b.restore(snap).unwrap();
    for _ in 0..100 {
        a.step().unwrap();
        b.step().unwrap();
    }
    assert_eq!(a.generalised_state().0.as_slice(), b.generalised_state().0.as_slice());
    assert_eq!(a.tdb_stats(), b.tdb_stats());
}

/// The same after power returns (fault mode none, currents changing every period, the rotor
/// still bouncing).
#[test]
fn modal_snapshot_continues_bitwise_when_powered() {
    let rotor = presets::load("paper").unwrap();
    let unbalance = Unbalance { node: 75, magnitude: 5e-4, phase: 1.0 };
    let options = SimOptions { spin: 2.0 * PI * 140.0, unbalance: Some(unbalance), integrator: Integrator::Modal,
                               model: ModelKind::Reduced { modes: 32, substeps: 100 }, control_period: 1e-3, ..SimOptions::default() };
    let currents = |k: usize| -> Vec<f64> { (0..6).map(|j| 0.5 * ((k * 7 + j * 3) as f64).sin()).collect() };
    let mut a = Simulation::new(&rotor, options.clone()).unwrap();
    a.levitate_static().unwrap();
    a.set_fault(FaultMode::PowerLoss);
    for _ in 0..20 {
        a.step().unwrap();
    }
    a.set_fault(FaultMode::None);
    for k in 0..3 {
        a.set_currents(&currents(k)).unwrap();
        a.step().unwrap();
    }
    let mut b = Simulation::new(&rotor, options).unwrap();
    b.restore(a.snapshot()).unwrap();
    for k in 3..8 {
        a.set_currents(&currents(k)).unwrap();
        b.set_currents(&currents(k)).unwrap();
        a.step().unwrap();
        b.step().unwrap();
        assert_eq!(a.generalised_state().0.as_slice(), b.generalised_state().0.as_slice(), "period {k}");
    }
}

/// Building the map twice (with other allocations in between) gives the same bits.
#[test]
fn modal_map_builds_are_deterministic() {
    use rotor_core::sim::free_flight::FreeFlightModel;
    use rotor_core::sim::modal_step::{ModalModel, ModalStepper};
    let rotor = presets::load("paper").unwrap();
    let sim = Simulation::new(&rotor, SimOptions { spin: 2.0 * PI * 133.0, ..SimOptions::default() }).unwrap();
    let st = sim.structure();
    let build = || {
        let linear = FreeFlightModel { mass: &st.mass, damping: sim.damping(), stiffness: sim.current_stiffness(), gravity: &st.gravity,
            amb_force_rows: st.local.rows(6, 6).into_owned(), unbalance_rows: None, p_tdb: st.local.rows(0, 6).into_owned(),
            clearance: vec![1e-3; 3] };
        let model = ModalModel { linear, shift: 0.0, spin: 2.0 * PI * 133.0 };
        ModalStepper::new(&model, 1e-5).unwrap().unwrap()
    };
    let a = build();
    let junk: Vec<Vec<f64>> = (0..100).map(|i| vec![i as f64 * 1.2345; 1000 + i]).collect();
    let b = build();
    drop(junk);
    let c = build();
    assert_eq!(a.basis().as_slice(), b.basis().as_slice());
    assert_eq!(a.basis().as_slice(), c.basis().as_slice());
}
