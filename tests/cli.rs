//! The binary as a user meets it: threads, bad input, failed physics, plan, simulate.

#[allow(unused_imports)]
use crate::util::*;

const SMALL: &str = include_str!("specs/small.toml");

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
        (&format!("name = \"{}\"\n[time]\n", "a".repeat(300)), "name: is 300 characters; at most 200"),
        // The random road's realisations are sized before they are sampled.
        ("name = \"x\"\n[road]\nkind = \"iso8608\"\nclass = \"C\"\nspeed = 20.0\n[time]\nduration = 1e19\n", "time.duration: the road's 4 realisation(s)"),
        // serde's type errors name the key, in a user's words (no internal type names).
        ("name = \"x\"\nmodel = 944.0\n[time]\n", "model: number `944.0`, expected the [model] table"),
        ("name = \"x\"\n[model]\nc = \"abc\"\n[time]\n", "model.c: string \"abc\", expected a number"),
        ("name = \"x\"\n[model]\nc = 1.0\nc = 2.0\n[time]\n", "model.c: duplicate key"),
        // A date-time is named as one (toml hands it to serde as a map with a private key).
        ("name = 1979-05-27\n[time]\n", "name: date-time, expected a string"),
        ("name = \"x\"\n[model]\nc = 1979-05-27T07:32:00Z\n[time]\n", "model.c: date-time, expected a number"),
        ("name = \"x\"\n[model]\nc = { a = 1 }\n[time]\n", "model.c: table, expected a number"),
        ("name = \"x\"\nsweep = 1979-05-27\n[time]\n", "sweep: date-time, expected a table"),
        ("name = \"x\"\n[time]\n[[chart]]\nkind = \"map\"\nwhere = 1979-05-27\n", "chart[0].where: date-time, expected a table"),
        ("name = \"x\"\n[time]\n[sweep]\nb = [1979-05-27]\n", "sweep.b: expected a number, got date-time"),
        ("name = \"x\"\n[time]\n[frequency]\npoints = 1.5\n", "frequency.points: number `1.5`, expected a whole number"),
        ("name = \"x\"\n[time]\n[[chart]]\nkind = \"map\"\n[[chart]]\nkind = 3\n", "chart[1].kind: integer `3`, expected a string"),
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
        ("name = \"x\"\n[road]\nkind = \"iso8608\"\nclass = \"C\"\nspeed = 20.0\n[time]\ndt = 1e-4\n", "time.dt: sets the RK4 step of a law the exact path cannot take"),
        ("name = \"x\"\n[control]\nlaw = \"sky\"\n[time]\n", "control.law"),
        ("name = \"x\"\n[model]\nc_min = 2000.0\n[time]\n", "c_min/c_max"),
        ("name = \"x\"\n[time]\n[sweep]\nb = { start = 0.0, stop = 1.0, steps = 0 }\n", "sweep.b: steps must be at least 1"),
        ("name = \"x\"\n[time]\n[sweep]\nb = []\n", "sweep.b"),
        ("name = \"x\"\n[time]\n[sweep]\nk2 = { start = 0.0, stop = 1e5, steps = 3, spacing = \"log\" }\n", "sweep.k2"),
        ("name = \"x\"\n[time]\nduration = 0.0\n", "time.duration"),
        ("name = \"x\"\n[model]\nlayout = \"macpherson\"\n[time]\n", "model.layout"),
        ("name = \"x\"\n[control]\nlaw = \"skyhook-ish\"\n[time]\n", "control.law"),
        ("name = \"x\"\n[control]\nsensor = \"gyro\"\n[time]\n", "control.sensor"),
        ("name = \"x\"\n[road]\nkind = \"kerb\"\n[time]\n", "road.kind: unknown road kind \"kerb\"; expected \"step\", \"bump\", \"sine\", \"profile\" or \"iso8608\""),
        ("name = \"x\"\n[road]\nkind = \"bump\"\n[time]\n", "road.height: a bump road needs its height in m"),
        ("name = \"x\"\n[road]\nkind = \"bump\"\nheight = 0.05\nspeed = 10.0\n[time]\n", "road.length: a bump road needs its length in m"),
        ("name = \"x\"\n[road]\nkind = \"bump\"\nheight = 0.05\nlength = 2.0\nspeed = -1.0\n[time]\n", "road.speed: must be a positive finite speed in m/s, got -1"),
        ("name = \"x\"\n[road]\nkind = \"sine\"\namplitude = 0.01\n[time]\n", "road.frequency: a sine road needs its frequency in Hz"),
        ("name = \"x\"\n[road]\nkind = \"sine\"\namplitude = 0.01\nfrequency = 2.0\nheight = 0.02\n[time]\n", "road.height: applies to kind = \"step\" and kind = \"bump\" only"),
        ("name = \"x\"\n[road]\nlength = 2.0\n[time]\n", "road.length: applies to kind = \"bump\" only"),
        ("name = \"x\"\n[control]\ndelay = 0.015\n[time]\n", "control.delay: applies to the on-off law only (this spec's law is passive)"),
        ("name = \"x\"\n[control]\nlaw = \"on-off\"\ndelay = -0.01\n[time]\n", "control.delay: must be zero or positive (s), got -0.01"),
        ("name = \"x\"\n[control]\nlaw = \"skyhook\"\n[time]\n[sweep]\ndelay = [0.0, 0.01]\n", "sweep.delay: applies to the on-off law only"),
        ("name = \"x\"\n[control]\nlaw = \"on-off\"\ndelay = 0.01\n[frequency]\n", "control.delay: applies to the time job"),
        ("name = \"x\"\n[model]\nrebound_ratio = 0.0\n[time]\n", "model.rebound_ratio: must be a positive factor, got 0"),
        ("name = \"x\"\n[model]\nstop_gap = 0.05\n[time]\n", "model.stop_gap: an end stop needs its stiffness: set model.k_stop"),
        ("name = \"x\"\n[model]\nk_stop = 1e6\n[time]\n", "model.k_stop: is the end stops' stiffness: set model.stop_gap too"),
        ("name = \"x\"\n[model]\nstop_gap = -0.01\nk_stop = 1e6\n[time]\n", "model.stop_gap: must be zero or positive (m), got -0.01"),
        ("name = \"x\"\n[model]\nk_stop = 1e6\n[time]\n[sweep]\nstop_gap = [0.02, -0.01]\n", "sweep.stop_gap"),
        ("name = \"x\"\n[model]\nstop_gap = 0.02\nk_stop = 1e6\n[frequency]\n", "model.stop_gap: applies to the time job"),
        ("name = \"x\"\n[model]\ntyre_lift_off = true\n[time]\n[frequency]\n", "model.tyre_lift_off: applies to the time job"),
        ("name = \"x\"\n[model]\ntyre_lift_off = 1\n[time]\n", "model.tyre_lift_off"),
        ("name = \"x\"\n[time]\n[sweep]\ntyre_lift_off = [0, 2]\n", "sweep.tyre_lift_off: is a switch: true or false (1 or 0), got 2"),
        ("name = \"x\"\n[time]\n[frequency]\n[sweep]\ntyre_lift_off = [false, true]\n", "sweep.tyre_lift_off: applies to the time job"),
        ("name = \"x\"\n[time]\n[sweep]\nbump_speed = [5.0, 10.0]\n", "sweep.bump_speed: is a sweep axis of the time job's bump road only"),
        ("name = \"x\"\n[time]\n[sweep]\nprofile_speed = [5.0, 10.0]\n", "sweep.profile_speed: is a sweep axis of the time job's profile road only"),
        ("name = \"x\"\n[road]\nkind = \"bump\"\nheight = 0.05\nspeed = 10.0\n[time]\n[sweep]\nbump_length = [0.0, 2.0]\n", "sweep.bump_length: must be positive (m), got 0"),
        ("name = \"x\"\n[model]\nrebound_ratio = 2.0\n[time]\n[frequency]\n", "model.rebound_ratio: applies to the time job"),
        ("name = \"x\"\n[frequency]\nmethod = \"shooting\"\n", "frequency.method: unknown method \"shooting\""),
        ("name = \"x\"\n[frequency]\namplitude = 0.01\n", "frequency.amplitude: applies to method = \"periodic\""),
        ("name = \"x\"\n[frequency]\nmethod = \"periodic\"\namplitude = 0.0\n", "frequency.amplitude: must be a positive sine amplitude in m, got 0"),
        ("name = \"x\"\n[frequency]\n[sweep]\namplitude = [0.01, 0.02]\n", "sweep.amplitude: is a sweep axis of the periodic frequency job only"),
        ("name = \"x\"\n[frequency]\nmethod = \"periodic\"\n[sweep]\namplitude = [0.01, -0.02]\n", "sweep.amplitude: must be positive (m), got -0.02"),
        ("name = \"x\"\n[control]\nlaw = \"on-off\"\ndelay = 0.01\n[frequency]\nmethod = \"periodic\"\n", "control.delay: the periodic frequency job has no delayed damper"),
        ("name = \"x\"\n[model]\nstop_gap = 0.02\nk_stop = 1e6\n[road]\nkind = \"iso8608\"\nclass = \"C\"\nspeed = 20.0\n[frequency]\nmethod = \"periodic\"\n[rms]\n", "model.stop_gap: applies to the time job and the periodic frequency job"),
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
        ("name = \"x\"\n[road]\nkind = \"iso8608\"\nclass = \"C\"\nspeed = 20.0\nspacing = 0.1\n[time]\n", "road.spacing: must be a station spacing in (0, 0.05] m"),
        ("name = \"x\"\n[road]\nkind = \"iso8608\"\nclass = \"C\"\nspeed = 20.0\nspacing = 0.01\n[rms]\n", "road.spacing: applies to the time-domain random road only"),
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

