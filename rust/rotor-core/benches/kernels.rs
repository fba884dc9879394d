//! Criterion benchmarks of the core kernels on the `paper` preset, through the public API only:
//!
//! * `contact_force/{out_of_contact,in_contact}`: one [`tdb_force`] evaluation (TDB-CD1).
//! * `rhs_step/{free,contact}`: one HHT-α integration step of the reduced model (32 modes):
//!   `Simulation::step()` with control period 1e-5 s, 1 substep and `free_flight: false` (so the
//!   exact free-flight map does not replace the step), 50 Hz, the rotor file's unbalance.
//!   Free: levitated on the static currents (`levitate_static`), no TDB touching.
//!   Contact: `rest_on_tdbs` (power off), then spun: every TDB carries load at every step while
//!   the journals slide (ω R ≈ 24 m/s).
//! * `control_period/reduced_default`: one `Simulation::step()` of the default reduced model
//!   (`SimOptions::for_rotor`: 1e-4 s, 10 substeps, `free_flight: true`) at 50 Hz, levitated on
//!   fixed static currents: every period goes through the exact free-flight map (checked).
//! * `control_period/reduced_hht`: the same with `free_flight: false`: 10 HHT substeps.
//! * `control_period/env_drop_1ms`: one `Batch::step` of a batch of one Drop environment with a
//!   1 ms control period (100 substeps of 10 µs) and zero actions, rotor bouncing on the TDBs
//!   after the power loss (see [`env_batch`]).
//!
//! * `modal/{dense,krylov}_paper`: `modal::damped_with` on the paper preset (75 elements,
//!   state dimension 2n = 608) at 150 Hz, 8 modes, with the dense QR and the shift-invert
//!   Krylov–Schur path. `modal/krylov_{250,500}`: the Krylov path on the paper rotor
//!   subdivided into 250 / 500 elements (2n = 2008 / 4008). The dense path at those sizes takes
//!   tens of seconds per call; `examples/modal_scale.rs` times both side by side.
//!
//! Every timed step starts from a fixed, validated regime: each stepping bench clones a base
//! state (untimed) and times a chunk of at most `CHUNK` steps from it. Cloning keeps the
//! integrator's cached step matrices (a `restore` would clear them and the next step would
//! refactorise). The trajectories are deterministic, so the chunk replayed by the measurement is
//! the one checked once beforehand (regime assertions in `validated` and `control_period`).
//!
//! Run: `cargo bench -p rotor-core --bench kernels` (about 2–3 min on 2 cores); the modal
//! group alone: `cargo bench -p rotor-core --bench kernels -- modal`.

use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::{DMatrix, DVector};
use rotor_core::control::LinearController;
use rotor_core::env::{ActionMode, Autoreset, Batch, EnvConfig, ResetOptions, Scenario, Task};
use rotor_core::forces::amb::FaultMode;
use rotor_core::forces::tdb::tdb_force;
use rotor_core::sim::{ModelKind, SimOptions, Simulation};
use rotor_core::{presets, Rotor};
use std::f64::consts::PI;
use std::hint::black_box;
use std::time::{Duration, Instant};

#[path = "../tests/common/subdivide.rs"]
mod subdivide;

const SPIN: f64 = 2.0 * PI * 50.0;

fn paper() -> Rotor {
    presets::load("paper").expect("paper preset")
}

/// Times `iters` calls of `step` on clones of `base`, `chunk` calls per clone (clone untimed).
fn time_chunked<T: Clone>(base: &T, iters: u64, chunk: u64, mut step: impl FnMut(&mut T)) -> Duration {
    let mut total = Duration::ZERO;
    let mut left = iters;
    while left > 0 {
        let k = left.min(chunk);
        let mut state = base.clone();
        let start = Instant::now();
        for _ in 0..k {
            step(black_box(&mut state));
        }
        total += start.elapsed();
        drop(state);
        left -= k;
    }
    total
}

fn max_tdb_force(sim: &Simulation) -> f64 {
    sim.tdb_forces().iter().map(|f| f.normal).fold(0.0, f64::max)
}

fn min_tdb_force(sim: &Simulation) -> f64 {
    sim.tdb_forces().iter().map(|f| f.normal).fold(f64::INFINITY, f64::min)
}

