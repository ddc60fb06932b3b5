//! A measured (or generated) road profile: heights z at stations x along the road, linear
//! between samples, driven at a constant speed. Physics only: the plan reads the file.

/// A piecewise-linear road z(x), driven from its first station at `speed`.
///
/// Heights are kept relative to the first sample's: the car starts at rest in its static
/// equilibrium on z(x₀), which is the zero of z_r and of every displacement. After the last
/// station the road holds its last height.
#[derive(Clone, PartialEq)]
pub struct ProfileRoad {
    /// Stations, m, strictly increasing, and heights z(x) − z(x₀), m (shared between the
    /// speeds of a sweep).
    x: std::sync::Arc<[f64]>,
    z: std::sync::Arc<[f64]>,
    /// Driving speed, m/s.
    speed: f64,
    /// The largest |z − z(x₀)|, m: the profile's height scale.
    scale: f64,
}

impl std::fmt::Debug for ProfileRoad {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "ProfileRoad {{ {} samples over {} m at {} m/s, largest height {} m }}",
            self.x.len(),
            self.length(),
            self.speed,
            self.scale
        )
    }
}

/// Why samples do not make a profile (the plan names the file and row).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ProfileError {
    #[error("has {0} sample(s); a profile needs at least two")]
    TooShort(usize),
    #[error("row {row}: {what} is not a finite number")]
    NonFinite { row: usize, what: &'static str },
    #[error("row {row}: x = {x} m does not increase from the previous row's {prev} m; stations must increase strictly")]
    NotIncreasing { row: usize, x: f64, prev: f64 },
    #[error("every height is the same ({0} m): a flat road moves nothing")]
    Flat(f64),
}

impl ProfileRoad {
    /// The road of stations `x` (m) and heights `z` (m) at `speed` (m/s, positive and
    /// finite: the plan checks it). Rows count from 1.
    pub fn new(x: Vec<f64>, z: Vec<f64>, speed: f64) -> Result<ProfileRoad, ProfileError> {
        debug_assert_eq!(x.len(), z.len());
        if x.len() < 2 {
            return Err(ProfileError::TooShort(x.len()));
        }
        for (i, (&xi, &zi)) in x.iter().zip(&z).enumerate() {
            if !xi.is_finite() {
                return Err(ProfileError::NonFinite {
                    row: i + 1,
                    what: "x",
                });
            }
            if !zi.is_finite() {
                return Err(ProfileError::NonFinite {
                    row: i + 1,
                    what: "z",
                });
            }
            if i > 0 && xi <= x[i - 1] {
                return Err(ProfileError::NotIncreasing {
                    row: i + 1,
                    x: xi,
                    prev: x[i - 1],
                });
            }
        }
        let z0 = z[0];
        let z: Vec<f64> = z.iter().map(|v| v - z0).collect();
        let scale = z.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        if scale == 0.0 {
            return Err(ProfileError::Flat(z0));
        }
        Ok(ProfileRoad {
            x: x.into(),
            z: z.into(),
            speed,
            scale,
        })
    }

    /// The same road driven at `speed` m/s (the samples are shared).
    pub fn with_speed(&self, speed: f64) -> ProfileRoad {
        ProfileRoad {
            speed,
            ..self.clone()
        }
    }

    pub fn speed(&self) -> f64 {
        self.speed
    }

    /// Samples in the profile.
    pub fn len(&self) -> usize {
        self.x.len()
    }

    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    /// Road length from the first station to the last, m.
    pub fn length(&self) -> f64 {
        self.x[self.x.len() - 1] - self.x[0]
    }

    /// The time to drive it, s.
    pub fn duration(&self) -> f64 {
        self.length() / self.speed
    }

    /// The largest |z − z(x₀)|, m.
    pub fn scale(&self) -> f64 {
        self.scale
    }

    /// The height after the last station, relative to the first, m.
    pub fn final_height(&self) -> f64 {
        self.z[self.z.len() - 1]
    }

    /// Piece k (0 ≤ k < len − 1): its start time (s), the height there (m) and its slope
    /// dz_r/dt (m/s), to the next sample's time.
    pub fn piece(&self, k: usize) -> (f64, f64, f64) {
        let (t0, t1) = (self.time(k), self.time(k + 1));
        let slope = (self.z[k + 1] - self.z[k]) / (t1 - t0);
        (t0, self.z[k], slope)
    }

    /// When the car passes station k, s.
    pub fn time(&self, k: usize) -> f64 {
        (self.x[k] - self.x[0]) / self.speed
    }

    /// z_r(t) − z(x₀), m: linear between samples, the last height after them.
    pub fn at(&self, t: f64) -> f64 {
        let s = self.x[0] + self.speed * t.max(0.0);
        let k = self.x.partition_point(|&x| x <= s);
        if k == 0 {
            return self.z[0];
        }
        if k == self.x.len() {
            return self.final_height();
        }
        let (x0, x1) = (self.x[k - 1], self.x[k]);
        let u = (s - x0) / (x1 - x0);
        self.z[k - 1] + u * (self.z[k] - self.z[k - 1])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn heights_are_relative_to_the_start_and_linear_between_samples() {
        let p = ProfileRoad::new(vec![10.0, 11.0, 13.0], vec![0.5, 0.6, 0.4], 2.0).unwrap();
        assert_eq!(p.duration(), 1.5);
        assert!((p.at(0.25) - 0.05).abs() < 1e-15);
        assert!((p.at(1.0) - 0.0).abs() < 1e-15);
        assert!((p.at(9.0) - -0.1).abs() < 1e-15);
        assert!((p.scale() - 0.1).abs() < 1e-15);
        let (t0, z0, s) = p.piece(1);
        assert_eq!(t0, 0.5);
        assert!((z0 - 0.1).abs() < 1e-15 && (s - -0.2).abs() < 1e-15);
    }

    #[test]
    fn what_is_not_a_profile_names_its_row() {
        let e = ProfileRoad::new(vec![0.0, 1.0, 1.0], vec![0.0; 3], 1.0).unwrap_err();
        assert_eq!(
            e,
            ProfileError::NotIncreasing {
                row: 3,
                x: 1.0,
                prev: 1.0
            }
        );
        let e = ProfileRoad::new(vec![0.0, 1.0], vec![0.0, f64::NAN], 1.0).unwrap_err();
        assert_eq!(e, ProfileError::NonFinite { row: 2, what: "z" });
        assert_eq!(
            ProfileRoad::new(vec![0.0], vec![0.0], 1.0).unwrap_err(),
            ProfileError::TooShort(1)
        );
        assert_eq!(
            ProfileRoad::new(vec![0.0, 1.0], vec![0.2, 0.2], 1.0).unwrap_err(),
            ProfileError::Flat(0.2)
        );
    }
}