/// A short horizon with no step set is not blamed on the step: unset, it follows the horizon.
#[test]
fn a_short_horizon_needs_no_step() {
    // A horizon of 1e-6 s, far below RK4's step: the exact engine answers, with the closed
    // forms of the step's first instants: the tyre force's peak is k_t h at 0+, and the
    // travel, led by the wheel (z_u'' = k_t h / m_u while every velocity is still zero), is
    // k_t h T² / (2 m_u) at T to O(T³).
    let dir = tempfile::tempdir().unwrap();
    let spec = write(
        dir.path(),
        "s.toml",
        "name = \"short\"\n[control]\nlaw = \"skyhook\"\n[time]\nduration = 1e-6\n",
    );
    let out = dir.path().join("o");
    run_args(&spec, &out, &[]).success();
    let t = respmap::io::parquet::read_parquet(&out.join("short/time.parquet")).unwrap();
    assert_eq!(str_col(&t, "status"), vec!["ok"]);
    let (kt, h, mu, horizon) = (200e3, 0.02, 50.0, 1e-6);
    let tyre = f64_col(&t, "tyre_force_peak")[0].unwrap();
    assert!((tyre - kt * h).abs() <= 1e-9 * kt * h, "{tyre}");
    let travel = f64_col(&t, "travel_peak")[0].unwrap();
    let want = kt * h * horizon * horizon / (2.0 * mu);
    assert!((travel - want).abs() <= 1e-4 * want, "{travel} vs {want}");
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
    // b = 0 and k2 = 0 with a passive c = 0 leave the inerter node floating: that row is a
    // status with null metrics. With k2 = 1000 the branch (b = 0) carries no force and the
    // car is the undamped two-mass k1–k_t chain, whose step response is a sum of two cosines:
    // its zs_peak over 5 s against that closed form, sampled every 1 µs and refined.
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
    let t = respmap::io::parquet::read_parquet(&out.join("f/time.parquet")).unwrap();
    let status = str_col(&t, "status");
    assert!(status[0].starts_with("node b floats"), "{status:?}");
    assert_eq!(status[1], "ok");
    assert_eq!(f64_col(&t, "zs_peak")[0], None);
    assert_eq!(i64_col(&t, "switches")[0], None);
    // M y'' + K y = 0, y(0) = −h (1, 1), y'(0) = 0 about the static state z = h.
    let (ms, mu, k1, kt, h) = (350.0f64, 50.0f64, 42e3f64, 200e3f64, 0.02f64);
    let (a, b, d) = (k1 / ms, -k1 / ms, (k1 + kt) / mu);
    let c = -k1 / mu;
    // Eigenvalues of M⁻¹K = [[a, b], [c, d]] and their vectors (1, (w² − a)/b).
    let tr = a + d;
    let disc = ((a - d).powi(2) + 4.0 * b * c).sqrt();
    let modes: Vec<(f64, f64)> = [(tr - disc) / 2.0, (tr + disc) / 2.0]
        .iter()
        .map(|&w2| (w2.sqrt(), (w2 - a) / b))
        .collect();
    // Coefficients: y(0) = Σ q_i φ_i with φ_i = (1, r_i).
    let (r1, r2) = (modes[0].1, modes[1].1);
    let q2 = (-h - (-h) * r1) / (r2 - r1);
    let q1 = -h - q2;
    let zs = |t: f64| h + q1 * (modes[0].0 * t).cos() + q2 * (modes[1].0 * t).cos();
    let n = 5_000_000;
    let k = (0..=n)
        .max_by(|&i, &j| zs(i as f64 * 1e-6).total_cmp(&zs(j as f64 * 1e-6)))
        .unwrap();
    let (mut lo, mut hi) = ((k as f64 - 1.0) * 1e-6, (k as f64 + 1.0) * 1e-6);
    for _ in 0..100 {
        let (m1, m2) = (lo + (hi - lo) / 3.0, hi - (hi - lo) / 3.0);
        if zs(m1) < zs(m2) {
            lo = m1
        } else {
            hi = m2
        }
    }
    let want = zs(0.5 * (lo + hi));
    let got = f64_col(&t, "zs_peak")[1].unwrap();
    assert!((got - want).abs() <= 1e-10 * want, "{got} vs {want}");
}

