//! The continuous laws (skyhook, groundhook, hybrid) as piecewise-linear damper forces.
//!
//! Each asks for a target force F that is linear in the state on a region, and the damper
//! realises it within its band: with v_d the controlled damper's own stroke rate, the force
//! is the median of c_min v_d, F and c_max v_d (for v_d > 0 the band is [c_min v_d, c_max v_d],
//! for v_d < 0 it is reversed). So the damper force is one of three linear functions of the
//! state — c_min v_d, F, c_max v_d — on regions bounded by the planes v_d = 0,
//! u₁ = F − c_min v_d = 0 and u₂ = F − c_max v_d = 0, and each is an LTI mode: the target
//! force enters the state as `x' = A_min x + g + e (F(x) − c_min v_d(x))` through the same
//! rank-one damper direction e as sliding. The force is continuous across every plane, so
//! the field is Lipschitz and the motion never slides: at a plane the engine takes the one
//! mode whose region it enters.
//!
//! Hybrid's target is α c_sky z_s' [z_s' v_d > 0] − (1 − α) c_gnd z_u' [−z_u' v_d > 0]: which
//! terms are on depends on the signs of z_s' and z_u' against v_d, so it has three targets
//! (skyhook's term, groundhook's, both), each with its own u₁ and u₂.

use crate::control::Law;
use crate::model::{Param, Values};

/// Where a law's piece takes the damper force: c_min v_d, c_max v_d or a target.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Piece {
    Min,
    Max,
    Target(usize),
}

impl Piece {
    /// The mode index of the piece: c_min 0, c_max 1, targets from 2.
    pub(super) fn mode(self) -> usize {
        match self {
            Piece::Min => 0,
            Piece::Max => 1,
            Piece::Target(k) => 2 + k,
        }
    }

    /// The regime of a mode for the `switches` count: at c_min, following the law inside
    /// the band, at c_max.
    pub(super) fn regime(mode: usize) -> usize {
        match mode {
            0 => 0,
            1 => 2,
            _ => 1,
        }
    }
}

/// A target force as weights on z_s' and z_u': F = ws z_s' + wu z_u'.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Target {
    pub(super) ws: f64,
    pub(super) wu: f64,
}

/// A continuous law's table: its targets and the order of its switching functionals
/// (v_d; for hybrid z_s' and z_u'; then u₁, u₂ per target).
#[derive(Clone, Debug)]
pub(super) struct PwlLaw {
    pub(super) targets: Vec<Target>,
    /// Hybrid: the terms switch on the signs of z_s' and z_u'.
    pub(super) terms: bool,
}

impl PwlLaw {
    /// The table of a continuous law at a point's values (None for the other laws).
    pub(super) fn of(law: Law, v: &Values) -> Option<PwlLaw> {
        let sky = v[Param::CSky.index()];
        let gnd = v[Param::CGnd.index()];
        match law {
            Law::Skyhook => Some(PwlLaw {
                targets: vec![Target { ws: sky, wu: 0.0 }],
                terms: false,
            }),
            Law::Groundhook => Some(PwlLaw {
                targets: vec![Target { ws: 0.0, wu: -gnd }],
                terms: false,
            }),
            // At its ends hybrid is skyhook or groundhook, table and all.
            Law::Hybrid if v[Param::Alpha.index()] == 1.0 => PwlLaw::of(Law::Skyhook, v),
            Law::Hybrid if v[Param::Alpha.index()] == 0.0 => PwlLaw::of(Law::Groundhook, v),
            Law::Hybrid => {
                let a = v[Param::Alpha.index()];
                let s = Target {
                    ws: a * sky,
                    wu: 0.0,
                };
                let g = Target {
                    ws: 0.0,
                    wu: -(1.0 - a) * gnd,
                };
                Some(PwlLaw {
                    targets: vec![s, g, Target { ws: s.ws, wu: g.wu }],
                    terms: true,
                })
            }
            _ => None,
        }
    }

    /// Where the u₁, u₂ of the targets start in the functional order.
    pub(super) fn first_band(&self) -> usize {
        if self.terms {
            3
        } else {
            1
        }
    }

    /// The law's piece for the signs of its functionals just after an instant.
    pub(super) fn piece(&self, s: &[f64]) -> Piece {
        let sd = s[0];
        if sd == 0.0 {
            return Piece::Min;
        }
        let k = if self.terms {
            match (s[1] * sd > 0.0, -s[2] * sd > 0.0) {
                (false, false) => return Piece::Min,
                (true, false) => 0,
                (false, true) => 1,
                (true, true) => 2,
            }
        } else {
            0
        };
        let at = self.first_band() + 2 * k;
        let (u1, u2) = (s[at] * sd, s[at + 1] * sd);
        if u1 <= 0.0 {
            Piece::Min
        } else if u2 >= 0.0 {
            Piece::Max
        } else {
            Piece::Target(k)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::continuous_damper;
    use crate::model::default_values;

    /// The table's piece at a state gives the damper value of `continuous_damper`: the
    /// median form and the clipped ratio are the same law.
    #[test]
    fn pieces_agree_with_the_damper_value_of_the_law() {
        let v = default_values();
        let (cmin, cmax) = (v[Param::CMin.index()], v[Param::CMax.index()]);
        let mut seed = 7u64;
        let mut next = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
        };
        for law in [Law::Skyhook, Law::Groundhook, Law::Hybrid] {
            let t = PwlLaw::of(law, &v).expect("a continuous law");
            for _ in 0..20_000 {
                let (vs, vu, vd) = (next(), next(), next());
                let mut s = vec![vd.signum()];
                if t.terms {
                    s.extend([vs.signum(), vu.signum()]);
                }
                for tg in &t.targets {
                    let f = tg.ws * vs + tg.wu * vu;
                    s.push((f - cmin * vd).signum());
                    s.push((f - cmax * vd).signum());
                }
                let c = continuous_damper(vs, vu, vd, law.blend(&v), &v);
                let force = match t.piece(&s) {
                    Piece::Min => cmin * vd,
                    Piece::Max => cmax * vd,
                    Piece::Target(k) => t.targets[k].ws * vs + t.targets[k].wu * vu,
                };
                let want = c * vd;
                assert!(
                    (force - want).abs() <= 1e-12 * (1.0 + want.abs()),
                    "{law:?} at ({vs}, {vu}, {vd}): {force} against {want}"
                );
            }
        }
    }
}
