//! ISO 8608 road realisations for the exact engine: each realisation is a sum of cosines
//! sampled along the road at a fixed spacing and driven as a profile road (linear between
//! stations), so every law, slide and strut event is exact for that realisation.
//!
//! A realisation is z(x) = Σ a_k cos(2π n_k x + φ_k) over [`COSINES`] spatial frequencies
//! n_k log-spaced on [0.01, 10] cycles/m (bin centres), amplitudes a_k = √(2 Gd(n_k) Δn_k),
//! phases uniform from a SplitMix64 stream of (seed, realisation): the same seed gives the
//! same road, hence the same bytes.

use faer::c64;

use super::profile::ProfileRoad;
use super::{RandomRoad, N0};

/// Cosines per realisation.
pub const COSINES: usize = 200;
/// Spatial band of the realisations, cycles/m.
pub const N_LO: f64 = 0.01;
pub const N_HI: f64 = 10.0;
/// Simulated time before the record starts, s (the start transient dies out).
pub const WARM_UP: f64 = 5.0;
/// Stations closer than this fraction of the spacing to the record's start are that start.
const STATION_MERGE: f64 = 1e-9;
/// Samples between re-anchorings of a cosine's rotating phasor to its exact phase.
const REANCHOR: usize = 4096;

/// SplitMix64: a small, fixed, documented generator (no platform dependence).
fn splitmix(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The cosines of one realisation: (a_k in m, ω_k = 2π n_k v in rad/s, φ_k in rad).
pub fn cosines(road: &RandomRoad, seed: u64, realisation: u32) -> Vec<(f64, f64, f64)> {
    let mut state = seed ^ (u64::from(realisation) << 32) ^ 0x5EED;
    let ratio = (N_HI / N_LO).powf(1.0 / COSINES as f64);
    (0..COSINES)
        .map(|k| {
            let (lo, hi) = (N_LO * ratio.powi(k as i32), N_LO * ratio.powi(k as i32 + 1));
            let n = (lo * hi).sqrt();
            let gd = road.gd_n0 * (n / N0).powi(-2);
            let a = (2.0 * gd * (hi - lo)).sqrt();
            let u = (splitmix(&mut state) >> 11) as f64 / (1u64 << 53) as f64;
            (
                a,
                2.0 * std::f64::consts::PI * n * road.speed,
                2.0 * std::f64::consts::PI * u,
            )
        })
        .collect()
}

/// Realisation `realisation` of `road` as a profile over `length` m, stations every
/// `spacing` m from x = 0 plus one at `split` m (where the record starts, so that the
/// engine has a phase boundary there).
pub fn realisation(
    road: &RandomRoad,
    seed: u64,
    realisation: u32,
    length: f64,
    spacing: f64,
    split: f64,
) -> ProfileRoad {
    let count = (length / spacing).ceil() as usize;
    let mut x: Vec<f64> = (0..=count).map(|k| k as f64 * spacing).collect();
    let near = x
        .iter()
        .any(|&s| (s - split).abs() <= STATION_MERGE * spacing);
    if !near && split > 0.0 && split < x[count] {
        let at = x.partition_point(|&s| s < split);
        x.insert(at, split);
    }
    let mut z = vec![0.0; x.len()];
    for (a, w, phi) in cosines(road, seed, realisation) {
        // Spatial wavenumber 2π n_k (rad/m); the stations are uniform but for `split`.
        let kx = w / road.speed;
        let step = c64::new((kx * spacing).cos(), (kx * spacing).sin());
        let mut p = c64::new(phi.cos(), phi.sin());
        let mut j = 0usize;
        for (zi, &xi) in z.iter_mut().zip(&x) {
            let on_grid = (xi - j as f64 * spacing).abs() <= STATION_MERGE * spacing;
            if !on_grid {
                // The record's own station, off the grid: its exact phase.
                *zi += a * (kx * xi + phi).cos();
                continue;
            }
            if j % REANCHOR == 0 {
                let th = kx * xi + phi;
                p = c64::new(th.cos(), th.sin());
            }
            *zi += a * p.re;
            p *= step;
            j += 1;
        }
    }
    ProfileRoad::new(x, z, road.speed).expect("a realisation's stations increase and vary")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The phasor recurrence gives each station the sum of its cosines to 1e-12 of the
    /// amplitude, the record's station included; the samples are the seed's.
    #[test]
    fn a_realisation_samples_its_cosines() {
        let road = RandomRoad {
            gd_n0: 256e-6,
            speed: 20.0,
        };
        let (length, spacing, split) = (300.0, 0.02, 100.003);
        let p = realisation(&road, 7, 2, length, spacing, split);
        let cos = cosines(&road, 7, 2);
        let amp: f64 = cos.iter().map(|c| c.0).sum();
        let direct = |x: f64| -> f64 {
            cos.iter()
                .map(|&(a, w, phi)| a * (w / road.speed * x + phi).cos())
                .sum()
        };
        let z0 = direct(0.0);
        for x in [0.0, 0.02, 99.98, split, 100.02, 250.0, 299.98, 300.0] {
            let t = x / road.speed;
            let got = p.at(t);
            let want = direct(x) - z0;
            assert!(
                (got - want).abs() <= 1e-12 * amp,
                "x {x}: {got} against {want}"
            );
        }
        assert_eq!(p.len(), 15_002);
        let again = realisation(&road, 7, 2, length, spacing, split);
        assert_eq!(
            format!("{:?}", p.at(123.4)),
            format!("{:?}", again.at(123.4))
        );
    }
}
