//! Exponential integration in modal coordinates of the reduced model with the TDB contact
//! solved on the contact DoFs only (issue 13, item 1): the contact-period integrator of
//! `integrator = "modal"`.
//!
//! **Model.** The reduced equation of motion with linear AMBs,
//!
//!   M q̈ + D q̇ + K q = g + Pₐᵀ k_i i + P_uᵀ f_u(t) + P_cᵀ F_c(P_c q, P_c q̇),
//!
//! (D = C + Ω G at the held speed, K with the AMB negative stiffness of the fault mode, i the
//! held currents, f_u the rotating unbalance force, F_c the TDB contact law at the n_c contact
//! DoFs) is written with a *shift* stiffness s at the contact DoFs moved from the force into
//! the linear part, K̃ = K + s P_cᵀ P_c and F̃(y) = F_c(y) + s u, so that the linear part has no
//! rigid-body (zero, defective) eigenvalues when the AMBs are off. It changes nothing in the
//! equations; s is chosen so that the supported rotor's rigid translation is at [`SHIFT_HZ`].
//! It is used only where K is singular (AMBs unpowered): s u is then held first-order over a
//! step like the contact force (an O(h²) error, 2e-6 of the motion at h = 10 µs), whereas with
//! the AMBs powered (s = 0) the motion out of contact is integrated exactly.
//!
//! With x = [q; q̇], ẋ = A x + b_c + B_u f_u(t) + B_c F̃(y), y = [u; w] = [P_c q; P_c q̇], and the
//! real block-diagonal eigen-decomposition A = T Λ T⁻¹ (Λ: 2 × 2 blocks [[σ, ω], [−ω, σ]] of the
//! pairs λ = σ ± iω with eigenvectors a ± ib as columns [a, b] of T; 1 × 1 blocks of real
//! eigenvalues), the modal coordinates ζ = T⁻¹ x − ζ_u(t) evolve as
//!
//!   ζ̇ = Λ ζ + β_c + T⁻¹ B_c F̃(y),  ζ_u(t) = Re(X m e Ω² e^{iθ(t)}),  (iΩ − Λ) X = T⁻¹ B_u [1; −i],
//!
//! ζ_u being the exact steady response to the unbalance (θ = Ω t + φ). Over a step of length h
//! with F̃ linear in time between its end values (first-order hold), exactly:
//!
//!   ζ₁ = e^{Λh} ζ₀ + h φ₁(Λh) β_c + h [φ₁(Λh) − φ₂(Λh)] β F̃₀ + h φ₂(Λh) β F̃₁,
//!
//! with φ₁(z) = (eᶻ − 1)/z, φ₂(z) = (eᶻ − 1 − z)/z² (the exponential-integrator functions;
//! Hochbruck & Ostermann 2010, "Exponential integrators", Acta Numerica 19, §2) and β = T⁻¹ B_c.
//! The end force F̃₁ = F̃(y₁) is implicit: y₁ = y_pred + W F̃₁ with W = H G₁ (2n_c × n_c),
//! H = [P_c 0; 0 P_c] T, so the Newton iteration runs on the n_c contact forces alone with the
//! n_c × n_c matrix I − (∂F̃/∂y) W. Out of contact F̃ = s u is linear and solved directly.
//!
//! The linear dynamics (all modes, the gyroscopic coupling, the AMB stiffness, gravity, the held
//! currents, the unbalance) are integrated exactly; the only approximation is the first-order
//! hold of the contact force over a step (second order in h, like HHT-α, but without its
//! numerical damping of the high modes and period error). Per step: one block rotation (6 n
//! FLOPs), one 2n × n_c product (the running prediction carries the last end force,
//! [`ModalStepper::predict_next`]) and one 2n_c × 2n output product (≈ 4 kFLOP for n = 52,
//! n_c = 6) against four n × n products of HHT (≈ 22 kFLOP); the contact Newton is a chord
//! iteration with an exact-Newton retry ([`ModalStepper::end_force`]).
//!
//! **Conditioning.** A is balanced before its eigen-decomposition (faer does not balance; without
//! it the fast modes' eigenvectors are inaccurate, a step-independent error of 2e-6 of the
//! motion found by the NumPy cross-check), and the basis is inverted in the velocity-scaled
//! state. T is refused (the caller falls back to HHT) when the scaled basis' condition number
//! exceeds [`MAX_CONDITION`] (a numerically defective eigenvalue) or a map is not finite.

use super::free_flight::FreeFlightModel;
use super::shared_cache::apportioned;
use crate::error::RotorError;
use nalgebra::{Complex, DMatrix, DVector};

/// Rigid translation frequency of the free rotor on the shift springs (Hz).
pub const SHIFT_HZ: f64 = 20.0;
/// Largest accepted condition number of the (scaled) modal basis T̂ (1-norm, ‖T̂‖ ‖T̂⁻¹‖).
pub const MAX_CONDITION: f64 = 1e8;

