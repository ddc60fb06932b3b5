//! One period of a sine road on the exact engine, from a given state: the period map
//! `x(0) ↦ x(T)` of the periodic frequency job, its Jacobian (the monodromy matrix) and the
//! outputs' first harmonics and extremes over the period.
//!
//! The monodromy is closed form: on each segment the state transition `e^{A L}` of its
//! mode (modal, `V e^{ΛL} V⁻¹`, or scaling and squaring where the mode is defective), and at each switch the saltation matrix `S = I + (f⁺ − f⁻) hᵀ/(hᵀ f⁻)`
//! of the event `hᵀx = 0` that ended the segment (f∓ the fields on both sides). Where the
//! field is continuous across the switch (a continuous law's regimes, the damper's own
//! stroke rate, a stop's or the tyre's contact, the end of a slide at a bound of c_eq), S
//! is the identity. Entering a slide, f⁺ is the sliding field, so S projects deviations
//! onto the surface; the sliding mode's own transition keeps them there.
//!
//! The first harmonic `∫ y e^{−iωt} dt` is closed form on modal segments (each functional
//! is `c0 + c1 τ + Σ Re(w e^{λτ})`) and eight-point Gauss–Legendre on the probe cells of
//! Taylor ones. Extremes are the segment ends and the zeros of y' between probes.

// Small dense kernels: explicit indices read closer to the formulas.
#![allow(clippy::needless_range_loop)]

use faer::c64;

use super::comfort::GAUSS_8;
use super::job::{SimError, StepJob};
use super::mode::{Fx, Mode, Repr, ACC, TR, TY, ZS};
use super::phase::Exo;
use super::run::{march_phases, Pool};
use super::segment::Seg;
use super::sim::Segment;
use super::system::Sim;
use crate::numerics::dense::{dot, expm, mat_vec, row_times};
use crate::numerics::modal::{cexp, int_exp, int_tau_exp};
use crate::road::RoadShape;

/// The outputs of the periodic job, in the order of `frequency::OUTPUTS`: z_s, z_s'', the
/// travel and the tyre force k_t (z_u − z_r).
const OUTPUT_FNS: [Fx; 4] = [ZS, ACC, TR, TY];
/// A switch's fields agree (the saltation is the identity) when they differ by at most
/// this fraction of their size.
const CONTINUOUS_FIELD: f64 = 1e-12;
/// A saltation needs the event's rate hᵀf⁻ above this fraction of |h| |f⁻| (a grazing
/// crossing has no saltation: the period map is not differentiable there).
const GRAZING: f64 = 1e-14;
/// The orbit's size per state is taken over this many instants of the period (and the
/// segments' ends).
const RANGE_SAMPLES: usize = 4;
/// Steps of the safeguarded secant search for a zero of y' (an extremum's value is
/// quadratic in its instant's error, so a few steps reach rounding).
const EXTREMUM_STEPS: usize = 40;
/// The search stops once a step moves the instant by less than this fraction of the probe
/// interval (the value is then within ~1e-20 of the interval's curvature scale).
const EXTREMUM_RESOLUTION: f64 = 1e-10;

/// The period map of one job (a sine road at one frequency): its engines, built on the
/// first run and kept for the next ones (Newton's iterates, the settling runs).
pub struct PeriodMap {
    job: StepJob,
    pool: Pool,
    omega: f64,
    period: f64,
}

/// One run of the period map: its end state, monodromy and the segments that make it.
pub struct PeriodRun {
    /// The network's state at the run's end (the exosystem's two states excluded).
    pub end: Vec<f64>,
    /// ∂x(end)/∂x(0), row-major over the network's states (empty where a crossing grazes).
    pub monodromy: Vec<f64>,
    /// Per state, its largest |x| over the run (the scale of "relative on the state").
    pub range: Vec<f64>,
    /// The run's length, s.
    pub length: f64,
    segments: Vec<Segment>,
}

/// The outputs of a run: per output, (2/L) ∫₀ᴸ y e^{−iωt} dt over its length L (whole
/// periods), and its minimum and maximum.
#[derive(Clone, Copy, Debug)]
pub struct PeriodOutputs {
    pub harmonic: [c64; 4],
    pub extremes: [[f64; 2]; 4],
}

