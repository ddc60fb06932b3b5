//! The modal form `x(τ) = x_ss + V e^{Λτ} V⁻¹ (x(0) − x_ss)` of an affine LTI system
//! `x' = A x + g`, with the half-spectrum bookkeeping (one eigenvalue per conjugate pair)
//! that the segment sums run over, and the stable `(e^z − 1)/z` their integrals need.

// Small dense kernels: explicit indices read closer to the formulas.
#![allow(clippy::needless_range_loop)]

use faer::{c64, Mat};

use super::dense::{row_major, small_inverse, Scalar};
use super::eigen::{conjugate_half, small_eigen};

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
        let flat: Vec<f64> = row_major(a.as_ref());
        let (lam, v) = match small_eigen(&flat, n) {
            Some(lv) => lv,
            None => {
                let eig = a.eigen().map_err(|_| ModalError::Eigen)?;
                let (u, s) = (eig.U(), eig.S());
                ((0..n).map(|i| s[i]).collect(), row_major(u))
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
        self.deviation_from_half(alpha, e, out);
        for (o, x) in out.iter_mut().zip(&self.xss) {
            *o += x;
        }
    }

    /// `V e^{Λτ} α` alone (the deviation from the particular solution) from `e_k = e^{λ_k τ}`
    /// over the half spectrum.
    pub fn deviation_from_half(&self, alpha: &[c64], e: &[c64], out: &mut [f64]) {
        let n = self.n;
        for (r, o) in out.iter_mut().enumerate().take(n) {
            let mut s = 0.0;
            for (k, (&i, &m)) in self.half.iter().zip(&self.mult).enumerate() {
                s += m * (self.v[r * n + i] * alpha[i] * e[k]).re;
            }
            *o = s;
        }
    }

    /// `V e^{Λτ} α` alone at τ.
    pub fn deviation(&self, alpha: &[c64], tau: f64, out: &mut [f64]) {
        let n = self.n;
        let e: Vec<c64> = (0..n).map(|i| alpha[i] * cexp(self.lam[i] * tau)).collect();
        for i in 0..n {
            out[i] = (0..n).map(|j| (self.v[i * n + j] * e[j]).re).sum();
        }
    }

    /// Modal coordinates about a particular solution's value `base`: α = V⁻¹ (x − base).
    pub fn coords_about(&self, x: &[f64], base: &[f64]) -> Vec<c64> {
        let n = self.n;
        (0..n)
            .map(|i| {
                let mut s = c64::new(0.0, 0.0);
                for j in 0..n {
                    s += self.vinv[i * n + j] * (x[j] - base[j]);
                }
                s
            })
            .collect()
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
        self.coords_about(x, &self.xss)
    }

    /// The state at τ from modal coordinates α.
    pub fn state(&self, alpha: &[c64], tau: f64, out: &mut [f64]) {
        let n = self.n;
        let e: Vec<c64> = (0..n).map(|i| alpha[i] * cexp(self.lam[i] * tau)).collect();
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

/// ∫₀ᴸ τ e^{μτ} dτ = (e^{μL} (μL − 1) + 1)/μ², with `emul` = e^{μL}; its series near μL = 0.
#[inline]
pub fn int_tau_exp(mu: c64, l: f64, emul: c64) -> c64 {
    let z = mu * l;
    if z.re * z.re + z.im * z.im < 1e-6 {
        // L² Σ z^k / (k! (k + 2)): truncation below 1e-17 relative.
        let one = c64::new(0.5, 0.0);
        (one + z * (1.0 / 3.0 + z * (1.0 / 8.0 + z * (1.0 / 30.0 + z * (1.0 / 144.0 + z / 840.0)))))
            * (l * l)
    } else {
        (emul * (z - 1.0) + 1.0) / (mu * mu)
    }
}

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

/// e^z, exactly 0 where |e^z| underflows: a mode decayed past the smallest double, whatever
/// its phase (e^{re} cos(im) would be 0 × NaN once im·τ overflows, at τ ~ 1e308).
pub fn cexp(z: c64) -> c64 {
    if z.re < UNDERFLOW_EXPONENT {
        c64::new(0.0, 0.0)
    } else {
        z.exp()
    }
}

/// Below this exponent e^x is below the smallest subnormal double.
const UNDERFLOW_EXPONENT: f64 = -746.0;
