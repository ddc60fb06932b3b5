//! The sweep spec: TOML text → typed tables, with unknown keys rejected. Values are checked
//! by the plan, above this module; this module only owns the file format.

use serde::Deserialize;

use crate::error::{Error, Result};

#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Spec {
    /// Output goes to `<out>/<name>/`.
    pub name: String,
    #[serde(default)]
    pub description: String,
    #[serde(default)]
    pub model: ModelSpec,
    #[serde(default)]
    pub control: ControlSpec,
    #[serde(default)]
    pub road: RoadSpec,
    pub time: Option<TimeSpec>,
    pub frequency: Option<FrequencySpec>,
    /// The analytic random-road job (needs `[road] kind = "iso8608"`).
    pub rms: Option<RmsSpec>,
    /// Axis name → `{ start, stop, steps, spacing }` or a list of values; kept in file order.
    #[serde(default, deserialize_with = "table")]
    pub sweep: toml::Table,
    /// `[[chart]]`: the design charts `respmap nightly` renders from this spec's maps.
    #[serde(default)]
    pub chart: Vec<ChartSpec>,
}

/// One `[[chart]]` table.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ChartSpec {
    /// "map" | "frf" | "history".
    pub kind: String,
    /// map: which map, "time" | "frequency" | "rms" (default: the spec's only one).
    pub map: Option<String>,
    /// map: the axes and the metric; history: `y` is the plotted column (default z_s).
    pub x: Option<String>,
    pub y: Option<String>,
    pub z: Option<String>,
    /// map: fixed values of the other swept axes.
    #[serde(default, rename = "where", deserialize_with = "table")]
    pub wheres: toml::Table,
    /// map: "min" (default) | "max" | "none".
    pub best: Option<String>,
    /// map: a metric whose cells above zero are hatched (e.g. contact_loss_time).
    pub mark: Option<String>,
    /// map: bounds as `best --subject-to` takes them ("travel_rms<0.011"); cells that break
    /// one are drawn pale and the best marked is the constrained one.
    #[serde(default)]
    pub subject_to: Vec<String>,
    /// map: the colour scale's ends (default: the values' range) and a log10 scale.
    pub zmin: Option<f64>,
    pub zmax: Option<f64>,
    pub log_z: Option<bool>,
    /// frf: "zs" (default) | "acc" | "travel" | "tyre", and the plan points.
    pub output: Option<String>,
    pub points: Option<Vec<i64>>,
    /// history: one curve per run, the spec's base point with `set` overrides.
    #[serde(default)]
    pub runs: Vec<HistoryRun>,
    /// The chart's file name under `<out>/<name>/` (default from the kind and axes), and its
    /// format "png" (default) | "svg".
    pub file: Option<String>,
    pub format: Option<String>,
}

/// A curve of a history chart.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HistoryRun {
    pub label: String,
    /// Overrides as in `respmap simulate --set`: a model parameter, layout, law, sensor,
    /// height or duration.
    #[serde(default, deserialize_with = "table")]
    pub set: toml::Table,
}

/// A free-form table (`[sweep]`, `where`, `set`). toml hands a date-time to serde as a table
/// with one private key; that is a date-time where a table belongs, not a key to report.
fn table<'de, D: serde::Deserializer<'de>>(d: D) -> Result<toml::Table, D::Error> {
    use serde::Deserialize;
    let t = toml::Table::deserialize(d)?;
    if t.len() == 1 && t.keys().all(|k| k.starts_with("$__toml_private")) {
        return Err(serde::de::Error::invalid_type(
            serde::de::Unexpected::Other("date-time"),
            &"a table { key = value, … }",
        ));
    }
    Ok(t)
}

#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelSpec {
    pub layout: Option<String>,
    pub m_s: Option<f64>,
    pub m_u: Option<f64>,
    pub k_t: Option<f64>,
    pub k1: Option<f64>,
    pub k2: Option<f64>,
    pub c: Option<f64>,
    pub b: Option<f64>,
    pub c_min: Option<f64>,
    pub c_max: Option<f64>,
    pub c_sky: Option<f64>,
    pub c_gnd: Option<f64>,
    pub alpha: Option<f64>,
    pub omega_x: Option<f64>,
    pub dead_band: Option<f64>,
    pub rebound_ratio: Option<f64>,
    /// End stops: their clearance on the travel (m) and stiffness (N/m).
    pub stop_gap: Option<f64>,
    pub k_stop: Option<f64>,
    /// The tyre can leave the road (its contact force cannot pull).
    pub tyre_lift_off: Option<bool>,
    /// `layout = "custom"`: the network's elements.
    #[serde(default)]
    pub elements: Vec<ElementSpec>,
    /// The custom network's own parameters, by name (values of its elements, sweepable).
    #[serde(default)]
    pub params: std::collections::BTreeMap<String, f64>,
}

