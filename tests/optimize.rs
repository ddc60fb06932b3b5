//! `respmap optimize`: the constrained optimum of the H2 job against the independently
//! solved answer, semi-active optima no worse than the grid and confirmed by a dense grid
//! around them, the same bytes on any thread count, and bad input as exit 2 naming the flag.

use crate::util::*;
use respmap::io::parquet::{read_parquet, ColData, ParquetIn};

fn spec(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/specs")
        .join(name)
}

/// `respmap optimize SPEC -o OUT ARGS…`.
fn optimize(spec: &Path, out: &Path, args: &[&str]) -> assert_cmd::assert::Assert {
    bin()
        .arg("optimize")
        .arg(spec)
        .arg("-o")
        .arg(out)
        .args(args)
        .assert()
}

fn bool_col(t: &ParquetIn, name: &str) -> Vec<bool> {
    match &t.columns.iter().find(|c| c.name == name).unwrap().data {
        ColData::Bool(v) => v.iter().map(|x| x.unwrap()).collect(),
        other => panic!("{name} is not a boolean column: {other:?}"),
    }
}

/// The best feasible converged row of `optimum.parquet`: its index.
fn best_row(t: &ParquetIn) -> usize {
    let f = f64_col(t, "objective");
    let (feasible, converged) = (bool_col(t, "feasible"), bool_col(t, "converged"));
    (0..f.len())
        .filter(|&i| feasible[i] && converged[i])
        .min_by(|&a, &b| f[a].unwrap().total_cmp(&f[b].unwrap()))
        .expect("a feasible converged row")
}

fn col_at(t: &ParquetIn, name: &str, r: usize) -> f64 {
    f64_col(t, name)[r].unwrap()
}

/// The smallest value of `metric` over the ok rows of a map where `keep` holds.
fn map_min(file: &Path, metric: &str, keep: &dyn Fn(&ParquetIn, usize) -> bool) -> f64 {
    let t = read_parquet(file).unwrap();
    let v = f64_col(&t, metric);
    let status = str_col(&t, "status");
    (0..v.len())
        .filter(|&r| status[r] == "ok" && keep(&t, r))
        .filter_map(|r| v[r])
        .fold(f64::INFINITY, f64::min)
}

#[test]
fn h2_optimum_matches_the_independent_solve() {
    let dir = tempfile::tempdir().unwrap();
    let a = optimize(
        &spec("optimize-h2.toml"),
        dir.path(),
        &["--minimize", "acc_rms", "--subject-to", "travel_rms<=0.011"],
    )
    .success();
    let text = stdout(&a);
    assert!(text.contains("travel_rms<=0.011 active"), "{text}");
    let t = read_parquet(&dir.path().join("optimize-h2/optimum.parquet")).unwrap();
    let r = best_row(&t);
    // The constrained optimum as solved independently (an NLP solver on the Lyapunov H2 of
    // the same system, to the digits given): 1.58444 m/s² at b 189 kg, k2 14 260 N/m,
    // c 1 467 Ns/m. tests/python/test_optimize.py checks it to 1e-6 against scipy.
    let f = col_at(&t, "objective", r);
    assert!((f - 1.58444).abs() < 5e-6, "acc_rms {f}");
    for (p, want, tol) in [("b", 189.2, 0.2), ("k2", 14257.0, 5.0), ("c", 1466.6, 0.5)] {
        let x = col_at(&t, p, r);
        assert!((x - want).abs() < tol, "{p} = {x}, want {want}");
    }
    let travel = col_at(&t, "travel_rms", r);
    assert!(travel <= 0.011 * (1.0 + 1e-9), "travel_rms {travel}");
    // Better than every feasible grid point.
    let grid = map_min(
        &dir.path().join("optimize-h2/rms.parquet"),
        "acc_rms",
        &|t, r| f64_col(t, "travel_rms")[r].unwrap() <= 0.011,
    );
    assert!(f < grid, "optimum {f} against the grid's {grid}");
    assert_eq!(col_at(&t, "start_objective", 0), grid);
}

