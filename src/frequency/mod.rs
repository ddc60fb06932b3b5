//! Frequency-domain response of a point's passive linear system: the transfer functions from
//! road displacement to body displacement, body acceleration, suspension travel and dynamic
//! tyre force, their exactly located peaks, their RMS over the band, and the modal table.
//!
//! Each frequency is one complex solve of the node-level dynamic stiffness
//! `(K − ω² M + iω C) X = r` (r: road forcing per metre). It stays valid for massless nodes
//! (b = 0, where M is singular) because nothing is inverted but the dynamic stiffness, which
//! is regular whenever the point has a static equilibrium. The system is a handful of nodes, so
//! the solve is a small Gaussian elimination with partial pivoting, tested against faer's LU.

// Small dense kernels: explicit indices read closer to the formulas.
#![allow(clippy::needless_range_loop)]

use faer::c64;

use crate::model::{Layout, Param, PhysicsError, StateSpace, Values};
use crate::numerics::eigen::{balance, balanced_eigenvalues};
use crate::numerics::{row_major, Modal, ModalError};

/// Output names, in column order (`{o}_peak`, `{o}_peak_freq`, `{o}_band_rms`).
mod peaks;
pub mod periodic;
mod poles;
pub mod rms;
pub mod sensitivity;

#[cfg(test)]
use peaks::{local_maxima, weighted_sum};
use peaks::{refine_max, scan};
use poles::Evaluator;
pub use poles::{small_solve, Frf, PoleResidue};

/// A mode with damping ratio at most this is undamped: inside the band its peak is infinite.
const UNDAMPED: f64 = 1e-12;
/// An eigenvalue is oscillatory (a pair) when |Im λ| exceeds this fraction of the spectrum.
const OSCILLATORY: f64 = 1e-12;

pub const OUTPUTS: [&str; 4] = crate::columns::FREQUENCY_OUTPUTS;

/// How the frequency job finds a point's response.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum FreqMethod {
    /// The passive linear system at the damper value c (transfer functions).
    #[default]
    Linear,
    /// The periodic steady state of the point's own law under a sine road of the point's
    /// `amplitude` ([`periodic`]).
    Periodic,
}

/// The frequency grid of a spec, Hz.
#[derive(Clone, Debug, PartialEq)]
pub struct FreqGrid {
    pub method: FreqMethod,
    pub hz: Vec<f64>,
    pub log: bool,
    pub curves: bool,
    /// Trapezoid weights over the band divided by its width: band RMS² = Σ trap_i g_i².
    pub trap: Vec<f64>,
    /// The grid as angular frequencies, rad/s.
    pub w: Vec<f64>,
}

impl FreqGrid {
    /// `points` ≥ 2 frequencies from `f_min` to `f_max`, both included.
    pub fn new(f_min: f64, f_max: f64, points: usize, log: bool, curves: bool) -> FreqGrid {
        let last = (points - 1) as f64;
        let hz = (0..points)
            .map(|i| {
                let t = i as f64 / last;
                if i + 1 == points {
                    f_max
                } else if log {
                    f_min * (f_max / f_min).powf(t)
                } else {
                    f_min + (f_max - f_min) * t
                }
            })
            .collect::<Vec<f64>>();
        let span = hz[points - 1] - hz[0];
        let trap = (0..points)
            .map(|i| {
                let lo = if i == 0 { hz[0] } else { hz[i - 1] };
                let hi = if i + 1 == points { hz[i] } else { hz[i + 1] };
                0.5 * (hi - lo) / span
            })
            .collect();
        let w = hz.iter().map(|f| 2.0 * std::f64::consts::PI * f).collect();
        FreqGrid {
            method: FreqMethod::Linear,
            hz,
            log,
            curves,
            trap,
            w,
        }
    }
}

/// The frequency metrics of one grid point (docs/outputs.md, "Frequency-domain metrics").
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FreqMetrics {
    /// Per output: largest gain over the band, its frequency (Hz), RMS gain over the band.
    pub peak: [f64; 4],
    pub peak_freq: [f64; 4],
    pub band_rms: [f64; 4],
    /// Natural frequencies (Hz) and damping ratios, sorted by frequency (linear job).
    pub modal_freq: Vec<f64>,
    pub modal_damping: Vec<f64>,
    /// Frequencies of the grid without an attracting period-1 orbit (periodic job).
    pub non_periodic: Option<u64>,
}

