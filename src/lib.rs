//! respmap: exact response maps of vehicle suspensions with an inerter.
//!
//! The pipeline is straight: a TOML [`spec`] is checked into a [`plan`] (grid expanded, every
//! value validated before any work), each grid point runs as a job on the rayon pool
//! ([`run`]), and the [`output`] writer stores the map as Parquet in plan order, as single
//! files or as the fixed chunks of a sharded, resumable run ([`chunks`]). [`chart`] turns
//! the maps into design charts.
//! Physics ([`model`], [`time`], [`semiactive`], [`frequency`], [`rms`], [`linalg`]) knows nothing of files,
//! progress bars or the CLI.

pub mod best;
pub mod chart;
pub mod chunks;
pub mod cli;
pub mod error;
pub mod frequency;
pub mod linalg;
pub mod model;
pub mod nightly;
pub mod output;
pub mod plan;
pub mod random;
pub mod rms;
pub mod run;
pub mod semiactive;
pub mod spec;
pub mod time;
