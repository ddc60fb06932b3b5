//! Building a point's engine: its fixed modes from the network, the tracked functionals, the
//! probe step, and the sliding modes (built on first use) from the affine structure of the
//! state matrix in the damper value.

use faer::{c64, Mat};

use super::guards::{
    PROBES_PER_HALF_PERIOD, PROBES_PER_HORIZON, SLIDE_G_TOLERANCE, SLIDE_HOLD_TOLERANCE,
    SLIDE_RANK_ONE_TOLERANCE, UNSTABLE_GROWTH,
};
use super::job::{SimError, StepJob};
use super::law::{Piece, PwlLaw};
use super::mode::{
    fdef, FDef, Fx, Kind, Mode, ModeId, Repr, ACC, BASE, ON_OFF_SLOPES, SA, SB, SLIDES, TR, TY, VM,
    VM1, VP, VREL, ZS, ZS1,
};
use super::network::{affine, equilibrium, masses_blind, phase_model};
use super::phase::{Exo, Phase};
use super::strut::Cfg;
use super::strut::{airborne_tyre, strut_functionals};
use super::system::{Sim, SlideData};
use crate::comfort::WK_STATES;
use crate::control::{Law, Sensor};
use crate::model::{Layout, Param, PhysicsError, PointModel, Terminal, NODE_S, NODE_U};
use crate::numerics::dense::checked_solve;
use crate::numerics::dense::{dot, row_times};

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

/// What a (phase, region) tracks before its modes are built: the functionals, the events,
/// the law as it applies here and the rows of the network the march reads.
struct Tracked {
    nx: usize,
    zr_row: Vec<f64>,
    pos: Mat<f64>,
    pos_u: Vec<f64>,
    fdefs: Vec<FDef>,
    events: Vec<Fx>,
    law: Law,
    pwl: Option<PwlLaw>,
    strut_fns: super::strut::StrutFns,
    strut_events: Vec<Fx>,
    aw: Option<Fx>,
    loose: Option<(Vec<f64>, f64)>,
    dead_band: f64,
}

/// The tracked functionals of a (phase, region) on its network `pm` (damper values
/// `dampers`; `blind`: the masses do not see the damper): z_s, travel, tyre force, the
/// law's switching factors, the strut's planes and, with comfort, a_w.
fn tracked(
    job: &StepJob,
    phase: &Phase,
    cfg: Cfg,
    (pm, dampers, blind): (&PointModel, &[f64], bool),
    load: f64,
) -> Result<Tracked, SimError> {
    let v = &job.values;
    let h = phase.h;
    let nx = pm.modes[0].a.nrows();
    // z_r = h + zr_row · x: the exosystem's w₁ where the road moves.
    let mut zr_row = vec![0.0; nx];
    if phase.exo.states() > 0 {
        zr_row[nx - 2] = 1.0;
    }
    let pos = pm.modes[0].pos.clone();
    let pos_u = pm.modes[0].pos_u.clone();
    let prow = |node: usize| -> Vec<f64> { (0..nx).map(|j| pos[(node, j)]).collect() };
    let diff = |a: &[f64], b: &[f64]| -> Vec<f64> { a.iter().zip(b).map(|(x, y)| x - y).collect() };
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
    let kt_zu: Vec<f64> = zu
        .iter()
        .zip(&zr_row)
        .map(|(x, r)| (x - r) * tyre)
        .collect();
    let travel_c = (pos_u[NODE_S] - pos_u[NODE_U]) * h;
    let tyre_c = tyre * (pos_u[NODE_U] * h - h);
    let mut fdefs = base_functionals(
        (&zs, pos_u[NODE_S] * h),
        (&travel, travel_c),
        (&kt_zu, tyre_c),
        &vrel,
    );
    let dead_band = match job.law {
        Law::OnOff => v[Param::DeadBand.index()],
        _ => 0.0,
    };
    if dead_band > 0.0 {
        dead_band_functionals(&vrel, pm, dead_band, &mut fdefs)?;
    }
    link_slopes(&mut fdefs, &ON_OFF_SLOPES);
    if cfg.air {
        airborne_tyre(&mut fdefs, load);
    }
    let (law, pwl) = law_table(job, pm, dampers, blind, h);
    let mut events = match (law, &pwl) {
        (Law::Passive, None) => vec![],
        (_, Some(t)) => {
            let e = job.layout.controlled_damper().ok_or_else(|| {
                PhysicsError::Unsupported("the law needs a damper of value c".into())
            })?;
            let vd = match stroke(e)? {
                Rate::Of(disp) => velocity_row(pm, &disp, 0.0, h)?,
                Rate::Row(row, cst) => (row, cst),
            };
            pwl_functionals(t, pm, &vd, (dampers[0], dampers[1]), h, &mut fdefs)?
        }
        _ if dead_band > 0.0 => vec![ZS1, VP, VM],
        _ => vec![ZS1, VREL],
    };
    // The asymmetric damper's plane: its own stroke rate (as each mode has it: on a
    // node without inertia its sign does not depend on the damper's value).
    let stroke_rate = match job.layout.controlled_damper() {
        Some(e) if job.asymmetric() && !blind => Some(rate_functionals(&stroke(e)?)),
        _ => None,
    };
    let (strut_fns, strut_events) = strut_functionals(
        job,
        law == Law::OnOff,
        (&travel, travel_c),
        (&kt_zu, tyre_c - load),
        stroke_rate,
        &mut fdefs,
    );
    events.extend(&strut_events);
    let aw = job
        .comfort
        .then(|| comfort_functionals(nx - phase.exo.states(), law == Law::OnOff, &mut fdefs));
    Ok(Tracked {
        nx,
        zr_row,
        pos,
        pos_u,
        fdefs,
        events,
        law,
        pwl,
        strut_fns,
        strut_events,
        aw,
        loose,
        dead_band,
    })
}

