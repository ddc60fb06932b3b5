//! `respmap optimize --pareto A,B --points N`: the front between two metrics (both
//! minimised) refined between grid points by ε-constraint solves — min A subject to
//! B ≤ ε and the `--subject-to` bounds, for N levels of ε across the grid's Pareto set, each
//! started from the grid's front point best for its level — to `<out>/<name>/pareto.parquet`.

use super::optimize::{with_method, write_optimum, Setup};
use super::{pool, say, OptimizeArgs};
use crate::error::{Error, Result};
use crate::io::parquet::{ColData, Column};
use crate::jobs::optimize::{optimum_columns, Problem};
use crate::jobs::search::solve_each;
use crate::report::best::{feasible, metric, pareto, Bound};
use crate::report::chart::num;

/// The ε levels: `n` values from the front's largest B (where A is smallest) to its
/// smallest, evenly spaced; one level where the front is a single point.
pub fn levels(b_lo: f64, b_hi: f64, n: usize) -> Vec<f64> {
    if n == 1 || b_hi <= b_lo {
        return vec![b_hi];
    }
    (0..n)
        .map(|i| {
            if i == n - 1 {
                b_lo
            } else {
                b_hi - (b_hi - b_lo) * i as f64 / (n - 1) as f64
            }
        })
        .collect()
}

pub(super) fn front(a: &OptimizeArgs) -> Result<()> {
    if a.goal.minimize.is_some() || a.goal.maximize.is_some() {
        return Err(Error::input(
            "--pareto",
            "the front minimises its first metric under bounds on the second: drop --minimize/--maximize",
        ));
    }
    if a.pareto.len() != 2 {
        return Err(Error::input(
            "--pareto",
            "name two metrics, both minimised, e.g. --pareto acc_rms,travel_rms",
        ));
    }
    if a.points == 0 {
        return Err(Error::input("--points", "must be at least 1"));
    }
    let s = Setup::new(a)?;
    let (fa, fb) = (&a.pareto[0], &a.pareto[1]);
    let rows = feasible(&s.map, &s.bounds)?;
    let grid = pareto(&s.map, &rows, &a.pareto)?;
    let bv = metric(&s.map, "--pareto", fb)?;
    let b_of = |r: usize| bv[r].unwrap_or(f64::NAN);
    let Some((b_lo, b_hi)) = grid
        .iter()
        .map(|&r| b_of(r))
        .fold(None, |acc: Option<(f64, f64)>, x| {
            Some(acc.map_or((x, x), |(lo, hi)| (lo.min(x), hi.max(x))))
        })
    else {
        return Err(Error::input(
            "--pareto",
            format!("no feasible grid point has both {fa} and {fb}"),
        ));
    };
    let eps = levels(b_lo, b_hi, a.points);
    // The grid's front is sorted by A: a level's start is its first point within the level.
    let mut tasks = vec![];
    let mut start_b = vec![];
    for &e in &eps {
        let r = *grid
            .iter()
            .find(|&&r| b_of(r) <= e)
            .expect("the front's smallest B is within every level");
        let mut bounds = s.bounds.clone();
        bounds.push(Bound {
            metric: fb.clone(),
            op: "<=",
            value: e,
        });
        let problem = Problem {
            stem: s.stem,
            objective: fa.clone(),
            maximize: false,
            bounds,
            vars: s.vars.clone(),
            evaluations: a.max_evaluations,
            method: crate::jobs::optimize::Method::Cobyla,
        };
        let problem = with_method(&s.plan, problem, &a.method)?;
        tasks.push((problem, s.point_of(r)?));
        start_b.push(b_of(r));
    }
    let started = std::time::Instant::now();
    let shared = crate::jobs::run::Shared::new(&s.plan);
    let results = pool(a.threads)?.install(|| solve_each(&s.plan, &shared, &tasks));
    crate::jobs::host::check()?;
    let wall = started.elapsed().as_secs_f64();
    let mut cols = optimum_columns(&results);
    cols.push(Column::new(
        "epsilon",
        false,
        ColData::F64(eps.iter().map(|&e| Some(e)).collect()),
    ));
    cols.push(Column::new(
        &format!("start_{fb}"),
        false,
        ColData::F64(start_b.iter().map(|&x| Some(x)).collect()),
    ));
    let conds: Vec<String> = s.bounds.iter().map(Bound::to_string).collect();
    let selection = format!(
        "pareto {fa},{fb}{}: min {fa} s.t. {fb} <= epsilon at {} levels from {} grid points of the front",
        if conds.is_empty() {
            String::new()
        } else {
            format!(" subject to {}", conds.join(", "))
        },
        eps.len(),
        grid.len()
    );
    let dest = a.out.join(&s.plan.name).join("pareto.parquet");
    let out = write_optimum(
        &s.plan,
        s.stem,
        fa,
        &cols,
        &dest,
        &[
            ("respmap.selection", selection.clone()),
            ("respmap.pareto", format!("{fa},{fb}")),
        ],
        None,
    )?;
    let evaluations: u64 = results.iter().map(|r| r.evaluations).sum();
    let mut text = format!(
        "{selection}: {evaluations} evaluations in {wall:.2} s, written to {}\n",
        dest.display()
    );
    let (av, bw) = (metric(&out, fa, fa)?, metric(&out, fb, fb)?);
    for (i, r) in results.iter().enumerate() {
        text.push_str(&format!(
            "  {fb} <= {:<12} {fa} {:<14} {fb} {:<14} grid {:<12}{}{}\n",
            num(eps[i]),
            out.units.with_unit(fa, av[i].unwrap_or(f64::NAN)),
            out.units.with_unit(fb, bw[i].unwrap_or(f64::NAN)),
            out.units.with_unit(fa, r.start_objective),
            if r.feasible { "" } else { " infeasible" },
            if r.converged { "" } else { " not converged" },
        ));
    }
    say(&text)
}
