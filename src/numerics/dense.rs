//! Small dense kernels on row-major slices: LU with partial pivoting and its two solves,
//! Gauss-Jordan inverses, the inverse and solve with a residual check on faer matrices, and
//! the two helpers every module shares (`dot`, `row_major`).

// Small dense kernels: explicit indices read closer to the formulas.
#![allow(clippy::needless_range_loop)]

use faer::{c64, Mat};

/// `Σ a_i b_i` in index order (the one summation order every path uses, so results do not
/// depend on which module computes a product).
#[inline]
pub fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// `row · A` (a row vector times a matrix), summed in index order.
pub fn row_times(row: &[f64], a: &Mat<f64>) -> Vec<f64> {
    (0..a.ncols())
        .map(|j| (0..a.nrows()).map(|i| row[i] * a[(i, j)]).sum())
        .collect()
}

/// `A x`, summed in index order.
pub fn mat_vec(a: &Mat<f64>, x: &[f64]) -> Vec<f64> {
    (0..a.nrows())
        .map(|i| (0..a.ncols()).map(|j| a[(i, j)] * x[j]).sum())
        .collect()
}

/// The entries of a faer matrix, row-major.
pub fn row_major<T: Copy>(m: faer::MatRef<'_, T>) -> Vec<T> {
    let (r, c) = (m.nrows(), m.ncols());
    let mut out = Vec::with_capacity(r * c);
    for i in 0..r {
        for j in 0..c {
            out.push(m[(i, j)]);
        }
    }
    out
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

/// A small inverse counts as singular to working precision when m·m⁻¹ − I exceeds this.
pub const INVERSE_RESIDUAL: f64 = 1e-8;
/// LU pivots that spread by more than 1/this send [`checked_solve`] to the residual test.
pub const PIVOT_SPREAD: f64 = 1e-6;

/// The largest system [`lu_factor`] callers keep their pivots on the stack for.
pub const MAX_LU: usize = 32;

/// Calls `f(args…, n)` with `n` a compile-time constant for the sizes a suspension's state
/// and node matrices have (2 to 8), so a small kernel's loops unroll and its index checks
/// fold away; other sizes run the same code with `n` at run time. The arithmetic is the same
/// either way: the same bits.
macro_rules! at_size {
    ($n:expr, $f:ident($($arg:expr),*)) => {
        match $n {
            2 => $f($($arg,)* 2),
            3 => $f($($arg,)* 3),
            4 => $f($($arg,)* 4),
            5 => $f($($arg,)* 5),
            6 => $f($($arg,)* 6),
            7 => $f($($arg,)* 7),
            8 => $f($($arg,)* 8),
            n => $f($($arg,)* n),
        }
    };
}
pub(crate) use at_size;

/// LU factorisation with partial pivoting of a small dense matrix (row-major n × n) in
/// place: U on and above the diagonal, below it the multipliers of each elimination step
/// in the rows of that step, `piv[c]` the row swapped into place c. False when a pivot vanishes (then `a` is partly overwritten).
#[inline(always)]
pub fn lu_factor<T: Scalar>(a: &mut [T], piv: &mut [usize], n: usize) -> bool {
    at_size!(n, lu_factor_n(a, piv))
}

#[inline(always)]
fn lu_factor_n<T: Scalar>(a: &mut [T], piv: &mut [usize], n: usize) -> bool {
    let (a, piv) = (&mut a[..n * n], &mut piv[..n]);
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
#[inline(always)]
pub fn lu_solve<T: Scalar>(lu: &[T], piv: &[usize], b: &mut [T], n: usize) {
    at_size!(n, lu_solve_n(lu, piv, b))
}

#[inline(always)]
fn lu_solve_n<T: Scalar>(lu: &[T], piv: &[usize], b: &mut [T], n: usize) {
    let (lu, piv, b) = (&lu[..n * n], &piv[..n], &mut b[..n]);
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
#[inline(always)]
pub fn lu_solve_transposed<T: Scalar>(lu: &[T], piv: &[usize], b: &mut [T], n: usize) {
    at_size!(n, lu_solve_transposed_n(lu, piv, b))
}

#[inline(always)]
fn lu_solve_transposed_n<T: Scalar>(lu: &[T], piv: &[usize], b: &mut [T], n: usize) {
    let (lu, piv, b) = (&lu[..n * n], &piv[..n], &mut b[..n]);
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
    let mut out = vec![T::ZERO; n * n];
    small_inverse_into(a, n, &mut out).then_some(out)
}

/// The size up to which [`small_inverse_into`] keeps its tableau on the stack.
const STACK_INVERSE: usize = 8;

/// [`small_inverse`] into `out` (n × n); false when a pivot vanishes.
pub fn small_inverse_into<T: Scalar>(a: &[T], n: usize, out: &mut [T]) -> bool {
    if n <= STACK_INVERSE {
        let mut t = [T::ZERO; 2 * STACK_INVERSE * STACK_INVERSE];
        return at_size!(n, gauss_jordan(a, out, &mut t));
    }
    let mut t = vec![T::ZERO; 2 * n * n];
    gauss_jordan(a, out, &mut t, n)
}

#[inline(always)]
fn gauss_jordan<T: Scalar>(a: &[T], out: &mut [T], t: &mut [T], n: usize) -> bool {
    let w = 2 * n;
    let t = &mut t[..n * w];
    t.fill(T::ZERO);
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
            return false;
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
    for (q, x) in out[..n * n].iter_mut().enumerate() {
        *x = t[(q / n) * w + n + q % n];
    }
    true
}

/// The scaled argument's 1-norm bound of [`expm`] and its Taylor degree: the truncation is
/// below 0.5¹⁹/19! ≈ 1.6e-23 of the norm, far under rounding.
const EXPM_SCALED: f64 = 0.5;
const EXPM_DEGREE: usize = 18;

/// e^{A t} of a small row-major n × n matrix: the Taylor series of A t / 2^s (scaled to a
/// 1-norm of at most 1/2), squared s times. Tested against faer's eigendecomposition.
pub fn expm(a: &[f64], n: usize, t: f64) -> Vec<f64> {
    let norm = (0..n)
        .map(|j| (0..n).map(|i| a[i * n + j].abs()).sum::<f64>())
        .fold(0.0, f64::max)
        * t.abs();
    let s = if norm > EXPM_SCALED {
        (norm / EXPM_SCALED).log2().ceil() as i32
    } else {
        0
    };
    let h = t / 2f64.powi(s);
    let x = Dense::from_fn(n, n, |i, j| a[i * n + j] * h);
    // Horner: I + X (I + X/2 (I + X/3 (…))).
    let eye = Dense::from_fn(n, n, |i, j| if i == j { 1.0 } else { 0.0 });
    let mut e = eye.clone();
    for k in (1..=EXPM_DEGREE).rev() {
        e = eye.clone().add_scaled(1.0 / k as f64, &x.mul(&e));
    }
    for _ in 0..s {
        e = e.mul(&e);
    }
    e.d
}

/// A small row-major matrix for the reduction's products: plain loops in a fixed order,
/// which at these sizes beat a general matrix library's set-up many times over.
#[derive(Clone, Debug)]
pub(crate) struct Dense {
    pub rows: usize,
    pub cols: usize,
    pub d: Vec<f64>,
}

impl Dense {
    pub(crate) fn zeros(rows: usize, cols: usize) -> Dense {
        Dense {
            rows,
            cols,
            d: vec![0.0; rows * cols],
        }
    }

    pub(crate) fn from_fn(rows: usize, cols: usize, f: impl Fn(usize, usize) -> f64) -> Dense {
        let d = (0..rows * cols).map(|q| f(q / cols, q % cols)).collect();
        Dense { rows, cols, d }
    }

    /// The rows × cols block of `m` at the given indices.
    pub(crate) fn select(m: &Mat<f64>, rows: &[usize], cols: &[usize]) -> Dense {
        Dense::from_fn(rows.len(), cols.len(), |i, j| m[(rows[i], cols[j])])
    }

    pub(crate) fn at(&self, i: usize, j: usize) -> f64 {
        self.d[i * self.cols + j]
    }

    pub(crate) fn set(&mut self, i: usize, j: usize, v: f64) {
        self.d[i * self.cols + j] = v;
    }

    pub(crate) fn mul(&self, o: &Dense) -> Dense {
        debug_assert_eq!(self.cols, o.rows);
        let mut out = Dense::zeros(self.rows, o.cols);
        let (sc, oc) = (self.cols, o.cols);
        for i in 0..self.rows {
            add_row_times(
                &mut out.d[i * oc..(i + 1) * oc],
                &self.d[i * sc..(i + 1) * sc],
                &o.d,
            );
        }
        out
    }

    /// self + s·o, element-wise.
    pub(crate) fn add_scaled(mut self, s: f64, o: &Dense) -> Dense {
        debug_assert_eq!((self.rows, self.cols), (o.rows, o.cols));
        for (x, y) in self.d.iter_mut().zip(&o.d) {
            *x += s * y;
        }
        self
    }

    pub(crate) fn neg(mut self) -> Dense {
        self.d.iter_mut().for_each(|x| *x = -*x);
        self
    }

    /// Inverse, or None when singular to working precision ([`checked_inverse_into`]).
    pub(crate) fn checked_inverse(&self) -> Option<Dense> {
        let n = self.rows;
        let mut inv = Dense::zeros(n, n);
        checked_inverse_into(&self.d, n, &mut inv.d).then_some(inv)
    }
}

/// The inverse of a small row-major n × n matrix into `out`: false when it is singular to
/// working precision (a vanishing pivot, a non-finite entry, or a residual of a·a⁻¹ − I
/// of [`INVERSE_RESIDUAL`] or more). The residual's product skips zero entries of `a`, as
/// [`Dense::mul`] does.
pub(crate) fn checked_inverse_into(a: &[f64], n: usize, out: &mut [f64]) -> bool {
    if n == 0 {
        return true;
    }
    let out = &mut out[..n * n];
    if !small_inverse_into(a, n, out) || !out.iter().all(|x| x.is_finite()) {
        return false;
    }
    let mut err: f64 = 0.0;
    let (mut stack, mut heap) = ([0.0f64; STACK_INVERSE], vec![]);
    let row = on_stack_or_heap(&mut stack, &mut heap, n, 0.0);
    for i in 0..n {
        row.fill(0.0);
        add_row_times(row, &a[i * n..(i + 1) * n], out);
        for j in 0..n {
            let e = row[j] - if i == j { 1.0 } else { 0.0 };
            err = err.max(e.abs());
        }
    }
    err < INVERSE_RESIDUAL
}

/// `row += x · m` for a row `x` of k entries and `m` row-major k × `row.len()`, skipping the
/// zero entries of `x`: the order of every small product of the reduction ([`Dense::mul`]),
/// so a path that calls it sums as they do.
#[inline(always)]
pub(crate) fn add_row_times(row: &mut [f64], x: &[f64], m: &[f64]) {
    let cols = row.len();
    for (k, &xk) in x.iter().enumerate() {
        if xk == 0.0 {
            continue;
        }
        for (r, y) in row.iter_mut().zip(&m[k * cols..(k + 1) * cols]) {
            *r += xk * y;
        }
    }
}

/// A work buffer of `len` entries: the front of `stack` when it is long enough, else `heap`
/// resized to `len` (new entries `fill`), so small sizes need no allocation.
pub(crate) fn on_stack_or_heap<'a, T: Copy>(
    stack: &'a mut [T],
    heap: &'a mut Vec<T>,
    len: usize,
    fill: T,
) -> &'a mut [T] {
    if len <= stack.len() {
        &mut stack[..len]
    } else {
        heap.resize(len, fill);
        heap
    }
}

/// Inverse of a small matrix, or None when it is singular to working precision
/// ([`Dense::checked_inverse`]'s test).
pub fn checked_inverse(m: &Mat<f64>) -> Option<Mat<f64>> {
    let n = m.nrows();
    let inv = Dense::from_fn(n, n, |i, j| m[(i, j)]).checked_inverse()?;
    Some(Mat::from_fn(n, n, |i, j| inv.at(i, j)))
}

/// The solution of `m x = rhs`, or None when m is singular to working precision. One LU
/// factorisation; where its pivots spread by more than 1e6 (a possibly ill-conditioned m)
/// the decision is [`checked_inverse`]'s residual test.
pub fn checked_solve(m: &Mat<f64>, rhs: &[f64]) -> Option<Vec<f64>> {
    let n = m.nrows();
    if n > MAX_LU {
        let inv = checked_inverse(m)?;
        return Some(
            (0..n)
                .map(|i| (0..n).map(|j| inv[(i, j)] * rhs[j]).sum())
                .collect(),
        );
    }
    let mut lu: Vec<f64> = row_major(m.as_ref());
    let mut piv = [0usize; MAX_LU];
    if !lu_factor(&mut lu, &mut piv[..n], n) {
        return None;
    }
    let (lo, hi) = (0..n)
        .map(|i| lu[i * n + i].abs())
        .fold((f64::INFINITY, 0.0f64), |(lo, hi), p| {
            (lo.min(p), hi.max(p))
        });
    if lo < PIVOT_SPREAD * hi {
        checked_inverse(m)?;
    }
    let mut x = rhs.to_vec();
    lu_solve(&lu, &piv[..n], &mut x, n);
    x.iter().all(|v| v.is_finite()).then_some(x)
}
