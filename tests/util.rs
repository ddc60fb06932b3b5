//! Shared helpers of the integration tests: the binary, spec files, the reference, runs.

pub use std::path::{Path, PathBuf};

pub use assert_cmd::Command;
pub use respmap::control::{Law, Sensor};
pub use respmap::engine::{step_response, StepJob, StepMetrics};
pub use respmap::model::{default_values, Layout, Param};

pub fn bin() -> Command {
    Command::cargo_bin("respmap").unwrap()
}

pub fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

pub fn job(layout: &str, law: Law, set: &[(Param, f64)]) -> StepJob {
    let mut values = default_values();
    for &(p, v) in set {
        values[p.index()] = v;
    }
    StepJob {
        layout: Layout::preset(layout).unwrap(),
        values,
        law,
        sensor: Sensor::Suspension,
        height: 0.02,
        road: respmap::road::RoadShape::Step,
        duration: 5.0,
        struts: Default::default(),
        comfort: false,
        record_from: 0.0,
        dt: respmap::time::rk4::DT,
        stations: true,
    }
}

/// `job` on `road` of `height` (m) over `duration` (s).
pub fn road_job(
    layout: &str,
    law: Law,
    road: respmap::road::RoadShape,
    height: f64,
    duration: f64,
) -> StepJob {
    let mut j = job(layout, law, &[]);
    j.road = road;
    j.height = height;
    j.duration = duration;
    j
}

/// A metric of the time job by its column name (`StepMetrics::get`, the table's names).
pub fn metric(m: &StepMetrics, name: &str) -> f64 {
    m.get(name)
        .unwrap_or_else(|| panic!("{name} is not carried by this job"))
}

/// The four target metrics of the time job.
pub const TARGETS: [&str; 4] = ["zs_peak", "acc_rms", "travel_peak", "tyre_force_rms"];

/// Each target metric of `got` within `tol` relative of `scale` times `want`'s.
pub fn assert_targets_near(
    got: &StepMetrics,
    want: &StepMetrics,
    scale: f64,
    tol: f64,
    what: &str,
) {
    for name in TARGETS {
        let (a, b) = (metric(got, name), scale * metric(want, name));
        assert!((a - b).abs() <= tol * b.abs(), "{what} {name}: {a} vs {b}");
    }
}

pub fn reference() -> serde_json::Value {
    reference_file("step.json")
}

/// One of the independent reference files, copied into the repository under
/// tests/data/reference/ (its README says where they came from and how they were computed).
pub fn reference_file(name: &str) -> serde_json::Value {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/reference")
        .join(name);
    let text = std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    serde_json::from_str(&text).unwrap()
}

pub fn run_args(spec: &Path, out: &Path, extra: &[&str]) -> assert_cmd::assert::Assert {
    bin()
        .args(["run", spec.to_str().unwrap(), "--quiet", "--out"])
        .arg(out)
        .args(extra)
        .assert()
}

/// `respmap status|merge SPEC --chunk-points N --out OUT`.
pub fn chunked(
    verb: &str,
    spec: &Path,
    out: &Path,
    chunk_points: &str,
) -> assert_cmd::assert::Assert {
    bin()
        .args([
            verb,
            spec.to_str().unwrap(),
            "--chunk-points",
            chunk_points,
            "--out",
        ])
        .arg(out)
        .assert()
}

/// The stdout of a command, as text.
pub fn stdout(a: &assert_cmd::assert::Assert) -> String {
    String::from_utf8(a.get_output().stdout.clone()).unwrap()
}

/// Every file `<out>/<name>/<stem>.parquet` of a run, by stem.
pub fn single_files(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut v: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "parquet"))
        .map(|p| {
            (
                p.file_name().unwrap().to_string_lossy().into_owned(),
                std::fs::read(&p).unwrap(),
            )
        })
        .collect();
    v.sort();
    v
}

/// Width, height and the variance of the grey level of a PNG: a blank image has none.
pub fn png_stats(path: &Path) -> (u32, u32, f64) {
    let img = image::open(path).unwrap().to_luma8();
    let px: Vec<f64> = img.pixels().map(|p| p.0[0] as f64).collect();
    let mean = px.iter().sum::<f64>() / px.len() as f64;
    let var = px.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / px.len() as f64;
    (img.width(), img.height(), var)
}

pub fn plot_cmd(args: &[&str]) -> assert_cmd::assert::Assert {
    bin().arg("plot").args(args).assert()
}

/// A float column of a map read back.
pub fn f64_col(t: &respmap::io::parquet::ParquetIn, name: &str) -> Vec<Option<f64>> {
    match &t.columns.iter().find(|c| c.name == name).unwrap().data {
        respmap::io::parquet::ColData::F64(v) => v.clone(),
        other => panic!("{name} is not a float column: {other:?}"),
    }
}

/// An integer column (a count) of a map read back.
pub fn i64_col(t: &respmap::io::parquet::ParquetIn, name: &str) -> Vec<Option<i64>> {
    match &t.columns.iter().find(|c| c.name == name).unwrap().data {
        respmap::io::parquet::ColData::I64(v) => v.clone(),
        other => panic!("{name} is not an integer column: {other:?}"),
    }
}

