//! Building a point's engine: its fixed modes from the network, the tracked functionals, the
//! probe step, and the sliding modes (built on first use) from the affine structure of the
//! state matrix in the damper value.

use faer::Mat;

use super::mode::*;
use super::{
    Sim, SlideData, PROBES_PER_HALF_PERIOD, PROBES_PER_HORIZON, SLIDES, SLIDE_G_TOLERANCE,
    SLIDE_HOLD_TOLERANCE, SLIDE_RANK_ONE_TOLERANCE, UNSTABLE_GROWTH,
};
use crate::control::{Law, Sensor};
use crate::model::{Layout, Param, PhysicsError, PointModel, Terminal, NODE_S, NODE_U};
use crate::numerics::dense::checked_solve;
use crate::numerics::dense::{dot, row_times};
use crate::step::{SimError, StepJob};

/// A relative velocity: the rate of a position row (`Of`), or a velocity row of the state
/// with its constant (`Row`, where a terminal has no position).
enum Rate {
    Of(Vec<f64>),
    Row(Vec<f64>, f64),
}

fn terminal_row(pos: &Mat<f64>, nx: usize, from: Terminal, to: Terminal) -> Vec<f64> {
    let r = |t: Terminal| -> Vec<f64> {
        match t {
            Terminal::Node(i) => (0..nx).map(|j| pos[(i, j)]).collect(),
            Terminal::Road => vec![0.0; nx],
        }
    };
    r(from).iter().zip(r(to)).map(|(a, b)| a - b).collect()
}

fn equilibrium(a: &Mat<f64>, g: &[f64]) -> Result<Vec<f64>, SimError> {
    let x = checked_solve(a, g).ok_or(PhysicsError::NoEquilibrium)?;
    Ok(x.into_iter().map(|v| -v).collect())
}

impl Sim {
    pub(super) fn new(job: &StepJob) -> Result<Sim, SimError> {
        let v = &job.values;
        let dampers = match job.law {
            Law::Passive => vec![v[Param::C.index()]],
            _ => vec![v[Param::CMin.index()], v[Param::CMax.index()]],
        };
        let pm = PointModel::new(&job.layout, v, &dampers)?;
        let nx = pm.reduction.state_len();
        let h = job.height;
        let pos = pm.modes[0].pos.clone();
        let pos_u = pm.modes[0].pos_u.clone();
        let prow = |node: usize| -> Vec<f64> { (0..nx).map(|j| pos[(node, j)]).collect() };
        let diff =
            |a: &[f64], b: &[f64]| -> Vec<f64> { a.iter().zip(b).map(|(x, y)| x - y).collect() };
        let zs = prow(NODE_S);
        let zu = prow(NODE_U);
        let tyre = job.layout.tyre_stiffness(v);
        let travel = diff(&zs, &zu);
        // The switching velocity: the rate of a position row, or, where a terminal is a
        // loose node (no position), a velocity row of the state (order 0, with its road
        // term) — the same in every mode, or the point cannot switch on it.
        // The controlled damper's stroke rate as a velocity row, where a terminal is loose.
        let loose = job
            .layout
            .controlled_damper()
            .and_then(|e| pm.modes[0].loose_stroke(e));
        let stroke = |e: &crate::model::Element| -> Result<Rate, SimError> {
            let Some((row, u)) = loose.clone() else {
                return Ok(Rate::Of(terminal_row(&pos, nx, e.from, e.to)));
            };
            let same = pm
                .modes
                .iter()
                .all(|m| m.relative_velocity(e.from, e.to) == (row.clone(), u));
            if !same {
                return Err(PhysicsError::Unsupported(
                    "the damper's stroke rate depends on the damper value here (a loose node without inertance); it cannot be switched on".into(),
                )
                .into());
            }
            Ok(Rate::Row(row, u * h))
        };
        let vrel = match (job.sensor, job.layout.controlled_damper()) {
            (Sensor::Damper, Some(e)) if job.law != Law::Passive => stroke(e)?,
            _ => Rate::Of(travel.clone()),
        };
        let kt_zu: Vec<f64> = zu.iter().map(|x| x * tyre).collect();
        let f = fdef;
        let mut fdefs = vec![
            f(&zs, pos_u[NODE_S] * h, 0),
            f(&zs, 0.0, 1),
            f(&zs, 0.0, 2),
            f(&zs, 0.0, 3),
            f(&travel, (pos_u[NODE_S] - pos_u[NODE_U]) * h, 0),
            f(&travel, 0.0, 1),
            f(&kt_zu, tyre * (pos_u[NODE_U] * h - h), 0),
            f(&kt_zu, 0.0, 1),
        ];
        match &vrel {
            Rate::Of(row) => {
                fdefs.push(f(row, 0.0, 1));
                fdefs.push(f(row, 0.0, 2));
            }
            Rate::Row(row, cst) => {
                fdefs.push(f(row, *cst, 0));
                fdefs.push(f(row, 0.0, 1));
            }
        }
        let dead_band = match job.law {
            Law::OnOff => v[Param::DeadBand.index()],
            _ => 0.0,
        };
        if dead_band > 0.0 {
            dead_band_functionals(&vrel, &pm, dead_band, &mut fdefs)?;
        }
        let events = match job.law {
            Law::Passive => vec![],
            _ if dead_band > 0.0 => vec![ZS1, VP, VM],
            _ => vec![ZS1, VREL],
        };
        let modes = fixed_modes(&pm, &dampers, &fdefs, &events, h)?;
        let node_b = job.layout.node_index("b");
        let delta = probe_step(&modes, job.duration);
        let mut sim = Sim {
            nx,
            fdefs,
            modes,
            h,
            duration: job.duration,
            law: job.law,
            c_min: dampers[0],
            pos,
            pos_u,
            node_b,
            slide: None,
            kt: tyre,
            delta,
            dead_band: dead_band > 0.0,
            loose_stroke: loose.map(|(row, u)| (row, u * h)),
            b_has_pos: match node_b {
                Some(b) => pm.modes[0].has_pos[b],
                None => true,
            },
            b_vel: node_b
                .filter(|&b| !pm.modes[0].has_pos[b] && pm.reduction.inertial.contains(&b))
                .map(|b| (0..nx).map(|j| pm.modes[0].vel[(b, j)]).collect()),
        };
        sim.modes.resize_with(2 + SLIDES.len(), || None);
        if job.law == Law::OnOff {
            sim.slide = sim.slide_data(&job.layout);
        }
        Ok(sim)
    }

