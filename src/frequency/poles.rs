//! The transfer functions of a point's linear system: the node-level solve
//! (K − ω²M + iωC) X = r ([`Frf`], the fallback and the tests' reference) and the
//! pole–residue form from the modal decomposition ([`PoleResidue`]), with the evaluator
//! that picks between them.

// Small dense kernels: explicit indices read closer to the formulas.
#![allow(clippy::needless_range_loop)]

use faer::c64;

use crate::model::{Layout, Param, StateSpace, Values, NODE_S, NODE_U};
use crate::numerics::dense::{on_stack_or_heap, Scalar};
use crate::numerics::{row_major, Modal};

/// The node-level model of one point for frequency responses (damper value c).
#[derive(Clone, Debug)]
pub struct Frf {
    n: usize,
    m: Vec<f64>,
    c: Vec<f64>,
    k: Vec<f64>,
    r: Vec<f64>,
    kt: f64,
}

impl Frf {
    pub fn new(layout: &Layout, values: &Values) -> Frf {
        let net = layout.assemble(values, values[Param::C.index()]);
        let n = net.r.len();
        let flat = |m: &faer::Mat<f64>| row_major(m.as_ref());
        Frf {
            n,
            m: flat(&net.m),
            c: flat(&net.c),
            k: flat(&net.k),
            r: net.r.clone(),
            kt: layout.tyre_stiffness(values),
        }
    }

    /// Node displacements per metre of road at `hz`, into `x` (scratch `a`: n × n).
    fn solve(&self, hz: f64, a: &mut [c64], x: &mut [c64]) -> bool {
        let n = self.n;
        let w = 2.0 * std::f64::consts::PI * hz;
        for q in 0..n * n {
            a[q] = c64::new(self.k[q] - w * w * self.m[q], w * self.c[q]);
        }
        for i in 0..n {
            x[i] = c64::new(self.r[i], 0.0);
        }
        small_solve(a, x, n)
    }

    /// The four transfer functions at `hz` (complex), or None where D(ω) is singular.
    pub fn response(&self, hz: f64, a: &mut [c64], x: &mut [c64]) -> Option<[c64; 4]> {
        if !self.solve(hz, a, x) {
            return None;
        }
        let w = 2.0 * std::f64::consts::PI * hz;
        let (s, u) = (x[NODE_S], x[NODE_U]);
        Some([s, s * (-w * w), s - u, (u - c64::new(1.0, 0.0)) * self.kt])
    }

    pub fn nodes(&self) -> usize {
        self.n
    }
}

/// (Re λ, |λ|², per output (n0, n1)) of a conjugate pole pair.
type PolePair = (f64, f64, [(f64, f64); 3]);

/// The transfer functions of one point in pole-residue form, from the modal decomposition of
/// its state matrix: `H_o(iω) = d_o + Σ_i r_{o,i} / (iω − λ_i)` (acceleration: −ω² H_zs).
/// Conjugate poles are summed as one real-coefficient pair, so each frequency costs a few
/// flops per pole and the grid loop runs over contiguous arrays. Tested against the direct
/// solve of the dynamic stiffness.
#[derive(Clone, Debug)]
pub struct PoleResidue {
    /// Real poles: (a, residue per output) with λ = a.
    real: Vec<(f64, [c64; 3])>,
    /// Pairs λ = a ± ib (b > 0): (a, |λ|², and per output the numerator coefficients
    /// (n0, n1) of `(n0 + n1 iω) / ((|λ|² − ω²) − 2a iω)`).
    pairs: Vec<PolePair>,
    direct: [f64; 3],
    /// Every pole once as computed (whether it stands for a conjugate pair) with its
    /// complex residue per output row: the slope bound and the H2 norms read these.
    poles: Vec<(c64, bool, [c64; 3])>,
    /// |residue| per output row of each entry of `poles`, for the slope bound.
    moduli: Vec<[f64; 3]>,
}

impl PoleResidue {
    /// The zs, travel and tyre output rows over the state of a reduced state space
    /// (`z = pos·x + pos_u·z_r`) and their direct terms.
    pub(super) fn outputs(ss: &StateSpace, kt: f64) -> ([Vec<f64>; 3], [f64; 3]) {
        let n = ss.a.nrows();
        let (s, u) = (
            |j: usize| ss.pos[(NODE_S, j)],
            |j: usize| ss.pos[(NODE_U, j)],
        );
        let rows = [
            (0..n).map(s).collect(),
            (0..n).map(|j| s(j) - u(j)).collect(),
            (0..n).map(|j| u(j) * kt).collect(),
        ];
        let (ps, pu) = (ss.pos_u[NODE_S], ss.pos_u[NODE_U]);
        (rows, [ps, ps - pu, kt * (pu - 1.0)])
    }

