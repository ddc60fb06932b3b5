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
    /// Step a record's uniform pieces by their exact transitions where no event can fall
    /// in them (the engine's station stepping). True in every job the plan makes; false
    /// runs every piece on the segment engine, the cross-check of the tests.
    pub stations: bool,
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

impl StepMetrics {
    /// The value of metric `name` (a name of [`crate::columns::TIME_METRICS`], counts as
    /// f64), None where the job does not carry it; panics on a name outside the table.
    pub fn get(&self, name: &str) -> Option<f64> {
        let count = |n: u64| n as f64;
        match name {
            "zs_peak" => Some(self.zs_peak),
            "zs_peak_time" => Some(self.zs_peak_time),
            "zs_overshoot" => Some(self.zs_overshoot),
            "settling_time" => Some(self.settling_time),
            "acc_peak" => Some(self.acc_peak),
            "acc_rms" => Some(self.acc_rms),
            "travel_peak" => Some(self.travel_peak),
            "travel_rms" => Some(self.travel_rms),
            "tyre_force_peak" => Some(self.tyre_force_peak),
            "tyre_force_rms" => Some(self.tyre_force_rms),
            "switches" => Some(count(self.switches)),
            "sliding" => Some(count(self.sliding)),
            "stop_hits" => self.stop_hits.map(count),
            "stop_force_peak" => self.stop_force_peak,
            "contact_loss_time" => self.contact_loss_time,
            "lift_offs" => self.lift_offs.map(count),
            "acc_wk_rms" => self.acc_wk_rms,
            "vdv" => self.vdv,
            "mtvv" => self.mtvv,
            "crest_factor" => self.crest_factor,
            other => panic!("{other} is not a time metric"),
        }
    }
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

#[cfg(test)]
mod tests {
    use super::StepMetrics;
    use crate::columns::{Carried, TIME_METRICS};

    /// Every metric of the table is a field of the job's metrics, each field is named once,
    /// and a metric is null exactly where the table says the job may not carry it.
    #[test]
    fn the_metric_table_names_every_field_once() {
        let all = StepMetrics {
            zs_peak: 1.0,
            zs_peak_time: 2.0,
            zs_overshoot: 3.0,
            settling_time: 4.0,
            acc_peak: 5.0,
            acc_rms: 6.0,
            travel_peak: 7.0,
            travel_rms: 8.0,
            tyre_force_peak: 9.0,
            tyre_force_rms: 10.0,
            switches: 11,
            sliding: 12,
            stop_hits: Some(13),
            stop_force_peak: Some(14.0),
            contact_loss_time: Some(15.0),
            lift_offs: Some(16),
            acc_wk_rms: Some(17.0),
            crest_factor: Some(20.0),
            vdv: Some(18.0),
            mtvv: Some(19.0),
        };
        let mut seen: Vec<f64> = TIME_METRICS
            .iter()
            .map(|m| all.get(m.name).expect("carried"))
            .collect();
        seen.sort_by(f64::total_cmp);
        assert_eq!(seen, (1..=20).map(f64::from).collect::<Vec<_>>());
        let bare = StepMetrics::default();
        for m in TIME_METRICS {
            assert_eq!(
                bare.get(m.name).is_some(),
                m.carried == Carried::Always,
                "{}",
                m.name
            );
        }
    }
}
