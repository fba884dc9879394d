//! Rotor drop (paper §Procedure, steps 3–5): start levitated on the static AMB currents at
//! constant spin, cut AMB power at t = 0 and simulate the fall and bouncing on the TDBs.

use crate::error::RotorError;
use crate::forces::amb::FaultMode;
use crate::forces::tdb::TdbForce;
use crate::model::Rotor;
use crate::sim::{SimError, SimOptions, Simulation, TdbStats};
use serde::Serialize;

/// Peak loads of one TDB over the drop.
#[derive(Debug, Clone, Serialize)]
pub struct TdbReport {
    pub name: String,
    pub peak_force_n: f64,
    pub peak_fx_n: f64,
    pub peak_fy_n: f64,
    pub impacts_over_10kn: u32,
}

/// Time series sampled once per control period.
#[derive(Debug, Clone, Default, Serialize)]
pub struct DropTrace {
    pub time_s: Vec<f64>,
    /// Per TDB: displacement x, y (m) at the TDB node.
    pub tdb_x_m: Vec<Vec<f64>>,
    pub tdb_y_m: Vec<Vec<f64>>,
    /// Per TDB: force magnitude on the rotor (N).
    pub tdb_force_n: Vec<Vec<f64>>,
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
    #[serde(skip)]
    pub trace: DropTrace,
}

fn tdb_reports(rotor: &Rotor, stats: &[TdbStats]) -> Vec<TdbReport> {
    rotor
        .tdbs
        .iter()
        .zip(stats)
        .map(|(t, s)| TdbReport {
            name: t.name.clone(),
            peak_force_n: s.peak_force,
            peak_fx_n: s.peak_fx,
            peak_fy_n: s.peak_fy,
            impacts_over_10kn: s.impacts,
        })
        .collect()
}

fn record(trace: &mut DropTrace, sim: &Simulation) {
    trace.time_s.push(sim.time());
    let u = sim.local_displacements();
    let o = sim.local_dofs().tdb;
    for (i, f) in sim.tdb_forces().iter().enumerate() {
        trace.tdb_x_m[i].push(u[o + 2 * i]);
        trace.tdb_y_m[i].push(u[o + 2 * i + 1]);
        trace.tdb_force_n[i].push(magnitude(f));
    }
}

fn magnitude(f: &TdbForce) -> f64 {
    f.fx.hypot(f.fy)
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
    let periods = (duration / sim.options().control_period).round().max(1.0) as usize;
    let n_tdb = rotor.tdbs.len();
    let mut trace = DropTrace { tdb_x_m: vec![Vec::new(); n_tdb], tdb_y_m: vec![Vec::new(); n_tdb], tdb_force_n: vec![Vec::new(); n_tdb], ..Default::default() };
    record(&mut trace, &sim);
    let mut diverged = None;
    for _ in 0..periods {
        if let Err(SimError::Diverged(m)) = sim.step() {
            diverged = Some(m);
            break;
        }
        record(&mut trace, &sim);
    }
    Ok(DropReport {
        tdb: tdb_reports(sim.rotor(), sim.tdb_stats()),
        simulated_time_s: sim.time(),
        wall_time_s: started.elapsed().as_secs_f64(),
        model,
        steps: sim.steps(),
        static_currents_a,
        diverged,
        trace,
    })
}
