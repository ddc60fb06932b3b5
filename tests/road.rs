//! Random roads: H2 RMS against closed forms and the FRF, simulated roads against exact sums.

#[allow(unused_imports)]
use crate::frequency::gains_direct;
use crate::util::*;

use respmap::comfort::Wk;
use respmap::frequency::rms::rms_response;
use respmap::road::RandomRoad;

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

/// The rms map from the command line: the conventional car's travel_rms is the closed form
/// W (m_s + m_u) / (2c), the ISD at b = 0 (no damper left) is `undamped`, and the seed's ISD
/// row is the engine's own value, written as computed.
#[test]
fn run_writes_the_rms_map() {
    let spec = "name = \"r\"\n[road]\nkind = \"iso8608\"\nclass = \"C\"\nspeed = 20.0\n[rms]\n[frequency]\npoints = 20\n[sweep]\nlayout = [\"conventional\", \"shen-isd\"]\nb = [0.0, 220.0]\n";
    let (names, dir, _keep) = crate::frequency::run_and_read("r", spec);
    assert_eq!(names, ["frequency.parquet", "rms.parquet"]);
    let t = respmap::io::parquet::read_parquet(&dir.join("rms.parquet")).unwrap();
    // Rows: (conventional, b 0), (conventional, b 220), (isd, 0), (isd, 220).
    let status = str_col(&t, "status");
    assert_eq!(&status[..2], &["ok", "ok"]);
    assert!(status[2].starts_with("undamped"), "{status:?}");
    assert_eq!(status[3], "ok");
    let travel = f64_col(&t, "travel_rms");
    let want = (class_c().intensity() * 400.0 / (2.0 * 944.0)).sqrt();
    for r in [0, 1] {
        let got = travel[r].unwrap();
        assert!((got - want).abs() <= 1e-9 * want, "{got} vs {want}");
    }
    let v = default_values();
    let isd = Layout::preset("shen-isd").unwrap();
    let m = rms_response(&isd, &v, &class_c(), &Wk::new()).unwrap();
    assert_eq!(f64_col(&t, "acc_wk_rms")[3], Some(m.acc_wk_rms));
}

/// The random road's time job runs each realisation exactly as a profile (stations every
/// 2 cm, the Wk filter as states, the record after the warm-up). Passive ISD on class C at
/// 20 m/s over two 100 s records: the exact RMS values against the expectation of the
/// realisations' own cosines (Σ a_k²/2 |G(iω_k)|², the direct-solve FRF) and against H2,
/// and against the RK4 of the sum of cosines (the smooth road the stations sample).
#[test]
fn random_road_time_job_matches_the_exact_cosine_sum_and_h2() {
    use respmap::road::random::{cosines, realisation, WARM_UP};
    use respmap::road::simulated::{random_response, step_for, Profile};
    let layout = Layout::preset("shen-isd").unwrap();
    let v = default_values();
    let road = class_c();
    let wk = Wk::new();
    let record = 100.0;
    let mut expect = [0.0f64; 4];
    let mut exact = [0.0f64; 4];
    let mut profiles = vec![];
    let mut j = job("shen-isd", Law::Passive, &[]);
    j.comfort = true;
    j.duration = record + WARM_UP;
    j.record_from = WARM_UP;
    for r in 0..2 {
        let cos = cosines(&road, 7, r);
        for &(a, w, _) in &cos {
            let f = w / (2.0 * std::f64::consts::PI);
            let g = gains_direct(&layout, &v, f);
            for (e, gain) in expect.iter_mut().zip([g[1], wk.gain(f) * g[1], g[2], g[3]]) {
                *e += 0.5 * a * a * gain * gain / 2.0;
            }
        }
        let length = road.speed * (record + WARM_UP);
        let p = realisation(&road, 7, r, length, 0.02, road.speed * WARM_UP);
        j.height = p.scale();
        j.road = respmap::road::RoadShape::Profile(std::sync::Arc::new(p));
        let m = step_response(&j).unwrap().metrics;
        let got = [
            m.acc_rms,
            m.acc_wk_rms.unwrap(),
            m.travel_rms,
            m.tyre_force_rms,
        ];
        for (e, g) in exact.iter_mut().zip(got) {
            *e += g / 2.0;
        }
        profiles.push(Profile::new(
            &cos,
            record + WARM_UP,
            step_for(&road, 5000.0),
        ));
    }
    let rk4 = random_response(&layout, &v, Law::Passive, &profiles, record, &wk).unwrap();
    let rk4 = [
        rk4.mean.acc_rms,
        rk4.mean.acc_wk_rms,
        rk4.mean.travel_rms,
        rk4.mean.tyre_force_rms,
    ];
    let h2 = rms_response(&layout, &v, &road, &wk).unwrap();
    let want_h2 = [h2.acc_rms, h2.acc_wk_rms, h2.travel_rms, h2.tyre_force_rms];
    for i in 0..4 {
        let want = expect[i].sqrt();
        eprintln!(
            "metric {i}: exact {} RK4 {} expected {want} H2 {}",
            exact[i], rk4[i], want_h2[i]
        );
        // A 100 s record of 200 cosines: finite-record cross terms of a few 1e-3 (measured
        // 4e-3 at most); the band 0.01-10 cycles/m misses ~1% of the tyre force's H2 variance.
        assert!(
            (exact[i] - want).abs() <= 0.02 * want,
            "metric {i}: {} vs {want}",
            exact[i]
        );
        assert!(
            (want - want_h2[i]).abs() <= 0.01 * want_h2[i],
            "metric {i}: {want} vs H2 {}",
            want_h2[i]
        );
        // The stations lower the band's top by about sinc²(n Δ) (0.13 % of the tyre force
        // at 2 cm): the two integrations of the same realisations agree to 0.5 %.
        assert!(
            (exact[i] - rk4[i]).abs() <= 0.005 * rk4[i],
            "metric {i}: exact {} vs RK4 {}",
            exact[i],
            rk4[i]
        );
    }
}

