//! Runs a plan: grid points as jobs on the rayon pool, in chunks, gathered in plan order and
//! handed to the writer, so the bytes never depend on the thread count or scheduling.

use std::path::{Path, PathBuf};

use rayon::prelude::*;
use sha2::{Digest, Sha256};

use super::point::{
    run_frequency, run_point, run_random, run_rms, FreqResult, PointResult, RandomResult, RmsResult,
};
use super::rows::{own_names, CurveRows, FreqRows, MapRows, RandomRows, RmsRows, Rows};
use super::JobKind;
use crate::error::{Error, Result};
use crate::frequency::FreqScratch;
use crate::plan::{Plan, Point};
use crate::report::parquet::{Column, ParquetOut};
use crate::road::simulated::{cosines, step_for, Profile, WARM_UP};
use crate::road::Wk;
use crate::step::step_response;

/// Points computed between progress updates and gathered before writing.
const CHUNK: u64 = 1024;
/// Rows per Parquet row group.
const ROW_GROUP: u64 = 65_536;

pub use crate::columns::STEP_METRICS as METRICS;

pub fn spec_sha256(text: &str) -> String {
    let d = Sha256::digest(text.as_bytes());
    d.iter().map(|b| format!("{b:02x}")).collect()
}

/// What a run produced.
pub struct RunSummary {
    /// The files written, in the order time, frequency, curves.
    pub paths: Vec<PathBuf>,
    pub points: u64,
    /// Points whose time job, or frequency job, failed.
    pub failed: u64,
}

pub use crate::columns::RMS_METRICS;

/// One grid point's results: the point, its time, frequency and random-road jobs.
type Outcome = (
    Point,
    Option<PointResult>,
    Option<FreqResult>,
    Option<RmsResult>,
    Option<RandomResult>,
);

/// Row buffers and open writers of a run: takes computed chunks in plan order.
struct Sink<'a> {
    rows: Rows,
    frows: FreqRows,
    crows: CurveRows,
    rrows: RmsRows,
    xrows: RandomRows,
    time_w: Option<&'a mut ParquetOut>,
    freq_w: Option<&'a mut ParquetOut>,
    curve_w: Option<&'a mut ParquetOut>,
    rms_w: Option<&'a mut ParquetOut>,
    failed: u64,
}

impl Sink<'_> {
    /// Appends a chunk's rows and writes the row groups that are full (curves: every chunk).
    fn absorb(&mut self, plan: &Plan, results: Vec<Outcome>) -> Result<()> {
        for (p, t, f, q, x) in results {
            let bad = t.as_ref().is_some_and(|r| r.is_err())
                || f.as_ref().is_some_and(|r| r.is_err())
                || q.as_ref().is_some_and(|r| r.is_err())
                || x.as_ref().is_some_and(|r| r.is_err());
            self.failed += u64::from(bad);
            if let Some(t) = &t {
                self.rows.push(plan, &p, t);
            }
            if let Some(f) = f {
                if let (Ok((_, Some(c))), Some(g)) = (&f, &plan.frequency) {
                    self.crows.push(&g.hz, &p, c);
                }
                self.frows.push(plan, &p, f.map(|(m, _)| m));
            }
            if let Some(q) = q {
                self.rrows.push(plan, &p, q);
            }
            if let Some(x) = x {
                self.xrows.push(plan, &p, x);
            }
        }
        if let Some(w) = self.time_w.as_deref_mut() {
            if self.rows.len() as u64 >= ROW_GROUP {
                w.write_group(&self.rows.take_columns())?;
            }
            if self.xrows.len() as u64 >= ROW_GROUP {
                w.write_group(&self.xrows.take_columns())?;
            }
        }
        if let Some(w) = self.freq_w.as_deref_mut() {
            if self.frows.len() as u64 >= ROW_GROUP {
                w.write_group(&self.frows.take_columns())?;
            }
        }
        if let Some(w) = self.rms_w.as_deref_mut() {
            if self.rrows.len() as u64 >= ROW_GROUP {
                w.write_group(&self.rrows.take_columns())?;
            }
        }
        if let Some(w) = self.curve_w.as_deref_mut() {
            if !self.crows.is_empty() {
                w.write_group(&self.crows.take_columns())?;
            }
        }
        Ok(())
    }
}

