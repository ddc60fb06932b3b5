//! Runs a plan: grid points as jobs on the rayon pool, in chunks, gathered in plan order and
//! handed to the writer, so the bytes never depend on the thread count or scheduling.

use std::path::{Path, PathBuf};

use rayon::prelude::*;

use super::files::{base_meta, check_out, open_map, remove_dead_temporaries, CHUNK, ROW_GROUP};
pub use super::files::{
    group_rows, jobs, plan_sha256, rows_for, spec_sha256, spec_sha256_bytes, stems,
};
use super::point::{
    run_frequency, run_point, run_random, run_rms, FreqResult, PointResult, RandomResult, RmsResult,
};
use super::rows::{own_names, CurveRows, FreqRows, MapRows, RandomRows, RmsRows, StepRows};
use crate::comfort::Wk;
use crate::error::{Error, Result};
use crate::frequency::FreqScratch;
use crate::io::parquet::ParquetOut;
use crate::plan::{Plan, Point};
use crate::road::profile::ProfileRoad;
use std::sync::Arc;

/// What a run produced.
pub struct RunSummary {
    /// The files written, in the order time, frequency, curves.
    pub paths: Vec<PathBuf>,
    pub points: u64,
    /// The failed points, by job.
    pub failed: Failures,
}

/// How many points failed, in all and per job (a point counts once in `points` however many
/// of its jobs failed).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Failures {
    pub points: u64,
    /// The time job (`time.parquet`: the step road or the simulated random road).
    pub time: u64,
    pub frequency: u64,
    pub rms: u64,
}

impl Failures {
    pub fn add(&mut self, o: Failures) {
        self.points += o.points;
        self.time += o.time;
        self.frequency += o.frequency;
        self.rms += o.rms;
    }
}

/// "0 failed", or "3 failed (time 2, frequency 1)" naming the jobs that failed.
impl std::fmt::Display for Failures {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} failed", self.points)?;
        let jobs: Vec<String> = [
            ("time", self.time),
            ("frequency", self.frequency),
            ("rms", self.rms),
        ]
        .iter()
        .filter(|j| j.1 > 0)
        .map(|(j, n)| format!("{j} {n}"))
        .collect();
        if !jobs.is_empty() {
            write!(f, " ({})", jobs.join(", "))?;
        }
        Ok(())
    }
}

/// One grid point's results: the point and the outcome of each job the plan runs.
struct Outcome {
    point: Point,
    step: Option<PointResult>,
    frequency: Option<FreqResult>,
    rms: Option<RmsResult>,
    random: Option<RandomResult>,
}

impl Outcome {
    /// The point's failures by job.
    fn failures(&self) -> Failures {
        let time = self.step.as_ref().is_some_and(|r| r.is_err())
            || self.random.as_ref().is_some_and(|r| r.is_err());
        let frequency = self.frequency.as_ref().is_some_and(|r| r.is_err());
        let rms = self.rms.as_ref().is_some_and(|r| r.is_err());
        Failures {
            points: u64::from(time || frequency || rms),
            time: u64::from(time),
            frequency: u64::from(frequency),
            rms: u64::from(rms),
        }
    }
}

/// Row buffers and open writers of a run: takes computed chunks in plan order.
struct Sink<'a> {
    step: StepRows,
    freq: FreqRows,
    curves: CurveRows,
    rms: RmsRows,
    random: RandomRows,
    step_w: Option<&'a mut ParquetOut>,
    freq_w: Option<&'a mut ParquetOut>,
    curve_w: Option<&'a mut ParquetOut>,
    rms_w: Option<&'a mut ParquetOut>,
    failed: Failures,
}

impl Sink<'_> {
    /// Appends a chunk's rows and writes the row groups that are full (curves: every chunk).
    fn absorb(&mut self, plan: &Plan, results: Vec<Outcome>) -> Result<()> {
        for o in results {
            self.failed.add(o.failures());
            let Outcome {
                point: p,
                step: t,
                frequency: f,
                rms: q,
                random: x,
            } = o;
            if let Some(t) = &t {
                self.step.push(plan, &p, t);
            }
            if let Some(f) = f {
                if let (Ok((_, Some(c))), Some(g)) = (&f, &plan.frequency) {
                    self.curves.push(&g.hz, &p, c);
                }
                self.freq.push(plan, &p, f.map(|(m, _)| m));
            }
            if let Some(q) = q {
                self.rms.push(plan, &p, q);
            }
            if let Some(x) = x {
                self.random.push(plan, &p, x);
            }
        }
        if let Some(w) = self.step_w.as_deref_mut() {
            if self.step.len() as u64 >= ROW_GROUP {
                w.write_group(&self.step.take_columns())?;
            }
            if self.random.len() as u64 >= ROW_GROUP {
                w.write_group(&self.random.take_columns())?;
            }
        }
        if let Some(w) = self.freq_w.as_deref_mut() {
            if self.freq.len() as u64 >= ROW_GROUP {
                w.write_group(&self.freq.take_columns())?;
            }
        }
        if let Some(w) = self.rms_w.as_deref_mut() {
            if self.rms.len() as u64 >= ROW_GROUP {
                w.write_group(&self.rms.take_columns())?;
            }
        }
        if let Some(w) = self.curve_w.as_deref_mut() {
            if !self.curves.is_empty() {
                w.write_group(&self.curves.take_columns())?;
            }
        }
        Ok(())
    }
}

