//! End stops and tyre lift-off on the exact engine: an independent region-frozen RK4 of the
//! strut's forces written from the issue's formulas, energy balance with c = 0, the limits
//! where the strut never leaves its free region, and maps without holes.

use crate::util::*;
use respmap::engine::Struts;
use respmap::model::{StateSpace, GRAVITY, NODE_S, NODE_U};
use respmap::road::RoadShape;

const BOTH: Struts = Struts {
    stops: true,
    lift_off: true,
};

fn strut_job(layout: &str, law: Law, road: RoadShape, height: f64, gap: f64) -> StepJob {
    let mut j = road_job(layout, law, road, height, 2.0);
    j.values[Param::StopGap.index()] = gap;
    j.values[Param::KStop.index()] = 5e5;
    j.struts = BOTH;
    j
}

/// What the reference integrator reports: (z_s, z_u, z_s', z_u') at the sample times, the
/// time off the road, the lift-offs, the stop entries and the changes of the applied damper.
struct Reference {
    samples: Vec<[f64; 4]>,
    air_time: f64,
    lift_offs: u64,
    stop_hits: u64,
    switches: u64,
}

/// The strut's region: the stop's side (1 extended past the gap, −1 compressed past it),
/// whether the tyre is off the road, and the on-off law's demand (c_max where
/// z_s' (z_s' − z_u') > 0).
type Region = (i8, bool, bool);

