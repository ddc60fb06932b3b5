//! The frequency job against closed forms, the time path and dense grids.

#[allow(unused_imports)]
use crate::util::*;

use respmap::frequency::{frequency_response, FreqGrid, Frf};
use respmap::model::PointModel;

pub(crate) fn gains_direct(layout: &Layout, v: &respmap::model::Values, hz: f64) -> [f64; 4] {
    let frf = Frf::new(layout, v);
    let n = frf.nodes();
    let mut a = vec![faer::c64::new(0.0, 0.0); n * n];
    let mut x = vec![faer::c64::new(0.0, 0.0); n];
    frf.response(hz, &mut a, &mut x).unwrap().map(|z| z.norm())
}

#[test]
fn conventional_frf_matches_the_two_dof_closed_form() {
    use faer::c64;
    let layout = Layout::preset("conventional").unwrap();
    let v = default_values();
    let (ms, mu, kt, k1, c) = (350.0, 50.0, 200e3, 42e3, 944.0);
    let grid = FreqGrid::new(0.1, 30.0, 300, true, true);
    let (_, curves) =
        frequency_response(&layout, &v, &grid, true, &mut Default::default()).unwrap();
    let curves = curves.unwrap();
    for (i, &f) in grid.hz.iter().enumerate() {
        let w = 2.0 * std::f64::consts::PI * f;
        // [[k1 + iωc − ω²ms, −(k1 + iωc)], [−(k1 + iωc), k1 + kt + iωc − ω²mu]] X = [0, kt]
        let s = c64::new(k1, w * c);
        let d00 = s - ms * w * w;
        let d11 = s + kt - mu * w * w;
        let det = d00 * d11 - s * s;
        let xs = s * kt / det;
        let xu = d00 * kt / det;
        let want = [
            xs.norm(),
            w * w * xs.norm(),
            (xs - xu).norm(),
            kt * (xu - 1.0).norm(),
        ];
        for o in 0..4 {
            let got = curves.gain[o][i];
            assert!(
                (got - want[o]).abs() <= 1e-10 * want[o],
                "output {o} at {f} Hz: {got} vs {}",
                want[o]
            );
        }
    }
}

#[test]
fn frf_static_limit_follows_the_road() {
    for layout in ["shen-isd", "conventional"] {
        let layout = Layout::preset(layout).unwrap();
        let g = gains_direct(&layout, &default_values(), 1e-4);
        assert!((g[0] - 1.0).abs() < 1e-6, "zs gain {}", g[0]);
        assert!(g[2] < 1e-6, "travel gain {}", g[2]);
        assert!(g[3] < 1e-3, "tyre gain {}", g[3]);
        let grid = FreqGrid::new(1e-4, 1e-3, 2, false, true);
        let (_, cv) = frequency_response(
            &layout,
            &default_values(),
            &grid,
            true,
            &mut Default::default(),
        )
        .unwrap();
        assert!((cv.unwrap().gain[0][0] - 1.0).abs() < 1e-6);
    }
}

#[test]
fn zero_inertance_branch_vanishes_from_the_frf() {
    let isd = Layout::preset("shen-isd").unwrap();
    let conv = Layout::preset("conventional").unwrap();
    let mut v = default_values();
    v[Param::B.index()] = 0.0;
    let mut vc = default_values();
    vc[Param::C.index()] = 0.0;
    for k in 0..200 {
        let f = 0.1 * 1.03f64.powi(k);
        let (a, b) = (gains_direct(&isd, &v, f), gains_direct(&conv, &vc, f));
        for o in 0..4 {
            assert!(
                (a[o] - b[o]).abs() <= 1e-9 * b[o].max(1e-12),
                "{o} at {f} Hz: {} vs {}",
                a[o],
                b[o]
            );
        }
    }
    // The modal path agrees where the (undamped) system has no resonance in the band.
    let grid = FreqGrid::new(0.1, 1.0, 50, true, true);
    let (_, ca) = frequency_response(&isd, &v, &grid, true, &mut Default::default()).unwrap();
    let (_, cb) = frequency_response(&conv, &vc, &grid, true, &mut Default::default()).unwrap();
    let (ca, cb) = (ca.unwrap(), cb.unwrap());
    for o in 0..4 {
        for i in 0..50 {
            assert!((ca.gain[o][i] - cb.gain[o][i]).abs() <= 1e-9 * cb.gain[o][i].max(1e-12));
        }
    }
    // Inside the band the undamped resonance is a status, not a number.
    let wide = FreqGrid::new(0.1, 30.0, 100, true, false);
    let err = frequency_response(&isd, &v, &wide, false, &mut Default::default()).unwrap_err();
    assert!(err.to_string().contains("undamped"), "{err}");
}

