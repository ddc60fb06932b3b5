//! The strut's regions: end stops (free, engaged in extension or compression), the tyre on
//! or off the road, and an asymmetric damper extending or compressing. Each region is one
//! linear network with its own engine ([`Sim`]); this module owns what tells them apart —
//! what a region adds to the network, its switching functionals (the stop planes, the
//! contact plane, the damper's stroke rate), the region just after an instant, and the
//! crossing of a plane that moves the march to another engine.

use super::job::StepJob;
use super::mode::{fdef, FDef, Fx, TR1, TY, TY1, VM1};
use crate::model::{Param, StrutState};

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
    pub(super) hi: Option<Fx>,
    pub(super) lo: Option<Fx>,
    pub(super) contact: Option<Fx>,
    pub(super) side: Option<Fx>,
}

/// A segment's end for the strut: it stays in its region (with the law's events that
/// ended the segment), or it leaves for another.
pub(super) enum Crossing {
    /// The events that ended the segment: the law's and the strut's planes it touched.
    Stay(Vec<Fx>),
    Leave(Cfg),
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
) -> (StrutFns, Vec<Fx>) {
    let mut fns = StrutFns::default();
    if !job.struts.any() && stroke_rate.is_none() {
        return (fns, vec![]);
    }
    if on_off {
        let zero = vec![0.0; travel.len()];
        while fdefs.len() <= VM1.0 {
            fdefs.push(fdef(&zero, 0.0, 0));
        }
    }
    let mut events = vec![];
    if job.struts.stops {
        let gap = job.values[Param::StopGap.index()];
        for (slot, side) in [(&mut fns.hi, -1.0), (&mut fns.lo, 1.0)] {
            let mut fd = fdef(travel, travel_c + side * gap, 0);
            fd.slope = Some(TR1);
            *slot = Some(Fx(fdefs.len()));
            events.push(Fx(fdefs.len()));
            fdefs.push(fd);
        }
    }
    if job.struts.lift_off {
        let at = Fx(fdefs.len());
        let mut fd = fdef(tyre, tyre_c, 0);
        fd.slope = Some(at.after(1));
        fdefs.push(fd);
        fdefs.push(fdef(tyre, 0.0, 1));
        fns.contact = Some(at);
        events.push(at);
    }
    if let Some([mut rate, slope]) = stroke_rate {
        let at = Fx(fdefs.len());
        rate.slope = Some(at.after(1));
        fdefs.push(rate);
        fdefs.push(slope);
        fns.side = Some(at);
        events.push(at);
    }
    (fns, events)
}
