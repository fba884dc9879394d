//! Domain randomisation (issue 15): per-episode ranges of the simulated plant's parameters —
//! AMB current stiffness k_i, negative (displacement) stiffness k_s and current limit i_max, sensor bias and noise level, TDB support
//! stiffness k_t and damping c_t, TDB dynamic friction μ_d — drawn at each reset and applied
//! to the simulation alone ([`crate::sim::plant`], where the physics and its exactness are
//! documented). The controllers see the nominal model only: the baseline LQR (designed in
//! Python on the rotor file, run in Rust in residual mode and during the settle phase), the
//! action scaling (a × nominal i_max) and the observation's normalisation all keep the rotor
//! file's values.
//!
//! The defaults are the nominal plant (degenerate ranges: scale 1, bias 0, the configured
//! `sensor_noise_m`, the rotor file's μ_d), so every episode of `RotorDrop-v0`/`-v1` is
//! unchanged bit for bit.
//!
//! Randomness: a second ChaCha8 stream of the episode ([`plant_stream`]): the same key as
//! the episode's stream (seeded by `reset(seed)`), stream number 1 instead of 0, and continued
//! by `reset()` without a seed. The episode's own draws (speed, unbalance, phase, power-loss
//! duration, noise seed) are therefore the same with or without randomisation. Each reset
//! draws, in this order and always all of them (so a fixed value does not shift the others):
//! k_i scale per AMB, i_max scale per AMB, bias per sensor channel, the noise level, then
//! k_t scale, c_t scale and μ_d per TDB, and last the k_s scale per AMB (added after the
//! others, so that their draws did not move). Every value is uniform in its range.

use super::config::{range_arg, Range, RangeArg};
use super::episode::ResetOptions;
use crate::error::RotorError;
use crate::model::Rotor;
use crate::sim::PlantVariation;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// Stream number of the plant draws in the episode's ChaCha8 key (the episode's own: 0).
pub const PLANT_STREAM: u64 = 1;
/// Largest scale of a nominal parameter.
pub const MAX_SCALE: f64 = 10.0;
/// Largest |sensor bias| (m): five clearances of the paper rotor.
pub const MAX_SENSOR_BIAS_M: f64 = 1e-3;
/// Largest sensor-noise standard deviation (m), as `sensor_noise_m`.
pub const MAX_SENSOR_NOISE_M: f64 = 1e-3;

/// The plant's ranges (constructor arguments, flattened into [`super::EnvConfig`]); a number
/// fixes the value. Scales multiply the rotor file's value.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(default)]
pub struct Randomisation {
    /// Domain randomisation: scale range of the AMB current stiffness k_i, drawn per AMB (the
    /// plant's force is scale x k_i x sat(i); the controllers keep the nominal k_i).
    #[serde(with = "range_arg")]
    #[schemars(with = "RangeArg")]
    pub amb_current_stiffness_scale_range: Range,
    /// Domain randomisation: scale range of the AMB current limit i_max, drawn per AMB (the
    /// plant saturates there; actions and observations keep the nominal i_max).
    #[serde(with = "range_arg")]
    #[schemars(with = "RangeArg")]
    pub amb_max_current_scale_range: Range,
    /// Domain randomisation: range of the additive sensor bias (m), drawn per sensor channel.
    #[serde(with = "range_arg")]
    #[schemars(with = "RangeArg")]
    pub sensor_bias_range_m: Range,
    /// Domain randomisation: range of the sensor-noise standard deviation (m), drawn per
    /// episode (None: `sensor_noise_m`).
    #[serde(with = "range_arg::option")]
    #[schemars(with = "Option<RangeArg>")]
    pub sensor_noise_range_m: Option<Range>,
    /// Domain randomisation: scale range of the TDB support stiffness k_t, drawn per TDB.
    #[serde(with = "range_arg")]
    #[schemars(with = "RangeArg")]
    pub tdb_support_stiffness_scale_range: Range,
    /// Domain randomisation: scale range of the TDB support damping c_t, drawn per TDB.
    #[serde(with = "range_arg")]
    #[schemars(with = "RangeArg")]
    pub tdb_support_damping_scale_range: Range,
    /// Domain randomisation: range of the TDB dynamic friction coefficient mu_d, drawn per TDB
    /// (None: the rotor file's); at most the TDBs' static mu_s.
    #[serde(with = "range_arg::option")]
    #[schemars(with = "Option<RangeArg>")]
    pub tdb_friction_dynamic_range: Option<Range>,
    /// Domain randomisation: scale range of the AMB negative (displacement) stiffness k_s,
    /// drawn per AMB (the plant's force is scale x k_s x + k_i i; the controllers keep the
    /// nominal k_s). A scale other than 1 gives the simulation its own stiffness matrices and
    /// period maps (an eigen-decomposition per speed and plant, a few ms per reset).
    #[serde(with = "range_arg")]
    #[schemars(with = "RangeArg")]
    pub amb_negative_stiffness_scale_range: Range,
}

