//! Built-in rotors. The TOML files live once, in the Python package (`rotor_gym/presets/`), and
//! are compiled into the core so Rust users and tests see the same files.

use crate::error::RotorError;
use crate::model::Rotor;
use crate::rotor_file;

/// (name, file text) of every preset.
pub const PRESETS: [(&str, &str); 3] = [
    ("paper", include_str!("../../../rotor_gym/presets/paper.toml")),
    ("ross-example", include_str!("../../../rotor_gym/presets/ross-example.toml")),
    ("uniform-beam", include_str!("../../../rotor_gym/presets/uniform-beam.toml")),
];

/// Names of the presets.
pub fn names() -> Vec<&'static str> {
    PRESETS.iter().map(|(n, _)| *n).collect()
}

/// Loads a preset by name.
pub fn load(name: &str) -> Result<Rotor, RotorError> {
    let (_, text) = PRESETS.iter().find(|(n, _)| *n == name).ok_or_else(|| RotorError::UnknownPreset {
        name: name.to_string(),
        available: names().join(", "),
    })?;
    Ok(rotor_file::parse(text, &format!("preset '{name}'"))?)
}
