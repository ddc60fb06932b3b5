//! Running a plan: the job kinds a spec can ask for ([`JobKind`]), the row buffers of their
//! maps ([`rows`]), the run on the rayon pool in plan order ([`run`]), sharded and resumable
//! chunked runs ([`chunks`]) and the nightly regeneration of `results/` ([`nightly`]).

pub mod chunks;
pub mod files;
pub mod nightly;
pub mod point;
pub mod rows;
pub mod run;

/// The kinds of job a spec can ask for, by the file each writes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JobKind {
    /// `time.parquet`: the step-road time job, or the simulated random road.
    Time,
    /// `frequency.parquet`: the frequency job's map.
    Frequency,
    /// `frequency_curves.parquet`: the frequency job's gain and phase curves (not a map).
    FrequencyCurves,
    /// `rms.parquet`: the analytic random-road job.
    Rms,
}

impl JobKind {
    pub const ALL: [JobKind; 4] = [
        JobKind::Time,
        JobKind::Frequency,
        JobKind::FrequencyCurves,
        JobKind::Rms,
    ];

    /// The file stem, `<stem>.parquet` (or the folder of its chunks).
    pub fn stem(self) -> &'static str {
        match self {
            JobKind::Time => "time",
            JobKind::Frequency => "frequency",
            JobKind::FrequencyCurves => "frequency_curves",
            JobKind::Rms => "rms",
        }
    }

    pub fn from_stem(stem: &str) -> Option<JobKind> {
        JobKind::ALL.into_iter().find(|k| k.stem() == stem)
    }

    /// Whether the job's file is a map (one row per grid point).
    pub fn is_map(self) -> bool {
        self != JobKind::FrequencyCurves
    }
}
