//! One segment's closed form and the probe march along it that finds its events.

use std::cell::RefCell;

use faer::c64;

use super::mode::{Fx, Mode, Repr};
use crate::numerics::modal::cexp;
use crate::numerics::roots::reach_time;
use crate::numerics::taylor::TaylorTrack;

/// Halvings from a probe interval's end toward a factor that leaves zero through a higher
/// derivative, looking for where it has left the rounding (down to 1e-18 of the interval).
pub(super) const ZERO_EXIT_HALVINGS: usize = 60;
/// Rounding units of a ramp segment's value (its particular part plus its exponentials'
/// bound) below which the value cannot tell a side of zero.
const RAMP_NOISE_ULPS: f64 = 16.0;
/// A factor that starts at zero (its value inside its sign tolerance) carries its start
/// value as an offset of the segment's form: until it has moved this many times that far
/// from zero, no side of zero can be told.
pub(super) const ZERO_START_OFFSET: f64 = 2.0;

/// One segment's closed form: functional f at τ is `c0[f] + c1[f] τ + Σ_k Re(wh[f,k]
/// e^{λ_k τ})` over the half spectrum (conjugate pairs once, doubled) in the modal form —
/// c0 the mode's `yss` and c1 = 0 off a ramp, the [`Line`]'s on one — or a polynomial in the
/// offset into a Taylor cell otherwise.
pub(super) enum Seg {
    Modal {
        /// On a ramp: the moving particular solution (none: the mode's equilibrium).
        line: Option<Line>,
        /// Full-spectrum weights of the integrated functionals (`Sim::squares`), each n long
        /// (the exact integrals of squares pair every i, j).
        w: Vec<c64>,
        alpha: Vec<c64>,
        n: usize,
        /// Half-spectrum weights with multiplicity, nf × nh.
        wh: Vec<c64>,
        nh: usize,
        /// Bounds (|re| + |im|, no square roots) per (f, k): [|wh|, |wh λ|, |wh λ²|,
        /// |wh λ⁴|], nf × nh.
        bnd: Vec<[f64; 4]>,
    },
    Taylor {
        track: RefCell<TaylorTrack>,
    },
}

/// A ramp segment's particular solution: the network block's p0 + p1 τ, the ramp's
/// (w₁, w₂), so w₁ + w₂ τ, and each functional's c0 + c1 τ along it.
pub(super) struct Line {
    p0: Vec<f64>,
    p1: Vec<f64>,
    w: [f64; 2],
    pub(super) c0: Vec<f64>,
    pub(super) c1: Vec<f64>,
}

impl Line {
    /// The full state at τ, `out[..n]` holding the network block's deviation on entry.
    fn add_to(&self, tau: f64, out: &mut [f64]) {
        let n = self.p0.len();
        for i in 0..n {
            out[i] += self.p0[i] + self.p1[i] * tau;
        }
        out[n] = self.w[0] + self.w[1] * tau;
        out[n + 1] = self.w[1];
    }
}

impl Seg {
    /// The segment from state x under mode `md`; `delta` is the run's probe step, `sq` the
    /// functionals whose squares are integrated (their full-spectrum weights are kept).
    pub(super) fn new(md: &Mode, x: &[f64], delta: f64, sq: &[Fx]) -> Seg {
        match &md.repr {
            Repr::Modal {
                modal,
                cv,
                lam_abs,
                ramp,
                ..
            } => {
                let n = modal.n;
                let nh = modal.half.len();
                let (alpha, line) = match ramp {
                    None => (modal.coords(x), None),
                    Some(rf) => {
                        let w = [x[n], x[n + 1]];
                        let p0: Vec<f64> = (0..n)
                            .map(|i| rf.x0[i] + w[0] * rf.e0[i] + w[1] * rf.e1[i])
                            .collect();
                        let p1: Vec<f64> = rf.e0.iter().map(|e| w[1] * e).collect();
                        let (c0, c1) = md
                            .fdefs
                            .iter()
                            .enumerate()
                            .map(|(k, f)| rf.line(f, k, w))
                            .unzip();
                        let alpha = modal.coords_about(&x[..n], &p0);
                        (alpha, Some(Line { p0, p1, w, c0, c1 }))
                    }
                };
                // Full-spectrum weights only for the integrated outputs.
                let mut w = vec![c64::new(0.0, 0.0); sq.len() * n];
                for (row, &f) in w.chunks_exact_mut(n).zip(sq) {
                    for ((o, c), a) in row.iter_mut().zip(&cv[f.0 * n..(f.0 + 1) * n]).zip(&alpha) {
                        *o = c * a;
                    }
                }
                let mut wh = vec![c64::new(0.0, 0.0); md.nf * nh];
                let mut bnd = vec![[0.0; 4]; md.nf * nh];
                // |v λ^p| ≤ (|re v| + |im v|) |λ|^p: one modulus per eigenvalue, not per entry.
                let scale: Vec<(usize, f64, f64, f64)> = modal
                    .half
                    .iter()
                    .zip(&modal.mult)
                    .zip(lam_abs)
                    .map(|((&i, &m), &l)| (i, m, l, l * l))
                    .collect();
                for ((whf, bf), cvf) in wh
                    .chunks_exact_mut(nh)
                    .zip(bnd.chunks_exact_mut(nh))
                    .zip(cv.chunks_exact(n))
                {
                    for ((o, b), &(i, m, l, l2)) in whf.iter_mut().zip(bf.iter_mut()).zip(&scale) {
                        let v = cvf[i] * alpha[i] * m;
                        *o = v;
                        let a = v.re.abs() + v.im.abs();
                        *b = [a, a * l, a * l2, a * l2 * l2];
                    }
                }
                Seg::Modal {
                    line,
                    w,
                    alpha,
                    n,
                    wh,
                    nh,
                    bnd,
                }
            }
            Repr::Taylor { aug, m, .. } => {
                let mut x0 = x.to_vec();
                x0.push(1.0);
                Seg::Taylor {
                    track: RefCell::new(TaylorTrack::new(aug, *m, md.probe_step(delta), &x0)),
                }
            }
        }
    }

