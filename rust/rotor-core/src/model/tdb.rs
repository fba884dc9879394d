use serde::Serialize;

/// Touchdown (backup) bearing at a node: clearance, support spring-damper, Hertz contact with
/// Hunt–Crossley damping and friction (paper Eqs. 9–16). All defaults are paper Table 1 values
/// except `friction_velocity` (v_g, not given by the paper) and `clearance` (the paper's 0.2 mm
/// initial rest position), both documented in [`Tdb::default_params`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Tdb {
    /// Unique name, e.g. `TDB-CD1`.
    pub name: String,
    pub node: usize,
    /// Radial clearance c (m).
    pub clearance: f64,
    /// Rotor journal radius R at the TDB (m), used in the sliding velocity v_r = … + ω R.
    pub radius: f64,
    /// Support stiffness k_t (N/m).
    pub support_stiffness: f64,
    /// Support damping c_t (N s/m).
    pub support_damping: f64,
    /// Contact stiffness k_c (N/m^p).
    pub contact_stiffness: f64,
    /// Contact force exponent p (–).
    pub contact_exponent: f64,
    /// Penetration-rate exponent q of the damping term (–).
    pub damping_exponent: f64,
    /// Hunt–Crossley contact parameter λ (–); damping b = 1.5 λ k_c.
    pub contact_parameter: f64,
    /// Continuity parameter γ_k of the switch f(r_e) = arctan(π γ_k r_e)/π + 0.5 (1/m).
    pub switch_sharpness: f64,
    /// Dynamic friction coefficient μ_d (–).
    pub friction_dynamic: f64,
    /// Static friction coefficient μ_s (–).
    pub friction_static: f64,
    /// Friction regularisation velocity v_g (m/s).
    pub friction_velocity: f64,
}

impl Tdb {
    /// Defaults for every optional key of a `[[tdb]]` entry: paper Table 1, clearance 0.2 mm
    /// (paper §Procedure) and v_g = 0.01 m/s (assumed; the paper gives none).
    pub fn default_params(name: String, node: usize, radius: f64) -> Self {
        Self {
            name,
            node,
            clearance: 2.0e-4,
            radius,
            support_stiffness: 1.305e8,
            support_damping: 3.27e3,
            contact_stiffness: 2.02e9,
            contact_exponent: 10.0 / 9.0,
            damping_exponent: 1.0,
            contact_parameter: 0.08,
            switch_sharpness: 1.0e11,
            friction_dynamic: 0.1,
            friction_static: 0.2,
            friction_velocity: 0.01,
        }
    }
}
