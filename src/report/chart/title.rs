//! What a chart's subtitle says of the rows it draws: the job that computed them, the law and
//! the layout where they are one, and the road (kind, class, height, speed) from the spec the
//! map carries in its metadata.

use super::num;
use crate::report::map_file::{cell, Cell, MapFile};

/// `time job · on-off · shen-isd · ISO 8608 class C road at 20 m/s`: what `rows` of `map`
/// share. The law or layout is left out where the rows hold several (an axis of the chart).
pub fn context(map: &MapFile, rows: &[usize]) -> String {
    let spec = spec_table(map).unwrap_or_default();
    let stem = job_stem(map);
    let mut parts = vec![format!("{} job", job(&stem, &spec))];
    for name in ["law", "layout"] {
        if let Ok(c) = map.column("", name) {
            let mut seen: Vec<String> = rows
                .iter()
                .filter_map(|&r| match cell(c, r) {
                    Cell::Text(t) => Some(t),
                    _ => None,
                })
                .collect();
            seen.sort();
            seen.dedup();
            if let [one] = seen.as_slice() {
                parts.push(one.clone());
            }
        }
    }
    if let Some(road) = road(map, &stem, &spec) {
        parts.push(road);
    }
    parts.join(" · ")
}

/// The job of the file: its stem (`time`, `frequency`, `rms`, `frequency_curves`), or for a
/// chunk (`<job>/chunk=000002.parquet`) its folder's name.
fn job_stem(map: &MapFile) -> String {
    let stem = map
        .path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    if !stem.starts_with("chunk=") {
        return stem;
    }
    map.path
        .parent()
        .and_then(|p| p.file_name())
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or(stem)
}

/// Whether the spec's frequency job is the periodic one.
fn periodic(spec: &toml::Table) -> bool {
    spec.get("frequency")
        .and_then(|v| v.as_table())
        .and_then(|f| f.get("method"))
        .and_then(|m| m.as_str())
        == Some("periodic")
}

/// The job's name in words; the frequency job says its method.
fn job(stem: &str, spec: &toml::Table) -> String {
    match stem {
        "frequency" | "frequency_curves" if periodic(spec) => "periodic frequency".into(),
        "frequency" | "frequency_curves" => "linear frequency (passive system)".into(),
        "rms" => "analytic random-road RMS".into(),
        other => other.to_string(),
    }
}

fn spec_table(map: &MapFile) -> Option<toml::Table> {
    map.data
        .meta
        .get("respmap.spec")?
        .parse::<toml::Table>()
        .ok()
}

/// The road of the map's spec: `step 0.02 m road`, `bump 0.05 m × 2 m at 10 m/s`, `sine
/// 0.01 m at 2 Hz`, `profile road measured-road.csv at 15 m/s`, `ISO 8608 class C road at
/// 20 m/s`, `sine road 0.01 m over the band` for the periodic job; None for the linear
/// frequency job, which has no road.
fn road(map: &MapFile, stem: &str, spec: &toml::Table) -> Option<String> {
    let road = spec.get("road").and_then(|v| v.as_table());
    let get = |k: &str| road.and_then(|r| r.get(k));
    let number = |v: &toml::Value| v.as_float().or(v.as_integer().map(|i| i as f64));
    let f = |k: &str| get(k).and_then(number);
    let kind = get("kind").and_then(|v| v.as_str()).unwrap_or("step");
    let speed = |what: String| match f("speed") {
        Some(v) => format!("{what} at {} m/s", num(v)),
        None => what,
    };
    if matches!(stem, "frequency" | "frequency_curves") {
        // The linear job has no road; the periodic one drives a sine over its band.
        if !periodic(spec) {
            return None;
        }
        let amplitude = spec
            .get("frequency")
            .and_then(|v| v.as_table())
            .and_then(|t| t.get("amplitude"))
            .and_then(number);
        return Some(match amplitude {
            Some(a) => format!("sine road {} m over the band", num(a)),
            None => "sine road over the band".into(),
        });
    }
    Some(match kind {
        "bump" => speed(format!(
            "bump {} m × {} m",
            num(f("height").unwrap_or(0.0)),
            num(f("length").unwrap_or(0.0))
        )),
        "sine" => format!(
            "sine road {} m at {} Hz",
            num(f("amplitude").unwrap_or(0.0)),
            num(f("frequency").unwrap_or(0.0))
        ),
        "profile" => speed(format!(
            "profile road {}",
            get("file").and_then(|v| v.as_str()).unwrap_or("?")
        )),
        "iso8608" => {
            let class = match (get("class").and_then(|v| v.as_str()), f("gd_n0")) {
                (Some(c), _) => format!("class {c}"),
                (None, Some(g)) => format!("Gd(n0) {} m³", num(g)),
                (None, None) => String::new(),
            };
            speed(format!("ISO 8608 {class} road"))
        }
        // The step's height is in the time map's own column where the spec left it default.
        _ => match f("height").or_else(|| first_number(map, "height")) {
            Some(h) => format!("step {} m road", num(h)),
            None => "step road".into(),
        },
    })
}

/// The value of a numeric column in the first row, if it has one.
fn first_number(map: &MapFile, name: &str) -> Option<f64> {
    if map.rows() == 0 {
        return None;
    }
    match cell(map.column("", name).ok()?, 0) {
        Cell::Num(v) => Some(v),
        _ => None,
    }
}
