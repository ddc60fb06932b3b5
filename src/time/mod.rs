//! The time job on every deterministic road (step, bump, sine, a measured profile): one grid
//! point's metrics and time history. Every law runs on the exact piecewise-affine engine
//! ([`crate::engine`]); the fixed-step RK4 ([`rk4`]) is the tests' cross-check and the one
//! fallback, and [`rk4_takes`] the one rule that chooses between them, for the map's metrics
//! ([`step_metrics`]) and a history ([`step_history`]) alike.

use crate::engine::{exact_metrics, step_response, History, SimError, StepJob, StepMetrics};
use crate::model::PhysicsError;
use crate::road::RoadShape;

pub mod rk4;

/// Where the exact engine has no form for a job (it answers [`SimError::Continuous`]: an
/// acceleration-driven law whose damper does not act on the sprung mass, a custom network,
/// whose field is then discontinuous), whether RK4 at the job's step may take it: on the step
/// road without struts only. The one place that chooses the integrator, for the map's
/// metrics ([`step_metrics`]) and for a history ([`step_history`]) alike.
fn rk4_takes(job: &StepJob) -> Result<(), SimError> {
    let refuse = |what: &str| -> SimError {
        PhysicsError::Unsupported(format!(
            "an acceleration-driven law whose damper does not act on the sprung mass has no exact form, and its RK4 fallback {what}"
        ))
        .into()
    };
    if job.struts.any() {
        return Err(refuse("has no end stops or tyre lift-off"));
    }
    if job.road != RoadShape::Step {
        return Err(refuse("takes the step road only"));
    }
    Ok(())
}

/// The metrics of a job: exact, or RK4 where [`rk4_takes`] says so.
pub fn step_metrics(job: &StepJob) -> Result<StepMetrics, SimError> {
    match exact_metrics(job) {
        Err(SimError::Continuous(_)) => {
            rk4_takes(job)?;
            Ok(rk4::metrics(&rk4::integrate(job, job.dt)?))
        }
        r => r,
    }
}

/// The time history of a job sampled every `dt` s: the exact solution, or RK4's samples
/// (every `dt` rounded to its step) where [`rk4_takes`] says so.
pub fn step_history(job: &StepJob, dt: f64) -> Result<History, SimError> {
    match step_response(job) {
        Ok(r) => Ok(r.history(dt)),
        Err(SimError::Continuous(_)) => {
            rk4_takes(job)?;
            Ok(rk4::integrate(job, job.dt)?.history(dt))
        }
        Err(e) => Err(e),
    }
}

#[cfg(test)]
mod tests;
