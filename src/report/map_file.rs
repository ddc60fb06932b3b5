//! A map file read back: its columns, the spec it came from, the rows a `--where` keeps, and
//! its design columns (those that say which design a row is), read from the file's own
//! schema so that every swept column — own parameters and law gains included — counts.

use std::path::{Path, PathBuf};

use crate::error::{Error, Result};
use crate::io::parquet::{read_parquet, ColData, Column, ParquetIn};
use crate::report::chart::{num, Units};

/// A value of a `--where key=value` filter, or of a column in one row.
#[derive(Clone, Debug, PartialEq)]
pub enum Cell {
    Num(f64),
    Text(String),
    Null,
}

impl Cell {
    pub fn show(&self) -> String {
        match self {
            Cell::Num(v) => num(*v),
            Cell::Text(s) => s.clone(),
            Cell::Null => "null".into(),
        }
    }
}

pub fn cell(c: &Column, row: usize) -> Cell {
    match &c.data {
        ColData::U64(v) => Cell::Num(v[row] as f64),
        ColData::I64(v) => v[row].map_or(Cell::Null, |x| Cell::Num(x as f64)),
        ColData::F64(v) => v[row].map_or(Cell::Null, Cell::Num),
        ColData::Str(v) => v[row].clone().map_or(Cell::Null, Cell::Text),
        ColData::Bool(v) => v[row].map_or(Cell::Null, |b| Cell::Text(b.to_string())),
        ColData::ListF64(_) => Cell::Null,
    }
}

/// A map file read for charting: its columns, the spec's name, the file's path.
pub struct MapFile {
    pub path: PathBuf,
    pub name: String,
    pub data: ParquetIn,
    /// The units of its columns.
    pub units: Units,
}

impl MapFile {
    /// Reads a respmap map; any other Parquet file is an error naming it.
    pub fn read(path: &Path) -> Result<MapFile> {
        let data = read_parquet(path)?;
        let spec = data.meta.get("respmap.spec").ok_or_else(|| {
            Error::file(
                path,
                "not a respmap file (no respmap.spec in its metadata); best and plot read the maps and histories respmap writes",
            )
        })?;
        let name = spec
            .parse::<toml::Table>()
            .ok()
            .and_then(|t| t.get("name").and_then(|v| v.as_str()).map(str::to_string))
            .unwrap_or_else(|| "respmap".into());
        let units = Units::from_meta(&data.meta);
        Ok(MapFile {
            path: path.to_path_buf(),
            name,
            data,
            units,
        })
    }

    /// Reads a map — one row per grid point with its `status` — for `best` and map charts;
    /// any other respmap file (gain curves, a time history) is an error naming it.
    pub fn read_map(path: &Path) -> Result<MapFile> {
        let m = MapFile::read(path)?;
        if !m.data.columns.iter().any(|c| c.name == "status") {
            let what = if m.data.columns.iter().any(|c| c.name == "freq") {
                "holds gain curves (plot frf draws them)"
            } else {
                "holds no grid points"
            };
            return Err(Error::file(
                path,
                format!("{what}: it is not a map (no status column); best and map charts read time.parquet, frequency.parquet or rms.parquet"),
            ));
        }
        Ok(m)
    }

    /// The design columns, in schema order: every column but the row id, the status, the
    /// metrics of its job ([`crate::columns::is_metric`]) and list columns. A map swept over
    /// a law gain, a dead band or an own parameter has that column among them.
    pub fn design_columns(&self) -> Vec<&Column> {
        self.data
            .columns
            .iter()
            .filter(|c| {
                !crate::columns::BOOKKEEPING.contains(&c.name.as_str())
                    && !crate::columns::is_metric(&c.name)
                    && !matches!(c.data, ColData::ListF64(_))
            })
            .collect()
    }

    pub fn rows(&self) -> usize {
        self.data.columns.first().map_or(0, |c| c.data.len())
    }

    /// The column `name`; a missing one is an error of `key` listing the columns there are.
    pub fn column(&self, key: &str, name: &str) -> Result<&Column> {
        self.data
            .columns
            .iter()
            .find(|c| c.name == name)
            .ok_or_else(|| {
                let names: Vec<&str> = self.data.columns.iter().map(|c| c.name.as_str()).collect();
                Error::input(
                    key,
                    format!(
                        "{} has no column {name:?}; its columns are {}",
                        self.path.display(),
                        names.join(", ")
                    ),
                )
            })
    }
}

/// Parses `key=value` filters (`--where`).
pub fn parse_wheres(w: &[String]) -> Result<Vec<(String, String)>> {
    w.iter()
        .map(|kv| {
            kv.split_once('=')
                .map(|(k, v)| (k.trim().to_string(), v.trim().to_string()))
                .ok_or_else(|| {
                    Error::input(
                        "--where",
                        format!("{kv:?} is not KEY=VALUE, e.g. --where c_max=1500"),
                    )
                })
        })
        .collect()
}

/// The rows of `keep` where every `key = value` of `wheres` holds (numbers to 1e-9 relative).
/// The rows of `keep` where every `key = value` of `wheres` holds. A number names the grid
/// value it is at the precision it is written with (`1021` is 1020.69…, `910.3` is
/// 910.3448…), or the value itself; a filter that names no value, or several, is an error
/// listing the values there are, sorted and printed so that they can be typed back.
pub fn filter_rows(
    map: &MapFile,
    mut keep: Vec<usize>,
    wheres: &[(String, String)],
) -> Result<Vec<usize>> {
    for (k, v) in wheres {
        let c = map.column("--where", k)?;
        let before: Vec<Cell> = keep.iter().map(|&r| cell(c, r)).collect();
        let target = resolve("--where", k, v, &before)?;
        keep.retain(|&r| cell(c, r) == target);
    }
    Ok(keep)
}