/// Gains and phases (rad) on the grid, per output; the periodic job adds the half
/// peak-to-peak gains and whether each frequency's motion is a period-1 orbit.
#[derive(Clone, Debug, Default)]
pub struct Curves {
    pub gain: [Vec<f64>; 4],
    pub phase: [Vec<f64>; 4],
    pub p2p: Option<[Vec<f64>; 4]>,
    pub periodic: Option<Vec<bool>>,
}

#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum FreqError {
    #[error(transparent)]
    Physics(#[from] PhysicsError),
    #[error("the dynamic stiffness is singular at {0} Hz")]
    Singular(f64),
    #[error("no eigenvalues for the modal table")]
    Eigen,
    #[error("undamped mode at {0:.6} Hz inside the band: the gains are unbounded there")]
    Undamped(f64),
}

/// The spectrum of a point's passive state matrix (damper value `c`) and, unless the matrix
/// is (nearly) defective, its transfer functions from road displacement in pole–residue
/// form: eigenvalues by the small solver, residues from left and right eigenvectors, both
/// of the balanced matrix D⁻¹AD (input D⁻¹g, output rows c D); where the small solver
/// fails, faer's eigendecomposition through the modal form.
pub(crate) fn point_poles(
    layout: &Layout,
    values: &Values,
    c: f64,
) -> Result<(Vec<c64>, Option<PoleResidue>), FreqError> {
    let ss = &StateSpace::of_point(layout, values, c)?;
    let n = ss.a.nrows();
    let kt = layout.tyre_stiffness(values);
    let mut flat: Vec<f64> = row_major(ss.a.as_ref());
    let d = balance(&mut flat, n);
    Ok(match balanced_eigenvalues(&flat, n) {
        Some(lam) => {
            let (mut rows, direct) = PoleResidue::outputs(ss, kt);
            for row in &mut rows {
                row.iter_mut().zip(&d).for_each(|(x, s)| *x *= s);
            }
            let g: Vec<f64> = ss.g.iter().zip(&d).map(|(x, s)| x / s).collect();
            let pr = PoleResidue::from_eigenvalues(&flat, n, &lam, &g, &rows, direct);
            (lam, pr)
        }
        None => match Modal::new(ss.a.clone(), ss.g.clone(), vec![0.0; n]) {
            Ok(m) => (m.lam.clone(), Some(PoleResidue::of_state_space(&m, ss, kt))),
            Err(ModalError::Defective { lam, .. }) => (lam, None),
            Err(ModalError::Eigen) => return Err(FreqError::Eigen),
        },
    })
}

/// Per-worker buffers of the frequency job, reused from point to point.
#[derive(Default)]
pub struct FreqScratch {
    /// Squared gains over the grid.
    sq: [Vec<f64>; 4],
    phase: [Vec<f64>; 4],
}

/// Computes the frequency metrics of one point, and the curves if `curves`.
pub fn frequency_response(
    layout: &Layout,
    values: &Values,
    grid: &FreqGrid,
    curves: bool,
    scratch: &mut FreqScratch,
) -> Result<(FreqMetrics, Option<Curves>), FreqError> {
    let c = values[Param::C.index()];
    let (lam, poles) = point_poles(layout, values, c)?;
    let (modal_freq, modal_damping) = modal_rows(&lam);
    // An undamped mode inside the band makes the peaks infinite: a status, not a number.
    let (lo, hi) = (grid.hz[0], grid.hz[grid.hz.len() - 1]);
    for (f, z) in modal_freq.iter().zip(&modal_damping) {
        if *z <= UNDAMPED && *f >= lo && *f <= hi {
            return Err(FreqError::Undamped(*f));
        }
    }
    let ev = match poles {
        Some(p) => Evaluator::Poles(p),
        None => Evaluator::Direct(Frf::new(layout, values)),
    };
    let hz = &grid.hz;
    let FreqScratch { sq, phase } = scratch;
    match &ev {
        Evaluator::Poles(p) => {
            p.on_grid(&grid.w, sq, curves.then_some(phase));
        }
        Evaluator::Direct(frf) => {
            let mut a = vec![c64::new(0.0, 0.0); frf.nodes() * frf.nodes()];
            let mut x = vec![c64::new(0.0, 0.0); frf.nodes()];
            sq.iter_mut().chain(phase.iter_mut()).for_each(Vec::clear);
            for &f in hz {
                let h = frf
                    .response(f, &mut a, &mut x)
                    .ok_or(FreqError::Singular(f))?;
                for o in 0..4 {
                    sq[o].push(h[o].norm_sqr());
                    if curves {
                        phase[o].push(h[o].arg());
                    }
                }
            }
        }
    }
    let mut m = FreqMetrics::default();
    for (o, ((fp, vp), band)) in peaks(&ev, grid, sq).into_iter().enumerate() {
        m.peak[o] = vp.sqrt();
        m.peak_freq[o] = fp;
        m.band_rms[o] = band.sqrt();
    }
    m.modal_freq = modal_freq;
    m.modal_damping = modal_damping;
    let curves = curves.then(|| Curves {
        gain: sq.clone().map(|g| g.into_iter().map(f64::sqrt).collect()),
        phase: phase.clone(),
        p2p: None,
        periodic: None,
    });
    Ok((m, curves))
}

