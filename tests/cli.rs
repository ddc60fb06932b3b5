//! Integration tests: the real binary on small sweeps, and the engine against independent
//! answers (the shared reference values, closed forms, energy balance).

// Several checks index parallel arrays of outputs; explicit indices read closer to the formulas.
#![allow(clippy::needless_range_loop)]

use std::path::{Path, PathBuf};

use assert_cmd::Command;
use respmap::control::{Law, Sensor};
use respmap::model::{default_values, Layout, Param};
use respmap::step::{step_response, StepJob, StepMetrics};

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
        dt: respmap::step::rk4::DT,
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
        ("name = \"x\"\n[model]\nalpha = 1.5\n[time]\n", "model.alpha: must be between 0 and 1"),
        ("name = \"x\"\n[model]\nc_sky = -1.0\n[time]\n", "model.c_sky"),
        ("name = \"x\"\n[model]\nomega_x = -1.0\n[time]\n", "model.omega_x: must be zero or positive (rad/s)"),
        ("name = \"x\"\n[model]\ndead_band = -0.01\n[time]\n", "model.dead_band: must be zero or positive (m/s)"),
        ("name = \"x\"\n[time]\ndt = 0.0\n", "time.dt: must be a positive step"),
        ("name = \"x\"\n[time]\nduration = 1.0\ndt = 0.5\n", "time.dt: must be a positive step of at most a tenth"),
        ("name = \"x\"\n[road]\nkind = \"iso8608\"\nclass = \"C\"\nspeed = 20.0\n[time]\ndt = 1e-4\n", "time.dt: applies to the continuous laws on the step road"),
        ("name = \"x\"\n[control]\nlaw = \"sky\"\n[time]\n", "control.law"),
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
        ("name = \"x\"\n[frequency]\nf_min = 0.0\n", "frequency.f_min"),
        ("name = \"x\"\n[frequency]\nf_min = 5.0\nf_max = 5.0\n", "frequency.f_max"),
        ("name = \"x\"\n[frequency]\npoints = 1\n", "frequency.points"),
        ("name = \"x\"\n[frequency]\nspacing = \"octave\"\n", "frequency.spacing"),
        ("name = \"x\"\n[frequency]\nf_cut = 3.0\n", "f_cut"),
        ("name = \"x\"\n[rms]\n", "rms"),
        ("name = \"x\"\n[road]\nkind = \"iso8608\"\nclass = \"Z\"\nspeed = 20.0\n[rms]\n", "road.class"),
        ("name = \"x\"\n[road]\nkind = \"iso8608\"\nclass = \"C\"\n[rms]\n", "road.speed"),
        ("name = \"x\"\n[road]\nkind = \"iso8608\"\nclass = \"C\"\ngd_n0 = 1e-4\nspeed = 20.0\n[rms]\n", "road.gd_n0"),
        ("name = \"x\"\n[road]\nkind = \"iso8608\"\ngd_n0 = -1e-4\nspeed = 20.0\n[rms]\n", "road.gd_n0"),
        ("name = \"x\"\n[road]\nkind = \"iso8608\"\nclass = \"C\"\nspeed = 0.0\n[rms]\n", "road.speed"),
        ("name = \"x\"\n[road]\nspeed = 20.0\n[time]\n", "road.speed"),
        ("name = \"x\"\n[road]\nkind = \"iso8608\"\nclass = \"C\"\nspeed = 20.0\nrealisations = 0\n[time]\n", "road.realisations"),
        ("name = \"x\"\n[road]\nkind = \"iso8608\"\nclass = \"C\"\nspeed = 20.0\nseed = 3\n[rms]\n", "road.seed"),
        ("name = \"x\"\n[control]\nlaw = \"on-off\"\nsensor = \"damper\"\n[road]\nkind = \"iso8608\"\nclass = \"C\"\nspeed = 20.0\n[time]\n", "control.sensor"),
        ("name = \"x\"\n[control]\nlaw = \"on-off\"\n[road]\nkind = \"iso8608\"\nclass = \"C\"\nspeed = 20.0\n[rms]\n", "control.law"),
        ("name = \"x\"\n[road]\nkind = \"iso8608\"\nclass = \"C\"\nspeed = 20.0\n[rms]\n[sweep]\nlaw = [\"passive\", \"on-off\"]\n", "sweep.law"),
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

// ---- Frequency domain ----

use respmap::frequency::{frequency_response, FreqGrid, Frf};
use respmap::model::PointModel;

fn gains_direct(layout: &Layout, v: &respmap::model::Values, hz: f64) -> [f64; 4] {
    let frf = Frf::new(layout, v);
    let n = frf.nodes();
    let mut a = vec![faer::c64::new(0.0, 0.0); n * n];
    let mut x = vec![faer::c64::new(0.0, 0.0); n];
    frf.response(hz, &mut a, &mut x).unwrap().map(|z| z.norm())
}

#[test]
fn conventional_frf_matches_the_two_dof_closed_form() {
    use faer::c64;
    let layout = Layout::preset("conventional").unwrap();
    let v = default_values();
    let (ms, mu, kt, k1, c) = (350.0, 50.0, 200e3, 42e3, 944.0);
    let grid = FreqGrid::new(0.1, 30.0, 300, true, true);
    let (_, curves) =
        frequency_response(&layout, &v, &grid, true, &mut Default::default()).unwrap();
    let curves = curves.unwrap();
    for (i, &f) in grid.hz.iter().enumerate() {
        let w = 2.0 * std::f64::consts::PI * f;
        // [[k1 + iωc − ω²ms, −(k1 + iωc)], [−(k1 + iωc), k1 + kt + iωc − ω²mu]] X = [0, kt]
        let s = c64::new(k1, w * c);
        let d00 = s - ms * w * w;
        let d11 = s + kt - mu * w * w;
        let det = d00 * d11 - s * s;
        let xs = s * kt / det;
        let xu = d00 * kt / det;
        let want = [
            xs.norm(),
            w * w * xs.norm(),
            (xs - xu).norm(),
            kt * (xu - 1.0).norm(),
        ];
        for o in 0..4 {
            let got = curves.gain[o][i];
            assert!(
                (got - want[o]).abs() <= 1e-10 * want[o],
                "output {o} at {f} Hz: {got} vs {}",
                want[o]
            );
        }
    }
}

#[test]
fn frf_static_limit_follows_the_road() {
    for layout in ["shen-isd", "conventional"] {
        let layout = Layout::preset(layout).unwrap();
        let g = gains_direct(&layout, &default_values(), 1e-4);
        assert!((g[0] - 1.0).abs() < 1e-6, "zs gain {}", g[0]);
        assert!(g[2] < 1e-6, "travel gain {}", g[2]);
        assert!(g[3] < 1e-3, "tyre gain {}", g[3]);
        let grid = FreqGrid::new(1e-4, 1e-3, 2, false, true);
        let (_, cv) = frequency_response(
            &layout,
            &default_values(),
            &grid,
            true,
            &mut Default::default(),
        )
        .unwrap();
        assert!((cv.unwrap().gain[0][0] - 1.0).abs() < 1e-6);
    }
}

#[test]
fn zero_inertance_branch_vanishes_from_the_frf() {
    let isd = Layout::preset("shen-isd").unwrap();
    let conv = Layout::preset("conventional").unwrap();
    let mut v = default_values();
    v[Param::B.index()] = 0.0;
    let mut vc = default_values();
    vc[Param::C.index()] = 0.0;
    for k in 0..200 {
        let f = 0.1 * 1.03f64.powi(k);
        let (a, b) = (gains_direct(&isd, &v, f), gains_direct(&conv, &vc, f));
        for o in 0..4 {
            assert!(
                (a[o] - b[o]).abs() <= 1e-9 * b[o].max(1e-12),
                "{o} at {f} Hz: {} vs {}",
                a[o],
                b[o]
            );
        }
    }
    // The modal path agrees where the (undamped) system has no resonance in the band.
    let grid = FreqGrid::new(0.1, 1.0, 50, true, true);
    let (_, ca) = frequency_response(&isd, &v, &grid, true, &mut Default::default()).unwrap();
    let (_, cb) = frequency_response(&conv, &vc, &grid, true, &mut Default::default()).unwrap();
    let (ca, cb) = (ca.unwrap(), cb.unwrap());
    for o in 0..4 {
        for i in 0..50 {
            assert!((ca.gain[o][i] - cb.gain[o][i]).abs() <= 1e-9 * cb.gain[o][i].max(1e-12));
        }
    }
    // Inside the band the undamped resonance is a status, not a number.
    let wide = FreqGrid::new(0.1, 30.0, 100, true, false);
    let err = frequency_response(&isd, &v, &wide, false, &mut Default::default()).unwrap_err();
    assert!(err.to_string().contains("undamped"), "{err}");
}

