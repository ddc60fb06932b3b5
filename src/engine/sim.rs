//! The engine's march: the law's choice of mode at each switch (with Filippov sliding where
//! neither fixed mode is consistent) and the loop over segments to the horizon.

use super::guards::{
    sign, Sign, Signs, MAX_SEGMENTS, MAX_TINY_SEGMENTS, REST_TOLERANCE, SIGN_ROUNDING,
    SIGN_TOLERANCE, TINY_SEGMENT,
};
use super::job::{SimError, StepMetrics};
use super::law::Piece;
use super::mode::{DerRows, Fx, Kind, Mode, ModeId, SA, VM, VP, VREL, ZS1};
use super::segment::Seg;
use super::strut::Crossing;
use super::system::Sim;
use super::tracker::Tracker;
use crate::control::Law;
use crate::numerics::dot;

impl Sim {
    /// Sign of functional `fi` just after the current instant under mode `m` (value, or the
    /// first non-negligible derivative).
    pub(super) fn sign_after(&self, fi: Fx, m: ModeId, x: &[f64], skip_value: bool) -> Sign {
        let md = self.mode(m);
        let mut d = md.ders[fi]
            .as_ref()
            .expect("derivative rows exist for the law's functionals")
            .borrow_mut();
        let first = d.first;
        for k in first..=d.max_order() {
            if k == first && skip_value {
                continue;
            }
            let (y, tol) = Self::order_value(md, &mut d, k, x);
            if y.abs() > tol {
                return sign(y);
            }
        }
        Sign::Zero
    }

    /// The k-th derivative of a functional at x and the tolerance below which it counts
    /// as zero.
    pub(super) fn order_value(md: &Mode, d: &mut DerRows, k: usize, x: &[f64]) -> (f64, f64) {
        let (r, c, ra, ca) = d.order(k, &md.a, &md.g);
        if md.xss_valid {
            // Around the equilibrium: r_k (x − xss) plus the value there (zero for a
            // derivative), free of the cancellation of the absolute positions, so a
            // decayed motion keeps its signs down to the state's resolution.
            let at_eq = if k == 0 { c + dot(r, &md.xss) } else { 0.0 };
            let (mut y, mut dev, mut abs) = (at_eq, at_eq.abs(), ca);
            for j in 0..x.len() {
                let dj = x[j] - md.xss[j];
                y += r[j] * dj;
                dev += ra[j] * dj.abs();
                abs += ra[j] * x[j].abs();
            }
            (y, SIGN_TOLERANCE * dev + SIGN_ROUNDING * abs)
        } else {
            let mut y = c;
            let mut scale = ca;
            for j in 0..x.len() {
                y += r[j] * x[j];
                scale += ra[j] * x[j].abs();
            }
            (y, SIGN_TOLERANCE * scale)
        }
    }

    /// The law's choice of mode at an instant where factors may be zero (`crossed`), with
    /// the labels of the next segment's events where the choice found them.
    pub(super) fn select(
        &mut self,
        x: &[f64],
        prev: ModeId,
        crossed: &[Fx],
    ) -> Result<(ModeId, Option<Vec<Sign>>), SimError> {
        if self.pwl.is_some() {
            let (m, labels) = self.select_pwl(x, prev, crossed);
            return Ok((m, Some(labels)));
        }
        let (m, signs) = self.select_on_off(x, prev, crossed)?;
        let labels = m.is_fixed().then(|| {
            // The law's factors, then the strut's planes (their signs are the state's).
            let own = self.mode(m).events.len() - self.strut_events.len();
            let mut labels = signs[m.0][..own].to_vec();
            labels.extend(
                self.strut_events
                    .iter()
                    .map(|&f| self.sign_after(f, m, x, crossed.contains(&f))),
            );
            labels
        });
        Ok((m, labels))
    }

    /// A continuous law's choice: the mode whose own motion just after the instant stays in
    /// its region (the field is continuous, so one does; the previous mode first, then by
    /// index). Its factor signs are the next segment's labels.
    fn select_pwl(&self, x: &[f64], prev: ModeId, crossed: &[Fx]) -> (ModeId, Vec<Sign>) {
        let table = self.pwl.as_ref().expect("a continuous law");
        let events = &self.mode(ModeId::MIN).events;
        let signs_under = |m: ModeId| -> Vec<Sign> {
            events
                .iter()
                .map(|&f| self.sign_after(f, m, x, crossed.contains(&f)))
                .collect()
        };
        let modes = [ModeId::MIN, ModeId::MAX]
            .into_iter()
            .chain((0..table.targets.len()).map(ModeId::built));
        let order = std::iter::once(prev).chain(modes.filter(|&m| m != prev));
        let mut first = None;
        for m in order {
            let s = signs_under(m);
            if table.piece(&s).mode() == m {
                return (m, s);
            }
            first.get_or_insert(s);
        }
        // No mode keeps its region (a degenerate instant): the law's choice under the
        // previous mode's motion.
        let s = first.expect("at least one mode");
        (table.piece(&s).mode(), s)
    }

