//! Time-domain physics against independent references: statics, energy conservation, the
//! frequency-domain unbalance response, reduced vs full model, divergence handling.

use nalgebra::{Complex, DMatrix, DVector};
use rotor_core::fe::assemble;
use rotor_core::fe::dofs::{index, Dof};
use rotor_core::forces::amb::FaultMode;
use rotor_core::forces::loads::{gravity, STANDARD_GRAVITY};
use rotor_core::model::{RayleighDamping, Unbalance};
use rotor_core::presets;
use rotor_core::scenario::drop::run_drop;
use rotor_core::sim::options::Integrator;
use rotor_core::sim::hht::HhtParams;
use rotor_core::sim::{ModelKind, SimOptions, Simulation};
use rotor_core::RotorError;
use std::f64::consts::PI;

#[test]
fn resting_on_tdbs_carries_the_weight_with_pinned_shares() {
    let rotor = presets::load("paper").unwrap();
    for model in [ModelKind::FULL, ModelKind::REDUCED] {
        let mut sim = Simulation::new(&rotor, SimOptions { model, ..SimOptions::for_rotor(&rotor) }).unwrap();
        sim.rest_on_tdbs().unwrap();
        let weight = rotor.total_mass() * STANDARD_GRAVITY;
        let fy: Vec<f64> = sim.tdb_forces().iter().map(|f| f.fy).collect();
        let total: f64 = fy.iter().sum();
        assert!((total - weight).abs() < 1e-3 * weight, "{model:?}: TDB forces {total} N vs weight {weight} N");
        assert!(sim.tdb_forces().iter().all(|f| f.fx.abs() < 1e-6 * weight));

        // Independent reference: the FE model pinned at the TDB nodes (x = 0, y = −c), reactions
        // R = K q − f_g at the pinned DoFs.
        let mats = assemble(&rotor);
        let n = mats.mass.nrows();
        let fg = gravity(&mats.mass, STANDARD_GRAVITY);
        let pinned: Vec<usize> = rotor.tdbs.iter().flat_map(|t| [index(t.node, Dof::X), index(t.node, Dof::Y)]).collect();
        let free: Vec<usize> = (0..n).filter(|i| !pinned.contains(i)).collect();
        let mut q = DVector::zeros(n);
        for t in &rotor.tdbs {
            q[index(t.node, Dof::Y)] = -t.clearance;
        }
        let k = &mats.stiffness;
        let kff = DMatrix::from_fn(free.len(), free.len(), |i, j| k[(free[i], free[j])]);
        let rhs = DVector::from_fn(free.len(), |i, _| fg[free[i]] - (0..n).map(|j| k[(free[i], j)] * q[j]).sum::<f64>());
        let qf = kff.lu().solve(&rhs).unwrap();
        for (i, &d) in free.iter().enumerate() {
            q[d] = qf[i];
        }
        let reactions = k * &q - &fg;
        for (i, t) in rotor.tdbs.iter().enumerate() {
            let pinned_share = reactions[index(t.node, Dof::Y)] / weight;
            let share = fy[i] / weight;
            eprintln!("{model:?} {}: share {share:.5} pinned {pinned_share:.5}", t.name);
            assert!((share - pinned_share).abs() < 0.01, "{model:?} {}: share {share:.4} vs pinned {pinned_share:.4}", t.name);
        }
    }
}