#[test]
fn sine_road_simulation_reaches_the_frf_amplitude() {
    // The time path's state-space model, driven by z_r = sin ωt with classical RK4 until
    // the transient has died out, against the node-level dynamic-stiffness solve.
    let layout = Layout::preset("shen-isd").unwrap();
    let v = default_values();
    let pm = PointModel::new(&layout, &v, &[v[Param::C.index()]]).unwrap();
    let ss = &pm.modes[0];
    let n = ss.a.nrows();
    let a: Vec<f64> = (0..n * n).map(|q| ss.a[(q / n, q % n)]).collect();
    let rhs = |x: &[f64], zr: f64, out: &mut [f64]| {
        for i in 0..n {
            out[i] = (0..n).map(|j| a[i * n + j] * x[j]).sum::<f64>() + ss.g[i] * zr;
        }
    };
    for f in [0.8, 1.7, 8.0] {
        let w = 2.0 * std::f64::consts::PI * f;
        let dt = 2e-4;
        let (t_end, t_meas) = (30.0, 30.0 - 2.0 / f);
        let mut x = vec![0.0; n];
        let (mut k1, mut k2, mut k3, mut k4, mut tmp) = (
            vec![0.0; n],
            vec![0.0; n],
            vec![0.0; n],
            vec![0.0; n],
            vec![0.0; n],
        );
        let mut amp: f64 = 0.0;
        let steps = (t_end / dt) as usize;
        for s in 0..steps {
            let t = s as f64 * dt;
            rhs(&x, (w * t).sin(), &mut k1);
            for i in 0..n {
                tmp[i] = x[i] + 0.5 * dt * k1[i];
            }
            rhs(&tmp, (w * (t + 0.5 * dt)).sin(), &mut k2);
            for i in 0..n {
                tmp[i] = x[i] + 0.5 * dt * k2[i];
            }
            rhs(&tmp, (w * (t + 0.5 * dt)).sin(), &mut k3);
            for i in 0..n {
                tmp[i] = x[i] + dt * k3[i];
            }
            rhs(&tmp, (w * (t + dt)).sin(), &mut k4);
            for i in 0..n {
                x[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
            }
            let tn = t + dt;
            if tn >= t_meas {
                let zs = (0..n).map(|j| ss.pos[(0, j)] * x[j]).sum::<f64>()
                    + ss.pos_u[0] * (w * tn).sin();
                amp = amp.max(zs.abs());
            }
        }
        let want = gains_direct(&layout, &v, f)[0];
        assert!(
            (amp - want).abs() < 2e-4 * want,
            "{f} Hz: simulated {amp} vs FRF {want}"
        );
    }
}

#[test]
fn refined_peaks_match_a_brute_force_dense_grid() {
    let isd = Layout::preset("shen-isd").unwrap();
    let grid = FreqGrid::new(0.1, 30.0, 1000, true, false);
    let seed = default_values();
    // Nothing on a dense global grid beats the seed's refined peaks.
    let (m, _) = frequency_response(&isd, &seed, &grid, false, &mut Default::default()).unwrap();
    for o in 0..4 {
        let global = (0..200_000)
            .map(|k| 0.1 * (300.0f64).powf(k as f64 / 199_999.0))
            .map(|f| gains_direct(&isd, &seed, f)[o])
            .fold(0.0, f64::max);
        assert!(
            global <= m.peak[o] * (1.0 + 1e-12),
            "output {o}: grid {global} beats {}",
            m.peak[o]
        );
    }
    // Around each refined peak, a two-stage dense search (2001 samples over two grid cells,
    // then 2001 over a thousandth of that around the best) comes within 1e-11 of it (the
    // direct solve it samples and the pole-residue form agree to ~1e-12). The
    // points include smooth peaks whose parabola vertex lands on a grid point while the
    // bracket is still wide, and lightly damped ones.
    let mut points = vec![("shen-isd", seed)];
    for (b, k2, c) in [
        (640.952380952381, 66895.48786914139, 944.0),
        (554.2857142857142, 71968.56730011526, 944.0),
        (876.1904761904761, 23178.181806008957, 944.0),
        (244.76190476190476, 28861.4044143009, 944.0),
        (20.0, 10e3, 944.0),
        (220.0, 10e3, 120.0),
        (1000.0, 1e5, 3000.0),
    ] {
        let mut v = default_values();
        v[Param::B.index()] = b;
        v[Param::K2.index()] = k2;
        v[Param::C.index()] = c;
        points.push(("shen-isd", v));
    }
    let mut conv = default_values();
    conv[Param::C.index()] = 300.0;
    points.push(("conventional", conv));
    let ratio = grid.hz[1] / grid.hz[0];
    let mut worst: f64 = 0.0;
    for (name, v) in &points {
        let layout = Layout::preset(name).unwrap();
        let (m, _) = frequency_response(&layout, v, &grid, false, &mut Default::default()).unwrap();
        for o in 0..4 {
            let (peak, at) = (m.peak[o], m.peak_freq[o]);
            let search = |lo: f64, hi: f64| {
                (0..=2000)
                    .map(|k| lo + (hi - lo) * k as f64 / 2000.0)
                    .filter(|f| *f >= 0.1 && *f <= 30.0)
                    .map(|f| (f, gains_direct(&layout, v, f)[o]))
                    .fold((at, 0.0), |a, b| if b.1 > a.1 { b } else { a })
            };
            let (f1, _) = search(at / ratio, at * ratio);
            let span = 1e-3 * at * (ratio - 1.0);
            let (_, local) = search(f1 - span, f1 + span);
            let rel = (peak - local) / peak;
            assert!(
                rel.abs() < 1e-11,
                "{name} b {} k2 {} c {} output {o}: refined {peak} vs dense {local}",
                v[Param::B.index()],
                v[Param::K2.index()],
                v[Param::C.index()]
            );
            worst = worst.max(rel.abs());
        }
    }
    eprintln!("worst peak refinement error against a dense grid: {worst:.2e}");
}

/// Runs `respmap run` on a spec named `name` and lists the files it wrote, sorted.
fn run_and_list(name: &str, spec_text: &str) -> Vec<String> {
    let dir = tempfile::tempdir().unwrap();
    let spec = write(dir.path(), "s.toml", spec_text);
    let out = dir.path().join("out");
    bin()
        .args(["run", spec.to_str().unwrap(), "--quiet", "--out"])
        .arg(&out)
        .assert()
        .success();
    let mut names: Vec<String> = std::fs::read_dir(out.join(name))
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    names.sort();
    names
}

#[test]
fn run_writes_frequency_maps_and_curves() {
    let spec = "name = \"f\"\n[frequency]\npoints = 50\ncurves = true\n[sweep]\nb = [0.0, 220.0]\n";
    assert_eq!(
        run_and_list("f", spec),
        ["frequency.parquet", "frequency_curves.parquet"]
    );
}

use respmap::road::rms::rms_response;
use respmap::road::{RandomRoad, Wk};

fn class_c() -> RandomRoad {
    RandomRoad {
        gd_n0: 256e-6,
        speed: 20.0,
    }
}

#[test]
fn h2_rms_matches_the_conventional_closed_form() {
    // White road velocity of intensity W: var(z_s − z_u) = W (m_s + m_u) / (2c) and
    // var(z_s'') = W (c² k_t + k1² (m_s + m_u)) / (2 c m_s²).
    let layout = Layout::preset("conventional").unwrap();
    let road = class_c();
    let w = road.intensity();
    for c in [300.0, 944.0, 3000.0] {
        let mut v = default_values();
        v[Param::C.index()] = c;
        let (ms, mu, kt, k1) = (350.0, 50.0, 200e3, 42e3);
        let m = rms_response(&layout, &v, &road, &Wk::new()).unwrap();
        let travel = (w * (ms + mu) / (2.0 * c)).sqrt();
        let acc = (w * (c * c * kt + k1 * k1 * (ms + mu)) / (2.0 * c * ms * ms)).sqrt();
        assert!(
            (m.travel_rms - travel).abs() <= 1e-10 * travel,
            "c {c}: {} vs {travel}",
            m.travel_rms
        );
        assert!(
            (m.acc_rms - acc).abs() <= 1e-10 * acc,
            "c {c}: {} vs {acc}",
            m.acc_rms
        );
        let load = (ms + mu) * 9.81;
        assert!((m.tyre_load_ratio - m.tyre_force_rms / load).abs() <= 1e-15);
    }
}

#[test]
fn h2_rms_matches_the_integrated_frf() {
    // σ² = 2W ∫₀^∞ |G(i2πf)|² df with G the response to road velocity (the displacement
    // FRF of the direct solve over iω), trapezoid in ln f over 1e-4 … 1e5 Hz, plus the
    // tyre force's 1/f² tail k_t²/(4π² f) beyond.
    let wk = Wk::new();
    let road = class_c();
    for (name, b, c) in [
        ("shen-isd", 220.0, 944.0),
        ("shen-isd", 600.0, 300.0),
        ("conventional", 0.0, 944.0),
    ] {
        let layout = Layout::preset(name).unwrap();
        let mut v = default_values();
        v[Param::B.index()] = b;
        v[Param::C.index()] = c;
        let m = rms_response(&layout, &v, &road, &wk).unwrap();
        let n = 90_000;
        let (lo, hi) = (1e-4f64, 1e5f64);
        let mut acc = [0.0f64; 4]; // acc, acc_wk, travel, tyre
        let mut prev: Option<[f64; 4]> = None;
        let dl = (hi / lo).ln() / (n - 1) as f64;
        for k in 0..n {
            let f = lo * (dl * k as f64).exp();
            let g = gains_direct(&layout, &v, f);
            let om = 2.0 * std::f64::consts::PI * f;
            let a = g[1] / om;
            let y = [
                a * a,
                (wk.gain(f) * a).powi(2),
                (g[2] / om).powi(2),
                (g[3] / om).powi(2),
            ]
            .map(|x| x * f);
            if let Some(p) = prev {
                for i in 0..4 {
                    acc[i] += 0.5 * (p[i] + y[i]) * dl;
                }
            }
            prev = Some(y);
        }
        let kt = 200e3;
        acc[3] += kt * kt / (4.0 * std::f64::consts::PI.powi(2) * hi);
        let w = road.intensity();
        let want = acc.map(|x| (2.0 * w * x).sqrt());
        let got = [m.acc_rms, m.acc_wk_rms, m.travel_rms, m.tyre_force_rms];
        for i in 0..4 {
            assert!(
                (got[i] - want[i]).abs() <= 1e-5 * want[i],
                "{name} b {b} c {c} metric {i}: H2 {} vs integrated FRF {}",
                got[i],
                want[i]
            );
        }
    }
}

#[test]
fn run_writes_the_rms_map() {
    let spec = "name = \"r\"\n[road]\nkind = \"iso8608\"\nclass = \"C\"\nspeed = 20.0\n[rms]\n[frequency]\npoints = 20\n[sweep]\nb = [0.0, 220.0]\n";
    assert_eq!(
        run_and_list("r", spec),
        ["frequency.parquet", "rms.parquet"]
    );
}

#[test]
fn random_road_simulation_matches_the_exact_cosine_sum_and_h2() {
    use respmap::road::simulated::{cosines, random_response, step_for, Profile};
    // Passive ISD on class C at 20 m/s: the simulated RMS against the exact expectation of
    // the realisation (Σ a_k²/2 |G(iω_k)|², the direct-solve FRF) and against H2.
    let layout = Layout::preset("shen-isd").unwrap();
    let v = default_values();
    let road = class_c();
    let wk = Wk::new();
    let record = 100.0;
    let dt = step_for(&road, 5000.0);
    let mut expect = [0.0f64; 4];
    let mut profiles = vec![];
    for r in 0..2 {
        let cos = cosines(&road, 7, r);
        for &(a, w, _) in &cos {
            let f = w / (2.0 * std::f64::consts::PI);
            let g = gains_direct(&layout, &v, f);
            for (e, gain) in expect.iter_mut().zip([g[1], wk.gain(f) * g[1], g[2], g[3]]) {
                *e += 0.5 * a * a * gain * gain / 2.0;
            }
        }
        profiles.push(Profile::new(
            &cos,
            record + respmap::road::simulated::WARM_UP,
            dt,
        ));
    }
    let sim = random_response(&layout, &v, Law::Passive, &profiles, record, &wk).unwrap();
    let h2 = rms_response(&layout, &v, &road, &wk).unwrap();
    let got = [
        sim.mean.acc_rms,
        sim.mean.acc_wk_rms,
        sim.mean.travel_rms,
        sim.mean.tyre_force_rms,
    ];
    let want_h2 = [h2.acc_rms, h2.acc_wk_rms, h2.travel_rms, h2.tyre_force_rms];
    for i in 0..4 {
        let want = expect[i].sqrt();
        eprintln!(
            "metric {i}: simulated {} expected {want} H2 {}",
            got[i], want_h2[i]
        );
        // A 100 s record of 200 cosines: finite-record cross terms of a few 1e-3 (measured
        // 4e-3 at most); the band 0.01-10 cycles/m misses ~1% of the tyre force's H2 variance.
        assert!(
            (got[i] - want).abs() <= 0.02 * want,
            "metric {i}: {} vs {want}",
            got[i]
        );
        assert!(
            (want - want_h2[i]).abs() <= 0.01 * want_h2[i],
            "metric {i}: {want} vs H2 {}",
            want_h2[i]
        );
    }
}

/// On the simulated random road, an on-off dead band wider than any relative velocity is the
/// passive damper at c_min to the bit, and a moderate one differs from both.
#[test]
fn random_road_dead_band_reaches_the_passive_limit() {
    let dir = tempfile::tempdir().unwrap();
    let spec = write(
        dir.path(),
        "r.toml",
        "name = \"r\"\n[model]\nc = 800.0\n[road]\nkind = \"iso8608\"\nclass = \"C\"\nspeed = 20.0\nseed = 3\nrealisations = 1\n[time]\nduration = 3.0\n[sweep]\nlaw = [\"passive\", \"on-off\"]\ndead_band = [10.0, 0.0]\n",
    );
    let out = dir.path().join("o");
    run_args(&spec, &out, &[]).success();
    let t = respmap::report::parquet::read_parquet(&out.join("r/time.parquet")).unwrap();
    let col = |n: &str| match &t.columns.iter().find(|c| c.name == n).unwrap().data {
        respmap::report::parquet::ColData::F64(v) => v.clone(),
        other => panic!("{n}: {other:?}"),
    };
    // Rows: passive (twice: the band is not read), on-off with v0 = 10, on-off with v0 = 0.
    for m in ["acc_rms", "acc_wk_rms", "travel_rms", "tyre_force_rms"] {
        let v = col(m);
        assert_eq!(v[0], v[2], "{m}: wide band vs passive at c_min");
        assert_ne!(v[2], v[3], "{m}: the band changes the on-off law");
    }
}

#[test]
fn random_road_maps_repeat_to_the_byte() {
    let dir = tempfile::tempdir().unwrap();
    let spec = write(
        dir.path(),
        "r.toml",
        "name = \"r\"\n[road]\nkind = \"iso8608\"\nclass = \"D\"\nspeed = 15.0\nseed = 11\nrealisations = 2\n[time]\nduration = 4.0\n[sweep]\nlaw = [\"passive\", \"on-off\"]\nb = [220.0, 500.0]\n",
    );
    let mut files = vec![];
    for threads in ["1", "2", "2"] {
        let out = dir.path().join(format!("out{}", files.len()));
        bin()
            .args([
                "run",
                spec.to_str().unwrap(),
                "--quiet",
                "--threads",
                threads,
                "--out",
            ])
            .arg(&out)
            .assert()
            .success();
        files.push(std::fs::read(out.join("r").join("time.parquet")).unwrap());
    }
    assert_eq!(files[0], files[1]);
    assert_eq!(files[1], files[2]);
    // Another seed is another road.
    let text = std::fs::read_to_string(&spec)
        .unwrap()
        .replace("seed = 11", "seed = 12");
    let other = write(dir.path(), "o.toml", &text);
    let out = dir.path().join("other");
    bin()
        .args(["run", other.to_str().unwrap(), "--quiet", "--out"])
        .arg(&out)
        .assert()
        .success();
    assert_ne!(
        std::fs::read(out.join("r").join("time.parquet")).unwrap(),
        files[0]
    );
}

// ---- chunked, sharded and resumed runs -------------------------------------------------

fn run_args(spec: &Path, out: &Path, extra: &[&str]) -> assert_cmd::assert::Assert {
    bin()
        .args(["run", spec.to_str().unwrap(), "--quiet", "--out"])
        .arg(out)
        .args(extra)
        .assert()
}

/// `respmap status|merge SPEC --chunk-points N --out OUT`.
fn chunked(verb: &str, spec: &Path, out: &Path, chunk_points: &str) -> assert_cmd::assert::Assert {
    bin()
        .args([
            verb,
            spec.to_str().unwrap(),
            "--chunk-points",
            chunk_points,
            "--out",
        ])
        .arg(out)
        .assert()
}

/// The stdout of a command, as text.
fn stdout(a: &assert_cmd::assert::Assert) -> String {
    String::from_utf8(a.get_output().stdout.clone()).unwrap()
}

/// Every file `<out>/<name>/<stem>.parquet` of a run, by stem.
fn single_files(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut v: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "parquet"))
        .map(|p| {
            (
                p.file_name().unwrap().to_string_lossy().into_owned(),
                std::fs::read(&p).unwrap(),
            )
        })
        .collect();
    v.sort();
    v
}

