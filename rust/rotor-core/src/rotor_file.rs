//! Rotor files: TOML, SI units, nodes numbered from 0 along +z (format in `docs/rotor-file.md`).
//!
//! Parsing is strict. Unknown keys, missing required keys, wrong types, non-positive lengths or
//! diameters, inner ≥ outer diameter, nodes out of range and duplicate names are all errors that
//! name the file, the table, the entry index and the key, with the expected value.
//!
//! Two stages: serde reads the file into the raw `File*` structs (every field optional, unknown
//! keys rejected, types checked); [`validate`] then checks values and builds the [`Rotor`] with
//! the defaults of [`crate::model`].

use crate::error::{FileLocation, RotorError, RotorFileError};
use crate::model::{Amb, Amplifier, AmplifierSettings, CurrentLoop, Disc, Material, RayleighDamping, RollingElement, Rotor, ShaftElement, SpinDrive, SpinDynamics, Support, Tdb, TdbKind, Unbalance};
use serde::Deserialize;
use std::collections::HashSet;
use std::path::Path;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct FileRotor {
    name: Option<String>,
    material: Option<FileMaterial>,
    shaft: Option<Vec<FileShaft>>,
    disc: Option<Vec<FileDisc>>,
    damping: Option<FileDamping>,
    support: Option<Vec<FileSupport>>,
    amb: Option<Vec<FileAmb>>,
    tdb: Option<Vec<FileTdb>>,
    unbalance: Option<FileUnbalance>,
    spin: Option<FileSpin>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct FileSpin {
    drive: Option<String>,
    drive_torque: Option<f64>,
    windage_coefficient: Option<f64>,
    polar_inertia: Option<f64>,
}

#[derive(Debug, Deserialize, Default, Clone, Copy)]
#[serde(deny_unknown_fields)]
struct FileMaterial {
    youngs_modulus: Option<f64>,
    shear_modulus: Option<f64>,
    density: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct FileShaft {
    length: Option<f64>,
    outer_diameter: Option<f64>,
    inner_diameter: Option<f64>,
    count: Option<i64>,
    added_mass_per_length: Option<f64>,
    youngs_modulus: Option<f64>,
    shear_modulus: Option<f64>,
    density: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct FileDisc {
    node: Option<i64>,
    mass: Option<f64>,
    polar_inertia: Option<f64>,
    diametral_inertia: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct FileDamping {
    rayleigh_alpha: Option<f64>,
    rayleigh_beta: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct FileSupport {
    node: Option<i64>,
    kxx: Option<f64>,
    kyy: Option<f64>,
    cxx: Option<f64>,
    cyy: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct FileAmb {
    name: Option<String>,
    node: Option<i64>,
    sensor_node: Option<i64>,
    displacement_stiffness: Option<f64>,
    current_stiffness: Option<f64>,
    max_current: Option<f64>,
    air_gap: Option<f64>,
    bias_current: Option<f64>,
    inductance: Option<f64>,
    resistance: Option<f64>,
    bus_voltage: Option<f64>,
    current_loop: Option<String>,
    current_loop_bandwidth: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct FileTdb {
    name: Option<String>,
    node: Option<i64>,
    clearance: Option<f64>,
    radius: Option<f64>,
    support_stiffness: Option<f64>,
    support_damping: Option<f64>,
    contact_stiffness: Option<f64>,
    contact_exponent: Option<f64>,
    damping_exponent: Option<f64>,
    contact_parameter: Option<f64>,
    switch_sharpness: Option<f64>,
    friction_dynamic: Option<f64>,
    friction_static: Option<f64>,
    friction_velocity: Option<f64>,
    kind: Option<String>,
    race_inertia: Option<f64>,
    bearing_friction: Option<f64>,
    race_drag_torque: Option<f64>,
    race_viscous_drag: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct FileUnbalance {
    node: Option<i64>,
    magnitude: Option<f64>,
    phase: Option<f64>,
}

/// Tables that are arrays of tables (`[[shaft]]`); the others are plain tables (`[material]`).
const ARRAY_TABLES: [&str; 5] = ["shaft", "disc", "support", "amb", "tdb"];
/// Plain tables (`[material]`).
const PLAIN_TABLES: [&str; 4] = ["material", "damping", "unbalance", "spin"];

/// Most shaft elements a model may have (all `[[shaft]]` counts together): 1000 elements are
/// 4004 DoFs, dense n×n matrices of 128 MB each and a 8008×8008 state matrix for the damped
/// modal analysis. Larger files are refused before anything is allocated.
pub const MAX_ELEMENTS: i64 = 1000;

/// What a key accepts; the check [`Ctx::number`] (and the node, count and string checks) apply.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Accepts {
    /// A finite number > 0, at most `max`.
    Positive,
    /// A finite number ≥ 0, at most `max`.
    NonNegative,
    /// A finite number of magnitude at most `max`.
    Finite,
    /// An integer node number from 0 to the last node.
    Node,
    /// A positive integer number of shaft elements (the model-size bound [`MAX_ELEMENTS`] applies).
    Count,
    /// A non-empty string, or one of the values named in `expected`.
    Text,
}

/// Whether an entry must give a key.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Need {
    Required,
    /// May be left out: the model has no such parameter then (e.g. the bias-flux AMB's air gap).
    Optional,
    /// A default applies when left out (from [`crate::model`]; a shaft's material keys default
    /// to [material]).
    Defaulted,
}

/// One key of a rotor-file table: the only place that says what it accepts. `max` is the largest
/// accepted value (SI): values beyond can only be a unit or typing mistake, and would overflow the
/// FE matrices (a 1e308 m length) or wreck their conditioning (a 1e200 kg disc); generous, several
/// orders of magnitude above any machine this model describes. `expected` is what error messages
/// say the key expects (missing key, wrong type, bad value).
#[derive(Debug)]
struct Key {
    name: &'static str,
    accepts: Accepts,
    need: Need,
    max: f64,
    expected: &'static str,
}

const fn row(name: &'static str, accepts: Accepts, need: Need, max: f64, expected: &'static str) -> Key {
    Key { name, accepts, need, max, expected }
}

use Accepts::{Count, Finite, NonNegative, Node, Positive, Text};
use Need::{Defaulted, Optional, Required};
const UNBOUNDED: f64 = f64::INFINITY;
const NODE: &str = "an integer node number from 0 to the last node";

/// Top-level keys.
const TOP_KEYS: &[Key] = &[row("name", Text, Required, UNBOUNDED, "a string")];
/// `[material]`: the defaults of every `[[shaft]]` entry.
const MATERIAL_KEYS: &[Key] = &[
    row("youngs_modulus", Positive, Optional, 1e13, "a positive modulus in Pa"),
    row("shear_modulus", Positive, Optional, 1e13, "a positive modulus in Pa"),
    row("density", Positive, Optional, 1e5, "a positive density in kg/m^3"),
];
const SHAFT_KEYS: &[Key] = &[
    row("length", Positive, Required, 100.0, "a positive length in m"),
    row("outer_diameter", Positive, Required, 10.0, "a positive diameter in m"),
    row("inner_diameter", NonNegative, Defaulted, 10.0, "a diameter in m, >= 0 and below outer_diameter"),
    row("count", Count, Defaulted, UNBOUNDED, "a positive integer number of elements"),
    row("added_mass_per_length", NonNegative, Defaulted, 1e6, "a mass per length in kg/m, >= 0"),
    row("youngs_modulus", Positive, Defaulted, 1e13, "a positive modulus in Pa"),
    row("shear_modulus", Positive, Defaulted, 1e13, "a positive modulus in Pa"),
    row("density", Positive, Defaulted, 1e5, "a positive density in kg/m^3"),
];
const DISC_KEYS: &[Key] = &[
    row("node", Node, Required, UNBOUNDED, NODE),
    row("mass", Positive, Required, 1e6, "a positive mass in kg"),
    row("polar_inertia", NonNegative, Required, 1e7, "a moment of inertia in kg m^2, >= 0"),
    row("diametral_inertia", NonNegative, Required, 1e7, "a moment of inertia in kg m^2, >= 0"),
];
const DAMPING_KEYS: &[Key] = &[
    row("rayleigh_alpha", NonNegative, Defaulted, 1e6, "a mass-proportional damping coefficient in 1/s, >= 0"),
    row("rayleigh_beta", NonNegative, Defaulted, 1.0, "a stiffness-proportional damping coefficient in s, >= 0"),
];
const SUPPORT_KEYS: &[Key] = &[
    row("node", Node, Required, UNBOUNDED, NODE),
    row("kxx", NonNegative, Required, 1e13, "a stiffness in N/m, >= 0"),
    row("kyy", NonNegative, Required, 1e13, "a stiffness in N/m, >= 0"),
    row("cxx", NonNegative, Defaulted, 1e10, "a damping coefficient in N s/m, >= 0"),
    row("cyy", NonNegative, Defaulted, 1e10, "a damping coefficient in N s/m, >= 0"),
];
const AMB_KEYS: &[Key] = &[
    row("name", Text, Required, UNBOUNDED, "a string"),
    row("node", Node, Required, UNBOUNDED, NODE),
    row("sensor_node", Node, Required, UNBOUNDED, NODE),
    row("displacement_stiffness", Positive, Defaulted, 1e13, "a positive displacement stiffness factor in N/m"),
    row("current_stiffness", Positive, Defaulted, 1e8, "a positive current stiffness factor in N/A"),
    row("max_current", Positive, Required, 1e4, "a positive current limit in A"),
    row("air_gap", Positive, Optional, 0.1, "a positive air gap in m"),
    row("bias_current", Positive, Optional, 1e4, "a positive bias current in A"),
    row("inductance", Positive, Optional, 10.0, "a positive coil inductance in H"),
    row("resistance", NonNegative, Defaulted, 1e3, "a coil resistance in ohm, >= 0"),
    row("bus_voltage", Positive, Defaulted, 1e5, "a positive bus voltage in V"),
    row("current_loop", Text, Defaulted, UNBOUNDED, "'ideal' or 'pi'"),
    row("current_loop_bandwidth", Positive, Defaulted, 1e6, "a positive current-loop bandwidth in Hz"),
];
const TDB_KEYS: &[Key] = &[
    row("name", Text, Required, UNBOUNDED, "a string"),
    row("node", Node, Required, UNBOUNDED, NODE),
    row("radius", Positive, Required, 10.0, "a positive journal radius in m"),
    row("clearance", Positive, Defaulted, 0.1, "a positive radial clearance in m"),
    row("support_stiffness", Positive, Defaulted, 1e13, "a positive stiffness in N/m"),
    row("support_damping", NonNegative, Defaulted, 1e10, "a damping coefficient in N s/m, >= 0"),
    row("contact_stiffness", Positive, Defaulted, 1e16, "a positive contact stiffness in N/m^p"),
    row("contact_exponent", Positive, Defaulted, 10.0, "a positive exponent"),
    row("damping_exponent", Positive, Defaulted, 10.0, "a positive exponent"),
    row("contact_parameter", NonNegative, Defaulted, 1e3, "a contact parameter lambda >= 0"),
    row("switch_sharpness", Positive, Defaulted, 1e16, "a positive continuity parameter gamma_k in 1/m"),
    row("friction_dynamic", NonNegative, Defaulted, 10.0, "a friction coefficient >= 0 and <= friction_static"),
    row("friction_static", NonNegative, Defaulted, 10.0, "a friction coefficient >= friction_dynamic"),
    row("friction_velocity", Positive, Defaulted, 1e3, "a positive regularisation velocity in m/s"),
    row("kind", Text, Defaulted, UNBOUNDED, "'sleeve' or 'rolling'"),
    row("race_inertia", Positive, Defaulted, 1e3, "a positive race polar inertia in kg m^2"),
    row("bearing_friction", NonNegative, Defaulted, 1.0, "a rolling friction coefficient mu_b >= 0"),
    row("race_drag_torque", NonNegative, Defaulted, 1e6, "a drag torque in N m, >= 0"),
    row("race_viscous_drag", NonNegative, Defaulted, 1e6, "a viscous drag coefficient in N m s, >= 0"),
];
const UNBALANCE_KEYS: &[Key] = &[
    row("node", Node, Required, UNBOUNDED, NODE),
    row("magnitude", NonNegative, Required, 1e3, "an unbalance m e in kg m, >= 0"),
    row("phase", Finite, Defaulted, UNBOUNDED, "a phase in rad"),
];
const SPIN_KEYS: &[Key] = &[
    row("drive", Text, Defaulted, UNBOUNDED, "'hold_while_powered' or 'free'"),
    row("drive_torque", Finite, Defaulted, 1e7, "a torque in N m (negative brakes), |value| bounded"),
    row("windage_coefficient", NonNegative, Defaulted, 1e3, "a windage coefficient c_w in N m s^2, >= 0"),
    row("polar_inertia", Positive, Optional, 1e7, "a moment of inertia in kg m^2, >= 0"),
];

/// Every table's keys ("": the top level).
const TABLE_KEYS: [(&str, &[Key]); 10] = [
    ("", TOP_KEYS), ("material", MATERIAL_KEYS), ("shaft", SHAFT_KEYS), ("disc", DISC_KEYS), ("damping", DAMPING_KEYS),
    ("support", SUPPORT_KEYS), ("amb", AMB_KEYS), ("tdb", TDB_KEYS), ("unbalance", UNBALANCE_KEYS), ("spin", SPIN_KEYS),
];

fn keys_of(table: &str) -> &'static [Key] {
    TABLE_KEYS.iter().find(|(name, _)| *name == table).map_or(&[], |(_, keys)| keys)
}

/// The row of `key` in `table` (None for a key no table has).
fn key_spec(table: &str, key: &str) -> Option<&'static Key> {
    keys_of(table).iter().find(|k| k.name == key)
}

/// What a key expects, for error messages (missing key, wrong type, bad value).
fn expected_for(table: &str, key: &str) -> &'static str {
    key_spec(table, key).map_or("a valid value", |k| k.expected)
}

/// Builds errors that carry the file name and the current table/entry, and checks values
/// against the table's [`Key`] rows.
struct Ctx<'a> {
    source: &'a str,
    table: &'static str,
    index: Option<usize>,
}

impl<'a> Ctx<'a> {
    fn new(source: &'a str, table: &'static str, index: Option<usize>) -> Self {
        Self { source, table, index }
    }

    fn error(&self, key: Option<&str>, message: String) -> RotorFileError {
        RotorFileError {
            source_name: self.source.to_string(),
            location: FileLocation {
                table: self.table.to_string(),
                index: self.index,
                key: key.map(str::to_string),
            },
            message,
        }
    }

    /// The row of `key` in this table; a key without a row is a bug in this file (debug builds
    /// panic; release builds check it as an unbounded finite number).
    fn spec(&self, key: &str) -> &'static Key {
        const UNKNOWN: Key = row("", Finite, Optional, UNBOUNDED, "a valid value");
        key_spec(self.table, key).unwrap_or_else(|| {
            debug_assert!(false, "no row for key '{key}' in the keys of [{}]", self.table);
            &UNKNOWN
        })
    }

    fn expected(&self, key: &str) -> &'static str {
        self.spec(key).expected
    }

    fn bad(&self, key: &str, got: impl std::fmt::Display) -> RotorFileError {
        self.error(Some(key), format!("expected {}, got {got}", self.expected(key)))
    }

    fn present<T>(&self, key: &str, value: Option<T>) -> Result<T, RotorFileError> {
        value.ok_or_else(|| self.error(Some(key), format!("required key is missing; expected {}", self.expected(key))))
    }

    /// A required number, checked as its row says.
    fn required(&self, key: &str, value: Option<f64>) -> Result<f64, RotorFileError> {
        debug_assert_eq!(self.spec(key).need, Required, "[{}] {key}", self.table);
        self.number(key, self.present(key, value)?)
    }

    /// A number with a default, checked as its row says (the default too).
    fn or(&self, key: &str, value: Option<f64>, default: f64) -> Result<f64, RotorFileError> {
        debug_assert_eq!(self.spec(key).need, Defaulted, "[{}] {key}", self.table);
        self.number(key, value.unwrap_or(default))
    }

    /// An optional number, checked as its row says when given.
    fn optional(&self, key: &str, value: Option<f64>) -> Result<Option<f64>, RotorFileError> {
        debug_assert_eq!(self.spec(key).need, Optional, "[{}] {key}", self.table);
        value.map(|v| self.number(key, v)).transpose()
    }

    /// `v` checked against the key's row: sign, finiteness and [`Key::max`].
    fn number(&self, key: &str, v: f64) -> Result<f64, RotorFileError> {
        match self.spec(key).accepts {
            Positive if v.is_finite() && v > 0.0 => self.bounded(key, v),
            NonNegative if v.is_finite() && v >= 0.0 => self.bounded(key, v),
            Finite if v.is_finite() => self.bounded(key, v.abs()).map(|_| v),
            accepts => {
                debug_assert!(matches!(accepts, Positive | NonNegative | Finite), "[{}] {key} is not a number", self.table);
                Err(self.bad(key, v))
            }
        }
    }

    /// At most the key's [`Key::max`].
    fn bounded(&self, key: &str, v: f64) -> Result<f64, RotorFileError> {
        let limit = self.spec(key).max;
        if v <= limit {
            Ok(v)
        } else {
            Err(self.error(Some(key), format!("expected {}, at most {limit:e} (a larger value can only be a mistake of units), got {v}", self.expected(key))))
        }
    }

    fn required_string(&self, key: &str, value: &Option<String>) -> Result<String, RotorFileError> {
        match value {
            Some(s) if !s.trim().is_empty() => Ok(s.clone()),
            Some(_) => Err(self.bad(key, "an empty string")),
            None => Err(self.error(Some(key), format!("required key is missing; expected {}", self.expected(key)))),
        }
    }

    fn node(&self, key: &str, v: Option<i64>, n_nodes: usize) -> Result<usize, RotorFileError> {
        let v = self.present(key, v)?;
        if v >= 0 && (v as u64) < n_nodes as u64 {
            Ok(v as usize)
        } else {
            Err(self.error(
                Some(key),
                format!("expected a node number from 0 to {} (the rotor has {n_nodes} nodes), got {v}", n_nodes - 1),
            ))
        }
    }
}

