//! A job's road as phases: stretches with one form of the road (a level, and a harmonic or
//! ramp exosystem), one at a time, so a long profile holds no list per point.

use super::job::StepJob;
use crate::road::RoadShape;

/// A stretch of the horizon with one form of the road: z_r = h + w₁, where w₁ is the first
/// of two exosystem states `w' = W w` after the network's (none on a flat stretch),
/// starting from `w0` (a later phase of the same exosystem resets them there).
#[derive(Clone, Copy, Debug)]
pub(super) struct Phase {
    pub(super) h: f64,
    pub(super) exo: Exo,
    pub(super) w0: [f64; 2],
    pub(super) until: f64,
    /// Phases with the same key share their engines (same level and exosystem): a
    /// profile's pieces differ only in where their exosystem starts.
    pub(super) key: usize,
}

/// The road's exosystem over a phase.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum Exo {
    /// A flat road: z_r = h.
    None,
    /// A harmonic road, `W = ω [[0, 1], [−1, 0]]` (a sine, a 1 − cos bump).
    Harmonic(f64),
    /// A linear piece, `W = [[0, 1], [0, 0]]`: w₁ the height, w₂ its rate (m/s). Its Jordan
    /// block leaves the modes no equilibrium, so they take the Taylor form.
    Ramp,
}

impl Exo {
    /// W, where the phase has an exosystem.
    pub(super) fn matrix(self) -> Option<[[f64; 2]; 2]> {
        match self {
            Exo::None => None,
            Exo::Harmonic(w) => Some([[0.0, w], [-w, 0.0]]),
            Exo::Ramp => Some([[0.0, 1.0], [0.0, 0.0]]),
        }
    }

    pub(super) fn states(self) -> usize {
        if self == Exo::None {
            0
        } else {
            2
        }
    }
}

/// Phase k of a job's road, or None past the last: one for a step or a sine; a bump's
/// harmonic stretch, then the flat road after it (the exosystem dropped: z_r is 0 and stays
/// 0); a profile's linear pieces up to the horizon, then its last height.
pub(super) fn phase(job: &StepJob, k: usize) -> Option<Phase> {
    let (hgt, t_end) = (job.height, job.duration);
    let tau = 2.0 * std::f64::consts::PI;
    let flat = |h: f64, key: usize| Phase {
        h,
        exo: Exo::None,
        w0: [0.0; 2],
        until: t_end,
        key,
    };
    match &job.road {
        RoadShape::Step => (k == 0).then(|| flat(hgt, 0)),
        &RoadShape::Sine { frequency } => (k == 0).then_some(Phase {
            h: 0.0,
            exo: Exo::Harmonic(tau * frequency),
            w0: [0.0, hgt],
            until: t_end,
            key: 0,
        }),
        &RoadShape::Bump { length, speed } => {
            let over = length / speed;
            match k {
                0 => Some(Phase {
                    h: hgt / 2.0,
                    exo: Exo::Harmonic(tau * speed / length),
                    w0: [-hgt / 2.0, 0.0],
                    until: over.min(t_end),
                    key: 0,
                }),
                1 if over < t_end => Some(flat(0.0, 1)),
                _ => None,
            }
        }
        RoadShape::Profile(p) => {
            // The profile's heights per unit of its scale, times the job's height.
            let unit = hgt / p.scale();
            let pieces = p.len() - 1;
            if k < pieces {
                let (t0, z0, slope) = p.piece(k);
                (k == 0 || t0 < t_end).then(|| Phase {
                    h: 0.0,
                    exo: Exo::Ramp,
                    w0: [z0 * unit, slope * unit],
                    until: p.time(k + 1).min(t_end),
                    key: 0,
                })
            } else {
                (k == pieces && p.time(pieces) < t_end).then(|| flat(p.final_height() * unit, 1))
            }
        }
    }
}