type C64 = Complex<f64>;

/// What the stepper needs of the model at one spin speed and fault mode.
pub struct ModalModel<'a> {
    /// The linear model (M, D = C + Ω G, K of the fault mode, gravity, the AMB force rows —
    /// none while unpowered —, the unbalance rows) with `p_tdb` as the contact rows (n_c × n);
    /// the clearances are not used.
    pub linear: FreeFlightModel<'a>,
    /// Shift stiffness s per contact DoF (N/m).
    pub shift: f64,
    /// Ω (rad/s) of the unbalance.
    pub spin: f64,
    /// Rows of P read out at the end of a period in modal coordinates (the sensors; n_s × n).
    pub sensor_rows: DMatrix<f64>,
}

/// The exact step map at one (Ω, fault mode, h): immutable, shared by the simulations at that
/// speed ([`super::shared_cache`]).
#[derive(Debug)]
pub struct ModalStepper {
    n: usize,
    n_c: usize,
    shift: f64,
    /// x = T ζ (2n × 2n) and its inverse.
    t: DMatrix<f64>,
    t_inv: DMatrix<f64>,
    /// Blocks of Λ: (first coordinate, pair?).
    blocks: Vec<(usize, bool)>,
    /// e^{Λh} per block: (e^{σh} cos ωh, e^{σh} sin ωh); (e^{λh}, 0) for a real eigenvalue.
    rotation: Vec<(f64, f64)>,
    /// h [φ₁ − φ₂] β and h φ₂ β (2n × n_c): weights of the start and end contact forces.
    g_start: DMatrix<f64>,
    g_end: DMatrix<f64>,
    /// e^{Λh} G_end + G_start: both weights of a force that ended one step and starts the next,
    /// so that the running prediction needs one 2n × n_c product per step.
    g_carry: DMatrix<f64>,
    /// h φ₁(Λh) T⁻¹ [0; M⁻¹ g, M⁻¹ Pₐᵀ k_i] (2n × (1 + m)): gravity and 1 A in each channel.
    g_const: DMatrix<f64>,
    /// H = [P_c 0; 0 P_c] T (2n_c × 2n).
    /// Hᵀ (2n × 2n_c; dot products of contiguous columns).
    out_t: DMatrix<f64>,
    /// W = H G_end (2n_c × n_c).
    w: DMatrix<f64>,
    /// (I − s W_u)⁻¹ s: the contact-free end force from the predicted displacements.
    free: DMatrix<f64>,
    /// X per unit unbalance force amplitude (2n), and H X (2n_c).
    unb_modal: Vec<C64>,
    unb_out: Vec<C64>,
    /// The eigenvalue of each block (for maps over other step lengths, [`super::modal_flight`]).
    lambdas: Vec<C64>,
    /// T⁻¹ [0; M⁻¹ g, M⁻¹ Pₐᵀ k_i] (2n × (1 + m)).
    beta_const: DMatrix<f64>,
    /// (P_s [I 0] T)ᵀ (2n × n_s) and P_s [I 0] X: the sensor displacements from ζ.
    sensor_t: DMatrix<f64>,
    unb_sensor: Vec<C64>,
}

/// ζ ← e^{Λh} ζ, block by block.
pub(crate) fn rotate(blocks: &[(usize, bool)], rotation: &[(f64, f64)], zeta: &mut DVector<f64>) {
    for (&(j, pair), &(c, s)) in blocks.iter().zip(rotation) {
        if pair {
            // ψ = ζ_j − i ζ_j+1 → (c + is) ψ.
            let (a, b) = (zeta[j], zeta[j + 1]);
            zeta[j] = c * a + s * b;
            zeta[j + 1] = c * b - s * a;
        } else {
            zeta[j] *= c;
        }
    }
}

/// Applies a complex scalar c to the block input (β_j, β_j+1) of every column of `src`, into
/// `out`: for a pair the complex coordinate ψ = ζ_j − i ζ_j+1 obeys ψ̇ = λ ψ + (β_j − i β_j+1).
pub(crate) fn apply_block(out: &mut DMatrix<f64>, src: &DMatrix<f64>, j: usize, pair: bool, c: C64) {
    for col in 0..src.ncols() {
        if pair {
            let v = c * C64::new(src[(j, col)], -src[(j + 1, col)]);
            out[(j, col)] = v.re;
            out[(j + 1, col)] = -v.im;
        } else {
            out[(j, col)] = (c * src[(j, col)]).re;
        }
    }
}