fn contact_force(c: &mut Criterion) {
    let rotor = paper();
    let tdb = rotor.tdbs[0].clone();
    let cl = tdb.clearance;
    // Clearance left: r = 0.5 c, moving; the law returns after the penetration test.
    let free = (0.3 * cl, -0.4 * cl, 1e-3, -2e-3, SPIN);
    // Penetrating by 10 µm, moving in at 10 mm/s and sliding (ω R ≈ 23.6 m/s plus 0.1 m/s whirl).
    let (th, re): (f64, f64) = (-1.2, 10e-6);
    let (s, co) = th.sin_cos();
    let r = cl + re;
    let (rd, vt) = (0.01, 0.1);
    let hit = (r * co, r * s, rd * co - vt * s, rd * s + vt * co, SPIN);
    let f0 = tdb_force(&tdb, free.0, free.1, free.2, free.3, free.4);
    let f1 = tdb_force(&tdb, hit.0, hit.1, hit.2, hit.3, hit.4);
    assert!(f0.penetration < 0.0 && f0.normal == 0.0);
    assert!(f1.penetration > 0.0 && f1.contact_normal > 0.0 && f1.friction != 0.0, "{f1:?}");

    let mut g = c.benchmark_group("contact_force");
    g.warm_up_time(Duration::from_secs(1)).measurement_time(Duration::from_secs(5)).sample_size(50);
    for (name, p) in [("out_of_contact", free), ("in_contact", hit)] {
        g.bench_function(name, |b| {
            b.iter(|| tdb_force(black_box(&tdb), black_box(p.0), black_box(p.1), black_box(p.2), black_box(p.3), black_box(p.4)))
        });
    }
    g.finish();
}

/// Reduced model (32 modes) with control period 1e-5 s and one substep: `step()` = one HHT step.
fn single_step_sim(rotor: &Rotor) -> Simulation {
    let options = SimOptions {
        spin: SPIN,
        control_period: 1e-5,
        model: ModelKind::Reduced { modes: 32, substeps: 1 },
        free_flight: false,
        ..SimOptions::for_rotor(rotor)
    };
    Simulation::new(rotor, options).expect("simulation")
}

/// Steps `sim` `warm` times (fills the step-matrix cache, lets the start transient pass), then
/// checks that the next `chunk` steps stay in the regime `ok`; returns the base state.
fn validated(mut sim: Simulation, warm: u64, chunk: u64, what: &str, ok: impl Fn(&Simulation) -> bool) -> Simulation {
    for _ in 0..warm {
        sim.step().expect("warm-up step");
    }
    let base = sim.clone();
    for i in 0..chunk {
        sim.step().expect("validation step");
        assert!(ok(&sim), "{what}: left the regime at step {i} (TDB forces {:?})", sim.tdb_forces().iter().map(|f| f.normal).collect::<Vec<_>>());
    }
    eprintln!("{what}: regime checked over {chunk} steps (max TDB force {:.1} N at the end)", max_tdb_force(&sim));
    base
}

fn rhs_step(c: &mut Criterion) {
    const CHUNK: u64 = 1000; // 10 ms of simulated time per clone
    let rotor = paper();
    let mut free = single_step_sim(&rotor);
    free.levitate_static().expect("levitate");
    let free = validated(free, 1, CHUNK, "rhs_step/free", |s| max_tdb_force(s) == 0.0 && s.free_periods() == 0);
    let mut contact = single_step_sim(&rotor);
    contact.rest_on_tdbs().expect("rest on TDBs");
    let contact = validated(contact, 100, CHUNK, "rhs_step/contact", |s| min_tdb_force(s) > 0.0);

    let mut g = c.benchmark_group("rhs_step");
    g.warm_up_time(Duration::from_secs(1)).measurement_time(Duration::from_secs(8)).sample_size(40);
    for (name, base) in [("free", &free), ("contact", &contact)] {
        g.bench_function(name, |b| b.iter_custom(|iters| time_chunked(base, iters, CHUNK, |s| s.step().unwrap())));
    }
    g.finish();
}

/// A Drop env batch of one: 1 ms control period (100 substeps), 50 Hz, 500 g mm, 20 ms power
/// loss inside `reset`, settle 10 ms, direct actions, sensor noise 0.1 µm (the Python defaults
/// otherwise). The "baseline" is a static controller (no state, D = 0) whose output is the
/// static levitation currents u₀ (`levitate_static`): it holds the rotor during the settle phase
/// only; with direct actions of zero the currents after power-up are zero, so the measured env
/// steps (the first 40 after power returns) have the rotor pulled onto the TDBs (negative AMB
/// stiffness), bouncing and sliding on them: 39 of the 40 steps see TDB contact, up to ~25 kN.
fn env_batch(rotor: &Rotor) -> Batch {
    let config = EnvConfig {
        task: Task::Drop,
        action_mode: ActionMode::Direct,
        scenario: Scenario {
            speed_range_hz: [50.0; 2], // SPIN
            unbalance_range_gmm: [500.0; 2],
            phase_range_deg: [0.0; 2],
            power_loss_range_s: [0.02; 2],
            fault_mode: FaultMode::PowerLoss,
        },
        control_period_s: 1e-3,
        ..EnvConfig::default()
    };
    let options = config.sim_options(rotor);
    let template = Simulation::new(rotor, options).expect("template simulation");
    let u0 = template.clone().levitate_static().expect("static currents");
    let p = u0.len();
    let baseline = LinearController::new(
        DMatrix::zeros(0, 0),
        DMatrix::zeros(0, p),
        DMatrix::zeros(0, p),
        DMatrix::zeros(p, 0),
        DMatrix::zeros(p, p),
        DVector::from_vec(u0),
        DVector::zeros(0),
    )
    .expect("controller");
    let mut batch = Batch::new(config, &template, &baseline, 1, Autoreset::Disabled, None).expect("batch");
    batch.reset(Some(&[7]), None, &ResetOptions::default()).expect("reset");
    batch
}

