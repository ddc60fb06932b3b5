//! One grid point's jobs: each runs the physics of the point and turns a failure, or a
//! non-finite metric, into the reason that becomes the row's status.

use crate::frequency::{frequency_response, Curves, FreqMetrics, FreqScratch};
use crate::plan::{Plan, Point};
use crate::road::rms::{rms_response, RmsMetrics};
use crate::road::simulated::{random_response, Profile, RandomMetrics};
use crate::road::Wk;
use crate::step::StepMetrics;

pub(crate) fn metric_values(m: &StepMetrics) -> [f64; 9] {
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
