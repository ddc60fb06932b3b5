//! Line charts: time histories from `respmap simulate` files and FRF gain curves from
//! `frequency_curves.parquet`.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::prelude::*;

use super::scale::Scale;
use super::{err, render, Drawn, Units, AXIS, TICK, TITLE};
use crate::error::{Error, Result};
use crate::io::parquet::{ColData, Column};
use crate::report::map_file::{cell, Cell, MapFile};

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
    /// The units of x and y (the files').
    pub units: Units,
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
    // A log axis spans whole decades, so that every decade the curves reach has a labelled
    // tick at both ends (a peak of 5.7 reads between the ticks 1 and 10, not above the last).
    let (y0, y1) = if l.log_y {
        (
            10f64.powf(y0.log10().floor()),
            10f64.powf((y1 * LOG_HEADROOM).log10().ceil()),
        )
    } else {
        (y0, y1)
    };
    // The legend sits in a band of its own under the axes, never over the data.
    let (_, h) = root.dim_in_pixel();
    let band = LEGEND_PAD + LEGEND_ROW * l.series.len() as u32;
    let (root, legend) = root.split_vertically(h.saturating_sub(band) as i32);
    let root = &root;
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
        .x_desc(l.units.label(&l.x_name))
        .y_desc(l.units.label(&l.y_name))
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
            .map_err(err)?;
        let y = (LEGEND_PAD / 2 + LEGEND_ROW * k as u32 + LEGEND_ROW / 2) as i32;
        legend
            .draw(&PathElement::new(
                vec![(LEGEND_X, y), (LEGEND_X + 28, y)],
                c.stroke_width(3),
            ))
            .map_err(err)?;
        legend
            .draw(&Text::new(
                legend_text(l, s),
                (LEGEND_X + 38, y - 8),
                TICK.into_font(),
            ))
            .map_err(err)?;
    }
    Ok(())
}

/// A curve's legend entry: its label, and on a log–log chart (gain curves) its peak as a
/// number, which a log axis cannot be read to.
fn legend_text(l: &Lines, s: &Series) -> String {
    if !(l.log_x && l.log_y) {
        return s.label.clone();
    }
    let peak =
        s.y.iter()
            .enumerate()
            .filter(|(_, v)| v.is_finite())
            .max_by(|a, b| a.1.total_cmp(b.1));
    match peak {
        Some((k, v)) => format!(
            "{}: peak {} at {}",
            s.label,
            l.units.with_unit(&l.y_name, *v),
            l.units.with_unit(&l.x_name, s.x[k])
        ),
        None => s.label.clone(),
    }
}

/// Room above the highest curve on a log axis, as a factor.
const LOG_HEADROOM: f64 = 1.2;
/// The legend band under the axes: a row per curve, pixels.
const LEGEND_ROW: u32 = 22;
const LEGEND_PAD: u32 = 12;
/// The left edge of the legend's swatches, pixels.
pub(crate) const LEGEND_X: i32 = 110;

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
                l.units.with_unit(&l.y_name, *v),
                l.x_name,
                l.units.with_unit(&l.x_name, s.x[k])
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
        units: Units::default(),
    })
}

/// The front of a `pareto.parquet` (`respmap optimize --pareto A,B`): the refined points
/// that ended feasible, and the grid's front points they started from, B against A.
/// Returns the chart and the two metrics' names.
pub fn front(path: &Path) -> Result<(Lines, String, String)> {
    let m = MapFile::read(path)?;
    let (a, b) = m
        .data
        .meta
        .get("respmap.pareto")
        .and_then(|v| v.split_once(','))
        .map(|(a, b)| (a.to_string(), b.to_string()))
        .ok_or_else(|| {
            Error::file(
                path,
                "not a Pareto front (no respmap.pareto in its metadata); respmap optimize --pareto A,B writes one",
            )
        })?;
    let feasible: Vec<bool> = match &m.column("FILE", "feasible")?.data {
        ColData::Bool(v) => v.iter().map(|x| x.unwrap_or(false)).collect(),
        _ => return Err(Error::file(path, "its feasible column is not respmap's")),
    };
    let keep = |v: Vec<f64>| -> Vec<f64> {
        v.into_iter()
            .zip(&feasible)
            .filter(|(_, f)| **f)
            .map(|(x, _)| x)
            .collect()
    };
    let sorted = |x: Vec<f64>, y: Vec<f64>| {
        let mut p: Vec<(f64, f64)> = x.into_iter().zip(y).collect();
        p.sort_by(|u, v| u.0.total_cmp(&v.0));
        p.into_iter().unzip::<f64, f64, Vec<f64>, Vec<f64>>()
    };
    let (rx, ry) = sorted(keep(f64s(&m, "FILE", &a)?), keep(f64s(&m, "FILE", &b)?));
    let (gx, gy) = sorted(
        f64s(&m, "FILE", "start_objective")?,
        f64s(&m, "FILE", &format!("start_{b}"))?,
    );
    let lines = Lines {
        title: format!("{}: Pareto front of {a} and {b}", m.name),
        x_name: a.clone(),
        y_name: b.clone(),
        log_x: false,
        log_y: false,
        series: vec![
            Series {
                label: "refined between grid points".into(),
                x: rx,
                y: ry,
            },
            Series {
                label: "grid points it started from".into(),
                x: gx,
                y: gy,
            },
        ],
        units: m.units.clone(),
    };
    Ok((lines, a, b))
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
        let x: Vec<f64> = rows.iter().map(|&r| freq[r]).collect();
        let y: Vec<f64> = rows.iter().map(|&r| gain[r]).collect();
        let name = names
            .get(&p)
            .cloned()
            .filter(|n| !n.is_empty())
            .unwrap_or_else(|| format!("point {p}"));
        series.push(Series { label: name, x, y });
    }
    let all: Vec<usize> = (0..m.rows()).collect();
    Ok(Lines {
        title: format!("{}: {col} · {}", m.name, super::title::context(&m, &all)),
        x_name: "freq".into(),
        y_name: col,
        log_x: true,
        log_y: true,
        series,
        units: m.units.clone(),
    })
}

/// `point → "b = 220 kg, k2 = 1e4 N/m"` over the design columns that vary in the map.
fn describe_points(m: &MapFile) -> BTreeMap<u64, String> {
    let rows = m.rows();
    let Some(ColData::U64(points)) = m.data.columns.first().map(|c| &c.data) else {
        return BTreeMap::new();
    };
    let varying: Vec<&Column> = m
        .design_columns()
        .into_iter()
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
                    Cell::Num(v) => Some(format!("{} = {}", c.name, m.units.with_unit(&c.name, v))),
                    Cell::Text(t) => Some(format!("{} = {t}", c.name)),
                    Cell::Null => None,
                })
                .collect();
            (points[r], parts.join(", "))
        })
        .collect()
}
