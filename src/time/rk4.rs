//! Step responses under the continuous semi-active laws (skyhook, groundhook, hybrid). Their
//! damper value varies with the state, so no closed form exists: the reduced state space is
//! integrated by classical RK4 on a fixed step, the damper value evaluated from the state at
//! every stage and realised as the blend of the c_min and c_max modes (the state matrix is
//! affine in c; a point where it is not gets a status). Metrics come from the samples: peaks
//! are refined between samples by cubic Hermite interpolation on the sampled rates, the
//! settling exit by the same cubic, the RMS values by the trapezoid rule.

use crate::control::{continuous_blend, Velocities};
use crate::engine::{History, SimError, StepJob, StepMetrics};
use crate::model::{Param, StateSpace, Terminal, NODE_S, NODE_U};
use crate::numerics::dense::{dot, row_major, row_times};
use crate::numerics::rk4::Rk4;

/// The default RK4 step, s (`[time] dt`): the engine's [`crate::engine::DEFAULT_DT`].
pub const DT: f64 = crate::engine::DEFAULT_DT;

/// One sample of the integration.
#[derive(Clone, Copy, Debug, Default)]
pub struct Sample {
    pub t: f64,
    pub zs: f64,
    pub zu: f64,
    pub vs: f64,
    pub vu: f64,
    pub a_s: f64,
    pub c: f64,
}

/// The samples of one continuous-law step response, every `dt` from 0 to the horizon.
pub struct Trajectory {
    pub samples: Vec<Sample>,
    pub dt: f64,
    pub height: f64,
    pub kt: f64,
    /// The damper's band.
    pub cmin: f64,
    pub cmax: f64,
}

impl Trajectory {
    /// The samples every `dt_out` (rounded to a whole number of steps, at least one) as the
    /// columns of `respmap simulate`.
    pub fn history(&self, dt_out: f64) -> History {
        let every = ((dt_out / self.dt).round() as usize).max(1);
        let picked: Vec<&Sample> = self.samples.iter().step_by(every).collect();
        let col = |f: &dyn Fn(&Sample) -> f64| picked.iter().map(|p| f(p)).collect::<Vec<f64>>();
        let h = self.height;
        let kt = self.kt;
        History {
            columns: vec![
                ("t", col(&|p| p.t)),
                ("z_r", col(&|_| h)),
                ("z_s", col(&|p| p.zs)),
                ("z_u", col(&|p| p.zu)),
                ("v_s", col(&|p| p.vs)),
                ("v_u", col(&|p| p.vu)),
                ("a_s", col(&|p| p.a_s)),
                ("travel", col(&|p| p.zs - p.zu)),
                ("tyre_force", col(&|p| kt * (p.zu - h))),
                ("c_active", col(&|p| p.c)),
            ],
        }
    }
}

