//! The numerics against faer and closed forms.

// Small dense kernels: explicit indices read closer to the formulas.
#![allow(clippy::needless_range_loop)]

use faer::{c64, Mat};

use super::dense::*;
use super::eigen::*;
use super::modal::*;
use super::roots::*;
use super::taylor::*;
use faer::linalg::solvers::DenseSolveCore;

/// [`super::dense::expm`] on a faer matrix (t = 1): checked below against the modal form,
/// faer's eigendecomposition and a Jordan block, then the reference for the Taylor cells.
fn expm(a: &Mat<f64>) -> Mat<f64> {
    let n = a.nrows();
    let flat: Vec<f64> = (0..n * n).map(|k| a[(k / n, k % n)]).collect();
    let e = super::dense::expm(&flat, n, 1.0);
    Mat::from_fn(n, n, |i, j| e[i * n + j])
}

#[test]
fn expm_matches_faer_eigendecomposition() {
    // A damped 4-state network with a fast and a slow pair, over a long time (squarings).
    let a = Mat::from_fn(4, 4, |i, j| {
        [
            [0.0, 0.0, 1.0, 0.0],
            [0.0, 0.0, 0.0, 1.0],
            [-120.0, 120.0, -2.7, 2.7],
            [840.0, -4840.0, 18.9, -18.9],
        ][i][j]
    });
    let t = 0.37;
    let eig = a.eigen().unwrap();
    let (v, lam) = (eig.U(), eig.S());
    let vinv = v.partial_piv_lu().inverse();
    let e = expm(&(&a * t));
    // Both sides round at the size of the largest entry times the squarings (2¹² here) or
    // the eigenvectors' condition: 1e-11 of it.
    let size = (0..16).map(|q| e[(q / 4, q % 4)].abs()).fold(0.0, f64::max);
    for i in 0..4 {
        for j in 0..4 {
            let mut want = c64::new(0.0, 0.0);
            for k in 0..4 {
                let l = lam[k] * t;
                want += v[(i, k)]
                    * c64::new(l.re.exp() * l.im.cos(), l.re.exp() * l.im.sin())
                    * vinv[(k, j)];
            }
            assert!(
                (e[(i, j)] - want.re).abs() < 1e-11 * size,
                "({i}, {j}): {} vs {}",
                e[(i, j)],
                want.re
            );
        }
    }
}

#[test]
fn expm_matches_the_modal_form_and_a_jordan_block() {
    let a = Mat::from_fn(3, 3, |i, j| {
        [[0.0, 1.0, 0.0], [-49.0, -1.4, 0.3], [2.0, 0.0, -5.0]][i][j]
    });
    let m = Modal::new(a.clone(), vec![0.0; 3], vec![0.0; 3]).unwrap();
    let x0 = [0.3, -0.2, 0.1];
    let alpha = m.coords(&x0);
    let mut want = [0.0; 3];
    m.state(&alpha, 0.7, &mut want);
    let e = expm(&(&a * 0.7));
    for i in 0..3 {
        let got: f64 = (0..3).map(|j| e[(i, j)] * x0[j]).sum();
        assert!((got - want[i]).abs() < 1e-13, "{got} vs {}", want[i]);
    }
    // Nilpotent: exp([[0,1],[0,0]] t) = [[1,t],[0,1]]
    let j = Mat::from_fn(2, 2, |i, k| if i == 0 && k == 1 { 2.5 } else { 0.0 });
    let e = expm(&j);
    assert_eq!(
        (e[(0, 0)], e[(0, 1)], e[(1, 0)], e[(1, 1)]),
        (1.0, 2.5, 0.0, 1.0)
    );
}