/// Reads and validates a rotor file. Errors name the file path.
pub fn load(path: &Path) -> Result<Rotor, RotorError> {
    let text = std::fs::read_to_string(path)
        .map_err(|source| RotorError::Io { path: path.display().to_string(), source })?;
    Ok(parse(&text, &path.display().to_string())?)
}

/// Parses and validates rotor-file text; `source` names it in error messages.
pub fn parse(text: &str, source: &str) -> Result<Rotor, RotorFileError> {
    let raw = deserialize(text, source)?;
    validate(raw, source)
}

fn deserialize(text: &str, source: &str) -> Result<FileRotor, RotorFileError> {
    let syntax_error = |e: toml::de::Error| RotorFileError {
        source_name: source.to_string(),
        location: FileLocation { table: String::new(), index: None, key: None },
        message: format!("TOML syntax error: {}", e.message().trim()) + &line_of(text, e.span()),
    };
    let de = toml::Deserializer::parse(text).map_err(syntax_error)?;
    serde_path_to_error::deserialize(de).map_err(|e| {
        let mut table = String::new();
        let mut index = None;
        let mut key = None;
        for seg in e.path().iter() {
            match seg {
                serde_path_to_error::Segment::Map { key: k } => {
                    if table.is_empty() && (ARRAY_TABLES.contains(&k.as_str())
                        || PLAIN_TABLES.contains(&k.as_str()))
                    {
                        table = k.clone();
                    } else {
                        key = Some(k.clone());
                    }
                }
                serde_path_to_error::Segment::Seq { index: i } => index = Some(*i),
                _ => {}
            }
        }
        let inner = e.into_inner();
        if PLAIN_TABLES.contains(&table.as_str()) && index.is_some() {
            // `[[unbalance]]` where `[unbalance]` is meant: serde would only say "expected i64".
            return RotorFileError {
                source_name: source.to_string(),
                location: FileLocation { table: table.clone(), index: None, key: None },
                message: format!("expected a single [{table}] table, got an array of tables [[{table}]]") + &line_of(text, inner.span()),
            };
        }
        let msg = inner.message().trim().to_string();
        // serde reports unknown/missing fields with backticks; name the key in our style.
        let message = if let Some(rest) = msg.strip_prefix("unknown field `") {
            let (name, tail) = rest.split_once('`').unwrap_or((rest, ""));
            key = Some(name.to_string());
            format!("unknown key{}", tail.replace('`', "'"))
        } else if let Some(k) = key.as_deref() {
            format!("expected {}, got {}", expected_for(&table, k), msg.replace('`', "'"))
        } else {
            msg.replace('`', "'")
        };
        let in_array = ARRAY_TABLES.contains(&table.as_str());
        if in_array && index.is_none() && key.is_none() {
            // e.g. `shaft = 3`: the table itself has the wrong type.
            key = Some(table.clone());
            table.clear();
        }
        RotorFileError {
            source_name: source.to_string(),
            location: FileLocation { table, index, key },
            message: message + &line_of(text, inner.span()),
        }
    })
}

