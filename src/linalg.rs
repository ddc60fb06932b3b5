//! Small dense linear algebra for the hot paths: the modal form of an affine LTI system
//! `x' = A x + g` (faer's eigendecomposition, done once per mode), cell-wise Taylor series for
//! defective systems, small Gauss-Jordan inverses, and the scalar tools built on them (stable
//! `(e^z − 1)/z`, safeguarded Newton root refinement).

// Small dense kernels: explicit indices read closer to the formulas.
#![allow(clippy::needless_range_loop)]

use faer::{c64, Mat};

/// Eigenvector condition numbers above this make a mode "nearly defective": the modal form
/// would lose more than ~1e-7 relative accuracy, so the point gets a status instead.
pub const MAX_EIGENVECTOR_CONDITION: f64 = 1e9;

/// `x(τ) = x_ss + V e^{Λτ} V⁻¹ (x(0) − x_ss)` for `x' = A x + g`.
#[derive(Clone, Debug)]
pub struct Modal {
    pub n: usize,
    pub lam: Vec<c64>,
    /// V, row-major n×n.
    pub v: Vec<c64>,
    /// V⁻¹, row-major n×n.
    pub vinv: Vec<c64>,
    pub xss: Vec<f64>,
    pub a: Mat<f64>,
    pub g: Vec<f64>,
    /// One eigenvalue of each conjugate pair (and every real one) with its multiplicity
    /// (2 or 1): for real data `Re Σ_i w_i e^{λ_i τ} = Σ_k mult_k Re(w_k e^{λ_k τ})`.
    pub half: Vec<usize>,
    pub mult: Vec<f64>,
    /// For each eigenvalue: its position in `half` and whether it is the conjugate there.
    pub from_half: Vec<(usize, bool)>,
}

#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ModalError {
    #[error("eigendecomposition failed")]
    Eigen,
    /// The eigenvalues are kept: a defective mode still has a spectrum.
    #[error("nearly defective modes (eigenvector condition {cond:.1e})")]
    Defective { cond: f64, lam: Vec<c64> },
}

impl Modal {
    /// `xss`: an equilibrium, `A xss + g = 0` (the caller owns how it is found: sliding
    /// modes have a singular A and pick the equilibrium on their surface).
    pub fn new(a: Mat<f64>, g: Vec<f64>, xss: Vec<f64>) -> Result<Modal, ModalError> {
        let n = a.nrows();
        let flat: Vec<f64> = (0..n * n).map(|q| a[(q / n, q % n)]).collect();
        let (lam, v) = match small_eigen(&flat, n) {
            Some(lv) => lv,
            None => {
                let eig = a.eigen().map_err(|_| ModalError::Eigen)?;
                let (u, s) = (eig.U(), eig.S());
                (
                    (0..n).map(|i| s[i]).collect(),
                    (0..n * n).map(|q| u[(q / n, q % n)]).collect(),
                )
            }
        };
        let vinv = small_inverse(&v, n).ok_or(ModalError::Eigen)?;
        // ∞-norm condition with |re| + |im| for the modulus (within √2 of it).
        let norm = |m: &[c64]| {
            m.chunks_exact(n)
                .map(|row| row.iter().map(|z| z.mag()).sum::<f64>())
                .fold(0.0, f64::max)
        };
        let cond = norm(&v) * norm(&vinv);
        if !cond.is_finite() || cond > MAX_EIGENVECTOR_CONDITION {
            return Err(ModalError::Defective { cond, lam });
        }
        let (half, mult, from_half) = conjugate_half(&lam, &v, n);
        Ok(Modal {
            n,
            lam,
            v,
            vinv,
            xss,
            a,
            g,
            half,
            mult,
            from_half,
        })
    }

    /// The state from modal coordinates α and `e_k = e^{λ_k τ}` over the half spectrum
    /// (exponentials the caller already has).
    pub fn state_from_half(&self, alpha: &[c64], e: &[c64], out: &mut [f64]) {
        let n = self.n;
        for (r, o) in out.iter_mut().enumerate().take(n) {
            let mut s = 0.0;
            for (k, (&i, &m)) in self.half.iter().zip(&self.mult).enumerate() {
                s += m * (self.v[r * n + i] * alpha[i] * e[k]).re;
            }
            *o = self.xss[r] + s;
        }
    }

    /// `e^{λ_i τ}` over the full spectrum from the half-spectrum values.
    pub fn full_from_half(&self, e: &[c64]) -> Vec<c64> {
        self.from_half
            .iter()
            .map(|&(k, conj)| if conj { e[k].conj() } else { e[k] })
            .collect()
    }

    /// Modal coordinates of a state: α = V⁻¹ (x − x_ss).
    pub fn coords(&self, x: &[f64]) -> Vec<c64> {
        let n = self.n;
        (0..n)
            .map(|i| {
                let mut s = c64::new(0.0, 0.0);
                for j in 0..n {
                    s += self.vinv[i * n + j] * (x[j] - self.xss[j]);
                }
                s
            })
            .collect()
    }

    /// The state at τ from modal coordinates α.
    pub fn state(&self, alpha: &[c64], tau: f64, out: &mut [f64]) {
        let n = self.n;
        let e: Vec<c64> = (0..n)
            .map(|i| alpha[i] * (self.lam[i] * tau).exp())
            .collect();
        for i in 0..n {
            let mut s = 0.0;
            for j in 0..n {
                let p = self.v[i * n + j] * e[j];
                s += p.re;
            }
            out[i] = self.xss[i] + s;
        }
    }

    /// Row `c` (over x) projected on the eigenvectors: (c V)_i.
    pub fn project_row(&self, row: &[f64]) -> Vec<c64> {
        let n = self.n;
        (0..n)
            .map(|j| {
                let mut s = c64::new(0.0, 0.0);
                for i in 0..n {
                    s += self.v[i * n + j] * row[i];
                }
                s
            })
            .collect()
    }

    /// The fastest oscillation of the mode, rad/s.
    pub fn omega_max(&self) -> f64 {
        self.lam.iter().map(|l| l.im.abs()).fold(0.0, f64::max)
    }

    pub fn max_growth(&self) -> f64 {
        self.lam
            .iter()
            .map(|l| l.re)
            .fold(f64::NEG_INFINITY, f64::max)
    }
}

/// Scalars the small dense kernels work on.
pub trait Scalar:
    Copy
    + std::ops::Add<Output = Self>
    + std::ops::Sub<Output = Self>
    + std::ops::Mul<Output = Self>
    + std::ops::Div<Output = Self>
{
    const ZERO: Self;
    const ONE: Self;
    fn mag(self) -> f64;
}

impl Scalar for f64 {
    const ZERO: f64 = 0.0;
    const ONE: f64 = 1.0;
    fn mag(self) -> f64 {
        self.abs()
    }
}

