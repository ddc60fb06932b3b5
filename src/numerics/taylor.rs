//! Cell-wise Taylor series of an augmented linear system: the exact closed form of modes
//! whose eigenvectors do not form a basis (sliding, where the inerter node becomes a double
//! integrator, and the dead band's secular slides).

// Small dense kernels: explicit indices read closer to the formulas.
#![allow(clippy::needless_range_loop)]

use faer::Mat;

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
    /// Stacks of the cells `base ..`: rows of m values, `D_0` first. A window of the last
    /// `TAYLOR_WINDOW` cells is kept (the march reads only the cells of its probe interval),
    /// so a long segment does not grow memory; an older cell is rebuilt from cell 0.
    stacks: std::collections::VecDeque<Vec<f64>>,
    base: usize,
    first: Vec<f64>,
    /// Series coefficients of the output being evaluated (reused, no allocation per call).
    coef: Vec<f64>,
}

/// Consecutive negligible terms that end a stack (one could be a chance cancellation).
const TAYLOR_ORDER_PAD: usize = 2;
const TAYLOR_MAX_TERMS: usize = 96;
/// Cells of a track kept in memory (see `TaylorTrack::stacks`).
const TAYLOR_WINDOW: usize = 64;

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
            stacks: std::collections::VecDeque::new(),
            base: 0,
            first: Vec::new(),
            coef: Vec::with_capacity(32),
        };
        let s = t.build(x0);
        t.first = s.clone();
        t.stacks.push_back(s);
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

    /// The stack of cell k (built from the cells before it, bit for bit the same however
    /// often it is rebuilt).
    fn stack(&mut self, k: usize) -> &[f64] {
        if k < self.base {
            self.stacks.clear();
            self.stacks.push_back(self.first.clone());
            self.base = 0;
        }
        while self.base + self.stacks.len() <= k {
            let last = self.stacks.back().expect("a cell is kept");
            let mut next = vec![0.0; self.m];
            Self::series(last, self.m, 0, self.h, &mut next);
            let s = self.build(&next);
            self.stacks.push_back(s);
            if self.stacks.len() > TAYLOR_WINDOW {
                self.stacks.pop_front();
                self.base += 1;
            }
        }
        &self.stacks[k - self.base]
    }

    /// How many cells' stacks the track holds now.
    pub fn cells_kept(&self) -> usize {
        self.stacks.len()
    }

    /// Like [`Self::derivs`] at the start of cell k, where the series is its first rows.
    pub fn derivs_at_cell(&mut self, k: usize, max_order: usize, out: &mut [f64]) {
        let m = self.m;
        self.stack(k);
        let st = &self.stacks[k - self.base];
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
        let st = &self.stacks[k - self.base];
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
        let st = &self.stacks[k - self.base];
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