    /// The affine structure `A_max − A_min = Δc e dᵀ`, when the controlled damper acts
    /// between nodes with inertia (otherwise sliding is not supported).
    pub(super) fn slide_data(&self, layout: &Layout) -> Option<SlideData> {
        let (m0, m1) = (self.modes[0].as_ref()?, self.modes[1].as_ref()?);
        let dc = m1.c_fixed - m0.c_fixed;
        let e_el = layout.controlled_damper()?;
        if dc <= 0.0 {
            return None;
        }
        let (d_row, d_c) = match &self.loose_stroke {
            // A loose terminal: the stroke rate is a row of the state (same in both modes).
            Some((row, c)) => (row.clone(), *c),
            None => {
                let disp = terminal_row(&self.pos, self.nx, e_el.from, e_el.to);
                (row_times(&disp, &m0.a), dot(&disp, &m0.g))
            }
        };
        let n = self.nx;
        let dd = dot(&d_row, &d_row);
        if dd == 0.0 {
            return None;
        }
        let da = Mat::from_fn(n, n, |i, j| m1.a[(i, j)] - m0.a[(i, j)]);
        let e: Vec<f64> = (0..n)
            .map(|i| (0..n).map(|j| da[(i, j)] * d_row[j]).sum::<f64>() / (dc * dd))
            .collect();
        let mut resid: f64 = 0.0;
        let mut norm: f64 = 0.0;
        for i in 0..n {
            for j in 0..n {
                resid = resid.max((da[(i, j)] - dc * e[i] * d_row[j]).abs());
                norm = norm.max(da[(i, j)].abs());
            }
        }
        let dg: f64 = (0..n)
            .map(|i| (m1.g[i] - m0.g[i]).abs())
            .fold(0.0, f64::max);
        (resid <= SLIDE_RANK_ONE_TOLERANCE * norm && dg <= SLIDE_G_TOLERANCE * (1.0 + norm))
            .then_some(SlideData { e, d_row, d_c, dc })
    }