/// The time history of the plan's base point, sampled every `dt` seconds.
pub fn simulate(plan: &Plan, dt: f64) -> Result<crate::step::History> {
    let job = plan.job(&plan.base);
    let bad = |e: crate::step::SimError| {
        Error::input("simulate", format!("this point has no valid response: {e}"))
    };
    // The continuous laws' histories are their RK4 samples, every dt (rounded to the step).
    if job.law.continuous() {
        let tr = crate::step::rk4::integrate(&job, job.dt).map_err(bad)?;
        return Ok(tr.history(dt));
    }
    Ok(step_response(&job).map_err(bad)?.history(dt))
}

/// What every grid point's jobs share: the Wk filter and the road realisations, built once
/// per run (the road does not depend on the point).
pub struct Shared {
    wk: Wk,
    profiles: Vec<Profile>,
}

impl Shared {
    pub fn new(plan: &Plan) -> Shared {
        let profiles = match &plan.random_time {
            Some(rt) => {
                let dt = step_for(&rt.road, 0.0);
                (0..rt.realisations)
                    .into_par_iter()
                    .map(|r| Profile::new(&cosines(&rt.road, rt.seed, r), rt.record + WARM_UP, dt))
                    .collect()
            }
            None => vec![],
        };
        Shared {
            wk: Wk::new(),
            profiles,
        }
    }
}

/// The files a plan writes, by stem: `time`, `frequency`, `frequency_curves`, `rms`.
pub fn stems(plan: &Plan) -> Vec<&'static str> {
    jobs(plan).into_iter().map(JobKind::stem).collect()
}

