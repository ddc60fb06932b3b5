//! The exact piecewise-affine engine of the time job: the step, the bump and the sine road.
//!
//! The road is an input of each phase: a constant level plus, on a harmonic road (a sine, a
//! 1 − cos bump), two exosystem states appended to the network's, so that each mode is still
//! one affine LTI system `x' = A x + g` and everything below holds unchanged. A bump ends in
//! a second phase on the flat road ([`Phase`]).
//!
//! Every damping mode (the passive damper, c_min, c_max, and Filippov sliding on either factor
//! of the on-off law) is an affine LTI system `x' = A x + g`, solved in closed form through its
//! modal decomposition ([`mode`]). Each segment ([`segment`]) is probed ([`probe`]) on a step
//! of π/(8 ω_max) (ω_max the fastest oscillation of the point's modes); sign changes of the
//! switching factors, of the derivatives of the metrics ([`tracker`]) and of the settling
//! band are refined by safeguarded Newton on the analytic expressions, so switch instants and
//! peaks are located to a few ulps of time.
//!
//! Sliding: with the controlled damper between two nodes with inertia, the state matrix is
//! affine in c (`A(c) = A_min + (c − c_min) e dᵀ`). While a factor `f = hᵀx` is held at zero
//! the extra damper force φ that keeps `hᵀx' = 0` is *linear* in x, so sliding is itself an
//! LTI mode `x' = (I − e hᵀ/(hᵀe)) (A_min x + g)`, solved exactly like the others
//! ([`build`]). It ends when the equivalent damper `c_eq = c_min + φ/(dᵀx)` reaches c_min or
//! c_max, or the other factor changes sign.
//!
//! The on-off law's dead band v₀ replaces the factor v_rel by the band's edges v_rel ∓ v₀
//! (velocity rows with an offset): c_max needs z_s' > 0 with v_rel > v₀ or z_s' < 0 with
//! v_rel < −v₀. Sliding on an edge is the same construction with `f = hᵀx − v₀`; it has no
//! equilibrium (the stroke runs at v₀), so it takes the Taylor form.

// Small dense kernels: explicit indices read closer to the formulas.
#![allow(clippy::needless_range_loop)]

use faer::Mat;

use super::{RoadShape, SimError, StepJob, StepMetrics};
use crate::control::Law;
use crate::model::Param;

mod build;
mod comfort;
mod delay;
mod history;
mod law;
mod mode;
mod network;
mod periodic;
mod probe;
mod segment;
mod sim;
mod strut;
#[cfg(test)]
mod tests;
mod tracker;

use mode::{FDef, Mode, VM, VP, VREL, ZS1};
pub use periodic::{PeriodMap, PeriodOutputs, PeriodRun};
use sim::March;
use strut::{Cfg, StrutFns};
use tracker::Tracker;

/// One piece of the solution, kept for time histories.
#[derive(Clone, Debug)]
pub struct Segment {
    pub t0: f64,
    pub len: f64,
    mode: usize,
    /// The engine that ran it (its road phase and strut region), an index of
    /// `StepResponse::sims`.
    sim: usize,
    x0: Vec<f64>,
    /// The event functionals that ended it (none at a phase's end).
    ended: Vec<usize>,
}

/// The exact trajectory of a time job plus its metrics.
pub struct StepResponse {
    pub metrics: StepMetrics,
    pub segments: Vec<Segment>,
    sims: Vec<Sim>,
}

/// A stretch of the horizon with one form of the road: z_r = h + w₁, where w₁ is the first
/// of two exosystem states `w' = W w` after the network's (none on a flat stretch),
/// starting from `w0` (a later phase of the same exosystem resets them there).
#[derive(Clone, Copy, Debug)]
struct Phase {
    h: f64,
    exo: Exo,
    w0: [f64; 2],
    until: f64,
    /// Phases with the same key share their engines (same level and exosystem): a
    /// profile's pieces differ only in where their exosystem starts.
    key: usize,
}

/// The road's exosystem over a phase.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Exo {
    /// A flat road: z_r = h.
    None,
    /// A harmonic road, `W = ω [[0, 1], [−1, 0]]` (a sine, a 1 − cos bump).
    Harmonic(f64),
    /// A linear piece, `W = [[0, 1], [0, 0]]`: w₁ the height, w₂ its rate (m/s). Its Jordan
    /// block leaves the modes no equilibrium, so they take the Taylor form.
    Ramp,
}

impl Exo {
    /// W, where the phase has an exosystem.
    fn matrix(self) -> Option<[[f64; 2]; 2]> {
        match self {
            Exo::None => None,
            Exo::Harmonic(w) => Some([[0.0, w], [-w, 0.0]]),
            Exo::Ramp => Some([[0.0, 1.0], [0.0, 0.0]]),
        }
    }

