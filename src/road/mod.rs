//! Roads other than the step: measured profiles ([`profile`]), ISO 8608 random roads and
//! their realisations ([`random`]), the random-road metrics ([`RmsMetrics`]) and a sampled
//! cross-check of their response under any law ([`simulated`]), and the deterministic shapes
//! of the time job ([`RoadShape`]). The analytic RMS job is the frequency job's `rms` module;
//! the Wk filter is [`crate::comfort`]'s. Roads sit below the engine and the jobs.

pub mod profile;
pub mod random;
mod shape;
pub mod simulated;

pub use shape::RoadShape;

/// The RMS metrics of one grid point (docs/outputs.md, "Random road and ride comfort").
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RmsMetrics {
    /// Body acceleration, m/s².
    pub acc_rms: f64,
    /// ISO 2631-1 Wk-weighted body acceleration, m/s².
    pub acc_wk_rms: f64,
    /// Suspension travel z_s − z_u, m.
    pub travel_rms: f64,
    /// Dynamic tyre force k_t (z_u − z_r), N.
    pub tyre_force_rms: f64,
    /// tyre_force_rms over the static tyre load (sum of the masses × g), 1.
    pub tyre_load_ratio: f64,
}

impl RmsMetrics {
    /// The metrics in column order (`run::RMS_METRICS`).
    pub fn values(&self) -> [f64; 5] {
        [
            self.acc_rms,
            self.acc_wk_rms,
            self.travel_rms,
            self.tyre_force_rms,
            self.tyre_load_ratio,
        ]
    }

    pub fn from_values(v: [f64; 5]) -> RmsMetrics {
        RmsMetrics {
            acc_rms: v[0],
            acc_wk_rms: v[1],
            travel_rms: v[2],
            tyre_force_rms: v[3],
            tyre_load_ratio: v[4],
        }
    }
}

/// ISO 8608 reference spatial frequency, cycles/m.
pub const N0: f64 = 0.1;

/// Gd(n0) of an ISO 8608 class, m³: the geometric mean of the class, 16e-6 for A and four
/// times more per class (B 64e-6, C 256e-6, … H 262144e-6). Some codes use the class upper
/// bounds, twice these.
pub fn class_gd(class: &str) -> Option<f64> {
    let k = ["A", "B", "C", "D", "E", "F", "G", "H"]
        .iter()
        .position(|c| *c == class)?;
    Some(16e-6 * 4f64.powi(k as i32))
}

/// The road of the analytic job: Gd(n0) (m³, waviness 2) driven at `speed` (m/s).
#[derive(Clone, Debug, PartialEq)]
pub struct RandomRoad {
    pub gd_n0: f64,
    pub speed: f64,
}

impl RandomRoad {
    /// Road-velocity intensity W (m²/s³). The one-sided temporal PSD of z_r is
    /// Gd(n0) n0² v / f² (f = n v, waviness 2), so that of z_r' is 4π² Gd(n0) n0² v,
    /// flat; a white noise of intensity W has the one-sided PSD 2W.
    pub fn intensity(&self) -> f64 {
        2.0 * std::f64::consts::PI.powi(2) * self.gd_n0 * N0 * N0 * self.speed
    }
}