/// φ₁(z) = (eᶻ − 1)/z and φ₂(z) = (eᶻ − 1 − z)/z², by their Taylor series for small |z|.
pub(crate) fn phi12(z: C64) -> (C64, C64) {
    if z.norm() < 0.5 {
        // φ_k(z) = Σ_j z^j / (j + k)!: 20 terms give full precision for |z| < 0.5.
        let (mut p1, mut p2) = (C64::new(0.0, 0.0), C64::new(0.0, 0.0));
        let mut term = C64::new(1.0, 0.0); // z^j / (j + 1)!
        let mut fact2 = 2.0; // (j + 2)
        for j in 0..20 {
            p1 += term;
            p2 += term / fact2;
            term = term * z / (j as f64 + 2.0);
            fact2 = j as f64 + 3.0;
        }
        (p1, p2)
    } else {
        let e = z.exp();
        let one = C64::new(1.0, 0.0);
        ((e - one) / z, (e - one - z) / (z * z))
    }
}

impl ModalStepper {
    /// Builds the map for steps of length h; `None` if the eigenbasis is ill-conditioned.
    pub fn new(m: &ModalModel<'_>, h: f64) -> Result<Option<Self>, RotorError> {
        let l = &m.linear;
        let n = l.mass.nrows();
        let n_c = l.p_tdb.nrows();
        let dim = 2 * n;
        let Some(mass_inv) = l.mass.clone().cholesky().map(|c| c.inverse()) else {
            return Ok(None);
        };
        let pc = &l.p_tdb;
        let k_shift = l.stiffness + pc.transpose() * pc * m.shift;
        let mut a = DMatrix::zeros(dim, dim);
        a.view_mut((0, n), (n, n)).fill_with_identity();
        a.view_mut((n, 0), (n, n)).copy_from(&(-(&mass_inv * &k_shift)));
        a.view_mut((n, n), (n, n)).copy_from(&(-(&mass_inv * l.damping)));
        // Balanced first (faer does not, LAPACK's dgeev does): without it the eigenvectors of
        // the fast modes are inaccurate and T⁻¹ A T is not block-diagonal to working precision,
        // a systematic (step-independent) error of ~2e-6 of the motion (measured against the
        // NumPy/SciPy cross-check, rotor_gym/crosscheck.py).
        let mut balanced = a.clone();
        let scaling = crate::modal::balance::balance(&mut balanced);
        let (values, mut vectors) = crate::modal::eigen::eigen_real(crate::modal::to_faer(&balanced).as_ref(), "modal contact integrator")?;
        for (i, &d) in scaling.iter().enumerate() {
            for j in 0..dim {
                vectors[(i, j)] *= d;
            }
        }
        // Real block basis: columns [a, b] of each pair a ± ib (Im λ > 0 first), a for real λ.
        let mut t = DMatrix::zeros(dim, dim);
        let mut blocks = Vec::new();
        let mut lambdas = Vec::new();
        let mut j = 0;
        while j < dim {
            let lam = C64::new(values[j].re, values[j].im);
            if lam.im != 0.0 && j + 1 < dim {
                for i in 0..dim {
                    let v = vectors[(i, j)];
                    t[(i, j)] = v.re;
                    t[(i, j + 1)] = v.im;
                }
                blocks.push((j, true));
                lambdas.push(lam);
                j += 2;
            } else {
                for i in 0..dim {
                    t[(i, j)] = vectors[(i, j)].re;
                }
                blocks.push((j, false));
                lambdas.push(lam);
                j += 1;
            }
        }
        // Conditioning: the eigenvectors [φ; λφ] of modes from ~100 to ~1e5 rad/s make T badly
        // scaled (cond ≈ 2e6 for the paper rotor). In the scaled state x̂ = [q; q̇/ω_s] with
        // ω_s = √(|λ|_max |λ|_min) and unit-norm blocks (one factor for both columns of a pair,
        // which keeps its block [[σ, ω], [−ω, σ]]) it is ≈ 1e3; T and T⁻¹ are formed from the
        // scaled basis: T = S⁻¹ T̂, T⁻¹ = T̂⁻¹ S, S = diag(1, 1/ω_s).
        let magnitudes: Vec<f64> = lambdas.iter().map(|l| l.norm()).filter(|&m| m > 0.0).collect();
        let omega_s = match (magnitudes.iter().cloned().fold(f64::INFINITY, f64::min), magnitudes.iter().cloned().fold(0.0, f64::max)) {
            (lo, hi) if lo.is_finite() && hi > 0.0 => (lo * hi).sqrt(),
            _ => 1.0,
        };
        t.rows_mut(n, n).unscale_mut(omega_s);
        for &(j, pair) in &blocks {
            let cols = if pair { 2 } else { 1 };
            let s = t.columns(j, cols).norm();
            if s > 0.0 {
                t.columns_mut(j, cols).unscale_mut(s);
            }
        }
        let Some(mut t_inv) = t.clone().lu().try_inverse() else { return Ok(None) };
        let norm1 = |x: &DMatrix<f64>| x.column_iter().map(|c| c.iter().map(|v| v.abs()).sum::<f64>()).fold(0.0, f64::max);
        let condition = norm1(&t) * norm1(&t_inv);
        if !(condition.is_finite() && condition < MAX_CONDITION) {
            return Ok(None);
        }
        t.rows_mut(n, n).scale_mut(omega_s);
        t_inv.columns_mut(n, n).unscale_mut(omega_s);
        // Inputs in x-space: [0; M⁻¹ Bᵀ] for each input column.
        let x_input = |rows: &DMatrix<f64>| -> DMatrix<f64> {
            let mut b = DMatrix::zeros(dim, rows.nrows());
            b.view_mut((n, 0), (n, rows.nrows())).copy_from(&(&mass_inv * rows.transpose()));
            &t_inv * b
        };
        let beta_c = x_input(pc);
        let mut const_rows = DMatrix::zeros(1 + l.amb_force_rows.nrows(), n);
        const_rows.row_mut(0).copy_from(&l.gravity.transpose());
        if l.amb_force_rows.nrows() > 0 {
            const_rows.rows_mut(1, l.amb_force_rows.nrows()).copy_from(&l.amb_force_rows);
        }
        let beta_const = x_input(&const_rows);
        let mut rotation = Vec::with_capacity(blocks.len());
        let mut g_start = DMatrix::zeros(dim, n_c);
        let mut g_end = DMatrix::zeros(dim, n_c);
        let mut g_const = DMatrix::zeros(dim, const_rows.nrows());
        for (&(j, pair), &lam) in blocks.iter().zip(&lambdas) {
            let z = lam * h;
            let e = z.exp();
            rotation.push((e.re, e.im));
            let (p1, p2) = phi12(z);
            apply_block(&mut g_start, &beta_c, j, pair, (p1 - p2) * h);
            apply_block(&mut g_end, &beta_c, j, pair, p2 * h);
            apply_block(&mut g_const, &beta_const, j, pair, p1 * h);
        }
        let mut h_rows = DMatrix::zeros(2 * n_c, dim);
        h_rows.view_mut((0, 0), (n_c, n)).copy_from(pc);
        h_rows.view_mut((n_c, n), (n_c, n)).copy_from(pc);
        let out = &h_rows * &t;
        let w = &out * &g_end;
        let out_t = out.transpose();
        let mut g_carry = g_end.clone();
        for c in 0..n_c {
            let mut col = g_carry.column(c).into_owned();
            rotate(&blocks, &rotation, &mut col);
            g_carry.set_column(c, &col);
        }
        g_carry += &g_start;
        let mut i_sw = DMatrix::identity(n_c, n_c) - w.rows(0, n_c) * m.shift;
        i_sw = match i_sw.lu().try_inverse() {
            Some(inv) => inv,
            None => return Ok(None),
        };
        let free = i_sw * m.shift;
        // Unbalance: X solves (iΩ − Λ) X = T⁻¹ B_u [1; −i] per block.
        let (unb_modal, unb_out) = match &l.unbalance_rows {
            None => (vec![C64::new(0.0, 0.0); dim], vec![C64::new(0.0, 0.0); 2 * n_c]),
            Some(rows) => {
                let beta_u = x_input(rows);
                let omega = C64::new(0.0, m.spin);
                let mut x = vec![C64::new(0.0, 0.0); dim];
                for (&(j, pair), &lam) in blocks.iter().zip(&lambdas) {
                    let b0 = C64::new(beta_u[(j, 0)], -beta_u[(j, 1)]);
                    if pair {
                        // Block [[σ, ω], [−ω, σ]]: (iΩ − B) X = b, Cramer's rule.
                        let b1 = C64::new(beta_u[(j + 1, 0)], -beta_u[(j + 1, 1)]);
                        let (s, w) = (lam.re, lam.im);
                        let d = omega - s;
                        let det = d * d + w * w;
                        x[j] = (d * b0 + b1 * w) / det;
                        x[j + 1] = (d * b1 - b0 * w) / det;
                    } else {
                        x[j] = b0 / (omega - lam.re);
                    }
                }
                let y = (0..2 * n_c).map(|r| (0..dim).map(|c| x[c] * out[(r, c)]).sum()).collect();
                (x, y)
            }
        };
        let sensor = &m.sensor_rows * t.rows(0, n);
        let unb_sensor = (0..sensor.nrows()).map(|r| (0..dim).map(|c| unb_modal[c] * sensor[(r, c)]).sum()).collect();
        let sensor_t = sensor.transpose();
        if !(unb_modal.iter().all(|v| v.re.is_finite() && v.im.is_finite()) && g_end.iter().all(|v| v.is_finite())) {
            return Ok(None);
        }
        Ok(Some(Self { n, n_c, shift: m.shift, t, t_inv, blocks, rotation, g_start, g_end, g_carry, g_const, out_t, w, free, unb_modal, unb_out,
                       lambdas, beta_const, sensor_t, unb_sensor }))
    }