/// Integrates the step response of a continuous-law job with RK4 at `dt` (rounded so that
/// the horizon is a whole number of steps).
pub fn integrate(job: &StepJob, dt: f64) -> Result<Trajectory, SimError> {
    let v = &job.values;
    let (cmin, cmax) = (v[Param::CMin.index()], v[Param::CMax.index()]);
    let m0 = StateSpace::of_point(&job.layout, v, cmin)?;
    let m1 = StateSpace::of_point(&job.layout, v, cmax)?;
    StateSpace::check_affine(&job.layout, v, (cmin, &m0), (cmax, &m1))?;
    let n = m0.a.nrows();
    let (a0, a1) = (row_major(m0.a.as_ref()), row_major(m1.a.as_ref()));
    let g = m0.g.clone();
    let pos = |t: Terminal| -> (Vec<f64>, f64) {
        match t {
            Terminal::Node(i) => ((0..n).map(|j| m0.pos[(i, j)]).collect(), m0.pos_u[i]),
            Terminal::Road => (vec![0.0; n], 1.0),
        }
    };
    let (rs, us) = pos(Terminal::Node(NODE_S));
    let (ru, uu) = pos(Terminal::Node(NODE_U));
    // The laws divide a target force by the damper's own stroke rate: a damper realises
    // F = c v only along its own velocity (with the suspension's velocity instead, the force
    // would jump wherever the two differ in sign).
    let (rd_from, rd_to) = match job.layout.controlled_damper() {
        Some(e) => (pos(e.from).0, pos(e.to).0),
        None => (rs.clone(), ru.clone()),
    };
    // A loose terminal has no position: the stroke rate is then a row of the state (the
    // same in both modes where the blend is affine).
    let loose = job
        .layout
        .controlled_damper()
        .and_then(|e| m0.loose_stroke(e))
        .map(|(row, u)| (row, u * job.height));
    let h = job.height;
    let steps = (job.duration / dt).ceil().max(1.0) as usize;
    let dt = job.duration / steps as f64;
    let kt = job.layout.tyre_stiffness(v);
    // z_s'' = w · x' with w = r_s A (the position rows of A do not depend on c).
    let acc_row = row_times(&rs, &m0.a);
    let acc_of = |xd: &[f64]| -> f64 { dot(&acc_row, xd) };
    let mut d1 = vec![0.0; n];
    // x' at the state x (road at h for t > 0), with the damper value it implies; `out` holds
    // the c_min mode's derivative on the way.
    let mut rhs = |x: &[f64], out: &mut [f64]| -> f64 {
        let d0 = &mut *out;
        for i in 0..n {
            d0[i] = dot(&a0[i * n..(i + 1) * n], x) + g[i] * h;
        }
        let (vs, vu) = (dot(&rs, d0), dot(&ru, d0));
        let vd = match &loose {
            Some((row, c)) => dot(row, x) + c,
            None => dot(&rd_from, d0) - dot(&rd_to, d0),
        };
        // The acceleration-driven laws fill the c_max mode's derivative to read z_s''.
        let mut have_d1 = false;
        let (c, theta) = continuous_blend(job.law, Velocities { vs, vu, vd }, v, || {
            for i in 0..n {
                d1[i] = dot(&a1[i * n..(i + 1) * n], x) + g[i] * h;
            }
            have_d1 = true;
            (acc_of(d0), acc_of(&d1))
        });
        if theta != 0.0 {
            if !have_d1 {
                for i in 0..n {
                    d1[i] = dot(&a1[i * n..(i + 1) * n], x) + g[i] * h;
                }
            }
            for i in 0..n {
                d0[i] += theta * (d1[i] - d0[i]);
            }
        }
        c
    };
    let sample = |t: f64, x: &[f64], xd: &[f64], c: f64| Sample {
        t,
        zs: dot(&rs, x) + us * h,
        zu: dot(&ru, x) + uu * h,
        vs: dot(&rs, xd),
        vu: dot(&ru, xd),
        a_s: acc_of(xd),
        c,
    };
    let mut x = vec![0.0; n];
    let mut rk = Rk4::new(n);
    let mut samples = Vec::with_capacity(steps + 1);
    let c = rhs(&x, &mut rk.k1);
    samples.push(sample(0.0, &x, &rk.k1, c));
    for s in 0..steps {
        rk.step(&mut x, dt, |_, at, out| {
            rhs(at, out);
        });
        let t = (s + 1) as f64 * dt;
        let c = rhs(&x, &mut rk.k1);
        if !x.iter().all(|v| v.is_finite()) {
            return Err(SimError::NonFinite(t));
        }
        samples.push(sample(t, &x, &rk.k1, c));
    }
    Ok(Trajectory {
        samples,
        dt,
        height: h,
        kt,
        cmin,
        cmax,
    })
}

/// The cubic Hermite interpolant on [0, dt] through (f0, d0) and (f1, d1), at offset τ.
fn hermite(f0: f64, d0: f64, f1: f64, d1: f64, dt: f64, tau: f64) -> f64 {
    let s = tau / dt;
    let (s2, s3) = (s * s, s * s * s);
    (2.0 * s3 - 3.0 * s2 + 1.0) * f0
        + (s3 - 2.0 * s2 + s) * dt * d0
        + (-2.0 * s3 + 3.0 * s2) * f1
        + (s3 - s2) * dt * d1
}

