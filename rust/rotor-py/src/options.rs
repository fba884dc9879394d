//! Keyword arguments → the core's typed option schemas (`rotor_core::env::EnvConfig`,
//! `ResetOptions`, ...). Python values become JSON values here, strictly by type (a bool is
//! not a number, 2.5 is not an integer, "no" is not a bool: serde decides against the schema)
//! and the core deserialises and validates them; the errors name the argument.
//! NumPy scalars and arrays count as the Python numbers and lists they hold.

use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};
use serde_json::{Map, Number, Value};

/// A Python value as JSON; `path` names it in errors (`reward_weights.force`).
pub fn to_json(v: &Bound<'_, PyAny>, path: &str) -> PyResult<Value> {
    if v.is_none() {
        return Ok(Value::Null);
    }
    // NumPy scalars and arrays: their Python equivalent (`.item()` / `.tolist()`).
    let module = v.get_type().module().map(|m| m.to_string()).unwrap_or_default();
    if module == "numpy" && v.hasattr("tolist")? {
        return to_json(&v.call_method0("tolist")?, path);
    }
    if v.is_instance_of::<PyBool>() {
        return Ok(Value::Bool(v.extract()?));
    }
    if v.is_instance_of::<PyInt>() {
        if let Ok(i) = v.extract::<i64>() {
            return Ok(Value::from(i));
        }
        if let Ok(u) = v.extract::<u64>() {
            return Ok(Value::from(u));
        }
        return Err(PyValueError::new_err(format!("invalid argument '{path}': expected a number of at most 64 bits, got {v}")));
    }
    if v.is_instance_of::<PyFloat>() {
        let x: f64 = v.extract()?;
        return Number::from_f64(x)
            .map(Value::Number)
            .ok_or_else(|| PyValueError::new_err(format!("invalid argument '{path}': expected a finite number, got {x}")));
    }
    if v.is_instance_of::<PyString>() {
        return Ok(Value::String(v.extract()?));
    }
    if v.is_instance_of::<PyList>() || v.is_instance_of::<PyTuple>() {
        let mut out = Vec::new();
        for (i, item) in v.try_iter()?.enumerate() {
            out.push(to_json(&item?, &format!("{path}[{i}]"))?);
        }
        return Ok(Value::Array(out));
    }
    if let Ok(d) = v.cast::<PyDict>() {
        return Ok(Value::Object(object(d, path)?));
    }
    Err(PyValueError::new_err(format!("invalid argument '{path}': expected a number, a string, a bool, a list or a dict, got {}", v.get_type().name()?)))
}

/// A dict of arguments as a JSON object (keys must be strings).
pub fn object(d: &Bound<'_, PyDict>, path: &str) -> PyResult<Map<String, Value>> {
    let mut out = Map::new();
    for (k, v) in d.iter() {
        let key: String = k.extract().map_err(|_| PyTypeError::new_err(format!("{}keywords must be strings, got {k}", if path.is_empty() { String::new() } else { format!("{path}: ") })))?;
        let name = if path.is_empty() { key.clone() } else { format!("{path}.{key}") };
        out.insert(key, to_json(&v, &name)?);
    }
    Ok(out)
}