impl Scalar for c64 {
    const ZERO: c64 = c64::new(0.0, 0.0);
    const ONE: c64 = c64::new(1.0, 0.0);
    fn mag(self) -> f64 {
        self.re.abs() + self.im.abs()
    }
}

/// The largest system [`lu_factor`] callers keep their pivots on the stack for.
pub const MAX_LU: usize = 32;

/// LU factorisation with partial pivoting of a small dense matrix (row-major n × n) in
/// place: U on and above the diagonal, below it the multipliers of each elimination step
/// in the rows of that step, `piv[c]` the row swapped into place c. False when a pivot vanishes (then `a` is partly overwritten).
pub fn lu_factor<T: Scalar>(a: &mut [T], piv: &mut [usize], n: usize) -> bool {
    for c in 0..n {
        let mut p = c;
        for r in c + 1..n {
            if a[r * n + c].mag() > a[p * n + c].mag() {
                p = r;
            }
        }
        let pv = a[p * n + c];
        if pv.mag() == 0.0 || !pv.mag().is_finite() {
            return false;
        }
        piv[c] = p;
        // Only the active columns move: the multipliers left of c stay in the rows they
        // were computed in, which is where the interleaved forward pass of `lu_solve`
        // reads them.
        if p != c {
            for k in c..n {
                a.swap(p * n + k, c * n + k);
            }
        }
        let inv = T::ONE / pv;
        for r in c + 1..n {
            let f = a[r * n + c] * inv;
            a[r * n + c] = f;
            if f.mag() == 0.0 {
                continue;
            }
            for k in c + 1..n {
                a[r * n + k] = a[r * n + k] - f * a[c * n + k];
            }
        }
    }
    true
}

/// Solves `a x = b` in place (b → x) from the factors of [`lu_factor`].
pub fn lu_solve<T: Scalar>(lu: &[T], piv: &[usize], b: &mut [T], n: usize) {
    for c in 0..n {
        b.swap(piv[c], c);
        for r in c + 1..n {
            let f = lu[r * n + c];
            if f.mag() == 0.0 {
                continue;
            }
            b[r] = b[r] - f * b[c];
        }
    }
    for c in (0..n).rev() {
        let mut s = b[c];
        for k in c + 1..n {
            s = s - lu[c * n + k] * b[k];
        }
        b[c] = s / lu[c * n + c];
    }
}

/// Solves `aᵀ y = b` in place (b → y; the plain transpose, no conjugation) from the factors
/// of [`lu_factor`]: with `a = M⁻¹U` (M the row swaps and eliminations in order),
/// `aᵀ = Uᵀ M⁻ᵀ`, so a forward pass with Uᵀ, then Mᵀ applied step by step in reverse.
pub fn lu_solve_transposed<T: Scalar>(lu: &[T], piv: &[usize], b: &mut [T], n: usize) {
    for c in 0..n {
        let mut s = b[c];
        for k in 0..c {
            s = s - lu[k * n + c] * b[k];
        }
        b[c] = s / lu[c * n + c];
    }
    for c in (0..n).rev() {
        let mut s = b[c];
        for r in c + 1..n {
            s = s - lu[r * n + c] * b[r];
        }
        b[c] = s;
        b.swap(piv[c], c);
    }
}

/// Inverse of a small dense matrix (row-major n × n) by Gauss-Jordan elimination with
/// partial pivoting: the size of a suspension's state, where a general LU's set-up costs
/// more than the arithmetic. None when a pivot vanishes. Tested against faer's LU.
pub fn small_inverse<T: Scalar>(a: &[T], n: usize) -> Option<Vec<T>> {
    let w = 2 * n;
    let mut t = vec![T::ZERO; n * w];
    for i in 0..n {
        t[i * w..i * w + n].copy_from_slice(&a[i * n..(i + 1) * n]);
        t[i * w + n + i] = T::ONE;
    }
    for c in 0..n {
        let p = (c..n)
            .max_by(|&i, &j| t[i * w + c].mag().total_cmp(&t[j * w + c].mag()))
            .expect("rows remain");
        let piv = t[p * w + c];
        if piv.mag() == 0.0 || !piv.mag().is_finite() {
            return None;
        }
        if p != c {
            for k in 0..w {
                t.swap(p * w + k, c * w + k);
            }
        }
        let inv = T::ONE / piv;
        for k in 0..w {
            t[c * w + k] = t[c * w + k] * inv;
        }
        for r in 0..n {
            if r == c {
                continue;
            }
            let f = t[r * w + c];
            if f.mag() == 0.0 {
                continue;
            }
            for k in 0..w {
                t[r * w + k] = t[r * w + k] - f * t[c * w + k];
            }
        }
    }
    Some((0..n * n).map(|q| t[(q / n) * w + n + q % n]).collect())
}

/// Eigenvalues of a small real matrix (row-major n × n): reduction to Hessenberg form by
/// stabilised elementary similarity transforms, then the Francis double-shift QR iteration.
/// Complex eigenvalues come as adjacent conjugate pairs. None if the iteration does not
/// converge (the caller falls back to faer). Tested against faer.
pub fn small_eigenvalues(a: &[f64], n: usize) -> Option<Vec<c64>> {
    let mut h = a.to_vec();
    hessenberg(&mut h, n);
    let (wr, wi) = hqr(&mut h, n)?;
    Some((0..n).map(|i| c64::new(wr[i], wi[i])).collect())
}

/// Eigenvalues and unit eigenvectors (columns of V, row-major) of a small real matrix: the
/// eigenvalues of [`small_eigenvalues`], each vector by two steps of inverse iteration on
/// (A − λI) with complex Gaussian elimination; a conjugate pair gets conjugate vectors.
pub fn small_eigen(a: &[f64], n: usize) -> Option<(Vec<c64>, Vec<c64>)> {
    let raw = small_eigenvalues(a, n)?;
    let scale = a.iter().fold(0.0f64, |m, v| m.max(v.abs())).max(1e-300);
    let mut lam = Vec::with_capacity(n);
    let mut cols: Vec<Vec<c64>> = Vec::with_capacity(n);
    for &l in &raw {
        if l.im < 0.0 {
            continue;
        }
        let v = inverse_iteration(a, n, l, scale)?;
        if l.im > 0.0 {
            lam.push(l);
            lam.push(l.conj());
            cols.push(v.iter().map(|z| z.conj()).collect());
            cols.insert(cols.len() - 1, v);
        } else {
            lam.push(l);
            cols.push(v);
        }
    }
    if lam.len() != n {
        return None;
    }
    let mut vm = vec![c64::new(0.0, 0.0); n * n];
    for (j, col) in cols.iter().enumerate() {
        for i in 0..n {
            vm[i * n + j] = col[i];
        }
    }
    Some((lam, vm))
}

fn inverse_iteration(a: &[f64], n: usize, l: c64, scale: f64) -> Option<Vec<c64>> {
    eigenvectors(a, n, l, scale, false).map(|(v, _)| v)
}

