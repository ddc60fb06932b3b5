//! Design charts from respmap's own Parquet: a heat map of one metric over two swept axes
//! (colour bar, iso-lines, the best point marked), time histories and FRF gain curves, as PNG
//! or SVG by the file's extension. This module owns taking a map's slice (every other swept
//! axis must be fixed: a chart never averages over hidden axes), axis scales (log where the
//! grid is log-spaced), units, and rendering. It knows no physics.

use std::collections::BTreeMap;
use std::ops::Range;
use std::path::{Path, PathBuf};

use plotters::coord::ranged1d::{KeyPointHint, NoDefaultFormatting, Ranged, ValueFormatter};
use plotters::coord::Shift;
use plotters::prelude::*;

use crate::error::{Error, Result};
use crate::report::parquet::{read_parquet, ColData, Column, ParquetIn};

/// The unit of a column respmap writes (parameters, metrics, history columns), if it has one.
pub fn unit(name: &str) -> Option<&'static str> {
    // Model parameters carry their unit in the model.
    if let Some(p) = crate::model::Param::from_name(name) {
        return Some(p.quantity().unit());
    }
    let u = match name {
        "c_active" => "Ns/m",
        "height" | "zs_peak" | "travel_peak" | "travel_rms" | "z_r" | "z_s" | "z_u" | "z_b"
        | "travel" => "m",
        "duration" | "zs_peak_time" | "settling_time" | "t" => "s",
        "acc_peak" | "acc_rms" | "acc_wk_rms" | "a_s" => "m/s²",
        "tyre_force_peak" | "tyre_force_rms" | "tyre_force" => "N",
        "v_s" | "v_u" | "v_b" => "m/s",
        "freq" => "Hz",
        "gd_n0" => "m³",
        "speed" => "m/s",
        "zs_overshoot" | "tyre_load_ratio" => "1",
        "switches" | "sliding" => "count",
        _ => {
            let (o, rest) = name.split_once('_')?;
            return match rest {
                "peak_freq" => Some("Hz"),
                "peak" | "band_rms" | "gain" => match o {
                    "zs" | "travel" => Some("m/m"),
                    "acc" => Some("(m/s²)/m"),
                    "tyre" => Some("N/m"),
                    _ => None,
                },
                "phase" => Some("rad"),
                _ => None,
            };
        }
    };
    Some(u)
}

/// `name (unit)`, or the name alone.
pub fn label(name: &str) -> String {
    match unit(name) {
        Some(u) => format!("{name} ({u})"),
        None => name.to_string(),
    }
}

