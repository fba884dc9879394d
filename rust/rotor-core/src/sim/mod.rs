//! Time-domain simulation: full-order and Craig–Bampton reduced models, HHT-α integration
//! with the contact forces solved by Newton iteration on the local DoFs.

mod closed_loop;
mod equilibrium;
pub mod free_flight;
pub mod hht;
mod linear_model;
pub mod modal_flight;
pub mod modal_step;
pub mod options;
pub mod plant;
mod recording;
pub mod reduction;
pub mod shared_cache;
pub mod spec;
mod simulation;
pub mod structure;

pub use linear_model::LinearModel;
pub use options::{ModelKind, SimOptions};
pub use plant::PlantVariation;
pub use recording::Recording;
pub use spec::SimSpec;
pub use simulation::{SharedMaps, EnergyLog, SimSnapshot, SimState, Simulation, SpinState, TdbStats};