/// An independent reference for a passive strut, or an on-off one whose damper takes the
/// demand `delay` late (no sliding): classical RK4 on the linear network (at c, or the
/// applied one of c_min and c_max), plus the strut's forces as the issue states them — the
/// stop force k_stop (|d| − gap) against d = z_s − z_u while |d| > gap, and the tyre's
/// contact force max(0, (m_s + m_u) g + k_t (z_r − z_u)) in place of the linear tyre — each
/// region frozen over a step (the field is then affine, so RK4 keeps its fourth order), each
/// region change located by bisection on the step's length, each demand change applied
/// `delay` later at its own instant.
fn strut_rk4(j: &StepJob, dt: f64, times: &[f64]) -> Reference {
    let v = &j.values;
    let on_off = j.law == Law::OnOff;
    let delay = v[Param::Delay.index()];
    let (c0, c1) = if on_off {
        (v[Param::CMin.index()], v[Param::CMax.index()])
    } else {
        (v[Param::C.index()], v[Param::C.index()])
    };
    let ss = StateSpace::of_point(&j.layout, v, c0).unwrap();
    let ss1 = StateSpace::of_point(&j.layout, v, c1).unwrap();
    let n = ss.a.nrows();
    let kt = v[Param::Kt.index()];
    let (gap, ks) = (v[Param::StopGap.index()], v[Param::KStop.index()]);
    let load = GRAVITY * (v[Param::Ms.index()] + v[Param::Mu.index()]);
    let road = |t: f64| j.height * j.road.at(t);
    // A unit force on u enters as the road does (through the tyre, k_t per metre); one on
    // s through its own velocity state, 1/m_s (no inerter meets s in the presets).
    let e_u: Vec<f64> = ss.g.iter().map(|g| g / kt).collect();
    let mut e_s = vec![0.0; n];
    let vs_state = (0..n).find(|&k| ss.vel[(NODE_S, k)] == 1.0).unwrap();
    e_s[vs_state] = 1.0 / v[Param::Ms.index()];
    let pos = |i: usize, x: &[f64], h: f64| {
        (0..n).map(|k| ss.pos[(i, k)] * x[k]).sum::<f64>() + ss.pos_u[i] * h
    };
    let vel = |i: usize, x: &[f64], h: f64| {
        (0..n).map(|k| ss.vel[(i, k)] * x[k]).sum::<f64>() + ss.vel_u[i] * h
    };
    let region = |x: &[f64], h: f64| -> Region {
        let d = pos(NODE_S, x, h) - pos(NODE_U, x, h);
        let side = if d > gap {
            1
        } else if d < -gap {
            -1
        } else {
            0
        };
        let vs = vel(NODE_S, x, h);
        let demand = on_off && vs * (vs - vel(NODE_U, x, h)) > 0.0;
        (side, kt * (pos(NODE_U, x, h) - h) > load, demand)
    };
    // `max`: the applied damper is c_max (the c_max network's rows).
    let field = |r: Region, max: bool, x: &[f64], h: f64, out: &mut [f64]| {
        let net = if max { &ss1 } else { &ss };
        let d = pos(NODE_S, x, h) - pos(NODE_U, x, h);
        let stop = match r.0 {
            1 => -ks * (d - gap),
            -1 => -ks * (d + gap),
            _ => 0.0,
        };
        // Off the road the linear tyre's −k_t (z_u − z_r) is replaced by −load.
        let tyre = if r.1 {
            kt * (pos(NODE_U, x, h) - h) - load
        } else {
            0.0
        };
        for i in 0..n {
            out[i] = (0..n).map(|k| net.a[(i, k)] * x[k]).sum::<f64>()
                + net.g[i] * h
                + (e_s[i] - e_u[i]) * stop
                + e_u[i] * tyre;
        }
    };
    let step = |r: Region, max: bool, x: &[f64], t: f64, dt: f64| {
        rk4_step(x, t, dt, |y, s, out| field(r, max, y, road(s), out))
    };
    let kinks = kinks_of(&j.road);
    let mut x = vec![0.0; n];
    // Just after t = 0: the region a tiny step stays in; before it the car is at rest, so
    // the damper starts at c_min.
    let mut r = region(&step((0, false, false), false, &x, 0.0, 1e-9), road(1e-9));
    let mut max = false;
    let mut queue: std::collections::VecDeque<(f64, bool)> = Default::default();
    if r.2 {
        queue.push_back((delay, true));
    }
    let mut out = Reference {
        samples: vec![],
        air_time: 0.0,
        lift_offs: u64::from(r.1),
        stop_hits: u64::from(r.0 != 0),
        switches: 0,
    };
    let mut t = 0.0;
    for &sample in times {
        while t < sample {
            let due = queue.front().map_or(f64::INFINITY, |q| q.0);
            let len = to_kink(&kinks, t, dt.min(sample - t).min(due - t));
            let next = step(r, max, &x, t, len);
            let mut taken = len;
            let scheduled = t + len == due || len == due - t;
            if region(&next, road(t + len)) != r {
                let (mut lo, mut hi) = (0.0, len);
                for _ in 0..80 {
                    let mid = 0.5 * (lo + hi);
                    if region(&step(r, max, &x, t, mid), road(t + mid)) == r {
                        lo = mid;
                    } else {
                        hi = mid;
                    }
                }
                taken = hi;
                x = step(r, max, &x, t, hi);
            } else {
                x = next;
            }
            if r.1 {
                out.air_time += taken;
            }
            t += taken;
            if scheduled && taken == len {
                // Land on the scheduled instant itself, not an ulp short of it.
                t = due;
            }
            let to = region(&x, road(t));
            out.lift_offs += u64::from(to.1 && !r.1);
            out.stop_hits += u64::from(to.0 != 0 && r.0 == 0);
            if to.2 != r.2 {
                queue.push_back((t + delay, to.2));
            }
            r = to;
            // The demand changes due now take effect.
            while let Some(&(at, want)) = queue.front() {
                if at > t {
                    break;
                }
                queue.pop_front();
                if want != max {
                    out.switches += 1;
                    max = want;
                }
            }
        }
        let h = road(t);
        out.samples.push([
            pos(NODE_S, &x, h),
            pos(NODE_U, &x, h),
            vel(NODE_S, &x, h),
            vel(NODE_U, &x, h),
        ]);
    }
    out
}

