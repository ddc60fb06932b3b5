//! The nightly regeneration: every spec in a folder → its maps and the charts its
//! `[[chart]]` tables declare, under `<out>/<name>/`, then `<out>/index.md` listing every chart
//! with its spec, engine version, date and key numbers. A spec whose text and the engine
//! version are unchanged since its last run (recorded in `<out>/<name>/nightly.toml` and in
//! the maps' metadata) is skipped; `force` reruns all.

use std::path::{Path, PathBuf};

use crate::error::{Error, Result};
use crate::io::parquet::read_footer;
use crate::jobs::run::{plan_sha256, run_plan, simulate, stems};
use crate::plan::{ChartKind, Plan, DEFAULT_MAX_POINTS};
use crate::report::chart;
use crate::report::map_file::MapFile;
use crate::spec::SpecFile;

const RECORD: &str = "nightly.toml";
/// Sampling step of history charts, s.
const HISTORY_DT: f64 = 1e-3;

/// What one chart showed.
#[derive(Clone, Debug, PartialEq)]
pub struct ChartRecord {
    pub file: String,
    pub title: String,
    /// The key numbers: the best point of a map, the peaks of curves.
    pub key: String,
}

/// What the last run of a spec produced (`<out>/<name>/nightly.toml`).
#[derive(Clone, Debug, PartialEq)]
pub struct Record {
    pub spec: String,
    pub description: String,
    pub spec_sha256: String,
    pub version: String,
    /// UTC date of the run, YYYY-MM-DD.
    pub date: String,
    pub points: u64,
    pub seconds: f64,
    pub charts: Vec<ChartRecord>,
}

fn q(s: &str) -> String {
    toml::Value::String(s.to_string()).to_string()
}

impl Record {
    fn to_toml(&self) -> String {
        let mut t = format!(
            "spec = {}\ndescription = {}\nspec_sha256 = {}\nversion = {}\ndate = {}\npoints = {}\nseconds = {}\n",
            q(&self.spec),
            q(&self.description),
            q(&self.spec_sha256),
            q(&self.version),
            q(&self.date),
            self.points,
            self.seconds
        );
        for c in &self.charts {
            t.push_str(&format!(
                "\n[[chart]]\nfile = {}\ntitle = {}\nkey = {}\n",
                q(&c.file),
                q(&c.title),
                q(&c.key)
            ));
        }
        t
    }

    fn read(path: &Path) -> Option<Record> {
        let t: toml::Table = std::fs::read_to_string(path).ok()?.parse().ok()?;
        let s = |k: &str| t.get(k).and_then(|v| v.as_str()).map(str::to_string);
        let charts = t
            .get("chart")
            .and_then(|c| c.as_array())
            .map(|a| {
                a.iter()
                    .filter_map(|c| {
                        let g = |k: &str| c.get(k).and_then(|v| v.as_str()).map(str::to_string);
                        Some(ChartRecord {
                            file: g("file")?,
                            title: g("title")?,
                            key: g("key")?,
                        })
                    })
                    .collect()
            })
            .unwrap_or_default();
        Some(Record {
            spec: s("spec")?,
            description: s("description").unwrap_or_default(),
            spec_sha256: s("spec_sha256")?,
            version: s("version")?,
            date: s("date")?,
            points: t.get("points")?.as_integer()? as u64,
            seconds: t.get("seconds")?.as_float()?,
            charts,
        })
    }
}

/// Today's UTC date, YYYY-MM-DD.
pub fn today() -> String {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs()) as i64;
    // Days to civil date (proleptic Gregorian), after Howard Hinnant's algorithm.
    let z = secs.div_euclid(86_400) + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!("{y:04}-{m:02}-{d:02}")
}

