//! The ISO 2631-1 comfort metrics over a segment's probe intervals: ∫ a_w⁴ (the vibration
//! dose value) by Gauss–Legendre panels, the peak |a_w| (the crest factor), and the
//! running 1 s RMS (MTVV) from the panels' knots.

use std::collections::VecDeque;

use super::guards::{sign, RETIRE_MARGIN};
use super::mode::{Fx, Mode};
use super::segment::Seg;
use crate::numerics::roots::{hermite_range, refine_root};

/// Gauss–Legendre nodes and weights on [0, 1], eight points (exact for degree 15).
pub(super) const GAUSS_8: [(f64, f64); 8] = [
    (0.019_855_071_751_231_856, 0.050_614_268_145_188_13),
    (0.101_666_761_293_186_63, 0.111_190_517_226_687_24),
    (0.237_233_795_041_835_5, 0.156_853_322_938_943_64),
    (0.408_282_678_752_175_1, 0.181_341_891_689_181),
    (1.0 - 0.408_282_678_752_175_1, 0.181_341_891_689_181),
    (1.0 - 0.237_233_795_041_835_5, 0.156_853_322_938_943_64),
    (1.0 - 0.101_666_761_293_186_63, 0.111_190_517_226_687_24),
    (1.0 - 0.019_855_071_751_231_856, 0.050_614_268_145_188_13),
];
/// A quadrature panel spans at most this over the fastest rate that carries a_w: a⁴ then
/// varies at most at 4 × 0.75 = 3 per panel, where eight Gauss points leave ~3e-11 of it.
const PANEL_RATE: f64 = 0.75;
/// Exponentials below this fraction of a_w's size do not set the panels (their share of
/// ∫ a⁴ is below it).
const PANEL_FLOOR: f64 = 1e-13;
/// At most this many halvings look for a peak of |a_w| hidden between two probes.
const PEAK_HALVINGS: u32 = 24;

/// Panels per chunk of a dose: a_w's live rate is read again after each, so the panels
/// widen as the fast rings die out.
const CHUNK_PANELS: usize = 64;
/// The dose stops where a bound of all that is left of ∫ a_w⁴, and of any later window's
/// ∫ a_w², falls below this share of what has been gathered (a decaying tail; a horizon of
/// any length then costs bounded work).
const TAIL_SHARE: f64 = 1e-16;

/// ∫ a_w⁴ over [τa, τb] of the segment (which starts at t0), `before` being the dose up to
/// τa: Gauss–Legendre on panels that resolve the fastest exponential a_w carries (the Wk
/// filter's 100 Hz ring after a switch, until it has decayed; the motion's own modes after
/// that), read again every `CHUNK_PANELS` panels. a_w is analytic on the segment, so the
/// panels converge at their full order. Each panel's end is a knot of the running RMS
/// (`mtvv`): its ∫ a_w² by the same points, a_w and a_w'. On a segment that decays to rest
/// the integration ends where the tail's bound is below `TAIL_SHARE` of both sums (and the
/// first window is complete): a_w's steady value there is zero (Wk s² has no static gain;
/// the computed one is rounding, inside B), so what is left is at most B⁴/(4σ) of the
/// dose and B²/(2σ) of any window.
pub(super) fn dose_over(
    seg: &Seg,
    md: &Mode,
    f: Fx,
    (t0, ta, tb): (f64, f64, f64),
    before: f64,
    mtvv: &mut Mtvv,
) -> f64 {
    let knot = |tau: f64, i: f64| {
        let (a, da) = seg.eval(md, f, tau);
        Knot {
            t: t0 + tau,
            i,
            a,
            da,
        }
    };
    if mtvv.knots.is_empty() {
        mtvv.push(knot(ta, 0.0));
    }
    if tb <= ta {
        return 0.0;
    }
    if seg.is_constant() {
        // At an equilibrium a_w is zero (Wk s² has no static gain): its value is rounding.
        mtvv.push(Knot {
            t: t0 + tb,
            i: mtvv.i,
            a: 0.0,
            da: 0.0,
        });
        return 0.0;
    }
    let mut sum = 0.0;
    let mut from = ta;
    while from < tb {
        if t0 + from >= MTVV_WINDOW {
            if let Some((b, sigma)) = seg.tail_size(md, f, from) {
                let b2 = b * b;
                let done = before + sum;
                if b2 * b2 / (4.0 * sigma) <= TAIL_SHARE * done
                    && b2 / (2.0 * sigma) <= TAIL_SHARE * mtvv.best
                {
                    break;
                }
            }
        }
        let rate = seg.active_rate(md, f, from, PANEL_FLOOR);
        let h_max = PANEL_RATE / rate.max(f64::MIN_POSITIVE);
        let chunk = CHUNK_PANELS as f64 * h_max;
        let (to, panels) = if tb - from <= chunk {
            (tb, (((tb - from) / h_max).ceil() as usize).max(1))
        } else {
            (from + chunk, CHUNK_PANELS)
        };
        sum += dose_chunk(seg, (md, f), (t0, from, to), panels, mtvv);
        from = to;
    }
    sum
}

