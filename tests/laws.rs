//! The continuous semi-active laws against the exact path and on both roads.

#[allow(unused_imports)]
use crate::util::*;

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
