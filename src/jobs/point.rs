//! One grid point's jobs: each runs the physics of the point and turns a failure, or a
//! non-finite metric, into the reason that becomes the row's status.

use crate::frequency::periodic::periodic_response;
use crate::frequency::rms::{rms_response, RmsError};
use crate::frequency::{
    frequency_response, Curves, FreqError, FreqMethod, FreqMetrics, FreqScratch,
};
use crate::model::{Param, PhysicsError};
use crate::plan::{Plan, Point};
use crate::road::RmsMetrics;
use std::sync::Arc;

use crate::columns::{RMS_METRICS, TIME_METRICS};
use crate::comfort::Wk;
use crate::engine::{SimError, StepMetrics};
use crate::road::profile::ProfileRoad;
use crate::road::random::WARM_UP;
use crate::road::simulated::RandomMetrics;
use crate::road::RoadShape;

/// Why a grid point's job has no numbers: its row's `status` is this error's text. The
/// physics' own errors are kept as sources.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum PointError {
    #[error(transparent)]
    Step(#[from] SimError),
    #[error(transparent)]
    Frequency(#[from] FreqError),
    #[error(transparent)]
    Rms(#[from] RmsError),
    #[error(transparent)]
    Physics(#[from] PhysicsError),
    /// A metric came out NaN or infinite although the physics reported no failure.
    #[error("non-finite metric: {metric} came out {value} (the physics reported no failure)")]
    NonFinite { metric: String, value: f64 },
}

/// The outcome of one grid point: metrics, or the reason its physics failed.
pub type PointResult = std::result::Result<StepMetrics, PointError>;

/// Runs one grid point. A non-finite metric (any of the table's that the job carries) is a
/// failed point, not a number.
pub fn run_point(plan: &Plan, p: &Point) -> PointResult {
    let job = plan.job(p);
    let m = crate::time::step_metrics(&job)?;
    let carried = TIME_METRICS
        .iter()
        .filter_map(|k| m.get(k.name).map(|v| (k.name, v)));
    first_non_finite(carried).map_or(Ok(m), Err)
}

/// The first of `(name, value)` that is not finite, as the point's error.
fn first_non_finite<'a>(values: impl IntoIterator<Item = (&'a str, f64)>) -> Option<PointError> {
    values
        .into_iter()
        .find(|(_, v)| !v.is_finite())
        .map(|(name, value)| PointError::NonFinite {
            metric: name.to_string(),
            value,
        })
}

/// The frequency job's outcome at one point.
pub type FreqResult = std::result::Result<(FreqMetrics, Option<Curves>), PointError>;

/// Runs the frequency job of one point: the passive linear system with damper value c, or
/// the periodic steady states of its own law under a sine road of its amplitude.
pub fn run_frequency(plan: &Plan, p: &Point, scratch: &mut FreqScratch) -> Option<FreqResult> {
    let grid = plan.frequency.as_ref()?;
    let layout = plan.layout(&p.layout);
    let r = match grid.method {
        FreqMethod::Linear => frequency_response(layout, &p.values, grid, grid.curves, scratch)
            .map_err(PointError::from),
        FreqMethod::Periodic => {
            let mut job = plan.job(p);
            job.height = p.values[Param::Amplitude.index()];
            job.comfort = false;
            job.record_from = 0.0;
            job.road = RoadShape::Sine {
                frequency: grid.hz[0],
            };
            periodic_response(&job, grid, grid.curves).map_err(PointError::from)
        }
    };
    Some(r.and_then(|(m, c)| {
        let named = |what: &'static str, v: &[f64]| {
            v.iter()
                .enumerate()
                .map(move |(i, &x)| (what, i, x))
                .collect::<Vec<_>>()
        };
        let all = [
            named("peak", &m.peak),
            named("peak_freq", &m.peak_freq),
            named("band_rms", &m.band_rms),
        ];
        match all.iter().flatten().find(|(_, _, v)| !v.is_finite()) {
            Some(&(what, i, value)) => Err(PointError::NonFinite {
                metric: format!("{what} of output {i}"),
                value,
            }),
            None => Ok((m, c)),
        }
    }))
}

/// A spread's error names the spread's column.
fn spread_named(e: PointError) -> PointError {
    match e {
        PointError::NonFinite { metric, value } => PointError::NonFinite {
            metric: format!("{metric}_spread"),
            value,
        },
        other => other,
    }
}

/// The random-road job's outcome at one point.
pub type RmsResult = std::result::Result<RmsMetrics, PointError>;

/// Runs the analytic random-road job of one point (the passive linear system).
pub fn run_rms(plan: &Plan, p: &Point, wk: &Wk) -> Option<RmsResult> {
    let road = plan.rms.as_ref()?;
    let layout = plan.layout(&p.layout);
    let r = rms_response(layout, &p.values, road, wk).map_err(PointError::from);
    Some(r.and_then(|m| {
        let named = RMS_METRICS.iter().copied().zip(m.values());
        first_non_finite(named).map_or(Ok(m), Err)
    }))
}

/// The time-domain random road's outcome at one point.
pub type RandomResult = std::result::Result<RandomMetrics, PointError>;

/// Runs the time-domain random-road job of one point on the plan's realisations: each one
/// exactly, as a profile road with the Wk filter, the RMS values over the record after the
/// warm-up; their mean and sample spread.
pub fn run_random(plan: &Plan, p: &Point, roads: &[Arc<ProfileRoad>]) -> Option<RandomResult> {
    let rt = plan.random_time.as_ref()?;
    let mut job = plan.job(p);
    job.comfort = true;
    job.duration = rt.record + WARM_UP;
    job.record_from = WARM_UP;
    let load = job.layout.static_load(&job.values);
    let mut runs: Vec<[f64; 5]> = Vec::with_capacity(roads.len());
    for road in roads {
        job.height = road.scale();
        job.road = RoadShape::Profile(road.clone());
        let m = match crate::time::step_metrics(&job) {
            Ok(m) => m,
            Err(e) => return Some(Err(e.into())),
        };
        let wk = m.acc_wk_rms.unwrap_or(f64::NAN);
        runs.push([
            m.acc_rms,
            wk,
            m.travel_rms,
            m.tyre_force_rms,
            m.tyre_force_rms / load,
        ]);
    }
    let metrics = RandomMetrics::from_runs(&runs);
    let mean = RMS_METRICS.iter().copied().zip(metrics.mean.values());
    let spread = RMS_METRICS.iter().copied().zip(metrics.spread.values());
    match first_non_finite(mean).or_else(|| first_non_finite(spread).map(spread_named)) {
        Some(e) => Some(Err(e)),
        None => Some(Ok(metrics)),
    }
}