/// Undamped, frictionless rotor without AMBs dropped from the centre: total energy
/// ½ vᵀMv + ½ qᵀKq − f_gᵀq + contact potential stays constant over the bounces (trapezoidal
/// rule, α = 0, which conserves energy for linear systems).
#[test]
fn undamped_frictionless_drop_conserves_energy() {
    let mut rotor = presets::load("paper").unwrap();
    rotor.damping = RayleighDamping { alpha: 0.0, beta: 0.0 };
    for t in &mut rotor.tdbs {
        t.support_damping = 0.0;
        t.contact_parameter = 0.0;
        t.friction_dynamic = 0.0;
        t.friction_static = 0.0;
    }
    let options = SimOptions {
        model: ModelKind::Reduced { modes: 24, substeps: 20 },
        hht: HhtParams { alpha: 0.0, ..HhtParams::default() },
        ..SimOptions::default()
    };
    let mut sim = Simulation::new(&rotor, options).unwrap();
    sim.set_fault(FaultMode::PowerLoss);
    let energy = |sim: &Simulation| {
        let s = sim.structure();
        let (q, v) = sim.generalised_state();
        let kinetic = 0.5 * (v.transpose() * &s.mass * &v)[(0, 0)];
        let strain = 0.5 * (q.transpose() * &s.stiffness * &q)[(0, 0)];
        let potential = -(s.gravity.transpose() * &q)[(0, 0)];
        let contact: f64 = sim
            .tdb_forces()
            .iter()
            .zip(&sim.rotor().tdbs)
            .map(|(f, t)| {
                let r = f.penetration.max(0.0);
                0.5 * t.support_stiffness * r * r + t.contact_stiffness * r.powf(t.contact_exponent + 1.0) / (t.contact_exponent + 1.0)
            })
            .sum();
        kinetic + strain + potential + contact
    };
    // Reference scale: the energy released by the fall through the clearance, m g c.
    let scale = rotor.total_mass() * STANDARD_GRAVITY * rotor.tdbs[0].clearance;
    let e0 = energy(&sim);
    let mut max_dev: f64 = 0.0;
    let mut peak = 0.0f64;
    for _ in 0..600 {
        sim.step().unwrap();
        max_dev = max_dev.max((energy(&sim) - e0).abs());
        peak = peak.max(sim.tdb_forces().iter().map(|f| f.fx.hypot(f.fy)).fold(0.0, f64::max));
    }
    eprintln!("energy drift {max_dev:e} J of m g c = {scale:e} J, peak force {peak:.0} N");
    assert!(peak > 5e3, "the rotor must have hit the TDBs (peak {peak} N)");
    assert!(max_dev < 5e-3 * scale, "energy drift {max_dev:e} J vs m g c = {scale:e} J");
}

/// Linear supported rotor (ROSS example, no AMB/TDB) with unbalance: the steady-state orbit at
/// the unbalance node equals the frequency-domain solution (K − ω²M + jω(C + ωG))⁻¹ F, in
/// amplitude and phase (least-squares fit of a cos ωt + b sin ωt to two revolutions of samples,
/// so no sampling bias). The full model at 1e-11 m: at its default 1e-9 m the HHT-α period and
/// amplitude error of the adaptive steps is 2.8e-4 / −9.6e-5 rad, at 1e-11 m 6.9e-5 / −2.4e-5 rad.
#[test]
fn unbalance_response_equals_frequency_domain_solution() {
    let mut rotor = presets::load("ross-example").unwrap();
    let unbalance = Unbalance { node: 7, magnitude: 1e-4, phase: 0.3 };
    rotor.unbalance = Some(unbalance);
    let w = 2.0 * PI * 60.0;
    let options = SimOptions { spin: w, model: ModelKind::Full { tolerance: 1e-11 }, gravity: 0.0, unbalance: Some(unbalance), ..SimOptions::default() };
    let mut sim = Simulation::new(&rotor, options).unwrap();
    let periods_per_rev = (1.0 / 60.0 / 1e-4) as usize; // ≈ 167 control periods per revolution
    for _ in 0..3000 {
        sim.step().unwrap(); // 0.3 s: transients decay (ζ ≈ 0.08 at 82 Hz: e^{-12})
    }
    let (ix, iy) = (index(7, Dof::X), index(7, Dof::Y));
    let mut samples = Vec::new();
    for _ in 0..(2 * periods_per_rev) {
        sim.step().unwrap();
        let (q, _) = sim.physical_state();
        samples.push((sim.time(), q[ix], q[iy]));
    }
    let mats = assemble(&rotor);
    let n = mats.mass.nrows();
    let c = |re: f64| Complex::new(re, 0.0);
    let dyn_stiffness = DMatrix::from_fn(n, n, |i, j| {
        c(mats.stiffness[(i, j)] - w * w * mats.mass[(i, j)]) + Complex::new(0.0, w) * c(mats.damping[(i, j)] + w * mats.gyroscopic[(i, j)])
    });
    // f = m e ω² (cos(ωt+θ), sin(ωt+θ)) = Re(F e^{jωt}), F_x = m e ω² e^{jθ}, F_y = −j F_x.
    let amp = unbalance.magnitude * w * w;
    let mut f = DVector::from_element(n, c(0.0));
    f[ix] = Complex::from_polar(amp, unbalance.phase);
    f[iy] = Complex::from_polar(amp, unbalance.phase - PI / 2.0);
    let x = dyn_stiffness.lu().solve(&f).unwrap();
    // Least squares u(t) ≈ a cos ωt + b sin ωt = Re((a − j b) e^{jωt}).
    let fit = |pick: fn(&(f64, f64, f64)) -> f64| {
        let (mut scc, mut sss, mut scs, mut suc, mut sus) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for sample in &samples {
            let (sn, cs) = (w * sample.0).sin_cos();
            let u = pick(sample);
            scc += cs * cs;
            sss += sn * sn;
            scs += cs * sn;
            suc += u * cs;
            sus += u * sn;
        }
        let det = scc * sss - scs * scs;
        Complex::new((suc * sss - sus * scs) / det, -(sus * scc - suc * scs) / det)
    };
    for (axis, fitted, reference) in [("x", fit(|s| s.1), x[ix]), ("y", fit(|s| s.2), x[iy])] {
        let amplitude_error = fitted.norm() / reference.norm() - 1.0;
        let phase_error = (fitted / reference).arg();
        eprintln!("unbalance response {axis}: amplitude {:e} vs {:e} ({amplitude_error:e}), phase error {phase_error:e} rad", fitted.norm(), reference.norm());
        // Measured 6.9e-5 (x and y) and −2.35e-5 / −2.37e-5 rad.
        assert!(amplitude_error.abs() < 2.5e-4, "{axis} amplitude error {amplitude_error:e}");
        assert!(phase_error.abs() < 1e-4, "{axis} phase error {phase_error:e} rad");
    }
}

