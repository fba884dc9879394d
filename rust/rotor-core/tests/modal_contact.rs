//! The modal contact integrator (`Integrator::Modal`, src/sim/modal_step.rs): exactness out of
//! contact, snapshot continuation, deterministic builds. Its accuracy against the full-order
//! model is tested with HHT's on the same drops and bounds in tests/dynamics.rs.

use rotor_core::forces::amb::FaultMode;
use rotor_core::model::Unbalance;
use rotor_core::presets;
use rotor_core::sim::options::Integrator;
use rotor_core::sim::{ModelKind, SimOptions, Simulation};
use std::f64::consts::PI;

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
        let model = ModalModel { linear, shift: 0.0, spin: 2.0 * PI * 133.0, sensor_rows: st.local.rows(12, 6).into_owned() };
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

/// Levitated periods of `integrator = "modal"` run the block-diagonal map on the modal state
/// (src/sim/modal_flight.rs): the same exact solution as the dense free-flight map of
/// `integrator = "hht"` (Van Loan's augmented exponential, another algorithm) to rounding, every
/// period taken by the map, and a snapshot taken mid-flight (the state modal) continues bitwise.
#[test]
fn modal_free_flight_equals_the_dense_map_and_continues_bitwise() {
    let rotor = presets::load("paper").unwrap();
    let unbalance = Unbalance { node: 75, magnitude: 3e-4, phase: 0.3 };
    let options = |integrator| SimOptions { spin: 2.0 * PI * 120.0, unbalance: Some(unbalance), integrator, ..SimOptions::default() };
    let start = |integrator| {
        let mut sim = Simulation::new(&rotor, options(integrator)).unwrap();
        sim.levitate_static().unwrap();
        sim
    };
    let (mut modal, mut dense) = (start(Integrator::Modal), start(Integrator::Hht));
    // Static currents only (the open loop is unstable): 5 ms.
    for _ in 0..50 {
        modal.step().unwrap();
        dense.step().unwrap();
    }
    assert_eq!((modal.free_periods(), dense.free_periods()), (50, 50), "every period by the maps");
    let (qm, vm) = modal.generalised_state();
    let (qd, vd) = dense.generalised_state();
    let moved = (&qd - start(Integrator::Hht).generalised_state().0).amax();
    let dq = (&qm - &qd).amax() / moved;
    let dv = (&vm - &vd).amax() / vd.amax();
    eprintln!("modal vs dense map after 50 periods: q {dq:e} of the motion ({moved:e} m), v {dv:e}");
    assert!(moved > 1e-7, "the rotor must move: {moved:e}");
    // Measured 4.5e-10 and 1.1e-9 (two exact maps, rounding amplified by the unstable open loop).
    assert!(dq < 1e-8 && dv < 1e-8, "q {dq:e}, v {dv:e}");
    assert_eq!(modal.sensors().len(), 6);
    let (sm, sd) = (modal.local_displacements(), dense.local_displacements());
    assert!((&sm - &sd).amax() < 1e-8 * moved.max(sd.amax()), "local displacements from the modal state");
    // Mid-flight snapshot (the state is modal) into a fresh simulation: bitwise continuation.
    let mut b = Simulation::new(&rotor, options(Integrator::Modal)).unwrap();
    b.restore(modal.snapshot()).unwrap();
    for _ in 0..20 {
        modal.step().unwrap();
        b.step().unwrap();
        assert_eq!(modal.sensors(), b.sensors());
    }
    assert_eq!(modal.generalised_state().0.as_slice(), b.generalised_state().0.as_slice());
}
