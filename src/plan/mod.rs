//! The checked plan: the spec's grid expanded (Cartesian product of the sweep axes, the last
//! axis varying fastest) with every value validated before any work is done. A plan hands out
//! grid points by index, so huge grids are never materialised.

use crate::control::{Law, Sensor};
use crate::error::{Error, Result};
use crate::frequency::FreqGrid;
use crate::model::{default_values, Layout, Param, Quantity, Values};
use crate::road::{class_gd, RandomRoad};
use crate::spec::SpecFile;
use crate::step::StepJob;

/// Default cap on the number of grid points (`--max-points` overrides it).
pub const DEFAULT_MAX_POINTS: u64 = 100_000_000;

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
                    format!(
                        "{} {} .. {} {unit}, {} values",
                        self.spacing,
                        v[0],
                        v[v.len() - 1],
                        v.len()
                    )
                }
            }
            AxisValues::Layout(v) => v.join(", "),
            AxisValues::Law(v) => v.iter().map(|l| l.name()).collect::<Vec<_>>().join(", "),
            AxisValues::Sensor(v) => v.iter().map(|l| l.name()).collect::<Vec<_>>().join(", "),
        }
    }
}

/// One grid point, fully specified.
#[derive(Clone, Debug)]
pub struct Point {
    pub index: u64,
    pub layout: String,
    pub law: Law,
    pub sensor: Sensor,
    pub values: Values,
}

#[derive(Clone, Debug)]
pub struct Plan {
    pub name: String,
    pub description: String,
    pub spec_text: String,
    pub axes: Vec<Axis>,
    pub base: Point,
    pub height: f64,
    pub duration: f64,
    /// The RK4 step of the continuous laws on the step road, s.
    pub dt: f64,
    /// Whether the spec asks for the time job (`[time]`) and the frequency job.
    pub time: bool,
    pub frequency: Option<FreqGrid>,
    /// The analytic random-road job (`[rms]`) and its road.
    pub rms: Option<RandomRoad>,
    /// The time-domain random-road job (`[time]` with an iso8608 road); then `time` is false
    /// (no step job) and this job writes `time.parquet`.
    pub random_time: Option<RandomTime>,
    pub total: u64,
    /// The `[[chart]]` tables, checked.
    pub charts: Vec<Chart>,
    /// The custom network's own parameters (`[model.params]`), in slot order from
    /// [`crate::model::OWN_BASE`].
    pub own: Vec<OwnParam>,
    layouts: Vec<Layout>,
}

/// An own parameter of the custom network: its name and what it measures (from the kind
/// of the elements that read it).
#[derive(Clone, Debug, PartialEq)]
pub struct OwnParam {
    pub name: String,
    pub quantity: Quantity,
}

/// A checked `[[chart]]` table: what to draw and the file (stem and extension) to draw it in.
#[derive(Clone, Debug, PartialEq)]
pub struct Chart {
    pub kind: ChartKind,
    /// File name under `<out>/<name>/`, with its extension (png or svg).
    pub file: String,
}

#[derive(Clone, Debug, PartialEq)]
pub enum ChartKind {
    /// A heat map of `z` over `x` × `y` from `<map>.parquet`.
    Map {
        map: String,
        x: String,
        y: String,
        z: String,
        wheres: Vec<(String, String)>,
        /// Mark the maximum (true), the minimum (false), or nothing.
        best: Option<bool>,
    },
    /// Gain curves of `output` at plan points.
    Frf { output: String, points: Vec<u64> },
    /// Time histories of `y`: (label, overrides) per curve.
    History {
        y: String,
        runs: Vec<(String, Vec<(String, String)>)>,
    },
}

