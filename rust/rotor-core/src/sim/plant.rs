//! The simulated plant's deviation from the rotor file (domain randomisation, issue 15): what
//! the force laws and the sensors of one [`super::Simulation`] use instead of the nominal
//! `[[amb]]` and `[[tdb]]` parameters. The model the controllers are designed on (the rotor
//! file, [`super::LinearModel`], the Python LQR) stays nominal: only the simulated plant
//! changes.
//!
//! Every parameter enters its law exactly (no linearisation, no cache keyed on it):
//!
//! * AMB current gain α_j (per AMB): f = k_s x + α_j k_i sat(i) (paper Eq. 4, DESIGN §2). The
//!   current entering the plant after saturation is α_j sat(i); every path that turns currents
//!   into force — the HHT substeps' external force, the exact free-flight period map and the
//!   modal contact integrator, both linear in the held currents — is fed α_j sat(i), so the
//!   maps built for the nominal k_i stay valid and their caches keep their keys.
//! * Negative stiffness γ_j (per AMB): f = γ_j k_s x + α_j k_i sat(i). k_s sits in the stiffness
//!   matrix K (K − γ_j k_s Paᵀ Pa on the actuator DoFs) that the HHT step matrices, the exact
//!   free-flight maps and the modal maps are factorised for, so a plant with any γ_j ≠ 1 gets
//!   its own model: [`super::Simulation::set_plant`] builds K for the plant's γ and gives the
//!   simulation caches of its own (not shared with the batch's nominal simulations; a few ms of
//!   factorisation and eigen-decomposition per speed). Exact as the nominal K is, no linearisation
//!   around the nominal k_s.
//! * Current limit β_j (per AMB): sat(i) = clamp(i, ±β_j i_max). The held (reported) current is
//!   the saturated command, what an amplifier's current sensor measures.
//! * Sensor bias b_k (per channel, m): y_k = x_k + b_k + noise; and the sensor-noise standard
//!   deviation σ (m), the [`super::SimOptions::sensor_noise`] of this plant.
//! * TDB support stiffness and damping scales (per TDB): k_t → s_k k_t, c_t → s_c c_t in
//!   F_s = s (k_t r_e + c_t ṙ_e) (paper Eq. 10), and the dynamic friction coefficient μ_d of
//!   the Stribeck law ([`crate::forces::tdb::friction_coefficient`]); μ_s is kept.
//!
//! A variation of all ones, zero bias and the options' noise is the nominal plant, bitwise:
//! x · 1.0 = x and a zero bias is not added (so −0.0 stays −0.0).

use crate::error::RotorError;
use crate::model::{Amb, Rotor, Tdb};

/// One plant's parameters relative to the rotor file (user-facing, reported in `info`).
/// Vectors are per AMB (`[[amb]]` order), per sensor channel (`[S₀ x, S₀ y, S₁ x, …]`) or per
/// TDB (`[[tdb]]` order).
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct PlantVariation {
    /// α_j: scale of the AMB current stiffness k_i (–).
    pub amb_current_stiffness_scale: Vec<f64>,
    /// β_j: scale of the AMB current limit i_max (–).
    pub amb_max_current_scale: Vec<f64>,
    /// b_k: additive sensor bias (m).
    pub sensor_bias_m: Vec<f64>,
    /// σ: sensor-noise standard deviation (m).
    pub sensor_noise_m: f64,
    /// Scale of the TDB support stiffness k_t (–).
    pub tdb_support_stiffness_scale: Vec<f64>,
    /// Scale of the TDB support damping c_t (–).
    pub tdb_support_damping_scale: Vec<f64>,
    /// Dynamic friction coefficient μ_d of each TDB (–).
    pub tdb_friction_dynamic: Vec<f64>,
    /// γ_j: scale of the AMB negative (displacement) stiffness k_s (–; empty in variations
    /// from before it existed: all ones).
    #[serde(default)]
    pub amb_negative_stiffness_scale: Vec<f64>,
}