const STEP_BOTH: &str = "name = \"both\"\n[control]\nlaw = \"on-off\"\n[time]\nduration = 2.0\n[frequency]\npoints = 40\ncurves = true\n[sweep]\nb = { start = 0.0, stop = 600.0, steps = 7 }\nk2 = [5e3, 1e4, 2e4]\nlaw = [\"passive\", \"on-off\"]\n";
const RANDOM_BOTH: &str = "name = \"road\"\n[road]\nkind = \"iso8608\"\nclass = \"C\"\nspeed = 20.0\nrealisations = 2\n[time]\nduration = 2.0\n[rms]\n[sweep]\nb = [0.0, 220.0, 500.0]\nc = [800.0, 1500.0]\n";

#[test]
fn shards_merge_to_the_bytes_of_a_single_run() {
    for (name, text) in [("both", STEP_BOTH), ("road", RANDOM_BOTH)] {
        let dir = tempfile::tempdir().unwrap();
        let spec = write(dir.path(), "s.toml", text);
        let single = dir.path().join("single");
        run_args(&spec, &single, &[]).success();
        let sharded = dir.path().join("sharded");
        for i in 0..3 {
            let s = format!("{i}/3");
            run_args(&spec, &sharded, &["--shard", &s, "--chunk-points", "5"]).success();
        }
        // Chunk files only, no single files and no temporary files.
        let top: Vec<_> = std::fs::read_dir(sharded.join(name))
            .unwrap()
            .map(|e| e.unwrap().file_name().into_string().unwrap())
            .collect();
        assert!(
            top.iter()
                .all(|n| !n.ends_with(".parquet") && !n.starts_with('.')),
            "{top:?}"
        );
        // A retried task and a resized array find every chunk done.
        let again = bin()
            .args(["run", spec.to_str().unwrap(), "--out"])
            .arg(&sharded)
            .args(["--shard", "1/2", "--chunk-points", "5"])
            .assert()
            .success();
        let said = String::from_utf8(again.get_output().stderr.clone()).unwrap();
        assert!(said.contains("0 chunks written (0 points"), "{said}");
        let status = chunked("status", &spec, &sharded, "5").success();
        let text = stdout(&status);
        let chunks = if name == "both" { 9 } else { 2 };
        assert!(
            text.contains(&format!("{chunks} of {chunks} chunks done")),
            "{text}"
        );
        chunked("merge", &spec, &sharded, "5").success();
        let want = single_files(&single.join(name));
        assert_eq!(want.len(), if name == "both" { 3 } else { 2 });
        assert_eq!(single_files(&sharded.join(name)), want, "{name}");
    }
}

