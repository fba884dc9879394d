//! The shift-invert Krylov–Schur path of the damped modal analysis against the dense QR path
//! (ROSS example, paper preset, modal-hang rotor) and against the undamped solver on 250- and
//! 500-element rotors (where the dense path would take minutes).

use rotor_core::fe::{assemble, GlobalMatrices};
use rotor_core::modal::{self, damped_with, Method, ModalResult, KRYLOV_MIN_STATE_DIM};
use rotor_core::{interrupt, presets, rotor_file, Rotor, RotorError};
use std::f64::consts::PI;
use std::path::PathBuf;

#[path = "common/subdivide.rs"]
mod subdivide;
use subdivide::subdivided;

fn data(rotor: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../tests/data").join(rotor).join("rotor.toml")
}

const HZ: f64 = 2.0 * PI;

/// Largest differences of the oscillating modes, Krylov vs dense: relative natural and damped
/// frequency, absolute damping ratio; asserts equal counts and whirls on the way.
struct Differences {
    frequency: Vec<f64>,
    damping: Vec<f64>,
}

fn differences(what: &str, krylov: &ModalResult, dense: &ModalResult) -> Differences {
    assert_eq!(krylov.modes.len(), dense.modes.len(), "{what}: number of modes");
    let mut d = Differences { frequency: vec![], damping: vec![] };
    for (i, (k, r)) in krylov.modes.iter().zip(&dense.modes).enumerate() {
        assert_eq!(k.whirl, r.whirl, "{what} mode {i}: whirl ({} Hz)", r.damped_frequency_hz);
        let df = ((k.frequency_hz - r.frequency_hz) / r.frequency_hz).abs().max(((k.damped_frequency_hz - r.damped_frequency_hz) / r.damped_frequency_hz).abs());
        d.frequency.push(df);
        d.damping.push((k.damping_ratio - r.damping_ratio).abs());
    }
    eprintln!(
        "{what}: relative frequency differences {:?}\n{what}: damping ratio differences {:?}",
        d.frequency.iter().map(|x| format!("{x:.1e}")).collect::<Vec<_>>(),
        d.damping.iter().map(|x| format!("{x:.1e}")).collect::<Vec<_>>()
    );
    d
}

/// Rigid-body lists: equal counts; the finite ones (−α, precession) equal, the zero ones at
/// round-off level in both.
fn check_rigid(what: &str, krylov: &ModalResult, dense: &ModalResult, zero_hz: f64, tol: f64) {
    assert_eq!(krylov.rigid_body.len(), dense.rigid_body.len(), "{what}: rigid-body modes");
    for (k, r) in krylov.rigid_body.iter().zip(&dense.rigid_body) {
        if r.frequency_hz < zero_hz {
            assert!(k.frequency_hz < zero_hz, "{what}: rigid-body {} Hz vs dense {} Hz", k.frequency_hz, r.frequency_hz);
        } else {
            assert!(((k.frequency_hz - r.frequency_hz) / r.frequency_hz).abs() <= tol, "{what}: rigid-body {} Hz vs dense {} Hz", k.frequency_hz, r.frequency_hz);
        }
    }
}

/// The Krylov overdamped list is the dense one cut at `complete_below_hz`.
fn check_overdamped(what: &str, krylov: &ModalResult, dense: &ModalResult) {
    let limit = krylov.complete_below_hz.expect("the Krylov path reports its reach");
    let expected: Vec<f64> = dense.overdamped.iter().map(|m| m.frequency_hz).filter(|&f| f < limit).collect();
    let got: Vec<f64> = krylov.overdamped.iter().map(|m| m.frequency_hz).collect();
    assert_eq!(got.len(), expected.len(), "{what}: overdamped {got:?} vs dense below {limit} Hz {expected:?}");
    for (g, e) in got.iter().zip(&expected) {
        assert!(((g - e) / e).abs() < 1e-8, "{what}: overdamped {g} vs {e} Hz");
    }
    assert!(krylov.modes.iter().all(|m| m.damped_frequency_hz < limit), "{what}: a mode above the reach");
}

fn both(mats: &GlobalMatrices, speed_hz: f64, modes: usize) -> (ModalResult, ModalResult) {
    let k = damped_with(mats, speed_hz * HZ, modes, Method::Krylov).unwrap();
    let d = damped_with(mats, speed_hz * HZ, modes, Method::Dense).unwrap();
    assert!(d.complete_below_hz.is_none());
    (k, d)
}

