//! Root refinement on analytic expressions: safeguarded Newton from a secant or cubic
//! Hermite start, resolved to the precision of the absolute time, and the Hermite range
//! bound the probes use to rule out roots without refining.

/// Safeguarded Newton on [lo, hi] where `f(lo)` has sign `sign_lo` (a label: f may be ~0 at
/// lo when lo is the previous root) and `f(hi)` the opposite sign or zero. `f` returns
/// (value, derivative); `ends` are the values at lo and hi, whose secant is the first
/// iterate. `scale` is the offset of the variable's origin (a segment's start time): the
/// root is resolved to a few ulps of `scale + x`, the precision the caller can represent.
pub fn refine_root(
    f: impl Fn(f64) -> (f64, f64),
    lo: f64,
    hi: f64,
    sign_lo: f64,
    ends: (f64, f64),
    scale: f64,
) -> f64 {
    let (flo, fhi) = ends;
    let secant = lo + (hi - lo) * flo / (flo - fhi);
    refine_root_from(f, lo, hi, sign_lo, secant, scale)
}

/// The first iterate for [`refine_root_from`] when the slopes at both ends are known too:
/// the root of the cubic Hermite interpolant (error O(Δ⁴) against the secant's O(Δ²)),
/// found by Newton on the cubic from the secant; the secant if that leaves the bracket.
pub fn hermite_guess(lo: f64, hi: f64, ends: (f64, f64), slopes: (f64, f64)) -> f64 {
    let (f0, f1) = ends;
    let w = hi - lo;
    let (d0, d1) = (slopes.0 * w, slopes.1 * w);
    let secant = f0 / (f0 - f1);
    let a = 2.0 * f0 + d0 - 2.0 * f1 + d1;
    let b = -3.0 * f0 - 2.0 * d0 + 3.0 * f1 - d1;
    let mut s = secant;
    for _ in 0..4 {
        let p = ((a * s + b) * s + d0) * s + f0;
        let dp = (3.0 * a * s + 2.0 * b) * s + d0;
        let next = s - p / dp;
        if !(next > 0.0 && next < 1.0) {
            return lo + w * secant;
        }
        s = next;
    }
    lo + w * s
}

/// [`refine_root`] from a given first iterate `x0` (the midpoint if it is outside (lo, hi)).
pub fn refine_root_from(
    f: impl Fn(f64) -> (f64, f64),
    mut lo: f64,
    mut hi: f64,
    sign_lo: f64,
    x0: f64,
    scale: f64,
) -> f64 {
    let tol = |x: f64| 2.0 * f64::EPSILON * (x.abs() + scale.abs()).max(1e-300);
    let mut x = if x0 > lo && x0 < hi {
        x0
    } else {
        0.5 * (lo + hi)
    };
    let mut last_step = hi - lo;
    for _ in 0..200 {
        let (fx, dfx) = f(x);
        if fx == 0.0 {
            return x;
        }
        if fx.signum() == sign_lo {
            lo = x;
        } else {
            hi = x;
        }
        let width = hi - lo;
        if width <= tol(hi.abs().max(lo.abs())) {
            return hi;
        }
        let xn = x - fx / dfx;
        let step = (xn - x).abs();
        // Converged: the Newton correction is below what the time can resolve (it may
        // not even move x, which then sits on a bracket end).
        if step <= tol(x) {
            return x;
        }
        if xn.is_finite() && xn > lo && xn < hi && step < 0.5 * last_step {
            last_step = step;
            x = xn;
        } else {
            last_step = width;
            x = 0.5 * (lo + hi);
        }
    }
    hi
}

/// A lower bound of the time a gap `room` > 0 needs to close, for a quantity whose gap
/// closes at rate `toward` now and whose rate and curvature stay within `m1` and `m2`: the
/// later of `room/m1` and the first root of `toward·s + m2 s²/2 = room` (both valid).
pub fn reach_time(room: f64, toward: f64, m1: f64, m2: f64) -> f64 {
    if room <= 0.0 {
        return 0.0;
    }
    let linear = room / m1;
    let disc = toward * toward + 2.0 * m2 * room;
    // The positive root in the form without cancellation: where the gap opens now
    // (toward < 0), toward + √disc loses the tiny room to rounding (and read as zero, would
    // prove the gap never closes).
    let quadratic = if toward > 0.0 {
        2.0 * room / (toward + disc.sqrt())
    } else if m2 > 0.0 {
        (disc.sqrt() - toward) / m2
    } else {
        f64::INFINITY
    };
    linear.max(quadratic)
}

/// (min, max) on [0, 1] of the cubic with p(0) = f0, p(1) = f1, p'(0) = d0, p'(1) = d1.
pub fn hermite_range(f0: f64, f1: f64, d0: f64, d1: f64) -> (f64, f64) {
    let a = 2.0 * f0 + d0 - 2.0 * f1 + d1;
    let b = -3.0 * f0 - 2.0 * d0 + 3.0 * f1 - d1;
    let p = |t: f64| ((a * t + b) * t + d0) * t + f0;
    let (mut lo, mut hi) = (f0.min(f1), f0.max(f1));
    // p'(t) = 3a t² + 2b t + d0
    let (qa, qb, qc) = (3.0 * a, 2.0 * b, d0);
    let mut roots = [f64::NAN; 2];
    if qa != 0.0 {
        let disc = qb * qb - 4.0 * qa * qc;
        if disc >= 0.0 {
            let sq = disc.sqrt();
            roots = [(-qb - sq) / (2.0 * qa), (-qb + sq) / (2.0 * qa)];
        }
    } else if qb != 0.0 {
        roots[0] = -qc / qb;
    }
    for t in roots {
        if t > 0.0 && t < 1.0 {
            let v = p(t);
            lo = lo.min(v);
            hi = hi.max(v);
        }
    }
    (lo, hi)
}

#[cfg(test)]
mod hermite_guess_tests {
    /// The cubic's root is fourth-order accurate: on cos over [1, 2] (Δ = 1) it is within
    /// 2e-4 of π/2 where the secant is 5.8e-3 off; on a Δ = 0.1 cell, within 1e-6.
    #[test]
    fn hermite_guess_beats_the_secant() {
        let (f, df) = (|t: f64| t.cos(), |t: f64| -t.sin());
        let g = super::hermite_guess(1.0, 2.0, (f(1.0), f(2.0)), (df(1.0), df(2.0)));
        let secant = 1.0 + f(1.0) / (f(1.0) - f(2.0));
        let root = std::f64::consts::FRAC_PI_2;
        assert!((g - root).abs() < 2e-4, "{g}");
        assert!((secant - root).abs() > 5e-3);
        let shifted = |t: f64| t.cos() - 0.5;
        let g = super::hermite_guess(1.0, 1.1, (shifted(1.0), shifted(1.1)), (df(1.0), df(1.1)));
        assert!((g - 0.5f64.acos()).abs() < 1e-6, "{g}");
        // A guess that would leave the bracket falls back to the secant.
        let g = super::hermite_guess(0.0, 1.0, (1.0, -1.0), (50.0, 50.0));
        assert!(g > 0.0 && g < 1.0);
    }
}
