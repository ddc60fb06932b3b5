//! Frequency-domain response of a point's passive linear system: the transfer functions from
//! road displacement to body displacement, body acceleration, suspension travel and dynamic
//! tyre force, their exactly located peaks, their RMS over the band, and the modal table.
//!
//! Each frequency is one complex solve of the node-level dynamic stiffness
//! `(K − ω² M + iω C) X = r` (r: road forcing per metre). It stays valid for massless nodes
//! (b = 0, where M is singular) because nothing is inverted but the dynamic stiffness, which
//! is regular whenever the point has a static equilibrium. The system is a handful of nodes, so
//! the solve is a small Gaussian elimination with partial pivoting, tested against faer's LU.

// Small dense kernels: explicit indices read closer to the formulas.
#![allow(clippy::needless_range_loop)]

use faer::c64;

use crate::model::{Layout, Param, PhysicsError, StateSpace, Values, NODE_S, NODE_U};
use crate::numerics::dense::Scalar;
use crate::numerics::{Modal, ModalError};

/// Output names, in column order (`{o}_peak`, `{o}_peak_freq`, `{o}_band_rms`).
pub const OUTPUTS: [&str; 4] = crate::columns::FREQUENCY_OUTPUTS;

/// The frequency grid of a spec, Hz.
#[derive(Clone, Debug, PartialEq)]
pub struct FreqGrid {
    pub hz: Vec<f64>,
    pub log: bool,
    pub curves: bool,
    /// Trapezoid weights over the band divided by its width: band RMS² = Σ trap_i g_i².
    pub trap: Vec<f64>,
    /// The grid as angular frequencies, rad/s.
    pub w: Vec<f64>,
}

impl FreqGrid {
    /// `points` ≥ 2 frequencies from `f_min` to `f_max`, both included.
    pub fn new(f_min: f64, f_max: f64, points: usize, log: bool, curves: bool) -> FreqGrid {
        let last = (points - 1) as f64;
        let hz = (0..points)
            .map(|i| {
                let t = i as f64 / last;
                if i + 1 == points {
                    f_max
                } else if log {
                    f_min * (f_max / f_min).powf(t)
                } else {
                    f_min + (f_max - f_min) * t
                }
            })
            .collect::<Vec<f64>>();
        let span = hz[points - 1] - hz[0];
        let trap = (0..points)
            .map(|i| {
                let lo = if i == 0 { hz[0] } else { hz[i - 1] };
                let hi = if i + 1 == points { hz[i] } else { hz[i + 1] };
                0.5 * (hi - lo) / span
            })
            .collect();
        let w = hz.iter().map(|f| 2.0 * std::f64::consts::PI * f).collect();
        FreqGrid {
            hz,
            log,
            curves,
            trap,
            w,
        }
    }
}

/// The frequency metrics of one grid point (README: "Frequency-domain metrics").
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FreqMetrics {
    /// Per output: largest gain over the band, its frequency (Hz), RMS gain over the band.
    pub peak: [f64; 4],
    pub peak_freq: [f64; 4],
    pub band_rms: [f64; 4],
    /// Natural frequencies (Hz) and damping ratios, sorted by frequency.
    pub modal_freq: Vec<f64>,
    pub modal_damping: Vec<f64>,
}

/// Gains and phases (rad) on the grid, per output.
#[derive(Clone, Debug, Default)]
pub struct Curves {
    pub gain: [Vec<f64>; 4],
    pub phase: [Vec<f64>; 4],
}

#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum FreqError {
    #[error(transparent)]
    Physics(#[from] PhysicsError),
    #[error("the dynamic stiffness is singular at {0} Hz")]
    Singular(f64),
    #[error("no eigenvalues for the modal table")]
    Eigen,
    #[error("undamped mode at {0:.6} Hz inside the band: the gains are unbounded there")]
    Undamped(f64),
}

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
        let flat = |m: &faer::Mat<f64>| (0..n * n).map(|q| m[(q / n, q % n)]).collect();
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
}

