//! `respmap optimize`: the constrained optimum between grid points, searched from the best
//! feasible grid points of the spec's map on the same job that wrote the map.

use std::path::Path;

use super::best::best_map;
use super::{load, pool, say, OptimizeArgs};
use crate::error::{Error, Result};
use crate::io::parquet::{ColData, ParquetOut};
use crate::jobs::gradient::{gradient_columns, names_of};
use crate::jobs::optimize::{best_of, optimum_columns, violation, Method, Problem, Var};
use crate::jobs::search::solve;
use crate::plan::{AxisValues, Plan, DEFAULT_MAX_POINTS};
use crate::report::best::{metric, Bound};
use crate::report::chart::num;
use crate::report::map_file::MapFile;

/// A parameter is at its bound when it is within this fraction of its range of it.
const AT_BOUND: f64 = 1e-6;
/// A constraint is active when the metric is within this fraction of its bound.
const ACTIVE: f64 = 1e-6;

/// The optimised parameters: the numeric swept axes named by `--over` (default: every numeric
/// axis with two values or more), their ends as bounds, log-scaled where the axis is.
fn vars_of(plan: &Plan, over: &[String]) -> Result<Vec<Var>> {
    let numeric: Vec<(String, usize, &Vec<f64>, bool)> = plan
        .axes
        .iter()
        .filter_map(|a| {
            let (slot, v) = match &a.values {
                AxisValues::Param(q, v) => (q.index(), v),
                AxisValues::Own(slot, _, v) => (*slot, v),
                _ => return None,
            };
            Some((a.key.clone(), slot, v, a.spacing == "log"))
        })
        .collect();
    let names: Vec<&str> = numeric.iter().map(|n| n.0.as_str()).collect();
    let chosen: Vec<&(String, usize, &Vec<f64>, bool)> = if over.is_empty() {
        numeric.iter().filter(|n| n.2.len() > 1).collect()
    } else {
        over.iter()
            .map(|o| {
                numeric.iter().find(|n| &n.0 == o).ok_or_else(|| {
                    Error::input(
                        "--over",
                        format!(
                            "{o:?} is not a numeric axis of the spec's [sweep]; its numeric axes are {}",
                            if names.is_empty() { "none".into() } else { names.join(", ") }
                        ),
                    )
                })
            })
            .collect::<Result<_>>()?
    };
    if chosen.is_empty() {
        return Err(Error::input(
            "--over",
            "the spec's [sweep] has no numeric axis with two values or more: sweep the parameters to optimise over their bounds",
        ));
    }
    chosen
        .into_iter()
        .map(|(name, slot, v, log)| {
            let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            if hi.partial_cmp(&lo) != Some(std::cmp::Ordering::Greater) {
                return Err(Error::input(
                    "--over",
                    format!("{name} spans no interval ({} … {}): sweep it over two values or more to give it bounds", num(lo), num(hi)),
                ));
            }
            if *log && lo <= 0.0 {
                return Err(Error::input(
                    "--over",
                    format!("{name} is log-spaced but reaches {}: its bounds must be positive", num(lo)),
                ));
            }
            Ok(Var {
                name: name.clone(),
                slot: *slot,
                lo,
                hi,
                log: *log,
            })
        })
        .collect()
}

