//! Runs a plan: grid points as jobs on the rayon pool, in chunks, gathered in plan order and
//! handed to the writer, so the bytes never depend on the thread count or scheduling.

use std::path::{Path, PathBuf};

use rayon::prelude::*;
use sha2::{Digest, Sha256};

use crate::error::{Error, Result};
use crate::frequency::{frequency_response, Curves, FreqMetrics, FreqScratch, OUTPUTS};
use crate::model::Param;
use crate::plan::{Plan, Point};
use crate::report::parquet::{ColData, Column, ParquetOut};
use crate::road::rms::{rms_response, RmsMetrics};
use crate::road::simulated::{cosines, random_response, step_for, Profile, RandomMetrics, WARM_UP};
use crate::road::Wk;
use crate::step::{step_response, StepMetrics};

/// Points computed between progress updates and gathered before writing.
const CHUNK: u64 = 1024;
/// Rows per Parquet row group.
const ROW_GROUP: u64 = 65_536;

pub use crate::columns::STEP_METRICS as METRICS;

fn metric_values(m: &StepMetrics) -> [f64; 9] {
    [
        m.zs_peak,
        m.zs_peak_time,
        m.zs_overshoot,
        m.settling_time,
        m.acc_peak,
        m.acc_rms,
        m.travel_peak,
        m.tyre_force_peak,
        m.tyre_force_rms,
    ]
}

/// The outcome of one grid point: metrics, or the reason its physics failed.
pub type PointResult = std::result::Result<StepMetrics, String>;

/// Runs one grid point. A non-finite metric is a failed point, not a number.
pub fn run_point(plan: &Plan, p: &Point) -> PointResult {
    let job = plan.job(p);
    let m = crate::step::rk4::step_metrics(&job).map_err(|e| e.to_string())?;
    if metric_values(&m).iter().all(|v| v.is_finite()) {
        Ok(m)
    } else {
        Err("non-finite metric".into())
    }
}

/// The columns that say which grid point a row is: shared by both maps.
struct PointCols {
    point: Vec<u64>,
    layout: Vec<Option<String>>,
    law: Vec<Option<String>>,
    sensor: Vec<Option<String>>,
    params: Vec<Vec<Option<f64>>>,
    /// A custom network's own parameters, by name (after the model parameters).
    own: Vec<(String, Vec<Option<f64>>)>,
}

/// The names of the plan's own parameters (their columns follow the model parameters).
fn own_names(plan: &Plan) -> Vec<String> {
    plan.own.iter().map(|o| o.name.clone()).collect()
}

impl PointCols {
    fn new(own: &[String]) -> PointCols {
        PointCols {
            point: vec![],
            layout: vec![],
            law: vec![],
            sensor: vec![],
            params: vec![vec![]; Param::ALL.len()],
            own: own.iter().map(|n| (n.clone(), vec![])).collect(),
        }
    }

    fn own_names(&self) -> Vec<String> {
        self.own.iter().map(|(n, _)| n.clone()).collect()
    }

    /// `uses` says which parameters the job reads (the others are written as null).
    fn push(&mut self, plan: &Plan, p: &Point, uses: impl Fn(Param) -> bool) {
        for (k, (_, col)) in self.own.iter_mut().enumerate() {
            col.push(
                plan.uses_own(p, k)
                    .then_some(p.values[crate::model::OWN_BASE + k]),
            );
        }
        self.point.push(p.index);
        self.layout.push(Some(p.layout.clone()));
        self.law.push(Some(p.law.name().to_string()));
        // Only the on-off law reads the sensor; the continuous laws use the damper's own velocity.
        let sensed = p.law == crate::control::Law::OnOff;
        self.sensor
            .push(sensed.then(|| p.sensor.name().to_string()));
        for (k, param) in Param::ALL.iter().enumerate() {
            self.params[k].push(uses(*param).then_some(p.values[param.index()]));
        }
    }

    fn into_columns(self) -> Vec<Column> {
        let mut cols = vec![
            Column::new("point", false, ColData::U64(self.point)),
            Column::new("layout", false, ColData::Str(self.layout)),
            Column::new("law", false, ColData::Str(self.law)),
            Column::new("sensor", true, ColData::Str(self.sensor)),
        ];
        for (p, v) in Param::ALL.iter().zip(self.params) {
            cols.push(Column::new(p.name(), true, ColData::F64(v)));
        }
        for (name, v) in self.own {
            cols.push(Column::new(&name, true, ColData::F64(v)));
        }
        cols
    }
}

/// Column buffers of the time-domain map.
struct Rows {
    pts: PointCols,
    height: Vec<Option<f64>>,
    duration: Vec<Option<f64>>,
    metrics: Vec<Vec<Option<f64>>>,
    switches: Vec<Option<i64>>,
    sliding: Vec<Option<i64>>,
    status: Vec<Option<String>>,
}

