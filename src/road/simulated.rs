//! Time-domain random road: seeded ISO 8608 road realisations and the simulated response of
//! any law on them, with the Wk filter run as states of the simulation.
//!
//! A realisation is a sum of cosines, z_r(t) = Σ a_k cos(2π n_k v t + φ_k), over `COSINES`
//! spatial frequencies n_k log-spaced on [0.01, 10] cycles/m (bin centres), amplitudes
//! a_k = √(2 Gd(n_k) Δn_k), phases uniform from a SplitMix64 stream of (seed, realisation).
//! The same seed gives the same road, hence the same bytes. The response is integrated by
//! classical RK4 at a fixed step (the damper mode chosen by the law at every stage), so
//! unlike the step maps these metrics are not exact: a switching law's discontinuity costs
//! O(dt) locally, far below the statistical spread of a finite record, and the passive
//! response is tested against the exact expectation of the sum of cosines.

// Small dense kernels: explicit indices read closer to the formulas.
#![allow(clippy::needless_range_loop)]

use faer::c64;

use crate::comfort::Wk;
use crate::control::{continuous_blend, Law, Velocities};
use crate::model::{Layout, Param, PhysicsError, StateSpace, Terminal, Values, NODE_S, NODE_U};
use crate::numerics::dense::{dot, row_major};
use crate::numerics::rk4::{Rk4, Stage};
use crate::road::RandomRoad;
use crate::road::RmsMetrics;

pub use super::random::{cosines, COSINES, N_HI, N_LO, WARM_UP};

/// A realisation sampled every dt/2: z_r and z_r' at t = j dt/2.
pub struct Profile {
    pub dt: f64,
    pub z: Vec<f64>,
    pub dz: Vec<f64>,
}

impl Profile {
    /// `duration` s of the realisation (warm-up included by the caller), by phasor rotation
    /// re-anchored to the exact phase every 4096 samples.
    pub fn new(cos: &[(f64, f64, f64)], duration: f64, dt: f64) -> Profile {
        let h = 0.5 * dt;
        let n = (duration / h).ceil() as usize + 3;
        let (mut z, mut dz) = (vec![0.0; n], vec![0.0; n]);
        for &(a, w, phi) in cos {
            let step = c64::new((w * h).cos(), (w * h).sin());
            let mut p = c64::new(0.0, 0.0);
            for j in 0..n {
                if j % 4096 == 0 {
                    let th = w * h * j as f64 + phi;
                    p = c64::new(th.cos(), th.sin());
                }
                z[j] += a * p.re;
                dz[j] -= a * w * p.im;
                p *= step;
            }
        }
        Profile { dt, z, dz }
    }
}

/// The time step for a road up to ω_max (rad/s) and modes up to |λ| = `rate`: ω dt ≤ 1/4.
pub fn step_for(road: &RandomRoad, rate: f64) -> f64 {
    let w = 2.0 * std::f64::consts::PI * N_HI * road.speed;
    (0.25 / w.max(rate)).min(1e-3)
}

/// Rows over the state of one mode for the simulation's outputs.
struct ModeRows {
    a: Vec<f64>,
    g: Vec<f64>,
    n: usize,
}

/// The outputs' rows (shared by the modes: positions do not depend on c).
struct Outputs {
    /// z = r·x + u z_r for the body s and the wheel u.
    rows: [(Vec<f64>, f64); 2],
    /// The controlled damper's stroke (from − to), whose rate the continuous laws read.
    damper: (Vec<f64>, f64),
    /// Its rate as a velocity row and road coefficient, where a terminal is loose (has no
    /// position).
    loose: Option<(Vec<f64>, f64)>,
}

/// What a law reads: the point's values (gains and band).
struct Control<'a> {
    values: &'a Values,
}