/// One `[[model.elements]]` entry: a two-terminal element between named nodes.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ElementSpec {
    /// "spring" | "damper" | "inerter".
    pub kind: String,
    /// Node names: `s` (sprung mass), `u` (unsprung mass), `road`, or any other name for a
    /// massless node.
    pub from: String,
    pub to: String,
    /// The model parameter that gives its value.
    pub value: String,
}

#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControlSpec {
    pub law: Option<String>,
    pub sensor: Option<String>,
    /// The on-off damper's response delay, s.
    pub delay: Option<f64>,
}

#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RoadSpec {
    /// "step" | "bump" | "sine" | "profile" | "iso8608".
    pub kind: Option<String>,
    /// A profile's file (CSV `x,z` or Parquet x, z; m), relative to the spec's folder.
    pub file: Option<String>,
    /// Step or bump height, m.
    pub height: Option<f64>,
    /// Bump length along the road, m.
    pub length: Option<f64>,
    /// Sine amplitude, m, and frequency, Hz.
    pub amplitude: Option<f64>,
    pub frequency: Option<f64>,
    /// ISO 8608 class "A" … "H" (Gd(n0) the class's geometric mean), or `gd_n0` in m³.
    pub class: Option<String>,
    pub gd_n0: Option<f64>,
    /// Driving speed, m/s.
    pub speed: Option<f64>,
    /// Time-domain random road: seed of the realisations and how many (metrics averaged).
    pub seed: Option<i64>,
    pub realisations: Option<i64>,
    /// Time-domain random road: station spacing of the realisations, m.
    pub spacing: Option<f64>,
}

/// `[rms]`: no keys yet; its presence asks for the job.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RmsSpec {}

#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TimeSpec {
    pub duration: Option<f64>,
    /// The RK4 step of the continuous laws, s.
    pub dt: Option<f64>,
    /// Run the ISO 2631-1 Wk filter and write the comfort metrics (default false).
    pub comfort: Option<bool>,
}

#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrequencySpec {
    /// Hz.
    pub f_min: Option<f64>,
    pub f_max: Option<f64>,
    pub points: Option<i64>,
    /// "log" | "linear".
    pub spacing: Option<String>,
    /// Also write `frequency_curves.parquet`.
    pub curves: Option<bool>,
    /// "linear" (the passive system's transfer functions) | "periodic" (the steady states
    /// of the point's own law under a sine road).
    pub method: Option<String>,
    /// The periodic method's sine amplitude, m.
    pub amplitude: Option<f64>,
}

impl ModelSpec {
    pub fn get(&self, name: &str) -> Option<f64> {
        match name {
            "m_s" => self.m_s,
            "m_u" => self.m_u,
            "k_t" => self.k_t,
            "k1" => self.k1,
            "k2" => self.k2,
            "c" => self.c,
            "b" => self.b,
            "c_min" => self.c_min,
            "c_max" => self.c_max,
            "c_sky" => self.c_sky,
            "c_gnd" => self.c_gnd,
            "alpha" => self.alpha,
            "omega_x" => self.omega_x,
            "dead_band" => self.dead_band,
            "rebound_ratio" => self.rebound_ratio,
            "stop_gap" => self.stop_gap,
            "k_stop" => self.k_stop,
            _ => None,
        }
    }
}

/// The field and the expected names of serde's "unknown field `x`, expected one of `a`, `b`".
fn unknown_field(msg: &str) -> Option<(&str, Vec<&str>)> {
    let rest = msg.strip_prefix("unknown field `")?;
    let (field, rest) = rest.split_once('`')?;
    let expected = rest.split('`').skip(1).step_by(2).collect::<Vec<&str>>();
    Some((field, expected))
}

/// The table whose body holds byte `at`: `model`, or an array's element with its index,
/// `chart[1]`.
fn table_at(text: &str, at: usize) -> Option<String> {
    let array = |l: &str| {
        l.trim()
            .strip_prefix("[[")
            .and_then(|r| r.strip_suffix("]]"))
            .map(|t| t.trim().to_string())
    };
    let lines: Vec<&str> = text[..at].lines().collect();
    lines.iter().enumerate().rev().find_map(|(k, l)| {
        if let Some(name) = array(l) {
            let index = lines[..k]
                .iter()
                .filter(|p| array(p).as_deref() == Some(name.as_str()))
                .count();
            return Some(format!("{name}[{index}]"));
        }
        let l = l.trim();
        l.strip_prefix('[')
            .and_then(|r| r.strip_suffix(']'))
            .map(|t| t.trim().to_string())
    })
}

/// The `table.key` (or `key`) whose line holds byte `at`: the key left of the `=` on that
/// line, under the table the line is in.
fn key_at(text: &str, at: usize) -> Option<String> {
    let line_start = text[..at].rfind('\n').map_or(0, |i| i + 1);
    let line = text[line_start..].lines().next().unwrap_or("");
    let (key, _) = line.split_once('=')?;
    let key = key.trim().trim_matches('"');
    if key.is_empty() || key.starts_with('[') || key.starts_with('#') {
        return None;
    }
    Some(match table_at(text, line_start) {
        Some(t) => format!("{t}.{key}"),
        None => key.to_string(),
    })
}

