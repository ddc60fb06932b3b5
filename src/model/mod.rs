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

    pub fn name(self) -> &'static str {
        match self {
            Param::Ms => "m_s",
            Param::Mu => "m_u",
            Param::Kt => "k_t",
            Param::K1 => "k1",
            Param::K2 => "k2",
            Param::C => "c",
            Param::B => "b",
            Param::CMin => "c_min",
            Param::CMax => "c_max",
            Param::CSky => "c_sky",
            Param::CGnd => "c_gnd",
            Param::Alpha => "alpha",
            Param::OmegaX => "omega_x",
            Param::DeadBand => "dead_band",
            Param::Delay => "delay",
            Param::ReboundRatio => "rebound_ratio",
            Param::Speed => "bump_speed",
            Param::Length => "bump_length",
            Param::ProfileSpeed => "profile_speed",
            Param::StopGap => "stop_gap",
            Param::KStop => "k_stop",
            Param::LiftOff => "tyre_lift_off",
            Param::Amplitude => "amplitude",
        }
    }

    pub fn from_name(name: &str) -> Option<Param> {
        Param::ALL.into_iter().find(|p| p.name() == name)
    }

    /// The seed study's Table 1.
    pub fn default_value(self) -> f64 {
        match self {
            Param::Ms => 350.0,
            Param::Mu => 50.0,
            Param::Kt => 200_000.0,
            Param::K1 => 42_000.0,
            Param::K2 => 10_000.0,
            Param::C => 944.0,
            Param::B => 220.0,
            Param::CMin => 800.0,
            Param::CMax => 1500.0,
            // Not in the seed: gains of the order of the damper's band, an even blend.
            Param::CSky => 2500.0,
            Param::CGnd => 2500.0,
            Param::Alpha => 0.5,
            // The tyre over the total mass, sqrt(k_t / (m_s + m_u)) = 22.4 rad/s, rounded.
            Param::OmegaX => 22.0,
            // No dead band: the seed's law.
            Param::DeadBand => 0.0,
            // An ideal damper: the seed's law.
            Param::Delay => 0.0,
            // A symmetric damper: the seed's.
            Param::ReboundRatio => 1.0,
            // Placeholders: a bump road sets both (they are null elsewhere).
            Param::Speed => 10.0,
            Param::Length => 2.0,
            // A placeholder: a profile road sets it (null elsewhere).
            Param::ProfileSpeed => 10.0,
            // Placeholders: a spec with stops sets both (they are null elsewhere).
            Param::StopGap => 0.05,
            Param::KStop => 1e6,
            // The tyre holds on: the seed's model.
            Param::LiftOff => 0.0,
            // 1 cm, the shared reference's periodic case.
            Param::Amplitude => 0.01,
        }
    }

    /// Whether the parameter belongs to a semi-active law (the damper's band, the laws' gains,
    /// the dead band) rather than to an element of the suspension.
    pub fn is_law_param(self) -> bool {
        matches!(
            self,
            Param::CMin
                | Param::CMax
                | Param::CSky
                | Param::CGnd
                | Param::Alpha
                | Param::OmegaX
                | Param::DeadBand
                | Param::Delay
        )
    }

    pub fn quantity(self) -> Quantity {
        match self {
            Param::Ms | Param::Mu => Quantity::Mass,
            Param::Kt | Param::K1 | Param::K2 => Quantity::Stiffness,
            Param::C | Param::CMin | Param::CMax | Param::CSky | Param::CGnd => Quantity::Damping,
            Param::Alpha => Quantity::Ratio,
            Param::OmegaX => Quantity::Frequency,
            Param::DeadBand => Quantity::Velocity,
            Param::Delay => Quantity::Time,
            Param::ReboundRatio => Quantity::Factor,
            Param::Speed | Param::ProfileSpeed => Quantity::Speed,
            Param::Length | Param::Amplitude => Quantity::Length,
            Param::StopGap => Quantity::Clearance,
            Param::KStop => Quantity::Stiffness,
            Param::LiftOff => Quantity::Switch,
            Param::B => Quantity::Inertance,
        }
    }

    pub fn index(self) -> usize {
        self as usize
    }
}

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
