//! Finite element model: Timoshenko shaft elements, rigid discs, supports, global assembly.

pub mod assembly;
pub mod disc_element;
pub mod dofs;
pub mod section;
pub mod shaft_element;

pub use assembly::{assemble, GlobalMatrices};
