//! Suspensions as data: a mechanical network of two-terminal elements (spring, damper, inerter)
//! between named nodes, its assembly into M, C, K and the road input, and its reduction to a
//! first-order state-space system `x' = A x + g z_r` that stays valid for massless nodes.
//!
//! The nodes are the sprung mass `s`, the unsprung mass `u`, internal massless nodes (the
//! inerter node `b` of the ISD layout) and the prescribed road. A layout is a table entry
//! ([`Layout`]); the seed's ISD strut and the conventional spring-damper are presets of it.
//!
//! Massless nodes are reduced exactly, without regularisation:
//! - a node with inertance (a mass, or an inerter of non-zero value) keeps position and velocity
//!   as states;
//! - a node without inertance but with damping keeps only its position (a first-order state):
//!   its velocity follows from the force balance `C v + K q = f` at that node;
//! - a node with neither is algebraic: its position is condensed out of the stiffness matrix.
//!
//! So `b = 0` turns the ISD inerter node into a first-order node whose branch carries no force,
//! and no singular matrix is ever inverted. A node with no element of non-zero value at all
//! (it floats) is reported as a [`PhysicsError`], which becomes a status row, not a crash.

// Small dense kernels: explicit indices read closer to the formulas.
#![allow(clippy::needless_range_loop)]

/// A model parameter. Values are SI: kg, N/m, Ns/m.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Param {
    Ms,
    Mu,
    Kt,
    K1,
    K2,
    C,
    B,
    CMin,
    CMax,
    /// The skyhook gain of the continuous laws, Ns/m.
    CSky,
    /// The groundhook gain, Ns/m.
    CGnd,
    /// The hybrid law's blend: 1 is skyhook, 0 groundhook.
    Alpha,
    /// The mixed SH–ADD law's crossover frequency, rad/s.
    OmegaX,
    /// The on-off law's dead band on the relative velocity, m/s: c_max only where
    /// |v_rel| exceeds it.
    DeadBand,
    /// The on-off damper's response delay, s: a change of the law's demand takes effect
    /// this long after it (`[control] delay`).
    Delay,
    /// The damper's value while it extends (stroke rate > 0) over its value in compression:
    /// an asymmetric damper (`[model] rebound_ratio`, default 1).
    ReboundRatio,
    /// A bump road's driving speed, m/s (`[road] speed`; the column and axis `bump_speed`,
    /// apart from the random road's `speed`).
    Speed,
    /// A bump's length along the road, m (`[road] length`; the column and axis `bump_length`).
    Length,
    /// A profile road's driving speed, m/s (`[road] speed`; the column and axis
    /// `profile_speed`).
    ProfileSpeed,
    /// The end stops' clearance on the suspension travel d = z_s − z_u, m: a stop acts
    /// while |d| exceeds it (`[model] stop_gap`; set with `k_stop`, or no stops).
    StopGap,
    /// The end stops' stiffness, N/m: the force k_stop (|d| − gap) against d.
    KStop,
    /// 1 where the tyre can leave the road (`[model] tyre_lift_off = true`), else 0.
    LiftOff,
    /// The periodic frequency job's sine amplitude A, m (`[frequency] amplitude`; the
    /// column and axis `amplitude`, in that job's files only).
    Amplitude,
}

/// What a parameter measures; decides its validation and unit.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Quantity {
    Mass,
    Stiffness,
    Damping,
    Inertance,
    /// A dimensionless fraction in [0, 1].
    Ratio,
    /// An angular frequency, rad/s.
    Frequency,
    /// A velocity, m/s (zero or more).
    Velocity,
    /// A time, s (zero or more).
    Time,
    /// A positive dimensionless factor.
    Factor,
    /// A driving speed, m/s (positive).
    Speed,
    /// A length along the road, m (positive).
    Length,
    /// A clearance, m (zero or more).
    Clearance,
    /// A switch: 0 (off, false) or 1 (on, true).
    Switch,
}

