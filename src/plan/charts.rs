//! The `[[chart]]` tables, checked against the jobs and axes of the plan before any work.

use super::values::key_err;
use super::Plan;
use crate::error::Result;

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
        /// Mark the maximum (true), the minimum (false), or nothing.
        best: Option<bool>,
        /// Fixed values, the hatched metric, bounds and the colour scale.
        view: crate::report::chart::View,
    },
    /// Gain curves of `output` at plan points.
    Frf { output: String, points: Vec<u64> },
    /// Time histories of `y`: (label, overrides) per curve.
    History {
        y: String,
        runs: Vec<(String, Vec<(String, String)>)>,
    },
}

pub(super) fn toml_text(v: &toml::Value) -> String {
    match v {
        toml::Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

/// An axis' values as the map file holds them (numbers, or names).
fn axis_cells(axis: &super::sweep::Axis) -> Vec<crate::report::map_file::Cell> {
    use super::sweep::AxisValues;
    use crate::report::map_file::Cell;
    match &axis.values {
        AxisValues::Param(_, v) | AxisValues::Own(_, _, v) => {
            v.iter().map(|&x| Cell::Num(x)).collect()
        }
        AxisValues::Layout(v) => v.iter().map(|s| Cell::Text(s.clone())).collect(),
        AxisValues::Law(v) => v.iter().map(|l| Cell::Text(l.name().to_string())).collect(),
        AxisValues::Sensor(v) => v.iter().map(|s| Cell::Text(s.name().to_string())).collect(),
    }
}

/// Checks the `[[chart]]` tables against the jobs the spec asks for.
/// One `[[chart]]` table being checked: its index (for the keys of its errors) and fields.
struct Table<'a> {
    k: usize,
    c: &'a crate::spec::ChartSpec,
}

impl Table<'_> {
    fn key(&self, field: &str) -> String {
        format!("chart[{}].{field}", self.k)
    }

    /// A field the chart's kind needs.
    fn need(&self, field: &str, v: &Option<String>) -> Result<String> {
        v.clone().ok_or_else(|| {
            key_err(
                &self.key(field),
                format!("a {} chart needs {field}", self.c.kind),
            )
        })
    }

    /// Fields that do not apply to the chart's kind must be absent.
    fn unused(&self, fields: &[(&str, bool)]) -> Result<()> {
        match fields.iter().find(|(_, set)| *set) {
            Some((f, _)) => Err(key_err(
                &self.key(f),
                format!("does not apply to a {} chart", self.c.kind),
            )),
            None => Ok(()),
        }
    }
}

/// The map a `kind = "map"` table draws: its `map`, or the spec's one map.
fn chart_map(t: &Table, plan: &Plan) -> Result<String> {
    let maps: Vec<&str> = [
        ("time", plan.time || plan.random_time.is_some()),
        ("frequency", plan.frequency.is_some()),
        ("rms", plan.rms.is_some()),
    ]
    .iter()
    .filter(|m| m.1)
    .map(|m| m.0)
    .collect();
    Ok(match &t.c.map {
        Some(m) if maps.contains(&m.as_str()) => m.clone(),
        Some(m) => {
            return Err(key_err(
                &t.key("map"),
                format!(
                    "{m:?} is not a map of this spec; its maps are {}",
                    maps.join(", ")
                ),
            ))
        }
        None if maps.len() == 1 => maps[0].to_string(),
        None => {
            return Err(key_err(
                &t.key("map"),
                format!(
                    "the spec writes several maps; name one of {}",
                    maps.join(", ")
                ),
            ))
        }
    })
}

/// A map table's `where`: each key a swept axis other than the chart's own (`x`, `y`), each
/// value one of its axis' grid values, as `--where` would take it.
fn check_wheres(t: &Table, plan: &Plan, (x, y): (&str, &str)) -> Result<()> {
    for key in t.c.wheres.keys() {
        let swept = plan.axes.iter().any(|a| a.key == *key);
        if !swept || *key == x || *key == y {
            let others: Vec<&str> = plan
                .axes
                .iter()
                .map(|a| a.key.as_str())
                .filter(|k| *k != x && *k != y)
                .collect();
            let why = if swept {
                "is an axis of the chart itself".to_string()
            } else {
                "is not swept".to_string()
            };
            return Err(key_err(
                &format!("{}.{key}", t.key("where")),
                format!(
                    "{key} {why}; where fixes the other swept axes: {}",
                    if others.is_empty() {
                        "there are none".to_string()
                    } else {
                        others.join(", ")
                    }
                ),
            ));
        }
    }
    // Each fixed value must name one of its axis' grid values, as `--where` would.
    for (key, v) in &t.c.wheres {
        let axis = plan
            .axes
            .iter()
            .find(|a| a.key == *key)
            .expect("checked to be swept above");
        let cells = axis_cells(axis);
        crate::report::map_file::resolve(
            &format!("{}.{key}", t.key("where")),
            key,
            &toml_text(v),
            &cells,
        )?;
    }
    Ok(())
}

