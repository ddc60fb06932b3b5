//! The march across the strut's regions: which region the state enters after a crossing,
//! the planes it is held on, and what an entry counts (stop hits, lift-offs).

use super::guards::Sign;
use super::mode::{Fx, Kind, ModeId};
use super::sim::March;
use super::strut::{Cfg, Crossing};
use super::system::Sim;

impl Sim {
    /// Whether functional `fi` is zero at x under mode `m` to its rounding (the tolerance
    /// of [`Sim::sign_after`]): a plane the state is on although its root was not the one
    /// that ended the segment (two planes that coincide, found a few ulps apart).
    pub(super) fn on_plane(&self, fi: Fx, m: ModeId, x: &[f64]) -> bool {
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
    pub(super) fn held(&self, mode: ModeId) -> Vec<Fx> {
        match self.mode(mode).kind {
            Kind::Slide { factor, .. } => vec![factor],
            _ => vec![],
        }
    }

    /// The strut's region just after the current instant, the planes in `crossed` being
    /// zero there (the field is continuous across each: the force of a stop and the
    /// tyre's load are continuous at its plane, so the current mode's motion tells).
    pub(super) fn region_after(&self, m: &March, crossed: &[Fx]) -> Cfg {
        let sign = |f: Option<Fx>| {
            f.map_or(Sign::Zero, |f| {
                self.sign_after(f, m.mode, &m.x, crossed.contains(&f))
            })
        };
        let stop = if sign(self.strut_fns.hi) == Sign::Pos {
            1
        } else if sign(self.strut_fns.lo) == Sign::Neg {
            -1
        } else {
            0
        };
        Cfg {
            stop,
            air: sign(self.strut_fns.contact) == Sign::Pos,
            extend: sign(self.strut_fns.side) == Sign::Pos,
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
    pub(super) fn strut_crossing(&self, m: &mut March, mut hit: Vec<Fx>) -> Crossing {
        if self.strut_events.is_empty() {
            return Crossing::Stay(hit);
        }
        let strut_hit = hit.iter().any(|f| self.strut_events.contains(f));
        let others: Vec<Fx> = self
            .mode(m.mode)
            .events
            .iter()
            .copied()
            .filter(|f| !hit.contains(f) && self.strut_events.contains(f) != strut_hit)
            .filter(|&f| self.on_plane(f, m.mode, &m.x))
            .collect();
        hit.extend(others);
        let strut: Vec<Fx> = hit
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
    pub(super) fn only_strut(&self, hit: &[Fx]) -> bool {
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
