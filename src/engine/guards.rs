//! The engine's numerical guards and tolerances (each says what it guards) and the sign of a
//! value: the bottom floor, read by every other file.

/// A phase that starts this fraction short of `StepJob::record_from` starts the record (its
/// station's time, x / v, may round a unit below it).
pub(super) const RECORD_START_ULPS: f64 = 1e-12;
/// A fixed mode fails the point as unstable when max Re λ exceeds this fraction of its
/// largest |λ| (at least 1/s): rounding cannot push a stable mode that far.
pub(super) const UNSTABLE_GROWTH: f64 = 1e-9;
/// The probe step is at most the horizon over this many steps ...
pub(super) const PROBES_PER_HORIZON: f64 = 500.0;
/// ... and at most the fastest oscillation's half period over this many (π/(8 ω_max)): a
/// factor has at most one turn toward zero between two probes.
pub(super) const PROBES_PER_HALF_PERIOD: f64 = 8.0;
/// Zeno guards: a segment shorter than `TINY_SEGMENT` s counts toward a run of at most
/// `MAX_TINY_SEGMENTS`, and a point has at most `MAX_SEGMENTS` segments; past either the
/// switching does not progress and the point gets a status.
pub(super) const TINY_SEGMENT: f64 = 1e-12;
pub(super) const MAX_TINY_SEGMENTS: usize = 1000;
pub(super) const MAX_SEGMENTS: usize = 1_000_000;
/// A point's work budget in probe steps: past it the point is a status row that names its
/// probe step and horizon (about four seconds of one core; a map point takes ~200).
pub(super) const MAX_PROBES: u64 = 50_000_000;
/// Each road phase (a profile's piece) adds this many segments and probe steps to the
/// budgets, so that the work a point may take grows with its road, not past it: a record
/// of any length has room for its pieces, and a point stuck inside one piece still stops.
pub(super) const SEGMENTS_PER_PHASE: usize = 4;
pub(super) const PROBES_PER_PHASE: u64 = 16;
/// A probe of a Taylor-form segment counts this many toward the budget: its cell costs
/// about 7 modal probes (0.69 µs against 94 ns, measured here on 4-state points: a stiff
/// tyre and an undamped one running into the budget), so a stiff point that needs the
/// Taylor form meets the budget in about the same wall time.
pub(super) const TAYLOR_PROBE_COST: u64 = 8;
/// A probe stride is at most this fraction of what the rate bounds prove uneventful ...
pub(super) const STRIDE_SAFETY: f64 = 0.9;
/// ... and at most this many probe steps.
pub(super) const MAX_STRIDE_STEPS: f64 = 1e6;

/// A derivative of a functional counts as nonzero (it gives the sign just after an
/// instant) above this fraction of its rounding scale.
pub(super) const SIGN_TOLERANCE: f64 = 1e-10;
/// ... and above this many rounding units of the state it is computed from (the state's own
/// resolution: a derivative is a row times the deviation from the equilibrium, whose
/// rounding is that of the state).
pub(super) const SIGN_ROUNDING: f64 = 4.0 * f64::EPSILON;
/// A mode's `xss` is its equilibrium when A xss + g vanishes to this fraction of its terms.
pub(super) const EQUILIBRIUM_RESIDUAL: f64 = 1e-12;
/// The motion has come to rest when the state is within this fraction of the equilibrium's
/// size of the equilibrium (velocities over the fastest rate): about 1e4 rounding units, where
/// the factors' signs are still resolved; a little below it a velocity's derivative is lost
/// in the rounding of the positions it is computed from. The rest of the horizon is then the
/// equilibrium itself: the motion left is 1e-12 of the step, nothing any metric can show.
pub(super) const REST_TOLERANCE: f64 = 1e-12;
/// The c_max and c_min modes differ by Δc e dᵀ (rank one) to this fraction of the largest
/// entry of A (and in g to `SLIDE_G_TOLERANCE`), or the point has no sliding construction.
pub(super) const SLIDE_RANK_ONE_TOLERANCE: f64 = 1e-9;
pub(super) const SLIDE_G_TOLERANCE: f64 = 1e-12;
/// The damper cannot hold a surface whose hᵀe is below this fraction of |h| |e|.
pub(super) const SLIDE_HOLD_TOLERANCE: f64 = 1e-12;
/// A metric is retired when its bound is below the running peak by this fraction.
pub(super) const RETIRE_MARGIN: f64 = 1e-12;
/// Eigenvalues closer than this fraction of the spectral radius are a cluster: the sliding
/// mode is treated as defective (Taylor form) without the eigenvector attempt.
pub(super) const CLUSTER_TOLERANCE: f64 = 1e-6;

/// The masses do not see the damper when the rows z A^k of z_s and z_u agree between the
/// c_min and c_max modes to this fraction of |A|^k.
pub(super) const BLIND_TOLERANCE: f64 = 1e-12;

/// Station stepping takes a piece only where every event factor is off zero, at both ends
/// and in its deciding rate, by this fraction of its rounding scale (ten times the engine's
/// own `SIGN_TOLERANCE`): nearer, the segment engine runs the piece.
pub(super) const STATION_MARGIN: f64 = 1e-9;

/// Event roots this close (s, relative to the segment's start) are simultaneous.
pub(super) const SIMULTANEOUS: f64 = 1e-15;

/// Signs of the fixed modes' event factors just after an instant, per mode.
pub(super) type Signs = [[Sign; 3]; 2];

/// The side of zero a functional is on (just after an instant, or through a segment).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(i8)]
pub(super) enum Sign {
    Neg = -1,
    Zero = 0,
    Pos = 1,
}

impl Sign {
    /// −1, 0 or 1: a factor times its sign is its distance from zero on its own side.
    /// (The discriminant is the value, so this is a conversion, not a branch.)
    #[inline]
    pub(super) fn value(self) -> f64 {
        f64::from(self as i8)
    }
}

impl std::ops::Neg for Sign {
    type Output = Sign;
    fn neg(self) -> Sign {
        match self {
            Sign::Neg => Sign::Pos,
            Sign::Zero => Sign::Zero,
            Sign::Pos => Sign::Neg,
        }
    }
}

impl std::ops::Mul<f64> for Sign {
    type Output = f64;
    #[inline]
    fn mul(self, x: f64) -> f64 {
        self.value() * x
    }
}

impl std::ops::Mul<Sign> for f64 {
    type Output = f64;
    #[inline]
    fn mul(self, s: Sign) -> f64 {
        self * s.value()
    }
}

impl std::ops::Mul for Sign {
    type Output = Sign;
    fn mul(self, s: Sign) -> Sign {
        match (self, s) {
            (Sign::Zero, _) | (_, Sign::Zero) => Sign::Zero,
            (a, b) if a == b => Sign::Pos,
            _ => Sign::Neg,
        }
    }
}

/// The sign of `x` (zero for ±0 and NaN).
pub(super) fn sign(x: f64) -> Sign {
    if x > 0.0 {
        Sign::Pos
    } else if x < 0.0 {
        Sign::Neg
    } else {
        Sign::Zero
    }
}