impl Rows {
    fn new(own: &[String]) -> Rows {
        Rows {
            pts: PointCols::new(own),
            height: vec![],
            duration: vec![],
            metrics: vec![vec![]; METRICS.len()],
            switches: vec![],
            sliding: vec![],
            status: vec![],
        }
    }

    fn push(&mut self, plan: &Plan, p: &Point, r: &PointResult) {
        self.pts.push(plan, p, |q| plan.uses(p, q));
        self.height.push(Some(plan.height));
        self.duration.push(Some(plan.duration));
        match r {
            Ok(m) => {
                for (k, v) in metric_values(m).iter().enumerate() {
                    self.metrics[k].push(Some(*v));
                }
                self.switches.push(Some(m.switches as i64));
                self.sliding.push(Some(m.sliding as i64));
                self.status.push(Some("ok".into()));
            }
            Err(why) => {
                for col in &mut self.metrics {
                    col.push(None);
                }
                self.switches.push(None);
                self.sliding.push(None);
                self.status.push(Some(why.clone()));
            }
        }
    }

    fn len(&self) -> usize {
        self.pts.point.len()
    }

    fn take_columns(&mut self) -> Vec<Column> {
        let own = self.pts.own_names();
        let r = std::mem::replace(self, Rows::new(&own));
        let mut cols = r.pts.into_columns();
        cols.push(Column::new("height", false, ColData::F64(r.height)));
        cols.push(Column::new("duration", false, ColData::F64(r.duration)));
        for (name, v) in METRICS.iter().zip(r.metrics) {
            cols.push(Column::new(name, true, ColData::F64(v)));
        }
        cols.push(Column::new("switches", true, ColData::I64(r.switches)));
        cols.push(Column::new("sliding", true, ColData::I64(r.sliding)));
        cols.push(Column::new("status", false, ColData::Str(r.status)));
        cols
    }
}

/// The frequency job's outcome at one point.
pub type FreqResult = std::result::Result<(FreqMetrics, Option<Curves>), String>;

/// Runs the frequency job of one point (the passive linear system with damper value c).
pub fn run_frequency(plan: &Plan, p: &Point, scratch: &mut FreqScratch) -> Option<FreqResult> {
    let grid = plan.frequency.as_ref()?;
    let layout = plan.layout(&p.layout);
    let r = frequency_response(layout, &p.values, grid, grid.curves, scratch)
        .map_err(|e| e.to_string());
    Some(r.and_then(|(m, c)| {
        let finite = m
            .peak
            .iter()
            .chain(&m.peak_freq)
            .chain(&m.band_rms)
            .all(|v| v.is_finite());
        if finite {
            Ok((m, c))
        } else {
            Err("non-finite metric".into())
        }
    }))
}

/// Column buffers of the frequency-domain map.
struct FreqRows {
    pts: PointCols,
    metrics: Vec<Vec<Option<f64>>>,
    modal_freq: Vec<Vec<f64>>,
    modal_damping: Vec<Vec<f64>>,
    status: Vec<Option<String>>,
}

impl FreqRows {
    fn new(own: &[String]) -> FreqRows {
        FreqRows {
            pts: PointCols::new(own),
            metrics: vec![vec![]; 3 * OUTPUTS.len()],
            modal_freq: vec![],
            modal_damping: vec![],
            status: vec![],
        }
    }

    fn push(&mut self, plan: &Plan, p: &Point, r: std::result::Result<FreqMetrics, String>) {
        self.pts.push(plan, p, |q| plan.uses_frequency(p, q));
        match r {
            Ok(m) => {
                for o in 0..OUTPUTS.len() {
                    self.metrics[3 * o].push(Some(m.peak[o]));
                    self.metrics[3 * o + 1].push(Some(m.peak_freq[o]));
                    self.metrics[3 * o + 2].push(Some(m.band_rms[o]));
                }
                self.modal_freq.push(m.modal_freq);
                self.modal_damping.push(m.modal_damping);
                self.status.push(Some("ok".into()));
            }
            Err(why) => {
                for col in &mut self.metrics {
                    col.push(None);
                }
                self.modal_freq.push(vec![]);
                self.modal_damping.push(vec![]);
                self.status.push(Some(why));
            }
        }
    }

    fn len(&self) -> usize {
        self.pts.point.len()
    }