/// A `kind = "map"` table: the map, its axes (swept ones), the metric, the best mark.
fn map_chart(t: &Table, plan: &Plan) -> Result<(ChartKind, String)> {
    t.unused(&[
        ("output", t.c.output.is_some()),
        ("points", t.c.points.is_some()),
        ("runs", !t.c.runs.is_empty()),
    ])?;
    let map = chart_map(t, plan)?;
    let (x, y, z) = (
        t.need("x", &t.c.x)?,
        t.need("y", &t.c.y)?,
        t.need("z", &t.c.z)?,
    );
    for (f, axis) in [("x", &x), ("y", &y)] {
        if !plan.axes.iter().any(|a| a.key == *axis) {
            let swept: Vec<&str> = plan.axes.iter().map(|a| a.key.as_str()).collect();
            return Err(key_err(
                &t.key(f),
                format!(
                    "{axis} is not swept; the swept axes are {}",
                    swept.join(", ")
                ),
            ));
        }
    }
    // The metric and the fixed axes are checked here, before any work, not when the chart
    // is drawn after the sweep.
    let mut metrics = crate::columns::metrics_of_map(&map, plan.random_time.is_some());
    if map == "frequency" && plan.periodic() {
        metrics.extend(crate::columns::PERIODIC_COUNTS.map(String::from));
    }
    let bounds =
        t.c.subject_to
            .iter()
            .enumerate()
            .map(|(k, b)| {
                crate::report::best::Bound::parse(b)
                    .map_err(|e| key_err(&format!("{}[{k}]", t.key("subject_to")), e.to_string()))
            })
            .collect::<Result<Vec<_>>>()?;
    let bound_keys: Vec<String> = (0..bounds.len())
        .map(|k| format!("subject_to[{k}]"))
        .collect();
    let named = [("z", Some(&z)), ("mark", t.c.mark.as_ref())]
        .into_iter()
        .map(|(f, n)| (f.to_string(), n.cloned()))
        .chain(
            bound_keys
                .iter()
                .zip(&bounds)
                .map(|(k, b)| (k.clone(), Some(b.metric.clone()))),
        );
    for (f, name) in named {
        let Some(name) = name.as_ref() else { continue };
        let f = f.as_str();
        if !metrics.contains(name) {
            let hint = crate::error::did_you_mean(name, metrics.iter().map(|m| m.as_str()))
                .map(|m| format!("did you mean {m:?}? "))
                .unwrap_or_default();
            return Err(key_err(
                &t.key(f),
                format!(
                    "{name:?} is not a metric of the {map} map; {hint}its metrics are {}",
                    metrics.join(", ")
                ),
            ));
        }
    }
    check_wheres(t, plan, (&x, &y))?;
    let best = match t.c.best.as_deref().unwrap_or("min") {
        "min" => Some(false),
        "max" => Some(true),
        "none" => None,
        other => {
            return Err(key_err(
                &t.key("best"),
                format!("{other:?} is not \"min\", \"max\" or \"none\""),
            ))
        }
    };
    let wheres =
        t.c.wheres
            .iter()
            .map(|(k, v)| (k.clone(), toml_text(v)))
            .collect();
    let view = crate::report::chart::View {
        wheres,
        mark: t.c.mark.clone(),
        subject_to: bounds,
        z_min: t.c.zmin,
        z_max: t.c.zmax,
        log_z: t.c.log_z.unwrap_or(false),
    };
    view.check(&|o| t.key(o))?;
    let stem = format!("{z}-{x}-{y}");
    Ok((
        ChartKind::Map {
            map,
            x,
            y,
            z,
            best,
            view,
        },
        stem,
    ))
}

/// A `kind = "frf"` table: the curves exist, the output and the plan points.
fn frf_chart(t: &Table, plan: &Plan) -> Result<(ChartKind, String)> {
    t.unused(&[
        ("x", t.c.x.is_some()),
        ("y", t.c.y.is_some()),
        ("z", t.c.z.is_some()),
        ("where", !t.c.wheres.is_empty()),
        ("best", t.c.best.is_some()),
        ("mark", t.c.mark.is_some()),
        ("subject_to", !t.c.subject_to.is_empty()),
        ("zmin", t.c.zmin.is_some()),
        ("zmax", t.c.zmax.is_some()),
        ("log_z", t.c.log_z.is_some()),
        ("runs", !t.c.runs.is_empty()),
    ])?;
    if !plan.frequency.as_ref().is_some_and(|g| g.curves) {
        return Err(key_err(
            &t.key("kind"),
            "an frf chart needs the curves: set curves = true in [frequency]",
        ));
    }
    let output = t.c.output.clone().unwrap_or_else(|| "zs".into());
    if !crate::frequency::OUTPUTS.contains(&output.as_str()) {
        return Err(key_err(
            &t.key("output"),
            format!(
                "{output:?} is not one of {}",
                crate::frequency::OUTPUTS.join(", ")
            ),
        ));
    }
    let points = t.c.points.clone().unwrap_or_default();
    if points.is_empty() {
        return Err(key_err(
            &t.key("points"),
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
                        &t.key("points"),
                        format!(
                            "{p} is not a plan point (0 … {})",
                            plan.total.saturating_sub(1)
                        ),
                    )
                })
        })
        .collect::<Result<Vec<u64>>>()?;
    let stem = format!("frf-{output}");
    Ok((ChartKind::Frf { output, points }, stem))
}

