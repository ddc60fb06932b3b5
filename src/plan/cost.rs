//! What a run of the plan will cost, before it runs: a per-job cost model (core-seconds per
//! point, measured on the benchmark machine, docs/benchmarks.md) and the output's size.
//! An estimate: machines differ by a factor of two either way.

use super::Plan;
use crate::control::Law;

/// Core-seconds per simulated second of an exact step response, per law: the passive
/// damper, on-off, skyhook and groundhook (three planes), and the laws with more planes or
/// a held regime (hybrid, ADD, mixed SH–ADD). Every constant here is measured with
/// `scripts/check_estimates` on the project's machine size (2 cores), which checks that
/// `plan`'s estimate of every shipped sweep is within a factor of two of its run.
const EXACT_PASSIVE_PER_SECOND: f64 = 1.4e-5;
const EXACT_ON_OFF_PER_SECOND: f64 = 4.4e-5;
const EXACT_BAND_PER_SECOND: f64 = 8e-5;
const EXACT_MANY_PLANES_PER_SECOND: f64 = 2.2e-4;
/// A bump's harmonic input (two more states while it lasts) costs about this much more.
const BUMP_COST: f64 = 1.7;
/// A profile road: core-seconds per simulated second, and per linear piece (a segment
/// restart), measured on `sweeps/measured-road-b-k2.toml`.
const EXACT_PROFILE_PER_SECOND: f64 = 1.3e-4;
const EXACT_PROFILE_PER_PIECE: f64 = 1.75e-6;
/// The random road's record, stepped station by station (the Wk filter's states included):
/// core-seconds per piece, per law — the passive damper steps every piece; the switching
/// laws run their switches and near misses (a few per cent of the pieces) on the segment
/// engine. Measured with `scripts/bench_iso8608` (16 × 16, 60 s) and the shipped random-road
/// sweeps (`scripts/check_estimates`).
const STATION_PASSIVE_PER_PIECE: f64 = 3.5e-7;
const STATION_ON_OFF_PER_PIECE: f64 = 1.0e-6;
const STATION_BAND_PER_PIECE: f64 = 1.5e-6;
const STATION_MANY_PLANES_PER_PIECE: f64 = 3.0e-6;
/// End stops or a tyre that can lift off (their planes, and a restart at each contact) cost
/// a time job about this much more (`sweeps/measured-road-*.toml`).
const STRUT_COST: f64 = 1.5;
/// The Wk filter's states multiply a time job's cost by about this (measured on
/// `sweeps/measured-road-speed-b`: 433 → 201 points/s).
const COMFORT_COST: f64 = 2.2;
/// Core-seconds per point of the frequency job, and per frequency.
const FREQUENCY_POINT: f64 = 1.4e-5;
const FREQUENCY_PER_FREQUENCY: f64 = 1e-8;
/// Core-seconds per point-frequency of the periodic job (`sweeps/periodic-b-k2.toml`).
const PERIODIC_PER_FREQUENCY: f64 = 1.7e-4;
/// Core-seconds per point of the analytic random-road job.
const RMS_POINT: f64 = 1e-5;
/// Wall seconds of any run whatever its size: the process, the plan, the files' footers.
const RUN_FIXED_SECONDS: f64 = 0.01;
/// Bytes per row of the written files (ZSTD Parquet, large maps).
const TIME_ROW_BYTES: f64 = 64.0;
const RANDOM_ROW_BYTES: f64 = 96.0;
const FREQUENCY_ROW_BYTES: f64 = 136.0;
const CURVE_ROW_BYTES: f64 = 44.0;
const RMS_ROW_BYTES: f64 = 28.0;
/// Bytes of a file's footer (schema, the spec, metadata).
const FILE_BYTES: f64 = 8_000.0;
/// Beyond this many core-seconds, or this many points, `plan` suggests `--chunked`.
const CHUNKED_HINT_SECONDS: f64 = 600.0;
const CHUNKED_HINT_POINTS: u64 = 1_000_000;

/// The estimated work and output of a plan.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Estimate {
    /// Core-seconds of work.
    pub core_seconds: f64,
    /// Wall seconds a run takes whatever its size.
    pub fixed_seconds: f64,
    /// Bytes of output.
    pub bytes: f64,
}

impl Estimate {
    /// The wall time on `threads` workers.
    pub fn wall(&self, threads: usize) -> f64 {
        self.fixed_seconds + self.core_seconds / threads.max(1) as f64
    }

    /// Whether a run this size is better made resumable.
    pub fn suggests_chunks(&self, points: u64) -> bool {
        self.core_seconds > CHUNKED_HINT_SECONDS || points > CHUNKED_HINT_POINTS
    }
}