    fn take_columns(&mut self) -> Vec<Column> {
        let own = self.pts.own_names();
        let r = std::mem::replace(self, FreqRows::new(&own));
        let mut cols = r.pts.into_columns();
        let mut metrics = r.metrics.into_iter();
        for o in OUTPUTS {
            for suffix in ["peak", "peak_freq", "band_rms"] {
                let v = metrics.next().expect("three columns per output");
                cols.push(Column::new(&format!("{o}_{suffix}"), true, ColData::F64(v)));
            }
        }
        cols.push(Column::new(
            "modal_freq",
            false,
            ColData::ListF64(r.modal_freq),
        ));
        cols.push(Column::new(
            "modal_damping",
            false,
            ColData::ListF64(r.modal_damping),
        ));
        cols.push(Column::new("status", false, ColData::Str(r.status)));
        cols
    }
}

/// Long-format curve rows: (point, freq) then gains and phases per output.
#[derive(Default)]
struct CurveRows {
    point: Vec<u64>,
    freq: Vec<Option<f64>>,
    gain: [Vec<Option<f64>>; 4],
    phase: [Vec<Option<f64>>; 4],
}

impl CurveRows {
    fn push(&mut self, hz: &[f64], p: &Point, c: &Curves) {
        for (i, f) in hz.iter().enumerate() {
            self.point.push(p.index);
            self.freq.push(Some(*f));
            for o in 0..OUTPUTS.len() {
                self.gain[o].push(Some(c.gain[o][i]));
                self.phase[o].push(Some(c.phase[o][i]));
            }
        }
    }

    fn take_columns(&mut self) -> Vec<Column> {
        let r = std::mem::take(self);
        let mut cols = vec![
            Column::new("point", false, ColData::U64(r.point)),
            Column::new("freq", false, ColData::F64(r.freq)),
        ];
        for (o, v) in OUTPUTS.iter().zip(r.gain) {
            cols.push(Column::new(&format!("{o}_gain"), false, ColData::F64(v)));
        }
        for (o, v) in OUTPUTS.iter().zip(r.phase) {
            cols.push(Column::new(&format!("{o}_phase"), false, ColData::F64(v)));
        }
        cols
    }
}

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

/// The random-road job's outcome at one point.
pub type RmsResult = std::result::Result<RmsMetrics, String>;

/// Runs the analytic random-road job of one point (the passive linear system).
pub fn run_rms(plan: &Plan, p: &Point, wk: &Wk) -> Option<RmsResult> {
    let road = plan.rms.as_ref()?;
    let layout = plan.layout(&p.layout);
    let r = rms_response(layout, &p.values, road, wk).map_err(|e| e.to_string());
    Some(r.and_then(|m| {
        if m.values().iter().all(|x| x.is_finite()) {
            Ok(m)
        } else {
            Err("non-finite metric".into())
        }
    }))
}

/// Appends one row's metrics (or nulls) and status: "ok", or why the point failed.
fn push_outcome<const N: usize>(
    metrics: &mut [Vec<Option<f64>>],
    status: &mut Vec<Option<String>>,
    r: std::result::Result<[f64; N], String>,
) {
    match r {
        Ok(v) => {
            for (col, x) in metrics.iter_mut().zip(v) {
                col.push(Some(x));
            }
            status.push(Some("ok".into()));
        }
        Err(why) => {
            for col in metrics.iter_mut() {
                col.push(None);
            }
            status.push(Some(why));
        }
    }
}

/// Column buffers of the random-road map.
struct RmsRows {
    pts: PointCols,
    gd_n0: Vec<Option<f64>>,
    speed: Vec<Option<f64>>,
    metrics: Vec<Vec<Option<f64>>>,
    status: Vec<Option<String>>,
}

impl RmsRows {
    fn new(own: &[String]) -> RmsRows {
        RmsRows {
            pts: PointCols::new(own),
            gd_n0: vec![],
            speed: vec![],
            metrics: vec![vec![]; RMS_METRICS.len()],
            status: vec![],
        }
    }

    fn push(&mut self, plan: &Plan, p: &Point, r: RmsResult) {
        self.pts.push(plan, p, |q| plan.uses_frequency(p, q));
        let road = plan.rms.as_ref();
        self.gd_n0.push(road.map(|r| r.gd_n0));
        self.speed.push(road.map(|r| r.speed));
        push_outcome(&mut self.metrics, &mut self.status, r.map(|m| m.values()));
    }

    fn len(&self) -> usize {
        self.pts.point.len()
    }

    fn take_columns(&mut self) -> Vec<Column> {
        let own = self.pts.own_names();
        let r = std::mem::replace(self, RmsRows::new(&own));
        let mut cols = r.pts.into_columns();
        cols.push(Column::new("gd_n0", true, ColData::F64(r.gd_n0)));
        cols.push(Column::new("speed", true, ColData::F64(r.speed)));
        for (name, v) in RMS_METRICS.iter().zip(r.metrics) {
            cols.push(Column::new(name, true, ColData::F64(v)));
        }
        cols.push(Column::new("status", false, ColData::Str(r.status)));
        cols
    }
}