#[test]
fn ross_example_krylov_equals_dense() {
    let mats = assemble(&presets::load("ross-example").unwrap());
    for speed_hz in [0.0, 50.0, 150.0] {
        let what = format!("ross-example at {speed_hz} Hz");
        let (k, d) = both(&mats, speed_hz, 8);
        let diff = differences(&what, &k, &d);
        // Measured 2026-12-16: frequencies within 5.2e-12 relative (0 Hz; 4.1e-12 at 50 Hz,
        // 2.5e-12 at 150 Hz), damping ratios within 2.0e-12 (50 Hz); bounds 10x and 5x.
        assert!(diff.frequency.iter().all(|&x| x <= 5e-11), "{what}: {:?}", diff.frequency);
        assert!(diff.damping.iter().all(|&x| x <= 1e-11), "{what}: {:?}", diff.damping);
        check_rigid(&what, &k, &d, 1e-3, 1e-9);
        check_overdamped(&what, &k, &d);
    }
}

#[test]
fn paper_preset_krylov_equals_dense() {
    let mats = assemble(&presets::load("paper").unwrap());
    assert!(2 * mats.mass.nrows() >= KRYLOV_MIN_STATE_DIM, "the paper rotor takes the Krylov path by default");
    for speed_hz in [0.0, 150.0] {
        let what = format!("paper at {speed_hz} Hz");
        let (k, d) = both(&mats, speed_hz, 8);
        let diff = differences(&what, &k, &d);
        for (i, m) in d.modes.iter().enumerate() {
            // Measured 2026-12-16: at most 2.4e-10 relative at 0 Hz and 6e-10 at 150 Hz, except
            // the free precession of the spinning free rotor (1.75 Hz at 150 Hz): 7.6e-8. Against
            // the eigenvalue refined by Newton's method on the quadratic problem the Krylov value
            // is off by 5.7e-9 there and the dense one by 7.2e-8 (the dense QR loses accuracy on
            // the lowest |λ| of the unreduced 608x608 matrix, ~ε‖A‖/|λ|). Bounds ~7x.
            let precession = m.frequency_hz < 5.0;
            let tol = if precession { 5e-7 } else { 4e-9 };
            assert!(diff.frequency[i] <= tol, "{what} mode {i} ({} Hz): {:e}", m.frequency_hz, diff.frequency[i]);
            // Damping ratios: measured 2.4e-8 for the precession, 1.4e-9 otherwise (0 Hz).
            let tol = if precession { 1.5e-7 } else { 1e-8 };
            assert!(diff.damping[i] <= tol, "{what} mode {i} ({} Hz): zeta {:e}", m.frequency_hz, diff.damping[i]);
        }
        // The free rotor: 8 rigid-body eigenvalues at rest (0 and −α = −1/s, 0.159 Hz, four
        // times each), 6 when spinning (the precession pair is an oscillating mode here).
        assert_eq!(k.rigid_body.len(), if speed_hz == 0.0 { 8 } else { 6 }, "{what}");
        // The rigid-body eigenvalues carry the round-off of K's null space, ~ε ω_max²/α: the
        // −α ones measured 1.5e-5 apart (Krylov 0.15915482 Hz, dense 0.15915242, exact
        // 1/2π = 0.15915494); bound ~7x. The zero ones are below 1e-5 Hz in both.
        check_rigid(&what, &k, &d, 1e-3, 1e-4);
        check_overdamped(&what, &k, &d);
        // Auto picks the Krylov path for this size and returns exactly its result.
        let auto = modal::damped(&mats, speed_hz * HZ, 8).unwrap();
        assert_eq!(auto.complete_below_hz, k.complete_below_hz);
        for (a, b) in auto.modes.iter().zip(&k.modes) {
            assert_eq!(a.frequency_hz, b.frequency_hz);
        }
    }
    // More modes than the default: the rule keeps expanding until they are certain.
    let (k, d) = both(&mats, 100.0, 20);
    let diff = differences("paper at 100 Hz, 20 modes", &k, &d);
    // Measured: within 3.1e-8 (the precession, 1.16 Hz) and 1.2e-10 otherwise; damping ratios
    // 4.6e-8 and 5.2e-10.
    for (i, m) in d.modes.iter().enumerate() {
        let precession = m.frequency_hz < 5.0;
        assert!(diff.frequency[i] <= if precession { 3e-7 } else { 1e-9 }, "mode {i}: {:e}", diff.frequency[i]);
        assert!(diff.damping[i] <= if precession { 3e-7 } else { 5e-9 }, "mode {i}: zeta {:e}", diff.damping[i]);
    }
}

