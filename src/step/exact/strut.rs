//! The strut's regions: end stops (free, engaged in extension or compression), the tyre on
//! or off the road, and an asymmetric damper extending or compressing. Each region is one
//! linear network with its own engine ([`Sim`]); this module owns what tells them apart —
//! what a region adds to the network, its switching functionals (the stop planes, the
//! contact plane, the damper's stroke rate), the region just after an instant, and the
//! crossing of a plane that moves the march to another engine.

use super::build::fdef;
use super::mode::*;
use super::sim::March;
use super::Sim;
use crate::model::{Param, StrutState};
use crate::step::StepJob;

/// Where a strut's nonlinear elements are: the end stop engaged in extension (`stop` 1,
/// travel above the gap), free (0) or engaged in compression (−1); the tyre on the road or
/// off it; an asymmetric damper extending or compressing. Each region is one linear network,
/// so one engine ([`Sim`]) per region and phase.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(super) struct Cfg {
    pub(super) stop: i8,
    pub(super) air: bool,
    /// An asymmetric damper extending (its values times rebound_ratio) or in compression.
    pub(super) extend: bool,
}

/// The strut's switching functionals in an engine's list: the stop planes d − gap (`hi`)
/// and d + gap (`lo`), the contact plane k_t (z_u − z_r) − load (`contact`), and the
/// asymmetric damper's stroke rate (`side`).
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct StrutFns {
    pub(super) hi: Option<usize>,
    pub(super) lo: Option<usize>,
    pub(super) contact: Option<usize>,
    pub(super) side: Option<usize>,
}

/// A segment's end for the strut: it stays in its region (with the law's events that
/// ended the segment), or it leaves for another.
pub(super) enum Crossing {
    /// The events that ended the segment: the law's and the strut's planes it touched.
    Stay(Vec<usize>),
    Leave(Cfg),
}

impl Sim {
    /// Whether functional `fi` is zero at x under mode `m` to its rounding (the tolerance
    /// of [`Sim::sign_after`]): a plane the state is on although its root was not the one
    /// that ended the segment (two planes that coincide, found a few ulps apart).
    pub(super) fn on_plane(&self, fi: usize, m: usize, x: &[f64]) -> bool {
        let md = self.mode(m);
        let mut d = md.ders[fi]
            .as_ref()
            .expect("derivative rows exist for the events")
            .borrow_mut();
        let first = d.first;
        let (y, tol) = Self::order_value(md, &mut d, first, x);
        y.abs() <= tol
    }

    /// What is held at zero while mode `mode` runs: its factor where it slides.
    pub(super) fn held(&self, mode: usize) -> Vec<usize> {
        match self.mode(mode).kind {
            Kind::Slide { factor, .. } => vec![factor],
            _ => vec![],
        }
    }

    /// The strut's region just after the current instant, the planes in `crossed` being
    /// zero there (the field is continuous across each: the force of a stop and the
    /// tyre's load are continuous at its plane, so the current mode's motion tells).
    pub(super) fn region_after(&self, m: &March, crossed: &[usize]) -> Cfg {
        let sign = |f: Option<usize>| {
            f.map_or(0.0, |f| {
                self.sign_after(f, m.mode, &m.x, crossed.contains(&f))
            })
        };
        let stop = if sign(self.strut_fns.hi) > 0.0 {
            1
        } else if sign(self.strut_fns.lo) < 0.0 {
            -1
        } else {
            0
        };
        Cfg {
            stop,
            air: sign(self.strut_fns.contact) > 0.0,
            extend: sign(self.strut_fns.side) > 0.0,
        }
    }