impl Sim {
    #[cfg(test)]
    pub(super) fn new(job: &StepJob, phase: &Phase, cfg: Cfg) -> Result<Sim, SimError> {
        Sim::with_horizon(job, phase, cfg, job.duration)
    }

    /// The engine with its probe step set by `horizon` (at most `horizon`/500) instead of the
    /// job's duration: the period map runs one engine over runs of every length.
    pub(super) fn with_horizon(
        job: &StepJob,
        phase: &Phase,
        cfg: Cfg,
        horizon: f64,
    ) -> Result<Sim, SimError> {
        let v = &job.values;
        let h = phase.h;
        let load = job.layout.static_load(v);
        let (pm, dampers, blind) = phase_model(job, phase, cfg, load)?;
        let Tracked {
            nx,
            zr_row,
            pos,
            pos_u,
            fdefs,
            events,
            law,
            pwl,
            strut_fns,
            strut_events,
            aw,
            loose,
            dead_band,
        } = tracked(job, phase, cfg, (&pm, &dampers, blind), load)?;
        let rest = match phase.exo {
            Exo::Ramp => Rest::Moving,
            _ if cfg.air => Rest::Free,
            _ => Rest::Static,
        };
        let modes = fixed_modes(&pm, &dampers, &fdefs, &events, h, rest)?;
        let node_b = job.layout.node_index("b");
        let mut sim = Sim {
            nx,
            fdefs,
            modes,
            h,
            duration: job.duration,
            law,
            c_min: dampers[0],
            pos,
            pos_u,
            node_b,
            slide: None,
            pwl: None,
            excess: vec![],
            zr_row,
            scale: job.height.abs(),
            delay: match law {
                Law::OnOff => v[Param::Delay.index()],
                _ => 0.0,
            },
            delta: 0.0,
            dead_band: dead_band > 0.0,
            loose_stroke: loose.map(|(row, u)| (row, u * h)),
            b_has_pos: match node_b {
                Some(b) => pm.modes[0].has_pos[b],
                None => true,
            },
            b_vel: node_b
                .filter(|&b| !pm.modes[0].has_pos[b] && pm.reduction.inertial.contains(&b))
                .map(|b| (0..nx).map(|j| pm.modes[0].vel[(b, j)]).collect()),
            cfg,
            strut_fns,
            strut_events,
            ramp: rest == Rest::Moving,
            squares: [ACC, TY, TR].into_iter().chain(aw).collect(),
            stations: Default::default(),
        };
        if law == Law::OnOff {
            sim.modes.resize_with(2 + SLIDES.len(), || None);
            sim.slide = sim.slide_data(&job.layout);
        }
        if let Some(t) = pwl {
            sim.slide = sim.slide_data(&job.layout);
            sim.target_modes(&t, &events)?;
            sim.pwl = Some(t);
        }
        let skip: Vec<c64> = match job.comfort {
            true => crate::comfort::Wk::new().poles(),
            false => vec![],
        };
        sim.delta = probe_step(&sim.modes, horizon, &skip);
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

    /// The continuous law's target modes (index 2 + k): the c_min mode plus the target
    /// force's excess over c_min v_d along the damper direction e, `x' = A_min x + g +
    /// e (F(x) − c_min v_d(x))`.
    fn target_modes(&mut self, t: &PwlLaw, events: &[Fx]) -> Result<(), SimError> {
        if self.slide.is_none() {
            return Err(PhysicsError::Unsupported(
                "a continuous law needs the controlled damper between nodes with inertia".into(),
            )
            .into());
        }
        let n = self.nx;
        let mut out = vec![];
        self.excess = (0..t.target_count())
            .map(|k| self.target_excess(t, events, k))
            .collect::<Result<_, _>>()?;
        for (k, (p, pc)) in self.excess.iter().enumerate() {
            let pc = *pc;
            let sd = self.slide.as_ref().expect("checked above");
            let m0 = self.mode(ModeId::MIN);
            let a = Mat::from_fn(n, n, |i, j| m0.a[(i, j)] + sd.e[i] * p[j]);
            let g: Vec<f64> = (0..n).map(|i| m0.g[i] + sd.e[i] * pc).collect();
            // At rest the velocities vanish, so φ = 0: the c_min mode's equilibrium, unless
            // the target's own system says otherwise.
            // On a ramp there is none (the road moves): the modal form of the network block
            // takes the moving particular solution instead.
            let xss = if self.ramp {
                vec![f64::NAN; n]
            } else {
                equilibrium(&a, &g).unwrap_or_else(|_| m0.xss.clone())
            };
            out.push(Mode::new(
                a,
                g,
                xss,
                Kind::Target(k),
                self.fdefs.clone(),
                self.c_min,
                events.to_vec(),
                self.ramp,
            ));
        }
        debug_assert_eq!(Piece::Target(0).mode(), ModeId(self.modes.len()));
        self.modes.extend(out.into_iter().map(Some));
        Ok(())
    }

    /// Target k's excess force over c_min v_d as a row over the state: u₁ = F − c_min v_d
    /// for the band laws (their target rows sit after v_d, and z_s', z_u' for hybrid);
    /// −a₀/κ for ADD, with κ = ∂z_s''/∂F, which must be negative (a damper on the sprung
    /// mass) for the law to have a continuous field.
    fn target_excess(
        &self,
        t: &PwlLaw,
        events: &[Fx],
        k: usize,
    ) -> Result<(Vec<f64>, f64), SimError> {
        if !t.add {
            let u1 = &self.fdefs[events[t.first_band()].after(2 * k)];
            return Ok((u1.row.to_vec(), u1.cst));
        }
        let sd = self
            .slide
            .as_ref()
            .expect("targets imply the damper direction");
        let vs_row = row_times(&self.fdefs[ZS1].row, &self.mode(ModeId::MIN).a);
        let kappa = dot(&vs_row, &sd.e);
        let scale =
            vs_row.iter().map(|x| x.abs()).sum::<f64>() * sd.e.iter().map(|x| x.abs()).sum::<f64>();
        if kappa.is_nan() || kappa >= -SLIDE_HOLD_TOLERANCE * scale {
            return Err(SimError::Continuous(
                "an acceleration-driven law whose damper does not act on the sprung mass",
            ));
        }
        let a0 = &self.fdefs[events[1]];
        Ok((a0.row.iter().map(|v| -v / kappa).collect(), -a0.cst / kappa))
    }

    /// A velocity factor as `hᵀx + h_c` over the state: the rate of a position row under the
    /// c_min mode (order 1), or a velocity row with its offset (order 0).
    fn factor_row(&self, f: Fx) -> (Vec<f64>, f64) {
        let (fd, m0) = (&self.fdefs[f], self.mode(ModeId::MIN));
        if fd.order == 1 {
            (row_times(&fd.row, &m0.a), dot(&fd.row, &m0.g))
        } else {
            (fd.row.to_vec(), fd.cst)
        }
    }

    /// Whether the factor `f` (a velocity: order 1 of a position row, or a velocity row)
    /// is the controlled damper's stroke rate itself, up to a scale.
    pub(super) fn is_stroke(&self, f: Fx) -> bool {
        let Some(sd) = &self.slide else {
            return false;
        };
        let (h, hc) = self.factor_row(f);
        let dd = dot(&sd.d_row, &sd.d_row);
        let lam = dot(&h, &sd.d_row) / dd;
        let size = h.iter().map(|v| v.abs()).fold(hc.abs(), f64::max);
        let off = h
            .iter()
            .zip(&sd.d_row)
            .map(|(a, b)| (a - lam * b).abs())
            .fold((hc - lam * sd.d_c).abs(), f64::max);
        lam != 0.0 && off <= SLIDE_RANK_ONE_TOLERANCE * size
    }

    pub(super) fn mode(&self, m: ModeId) -> &Mode {
        self.modes[m.0].as_ref().expect("mode built before use")
    }

    /// Index of the sliding mode on `factor` that `other` ends, building it on first use.
    pub(super) fn slide_mode(&mut self, factor: Fx, other: Fx) -> Result<ModeId, SimError> {
        // With a dead band, sliding on z_s' = 0 outside the band ends at its upper edge
        // (VP) or lower edge (VM); the slot of (ZS1, VREL) serves (ZS1, VP).
        let key = if (factor, other) == (ZS1, VP) {
            (ZS1, VREL)
        } else {
            (factor, other)
        };
        let idx = ModeId::built(
            SLIDES
                .iter()
                .position(|&k| k == key)
                .expect("a listed sliding mode"),
        );
        if self.modes[idx.0].is_some() {
            return Ok(idx);
        }
        let sd = self.slide.as_ref().ok_or_else(|| {
            PhysicsError::Unsupported(
                "sliding mode needs the controlled damper between nodes with inertia".into(),
            )
        })?;
        let m0 = self.mode(ModeId::MIN);
        let n = self.nx;
        let a0 = &m0.a;
        let g0 = &m0.g;
        // The held factor as hᵀx + h_c: a velocity (order 1 of a position row), or a
        // velocity row with its offset (the dead band's edges).
        let (h_row, h_c) = self.factor_row(factor);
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
        // Equilibrium on the surface: x_ss,min + β A_min⁻¹ e (none off the road, where the
        // masses are free: the mode then takes the Taylor form).
        let xs0 = &m0.xss;
        let xss: Vec<f64> = if m0.xss_valid {
            let ae = checked_solve(a0, &sd.e).ok_or(PhysicsError::NoEquilibrium)?;
            let hae = dot(&h_row, &ae);
            let beta = if hae.abs() > 0.0 {
                -(dot(&h_row, xs0) + h_c) / hae
            } else {
                0.0
            };
            (0..n).map(|i| xs0[i] + beta * ae[i]).collect()
        } else {
            xs0.clone()
        };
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
            fdefs.push(fdef(row, cst, order));
        }
        // The dead band's edges (or their placeholders) and the strut's functionals.
        if self.fdefs.len() > VP.0 {
            fdefs.extend_from_slice(&self.fdefs[VP.0..]);
        }
        link_slopes(&mut fdefs, &ON_OFF_SLOPES);
        let c_min = self.c_min;
        let mode = Mode::new(
            a_sl,
            g_sl,
            xss,
            Kind::Slide { factor, other },
            fdefs,
            c_min,
            [other, SA, SB]
                .into_iter()
                .chain(self.strut_events.iter().copied())
                .collect(),
            self.ramp,
        );
        self.modes[idx.0] = Some(mode);
        Ok(idx)
    }
}