/// " (line N)" for a byte span, or nothing.
fn line_of(text: &str, span: Option<std::ops::Range<usize>>) -> String {
    match span {
        Some(s) if s.start <= text.len() => {
            format!(" (line {})", text[..s.start].matches('\n').count() + 1)
        }
        _ => String::new(),
    }
}

fn validate(raw: FileRotor, source: &str) -> Result<Rotor, RotorFileError> {
    let name = Ctx::new(source, "", None).required_string("name", &raw.name)?;
    let default_material = raw.material.unwrap_or_default();
    check_material(&Ctx::new(source, "material", None), &default_material)?;
    let elements = shaft_elements(source, &raw.shaft.unwrap_or_default(), &default_material)?;
    let n_nodes = elements.len() + 1;
    let discs = each(source, "disc", raw.disc, |ctx, d| disc(ctx, d, n_nodes))?;
    let damping = match raw.damping {
        None => RayleighDamping::default(),
        Some(d) => damping(&Ctx::new(source, "damping", None), &d)?,
    };
    let supports = each(source, "support", raw.support, |ctx, s| support(ctx, s, n_nodes))?;
    let mut names: HashSet<String> = HashSet::new(); // of AMBs and TDBs together
    let ambs = each(source, "amb", raw.amb, |ctx, a| amb(ctx, a, n_nodes, &mut names))?;
    let mut tdbs: Vec<Tdb> = Vec::new();
    for (i, t) in raw.tdb.unwrap_or_default().iter().enumerate() {
        let tdb = tdb(&Ctx::new(source, "tdb", Some(i)), t, n_nodes, &mut names, &tdbs)?;
        tdbs.push(tdb);
    }
    let unbalance = raw.unbalance.map(|u| unbalance(&Ctx::new(source, "unbalance", None), &u, n_nodes)).transpose()?;
    let spin = raw.spin.map(|s| spin(&Ctx::new(source, "spin", None), &s)).transpose()?;
    Ok(Rotor { name, elements, discs, supports, damping, ambs, tdbs, unbalance, spin })
}