    fn states(self) -> usize {
        if self == Exo::None {
            0
        } else {
            2
        }
    }
}

/// Phase k of a job's road, or None past the last: one for a step or a sine; a bump's
/// harmonic stretch, then the flat road after it (the exosystem dropped: z_r is 0 and stays
/// 0); a profile's linear pieces up to the horizon, then its last height.
fn phase(job: &StepJob, k: usize) -> Option<Phase> {
    let (hgt, t_end) = (job.height, job.duration);
    let tau = 2.0 * std::f64::consts::PI;
    let flat = |h: f64, key: usize| Phase {
        h,
        exo: Exo::None,
        w0: [0.0; 2],
        until: t_end,
        key,
    };
    match &job.road {
        RoadShape::Step => (k == 0).then(|| flat(hgt, 0)),
        &RoadShape::Sine { frequency } => (k == 0).then_some(Phase {
            h: 0.0,
            exo: Exo::Harmonic(tau * frequency),
            w0: [0.0, hgt],
            until: t_end,
            key: 0,
        }),
        &RoadShape::Bump { length, speed } => {
            let over = length / speed;
            match k {
                0 => Some(Phase {
                    h: hgt / 2.0,
                    exo: Exo::Harmonic(tau * speed / length),
                    w0: [-hgt / 2.0, 0.0],
                    until: over.min(t_end),
                    key: 0,
                }),
                1 if over < t_end => Some(flat(0.0, 1)),
                _ => None,
            }
        }
        RoadShape::Profile(p) => {
            // The profile's heights per unit of its scale, times the job's height.
            let unit = hgt / p.scale();
            let pieces = p.len() - 1;
            if k < pieces {
                let (t0, z0, slope) = p.piece(k);
                (k == 0 || t0 < t_end).then(|| Phase {
                    h: 0.0,
                    exo: Exo::Ramp,
                    w0: [z0 * unit, slope * unit],
                    until: p.time(k + 1).min(t_end),
                    key: 0,
                })
            } else {
                (k == pieces && p.time(pieces) < t_end).then(|| flat(p.final_height() * unit, 1))
            }
        }
    }
}

/// Runs a job's phases in turn, carrying the state (the network's part of it) and the
/// metric tracker across; within a phase, the strut's regions in turn, each on its own
/// engine (built on first entry). `keep` keeps the segments for a time history; `start`
/// is the network's state at t = 0 (at rest where None).
fn run_phases(job: &StepJob, keep: bool, start: Option<&[f64]>) -> Result<StepResponse, SimError> {
    let mut pool = Pool::default();
    let m = march_phases(job, keep, start, &mut pool)?;
    Ok(StepResponse {
        metrics: m.metrics,
        segments: m.segments,
        sims: pool.sims,
    })
}

/// The engines of a job, one per (road phase, strut region), built on first entry; a
/// caller that runs the same job again (the period map) keeps them. `horizon` sets their
/// probe step where given (else the job's duration).
#[derive(Default)]
struct Pool {
    sims: Vec<Sim>,
    keys: Vec<(usize, Cfg)>,
    horizon: Option<f64>,
    /// The runs read no metrics (the period map reads the segments).
    quiet: bool,
}

