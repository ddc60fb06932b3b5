//! Where a segment ends: [`Seg::advance`] probes a segment forward, feeding the metric
//! tracker, until an event factor leaves its sign ([`Seg::event_root`] refines the instant).
//! Above the closed forms, probes and trackers it reads; below the march.

use faer::c64;

use super::guards::{sign, Sign, MAX_STRIDE_STEPS, SIMULTANEOUS, STRIDE_SAFETY, TAYLOR_PROBE_COST};
use super::mode::{slope_of, Fx, Mode, Repr, ZS1};
use super::probe::Probe;
use super::segment::{Seg, ZERO_EXIT_HALVINGS, ZERO_START_OFFSET};
use super::tracker::{Active, Scratch, Tracker};
use crate::numerics::roots::{hermite_guess, hermite_range, refine_root, refine_root_from};

impl Seg {
    /// Where event factor `f`, of sign `label` at τa, first reaches zero on [τa, τb] (values
    /// `va`, `vb` of every functional at the ends), if it does: a sign change between the
    /// probes, or a dip through zero and back, which needs a turn toward zero inside.
    /// `at_zero`: f is zero at τa = 0 (its sign there came from its derivatives).
    #[allow(clippy::too_many_arguments)]
    fn event_root(
        &self,
        md: &Mode,
        f: Fx,
        label: Sign,
        (tau_a, tau_b): (f64, f64),
        (va, vb): (&[f64], &[f64]),
        ra: Option<&[f64]>,
        at_zero: bool,
        t0: f64,
    ) -> Option<f64> {
        let d = slope_of(md, f);
        // The rounding of a factor that starts at zero: the ramp's own, and the offset the
        // segment's form gives its start value (a state of absolute positions on a slope
        // rounds a factor far beyond the ramp's ulps).
        let floor = |tau: f64| self.noise(f, tau) + ZERO_START_OFFSET * va[f].abs();
        if at_zero && vb[f].abs() <= floor(tau_b) {
            // Still within the rounding of zero at τb (a segment cut short by a station):
            // no side of zero can be told, so no crossing; the next segment takes the
            // factor as zero again.
            return None;
        }
        if at_zero && vb[f] * label <= 0.0 {
            // It left zero in the label's direction and is back across it at τb. Near τa its
            // value (and, when it leaves through a higher derivative, its slope) is below
            // the rounding of the state, so no search may start there: halve back from τb
            // to where it has moved to the label's side; the crossing is between that point
            // and the previous one (one turn toward zero between probes), not at the start.
            let mut prev = (tau_b, vb[f]);
            for _ in 0..ZERO_EXIT_HALVINGS {
                let tau = tau_a + 0.5 * (prev.0 - tau_a);
                let (v, _) = self.eval(md, f, tau);
                if v * label > floor(tau) {
                    let x0 = tau + (prev.0 - tau) * v / (v - prev.1);
                    return Some(refine_root_from(
                        |tau| self.eval(md, f, tau),
                        tau,
                        prev.0,
                        label.value(),
                        x0,
                        t0,
                    ));
                }
                prev = (tau, v);
            }
        }
        let (lo, hi, f_hi) = if vb[f] * label <= 0.0 {
            (tau_a, tau_b, vb[f])
        } else {
            // Same sign at both probes: the factor may still have dipped through
            // zero and back, which needs a turn toward zero inside; find the turn
            // and look at the factor there.
            let (sa, sb) = (va[d] * label, vb[d] * label);
            if !(sa < 0.0 && sb > 0.0) || at_zero {
                return None;
            }
            // The cubic Hermite interpolant and its error bound max |f⁗| Δ⁴/384
            // keep the factor off zero in most cells without refining the turn.
            if let Some(m4) = ra.and_then(|r| self.fourth_bound(f, r)) {
                let dt = tau_b - tau_a;
                let l = label;
                let (low, _) = hermite_range(l * va[f], l * vb[f], l * va[d] * dt, l * vb[d] * dt);
                if low - m4 * dt.powi(4) / 384.0 > 0.0 {
                    return None;
                }
            }
            let turn = refine_root(
                |tau| self.eval(md, d, tau),
                tau_a,
                tau_b,
                -label.value(),
                (va[d], vb[d]),
                t0,
            );
            let f_turn = self.eval(md, f, turn).0;
            if f_turn * label > 0.0 {
                return None;
            }
            (tau_a, turn, f_turn)
        };
        // A crossing between the probes has both ends' slopes; a dip found by its turn has
        // only the values.
        {
            let x0 = if hi == tau_b && !at_zero {
                hermite_guess(
                    lo,
                    hi,
                    (va[f], vb[f]),
                    (va[slope_of(md, f)], vb[slope_of(md, f)]),
                )
            } else {
                lo + (hi - lo) * va[f] / (va[f] - f_hi)
            };
            Some(refine_root_from(
                |tau| self.eval(md, f, tau),
                lo,
                hi,
                label.value(),
                x0,
                t0,
            ))
        }
    }

