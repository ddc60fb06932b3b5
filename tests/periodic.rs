//! The periodic frequency job: the steady states of the laws under a sine road, against the
//! linear job (passive), homogeneity in the amplitude, the shared reference (groundhook), an
//! independent RK4 run to steady state, and the monodromy against finite differences.

#[allow(unused_imports)]
use crate::util::*;

use respmap::engine::PeriodMap;
use respmap::frequency::periodic::{at_frequency, periodic_response, steady_state};
use respmap::frequency::{frequency_response, FreqGrid};

fn sine_job(layout: &str, law: Law, set: &[(Param, f64)], amplitude: f64) -> StepJob {
    let mut j = job(layout, law, set);
    j.height = amplitude;
    j.road = respmap::road::RoadShape::Sine { frequency: 1.0 };
    j
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

#[test]
fn passive_periodic_gains_equal_the_linear_job() {
    use std::f64::consts::PI;
    // The last point's monodromy at 3.47 Hz is one the small eigensolver does not converge
    // on (faer's then says whether it attracts).
    for (layout, b, k2, points) in [
        ("shen-isd", 220.0, 1e4, 25),
        ("shen-isd", 500.0, 1e4, 25),
        ("conventional", 0.0, 1e4, 25),
        ("shen-isd", 700.0, 13335.214321633235, 60),
    ] {
        let j = sine_job(
            layout,
            Law::Passive,
            &[(Param::B, b), (Param::K2, k2)],
            0.01,
        );
        let grid = FreqGrid::new(0.5, 20.0, points, true, true);
        let (pm, pc) = periodic_response(&j, &grid, true).unwrap();
        let (lm, lc) =
            frequency_response(&j.layout, &j.values, &grid, true, &mut Default::default()).unwrap();
        let (pc, lc) = (pc.unwrap(), lc.unwrap());
        let mut worst: f64 = 0.0;
        for o in 0..4 {
            for i in 0..grid.hz.len() {
                let (g, want) = (pc.gain[o][i], lc.gain[o][i]);
                worst = worst.max(rel(g, want));
                let dphi = (pc.phase[o][i] - lc.phase[o][i] + PI).rem_euclid(2.0 * PI) - PI;
                assert!(
                    dphi.abs() <= 1e-9,
                    "{layout} output {o} at {} Hz: phase",
                    grid.hz[i]
                );
                // A linear response is a pure sine: half its peak-to-peak is its amplitude.
                let p2p = pc.p2p.as_ref().unwrap()[o][i];
                assert!(
                    rel(p2p, want) <= 1e-9,
                    "{layout} output {o}: p2p {p2p} vs {want}"
                );
            }
            assert!(rel(pm.peak[o], lm.peak[o]) <= 1e-9, "{layout} peak {o}");
            assert!(
                rel(pm.band_rms[o], lm.band_rms[o]) <= 1e-9,
                "{layout} band rms {o}"
            );
        }
        assert!(pc.periodic.unwrap().iter().all(|p| *p));
        assert_eq!(pm.non_periodic, Some(0));
        eprintln!("{layout} b = {b}, k2 = {k2}: worst gain error {worst:.2e}");
        assert!(worst <= 1e-9);
    }
}

#[test]
fn groundhook_matches_the_shared_periodic_reference() {
    let r = reference_file("periodic.json");
    for case in r["cases"].as_array().unwrap() {
        assert_eq!(case["law"], "groundhook");
        let amplitude = case["amplitude"].as_f64().unwrap();
        let j = sine_job(
            case["layout"].as_str().unwrap(),
            Law::Groundhook,
            &[],
            amplitude,
        );
        let n = case["points"].as_u64().unwrap() as usize;
        let f = |k: &str| case[k].as_f64().unwrap();
        let grid = FreqGrid::new(f("f_min"), f("f_max"), n, true, true);
        let (_, c) = periodic_response(&j, &grid, true).unwrap();
        let c = c.unwrap();
        let mut worst: f64 = 0.0;
        for (i, want) in case["curves"].as_array().unwrap().iter().enumerate() {
            assert!(rel(grid.hz[i], want["freq"].as_f64().unwrap()) < 1e-12);
            assert_eq!(
                c.periodic.as_ref().unwrap()[i],
                want["periodic"].as_bool().unwrap()
            );
            for (o, name) in ["zs", "acc", "travel", "tyre"].iter().enumerate() {
                let e = rel(c.gain[o][i], want[*name].as_f64().unwrap());
                worst = worst.max(e);
                assert!(
                    e <= 1e-6,
                    "{name} at {} Hz: {} vs {}",
                    grid.hz[i],
                    c.gain[o][i],
                    want[*name]
                );
            }
        }
        eprintln!("groundhook against periodic.json: worst {worst:.2e}");
    }
}

#[test]
fn gains_of_the_homogeneous_laws_do_not_depend_on_the_amplitude() {
    let grid = FreqGrid::new(0.5, 20.0, 30, true, true);
    for law in [Law::OnOff, Law::Skyhook, Law::Groundhook] {
        let run = |a: f64| periodic_response(&sine_job("shen-isd", law, &[], a), &grid, true);
        let (m1, c1) = run(0.01).unwrap();
        let (m2, c2) = run(0.037).unwrap();
        let (c1, c2) = (c1.unwrap(), c2.unwrap());
        let (p1, p2) = (c1.periodic.unwrap(), c2.periodic.unwrap());
        assert_eq!(p1, p2, "{law:?}: the periodic flags");
        assert_eq!(m1.non_periodic, m2.non_periodic);
        let mut worst: f64 = 0.0;
        for i in (0..grid.hz.len()).filter(|&i| p1[i]) {
            for o in 0..4 {
                worst = worst.max(rel(c2.gain[o][i], c1.gain[o][i]));
                worst = worst.max(rel(
                    c2.p2p.as_ref().unwrap()[o][i],
                    c1.p2p.as_ref().unwrap()[o][i],
                ));
            }
        }
        eprintln!(
            "{law:?}: 1 cm against 3.7 cm, worst {worst:.2e}, {} non-periodic",
            m1.non_periodic.unwrap()
        );
        assert!(worst <= 1e-9, "{law:?}: {worst}");
    }
}

/// The seed ISD written out from the brief's equations (states z_s, z_u, z_b, v_s, v_u,
/// v_b) with the on-off or skyhook law on the branch damper, independent of respmap's model.
fn isd_rhs(
    law: Law,
    set: &[(Param, f64)],
    amplitude: f64,
    omega: f64,
) -> impl Fn(&[f64], f64, &mut [f64]) {
    let mut v = default_values();
    for &(q, x) in set {
        v[q.index()] = x;
    }
    let p = |q: Param| v[q.index()];
    let (ms, mu, kt, k1, k2, b) = (
        p(Param::Ms),
        p(Param::Mu),
        p(Param::Kt),
        p(Param::K1),
        p(Param::K2),
        p(Param::B),
    );
    let (cmin, cmax, csky) = (p(Param::CMin), p(Param::CMax), p(Param::CSky));
    move |x: &[f64], t: f64, d: &mut [f64]| {
        let (zs, zu, zb, vs, vu, vb) = (x[0], x[1], x[2], x[3], x[4], x[5]);
        let zr = amplitude * (omega * t).sin();
        let vd = vs - vb;
        let c = match law {
            Law::OnOff if vs * (vs - vu) > 0.0 => cmax,
            Law::Skyhook if vs * vd > 0.0 => (csky * vs / vd).clamp(cmin, cmax),
            _ => cmin,
        };
        let f = k2 * (zs - zb) + c * vd;
        let a_s = (-k1 * (zs - zu) - f) / ms;
        let a_u = (-kt * (zu - zr) + k1 * (zs - zu) + f) / mu;
        d.copy_from_slice(&[vs, vu, vb, a_s, a_u, a_u + f / b]);
    }
}

/// RK4 at `steps` per period from rest for `periods`, then the last period's z_s first
/// harmonic over A (trapezoid: exact for a periodic sum of harmonics) and how much the
/// state moved over it, relative to its largest component.
fn rk4_steady(law: Law, set: &[(Param, f64)], hz: f64, periods: usize, steps: usize) -> (f64, f64) {
    let (a, w) = (0.01, 2.0 * std::f64::consts::PI * hz);
    let f = isd_rhs(law, set, a, w);
    let dt = 1.0 / hz / steps as f64;
    let mut x = vec![0.0; 6];
    let mut start = x.clone();
    let (mut re, mut im) = (0.0, 0.0);
    for k in 0..periods * steps {
        let t = k as f64 * dt;
        if k == (periods - 1) * steps {
            start = x.clone();
        }
        if k >= (periods - 1) * steps {
            re += x[0] * (w * t).cos();
            im += x[0] * (w * t).sin();
        }
        x = rk4_step(&x, t, dt, &f);
    }
    let size = x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let moved = x
        .iter()
        .zip(&start)
        .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()))
        / size;
    let gain = 2.0 / steps as f64 * (re * re + im * im).sqrt() / a;
    (gain, moved)
}

