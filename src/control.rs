//! The semi-active control laws: what each law is called, which parameters it reads, and the
//! damper value (or blend between c_min and c_max) it asks for at a state. Every job that
//! runs a law reads it here, so a law is added in one place (docs/contributing.md).

use crate::model::{Param, Values};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Law {
    Passive,
    OnOff,
    /// Continuous skyhook (Karnopp et al. 1974): the damper follows c_sky z_s' within its band.
    Skyhook,
    /// Continuous groundhook (Valášek et al. 1997): the damper follows −c_gnd z_u'.
    Groundhook,
    /// Hybrid (Ahmadian & Pare 2000): α × skyhook + (1 − α) × groundhook.
    Hybrid,
    /// Acceleration-driven damper (Savaresi et al. 2005): c_max when z_s'' v_rel > 0.
    Add,
    /// Mixed skyhook–ADD (Savaresi & Spelta 2007): skyhook's rule below the crossover
    /// frequency ω_x, ADD's above it.
    MixedShAdd,
}

impl Law {
    pub const NAMES: [&'static str; 7] = [
        "passive",
        "on-off",
        "skyhook",
        "groundhook",
        "hybrid",
        "add",
        "mixed-sh-add",
    ];
    pub fn name(self) -> &'static str {
        match self {
            Law::Passive => "passive",
            Law::OnOff => "on-off",
            Law::Skyhook => "skyhook",
            Law::Groundhook => "groundhook",
            Law::Hybrid => "hybrid",
            Law::Add => "add",
            Law::MixedShAdd => "mixed-sh-add",
        }
    }
    pub fn from_name(s: &str) -> Option<Law> {
        Law::ALL.into_iter().find(|l| l.name() == s)
    }
    pub const ALL: [Law; 7] = [
        Law::Passive,
        Law::OnOff,
        Law::Skyhook,
        Law::Groundhook,
        Law::Hybrid,
        Law::Add,
        Law::MixedShAdd,
    ];

    /// Laws whose damper value varies continuously with the state (integrated by RK4).
    pub fn continuous(self) -> bool {
        matches!(
            self,
            Law::Skyhook | Law::Groundhook | Law::Hybrid | Law::Add | Law::MixedShAdd
        )
    }

    pub fn uses(self, p: Param) -> bool {
        let band = p == Param::CMin || p == Param::CMax;
        match self {
            Law::Passive => p == Param::C,
            Law::OnOff => band || p == Param::DeadBand || p == Param::Delay,
            Law::Skyhook => band || p == Param::CSky,
            Law::Groundhook => band || p == Param::CGnd,
            Law::Hybrid => band || matches!(p, Param::CSky | Param::CGnd | Param::Alpha),
            Law::Add => band,
            Law::MixedShAdd => band || p == Param::OmegaX,
        }
    }

    /// The weights (α on skyhook, 1 − α on groundhook) of a continuous law at `v`.
    pub fn blend(self, v: &Values) -> f64 {
        match self {
            Law::Skyhook => 1.0,
            Law::Groundhook => 0.0,
            _ => v[Param::Alpha.index()],
        }
    }
}

/// The blend θ (0 at c_min, 1 at c_max) of the acceleration-driven damper, c_max when
/// z_s'' v_rel > 0 and c_min otherwise. z_s'' depends on the damper itself; it is affine in θ,
/// `acc_min` at θ = 0 and `acc_max` at θ = 1, so the law is solved consistently: c_max when it
/// keeps z_s'' v_rel > 0, c_min when c_min keeps it ≤ 0, and otherwise (c_min would ask for
/// c_max and c_max for c_min) the θ between at which z_s'' = 0, the equivalent damper that holds
/// the product at zero as in Filippov sliding. Where both ends are consistent, c_min.
pub fn add_blend(acc_min: f64, acc_max: f64, vrel: f64) -> f64 {
    let (p0, p1) = (acc_min * vrel, acc_max * vrel);
    if p0 > 0.0 && p1 > 0.0 {
        1.0
    } else if p0 > 0.0 {
        (acc_min / (acc_min - acc_max)).clamp(0.0, 1.0)
    } else {
        0.0
    }
}