#[test]
fn status_lists_missing_chunks_and_merge_refuses_them() {
    let dir = tempfile::tempdir().unwrap();
    let spec = write(dir.path(), "s.toml", STEP_BOTH);
    let out = dir.path().join("o");
    run_args(&spec, &out, &["--shard", "1/4", "--chunk-points", "4"]).success();
    let st = chunked("status", &spec, &out, "4").success();
    let text = stdout(&st);
    // 42 points in 11 chunks; shard 1/4 owns chunks 1, 5 and 9 (4 + 4 + 4 points).
    assert!(
        text.contains("3 of 11 chunks done (12 of 42 points)"),
        "{text}"
    );
    assert!(text.contains("missing chunks: 0, 2-4, 6-8, 10"), "{text}");
    chunked("merge", &spec, &out, "4")
        .code(2)
        .stderr(predicates::str::contains("8 of 11 chunks are missing"));
    assert!(!out.join("both/time.parquet").exists());
}

#[test]
fn shard_flags_and_foreign_chunks_are_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    let spec = write(dir.path(), "s.toml", STEP_BOTH);
    let out = dir.path().join("o");
    let err = |extra: &[&str], envs: &[(&str, &str)], needle: &str| {
        let mut c = bin();
        c.args(["run", spec.to_str().unwrap(), "--quiet", "--out"])
            .arg(&out)
            .args(extra)
            .env_remove("SLURM_ARRAY_TASK_ID")
            .env_remove("JOB_COMPLETION_INDEX");
        for (k, v) in envs {
            c.env(k, v);
        }
        c.assert().code(2).stderr(predicates::str::contains(needle));
    };
    err(
        &["--shard", "3/3"],
        &[],
        "--shard: shard index 3 is not below the shard count 3",
    );
    err(&["--shard", "two"], &[], "--shard: \"two\" is not I/N");
    err(
        &["--shard", "0/0"],
        &[],
        "--shard: the number of shards must be at least 1",
    );
    err(
        &["--chunked", "--chunk-points", "0"],
        &[],
        "--chunk-points: must be at least 1",
    );
    err(
        &["--shard-from-env", "--shard-count", "4"],
        &[],
        "--shard-from-env: neither SLURM_ARRAY_TASK_ID nor JOB_COMPLETION_INDEX is set",
    );
    err(
        &["--shard-from-env", "--shard-count", "4"],
        &[("SLURM_ARRAY_TASK_ID", "4")],
        "--shard-from-env: shard index 4 is not below the shard count 4",
    );
    err(
        &["--shard-from-env", "--shard-count", "4"],
        &[("JOB_COMPLETION_INDEX", "x")],
        "JOB_COMPLETION_INDEX=\"x\" is not a shard index",
    );
    assert!(!out.exists(), "a refused run wrote something");
    // The index from the environment picks the same chunks as --shard.
    bin()
        .args([
            "run",
            spec.to_str().unwrap(),
            "--quiet",
            "--chunk-points",
            "4",
            "--out",
        ])
        .arg(&out)
        .args(["--shard-from-env", "--shard-count", "4"])
        .env("JOB_COMPLETION_INDEX", "2")
        .env_remove("SLURM_ARRAY_TASK_ID")
        .assert()
        .success();
    let mut names: Vec<String> = std::fs::read_dir(out.join("both/time"))
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    names.sort();
    assert_eq!(
        names,
        [
            "chunk=000002.parquet",
            "chunk=000006.parquet",
            "chunk=000010.parquet"
        ]
    );
    // Chunks of another spec, or another chunk size, are not mixed in.
    let other = write(
        dir.path(),
        "t.toml",
        &STEP_BOTH.replace("duration = 2.0", "duration = 3.0"),
    );
    bin()
        .args([
            "run",
            other.to_str().unwrap(),
            "--quiet",
            "--chunked",
            "--chunk-points",
            "4",
            "--out",
        ])
        .arg(&out)
        .assert()
        .code(2)
        .stderr(predicates::str::contains(
            "belongs to another run (another spec",
        ));
    bin()
        .args([
            "run",
            spec.to_str().unwrap(),
            "--quiet",
            "--chunked",
            "--chunk-points",
            "8",
            "--out",
        ])
        .arg(&out)
        .assert()
        .code(2)
        .stderr(predicates::str::contains("is not a chunk of this run"));
}

/// Starts a run, waits until `ready` holds (or the run ends), then kills it with SIGKILL.
fn kill_when(mut cmd: std::process::Command, ready: impl Fn() -> bool) -> bool {
    let mut child = cmd.spawn().unwrap();
    let t0 = std::time::Instant::now();
    while !ready() {
        if child.try_wait().unwrap().is_some() {
            return false;
        }
        assert!(t0.elapsed().as_secs() < 120, "the run never got ready");
        std::thread::sleep(std::time::Duration::from_millis(2));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    true
}

const LONG: &str = "name = \"long\"\n[control]\nlaw = \"on-off\"\n[time]\nduration = 5.0\n[sweep]\nb = { start = 0.0, stop = 1000.0, steps = 80 }\nk2 = { start = 1e3, stop = 1e5, steps = 60, spacing = \"log\" }\n";

#[test]
fn kill_9_then_rerun_gives_the_bytes_of_an_uninterrupted_run() {
    let dir = tempfile::tempdir().unwrap();
    let spec = write(dir.path(), "s.toml", LONG);
    let exe = assert_cmd::cargo::cargo_bin("respmap");
    let whole = dir.path().join("whole");
    run_args(&spec, &whole, &[]).success();
    let want = std::fs::read(whole.join("long/time.parquet")).unwrap();

    // Chunked: killed once at least one chunk is in place, then resumed.
    let out = dir.path().join("chunked");
    let time = out.join("long/time");
    let mut cmd = std::process::Command::new(&exe);
    cmd.args(["run", spec.to_str().unwrap(), "--quiet", "--threads", "1"])
        .args(["--chunked", "--chunk-points", "256", "--out"])
        .arg(&out);
    let visible = |d: &Path| -> Vec<PathBuf> {
        std::fs::read_dir(d)
            .map(|r| {
                r.map(|e| e.unwrap().path())
                    .filter(|p| !p.file_name().unwrap().to_string_lossy().starts_with('.'))
                    .collect()
            })
            .unwrap_or_default()
    };
    let killed = kill_when(cmd, || !visible(&time).is_empty());
    assert!(killed, "the run finished before it could be killed");
    // Every visible chunk is whole: a reader sees complete files only.
    let done = visible(&time);
    for p in &done {
        let (meta, rows) = respmap::report::parquet::read_footer(p).unwrap();
        let first: u64 = meta["respmap.first_point"].parse().unwrap();
        assert_eq!(rows, 256.min(4800 - first), "{}", p.display());
    }
    let st = chunked("status", &spec, &out, "256").success();
    let text = stdout(&st);
    assert!(
        text.contains(&format!("{} of 19 chunks done", done.len())),
        "{text}"
    );
    assert!(text.contains("missing chunks"), "{text}");
    run_args(&spec, &out, &["--chunked", "--chunk-points", "256"]).success();
    // The killed run's temporary file is gone, and the merged map is the whole run's.
    let hidden: Vec<_> = std::fs::read_dir(&time)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .filter(|n| n.starts_with('.'))
        .collect();
    assert!(hidden.is_empty(), "{hidden:?}");
    chunked("merge", &spec, &out, "256").success();
    assert!(std::fs::read(out.join("long/time.parquet")).unwrap() == want);

    // Unchunked: killed mid-run leaves no time.parquet, and a rerun writes the same bytes.
    let out = dir.path().join("single");
    let mut cmd = std::process::Command::new(&exe);
    cmd.args([
        "run",
        spec.to_str().unwrap(),
        "--quiet",
        "--threads",
        "1",
        "--out",
    ])
    .arg(&out);
    let started = || {
        std::fs::read_dir(out.join("long"))
            .map(|mut r| r.next().is_some())
            .unwrap_or(false)
    };
    assert!(
        kill_when(cmd, started),
        "the run finished before it could be killed"
    );
    assert!(!out.join("long/time.parquet").exists());
    run_args(&spec, &out, &[]).success();
    assert!(std::fs::read(out.join("long/time.parquet")).unwrap() == want);
    // The rerun cleared the dead run's temporary file.
    let names: Vec<_> = std::fs::read_dir(out.join("long"))
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names, vec![std::ffi::OsString::from("time.parquet")]);
}

// ---- charts and the nightly regeneration -----------------------------------------------

/// Width, height and the variance of the grey level of a PNG: a blank image has none.
fn png_stats(path: &Path) -> (u32, u32, f64) {
    let img = image::open(path).unwrap().to_luma8();
    let px: Vec<f64> = img.pixels().map(|p| p.0[0] as f64).collect();
    let mean = px.iter().sum::<f64>() / px.len() as f64;
    let var = px.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / px.len() as f64;
    (img.width(), img.height(), var)
}

const MAP3: &str = "name = \"map3\"\n[control]\nlaw = \"on-off\"\n[time]\nduration = 2.0\n[sweep]\nc_max = [1200.0, 1500.0]\nb = { start = 0.0, stop = 600.0, steps = 7 }\nk2 = { start = 1e3, stop = 1e5, steps = 5, spacing = \"log\" }\n";

fn plot_cmd(args: &[&str]) -> assert_cmd::assert::Assert {
    bin().arg("plot").args(args).assert()
}

/// A float column of a map read back.
fn f64_col(t: &respmap::report::parquet::ParquetIn, name: &str) -> Vec<Option<f64>> {
    match &t.columns.iter().find(|c| c.name == name).unwrap().data {
        respmap::report::parquet::ColData::F64(v) => v.clone(),
        other => panic!("{name} is not a float column: {other:?}"),
    }
}

