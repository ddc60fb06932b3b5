//! The step-road time job: one grid point's response to a road step, its metrics and time
//! history. The piecewise-constant laws run on the exact piecewise-affine engine
//! ([`exact`]); the continuous laws on the fixed-step RK4 path ([`rk4`]). [`step_metrics`]
//! is the one dispatch between them.

use crate::control::{Law, Sensor};
use crate::model::{Layout, PhysicsError, Values};
use crate::numerics::ModalError;

pub mod exact;
pub mod rk4;

pub use exact::{step_response, Segment, StepResponse};

/// The settling band: z_s has settled once it stays within this fraction of the step
/// height around it.
pub const SETTLING_BAND: f64 = 0.02;

/// One step-response job.
#[derive(Clone, Debug)]
pub struct StepJob {
    pub layout: Layout,
    pub values: Values,
    pub law: Law,
    pub sensor: Sensor,
    pub height: f64,
    pub duration: f64,
    /// The RK4 step of the continuous laws, s (the exact path does not read it).
    pub dt: f64,
}

/// The time-domain metrics of one grid point (README: "Time-domain metrics").
#[derive(Clone, Debug, Default, PartialEq)]
pub struct StepMetrics {
    pub zs_peak: f64,
    pub zs_peak_time: f64,
    pub zs_overshoot: f64,
    pub settling_time: f64,
    pub acc_peak: f64,
    pub acc_rms: f64,
    pub travel_peak: f64,
    pub tyre_force_peak: f64,
    pub tyre_force_rms: f64,
    pub switches: u64,
    pub sliding: u64,
}

/// Why a point's simulation failed; becomes the row's `status`.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SimError {
    #[error(transparent)]
    Physics(#[from] PhysicsError),
    #[error(transparent)]
    Modal(#[from] ModalError),
    #[error("unstable: a mode grows (max Re λ = {0:.3e} 1/s)")]
    Unstable(f64),
    #[error("switching does not progress (Zeno) near t = {0:.6} s")]
    Zeno(f64),
    #[error("non-finite response near t = {0:.6} s")]
    NonFinite(f64),
    #[error(
        "the exact path needs a continuous piecewise-linear damper force; {0} is integrated by RK4"
    )]
    Continuous(&'static str),
}

/// A sampled time history (see `respmap simulate`).
#[derive(Clone, Debug, Default)]
pub struct History {
    pub columns: Vec<(&'static str, Vec<f64>)>,
}
