//! The paper's dropdown (paper §Procedure, Figs. 3–8): the rotor rests on the TDBs, a
//! controller levitates it, at `levitation_s` the AMB power is cut and the rotor drops.
//! Cases of a sweep run in parallel (rayon); each case is independent and deterministic, so a
//! batch gives bit-identical results to the same cases run one by one.

use super::drop::{spin_report, tdb_reports, SpinReport, TdbReport};
use crate::control::LinearController;
use crate::error::RotorError;
use crate::forces::amb::FaultMode;
use crate::model::Rotor;
use crate::interrupt::Watch;
use crate::sim::{Recording, SimOptions, Simulation};
use rayon::prelude::*;
use serde::Serialize;

/// Levitation phase of a dropdown (paper Fig. 3).
#[derive(Debug, Clone, Serialize)]
pub struct LevitationReport {
    /// Time after which every sensor stays within `band` of its final value (s).
    pub settling_time_s: f64,
    /// Settling band (m): 5 % of the smallest TDB clearance.
    pub settling_band_m: f64,
    /// Currents at the end of the levitation (A), `[AMB₀ x, AMB₀ y, …]`.
    pub final_currents_a: Vec<f64>,
    /// Sensor offsets at the end of the levitation (m).
    pub final_offsets_m: Vec<f64>,
    #[serde(skip)]
    pub trace: Recording,
}

/// Outcome of one dropdown.
#[derive(Debug, Clone, Serialize)]
pub struct DropdownReport {
    pub levitation: LevitationReport,
    pub tdb: Vec<TdbReport>,
    /// Time of the power loss (s).
    pub drop_time_s: f64,
    pub simulated_time_s: f64,
    pub steps: u64,
    pub diverged: Option<String>,
    /// Speed history of the drop (from the power loss), with spin dynamics only.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub spin: Option<SpinReport>,
    #[serde(skip)]
    pub drop_trace: Recording,
}

/// Settling time of recorded sensors: the first time after which all stay within `band` (m)
/// of their final values.
pub fn settling_time(rec: &Recording, band: f64) -> f64 {
    let Some(last) = rec.sensors_m.last() else { return 0.0 };
    let outside = rec
        .sensors_m
        .iter()
        .rposition(|y| y.iter().zip(last).any(|(a, b)| (a - b).abs() > band));
    match outside {
        Some(k) if k + 1 < rec.time_s.len() => rec.time_s[k + 1] - rec.time_s[0],
        Some(_) => f64::INFINITY,
        None => 0.0,
    }
}

/// One dropdown: rest on the TDBs → `controller` levitates for `levitation_s` → power loss →
/// `drop_s` of dropping.
pub fn run_dropdown(
    rotor: &Rotor,
    options: SimOptions,
    controller: &LinearController,
    levitation_s: f64,
    drop_s: f64,
) -> Result<DropdownReport, RotorError> {
    if !(levitation_s.is_finite() && levitation_s >= 0.0) {
        return Err(RotorError::InvalidArgument { name: "levitation_s", expected: "a duration in s, >= 0".into(), got: levitation_s.to_string() });
    }
    // drop_s = 0 is the levitation alone (`rotor-gym levitate`); the CLI refuses a dropdown
    // whose duration ends at the power cut, which would report all-zero TDB forces.
    if !(drop_s.is_finite() && drop_s >= 0.0) {
        return Err(RotorError::InvalidArgument { name: "drop_s", expected: "a drop duration in s, >= 0 (0: levitation only)".into(), got: drop_s.to_string() });
    }
    let mut controller = controller.clone();
    controller.reset();
    let mut sim = Simulation::new(rotor, options)?;
    sim.rest_on_tdbs()?;
    sim.set_fault(FaultMode::None);
    let period = sim.options().control_period;
    super::drop::check_recorded_periods("levitation_s", (levitation_s / period).round() as usize, period)?;
    super::drop::check_recorded_periods("drop_s", (drop_s / period).round() as usize, period)?;
    let (lev_trace, error) = sim.run_recorded((levitation_s / period).round() as usize, Some(&mut controller));
    let band = 0.05 * rotor.tdbs.iter().map(|t| t.clearance).fold(f64::INFINITY, f64::min);
    let levitation = LevitationReport {
        settling_time_s: settling_time(&lev_trace, band),
        settling_band_m: band,
        final_currents_a: sim.currents().to_vec(),
        final_offsets_m: lev_trace.sensors_m.last().cloned().unwrap_or_default(),
        trace: lev_trace,
    };
    let drop_time_s = sim.time();
    let initial_spin = sim.spin();
    let (drop_trace, error) = match error {
        Some(e) => (Recording::default(), Some(e)),
        None => {
            sim.set_fault(FaultMode::PowerLoss);
            sim.reset_stats();
            sim.run_recorded((drop_s / period).round() as usize, None)
        }
    };
    if matches!(error, Some(RotorError::Interrupted { .. })) {
        return Err(RotorError::Interrupted { during: "the dropdown simulation" });
    }
    Ok(DropdownReport {
        levitation,
        spin: spin_report(&sim, initial_spin, sim.time() - drop_time_s),
        tdb: tdb_reports(sim.rotor(), sim.tdb_stats(), sim.race_speeds()),
        drop_time_s,
        simulated_time_s: sim.time(),
        steps: sim.steps(),
        diverged: error.map(|e| e.to_string()),
        drop_trace,
    })
}

/// Runs every case in parallel; results in the order of `cases`.
pub fn run_dropdowns(
    rotor: &Rotor,
    cases: &[(SimOptions, LinearController)],
    levitation_s: f64,
    drop_s: f64,
) -> Vec<Result<DropdownReport, RotorError>> {
    let watch = Watch::current();
    cases.par_iter().map(|(o, c)| watch.armed(|| run_dropdown(rotor, o.clone(), c, levitation_s, drop_s))).collect()
}