    /// The rounding of functional f's value at τ on a ramp segment, where it is the
    /// difference of the particular solution's value and the exponentials' (a velocity at
    /// rest on a slope: the road's rate less itself); 0 elsewhere.
    pub(super) fn noise(&self, f: Fx, tau: f64) -> f64 {
        match self {
            Seg::Modal {
                bnd,
                nh,
                line: Some(l),
                ..
            } => {
                let b: f64 = bnd[f.0 * nh..(f.0 + 1) * nh].iter().map(|q| q[0]).sum();
                RAMP_NOISE_ULPS * f64::EPSILON * (l.c0[f].abs() + (l.c1[f] * tau).abs() + b)
            }
            _ => 0.0,
        }
    }

    /// A segment from its mode's equilibrium: every functional is constant.
    pub(super) fn is_constant(&self) -> bool {
        matches!(self, Seg::Modal { alpha, line, .. }
            if alpha.iter().all(|a| a.re == 0.0 && a.im == 0.0)
                && line.as_ref().is_none_or(|l| l.c1.iter().all(|v| *v == 0.0)))
    }

    /// Functional f's particular part (c0, c1): the mode's `yss` off a ramp.
    pub(super) fn particular(&self, yss: &[f64], f: Fx) -> (f64, f64) {
        match self {
            Seg::Modal { line: Some(l), .. } => (l.c0[f], l.c1[f]),
            _ => (yss[f], 0.0),
        }
    }

    /// The segment moves along a ramp's particular solution (a secular term: its bounds do
    /// not only shrink with τ).
    pub(super) fn secular(&self) -> bool {
        matches!(self, Seg::Modal { line: Some(_), .. })
    }

    /// The state at the segment's end `len`, from the probe's exponentials there where it
    /// has them.
    pub(super) fn end_state(&self, md: &Mode, len: f64, e: Option<&[c64]>, out: &mut [f64]) {
        match (self, &md.repr, e) {
            (Seg::Modal { alpha, line, .. }, Repr::Modal { modal, .. }, Some(e)) => match line {
                None => modal.state_from_half(alpha, e, out),
                Some(l) => {
                    modal.deviation_from_half(alpha, e, &mut out[..modal.n]);
                    l.add_to(len, out);
                }
            },
            _ => self.state(md, len, out),
        }
    }

    pub(super) fn state(&self, md: &Mode, tau: f64, out: &mut [f64]) {
        match (self, &md.repr) {
            (Seg::Modal { alpha, line, .. }, Repr::Modal { modal, .. }) => match line {
                None => modal.state(alpha, tau, out),
                Some(l) => {
                    modal.deviation(alpha, tau, &mut out[..modal.n]);
                    l.add_to(tau, out);
                }
            },
            (Seg::Taylor { track }, Repr::Taylor { m, .. }) => {
                let mut xa = vec![0.0; *m];
                track.borrow_mut().state(tau, &mut xa);
                out.copy_from_slice(&xa[..m - 1]);
            }
            _ => unreachable!("segment and mode forms agree"),
        }
    }