impl PeriodMap {
    /// The map of `job`'s sine road (`RoadShape::Sine`, amplitude `job.height`, phase zero
    /// at t = 0). Its probe step is the engine's π/(8 ω_max) over the modes, the forcing
    /// among them, with no cap from the horizon: every run is whole periods of that forcing.
    pub fn new(job: &StepJob) -> PeriodMap {
        let RoadShape::Sine { frequency } = job.road else {
            unreachable!("the period map runs a sine road");
        };
        PeriodMap {
            job: job.clone(),
            pool: Pool {
                horizon: Some(f64::INFINITY),
                quiet: true,
                ..Default::default()
            },
            omega: 2.0 * std::f64::consts::PI * frequency,
            period: 1.0 / frequency,
        }
    }

    /// Runs `k` periods from the network state `x0` (at rest where None).
    pub fn run(&mut self, x0: Option<&[f64]>, k: usize) -> Result<PeriodRun, SimError> {
        self.run_with(x0, k, true, true)
    }

    /// Runs `k` periods from `x0` for the motion alone: its outputs can be read, but it has
    /// no monodromy or range.
    pub fn window(&mut self, x0: Option<&[f64]>, k: usize) -> Result<PeriodRun, SimError> {
        self.run_with(x0, k, false, true)
    }

    /// The state after `k` periods from `x0` (a transient: nothing else is kept).
    pub fn settle(&mut self, x0: Option<&[f64]>, k: usize) -> Result<Vec<f64>, SimError> {
        Ok(self.run_with(x0, k, false, false)?.end)
    }

    fn run_with(
        &mut self,
        x0: Option<&[f64]>,
        k: usize,
        derivatives: bool,
        keep: bool,
    ) -> Result<PeriodRun, SimError> {
        let length = k as f64 * self.period;
        self.job.duration = length;
        let m = march_phases(&self.job, keep, x0, &mut self.pool)?;
        let sims = &self.pool.sims;
        let nx = sims[0].nx;
        let nb = nx - Exo::Harmonic(self.omega).states();
        let monodromy = match derivatives {
            true => monodromy(sims, &m.segments, nb).unwrap_or_default(),
            false => vec![],
        };
        let mut range: Vec<f64> = m.x[..nb].iter().map(|v| v.abs()).collect();
        let mut xs = vec![0.0; nx];
        let samples = if derivatives { RANGE_SAMPLES * k } else { 0 };
        let mut next_sample = 0usize;
        for s in &m.segments {
            let sim = &sims[s.sim];
            let md = sim.mode(s.mode);
            for (j, v) in s.x0[..nb].iter().enumerate() {
                range[j] = range[j].max(v.abs());
            }
            // The orbit's size between the switches too (a passive period is one segment).
            let mut seg: Option<Seg> = None;
            while next_sample < samples {
                let t = length * next_sample as f64 / samples as f64;
                if t > s.t0 + s.len {
                    break;
                }
                let seg = seg.get_or_insert_with(|| Seg::new(md, &s.x0, sim.delta, &[]));
                seg.state(md, (t - s.t0).max(0.0), &mut xs);
                for j in 0..nb {
                    range[j] = range[j].max(xs[j].abs());
                }
                next_sample += 1;
            }
        }
        Ok(PeriodRun {
            end: m.x[..nb].to_vec(),
            monodromy,
            range,
            length,
            segments: m.segments,
        })
    }

    /// A run's first harmonics, and its extremes where asked (else ±∞).
    pub fn outputs(&self, run: &PeriodRun, extremes_too: bool) -> PeriodOutputs {
        let omega = self.omega;
        let mut harmonic = [c64::new(0.0, 0.0); 4];
        let mut extremes = [[f64::INFINITY, f64::NEG_INFINITY]; 4];
        for s in &run.segments {
            let sim = &self.pool.sims[s.sim];
            let md = sim.mode(s.mode);
            let seg = Seg::new(md, &s.x0, sim.delta, &[]);
            let turn = cexp(c64::new(0.0, -omega * s.t0));
            let step = md.probe_step(sim.delta);
            for (o, &f) in OUTPUT_FNS.iter().enumerate() {
                harmonic[o] += turn * seg.harmonic(md, f, s.len, omega, step);
                if extremes_too {
                    seg.extremes(md, f, s.len, step, &mut extremes[o]);
                }
            }
        }
        for h in &mut harmonic {
            *h *= 2.0 / run.length;
        }
        PeriodOutputs { harmonic, extremes }
    }
}

