//! The metrics of a step response, tracked across segments: running peaks refined at the
//! zeros of their rates, the settling band's last exit, and the exact integrals of squares.

use faer::c64;

use super::comfort::{aw_peak_between, dose_over, Mtvv};
use super::guards::{sign, MAX_PROBES, RETIRE_MARGIN};
use super::job::{StepMetrics, SETTLING_BAND};
use super::mode::{slope_of, Fx, Mode, Repr, ACC, JERK, TR, TR1, TY, TY1, ZS, ZS1};
use super::segment::Seg;
use crate::numerics::modal::{cexp, int_exp, int_tau_exp};
use crate::numerics::roots::{hermite_guess, hermite_range, refine_root, refine_root_from};

/// Which metrics a segment still has to watch.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Active {
    pub(super) zs_peak: bool,
    pub(super) settle: bool,
    pub(super) acc: bool,
    pub(super) travel: bool,
    pub(super) tyre: bool,
    /// The Wk-weighted acceleration's peak (where the job runs the filter).
    pub(super) aw: bool,
}

impl Active {
    pub(super) const ALL: Active = Active {
        zs_peak: true,
        settle: true,
        acc: true,
        travel: true,
        tyre: true,
        aw: true,
    };
    /// Nothing to watch: a run whose metrics are not read (the period map's).
    pub(super) const NONE: Active = Active {
        zs_peak: false,
        settle: false,
        acc: false,
        travel: false,
        tyre: false,
        aw: false,
    };
    pub(super) fn any(&self) -> bool {
        self.zs_peak || self.settle || self.acc || self.travel || self.tyre || self.aw
    }

    /// Marks the functionals the probes must evaluate: the events, their slopes, and
    /// what the active metrics read.
    pub(super) fn mark(&self, md: &Mode, need: &mut [bool], aw: Option<Fx>) {
        need.iter_mut().for_each(|v| *v = false);
        if let Some(f) = aw.filter(|_| self.aw) {
            need[f] = true;
            need[f.after(1)] = true;
        }
        for &f in &md.events {
            need[f] = true;
            need[slope_of(md, f)] = true;
        }
        for (on, fs) in [
            (self.zs_peak, [ZS, ZS1]),
            (self.settle, [ZS, ZS]),
            (self.acc, [ACC, JERK]),
            (self.travel, [TR, TR1]),
            (self.tyre, [TY, TY1]),
        ] {
            if on {
                for f in fs {
                    need[f] = true;
                }
            }
        }
    }
}

/// Running maxima, integrals and the settling band across segments.
pub(super) struct Tracker {
    /// The road's final level (where z_s settles) and its height (step, bump or amplitude).
    pub(super) h: f64,
    pub(super) height: f64,
    pub(super) band: f64,
    pub(super) zs_peak: f64,
    pub(super) zs_peak_time: f64,
    pub(super) acc_peak: f64,
    pub(super) travel_peak: f64,
    pub(super) tyre_peak: f64,
    /// ∫ y² so far of the functionals the engine integrates (`Sim::squares`): a², F_t², the
    /// travel's d², and a_w² where the job runs the Wk filter.
    pub(super) ints: Vec<f64>,
    /// Where the record starts (s) and `ints` there: the RMS values are over the rest.
    pub(super) record: Option<(f64, Vec<f64>)>,
    /// The Wk-weighted acceleration's functional (its rate is the next), where the job runs
    /// the filter; its running peak |a_w| and ∫ a_w⁴.
    pub(super) aw: Option<Fx>,
    pub(super) aw_peak: f64,
    pub(super) int_aw4: f64,
    pub(super) mtvv: Mtvv,
    pub(super) settle: f64,
    pub(super) outside: bool,
    pub(super) scratch: Scratch,
    /// Probe steps taken so far, against the point's budget (`MAX_PROBES`, plus
    /// `PROBES_PER_PHASE` for each road phase entered).
    pub(super) probes: u64,
    pub(super) budget: u64,
    /// The run reads no metrics (the period map): nothing is tracked or integrated, the
    /// probes only find the events.
    pub(super) quiet: bool,
}

/// Probe buffers handed from segment to segment.
#[derive(Default)]
pub(super) struct Scratch {
    pub(super) va: Vec<f64>,
    pub(super) vb: Vec<f64>,
    pub(super) need: Vec<bool>,
    pub(super) ra: Vec<f64>,
}

