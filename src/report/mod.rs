//! What a user reads: Parquet maps written and read back ([`parquet`]), a map file with its
//! design columns ([`map_file`]), charts ([`chart`]) and best designs ([`best`]).

pub mod best;
pub mod chart;
pub mod map_file;
pub mod parquet;
pub mod staged;