/// The law the point runs and its table: a continuous law with a closed band is the
/// passive damper at c_min, and so is one whose damper carries no force to the masses (the
/// seed's branch at b = 0); so is every law on a blind point.
fn law_table(
    job: &StepJob,
    pm: &PointModel,
    dampers: &[f64],
    blind: bool,
    h: f64,
) -> (Law, Option<PwlLaw>) {
    let blind_branch = blind || (dampers.len() == 2 && masses_blind(pm, h));
    let closed =
        dampers.len() == 2 && (dampers[1] <= dampers[0] || (job.law.continuous() && blind_branch));
    let pwl = PwlLaw::of(job.law, &job.values).filter(|_| !closed);
    let law = if blind || (closed && job.law.continuous()) {
        Law::Passive
    } else {
        job.law
    };
    (law, pwl)
}

/// The functionals every mode tracks, in the order of [`ZS`]..[`VREL1`]: z_s and its first
/// three rates, the travel and the tyre deflection force with theirs, and the switching
/// velocity with its slope; each position row comes with its constant.
fn base_functionals(
    (zs, zs_c): (&[f64], f64),
    (travel, travel_c): (&[f64], f64),
    (tyre, tyre_c): (&[f64], f64),
    vrel: &Rate,
) -> Vec<FDef> {
    let mut fdefs = vec![
        fdef(zs, zs_c, 0),
        fdef(zs, 0.0, 1),
        fdef(zs, 0.0, 2),
        fdef(zs, 0.0, 3),
        fdef(travel, travel_c, 0),
        fdef(travel, 0.0, 1),
        fdef(tyre, tyre_c, 0),
        fdef(tyre, 0.0, 1),
    ];
    fdefs.extend(rate_functionals(vrel));
    fdefs
}