#[test]
fn the_same_bytes_on_one_and_two_threads() {
    let dirs: Vec<_> = ["1", "2"]
        .iter()
        .map(|j| {
            let dir = tempfile::tempdir().unwrap();
            optimize(
                &spec("optimize-step.toml"),
                dir.path(),
                &["--minimize", "zs_peak", "-j", j],
            )
            .success();
            std::fs::read(dir.path().join("optimize-step/optimum.parquet")).unwrap()
        })
        .collect();
    assert!(dirs[0] == dirs[1]);
}

/// Runs a grid of `n` × `n` points spanning ±`span` (relative) around (x, y) of the answer and
/// returns the smallest objective there that meets `keep`.
fn dense_min(
    base: &str,
    (px, x): (&str, f64),
    (py, y): (&str, f64),
    metric: &str,
    keep: &dyn Fn(&ParquetIn, usize) -> bool,
) -> f64 {
    let dir = tempfile::tempdir().unwrap();
    let (span, n) = (2e-3, 7);
    let text = base.split("[sweep]").next().unwrap().to_string()
        + &format!(
            "[sweep]\n{px} = {{ start = {}, stop = {}, steps = {n} }}\n{py} = {{ start = {}, stop = {}, steps = {n} }}\n",
            x * (1.0 - span),
            x * (1.0 + span),
            y * (1.0 - span),
            y * (1.0 + span)
        );
    let text = text.replacen("name = \"", "name = \"dense-", 1);
    let s = write(dir.path(), "dense.toml", &text);
    run_args(&s, dir.path(), &[]).success();
    let name = text
        .lines()
        .next()
        .unwrap()
        .split('"')
        .nth(1)
        .unwrap()
        .to_string();
    map_min(&dir.path().join(name).join("time.parquet"), metric, keep)
}

#[test]
fn on_off_step_optimum_beats_the_grid_and_is_a_local_minimum() {
    let dir = tempfile::tempdir().unwrap();
    optimize(
        &spec("optimize-step.toml"),
        dir.path(),
        &["--minimize", "acc_rms"],
    )
    .success();
    let t = read_parquet(&dir.path().join("optimize-step/optimum.parquet")).unwrap();
    let r = best_row(&t);
    let f = col_at(&t, "objective", r);
    let grid = map_min(
        &dir.path().join("optimize-step/time.parquet"),
        "acc_rms",
        &|_, _| true,
    );
    assert!(f <= grid, "optimum {f} against the grid's {grid}");
    let base = std::fs::read_to_string(spec("optimize-step.toml")).unwrap();
    let near = dense_min(
        &base,
        ("b", col_at(&t, "b", r)),
        ("k2", col_at(&t, "k2", r)),
        "acc_rms",
        &|_, _| true,
    );
    assert!(
        near >= f * (1.0 - 1e-9),
        "a point near the optimum has {near} < {f}"
    );
}

#[test]
fn random_road_on_off_comfort_optimum_is_feasible_and_beats_the_grid() {
    let dir = tempfile::tempdir().unwrap();
    let bound = |t: &ParquetIn, r: usize| f64_col(t, "travel_rms")[r].unwrap() <= 0.011;
    optimize(
        &spec("optimize-random.toml"),
        dir.path(),
        &[
            "--minimize",
            "acc_wk_rms",
            "--subject-to",
            "travel_rms<=0.011",
            "--starts",
            "2",
        ],
    )
    .success();
    let t = read_parquet(&dir.path().join("optimize-random/optimum.parquet")).unwrap();
    let r = best_row(&t);
    let f = col_at(&t, "objective", r);
    assert!(col_at(&t, "travel_rms", r) <= 0.011 * (1.0 + 1e-9));
    let grid = map_min(
        &dir.path().join("optimize-random/time.parquet"),
        "acc_wk_rms",
        &bound,
    );
    assert!(f <= grid, "optimum {f} against the grid's {grid}");
    let base = std::fs::read_to_string(spec("optimize-random.toml")).unwrap();
    let near = dense_min(
        &base,
        ("b", col_at(&t, "b", r)),
        ("c_max", col_at(&t, "c_max", r)),
        "acc_wk_rms",
        &bound,
    );
    assert!(
        near >= f * (1.0 - 1e-9),
        "a feasible point near the optimum has {near} < {f}"
    );
}

