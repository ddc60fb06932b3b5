//! The time job's two integrators on the same network.

use crate::control::{Law, Sensor};
use crate::engine::{exact_metrics, StepJob, DEFAULT_DT};
use crate::model::{default_values, Layout, Param};
use crate::road::RoadShape;

/// The series inerter–damper on the step: skyhook with a closed band (c_min = c_max = c)
/// is the passive damper at c, so RK4 at the default step meets the exact path to 1e-8
/// on zs_peak, acc_rms, travel_peak and tyre_force_rms.
#[test]
fn rk4_meets_the_exact_path_on_the_series_inerter() {
    let mut values = default_values();
    values[Param::B.index()] = 220.0;
    values[Param::K2.index()] = 1e4;
    values[Param::C.index()] = 944.0;
    values[Param::CMin.index()] = 944.0;
    values[Param::CMax.index()] = 944.0;
    let job = StepJob {
        layout: Layout::preset("series-inerter").expect("preset"),
        values,
        law: Law::Passive,
        sensor: Sensor::Suspension,
        height: 0.02,
        road: RoadShape::Step,
        duration: 5.0,
        struts: Default::default(),
        comfort: false,
        record_from: 0.0,
        dt: DEFAULT_DT,
        stations: true,
    };
    let exact = exact_metrics(&job).expect("runs");
    let sky = StepJob {
        law: Law::Skyhook,
        ..job
    };
    let rk = super::rk4::metrics(&super::rk4::integrate(&sky, sky.dt).expect("runs"));
    for (name, x, y) in [
        ("zs_peak", rk.zs_peak, exact.zs_peak),
        ("acc_rms", rk.acc_rms, exact.acc_rms),
        ("travel_peak", rk.travel_peak, exact.travel_peak),
        ("tyre_force_rms", rk.tyre_force_rms, exact.tyre_force_rms),
    ] {
        assert!(
            (x - y).abs() <= 1e-8 * y.abs(),
            "{name}: RK4 {x} against exact {y}"
        );
    }
}
