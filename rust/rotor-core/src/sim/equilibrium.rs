//! Starting states: levitated on static AMB currents, or at rest on the TDBs.

use super::simulation::Simulation;
use crate::error::RotorError;
use crate::forces::amb::FaultMode;
use nalgebra::{DMatrix, DVector};

impl Simulation {
    /// Levitated at the centre, carried by static currents (no controller needed): solves the
    /// static equilibrium K q − Σ k_s Paᵀ Pa q = f_g + Paᵀ k_i i with every sensor reading zero
    /// (what a controller with integral action holds), for q and the 2 × n_amb currents i.
    /// Sets the state (zero velocity) and the currents; returns the currents (A).
    /// Uses the linear AMB law (also for the bias-flux model: i is small, x ≈ 0), with the
    /// simulated plant's negative stiffness γ k_s, current gains α and limits, and its sensor bias b: the sensors then
    /// read zero, S q + b = 0 ([`crate::sim::plant`]; the nominal plant: S q = 0).
    pub fn levitate_static(&mut self) -> Result<Vec<f64>, RotorError> {
        self.set_fault(FaultMode::None);
        let n = self.structure().n();
        let m = 2 * self.rotor().ambs.len();
        if m == 0 {
            return Err(RotorError::InvalidArgument { name: "rotor", expected: "at least one [[amb]] to levitate".into(), got: "none".into() });
        }
        let local = self.local_dofs().clone();
        let p = &self.structure().local;
        let mut k = self.structure().stiffness.clone();
        let mut a = DMatrix::zeros(n + m, n + m);
        let (plant_ambs, gain, _, bias) = self.plant();
        for (j, amb) in self.rotor().ambs.iter().enumerate() {
            for axis in 0..2 {
                let row = p.row(local.amb + 2 * j + axis).clone_owned();
                // The plant's k_s (γ k_s, sim::plant); k_i is the rotor file's times the gain.
                k -= row.transpose() * &row * plant_ambs[j].displacement_stiffness;
                // −k_i Paᵀ column for this current
                for r in 0..n {
                    a[(r, n + 2 * j + axis)] = -amb.current_stiffness * gain[2 * j + axis] * row[r];
                }
                let sensor = p.row(local.sensor + 2 * j + axis);
                for c in 0..n {
                    a[(n + 2 * j + axis, c)] = sensor[c];
                }
            }
        }
        a.view_mut((0, 0), (n, n)).copy_from(&k);
        let mut rhs = DVector::zeros(n + m);
        rhs.rows_mut(0, n).copy_from(&self.structure().gravity);
        for (k, &b) in bias.iter().enumerate() {
            if b != 0.0 {
                rhs[n + k] = -b;
            }
        }
        let x = a.lu().solve(&rhs).ok_or_else(|| RotorError::Numerical {
            what: "static levitation",
            detail: "singular system: sensors and actuators do not determine the rotor position".into(),
        })?;
        let currents: Vec<f64> = x.rows(n, m).iter().copied().collect();
        if let Some((j, i)) = plant_ambs.iter().enumerate().find_map(|(j, amb)| {
            let i = currents[2 * j].abs().max(currents[2 * j + 1].abs());
            (i > amb.max_current).then_some((j, i))
        }) {
            return Err(RotorError::InvalidArgument {
                name: "max_current",
                expected: format!("a static current within ±{} A at AMB '{}'", plant_ambs[j].max_current, plant_ambs[j].name),
                got: format!("{i:.3} A needed to carry the static load"),
            });
        }
        self.set_currents(&currents)?;
        self.settle_amplifiers();
        self.set_state(x.rows(0, n).into_owned(), DVector::zeros(n));
        Ok(currents)
    }

    /// At rest on the TDBs with the AMBs unpowered: static equilibrium
    /// K q = f_g + Pₙᵀ F_tdb(Pₙ q) by Newton iteration from a rigid drop onto the TDBs.
    /// Gravity only, no spin in the contact law: a spinning rotor has no static equilibrium on
    /// the TDBs (friction drives it round), so this is the state from which a spinning rotor is
    /// released, as in the paper's procedure (rest → levitation).
    pub fn rest_on_tdbs(&mut self) -> Result<(), RotorError> {
        self.set_fault(FaultMode::PowerLoss);
        let n = self.structure().n();
        let rows = self.nonlinear_rows().to_vec();
        let p = self.structure().local.clone();
        let pn = DMatrix::from_fn(rows.len(), n, |i, j| p[(rows[i], j)]);
        // Initial guess: the rotor translated down by the smallest clearance plus 1 µm. In both
        // models a rigid translation is q = Pᵀ-consistent: find it by least squares on the local
        // rows (exact for the full model and for Craig–Bampton, whose constraint modes span it).
        let c = self.rotor().tdbs.iter().map(|t| t.clearance).fold(f64::INFINITY, f64::min) + 1e-6;
        let mut q = self.rigid_translation_y(-c);
        let k = self.current_stiffness().clone();
        let g = self.structure().gravity.clone();
        for _ in 0..100 {
            let u = &p * &q;
            let f = DVector::from_vec(self.static_nonlinear_forces_at(&u));
            let residual = &k * &q - &g - pn.transpose() * &f;
            // Jacobian of the TDB forces (static: zero velocity), forward differences.
            let mut jf = DMatrix::zeros(rows.len(), rows.len());
            for jcol in 0..rows.len() {
                let mut up = u.clone();
                let du = 1e-10;
                up[rows[jcol]] += du;
                let fp = self.static_nonlinear_forces_at(&up);
                for i in 0..rows.len() {
                    jf[(i, jcol)] = (fp[i] - f[i]) / du;
                }
            }
            let jac = &k - pn.transpose() * jf * &pn;
            let delta = jac.lu().solve(&(-&residual)).ok_or_else(|| RotorError::Numerical {
                what: "rest on TDBs",
                detail: "singular Jacobian (a rigid-body motion not held by the TDBs?)".into(),
            })?;
            // Damped step: limit the local update to 1 µm per iteration.
            let local_step = (&p * &delta).amax();
            let scale = if local_step > 1e-6 { 1e-6 / local_step } else { 1.0 };
            q += &delta * scale;
            if scale == 1.0 && local_step < 1e-14 {
                self.set_state(q, DVector::zeros(n));
                return Ok(());
            }
        }
        Err(RotorError::Numerical { what: "rest on TDBs", detail: "Newton iteration did not converge in 100 iterations".into() })
    }

    /// Generalised coordinates of a rigid translation of the whole rotor by `dy` along y.
    fn rigid_translation_y(&self, dy: f64) -> DVector<f64> {
        let s = self.structure();
        let n_phys = s.to_physical.as_ref().map(|t| t.nrows()).unwrap_or(s.n());
        let target = DVector::from_fn(n_phys, |i, _| if i % 4 == 1 { dy } else { 0.0 });
        match &s.to_physical {
            None => target,
            Some(t) => {
                // Least squares T q = target (exact: CB spans rigid motions).
                let tt = t.transpose();
                (&tt * t).lu().solve(&(&tt * target)).expect("T has full column rank")
            }
        }
    }
}
