//! The profile road (`[road] kind = "profile"`): a sampled 1 − cos bump converges on the
//! bump road at second order in the spacing, every continuous law on a kerb profile meets
//! the frozen-region RK4, the response is homogeneous in the height, and the road file is
//! read from CSV or Parquet, named in errors, and part of the spec's identity.

use crate::util::*;
use respmap::road::profile::ProfileRoad;
use respmap::road::RoadShape;

/// A 1 − cos bump of `height` m over `length` m sampled at `pieces` + 1 stations, then flat
/// to 30 m, at `speed` m/s.
fn sampled_bump(height: f64, length: f64, pieces: usize, speed: f64) -> RoadShape {
    let mut x: Vec<f64> = (0..=pieces)
        .map(|i| length * i as f64 / pieces as f64)
        .collect();
    let mut z: Vec<f64> = x
        .iter()
        .map(|&s| 0.5 * height * (1.0 - (2.0 * std::f64::consts::PI * s / length).cos()))
        .collect();
    x.push(30.0);
    z.push(0.0);
    RoadShape::Profile(std::sync::Arc::new(ProfileRoad::new(x, z, speed).unwrap()))
}

/// The exact response to the piecewise-linear interpolant differs from the bump's by
/// O(spacing²): doubling the samples divides the gap by about four, on both layouts, for
/// the passive law and two switching ones (sliding included), and at 1 600 pieces over 2 m
/// the four target metrics are within 5e-6 of the bump road's.
#[test]
fn a_sampled_bump_converges_on_the_bump_road_at_second_order() {
    let (h, length, speed) = (0.05, 2.0, 10.0);
    let mut worst: f64 = 0.0;
    for layout in ["shen-isd", "conventional"] {
        for law in [Law::Passive, Law::OnOff, Law::Skyhook] {
            let bump = RoadShape::Bump { length, speed };
            let exact = step_response(&road_job(layout, law, bump, h, 3.0))
                .unwrap()
                .metrics;
            let gap = |pieces: usize| -> f64 {
                let road = sampled_bump(h, length, pieces, speed);
                let m = step_response(&road_job(layout, law, road, h, 3.0))
                    .unwrap()
                    .metrics;
                assert_eq!(m.switches, exact.switches, "{layout} {law:?} {pieces}");
                assert_eq!(m.sliding, exact.sliding, "{layout} {law:?} {pieces}");
                TARGETS
                    .iter()
                    .map(|k| ((metric(&m, k) - metric(&exact, k)) / metric(&exact, k)).abs())
                    .fold(0.0, f64::max)
            };
            let (coarse, fine) = (gap(800), gap(1600));
            eprintln!("{layout} {law:?}: gap {coarse:.2e} at 800 pieces, {fine:.2e} at 1600");
            assert!(
                fine < coarse / 3.0 && fine > coarse / 5.0,
                "{layout} {law:?}: {coarse:.2e} → {fine:.2e} is not second order"
            );
            assert!(fine <= 5e-6, "{layout} {law:?}: {fine:.2e}");
            worst = worst.max(fine);
        }
    }
    eprintln!("sampled bump against the bump road: worst {worst:.2e} at 1600 pieces");
}

/// The five continuous laws (with an asymmetric damper on half the cases) on the kerb
/// profile at 6 and 15 m/s, on three layouts, against the frozen-region RK4 that steps to
/// every station: the masses' states within 1e-9 of the road's height.
#[test]
fn continuous_laws_on_a_profile_meet_the_independent_integrator() {
    let times = [0.1, 0.25, 0.5, 1.0, 1.5, 2.0, 3.0];
    let mut worst: f64 = 0.0;
    let laws = [
        Law::Skyhook,
        Law::Groundhook,
        Law::Hybrid,
        Law::Add,
        Law::MixedShAdd,
    ];
    for (case, law) in laws.iter().cycle().take(10).enumerate() {
        let layout = ["shen-isd", "conventional", "series-inerter"][case % 3];
        let speed = if case % 2 == 0 { 6.0 } else { 15.0 };
        let mut j = road_job(layout, *law, kerb_profile(speed), 0.06, 3.0);
        if case >= 5 {
            j.values[Param::ReboundRatio.index()] = 1.8;
        }
        let err = crate::laws::frozen_error(&j, &times);
        eprintln!("{law:?} on {layout} at {speed} m/s, case {case}: {err:.2e}");
        assert!(err <= 1e-9, "{law:?} on {layout} at {speed} m/s: {err:.2e}");
        worst = worst.max(err);
    }
    eprintln!("continuous laws on the kerb profile against frozen-region RK4: worst {worst:.2e}");
}

