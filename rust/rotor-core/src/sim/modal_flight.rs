//! The levitated control period in modal coordinates (issue 13, item 3): the free-flight map of
//! `integrator = "modal"`, a block-diagonal map on the persistent modal state ζ.
//!
//! **Model.** Out of contact with the AMBs powered (no shift springs), the reduced equation of
//! motion is linear and its modal coordinates ζ = T⁻¹ x − ζ_u(t) (the basis, convention and
//! unbalance steady response ζ_u of [`super::modal_step`], shared with the contact integrator at
//! the same speed) obey ζ̇ = Λ ζ + β e with the inputs e = [1; i] (gravity and the held
//! currents) constant over a control period T. Over one of K equal sub-intervals τ = T/K,
//! exactly:
//!
//!   ζ_{k+1} = e^{Λτ} ζ_k + c,  c = τ φ₁(Λτ) β e,
//!
//! e^{Λτ} being 2 × 2 rotation-dilation blocks (one per mode pair) and φ₁(z) = (eᶻ − 1)/z
//! (Hochbruck & Ostermann 2010, Acta Numerica 19, §2). The TDB centre displacements at the
//! checkpoints t₀ + kτ are u_k = H_u ζ_k + Re(H_u X a e^{iθ(t_k)}) (H_u: the contact position
//! rows of H = P_c T); the sensors and the TDB velocities are read out at the end only.
//!
//! **When it is used**: as the dense map of [`super::free_flight`] (same rule, same K and
//! margin): every checkpoint radius plus the largest move between consecutive checkpoints must
//! stay below `MARGIN` × clearance, else the period goes to the contact integrator — which
//! continues from the same ζ (same basis), so nothing is transformed back on the way.
//!
//! **Cost.** Per period: one (2n × (1 + m)) input product, K block rotations (≈ 3 FLOPs per
//! coordinate), K (n_c × 2n) position products, and (n_c + n_s) × 2n at the end: ≈ 12 k
//! multiply-adds for the `paper` model (2n = 104, n_c = n_s = 6, K = 10) against ≈ 26 k for the
//! dense map with its physical-state bookkeeping. The data read per period (the rotations, the
//! input columns and the output rows) is ≈ 22 KiB per speed instead of 143 KiB of the dense map;
//! T and T⁻¹ are kept with the contact integrator's map and touched only when the state has to
//! be returned in physical coordinates.

use super::free_flight::{CHECKPOINTS, MARGIN};
use super::modal_step::{apply_block, phi12, rotate, ModalStepper};
use super::shared_cache::apportioned;
use nalgebra::{Complex, DMatrix, DVector};
use std::sync::Arc;

type C64 = Complex<f64>;

/// The map over one control period at one speed: immutable, shared by the simulations at that
/// speed (with the contact map it was derived from).
#[derive(Debug)]
pub struct ModalFlight {
    /// The contact map whose basis (and unbalance response) ζ refers to.
    basis: Arc<ModalStepper>,
    /// e^{Λτ} per block, τ = T/K.
    rotation: Vec<(f64, f64)>,
    /// τ φ₁(Λτ) β (2n × (1 + m)): the constant input of a sub-interval per unit input.
    g_const: DMatrix<f64>,
    /// Clearance of each TDB (m).
    clearance: Vec<f64>,
    /// e^{iΩτ}: the unbalance phasor's turn over a sub-interval.
    turn: C64,
}

/// A simulation's buffers for [`ModalFlight::advance`].
#[derive(Debug, Clone)]
pub struct FlightWork {
    /// ζ at the checkpoints (ends as ζ(t₀ + T)).
    pub zeta: DVector<f64>,
    c: DVector<f64>,
    /// TDB displacements at the previous checkpoint (2 per TDB).
    last: Vec<f64>,
    now: Vec<f64>,
    /// Per TDB: largest radius and largest move so far.
    largest: Vec<(f64, f64)>,
}

impl FlightWork {
    pub fn new(dim: usize, n_c: usize) -> Self {
        Self { zeta: DVector::zeros(dim), c: DVector::zeros(dim), last: vec![0.0; n_c], now: vec![0.0; n_c], largest: vec![(0.0, 0.0); n_c / 2] }
    }

