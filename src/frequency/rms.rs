//! The analytic random-road job: the RMS of a point's passive linear system, exactly (H2
//! norms, on the frequency job's pole–residue form): the ISO 8608 road
//! as white road-velocity noise, the ISO 2631-1 Wk weighting as a rational filter, and the
//! variances from the pole–residue forms of the transfer functions.
//!
//! With road velocity w = z_r' white of intensity W (E[w(t) w(t+τ)] = W δ(τ)), an output
//! y = G(s) w with G strictly proper and stable, G(s) = Σ_i R_i/(s − p_i), has
//! var y = W ∫ |G(iω)|² dω/2π = −W Σ_i Σ_j R_i R̄_j / (p_i + p̄_j). From road displacement
//! the transfer functions are H(s) = d + Σ r_i/(s − λ_i) (the frequency job's form), so:
//! body acceleration s·H_zs (residues r λ), travel and tyre force H/s (residues r/λ; their
//! static gains are 0, so the pole at 0 carries nothing), and the Wk-weighted acceleration
//! Wk(s)·s·H_zs(s), whose partial fractions take both pole sets.

use faer::c64;

use super::{point_poles, FreqError};
use crate::comfort::Wk;
use crate::model::{Layout, Param, Values};
use crate::road::{RandomRoad, RmsMetrics};
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum RmsError {
    #[error(transparent)]
    Model(#[from] FreqError),
    #[error(
        "unstable: an eigenvalue has real part {0:.3e} > 0, so the response has no stationary RMS"
    )]
    Unstable(f64),
    #[error(
        "undamped: the mode at {0:.4} Hz has no damping (its eigenvalue's real part is zero to rounding), so the random road excites it without bound and there is no stationary RMS; give that mode a damper"
    )]
    Undamped(f64),
    #[error("nearly defective modes: the pole–residue form does not hold")]
    Defective,
}

/// −Σ_i Σ_j R_i R̄_j / (p_i + p̄_j): ∫ |G(iω)|² dω/2π of G = Σ R_i/(s − p_i).
pub(crate) fn h2(terms: &[(c64, c64)]) -> f64 {
    let mut s = c64::new(0.0, 0.0);
    for &(pi, ri) in terms {
        for &(pj, rj) in terms {
            s -= ri * rj.conj() / (pi + pj.conj());
        }
    }
    s.re
}

/// The transfer functions from road velocity of one point's outputs, as poles and residues
/// (the decaying poles only): body acceleration, Wk-weighted acceleration, travel, tyre force.
pub(crate) struct RmsTerms {
    pub acc: Vec<(c64, c64)>,
    pub weighted: Vec<(c64, c64)>,
    pub travel: Vec<(c64, c64)>,
    pub tyre: Vec<(c64, c64)>,
}

impl RmsTerms {
    /// The passive linear system with damper value c (the caller checks that the point's
    /// law is passive).
    pub(crate) fn of_point(
        layout: &Layout,
        values: &Values,
        wk: &Wk,
    ) -> Result<RmsTerms, RmsError> {
        let c = values[Param::C.index()];
        let (lam, poles) = point_poles(layout, values, c)?;
        let scale = lam.iter().map(|l| l.norm()).fold(0.0, f64::max);
        if let Some(l) = lam.iter().find(|l| l.re > UNDAMPED * scale) {
            return Err(RmsError::Unstable(l.re));
        }
        let pr = poles.ok_or(RmsError::Defective)?;
        let full = decaying_poles(pr.full_poles())?;
        // Body acceleration from road velocity: s H_zs(s) = Σ r + Σ r λ/(s − λ); Σ r vanishes
        // (z_s follows z_r with relative degree ≥ 2), so only the pole terms remain.
        let acc: Vec<(c64, c64)> = full.iter().map(|(l, r)| (*l, r[0] * l)).collect();
        let by_velocity = |row: usize| -> Vec<(c64, c64)> {
            full.iter().map(|(l, r)| (*l, r[row] / l)).collect()
        };
        Ok(RmsTerms {
            weighted: weighted_poles(&acc, wk),
            acc,
            travel: by_velocity(1),
            tyre: by_velocity(2),
        })
    }

    /// The terms of each metric in column order (the ratio's are the tyre force's).
    pub(crate) fn by_metric(&self) -> [&[(c64, c64)]; 5] {
        [
            &self.acc,
            &self.weighted,
            &self.travel,
            &self.tyre,
            &self.tyre,
        ]
    }
}

