//! The `[road]` and `[frequency]` tables, checked.

use super::defaults;
use super::values::key_err;
use crate::error::Result;
use crate::frequency::FreqGrid;
use crate::road::RoadShape;
use crate::road::{class_gd, RandomRoad};

use super::profile::{read_profile, RoadFile};

/// The road kinds of `[road] kind`.
const KINDS: [&str; 5] = ["step", "bump", "sine", "profile", "iso8608"];

/// The time-domain random road of a plan: the road, its realisations and the record length.
#[derive(Clone, Debug, PartialEq)]
pub struct RandomTime {
    pub road: RandomRoad,
    pub seed: u64,
    pub realisations: u32,
    /// Record over which the RMS values are taken, after the warm-up, s.
    pub record: f64,
    /// Station spacing of the realisations, m.
    pub spacing: f64,
}

/// Bytes a second of road the sampled realisations of a random road take in memory: x and z
/// (8 bytes each) at every station, `count` realisations. Times warm-up and record, the
/// realisations' size, known before any is sampled.
pub fn realisation_bytes_per_second(speed: f64, spacing: f64, count: u32) -> f64 {
    2.0 * 8.0 * speed / spacing * f64::from(count)
}

impl RandomTime {
    /// The road's length over warm-up and record, m.
    pub fn length(&self) -> f64 {
        self.road.speed * (crate::road::random::WARM_UP + self.record)
    }

    /// Linear pieces per realisation (the record's own station may add one).
    pub fn pieces(&self) -> usize {
        (self.length() / self.spacing).ceil() as usize
    }

    /// Realisation r as a profile road, with a station where the record starts.
    pub fn realisation(&self, r: u32) -> crate::road::profile::ProfileRoad {
        let split = self.road.speed * crate::road::random::WARM_UP;
        crate::road::random::realisation(
            &self.road,
            self.seed,
            r,
            self.length(),
            self.spacing,
            split,
        )
    }
}

/// Checks the `[frequency]` table and expands its grid.
pub(super) fn check_frequency(f: &crate::spec::FrequencySpec) -> Result<FreqGrid> {
    let log = match f.spacing.as_deref().unwrap_or("log") {
        "log" => true,
        "linear" => false,
        other => {
            return Err(key_err(
                "frequency.spacing",
                format!("unknown spacing {other:?}; expected \"log\" or \"linear\""),
            ))
        }
    };
    let f_min = f.f_min.unwrap_or(defaults::F_MIN);
    let f_max = f.f_max.unwrap_or(defaults::F_MAX);
    if !f_min.is_finite() || f_min < 0.0 || (log && f_min <= 0.0) {
        let need = if log {
            "> 0 Hz with log spacing (or use spacing = \"linear\")"
        } else {
            "≥ 0 Hz"
        };
        return Err(key_err(
            "frequency.f_min",
            format!("must be {need}, got {f_min}"),
        ));
    }
    if !(f_max.is_finite() && f_max > f_min) {
        return Err(key_err(
            "frequency.f_max",
            format!("must be a finite frequency above f_min = {f_min} Hz, got {f_max}"),
        ));
    }
    let points = f.points.unwrap_or(defaults::FREQUENCY_POINTS);
    if points < 2 {
        return Err(key_err(
            "frequency.points",
            format!("must be at least 2, got {points}"),
        ));
    }
    if points > defaults::MAX_FREQUENCY_POINTS {
        return Err(key_err(
            "frequency.points",
            format!("{points} frequencies per point is more than 10⁷; use fewer"),
        ));
    }
    let mut grid = FreqGrid::new(
        f_min,
        f_max,
        points as usize,
        log,
        f.curves.unwrap_or(false),
    );
    grid.method = super::periodic::check_method(f)?;
    Ok(grid)
}

/// The `[road]` table, checked: the deterministic road's height and shape, the ISO 8608
/// road if `kind = "iso8608"`, and a profile's file.
pub(super) struct Road {
    pub height: f64,
    pub shape: RoadShape,
    pub random: Option<RandomRoad>,
    pub file: Option<RoadFile>,
}

impl Road {
    fn of(height: f64, shape: RoadShape) -> Road {
        Road {
            height,
            shape,
            random: None,
            file: None,
        }
    }
}