/// The exact engine's (z_s, z_u, z_s', z_u') at multiples of `dt` from its history.
fn exact_samples(j: &StepJob, dt: f64, count: usize) -> Vec<[f64; 4]> {
    let h = step_response(j).unwrap().history(dt);
    let col = |name: &str| &h.columns.iter().find(|c| c.0 == name).unwrap().1;
    let (zs, zu, vs, vu) = (col("z_s"), col("z_u"), col("v_s"), col("v_u"));
    (1..=count).map(|k| [zs[k], zu[k], vs[k], vu[k]]).collect()
}

/// Bumps fast enough to lift the wheel and hit both stops, a drop that starts in the air,
/// a sine at wheel hop, and a kerb-and-pothole profile, on both layouts, passive and on-off with a 15 ms delay, and
/// the undamped wheel of the ISD at b = 0 with hops shorter than a probe step: the exact
/// trajectory, the time off the road and the counts (the delayed damper's switches too)
/// against the region-frozen RK4 (Richardson-extrapolated from two steps); each case also
/// with the Wk filter's states, which must change none of it.
#[test]
fn end_stops_and_lift_off_meet_an_independent_integrator() {
    let bump = |length: f64, speed: f64| RoadShape::Bump { length, speed };
    let cases = [
        (bump(2.0, 25.0), 0.05, 0.02),
        (bump(0.5, 12.0), 0.04, 0.01),
        (RoadShape::Step, -0.04, 0.015),
        (RoadShape::Sine { frequency: 11.0 }, 0.025, 0.02),
        (kerb_profile(12.0), 0.06, 0.02),
    ];
    // (layout, law, delay, road, height, gap, b, horizon)
    let mut all = vec![];
    for layout in ["shen-isd", "conventional"] {
        for (law, delay) in [(Law::Passive, 0.0), (Law::OnOff, 0.015)] {
            for (road, height, gap) in &cases {
                all.push((layout, law, delay, road.clone(), *height, *gap, 220.0, 2.0));
            }
        }
    }
    all.push((
        "shen-isd",
        Law::Passive,
        0.0,
        bump(2.0, 3.243742),
        0.05,
        0.06,
        0.0,
        3.0,
    ));
    let mut worst: f64 = 0.0;
    let mut worst_air: f64 = 0.0;
    // Lift-offs and stop hits over the passive and the on-off cases.
    let mut used = [(0, 0); 2];
    {
        for (layout, law, delay, road, height, gap, b, duration) in all.iter().cloned() {
            let mut j = strut_job(layout, law, road.clone(), height, gap);
            j.values[Param::B.index()] = b;
            j.values[Param::Delay.index()] = delay;
            j.duration = duration;
            let every = 0.01;
            let count = (duration / every).round() as usize;
            let times: Vec<f64> = (1..=count).map(|k| k as f64 * every).collect();
            let (coarse, fine) = (strut_rk4(&j, 2e-5, &times), strut_rk4(&j, 1e-5, &times));
            // The same with the Wk filter's states, which must leave the motion as it was.
            for comfort in [false, true] {
                j.comfort = comfort;
                let m = step_response(&j).unwrap().metrics;
                let exact = exact_samples(&j, every, count);
                let what = format!(
                    "{layout} {law:?} delay {delay} {road:?} h {height} b {b} comfort {comfort}"
                );
                assert_eq!(m.lift_offs, Some(fine.lift_offs), "{what}: lift-offs");
                if law == Law::OnOff {
                    assert_eq!(m.switches, fine.switches, "{what}: switches");
                }
                assert_eq!(m.stop_hits, Some(fine.stop_hits), "{what}: stop hits");
                assert_eq!(
                    coarse.lift_offs, fine.lift_offs,
                    "{what}: the reference agrees"
                );
                assert!(
                    fine.lift_offs + fine.stop_hits > 0,
                    "{what}: a case that uses the strut"
                );
                used[usize::from(law == Law::OnOff)].0 += fine.lift_offs;
                used[usize::from(law == Law::OnOff)].1 += fine.stop_hits;
                let air = m.contact_loss_time.unwrap();
                let err_air = (air - fine.air_time).abs();
                worst_air = worst_air.max(err_air);
                eprintln!(
                "{what}: contact_loss_time {air:.9} s vs {:.9} s ({err_air:.1e} s), {} lift-offs, {} stop hits, {} switches",
                fine.air_time, fine.lift_offs, fine.stop_hits, fine.switches
            );
                assert!(
                    err_air <= 1e-6,
                    "{what}: contact_loss_time {air} vs {}",
                    fine.air_time
                );
                // Positions against the height, velocities against it over the motion's 0.1 s.
                let scale = [
                    height.abs(),
                    height.abs(),
                    height.abs() / 0.1,
                    height.abs() / 0.1,
                ];
                for k in 0..count {
                    for q in 0..4 {
                        let rich = (16.0 * fine.samples[k][q] - coarse.samples[k][q]) / 15.0;
                        let err = (exact[k][q] - rich).abs() / scale[q];
                        worst = worst.max(err);
                        assert!(
                            err <= 1e-7,
                            "{what} t = {}: {q} {} vs {rich}",
                            times[k],
                            exact[k][q]
                        );
                    }
                }
            }
        }
    }
    eprintln!(
        "worst trajectory error {worst:.2e} of the scale, contact_loss_time {worst_air:.1e} s"
    );
    assert!(
        used.iter().all(|&(l, h)| l > 0 && h > 0),
        "both laws lift the wheel and hit a stop somewhere: {used:?}"
    );
}

