//! The engine against independent answers: the shared reference, closed forms, energy balance, the b = 0 limit, dense sampling.

#[allow(unused_imports)]
use crate::util::*;

#[test]
fn every_reference_case_is_within_tolerance() {
    let r = reference();
    let defaults = &r["defaults"];
    let mut worst: std::collections::BTreeMap<String, f64> = Default::default();
    for case in r["cases"].as_array().unwrap() {
        let mc = &case["model_and_control"];
        let law = Law::from_name(mc["law"].as_str().unwrap()).unwrap();
        let mut set = vec![];
        for p in Param::ALL {
            let v = mc.get(p.name()).or_else(|| defaults.get(p.name()));
            if let Some(v) = v.and_then(|v| v.as_f64()) {
                set.push((p, v));
            }
        }
        let mut j = job(mc["layout"].as_str().unwrap(), law, &set);
        j.height = mc["height"].as_f64().unwrap();
        j.duration = mc["duration"].as_f64().unwrap();
        if let Some(s) = mc.get("sensor").and_then(|s| s.as_str()) {
            j.sensor = Sensor::from_name(s).unwrap();
        }
        let got = step_response(&j).unwrap().metrics;
        for (name, want) in case["metrics"].as_object().unwrap() {
            let want = want.as_f64().unwrap();
            let g = metric(&got, name);
            let dev = if name == "settling_time" {
                let abs = (g - want).abs();
                assert!(abs < 1e-4, "{mc}: {name} {g} vs {want}");
                abs
            } else {
                let rel = (g - want).abs() / want.abs();
                assert!(rel < 1e-6, "{mc}: {name} {g} vs {want} (rel {rel:.2e})");
                rel
            };
            let w = worst.entry(name.clone()).or_insert(0.0);
            *w = w.max(dev);
        }
        let sliding = case["sliding_episodes"].as_u64().unwrap();
        assert_eq!(got.sliding, sliding, "{mc}: sliding episodes");
    }
    // `cargo test --release every_reference -- --nocapture` prints the worst deviations.
    for (name, dev) in &worst {
        let unit = if name == "settling_time" {
            " s (absolute)"
        } else {
            " (relative)"
        };
        eprintln!("worst {name}: {dev:.2e}{unit}");
    }
}

#[test]
fn undamped_conventional_follows_the_two_mode_closed_form() {
    // c = 0: z(t) = h (1 − Σ_k a_k cos ω_k t), modes of K φ = ω² M φ for the 2-DOF car.
    let (ms, mu, k1, kt, h) = (350.0f64, 50.0f64, 42_000.0f64, 200_000.0f64, 0.02f64);
    let j = job("conventional", Law::Passive, &[(Param::C, 0.0)]);
    let resp = step_response(&j).unwrap();
    let hist = resp.history(0.01);
    let col = |n: &str| &hist.columns.iter().find(|c| c.0 == n).unwrap().1;
    // ω⁴ ms mu − ω² (ms (k1 + kt) + mu k1) + k1 kt = 0
    let (a, b, c) = (ms * mu, -(ms * (k1 + kt) + mu * k1), k1 * kt);
    let disc = (b * b - 4.0 * a * c).sqrt();
    let w2 = [(-b - disc) / (2.0 * a), (-b + disc) / (2.0 * a)];
    // mode shapes (zs, zu) = (k1, k1 − ms ω²)·…; initial deviation from equilibrium (−h, −h).
    let shapes: Vec<(f64, f64)> = w2.iter().map(|w| (k1, k1 - ms * w)).collect();
    // Solve −h (1, 1) = q1 φ1 + q2 φ2.
    let det = shapes[0].0 * shapes[1].1 - shapes[1].0 * shapes[0].1;
    let q1 = (-h * shapes[1].1 + h * shapes[1].0) / det;
    let q2 = (-h * shapes[0].0 + h * shapes[0].1) / det;
    for (k, &t) in col("t").iter().enumerate() {
        let want = h
            + q1 * shapes[0].0 * (w2[0].sqrt() * t).cos()
            + q2 * shapes[1].0 * (w2[1].sqrt() * t).cos();
        assert!(
            (col("z_s")[k] - want).abs() < 1e-12,
            "t={t}: {} vs {want}",
            col("z_s")[k]
        );
    }
}

#[test]
fn undamped_isd_conserves_energy() {
    let j = job("shen-isd", Law::Passive, &[(Param::C, 0.0)]);
    let resp = step_response(&j).unwrap();
    let hist = resp.history(0.005);
    let col = |n: &str| &hist.columns.iter().find(|c| c.0 == n).unwrap().1;
    let (ms, mu, kt, k1, k2, b) = (350.0, 50.0, 200_000.0, 42_000.0, 10_000.0, 220.0);
    let e0 = 0.5 * kt * 0.02f64.powi(2);
    for k in 0..col("t").len() {
        let (zs, zu, zb) = (col("z_s")[k], col("z_u")[k], col("z_b")[k]);
        let (vs, vu, vb) = (col("v_s")[k], col("v_u")[k], col("v_b")[k]);
        let e = 0.5 * ms * vs * vs
            + 0.5 * mu * vu * vu
            + 0.5 * b * (vb - vu).powi(2)
            + 0.5 * k1 * (zs - zu).powi(2)
            + 0.5 * k2 * (zs - zb).powi(2)
            + 0.5 * kt * (zu - 0.02).powi(2);
        assert!(
            (e - e0).abs() < 1e-10 * e0,
            "t={}: energy {e} vs {e0}",
            col("t")[k]
        );
    }
}