/// Unit right eigenvector v (A v = λ v) of a small real matrix at a computed eigenvalue λ
/// and, if `left`, the unit left one w (wᵀ A = λ wᵀ), by two steps of inverse iteration
/// each on one factorisation of A − μI, μ a hair off λ. None if the elimination fails.
pub fn eigenvectors(
    a: &[f64],
    n: usize,
    l: c64,
    scale: f64,
    left: bool,
) -> Option<(Vec<c64>, Vec<c64>)> {
    // A shift a hair off the eigenvalue keeps the elimination regular.
    let mu = l + c64::new(1e-14 * scale, 1e-14 * scale);
    let start = || -> Vec<c64> {
        (0..n)
            .map(|i| c64::new(1.0 + 0.1 * i as f64, 0.05 * i as f64))
            .collect()
    };
    // Two solves with one factorisation: the first already amplifies the eigenvector by
    // ~1e14 against the others, the second removes what a poor start leaves (one is not
    // enough for 1e-14 states).
    if n > MAX_LU {
        return None;
    }
    let mut m: Vec<c64> = (0..n * n)
        .map(|q| {
            let d = if q / n == q % n {
                mu
            } else {
                c64::new(0.0, 0.0)
            };
            c64::new(a[q], 0.0) - d
        })
        .collect();
    let mut piv = [0usize; MAX_LU];
    if !lu_factor(&mut m, &mut piv[..n], n) {
        return None;
    }
    let normalise = |v: &mut [c64]| -> Option<()> {
        let norm = v.iter().map(|z| z.norm_sqr()).sum::<f64>().sqrt();
        if !(norm.is_finite() && norm > 0.0) {
            return None;
        }
        v.iter_mut().for_each(|z| *z /= norm);
        Some(())
    };
    let mut v = start();
    for _ in 0..2 {
        lu_solve(&m, &piv[..n], &mut v, n);
        normalise(&mut v)?;
    }
    let mut w = vec![];
    if left {
        w = start();
        for _ in 0..2 {
            lu_solve_transposed(&m, &piv[..n], &mut w, n);
            normalise(&mut w)?;
        }
    }
    Some((v, w))
}

/// Reduces `a` (row-major n × n) to upper Hessenberg form in place, keeping its eigenvalues.
fn hessenberg(a: &mut [f64], n: usize) {
    for m in 1..n.saturating_sub(1) {
        let mut x = 0.0f64;
        let mut piv = m;
        for j in m..n {
            if a[j * n + m - 1].abs() > x.abs() {
                x = a[j * n + m - 1];
                piv = j;
            }
        }
        if piv != m {
            for j in (m - 1)..n {
                a.swap(piv * n + j, m * n + j);
            }
            for j in 0..n {
                a.swap(j * n + piv, j * n + m);
            }
        }
        if x != 0.0 {
            for i in (m + 1)..n {
                let mut y = a[i * n + m - 1];
                if y != 0.0 {
                    y /= x;
                    a[i * n + m - 1] = y;
                    for j in m..n {
                        a[i * n + j] -= y * a[m * n + j];
                    }
                    for j in 0..n {
                        a[j * n + m] += y * a[j * n + i];
                    }
                }
            }
        }
    }
    for i in 2..n {
        for j in 0..i - 1 {
            a[i * n + j] = 0.0;
        }
    }
}

/// Eigenvalues (real and imaginary parts) of an upper Hessenberg matrix by the Francis
/// double-shift QR iteration with exceptional shifts; `h` is destroyed.
#[allow(clippy::many_single_char_names)]
fn hqr(h: &mut [f64], n: usize) -> Option<(Vec<f64>, Vec<f64>)> {
    let at = |i: isize, j: isize| (i as usize) * n + j as usize;
    let (mut wr, mut wi) = (vec![0.0; n], vec![0.0; n]);
    let mut anorm = 0.0;
    for i in 0..n {
        for j in i.saturating_sub(1)..n {
            anorm += h[i * n + j].abs();
        }
    }
    let mut nn = n as isize - 1;
    let mut t = 0.0;
    while nn >= 0 {
        let mut its = 0;
        loop {
            let mut l = nn;
            while l >= 1 {
                let mut s = h[at(l - 1, l - 1)].abs() + h[at(l, l)].abs();
                if s == 0.0 {
                    s = anorm;
                }
                if h[at(l, l - 1)].abs() + s == s {
                    h[at(l, l - 1)] = 0.0;
                    break;
                }
                l -= 1;
            }
            let mut x = h[at(nn, nn)];
            if l == nn {
                wr[nn as usize] = x + t;
                wi[nn as usize] = 0.0;
                nn -= 1;
                break;
            }
            let mut y = h[at(nn - 1, nn - 1)];
            let mut w = h[at(nn, nn - 1)] * h[at(nn - 1, nn)];
            if l == nn - 1 {
                let p = 0.5 * (y - x);
                let q = p * p + w;
                let z = q.abs().sqrt();
                x += t;
                let (i, j) = ((nn - 1) as usize, nn as usize);
                if q >= 0.0 {
                    let z = p + z.copysign(p);
                    wr[i] = x + z;
                    wr[j] = if z != 0.0 { x - w / z } else { x + z };
                    wi[i] = 0.0;
                    wi[j] = 0.0;
                } else {
                    wr[i] = x + p;
                    wr[j] = x + p;
                    wi[i] = -z;
                    wi[j] = z;
                }
                nn -= 2;
                break;
            }
            if its == 60 {
                return None;
            }
            if its == 10 || its == 20 {
                t += x;
                for i in 0..=nn {
                    h[at(i, i)] -= x;
                }
                let s = h[at(nn, nn - 1)].abs() + h[at(nn - 1, nn - 2)].abs();
                x = 0.75 * s;
                y = x;
                w = -0.4375 * s * s;
            }
            its += 1;
            let mut m = nn - 2;
            let (mut p, mut q, mut r);
            loop {
                let z = h[at(m, m)];
                let r0 = x - z;
                let s0 = y - z;
                p = (r0 * s0 - w) / h[at(m + 1, m)] + h[at(m, m + 1)];
                q = h[at(m + 1, m + 1)] - z - r0 - s0;
                r = h[at(m + 2, m + 1)];
                let s = p.abs() + q.abs() + r.abs();
                p /= s;
                q /= s;
                r /= s;
                if m == l {
                    break;
                }
                let u = h[at(m, m - 1)].abs() * (q.abs() + r.abs());
                let v = p.abs() * (h[at(m - 1, m - 1)].abs() + z.abs() + h[at(m + 1, m + 1)].abs());
                if u + v == v {
                    break;
                }
                m -= 1;
            }
            for i in (m + 2)..=nn {
                h[at(i, i - 2)] = 0.0;
                if i != m + 2 {
                    h[at(i, i - 3)] = 0.0;
                }
            }
            let mut k = m;
            while k < nn {
                if k != m {
                    p = h[at(k, k - 1)];
                    q = h[at(k + 1, k - 1)];
                    r = if k != nn - 1 {
                        h[at(k + 2, k - 1)]
                    } else {
                        0.0
                    };
                    x = p.abs() + q.abs() + r.abs();
                    if x != 0.0 {
                        p /= x;
                        q /= x;
                        r /= x;
                    }
                }
                let s = (p * p + q * q + r * r).sqrt().copysign(p);
                if s != 0.0 {
                    if k == m {
                        if l != m {
                            h[at(k, k - 1)] = -h[at(k, k - 1)];
                        }
                    } else {
                        h[at(k, k - 1)] = -s * x;
                    }
                    p += s;
                    x = p / s;
                    y = q / s;
                    let z = r / s;
                    q /= p;
                    r /= p;
                    for j in k..=nn {
                        let mut pp = h[at(k, j)] + q * h[at(k + 1, j)];
                        if k != nn - 1 {
                            pp += r * h[at(k + 2, j)];
                            h[at(k + 2, j)] -= pp * z;
                        }
                        h[at(k + 1, j)] -= pp * y;
                        h[at(k, j)] -= pp * x;
                    }
                    let mmin = if nn < k + 3 { nn } else { k + 3 };
                    for i in l..=mmin {
                        let mut pp = x * h[at(i, k)] + y * h[at(i, k + 1)];
                        if k != nn - 1 {
                            pp += z * h[at(i, k + 2)];
                            h[at(i, k + 2)] -= pp * r;
                        }
                        h[at(i, k + 1)] -= pp * q;
                        h[at(i, k)] -= pp;
                    }
                }
                k += 1;
            }
        }
    }
    Some((wr, wi))
}

