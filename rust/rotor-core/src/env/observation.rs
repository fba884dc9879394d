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
/// Spin normalisation Ω_ref (Hz).
pub const SPIN_REFERENCE_HZ: f64 = 150.0;
/// Spin normalisation Ω_ref (rad/s).
pub const SPIN_REFERENCE: f64 = 2.0 * PI * SPIN_REFERENCE_HZ;
/// Time-since-power-return normalisation (s).
pub const TIME_REFERENCE: f64 = 0.5;

/// One block of the observation: entries `start .. start + len`.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ObsBlock {
    pub name: &'static str,
    pub start: usize,
    pub len: usize,
    /// Physical unit before normalisation.
    pub unit: &'static str,
    /// What the entry is divided by (or how it is formed).
    pub normalised_by: &'static str,
    pub description: &'static str,
}

/// The observation layout (the table of the module docs) for p axes and n generalised
/// coordinates; [`write`] fills the blocks in this order.
pub fn layout(p: usize, n_generalised: usize, privileged: bool) -> Vec<ObsBlock> {
    let blocks: [(&'static str, usize, &'static str, &'static str, &'static str); 8] = [
        ("sensors", p, "m", "c", "sensor signals S0x, S0y, S1x, ..."),
        ("sensor_rates", p, "m/s", "c * 2 pi * 100 rad/s", "sensor rates (y_k - y_k-1) / T"),
        ("currents", p, "A", "i_max", "applied AMB currents in the last step (x, y per AMB)"),
        ("spin", 1, "rad/s", "2 pi * 150 rad/s", "spin speed"),
        ("power_on", 1, "-", "0 or 1", "AMB power on"),
        ("time_since_power", 1, "s", "0.5 s, capped at 1; 0 while off", "time since power returned"),
        ("state_q", if privileged { n_generalised } else { 0 }, "m", "c", "(privileged_obs=True) reduced-model coordinates q"),
        ("state_v", if privileged { n_generalised } else { 0 }, "m/s", "c * 2 pi * 100 rad/s", "(privileged_obs=True) their rates q'"),
    ];
    let mut start = 0;
    blocks
        .into_iter()
        .filter(|b| b.1 > 0)
        .map(|(name, len, unit, normalised_by, description)| {
            let b = ObsBlock { name, start, len, unit, normalised_by, description };
            start += len;
            b
        })
        .collect()
}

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

#[cfg(test)]
mod tests {
    use super::*;

    /// `write` fills the blocks of `layout` in order: each block gets its own input value.
    #[test]
    fn write_follows_the_layout() {
        let (p, n) = (4, 3);
        let c = 2e-4;
        let sensors = vec![1.0 * c; p];
        let previous = vec![1.0 * c - 2.0 * c * RATE_REFERENCE * 1e-3; p];
        let (currents, max_current) = (vec![3.0; p], vec![10.0; p]);
        let (q, v) = (vec![4.0 * c; n], vec![5.0 * c * RATE_REFERENCE; n]);
        let inputs = ObsInputs {
            sensors: &sensors, previous_sensors: &previous, currents: &currents, max_current: &max_current,
            spin: 0.5 * SPIN_REFERENCE, power_on: true, time_since_power: 0.25, control_period: 1e-3, clearance: c,
            state: Some((&q, &v)),
        };
        let mut out = vec![0f32; obs_dim(p, n, true)];
        assert!(write(&inputs, &mut out));
        let expected = [("sensors", 1.0), ("sensor_rates", 2.0), ("currents", 0.3), ("spin", 0.5), ("power_on", 1.0),
                        ("time_since_power", 0.5), ("state_q", 4.0), ("state_v", 5.0)];
        let blocks = layout(p, n, true);
        assert_eq!(blocks.iter().map(|b| b.name).collect::<Vec<_>>(), expected.iter().map(|e| e.0).collect::<Vec<_>>());
        assert_eq!(blocks.last().map(|b| b.start + b.len), Some(out.len()));
        for (b, (_, value)) in blocks.iter().zip(expected) {
            for x in &out[b.start..b.start + b.len] {
                assert!((*x as f64 - value).abs() < 1e-5, "{}: {x} != {value}", b.name);
            }
        }
        assert_eq!(layout(p, n, false).last().map(|b| b.start + b.len), Some(obs_dim(p, n, false)));
    }
}
