//! Station stepping: the pieces of a random road's record, all of one length h, stepped by
//! one exact transition each. Between two stations a mode is the LTI system
//! `z' = Ã z` on `z = [x; 1]` (`Ã = [[A, g], [0, 0]]`, the ramp's height and rate among
//! the states), so a piece maps `z₀` to `Φ z₀` with `Φ = e^{Ã h}`, and each integrated
//! square is the quadratic form `∫₀ʰ y² = z₀ᵀ W z₀`, `W = ∫₀ʰ e^{Ãᵀτ} c̃ᵀc̃ e^{Ãτ} dτ`
//! (`c̃ = [row, cst]`). Both are built once per (engine, mode) and reused along the record;
//! the squares are summed as `S = Σ z₀ z₀ᵀ` and read as `Σ_ij W_ij S_ij` where the march
//! reads its integrals.
//!
//! A piece is stepped so only where the segment engine would run it as one segment with no
//! event: the mode is fixed or a law's target (not sliding), no factor is on its plane, the
//! piece is no longer than the mode's probe step, and every event factor keeps its sign
//! through the piece by the engine's own argument — at most one turn between probes, so a
//! factor that is off zero at both ends dips through zero only if its rate points toward
//! zero at the start and away from it at the end. Every other piece (and every piece near
//! such doubt, by a margin of [`STATION_MARGIN`]) runs on the segment engine, so the
//! switch instants and slides are the engine's.
//!
//! `Φ` and `W` come from scaling and squaring: a Taylor series on `h / 2^s` with
//! `‖Ã h / 2^s‖ ≤ 1/2`, then `s` doublings `W ← W + Φᵀ W Φ`, `Φ ← Φ²` (sums of
//! positive semidefinite terms: no cancellation, whatever the stiffness).

use super::guards::STATION_MARGIN;
use super::mode::{slope_of, Fx, Kind, Mode, ModeId};
use crate::numerics::dense::Dense;
use crate::numerics::eigen::balance;

/// The Taylor start of the scaling and squaring: the norm of `Ã t₀` is at most this ...
const TAYLOR_START_NORM: f64 = 0.5;
/// ... and the series runs to this order (the next term is below 0.5¹⁷/17! ≈ 2e-20).
const TAYLOR_ORDER: usize = 16;
/// Two pieces are of one length when they differ by this many rounding units of their end
/// instant (a profile's instants are rounded products of its spacing).
const LENGTH_ULPS: f64 = 16.0;

/// A row over `z = [x; 1]` kept by its nonzero entries (an event factor's rows are sparse).
struct Sparse(Vec<(usize, f64)>);

impl Sparse {
    fn new(row: &[f64]) -> Sparse {
        Sparse(
            row.iter()
                .enumerate()
                .filter(|(_, v)| **v != 0.0)
                .map(|(j, &v)| (j, v))
                .collect(),
        )
    }

    /// The row's value at `z` and its rounding scale `Σ |r_j z_j|`.
    fn eval(&self, z: &[f64]) -> (f64, f64) {
        let (mut y, mut s) = (0.0, 0.0);
        for &(j, r) in &self.0 {
            let t = r * z[j];
            y += t;
            s += t.abs();
        }
        (y, s)
    }
}

/// One event factor's value and rate rows.
struct EventRows {
    value: Sparse,
    rate: Sparse,
}

/// The exact transition of one mode over one piece length, its squares' Gramians and the
/// running sum of the piece starts' outer products.
pub(super) struct Station {
    h: f64,
    n1: usize,
    /// `Φ` without its last row ([0 … 0 1]), column-major with `rows` = n rounded up to
    /// whole lanes of four (the pad rows zero): `x₁ = Φ z₀`.
    phi: Vec<f64>,
    rows: usize,
    /// The columns of `Φ` that are not zero.
    columns: Vec<usize>,
    /// Per integrated square: `(n + 1)²`, row-major, symmetric.
    grams: Vec<Vec<f64>>,
    events: Vec<EventRows>,
    /// `Σ z₀ z₀ᵀ` (row-major, `width` = n + 1 rounded up to whole lanes) since the last flush.
    sum: Vec<f64>,
    width: usize,
    pieces: u64,
}