/// Pairs each eigenvalue with positive imaginary part to its conjugate (eigenvector
/// columns conjugate too); any eigenvalue left unpaired counts once.
#[allow(clippy::type_complexity)]
fn conjugate_half(lam: &[c64], v: &[c64], n: usize) -> (Vec<usize>, Vec<f64>, Vec<(usize, bool)>) {
    let mut used = vec![false; n];
    let mut from_half = vec![(0, false); n];
    let (mut half, mut mult) = (vec![], vec![]);
    for i in 0..n {
        if used[i] {
            continue;
        }
        used[i] = true;
        let mut m = 1.0;
        if lam[i].im != 0.0 {
            let tol = 1e-12 * lam[i].mag();
            let pair = (0..n).find(|&j| {
                !used[j]
                    && (lam[j] - lam[i].conj()).mag() <= tol
                    && (0..n).all(|r| (v[r * n + j] - v[r * n + i].conj()).mag() <= 1e-12)
            });
            if let Some(j) = pair {
                used[j] = true;
                m = 2.0;
                from_half[j] = (half.len(), true);
            }
        }
        from_half[i] = (half.len(), false);
        half.push(i);
        mult.push(m);
    }
    (half, mult, from_half)
}

/// ∫₀ᴸ e^{μτ} dτ = (e^{μL} − 1)/μ, given e^{μL}; stable as μL → 0.
#[inline]
pub fn int_exp(mu: c64, l: f64, emul: c64) -> c64 {
    let z = mu * l;
    if z.re * z.re + z.im * z.im < 1e-6 {
        // L (1 + z/2 + z²/6 + z³/24 + z⁴/120): truncation below 1e-17 relative.
        let one = c64::new(1.0, 0.0);
        (one + z * (0.5 + z * (1.0 / 6.0 + z * (1.0 / 24.0 + z / 120.0)))) * l
    } else {
        (emul - 1.0) / mu
    }
}

/// Safeguarded Newton on [lo, hi] where `f(lo)` has sign `sign_lo` (a label: f may be ~0 at
/// lo when lo is the previous root) and `f(hi)` the opposite sign or zero. `f` returns
/// (value, derivative); `ends` are the values at lo and hi, whose secant is the first
/// iterate. `scale` is the offset of the variable's origin (a segment's start time): the
/// root is resolved to a few ulps of `scale + x`, the precision the caller can represent.
pub fn refine_root(
    f: impl Fn(f64) -> (f64, f64),
    lo: f64,
    hi: f64,
    sign_lo: f64,
    ends: (f64, f64),
    scale: f64,
) -> f64 {
    let (flo, fhi) = ends;
    let secant = lo + (hi - lo) * flo / (flo - fhi);
    refine_root_from(f, lo, hi, sign_lo, secant, scale)
}

/// The first iterate for [`refine_root_from`] when the slopes at both ends are known too:
/// the root of the cubic Hermite interpolant (error O(Δ⁴) against the secant's O(Δ²)),
/// found by Newton on the cubic from the secant; the secant if that leaves the bracket.
pub fn hermite_guess(lo: f64, hi: f64, ends: (f64, f64), slopes: (f64, f64)) -> f64 {
    let (f0, f1) = ends;
    let w = hi - lo;
    let (d0, d1) = (slopes.0 * w, slopes.1 * w);
    let secant = f0 / (f0 - f1);
    let a = 2.0 * f0 + d0 - 2.0 * f1 + d1;
    let b = -3.0 * f0 - 2.0 * d0 + 3.0 * f1 - d1;
    let mut s = secant;
    for _ in 0..4 {
        let p = ((a * s + b) * s + d0) * s + f0;
        let dp = (3.0 * a * s + 2.0 * b) * s + d0;
        let next = s - p / dp;
        if !(next > 0.0 && next < 1.0) {
            return lo + w * secant;
        }
        s = next;
    }
    lo + w * s
}

/// [`refine_root`] from a given first iterate `x0` (the midpoint if it is outside (lo, hi)).
pub fn refine_root_from(
    f: impl Fn(f64) -> (f64, f64),
    mut lo: f64,
    mut hi: f64,
    sign_lo: f64,
    x0: f64,
    scale: f64,
) -> f64 {
    let tol = |x: f64| 2.0 * f64::EPSILON * (x.abs() + scale.abs()).max(1e-300);
    let mut x = if x0 > lo && x0 < hi {
        x0
    } else {
        0.5 * (lo + hi)
    };
    let mut last_step = hi - lo;
    for _ in 0..200 {
        let (fx, dfx) = f(x);
        if fx == 0.0 {
            return x;
        }
        if fx.signum() == sign_lo {
            lo = x;
        } else {
            hi = x;
        }
        let width = hi - lo;
        if width <= tol(hi.abs().max(lo.abs())) {
            return hi;
        }
        let xn = x - fx / dfx;
        let step = (xn - x).abs();
        // Converged: the Newton correction is below what the time can resolve (it may
        // not even move x, which then sits on a bracket end).
        if step <= tol(x) {
            return x;
        }
        if xn.is_finite() && xn > lo && xn < hi && step < 0.5 * last_step {
            last_step = step;
            x = xn;
        } else {
            last_step = width;
            x = 0.5 * (lo + hi);
        }
    }
    hi
}

