//! The exact engine against its limits, RK4 and its own probe grid.

use super::mode::{Kind, VM, VP};
use super::phase::phase;
use super::segment::Seg;
use super::sim::March;
use super::system::Sim;
use super::tracker::Tracker;
use super::*;
use crate::control::{Law, Sensor};
use crate::model::{Layout, Param};
use crate::numerics::dot;
use crate::numerics::roots::{hermite_range, reach_time};

pub(super) fn seed_on_off(b: f64, k2: f64) -> StepJob {
    let mut values = crate::model::default_values();
    values[Param::B.index()] = b;
    values[Param::K2.index()] = k2;
    StepJob {
        layout: Layout::preset("shen-isd").expect("preset"),
        values,
        law: Law::OnOff,
        sensor: Sensor::Suspension,
        height: 0.02,
        road: crate::road::RoadShape::Step,
        duration: 5.0,
        struts: Default::default(),
        comfort: false,
        record_from: 0.0,
        dt: super::job::DEFAULT_DT,
        stations: true,
    }
}

/// A gap of a few rounding units that opens now (a factor just past its zero, moving
/// away) closes again after the curvature turns it back, ≈ 2 |rate| / m2; the root in the
/// cancelling form read it as never (the stride then skipped two turns of z_s' on a
/// dead-band point).
#[test]
fn reach_time_of_a_tiny_opening_gap_is_finite() {
    let (toward, m2) = (-0.025_537_510_667_707_67, 0.379_551_325_704_314_66);
    for room in [1.084e-19, 1e-300, 1e-12] {
        let t = reach_time(room, toward, 0.038_716, m2);
        let turn_back = 2.0 * toward.abs() / m2;
        assert!(t.is_finite() && t >= turn_back, "room {room}: {t}");
        assert!(
            t <= turn_back * (1.0 + 1e-6),
            "room {room}: {t} vs {turn_back}"
        );
    }
}

/// `reach_time` is a lower bound: a damped two-mode signal whose rate and curvature stay
/// under the bounds given never closes the gap before it (dense sampling), and the
/// bound is not trivially small (at least a tenth of the true time here).
#[test]
fn reach_time_never_passes_the_true_crossing() {
    for &(a1, w1, s1, a2, w2, s2, phase) in &[
        (1.0, 7.0, 1.2, 0.05, 70.0, 9.0, 0.3),
        (0.4, 10.0, 0.5, 0.3, 60.0, 15.0, 2.0),
        (1.0, 6.0, 2.0, 0.0, 1.0, 1.0, -1.0),
    ] {
        let f = |t: f64| {
            a1 * (-s1 * t).exp() * (w1 * t + phase).sin() + a2 * (-s2 * t).exp() * (w2 * t).cos()
        };
        let df = |t: f64| (f(t + 1e-7) - f(t - 1e-7)) / 2e-7;
        // Bounds of |f'| and |f''| for t ≥ 0 as the engine forms them (|w| |λ|^p).
        let l1 = (s1 * s1 + w1 * w1).sqrt();
        let l2 = (s2 * s2 + w2 * w2).sqrt();
        let m1 = a1 * l1 + a2 * l2;
        let m2 = a1 * l1 * l1 + a2 * l2 * l2;
        for &level in &[-0.5, 0.0, 0.3] {
            let (f0, d0) = (f(0.0), df(0.0));
            if (f0 - level).abs() < 1e-3 {
                continue;
            }
            let side = (f0 - level).signum();
            let room = (f0 - level).abs();
            let bound = reach_time(room, -side * d0, m1, m2);
            let first = (1..200_000)
                .map(|k| k as f64 * 1e-5)
                .find(|&t| (f(t) - level) * side <= 0.0)
                .unwrap_or(f64::INFINITY);
            assert!(
                bound <= first,
                "level {level}: bound {bound} > crossing {first}"
            );
            if first.is_finite() {
                assert!(
                    bound >= 0.1 * first,
                    "level {level}: bound {bound} vs {first}"
                );
            }
        }
    }
}

