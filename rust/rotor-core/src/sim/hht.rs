//! HHT-α time stepping (Hilber, Hughes & Taylor 1977) of
//! M q̈ + D q̇ + K q = f_ext(t) + Pₙᵀ F(Pₙ q, Pₙ q̇), with the nonlinear local forces F (TDB
//! contact, bias-flux AMBs) solved by Newton iteration on the *local* DoFs only.
//!
//! Scheme (α ∈ [−1/3, 0], β = (1 − α)²/4, γ = (1 − 2α)/2; unconditionally stable, second order,
//! numerical damping of the highest modes for α < 0 — the full model's element modes above
//! 100 kHz make explicit methods useless):
//!
//!   M a₁ + (1 + α)(D v₁ + K q₁ − f₁) − α (D v₀ + K q₀ − f₀) = 0,
//!   q₁ = q̃ + β h² a₁,  v₁ = ṽ + γ h a₁,  q̃ = q₀ + h v₀ + (½ − β) h² a₀,  ṽ = v₀ + (1 − γ) h a₀.
//!
//! Eliminating a₁ and v₁ gives S q₁ = r + (1 + α) Pₙᵀ F with the constant iteration matrix
//! S = M/(βh²) + (1 + α)(γ/(βh)) D + (1 + α) K, factorised once per step size (cached).
//! Static condensation onto the n_nl local DoFs: q₁ = q⁰ + (1 + α) Z F, Z = S⁻¹ Pₙᵀ, so the
//! Newton iteration solves only u = u⁰ + (1 + α) W F(u, w(u)), W = Pₙ Z (n_nl × n_nl), with
//! w(u) = Pₙ ṽ + (γ/(βh)) (u − Pₙ q̃). It is exact Newton (no frozen tangent) at the cost of
//! an n_nl × n_nl solve per iteration; one n × n mat-vec per step does the rest.
//!
//! Local error estimate (Zienkiewicz & Xie 1991): e = (β − 1/6) h² (a₁ − a₀).

use crate::error::RotorError;
use nalgebra::{DMatrix, DVector};
use std::collections::HashMap;

/// Forces acting at the local DoFs, supplied by the simulation.
pub trait LocalForces {
    /// Number of local DoFs with state-dependent forces (the first rows of Pₙ).
    fn n_nonlinear(&self) -> usize;
    /// State-dependent forces F at the nonlinear local DoFs from their displacements u and
    /// velocities w (all slices of length `n_nonlinear`).
    fn nonlinear(&self, u: &[f64], w: &[f64], f: &mut [f64]);
}

/// Integrator parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HhtParams {
    /// HHT α in [−1/3, 0]; 0 is the trapezoidal rule (no numerical damping).
    pub alpha: f64,
    /// Newton tolerance on the local displacements (m).
    pub newton_tolerance: f64,
    pub max_newton_iterations: usize,
}

impl Default for HhtParams {
    fn default() -> Self {
        Self { alpha: -0.05, newton_tolerance: 1e-13, max_newton_iterations: 40 }
    }
}

struct StepMatrices {
    s_inv: DMatrix<f64>,
    z: DMatrix<f64>,
    w: DMatrix<f64>,
}

/// State (q, v, a) plus the HHT memory term D v + K q − f of the last step.
#[derive(Debug, Clone, PartialEq)]
pub struct HhtState {
    pub q: DVector<f64>,
    pub v: DVector<f64>,
    pub a: DVector<f64>,
    memory: DVector<f64>,
    /// Nonlinear local forces at this state.
    pub nonlinear_forces: Vec<f64>,
}

/// Result of one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepReport {
    pub newton_iterations: usize,
    /// Zienkiewicz–Xie error estimate, max over the local DoFs (m).
    pub local_error: f64,
}

pub struct Hht {
    params: HhtParams,
    beta: f64,
    gamma: f64,
    mass: DMatrix<f64>,
    damping: DMatrix<f64>,
    stiffness: DMatrix<f64>,
    /// Rows of P for the nonlinear DoFs (n_nl × n).
    pn: DMatrix<f64>,
    /// P for all local DoFs (error estimate).
    p: DMatrix<f64>,
    mass_inv: DMatrix<f64>,
    cache: HashMap<u64, StepMatrices>,
}