impl Tracker {
    pub(super) fn new(level: f64, height: f64) -> Tracker {
        Tracker {
            h: level,
            height,
            band: SETTLING_BAND * height.abs(),
            zs_peak: f64::NEG_INFINITY,
            zs_peak_time: 0.0,
            acc_peak: 0.0,
            travel_peak: 0.0,
            tyre_peak: 0.0,
            ints: vec![0.0; 3],
            record: None,
            aw: None,
            aw_peak: 0.0,
            int_aw4: 0.0,
            mtvv: Mtvv::default(),
            settle: 0.0,
            outside: false,
            scratch: Scratch::default(),
            probes: 0,
            budget: MAX_PROBES,
            quiet: false,
        }
    }

    pub(super) fn outside(&self, zs: f64) -> bool {
        (zs - self.h).abs() > self.band
    }

    /// Values at a segment's start (the right-hand limits at a switch).
    pub(super) fn point(&mut self, t: f64, v: &[f64], first: bool) {
        if v[ZS] > self.zs_peak {
            self.zs_peak = v[ZS];
            self.zs_peak_time = t;
        }
        self.acc_peak = self.acc_peak.max(v[ACC].abs());
        self.travel_peak = self.travel_peak.max(v[TR].abs());
        self.tyre_peak = self.tyre_peak.max(v[TY].abs());
        if let Some(f) = self.aw {
            self.aw_peak = self.aw_peak.max(v[f].abs());
        }
        if first {
            self.outside = self.outside(v[ZS]);
        }
    }

    /// Retires the metrics that the rest of the segment provably cannot change: a bound
    /// `|yss| + Σ |w| e^{Re λ τ}` below the running peak (margin 1e-12 relative), or the
    /// response inside the settling band with a bound that keeps it there.
    pub(super) fn retire(&self, seg: &Seg, md: &Mode, r: &[f64], mut act: Active) -> Active {
        let below = |f: Fx, best: f64| -> bool {
            let (yss, b, _) = seg.tail_bounds(md, f, r).expect("modal form");
            yss.abs() + b < best * (1.0 - RETIRE_MARGIN)
        };
        if act.zs_peak || act.settle {
            let (yss, b, _) = seg.tail_bounds(md, ZS, r).expect("modal form");
            if act.zs_peak && yss + b < self.zs_peak - RETIRE_MARGIN * self.zs_peak.abs() {
                act.zs_peak = false;
            }
            if act.settle
                && !self.outside
                && (yss - self.h).abs() + b < self.band * (1.0 - RETIRE_MARGIN)
            {
                act.settle = false;
            }
        }
        if act.acc && below(ACC, self.acc_peak) {
            act.acc = false;
        }
        if act.travel && below(TR, self.travel_peak) {
            act.travel = false;
        }
        if act.tyre && below(TY, self.tyre_peak) {
            act.tyre = false;
        }
        if let Some(f) = self.aw.filter(|_| act.aw) {
            if below(f, self.aw_peak) {
                act.aw = false;
            }
        }
        act
    }

    /// How far past the probe's instant the active metrics provably stay put: no running
    /// peak reachable, no settling-band edge crossed (rate bounds from the decay factors r).
    ///
    /// `zs_monotone`: z_s' is an event factor of the segment, whose own bound keeps it off
    /// zero over any stride, so z_s is monotone there: its maximum is at an end, and it
    /// crosses each band edge at most once, seen at the ends. Then the peak and the band
    /// set no limit.
    pub(super) fn allowance(
        &self,
        seg: &Seg,
        r: &[f64],
        act: Active,
        v: &[f64],
        zs_monotone: bool,
    ) -> f64 {
        // `toward`: the rate at which the gap closes now (the worst sign where either
        // direction closes it).
        let gap = |room: f64, f: Fx, toward: f64| {
            if room > 0.0 {
                seg.reach(f, r, room, toward)
            } else {
                0.0
            }
        };
        let mut free = f64::INFINITY;
        if act.zs_peak && !zs_monotone {
            free = free.min(gap(self.zs_peak - v[ZS], ZS, v[ZS1]));
        }
        if act.settle && !zs_monotone {
            let room = ((v[ZS] - self.h).abs() - self.band).abs();
            free = free.min(gap(room, ZS, v[ZS1].abs()));
        }
        for (on, f, df, best) in [
            (act.acc, ACC, JERK, self.acc_peak),
            (act.travel, TR, TR1, self.travel_peak),
            (act.tyre, TY, TY1, self.tyre_peak),
        ] {
            if on {
                free = free.min(gap(best - v[f].abs(), f, v[df].abs()));
            }
        }
        if let Some(f) = self.aw.filter(|_| act.aw) {
            free = free.min(gap(self.aw_peak - v[f].abs(), f, v[f.after(1)].abs()));
        }
        free
    }

