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
use super::shared_cache::{apportioned, SharedCache};
use std::collections::HashMap;
use std::sync::Arc;

/// Forces acting at the local DoFs, supplied by the simulation.
///
/// The nonlinear forces must be block-diagonal in consecutive pairs of DoFs: F[2k], F[2k+1]
/// depend only on u, w at 2k and 2k+1 (the x, y DoFs of one TDB or AMB node).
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

#[derive(Debug, Clone)]
struct StepMatrices {
    s_inv: DMatrix<f64>,
    z: DMatrix<f64>,
    w: DMatrix<f64>,
}

/// State (q, v, a) plus the HHT memory term D v + K q − f of the last step.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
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

/// Preallocated vectors of one step.
#[derive(Debug, Clone)]
struct Workspace {
    q_pred: DVector<f64>,
    v_pred: DVector<f64>,
    tmp: DVector<f64>,
    rhs: DVector<f64>,
    q1: DVector<f64>,
    a1: DVector<f64>,
    local_error: DVector<f64>,
    u_pred: DVector<f64>,
    w_pred: DVector<f64>,
    u0: DVector<f64>,
    u: DVector<f64>,
    w: DVector<f64>,
    f: DVector<f64>,
    g: DVector<f64>,
    up: DVector<f64>,
    wp: DVector<f64>,
    fp: DVector<f64>,
    jac: DMatrix<f64>,
}

impl Workspace {
    fn new(n: usize, n_local: usize, n_nl: usize) -> Self {
        let v = DVector::zeros;
        Self {
            q_pred: v(n), v_pred: v(n), tmp: v(n), rhs: v(n), q1: v(n), a1: v(n),
            local_error: v(n_local),
            u_pred: v(n_nl), w_pred: v(n_nl), u0: v(n_nl), u: v(n_nl), w: v(n_nl), f: v(n_nl), g: v(n_nl),
            up: v(n_nl), wp: v(n_nl), fp: v(n_nl),
            jac: DMatrix::zeros(n_nl, n_nl),
        }
    }
}

/// The speed- and fault-independent data of the integrator, shared read-only by every clone
/// (the environments of a batch hold one copy).
#[derive(Debug)]
struct HhtModel {
    params: HhtParams,
    beta: f64,
    gamma: f64,
    mass: DMatrix<f64>,
    /// Rows of P for the nonlinear DoFs (n_nl × n).
    pn: DMatrix<f64>,
    /// P for all local DoFs (error estimate, force jumps).
    p: DMatrix<f64>,
    mass_inv: DMatrix<f64>,
    /// M⁻¹ Pᵀ (n × n_local): acceleration per unit local force, for O(n·n_local) force jumps.
    mass_inv_p: DMatrix<f64>,
}

/// Key of shared step matrices: (h, damping key, stiffness key) as bits / caller keys.
type StepKey = (u64, u64, u64);

#[derive(Debug, Clone)]
pub struct Hht {
    model: Arc<HhtModel>,
    /// D = C + Ω G, shared by the instances at the same spin; `damping_key` identifies it.
    damping: Arc<DMatrix<f64>>,
    damping_key: u64,
    /// Shared between instances in the same fault mode; `stiffness_key` identifies it.
    stiffness: Arc<DMatrix<f64>>,
    stiffness_key: u64,
    /// Compute the local error estimate (adaptive stepping) in [`Hht::step`].
    estimate_error: bool,
    /// Step matrices of this instance's (h, D, K), looked up without locking.
    cache: HashMap<u64, Arc<StepMatrices>>,
    /// Step matrices shared by every clone of this integrator (e.g. the envs of a batch).
    shared_steps: Arc<SharedCache<StepKey, StepMatrices>>,
    work: Workspace,
}