/// A number in four significant digits, scientific outside [1e-3, 1e5).
pub fn num(v: f64) -> String {
    if v == 0.0 {
        // −0 (a tick at k·step with k = −0) reads as 0.
        return "0".into();
    }
    if !v.is_finite() {
        return format!("{v}");
    }
    let a = v.abs();
    if !(1e-3..1e6).contains(&a) {
        let s = format!("{v:.3e}");
        // 1.000e4 → 1e4
        let (m, e) = s.split_once('e').unwrap_or((&s, "0"));
        let m = m.trim_end_matches('0').trim_end_matches('.');
        return format!("{m}e{e}");
    }
    let digits = (3 - a.log10().floor() as i32).max(0) as usize;
    let s = format!("{v:.digits$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

/// `value unit`.
pub fn with_unit(name: &str, v: f64) -> String {
    match unit(name) {
        Some("1") | Some("count") | None => num(v),
        Some(u) => format!("{} {u}", num(v)),
    }
}

/// An axis scale: linear or log10, with ticks at round numbers.
#[derive(Clone, Debug)]
pub struct Scale {
    pub lo: f64,
    pub hi: f64,
    pub log: bool,
}

impl Scale {
    fn t(&self, v: f64) -> f64 {
        if self.log {
            v.log10()
        } else {
            v
        }
    }

    /// Round numbers inside the range, at most about `n`.
    fn ticks(&self, n: usize) -> Vec<f64> {
        if self.log {
            let (a, b) = (self.lo.log10(), self.hi.log10());
            let mut out = vec![];
            for mult in [&[1.0][..], &[1.0, 2.0, 5.0], &[1.0, 2.0, 3.0, 5.0]] {
                let mut v = vec![];
                for d in (a.floor() as i32)..=(b.ceil() as i32) {
                    for m in mult {
                        let x = m * 10f64.powi(d);
                        if x >= self.lo * (1.0 - 1e-9) && x <= self.hi * (1.0 + 1e-9) {
                            v.push(x);
                        }
                    }
                }
                if v.len() > n.max(2) {
                    break;
                }
                out = v;
                if out.len() >= 4 {
                    break;
                }
            }
            if out.len() < 2 {
                out = vec![self.lo, self.hi];
            }
            out
        } else {
            nice_ticks(self.lo, self.hi, n.max(2))
        }
    }
}

/// Round-number ticks in [lo, hi]: steps of 1, 2 or 5 × 10^k, at most `n`.
pub fn nice_ticks(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    if hi <= lo {
        return vec![lo];
    }
    let raw = (hi - lo) / n.max(1) as f64;
    let e = raw.log10().floor() as i32;
    let p = 10f64.powi(e);
    let m = [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .find(|m| (hi - lo) / (m * p) <= n as f64)
        .unwrap_or(10.0);
    let step = m * p;
    // k·m × 10^e, dividing by 10^−e for negative e: the nearest double to the round number.
    let at = |k: f64| {
        if e < 0 {
            k * m / 10f64.powi(-e)
        } else {
            k * m * p
        }
    };
    let mut v = vec![];
    let mut k = (lo / step).ceil();
    while at(k) <= hi + step * 1e-9 {
        v.push(at(k));
        k += 1.0;
    }
    v
}

impl Ranged for Scale {
    type FormatOption = NoDefaultFormatting;
    type ValueType = f64;

    fn map(&self, value: &f64, limit: (i32, i32)) -> i32 {
        let (a, b) = (self.t(self.lo), self.t(self.hi));
        let f = (self.t(*value) - a) / (b - a);
        (limit.0 as f64 + f * (limit.1 - limit.0) as f64).round() as i32
    }

    fn key_points<H: KeyPointHint>(&self, hint: H) -> Vec<f64> {
        self.ticks(hint.max_num_points().min(10))
    }

    fn range(&self) -> Range<f64> {
        self.lo..self.hi
    }
}

impl ValueFormatter<f64> for Scale {
    fn format_ext(&self, value: &f64) -> String {
        num(*value)
    }
}

/// One swept axis of a map slice: its sorted distinct values.
#[derive(Clone, Debug)]
pub struct Axis {
    pub name: String,
    pub values: Vec<f64>,
    /// Geometric spacing (log axis).
    pub log: bool,
}

impl Axis {
    fn new(name: &str, mut values: Vec<f64>) -> Axis {
        values.sort_by(f64::total_cmp);
        values.dedup();
        let log = is_geometric(&values);
        Axis {
            name: name.to_string(),
            values,
            log,
        }
    }

    /// Cell edges around each value, midway in the axis's own scale.
    fn edges(&self) -> Vec<f64> {
        let s = Scale {
            lo: 1.0,
            hi: 2.0,
            log: self.log,
        };
        let u: Vec<f64> = self.values.iter().map(|&v| s.t(v)).collect();
        let n = u.len();
        let mut e = Vec::with_capacity(n + 1);
        e.push(u[0] - (u[1] - u[0]) / 2.0);
        for i in 1..n {
            e.push((u[i - 1] + u[i]) / 2.0);
        }
        e.push(u[n - 1] + (u[n - 1] - u[n - 2]) / 2.0);
        if self.log {
            e.iter().map(|x| 10f64.powf(*x)).collect()
        } else {
            e
        }
    }

    fn scale(&self) -> Scale {
        let e = self.edges();
        Scale {
            lo: e[0],
            hi: e[e.len() - 1],
            log: self.log,
        }
    }
}

/// Positive values with a constant ratio that are not also evenly spaced (3 or more).
fn is_geometric(v: &[f64]) -> bool {
    if v.len() < 3 || v[0] <= 0.0 {
        return false;
    }
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-6 * a.abs().max(b.abs());
    let r0 = v[1] / v[0];
    let d0 = v[1] - v[0];
    let geometric = v.windows(2).all(|w| close(w[1] / w[0], r0));
    let linear = v.windows(2).all(|w| close(w[1] - w[0], d0));
    geometric && !linear
}

/// A value of a `--where key=value` filter, or of a column in one row.
#[derive(Clone, Debug, PartialEq)]
enum Cell {
    Num(f64),
    Text(String),
    Null,
}

impl Cell {
    fn show(&self) -> String {
        match self {
            Cell::Num(v) => num(*v),
            Cell::Text(s) => s.clone(),
            Cell::Null => "null".into(),
        }
    }

    fn matches(&self, want: &str) -> bool {
        match self {
            Cell::Num(v) => want
                .parse::<f64>()
                .is_ok_and(|w| (v - w).abs() <= 1e-9 * v.abs().max(w.abs())),
            Cell::Text(s) => s == want,
            Cell::Null => want == "null",
        }
    }
}

fn cell(c: &Column, row: usize) -> Cell {
    match &c.data {
        ColData::U64(v) => Cell::Num(v[row] as f64),
        ColData::I64(v) => v[row].map_or(Cell::Null, |x| Cell::Num(x as f64)),
        ColData::F64(v) => v[row].map_or(Cell::Null, Cell::Num),
        ColData::Str(v) => v[row].clone().map_or(Cell::Null, Cell::Text),
        ColData::ListF64(_) => Cell::Null,
    }
}

/// Columns that say which design a row is (the axes a map can be swept over).
const DESIGN: [&str; 14] = [
    "layout", "law", "sensor", "m_s", "m_u", "k_t", "k1", "k2", "c", "b", "c_min", "c_max",
    "height", "duration",
];

/// A map file read for charting: its columns, the spec's name, the file's path.
pub struct MapFile {
    pub path: PathBuf,
    pub name: String,
    pub data: ParquetIn,
}

impl MapFile {
    /// Reads a respmap map; any other Parquet file is an error naming it.
    pub fn read(path: &Path) -> Result<MapFile> {
        let data = read_parquet(path)?;
        let spec = data.meta.get("respmap.spec").ok_or_else(|| {
            Error::file(
                path,
                "not a respmap file (no respmap.spec in its metadata); plot reads the maps and histories respmap writes",
            )
        })?;
        let name = spec
            .parse::<toml::Table>()
            .ok()
            .and_then(|t| t.get("name").and_then(|v| v.as_str()).map(str::to_string))
            .unwrap_or_else(|| "respmap".into());
        Ok(MapFile {
            path: path.to_path_buf(),
            name,
            data,
        })
    }

    fn rows(&self) -> usize {
        self.data.columns.first().map_or(0, |c| c.data.len())
    }

    /// The column `name`; a missing one is an error of `key` listing the columns there are.
    pub fn column(&self, key: &str, name: &str) -> Result<&Column> {
        self.data
            .columns
            .iter()
            .find(|c| c.name == name)
            .ok_or_else(|| {
                let names: Vec<&str> = self.data.columns.iter().map(|c| c.name.as_str()).collect();
                Error::input(
                    key,
                    format!(
                        "{} has no column {name:?}; its columns are {}",
                        self.path.display(),
                        names.join(", ")
                    ),
                )
            })
    }
}

/// One metric over two swept axes, every other swept axis fixed.
pub struct Slice {
    pub title: String,
    pub x: Axis,
    pub y: Axis,
    pub z_name: String,
    /// z[j * nx + i] at (x[i], y[j]); None where the point failed.
    pub z: Vec<Option<f64>>,
    /// The fixed `--where` values and the axes that hold a single value, as `key = value`.
    pub fixed: Vec<String>,
}

/// Parses `key=value` filters (`--where`).
pub fn parse_wheres(w: &[String]) -> Result<Vec<(String, String)>> {
    w.iter()
        .map(|kv| {
            kv.split_once('=')
                .map(|(k, v)| (k.trim().to_string(), v.trim().to_string()))
                .ok_or_else(|| {
                    Error::input(
                        "--where",
                        format!("{kv:?} is not KEY=VALUE, e.g. --where c_max=1500"),
                    )
                })
        })
        .collect()
}

/// The rows of `keep` where every `key = value` of `wheres` holds (numbers to 1e-9 relative).
/// A filter that leaves no row is an error listing the values there are.
pub fn filter_rows(
    map: &MapFile,
    mut keep: Vec<usize>,
    wheres: &[(String, String)],
) -> Result<Vec<usize>> {
    for (k, v) in wheres {
        let c = map.column("--where", k)?;
        let before: Vec<Cell> = keep.iter().map(|&r| cell(c, r)).collect();
        keep.retain(|&r| cell(c, r).matches(v));
        if keep.is_empty() {
            let mut seen: Vec<String> = before.iter().map(Cell::show).collect();
            seen.sort();
            seen.dedup();
            return Err(Error::input(
                "--where",
                format!("no row has {k} = {v}; its values are {}", seen.join(", ")),
            ));
        }
    }
    Ok(keep)
}

/// Takes the slice of `map` for the chart: z over x and y where every `wheres` holds. Any
/// other design column that still varies is an error asking for a `--where`.
pub fn slice(
    map: &MapFile,
    x: &str,
    y: &str,
    z: &str,
    wheres: &[(String, String)],
) -> Result<Slice> {
    let xc = map.column("--x", x)?;
    let yc = map.column("--y", y)?;
    let zc = map.column("--z", z)?;
    if !matches!(zc.data, ColData::F64(_) | ColData::I64(_) | ColData::U64(_)) {
        return Err(Error::input("--z", format!("{z} is not a numeric column")));
    }
    let keep = filter_rows(map, (0..map.rows()).collect(), wheres)?;
    // Every design column other than x and y must now hold one value.
    let fixed: Vec<String> = wheres.iter().map(|(k, v)| format!("{k} = {v}")).collect();
    for name in DESIGN {
        if name == x || name == y {
            continue;
        }
        let Some(c) = map.data.columns.iter().find(|c| c.name == name) else {
            continue;
        };
        let mut vals: Vec<Cell> = keep.iter().map(|&r| cell(c, r)).collect();
        vals.dedup_by(|a, b| a == b);
        let mut distinct: Vec<String> = vals.iter().map(Cell::show).collect();
        distinct.sort();
        distinct.dedup();
        if distinct.len() > 1 {
            return Err(Error::input(
                "--where",
                format!(
                    "the map also varies over {name} ({}); fix it, e.g. --where {name}={}",
                    distinct.join(", "),
                    distinct[0]
                ),
            ));
        }
    }
    let nums = |c: &Column, key: &str| -> Result<Vec<f64>> {
        keep.iter()
            .map(|&r| match cell(c, r) {
                Cell::Num(v) => Ok(v),
                other => Err(Error::input(
                    key,
                    format!(
                        "{} is not a numeric axis here (a row has {})",
                        c.name,
                        other.show()
                    ),
                )),
            })
            .collect()
    };
    let xs = nums(xc, "--x")?;
    let ys = nums(yc, "--y")?;
    let (ax, ay) = (Axis::new(x, xs.clone()), Axis::new(y, ys.clone()));
    for (a, c, key) in [(&ax, xc, "--x"), (&ay, yc, "--y")] {
        if a.values.len() < 2 {
            return Err(Error::input(
                key,
                format!(
                    "{} is not swept in this slice (it is {} in every row); pick a swept axis",
                    c.name,
                    num(a.values[0])
                ),
            ));
        }
    }
    if x == y {
        return Err(Error::input("--y", "must be another axis than --x"));
    }
    let nx = ax.values.len();
    let mut zs = vec![None; nx * ay.values.len()];
    let status = map.data.columns.iter().find(|c| c.name == "status");
    for (k, &r) in keep.iter().enumerate() {
        let i = ax.values.partition_point(|v| *v < xs[k]);
        let j = ay.values.partition_point(|v| *v < ys[k]);
        let ok = !matches!(status, Some(s) if cell(s, r) != Cell::Text("ok".into()));
        if let (true, Cell::Num(v)) = (ok, cell(zc, r)) {
            zs[j * nx + i] = Some(v);
        }
    }
    Ok(Slice {
        title: map.name.clone(),
        x: ax,
        y: ay,
        z_name: z.to_string(),
        z: zs,
        fixed,
    })
}

/// The best point of a slice: (i, j, z) at the minimum (`max` false) or maximum.
pub fn best(s: &Slice, max: bool) -> Option<(usize, usize, f64)> {
    let nx = s.x.values.len();
    let mut b: Option<(usize, f64)> = None;
    for (k, v) in s.z.iter().enumerate() {
        if let Some(v) = *v {
            let better = match b {
                None => true,
                Some((_, w)) => (max && v > w) || (!max && v < w),
            };
            if better {
                b = Some((k, v));
            }
        }
    }
    b.map(|(k, v)| (k % nx, k / nx, v))
}

/// The sentence that names the best point.
pub fn best_text(s: &Slice, max: bool) -> Option<String> {
    let (i, j, v) = best(s, max)?;
    Some(format!(
        "{} {} = {} at {} = {}, {} = {}",
        if max { "max" } else { "min" },
        s.z_name,
        with_unit(&s.z_name, v),
        s.x.name,
        with_unit(&s.x.name, s.x.values[i]),
        s.y.name,
        with_unit(&s.y.name, s.y.values[j])
    ))
}

fn font_once() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let bytes: &'static [u8] = include_bytes!("../../assets/DejaVuSans.ttf");
        for style in [FontStyle::Normal, FontStyle::Bold] {
            // The font is part of the binary; a failure here is a bug, not bad input.
            plotters::style::register_font("sans-serif", style, bytes)
                .unwrap_or_else(|_| panic!("embedded DejaVu Sans is a valid font"));
        }
    });
}