/// A velocity as an event factor and its slope: the rate of a position row (orders 1 and
/// 2), or a velocity row with its offset (orders 0 and 1).
fn rate_functionals(rate: &Rate) -> [FDef; 2] {
    match rate {
        Rate::Of(row) => [fdef(row, 0.0, 1), fdef(row, 0.0, 2)],
        Rate::Row(row, cst) => [fdef(row, *cst, 0), fdef(row, 0.0, 1)],
    }
}

/// Points each listed event factor at its slope functional, where both exist.
fn link_slopes(fdefs: &mut [FDef], pairs: &[(Fx, Fx)]) {
    for &(f, d) in pairs {
        if f.0 < fdefs.len() && d.0 < fdefs.len() {
            fdefs[f].slope = Some(d);
        }
    }
}

/// The rate of a position row (a difference of node positions) as a row of the state and
/// its road term, which must be the same in every mode (the nodes have inertia).
fn velocity_row(
    pm: &PointModel,
    disp: &[f64],
    u: f64,
    h: f64,
) -> Result<(Vec<f64>, f64), SimError> {
    let rate = |m: usize| {
        (
            row_times(disp, &pm.modes[m].a),
            dot(disp, &affine(pm, m, h)),
        )
    };
    let first = rate(0);
    if (1..pm.modes.len()).any(|m| rate(m) != first) {
        return Err(PhysicsError::Unsupported(
            "a velocity the law reads depends on the damper value here (a node without inertia); the exact path cannot switch on it".into(),
        )
        .into());
    }
    Ok((first.0, first.1 + u))
}

