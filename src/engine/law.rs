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
//!
//! The acceleration-driven damper (ADD) asks for c_max when z_s'' v_d > 0. z_s'' depends on
//! the damper itself: with a₀(x) and a₁(x) the sprung acceleration the state would have at
//! c_min and at c_max (both linear in x), a₁ − a₀ = κ Δc v_d where κ = ∂z_s''/∂F < 0 for a
//! damper on the sprung mass. The law, solved consistently ([`crate::control::add_blend`]),
//! is c_min where a₀ v_d ≤ 0, c_max where a₁ v_d > 0, and between them the force that holds
//! z_s'' = 0: an excess φ = −a₀(x)/κ over c_min v_d, linear again. At a₁ = 0 that force is
//! c_max's and at a₀ = 0 it is c_min's, so with κ < 0 ADD's field is continuous too.
//!
//! Mixed SH–ADD takes skyhook's on-off rule (z_s' v_d > 0) where z_s''² ≤ ω_x² z_s'² and
//! ADD's (z_s'' v_d > 0) elsewhere. Both rules agree with one condition,
//! (z_s'' + ω_x z_s') v_d > 0 (check the four sign cases), so it is ADD with z_s'' replaced
//! by z_s'' + ω_x z_s': its functionals are v_d, a₀ + ω_x z_s' and a₁ + ω_x z_s', and its
//! held regime keeps z_s'' = −ω_x z_s'.

use super::guards::Sign;
use super::mode::ModeId;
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
    pub(super) fn mode(self) -> ModeId {
        match self {
            Piece::Min => ModeId::MIN,
            Piece::Max => ModeId::MAX,
            Piece::Target(k) => ModeId::built(k),
        }
    }

    /// The regime of a mode for the `switches` count: at c_min, following the law inside
    /// the band, at c_max.
    pub(super) fn regime(mode: ModeId) -> usize {
        match mode {
            ModeId::MIN => 0,
            ModeId::MAX => 2,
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
/// (v_d; for hybrid z_s' and z_u'; then u₁, u₂ per target — or, for ADD, v_d, a₀, a₁).
#[derive(Clone, Debug)]
pub(super) struct PwlLaw {
    pub(super) targets: Vec<Target>,
    /// Hybrid: the terms switch on the signs of z_s' and z_u'.
    pub(super) terms: bool,
    /// ADD and mixed SH–ADD: one target, the force that holds z_s'' + ω z_s' = 0.
    pub(super) add: bool,
    /// ω_x of mixed SH–ADD (0 for ADD), 1/s.
    pub(super) omega: f64,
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
                add: false,
                omega: 0.0,
            }),
            Law::Groundhook => Some(PwlLaw {
                targets: vec![Target { ws: 0.0, wu: -gnd }],
                terms: false,
                add: false,
                omega: 0.0,
            }),
            Law::Add | Law::MixedShAdd => Some(PwlLaw {
                targets: vec![],
                terms: false,
                add: true,
                omega: match law {
                    Law::MixedShAdd => v[Param::OmegaX.index()],
                    _ => 0.0,
                },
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
                    add: false,
                    omega: 0.0,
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

    /// How many target modes the law has.
    pub(super) fn target_count(&self) -> usize {
        if self.add {
            1
        } else {
            self.targets.len()
        }
    }

    /// The law's piece for the signs of its functionals just after an instant.
    pub(super) fn piece(&self, s: &[Sign]) -> Piece {
        let sd = s[0];
        if sd == Sign::Zero {
            return Piece::Min;
        }
        if self.add {
            return if s[1] * sd != Sign::Pos {
                Piece::Min
            } else if s[2] * sd == Sign::Pos {
                Piece::Max
            } else {
                Piece::Target(0)
            };
        }
        let k = if self.terms {
            match (s[1] * sd == Sign::Pos, -s[2] * sd == Sign::Pos) {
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
        if u1 != Sign::Pos {
            Piece::Min
        } else if u2 != Sign::Neg {
            Piece::Max
        } else {
            Piece::Target(k)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::{add_blend, continuous_damper, mixed_blend};
    use crate::model::default_values;

    /// The table's piece at a state gives the damper value of `continuous_damper`: the
    /// median form and the clipped ratio are the same law.
    use super::super::guards::sign;

    /// The piece a blend θ of the acceleration-driven laws stands for.
    fn piece_of_blend(theta: f64) -> Piece {
        if theta == 0.0 {
            Piece::Min
        } else if theta == 1.0 {
            Piece::Max
        } else {
            Piece::Target(0)
        }
    }

    /// ADD's piece at (v_d, a₀, a₁ = a₀ + κ Δc v_d) with κ < 0 is add_blend's θ: 0, 1 or
    /// strictly between.
    #[test]
    fn add_pieces_agree_with_the_blend_of_the_law() {
        let t = PwlLaw::of(Law::Add, &default_values()).expect("ADD has a table");
        for vd in [-0.3, -1e-3, 1e-3, 0.2] {
            for a0 in [-2.0, -0.1, 0.0, 0.1, 3.0] {
                for kd in [0.05, 1.0, 10.0] {
                    let a1 = a0 - kd * vd;
                    let theta = add_blend(a0, a1, vd);
                    let s = [sign(vd), sign(a0), sign(a1)];
                    let want = piece_of_blend(theta);
                    assert_eq!(t.piece(&s), want, "v_d {vd}, a₀ {a0}, a₁ {a1}");
                }
            }
        }
    }

    /// Mixed SH–ADD's piece from the signs of v_d, a₀ + ω z_s' and a₁ + ω z_s' is the θ of
    /// `mixed_blend`, which applies the two rules by bisection.
    #[test]
    fn mixed_pieces_agree_with_the_blend_of_the_law() {
        let mut v = default_values();
        let omega = 6.0;
        v[Param::OmegaX.index()] = omega;
        let t = PwlLaw::of(Law::MixedShAdd, &v).expect("mixed SH–ADD has a table");
        let mut checked = [0usize; 3];
        for vd in [-0.3, -1e-2, 1e-2, 0.2] {
            for vs in [-0.2, -0.01, 0.0, 0.03, 0.25] {
                for a0 in [-2.5, -0.7, -0.05, 0.0, 0.04, 0.6, 3.0] {
                    for kd in [0.05, 1.0, 10.0] {
                        let a1 = a0 - kd * vd;
                        let theta = mixed_blend(a0, a1, vs, vd, omega);
                        let s = [sign(vd), sign(a0 + omega * vs), sign(a1 + omega * vs)];
                        if s[1] == Sign::Zero || s[2] == Sign::Zero {
                            continue;
                        }
                        let want = piece_of_blend(theta);
                        checked[want.mode().0.min(2)] += 1;
                        assert_eq!(t.piece(&s), want, "v_d {vd}, z_s' {vs}, a₀ {a0}, a₁ {a1}");
                    }
                }
            }
        }
        assert!(checked.iter().all(|&c| c > 10), "{checked:?}");
    }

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
                let mut s = vec![sign(vd)];
                if t.terms {
                    s.extend([sign(vs), sign(vu)]);
                }
                for tg in &t.targets {
                    let f = tg.ws * vs + tg.wu * vu;
                    s.push(sign(f - cmin * vd));
                    s.push(sign(f - cmax * vd));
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