#[test]
fn steady_states_match_an_independent_rk4_run_to_steady_state() {
    // 40 s from rest (the transients have decayed: skyhook's RK4 period change is below
    // 1e-9), then one period. Skyhook's field is continuous: RK4 at 4 000 steps a period agrees within 1e-7. On-off's jumps make
    // RK4 first order, and on its slides RK4 chatters (a relay, not the Filippov motion):
    // its error falls about 4× per 4× steps (2.4e-5, 5.4e-6 at 1.2 Hz) down to the chatter's
    // floor (~2e-6 at 4 Hz), within 1e-5 at 64 000 steps a period.
    for (law, hz) in [
        (Law::Skyhook, 1.0),
        (Law::Skyhook, 5.0),
        (Law::OnOff, 1.2),
        (Law::OnOff, 4.0),
    ] {
        let j = at_frequency(&sine_job("shen-isd", law, &[], 0.01), hz);
        let s = steady_state(&j, None, None).unwrap();
        assert!(s.periodic, "{law:?} at {hz} Hz");
        let periods = (40.0 * hz) as usize;
        let runs: &[usize] = match law {
            Law::OnOff => &[16_000, 64_000],
            _ => &[4_000],
        };
        let errs: Vec<f64> = runs
            .iter()
            .map(|&steps| {
                let (gain, moved) = rk4_steady(law, &[], hz, periods, steps);
                // (On-off's RK4 chatters on the slides: its period change is that chatter.)
                let settled = if law == Law::OnOff { 1e-3 } else { 1e-9 };
                assert!(
                    moved < settled,
                    "{law:?} at {hz} Hz: RK4 still moves {moved}"
                );
                rel(s.gain[0], gain)
            })
            .collect();
        let shown: Vec<String> = errs.iter().map(|e| format!("{e:.1e}")).collect();
        eprintln!(
            "{law:?} at {hz} Hz: gain {} against RK4 at {runs:?} steps a period: {shown:?}",
            s.gain[0]
        );
        let last = *errs.last().unwrap();
        match law {
            Law::OnOff => assert!(last <= 1e-5, "{errs:?}"),
            _ => assert!(last <= 1e-7, "{errs:?}"),
        }
    }
}