impl Hht {
    /// `pn`: rows of P of the nonlinear local DoFs; `p`: all local DoFs. The keys identify the
    /// damping and stiffness values (equal key = equal matrix) for sharing step matrices.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        params: HhtParams,
        mass: DMatrix<f64>,
        damping: Arc<DMatrix<f64>>,
        damping_key: u64,
        stiffness: Arc<DMatrix<f64>>,
        stiffness_key: u64,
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
        let work = Workspace::new(mass.nrows(), p.nrows(), pn.nrows());
        let mass_inv_p = &mass_inv * p.transpose();
        let model = HhtModel {
            beta: (1.0 - params.alpha).powi(2) / 4.0,
            gamma: (1.0 - 2.0 * params.alpha) / 2.0,
            params,
            mass,
            pn,
            p,
            mass_inv,
            mass_inv_p,
        };
        Ok(Self {
            model: Arc::new(model),
            damping,
            damping_key,
            stiffness,
            stiffness_key,
            estimate_error: true,
            cache: HashMap::new(),
            shared_steps: Arc::default(),
            work,
        })
    }

    /// Whether [`Hht::step`] computes the local error estimate (default true; fixed-step
    /// callers that ignore it save an n_local × n product per step). Off, it reports 0.
    pub fn set_error_estimate(&mut self, on: bool) {
        self.estimate_error = on;
    }

    /// Replaces the damping (e.g. D = C + Ω G at a new spin speed); `key` identifies it.
    pub fn set_damping(&mut self, damping: Arc<DMatrix<f64>>, key: u64) {
        if key != self.damping_key {
            self.cache.clear();
        }
        self.damping = damping;
        self.damping_key = key;
    }

    /// Replaces the stiffness (e.g. AMB negative stiffness switched off by a fault).
    /// `key` identifies the stiffness (e.g. the fault mode).
    pub fn set_stiffness(&mut self, stiffness: Arc<DMatrix<f64>>, key: u64) {
        if key != self.stiffness_key {
            self.cache.clear();
        }
        self.stiffness = stiffness;
        self.stiffness_key = key;
    }

    pub fn stiffness(&self) -> &DMatrix<f64> {
        &self.stiffness
    }

    /// Heap bytes of this instance: its workspace, plus its share of the spin-dependent matrices
    /// (damping, step matrices) it holds with other instances at the same spin (payload divided
    /// by the number of holders).
    pub fn own_heap_bytes(&self) -> usize {
        let f = std::mem::size_of::<f64>();
        let cached: usize = self.cache.values().map(|m| apportioned((m.s_inv.len() + m.z.len() + m.w.len()) * f, Arc::strong_count(m))).sum();
        let w = &self.work;
        let vectors = [&w.q_pred, &w.v_pred, &w.tmp, &w.rhs, &w.q1, &w.a1, &w.local_error, &w.u_pred, &w.w_pred, &w.u0, &w.u, &w.w, &w.f, &w.g, &w.up, &w.wp, &w.fp];
        apportioned(self.damping.len() * f, Arc::strong_count(&self.damping)) + cached
            + (vectors.iter().map(|v| v.len()).sum::<usize>() + w.jac.len()) * f
    }

    /// Heap bytes of the shared model (M, Pₙ, P, M⁻¹, M⁻¹Pᵀ).
    pub fn shared_heap_bytes(&self) -> usize {
        let m = &self.model;
        (m.mass.len() + m.pn.len() + m.p.len() + m.mass_inv.len() + m.mass_inv_p.len()) * std::mem::size_of::<f64>()
    }

    pub fn damping(&self) -> &DMatrix<f64> {
        &self.damping
    }

    /// Consistent initial state: a₀ = M⁻¹ (f − D v − K q − ...) with the nonlinear forces at (q, v).
    pub fn initial_state(&self, q: DVector<f64>, v: DVector<f64>, f_ext: &DVector<f64>, forces: &dyn LocalForces) -> HhtState {
        let nl = self.nonlinear_at(&q, &v, forces);
        let f = f_ext + self.model.pn.transpose() * DVector::from_column_slice(&nl);
        let memory = &*self.damping * &v + &*self.stiffness * &q - &f;
        let a = &self.model.mass_inv * (-&memory);
        HhtState { q, v, a, memory, nonlinear_forces: nl }
    }

    /// A jump Δf of the state-independent local forces at the current time (a new zero-order
    /// hold): the memory term D v + K q − f loses Pᵀ Δf and the consistent acceleration gains
    /// M⁻¹ Pᵀ Δf — the same state [`Hht::initial_state`] would rebuild, without its n × n products.
    pub fn apply_local_force_jump(&self, state: &mut HhtState, delta_local: &DVector<f64>) {
        state.memory.gemv_tr(-1.0, &self.model.p, delta_local, 1.0);
        state.a.gemv(1.0, &self.model.mass_inv_p, delta_local, 1.0);
    }

    fn nonlinear_at(&self, q: &DVector<f64>, v: &DVector<f64>, forces: &dyn LocalForces) -> Vec<f64> {
        let u = &self.model.pn * q;
        let w = &self.model.pn * v;
        let mut f = vec![0.0; self.model.pn.nrows()];
        forces.nonlinear(u.as_slice(), w.as_slice(), &mut f);
        f
    }

    fn ensure_matrices(&mut self, h: f64) {
        let key = h.to_bits();
        if !self.cache.contains_key(&key) {
            let (m, damping, stiffness) = (&self.model, &self.damping, &self.stiffness);
            let shared = self.shared_steps.get_or_build((key, self.damping_key, self.stiffness_key), || {
                let c = 1.0 + m.params.alpha;
                let s = &m.mass / (m.beta * h * h) + &**damping * (c * m.gamma / (m.beta * h)) + &**stiffness * c;
                let s_inv = s.lu().try_inverse().expect("HHT iteration matrix is non-singular (M/(βh²) dominates)");
                let z = &s_inv * m.pn.transpose();
                let w = &m.pn * &z;
                StepMatrices { s_inv, z, w }
            });
            self.cache.insert(key, shared);
        }
    }


    /// Advances `state` by h to the end-of-step external force g + Pᵀ `f_local` (g the constant
    /// generalised load, e.g. gravity; `f_local` the state-independent local forces).
    /// Allocation-free apart from the n_nl × n_nl Newton matrices. On error the state is
    /// unchanged.
    pub fn step(
        &mut self,
        state: &mut HhtState,
        h: f64,
        constant: &DVector<f64>,
        f_local: &DVector<f64>,
        forces: &dyn LocalForces,
    ) -> Result<StepReport, RotorError> {
        step_kernel(self, state, h, constant, f_local, forces)
    }
}

