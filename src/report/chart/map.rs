//! The heat map: one metric over two swept axes, every other design column fixed, with a
//! colour bar, iso-lines by marching squares and the best point marked.

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;

use super::scale::{nice_ticks, Axis, Scale};
use super::{err, num, render, Drawn, Units, AXIS, TICK, TITLE};
use crate::error::{Error, Result};
use crate::io::parquet::{ColData, Column};
use crate::report::best::{feasible, Bound};
use crate::report::map_file::{cell, filter_rows, show_values, Cell, MapFile};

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
    /// The bounds (`travel_rms<0.011, …`) and, per cell, whether its point breaks one: such
    /// cells are drawn pale and never the best.
    pub infeasible: Option<(String, Vec<bool>)>,
    /// What the rows share: job, law, layout, road ([`super::title::context`]).
    pub context: String,
    /// The colour scale's ends where given, and whether it is log10.
    pub z_min: Option<f64>,
    pub z_max: Option<f64>,
    pub log_z: bool,
}

/// What a map chart shows beyond its axes and metric: fixed values of the other axes, a
/// metric whose cells above zero are hatched, bounds whose infeasible cells are drawn pale
/// (the best marked is then the constrained one), and the colour scale (`--zmin`, `--zmax`,
/// `--log-z`). `plot map` and `[[chart]]` tables build the same view.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct View {
    pub wheres: Vec<(String, String)>,
    pub mark: Option<String>,
    pub subject_to: Vec<Bound>,
    pub z_min: Option<f64>,
    pub z_max: Option<f64>,
    pub log_z: bool,
}

impl View {
    /// Checks the colour scale's options; errors name `key(option)`, the flag or the chart key.
    pub fn check(&self, key: &dyn Fn(&str) -> String) -> Result<()> {
        for (name, v) in [("zmin", self.z_min), ("zmax", self.z_max)] {
            if let Some(v) = v {
                if !v.is_finite() || (self.log_z && v <= 0.0) {
                    return Err(Error::input(
                        key(name),
                        format!(
                            "must be a finite number{} (got {v})",
                            if self.log_z {
                                " > 0 with a log colour scale"
                            } else {
                                ""
                            }
                        ),
                    ));
                }
            }
        }
        if let (Some(a), Some(b)) = (self.z_min, self.z_max) {
            if a >= b {
                return Err(Error::input(
                    key("zmax"),
                    format!("must be above the low end ({a}); got {b}"),
                ));
            }
        }
        Ok(())
    }
}

/// Takes the slice of `map` for the chart: z over x and y where every `wheres` holds. Any
/// other design column that still varies is an error asking for a `--where`.
pub fn slice(map: &MapFile, x: &str, y: &str, z: &str, view: &View) -> Result<Slice> {
    let (wheres, mark) = (&view.wheres[..], view.mark.as_deref());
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
    let mut infeasible = vec![false; zs.len()];
    let meets: Vec<bool> = if view.subject_to.is_empty() {
        vec![true; map.rows()]
    } else {
        let mut m = vec![false; map.rows()];
        for r in feasible(map, &view.subject_to)? {
            m[r] = true;
        }
        m
    };
    let status = map.data.columns.iter().find(|c| c.name == "status");
    for (k, &r) in keep.iter().enumerate() {
        let i = ax.values.partition_point(|v| *v < xs[k]);
        let j = ay.values.partition_point(|v| *v < ys[k]);
        let ok = !matches!(status, Some(s) if cell(s, r) != Cell::Text("ok".into()));
        if let (true, Some(mc)) = (ok, mc) {
            marked[j * nx + i] = matches!(cell(mc, r), Cell::Num(v) if v > 0.0);
        }
        infeasible[j * nx + i] = ok && !meets[r];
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
        infeasible: (!view.subject_to.is_empty()).then(|| {
            let shown: Vec<String> = view.subject_to.iter().map(Bound::to_string).collect();
            (shown.join(", "), infeasible)
        }),
        context: super::title::context(map, &keep),
        z_min: view.z_min,
        z_max: view.z_max,
        log_z: view.log_z,
    })
}