/// The largest value of the Hermite cubic on [0, dt] and where it is.
fn hermite_max(f0: f64, d0: f64, f1: f64, d1: f64, dt: f64) -> (f64, f64) {
    // p'(s)/dt² as a quadratic in s: a s² + b s + c.
    let a = 3.0 * (2.0 * f0 + dt * d0 - 2.0 * f1 + dt * d1);
    let b = 2.0 * (-3.0 * f0 - 2.0 * dt * d0 + 3.0 * f1 - dt * d1);
    let c = dt * d0;
    let mut best = if f1 > f0 { (f1, dt) } else { (f0, 0.0) };
    let mut try_s = |s: f64| {
        if s > 0.0 && s < 1.0 {
            let v = hermite(f0, d0, f1, d1, dt, s * dt);
            if v > best.0 {
                best = (v, s * dt);
            }
        }
    };
    if a.abs() < 1e-300 {
        if b != 0.0 {
            try_s(-c / b);
        }
    } else {
        let disc = b * b - 4.0 * a * c;
        if disc >= 0.0 {
            let r = disc.sqrt();
            try_s((-b + r) / (2.0 * a));
            try_s((-b - r) / (2.0 * a));
        }
    }
    best
}

/// The largest value of a sampled signal f with rate d, refined between samples.
fn peak(tr: &Trajectory, f: impl Fn(&Sample) -> f64, d: impl Fn(&Sample) -> f64) -> (f64, f64) {
    let s = &tr.samples;
    let k = (0..s.len())
        .max_by(|&i, &j| f(&s[i]).total_cmp(&f(&s[j])))
        .unwrap_or(0);
    let mut best = (f(&s[k]), s[k].t);
    for i in [k.checked_sub(1), Some(k)].into_iter().flatten() {
        if i + 1 < s.len() {
            let (v, tau) = hermite_max(f(&s[i]), d(&s[i]), f(&s[i + 1]), d(&s[i + 1]), tr.dt);
            if v > best.0 {
                best = (v, s[i].t + tau);
            }
        }
    }
    best
}

/// Trapezoid rule of f² over the samples, divided by the horizon, square-rooted.
fn rms(tr: &Trajectory, f: impl Fn(&Sample) -> f64) -> f64 {
    let s = &tr.samples;
    let sum: f64 = s
        .windows(2)
        .map(|w| 0.5 * (f(&w[0]).powi(2) + f(&w[1]).powi(2)))
        .sum();
    let horizon = s.last().map_or(0.0, |l| l.t);
    (sum * tr.dt / horizon).sqrt()
}