/// Reduced vs full on the 50 Hz drop, over the first 60 ms: the bounces there are far from the
/// 10 kN threshold, so the reference's own impact count is converged (equal at 1e-9 and 1e-11 m);
/// later bounces graze the threshold and flip with the tolerance of the full model itself
/// (docs/convergence.md), which makes a count comparison there meaningless.
#[test]
fn reduced_model_matches_full_model_on_the_50_hz_drop() {
    let rotor = presets::load("paper").unwrap();
    let base = SimOptions { spin: 2.0 * PI * 50.0, unbalance: None, ..SimOptions::default() };
    let duration = 0.06;
    let full = run_drop(&rotor, SimOptions { model: ModelKind::FULL, ..base.clone() }, duration).unwrap();
    let tight = run_drop(&rotor, SimOptions { model: ModelKind::Full { tolerance: 1e-11 }, ..base.clone() }, duration).unwrap();
    // Reduced (32 modes, 10 substeps) vs full at 1e-11 m, measured: HHT −4.2e-4 (CD1), −3.8e-5
    // (CD2), +5.1e-4 (ES); the modal integrator (RotorDrop-v1) −4.3e-4, −3.8e-5, +5.9e-4: the
    // reduction's error, not the integrators'. The reference's own error (1e-11 vs 1e-12 m) is
    // −2.8e-5, 2e-8, 3.4e-6; 8 modes would be off by 6.6e-3, −6.7e-3, −4.8e-3; a 1e-12 change of
    // the speed moves the peaks by < 4e-9 (not chaotic within 60 ms).
    let tolerances = [1.5e-3, 2e-4, 2e-3];
    for integrator in [Integrator::Hht, Integrator::Modal] {
        let reduced = run_drop(&rotor, SimOptions { model: ModelKind::REDUCED, integrator, ..base.clone() }, duration).unwrap();
        assert!(reduced.diverged.is_none());
        for (((f, t), r), tolerance) in full.tdb.iter().zip(&tight.tdb).zip(&reduced.tdb).zip(tolerances) {
            eprintln!("{integrator:?} {}: full {:.1} N {} impacts (1e-11: {:.1} N, {}), reduced {:.1} N {} impacts", f.name, f.peak_force_n,
                f.impacts_over_10kn, t.peak_force_n, t.impacts_over_10kn, r.peak_force_n, r.impacts_over_10kn);
            assert_eq!(f.impacts_over_10kn, t.impacts_over_10kn, "{}: the reference count must be converged", f.name);
            assert!((r.peak_force_n - t.peak_force_n).abs() <= tolerance * t.peak_force_n, "{integrator:?} {}: reduced {} N vs full {} N ({:e}, tolerance {tolerance:e})",
                f.name, r.peak_force_n, t.peak_force_n, r.peak_force_n / t.peak_force_n - 1.0);
            assert_eq!(r.impacts_over_10kn, t.impacts_over_10kn, "{integrator:?} {}: impacts", f.name);
        }
    }
    assert!(tight.tdb.iter().map(|t| t.impacts_over_10kn).sum::<u32>() >= 10, "the drop must produce impacts above 10 kN");
}