    /// The zs, travel and tyre outputs of a reduced state space from its modal form.
    pub(super) fn of_state_space(modal: &Modal, ss: &StateSpace, kt: f64) -> PoleResidue {
        let (rows, direct) = PoleResidue::outputs(ss, kt);
        PoleResidue::new(modal, &ss.g, &rows, direct)
    }

    fn empty(direct: [f64; 3]) -> PoleResidue {
        PoleResidue {
            real: vec![],
            pairs: vec![],
            direct,
            poles: vec![],
            moduli: vec![],
        }
    }

    /// Adds pole λ (with its conjugate if `pair`) with residue `res` per output row.
    fn push(&mut self, l: c64, pair: bool, res: [c64; 3]) {
        self.poles.push((l, pair, res));
        // Moduli for a bound, not a result: the plain root of the squares (not hypot).
        self.moduli.push(res.map(|r| r.norm_sqr().sqrt()));
        if pair {
            // r/(s − λ) + r̄/(s − λ̄) = (2 Re r · s − 2 Re(r λ̄)) / (s² − 2a s + |λ|²)
            let num = res.map(|r| (-2.0 * (r * l.conj()).re, 2.0 * r.re));
            self.pairs.push((l.re, l.norm_sqr(), num));
        } else {
            self.real.push((l.re, res));
        }
    }

    /// From the modal form of the passive state matrix (zs, travel, tyre rows over the state).
    fn new(modal: &Modal, g: &[f64], rows: &[Vec<f64>; 3], direct: [f64; 3]) -> PoleResidue {
        let n = modal.n;
        let mut pr = PoleResidue::empty(direct);
        for (&i, &mult) in modal.half.iter().zip(&modal.mult) {
            let ug: c64 = (0..n).map(|j| modal.vinv[i * n + j] * g[j]).sum();
            let res: [c64; 3] = std::array::from_fn(|o| {
                let cv: c64 = (0..n).map(|r| modal.v[r * n + i] * rows[o][r]).sum();
                cv * ug
            });
            pr.push(modal.lam[i], mult == 2.0, res);
        }
        pr
    }

    /// From the eigenvalues of the state matrix `a` (row-major n × n) alone: each residue is
    /// (c·v)(wᵀg)/(wᵀv) with the right and left eigenvectors v, w of its pole, both from
    /// one factorisation of A − μI, so no eigenvector matrix is inverted. None when a pole's
    /// condition 1/|wᵀv| (unit v, w) exceeds the modal form's limit (nearly defective), or
    /// when the spectrum is not simple pairs and reals.
    pub(super) fn from_eigenvalues(
        a: &[f64],
        n: usize,
        lam: &[c64],
        g: &[f64],
        rows: &[Vec<f64>; 3],
        direct: [f64; 3],
    ) -> Option<PoleResidue> {
        let scale = a.iter().fold(0.0f64, |m, v| m.max(v.abs())).max(1e-300);
        let mut pr = PoleResidue::empty(direct);
        let mut count = 0;
        const STACK: usize = 8;
        let (mut sv, mut sw) = ([c64::ZERO; STACK], [c64::ZERO; STACK]);
        let (mut hv, mut hw) = (vec![], vec![]);
        let v = on_stack_or_heap(&mut sv, &mut hv, n, c64::ZERO);
        let w = on_stack_or_heap(&mut sw, &mut hw, n, c64::ZERO);
        for &l in lam {
            if l.im < 0.0 {
                continue;
            }
            let pair = l.im > 0.0;
            if !crate::numerics::eigen::eigenvectors(a, n, l, scale, v, Some(&mut *w)) {
                return None;
            }
            let wv: c64 = w.iter().zip(v.iter()).map(|(a, b)| a * b).sum();
            let cond = 1.0 / wv.norm_sqr().sqrt();
            if !(cond.is_finite() && cond <= crate::numerics::modal::MAX_EIGENVECTOR_CONDITION) {
                return None;
            }
            let ug = w.iter().zip(g).map(|(a, b)| a * b).sum::<c64>() / wv;
            let res: [c64; 3] = std::array::from_fn(|o| {
                let cv: c64 = v.iter().zip(&rows[o]).map(|(a, b)| a * b).sum();
                cv * ug
            });
            pr.push(l, pair, res);
            count += if pair { 2 } else { 1 };
        }
        (count == n).then_some(pr)
    }