#[test]
fn bad_optimize_input_exits_2_naming_the_flag() {
    let dir = tempfile::tempdir().unwrap();
    let h2 = spec("optimize-h2.toml");
    let cases: [(&[&str], &str); 5] = [
        (&["--minimize", "acc_rmss"], "--minimize"),
        (&["--minimize", "acc_rms", "--over", "m_s"], "--over"),
        (
            &["--minimize", "acc_rms", "--subject-to", "travel_rms<=0.001"],
            "the closest is row",
        ),
        (
            &["--minimize", "acc_rms", "--subject-to", "travel_rms=0.01"],
            "--subject-to",
        ),
        (&["--minimize", "acc_rms", "--starts", "0"], "--starts"),
    ];
    for (args, says) in cases {
        let a = optimize(&h2, dir.path(), args).code(2);
        let err = String::from_utf8(a.get_output().stderr.clone()).unwrap();
        assert!(err.contains(says), "{args:?}: {err}");
    }
    assert!(!dir.path().join("optimize-h2/optimum.parquet").exists());
    // An axis of one value gives no interval to search.
    let one = std::fs::read_to_string(&h2).unwrap().replace(
        "b = { start = 50.0, stop = 1000.0, steps = 6, spacing = \"log\" }",
        "b = [220.0]",
    );
    let s = write(dir.path(), "one.toml", &one);
    let a = optimize(&s, dir.path(), &["--minimize", "acc_rms", "--over", "b,c"]).code(2);
    let err = String::from_utf8(a.get_output().stderr.clone()).unwrap();
    assert!(
        err.contains("--over") && err.contains("spans no interval"),
        "{err}"
    );
}

#[test]
fn pareto_front_refined_by_epsilon_constraints_dominates_the_grid_and_draws() {
    let dir = tempfile::tempdir().unwrap();
    optimize(
        &spec("optimize-h2.toml"),
        dir.path(),
        &["--pareto", "acc_rms,travel_rms", "--points", "5"],
    )
    .success();
    let t = read_parquet(&dir.path().join("optimize-h2/pareto.parquet")).unwrap();
    let (eps, f) = (f64_col(&t, "epsilon"), f64_col(&t, "objective"));
    let travel = f64_col(&t, "travel_rms");
    assert_eq!(eps.len(), 5);
    assert!(bool_col(&t, "feasible").iter().all(|x| *x));
    assert!(bool_col(&t, "converged").iter().all(|x| *x));
    let grid = dir.path().join("optimize-h2/rms.parquet");
    for i in 0..5 {
        let (e, fi) = (eps[i].unwrap(), f[i].unwrap());
        assert!(travel[i].unwrap() <= e * (1.0 + 1e-9));
        // No grid point within the level does better.
        let g = map_min(&grid, "acc_rms", &|t, r| {
            f64_col(t, "travel_rms")[r].unwrap() <= e
        });
        assert!(fi <= g, "level {e}: {fi} against the grid's {g}");
        // Tighter levels cost comfort.
        if i > 0 {
            assert!(eps[i].unwrap() < eps[i - 1].unwrap());
            assert!(fi >= f[i - 1].unwrap() * (1.0 - 1e-12));
        }
    }
    let png = dir.path().join("front.png");
    bin()
        .args(["plot", "front"])
        .arg(dir.path().join("optimize-h2/pareto.parquet"))
        .arg("-o")
        .arg(&png)
        .assert()
        .success();
    let (w, h, var) = png_stats(&png);
    assert!(w > 0 && h > 0 && var > 0.0);
    for (args, says) in [
        (&["--pareto", "acc_rms"][..], "--pareto"),
        (
            &["--pareto", "acc_rms,travel_rms", "--minimize", "acc_rms"][..],
            "--pareto",
        ),
        (
            &["--pareto", "acc_rms,travel_rms", "--points", "0"][..],
            "--points",
        ),
    ] {
        let a = optimize(&spec("optimize-h2.toml"), dir.path(), args).code(2);
        let err = String::from_utf8(a.get_output().stderr.clone()).unwrap();
        assert!(err.contains(says), "{args:?}: {err}");
    }
}