/// Every shipped sweep and spec fixture (`sweeps/`, `tests/specs/`), sorted.
pub fn spec_files() -> Vec<PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut files: Vec<PathBuf> = ["sweeps", "tests/specs"]
        .iter()
        .flat_map(|d| std::fs::read_dir(root.join(d)).unwrap())
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    files
}

/// The march of the tests' region-frozen integrators: steps of `dt` under the region of
/// the step's start (none straddles one of `kinks`, where the road's slope or curvature
/// jumps), each region
/// change located by bisection on the step's length and the march continued just past it.
/// `on(from, to, len)` sees every step taken (to = from) and every change. Returns the
/// state at each of `times`.
#[allow(clippy::too_many_arguments)]
pub fn frozen_march<R: Copy + PartialEq>(
    mut x: Vec<f64>,
    mut r: R,
    dt: f64,
    kinks: &[f64],
    times: &[f64],
    step: impl Fn(R, &[f64], f64, f64) -> Vec<f64>,
    region: impl Fn(&[f64], f64) -> R,
    mut on: impl FnMut(R, R, f64),
) -> Vec<Vec<f64>> {
    let mut t = 0.0;
    let mut out = vec![];
    for &stop in times {
        while t < stop {
            let len = to_kink(kinks, t, dt.min(stop - t));
            let next = step(r, &x, t, len);
            if region(&next, t + len) != r {
                let (mut lo, mut hi) = (0.0, len);
                for _ in 0..80 {
                    let mid = 0.5 * (lo + hi);
                    if region(&step(r, &x, t, mid), t + mid) == r {
                        lo = mid;
                    } else {
                        hi = mid;
                    }
                }
                // Just past the change, in the region the motion entered.
                x = step(r, &x, t, hi);
                t += hi;
                let to = region(&x, t);
                on(r, r, hi);
                on(r, to, 0.0);
                r = to;
                continue;
            }
            on(r, r, len);
            x = next;
            t += len;
        }
        out.push(x.clone());
    }
    out
}

/// A map's text column (nulls as empty strings).
pub fn str_col(t: &respmap::io::parquet::ParquetIn, name: &str) -> Vec<String> {
    match &t.columns.iter().find(|c| c.name == name).unwrap().data {
        respmap::io::parquet::ColData::Str(v) => {
            v.iter().map(|s| s.clone().unwrap_or_default()).collect()
        }
        other => panic!("{name} is not text: {other:?}"),
    }
}

/// The instants where a road's slope or curvature jumps, in order: a bump's end, a
/// profile's stations.
pub fn kinks_of(road: &respmap::road::RoadShape) -> Vec<f64> {
    match road {
        respmap::road::RoadShape::Bump { length, speed } => vec![length / speed],
        respmap::road::RoadShape::Profile(p) => (1..p.len()).map(|k| p.time(k)).collect(),
        _ => vec![],
    }
}

/// A step of `len` from t, shortened to end on the next kink it would straddle.
pub fn to_kink(kinks: &[f64], t: f64, len: f64) -> f64 {
    let k = kinks.partition_point(|&k| k <= t);
    match kinks.get(k) {
        Some(&kink) if t + len > kink => kink - t,
        _ => len,
    }
}

/// One classical RK4 step of `x' = f(x, t)` (f writes x' into its last argument).
pub fn rk4_step(x: &[f64], t: f64, dt: f64, f: impl Fn(&[f64], f64, &mut [f64])) -> Vec<f64> {
    let n = x.len();
    let mut k = vec![vec![0.0; n]; 4];
    let mut y = vec![0.0; n];
    f(x, t, &mut k[0]);
    for s in 1..4 {
        let c = if s == 3 { dt } else { 0.5 * dt };
        let (done, rest) = k.split_at_mut(s);
        for i in 0..n {
            y[i] = x[i] + c * done[s - 1][i];
        }
        f(&y, t + c, &mut rest[0]);
    }
    (0..n)
        .map(|i| x[i] + dt / 6.0 * (k[0][i] + 2.0 * k[1][i] + 2.0 * k[2][i] + k[3][i]))
        .collect()
}

/// A measured-style test road: 1 m flat, a 6 cm kerb up over 15 cm, 1.5 m on top with a
/// few millimetres of roughness, down again, and a 4 cm pothole with sloped edges; then
/// flat. Stations in m, heights in m, driven at `speed` m/s.
pub fn kerb_profile(speed: f64) -> respmap::road::RoadShape {
    let mut pts: Vec<(f64, f64)> = vec![(0.0, 0.0), (1.0, 0.0), (1.15, 0.06)];
    for k in 1..10 {
        let x = 1.15 + 0.15 * k as f64;
        pts.push((x, 0.06 + 0.003 * ((k * 7 % 5) as f64 - 2.0)));
    }
    pts.extend([
        (2.8, 0.06),
        (2.95, 0.0),
        (3.5, 0.0),
        (3.6, -0.04),
        (4.0, -0.04),
        (4.1, 0.0),
        (6.0, 0.0),
    ]);
    let (x, z) = pts.into_iter().unzip();
    let p = respmap::road::profile::ProfileRoad::new(x, z, speed).expect("a profile");
    respmap::road::RoadShape::Profile(std::sync::Arc::new(p))
}