/// A run of MAP3 in a fresh folder: the folder, the output folder and the map.
fn map3() -> (tempfile::TempDir, PathBuf, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let spec = write(dir.path(), "s.toml", MAP3);
    let out = dir.path().join("o");
    run_args(&spec, &out, &[]).success();
    let map = out.join("map3/time.parquet");
    (dir, out, map)
}

#[test]
fn plot_map_draws_a_heat_map_and_names_the_best_point() {
    let (dir, out, map) = map3();
    let m = map.to_str().unwrap();
    let png = dir.path().join("m.png");
    let a = plot_cmd(&[
        "map",
        m,
        "--x",
        "b",
        "--y",
        "k2",
        "--z",
        "zs_peak",
        "--where",
        "c_max=1500",
    ])
    .success();
    // Default file name beside the map.
    assert!(out.join("map3/zs_peak-b-k2.png").exists());
    let said = stdout(&a);
    // The best point, found independently from the rows of the file.
    let t = respmap::report::parquet::read_parquet(&map).unwrap();
    let (z, cm, b) = (
        f64_col(&t, "zs_peak"),
        f64_col(&t, "c_max"),
        f64_col(&t, "b"),
    );
    let (k, best) = (0..z.len())
        .filter(|&r| cm[r] == Some(1500.0))
        .map(|r| (r, z[r].unwrap()))
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .unwrap();
    let shown = format!(
        "min zs_peak = {} m at b = {} kg",
        respmap::report::chart::num(best),
        b[k].unwrap()
    );
    assert!(said.starts_with(&shown), "{said} vs {shown}");
    let p = png.to_str().unwrap();
    plot_cmd(&[
        "map",
        m,
        "--x",
        "b",
        "--y",
        "k2",
        "--z",
        "acc_rms",
        "--where",
        "c_max=1200",
        "--best",
        "max",
        "--out",
        p,
    ])
    .success();
    let (w, h, var) = png_stats(&png);
    assert_eq!((w, h), (1000, 760));
    assert!(
        var > 500.0,
        "the chart looks blank (grey-level variance {var})"
    );
    // SVG by extension: one rectangle per cell at least, the title and the axis names.
    let svg = dir.path().join("m.svg");
    let sv = svg.to_str().unwrap();
    plot_cmd(&[
        "map",
        m,
        "--x",
        "k2",
        "--y",
        "b",
        "--z",
        "zs_peak",
        "--where",
        "c_max=1500",
        "--out",
        sv,
    ])
    .success();
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(text.matches("<rect").count() >= 35, "cells missing");
    assert!(
        text.contains("map3: zs_peak over k2 × b")
            && text.contains("b (kg)")
            && text.contains("k2 (N/m)")
    );
    // Nothing but the charts: the temporary files were renamed.
    let hidden: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .filter(|n| n.starts_with('.'))
        .collect();
    assert!(hidden.is_empty(), "{hidden:?}");
}

#[test]
fn plot_errors_name_the_flag_and_the_fix() {
    let (dir, _out, map) = map3();
    let m = map.to_str().unwrap();
    let fails = |args: &[&str], needle: &str| {
        plot_cmd(args)
            .code(2)
            .stderr(predicates::str::contains(needle));
    };
    let base = ["map", m, "--x", "b", "--y", "k2"];
    let with = |extra: &[&'static str]| -> Vec<String> {
        base.iter()
            .map(|s| s.to_string())
            .chain(extra.iter().map(|s| s.to_string()))
            .collect()
    };
    let v = with(&["--z", "zs_peak"]);
    let args: Vec<&str> = v.iter().map(String::as_str).collect();
    fails(
        &args,
        "--where: the map also varies over c_max (1200, 1500); fix it, e.g. --where c_max=1200",
    );
    let v = with(&["--z", "zs_peek", "--where", "c_max=1500"]);
    let args: Vec<&str> = v.iter().map(String::as_str).collect();
    fails(&args, "--z: ");
    fails(&args, "has no column \"zs_peek\"");
    let v = with(&["--z", "zs_peak", "--where", "c_max=1700"]);
    let args: Vec<&str> = v.iter().map(String::as_str).collect();
    fails(
        &args,
        "--where: no row has c_max = 1700; its values are 1200, 1500",
    );
    fails(
        &[
            "map",
            m,
            "--x",
            "k1",
            "--y",
            "k2",
            "--z",
            "zs_peak",
            "--where",
            "c_max=1500",
            "--where",
            "b=0",
        ],
        "--x: k1 is not swept in this slice (it is 42000 in every row)",
    );
    let v = with(&["--z", "zs_peak", "--where", "c_max=1500", "--out", "x.jpg"]);
    let args: Vec<&str> = v.iter().map(String::as_str).collect();
    fails(&args, "--out: x.jpg: use a .png or .svg file name");
    // A Parquet file respmap did not write.
    let foreign = dir.path().join("foreign.parquet");
    let cols = vec![respmap::report::parquet::Column::new(
        "b",
        false,
        respmap::report::parquet::ColData::F64(vec![Some(1.0)]),
    )];
    let mut w = respmap::report::parquet::ParquetOut::create(&foreign, &cols, &[]).unwrap();
    w.write_group(&cols).unwrap();
    w.finish().unwrap();
    fails(
        &[
            "map",
            foreign.to_str().unwrap(),
            "--x",
            "b",
            "--y",
            "k2",
            "--z",
            "zs_peak",
        ],
        "not a respmap file (no respmap.spec in its metadata)",
    );
    fails(&["frf", m, "--points", "0"], "has no column \"freq\"");
}

#[test]
fn plot_history_and_frf_draw_several_curves() {
    let dir = tempfile::tempdir().unwrap();
    let spec = write(dir.path(), "s.toml", "name = \"h\"\n[time]\nduration = 3.0\n[frequency]\npoints = 200\ncurves = true\n[sweep]\nb = [220.0, 500.0]\n");
    let mut files = vec![];
    for (k, set) in [
        ["law=passive", "layout=conventional"],
        ["law=on-off", "layout=shen-isd"],
    ]
    .iter()
    .enumerate()
    {
        let f = dir.path().join(format!("h{k}.parquet"));
        bin()
            .args([
                "simulate",
                spec.to_str().unwrap(),
                "--set",
                set[0],
                "--set",
                set[1],
                "--out",
            ])
            .arg(&f)
            .assert()
            .success();
        files.push(f);
    }
    let png = dir.path().join("hist.png");
    bin()
        .args(["plot", "history"])
        .args(&files)
        .args(["--label", "passive", "--label", "ISD on-off", "--out"])
        .arg(&png)
        .assert()
        .success();
    let (w, h, var) = png_stats(&png);
    assert_eq!((w, h), (1000, 620));
    assert!(var > 100.0, "blank history chart ({var})");
    let out = dir.path().join("o");
    run_args(&spec, &out, &[]).success();
    let curves = out.join("h/frequency_curves.parquet");
    let png = dir.path().join("frf.svg");
    let p = png.to_str().unwrap();
    plot_cmd(&[
        "frf",
        curves.to_str().unwrap(),
        "--points",
        "0,1",
        "--output",
        "acc",
        "--out",
        p,
    ])
    .success();
    let text = std::fs::read_to_string(&png).unwrap();
    assert!(
        text.contains("b = 220 kg")
            && text.contains("b = 500 kg")
            && text.contains("acc_gain ((m/s²)/m)")
    );
    plot_cmd(&["frf", curves.to_str().unwrap(), "--points", "7"])
        .code(2)
        .stderr(predicates::str::contains("--points: point 7 has no curve"));
    plot_cmd(&["history", curves.to_str().unwrap()])
        .code(2)
        .stderr(predicates::str::contains("not a time history"));
}

const NIGHT_A: &str = "name = \"a\"\ndescription = \"map a\"\n[time]\nduration = 2.0\n[sweep]\nb = [0.0, 250.0, 500.0]\nk2 = [1e3, 1e4, 1e5]\n[[chart]]\nkind = \"map\"\nx = \"b\"\ny = \"k2\"\nz = \"zs_peak\"\n[[chart]]\nkind = \"history\"\nfile = \"steps\"\nruns = [{ label = \"b 0\", set = { b = 0.0 } }, { label = \"b 500\", set = { b = 500.0 } }]\n";
const NIGHT_B: &str = "name = \"b\"\n[frequency]\npoints = 50\n[sweep]\nc = [800.0, 1500.0]\n";

fn nightly(sweeps: &Path, out: &Path, extra: &[&str]) -> String {
    let a = bin()
        .args(["nightly", "--sweeps"])
        .arg(sweeps)
        .arg("--out")
        .arg(out)
        .args(extra)
        .assert()
        .success();
    String::from_utf8(a.get_output().stderr.clone()).unwrap()
}

