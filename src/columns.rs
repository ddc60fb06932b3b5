//! The job kinds and the column names of their files: which columns are metrics (docs/outputs.md defines
//! each with its unit), so that everything else a map holds is a design column.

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

/// How a metric column is stored.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stored {
    /// A float64 column.
    Real,
    /// An int64 column (a count).
    Count,
}

/// Which of a time job's rows carry a metric: every ok row, or only those of a job with the
/// element or filter it measures (null elsewhere).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Carried {
    Always,
    /// Jobs with end stops.
    Stops,
    /// Jobs whose tyre can lift off.
    LiftOff,
    /// Jobs with `[time] comfort = true`.
    Comfort,
}

/// One metric column of the time job's map: the one table that the rows, the units, the
/// finiteness check of an ok row (every value it carries is finite) and the charts read.
/// docs/outputs.md defines each.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Metric {
    pub name: &'static str,
    pub unit: &'static str,
    pub stored: Stored,
    pub carried: Carried,
}

const fn metric(
    name: &'static str,
    unit: &'static str,
    stored: Stored,
    carried: Carried,
) -> Metric {
    Metric {
        name,
        unit,
        stored,
        carried,
    }
}

use Carried::{Always, Comfort, LiftOff, Stops};
use Stored::{Count, Real};

/// The deterministic time job's metrics (`time.parquet`), in column order: the response's,
/// the event counts, the strut's, then the ISO 2631-1 comfort metrics.
pub const TIME_METRICS: [Metric; 20] = [
    metric("zs_peak", "m", Real, Always),
    metric("zs_peak_time", "s", Real, Always),
    metric("zs_overshoot", "1", Real, Always),
    metric("settling_time", "s", Real, Always),
    metric("acc_peak", "m/s²", Real, Always),
    metric("acc_rms", "m/s²", Real, Always),
    metric("travel_peak", "m", Real, Always),
    metric("travel_rms", "m", Real, Always),
    metric("tyre_force_peak", "N", Real, Always),
    metric("tyre_force_rms", "N", Real, Always),
    metric("switches", "count", Count, Always),
    metric("sliding", "count", Count, Always),
    metric("stop_hits", "count", Count, Stops),
    metric("stop_force_peak", "N", Real, Stops),
    metric("contact_loss_time", "s", Real, LiftOff),
    metric("lift_offs", "count", Count, LiftOff),
    metric("acc_wk_rms", "m/s²", Real, Comfort),
    metric("vdv", "m/s^1.75", Real, Comfort),
    metric("mtvv", "m/s²", Real, Comfort),
    metric("crest_factor", "1", Real, Comfort),
];

/// The names of the time metrics carried by `carried` jobs, in column order.
pub fn time_metric_names(carried: Carried) -> impl Iterator<Item = &'static str> {
    TIME_METRICS
        .iter()
        .filter(move |m| m.carried == carried)
        .map(|m| m.name)
}

/// The random-road metrics' units (`rms.parquet` and the simulated road's time map, whose
/// `_spread` columns share them), in the order of [`RMS_METRICS`].
pub const RMS_UNITS: [&str; 5] = ["m/s²", "m/s²", "m", "N", "1"];

/// The random-road metrics (`rms.parquet`, and the simulated road's `time.parquet`, which
/// adds each one's `_spread` over the realisations), in column order.
pub const RMS_METRICS: [&str; 5] = [
    "acc_rms",
    "acc_wk_rms",
    "travel_rms",
    "tyre_force_rms",
    "tyre_load_ratio",
];

/// The frequency job's outputs; `frequency.parquet` has `{o}_{suffix}` for each.
pub const FREQUENCY_OUTPUTS: [&str; 4] = ["zs", "acc", "travel", "tyre"];
/// The frequency job's metric suffixes, in column order per output.
pub const FREQUENCY_SUFFIXES: [&str; 3] = ["peak", "peak_freq", "band_rms"];

/// The periodic frequency job's count per point, after its metrics (`frequency.parquet`).
pub const PERIODIC_COUNTS: [&str; 1] = ["non_periodic"];

/// The columns of a map that are neither design nor metric: the row id and the status.
pub const BOOKKEEPING: [&str; 2] = ["point", "status"];

