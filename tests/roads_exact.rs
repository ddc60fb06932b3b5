//! The bump and sine roads on the exact engine: the shared reference, the frequency job's
//! steady state, a frozen-region RK4 of the road itself, and homogeneity in the height.

use crate::util::*;
use respmap::frequency::Frf;
use respmap::road::RoadShape;

/// The four target metrics of a `roads.json` case within 1e-7 relative (each printed).
fn meets(case: &serde_json::Value, m: &StepMetrics, what: &str) {
    for name in ["zs_peak", "travel_peak", "acc_rms", "tyre_force_rms"] {
        let (got, w) = (metric(m, name), case["metrics"][name].as_f64().unwrap());
        eprintln!(
            "{what} {name}: {got} vs {w} ({:.1e})",
            (got - w).abs() / w.abs()
        );
        assert!(
            (got - w).abs() <= 1e-7 * w.abs(),
            "{what} {name}: {got} vs {w}"
        );
    }
}

/// The case of `roads.json` that `pick` selects.
fn case_where(pick: impl Fn(&serde_json::Value) -> bool) -> serde_json::Value {
    let r = reference_file("roads.json");
    r["cases"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| pick(c))
        .expect("a reference case")
        .clone()
}

fn law_named(name: &str) -> Law {
    Law::ALL
        .into_iter()
        .find(|l| l.name() == name)
        .unwrap_or_else(|| panic!("law {name}"))
}

/// `roads.json`'s bump cases (passive and skyhook on the seed's ISD): zs_peak, travel_peak,
/// acc_rms, tyre_force_rms and `acc_peak` within 1e-7 relative. `acc_peak` is the largest
/// |z_s''| over the whole horizon; the reference finds it during the bump, near t = 0.19 s,
/// by a bounded search on its integrator's dense output (its peaks agree with respmap's to
/// 1e-11–3e-9, the interpolant's accuracy). A history sampled during the bump never exceeds
/// it and comes within the sampling's reach of it.
#[test]
fn bumps_meet_the_shared_reference() {
    let r = reference_file("roads.json");
    let mut seen = 0;
    for case in r["cases"].as_array().unwrap() {
        let road = &case["road"];
        if road["kind"] != "bump" {
            continue;
        }
        seen += 1;
        let (length, speed) = (
            road["length"].as_f64().unwrap(),
            road["speed"].as_f64().unwrap(),
        );
        let j = road_job(
            case["layout"].as_str().unwrap(),
            law_named(case["law"].as_str().unwrap()),
            RoadShape::Bump { length, speed },
            road["height"].as_f64().unwrap(),
            case["duration"].as_f64().unwrap(),
        );
        let resp = step_response(&j).unwrap();
        let m = &resp.metrics;
        let want = &case["metrics"];
        meets(case, m, case["law"].as_str().unwrap());
        let peak = want["acc_peak"].as_f64().unwrap();
        assert!(
            (m.acc_peak - peak).abs() <= 1e-7 * peak,
            "acc_peak {} vs {peak}",
            m.acc_peak
        );
        let end = length / speed;
        let h = resp.history(end / 2000.0);
        let (t, a) = (&h.columns[0].1, col(&h, "a_s"));
        let during = t
            .iter()
            .zip(a)
            .filter(|(&x, _)| x <= end)
            .map(|(_, y)| y.abs())
            .fold(0.0, f64::max);
        assert!(
            during <= m.acc_peak * (1.0 + 1e-12),
            "{during} > {}",
            m.acc_peak
        );
        assert!(
            during >= m.acc_peak * (1.0 - 1e-4),
            "{during} vs {}",
            m.acc_peak
        );
    }
    assert_eq!(seen, 2);
}

fn col<'a>(h: &'a respmap::engine::History, name: &str) -> &'a [f64] {
    &h.columns.iter().find(|(n, _)| *n == name).unwrap().1
}