#[test]
fn taylor_track_matches_closed_forms_across_cells() {
    // Oscillator with a constant force, augmented: x'' + 2ζω x' + ω² x = ω².
    let (w, z) = (70.0f64, 0.05f64);
    let aug = [0.0, 1.0, 0.0, -w * w, -2.0 * z * w, w * w, 0.0, 0.0, 0.0];
    let h = taylor_cell(0.02, w);
    assert!(h * w <= 1.0 + 1e-15);
    let mut tr = TaylorTrack::new(&aug, 3, h, &[0.0, 0.0, 1.0]);
    let wd = w * (1.0 - z * z).sqrt();
    let exact = |t: f64| 1.0 - (-z * w * t).exp() * ((wd * t).cos() + z * w / wd * (wd * t).sin());
    let rate = |t: f64| (-z * w * t).exp() * (w * w / wd) * (wd * t).sin();
    for &t in &[0.0, 0.003, 0.0141, 0.25, 0.731, 1.9] {
        let mut x = [0.0; 3];
        tr.state(t, &mut x);
        assert!(
            (x[0] - exact(t)).abs() < 1e-13,
            "t={t}: {} vs {}",
            x[0],
            exact(t)
        );
        assert!((x[1] - rate(t)).abs() < 1e-11 * w, "t={t}");
        // Output of order 1 (velocity) with its derivative (acceleration = −ω²x − 2ζωv + ω²).
        let (v, acc) = tr.output(&[1.0, 0.0, 0.0], 1, t);
        assert!((v - rate(t)).abs() < 1e-11 * w);
        let want_acc = -w * w * exact(t) - 2.0 * z * w * rate(t) + w * w;
        assert!((acc - want_acc).abs() < 1e-9 * w * w, "{acc} vs {want_acc}");
    }
    // A Jordan chain with a constant input: q' = v, v' = 1 → q = t²/2, ∫₀ᴸ q² = L⁵/20.
    let aug = [0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0];
    let mut tr = TaylorTrack::new(&aug, 3, 0.01, &[0.0, 0.0, 1.0]);
    let l = 0.537;
    let got = tr.square_integral(&[1.0, 0.0, 0.0], 0, l);
    let want = l.powi(5) / 20.0;
    assert!((got - want).abs() < 1e-14 * want, "{got} vs {want}");
    let (q, v) = tr.output(&[1.0, 0.0, 0.0], 0, l);
    assert!((q - l * l / 2.0).abs() < 1e-15 && (v - l).abs() < 1e-15);
    // Agrees with the matrix exponential on a non-normal, non-symmetric system.
    let a = Mat::from_fn(4, 4, |i, j| {
        [
            [0.0, 1.0, 0.0, 0.3],
            [-4000.0, -30.0, 800.0, 0.0],
            [0.0, 0.0, -60.0, 1.0],
            [0.0, 0.0, 0.0, 0.0],
        ][i][j]
    });
    let flat: Vec<f64> = (0..16).map(|k| a[(k / 4, k % 4)]).collect();
    let rho = 70.0;
    let mut tr = TaylorTrack::new(&flat, 4, taylor_cell(0.01, rho), &[0.01, -0.2, 0.05, 1.0]);
    let t = 0.4321;
    let e = expm(&(&a * t));
    let mut x = [0.0; 4];
    tr.state(t, &mut x);
    for i in 0..4 {
        let want: f64 = (0..4).map(|j| e[(i, j)] * [0.01, -0.2, 0.05, 1.0][j]).sum();
        assert!(
            (x[i] - want).abs() < 1e-12 * (1.0 + want.abs()),
            "{i}: {} vs {want}",
            x[i]
        );
    }
}

/// A long Taylor track keeps a window of cells, not all of them: far down the track and back
/// at its start it gives the bits a fresh track gives.
#[test]
fn a_long_taylor_track_keeps_a_window_and_its_bits() {
    let flat = [
        0.0, 1.0, 0.0, 0.3, -4000.0, -30.0, 800.0, 0.0, 0.0, 0.0, -60.0, 1.0, 0.0, 0.0, 0.0, 0.0,
    ];
    let x0 = [0.01, -0.2, 0.05, 1.0];
    let h = taylor_cell(0.01, 70.0);
    let at = |tr: &mut TaylorTrack, tau: f64| {
        let mut x = [0.0; 4];
        tr.state(tau, &mut x);
        x
    };
    let mut long = TaylorTrack::new(&flat, 4, h, &x0);
    let far = at(&mut long, 20_000.0 * h);
    assert!(long.cells_kept() <= 64, "{} cells kept", long.cells_kept());
    let back = at(&mut long, 3.5 * h);
    let mut fresh = TaylorTrack::new(&flat, 4, h, &x0);
    assert_eq!(back, at(&mut fresh, 3.5 * h));
    assert_eq!(far, at(&mut fresh, 20_000.0 * h));
}