/// The stations of one engine, one per mode index (built on first use).
#[derive(Default)]
pub(super) struct Stations {
    by_mode: Vec<Option<Station>>,
    /// `z₀ = [x; 1]` and `z₁` of the piece being stepped.
    z: Vec<f64>,
    z1: Vec<f64>,
    /// Pieces stepped so far (all modes).
    stepped: u64,
    /// The kernels' AVX2 build runs here.
    avx2: bool,
}

impl Stations {
    /// Adds every mode's pending squares to `ints` (the tracker's integrals) and clears them.
    pub(super) fn flush(&mut self, ints: &mut Vec<f64>) {
        for st in self.by_mode.iter_mut().flatten() {
            if st.pieces == 0 {
                continue;
            }
            let (n1, width) = (st.n1, st.width);
            if ints.len() < st.grams.len() {
                ints.resize(st.grams.len(), 0.0);
            }
            for (k, w) in st.grams.iter().enumerate() {
                let mut acc = 0.0;
                for i in 0..n1 {
                    for j in 0..n1 {
                        // The sum is kept from the diagonal on; below it, by symmetry.
                        let s = st.sum[i.min(j) * width + i.max(j)];
                        acc += w[i * n1 + j] * s;
                    }
                }
                ints[k] += acc;
            }
            st.sum.iter_mut().for_each(|v| *v = 0.0);
            st.pieces = 0;
        }
    }
}

/// `Ã = [[A, g], [0, 0]]`, row-major `(n + 1)²`.
fn augmented(md: &Mode) -> Vec<f64> {
    let n = md.a.nrows();
    let n1 = n + 1;
    let mut a = vec![0.0; n1 * n1];
    for i in 0..n {
        for j in 0..n {
            a[i * n1 + j] = md.a[(i, j)];
        }
        a[i * n1 + n] = md.g[i];
    }
    a
}

/// `a b` for row-major square matrices of order `n` (the numerics' small dense product).
fn matmul(a: &[f64], b: &[f64], n: usize) -> Vec<f64> {
    let dense = |d: &[f64]| Dense {
        rows: n,
        cols: n,
        d: d.to_vec(),
    };
    dense(a).mul(&dense(b)).d
}

/// `Φ = e^{Ã h}` (row-major) and, per row `c̃`, `W = ∫₀ʰ e^{Ãᵀτ} c̃ᵀ c̃ e^{Ãτ} dτ`.
fn transition(at: &[f64], n1: usize, h: f64, rows: &[Vec<f64>]) -> (Vec<f64>, Vec<Vec<f64>>) {
    let norm = (0..n1)
        .map(|i| (0..n1).map(|j| at[i * n1 + j].abs()).sum::<f64>())
        .fold(0.0, f64::max);
    let mut s = 0;
    while norm * h / f64::powi(2.0, s) > TAYLOR_START_NORM {
        s += 1;
    }
    let t0 = h / f64::powi(2.0, s);
    let scaled: Vec<f64> = at.iter().map(|v| v * t0).collect();
    // Φ(t₀) = Σ (Ã t₀)^j / j!.
    let mut phi = vec![0.0; n1 * n1];
    let mut term = vec![0.0; n1 * n1];
    for i in 0..n1 {
        term[i * n1 + i] = 1.0;
    }
    for j in 0..=TAYLOR_ORDER {
        for (p, t) in phi.iter_mut().zip(&term) {
            *p += t;
        }
        if j < TAYLOR_ORDER {
            term = matmul(&term, &scaled, n1);
            let inv = 1.0 / (j + 1) as f64;
            term.iter_mut().for_each(|v| *v *= inv);
        }
    }
    // W(t₀) = Σ_jl b_jᵀ b_l t₀ / (j + l + 1), b_j = c̃ (Ã t₀)^j / j!.
    let mut grams: Vec<Vec<f64>> = rows
        .iter()
        .map(|c| {
            let mut bs: Vec<Vec<f64>> = Vec::with_capacity(TAYLOR_ORDER + 1);
            let mut b = c.clone();
            for j in 0..=TAYLOR_ORDER {
                bs.push(b.clone());
                let mut next = vec![0.0; n1];
                for (k, &bk) in b.iter().enumerate() {
                    if bk != 0.0 {
                        for (nx, s) in next.iter_mut().zip(&scaled[k * n1..(k + 1) * n1]) {
                            *nx += bk * s;
                        }
                    }
                }
                let inv = 1.0 / (j + 1) as f64;
                b = next.into_iter().map(|v| v * inv).collect();
            }
            let mut w = vec![0.0; n1 * n1];
            for (j, bj) in bs.iter().enumerate() {
                for (l, bl) in bs.iter().enumerate() {
                    let f = t0 / (j + l + 1) as f64;
                    for p in 0..n1 {
                        let bp = bj[p] * f;
                        if bp == 0.0 {
                            continue;
                        }
                        for q in 0..n1 {
                            w[p * n1 + q] += bp * bl[q];
                        }
                    }
                }
            }
            w
        })
        .collect();
    // Doublings: W(2t) = W(t) + Φ(t)ᵀ W(t) Φ(t), Φ(2t) = Φ(t)².
    for _ in 0..s {
        for w in grams.iter_mut() {
            let wp = matmul(w, &phi, n1);
            let mut add = vec![0.0; n1 * n1];
            for k in 0..n1 {
                for i in 0..n1 {
                    let pki = phi[k * n1 + i];
                    if pki == 0.0 {
                        continue;
                    }
                    for j in 0..n1 {
                        add[i * n1 + j] += pki * wp[k * n1 + j];
                    }
                }
            }
            for (a, b) in w.iter_mut().zip(&add) {
                *a += b;
            }
        }
        phi = matmul(&phi, &phi, n1);
    }
    // Symmetrise the rounding away.
    for w in grams.iter_mut() {
        for i in 0..n1 {
            for j in i + 1..n1 {
                let v = 0.5 * (w[i * n1 + j] + w[j * n1 + i]);
                w[i * n1 + j] = v;
                w[j * n1 + i] = v;
            }
        }
    }
    (phi, grams)
}

