//! Exact parameter sensitivities of the analytic random-road job: ∂m/∂p of every `[rms]`
//! metric m for any parameter p an element or mass reads, to rounding — no finite step.
//!
//! A metric is m = √(W J) with J = ∫ |G(iω)|² dω/2π and G = Σ_j R_j/(s − p_j) its transfer
//! function from road velocity (stable, strictly proper). Differentiating under the integral,
//! ∂J/∂p = 2 Re ∫ ∂G(iω) conj(G(iω)) dω/2π, and closing the contour in the right half
//! plane — where ∂G is analytic and conj(G(iω)) continues as Σ_j R̄_j/(−s − p̄_j), with a pole
//! at each −p̄_j — leaves the residues there: ∂J/∂p = 2 Re Σ_j ∂G(−p̄_j) R̄_j (with ∂G = G
//! this is the job's own J = −Σ_ij R_i R̄_j/(p_i + p̄_j)). So ∂m/∂p = W Re Σ_j ∂G(−p̄_j) R̄_j / m.
//!
//! ∂G at a point s comes from the network itself, where every element's value enters
//! linearly: N(s) Q = r with N = s² M + s C + K and Q the node heights per road height,
//! so ∂Q = N⁻¹ (∂r − ∂N Q), ∂N and ∂r being the network assembled from the one element
//! (or mass) value p at 1 — whatever nodes the reduction would eliminate.

use faer::linalg::solvers::Solve;
use faer::{c64, Mat};

use super::rms::{h2, RmsError, RmsTerms};
use crate::comfort::Wk;
use crate::model::{Layout, Network, Param, Values, GRAVITY, NODE_S, NODE_U};
use crate::road::RandomRoad;

/// `∂m/∂p` of the five `[rms]` metrics (column order) for each parameter slot of `slots`.
pub fn rms_gradient(
    layout: &Layout,
    values: &Values,
    road: &RandomRoad,
    wk: &Wk,
    slots: &[usize],
) -> Result<Vec<[f64; 5]>, RmsError> {
    let terms = RmsTerms::of_point(layout, values, wk)?;
    let w = road.intensity();
    let c = values[Param::C.index()];
    let net = layout.assemble(values, c);
    let kt = layout.tyre_stiffness(values);
    let tyre_slot = layout.tyre_element().map(|e| e.value);
    let load = layout.static_load(values);
    let nets: Vec<Network> = slots.iter().map(|&k| unit_network(layout, k)).collect();
    let by_metric = terms.by_metric();
    // The metrics themselves, as the job computes them.
    let m: [f64; 5] = std::array::from_fn(|i| {
        let rms = (w * h2(by_metric[i])).max(0.0).sqrt();
        if i == 4 {
            rms / load
        } else {
            rms
        }
    });
    // The Wk-weighted terms are the acceleration's poles (in the same order, as are the
    // travel's and the tyre force's) followed by the filter's: one network solve a pole.
    let mut out = vec![[0.0; 5]; slots.len()];
    let shared = terms.acc.len();
    for (j, &(p, r_wk)) in terms.weighted.iter().enumerate() {
        let s = -p.conj();
        let d = node_derivatives(&net, &nets, s);
        for (
            k,
            &NodeSens {
                dzs, dzu, zu: qu, ..
            },
        ) in d.iter().enumerate()
        {
            out[k][1] += (wk.at(s) * s * dzs * r_wk.conj()).re;
            if j < shared {
                let dkt = if tyre_slot == Some(slots[k]) {
                    1.0
                } else {
                    0.0
                };
                let dg = [
                    s * dzs,
                    (dzs - dzu) / s,
                    // Tyre force k_t (z_u − z_r): its own k_t too where p is the tyre's.
                    (kt * dzu + dkt * (qu - 1.0)) / s,
                ];
                let r = [terms.acc[j].1, terms.travel[j].1, terms.tyre[j].1];
                for (col, (g, rr)) in [0, 2, 3].into_iter().zip(dg.iter().zip(r)) {
                    out[k][col] += (g * rr.conj()).re;
                }
            }
        }
    }
    for (k, &slot) in slots.iter().enumerate() {
        for i in 0..4 {
            out[k][i] = if m[i] > 0.0 {
                w * out[k][i] / m[i]
            } else {
                0.0
            };
        }
        // tyre_load_ratio = tyre_force_rms / ((Σ masses) g).
        let dload = if layout.masses.iter().any(|&(_, q)| q.index() == slot) {
            GRAVITY
        } else {
            0.0
        };
        out[k][4] = out[k][3] / load - m[3] * dload / (load * load);
    }
    Ok(out)
}

/// The network of the one value in slot `slot` at 1: ∂M, ∂C, ∂K and ∂r.
fn unit_network(layout: &Layout, slot: usize) -> Network {
    let mut v: Values = [0.0; crate::model::OWN_BASE + crate::model::OWN_SLOTS];
    v[slot] = 1.0;
    let c = if slot == Param::C.index() { 1.0 } else { 0.0 };
    layout.assemble(&v, c)
}

fn pencil(net: &Network, s: c64) -> Mat<c64> {
    let n = net.r.len();
    Mat::<c64>::from_fn(n, n, |i, j| {
        s * s * net.m[(i, j)] + s * net.c[(i, j)] + c64::new(net.k[(i, j)], 0.0)
    })
}