/// Laws without a dead band are homogeneous: twice the profile's height gives twice every
/// amplitude and the same switches, to rounding (on-off and skyhook, both layouts).
#[test]
fn a_profile_response_is_homogeneous_in_its_height() {
    for layout in ["shen-isd", "conventional"] {
        for law in [Law::Passive, Law::OnOff, Law::Skyhook] {
            let one = step_response(&road_job(layout, law, kerb_profile(10.0), 0.06, 2.0))
                .unwrap()
                .metrics;
            let two = step_response(&road_job(layout, law, kerb_profile(10.0), 0.12, 2.0))
                .unwrap()
                .metrics;
            assert_eq!(one.switches, two.switches, "{layout} {law:?}");
            for k in TARGETS {
                let (a, b) = (metric(&one, k), metric(&two, k));
                assert!(
                    (b - 2.0 * a).abs() <= 1e-10 * b.abs(),
                    "{layout} {law:?} {k}: {a} then {b}"
                );
            }
        }
    }
}

const KERB_CSV: &str = "x,z\n0.0,0.10\n1.0,0.10\n1.15,0.16\n2.8,0.16\n2.95,0.10\n6.0,0.10\n";

fn profile_spec(dir: &std::path::Path, file: &str, extra: &str) -> std::path::PathBuf {
    write(
        dir,
        "kerb.toml",
        &format!(
            "name = \"kerb\"\n[control]\nlaw = \"on-off\"\n[road]\nkind = \"profile\"\nfile = \"{file}\"\nspeed = 12.0\n[time]\n{extra}[sweep]\nb = [0.0, 220.0, 500.0]\n"
        ),
    )
}

/// A CSV profile runs: the horizon defaults to the profile's length over the speed (6 m at
/// 12 m/s), heights are taken from the first sample (an offset of 0.1 m changes nothing),
/// and the same samples from Parquet give the same bytes.
#[test]
fn a_csv_or_parquet_profile_runs_from_its_start() {
    let dir = tempfile::tempdir().unwrap();
    write(dir.path(), "kerb.csv", KERB_CSV);
    let spec = profile_spec(dir.path(), "kerb.csv", "");
    let plan = stdout(
        &bin()
            .args(["plan", spec.to_str().unwrap()])
            .assert()
            .success(),
    );
    assert!(
        plan.contains("profile kerb.csv (6 samples over 6 m at 12 m/s, largest height 0.06")
            && plan
                .contains("horizon the profile's length over each point's speed (0.5 s at 12 m/s)"),
        "{plan}"
    );
    let out = dir.path().join("out");
    run_args(&spec, &out, &[]).success();
    let csv_map = std::fs::read(out.join("kerb/time.parquet")).unwrap();
    let t = respmap::io::parquet::read_parquet(&out.join("kerb/time.parquet")).unwrap();
    assert!(str_col(&t, "status").iter().all(|s| s == "ok"));
    // The same road without the offset, through the engine: the same zs_peak.
    let mut j = road_job("shen-isd", Law::OnOff, kerb_profile_plain(), 0.06, 0.5);
    j.values[Param::B.index()] = 220.0;
    let m = step_response(&j).unwrap().metrics;
    let zs = f64_col(&t, "zs_peak")[1].unwrap();
    assert!(
        (zs - m.zs_peak).abs() <= 1e-13 * zs,
        "{zs} vs {}",
        m.zs_peak
    );

    // The same samples as Parquet.
    let (x, z) = csv_samples(KERB_CSV);
    use respmap::io::parquet::{ColData, Column, ParquetOut};
    let cols = vec![
        Column::new("x", false, ColData::F64(x.into_iter().map(Some).collect())),
        Column::new("z", false, ColData::F64(z.into_iter().map(Some).collect())),
    ];
    let mut w = ParquetOut::create(&dir.path().join("kerb.parquet"), &cols, &[]).unwrap();
    w.write_group(&cols).unwrap();
    w.finish().unwrap();
    let spec = profile_spec(dir.path(), "kerb.parquet", "");
    let out2 = dir.path().join("out2");
    run_args(&spec, &out2, &[]).success();
    let a = respmap::io::parquet::read_parquet(&out.join("kerb/time.parquet")).unwrap();
    let b = respmap::io::parquet::read_parquet(&out2.join("kerb/time.parquet")).unwrap();
    for name in [
        "zs_peak",
        "acc_rms",
        "travel_peak",
        "tyre_force_rms",
        "settling_time",
    ] {
        assert_eq!(f64_col(&a, name), f64_col(&b, name), "{name}");
    }
    assert!(!csv_map.is_empty());
}

