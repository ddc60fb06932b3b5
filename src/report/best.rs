//! Design selection on a map: the grid point that minimises (or maximises) a metric subject to
//! bounds on others, and the Pareto set of several metrics to minimise. Works on the rows of
//! a map file; rows whose status is not `ok` never qualify.

use std::path::Path;

use crate::error::{Error, Result};
use crate::io::parquet::{ColData, Column, ParquetOut};
use crate::report::chart::num;
use crate::report::map_file::MapFile;

/// `metric < value` and the like (`--subject-to`).
#[derive(Clone, Debug, PartialEq)]
pub struct Bound {
    pub metric: String,
    pub op: &'static str,
    pub value: f64,
}

impl Bound {
    pub fn parse(s: &str) -> Result<Bound> {
        for op in ["<=", ">=", "<", ">"] {
            if let Some((m, v)) = s.split_once(op) {
                let value: f64 = v.trim().parse().map_err(|_| {
                    Error::input(
                        "--subject-to",
                        format!("{s:?}: {:?} is not a number", v.trim()),
                    )
                })?;
                return Ok(Bound {
                    metric: m.trim().to_string(),
                    op,
                    value,
                });
            }
        }
        Err(Error::input(
            "--subject-to",
            format!("{s:?} is not METRIC<VALUE (or <=, >, >=), e.g. travel_peak<0.08"),
        ))
    }

    pub fn holds(&self, x: f64) -> bool {
        match self.op {
            "<" => x < self.value,
            "<=" => x <= self.value,
            ">" => x > self.value,
            _ => x >= self.value,
        }
    }
}

impl std::fmt::Display for Bound {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}{}{}", self.metric, self.op, self.value)
    }
}

/// A metric column as numbers per row (None where null).
pub fn metric(map: &MapFile, key: &str, name: &str) -> Result<Vec<Option<f64>>> {
    let c = map.column(key, name)?;
    match &c.data {
        ColData::F64(v) => Ok(v.clone()),
        ColData::I64(v) => Ok(v.iter().map(|x| x.map(|x| x as f64)).collect()),
        ColData::U64(v) => Ok(v.iter().map(|x| Some(*x as f64)).collect()),
        _ => Err(Error::input(key, format!("{name} is not a numeric column"))),
    }
}

/// The rows with status `ok` that satisfy every bound.
pub fn feasible(map: &MapFile, bounds: &[Bound]) -> Result<Vec<usize>> {
    let rows = map.data.columns.first().map_or(0, |c| c.data.len());
    let ok: Vec<bool> = match map.data.columns.iter().find(|c| c.name == "status") {
        Some(Column {
            data: ColData::Str(s),
            ..
        }) => s.iter().map(|v| v.as_deref() == Some("ok")).collect(),
        _ => vec![true; rows],
    };
    let mut keep: Vec<usize> = (0..rows).filter(|&r| ok[r]).collect();
    for b in bounds {
        let v = metric(map, "--subject-to", &b.metric)?;
        let before = keep.clone();
        keep.retain(|&r| v[r].is_some_and(|x| b.holds(x)));
        if keep.is_empty() {
            let (lo, hi) = before
                .iter()
                .filter_map(|&r| v[r])
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, c), x| {
                    (a.min(x), c.max(x))
                });
            return Err(Error::input(
                "--subject-to",
                format!(
                    "no grid point satisfies {}{}{} (with the bounds before it, {} ranges over {} … {})",
                    b.metric,
                    b.op,
                    num(b.value),
                    b.metric,
                    num(lo),
                    num(hi)
                ),
            ));
        }
    }
    Ok(keep)
}

/// The row of `rows` with the smallest (or, `max`, largest) `objective`.
pub fn optimum(map: &MapFile, rows: &[usize], objective: &str, max: bool) -> Result<usize> {
    let key = if max { "--maximize" } else { "--minimize" };
    let v = metric(map, key, objective)?;
    rows.iter()
        .copied()
        .filter(|&r| v[r].is_some())
        .min_by(|&a, &b| {
            let (x, y) = (v[a].unwrap_or(f64::NAN), v[b].unwrap_or(f64::NAN));
            let o = x.total_cmp(&y);
            // Ties go to the lower plan index, so the answer never depends on the order seen.
            (if max { o.reverse() } else { o }).then(a.cmp(&b))
        })
        .ok_or_else(|| Error::input(key, format!("{objective} is null in every feasible row")))
}