/// Functional `f` as a row over `z = [x; 1]`: `row · x^(order)` is `[row, cst] Ã^order`
/// (its constant counts at order 0 only).
fn affine_row(md: &Mode, at: &[f64], f: Fx) -> Vec<f64> {
    let fd = &md.fdefs[f];
    let n1 = md.a.nrows() + 1;
    let mut r = fd.row.to_vec();
    r.push(if fd.order == 0 { fd.cst } else { 0.0 });
    for _ in 0..fd.order {
        let mut next = vec![0.0; n1];
        for (k, &rk) in r.iter().enumerate() {
            if rk != 0.0 {
                for (o, a) in next.iter_mut().zip(&at[k * n1..(k + 1) * n1]) {
                    *o += rk * a;
                }
            }
        }
        r = next;
    }
    r
}

impl Station {
    fn build(md: &Mode, h: f64, squares: &[Fx]) -> Station {
        let n = md.a.nrows();
        let n1 = n + 1;
        let at = augmented(md);
        let rows: Vec<Vec<f64>> = squares.iter().map(|&f| affine_row(md, &at, f)).collect();
        // On the balanced Ã_b = D⁻¹ Ã D (a state matrix's entries span 1 to k/m, and the
        // squarings' rounding is relative to the norm): e^{Ãh} = D e^{Ã_b h} D⁻¹, and
        // W = D⁻¹ W_b D⁻¹ with W_b the Gramian of the rows c̃ D.
        let mut at_b = at.clone();
        let d = balance(&mut at_b, n1);
        let rows_b: Vec<Vec<f64>> = rows
            .iter()
            .map(|r| r.iter().zip(&d).map(|(a, b)| a * b).collect())
            .collect();
        let (mut phi_rm, mut grams) = transition(&at_b, n1, h, &rows_b);
        for i in 0..n1 {
            for j in 0..n1 {
                phi_rm[i * n1 + j] *= d[i] / d[j];
            }
        }
        for w in grams.iter_mut() {
            for i in 0..n1 {
                for j in 0..n1 {
                    w[i * n1 + j] /= d[i] * d[j];
                }
            }
        }
        // Column-major, `rows` × (n + 1): the last row of Φ is [0 … 0 1] and is left out.
        let rows = lanes(n);
        let mut phi = vec![0.0; rows * n1];
        for j in 0..n1 {
            for i in 0..n {
                phi[j * rows + i] = phi_rm[i * n1 + j];
            }
        }
        let columns = (0..n1)
            .filter(|&j| phi[j * rows..(j + 1) * rows].iter().any(|v| *v != 0.0))
            .collect();
        let events = md
            .events
            .iter()
            .map(|&f| EventRows {
                value: Sparse::new(&affine_row(md, &at, f)),
                rate: Sparse::new(&affine_row(md, &at, slope_of(md, f))),
            })
            .collect();
        let width = lanes(n1);
        Station {
            h,
            n1,
            phi,
            rows,
            columns,
            grams,
            events,
            sum: vec![0.0; width * width],
            width,
            pieces: 0,
        }
    }
}