type Drawn = std::result::Result<(), String>;

/// Renders with `draw` to `out` (.png or .svg) of `size`, through a temporary file.
fn render(
    out: &Path,
    size: (u32, u32),
    draw: impl Fn(&DrawingArea<BitMapBackend, Shift>) -> Drawn + Copy,
    draw_svg: impl Fn(&DrawingArea<SVGBackend, Shift>) -> Drawn,
) -> Result<()> {
    font_once();
    let ext = out.extension().and_then(|e| e.to_str()).unwrap_or("");
    let dir = match out.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    std::fs::create_dir_all(&dir).map_err(|e| {
        Error::input(
            "--out",
            format!("{}: cannot create the folder: {e}", dir.display()),
        )
    })?;
    let fname = out.file_name().and_then(|f| f.to_str()).unwrap_or("chart");
    // The temporary name keeps the extension: the PNG encoder picks the format from it.
    let tmp = dir.join(format!(".{fname}.tmp-{}.{ext}", std::process::id()));
    let fail = |e: String| {
        let _ = std::fs::remove_file(&tmp);
        Error::file(out, format!("cannot draw the chart: {e}"))
    };
    match ext {
        "png" => {
            let root = BitMapBackend::new(&tmp, size).into_drawing_area();
            draw(&root).map_err(fail)?;
            root.present().map_err(|e| fail(e.to_string()))?;
        }
        "svg" => {
            let root = SVGBackend::new(&tmp, size).into_drawing_area();
            draw_svg(&root).map_err(fail)?;
            root.present().map_err(|e| fail(e.to_string()))?;
        }
        _ => {
            return Err(Error::input(
                "--out",
                format!("{}: use a .png or .svg file name", out.display()),
            ))
        }
    }
    std::fs::rename(&tmp, out).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        Error::file(out, format!("cannot move the chart into place: {e}"))
    })
}

