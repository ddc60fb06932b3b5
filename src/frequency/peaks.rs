//! Peaks and band RMS of a gain curve: local maxima on the grid, refined by parabolic
//! interpolation with a golden-section safeguard; trapezoid band integrals.

/// [`local_maxima`] and [`weighted_sum`] of one curve, compiled a second time for AVX2 on
/// x86-64 and picked at run time like the grid loop: comparisons and lane-wise sums in a
/// fixed order, so the same bits on every path.
pub(super) fn scan(g: &[f64], t: &[f64]) -> (Vec<usize>, f64) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the processor reports AVX2.
            return unsafe { scan_avx2(g, t) };
        }
    }
    (local_maxima(g), weighted_sum(g, t))
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn scan_avx2(g: &[f64], t: &[f64]) -> (Vec<usize>, f64) {
    (local_maxima(g), weighted_sum(g, t))
}

/// The indices i where `g[i]` is at least both neighbours (a band edge needs only its one
/// neighbour), ascending. Interior cells are screened eight at a time without branches, as
/// almost none of them is a maximum.
#[inline(always)]
pub(super) fn local_maxima(g: &[f64]) -> Vec<usize> {
    let n = g.len();
    let mut out = vec![];
    if n < 2 {
        out.extend(0..n);
        return out;
    }
    if g[0] >= g[1] {
        out.push(0);
    }
    // Cell i + 1 against its neighbours i and i + 2.
    let (left, mid, right) = (&g[..n - 2], &g[1..n - 1], &g[2..]);
    const L: usize = 8;
    let whole = mid.len() / L * L;
    let is_max = |i: usize| mid[i] >= left[i] && mid[i] >= right[i];
    for base in (0..whole).step_by(L) {
        let cell = |s: &[f64]| -> [f64; L] { s[base..base + L].try_into().unwrap() };
        let (l, m, r) = (cell(left), cell(mid), cell(right));
        let mut hit = 0u32;
        for k in 0..L {
            hit |= ((m[k] >= l[k]) & (m[k] >= r[k])) as u32;
        }
        if hit != 0 {
            out.extend((base..base + L).filter(|&i| is_max(i)).map(|i| i + 1));
        }
    }
    out.extend((whole..mid.len()).filter(|&i| is_max(i)).map(|i| i + 1));
    if g[n - 1] >= g[n - 2] {
        out.push(n - 1);
    }
    out
}

/// Σ t_i g_i, summed in eight interleaved partial sums combined pairwise: a fixed order
/// (the same bits on every run and thread count) that does not wait on one running total.
#[inline(always)]
pub(super) fn weighted_sum(g: &[f64], t: &[f64]) -> f64 {
    const L: usize = 8;
    let mut acc = [0.0f64; L];
    let (gc, tc) = (g.chunks_exact(L), t.chunks_exact(L));
    let (gr, tr) = (gc.remainder(), tc.remainder());
    for (gs, ts) in gc.zip(tc) {
        for k in 0..L {
            acc[k] += gs[k] * ts[k];
        }
    }
    for (k, (x, w)) in gr.iter().zip(tr).enumerate() {
        acc[k] += x * w;
    }
    ((acc[0] + acc[4]) + (acc[2] + acc[6])) + ((acc[1] + acc[5]) + (acc[3] + acc[7]))
}

/// A vertex step this small against the bracket means the vertex has converged on b.
const PROBE_STEP: f64 = 1e-2;

/// Refines a local maximum of `f` bracketed by a < b < c with f(b) ≥ f(a), f(c): successive
/// parabolic interpolation; whenever the bracket stops shrinking, a step into its larger side:
/// a golden section of it, or a short probe once the vertex has converged on b (the far
/// side then collapses in one evaluation, where golden sections take it a third at a time).
/// Stops at a bracket of 1e-12 relative, or in a bracket of 1e-5 when the parabola predicts
/// less than 1e-15 of the value more: a smooth maximum is then exact to rounding in value.
/// The bracket comes with its values, which the grid already holds.
#[inline(always)]
pub(super) fn refine_max(
    f: &mut impl FnMut(f64) -> f64,
    (mut a, mut fa): (f64, f64),
    (mut b, mut fb): (f64, f64),
    (mut c, mut fc): (f64, f64),
) -> (f64, f64) {
    const G: f64 = 0.381_966_011_250_105_1;
    let mut slow = 0;
    for _ in 0..100 {
        let width = c - a;
        if width <= 1e-12 * b.abs() {
            break;
        }
        let (p, q) = ((b - a) * (fb - fc), (b - c) * (fb - fa));
        let den = p - q;
        let mut x = if den != 0.0 {
            b - 0.5 * ((b - a) * p - (b - c) * q) / den
        } else {
            f64::NAN
        };
        // A parabola through a bracket this narrow models the peak to far below rounding
        // in value (its vertex error is ~ width² / the peak's own width). Once narrow, stop
        // when the rise the parabola predicts above f(b), −f[a,b,c]·(x − b)², is below
        // 1e-15 of the value (the evaluation's own rounding): b's value is then the maximum
        // to rounding (and its location known to about 3e-8 of the peak's width). The test
        // is on the value, not on how close the vertex is to b: 1e-10 of the frequency off
        // the top of a mode with damping ratio ζ, the squared gain is (1e-10/ζ)² lower, 5e-12
        // at ζ = 4.3e-5 (a body mode of paper-b-k2-frf, where 0.17.0's stop on the vertex
        // left it 1.4e-12 short).
        let narrow = width <= 1e-5 * b.abs();
        if narrow {
            let curv = ((fc - fb) / (c - b) - (fb - fa) / (b - a)) / (c - a);
            if -curv * (x - b) * (x - b) <= 1e-15 * fb.abs() {
                break;
            }
        } else if (x - b).abs() <= 1e-10 * b.abs() {
            // The vertex sits on b in a wide bracket: pin b between two close probes,
            // which makes the bracket narrow.
            let d = (1e-6 * b.abs()).min(0.5 * (b - a)).min(0.5 * (c - b));
            let (fl, fr) = (f(b - d), f(b + d));
            if fl > fb && fl >= fr {
                (c, fc, b, fb) = (b, fb, b - d, fl);
            } else if fr > fb {
                (a, fa, b, fb) = (b, fb, b + d, fr);
            } else {
                (a, fa, c, fc) = (b - d, fl, b + d, fr);
            }
            continue;
        }
        let min_step = 1e-3 * width;
        if slow >= 2 || !(x > a + min_step && x < c - min_step) {
            // Into the bracket's larger side: a golden section of it, or, when the vertex
            // has converged on b and only that far side lags, a probe a few of the
            // vertex's steps away, which collapses it at once.
            let far = (b - a).max(c - b);
            let mut step = G * far;
            if (x - b).abs() <= PROBE_STEP * width {
                step = step.min((4.0 * (x - b).abs()).max(1e-12 * b.abs()));
            }
            x = if b - a > c - b { b - step } else { b + step };
            slow = 0;
        }
        let fx = f(x);
        if x < b {
            if fx > fb {
                (c, fc, b, fb) = (b, fb, x, fx);
            } else {
                (a, fa) = (x, fx);
            }
        } else if fx > fb {
            (a, fa, b, fb) = (b, fb, x, fx);
        } else {
            (c, fc) = (x, fx);
        }
        if c - a > 0.7 * width {
            slow += 1;
        }
    }
    (b, fb)
}
