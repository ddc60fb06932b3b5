//! Single values of a spec, checked: parameter values by what they measure, names, laws and
//! sensors, numbers.

use crate::control::{Law, Sensor};
use crate::error::{Error, Result};
use crate::model::{Param, Quantity};

pub(super) fn key_err(key: &str, msg: impl Into<String>) -> Error {
    Error::input(key, msg)
}

/// Checks one parameter value; `key` names where it came from.
pub fn check_value(key: &str, p: Param, v: f64) -> Result<()> {
    check_quantity(key, p.quantity(), v)
}

/// Checks a value of what `q` measures; `key` names where it came from.
pub fn check_quantity(key: &str, q: Quantity, v: f64) -> Result<()> {
    if !v.is_finite() {
        return Err(key_err(key, format!("{v} is not a finite number")));
    }
    match q {
        Quantity::Mass if v <= 0.0 => {
            Err(key_err(key, format!("mass must be positive (kg), got {v}")))
        }
        Quantity::Ratio if !(0.0..=1.0).contains(&v) => {
            Err(key_err(key, format!("must be between 0 and 1, got {v}")))
        }
        Quantity::Factor if v <= 0.0 => {
            Err(key_err(key, format!("must be a positive factor, got {v}")))
        }
        Quantity::Switch if v != 0.0 && v != 1.0 => Err(key_err(
            key,
            format!("is a switch: true or false (1 or 0), got {v}"),
        )),
        Quantity::Speed | Quantity::Length if v <= 0.0 => Err(key_err(
            key,
            format!("must be positive ({}), got {v}", q.unit()),
        )),
        q if v < 0.0 => Err(key_err(
            key,
            format!("must be zero or positive ({}), got {v}", q.unit()),
        )),
        _ => Ok(()),
    }
}

/// The longest spec name: a folder name, with room for the temporaries' suffixes.
const MAX_NAME: usize = 200;

pub(super) fn check_name(name: &str) -> Result<()> {
    let ok = !name.is_empty()
        && name != "."
        && name != ".."
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_' || c == '.');
    if ok && name.len() > MAX_NAME {
        Err(key_err(
            "name",
            format!(
                "is {} characters; at most {MAX_NAME}: it names the output folder and its files, and file systems take 255",
                name.len()
            ),
        ))
    } else if ok {
        Ok(())
    } else {
        Err(key_err(
            "name",
            format!("{name:?} must be a plain file name (letters, digits, '-', '_', '.')"),
        ))
    }
}

pub(super) fn parse_law(key: &str, s: &str) -> Result<Law> {
    Law::from_name(s).ok_or_else(|| {
        key_err(
            key,
            format!(
                "unknown law {s:?}; expected one of {}",
                Law::NAMES.join(", ")
            ),
        )
    })
}

pub(super) fn parse_sensor(key: &str, s: &str) -> Result<Sensor> {
    Sensor::from_name(s).ok_or_else(|| {
        key_err(
            key,
            format!(
                "unknown sensor {s:?}; expected one of {}",
                Sensor::NAMES.join(", ")
            ),
        )
    })
}

pub(super) fn number(key: &str, v: &toml::Value) -> Result<f64> {
    match v {
        toml::Value::Float(f) => Ok(*f),
        toml::Value::Integer(i) => Ok(*i as f64),
        other => Err(key_err(
            key,
            format!(
                "expected a number, got {}",
                other.type_str().replace("datetime", "date-time")
            ),
        )),
    }
}