#[test]
fn small_eigensolver_matches_faer() {
    let cases: Vec<(usize, Vec<f64>)> = vec![
        (2, vec![0.0, 1.0, -49.0, -1.4]),
        (3, vec![0.0, 1.0, 0.0, -49.0, -1.4, 0.3, 2.0, 0.0, -5.0]),
        (
            4,
            vec![
                0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, -4000.0, 800.0, -30.0, 20.0, 120.0,
                -5000.0, 3.0, -60.0,
            ],
        ),
        (
            5,
            (0..25)
                .map(|q| ((q * 37 % 17) as f64 - 8.0) * if q % 6 == 0 { 3.0 } else { 1.0 })
                .collect(),
        ),
        // Above the stack size: the work buffers come from the heap.
        (
            10,
            (0..100)
                .map(|q| ((q * 37 % 17) as f64 - 8.0) * if q % 11 == 0 { 3.0 } else { 1.0 })
                .collect(),
        ),
    ];
    for (n, a) in cases {
        let m = Mat::from_fn(n, n, |i, j| a[i * n + j]);
        let mut want = m.eigenvalues().unwrap();
        let (mut got, v) = small_eigen(&a, n).unwrap();
        let key = |z: &c64| (z.re, z.im);
        want.sort_by(|x, y| key(x).partial_cmp(&key(y)).unwrap());
        let mut sorted = got.clone();
        sorted.sort_by(|x, y| key(x).partial_cmp(&key(y)).unwrap());
        let scale = a.iter().fold(1.0f64, |s, x| s.max(x.abs()));
        for (g, w) in sorted.iter().zip(&want) {
            assert!((g - w).norm() < 1e-11 * scale, "n={n}: {g} vs {w}");
        }
        // A v = λ v for every column.
        for (j, l) in got.iter_mut().enumerate() {
            for i in 0..n {
                let av: c64 = (0..n).map(|k| v[k * n + j] * a[i * n + k]).sum();
                assert!(
                    (av - *l * v[i * n + j]).norm() < 1e-10 * scale,
                    "n={n} col {j}"
                );
            }
        }
    }
}

#[test]
fn balancing_is_an_exact_similarity_that_evens_rows_and_columns() {
    // A state matrix of the shape a quarter car has: unit rows over stiffness rows.
    let n = 4;
    let a = vec![
        0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, -4000.0, 800.0, -30.0, 20.0, 120.0, -5000.0, 3.0,
        -60.0,
    ];
    let mut b = a.clone();
    let d = balance(&mut b, n);
    for i in 0..n {
        assert_eq!(d[i], 2f64.powi(d[i].log2().round() as i32), "powers of two");
        for j in 0..n {
            // D⁻¹ A D, to the bit: the scalings are powers of two.
            assert_eq!(b[i * n + j], a[i * n + j] / d[i] * d[j], "({i}, {j})");
        }
    }
    let off = |m: &[f64], i: usize| -> (f64, f64) {
        let col = (0..n).filter(|&j| j != i).map(|j| m[j * n + i].abs()).sum();
        let row = (0..n).filter(|&j| j != i).map(|j| m[i * n + j].abs()).sum();
        (col, row)
    };
    for i in 0..n {
        let (c, r) = off(&b, i);
        assert!(c <= 4.0 * r && r <= 4.0 * c, "row {i}: column {c}, row {r}");
    }
    let norm = |m: &[f64]| m.iter().map(|x| x.abs()).sum::<f64>();
    assert!(norm(&b) < 0.1 * norm(&a), "{} vs {}", norm(&b), norm(&a));
    // A balanced matrix stays as it is.
    let mut again = b.clone();
    assert!(balance(&mut again, n).iter().all(|&s| s == 1.0));
    assert_eq!(again, b);
}