impl PoleResidue {
    /// The zs, travel and tyre output rows over the state of a reduced state space
    /// (`z = pos·x + pos_u·z_r`) and their direct terms.
    fn outputs(ss: &StateSpace, kt: f64) -> ([Vec<f64>; 3], [f64; 3]) {
        let n = ss.a.nrows();
        let row = |node: usize| -> Vec<f64> { (0..n).map(|j| ss.pos[(node, j)]).collect() };
        let (rs, ru) = (row(NODE_S), row(NODE_U));
        let rows = [
            rs.clone(),
            rs.iter().zip(&ru).map(|(x, y)| x - y).collect(),
            ru.iter().map(|x| x * kt).collect(),
        ];
        let (ps, pu) = (ss.pos_u[NODE_S], ss.pos_u[NODE_U]);
        (rows, [ps, ps - pu, kt * (pu - 1.0)])
    }

    /// The zs, travel and tyre outputs of a reduced state space from its modal form.
    fn of_state_space(modal: &Modal, ss: &StateSpace, kt: f64) -> PoleResidue {
        let (rows, direct) = PoleResidue::outputs(ss, kt);
        PoleResidue::new(modal, &ss.g, &rows, direct)
    }

    fn empty(direct: [f64; 3]) -> PoleResidue {
        PoleResidue {
            real: vec![],
            pairs: vec![],
            direct,
            poles: vec![],
        }
    }