/// The time-domain random road's outcome at one point.
pub type RandomResult = std::result::Result<RandomMetrics, String>;

/// Runs the time-domain random-road job of one point on the plan's realisations.
pub fn run_random(plan: &Plan, p: &Point, profiles: &[Profile], wk: &Wk) -> Option<RandomResult> {
    let rt = plan.random_time.as_ref()?;
    let layout = plan.layout(&p.layout);
    let r = random_response(layout, &p.values, p.law, profiles, rt.record, wk)
        .map_err(|e| e.to_string());
    Some(r.and_then(|m| {
        let finite = m
            .mean
            .values()
            .iter()
            .chain(&m.spread.values())
            .all(|v| v.is_finite());
        if finite {
            Ok(m)
        } else {
            Err(
                "non-finite metric (the fixed step may be too coarse for this point's modes)"
                    .into(),
            )
        }
    }))
}

/// Column buffers of the time-domain random-road map (`time.parquet` of an iso8608 road).
struct RandomRows {
    pts: PointCols,
    road: [Vec<Option<f64>>; 3],
    seed: Vec<Option<i64>>,
    realisations: Vec<Option<i64>>,
    metrics: Vec<Vec<Option<f64>>>,
    status: Vec<Option<String>>,
}

impl RandomRows {
    fn new(own: &[String]) -> RandomRows {
        RandomRows {
            pts: PointCols::new(own),
            road: Default::default(),
            seed: vec![],
            realisations: vec![],
            metrics: vec![vec![]; 2 * RMS_METRICS.len()],
            status: vec![],
        }
    }

    fn push(&mut self, plan: &Plan, p: &Point, r: RandomResult) {
        self.pts.push(plan, p, |q| plan.uses(p, q));
        let rt = plan.random_time.as_ref();
        self.road[0].push(rt.map(|r| r.road.gd_n0));
        self.road[1].push(rt.map(|r| r.road.speed));
        self.road[2].push(rt.map(|r| r.record));
        self.seed.push(rt.map(|r| r.seed as i64));
        self.realisations
            .push(rt.map(|r| i64::from(r.realisations)));
        let values = r.map(|m| {
            let (a, b) = (m.mean.values(), m.spread.values());
            std::array::from_fn::<f64, 10, _>(|i| if i < 5 { a[i] } else { b[i - 5] })
        });
        push_outcome(&mut self.metrics, &mut self.status, values);
    }

    fn len(&self) -> usize {
        self.pts.point.len()
    }

    fn take_columns(&mut self) -> Vec<Column> {
        let own = self.pts.own_names();
        let r = std::mem::replace(self, RandomRows::new(&own));
        let mut cols = r.pts.into_columns();
        let [gd, speed, record] = r.road;
        cols.push(Column::new("gd_n0", true, ColData::F64(gd)));
        cols.push(Column::new("speed", true, ColData::F64(speed)));
        cols.push(Column::new("duration", true, ColData::F64(record)));
        cols.push(Column::new("seed", true, ColData::I64(r.seed)));
        cols.push(Column::new(
            "realisations",
            true,
            ColData::I64(r.realisations),
        ));
        let names = RMS_METRICS
            .iter()
            .map(|m| m.to_string())
            .chain(RMS_METRICS.iter().map(|m| format!("{m}_spread")));
        for (name, v) in names.zip(r.metrics) {
            cols.push(Column::new(&name, true, ColData::F64(v)));
        }
        cols.push(Column::new("status", false, ColData::Str(r.status)));
        cols
    }
}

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
            if !self.crows.point.is_empty() {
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
    let mut v = vec![];
    if plan.time || plan.random_time.is_some() {
        v.push("time");
    }
    if plan.frequency.is_some() {
        v.push("frequency");
        if plan.frequency.as_ref().is_some_and(|g| g.curves) {
            v.push("frequency_curves");
        }
    }
    if plan.rms.is_some() {
        v.push("rms");
    }
    v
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
    match stem {
        "time" if plan.random_time.is_some() => RandomRows::new(&own_names(plan)).take_columns(),
        "time" => Rows::new(&own_names(plan)).take_columns(),
        "frequency" => FreqRows::new(&own_names(plan)).take_columns(),
        "frequency_curves" => CurveRows::default().take_columns(),
        _ => RmsRows::new(&own_names(plan)).take_columns(),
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
    ParquetOut::create(dest, schema, meta).map_err(|e| match e {
        Error::File { path, msg } => Error::input("--out", format!("{path}: {msg}")),
        other => other,
    })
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