#[test]
fn lu_factor_and_both_solves_match_faer_with_row_swaps() {
    use faer::linalg::solvers::Solve;
    // Entries whose column maxima sit in different rows force a swap at every step;
    // two right-hand sides on one factorisation, as inverse iteration uses them.
    let n = 7;
    let a = Mat::from_fn(n, n, |i, j| {
        c64::new(
            ((i * 5 + j * 3) % 11) as f64 - 5.0 + if i == (j + 3) % n { 9.0 } else { 0.0 },
            0.1 * ((i + 2 * j) % 5) as f64,
        )
    });
    let mut lu: Vec<c64> = row_major(a.as_ref());
    let mut piv = [0usize; 7];
    assert!(lu_factor(&mut lu, &mut piv, n));
    assert!(piv.iter().enumerate().filter(|(c, p)| c != *p).count() >= 3);
    for rhs in 0..2 {
        let b = Mat::from_fn(n, 1, |i, _| {
            c64::new(1.0 + (i * rhs) as f64, -0.5 * i as f64)
        });
        let want = a.partial_piv_lu().solve(&b);
        let mut x: Vec<c64> = (0..n).map(|i| b[(i, 0)]).collect();
        lu_solve(&lu, &piv, &mut x, n);
        for i in 0..n {
            assert!((x[i] - want[(i, 0)]).norm() < 1e-12 * want[(i, 0)].norm().max(1.0));
        }
        // The transposed system on the same factors (left eigenvectors use it).
        let want = a.transpose().to_owned().partial_piv_lu().solve(&b);
        let mut y: Vec<c64> = (0..n).map(|i| b[(i, 0)]).collect();
        lu_solve_transposed(&lu, &piv, &mut y, n);
        for i in 0..n {
            assert!((y[i] - want[(i, 0)]).norm() < 1e-12 * want[(i, 0)].norm().max(1.0));
        }
    }
}

/// The seed's ISD state matrix (row-major), its size and its largest entry: the state
/// (z_s, z_u, z_b, z_s', z_u', z_b') at the seed's values with c = 944 Ns/m, as the model's
/// reduction builds it (written out here, so that the kernels' tests stand on no layer above
/// them; `model`'s own tests check the reduction).
fn seed_state_matrix() -> (Vec<f64>, usize, f64) {
    #[rustfmt::skip]
    let ar: Vec<f64> = vec![
        0.0, 0.0, 0.0, 1.0, 0.0, 0.0,
        0.0, 0.0, 0.0, 0.0, 1.0, 0.0,
        0.0, 0.0, 0.0, 0.0, 0.0, 1.0,
        -148.57142857142858, 120.0, 28.571428571428573, -2.697142857142857, 0.0, 2.697142857142857,
        1040.0000000000005, -4840.000000000003, -200.00000000000009, 18.880000000000006, 0.0, -18.880000000000006,
        1085.454545454546, -4840.000000000002, -245.4545454545455, 23.170909090909095, 0.0, -23.170909090909095,
    ];
    let scale = ar.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    (ar, 6, scale)
}

#[test]
fn left_and_right_eigenvectors_satisfy_their_equations() {
    // Left eigenvectors of a real matrix (the seed's ISD state matrix: three pairs):
    // wᵀ A = λ wᵀ to rounding.
    let (ar, n, scale) = seed_state_matrix();
    for l in small_eigenvalues(&ar, n).unwrap() {
        let (mut v, mut w) = (vec![c64::ZERO; n], vec![c64::ZERO; n]);
        assert!(eigenvectors(&ar, n, l, scale, &mut v, Some(&mut w)));
        for j in 0..n {
            let wa: c64 = (0..n).map(|i| w[i] * ar[i * n + j]).sum();
            let av: c64 = (0..n).map(|k| v[k] * ar[j * n + k]).sum();
            assert!((wa - l * w[j]).norm() < 1e-12 * scale, "left {l}");
            assert!((av - l * v[j]).norm() < 1e-12 * scale, "right {l}");
        }
    }
}