    /// The on-off law's choice at an instant where factors may be zero (`crossed`).
    /// Also returns the factors' signs just after under the two fixed modes (in the order
    /// of their events), which are the labels of the next segment when it runs one of them.
    fn select_on_off(
        &mut self,
        x: &[f64],
        prev: ModeId,
        crossed: &[Fx],
    ) -> Result<(ModeId, Signs), SimError> {
        let mut consistent = [false; 2];
        let mut signs = [[Sign::Zero; 3]; 2];
        for (i, ok) in consistent.iter_mut().enumerate() {
            let m = ModeId::fixed(i == 1);
            let after = |sim: &Self, f: Fx| sim.sign_after(f, m, x, crossed.contains(&f));
            let s1 = after(self, ZS1);
            let want_max = if self.dead_band {
                // c_max only outside the band, on the side that agrees with z_s'.
                let (sp, sm) = (after(self, VP), after(self, VM));
                signs[i] = [s1, sp, sm];
                (s1 == Sign::Pos && sp == Sign::Pos) || (s1 == Sign::Neg && sm == Sign::Neg)
            } else {
                let s2 = after(self, VREL);
                signs[i] = [s1, s2, Sign::Zero];
                s1 * s2 == Sign::Pos
            };
            *ok = want_max == (m == ModeId::MAX);
        }
        let next = match consistent {
            [true, false] => ModeId::MIN,
            [false, true] => ModeId::MAX,
            [true, true] => {
                if prev.is_fixed() {
                    prev
                } else {
                    ModeId::MIN
                }
            }
            [false, false] => {
                let factor = [ZS1, VREL, VP, VM]
                    .into_iter()
                    .find(|f| crossed.contains(f))
                    .unwrap_or(VREL);
                // What ends the slide: the other factor of the law; on z_s' = 0 with a
                // dead band, the edge of the side v_rel is on.
                let other = match factor {
                    ZS1 if self.dead_band && signs[0][2] == Sign::Neg => VM,
                    ZS1 if self.dead_band => VP,
                    ZS1 => VREL,
                    _ => ZS1,
                };
                if crossed.is_empty() || self.slide.is_none() {
                    ModeId::MIN
                } else if self.is_stroke(factor) {
                    // The damper's own stroke rate: on v_d = 0 both modes have the same field
                    // (the force c v_d is zero), so the motion crosses and cannot slide; the
                    // two modes only disagree through rounding. The law under c_min's motion.
                    let [s1, s2, _] = signs[0];
                    ModeId::fixed(s1 * s2 == Sign::Pos)
                } else {
                    self.slide_mode(factor, other)?
                }
            }
        };
        Ok((next, signs))
    }

    /// Whether the state is the static equilibrium to its resolution: every component
    /// within `REST_TOLERANCE` of the equilibrium's size (velocities over the fastest rate).
    pub(super) fn at_rest(&self, x: &[f64]) -> bool {
        let m0 = self.mode(ModeId::MIN);
        if !m0.xss_valid {
            // Off the road: no equilibrium to rest at.
            return false;
        }
        // The equilibrium's size, or the road's height where the road ends at 0.
        let size = m0.xss.iter().map(|v| v.abs()).fold(self.scale, f64::max);
        let bound = REST_TOLERANCE * size * m0.omega_scale();
        x.iter().zip(&m0.xss).all(|(a, b)| (a - b).abs() <= bound)
    }

    fn sliding(&self, m: ModeId) -> bool {
        matches!(self.mode(m).kind, Kind::Slide { .. })
    }

    /// Where the march stands when this phase takes over: at t = 0, the state at rest and
    /// every factor zero; later, the previous phase's last state, its mode and the factor
    /// held at zero if it was sliding.
    pub(super) fn start(&mut self, m: &mut March) -> Result<(), SimError> {
        if m.t == 0.0 && m.from_rest {
            m.zero = self.zero_at_rest();
        } else {
            self.zero_on_planes(m);
        }
        if self.law == Law::Passive && self.pwl.is_none() {
            m.mode = ModeId::MIN;
            return Ok(());
        }
        let zero = m.zero.clone();
        let (next, labels) = self.select(&m.x, m.mode, &zero)?;
        m.known = labels;
        if m.t == 0.0 {
            if self.sliding(next) {
                m.metrics.sliding += 1;
            }
        } else {
            self.count_switch(m, next);
        }
        m.mode = next;
        Ok(())
    }

