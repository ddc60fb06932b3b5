//! The on-off damper with a response delay d: the law's demand (c_max where z_s' v_rel > 0,
//! with the dead band where set) changes where a factor crosses zero, and the damper takes
//! the demanded value d seconds later. The applied value is one of the two fixed modes at
//! every instant, so the motion never slides; a demand change is a scheduled instant, and a
//! segment ends at the first of its events and the next scheduled change, each located
//! exactly.

use super::guards::Sign;
use super::job::SimError;
use super::mode::{Fx, ModeId, VM, VP, VREL, ZS1};
use super::sim::March;
use super::strut::Cfg;
use super::strut::Crossing;
use super::system::Sim;

impl Sim {
    /// The law's demand (true: c_max) just after the current instant under the applied mode,
    /// the factors in `crossed` being zero there.
    fn demand(&self, m: ModeId, x: &[f64], crossed: &[Fx]) -> bool {
        let after = |f: Fx| self.sign_after(f, m, x, crossed.contains(&f));
        let s1 = after(ZS1);
        if self.dead_band {
            let (sp, sm) = (after(VP), after(VM));
            (s1 == Sign::Pos && sp == Sign::Pos) || (s1 == Sign::Neg && sm == Sign::Neg)
        } else {
            s1 * after(VREL) == Sign::Pos
        }
    }

    /// Schedules the demand just after the current instant if it differs from the last one
    /// demanded.
    fn schedule(&self, m: &mut March, crossed: &[Fx]) {
        let want = ModeId::fixed(self.demand(m.mode, &m.x, crossed));
        if want != m.demanded {
            m.pending.push_back((m.t + self.delay, want));
            m.demanded = want;
        }
    }

    /// Starts the delayed law: before t = 0 the car is at rest, where the product is 0, so
    /// the damper is at c_min; the demand just after t = 0 is scheduled. A later phase
    /// carries the applied value and the queue on.
    pub(super) fn start_delayed(&mut self, m: &mut March) {
        if m.t == 0.0 {
            m.mode = ModeId::MIN;
            m.demanded = ModeId::MIN;
            m.zero = self.zero_at_rest();
            let zero = m.zero.clone();
            self.schedule(m, &zero);
        } else {
            self.zero_on_planes(m);
        }
    }

    /// Marches this phase to `t_stop` under the delayed law, or to where the strut leaves
    /// this engine's region (the region it enters is returned).
    pub(super) fn march_delayed(
        &mut self,
        m: &mut March,
        t_stop: f64,
        sim: usize,
    ) -> Result<Option<Cfg>, SimError> {
        loop {
            let next = m.pending.front().map_or(f64::INFINITY, |p| p.0);
            let stop = t_stop.min(next);
            let hit = self.run_segment(m, stop, sim)?;
            if hit.is_empty() && m.t >= t_stop {
                m.zero = vec![];
                return Ok(None);
            }
            let hit = match self.strut_crossing(m, hit) {
                // The applied damper and the queue carry on in the next region.
                Crossing::Leave(next) => return Ok(Some(next)),
                Crossing::Stay(hit) => hit,
            };
            if self.at_rest(&m.x) {
                // At rest to the state's resolution: both dampers give the equilibrium, and
                // no factor will cross again.
                m.x = self.mode(ModeId::MIN).xss.clone();
                m.mode = ModeId::MIN;
                m.demanded = ModeId::MIN;
                m.pending.clear();
                m.zero = vec![];
                continue;
            }
            m.zero = hit.clone();
            if !hit.is_empty() {
                self.schedule(m, &hit);
            }
            // The changes due now take effect (several can fall on one instant).
            while let Some(&(at, value)) = m.pending.front() {
                if at > m.t {
                    break;
                }
                m.pending.pop_front();
                if value != m.mode {
                    m.metrics.switches += 1;
                    m.mode = value;
                }
            }
        }
    }
}