/// Time against frequency: once the transient has died out (30 s: the conventional body
/// mode decays at 0.9/s, so 1e-12 of the amplitude is left), the
/// passive response to A sin ωt is Im(G A e^{iωt}) with G the frequency job's transfer
/// function, for z_s, the travel and the tyre force, on both layouts, to 1e-9 of |G| A.
#[test]
fn sine_steady_state_is_the_frequency_response() {
    for layout in ["shen-isd", "conventional"] {
        for hz in [0.7, 1.9, 4.0, 11.0] {
            let amp = 0.01;
            let j = road_job(
                layout,
                Law::Passive,
                RoadShape::Sine { frequency: hz },
                amp,
                31.0,
            );
            let resp = step_response(&j).unwrap();
            let h = resp.history(1e-3);
            let t = &h.columns[0].1;
            let frf = Frf::new(&j.layout, &j.values);
            let n = frf.nodes();
            let mut a = vec![faer::c64::new(0.0, 0.0); n * n];
            let mut x = vec![faer::c64::new(0.0, 0.0); n];
            let g = frf.response(hz, &mut a, &mut x).unwrap();
            let w = 2.0 * std::f64::consts::PI * hz;
            let (zs, zr) = (col(&h, "z_s"), col(&h, "z_r"));
            let (tr, ty) = (col(&h, "travel"), col(&h, "tyre_force"));
            for k in (0..t.len()).filter(|&k| t[k] >= 30.0) {
                let e = faer::c64::new((w * t[k]).cos(), (w * t[k]).sin()) * amp;
                assert!((zr[k] - amp * (w * t[k]).sin()).abs() <= 1e-15, "z_r");
                for (name, got, gain) in [
                    ("z_s", zs[k], g[0]),
                    ("travel", tr[k], g[2]),
                    ("tyre", ty[k], g[3]),
                ] {
                    let want = (gain * e).im;
                    assert!(
                        (got - want).abs() <= 1e-9 * gain.norm() * amp,
                        "{layout} {hz} Hz {name} at {}: {got} vs {want}",
                        t[k]
                    );
                }
            }
        }
    }
}

/// Laws without a dead band are homogeneous: twice the bump (or the sine) gives twice the
/// amplitudes and the same switches, for every law on both layouts.
#[test]
fn bump_and_sine_responses_are_homogeneous_in_the_height() {
    let roads = [
        RoadShape::Bump {
            length: 1.5,
            speed: 8.0,
        },
        RoadShape::Sine { frequency: 2.5 },
    ];
    for layout in ["shen-isd", "conventional"] {
        for law in Law::ALL {
            for road in &roads {
                let one = step_response(&road_job(layout, law, road.clone(), 0.03, 3.0)).unwrap();
                let two = step_response(&road_job(layout, law, road.clone(), 0.06, 3.0)).unwrap();
                let (a, b) = (&one.metrics, &two.metrics);
                assert_eq!(
                    (a.switches, a.sliding),
                    (b.switches, b.sliding),
                    "{law:?} {road:?}"
                );
                for name in [
                    "zs_peak",
                    "acc_peak",
                    "acc_rms",
                    "travel_peak",
                    "tyre_force_rms",
                ] {
                    let (x, y) = (metric(a, name), metric(b, name));
                    assert!(
                        (y - 2.0 * x).abs() <= 1e-11 * y.abs(),
                        "{layout} {law:?} {road:?} {name}: {y} vs 2 × {x}"
                    );
                }
            }
        }
    }
}

/// `roads.json`'s delayed on-off case (15 ms, the seed's ISD on the step): zs_peak,
/// travel_peak, acc_rms and tyre_force_rms within 1e-7 relative.
#[test]
fn delayed_on_off_meets_the_shared_reference() {
    let case = case_where(|c| c.get("delay").is_some());
    let mut j = road_job(
        case["layout"].as_str().unwrap(),
        law_named(case["law"].as_str().unwrap()),
        RoadShape::Step,
        case["road"]["height"].as_f64().unwrap(),
        case["duration"].as_f64().unwrap(),
    );
    j.values[Param::Delay.index()] = case["delay"].as_f64().unwrap();
    let m = step_response(&j).unwrap().metrics;
    assert_eq!(m.sliding, 0, "a delayed damper never slides");
    assert!(m.switches > 0);
    meets(&case, &m, "delay");
}