#[test]
fn plan_text_is_stable() {
    let dir = tempfile::tempdir().unwrap();
    let spec = write(dir.path(), "s.toml", SMALL);
    let a = bin()
        .env("RAYON_NUM_THREADS", "2")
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

/// Every file of every shipped sweep and fixture names each column once (pandas and Polars
/// refuse a file with a repeated name).
#[test]
fn every_map_names_each_column_once() {
    let mut seen = 0;
    for p in spec_files() {
        // Fragments (a network to include) are not specs.
        let Ok(sf) = respmap::spec::SpecFile::read(p.to_str().unwrap()) else {
            continue;
        };
        let Ok(plan) = respmap::plan::Plan::new(&sf, respmap::plan::DEFAULT_MAX_POINTS) else {
            continue;
        };
        for stem in respmap::jobs::files::stems(&plan) {
            let cols = respmap::jobs::files::schema_of(&plan, stem);
            let mut names: Vec<&str> = cols.iter().map(|c| c.name.as_str()).collect();
            let n = names.len();
            names.sort_unstable();
            names.dedup();
            assert_eq!(names.len(), n, "{} {stem}: a repeated column", p.display());
            seen += 1;
        }
    }
    assert!(seen > 15, "{seen} files checked");
}

/// The short flags of cargo and ripgrep: `-o` the output, `-j` the threads, `-q` quiet; the
/// same map as the long spellings. `best` names the maps' folder `-o/--out` as `run` does
/// (`--results` still works), and a Pareto file given to `--out` is told where it goes.
#[test]
fn short_flags_and_one_name_for_the_maps_folder() {
    let dir = tempfile::tempdir().unwrap();
    let spec = write(dir.path(), "s.toml", SMALL);
    let s = spec.to_str().unwrap();
    let long = dir.path().join("long");
    run_args(&spec, &long, &["--threads", "1"]).success();
    let short = dir.path().join("short");
    let a = bin()
        .args(["run", s, "-q", "-j", "2", "-o"])
        .arg(&short)
        .assert()
        .success();
    assert!(a.get_output().stderr.is_empty());
    let read = |d: &std::path::Path| std::fs::read(d.join("small/time.parquet")).unwrap();
    assert_eq!(read(&long), read(&short));
    for flag in ["-o", "--out", "--results"] {
        let a = bin()
            .args(["best", s, "--minimize", "zs_peak", flag])
            .arg(&short)
            .assert()
            .success();
        // The map was current: nothing ran, nothing was said on stderr.
        assert!(a.get_output().stderr.is_empty(), "{flag}");
        assert!(stdout(&a).contains("the best is point"), "{flag}");
    }
    let e = bin()
        .args([
            "best",
            s,
            "--pareto",
            "zs_peak,acc_rms",
            "--out",
            "front.parquet",
        ])
        .current_dir(dir.path())
        .assert()
        .code(2);
    let msg = String::from_utf8_lossy(&e.get_output().stderr).to_string();
    assert!(
        msg.contains("--out: front.parquet is a file name") && msg.contains("--pareto-out"),
        "{msg}"
    );
    let front = dir.path().join("front.parquet");
    bin()
        .args(["best", s, "--pareto", "zs_peak,acc_rms", "-o"])
        .arg(&short)
        .arg("--pareto-out")
        .arg(&front)
        .assert()
        .success();
    assert!(front.exists());
}

/// Every subcommand's help ends with examples, each a real command line of respmap.
#[test]
fn every_subcommand_shows_examples() {
    for cmd in [
        &["run"][..],
        &["status"],
        &["merge"],
        &["nightly"],
        &["best"],
        &["plan"],
        &["simulate"],
        &["plot", "map"],
        &["plot", "history"],
        &["plot", "frf"],
    ] {
        let a = bin().args(cmd).arg("--help").assert().success();
        let text = stdout(&a);
        let examples = text
            .split("Examples:\n")
            .nth(1)
            .unwrap_or_else(|| panic!("{cmd:?}: {text}"));
        let want = format!("  respmap {} ", cmd.join(" "));
        assert!(
            examples.lines().all(|l| l.starts_with(&want)),
            "{cmd:?}: {examples}"
        );
    }
}

/// `simulate` drives a random road's realisation as the time job does (warm-up and record):
/// the RMS of its sampled body acceleration over the record is the map's acc_rms, the
/// realisations differ, and `--realisation` on a road that has none is refused by name.
#[test]
fn simulate_drives_a_random_roads_realisation() {
    let dir = tempfile::tempdir().unwrap();
    let text = "name = \"r\"\n[control]\nlaw = \"on-off\"\n[road]\nkind = \"iso8608\"\nclass = \"C\"\nspeed = 20.0\nrealisations = 2\n[time]\nduration = 1.0\n";
    let spec = write(dir.path(), "r.toml", text);
    let s = spec.to_str().unwrap();
    let out = dir.path().join("o");
    run_args(&spec, &out, &[]).success();
    let map = respmap::io::parquet::read_parquet(&out.join("r/time.parquet")).unwrap();
    let history = |r: &str| {
        let a = bin()
            .args(["simulate", s, "--dt-out", "1e-4", "--realisation", r])
            .assert()
            .success();
        let text = stdout(&a);
        let mut lines = text.lines();
        let head: Vec<&str> = lines.next().unwrap().split(',').collect();
        let col = |n: &str| head.iter().position(|h| *h == n).unwrap();
        let (t, zr, a_s) = (col("t"), col("z_r"), col("a_s"));
        lines
            .map(|l| {
                let v: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
                (v[t], v[zr], v[a_s])
            })
            .collect::<Vec<_>>()
    };
    let (h0, h1) = (history("0"), history("1"));
    // Warm-up (5 s) and record (1 s).
    assert!((h0.last().unwrap().0 - 6.0).abs() < 1e-9, "{:?}", h0.last());
    assert!(h0.iter().zip(&h1).any(|(a, b)| (a.1 - b.1).abs() > 1e-4));
    let rms = |h: &[(f64, f64, f64)]| {
        let rec: Vec<&(f64, f64, f64)> = h.iter().filter(|x| x.0 >= 5.0 - 1e-9).collect();
        let sq: f64 = rec
            .windows(2)
            .map(|w| 0.5 * (w[0].2.powi(2) + w[1].2.powi(2)) * (w[1].0 - w[0].0))
            .sum();
        (sq / (rec.last().unwrap().0 - rec[0].0)).sqrt()
    };
    let mean = 0.5 * (rms(&h0) + rms(&h1));
    let want = f64_col(&map, "acc_rms")[0].unwrap();
    assert!((mean - want).abs() <= 2e-3 * want, "{mean} vs {want}");
    let step = write(
        dir.path(),
        "s.toml",
        "name = \"s\"\n[time]\nduration = 1.0\n",
    );
    let e = bin()
        .args(["simulate", step.to_str().unwrap(), "--realisation", "1"])
        .assert()
        .code(2);
    assert!(String::from_utf8_lossy(&e.get_output().stderr)
        .contains("--realisation: names a realisation"));
    let rms_only = write(
        dir.path(),
        "a.toml",
        "name = \"a\"\n[road]\nkind = \"iso8608\"\nclass = \"C\"\nspeed = 20.0\n[rms]\n",
    );
    let e = bin()
        .args(["simulate", rms_only.to_str().unwrap()])
        .assert()
        .code(2);
    assert!(String::from_utf8_lossy(&e.get_output().stderr)
        .contains("time: simulate writes a time history"));
}

/// A metric that overflows although the physics reported no failure (a 1e100 m step with
/// comfort: ∫ a_w⁴ is past the largest double) makes the row a status that names the metric
/// and its value, with null metrics; a 1e300 m step ends with one too.
#[test]
fn a_non_finite_metric_is_a_status_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    let spec = write(
        dir.path(),
        "s.toml",
        "name = \"big\"\n[control]\nlaw = \"skyhook\"\n[road]\nheight = 1e100\n[time]\nduration = 2.0\ncomfort = true\n",
    );
    let out = dir.path().join("o");
    run_args(&spec, &out, &[]).success();
    let t = respmap::io::parquet::read_parquet(&out.join("big/time.parquet")).unwrap();
    let status = str_col(&t, "status");
    assert_eq!(
        status[0], "non-finite metric: vdv came out inf (the physics reported no failure)",
        "{status:?}"
    );
    assert_eq!(f64_col(&t, "vdv")[0], None);
    // At 1e300 m the bound of a hidden a_w peak overflows too: the search for it ends (it
    // halved 2^24 times and hung) and the row is the same status.
    let spec = write(
        dir.path(),
        "h.toml",
        "name = \"huge\"\n[control]\nlaw = \"on-off\"\n[road]\nheight = 1e300\n[time]\nduration = 2.0\ncomfort = true\n",
    );
    run_args(&spec, &out, &[]).success();
    let t = respmap::io::parquet::read_parquet(&out.join("huge/time.parquet")).unwrap();
    let status = str_col(&t, "status");
    assert!(status[0].starts_with("non-finite metric: "), "{status:?}");
}
