//! The sweep axes: `[sweep]` keys expanded into checked value lists (ranges with both ends,
//! or lists).

use super::network::parse_layout;
use super::values::{check_quantity, check_value, key_err, number, parse_law, parse_sensor};
use super::OwnParam;
use crate::control::{Law, Sensor};
use crate::error::Result;
use crate::model::{Param, Quantity};

#[derive(Clone, Debug, PartialEq)]
pub enum AxisValues {
    Param(Param, Vec<f64>),
    /// A custom network's own parameter: its slot in the values, what it measures.
    Own(usize, Quantity, Vec<f64>),
    Layout(Vec<String>),
    Law(Vec<Law>),
    Sensor(Vec<Sensor>),
}

#[derive(Clone, Debug, PartialEq)]
pub struct Axis {
    pub key: String,
    pub values: AxisValues,
    /// "linear", "log" or "list".
    pub spacing: &'static str,
}

impl Axis {
    pub fn len(&self) -> usize {
        match &self.values {
            AxisValues::Param(_, v) | AxisValues::Own(_, _, v) => v.len(),
            AxisValues::Layout(v) => v.len(),
            AxisValues::Law(v) => v.len(),
            AxisValues::Sensor(v) => v.len(),
        }
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    pub fn describe(&self) -> String {
        let numbers = match &self.values {
            AxisValues::Param(p, v) => Some((p.quantity(), v)),
            AxisValues::Own(_, q, v) => Some((*q, v)),
            _ => None,
        };
        match &self.values {
            AxisValues::Param(..) | AxisValues::Own(..) => {
                let (q, v) = numbers.expect("a numeric axis");
                let unit = q.unit();
                if v.len() <= 6 {
                    let list: Vec<String> = v.iter().map(|x| format!("{x}")).collect();
                    format!("{} [{}] {unit}", self.spacing, list.join(", "))
                } else {
                    format!("{} {} .. {} {unit}", self.spacing, v[0], v[v.len() - 1])
                }
            }
            AxisValues::Layout(v) => v.join(", "),
            AxisValues::Law(v) => v.iter().map(|l| l.name()).collect::<Vec<_>>().join(", "),
            AxisValues::Sensor(v) => v.iter().map(|l| l.name()).collect::<Vec<_>>().join(", "),
        }
    }
}

/// Expands `{ start, stop, steps, spacing }`: both ends included.
pub fn expand_range(
    key: &str,
    t: &toml::Table,
    max_points: u64,
) -> Result<(Vec<f64>, &'static str)> {
    for k in t.keys() {
        if !["start", "stop", "steps", "spacing"].contains(&k.as_str()) {
            return Err(key_err(
                &format!("{key}.{k}"),
                "unknown key; a range takes start, stop, steps and spacing",
            ));
        }
    }
    let get = |k: &str| -> Result<f64> {
        let v = t
            .get(k)
            .ok_or_else(|| key_err(key, format!("a range needs `{k}`")))?;
        number(&format!("{key}.{k}"), v)
    };
    let (start, stop) = (get("start")?, get("stop")?);
    let steps = match t.get("steps") {
        Some(toml::Value::Integer(i)) => *i,
        Some(_) => return Err(key_err(&format!("{key}.steps"), "must be a whole number")),
        None => return Err(key_err(key, "a range needs `steps`")),
    };
    if steps < 1 {
        return Err(key_err(key, "steps must be at least 1"));
    }
    if !start.is_finite() || !stop.is_finite() {
        return Err(key_err(key, "start and stop must be finite numbers"));
    }
    let spacing = match t.get("spacing").map(|v| v.as_str()) {
        None | Some(Some("linear")) => "linear",
        Some(Some("log")) => "log",
        _ => {
            return Err(key_err(
                &format!("{key}.spacing"),
                "must be \"linear\" or \"log\"",
            ))
        }
    };
    // Checked before anything is allocated: one axis alone may not exceed the grid's limit.
    if steps as u64 > max_points {
        return Err(key_err(
            &format!("{key}.steps"),
            format!("{steps} values are more than the grid's limit of {max_points} points; use fewer steps or pass --max-points"),
        ));
    }
    let n = steps as usize;
    let same_sign = start * stop > 0.0;
    if spacing == "log" && !same_sign {
        return Err(key_err(
            key,
            "log spacing needs start and stop of the same sign, neither zero; use linear spacing through 0",
        ));
    }
    let vals = (0..n)
        .map(|i| {
            if n == 1 || i == 0 {
                return start;
            }
            if i == n - 1 {
                return stop;
            }
            let f = i as f64 / (n - 1) as f64;
            if spacing == "log" {
                let s = start.signum();
                s * ((start.abs().ln()) + f * (stop.abs().ln() - start.abs().ln())).exp()
            } else {
                start + f * (stop - start)
            }
        })
        .collect();
    Ok((vals, spacing))
}

/// The axes of `[sweep]`, in the spec's order (the last varies fastest), every value
/// checked. `custom`: the spec defines a network (then "custom" is a layout too).
pub(super) fn axes(
    sweep: &toml::map::Map<String, toml::Value>,
    custom: bool,
    own: &[OwnParam],
    max_points: u64,
) -> Result<Vec<Axis>> {
    // The grid's size from the axes' lengths, before any axis is expanded.
    let total = sweep
        .values()
        .map(|v| match v {
            toml::Value::Table(t) => t
                .get("steps")
                .and_then(toml::Value::as_integer)
                .map_or(1, |n| n.max(1) as u64),
            toml::Value::Array(a) => a.len().max(1) as u64,
            _ => 1,
        })
        .fold(1u64, u64::saturating_mul);
    if total > max_points {
        return Err(key_err(
            "sweep",
            format!(
                "the grid has {total} points, more than the limit of {max_points}; shrink the axes or pass --max-points"
            ),
        ));
    }
    let mut axes = vec![];
    for (name, v) in sweep {
        let key = format!("sweep.{name}");
        let strings = |v: &toml::Value| -> Result<Vec<String>> {
            let arr = v
                .as_array()
                .ok_or_else(|| key_err(&key, "expected a list of names"))?;
            if arr.is_empty() {
                return Err(key_err(&key, "the list is empty; give at least one value"));
            }
            arr.iter()
                .map(|x| {
                    x.as_str()
                        .map(str::to_string)
                        .ok_or_else(|| key_err(&key, "expected a list of strings"))
                })
                .collect()
        };
        let (values, spacing) = match name.as_str() {
            "layout" => (
                AxisValues::Layout(
                    strings(v)?
                        .iter()
                        .map(|s| parse_layout(&key, s, custom))
                        .collect::<Result<_>>()?,
                ),
                "list",
            ),
            "law" => (
                AxisValues::Law(
                    strings(v)?
                        .iter()
                        .map(|s| parse_law(&key, s))
                        .collect::<Result<_>>()?,
                ),
                "list",
            ),
            "sensor" => (
                AxisValues::Sensor(
                    strings(v)?
                        .iter()
                        .map(|s| parse_sensor(&key, s))
                        .collect::<Result<_>>()?,
                ),
                "list",
            ),
            other => numeric_axis(&key, other, v, own, max_points)?,
        };
        axes.push(Axis {
            key: name.clone(),
            values,
            spacing,
        });
    }
    Ok(axes)
}

/// A numeric axis of `[sweep]` (key `key`): a model parameter or an own parameter of
/// `[model.params]`, as a range or a list, every value checked against its quantity.
fn numeric_axis(
    key: &str,
    other: &str,
    v: &toml::Value,
    own: &[OwnParam],
    max_points: u64,
) -> Result<(AxisValues, &'static str)> {
    let own_slot = own.iter().position(|o| o.name == other);
    let p = match own_slot {
        Some(_) => Param::C,
        None => Param::from_name(other).ok_or_else(|| {
            let names = Param::ALL.map(|p| p.name());
            let known = names
                .iter()
                .copied()
                .chain(own.iter().map(|o| o.name.as_str()))
                .chain(["layout", "law", "sensor"]);
            let hint = crate::error::did_you_mean(other, known)
                .map(|m| format!("did you mean {m}? "))
                .unwrap_or_default();
            key_err(
                key,
                format!(
                    "unknown sweep key; {hint}expected a model parameter ({}), an own parameter of [model.params], or layout, law, sensor",
                    names.join(", ")
                ),
            )
        })?,
    };
    let (vals, spacing) = match v {
        toml::Value::Table(t) => expand_range(key, t, max_points)?,
        toml::Value::Array(a) => {
            if a.is_empty() {
                return Err(key_err(key, "the list is empty; give at least one value"));
            }
            (
                a.iter()
                    .map(|x| match x {
                        // A switch's list may name its states.
                        toml::Value::Boolean(b) if p.quantity() == Quantity::Switch => {
                            Ok(f64::from(u8::from(*b)))
                        }
                        x => number(key, x),
                    })
                    .collect::<Result<Vec<_>>>()?,
                "list",
            )
        }
        _ => {
            return Err(key_err(
                key,
                "expected { start, stop, steps[, spacing] } or a list of values",
            ))
        }
    };
    match own_slot {
        Some(k) => {
            for x in &vals {
                check_quantity(key, own[k].quantity, *x)?;
            }
            Ok((
                AxisValues::Own(crate::model::OWN_BASE + k, own[k].quantity, vals),
                spacing,
            ))
        }
        None => {
            for x in &vals {
                check_value(key, p, *x)?;
            }
            Ok((AxisValues::Param(p, vals), spacing))
        }
    }
}