/// With c = 0 the strut conserves energy after the step (the road stands still): kinetic,
/// the springs', the stops' ½ k_stop (|d| − gap)² and the tyre's — ½ k_t δ² on the road,
/// load δ − load²/(2 k_t) off it (δ = z_u − z_r; the two meet at k_t δ = load).
#[test]
fn an_undamped_strut_conserves_energy_through_stops_and_flight() {
    for (layout, height) in [
        ("conventional", 0.06),
        ("shen-isd", 0.06),
        ("conventional", -0.05),
    ] {
        let mut j = strut_job(layout, Law::Passive, RoadShape::Step, height, 0.012);
        j.values[Param::C.index()] = 0.0;
        let v = j.values;
        let r = step_response(&j).unwrap();
        let m = &r.metrics;
        assert!(
            m.stop_hits.unwrap() > 0 && m.lift_offs.unwrap() > 0,
            "{layout}: {m:?}"
        );
        let h = r.history(1e-4);
        let col = |name: &str| h.columns.iter().find(|c| c.0 == name).map(|c| c.1.clone());
        let (zs, zu, vs, vu, zr) = (
            col("z_s").unwrap(),
            col("z_u").unwrap(),
            col("v_s").unwrap(),
            col("v_u").unwrap(),
            col("z_r").unwrap(),
        );
        let (zb, vb) = (col("z_b"), col("v_b"));
        let p = |q: Param| v[q.index()];
        let (kt, gap, ks) = (p(Param::Kt), p(Param::StopGap), p(Param::KStop));
        let load = GRAVITY * (p(Param::Ms) + p(Param::Mu));
        let energy = |k: usize| {
            let d = zs[k] - zu[k];
            let delta = zu[k] - zr[k];
            let mut e = 0.5 * p(Param::Ms) * vs[k] * vs[k]
                + 0.5 * p(Param::Mu) * vu[k] * vu[k]
                + 0.5 * p(Param::K1) * d * d;
            let over = (d.abs() - gap).max(0.0);
            e += 0.5 * ks * over * over;
            e += if kt * delta > load {
                load * delta - load * load / (2.0 * kt)
            } else {
                0.5 * kt * delta * delta
            };
            if let (Some(zb), Some(vb)) = (&zb, &vb) {
                let s = zs[k] - zb[k];
                e += 0.5 * p(Param::K2) * s * s + 0.5 * p(Param::B) * (vb[k] - vu[k]).powi(2);
            }
            e
        };
        let e0 = energy(1);
        let drift = (1..zs.len())
            .map(|k| (energy(k) - e0).abs())
            .fold(0.0, f64::max);
        eprintln!(
            "{layout} h {height}: energy {e0:.6e} J, drift {:.1e} relative; {} stop hits, {} lift-offs, {:.4} s off the road",
            drift / e0,
            m.stop_hits.unwrap(),
            m.lift_offs.unwrap(),
            m.contact_loss_time.unwrap()
        );
        assert!(
            drift <= 1e-9 * e0,
            "{layout}: energy drifts by {drift} of {e0}"
        );
    }
}