#[test]
fn hermite_range_bounds_a_dense_sampling_of_the_cubic() {
    for &(f0, f1, d0, d1) in &[
        (1.0, 1.0, -3.0, 3.0),
        (-0.2, 0.5, 0.1, -4.0),
        (0.0, 0.0, 1.0, 1.0),
        (2.0, -1.0, -3.0, -3.0),
    ] {
        let a = 2.0 * f0 + d0 - 2.0 * f1 + d1;
        let b = -3.0 * f0 - 2.0 * d0 + 3.0 * f1 - d1;
        let (lo, hi) = hermite_range(f0, f1, d0, d1);
        let (mut slo, mut shi) = (f64::INFINITY, f64::NEG_INFINITY);
        for i in 0..=10_000 {
            let t = i as f64 / 10_000.0;
            let v = ((a * t + b) * t + d0) * t + f0;
            slo = slo.min(v);
            shi = shi.max(v);
        }
        assert!(
            lo <= slo + 1e-15 && (lo - slo).abs() < 1e-7,
            "{lo} vs {slo}"
        );
        assert!(
            hi >= shi - 1e-15 && (hi - shi).abs() < 1e-7,
            "{hi} vs {shi}"
        );
    }
}

/// The series inerter–damper between its limits: at b = 0 the branch carries no force
/// (the conventional suspension with c = 0, to rounding); with a huge b the inerter is
/// rigid and the damper acts between the masses (the conventional suspension with c);
/// and on-off switches on the damper's own stroke there (the RK4 cross-check of the same
/// network is `time::tests`).
#[test]
fn series_inerter_meets_its_limits() {
    let job = |layout: &str, law: Law, b: f64, c: f64| {
        let mut j = seed_on_off(b, 1e4);
        j.layout = Layout::preset(layout).expect("preset");
        j.law = law;
        j.values[Param::C.index()] = c;
        j
    };
    let m = |j: &StepJob| step_response(j).expect("runs").metrics;
    let free = m(&job("series-inerter", Law::Passive, 0.0, 944.0));
    close(
        &free,
        &m(&job("conventional", Law::Passive, 220.0, 0.0)),
        1e-12,
    );
    let rigid = m(&job("series-inerter", Law::Passive, 1e9, 944.0));
    close(
        &rigid,
        &m(&job("conventional", Law::Passive, 220.0, 944.0)),
        1e-4,
    );
    let exact = m(&job("series-inerter", Law::Passive, 220.0, 944.0));
    // The on-off law switches on the damper's own stroke, a velocity row here.
    let mut on = job("series-inerter", Law::OnOff, 220.0, 944.0);
    on.sensor = Sensor::Damper;
    let on = m(&on);
    assert!(on.switches > 0 && on.zs_peak < exact.zs_peak, "{on:?}");
}

/// zs_peak, acc_rms, travel_peak and tyre_force_rms of `a` within `tol` relative of `b`.
fn close(a: &StepMetrics, b: &StepMetrics, tol: f64) {
    for (x, y) in [
        (a.zs_peak, b.zs_peak),
        (a.acc_rms, b.acc_rms),
        (a.travel_peak, b.travel_peak),
        (a.tyre_force_rms, b.tyre_force_rms),
    ] {
        assert!((x - y).abs() <= tol * y.abs(), "{x} vs {y} (tol {tol})");
    }
}

fn on_off(layout: &str, dead_band: f64) -> StepJob {
    let mut job = seed_on_off(220.0, 1e4);
    job.layout = Layout::preset(layout).expect("preset");
    job.values[Param::DeadBand.index()] = dead_band;
    job
}

/// The dead band's limits: a vanishing band is the on-off law (metrics within 1e-6,
/// settling within 1e-4 s), a band wider than any relative velocity is the passive
/// damper at c_min (to rounding), and a band in between switches less.
#[test]
fn dead_band_reaches_the_on_off_and_passive_limits() {
    for layout in ["shen-isd", "conventional"] {
        let base = step_response(&on_off(layout, 0.0)).expect("runs").metrics;
        let tiny = step_response(&on_off(layout, 1e-9)).expect("runs").metrics;
        close(&tiny, &base, 1e-6);
        assert!((tiny.settling_time - base.settling_time).abs() <= 1e-4);
        let wide = step_response(&on_off(layout, 10.0)).expect("runs").metrics;
        let mut passive = on_off(layout, 0.0);
        passive.law = Law::Passive;
        passive.values[Param::C.index()] = passive.values[Param::CMin.index()];
        let p = step_response(&passive).expect("runs").metrics;
        assert_eq!(wide.switches, 0);
        close(&wide, &p, 1e-12);
        assert!((wide.settling_time - p.settling_time).abs() <= 1e-12);
        let banded = step_response(&on_off(layout, 0.01)).expect("runs").metrics;
        assert!(banded.switches < base.switches, "{layout}: {banded:?}");
    }
}