/// The march of [`run_phases`] on the engines of `pool`; returns the finished march.
fn march_phases(
    job: &StepJob,
    keep: bool,
    start: Option<&[f64]>,
    pool: &mut Pool,
) -> Result<March, SimError> {
    let quiet = pool.quiet;
    let level = job.road.final_level() * job.height;
    let Pool {
        sims,
        keys,
        horizon,
        ..
    } = pool;
    let horizon = horizon.unwrap_or(job.duration);
    let mut march: Option<March> = None;
    let mut cfg = Cfg::default();
    let mut k = 0;
    while let Some(ph) = phase(job, k) {
        k += 1;
        let mut entering = true;
        loop {
            let si = match keys.iter().position(|&key| key == (ph.key, cfg)) {
                Some(i) => i,
                None => {
                    sims.push(Sim::with_horizon(job, &ph, cfg, horizon)?);
                    keys.push((ph.key, cfg));
                    sims.len() - 1
                }
            };
            let sim = &mut sims[si];
            let m = march.get_or_insert_with(|| {
                let mut tr = Tracker::new(level, job.height);
                // A job with a record (a random road's) reports its RMS values only.
                tr.aw = sim
                    .squares
                    .get(3)
                    .copied()
                    .filter(|_| job.record_from == 0.0);
                let mut x = vec![0.0; sim.nx];
                if let Some(x0) = start {
                    let n = x0.len().min(sim.nx);
                    x[..n].copy_from_slice(&x0[..n]);
                }
                let mut m = March::new(x, tr, keep);
                m.from_rest = start.is_none();
                m.tr.quiet = quiet;
                m
            });
            if entering {
                entering = false;
                // The record starts at a phase boundary (a random road's station).
                if m.tr.record.is_none() && m.t >= job.record_from * (1.0 - RECORD_START_ULPS) {
                    m.tr.record = Some((m.t, m.tr.ints.clone()));
                }
                // Each phase takes the network's states; its exosystem starts from `w0`.
                let base = sim.nx - ph.exo.states();
                m.x.truncate(base.min(m.x.len()));
                m.x.resize(sim.nx, 0.0);
                if ph.exo != Exo::None {
                    m.x[base..].copy_from_slice(&ph.w0);
                }
                // Just after t = 0 the road may already hold the strut in another region
                // (a drop deeper than the tyre's static deflection lifts the wheel).
                if m.t == 0.0 && job.has_regions() {
                    let first = sim.region_after(m, &[]);
                    if first != cfg {
                        m.enter(cfg, first);
                        cfg = first;
                        continue;
                    }
                }
            }
            let next = if sim.delay > 0.0 {
                sim.start_delayed(m);
                sim.march_delayed(m, ph.until, si)?
            } else {
                sim.start(m)?;
                sim.march(m, ph.until, si)?
            };
            match next {
                Some(c) => {
                    m.enter(cfg, c);
                    // The passive damper's regimes are its two sides.
                    if job.law == Law::Passive && c.extend != cfg.extend {
                        m.metrics.switches += 1;
                    }
                    cfg = c;
                }
                None => break,
            }
        }
    }
    let mut m = march.expect("a job has a phase");
    m.tr.finish(job.duration, &mut m.metrics);
    if job.struts.stops {
        let v = &job.values;
        let over = m.metrics.travel_peak - v[Param::StopGap.index()];
        m.metrics.stop_hits = Some(m.stop_hits);
        m.metrics.stop_force_peak = Some(v[Param::KStop.index()] * over.max(0.0));
    }
    if job.struts.lift_off {
        m.metrics.contact_loss_time = Some(m.air_time);
        m.metrics.lift_offs = Some(m.lift_offs);
    }
    Ok(m)
}

struct SlideData {
    e: Vec<f64>,
    d_row: Vec<f64>,
    d_c: f64,
    dc: f64,
}

struct Sim {
    nx: usize,
    fdefs: Vec<FDef>,
    modes: Vec<Option<Mode>>,
    h: f64,
    duration: f64,
    law: Law,
    c_min: f64,
    pos: Mat<f64>,
    pos_u: Vec<f64>,
    node_b: Option<usize>,
    slide: Option<SlideData>,
    /// The continuous law's table (its target modes are 2, 3, …) and each target's excess
    /// force over c_min v_d as a row over the state, φ = pᵀx + p_c.
    pwl: Option<law::PwlLaw>,
    excess: Vec<(Vec<f64>, f64)>,
    /// The road's varying part over the state (the exosystem's w₁; zeros without one):
    /// z_r = h + zr_row · x.
    zr_row: Vec<f64>,
    /// The road's height scale |height|, m: the size at rest where the road ends at 0.
    scale: f64,
    /// The on-off damper's response delay, s (0: the ideal damper).
    delay: f64,
    /// Probe step: π/(8 ω_max) over the fixed modes, at most T/500.
    delta: f64,
    /// The on-off law has a dead band (its fixed modes' events are ZS1, VP, VM).
    dead_band: bool,
    /// The controlled damper's stroke rate as a velocity row and road coefficient (times
    /// h) when a terminal is loose (then it is not the rate of a position row).
    loose_stroke: Option<(Vec<f64>, f64)>,
    /// Node b's history columns: its position if it has one, and its velocity as a row of
    /// the state where it is loose but inertial (the row is then the same in every mode).
    b_has_pos: bool,
    b_vel: Option<Vec<f64>>,
    /// The strut region this engine runs, its switching functionals and their events
    /// (the last of every mode's events).
    cfg: Cfg,
    strut_fns: StrutFns,
    strut_events: Vec<usize>,
    /// The phase is a linear piece of a profile (the ramp exosystem's two last states).
    ramp: bool,
    /// The functionals whose squares are integrated: a, F_t, d, then a_w with the filter.
    squares: Vec<usize>,
}