    #[allow(clippy::too_many_arguments)]
    pub(super) fn interval(
        &mut self,
        seg: &Seg,
        md: &Mode,
        act: Active,
        decay: Option<&[f64]>,
        t0: f64,
        ta: f64,
        tb: f64,
        va: &[f64],
        vb: &[f64],
    ) {
        // A maximum between the probes is refined only if it can beat the running peak:
        // the cubic Hermite interpolant of the probes' values and slopes plus its error
        // bound max |y⁗| Δ⁴/384 (modal form), else |y(τa)| + Δ max |y'|.
        let can_beat = |f: Fx, df: Fx, best: f64| {
            if va[f].abs().max(vb[f].abs()) >= best {
                return true;
            }
            if let Some(m4) = decay.and_then(|r| seg.fourth_bound(f, r)) {
                let d = tb - ta;
                let (lo, hi) = hermite_range(va[f], vb[f], va[df] * d, vb[df] * d);
                return lo.abs().max(hi.abs()) + m4 * d.powi(4) / 384.0 >= best;
            }
            va[f].abs() + (tb - ta) * seg.rate_bound(md, f, ta, tb) >= best
        };
        if act.zs_peak {
            if vb[ZS] > self.zs_peak {
                self.zs_peak = vb[ZS];
                self.zs_peak_time = t0 + tb;
            }
            if va[ZS1] > 0.0 && vb[ZS1] < 0.0 && can_beat(ZS, ZS1, self.zs_peak) {
                let x0 = hermite_guess(ta, tb, (va[ZS1], vb[ZS1]), (va[ACC], vb[ACC]));
                let r = refine_root_from(|tau| seg.eval(md, ZS1, tau), ta, tb, 1.0, x0, t0);
                let (z, _) = seg.eval(md, ZS, r);
                if z > self.zs_peak {
                    self.zs_peak = z;
                    self.zs_peak_time = t0 + r;
                }
            }
        }
        for (on, f, df) in [
            (act.acc, ACC, JERK),
            (act.travel, TR, TR1),
            (act.tyre, TY, TY1),
        ] {
            if !on {
                continue;
            }
            let mut peak = vb[f].abs();
            let best = match f {
                ACC => self.acc_peak,
                TR => self.travel_peak,
                _ => self.tyre_peak,
            };
            if va[df] * vb[df] < 0.0 && can_beat(f, df, best) {
                let r = refine_root(
                    |tau| seg.eval(md, df, tau),
                    ta,
                    tb,
                    sign(va[df]).value(),
                    (va[df], vb[df]),
                    t0,
                );
                peak = peak.max(seg.eval(md, f, r).0.abs());
            }
            let slot = match f {
                ACC => &mut self.acc_peak,
                TR => &mut self.travel_peak,
                _ => &mut self.tyre_peak,
            };
            *slot = slot.max(peak);
        }
        if let Some(f) = self.aw {
            self.int_aw4 += dose_over(seg, md, f, (t0, ta, tb), self.int_aw4, &mut self.mtvv);
            if act.aw {
                let peak = aw_peak_between(seg, md, f, decay, (ta, tb), (va, vb), self.aw_peak, t0);
                self.aw_peak = self.aw_peak.max(peak);
            }
        }
        if !act.settle {
            return;
        }
        let out_b = self.outside(vb[ZS]);
        if self.outside && !out_b {
            let s = sign(va[ZS] - self.h);
            let (h, band) = (self.h, self.band);
            let x0 = hermite_guess(
                ta,
                tb,
                (s * (va[ZS] - h) - band, s * (vb[ZS] - h) - band),
                (s * va[ZS1], s * vb[ZS1]),
            );
            let r = refine_root_from(
                |tau| {
                    let (z, dz) = seg.eval(md, ZS, tau);
                    (s * (z - h) - band, s * dz)
                },
                ta,
                tb,
                1.0,
                x0,
                t0,
            );
            self.settle = t0 + r;
        }
        self.outside = out_b;
    }

