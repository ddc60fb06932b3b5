//! A map file read back: its columns, the spec it came from, the rows a `--where` keeps, and
//! its design columns (those that say which design a row is), read from the file's own
//! schema so that every swept column — own parameters and law gains included — counts.

use std::path::{Path, PathBuf};

use crate::error::{Error, Result};
use crate::report::chart::num;
use crate::report::parquet::{read_parquet, ColData, Column, ParquetIn};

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

    pub fn matches(&self, want: &str) -> bool {
        match self {
            Cell::Num(v) => want
                .parse::<f64>()
                .is_ok_and(|w| (v - w).abs() <= 1e-9 * v.abs().max(w.abs())),
            Cell::Text(s) => s == want,
            Cell::Null => want == "null",
        }
    }
}

pub fn cell(c: &Column, row: usize) -> Cell {
    match &c.data {
        ColData::U64(v) => Cell::Num(v[row] as f64),
        ColData::I64(v) => v[row].map_or(Cell::Null, |x| Cell::Num(x as f64)),
        ColData::F64(v) => v[row].map_or(Cell::Null, Cell::Num),
        ColData::Str(v) => v[row].clone().map_or(Cell::Null, Cell::Text),
        ColData::ListF64(_) => Cell::Null,
    }
}

/// A map file read for charting: its columns, the spec's name, the file's path.
pub struct MapFile {
    pub path: PathBuf,
    pub name: String,
    pub data: ParquetIn,
}

impl MapFile {
    /// Reads a respmap map; any other Parquet file is an error naming it.
    pub fn read(path: &Path) -> Result<MapFile> {
        let data = read_parquet(path)?;
        let spec = data.meta.get("respmap.spec").ok_or_else(|| {
            Error::file(
                path,
                "not a respmap file (no respmap.spec in its metadata); plot reads the maps and histories respmap writes",
            )
        })?;
        let name = spec
            .parse::<toml::Table>()
            .ok()
            .and_then(|t| t.get("name").and_then(|v| v.as_str()).map(str::to_string))
            .unwrap_or_else(|| "respmap".into());
        Ok(MapFile {
            path: path.to_path_buf(),
            name,
            data,
        })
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
/// A filter that leaves no row is an error listing the values there are.
pub fn filter_rows(
    map: &MapFile,
    mut keep: Vec<usize>,
    wheres: &[(String, String)],
) -> Result<Vec<usize>> {
    for (k, v) in wheres {
        let c = map.column("--where", k)?;
        let before: Vec<Cell> = keep.iter().map(|&r| cell(c, r)).collect();
        keep.retain(|&r| cell(c, r).matches(v));
        if keep.is_empty() {
            let mut seen: Vec<String> = before.iter().map(Cell::show).collect();
            seen.sort();
            seen.dedup();
            return Err(Error::input(
                "--where",
                format!("no row has {k} = {v}; its values are {}", seen.join(", ")),
            ));
        }
    }
    Ok(keep)
}