    /// Value and time derivative of functional f at τ.
    pub(super) fn eval(&self, md: &Mode, f: Fx, tau: f64) -> (f64, f64) {
        match (self, &md.repr) {
            (Seg::Modal { wh, nh, .. }, Repr::Modal { modal, yss, .. }) => {
                let (c0, rate) = self.particular(yss, f);
                let mut val = c0 + rate * tau;
                let mut der = rate;
                for (k, &i) in modal.half.iter().enumerate() {
                    let lam = modal.lam[i];
                    let we = wh[f.0 * nh + k] * cexp(lam * tau);
                    val += we.re;
                    der += we.re * lam.re - we.im * lam.im;
                }
                (val, der)
            }
            (Seg::Taylor { track }, Repr::Taylor { arows, .. }) => {
                track
                    .borrow_mut()
                    .output(&arows[f], md.fdefs[f].order as usize, tau)
            }
            _ => unreachable!("segment and mode forms agree"),
        }
    }

    /// An upper bound of |f'| on [τa, τb]: Σ |wh λ| e^{Re λ τ} at the worse end in the modal
    /// form; Σ |c_i| s_b^i/i! over the cell's series of f' otherwise.
    pub(super) fn rate_bound(&self, md: &Mode, f: Fx, ta: f64, tb: f64) -> f64 {
        match (self, &md.repr) {
            (Seg::Modal { bnd, nh, .. }, Repr::Modal { modal, yss, .. }) => {
                let rate = self.particular(yss, f).1.abs();
                rate + modal
                    .half
                    .iter()
                    .enumerate()
                    .map(|(k, &i)| {
                        let re = modal.lam[i].re;
                        let t = if re > 0.0 { tb } else { ta };
                        bnd[f.0 * nh + k][1] * (re * t).exp()
                    })
                    .sum::<f64>()
            }
            (Seg::Taylor { track }, Repr::Taylor { arows, .. }) => {
                track
                    .borrow_mut()
                    .output_bound(&arows[f], md.fdefs[f].order as usize + 1, ta, tb)
            }
            _ => f64::INFINITY,
        }
    }

    /// The fastest rate |λ| (1/s) among the exponentials that carry more than `floor` of
    /// functional f's size at τ (the modal form; the mode's spectral radius otherwise): the
    /// scale a quadrature of f must resolve there. A filter's ring after a switch counts
    /// until it has decayed below the floor.
    pub(super) fn active_rate(&self, md: &Mode, f: Fx, tau: f64, floor: f64) -> f64 {
        match (self, &md.repr) {
            (
                Seg::Modal { bnd, nh, .. },
                Repr::Modal {
                    modal,
                    yss,
                    lam_abs,
                    ..
                },
            ) => {
                let (c0, c1) = self.particular(yss, f);
                let w: Vec<f64> = (0..*nh)
                    .map(|k| bnd[f.0 * nh + k][0] * (modal.lam[modal.half[k]].re * tau).exp())
                    .collect();
                let size = c0.abs() + (c1 * tau).abs() + w.iter().sum::<f64>();
                w.iter()
                    .zip(lam_abs)
                    .filter(|(b, _)| **b > floor * size)
                    .map(|(_, l)| *l)
                    .fold(0.0, f64::max)
            }
            _ => md.omega_scale(),
        }
    }

    /// On a segment that decays to a constant (modal form, no ramp): a bound
    /// B(τ) = |f_ss| + Σ |w_k| e^{Re λ_k τ} of |f| from τ on, and the slowest decay rate
    /// σ = min |Re λ_k| among the exponentials that carry f, so that
    /// |f(t)| ≤ |f_ss| + (B − |f_ss|) e^{−σ (t − τ)}. None where an exponential that carries
    /// f does not decay.
    pub(super) fn tail_size(&self, md: &Mode, f: Fx, tau: f64) -> Option<(f64, f64)> {
        let (Seg::Modal { bnd, nh, .. }, Repr::Modal { modal, yss, .. }) = (self, &md.repr) else {
            return None;
        };
        if self.secular() {
            return None;
        }
        let (mut b, mut sigma) = (self.particular(yss, f).0.abs(), f64::INFINITY);
        for k in 0..*nh {
            let q = bnd[f.0 * nh + k][0];
            if q == 0.0 {
                continue;
            }
            let re = modal.lam[modal.half[k]].re;
            if re >= 0.0 {
                return None;
            }
            b += q * (re * tau).exp();
            sigma = sigma.min(-re);
        }
        Some((b, sigma))
    }

