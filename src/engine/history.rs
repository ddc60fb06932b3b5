//! Sampled time histories of an exact step response (`respmap simulate`).

use super::job::History;
use super::mode::{Kind, SA, TY};
use super::run::StepResponse;
use super::segment::Seg;
use crate::model::{NODE_S, NODE_U};
use crate::numerics::dense::{dot, mat_vec};

impl StepResponse {
    /// Samples the exact solution every `dt` seconds from 0 to the horizon (inclusive).
    pub fn history(&self, dt: f64) -> History {
        let sim = &self.sims[0];
        let count = (sim.duration / dt + 1e-9).floor() as usize + 1;
        // z_b where node b has a position; v_b where it has either.
        let b_pos = sim.node_b.filter(|_| sim.b_has_pos);
        let b_vel = sim.node_b.filter(|_| sim.b_has_pos || sim.b_vel.is_some());
        let names: Vec<&'static str> = {
            let mut v = vec!["t", "z_r", "z_s", "z_u"];
            if b_pos.is_some() {
                v.push("z_b");
            }
            v.extend(["v_s", "v_u"]);
            if b_vel.is_some() {
                v.push("v_b");
            }
            v.extend(["a_s", "travel", "tyre_force", "c_active"]);
            v
        };
        let mut cols: Vec<Vec<f64>> = vec![Vec::with_capacity(count); names.len()];
        let mut si = 0;
        let mut cur: Option<(usize, Seg)> = None;
        for k in 0..count {
            let t = (k as f64 * dt).min(sim.duration);
            while si + 1 < self.segments.len() && t > self.segments[si].t0 + self.segments[si].len {
                si += 1;
            }
            let seg = &self.segments[si];
            // The segment's own engine: its state size, road and strut region.
            let sim = &self.sims[seg.sim];
            let n = sim.nx;
            let mut x = vec![0.0; n];
            let md = sim.mode(seg.mode);
            if cur.as_ref().map(|c| c.0) != Some(si) {
                cur = Some((si, Seg::new(md, &seg.x0, sim.delta, &[])));
            }
            let (_, closed) = cur.as_ref().expect("set above");
            closed.state(md, (t - seg.t0).max(0.0), &mut x);
            let xd: Vec<f64> = mat_vec(&md.a, &x)
                .iter()
                .zip(&md.g)
                .map(|(a, g)| a + g)
                .collect();
            let xdd = mat_vec(&md.a, &xd);
            let posf = |node: usize, s: &[f64], u: f64| -> f64 {
                (0..n).map(|j| sim.pos[(node, j)] * s[j]).sum::<f64>() + sim.pos_u[node] * u
            };
            let h = sim.h;
            let zr = h + dot(&sim.zr_row, &x);
            let mut row = vec![t, zr, posf(NODE_S, &x, h), posf(NODE_U, &x, h)];
            if let Some(b) = b_pos {
                row.push(posf(b, &x, h));
            }
            row.push(posf(NODE_S, &xd, 0.0));
            row.push(posf(NODE_U, &xd, 0.0));
            if let Some(b) = b_vel {
                row.push(match &sim.b_vel {
                    Some(vel) => dot(vel, &x),
                    None => posf(b, &xd, 0.0),
                });
            }
            row.push(posf(NODE_S, &xdd, 0.0));
            row.push(posf(NODE_S, &x, h) - posf(NODE_U, &x, h));
            // k_t (z_u − z_r) on the road; the static load while the tyre is off it.
            let ty = &sim.fdefs[TY];
            row.push(dot(&ty.row, &x) + ty.cst);
            let c_active = match md.kind {
                Kind::Fixed => md.c_fixed,
                Kind::Target(k) => {
                    // c = c_min + φ / v_d, φ the target's excess force over c_min v_d.
                    let sd = sim
                        .slide
                        .as_ref()
                        .expect("targets imply the damper direction");
                    let (row, cst) = &sim.excess[k];
                    let vd = dot(&sd.d_row, &x) + sd.d_c;
                    let phi = dot(row, &x) + cst;
                    if vd != 0.0 {
                        sim.c_min + phi / vd
                    } else {
                        sim.c_min
                    }
                }
                Kind::Slide { .. } => {
                    let sd = sim.slide.as_ref().expect("sliding implies slide data");
                    let phi = dot(&md.fdefs[SA].row, &x) + md.fdefs[SA].cst;
                    let vd = dot(&sd.d_row, &x) + sd.d_c;
                    sim.c_min + phi / vd
                }
            };
            row.push(c_active);
            for (c, v) in cols.iter_mut().zip(row) {
                c.push(v);
            }
        }
        History {
            columns: names.into_iter().zip(cols).collect(),
        }
    }
}