/// ∫ a_w⁴ over [τa, τb] on `panels` equal Gauss–Legendre panels, each end a knot of `mtvv`
/// (a_w and a_w' there from the panels' own exponentials).
fn dose_chunk(
    seg: &Seg,
    (md, f): (&Mode, Fx),
    (t0, ta, tb): (f64, f64, f64),
    panels: usize,
    mtvv: &mut Mtvv,
) -> f64 {
    let h = (tb - ta) / panels as f64;
    let (mut sum, mut p) = (0.0, 0);
    seg.panel_values(
        (md, f),
        (ta, h, panels),
        &GAUSS_8.map(|g| g.0),
        |vals, (a, da)| {
            let (mut s2, mut s4) = (0.0, 0.0);
            for (v, (_, w)) in vals.iter().zip(GAUSS_8) {
                let v2 = v * v;
                s2 += w * v2;
                s4 += w * v2 * v2;
            }
            sum += s4;
            p += 1;
            mtvv.i += s2 * h;
            let t = t0 + if p == panels { tb } else { ta + p as f64 * h };
            mtvv.push(Knot {
                t,
                i: mtvv.i,
                a,
                da,
            });
        },
    );
    sum * h
}

/// The window of ISO 2631-1's running RMS (linear integration) behind `mtvv`, s.
pub(super) const MTVV_WINDOW: f64 = 1.0;
/// Bisections of the window's turn between two knots: W is flat at its maximum, so a turn
/// placed within 2⁻²⁴ of the knots' spacing h misses at most ½ |W''| (2⁻²⁴ h)² of it, below
/// 1e-14 of what W changes over h.
const MTVV_BISECTIONS: u32 = 24;

/// A knot of the running RMS: at time t, ∫₀ᵗ a_w², a_w and a_w'.
#[derive(Clone, Copy, Debug)]
struct Knot {
    t: f64,
    i: f64,
    a: f64,
    da: f64,
}

/// The largest ∫ a_w² over a window [t − τ, t] with t in [τ, T] (τ = `MTVV_WINDOW`), from
/// the knots of the last window: between two knots ∫ a_w² is the quintic Hermite
/// interpolant of its value, a_w² and 2 a_w a_w', and a_w the cubic one of a_w and a_w';
/// a window's turn (W' = a_w²(t) − a_w²(t − τ) from + to −) between knots is bisected.
#[derive(Debug, Default)]
pub(super) struct Mtvv {
    knots: VecDeque<Knot>,
    /// ∫ a_w² from 0 to the last knot (the panels' Gauss sums).
    i: f64,
    best: f64,
    /// W' at the last knot past τ.
    slope: Option<f64>,
}

impl Mtvv {
    fn push(&mut self, k: Knot) {
        let prev = match self.knots.back() {
            Some(p) if k.t <= p.t => return,
            p => p.copied(),
        };
        self.knots.push_back(k);
        let Some(p) = prev else {
            return;
        };
        if k.t < MTVV_WINDOW {
            return;
        }
        // Knots that no window from the previous knot on reaches.
        while self.knots.len() > 2 && self.knots[1].t <= p.t - MTVV_WINDOW {
            self.knots.pop_front();
        }
        if p.t < MTVV_WINDOW {
            // The first window, [0, τ].
            self.best = self.best.max(self.at(MTVV_WINDOW).0);
        }
        // The window ending at the new knot: its head is the knot itself.
        let (i0, a0) = self.at(k.t - MTVV_WINDOW);
        let (w, dw) = (k.i - i0, k.a * k.a - a0 * a0);
        self.best = self.best.max(w);
        if let (Some(s0), true) = (self.slope, p.t >= MTVV_WINDOW) {
            if s0 > 0.0 && dw < 0.0 {
                let (mut lo, mut hi) = (p.t, k.t);
                for _ in 0..MTVV_BISECTIONS {
                    let mid = 0.5 * (lo + hi);
                    if mid <= lo || mid >= hi {
                        break;
                    }
                    if self.window(mid).1 > 0.0 {
                        lo = mid;
                    } else {
                        hi = mid;
                    }
                }
                self.best = self.best.max(self.window(0.5 * (lo + hi)).0);
            }
        }
        self.slope = Some(dw);
    }