    /// Functional f's values at the nodes `ta + (p + x_j) h` of `panels` panels of length h
    /// (x_j in [0, 1]), handed to `each` panel by panel with f and f' at the panel's end. In
    /// the modal form the exponentials advance by one factor per panel and take fixed node
    /// factors (complex products, no exponential per node); the Taylor form evaluates each
    /// node.
    pub(super) fn panel_values<const K: usize>(
        &self,
        (md, f): (&Mode, Fx),
        (ta, h, panels): (f64, f64, usize),
        x: &[f64; K],
        mut each: impl FnMut(&[f64; K], (f64, f64)),
    ) {
        let mut vals = [0.0; K];
        match (self, &md.repr) {
            (Seg::Modal { wh, nh, .. }, Repr::Modal { modal, yss, .. }) => {
                let (c0, c1) = self.particular(yss, f);
                let lam: Vec<c64> = modal.half.iter().map(|&i| modal.lam[i]).collect();
                let mut e: Vec<c64> = lam
                    .iter()
                    .zip(&wh[f.0 * nh..(f.0 + 1) * nh])
                    .map(|(&l, &w)| w * cexp(l * ta))
                    .collect();
                let step: Vec<c64> = lam.iter().map(|&l| cexp(l * h)).collect();
                let node: Vec<[c64; K]> = lam
                    .iter()
                    .map(|&l| std::array::from_fn(|j| cexp(l * (x[j] * h))))
                    .collect();
                for p in 0..panels {
                    let a = ta + p as f64 * h;
                    for (j, v) in vals.iter_mut().enumerate() {
                        *v = c0 + c1 * (a + x[j] * h);
                    }
                    let mut end = (c0 + c1 * (a + h), c1);
                    for (k, ek) in e.iter_mut().enumerate() {
                        for (v, nk) in vals.iter_mut().zip(&node[k]) {
                            *v += ek.re * nk.re - ek.im * nk.im;
                        }
                        *ek *= step[k];
                        end.0 += ek.re;
                        end.1 += ek.re * lam[k].re - ek.im * lam[k].im;
                    }
                    each(&vals, end);
                }
            }
            _ => {
                for p in 0..panels {
                    let a = ta + p as f64 * h;
                    for (v, xj) in vals.iter_mut().zip(x) {
                        *v = self.eval(md, f, a + xj * h).0;
                    }
                    each(&vals, self.eval(md, f, a + h));
                }
            }
        }
    }

    /// A bound of |f⁗| on [τa, τb] (modal form; a ramp's particular part is linear, so
    /// only the exponentials count, each at the end where it is larger).
    pub(super) fn fourth_bound_between(&self, md: &Mode, f: Fx, ta: f64, tb: f64) -> Option<f64> {
        match (self, &md.repr) {
            (Seg::Modal { bnd, nh, .. }, Repr::Modal { modal, .. }) => Some(
                (0..*nh)
                    .map(|k| {
                        let re = modal.lam[modal.half[k]].re;
                        bnd[f.0 * nh + k][3] * (re * if re > 0.0 { tb } else { ta }).exp()
                    })
                    .sum(),
            ),
            _ => None,
        }
    }

    /// For τ ≥ the probe's instant, a bound of |f⁗| (modal form).
    pub(super) fn fourth_bound(&self, f: Fx, r: &[f64]) -> Option<f64> {
        match self {
            Seg::Modal { bnd, nh, .. } => Some((0..*nh).map(|k| bnd[f.0 * nh + k][3] * r[k]).sum()),
            Seg::Taylor { .. } => None,
        }
    }

    /// For τ ≥ the probe's instant, bounds of |f − yss_f| and of |f'| from the decay
    /// factors `r_k = e^{Re λ_k τ}` (modal form only; stable modes, so they only shrink).
    pub(super) fn tail_bounds(&self, md: &Mode, f: Fx, r: &[f64]) -> Option<(f64, f64, f64)> {
        match (self, &md.repr) {
            (Seg::Modal { bnd, nh, .. }, Repr::Modal { yss, .. }) if !self.secular() => {
                let (mut b, mut br) = (0.0, 0.0);
                for (q, rk) in bnd[f.0 * nh..(f.0 + 1) * nh].iter().zip(r) {
                    b += q[0] * rk;
                    br += q[1] * rk;
                }
                Some((yss[f], b, br))
            }
            _ => None,
        }
    }

    /// For τ ≥ the probe's instant (modal form, stable modes): a lower bound of the time
    /// functional f needs to move by `room` > 0 in the direction it now moves at rate
    /// `toward`, from the bounds of |f'| and |f''| ([`reach_time`]).
    pub(super) fn reach(&self, f: Fx, r: &[f64], room: f64, toward: f64) -> f64 {
        let Seg::Modal { bnd, nh, .. } = self else {
            return 0.0;
        };
        let (mut m1, mut m2) = (0.0, 0.0);
        for (b, rk) in bnd[f.0 * nh..(f.0 + 1) * nh].iter().zip(r) {
            m1 += b[1] * rk;
            m2 += b[2] * rk;
        }
        reach_time(room, toward, m1, m2)
    }
}