impl Default for Randomisation {
    /// The nominal plant.
    fn default() -> Self {
        Self {
            amb_current_stiffness_scale_range: [1.0; 2],
            amb_max_current_scale_range: [1.0; 2],
            sensor_bias_range_m: [0.0; 2],
            sensor_noise_range_m: None,
            tdb_support_stiffness_scale_range: [1.0; 2],
            tdb_support_damping_scale_range: [1.0; 2],
            tdb_friction_dynamic_range: None,
            amb_negative_stiffness_scale_range: [1.0; 2],
        }
    }
}

fn check(name: &'static str, r: Range, min: f64, min_open: bool, max: f64, unit: &str) -> Result<(), RotorError> {
    let lo_ok = if min_open { r[0] > min } else { r[0] >= min };
    if !(r[0].is_finite() && r[1].is_finite() && lo_ok && r[0] <= r[1] && r[1] <= max) {
        let op = if min_open { "<" } else { "<=" };
        return Err(RotorError::InvalidArgument {
            name,
            expected: format!("a number or a pair (lo, hi) with {min} {op} lo <= hi <= {max} ({unit})"),
            got: format!("[{}, {}]", r[0], r[1]),
        });
    }
    Ok(())
}

fn uniform(rng: &mut ChaCha8Rng, r: Range) -> f64 {
    let u: f64 = rng.random();
    r[0] + (r[1] - r[0]) * u
}

/// The plant stream of an episode seeded with `seed` (see the module docs).
pub fn plant_stream(seed: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(PLANT_STREAM);
    rng
}

/// The plant stream of an episode never seeded ([`plant_stream`] of 0, as the episode's own).
pub fn unseeded_plant_stream() -> ChaCha8Rng {
    plant_stream(0)
}

impl Randomisation {
    /// Errors name the argument: scales 0 < lo <= hi <= 10, |bias| <= 1 mm, noise 0 to 1 mm,
    /// 0 <= mu_d <= 2.
    pub fn validate(&self) -> Result<(), RotorError> {
        check("amb_current_stiffness_scale_range", self.amb_current_stiffness_scale_range, 0.0, true, MAX_SCALE, "scale of the nominal k_i")?;
        check("amb_max_current_scale_range", self.amb_max_current_scale_range, 0.0, true, MAX_SCALE, "scale of the nominal i_max")?;
        check("amb_negative_stiffness_scale_range", self.amb_negative_stiffness_scale_range, 0.0, true, MAX_SCALE, "scale of the nominal k_s")?;
        let b = MAX_SENSOR_BIAS_M;
        check("sensor_bias_range_m", self.sensor_bias_range_m, -b, false, b, "m")?;
        if let Some(r) = self.sensor_noise_range_m {
            check("sensor_noise_range_m", r, 0.0, false, MAX_SENSOR_NOISE_M, "m")?;
        }
        check("tdb_support_stiffness_scale_range", self.tdb_support_stiffness_scale_range, 0.0, true, MAX_SCALE, "scale of the nominal k_t")?;
        check("tdb_support_damping_scale_range", self.tdb_support_damping_scale_range, 0.0, true, MAX_SCALE, "scale of the nominal c_t")?;
        if let Some(r) = self.tdb_friction_dynamic_range {
            check("tdb_friction_dynamic_range", r, 0.0, false, 2.0, "friction coefficient")?;
        }
        Ok(())
    }