    /// Heap bytes of the map.
    pub fn heap_bytes(&self, holders: usize) -> usize {
        let f = std::mem::size_of::<f64>();
        let mats = self.t.len() + self.t_inv.len() + self.g_start.len() + self.g_end.len() + self.g_carry.len() + self.g_const.len() + self.out_t.len() + self.w.len() + self.free.len()
            + self.beta_const.len() + self.sensor_t.len();
        let complex = self.unb_modal.len() + self.unb_out.len() + self.lambdas.len() + self.unb_sensor.len();
        apportioned(mats * f + complex * 2 * f + self.rotation.len() * 2 * f, holders)
    }

    /// The modal basis T (x = T ζ).
    pub fn basis(&self) -> &DMatrix<f64> {
        &self.t
    }

    pub fn n_contact(&self) -> usize {
        self.n_c
    }

    /// The blocks of Λ (first coordinate, pair?) and their eigenvalues.
    pub fn blocks(&self) -> (&[(usize, bool)], &[C64]) {
        (&self.blocks, &self.lambdas)
    }

    /// T⁻¹ [0; M⁻¹ g, M⁻¹ Pₐᵀ k_i]: the modal input of gravity and of 1 A per channel.
    pub fn beta_const(&self) -> &DMatrix<f64> {
        &self.beta_const
    }

