//! The row buffers of the maps, one per job kind, behind one trait ([`MapRows`]): each
//! takes a point's outcome as a row (nulls and the reason where it failed) and hands its
//! columns to the writer in schema order.

use super::point::{PointError, PointResult, RandomResult, RmsResult};
use crate::columns::{Stored, RMS_METRICS, TIME_METRICS};
use crate::frequency::{Curves, FreqMetrics, OUTPUTS};
use crate::io::parquet::{ColData, Column};
use crate::model::Param;
use crate::plan::{Plan, Point};

/// A map's row buffer: its rows so far, taken as columns for a row group.
pub trait MapRows {
    /// Rows buffered.
    fn len(&self) -> usize;
    /// Whether no row is buffered.
    fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// The buffered rows as the map's columns (the buffer is left empty).
    fn take_columns(&mut self) -> Vec<Column>;
}

/// The columns that say which grid point a row is: shared by both maps.
pub(crate) struct PointCols {
    point: Vec<u64>,
    layout: Vec<Option<String>>,
    law: Vec<Option<String>>,
    sensor: Vec<Option<String>>,
    params: Vec<Vec<Option<f64>>>,
    /// The parameters with a column: all but the periodic job's amplitude, which only its
    /// files have.
    list: Vec<Param>,
    /// A custom network's own parameters, by name (after the model parameters).
    own: Vec<(String, Vec<Option<f64>>)>,
}

/// The names of the plan's own parameters (their columns follow the model parameters).
pub(crate) fn own_names(plan: &Plan) -> Vec<String> {
    plan.own.iter().map(|o| o.name.clone()).collect()
}

impl PointCols {
    pub(crate) fn new(own: &[String]) -> PointCols {
        PointCols::with(own, false)
    }

    /// With the `amplitude` column (the periodic frequency job's files) or without.
    pub(crate) fn with(own: &[String], amplitude: bool) -> PointCols {
        let list: Vec<Param> = Param::ALL
            .into_iter()
            .filter(|&p| amplitude || p != Param::Amplitude)
            .collect();
        PointCols {
            point: vec![],
            layout: vec![],
            law: vec![],
            sensor: vec![],
            params: vec![vec![]; list.len()],
            list,
            own: own.iter().map(|n| (n.clone(), vec![])).collect(),
        }
    }

    fn own_names(&self) -> Vec<String> {
        self.own.iter().map(|(n, _)| n.clone()).collect()
    }

    /// Room for `rows` more rows in every column.
    fn reserve(&mut self, rows: usize) {
        self.point.reserve(rows);
        self.layout.reserve(rows);
        self.law.reserve(rows);
        self.sensor.reserve(rows);
        self.params.iter_mut().for_each(|c| c.reserve(rows));
        self.own.iter_mut().for_each(|(_, c)| c.reserve(rows));
    }

    /// `uses` says which parameters the job reads (the others are written as null).
    pub(crate) fn push(&mut self, plan: &Plan, p: &Point, uses: impl Fn(Param) -> bool) {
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
        for (col, param) in self.params.iter_mut().zip(&self.list) {
            col.push(uses(*param).then_some(p.values[param.index()]));
        }
    }

    fn into_columns(self) -> Vec<Column> {
        let mut cols = vec![
            Column::new("point", false, ColData::U64(self.point)),
            Column::new("layout", false, ColData::Str(self.layout)),
            Column::new("law", false, ColData::Str(self.law)),
            Column::new("sensor", true, ColData::Str(self.sensor)),
        ];
        for (p, v) in self.list.iter().zip(self.params) {
            cols.push(Column::new(p.name(), true, ColData::F64(v)));
        }
        for (name, v) in self.own {
            cols.push(Column::new(&name, true, ColData::F64(v)));
        }
        cols
    }
}

/// Column buffers of the time-domain map: one per metric of [`TIME_METRICS`], in its order.
pub(crate) struct StepRows {
    pts: PointCols,
    height: Vec<Option<f64>>,
    duration: Vec<Option<f64>>,
    metrics: Vec<Vec<Option<f64>>>,
    status: Vec<Option<String>>,
}

impl StepRows {
    pub(crate) fn new(own: &[String]) -> StepRows {
        StepRows {
            pts: PointCols::new(own),
            height: vec![],
            duration: vec![],
            metrics: vec![vec![]; TIME_METRICS.len()],
            status: vec![],
        }
    }

    /// Room for `rows` more rows in every column: a map's buffers grow once, not by
    /// doubling (each doubling copies the columns into freshly zeroed pages).
    pub(crate) fn reserve(&mut self, rows: usize) {
        self.pts.reserve(rows);
        self.height.reserve(rows);
        self.duration.reserve(rows);
        self.metrics.iter_mut().for_each(|c| c.reserve(rows));
        self.status.reserve(rows);
    }