impl Quantity {
    pub fn unit(self) -> &'static str {
        match self {
            Quantity::Mass | Quantity::Inertance => "kg",
            Quantity::Stiffness => "N/m",
            Quantity::Damping => "Ns/m",
            Quantity::Ratio => "1",
            Quantity::Frequency => "rad/s",
            Quantity::Velocity => "m/s",
            Quantity::Time => "s",
            Quantity::Factor | Quantity::Switch => "1",
            Quantity::Speed => "m/s",
            Quantity::Length | Quantity::Clearance => "m",
        }
    }
}

impl Param {
    pub const ALL: [Param; 23] = [
        Param::Ms,
        Param::Mu,
        Param::Kt,
        Param::K1,
        Param::K2,
        Param::C,
        Param::B,
        Param::CMin,
        Param::CMax,
        Param::CSky,
        Param::CGnd,
        Param::Alpha,
        Param::OmegaX,
        Param::DeadBand,
        Param::Delay,
        Param::ReboundRatio,
        Param::Speed,
        Param::Length,
        Param::ProfileSpeed,
        Param::StopGap,
        Param::KStop,
        Param::LiftOff,
        Param::Amplitude,
    ];

    /// The parameter's row of [`PARAMS`].
    pub fn row(self) -> &'static ParamRow {
        &PARAMS[self.index()]
    }

    /// Its name: the column, the sweep axis and (most) spec keys.
    pub fn name(self) -> &'static str {
        self.row().name
    }

    pub fn from_name(name: &str) -> Option<Param> {
        PARAMS.iter().find(|r| r.name == name).map(|r| r.param)
    }

    /// The key that sets it in a spec (`model.m_s`, `road.speed`, …).
    pub fn spec_key(self) -> &'static str {
        self.row().spec_key
    }

    /// Its value where the spec does not set it.
    pub fn default_value(self) -> f64 {
        self.row().default
    }

    /// Whether the parameter belongs to a semi-active law (the damper's band, the laws' gains,
    /// the dead band) rather than to an element of the suspension.
    pub fn is_law_param(self) -> bool {
        self.row().role == Role::Law
    }

    pub fn quantity(self) -> Quantity {
        self.row().quantity
    }

    pub fn index(self) -> usize {
        self as usize
    }
}

/// What a parameter is a value of: which part of a point reads it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Role {
    /// An element of the suspension's network (read where the layout has it).
    Element,
    /// A semi-active law's (read where the point's law uses it and the layout has its damper).
    Law,
    /// The controlled damper's own (its asymmetry; time jobs).
    Damper,
    /// The road of the time job (a bump's, a profile's).
    Road,
    /// The strut's nonlinear elements (end stops, lift-off; time jobs).
    Strut,
    /// The periodic frequency job's sine.
    Periodic,
}

/// One row of the parameter table: everything respmap knows of a parameter, read by spec
/// checks, columns, units, defaults and the plan's idle-axis warnings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ParamRow {
    pub param: Param,
    /// The column and sweep-axis name.
    pub name: &'static str,
    /// Where a spec sets it.
    pub spec_key: &'static str,
    pub quantity: Quantity,
    /// The value where the spec does not set it (the seed study's Table 1 for its own).
    pub default: f64,
    pub role: Role,
}

const fn row(
    param: Param,
    name: &'static str,
    spec_key: &'static str,
    quantity: Quantity,
    default: f64,
    role: Role,
) -> ParamRow {
    ParamRow {
        param,
        name,
        spec_key,
        quantity,
        default,
        role,
    }
}

use Quantity as Q;
use Role as R;