    /// Adds pole λ (with its conjugate if `pair`) with residue `res` per output row.
    fn push(&mut self, l: c64, pair: bool, res: [c64; 3]) {
        self.poles.push((l, pair, res));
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
    fn from_eigenvalues(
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
        for &l in lam {
            if l.im < 0.0 {
                continue;
            }
            let pair = l.im > 0.0;
            let (v, w) = crate::numerics::eigen::eigenvectors(a, n, l, scale, true)?;
            let wv: c64 = w.iter().zip(&v).map(|(a, b)| a * b).sum();
            let cond = 1.0 / wv.norm();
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
    fn slope_bound(&self, r: usize, lo: f64, hi: f64) -> f64 {
        let mut s = 0.0;
        for (l, pair, res) in &self.poles {
            // The pair's other residue is the conjugate: the same modulus.
            let m = res.map(|r| r.norm());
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
    fn gain_sq(&self, w: f64, o: usize) -> f64 {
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
    fn on_grid(&self, w: &[f64], sq: &mut [Vec<f64>; 4], phase: Option<&mut [Vec<f64>; 4]>) {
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
    fn on_grid_portable(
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
enum Evaluator {
    Poles(PoleResidue),
    Direct(Frf),
}

impl Evaluator {
    /// Squared gain `o` (index into OUTPUTS) at `hz`.
    fn gain_sq(&self, hz: f64, o: usize) -> f64 {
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

/// The indices i where `g[i]` is at least both neighbours (a band edge needs only its one
/// neighbour), ascending. Interior cells are screened eight at a time without branches, as
/// almost none of them is a maximum.
fn local_maxima(g: &[f64]) -> Vec<usize> {
    let n = g.len();
    let mut out = vec![];
    if n < 2 {
        out.extend(0..n);
        return out;
    }
    if g[0] >= g[1] {
        out.push(0);
    }
    // Cell i + 1 against its neighbours i and i + 2.
    let (left, mid, right) = (&g[..n - 2], &g[1..n - 1], &g[2..]);
    const L: usize = 8;
    let whole = mid.len() / L * L;
    let is_max = |i: usize| mid[i] >= left[i] && mid[i] >= right[i];
    for base in (0..whole).step_by(L) {
        let cell = |s: &[f64]| -> [f64; L] { s[base..base + L].try_into().unwrap() };
        let (l, m, r) = (cell(left), cell(mid), cell(right));
        let mut hit = 0u32;
        for k in 0..L {
            hit |= ((m[k] >= l[k]) & (m[k] >= r[k])) as u32;
        }
        if hit != 0 {
            out.extend((base..base + L).filter(|&i| is_max(i)).map(|i| i + 1));
        }
    }
    out.extend((whole..mid.len()).filter(|&i| is_max(i)).map(|i| i + 1));
    if g[n - 1] >= g[n - 2] {
        out.push(n - 1);
    }
    out
}

/// Σ t_i g_i, summed in eight interleaved partial sums combined pairwise: a fixed order
/// (the same bits on every run and thread count) that does not wait on one running total.
fn weighted_sum(g: &[f64], t: &[f64]) -> f64 {
    const L: usize = 8;
    let mut acc = [0.0f64; L];
    let (gc, tc) = (g.chunks_exact(L), t.chunks_exact(L));
    let (gr, tr) = (gc.remainder(), tc.remainder());
    for (gs, ts) in gc.zip(tc) {
        for k in 0..L {
            acc[k] += gs[k] * ts[k];
        }
    }
    for (k, (x, w)) in gr.iter().zip(tr).enumerate() {
        acc[k] += x * w;
    }
    ((acc[0] + acc[4]) + (acc[2] + acc[6])) + ((acc[1] + acc[5]) + (acc[3] + acc[7]))
}

/// Refines a local maximum of `f` bracketed by a < b < c with f(b) ≥ f(a), f(c): successive
/// parabolic interpolation, with a golden-section step whenever the bracket stops shrinking.
/// Stops at a bracket of 1e-9 relative, or when the parabola's vertex moves less than 1e-10 of
/// the frequency: a smooth maximum is then exact to rounding in value.
/// The bracket comes with its values, which the grid already holds.
fn refine_max(
    f: &mut impl FnMut(f64) -> f64,
    (mut a, mut fa): (f64, f64),
    (mut b, mut fb): (f64, f64),
    (mut c, mut fc): (f64, f64),
) -> (f64, f64) {
    const G: f64 = 0.381_966_011_250_105_1;
    let mut slow = 0;
    for _ in 0..100 {
        let width = c - a;
        if width <= 1e-9 * b.abs() {
            break;
        }
        let (p, q) = ((b - a) * (fb - fc), (b - c) * (fb - fa));
        let den = p - q;
        let mut x = if den != 0.0 {
            b - 0.5 * ((b - a) * p - (b - c) * q) / den
        } else {
            f64::NAN
        };
        // A parabola through a bracket this narrow models the peak to far below rounding
        // in value (its vertex error is ~ width² / the peak's own width).
        let narrow = width <= 1e-5 * b.abs();
        if (x - b).abs() <= 1e-10 * b.abs() {
            // The vertex sits on b: located to its resolution if the bracket is narrow.
            if narrow {
                break;
            }
            // Otherwise pin b between two close probes, which makes the bracket narrow.
            let d = (1e-6 * b.abs()).min(0.5 * (b - a)).min(0.5 * (c - b));
            let (fl, fr) = (f(b - d), f(b + d));
            if fl > fb && fl >= fr {
                (c, fc, b, fb) = (b, fb, b - d, fl);
            } else if fr > fb {
                (a, fa, b, fb) = (b, fb, b + d, fr);
            } else {
                (a, fa, c, fc) = (b - d, fl, b + d, fr);
            }
            continue;
        }
        // Once narrow, stop when the rise the parabola predicts above f(b),
        // −f[a,b,c]·(x − b)², is below 1e-14 of the value: b's value is then the maximum to
        // rounding (and its location known to about 1e-7 of the peak's width).
        if narrow {
            let curv = ((fc - fb) / (c - b) - (fb - fa) / (b - a)) / (c - a);
            if -curv * (x - b) * (x - b) <= 1e-14 * fb.abs() {
                break;
            }
        }
        let min_step = 1e-3 * width;
        if slow >= 2 || !(x > a + min_step && x < c - min_step) {
            x = if b - a > c - b {
                b - G * (b - a)
            } else {
                b + G * (c - b)
            };
            slow = 0;
        }
        let fx = f(x);
        if x < b {
            if fx > fb {
                (c, fc, b, fb) = (b, fb, x, fx);
            } else {
                (a, fa) = (x, fx);
            }
        } else if fx > fb {
            (a, fa, b, fb) = (b, fb, x, fx);
        } else {
            (c, fc) = (x, fx);
        }
        if c - a > 0.7 * width {
            slow += 1;
        }
    }
    (b, fb)
}

/// The spectrum of a point's passive state matrix (damper value `c`) and, unless the matrix
/// is (nearly) defective, its transfer functions from road displacement in pole–residue
/// form: eigenvalues by the small solver, residues from left and right eigenvectors; where
/// the small solver fails, faer's eigendecomposition through the modal form.
pub(crate) fn point_poles(
    layout: &Layout,
    values: &Values,
    c: f64,
) -> Result<(Vec<c64>, Option<PoleResidue>), FreqError> {
    let ss = &StateSpace::of_point(layout, values, c)?;
    let n = ss.a.nrows();
    let kt = layout.tyre_stiffness(values);
    let flat: Vec<f64> = (0..n * n).map(|q| ss.a[(q / n, q % n)]).collect();
    Ok(match crate::numerics::eigen::small_eigenvalues(&flat, n) {
        Some(lam) => {
            let (rows, direct) = PoleResidue::outputs(ss, kt);
            let pr = PoleResidue::from_eigenvalues(&flat, n, &lam, &ss.g, &rows, direct);
            (lam, pr)
        }
        None => match Modal::new(ss.a.clone(), ss.g.clone(), vec![0.0; n]) {
            Ok(m) => (m.lam.clone(), Some(PoleResidue::of_state_space(&m, ss, kt))),
            Err(ModalError::Defective { lam, .. }) => (lam, None),
            Err(ModalError::Eigen) => return Err(FreqError::Eigen),
        },
    })
}

/// Per-worker buffers of the frequency job, reused from point to point.
#[derive(Default)]
pub struct FreqScratch {
    /// Squared gains over the grid.
    sq: [Vec<f64>; 4],
    phase: [Vec<f64>; 4],
}

/// Computes the frequency metrics of one point, and the curves if `curves`.
pub fn frequency_response(
    layout: &Layout,
    values: &Values,
    grid: &FreqGrid,
    curves: bool,
    scratch: &mut FreqScratch,
) -> Result<(FreqMetrics, Option<Curves>), FreqError> {
    let c = values[Param::C.index()];
    let (lam, poles) = point_poles(layout, values, c)?;
    let (modal_freq, modal_damping) = modal_rows(&lam);
    // An undamped mode inside the band makes the peaks infinite: a status, not a number.
    let (lo, hi) = (grid.hz[0], grid.hz[grid.hz.len() - 1]);
    for (f, z) in modal_freq.iter().zip(&modal_damping) {
        if *z <= 1e-12 && *f >= lo && *f <= hi {
            return Err(FreqError::Undamped(*f));
        }
    }
    let ev = match poles {
        Some(p) => Evaluator::Poles(p),
        None => Evaluator::Direct(Frf::new(layout, values)),
    };
    let hz = &grid.hz;
    let FreqScratch { sq, phase } = scratch;
    match &ev {
        Evaluator::Poles(p) => {
            p.on_grid(&grid.w, sq, curves.then_some(phase));
        }
        Evaluator::Direct(frf) => {
            let mut a = vec![c64::new(0.0, 0.0); frf.nodes() * frf.nodes()];
            let mut x = vec![c64::new(0.0, 0.0); frf.nodes()];
            sq.iter_mut().chain(phase.iter_mut()).for_each(Vec::clear);
            for &f in hz {
                let h = frf
                    .response(f, &mut a, &mut x)
                    .ok_or(FreqError::Singular(f))?;
                for o in 0..4 {
                    sq[o].push(h[o].norm_sqr());
                    if curves {
                        phase[o].push(h[o].arg());
                    }
                }
            }
        }
    }
    // Peaks are searched on the squared gains (the same maxima) and rooted once. Local
    // maxima are refined highest first; one whose cell provably stays below the best
    // refined value so far (grid value plus a slope bound times the distance to the
    // nearest grid point) cannot hold the peak and is skipped.
    let w = &grid.w;
    let mut m = FreqMetrics::default();
    for o in 0..4 {
        let g = &sq[o];
        let mut at = |f: f64| -> f64 { ev.gain_sq(f, o) };
        let last = g.len() - 1;
        let mut best = (hz[0], g[0]);
        let mut cands = local_maxima(g);
        cands.sort_by(|&i, &j| g[j].total_cmp(&g[i]).then(i.cmp(&j)));
        for (rank, i) in cands.into_iter().enumerate() {
            let (il, ir) = (i.saturating_sub(1), (i + 1).min(last));
            if rank > 0 {
                if let Evaluator::Poles(p) = &ev {
                    let (lo, hi) = (w[il], w[ir]);
                    let h = 0.5 * (w[i] - w[il]).max(w[ir] - w[i]);
                    let row = [0, 0, 1, 2][o];
                    let src = if o == 1 { &sq[0] } else { g };
                    let top = src[il].max(src[i]).max(src[ir]).sqrt();
                    let mut sup = top + p.slope_bound(row, lo, hi) * h;
                    if o == 1 {
                        sup *= hi * hi;
                    }
                    if sup * sup * (1.0 + 1e-9) < best.1 {
                        continue;
                    }
                }
            }
            let (fp, vp) = if i == 0 || i == last {
                // A band edge above its neighbour is the maximum unless a hump hides
                // inside the edge cell: look at its middle, refine only if it is higher.
                let (lo, hi) = if i == 0 { (0, 1) } else { (last - 1, last) };
                let mid = 0.5 * (hz[lo] + hz[hi]);
                let fm = at(mid);
                if fm > g[i] {
                    refine_max(&mut at, (hz[lo], g[lo]), (mid, fm), (hz[hi], g[hi]))
                } else {
                    (hz[i], g[i])
                }
            } else {
                refine_max(
                    &mut at,
                    (hz[i - 1], g[i - 1]),
                    (hz[i], g[i]),
                    (hz[i + 1], g[i + 1]),
                )
            };
            if vp > best.1 || (vp == best.1 && fp < best.0) {
                best = (fp, vp);
            }
        }
        m.peak[o] = best.1.sqrt();
        m.peak_freq[o] = best.0;
        m.band_rms[o] = weighted_sum(g, &grid.trap).sqrt();
    }
    m.modal_freq = modal_freq;
    m.modal_damping = modal_damping;
    let curves = curves.then(|| Curves {
        gain: sq.clone().map(|g| g.into_iter().map(f64::sqrt).collect()),
        phase: phase.clone(),
    });
    Ok((m, curves))
}

/// Natural frequencies and damping ratios of the passive state matrix, sorted by frequency.
/// An oscillatory pair λ = −ζω_n ± iω_n√(1−ζ²) gives ω_n/2π (the undamped natural frequency,
/// Hz) and ζ = −Re λ/|λ|, once. A real eigenvalue λ = −a (a first-order node, or half of an
/// overdamped pair) gives its corner frequency a/2π and damping 1 by convention.
fn modal_rows(lam: &[c64]) -> (Vec<f64>, Vec<f64>) {
    let scale = lam.iter().map(|l| l.norm()).fold(1.0, f64::max);
    let mut rows: Vec<(f64, f64)> = vec![];
    for l in lam {
        let w = l.norm();
        if l.im.abs() > 1e-12 * scale {
            if l.im > 0.0 {
                rows.push((w / (2.0 * std::f64::consts::PI), 0.0 - l.re / w));
            }
        } else {
            rows.push((w / (2.0 * std::f64::consts::PI), 1.0));
        }
    }
    rows.sort_by(|p, q| p.0.total_cmp(&q.0));
    rows.into_iter().unzip()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::PointModel;
    use faer::linalg::solvers::Solve;
    use faer::Mat;

    #[test]
    fn pole_residue_form_matches_the_direct_solve() {
        for (layout, b) in [
            ("shen-isd", 220.0),
            ("shen-isd", 0.0),
            ("conventional", 0.0),
        ] {
            let layout = Layout::preset(layout).unwrap();
            let mut v = crate::model::default_values();
            v[Param::B.index()] = b;
            let pm = PointModel::new(&layout, &v, &[v[Param::C.index()]]).unwrap();
            let ss = &pm.modes[0];
            let n = ss.a.nrows();
            let modal = Modal::new(ss.a.clone(), ss.g.clone(), vec![0.0; n]).unwrap();
            let kt = layout.tyre_stiffness(&v);
            let pr = PoleResidue::of_state_space(&modal, ss, kt);
            // The production path: residues from left and right eigenvectors.
            let flat: Vec<f64> = (0..n * n).map(|q| ss.a[(q / n, q % n)]).collect();
            let lam = crate::numerics::eigen::small_eigenvalues(&flat, n).unwrap();
            let (rows, direct) = PoleResidue::outputs(ss, kt);
            let fast = PoleResidue::from_eigenvalues(&flat, n, &lam, &ss.g, &rows, direct).unwrap();
            let frf = Frf::new(&layout, &v);
            let mut a = vec![c64::new(0.0, 0.0); frf.nodes() * frf.nodes()];
            let mut x = vec![c64::new(0.0, 0.0); frf.nodes()];
            let hz: Vec<f64> = (0..400).map(|k| 0.05 * 1.02f64.powi(k)).collect();
            let w: Vec<f64> = hz.iter().map(|f| 2.0 * std::f64::consts::PI * f).collect();
            let mut sq: [Vec<f64>; 4] = Default::default();
            pr.on_grid(&w, &mut sq, None);
            for (k, &f) in hz.iter().enumerate() {
                let want = frf.response(f, &mut a, &mut x).unwrap().map(|z| z.norm());
                for o in 0..4 {
                    let tol = 1e-9 * want[o].max(1e-300);
                    let grid = sq[o][k].sqrt();
                    assert!(
                        (grid - want[o]).abs() <= tol,
                        "{o} at {f} Hz: {grid} vs {}",
                        want[o]
                    );
                    // The grid and the one-gain evaluation used by the refinement are one
                    // formula in one order: the refined peaks agree with the grid to the bit.
                    assert_eq!(
                        pr.gain_sq(w[k], o).to_bits(),
                        sq[o][k].to_bits(),
                        "{o} at {f} Hz"
                    );
                    let g = fast.gain_sq(w[k], o).sqrt();
                    assert!(
                        (g - want[o]).abs() <= tol,
                        "{o} at {f} Hz: {g} vs {}",
                        want[o]
                    );
                }
            }
            // The vector-unit builds of the grid loop against the portable one, bit for bit.
            let mut portable: [Vec<f64>; 4] = Default::default();
            let mut ph: [Vec<f64>; 4] = Default::default();
            let mut ph_portable: [Vec<f64>; 4] = Default::default();
            pr.on_grid_portable(&w, &mut portable, Some(&mut ph_portable));
            pr.on_grid(&w, &mut sq, Some(&mut ph));
            let bits = |v: &[Vec<f64>; 4]| -> Vec<u64> {
                v.iter().flatten().map(|x| x.to_bits()).collect()
            };
            assert_eq!(bits(&sq), bits(&portable));
            assert_eq!(bits(&ph), bits(&ph_portable));
        }
    }

    #[test]
    fn slope_bound_bounds_the_sampled_slope() {
        // |d|H|/dω| ≤ |dH/dω| ≤ the bound, on cells across the band, for each output row.
        for (layout, b, c) in [
            ("shen-isd", 220.0, 944.0),
            ("shen-isd", 800.0, 150.0),
            ("conventional", 0.0, 944.0),
        ] {
            let layout = Layout::preset(layout).unwrap();
            let mut v = crate::model::default_values();
            v[Param::B.index()] = b;
            v[Param::C.index()] = c;
            let pm = PointModel::new(&layout, &v, &[c]).unwrap();
            let ss = &pm.modes[0];
            let n = ss.a.nrows();
            let modal = Modal::new(ss.a.clone(), ss.g.clone(), vec![0.0; n]).unwrap();
            let pr = PoleResidue::of_state_space(&modal, ss, layout.tyre_stiffness(&v));
            for k in 0..60 {
                let lo = 0.5 * 1.1f64.powi(k);
                let hi = lo * 1.02;
                for r in 0..3 {
                    let bound = pr.slope_bound(r, lo, hi);
                    let o = [0, 2, 3][r];
                    let mut worst: f64 = 0.0;
                    for j in 0..200 {
                        let (x0, x1) = (
                            lo + (hi - lo) * j as f64 / 200.0,
                            lo + (hi - lo) * (j + 1) as f64 / 200.0,
                        );
                        let (g0, g1) = (pr.gain_sq(x0, o).sqrt(), pr.gain_sq(x1, o).sqrt());
                        worst = worst.max((g1 - g0).abs() / (x1 - x0));
                    }
                    assert!(
                        worst <= bound,
                        "row {r} on [{lo}, {hi}]: slope {worst} above {bound}"
                    );
                }
            }
        }
    }

    #[test]
    fn local_maxima_and_band_sums_match_the_plain_loops() {
        let g: Vec<f64> = (0..203)
            .map(|i| ((i as f64) * 0.37).sin() + if i % 17 == 0 { 0.5 } else { 0.0 })
            .collect();
        let mut flat = g.clone();
        flat[40..60].fill(1.0);
        for g in [
            g.clone(),
            flat,
            g[..9].to_vec(),
            g[..2].to_vec(),
            vec![3.0, 3.0],
        ] {
            let n = g.len();
            let want: Vec<usize> = (0..n)
                .filter(|&i| (i == 0 || g[i] >= g[i - 1]) && (i + 1 == n || g[i] >= g[i + 1]))
                .collect();
            assert_eq!(local_maxima(&g), want);
            let t: Vec<f64> = (0..n).map(|i| 1.0 / (1.0 + i as f64)).collect();
            let plain: f64 = g.iter().zip(&t).map(|(x, w)| x * w).sum();
            let fast = weighted_sum(&g, &t);
            assert!((fast - plain).abs() <= 1e-14 * plain, "{fast} vs {plain}");
        }
    }

    #[test]
    fn small_solve_matches_faer_lu() {
        let n = 3;
        let a = Mat::from_fn(n, n, |i, j| {
            c64::new(
                (i * 3 + j) as f64 - 4.0,
                if i == j { 0.7 } else { 0.1 * j as f64 },
            )
        });
        let b = Mat::from_fn(n, 1, |i, _| c64::new(1.0 + i as f64, -0.5));
        let want = a.partial_piv_lu().solve(&b);
        let mut af: Vec<c64> = (0..n * n).map(|q| a[(q / n, q % n)]).collect();
        let mut x: Vec<c64> = (0..n).map(|i| b[(i, 0)]).collect();
        assert!(small_solve(&mut af, &mut x, n));
        for i in 0..n {
            assert!((x[i] - want[(i, 0)]).norm() < 1e-13, "{i}");
        }
    }

    #[test]
    fn parabolic_refinement_finds_a_maximum_to_rounding() {
        // The value is exact; the location of a flat maximum only to ~√ε relative.
        for (a, b, c) in [(2.0, 2.25, 2.6), (2.29, 2.6, 3.0), (1.0, 2.31, 2.32)] {
            let mut f = |x: f64| 1.0 / (1.0 + 40.0 * (x - 2.3).powi(2));
            let (fa, fb, fc) = (f(a), f(b), f(c));
            let (x, v) = refine_max(&mut f, (a, fa), (b, fb), (c, fc));
            assert!((x - 2.3).abs() < 1e-7 && (v - 1.0).abs() < 1e-15, "{x} {v}");
        }
    }
}