/// The RMS metrics of one point on `road`, exactly. The passive linear system with damper
/// value c (the caller checks that the point's law is passive).
pub fn rms_response(
    layout: &Layout,
    values: &Values,
    road: &RandomRoad,
    wk: &Wk,
) -> Result<RmsMetrics, RmsError> {
    let t = RmsTerms::of_point(layout, values, wk)?;
    let w = road.intensity();
    let rms = |terms: &[(c64, c64)]| (w * h2(terms)).max(0.0).sqrt();
    let load = layout.static_load(values);
    let tyre_force_rms = rms(&t.tyre);
    Ok(RmsMetrics {
        acc_rms: rms(&t.acc),
        acc_wk_rms: rms(&t.weighted),
        travel_rms: rms(&t.travel),
        tyre_force_rms,
        tyre_load_ratio: tyre_force_rms / load,
    })
}

/// A mode whose damping ratio is at most this does not decay: its real part is zero to
/// rounding (the seed's ISD at b = 0 keeps only the spring k1, whose modes' real parts come
/// out as ±4e-15).
const UNDAMPED: f64 = 1e-12;
/// A mode whose residues are at most this fraction of the largest in every output is not
/// excited by the road (a node the road cannot move): it carries nothing.
const UNEXCITED: f64 = 1e-12;

/// The poles that carry the stationary response: every mode decays, or is not excited
/// (then it is left out). An excited mode that does not decay has no stationary RMS.
fn decaying_poles(full: Vec<(c64, [c64; 3])>) -> Result<Vec<(c64, [c64; 3])>, RmsError> {
    let largest: [f64; 3] =
        std::array::from_fn(|k| full.iter().map(|(_, r)| r[k].norm()).fold(0.0, f64::max));
    let scale = full.iter().map(|(l, _)| l.norm()).fold(0.0, f64::max);
    let mut kept = Vec::with_capacity(full.len());
    for (l, r) in full {
        if l.re < -UNDAMPED * scale.max(f64::MIN_POSITIVE) {
            kept.push((l, r));
        } else if r
            .iter()
            .zip(&largest)
            .any(|(x, m)| x.norm() > UNEXCITED * m)
        {
            return Err(RmsError::Undamped(
                l.im.abs() / (2.0 * std::f64::consts::PI),
            ));
        }
    }
    Ok(kept)
}

/// Wk(s)·G_acc(s) as poles and residues: Wk(λ) R at the body poles and ρ G_acc(μ) at the
/// filter's (`acc`: G_acc's own, from road velocity to z_s'').
fn weighted_poles(acc: &[(c64, c64)], wk: &Wk) -> Vec<(c64, c64)> {
    let g_acc = |s: c64| -> c64 { acc.iter().map(|(p, r)| r / (s - p)).sum() };
    let mut weighted: Vec<(c64, c64)> = acc.iter().map(|(p, r)| (*p, wk.at(*p) * r)).collect();
    weighted.extend(
        wk.partial_fractions()
            .iter()
            .map(|(mu, rho)| (*mu, rho * g_acc(*mu))),
    );
    weighted
}