/// On a random-road map (`{objective}_spread` beside the objective: the sample standard
/// deviation over the realisations), the feasible rows other than `best` whose objective lies
/// within the best row's spread of it: designs the realisations do not tell apart. A sentence
/// naming the closest few, or None where there are none or the map has no spread.
pub fn within_spread(
    map: &MapFile,
    rows: &[usize],
    objective: &str,
    best: usize,
) -> Result<Option<String>> {
    let spread_name = format!("{objective}_spread");
    if map.column("", &spread_name).is_err() {
        return Ok(None);
    }
    let v = metric(map, "--minimize", objective)?;
    let s = metric(map, "--minimize", &spread_name)?;
    let (Some(vb), Some(sb)) = (v[best], s[best]) else {
        return Ok(None);
    };
    let mut close: Vec<(f64, usize)> = rows
        .iter()
        .filter(|&&r| r != best)
        .filter_map(|&r| v[r].map(|x| ((x - vb).abs(), r)))
        .filter(|(d, _)| *d <= sb)
        .collect();
    if close.is_empty() {
        return Ok(None);
    }
    close.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    let shown: Vec<String> = close
        .iter()
        .take(SPREAD_SHOWN)
        .map(|&(_, r)| format!("point {r} ({})", num(v[r].unwrap_or(f64::NAN))))
        .collect();
    let realisations = match map
        .column("", "realisations")
        .map(|c| crate::report::map_file::cell(c, best))
    {
        Ok(crate::report::map_file::Cell::Num(n)) => format!("{n}"),
        _ => "the".into(),
    };
    Ok(Some(format!(
        "note: {} other feasible design(s) lie within the best's realisation spread ({objective} {} ± {}): {}{}; {realisations} realisations do not rank them — add [road] realisations or a longer [time] duration to tell them apart\n",
        close.len(),
        num(vb),
        num(sb),
        shown.join(", "),
        if close.len() > SPREAD_SHOWN { ", …" } else { "" }
    )))
}

/// How many of the designs within the spread `best` names.
const SPREAD_SHOWN: usize = 3;

/// The rows of `rows` that no other row beats in every objective (all minimised): a row is
/// dominated when another is no worse in each and better in one. Sorted by the first objective.
pub fn pareto(map: &MapFile, rows: &[usize], objectives: &[String]) -> Result<Vec<usize>> {
    if objectives.len() < 2 {
        return Err(Error::input(
            "--pareto",
            "name at least two metrics, e.g. --pareto acc_rms,travel_peak",
        ));
    }
    let cols = objectives
        .iter()
        .map(|o| metric(map, "--pareto", o))
        .collect::<Result<Vec<_>>>()?;
    let pts: Vec<(usize, Vec<f64>)> = rows
        .iter()
        .filter_map(|&r| {
            cols.iter()
                .map(|c| c[r])
                .collect::<Option<Vec<f64>>>()
                .map(|v| (r, v))
        })
        .collect();
    let dominates = |a: &[f64], b: &[f64]| {
        a.iter().zip(b).all(|(x, y)| x <= y) && a.iter().zip(b).any(|(x, y)| x < y)
    };
    let mut front: Vec<(usize, Vec<f64>)> = pts
        .iter()
        .filter(|(_, v)| !pts.iter().any(|(_, w)| dominates(w, v)))
        .cloned()
        .collect();
    front.sort_by(|a, b| a.1[0].total_cmp(&b.1[0]).then(a.0.cmp(&b.0)));
    Ok(front.into_iter().map(|(r, _)| r).collect())
}

fn show(map: &MapFile, c: &Column, r: usize) -> Option<String> {
    let v = match &c.data {
        ColData::U64(v) => v[r].to_string(),
        ColData::I64(v) => v[r]?.to_string(),
        ColData::F64(v) => map.units.with_unit(&c.name, v[r]?),
        ColData::Str(v) => v[r].clone()?,
        ColData::Bool(v) => v[r]?.to_string(),
        ColData::ListF64(v) => {
            let parts: Vec<String> = v[r].iter().map(|x| num(*x)).collect();
            format!("[{}]", parts.join(", "))
        }
    };
    Some(v)
}

/// Every non-null column of row `r`, one `name = value unit` line each.
pub fn describe_row(map: &MapFile, r: usize) -> String {
    map.data
        .columns
        .iter()
        .filter_map(|c| show(map, c, r).map(|v| format!("  {:<16} {v}\n", c.name)))
        .collect()
}

/// Writes the rows `rows` of the map, all columns, to `dest` (Parquet), with the map's
/// metadata and what selected them.
pub fn write_rows(map: &MapFile, rows: &[usize], dest: &Path, selection: &str) -> Result<()> {
    let cols: Vec<Column> = map
        .data
        .columns
        .iter()
        .map(|c| Column {
            name: c.name.clone(),
            nullable: c.nullable,
            data: c.data.take(rows),
        })
        .collect();
    let mut meta: Vec<(&str, String)> = ["respmap.spec", "respmap.version", "respmap.spec_sha256"]
        .iter()
        .filter_map(|k| map.data.meta.get(*k).map(|v| (*k, v.clone())))
        .collect();
    meta.push(("respmap.selection", selection.to_string()));
    let mut w = ParquetOut::create(dest, &cols, &meta)?;
    w.write_group(&cols)?;
    w.finish()
}