#[test]
fn motion_that_does_not_repeat_is_flagged_and_rk4_agrees() {
    // The seed's on-off ISD at 12.5 Hz: Newton's orbit repels (its monodromy has a pair
    // outside the unit circle) and the motion from rest wanders; the independent RK4 run
    // does not settle either.
    let hz = 12.5;
    let j = at_frequency(&sine_job("shen-isd", Law::OnOff, &[], 0.01), hz);
    let s = steady_state(&j, None, None).unwrap();
    assert!(!s.periodic);
    assert!(
        s.residual > 1e-6,
        "the settled motion's change over a period {}",
        s.residual
    );
    let (_, moved) = rk4_steady(Law::OnOff, &[], hz, (40.0 * hz) as usize, 2000);
    eprintln!(
        "on-off at {hz} Hz: flagged, period change {:.1e}; RK4 {moved:.1e}",
        s.residual
    );
    assert!(moved > 1e-3, "RK4 settles ({moved})");
}

#[test]
fn monodromy_matches_finite_differences_of_the_period_map() {
    // Across switches (on-off's z_s' = 0 with its jump of the field), slides and clipping.
    for (law, hz) in [(Law::OnOff, 2.0), (Law::OnOff, 12.5), (Law::Skyhook, 1.5)] {
        let j = at_frequency(&sine_job("shen-isd", law, &[], 0.01), hz);
        let s = steady_state(&j, None, None).unwrap();
        let mut map = PeriodMap::new(&j);
        let run = map.run(Some(&s.x), 1).unwrap();
        let n = run.end.len();
        let mut worst: f64 = 0.0;
        for col in 0..n {
            let h = 1e-6 * run.range[col];
            let (mut up, mut down) = (s.x.clone(), s.x.clone());
            up[col] += h;
            down[col] -= h;
            let (eu, ed) = (
                map.run(Some(&up), 1).unwrap().end,
                map.run(Some(&down), 1).unwrap().end,
            );
            for i in 0..n {
                let fd = (eu[i] - ed[i]) / (2.0 * h);
                let scale = run.range[i] / run.range[col];
                worst = worst.max((fd - run.monodromy[i * n + col]).abs() / scale.max(1e-300));
            }
        }
        eprintln!(
            "{law:?} at {hz} Hz: monodromy against central differences, worst {worst:.1e} (scaled)"
        );
        assert!(worst < 1e-5, "{law:?} at {hz} Hz: {worst}");
    }
}

const LAWS: &str = include_str!("specs/periodic-small.toml");