/// The body of [`Hht::step`], compiled for AVX-512 and AVX2+FMA besides the baseline target and
/// dispatched at run time (the n × n mat-vecs vectorise 4–8 wide instead of 2). Only the
/// instruction selection differs: Rust never contracts or reassociates floating-point
/// operations, so every version computes the same bits.
#[multiversion::multiversion(targets("x86_64+avx512f+avx512vl+avx2+fma", "x86_64+avx2+fma"))]
fn step_kernel(
    this: &mut Hht,
    state: &mut HhtState,
    h: f64,
    constant: &DVector<f64>,
    f_local: &DVector<f64>,
    forces: &dyn LocalForces,
) -> Result<StepReport, RotorError> {
    this.ensure_matrices(h);
    let model = &*this.model;
    let (alpha, beta, gamma) = (model.params.alpha, model.beta, model.gamma);
    let c = 1.0 + alpha;
    let kw = gamma / (beta * h);
    let (tol, max_it) = (model.params.newton_tolerance, model.params.max_newton_iterations);
    let m = &this.cache[&h.to_bits()];
    let ws = &mut this.work;
    // Predictors q̃ = q + h v + (½ − β) h² a, ṽ = v + (1 − γ) h a.
    ws.q_pred.copy_from(&state.q);
    ws.q_pred.axpy(h, &state.v, 1.0);
    ws.q_pred.axpy((0.5 - beta) * h * h, &state.a, 1.0);
    ws.v_pred.copy_from(&state.v);
    ws.v_pred.axpy((1.0 - gamma) * h, &state.a, 1.0);
    // r = M q̃/(βh²) + c D (kw q̃ − ṽ) + c (g + Pᵀ f_local) + α (D v + K q − f)₀.
    ws.tmp.copy_from(&ws.v_pred);
    ws.tmp.axpy(kw, &ws.q_pred, -1.0);
    ws.rhs.gemv(1.0 / (beta * h * h), &model.mass, &ws.q_pred, 0.0);
    ws.rhs.gemv(c, &*this.damping, &ws.tmp, 1.0);
    ws.rhs.axpy(c, constant, 1.0);
    ws.rhs.gemv_tr(c, &model.p, f_local, 1.0);
    ws.rhs.axpy(alpha, &state.memory, 1.0);
    ws.q1.gemv(1.0, &m.s_inv, &ws.rhs, 0.0); // q⁰
    let n_nl = model.pn.nrows();
    let mut iterations = 0;
    if n_nl > 0 {
        ws.u_pred.gemv(1.0, &model.pn, &ws.q_pred, 0.0);
        ws.w_pred.gemv(1.0, &model.pn, &ws.v_pred, 0.0);
        ws.u0.gemv(1.0, &model.pn, &ws.q1, 0.0);
        ws.u.copy_from(&ws.u0);
        let velocities = |u: &DVector<f64>, u_pred: &DVector<f64>, w_pred: &DVector<f64>, w: &mut DVector<f64>| {
            w.copy_from(w_pred);
            w.axpy(kw, u, 1.0);
            w.axpy(-kw, u_pred, 1.0);
        };
        velocities(&ws.u, &ws.u_pred, &ws.w_pred, &mut ws.w);
        forces.nonlinear(ws.u.as_slice(), ws.w.as_slice(), ws.f.as_mut_slice());
        // Out of contact the forces vanish at the linear prediction u⁰, which then solves
        // g(u) = u − u⁰ − c W F(u, w(u)) = 0 exactly: no Jacobian needed.
        let mut converged = ws.f.iter().all(|&x| x == 0.0);
        while !converged && iterations < max_it {
            iterations += 1;
            // g(u), and the Jacobian I − c W (∂F/∂u + kw ∂F/∂w) by forward differences.
            ws.g.copy_from(&ws.u);
            ws.g.axpy(-1.0, &ws.u0, 1.0);
            ws.g.gemv(-c, &m.w, &ws.f, 1.0);
            // F is block-diagonal in pairs (see LocalForces), so perturbing every x DoF at
            // once and then every y DoF gives the whole Jacobian in two evaluations.
            ws.jac.fill(0.0);
            for parity in 0..2 {
                ws.up.copy_from(&ws.u);
                ws.wp.copy_from(&ws.w);
                for j in (parity..n_nl).step_by(2) {
                    let du = 1e-9 * (1.0 + ws.u[j].abs() * 1e3);
                    ws.up[j] += du;
                    ws.wp[j] += kw * du;
                }
                forces.nonlinear(ws.up.as_slice(), ws.wp.as_slice(), ws.fp.as_mut_slice());
                for j in (parity..n_nl).step_by(2) {
                    let du = ws.up[j] - ws.u[j];
                    let block = j - j % 2;
                    for i in block..(block + 2).min(n_nl) {
                        ws.jac[(i, j)] = (ws.fp[i] - ws.f[i]) / du;
                    }
                }
            }
            let mut jg = &m.w * &ws.jac * (-c);
            for i in 0..n_nl {
                jg[(i, i)] += 1.0;
            }
            let delta = jg.lu().solve(&(-&ws.g)).ok_or_else(|| RotorError::Numerical {
                what: "time integration",
                detail: "singular Newton matrix in the contact iteration".into(),
            })?;
            ws.u += &delta;
            velocities(&ws.u, &ws.u_pred, &ws.w_pred, &mut ws.w);
            forces.nonlinear(ws.u.as_slice(), ws.w.as_slice(), ws.f.as_mut_slice());
            if !ws.u.iter().all(|x| x.is_finite()) {
                break;
            }
            converged = delta.amax() < tol;
        }
        if !converged || !ws.f.iter().all(|x| x.is_finite()) {
            return Err(RotorError::Numerical {
                what: "time integration",
                detail: format!("contact Newton iteration did not converge in {iterations} iterations (h = {h:e} s)"),
            });
        }
        ws.q1.gemv(c, &m.z, &ws.f, 1.0); // q₁ = q⁰ + c Z F
    }
    // a₁ = (q₁ − q̃)/(βh²), v₁ = ṽ + γ h a₁.
    ws.a1.copy_from(&ws.q1);
    ws.a1.axpy(-1.0, &ws.q_pred, 1.0);
    ws.a1 /= beta * h * h;
    ws.v_pred.axpy(gamma * h, &ws.a1, 1.0); // now v₁
    if !(ws.q1.iter().all(|x| x.is_finite()) && ws.v_pred.iter().all(|x| x.is_finite())) {
        return Err(RotorError::Numerical { what: "time integration", detail: "non-finite state".into() });
    }
    // Zienkiewicz–Xie error estimate on the local DoFs.
    let local_error = if this.estimate_error {
        ws.tmp.copy_from(&ws.a1);
        ws.tmp.axpy(-1.0, &state.a, 1.0);
        ws.local_error.gemv((beta - 1.0 / 6.0) * h * h, &model.p, &ws.tmp, 0.0);
        ws.local_error.amax()
    } else {
        0.0
    };
    // The step satisfies M a₁ + c m₁ − α m₀ = 0 with m = D v + K q − f, so
    // m₁ = (α m₀ − M a₁)/c without two more n × n products.
    ws.tmp.gemv(-1.0 / c, &model.mass, &ws.a1, 0.0);
    ws.tmp.axpy(alpha / c, &state.memory, 1.0);
    std::mem::swap(&mut state.q, &mut ws.q1);
    std::mem::swap(&mut state.v, &mut ws.v_pred);
    std::mem::swap(&mut state.a, &mut ws.a1);
    std::mem::swap(&mut state.memory, &mut ws.tmp);
    state.nonlinear_forces.clear();
    state.nonlinear_forces.extend_from_slice(ws.f.as_slice());
    Ok(StepReport { newton_iterations: iterations, local_error })
}

impl HhtState {
/// A zero state of dimension n (replaced by [`Hht::initial_state`] before use).
pub fn placeholder(n: usize) -> Self {
    Self { q: DVector::zeros(n), v: DVector::zeros(n), a: DVector::zeros(n), memory: DVector::zeros(n), nonlinear_forces: Vec::new() }
}
}