    pub(super) fn mode(&self, m: usize) -> &Mode {
        self.modes[m].as_ref().expect("mode built before use")
    }

    /// Index of the sliding mode on `factor` that `other` ends, building it on first use.
    pub(super) fn slide_mode(&mut self, factor: usize, other: usize) -> Result<usize, SimError> {
        // With a dead band, sliding on z_s' = 0 outside the band ends at its upper edge
        // (VP) or lower edge (VM); the slot of (ZS1, VREL) serves (ZS1, VP).
        let key = if (factor, other) == (ZS1, VP) {
            (ZS1, VREL)
        } else {
            (factor, other)
        };
        let idx = 2 + SLIDES
            .iter()
            .position(|&k| k == key)
            .expect("a listed sliding mode");
        if self.modes[idx].is_some() {
            return Ok(idx);
        }
        let sd = self.slide.as_ref().ok_or_else(|| {
            PhysicsError::Unsupported(
                "sliding mode needs the controlled damper between nodes with inertia".into(),
            )
        })?;
        let m0 = self.mode(0);
        let n = self.nx;
        let a0 = &m0.a;
        let g0 = &m0.g;
        // The held factor as hᵀx + h_c: a velocity (order 1 of a position row), or a
        // velocity row with its offset (the dead band's edges).
        let fd = &self.fdefs[factor];
        let (h_row, h_c) = if fd.order == 1 {
            (row_times(&fd.row, a0), dot(&fd.row, g0))
        } else {
            (fd.row.to_vec(), fd.cst)
        };
        let he = dot(&h_row, &sd.e);
        let ha = row_times(&h_row, a0);
        let scale =
            h_row.iter().map(|x| x.abs()).sum::<f64>() * sd.e.iter().map(|x| x.abs()).sum::<f64>();
        if he.abs() <= SLIDE_HOLD_TOLERANCE * scale {
            return Err(PhysicsError::Unsupported(
                "the damper cannot hold the switching surface".into(),
            )
            .into());
        }
        // P = I − e hᵀ/(hᵀe). On the surface the frozen displacement (z_s, or the travel)
        // and its held velocity form a Jordan block at 0; the term −σ q (hᵀx + h_c), zero on
        // the surface, turns the held velocity into a decaying mode (σ) so the modal form
        // stays diagonalisable, and pulls rounding drift back onto the surface.
        let sigma = 1.618_033_988_75 * m0.omega_scale();
        let hh = dot(&h_row, &h_row);
        let q: Vec<f64> = h_row.iter().map(|x| x / hh).collect();
        let a_sl = Mat::from_fn(n, n, |i, j| {
            a0[(i, j)] - sd.e[i] * ha[j] / he - sigma * q[i] * h_row[j]
        });
        let hg = dot(&h_row, g0);
        let g_sl: Vec<f64> = (0..n)
            .map(|i| g0[i] - sd.e[i] * hg / he - sigma * q[i] * h_c)
            .collect();
        // Equilibrium on the surface: x_ss,min + β A_min⁻¹ e.
        let xs0 = &m0.xss;
        let ae = checked_solve(a0, &sd.e).ok_or(PhysicsError::NoEquilibrium)?;
        let hae = dot(&h_row, &ae);
        let beta = if hae.abs() > 0.0 {
            -(dot(&h_row, xs0) + h_c) / hae
        } else {
            0.0
        };
        let xss: Vec<f64> = (0..n).map(|i| xs0[i] + beta * ae[i]).collect();
        let mut fdefs = self.fdefs[..BASE].to_vec();
        // φ(x) = −hᵀ(A_min x + g)/(hᵀe); SB = φ − Δc (dᵀx + d_c).
        let phi_row: Vec<f64> = ha.iter().map(|x| -x / he).collect();
        let phi_c = -hg / he;
        let sb_row: Vec<f64> = phi_row
            .iter()
            .zip(&sd.d_row)
            .map(|(p, d)| p - sd.dc * d)
            .collect();
        let sb_c = phi_c - sd.dc * sd.d_c;
        for (row, cst, order) in [
            (&phi_row, phi_c, 0),
            (&sb_row, sb_c, 0),
            (&phi_row, 0.0, 1),
            (&sb_row, 0.0, 1),
        ] {
            fdefs.push(FDef {
                row: row.as_slice().into(),
                cst,
                order,
            });
        }
        if self.dead_band {
            fdefs.extend_from_slice(&self.fdefs[VP..]);
        }
        let c_min = self.c_min;
        let mode = Mode::new(
            a_sl,
            g_sl,
            xss,
            Kind::Slide { factor, other },
            fdefs,
            c_min,
            vec![other, SA, SB],
        );
        self.modes[idx] = Some(mode);
        Ok(idx)
    }
}