/// The unit of output `o`'s gain: road displacement in, so z_s and travel are m/m, z_s'' is
/// (m/s²)/m and the tyre force N/m.
pub fn gain_unit(o: &str) -> Option<&'static str> {
    match o {
        "zs" | "travel" => Some("m/m"),
        "acc" => Some("(m/s²)/m"),
        "tyre" => Some("N/m"),
        _ => None,
    }
}

/// The unit of a column of a job's file that is not a model or own parameter (those carry
/// their quantity's unit), or None for text and id columns.
pub fn unit_of(job: &str, name: &str) -> Option<&'static str> {
    let base = name.strip_suffix("_spread").unwrap_or(name);
    if let Some(k) = RMS_METRICS.iter().position(|m| *m == base) {
        return Some(RMS_UNITS[k]);
    }
    if let Some(m) = TIME_METRICS.iter().find(|m| m.name == base) {
        if job != "frequency" && job != "frequency_curves" {
            return Some(m.unit);
        }
    }
    let fixed = match base {
        "height" => "m",
        "duration" => "s",
        "modal_damping" => "1",
        "seed" | "realisations" | "non_periodic" => "count",
        "gd_n0" => "m³",
        "speed" => "m/s",
        "freq" | "modal_freq" => "Hz",
        _ => "",
    };
    // The frequency files' columns `{o}_{suffix}` are gains (or where the peak is).
    if job == "frequency" || job == "frequency_curves" {
        for o in FREQUENCY_OUTPUTS {
            if let Some(suffix) = name.strip_prefix(o).and_then(|r| r.strip_prefix('_')) {
                return match suffix {
                    "peak_freq" => Some("Hz"),
                    "peak" | "band_rms" | "gain" | "p2p_gain" => gain_unit(o),
                    "phase" => Some("rad"),
                    _ => None,
                };
            }
        }
    }
    (!fixed.is_empty()).then_some(fixed)
}

/// The metric columns of a map (`time`, `frequency`, `rms`); `random`: the time map is the
/// simulated random road's.
pub fn metrics_of_map(map: &str, random: bool) -> Vec<String> {
    let own = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<Vec<String>>();
    match map {
        "time" if random => RMS_METRICS
            .iter()
            .flat_map(|m| [m.to_string(), format!("{m}_spread")])
            .collect(),
        "time" => TIME_METRICS.iter().map(|m| m.name.to_string()).collect(),
        "frequency" => FREQUENCY_OUTPUTS
            .iter()
            .flat_map(|o| FREQUENCY_SUFFIXES.iter().map(move |s| format!("{o}_{s}")))
            .collect(),
        "rms" => own(&RMS_METRICS),
        _ => vec![],
    }
}

/// Whether `name` is a metric column of any job's map.
pub fn is_metric(name: &str) -> bool {
    if TIME_METRICS.iter().any(|m| m.name == name)
        || RMS_METRICS.contains(&name)
        || PERIODIC_COUNTS.contains(&name)
    {
        return true;
    }
    if let Some(base) = name.strip_suffix("_spread") {
        return RMS_METRICS.contains(&base);
    }
    FREQUENCY_OUTPUTS.iter().any(|o| {
        FREQUENCY_SUFFIXES
            .iter()
            .any(|s| name.len() == o.len() + 1 + s.len() && name == format!("{o}_{s}"))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn units_depend_on_the_job() {
        assert_eq!(unit_of("time", "zs_peak"), Some("m"));
        assert_eq!(unit_of("frequency", "zs_peak"), Some("m/m"));
        assert_eq!(unit_of("frequency", "acc_peak"), Some("(m/s²)/m"));
        assert_eq!(unit_of("frequency", "tyre_band_rms"), Some("N/m"));
        assert_eq!(unit_of("frequency", "travel_peak_freq"), Some("Hz"));
        assert_eq!(unit_of("frequency_curves", "acc_phase"), Some("rad"));
        assert_eq!(unit_of("time", "acc_wk_rms_spread"), Some("m/s²"));
        assert_eq!(unit_of("time", "layout"), None);
    }

    #[test]
    fn metrics_of_every_job_are_metrics_and_parameters_are_not() {
        for m in [
            "zs_peak",
            "switches",
            "acc_wk_rms",
            "tyre_load_ratio_spread",
            "zs_peak_freq",
        ] {
            assert!(is_metric(m), "{m}");
        }
        for d in [
            "b",
            "k2",
            "c_sky",
            "dead_band",
            "height",
            "seed",
            "kc",
            "layout",
        ] {
            assert!(!is_metric(d), "{d}");
        }
    }
}