    /// The checks that need the rotor: mu_d at most every TDB's mu_s (the Stribeck law falls
    /// from mu_s to mu_d).
    pub fn validate_for(&self, rotor: &Rotor) -> Result<(), RotorError> {
        let mu_s = rotor.tdbs.iter().map(|t| t.friction_static).fold(f64::INFINITY, f64::min);
        if let Some([lo, hi]) = self.tdb_friction_dynamic_range {
            if hi > mu_s {
                return Err(RotorError::InvalidArgument {
                    name: "tdb_friction_dynamic_range",
                    expected: format!("a range with hi <= the TDBs' static friction mu_s = {mu_s}"),
                    got: format!("[{lo}, {hi}]"),
                });
            }
        }
        Ok(())
    }

    /// Whether every range is the nominal value (no randomisation).
    pub fn is_nominal(&self) -> bool {
        *self == Self::default()
    }

    /// The ranges with `options`' overrides for one episode, validated.
    pub fn with_options(&self, o: &ResetOptions) -> Result<Self, RotorError> {
        let r = Self {
            amb_current_stiffness_scale_range: o.amb_current_stiffness_scale_range.unwrap_or(self.amb_current_stiffness_scale_range),
            amb_max_current_scale_range: o.amb_max_current_scale_range.unwrap_or(self.amb_max_current_scale_range),
            sensor_bias_range_m: o.sensor_bias_range_m.unwrap_or(self.sensor_bias_range_m),
            sensor_noise_range_m: o.sensor_noise_range_m.or(self.sensor_noise_range_m),
            tdb_support_stiffness_scale_range: o.tdb_support_stiffness_scale_range.unwrap_or(self.tdb_support_stiffness_scale_range),
            tdb_support_damping_scale_range: o.tdb_support_damping_scale_range.unwrap_or(self.tdb_support_damping_scale_range),
            tdb_friction_dynamic_range: o.tdb_friction_dynamic_range.or(self.tdb_friction_dynamic_range),
            amb_negative_stiffness_scale_range: o.amb_negative_stiffness_scale_range.unwrap_or(self.amb_negative_stiffness_scale_range),
        };
        r.validate()?;
        Ok(r)
    }

    /// One episode's plant (order of the draws: module docs); `sensor_noise`: the configured
    /// `sensor_noise_m` (used without a noise range).
    pub fn draw(&self, rng: &mut ChaCha8Rng, rotor: &Rotor, sensor_noise: f64) -> PlantVariation {
        let (na, nt) = (rotor.ambs.len(), rotor.tdbs.len());
        let mut per = |n: usize, r: Range| -> Vec<f64> { (0..n).map(|_| uniform(rng, r)).collect() };
        let amb_current_stiffness_scale = per(na, self.amb_current_stiffness_scale_range);
        let amb_max_current_scale = per(na, self.amb_max_current_scale_range);
        let sensor_bias_m = per(2 * na, self.sensor_bias_range_m);
        let noise = per(1, self.sensor_noise_range_m.unwrap_or([sensor_noise; 2]))[0];
        let tdb_support_stiffness_scale = per(nt, self.tdb_support_stiffness_scale_range);
        let tdb_support_damping_scale = per(nt, self.tdb_support_damping_scale_range);
        let mu = per(nt, self.tdb_friction_dynamic_range.unwrap_or([0.0; 2]));
        let tdb_friction_dynamic = match self.tdb_friction_dynamic_range {
            Some(_) => mu,
            None => rotor.tdbs.iter().map(|t| t.friction_dynamic).collect(),
        };
        let amb_negative_stiffness_scale = per(na, self.amb_negative_stiffness_scale_range);
        PlantVariation {
            amb_current_stiffness_scale,
            amb_max_current_scale,
            sensor_bias_m,
            // Without a range, exactly the configured value (not lo + 0 u).
            sensor_noise_m: if self.sensor_noise_range_m.is_some() { noise } else { sensor_noise },
            tdb_support_stiffness_scale,
            tdb_support_damping_scale,
            tdb_friction_dynamic,
            amb_negative_stiffness_scale,
        }
    }
}