    pub(crate) fn push(&mut self, plan: &Plan, p: &Point, r: &PointResult) {
        self.pts.push(plan, p, |q| plan.uses(p, q));
        self.height.push(Some(plan.height));
        self.duration.push(Some(plan.duration_of(p)));
        match r {
            Ok(m) => {
                for (col, k) in self.metrics.iter_mut().zip(&TIME_METRICS) {
                    col.push(m.get(k.name));
                }
                self.status.push(Some("ok".into()));
            }
            Err(why) => {
                for col in &mut self.metrics {
                    col.push(None);
                }
                self.status.push(Some(why.to_string()));
            }
        }
    }
}

impl MapRows for StepRows {
    fn len(&self) -> usize {
        self.pts.point.len()
    }

    fn take_columns(&mut self) -> Vec<Column> {
        let own = self.pts.own_names();
        let r = std::mem::replace(self, StepRows::new(&own));
        let mut cols = r.pts.into_columns();
        cols.push(Column::new("height", false, ColData::F64(r.height)));
        cols.push(Column::new("duration", false, ColData::F64(r.duration)));
        for (k, v) in TIME_METRICS.iter().zip(r.metrics) {
            let data = match k.stored {
                Stored::Real => ColData::F64(v),
                // Counts are whole numbers far below 2⁵³: exact as f64.
                Stored::Count => ColData::I64(v.into_iter().map(|x| x.map(|n| n as i64)).collect()),
            };
            cols.push(Column::new(k.name, true, data));
        }
        cols.push(Column::new("status", false, ColData::Str(r.status)));
        cols
    }
}

/// Column buffers of the frequency-domain map: the linear job's modal table, or the
/// periodic job's count of frequencies without a period-1 orbit.
pub(crate) struct FreqRows {
    pts: PointCols,
    periodic: bool,
    metrics: Vec<Vec<Option<f64>>>,
    modal_freq: Vec<Vec<f64>>,
    modal_damping: Vec<Vec<f64>>,
    non_periodic: Vec<Option<i64>>,
    status: Vec<Option<String>>,
}

impl FreqRows {
    pub(crate) fn new(own: &[String], periodic: bool) -> FreqRows {
        FreqRows {
            pts: PointCols::with(own, periodic),
            periodic,
            metrics: vec![vec![]; 3 * OUTPUTS.len()],
            modal_freq: vec![],
            modal_damping: vec![],
            non_periodic: vec![],
            status: vec![],
        }
    }

    /// Room for `rows` more rows in every column (see [`StepRows::reserve`]).
    pub(crate) fn reserve(&mut self, rows: usize) {
        self.pts.reserve(rows);
        self.metrics.iter_mut().for_each(|c| c.reserve(rows));
        self.modal_freq.reserve(rows);
        self.modal_damping.reserve(rows);
        self.non_periodic.reserve(rows);
        self.status.reserve(rows);
    }

    pub(crate) fn push(
        &mut self,
        plan: &Plan,
        p: &Point,
        r: std::result::Result<FreqMetrics, PointError>,
    ) {
        let reads = plan.frequency_reads(p);
        self.pts.push(plan, p, |q| reads[q.index()]);
        match r {
            Ok(m) => {
                for o in 0..OUTPUTS.len() {
                    self.metrics[3 * o].push(Some(m.peak[o]));
                    self.metrics[3 * o + 1].push(Some(m.peak_freq[o]));
                    self.metrics[3 * o + 2].push(Some(m.band_rms[o]));
                }
                self.modal_freq.push(m.modal_freq);
                self.modal_damping.push(m.modal_damping);
                self.non_periodic.push(m.non_periodic.map(|n| n as i64));
                self.status.push(Some("ok".into()));
            }
            Err(why) => {
                for col in &mut self.metrics {
                    col.push(None);
                }
                self.modal_freq.push(vec![]);
                self.modal_damping.push(vec![]);
                self.non_periodic.push(None);
                self.status.push(Some(why.to_string()));
            }
        }
    }
}

impl MapRows for FreqRows {
    fn len(&self) -> usize {
        self.pts.point.len()
    }