    pub fn heap_bytes(&self) -> usize {
        (self.zeta.len() + self.c.len() + self.last.len() + self.now.len()) * std::mem::size_of::<f64>()
    }
}

impl ModalFlight {
    /// The map over `period` from the (powered, shift-free) contact map `basis` at the spin
    /// `spin` (rad/s); `None` if that map uses shift springs (its ζ would carry the held s u) or
    /// a result is not finite.
    pub fn new(basis: Arc<ModalStepper>, period: f64, spin: f64, clearance: Vec<f64>) -> Option<Self> {
        if basis.shift() != 0.0 {
            return None;
        }
        let tau = period / CHECKPOINTS as f64;
        let (blocks, lambdas) = basis.blocks();
        let beta = basis.beta_const();
        let mut rotation = Vec::with_capacity(blocks.len());
        let mut g_const = DMatrix::zeros(beta.nrows(), beta.ncols());
        for (&(j, pair), &lam) in blocks.iter().zip(lambdas) {
            let z = lam * tau;
            let e = z.exp();
            rotation.push((e.re, e.im));
            apply_block(&mut g_const, beta, j, pair, phi12(z).0 * tau);
        }
        let finite = rotation.iter().all(|(c, s)| c.is_finite() && s.is_finite()) && g_const.iter().all(|v| v.is_finite());
        let turn = C64::new(0.0, spin * tau).exp();
        finite.then_some(Self { basis, rotation, g_const, clearance, turn })
    }

    pub fn basis(&self) -> &Arc<ModalStepper> {
        &self.basis
    }

    /// Sets `ws.zeta` to ζ(t₀ + T) from `zeta0` = ζ(t₀) holding `currents`, if the TDB centres
    /// stay clear (see the module docs); `unbalance` is the phasor a e^{iθ(t₀)} (turned by
    /// e^{iΩτ} from checkpoint to checkpoint). Returns false if they do not.
    pub fn advance(&self, zeta0: &DVector<f64>, currents: &[f64], unbalance: C64, ws: &mut FlightWork) -> bool {
        let (blocks, _) = self.basis.blocks();
        let (out_t, unb_out) = self.basis.outputs_t();
        ws.c.copy_from(&self.g_const.column(0));
        for (k, &i) in currents.iter().enumerate().take(self.g_const.ncols() - 1) {
            ws.c.axpy(i, &self.g_const.column(k + 1), 1.0);
        }
        ws.zeta.copy_from(zeta0);
        let positions = |zeta: &DVector<f64>, phasor: C64, out: &mut [f64]| {
            for (j, o) in out.iter_mut().enumerate() {
                *o = out_t.column(j).dot(zeta) + (unb_out[j] * phasor).re;
            }
        };
        let mut phasor = unbalance;
        positions(&ws.zeta, phasor, &mut ws.last);
        // Per TDB: largest radius and largest move between consecutive checkpoints (√ rather
        // than hypot: the values are displacements, far from overflow, and NaN fails the test).
        let norm = |x: f64, y: f64| (x * x + y * y).sqrt();
        for (t, l) in ws.largest.iter_mut().enumerate() {
            *l = (norm(ws.last[2 * t], ws.last[2 * t + 1]), 0.0);
        }
        for _ in 1..=CHECKPOINTS {
            rotate(blocks, &self.rotation, &mut ws.zeta);
            ws.zeta += &ws.c;
            phasor *= self.turn;
            positions(&ws.zeta, phasor, &mut ws.now);
            for (t, l) in ws.largest.iter_mut().enumerate() {
                let (x, y) = (ws.now[2 * t], ws.now[2 * t + 1]);
                l.0 = l.0.max(norm(x, y));
                l.1 = l.1.max(norm(x - ws.last[2 * t], y - ws.last[2 * t + 1]));
            }
            std::mem::swap(&mut ws.last, &mut ws.now);
        }
        // `max` drops NaN: a non-finite position must fail the test explicitly.
        ws.last.iter().all(|v| v.is_finite())
            && ws.largest.iter().zip(&self.clearance).all(|(&(radius, step), &c)| radius + step < MARGIN * c)
            && ws.zeta.iter().all(|v| v.is_finite())
    }