/// n rounded up to whole lanes of four.
fn lanes(n: usize) -> usize {
    n.div_ceil(LANE) * LANE
}

const LANE: usize = 4;

/// `y = Φ z` over the nonzero columns (column-major, `rows` a whole number of lanes).
#[inline(always)]
fn advance(phi: &[f64], rows: usize, columns: &[usize], z: &[f64], y: &mut [f64]) {
    match rows {
        8 => advance_fixed::<8>(phi, columns, z, y),
        12 => advance_fixed::<12>(phi, columns, z, y),
        16 => advance_fixed::<16>(phi, columns, z, y),
        20 => advance_fixed::<20>(phi, columns, z, y),
        24 => advance_fixed::<24>(phi, columns, z, y),
        _ => {
            for &j in columns {
                let zj = z[j];
                let col = &phi[j * rows..(j + 1) * rows];
                for (o, p) in y.chunks_exact_mut(LANE).zip(col.chunks_exact(LANE)) {
                    for l in 0..LANE {
                        o[l] += p[l] * zj;
                    }
                }
            }
        }
    }
}

/// [`advance`] at a size known to the compiler: `y` is held in registers across the
/// columns (the same sums in the same order).
#[inline(always)]
fn advance_fixed<const R: usize>(phi: &[f64], columns: &[usize], z: &[f64], y: &mut [f64]) {
    let mut acc = [0.0f64; R];
    for &j in columns {
        let zj = z[j];
        let col: &[f64; R] = phi[j * R..(j + 1) * R].try_into().expect("a whole column");
        for r in 0..R {
            acc[r] += col[r] * zj;
        }
    }
    y[..R].copy_from_slice(&acc);
}

/// `S += z zᵀ` on the first `n1` rows (row-major, rows of `z.len()`, whole lanes), from the
/// diagonal's lane on (the rest is read by symmetry).
#[inline(always)]
fn accumulate(sum: &mut [f64], z: &[f64], n1: usize) {
    match z.len() {
        8 => accumulate_fixed::<8>(sum, z, n1),
        12 => accumulate_fixed::<12>(sum, z, n1),
        16 => accumulate_fixed::<16>(sum, z, n1),
        20 => accumulate_fixed::<20>(sum, z, n1),
        24 => accumulate_fixed::<24>(sum, z, n1),
        width => {
            for (i, &zi) in z[..n1].iter().enumerate() {
                let from = i / LANE * LANE;
                let row = &mut sum[i * width + from..(i + 1) * width];
                for (s, v) in row.iter_mut().zip(&z[from..]) {
                    *s += zi * v;
                }
            }
        }
    }
}

#[inline(always)]
fn accumulate_fixed<const W: usize>(sum: &mut [f64], z: &[f64], n1: usize) {
    let z: &[f64; W] = z.try_into().expect("a whole row");
    for (i, &zi) in z[..n1].iter().enumerate() {
        let row: &mut [f64; W] = (&mut sum[i * W..(i + 1) * W])
            .try_into()
            .expect("a whole row");
        for c in i / LANE..W / LANE {
            let s: &mut [f64; LANE] = (&mut row[c * LANE..(c + 1) * LANE])
                .try_into()
                .expect("a lane");
            let v: &[f64; LANE] = z[c * LANE..(c + 1) * LANE].try_into().expect("a lane");
            for l in 0..LANE {
                s[l] += zi * v[l];
            }
        }
    }
}