/// The metrics of a continuous-law trajectory (same definitions as the exact path).
pub fn metrics(tr: &Trajectory) -> StepMetrics {
    let s = &tr.samples;
    let (h, kt) = (tr.height, tr.kt);
    let (zs_peak, zs_peak_time) = peak(tr, |p| p.zs, |p| p.vs);
    let travel_hi = peak(tr, |p| p.zs - p.zu, |p| p.vs - p.vu).0;
    let travel_lo = peak(tr, |p| p.zu - p.zs, |p| p.vu - p.vs).0;
    let tyre_hi = peak(tr, |p| kt * (p.zu - h), |p| kt * p.vu).0;
    let tyre_lo = peak(tr, |p| kt * (h - p.zu), |p| -kt * p.vu).0;
    // The acceleration has kinks where the damper saturates: the sampled maximum, refined by
    // a parabola through its neighbours when it is a smooth interior maximum.
    let acc_peak = {
        let k = (0..s.len())
            .max_by(|&i, &j| s[i].a_s.abs().total_cmp(&s[j].a_s.abs()))
            .unwrap_or(0);
        let mut a = s[k].a_s.abs();
        if k > 0 && k + 1 < s.len() {
            let (y0, y1, y2) = (s[k - 1].a_s.abs(), a, s[k + 1].a_s.abs());
            let den = y0 - 2.0 * y1 + y2;
            if den < 0.0 {
                let off = 0.5 * (y0 - y2) / den;
                if off.abs() <= 1.0 {
                    a = a.max(y1 - 0.25 * (y0 - y2) * off);
                }
            }
        }
        a
    };
    // Settling: the last exit from the ±2 % band, located on the Hermite cubic.
    let band = 0.02 * h.abs();
    let out = |p: &Sample| (p.zs - h).abs() > band;
    let horizon = s.last().map_or(0.0, |l| l.t);
    let settling_time = match (0..s.len()).rev().find(|&i| out(&s[i])) {
        None => 0.0,
        Some(i) if i + 1 == s.len() => horizon,
        Some(i) => {
            let (p, q) = (&s[i], &s[i + 1]);
            let side = (p.zs - h).signum();
            let f = |tau: f64| side * (hermite(p.zs, p.vs, q.zs, q.vs, tr.dt, tau) - h) - band;
            let (mut lo, mut hi) = (0.0, tr.dt);
            for _ in 0..60 {
                let mid = 0.5 * (lo + hi);
                if f(mid) > 0.0 {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            p.t + 0.5 * (lo + hi)
        }
    };
    // Regimes: at c_min, inside the band (following the law), at c_max.
    let regime = |c: f64| {
        if c <= tr.cmin {
            0
        } else if c >= tr.cmax {
            2
        } else {
            1
        }
    };
    let switches = s
        .windows(2)
        .filter(|w| regime(w[0].c) != regime(w[1].c))
        .count() as u64;
    StepMetrics {
        zs_peak,
        zs_peak_time,
        zs_overshoot: (zs_peak - h) / h,
        settling_time,
        acc_peak,
        acc_rms: rms(tr, |p| p.a_s),
        travel_peak: travel_hi.max(travel_lo),
        travel_rms: rms(tr, |p| p.zs - p.zu),
        tyre_force_peak: tyre_hi.max(tyre_lo),
        tyre_force_rms: rms(tr, |p| kt * (p.zu - h)),
        switches,
        sliding: 0,
        ..Default::default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::{continuous_damper, Law, Sensor};
    use crate::model::default_values;

    /// The laws at hand-worked states (c_sky = c_gnd = 2500, band 800 … 1500 Ns/m).
    #[test]
    fn continuous_laws_at_hand_checked_states() {
        let v = default_values();
        // Skyhook: z_s' = 0.1, v_rel = 0.2 → c_sky z_s'/v_rel = 1250, inside the band.
        assert_eq!(continuous_damper(0.1, -0.1, 0.2, 1.0, &v), 1250.0);
        // v_rel = 0.1 → 2500, clipped to c_max.
        assert_eq!(continuous_damper(0.1, 0.0, 0.1, 1.0, &v), 1500.0);
        // v_rel = 0.5 → 500, clipped to c_min.
        assert_eq!(continuous_damper(0.1, -0.4, 0.5, 1.0, &v), 800.0);
        // z_s' v_rel < 0: skyhook asks for no force → c_min.
        assert_eq!(continuous_damper(-0.1, 0.1, 0.2, 1.0, &v), 800.0);
        // Groundhook: −z_u' v_rel > 0 with z_u' = −0.1, v_rel = 0.25 → 2500·0.1/0.25 = 1000.
        assert_eq!(continuous_damper(0.15, -0.1, 0.25, 0.0, &v), 1000.0);
        // Hybrid α = 0.5 of the two: (0.5·2500·0.15 + 0.5·2500·0.1)/0.25 = 1250.
        assert_eq!(continuous_damper(0.15, -0.1, 0.25, 0.5, &v), 1250.0);
        // Never below c_min, so never active: the damper only dissipates.
        for (vs, vu, vr) in [(0.3, 0.1, -0.2), (-0.3, 0.2, 0.0), (0.0, 0.0, 0.0)] {
            for a in [0.0, 0.3, 1.0] {
                let c = continuous_damper(vs, vu, vr, a, &v);
                assert!((800.0..=1500.0).contains(&c));
            }
        }
        assert_eq!(Law::Hybrid.blend(&v), 0.5);
    }

    /// ADD's algebraic loop at hand-worked accelerations.
    #[test]
    fn add_is_solved_consistently() {
        use crate::control::add_blend;
        // Both ends keep z_s'' v_rel > 0: c_max.
        assert_eq!(add_blend(2.0, 1.0, 0.5), 1.0);
        // Both ends keep it ≤ 0: c_min.
        assert_eq!(add_blend(-2.0, -3.0, 0.5), 0.0);
        // c_min would ask for c_max (z_s'' = 2 > 0) and c_max for c_min (z_s'' = −2):
        // the blend at which z_s'' = 0, here halfway.
        assert_eq!(add_blend(2.0, -2.0, 0.5), 0.5);
        assert_eq!(add_blend(-3.0, 1.0, -0.5), 0.75);
    }

    /// Along an ADD trajectory every sample obeys the law with its own acceleration.
    #[test]
    fn add_trajectory_obeys_the_law_at_every_sample() {
        let j = StepJob {
            layout: crate::model::Layout::preset("conventional").unwrap(),
            values: default_values(),
            law: Law::Add,
            sensor: Sensor::Suspension,
            height: 0.02,
            road: crate::road::RoadShape::Step,
            duration: 2.0,
            struts: Default::default(),
            comfort: false,
            record_from: 0.0,
            dt: DT,
            stations: true,
        };
        let tr = integrate(&j, DT).unwrap();
        let (mut at_max, mut at_min, mut held) = (0, 0, 0);
        for p in &tr.samples[1..] {
            let prod = p.a_s * (p.vs - p.vu);
            if p.c >= tr.cmax {
                assert!(prod > 0.0, "c_max at {} with z_s'' v_rel = {prod}", p.t);
                at_max += 1;
            } else if p.c <= tr.cmin {
                at_min += 1;
            } else {
                // Inside the band the damper holds z_s'' at zero.
                assert!(p.a_s.abs() < 1e-9, "{} {}", p.t, p.a_s);
                held += 1;
            }
        }
        assert!(at_max > 100 && at_min > 100, "{at_max} {at_min} {held}");
    }

    /// The mixed SH–ADD rule and its loop at hand-worked states (ω_x = 10 rad/s).
    #[test]
    fn mixed_sh_add_at_hand_checked_states() {
        use crate::control::{mixed_blend, mixed_rule};
        // |z_s''| = 0.5 ≤ 10·0.1: skyhook's rule, z_s' v_d = 0.1·0.2 > 0 → on.
        assert!(mixed_rule(-0.5, 0.1, 0.2, 10.0));
        // |z_s''| = 2 > 1: ADD's rule, z_s'' v_d = −2·0.2 < 0 → off.
        assert!(!mixed_rule(-2.0, 0.1, 0.2, 10.0));
        // Both ends on, both ends off.
        assert_eq!(mixed_blend(0.5, 0.4, 0.1, 0.2, 10.0), 1.0);
        assert_eq!(mixed_blend(-3.0, -4.0, 0.1, 0.2, 10.0), 0.0);
        // On at c_min (z_s'' = 3, ADD's rule), off at c_max (z_s'' = −3, ADD's rule): going up
        // in θ the rule holds while z_s'' ≥ −1 (ADD's rule down to 1, skyhook's from 1 to −1)
        // and fails below, so it turns at z_s'' = −1, θ = 2/3.
        let th = mixed_blend(3.0, -3.0, 0.1, 0.2, 10.0);
        assert!((th - 2.0 / 3.0).abs() < 1e-12, "{th}");
    }

    /// Along a mixed SH–ADD trajectory every sample obeys the rule with its own acceleration,
    /// or sits on the rule's boundary.
    #[test]
    fn mixed_trajectory_obeys_the_rule_at_every_sample() {
        use crate::control::mixed_rule;
        let v = default_values();
        let omega = v[Param::OmegaX.index()];
        let j = StepJob {
            layout: crate::model::Layout::preset("conventional").unwrap(),
            values: v,
            law: Law::MixedShAdd,
            sensor: Sensor::Suspension,
            height: 0.02,
            road: crate::road::RoadShape::Step,
            duration: 2.0,
            struts: Default::default(),
            comfort: false,
            record_from: 0.0,
            dt: DT,
            stations: true,
        };
        let tr = integrate(&j, DT).unwrap();
        let (mut at_max, mut at_min) = (0, 0);
        for p in &tr.samples[1..] {
            let vd = p.vs - p.vu;
            let on = mixed_rule(p.a_s, p.vs, vd, omega);
            if p.c >= tr.cmax {
                assert!(on, "c_max at {} against the rule", p.t);
                at_max += 1;
            } else if p.c <= tr.cmin {
                at_min += 1;
            } else {
                // On the boundary: z_s'' = 0 or |z_s''| = ω_x |z_s'|.
                let edge = p.a_s.abs().min((p.a_s.abs() - omega * p.vs.abs()).abs());
                assert!(edge < 1e-9, "{} {}", p.t, edge);
            }
        }
        assert!(at_max > 100 && at_min > 100, "{at_max} {at_min}");
    }

    #[test]
    fn hermite_max_finds_the_vertex_of_a_parabola() {
        // f = 1 − (t − 0.3)², sampled at 0 and 1 with its rates: the cubic is exact.
        let f = |t: f64| 1.0 - (t - 0.3) * (t - 0.3);
        let d = |t: f64| -2.0 * (t - 0.3);
        let (v, t) = hermite_max(f(0.0), d(0.0), f(1.0), d(1.0), 1.0);
        assert!(
            (v - 1.0).abs() < 1e-15 && (t - 0.3).abs() < 1e-12,
            "{v} {t}"
        );
    }
}
