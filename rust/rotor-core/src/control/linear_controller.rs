//! A discrete linear controller from sensor signals to AMB currents, with the applied
//! (saturated) currents fed back into its state — the form of an observer-based LQR with
//! integral action and a Kalman observer (designed in Python with scipy, see
//! `rotor_gym/lqr.py`), and of any other linear compensator:
//!
//!   u_k   = C x_k + D y_k + u₀                       (commanded currents, A)
//!   x_k+1 = A x_k + B_y y_k + B_u (sat(u_k) − u₀)     (controller state)
//!
//! y are the sensor signals (m), u₀ the static (bias-carrying) currents about which the design
//! model is linearised. Feeding back sat(u) instead of u keeps the observer consistent with
//! the currents the amplifiers really deliver (no observer wind-up at saturation).

use crate::error::RotorError;
use nalgebra::{DMatrix, DVector};
use std::sync::Arc;

/// The controller's matrices, shared by its clones (e.g. the baselines of a batch of envs).
#[derive(Debug, PartialEq)]
struct Gains {
    a: DMatrix<f64>,
    b_y: DMatrix<f64>,
    b_u: DMatrix<f64>,
    c: DMatrix<f64>,
    d: DMatrix<f64>,
    offset: DVector<f64>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct LinearController {
    gains: Arc<Gains>,
    state: DVector<f64>,
    initial: DVector<f64>,
}

impl LinearController {
    /// Checks dimensions: A (n×n), B_y (n×p), B_u (n×m), C (m×n), D (m×p), u₀ (m), x₀ (n).
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        a: DMatrix<f64>,
        b_y: DMatrix<f64>,
        b_u: DMatrix<f64>,
        c: DMatrix<f64>,
        d: DMatrix<f64>,
        offset: DVector<f64>,
        initial: DVector<f64>,
    ) -> Result<Self, RotorError> {
        let n = a.nrows();
        let (m, p) = (c.nrows(), b_y.ncols());
        let checks = [
            ("A", a.shape(), (n, n)),
            ("B_y", b_y.shape(), (n, p)),
            ("B_u", b_u.shape(), (n, m)),
            ("C", c.shape(), (m, n)),
            ("D", d.shape(), (m, p)),
            ("u0", (offset.len(), 1), (m, 1)),
            ("x0", (initial.len(), 1), (n, 1)),
        ];
        for (name, got, expected) in checks {
            if got != expected {
                return Err(RotorError::InvalidArgument {
                    name: "controller",
                    expected: format!("{name} of shape {expected:?}"),
                    got: format!("{got:?}"),
                });
            }
        }
        let all = [&a, &b_y, &b_u, &c, &d];
        if all.iter().any(|x| x.iter().any(|v| !v.is_finite())) || offset.iter().chain(initial.iter()).any(|v| !v.is_finite()) {
            return Err(RotorError::InvalidArgument { name: "controller", expected: "finite matrices".into(), got: "NaN or inf entries".into() });
        }
        Ok(Self { gains: Arc::new(Gains { a, b_y, b_u, c, d, offset }), state: initial.clone(), initial })
    }

    /// Number of sensor inputs p and current outputs m.
    pub fn dimensions(&self) -> (usize, usize) {
        (self.gains.b_y.ncols(), self.gains.c.nrows())
    }

    /// Commanded currents for the measurement y (before saturation).
    pub fn output(&self, y: &DVector<f64>) -> DVector<f64> {
        let g = &*self.gains;
        &g.c * &self.state + &g.d * y + &g.offset
    }

    /// Advances the state with the measurement and the currents actually applied.
    pub fn update(&mut self, y: &DVector<f64>, applied: &DVector<f64>) {
        let g = &*self.gains;
        let x = &g.a * &self.state + &g.b_y * y + &g.b_u * (applied - &g.offset);
        self.state = x;
    }

    /// Heap bytes of this instance's own state, and of the gains it shares with its clones.
    pub fn heap_bytes(&self) -> (usize, usize) {
        let g = &*self.gains;
        let f = std::mem::size_of::<f64>();
        ((self.state.len() + self.initial.len()) * f, (g.a.len() + g.b_y.len() + g.b_u.len() + g.c.len() + g.d.len() + g.offset.len()) * f)
    }

    /// Back to the initial state.
    pub fn reset(&mut self) {
        self.state = self.initial.clone();
    }

    pub fn state(&self) -> &DVector<f64> {
        &self.state
    }

    /// Sets the state (e.g. from a snapshot); it must have the controller's dimension.
    pub fn set_state(&mut self, x: &[f64]) -> Result<(), RotorError> {
        if x.len() != self.state.len() {
            return Err(RotorError::InvalidArgument { name: "controller state", expected: format!("{} values", self.state.len()), got: format!("{}", x.len()) });
        }
        self.state.copy_from_slice(x);
        Ok(())
    }
}