#[test]
fn nightly_renders_declared_charts_and_skips_unchanged_specs() {
    let dir = tempfile::tempdir().unwrap();
    let sweeps = dir.path().join("sweeps");
    std::fs::create_dir(&sweeps).unwrap();
    write(&sweeps, "a.toml", NIGHT_A);
    write(&sweeps, "b.toml", NIGHT_B);
    let out = dir.path().join("results");
    let said = nightly(&sweeps, &out, &[]);
    assert!(said.contains("2 specs run, 0 unchanged"), "{said}");
    for f in [
        "a/zs_peak-b-k2.png",
        "a/steps.png",
        "a/time.parquet",
        "b/frequency.parquet",
        "index.md",
    ] {
        assert!(out.join(f).exists(), "{f} missing");
    }
    assert!(png_stats(&out.join("a/steps.png")).2 > 100.0);
    let index = std::fs::read_to_string(out.join("index.md")).unwrap();
    assert!(
        index.contains("![zs_peak over b × k2](a/zs_peak-b-k2.png)"),
        "{index}"
    );
    assert!(index.contains("Key numbers: min zs_peak = "), "{index}");
    assert!(index.contains(&format!("respmap {}", env!("CARGO_PKG_VERSION"))));
    let map_before = std::fs::read(out.join("a/time.parquet")).unwrap();
    let stamp = |p: &str| std::fs::metadata(out.join(p)).unwrap().modified().unwrap();
    let (ta, tb) = (stamp("a/nightly.toml"), stamp("b/nightly.toml"));

    // Unchanged: both skipped, nothing rewritten.
    let said = nightly(&sweeps, &out, &[]);
    assert!(said.contains("0 specs run, 2 unchanged"), "{said}");
    assert_eq!((stamp("a/nightly.toml"), stamp("b/nightly.toml")), (ta, tb));

    // A changed spec reruns, the other is skipped; a chart it no longer declares goes.
    write(
        &sweeps,
        "a.toml",
        &NIGHT_A
            .replace("duration = 2.0", "duration = 3.0")
            .replace("file = \"steps\"", "file = \"steps3\""),
    );
    let said = nightly(&sweeps, &out, &[]);
    assert!(said.contains("sweeps/a.toml: 9 points"), "{said}");
    assert!(said.contains("sweeps/b.toml: unchanged, skipped"), "{said}");
    assert_ne!(
        std::fs::read(out.join("a/time.parquet")).unwrap(),
        map_before
    );
    assert!(out.join("a/steps3.png").exists() && !out.join("a/steps.png").exists());
    assert_eq!(stamp("b/nightly.toml"), tb);

    // A missing chart file makes its spec stale; --force reruns everything.
    std::fs::remove_file(out.join("a/steps3.png")).unwrap();
    let said = nightly(&sweeps, &out, &[]);
    assert!(said.contains("1 specs run, 1 unchanged"), "{said}");
    let said = nightly(&sweeps, &out, &["--force"]);
    assert!(said.contains("2 specs run, 0 unchanged"), "{said}");
}

#[test]
fn chart_tables_are_checked_before_any_work() {
    let cases: &[(&str, &str)] = &[
        (
            "[[chart]]\nkind = \"map\"\nx = \"k1\"\ny = \"b\"\nz = \"zs_peak\"\n",
            "chart[0].x: k1 is not swept; the swept axes are b, k2",
        ),
        (
            "[[chart]]\nkind = \"map\"\nx = \"b\"\ny = \"k2\"\n",
            "chart[0].z: a map chart needs z",
        ),
        (
            "[[chart]]\nkind = \"pie\"\n",
            "chart[0].kind: \"pie\" is not \"map\", \"frf\" or \"history\"",
        ),
        (
            "[[chart]]\nkind = \"frf\"\npoints = [0]\n",
            "chart[0].kind: an frf chart needs the curves",
        ),
        (
            "[[chart]]\nkind = \"history\"\nruns = [{ label = \"x\", set = { bogus = 1.0 } }]\n",
            "chart[0].runs[0].set.bogus",
        ),
        (
            "[[chart]]\nkind = \"map\"\nx = \"b\"\ny = \"k2\"\nz = \"zs_peak\"\nformat = \"gif\"\n",
            "chart[0].format: \"gif\" is not \"png\" or \"svg\"",
        ),
        (
            "[[chart]]\nkind = \"map\"\nx = \"b\"\ny = \"k2\"\nz = \"zs_peak\"\npoints = [1]\n",
            "chart[0].points: does not apply to a map chart",
        ),
    ];
    let dir = tempfile::tempdir().unwrap();
    for (k, (chart, needle)) in cases.iter().enumerate() {
        let text = format!("name = \"c\"\n[time]\nduration = 1.0\n[sweep]\nb = [0.0, 500.0]\nk2 = [1e3, 1e4]\n{chart}");
        let spec = write(dir.path(), &format!("c{k}.toml"), &text);
        let out = dir.path().join(format!("o{k}"));
        bin()
            .args(["run", spec.to_str().unwrap(), "--quiet", "--out"])
            .arg(&out)
            .assert()
            .code(2)
            .stderr(predicates::str::contains(*needle));
        assert!(!out.exists());
    }
}

/// Limits in which one preset becomes another, in both the time and the frequency job:
/// the parallel inerter at b = 0 is the conventional suspension exactly, and the centring
/// inerter's node locks to the unsprung mass as b grows, leaving c between the masses.
#[test]
fn presets_meet_the_conventional_suspension_in_their_limits() {
    use respmap::frequency::{frequency_response, FreqGrid, FreqScratch};
    let grid = FreqGrid::new(0.1, 30.0, 800, true, false);
    let metrics = |layout: &str, law: Law, b: f64| {
        let j = job(layout, law, &[(Param::B, b)]);
        let m = step_response(&j).unwrap().metrics;
        let (f, _) = frequency_response(
            &j.layout,
            &j.values,
            &grid,
            false,
            &mut FreqScratch::default(),
        )
        .unwrap();
        (m, f)
    };
    for law in [Law::Passive, Law::OnOff] {
        let (conv, fconv) = metrics("conventional", law, 0.0);
        let (par, fpar) = metrics("parallel-inerter", law, 0.0);
        assert_eq!(format!("{conv:?}"), format!("{par:?}"), "{law:?}");
        assert_eq!(fconv.peak, fpar.peak);
        let (cen, fcen) = metrics("centring-inerter", law, 1e8);
        for name in ["zs_peak", "acc_rms", "travel_peak", "tyre_force_rms"] {
            let (a, b) = (metric(&conv, name), metric(&cen, name));
            assert!(
                (a - b).abs() <= 1e-5 * a.abs(),
                "{law:?} {name}: {a} vs {b}"
            );
        }
        for o in 0..4 {
            assert!(
                (fconv.peak[o] - fcen.peak[o]).abs() <= 1e-5 * fconv.peak[o],
                "output {o}"
            );
        }
        // And at a finite inertance the inerter changes the response.
        let (mid, _) = metrics("centring-inerter", law, 220.0);
        assert!((metric(&mid, "zs_peak") - metric(&conv, "zs_peak")).abs() > 1e-4);
    }
}

#[test]
fn best_runs_a_stale_spec_and_names_bad_bounds() {
    let dir = tempfile::tempdir().unwrap();
    let spec = write(dir.path(), "s.toml", MAP3);
    let res = dir.path().join("res");
    let best = |extra: &[&str]| {
        bin()
            .args(["best", spec.to_str().unwrap(), "--results"])
            .arg(&res)
            .args(extra)
            .assert()
    };
    // The map is missing: best runs the spec first, then answers from it.
    let a = best(&[
        "--minimize",
        "zs_peak",
        "--where",
        "c_max=1500",
        "--subject-to",
        "travel_peak<=0.03",
    ])
    .success();
    assert!(res.join("map3/time.parquet").exists());
    let text = stdout(&a);
    let t = respmap::report::parquet::read_parquet(&res.join("map3/time.parquet")).unwrap();
    let (z, tr, cm) = (
        f64_col(&t, "zs_peak"),
        f64_col(&t, "travel_peak"),
        f64_col(&t, "c_max"),
    );
    let want = (0..z.len())
        .filter(|&r| cm[r] == Some(1500.0) && tr[r].is_some_and(|x| x <= 0.03))
        .min_by(|&a, &b| z[a].unwrap().total_cmp(&z[b].unwrap()))
        .unwrap();
    assert!(
        text.contains(&format!("the best is point {want}:")),
        "{text}"
    );
    let fails = |extra: &[&str], needle: &str| {
        best(extra)
            .code(2)
            .stderr(predicates::str::contains(needle));
    };
    fails(
        &["--minimize", "zs_peak", "--subject-to", "travel_peak~0.1"],
        "--subject-to: \"travel_peak~0.1\" is not METRIC<VALUE",
    );
    fails(
        &["--minimize", "zs_peak", "--subject-to", "travel_peak<x"],
        "--subject-to: \"travel_peak<x\": \"x\" is not a number",
    );
    fails(&["--minimize", "zs_peek"], "--minimize: ");
    fails(
        &["--minimize", "zs_peak", "--subject-to", "travel_peak<0"],
        "no grid point satisfies travel_peak<0",
    );
    fails(&[], "--minimize: say what is best");
    fails(
        &["--pareto", "zs_peak"],
        "--pareto: name at least two metrics",
    );
    fails(
        &["--minimize", "zs_peak", "--map", "rms"],
        "--map: \"rms\" is not a map of this spec",
    );
}

/// The time and frequency maps of two runs of spec `n` agree to the bit in every column
/// but `layout` (a custom network assembles into the same M, C, K as its preset).
fn same_maps_but_layout(po: &Path, co: &Path) {
    for file in ["time", "frequency"] {
        let a =
            respmap::report::parquet::read_parquet(&po.join(format!("n/{file}.parquet"))).unwrap();
        let b =
            respmap::report::parquet::read_parquet(&co.join(format!("n/{file}.parquet"))).unwrap();
        assert_eq!(a.columns.len(), b.columns.len());
        for (x, y) in a.columns.iter().zip(&b.columns) {
            assert_eq!(x.name, y.name);
            if x.name != "layout" {
                assert_eq!(
                    format!("{:?}", x.data),
                    format!("{:?}", y.data),
                    "{file}.{}",
                    x.name
                );
            }
        }
    }
}

/// Runs spec `n` with `layout = preset` and with the network `elements` as `custom` (both
/// with `body`), checks the maps agree but for `layout`, and returns the preset's spec.
fn preset_equals_custom(dir: &Path, preset: &str, elements: &str, body: &str) -> PathBuf {
    let p = write(
        dir,
        "p.toml",
        &format!("name = \"n\"\n[model]\nlayout = \"{preset}\"\n{body}"),
    );
    let c = write(
        dir,
        "c.toml",
        &format!("name = \"n\"\n[model]\nlayout = \"custom\"\n{elements}{body}"),
    );
    let (po, co) = (dir.join("p"), dir.join("c"));
    run_args(&p, &po, &[]).success();
    run_args(&c, &co, &[]).success();
    same_maps_but_layout(&po, &co);
    p
}

