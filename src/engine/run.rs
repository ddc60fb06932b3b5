//! A job's march over its phases and strut regions, on one engine per (phase, region):
//! the response with its segments, or the metrics alone. The engine's top floor under its face.

use super::guards::{PROBES_PER_PHASE, RECORD_START_ULPS, SEGMENTS_PER_PHASE};
use super::job::{SimError, StepJob, StepMetrics};
use super::phase::{phase, Exo};
use super::sim::{March, Segment};
use super::strut::Cfg;
use super::system::Sim;
use super::tracker::Tracker;
use crate::control::Law;
use crate::model::Param;

/// The exact trajectory of a time job plus its metrics.
pub struct StepResponse {
    pub metrics: StepMetrics,
    pub segments: Vec<Segment>,
    pub(super) sims: Vec<Sim>,
}

/// Runs a job's phases in turn, carrying the state (the network's part of it) and the
/// metric tracker across; within a phase, the strut's regions in turn, each on its own
/// engine (built on first entry). `keep` keeps the segments for a time history; `start`
/// is the network's state at t = 0 (at rest where None).
pub(super) fn run_phases(
    job: &StepJob,
    keep: bool,
    start: Option<&[f64]>,
) -> Result<StepResponse, SimError> {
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
pub(super) struct Pool {
    pub(super) sims: Vec<Sim>,
    pub(super) keys: Vec<(usize, Cfg)>,
    pub(super) horizon: Option<f64>,
    /// The runs read no metrics (the period map reads the segments).
    pub(super) quiet: bool,
}

/// The march of [`run_phases`] on the engines of `pool`; returns the finished march.
pub(super) fn march_phases(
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
    // A random road's record reports its RMS values only: its uniform pieces may be stepped
    // by their exact transitions (the squares summed, no peak tracked).
    let stations = job.stations && job.record_from > 0.0 && !job.has_regions() && !keep && !quiet;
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
            if let Some(m) = march.as_mut().filter(|m| entering && m.tr.record.is_none()) {
                if m.t >= job.record_from * (1.0 - RECORD_START_ULPS) {
                    // The record's start reads the integrals: the stepped pieces' first.
                    sims.iter_mut()
                        .for_each(|s| s.stations.flush(&mut m.tr.ints));
                }
            }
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
                if k > 1 {
                    m.segment_budget += SEGMENTS_PER_PHASE;
                    m.tr.budget += PROBES_PER_PHASE;
                }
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
            if stations && m.t > 0.0 && m.zero.is_empty() && ph.exo == Exo::Ramp && sim.delay == 0.0
            {
                let md = sim.modes.get(m.mode.0).and_then(Option::as_ref);
                let span = (m.t, ph.until);
                let stepped = md.is_some_and(|md| {
                    sim.stations
                        .step(md, m.mode, &sim.squares, sim.delta, &mut m.x, span)
                });
                if stepped {
                    m.t = ph.until;
                    m.known = None;
                    m.first = false;
                    break;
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
    sims.iter_mut()
        .for_each(|s| s.stations.flush(&mut m.tr.ints));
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

/// Computes the exact response of one grid point, with its segments (for histories).
pub fn step_response(job: &StepJob) -> Result<StepResponse, SimError> {
    run_phases(job, true, None)
}

/// The metrics of one grid point's exact response, keeping no trajectory.
pub fn exact_metrics(job: &StepJob) -> Result<StepMetrics, SimError> {
    Ok(run_phases(job, false, None)?.metrics)
}
