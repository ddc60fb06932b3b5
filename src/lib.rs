//! respmap: exact response maps of vehicle suspensions with an inerter.
//!
//! The pipeline is straight: a TOML [`spec`] is checked into a [`plan`] (grid expanded, every
//! value validated before any work), each grid point runs its jobs on the rayon pool
//! ([`jobs`]), and the writer stores the maps as Parquet in plan order ([`io::parquet`]),
//! as single files or as the fixed chunks of a sharded, resumable run ([`jobs::chunks`]).
//! [`report`] turns the maps into design charts and best designs.
//!
//! Physics knows nothing of files, progress bars or the CLI:
//! - [`model`]: a suspension as a network of two-terminal elements, reduced to state space;
//! - [`control`]: the semi-active laws;
//! - [`engine`]: the exact piecewise-affine engine (modes, switching, sliding, the march,
//!   the period map);
//! - [`time`]: the time job on every deterministic road, on the engine (RK4 the fallback of
//!   the laws it has no form for);
//! - [`frequency`]: the frequency job of the linear system, the periodic job and the
//!   analytic random-road RMS;
//! - [`road`]: road shapes, measured profiles, ISO 8608 random roads and their realisations;
//! - [`comfort`]: the ISO 2631-1 Wk filter;
//! - [`numerics`]: the small dense kernels under all of them.

pub mod cli;
pub mod columns;
pub mod comfort;
pub mod control;
pub mod engine;
pub mod error;
pub mod frequency;
pub mod io;
pub mod jobs;
pub mod model;
pub mod numerics;
pub mod plan;
pub mod report;
pub mod road;
pub mod spec;
pub mod time;

/// The engine version: written into every map as `respmap.version` (CHANGELOG.md).
pub const ENGINE_VERSION: &str = env!("CARGO_PKG_VERSION");