/// On the random road's time job, an on-off dead band wider than any relative velocity is the
/// passive damper at c_min (to rounding: its edges are events the passive damper does not
/// have), and a moderate one differs from both.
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
    let t = respmap::io::parquet::read_parquet(&out.join("r/time.parquet")).unwrap();
    let col = |n: &str| match &t.columns.iter().find(|c| c.name == n).unwrap().data {
        respmap::io::parquet::ColData::F64(v) => v.clone(),
        other => panic!("{n}: {other:?}"),
    };
    // Rows: passive (twice: the band is not read), on-off with v0 = 10, on-off with v0 = 0.
    for m in ["acc_rms", "acc_wk_rms", "travel_rms", "tyre_force_rms"] {
        let v = col(m);
        let (passive, wide) = (v[0].unwrap(), v[2].unwrap());
        let gap = (passive - wide).abs() / passive;
        eprintln!("{m}: wide band against passive at c_min {gap:.1e}");
        // The passive row steps every station exactly; the wide band's row runs the pieces
        // where z_s' crosses zero (an event of its law) on the segment engine, and the two
        // exact paths agree on a_w to 6.2e-10 of the record (docs/how-it-computes.md,
        // "Station stepping"), on the others to rounding.
        let tol = if m == "acc_wk_rms" { 1e-9 } else { 1e-12 };
        assert!(
            gap <= tol,
            "{m}: wide band {wide} vs passive at c_min {passive}"
        );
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

/// A factor that starts a segment at zero carries its start value as an offset of the
/// segment's form: on the ISO 8608 job's 2 cm stations that offset (4e-12, on a ramp whose
/// own rounding estimate is 6e-15) once read as a crossing 37 ns before a station, a
/// thousand times over (Zeno, a hole in the map). The point is a row now, and it meets the
/// same point with b nudged by 1e-9 (a continuity check that shares nothing with the fix).
#[test]
fn an_offset_at_zero_on_an_iso8608_station_is_no_crossing() {
    let dir = tempfile::tempdir().unwrap();
    let spec =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/specs/iso8608-zeno.toml");
    let out = dir.path().join("o");
    run_args(&spec, &out, &[]).success();
    let t = respmap::io::parquet::read_parquet(&out.join("iso8608-zeno/time.parquet")).unwrap();
    assert_eq!(str_col(&t, "status"), ["ok", "ok"]);
    for m in ["acc_rms", "travel_rms", "tyre_force_rms"] {
        let v = f64_col(&t, m);
        let (a, b) = (v[0].unwrap(), v[1].unwrap());
        let gap = (a / b - 1.0).abs();
        eprintln!("{m}: {a} against the nudged point's {b} ({gap:.1e})");
        assert!(gap <= 1e-7, "{m}: {a} against {b}");
    }
}

/// A mode with no damping has no stationary RMS under the random road: the seed's ISD at
/// b = 0 (the branch carries no force, only k1 is left) and the conventional car at c = 0
/// are `undamped` for every damper value, never a number (they once came out as 1e8 m/s² or
/// as "unstable" by the sign of a rounding error). A lightly damped car (c = 1 Ns/m, ζ ≈
/// 1e-3) still meets the closed form var(z_s − z_u) = W (m_s + m_u) / (2c).
#[test]
fn an_undamped_mode_has_no_stationary_rms() {
    use respmap::frequency::rms::RmsError;
    let road = class_c();
    let isd = Layout::preset("shen-isd").unwrap();
    for c in [300.0, 349.77432, 944.0, 1392.47665, 3000.0] {
        let mut v = default_values();
        v[Param::B.index()] = 0.0;
        v[Param::C.index()] = c;
        let r = rms_response(&isd, &v, &road, &Wk::new());
        assert!(matches!(r, Err(RmsError::Undamped(_))), "c = {c}: {r:?}");
    }
    let conv = Layout::preset("conventional").unwrap();
    let mut v = default_values();
    v[Param::C.index()] = 0.0;
    let r = rms_response(&conv, &v, &road, &Wk::new());
    assert!(matches!(r, Err(RmsError::Undamped(_))), "{r:?}");
    v[Param::C.index()] = 1.0;
    let m = rms_response(&conv, &v, &road, &Wk::new()).unwrap();
    let travel = (road.intensity() * 400.0 / 2.0).sqrt();
    assert!(
        (m.travel_rms - travel).abs() <= 1e-6 * travel,
        "{} vs {travel}",
        m.travel_rms
    );
}
