//! The ISO 2631-1 comfort metrics of the time job (`[time] comfort = true`): the Wk filter
//! run as eight more states of the exact engine. The Wk-weighted energy of a passive step
//! response is the H2 norm of the random-road job (a closed form that shares nothing with
//! the filter's states but Wk's factors); the filter leaves the motion as it was, on every
//! road and strut; the weighted RMS is homogeneous in the height; on a sampled bump it
//! converges on the bump road's at second order; the dose value and the peak of a passive
//! step meet the closed form of the weighted acceleration.

use crate::util::*;
use respmap::road::profile::ProfileRoad;
use respmap::road::{rms::rms_response, RandomRoad, Wk};
use respmap::step::RoadShape;

fn comfortable(mut j: StepJob) -> StepJob {
    j.comfort = true;
    j
}

/// A road step h is z_r' = h δ(t), so ∫₀^∞ y² of any output y = G(s) z_r' is h² ‖G‖²₂,
/// and the random-road job's stationary variance under white z_r' of intensity W is
/// W ‖G‖²₂: over a horizon long enough for the motion to die out, acc_wk_rms² T must be
/// h² acc_wk_rms(H2)² / W, and acc_rms² T likewise (three layouts, two inerters).
#[test]
fn a_step_s_weighted_energy_is_the_h2_norm() {
    let road = RandomRoad {
        gd_n0: 256e-6,
        speed: 20.0,
    };
    let w = road.intensity();
    let wk = Wk::new();
    let mut worst: f64 = 0.0;
    for layout in ["shen-isd", "conventional", "series-inerter"] {
        for (b, c) in [(220.0, 944.0), (600.0, 1500.0)] {
            let mut j = comfortable(job(layout, Law::Passive, &[(Param::B, b), (Param::C, c)]));
            j.duration = 40.0;
            let m = step_response(&j).unwrap().metrics;
            let h2 = rms_response(&j.layout, &j.values, &road, &wk).unwrap();
            let h = j.height;
            for (got, want) in [
                (m.acc_wk_rms.unwrap(), h2.acc_wk_rms),
                (m.acc_rms, h2.acc_rms),
            ] {
                let (e, e_want) = (got * got * j.duration, h * h * want * want / w);
                let err = (e / e_want - 1.0).abs();
                worst = worst.max(err);
                assert!(err <= 1e-9, "{layout} b {b} c {c}: {e} against {e_want}");
            }
        }
    }
    eprintln!("weighted step energy against H2: worst {worst:.2e}");
}

/// The filter's states are read by nothing else: with them every other metric and count
/// is as without, for every kind of law, on the step, a bump, a sine and a profile, with
/// stops and lift-off. Not bit for bit: the modes' eigenbases now hold the filter's poles
/// too, and their rounding reaches the motion (measured up to 1.3e-10 relative and 1e-11 s
/// on the kerb), so to 1e-9 relative and 1e-10 s, two orders inside the engine's targets.
#[test]
fn comfort_leaves_the_motion_as_it_was() {
    let kerb = {
        let x = vec![0.0, 1.0, 1.02, 1.6, 1.62, 3.0, 3.3, 3.6, 20.0];
        let z = vec![0.0, 0.0, 0.06, 0.06, 0.0, 0.0, -0.03, 0.0, 0.0];
        RoadShape::Profile(std::sync::Arc::new(ProfileRoad::new(x, z, 12.0).unwrap()))
    };
    let roads = [
        (RoadShape::Step, 0.02),
        (
            RoadShape::Bump {
                length: 2.0,
                speed: 15.0,
            },
            0.06,
        ),
        (RoadShape::Sine { frequency: 3.0 }, 0.01),
        (kerb, 0.06),
    ];
    let mut worst: f64 = 0.0;
    for (road, height) in roads {
        for law in [Law::Passive, Law::OnOff, Law::Skyhook, Law::Hybrid] {
            for layout in ["shen-isd", "conventional"] {
                let mut plain = road_job(layout, law, road.clone(), height, 3.0);
                plain.struts.lift_off = true;
                plain.struts.stops = true;
                plain.values[Param::StopGap.index()] = 0.03;
                plain.values[Param::KStop.index()] = 2e5;
                let a = step_response(&plain).unwrap().metrics;
                let b = step_response(&comfortable(plain.clone())).unwrap().metrics;
                let what = format!("{layout} {law:?} on {road:?}");
                assert_eq!(
                    (a.switches, a.sliding, a.stop_hits, a.lift_offs),
                    (b.switches, b.sliding, b.stop_hits, b.lift_offs),
                    "{what}"
                );
                assert!(a.acc_wk_rms.is_none() && b.acc_wk_rms.unwrap() > 0.0);
                for k in TARGETS.iter().chain(&["acc_peak", "tyre_force_peak"]) {
                    let (x, y) = (metric(&a, k), metric(&b, k));
                    let err = (x - y).abs() / x.abs();
                    worst = worst.max(err);
                    assert!(err <= 1e-9, "{what} {k}: {y} against {x}");
                }
                let (x, y) = (a.contact_loss_time.unwrap(), b.contact_loss_time.unwrap());
                assert!((x - y).abs() <= 1e-10, "{what}: {y} against {x}");
            }
        }
    }
    eprintln!("metrics with the Wk filter against without: worst {worst:.2e}");
}

