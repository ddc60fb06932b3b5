//! The periodic frequency job (`[frequency] method = "periodic"`): at each frequency of the
//! grid, the periodic steady state of the point's own law under z_r = A sin(2π f t), found by
//! shooting on the exact engine, and its outputs' first-harmonic gains.
//!
//! Shooting: Newton on the period map P (one period of the exact engine from a state at the
//! sine's zero phase), `(I − M) δ = P(x) − x` with M its closed-form monodromy, warm-started
//! by extrapolating the two previous frequencies' orbits. A step that does not halve the residual is
//! followed by a plain period (the motion itself), so a Newton step that lands across a
//! change of the switching sequence is pulled back by the attractor. The orbit is periodic
//! when one period changes every state by at most `PERIODIC_TOLERANCE` of that state's range
//! over the period and the monodromy's spectral radius is below 1 (it attracts).
//!
//! Where no such orbit is found (Newton does not converge, or converges to an orbit that
//! repels) the motion itself is simulated from rest for `SETTLE_SECONDS` (next to a flagged
//! frequency: on from its motion for `SETTLE_CONTINUED_SECONDS`), and the gains are
//! those of the next `WINDOW_SECONDS` (at least `WINDOW_PERIODS` periods), flagged
//! `periodic = false`: the first harmonic at the forcing frequency over that window, and
//! half the peak-to-peak over it, of motion that does not repeat (sub-harmonic,
//! quasi-periodic or chaotic) — a snapshot, not a steady-state gain. If the settled motion
//! does repeat (an attracting orbit Newton did not reach), it is that orbit.

use faer::c64;

use super::peaks::{refine_max, scan};
use super::{Curves, FreqGrid, FreqMetrics};
use crate::engine::{PeriodMap, PeriodRun, SimError, StepJob};
use crate::numerics::dense::{lu_factor, lu_solve};
use crate::numerics::eigen::eigenvalues;
use crate::road::RoadShape;

/// Newton stops once a period changes the state by at most this fraction of its range.
pub const NEWTON_TOLERANCE: f64 = 1e-12;
/// An orbit counts as period-1 once one period changes every state by at most this fraction
/// of that state's range over the period.
pub const PERIODIC_TOLERANCE: f64 = 1e-9;
/// At most this many periods of shooting (each a Newton or a plain step) per frequency.
pub const NEWTON_PERIODS: usize = 24;
/// Next to a frequency whose motion did not repeat, shooting from the settled motion takes
/// at most this many periods (an orbit the motion has come near is found in a few; a
/// motion that wanders only spends them).
pub const NEWTON_PERIODS_FOLLOWING: usize = 8;
/// A Newton step that leaves more than this fraction of the previous residual is followed
/// by a plain period.
const CONTRACTION: f64 = 0.5;
/// Where shooting finds no attracting orbit, the motion from rest settles this long, s
/// (the seed's slowest mode, the body's, decays by e⁻¹⁰ in about 4 s), or this long from
/// the neighbouring frequency's settled motion (a slow sweep's: its transient is the small
/// change of frequency) ...
pub const SETTLE_SECONDS: f64 = 5.0;
pub const SETTLE_CONTINUED_SECONDS: f64 = 0.5;
/// ... and its gains are taken over the next this long, s, and at least this many periods.
pub const WINDOW_SECONDS: f64 = 0.5;
pub const WINDOW_PERIODS: usize = 10;
/// An orbit attracts when its monodromy's spectral radius is below this.
const ATTRACTING: f64 = 1.0 - 1e-12;

/// A frequency's steady state: gains (|first harmonic| / A) and phases (rad, against the
/// road's sine) per output, half peak-to-peak over A, and whether it is a period-1 orbit.
#[derive(Clone, Debug)]
pub struct Steady {
    pub gain: [f64; 4],
    pub phase: [f64; 4],
    pub p2p: [f64; 4],
    pub periodic: bool,
    /// The largest change of a state over the last period, relative to its range.
    pub residual: f64,
    /// The orbit's state at the sine's zero phase (the next frequency's first guess).
    pub x: Vec<f64>,
    /// Periods run to find it.
    pub periods: usize,
    /// Where not periodic: the settled motion's state at the window's end (zero phase), from
    /// which the next frequency's motion continues.
    pub motion: Option<Vec<f64>>,
}

/// The job's sine road at `hz` (its height is the amplitude A).
pub fn at_frequency(job: &StepJob, hz: f64) -> StepJob {
    let mut j = job.clone();
    j.road = RoadShape::Sine { frequency: hz };
    j.duration = 1.0 / hz;
    j
}

/// Per state, the change over a period relative to the state's range; the largest.
fn residual(run: &PeriodRun, x: &[f64]) -> f64 {
    let top = run.range.iter().fold(0.0f64, |m, v| m.max(*v));
    let floor = f64::MIN_POSITIVE.max(1e-300 * top);
    run.end
        .iter()
        .zip(x)
        .zip(&run.range)
        .map(|((e, x), r)| (e - x).abs() / r.max(floor))
        .fold(0.0, f64::max)
}