    /// ∫₀ᵗ a_w² and a_w at t, from the knots around it.
    fn at(&self, t: f64) -> (f64, f64) {
        let n = self.knots.len();
        let j = self.knots.partition_point(|k| k.t <= t).clamp(1, n - 1);
        let (k0, k1) = (self.knots[j - 1], self.knots[j]);
        let h = k1.t - k0.t;
        let s = ((t - k0.t) / h).clamp(0.0, 1.0);
        let (s2, s3) = (s * s, s * s * s);
        let (s4, s5) = (s3 * s, s3 * s2);
        let i = k0.i * (1.0 - 10.0 * s3 + 15.0 * s4 - 6.0 * s5)
            + h * k0.a * k0.a * (s - 6.0 * s3 + 8.0 * s4 - 3.0 * s5)
            + h * h * k0.a * k0.da * (s2 - 3.0 * s3 + 3.0 * s4 - s5)
            + h * h * k1.a * k1.da * (s3 - 2.0 * s4 + s5)
            + h * k1.a * k1.a * (-4.0 * s3 + 7.0 * s4 - 3.0 * s5)
            + k1.i * (10.0 * s3 - 15.0 * s4 + 6.0 * s5);
        let a = k0.a * (1.0 - 3.0 * s2 + 2.0 * s3)
            + h * k0.da * (s - 2.0 * s2 + s3)
            + k1.a * (3.0 * s2 - 2.0 * s3)
            + h * k1.da * (s3 - s2);
        (i, a)
    }

    /// W(t) = ∫_{t−τ}^t a_w² and W'(t).
    fn window(&self, t: f64) -> (f64, f64) {
        let ((i1, a1), (i0, a0)) = (self.at(t), self.at(t - MTVV_WINDOW));
        (i1 - i0, a1 * a1 - a0 * a0)
    }

    /// MTVV = sqrt(max W / τ), m/s², where the horizon holds a window.
    pub(super) fn value(&self, t_end: f64) -> Option<f64> {
        (t_end >= MTVV_WINDOW).then(|| (self.best.max(0.0) / MTVV_WINDOW).sqrt())
    }
}

/// The largest |a_w| on [τa, τb] that can beat `best`: at a zero of its rate between the
/// ends, or, where the ends' rates agree in sign but the cubic Hermite interpolant plus its
/// error bound (max |f⁗| Δ⁴/384, modal form; else |f(τa)| + Δ max |f'|) could still exceed
/// `best` (a fast ring the probe step does not resolve), in the halves of the interval.
#[allow(clippy::too_many_arguments)]
pub(super) fn aw_peak_between(
    seg: &Seg,
    md: &Mode,
    f: Fx,
    decay: Option<&[f64]>,
    (ta, tb): (f64, f64),
    (va, vb): (&[f64], &[f64]),
    best: f64,
    t0: f64,
) -> f64 {
    let df = f.after(1);
    let ends = |tau: f64| seg.eval(md, f, tau);
    let (a, b) = ((va[f], va[df]), (vb[f], vb[df]));
    peak_search(
        seg,
        md,
        f,
        decay,
        (ta, a),
        (tb, b),
        best.max(b.0.abs()),
        t0,
        PEAK_HALVINGS,
        &ends,
    )
}

#[allow(clippy::too_many_arguments)]
fn peak_search(
    seg: &Seg,
    md: &Mode,
    f: Fx,
    decay: Option<&[f64]>,
    (ta, a): (f64, (f64, f64)),
    (tb, b): (f64, (f64, f64)),
    best: f64,
    t0: f64,
    depth: u32,
    at: &dyn Fn(f64) -> (f64, f64),
) -> f64 {
    let d = tb - ta;
    if a.1 * b.1 < 0.0 {
        let r = refine_root(
            |tau| seg.eval(md, f.after(1), tau),
            ta,
            tb,
            sign(a.1).value(),
            (a.1, b.1),
            t0,
        );
        return best.max(at(r).0.abs());
    }
    // On a decaying segment |a_w| stays below its envelope at τa (a_w's steady value is
    // zero): a stretch of tail that cannot beat `best` is done, however long.
    if let Some((env, _)) = seg.tail_size(md, f, ta) {
        if env <= best * (1.0 - RETIRE_MARGIN) {
            return best;
        }
    }
    let m4 = decay
        .and_then(|r| seg.fourth_bound(f, r))
        .or_else(|| seg.fourth_bound_between(md, f, ta, tb));
    let bound = match m4 {
        Some(m4) => {
            let (lo, hi) = hermite_range(a.0, b.0, a.1 * d, b.1 * d);
            lo.abs().max(hi.abs()) + m4 * d.powi(4) / 384.0
        }
        None => a.0.abs().max(b.0.abs()) + d * seg.rate_bound(md, f, ta, tb),
    };
    if !bound.is_finite() {
        // The bound overflows a double (a road of 1e300 m): no halving can bring it under
        // `best`, and 2^depth of them would not end. The peak is past what a double holds
        // for its dose: non-finite, so the point is a status naming it.
        return f64::INFINITY;
    }
    if bound <= best * (1.0 + RETIRE_MARGIN) || depth == 0 || d <= f64::EPSILON * (t0 + tb).abs() {
        return best;
    }
    let tm = ta + 0.5 * d;
    let m = at(tm);
    let best = best.max(m.0.abs());
    let left = peak_search(seg, md, f, decay, (ta, a), (tm, m), best, t0, depth - 1, at);
    peak_search(seg, md, f, decay, (tm, m), (tb, b), left, t0, depth - 1, at)
}