/// The product of the segments' transitions and the switches' saltations over the
/// network's first `nb` states, row-major; None where a crossing grazes.
fn monodromy(sims: &[Sim], segments: &[Segment], nb: usize) -> Option<Vec<f64>> {
    let mut m = identity(nb);
    for (i, s) in segments.iter().enumerate() {
        let sim = &sims[s.sim];
        let md = sim.mode(s.mode);
        let phi = transition(md, s.len, nb);
        m = mul(&phi, &m, nb);
        if let Some(next) = segments.get(i + 1) {
            let to = sims[next.sim].mode(next.mode);
            if let Some(sal) = saltation(md, to, &next.x0, &s.ended, nb)? {
                m = mul(&sal, &m, nb);
            }
        }
    }
    Some(m)
}

/// e^{A L} of a mode over its first `nb` states (the exosystem does not depend on them).
fn transition(md: &Mode, len: f64, nb: usize) -> Vec<f64> {
    let mut phi = vec![0.0; nb * nb];
    match &md.repr {
        Repr::Modal { modal, .. } => {
            // Over the half spectrum: a conjugate pair is twice the real part of one.
            let n = modal.n;
            for (&k, &mult) in modal.half.iter().zip(&modal.mult) {
                let e = cexp(modal.lam[k] * len) * mult;
                for i in 0..nb {
                    let ve = modal.v[i * n + k] * e;
                    for j in 0..nb {
                        phi[i * nb + j] += (ve * modal.vinv[k * n + j]).re;
                    }
                }
            }
        }
        Repr::Taylor { aug, m, .. } => {
            // The network block of the augmented matrix (g and the exosystem do not act on
            // a deviation of the network's states).
            let a: Vec<f64> = (0..nb * nb).map(|q| aug[(q / nb) * m + q % nb]).collect();
            phi = expm(&a, nb, len);
        }
    }
    phi
}

/// The saltation matrix of the switch from mode `from` to mode `to` at state x, where the
/// segment ended on the events `ended`: None (identity) where the fields agree; Err-like
/// `None` of the outer option where the crossing grazes.
fn saltation(
    from: &Mode,
    to: &Mode,
    x: &[f64],
    ended: &[Fx],
    nb: usize,
) -> Option<Option<Vec<f64>>> {
    let field = |md: &Mode| -> Vec<f64> {
        mat_vec(&md.a, x)
            .iter()
            .zip(&md.g)
            .map(|(a, g)| a + g)
            .collect()
    };
    let (fm, fp) = (field(from), field(to));
    let size = fm[..nb]
        .iter()
        .chain(&fp[..nb])
        .fold(0.0f64, |s, v| s.max(v.abs()));
    let jump: Vec<f64> = (0..nb).map(|i| fp[i] - fm[i]).collect();
    if jump.iter().all(|d| d.abs() <= CONTINUOUS_FIELD * size) {
        return Some(None);
    }
    // The event's gradient: its row times A^order (a rate row is the row of its position).
    let mut best: Option<(Vec<f64>, f64)> = None;
    for &f in ended {
        let fd = &from.fdefs[f];
        let mut h = fd.row.to_vec();
        for _ in 0..fd.order {
            h = row_times(&h, &from.a);
        }
        let rate = dot(&h, &fm);
        let scale =
            h.iter().map(|v| v.abs()).sum::<f64>() * fm.iter().fold(0.0f64, |s, v| s.max(v.abs()));
        if rate.abs() > GRAZING * scale && best.as_ref().is_none_or(|b| rate.abs() > b.1.abs()) {
            best = Some((h, rate));
        }
    }
    let (h, rate) = best?;
    let mut s = identity(nb);
    for i in 0..nb {
        for j in 0..nb {
            s[i * nb + j] += jump[i] * h[j] / rate;
        }
    }
    Some(Some(s))
}

fn identity(n: usize) -> Vec<f64> {
    let mut m = vec![0.0; n * n];
    for i in 0..n {
        m[i * n + i] = 1.0;
    }
    m
}

/// a b, both n × n row-major.
fn mul(a: &[f64], b: &[f64], n: usize) -> Vec<f64> {
    let mut c = vec![0.0; n * n];
    for i in 0..n {
        for k in 0..n {
            let aik = a[i * n + k];
            if aik != 0.0 {
                for j in 0..n {
                    c[i * n + j] += aik * b[k * n + j];
                }
            }
        }
    }
    c
}