impl Plan {
    /// The estimated core-seconds and bytes of a run.
    pub fn estimate(&self) -> Estimate {
        let n = self.total as f64;
        let (mut secs, mut bytes) = (0.0, 0.0);
        if self.time {
            // The laws share the points equally.
            let laws = self.laws();
            let per: f64 = laws
                .iter()
                .map(|l| {
                    self.duration
                        * match l {
                            Law::Passive => EXACT_PASSIVE_PER_SECOND,
                            Law::OnOff => EXACT_ON_OFF_PER_SECOND,
                            Law::Skyhook | Law::Groundhook => EXACT_BAND_PER_SECOND,
                            Law::Hybrid | Law::Add | Law::MixedShAdd => {
                                EXACT_MANY_PLANES_PER_SECOND
                            }
                        }
                })
                .sum::<f64>()
                / laws.len() as f64;
            let per = match &self.road {
                crate::road::RoadShape::Profile(p) => {
                    // Without [time] duration a point drives the whole profile at its own
                    // speed: the mean horizon over the speeds swept.
                    let duration = self.mean_profile_duration(p);
                    let pieces = if self.duration_set {
                        (1..p.len())
                            .take_while(|&k| p.time(k - 1) < self.duration)
                            .count()
                    } else {
                        p.len().saturating_sub(1)
                    };
                    duration * EXACT_PROFILE_PER_SECOND + pieces as f64 * EXACT_PROFILE_PER_PIECE
                }
                crate::road::RoadShape::Bump { .. } => per * BUMP_COST,
                _ => per,
            };
            let per = if self.comfort {
                per * COMFORT_COST
            } else {
                per
            };
            let struts =
                self.stops || self.base.values[crate::model::Param::LiftOff.index()] != 0.0;
            let per = if struts { per * STRUT_COST } else { per };
            secs += n * per;
            bytes += n * TIME_ROW_BYTES;
        }
        if let Some(rt) = &self.random_time {
            // Each realisation's pieces stepped station by station; the laws share the points.
            let laws = self.laws();
            let per_piece = laws
                .iter()
                .map(|l| match l {
                    Law::Passive => STATION_PASSIVE_PER_PIECE,
                    Law::OnOff => STATION_ON_OFF_PER_PIECE,
                    Law::Skyhook | Law::Groundhook => STATION_BAND_PER_PIECE,
                    Law::Hybrid | Law::Add | Law::MixedShAdd => STATION_MANY_PLANES_PER_PIECE,
                })
                .sum::<f64>()
                / laws.len() as f64;
            let one = rt.pieces() as f64 * per_piece;
            secs += n * f64::from(rt.realisations) * one;
            bytes += n * RANDOM_ROW_BYTES;
        }
        if let Some(g) = &self.frequency {
            let f = g.hz.len() as f64;
            secs += match g.method {
                crate::frequency::FreqMethod::Linear => {
                    n * (FREQUENCY_POINT + FREQUENCY_PER_FREQUENCY * f)
                }
                crate::frequency::FreqMethod::Periodic => n * f * PERIODIC_PER_FREQUENCY,
            };
            bytes += n * FREQUENCY_ROW_BYTES;
            if g.curves {
                bytes += n * f * CURVE_ROW_BYTES;
            }
        }
        if self.rms.is_some() {
            secs += n * RMS_POINT;
            bytes += n * RMS_ROW_BYTES;
        }
        let files = self.job_kinds().len() as f64;
        Estimate {
            core_seconds: secs,
            fixed_seconds: RUN_FIXED_SECONDS,
            bytes: bytes + files * FILE_BYTES,
        }
    }

    /// The mean horizon of the points on profile road `p`: `[time] duration` where set, else
    /// the profile's length over each swept `profile_speed` (or the base speed).
    fn mean_profile_duration(&self, p: &crate::road::profile::ProfileRoad) -> f64 {
        if self.duration_set {
            return self.duration;
        }
        let speeds: Vec<f64> = self
            .axes
            .iter()
            .find_map(|a| match &a.values {
                super::AxisValues::Param(crate::model::Param::ProfileSpeed, v) => Some(v.clone()),
                _ => None,
            })
            .unwrap_or_else(|| vec![self.base.values[crate::model::Param::ProfileSpeed.index()]]);
        speeds.iter().map(|v| p.length() / v).sum::<f64>() / speeds.len().max(1) as f64
    }
}

/// A duration in words: "40 ms", "3.2 s", "12 min", "2.5 h".
pub fn duration_text(secs: f64) -> String {
    if secs < 1.0 {
        format!("{:.0} ms", (secs * 1e3).max(1.0))
    } else if secs < 120.0 {
        format!("{secs:.1} s")
    } else if secs < 7200.0 {
        format!("{:.0} min", secs / 60.0)
    } else {
        format!("{:.1} h", secs / 3600.0)
    }
}

/// A size in words: "85 kB", "1.3 GB".
pub fn size_text(bytes: f64) -> String {
    let units = ["B", "kB", "MB", "GB", "TB"];
    let mut v = bytes;
    let mut k = 0;
    while v >= 1000.0 && k + 1 < units.len() {
        v /= 1000.0;
        k += 1;
    }
    if v < 10.0 && k > 0 {
        format!("{v:.1} {}", units[k])
    } else {
        format!("{v:.0} {}", units[k])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn durations_and_sizes_read_as_words() {
        assert_eq!(duration_text(0.04), "40 ms");
        assert_eq!(duration_text(3.21), "3.2 s");
        assert_eq!(duration_text(720.0), "12 min");
        assert_eq!(duration_text(9000.0), "2.5 h");
        assert_eq!(size_text(850.0), "850 B");
        assert_eq!(size_text(131_597.0), "132 kB");
        assert_eq!(size_text(1.3e9), "1.3 GB");
    }
}