    /// Exact ∫ y² over the segment of each functional in `sq` (a², F_t², d², and a_w² where
    /// the job runs the Wk filter), added to `ints` in that order.
    /// `e_end`: e^{λ_k len} over the half spectrum (modal form), from the probe.
    pub(super) fn integrate(
        &mut self,
        md: &Mode,
        seg: &Seg,
        len: f64,
        e_end: Option<&[c64]>,
        sq: &[Fx],
    ) {
        let k_out = sq.len();
        debug_assert!(k_out <= MAX_SQUARES);
        let mut out = [0.0; MAX_SQUARES];
        match (seg, &md.repr) {
            (Seg::Modal { .. }, Repr::Modal { yss, .. }) if seg.is_constant() => {
                // A motion at rest: y = y0 all along (no exponentials, whatever the length).
                for (k, &f) in sq.iter().enumerate() {
                    let y0 = seg.particular(yss, f).0;
                    out[k] = y0 * y0 * len;
                }
            }
            (Seg::Modal { w, n, .. }, Repr::Modal { modal, yss, .. }) => {
                // y = y0 + Re Σ_i w_i e^{λ_i τ}: ∫y² = y0² L + 2 y0 Re Σ w_i I(λ_i)
                // + Re Σ_ij w_i w_j I(λ_i + λ_j), I(μ) = ∫₀ᴸ e^{μτ}. Conjugate i give
                // conjugate rows, so i runs over the half spectrum with its multiplicity;
                // the outputs share the integrals.
                let n = *n;
                let lam = &modal.lam;
                let el: Vec<c64> = match e_end {
                    Some(e) => modal.full_from_half(e),
                    None => lam.iter().map(|&l| cexp(l * len)).collect(),
                };
                let zero = c64::new(0.0, 0.0);
                let (mut lin, mut quad) = ([zero; MAX_SQUARES], [zero; MAX_SQUARES]);
                for (&i, &mult) in modal.half.iter().zip(&modal.mult) {
                    let ii = int_exp(lam[i], len, el[i]) * mult;
                    let mut q = [zero; MAX_SQUARES];
                    for j in 0..n {
                        let ij = int_exp(lam[i] + lam[j], len, el[i] * el[j]);
                        for (qk, wk) in q.iter_mut().zip(w.chunks_exact(n)) {
                            *qk += wk[j] * ij;
                        }
                    }
                    for (k, wk) in w.chunks_exact(n).enumerate() {
                        lin[k] += wk[i] * ii;
                        quad[k] += wk[i] * q[k] * mult;
                    }
                }
                for (k, &f) in sq.iter().enumerate() {
                    let c0 = seg.particular(yss, f).0;
                    out[k] = c0 * c0 * len + 2.0 * c0 * lin[k].re + quad[k].re;
                }
                // On a ramp, y = c0 + c1 τ + …: the terms of c1 (∫ τ e^{λτ} for the cross term).
                if seg.secular() {
                    for (k, &f) in sq.iter().enumerate() {
                        let (c0, c1) = seg.particular(yss, f);
                        if c1 == 0.0 {
                            continue;
                        }
                        let wk = &w[k * n..(k + 1) * n];
                        let mut cross = zero;
                        for (&i, &mult) in modal.half.iter().zip(&modal.mult) {
                            cross += wk[i] * int_tau_exp(lam[i], len, el[i]) * mult;
                        }
                        out[k] += c0 * c1 * len * len
                            + c1 * c1 * len * len * len / 3.0
                            + 2.0 * c1 * cross.re;
                    }
                }
            }
            (Seg::Taylor { track }, Repr::Taylor { arows, .. }) => {
                let mut tr = track.borrow_mut();
                for (k, &f) in sq.iter().enumerate() {
                    out[k] = tr.square_integral(&arows[f], md.fdefs[f].order as usize, len);
                }
            }
            _ => unreachable!("segment and mode forms agree"),
        }
        if self.ints.len() < k_out {
            self.ints.resize(k_out, 0.0);
        }
        for (i, v) in self.ints.iter_mut().zip(&out[..k_out]) {
            *i += v;
        }
    }

    pub(super) fn finish(&self, t_end: f64, m: &mut StepMetrics) {
        m.zs_peak = self.zs_peak;
        m.zs_peak_time = self.zs_peak_time;
        m.zs_overshoot = (self.zs_peak - self.height) / self.height;
        m.settling_time = if self.outside { t_end } else { self.settle };
        m.acc_peak = self.acc_peak;
        let (t0, base) = self.record.clone().unwrap_or((0.0, vec![]));
        let rms = |k: usize| {
            let e = self.ints[k] - base.get(k).copied().unwrap_or(0.0);
            (e.max(0.0) / (t_end - t0)).sqrt()
        };
        m.acc_rms = rms(0);
        m.travel_peak = self.travel_peak;
        m.tyre_force_peak = self.tyre_peak;
        m.tyre_force_rms = rms(1);
        m.travel_rms = rms(2);
        m.acc_wk_rms = (self.ints.len() > 3).then(|| rms(3));
        if let (Some(wk), Some(_)) = (m.acc_wk_rms, self.aw) {
            m.crest_factor = Some(self.aw_peak / wk);
            m.vdv = Some(self.int_aw4.max(0.0).powf(0.25));
            m.mtvv = self.mtvv.value(t_end);
        }
    }
}

/// The most functionals whose squares are integrated (a, F_t, d, a_w).
const MAX_SQUARES: usize = 4;