impl ResetOptions {
    /// The plant ranges of one reset: `base` (the configuration's) with these options'
    /// overrides, validated.
    pub fn randomisation(&self, base: &Randomisation) -> Result<Randomisation, RotorError> {
        base.with_options(self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::presets;

    #[test]
    fn the_defaults_draw_the_nominal_plant() {
        let rotor = presets::load("paper").unwrap();
        let mut rng = plant_stream(3);
        for _ in 0..5 {
            assert_eq!(Randomisation::default().draw(&mut rng, &rotor, 1e-7), PlantVariation::nominal(&rotor, 1e-7));
        }
    }

    /// Every value in its range over many draws, the draws spread over the range, and the
    /// stream is not the episode's own (stream 1 of the same key).
    #[test]
    fn draws_honour_the_ranges() {
        let rotor = presets::load("paper").unwrap();
        let r = Randomisation {
            amb_current_stiffness_scale_range: [0.9, 1.1],
            amb_max_current_scale_range: [0.8, 1.0],
            sensor_bias_range_m: [-2e-5, 2e-5],
            sensor_noise_range_m: Some([0.0, 5e-7]),
            tdb_support_stiffness_scale_range: [0.7, 1.3],
            tdb_support_damping_scale_range: [0.7, 1.3],
            tdb_friction_dynamic_range: Some([0.05, 0.2]),
            amb_negative_stiffness_scale_range: [0.85, 1.15],
        };
        r.validate().unwrap();
        r.validate_for(&rotor).unwrap();
        let mut rng = plant_stream(1);
        let inside = |v: &[f64], [lo, hi]: Range| v.iter().all(|&x| lo <= x && x <= hi);
        let (mut ki_min, mut ki_max) = (f64::INFINITY, f64::NEG_INFINITY);
        for _ in 0..500 {
            let p = r.draw(&mut rng, &rotor, 1e-7);
            assert!(inside(&p.amb_current_stiffness_scale, [0.9, 1.1]));
            assert!(inside(&p.amb_max_current_scale, [0.8, 1.0]));
            assert!(inside(&p.sensor_bias_m, [-2e-5, 2e-5]) && p.sensor_bias_m.len() == 6);
            assert!(inside(&[p.sensor_noise_m], [0.0, 5e-7]));
            assert!(inside(&p.tdb_support_stiffness_scale, [0.7, 1.3]));
            assert!(inside(&p.tdb_support_damping_scale, [0.7, 1.3]));
            assert!(inside(&p.tdb_friction_dynamic, [0.05, 0.2]));
            assert!(inside(&p.amb_negative_stiffness_scale, [0.85, 1.15]) && p.amb_negative_stiffness_scale.len() == 3);
            ki_min = p.amb_current_stiffness_scale.iter().fold(ki_min, |m, &x| m.min(x));
            ki_max = p.amb_current_stiffness_scale.iter().fold(ki_max, |m, &x| m.max(x));
        }
        assert!(ki_min < 0.91 && ki_max > 1.09, "spread over the range: {ki_min} .. {ki_max}");
        let (mut own, mut plant) = (ChaCha8Rng::seed_from_u64(1), plant_stream(1));
        assert_ne!(own.random::<u64>(), plant.random::<u64>());
    }

    #[test]
    fn bad_ranges_are_refused_by_name() {
        let err = |r: Randomisation| r.validate().unwrap_err().to_string();
        let e = err(Randomisation { amb_current_stiffness_scale_range: [1.1, 0.9], ..Default::default() });
        assert!(e.contains("'amb_current_stiffness_scale_range'") && e.contains("lo <= hi"), "{e}");
        let e = err(Randomisation { tdb_support_damping_scale_range: [-0.1, 1.0], ..Default::default() });
        assert!(e.contains("'tdb_support_damping_scale_range'") && e.contains("0 < lo"), "{e}");
        let e = err(Randomisation { amb_negative_stiffness_scale_range: [0.0, 1.1], ..Default::default() });
        assert!(e.contains("'amb_negative_stiffness_scale_range'") && e.contains("0 < lo"), "{e}");
        let e = err(Randomisation { sensor_noise_range_m: Some([f64::NAN, 1e-7]), ..Default::default() });
        assert!(e.contains("'sensor_noise_range_m'"), "{e}");
        let rotor = presets::load("paper").unwrap();
        let e = Randomisation { tdb_friction_dynamic_range: Some([0.1, 0.3]), ..Default::default() }.validate_for(&rotor).unwrap_err().to_string();
        assert!(e.contains("'tdb_friction_dynamic_range'") && e.contains("mu_s"), "{e}");
    }
}