    /// Probes forward from τ = 0 until an event functional leaves its label's sign or
    /// `len_max` is reached; feeds the metric tracker on the way. Returns the length reached
    /// and the events that fired there.
    ///
    /// In the modal form, a metric whose bound over the rest of the segment cannot beat
    /// its running value (or the settling band, once inside for good) is retired, and the
    /// probe strides by what the rate bounds prove uneventful: no event factor or band edge
    /// crossed and no running peak reachable (`|f(τ) − f(τa)| ≤ (τ − τa) max |f'|`), never
    /// less than the probe step.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn advance(
        &self,
        md: &Mode,
        t0: f64,
        len_max: f64,
        delta: f64,
        labels: &[Sign],
        zero: &[Fx],
        tr: &mut Tracker,
        first: bool,
    ) -> (f64, Vec<Fx>, Option<Vec<c64>>) {
        let nf = md.nf;
        let delta = md.probe_step(delta);
        // Buffers reused across segments (kept by the tracker between calls).
        let mut sc = std::mem::take(&mut tr.scratch);
        let (mut va, mut vb, mut need) = (
            std::mem::take(&mut sc.va),
            std::mem::take(&mut sc.vb),
            std::mem::take(&mut sc.need),
        );
        va.clear();
        va.resize(nf, 0.0);
        vb.clear();
        vb.resize(nf, 0.0);
        need.clear();
        need.resize(nf, true);
        let mut probe = Probe::new(md, delta);
        probe.values(self, md, &need, &mut va);
        tr.point(t0, &va, first);
        // From its mode's equilibrium the segment is constant (a motion at rest): nothing
        // crosses, nothing changes; the whole horizon left in one step.
        if self.is_constant() {
            vb.clone_from(&va);
            tr.interval(self, md, Active::ALL, None, t0, 0.0, len_max, &va, &vb);
            tr.scratch = Scratch {
                va,
                vb,
                need,
                ra: std::mem::take(&mut sc.ra),
            };
            return (len_max, vec![], None);
        }
        let mut act = match tr.quiet {
            true => Active::NONE,
            false => Active {
                aw: tr.aw.is_some(),
                ..Active::ALL
            },
        };
        let cost = match md.repr {
            Repr::Modal { .. } => 1,
            Repr::Taylor { .. } => TAYLOR_PROBE_COST,
        };
        // Strides need bounds that only shrink with τ.
        let stable = match &md.repr {
            Repr::Modal { modal, .. } => modal.max_growth() <= 0.0 && !self.secular(),
            Repr::Taylor { .. } => false,
        };
        let mut labels = labels.to_vec();
        let zs_monotone = md.events.contains(&ZS1);
        let mut tau_a = 0.0;
        // Decay factors at τa (the probe moves on before the interval is inspected).
        let mut ra: Option<Vec<f64>> = None;
        let mut ra_buf = std::mem::take(&mut sc.ra);
        let give_back = |tr: &mut Tracker, va, vb, need, ra: Option<Vec<f64>>, ra_buf| {
            tr.scratch = Scratch {
                va,
                vb,
                need,
                ra: ra.unwrap_or(ra_buf),
            };
        };
        loop {
            let mut step = delta;
            // Tail and fourth-derivative bounds from τa on need modes that only decay (a
            // continuous law's target mode may grow; it holds only inside its region).
            if let Some(r) = probe.decay().filter(|_| stable) {
                match &mut ra {
                    Some(v) => v.copy_from_slice(r),
                    None => {
                        let mut v = std::mem::take(&mut ra_buf);
                        v.clear();
                        v.extend_from_slice(r);
                        ra = Some(v);
                    }
                }
            }
            if let Some(r) = probe.decay().filter(|_| stable) {
                step = self.stride(
                    md,
                    tr,
                    r,
                    (&mut act, &mut need),
                    (&va, &labels),
                    (zs_monotone, delta),
                );
            }
            // Nothing left to watch and nothing to cross: the rest of the segment at once.
            if !act.any() && md.events.is_empty() && stable {
                step = len_max - tau_a;
            }
            tr.probes += cost;
            if tr.probes > tr.budget {
                give_back(tr, va, vb, need, ra, ra_buf);
                return (tau_a, vec![], None);
            }
            let mut tau_b = tau_a + step;
            let last = tau_b >= len_max;
            if last {
                tau_b = len_max;
                probe.jump(md, tau_b);
            } else {
                probe.steps((step / delta).round() as u32);
            }
            probe.values(self, md, &need, &mut vb);
            let (ends, vals) = ((tau_a, tau_b), (&va[..], &vb[..]));
            let (hit_tau, hits) =
                self.first_events(md, &mut labels, ends, vals, ra.as_deref(), (zero, t0));
            if !hits.is_empty() {
                probe.jump(md, hit_tau);
                probe.values(self, md, &need, &mut vb);
                tr.interval(self, md, act, ra.as_deref(), t0, tau_a, hit_tau, &va, &vb);
                give_back(tr, va, vb, need, ra, ra_buf);
                return (hit_tau, hits, probe.exps());
            }
            tr.interval(self, md, act, ra.as_deref(), t0, tau_a, tau_b, &va, &vb);
            if last {
                give_back(tr, va, vb, need, ra, ra_buf);
                return (len_max, hits, probe.exps());
            }
            std::mem::swap(&mut va, &mut vb);
            tau_a = tau_b;
        }
    }

    /// The probe step from τa, where the modes only decay (factors `r`): the metrics that can
    /// no longer beat their running values retired (`act`, and the functionals they `need`),
    /// then whole probe steps over what the rate bounds prove uneventful for the metrics and
    /// the event factors (of signs `labels`, values `va`); one probe step where they prove
    /// too little.
    fn stride(
        &self,
        md: &Mode,
        tr: &mut Tracker,
        r: &[f64],
        (act, need): (&mut Active, &mut [bool]),
        (va, labels): (&[f64], &[Sign]),
        (zs_monotone, delta): (bool, f64),
    ) -> f64 {
        if act.any() {
            let now = tr.retire(self, md, r, *act);
            if now != *act {
                *act = now;
                act.mark(md, need, tr.aw);
            }
        }
        let mut free = tr.allowance(self, r, *act, va, zs_monotone);
        for (k, &f) in md.events.iter().enumerate() {
            free = if labels[k] == Sign::Zero || va[f] * labels[k] <= 0.0 {
                0.0
            } else {
                let toward = -labels[k] * va[slope_of(md, f)];
                free.min(self.reach(f, r, va[f].abs(), toward))
            };
        }
        if STRIDE_SAFETY * free >= 2.0 * delta {
            // Whole probe steps, so the march stays a product of step factors.
            (STRIDE_SAFETY * free / delta).floor().min(MAX_STRIDE_STEPS) * delta
        } else {
            delta
        }
    }

    /// The event factors that reach zero first on [τa, τb] (values `va`, `vb` at the ends),
    /// those within [`SIMULTANEOUS`] of it together, and where (∞ and none if none does); a
    /// factor without a sign yet (`labels` 0) takes its sign at τb. `zero`: the factors zero
    /// at the segment's start t0.
    fn first_events(
        &self,
        md: &Mode,
        labels: &mut [Sign],
        (tau_a, tau_b): (f64, f64),
        (va, vb): (&[f64], &[f64]),
        ra: Option<&[f64]>,
        (zero, t0): (&[Fx], f64),
    ) -> (f64, Vec<Fx>) {
        let mut hit_tau = f64::INFINITY;
        let mut hits: Vec<Fx> = vec![];
        for (k, &f) in md.events.iter().enumerate() {
            if labels[k] == Sign::Zero {
                labels[k] = sign(vb[f]);
                continue;
            }
            let at_zero = tau_a == 0.0 && zero.contains(&f);
            let found =
                self.event_root(md, f, labels[k], (tau_a, tau_b), (va, vb), ra, at_zero, t0);
            let Some(r) = found else {
                continue;
            };
            if r < hit_tau - SIMULTANEOUS {
                hit_tau = r;
                hits = vec![f];
            } else if (r - hit_tau).abs() <= SIMULTANEOUS {
                hits.push(f);
            }
        }
        (hit_tau, hits)
    }
}