/// The best point of a slice: (i, j, z) at the minimum (`max` false) or maximum among the
/// cells that meet its bounds.
pub fn best(s: &Slice, max: bool) -> Option<(usize, usize, f64)> {
    let nx = s.x.values.len();
    let mut b: Option<(usize, f64)> = None;
    for (k, v) in s.z.iter().enumerate() {
        if s.infeasible.as_ref().is_some_and(|(_, f)| f[k]) {
            continue;
        }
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
    let under = match &s.infeasible {
        Some((b, _)) => format!(" subject to {b}"),
        None => String::new(),
    };
    Some(format!(
        "{} {}{under} = {} at {} = {}, {} = {}",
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

/// The colour scale of a slice: `--zmin`/`--zmax` where given, else the values' range;
/// log10 with `--log-z`. Values outside it take the colour of its nearer end.
struct ZScale {
    lo: f64,
    hi: f64,
    log: bool,
    /// Whether a shown value lies outside [lo, hi].
    clipped: bool,
}

impl ZScale {
    fn of(s: &Slice) -> ZScale {
        let present: Vec<f64> =
            s.z.iter()
                .flatten()
                .copied()
                .filter(|v| !s.log_z || *v > 0.0)
                .collect();
        let (dlo, dhi) = present
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
                (a.min(v), b.max(v))
            });
        let (mut lo, mut hi) = match present.is_empty() {
            true if s.log_z => (1.0, 10.0),
            true => (0.0, 1.0),
            false => (s.z_min.unwrap_or(dlo), s.z_max.unwrap_or(dhi)),
        };
        // One end given beyond every value: the other end meets it (then widens below).
        match (s.z_min, s.z_max) {
            (None, Some(_)) => lo = lo.min(hi),
            (Some(_), None) => hi = hi.max(lo),
            _ => {}
        }
        if hi <= lo {
            if s.log_z {
                (lo, hi) = (lo / 1.01, hi * 1.01);
            } else {
                let d = lo.abs().max(1.0) * 1e-3;
                (lo, hi) = (lo - d, hi + d);
            }
        }
        let clipped = s.z.iter().flatten().any(|&v| v < lo || v > hi);
        ZScale {
            lo,
            hi,
            log: s.log_z,
            clipped,
        }
    }

    fn scale(&self) -> Scale {
        Scale {
            lo: self.lo,
            hi: self.hi,
            log: self.log,
        }
    }

    /// Where `v` falls on the bar, 0 at `lo` and 1 at `hi` (clamped by [`colour`]).
    fn fraction(&self, v: f64) -> f64 {
        let s = self.scale();
        if self.log && v <= 0.0 {
            return 0.0;
        }
        (s.t(v) - s.t(self.lo)) / (s.t(self.hi) - s.t(self.lo))
    }

    /// The iso-line levels: round numbers strictly inside the scale.
    fn levels(&self) -> Vec<f64> {
        let all = if self.log {
            self.scale().ticks(ISO_LINES)
        } else {
            nice_ticks(self.lo, self.hi, ISO_LINES)
        };
        all.into_iter()
            .filter(|l| *l > self.lo && *l < self.hi)
            .collect()
    }
}

/// About how many iso-lines (and colour-bar labels) a map shows.
const ISO_LINES: usize = 8;
/// How much of a cell's colour is kept where it breaks a bound (the rest is white).
const INFEASIBLE_KEEP: f64 = 0.35;

type Plot<'a, DB> = ChartContext<'a, DB, Cartesian2d<Scale, Scale>>;

/// Diagonal hatching across each flagged cell, in the plot's own fractions.
fn hatch<DB: DrawingBackend>(
    chart: &mut Plot<DB>,
    s: &Slice,
    flags: &[bool],
    style: ShapeStyle,
) -> Drawn {
    let (ex, ey) = (s.x.edges(), s.y.edges());
    let nx = s.x.values.len();
    let (sx, sy) = (s.x.scale(), s.y.scale());
    let back = |sc: &Scale, t: f64| if sc.log { 10f64.powf(t) } else { t };
    let mut lines = vec![];
    for (k, _) in flags.iter().enumerate().filter(|(_, m)| **m) {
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
        .draw_series(lines.into_iter().map(|l| PathElement::new(l, style)))
        .map_err(err)?;
    Ok(())
}

/// The cells in colour (grey where the point failed, washed out where it breaks a bound) and
/// the iso-lines of `levels`.
fn draw_cells<DB: DrawingBackend>(chart: &mut Plot<DB>, s: &Slice, z: &ZScale) -> Drawn {
    let (ex, ey) = (s.x.edges(), s.y.edges());
    let nx = s.x.values.len();
    let infeasible = |k: usize| s.infeasible.as_ref().is_some_and(|(_, f)| f[k]);
    let cells = (0..s.z.len()).map(|k| {
        let (i, j) = (k % nx, k / nx);
        let fill = match s.z[k] {
            Some(v) if infeasible(k) => {
                let c = colour(z.fraction(v));
                let wash =
                    |x: u8| (x as f64 * INFEASIBLE_KEEP + 255.0 * (1.0 - INFEASIBLE_KEEP)) as u8;
                RGBColor(wash(c.0), wash(c.1), wash(c.2)).filled()
            }
            Some(v) => colour(z.fraction(v)).filled(),
            None => RGBColor(200, 200, 200).filled(),
        };
        Rectangle::new([(ex[i], ey[j]), (ex[i + 1], ey[j + 1])], fill)
    });
    chart.draw_series(cells).map_err(err)?;
    for l in z.levels() {
        let segs = contour(s, l);
        chart
            .draw_series(
                segs.into_iter()
                    .map(|sg| PathElement::new(sg.to_vec(), BLACK.mix(0.55).stroke_width(1))),
            )
            .map_err(err)?;
    }
    Ok(())
}

/// The colour bar beside the plot, with the iso-line levels and the metric's label.
fn draw_bar<DB: DrawingBackend>(
    bar: &DrawingArea<DB, Shift>,
    s: &Slice,
    z: &ZScale,
    h: u32,
) -> Drawn {
    let mut cb = ChartBuilder::on(bar)
        .margin_top(12)
        .margin_bottom(72)
        .margin_right(8)
        .set_label_area_size(LabelAreaPosition::Right, 80)
        .build_cartesian_2d(0f64..1f64, z.scale())
        .map_err(err)?;
    cb.configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_labels(ISO_LINES)
        .label_style(TICK)
        .draw()
        .map_err(err)?;
    let n = 120;
    let at = |k: usize| {
        let f = k as f64 / n as f64;
        if z.log {
            10f64.powf(z.lo.log10() + f * (z.hi.log10() - z.lo.log10()))
        } else {
            z.lo + (z.hi - z.lo) * f
        }
    };
    cb.draw_series((0..n).map(|k| {
        Rectangle::new(
            [(0.0, at(k)), (1.0, at(k + 1))],
            colour((k as f64 + 0.5) / n as f64).filled(),
        )
    }))
    .map_err(err)?;
    cb.draw_series(
        z.levels()
            .into_iter()
            .map(|l| PathElement::new(vec![(0.0, l), (1.0, l)], BLACK.mix(0.7))),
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
    let mut sub = vec![s.context.clone()];
    if !s.fixed.is_empty() {
        sub.push(format!("at {}", s.fixed.join(", ")));
    }
    let sub: Vec<String> = sub.into_iter().filter(|x| !x.is_empty()).collect();
    top.draw(&Text::new(sub.join("; "), (20, 44), TICK.into_font()))
        .map_err(err)?;
    let z = ZScale::of(s);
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
    draw_cells(&mut chart, s, &z)?;
    let mut foot_text = vec![];
    if let Some((name, marked)) = &s.marked {
        hatch(&mut chart, s, marked, WHITE.mix(0.8).stroke_width(1))?;
        foot_text.push(format!("hatched: {name} > 0"));
    }
    if let Some((bounds, _)) = &s.infeasible {
        foot_text.push(format!("pale: not {bounds}"));
    }
    if z.clipped {
        foot_text.push(format!("colour clipped to {} … {}", num(z.lo), num(z.hi)));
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
    // The best point on the first line of the foot, the legend of the cells on the second.
    let (first, rest) = match (best_max.is_some() && !foot_text.is_empty(), foot_text.len()) {
        (true, _) => (foot_text[0].clone(), foot_text[1..].join("   ")),
        _ => (String::new(), foot_text.join("   ")),
    };
    for (k, line) in [first, rest].iter().filter(|l| !l.is_empty()).enumerate() {
        foot.draw(&Text::new(
            line.clone(),
            (20, 2 + 19 * k as i32),
            TICK.into_font(),
        ))
        .map_err(err)?;
    }
    draw_bar(&bar, s, &z, h)
}

/// Renders a heat map of the slice with iso-lines and a colour bar; `best` marks the
/// minimum (false) or maximum (true) among the cells that meet the bounds.
pub fn plot_map(s: &Slice, best: Option<bool>, out: &Path) -> Result<()> {
    render(
        out,
        (1000, 760),
        |r| draw_map(r, s, best),
        |r| draw_map(r, s, best),
    )
}
