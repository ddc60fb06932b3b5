//! The probe grid of a segment: exponentials by recurrence in the modal form, cells of the
//! Taylor track otherwise.

use faer::c64;

use super::mode::{Mode, Repr};
use super::segment::Seg;
use crate::numerics::dot;
use crate::numerics::modal::cexp;

/// Marches a segment over the probe grid: by the recurrence e^{λ(τ+δ)} = e^{λτ} e^{λδ} in
/// the modal form (half spectrum), cell by cell along the Taylor track otherwise.
pub(super) enum Probe<'a> {
    Modal {
        e: Vec<c64>,
        step: &'a [c64],
        /// The probe's instant and step (a ramp segment's functionals have a term in τ).
        tau: f64,
        delta: f64,
        /// e^{Re λ τ} and its step factor, for the tail bounds.
        r: Vec<f64>,
        rstep: &'a [f64],
    },
    Taylor {
        tau: f64,
        delta: f64,
        /// The cell whose start the probe sits on, if it does (then no series is summed).
        cell: Option<usize>,
        /// State derivatives at the probe, reused from cell to cell.
        xd: Vec<f64>,
    },
}

impl<'a> Probe<'a> {
    pub(super) fn new(md: &'a Mode, delta: f64) -> Probe<'a> {
        match &md.repr {
            Repr::Modal { modal, steps, .. } => {
                let (step, rstep) = steps.get_or_init(|| {
                    let lam = modal.half.iter().map(|&i| modal.lam[i]);
                    (
                        lam.clone().map(|l| (l * delta).exp()).collect(),
                        lam.map(|l| (l.re * delta).exp()).collect(),
                    )
                });
                Probe::Modal {
                    e: vec![c64::new(1.0, 0.0); step.len()],
                    step,
                    tau: 0.0,
                    delta,
                    r: vec![1.0; step.len()],
                    rstep,
                }
            }
            Repr::Taylor { m, .. } => {
                let top = md.fdefs.iter().map(|f| f.order as usize).max().unwrap_or(0);
                Probe::Taylor {
                    tau: 0.0,
                    delta,
                    cell: Some(0),
                    xd: vec![0.0; (top + 1) * m],
                }
            }
        }
    }

    /// Advances by `count` probe steps (powers of the step factors by squaring).
    pub(super) fn steps(&mut self, count: u32) {
        match self {
            Probe::Modal {
                e,
                step,
                r,
                rstep,
                tau,
                delta,
            } => {
                *tau += count as f64 * *delta;
                for k in 0..e.len() {
                    let (mut base, mut rbase) = (step[k], rstep[k]);
                    let mut c = count;
                    while c > 0 {
                        if c & 1 == 1 {
                            e[k] *= base;
                            r[k] *= rbase;
                        }
                        c >>= 1;
                        if c > 0 {
                            base *= base;
                            rbase *= rbase;
                        }
                    }
                }
            }
            Probe::Taylor {
                tau, delta, cell, ..
            } => {
                *tau += count as f64 * *delta;
                *cell = cell.map(|k| k + count as usize);
            }
        }
    }

    pub(super) fn jump(&mut self, md: &Mode, to: f64) {
        match self {
            Probe::Modal { e, r, tau, .. } => {
                *tau = to;
                if let Repr::Modal { modal, .. } = &md.repr {
                    for (k, &i) in modal.half.iter().enumerate() {
                        let l = modal.lam[i];
                        e[k] = cexp(l * to);
                        r[k] = (l.re * to).exp();
                    }
                }
            }
            Probe::Taylor { tau, cell, .. } => {
                *tau = to;
                *cell = None;
            }
        }
    }

    /// e^{λ_k τ} over the half spectrum at the probe (modal form).
    pub(super) fn exps(self) -> Option<Vec<c64>> {
        match self {
            Probe::Modal { e, .. } => Some(e),
            Probe::Taylor { .. } => None,
        }
    }

    /// The decay factors e^{Re λ τ} at the probe (modal form).
    pub(super) fn decay(&self) -> Option<&[f64]> {
        match self {
            Probe::Modal { r, .. } => Some(r),
            Probe::Taylor { .. } => None,
        }
    }

    /// Values of the functionals marked in `need` (the others are left as they were).
    pub(super) fn values(&mut self, seg: &Seg, md: &Mode, need: &[bool], out: &mut [f64]) {
        match (self, seg, &md.repr) {
            (
                Probe::Modal { e, tau, .. },
                Seg::Modal { wh, nh, line, .. },
                Repr::Modal { yss, .. },
            ) => {
                let rows = wh.chunks_exact(*nh).zip(yss).zip(need);
                for (f, (o, ((w, y), &wanted))) in out.iter_mut().zip(rows).enumerate() {
                    if wanted {
                        let s: f64 = w
                            .iter()
                            .zip(e.iter())
                            .map(|(w, e)| w.re * e.re - w.im * e.im)
                            .sum();
                        *o = match line {
                            Some(l) => l.c0[f] + l.c1[f] * *tau + s,
                            None => y + s,
                        };
                    }
                }
            }
            (
                Probe::Taylor { tau, cell, xd, .. },
                Seg::Taylor { track },
                Repr::Taylor { arows, m, .. },
            ) => {
                let top = xd.len() / m - 1;
                match cell {
                    Some(k) => track.borrow_mut().derivs_at_cell(*k, top, xd),
                    None => track.borrow_mut().derivs(*tau, top, xd),
                }
                for f in 0..md.nf {
                    if need[f] {
                        let o = md.fdefs[f].order as usize;
                        out[f] = dot(&arows[f], &xd[o * m..(o + 1) * m]);
                    }
                }
            }
            _ => unreachable!("segment and mode forms agree"),
        }
    }
}