    /// Hᵀ (2n × 2n_c) and H X: the contact displacements and velocities from ζ.
    pub fn outputs_t(&self) -> (&DMatrix<f64>, &[C64]) {
        (&self.out_t, &self.unb_out)
    }

    /// The sensor displacements P_s q at ζ (and the unbalance phasor a e^{iθ}), into `out`.
    pub fn sensors(&self, zeta: &DVector<f64>, unbalance: C64, out: &mut [f64]) {
        for (k, o) in out.iter_mut().enumerate() {
            *o = self.sensor_t.column(k).dot(zeta) + (self.unb_sensor[k] * unbalance).re;
        }
    }

    pub fn shift(&self) -> f64 {
        self.shift
    }

    /// ζ = T⁻¹ [q; v] − Re(X a e^{iθ}) (`unbalance`: a e^{iθ} as a complex number).
    pub fn to_modal(&self, q: &DVector<f64>, v: &DVector<f64>, unbalance: C64, zeta: &mut DVector<f64>) {
        let n = self.n;
        zeta.gemv(1.0, &self.t_inv.columns(0, n), q, 0.0);
        zeta.gemv(1.0, &self.t_inv.columns(n, n), v, 1.0);
        for (z, x) in zeta.iter_mut().zip(&self.unb_modal) {
            *z -= (x * unbalance).re;
        }
    }

    /// [q; v] = T (ζ + Re(X a e^{iθ})).
    pub fn from_modal(&self, zeta: &DVector<f64>, unbalance: C64, x: &mut DVector<f64>, work: &mut DVector<f64>) {
        work.copy_from(zeta);
        for (z, u) in work.iter_mut().zip(&self.unb_modal) {
            *z += (u * unbalance).re;
        }
        x.gemv(1.0, &self.t, work, 0.0);
    }

    /// ζ ← e^{Λh} ζ + G_const e + G_start f_start: the first prediction of a period, from
    /// the state ζ (without the end force).
    pub fn predict(&self, zeta: &mut DVector<f64>, const_input: &DVector<f64>, f_start: &DVector<f64>) {
        rotate(&self.blocks, &self.rotation, zeta);
        *zeta += const_input;
        zeta.gemv(1.0, &self.g_start, f_start, 1.0);
    }

    /// The next prediction from the last one: ζ_p ← e^{Λh} ζ_p + G_const e + G_carry f, f the
    /// force at the end of the last step (whose G_end f was not added to ζ_p).
    pub fn predict_next(&self, zeta_pred: &mut DVector<f64>, const_input: &DVector<f64>, f: &DVector<f64>) {
        rotate(&self.blocks, &self.rotation, zeta_pred);
        *zeta_pred += const_input;
        zeta_pred.gemv(1.0, &self.g_carry, f, 1.0);
    }

    /// The state at the end of a step from its prediction: ζ_p + G_end f.
    pub fn finish(&self, zeta_pred: &mut DVector<f64>, f: &DVector<f64>) {
        zeta_pred.gemv(1.0, &self.g_end, f, 1.0);
    }

    /// The per-step constant input G_const [1; i].
    pub fn const_input(&self, currents: &[f64], out: &mut DVector<f64>) {
        out.copy_from(&self.g_const.column(0));
        for (k, &i) in currents.iter().enumerate().take(self.g_const.ncols() - 1) {
            out.axpy(i, &self.g_const.column(k + 1), 1.0);
        }
    }

