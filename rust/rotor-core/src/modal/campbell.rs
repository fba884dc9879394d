use super::damped::{damped, ModalResult};
use crate::error::RotorError;
use crate::fe::GlobalMatrices;
use rayon::prelude::*;

/// Damped modes at each spin speed (rad/s), computed in parallel; results in the order given.
pub fn campbell(mats: &GlobalMatrices, speeds_rad_s: &[f64], modes: usize) -> Result<Vec<ModalResult>, RotorError> {
    speeds_rad_s.par_iter().map(|&w| damped(mats, w, modes)).collect()
}