fn toml_text(v: &toml::Value) -> String {
    match v {
        toml::Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

/// Checks the `[[chart]]` tables against the jobs the spec asks for.
fn check_charts(spec: &crate::spec::Spec, plan: &Plan) -> Result<Vec<Chart>> {
    let mut out: Vec<Chart> = vec![];
    for (k, c) in spec.chart.iter().enumerate() {
        let key = |field: &str| format!("chart[{k}].{field}");
        let need = |field: &str, v: &Option<String>| -> Result<String> {
            v.clone()
                .ok_or_else(|| key_err(&key(field), format!("a {} chart needs {field}", c.kind)))
        };
        let unused = |fields: &[(&str, bool)]| -> Result<()> {
            match fields.iter().find(|(_, set)| *set) {
                Some((f, _)) => Err(key_err(
                    &key(f),
                    format!("does not apply to a {} chart", c.kind),
                )),
                None => Ok(()),
            }
        };
        let (kind, stem) = match c.kind.as_str() {
            "map" => {
                unused(&[
                    ("output", c.output.is_some()),
                    ("points", c.points.is_some()),
                    ("runs", !c.runs.is_empty()),
                ])?;
                let maps: Vec<&str> = [
                    ("time", plan.time || plan.random_time.is_some()),
                    ("frequency", plan.frequency.is_some()),
                    ("rms", plan.rms.is_some()),
                ]
                .iter()
                .filter(|m| m.1)
                .map(|m| m.0)
                .collect();
                let map = match &c.map {
                    Some(m) if maps.contains(&m.as_str()) => m.clone(),
                    Some(m) => {
                        return Err(key_err(
                            &key("map"),
                            format!(
                                "{m:?} is not a map of this spec; its maps are {}",
                                maps.join(", ")
                            ),
                        ))
                    }
                    None if maps.len() == 1 => maps[0].to_string(),
                    None => {
                        return Err(key_err(
                            &key("map"),
                            format!(
                                "the spec writes several maps; name one of {}",
                                maps.join(", ")
                            ),
                        ))
                    }
                };
                let (x, y, z) = (need("x", &c.x)?, need("y", &c.y)?, need("z", &c.z)?);
                for (f, axis) in [("x", &x), ("y", &y)] {
                    if !plan.axes.iter().any(|a| a.key == *axis) {
                        let swept: Vec<&str> = plan.axes.iter().map(|a| a.key.as_str()).collect();
                        return Err(key_err(
                            &key(f),
                            format!(
                                "{axis} is not swept; the swept axes are {}",
                                swept.join(", ")
                            ),
                        ));
                    }
                }
                let best = match c.best.as_deref().unwrap_or("min") {
                    "min" => Some(false),
                    "max" => Some(true),
                    "none" => None,
                    other => {
                        return Err(key_err(
                            &key("best"),
                            format!("{other:?} is not \"min\", \"max\" or \"none\""),
                        ))
                    }
                };
                let wheres = c
                    .wheres
                    .iter()
                    .map(|(k, v)| (k.clone(), toml_text(v)))
                    .collect();
                let stem = format!("{z}-{x}-{y}");
                (
                    ChartKind::Map {
                        map,
                        x,
                        y,
                        z,
                        wheres,
                        best,
                    },
                    stem,
                )
            }
            "frf" => {
                unused(&[
                    ("x", c.x.is_some()),
                    ("y", c.y.is_some()),
                    ("z", c.z.is_some()),
                    ("where", !c.wheres.is_empty()),
                    ("best", c.best.is_some()),
                    ("runs", !c.runs.is_empty()),
                ])?;
                if !plan.frequency.as_ref().is_some_and(|g| g.curves) {
                    return Err(key_err(
                        &key("kind"),
                        "an frf chart needs the curves: set curves = true in [frequency]",
                    ));
                }
                let output = c.output.clone().unwrap_or_else(|| "zs".into());
                if !crate::frequency::OUTPUTS.contains(&output.as_str()) {
                    return Err(key_err(
                        &key("output"),
                        format!(
                            "{output:?} is not one of {}",
                            crate::frequency::OUTPUTS.join(", ")
                        ),
                    ));
                }
                let points = c.points.clone().unwrap_or_default();
                if points.is_empty() {
                    return Err(key_err(
                        &key("points"),
                        "name at least one plan point, e.g. points = [0, 1]",
                    ));
                }
                let points = points
                    .iter()
                    .map(|&p| {
                        u64::try_from(p)
                            .ok()
                            .filter(|p| *p < plan.total)
                            .ok_or_else(|| {
                                key_err(
                                    &key("points"),
                                    format!(
                                        "{p} is not a plan point (0 … {})",
                                        plan.total.saturating_sub(1)
                                    ),
                                )
                            })
                    })
                    .collect::<Result<Vec<u64>>>()?;
                let stem = format!("frf-{output}");
                (ChartKind::Frf { output, points }, stem)
            }
            "history" => {
                unused(&[
                    ("x", c.x.is_some()),
                    ("z", c.z.is_some()),
                    ("where", !c.wheres.is_empty()),
                    ("best", c.best.is_some()),
                    ("output", c.output.is_some()),
                    ("points", c.points.is_some()),
                    ("map", c.map.is_some()),
                ])?;
                if !plan.time {
                    return Err(key_err(
                        &key("kind"),
                        "a history chart needs the step-road time job ([time] with a step road)",
                    ));
                }
                if c.runs.is_empty() {
                    return Err(key_err(
                        &key("runs"),
                        "name at least one run, e.g. runs = [{ label = \"ISD on-off\", set = { law = \"on-off\" } }]",
                    ));
                }
                let mut runs = vec![];
                for (r, run) in c.runs.iter().enumerate() {
                    let sets: Vec<(String, String)> = run
                        .set
                        .iter()
                        .map(|(k, v)| (k.clone(), toml_text(v)))
                        .collect();
                    // The overrides must be valid now, not when the chart is drawn.
                    let mut probe = plan.clone();
                    for (sk, sv) in &sets {
                        probe.set(sk, sv).map_err(|e| {
                            key_err(&format!("chart[{k}].runs[{r}].set.{sk}"), e.to_string())
                        })?;
                    }
                    runs.push((run.label.clone(), sets));
                }
                let y = c.y.clone().unwrap_or_else(|| "z_s".into());
                let stem = format!("history-{y}");
                (ChartKind::History { y, runs }, stem)
            }
            other => {
                return Err(key_err(
                    &key("kind"),
                    format!("{other:?} is not \"map\", \"frf\" or \"history\""),
                ))
            }
        };
        let ext = c.format.clone().unwrap_or_else(|| "png".into());
        if ext != "png" && ext != "svg" {
            return Err(key_err(
                &key("format"),
                format!("{ext:?} is not \"png\" or \"svg\""),
            ));
        }
        let file = format!("{}.{ext}", c.file.clone().unwrap_or(stem));
        if file.contains('/') || file.starts_with('.') {
            return Err(key_err(&key("file"), "must be a plain file name"));
        }
        if out.iter().any(|o| o.file == file) {
            return Err(key_err(
                &key("file"),
                format!("{file} is already another chart's file; give this one file = \"…\""),
            ));
        }
        out.push(Chart { kind, file });
    }
    Ok(out)
}

/// The time-domain random road of a plan: the road, its realisations and the record length.
#[derive(Clone, Debug, PartialEq)]
pub struct RandomTime {
    pub road: RandomRoad,
    pub seed: u64,
    pub realisations: u32,
    /// Record over which the RMS values are taken, after the warm-up, s.
    pub record: f64,
}

fn key_err(key: &str, msg: impl Into<String>) -> Error {
    Error::input(key, msg)
}

/// Checks the `[frequency]` table and expands its grid.
fn check_frequency(f: &crate::spec::FrequencySpec) -> Result<FreqGrid> {
    let log = match f.spacing.as_deref().unwrap_or("log") {
        "log" => true,
        "linear" => false,
        other => {
            return Err(key_err(
                "frequency.spacing",
                format!("unknown spacing {other:?}; expected \"log\" or \"linear\""),
            ))
        }
    };
    let f_min = f.f_min.unwrap_or(0.1);
    let f_max = f.f_max.unwrap_or(30.0);
    if !f_min.is_finite() || f_min < 0.0 || (log && f_min <= 0.0) {
        let need = if log {
            "> 0 Hz with log spacing (or use spacing = \"linear\")"
        } else {
            "≥ 0 Hz"
        };
        return Err(key_err(
            "frequency.f_min",
            format!("must be {need}, got {f_min}"),
        ));
    }
    if !(f_max.is_finite() && f_max > f_min) {
        return Err(key_err(
            "frequency.f_max",
            format!("must be a finite frequency above f_min = {f_min} Hz, got {f_max}"),
        ));
    }
    let points = f.points.unwrap_or(1000);
    if points < 2 {
        return Err(key_err(
            "frequency.points",
            format!("must be at least 2, got {points}"),
        ));
    }
    if points > 10_000_000 {
        return Err(key_err(
            "frequency.points",
            format!("{points} frequencies per point is more than 10⁷; use fewer"),
        ));
    }
    Ok(FreqGrid::new(
        f_min,
        f_max,
        points as usize,
        log,
        f.curves.unwrap_or(false),
    ))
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
        q if v < 0.0 => Err(key_err(
            key,
            format!("must be zero or positive ({}), got {v}", q.unit()),
        )),
        _ => Ok(()),
    }
}

fn check_name(name: &str) -> Result<()> {
    let ok = !name.is_empty()
        && name != "."
        && name != ".."
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_' || c == '.');
    if ok {
        Ok(())
    } else {
        Err(key_err(
            "name",
            format!("{name:?} must be a plain file name (letters, digits, '-', '_', '.')"),
        ))
    }
}

/// `custom`: whether the spec defines `[[model.elements]]` (then "custom" is a layout too).
fn parse_layout(key: &str, s: &str, custom: bool) -> Result<String> {
    if Layout::preset(s).is_some() || (custom && s == "custom") {
        Ok(s.to_string())
    } else if s == "custom" {
        Err(key_err(
            key,
            "\"custom\" needs the network: add [[model.elements]] entries { kind, from, to, value }",
        ))
    } else {
        Err(key_err(
            key,
            format!(
                "unknown layout {s:?}; expected one of {}, or \"custom\" with [[model.elements]]",
                Layout::PRESETS.join(", ")
            ),
        ))
    }
}

/// The network of `[[model.elements]]`, checked: named nodes (`s`, `u` the masses, `road`),
/// element kinds, parameter names, and the structure ([`Layout::check`]).
fn custom_layout(
    elements: &[crate::spec::ElementSpec],
    params: &std::collections::BTreeMap<String, f64>,
) -> Result<(Option<Layout>, Vec<OwnParam>)> {
    use crate::model::{Element, ElementKind, Terminal, OWN_BASE, OWN_SLOTS};
    if elements.is_empty() {
        if let Some(name) = params.keys().next() {
            return Err(key_err(
                &format!("model.params.{name}"),
                "own parameters name values of a custom network: add [[model.elements]] that read it",
            ));
        }
        return Ok((None, vec![]));
    }
    let reserved = [
        "point", "layout", "law", "sensor", "height", "duration", "status",
    ];
    for name in params.keys() {
        if Param::from_name(name).is_some() || reserved.contains(&name.as_str()) {
            return Err(key_err(
                &format!("model.params.{name}"),
                "the name is taken by a model parameter or a column; choose another",
            ));
        }
        if name.is_empty() || !name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
            return Err(key_err(
                &format!("model.params.{name}"),
                "a parameter name is letters, digits and '_'",
            ));
        }
    }
    if params.len() > OWN_SLOTS {
        return Err(key_err(
            "model.params",
            format!("at most {OWN_SLOTS} own parameters, got {}", params.len()),
        ));
    }
    let own_names: Vec<&String> = params.keys().collect();
    let mut own_kind: Vec<Option<ElementKind>> = vec![None; own_names.len()];
    let mut nodes: Vec<String> = vec!["s".into(), "u".into()];
    let mut out = vec![];
    for (k, e) in elements.iter().enumerate() {
        let key = |f: &str| format!("model.elements[{k}].{f}");
        let kind = match e.kind.as_str() {
            "spring" => ElementKind::Spring,
            "damper" => ElementKind::Damper,
            "inerter" => ElementKind::Inerter,
            other => {
                return Err(key_err(
                    &key("kind"),
                    format!("{other:?} is not \"spring\", \"damper\" or \"inerter\""),
                ))
            }
        };
        let mut terminal = |f: &str, name: &str| -> Result<Terminal> {
            if name == "road" {
                return Ok(Terminal::Road);
            }
            if name.is_empty() || !name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
                return Err(key_err(
                    &key(f),
                    format!("{name:?} is not a node name (letters, digits, '_')"),
                ));
            }
            if let Some(i) = nodes.iter().position(|n| n == name) {
                return Ok(Terminal::Node(i));
            }
            nodes.push(name.to_string());
            Ok(Terminal::Node(nodes.len() - 1))
        };
        let from = terminal("from", &e.from)?;
        let to = terminal("to", &e.to)?;
        if from == to {
            return Err(key_err(
                &key("to"),
                format!("the element joins {} to itself", e.from),
            ));
        }
        let value = match Param::from_name(&e.value) {
            Some(p) => p.index(),
            None => {
                let k = own_names.iter().position(|n| **n == e.value).ok_or_else(|| {
                    let names: Vec<&str> = Param::ALL.iter().map(|p| p.name()).collect();
                    key_err(
                        &key("value"),
                        format!(
                            "unknown parameter {:?}; a value names one of {}, or an own parameter given in [model.params]",
                            e.value,
                            names.join(", ")
                        ),
                    )
                })?;
                match own_kind[k] {
                    Some(other) if other != kind => {
                        return Err(key_err(
                            &key("value"),
                            format!(
                                "{:?} is already the value of a {other:?}; one parameter measures one thing",
                                e.value
                            ),
                        ))
                    }
                    _ => own_kind[k] = Some(kind),
                }
                OWN_BASE + k
            }
        };
        out.push(Element {
            kind,
            from,
            to,
            value,
        });
    }
    let layout = Layout {
        name: "custom".into(),
        nodes,
        masses: vec![
            (crate::model::NODE_S, Param::Ms),
            (crate::model::NODE_U, Param::Mu),
        ],
        elements: out,
    };
    layout
        .check()
        .map_err(|e| key_err("model.elements", e.to_string()))?;
    let mut own = vec![];
    for (name, kind) in own_names.iter().zip(own_kind) {
        let quantity = match kind {
            Some(ElementKind::Spring) => Quantity::Stiffness,
            Some(ElementKind::Damper) => Quantity::Damping,
            Some(ElementKind::Inerter) => Quantity::Inertance,
            None => return Err(key_err(
                &format!("model.params.{name}"),
                "no element of the network reads it; name it as an element's value or remove it",
            )),
        };
        own.push(OwnParam {
            name: name.to_string(),
            quantity,
        });
    }
    Ok((Some(layout), own))
}