impl Seg {
    /// ∫₀ᴸ y_f(τ) e^{−iωτ} dτ: closed form in the modal form, Gauss–Legendre on the probe
    /// cells (`step`) of the Taylor form.
    fn harmonic(&self, md: &Mode, f: Fx, len: f64, omega: f64, step: f64) -> c64 {
        let mu0 = c64::new(0.0, -omega);
        match (self, &md.repr) {
            (Seg::Modal { wh, nh, .. }, Repr::Modal { modal, yss, .. }) => {
                let (c0, c1) = self.particular(yss, f);
                let e0 = cexp(mu0 * len);
                let mut s = int_exp(mu0, len, e0) * c0 + int_tau_exp(mu0, len, e0) * c1;
                for (k, &i) in modal.half.iter().enumerate() {
                    // Re(w e^{λτ}) = (w e^{λτ} + w̄ e^{λ̄τ}) / 2.
                    let (lam, w) = (modal.lam[i], wh[f.0 * nh + k]);
                    let (m1, m2) = (lam + mu0, lam.conj() + mu0);
                    s += (w * int_exp(m1, len, cexp(m1 * len))
                        + w.conj() * int_exp(m2, len, cexp(m2 * len)))
                        * 0.5;
                }
                s
            }
            _ => {
                let panels = ((len / step).ceil() as usize).max(1);
                let h = len / panels as f64;
                let mut s = c64::new(0.0, 0.0);
                let mut p = 0usize;
                self.panel_values((md, f), (0.0, h, panels), &GAUSS_8.map(|g| g.0), |v, _| {
                    let a = p as f64 * h;
                    for (y, (x, w)) in v.iter().zip(GAUSS_8) {
                        s += cexp(mu0 * (a + x * h)) * (w * h * y);
                    }
                    p += 1;
                });
                s
            }
        }
    }

    /// Widens `[lo, hi]` by y_f over [0, L]: its ends and the zeros of y' between the
    /// probes (`step` apart), located by a safeguarded secant.
    fn extremes(&self, md: &Mode, f: Fx, len: f64, step: f64, lohi: &mut [f64; 2]) {
        let mut take = |y: f64| {
            lohi[0] = lohi[0].min(y);
            lohi[1] = lohi[1].max(y);
        };
        let (y0, d0) = self.eval(md, f, 0.0);
        take(y0);
        let panels = ((len / step).ceil() as usize).max(1);
        let h = len / panels as f64;
        let (mut ta, mut da) = (0.0, d0);
        let mut turns = vec![];
        let mut p = 0usize;
        self.panel_values((md, f), (0.0, h, panels), &[0.0], |_, (y, d)| {
            p += 1;
            let tb = if p == panels { len } else { p as f64 * h };
            take(y);
            if (da > 0.0 && d < 0.0) || (da < 0.0 && d > 0.0) {
                turns.push((ta, da, tb, d));
            }
            (ta, da) = (tb, d);
        });
        for (a, fa, b, fb) in turns {
            take(self.turn_value(md, f, (a, fa), (b, fb)));
        }
    }

    /// y_f at the zero of y' bracketed by (a, y'(a)) and (b, y'(b)): Illinois steps.
    fn turn_value(
        &self,
        md: &Mode,
        f: Fx,
        (mut a, mut fa): (f64, f64),
        (mut b, mut fb): (f64, f64),
    ) -> f64 {
        let mut best = self.eval(md, f, a).0;
        let mut side = 0i8;
        let width = b - a;
        let mut last = f64::NAN;
        for _ in 0..EXTREMUM_STEPS {
            let t = (a * fb - b * fa) / (fb - fa);
            let t = if t > a && t < b { t } else { 0.5 * (a + b) };
            let (y, d) = self.eval(md, f, t);
            best = y;
            // The value's error is quadratic in the instant's: a step below this fraction
            // of the probe interval leaves it far under rounding.
            if d == 0.0 || (t - last).abs() <= EXTREMUM_RESOLUTION * width {
                break;
            }
            last = t;
            if (d > 0.0) == (fa > 0.0) {
                (a, fa) = (t, d);
                if side == -1 {
                    fb *= 0.5;
                }
                side = -1;
            } else {
                (b, fb) = (t, d);
                if side == 1 {
                    fa *= 0.5;
                }
                side = 1;
            }
        }
        best
    }
}