/// Reduced vs full on the 150 Hz, 500 g mm drop at four unbalance phases, over the first 20 ms:
/// the first impact of every TDB (19–27 kN at the CD TDBs, 10–11 kN at TDB-ES). Measured (peak
/// force per TDB, reduced vs full at 1e-11 m): at most 6.2e-4 (phase 180°, CD1; the modal
/// integrator 6.3e-4), the
/// reference's own error (1e-11 vs 1e-12 m) at most 4.8e-5, impacts equal. Why 20 ms: the second
/// impacts (21–25 ms) already differ by up to 1.2 % between the models (TDB-ES at phase 0°), and
/// from ≈ 50 ms on the drop is chaotic: a 1e-12 rad change of the unbalance phase moves peaks by
/// 1e-7..1e-5 and the impact counts of the two models part (measured over 100 ms).
#[test]
fn reduced_model_matches_full_model_on_the_first_impacts_at_150_hz() {
    let rotor = presets::load("paper").unwrap();
    for phase_deg in [0.0f64, 90.0, 180.0, 270.0] {
        let unbalance = Unbalance { node: 75, magnitude: 5e-4, phase: phase_deg.to_radians() };
        let base = SimOptions { spin: 2.0 * PI * 150.0, unbalance: Some(unbalance), ..SimOptions::default() };
        let duration = 0.02;
        let tight = run_drop(&rotor, SimOptions { model: ModelKind::Full { tolerance: 1e-11 }, ..base.clone() }, duration).unwrap();
        for integrator in [Integrator::Hht, Integrator::Modal] {
            let reduced = run_drop(&rotor, SimOptions { model: ModelKind::REDUCED, integrator, ..base.clone() }, duration).unwrap();
            for (t, r) in tight.tdb.iter().zip(&reduced.tdb) {
                let error = r.peak_force_n / t.peak_force_n - 1.0;
                eprintln!("{integrator:?} 150 Hz, phase {phase_deg}°, {}: full {:.1} N {} impacts, reduced {:.1} N {} impacts ({error:e})", t.name,
                    t.peak_force_n, t.impacts_over_10kn, r.peak_force_n, r.impacts_over_10kn);
                assert!(error.abs() < 2e-3, "{integrator:?} phase {phase_deg}°, {}: reduced {} N vs full {} N", t.name, r.peak_force_n, t.peak_force_n);
                assert_eq!(r.impacts_over_10kn, t.impacts_over_10kn, "{integrator:?} phase {phase_deg}°, {}: impacts", t.name);
                assert!(t.impacts_over_10kn >= 1, "phase {phase_deg}°, {}: the window must contain an impact above 10 kN", t.name);
            }
        }
    }
}

#[test]
fn divergence_stops_the_simulation_with_finite_output() {
    let rotor = presets::load("paper").unwrap();
    // 10 kg m of unbalance at 150 Hz: ~9 MN of rotating force, far beyond what the TDBs hold.
    let huge = Unbalance { node: 75, magnitude: 10.0, phase: 0.0 };
    let options = SimOptions { spin: 2.0 * PI * 150.0, unbalance: Some(huge), ..SimOptions::for_rotor(&rotor) };
    let mut sim = Simulation::new(&rotor, options).unwrap();
    sim.set_fault(FaultMode::PowerLoss);
    let mut error = None;
    for _ in 0..2000 {
        if let Err(e) = sim.step() {
            error = Some(e);
            break;
        }
    }
    let Some(RotorError::Diverged { detail: message }) = error else {
        panic!("the simulation must report divergence, got {error:?}");
    };
    assert!(message.contains("penetration") || message.contains("non-finite") || message.contains("Newton"), "{message}");
    assert!(sim.step().is_err(), "a diverged simulation stays stopped");
    assert!(sim.sensors().iter().all(|v| v.is_finite()));
    let (q, v) = sim.physical_state();
    assert!(q.iter().chain(v.iter()).all(|x| x.is_finite()));
}

