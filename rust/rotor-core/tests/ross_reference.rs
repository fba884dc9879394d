//! FE matrices and modal results against ROSS 2.3.0 (tests/data, see its README).

use nalgebra::DMatrix;
use rotor_core::fe::assemble;
use rotor_core::modal::{self, Whirl};
use rotor_core::rotor_file;
use std::path::PathBuf;

fn data(rotor: &str, file: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../tests/data").join(rotor).join(file)
}

fn npy(rotor: &str, file: &str) -> DMatrix<f64> {
    let bytes = std::fs::read(data(rotor, file)).unwrap();
    let npy = npyz::NpyFile::new(&bytes[..]).unwrap();
    let shape = npy.shape().to_vec();
    let fortran = npy.order() == npyz::Order::Fortran;
    let v: Vec<f64> = npy.into_vec().unwrap();
    let (r, c) = (shape[0] as usize, shape[1] as usize);
    if fortran { DMatrix::from_column_slice(r, c, &v) } else { DMatrix::from_row_slice(r, c, &v) }
}

fn json(rotor: &str) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(data(rotor, "reference.json")).unwrap()).unwrap()
}

fn floats(v: &serde_json::Value) -> Vec<f64> {
    v.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect()
}

fn rel_frobenius(ours: &DMatrix<f64>, reference: &DMatrix<f64>) -> f64 {
    assert_eq!(ours.shape(), reference.shape());
    (ours - reference).norm() / reference.norm()
}

fn load(rotor: &str) -> rotor_core::Rotor {
    rotor_file::load(&data(rotor, "rotor.toml")).unwrap()
}

#[test]
fn matrices_equal_ross() {
    for rotor in ["ross-example", "uniform-beam"] {
        let m = assemble(&load(rotor));
        let checks = [("M.npy", &m.mass), ("K.npy", &m.shaft_stiffness), ("G.npy", &m.gyroscopic)];
        for (file, ours) in checks {
            let e = rel_frobenius(ours, &npy(rotor, file));
            assert!(e <= 1e-9, "{rotor} {file}: relative Frobenius error {e:e}");
        }
    }
    let m = assemble(&load("ross-example"));
    for (file, ours) in [("K_supported.npy", &m.stiffness), ("C_supported.npy", &m.damping)] {
        let e = rel_frobenius(ours, &npy("ross-example", file));
        assert!(e <= 1e-9, "ross-example {file}: relative Frobenius error {e:e}");
    }
}

#[test]
fn mass_and_nodes_equal_ross() {
    for rotor in ["ross-example", "uniform-beam"] {
        let r = load(rotor);
        let reference = json(rotor);
        let mass = reference["total_mass_kg"].as_f64().unwrap();
        assert!((r.total_mass() - mass).abs() <= 1e-12 * mass);
        for (z, zr) in r.node_positions().iter().zip(floats(&reference["node_positions_m"])) {
            assert!((z - zr).abs() <= 1e-12);
        }
    }
}

fn assert_pairs_match(ours: &[f64], reference: &[f64], tol: f64, what: &str) {
    assert!(ours.len() >= 2 * reference.len(), "{what}: {} modes for {} pairs", ours.len(), reference.len());
    for (i, f_ref) in reference.iter().enumerate() {
        for f in &ours[2 * i..2 * i + 2] {
            assert!((f - f_ref).abs() <= tol * f_ref, "{what} pair {i}: {f} vs ROSS {f_ref}");
        }
    }
}

#[test]
fn undamped_frequencies_equal_ross() {
    for rotor in ["ross-example", "uniform-beam"] {
        let mats = assemble(&load(rotor));
        let reference = json(rotor);
        let free = modal::undamped(&mats, false, 16).unwrap();
        assert_eq!(free.rigid_body_hz.len(), 4, "{rotor}: rigid-body modes {:?}", free.rigid_body_hz);
        assert_pairs_match(&free.frequencies_hz, &floats(&reference["free_free_undamped_hz"]), 1e-6, rotor);
    }
    let mats = assemble(&load("ross-example"));
    let supported = modal::undamped(&mats, true, 16).unwrap();
    assert!(supported.rigid_body_hz.is_empty());
    assert_pairs_match(&supported.frequencies_hz, &floats(&json("ross-example")["supported_undamped_hz"]), 1e-6, "supported");
}