/// The value of a column that `want` names among `cells`; errors name `flag` (the CLI flag,
/// or a chart's `where` key).
pub(crate) fn resolve(flag: &str, key: &str, want: &str, cells: &[Cell]) -> Result<Cell> {
    let nums = distinct_numbers(cells);
    if let (Ok(w), false) = (want.trim().parse::<f64>(), nums.is_empty()) {
        if let Some(&x) = nums.iter().find(|&&x| same(x, w)) {
            return Ok(Cell::Num(x));
        }
        let near: Vec<f64> = nums
            .iter()
            .copied()
            .filter(|&x| names(want.trim(), w, x))
            .collect();
        match near.as_slice() {
            [x] => return Ok(Cell::Num(*x)),
            [] => {}
            more => {
                return Err(Error::input(
                    flag,
                    format!(
                    "{key} = {want} could be any of {} at the precision written; give more digits",
                    show_numbers(more).join(", ")
                ),
                ))
            }
        }
    }
    let exact = cells.iter().find(|c| match c {
        Cell::Text(s) => s == want,
        Cell::Null => want == "null",
        Cell::Num(_) => false,
    });
    exact.cloned().ok_or_else(|| {
        Error::input(
            flag,
            format!(
                "no row has {key} = {want}; its values are {}",
                match show_values(cells) {
                    v if v.is_empty() => "none (no row is left)".to_string(),
                    v => v.join(", "),
                }
            ),
        )
    })
}

/// Numbers equal to rounding.
fn same(x: f64, w: f64) -> bool {
    (x - w).abs() <= SAME_NUMBER * x.abs().max(w.abs())
}

/// Two numbers within this relative distance are the same grid value.
const SAME_NUMBER: f64 = 1e-9;
/// The fewest significant digits a listed grid value is printed with.
const MIN_DIGITS: usize = 4;

/// The sorted distinct numbers among `cells`.
fn distinct_numbers(cells: &[Cell]) -> Vec<f64> {
    let mut v: Vec<f64> = cells
        .iter()
        .filter_map(|c| match c {
            Cell::Num(x) => Some(*x),
            _ => None,
        })
        .collect();
    v.sort_by(f64::total_cmp);
    v.dedup_by(|a, b| same(*a, *b));
    v
}

/// Half a unit in the last digit of a number as written: `1021` → 0.5, `910.3` → 0.05,
/// `1.5e3` → 50.
fn written_tolerance(s: &str) -> f64 {
    let (mant, exp) = match s.find(['e', 'E']) {
        Some(i) => (&s[..i], s[i + 1..].parse::<i32>().unwrap_or(0)),
        None => (s, 0),
    };
    let decimals = mant.split_once('.').map_or(0, |(_, d)| d.len() as i32);
    0.5 * 10f64.powi(exp - decimals)
}

/// Whether `text` (which reads as `w`) names the grid value `x`: `x` rounds to it at the
/// precision it is written with (`1021` names 1020.69…, `910.3` names 910.3448…), or it is
/// `x` as respmap prints it anywhere, with [`MIN_DIGITS`] significant digits or more
/// (`15850` names 15 848.9…, though `20000` does not).
fn names(text: &str, w: f64, x: f64) -> bool {
    (x - w).abs() <= written_tolerance(text)
        || (MIN_DIGITS..=17).any(|d| with_digits(x, d).parse::<f64>().is_ok_and(|p| same(p, w)))
}

/// `x` with `digits` significant digits, as the shortest text that reads back to that.
fn with_digits(x: f64, digits: usize) -> String {
    let rounded: f64 = format!("{:.*e}", digits - 1, x).parse().unwrap_or(x);
    crate::io::parquet::csv_number(rounded)
}

/// Distinct numbers printed with the fewest digits (at least four) at which each printed
/// value names its own number and no other.
pub fn show_numbers(nums: &[f64]) -> Vec<String> {
    for digits in MIN_DIGITS..=17 {
        let shown: Vec<String> = nums.iter().map(|&x| with_digits(x, digits)).collect();
        let unique = shown.iter().zip(nums).all(|(s, &x)| {
            let w = s.parse::<f64>().unwrap_or(x);
            nums.iter().all(|&y| same(y, x) || !names(s, w, y))
        });
        if unique {
            return shown;
        }
    }
    nums.iter().map(|x| format!("{x}")).collect()
}

/// The distinct values among `cells`: numbers sorted ascending ([`show_numbers`]), then
/// texts sorted, then `null`.
pub fn show_values(cells: &[Cell]) -> Vec<String> {
    let mut out = show_numbers(&distinct_numbers(cells));
    let mut texts: Vec<String> = cells
        .iter()
        .filter_map(|c| match c {
            Cell::Text(s) => Some(s.clone()),
            _ => None,
        })
        .collect();
    texts.sort();
    texts.dedup();
    out.extend(texts);
    if cells.contains(&Cell::Null) {
        out.push("null".into());
    }
    out
}