/// The kerb of `KERB_CSV` from 0 (the file's heights less its first).
fn kerb_profile_plain() -> RoadShape {
    let x = vec![0.0, 1.0, 1.15, 2.8, 2.95, 6.0];
    let z = vec![0.0, 0.0, 0.06, 0.06, 0.0, 0.0];
    RoadShape::Profile(std::sync::Arc::new(ProfileRoad::new(x, z, 12.0).unwrap()))
}

/// What is not a profile is exit 2 naming road.file and, where it has one, the row (and
/// the CSV line), with nothing written.
#[test]
fn a_file_that_is_not_a_profile_is_named_with_its_row() {
    let cases: &[(&str, &str, &str)] = &[
        ("missing.csv", "", "road.file: cannot read"),
        ("one.csv", "x,z\n0.0,0.0\n", "road.file: one.csv: has 1 sample(s)"),
        (
            "back.csv",
            "x,z\n0.0,0.0\n1.0,0.01\n\n0.5,0.0\n",
            "road.file: back.csv: row 3: x = 0.5 m does not increase from the previous row's 1 m; stations must increase strictly (line 5)",
        ),
        (
            "text.csv",
            "x,z\n0.0,0.0\n1.0,abc\n",
            "road.file: row 2 (line 3): z = \"abc\" is not a number",
        ),
        ("nan.csv", "x,z\n0.0,0.0\n1.0,NaN\n", "road.file: nan.csv: row 2: z is not a finite number"),
        ("noz.csv", "x,height\n0.0,0.0\n", "has no column z"),
        (
            "ragged.csv",
            "x,z\n0.0,0.0\n1.0,0.01,7\n",
            "road.file: row 2 (line 3) has 3 fields under a header of 2; give every row the header's columns",
        ),
        (
            "twice.csv",
            "x,z,z\n0.0,0.0,0.0\n",
            "its header \"x,z,z\" names column z twice",
        ),
        ("flat.csv", "x,z\n0.0,0.1\n1.0,0.1\n", "a flat road moves nothing"),
        ("road.txt", "x,z\n0.0,0.0\n1.0,0.1\n", "expected a .csv file"),
        ("bad.parquet", "not parquet", "road.file: cannot be read as Parquet"),
    ];
    for (file, body, want) in cases {
        let dir = tempfile::tempdir().unwrap();
        if !body.is_empty() {
            write(dir.path(), file, body);
        }
        let spec = profile_spec(dir.path(), file, "");
        let out = dir.path().join("out");
        let a = run_args(&spec, &out, &[]).code(2);
        let err = String::from_utf8(a.get_output().stderr.clone()).unwrap();
        assert!(err.contains(want), "{file}: {err:?} does not say {want:?}");
        assert_eq!(err.trim().lines().count(), 1, "one-line error: {err:?}");
        assert!(!out.exists(), "{file} wrote output");
    }
    // Keys of other kinds, and a profile without its keys.
    let dir = tempfile::tempdir().unwrap();
    for (text, want) in [
        (
            "name = \"x\"\n[road]\nkind = \"profile\"\nspeed = 10.0\n[time]\n",
            "road.file: a profile road needs its file",
        ),
        (
            "name = \"x\"\n[road]\nkind = \"profile\"\nfile = \"a.csv\"\n[time]\n",
            "road.speed: a profile road needs its speed in m/s",
        ),
        (
            "name = \"x\"\n[road]\nkind = \"bump\"\nheight = 0.05\nlength = 2.0\nspeed = 10.0\nfile = \"a.csv\"\n[time]\n",
            "road.file: applies to kind = \"profile\" only",
        ),
    ] {
        let spec = write(dir.path(), "k.toml", text);
        let a = run_args(&spec, &dir.path().join("out"), &[]).code(2);
        let err = String::from_utf8(a.get_output().stderr.clone()).unwrap();
        assert!(err.contains(want), "{err:?} does not say {want:?}");
    }
}

