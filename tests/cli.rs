//! Integration tests: the real binary on small sweeps, and the engine against independent
//! answers (the shared reference values, closed forms, energy balance).

use std::path::{Path, PathBuf};

use assert_cmd::Command;
use respmap::model::{default_values, Layout, Param};
use respmap::time::{step_response, Law, Sensor, StepJob, StepMetrics};

fn bin() -> Command {
    Command::cargo_bin("respmap").unwrap()
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn job(layout: &str, law: Law, set: &[(Param, f64)]) -> StepJob {
    let mut values = default_values();
    for &(p, v) in set {
        values[p.index()] = v;
    }
    StepJob {
        layout: Layout::preset(layout).unwrap(),
        values,
        law,
        sensor: Sensor::Suspension,
        height: 0.02,
        duration: 5.0,
    }
}

fn metric(m: &StepMetrics, name: &str) -> f64 {
    match name {
        "zs_peak" => m.zs_peak,
        "zs_peak_time" => m.zs_peak_time,
        "zs_overshoot" => m.zs_overshoot,
        "settling_time" => m.settling_time,
        "acc_peak" => m.acc_peak,
        "acc_rms" => m.acc_rms,
        "travel_peak" => m.travel_peak,
        "tyre_force_peak" => m.tyre_force_peak,
        "tyre_force_rms" => m.tyre_force_rms,
        other => panic!("unknown metric {other}"),
    }
}

fn reference() -> serde_json::Value {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/reference/step.json");
    let text = std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    serde_json::from_str(&text).unwrap()
}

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
    assert!((isd1000.zs_peak - isd500.zs_peak).abs() < 0.01 * isd500.zs_peak);
}

const SMALL: &str = r#"
name = "small"
[model]
layout = "shen-isd"
[control]
law = "on-off"
[time]
duration = 2.0
[sweep]
b = { start = 0.0, stop = 600.0, steps = 4 }
k2 = [5000.0, 20000.0]
"#;

#[test]
fn results_do_not_depend_on_the_thread_count() {
    let dir = tempfile::tempdir().unwrap();
    let spec = write(dir.path(), "s.toml", SMALL);
    let mut bytes = vec![];
    for t in ["1", "2", "3"] {
        let out = dir.path().join(format!("o{t}"));
        bin()
            .args([
                "run",
                spec.to_str().unwrap(),
                "--quiet",
                "--threads",
                t,
                "--out",
            ])
            .arg(&out)
            .assert()
            .success();
        bytes.push(std::fs::read(out.join("small/time.parquet")).unwrap());
    }
    assert!(bytes[0] == bytes[1] && bytes[1] == bytes[2]);
    // Nothing but the map in the folder: the temporary file was renamed.
    let names: Vec<_> = std::fs::read_dir(dir.path().join("o1/small"))
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names, vec![std::ffi::OsString::from("time.parquet")]);
}