/// The Newton step from x: x + δ with (I − M) δ = P(x) − x; None where M is missing (a
/// grazing crossing) or I − M singular.
fn newton_step(run: &PeriodRun, x: &[f64]) -> Option<Vec<f64>> {
    let n = x.len();
    if run.monodromy.len() != n * n {
        return None;
    }
    let mut a: Vec<f64> = run.monodromy.iter().map(|m| -m).collect();
    for i in 0..n {
        a[i * n + i] += 1.0;
    }
    let mut piv = vec![0usize; n];
    if !lu_factor(&mut a, &mut piv, n) {
        return None;
    }
    let mut d: Vec<f64> = run.end.iter().zip(x).map(|(e, x)| e - x).collect();
    lu_solve(&a, &piv, &mut d, n);
    let next: Vec<f64> = x.iter().zip(&d).map(|(x, d)| x + d).collect();
    next.iter().all(|v| v.is_finite()).then_some(next)
}

/// Whether the monodromy's spectral radius is below 1 (faer decides where the small solver
/// does not converge).
fn attracting(run: &PeriodRun, n: usize) -> bool {
    if run.monodromy.len() != n * n {
        return false;
    }
    eigenvalues(&run.monodromy, n).is_some_and(|lam| lam.iter().all(|l| l.norm() < ATTRACTING))
}

/// The steady state of `job` (a sine road at its frequency) from the guess `x0` (at rest
/// where None); `motion` is the neighbouring frequency's settled motion where it had no
/// periodic orbit.
pub fn steady_state(
    job: &StepJob,
    x0: Option<&[f64]>,
    motion: Option<&[f64]>,
) -> Result<Steady, SimError> {
    solve(job, x0, motion, true)
}

/// [`steady_state`], with the half peak-to-peak gains only where `p2p` (else 0).
///
/// Next to a frequency whose motion did not repeat (`motion`), the motion is followed
/// first, as in a slow sweep: it settles for `SETTLE_CONTINUED_SECONDS`, and shooting starts
/// from there (at most `NEWTON_PERIODS_FOLLOWING` periods); where it finds no attracting
/// orbit the window follows at once. Elsewhere shooting starts from the guess, and the
/// motion from rest is settled only where it finds no attracting orbit.
fn solve(
    job: &StepJob,
    x0: Option<&[f64]>,
    motion: Option<&[f64]>,
    p2p: bool,
) -> Result<Steady, SimError> {
    let RoadShape::Sine { frequency: hz } = job.road else {
        unreachable!("a steady state is of a sine road");
    };
    let mut map = PeriodMap::new(job);
    let mut periods = 0;
    let settled = match motion {
        Some(m) => {
            let k = (SETTLE_CONTINUED_SECONDS * hz).ceil() as usize;
            periods += k;
            Some(map.settle(Some(m), k)?)
        }
        None => None,
    };
    let start = settled.as_deref().or(x0);
    let (err, x, run) = shoot(&mut map, start, settled.is_some(), &mut periods)?;
    let n = x.len();
    if err <= PERIODIC_TOLERANCE && attracting(&run, n) {
        return Ok(steady_from(job, (&map, &run, p2p), x, err, true, periods));
    }
    let (x, err) = match settled {
        Some(_) => (x, err),
        None => {
            // No attracting period-1 orbit from the guess: the motion from rest, settled.
            let k = (SETTLE_SECONDS * hz).ceil() as usize;
            let x = map.settle(None, k)?;
            let one = map.run(Some(&x), 1)?;
            periods += k + 1;
            let err = residual(&one, &x);
            if err <= PERIODIC_TOLERANCE && attracting(&one, n) {
                return Ok(steady_from(job, (&map, &one, p2p), x, err, true, periods));
            }
            (x, err)
        }
    };
    let window = ((WINDOW_SECONDS * hz).ceil() as usize).max(WINDOW_PERIODS);
    let run = map.window(Some(&x), window)?;
    periods += window;
    let mut s = steady_from(job, (&map, &run, p2p), x, err, false, periods);
    s.motion = Some(run.end.clone());
    Ok(s)
}

/// Newton on the period map from `x0` (at rest where None): the best iterate, its residual
/// and its run; from a settled motion (`follow`) with the smaller budget.
fn shoot(
    map: &mut PeriodMap,
    x0: Option<&[f64]>,
    follow: bool,
    periods: &mut usize,
) -> Result<(f64, Vec<f64>, PeriodRun), SimError> {
    let first = map.run(x0, 1)?;
    *periods += 1;
    let n = first.end.len();
    let mut x = x0.map_or_else(|| vec![0.0; n], <[f64]>::to_vec);
    let mut run = first;
    let mut best: Option<(f64, Vec<f64>, PeriodRun)> = None;
    let mut prev = f64::INFINITY;
    let mut plain = false;
    let mut steps = 1;
    let cap = match follow {
        true => NEWTON_PERIODS_FOLLOWING,
        false => NEWTON_PERIODS,
    };
    loop {
        let err = residual(&run, &x);
        let next = if err <= NEWTON_TOLERANCE || steps >= cap {
            None
        } else if plain {
            Some(run.end.clone())
        } else {
            newton_step(&run, &x).or_else(|| Some(run.end.clone()))
        };
        // A step that did not contract enough is followed by the motion itself.
        plain = !plain && err > CONTRACTION * prev;
        prev = err;
        if best.as_ref().is_none_or(|b| err < b.0) {
            best = Some((err, x.clone(), run));
        }
        let Some(xn) = next else { break };
        x = xn;
        run = map.run(Some(&x), 1)?;
        *periods += 1;
        steps += 1;
    }
    Ok(best.expect("at least one period ran"))
}