fn err(e: impl std::fmt::Display) -> String {
    e.to_string()
}

const TITLE: (&str, u32) = ("sans-serif", 26);
const AXIS: (&str, u32) = ("sans-serif", 20);
const TICK: (&str, u32) = ("sans-serif", 16);

/// Marching squares: the segments of the level `level` over the grid of cell centres.
fn contour(s: &Slice, level: f64) -> Vec<[(f64, f64); 2]> {
    let (nx, ny) = (s.x.values.len(), s.y.values.len());
    let sx = s.x.scale();
    let sy = s.y.scale();
    let u: Vec<f64> = s.x.values.iter().map(|&v| sx.t(v)).collect();
    let w: Vec<f64> = s.y.values.iter().map(|&v| sy.t(v)).collect();
    let back = |sc: &Scale, t: f64| if sc.log { 10f64.powf(t) } else { t };
    let mut segs = vec![];
    for j in 0..ny.saturating_sub(1) {
        for i in 0..nx.saturating_sub(1) {
            let corners = [(i, j), (i + 1, j), (i + 1, j + 1), (i, j + 1)];
            let vals: Vec<Option<f64>> = corners.iter().map(|&(a, b)| s.z[b * nx + a]).collect();
            let Some(v) = vals.iter().copied().collect::<Option<Vec<f64>>>() else {
                continue;
            };
            // Crossing points on the four edges.
            let mut pts = vec![];
            for e in 0..4 {
                let (a, b) = (e, (e + 1) % 4);
                if (v[a] < level) != (v[b] < level) {
                    let f = (level - v[a]) / (v[b] - v[a]);
                    let (pa, pb) = (corners[a], corners[b]);
                    let x = u[pa.0] + f * (u[pb.0] - u[pa.0]);
                    let y = w[pa.1] + f * (w[pb.1] - w[pa.1]);
                    pts.push((back(&sx, x), back(&sy, y)));
                }
            }
            if pts.len() == 2 {
                segs.push([pts[0], pts[1]]);
            } else if pts.len() == 4 {
                // A saddle: pair the crossings by the centre value.
                let centre = v.iter().sum::<f64>() / 4.0;
                if (centre < level) == (v[0] < level) {
                    segs.push([pts[0], pts[3]]);
                    segs.push([pts[1], pts[2]]);
                } else {
                    segs.push([pts[0], pts[1]]);
                    segs.push([pts[2], pts[3]]);
                }
            }
        }
    }
    segs
}