/// Laws without a dead band scale with the road: twice the step gives twice acc_wk_rms and
/// vdv, and the same crest factor (1e-10).
#[test]
fn the_comfort_metrics_are_homogeneous_in_the_height() {
    for law in [Law::OnOff, Law::Skyhook, Law::Groundhook] {
        let mut j = comfortable(job("shen-isd", law, &[]));
        let one = step_response(&j).unwrap().metrics;
        j.height *= 2.0;
        let two = step_response(&j).unwrap().metrics;
        for (what, a, b, ratio) in [
            ("acc_wk_rms", one.acc_wk_rms, two.acc_wk_rms, 2.0),
            ("vdv", one.vdv, two.vdv, 2.0),
            ("crest_factor", one.crest_factor, two.crest_factor, 1.0),
        ] {
            let (a, b) = (a.unwrap(), b.unwrap());
            assert!(
                (b / a - ratio).abs() <= 1e-10 * ratio,
                "{law:?} {what}: {b} against {ratio} × {a}"
            );
        }
    }
}

/// The filter on a profile's ramps (their moving particular solution includes its states):
/// a 1 − cos bump sampled at 800 and 1 600 pieces meets the bump road's acc_wk_rms, vdv and
/// crest factor at second order in the spacing.
#[test]
fn the_weighted_rms_of_a_sampled_bump_converges_at_second_order() {
    let (h, length, speed) = (0.05, 2.0, 10.0);
    let sampled = |pieces: usize| {
        let mut x: Vec<f64> = (0..=pieces)
            .map(|i| length * i as f64 / pieces as f64)
            .collect();
        let mut z: Vec<f64> = x
            .iter()
            .map(|&s| 0.5 * h * (1.0 - (2.0 * std::f64::consts::PI * s / length).cos()))
            .collect();
        x.push(30.0);
        z.push(0.0);
        RoadShape::Profile(std::sync::Arc::new(ProfileRoad::new(x, z, speed).unwrap()))
    };
    for law in [Law::Passive, Law::OnOff] {
        let run = |road: RoadShape| {
            let j = comfortable(road_job("shen-isd", law, road, h, 3.0));
            let m = step_response(&j).unwrap().metrics;
            [
                m.acc_wk_rms.unwrap(),
                m.vdv.unwrap(),
                m.crest_factor.unwrap(),
            ]
        };
        let exact = run(RoadShape::Bump { length, speed });
        let (coarse, fine) = (run(sampled(800)), run(sampled(1600)));
        for (k, what) in ["acc_wk_rms", "vdv", "crest_factor"].iter().enumerate() {
            let gc = (coarse[k] / exact[k] - 1.0).abs();
            let gf = (fine[k] / exact[k] - 1.0).abs();
            eprintln!("{law:?}: {what} gap {gc:.2e} at 800 pieces, {gf:.2e} at 1600");
            assert!(
                gf < gc / 3.0 && gf > gc / 5.0,
                "{law:?} {what}: {gc:.2e} → {gf:.2e}"
            );
            assert!(gf <= 5e-6, "{law:?} {what}: {gf:.2e}");
        }
    }
}