    /// y = H ζ + Re(H X a e^{iθ}).
    pub fn outputs(&self, zeta: &DVector<f64>, unbalance: C64, y: &mut DVector<f64>) {
        y.gemv_tr(1.0, &self.out_t, zeta, 0.0);
        for (v, x) in y.iter_mut().zip(&self.unb_out) {
            *v += (x * unbalance).re;
        }
    }

    /// y ← y + W f: the end outputs from the predicted ones and the end force.
    pub fn correct_outputs(&self, y: &mut DVector<f64>, f: &DVector<f64>) {
        y.gemv(1.0, &self.w, f, 1.0);
    }

    pub fn w(&self) -> &DMatrix<f64> {
        &self.w
    }

    /// The end force without contact: (I − s W_u)⁻¹ s u_pred.
    pub fn free_force(&self, y_pred: &DVector<f64>, f: &mut DVector<f64>) {
        f.gemv(1.0, &self.free, &y_pred.rows(0, self.n_c), 0.0);
    }
}

/// Buffers of [`ModalStepper::end_force`] (one per simulation).
#[derive(Debug, Clone)]
pub struct ContactWork {
    /// End outputs y₁ = [u; w] (2n_c) and the end force F̃₁ (n_c) after a solve.
    pub y: DVector<f64>,
    pub f: DVector<f64>,
    fc: DVector<f64>,
    fp: DVector<f64>,
    yp: DVector<f64>,
    r: DVector<f64>,
    du: DVector<f64>,
    jac: DMatrix<f64>,
    /// The factorised iteration matrix, kept between steps (chord Newton).
    lu: Option<nalgebra::linalg::LU<f64, nalgebra::Dyn, nalgebra::Dyn>>,
}

impl ContactWork {
    pub fn new(n_c: usize) -> Self {
        let v = DVector::zeros;
        Self { y: v(2 * n_c), f: v(n_c), fc: v(n_c), fp: v(n_c), yp: v(2 * n_c), r: v(n_c), du: v(n_c), jac: DMatrix::zeros(n_c, 2 * n_c), lu: None }
    }

    /// Drops the kept iteration matrix (the next contact step rebuilds it).
    pub fn forget_iteration_matrix(&mut self) {
        self.lu = None;
    }

    pub fn heap_bytes(&self) -> usize {
        (self.y.len() + self.f.len() + self.fc.len() + self.fp.len() + self.yp.len() + self.r.len() + self.du.len() + 2 * self.jac.len()) * std::mem::size_of::<f64>()
    }
}

impl ModalStepper {
    /// Solves F̃₁ = F_c(y₁) + s u₁ with y₁ = y_pred + W F̃₁ (results in `ws.y`, `ws.f`); returns
    /// the contact iterations (0 out of contact). `guess`: the previous step's end force, used
    /// as the start when that step was in contact. Chord Newton: the factorised iteration
    /// matrix I − (∂F̃/∂y) W is kept from step to step and rebuilt (the contact law's Jacobian
    /// by forward differences; the law is block-diagonal per TDB, four evaluations) when there
    /// is none or the iteration contracts by less than 4× per iteration. Converged when the
    /// update moves the contact displacements by less than `tol` (m); the solution does not
    /// depend on the iteration matrix beyond that.
    pub fn end_force(&self, y_pred: &DVector<f64>, guess: Option<&DVector<f64>>, forces: &dyn super::hht::LocalForces, tol: f64, max_it: usize, ws: &mut ContactWork) -> Option<usize> {
        // Chord iteration first; if it fails (a grazing touch at the law's kink), exact Newton
        // (the matrix rebuilt at every iterate) from the same start.
        self.iterate(y_pred, guess, forces, tol, max_it, ws, false).or_else(|| self.iterate(y_pred, guess, forces, tol, max_it, ws, true))
    }