impl PlantVariation {
    /// The rotor file's plant with sensor noise σ (m).
    pub fn nominal(rotor: &Rotor, sensor_noise: f64) -> Self {
        let (na, nt) = (rotor.ambs.len(), rotor.tdbs.len());
        Self {
            amb_current_stiffness_scale: vec![1.0; na],
            amb_max_current_scale: vec![1.0; na],
            sensor_bias_m: vec![0.0; 2 * na],
            sensor_noise_m: sensor_noise,
            tdb_support_stiffness_scale: vec![1.0; nt],
            tdb_support_damping_scale: vec![1.0; nt],
            tdb_friction_dynamic: rotor.tdbs.iter().map(|t| t.friction_dynamic).collect(),
            amb_negative_stiffness_scale: vec![1.0; na],
        }
    }
}

/// A [`PlantVariation`] resolved against the rotor: the parameter sets the force laws read.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Plant {
    /// The AMBs with i_max and k_s scaled (k_i nominal: the gain is `current_gain`).
    pub(crate) ambs: Vec<Amb>,
    /// γ per AMB (all ones: the nominal K).
    pub(crate) negative_stiffness_scale: Vec<f64>,
    /// α per current channel `[AMB₀ x, AMB₀ y, …]`.
    pub(crate) current_gain: Vec<f64>,
    /// The TDBs with k_t, c_t scaled and μ_d replaced.
    pub(crate) tdbs: Vec<Tdb>,
    /// Per sensor channel (m).
    pub(crate) sensor_bias: Vec<f64>,
    /// Whether every gain is exactly 1 (the held currents enter the plant unchanged).
    pub(crate) unit_gain: bool,
}

fn invalid(name: &'static str, expected: String, got: String) -> RotorError {
    RotorError::InvalidArgument { name, expected, got }
}

fn check(name: &'static str, v: &[f64], len: usize, ok: impl Fn(f64) -> bool, what: &str) -> Result<(), RotorError> {
    if v.len() != len {
        return Err(invalid(name, format!("{len} values"), format!("{} values", v.len())));
    }
    if let Some(x) = v.iter().find(|&&x| !ok(x)) {
        return Err(invalid(name, what.into(), x.to_string()));
    }
    Ok(())
}

impl Plant {
    /// The plant of `v` for `rotor`; errors name the field (wrong length, non-finite or out of
    /// range: scales > 0, μ_d ≥ 0, σ ≥ 0).
    pub(crate) fn new(rotor: &Rotor, v: &PlantVariation) -> Result<Self, RotorError> {
        let (na, nt) = (rotor.ambs.len(), rotor.tdbs.len());
        let positive = |x: f64| x.is_finite() && x > 0.0;
        let finite = |x: f64| x.is_finite();
        let non_negative = |x: f64| x.is_finite() && x >= 0.0;
        check("amb_current_stiffness_scale", &v.amb_current_stiffness_scale, na, positive, "a positive, finite scale")?;
        check("amb_max_current_scale", &v.amb_max_current_scale, na, positive, "a positive, finite scale")?;
        check("sensor_bias_m", &v.sensor_bias_m, 2 * na, finite, "a finite bias in m")?;
        check("sensor_noise_m", &[v.sensor_noise_m], 1, non_negative, "a standard deviation >= 0 in m")?;
        check("tdb_support_stiffness_scale", &v.tdb_support_stiffness_scale, nt, positive, "a positive, finite scale")?;
        check("tdb_support_damping_scale", &v.tdb_support_damping_scale, nt, positive, "a positive, finite scale")?;
        check("tdb_friction_dynamic", &v.tdb_friction_dynamic, nt, non_negative, "a friction coefficient >= 0")?;
        let negative_stiffness_scale = if v.amb_negative_stiffness_scale.is_empty() { vec![1.0; na] } else { v.amb_negative_stiffness_scale.clone() };
        check("amb_negative_stiffness_scale", &negative_stiffness_scale, na, positive, "a positive, finite scale")?;
        let ambs = rotor
            .ambs
            .iter()
            .zip(&v.amb_max_current_scale)
            .zip(&negative_stiffness_scale)
            .map(|((a, &s), &g)| Amb { max_current: a.max_current * s, displacement_stiffness: a.displacement_stiffness * g, ..a.clone() })
            .collect();
        let current_gain: Vec<f64> = v.amb_current_stiffness_scale.iter().flat_map(|&s| [s, s]).collect();
        let tdbs = rotor
            .tdbs
            .iter()
            .enumerate()
            .map(|(k, t)| Tdb {
                support_stiffness: t.support_stiffness * v.tdb_support_stiffness_scale[k],
                support_damping: t.support_damping * v.tdb_support_damping_scale[k],
                friction_dynamic: v.tdb_friction_dynamic[k],
                ..t.clone()
            })
            .collect();
        let unit_gain = current_gain.iter().all(|&g| g == 1.0);
        Ok(Self { ambs, negative_stiffness_scale, current_gain, tdbs, sensor_bias: v.sensor_bias_m.clone(), unit_gain })
    }