    /// Splits a segment's events into the law's and the strut's. Where a strut plane was
    /// crossed into another region the march leaves this engine, with what is held or was
    /// crossed at the instant in `m.zero` for the next engine's choice of mode.
    ///
    /// The planes stay in the zero set of the instant (the whole `hit` where it stays, the
    /// held factor and `hit` in `m.zero` where it leaves), so the next segment reads their
    /// signs from their derivatives, not from the rounding of their values at the plane.
    ///
    /// A plane of the other kind that the state is on at the instant (a law factor and the
    /// asymmetric damper's stroke rate can be one surface) counts as crossed with them.
    pub(super) fn strut_crossing(&self, m: &mut March, mut hit: Vec<usize>) -> Crossing {
        if self.strut_events.is_empty() {
            return Crossing::Stay(hit);
        }
        let strut_hit = hit.iter().any(|f| self.strut_events.contains(f));
        let others: Vec<usize> = self
            .mode(m.mode)
            .events
            .iter()
            .copied()
            .filter(|f| !hit.contains(f) && self.strut_events.contains(f) != strut_hit)
            .filter(|&f| self.on_plane(f, m.mode, &m.x))
            .collect();
        hit.extend(others);
        let strut: Vec<usize> = hit
            .iter()
            .copied()
            .filter(|f| self.strut_events.contains(f))
            .collect();
        if strut.is_empty() {
            return Crossing::Stay(hit);
        }
        let next = self.region_after(m, &strut);
        m.known = None;
        if next == self.cfg {
            return Crossing::Stay(hit);
        }
        let mut zero = self.held(m.mode);
        for f in hit {
            if !zero.contains(&f) {
                zero.push(f);
            }
        }
        m.zero = zero;
        Crossing::Leave(next)
    }

    /// Whether every event in `hit` is a plane of the strut (the law has nothing to do).
    pub(super) fn only_strut(&self, hit: &[usize]) -> bool {
        hit.iter().all(|f| self.strut_events.contains(f))
    }
}

impl March {
    /// Counts the strut's move from region `from` to `to`.
    pub(super) fn enter(&mut self, from: Cfg, to: Cfg) {
        if to.air && !from.air {
            self.lift_offs += 1;
        }
        if to.stop != 0 && from.stop == 0 {
            self.stop_hits += 1;
        }
    }
}

/// Off the road the tyre carries nothing: its dynamic force (contact force less the static
/// load) is −load, so the tyre functionals k_t (z_u − z_r) and its rate read as the load
/// and 0.
pub(super) fn airborne_tyre(fdefs: &mut [FDef], load: f64) {
    let zero = vec![0.0; fdefs[TY].row.len()];
    fdefs[TY] = fdef(&zero, load, 0);
    fdefs[TY1] = fdef(&zero, 0.0, 1);
}

/// What region `cfg` of the strut adds to the network.
pub(super) fn strut_state(job: &StepJob, cfg: Cfg, load: f64) -> StrutState {
    let v = &job.values;
    let (k, gap) = (v[Param::KStop.index()], v[Param::StopGap.index()]);
    StrutState {
        stop_k: if cfg.stop != 0 { k } else { 0.0 },
        stop_preload: f64::from(cfg.stop) * k * gap,
        airborne_load: cfg.air.then_some(load),
    }
}

/// The strut's switching functionals, after the law's (the on-off law's placeholders
/// first, so that its sliding modes find them at the same index): the stop planes
/// d ∓ gap (their slope is the travel's rate), the contact plane k_t (z_u − z_r) − load
/// with its own rate, and an asymmetric damper's stroke rate with its slope. Returns their
/// indices and the events.
pub(super) fn strut_functionals(
    job: &StepJob,
    on_off: bool,
    (travel, travel_c): (&[f64], f64),
    (tyre, tyre_c): (&[f64], f64),
    stroke_rate: Option<[FDef; 2]>,
    fdefs: &mut Vec<FDef>,
) -> (StrutFns, Vec<usize>) {
    let mut fns = StrutFns::default();
    if !job.struts.any() && stroke_rate.is_none() {
        return (fns, vec![]);
    }
    if on_off {
        let zero = vec![0.0; travel.len()];
        while fdefs.len() < VM1 + 1 {
            fdefs.push(fdef(&zero, 0.0, 0));
        }
    }
    let mut events = vec![];
    if job.struts.stops {
        let gap = job.values[Param::StopGap.index()];
        for (slot, side) in [(&mut fns.hi, -1.0), (&mut fns.lo, 1.0)] {
            let mut fd = fdef(travel, travel_c + side * gap, 0);
            fd.slope = Some(TR1);
            *slot = Some(fdefs.len());
            events.push(fdefs.len());
            fdefs.push(fd);
        }
    }
    if job.struts.lift_off {
        let at = fdefs.len();
        let mut fd = fdef(tyre, tyre_c, 0);
        fd.slope = Some(at + 1);
        fdefs.push(fd);
        fdefs.push(fdef(tyre, 0.0, 1));
        fns.contact = Some(at);
        events.push(at);
    }
    if let Some([mut rate, slope]) = stroke_rate {
        let at = fdefs.len();
        rate.slope = Some(at + 1);
        fdefs.push(rate);
        fdefs.push(slope);
        fns.side = Some(at);
        events.push(at);
    }
    (fns, events)
}
