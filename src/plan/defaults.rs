//! The defaults of every spec key that has one (docs/spec.md lists them with the keys).

/// `[model] layout`.
pub const LAYOUT: &str = "shen-isd";
/// `[control] law`.
pub const LAW: &str = "passive";
/// `[control] sensor`.
pub const SENSOR: &str = "suspension";
/// `[road] height`, m (the seed's step).
pub const STEP_HEIGHT: f64 = 0.02;
/// `[time] duration` on the step road, s.
pub const STEP_DURATION: f64 = 5.0;
/// `[time] duration` on the random road (the record after the warm-up), s.
pub const RANDOM_DURATION: f64 = 60.0;
/// `[road] seed` of the random road's realisations.
pub const SEED: i64 = 1;
/// `[road] realisations` of the random road.
pub const REALISATIONS: i64 = 4;
/// The largest `[road] realisations`.
pub const MAX_REALISATIONS: i64 = 1000;
/// `[road] spacing` of the random road's realisations, m. Linear interpolation between
/// stations lowers a wave's amplitude by about sinc²(n Δ): against 1.25 cm stations, a 65 s
/// class C realisation at 20 m/s had tyre_force_rms 0.73–0.87 % low at 5 cm and 0.16–0.21 %
/// at 2.5 cm, acc_rms 0.05–0.09 % and 0.02 % (second order in the spacing). At 2 cm the
/// bias is about 0.13 % of the tyre force and 0.015 % of the acceleration, below the spread
/// of four 60 s records (0.2 % and 0.5 %).
pub const SPACING: f64 = 0.02;
/// The widest spacing: half the band's shortest wavelength (10 cycles/m).
pub const MAX_SPACING: f64 = 0.05;
/// `[frequency] f_min` and `f_max`, Hz.
pub const F_MIN: f64 = 0.1;
pub const F_MAX: f64 = 30.0;
/// `[frequency] points`, and the most a point may have.
pub const FREQUENCY_POINTS: i64 = 1000;
pub const MAX_FREQUENCY_POINTS: i64 = 10_000_000;
/// `[time] dt`, the RK4 step of the continuous laws, s.
pub const DT: f64 = crate::time::rk4::DT;
/// `[time] comfort`: the Wk filter's eight states cost the time job 3–7× (docs/outputs.md),
/// so a map asks for them.
pub const COMFORT: bool = false;
/// `--max-points`: the largest grid.
pub const MAX_POINTS: u64 = 100_000_000;
/// The most memory the random road's sampled realisations may take, bytes.
pub const MAX_PROFILE_BYTES: f64 = 2e9;