    /// Heap bytes apportioned to one of `holders`.
    pub fn heap_bytes(&self, holders: usize) -> usize {
        let f = std::mem::size_of::<f64>();
        apportioned((self.g_const.len() + 2 * self.rotation.len() + self.clearance.len()) * f, holders)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::free_flight::{FreeFlight, FreeFlightModel};
    use crate::sim::modal_step::ModalModel;

    /// A 2-DoF gyroscopic rotor on springs with gravity, an actuator and an unbalance: one modal
    /// period equals the dense exact map of `free_flight` (Van Loan's augmented exponential) to
    /// rounding, and the TDB check agrees with it on both sides of the clearance.
    #[test]
    fn one_period_equals_the_dense_exact_map() {
        let mass = DMatrix::from_diagonal(&DVector::from_vec(vec![3.0, 3.0]));
        let spin = 600.0;
        let gyro = DMatrix::from_row_slice(2, 2, &[0.0, 0.02, -0.02, 0.0]) * spin;
        let damping = DMatrix::from_diagonal(&DVector::from_vec(vec![40.0, 40.0])) + gyro;
        let stiffness = DMatrix::from_row_slice(2, 2, &[2.0e6, 1.0e4, 1.0e4, 2.5e6]);
        let gravity = DVector::from_vec(vec![0.0, -29.4]);
        let amb = DMatrix::from_row_slice(2, 2, &[80.0, 0.0, 0.0, 80.0]);
        let linear = FreeFlightModel {
            mass: &mass, damping: &damping, stiffness: &stiffness, gravity: &gravity, amb_force_rows: amb,
            unbalance_rows: Some(DMatrix::identity(2, 2)), p_tdb: DMatrix::identity(2, 2), clearance: vec![2e-4],
        };
        let period = 1e-3;
        let stepper = ModalStepper::new(&ModalModel { linear, shift: 0.0, spin, sensor_rows: DMatrix::identity(2, 2) }, period / 50.0).unwrap().unwrap();
        let linear = FreeFlightModel {
            mass: &mass, damping: &damping, stiffness: &stiffness, gravity: &gravity, amb_force_rows: DMatrix::from_row_slice(2, 2, &[80.0, 0.0, 0.0, 80.0]),
            unbalance_rows: Some(DMatrix::identity(2, 2)), p_tdb: DMatrix::identity(2, 2), clearance: vec![2e-4],
        };
        let mut dense = FreeFlight::new(&linear, spin, period).unwrap();
        let basis = Arc::new(stepper);
        let flight = ModalFlight::new(basis.clone(), period, spin, vec![2e-4]).unwrap();
        let amplitude = 1e-3 * spin * spin;
        let phasor = |t: f64| C64::new(amplitude * (spin * t + 0.3).cos(), amplitude * (spin * t + 0.3).sin());
        for (q0, currents, clear) in [(vec![1e-5, -2e-5], vec![0.1, 0.4], true), (vec![1.5e-4, 2e-5], vec![0.0, 0.0], false)] {
            let (q, v) = (DVector::from_vec(q0), DVector::from_vec(vec![1e-3, 2e-3]));
            let t0 = 0.37;
            let w = phasor(t0);
            let expected = dense.advance(&q, &v, [w.re, w.im], &currents).map(|(q, v)| (q.to_vec(), v.to_vec()));
            let mut zeta0 = DVector::zeros(4);
            basis.to_modal(&q, &v, w, &mut zeta0);
            let mut ws = FlightWork::new(4, 2);
            let accepted = flight.advance(&zeta0, &currents, w, &mut ws);
            assert_eq!(accepted, clear);
            assert_eq!(expected.is_some(), clear, "the dense map decides the same");
            if let Some((qe, ve)) = expected {
                let (mut x, mut work) = (DVector::zeros(4), DVector::zeros(4));
                basis.from_modal(&ws.zeta, phasor(t0 + period), &mut x, &mut work);
                let scale = qe.iter().map(|v| v.abs()).fold(0.0, f64::max);
                for i in 0..2 {
                    assert!((x[i] - qe[i]).abs() < 1e-11 * scale, "q{i}: {} vs {}", x[i], qe[i]);
                    assert!((x[2 + i] - ve[i]).abs() < 1e-11 * scale * 2e3, "v{i}: {} vs {}", x[2 + i], ve[i]);
                }
            }
        }
    }
}