#[test]
fn the_periodic_files_have_their_schema_and_the_same_bytes_on_any_thread_count() {
    let dir = tempfile::tempdir().unwrap();
    let spec = write(dir.path(), "p.toml", LAWS);
    let mut bytes = vec![];
    for t in ["1", "2"] {
        let out = dir.path().join(format!("o{t}"));
        run_args(&spec, &out, &["--threads", t]).success();
        let read = |f: &str| std::fs::read(out.join("periodic-small").join(f)).unwrap();
        bytes.push((read("frequency.parquet"), read("frequency_curves.parquet")));
    }
    assert!(bytes[0] == bytes[1]);
    let out = dir.path().join("o1/periodic-small");
    let mut text = String::new();
    for f in ["frequency.parquet", "frequency_curves.parquet"] {
        let t = respmap::io::parquet::read_parquet(&out.join(f)).unwrap();
        text.push_str(&format!("{f}:\n"));
        for c in &t.columns {
            let kind = format!("{:?}", c.data);
            let kind = kind.split('(').next().unwrap();
            text.push_str(&format!(
                "  {} {kind}{}\n",
                c.name,
                if c.nullable { " null" } else { "" }
            ));
        }
    }
    insta::assert_snapshot!(text);
    let m = respmap::io::parquet::read_parquet(&out.join("frequency.parquet")).unwrap();
    assert!(str_col(&m, "status").iter().all(|s| s == "ok"));
    // Passive rows: nothing non-periodic; the on-off ISD has its high-frequency band flagged.
    let np = i64_col(&m, "non_periodic");
    let laws = str_col(&m, "law");
    for (law, n) in laws.iter().zip(&np) {
        if law == "passive" {
            assert_eq!(*n, Some(0));
        }
    }
    assert!(laws
        .iter()
        .zip(&np)
        .any(|(l, n)| l == "on-off" && n.unwrap() > 0));
}

#[test]
fn skyhook_cases_without_an_attracting_orbit_are_flagged() {
    // The seed ISD with skyhook (c_sky = 2500) under a 1 cm sine: no attracting period-1
    // orbit near 3.16 Hz, flagged.
    let sky = sine_job("shen-isd", Law::Skyhook, &[], 0.01);
    let flagged: Vec<f64> = [2.6, 2.8, 3.0, 3.16]
        .into_iter()
        .filter(|&hz| {
            !steady_state(&at_frequency(&sky, hz), None, None)
                .unwrap()
                .periodic
        })
        .collect();
    eprintln!("skyhook c_sky 2500: flagged at {flagged:?} Hz");
    assert!(!flagged.is_empty());
    // c_min 300, c_max 3000, c_sky 4000 above 3 Hz: shooting finds a period-1 orbit to
    // 1e-15 in six periods, but it repels (a monodromy pair of modulus 1.23 at 3.5 Hz), and
    // the motion from rest wanders without settling (z_s's gain over single periods from
    // 0.1 to 1.2 over 3 000 periods): flagged. The independent RK4 of the same equations
    // does not settle either.
    let set = [
        (Param::CMin, 300.0),
        (Param::CMax, 3000.0),
        (Param::CSky, 4000.0),
    ];
    let slow = sine_job("shen-isd", Law::Skyhook, &set, 0.01);
    for hz in [3.5, 5.0] {
        let s = steady_state(&at_frequency(&slow, hz), None, None).unwrap();
        let (_, moved) = rk4_steady(Law::Skyhook, &set, hz, 300, 2000);
        eprintln!("c_min 300, c_max 3000, c_sky 4000 at {hz} Hz: periodic {}, its settled motion's period change {:.1e}; RK4's after 300 periods {moved:.1e}", s.periodic, s.residual);
        assert!(!s.periodic && s.residual > 1e-3 && moved > 1e-3);
    }
}

#[test]
fn stops_that_never_touch_change_nothing_and_stops_that_do_are_felt() {
    let base = sine_job("shen-isd", Law::OnOff, &[], 0.02);
    let with_stops = |gap: f64| {
        let mut j = base.clone();
        j.struts.stops = true;
        j.values[Param::StopGap.index()] = gap;
        j.values[Param::KStop.index()] = 2e5;
        j
    };
    for hz in [1.5, 4.0] {
        let free = steady_state(&at_frequency(&base, hz), None, None).unwrap();
        let far = steady_state(&at_frequency(&with_stops(1.0), hz), None, None).unwrap();
        for o in 0..4 {
            assert!(
                rel(far.gain[o], free.gain[o]) <= 1e-12,
                "{hz} Hz output {o}"
            );
        }
        // A gap inside the free motion's travel: the stops take part and the gains move.
        let travel = free.p2p[2] * 0.02;
        let hit = steady_state(&at_frequency(&with_stops(0.5 * travel), hz), None, None).unwrap();
        eprintln!(
            "stops at half the travel ({:.1} mm) at {hz} Hz: travel gain {} → {} (periodic {})",
            0.5e3 * travel,
            free.gain[2],
            hit.gain[2],
            hit.periodic
        );
        assert!(hit.periodic && hit.p2p[2] < free.p2p[2]);
    }
}
