//! The observation vector (float32, normalised), written once here for every environment.
//!
//! With p = 2 n_amb sensor/actuator axes (p = 6 for the paper rotor), c the smallest TDB radial
//! clearance (m), ω_ref = 2π·100 rad/s, Ω_ref = 2π·150 rad/s:
//!
//! | index          | quantity                                   | normalisation          |
//! |----------------|--------------------------------------------|------------------------|
//! | 0 .. p         | sensor signals y (m) `[S₀x, S₀y, S₁x, …]`  | y / c                  |
//! | p .. 2p        | sensor rates (y_k − y_{k−1}) / T (m/s)     | ẏ / (c ω_ref)          |
//! | 2p .. 3p       | applied AMB currents i (A), last step      | i / i_max              |
//! | 3p             | spin speed Ω (rad/s)                       | Ω / Ω_ref              |
//! | 3p + 1         | AMB power on                               | 0 or 1                 |
//! | 3p + 2         | time since power returned t_r (s)          | min(t_r / 0.5 s, 1); 0 while off |
//! | 3p + 3 .. (privileged only) | generalised state q, then q̇ of the reduced model | q / c, q̇ / (c ω_ref) |
//!
//! Every entry is clipped to ±[`OBS_LIMIT`] (so observations always lie in the space) and a
//! non-finite value never leaves: the episode is flagged diverged and the last finite
//! observation is repeated.

use std::f64::consts::PI;

/// Observation bound: entries are clipped to [−OBS_LIMIT, OBS_LIMIT].
pub const OBS_LIMIT: f32 = 10.0;
/// Rate normalisation ω_ref (rad/s).
pub const RATE_REFERENCE: f64 = 2.0 * PI * 100.0;
/// Spin normalisation Ω_ref (rad/s).
pub const SPIN_REFERENCE: f64 = 2.0 * PI * 150.0;
/// Time-since-power-return normalisation (s).
pub const TIME_REFERENCE: f64 = 0.5;

/// Observation length for p axes, n generalised coordinates.
pub fn obs_dim(p: usize, n_generalised: usize, privileged: bool) -> usize {
    3 * p + 3 + if privileged { 2 * n_generalised } else { 0 }
}

/// Everything the observation is made of, in physical units.
pub struct ObsInputs<'a> {
    pub sensors: &'a [f64],
    pub previous_sensors: &'a [f64],
    pub currents: &'a [f64],
    pub max_current: &'a [f64],
    pub spin: f64,
    pub power_on: bool,
    pub time_since_power: f64,
    pub control_period: f64,
    pub clearance: f64,
    /// (q, q̇) when privileged.
    pub state: Option<(&'a [f64], &'a [f64])>,
}

/// Writes the observation into `out` (length [`obs_dim`]); returns false if any entry was not
/// finite (then `out` is left partly written and the caller must restore it).
pub fn write(inputs: &ObsInputs, out: &mut [f32]) -> bool {
    let c = inputs.clearance;
    let v_ref = c * RATE_REFERENCE;
    let p = inputs.sensors.len();
    let mut values = out.iter_mut();
    let mut finite = true;
    let mut push = |v: f64| {
        finite &= v.is_finite();
        if let Some(slot) = values.next() {
            *slot = (v as f32).clamp(-OBS_LIMIT, OBS_LIMIT);
        }
    };
    for k in 0..p {
        push(inputs.sensors[k] / c);
    }
    for k in 0..p {
        push((inputs.sensors[k] - inputs.previous_sensors[k]) / inputs.control_period / v_ref);
    }
    for k in 0..p {
        push(inputs.currents[k] / inputs.max_current[k]);
    }
    push(inputs.spin / SPIN_REFERENCE);
    push(if inputs.power_on { 1.0 } else { 0.0 });
    push(if inputs.power_on { (inputs.time_since_power / TIME_REFERENCE).min(1.0) } else { 0.0 });
    if let Some((q, v)) = inputs.state {
        q.iter().for_each(|&x| push(x / c));
        v.iter().for_each(|&x| push(x / v_ref));
    }
    finite
}