#[test]
fn campbell_equals_ross() {
    let mats = assemble(&load("ross-example"));
    let c = &json("ross-example")["campbell"];
    let speeds_hz = floats(&c["speeds_hz"]);
    let speeds: Vec<f64> = speeds_hz.iter().map(|s| s * 2.0 * std::f64::consts::PI).collect();
    let results = modal::campbell(&mats, &speeds, 8).unwrap();
    for (s, result) in results.iter().enumerate() {
        let fwd_ref = floats(&c["forward_hz"][s]);
        let bwd_ref = floats(&c["backward_hz"][s]);
        let zf_ref = floats(&c["damping_ratio_forward"][s]);
        let zb_ref = floats(&c["damping_ratio_backward"][s]);
        assert_eq!(result.modes.len(), 8);
        if speeds_hz[s] == 0.0 {
            assert!(result.modes.iter().all(|m| m.whirl == Whirl::None));
            let f: Vec<f64> = result.modes.iter().map(|m| m.damped_frequency_hz).collect();
            assert_pairs_match(&f, &fwd_ref, 1e-5, "campbell 0 Hz");
            for (i, m) in result.modes.iter().enumerate() {
                assert!((m.damping_ratio - zf_ref[i / 2]).abs() <= 1e-5);
            }
            continue;
        }
        let pick = |w: Whirl| result.modes.iter().filter(|m| m.whirl == w).collect::<Vec<_>>();
        let (fwd, bwd) = (pick(Whirl::Forward), pick(Whirl::Backward));
        assert_eq!((fwd.len(), bwd.len()), (4, 4), "at {} Hz", speeds_hz[s]);
        for i in 0..4 {
            assert!((fwd[i].damped_frequency_hz - fwd_ref[i]).abs() <= 1e-5 * fwd_ref[i], "fwd {i} at {} Hz: {} vs {}", speeds_hz[s], fwd[i].damped_frequency_hz, fwd_ref[i]);
            assert!((bwd[i].damped_frequency_hz - bwd_ref[i]).abs() <= 1e-5 * bwd_ref[i], "bwd {i} at {} Hz: {} vs {}", speeds_hz[s], bwd[i].damped_frequency_hz, bwd_ref[i]);
            assert!((fwd[i].damping_ratio - zf_ref[i]).abs() <= 1e-5);
            assert!((bwd[i].damping_ratio - zb_ref[i]).abs() <= 1e-5);
        }
    }
}

#[test]
fn free_rotor_has_eight_rigid_body_eigenvalues_at_any_speed() {
    // Four rigid-body DoFs, two state-space eigenvalues each; when spinning, the tilt pair turns
    // into the free precession λ = ±i Ω I_p / I_d of the rigid rotor.
    let mats = assemble(&load("uniform-beam"));
    for speed_hz in [0.0, 100.0] {
        let r = modal::damped(&mats, speed_hz * 2.0 * std::f64::consts::PI, 8).unwrap();
        assert_eq!(r.rigid_body.len(), 8, "at {speed_hz} Hz: {:?}", r.rigid_body.iter().map(|m| m.frequency_hz).collect::<Vec<_>>());
    }
    // Uniform solid beam: I_p / I_d = (m r²/2) / (m (3 r² + L²)/12).
    let (r2, l) = (0.025f64.powi(2), 1.0f64);
    let ratio = (r2 / 2.0) / ((3.0 * r2 + l * l) / 12.0);
    let r = modal::damped(&mats, 100.0 * 2.0 * std::f64::consts::PI, 8).unwrap();
    let fastest = r.rigid_body.iter().map(|m| m.frequency_hz).fold(0.0, f64::max);
    assert!((fastest - 100.0 * ratio).abs() < 1e-6 * 100.0 * ratio, "precession {fastest} Hz vs {} Hz", 100.0 * ratio);
}