    /// At a phase boundary, the factors the state sits on to its rounding are zero there
    /// (a car still at rest when a profile's first slope begins): their signs come from
    /// their derivatives, and the search for their next zero does not start on them.
    pub(super) fn zero_on_planes(&self, m: &mut March) {
        for &f in &self.mode(ModeId::MIN).events {
            if !m.zero.contains(&f) && self.on_plane(f, ModeId::MIN, &m.x) {
                m.zero.push(f);
            }
        }
    }

    /// The factors that are zero with the car at rest: both of on-off's (with a dead band,
    /// v_rel sits inside it, so only z_s'); a continuous law's, all velocities.
    pub(super) fn zero_at_rest(&self) -> Vec<Fx> {
        if self.pwl.is_some() {
            // The law's own (the strut's planes are away from zero at rest).
            let own = self.mode(ModeId::MIN).events.len() - self.strut_events.len();
            self.mode(ModeId::MIN).events[..own].to_vec()
        } else if self.dead_band {
            vec![ZS1]
        } else {
            vec![ZS1, VREL]
        }
    }

    /// Counts a change of mode as a switch: a continuous law switches where its regime
    /// changes (c_min, inside the band, c_max), not between its targets.
    fn count_switch(&self, m: &mut March, next: ModeId) {
        let switched = match self.pwl {
            Some(_) => Piece::regime(next) != Piece::regime(m.mode),
            None => next != m.mode,
        };
        if switched {
            m.metrics.switches += 1;
            if self.sliding(next) {
                m.metrics.sliding += 1;
            }
        }
    }

    /// Runs one segment of the current mode from `m` toward `t_stop` (its events end it
    /// sooner): feeds the tracker, keeps the segment where asked, moves `m` to its end, and
    /// returns the events that ended it (none at `t_stop`).
    pub(super) fn run_segment(
        &self,
        m: &mut March,
        t_stop: f64,
        sim: usize,
    ) -> Result<Vec<Fx>, SimError> {
        let n = self.nx;
        let delta = self.delta;
        let mode = m.mode;
        let md = self.mode(mode);
        let seg = Seg::new(md, &m.x, delta, &self.squares);
        let len_max = t_stop - m.t;
        // Initial labels of the event functionals, where `select` found them with the
        // same zero set.
        let labels: Vec<Sign> = match m.known.take() {
            Some(labels) => labels,
            None => md
                .events
                .iter()
                .map(|&f| self.sign_after(f, mode, &m.x, m.zero.contains(&f)))
                .collect(),
        };
        let (len, hit, e_end) = seg.advance(
            md, m.t, len_max, delta, &labels, &m.zero, &mut m.tr, m.first,
        );
        if m.tr.probes > m.tr.budget {
            return Err(SimError::Budget {
                probes: m.tr.budget,
                t: m.t + len,
                delta: md.probe_step(delta),
                duration: self.duration,
            });
        }
        m.first = false;
        if !m.tr.quiet {
            m.tr.integrate(md, &seg, len, e_end.as_deref(), &self.squares);
        }
        m.count += 1;
        if self.cfg.air {
            m.air_time += len;
        }
        if m.keep {
            m.segments.push(Segment {
                t0: m.t,
                len,
                mode,
                sim,
                x0: m.x.clone(),
                ended: hit.clone(),
            });
        }
        let mut xn = vec![0.0; n];
        if seg.is_constant() {
            xn.copy_from_slice(&m.x);
        } else {
            seg.end_state(md, len, e_end.as_deref(), &mut xn);
        }
        if !xn.iter().all(|v| v.is_finite()) {
            return Err(SimError::NonFinite(m.t + len));
        }
        // A segment that ran to the stop ends on it exactly (a scheduled instant).
        m.t = if hit.is_empty() && len == len_max {
            t_stop
        } else {
            m.t + len
        };
        m.x = xn;
        if len < TINY_SEGMENT {
            m.tiny += 1;
            if m.tiny > MAX_TINY_SEGMENTS {
                return Err(SimError::Zeno(m.t));
            }
        } else {
            m.tiny = 0;
        }
        if m.count > m.segment_budget {
            return Err(SimError::Zeno(m.t));
        }
        Ok(hit)
    }