/// Sliding on a band edge holds |v_rel| = v₀ exactly (the Taylor form of a mode whose
/// travel grows linearly), and the switch decisions do not depend on the probe grid.
#[test]
fn dead_band_edges_slide_and_do_not_depend_on_the_probe_grid() {
    let job = on_off("conventional", 0.01);
    let r = step_response(&job).expect("runs");
    let sim = &r.sims[0];
    let vel = &sim.fdefs[VP].row;
    let mut edge = 0;
    for seg in r.segments.iter().filter(|s| {
        matches!(sim.mode(s.mode).kind, Kind::Slide { factor, .. } if factor == VP || factor == VM)
    }) {
        edge += 1;
        let md = sim.mode(seg.mode);
        let closed = Seg::new(md, &seg.x0, sim.delta, &[super::mode::ACC, super::mode::TY]);
        let mut x = vec![0.0; sim.nx];
        for k in 0..=8 {
            closed.state(md, seg.len * k as f64 / 8.0, &mut x);
            let v = dot(vel, &x);
            assert!((v.abs() - 0.01).abs() <= 1e-9, "t = {}: v_rel {v}", seg.t0);
        }
    }
    assert!(edge > 0, "no slide on a band edge");
    let base = with_probe_scale(&job, 1.0);
    for scale in [0.37, 0.61] {
        let m = with_probe_scale(&job, scale);
        assert_eq!((m.switches, m.sliding), (base.switches, base.sliding));
        assert!((m.acc_rms - base.acc_rms).abs() <= 1e-10 * base.acc_rms);
    }
}

fn with_probe_scale(job: &StepJob, scale: f64) -> StepMetrics {
    let ph = phase(job, 0).expect("a job has a phase");
    let mut sim = Sim::new(job, &ph, Default::default()).expect("builds");
    sim.delta *= scale;
    let mut m = March::new(
        vec![0.0; sim.nx],
        Tracker::new(job.height, job.height),
        false,
    );
    sim.start(&mut m).expect("starts");
    sim.march(&mut m, job.duration, 0).expect("runs");
    m.tr.finish(job.duration, &mut m.metrics);
    m.metrics
}

/// Switch decisions must not depend on where the probes fall: these points have a
/// switching factor that grazes zero for a few ms (a dip through zero and back inside
/// one probe cell), found by the turn of its slope, not by luck of the grid.
#[test]
fn switching_does_not_depend_on_the_probe_grid() {
    for (b, k2) in [
        (220.0, 1e4),
        (306.666_666_666_666_63, 29_935.772_947),
        (517.142_857_142_857_1, 35_938.136_638),
        (913.333_333_333_333_4, 55_722.647_955),
    ] {
        let job = seed_on_off(b, k2);
        let base = with_probe_scale(&job, 1.0);
        for scale in [0.37, 0.61] {
            let m = with_probe_scale(&job, scale);
            assert_eq!(
                (m.switches, m.sliding),
                (base.switches, base.sliding),
                "b={b} k2={k2} scale={scale}"
            );
            for (x, y) in [
                (m.zs_peak, base.zs_peak),
                (m.acc_rms, base.acc_rms),
                (m.tyre_force_rms, base.tyre_force_rms),
                (m.settling_time, base.settling_time),
            ] {
                assert!(
                    (x - y).abs() <= 1e-10 * y.abs(),
                    "b={b} k2={k2}: {x} vs {y}"
                );
            }
        }
    }
}