/// Whether the kernels' AVX2 build runs here (the same operations in the same order, so
/// the same bits as the portable build; no fused multiply-adds).
fn avx2() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn advance_avx2(phi: &[f64], rows: usize, columns: &[usize], z: &[f64], y: &mut [f64]) {
    advance(phi, rows, columns, z, y)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn accumulate_avx2(sum: &mut [f64], z: &[f64], n1: usize) {
    accumulate(sum, z, n1)
}

/// The sign of a factor is settled when it is off zero by `STATION_MARGIN` of its scale.
fn settled(y: f64, scale: f64) -> bool {
    y.abs() > STATION_MARGIN * scale
}

impl Stations {
    /// Steps the piece from `x` (the state at `t`) to `until` under mode `mode` (`md`) by
    /// its exact transition, where the segment engine would run the piece as one segment
    /// without an event, and returns true with `x` the state at `until`; false, with
    /// nothing changed, where it would not (the caller runs the piece on the engine; a
    /// factor held at zero is the caller's to check). `probe`: the engine's probe step.
    pub(super) fn step(
        &mut self,
        md: &Mode,
        mode: ModeId,
        squares: &[Fx],
        probe: f64,
        x: &mut [f64],
        (t, until): (f64, f64),
    ) -> bool {
        let h = until - t;
        if matches!(md.kind, Kind::Slide { .. }) || h <= 0.0 || h > md.probe_step(probe) {
            return false;
        }
        if self.by_mode.len() <= mode.0 {
            self.by_mode.resize_with(mode.0 + 1, || None);
        }
        if self.by_mode[mode.0].is_none() {
            self.avx2 = avx2();
        }
        let st = self.by_mode[mode.0].get_or_insert_with(|| Station::build(md, h, squares));
        if (h - st.h).abs() > LENGTH_ULPS * f64::EPSILON * until.abs().max(1.0) {
            return false;
        }
        let n = x.len();
        let width = st.width;
        let (z, z1) = (&mut self.z, &mut self.z1);
        z.clear();
        z.extend_from_slice(x);
        z.push(1.0);
        z.resize(width, 0.0);
        z1.clear();
        z1.resize(width.max(st.rows), 0.0);
        let y = &mut z1[..st.rows];
        #[cfg(target_arch = "x86_64")]
        if self.avx2 {
            // SAFETY: the processor reports AVX2.
            unsafe { advance_avx2(&st.phi, st.rows, &st.columns, z, y) }
        } else {
            advance(&st.phi, st.rows, &st.columns, z, y)
        }
        #[cfg(not(target_arch = "x86_64"))]
        advance(&st.phi, st.rows, &st.columns, z, y);
        z1[n] = 1.0;
        if !z1[..n].iter().all(|v| v.is_finite()) {
            return false;
        }
        for ev in &st.events {
            let (f0, s0) = ev.value.eval(z);
            let (f1, s1) = ev.value.eval(z1);
            if !settled(f0, s0) || !settled(f1, s1) || (f0 > 0.0) != (f1 > 0.0) {
                return false;
            }
            // A dip through zero and back needs the rate toward zero at the start and away
            // from it at the end (one turn at most between probes).
            let (d0, r0) = ev.rate.eval(z);
            let (d1, r1) = ev.rate.eval(z1);
            let side = f0.signum();
            let away_at_start = side * d0 > 0.0 && settled(d0, r0);
            let toward_at_end = side * d1 < 0.0 && settled(d1, r1);
            if !(away_at_start || toward_at_end) {
                return false;
            }
        }
        #[cfg(target_arch = "x86_64")]
        if self.avx2 {
            // SAFETY: the processor reports AVX2.
            unsafe { accumulate_avx2(&mut st.sum, z, n + 1) }
        } else {
            accumulate(&mut st.sum, z, n + 1)
        }
        #[cfg(not(target_arch = "x86_64"))]
        accumulate(&mut st.sum, z, n + 1);
        st.pieces += 1;
        self.stepped += 1;
        x.copy_from_slice(&z1[..n]);
        true
    }

    /// Pieces stepped so far.
    #[cfg(test)]
    pub(super) fn stepped(&self) -> u64 {
        self.stepped
    }
}

/// One piece from `x` by a station built for it: the state at its end and the integral of
/// each square (for the tests, against the segment engine's closed forms).
#[cfg(test)]
pub(super) fn one_piece(md: &Mode, h: f64, squares: &[Fx], x: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let st = Station::build(md, h, squares);
    let n = x.len();
    let mut z = x.to_vec();
    z.push(1.0);
    z.resize(st.width, 0.0);
    let mut y = vec![0.0; st.rows];
    advance(&st.phi, st.rows, &st.columns, &z, &mut y);
    y.truncate(n);
    let n1 = n + 1;
    let ints = st
        .grams
        .iter()
        .map(|w| {
            let mut acc = 0.0;
            for i in 0..n1 {
                for j in 0..n1 {
                    acc += z[i] * w[i * n1 + j] * z[j];
                }
            }
            acc
        })
        .collect();
    (y, ints)
}
