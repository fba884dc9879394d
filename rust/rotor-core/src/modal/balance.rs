//! Diagonal balancing of a general matrix before its eigen-decomposition.
//!
//! The state matrix of a rotor mixes translations and rotations, displacements and velocities,
//! so its rows and columns differ in scale by many orders of magnitude (ω up to 1e6 rad/s).
//! An unbalanced QR iteration then loses accuracy on the small eigenvalues that matter.
//! LAPACK's `dgeev` balances first (`dgebal`); faer does not, so we do it here with the
//! classic Parlett–Reinsch iteration (powers of two, so the scaling is exact): find D such
//! that D⁻¹ A D has comparable row and column norms. Eigenvalues are unchanged; eigenvectors
//! of A are D times those of the balanced matrix.

use nalgebra::DMatrix;

/// Balances `a` in place; returns the diagonal D (a ← D⁻¹ A D).
pub fn balance(a: &mut DMatrix<f64>) -> Vec<f64> {
    const RADIX: f64 = 2.0;
    let n = a.nrows();
    let mut d = vec![1.0; n];
    let mut converged = false;
    let mut sweeps = 0;
    while !converged && sweeps < 100 {
        converged = true;
        sweeps += 1;
        for i in 0..n {
            let mut c = 0.0;
            let mut r = 0.0;
            for j in 0..n {
                if j != i {
                    c += a[(j, i)].abs();
                    r += a[(i, j)].abs();
                }
            }
            if c == 0.0 || r == 0.0 {
                continue;
            }
            let s = c + r;
            let mut f = 1.0;
            let mut g = r / RADIX;
            while c < g {
                f *= RADIX;
                c *= RADIX * RADIX;
            }
            g = r * RADIX;
            while c > g {
                f /= RADIX;
                c /= RADIX * RADIX;
            }
            if (c + r) / f < 0.95 * s {
                converged = false;
                d[i] *= f;
                for j in 0..n {
                    a[(i, j)] /= f;
                }
                for j in 0..n {
                    a[(j, i)] *= f;
                }
            }
        }
    }
    d
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn balancing_keeps_eigenvalues() {
        let a = DMatrix::from_row_slice(3, 3, &[1.0, 1e6, 0.0, 1e-6, 2.0, 1e4, 0.0, 1e-4, 3.0]);
        let mut b = a.clone();
        let d = balance(&mut b);
        // b = D⁻¹ A D entry by entry, and its row/column norms are now comparable.
        for i in 0..3 {
            for j in 0..3 {
                assert!((b[(i, j)] - a[(i, j)] * d[j] / d[i]).abs() <= 1e-12 * a[(i, j)].abs().max(1.0));
            }
        }
        assert!(b.abs().max() < 1e3, "{b}");
        let (ea, eb) = (a.complex_eigenvalues(), b.complex_eigenvalues());
        let (mut sa, mut sb): (Vec<f64>, Vec<f64>) = (ea.iter().map(|z| z.re).collect(), eb.iter().map(|z| z.re).collect());
        sa.sort_by(f64::total_cmp);
        sb.sort_by(f64::total_cmp);
        for (x, y) in sa.iter().zip(&sb) {
            assert!((x - y).abs() < 1e-9 * x.abs().max(1.0));
        }
    }
}