fn colour(f: f64) -> RGBColor {
    ViridisRGB::get_color(f.clamp(0.0, 1.0) as f32)
}

fn draw_map<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    s: &Slice,
    best_max: Option<bool>,
) -> Drawn {
    root.fill(&WHITE).map_err(err)?;
    let (w, h) = root.dim_in_pixel();
    let (top, rest) = root.split_vertically(70);
    let (body, foot) = rest.split_vertically(h as i32 - 70 - 40);
    let (plot, bar) = body.split_horizontally(w as i32 - 150);
    let title = format!("{}: {} over {} × {}", s.title, s.z_name, s.x.name, s.y.name);
    top.draw(&Text::new(title, (20, 12), TITLE.into_font()))
        .map_err(err)?;
    if !s.fixed.is_empty() {
        top.draw(&Text::new(
            format!("at {}", s.fixed.join(", ")),
            (20, 44),
            TICK.into_font(),
        ))
        .map_err(err)?;
    }
    let present: Vec<f64> = s.z.iter().flatten().copied().collect();
    let (mut zlo, mut zhi) = present
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    if present.is_empty() {
        (zlo, zhi) = (0.0, 1.0);
    }
    if zhi <= zlo {
        let d = zlo.abs().max(1.0) * 1e-3;
        (zlo, zhi) = (zlo - d, zhi + d);
    }
    let mut chart = ChartBuilder::on(&plot)
        .margin(12)
        .x_label_area_size(60)
        .y_label_area_size(95)
        .build_cartesian_2d(s.x.scale(), s.y.scale())
        .map_err(err)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc(label(&s.x.name))
        .y_desc(label(&s.y.name))
        .axis_desc_style(AXIS)
        .label_style(TICK)
        .x_labels(8)
        .y_labels(8)
        .draw()
        .map_err(err)?;
    let (ex, ey) = (s.x.edges(), s.y.edges());
    let nx = s.x.values.len();
    let cells = (0..s.z.len()).map(|k| {
        let (i, j) = (k % nx, k / nx);
        let fill = match s.z[k] {
            Some(v) => colour((v - zlo) / (zhi - zlo)).filled(),
            None => RGBColor(200, 200, 200).filled(),
        };
        Rectangle::new([(ex[i], ey[j]), (ex[i + 1], ey[j + 1])], fill)
    });
    chart.draw_series(cells).map_err(err)?;
    let levels: Vec<f64> = nice_ticks(zlo, zhi, 8)
        .into_iter()
        .filter(|l| *l > zlo && *l < zhi)
        .collect();
    for l in &levels {
        let segs = contour(s, *l);
        chart
            .draw_series(
                segs.into_iter()
                    .map(|sg| PathElement::new(sg.to_vec(), BLACK.mix(0.55).stroke_width(1))),
            )
            .map_err(err)?;
    }
    if let Some(max) = best_max {
        if let Some((i, j, _)) = best(s, max) {
            let p = (s.x.values[i], s.y.values[j]);
            chart
                .draw_series([
                    Circle::new(p, 9, WHITE.stroke_width(3)),
                    Circle::new(p, 9, BLACK.stroke_width(1)),
                ])
                .map_err(err)?;
            chart
                .draw_series([Cross::new(p, 5, RED.stroke_width(2))])
                .map_err(err)?;
            foot.draw(&Text::new(
                format!("× {}", best_text(s, max).unwrap_or_default()),
                (20, 8),
                AXIS.into_font(),
            ))
            .map_err(err)?;
        }
    }
    // Colour bar with the iso-line levels.
    let mut cb = ChartBuilder::on(&bar)
        .margin_top(12)
        .margin_bottom(72)
        .margin_right(8)
        .set_label_area_size(LabelAreaPosition::Right, 80)
        .build_cartesian_2d(0f64..1f64, zlo..zhi)
        .map_err(err)?;
    cb.configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_labels(8)
        .y_label_formatter(&|v| num(*v))
        .label_style(TICK)
        .draw()
        .map_err(err)?;
    let n = 120;
    cb.draw_series((0..n).map(|k| {
        let a = zlo + (zhi - zlo) * k as f64 / n as f64;
        let b = zlo + (zhi - zlo) * (k + 1) as f64 / n as f64;
        Rectangle::new(
            [(0.0, a), (1.0, b)],
            colour((k as f64 + 0.5) / n as f64).filled(),
        )
    }))
    .map_err(err)?;
    cb.draw_series(
        levels
            .iter()
            .map(|l| PathElement::new(vec![(0.0, *l), (1.0, *l)], BLACK.mix(0.7))),
    )
    .map_err(err)?;
    bar.draw(&Text::new(
        label(&s.z_name),
        (4, h as i32 - 70 - 40 - 50),
        TICK.into_font(),
    ))
    .map_err(err)?;
    Ok(())
}