/// The starts: the `k` best feasible rows of the map (status ok, every bound held), by the
/// signed objective, ties to the lower plan index. No feasible row is an error naming the
/// closest one (the smallest largest violation).
fn starts(map: &MapFile, problem: &Problem, key: &str, k: usize) -> Result<Vec<usize>> {
    let obj = metric(map, key, &problem.objective)?;
    let cols: Vec<Vec<Option<f64>>> = problem
        .bounds
        .iter()
        .map(|b| metric(map, "--subject-to", &b.metric))
        .collect::<Result<_>>()?;
    let ok: Vec<bool> = match &map.column("status", "status")?.data {
        ColData::Str(s) => s.iter().map(|v| v.as_deref() == Some("ok")).collect(),
        _ => vec![true; map.rows()],
    };
    let worst = |r: usize| -> f64 {
        problem
            .bounds
            .iter()
            .zip(&cols)
            .map(|(b, c)| c[r].map_or(f64::INFINITY, |x| violation(b, x)))
            .fold(f64::NEG_INFINITY, f64::max)
    };
    let holds = |r: usize| {
        problem
            .bounds
            .iter()
            .zip(&cols)
            .all(|(b, c)| c[r].is_some_and(|x| b.holds(x)))
    };
    let mut rows: Vec<usize> = (0..map.rows())
        .filter(|&r| ok[r] && obj[r].is_some() && holds(r))
        .collect();
    if rows.is_empty() {
        let closest = (0..map.rows())
            .filter(|&r| ok[r])
            .min_by(|&a, &b| worst(a).total_cmp(&worst(b)).then(a.cmp(&b)));
        let bounds: Vec<String> = problem.bounds.iter().map(Bound::to_string).collect();
        let near = match closest {
            Some(r) => {
                let vals: Vec<String> = problem
                    .bounds
                    .iter()
                    .zip(&cols)
                    .map(|(b, c)| format!("{} = {}", b.metric, c[r].map_or("null".into(), num)))
                    .collect();
                format!("; the closest is row {r}, with {}", vals.join(", "))
            }
            None => "; no row of the map is ok".into(),
        };
        return Err(Error::input(
            "--subject-to",
            format!(
                "no grid point of {} satisfies {}{near}: loosen the bound or widen the sweep",
                map.path.display(),
                bounds.join(", ")
            ),
        ));
    }
    let sign = if problem.maximize { -1.0 } else { 1.0 };
    rows.sort_by(|&a, &b| {
        let f = |r: usize| sign * obj[r].unwrap_or(f64::NAN);
        f(a).total_cmp(&f(b)).then(a.cmp(&b))
    });
    rows.truncate(k);
    Ok(rows)
}

/// `problem` with `--method`: SLSQP needs the sensitivities of the objective and of every
/// bounded metric.
pub(super) fn with_method(plan: &Plan, mut problem: Problem, method: &str) -> Result<Problem> {
    if method != "slsqp" {
        return Ok(problem);
    }
    let names = names_of(plan, &problem).ok_or_else(|| {
        Error::input(
            "--method",
            format!(
                "slsqp runs on exact gradients, which the {} job does not have; use cobyla",
                problem.stem
            ),
        )
    })?;
    let metrics =
        std::iter::once(&problem.objective).chain(problem.bounds.iter().map(|b| &b.metric));
    for m in metrics {
        if !names.contains(m) {
            return Err(Error::input(
                "--method",
                format!("slsqp needs the gradient of {m}, which the job does not give (it gives {}); use cobyla", names.join(", ")),
            ));
        }
    }
    problem.method = Method::Slsqp;
    Ok(problem)
}

/// The unit of column `name` in a `name=unit;…` text.
fn unit_in<'a>(units: &'a str, name: &str) -> Option<&'a str> {
    units
        .split(';')
        .find_map(|kv| kv.split_once('=').filter(|(k, _)| *k == name))
        .map(|(_, u)| u)
}

/// `name=unit;…` for `optimum.parquet`: the job's columns, and the objective's for
/// `objective` and `start_objective`.
fn units_of(plan: &Plan, stem: &str, objective: &str) -> String {
    let mut text = crate::jobs::files::units_text(plan, stem);
    if let Some(u) = unit_in(&text, objective).map(str::to_string) {
        text.push_str(&format!(";objective={u};start_objective={u}"));
    }
    text
}

/// `d{m}_d{p}=unit;…`: each sensitivity column's unit, the metric's over the parameter's.
fn gradient_units(plan: &Plan, problem: &Problem, cols: &[crate::io::parquet::Column]) -> String {
    let units = crate::jobs::files::units_text(plan, problem.stem);
    let unit = |name: &str| unit_in(&units, name).unwrap_or("1").to_string();
    cols.iter()
        .filter_map(|c| {
            let (m, p) = c.name.strip_prefix('d')?.rsplit_once("_d")?;
            let per = unit(p);
            let per = if per.contains('/') {
                format!("({per})")
            } else {
                per
            };
            Some(format!("{}={}/{per}", c.name, unit(m)))
        })
        .collect::<Vec<_>>()
        .join(";")
}