/// Whether the spec's last run is current: same spec text and engine version, every map and
/// chart in place.
fn up_to_date(plan: &Plan, dir: &Path) -> bool {
    let sha = plan_sha256(plan);
    let version = env!("CARGO_PKG_VERSION");
    let Some(rec) = Record::read(&dir.join(RECORD)) else {
        return false;
    };
    if rec.spec_sha256 != sha || rec.version != version {
        return false;
    }
    let maps_current = stems(plan).iter().all(|s| {
        read_footer(&dir.join(format!("{s}.parquet"))).is_ok_and(|(m, _)| {
            m.get("respmap.spec_sha256") == Some(&sha)
                && m.get("respmap.version").map(String::as_str) == Some(version)
        })
    });
    maps_current && plan.charts.iter().all(|c| dir.join(&c.file).exists())
}

/// Draws one chart of the plan into `dir`.
fn draw(plan: &Plan, dir: &Path, c: &crate::plan::Chart) -> Result<ChartRecord> {
    let out = dir.join(&c.file);
    let (title, key) = match &c.kind {
        ChartKind::Map {
            map,
            x,
            y,
            z,
            best,
            view,
        } => {
            let m = MapFile::read_map(&dir.join(format!("{map}.parquet")))?;
            let s = chart::slice(&m, x, y, z, view)?;
            chart::plot_map(&s, *best, &out)?;
            let key = best
                .and_then(|b| chart::best_text(&s, b))
                .unwrap_or_default();
            (format!("{z} over {x} × {y}"), key)
        }
        ChartKind::Frf { output, points } => {
            let lines = chart::frf(&dir.join("frequency_curves.parquet"), output, points)?;
            chart::plot_lines(&lines, &out)?;
            (format!("{output}_gain"), chart::peaks(&lines))
        }
        ChartKind::History { y, runs } => {
            let mut series = vec![];
            for (label, sets) in runs {
                let mut p = plan.clone();
                for (k, v) in sets {
                    p.set(k, v)?;
                }
                let h = simulate(&p, HISTORY_DT, None)?;
                let col = |name: &str| {
                    h.columns
                        .iter()
                        .find(|c| c.0 == name)
                        .map(|c| c.1.clone())
                        .ok_or_else(|| {
                            Error::input("chart.y", format!("a history has no column {name}"))
                        })
                };
                series.push(chart::Series {
                    label: label.clone(),
                    x: col("t")?,
                    y: col(y)?,
                });
            }
            let lines = chart::Lines {
                title: format!("{}: {y}", plan.name),
                x_name: "t".into(),
                y_name: y.clone(),
                log_x: false,
                log_y: false,
                series,
                units: chart::Units::default(),
            };
            chart::plot_lines(&lines, &out)?;
            (format!("{y} histories"), chart::peaks(&lines))
        }
    };
    Ok(ChartRecord {
        file: c.file.clone(),
        title,
        key,
    })
}

/// Runs one spec's maps and charts and records them.
fn regenerate(sf: &SpecFile, plan: &Plan, out: &Path) -> Result<Record> {
    let dir = out.join(&plan.name);
    let started = std::time::Instant::now();
    run_plan(plan, out, &|_| {})?;
    let seconds = started.elapsed().as_secs_f64();
    let mut charts = vec![];
    for c in &plan.charts {
        charts.push(draw(plan, &dir, c)?);
    }
    // Charts the spec no longer declares go.
    if let Some(old) = Record::read(&dir.join(RECORD)) {
        for c in old.charts {
            if !charts.iter().any(|n| n.file == c.file) {
                let _ = std::fs::remove_file(dir.join(&c.file));
            }
        }
    }
    let rec = Record {
        spec: Path::new(&sf.path)
            .file_name()
            .map_or(sf.path.clone(), |f| f.to_string_lossy().into_owned()),
        description: plan.description.clone(),
        spec_sha256: plan_sha256(plan),
        version: env!("CARGO_PKG_VERSION").to_string(),
        date: today(),
        points: plan.total,
        seconds: (seconds * 1000.0).round() / 1000.0,
        charts,
    };
    let path = dir.join(RECORD);
    crate::io::staged::Staged::write(&path, rec.to_toml().as_bytes())?;
    Ok(rec)
}