impl Hht {
    /// `pn`: rows of P of the nonlinear local DoFs; `p`: all local DoFs.
    pub fn new(
        params: HhtParams,
        mass: DMatrix<f64>,
        damping: DMatrix<f64>,
        stiffness: DMatrix<f64>,
        pn: DMatrix<f64>,
        p: DMatrix<f64>,
    ) -> Result<Self, RotorError> {
        if !(-1.0 / 3.0..=0.0).contains(&params.alpha) {
            return Err(RotorError::InvalidArgument {
                name: "hht_alpha",
                expected: "a value in [-1/3, 0]".into(),
                got: params.alpha.to_string(),
            });
        }
        let mass_inv = mass.clone().cholesky().map(|c| c.inverse()).ok_or_else(|| RotorError::Numerical {
            what: "time integration",
            detail: "mass matrix is not positive definite".into(),
        })?;
        Ok(Self {
            beta: (1.0 - params.alpha).powi(2) / 4.0,
            gamma: (1.0 - 2.0 * params.alpha) / 2.0,
            params,
            mass,
            damping,
            stiffness,
            pn,
            p,
            mass_inv,
            cache: HashMap::new(),
        })
    }

    /// Replaces the stiffness (e.g. AMB negative stiffness switched off by a fault).
    pub fn set_stiffness(&mut self, stiffness: DMatrix<f64>) {
        self.stiffness = stiffness;
        self.cache.clear();
    }

    pub fn stiffness(&self) -> &DMatrix<f64> {
        &self.stiffness
    }

    pub fn damping(&self) -> &DMatrix<f64> {
        &self.damping
    }

    /// Consistent initial state: a₀ = M⁻¹ (f − D v − K q − ...) with the nonlinear forces at (q, v).
    pub fn initial_state(&self, q: DVector<f64>, v: DVector<f64>, f_ext: &DVector<f64>, forces: &dyn LocalForces) -> HhtState {
        let nl = self.nonlinear_at(&q, &v, forces);
        let f = f_ext + self.pn.transpose() * DVector::from_column_slice(&nl);
        let memory = &self.damping * &v + &self.stiffness * &q - &f;
        let a = &self.mass_inv * (-&memory);
        HhtState { q, v, a, memory, nonlinear_forces: nl }
    }

    fn nonlinear_at(&self, q: &DVector<f64>, v: &DVector<f64>, forces: &dyn LocalForces) -> Vec<f64> {
        let u = &self.pn * q;
        let w = &self.pn * v;
        let mut f = vec![0.0; self.pn.nrows()];
        forces.nonlinear(u.as_slice(), w.as_slice(), &mut f);
        f
    }

    fn ensure_matrices(&mut self, h: f64) {
        let key = h.to_bits();
        if !self.cache.contains_key(&key) {
            let c = 1.0 + self.params.alpha;
            let s = &self.mass / (self.beta * h * h) + &self.damping * (c * self.gamma / (self.beta * h)) + &self.stiffness * c;
            let s_inv = s.lu().try_inverse().expect("HHT iteration matrix is non-singular (M/(βh²) dominates)");
            let z = &s_inv * self.pn.transpose();
            let w = &self.pn * &z;
            self.cache.insert(key, StepMatrices { s_inv, z, w });
        }
    }

