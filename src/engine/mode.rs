//! A mode of the exact engine: an affine LTI system `x' = A x + g` with the functionals the
//! engine tracks over it (metrics and switching factors), in closed form — modal, or
//! cell-wise Taylor where the eigenvectors do not form a basis.

use std::cell::{OnceCell, RefCell};

use faer::{c64, Mat};

use super::guards::{CLUSTER_TOLERANCE, EQUILIBRIUM_RESIDUAL};
use crate::numerics::dense::checked_solve;
use crate::numerics::eigen::{eigenvalues, small_eigenvalues};
use crate::numerics::taylor::{augmented, taylor_cell};
use crate::numerics::{dot, row_major, Modal, ModalError};

/// A tracked functional of a mode (a metric's value or derivative, a switching factor, a
/// strut plane, a_w): an index into the mode's functionals and into every vector of their
/// values.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub(super) struct Fx(pub(super) usize);

impl Fx {
    /// The functional `k` places after this one (a factor's slope is built right after it).
    pub(super) fn after(self, k: usize) -> Fx {
        Fx(self.0 + k)
    }
}

impl<T> std::ops::Index<Fx> for [T] {
    type Output = T;
    fn index(&self, f: Fx) -> &T {
        &self[f.0]
    }
}

impl<T> std::ops::IndexMut<Fx> for [T] {
    fn index_mut(&mut self, f: Fx) -> &mut T {
        &mut self[f.0]
    }
}

impl<T> std::ops::Index<Fx> for Vec<T> {
    type Output = T;
    fn index(&self, f: Fx) -> &T {
        &self[f.0]
    }
}

impl<T> std::ops::IndexMut<Fx> for Vec<T> {
    fn index_mut(&mut self, f: Fx) -> &mut T {
        &mut self[f.0]
    }
}

// Tracked functionals: (position row, order of derivative).
/// A mode of one (phase, region) system, an index into its modes: c_min and c_max are
/// the fixed modes; from 2 on, a continuous law's targets or the sliding modes (built on
/// first use; a law has either targets or sliding modes, so they share the slots).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub(super) struct ModeId(pub(super) usize);

impl ModeId {
    /// The damper at c_min.
    pub(super) const MIN: ModeId = ModeId(0);
    /// The damper at c_max.
    pub(super) const MAX: ModeId = ModeId(1);
    /// The first slot after the fixed modes.
    const FIRST_BUILT: usize = 2;

    /// c_min or c_max (not a target nor a sliding mode).
    pub(super) fn is_fixed(self) -> bool {
        self.0 < Self::FIRST_BUILT
    }

    /// The fixed mode of damper state `on` (c_max when on).
    pub(super) fn fixed(on: bool) -> ModeId {
        if on {
            ModeId::MAX
        } else {
            ModeId::MIN
        }
    }

    /// The `k`-th built mode (a law's target, or the `k`-th listed sliding mode).
    pub(super) fn built(k: usize) -> ModeId {
        ModeId(Self::FIRST_BUILT + k)
    }
}

pub(super) const ZS: Fx = Fx(0);
pub(super) const ZS1: Fx = Fx(1);
pub(super) const ACC: Fx = Fx(2);
pub(super) const JERK: Fx = Fx(3);
pub(super) const TR: Fx = Fx(4);
pub(super) const TR1: Fx = Fx(5);
pub(super) const TY: Fx = Fx(6);
pub(super) const TY1: Fx = Fx(7);
pub(super) const VREL: Fx = Fx(8);
pub(super) const VREL1: Fx = Fx(9);
pub(super) const SA: Fx = Fx(10);
pub(super) const SB: Fx = Fx(11);
pub(super) const SA1: Fx = Fx(12);
pub(super) const SB1: Fx = Fx(13);
// The on-off law's dead band (fixed modes carry zero placeholders at SA..SB1): the
// relative velocity less and plus the band, v_rel ∓ v₀, as velocity rows, and their rates.
pub(super) const VP: Fx = Fx(14);
pub(super) const VM: Fx = Fx(15);
pub(super) const VP1: Fx = Fx(16);
pub(super) const VM1: Fx = Fx(17);
/// A mode on a linear piece takes the modal form only if its slowest rate is at least this
/// fraction of its fastest (the particular solution's cancellation then costs at most
/// ~1e4 rounding units of the motion over a probe step).
const RAMP_SPECTRAL_SPREAD: f64 = 1e-4;
/// Functionals every mode has before the sliding modes' own.
pub(super) const BASE: usize = 10;

