//! The exact piecewise-affine engine: every law, strut and deterministic road of the time job
//! (step, bump, sine, a measured profile) and the periodic frequency job's period map.
//!
//! The road is an input of each phase: a constant level plus, on a harmonic road (a sine, a
//! 1 − cos bump), two exosystem states appended to the network's, so that each mode is still
//! one affine LTI system `x' = A x + g` and everything below holds unchanged. A bump ends in
//! a second phase on the flat road ([`Phase`]).
//!
//! Every damping mode (the passive damper, c_min, c_max, and Filippov sliding on either factor
//! of the on-off law) is an affine LTI system `x' = A x + g`, solved in closed form through its
//! modal decomposition ([`mode`]). Each segment ([`segment`]) is probed ([`probe`]) on a step
//! of π/(8 ω_max) (ω_max the fastest oscillation of the point's modes); sign changes of the
//! switching factors, of the derivatives of the metrics ([`tracker`]) and of the settling
//! band are refined by safeguarded Newton on the analytic expressions, so switch instants and
//! peaks are located to a few ulps of time.
//!
//! Sliding: with the controlled damper between two nodes with inertia, the state matrix is
//! affine in c (`A(c) = A_min + (c − c_min) e dᵀ`). While a factor `f = hᵀx` is held at zero
//! the extra damper force φ that keeps `hᵀx' = 0` is *linear* in x, so sliding is itself an
//! LTI mode `x' = (I − e hᵀ/(hᵀe)) (A_min x + g)`, solved exactly like the others
//! ([`build`]). It ends when the equivalent damper `c_eq = c_min + φ/(dᵀx)` reaches c_min or
//! c_max, or the other factor changes sign.
//!
//! The on-off law's dead band v₀ replaces the factor v_rel by the band's edges v_rel ∓ v₀
//! (velocity rows with an offset): c_max needs z_s' > 0 with v_rel > v₀ or z_s' < 0 with
//! v_rel < −v₀. Sliding on an edge is the same construction with `f = hᵀx − v₀`; it has no
//! equilibrium (the stroke runs at v₀), so it takes the Taylor form.

// Small dense kernels: explicit indices read closer to the formulas.
#![allow(clippy::needless_range_loop)]

pub use job::{History, SimError, StepJob, StepMetrics, Struts, DEFAULT_DT, SETTLING_BAND};

// From the bottom floor up (docs/contributing.md, "The engine's floors").
mod build;
mod comfort;
mod delay;
mod events;
mod guards;
mod history;
mod job;
mod law;
mod mode;
mod network;
mod periodic;
mod phase;
mod probe;
mod regions;
mod run;
mod segment;
mod sim;
mod stations;
mod strut;
mod system;
#[cfg(test)]
mod tests;
mod tracker;

pub use periodic::{PeriodMap, PeriodOutputs, PeriodRun};
pub use run::{exact_metrics, step_response, StepResponse};
pub use sim::Segment;