/// The Wk-weighted body acceleration's response to a unit step of the road, a_w(t) =
/// Σ R e^{p t} (the impulse response of Wk(s) s H_zs(s)), as poles and residues over the
/// full spectrum: a closed form that shares only Wk's factors with the filter's states.
pub fn weighted_step_response(
    layout: &Layout,
    values: &Values,
    wk: &Wk,
) -> Result<Vec<(c64, c64)>, RmsError> {
    let c = values[Param::C.index()];
    let (_, poles) = point_poles(layout, values, c)?;
    let full = poles.ok_or(RmsError::Defective)?.full_poles();
    let acc: Vec<(c64, c64)> = full.iter().map(|(l, r)| (*l, r[0] * l)).collect();
    Ok(weighted_poles(&acc, wk))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::road::class_gd;

    #[test]
    fn wk_matches_the_standard_table() {
        // ISO 2631-1 Table 3, Wk (×1000), at a few one-third-octave bands.
        let wk = Wk::new();
        for (f, want) in [
            (0.5, 418.0),
            (1.0, 482.0),
            (2.0, 531.0),
            (4.0, 967.0),
            (5.0, 1039.0),
            (8.0, 1036.0),
            (16.0, 768.0),
            (31.5, 405.0),
        ] {
            let got = 1000.0 * wk.gain(f);
            assert!((got - want).abs() <= 0.01 * want, "{f} Hz: {got} vs {want}");
        }
    }

    #[test]
    fn wk_partial_fractions_reproduce_the_product() {
        let wk = Wk::new();
        for s in [
            c64::new(0.0, 3.0),
            c64::new(-1.0, 40.0),
            c64::new(2.0, 500.0),
        ] {
            let pf: c64 = wk
                .partial_fractions()
                .iter()
                .map(|(mu, rho)| rho / (s - mu))
                .sum();
            assert!((pf - wk.at(s)).norm() <= 1e-12 * wk.at(s).norm(), "{s}");
        }
    }

    #[test]
    fn h2_matches_a_faer_lyapunov_solve_of_the_augmented_system() {
        // The seed's ISD in relative coordinates y = x − x_ss z_r (y' = A y + A⁻¹g w), the Wk
        // cascade as eight more states driven by a_s = r_s A² y, and A P + P Aᵀ + W b bᵀ = 0
        // solved in Kronecker form by faer's LU; variances c P cᵀ against the H2 values.
        use crate::model::{StateSpace, NODE_S, NODE_U};
        use faer::linalg::solvers::Solve;
        use faer::Mat;
        let layout = Layout::preset("shen-isd").unwrap();
        let v = crate::model::default_values();
        let ss = StateSpace::of_point(&layout, &v, v[Param::C.index()]).unwrap();
        let n = ss.a.nrows();
        let a = &ss.a;
        let ainv = crate::numerics::dense::checked_inverse(a).unwrap();
        let b0: Vec<f64> = (0..n)
            .map(|i| (0..n).map(|j| ainv[(i, j)] * ss.g[j]).sum())
            .collect();
        let rs: Vec<f64> = (0..n).map(|j| ss.pos[(NODE_S, j)]).collect();
        let ru: Vec<f64> = (0..n).map(|j| ss.pos[(NODE_U, j)]).collect();
        let ra: Vec<f64> = {
            let a2 = a * a;
            (0..n)
                .map(|j| (0..n).map(|i| rs[i] * a2[(i, j)]).sum())
                .collect()
        };
        let wk = Wk::new();
        let m = n + 8;
        let mut aa = Mat::<f64>::zeros(m, m);
        for i in 0..n {
            for j in 0..n {
                aa[(i, j)] = a[(i, j)];
            }
        }
        // u: the current cascade input as a row over the augmented state.
        let mut u: Vec<f64> = ra
            .iter()
            .copied()
            .chain(std::iter::repeat_n(0.0, 8))
            .collect();
        for (q, (num, den)) in wk.quads().iter().enumerate() {
            let (i1, i2) = (n + 2 * q, n + 2 * q + 1);
            aa[(i1, i2)] = 1.0;
            for j in 0..m {
                aa[(i2, j)] = u[j];
            }
            aa[(i2, i1)] -= den[0];
            aa[(i2, i2)] -= den[1];
            let mut y: Vec<f64> = u.iter().map(|x| num[2] * x).collect();
            y[i1] += num[0] - num[2] * den[0];
            y[i2] += num[1] - num[2] * den[1];
            u = y;
        }
        let bb: Vec<f64> = b0
            .iter()
            .copied()
            .chain(std::iter::repeat_n(0.0, 8))
            .collect();
        let road = RandomRoad {
            gd_n0: 256e-6,
            speed: 20.0,
        };
        let w = road.intensity();
        // (I ⊗ A + A ⊗ I) vec P = −W vec(b bᵀ), vec by columns.
        let k = Mat::<f64>::from_fn(m * m, m * m, |r, c| {
            let (i, j) = (r % m, r / m);
            let (p, q) = (c % m, c / m);
            let mut x = 0.0;
            if j == q {
                x += aa[(i, p)];
            }
            if i == p {
                x += aa[(j, q)];
            }
            x
        });
        let rhs = Mat::<f64>::from_fn(m * m, 1, |r, _| -w * bb[r % m] * bb[r / m]);
        let pv = k.partial_piv_lu().solve(&rhs);
        let var = |c: &[f64]| -> f64 {
            let mut s = 0.0;
            for i in 0..m {
                for j in 0..m {
                    s += c[i] * pv[(i + j * m, 0)] * c[j];
                }
            }
            s
        };
        let pad = |r: &[f64]| -> Vec<f64> {
            r.iter()
                .copied()
                .chain(std::iter::repeat_n(0.0, 8))
                .collect()
        };
        let travel: Vec<f64> = rs.iter().zip(&ru).map(|(x, y)| x - y).collect();
        let tyre: Vec<f64> = ru.iter().map(|x| x * 200e3).collect();
        let h2 = rms_response(&layout, &v, &road, &wk).unwrap();
        for (name, got, c) in [
            ("acc", h2.acc_rms, pad(&ra)),
            ("acc_wk", h2.acc_wk_rms, u.clone()),
            ("travel", h2.travel_rms, pad(&travel)),
            ("tyre", h2.tyre_force_rms, pad(&tyre)),
        ] {
            let want = var(&c).sqrt();
            assert!(
                (got - want).abs() <= 1e-9 * want,
                "{name}: H2 {got} vs Lyapunov {want}"
            );
        }
    }

    #[test]
    fn class_c_intensity() {
        assert_eq!(class_gd("C"), Some(256e-6));
        assert_eq!(class_gd("I"), None);
        let w = RandomRoad {
            gd_n0: 256e-6,
            speed: 20.0,
        }
        .intensity();
        assert!((w - 2.0 * std::f64::consts::PI.powi(2) * 256e-6 * 0.01 * 20.0).abs() < 1e-18);
    }
}
