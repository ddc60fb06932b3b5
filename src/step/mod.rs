//! The step-road time job: one grid point's response to a road step, its metrics and time
//! history. Every law runs on the exact piecewise-affine engine ([`exact`]); the fixed-step
//! RK4 ([`rk4`]) is the tests' cross-check and the one fallback, and [`step_metrics`] the
//! one dispatch between them.

use crate::control::{Law, Sensor};
use crate::model::{Layout, PhysicsError, Values};
use crate::numerics::ModalError;

pub mod exact;
pub mod rk4;

pub use exact::{
    exact_metrics, step_response, PeriodMap, PeriodOutputs, PeriodRun, Segment, StepResponse,
};

/// The settling band: z_s has settled once it stays within this fraction of the step
/// height around it.
pub const SETTLING_BAND: f64 = 0.02;

/// The road of a time job: its shape, with `StepJob::height` its height (the step's, the
/// bump's, the sine's amplitude, or a profile's largest excursion from its start), m.
#[derive(Clone, Debug, Default, PartialEq)]
pub enum RoadShape {
    /// z_r = height for t > 0.
    #[default]
    Step,
    /// z_r = height/2 (1 − cos(2π speed t / length)) for 0 ≤ t ≤ length/speed, then 0.
    Bump { length: f64, speed: f64 },
    /// z_r = height sin(2π frequency t) for t ≥ 0.
    Sine { frequency: f64 },
    /// z_r = height (z(x₀ + v t) − z(x₀)) / max |z − z(x₀)|, linear between samples, then
    /// the last height (the plan takes the height as that scale: the file's own metres).
    Profile(std::sync::Arc<crate::road::profile::ProfileRoad>),
}

impl RoadShape {
    /// The road's level once its shape is over (where z_s settles), per unit height.
    pub fn final_level(&self) -> f64 {
        match self {
            RoadShape::Step => 1.0,
            RoadShape::Bump { .. } | RoadShape::Sine { .. } => 0.0,
            RoadShape::Profile(p) => p.final_height() / p.scale(),
        }
    }

    /// z_r(t) per unit height.
    pub fn at(&self, t: f64) -> f64 {
        match self {
            RoadShape::Step => 1.0,
            &RoadShape::Bump { length, speed } => {
                if t <= length / speed {
                    0.5 * (1.0 - (2.0 * std::f64::consts::PI * speed * t / length).cos())
                } else {
                    0.0
                }
            }
            RoadShape::Sine { frequency } => (2.0 * std::f64::consts::PI * frequency * t).sin(),
            RoadShape::Profile(p) => p.at(t) / p.scale(),
        }
    }
}

/// Which of the strut's nonlinear elements a time job has: end stops (`stop_gap`,
/// `k_stop` in its values) and a tyre that can lift off.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Struts {
    pub stops: bool,
    pub lift_off: bool,
}

impl Struts {
    pub fn any(&self) -> bool {
        self.stops || self.lift_off
    }
}

impl StepJob {
    /// The damper differs between extension and compression (rebound_ratio ≠ 1).
    pub fn asymmetric(&self) -> bool {
        self.values[crate::model::Param::ReboundRatio.index()] != 1.0
    }

    /// The strut has more than one region (stops, lift-off, or an asymmetric damper).
    pub fn has_regions(&self) -> bool {
        self.struts.any() || self.asymmetric()
    }
}

/// One time-domain job.
#[derive(Clone, Debug)]
pub struct StepJob {
    pub layout: Layout,
    pub values: Values,
    pub law: Law,
    pub sensor: Sensor,
    pub height: f64,
    pub road: RoadShape,
    pub duration: f64,
    pub struts: Struts,
    /// Run the ISO 2631-1 Wk filter as eight more states and report the comfort metrics
    /// (`acc_wk_rms`).
    pub comfort: bool,
    /// The RMS metrics are taken over [record_from, duration] (a random road's record after
    /// its warm-up; 0 elsewhere). The road must have a phase boundary there (a profile's
    /// station), s. A job with a record has no vdv or crest factor.
    pub record_from: f64,
    /// The RK4 step of the continuous laws, s (the exact path does not read it).
    pub dt: f64,
}

/// The time-domain metrics of one grid point (docs/outputs.md, "Time-domain metrics").
#[derive(Clone, Debug, Default, PartialEq)]
pub struct StepMetrics {
    pub zs_peak: f64,
    pub zs_peak_time: f64,
    pub zs_overshoot: f64,
    pub settling_time: f64,
    pub acc_peak: f64,
    pub acc_rms: f64,
    pub travel_peak: f64,
    /// RMS of the travel z_s − z_u, m.
    pub travel_rms: f64,
    pub tyre_force_peak: f64,
    pub tyre_force_rms: f64,
    /// RMS of the Wk-weighted body acceleration, m/s² (null without `comfort`).
    pub acc_wk_rms: Option<f64>,
    /// Peak over RMS of the Wk-weighted body acceleration, 1 (null without `comfort`).
    pub crest_factor: Option<f64>,
    /// Vibration dose value (∫ a_w⁴ dt)^¼, m/s^1.75 (null without `comfort`).
    pub vdv: Option<f64>,
    /// Maximum transient vibration value: the largest 1 s running RMS of a_w, m/s² (null
    /// without `comfort`, or on a horizon shorter than the window).
    pub mtvv: Option<f64>,
    pub switches: u64,
    pub sliding: u64,
    /// Entries into an end stop's region (null without stops).
    pub stop_hits: Option<u64>,
    /// The largest end-stop force, N: k_stop (travel_peak − stop_gap) where positive.
    pub stop_force_peak: Option<f64>,
    /// Time with the tyre off the road, s, and how many times it left it (null without
    /// lift-off).
    pub contact_loss_time: Option<f64>,
    pub lift_offs: Option<u64>,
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
    #[error("the point needs more than its budget of {probes} probe steps of {delta:.3e} s (set by its fastest mode) to reach its horizon of {duration:.6e} s (stopped at t = {t:.6e} s); shorten [time] duration or soften the stiffest element")]
    Budget {
        probes: u64,
        t: f64,
        delta: f64,
        duration: f64,
    },
    #[error("switching does not progress near t = {0:.6} s: switches accumulate (Zeno) where the engine has no sliding mode for them; a dead band (model.dead_band > 0, on-off) spaces them")]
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
    match crate::step::exact::exact_metrics(job) {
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
