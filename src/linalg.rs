//! Small dense linear algebra for the hot paths: the modal form of an affine LTI system
//! `x' = A x + g` (faer's eigendecomposition, done once per mode) and the scalar tools built on
//! it (stable `(e^z − 1)/z`, safeguarded Newton root refinement).

// Small dense kernels: explicit indices read closer to the formulas.
#![allow(clippy::needless_range_loop)]

use faer::linalg::solvers::DenseSolveCore;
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
}

#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ModalError {
    #[error("eigendecomposition failed")]
    Eigen,
    #[error("nearly defective modes (eigenvector condition {0:.1e})")]
    Defective(f64),
}

impl Modal {
    /// `xss`: an equilibrium, `A xss + g = 0` (the caller owns how it is found: sliding
    /// modes have a singular A and pick the equilibrium on their surface).
    pub fn new(a: Mat<f64>, g: Vec<f64>, xss: Vec<f64>) -> Result<Modal, ModalError> {
        let n = a.nrows();
        let eig = a.eigen().map_err(|_| ModalError::Eigen)?;
        let u = eig.U();
        let s = eig.S();
        let lam: Vec<c64> = (0..n).map(|i| s[i]).collect();
        let vm: Mat<c64> = Mat::from_fn(n, n, |i, j| u[(i, j)]);
        let vinv_m = vm.partial_piv_lu().inverse();
        let norm = |m: &Mat<c64>| {
            (0..n)
                .map(|i| (0..n).map(|j| m[(i, j)].norm()).sum::<f64>())
                .fold(0.0, f64::max)
        };
        let cond = norm(&vm) * norm(&vinv_m);
        if !cond.is_finite() || cond > MAX_EIGENVECTOR_CONDITION {
            return Err(ModalError::Defective(cond));
        }
        let mut v = vec![c64::new(0.0, 0.0); n * n];
        let mut vinv = v.clone();
        for i in 0..n {
            for j in 0..n {
                v[i * n + j] = vm[(i, j)];
                vinv[i * n + j] = vinv_m[(i, j)];
            }
        }
        Ok(Modal {
            n,
            lam,
            v,
            vinv,
            xss,
            a,
            g,
        })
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

/// ∫₀ᴸ e^{μτ} dτ = (e^{μL} − 1)/μ, given e^{μL}; stable as μL → 0.
#[inline]
pub fn int_exp(mu: c64, l: f64, emul: c64) -> c64 {
    let z = mu * l;
    if z.norm() < 1e-3 {
        // L (1 + z/2 + z²/6 + z³/24 + z⁴/120): truncation below 1e-17 relative.
        let one = c64::new(1.0, 0.0);
        (one + z * (0.5 + z * (1.0 / 6.0 + z * (1.0 / 24.0 + z / 120.0)))) * l
    } else {
        (emul - 1.0) / mu
    }
}

/// Safeguarded Newton on [lo, hi] where `f(lo)` has sign `sign_lo` (a label: f may be ~0 at
/// lo when lo is the previous root) and `f(hi)` the opposite sign or zero. `f` returns
/// (value, derivative). Converges to the crossing to within a few ulps.
pub fn refine_root(f: impl Fn(f64) -> (f64, f64), mut lo: f64, mut hi: f64, sign_lo: f64) -> f64 {
    let mut x = 0.5 * (lo + hi);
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
        if width <= 2.0 * f64::EPSILON * hi.abs().max(lo.abs()).max(1e-300) {
            return hi;
        }
        let xn = x - fx / dfx;
        let step = (xn - x).abs();
        if xn.is_finite() && xn > lo && xn < hi && step < 0.5 * last_step {
            if step <= 2.0 * f64::EPSILON * x.abs().max(1e-300) {
                return xn;
            }
            last_step = step;
            x = xn;
        } else {
            last_step = width;
            x = 0.5 * (lo + hi);
        }
    }
    hi
}

/// Matrix exponential by scaling and squaring of a degree-13 Taylor polynomial
/// (‖A/2^s‖₁ ≤ 1/4, truncation below 1e-19 relative). Valid for any matrix, defective or
/// not. Works on flat buffers: it sits on the hot path of sliding segments.
pub fn expm(a: &Mat<f64>) -> Mat<f64> {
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
    fn refine_root_finds_cos_zero() {
        let r = refine_root(|x: f64| (x.cos(), -x.sin()), 1.0, 2.0, 1.0);
        assert!((r - std::f64::consts::FRAC_PI_2).abs() < 1e-15);
    }
}
