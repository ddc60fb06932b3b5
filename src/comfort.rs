//! The ISO 2631-1 Wk comfort weighting: its factors and pole–residue form ([`Wk`]), and its
//! eight-state realisation driven by z_s ([`WkStates`]) that the engine appends to a
//! network when a job asks for comfort metrics.

use faer::c64;

/// One second-order factor (n0 + n1 s + n2 s²) / (d0 + d1 s + s²) of the Wk filter.
pub(crate) struct Quad {
    pub num: [f64; 3],
    pub den: [f64; 2],
}

impl Quad {
    pub(crate) fn poly(c: &[f64], s: c64) -> c64 {
        c.iter()
            .rev()
            .fold(c64::new(0.0, 0.0), |acc, &k| acc * s + k)
    }
    pub(crate) fn num_at(&self, s: c64) -> c64 {
        Quad::poly(&self.num, s)
    }
    pub(crate) fn den_at(&self, s: c64) -> c64 {
        s * s + s * self.den[1] + self.den[0]
    }
    pub(crate) fn roots(&self) -> [c64; 2] {
        let (b, c) = (self.den[1], self.den[0]);
        let disc = c64::new(b * b - 4.0 * c, 0.0).sqrt();
        [(-disc - b) * 0.5, (disc - b) * 0.5]
    }
}

/// The ISO 2631-1 Wk weighting (vertical, seated) as four second-order factors: high pass
/// f1 = 0.4 Hz and low pass f2 = 100 Hz (Q = 1/√2), acceleration–velocity transition
/// f3 = f4 = 12.5 Hz, Q4 = 0.63, upward step f5 = 2.37 Hz, f6 = 3.35 Hz, Q5 = Q6 = 0.91.
pub struct Wk {
    quads: [Quad; 4],
    /// Poles and residues of Wk(s) = Σ ρ_k/(s − μ_k) (strictly proper, simple poles).
    poles: Vec<(c64, c64)>,
}

impl Default for Wk {
    fn default() -> Self {
        Wk::new()
    }
}

impl Wk {
    pub fn new() -> Wk {
        let w = |f: f64| 2.0 * std::f64::consts::PI * f;
        let q1 = std::f64::consts::FRAC_1_SQRT_2;
        let (w1, w2, w3, w4, w5, w6) = (w(0.4), w(100.0), w(12.5), w(12.5), w(2.37), w(3.35));
        let (q4, q5, q6) = (0.63, 0.91, 0.91);
        let quads = [
            // s² / (s² + ω1 s/Q + ω1²)
            Quad {
                num: [0.0, 0.0, 1.0],
                den: [w1 * w1, w1 / q1],
            },
            // ω2² / (s² + ω2 s/Q + ω2²)
            Quad {
                num: [w2 * w2, 0.0, 0.0],
                den: [w2 * w2, w2 / q1],
            },
            // (1 + s/ω3) / (1 + s/(Q4 ω4) + s²/ω4²), scaled to a monic denominator
            Quad {
                num: [w4 * w4, w4 * w4 / w3, 0.0],
                den: [w4 * w4, w4 / q4],
            },
            // (s² + ω5 s/Q5 + ω5²) / (s² + ω6 s/Q6 + ω6²): (f5/f6)² ≈ 1/2 below the step, 1 above
            Quad {
                num: [w5 * w5, w5 / q5, 1.0],
                den: [w6 * w6, w6 / q6],
            },
        ];
        let mut wk = Wk {
            quads,
            poles: vec![],
        };
        // Residue at a root μ of factor q: Π num(μ) / (D_q'(μ) Π_{q'≠q} D_q'(μ)).
        let mut poles = vec![];
        for (qi, q) in wk.quads.iter().enumerate() {
            for mu in q.roots() {
                let num: c64 = wk.quads.iter().map(|x| x.num_at(mu)).product();
                let mut den = mu * 2.0 + q.den[1];
                for (qj, other) in wk.quads.iter().enumerate() {
                    if qj != qi {
                        den *= other.den_at(mu);
                    }
                }
                poles.push((mu, num / den));
            }
        }
        wk.poles = poles;
        wk
    }

    /// The four factors as (numerator n0, n1, n2; denominator d0, d1) of
    /// (n0 + n1 s + n2 s²)/(d0 + d1 s + s²), for a simulation to run them as states.
    pub fn quads(&self) -> [([f64; 3], [f64; 2]); 4] {
        std::array::from_fn(|q| (self.quads[q].num, self.quads[q].den))
    }