fn control_period(c: &mut Criterion) {
    const CHUNK: u64 = 50; // 5 ms per clone (the free-flight map needs the rotor within c/2)
    const ENV_CHUNK: u64 = 40; // 40 ms per clone
    let rotor = paper();
    let levitated = |free_flight: bool| {
        let mut sim = Simulation::new(&rotor, SimOptions { spin: SPIN, free_flight, ..SimOptions::for_rotor(&rotor) }).expect("simulation");
        assert_eq!(sim.options().model, ModelKind::REDUCED);
        assert_eq!(sim.options().control_period, 1e-4);
        sim.levitate_static().expect("levitate");
        sim
    };
    assert!(SimOptions::for_rotor(&rotor).free_flight, "the default uses the free-flight map");
    // Every period of the chunk through the free-flight map (one count per period).
    let reduced = validated(levitated(true), 1, CHUNK, "control_period/reduced_default", |s| max_tdb_force(s) == 0.0 && s.free_periods() == s.steps());
    let reduced_hht = validated(levitated(false), 1, CHUNK, "control_period/reduced_hht", |s| max_tdb_force(s) == 0.0 && s.free_periods() == 0);

    let env = env_batch(&rotor);
    let actions = vec![0.0; env.n_actions()];
    {
        let mut check = env.clone();
        let (mut touching, mut max_peak) = (0, 0.0f64);
        for i in 0..ENV_CHUNK {
            check.step(&actions).expect("env step");
            let r = &check.info(0).record;
            assert!(!r.diverged && !r.terminated && r.power_on, "env step {i}: {r:?}");
            let peak = r.peak_forces.iter().copied().fold(0.0, f64::max);
            touching += u64::from(peak > 0.0);
            max_peak = max_peak.max(peak);
        }
        let free = check.env(0).simulation().free_periods() - env.env(0).simulation().free_periods();
        eprintln!("control_period/env_drop_1ms: {touching} of {ENV_CHUNK} steps with TDB contact (peak {max_peak:.0} N), {free} by the free-flight map");
        assert!(2 * touching > ENV_CHUNK, "the measured env steps must be mostly in contact");
    }

    let mut g = c.benchmark_group("control_period");
    g.warm_up_time(Duration::from_secs(1)).measurement_time(Duration::from_secs(10)).sample_size(30);
    g.bench_function("reduced_default", |b| b.iter_custom(|iters| time_chunked(&reduced, iters, CHUNK, |s| s.step().unwrap())));
    g.bench_function("reduced_hht", |b| b.iter_custom(|iters| time_chunked(&reduced_hht, iters, CHUNK, |s| s.step().unwrap())));
    g.bench_function("env_drop_1ms", |b| b.iter_custom(|iters| time_chunked(&env, iters, ENV_CHUNK, |e| e.step(black_box(&actions)).unwrap())));
    g.finish();
}

fn modal(c: &mut Criterion) {
    use rotor_core::modal::{damped_with, Method};
    let speed = 2.0 * PI * 150.0;
    let paper_mats = rotor_core::fe::assemble(&paper());
    let mut g = c.benchmark_group("modal");
    g.warm_up_time(Duration::from_secs(1)).measurement_time(Duration::from_secs(10)).sample_size(10);
    // Both paths return the same 8 modes (tests/modal_krylov.rs checks the accuracy).
    let (dense, krylov) = (damped_with(&paper_mats, speed, 8, Method::Dense).unwrap(), damped_with(&paper_mats, speed, 8, Method::Krylov).unwrap());
    assert_eq!(dense.modes.len(), 8);
    assert_eq!(krylov.modes.len(), 8);
    g.bench_function("dense_paper", |b| b.iter(|| damped_with(black_box(&paper_mats), speed, 8, Method::Dense).unwrap()));
    g.bench_function("krylov_paper", |b| b.iter(|| damped_with(black_box(&paper_mats), speed, 8, Method::Krylov).unwrap()));
    for elements in [250, 500] {
        let mats = rotor_core::fe::assemble(&subdivide::subdivided(&paper(), elements));
        g.bench_function(format!("krylov_{elements}"), |b| b.iter(|| damped_with(black_box(&mats), speed, 8, Method::Krylov).unwrap()));
    }
    g.finish();
}

criterion_group!(kernels, contact_force, rhs_step, control_period, modal);
criterion_main!(kernels);