/// A spec with `[model]` body `model` is an exit-2 error whose message contains `needle`,
/// and writes nothing.
fn assert_model_error(dir: &Path, tag: &str, model: &str, needle: &str) {
    let spec = write(
        dir,
        &format!("{tag}.toml"),
        &format!("name = \"c\"\n[model]\n{model}[time]\nduration = 1.0\n"),
    );
    let out = dir.join(format!("o{tag}"));
    bin()
        .args(["run", spec.to_str().unwrap(), "--quiet", "--out"])
        .arg(&out)
        .assert()
        .code(2)
        .stderr(predicates::str::contains(needle));
    assert!(!out.exists());
}

/// One `[[model.elements]]` table: kind, from, to, value.
fn el(kind: &str, from: &str, to: &str, value: &str) -> String {
    format!("[[model.elements]]\nkind = \"{kind}\"\nfrom = \"{from}\"\nto = \"{to}\"\nvalue = \"{value}\"\n")
}

const SEED_NETWORK: &str = "[[model.elements]]\nkind = \"spring\"\nfrom = \"s\"\nto = \"u\"\nvalue = \"k1\"\n[[model.elements]]\nkind = \"spring\"\nfrom = \"s\"\nto = \"b\"\nvalue = \"k2\"\n[[model.elements]]\nkind = \"damper\"\nfrom = \"s\"\nto = \"b\"\nvalue = \"c\"\n[[model.elements]]\nkind = \"inerter\"\nfrom = \"b\"\nto = \"u\"\nvalue = \"b\"\n[[model.elements]]\nkind = \"spring\"\nfrom = \"u\"\nto = \"road\"\nvalue = \"k_t\"\n";

#[test]
fn the_seed_network_written_as_custom_elements_gives_the_presets_numbers() {
    let dir = tempfile::tempdir().unwrap();
    let body = "[control]\nlaw = \"on-off\"\n[time]\nduration = 3.0\n[frequency]\npoints = 100\n[sweep]\nb = [0.0, 220.0, 500.0]\nlaw = [\"passive\", \"on-off\"]\n";
    preset_equals_custom(dir.path(), "shen-isd", SEED_NETWORK, body);
    // The history of the custom network names its inerter node b too.
    let custom = dir.path().join("c.toml");
    let a = bin()
        .args(["simulate", custom.to_str().unwrap(), "--set", "b=220"])
        .assert()
        .success();
    assert!(stdout(&a).starts_with("t,z_r,z_s,z_u,z_b,"));
}

/// The series inerter–damper written as custom elements (its middle node on no spring, so
/// loose) gives the preset's bits, and its history has v_b but no z_b.
#[test]
fn the_series_inerter_network_as_custom_elements_gives_the_presets_numbers() {
    let dir = tempfile::tempdir().unwrap();
    let series = "[[model.elements]]\nkind = \"spring\"\nfrom = \"s\"\nto = \"u\"\nvalue = \"k1\"\n[[model.elements]]\nkind = \"damper\"\nfrom = \"s\"\nto = \"m\"\nvalue = \"c\"\n[[model.elements]]\nkind = \"inerter\"\nfrom = \"m\"\nto = \"u\"\nvalue = \"b\"\n[[model.elements]]\nkind = \"spring\"\nfrom = \"u\"\nto = \"road\"\nvalue = \"k_t\"\n";
    let body = "[control]\nsensor = \"damper\"\n[time]\nduration = 3.0\n[frequency]\npoints = 100\n[sweep]\nb = [0.0, 220.0, 500.0]\nlaw = [\"passive\", \"on-off\", \"skyhook\"]\n";
    let preset = preset_equals_custom(dir.path(), "series-inerter", series, body);
    let a = bin()
        .args(["simulate", preset.to_str().unwrap(), "--set", "b=220"])
        .assert()
        .success();
    assert!(
        stdout(&a).starts_with("t,z_r,z_s,z_u,v_s,v_u,v_b,"),
        "{}",
        stdout(&a)
    );
}

/// A custom network may name its own parameters (`[model.params]`) and sweep them: the
/// centring inerter written with own names `kc` and `bc` gives the preset's metrics to the
/// bit, the own columns follow the model parameters, and they are null for a preset's rows.
#[test]
fn own_parameter_names_are_values_columns_and_sweep_axes() {
    let network = [
        el("spring", "s", "u", "k1"),
        el("damper", "s", "m", "c"),
        el("inerter", "m", "u", "bc"),
        el("spring", "m", "u", "kc"),
        el("spring", "u", "road", "k_t"),
    ]
    .concat();
    let dir = tempfile::tempdir().unwrap();
    let body = "[control]\nlaw = \"on-off\"\n[time]\nduration = 3.0\n[frequency]\npoints = 100\n";
    let custom = write(
        dir.path(),
        "c.toml",
        &format!("name = \"n\"\n[model]\nlayout = \"custom\"\nparams = {{ kc = 10000.0, bc = 220.0 }}\n{network}{body}[sweep]\nbc = [220.0, 500.0]\nlayout = [\"custom\", \"centring-inerter\"]\n"),
    );
    let out = dir.path().join("o");
    run_args(&custom, &out, &[]).success();
    let t = respmap::report::parquet::read_parquet(&out.join("n/time.parquet")).unwrap();
    let names: Vec<&str> = t.columns.iter().map(|c| c.name.as_str()).collect();
    let at = |n: &str| names.iter().position(|x| *x == n).unwrap();
    assert_eq!(
        (at("dead_band") + 1, at("dead_band") + 2),
        (at("bc"), at("kc"))
    );
    let col = |n: &str| format!("{:?}", t.columns[at(n)].data);
    // Rows: (bc 220, custom), (bc 220, preset), (bc 500, custom), (bc 500, preset).
    assert_eq!(col("bc"), "F64([Some(220.0), None, Some(500.0), None])");
    for m in [
        "zs_peak",
        "acc_rms",
        "settling_time",
        "tyre_force_rms",
        "switches",
    ] {
        let c = &t.columns[at(m)].data;
        let v = format!("{c:?}");
        let parts: Vec<&str> = v
            .trim_start_matches(|ch: char| ch != '[')
            .split(", ")
            .collect();
        assert_eq!(
            parts[0].trim_start_matches('['),
            parts[1],
            "{m}: custom with own names vs preset"
        );
    }
    let cases: Vec<(String, &str)> = vec![
        (
            format!("layout = \"custom\"\nparams = {{ kc = 1.0, bc = 1.0, kx = 5.0 }}\n{network}"),
            "model.params.kx: no element of the network reads it",
        ),
        (
            format!("layout = \"custom\"\nparams = {{ k2 = 1.0 }}\n{network}"),
            "model.params.k2: the name is taken",
        ),
        (
            format!("layout = \"custom\"\nparams = {{ kc = -1.0, bc = 1.0 }}\n{network}"),
            "model.params.kc: must be zero or positive (N/m)",
        ),
        (
            "params = { kc = 1.0 }\n".to_string(),
            "model.params.kc: own parameters name values of a custom network",
        ),
        (
            format!(
                "layout = \"custom\"\nparams = {{ kc = 1.0, bc = 1.0 }}\n{network}{}",
                el("damper", "s", "u", "kc")
            ),
            "\"kc\" is already the value of a Spring",
        ),
    ];
    for (k, (model, needle)) in cases.iter().enumerate() {
        assert_model_error(dir.path(), &format!("e{k}"), model, needle);
    }
    // A swept own value is checked like a given one.
    let spec = write(dir.path(), "s.toml", &format!("name = \"e\"\n[model]\nlayout = \"custom\"\nparams = {{ kc = 1.0, bc = 1.0 }}\n{network}[time]\nduration = 1.0\n[sweep]\nbc = [-1.0]\n"));
    bin()
        .args(["plan", spec.to_str().unwrap()])
        .assert()
        .code(2)
        .stderr(predicates::str::contains(
            "sweep.bc: must be zero or positive (kg)",
        ));
}

#[test]
fn custom_networks_are_checked_with_the_key_that_fixes_them() {
    let tyre = el("spring", "u", "road", "k_t");
    let cases: Vec<(String, &str)> = vec![
        (format!("layout = \"custom\"\n{}{}{tyre}", el("spring", "s", "u", "k1"), el("damper", "s", "u", "cc")), "model.elements[1].value: unknown parameter \"cc\""),
        (format!("layout = \"custom\"\n{}{}{tyre}", el("spring", "s", "u", "k1"), el("dashpot", "s", "u", "c")), "model.elements[1].kind: \"dashpot\" is not"),
        (format!("layout = \"custom\"\n{}{}{tyre}", el("spring", "s", "s", "k1"), el("damper", "s", "u", "c")), "model.elements[0].to: the element joins s to itself"),
        (format!("layout = \"custom\"\n{}{}{}{}{tyre}", el("spring", "s", "u", "k1"), el("damper", "s", "d", "c"), el("spring", "d", "e", "k2"), el("inerter", "e", "u", "b")), "model.elements: node d is on a spring but has no path of springs to the road"),
        (format!("layout = \"custom\"\n{}{}", el("spring", "s", "u", "k1"), el("damper", "s", "u", "c")), "model.elements: there is no tyre"),
        (format!("layout = \"custom\"\n{}{}{tyre}", el("spring", "s", "road", "k1"), el("damper", "u", "road", "c")), "model.elements: only springs may end at the road"),
        (format!("layout = \"custom\"\n{}{}{tyre}", el("spring", "s", "road", "k1"), el("damper", "s", "x", "c") + &el("spring", "x", "road", "k2")), "model.elements: s and u are not connected by the strut"),
        (format!("layout = \"custom\"\n{}{tyre}", el("spring", "s", "u", "k1")), "model.elements: the law controls the damper of value c: the network needs exactly one, it has 0"),
        (format!("layout = \"shen-isd\"\n{}{}{tyre}", el("spring", "s", "u", "k1"), el("damper", "s", "u", "c")), "model.elements: no point uses the network"),
        ("layout = \"custom\"\n".to_string(), "model.layout: \"custom\" needs the network"),
    ];
    let dir = tempfile::tempdir().unwrap();
    for (k, (model, needle)) in cases.iter().enumerate() {
        assert_model_error(dir.path(), &format!("c{k}"), model, needle);
    }
}