/// A functional `row · x^(order) (+ cst when order = 0)`.
fn fdef(row: &[f64], cst: f64, order: u32) -> FDef {
    FDef {
        row: row.into(),
        cst,
        order,
    }
}

/// The on-off law's dead band v₀: the band's edges v_rel ∓ v₀ and their rates, after zero
/// placeholders for the sliding modes' own functionals (SA..SB1).
fn dead_band_functionals(
    vrel: &Rate,
    pm: &PointModel,
    dead_band: f64,
    fdefs: &mut Vec<FDef>,
) -> Result<(), SimError> {
    // The band's edges are surfaces of the relative velocity itself, so it must be
    // a state row the same in both modes (the sensor's nodes with inertia).
    let (vel, same) = match &vrel {
        Rate::Of(row) => {
            let vel = row_times(row, &pm.modes[0].a);
            let same = pm
                .modes
                .iter()
                .all(|m| row_times(row, &m.a) == vel && dot(row, &m.g) == 0.0);
            (vel, same)
        }
        Rate::Row(row, cst) => (row.clone(), *cst == 0.0),
    };
    if !same {
        return Err(PhysicsError::Unsupported(
                "model.dead_band needs the sensor's relative velocity as a state (its nodes with inertia); set dead_band = 0 here"
                    .into(),
            )
            .into());
    }
    let zero = vec![0.0; pm.reduction.state_len()];
    for _ in BASE..VP {
        fdefs.push(fdef(&zero, 0.0, 0));
    }
    fdefs.push(fdef(&vel, -dead_band, 0));
    fdefs.push(fdef(&vel, dead_band, 0));
    fdefs.push(fdef(&vel, 0.0, 1));
    fdefs.push(fdef(&vel, 0.0, 1));
    Ok(())
}

/// The fixed modes of a point, one per damper value, each with the point's functionals;
/// an unstable one (a mode that grows) fails the point.
fn fixed_modes(
    pm: &PointModel,
    dampers: &[f64],
    fdefs: &[FDef],
    events: &[usize],
    h: f64,
) -> Result<Vec<Option<Mode>>, SimError> {
    let mut modes = vec![];
    for (ss, &c) in pm.modes.iter().zip(dampers) {
        let gh: Vec<f64> = ss.g.iter().map(|x| x * h).collect();
        let xss = equilibrium(&ss.a, &gh)?;
        let mode = Mode::new(
            ss.a.clone(),
            gh,
            xss,
            Kind::Fixed,
            fdefs.to_vec(),
            c,
            events.to_vec(),
        );
        if let Repr::Modal { modal, .. } = &mode.repr {
            let grow = modal.max_growth();
            let scale = modal.lam.iter().map(|l| l.norm()).fold(0.0, f64::max);
            if grow > UNSTABLE_GROWTH * scale.max(1.0) {
                return Err(SimError::Unstable(grow));
            }
        }
        modes.push(Some(mode));
    }
    Ok(modes)
}

/// The probe step of a point: π/(8 ω_max) over its fixed modes, at most T/500.
fn probe_step(modes: &[Option<Mode>], duration: f64) -> f64 {
    let omega = modes
        .iter()
        .flatten()
        .map(|m| m.omega_max())
        .fold(0.0, f64::max);
    let mut delta = duration / PROBES_PER_HORIZON;
    if omega > 0.0 {
        delta = delta.min(std::f64::consts::PI / (PROBES_PER_HALF_PERIOD * omega));
    }
    delta
}