/// Renders a heat map of the slice with iso-lines and a colour bar; `best` marks the
/// minimum (false) or maximum (true).
pub fn plot_map(s: &Slice, best: Option<bool>, out: &Path) -> Result<()> {
    render(
        out,
        (1000, 760),
        |r| draw_map(r, s, best),
        |r| draw_map(r, s, best),
    )
}

/// One curve of a line chart.
pub struct Series {
    pub label: String,
    pub x: Vec<f64>,
    pub y: Vec<f64>,
}

/// A line chart: several curves, one legend.
pub struct Lines {
    pub title: String,
    pub x_name: String,
    pub y_name: String,
    pub log_x: bool,
    pub log_y: bool,
    pub series: Vec<Series>,
}

fn draw_lines<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, l: &Lines) -> Drawn {
    root.fill(&WHITE).map_err(err)?;
    let bounds = |v: &mut dyn Iterator<Item = f64>, log: bool| {
        let (a, b) = v
            .filter(|x| x.is_finite() && (!log || *x > 0.0))
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
                (a.min(x), b.max(x))
            });
        if !a.is_finite() {
            return (0.0, 1.0);
        }
        if b <= a {
            let d = a.abs().max(1e-12) * 1e-2;
            return (a - d, b + d);
        }
        if log {
            (a, b)
        } else {
            let pad = (b - a) * 0.04;
            (a - pad, b + pad)
        }
    };
    let (x0, x1) = bounds(
        &mut l.series.iter().flat_map(|s| s.x.iter().copied()),
        l.log_x,
    );
    let (y0, y1) = bounds(
        &mut l.series.iter().flat_map(|s| s.y.iter().copied()),
        l.log_y,
    );
    // Room above the highest curve on a log axis too.
    let (y0, y1) = if l.log_y {
        (y0 / 1.2, y1 * 1.2)
    } else {
        (y0, y1)
    };
    let mut chart = ChartBuilder::on(root)
        .caption(&l.title, TITLE)
        .margin(16)
        .x_label_area_size(60)
        .y_label_area_size(95)
        .build_cartesian_2d(
            Scale {
                lo: x0,
                hi: x1,
                log: l.log_x,
            },
            Scale {
                lo: y0,
                hi: y1,
                log: l.log_y,
            },
        )
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc(label(&l.x_name))
        .y_desc(label(&l.y_name))
        .axis_desc_style(AXIS)
        .label_style(TICK)
        .light_line_style(BLACK.mix(0.05))
        .bold_line_style(BLACK.mix(0.15))
        .x_labels(10)
        .y_labels(8)
        .draw()
        .map_err(err)?;
    let palette = [
        RGBColor(31, 119, 180),
        RGBColor(214, 39, 40),
        RGBColor(44, 160, 44),
        RGBColor(255, 127, 14),
        RGBColor(148, 103, 189),
        RGBColor(23, 190, 207),
    ];
    for (k, s) in l.series.iter().enumerate() {
        let c = palette[k % palette.len()];
        let pts =
            s.x.iter()
                .zip(&s.y)
                .filter(|(x, y)| x.is_finite() && y.is_finite() && (!l.log_y || **y > 0.0))
                .map(|(x, y)| (*x, *y));
        chart
            .draw_series(LineSeries::new(pts, c.stroke_width(2)))
            .map_err(err)?
            .label(&s.label)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], c.stroke_width(3)));
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK.mix(0.3))
        .label_font(TICK)
        .draw()
        .map_err(err)?;
    Ok(())
}