/// `f` applied to every entry of an array table, with the entry's context.
fn each<E, T>(
    source: &str,
    table: &'static str,
    entries: Option<Vec<E>>,
    mut f: impl FnMut(&Ctx, &E) -> Result<T, RotorFileError>,
) -> Result<Vec<T>, RotorFileError> {
    let entries = entries.unwrap_or_default();
    entries.iter().enumerate().map(|(i, e)| f(&Ctx::new(source, table, Some(i)), e)).collect()
}

fn check_material(ctx: &Ctx, m: &FileMaterial) -> Result<(), RotorFileError> {
    ctx.optional("youngs_modulus", m.youngs_modulus)?;
    ctx.optional("shear_modulus", m.shear_modulus)?;
    ctx.optional("density", m.density)?;
    Ok(())
}

/// The `[[shaft]]` entries, each repeated `count` times; the material keys default to [material].
fn shaft_elements(source: &str, shafts: &[FileShaft], default_material: &FileMaterial) -> Result<Vec<ShaftElement>, RotorFileError> {
    if shafts.is_empty() {
        return Err(Ctx::new(source, "", None).error(Some("shaft"), "expected at least one [[shaft]] entry, got none".into()));
    }
    let mut elements = Vec::new();
    for (i, s) in shafts.iter().enumerate() {
        let ctx = Ctx::new(source, "shaft", Some(i));
        let length = ctx.required("length", s.length)?;
        let outer = ctx.required("outer_diameter", s.outer_diameter)?;
        let inner = ctx.or("inner_diameter", s.inner_diameter, 0.0)?;
        if inner >= outer {
            return Err(ctx.error(
                Some("inner_diameter"),
                format!("expected an inner diameter below outer_diameter = {outer} m, got {inner}"),
            ));
        }
        let count = s.count.unwrap_or(1);
        if count < 1 {
            return Err(ctx.bad("count", count));
        }
        if count > MAX_ELEMENTS - elements.len() as i64 {
            return Err(ctx.error(Some("count"), format!(
                "expected {}, with at most {MAX_ELEMENTS} shaft elements in the whole rotor (the model is dense: 1000 elements are 4004 DoFs); got {count} here after {} elements before",
                ctx.expected("count"), elements.len())));
        }
        let added = ctx.or("added_mass_per_length", s.added_mass_per_length, 0.0)?;
        let resolve = |key: &'static str, own: Option<f64>, default: Option<f64>| -> Result<f64, RotorFileError> {
            match own.or(default) {
                Some(v) => ctx.number(key, v),
                None => Err(ctx.error(
                    Some(key),
                    format!("required key is missing here and in [material]; expected {}", ctx.expected(key)),
                )),
            }
        };
        let material = Material {
            youngs_modulus: resolve("youngs_modulus", s.youngs_modulus, default_material.youngs_modulus)?,
            shear_modulus: resolve("shear_modulus", s.shear_modulus, default_material.shear_modulus)?,
            density: resolve("density", s.density, default_material.density)?,
        };
        if material.poisson_ratio() <= -1.0 || material.poisson_ratio() >= 0.5 {
            return Err(ctx.error(
                Some("shear_modulus"),
                format!(
                    "expected shear_modulus between E/3 and E/0 (Poisson ratio E/(2G) - 1 in (-1, 0.5)), got G = {} Pa for E = {} Pa",
                    material.shear_modulus, material.youngs_modulus
                ),
            ));
        }
        let element = ShaftElement { length, outer_diameter: outer, inner_diameter: inner, added_mass_per_length: added, material };
        elements.extend(std::iter::repeat_n(element, count as usize));
    }
    Ok(elements)
}