/// At s, for each slot: ∂Q_s, ∂Q_u and Q_s, Q_u (node heights per road height).
fn node_derivatives(net: &Network, nets: &[Network], s: c64) -> Vec<NodeSens> {
    let n = net.r.len();
    let lu = pencil(net, s).partial_piv_lu();
    let r = Mat::<c64>::from_fn(n, 1, |i, _| c64::new(net.r[i], 0.0));
    let q = lu.solve(&r);
    nets.iter()
        .map(|d| {
            let dn = pencil(d, s);
            let rhs = Mat::<c64>::from_fn(n, 1, |i, _| {
                let mut x = c64::new(d.r[i], 0.0);
                for j in 0..n {
                    x -= dn[(i, j)] * q[(j, 0)];
                }
                x
            });
            let dq = lu.solve(&rhs);
            NodeSens {
                dzs: dq[(NODE_S, 0)],
                dzu: dq[(NODE_U, 0)],
                zs: q[(NODE_S, 0)],
                zu: q[(NODE_U, 0)],
            }
        })
        .collect()
}

/// The body's and the wheel's heights per road height at one s, and their derivatives.
#[derive(Clone, Copy)]
struct NodeSens {
    dzs: c64,
    dzu: c64,
    zs: c64,
    zu: c64,
}

/// `∂{o}_peak/∂p` of the linear frequency job's four peaks (zs, acc, travel, tyre; gains from
/// road height) for each slot, given where each peak is (`{o}_peak_freq`, Hz). A peak is a
/// maximum of |G(iω)| over ω, so it moves with p as |G(iω*)| at its fixed ω* does (the
/// ω-derivative is zero there, or ω* is an end of the band): ∂|G|/∂p = Re(Ḡ ∂G)/|G|.
pub fn peak_gradient(
    layout: &Layout,
    values: &Values,
    peak_freq: [f64; 4],
    slots: &[usize],
) -> Vec<[f64; 4]> {
    let c = values[Param::C.index()];
    let net = layout.assemble(values, c);
    let kt = layout.tyre_stiffness(values);
    let tyre_slot = layout.tyre_element().map(|e| e.value);
    let nets: Vec<Network> = slots.iter().map(|&k| unit_network(layout, k)).collect();
    let mut out = vec![[f64::NAN; 4]; slots.len()];
    for (o, &f) in peak_freq.iter().enumerate() {
        if !f.is_finite() {
            continue;
        }
        let s = c64::new(0.0, 2.0 * std::f64::consts::PI * f);
        for (k, n) in node_derivatives(&net, &nets, s).iter().enumerate() {
            let dkt = if tyre_slot == Some(slots[k]) {
                1.0
            } else {
                0.0
            };
            let (g, dg) = match o {
                0 => (n.zs, n.dzs),
                1 => (s * s * n.zs, s * s * n.dzs),
                2 => (n.zs - n.zu, n.dzs - n.dzu),
                _ => ((n.zu - 1.0) * kt, n.dzu * kt + (n.zu - 1.0) * dkt),
            };
            out[k][o] = (g.conj() * dg).re / g.norm();
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frequency::rms::rms_response;
    use crate::model::default_values;
    use crate::road::class_gd;

    /// Central differences of the job itself, relative step 1e-5 (truncation ~1e-10, rounding
    /// ~1e-11 of the metric): the exact sensitivities agree to 1e-6 on every preset layout
    /// the job runs, for every parameter it reads.
    #[test]
    fn sensitivities_equal_central_differences_of_the_job() {
        let road = RandomRoad {
            gd_n0: class_gd("C").unwrap(),
            speed: 20.0,
        };
        let wk = Wk::new();
        let params = [
            Param::Ms,
            Param::Mu,
            Param::Kt,
            Param::K1,
            Param::K2,
            Param::C,
            Param::B,
        ];
        let mut checked = 0;
        for name in [
            "shen-isd",
            "conventional",
            "parallel-inerter",
            "centring-inerter",
            "series-inerter",
        ] {
            let layout = Layout::preset(name).unwrap();
            let mut v = default_values();
            v[Param::C.index()] = 944.0;
            let slots: Vec<usize> = params
                .iter()
                .filter(|p| layout.uses(**p))
                .map(|p| p.index())
                .collect();
            let g = rms_gradient(&layout, &v, &road, &wk, &slots).unwrap();
            for (k, &slot) in slots.iter().enumerate() {
                let h = 1e-5 * v[slot];
                let at = |x: f64| {
                    let mut w = v;
                    w[slot] = x;
                    rms_response(&layout, &w, &road, &wk).unwrap().values()
                };
                let (hi, lo) = (at(v[slot] + h), at(v[slot] - h));
                let m = at(v[slot]);
                for i in 0..5 {
                    let fd = (hi[i] - lo[i]) / (2.0 * h);
                    // Relative to the metric's own scale over the parameter's.
                    let scale = m[i] / v[slot];
                    assert!(
                        (g[k][i] - fd).abs() <= 1e-6 * scale.abs().max(fd.abs()),
                        "{name} d{i}/d{slot}: exact {} against central {fd}",
                        g[k][i]
                    );
                    checked += 1;
                }
            }
        }
        assert!(checked >= 100, "{checked}");
    }
}