/// The slopes of the on-off law's functionals (the rest are set where they are built).
pub(super) const ON_OFF_SLOPES: [(Fx, Fx); 6] = [
    (ZS1, ACC),
    (VREL, VREL1),
    (VP, VP1),
    (VM, VM1),
    (SA, SA1),
    (SB, SB1),
];

/// The functional holding an event factor's time derivative (to find where it turns).
pub(super) fn slope_of(md: &Mode, f: Fx) -> Fx {
    md.fdefs[f]
        .slope
        .expect("every event factor has its slope functional")
}

/// The sliding modes by (held factor, the other factor that ends them), at mode index
/// 2 + position.
pub(super) const SLIDES: [(Fx, Fx); 5] =
    [(ZS1, VREL), (VREL, ZS1), (VP, ZS1), (VM, ZS1), (ZS1, VM)];

/// A scalar output `row · x^(order) (+ cst when order = 0)`.
#[derive(Clone, Debug)]
pub(super) struct FDef {
    /// Shared between the modes of a point (cloning a mode's list is a reference count).
    pub(super) row: std::rc::Rc<[f64]>,
    pub(super) cst: f64,
    pub(super) order: u32,
    /// The functional holding this one's time derivative, where it is an event factor.
    pub(super) slope: Option<Fx>,
}