/// The RMS metrics of one point over one realisation, by RK4 at the profile's step.
#[allow(clippy::too_many_arguments)]
fn simulate(
    modes: &[ModeRows],
    outs: &Outputs,
    law: Law,
    ctl: &Control,
    kt: f64,
    wk: &Wk,
    profile: &Profile,
    record: f64,
) -> [f64; 4] {
    let n = modes[0].n;
    let nw = 8;
    let dt = profile.dt;
    // Start at the static equilibrium of z_r(0) (x_ss = z_r(0) times the static rows).
    let mut x = vec![0.0; n + nw];
    let xss = static_state(&modes[0]);
    for i in 0..n {
        x[i] = xss[i] * profile.z[0];
    }
    let quads = wk.quads();
    // Position rows of the body and the wheel: their rates are velocity states whatever c.
    let (rs, ru) = (&outs.rows[0].0, &outs.rows[1].0);
    let rd = &outs.damper.0;
    // z_s'' = w · x' + (r_s · g) z_r' with w = r_s A (the position rows of A do not depend on c).
    let acc_row: Vec<f64> = (0..n)
        .map(|j| (0..n).map(|i| rs[i] * modes[0].a[i * n + j]).sum())
        .collect();
    let acc_g: f64 = (0..n).map(|i| rs[i] * modes[0].g[i]).sum();
    let watched: Vec<usize> = (0..n)
        .filter(|&i| rs[i] != 0.0 || ru[i] != 0.0 || rd[i] != 0.0)
        .collect();
    // State derivative at a stage into `out`; returns (a_s, Wk-weighted a_s).
    let rhs = |x: &[f64], zr: f64, dzr: f64, out: &mut [f64]| -> (f64, f64) {
        // The law's velocities from the rates of the two positions (velocity states whatever c).
        let (vs, vu, vd) = if law == Law::Passive {
            (0.0, 0.0, 0.0)
        } else {
            let md = &modes[0];
            let (mut vs, mut vu) = (outs.rows[0].1 * dzr, outs.rows[1].1 * dzr);
            let mut vd = outs.damper.1 * dzr;
            for &i in &watched {
                let xd = dot(&md.a[i * n..(i + 1) * n], &x[..n]) + md.g[i] * zr;
                vs += rs[i] * xd;
                vu += ru[i] * xd;
                vd += rd[i] * xd;
            }
            if let Some((row, u)) = &outs.loose {
                vd = dot(row, &x[..n]) + u * zr;
            }
            (vs, vu, vd)
        };
        // z_s'' at either end of the band: w · (A x + g z_r) + (r_s · g) z_r'.
        let acc = |m: &ModeRows| -> f64 {
            (0..n)
                .map(|j| acc_row[j] * (dot(&m.a[j * n..(j + 1) * n], &x[..n]) + m.g[j] * zr))
                .sum::<f64>()
                + acc_g * dzr
        };
        // The blend θ between the c_min mode (0) and the c_max mode (1): A is affine in c.
        let theta = match law {
            Law::Passive => 0.0,
            Law::OnOff => {
                let vrel = vs - vu;
                let band = ctl.values[Param::DeadBand.index()];
                f64::from(u8::from(vs * vrel > 0.0 && vrel.abs() > band))
            }
            _ => {
                let at = Velocities { vs, vu, vd };
                continuous_blend(law, at, ctl.values, || {
                    (acc(&modes[0]), acc(&modes[modes.len() - 1]))
                })
                .1
            }
        };
        let (m0, m1) = (&modes[0], &modes[modes.len() - 1]);
        for i in 0..n {
            let d0 = dot(&m0.a[i * n..(i + 1) * n], &x[..n]) + m0.g[i] * zr;
            out[i] = if theta == 0.0 {
                d0
            } else if theta == 1.0 {
                dot(&m1.a[i * n..(i + 1) * n], &x[..n]) + m1.g[i] * zr
            } else {
                let d1 = dot(&m1.a[i * n..(i + 1) * n], &x[..n]) + m1.g[i] * zr;
                d0 + theta * (d1 - d0)
            };
        }
        // a_s = r_s · x'' with x'' = A x' + g z_r'; the position rows of A do not depend on c.
        let m = m0;
        let mut acc = 0.0;
        for &i in &watched {
            if rs[i] != 0.0 {
                acc += rs[i] * (dot(&m.a[i * n..(i + 1) * n], &out[..n]) + m.g[i] * dzr);
            }
        }
        // Wk cascade: each quad in controllable form, input the previous one's output.
        let mut u = acc;
        for (q, (num, den)) in quads.iter().enumerate() {
            let (x1, x2) = (x[n + 2 * q], x[n + 2 * q + 1]);
            out[n + 2 * q] = x2;
            out[n + 2 * q + 1] = -den[0] * x1 - den[1] * x2 + u;
            u = (num[0] - num[2] * den[0]) * x1 + (num[1] - num[2] * den[1]) * x2 + num[2] * u;
        }
        (acc, u)
    };
    let steps = ((WARM_UP + record) / dt).round() as usize;
    let start = (WARM_UP / dt).round() as usize;
    let mut rk = Rk4::new(n + nw);
    let mut sums = [0.0f64; 4];
    let mut count = 0usize;
    // k1 of a step is the derivative at its start, which is also where the previous step's
    // outputs are read: one evaluation serves both.
    rhs(&x, profile.z[0], profile.dz[0], &mut rk.k1);
    for s in 0..steps {
        let j = 2 * s;
        let (z1, z2) = (profile.z[j + 1], profile.z[j + 2]);
        let (d1, d2) = (profile.dz[j + 1], profile.dz[j + 2]);
        rk.step(&mut x, dt, |stage, at, out| {
            let (z, d) = match stage {
                Stage::Mid => (z1, d1),
                Stage::End => (z2, d2),
            };
            rhs(at, z, d, out);
        });
        // The next step's k1, and the outputs at this step's end.
        let (acc, weighted) = rhs(&x, z2, d2, &mut rk.k1);
        if s + 1 > start {
            let pos = |k: usize| dot(&outs.rows[k].0, &x[..n]) + outs.rows[k].1 * z2;
            let travel = pos(0) - pos(1);
            let tyre = kt * (pos(1) - z2);
            for (sum, v) in sums.iter_mut().zip([acc, weighted, travel, tyre]) {
                *sum += v * v;
            }
            count += 1;
        }
    }
    sums.map(|v| (v / count as f64).sqrt())
}