    /// Marches this phase from `m` to `t_stop`, or to where the strut leaves this engine's
    /// region (the region it enters is returned); `sim` labels the kept segments (a map's
    /// metrics keep none, so a point's memory does not grow with its horizon).
    pub(super) fn march(
        &mut self,
        m: &mut March,
        t_stop: f64,
        sim: usize,
    ) -> Result<Option<super::strut::Cfg>, SimError> {
        loop {
            let mode = m.mode;
            let hit = self.run_segment(m, t_stop, sim)?;
            if hit.is_empty() || m.t >= t_stop {
                // The phase is over: what is held at zero carries into the next one.
                m.zero = self.held(m.mode);
                return Ok(None);
            }
            let hit = match self.strut_crossing(m, hit) {
                Crossing::Leave(next) => return Ok(Some(next)),
                Crossing::Stay(hit) => hit,
            };
            if self.only_strut(&hit) {
                // The strut touched a plane and stayed in its region.
                let mut zero = self.held(m.mode);
                zero.extend(&hit);
                m.zero = zero;
                continue;
            }
            if self.at_rest(&m.x) {
                // The motion has decayed to the state's resolution: the rest of the phase
                // is the equilibrium, whatever the law would ask for (no switch counted).
                m.x = self.mode(ModeId::MIN).xss.clone();
                m.mode = ModeId::MIN;
                m.known = None;
                m.zero = vec![];
                continue;
            }
            let (next, now_zero) = match self.mode(mode).kind {
                Kind::Fixed | Kind::Target(_) => {
                    let (nm, labels) = self.select(&m.x, mode, &hit)?;
                    m.known = labels;
                    (nm, hit.clone())
                }
                Kind::Slide { factor, other } => {
                    // The strut's planes touched at the same instant stay zero too.
                    let with = |mut v: Vec<Fx>| {
                        v.extend(hit.iter().filter(|f| self.strut_events.contains(f)));
                        v
                    };
                    if hit.contains(&other) {
                        let crossed = with(vec![factor, other]);
                        let (nm, labels) = self.select(&m.x, mode, &crossed)?;
                        m.known = labels;
                        (nm, crossed)
                    } else if hit.contains(&SA) {
                        (ModeId::MIN, with(vec![factor]))
                    } else {
                        (ModeId::MAX, with(vec![factor]))
                    }
                }
            };
            m.zero = now_zero;
            self.count_switch(m, next);
            m.mode = next;
        }
    }
}

/// One piece of the solution, kept for time histories.
#[derive(Clone, Debug)]
pub struct Segment {
    pub t0: f64,
    pub len: f64,
    pub(super) mode: ModeId,
    /// The engine that ran it (its road phase and strut region), an index of
    /// `StepResponse::sims`.
    pub(super) sim: usize,
    pub(super) x0: Vec<f64>,
    /// The event functionals that ended it (none at a phase's end).
    pub(super) ended: Vec<Fx>,
}

/// The state of a march across segments and phases: time, state, mode, the factors zero at
/// the current instant, the metric tracker and the guards' counters.
pub(super) struct March {
    pub(super) t: f64,
    pub(super) x: Vec<f64>,
    pub(super) mode: ModeId,
    /// Factors known to be zero at the current instant (both at rest at t = 0, the crossed
    /// one after a switch): their sign just after comes from their derivatives.
    pub(super) zero: Vec<Fx>,
    /// Labels of the next segment's events when `select` has found them already.
    pub(super) known: Option<Vec<Sign>>,
    pub(super) tr: Tracker,
    pub(super) metrics: StepMetrics,
    pub(super) first: bool,
    pub(super) count: usize,
    /// The segment budget: `MAX_SEGMENTS`, plus `SEGMENTS_PER_PHASE` for each road phase.
    pub(super) segment_budget: usize,
    pub(super) tiny: usize,
    pub(super) keep: bool,
    /// The march starts at rest (else from a given state: a period of a steady state).
    pub(super) from_rest: bool,
    pub(super) segments: Vec<Segment>,
    /// The delayed on-off law: the changes of demand not yet applied (instant, mode), and
    /// the last value demanded.
    pub(super) pending: std::collections::VecDeque<(f64, ModeId)>,
    pub(super) demanded: ModeId,
    /// The strut: time off the road (s), lift-offs, entries into a stop.
    pub(super) air_time: f64,
    pub(super) lift_offs: u64,
    pub(super) stop_hits: u64,
}

impl March {
    pub(super) fn new(x: Vec<f64>, tr: Tracker, keep: bool) -> March {
        March {
            t: 0.0,
            x,
            mode: ModeId::MIN,
            zero: vec![],
            known: None,
            tr,
            metrics: StepMetrics::default(),
            first: true,
            count: 0,
            segment_budget: MAX_SEGMENTS,
            tiny: 0,
            keep,
            from_rest: true,
            segments: vec![],
            pending: Default::default(),
            demanded: ModeId::MIN,
            air_time: 0.0,
            lift_offs: 0,
            stop_hits: 0,
        }
    }
}
