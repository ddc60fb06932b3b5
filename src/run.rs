//! Runs a plan: grid points as jobs on the rayon pool, in chunks, gathered in plan order and
//! handed to the writer, so the bytes never depend on the thread count or scheduling.

use std::path::{Path, PathBuf};

use rayon::prelude::*;
use sha2::{Digest, Sha256};

use crate::error::{Error, Result};
use crate::model::Param;
use crate::output::{ColData, Column, ParquetOut};
use crate::plan::{Plan, Point};
use crate::time::{step_response, StepMetrics};

/// Points computed between progress updates and gathered before writing.
const CHUNK: u64 = 1024;
/// Rows per Parquet row group.
const ROW_GROUP: u64 = 65_536;

pub const METRICS: [&str; 9] = [
    "zs_peak",
    "zs_peak_time",
    "zs_overshoot",
    "settling_time",
    "acc_peak",
    "acc_rms",
    "travel_peak",
    "tyre_force_peak",
    "tyre_force_rms",
];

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
    let r = step_response(&job).map_err(|e| e.to_string())?;
    if metric_values(&r.metrics).iter().all(|v| v.is_finite()) {
        Ok(r.metrics)
    } else {
        Err("non-finite metric".into())
    }
}

/// Column buffers of the time-domain map.
struct Rows {
    point: Vec<u64>,
    layout: Vec<Option<String>>,
    law: Vec<Option<String>>,
    sensor: Vec<Option<String>>,
    params: Vec<Vec<Option<f64>>>,
    height: Vec<Option<f64>>,
    duration: Vec<Option<f64>>,
    metrics: Vec<Vec<Option<f64>>>,
    switches: Vec<Option<i64>>,
    sliding: Vec<Option<i64>>,
    status: Vec<Option<String>>,
}

impl Rows {
    fn new() -> Rows {
        Rows {
            point: vec![],
            layout: vec![],
            law: vec![],
            sensor: vec![],
            params: vec![vec![]; Param::ALL.len()],
            height: vec![],
            duration: vec![],
            metrics: vec![vec![]; METRICS.len()],
            switches: vec![],
            sliding: vec![],
            status: vec![],
        }
    }

    fn push(&mut self, plan: &Plan, p: &Point, r: &PointResult) {
        self.point.push(p.index);
        self.layout.push(Some(p.layout.clone()));
        self.law.push(Some(p.law.name().to_string()));
        let on_off = p.law == crate::time::Law::OnOff;
        self.sensor
            .push(on_off.then(|| p.sensor.name().to_string()));
        for (k, param) in Param::ALL.iter().enumerate() {
            self.params[k].push(plan.uses(p, *param).then_some(p.values[param.index()]));
        }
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
        self.point.len()
    }

    fn take_columns(&mut self) -> Vec<Column> {
        let r = std::mem::replace(self, Rows::new());
        let mut cols = vec![
            Column::new("point", false, ColData::U64(r.point)),
            Column::new("layout", false, ColData::Str(r.layout)),
            Column::new("law", false, ColData::Str(r.law)),
            Column::new("sensor", true, ColData::Str(r.sensor)),
        ];
        for (p, v) in Param::ALL.iter().zip(r.params) {
            cols.push(Column::new(p.name(), true, ColData::F64(v)));
        }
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

pub fn spec_sha256(text: &str) -> String {
    let d = Sha256::digest(text.as_bytes());
    d.iter().map(|b| format!("{b:02x}")).collect()
}

/// What a run produced.
pub struct RunSummary {
    pub path: PathBuf,
    pub points: u64,
    pub failed: u64,
}

/// Runs the whole plan on the current rayon pool and writes `<out>/<name>/time.parquet`.
/// `progress` is called with the number of points finished so far.
pub fn run_plan(plan: &Plan, out: &Path, progress: &(dyn Fn(u64) + Sync)) -> Result<RunSummary> {
    let dest = out.join(&plan.name).join("time.parquet");
    if out.exists() && !out.is_dir() {
        return Err(Error::input(
            "--out",
            format!("{} is not a folder", out.display()),
        ));
    }
    let meta = [
        ("respmap.spec", plan.spec_text.clone()),
        ("respmap.version", env!("CARGO_PKG_VERSION").to_string()),
        ("respmap.spec_sha256", spec_sha256(&plan.spec_text)),
    ];
    let schema = Rows::new().take_columns();
    let mut writer = ParquetOut::create(&dest, &schema, &meta).map_err(|e| match e {
        Error::File { path, msg } => Error::input("--out", format!("{path}: {msg}")),
        other => other,
    })?;
    let mut rows = Rows::new();
    let mut failed = 0;
    let mut start = 0u64;
    while start < plan.total {
        let end = (start + CHUNK).min(plan.total);
        let results: Vec<(Point, PointResult)> = (start..end)
            .into_par_iter()
            .map(|i| {
                let p = plan.point(i);
                let r = run_point(plan, &p);
                (p, r)
            })
            .collect();
        for (p, r) in &results {
            failed += u64::from(r.is_err());
            rows.push(plan, p, r);
        }
        if rows.len() as u64 >= ROW_GROUP {
            writer.write_group(&rows.take_columns())?;
        }
        progress(end);
        start = end;
    }
    if rows.len() > 0 || plan.total == 0 {
        writer.write_group(&rows.take_columns())?;
    }
    writer.finish()?;
    Ok(RunSummary {
        path: dest,
        points: plan.total,
        failed,
    })
}