/// A phase that starts this fraction short of `StepJob::record_from` starts the record (its
/// station's time, x / v, may round a unit below it).
const RECORD_START_ULPS: f64 = 1e-12;
/// A fixed mode fails the point as unstable when max Re λ exceeds this fraction of its
/// largest |λ| (at least 1/s): rounding cannot push a stable mode that far.
const UNSTABLE_GROWTH: f64 = 1e-9;
/// The probe step is at most the horizon over this many steps ...
const PROBES_PER_HORIZON: f64 = 500.0;
/// ... and at most the fastest oscillation's half period over this many (π/(8 ω_max)): a
/// factor has at most one turn toward zero between two probes.
const PROBES_PER_HALF_PERIOD: f64 = 8.0;
/// Zeno guards: a segment shorter than `TINY_SEGMENT` s counts toward a run of at most
/// `MAX_TINY_SEGMENTS`, and a point has at most `MAX_SEGMENTS` segments; past either the
/// switching does not progress and the point gets a status.
const TINY_SEGMENT: f64 = 1e-12;
const MAX_TINY_SEGMENTS: usize = 1000;
const MAX_SEGMENTS: usize = 1_000_000;
/// A point's work budget in probe steps: past it the point is a status row that names its
/// probe step and horizon (about four seconds of one core; a map point takes ~200).
const MAX_PROBES: u64 = 50_000_000;
/// A probe of a Taylor-form segment counts this many toward the budget: its cell costs
/// about 7 modal probes (0.69 µs against 94 ns, measured here on 4-state points: a stiff
/// tyre and an undamped one running into the budget), so a stiff point that needs the
/// Taylor form meets the budget in about the same wall time.
const TAYLOR_PROBE_COST: u64 = 8;
/// A probe stride is at most this fraction of what the rate bounds prove uneventful ...
const STRIDE_SAFETY: f64 = 0.9;
/// ... and at most this many probe steps.
const MAX_STRIDE_STEPS: f64 = 1e6;

/// A derivative of a functional counts as nonzero (it gives the sign just after an
/// instant) above this fraction of its rounding scale.
const SIGN_TOLERANCE: f64 = 1e-10;
/// ... and above this many rounding units of the state it is computed from (the state's own
/// resolution: a derivative is a row times the deviation from the equilibrium, whose
/// rounding is that of the state).
const SIGN_ROUNDING: f64 = 4.0 * f64::EPSILON;
/// A mode's `xss` is its equilibrium when A xss + g vanishes to this fraction of its terms.
const EQUILIBRIUM_RESIDUAL: f64 = 1e-12;
/// The motion has come to rest when the state is within this fraction of the equilibrium's
/// size of the equilibrium (velocities over the fastest rate): about 1e4 rounding units, where
/// the factors' signs are still resolved; a little below it a velocity's derivative is lost
/// in the rounding of the positions it is computed from. The rest of the horizon is then the
/// equilibrium itself: the motion left is 1e-12 of the step, nothing any metric can show.
const REST_TOLERANCE: f64 = 1e-12;
/// The c_max and c_min modes differ by Δc e dᵀ (rank one) to this fraction of the largest
/// entry of A (and in g to `SLIDE_G_TOLERANCE`), or the point has no sliding construction.
const SLIDE_RANK_ONE_TOLERANCE: f64 = 1e-9;
const SLIDE_G_TOLERANCE: f64 = 1e-12;
/// The damper cannot hold a surface whose hᵀe is below this fraction of |h| |e|.
const SLIDE_HOLD_TOLERANCE: f64 = 1e-12;
/// A metric is retired when its bound is below the running peak by this fraction.
const RETIRE_MARGIN: f64 = 1e-12;
/// Eigenvalues closer than this fraction of the spectral radius are a cluster: the sliding
/// mode is treated as defective (Taylor form) without the eigenvector attempt.
const CLUSTER_TOLERANCE: f64 = 1e-6;

/// The masses do not see the damper when the rows z A^k of z_s and z_u agree between the
/// c_min and c_max modes to this fraction of |A|^k.
const BLIND_TOLERANCE: f64 = 1e-12;

/// Event roots this close (s, relative to the segment's start) are simultaneous.
const SIMULTANEOUS: f64 = 1e-15;

/// Signs of the fixed modes' event factors just after an instant, per mode.
type Signs = [[f64; 3]; 2];

/// The sliding modes by (held factor, the other factor that ends them), at mode index
/// 2 + position.
const SLIDES: [(usize, usize); 5] = [(ZS1, VREL), (VREL, ZS1), (VP, ZS1), (VM, ZS1), (ZS1, VM)];

fn sign(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// Computes the exact response of one grid point, with its segments (for histories).
pub fn step_response(job: &StepJob) -> Result<StepResponse, SimError> {
    run_phases(job, true, None)
}

/// The metrics of one grid point's exact response, keeping no trajectory.
pub fn exact_metrics(job: &StepJob) -> Result<StepMetrics, SimError> {
    Ok(run_phases(job, false, None)?.metrics)
}