#[test]
fn bad_input_names_the_key_exits_2_and_writes_nothing() {
    let cases: &[(&str, &str)] = &[
        ("name = \"x\"\nbogus = 1\n[time]\n", "bogus"),
        ("name = \"x\"\n[model]\nm_s = -1.0\n[time]\n", "model.m_s"),
        ("name = \"x\"\n[model]\nm_u = 0.0\n[time]\n", "model.m_u"),
        ("name = \"x\"\n[model]\nk1 = -5.0\n[time]\n", "model.k1"),
        ("name = \"x\"\n[model]\nb = nan\n[time]\n", "model.b"),
        ("name = \"x\"\n[model]\nc = inf\n[time]\n", "model.c"),
        ("name = \"x\"\n[model]\nc_min = 2000.0\n[time]\n", "c_min/c_max"),
        ("name = \"x\"\n[time]\n[sweep]\nb = { start = 0.0, stop = 1.0, steps = 0 }\n", "sweep.b: steps must be at least 1"),
        ("name = \"x\"\n[time]\n[sweep]\nb = []\n", "sweep.b"),
        ("name = \"x\"\n[time]\n[sweep]\nk2 = { start = 0.0, stop = 1e5, steps = 3, spacing = \"log\" }\n", "sweep.k2"),
        ("name = \"x\"\n[time]\nduration = 0.0\n", "time.duration"),
        ("name = \"x\"\n[model]\nlayout = \"macpherson\"\n[time]\n", "model.layout"),
        ("name = \"x\"\n[control]\nlaw = \"skyhook-ish\"\n[time]\n", "control.law"),
        ("name = \"x\"\n[control]\nsensor = \"gyro\"\n[time]\n", "control.sensor"),
        ("name = \"x\"\n[road]\nkind = \"bump\"\n[time]\n", "road.kind"),
        ("name = \"../up\"\n[time]\n", "name"),
        ("name = \"x\"\n[time]\n[sweep]\nwheelbase = [1.0]\n", "sweep.wheelbase"),
        ("name = \"x\"\n[time]\n[sweep]\nb = { start = 0.0, stop = 1.0, steps = 10001 }\nk2 = { start = 1.0, stop = 2.0, steps = 10001 }\n", "--max-points"),
        ("name = \"x\"\n", "time"),
    ];
    for (text, key) in cases {
        let dir = tempfile::tempdir().unwrap();
        let spec = write(dir.path(), "bad.toml", text);
        let out = dir.path().join("out");
        let a = bin()
            .args(["run", spec.to_str().unwrap(), "--out"])
            .arg(&out)
            .assert()
            .code(2);
        let err = String::from_utf8(a.get_output().stderr.clone()).unwrap();
        assert!(
            err.contains(key),
            "spec {text:?}: stderr {err:?} does not name {key:?}"
        );
        assert_eq!(err.trim().lines().count(), 1, "one-line error: {err:?}");
        assert!(!out.exists(), "spec {text:?} wrote output");
    }
}

#[test]
fn unreadable_spec_and_unwritable_out_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let a = bin()
        .args(["run", "/nonexistent/spec.toml"])
        .assert()
        .code(2);
    assert!(String::from_utf8_lossy(&a.get_output().stderr).contains("/nonexistent/spec.toml"));
    let spec = write(dir.path(), "s.toml", SMALL);
    let blocker = write(dir.path(), "file", "not a folder");
    let a = bin()
        .args(["run", spec.to_str().unwrap(), "--quiet", "--out"])
        .arg(&blocker)
        .assert()
        .code(2);
    assert!(String::from_utf8_lossy(&a.get_output().stderr).contains("--out"));
}

#[test]
fn failed_physics_is_a_status_row_not_a_crash() {
    // b = 0 and k2 = 0 with a passive c = 0 leave the inerter node floating.
    let dir = tempfile::tempdir().unwrap();
    let spec = write(
        dir.path(),
        "s.toml",
        "name = \"f\"\n[model]\nb = 0.0\nc = 0.0\n[time]\n[sweep]\nk2 = [0.0, 1000.0]\n",
    );
    let out = dir.path().join("o");
    bin()
        .args(["run", spec.to_str().unwrap(), "--quiet", "--out"])
        .arg(&out)
        .assert()
        .success();
    assert!(out.join("f/time.parquet").exists());
}

#[test]
fn plan_text_is_stable() {
    let dir = tempfile::tempdir().unwrap();
    let spec = write(dir.path(), "s.toml", SMALL);
    let a = bin()
        .args(["plan", spec.to_str().unwrap()])
        .assert()
        .success();
    insta::assert_snapshot!(String::from_utf8(a.get_output().stdout.clone()).unwrap());
}

#[test]
fn simulate_writes_csv_and_parquet_histories() {
    let dir = tempfile::tempdir().unwrap();
    let spec = write(dir.path(), "s.toml", SMALL);
    let csv = dir.path().join("h.csv");
    bin()
        .args([
            "simulate",
            spec.to_str().unwrap(),
            "--set",
            "b=500",
            "--dt-out",
            "0.01",
            "--out",
        ])
        .arg(&csv)
        .assert()
        .success();
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next().unwrap(),
        "t,z_r,z_s,z_u,z_b,v_s,v_u,v_b,a_s,travel,tyre_force,c_active"
    );
    assert_eq!(lines.count(), 201);
    let pq = dir.path().join("h.parquet");
    bin()
        .args(["simulate", spec.to_str().unwrap(), "--out"])
        .arg(&pq)
        .assert()
        .success();
    assert!(std::fs::metadata(&pq).unwrap().len() > 1000);
    bin()
        .args(["simulate", spec.to_str().unwrap(), "--set", "wheelbase=2"])
        .assert()
        .code(2);
}
