//! `[road] kind = "profile"`: the road file read and checked (CSV with a header `x,z`, or
//! Parquet with double columns x and z; metres), every fault named by `road.file` and row.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use super::values::key_err;
use crate::error::Result;
use crate::road::profile::{ProfileError, ProfileRoad};

/// The most samples a profile file may hold (16 bytes each in memory, shared by every point).
pub const MAX_PROFILE_ROWS: usize = 50_000_000;

/// A profile road with where it came from: its path as the spec gives it and the SHA-256 of
/// its bytes (part of the spec's identity, so a changed file reruns the nightly map).
#[derive(Clone, Debug, PartialEq)]
pub struct RoadFile {
    pub name: String,
    pub sha256: String,
    pub road: Arc<ProfileRoad>,
}

const KEY: &str = "road.file";

/// Reads `name` (relative to the spec's folder `dir`) as a profile driven at `speed`.
pub fn read_profile(dir: &Path, name: &str, speed: f64) -> Result<RoadFile> {
    let path: PathBuf = dir.join(name);
    let bytes = std::fs::read(&path).map_err(|e| {
        key_err(
            KEY,
            format!(
                "cannot read {}: {e}; the path is relative to the spec's folder",
                path.display()
            ),
        )
    })?;
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    let (x, z, line_of) = match ext.as_deref() {
        Some("csv") => csv(&bytes)?,
        Some("parquet") => parquet(&path)?,
        _ => {
            return Err(key_err(
                KEY,
                format!(
                    "{name}: expected a .csv file (header x,z) or a .parquet file (columns x, z)"
                ),
            ))
        }
    };
    let road = ProfileRoad::new(x, z, speed).map_err(|e| {
        let at = match &e {
            ProfileError::NonFinite { row, .. } | ProfileError::NotIncreasing { row, .. } => {
                line_of(*row)
                    .map(|l| format!(" (line {l})"))
                    .unwrap_or_default()
            }
            _ => String::new(),
        };
        key_err(
            KEY,
            format!("{name}: {e}{at}; a profile is stations x (m, increasing) and heights z (m)"),
        )
    })?;
    Ok(RoadFile {
        name: name.to_string(),
        sha256: crate::io::digest::spec_sha256_bytes(&bytes),
        road: Arc::new(road),
    })
}

type Samples = (Vec<f64>, Vec<f64>, Box<dyn Fn(usize) -> Option<usize>>);

/// A CSV profile: a header naming columns x and z (others are ignored, each name once),
/// then one sample per line with as many fields as the header; blank lines are skipped, a
/// UTF-8 byte-order mark before the header is read as nothing (spreadsheets write one).
/// Rows count the samples from 1.
fn csv(bytes: &[u8]) -> Result<Samples> {
    let bytes = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
    let text = std::str::from_utf8(bytes).map_err(|e| {
        key_err(
            KEY,
            format!("is not UTF-8 text ({e}); a CSV profile is text"),
        )
    })?;
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty());
    let (_, header) = lines
        .next()
        .ok_or_else(|| key_err(KEY, "is empty; a CSV profile starts with the header x,z"))?;
    let names: Vec<&str> = header
        .split(',')
        .map(|c| c.trim().trim_matches('"'))
        .collect();
    let col = |want: &str| {
        names.iter().position(|n| *n == want).ok_or_else(|| {
            key_err(
                KEY,
                format!("its header {header:?} has no column {want}; a CSV profile's header names x and z (metres)"),
            )
        })
    };
    let (ix, iz) = (col("x")?, col("z")?);
    if let Some(dup) = names
        .iter()
        .enumerate()
        .find(|(i, n)| names[..*i].contains(n))
        .map(|(_, n)| n)
    {
        return Err(key_err(
            KEY,
            format!("its header {header:?} names column {dup} twice; name each column once"),
        ));
    }
    let (mut x, mut z, mut line) = (vec![], vec![], vec![]);
    for (k, l) in lines {
        let cells: Vec<&str> = l.split(',').map(str::trim).collect();
        let row = x.len() + 1;
        if cells.len() != names.len() {
            return Err(key_err(
                KEY,
                format!(
                    "row {row} (line {}) has {} fields under a header of {}; give every row the header's columns",
                    k + 1,
                    cells.len(),
                    names.len()
                ),
            ));
        }
        let read = |i: usize, what: &str| -> Result<f64> {
            let cell = cells.get(i).copied().unwrap_or("");
            cell.parse::<f64>().map_err(|_| {
                key_err(
                    KEY,
                    format!(
                        "row {row} (line {}): {what} = {cell:?} is not a number",
                        k + 1
                    ),
                )
            })
        };
        x.push(read(ix, "x")?);
        z.push(read(iz, "z")?);
        line.push(k + 1);
        if x.len() > MAX_PROFILE_ROWS {
            return Err(key_err(
                KEY,
                format!("has more than {MAX_PROFILE_ROWS} samples; resample it"),
            ));
        }
    }
    Ok((x, z, Box::new(move |row| line.get(row - 1).copied())))
}

/// A Parquet profile: double columns x and z without nulls.
fn parquet(path: &Path) -> Result<Samples> {
    use crate::io::parquet::ColData;
    let file = crate::io::parquet::read_parquet(path)
        .map_err(|e| key_err(KEY, format!("cannot be read as Parquet: {e}")))?;
    let col = |want: &str| -> Result<Vec<f64>> {
        let c = file
            .columns
            .iter()
            .find(|c| c.name == want)
            .ok_or_else(|| key_err(KEY, format!("has no column {want}; a Parquet profile has double columns x and z (metres)")))?;
        let ColData::F64(v) = &c.data else {
            return Err(key_err(
                KEY,
                format!("column {want} is not of doubles (float64)"),
            ));
        };
        v.iter()
            .enumerate()
            .map(|(i, v)| v.ok_or_else(|| key_err(KEY, format!("row {}: {want} is null", i + 1))))
            .collect()
    };
    let (x, z) = (col("x")?, col("z")?);
    if x.len() > MAX_PROFILE_ROWS {
        return Err(key_err(
            KEY,
            format!("has more than {MAX_PROFILE_ROWS} samples; resample it"),
        ));
    }
    Ok((x, z, Box::new(|_| None)))
}
