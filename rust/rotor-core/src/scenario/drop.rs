//! Rotor drop (paper §Procedure, steps 3–5): start levitated on the static AMB currents at
//! constant spin, cut AMB power at t = 0 and simulate the fall and bouncing on the TDBs.

use crate::error::RotorError;
use crate::forces::amb::FaultMode;
use crate::model::{Rotor, TdbKind};
use crate::sim::{Recording, SimOptions, Simulation, TdbStats};
use serde::Serialize;

/// Peak loads of one TDB over the drop.
#[derive(Debug, Clone, Serialize)]
pub struct TdbReport {
    pub name: String,
    pub peak_force_n: f64,
    pub peak_fx_n: f64,
    pub peak_fy_n: f64,
    pub impacts_over_10kn: u32,
    /// Rolling-element TDBs only: race speed at the end (Hz).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub final_race_speed_hz: Option<f64>,
}

/// Speed history of a drop with spin dynamics (absent at constant speed).
#[derive(Debug, Clone, Serialize)]
pub struct SpinReport {
    /// Speed at the power loss (Hz).
    pub initial_speed_hz: f64,
    /// Speed at the end (Hz).
    pub final_speed_hz: f64,
    /// initial − final (Hz).
    pub speed_lost_hz: f64,
    /// Mean deceleration over the drop (Hz/s).
    pub mean_deceleration_hz_s: f64,
    /// Polar inertia I_p (kg m²).
    pub polar_inertia_kg_m2: f64,
    /// Energy dissipated by the sliding friction at the TDBs (J).
    pub friction_energy_j: f64,
    /// Energy dissipated by the races' drag (rolling TDBs) (J).
    pub race_drag_energy_j: f64,
}

/// The speed report of a run that started at `initial` (rad/s) `duration` seconds ago.
pub(crate) fn spin_report(sim: &Simulation, initial: f64, duration: f64) -> Option<SpinReport> {
    let inertia = sim.spin_inertia()?;
    let hz = |w: f64| w / (2.0 * std::f64::consts::PI);
    let log = sim.energy_log();
    Some(SpinReport {
        initial_speed_hz: hz(initial),
        final_speed_hz: hz(sim.spin()),
        speed_lost_hz: hz(initial - sim.spin()),
        mean_deceleration_hz_s: if duration > 0.0 { hz(initial - sim.spin()) / duration } else { 0.0 },
        polar_inertia_kg_m2: inertia,
        friction_energy_j: log.friction_j,
        race_drag_energy_j: log.race_drag_j,
    })
}

/// Outcome of a drop.
#[derive(Debug, Clone, Serialize)]
pub struct DropReport {
    pub tdb: Vec<TdbReport>,
    pub simulated_time_s: f64,
    pub wall_time_s: f64,
    pub model: String,
    pub steps: u64,
    /// Static currents before the drop (A), `[AMB₀ x, AMB₀ y, …]`.
    pub static_currents_a: Vec<f64>,
    /// Set if the simulation diverged (the report then covers the time until divergence).
    pub diverged: Option<String>,
    /// Speed history, with spin dynamics only.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub spin: Option<SpinReport>,
    /// Time series, once per control period from the power loss on.
    #[serde(skip)]
    pub trace: Recording,
}

pub(crate) fn tdb_reports(rotor: &Rotor, stats: &[TdbStats], race: &[f64]) -> Vec<TdbReport> {
    rotor
        .tdbs
        .iter()
        .zip(stats)
        .zip(race)
        .map(|((t, s), &w)| TdbReport {
            name: t.name.clone(),
            peak_force_n: s.peak_force,
            peak_fx_n: s.peak_fx,
            peak_fy_n: s.peak_fy,
            impacts_over_10kn: s.impacts,
            final_race_speed_hz: matches!(t.kind, TdbKind::Rolling(_)).then(|| w / (2.0 * std::f64::consts::PI)),
        })
        .collect()
}

/// Most control periods a recorded run keeps in memory (10⁷: 1000 s at 0.1 ms, ~2.4 GB of
/// recording for the paper rotor). Longer drops can only be a mistake of units.
pub const MAX_RECORDED_PERIODS: usize = 10_000_000;

pub(crate) fn check_recorded_periods(name: &'static str, periods: usize, period: f64) -> Result<(), RotorError> {
    if periods > MAX_RECORDED_PERIODS {
        return Err(RotorError::InvalidArgument {
            name,
            expected: format!("at most {:.0} s ({MAX_RECORDED_PERIODS} control periods of {period} s are kept in memory)", MAX_RECORDED_PERIODS as f64 * period),
            got: format!("{} s", periods as f64 * period),
        });
    }
    Ok(())
}

/// Runs a drop of `duration` seconds.
pub fn run_drop(rotor: &Rotor, options: SimOptions, duration: f64) -> Result<DropReport, RotorError> {
    if !(duration.is_finite() && duration > 0.0) {
        return Err(RotorError::InvalidArgument { name: "duration", expected: "a positive duration in s".into(), got: duration.to_string() });
    }
    let model = match options.model {
        crate::sim::ModelKind::Full { .. } => "full".to_string(),
        crate::sim::ModelKind::Reduced { .. } => "reduced".to_string(),
    };
    let started = std::time::Instant::now();
    let mut sim = Simulation::new(rotor, options)?;
    let static_currents_a = sim.levitate_static()?;
    sim.set_fault(FaultMode::PowerLoss);
    sim.reset_stats();
    let initial_spin = sim.spin();
    let periods = (duration / sim.options().control_period).round().max(1.0) as usize;
    check_recorded_periods("duration", periods, sim.options().control_period)?;
    let (trace, error) = sim.run_recorded(periods, None);
    if matches!(error, Some(RotorError::Interrupted { .. })) {
        return Err(RotorError::Interrupted { during: "the drop simulation" });
    }
    let diverged = error.map(|e| e.to_string());
    Ok(DropReport {
        spin: spin_report(&sim, initial_spin, sim.time()),
        tdb: tdb_reports(sim.rotor(), sim.tdb_stats(), sim.race_speeds()),
        simulated_time_s: sim.time(),
        wall_time_s: started.elapsed().as_secs_f64(),
        model,
        steps: sim.steps(),
        static_currents_a,
        diverged,
        trace,
    })
}
