//! Modal analysis: undamped natural frequencies (generalised symmetric eigenproblem) and damped
//! gyroscopic modes at a spin speed (first-order state-space eigenproblem), Campbell diagrams.
//!
//! Rigid-body modes (|λ| at round-off level) and overdamped modes (real λ) are reported apart
//! from the oscillating modes.

pub(crate) mod balance;
mod banded;
mod campbell;
mod damped;
pub(crate) mod eigen;
mod krylov;
mod schur;
mod shift_invert;
mod undamped;
mod whirl;

pub use campbell::campbell;
pub use damped::{damped, damped_with, DampedMode, Method, ModalResult, KRYLOV_MIN_STATE_DIM};
pub use undamped::{undamped, UndampedModes};
pub use whirl::Whirl;

use nalgebra::DMatrix;

/// Eigenvalues ω² below `RIGID_BODY_RELATIVE × max(K_ii / M_ii)` count as rigid-body modes.
///
/// Round-off puts the computed ω² of a free rotor's rigid-body modes at about ε·λ_max
/// (≈ 1e-16·λ_max), and defective zero eigenvalues of the state-space matrix at about
/// √(ε λ_max); 1e-12 leaves four orders of magnitude of margin above both while staying far
/// below any elastic or support mode (for the presets: below 1 Hz).
pub const RIGID_BODY_RELATIVE: f64 = 1e-12;

/// Scale of the largest eigenvalue ω² of (K, M): max over DoFs of K_ii / M_ii (rad²/s²).
pub(crate) fn stiffness_mass_scale(k: &DMatrix<f64>, m: &DMatrix<f64>) -> f64 {
    (0..k.nrows())
        .map(|i| k[(i, i)].abs() / m[(i, i)].abs().max(f64::MIN_POSITIVE))
        .fold(0.0, f64::max)
}

/// Converts nalgebra → faer (copy). Also switches faer to sequential kernels once: its default
/// uses rayon's global pool, which deadlocks in a `fork`ed child (SubprocVecEnv) and would
/// nest inside our own parallel loops (Campbell speeds, batches) anyway.
pub(crate) fn to_faer(a: &DMatrix<f64>) -> faer::Mat<f64> {
    faer_sequential();
    faer::Mat::from_fn(a.nrows(), a.ncols(), |i, j| a[(i, j)])
}

/// Switches faer to sequential kernels (once; see [`to_faer`]).
pub(crate) fn faer_sequential() {
    static SEQUENTIAL: std::sync::Once = std::sync::Once::new();
    SEQUENTIAL.call_once(|| faer::set_global_parallelism(faer::Par::Seq));
}