#[test]
fn modal_hang_rotor_krylov_equals_dense_and_undamped() {
    let mats = assemble(&rotor_file::load(&data("modal-hang")).unwrap());
    let k = damped_with(&mats, 0.0, 12, Method::Krylov).unwrap();
    let undamped = modal::undamped(&mats, true, 12).unwrap();
    assert_eq!(k.modes.len(), 12);
    let mut f: Vec<f64> = k.modes.iter().map(|m| m.frequency_hz).collect();
    f.sort_by(f64::total_cmp);
    let worst = f.iter().zip(&undamped.frequencies_hz).map(|(a, b)| ((a - b) / b).abs()).fold(0.0, f64::max);
    eprintln!("modal-hang: Krylov vs undamped worst relative difference {worst:e}");
    // Measured 2026-12-16: 4.5e-12 (the dense path: 1.55e-9); bound ~9x.
    assert!(worst <= 4e-11, "{worst:e}");
    assert!(k.modes.iter().all(|m| m.damping_ratio.abs() < 1e-10));
    // This rotor now takes the Krylov path by default (2n = 608), so tests/modal_terminates.rs
    // no longer reaches the dense QR at rest, where faer's default path hung: check it here.
    assert!(modal::damped(&mats, 0.0, 12).unwrap().complete_below_hz.is_some());
    let dense = damped_with(&mats, 0.0, 12, Method::Dense).unwrap();
    let mut f: Vec<f64> = dense.modes.iter().map(|m| m.frequency_hz).collect();
    f.sort_by(f64::total_cmp);
    let worst = f.iter().zip(&undamped.frequencies_hz).map(|(a, b)| ((a - b) / b).abs()).fold(0.0, f64::max);
    // Measured 1.55e-9 (tests/modal_terminates.rs); the same bound as there.
    assert!(worst <= 1e-8, "dense at rest: {worst:e}");
    let (k, d) = both(&mats, 150.0, 12);
    let diff = differences("modal-hang at 150 Hz", &k, &d);
    // Measured: 1.0e-10 relative, damping ratios 3.9e-10 (dense-path round-off, as at rest);
    // bounds 10x.
    assert!(diff.frequency.iter().all(|&x| x <= 1e-9), "{:?}", diff.frequency);
    assert!(diff.damping.iter().all(|&x| x <= 4e-9), "{:?}", diff.damping);
    assert!(k.rigid_body.is_empty() && d.rigid_body.is_empty());
}

/// A uniform steel shaft (1.5 m, 80 mm) of `elements` elements on three undamped supports
/// (1e7 N/m at 10 %, 50 % and 90 % of its length), no discs, no damping.
fn uniform_on_three_supports(elements: usize) -> Rotor {
    let mut r = presets::load("ross-example").unwrap();
    let e = rotor_core::model::ShaftElement { length: 1.5 / elements as f64, outer_diameter: 0.08, inner_diameter: 0.0, added_mass_per_length: 0.0, ..r.elements[0] };
    r.elements = vec![e; elements];
    r.discs.clear();
    let template = r.supports[0];
    r.supports = [elements / 10, elements / 2, elements - elements / 10]
        .iter()
        .map(|&node| {
            let mut s = template;
            (s.node, s.kxx, s.kyy, s.cxx, s.cyy) = (node, 1e7, 1e7, 0.0, 0.0);
            s
        })
        .collect();
    assert_eq!(r.supports.len(), 3);
    r.damping.alpha = 0.0;
    r.damping.beta = 0.0;
    r
}