    /// Every pole with its residue per output row (zs, travel, tyre), conjugates included.
    pub(crate) fn full_poles(&self) -> Vec<(c64, [c64; 3])> {
        let mut out = Vec::with_capacity(2 * self.poles.len());
        for (l, pair, res) in &self.poles {
            out.push((*l, *res));
            if *pair {
                out.push((l.conj(), res.map(|r| r.conj())));
            }
        }
        out
    }

    /// An upper bound of |dH_r/dω| over ω ∈ [lo, hi] (rad/s, lo > 0) for output row `r`:
    /// Σ |r_k| / min |iω − λ_k|² over the poles, each conjugate counted, as
    /// dH/dω = −i Σ r_k / (iω − λ_k)². Infinite when a pole sits on the axis in range.
    pub(super) fn slope_bound(&self, r: usize, lo: f64, hi: f64) -> f64 {
        let mut s = 0.0;
        for ((l, pair, _), m) in self.poles.iter().zip(&self.moduli) {
            // The pair's other residue is the conjugate: the same modulus.
            let a2 = l.re * l.re;
            if *pair {
                // λ = a + ib: |iω − λ|² = a² + (ω − b)², its conjugate a² + (ω + b)².
                let b = l.im.abs();
                let d = if b < lo {
                    lo - b
                } else if b > hi {
                    b - hi
                } else {
                    0.0
                };
                s += m[r] * (1.0 / (a2 + d * d) + 1.0 / (a2 + (lo + b) * (lo + b)));
            } else {
                s += m[r] / (a2 + lo * lo);
            }
        }
        s
    }

    /// (re, im) of output row `r` (0 zs, 1 travel, 2 tyre) at ω (rad/s), with the grid
    /// loop's operations in the grid loop's order, so the same bits.
    fn at_row(&self, w: f64, r: usize) -> (f64, f64) {
        let mut h = (self.direct[r], 0.0);
        for (a, res) in &self.real {
            let inv = 1.0 / (a * a + w * w);
            let r = res[r];
            h.0 += (r.re * -a + r.im * w) * inv;
            h.1 += (r.im * -a - r.re * w) * inv;
        }
        for (a, l2, num) in &self.pairs {
            let (dr, di) = (l2 - w * w, -2.0 * a * w);
            let inv = 1.0 / (dr * dr + di * di);
            let (n0, n1) = num[r];
            let ni = n1 * w;
            h.0 += (n0 * dr + ni * di) * inv;
            h.1 += (ni * dr - n0 * di) * inv;
        }
        h
    }

    /// Squared gain `o` (index into OUTPUTS) at ω: the same bits as the grid's.
    pub(super) fn gain_sq(&self, w: f64, o: usize) -> f64 {
        let (re, im) = self.at_row(w, [0, 0, 1, 2][o]);
        let p = re * re + im * im;
        if o == 1 {
            let w2 = w * w;
            w2 * w2 * p
        } else {
            p
        }
    }

