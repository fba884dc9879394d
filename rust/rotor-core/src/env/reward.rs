//! Reward: one formula for every environment, each term reported in `info`.
//!
//! Per step of length T, with r_j the radial sensor displacement of AMB j (m), c the smallest
//! TDB clearance, F_k the peak force of TDB k during the step (N), F_ref = 10 kN (the paper's
//! impact level), i the applied currents and i_max their limits:
//!
//!   r_disp  = −w_d · mean_j min((r_j / c)², 4)
//!   r_force = −w_f · Σ_k F_k / F_ref
//!   r_curr  = −w_u · mean_i (i_i / i_max,i)²
//!   r_lev   = +w_l · [levitated]
//!   reward  = r_disp + r_force + r_curr + r_lev   (− penalty once on a catastrophic end)
//!
//! Defaults w_d = 1, w_f = 1, w_u = 0.1, w_l = 1, penalty 100. A held levitation near the
//! axis therefore earns ≈ +1 per step; resting on the TDBs ≈ −1 − (static share of the
//! weight) / 10 kN; bouncing at 30 kN ≈ −4 per step.

use super::config::RewardWeights;

/// Impact reference force F_ref (N).
pub const FORCE_REFERENCE: f64 = 10e3;

#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct RewardTerms {
    pub displacement: f64,
    pub force: f64,
    pub current: f64,
    pub levitated: f64,
    /// −penalty on a catastrophic end, else 0.
    pub termination: f64,
}

impl RewardTerms {
    pub fn total(&self) -> f64 {
        self.displacement + self.force + self.current + self.levitated + self.termination
    }
}

/// The reward terms of one step. `sensors` in m as [x₀, y₀, x₁, …].
pub fn reward_terms(
    w: &RewardWeights,
    sensors: &[f64],
    clearance: f64,
    peak_forces: &[f64],
    currents: &[f64],
    max_current: &[f64],
    levitated: bool,
) -> RewardTerms {
    let n_amb = (sensors.len() / 2).max(1);
    let displacement: f64 = sensors.chunks(2).map(|xy| ((xy[0] * xy[0] + xy[1] * xy[1]) / (clearance * clearance)).min(4.0)).sum::<f64>() / n_amb as f64;
    let force: f64 = peak_forces.iter().sum::<f64>() / FORCE_REFERENCE;
    let current: f64 = currents.iter().zip(max_current).map(|(i, m)| (i / m) * (i / m)).sum::<f64>() / currents.len().max(1) as f64;
    RewardTerms {
        displacement: -w.displacement * displacement,
        force: -w.force * force,
        current: -w.current * current,
        levitated: if levitated { w.levitated } else { 0.0 },
        termination: 0.0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn centred_levitation_earns_the_bonus_only() {
        let w = RewardWeights::default();
        let t = reward_terms(&w, &[0.0; 6], 2e-4, &[0.0; 3], &[0.0; 6], &[10.0; 6], true);
        assert_eq!(t.total(), w.levitated);
    }

    #[test]
    fn each_term_has_its_documented_value() {
        let w = RewardWeights::default();
        // Sensor 0 at half the clearance (r/c = 0.5), others centred; one TDB at 20 kN; one
        // current at i_max.
        let sensors = [1e-4, 0.0, 0.0, 0.0, 0.0, 0.0];
        let currents = [10.0, 0.0, 0.0, 0.0, 0.0, 0.0];
        let t = reward_terms(&w, &sensors, 2e-4, &[20e3, 0.0, 0.0], &currents, &[10.0; 6], false);
        assert!((t.displacement - (-0.25 / 3.0)).abs() < 1e-15);
        assert!((t.force - (-2.0)).abs() < 1e-15);
        assert!((t.current - (-0.1 / 6.0)).abs() < 1e-15);
        assert_eq!(t.levitated, 0.0);
        // Displacement is capped at (2c)².
        let far = reward_terms(&w, &[1.0, 0.0], 2e-4, &[], &[0.0, 0.0], &[1.0, 1.0], false);
        assert_eq!(far.displacement, -4.0);
    }
}