/// A mode on a linear piece of road in the modal form (the network block around the ramp's
/// moving particular solution) against the same mode in the Taylor form of the augmented
/// system: two closed forms that share nothing but the matrices. Every functional's value
/// and rate, the state, and the integrals of squares agree (the seed ISD, c_min and c_max,
/// from a state in motion on a sloped piece).
#[test]
fn a_ramp_mode_in_modal_form_meets_its_taylor_form() {
    let p =
        crate::road::profile::ProfileRoad::new(vec![0.0, 1.0, 3.0], vec![0.0, 0.05, -0.02], 10.0)
            .expect("a profile");
    let mut job = seed_on_off(220.0, 1e4);
    job.height = p.scale();
    job.road = crate::road::RoadShape::Profile(std::sync::Arc::new(p));
    job.duration = 1.0;
    let ph = phase(&job, 1).expect("the second piece");
    let sim = Sim::new(&job, &ph, Default::default()).expect("builds");
    let n = sim.nx;
    // A state in motion (m, m/s) with the road at 3 cm rising at 0.5 m/s... falling here.
    let mut x: Vec<f64> = (0..n).map(|i| 0.004 * ((i * 7 % 5) as f64 - 2.0)).collect();
    x[n - 2] = 0.03;
    x[n - 1] = -0.35;
    for m in 0..2 {
        let md = sim.mode(mode::ModeId(m));
        assert!(
            matches!(md.repr, mode::Repr::Modal { ramp: Some(_), .. }),
            "mode {m} is modal on the ramp"
        );
        let taylor = mode::Mode::new(
            md.a.clone(),
            md.g.clone(),
            vec![f64::NAN; n],
            Kind::Fixed,
            md.fdefs.clone(),
            md.c_fixed,
            md.events.clone(),
            false,
        );
        assert!(matches!(taylor.repr, mode::Repr::Taylor { .. }));
        let (a, b) = (
            Seg::new(md, &x, sim.delta, &[super::mode::ACC, super::mode::TY]),
            Seg::new(&taylor, &x, sim.delta, &[super::mode::ACC, super::mode::TY]),
        );
        let taus = [0.0, 1e-4, 3e-3, 0.02, 0.1, 0.3];
        for f in (0..md.nf).map(super::mode::Fx) {
            let scale = taus
                .iter()
                .map(|&t| b.eval(&taylor, f, t).0.abs())
                .fold(1e-300, f64::max);
            let rate_scale = taus
                .iter()
                .map(|&t| b.eval(&taylor, f, t).1.abs())
                .fold(1e-300, f64::max);
            for &t in &taus {
                let (va, ra) = a.eval(md, f, t);
                let (vb, rb) = b.eval(&taylor, f, t);
                assert!(
                    (va - vb).abs() <= 1e-11 * scale,
                    "mode {m} f {f:?} τ {t}: {va} vs {vb}"
                );
                assert!(
                    (ra - rb).abs() <= 1e-10 * rate_scale,
                    "mode {m} f {f:?}' τ {t}: {ra} vs {rb}"
                );
            }
        }
        let (mut xa, mut xb) = (vec![0.0; n], vec![0.0; n]);
        a.state(md, 0.1, &mut xa);
        b.state(&taylor, 0.1, &mut xb);
        for i in 0..n {
            assert!(
                (xa[i] - xb[i]).abs() <= 1e-12 * (1.0 + xb[i].abs()),
                "state {i}"
            );
        }
        let (mut ta, mut tb) = (Tracker::new(0.0, 0.05), Tracker::new(0.0, 0.05));
        ta.integrate(md, &a, 0.3, None, &[super::mode::ACC, super::mode::TY]);
        tb.integrate(&taylor, &b, 0.3, None, &[super::mode::ACC, super::mode::TY]);
        for (p, q) in ta.ints.iter().zip(&tb.ints) {
            assert!((p - q).abs() <= 1e-11 * q.abs(), "∫y²: {p} vs {q}");
        }
    }
}

/// A job on the first seconds of an ISO 8608 class C realisation at 20 m/s, with the Wk
/// filter and a record after `record_from`, as the random-road time job runs it.
fn random_road_job(law: Law, b: f64, k2: f64, seconds: f64) -> StepJob {
    use crate::road::random::realisation;
    let (speed, record_from) = (20.0, 1.0);
    let road = crate::road::RandomRoad {
        gd_n0: crate::road::class_gd("C").expect("class C"),
        speed,
    };
    let p = realisation(&road, 1, 0, seconds * speed, 0.02, record_from * speed);
    let mut job = seed_on_off(b, k2);
    job.law = law;
    job.height = p.scale();
    job.road = crate::road::RoadShape::Profile(std::sync::Arc::new(p));
    job.duration = seconds;
    job.record_from = record_from;
    job.comfort = true;
    job
}

