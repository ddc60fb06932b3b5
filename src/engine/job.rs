//! What the engine takes and gives: a time job ([`StepJob`]: layout, values, law, road,
//! horizon, struts), its metrics ([`StepMetrics`]), a sampled history and why a point fails
//! ([`SimError`]). The bottom floor of the engine: every other file reads it.

use crate::control::{Law, Sensor};
use crate::model::{Layout, PhysicsError, Values};
use crate::numerics::ModalError;
use crate::road::RoadShape;

/// The default RK4 step of the continuous laws, s (`[time] dt`; the exact path does not read
/// it). The tests measure what it gives against the exact path (docs/laws.md).
pub const DEFAULT_DT: f64 = 1e-4;

/// The settling band: z_s has settled once it stays within this fraction of the step
/// height around it.
pub const SETTLING_BAND: f64 = 0.02;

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
