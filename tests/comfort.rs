//! The ISO 2631-1 comfort metrics of the time job (`[time] comfort = true`): the Wk filter
//! run as eight more states of the exact engine. The Wk-weighted energy of a passive step
//! response is the H2 norm of the random-road job (a closed form that shares nothing with
//! the filter's states but Wk's factors); the filter leaves the motion as it was, on every
//! road and strut; the weighted RMS is homogeneous in the height; on a sampled bump it
//! converges on the bump road's at second order; the dose value and the peak of a passive
//! step meet the closed form of the weighted acceleration.

use crate::util::*;
use respmap::comfort::Wk;
use respmap::frequency::rms::rms_response;
use respmap::road::profile::ProfileRoad;
use respmap::road::RandomRoad;
use respmap::road::RoadShape;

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

/// Laws without a dead band scale with the road: twice the step gives twice acc_wk_rms, vdv
/// and mtvv, and the same crest factor (1e-10).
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
            ("mtvv", one.mtvv, two.mtvv, 2.0),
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
/// a 1 − cos bump sampled at 800 and 1 600 pieces meets the bump road's acc_wk_rms, vdv,
/// crest factor and mtvv at second order in the spacing.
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
                m.mtvv.unwrap(),
            ]
        };
        let exact = run(RoadShape::Bump { length, speed });
        let (coarse, fine) = (run(sampled(800)), run(sampled(1600)));
        for (k, what) in ["acc_wk_rms", "vdv", "crest_factor", "mtvv"]
            .iter()
            .enumerate()
        {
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
/// by 50 000 Gauss panels, its peak |a_w| (sampled every 0.1 ms, then Newton on a_w') and
/// its largest 1 s running RMS (a 0.1 ms grid, refined) against the engine's vdv,
/// crest_factor × acc_wk_rms and mtvv, to 1e-9.
#[test]
fn a_step_s_dose_and_peak_meet_the_closed_form() {
    use respmap::frequency::rms::weighted_step_response;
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
    // The step, and a 2 cm rise over 5 cm at 10 m/s two seconds in (a profile), whose
    // largest window is inside the horizon: a_w = (h/Δt) (G₁(t − t₁) − G₁(t − t₂)) with
    // G₁(τ) = Σ R (e^{pτ} − 1)/p the integral of the unit step's a_w.
    let (t1, t2) = (2.0, 2.005);
    for (layout, rise) in [
        ("shen-isd", false),
        ("conventional", false),
        ("series-inerter", false),
        ("shen-isd", true),
        ("conventional", true),
    ] {
        let mut j = comfortable(job(layout, Law::Passive, &[]));
        j.duration = 20.0;
        if rise {
            let (x, z) = (vec![0.0, 20.0, 20.05, 400.0], vec![0.0, 0.0, 0.02, 0.02]);
            let p = ProfileRoad::new(x, z, 10.0).unwrap();
            j.height = p.scale();
            j.road = RoadShape::Profile(std::sync::Arc::new(p));
        }
        let m = step_response(&j).unwrap().metrics;
        let pr = weighted_step_response(&j.layout, &j.values, &wk).unwrap();
        let h = 0.02;
        // The unit step's a_w (k = 1), its integral (k = 0) and rate (k = 2) at τ > 0.
        let unit = |tau: f64, k: i32| -> f64 {
            if tau <= 0.0 {
                return 0.0;
            }
            pr.iter()
                .map(|&(p, r)| match k {
                    0 => (r * ((p * tau).exp() - 1.0) / p).re,
                    1 => (r * (p * tau).exp()).re,
                    _ => (r * p * (p * tau).exp()).re,
                })
                .sum()
        };
        let at = |t: f64| -> (f64, f64, f64) {
            if !rise {
                let dd: f64 = pr
                    .iter()
                    .map(|&(p, r)| (r * p * p * (p * t).exp()).re)
                    .sum();
                return (h * unit(t, 1), h * unit(t, 2), h * dd);
            }
            let g = |k: i32| h / (t2 - t1) * (unit(t - t1, k) - unit(t - t2, k));
            (g(0), g(1), g(2))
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
        // The running 1 s RMS: ∫ a_w² on a 0.1 ms grid, the window's largest sample, a
        // parabola through it and its neighbours, and the window there integrated anew.
        let cell = 1e-4;
        let cells = (j.duration / cell).round() as usize;
        let square = |t0: f64, len: f64| -> f64 {
            gauss
                .iter()
                .map(|&(x, g)| 0.5 * len * g * at(t0 + 0.5 * len * (1.0 + x)).0.powi(2))
                .sum()
        };
        let mut cum = vec![0.0; cells + 1];
        for k in 0..cells {
            cum[k + 1] = cum[k] + square(k as f64 * cell, cell);
        }
        let lag = (1.0 / cell).round() as usize;
        let w_at = |k: usize| cum[k] - cum[k - lag];
        let k_best = (lag..=cells)
            .max_by(|&a, &b| w_at(a).total_cmp(&w_at(b)))
            .unwrap();
        let window = |t: f64| -> f64 {
            // ∫_{t−1}^t a_w² from the grid's cumulative sums and two partial cells.
            let part = |t: f64| {
                let k = ((t / cell).floor() as usize).min(cells - 1);
                cum[k] + square(k as f64 * cell, t - k as f64 * cell)
            };
            part(t) - part(t - 1.0)
        };
        let mtvv_want = if k_best > lag && k_best < cells {
            let (w0, w1, w2) = (w_at(k_best - 1), w_at(k_best), w_at(k_best + 1));
            let shift = 0.5 * (w0 - w2) / (w0 - 2.0 * w1 + w2);
            window((k_best as f64 + shift) * cell).max(w1)
        } else {
            w_at(k_best)
        }
        .sqrt();
        let got_peak = m.crest_factor.unwrap() * m.acc_wk_rms.unwrap();
        eprintln!(
            "{layout} rise {rise}: largest window ends at {:.4} s",
            k_best as f64 * cell
        );
        for (what, got, want) in [
            ("vdv", m.vdv.unwrap(), vdv),
            ("peak", got_peak, peak),
            ("mtvv", m.mtvv.unwrap(), mtvv_want),
        ] {
            let err = (got / want - 1.0).abs();
            worst = worst.max(err);
            eprintln!("{layout} rise {rise} {what}: {got} against {want} ({err:.1e})");
            assert!(
                err <= 1e-9,
                "{layout} rise {rise} {what}: {got} against {want}"
            );
        }
    }
    eprintln!("vdv, peak |a_w| and mtvv against the closed form: worst {worst:.2e}");
}

/// The filter keeps every point bounded: over a horizon of 1e308 s each law comes to rest
/// and its comfort metrics are finite (the dose of the rest is zero: a_w vanishes at an
/// equilibrium), and the running window holds one second of knots, not the horizon.
#[test]
fn comfort_runs_in_bounded_work() {
    for law in [Law::Passive, Law::OnOff, Law::Skyhook] {
        let mut j = comfortable(job("shen-isd", law, &[]));
        let short = step_response(&j).unwrap().metrics;
        j.duration = 1e308;
        let m = respmap::time::step_metrics(&j).unwrap_or_else(|e| panic!("{law:?}: {e}"));
        // The motion is over within 5 s: the dose and the largest window are the 5 s run's.
        for (what, a, b) in [("vdv", m.vdv, short.vdv), ("mtvv", m.mtvv, short.mtvv)] {
            let (a, b) = (a.unwrap(), b.unwrap());
            assert!(
                (a / b - 1.0).abs() <= 1e-6,
                "{law:?} {what}: {a} against {b}"
            );
        }
        // The RMS over 1e308 s vanishes (what is left is a_w's rounding at rest).
        let (rms, short) = (m.acc_wk_rms.unwrap(), short.acc_wk_rms.unwrap());
        assert!(
            rms <= 1e-12 * short,
            "{law:?}: {rms} over 1e308 s against {short} over 5 s"
        );
    }
}
