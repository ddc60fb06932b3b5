//! The heat map: one metric over two swept axes, every other design column fixed, with a
//! colour bar, iso-lines by marching squares and the best point marked.

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;

use super::scale::{nice_ticks, Axis, Scale};
use super::{err, num, render, Drawn, Units, AXIS, TICK, TITLE};
use crate::error::{Error, Result};
use crate::report::map_file::{cell, filter_rows, show_values, Cell, MapFile};
use crate::report::parquet::{ColData, Column};

/// Diagonals per hatched cell, plus one.
const HATCH_LINES: usize = 6;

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
    /// The units of x, y and z (the map's).
    pub units: Units,
    /// The hatched cells: a metric's name and, per cell, whether it is above zero there.
    pub marked: Option<(String, Vec<bool>)>,
}

/// Takes the slice of `map` for the chart: z over x and y where every `wheres` holds. Any
/// other design column that still varies is an error asking for a `--where`.
pub fn slice(
    map: &MapFile,
    x: &str,
    y: &str,
    z: &str,
    wheres: &[(String, String)],
    mark: Option<&str>,
) -> Result<Slice> {
    let xc = map.column("--x", x)?;
    let yc = map.column("--y", y)?;
    let zc = map.column("--z", z)?;
    let mc = mark.map(|m| map.column("--mark", m)).transpose()?;
    if !matches!(zc.data, ColData::F64(_) | ColData::I64(_) | ColData::U64(_)) {
        return Err(Error::input("--z", format!("{z} is not a numeric column")));
    }
    if map.rows() == 0 {
        return Err(Error::file(
            &map.path,
            "the map has no rows: there is nothing to draw (was its run empty?)",
        ));
    }
    let keep = filter_rows(map, (0..map.rows()).collect(), wheres)?;
    // Every design column other than x and y must now hold one value in each cell (a column
    // that follows the axes, as a profile's horizon follows its speed, is no other dimension).
    let fixed: Vec<String> = wheres.iter().map(|(k, v)| format!("{k} = {v}")).collect();
    let at = |r: usize| (cell(xc, r).show(), cell(yc, r).show());
    for c in map.design_columns() {
        let name = c.name.as_str();
        if name == x || name == y {
            continue;
        }
        let mut seen: std::collections::HashMap<(String, String), String> = Default::default();
        let follows = keep
            .iter()
            .all(|&r| seen.entry(at(r)).or_insert_with(|| cell(c, r).show()) == &cell(c, r).show());
        let vals: Vec<Cell> = keep.iter().map(|&r| cell(c, r)).collect();
        let distinct = show_values(&vals);
        if distinct.len() > 1 && !follows {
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
                Cell::Null => Err(Error::input(
                    key,
                    format!(
                        "{} is null in a row here: that row's job does not read it (a law that does not use it, a layout without it, or the frequency job, which reads c only); fix the rows with --where (e.g. law or layout) or pick an axis the job reads",
                        c.name
                    ),
                )),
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
    let mut marked = vec![false; zs.len()];
    let status = map.data.columns.iter().find(|c| c.name == "status");
    for (k, &r) in keep.iter().enumerate() {
        let i = ax.values.partition_point(|v| *v < xs[k]);
        let j = ay.values.partition_point(|v| *v < ys[k]);
        let ok = !matches!(status, Some(s) if cell(s, r) != Cell::Text("ok".into()));
        if let (true, Some(mc)) = (ok, mc) {
            marked[j * nx + i] = matches!(cell(mc, r), Cell::Num(v) if v > 0.0);
        }
        if let (true, Cell::Num(v)) = (ok, cell(zc, r)) {
            if !v.is_finite() {
                return Err(Error::file(
                    &map.path,
                    format!("{z} is {v} in row {r}, whose status is ok: respmap never writes that, so the file is damaged or not respmap's; rerun its spec"),
                ));
            }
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
        units: map.units.clone(),
        marked: mark.map(|m| (m.to_string(), marked)),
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
        s.units.with_unit(&s.z_name, v),
        s.x.name,
        s.units.with_unit(&s.x.name, s.x.values[i]),
        s.y.name,
        s.units.with_unit(&s.y.name, s.y.values[j])
    ))
}

/// Marching squares: the segments of the level `level` over the grid of cell centres.
pub(super) fn contour(s: &Slice, level: f64) -> Vec<[(f64, f64); 2]> {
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
        .x_desc(s.units.label(&s.x.name))
        .y_desc(s.units.label(&s.y.name))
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
    let mut foot_text = vec![];
    if let Some((name, marked)) = &s.marked {
        // Hatching: diagonals across each marked cell, in the plot's own fractions.
        let (sx, sy) = (s.x.scale(), s.y.scale());
        let back = |sc: &Scale, t: f64| if sc.log { 10f64.powf(t) } else { t };
        let mut lines = vec![];
        for (k, _) in marked.iter().enumerate().filter(|(_, m)| **m) {
            let (i, j) = (k % nx, k / nx);
            let (x0, x1) = (sx.t(ex[i]), sx.t(ex[i + 1]));
            let (y0, y1) = (sy.t(ey[j]), sy.t(ey[j + 1]));
            for q in 1..HATCH_LINES {
                let f = q as f64 / HATCH_LINES as f64;
                // From the left or bottom edge to the top or right edge, at 45° in cell units.
                let (a, b) = if f <= 0.5 {
                    (
                        (x0, y0 + 2.0 * f * (y1 - y0)),
                        (x0 + 2.0 * f * (x1 - x0), y0),
                    )
                } else {
                    let g = 2.0 * f - 1.0;
                    ((x0 + g * (x1 - x0), y1), (x1, y0 + g * (y1 - y0)))
                };
                lines.push(vec![
                    (back(&sx, a.0), back(&sy, a.1)),
                    (back(&sx, b.0), back(&sy, b.1)),
                ]);
            }
        }
        chart
            .draw_series(
                lines
                    .into_iter()
                    .map(|l| PathElement::new(l, WHITE.mix(0.8).stroke_width(1))),
            )
            .map_err(err)?;
        foot_text.push(format!("hatched: {name} > 0"));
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
            foot_text.insert(0, format!("× {}", best_text(s, max).unwrap_or_default()));
        }
    }
    if !foot_text.is_empty() {
        foot.draw(&Text::new(foot_text.join("   "), (20, 8), AXIS.into_font()))
            .map_err(err)?;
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
        s.units.label(&s.z_name),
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