fn disc(ctx: &Ctx, d: &FileDisc, n_nodes: usize) -> Result<Disc, RotorFileError> {
    Ok(Disc {
        node: ctx.node("node", d.node, n_nodes)?,
        mass: ctx.required("mass", d.mass)?,
        polar_inertia: ctx.required("polar_inertia", d.polar_inertia)?,
        diametral_inertia: ctx.required("diametral_inertia", d.diametral_inertia)?,
    })
}

fn damping(ctx: &Ctx, d: &FileDamping) -> Result<RayleighDamping, RotorFileError> {
    Ok(RayleighDamping { alpha: ctx.or("rayleigh_alpha", d.rayleigh_alpha, 0.0)?, beta: ctx.or("rayleigh_beta", d.rayleigh_beta, 0.0)? })
}

fn support(ctx: &Ctx, s: &FileSupport, n_nodes: usize) -> Result<Support, RotorFileError> {
    Ok(Support {
        node: ctx.node("node", s.node, n_nodes)?,
        kxx: ctx.required("kxx", s.kxx)?,
        kyy: ctx.required("kyy", s.kyy)?,
        cxx: ctx.or("cxx", s.cxx, 0.0)?,
        cyy: ctx.or("cyy", s.cyy, 0.0)?,
    })
}

/// `name`, unless another [[amb]] or [[tdb]] has it.
fn unique(ctx: &Ctx, names: &mut HashSet<String>, name: String) -> Result<String, RotorFileError> {
    if names.insert(name.clone()) {
        Ok(name)
    } else {
        Err(ctx.error(Some("name"), format!("expected a name not used by another [[amb]] or [[tdb]], got duplicate '{name}'")))
    }
}

fn amb(ctx: &Ctx, a: &FileAmb, n_nodes: usize, names: &mut HashSet<String>) -> Result<Amb, RotorFileError> {
    let name = unique(ctx, names, ctx.required_string("name", &a.name)?)?;
    let ks = ctx.or("displacement_stiffness", a.displacement_stiffness, Amb::DEFAULT_DISPLACEMENT_STIFFNESS)?;
    let ki = ctx.or("current_stiffness", a.current_stiffness, Amb::DEFAULT_CURRENT_STIFFNESS)?;
    let air_gap = ctx.optional("air_gap", a.air_gap)?;
    let bias_current = ctx.optional("bias_current", a.bias_current)?;
    match (air_gap, bias_current) {
        (Some(g0), Some(i0)) => {
            // Differential bias-flux AMB: k_i = 4 k0 i0 / g0², k_s = 4 k0 i0² / g0³, so i0/g0 = k_s/k_i.
            let ratio = ks / ki;
            if ((i0 / g0) - ratio).abs() > 1e-6 * ratio {
                return Err(ctx.error(
                    Some("bias_current"),
                    format!(
                        "expected bias_current / air_gap = displacement_stiffness / current_stiffness = {ratio} A/m (bias-flux model consistent with k_s, k_i at the centre), got {} A/m; e.g. bias_current = {} A for air_gap = {g0} m",
                        i0 / g0,
                        ratio * g0
                    ),
                ));
            }
        }
        (None, None) => {}
        (Some(_), None) => return Err(ctx.error(Some("bias_current"), "required when air_gap is given (nonlinear bias-flux model); expected a positive bias current in A".into())),
        (None, Some(_)) => return Err(ctx.error(Some("air_gap"), "required when bias_current is given (nonlinear bias-flux model); expected a positive air gap in m".into())),
    }
    let amplifier_settings = amplifier_settings(ctx, a)?;
    let max_current = ctx.required("max_current", a.max_current)?;
    let mut amb = Amb {
        name,
        node: ctx.node("node", a.node, n_nodes)?,
        sensor_node: ctx.node("sensor_node", a.sensor_node, n_nodes)?,
        displacement_stiffness: ks,
        current_stiffness: ki,
        max_current,
        air_gap,
        bias_current,
        amplifier: None,
    };
    if let Some(settings) = amplifier_settings {
        let amp = Amplifier::for_amb(&amb, &settings);
        // The bus voltage must at least hold the largest current: R i_max <= V_dc.
        if amp.resistance * amb.max_current > amp.bus_voltage {
            return Err(ctx.error(Some("bus_voltage"), format!(
                "expected a bus voltage that can hold max_current: resistance x max_current = {} V <= bus_voltage, got {} V",
                amp.resistance * amb.max_current, amp.bus_voltage)));
        }
        amb.amplifier = Some(amp);
    }
    Ok(amb)
}

/// The amplifier keys of an [[amb]] entry; None if it has none (ideal currents).
fn amplifier_settings(ctx: &Ctx, a: &FileAmb) -> Result<Option<AmplifierSettings>, RotorFileError> {
    let any_amplifier_key = a.inductance.is_some() || a.resistance.is_some() || a.bus_voltage.is_some()
        || a.current_loop.is_some() || a.current_loop_bandwidth.is_some();
    if !any_amplifier_key {
        return Ok(None);
    }
    let current_loop = match a.current_loop.as_deref() {
        None | Some("ideal") => {
            if a.current_loop_bandwidth.is_some() {
                return Err(ctx.error(Some("current_loop_bandwidth"), "only with current_loop = 'pi'; expected no current_loop_bandwidth for the ideal current loop".into()));
            }
            CurrentLoop::Ideal
        }
        Some("pi") => CurrentLoop::Pi {
            bandwidth_hz: ctx.or("current_loop_bandwidth", a.current_loop_bandwidth, Amplifier::DEFAULT_BANDWIDTH_HZ)?,
        },
        Some(other) => return Err(ctx.bad("current_loop", format!("'{other}'"))),
    };
    Ok(Some(AmplifierSettings {
        inductance: ctx.optional("inductance", a.inductance)?,
        resistance: ctx.or("resistance", a.resistance, Amplifier::DEFAULT_RESISTANCE)?,
        bus_voltage: ctx.or("bus_voltage", a.bus_voltage, Amplifier::DEFAULT_BUS_VOLTAGE)?,
        current_loop,
    }))
}