/// Whether the value that starts at byte `at` is a TOML date-time.
fn is_datetime(text: &str, at: usize) -> bool {
    let token = text[at..]
        .split(['\n', ',', ']', '}', '#'])
        .next()
        .unwrap_or("")
        .trim();
    token.parse::<toml::value::Datetime>().is_ok()
}

/// serde's wording in a user's terms: no internal type names.
fn plain(msg: &str) -> String {
    let mut m = msg.to_string();
    for (from, to) in [
        ("expected struct ModelSpec", "expected the [model] table"),
        (
            "expected struct ControlSpec",
            "expected the [control] table",
        ),
        ("expected struct RoadSpec", "expected the [road] table"),
        ("expected struct TimeSpec", "expected the [time] table"),
        (
            "expected struct FrequencySpec",
            "expected the [frequency] table",
        ),
        ("expected struct RmsSpec", "expected the [rms] table"),
        ("expected struct ChartSpec", "expected a [[chart]] table"),
        (
            "expected struct ElementSpec",
            "expected a [[model.elements]] table",
        ),
        (
            "expected struct HistoryRun",
            "expected a [[chart.runs]] table",
        ),
        ("expected a sequence", "expected a list [ … ]"),
        ("expected f64", "expected a number"),
        ("expected i64", "expected a whole number"),
        ("expected a boolean", "expected true or false"),
        ("floating point", "number"),
        ("invalid type: ", ""),
        ("map, expected", "table, expected"),
        (
            "cannot recurse further; max recursion depth met",
            "nested too deeply (arrays or tables inside each other, more than the parser takes)",
        ),
    ] {
        m = m.replace(from, to);
    }
    m
}

/// A spec with its source text (stored in the output's metadata).
#[derive(Clone, Debug)]
pub struct SpecFile {
    pub path: String,
    pub text: String,
    pub spec: Spec,
}

impl Spec {
    pub fn parse(text: &str, path: &str) -> Result<Spec> {
        toml::from_str(text).map_err(|e| {
            let msg = e.message().to_string();
            let start = e.span().map(|s| s.start.min(text.len()));
            let at = start
                .map(|s| format!(" (line {})", text[..s].matches('\n').count() + 1))
                .unwrap_or_default();
            match unknown_field(&msg) {
                Some((field, expected)) => {
                    let table = start.and_then(|s| table_at(text, s));
                    let key = match table {
                        Some(t) => format!("{t}.{field}"),
                        None => field.to_string(),
                    };
                    let hint = crate::error::did_you_mean(field, expected.iter().copied())
                        .map(|m| format!("did you mean `{m}`? "))
                        .unwrap_or_default();
                    Error::input(
                        key,
                        format!(
                            "unknown key in {path}{at}; {hint}expected one of {}",
                            expected.join(", ")
                        ),
                    )
                }
                None => match start.and_then(|s| key_at(text, s)) {
                    Some(key) => {
                        let mut msg = plain(&msg);
                        // toml hands a date-time to serde as a map with a private key.
                        if start.is_some_and(|s| is_datetime(text, s)) {
                            msg = msg.replacen("table, expected", "date-time, expected", 1);
                        }
                        Error::input(key, format!("{msg} in {path}{at}"))
                    }
                    None => Error::file(path, format!("{}{at}", plain(&msg))),
                },
            }
        })
    }
}

impl SpecFile {
    pub fn read(path: &str) -> Result<SpecFile> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| Error::file_because(path, "cannot read the spec", e))?;
        let spec = Spec::parse(&text, path)?;
        Ok(SpecFile {
            path: path.to_string(),
            text,
            spec,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::Spec;
    use crate::model::PARAMS;

    /// Every parameter the table says a spec sets under `[model]` is a `ModelSpec` field that
    /// `ModelSpec::get` reads back under the parameter's name: the serde fields and the
    /// table cannot drift apart unnoticed.
    #[test]
    fn every_model_parameter_of_the_table_is_a_spec_field() {
        let mut seen = 0;
        for row in &PARAMS {
            let Some(key) = row.spec_key.strip_prefix("model.") else {
                continue;
            };
            // A switch is a bool in the spec (the plan reads it as 0 or 1): it must parse.
            let switch = row.quantity == crate::model::Quantity::Switch;
            let value = if switch { "true" } else { "1.25" };
            let text = format!("name = \"t\"\n[model]\n{key} = {value}\n");
            let spec =
                Spec::parse(&text, "t.toml").unwrap_or_else(|e| panic!("{}: {e:#}", row.spec_key));
            if !switch {
                assert_eq!(spec.model.get(row.name), Some(1.25), "{}", row.spec_key);
            }
            seen += 1;
        }
        assert!(seen > 10, "the table sets {seen} parameters under [model]");
    }
}
