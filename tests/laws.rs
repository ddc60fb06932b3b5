//! The continuous semi-active laws against the exact path and on both roads.

#[allow(unused_imports)]
use crate::util::*;

fn with_law(layout: &str, law: Law, set: &[(Param, f64)]) -> StepJob {
    let mut j = job(layout, law, set);
    j.law = law;
    j
}

/// With c_min = c_max the continuous laws are the passive damper, to the bit.
#[test]
fn continuous_laws_with_a_closed_band_are_the_passive_damper() {
    let band = [
        (Param::C, 944.0),
        (Param::CMin, 944.0),
        (Param::CMax, 944.0),
    ];
    let exact = step_response(&job("shen-isd", Law::Passive, &band))
        .unwrap()
        .metrics;
    for law in [Law::Skyhook, Law::Groundhook, Law::Hybrid] {
        let m = step_response(&with_law("shen-isd", law, &band))
            .unwrap()
            .metrics;
        assert_eq!(format!("{m:?}"), format!("{exact:?}"), "{law:?}");
    }
}

/// A seeded stream of uniform numbers in [0, 1).
fn uniform(seed: u64) -> impl FnMut() -> f64 {
    let mut s = seed;
    move || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (s >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// The region of a continuous law at a state: at c_min, at c_max, or inside the band with
/// the skyhook and groundhook terms on or off.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Region {
    Min,
    Max,
    Inside(bool, bool),
}

/// An independent reference for the continuous laws: classical RK4 with the law's region
/// frozen over each step (the field is then linear, so RK4 keeps its fourth order), each
/// region change located by bisection on the step's length, and the law read from
/// `control::continuous_damper`. Returns (z_s, z_u, z_s', z_u') at `times`.
fn frozen_rk4(j: &StepJob, dt: f64, times: &[f64]) -> Vec<[f64; 4]> {
    use respmap::control::continuous_damper;
    use respmap::model::{StateSpace, Terminal, NODE_S, NODE_U};
    let v = &j.values;
    let (cmin, cmax) = (v[Param::CMin.index()], v[Param::CMax.index()]);
    let m0 = StateSpace::of_point(&j.layout, v, cmin).unwrap();
    let m1 = StateSpace::of_point(&j.layout, v, cmax).unwrap();
    let n = m0.a.nrows();
    // The road at t (the step's height for t > 0, or the bump's or sine's profile).
    let road = |t: f64| j.height * j.road.at(t);
    let alpha = j.law.blend(v);
    let (sky, gnd) = (v[Param::CSky.index()], v[Param::CGnd.index()]);
    let e = j.layout.controlled_damper().unwrap();
    let vel = |t: Terminal, x: &[f64], h: f64| match t {
        Terminal::Node(i) => (0..n).map(|k| m0.vel[(i, k)] * x[k]).sum::<f64>() + m0.vel_u[i] * h,
        Terminal::Road => 0.0,
    };
    let speeds = |x: &[f64], h: f64| {
        let vd = vel(e.from, x, h) - vel(e.to, x, h);
        (
            vel(Terminal::Node(NODE_S), x, h),
            vel(Terminal::Node(NODE_U), x, h),
            vd,
        )
    };
    // z_s'' the state would have at c_min and at c_max (ADD reads them).
    let accs = |x: &[f64], h: f64| {
        let acc = |m: &StateSpace| {
            (0..n)
                .map(|i| {
                    let d = (0..n).map(|k| m.a[(i, k)] * x[k]).sum::<f64>() + m.g[i] * h;
                    m0.vel[(NODE_S, i)] * d
                })
                .sum::<f64>()
        };
        (acc(&m0), acc(&m1))
    };
    // An asymmetric damper: while it extends (v_d > 0) its band is rebound_ratio times.
    let ratio = v[Param::ReboundRatio.index()];
    let scale = |extending: bool| if extending { ratio } else { 1.0 };
    let band_values = |extending: bool| {
        let mut w = *v;
        w[Param::CMin.index()] *= scale(extending);
        w[Param::CMax.index()] *= scale(extending);
        w
    };
    // The acceleration-driven laws' own blend (the consistent θ of their algebraic loop)
    // over the side's band, whose ends' z_s'' follow from the affine A(c).
    let omega = v[Param::OmegaX.index()];
    let blend = |x: &[f64], h: f64, extending: bool| {
        let (a_min, a_max) = accs(x, h);
        let at = |c: f64| a_min + (c - cmin) / (cmax - cmin) * (a_max - a_min);
        let k = scale(extending);
        let (a0, a1) = (at(k * cmin), at(k * cmax));
        let (vs, _, vd) = speeds(x, h);
        match j.law {
            Law::Add => respmap::control::add_blend(a0, a1, vd),
            _ => respmap::control::mixed_blend(a0, a1, vs, vd, omega),
        }
    };
    let region = |x: &[f64], h: f64| -> (Region, bool) {
        let (vs, vu, vd) = speeds(x, h);
        let extending = ratio != 1.0 && vd > 0.0;
        if matches!(j.law, Law::Add | Law::MixedShAdd) {
            let theta = blend(x, h, extending);
            let r = match theta {
                0.0 => Region::Min,
                1.0 => Region::Max,
                _ => Region::Inside(false, false),
            };
            return (r, extending);
        }
        let k = scale(extending);
        let c = continuous_damper(vs, vu, vd, alpha, &band_values(extending));
        let r = if c <= k * cmin {
            Region::Min
        } else if c >= k * cmax {
            Region::Max
        } else {
            Region::Inside(vs * vd > 0.0, -vu * vd > 0.0)
        };
        (r, extending)
    };
    let field = |(r, extending): (Region, bool), x: &[f64], h: f64, out: &mut [f64]| {
        let d =
            |m: &StateSpace, i: usize| (0..n).map(|k| m.a[(i, k)] * x[k]).sum::<f64>() + m.g[i] * h;
        let k = scale(extending);
        // The damper's value, then its place on the affine A(c) between c_min and c_max.
        let c = match r {
            Region::Min => k * cmin,
            Region::Max => k * cmax,
            Region::Inside(..) if matches!(j.law, Law::Add | Law::MixedShAdd) => {
                k * (cmin + blend(x, h, extending) * (cmax - cmin))
            }
            Region::Inside(s_on, g_on) => {
                let (vs, vu, vd) = speeds(x, h);
                let f = if s_on { alpha * sky * vs } else { 0.0 }
                    - if g_on { (1.0 - alpha) * gnd * vu } else { 0.0 };
                f / vd
            }
        };
        let theta = (c - cmin) / (cmax - cmin);
        for i in 0..n {
            let (a, b) = (d(&m0, i), d(&m1, i));
            out[i] = a + theta * (b - a);
        }
    };
    let step = |r: (Region, bool), x: &[f64], t: f64, dt: f64| {
        rk4_step(x, t, dt, |y, s, out| field(r, y, road(s), out))
    };
    let out_of = |x: &[f64], h: f64| {
        let p = |i: usize| (0..n).map(|k| m0.pos[(i, k)] * x[k]).sum::<f64>() + m0.pos_u[i] * h;
        let (vs, vu, _) = speeds(x, h);
        [p(NODE_S), p(NODE_U), vs, vu]
    };
    // Just after t = 0 the road has stepped and the state is at rest: the region comes from
    // a tiny step under each candidate (the one that stays in its own region).
    let x = vec![0.0; n];
    let enter = |x: &[f64]| {
        let cands = [
            Region::Min,
            Region::Max,
            Region::Inside(true, false),
            Region::Inside(false, true),
            Region::Inside(true, true),
        ];
        [false, true]
            .into_iter()
            .flat_map(|e| cands.into_iter().map(move |r| (r, e)))
            .find(|&r| region(&step(r, x, 0.0, 1e-9), road(1e-9)) == r)
            .unwrap_or((Region::Min, false))
    };
    let r = enter(&x);
    frozen_march(
        x,
        r,
        dt,
        &kinks_of(&j.road),
        times,
        step,
        |x, t| region(x, road(t)),
        |_, _, _| {},
    )
    .iter()
    .zip(times)
    .map(|(x, &t)| out_of(x, road(t)))
    .collect()
}

/// The continuous laws, and the instants where their states are compared.
const CONTINUOUS: [Law; 5] = [
    Law::Skyhook,
    Law::Groundhook,
    Law::Hybrid,
    Law::Add,
    Law::MixedShAdd,
];
const SAMPLE_TIMES: [f64; 7] = [0.1, 0.25, 0.5, 1.0, 1.5, 2.0, 3.0];

/// The worst error of the exact states of the masses at `times` against the frozen-region
/// RK4 (Richardson-extrapolated from two steps), relative to the road's height (velocities
/// over the motion's time scale; near a resonance, of the motion's own size).
pub(crate) fn frozen_error(j: &StepJob, times: &[f64]) -> f64 {
    let hist = step_response(j).unwrap().history(0.05);
    let col = |name: &str| &hist.columns.iter().find(|c| c.0 == name).unwrap().1;
    let (coarse, fine) = (frozen_rk4(j, 4e-5, times), frozen_rk4(j, 2e-5, times));
    let mut worst = 0.0f64;
    for (k, &t) in times.iter().enumerate() {
        let row = (t / 0.05).round() as usize;
        let got = [
            col("z_s")[row],
            col("z_u")[row],
            col("v_s")[row],
            col("v_u")[row],
        ];
        for q in 0..4 {
            let want = (16.0 * fine[k][q] - coarse[k][q]) / 15.0;
            // Velocities against the height over the motion's time scale: the body's
            // (0.1 s), or the sine's period over 2π where that is shorter.
            let rate = match j.road {
                respmap::road::RoadShape::Sine { frequency } => {
                    (2.0 * std::f64::consts::PI * frequency).max(10.0)
                }
                _ => 10.0,
            };
            // Near a resonance a moving road's motion outgrows it: then its own size
            // (the step keeps the step's scale).
            let size = match j.road {
                respmap::road::RoadShape::Step => 0.0,
                _ => fine.iter().map(|o| o[q].abs()).fold(0.0, f64::max),
            };
            let scale = size.max(if q < 2 { j.height } else { j.height * rate });
            worst = worst.max((got[q] - want).abs() / scale);
        }
    }
    worst
}

/// The continuous laws with an asymmetric damper (the band rebound_ratio times while it
/// extends) against the same independent integrator, which reads the side from v_d and
/// takes the law on that side's band: 20 random points, ratios 0.4–3, step and bump.
#[test]
fn continuous_laws_with_an_asymmetric_damper_meet_the_independent_integrator() {
    let mut u = uniform(20261216);
    let (times, laws) = (SAMPLE_TIMES, CONTINUOUS);
    let mut worst = 0.0f64;
    for case in 0..20 {
        let law = laws[case % 5];
        let layout = ["shen-isd", "conventional", "series-inerter"][case % 3];
        let mut r = |lo: f64, hi: f64| lo + (hi - lo) * u();
        let road = if case % 2 == 0 {
            respmap::road::RoadShape::Step
        } else {
            respmap::road::RoadShape::Bump {
                length: r(0.5, 4.0),
                speed: r(4.0, 25.0),
            }
        };
        let c_min = r(100.0, 1200.0);
        let ratio = r(0.4, 3.0);
        let set = [
            (Param::B, r(50.0, 800.0)),
            (Param::CMin, c_min),
            (Param::CMax, c_min + r(300.0, 4000.0)),
            (Param::CSky, r(500.0, 6000.0)),
            (Param::CGnd, r(500.0, 6000.0)),
            (Param::ReboundRatio, ratio),
        ];
        let mut j = with_law(layout, law, &set);
        j.height = r(0.005, 0.05);
        j.road = road.clone();
        j.duration = 3.0;
        let err = frozen_error(&j, &times);
        worst = worst.max(err);
        assert!(
            err <= 1e-9,
            "{law:?} on {layout}, {road:?}, ratio {ratio}, case {case}: {err:.2e}"
        );
    }
    eprintln!("asymmetric continuous laws against frozen-region RK4: worst {worst:.2e}");
}

/// The exact continuous laws against the frozen-region RK4 reference (Richardson-extrapolated
/// from two steps) at random points of three layouts, on the step, a bump and a sine road
/// (30 points each): the states of the masses at fixed instants agree to 1e-9 of the road's
/// height (velocities over the motion's time scale; near a resonance, of the motion's own
/// size).
#[test]
fn continuous_laws_meet_an_independent_integrator_at_random_points() {
    let mut u = uniform(20261215);
    let (times, laws) = (SAMPLE_TIMES, CONTINUOUS);
    let mut worst = 0.0f64;
    // The step, and the roads that move: a bump (its end inside the horizon) and a sine.
    for case in 0..90 {
        let law = laws[case % 5];
        let layout = ["shen-isd", "conventional", "series-inerter"][(case / 5) % 3];
        let mut r = |lo: f64, hi: f64| lo + (hi - lo) * u();
        let road = match case / 30 {
            0 => respmap::road::RoadShape::Step,
            1 => respmap::road::RoadShape::Bump {
                length: r(0.5, 4.0),
                speed: r(4.0, 25.0),
            },
            _ => respmap::road::RoadShape::Sine {
                frequency: r(0.5, 12.0),
            },
        };
        let c_min = r(100.0, 1200.0);
        let set = [
            (Param::B, r(50.0, 800.0)),
            (Param::K2, r(2e3, 3e4)),
            (Param::CMin, c_min),
            (Param::CMax, c_min + r(300.0, 4000.0)),
            (Param::CSky, r(500.0, 6000.0)),
            (Param::CGnd, r(500.0, 6000.0)),
            (Param::Alpha, r(0.1, 0.9)),
            (Param::OmegaX, r(2.0, 40.0)),
        ];
        let mut j = with_law(layout, law, &set);
        j.height = r(0.005, 0.05);
        j.road = road.clone();
        j.duration = 3.0;
        // Every law spends time inside its band (a target mode), not only at its ends.
        let fine_hist = step_response(&j).unwrap().history(1e-3);
        let c_active = &fine_hist
            .columns
            .iter()
            .find(|c| c.0 == "c_active")
            .unwrap()
            .1;
        let (lo, hi) = (set[2].1, set[3].1);
        let inside = c_active.iter().filter(|&&c| c > lo && c < hi).count();
        assert!(
            inside > 10,
            "{law:?} on {layout}, {road:?}: {inside} samples inside the band"
        );
        let err = frozen_error(&j, &times);
        worst = worst.max(err);
        assert!(
            err <= 1e-9,
            "{law:?} on {layout}, {road:?}, case {case}: {err:.2e} of the motion's scale"
        );
    }
    eprintln!(
        "exact continuous laws against frozen-region RK4: worst {worst:.2e} of the motion's scale"
    );
}

/// As c_sky grows without bound skyhook becomes the on-off law with the damper sensor: its
/// band between c_min and c_max shrinks to |z_s'| ≤ c_max v_d / c_sky, so at c_sky = 1e9 the
/// exact skyhook meets the exact on-off response (with its sliding) to about 1e-9.
#[test]
fn skyhook_with_an_unbounded_gain_meets_the_exact_on_off_law() {
    let step_metrics = |j: &StepJob| step_response(j).map(|r| r.metrics);
    for layout in ["conventional", "shen-isd"] {
        // The continuous laws read the damper's own stroke rate: the on-off law with the
        // damper sensor is their limit.
        let mut on_off = job(layout, Law::OnOff, &[]);
        on_off.sensor = Sensor::Damper;
        let exact = step_response(&on_off).unwrap().metrics;
        let sky = step_metrics(&with_law(layout, Law::Skyhook, &[(Param::CSky, 1e9)])).unwrap();
        for (name, tol) in [
            ("zs_peak", 1e-12),
            ("acc_rms", 1e-8),
            ("travel_peak", 1e-12),
            ("tyre_force_rms", 1e-8),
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
    let t = respmap::io::parquet::read_parquet(&out.join("s/time.parquet")).unwrap();
    let col = |n: &str| t.columns.iter().find(|c| c.name == n).unwrap().data.clone();
    let respmap::io::parquet::ColData::Str(status) = col("status") else {
        panic!()
    };
    let respmap::io::parquet::ColData::F64(b) = col("b") else {
        panic!()
    };
    let respmap::io::parquet::ColData::F64(cg) = col("c_gnd") else {
        panic!()
    };
    let respmap::io::parquet::ColData::Str(law) = col("law") else {
        panic!()
    };
    for r in 0..status.len() {
        let s = status[r].as_deref().unwrap();
        // At b = 0 too: the branch carries no force, whatever the law asks of its damper.
        assert_eq!(s, "ok", "b = {:?}", b[r]);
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
    let ra = respmap::io::parquet::read_parquet(&ao.join("a/time.parquet")).unwrap();
    let rp = respmap::io::parquet::read_parquet(&po.join("a/time.parquet")).unwrap();
    for name in ["acc_rms", "acc_wk_rms", "travel_rms", "tyre_force_rms"] {
        let get = |t: &respmap::io::parquet::ParquetIn| {
            format!(
                "{:?}",
                t.columns.iter().find(|c| c.name == name).unwrap().data
            )
        };
        assert_eq!(get(&ra), get(&rp), "{name}");
    }
}

/// The public reference of the continuous laws (skyhook, groundhook, hybrid on the seed's
/// step, both layouts; an independent high-order integrator): the exact engine within 1e-9.
#[test]
fn continuous_laws_meet_the_shared_reference() {
    let r = reference_file("continuous.json");
    let defaults = r["defaults"].as_object().unwrap();
    let mut worst = 0.0f64;
    for case in r["cases"].as_array().unwrap() {
        let law = Law::from_name(case["law"].as_str().unwrap()).unwrap();
        let layout = case["layout"].as_str().unwrap();
        let mut set: Vec<(Param, f64)> = vec![];
        for (k, v) in defaults.iter().chain(case["model"].as_object().unwrap()) {
            set.push((Param::from_name(k).unwrap(), v.as_f64().unwrap()));
        }
        let mut j = with_law(layout, law, &set);
        j.height = case["height"].as_f64().unwrap();
        j.duration = case["duration"].as_f64().unwrap();
        let m = step_response(&j).unwrap().metrics;
        for (name, want) in case["metrics"].as_object().unwrap() {
            let want = want.as_f64().unwrap();
            let got = metric(&m, name);
            let rel = (got - want).abs() / want.abs();
            worst = worst.max(rel);
            assert!(
                rel <= 1e-9,
                "{law:?} on {layout}, {name}: {got} against {want} ({rel:.2e})"
            );
        }
    }
    eprintln!("continuous laws against the shared reference: worst {worst:.2e}");
}

/// At b = 0 the seed's branch carries no force: every continuous law gives the motion of the
/// masses on k1 alone, the passive response at any damper value.
#[test]
fn continuous_laws_at_zero_inertance_are_the_bare_spring() {
    let bare = step_response(&job("shen-isd", Law::Passive, &[(Param::B, 0.0)]))
        .unwrap()
        .metrics;
    let other_c = step_response(&job(
        "shen-isd",
        Law::Passive,
        &[(Param::B, 0.0), (Param::C, 3000.0)],
    ))
    .unwrap()
    .metrics;
    for law in [Law::Skyhook, Law::Groundhook, Law::Hybrid] {
        let m = step_response(&with_law("shen-isd", law, &[(Param::B, 0.0)]))
            .unwrap()
            .metrics;
        for name in ["zs_peak", "acc_rms", "travel_peak", "tyre_force_rms"] {
            let (a, b, c) = (
                metric(&bare, name),
                metric(&m, name),
                metric(&other_c, name),
            );
            assert!(
                (a - b).abs() <= 1e-12 * a.abs(),
                "{law:?} {name}: {b} vs {a}"
            );
            assert!(
                (a - c).abs() <= 1e-9 * a.abs(),
                "passive {name}: {c} vs {a}"
            );
        }
        assert_eq!(m.switches, 0);
    }
}

/// Without a dead band every law is homogeneous of degree one in the road: twice the step
/// gives twice z_s, the travel, the acceleration and the tyre force at the same instants, and
/// the same switches.
#[test]
fn every_law_without_a_dead_band_is_homogeneous_in_the_step() {
    for layout in ["shen-isd", "conventional"] {
        for law in Law::ALL {
            let mut j = with_law(layout, law, &[]);
            j.duration = 3.0;
            let one = respmap::time::step_metrics(&j).unwrap();
            j.height *= 2.0;
            let two = respmap::time::step_metrics(&j).unwrap();
            for name in [
                "zs_peak",
                "acc_peak",
                "acc_rms",
                "travel_peak",
                "tyre_force_peak",
                "tyre_force_rms",
            ] {
                let (a, b) = (metric(&one, name), metric(&two, name));
                assert!(
                    (b - 2.0 * a).abs() <= 1e-12 * b.abs(),
                    "{law:?} on {layout}, {name}: {b} against 2 × {a}"
                );
            }
            for name in ["zs_overshoot", "zs_peak_time", "settling_time"] {
                let (a, b) = (metric(&one, name), metric(&two, name));
                assert!(
                    (b - a).abs() <= 1e-9 * a.abs().max(1e-3),
                    "{law:?} on {layout}, {name}: {b} against {a}"
                );
            }
            assert_eq!(one.switches, two.switches, "{law:?} on {layout}");
            assert_eq!(one.sliding, two.sliding, "{law:?} on {layout}");
        }
    }
}

/// Maps whose physics is defined everywhere have no status rows: on-off where sliding meets
/// the decayed tail of the motion (the ISD over b × c_max, the conventional strut down to
/// c_min = 0), and every switching law down to b = 0 and c_min = 0 (where the seed's branch
/// carries no force). The conventional point at c_min = 258.6, c_max = 6000 slides once and
/// peaks at 20.881 mm.
#[test]
fn switching_maps_have_no_holes() {
    let dir = tempfile::tempdir().unwrap();
    for (name, text, rows) in [
        ("holes-isd", include_str!("specs/holes-isd.toml"), 900),
        (
            "holes-conventional",
            include_str!("specs/holes-conventional.toml"),
            900,
        ),
        ("holes-laws", include_str!("specs/holes-laws.toml"), 5184),
    ] {
        let spec = write(dir.path(), &format!("{name}.toml"), text);
        let out = dir.path().join("o");
        run_args(&spec, &out, &[]).success();
        let t =
            respmap::io::parquet::read_parquet(&out.join(format!("{name}/time.parquet"))).unwrap();
        let status = str_col(&t, "status");
        assert_eq!(status.len(), rows, "{name}");
        let bad: Vec<&String> = status.iter().filter(|s| s.as_str() != "ok").collect();
        assert!(
            bad.is_empty(),
            "{name}: {} status rows, e.g. {:?}",
            bad.len(),
            bad[0]
        );
        if name == "holes-conventional" {
            let (c_min, c_max) = (f64_col(&t, "c_min"), f64_col(&t, "c_max"));
            let zs = f64_col(&t, "zs_peak");
            let k = (0..rows)
                .find(|&k| (c_min[k].unwrap() - 258.62).abs() < 0.01 && c_max[k] == Some(6000.0))
                .unwrap();
            // Against a relay integration written here: RK4 at 2 µs with the law decided
            // from the state at every stage (it chatters where the engine slides, an O(dt)
            // error), the peak the largest sample.
            let (ms, mu, k1, kt, h) = (350.0, 50.0, 42e3, 200e3, 0.02);
            let (lo, hi) = (c_min[k].unwrap(), 6000.0);
            let f = |x: &[f64], _t: f64, d: &mut [f64]| {
                let (zs, zu, vs, vu) = (x[0], x[1], x[2], x[3]);
                let c = if vs * (vs - vu) > 0.0 { hi } else { lo };
                let fs = k1 * (zs - zu) + c * (vs - vu);
                d[0] = vs;
                d[1] = vu;
                d[2] = -fs / ms;
                d[3] = (fs - kt * (zu - h)) / mu;
            };
            let (dt, mut x, mut peak) = (2e-6, vec![0.0; 4], f64::MIN);
            for s in 0..2_500_000 {
                x = rk4_step(&x, s as f64 * dt, dt, f);
                peak = peak.max(x[0]);
            }
            let got = zs[k].unwrap();
            assert!((got - peak).abs() < 1e-5 * peak, "{got} vs relay {peak}");
        }
    }
}
