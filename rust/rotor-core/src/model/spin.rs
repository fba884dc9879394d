use serde::Serialize;

/// What turns the rotor while its speed is a state ([`SpinDynamics`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, serde::Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum SpinDrive {
    /// The motor drive holds the speed while the AMBs are powered and controlled (fault mode
    /// none) and is off otherwise: the speed decays only during a power loss or a controller
    /// trip (the drive and the AMB amplifiers lose power together), and is held again at the
    /// value it fell to when the power returns. Default.
    #[default]
    #[serde(alias = "hold")]
    HoldWhilePowered,
    /// No speed control at all: the speed always follows the torques below.
    Free,
}

/// Spin speed as a state (issue 20, item 1): `I_p Ω̇ = Σ_TDB R_i F_t,i + T_drive − c_w Ω |Ω|`.
///
/// * I_p: polar moment of inertia of the whole rotor about its axis (kg m²), by default
///   [`crate::model::Rotor::polar_inertia`] (shaft elements with their added mass, plus discs);
/// * R_i F_t,i: torque of the friction force F_t (signed along the contact tangent t = ẑ × n) at
///   the journal radius R of TDB i: the force at the contact point R n of the journal gives
///   R n × F_t t = R F_t ẑ. F_t opposes the slip, so this decelerates the rotor;
/// * T_drive: constant torque about +z (N m) while the speed is not held (a brake is negative);
/// * c_w Ω |Ω|: aerodynamic windage drag, quadratic in the speed (c_w in N m s²).
///
/// Neglected: the Ω̇ terms of the lateral equations (I_p Ω̇ θ coupling, O(I_p Ω̇ θ) ≈ 1e-3 N m for
/// the `paper` rotor's spin-down) and the reaction of the gyroscopic moments on the spin (second
/// order in the tilt angles).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, serde::Deserialize)]
pub struct SpinDynamics {
    pub drive: SpinDrive,
    /// Constant torque about +z while the speed is not held (N m). Default 0.
    pub drive_torque: f64,
    /// Windage coefficient c_w (N m s²): drag torque −c_w Ω |Ω|. Default 0.
    pub windage_coefficient: f64,
    /// Polar inertia I_p (kg m²); `None`: the rotor's own ([`crate::model::Rotor::polar_inertia`]).
    pub polar_inertia: Option<f64>,
}

impl Default for SpinDynamics {
    fn default() -> Self {
        Self { drive: SpinDrive::HoldWhilePowered, drive_torque: 0.0, windage_coefficient: 0.0, polar_inertia: None }
    }
}
