//! A small real eigensolver: Hessenberg reduction, Francis double-shift QR and inverse
//! iteration for the vectors, with faer as the fallback (and the reference in the tests).

// Small dense kernels: explicit indices read closer to the formulas.
#![allow(clippy::needless_range_loop)]

use faer::c64;

use super::dense::{
    at_size, lu_factor, lu_solve, lu_solve_transposed, on_stack_or_heap, Scalar, MAX_LU,
};

/// Eigenvalues of a small real matrix (row-major n × n): reduction to Hessenberg form by
/// stabilised elementary similarity transforms, then the Francis double-shift QR iteration.
/// Complex eigenvalues come as adjacent conjugate pairs. None if the iteration does not
/// converge (the caller falls back to faer). Tested against faer.
pub fn small_eigenvalues(a: &[f64], n: usize) -> Option<Vec<c64>> {
    let mut h = a.to_vec();
    balance(&mut h, n);
    balanced_eigenvalues(&h, n)
}

/// [`small_eigenvalues`] of a matrix [`balance`] has already balanced (row-major n × n),
/// for a caller that keeps the balanced matrix: the same eigenvalues, as balancing it again
/// would leave it as it is. Works on a copy (on the stack up to [`STACK_N`]).
pub fn balanced_eigenvalues(a: &[f64], n: usize) -> Option<Vec<c64>> {
    let (mut stack, mut heap) = ([0.0; STACK_N * STACK_N], vec![]);
    let h = on_stack_or_heap(&mut stack, &mut heap, n * n, 0.0);
    h.copy_from_slice(&a[..n * n]);
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the processor reports AVX2.
            return unsafe { schur_eigenvalues_avx2(h, n) };
        }
    }
    schur_eigenvalues(h, n)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn schur_eigenvalues_avx2(h: &mut [f64], n: usize) -> Option<Vec<c64>> {
    schur_eigenvalues(h, n)
}

/// The build of [`balanced_eigenvalues`] and [`eigenvectors`] without AVX2, for the test
/// that both builds give the same bits.
#[cfg(test)]
pub(super) fn portable(a: &[f64], n: usize, v: &mut [c64], w: &mut [c64]) -> Option<Vec<c64>> {
    let lam = schur_eigenvalues(&mut a.to_vec(), n)?;
    let scale = a.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let mut m = vec![c64::ZERO; n * n];
    eigenvectors_in(a, lam[0], scale, v, Some(w), &mut m, n).then_some(lam)
}

/// Hessenberg reduction and QR iteration of `h` (destroyed) at a compile-time size.
#[inline(always)]
fn schur_eigenvalues(h: &mut [f64], n: usize) -> Option<Vec<c64>> {
    at_size!(n, hessenberg(h));
    let (mut sr, mut si, mut hr, mut hi) = ([0.0; STACK_N], [0.0; STACK_N], vec![], vec![]);
    let wr = on_stack_or_heap(&mut sr, &mut hr, n, 0.0);
    let wi = on_stack_or_heap(&mut si, &mut hi, n, 0.0);
    if !at_size!(n, hqr(h, wr, wi)) {
        return None;
    }
    Some((0..n).map(|i| c64::new(wr[i], wi[i])).collect())
}

/// The eigenvalues of a small real matrix (row-major n × n): [`small_eigenvalues`], or
/// faer's where that iteration does not converge; None where neither gives them.
pub fn eigenvalues(a: &[f64], n: usize) -> Option<Vec<c64>> {
    small_eigenvalues(a, n).or_else(|| {
        faer::Mat::from_fn(n, n, |i, j| a[i * n + j])
            .eigenvalues()
            .ok()
    })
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
    let mut v = vec![c64::ZERO; n];
    eigenvectors(a, n, l, scale, &mut v, None).then_some(v)
}

/// The size up to which [`eigenvectors`] factors on the stack.
const STACK_N: usize = 8;

/// Unit right eigenvector v (A v = λ v) of a small real matrix at a computed eigenvalue λ
/// into `v` and, if `left` is given, the unit left one w (wᵀ A = λ wᵀ) into it, by two steps
/// of inverse iteration each on one factorisation of A − μI, μ a hair off λ. False if the
/// elimination fails.
pub fn eigenvectors(
    a: &[f64],
    n: usize,
    l: c64,
    scale: f64,
    v: &mut [c64],
    left: Option<&mut [c64]>,
) -> bool {
    if n > MAX_LU {
        return false;
    }
    if n <= STACK_N {
        let mut m = [c64::ZERO; STACK_N * STACK_N];
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx2") {
                // SAFETY: the processor reports AVX2.
                return unsafe { eigenvectors_avx2(a, l, scale, v, left, &mut m, n) };
            }
        }
        return at_size!(n, eigenvectors_in(a, l, scale, v, left, &mut m));
    }
    let mut m = vec![c64::ZERO; n * n];
    eigenvectors_in(a, l, scale, v, left, &mut m, n)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn eigenvectors_avx2(
    a: &[f64],
    l: c64,
    scale: f64,
    v: &mut [c64],
    left: Option<&mut [c64]>,
    m: &mut [c64],
    n: usize,
) -> bool {
    at_size!(n, eigenvectors_in(a, l, scale, v, left, m))
}