/// The jobs a plan runs, in the order of their files.
pub fn jobs(plan: &Plan) -> Vec<JobKind> {
    let curves = plan.frequency.as_ref().is_some_and(|g| g.curves);
    JobKind::ALL
        .into_iter()
        .filter(|k| match k {
            JobKind::Time => plan.time || plan.random_time.is_some(),
            JobKind::Frequency => plan.frequency.is_some(),
            JobKind::FrequencyCurves => curves,
            JobKind::Rms => plan.rms.is_some(),
        })
        .collect()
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
        JobKind::Time => Rows::new(&own).take_columns(),
        JobKind::Frequency => FreqRows::new(&own).take_columns(),
        JobKind::FrequencyCurves => CurveRows::default().take_columns(),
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
        ("respmap.spec_sha256", spec_sha256(&plan.spec_text)),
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

/// Opens a writer at `dest`; a folder that cannot be written is the `--out` flag's fault.
pub fn open_out(dest: &Path, schema: &[Column], meta: &[(&str, String)]) -> Result<ParquetOut> {
    ParquetOut::create(dest, schema, meta).map_err(|e| e.blame("--out"))
}

/// Runs the whole plan on the current rayon pool and writes, as the spec asks,
/// `<out>/<name>/time.parquet`, `frequency.parquet`, `frequency_curves.parquet` and
/// `rms.parquet`.
/// `progress` is called with the number of points finished so far.
pub fn run_plan(plan: &Plan, out: &Path, progress: &(dyn Fn(u64) + Sync)) -> Result<RunSummary> {
    check_out(out)?;
    let dir = out.join(&plan.name);
    let dests: Vec<(&str, PathBuf)> = stems(plan)
        .into_iter()
        .map(|s| (s, dir.join(format!("{s}.parquet"))))
        .collect();
    for (_, d) in &dests {
        remove_dead_temporaries(d);
    }
    let shared = Shared::new(plan);
    let failed = run_range(
        plan,
        &shared,
        0..plan.total,
        &dests,
        &base_meta(plan),
        progress,
    )?;
    Ok(RunSummary {
        paths: dests.into_iter().map(|(_, p)| p).collect(),
        points: plan.total,
        failed,
    })
}

/// Removes the temporary files of `dest` that a killed run left behind: those whose
/// process no longer exists (where /proc tells; elsewhere nothing is removed).
fn remove_dead_temporaries(dest: &Path) {
    let (Some(dir), Some(name)) = (dest.parent(), dest.file_name()) else {
        return;
    };
    if !Path::new("/proc/self").exists() {
        return;
    }
    let prefix = format!(".{}.tmp-", name.to_string_lossy());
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

/// Runs the points `range` and writes them to `dests` (stem, file), each file with `meta`.
/// Returns the number of failed points. Every file is renamed into place only after all
/// of them are written.
pub fn run_range(
    plan: &Plan,
    shared: &Shared,
    range: std::ops::Range<u64>,
    dests: &[(&str, PathBuf)],
    meta: &[(&str, String)],
    progress: &(dyn Fn(u64) + Sync),
) -> Result<u64> {
    let dest = |stem: &str| dests.iter().find(|(s, _)| *s == stem).map(|(_, p)| p);
    let open = |stem: &str| -> Result<Option<ParquetOut>> {
        dest(stem)
            .map(|d| open_out(d, &schema_of(plan, stem), meta))
            .transpose()
    };
    let mut time_w = open("time")?;
    let mut freq_w = open("frequency")?;
    let mut curve_w = open("frequency_curves")?;
    let mut rms_w = open("rms")?;
    let Shared { wk, profiles } = shared;
    let mut sink = Sink {
        rows: Rows::new(&own_names(plan)),
        frows: FreqRows::new(&own_names(plan)),
        crows: CurveRows::default(),
        rrows: RmsRows::new(&own_names(plan)),
        xrows: RandomRows::new(&own_names(plan)),
        time_w: time_w.as_mut(),
        freq_w: freq_w.as_mut(),
        curve_w: curve_w.as_mut(),
        rms_w: rms_w.as_mut(),
        failed: 0,
    };
    // Chunk k + 1 is computed on the pool while chunk k's rows are gathered and written,
    // so only the last chunk's gathering is serial.
    let mut pending: Option<Vec<Outcome>> = None;
    let (first, total) = (range.start, range.end - range.start);
    let mut start = range.start;
    while start < range.end {
        let end = (start + CHUNK).min(range.end);
        let compute = || -> Vec<Outcome> {
            (start..end)
                .into_par_iter()
                .map_init(FreqScratch::default, |scratch, i| {
                    let p = plan.point(i);
                    let t = plan.time.then(|| run_point(plan, &p));
                    let f = run_frequency(plan, &p, scratch);
                    let q = run_rms(plan, &p, wk);
                    let x = run_random(plan, &p, profiles, wk);
                    (p, t, f, q, x)
                })
                .collect()
        };
        let previous = pending.take();
        let (results, absorbed) = rayon::join(compute, || match previous {
            Some(prev) => sink.absorb(plan, prev),
            None => Ok(()),
        });
        absorbed?;
        pending = Some(results);
        progress(end - first);
        start = end;
    }
    if let Some(prev) = pending.take() {
        sink.absorb(plan, prev)?;
    }
    let Sink {
        mut rows,
        mut frows,
        mut rrows,
        mut xrows,
        failed,
        ..
    } = sink;
    let mut finished = vec![];
    if let Some(mut w) = time_w {
        if plan.random_time.is_some() {
            if xrows.len() > 0 || total == 0 {
                w.write_group(&xrows.take_columns())?;
            }
        } else if rows.len() > 0 || total == 0 {
            w.write_group(&rows.take_columns())?;
        }
        finished.push(w);
    }
    if let Some(mut w) = freq_w {
        if frows.len() > 0 || total == 0 {
            w.write_group(&frows.take_columns())?;
        }
        finished.push(w);
    }
    if let Some(w) = curve_w {
        finished.push(w);
    }
    if let Some(mut w) = rms_w {
        if rrows.len() > 0 || total == 0 {
            w.write_group(&rrows.take_columns())?;
        }
        finished.push(w);
    }
    // Close every file first, then rename them all: a crash in between leaves whole files
    // only (a resumed chunk with some of its files in place is recomputed).
    let closed = finished
        .into_iter()
        .map(ParquetOut::close)
        .collect::<Result<Vec<_>>>()?;
    for staged in closed {
        staged.commit()?;
    }
    Ok(failed)
}