/// Renders a line chart.
pub fn plot_lines(l: &Lines, out: &Path) -> Result<()> {
    render(out, (1000, 620), |r| draw_lines(r, l), |r| draw_lines(r, l))
}

fn f64s(map: &MapFile, key: &str, name: &str) -> Result<Vec<f64>> {
    let c = map.column(key, name)?;
    match &c.data {
        ColData::F64(v) => Ok(v.iter().map(|x| x.unwrap_or(f64::NAN)).collect()),
        ColData::I64(v) => Ok(v.iter().map(|x| x.map_or(f64::NAN, |x| x as f64)).collect()),
        ColData::U64(v) => Ok(v.iter().map(|x| *x as f64).collect()),
        _ => Err(Error::input(key, format!("{name} is not a numeric column"))),
    }
}

/// The largest value of each curve: `label: y = … at x = …`, joined by "; ".
pub fn peaks(l: &Lines) -> String {
    let parts: Vec<String> = l
        .series
        .iter()
        .filter_map(|s| {
            let (k, v) =
                s.y.iter()
                    .enumerate()
                    .filter(|(_, v)| v.is_finite())
                    .max_by(|a, b| a.1.total_cmp(b.1))?;
            Some(format!(
                "{}: max {} = {} at {} = {}",
                s.label,
                l.y_name,
                with_unit(&l.y_name, *v),
                l.x_name,
                with_unit(&l.x_name, s.x[k])
            ))
        })
        .collect();
    parts.join("; ")
}

/// Time histories of `y` from `respmap simulate` files, one curve per file.
pub fn history(files: &[(PathBuf, String)], y: &str) -> Result<Lines> {
    let mut series = vec![];
    let mut title = String::new();
    for (path, lab) in files {
        let m = MapFile::read(path)?;
        if m.data.columns.first().map(|c| c.name.as_str()) != Some("t") {
            return Err(Error::file(
                path,
                "not a time history (no t column first); write one with respmap simulate --out FILE.parquet",
            ));
        }
        if title.is_empty() {
            title = format!("{}: {y}", m.name);
        }
        series.push(Series {
            label: lab.clone(),
            x: f64s(&m, "FILE", "t")?,
            y: f64s(&m, "--y", y)?,
        });
    }
    Ok(Lines {
        title,
        x_name: "t".into(),
        y_name: y.into(),
        log_x: false,
        log_y: false,
        series,
    })
}

/// Gain curves of `output` (zs, acc, travel, tyre) for the plan points `points` of a
/// frequency_curves.parquet file; `map` (frequency.parquet beside it) names the points.
pub fn frf(path: &Path, output: &str, points: &[u64]) -> Result<Lines> {
    let m = MapFile::read(path)?;
    let col = format!("{output}_gain");
    let freq = f64s(&m, "FILE", "freq")?;
    let gain = f64s(&m, "--output", &col)?;
    let point = match &m.column("FILE", "point")?.data {
        ColData::U64(v) => v.clone(),
        _ => return Err(Error::file(path, "its point column is not respmap's")),
    };
    // The design of each point, from the frequency map beside the curves, to label them.
    let beside = path.with_file_name("frequency.parquet");
    let names: BTreeMap<u64, String> = match MapFile::read(&beside) {
        Ok(fm) => describe_points(&fm),
        Err(_) => BTreeMap::new(),
    };
    let mut series = vec![];
    for &p in points {
        let rows: Vec<usize> = (0..point.len()).filter(|&r| point[r] == p).collect();
        if rows.is_empty() {
            let mut have: Vec<u64> = point.clone();
            have.dedup();
            let shown: Vec<String> = have.iter().take(12).map(|p| p.to_string()).collect();
            return Err(Error::input(
                "--points",
                format!(
                    "point {p} has no curve in {} (points there: {}{})",
                    path.display(),
                    shown.join(", "),
                    if have.len() > 12 { ", …" } else { "" }
                ),
            ));
        }
        series.push(Series {
            label: names
                .get(&p)
                .cloned()
                .unwrap_or_else(|| format!("point {p}")),
            x: rows.iter().map(|&r| freq[r]).collect(),
            y: rows.iter().map(|&r| gain[r]).collect(),
        });
    }
    Ok(Lines {
        title: format!("{}: {col}", m.name),
        x_name: "freq".into(),
        y_name: col,
        log_x: true,
        log_y: true,
        series,
    })
}