/// The parameter table, in [`Param`] order (docs/spec.md gives each with its unit).
pub const PARAMS: [ParamRow; 23] = [
    row(Param::Ms, "m_s", "model.m_s", Q::Mass, 350.0, R::Element),
    row(Param::Mu, "m_u", "model.m_u", Q::Mass, 50.0, R::Element),
    row(
        Param::Kt,
        "k_t",
        "model.k_t",
        Q::Stiffness,
        200_000.0,
        R::Element,
    ),
    row(
        Param::K1,
        "k1",
        "model.k1",
        Q::Stiffness,
        42_000.0,
        R::Element,
    ),
    row(
        Param::K2,
        "k2",
        "model.k2",
        Q::Stiffness,
        10_000.0,
        R::Element,
    ),
    row(Param::C, "c", "model.c", Q::Damping, 944.0, R::Element),
    row(Param::B, "b", "model.b", Q::Inertance, 220.0, R::Element),
    row(
        Param::CMin,
        "c_min",
        "model.c_min",
        Q::Damping,
        800.0,
        R::Law,
    ),
    row(
        Param::CMax,
        "c_max",
        "model.c_max",
        Q::Damping,
        1500.0,
        R::Law,
    ),
    // Not in the seed: gains of the order of the damper's band, an even blend.
    row(
        Param::CSky,
        "c_sky",
        "model.c_sky",
        Q::Damping,
        2500.0,
        R::Law,
    ),
    row(
        Param::CGnd,
        "c_gnd",
        "model.c_gnd",
        Q::Damping,
        2500.0,
        R::Law,
    ),
    row(Param::Alpha, "alpha", "model.alpha", Q::Ratio, 0.5, R::Law),
    // The tyre over the total mass, sqrt(k_t / (m_s + m_u)) = 22.4 rad/s, rounded.
    row(
        Param::OmegaX,
        "omega_x",
        "model.omega_x",
        Q::Frequency,
        22.0,
        R::Law,
    ),
    // No dead band and an ideal damper: the seed's law.
    row(
        Param::DeadBand,
        "dead_band",
        "model.dead_band",
        Q::Velocity,
        0.0,
        R::Law,
    ),
    row(Param::Delay, "delay", "control.delay", Q::Time, 0.0, R::Law),
    // A symmetric damper: the seed's.
    row(
        Param::ReboundRatio,
        "rebound_ratio",
        "model.rebound_ratio",
        Q::Factor,
        1.0,
        R::Damper,
    ),
    // Placeholders: a bump road sets both, a profile road its speed (null elsewhere).
    row(
        Param::Speed,
        "bump_speed",
        "road.speed",
        Q::Speed,
        10.0,
        R::Road,
    ),
    row(
        Param::Length,
        "bump_length",
        "road.length",
        Q::Length,
        2.0,
        R::Road,
    ),
    row(
        Param::ProfileSpeed,
        "profile_speed",
        "road.speed",
        Q::Speed,
        10.0,
        R::Road,
    ),
    // Placeholders: a spec with stops sets both (null elsewhere).
    row(
        Param::StopGap,
        "stop_gap",
        "model.stop_gap",
        Q::Clearance,
        0.05,
        R::Strut,
    ),
    row(
        Param::KStop,
        "k_stop",
        "model.k_stop",
        Q::Stiffness,
        1e6,
        R::Strut,
    ),
    // The tyre holds on: the seed's model.
    row(
        Param::LiftOff,
        "tyre_lift_off",
        "model.tyre_lift_off",
        Q::Switch,
        0.0,
        R::Strut,
    ),
    // 1 cm, the shared reference's periodic case.
    row(
        Param::Amplitude,
        "amplitude",
        "frequency.amplitude",
        Q::Length,
        0.01,
        R::Periodic,
    ),
];

/// Slots for a custom network's own parameters (`[model.params]`), after the [`Param`]s.
pub const OWN_SLOTS: usize = 8;
/// The slot of own parameter k is `OWN_BASE + k`.
pub const OWN_BASE: usize = Param::ALL.len();

/// One value per [`Param`], indexed by [`Param::index`], then the own parameters' slots.
pub type Values = [f64; OWN_BASE + OWN_SLOTS];

pub fn default_values() -> Values {
    let mut v = [0.0; OWN_BASE + OWN_SLOTS];
    for p in Param::ALL {
        v[p.index()] = p.default_value();
    }
    v
}

mod layout;
mod reduce;
#[cfg(test)]
mod tests;

pub use layout::{Element, ElementKind, Layout, Network, NetworkError, Terminal, NODE_S, NODE_U};
pub use reduce::{PhysicsError, PointModel, Reduction, StateSpace, StrutState};

/// Standard gravity, m/s²: the static tyre load of a tyre that can lift off is
/// (m_s + m_u) g.
pub const GRAVITY: f64 = 9.81;