/// The outcome of a nightly run, spec by spec (file name, what happened).
pub struct Summary {
    pub ran: Vec<String>,
    pub skipped: Vec<String>,
    pub failed: Vec<(String, String)>,
    pub index: PathBuf,
}

/// Regenerates every `*.toml` spec in `sweeps` into `out` and writes `out/index.md`. A spec
/// that fails is reported and the others still run.
pub fn nightly(sweeps: &Path, out: &Path, force: bool, say: &dyn Fn(&str)) -> Result<Summary> {
    let mut specs: Vec<PathBuf> = std::fs::read_dir(sweeps)
        .map_err(|e| Error::input("--sweeps", format!("{}: {e}", sweeps.display())))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    specs.sort();
    if specs.is_empty() {
        return Err(Error::input(
            "--sweeps",
            format!("{} holds no .toml specs", sweeps.display()),
        ));
    }
    let mut sum = Summary {
        ran: vec![],
        skipped: vec![],
        failed: vec![],
        index: out.join("index.md"),
    };
    let mut records = vec![];
    for path in &specs {
        let shown = path.display().to_string();
        let loaded = SpecFile::read(&shown).and_then(|sf| {
            let plan = Plan::new(&sf, DEFAULT_MAX_POINTS)?;
            Ok((sf, plan))
        });
        let (sf, plan) = match loaded {
            Ok(x) => x,
            Err(e) => {
                say(&format!("{shown}: failed: {}", e.chain()));
                sum.failed.push((shown, e.chain()));
                continue;
            }
        };
        let dir = out.join(&plan.name);
        if !force && up_to_date(&plan, &dir) {
            say(&format!("{shown}: unchanged, skipped"));
            sum.skipped.push(shown);
            records.extend(Record::read(&dir.join(RECORD)).map(|r| (plan.name.clone(), r)));
            continue;
        }
        match regenerate(&sf, &plan, out) {
            Ok(rec) => {
                say(&format!(
                    "{shown}: {} points in {:.2} s, {} charts",
                    rec.points,
                    rec.seconds,
                    rec.charts.len()
                ));
                sum.ran.push(shown);
                records.push((plan.name.clone(), rec));
            }
            Err(e) => {
                say(&format!("{shown}: failed: {}", e.chain()));
                sum.failed.push((shown, e.chain()));
            }
        }
    }
    write_index(&sum.index, sweeps, &records)?;
    Ok(sum)
}

fn write_index(path: &Path, sweeps: &Path, records: &[(String, Record)]) -> Result<()> {
    let mut md = format!(
        "# respmap results\n\nRegenerated by `respmap nightly` from the specs in `{}/`; a spec whose text and engine version are unchanged keeps its last run.\n\n| spec | description | points | engine | date | run time |\n|---|---|---|---|---|---|\n",
        sweeps.display()
    );
    for (name, r) in records {
        md.push_str(&format!(
            "| [{}](#{}) | {} | {} | respmap {} | {} | {:.2} s |\n",
            r.spec,
            name,
            r.description.replace('|', "\\|"),
            r.points,
            r.version,
            r.date,
            r.seconds
        ));
    }
    for (name, r) in records {
        md.push_str(&format!(
            "\n## {name}\n\n`sweeps/{}` — {} ({} points, respmap {}, {}). Maps: `{name}/`.\n",
            r.spec, r.description, r.points, r.version, r.date
        ));
        if r.charts.is_empty() {
            md.push_str("\nNo charts declared.\n");
        }
        for c in &r.charts {
            md.push_str(&format!(
                "\n![{}]({name}/{})\n\n{}\n",
                c.title,
                c.file,
                if c.key.is_empty() {
                    String::new()
                } else {
                    format!("Key numbers: {}", c.key)
                }
            ));
        }
    }
    crate::io::staged::Staged::write(path, md.as_bytes())
}