/// `point → "b = 220 kg, k2 = 1e4 N/m"` over the design columns that vary in the map.
fn describe_points(m: &MapFile) -> BTreeMap<u64, String> {
    let rows = m.rows();
    let Some(ColData::U64(points)) = m.data.columns.first().map(|c| &c.data) else {
        return BTreeMap::new();
    };
    let varying: Vec<&Column> = DESIGN
        .iter()
        .filter_map(|d| m.data.columns.iter().find(|c| c.name == *d))
        .filter(|c| {
            let mut v: Vec<String> = (0..rows).map(|r| cell(c, r).show()).collect();
            v.sort();
            v.dedup();
            v.len() > 1
        })
        .collect();
    (0..rows)
        .map(|r| {
            // A null is a parameter the point does not use: left out of its label.
            let parts: Vec<String> = varying
                .iter()
                .filter_map(|c| match cell(c, r) {
                    Cell::Num(v) => Some(format!("{} = {}", c.name, with_unit(&c.name, v))),
                    Cell::Text(t) => Some(format!("{} = {t}", c.name)),
                    Cell::Null => None,
                })
                .collect();
            (points[r], parts.join(", "))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn slice_of(f: impl Fn(f64, f64) -> f64, log_y: bool) -> Slice {
        let xs: Vec<f64> = (0..5).map(|i| i as f64 * 0.25).collect();
        let ys: Vec<f64> = if log_y {
            (0..4).map(|j| 10f64.powi(j)).collect()
        } else {
            (0..4).map(|j| j as f64).collect()
        };
        let mut z = vec![];
        for y in &ys {
            for x in &xs {
                z.push(Some(f(*x, *y)));
            }
        }
        Slice {
            title: "t".into(),
            x: Axis::new("b", xs),
            y: Axis::new("k2", ys),
            z_name: "zs_peak".into(),
            z,
            fixed: vec![],
        }
    }

    #[test]
    fn contour_of_a_plane_is_the_straight_level_line() {
        let s = slice_of(|x, _| x, false);
        let segs = contour(&s, 0.6);
        assert_eq!(segs.len(), 3, "one segment per row of cells");
        for sg in &segs {
            for p in sg {
                assert!((p.0 - 0.6).abs() < 1e-12, "{p:?}");
            }
        }
        // On a log axis the crossing is interpolated in log10(y): z = log10(y) = 1.5 → y = 10^1.5.
        let s = slice_of(|_, y| y.log10(), true);
        for sg in contour(&s, 1.5) {
            for p in sg {
                assert!((p.1 - 10f64.powf(1.5)).abs() < 1e-9, "{p:?}");
            }
        }
    }

    #[test]
    fn log_axes_are_detected_from_the_grid() {
        assert!(Axis::new("k2", vec![1e3, 1e4, 1e5]).log);
        assert!(!Axis::new("b", vec![0.0, 500.0, 1000.0]).log);
        assert!(!Axis::new("c", vec![800.0, 944.0, 1500.0]).log);
        let e = Axis::new("k2", vec![1e3, 1e4, 1e5]).edges();
        assert!((e[1] - 10f64.powf(3.5)).abs() < 1e-6 && (e[0] - 10f64.powf(2.5)).abs() < 1e-9);
    }

    #[test]
    fn best_point_and_numbers() {
        let s = slice_of(|x, y| (x - 0.5).powi(2) + (y - 2.0).powi(2), false);
        assert_eq!(best(&s, false), Some((2, 2, 0.0)));
        assert_eq!(best(&s, true).map(|b| (b.0, b.1)), Some((0, 0)));
        assert_eq!(num(0.028281234), "0.02828");
        assert_eq!(num(50118.7), "50119");
        assert_eq!(num(1e6), "1e6");
        assert_eq!(num(2.5e-4), "2.5e-4");
        assert_eq!(
            nice_ticks(0.0281, 0.0402, 8),
            vec![0.03, 0.032, 0.034, 0.036, 0.038, 0.04]
        );
        assert_eq!(
            Scale {
                lo: 0.3,
                hi: 30.0,
                log: true
            }
            .ticks(10),
            vec![0.5, 1.0, 2.0, 5.0, 10.0, 20.0]
        );
    }
}