fn parse_law(key: &str, s: &str) -> Result<Law> {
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

fn parse_sensor(key: &str, s: &str) -> Result<Sensor> {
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

fn number(key: &str, v: &toml::Value) -> Result<f64> {
    match v {
        toml::Value::Float(f) => Ok(*f),
        toml::Value::Integer(i) => Ok(*i as f64),
        other => Err(key_err(
            key,
            format!("expected a number, got {}", other.type_str()),
        )),
    }
}

/// Expands `{ start, stop, steps, spacing }`: both ends included.
pub fn expand_range(key: &str, t: &toml::Table) -> Result<(Vec<f64>, &'static str)> {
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

/// Checks `[road]`: the step height, and the ISO 8608 road if `kind = "iso8608"`.
fn check_road(r: &crate::spec::RoadSpec) -> Result<(f64, Option<RandomRoad>)> {
    match r.kind.as_deref() {
        None | Some("step") => {
            for (key, set) in [
                ("road.class", r.class.is_some()),
                ("road.gd_n0", r.gd_n0.is_some()),
                ("road.speed", r.speed.is_some()),
            ] {
                if set {
                    return Err(key_err(
                        key,
                        "applies to kind = \"iso8608\" only; remove it or set road.kind",
                    ));
                }
            }
            let height = r.height.unwrap_or(0.02);
            if !(height.is_finite() && height != 0.0) {
                return Err(key_err(
                    "road.height",
                    format!("must be a non-zero finite height in m, got {height}"),
                ));
            }
            Ok((height, None))
        }
        Some("iso8608") => {
            if r.height.is_some() {
                return Err(key_err(
                    "road.height",
                    "applies to kind = \"step\" only; remove it",
                ));
            }
            let gd_n0 = match (&r.class, r.gd_n0) {
                (Some(_), Some(_)) => {
                    return Err(key_err(
                        "road.gd_n0",
                        "give either class or gd_n0, not both",
                    ))
                }
                (Some(c), None) => class_gd(c).ok_or_else(|| {
                    key_err(
                        "road.class",
                        format!("unknown ISO 8608 class {c:?}; expected \"A\" … \"H\""),
                    )
                })?,
                (None, Some(g)) => {
                    if !(g.is_finite() && g > 0.0) {
                        return Err(key_err(
                            "road.gd_n0",
                            format!("must be a positive finite PSD in m³, got {g}"),
                        ));
                    }
                    g
                }
                (None, None) => {
                    return Err(key_err(
                        "road.class",
                        "an iso8608 road needs class (\"A\" … \"H\") or gd_n0 (m³)",
                    ))
                }
            };
            let speed = r.speed.ok_or_else(|| {
                key_err(
                    "road.speed",
                    "an iso8608 road needs the driving speed in m/s",
                )
            })?;
            if !(speed.is_finite() && speed > 0.0) {
                return Err(key_err(
                    "road.speed",
                    format!("must be a positive finite speed in m/s, got {speed}"),
                ));
            }
            Ok((0.02, Some(RandomRoad { gd_n0, speed })))
        }
        Some(k) => Err(key_err(
            "road.kind",
            format!("unknown road kind {k:?}; expected \"step\" or \"iso8608\""),
        )),
    }
}

impl Plan {
    pub fn new(sf: &SpecFile, max_points: u64) -> Result<Plan> {
        let spec = &sf.spec;
        check_name(&spec.name)?;
        if spec.time.is_none() && spec.frequency.is_none() && spec.rms.is_none() {
            return Err(key_err(
                "time",
                "the spec asks for no job: add a [time] table (e.g. duration = 5.0), a [frequency] table or an [rms] table",
            ));
        }
        let frequency = spec.frequency.as_ref().map(check_frequency).transpose()?;
        let random_road = spec.road.kind.as_deref() == Some("iso8608");
        let duration = spec
            .time
            .as_ref()
            .and_then(|t| t.duration)
            .unwrap_or(if random_road { 60.0 } else { 5.0 });
        if !(duration.is_finite() && duration > 0.0) {
            return Err(key_err(
                "time.duration",
                format!("must be a positive number of seconds, got {duration}"),
            ));
        }
        let (height, random) = check_road(&spec.road)?;
        for (key, set) in [
            ("road.seed", spec.road.seed.is_some()),
            ("road.realisations", spec.road.realisations.is_some()),
        ] {
            if set && !(random.is_some() && spec.time.is_some()) {
                return Err(key_err(
                    key,
                    "applies to the time-domain random road only ([road] kind = \"iso8608\" with a [time] table)",
                ));
            }
        }
        let random_time = match (&random, &spec.time) {
            (Some(road), Some(_)) => {
                let seed = spec.road.seed.unwrap_or(1);
                if seed < 0 {
                    return Err(key_err(
                        "road.seed",
                        format!("must be a non-negative integer, got {seed}"),
                    ));
                }
                let realisations = spec.road.realisations.unwrap_or(4);
                if !(1..=1000).contains(&realisations) {
                    return Err(key_err(
                        "road.realisations",
                        format!("must be between 1 and 1000, got {realisations}"),
                    ));
                }
                Some(RandomTime {
                    road: road.clone(),
                    seed: seed as u64,
                    realisations: realisations as u32,
                    record: duration,
                })
            }
            _ => None,
        };
        let rms = match (&spec.rms, random) {
            (None, _) => None,
            (Some(_), Some(r)) => Some(r),
            (Some(_), None) => {
                return Err(key_err(
                    "rms",
                    "the [rms] job needs a random road: set [road] kind = \"iso8608\" with class (or gd_n0) and speed",
                ))
            }
        };
        let mut values = default_values();
        for p in Param::ALL {
            if let Some(v) = spec.model.get(p.name()) {
                check_value(&format!("model.{}", p.name()), p, v)?;
                values[p.index()] = v;
            }
        }
        let (custom, own) = custom_layout(&spec.model.elements, &spec.model.params)?;
        for (k, o) in own.iter().enumerate() {
            let v = spec.model.params[&o.name];
            check_quantity(&format!("model.params.{}", o.name), o.quantity, v)?;
            values[crate::model::OWN_BASE + k] = v;
        }
        let layout = parse_layout(
            "model.layout",
            spec.model.layout.as_deref().unwrap_or("shen-isd"),
            custom.is_some(),
        )?;
        let law = parse_law(
            "control.law",
            spec.control.law.as_deref().unwrap_or("passive"),
        )?;
        let sensor = parse_sensor(
            "control.sensor",
            spec.control.sensor.as_deref().unwrap_or("suspension"),
        )?;
        let base = Point {
            index: 0,
            layout,
            law,
            sensor,
            values,
        };

        let mut axes = vec![];
        for (name, v) in &spec.sweep {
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
                            .map(|s| parse_layout(&key, s, custom.is_some()))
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
                other => {
                    let own_slot = own.iter().position(|o| o.name == other);
                    let p = match own_slot {
                        Some(_) => Param::C,
                        None => Param::from_name(other).ok_or_else(|| {
                            key_err(
                                &key,
                                format!(
                                    "unknown sweep key; expected a model parameter ({}), an own parameter of [model.params], or layout, law, sensor",
                                    Param::ALL.map(|p| p.name()).join(", ")
                                ),
                            )
                        })?,
                    };
                    let (vals, spacing) =
                        match v {
                            toml::Value::Table(t) => expand_range(&key, t)?,
                            toml::Value::Array(a) => {
                                if a.is_empty() {
                                    return Err(key_err(
                                        &key,
                                        "the list is empty; give at least one value",
                                    ));
                                }
                                (
                                    a.iter()
                                        .map(|x| number(&key, x))
                                        .collect::<Result<Vec<_>>>()?,
                                    "list",
                                )
                            }
                            _ => return Err(key_err(
                                &key,
                                "expected { start, stop, steps[, spacing] } or a list of values",
                            )),
                        };
                    match own_slot {
                        Some(k) => {
                            for x in &vals {
                                check_quantity(&key, own[k].quantity, *x)?;
                            }
                            (
                                AxisValues::Own(crate::model::OWN_BASE + k, own[k].quantity, vals),
                                spacing,
                            )
                        }
                        None => {
                            for x in &vals {
                                check_value(&key, p, *x)?;
                            }
                            (AxisValues::Param(p, vals), spacing)
                        }
                    }
                }
            };
            axes.push(Axis {
                key: name.clone(),
                values,
                spacing,
            });
        }

        // c_min ≤ c_max in every combination.
        let range = |p: Param| -> (f64, f64) {
            axes.iter()
                .find_map(|a| match &a.values {
                    AxisValues::Param(q, v) if *q == p => Some((
                        v.iter().copied().fold(f64::INFINITY, f64::min),
                        v.iter().copied().fold(f64::NEG_INFINITY, f64::max),
                    )),
                    _ => None,
                })
                .unwrap_or((base.values[p.index()], base.values[p.index()]))
        };
        let (_, cmin_hi) = range(Param::CMin);
        let (cmax_lo, _) = range(Param::CMax);
        if cmin_hi > cmax_lo {
            return Err(key_err(
                "c_min/c_max",
                format!(
                    "c_min {cmin_hi} exceeds c_max {cmax_lo} in some grid points; every combination needs c_min ≤ c_max"
                ),
            ));
        }

        let mut total: u64 = 1;
        for a in &axes {
            total = total.saturating_mul(a.len() as u64);
        }
        if total > max_points {
            return Err(key_err(
                "sweep",
                format!(
                    "the grid has {total} points, more than the limit of {max_points}; shrink the axes or pass --max-points"
                ),
            ));
        }
        let mut layouts: Vec<Layout> = vec![];
        for name in Layout::PRESETS {
            layouts.push(Layout::preset(name).expect("presets exist"));
        }
        if let Some(c) = custom {
            let used = base.layout == "custom"
                || axes
                    .iter()
                    .any(|a| matches!(&a.values, AxisValues::Layout(v) if v.iter().any(|l| l == "custom")));
            if !used {
                return Err(key_err(
                    "model.elements",
                    "no point uses the network: set layout = \"custom\" (or sweep layout over it)",
                ));
            }
            layouts.push(c);
        }
        if random_time.is_some() {
            let damper_sensor = base.sensor == Sensor::Damper
                || axes.iter().any(
                    |a| matches!(&a.values, AxisValues::Sensor(v) if v.contains(&Sensor::Damper)),
                );
            if damper_sensor {
                return Err(key_err(
                    "control.sensor",
                    "the time-domain random road simulates the on-off law with the suspension sensor only; set sensor = \"suspension\"",
                ));
            }
        }
        if rms.is_some() {
            let on_sweep = axes.iter().any(
                |a| matches!(&a.values, AxisValues::Law(v) if v.iter().any(|l| *l != Law::Passive)),
            );
            if on_sweep {
                return Err(key_err(
                    "sweep.law",
                    "the [rms] job is exact for linear systems only: sweep law over [\"passive\"], and simulate semi-active laws with a [time] table in a spec of their own",
                ));
            }
            if base.law != Law::Passive
                && !axes.iter().any(|a| matches!(a.values, AxisValues::Law(_)))
            {
                return Err(key_err(
                    "control.law",
                    "the [rms] job is exact for linear systems only: set law = \"passive\", or simulate the law with a [time] table instead",
                ));
            }
        }
        let dt = spec
            .time
            .as_ref()
            .and_then(|t| t.dt)
            .unwrap_or(crate::step::rk4::DT);
        if random_time.is_some() && spec.time.as_ref().is_some_and(|t| t.dt.is_some()) {
            return Err(key_err(
                "time.dt",
                "applies to the continuous laws on the step road; the random road's step follows from its speed and wavelengths",
            ));
        }
        if !(dt.is_finite() && dt > 0.0 && dt <= duration / 10.0) {
            return Err(key_err(
                "time.dt",
                format!("must be a positive step of at most a tenth of the horizon (s), got {dt}"),
            ));
        }
        let mut plan = Plan {
            dt,
            name: spec.name.clone(),
            description: spec.description.clone(),
            spec_text: sf.text.clone(),
            axes,
            base,
            height,
            duration,
            time: spec.time.is_some() && random_time.is_none(),
            frequency,
            rms,
            random_time,
            total,
            charts: vec![],
            own,
            layouts,
        };
        plan.charts = check_charts(spec, &plan)?;
        Ok(plan)
    }

    /// Grid point `index` (row-major over the axes, the last axis fastest).
    pub fn point(&self, index: u64) -> Point {
        let mut p = self.base.clone();
        p.index = index;
        let mut rest = index;
        for a in self.axes.iter().rev() {
            let n = a.len() as u64;
            let k = (rest % n) as usize;
            rest /= n;
            match &a.values {
                AxisValues::Param(q, v) => p.values[q.index()] = v[k],
                AxisValues::Own(slot, _, v) => p.values[*slot] = v[k],
                AxisValues::Layout(v) => p.layout = v[k].clone(),
                AxisValues::Law(v) => p.law = v[k],
                AxisValues::Sensor(v) => p.sensor = v[k],
            }
        }
        p
    }

    pub fn layout(&self, name: &str) -> &Layout {
        self.layouts
            .iter()
            .find(|l| l.name == name)
            .expect("layout names are checked in the plan")
    }

    pub fn job(&self, p: &Point) -> StepJob {
        StepJob {
            layout: self.layout(&p.layout).clone(),
            values: p.values,
            law: p.law,
            sensor: p.sensor,
            height: self.height,
            duration: self.duration,
            dt: self.dt,
        }
    }

    /// Whether parameter `p` matters to the frequency job at `pt`: the passive linear
    /// system uses c as the controlled damper's value whatever the law.
    pub fn uses_frequency(&self, pt: &Point, p: Param) -> bool {
        match p {
            Param::CMin
            | Param::CMax
            | Param::CSky
            | Param::CGnd
            | Param::Alpha
            | Param::OmegaX
            | Param::DeadBand => false,
            _ => self.layout(&pt.layout).uses(p),
        }
    }

    /// Whether parameter `p` matters at point `pt` (unused ones are written as null).
    pub fn uses(&self, pt: &Point, p: Param) -> bool {
        match p {
            Param::C
            | Param::CMin
            | Param::CMax
            | Param::CSky
            | Param::CGnd
            | Param::Alpha
            | Param::OmegaX
            | Param::DeadBand => pt.law.uses(p) && self.layout(&pt.layout).uses(Param::C),
            _ => self.layout(&pt.layout).uses(p),
        }
    }

    /// Whether own parameter k matters at `pt` (its network is the point's layout).
    pub fn uses_own(&self, pt: &Point, k: usize) -> bool {
        self.layout(&pt.layout)
            .uses_slot(crate::model::OWN_BASE + k)
    }

    /// Applies `key=value` overrides (for `respmap simulate --set`).
    pub fn set(&mut self, key: &str, value: &str) -> Result<()> {
        let flag = format!("--set {key}");
        match key {
            "layout" => {
                let custom = self.layouts.iter().any(|l| l.name == "custom");
                self.base.layout = parse_layout(&flag, value, custom)?
            }
            "law" => self.base.law = parse_law(&flag, value)?,
            "sensor" => self.base.sensor = parse_sensor(&flag, value)?,
            "height" | "duration" => {
                let v: f64 = value
                    .parse()
                    .map_err(|_| key_err(&flag, format!("{value:?} is not a number")))?;
                if !(v.is_finite() && v != 0.0) || (key == "duration" && v <= 0.0) {
                    return Err(key_err(
                        &flag,
                        "must be a finite, non-zero number (duration > 0)",
                    ));
                }
                if key == "height" {
                    self.height = v
                } else {
                    self.duration = v
                }
            }
            other => {
                let v: f64 = value
                    .parse()
                    .map_err(|_| key_err(&flag, format!("{value:?} is not a number")))?;
                if let Some(k) = self.own.iter().position(|o| o.name == other) {
                    check_quantity(&flag, self.own[k].quantity, v)?;
                    self.base.values[crate::model::OWN_BASE + k] = v;
                    return Ok(());
                }
                let p = Param::from_name(other).ok_or_else(|| {
                    key_err(
                        &flag,
                        "unknown key; expected a model parameter, an own parameter, layout, law, sensor, height or duration",
                    )
                })?;
                check_value(&flag, p, v)?;
                self.base.values[p.index()] = v;
            }
        }
        if self.base.values[Param::CMin.index()] > self.base.values[Param::CMax.index()] {
            return Err(key_err(&flag, "c_min must not exceed c_max"));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table(s: &str) -> toml::Table {
        s.parse::<toml::Table>().unwrap()
    }

    #[test]
    fn ranges_include_both_ends() {
        let (v, _) =
            expand_range("sweep.b", &table("start = 0.0\nstop = 1000.0\nsteps = 51")).unwrap();
        assert_eq!(v.len(), 51);
        assert_eq!((v[0], v[50], v[1]), (0.0, 1000.0, 20.0));
        let (v, s) = expand_range(
            "sweep.k2",
            &table("start = 1e3\nstop = 1e5\nsteps = 3\nspacing = \"log\""),
        )
        .unwrap();
        assert_eq!(s, "log");
        assert_eq!(v[0], 1e3);
        assert!((v[1] - 1e4).abs() < 1e-9);
        assert_eq!(v[2], 1e5);
    }

    #[test]
    fn bad_ranges_name_the_key() {
        let e = expand_range("sweep.b", &table("start = 0.0\nstop = 1.0\nsteps = 0")).unwrap_err();
        assert_eq!(e.to_string(), "sweep.b: steps must be at least 1");
        let e = expand_range(
            "sweep.k2",
            &table("start = 0.0\nstop = 1.0\nsteps = 3\nspacing = \"log\""),
        )
        .unwrap_err();
        assert!(e.to_string().starts_with("sweep.k2: log spacing"));
    }
}