    /// Squared gains (and phases if asked) over the grid: blocks of frequencies on the
    /// stack, pole by pole over each block's contiguous arrays. On x86-64 the same loops are compiled
    /// a second time for the widest vector unit the processor reports (AVX-512 or AVX2) and
    /// picked at run time. Only lane-wise IEEE operations are vectorised (no fused
    /// multiply-add, no reassociation), so every path gives the same bits.
    pub(super) fn on_grid(
        &self,
        w: &[f64],
        sq: &mut [Vec<f64>; 4],
        phase: Option<&mut [Vec<f64>; 4]>,
    ) {
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx512f") {
                // SAFETY: the processor reports AVX-512F.
                return unsafe { self.on_grid_avx512(w, sq, phase) };
            }
            if std::arch::is_x86_feature_detected!("avx2") {
                // SAFETY: the processor reports AVX2.
                return unsafe { self.on_grid_avx2(w, sq, phase) };
            }
        }
        self.on_grid_portable(w, sq, phase)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f")]
    unsafe fn on_grid_avx512(
        &self,
        w: &[f64],
        sq: &mut [Vec<f64>; 4],
        phase: Option<&mut [Vec<f64>; 4]>,
    ) {
        self.on_grid_portable(w, sq, phase)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn on_grid_avx2(
        &self,
        w: &[f64],
        sq: &mut [Vec<f64>; 4],
        phase: Option<&mut [Vec<f64>; 4]>,
    ) {
        self.on_grid_portable(w, sq, phase)
    }

    #[inline(always)]
    pub(super) fn on_grid_portable(
        &self,
        w: &[f64],
        sq: &mut [Vec<f64>; 4],
        mut phase: Option<&mut [Vec<f64>; 4]>,
    ) {
        const B: usize = 64;
        // Every entry is overwritten below: only a new grid length needs a new buffer.
        for g in sq.iter_mut() {
            if g.len() != w.len() {
                g.clear();
                g.resize(w.len(), 0.0);
            }
        }
        if let Some(ph) = phase.as_deref_mut() {
            for p in ph.iter_mut() {
                p.clear();
            }
        }
        // Block buffers, every entry written before it is read.
        let mut re = [[0.0f64; B]; 3];
        let mut im = [[0.0f64; B]; 3];
        let (mut inv, mut dr, mut di) = ([0.0f64; B], [0.0f64; B], [0.0f64; B]);
        for (block, wb) in w.chunks(B).enumerate() {
            let m = wb.len();
            let base = block * B;
            for o in 0..3 {
                re[o][..m].fill(self.direct[o]);
                im[o][..m].fill(0.0);
            }
            for (a, res) in &self.real {
                for k in 0..m {
                    inv[k] = 1.0 / (a * a + wb[k] * wb[k]);
                }
                for o in 0..3 {
                    let r = res[o];
                    for k in 0..m {
                        re[o][k] += (r.re * -a + r.im * wb[k]) * inv[k];
                        im[o][k] += (r.im * -a - r.re * wb[k]) * inv[k];
                    }
                }
            }
            for (a, l2, num) in &self.pairs {
                for k in 0..m {
                    dr[k] = l2 - wb[k] * wb[k];
                    di[k] = -2.0 * a * wb[k];
                    inv[k] = 1.0 / (dr[k] * dr[k] + di[k] * di[k]);
                }
                for o in 0..3 {
                    let (n0, n1) = num[o];
                    for k in 0..m {
                        let ni = n1 * wb[k];
                        re[o][k] += (n0 * dr[k] + ni * di[k]) * inv[k];
                        im[o][k] += (ni * dr[k] - n0 * di[k]) * inv[k];
                    }
                }
            }
            // Squared moduli: peaks and band RMS need no square root.
            for (o, g) in [(0, 0), (1, 2), (2, 3)] {
                let dst = &mut sq[g][base..base + m];
                for k in 0..m {
                    dst[k] = re[o][k] * re[o][k] + im[o][k] * im[o][k];
                }
            }
            let (zs, acc) = {
                let (a, b) = sq.split_at_mut(1);
                (&a[0][base..base + m], &mut b[0][base..base + m])
            };
            for k in 0..m {
                let w2 = wb[k] * wb[k];
                acc[k] = w2 * w2 * zs[k];
            }
            if let Some(ph) = phase.as_deref_mut() {
                for k in 0..m {
                    let zs = im[0][k].atan2(re[0][k]);
                    ph[0].push(zs);
                    // −ω² Z_s: the phase of Z_s turned by π, kept in (−π, π].
                    ph[1].push(if zs > 0.0 {
                        zs - std::f64::consts::PI
                    } else {
                        zs + std::f64::consts::PI
                    });
                    ph[2].push(im[1][k].atan2(re[1][k]));
                    ph[3].push(im[2][k].atan2(re[2][k]));
                }
            }
        }
    }
}

/// Solves `a x = b` in place (b → x) by Gaussian elimination with partial pivoting; `a` is
/// destroyed. False when a pivot vanishes.
pub fn small_solve<T: Scalar>(a: &mut [T], b: &mut [T], n: usize) -> bool {
    let mut piv = [0usize; crate::numerics::dense::MAX_LU];
    crate::numerics::dense::lu_factor(a, &mut piv[..n], n) && {
        crate::numerics::dense::lu_solve(a, &piv[..n], b, n);
        true
    }
}

/// How the gains are evaluated: pole-residue form, or the direct solve of the dynamic
/// stiffness when the state matrix is (nearly) defective.
pub(super) enum Evaluator {
    Poles(PoleResidue),
    Direct(Frf),
}

impl Evaluator {
    /// Squared gain `o` (index into OUTPUTS) at `hz`.
    pub(super) fn gain_sq(&self, hz: f64, o: usize) -> f64 {
        match self {
            Evaluator::Poles(p) => p.gain_sq(2.0 * std::f64::consts::PI * hz, o),
            Evaluator::Direct(frf) => {
                let n = frf.nodes();
                let mut a = vec![c64::new(0.0, 0.0); n * n];
                let mut x = vec![c64::new(0.0, 0.0); n];
                frf.response(hz, &mut a, &mut x)
                    .map_or(f64::NAN, |h| h[o].norm_sqr())
            }
        }
    }
}