/// Cell length for [`TaylorTrack`] under a probe step `delta`: `delta / m` with `ρ h ≤ 1`
/// (ρ the spectral radius), so each cell's series converges in about twenty terms with no
/// term above the sum's scale (at ρ h = 1/2 the cells were twice as many for two terms
/// fewer each).
pub fn taylor_cell(delta: f64, rho: f64) -> f64 {
    let m = (rho * delta).ceil().max(1.0);
    delta / m
}

/// The exact solution of an augmented linear system `x̃' = Ã x̃` (`x̃ = [x; 1]` for the
/// affine `x' = A x + g`) for any Ã, defective or not, on a grid of cells of length h. Cell
/// k keeps its Taylor stack `D_j = Ã^j x̃(kh)`, truncated where `h^j/j! ‖D_j‖` falls below
/// 1e-17 of the largest term, so inside the cell `x̃^{(o)}(kh + s) = Σ_i D_{i+o} s^i/i!`
/// and any output `r·x̃^{(o)}` is a polynomial in s: values, derivatives and integrals of
/// squares are exact to rounding. Stacks are built on demand and kept, so Newton steps and
/// integrals inside a cell cost dot products only.
#[derive(Clone, Debug)]
pub struct TaylorTrack {
    m: usize,
    h: f64,
    /// Ãᵀ row-major (columns of Ã contiguous).
    aug_t: Vec<f64>,
    /// The same columns padded to eight entries each when m ≤ 8 (else empty).
    aug_t8: Vec<f64>,
    /// Stack of cell k: rows of m values, `D_0` first.
    stacks: Vec<Vec<f64>>,
    /// Series coefficients of the output being evaluated (reused, no allocation per call).
    coef: Vec<f64>,
}

/// Consecutive negligible terms that end a stack (one could be a chance cancellation).
const TAYLOR_ORDER_PAD: usize = 2;
const TAYLOR_MAX_TERMS: usize = 96;

impl TaylorTrack {
    /// `aug` is Ã row-major (m × m), `x0` the augmented initial state (last entry 1).
    pub fn new(aug: &[f64], m: usize, h: f64, x0: &[f64]) -> TaylorTrack {
        let mut t = TaylorTrack {
            m,
            h,
            aug_t: (0..m * m).map(|q| aug[(q % m) * m + q / m]).collect(),
            aug_t8: if m <= 8 {
                (0..8 * m)
                    .map(|q| {
                        let (col, row) = (q / 8, q % 8);
                        if row < m {
                            aug[row * m + col]
                        } else {
                            0.0
                        }
                    })
                    .collect()
            } else {
                Vec::new()
            },
            stacks: Vec::new(),
            coef: Vec::with_capacity(32),
        };
        let s = t.build(x0);
        t.stacks.push(s);
        t
    }

    fn build(&self, x0: &[f64]) -> Vec<f64> {
        let m = self.m;
        let mut st = Vec::with_capacity(m * 24);
        st.extend_from_slice(x0);
        let mut fact = 1.0;
        let mut biggest = x0.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        let mut small = 0usize;
        let mut j = 0usize;
        let mut next = vec![0.0; m];
        // Small systems (m ≤ 8, every preset) take the columns padded to eight lanes, so
        // each column's update is one fixed-width vector operation.
        let narrow = self.aug_t8.len() == 8 * m;
        while j + 1 < TAYLOR_MAX_TERMS {
            let base = j * m;
            // D_{j+1} = Ã D_j, column by column: m independent sums.
            // Beyond D_0 the augmented entry is 0, so the last column (g) drops out.
            let cols = if j == 0 { m } else { m - 1 };
            let x = &st[base..base + cols];
            if narrow {
                let mut acc = [0.0f64; 8];
                for (col, &xk) in self.aug_t8.chunks_exact(8).zip(x) {
                    for (a, c) in acc.iter_mut().zip(col) {
                        *a += c * xk;
                    }
                }
                next.copy_from_slice(&acc[..m]);
            } else {
                for (v, c) in next.iter_mut().zip(&self.aug_t[..m]) {
                    *v = c * x[0];
                }
                for (col, &xk) in self.aug_t.chunks_exact(m).zip(x).skip(1) {
                    for (v, c) in next.iter_mut().zip(col) {
                        *v += c * xk;
                    }
                }
            }
            let norm = next.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            st.extend_from_slice(&next);
            j += 1;
            fact *= self.h / j as f64;
            let term = norm * fact;
            biggest = biggest.max(term);
            if term <= 1e-17 * biggest {
                small += 1;
                if small >= TAYLOR_ORDER_PAD {
                    break;
                }
            } else {
                small = 0;
            }
        }
        st
    }

    /// The stack of cell k (built from the cells before it).
    fn stack(&mut self, k: usize) -> &[f64] {
        while self.stacks.len() <= k {
            let last = self.stacks.last().expect("cell 0 exists");
            let mut next = vec![0.0; self.m];
            Self::series(last, self.m, 0, self.h, &mut next);
            let s = self.build(&next);
            self.stacks.push(s);
        }
        &self.stacks[k]
    }

    /// Like [`Self::derivs`] at the start of cell k, where the series is its first rows.
    pub fn derivs_at_cell(&mut self, k: usize, max_order: usize, out: &mut [f64]) {
        let m = self.m;
        self.stack(k);
        let st = &self.stacks[k];
        for o in 0..=max_order {
            let dst = &mut out[o * m..(o + 1) * m];
            match st.get(o * m..(o + 1) * m) {
                Some(src) => dst.copy_from_slice(src),
                None => dst.iter_mut().for_each(|v| *v = 0.0),
            }
        }
    }

    /// The cell holding τ and the offset into it.
    fn locate(&self, tau: f64) -> (usize, f64) {
        let k = (tau / self.h).floor().max(0.0) as usize;
        (k, tau - k as f64 * self.h)
    }

    /// The augmented state at τ.
    pub fn state(&mut self, tau: f64, out: &mut [f64]) {
        let (k, s) = self.locate(tau);
        let m = self.m;
        let st = self.stack(k);
        Self::series(st, m, 0, s, &mut out[..m]);
    }

    /// `out = Σ_i D_{i+o} s^i/i!` by Horner: D_o + s(D_{o+1} + s/2 (D_{o+2} + s/3 (…))).
    fn series(st: &[f64], m: usize, o: usize, s: f64, out: &mut [f64]) {
        let rows = st.len() / m;
        out.iter_mut().for_each(|v| *v = 0.0);
        if rows <= o {
            return;
        }
        for i in (0..rows - o).rev() {
            let d = &st[(i + o) * m..(i + o + 1) * m];
            let f = s / (i + 1) as f64;
            for k in 0..m {
                out[k] = d[k] + f * out[k];
            }
        }
    }