/// One [[tdb]] entry; `before` are the entries already read (one TDB per node).
fn tdb(ctx: &Ctx, t: &FileTdb, n_nodes: usize, names: &mut HashSet<String>, before: &[Tdb]) -> Result<Tdb, RotorFileError> {
    let name = unique(ctx, names, ctx.required_string("name", &t.name)?)?;
    let node = ctx.node("node", t.node, n_nodes)?;
    let radius = ctx.required("radius", t.radius)?;
    let d = Tdb::default_params(name, node, radius);
    let tdb = Tdb {
        clearance: ctx.or("clearance", t.clearance, d.clearance)?,
        support_stiffness: ctx.or("support_stiffness", t.support_stiffness, d.support_stiffness)?,
        support_damping: ctx.or("support_damping", t.support_damping, d.support_damping)?,
        contact_stiffness: ctx.or("contact_stiffness", t.contact_stiffness, d.contact_stiffness)?,
        contact_exponent: ctx.or("contact_exponent", t.contact_exponent, d.contact_exponent)?,
        damping_exponent: ctx.or("damping_exponent", t.damping_exponent, d.damping_exponent)?,
        contact_parameter: ctx.or("contact_parameter", t.contact_parameter, d.contact_parameter)?,
        switch_sharpness: ctx.or("switch_sharpness", t.switch_sharpness, d.switch_sharpness)?,
        friction_dynamic: ctx.or("friction_dynamic", t.friction_dynamic, d.friction_dynamic)?,
        friction_static: ctx.or("friction_static", t.friction_static, d.friction_static)?,
        friction_velocity: ctx.or("friction_velocity", t.friction_velocity, d.friction_velocity)?,
        kind: tdb_kind(ctx, t, radius)?,
        ..d
    };
    if tdb.friction_dynamic > tdb.friction_static {
        return Err(ctx.error(
            Some("friction_dynamic"),
            format!("expected friction_dynamic <= friction_static = {}, got {}", tdb.friction_static, tdb.friction_dynamic),
        ));
    }
    if let Some(other) = before.iter().find(|o| o.node == tdb.node) {
        return Err(ctx.error(Some("node"), format!("expected one [[tdb]] per node, got a second one at node {} (also '{}')", tdb.node, other.name)));
    }
    Ok(tdb)
}

/// `kind` of a [[tdb]] entry, with the race keys of a rolling-element TDB (refused for a sleeve).
fn tdb_kind(ctx: &Ctx, t: &FileTdb, radius: f64) -> Result<TdbKind, RotorFileError> {
    match t.kind.as_deref() {
        None | Some("sleeve") => {
            for (key, v) in [("race_inertia", t.race_inertia), ("bearing_friction", t.bearing_friction),
                             ("race_drag_torque", t.race_drag_torque), ("race_viscous_drag", t.race_viscous_drag)] {
                if v.is_some() {
                    return Err(ctx.error(Some(key), "only with kind = 'rolling'; expected no race parameters for a sleeve TDB".into()));
                }
            }
            Ok(TdbKind::Sleeve)
        }
        Some("rolling") => {
            let r = RollingElement::for_journal(radius);
            Ok(TdbKind::Rolling(RollingElement {
                race_inertia: ctx.or("race_inertia", t.race_inertia, r.race_inertia)?,
                bearing_friction: ctx.or("bearing_friction", t.bearing_friction, r.bearing_friction)?,
                race_drag_torque: ctx.or("race_drag_torque", t.race_drag_torque, r.race_drag_torque)?,
                race_viscous_drag: ctx.or("race_viscous_drag", t.race_viscous_drag, r.race_viscous_drag)?,
            }))
        }
        Some(other) => Err(ctx.bad("kind", format!("'{other}'"))),
    }
}

fn unbalance(ctx: &Ctx, u: &FileUnbalance, n_nodes: usize) -> Result<Unbalance, RotorFileError> {
    Ok(Unbalance {
        node: ctx.node("node", u.node, n_nodes)?,
        magnitude: ctx.required("magnitude", u.magnitude)?,
        phase: ctx.or("phase", u.phase, 0.0)?,
    })
}