/// The 150 Hz, 500 g mm drop at phase 270° made the fixed-step contact iteration fail at
/// 86.5 ms before failed steps were bisected (docs/convergence.md, robustness).
#[test]
fn reduced_model_survives_grazing_contact_at_150_hz() {
    let rotor = presets::load("paper").unwrap();
    let unbalance = Unbalance { node: 75, magnitude: 5e-4, phase: 270f64.to_radians() };
    let options = SimOptions { spin: 2.0 * PI * 150.0, unbalance: Some(unbalance), ..SimOptions::default() };
    let report = run_drop(&rotor, options, 0.1).unwrap();
    assert!(report.diverged.is_none(), "{:?}", report.diverged);
    assert!((report.simulated_time_s - 0.1).abs() < 1e-9);
}

/// The exact free-flight period map (sim::free_flight) on a linear supported rotor with
/// unbalance (no AMB, no TDB: every period is free): after the transient the sampled state at
/// the unbalance node equals the frequency-domain steady state of the same reduced model,
/// Re(X e^{jΩt}) with (K − Ω²M + jΩ(C + ΩG)) X = Pᵀ F, at every sample — to 2e-10 of the
/// amplitude (measured 3.8e-11); HHT-α with 10 µs steps carries its period error (measured 3.0e-6).
#[test]
fn free_flight_map_equals_the_frequency_domain_steady_state() {
    let mut rotor = presets::load("ross-example").unwrap();
    let unbalance = Unbalance { node: 7, magnitude: 1e-4, phase: 0.3 };
    rotor.unbalance = Some(unbalance);
    let w = 2.0 * PI * 60.0;
    let run = |free_flight: bool| {
        let options = SimOptions { spin: w, model: ModelKind::Reduced { modes: 16, substeps: 10 }, gravity: 0.0, unbalance: Some(unbalance), free_flight, ..SimOptions::default() };
        let mut sim = Simulation::new(&rotor, options).unwrap();
        for _ in 0..15_000 {
            sim.step().unwrap();
        }
        let mut samples = Vec::new();
        for _ in 0..200 {
            sim.step().unwrap();
            let u = sim.local_displacements();
            let o = sim.local_dofs().unbalance.unwrap();
            samples.push((sim.time(), u[o], u[o + 1]));
        }
        (sim, samples)
    };
    let (sim, exact) = run(true);
    assert_eq!(sim.free_periods(), 15_200, "every period is free (no TDB) and must use the map");
    let (hht_sim, hht) = run(false);
    assert_eq!(hht_sim.free_periods(), 0);
    // Frequency-domain steady state of the same reduced model.
    let s = sim.structure();
    let n = s.n();
    let c = |re: f64| Complex::new(re, 0.0);
    let damping = sim.damping();
    let dyn_stiffness = DMatrix::from_fn(n, n, |i, j| {
        c(s.stiffness[(i, j)] - w * w * s.mass[(i, j)]) + Complex::new(0.0, w) * c(damping[(i, j)])
    });
    let o = sim.local_dofs().unbalance.unwrap();
    let amp = unbalance.magnitude * w * w;
    let (fx, fy) = (Complex::from_polar(amp, unbalance.phase), Complex::from_polar(amp, unbalance.phase - PI / 2.0));
    let f = DVector::from_fn(n, |j, _| c(s.local[(o, j)]) * fx + c(s.local[(o + 1, j)]) * fy);
    let x = dyn_stiffness.lu().solve(&f).unwrap();
    let (px, py) = (
        (0..n).map(|j| c(s.local[(o, j)]) * x[j]).sum::<Complex<f64>>(),
        (0..n).map(|j| c(s.local[(o + 1, j)]) * x[j]).sum::<Complex<f64>>(),
    );
    let scale = px.norm().max(py.norm());
    let worst = |samples: &[(f64, f64, f64)]| {
        samples.iter().map(|&(t, ux, uy)| {
            let e = Complex::from_polar(1.0, w * t);
            ((ux - (px * e).re).abs()).max((uy - (py * e).re).abs())
        }).fold(0.0f64, f64::max) / scale
    };
    let (err_exact, err_hht) = (worst(&exact), worst(&hht));
    eprintln!("steady state vs frequency domain: exact map {err_exact:e}, HHT 10 substeps {err_hht:e} (relative to {scale:e} m)");
    assert!(err_exact < 2e-10, "exact map deviates {err_exact:e}");
    assert!(err_hht > 1e-6 && err_hht < 1e-5, "HHT should carry its period error, measured 3.0e-6 ({err_hht:e})");
}