/// Station stepping gives the segment engine's RMS values on a random road (passive, on-off
/// with its slides, skyhook's targets), to 1e-9, and does step most of the pieces.
#[test]
fn station_stepping_meets_the_segment_engine_on_a_random_road() {
    for law in [Law::Passive, Law::OnOff, Law::Skyhook] {
        for (b, k2) in [(220.0, 1e4), (800.0, 6e4)] {
            let job = random_road_job(law, b, k2, 8.0);
            let fast = run::run_phases(&job, false, None).expect("runs");
            let stepped: u64 = fast.sims.iter().map(|s| s.stations.stepped()).sum();
            let pieces = (8.0 / (0.02 / 20.0)) as u64;
            assert!(
                stepped > pieces / 2,
                "{law:?}: {stepped} of {pieces} pieces stepped"
            );
            let mut slow_job = job.clone();
            slow_job.stations = false;
            let slow = exact_metrics(&slow_job).expect("runs");
            let (f, s) = (&fast.metrics, &slow);
            for (name, a, e) in [
                ("acc_rms", f.acc_rms, s.acc_rms),
                ("travel_rms", f.travel_rms, s.travel_rms),
                ("tyre_force_rms", f.tyre_force_rms, s.tyre_force_rms),
                ("acc_wk_rms", f.acc_wk_rms.unwrap(), s.acc_wk_rms.unwrap()),
            ] {
                assert!(
                    (a - e).abs() <= 1e-9 * e.abs(),
                    "{law:?} b {b} k2 {k2}: {name} {a} against the segment engine's {e}"
                );
            }
        }
    }
}

/// One piece's transition and Gramians (Taylor series, scaling and squaring, on the
/// balanced matrix) against the segment engine's closed forms of the same mode (modal,
/// around the ramp's moving particular solution): the state at the piece's end and the
/// integrals of every square, for the c_min and c_max modes with the Wk filter's states.
#[test]
fn a_station_is_the_segments_closed_form() {
    let p = crate::road::profile::ProfileRoad::new(
        vec![0.0, 0.02, 0.04],
        vec![0.0, 0.004, -0.002],
        20.0,
    )
    .expect("a profile");
    let mut job = seed_on_off(500.0, 3e4);
    job.height = p.scale();
    job.road = crate::road::RoadShape::Profile(std::sync::Arc::new(p));
    job.duration = 0.002;
    job.comfort = true;
    let ph = phase(&job, 1).expect("the second piece");
    let sim = Sim::new(&job, &ph, Default::default()).expect("builds");
    let (n, h) = (sim.nx, 0.001);
    // A state in motion with the road at 4 mm falling at 0.3 m/s.
    let mut x: Vec<f64> = (0..n).map(|i| 0.003 * ((i * 7 % 5) as f64 - 2.0)).collect();
    x[n - 2] = 0.004;
    x[n - 1] = -0.3;
    for mode in [mode::ModeId::MIN, mode::ModeId::MAX] {
        let md = sim.mode(mode);
        let (y, ints) = stations::one_piece(md, h, &sim.squares, &x);
        let seg = Seg::new(md, &x, sim.delta, &sim.squares);
        let mut want = vec![0.0; n];
        seg.end_state(md, h, None, &mut want);
        let size = want.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        for i in 0..n {
            assert!(
                (y[i] - want[i]).abs() <= 1e-12 * size,
                "mode {mode:?} state {i}: {} against {}",
                y[i],
                want[i]
            );
        }
        let mut tr = Tracker::new(0.0, job.height);
        tr.integrate(md, &seg, h, None, &sim.squares);
        for (k, (got, e)) in ints.iter().zip(&tr.ints).enumerate() {
            assert!(
                (got - e).abs() <= 1e-10 * e.abs(),
                "mode {mode:?} square {k}: {got} against {e}"
            );
        }
        assert_eq!(ints.len(), tr.ints.len().max(4));
    }
}