/// Per output: the peak (frequency, squared gain) and the band's mean squared gain, from the
/// squared gains on the grid. On x86-64 compiled a second time for AVX2 and picked at run
/// time, as the grid loop is (lane-wise IEEE operations: the same bits).
fn peaks(ev: &Evaluator, grid: &FreqGrid, sq: &[Vec<f64>; 4]) -> [((f64, f64), f64); 4] {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the processor reports AVX2.
            return unsafe { peaks_avx2(ev, grid, sq) };
        }
    }
    std::array::from_fn(|o| output_peak(ev, grid, sq, o))
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn peaks_avx2(
    ev: &Evaluator,
    grid: &FreqGrid,
    sq: &[Vec<f64>; 4],
) -> [((f64, f64), f64); 4] {
    std::array::from_fn(|o| output_peak(ev, grid, sq, o))
}

/// Output `o`'s peak and band sum. Peaks are searched on the squared gains (the same maxima)
/// and rooted once. Local maxima are refined highest first; one whose cell provably stays
/// below the best refined value so far (grid value plus a slope bound times the distance to
/// the nearest grid point) cannot hold the peak and is skipped.
#[inline(always)]
fn output_peak(ev: &Evaluator, grid: &FreqGrid, sq: &[Vec<f64>; 4], o: usize) -> ((f64, f64), f64) {
    let (hz, w) = (&grid.hz, &grid.w);
    let g = &sq[o];
    let mut at = |f: f64| -> f64 { ev.gain_sq(f, o) };
    let last = g.len() - 1;
    let mut best = (hz[0], g[0]);
    let (mut cands, band) = scan(g, &grid.trap);
    cands.sort_by(|&i, &j| g[j].total_cmp(&g[i]).then(i.cmp(&j)));
    for (rank, i) in cands.into_iter().enumerate() {
        let (il, ir) = (i.saturating_sub(1), (i + 1).min(last));
        if rank > 0 {
            if let Evaluator::Poles(p) = ev {
                let (lo, hi) = (w[il], w[ir]);
                let h = 0.5 * (w[i] - w[il]).max(w[ir] - w[i]);
                let row = [0, 0, 1, 2][o];
                let src = if o == 1 { &sq[0] } else { g };
                let top = src[il].max(src[i]).max(src[ir]).sqrt();
                let mut sup = top + p.slope_bound(row, lo, hi) * h;
                if o == 1 {
                    sup *= hi * hi;
                }
                if sup * sup * (1.0 + 1e-9) < best.1 {
                    continue;
                }
            }
        }
        let (fp, vp) = if i == 0 || i == last {
            // A band edge above its neighbour is the maximum unless a hump hides
            // inside the edge cell: look at its middle, refine only if it is higher.
            let (lo, hi) = if i == 0 { (0, 1) } else { (last - 1, last) };
            let mid = 0.5 * (hz[lo] + hz[hi]);
            let fm = at(mid);
            if fm > g[i] {
                refine_max(&mut at, (hz[lo], g[lo]), (mid, fm), (hz[hi], g[hi]))
            } else {
                (hz[i], g[i])
            }
        } else {
            refine_max(
                &mut at,
                (hz[i - 1], g[i - 1]),
                (hz[i], g[i]),
                (hz[i + 1], g[i + 1]),
            )
        };
        if vp > best.1 || (vp == best.1 && fp < best.0) {
            best = (fp, vp);
        }
    }
    (best, band)
}