/// A strut that never leaves its free region changes nothing: stops beyond the travel and
/// a tyre that stays down give every law's metrics as without them (the delayed on-off
/// damper too), with zero counts.
#[test]
fn a_strut_that_stays_free_changes_nothing() {
    for layout in ["shen-isd", "conventional"] {
        for law in [
            Law::Passive,
            Law::OnOff,
            Law::Skyhook,
            Law::Groundhook,
            Law::Add,
        ] {
            let plain = job(layout, law, &[]);
            let base = step_response(&plain).unwrap().metrics;
            let mut j = plain.clone();
            j.struts = BOTH;
            j.values[Param::StopGap.index()] = 1.0;
            j.values[Param::KStop.index()] = 1e6;
            let m = step_response(&j).unwrap().metrics;
            assert_eq!((m.stop_hits, m.lift_offs), (Some(0), Some(0)));
            assert_eq!(m.contact_loss_time, Some(0.0));
            assert_eq!(m.stop_force_peak, Some(0.0));
            for name in [
                "zs_peak",
                "acc_rms",
                "travel_peak",
                "tyre_force_rms",
                "settling_time",
            ] {
                let (a, b) = (metric(&m, name), metric(&base, name));
                assert!(
                    (a - b).abs() <= 1e-12 * b.abs(),
                    "{layout} {law:?} {name}: {a} vs {b}"
                );
            }
            assert_eq!((m.switches, m.sliding), (base.switches, base.sliding));
        }
    }
}

/// Every law runs through stops and flight (on-off slides inside a stop's region), with
/// a symmetric and an asymmetric damper: a map of bump speed × b × law × rebound_ratio with
/// both, from a spec, has no holes, and the counts are where the physics puts them (no
/// lift-off at walking pace, lift-offs at 30 m/s). So has the delayed on-off damper at
/// wheel hop on a sine.
#[test]
fn strut_maps_have_no_holes() {
    let dir = tempfile::tempdir().unwrap();
    let spec = write(
        dir.path(),
        "s.toml",
        "name = \"s\"\n[model]\nstop_gap = 0.03\nk_stop = 5e5\ntyre_lift_off = true\n[road]\nkind = \"bump\"\nheight = 0.05\nlength = 2.0\n[time]\nduration = 2.0\n[sweep]\nlaw = [\"passive\", \"on-off\", \"skyhook\", \"groundhook\", \"hybrid\", \"add\", \"mixed-sh-add\"]\nlayout = [\"shen-isd\", \"conventional\"]\nbump_speed = [2.0, 30.0]\nb = [0.0, 500.0]\nrebound_ratio = [1.0, 2.0]\n",
    );
    let t = every_row_ok(&spec, dir.path(), "s");
    let speed = f64_col(&t, "bump_speed");
    let air = f64_col(&t, "contact_loss_time");
    for (s, a) in speed.iter().zip(&air) {
        let (s, a) = (s.unwrap(), a.unwrap());
        if s == 2.0 {
            assert_eq!(a, 0.0);
        } else {
            assert!(a > 0.0, "30 m/s over a 5 cm bump lifts the wheel");
        }
    }
    let delayed = write(
        dir.path(),
        "d.toml",
        "name = \"d\"\n[model]\nstop_gap = 0.02\nk_stop = 5e5\ntyre_lift_off = true\n[control]\nlaw = \"on-off\"\ndelay = 0.015\n[road]\nkind = \"sine\"\namplitude = 0.03\nfrequency = 11.0\n[time]\nduration = 2.0\n[sweep]\nlayout = [\"shen-isd\", \"conventional\"]\nb = [0.0, 220.0, 500.0]\n",
    );
    let t = every_row_ok(&delayed, dir.path(), "d");
    let ups = i64_col(&t, "lift_offs");
    assert!(ups.iter().all(|n| n.unwrap() > 0), "{ups:?}");
}

