//! The deterministic roads of the time job (step, bump, sine, a measured profile) as shapes
//! per unit height: what the engine's phases and the tests' integrators read.

/// The road of a time job: its shape, with `StepJob::height` its height (the step's, the
/// bump's, the sine's amplitude, or a profile's largest excursion from its start), m.
#[derive(Clone, Debug, Default, PartialEq)]
pub enum RoadShape {
    /// z_r = height for t > 0.
    #[default]
    Step,
    /// z_r = height/2 (1 − cos(2π speed t / length)) for 0 ≤ t ≤ length/speed, then 0.
    Bump { length: f64, speed: f64 },
    /// z_r = height sin(2π frequency t) for t ≥ 0.
    Sine { frequency: f64 },
    /// z_r = height (z(x₀ + v t) − z(x₀)) / max |z − z(x₀)|, linear between samples, then
    /// the last height (the plan takes the height as that scale: the file's own metres).
    Profile(std::sync::Arc<super::profile::ProfileRoad>),
}

impl RoadShape {
    /// The road's level once its shape is over (where z_s settles), per unit height.
    pub fn final_level(&self) -> f64 {
        match self {
            RoadShape::Step => 1.0,
            RoadShape::Bump { .. } | RoadShape::Sine { .. } => 0.0,
            RoadShape::Profile(p) => p.final_height() / p.scale(),
        }
    }

    /// z_r(t) per unit height.
    pub fn at(&self, t: f64) -> f64 {
        match self {
            RoadShape::Step => 1.0,
            &RoadShape::Bump { length, speed } => {
                if t <= length / speed {
                    0.5 * (1.0 - (2.0 * std::f64::consts::PI * speed * t / length).cos())
                } else {
                    0.0
                }
            }
            RoadShape::Sine { frequency } => (2.0 * std::f64::consts::PI * frequency * t).sin(),
            RoadShape::Profile(p) => p.at(t) / p.scale(),
        }
    }
}