    #[allow(clippy::too_many_arguments)]
    fn iterate(&self, y_pred: &DVector<f64>, guess: Option<&DVector<f64>>, forces: &dyn super::hht::LocalForces, tol: f64, max_it: usize,
               ws: &mut ContactWork, exact: bool) -> Option<usize> {
        let n_c = self.n_c;
        let eval = |y: &DVector<f64>, out: &mut DVector<f64>| {
            let (u, w) = (y.rows(0, n_c), y.rows(n_c, n_c));
            forces.nonlinear(u.as_slice(), w.as_slice(), out.as_mut_slice());
        };
        match guess {
            Some(g) => ws.f.copy_from(g),
            // Contact-free end: F̃ = s u is linear, solved exactly; valid if the law gives 0 there.
            None => self.free_force(y_pred, &mut ws.f),
        }
        ws.y.copy_from(y_pred);
        ws.y.gemv(1.0, &self.w, &ws.f, 1.0);
        eval(&ws.y, &mut ws.fc);
        if guess.is_none() && ws.fc.iter().all(|&x| x == 0.0) {
            return Some(0);
        }
        let mut last_move = f64::INFINITY;
        let mut refresh = exact || ws.lu.is_none();
        for it in 1..=max_it {
            // r = F̃ − F_c(y) − s u.
            ws.r.copy_from(&ws.f);
            ws.r -= &ws.fc;
            ws.r.axpy(-self.shift, &ws.y.rows(0, n_c), 1.0);
            if refresh {
                self.factorise(forces, ws);
            }
            ws.r.neg_mut();
            if !ws.lu.as_ref()?.solve_mut(&mut ws.r) {
                return None;
            }
            ws.f += &ws.r;
            ws.y.copy_from(y_pred);
            ws.y.gemv(1.0, &self.w, &ws.f, 1.0);
            eval(&ws.y, &mut ws.fc);
            if !ws.y.iter().all(|v| v.is_finite()) {
                return None;
            }
            ws.du.gemv(1.0, &self.w.rows(0, n_c), &ws.r, 0.0);
            let moved = ws.du.amax();
            if moved < tol {
                // The end force is the law's at the final y (as HHT's Newton leaves it).
                ws.f.copy_from(&ws.fc);
                ws.f.axpy(self.shift, &ws.y.rows(0, n_c), 1.0);
                return ws.fc.iter().all(|v| v.is_finite()).then_some(it);
            }
            refresh = exact || !(moved < 0.25 * last_move);
            last_move = moved;
        }
        None
    }

