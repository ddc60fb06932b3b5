//! Shared helpers of the integration tests: the binary, spec files, the reference, runs.

pub use std::path::{Path, PathBuf};

pub use assert_cmd::Command;
pub use respmap::control::{Law, Sensor};
pub use respmap::model::{default_values, Layout, Param};
pub use respmap::step::{step_response, StepJob, StepMetrics};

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
        road: respmap::step::RoadShape::Step,
        duration: 5.0,
        struts: Default::default(),
        dt: respmap::step::rk4::DT,
    }
}

pub fn metric(m: &StepMetrics, name: &str) -> f64 {
    match name {
        "zs_peak" => m.zs_peak,
        "zs_peak_time" => m.zs_peak_time,
        "zs_overshoot" => m.zs_overshoot,
        "settling_time" => m.settling_time,
        "acc_peak" => m.acc_peak,
        "acc_rms" => m.acc_rms,
        "travel_peak" => m.travel_peak,
        "tyre_force_peak" => m.tyre_force_peak,
        "tyre_force_rms" => m.tyre_force_rms,
        other => panic!("unknown metric {other}"),
    }
}

pub fn reference() -> serde_json::Value {
    reference_file("step.json")
}

/// One of the shared reference files (../shared/reference/).
pub fn reference_file(name: &str) -> serde_json::Value {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/reference")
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
pub fn f64_col(t: &respmap::report::parquet::ParquetIn, name: &str) -> Vec<Option<f64>> {
    match &t.columns.iter().find(|c| c.name == name).unwrap().data {
        respmap::report::parquet::ColData::F64(v) => v.clone(),
        other => panic!("{name} is not a float column: {other:?}"),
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