#[test]
fn vector_unit_builds_of_the_eigensolver_give_the_same_bits() {
    // The eigenvalues and eigenvectors run on the AVX2 build where the processor has it:
    // lane-wise IEEE operations only, so the same bits as the portable build.
    let (ar, n, scale) = seed_state_matrix();
    let (mut v0, mut w0) = (vec![c64::ZERO; n], vec![c64::ZERO; n]);
    let lam0 = super::eigen::portable(&ar, n, &mut v0, &mut w0).unwrap();
    let lam = super::eigen::balanced_eigenvalues(&ar, n).unwrap();
    let (mut v1, mut w1) = (vec![c64::ZERO; n], vec![c64::ZERO; n]);
    assert!(eigenvectors(&ar, n, lam[0], scale, &mut v1, Some(&mut w1)));
    let bits = |z: &[c64]| -> Vec<u64> {
        z.iter()
            .flat_map(|c| [c.re.to_bits(), c.im.to_bits()])
            .collect()
    };
    assert_eq!(bits(&lam0), bits(&lam));
    assert_eq!(bits(&v0), bits(&v1));
    assert_eq!(bits(&w0), bits(&w1));
}

#[test]
fn small_inverse_matches_faer_lu() {
    let n = 7;
    let a = Mat::from_fn(n, n, |i, j| {
        ((i * 7 + j * 3) % 11) as f64 - 5.0 + if i == j { 0.5 } else { 0.0 }
    });
    let flat: Vec<f64> = row_major(a.as_ref());
    let got = small_inverse(&flat, n).unwrap();
    let want = a.partial_piv_lu().inverse();
    for q in 0..n * n {
        let w = want[(q / n, q % n)];
        assert!(
            (got[q] - w).abs() < 1e-12 * (1.0 + w.abs()),
            "{q}: {} vs {w}",
            got[q]
        );
    }
    let ac = Mat::from_fn(n, n, |i, j| {
        c64::new(a[(i, j)], (i as f64 - j as f64) * 0.3)
    });
    let flat: Vec<c64> = row_major(ac.as_ref());
    let got = small_inverse(&flat, n).unwrap();
    let want = ac.partial_piv_lu().inverse();
    for q in 0..n * n {
        let w = want[(q / n, q % n)];
        assert!((got[q] - w).norm() < 1e-12 * (1.0 + w.norm()));
    }
    assert!(small_inverse(&[1.0, 2.0, 2.0, 4.0], 2).is_none());
    // The checked inverse at sizes on the stack and above it (its residual row on the heap).
    for n in [7, 10] {
        let a = Mat::from_fn(n, n, |i, j| {
            ((i * 7 + j * 3) % 11) as f64 - 5.0 + if i == j { 9.5 } else { 0.0 }
        });
        let flat: Vec<f64> = row_major(a.as_ref());
        let mut got = vec![0.0; n * n];
        assert!(
            super::dense::checked_inverse_into(&flat, n, &mut got),
            "n = {n}"
        );
        let want = a.partial_piv_lu().inverse();
        for q in 0..n * n {
            let w = want[(q / n, q % n)];
            assert!((got[q] - w).abs() < 1e-12 * (1.0 + w.abs()), "n = {n}, {q}");
        }
        let mut singular = flat.clone();
        singular[n..2 * n].copy_from_slice(&flat[..n]);
        assert!(
            !super::dense::checked_inverse_into(&singular, n, &mut got),
            "n = {n}"
        );
    }
}

#[test]
fn refine_root_finds_cos_zero() {
    let ends = (1f64.cos(), 2f64.cos());
    let r = refine_root(|x: f64| (x.cos(), -x.sin()), 1.0, 2.0, 1.0, ends, 0.0);
    assert!((r - std::f64::consts::FRAC_PI_2).abs() < 1e-15);
}