/// The road file is part of the spec's identity: the same spec over a changed file is
/// another spec (nightly reruns it, chunks and `best` tell them apart).
#[test]
fn a_changed_road_file_is_another_spec() {
    let dir = tempfile::tempdir().unwrap();
    write(dir.path(), "kerb.csv", KERB_CSV);
    let spec = profile_spec(dir.path(), "kerb.csv", "duration = 1.0\n");
    let sha = || {
        let sf = respmap::spec::SpecFile::read(spec.to_str().unwrap()).unwrap();
        let plan = respmap::plan::Plan::new(&sf, 1000).unwrap();
        respmap::jobs::run::plan_sha256(&plan)
    };
    let first = sha();
    assert_eq!(sha(), first);
    write(dir.path(), "kerb.csv", &KERB_CSV.replace("0.16", "0.17"));
    assert_ne!(sha(), first);
    // The map names the identity it came from.
    let out = dir.path().join("out");
    run_args(&spec, &out, &[]).success();
    let (meta, _) = respmap::io::parquet::read_footer(&out.join("kerb/time.parquet")).unwrap();
    assert_eq!(meta["respmap.spec_sha256"], sha());
}

/// The stations and heights of a CSV profile with the header `x,z` (the tests' own reading,
/// not the plan's).
fn csv_samples(text: &str) -> (Vec<f64>, Vec<f64>) {
    text.lines()
        .skip(1)
        .map(|l| {
            let mut c = l.split(',').map(|v| v.parse::<f64>().unwrap());
            (c.next().unwrap(), c.next().unwrap())
        })
        .unzip()
}

/// The measured-style road of `sweeps/measured-road.csv` at `speed` m/s.
fn measured_road(speed: f64) -> RoadShape {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("sweeps/measured-road.csv");
    let (x, z) = csv_samples(&std::fs::read_to_string(path).unwrap());
    RoadShape::Profile(std::sync::Arc::new(ProfileRoad::new(x, z, speed).unwrap()))
}

/// Every law on both layouts over the measured-style road, with stops and lift-off and an
/// asymmetric damper on half the points: no status row. Among them the point of the
/// benchmark map whose slide on z_s' = 0 ends at c_min at a pothole's edge, where z_s'
/// leaves zero through its third derivative (its value and slope are below the state's
/// rounding there, and the search for its next zero used to stall at the start).
#[test]
fn the_measured_road_has_no_holes() {
    let road = measured_road(15.0);
    let mut j = road_job("shen-isd", Law::OnOff, road.clone(), 0.0, 5.0);
    j.height = match &road {
        RoadShape::Profile(p) => p.scale(),
        _ => unreachable!(),
    };
    j.values[Param::B.index()] = 220.0 + 46.0 * 780.0 / 63.0;
    j.values[Param::K2.index()] = 16681.005372000593;
    let m = step_response(&j).expect("the pothole's slide exit");
    assert!(
        m.metrics.sliding > 0 && m.metrics.switches > 100,
        "{:?}",
        m.metrics
    );
    let height = j.height;
    let mut rows = 0;
    for layout in ["shen-isd", "conventional"] {
        for law in Law::ALL {
            for (b, ratio) in [(0.0, 1.0), (500.0, 1.6)] {
                let mut j = road_job(layout, law, road.clone(), height, 4.0);
                j.values[Param::B.index()] = b;
                j.values[Param::ReboundRatio.index()] = ratio;
                j.values[Param::StopGap.index()] = 0.03;
                j.values[Param::KStop.index()] = 5e5;
                j.struts = respmap::engine::Struts {
                    stops: true,
                    lift_off: true,
                };
                if let Err(e) = step_response(&j) {
                    panic!("{layout} {law:?} b {b} ratio {ratio}: {e}");
                }
                rows += 1;
            }
        }
    }
    assert_eq!(rows, 2 * Law::ALL.len() * 2);
}