/// The mixed SH–ADD rule at acceleration `a`: c_max when z_s''² ≤ ω_x² z_s'² and z_s' v_d > 0
/// (skyhook's rule, below the crossover), or when z_s''² > ω_x² z_s'² and z_s'' v_d > 0 (ADD's).
pub fn mixed_rule(a: f64, vs: f64, vd: f64, omega: f64) -> bool {
    if a * a <= omega * omega * vs * vs {
        vs * vd > 0.0
    } else {
        a * vd > 0.0
    }
}

/// The blend θ of the mixed SH–ADD law, its algebraic loop solved as ADD's: z_s'' is affine in
/// θ (`acc_min` at 0, `acc_max` at 1); c_min when c_min keeps the rule off, c_max when c_max
/// keeps it on, and otherwise the θ between where the rule turns (located by bisection to the
/// last bit), the equivalent damper on the rule's boundary.
pub fn mixed_blend(acc_min: f64, acc_max: f64, vs: f64, vd: f64, omega: f64) -> f64 {
    let rule = |theta: f64| mixed_rule(acc_min + theta * (acc_max - acc_min), vs, vd, omega);
    if !rule(0.0) {
        return 0.0;
    }
    if rule(1.0) {
        return 1.0;
    }
    let (mut lo, mut hi) = (0.0f64, 1.0f64);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if rule(mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// The damper value a continuous law asks for, clipped to the band [c_min, c_max]:
/// the target force F = α c_sky z_s' [z_s' v_rel > 0] − (1 − α) c_gnd z_u' [−z_u' v_rel > 0],
/// realised as c = F / v_rel when F v_rel > 0, else c_min. `alpha` is 1 for skyhook, 0 for
/// groundhook. Dissipative by construction: c ≥ c_min ≥ 0.
pub fn continuous_damper(vs: f64, vu: f64, vrel: f64, alpha: f64, v: &Values) -> f64 {
    let (cmin, cmax) = (v[Param::CMin.index()], v[Param::CMax.index()]);
    let mut f = 0.0;
    if alpha > 0.0 && vs * vrel > 0.0 {
        f += alpha * v[Param::CSky.index()] * vs;
    }
    if alpha < 1.0 && -vu * vrel > 0.0 {
        f -= (1.0 - alpha) * v[Param::CGnd.index()] * vu;
    }
    if f * vrel > 0.0 {
        (f / vrel).clamp(cmin, cmax)
    } else {
        cmin
    }
}

/// The velocities a continuous law reads at a state: z_s', z_u' and the controlled damper's
/// own stroke rate v_d.
#[derive(Clone, Copy, Debug)]
pub struct Velocities {
    pub vs: f64,
    pub vu: f64,
    pub vd: f64,
}

/// The damper value c and the blend θ (0 at c_min, 1 at c_max; the state matrix is affine in
/// c, so x' is the θ-blend of the two modes' derivatives) that a continuous law asks for.
/// `acc` gives z_s'' under the c_min and the c_max mode; only the acceleration-driven laws
/// (ADD, mixed SH–ADD) call it, so the others never pay for the second derivative.
pub fn continuous_blend(
    law: Law,
    at: Velocities,
    v: &Values,
    acc: impl FnOnce() -> (f64, f64),
) -> (f64, f64) {
    let (cmin, cmax) = (v[Param::CMin.index()], v[Param::CMax.index()]);
    match law {
        Law::Add | Law::MixedShAdd => {
            let (a_min, a_max) = acc();
            let theta = if law == Law::Add {
                add_blend(a_min, a_max, at.vd)
            } else {
                mixed_blend(a_min, a_max, at.vs, at.vd, v[Param::OmegaX.index()])
            };
            (cmin + theta * (cmax - cmin), theta)
        }
        _ => {
            let c = continuous_damper(at.vs, at.vu, at.vd, law.blend(v), v);
            let theta = if cmax > cmin {
                (c - cmin) / (cmax - cmin)
            } else {
                0.0
            };
            (c, theta)
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Sensor {
    /// v_rel = z_s' − z_u' (the seed's equation 4).
    Suspension,
    /// v_rel = the controlled damper's own relative velocity.
    Damper,
}

impl Sensor {
    pub const NAMES: [&'static str; 2] = ["suspension", "damper"];
    pub fn name(self) -> &'static str {
        match self {
            Sensor::Suspension => "suspension",
            Sensor::Damper => "damper",
        }
    }
    pub fn from_name(s: &str) -> Option<Sensor> {
        match s {
            "suspension" => Some(Sensor::Suspension),
            "damper" => Some(Sensor::Damper),
            _ => None,
        }
    }
}