#[test]
fn exact_gradients_at_the_h2_optimum_meet_the_kkt_conditions() {
    let dir = tempfile::tempdir().unwrap();
    optimize(
        &spec("optimize-h2.toml"),
        dir.path(),
        &[
            "--minimize",
            "acc_rms",
            "--subject-to",
            "travel_rms<=0.011",
            "--gradient",
        ],
    )
    .success();
    let t = read_parquet(&dir.path().join("optimize-h2/optimum.parquet")).unwrap();
    let r = best_row(&t);
    // Interior in b, k2 and c with the travel bound active: ∇acc_rms = −μ ∇travel_rms, the
    // same multiplier μ > 0 in every parameter.
    let mu: Vec<f64> = ["b", "k2", "c"]
        .iter()
        .map(|p| {
            -col_at(&t, &format!("dacc_rms_d{p}"), r) / col_at(&t, &format!("dtravel_rms_d{p}"), r)
        })
        .collect();
    assert!(mu[0] > 0.0, "{mu:?}");
    for m in &mu {
        assert!((m - mu[0]).abs() <= 1e-4 * mu[0], "{mu:?}");
    }
    // SLSQP needs exact gradients: not on the time job, nor of a metric without one.
    for (s, args) in [
        (
            "optimize-step.toml",
            &["--minimize", "acc_rms", "--method", "slsqp"][..],
        ),
        (
            "optimize-frf.toml",
            &["--minimize", "acc_band_rms", "--method", "slsqp"][..],
        ),
    ] {
        let a = optimize(&spec(s), dir.path(), args).code(2);
        let err = String::from_utf8(a.get_output().stderr.clone()).unwrap();
        assert!(err.contains("--method"), "{err}");
    }
    // The sensitivities are for the [rms] and linear frequency jobs only.
    let a = optimize(
        &spec("optimize-step.toml"),
        dir.path(),
        &["--minimize", "acc_rms", "--gradient"],
    )
    .code(2);
    let err = String::from_utf8(a.get_output().stderr.clone()).unwrap();
    assert!(err.contains("--gradient"), "{err}");
}

/// The frequency job at `p` = x·(1 ± rel) and x, the others at the answer's values: each
/// peak gain at the three points.
fn frf_peaks_around(answer: &ParquetIn, r: usize, p: &str, rel: f64) -> Vec<[f64; 4]> {
    let dir = tempfile::tempdir().unwrap();
    let x = col_at(answer, p, r);
    let other = if p == "b" { "c" } else { "b" };
    let text = format!(
        "name = \"fd\"\n[model]\nlayout = \"shen-isd\"\n{other} = {:?}\n[frequency]\npoints = 200\n[sweep]\n{p} = [{:?}, {:?}, {:?}]\n",
        col_at(answer, other, r),
        x * (1.0 - rel),
        x,
        x * (1.0 + rel)
    );
    let s = write(dir.path(), "fd.toml", &text);
    run_args(&s, dir.path(), &[]).success();
    let t = read_parquet(&dir.path().join("fd/frequency.parquet")).unwrap();
    let cols: Vec<Vec<Option<f64>>> = ["zs", "acc", "travel", "tyre"]
        .iter()
        .map(|o| f64_col(&t, &format!("{o}_peak")))
        .collect();
    (0..3)
        .map(|i| std::array::from_fn(|o| cols[o][i].unwrap()))
        .collect()
}

#[test]
fn exact_frf_peak_gradients_equal_central_differences_of_the_job() {
    let dir = tempfile::tempdir().unwrap();
    optimize(
        &spec("optimize-frf.toml"),
        dir.path(),
        &["--minimize", "acc_peak", "--gradient", "--starts", "2"],
    )
    .success();
    let t = read_parquet(&dir.path().join("optimize-frf/optimum.parquet")).unwrap();
    let mut checked = 0;
    for r in 0..2 {
        for p in ["b", "c"] {
            let rel = 1e-5;
            let v = frf_peaks_around(&t, r, p, rel);
            let h = col_at(&t, p, r) * rel;
            for (o, name) in ["zs", "acc", "travel", "tyre"].iter().enumerate() {
                let fd = (v[2][o] - v[0][o]) / (2.0 * h);
                let exact = col_at(&t, &format!("d{name}_peak_d{p}"), r);
                let scale = fd.abs().max(v[1][o] / col_at(&t, p, r));
                assert!(
                    (exact - fd).abs() <= 1e-6 * scale,
                    "start {r} d{name}_peak/d{p}: exact {exact} against central {fd}"
                );
                checked += 1;
            }
        }
    }
    assert_eq!(checked, 16);
}
