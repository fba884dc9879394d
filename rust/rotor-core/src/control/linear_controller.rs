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
use nalgebra::{DMatrix, DVector, DVectorView};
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

#[derive(Debug, Clone)]
pub struct LinearController {
    gains: Arc<Gains>,
    state: DVector<f64>,
    initial: DVector<f64>,
    /// Products of the last `output_into` / `update_from` (not part of the controller's value).
    scratch: Scratch,
}

/// Buffers of the products, so that a control period allocates nothing: C x and D y (m), A x,
/// B_y y and B_u (sat(u) − u₀) (n), sat(u) − u₀ (m).
#[derive(Debug, Clone)]
struct Scratch {
    cx: DVector<f64>,
    dy: DVector<f64>,
    ax: DVector<f64>,
    by: DVector<f64>,
    bu: DVector<f64>,
    du: DVector<f64>,
}

impl Scratch {
    fn new(n: usize, m: usize) -> Self {
        let z = DVector::zeros;
        Self { cx: z(m), dy: z(m), ax: z(n), by: z(n), bu: z(n), du: z(m) }
    }
}

/// Equal gains and states (the scratch buffers are not compared).
impl PartialEq for LinearController {
    fn eq(&self, other: &Self) -> bool {
        self.gains == other.gains && self.state == other.state && self.initial == other.initial
    }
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
        Ok(Self { gains: Arc::new(Gains { a, b_y, b_u, c, d, offset }), state: initial.clone(), initial, scratch: Scratch::new(n, m) })
    }

    /// Number of sensor inputs p and current outputs m.
    pub fn dimensions(&self) -> (usize, usize) {
        (self.gains.b_y.ncols(), self.gains.c.nrows())
    }

    /// Commanded currents for the measurement y (before saturation).
    pub fn output(&mut self, y: &[f64]) -> DVector<f64> {
        let mut u = DVector::zeros(self.gains.c.nrows());
        self.output_into(y, u.as_mut_slice());
        u
    }

    /// [`LinearController::output`] into `u` (m values), without allocating: u = (C x + D y) + u₀,
    /// each product by nalgebra's `gemv` — the routine `&C * &x` uses for a vector — so the
    /// result is bit for bit the allocating expression's.
    pub fn output_into(&mut self, y: &[f64], u: &mut [f64]) {
        self.output_products(y);
        let (s, g) = (&self.scratch, &*self.gains);
        for (k, out) in u.iter_mut().enumerate() {
            *out = s.cx[k] + s.dy[k] + g.offset[k];
        }
    }

    /// u ← u + (C x + D y + u₀): a residual command plus the controller's (as `*u += output`).
    pub fn add_output_to(&mut self, y: &[f64], u: &mut [f64]) {
        self.output_products(y);
        let (s, g) = (&self.scratch, &*self.gains);
        for (k, out) in u.iter_mut().enumerate() {
            *out += s.cx[k] + s.dy[k] + g.offset[k];
        }
    }

    /// C x and D y into the scratch buffers.
    fn output_products(&mut self, y: &[f64]) {
        let g = &*self.gains;
        let s = &mut self.scratch;
        s.cx.gemv(1.0, &g.c, &self.state, 0.0);
        s.dy.gemv(1.0, &g.d, &DVectorView::from_slice(y, y.len()), 0.0);
    }

    /// Advances the state with the measurement and the currents actually applied:
    /// x ← (A x + B_y y) + B_u (sat(u) − u₀), without allocating (as [`Self::output_into`]).
    pub fn update_from(&mut self, y: &[f64], applied: &[f64]) {
        let g = &*self.gains;
        let s = &mut self.scratch;
        for (k, d) in s.du.iter_mut().enumerate() {
            *d = applied[k] - g.offset[k];
        }
        s.ax.gemv(1.0, &g.a, &self.state, 0.0);
        s.by.gemv(1.0, &g.b_y, &DVectorView::from_slice(y, y.len()), 0.0);
        s.bu.gemv(1.0, &g.b_u, &s.du, 0.0);
        for (k, x) in self.state.iter_mut().enumerate() {
            *x = s.ax[k] + s.by[k] + s.bu[k];
        }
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The allocation-free products are bit for bit the matrix expressions they replace
    /// (`&C * &x + &D * y + &u0` and `&A * &x + &B_y * y + &B_u * (sat(u) − u0)`), over several
    /// periods of a controller with more states than inputs.
    #[test]
    fn buffered_products_equal_the_matrix_expressions_bitwise() {
        let (n, m) = (11, 6);
        let value = |i: usize, j: usize, salt: f64| ((i * 31 + j * 17) as f64 * 0.618 + salt).sin() * 10f64.powi((i + j) as i32 % 5 - 2);
        let a = DMatrix::from_fn(n, n, |i, j| value(i, j, 0.1) * 0.3);
        let b_y = DMatrix::from_fn(n, m, |i, j| value(i, j, 0.2));
        let b_u = DMatrix::from_fn(n, m, |i, j| value(i, j, 0.3));
        let c = DMatrix::from_fn(m, n, |i, j| value(i, j, 0.4));
        let d = DMatrix::from_fn(m, m, |i, j| value(i, j, 0.5));
        let u0 = DVector::from_fn(m, |i, _| value(i, 0, 0.6));
        let x0 = DVector::from_fn(n, |i, _| value(i, 1, 0.7));
        let mut ctrl = LinearController::new(a.clone(), b_y.clone(), b_u.clone(), c.clone(), d.clone(), u0.clone(), x0.clone()).unwrap();
        let mut x = x0;
        for period in 0..5 {
            let y = DVector::from_fn(m, |i, _| value(i, period, 0.8) * 1e-5);
            let expected_u = &c * &x + &d * &y + &u0;
            let u = ctrl.output(y.as_slice());
            assert_eq!(u.iter().map(|v| v.to_bits()).collect::<Vec<_>>(), expected_u.iter().map(|v| v.to_bits()).collect::<Vec<_>>());
            let mut residual = vec![0.25; m];
            ctrl.add_output_to(y.as_slice(), &mut residual);
            for (r, e) in residual.iter().zip(expected_u.iter()) {
                assert_eq!(r.to_bits(), (0.25 + e).to_bits());
            }
            let applied = expected_u.map(|v| v.clamp(-0.5, 0.5));
            x = &a * &x + &b_y * &y + &b_u * (&applied - &u0);
            ctrl.update_from(y.as_slice(), applied.as_slice());
            assert_eq!(ctrl.state().iter().map(|v| v.to_bits()).collect::<Vec<_>>(), x.iter().map(|v| v.to_bits()).collect::<Vec<_>>(), "period {period}");
        }
    }
}
