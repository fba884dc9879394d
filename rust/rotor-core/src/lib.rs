//! rotor-core: a flexible rotor on active magnetic bearings with touchdown bearings.
//!
//! Pure Rust, no Python. The model is built from a rotor file ([`rotor_file`]), discretised with
//! Timoshenko beam elements ([`fe`]) and analysed in the frequency domain ([`modal`]).
//!
//! Units are SI throughout (m, kg, s, N, rad). Spin speeds are rad/s inside the core; the user
//! interfaces (Python API, CLI) take Hz and convert once at the boundary.
//! The DoF order and sign convention are documented once, in [`fe::dofs`].

pub mod control;
pub mod env;
pub mod error;
pub mod fe;
pub mod forces;
pub mod interrupt;
pub mod modal;
pub mod model;
pub mod presets;
pub mod rotor_file;
pub mod scenario;
pub mod schema;
pub mod sim;

pub use error::{FileLocation, Result, RotorError, RotorFileError};
pub use model::Rotor;