#[inline(always)]
fn eigenvectors_in(
    a: &[f64],
    l: c64,
    scale: f64,
    v: &mut [c64],
    left: Option<&mut [c64]>,
    m: &mut [c64],
    n: usize,
) -> bool {
    let (a, m, v) = (&a[..n * n], &mut m[..n * n], &mut v[..n]);
    // A shift a hair off the eigenvalue keeps the elimination regular.
    let mu = l + c64::new(1e-14 * scale, 1e-14 * scale);
    let start = |v: &mut [c64]| {
        for (i, z) in v.iter_mut().enumerate() {
            *z = c64::new(1.0 + 0.1 * i as f64, 0.05 * i as f64);
        }
    };
    // Two solves with one factorisation: the first already amplifies the eigenvector by
    // ~1e14 against the others, the second removes what a poor start leaves (one is not
    // enough for 1e-14 states).
    for (x, &y) in m.iter_mut().zip(a) {
        *x = c64::new(y, 0.0);
    }
    for i in 0..n {
        m[i * n + i] -= mu;
    }
    let mut piv = [0usize; MAX_LU];
    if !lu_factor(m, &mut piv[..n], n) {
        return false;
    }
    let normalise = |v: &mut [c64]| -> bool {
        let norm = v.iter().map(|z| z.norm_sqr()).sum::<f64>().sqrt();
        if !(norm.is_finite() && norm > 0.0) {
            return false;
        }
        v.iter_mut().for_each(|z| *z /= norm);
        true
    };
    start(v);
    for _ in 0..2 {
        lu_solve(m, &piv[..n], v, n);
        if !normalise(v) {
            return false;
        }
    }
    if let Some(w) = left {
        let w = &mut w[..n];
        start(w);
        for _ in 0..2 {
            lu_solve_transposed(m, &piv[..n], w, n);
            if !normalise(w) {
                return false;
            }
        }
    }
    true
}

/// Balances `a` (row-major n × n) in place by a diagonal similarity of powers of two,
/// `a ← D⁻¹ a D` (exact: the eigenvalues do not move), so that each row and its column have
/// about the same norm, and returns D's diagonal. A state matrix's entries span 1 to k/m,
/// and rounding in the QR iteration and in inverse iteration is relative to the matrix's
/// norm, which balancing brings down to about the spectrum's. Balancing a balanced matrix
/// leaves it as it is.
pub fn balance(a: &mut [f64], n: usize) -> Vec<f64> {
    at_size!(n, balance_n(a))
}

#[inline(always)]
fn balance_n(a: &mut [f64], n: usize) -> Vec<f64> {
    let a = &mut a[..n * n];
    const RADIX: f64 = 2.0;
    let mut d = vec![1.0; n];
    loop {
        let mut done = true;
        for i in 0..n {
            let (mut c, mut r) = (0.0f64, 0.0f64);
            for j in 0..n {
                if j != i {
                    c += a[j * n + i].abs();
                    r += a[i * n + j].abs();
                }
            }
            if c == 0.0 || r == 0.0 {
                continue;
            }
            let s = c + r;
            let mut f = 1.0;
            let (lo, hi) = (r / RADIX, r * RADIX);
            while c < lo {
                f *= RADIX;
                c *= RADIX * RADIX;
            }
            while c > hi {
                f /= RADIX;
                c /= RADIX * RADIX;
            }
            if (c + r) / f < BALANCE_GAIN * s {
                done = false;
                d[i] *= f;
                for j in 0..n {
                    a[i * n + j] /= f;
                    a[j * n + i] *= f;
                }
            }
        }
        if done {
            return d;
        }
    }
}

/// A balancing step is taken when it shrinks a row and column's norm below this fraction.
const BALANCE_GAIN: f64 = 0.95;

/// Reduces `a` (row-major n × n) to upper Hessenberg form in place, keeping its eigenvalues.
#[inline(always)]
fn hessenberg(a: &mut [f64], n: usize) {
    let a = &mut a[..n * n];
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

/// Eigenvalues (real parts into `wr`, imaginary into `wi`) of an upper Hessenberg matrix by
/// the Francis double-shift QR iteration with exceptional shifts; `h` is destroyed. False if
/// the iteration does not converge.
#[allow(clippy::many_single_char_names)]
#[inline(always)]
fn hqr(h: &mut [f64], wr: &mut [f64], wi: &mut [f64], n: usize) -> bool {
    let h = &mut h[..n * n];
    let at = |i: isize, j: isize| (i as usize) * n + j as usize;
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
                return false;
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
    true
}

/// Pairs each eigenvalue with positive imaginary part to its conjugate (eigenvector
/// columns conjugate too); any eigenvalue left unpaired counts once.
#[allow(clippy::type_complexity)]
pub(crate) fn conjugate_half(
    lam: &[c64],
    v: &[c64],
    n: usize,
) -> (Vec<usize>, Vec<f64>, Vec<(usize, bool)>) {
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