    /// The iteration matrix I − (∂F̃/∂y) W at `ws.y`, factorised. ∂F/∂y by central
    /// differences (steps 1e-10 (1 + 1e3 |u|) m and 1e-8 (1 + |w|) m/s, small against the
    /// law's features except the picometre-wide onset switch, where the chord may fail and the
    /// exact pass takes over); the law is block-diagonal per TDB, so perturbing every x (then
    /// every y) DoF of u (then of w) at once gives all 2 × 4 blocks in eight evaluations.
    fn factorise(&self, forces: &dyn super::hht::LocalForces, ws: &mut ContactWork) {
        let n_c = self.n_c;
        ws.jac.fill(0.0);
        for kind in 0..2 {
            for parity in 0..2 {
                let step = |y: f64| if kind == 0 { 1e-10 * (1.0 + y.abs() * 1e3) } else { 1e-8 * (1.0 + y.abs()) };
                for sign in [1.0, -1.0] {
                    ws.yp.copy_from(&ws.y);
                    for j in (parity..n_c).step_by(2) {
                        let k = kind * n_c + j;
                        ws.yp[k] += sign * step(ws.y[k]);
                    }
                    let (u, w) = (ws.yp.rows(0, n_c), ws.yp.rows(n_c, n_c));
                    forces.nonlinear(u.as_slice(), w.as_slice(), ws.fp.as_mut_slice());
                    for j in (parity..n_c).step_by(2) {
                        let k = kind * n_c + j;
                        let d = 2.0 * step(ws.y[k]);
                        let block = j - j % 2;
                        for i in block..(block + 2).min(n_c) {
                            ws.jac[(i, k)] += sign * ws.fp[i] / d;
                        }
                    }
                }
            }
        }
        for j in 0..n_c {
            ws.jac[(j, j)] += self.shift;
        }
        let mut newton = -(&ws.jac * &self.w);
        for i in 0..n_c {
            newton[(i, i)] += 1.0;
        }
        ws.lu = Some(newton.lu());
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn phi_functions_match_their_closed_forms_on_both_sides_of_the_switch() {
        for &z in &[C64::new(0.49, 0.1), C64::new(-0.3, 0.35), C64::new(0.51, 0.0), C64::new(-2.0, 3.0), C64::new(1e-9, 0.0)] {
            let (p1, p2) = phi12(z);
            let e = z.exp();
            let one = C64::new(1.0, 0.0);
            let (c1, c2) = ((e - one) / z, (e - one - z) / (z * z));
            // Tiny z: the closed forms cancel catastrophically; compare with two Taylor terms.
            let (c1, c2) = if z.norm() < 1e-6 { (one + z / 2.0, C64::new(0.5, 0.0) + z / 6.0) } else { (c1, c2) };
            assert!((p1 - c1).norm() < 1e-13 * c1.norm(), "{z}: {p1} vs {c1}");
            assert!((p2 - c2).norm() < 1e-13 * c2.norm(), "{z}: {p2} vs {c2}");
        }
        let (p1, p2) = phi12(C64::new(0.0, 0.0));
        assert_eq!((p1.re, p2.re), (1.0, 0.5));
    }

    /// One mass m on a spring k with a dashpot c, pushed by a contact spring k_c (linear law, so
    /// the first-order hold is the only error): the map's free response equals the analytical
    /// one to rounding, and with the spring the step converges at second order.
    #[test]
    fn oscillator_free_response_is_exact_and_the_hold_is_second_order() {
        let (mass, k, c) = (2.0, 8.0e4, 3.0);
        let m = DMatrix::from_element(1, 1, mass);
        let d = DMatrix::from_element(1, 1, c);
        let kk = DMatrix::from_element(1, 1, k);
        let g = DVector::zeros(1);
        let model = |shift| ModalModel {
            linear: FreeFlightModel { mass: &m, damping: &d, stiffness: &kk, gravity: &g, amb_force_rows: DMatrix::zeros(0, 1),
                                      unbalance_rows: None, p_tdb: DMatrix::from_element(1, 1, 1.0), clearance: vec![1.0] },
            shift, spin: 0.0, sensor_rows: DMatrix::zeros(0, 1),
        };
        // Free: ζ advanced N steps from x0 vs the analytical damped oscillator.
        let h = 1e-4;
        let s = ModalStepper::new(&model(0.0), h).unwrap().unwrap();
        let (q0, v0) = (1e-4, 0.0);
        let mut zeta = DVector::zeros(2);
        s.to_modal(&DVector::from_element(1, q0), &DVector::from_element(1, v0), C64::new(0.0, 0.0), &mut zeta);
        let zero = DVector::zeros(1);
        let mut ci = DVector::zeros(2);
        s.const_input(&[], &mut ci);
        for _ in 0..100 {
            s.predict(&mut zeta, &ci, &zero);
        }
        let mut x = DVector::zeros(2);
        let mut work = DVector::zeros(2);
        s.from_modal(&zeta, C64::new(0.0, 0.0), &mut x, &mut work);
        let t = 100.0 * h;
        let zeta_d = c / (2.0 * (k * mass).sqrt());
        let wn = (k / mass).sqrt();
        let wd = wn * (1.0 - zeta_d * zeta_d).sqrt();
        let exact = q0 * (-zeta_d * wn * t).exp() * ((wd * t).cos() + zeta_d * wn / wd * (wd * t).sin());
        assert!((x[0] - exact).abs() < 1e-12 * q0, "{} vs {exact}", x[0]);
        // With the shift s = k_c moved into the linear part and F̃ = −k_c u + k_c u = 0 the
        // result is the exact oscillator of stiffness k + k_c: the shift is exact.
        let kc = 3.0e4;
        let shifted = ModalStepper::new(&model(kc), h).unwrap().unwrap();
        let run = |st: &ModalStepper, f_of: &dyn Fn(f64) -> f64, steps: usize, h_scale: f64| {
            let _ = h_scale;
            let mut zeta = DVector::zeros(2);
            st.to_modal(&DVector::from_element(1, q0), &DVector::from_element(1, 0.0), C64::new(0.0, 0.0), &mut zeta);
            let mut ci = DVector::zeros(2);
            st.const_input(&[], &mut ci);
            let mut y = DVector::zeros(2);
            st.outputs(&zeta, C64::new(0.0, 0.0), &mut y);
            let mut f0 = DVector::from_element(1, f_of(y[0]));
            for k in 0..steps {
                if k == 0 {
                    st.predict(&mut zeta, &ci, &f0);
                } else {
                    st.predict_next(&mut zeta, &ci, &f0);
                }
                st.outputs(&zeta, C64::new(0.0, 0.0), &mut y);
                // Linear force law f = a u: f = a (u_p + W f) → f = a u_p / (1 − a W).
                let a = f_of(1.0) - f_of(0.0);
                let f1 = DVector::from_element(1, a * y[0] / (1.0 - a * st.w()[(0, 0)]));
                st.correct_outputs(&mut y, &f1);
                f0 = f1;
            }
            y[0]
        };
        // The contact spring as a hold input (shift 0) vs the exact shifted oscillator.
        let k_tot = k + kc;
        let wn2 = (k_tot / mass).sqrt();
        let z2 = c / (2.0 * (k_tot * mass).sqrt());
        let wd2 = wn2 * (1.0 - z2 * z2).sqrt();
        let t_end = 0.01;
        let exact2 = q0 * (-z2 * wn2 * t_end).exp() * ((wd2 * t_end).cos() + z2 * wn2 / wd2 * (wd2 * t_end).sin());
        let exact_run = run(&shifted, &|_u| 0.0, (t_end / h) as usize, 1.0);
        assert!((exact_run - exact2).abs() < 1e-11 * q0, "shifted exact: {exact_run} vs {exact2}");
        let err = |h: f64| {
            let st = ModalStepper::new(&model(0.0), h).unwrap().unwrap();
            (run(&st, &|u| -kc * u, (t_end / h).round() as usize, 1.0) - exact2).abs()
        };
        let (e1, e2) = (err(1e-4), err(5e-5));
        let order = (e1 / e2).log2();
        assert!(e1 < 0.05 * q0 && (1.8..2.3).contains(&order), "errors {e1:e}, {e2:e}, order {order}");
    }
}
