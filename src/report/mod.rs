//! What a user reads off the maps: a map file with its design columns ([`map_file`]), design
//! charts ([`chart`]) and best designs ([`best`]). The files themselves are [`crate::io`]'s.

pub mod best;
pub mod chart;
pub mod map_file;