fn steady_from(
    job: &StepJob,
    (map, run, p2p): (&PeriodMap, &PeriodRun, bool),
    x: Vec<f64>,
    residual: f64,
    periodic: bool,
    periods: usize,
) -> Steady {
    let out = map.outputs(run, p2p);
    let a = job.height;
    let mut s = Steady {
        gain: [0.0; 4],
        phase: [0.0; 4],
        p2p: [0.0; 4],
        periodic,
        residual,
        x,
        periods,
        motion: None,
    };
    for o in 0..4 {
        // y ≈ |Y| sin(ωt + φ): the first harmonic C = (2/T) ∫ y e^{−iωt} dt is −i |Y| e^{iφ}.
        let h: c64 = out.harmonic[o] * c64::new(0.0, 1.0);
        s.gain[o] = h.norm() / a.abs();
        s.phase[o] = h.arg();
        if p2p {
            let [lo, hi] = out.extremes[o];
            s.p2p[o] = 0.5 * (hi - lo) / a.abs();
        }
    }
    s
}

/// The first guess at frequency k: the secant through the two previous orbits where both
/// are periodic, else the previous state.
fn predict(states: &[Steady], hz: &[f64], k: usize) -> Option<Vec<f64>> {
    let last = states.last()?;
    match states.len().checked_sub(2).map(|i| &states[i]) {
        Some(before) if before.periodic && last.periodic => {
            let r = (hz[k] - hz[k - 1]) / (hz[k - 1] - hz[k - 2]);
            Some(
                last.x
                    .iter()
                    .zip(&before.x)
                    .map(|(a, b)| a + r * (a - b))
                    .collect(),
            )
        }
        _ => Some(last.x.clone()),
    }
}

/// The periodic job's metrics of one point over the grid, and its curves if asked: gains,
/// phases, half peak-to-peak gains and the periodic flags. Each output's highest grid
/// maximum is refined (parabolic, as the linear job's) where it and its neighbours are
/// periodic; its band RMS is the trapezoid over the grid.
pub fn periodic_response(
    job: &StepJob,
    grid: &FreqGrid,
    curves: bool,
) -> Result<(FreqMetrics, Option<Curves>), SimError> {
    let hz = &grid.hz;
    let mut states: Vec<Steady> = Vec::with_capacity(hz.len());
    for (k, &f) in hz.iter().enumerate() {
        let guess = predict(&states, hz, k);
        let motion = states.last().and_then(|s| s.motion.as_deref());
        // The half peak-to-peak gains are curve columns only.
        let s = solve(&at_frequency(job, f), guess.as_deref(), motion, curves)?;
        states.push(s);
    }
    let mut m = FreqMetrics {
        non_periodic: Some(states.iter().filter(|s| !s.periodic).count() as u64),
        ..Default::default()
    };
    for o in 0..4 {
        let g: Vec<f64> = states.iter().map(|s| s.gain[o] * s.gain[o]).collect();
        let (mut cands, band) = scan(&g, &grid.trap);
        cands.sort_by(|&i, &j| g[j].total_cmp(&g[i]).then(i.cmp(&j)));
        let i = cands[0];
        let last = g.len() - 1;
        let (mut fp, mut vp) = (hz[i], g[i]);
        let around = i.saturating_sub(1)..=(i + 1).min(last);
        if i > 0 && i < last && states[around].iter().all(|s| s.periodic) {
            let guess = states[i].x.clone();
            let mut at = |f: f64| -> f64 {
                match solve(&at_frequency(job, f), Some(&guess), None, false) {
                    Ok(s) if s.periodic => s.gain[o] * s.gain[o],
                    _ => f64::NEG_INFINITY,
                }
            };
            (fp, vp) = refine_max(
                &mut at,
                (hz[i - 1], g[i - 1]),
                (hz[i], g[i]),
                (hz[i + 1], g[i + 1]),
            );
        }
        m.peak[o] = vp.sqrt();
        m.peak_freq[o] = fp;
        m.band_rms[o] = band.sqrt();
    }
    let curves = curves.then(|| Curves {
        gain: std::array::from_fn(|o| states.iter().map(|s| s.gain[o]).collect()),
        phase: std::array::from_fn(|o| states.iter().map(|s| s.phase[o]).collect()),
        p2p: Some(std::array::from_fn(|o| {
            states.iter().map(|s| s.p2p[o]).collect()
        })),
        periodic: Some(states.iter().map(|s| s.periodic).collect()),
    });
    Ok((m, curves))
}