/// The state at static equilibrium for z_r = 1: x_ss = −A⁻¹ g.
fn static_state(m: &ModeRows) -> Vec<f64> {
    let n = m.n;
    match crate::numerics::dense::small_inverse(&m.a, n) {
        Some(inv) => (0..n)
            .map(|i| -(0..n).map(|j| inv[i * n + j] * m.g[j]).sum::<f64>())
            .collect(),
        None => vec![0.0; n],
    }
}

/// Mean and sample spread over the realisations of each metric: (acc, acc_wk, travel,
/// tyre force, tyre load ratio).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RandomMetrics {
    pub mean: RmsMetrics,
    pub spread: RmsMetrics,
}

impl RandomMetrics {
    /// The mean over the realisations and the sample standard deviation (0 for one) of each
    /// of the five values (`RmsMetrics::from_values` order).
    pub fn from_runs(runs: &[[f64; 5]]) -> RandomMetrics {
        let k = runs.len() as f64;
        let mean: [f64; 5] = std::array::from_fn(|i| runs.iter().map(|r| r[i]).sum::<f64>() / k);
        let spread: [f64; 5] = std::array::from_fn(|i| {
            if runs.len() < 2 {
                return 0.0;
            }
            (runs.iter().map(|r| (r[i] - mean[i]).powi(2)).sum::<f64>() / (k - 1.0)).sqrt()
        });
        RandomMetrics {
            mean: RmsMetrics::from_values(mean),
            spread: RmsMetrics::from_values(spread),
        }
    }

    /// Every mean and spread is finite.
    pub fn all_finite(&self) -> bool {
        [&self.mean, &self.spread]
            .iter()
            .all(|m| m.values().iter().all(|v| v.is_finite()))
    }
}

/// Simulates one point on every profile and averages. `law` passive uses c; on-off switches
/// between c_min and c_max on z_s' (z_s' − z_u') (the suspension sensor).
pub fn random_response(
    layout: &Layout,
    values: &Values,
    law: Law,
    profiles: &[Profile],
    record: f64,
    wk: &Wk,
) -> Result<RandomMetrics, PhysicsError> {
    let dampers: Vec<f64> = match law {
        Law::Passive => vec![values[Param::C.index()]],
        _ => vec![values[Param::CMin.index()], values[Param::CMax.index()]],
    };
    let spaces = dampers
        .iter()
        .map(|&c| StateSpace::of_point(layout, values, c))
        .collect::<Result<Vec<_>, _>>()?;
    let modes: Vec<ModeRows> = spaces
        .iter()
        .map(|ss| ModeRows {
            a: row_major(ss.a.as_ref()),
            g: ss.g.clone(),
            n: ss.a.nrows(),
        })
        .collect();
    let ss = &spaces[0];
    let n = ss.a.nrows();
    let row = |t: Terminal| -> (Vec<f64>, f64) {
        match t {
            Terminal::Node(i) => ((0..n).map(|j| ss.pos[(i, j)]).collect(), ss.pos_u[i]),
            Terminal::Road => (vec![0.0; n], 1.0),
        }
    };
    let (s, u) = (Terminal::Node(NODE_S), Terminal::Node(NODE_U));
    let damper = match layout.controlled_damper() {
        Some(e) => {
            let ((a, ca), (b, cb)) = (row(e.from), row(e.to));
            (a.iter().zip(&b).map(|(x, y)| x - y).collect(), ca - cb)
        }
        None => (vec![0.0; n], 0.0),
    };
    let outs = Outputs {
        rows: [row(s), row(u)],
        damper,
        loose: layout.controlled_damper().and_then(|e| ss.loose_stroke(e)),
    };
    if law.continuous() {
        let ends = (dampers[0], &spaces[0]);
        StateSpace::check_affine(layout, values, ends, (dampers[1], &spaces[1]))?;
    }
    let ctl = Control { values };
    let kt = layout.tyre_stiffness(values);
    let load = layout.static_load(values);
    let runs: Vec<[f64; 5]> = profiles
        .iter()
        .map(|p| {
            let r = simulate(&modes, &outs, law, &ctl, kt, wk, p, record);
            [r[0], r[1], r[2], r[3], r[3] / load]
        })
        .collect();
    Ok(RandomMetrics::from_runs(&runs))
}