/// The passive step's a_w(t) = h Re Σ R e^{p t} in closed form (the pole–residue form of
/// Wk(s) s H_zs(s), which shares only Wk's factors with the filter's states): its ∫ a_w⁴
/// by 50 000 Gauss panels and its peak |a_w| (sampled every 0.1 ms, then Newton on a_w')
/// against the engine's vdv and crest_factor × acc_wk_rms, to 1e-9.
#[test]
fn a_step_s_dose_and_peak_meet_the_closed_form() {
    use respmap::road::rms::weighted_step_response;
    let wk = Wk::new();
    let gauss = [
        (-0.960_289_856_497_536_3, 0.101_228_536_290_376_26),
        (-0.796_666_477_413_626_7, 0.222_381_034_453_374_48),
        (-0.525_532_409_916_329, 0.313_706_645_877_887_3),
        (-0.183_434_642_495_649_8, 0.362_683_783_378_362),
        (0.183_434_642_495_649_8, 0.362_683_783_378_362),
        (0.525_532_409_916_329, 0.313_706_645_877_887_3),
        (0.796_666_477_413_626_7, 0.222_381_034_453_374_48),
        (0.960_289_856_497_536_3, 0.101_228_536_290_376_26),
    ];
    let mut worst: f64 = 0.0;
    for layout in ["shen-isd", "conventional", "series-inerter"] {
        let mut j = comfortable(job(layout, Law::Passive, &[]));
        j.duration = 20.0;
        let m = step_response(&j).unwrap().metrics;
        let pr = weighted_step_response(&j.layout, &j.values, &wk).unwrap();
        let h = j.height;
        let at = |t: f64| -> (f64, f64, f64) {
            let (mut v, mut d, mut dd) = (0.0, 0.0, 0.0);
            for &(p, r) in &pr {
                let e = r * (p * t).exp();
                v += e.re;
                d += (e * p).re;
                dd += (e * p * p).re;
            }
            (h * v, h * d, h * dd)
        };
        let panels = 50_000;
        let w = j.duration / panels as f64;
        let mut int4 = 0.0;
        for k in 0..panels {
            let mid = (k as f64 + 0.5) * w;
            for (x, g) in gauss {
                let a = at(mid + 0.5 * w * x).0;
                int4 += 0.5 * w * g * a.powi(4);
            }
        }
        let vdv = int4.powf(0.25);
        let (mut best, mut t_best) = (0.0f64, 0.0);
        for k in 0..=200_000 {
            let t = k as f64 * 1e-4;
            let a = at(t).0.abs();
            if a > best {
                (best, t_best) = (a, t);
            }
        }
        let mut t = t_best;
        for _ in 0..20 {
            let (_, d, dd) = at(t);
            t -= d / dd;
        }
        let peak = at(t).0.abs().max(best);
        let got_peak = m.crest_factor.unwrap() * m.acc_wk_rms.unwrap();
        for (what, got, want) in [("vdv", m.vdv.unwrap(), vdv), ("peak", got_peak, peak)] {
            let err = (got / want - 1.0).abs();
            worst = worst.max(err);
            eprintln!("{layout} {what}: {got} against {want} ({err:.1e})");
            assert!(err <= 1e-9, "{layout} {what}: {got} against {want}");
        }
    }
    eprintln!("vdv and peak |a_w| against the closed form: worst {worst:.2e}");
}
