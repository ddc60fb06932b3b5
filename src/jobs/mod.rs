//! Running a plan: the job kinds a spec can ask for ([`JobKind`]), the row buffers of their
//! maps ([`rows`]), the run on the rayon pool in plan order ([`run`]), sharded and resumable
//! chunked runs ([`chunks`]), the nightly regeneration of `results/` ([`nightly`]), the
//! optimum between grid points ([`optimize`], [`gradient`], [`search`]) and what an in-process
//! host sees ([`host`]).

pub mod chunks;
pub mod files;
pub mod gradient;
pub mod host;
pub mod nightly;
pub mod optimize;
pub mod point;
pub mod rows;
pub mod run;
pub mod search;

pub use crate::columns::JobKind;