/// Writes `dest` (`optimum.parquet` or `pareto.parquet`; staged, renamed into place) with the
/// plan's provenance and `extra` metadata, and reads it back for the report.
pub(super) fn write_optimum(
    plan: &Plan,
    stem: &str,
    objective: &str,
    cols: &[crate::io::parquet::Column],
    dest: &Path,
    extra: &[(&'static str, String)],
    more_units: Option<String>,
) -> Result<MapFile> {
    let mut meta = crate::jobs::files::base_meta(plan);
    let mut units = units_of(plan, stem, objective);
    if let Some(u) = more_units.filter(|u| !u.is_empty()) {
        units = format!("{units};{u}");
    }
    meta.push(("respmap.units", units));
    meta.push(("respmap.map", stem.to_string()));
    meta.extend(extra.iter().cloned());
    if let Some(dir) = dest.parent() {
        std::fs::create_dir_all(dir)
            .map_err(|e| Error::file_because(dir, "cannot create the folder", e))?;
    }
    let mut w = ParquetOut::create(dest, cols, &meta)?;
    w.write_group(cols)?;
    w.finish()?;
    MapFile::read(dest)
}

/// Which parameters sit at a bound and which constraints hold with equality at the answer.
fn active_text(problem: &Problem, map: &MapFile, r: usize) -> Result<String> {
    let mut parts = vec![];
    for v in &problem.vars {
        let x = metric(map, "--over", &v.name)?[r].unwrap_or(f64::NAN);
        let u = v.unit(x);
        if u <= AT_BOUND {
            parts.push(format!("{} at its lower bound {}", v.name, num(v.lo)));
        } else if u >= 1.0 - AT_BOUND {
            parts.push(format!("{} at its upper bound {}", v.name, num(v.hi)));
        }
    }
    for b in &problem.bounds {
        let x = metric(map, "--subject-to", &b.metric)?[r].unwrap_or(f64::NAN);
        if violation(b, x).abs() <= ACTIVE {
            parts.push(format!("{b} active"));
        }
    }
    Ok(if parts.is_empty() {
        "no bound or constraint active: an interior optimum".into()
    } else {
        parts.join("; ")
    })
}

/// What every search of a spec shares: its plan, the map the starts come from (and its job),
/// the bounds of `--subject-to` and the parameters of `--over`.
pub(super) struct Setup {
    pub plan: Plan,
    pub stem: &'static str,
    pub map: MapFile,
    pub bounds: Vec<Bound>,
    pub vars: Vec<Var>,
}

impl Setup {
    pub(super) fn new(a: &OptimizeArgs) -> Result<Setup> {
        let plan = load(&a.spec, DEFAULT_MAX_POINTS)?;
        let file = best_map(&a.spec, a.map.as_deref(), &a.out)?;
        let stem: &'static str = match file.file_stem().and_then(|s| s.to_str()) {
            Some("rms") => "rms",
            Some("frequency") => "frequency",
            _ => "time",
        };
        let bounds = a
            .goal
            .subject_to
            .iter()
            .map(|s| Bound::parse(s))
            .collect::<Result<_>>()?;
        let vars = vars_of(&plan, &a.over)?;
        Ok(Setup {
            map: MapFile::read_map(&file)?,
            plan,
            stem,
            bounds,
            vars,
        })
    }

    /// The plan's grid point of map row `r`.
    pub(super) fn point_of(&self, r: usize) -> Result<crate::plan::Point> {
        let index = metric(&self.map, "point", "point")?;
        Ok(self.plan.point(index[r].unwrap_or(0.0) as u64))
    }
}

pub(super) fn optimize(a: OptimizeArgs) -> Result<()> {
    if a.starts == 0 {
        return Err(Error::input("--starts", "must be at least 1"));
    }
    let (objective, maximize) = match (&a.goal.minimize, &a.goal.maximize) {
        (Some(m), None) => (m.clone(), false),
        (None, Some(m)) => (m.clone(), true),
        _ => {
            return Err(Error::input(
                "--minimize",
                "say what to optimise: --minimize METRIC, --maximize METRIC or --pareto M1,M2",
            ))
        }
    };
    let Setup {
        plan,
        stem,
        map,
        bounds,
        vars,
    } = Setup::new(&a)?;
    let key = if maximize { "--maximize" } else { "--minimize" };
    let problem = Problem {
        stem,
        objective,
        maximize,
        bounds,
        vars,
        evaluations: a.max_evaluations,
        method: Method::Cobyla,
    };
    let problem = with_method(&plan, problem, &a.method)?;
    let rows = starts(&map, &problem, key, a.starts)?;
    let index = metric(&map, "point", "point")?;
    let points: Vec<_> = rows
        .iter()
        .map(|&r| plan.point(index[r].unwrap_or(0.0) as u64))
        .collect();
    let grid_best = metric(&map, key, &problem.objective)?[rows[0]].unwrap_or(f64::NAN);
    let started = std::time::Instant::now();
    let shared = crate::jobs::run::Shared::new(&plan);
    let results = pool(a.threads)?.install(|| solve(&plan, &shared, &problem, &points));
    crate::jobs::host::check()?;
    let wall = started.elapsed().as_secs_f64();
    let conds: Vec<String> = problem.bounds.iter().map(Bound::to_string).collect();
    let over: Vec<&str> = problem.vars.iter().map(|v| v.name.as_str()).collect();
    let selection = format!(
        "{} {}{} over {} from {} grid points",
        if maximize { "maximize" } else { "minimize" },
        problem.objective,
        if conds.is_empty() {
            String::new()
        } else {
            format!(" subject to {}", conds.join(", "))
        },
        over.join(", "),
        points.len()
    );
    let dest = a.out.join(&plan.name).join("optimum.parquet");
    let mut cols = optimum_columns(&results);
    let extra = vec![("respmap.selection", selection.clone())];
    let mut more_units = None;
    if a.gradient {
        let g = gradient_columns(&plan, &shared, &problem, &results).ok_or_else(|| {
            Error::input(
                "--gradient",
                format!("exact sensitivities are computed for the [rms] job and the linear frequency job's peaks; this search runs the {} job", if stem == "frequency" { "periodic frequency" } else { stem }),
            )
        })?;
        more_units = Some(gradient_units(&plan, &problem, &g));
        cols.extend(g);
    }
    let out = write_optimum(
        &plan,
        stem,
        &problem.objective,
        &cols,
        &dest,
        &extra,
        more_units,
    )?;
    let evaluations: u64 = results.iter().map(|r| r.evaluations).sum();
    let mut text = format!(
        "{selection}: {evaluations} evaluations in {:.2} s, written to {}\n",
        wall,
        dest.display()
    );
    match best_of(&problem, &results) {
        Some(b) => {
            let r = &results[b];
            let f = r.objective.unwrap_or(f64::NAN);
            text.push_str(&format!(
                "the best is start {b} (from grid point {}), {}:\n",
                r.start.index,
                if r.converged {
                    "converged"
                } else {
                    "not converged"
                }
            ));
            text.push_str(&crate::report::best::describe_row(&out, b));
            let gain = if maximize {
                f - grid_best
            } else {
                grid_best - f
            };
            text.push_str(&format!(
                "{} = {} against the grid's best {} ({:.3} % better)\n",
                problem.objective,
                out.units.with_unit(&problem.objective, f),
                out.units.with_unit(&problem.objective, grid_best),
                100.0 * gain / grid_best.abs()
            ));
            text.push_str(&format!("{}\n", active_text(&problem, &out, b)?));
        }
        None => text.push_str(
            "no start ended feasible: the answers are in the file, each with its stop reason\n",
        ),
    }
    say(&text)
}