/// A `kind = "history"` table: the step job, its runs with overrides valid now.
fn history_chart(t: &Table, plan: &Plan) -> Result<(ChartKind, String)> {
    t.unused(&[
        ("x", t.c.x.is_some()),
        ("z", t.c.z.is_some()),
        ("where", !t.c.wheres.is_empty()),
        ("best", t.c.best.is_some()),
        ("mark", t.c.mark.is_some()),
        ("subject_to", !t.c.subject_to.is_empty()),
        ("zmin", t.c.zmin.is_some()),
        ("zmax", t.c.zmax.is_some()),
        ("log_z", t.c.log_z.is_some()),
        ("output", t.c.output.is_some()),
        ("points", t.c.points.is_some()),
        ("map", t.c.map.is_some()),
    ])?;
    if !plan.time {
        return Err(key_err(
            &t.key("kind"),
            "a history chart needs the step-road time job ([time] with a step road)",
        ));
    }
    if t.c.runs.is_empty() {
        return Err(key_err(
            &t.key("runs"),
            "name at least one run, e.g. runs = [{ label = \"ISD on-off\", set = { law = \"on-off\" } }]",
        ));
    }
    let mut runs = vec![];
    for (r, run) in t.c.runs.iter().enumerate() {
        let sets: Vec<(String, String)> = run
            .set
            .iter()
            .map(|(k, v)| (k.clone(), toml_text(v)))
            .collect();
        // The overrides must be valid now, not when the chart is drawn.
        let mut probe = plan.clone();
        for (sk, sv) in &sets {
            probe
                .set(sk, sv)
                .map_err(|e| key_err(&format!("chart[{}].runs[{r}].set.{sk}", t.k), e.chain()))?;
        }
        runs.push((run.label.clone(), sets));
    }
    let y = t.c.y.clone().unwrap_or_else(|| "z_s".into());
    let stem = format!("history-{y}");
    Ok((ChartKind::History { y, runs }, stem))
}

pub(super) fn check_charts(spec: &crate::spec::Spec, plan: &Plan) -> Result<Vec<Chart>> {
    let mut out: Vec<Chart> = vec![];
    for (k, c) in spec.chart.iter().enumerate() {
        let t = Table { k, c };
        let (kind, stem) = match c.kind.as_str() {
            "map" => map_chart(&t, plan)?,
            "frf" => frf_chart(&t, plan)?,
            "history" => history_chart(&t, plan)?,
            other => {
                return Err(key_err(
                    &t.key("kind"),
                    format!("{other:?} is not \"map\", \"frf\" or \"history\""),
                ))
            }
        };
        // `file = "chart.svg"` names its format; `file = "chart"` takes `format` (png).
        let named = c.file.as_deref().and_then(|f| {
            ["png", "svg"]
                .into_iter()
                .find(|e| f.ends_with(&format!(".{e}")))
                .map(|e| (f[..f.len() - e.len() - 1].to_string(), e.to_string()))
        });
        let ext = match (&named, &c.format) {
            (Some((_, e)), Some(f)) if e != f => {
                return Err(key_err(
                    &t.key("format"),
                    format!(
                        "{f:?} differs from the extension of file = {:?}; drop one",
                        c.file.as_deref().unwrap_or("")
                    ),
                ))
            }
            (Some((_, e)), _) => e.clone(),
            (None, f) => f.clone().unwrap_or_else(|| "png".into()),
        };
        if ext != "png" && ext != "svg" {
            return Err(key_err(
                &t.key("format"),
                format!("{ext:?} is not \"png\" or \"svg\""),
            ));
        }
        let base = match named {
            Some((b, _)) => b,
            None => c.file.clone().unwrap_or(stem),
        };
        let file = format!("{base}.{ext}");
        if file.contains('/') || file.starts_with('.') {
            return Err(key_err(&t.key("file"), "must be a plain file name"));
        }
        if out.iter().any(|o| o.file == file) {
            return Err(key_err(
                &t.key("file"),
                format!("{file} is already another chart's file; give this one file = \"…\""),
            ));
        }
        out.push(Chart { kind, file });
    }
    Ok(out)
}
