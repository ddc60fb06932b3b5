//! Exact time-domain step responses of piecewise-linear suspensions.
//!
//! Every damping mode (the passive damper, c_min, c_max, and Filippov sliding on either factor
//! of the on-off law) is an affine LTI system `x' = A x + g`, solved in closed form through its
//! modal decomposition. Each segment is probed on a step of π/(8 ω_max) (ω_max the fastest
//! oscillation of the point's modes); sign changes of the switching factors, of the
//! derivatives of the metrics and of the settling band are refined by safeguarded Newton on the
//! analytic expressions, so switch instants and peaks are located to a few ulps of time.
//!
//! Sliding: with the controlled damper between two nodes with inertia, the state matrix is
//! affine in c (`A(c) = A_min + (c − c_min) e dᵀ`). While a factor `f = hᵀx` is held at zero
//! the extra damper force φ that keeps `hᵀx' = 0` is *linear* in x, so sliding is itself an
//! LTI mode `x' = (I − e hᵀ/(hᵀe)) (A_min x + g)`, solved exactly like the others. It ends
//! when the equivalent damper `c_eq = c_min + φ/(dᵀx)` reaches c_min or c_max, or the other
//! factor changes sign.
//!
//! The on-off law's dead band v₀ replaces the factor v_rel by the band's edges v_rel ∓ v₀
//! (velocity rows with an offset): c_max needs z_s' > 0 with v_rel > v₀ or z_s' < 0 with
//! v_rel < −v₀. Sliding on an edge is the same construction with `f = hᵀx − v₀`; it has no
//! equilibrium (the stroke runs at v₀), so it takes the Taylor form.

// Small dense kernels: explicit indices read closer to the formulas.
#![allow(clippy::needless_range_loop)]

use faer::{c64, Mat};

use crate::linalg::{
    hermite_guess, int_exp, refine_root, refine_root_from, taylor_cell, Modal, ModalError,
    TaylorTrack,
};
use crate::model::{Layout, Param, PhysicsError, PointModel, Terminal, Values, NODE_S, NODE_U};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Law {
    Passive,
    OnOff,
    /// Continuous skyhook (Karnopp et al. 1974): the damper follows c_sky z_s' within its band.
    Skyhook,
    /// Continuous groundhook (Valášek et al. 1997): the damper follows −c_gnd z_u'.
    Groundhook,
    /// Hybrid (Ahmadian & Pare 2000): α × skyhook + (1 − α) × groundhook.
    Hybrid,
    /// Acceleration-driven damper (Savaresi et al. 2005): c_max when z_s'' v_rel > 0.
    Add,
    /// Mixed skyhook–ADD (Savaresi & Spelta 2007): skyhook's rule below the crossover
    /// frequency ω_x, ADD's above it.
    MixedShAdd,
}

impl Law {
    pub const NAMES: [&'static str; 7] = [
        "passive",
        "on-off",
        "skyhook",
        "groundhook",
        "hybrid",
        "add",
        "mixed-sh-add",
    ];
    pub fn name(self) -> &'static str {
        match self {
            Law::Passive => "passive",
            Law::OnOff => "on-off",
            Law::Skyhook => "skyhook",
            Law::Groundhook => "groundhook",
            Law::Hybrid => "hybrid",
            Law::Add => "add",
            Law::MixedShAdd => "mixed-sh-add",
        }
    }
    pub fn from_name(s: &str) -> Option<Law> {
        Law::ALL.into_iter().find(|l| l.name() == s)
    }
    pub const ALL: [Law; 7] = [
        Law::Passive,
        Law::OnOff,
        Law::Skyhook,
        Law::Groundhook,
        Law::Hybrid,
        Law::Add,
        Law::MixedShAdd,
    ];

    /// Laws whose damper value varies continuously with the state (integrated by RK4).
    pub fn continuous(self) -> bool {
        matches!(
            self,
            Law::Skyhook | Law::Groundhook | Law::Hybrid | Law::Add | Law::MixedShAdd
        )
    }

    pub fn uses(self, p: Param) -> bool {
        let band = p == Param::CMin || p == Param::CMax;
        match self {
            Law::Passive => p == Param::C,
            Law::OnOff => band || p == Param::DeadBand,
            Law::Skyhook => band || p == Param::CSky,
            Law::Groundhook => band || p == Param::CGnd,
            Law::Hybrid => band || matches!(p, Param::CSky | Param::CGnd | Param::Alpha),
            Law::Add => band,
            Law::MixedShAdd => band || p == Param::OmegaX,
        }
    }

    /// The weights (α on skyhook, 1 − α on groundhook) of a continuous law at `v`.
    pub fn blend(self, v: &Values) -> f64 {
        match self {
            Law::Skyhook => 1.0,
            Law::Groundhook => 0.0,
            _ => v[Param::Alpha.index()],
        }
    }
}

/// The blend θ (0 at c_min, 1 at c_max) of the acceleration-driven damper, c_max when
/// z_s'' v_rel > 0 and c_min otherwise. z_s'' depends on the damper itself; it is affine in θ,
/// `acc_min` at θ = 0 and `acc_max` at θ = 1, so the law is solved consistently: c_max when it
/// keeps z_s'' v_rel > 0, c_min when c_min keeps it ≤ 0, and otherwise (c_min would ask for
/// c_max and c_max for c_min) the θ between at which z_s'' = 0, the equivalent damper that holds
/// the product at zero as in Filippov sliding. Where both ends are consistent, c_min.
pub fn add_blend(acc_min: f64, acc_max: f64, vrel: f64) -> f64 {
    let (p0, p1) = (acc_min * vrel, acc_max * vrel);
    if p0 > 0.0 && p1 > 0.0 {
        1.0
    } else if p0 > 0.0 {
        (acc_min / (acc_min - acc_max)).clamp(0.0, 1.0)
    } else {
        0.0
    }
}

/// The mixed SH–ADD rule at acceleration `a`: c_max when z_s''² ≤ ω_x² z_s'² and z_s' v_d > 0
/// (skyhook's rule, below the crossover), or when z_s''² > ω_x² z_s'² and z_s'' v_d > 0 (ADD's).
pub fn mixed_rule(a: f64, vs: f64, vd: f64, omega: f64) -> bool {
    if a * a <= omega * omega * vs * vs {
        vs * vd > 0.0
    } else {
        a * vd > 0.0
    }
}

