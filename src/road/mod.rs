//! Roads other than the step: measured profiles ([`profile`]), ISO 8608 random roads, their
//! analytic RMS response of the linear system ([`rms`]) and their simulated response under
//! any law ([`simulated`]), with the ISO 2631-1 Wk comfort filter ([`Wk`]).

use faer::c64;

pub mod profile;
pub mod rms;
pub mod simulated;

/// ISO 8608 reference spatial frequency, cycles/m.
pub const N0: f64 = 0.1;

/// Gd(n0) of an ISO 8608 class, m³: the geometric mean of the class, 16e-6 for A and four
/// times more per class (B 64e-6, C 256e-6, … H 262144e-6). Some codes use the class upper
/// bounds, twice these.
pub fn class_gd(class: &str) -> Option<f64> {
    let k = ["A", "B", "C", "D", "E", "F", "G", "H"]
        .iter()
        .position(|c| *c == class)?;
    Some(16e-6 * 4f64.powi(k as i32))
}

/// The road of the analytic job: Gd(n0) (m³, waviness 2) driven at `speed` (m/s).
#[derive(Clone, Debug, PartialEq)]
pub struct RandomRoad {
    pub gd_n0: f64,
    pub speed: f64,
}

impl RandomRoad {
    /// Road-velocity intensity W (m²/s³). The one-sided temporal PSD of z_r is
    /// Gd(n0) n0² v / f² (f = n v, waviness 2), so that of z_r' is 4π² Gd(n0) n0² v,
    /// flat; a white noise of intensity W has the one-sided PSD 2W.
    pub fn intensity(&self) -> f64 {
        2.0 * std::f64::consts::PI.powi(2) * self.gd_n0 * N0 * N0 * self.speed
    }
}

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

    /// |Wk(i 2π f)|.
    pub fn gain(&self, hz: f64) -> f64 {
        self.at(c64::new(0.0, 2.0 * std::f64::consts::PI * hz))
            .norm()
    }
}