/// A functional `row · x^(order) (+ cst when order = 0)`.
pub(super) fn fdef(row: &[f64], cst: f64, order: u32) -> FDef {
    FDef {
        row: row.into(),
        cst,
        order,
        slope: None,
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Kind {
    Fixed,
    /// Sliding on factor `factor` (ZS1 or VREL), the other factor being `other`.
    Slide {
        factor: Fx,
        other: Fx,
    },
    /// A continuous law's target force (its k-th target).
    Target(usize),
}

pub(super) struct Mode {
    pub(super) a: Mat<f64>,
    pub(super) g: Vec<f64>,
    pub(super) xss: Vec<f64>,
    /// `xss` is the mode's equilibrium (A xss + g = 0 to rounding), so the derivatives of
    /// a functional are rows times the deviation x − xss (dead-band slides have none).
    pub(super) xss_valid: bool,
    pub(super) kind: Kind,
    /// Closed form: modal (diagonalisable modes) or cell-wise Taylor series of the augmented
    /// system (defective ones: sliding, where the inerter node becomes a double integrator).
    pub(super) repr: Repr,
    pub(super) nf: usize,
    pub(super) fdefs: Vec<FDef>,
    /// The damper value of a fixed mode (c_min for sliding modes).
    pub(super) c_fixed: f64,
    pub(super) events: Vec<Fx>,
    /// Derivative rows of the switching factors and events, for signs at an instant.
    pub(super) ders: Vec<Option<RefCell<DerRows>>>,
}

/// `y_k = r_k · x + c_k`, the k-th derivative of a functional at state x under a mode
/// (`r_k = row A^k`, `c_k = row A^{k−1} g`), with |row| |A|^k for a rounding scale. Orders
/// are built on demand: a sign is almost always read off the first one or two.
pub(super) struct DerRows {
    pub(super) first: usize,
    pub(super) n: usize,
    /// Orders 0..len: rows flat (k·n..), constants, and their absolute counterparts.
    pub(super) rows: Vec<f64>,
    pub(super) consts: Vec<f64>,
    pub(super) rows_abs: Vec<f64>,
    pub(super) consts_abs: Vec<f64>,
}

impl DerRows {
    /// Orders from the functional's own up to 2n + 3: past the order where a nonzero
    /// analytic function must show a nonzero derivative.
    pub(super) fn max_order(&self) -> usize {
        2 * self.n + 3
    }

    pub(super) fn new(f: &FDef, n: usize) -> DerRows {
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
    pub(super) fn order(
        &mut self,
        k: usize,
        a: &Mat<f64>,
        g: &[f64],
    ) -> (&[f64], f64, &[f64], f64) {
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

pub(super) enum Repr {
    Modal {
        modal: Box<Modal>,
        /// (row V) ∘ λ^order per functional, nf × n.
        cv: Vec<c64>,
        yss: Vec<f64>,
        /// |λ_k| over the half spectrum.
        lam_abs: Vec<f64>,
        /// e^{λ_k δ} and e^{Re λ_k δ} over the half spectrum for the run's probe step δ.
        steps: OnceCell<(Vec<c64>, Vec<f64>)>,
        /// On a linear piece of the road: the moving particular solution (the modal form
        /// is then of the network block, the ramp's two states after it).
        ramp: Option<Box<RampForm>>,
    },
    Taylor {
        /// Ã = [[A, g], [0, 0]] row-major, m = n + 1.
        aug: Vec<f64>,
        m: usize,
        /// Spectral radius and fastest oscillation of A (its eigenvalues exist even when
        /// its eigenvectors do not form a basis).
        rho: f64,
        omega: f64,
        /// The eigenvalues of A (empty where they could not be found).
        lam: Vec<c64>,
        /// Functional f over the augmented state: [row, cst].
        arows: Vec<Vec<f64>>,
    },
}

/// A mode on a linear piece of the road, whose last two states are the ramp exosystem
/// `w' = [[0, 1], [0, 0]] w` (w₁ the road's height, w₂ its rate): the network block
/// `x' = A x + B w + g` is solved in modal form around its moving particular solution
/// `x_p(τ) = p0 + p1 τ`, `p1 = w₂ e0`, `p0 = x0 + w₁ e0 + w₂ e1` with `x0 = −A⁻¹ g`,
/// `e0 = −A⁻¹ B₀` (the static deflection per metre of road) and `e1 = A⁻¹ (e0 − B₁)`.
/// A functional is then `c0 + c1 τ` plus exponentials.
pub(super) struct RampForm {
    pub(super) x0: Vec<f64>,
    pub(super) e0: Vec<f64>,
    pub(super) e1: Vec<f64>,
    /// Per functional (a, b, c): order 0 has c0 = a + w₁ b + w₂ c and c1 = w₂ b; order 1
    /// has c0 = w₂ b; higher orders have neither.
    pub(super) coef: Vec<[f64; 3]>,
}

impl RampForm {
    /// The network block (A, g) and the ramp's particular solution, where the block's A
    /// is invertible and the last two states are the ramp (else None: the Taylor form).
    fn new(a: &Mat<f64>, g: &[f64], fdefs: &[FDef]) -> Option<(Mat<f64>, Vec<f64>, RampForm)> {
        let full = a.nrows();
        let n = full.checked_sub(2)?;
        let is_ramp = (0..full).all(|j| {
            let (w1, w2) = (a[(n, j)], a[(n + 1, j)]);
            w1 == if j == n + 1 { 1.0 } else { 0.0 } && w2 == 0.0
        }) && g[n] == 0.0
            && g[n + 1] == 0.0;
        if !is_ramp {
            return None;
        }
        let an = Mat::from_fn(n, n, |i, j| a[(i, j)]);
        let gn = g[..n].to_vec();
        let col = |j: usize| -> Vec<f64> { (0..n).map(|i| a[(i, j)]).collect() };
        let neg = |v: Vec<f64>| -> Vec<f64> { v.into_iter().map(|x| -x).collect() };
        let x0 = neg(checked_solve(&an, &gn)?);
        let e0 = neg(checked_solve(&an, &col(n))?);
        let rhs: Vec<f64> = e0.iter().zip(col(n + 1)).map(|(e, b)| e - b).collect();
        let e1 = checked_solve(&an, &rhs)?;
        let coef = fdefs
            .iter()
            .map(|f| {
                let (rn, rw) = (&f.row[..n], &f.row[n..]);
                let cst = if f.order == 0 { f.cst } else { 0.0 };
                [
                    dot(rn, &x0) + cst,
                    dot(rn, &e0) + rw[0],
                    dot(rn, &e1) + rw[1],
                ]
            })
            .collect();
        Some((an, gn, RampForm { x0, e0, e1, coef }))
    }

    /// The particular solution's (c0, c1) of functional k from the ramp's state (w₁, w₂).
    pub(super) fn line(&self, f: &FDef, k: usize, w: [f64; 2]) -> (f64, f64) {
        let [a, b, c] = self.coef[k];
        match f.order {
            0 => (a + w[0] * b + w[1] * c, w[1] * b),
            1 => (w[1] * b, 0.0),
            _ => (0.0, 0.0),
        }
    }
}

impl Mode {
    /// The mode `x' = A x + g` with its functionals; `ramp`: its last two states are a
    /// profile's ramp exosystem (the network block is then modal around the moving
    /// particular solution where it can be, [`ramp_repr`]).
    #[allow(clippy::too_many_arguments)]
    pub(super) fn new(
        a: Mat<f64>,
        g: Vec<f64>,
        xss: Vec<f64>,
        kind: Kind,
        fdefs: Vec<FDef>,
        c_fixed: f64,
        events: Vec<Fx>,
        ramp: bool,
    ) -> Mode {
        let nf = fdefs.len();
        let xss_valid = {
            let n = a.nrows();
            (0..n).all(|i| {
                let (mut r, mut scale) = (g[i], g[i].abs());
                for j in 0..n {
                    r += a[(i, j)] * xss[j];
                    scale += (a[(i, j)] * xss[j]).abs();
                }
                r.abs() <= EQUILIBRIUM_RESIDUAL * scale
            })
        };
        let repr = match ramp.then(|| ramp_repr(&a, &g, kind, &fdefs)).flatten() {
            Some(r) => r,
            None => affine_repr(&a, &g, &xss, xss_valid, kind, &fdefs),
        };
        let ders = (0..nf)
            .map(|f| {
                (Fx(f) == ZS1 || Fx(f) == VREL || events.contains(&Fx(f)))
                    .then(|| RefCell::new(DerRows::new(&fdefs[f], a.nrows())))
            })
            .collect();
        Mode {
            a,
            g,
            xss,
            xss_valid,
            kind,
            repr,
            nf,
            fdefs,
            c_fixed,
            events,
            ders,
        }
    }

    /// The fastest oscillation, rad/s, of the eigenvalues that are not within
    /// `CLUSTER_TOLERANCE` of one in `skip` (a filter's poles, which no probe reads).
    pub(super) fn omega_max(&self, skip: &[c64]) -> f64 {
        let own = |l: &c64| {
            !skip
                .iter()
                .any(|s| (l - s).norm() <= CLUSTER_TOLERANCE * s.norm())
        };
        let fastest = |lam: &[c64]| {
            lam.iter()
                .filter(|l| own(l))
                .map(|l| l.im.abs())
                .fold(0.0, f64::max)
        };
        match &self.repr {
            Repr::Modal { modal, .. } if skip.is_empty() => modal.omega_max(),
            Repr::Modal { modal, .. } => fastest(&modal.lam),
            Repr::Taylor { omega, lam, .. } if skip.is_empty() || lam.is_empty() => *omega,
            Repr::Taylor { lam, .. } => fastest(lam),
        }
    }

    /// A rate scale of the mode (1/s): the largest eigenvalue modulus.
    pub(super) fn omega_scale(&self) -> f64 {
        match &self.repr {
            Repr::Modal { modal, .. } => modal.lam.iter().map(|l| l.norm()).fold(1.0, f64::max),
            Repr::Taylor { rho, .. } => rho.max(1.0),
        }
    }

    /// The probe step of a segment under the run's step δ: δ itself in the modal form, the
    /// Taylor cell (a δ/m with ρ h ≤ 1/2) otherwise.
    pub(super) fn probe_step(&self, delta: f64) -> f64 {
        match &self.repr {
            Repr::Modal { .. } => delta,
            Repr::Taylor { rho, .. } => taylor_cell(delta, *rho),
        }
    }
}

/// The modal form of a mode: each functional's row projected on the eigenvectors (times
/// λ^order) and its value at the equilibrium (rows may be longer than the modal block: a
/// ramp's states after it are not projected).
fn modal_repr(modal: Modal, fdefs: &[FDef]) -> Repr {
    let n = modal.n;
    let mut cv = Vec::with_capacity(fdefs.len() * n);
    let mut yss = Vec::with_capacity(fdefs.len());
    for f in fdefs {
        let proj = modal.project_row(&f.row);
        for (i, p) in proj.iter().enumerate() {
            cv.push(*p * modal.lam[i].powu(f.order));
        }
        yss.push(if f.order == 0 {
            dot(&f.row[..n], &modal.xss) + f.cst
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
        steps: OnceCell::new(),
        ramp: None,
    }
}

/// The modal form of a ramp mode's network block around the ramp's particular solution,
/// where the block is invertible and diagonalisable (a slide held on a dead band's edge,
/// or free masses, keep the Taylor form: None).
fn ramp_repr(a: &Mat<f64>, g: &[f64], kind: Kind, fdefs: &[FDef]) -> Option<Repr> {
    let secular = matches!(kind, Kind::Slide { factor, .. } if factor == VP || factor == VM);
    if secular {
        return None;
    }
    let (an, gn, rf) = RampForm::new(a, g, fdefs)?;
    if matches!(kind, Kind::Slide { .. }) {
        // A structurally defective slide keeps the Taylor form without the attempt.
        let flat: Vec<f64> = row_major(an.as_ref());
        if clustered(&small_eigenvalues(&flat, an.nrows())?) {
            return None;
        }
    }
    let x0 = rf.x0.clone();
    let modal = Modal::new(an, gn, x0).ok()?;
    // The particular solution grows as 1/|λ|² of the slowest mode, and the exponentials
    // cancel it at the segment's start: past this spread of the spectrum the difference
    // would lose the motion to rounding (the Taylor form has no such cancellation).
    let (lo, hi) = modal
        .lam
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(lo, hi), l| {
            (lo.min(l.norm()), hi.max(l.norm()))
        });
    // (A NaN spectrum fails too.)
    if lo.is_nan() || lo < RAMP_SPECTRAL_SPREAD * hi {
        return None;
    }
    let mut repr = modal_repr(modal, fdefs);
    if let Repr::Modal { ramp, .. } = &mut repr {
        *ramp = Some(Box::new(rf));
    }
    Some(repr)
}

/// The form of a mode on a fixed road level: modal around its equilibrium, or the Taylor
/// form of the augmented system where the eigenvectors do not form a basis or there is no
/// equilibrium.
fn affine_repr(
    a: &Mat<f64>,
    g: &[f64],
    xss: &[f64],
    xss_valid: bool,
    kind: Kind,
    fdefs: &[FDef],
) -> Repr {
    let spectrum = || eigenvalues(&row_major(a.as_ref()), a.nrows());
    // Sliding modes are often structurally defective (the inerter node becomes a
    // double integrator): a repeated eigenvalue sends them to the Taylor form without
    // the eigenvector attempt. So does a mode without an equilibrium (the free masses
    // of a tyre off the road), whose motion has a secular part.
    let defective = match kind {
        _ if !xss_valid => Some(spectrum().unwrap_or_default()),
        Kind::Fixed | Kind::Target(_) => None,
        Kind::Slide { .. } => spectrum().filter(|lam| {
            // Held at a dead band's edge the stroke runs at ±v₀, so the travel grows
            // linearly: no equilibrium on the surface, a secular term the modal form
            // (equilibrium plus exponentials) cannot hold.
            let secular =
                matches!(kind, Kind::Slide { factor, .. } if factor == VP || factor == VM);
            secular || clustered(lam)
        }),
    };
    let modal = match defective {
        Some(lam) => Err(ModalError::Defective {
            cond: f64::INFINITY,
            lam,
        }),
        None => Modal::new(a.clone(), g.to_vec(), xss.to_vec()),
    };
    match modal {
        Ok(modal) => modal_repr(modal, fdefs),
        Err(err) => {
            let n = a.nrows();
            let m = n + 1;
            let aug = augmented(a, g);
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
                aug: row_major(aug.as_ref()),
                m,
                rho,
                omega,
                lam,
                arows,
            }
        }
    }
}

/// Whether two eigenvalues lie within `CLUSTER_TOLERANCE` of the spectral radius: a mode
/// that is then treated as defective (the Taylor form, without the eigenvector attempt).
fn clustered(lam: &[c64]) -> bool {
    let scale = lam.iter().map(|l| l.norm()).fold(1.0, f64::max);
    (0..lam.len())
        .any(|i| (i + 1..lam.len()).any(|j| (lam[i] - lam[j]).norm() <= CLUSTER_TOLERANCE * scale))
}