    /// Coefficients `c_i = r · D_{i+o}` of output r's o-th derivative in cell k, into
    /// `self.coef`.
    fn coeffs(&mut self, k: usize, row: &[f64], o: usize) {
        let m = self.m;
        self.stack(k);
        let st = &self.stacks[k];
        let rows = st.len() / m;
        self.coef.clear();
        if rows <= o {
            return;
        }
        self.coef.resize(rows - o, 0.0);
        // c_i = r · D_{i+o}: one pass per state component, independent sums over i.
        for (k, &rk) in row.iter().enumerate() {
            if rk == 0.0 {
                continue;
            }
            for (i, c) in self.coef.iter_mut().enumerate() {
                *c += rk * st[(i + o) * m + k];
            }
        }
    }

    /// Value and time derivative at τ of the output `row · x̃^{(order)}`.
    pub fn output(&mut self, row: &[f64], order: usize, tau: f64) -> (f64, f64) {
        let (k, s) = self.locate(tau);
        self.coeffs(k, row, order);
        let c = &self.coef;
        (
            poly_at(c, s),
            if c.len() > 1 {
                poly_at(&c[1..], s)
            } else {
                0.0
            },
        )
    }

    /// The augmented state and its derivatives at τ: `out[o·m..(o+1)·m] = x̃^{(o)}(τ)` for
    /// o = 0..=`max_order` (one Horner pass each; outputs are then dot products).
    pub fn derivs(&mut self, tau: f64, max_order: usize, out: &mut [f64]) {
        let (k, s) = self.locate(tau);
        let m = self.m;
        self.stack(k);
        let st = &self.stacks[k];
        for o in 0..=max_order {
            Self::series(st, m, o, s, &mut out[o * m..(o + 1) * m]);
        }
    }

    /// An upper bound of |row · x̃^{(order)}| on [ta, tb] (within ta's cell or just past it).
    pub fn output_bound(&mut self, row: &[f64], order: usize, ta: f64, tb: f64) -> f64 {
        let (k, _) = self.locate(ta);
        let sb = tb - k as f64 * self.h;
        self.coeffs(k, row, order);
        let mut term = 1.0;
        let mut sum = 0.0;
        for (i, ci) in self.coef.iter().enumerate() {
            if i > 0 {
                term *= sb / i as f64;
            }
            sum += ci.abs() * term;
        }
        sum
    }

    /// `∫₀ᴸ (row · x̃^{(order)})² dτ`, exact for the truncated series, cell by cell.
    pub fn square_integral(&mut self, row: &[f64], order: usize, len: f64) -> f64 {
        let mut total = 0.0;
        let mut u = Vec::with_capacity(32);
        let mut k = 0usize;
        loop {
            let a = k as f64 * self.h;
            if a >= len {
                break;
            }
            let l = (len - a).min(self.h);
            self.coeffs(k, row, order);
            // u_i = c_i l^i / i!; ∫₀ˡ (Σ c_i s^i/i!)² ds = l Σ_ij u_i u_j/(i + j + 1).
            u.clear();
            let mut term = 1.0;
            for (i, ci) in self.coef.iter().enumerate() {
                if i > 0 {
                    term *= l / i as f64;
                }
                u.push(ci * term);
            }
            let mut s = 0.0;
            for i in 0..u.len() {
                let mut row_sum = 0.5 * u[i] / (2 * i + 1) as f64;
                for j in (i + 1)..u.len() {
                    row_sum += u[j] / (i + j + 1) as f64;
                }
                s += 2.0 * u[i] * row_sum;
            }
            total += l * s;
            k += 1;
        }
        total
    }
}

/// `Σ_i c_i s^i/i!` by Horner.
fn poly_at(c: &[f64], s: f64) -> f64 {
    let mut acc = 0.0;
    for i in (0..c.len()).rev() {
        acc = c[i] + s / (i + 1) as f64 * acc;
    }
    acc
}