/// An asymmetric damper for every law: a ratio within 1e-9 of 1 gives the symmetric
/// damper's metrics to 1e-7 (the regions meet continuously), twice the step gives twice
/// every amplitude, and a map over ratio × law × layout × b has no holes.
#[test]
fn every_law_takes_an_asymmetric_damper() {
    for layout in ["shen-isd", "conventional"] {
        for law in Law::ALL {
            let base = step_response(&job(layout, law, &[])).unwrap().metrics;
            let near = job(layout, law, &[(Param::ReboundRatio, 1.0 + 1e-9)]);
            let m = step_response(&near).unwrap().metrics;
            assert_targets_near(&m, &base, 1.0, 1e-7, &format!("{layout} {law:?}"));
            let mut one = job(layout, law, &[(Param::ReboundRatio, 2.5)]);
            let m1 = step_response(&one).unwrap().metrics;
            one.height *= 2.0;
            let m2 = step_response(&one).unwrap().metrics;
            assert_targets_near(&m2, &m1, 2.0, 1e-10, &format!("{layout} {law:?} ×2"));
        }
    }
    let dir = tempfile::tempdir().unwrap();
    let spec = write(
        dir.path(),
        "r.toml",
        "name = \"r\"\n[road]\nkind = \"bump\"\nheight = 0.05\nlength = 2.0\nspeed = 10.0\n[time]\nduration = 2.0\n[sweep]\nrebound_ratio = [0.5, 2.5]\nlaw = [\"passive\", \"on-off\", \"skyhook\", \"groundhook\", \"hybrid\", \"add\", \"mixed-sh-add\"]\nlayout = [\"shen-isd\", \"conventional\"]\nb = [0.0, 500.0]\n",
    );
    every_row_ok(&spec, dir.path(), "r");
}

/// Runs `spec` (named `name`) into `out` and checks that every row of its time map is `ok`.
fn every_row_ok(spec: &Path, out: &Path, name: &str) -> respmap::io::parquet::ParquetIn {
    run_args(spec, out, &[]).success();
    let t = respmap::io::parquet::read_parquet(&out.join(format!("{name}/time.parquet"))).unwrap();
    let status = str_col(&t, "status");
    assert!(status.iter().all(|s| s == "ok"), "{status:?}");
    t
}

/// `tyre_lift_off` is a sweep axis (false and true, a 0/1 column): the rows without it have
/// no lift-off metrics, the rows with it do, and where the wheel stays down the two agree.
#[test]
fn lift_off_is_a_sweep_axis() {
    let dir = tempfile::tempdir().unwrap();
    let spec = write(
        dir.path(),
        "l.toml",
        "name = \"l\"\n[control]\nlaw = \"on-off\"\n[road]\nkind = \"bump\"\nheight = 0.05\nlength = 2.0\n[time]\nduration = 2.0\n[sweep]\ntyre_lift_off = [false, true]\nbump_speed = [5.0, 25.0]\n",
    );
    let t = every_row_ok(&spec, dir.path(), "l");
    let (lift, air) = (
        f64_col(&t, "tyre_lift_off"),
        f64_col(&t, "contact_loss_time"),
    );
    let zs = f64_col(&t, "zs_peak");
    assert_eq!(lift, [Some(0.0), Some(0.0), Some(1.0), Some(1.0)]);
    assert_eq!((air[0], air[1]), (None, None));
    assert_eq!(air[2], Some(0.0), "5 m/s keeps the wheel down");
    assert!(air[3].unwrap() > 0.0, "25 m/s lifts it");
    assert_eq!(zs[0], zs[2]);
    assert_ne!(zs[1], zs[3]);
}
