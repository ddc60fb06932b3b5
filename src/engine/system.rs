//! The built system of one (road phase, strut region): its functionals, its modes (built on
//! first use), the sliding construction, the probe step and what the march reads of the
//! network. Built in [`super::build`], marched in [`super::sim`]; it holds no march state.

use faer::Mat;

use super::law;
use super::mode::{FDef, Fx, Mode};
use super::stations::Stations;
use super::strut::{Cfg, StrutFns};
use crate::control::Law;

pub(super) struct SlideData {
    pub(super) e: Vec<f64>,
    pub(super) d_row: Vec<f64>,
    pub(super) d_c: f64,
    pub(super) dc: f64,
}

pub(super) struct Sim {
    pub(super) nx: usize,
    pub(super) fdefs: Vec<FDef>,
    pub(super) modes: Vec<Option<Mode>>,
    pub(super) h: f64,
    pub(super) duration: f64,
    pub(super) law: Law,
    pub(super) c_min: f64,
    pub(super) pos: Mat<f64>,
    pub(super) pos_u: Vec<f64>,
    pub(super) node_b: Option<usize>,
    pub(super) slide: Option<SlideData>,
    /// The continuous law's table (its target modes are 2, 3, …) and each target's excess
    /// force over c_min v_d as a row over the state, φ = pᵀx + p_c.
    pub(super) pwl: Option<law::PwlLaw>,
    pub(super) excess: Vec<(Vec<f64>, f64)>,
    /// The road's varying part over the state (the exosystem's w₁; zeros without one):
    /// z_r = h + zr_row · x.
    pub(super) zr_row: Vec<f64>,
    /// The road's height scale |height|, m: the size at rest where the road ends at 0.
    pub(super) scale: f64,
    /// The on-off damper's response delay, s (0: the ideal damper).
    pub(super) delay: f64,
    /// Probe step: π/(8 ω_max) over the fixed modes, at most T/500.
    pub(super) delta: f64,
    /// The on-off law has a dead band (its fixed modes' events are ZS1, VP, VM).
    pub(super) dead_band: bool,
    /// The controlled damper's stroke rate as a velocity row and road coefficient (times
    /// h) when a terminal is loose (then it is not the rate of a position row).
    pub(super) loose_stroke: Option<(Vec<f64>, f64)>,
    /// Node b's history columns: its position if it has one, and its velocity as a row of
    /// the state where it is loose but inertial (the row is then the same in every mode).
    pub(super) b_has_pos: bool,
    pub(super) b_vel: Option<Vec<f64>>,
    /// The strut region this engine runs, its switching functionals and their events
    /// (the last of every mode's events).
    pub(super) cfg: Cfg,
    pub(super) strut_fns: StrutFns,
    pub(super) strut_events: Vec<Fx>,
    /// The phase is a linear piece of a profile (the ramp exosystem's two last states).
    pub(super) ramp: bool,
    /// The functionals whose squares are integrated: a, F_t, d, then a_w with the filter.
    pub(super) squares: Vec<Fx>,
    /// The exact transitions of a random road's uniform pieces, per mode (built on use).
    pub(super) stations: Stations,
}