/// The time history of the plan's base point, sampled every `dt` seconds. On a random road
/// (`[road] kind = "iso8608"` with a `[time]` table) it is realisation `realisation` (the
/// map's r-th, 0 unless given) over its warm-up and record, as the time job drives it.
pub fn simulate(plan: &Plan, dt: f64, realisation: Option<u32>) -> Result<crate::engine::History> {
    let mut job = plan.job(&plan.base);
    match (&plan.random_time, realisation) {
        (Some(rt), r) => {
            let mut rt = rt.clone();
            rt.record = plan.duration;
            let road = Arc::new(rt.realisation(r.unwrap_or(0)));
            job.duration = rt.record + crate::road::random::WARM_UP;
            job.height = road.scale();
            job.road = crate::road::RoadShape::Profile(road);
        }
        (None, Some(_)) => {
            return Err(Error::input(
                "--realisation",
                "names a realisation of a random road; this spec's road is not one ([road] kind = \"iso8608\" with a [time] table)",
            ))
        }
        (None, None) => {}
    }
    crate::time::step_history(&job, dt)
        .map_err(|e| Error::input("simulate", format!("this point has no valid response: {e}")))
}

/// What every grid point's jobs share: the Wk filter and the road realisations, built once
/// per run (the road does not depend on the point).
pub struct Shared {
    pub(crate) wk: Wk,
    pub(crate) roads: Vec<Arc<ProfileRoad>>,
}

impl Shared {
    pub fn new(plan: &Plan) -> Shared {
        let roads = match &plan.random_time {
            Some(rt) => (0..rt.realisations)
                .into_par_iter()
                .map(|r| Arc::new(rt.realisation(r)))
                .collect(),
            None => vec![],
        };
        Shared {
            wk: Wk::new(),
            roads,
        }
    }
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

/// Runs the points `range` and writes them to `dests` (stem, file), each file with `meta`.
/// Returns the failed points. Every file is renamed into place only after all
/// of them are written.
pub fn run_range(
    plan: &Plan,
    shared: &Shared,
    range: std::ops::Range<u64>,
    dests: &[(&str, PathBuf)],
    meta: &[(&str, String)],
    progress: &(dyn Fn(u64) + Sync),
) -> Result<Failures> {
    let dest = |stem: &str| dests.iter().find(|(s, _)| *s == stem).map(|(_, p)| p);
    let open = |stem: &str| -> Result<Option<ParquetOut>> {
        dest(stem)
            .map(|d| open_map(plan, stem, d, meta))
            .transpose()
    };
    let mut step_w = open("time")?;
    let mut freq_w = open("frequency")?;
    let mut curve_w = open("frequency_curves")?;
    let mut rms_w = open("rms")?;
    let Shared { wk, roads } = shared;
    let mut sink = Sink {
        step: StepRows::new(&own_names(plan)),
        freq: FreqRows::new(&own_names(plan), plan.periodic()),
        curves: CurveRows::new(plan.periodic()),
        rms: RmsRows::new(&own_names(plan)),
        random: RandomRows::new(&own_names(plan)),
        step_w: step_w.as_mut(),
        freq_w: freq_w.as_mut(),
        curve_w: curve_w.as_mut(),
        rms_w: rms_w.as_mut(),
        failed: Failures::default(),
    };
    // The first row group's buffers at their full size at once.
    let first_group = (range.end - range.start).min(ROW_GROUP) as usize;
    if sink.step_w.is_some() && plan.random_time.is_none() {
        sink.step.reserve(first_group);
    }
    if sink.freq_w.is_some() {
        sink.freq.reserve(first_group);
    }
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
                    if super::host::stopping() {
                        // Stopped: the rows are never written, so none is computed.
                        return Outcome {
                            point: p,
                            step: None,
                            frequency: None,
                            rms: None,
                            random: None,
                        };
                    }
                    let t = plan.time.then(|| run_point(plan, &p));
                    let f = run_frequency(plan, &p, scratch);
                    let q = run_rms(plan, &p, wk);
                    let x = run_random(plan, &p, roads);
                    Outcome {
                        point: p,
                        step: t,
                        frequency: f,
                        rms: q,
                        random: x,
                    }
                })
                .collect()
        };
        let previous = pending.take();
        let (results, absorbed) = rayon::join(compute, || match previous {
            Some(prev) => sink.absorb(plan, prev),
            None => Ok(()),
        });
        absorbed?;
        super::host::check()?;
        pending = Some(results);
        progress(end - first);
        super::host::advance(end - first);
        start = end;
    }
    if let Some(prev) = pending.take() {
        sink.absorb(plan, prev)?;
    }
    let Sink {
        mut step,
        mut freq,
        mut rms,
        mut random,
        failed,
        ..
    } = sink;
    let mut finished = vec![];
    if let Some(mut w) = step_w {
        if plan.random_time.is_some() {
            if random.len() > 0 || total == 0 {
                w.write_group(&random.take_columns())?;
            }
        } else if step.len() > 0 || total == 0 {
            w.write_group(&step.take_columns())?;
        }
        finished.push(w);
    }
    if let Some(mut w) = freq_w {
        if freq.len() > 0 || total == 0 {
            w.write_group(&freq.take_columns())?;
        }
        finished.push(w);
    }
    if let Some(w) = curve_w {
        finished.push(w);
    }
    if let Some(mut w) = rms_w {
        if rms.len() > 0 || total == 0 {
            w.write_group(&rms.take_columns())?;
        }
        finished.push(w);
    }
    // Close and flush every file first, then rename them all ([`crate::io::staged::commit_all`]): a crash
    // leaves whole files only (a resumed chunk with some of its files in place is
    // recomputed).
    let closed = finished
        .into_iter()
        .map(ParquetOut::close)
        .collect::<Result<Vec<_>>>()?;
    crate::io::staged::commit_all(closed)?;
    Ok(failed)
}