fn spin(ctx: &Ctx, sp: &FileSpin) -> Result<SpinDynamics, RotorFileError> {
    let drive = match sp.drive.as_deref() {
        None | Some("hold_while_powered") => SpinDrive::HoldWhilePowered,
        Some("free") => SpinDrive::Free,
        Some(other) => return Err(ctx.bad("drive", format!("'{other}'"))),
    };
    Ok(SpinDynamics {
        drive,
        drive_torque: ctx.or("drive_torque", sp.drive_torque, 0.0)?,
        windage_coefficient: ctx.or("windage_coefficient", sp.windage_coefficient, 0.0)?,
        polar_inertia: ctx.optional("polar_inertia", sp.polar_inertia)?,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const MINIMAL: &str = "name = \"t\"\n[material]\nyoungs_modulus = 2.11e11\nshear_modulus = 8.12e10\ndensity = 7810.0\n";

    fn err(extra: &str) -> String {
        parse(&format!("{MINIMAL}{extra}"), "test.toml").unwrap_err().to_string()
    }

    #[test]
    fn counts_expand_and_nodes_follow() {
        let r = parse(&format!("{MINIMAL}[[shaft]]\nlength = 0.1\nouter_diameter = 0.05\ncount = 3\n"), "t").unwrap();
        assert_eq!(r.n_elements(), 3);
        assert_eq!(r.n_nodes(), 4);
        assert!((r.node_positions()[3] - 0.3).abs() < 1e-15);
    }

    #[test]
    fn unknown_key_names_table_index_and_key() {
        let e = err("[[shaft]]\nlength = 0.1\nouter_diameter = 0.05\n[[shaft]]\nlenght = 0.1\n");
        assert!(e.contains("test.toml") && e.contains("[[shaft]] entry 1") && e.contains("'lenght'"), "{e}");
    }

    #[test]
    fn negative_length_names_expected_value() {
        let e = err("[[shaft]]\nlength = -0.1\nouter_diameter = 0.05\n");
        assert!(e.contains("[[shaft]] entry 0: key 'length': expected a positive length in m, got -0.1"), "{e}");
    }

    #[test]
    fn wrong_type_names_key() {
        let e = err("[[shaft]]\nlength = \"long\"\nouter_diameter = 0.05\n");
        assert!(e.contains("[[shaft]] entry 0") && e.contains("'length'"), "{e}");
    }

    #[test]
    fn node_out_of_range() {
        let e = err("[[shaft]]\nlength = 0.1\nouter_diameter = 0.05\n[[disc]]\nnode = 2\nmass = 1.0\npolar_inertia = 0.0\ndiametral_inertia = 0.0\n");
        assert!(e.contains("[[disc]] entry 0: key 'node'") && e.contains("got 2"), "{e}");
    }

    #[test]
    fn duplicate_names() {
        let e = err("[[shaft]]\nlength = 0.1\nouter_diameter = 0.05\n[[tdb]]\nname = \"A\"\nnode = 0\nradius = 0.02\n[[tdb]]\nname = \"A\"\nnode = 1\nradius = 0.02\n");
        assert!(e.contains("[[tdb]] entry 1: key 'name'") && e.contains("duplicate 'A'"), "{e}");
    }

    #[test]
    fn model_size_is_bounded_before_allocating() {
        // 100000 elements once aborted the process (1.3 TB for the dense matrices).
        let e = err("[[shaft]]\nlength = 0.1\nouter_diameter = 0.05\ncount = 100000\n");
        assert!(e.contains("[[shaft]] entry 0: key 'count'") && e.contains("at most 1000 shaft elements") && e.contains("got 100000"), "{e}");
        // The bound is on the whole rotor: 600 + 600 is refused at the second entry.
        let e = err("[[shaft]]\nlength = 0.1\nouter_diameter = 0.05\ncount = 600\n[[shaft]]\nlength = 0.1\nouter_diameter = 0.05\ncount = 600\n");
        assert!(e.contains("[[shaft]] entry 1: key 'count'") && e.contains("after 600 elements"), "{e}");
        let ok = parse(&format!("{MINIMAL}[[shaft]]\nlength = 0.1\nouter_diameter = 0.05\ncount = 1000\n"), "t").unwrap();
        assert_eq!(ok.n_elements(), 1000);
    }

    #[test]
    fn absurd_magnitudes_are_refused_with_the_key() {
        for (extra, key) in [
            ("[[shaft]]\nlength = 1e308\nouter_diameter = 0.05\n", "length"),
            ("[[shaft]]\nlength = 0.1\nouter_diameter = 1e308\n", "outer_diameter"),
            ("[[shaft]]\nlength = 0.1\nouter_diameter = 0.05\n[[disc]]\nnode = 1\nmass = 1e200\npolar_inertia = 0.0\ndiametral_inertia = 0.0\n", "mass"),
        ] {
            let e = err(extra);
            assert!(e.contains(&format!("key '{key}'")) && e.contains("at most"), "{e}");
        }
    }

    #[test]
    fn two_tdbs_on_one_node_are_refused() {
        let e = err("[[shaft]]\nlength = 0.1\nouter_diameter = 0.05\n[[tdb]]\nname = \"A\"\nnode = 1\nradius = 0.02\n[[tdb]]\nname = \"B\"\nnode = 1\nradius = 0.02\n");
        assert!(e.contains("[[tdb]] entry 1: key 'node'") && e.contains("one [[tdb]] per node") && e.contains("'A'"), "{e}");
    }

    const ONE_ELEMENT: &str = "[[shaft]]\nlength = 0.1\nouter_diameter = 0.05\n";

    #[test]
    fn spin_table_makes_the_speed_a_state() {
        let r = parse(&format!("{MINIMAL}{ONE_ELEMENT}"), "t").unwrap();
        assert_eq!(r.spin, None, "no [spin]: constant speed");
        let r = parse(&format!("{MINIMAL}{ONE_ELEMENT}[spin]\n"), "t").unwrap();
        assert_eq!(r.spin, Some(SpinDynamics::default()));
        let r = parse(&format!("{MINIMAL}{ONE_ELEMENT}[spin]\ndrive = \"free\"\ndrive_torque = -5\nwindage_coefficient = 1e-3\npolar_inertia = 2.5\n"), "t").unwrap();
        assert_eq!(r.spin, Some(SpinDynamics { drive: SpinDrive::Free, drive_torque: -5.0, windage_coefficient: 1e-3, polar_inertia: Some(2.5) }));
        let e = err(&format!("{ONE_ELEMENT}[spin]\ndrive = \"motor\"\n"));
        assert!(e.contains("[spin]") && e.contains("key 'drive'") && e.contains("'hold_while_powered' or 'free'"), "{e}");
        let e = err(&format!("{ONE_ELEMENT}[spin]\nwindage = 1.0\n"));
        assert!(e.contains("unknown key") && e.contains("'windage'"), "{e}");
        let e = err(&format!("{ONE_ELEMENT}[spin]\ndrive_torque = 1e9\n"));
        assert!(e.contains("key 'drive_torque'") && e.contains("at most"), "{e}");
    }

    #[test]
    fn rolling_tdb_keys_and_defaults() {
        let tdb = "[[tdb]]\nname = \"T\"\nnode = 1\nradius = 0.075\n";
        let r = parse(&format!("{MINIMAL}{ONE_ELEMENT}{tdb}"), "t").unwrap();
        assert_eq!(r.tdbs[0].kind, TdbKind::Sleeve);
        let r = parse(&format!("{MINIMAL}{ONE_ELEMENT}{tdb}kind = \"rolling\"\n"), "t").unwrap();
        let TdbKind::Rolling(re) = r.tdbs[0].kind else { panic!("rolling") };
        assert!((re.race_inertia / (4282.6 * 0.075f64.powi(5)) - 1.0).abs() < 1e-4, "{}", re.race_inertia);
        assert_eq!(re.bearing_friction, 0.002);
        let r = parse(&format!("{MINIMAL}{ONE_ELEMENT}{tdb}kind = \"rolling\"\nrace_inertia = 0.02\nrace_drag_torque = 0.5\n"), "t").unwrap();
        assert_eq!(r.tdbs[0].kind, TdbKind::Rolling(RollingElement { race_inertia: 0.02, race_drag_torque: 0.5, ..re }));
        let e = err(&format!("{ONE_ELEMENT}{tdb}race_inertia = 0.02\n"));
        assert!(e.contains("key 'race_inertia'") && e.contains("only with kind = 'rolling'"), "{e}");
        let e = err(&format!("{ONE_ELEMENT}{tdb}kind = \"ball\"\n"));
        assert!(e.contains("key 'kind'") && e.contains("'sleeve' or 'rolling'"), "{e}");
    }

    #[test]
    fn amplifier_keys_and_defaults() {
        let amb = "[[amb]]\nname = \"A\"\nnode = 0\nsensor_node = 1\nmax_current = 10.0\n";
        let r = parse(&format!("{MINIMAL}{ONE_ELEMENT}{amb}"), "t").unwrap();
        assert_eq!(r.ambs[0].amplifier, None, "no amplifier keys: ideal currents");
        let r = parse(&format!("{MINIMAL}{ONE_ELEMENT}{amb}bus_voltage = 200.0\n"), "t").unwrap();
        let a = r.ambs[0].amplifier.unwrap();
        assert!((a.inductance - 735.0 * 735.0 / 1.5e7).abs() < 1e-15 && a.bus_voltage == 200.0 && a.resistance == 0.5);
        assert_eq!(a.current_loop, CurrentLoop::Ideal);
        let r = parse(&format!("{MINIMAL}{ONE_ELEMENT}{amb}current_loop = \"pi\"\ninductance = 0.01\n"), "t").unwrap();
        let a = r.ambs[0].amplifier.unwrap();
        assert_eq!((a.inductance, a.current_loop), (0.01, CurrentLoop::Pi { bandwidth_hz: 2000.0 }));
        let e = err(&format!("{ONE_ELEMENT}{amb}current_loop_bandwidth = 1000.0\n"));
        assert!(e.contains("key 'current_loop_bandwidth'") && e.contains("only with current_loop = 'pi'"), "{e}");
        let e = err(&format!("{ONE_ELEMENT}{amb}resistance = 10.0\nbus_voltage = 50.0\n"));
        assert!(e.contains("key 'bus_voltage'") && e.contains("hold max_current"), "{e}");
        let e = err(&format!("{ONE_ELEMENT}{amb}inductance = 100.0\n"));
        assert!(e.contains("key 'inductance'") && e.contains("at most"), "{e}");
    }

    #[test]
    fn array_syntax_for_plain_tables_names_the_table() {
        for table in ["unbalance", "material"] {
            let text = format!("name = \"t\"\n[[{table}]]\nnode = 0\n[[shaft]]\nlength = 0.1\nouter_diameter = 0.05\n");
            let e = parse(&text, "test.toml").unwrap_err().to_string();
            assert!(e.contains(&format!("[{table}]")) && e.contains(&format!("a single [{table}] table")), "{e}");
        }
    }

    /// Every table with every key (a rolling TDB, a bias-flux AMB with a PI current loop, [spin]).
    const EVERY_KEY: &str = r#"name = "base"

[material]
youngs_modulus = 211000000000.0
shear_modulus = 81200000000.0
density = 7810.0

[[shaft]]
length = 0.1
outer_diameter = 0.05
inner_diameter = 0.01
count = 3
added_mass_per_length = 1.0
youngs_modulus = 200000000000.0
shear_modulus = 79000000000.0
density = 7800.0

[[shaft]]
length = 0.1
outer_diameter = 0.06
count = 7

[[disc]]
node = 5
mass = 10.0
polar_inertia = 0.1
diametral_inertia = 0.06

[[disc]]
node = 10
mass = 1.0
polar_inertia = 0.0
diametral_inertia = 0.0

[damping]
rayleigh_alpha = 1.0
rayleigh_beta = 1e-05

[[support]]
node = 0
kxx = 10000000.0
kyy = 10000000.0
cxx = 10.0
cyy = 10.0

[[support]]
node = 10
kxx = 1000000.0
kyy = 2000000.0

[[amb]]
name = "A1"
node = 1
sensor_node = 2
displacement_stiffness = 1000000.0
current_stiffness = 200.0
max_current = 10.0
air_gap = 0.0005
bias_current = 2.5
inductance = 0.01
resistance = 0.5
bus_voltage = 200.0
current_loop = "pi"
current_loop_bandwidth = 1500.0

[[amb]]
name = "A2"
node = 8
sensor_node = 7
max_current = 8.0

[[tdb]]
name = "T1"
node = 0
clearance = 0.0002
radius = 0.05
support_stiffness = 100000000.0
support_damping = 1000.0
contact_stiffness = 10000000000.0
contact_exponent = 1.5
damping_exponent = 1.0
contact_parameter = 0.5
switch_sharpness = 1000000.0
friction_dynamic = 0.1
friction_static = 0.2
friction_velocity = 0.01
kind = "rolling"
race_inertia = 0.01
bearing_friction = 0.002
race_drag_torque = 0.1
race_viscous_drag = 0.001

[[tdb]]
name = "T2"
node = 9
radius = 0.04

[unbalance]
node = 5
magnitude = 0.0001
phase = 0.5

[spin]
drive = "free"
drive_torque = -5.0
windage_coefficient = 0.001
polar_inertia = 2.5

"#;

    #[test]
    fn every_key_of_every_table_is_accepted() {
        let r = parse(EVERY_KEY, "t").unwrap();
        assert_eq!((r.n_elements(), r.discs.len(), r.supports.len(), r.ambs.len(), r.tdbs.len()), (10, 2, 2, 2, 2));
        assert!(r.ambs[0].amplifier.is_some() && r.unbalance.is_some() && r.spin.is_some());
        assert!(matches!(r.tdbs[0].kind, TdbKind::Rolling(_)));
    }

    #[test]
    fn every_row_is_a_key_of_its_table_and_names_what_it_expects() {
        for (table, keys) in TABLE_KEYS {
            let array = ARRAY_TABLES.contains(&table);
            let (open, close) = if array { ("[[", "]]") } else { ("[", "]") };
            let header = if table.is_empty() { 0 } else { EVERY_KEY.find(&format!("{open}{table}{close}\n")).unwrap() };
            let place = if table.is_empty() { "t: top level: key".to_string() } else { format!("{open}{table}{close}{}: key", if array { " entry 0" } else { "" }) };
            let mut names = HashSet::new();
            for k in keys {
                assert!(names.insert(k.name), "[{table}] {} twice", k.name);
                // the first line of the key in the table's (first) entry, given a value of the wrong type
                let at = header + EVERY_KEY[header..].starts_with(&format!("{} = ", k.name)).then_some(0)
                    .or_else(|| EVERY_KEY[header..].find(&format!("\n{} = ", k.name)).map(|i| i + 1))
                    .unwrap_or_else(|| panic!("[{table}] {} is not in EVERY_KEY", k.name));
                let end = at + EVERY_KEY[at..].find('\n').unwrap();
                let wrong = if k.accepts == Text { "1" } else { "\"x\"" };
                let text = format!("{}{} = {wrong}{}", &EVERY_KEY[..at], k.name, &EVERY_KEY[end..]);
                let e = parse(&text, "t").unwrap_err().to_string();
                assert!(e.contains(&format!("{place} '{}': expected {}", k.name, k.expected)), "[{table}] {}: {e}", k.name);
            }
        }
    }
}