// ---- continuous semi-active laws ---------------------------------------------------------

fn with_law(layout: &str, law: Law, set: &[(Param, f64)]) -> StepJob {
    let mut j = job(layout, law, set);
    j.law = law;
    j
}

/// With c_min = c_max the continuous laws are the passive damper: the RK4 path against the
/// exact one, and its order of convergence.
#[test]
fn continuous_laws_with_a_closed_band_are_the_passive_damper() {
    use respmap::step::rk4::{integrate, metrics, step_metrics};
    let band = [
        (Param::C, 944.0),
        (Param::CMin, 944.0),
        (Param::CMax, 944.0),
    ];
    let exact = step_response(&job("shen-isd", Law::Passive, &band))
        .unwrap()
        .metrics;
    let mut worst: Vec<(&str, f64)> = vec![];
    for law in [Law::Skyhook, Law::Groundhook, Law::Hybrid] {
        let m = step_metrics(&with_law("shen-isd", law, &band)).unwrap();
        for (name, tol) in [
            ("zs_peak", 1e-10),
            ("zs_peak_time", 1e-8),
            ("settling_time", 1e-8),
            ("acc_peak", 1e-6),
            ("acc_rms", 1e-7),
            ("travel_peak", 1e-9),
            ("tyre_force_peak", 1e-12),
            ("tyre_force_rms", 1e-8),
        ] {
            let (a, b) = (metric(&exact, name), metric(&m, name));
            let rel = (a - b).abs() / a.abs();
            assert!(rel <= tol, "{law:?} {name}: {b} vs exact {a} ({rel:.1e})");
            if law == Law::Skyhook {
                worst.push((name, rel));
            }
        }
        assert_eq!(m.switches, 0);
    }
    eprintln!("RK4 at dt = 1e-4 against the exact path: {worst:?}");
    // Fourth order in the peak: halving the step divides the error by about 16.
    let j = with_law("shen-isd", Law::Skyhook, &band);
    let err =
        |dt: f64| (metrics(&integrate(&j, dt).unwrap()).travel_peak - exact.travel_peak).abs();
    let (e1, e2) = (err(8e-4), err(4e-4));
    assert!(e1 / e2 > 10.0, "order: {e1:.3e} → {e2:.3e}");
}

/// As c_sky grows without bound skyhook becomes the on-off law with the damper sensor: the RK4
/// path meets the exact on-off response. The fixed step crosses each switch within a step, a
/// first-order effect that shows most in acc_rms (the acceleration jumps at a switch).
#[test]
fn skyhook_with_an_unbounded_gain_meets_the_exact_on_off_law() {
    use respmap::step::rk4::step_metrics;
    for layout in ["conventional", "shen-isd"] {
        // The continuous laws read the damper's own stroke rate: the on-off law with the
        // damper sensor is their limit.
        let mut on_off = job(layout, Law::OnOff, &[]);
        on_off.sensor = Sensor::Damper;
        let exact = step_response(&on_off).unwrap().metrics;
        let sky = step_metrics(&with_law(layout, Law::Skyhook, &[(Param::CSky, 1e9)])).unwrap();
        for (name, tol) in [
            ("zs_peak", 1e-7),
            ("acc_rms", 2e-5),
            ("travel_peak", 1e-7),
            ("tyre_force_rms", 1e-7),
        ] {
            let (a, b) = (metric(&exact, name), metric(&sky, name));
            eprintln!("{layout} {name}: {:.1e}", (b - a) / a);
            assert!(
                (a - b).abs() <= tol * a.abs(),
                "{layout} {name}: {b} vs on-off {a}"
            );
        }
    }
    // Hybrid at its ends is skyhook and groundhook, bit for bit.
    let sky = step_metrics(&with_law("shen-isd", Law::Skyhook, &[])).unwrap();
    let hyb = step_metrics(&with_law("shen-isd", Law::Hybrid, &[(Param::Alpha, 1.0)])).unwrap();
    assert_eq!(format!("{sky:?}"), format!("{hyb:?}"));
    let gnd = step_metrics(&with_law("shen-isd", Law::Groundhook, &[])).unwrap();
    let hyb = step_metrics(&with_law("shen-isd", Law::Hybrid, &[(Param::Alpha, 0.0)])).unwrap();
    assert_eq!(format!("{gnd:?}"), format!("{hyb:?}"));
    assert_ne!(format!("{sky:?}"), format!("{gnd:?}"));
}

#[test]
fn continuous_laws_run_from_specs_on_both_roads() {
    let dir = tempfile::tempdir().unwrap();
    let step = write(dir.path(), "s.toml", "name = \"s\"\n[time]\nduration = 2.0\n[sweep]\nlaw = [\"skyhook\", \"groundhook\", \"hybrid\"]\nb = [0.0, 220.0]\nc_sky = [1500.0, 3000.0]\n");
    let out = dir.path().join("o");
    run_args(&step, &out, &[]).success();
    let t = respmap::report::parquet::read_parquet(&out.join("s/time.parquet")).unwrap();
    let col = |n: &str| t.columns.iter().find(|c| c.name == n).unwrap().data.clone();
    let respmap::report::parquet::ColData::Str(status) = col("status") else {
        panic!()
    };
    let respmap::report::parquet::ColData::F64(b) = col("b") else {
        panic!()
    };
    let respmap::report::parquet::ColData::F64(cg) = col("c_gnd") else {
        panic!()
    };
    let respmap::report::parquet::ColData::Str(law) = col("law") else {
        panic!()
    };
    for r in 0..status.len() {
        let s = status[r].as_deref().unwrap();
        // At b = 0 the inerter node is massless and damped: c enters A non-affinely, a status row.
        if b[r] == Some(0.0) {
            assert!(s.contains("affine"), "{s}");
        } else {
            assert_eq!(s, "ok");
        }
        // Unused gains are null: skyhook reads no c_gnd.
        assert_eq!(cg[r].is_some(), law[r].as_deref() != Some("skyhook"));
    }
    // The random road: skyhook with a closed band is the passive damper, to the bit.
    let road = "[road]\nkind = \"iso8608\"\nclass = \"C\"\nspeed = 20.0\nrealisations = 1\n[time]\nduration = 3.0\n";
    let a = write(dir.path(), "a.toml", &format!("name = \"a\"\n[model]\nc = 944.0\nc_min = 944.0\nc_max = 944.0\n[control]\nlaw = \"skyhook\"\n{road}"));
    let p = write(dir.path(), "p.toml", &format!("name = \"a\"\n[model]\nc = 944.0\nc_min = 944.0\nc_max = 944.0\n[control]\nlaw = \"passive\"\n{road}"));
    let (ao, po) = (dir.path().join("ao"), dir.path().join("po"));
    run_args(&a, &ao, &[]).success();
    run_args(&p, &po, &[]).success();
    let ra = respmap::report::parquet::read_parquet(&ao.join("a/time.parquet")).unwrap();
    let rp = respmap::report::parquet::read_parquet(&po.join("a/time.parquet")).unwrap();
    for name in ["acc_rms", "acc_wk_rms", "travel_rms", "tyre_force_rms"] {
        let get = |t: &respmap::report::parquet::ParquetIn| {
            format!(
                "{:?}",
                t.columns.iter().find(|c| c.name == name).unwrap().data
            )
        };
        assert_eq!(get(&ra), get(&rp), "{name}");
    }
}

/// Every design column of the map's own schema must be fixed: a law gain, a dead band or an
/// own parameter swept and left unfixed is refused (exit 2, naming it), never drawn as one
/// slice; fixing it draws the chart.
#[test]
fn plot_map_refuses_any_swept_column_left_unfixed() {
    let dir = tempfile::tempdir().unwrap();
    let spec = write(
        dir.path(),
        "db.toml",
        "name = \"db\"\n[control]\nlaw = \"on-off\"\n[time]\nduration = 1.0\n[sweep]\ndead_band = [0.0, 0.05]\nb = [220.0, 500.0]\nk2 = [1e4, 2e4]\n",
    );
    let out = dir.path().join("out");
    run_args(&spec, &out, &[]).success();
    let map = out.join("db/time.parquet");
    let m = map.to_str().unwrap();
    let png = dir.path().join("a.png");
    let p = png.to_str().unwrap();
    let a = plot_cmd(&[
        "map", m, "--x", "b", "--y", "k2", "--z", "zs_peak", "--out", p,
    ])
    .code(2);
    let err = String::from_utf8(a.get_output().stderr.clone()).unwrap();
    assert!(err.contains("dead_band"), "{err}");
    assert!(!png.exists());
    let fixed = [
        "map",
        m,
        "--x",
        "b",
        "--y",
        "k2",
        "--z",
        "zs_peak",
        "--where",
        "dead_band=0.05",
    ];
    plot_cmd(&[fixed.as_slice(), &["--out", p]].concat()).success();
    assert!(png.exists());
}