    fn take_columns(&mut self) -> Vec<Column> {
        let own = self.pts.own_names();
        let r = std::mem::replace(self, FreqRows::new(&own, self.periodic));
        let mut cols = r.pts.into_columns();
        let mut metrics = r.metrics.into_iter();
        for o in OUTPUTS {
            for suffix in ["peak", "peak_freq", "band_rms"] {
                let v = metrics.next().expect("three columns per output");
                cols.push(Column::new(&format!("{o}_{suffix}"), true, ColData::F64(v)));
            }
        }
        if r.periodic {
            cols.push(Column::new(
                "non_periodic",
                true,
                ColData::I64(r.non_periodic),
            ));
        } else {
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
        }
        cols.push(Column::new("status", false, ColData::Str(r.status)));
        cols
    }
}

/// Long-format curve rows: (point, freq) then gains and phases per output; the periodic
/// job adds the half peak-to-peak gains and whether the motion is a period-1 orbit.
#[derive(Default)]
pub(crate) struct CurveRows {
    periodic: bool,
    point: Vec<u64>,
    freq: Vec<Option<f64>>,
    gain: [Vec<Option<f64>>; 4],
    phase: [Vec<Option<f64>>; 4],
    p2p: [Vec<Option<f64>>; 4],
    is_periodic: Vec<Option<bool>>,
}

impl CurveRows {
    pub(crate) fn new(periodic: bool) -> CurveRows {
        CurveRows {
            periodic,
            ..Default::default()
        }
    }

    pub(crate) fn push(&mut self, hz: &[f64], p: &Point, c: &Curves) {
        for (i, f) in hz.iter().enumerate() {
            self.point.push(p.index);
            self.freq.push(Some(*f));
            for o in 0..OUTPUTS.len() {
                self.gain[o].push(Some(c.gain[o][i]));
                self.phase[o].push(Some(c.phase[o][i]));
                if let Some(p2p) = &c.p2p {
                    self.p2p[o].push(Some(p2p[o][i]));
                }
            }
            if let Some(per) = &c.periodic {
                self.is_periodic.push(Some(per[i]));
            }
        }
    }
}

impl MapRows for CurveRows {
    fn len(&self) -> usize {
        self.point.len()
    }

    fn take_columns(&mut self) -> Vec<Column> {
        let r = std::mem::replace(self, CurveRows::new(self.periodic));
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
        if r.periodic {
            for (o, v) in OUTPUTS.iter().zip(r.p2p) {
                cols.push(Column::new(
                    &format!("{o}_p2p_gain"),
                    false,
                    ColData::F64(v),
                ));
            }
            cols.push(Column::new("periodic", false, ColData::Bool(r.is_periodic)));
        }
        cols
    }
}

/// Appends one row's metrics (or nulls) and status: "ok", or why the point failed.
fn push_outcome<const N: usize>(
    metrics: &mut [Vec<Option<f64>>],
    status: &mut Vec<Option<String>>,
    r: std::result::Result<[f64; N], PointError>,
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
            status.push(Some(why.to_string()));
        }
    }
}

/// Column buffers of the random-road map.
pub(crate) struct RmsRows {
    pts: PointCols,
    gd_n0: Vec<Option<f64>>,
    speed: Vec<Option<f64>>,
    metrics: Vec<Vec<Option<f64>>>,
    status: Vec<Option<String>>,
}

impl RmsRows {
    pub(crate) fn new(own: &[String]) -> RmsRows {
        RmsRows {
            pts: PointCols::new(own),
            gd_n0: vec![],
            speed: vec![],
            metrics: vec![vec![]; RMS_METRICS.len()],
            status: vec![],
        }
    }

    pub(crate) fn push(&mut self, plan: &Plan, p: &Point, r: RmsResult) {
        let reads = plan.frequency_reads(p);
        self.pts.push(plan, p, |q| reads[q.index()]);
        let road = plan.rms.as_ref();
        self.gd_n0.push(road.map(|r| r.gd_n0));
        self.speed.push(road.map(|r| r.speed));
        push_outcome(&mut self.metrics, &mut self.status, r.map(|m| m.values()));
    }
}

impl MapRows for RmsRows {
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

/// Column buffers of the time-domain random-road map (`time.parquet` of an iso8608 road).
pub(crate) struct RandomRows {
    pts: PointCols,
    road: [Vec<Option<f64>>; 3],
    seed: Vec<Option<i64>>,
    realisations: Vec<Option<i64>>,
    metrics: Vec<Vec<Option<f64>>>,
    status: Vec<Option<String>>,
}

impl RandomRows {
    pub(crate) fn new(own: &[String]) -> RandomRows {
        RandomRows {
            pts: PointCols::new(own),
            road: Default::default(),
            seed: vec![],
            realisations: vec![],
            metrics: vec![vec![]; 2 * RMS_METRICS.len()],
            status: vec![],
        }
    }

    pub(crate) fn push(&mut self, plan: &Plan, p: &Point, r: RandomResult) {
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
}

impl MapRows for RandomRows {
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