/// The switching functionals of a continuous law (v_d; z_s' and z_u' for hybrid; u₁, u₂ per
/// target) as velocity rows, their slopes after them; returns the events (the values).
fn pwl_functionals(
    t: &PwlLaw,
    pm: &PointModel,
    vd: &(Vec<f64>, f64),
    (c_min, c_max): (f64, f64),
    h: f64,
    fdefs: &mut Vec<FDef>,
) -> Result<Vec<Fx>, SimError> {
    let nx = pm.modes[0].a.nrows();
    let pos = &pm.modes[0].pos;
    let prow = |node: usize| -> Vec<f64> { (0..nx).map(|j| pos[(node, j)]).collect() };
    let vs = velocity_row(pm, &prow(NODE_S), 0.0, h)?;
    let vu = velocity_row(pm, &prow(NODE_U), 0.0, h)?;
    let comb = |ws: f64, wu: f64, wd: f64| -> (Vec<f64>, f64) {
        let row = (0..nx)
            .map(|j| ws * vs.0[j] + wu * vu.0[j] + wd * vd.0[j])
            .collect();
        (row, ws * vs.1 + wu * vu.1 + wd * vd.1)
    };
    let mut rows = vec![vd.clone()];
    if t.add {
        // a₀, a₁: z_s'' the state would have at c_min and at c_max (plus ω z_s' for
        // mixed SH–ADD).
        let acc = |m: usize| {
            let row = row_times(&vs.0, &pm.modes[m].a);
            (
                row.iter()
                    .zip(&vs.0)
                    .map(|(a, b)| a + t.omega * b)
                    .collect(),
                dot(&vs.0, &affine(pm, m, h)) + t.omega * vs.1,
            )
        };
        rows.push(acc(0));
        rows.push(acc(1));
    }
    if t.terms {
        rows.push(vs.clone());
        rows.push(vu.clone());
    }
    for tg in &t.targets {
        rows.push(comb(tg.ws, tg.wu, -c_min));
        rows.push(comb(tg.ws, tg.wu, -c_max));
    }
    let first = fdefs.len();
    let nl = rows.len();
    for (row, cst) in &rows {
        fdefs.push(fdef(row, *cst, 0));
    }
    for (k, (row, _)) in rows.iter().enumerate() {
        fdefs.push(fdef(row, 0.0, 1));
        fdefs[first + k].slope = Some(Fx(first + nl + k));
    }
    Ok((first..first + nl).map(Fx).collect())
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
    let zero = vec![0.0; pm.modes[0].a.nrows()];
    for _ in BASE..VP.0 {
        fdefs.push(fdef(&zero, 0.0, 0));
    }
    fdefs.push(fdef(&vel, -dead_band, 0));
    fdefs.push(fdef(&vel, dead_band, 0));
    fdefs.push(fdef(&vel, 0.0, 1));
    fdefs.push(fdef(&vel, 0.0, 1));
    Ok(())
}