/// Natural frequencies and damping ratios of the passive state matrix, sorted by frequency.
/// An oscillatory pair λ = −ζω_n ± iω_n√(1−ζ²) gives ω_n/2π (the undamped natural frequency,
/// Hz) and ζ = −Re λ/|λ|, once. A real eigenvalue λ = −a (a first-order node, or half of an
/// overdamped pair) gives its corner frequency a/2π and damping 1 by convention.
fn modal_rows(lam: &[c64]) -> (Vec<f64>, Vec<f64>) {
    // |λ| by the plain root of the squares where it only sets a threshold (hypot, which
    // guards an overflow no state matrix here reaches, costs several times as much).
    let scale = lam.iter().map(|l| l.norm_sqr().sqrt()).fold(1.0, f64::max);
    let mut rows: Vec<(f64, f64)> = vec![];
    for l in lam {
        let w = l.norm();
        if l.im.abs() > OSCILLATORY * scale {
            if l.im > 0.0 {
                rows.push((w / (2.0 * std::f64::consts::PI), 0.0 - l.re / w));
            }
        } else {
            rows.push((w / (2.0 * std::f64::consts::PI), 1.0));
        }
    }
    rows.sort_by(|p, q| p.0.total_cmp(&q.0));
    rows.into_iter().unzip()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::PointModel;
    use faer::linalg::solvers::Solve;
    use faer::Mat;

    #[test]
    fn pole_residue_form_matches_the_direct_solve() {
        // The last point is heavily damped: its travel gain at 0.05 Hz (8e-4) is a small sum
        // of large residues, which the eigenvalues of the unbalanced matrix put 1.8e-8 off.
        for (layout, b, k2, c) in [
            ("shen-isd", 220.0, 1e4, 944.0),
            ("shen-isd", 0.0, 1e4, 944.0),
            ("conventional", 0.0, 1e4, 944.0),
            ("shen-isd", 232.38095238095238, 12451.970847350329, 3000.0),
        ] {
            let layout = Layout::preset(layout).unwrap();
            let mut v = crate::model::default_values();
            v[Param::B.index()] = b;
            v[Param::K2.index()] = k2;
            v[Param::C.index()] = c;
            let pm = PointModel::new(&layout, &v, &[v[Param::C.index()]]).unwrap();
            let ss = &pm.modes[0];
            let n = ss.a.nrows();
            let modal = Modal::new(ss.a.clone(), ss.g.clone(), vec![0.0; n]).unwrap();
            let kt = layout.tyre_stiffness(&v);
            let pr = PoleResidue::of_state_space(&modal, ss, kt);
            // The production path: residues from left and right eigenvectors.
            let (_, fast) = point_poles(&layout, &v, v[Param::C.index()]).unwrap();
            let fast = fast.unwrap();
            let frf = Frf::new(&layout, &v);
            let mut a = vec![c64::new(0.0, 0.0); frf.nodes() * frf.nodes()];
            let mut x = vec![c64::new(0.0, 0.0); frf.nodes()];
            let hz: Vec<f64> = (0..400).map(|k| 0.05 * 1.02f64.powi(k)).collect();
            let w: Vec<f64> = hz.iter().map(|f| 2.0 * std::f64::consts::PI * f).collect();
            let mut sq: [Vec<f64>; 4] = Default::default();
            pr.on_grid(&w, &mut sq, None);
            for (k, &f) in hz.iter().enumerate() {
                let want = frf.response(f, &mut a, &mut x).unwrap().map(|z| z.norm());
                for o in 0..4 {
                    let tol = 1e-9 * want[o].max(1e-300);
                    let grid = sq[o][k].sqrt();
                    assert!(
                        (grid - want[o]).abs() <= tol,
                        "{o} at {f} Hz: {grid} vs {}",
                        want[o]
                    );
                    // The grid and the one-gain evaluation used by the refinement are one
                    // formula in one order: the refined peaks agree with the grid to the bit.
                    assert_eq!(
                        pr.gain_sq(w[k], o).to_bits(),
                        sq[o][k].to_bits(),
                        "{o} at {f} Hz"
                    );
                    let g = fast.gain_sq(w[k], o).sqrt();
                    assert!(
                        (g - want[o]).abs() <= tol,
                        "{o} at {f} Hz: {g} vs {}",
                        want[o]
                    );
                }
            }
            // The vector-unit builds of the grid loop against the portable one, bit for bit.
            let mut portable: [Vec<f64>; 4] = Default::default();
            let mut ph: [Vec<f64>; 4] = Default::default();
            let mut ph_portable: [Vec<f64>; 4] = Default::default();
            pr.on_grid_portable(&w, &mut portable, Some(&mut ph_portable));
            pr.on_grid(&w, &mut sq, Some(&mut ph));
            let bits = |v: &[Vec<f64>; 4]| -> Vec<u64> {
                v.iter().flatten().map(|x| x.to_bits()).collect()
            };
            assert_eq!(bits(&sq), bits(&portable));
            assert_eq!(bits(&ph), bits(&ph_portable));
        }
    }

    #[test]
    fn a_sharp_peak_is_refined_to_its_top() {
        // b = 20 kg, k2 = 89 kN/m, c = 944 Ns/m (paper-b-k2-frf): a body mode with ζ =
        // 4.3e-5, whose squared gain 1e-10 of the frequency off its top is (1e-10/ζ)² = 5e-12
        // lower. Engine 0.17.0 stopped on the vertex's distance to b and left the body
        // displacement's squared gain 1.4e-12 short (this test fails there). Against
        // a two-stage scan of the same evaluator (steps of 1e-10, then 1e-13 of the
        // frequency), to rounding.
        let layout = Layout::preset("shen-isd").unwrap();
        let mut v = crate::model::default_values();
        v[Param::B.index()] = 20.0;
        v[Param::K2.index()] = 89125.09381337445;
        v[Param::C.index()] = 944.0;
        let grid = FreqGrid::new(0.1, 30.0, 1000, true, false);
        let (m, _) =
            frequency_response(&layout, &v, &grid, false, &mut Default::default()).unwrap();
        let p = point_poles(&layout, &v, 944.0).unwrap().1.unwrap();
        let tau = 2.0 * std::f64::consts::PI;
        for o in 0..4 {
            let scan = |f0: f64, step: f64| -> (f64, f64) {
                (-1000..=1000)
                    .map(|k| f0 * (1.0 + k as f64 * step))
                    .map(|f| (f, p.gain_sq(tau * f, o)))
                    .fold((f0, 0.0), |best, x| if x.1 > best.1 { x } else { best })
            };
            let (f1, _) = scan(m.peak_freq[o], 1e-10);
            let (_, top) = scan(f1, 1e-13);
            let got = m.peak[o] * m.peak[o];
            assert!(got >= top * (1.0 - 1e-15), "output {o}: {got} below {top}");
        }
    }

    #[test]
    fn both_builds_of_the_peak_search_give_the_same_bits() {
        let layout = Layout::preset("shen-isd").unwrap();
        let grid = FreqGrid::new(0.1, 30.0, 300, true, false);
        for (b, c) in [(220.0, 944.0), (20.0, 800.0), (800.0, 150.0)] {
            let mut v = crate::model::default_values();
            v[Param::B.index()] = b;
            v[Param::C.index()] = c;
            let ev = Evaluator::Poles(point_poles(&layout, &v, c).unwrap().1.unwrap());
            let mut sq: [Vec<f64>; 4] = Default::default();
            if let Evaluator::Poles(p) = &ev {
                p.on_grid(&grid.w, &mut sq, None);
            }
            let portable: [((f64, f64), f64); 4] =
                std::array::from_fn(|o| output_peak(&ev, &grid, &sq, o));
            let bits = |r: &[((f64, f64), f64); 4]| -> Vec<u64> {
                r.iter()
                    .flat_map(|((f, g), band)| [f.to_bits(), g.to_bits(), band.to_bits()])
                    .collect()
            };
            assert_eq!(
                bits(&peaks(&ev, &grid, &sq)),
                bits(&portable),
                "b = {b}, c = {c}"
            );
        }
    }

    #[test]
    fn slope_bound_bounds_the_sampled_slope() {
        // |d|H|/dω| ≤ |dH/dω| ≤ the bound, on cells across the band, for each output row.
        for (layout, b, c) in [
            ("shen-isd", 220.0, 944.0),
            ("shen-isd", 800.0, 150.0),
            ("conventional", 0.0, 944.0),
        ] {
            let layout = Layout::preset(layout).unwrap();
            let mut v = crate::model::default_values();
            v[Param::B.index()] = b;
            v[Param::C.index()] = c;
            let pm = PointModel::new(&layout, &v, &[c]).unwrap();
            let ss = &pm.modes[0];
            let n = ss.a.nrows();
            let modal = Modal::new(ss.a.clone(), ss.g.clone(), vec![0.0; n]).unwrap();
            let pr = PoleResidue::of_state_space(&modal, ss, layout.tyre_stiffness(&v));
            for k in 0..60 {
                let lo = 0.5 * 1.1f64.powi(k);
                let hi = lo * 1.02;
                for r in 0..3 {
                    let bound = pr.slope_bound(r, lo, hi);
                    let o = [0, 2, 3][r];
                    let mut worst: f64 = 0.0;
                    for j in 0..200 {
                        let (x0, x1) = (
                            lo + (hi - lo) * j as f64 / 200.0,
                            lo + (hi - lo) * (j + 1) as f64 / 200.0,
                        );
                        let (g0, g1) = (pr.gain_sq(x0, o).sqrt(), pr.gain_sq(x1, o).sqrt());
                        worst = worst.max((g1 - g0).abs() / (x1 - x0));
                    }
                    assert!(
                        worst <= bound,
                        "row {r} on [{lo}, {hi}]: slope {worst} above {bound}"
                    );
                }
            }
        }
    }

    #[test]
    fn local_maxima_and_band_sums_match_the_plain_loops() {
        let g: Vec<f64> = (0..203)
            .map(|i| ((i as f64) * 0.37).sin() + if i % 17 == 0 { 0.5 } else { 0.0 })
            .collect();
        let mut flat = g.clone();
        flat[40..60].fill(1.0);
        for g in [
            g.clone(),
            flat,
            g[..9].to_vec(),
            g[..2].to_vec(),
            vec![3.0, 3.0],
        ] {
            let n = g.len();
            let want: Vec<usize> = (0..n)
                .filter(|&i| (i == 0 || g[i] >= g[i - 1]) && (i + 1 == n || g[i] >= g[i + 1]))
                .collect();
            assert_eq!(local_maxima(&g), want);
            let t: Vec<f64> = (0..n).map(|i| 1.0 / (1.0 + i as f64)).collect();
            let plain: f64 = g.iter().zip(&t).map(|(x, w)| x * w).sum();
            let fast = weighted_sum(&g, &t);
            // The vector-unit build of both against the portable one, bit for bit.
            let (cands, band) = scan(&g, &t);
            assert_eq!(cands, want);
            assert_eq!(band.to_bits(), fast.to_bits());
            assert!((fast - plain).abs() <= 1e-14 * plain, "{fast} vs {plain}");
        }
    }

    #[test]
    fn small_solve_matches_faer_lu() {
        let n = 3;
        let a = Mat::from_fn(n, n, |i, j| {
            c64::new(
                (i * 3 + j) as f64 - 4.0,
                if i == j { 0.7 } else { 0.1 * j as f64 },
            )
        });
        let b = Mat::from_fn(n, 1, |i, _| c64::new(1.0 + i as f64, -0.5));
        let want = a.partial_piv_lu().solve(&b);
        let mut af: Vec<c64> = row_major(a.as_ref());
        let mut x: Vec<c64> = (0..n).map(|i| b[(i, 0)]).collect();
        assert!(small_solve(&mut af, &mut x, n));
        for i in 0..n {
            assert!((x[i] - want[(i, 0)]).norm() < 1e-13, "{i}");
        }
    }

    #[test]
    fn parabolic_refinement_finds_a_maximum_to_rounding() {
        // The value is exact; the location of a flat maximum only to ~√ε relative.
        for (a, b, c) in [(2.0, 2.25, 2.6), (2.29, 2.6, 3.0), (1.0, 2.31, 2.32)] {
            let mut f = |x: f64| 1.0 / (1.0 + 40.0 * (x - 2.3).powi(2));
            let (fa, fb, fc) = (f(a), f(b), f(c));
            let (x, v) = refine_max(&mut f, (a, fa), (b, fb), (c, fc));
            assert!((x - 2.3).abs() < 1e-7 && (v - 1.0).abs() < 1e-15, "{x} {v}");
        }
    }
}