/// Checks `[road]` (a profile's file relative to `dir`, the spec's folder).
pub(super) fn check_road(
    r: &crate::spec::RoadSpec,
    sweep: &toml::Table,
    dir: &std::path::Path,
) -> Result<Road> {
    let kind = r.kind.as_deref().unwrap_or("step");
    // Each key belongs to some kinds; set elsewhere it is an error naming the kinds.
    let owners: [(&str, bool, &[&str]); 8] = [
        ("road.height", r.height.is_some(), &["step", "bump"]),
        ("road.length", r.length.is_some(), &["bump"]),
        (
            "road.speed",
            r.speed.is_some(),
            &["bump", "profile", "iso8608"],
        ),
        ("road.file", r.file.is_some(), &["profile"]),
        ("road.amplitude", r.amplitude.is_some(), &["sine"]),
        ("road.frequency", r.frequency.is_some(), &["sine"]),
        ("road.class", r.class.is_some(), &["iso8608"]),
        ("road.gd_n0", r.gd_n0.is_some(), &["iso8608"]),
    ];
    if KINDS.contains(&kind) {
        for (key, set, kinds) in owners {
            if set && !kinds.contains(&kind) {
                let list: Vec<String> = kinds.iter().map(|k| format!("kind = \"{k}\"")).collect();
                return Err(key_err(
                    key,
                    format!(
                        "applies to {} only; remove it or set road.kind",
                        list.join(" and ")
                    ),
                ));
            }
        }
    }
    let positive = |key: &str, v: Option<f64>, what: &str, unit: &str| -> Result<f64> {
        let v =
            v.ok_or_else(|| key_err(key, format!("a {kind} road needs its {what} in {unit}")))?;
        if !(v.is_finite() && v > 0.0) {
            return Err(key_err(
                key,
                format!("must be a positive finite {what} in {unit}, got {v}"),
            ));
        }
        Ok(v)
    };
    match kind {
        "step" => {
            let height = r.height.unwrap_or(defaults::STEP_HEIGHT);
            if !(height.is_finite() && height != 0.0) {
                return Err(key_err(
                    "road.height",
                    format!("must be a non-zero finite height in m, got {height}"),
                ));
            }
            Ok(Road::of(height, RoadShape::Step))
        }
        "bump" => {
            let height = r.height.ok_or_else(|| {
                key_err(
                    "road.height",
                    "a bump road needs its height in m (negative for a pothole)",
                )
            })?;
            if !(height.is_finite() && height != 0.0) {
                return Err(key_err(
                    "road.height",
                    format!("must be a non-zero finite height in m, got {height}"),
                ));
            }
            // A swept key needs no base value: every point takes the axis's.
            let or_swept = |key: &str, v: Option<f64>, p: crate::model::Param| {
                v.or_else(|| sweep.contains_key(key).then(|| p.default_value()))
            };
            let length = positive(
                "road.length",
                or_swept("bump_length", r.length, crate::model::Param::Length),
                "length",
                "m",
            )?;
            let speed = positive(
                "road.speed",
                or_swept("bump_speed", r.speed, crate::model::Param::Speed),
                "speed",
                "m/s",
            )?;
            Ok(Road::of(height, RoadShape::Bump { length, speed }))
        }
        "sine" => {
            let amplitude = positive("road.amplitude", r.amplitude, "amplitude", "m")?;
            let frequency = positive("road.frequency", r.frequency, "frequency", "Hz")?;
            Ok(Road::of(amplitude, RoadShape::Sine { frequency }))
        }
        "profile" => {
            let name = r.file.as_deref().ok_or_else(|| {
                key_err(
                    "road.file",
                    "a profile road needs its file: a CSV with the header x,z or a Parquet file with columns x, z (metres), relative to the spec's folder",
                )
            })?;
            let speed = positive(
                "road.speed",
                r.speed.or_else(|| {
                    sweep
                        .contains_key("profile_speed")
                        .then(|| crate::model::Param::ProfileSpeed.default_value())
                }),
                "speed",
                "m/s",
            )?;
            let file = read_profile(dir, name, speed)?;
            Ok(Road {
                height: file.road.scale(),
                shape: RoadShape::Profile(file.road.clone()),
                random: None,
                file: Some(file),
            })
        }
        "iso8608" => iso8608_road(r),
        k => Err(key_err(
            "road.kind",
            format!(
                "unknown road kind {k:?}; expected \"step\", \"bump\", \"sine\", \"profile\" or \"iso8608\""
            ),
        )),
    }
}

/// The ISO 8608 road of `kind = "iso8608"`: its Gd(n0) from the class or given, and speed.
fn iso8608_road(r: &crate::spec::RoadSpec) -> Result<Road> {
    let gd_n0 = match (&r.class, r.gd_n0) {
        (Some(_), Some(_)) => {
            return Err(key_err(
                "road.gd_n0",
                "give either class or gd_n0, not both",
            ))
        }
        (Some(c), None) => class_gd(c).ok_or_else(|| {
            key_err(
                "road.class",
                format!("unknown ISO 8608 class {c:?}; expected \"A\" … \"H\""),
            )
        })?,
        (None, Some(g)) => {
            if !(g.is_finite() && g > 0.0) {
                return Err(key_err(
                    "road.gd_n0",
                    format!("must be a positive finite PSD in m³, got {g}"),
                ));
            }
            g
        }
        (None, None) => {
            return Err(key_err(
                "road.class",
                "an iso8608 road needs class (\"A\" … \"H\") or gd_n0 (m³)",
            ))
        }
    };
    let speed = r.speed.ok_or_else(|| {
        key_err(
            "road.speed",
            "an iso8608 road needs the driving speed in m/s",
        )
    })?;
    if !(speed.is_finite() && speed > 0.0) {
        return Err(key_err(
            "road.speed",
            format!("must be a positive finite speed in m/s, got {speed}"),
        ));
    }
    Ok(Road {
        random: Some(RandomRoad { gd_n0, speed }),
        ..Road::of(defaults::STEP_HEIGHT, RoadShape::Step)
    })
}