#[test]
fn sine_road_simulation_reaches_the_frf_amplitude() {
    // The time path's state-space model, driven by z_r = sin ωt with classical RK4 until
    // the transient has died out, against the node-level dynamic-stiffness solve.
    let layout = Layout::preset("shen-isd").unwrap();
    let v = default_values();
    let pm = PointModel::new(&layout, &v, &[v[Param::C.index()]]).unwrap();
    let ss = &pm.modes[0];
    let n = ss.a.nrows();
    let a: Vec<f64> = (0..n * n).map(|q| ss.a[(q / n, q % n)]).collect();
    let rhs = |x: &[f64], zr: f64, out: &mut [f64]| {
        for i in 0..n {
            out[i] = (0..n).map(|j| a[i * n + j] * x[j]).sum::<f64>() + ss.g[i] * zr;
        }
    };
    for f in [0.8, 1.7, 8.0] {
        let w = 2.0 * std::f64::consts::PI * f;
        let dt = 2e-4;
        let (t_end, t_meas) = (30.0, 30.0 - 2.0 / f);
        let mut x = vec![0.0; n];
        let (mut k1, mut k2, mut k3, mut k4, mut tmp) = (
            vec![0.0; n],
            vec![0.0; n],
            vec![0.0; n],
            vec![0.0; n],
            vec![0.0; n],
        );
        let mut amp: f64 = 0.0;
        let steps = (t_end / dt) as usize;
        for s in 0..steps {
            let t = s as f64 * dt;
            rhs(&x, (w * t).sin(), &mut k1);
            for i in 0..n {
                tmp[i] = x[i] + 0.5 * dt * k1[i];
            }
            rhs(&tmp, (w * (t + 0.5 * dt)).sin(), &mut k2);
            for i in 0..n {
                tmp[i] = x[i] + 0.5 * dt * k2[i];
            }
            rhs(&tmp, (w * (t + 0.5 * dt)).sin(), &mut k3);
            for i in 0..n {
                tmp[i] = x[i] + dt * k3[i];
            }
            rhs(&tmp, (w * (t + dt)).sin(), &mut k4);
            for i in 0..n {
                x[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
            }
            let tn = t + dt;
            if tn >= t_meas {
                let zs = (0..n).map(|j| ss.pos[(0, j)] * x[j]).sum::<f64>()
                    + ss.pos_u[0] * (w * tn).sin();
                amp = amp.max(zs.abs());
            }
        }
        let want = gains_direct(&layout, &v, f)[0];
        assert!(
            (amp - want).abs() < 2e-4 * want,
            "{f} Hz: simulated {amp} vs FRF {want}"
        );
    }
}

#[test]
fn refined_peaks_match_a_brute_force_dense_grid() {
    let isd = Layout::preset("shen-isd").unwrap();
    let grid = FreqGrid::new(0.1, 30.0, 1000, true, false);
    let seed = default_values();
    // Nothing on a dense global grid beats the seed's refined peaks.
    let (m, _) = frequency_response(&isd, &seed, &grid, false, &mut Default::default()).unwrap();
    for o in 0..4 {
        let global = (0..200_000)
            .map(|k| 0.1 * (300.0f64).powf(k as f64 / 199_999.0))
            .map(|f| gains_direct(&isd, &seed, f)[o])
            .fold(0.0, f64::max);
        assert!(
            global <= m.peak[o] * (1.0 + 1e-12),
            "output {o}: grid {global} beats {}",
            m.peak[o]
        );
    }
    // Around each refined peak, a two-stage dense search (2001 samples over two grid cells,
    // then 2001 over a thousandth of that around the best) comes within 1e-11 of it (the
    // direct solve it samples and the pole-residue form agree to ~1e-12). The
    // points include smooth peaks whose parabola vertex lands on a grid point while the
    // bracket is still wide, and lightly damped ones.
    let mut points = vec![("shen-isd", seed)];
    for (b, k2, c) in [
        (640.952380952381, 66895.48786914139, 944.0),
        (554.2857142857142, 71968.56730011526, 944.0),
        (876.1904761904761, 23178.181806008957, 944.0),
        (244.76190476190476, 28861.4044143009, 944.0),
        (20.0, 10e3, 944.0),
        (220.0, 10e3, 120.0),
        (1000.0, 1e5, 3000.0),
    ] {
        let mut v = default_values();
        v[Param::B.index()] = b;
        v[Param::K2.index()] = k2;
        v[Param::C.index()] = c;
        points.push(("shen-isd", v));
    }
    let mut conv = default_values();
    conv[Param::C.index()] = 300.0;
    points.push(("conventional", conv));
    let ratio = grid.hz[1] / grid.hz[0];
    let mut worst: f64 = 0.0;
    for (name, v) in &points {
        let layout = Layout::preset(name).unwrap();
        let (m, _) = frequency_response(&layout, v, &grid, false, &mut Default::default()).unwrap();
        for o in 0..4 {
            let (peak, at) = (m.peak[o], m.peak_freq[o]);
            let search = |lo: f64, hi: f64| {
                (0..=2000)
                    .map(|k| lo + (hi - lo) * k as f64 / 2000.0)
                    .filter(|f| *f >= 0.1 && *f <= 30.0)
                    .map(|f| (f, gains_direct(&layout, v, f)[o]))
                    .fold((at, 0.0), |a, b| if b.1 > a.1 { b } else { a })
            };
            let (f1, _) = search(at / ratio, at * ratio);
            let span = 1e-3 * at * (ratio - 1.0);
            let (_, local) = search(f1 - span, f1 + span);
            let rel = (peak - local) / peak;
            assert!(
                rel.abs() < 1e-11,
                "{name} b {} k2 {} c {} output {o}: refined {peak} vs dense {local}",
                v[Param::B.index()],
                v[Param::K2.index()],
                v[Param::C.index()]
            );
            worst = worst.max(rel.abs());
        }
    }
    eprintln!("worst peak refinement error against a dense grid: {worst:.2e}");
}

#[test]
fn a_nearly_undamped_peak_matches_the_direct_solve() {
    // b = 20 kg, k2 = 89 kN/m, c = 800 Ns/m (a point of sweeps/paper-b-k2-frf): the body mode
    // has ζ = 3.6e-5, so its peak (~1.3e4 per metre of road) is the inverse of a small real
    // part of an eigenvalue, whose rounding is relative to the state matrix's norm. The
    // unbalanced matrix put the peak 1.4e-9 off exact rational arithmetic at its frequency;
    // the balanced one 1.9e-11. The direct solve there is good to ~1e-12 (its condition is
    // ~1/ζ).
    let isd = Layout::preset("shen-isd").unwrap();
    let grid = FreqGrid::new(0.1, 30.0, 1000, true, false);
    let mut v = default_values();
    v[Param::B.index()] = 20.0;
    v[Param::K2.index()] = 89125.09381337445;
    v[Param::C.index()] = 800.0;
    let (m, _) = frequency_response(&isd, &v, &grid, false, &mut Default::default()).unwrap();
    assert!(
        m.peak[0] > 1e4,
        "the mode is nearly undamped: {}",
        m.peak[0]
    );
    for o in 0..4 {
        let direct = gains_direct(&isd, &v, m.peak_freq[o])[o];
        let rel = (m.peak[o] - direct).abs() / direct;
        eprintln!(
            "output {o}: peak {} vs direct {direct}: {rel:.1e}",
            m.peak[o]
        );
        assert!(
            rel < 1e-10,
            "output {o}: peak {} vs direct {direct}",
            m.peak[o]
        );
    }
}

/// Runs `respmap run` on a spec named `name` and lists the files it wrote, sorted.
/// Runs `spec_text` into a fresh folder: the sorted file names of `<out>/<name>/` and the
/// folder (kept alive by the returned guard).
pub(crate) fn run_and_read(
    name: &str,
    spec_text: &str,
) -> (Vec<String>, PathBuf, tempfile::TempDir) {
    let dir = tempfile::tempdir().unwrap();
    let spec = write(dir.path(), "s.toml", spec_text);
    let out = dir.path().join("out");
    bin()
        .args(["run", spec.to_str().unwrap(), "--quiet", "--out"])
        .arg(&out)
        .assert()
        .success();
    let mut names: Vec<String> = std::fs::read_dir(out.join(name))
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    names.sort();
    (names, out.join(name), dir)
}

/// The frequency job writes its map and curves: the ISD at b = 0 has its branch carry no
/// force and no damper left, so its modes are undamped inside the band (a status row, no
/// curve values); at b = 220 kg the curve's static end is the unit gain, and the map's
/// refined zs_peak is at or above every sampled gain and within the grid's reach of them.
#[test]
fn run_writes_frequency_maps_and_curves() {
    let spec = "name = \"f\"\n[frequency]\npoints = 50\ncurves = true\n[sweep]\nb = [0.0, 220.0]\n";
    let (names, dir, _keep) = run_and_read("f", spec);
    assert_eq!(names, ["frequency.parquet", "frequency_curves.parquet"]);
    let map = respmap::io::parquet::read_parquet(&dir.join("frequency.parquet")).unwrap();
    let status = str_col(&map, "status");
    assert!(status[0].contains("undamped mode"), "{status:?}");
    assert_eq!(status[1], "ok");
    let peak = f64_col(&map, "zs_peak")[1].unwrap();
    let curves = respmap::io::parquet::read_parquet(&dir.join("frequency_curves.parquet")).unwrap();
    let point: Vec<u64> = match &curves
        .columns
        .iter()
        .find(|c| c.name == "point")
        .unwrap()
        .data
    {
        respmap::io::parquet::ColData::U64(v) => v.clone(),
        _ => panic!("point is uint64"),
    };
    let gain = f64_col(&curves, "zs_gain");
    let ours: Vec<f64> = point
        .iter()
        .zip(&gain)
        .filter(|(p, _)| **p == 1)
        .map(|(_, g)| g.unwrap())
        .collect();
    assert_eq!(ours.len(), 50);
    assert!((ours[0] - 1.0).abs() < 0.01, "static end {}", ours[0]);
    let sampled = ours.iter().copied().fold(0.0, f64::max);
    assert!(
        peak >= sampled && peak <= 1.2 * sampled,
        "{peak} vs {sampled}"
    );
}