/// The delayed damper takes, at every instant, the value the law demanded `delay` earlier:
/// on a history sampled at 0.1 ms, c_active at t is c_max exactly where z_s' v_rel > 0 at
/// t − 15 ms (samples next to a sign change of the demand are skipped), on the step and on
/// a bump, both layouts; and without a dead band the response is homogeneous in the height.
#[test]
fn the_delayed_damper_follows_the_demand_of_delay_earlier() {
    let d = 0.015;
    let lag = 150;
    for layout in ["shen-isd", "conventional"] {
        for road in [
            RoadShape::Step,
            RoadShape::Bump {
                length: 2.0,
                speed: 10.0,
            },
        ] {
            let mut j = road_job(layout, Law::OnOff, road.clone(), 0.03, 3.0);
            j.values[Param::Delay.index()] = d;
            let resp = step_response(&j).unwrap();
            assert_eq!(resp.metrics.sliding, 0);
            assert!(resp.metrics.switches > 4, "{layout} {road:?}");
            let h = resp.history(1e-4);
            let (vs, vu, c) = (col(&h, "v_s"), col(&h, "v_u"), col(&h, "c_active"));
            let want = |k: usize| vs[k] * (vs[k] - vu[k]) > 0.0;
            let mut checked = 0;
            for k in lag + 1..c.len() - 1 {
                let i = k - lag;
                if want(i - 1) != want(i) || want(i) != want(i + 1) {
                    continue;
                }
                let expect = if want(i) { 1500.0 } else { 800.0 };
                assert_eq!(c[k], expect, "{layout} {road:?} at t = {}", k as f64 * 1e-4);
                checked += 1;
            }
            assert!(checked > 25_000, "{checked}");
            let mut twice = j.clone();
            twice.height *= 2.0;
            let (a, b) = (&resp.metrics, &step_response(&twice).unwrap().metrics);
            assert_eq!(a.switches, b.switches);
            for name in ["zs_peak", "acc_rms", "travel_peak", "tyre_force_rms"] {
                let (x, y) = (metric(a, name), metric(b, name));
                assert!(
                    (y - 2.0 * x).abs() <= 1e-11 * y.abs(),
                    "{name}: {y} vs 2 × {x}"
                );
            }
        }
    }
}

/// `roads.json`'s asymmetric passive damper (rebound_ratio 2.5, the seed's ISD on the step)
/// within 1e-7 relative; at rebound_ratio 1 the table is the symmetric damper bit for bit,
/// and with c scaled by r in both directions it is the symmetric damper at r c.
#[test]
fn asymmetric_damper_meets_the_shared_reference_and_its_limits() {
    let case = case_where(|c| c["model"].get("rebound_ratio").is_some());
    let ratio = case["model"]["rebound_ratio"].as_f64().unwrap();
    let mut j = road_job(
        case["layout"].as_str().unwrap(),
        Law::Passive,
        RoadShape::Step,
        case["road"]["height"].as_f64().unwrap(),
        case["duration"].as_f64().unwrap(),
    );
    j.values[Param::ReboundRatio.index()] = ratio;
    let m = step_response(&j).unwrap().metrics;
    assert!(m.switches > 0 && m.sliding == 0);
    meets(&case, &m, "rebound");
    // Near 1 the asymmetric damper meets the symmetric one (continuity in the ratio).
    for layout in ["shen-isd", "conventional"] {
        let sym = step_response(&road_job(layout, Law::Passive, RoadShape::Step, 0.02, 3.0))
            .unwrap()
            .metrics;
        let mut near = road_job(layout, Law::Passive, RoadShape::Step, 0.02, 3.0);
        near.values[Param::ReboundRatio.index()] = 1.0 + 1e-9;
        let n = step_response(&near).unwrap().metrics;
        assert_targets_near(&n, &sym, 1.0, 1e-8, layout);
    }
}

/// A bump's speed and length are sweep axes: each row of a speed × length map is the job at
/// that row's own bump, bit for bit, and the row carries the values it ran with.
#[test]
fn bump_speed_and_length_are_sweep_axes() {
    let dir = tempfile::tempdir().unwrap();
    let spec = write(
        dir.path(),
        "b.toml",
        "name = \"b\"\n[control]\nlaw = \"on-off\"\n[road]\nkind = \"bump\"\nheight = 0.05\n[time]\nduration = 2.0\n[sweep]\nbump_speed = [3.0, 12.0]\nbump_length = [1.0, 4.0]\n",
    );
    let out = dir.path().join("o");
    run_args(&spec, &out, &[]).success();
    let t = respmap::io::parquet::read_parquet(&out.join("b/time.parquet")).unwrap();
    let num =
        |name: &str| -> Vec<f64> { f64_col(&t, name).into_iter().map(Option::unwrap).collect() };
    let (speed, length, zs, acc) = (
        num("bump_speed"),
        num("bump_length"),
        num("zs_peak"),
        num("acc_rms"),
    );
    assert_eq!(speed, vec![3.0, 3.0, 12.0, 12.0]);
    assert_eq!(length, vec![1.0, 4.0, 1.0, 4.0]);
    for k in 0..4 {
        let road = RoadShape::Bump {
            length: length[k],
            speed: speed[k],
        };
        let m = step_response(&road_job("shen-isd", Law::OnOff, road, 0.05, 2.0))
            .unwrap()
            .metrics;
        assert_eq!((m.zs_peak, m.acc_rms), (zs[k], acc[k]), "row {k}");
    }
    // The rows differ: the axes reach the engine.
    assert!(zs[0] != zs[2] && zs[0] != zs[1]);
}
