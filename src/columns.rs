//! Column names and units of the maps, per job.