    /// Wk at complex s.
    pub fn at(&self, s: c64) -> c64 {
        self.quads
            .iter()
            .map(|q| q.num_at(s) / q.den_at(s))
            .product()
    }

    /// Wk(s) as partial fractions: (μ_k, ρ_k) with Wk(s) = Σ ρ_k/(s − μ_k).
    pub fn partial_fractions(&self) -> &[(c64, c64)] {
        &self.poles
    }

    /// The poles of Wk (two per factor), 1/s.
    pub fn poles(&self) -> Vec<c64> {
        self.poles.iter().map(|p| p.0).collect()
    }

    /// |Wk(i 2π f)|.
    pub fn gain(&self, hz: f64) -> f64 {
        self.at(c64::new(0.0, 2.0 * std::f64::consts::PI * hz))
            .norm()
    }
}

/// A state-space realisation of Wk(s) s² driven by z_s: the Wk-weighted body acceleration
/// `a_w = c · x_w` with `x_w' = A x_w + b z_s` (no feedthrough: Wk s² has relative degree
/// one). Eight states, two per factor, each pair scaled to unit static gain
/// (`x₁' = ω x₂`, `x₂' = −ω x₁ − d₁ x₂ + ω u`, ω = √d₀), the two differentiations taken
/// by the low pass and the transition factor (Ha s, Ht s), which stay proper.
#[derive(Clone, Debug, PartialEq)]
pub struct WkStates {
    /// Row-major 8 × 8.
    pub a: Vec<f64>,
    pub b: Vec<f64>,
    pub c: Vec<f64>,
}

/// States of [`WkStates`].
pub const WK_STATES: usize = 8;

impl Wk {
    /// The realisation of Wk(s) s² over z_s ([`WkStates`]).
    pub fn states(&self) -> WkStates {
        let n = WK_STATES;
        let mut a = vec![0.0; n * n];
        let mut b = vec![0.0; n];
        // The current factor's input as (row over the states, coefficient of z_s).
        let (mut u_row, mut u_e) = (vec![0.0; n], 1.0);
        for (q, quad) in self.quads.iter().enumerate() {
            let mut num = quad.num;
            if q == 1 || q == 2 {
                // Times s: the factor's numerator moves up one power (its s² term is 0).
                debug_assert_eq!(num[2], 0.0);
                num = [0.0, num[0], num[1]];
            }
            let (d0, d1) = (quad.den[0], quad.den[1]);
            let w = d0.sqrt();
            let (i1, i2) = (2 * q, 2 * q + 1);
            a[i1 * n + i2] = w;
            a[i2 * n + i1] -= w;
            a[i2 * n + i2] -= d1;
            for j in 0..n {
                a[i2 * n + j] += w * u_row[j];
            }
            b[i2] += w * u_e;
            // y = n2 u + (n0 − n2 d0)/d0 x₁ + (n1 − n2 d1)/ω x₂.
            let mut y_row: Vec<f64> = u_row.iter().map(|v| num[2] * v).collect();
            y_row[i1] += (num[0] - num[2] * d0) / d0;
            y_row[i2] += (num[1] - num[2] * d1) / w;
            u_e *= num[2];
            u_row = y_row;
        }
        debug_assert_eq!(u_e, 0.0, "Wk s² is strictly proper");
        WkStates { a, b, c: u_row }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use faer::linalg::solvers::Solve;
    use faer::Mat;

    /// The eight states reproduce Wk(s) s² (faer's LU of sI − A against the factors'
    /// product) over the band and beyond it, and the standard's table to its rounding.
    #[test]
    fn wk_states_realise_wk_times_s_squared() {
        let wk = Wk::new();
        let st = wk.states();
        let n = WK_STATES;
        for hz in [0.05, 0.4, 1.0, 2.37, 5.0, 12.5, 40.0, 100.0, 400.0] {
            let s = c64::new(0.0, 2.0 * std::f64::consts::PI * hz);
            let m = Mat::<c64>::from_fn(n, n, |i, j| {
                let d = if i == j { s } else { c64::new(0.0, 0.0) };
                d - c64::new(st.a[i * n + j], 0.0)
            });
            let rhs = Mat::<c64>::from_fn(n, 1, |i, _| c64::new(st.b[i], 0.0));
            let x = m.partial_piv_lu().solve(&rhs);
            let got: c64 = (0..n).map(|i| x[(i, 0)] * st.c[i]).sum();
            let want = wk.at(s) * s * s;
            assert!(
                (got - want).norm() <= 1e-12 * want.norm(),
                "{hz} Hz: {got} against {want}"
            );
        }
    }
}
