//! Option schemas read from keyword arguments: a typed struct (serde + a JSON schema) over
//! defaults, with unknown names and wrong types reported by name. Used by the env
//! configuration ([`crate::env::EnvConfig`]) and the simulation arguments
//! ([`crate::sim::SimSpec`]).

use crate::error::RotorError;
use serde::de::DeserializeOwned;
use serde::Serialize;
use serde_json::{Map, Value};

/// `base` with the keys of `overrides` replaced. A key `base` does not serialise is
/// [`RotorError::UnknownArgument`] (listing the accepted ones); a value of the wrong type is
/// [`RotorError::InvalidValue`] naming its path.
pub fn overlay<T: Serialize + DeserializeOwned>(base: &T, overrides: Map<String, Value>) -> Result<T, RotorError> {
    let mut value = serde_json::to_value(base).expect("an option struct serialises");
    let target = value.as_object_mut().expect("an option struct is an object");
    for (key, v) in overrides {
        if !target.contains_key(&key) {
            let accepted = target.keys().cloned().collect::<Vec<_>>().join(", ");
            return Err(RotorError::UnknownArgument { name: key, accepted });
        }
        target.insert(key, v);
    }
    from_value(value)
}

/// Deserialises `value`; a wrong type is an [`RotorError::InvalidValue`] naming the path of
/// the field (`reward_weights.force`).
pub fn from_value<T: DeserializeOwned>(value: Value) -> Result<T, RotorError> {
    serde_path_to_error::deserialize(value).map_err(|e| RotorError::InvalidValue { name: e.path().to_string(), detail: e.inner().to_string() })
}

/// The JSON schema of `T` (descriptions from the doc comments, defaults, types).
pub fn schema<T: schemars::JsonSchema>() -> Value {
    serde_json::to_value(schemars::schema_for!(T)).expect("a schema serialises")
}
