//! The integration tests: the real binary on small sweeps, and the engine against
//! independent answers (the shared reference values, closed forms, energy balance), one
//! module per topic with the shared helpers in `util`. Spec fixtures are under `specs/`.

// Several checks index parallel arrays of outputs; explicit indices read closer to the formulas.
#![allow(clippy::needless_range_loop)]

mod util;

mod chart_views;
mod charts;
mod chunks;
mod cli;
mod comfort;
mod frequency;
mod fuzz;
mod laws;
mod layouts;
mod newcomer;
mod optimize;
mod periodic;
mod physics;
mod profiles;
mod road;
mod roads_exact;
mod struts;