/// The blend θ of the mixed SH–ADD law, its algebraic loop solved as ADD's: z_s'' is affine in
/// θ (`acc_min` at 0, `acc_max` at 1); c_min when c_min keeps the rule off, c_max when c_max
/// keeps it on, and otherwise the θ between where the rule turns (located by bisection to the
/// last bit), the equivalent damper on the rule's boundary.
pub fn mixed_blend(acc_min: f64, acc_max: f64, vs: f64, vd: f64, omega: f64) -> f64 {
    let rule = |theta: f64| mixed_rule(acc_min + theta * (acc_max - acc_min), vs, vd, omega);
    if !rule(0.0) {
        return 0.0;
    }
    if rule(1.0) {
        return 1.0;
    }
    let (mut lo, mut hi) = (0.0f64, 1.0f64);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if rule(mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// The damper value a continuous law asks for, clipped to the band [c_min, c_max]:
/// the target force F = α c_sky z_s' [z_s' v_rel > 0] − (1 − α) c_gnd z_u' [−z_u' v_rel > 0],
/// realised as c = F / v_rel when F v_rel > 0, else c_min. `alpha` is 1 for skyhook, 0 for
/// groundhook. Dissipative by construction: c ≥ c_min ≥ 0.
pub fn continuous_damper(vs: f64, vu: f64, vrel: f64, alpha: f64, v: &Values) -> f64 {
    let (cmin, cmax) = (v[Param::CMin.index()], v[Param::CMax.index()]);
    let mut f = 0.0;
    if alpha > 0.0 && vs * vrel > 0.0 {
        f += alpha * v[Param::CSky.index()] * vs;
    }
    if alpha < 1.0 && -vu * vrel > 0.0 {
        f -= (1.0 - alpha) * v[Param::CGnd.index()] * vu;
    }
    if f * vrel > 0.0 {
        (f / vrel).clamp(cmin, cmax)
    } else {
        cmin
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Sensor {
    /// v_rel = z_s' − z_u' (the seed's equation 4).
    Suspension,
    /// v_rel = the controlled damper's own relative velocity.
    Damper,
}

impl Sensor {
    pub const NAMES: [&'static str; 2] = ["suspension", "damper"];
    pub fn name(self) -> &'static str {
        match self {
            Sensor::Suspension => "suspension",
            Sensor::Damper => "damper",
        }
    }
    pub fn from_name(s: &str) -> Option<Sensor> {
        match s {
            "suspension" => Some(Sensor::Suspension),
            "damper" => Some(Sensor::Damper),
            _ => None,
        }
    }
}

/// One step-response job.
#[derive(Clone, Debug)]
pub struct StepJob {
    pub layout: Layout,
    pub values: Values,
    pub law: Law,
    pub sensor: Sensor,
    pub height: f64,
    pub duration: f64,
    /// The RK4 step of the continuous laws, s (the exact path does not read it).
    pub dt: f64,
}

/// The time-domain metrics of one grid point (README: "Time-domain metrics").
#[derive(Clone, Debug, Default, PartialEq)]
pub struct StepMetrics {
    pub zs_peak: f64,
    pub zs_peak_time: f64,
    pub zs_overshoot: f64,
    pub settling_time: f64,
    pub acc_peak: f64,
    pub acc_rms: f64,
    pub travel_peak: f64,
    pub tyre_force_peak: f64,
    pub tyre_force_rms: f64,
    pub switches: u64,
    pub sliding: u64,
}

/// Why a point's simulation failed; becomes the row's `status`.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SimError {
    #[error(transparent)]
    Physics(#[from] PhysicsError),
    #[error(transparent)]
    Modal(#[from] ModalError),
    #[error("unstable: a mode grows (max Re λ = {0:.3e} 1/s)")]
    Unstable(f64),
    #[error("switching does not progress (Zeno) near t = {0:.6} s")]
    Zeno(f64),
    #[error("non-finite response near t = {0:.6} s")]
    NonFinite(f64),
    #[error("the exact path takes the piecewise-constant laws; {0} is integrated by RK4")]
    Continuous(&'static str),
}

// Tracked functionals: (position row, order of derivative).
const ZS: usize = 0;
const ZS1: usize = 1;
const ACC: usize = 2;
const JERK: usize = 3;
const TR: usize = 4;
const TR1: usize = 5;
const TY: usize = 6;
const TY1: usize = 7;
const VREL: usize = 8;
const VREL1: usize = 9;
const SA: usize = 10;
const SB: usize = 11;
const SA1: usize = 12;
const SB1: usize = 13;
// The on-off law's dead band (fixed modes carry zero placeholders at SA..SB1): the
// relative velocity less and plus the band, v_rel ∓ v₀, as velocity rows, and their rates.
const VP: usize = 14;
const VM: usize = 15;
const VP1: usize = 16;
const VM1: usize = 17;
/// Functionals every mode has before the sliding modes' own.
const BASE: usize = 10;

/// The functional holding an event factor's time derivative (to find where it turns).
fn slope_of(f: usize) -> usize {
    match f {
        ZS1 => ACC,
        VREL => VREL1,
        VP => VP1,
        VM => VM1,
        SA => SA1,
        SB => SB1,
        _ => unreachable!("only switching factors are events"),
    }
}

/// A scalar output `row · x^(order) (+ cst when order = 0)`.
#[derive(Clone, Debug)]
struct FDef {
    /// Shared between the modes of a point (cloning a mode's list is a reference count).
    row: std::rc::Rc<[f64]>,
    cst: f64,
    order: u32,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Kind {
    Fixed,
    /// Sliding on factor `factor` (ZS1 or VREL), the other factor being `other`.
    Slide {
        factor: usize,
        other: usize,
    },
}

struct Mode {
    a: Mat<f64>,
    g: Vec<f64>,
    xss: Vec<f64>,
    kind: Kind,
    /// Closed form: modal (diagonalisable modes) or cell-wise Taylor series of the augmented
    /// system (defective ones: sliding, where the inerter node becomes a double integrator).
    repr: Repr,
    nf: usize,
    fdefs: Vec<FDef>,
    /// The damper value of a fixed mode (c_min for sliding modes).
    c_fixed: f64,
    events: Vec<usize>,
    /// Derivative rows of the switching factors and events, for signs at an instant.
    ders: Vec<Option<std::cell::RefCell<DerRows>>>,
}

/// `y_k = r_k · x + c_k`, the k-th derivative of a functional at state x under a mode
/// (`r_k = row A^k`, `c_k = row A^{k−1} g`), with |row| |A|^k for a rounding scale. Orders
/// are built on demand: a sign is almost always read off the first one or two.
struct DerRows {
    first: usize,
    n: usize,
    /// Orders 0..len: rows flat (k·n..), constants, and their absolute counterparts.
    rows: Vec<f64>,
    consts: Vec<f64>,
    rows_abs: Vec<f64>,
    consts_abs: Vec<f64>,
}

impl DerRows {
    /// Orders from the functional's own up to 2n + 3: past the order where a nonzero
    /// analytic function must show a nonzero derivative.
    fn max_order(&self) -> usize {
        2 * self.n + 3
    }

    fn new(f: &FDef, n: usize) -> DerRows {
        DerRows {
            first: f.order as usize,
            n,
            rows: f.row.to_vec(),
            consts: vec![f.cst],
            rows_abs: f.row.iter().map(|v| v.abs()).collect(),
            consts_abs: vec![f.cst.abs()],
        }
    }

    /// Row and constant of order k (and their absolute forms), extending as needed.
    fn order(&mut self, k: usize, a: &Mat<f64>, g: &[f64]) -> (&[f64], f64, &[f64], f64) {
        let n = self.n;
        while self.consts.len() <= k {
            let j = self.consts.len() - 1;
            let (r, ra) = (
                &self.rows[j * n..(j + 1) * n],
                &self.rows_abs[j * n..(j + 1) * n],
            );
            let mut next = vec![0.0; n];
            let mut next_abs = vec![0.0; n];
            for i in 0..n {
                let (ri, rai) = (r[i], ra[i]);
                if ri == 0.0 && rai == 0.0 {
                    continue;
                }
                for c in 0..n {
                    next[c] += ri * a[(i, c)];
                    next_abs[c] += rai * a[(i, c)].abs();
                }
            }
            let c = dot(r, g);
            let ca: f64 = ra.iter().zip(g).map(|(p, q)| p * q.abs()).sum();
            self.rows.extend_from_slice(&next);
            self.rows_abs.extend_from_slice(&next_abs);
            self.consts.push(c);
            self.consts_abs.push(ca);
        }
        (
            &self.rows[k * n..(k + 1) * n],
            self.consts[k],
            &self.rows_abs[k * n..(k + 1) * n],
            self.consts_abs[k],
        )
    }
}

enum Repr {
    Modal {
        modal: Box<Modal>,
        /// (row V) ∘ λ^order per functional, nf × n.
        cv: Vec<c64>,
        yss: Vec<f64>,
        /// |λ_k| over the half spectrum.
        lam_abs: Vec<f64>,
        /// e^{λ_k δ} and e^{Re λ_k δ} over the half spectrum for the run's probe step δ.
        steps: std::cell::OnceCell<(Vec<c64>, Vec<f64>)>,
    },
    Taylor {
        /// Ã = [[A, g], [0, 0]] row-major, m = n + 1.
        aug: Vec<f64>,
        m: usize,
        /// Spectral radius and fastest oscillation of A (its eigenvalues exist even when
        /// its eigenvectors do not form a basis).
        rho: f64,
        omega: f64,
        /// Functional f over the augmented state: [row, cst].
        arows: Vec<Vec<f64>>,
    },
}

/// One piece of the solution, kept for time histories.
#[derive(Clone, Debug)]
pub struct Segment {
    pub t0: f64,
    pub len: f64,
    mode: usize,
    x0: Vec<f64>,
}

/// The exact trajectory of a step response plus its metrics.
pub struct StepResponse {
    pub metrics: StepMetrics,
    pub segments: Vec<Segment>,
    sim: Sim,
}

struct SlideData {
    e: Vec<f64>,
    d_row: Vec<f64>,
    d_c: f64,
    dc: f64,
}

struct Sim {
    nx: usize,
    fdefs: Vec<FDef>,
    modes: Vec<Option<Mode>>,
    h: f64,
    duration: f64,
    law: Law,
    c_min: f64,
    pos: Mat<f64>,
    pos_u: Vec<f64>,
    node_b: Option<usize>,
    slide: Option<SlideData>,
    kt: f64,
    /// Probe step: π/(8 ω_max) over the fixed modes, at most T/500.
    delta: f64,
    /// The on-off law has a dead band (its fixed modes' events are ZS1, VP, VM).
    dead_band: bool,
    /// The controlled damper's stroke rate as a velocity row and road coefficient (times
    /// h) when a terminal is loose (then it is not the rate of a position row).
    loose_stroke: Option<(Vec<f64>, f64)>,
    /// Node b's history columns: its position if it has one, and its velocity as a row of
    /// the state where it is loose but inertial (the row is then the same in every mode).
    b_has_pos: bool,
    b_vel: Option<Vec<f64>>,
}

/// Signs of the fixed modes' event factors just after an instant, per mode.
type Signs = [[f64; 3]; 2];

/// The sliding modes by (held factor, the other factor that ends them), at mode index
/// 2 + position.
const SLIDES: [(usize, usize); 5] = [(ZS1, VREL), (VREL, ZS1), (VP, ZS1), (VM, ZS1), (ZS1, VM)];

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

fn row_times(row: &[f64], a: &Mat<f64>) -> Vec<f64> {
    (0..a.ncols())
        .map(|j| (0..a.nrows()).map(|i| row[i] * a[(i, j)]).sum())
        .collect()
}

fn mat_vec(a: &Mat<f64>, x: &[f64]) -> Vec<f64> {
    (0..a.nrows())
        .map(|i| (0..a.ncols()).map(|j| a[(i, j)] * x[j]).sum())
        .collect()
}

fn sign(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        0.0
    }
}

impl Sim {
    fn new(job: &StepJob) -> Result<Sim, SimError> {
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
        let f = |row: &Vec<f64>, cst: f64, order: u32| FDef {
            row: row.as_slice().into(),
            cst,
            order,
        };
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
            let zero = vec![0.0; nx];
            for _ in BASE..VP {
                fdefs.push(f(&zero, 0.0, 0));
            }
            fdefs.push(f(&vel, -dead_band, 0));
            fdefs.push(f(&vel, dead_band, 0));
            fdefs.push(f(&vel, 0.0, 1));
            fdefs.push(f(&vel, 0.0, 1));
        }
        let events = match job.law {
            Law::Passive => vec![],
            _ if dead_band > 0.0 => vec![ZS1, VP, VM],
            _ => vec![ZS1, VREL],
        };
        let mut modes = vec![];
        for (ss, &c) in pm.modes.iter().zip(&dampers) {
            let gh: Vec<f64> = ss.g.iter().map(|x| x * h).collect();
            let xss = equilibrium(&ss.a, &gh)?;
            let mode = Mode::new(
                ss.a.clone(),
                gh,
                xss,
                Kind::Fixed,
                fdefs.clone(),
                c,
                events.clone(),
            );
            if let Repr::Modal { modal, .. } = &mode.repr {
                let grow = modal.max_growth();
                let scale = modal.lam.iter().map(|l| l.norm()).fold(0.0, f64::max);
                if grow > 1e-9 * scale.max(1.0) {
                    return Err(SimError::Unstable(grow));
                }
            }
            modes.push(Some(mode));
        }
        let node_b = job.layout.node_index("b");
        let omega = modes
            .iter()
            .flatten()
            .map(|m| m.omega_max())
            .fold(0.0, f64::max);
        let mut delta = job.duration / 500.0;
        if omega > 0.0 {
            delta = delta.min(std::f64::consts::PI / (8.0 * omega));
        }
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
    fn slide_data(&self, layout: &Layout) -> Option<SlideData> {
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
        (resid <= 1e-9 * norm && dg <= 1e-12 * (1.0 + norm)).then_some(SlideData {
            e,
            d_row,
            d_c,
            dc,
        })
    }

    fn mode(&self, m: usize) -> &Mode {
        self.modes[m].as_ref().expect("mode built before use")
    }

    /// Index of the sliding mode on `factor` that `other` ends, building it on first use.
    fn slide_mode(&mut self, factor: usize, other: usize) -> Result<usize, SimError> {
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
        if he.abs() <= 1e-12 * scale {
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
        let ae = crate::model::checked_solve(a0, &sd.e).ok_or(PhysicsError::NoEquilibrium)?;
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

    /// Sign of functional `fi` just after the current instant under mode `m` (value, or the
    /// first non-negligible derivative).
    fn sign_after(&self, fi: usize, m: usize, x: &[f64], skip_value: bool) -> f64 {
        let md = self.mode(m);
        let mut d = md.ders[fi]
            .as_ref()
            .expect("derivative rows exist for the law's functionals")
            .borrow_mut();
        let first = d.first;
        for k in first..=d.max_order() {
            let (r, c, ra, ca) = d.order(k, &md.a, &md.g);
            let mut y = c;
            let mut scale = ca;
            for j in 0..x.len() {
                y += r[j] * x[j];
                scale += ra[j] * x[j].abs();
            }
            if !(k == first && skip_value) && y.abs() > 1e-10 * scale {
                return sign(y);
            }
        }
        0.0
    }

    /// The on-off law's choice at an instant where factors may be zero (`crossed`).
    /// Also returns the factors' signs just after under the two fixed modes (in the order
    /// of their events), which are the labels of the next segment when it runs one of them.
    fn select(
        &mut self,
        x: &[f64],
        prev: usize,
        crossed: &[usize],
    ) -> Result<(usize, Signs), SimError> {
        let mut consistent = [false; 2];
        let mut signs = [[0.0; 3]; 2];
        for (m, ok) in consistent.iter_mut().enumerate() {
            let after = |sim: &Self, f: usize| sim.sign_after(f, m, x, crossed.contains(&f));
            let s1 = after(self, ZS1);
            let want_max = if self.dead_band {
                // c_max only outside the band, on the side that agrees with z_s'.
                let (sp, sm) = (after(self, VP), after(self, VM));
                signs[m] = [s1, sp, sm];
                (s1 > 0.0 && sp > 0.0) || (s1 < 0.0 && sm < 0.0)
            } else {
                let s2 = after(self, VREL);
                signs[m] = [s1, s2, 0.0];
                s1 * s2 > 0.0
            };
            *ok = want_max == (m == 1);
        }
        let next = match consistent {
            [true, false] => 0,
            [false, true] => 1,
            [true, true] => {
                if prev < 2 {
                    prev
                } else {
                    0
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
                    ZS1 if self.dead_band && signs[0][2] < 0.0 => VM,
                    ZS1 if self.dead_band => VP,
                    ZS1 => VREL,
                    _ => ZS1,
                };
                if crossed.is_empty() || self.slide.is_none() {
                    0
                } else {
                    self.slide_mode(factor, other)?
                }
            }
        };
        Ok((next, signs))
    }

    fn run(mut self) -> Result<StepResponse, SimError> {
        let n = self.nx;
        let t_end = self.duration;
        let delta = self.delta;
        let mut tr = Tracker::new(self.h);
        let mut x = vec![0.0; n];
        let mut t = 0.0;
        // Labels of the next segment's events when `select` has found them already.
        let mut known: Option<Signs> = None;
        // At rest both factors are zero (with a dead band, v_rel sits inside it).
        let at_rest: Vec<usize> = if self.dead_band {
            vec![ZS1]
        } else {
            vec![ZS1, VREL]
        };
        let mut mode = match self.law {
            Law::Passive => 0,
            _ => {
                let (m, signs) = self.select(&x, 0, &at_rest)?;
                known = Some(signs);
                m
            }
        };
        let mut metrics = StepMetrics::default();
        if mode >= 2 {
            metrics.sliding += 1;
        }
        let mut segments = vec![];
        let mut tiny = 0usize;
        let mut first = true;
        // Factors known to be zero at the current instant (both at rest at t = 0, the crossed
        // one after a switch): their sign just after comes from their derivatives.
        let mut zero: Vec<usize> = at_rest;
        loop {
            let md = self.mode(mode);
            let seg = Seg::new(md, &x, delta);
            let len_max = t_end - t;
            // Initial labels of the event functionals (a fixed mode's events are
            // [ZS1, VREL], whose signs `select` found with the same zero set).
            let labels: Vec<f64> = match known.take() {
                Some(signs) if mode < 2 => signs[mode][..md.events.len()].to_vec(),
                _ => md
                    .events
                    .iter()
                    .map(|&f| self.sign_after(f, mode, &x, zero.contains(&f)))
                    .collect(),
            };
            let (len, hit, e_end) =
                seg.advance(md, t, len_max, delta, &labels, &zero, &mut tr, first);
            first = false;
            tr.integrate(md, &seg, len, e_end.as_deref());
            segments.push(Segment {
                t0: t,
                len,
                mode,
                x0: x.clone(),
            });
            let mut xn = vec![0.0; n];
            match (&seg, &md.repr, &e_end) {
                (Seg::Modal { alpha, .. }, Repr::Modal { modal, .. }, Some(e)) => {
                    modal.state_from_half(alpha, e, &mut xn)
                }
                _ => seg.state(md, len, &mut xn),
            }
            if !xn.iter().all(|v| v.is_finite()) {
                return Err(SimError::NonFinite(t + len));
            }
            t += len;
            x = xn;
            if hit.is_empty() || t >= t_end {
                break;
            }
            if len < 1e-12 {
                tiny += 1;
                if tiny > 1000 {
                    return Err(SimError::Zeno(t));
                }
            } else {
                tiny = 0;
            }
            if segments.len() > 1_000_000 {
                return Err(SimError::Zeno(t));
            }
            let (next, now_zero) = match self.mode(mode).kind {
                Kind::Fixed => {
                    let (m, signs) = self.select(&x, mode, &hit)?;
                    known = Some(signs);
                    (m, hit.clone())
                }
                Kind::Slide { factor, other } => {
                    if hit.contains(&other) {
                        let (m, signs) = self.select(&x, mode, &[factor, other])?;
                        known = Some(signs);
                        (m, vec![factor, other])
                    } else if hit.contains(&SA) {
                        (0, vec![factor])
                    } else {
                        (1, vec![factor])
                    }
                }
            };
            zero = now_zero;
            if next != mode {
                metrics.switches += 1;
                if next >= 2 {
                    metrics.sliding += 1;
                }
            }
            mode = next;
        }
        tr.finish(t_end, &mut metrics);
        Ok(StepResponse {
            metrics,
            segments,
            sim: self,
        })
    }
}

/// A lower bound of the time a gap `room` > 0 needs to close, for a quantity whose gap
/// closes at rate `toward` now and whose rate and curvature stay within `m1` and `m2`: the
/// later of `room/m1` and the first root of `toward·s + m2 s²/2 = room` (both valid).
fn reach_time(room: f64, toward: f64, m1: f64, m2: f64) -> f64 {
    if room <= 0.0 {
        return 0.0;
    }
    let linear = room / m1;
    let disc = toward * toward + 2.0 * m2 * room;
    let quadratic = if toward + disc.sqrt() > 0.0 {
        2.0 * room / (toward + disc.sqrt())
    } else {
        f64::INFINITY
    };
    linear.max(quadratic)
}

/// (min, max) on [0, 1] of the cubic with p(0) = f0, p(1) = f1, p'(0) = d0, p'(1) = d1.
fn hermite_range(f0: f64, f1: f64, d0: f64, d1: f64) -> (f64, f64) {
    let a = 2.0 * f0 + d0 - 2.0 * f1 + d1;
    let b = -3.0 * f0 - 2.0 * d0 + 3.0 * f1 - d1;
    let p = |t: f64| ((a * t + b) * t + d0) * t + f0;
    let (mut lo, mut hi) = (f0.min(f1), f0.max(f1));
    // p'(t) = 3a t² + 2b t + d0
    let (qa, qb, qc) = (3.0 * a, 2.0 * b, d0);
    let mut roots = [f64::NAN; 2];
    if qa != 0.0 {
        let disc = qb * qb - 4.0 * qa * qc;
        if disc >= 0.0 {
            let sq = disc.sqrt();
            roots = [(-qb - sq) / (2.0 * qa), (-qb + sq) / (2.0 * qa)];
        }
    } else if qb != 0.0 {
        roots[0] = -qc / qb;
    }
    for t in roots {
        if t > 0.0 && t < 1.0 {
            let v = p(t);
            lo = lo.min(v);
            hi = hi.max(v);
        }
    }
    (lo, hi)
}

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
    let x = crate::model::checked_solve(a, g).ok_or(PhysicsError::NoEquilibrium)?;
    Ok(x.into_iter().map(|v| -v).collect())
}

impl Mode {
    #[allow(clippy::too_many_arguments)]
    fn new(
        a: Mat<f64>,
        g: Vec<f64>,
        xss: Vec<f64>,
        kind: Kind,
        fdefs: Vec<FDef>,
        c_fixed: f64,
        events: Vec<usize>,
    ) -> Mode {
        let nf = fdefs.len();
        // Sliding modes are often structurally defective (the inerter node becomes a
        // double integrator): a repeated eigenvalue sends them to the Taylor form without
        // the eigenvector attempt.
        let clustered = match kind {
            Kind::Fixed => None,
            Kind::Slide { .. } => {
                let n = a.nrows();
                let flat: Vec<f64> = (0..n * n).map(|q| a[(q / n, q % n)]).collect();
                crate::linalg::small_eigenvalues(&flat, n).or_else(|| a.eigenvalues().ok())
            }
            .filter(|lam| {
                // Held at a dead band's edge the stroke runs at ±v₀, so the travel grows
                // linearly: no equilibrium on the surface, a secular term the modal form
                // (equilibrium plus exponentials) cannot hold.
                let secular =
                    matches!(kind, Kind::Slide { factor, .. } if factor == VP || factor == VM);
                let scale = lam.iter().map(|l| l.norm()).fold(1.0, f64::max);
                secular
                    || (0..lam.len()).any(|i| {
                        (i + 1..lam.len()).any(|j| (lam[i] - lam[j]).norm() <= 1e-6 * scale)
                    })
            }),
        };
        let modal = match clustered {
            Some(lam) => Err(ModalError::Defective {
                cond: f64::INFINITY,
                lam,
            }),
            None => Modal::new(a.clone(), g.clone(), xss.clone()),
        };
        let repr = match modal {
            Ok(modal) => {
                let n = modal.n;
                let mut cv = Vec::with_capacity(nf * n);
                let mut yss = Vec::with_capacity(nf);
                for f in &fdefs {
                    let proj = modal.project_row(&f.row);
                    for (i, p) in proj.iter().enumerate() {
                        cv.push(*p * modal.lam[i].powu(f.order));
                    }
                    yss.push(if f.order == 0 {
                        dot(&f.row, &modal.xss) + f.cst
                    } else {
                        0.0
                    });
                }
                let lam_abs: Vec<f64> = modal.half.iter().map(|&i| modal.lam[i].norm()).collect();
                Repr::Modal {
                    lam_abs,
                    modal: Box::new(modal),
                    cv,
                    yss,
                    steps: std::cell::OnceCell::new(),
                }
            }
            Err(err) => {
                let n = a.nrows();
                let m = n + 1;
                let aug = crate::linalg::augmented(&a, &g);
                let lam = match err {
                    ModalError::Defective { lam, .. } => lam,
                    ModalError::Eigen => vec![],
                };
                let mut rho = lam.iter().map(|l| l.norm()).fold(0.0, f64::max);
                if !rho.is_finite() || lam.len() != n {
                    // No spectrum: the 1-norm bounds it.
                    rho = (0..n)
                        .map(|j| (0..n).map(|i| a[(i, j)].abs()).sum::<f64>())
                        .fold(0.0, f64::max);
                }
                let omega = lam.iter().map(|l| l.im.abs()).fold(0.0, f64::max);
                let arows = fdefs
                    .iter()
                    .map(|f| {
                        let mut r = f.row.to_vec();
                        r.push(if f.order == 0 { f.cst } else { 0.0 });
                        r
                    })
                    .collect();
                Repr::Taylor {
                    aug: (0..m * m).map(|k| aug[(k / m, k % m)]).collect(),
                    m,
                    rho,
                    omega,
                    arows,
                }
            }
        };
        let ders = (0..nf)
            .map(|f| {
                (f == ZS1 || f == VREL || events.contains(&f))
                    .then(|| std::cell::RefCell::new(DerRows::new(&fdefs[f], a.nrows())))
            })
            .collect();
        Mode {
            a,
            g,
            xss,
            kind,
            repr,
            nf,
            fdefs,
            c_fixed,
            events,
            ders,
        }
    }

    /// The fastest oscillation, rad/s.
    fn omega_max(&self) -> f64 {
        match &self.repr {
            Repr::Modal { modal, .. } => modal.omega_max(),
            Repr::Taylor { omega, .. } => *omega,
        }
    }

    /// A rate scale of the mode (1/s): the largest eigenvalue modulus.
    fn omega_scale(&self) -> f64 {
        match &self.repr {
            Repr::Modal { modal, .. } => modal.lam.iter().map(|l| l.norm()).fold(1.0, f64::max),
            Repr::Taylor { rho, .. } => rho.max(1.0),
        }
    }

    /// The probe step of a segment under the run's step δ: δ itself in the modal form, the
    /// Taylor cell (a δ/m with ρ h ≤ 1/2) otherwise.
    fn probe_step(&self, delta: f64) -> f64 {
        match &self.repr {
            Repr::Modal { .. } => delta,
            Repr::Taylor { rho, .. } => taylor_cell(delta, *rho),
        }
    }
}

/// One segment's closed form: functional f at τ is `yss[f] + Σ_k Re(wh[f,k] e^{λ_k τ})` over
/// the half spectrum (conjugate pairs once, doubled) in the modal form, or a polynomial in
/// the offset into a Taylor cell otherwise.
enum Seg {
    Modal {
        /// Full-spectrum weights of ACC and TY, 2 × n (the exact integrals of squares pair
        /// every i, j).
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
        track: std::cell::RefCell<TaylorTrack>,
    },
}

impl Seg {
    /// The segment from state x under mode `md`; `delta` is the run's probe step.
    fn new(md: &Mode, x: &[f64], delta: f64) -> Seg {
        match &md.repr {
            Repr::Modal {
                modal, cv, lam_abs, ..
            } => {
                let n = modal.n;
                let nh = modal.half.len();
                let alpha = modal.coords(x);
                // Full-spectrum weights only for the two integrated outputs.
                let mut w = vec![c64::new(0.0, 0.0); 2 * n];
                for (row, f) in w.chunks_exact_mut(n).zip([ACC, TY]) {
                    for ((o, c), a) in row.iter_mut().zip(&cv[f * n..(f + 1) * n]).zip(&alpha) {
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
                    track: std::cell::RefCell::new(TaylorTrack::new(
                        aug,
                        *m,
                        md.probe_step(delta),
                        &x0,
                    )),
                }
            }
        }
    }

    fn state(&self, md: &Mode, tau: f64, out: &mut [f64]) {
        match (self, &md.repr) {
            (Seg::Modal { alpha, .. }, Repr::Modal { modal, .. }) => modal.state(alpha, tau, out),
            (Seg::Taylor { track }, Repr::Taylor { m, .. }) => {
                let mut xa = vec![0.0; *m];
                track.borrow_mut().state(tau, &mut xa);
                out.copy_from_slice(&xa[..m - 1]);
            }
            _ => unreachable!("segment and mode forms agree"),
        }
    }

    /// Value and time derivative of functional f at τ.
    fn eval(&self, md: &Mode, f: usize, tau: f64) -> (f64, f64) {
        match (self, &md.repr) {
            (Seg::Modal { wh, nh, .. }, Repr::Modal { modal, yss, .. }) => {
                let mut val = yss[f];
                let mut der = 0.0;
                for (k, &i) in modal.half.iter().enumerate() {
                    let lam = modal.lam[i];
                    let we = wh[f * nh + k] * (lam * tau).exp();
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
    fn rate_bound(&self, md: &Mode, f: usize, ta: f64, tb: f64) -> f64 {
        match (self, &md.repr) {
            (Seg::Modal { bnd, nh, .. }, Repr::Modal { modal, .. }) => modal
                .half
                .iter()
                .enumerate()
                .map(|(k, &i)| {
                    let re = modal.lam[i].re;
                    let t = if re > 0.0 { tb } else { ta };
                    bnd[f * nh + k][1] * (re * t).exp()
                })
                .sum(),
            (Seg::Taylor { track }, Repr::Taylor { arows, .. }) => {
                track
                    .borrow_mut()
                    .output_bound(&arows[f], md.fdefs[f].order as usize + 1, ta, tb)
            }
            _ => f64::INFINITY,
        }
    }

    /// For τ ≥ the probe's instant, a bound of |f⁗| (modal form).
    fn fourth_bound(&self, f: usize, r: &[f64]) -> Option<f64> {
        match self {
            Seg::Modal { bnd, nh, .. } => Some((0..*nh).map(|k| bnd[f * nh + k][3] * r[k]).sum()),
            Seg::Taylor { .. } => None,
        }
    }

    /// For τ ≥ the probe's instant, bounds of |f − yss_f| and of |f'| from the decay
    /// factors `r_k = e^{Re λ_k τ}` (modal form only; stable modes, so they only shrink).
    fn tail_bounds(&self, md: &Mode, f: usize, r: &[f64]) -> Option<(f64, f64, f64)> {
        match (self, &md.repr) {
            (Seg::Modal { bnd, nh, .. }, Repr::Modal { yss, .. }) => {
                let (mut b, mut br) = (0.0, 0.0);
                for (q, rk) in bnd[f * nh..(f + 1) * nh].iter().zip(r) {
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
    fn reach(&self, f: usize, r: &[f64], room: f64, toward: f64) -> f64 {
        let Seg::Modal { bnd, nh, .. } = self else {
            return 0.0;
        };
        let (mut m1, mut m2) = (0.0, 0.0);
        for (b, rk) in bnd[f * nh..(f + 1) * nh].iter().zip(r) {
            m1 += b[1] * rk;
            m2 += b[2] * rk;
        }
        reach_time(room, toward, m1, m2)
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
    fn advance(
        &self,
        md: &Mode,
        t0: f64,
        len_max: f64,
        delta: f64,
        labels: &[f64],
        zero: &[usize],
        tr: &mut Tracker,
        first: bool,
    ) -> (f64, Vec<usize>, Option<Vec<c64>>) {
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
        let mut act = Active::ALL;
        // Strides need bounds that only shrink with τ.
        let stable = match &md.repr {
            Repr::Modal { modal, .. } => modal.max_growth() <= 0.0,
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
            if let Some(r) = probe.decay() {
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
            if let Some(r) = probe.decay() {
                if act.any() {
                    let now = tr.retire(self, md, r, act);
                    if now != act {
                        act = now;
                        act.mark(&md.events, &mut need);
                    }
                }
                let mut free = tr.allowance(self, r, act, &va, zs_monotone);
                for (k, &f) in md.events.iter().enumerate() {
                    free = if labels[k] == 0.0 || va[f] * labels[k] <= 0.0 {
                        0.0
                    } else {
                        let toward = -labels[k] * va[slope_of(f)];
                        free.min(self.reach(f, r, va[f].abs(), toward))
                    };
                }
                if stable && 0.9 * free >= 2.0 * delta {
                    // Whole probe steps, so the march stays a product of step factors.
                    step = (0.9 * free / delta).floor().min(1e6) * delta;
                }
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
            let mut hit_tau = f64::INFINITY;
            let mut hits: Vec<usize> = vec![];
            for (k, &f) in md.events.iter().enumerate() {
                if labels[k] == 0.0 {
                    labels[k] = sign(vb[f]);
                    continue;
                }
                let (lo, hi, f_hi) = if vb[f] * labels[k] <= 0.0 {
                    (tau_a, tau_b, vb[f])
                } else {
                    // Same sign at both probes: the factor may still have dipped through
                    // zero and back, which needs a turn toward zero inside; find the turn
                    // and look at the factor there.
                    let d = slope_of(f);
                    let (sa, sb) = (va[d] * labels[k], vb[d] * labels[k]);
                    if !(sa < 0.0 && sb > 0.0) || (tau_a == 0.0 && zero.contains(&f)) {
                        continue;
                    }
                    // The cubic Hermite interpolant and its error bound max |f⁗| Δ⁴/384
                    // keep the factor off zero in most cells without refining the turn.
                    if let Some(m4) = ra.as_deref().and_then(|r| self.fourth_bound(f, r)) {
                        let dt = tau_b - tau_a;
                        let l = labels[k];
                        let (low, _) =
                            hermite_range(l * va[f], l * vb[f], l * va[d] * dt, l * vb[d] * dt);
                        if low - m4 * dt.powi(4) / 384.0 > 0.0 {
                            continue;
                        }
                    }
                    let turn = refine_root(
                        |tau| self.eval(md, d, tau),
                        tau_a,
                        tau_b,
                        -labels[k],
                        (va[d], vb[d]),
                        t0,
                    );
                    let f_turn = self.eval(md, f, turn).0;
                    if f_turn * labels[k] > 0.0 {
                        continue;
                    }
                    (tau_a, turn, f_turn)
                };
                {
                    // A crossing between the probes has both ends' slopes; a dip found by
                    // its turn has only the values.
                    let x0 = if hi == tau_b && !(tau_a == 0.0 && zero.contains(&f)) {
                        hermite_guess(lo, hi, (va[f], vb[f]), (va[slope_of(f)], vb[slope_of(f)]))
                    } else {
                        lo + (hi - lo) * va[f] / (va[f] - f_hi)
                    };
                    let r =
                        refine_root_from(|tau| self.eval(md, f, tau), lo, hi, labels[k], x0, t0);
                    if r < hit_tau - 1e-15 {
                        hit_tau = r;
                        hits = vec![f];
                    } else if (r - hit_tau).abs() <= 1e-15 {
                        hits.push(f);
                    }
                }
            }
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
}

/// Marches a segment over the probe grid: by the recurrence e^{λ(τ+δ)} = e^{λτ} e^{λδ} in
/// the modal form (half spectrum), cell by cell along the Taylor track otherwise.
enum Probe<'a> {
    Modal {
        e: Vec<c64>,
        step: &'a [c64],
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
    fn new(md: &'a Mode, delta: f64) -> Probe<'a> {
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
    fn steps(&mut self, count: u32) {
        match self {
            Probe::Modal { e, step, r, rstep } => {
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

    fn jump(&mut self, md: &Mode, to: f64) {
        match self {
            Probe::Modal { e, r, .. } => {
                if let Repr::Modal { modal, .. } = &md.repr {
                    for (k, &i) in modal.half.iter().enumerate() {
                        let l = modal.lam[i];
                        e[k] = (l * to).exp();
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
    fn exps(self) -> Option<Vec<c64>> {
        match self {
            Probe::Modal { e, .. } => Some(e),
            Probe::Taylor { .. } => None,
        }
    }

    /// The decay factors e^{Re λ τ} at the probe (modal form).
    fn decay(&self) -> Option<&[f64]> {
        match self {
            Probe::Modal { r, .. } => Some(r),
            Probe::Taylor { .. } => None,
        }
    }

    /// Values of the functionals marked in `need` (the others are left as they were).
    fn values(&mut self, seg: &Seg, md: &Mode, need: &[bool], out: &mut [f64]) {
        match (self, seg, &md.repr) {
            (Probe::Modal { e, .. }, Seg::Modal { wh, nh, .. }, Repr::Modal { yss, .. }) => {
                let rows = wh.chunks_exact(*nh).zip(yss).zip(need);
                for (o, ((w, y), &wanted)) in out.iter_mut().zip(rows) {
                    if wanted {
                        let s: f64 = w
                            .iter()
                            .zip(e.iter())
                            .map(|(w, e)| w.re * e.re - w.im * e.im)
                            .sum();
                        *o = y + s;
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

/// Which metrics a segment still has to watch.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Active {
    zs_peak: bool,
    settle: bool,
    acc: bool,
    travel: bool,
    tyre: bool,
}

impl Active {
    const ALL: Active = Active {
        zs_peak: true,
        settle: true,
        acc: true,
        travel: true,
        tyre: true,
    };
    fn any(&self) -> bool {
        self.zs_peak || self.settle || self.acc || self.travel || self.tyre
    }

    /// Marks the functionals the probes must evaluate: the events, their slopes, and
    /// what the active metrics read.
    fn mark(&self, events: &[usize], need: &mut [bool]) {
        need.iter_mut().for_each(|v| *v = false);
        for &f in events {
            need[f] = true;
            need[slope_of(f)] = true;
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
struct Tracker {
    h: f64,
    band: f64,
    zs_peak: f64,
    zs_peak_time: f64,
    acc_peak: f64,
    travel_peak: f64,
    tyre_peak: f64,
    int_acc2: f64,
    int_tyre2: f64,
    settle: f64,
    outside: bool,
    scratch: Scratch,
}

/// Probe buffers handed from segment to segment.
#[derive(Default)]
struct Scratch {
    va: Vec<f64>,
    vb: Vec<f64>,
    need: Vec<bool>,
    ra: Vec<f64>,
}

impl Tracker {
    fn new(h: f64) -> Tracker {
        Tracker {
            h,
            band: 0.02 * h.abs(),
            zs_peak: f64::NEG_INFINITY,
            zs_peak_time: 0.0,
            acc_peak: 0.0,
            travel_peak: 0.0,
            tyre_peak: 0.0,
            int_acc2: 0.0,
            int_tyre2: 0.0,
            settle: 0.0,
            outside: false,
            scratch: Scratch::default(),
        }
    }

    fn outside(&self, zs: f64) -> bool {
        (zs - self.h).abs() > self.band
    }

    /// Values at a segment's start (the right-hand limits at a switch).
    fn point(&mut self, t: f64, v: &[f64], first: bool) {
        if v[ZS] > self.zs_peak {
            self.zs_peak = v[ZS];
            self.zs_peak_time = t;
        }
        self.acc_peak = self.acc_peak.max(v[ACC].abs());
        self.travel_peak = self.travel_peak.max(v[TR].abs());
        self.tyre_peak = self.tyre_peak.max(v[TY].abs());
        if first {
            self.outside = self.outside(v[ZS]);
        }
    }

    /// Retires the metrics that the rest of the segment provably cannot change: a bound
    /// `|yss| + Σ |w| e^{Re λ τ}` below the running peak (margin 1e-12 relative), or the
    /// response inside the settling band with a bound that keeps it there.
    fn retire(&self, seg: &Seg, md: &Mode, r: &[f64], mut act: Active) -> Active {
        let below = |f: usize, best: f64| -> bool {
            let (yss, b, _) = seg.tail_bounds(md, f, r).expect("modal form");
            yss.abs() + b < best * (1.0 - 1e-12)
        };
        if act.zs_peak || act.settle {
            let (yss, b, _) = seg.tail_bounds(md, ZS, r).expect("modal form");
            if act.zs_peak && yss + b < self.zs_peak - 1e-12 * self.zs_peak.abs() {
                act.zs_peak = false;
            }
            if act.settle && !self.outside && (yss - self.h).abs() + b < self.band * (1.0 - 1e-12) {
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
        act
    }

    /// How far past the probe's instant the active metrics provably stay put: no running
    /// peak reachable, no settling-band edge crossed (rate bounds from the decay factors r).
    ///
    /// `zs_monotone`: z_s' is an event factor of the segment, whose own bound keeps it off
    /// zero over any stride, so z_s is monotone there: its maximum is at an end, and it
    /// crosses each band edge at most once, seen at the ends. Then the peak and the band
    /// set no limit.
    fn allowance(&self, seg: &Seg, r: &[f64], act: Active, v: &[f64], zs_monotone: bool) -> f64 {
        // `toward`: the rate at which the gap closes now (the worst sign where either
        // direction closes it).
        let gap = |room: f64, f: usize, toward: f64| {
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
        free
    }

    #[allow(clippy::too_many_arguments)]
    fn interval(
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
        let can_beat = |f: usize, df: usize, best: f64| {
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
                    sign(va[df]),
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

    /// Exact ∫ a² and ∫ F_t² over the segment.
    /// `e_end`: e^{λ_k len} over the half spectrum (modal form), from the probe.
    fn integrate(&mut self, md: &Mode, seg: &Seg, len: f64, e_end: Option<&[c64]>) {
        let mut out = [0.0; 2];
        match (seg, &md.repr) {
            (Seg::Modal { w, n, .. }, Repr::Modal { modal, yss, .. }) => {
                // y = y0 + Re Σ_i w_i e^{λ_i τ}: ∫y² = y0² L + 2 y0 Re Σ w_i I(λ_i)
                // + Re Σ_ij w_i w_j I(λ_i + λ_j), I(μ) = ∫₀ᴸ e^{μτ}. Conjugate i give
                // conjugate rows, so i runs over the half spectrum with its multiplicity;
                // both outputs share the integrals.
                let n = *n;
                let lam = &modal.lam;
                let el: Vec<c64> = match e_end {
                    Some(e) => modal.full_from_half(e),
                    None => lam.iter().map(|l| (l * len).exp()).collect(),
                };
                let zero = c64::new(0.0, 0.0);
                let (wa, wt) = (&w[..n], &w[n..2 * n]);
                let (mut lin, mut quad) = ([zero; 2], [zero; 2]);
                for (&i, &mult) in modal.half.iter().zip(&modal.mult) {
                    let ii = int_exp(lam[i], len, el[i]) * mult;
                    lin[0] += wa[i] * ii;
                    lin[1] += wt[i] * ii;
                    let (mut qa, mut qt) = (zero, zero);
                    for j in 0..n {
                        let ij = int_exp(lam[i] + lam[j], len, el[i] * el[j]);
                        qa += wa[j] * ij;
                        qt += wt[j] * ij;
                    }
                    quad[0] += wa[i] * qa * mult;
                    quad[1] += wt[i] * qt * mult;
                }
                for (k, f) in [ACC, TY].into_iter().enumerate() {
                    let y0 = yss[f];
                    out[k] = y0 * y0 * len + 2.0 * y0 * lin[k].re + quad[k].re;
                }
            }
            (Seg::Taylor { track }, Repr::Taylor { arows, .. }) => {
                let mut tr = track.borrow_mut();
                for (k, f) in [ACC, TY].into_iter().enumerate() {
                    out[k] = tr.square_integral(&arows[f], md.fdefs[f].order as usize, len);
                }
            }
            _ => unreachable!("segment and mode forms agree"),
        }
        self.int_acc2 += out[0];
        self.int_tyre2 += out[1];
    }

    fn finish(&self, t_end: f64, m: &mut StepMetrics) {
        m.zs_peak = self.zs_peak;
        m.zs_peak_time = self.zs_peak_time;
        m.zs_overshoot = (self.zs_peak - self.h) / self.h;
        m.settling_time = if self.outside { t_end } else { self.settle };
        m.acc_peak = self.acc_peak;
        m.acc_rms = (self.int_acc2.max(0.0) / t_end).sqrt();
        m.travel_peak = self.travel_peak;
        m.tyre_force_peak = self.tyre_peak;
        m.tyre_force_rms = (self.int_tyre2.max(0.0) / t_end).sqrt();
    }
}

/// Computes the exact step response of one grid point.
pub fn step_response(job: &StepJob) -> Result<StepResponse, SimError> {
    if job.law.continuous() {
        return Err(SimError::Continuous(job.law.name()));
    }
    Sim::new(job)?.run()
}

/// A sampled time history (see `respmap simulate`).
#[derive(Clone, Debug, Default)]
pub struct History {
    pub columns: Vec<(&'static str, Vec<f64>)>,
}

impl StepResponse {
    /// Samples the exact solution every `dt` seconds from 0 to the horizon (inclusive).
    pub fn history(&self, dt: f64) -> History {
        let sim = &self.sim;
        let n = sim.nx;
        let count = (sim.duration / dt + 1e-9).floor() as usize + 1;
        // z_b where node b has a position; v_b where it has either.
        let b_pos = sim.node_b.filter(|_| sim.b_has_pos);
        let b_vel = sim.node_b.filter(|_| sim.b_has_pos || sim.b_vel.is_some());
        let names: Vec<&'static str> = {
            let mut v = vec!["t", "z_r", "z_s", "z_u"];
            if b_pos.is_some() {
                v.push("z_b");
            }
            v.extend(["v_s", "v_u"]);
            if b_vel.is_some() {
                v.push("v_b");
            }
            v.extend(["a_s", "travel", "tyre_force", "c_active"]);
            v
        };
        let mut cols: Vec<Vec<f64>> = vec![Vec::with_capacity(count); names.len()];
        let mut si = 0;
        let mut x = vec![0.0; n];
        let mut cur: Option<(usize, Seg)> = None;
        for k in 0..count {
            let t = (k as f64 * dt).min(sim.duration);
            while si + 1 < self.segments.len() && t > self.segments[si].t0 + self.segments[si].len {
                si += 1;
            }
            let seg = &self.segments[si];
            let md = sim.mode(seg.mode);
            if cur.as_ref().map(|c| c.0) != Some(si) {
                cur = Some((si, Seg::new(md, &seg.x0, sim.delta)));
            }
            let (_, closed) = cur.as_ref().expect("set above");
            closed.state(md, (t - seg.t0).max(0.0), &mut x);
            let xd: Vec<f64> = mat_vec(&md.a, &x)
                .iter()
                .zip(&md.g)
                .map(|(a, g)| a + g)
                .collect();
            let xdd = mat_vec(&md.a, &xd);
            let posf = |node: usize, s: &[f64], u: f64| -> f64 {
                (0..n).map(|j| sim.pos[(node, j)] * s[j]).sum::<f64>() + sim.pos_u[node] * u
            };
            let h = sim.h;
            let mut row = vec![t, h, posf(NODE_S, &x, h), posf(NODE_U, &x, h)];
            if let Some(b) = b_pos {
                row.push(posf(b, &x, h));
            }
            row.push(posf(NODE_S, &xd, 0.0));
            row.push(posf(NODE_U, &xd, 0.0));
            if let Some(b) = b_vel {
                row.push(match &sim.b_vel {
                    Some(vel) => dot(vel, &x),
                    None => posf(b, &xd, 0.0),
                });
            }
            row.push(posf(NODE_S, &xdd, 0.0));
            row.push(posf(NODE_S, &x, h) - posf(NODE_U, &x, h));
            row.push(sim.kt * (posf(NODE_U, &x, h) - h));
            let c_active = match md.kind {
                Kind::Fixed => md.c_fixed,
                Kind::Slide { .. } => {
                    let sd = sim.slide.as_ref().expect("sliding implies slide data");
                    let phi = dot(&md.fdefs[SA].row, &x) + md.fdefs[SA].cst;
                    let vd = dot(&sd.d_row, &x) + sd.d_c;
                    sim.c_min + phi / vd
                }
            };
            row.push(c_active);
            for (c, v) in cols.iter_mut().zip(row) {
                c.push(v);
            }
        }
        History {
            columns: names.into_iter().zip(cols).collect(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn seed_on_off(b: f64, k2: f64) -> StepJob {
        let mut values = crate::model::default_values();
        values[Param::B.index()] = b;
        values[Param::K2.index()] = k2;
        StepJob {
            layout: Layout::preset("shen-isd").expect("preset"),
            values,
            law: Law::OnOff,
            sensor: Sensor::Suspension,
            height: 0.02,
            duration: 5.0,
            dt: crate::semiactive::DT,
        }
    }

    /// `reach_time` is a lower bound: a damped two-mode signal whose rate and curvature stay
    /// under the bounds given never closes the gap before it (dense sampling), and the
    /// bound is not trivially small (at least a tenth of the true time here).
    #[test]
    fn reach_time_never_passes_the_true_crossing() {
        for &(a1, w1, s1, a2, w2, s2, phase) in &[
            (1.0, 7.0, 1.2, 0.05, 70.0, 9.0, 0.3),
            (0.4, 10.0, 0.5, 0.3, 60.0, 15.0, 2.0),
            (1.0, 6.0, 2.0, 0.0, 1.0, 1.0, -1.0),
        ] {
            let f = |t: f64| {
                a1 * (-s1 * t).exp() * (w1 * t + phase).sin()
                    + a2 * (-s2 * t).exp() * (w2 * t).cos()
            };
            let df = |t: f64| (f(t + 1e-7) - f(t - 1e-7)) / 2e-7;
            // Bounds of |f'| and |f''| for t ≥ 0 as the engine forms them (|w| |λ|^p).
            let l1 = (s1 * s1 + w1 * w1).sqrt();
            let l2 = (s2 * s2 + w2 * w2).sqrt();
            let m1 = a1 * l1 + a2 * l2;
            let m2 = a1 * l1 * l1 + a2 * l2 * l2;
            for &level in &[-0.5, 0.0, 0.3] {
                let (f0, d0) = (f(0.0), df(0.0));
                if (f0 - level).abs() < 1e-3 {
                    continue;
                }
                let side = (f0 - level).signum();
                let room = (f0 - level).abs();
                let bound = reach_time(room, -side * d0, m1, m2);
                let first = (1..200_000)
                    .map(|k| k as f64 * 1e-5)
                    .find(|&t| (f(t) - level) * side <= 0.0)
                    .unwrap_or(f64::INFINITY);
                assert!(
                    bound <= first,
                    "level {level}: bound {bound} > crossing {first}"
                );
                if first.is_finite() {
                    assert!(
                        bound >= 0.1 * first,
                        "level {level}: bound {bound} vs {first}"
                    );
                }
            }
        }
    }

    #[test]
    fn hermite_range_bounds_a_dense_sampling_of_the_cubic() {
        for &(f0, f1, d0, d1) in &[
            (1.0, 1.0, -3.0, 3.0),
            (-0.2, 0.5, 0.1, -4.0),
            (0.0, 0.0, 1.0, 1.0),
            (2.0, -1.0, -3.0, -3.0),
        ] {
            let a = 2.0 * f0 + d0 - 2.0 * f1 + d1;
            let b = -3.0 * f0 - 2.0 * d0 + 3.0 * f1 - d1;
            let (lo, hi) = hermite_range(f0, f1, d0, d1);
            let (mut slo, mut shi) = (f64::INFINITY, f64::NEG_INFINITY);
            for i in 0..=10_000 {
                let t = i as f64 / 10_000.0;
                let v = ((a * t + b) * t + d0) * t + f0;
                slo = slo.min(v);
                shi = shi.max(v);
            }
            assert!(
                lo <= slo + 1e-15 && (lo - slo).abs() < 1e-7,
                "{lo} vs {slo}"
            );
            assert!(
                hi >= shi - 1e-15 && (hi - shi).abs() < 1e-7,
                "{hi} vs {shi}"
            );
        }
    }

    /// The series inerter–damper between its limits: at b = 0 the branch carries no force
    /// (the conventional suspension with c = 0, to rounding); with a huge b the inerter is
    /// rigid and the damper acts between the masses (the conventional suspension with c);
    /// and the exact path meets the RK4 path (c_min = c_max, skyhook) in between.
    #[test]
    fn series_inerter_meets_its_limits_and_the_rk4_path() {
        let job = |layout: &str, law: Law, b: f64, c: f64| {
            let mut j = seed_on_off(b, 1e4);
            j.layout = Layout::preset(layout).expect("preset");
            j.law = law;
            j.values[Param::C.index()] = c;
            j
        };
        let m = |j: &StepJob| step_response(j).expect("runs").metrics;
        let free = m(&job("series-inerter", Law::Passive, 0.0, 944.0));
        close(
            &free,
            &m(&job("conventional", Law::Passive, 220.0, 0.0)),
            1e-12,
        );
        let rigid = m(&job("series-inerter", Law::Passive, 1e9, 944.0));
        close(
            &rigid,
            &m(&job("conventional", Law::Passive, 220.0, 944.0)),
            1e-4,
        );
        // The exact path against RK4 on the same network: skyhook with a closed band is
        // the passive damper at that value.
        let exact = m(&job("series-inerter", Law::Passive, 220.0, 944.0));
        let mut rk = job("series-inerter", Law::Skyhook, 220.0, 944.0);
        rk.values[Param::CMin.index()] = 944.0;
        rk.values[Param::CMax.index()] = 944.0;
        let rk = crate::semiactive::step_metrics(&rk).expect("runs");
        close(&rk, &exact, 1e-8);
        // The on-off law switches on the damper's own stroke, a velocity row here.
        let mut on = job("series-inerter", Law::OnOff, 220.0, 944.0);
        on.sensor = Sensor::Damper;
        let on = m(&on);
        assert!(on.switches > 0 && on.zs_peak < exact.zs_peak, "{on:?}");
    }

    /// zs_peak, acc_rms, travel_peak and tyre_force_rms of `a` within `tol` relative of `b`.
    fn close(a: &StepMetrics, b: &StepMetrics, tol: f64) {
        for (x, y) in [
            (a.zs_peak, b.zs_peak),
            (a.acc_rms, b.acc_rms),
            (a.travel_peak, b.travel_peak),
            (a.tyre_force_rms, b.tyre_force_rms),
        ] {
            assert!((x - y).abs() <= tol * y.abs(), "{x} vs {y} (tol {tol})");
        }
    }

    fn on_off(layout: &str, dead_band: f64) -> StepJob {
        let mut job = seed_on_off(220.0, 1e4);
        job.layout = Layout::preset(layout).expect("preset");
        job.values[Param::DeadBand.index()] = dead_band;
        job
    }

    /// The dead band's limits: a vanishing band is the on-off law (metrics within 1e-6,
    /// settling within 1e-4 s), a band wider than any relative velocity is the passive
    /// damper at c_min (to rounding), and a band in between switches less.
    #[test]
    fn dead_band_reaches_the_on_off_and_passive_limits() {
        for layout in ["shen-isd", "conventional"] {
            let base = step_response(&on_off(layout, 0.0)).expect("runs").metrics;
            let tiny = step_response(&on_off(layout, 1e-9)).expect("runs").metrics;
            close(&tiny, &base, 1e-6);
            assert!((tiny.settling_time - base.settling_time).abs() <= 1e-4);
            let wide = step_response(&on_off(layout, 10.0)).expect("runs").metrics;
            let mut passive = on_off(layout, 0.0);
            passive.law = Law::Passive;
            passive.values[Param::C.index()] = passive.values[Param::CMin.index()];
            let p = step_response(&passive).expect("runs").metrics;
            assert_eq!(wide.switches, 0);
            close(&wide, &p, 1e-12);
            assert!((wide.settling_time - p.settling_time).abs() <= 1e-12);
            let banded = step_response(&on_off(layout, 0.01)).expect("runs").metrics;
            assert!(banded.switches < base.switches, "{layout}: {banded:?}");
        }
    }

    /// Sliding on a band edge holds |v_rel| = v₀ exactly (the Taylor form of a mode whose
    /// travel grows linearly), and the switch decisions do not depend on the probe grid.
    #[test]
    fn dead_band_edges_slide_and_do_not_depend_on_the_probe_grid() {
        let job = on_off("conventional", 0.01);
        let r = step_response(&job).expect("runs");
        let sim = &r.sim;
        let vel = &sim.fdefs[VP].row;
        let mut edge = 0;
        for seg in r.segments.iter().filter(|s| {
            matches!(sim.mode(s.mode).kind, Kind::Slide { factor, .. } if factor == VP || factor == VM)
        }) {
            edge += 1;
            let md = sim.mode(seg.mode);
            let closed = Seg::new(md, &seg.x0, sim.delta);
            let mut x = vec![0.0; sim.nx];
            for k in 0..=8 {
                closed.state(md, seg.len * k as f64 / 8.0, &mut x);
                let v = dot(vel, &x);
                assert!((v.abs() - 0.01).abs() <= 1e-9, "t = {}: v_rel {v}", seg.t0);
            }
        }
        assert!(edge > 0, "no slide on a band edge");
        let base = with_probe_scale(&job, 1.0);
        for scale in [0.37, 0.61] {
            let m = with_probe_scale(&job, scale);
            assert_eq!((m.switches, m.sliding), (base.switches, base.sliding));
            assert!((m.acc_rms - base.acc_rms).abs() <= 1e-10 * base.acc_rms);
        }
    }

    fn with_probe_scale(job: &StepJob, scale: f64) -> StepMetrics {
        let mut sim = Sim::new(job).expect("builds");
        sim.delta *= scale;
        sim.run().expect("runs").metrics
    }

    /// Switch decisions must not depend on where the probes fall: these points have a
    /// switching factor that grazes zero for a few ms (a dip through zero and back inside
    /// one probe cell), found by the turn of its slope, not by luck of the grid.
    #[test]
    fn switching_does_not_depend_on_the_probe_grid() {
        for (b, k2) in [
            (220.0, 1e4),
            (306.666_666_666_666_63, 29_935.772_947),
            (517.142_857_142_857_1, 35_938.136_638),
            (913.333_333_333_333_4, 55_722.647_955),
        ] {
            let job = seed_on_off(b, k2);
            let base = with_probe_scale(&job, 1.0);
            for scale in [0.37, 0.61] {
                let m = with_probe_scale(&job, scale);
                assert_eq!(
                    (m.switches, m.sliding),
                    (base.switches, base.sliding),
                    "b={b} k2={k2} scale={scale}"
                );
                for (x, y) in [
                    (m.zs_peak, base.zs_peak),
                    (m.acc_rms, base.acc_rms),
                    (m.tyre_force_rms, base.tyre_force_rms),
                    (m.settling_time, base.settling_time),
                ] {
                    assert!(
                        (x - y).abs() <= 1e-10 * y.abs(),
                        "b={b} k2={k2}: {x} vs {y}"
                    );
                }
            }
        }
    }
}
