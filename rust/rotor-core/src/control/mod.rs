//! Discrete-time controllers that run inside the simulation, one update per control period.

mod linear_controller;

pub use linear_controller::LinearController;
