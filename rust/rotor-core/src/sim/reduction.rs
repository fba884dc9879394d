//! Craig–Bampton reduction (Craig & Bampton 1968): the physical local DoFs (x, y at the TDB,
//! AMB, sensor and unbalance nodes) are kept as boundary DoFs; the rest of the rotor is
//! represented by its static constraint modes plus the lowest fixed-interface modes:
//!
//! q_full = T [u_B; η],  T = [[I, 0], [Ψ, Φ]],  Ψ = −K_II⁻¹ K_IB,  K_II Φ = M_II Φ Ω²,
//!
//! The constraint modes make the reduced model exact for any static load applied at the
//! boundary (AMB, TDB and unbalance forces); the fixed-interface modes (mass-normalised)
//! carry the inertia of the interior, including the static response to gravity in the limit
//! of many modes. Contact and AMB forces act on the physical boundary DoFs directly.
//! Chosen over modal truncation with residual correction because it is exact for boundary
//! loads by construction and keeps the TDB displacements as states; the convergence study
//! (`docs/convergence.md`) picks the number of interior modes.

use crate::error::RotorError;
use crate::fe::GlobalMatrices;
use crate::modal::to_faer;
use nalgebra::DMatrix;

/// Transformation T (n_full × (n_boundary + modes)); the first columns are the boundary DoFs
/// in the order given.
pub fn craig_bampton(mats: &GlobalMatrices, boundary: &[usize], modes: usize) -> Result<DMatrix<f64>, RotorError> {
    let n = mats.mass.nrows();
    let interior: Vec<usize> = (0..n).filter(|i| !boundary.contains(i)).collect();
    let (nb, ni) = (boundary.len(), interior.len());
    let sub = |a: &DMatrix<f64>, rows: &[usize], cols: &[usize]| {
        DMatrix::from_fn(rows.len(), cols.len(), |i, j| a[(rows[i], cols[j])])
    };
    let k = &mats.stiffness;
    let k_ii = sub(k, &interior, &interior);
    let k_ib = sub(k, &interior, boundary);
    let m_ii = sub(&mats.mass, &interior, &interior);
    let chol_k = k_ii.clone().cholesky().ok_or_else(|| RotorError::Numerical {
        what: "Craig-Bampton reduction",
        detail: "interior stiffness K_II is singular: the boundary DoFs (TDB, AMB, sensor and unbalance nodes) do not \
                 fix the rotor's rigid-body motion; give the rotor [[tdb]]/[[amb]] entries at two or more nodes, or use the full model".into(),
    })?;
    let psi = -chol_k.solve(&k_ib);

    // Fixed-interface modes K_II φ = ω² M_II φ via Cholesky of K_II (largest 1/ω² first).
    let modes = modes.min(ni);
    let l = chol_k.l();
    let x = l.solve_lower_triangular(&m_ii).expect("non-singular");
    let mut a = l.solve_lower_triangular(&x.transpose()).expect("non-singular");
    a = (&a + a.transpose()) * 0.5;
    let eig = to_faer(&a)
        .self_adjoint_eigen(faer::Side::Lower)
        .map_err(|e| RotorError::Numerical { what: "Craig-Bampton reduction", detail: format!("{e:?}") })?;
    let (mu, y) = (eig.S().column_vector(), eig.U());
    let mut order: Vec<usize> = (0..ni).collect();
    order.sort_by(|&i, &j| mu[j].total_cmp(&mu[i]));
    let ysel = DMatrix::from_fn(ni, modes, |r, c| y[(r, order[c])]);
    let mut phi = l.transpose().solve_upper_triangular(&ysel).expect("non-singular");
    for c in 0..modes {
        let mm = (phi.column(c).transpose() * &m_ii * phi.column(c))[(0, 0)];
        phi.column_mut(c).scale_mut(1.0 / mm.sqrt());
    }

    let mut t = DMatrix::zeros(n, nb + modes);
    for (j, &b) in boundary.iter().enumerate() {
        t[(b, j)] = 1.0;
    }
    for (r, &i) in interior.iter().enumerate() {
        for j in 0..nb {
            t[(i, j)] = psi[(r, j)];
        }
        for c in 0..modes {
            t[(i, nb + c)] = phi[(r, c)];
        }
    }
    Ok(t)
}