/// Undamped at rest: the damped natural frequencies are the undamped ones (a different
/// algorithm on the symmetric problem), each x/y pair listed twice.
fn check_against_undamped(what: &str, rotor: &Rotor, modes: usize, include_supports: bool, tol: f64) -> ModalResult {
    let mats = assemble(rotor);
    let start = std::time::Instant::now();
    let k = modal::damped(&mats, 0.0, modes).unwrap();
    let elapsed = start.elapsed();
    assert!(k.complete_below_hz.is_some(), "{what}: the default takes the Krylov path");
    let u = modal::undamped(&mats, include_supports, modes).unwrap();
    assert_eq!(k.modes.len(), modes, "{what}");
    let mut f: Vec<f64> = k.modes.iter().map(|m| m.frequency_hz).collect();
    f.sort_by(f64::total_cmp);
    let rel: Vec<f64> = f.iter().zip(&u.frequencies_hz).map(|(a, b)| ((a - b) / b).abs()).collect();
    let worst = rel.iter().copied().fold(0.0, f64::max);
    eprintln!("{what}: Krylov in {elapsed:?}, {:.3} .. {:.3} Hz, worst relative difference to the undamped solver {worst:.2e}", f[0], f[modes - 1]);
    assert!(worst <= tol, "{what}: {rel:?}");
    let zeta = k.modes.iter().map(|m| m.damping_ratio.abs()).fold(0.0, f64::max);
    eprintln!("{what}: largest |zeta| {zeta:e}");
    assert!(zeta < 1e-9, "{what}: undamped rotor");
    assert_eq!(k.rigid_body.len(), 2 * u.rigid_body_hz.len(), "{what}: two eigenvalues per rigid-body DoF");
    k
}

#[test]
fn uniform_shaft_on_three_supports_250_and_500_elements() {
    // Measured 2026-12-16: 2.3e-11 (250) and 1.4e-10 (500) relative worst over 16 modes
    // (the undamped solver's own round-off grows with the stiffness/mass scale, ∝ elements²);
    // bounds ~9x and 7x.
    for (elements, tol) in [(250, 2e-10), (500, 1e-9)] {
        let r = uniform_on_three_supports(elements);
        check_against_undamped(&format!("uniform shaft, {elements} elements"), &r, 16, true, tol);
    }
}

#[test]
fn free_paper_rotor_subdivided_to_500_elements_undamped() {
    // Free-free and undamped at rest: λ = 0 is a defective eigenvalue (four 2x2 Jordan
    // blocks), the hardest case for a Krylov method; all 8 rigid-body eigenvalues found.
    let mut r = subdivided(&presets::load("paper").unwrap(), 500);
    r.damping.alpha = 0.0;
    r.damping.beta = 0.0;
    // Measured 2026-12-16: 2.1e-10 relative worst over 12 modes; bound ~7x.
    let k = check_against_undamped("paper rotor, 500 elements, undamped", &r, 12, false, 1.5e-9);
    assert_eq!(k.rigid_body.len(), 8);
    // And damped, spinning: the modes come in forward/backward pairs above the precession.
    let mats = assemble(&subdivided(&presets::load("paper").unwrap(), 250));
    let spinning = modal::damped(&mats, 150.0 * HZ, 8).unwrap();
    assert_eq!(spinning.modes.len(), 8);
    let coarse = damped_with(&assemble(&presets::load("paper").unwrap()), 150.0 * HZ, 8, Method::Krylov).unwrap();
    let mut worst = 0.0f64;
    for (fine, coarse) in spinning.modes.iter().zip(&coarse.modes) {
        assert_eq!(fine.whirl, coarse.whirl);
        worst = worst.max(((fine.frequency_hz - coarse.frequency_hz) / coarse.frequency_hz).abs());
    }
    eprintln!("paper rotor at 150 Hz, 250 vs 75 elements: worst relative difference {worst:e}");
    // The same modes as on the 75-element mesh, to discretisation accuracy (measured 9.3e-5).
    assert!(worst < 1e-3, "{worst:e}");
}

#[test]
fn krylov_path_stops_on_interruption() {
    let mats = assemble(&presets::load("paper").unwrap());
    let watch = interrupt::Watch::new();
    interrupt::request();
    let r = watch.armed(|| damped_with(&mats, 0.0, 8, Method::Krylov));
    assert!(matches!(r, Err(RotorError::Interrupted { .. })), "{r:?}");
    // Unarmed work is not interrupted.
    assert!(damped_with(&mats, 0.0, 8, Method::Krylov).is_ok());
}

#[test]
fn small_rotors_keep_the_dense_path() {
    let mats = assemble(&presets::load("ross-example").unwrap());
    assert!(2 * mats.mass.nrows() < KRYLOV_MIN_STATE_DIM);
    let auto = modal::damped(&mats, 50.0 * HZ, 8).unwrap();
    assert!(auto.complete_below_hz.is_none());
}