/// The profile's speed is a sweep axis (`profile_speed`, a column null on other roads): each
/// point drives the same samples at its own speed, to the profile's end unless the spec
/// sets a horizon, and equals the spec run at that one speed.
#[test]
fn the_profile_speed_is_a_sweep_axis() {
    let dir = tempfile::tempdir().unwrap();
    write(dir.path(), "kerb.csv", KERB_CSV);
    let swept = write(
        dir.path(),
        "swept.toml",
        "name = \"swept\"\n[control]\nlaw = \"on-off\"\n[road]\nkind = \"profile\"\nfile = \"kerb.csv\"\n[time]\n[sweep]\nprofile_speed = [6.0, 12.0, 24.0]\n",
    );
    run_args(&swept, &dir.path().join("out"), &[]).success();
    let t = respmap::io::parquet::read_parquet(&dir.path().join("out/swept/time.parquet")).unwrap();
    let durations: Vec<f64> = f64_col(&t, "duration")
        .into_iter()
        .map(Option::unwrap)
        .collect();
    assert_eq!(durations, vec![1.0, 0.5, 0.25]);
    assert_eq!(
        f64_col(&t, "profile_speed"),
        vec![Some(6.0), Some(12.0), Some(24.0)]
    );
    for (k, speed) in [6.0, 12.0, 24.0].into_iter().enumerate() {
        let one = write(
            dir.path(),
            "one.toml",
            &format!("name = \"one\"\n[control]\nlaw = \"on-off\"\n[road]\nkind = \"profile\"\nfile = \"kerb.csv\"\nspeed = {speed:?}\n[time]\n"),
        );
        let out = dir.path().join(format!("one{k}"));
        run_args(&one, &out, &[]).success();
        let u = respmap::io::parquet::read_parquet(&out.join("one/time.parquet")).unwrap();
        for name in ["zs_peak", "acc_rms", "tyre_force_rms", "duration"] {
            assert_eq!(
                f64_col(&u, name)[0],
                f64_col(&t, name)[k],
                "{name} at {speed} m/s"
            );
        }
    }
    // Another road's map has the column, null.
    let bump = write(
        dir.path(),
        "bump.toml",
        "name = \"bump\"\n[road]\nkind = \"bump\"\nheight = 0.05\nlength = 2.0\nspeed = 10.0\n[time]\nduration = 1.0\n",
    );
    run_args(&bump, &dir.path().join("outb"), &[]).success();
    let b = respmap::io::parquet::read_parquet(&dir.path().join("outb/bump/time.parquet")).unwrap();
    assert_eq!(f64_col(&b, "profile_speed"), vec![None]);
}

/// The point of the 60 s ISO 8608 benchmark map (scripts/bench_iso8608: class C, 1.2 km at
/// 20 m/s) where z_s' left zero 17 ns before a station: the piece ended with the factor
/// still inside the rounding of its particular part, which used to read as a crossing at the
/// start, again and again (Zeno). The road is the benchmark's, written by the same script.
#[test]
fn a_factor_inside_its_rounding_at_a_station_is_no_crossing() {
    let dir = tempfile::tempdir().unwrap();
    let road = dir.path().join("road.csv");
    let script =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scripts/make_road_profile.py");
    let ok = std::process::Command::new("python3")
        .arg(script)
        .args(["--class", "C", "--length", "1200", "--no-features", "--out"])
        .arg(&road)
        .status()
        .expect("python3 runs the road script");
    assert!(ok.success());
    let (x, z) = csv_samples(&std::fs::read_to_string(&road).unwrap());
    let p = ProfileRoad::new(x, z, 20.0).unwrap();
    let mut j = road_job(
        "shen-isd",
        Law::OnOff,
        RoadShape::Profile(p.clone().into()),
        p.scale(),
        60.0,
    );
    j.values[Param::B.index()] = 678.0952380952381;
    j.values[Param::K2.index()] = 20025.681360431186;
    let m = step_response(&j).expect("no Zeno at 54.68 s").metrics;
    assert!(m.switches > 1000, "{m:?}");
}

/// A CSV profile written with a UTF-8 byte-order mark (as spreadsheets save it) is the same
/// road as without one: the same map.
#[test]
fn a_byte_order_mark_is_read_as_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let body = "x,z\n0.0,0.0\n1.0,0.0\n1.2,0.05\n3.0,0.05\n";
    write(dir.path(), "plain.csv", body);
    std::fs::write(
        dir.path().join("bom.csv"),
        [b"\xEF\xBB\xBF".as_slice(), body.as_bytes()].concat(),
    )
    .unwrap();
    let mut maps = vec![];
    for file in ["plain.csv", "bom.csv"] {
        let spec = profile_spec(dir.path(), file, "");
        let out = dir.path().join(format!("out-{file}"));
        run_args(&spec, &out, &[]).success();
        let name = std::fs::read_dir(&out)
            .unwrap()
            .next()
            .unwrap()
            .unwrap()
            .path();
        let t = respmap::io::parquet::read_parquet(&name.join("time.parquet")).unwrap();
        maps.push((f64_col(&t, "zs_peak"), str_col(&t, "status")));
    }
    assert_eq!(maps[0], maps[1]);
    assert!(maps[0].1.iter().all(|s| s == "ok"), "{:?}", maps[0].1);
}
