//! What a plan writes: its files by job kind, their schemas, row-group sizes and metadata,
//! and the output folder's checks. Single-file runs ([`super::run`]) and chunked runs
//! ([`super::chunks`]) both lay out their files from here.

use std::path::Path;

use super::rows::{own_names, CurveRows, FreqRows, MapRows, RandomRows, RmsRows, StepRows};
use super::JobKind;
use crate::error::{Error, Result};
use crate::io::parquet::{Column, ParquetOut};
use crate::plan::Plan;

/// Points computed between progress updates and gathered before writing.
pub const CHUNK: u64 = 1024;
/// Rows per Parquet row group.
pub const ROW_GROUP: u64 = 65_536;

pub use crate::io::digest::{spec_sha256, spec_sha256_bytes};

/// The plan's identity: the SHA-256 of its spec text, and of a profile road's file with it
/// (so a changed road file is another spec to `nightly`, `best` and the chunk checks).
pub fn plan_sha256(plan: &Plan) -> String {
    match &plan.road_file {
        None => spec_sha256(&plan.spec_text),
        Some(f) => spec_sha256(&format!(
            "{}\n# road.file {} sha256 {}\n",
            plan.spec_text, f.name, f.sha256
        )),
    }
}

/// The files a plan writes, by stem: `time`, `frequency`, `frequency_curves`, `rms`.
pub fn stems(plan: &Plan) -> Vec<&'static str> {
    jobs(plan).into_iter().map(JobKind::stem).collect()
}

/// The jobs a plan runs, in the order of their files.
pub fn jobs(plan: &Plan) -> Vec<JobKind> {
    plan.job_kinds()
}

/// Rows a file of `stem` holds for `points` grid points.
pub fn rows_for(plan: &Plan, stem: &str, points: u64) -> u64 {
    match (stem, &plan.frequency) {
        ("frequency_curves", Some(g)) => points * g.hz.len() as u64,
        _ => points,
    }
}

/// The empty columns (the schema) of the file `stem`.
pub fn schema_of(plan: &Plan, stem: &str) -> Vec<Column> {
    let own = own_names(plan);
    match JobKind::from_stem(stem).expect("stems come from JobKind") {
        JobKind::Time if plan.random_time.is_some() => RandomRows::new(&own).take_columns(),
        JobKind::Time => StepRows::new(&own).take_columns(),
        JobKind::Frequency => FreqRows::new(&own, plan.periodic()).take_columns(),
        JobKind::FrequencyCurves => CurveRows::new(plan.periodic()).take_columns(),
        JobKind::Rms => RmsRows::new(&own).take_columns(),
    }
}

/// Rows per row group of the file `stem` (curves: one group per computed chunk).
pub fn group_rows(plan: &Plan, stem: &str) -> u64 {
    match stem {
        "frequency_curves" => rows_for(plan, stem, CHUNK),
        _ => ROW_GROUP,
    }
}

/// The key-value metadata every file of the plan carries.
pub fn base_meta(plan: &Plan) -> Vec<(&'static str, String)> {
    vec![
        ("respmap.spec", plan.spec_text.clone()),
        ("respmap.version", env!("CARGO_PKG_VERSION").to_string()),
        ("respmap.spec_sha256", plan_sha256(plan)),
    ]
}

/// Checks that `out` can be the output folder.
pub fn check_out(out: &Path) -> Result<()> {
    if out.exists() && !out.is_dir() {
        return Err(Error::input(
            "--out",
            format!("{} is not a folder", out.display()),
        ));
    }
    Ok(())
}

/// `name=unit;…` for the columns of the file `stem` that have a unit: the quantity of a model
/// or own parameter, else the job's own ([`crate::columns::unit_of`]). Written to every map
/// as `respmap.units`, so that readers and charts label gains as gains.
pub fn units_text(plan: &Plan, stem: &str) -> String {
    schema_of(plan, stem)
        .iter()
        .filter_map(|c| {
            let name = c.name.as_str();
            let u = match crate::model::Param::from_name(name) {
                Some(p) => Some(p.quantity().unit()),
                None => match plan.own.iter().find(|o| o.name == name) {
                    Some(o) => Some(o.quantity.unit()),
                    None => crate::columns::unit_of(stem, name),
                },
            };
            u.map(|u| format!("{name}={u}"))
        })
        .collect::<Vec<_>>()
        .join(";")
}

/// Opens the writer of the file `stem` at `dest` with `meta` and the file's units.
pub fn open_map(
    plan: &Plan,
    stem: &str,
    dest: &Path,
    meta: &[(&str, String)],
) -> Result<ParquetOut> {
    let mut meta = meta.to_vec();
    meta.push(("respmap.units", units_text(plan, stem)));
    let w = open_out(dest, &schema_of(plan, stem), &meta)?;
    // A chunk carries the digest of its rows, so that a damaged one is found, not merged.
    let chunk = meta.iter().any(|(k, _)| *k == "respmap.chunk");
    Ok(if chunk { w.with_digest() } else { w })
}

/// Opens a writer at `dest`; a folder that cannot be written is the `--out` flag's fault.
pub fn open_out(dest: &Path, schema: &[Column], meta: &[(&str, String)]) -> Result<ParquetOut> {
    ParquetOut::create(dest, schema, meta).map_err(|e| e.blame("--out"))
}

/// Removes the temporary files of `dest` that a killed run left behind: those whose
/// process no longer exists (where /proc tells; elsewhere nothing is removed).
pub fn remove_dead_temporaries(dest: &Path) {
    let Some(dir) = dest.parent() else {
        return;
    };
    if !Path::new("/proc/self").exists() {
        return;
    }
    let prefix = crate::io::staged::temporary_prefix(dest);
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let n = e.file_name().to_string_lossy().into_owned();
        let pid = n.strip_prefix(&prefix).and_then(|p| p.parse::<u32>().ok());
        if pid.is_some_and(|p| !Path::new(&format!("/proc/{p}")).exists()) {
            let _ = std::fs::remove_file(e.path());
        }
    }
}
