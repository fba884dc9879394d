//! Scenarios built on the simulation: the paper's rotor drop.

pub mod drop;
pub mod dropdown;
