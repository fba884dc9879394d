//! Error types of the core. Every error says what was expected and what was got.

use thiserror::Error;

/// Where in a rotor file an error sits: `[[shaft]] entry 2`, `[material]`, or the top level.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FileLocation {
    /// Table name without brackets (`shaft`, `material`); empty for the top level.
    pub table: String,
    /// Index of the entry in an array of tables (`[[shaft]]`), `None` for a plain table.
    pub index: Option<usize>,
    /// Offending key, if the error concerns one key.
    pub key: Option<String>,
}

impl std::fmt::Display for FileLocation {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let mut parts: Vec<String> = Vec::new();
        match (self.table.is_empty(), self.index) {
            (true, _) => parts.push("top level".to_string()),
            (false, Some(i)) => parts.push(format!("[[{}]] entry {i}", self.table)),
            (false, None) => parts.push(format!("[{}]", self.table)),
        }
        if let Some(key) = &self.key {
            parts.push(format!("key '{key}'"));
        }
        write!(f, "{}", parts.join(": "))
    }
}

/// A rotor file that cannot be turned into a model.
#[derive(Debug, Clone, Error)]
#[error("{source_name}: {location}: {message}")]
pub struct RotorFileError {
    /// File path or a caller-given source name (`<string>`).
    pub source_name: String,
    pub location: FileLocation,
    /// What was expected and what was got.
    pub message: String,
}

/// All errors of the core crate.
#[derive(Debug, Error)]
pub enum RotorError {
    #[error(transparent)]
    File(#[from] RotorFileError),
    #[error("cannot read rotor file {path}: {source}")]
    Io {
        path: String,
        #[source]
        source: std::io::Error,
    },
    #[error("unknown preset '{name}'; available presets: {available}")]
    UnknownPreset { name: String, available: String },
    #[error("invalid argument '{name}': expected {expected}, got {got}")]
    InvalidArgument { name: &'static str, expected: String, got: String },
    /// An option the schema does not have (Python: TypeError).
    #[error("got an unexpected keyword argument '{name}' (accepted: {accepted})")]
    UnknownArgument { name: String, accepted: String },
    /// An option of the wrong type (a string for a number, 2.5 for an integer).
    #[error("invalid argument '{name}': {detail}")]
    InvalidValue { name: String, detail: String },
    #[error("numerical failure in {what}: {detail}")]
    Numerical { what: &'static str, detail: String },
    /// A time integration diverged (non-finite state, runaway penetration, failed contact
    /// iteration); the simulation stays stopped.
    #[error("simulation diverged: {detail}")]
    Diverged { detail: String },
    /// The host asked the work to stop (Ctrl-C; see [`crate::interrupt`]).
    #[error("interrupted during {during}")]
    Interrupted { during: &'static str },
}

pub type Result<T> = std::result::Result<T, RotorError>;