    /// Advances `state` by h with external (state-independent) generalised force `f_ext` at
    /// the end of the step. On error the state is unchanged.
    pub fn step(&mut self, state: &mut HhtState, h: f64, f_ext: &DVector<f64>, forces: &dyn LocalForces) -> Result<StepReport, RotorError> {
        let (alpha, beta, gamma) = (self.params.alpha, self.beta, self.gamma);
        let c = 1.0 + alpha;
        let kw = gamma / (beta * h);
        let q_pred = &state.q + &state.v * h + &state.a * ((0.5 - beta) * h * h);
        let v_pred = &state.v + &state.a * ((1.0 - gamma) * h);
        let rhs = &self.mass * &q_pred / (beta * h * h) - &self.damping * (&v_pred - &q_pred * kw) * c + f_ext * c
            + &state.memory * alpha;
        let (tol, max_it) = (self.params.newton_tolerance, self.params.max_newton_iterations);
        self.ensure_matrices(h);
        let mut jac = DMatrix::<f64>::zeros(self.pn.nrows(), self.pn.nrows());
        let pn = &self.pn;
        let u_pred = pn * &q_pred;
        let w_pred = pn * &v_pred;
        let m = &self.cache[&h.to_bits()];
        let q0 = &m.s_inv * rhs;
        let u0 = pn * &q0;
        let n_nl = u0.len();

        // Newton on g(u) = u − u⁰ − c W F(u, w(u)).
        let mut u = u0.clone();
        let mut f = vec![0.0; n_nl];
        let mut w = vec![0.0; n_nl];
        let mut iterations = 0;
        if n_nl > 0 {
            let velocities = |u: &DVector<f64>, w: &mut [f64]| {
                for i in 0..n_nl {
                    w[i] = w_pred[i] + kw * (u[i] - u_pred[i]);
                }
            };
            // Out of contact the forces vanish at the linear prediction u⁰, which then solves
            // g(u) = 0 exactly: skip the Jacobian.
            velocities(&u, &mut w);
            forces.nonlinear(u.as_slice(), &w, &mut f);
            let mut converged = f.iter().all(|&x| x == 0.0);
            let mut fp = vec![0.0; n_nl];
            let mut up = vec![0.0; n_nl];
            let mut wp = vec![0.0; n_nl];
            while !converged && iterations < max_it {
                iterations += 1;
                velocities(&u, &mut w);
                forces.nonlinear(u.as_slice(), &w, &mut f);
                let fv = DVector::from_column_slice(&f);
                let g = &u - &u0 - &m.w * &fv * c;
                // Jacobian dF/du + kw dF/dw by central-free forward differences.
                for j in 0..n_nl {
                    let du = 1e-9 * (1.0 + u[j].abs() * 1e3);
                    up.copy_from_slice(u.as_slice());
                    wp.copy_from_slice(&w);
                    up[j] += du;
                    wp[j] += kw * du;
                    forces.nonlinear(&up, &wp, &mut fp);
                    for i in 0..n_nl {
                        jac[(i, j)] = (fp[i] - f[i]) / du;
                    }
                }
                let jg = DMatrix::<f64>::identity(n_nl, n_nl) - &m.w * &jac * c;
                let delta = jg.lu().solve(&(-&g)).ok_or_else(|| RotorError::Numerical {
                    what: "time integration",
                    detail: "singular Newton matrix in the contact iteration".into(),
                })?;
                u += &delta;
                if !u.iter().all(|x| x.is_finite()) {
                    break;
                }
                if delta.amax() < tol {
                    converged = true;
                    break;
                }
            }
            velocities(&u, &mut w);
            forces.nonlinear(u.as_slice(), &w, &mut f);
            if !converged || !f.iter().all(|x| x.is_finite()) {
                return Err(RotorError::Numerical {
                    what: "time integration",
                    detail: format!("contact Newton iteration did not converge in {iterations} iterations (h = {h:e} s)"),
                });
            }
        }
        let fv = DVector::from_column_slice(&f);
        let q1 = q0 + &m.z * &fv * c;
        let a1 = (&q1 - &q_pred) / (beta * h * h);
        let v1 = v_pred + &a1 * (gamma * h);
        let error = (&self.p * (&a1 - &state.a)) * ((beta - 1.0 / 6.0) * h * h);
        let f_total = f_ext + self.pn.transpose() * &fv;
        let memory = &self.damping * &v1 + &self.stiffness * &q1 - f_total;
        if !(q1.iter().all(|x| x.is_finite()) && v1.iter().all(|x| x.is_finite())) {
            return Err(RotorError::Numerical { what: "time integration", detail: "non-finite state".into() });
        }
        *state = HhtState { q: q1, v: v1, a: a1, memory, nonlinear_forces: f };
        Ok(StepReport { newton_iterations: iterations, local_error: error.amax() })
    }
}

impl HhtState {
    /// A zero state of dimension n (replaced by [`Hht::initial_state`] before use).
    pub fn placeholder(n: usize) -> Self {
        Self { q: DVector::zeros(n), v: DVector::zeros(n), a: DVector::zeros(n), memory: DVector::zeros(n), nonlinear_forces: Vec::new() }
    }
}