/// The augmented matrix `[[A, g], [0, 0]]` whose exponential propagates `x' = A x + g`.
pub fn augmented(a: &Mat<f64>, g: &[f64]) -> Mat<f64> {
    let n = a.nrows();
    Mat::from_fn(n + 1, n + 1, |i, j| {
        if i == n {
            0.0
        } else if j == n {
            g[i]
        } else {
            a[(i, j)]
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use faer::linalg::solvers::DenseSolveCore;

    /// Matrix exponential by scaling and squaring of a degree-13 Taylor polynomial
    /// (‖A/2^s‖₁ ≤ 1/4, truncation below 1e-19 relative), valid for any matrix: the
    /// independent reference for the Taylor cells.
    fn expm(a: &Mat<f64>) -> Mat<f64> {
        let n = a.nrows();
        let norm = (0..n)
            .map(|j| (0..n).map(|i| a[(i, j)].abs()).sum::<f64>())
            .fold(0.0, f64::max);
        let mut s = 0i32;
        if norm > 0.25 {
            s = (norm / 0.25).log2().ceil() as i32;
        }
        let scale = 0.5f64.powi(s);
        let x: Vec<f64> = (0..n * n).map(|k| a[(k / n, k % n)] * scale).collect();
        let mut p = vec![0.0; n * n];
        let mut t = vec![0.0; n * n];
        for i in 0..n {
            p[i * n + i] = 1.0;
        }
        let matmul = |l: &[f64], r: &[f64], out: &mut [f64]| {
            for i in 0..n {
                let row = &mut out[i * n..(i + 1) * n];
                row.iter_mut().for_each(|v| *v = 0.0);
                for k in 0..n {
                    let lik = l[i * n + k];
                    if lik != 0.0 {
                        let rk = &r[k * n..(k + 1) * n];
                        for j in 0..n {
                            row[j] += lik * rk[j];
                        }
                    }
                }
            }
        };
        // Horner: I + X (I + X/2 (I + X/3 (...)))
        for k in (1..=13).rev() {
            matmul(&x, &p, &mut t);
            let f = 1.0 / k as f64;
            for (i, v) in t.iter().enumerate() {
                p[i] = v * f + if i % (n + 1) == 0 { 1.0 } else { 0.0 };
            }
        }
        for _ in 0..s {
            matmul(&p, &p, &mut t);
            std::mem::swap(&mut p, &mut t);
        }
        Mat::from_fn(n, n, |i, j| p[i * n + j])
    }

    #[test]
    fn modal_state_matches_the_oscillator_closed_form() {
        // x'' + 2ζω x' + ω² x = ω² u, u = 1: x = 1 − e^{−ζωt}(cos ω_d t + ζω/ω_d sin ω_d t)
        let (w, z) = (7.0f64, 0.1f64);
        let a = Mat::from_fn(2, 2, |i, j| match (i, j) {
            (0, 1) => 1.0,
            (1, 0) => -w * w,
            (1, 1) => -2.0 * z * w,
            _ => 0.0,
        });
        let m = Modal::new(a, vec![0.0, w * w], vec![1.0, 0.0]).unwrap();
        let alpha = m.coords(&[0.0, 0.0]);
        let wd = w * (1.0 - z * z).sqrt();
        for &t in &[0.0, 0.1, 0.5, 1.3, 4.0] {
            let mut x = [0.0; 2];
            m.state(&alpha, t, &mut x);
            let want = 1.0 - (-z * w * t).exp() * ((wd * t).cos() + z * w / wd * (wd * t).sin());
            assert!((x[0] - want).abs() < 1e-14, "t={t}: {} vs {want}", x[0]);
        }
    }

    #[test]
    fn int_exp_is_continuous_through_the_series_switch() {
        let l = 2.0;
        for &mu in &[c64::new(4.9e-4, 1e-5), c64::new(5.1e-4, 1e-5)] {
            let exact = ((mu * l).exp() - 1.0) / mu;
            let got = int_exp(mu, l, (mu * l).exp());
            assert!((got - exact).norm() < 1e-12 * exact.norm());
        }
        let got = int_exp(c64::new(0.0, 0.0), l, c64::new(1.0, 0.0));
        assert_eq!(got, c64::new(2.0, 0.0));
    }

    #[test]
    fn expm_matches_the_modal_form_and_a_jordan_block() {
        let a = Mat::from_fn(3, 3, |i, j| {
            [[0.0, 1.0, 0.0], [-49.0, -1.4, 0.3], [2.0, 0.0, -5.0]][i][j]
        });
        let m = Modal::new(a.clone(), vec![0.0; 3], vec![0.0; 3]).unwrap();
        let x0 = [0.3, -0.2, 0.1];
        let alpha = m.coords(&x0);
        let mut want = [0.0; 3];
        m.state(&alpha, 0.7, &mut want);
        let e = expm(&(&a * 0.7));
        for i in 0..3 {
            let got: f64 = (0..3).map(|j| e[(i, j)] * x0[j]).sum();
            assert!((got - want[i]).abs() < 1e-13, "{got} vs {}", want[i]);
        }
        // Nilpotent: exp([[0,1],[0,0]] t) = [[1,t],[0,1]]
        let j = Mat::from_fn(2, 2, |i, k| if i == 0 && k == 1 { 2.5 } else { 0.0 });
        let e = expm(&j);
        assert_eq!(
            (e[(0, 0)], e[(0, 1)], e[(1, 0)], e[(1, 1)]),
            (1.0, 2.5, 0.0, 1.0)
        );
    }

    #[test]
    fn taylor_track_matches_closed_forms_across_cells() {
        // Oscillator with a constant force, augmented: x'' + 2ζω x' + ω² x = ω².
        let (w, z) = (70.0f64, 0.05f64);
        let aug = [0.0, 1.0, 0.0, -w * w, -2.0 * z * w, w * w, 0.0, 0.0, 0.0];
        let h = taylor_cell(0.02, w);
        assert!(h * w <= 1.0 + 1e-15);
        let mut tr = TaylorTrack::new(&aug, 3, h, &[0.0, 0.0, 1.0]);
        let wd = w * (1.0 - z * z).sqrt();
        let exact =
            |t: f64| 1.0 - (-z * w * t).exp() * ((wd * t).cos() + z * w / wd * (wd * t).sin());
        let rate = |t: f64| (-z * w * t).exp() * (w * w / wd) * (wd * t).sin();
        for &t in &[0.0, 0.003, 0.0141, 0.25, 0.731, 1.9] {
            let mut x = [0.0; 3];
            tr.state(t, &mut x);
            assert!(
                (x[0] - exact(t)).abs() < 1e-13,
                "t={t}: {} vs {}",
                x[0],
                exact(t)
            );
            assert!((x[1] - rate(t)).abs() < 1e-11 * w, "t={t}");
            // Output of order 1 (velocity) with its derivative (acceleration = −ω²x − 2ζωv + ω²).
            let (v, acc) = tr.output(&[1.0, 0.0, 0.0], 1, t);
            assert!((v - rate(t)).abs() < 1e-11 * w);
            let want_acc = -w * w * exact(t) - 2.0 * z * w * rate(t) + w * w;
            assert!((acc - want_acc).abs() < 1e-9 * w * w, "{acc} vs {want_acc}");
        }
        // A Jordan chain with a constant input: q' = v, v' = 1 → q = t²/2, ∫₀ᴸ q² = L⁵/20.
        let aug = [0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0];
        let mut tr = TaylorTrack::new(&aug, 3, 0.01, &[0.0, 0.0, 1.0]);
        let l = 0.537;
        let got = tr.square_integral(&[1.0, 0.0, 0.0], 0, l);
        let want = l.powi(5) / 20.0;
        assert!((got - want).abs() < 1e-14 * want, "{got} vs {want}");
        let (q, v) = tr.output(&[1.0, 0.0, 0.0], 0, l);
        assert!((q - l * l / 2.0).abs() < 1e-15 && (v - l).abs() < 1e-15);
        // Agrees with the matrix exponential on a non-normal, non-symmetric system.
        let a = Mat::from_fn(4, 4, |i, j| {
            [
                [0.0, 1.0, 0.0, 0.3],
                [-4000.0, -30.0, 800.0, 0.0],
                [0.0, 0.0, -60.0, 1.0],
                [0.0, 0.0, 0.0, 0.0],
            ][i][j]
        });
        let flat: Vec<f64> = (0..16).map(|k| a[(k / 4, k % 4)]).collect();
        let rho = 70.0;
        let mut tr = TaylorTrack::new(&flat, 4, taylor_cell(0.01, rho), &[0.01, -0.2, 0.05, 1.0]);
        let t = 0.4321;
        let e = expm(&(&a * t));
        let mut x = [0.0; 4];
        tr.state(t, &mut x);
        for i in 0..4 {
            let want: f64 = (0..4).map(|j| e[(i, j)] * [0.01, -0.2, 0.05, 1.0][j]).sum();
            assert!(
                (x[i] - want).abs() < 1e-12 * (1.0 + want.abs()),
                "{i}: {} vs {want}",
                x[i]
            );
        }
    }

    #[test]
    fn small_eigensolver_matches_faer() {
        let cases: Vec<(usize, Vec<f64>)> = vec![
            (2, vec![0.0, 1.0, -49.0, -1.4]),
            (3, vec![0.0, 1.0, 0.0, -49.0, -1.4, 0.3, 2.0, 0.0, -5.0]),
            (
                4,
                vec![
                    0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, -4000.0, 800.0, -30.0, 20.0, 120.0,
                    -5000.0, 3.0, -60.0,
                ],
            ),
            (
                5,
                (0..25)
                    .map(|q| ((q * 37 % 17) as f64 - 8.0) * if q % 6 == 0 { 3.0 } else { 1.0 })
                    .collect(),
            ),
        ];
        for (n, a) in cases {
            let m = Mat::from_fn(n, n, |i, j| a[i * n + j]);
            let mut want = m.eigenvalues().unwrap();
            let (mut got, v) = small_eigen(&a, n).unwrap();
            let key = |z: &c64| (z.re, z.im);
            want.sort_by(|x, y| key(x).partial_cmp(&key(y)).unwrap());
            let mut sorted = got.clone();
            sorted.sort_by(|x, y| key(x).partial_cmp(&key(y)).unwrap());
            let scale = a.iter().fold(1.0f64, |s, x| s.max(x.abs()));
            for (g, w) in sorted.iter().zip(&want) {
                assert!((g - w).norm() < 1e-11 * scale, "n={n}: {g} vs {w}");
            }
            // A v = λ v for every column.
            for (j, l) in got.iter_mut().enumerate() {
                for i in 0..n {
                    let av: c64 = (0..n).map(|k| v[k * n + j] * a[i * n + k]).sum();
                    assert!(
                        (av - *l * v[i * n + j]).norm() < 1e-10 * scale,
                        "n={n} col {j}"
                    );
                }
            }
        }
    }

    #[test]
    fn lu_factor_and_both_solves_match_faer_with_row_swaps() {
        use faer::linalg::solvers::Solve;
        // Entries whose column maxima sit in different rows force a swap at every step;
        // two right-hand sides on one factorisation, as inverse iteration uses them.
        let n = 7;
        let a = Mat::from_fn(n, n, |i, j| {
            c64::new(
                ((i * 5 + j * 3) % 11) as f64 - 5.0 + if i == (j + 3) % n { 9.0 } else { 0.0 },
                0.1 * ((i + 2 * j) % 5) as f64,
            )
        });
        let mut lu: Vec<c64> = (0..n * n).map(|q| a[(q / n, q % n)]).collect();
        let mut piv = [0usize; 7];
        assert!(lu_factor(&mut lu, &mut piv, n));
        assert!(piv.iter().enumerate().filter(|(c, p)| c != *p).count() >= 3);
        for rhs in 0..2 {
            let b = Mat::from_fn(n, 1, |i, _| {
                c64::new(1.0 + (i * rhs) as f64, -0.5 * i as f64)
            });
            let want = a.partial_piv_lu().solve(&b);
            let mut x: Vec<c64> = (0..n).map(|i| b[(i, 0)]).collect();
            lu_solve(&lu, &piv, &mut x, n);
            for i in 0..n {
                assert!((x[i] - want[(i, 0)]).norm() < 1e-12 * want[(i, 0)].norm().max(1.0));
            }
            // The transposed system on the same factors (left eigenvectors use it).
            let want = a.transpose().to_owned().partial_piv_lu().solve(&b);
            let mut y: Vec<c64> = (0..n).map(|i| b[(i, 0)]).collect();
            lu_solve_transposed(&lu, &piv, &mut y, n);
            for i in 0..n {
                assert!((y[i] - want[(i, 0)]).norm() < 1e-12 * want[(i, 0)].norm().max(1.0));
            }
        }
    }

    #[test]
    fn left_and_right_eigenvectors_satisfy_their_equations() {
        // Left eigenvectors of a real matrix (the seed's ISD state matrix: three pairs):
        // wᵀ A = λ wᵀ to rounding.
        let layout = crate::model::Layout::preset("shen-isd").unwrap();
        let v = crate::model::default_values();
        let ss = crate::model::StateSpace::of_point(&layout, &v, 944.0).unwrap();
        let n = ss.a.nrows();
        let ar: Vec<f64> = (0..n * n).map(|q| ss.a[(q / n, q % n)]).collect();
        let scale = ar.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        for l in small_eigenvalues(&ar, n).unwrap() {
            let (v, w) = eigenvectors(&ar, n, l, scale, true).unwrap();
            for j in 0..n {
                let wa: c64 = (0..n).map(|i| w[i] * ar[i * n + j]).sum();
                let av: c64 = (0..n).map(|k| v[k] * ar[j * n + k]).sum();
                assert!((wa - l * w[j]).norm() < 1e-12 * scale, "left {l}");
                assert!((av - l * v[j]).norm() < 1e-12 * scale, "right {l}");
            }
        }
    }

    #[test]
    fn small_inverse_matches_faer_lu() {
        let n = 7;
        let a = Mat::from_fn(n, n, |i, j| {
            ((i * 7 + j * 3) % 11) as f64 - 5.0 + if i == j { 0.5 } else { 0.0 }
        });
        let flat: Vec<f64> = (0..n * n).map(|q| a[(q / n, q % n)]).collect();
        let got = small_inverse(&flat, n).unwrap();
        let want = a.partial_piv_lu().inverse();
        for q in 0..n * n {
            let w = want[(q / n, q % n)];
            assert!(
                (got[q] - w).abs() < 1e-12 * (1.0 + w.abs()),
                "{q}: {} vs {w}",
                got[q]
            );
        }
        let ac = Mat::from_fn(n, n, |i, j| {
            c64::new(a[(i, j)], (i as f64 - j as f64) * 0.3)
        });
        let flat: Vec<c64> = (0..n * n).map(|q| ac[(q / n, q % n)]).collect();
        let got = small_inverse(&flat, n).unwrap();
        let want = ac.partial_piv_lu().inverse();
        for q in 0..n * n {
            let w = want[(q / n, q % n)];
            assert!((got[q] - w).norm() < 1e-12 * (1.0 + w.norm()));
        }
        assert!(small_inverse(&[1.0, 2.0, 2.0, 4.0], 2).is_none());
    }

    #[test]
    fn refine_root_finds_cos_zero() {
        let ends = (1f64.cos(), 2f64.cos());
        let r = refine_root(|x: f64| (x.cos(), -x.sin()), 1.0, 2.0, 1.0, ends, 0.0);
        assert!((r - std::f64::consts::FRAC_PI_2).abs() < 1e-15);
    }
}
#[cfg(test)]
mod hermite_guess_tests {
    /// The cubic's root is fourth-order accurate: on cos over [1, 2] (Δ = 1) it is within
    /// 2e-4 of π/2 where the secant is 5.8e-3 off; on a Δ = 0.1 cell, within 1e-6.
    #[test]
    fn hermite_guess_beats_the_secant() {
        let (f, df) = (|t: f64| t.cos(), |t: f64| -t.sin());
        let g = super::hermite_guess(1.0, 2.0, (f(1.0), f(2.0)), (df(1.0), df(2.0)));
        let secant = 1.0 + f(1.0) / (f(1.0) - f(2.0));
        let root = std::f64::consts::FRAC_PI_2;
        assert!((g - root).abs() < 2e-4, "{g}");
        assert!((secant - root).abs() > 5e-3);
        let shifted = |t: f64| t.cos() - 0.5;
        let g = super::hermite_guess(1.0, 1.1, (shifted(1.0), shifted(1.1)), (df(1.0), df(1.1)));
        assert!((g - 0.5f64.acos()).abs() < 1e-6, "{g}");
        // A guess that would leave the bracket falls back to the secant.
        let g = super::hermite_guess(0.0, 1.0, (1.0, -1.0), (50.0, 50.0));
        assert!(g > 0.0 && g < 1.0);
    }
}