#[test]
fn zero_inertance_branch_carries_no_force() {
    // b = 0: the ISD reduces to k1 alone between the masses, whatever c, c_min, c_max do.
    let conv = step_response(&job("conventional", Law::Passive, &[(Param::C, 0.0)]))
        .unwrap()
        .metrics;
    for law in [Law::Passive, Law::OnOff] {
        let m = step_response(&job("shen-isd", law, &[(Param::B, 0.0)]))
            .unwrap()
            .metrics;
        for name in [
            "zs_peak",
            "zs_peak_time",
            "acc_peak",
            "acc_rms",
            "travel_peak",
            "tyre_force_rms",
        ] {
            let (a, b) = (metric(&m, name), metric(&conv, name));
            assert!(
                a.is_finite() && (a - b).abs() <= 1e-9 * b.abs(),
                "{law:?} {name}: {a} vs {b}"
            );
        }
    }
}

#[test]
fn refined_peaks_bound_a_dense_sampling_from_above() {
    for law in [Law::Passive, Law::OnOff] {
        let resp = step_response(&job("shen-isd", law, &[])).unwrap();
        let m = resp.metrics.clone();
        let hist = resp.history(2e-5);
        let col = |n: &str| hist.columns.iter().find(|c| c.0 == n).unwrap().1.clone();
        let dense = |n: &str, abs: bool| {
            col(n)
                .iter()
                .map(|v| if abs { v.abs() } else { *v })
                .fold(f64::MIN, f64::max)
        };
        for (name, got, abs) in [
            ("z_s", m.zs_peak, false),
            ("a_s", m.acc_peak, true),
            ("travel", m.travel_peak, true),
            ("tyre_force", m.tyre_force_peak, true),
        ] {
            let d = dense(name, abs);
            assert!(
                d <= got * (1.0 + 1e-12),
                "{law:?} {name}: sampled {d} above the peak {got}"
            );
            assert!(
                d >= got * (1.0 - 1e-6),
                "{law:?} {name}: sampled {d} far below the peak {got}"
            );
        }
    }
}

#[test]
fn isd_on_off_lowers_the_peak_and_b_500_lowers_it_further() {
    // The seed's qualitative claims on the peak; against the conventional passive baseline.
    let passive = step_response(&job("conventional", Law::Passive, &[]))
        .unwrap()
        .metrics;
    let isd = step_response(&job("shen-isd", Law::OnOff, &[]))
        .unwrap()
        .metrics;
    let isd500 = step_response(&job("shen-isd", Law::OnOff, &[(Param::B, 500.0)]))
        .unwrap()
        .metrics;
    assert!(isd.zs_peak < passive.zs_peak);
    assert!(isd500.zs_peak < isd.zs_peak);
    let isd1000 = step_response(&job("shen-isd", Law::OnOff, &[(Param::B, 1000.0)]))
        .unwrap()
        .metrics;
    // "Larger b changes little": doubling b from 500 kg moves the peak less than the step
    // from 220 to 500 kg did. (The seed's "b = 500 damps faster" is not the ±2 % settling
    // time here: 2.19 s at 500 kg against 1.55 s at 220 kg; docs/validation.md.)
    assert!(
        (isd1000.zs_peak - isd500.zs_peak).abs() < (isd.zs_peak - isd500.zs_peak).abs(),
        "{} {} {}",
        isd.zs_peak,
        isd500.zs_peak,
        isd1000.zs_peak
    );
}

/// Every point runs in bounded time and memory: a horizon of 1e308 s completes for every law
/// (the motion comes to rest at the state's resolution, then the equilibrium holds), a tiny
/// unsprung mass has its static equilibrium, and an undamped suspension over that horizon is a
/// status row naming the horizon, not a hang.
#[test]
fn every_point_runs_in_bounded_work() {
    for layout in ["shen-isd", "conventional"] {
        for law in Law::ALL {
            let mut j = job(layout, law, &[]);
            j.duration = 1e308;
            let m = respmap::time::step_metrics(&j).unwrap_or_else(|e| panic!("{law:?}: {e}"));
            let mut short = job(layout, law, &[]);
            short.duration = 5.0;
            let s = respmap::time::step_metrics(&short).unwrap();
            // The peak comes early, so it is the 5 s one; the RMS over 1e308 s vanishes.
            assert_eq!(m.zs_peak, s.zs_peak, "{law:?} on {layout}");
            assert!(
                m.acc_rms.is_finite() && m.acc_rms < 1e-150,
                "{law:?}: {}",
                m.acc_rms
            );
        }
    }
    let mut tiny = job("conventional", Law::OnOff, &[(Param::Mu, 1e-6)]);
    tiny.duration = 0.01;
    respmap::time::step_metrics(&tiny).expect("a tiny mass has an equilibrium");
    let mut undamped = job("conventional", Law::Passive, &[(Param::C, 0.0)]);
    undamped.duration = 1e308;
    let e = respmap::time::step_metrics(&undamped)
        .unwrap_err()
        .to_string();
    assert!(e.contains("[time] duration"), "{e}");
    // A tyre of 1e12 N/m under 1e-6 kg rings at 1e9 rad/s: too ill-conditioned for the modal
    // form, its Taylor cells count against the same budget, so the point is a status row
    // after a few seconds instead of running for minutes.
    let mut stiff = job(
        "conventional",
        Law::Passive,
        &[(Param::Kt, 1e12), (Param::Mu, 1e-6)],
    );
    stiff.duration = 0.01;
    let e = respmap::time::step_metrics(&stiff).unwrap_err().to_string();
    assert!(
        e.contains("budget") && e.contains("soften the stiffest element"),
        "{e}"
    );
}