/// The Wk-weighted body acceleration `a_w = c · x_w` over the filter's states (the last
/// before the exosystem's, which end at `end`) and its rate, after every other functional
/// (the on-off law's placeholders first, as for the strut's). Returns a_w's index.
fn comfort_functionals(end: usize, on_off: bool, fdefs: &mut Vec<FDef>) -> Fx {
    let nx = fdefs[ZS].row.len();
    if on_off {
        let zero = vec![0.0; nx];
        while fdefs.len() <= VM1.0 {
            fdefs.push(fdef(&zero, 0.0, 0));
        }
    }
    let c = crate::comfort::Wk::new().states().c;
    let mut row = vec![0.0; nx];
    row[end - WK_STATES..end].copy_from_slice(&c);
    let at = Fx(fdefs.len());
    let mut aw = fdef(&row, 0.0, 0);
    aw.slope = Some(at.after(1));
    fdefs.push(aw);
    fdefs.push(fdef(&row, 0.0, 1));
    at
}

/// The fixed modes of a point, one per damper value, each with the point's functionals;
/// an unstable one (a mode that grows) fails the point.
fn fixed_modes(
    pm: &PointModel,
    dampers: &[f64],
    fdefs: &[FDef],
    events: &[Fx],
    h: f64,
    rest: Rest,
) -> Result<Vec<Option<Mode>>, SimError> {
    let mut modes = vec![];
    for (k, (ss, &c)) in pm.modes.iter().zip(dampers).enumerate() {
        let gh = affine(pm, k, h);
        // Without an equilibrium a mode takes the Taylor form, which needs none (NaN marks
        // it so for every mode built from this one).
        let xss = match rest {
            Rest::Moving => vec![f64::NAN; gh.len()],
            Rest::Free => equilibrium(&ss.a, &gh).unwrap_or_else(|_| vec![f64::NAN; gh.len()]),
            Rest::Static => equilibrium(&ss.a, &gh)?,
        };
        let mode = Mode::new(
            ss.a.clone(),
            gh,
            xss,
            Kind::Fixed,
            fdefs.to_vec(),
            c,
            events.to_vec(),
            rest == Rest::Moving,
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

/// Whether a phase's fixed modes have an equilibrium to rest at.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Rest {
    /// The network on the road at a fixed level: it has one.
    Static,
    /// The masses off the road: free, so none (the search may still find one, at a stop).
    Free,
    /// A linear piece of the road (the ramp exosystem): none, its level moves.
    Moving,
}

/// The probe step of a point: π/(8 ω_max) over its fixed modes, at most T/500. The poles
/// in `skip` (the Wk filter's, whose states only the closed-form integrals read) do not
/// count: no probed functional has weight on them.
fn probe_step(modes: &[Option<Mode>], duration: f64, skip: &[c64]) -> f64 {
    let omega = modes
        .iter()
        .flatten()
        .map(|m| m.omega_max(skip))
        .fold(0.0, f64::max);
    let mut delta = duration / PROBES_PER_HORIZON;
    if omega > 0.0 {
        delta = delta.min(std::f64::consts::PI / (PROBES_PER_HALF_PERIOD * omega));
    }
    delta
}