    /// The rotor file's plant.
    pub(crate) fn nominal(rotor: &Rotor) -> Self {
        Self::new(rotor, &PlantVariation::nominal(rotor, 0.0)).expect("the nominal plant is valid")
    }

    /// Whether k_s is the rotor file's on every AMB (the simulation's shared nominal K).
    pub(crate) fn nominal_negative_stiffness(&self) -> bool {
        self.negative_stiffness_scale.iter().all(|&g| g == 1.0)
    }

    /// The current entering the plant on channel k: α_k i (i already saturated).
    #[inline]
    pub(crate) fn applied(&self, k: usize, current: f64) -> f64 {
        if self.unit_gain { current } else { self.current_gain[k] * current }
    }

    /// `currents` as they enter the plant (borrowed unchanged at unit gain).
    pub(crate) fn applied_all<'a>(&self, currents: &'a [f64]) -> std::borrow::Cow<'a, [f64]> {
        if self.unit_gain {
            std::borrow::Cow::Borrowed(currents)
        } else {
            std::borrow::Cow::Owned(currents.iter().enumerate().map(|(k, &i)| self.current_gain[k] * i).collect())
        }
    }

    /// Adds the bias to the sensor signals (non-zero entries only).
    pub(crate) fn add_bias(&self, signals: &mut [f64]) {
        for (y, &b) in signals.iter_mut().zip(&self.sensor_bias) {
            if b != 0.0 {
                *y += b;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::presets;

    #[test]
    fn the_nominal_variation_resolves_to_the_rotor_files_parameters() {
        let rotor = presets::load("paper").unwrap();
        let p = Plant::nominal(&rotor);
        assert_eq!(p.ambs, rotor.ambs);
        assert_eq!(p.tdbs, rotor.tdbs);
        assert!(p.unit_gain && p.sensor_bias.iter().all(|&b| b == 0.0));
    }

    #[test]
    fn a_variation_scales_exactly_the_named_parameters() {
        let rotor = presets::load("paper").unwrap();
        let mut v = PlantVariation::nominal(&rotor, 0.0);
        v.amb_current_stiffness_scale[1] = 1.1;
        v.amb_max_current_scale[2] = 0.8;
        v.tdb_support_stiffness_scale[0] = 1.3;
        v.tdb_support_damping_scale[1] = 0.7;
        v.tdb_friction_dynamic[2] = 0.17;
        let p = Plant::new(&rotor, &v).unwrap();
        assert_eq!(p.current_gain, vec![1.0, 1.0, 1.1, 1.1, 1.0, 1.0]);
        assert_eq!(p.ambs[2].max_current, rotor.ambs[2].max_current * 0.8);
        assert_eq!(p.ambs[2].current_stiffness, rotor.ambs[2].current_stiffness);
        assert_eq!(p.tdbs[0].support_stiffness, rotor.tdbs[0].support_stiffness * 1.3);
        assert_eq!(p.tdbs[1].support_damping, rotor.tdbs[1].support_damping * 0.7);
        assert_eq!(p.tdbs[2].friction_dynamic, 0.17);
        assert_eq!(p.tdbs[2].friction_static, rotor.tdbs[2].friction_static);
        assert_eq!(p.applied(2, 3.0), 1.1 * 3.0);
        assert!(p.nominal_negative_stiffness());
        v.amb_negative_stiffness_scale[0] = 0.9;
        let p = Plant::new(&rotor, &v).unwrap();
        assert_eq!(p.ambs[0].displacement_stiffness, rotor.ambs[0].displacement_stiffness * 0.9);
        assert_eq!(p.ambs[1].displacement_stiffness, rotor.ambs[1].displacement_stiffness);
        assert!(!p.nominal_negative_stiffness());
        v.amb_negative_stiffness_scale.clear();
        assert!(Plant::new(&rotor, &v).unwrap().nominal_negative_stiffness(), "empty (older variations): nominal");
    }

    #[test]
    fn bad_variations_are_refused_by_name() {
        let rotor = presets::load("paper").unwrap();
        let bad = |f: &dyn Fn(&mut PlantVariation)| {
            let mut v = PlantVariation::nominal(&rotor, 0.0);
            f(&mut v);
            Plant::new(&rotor, &v).unwrap_err().to_string()
        };
        assert!(bad(&|v| v.amb_current_stiffness_scale[0] = -1.0).contains("amb_current_stiffness_scale"));
        assert!(bad(&|v| v.tdb_friction_dynamic[0] = f64::NAN).contains("tdb_friction_dynamic"));
        assert!(bad(&|v| v.sensor_bias_m.pop().map_or((), drop)).contains("sensor_bias_m"));
        assert!(bad(&|v| v.sensor_noise_m = -1e-7).contains("sensor_noise_m"));
        assert!(bad(&|v| v.amb_negative_stiffness_scale = vec![1.0, 0.0, 1.0]).contains("amb_negative_stiffness_scale"));
        assert!(bad(&|v| v.amb_negative_stiffness_scale = vec![1.0]).contains("amb_negative_stiffness_scale"));
    }

    use crate::sim::options::Integrator;
    use crate::sim::{SimOptions, Simulation};

    fn sim(integrator: Integrator) -> Simulation {
        let rotor = presets::load("paper").unwrap();
        Simulation::new(&rotor, SimOptions { spin: 2.0 * std::f64::consts::PI * 60.0, integrator, ..SimOptions::for_rotor(&rotor) }).unwrap()
    }

    /// The current gain is exact: a plant with gain α driven by currents c runs bitwise as the
    /// nominal plant driven by α c (within the limits), through free flight and contact (HHT
    /// substeps or the modal integrator).
    #[test]
    fn the_current_gain_is_the_current_entering_the_plant() {
        for integrator in [Integrator::Hht, Integrator::Modal] {
            let (mut nominal, mut scaled) = (sim(integrator), sim(integrator));
            let rotor = nominal.rotor().clone();
            let mut v = PlantVariation::nominal(&rotor, 0.0);
            v.amb_current_stiffness_scale = vec![1.1, 0.9, 1.05];
            scaled.set_plant(&v).unwrap();
            let c = [0.5, 2.0, -0.3, 1.5, 0.2, 1.0];
            let alpha = [1.1, 1.1, 0.9, 0.9, 1.05, 1.05];
            let ac: Vec<f64> = c.iter().zip(alpha).map(|(c, a)| a * c).collect();
            nominal.set_currents(&ac).unwrap();
            scaled.set_currents(&c).unwrap();
            let mut contact = false;
            for k in 0..200 {
                nominal.step().unwrap();
                scaled.step().unwrap();
                contact |= nominal.tdb_forces().iter().any(|f| f.normal > 0.0);
                assert_eq!(nominal.generalised_state(), scaled.generalised_state(), "{integrator:?} period {k}");
            }
            assert!(contact && nominal.free_periods() > 0, "{integrator:?}: both free flight and contact were exercised");
            assert_eq!(scaled.currents(), &c, "the held (reported) currents are the commands");
        }
    }

    fn rotor_with_negative_stiffness(scale: &[f64]) -> Rotor {
        let mut rotor = presets::load("paper").unwrap();
        for (a, &g) in rotor.ambs.iter_mut().zip(scale) {
            a.displacement_stiffness *= g;
        }
        rotor
    }

    /// The k_s scale is exact: a nominal simulation given a plant with γ runs bitwise as a
    /// simulation built from a rotor file whose k_s is γ k_s (free flight and contact, HHT
    /// substeps or the modal integrator), while a clone of the nominal one (the batch's other
    /// envs) keeps the nominal model; back to γ = 1 the simulation shares the nominal maps again.
    #[test]
    fn the_negative_stiffness_scale_is_the_rotor_files_k_s_scaled() {
        let gamma = [1.1, 0.9, 1.05];
        for integrator in [Integrator::Hht, Integrator::Modal] {
            let build = |rotor: &Rotor| {
                let options = SimOptions { spin: 2.0 * std::f64::consts::PI * 60.0, integrator, ..SimOptions::for_rotor(rotor) };
                Simulation::new(rotor, options).unwrap()
            };
            let mut reference = build(&rotor_with_negative_stiffness(&gamma));
            let mut nominal = build(&presets::load("paper").unwrap());
            let mut other = nominal.clone();
            let mut v = PlantVariation::nominal(nominal.rotor(), 0.0);
            v.amb_negative_stiffness_scale = gamma.to_vec();
            nominal.set_plant(&v).unwrap();
            assert_eq!(nominal.rotor().ambs, other.rotor().ambs, "the rotor (the controllers' model) stays the rotor file's");
            let mut nominal_reference = build(&presets::load("paper").unwrap());
            let c = [0.5, 2.0, -0.3, 1.5, 0.2, 1.0];
            for s in [&mut reference, &mut nominal, &mut other, &mut nominal_reference] {
                s.set_currents(&c).unwrap();
            }
            let mut contact = false;
            for k in 0..200 {
                for s in [&mut reference, &mut nominal, &mut other, &mut nominal_reference] {
                    s.step().unwrap();
                }
                contact |= reference.tdb_forces().iter().any(|f| f.normal > 0.0);
                assert_eq!(reference.generalised_state(), nominal.generalised_state(), "{integrator:?} period {k}");
                assert_eq!(other.generalised_state(), nominal_reference.generalised_state(), "{integrator:?} period {k}: the clone stays nominal");
            }
            assert!(contact && reference.free_periods() > 0, "{integrator:?}: both free flight and contact were exercised");
            assert_ne!(reference.generalised_state(), other.generalised_state(), "{integrator:?}: k_s changed the motion");
            // The maps of γ are not offered to the nominal model, and back at γ = 1 the
            // simulation uses the nominal model's maps (the clone's, shared).
            other.adopt_maps(&nominal.shared_maps());
            nominal.set_plant(&PlantVariation::nominal(nominal.rotor(), 0.0)).unwrap();
            let state = other.snapshot();
            nominal.restore(state).unwrap();
            for _ in 0..20 {
                nominal.step().unwrap();
                other.step().unwrap();
                nominal_reference.step().unwrap();
            }
            assert_eq!(other.generalised_state(), nominal_reference.generalised_state(), "{integrator:?}: maps of γ were not adopted");
            assert_eq!(nominal.generalised_state(), other.generalised_state(), "{integrator:?}: back on the nominal model");
            if integrator == Integrator::Modal {
                assert_eq!(nominal.shared_maps().addresses(), other.shared_maps().addresses(), "the nominal maps are shared again");
            }
        }
    }

    /// The current limit saturates the plant's currents; the bias adds to the sensors exactly.
    #[test]
    fn limits_and_bias_act_on_the_plant() {
        let mut s = sim(Integrator::Hht);
        let rotor = s.rotor().clone();
        let mut v = PlantVariation::nominal(&rotor, 0.0);
        v.amb_max_current_scale = vec![0.5, 1.0, 2.0];
        v.sensor_bias_m = vec![1e-5, -2e-5, 0.0, 0.0, 3e-6, 0.0];
        let clean = s.sensors();
        s.set_plant(&v).unwrap();
        let biased = s.sensors();
        for k in 0..6 {
            assert_eq!(biased[k], clean[k] + v.sensor_bias_m[k]);
        }
        s.set_currents(&[1e3; 6]).unwrap();
        let i_max: Vec<f64> = rotor.ambs.iter().flat_map(|a| [a.max_current; 2]).collect();
        assert_eq!(s.currents(), &[0.5 * i_max[0], 0.5 * i_max[1], i_max[2], i_max[3], 2.0 * i_max[4], 2.0 * i_max[5]]);
    }
}
