//! The constrained optimum between grid points: one job's metrics at any point of the
//! swept box, run on the same exact paths as the map's rows ([`evaluate`]), and a
//! derivative-free constrained local search (COBYLA) from one start ([`solve_cobyla`]), the
//! rows of `optimum.parquet` and the best of them. The starts are the caller's (the best
//! feasible grid points); [`super::search`] runs them on the worker pool.
//!
//! The search works in unit coordinates u ∈ [0, 1] per parameter (x = lo + u (hi − lo), or
//! x = lo (hi/lo)^u on a log-spaced axis), with the objective divided by its value at the
//! start and each bound `m <= v` as (v − m)/|v| ≥ 0, so that every number the method
//! compares is of order one. A point whose physics fails is a point to stay away from: the
//! search sees [`FAILED_OBJECTIVE`] and every bound broken by one.

use std::cell::RefCell;

use super::point::{run_frequency, run_point, run_random, run_rms};
use super::rows::{own_names, FreqRows, MapRows, RandomRows, RmsRows, StepRows};
use super::run::Shared;
use crate::frequency::FreqScratch;
use crate::io::parquet::{ColData, Column};
use crate::plan::{Plan, Point};
use crate::report::best::Bound;

/// The trust radius at which a start has converged, in unit coordinates: the method has
/// narrowed the optimum to 1e-10 of each parameter's range.
pub const CONVERGED_RADIUS: f64 = 1e-10;
/// The first trust radius, in unit coordinates: a tenth of each range.
pub const FIRST_RADIUS: f64 = 0.1;
/// The trust radius of the second pass from the first pass's answer (the method's linear
/// models are rebuilt around it, which removes a simplex gone flat on the way).
pub const POLISH_RADIUS: f64 = 1e-3;
/// Default evaluations per start (both passes together).
pub const DEFAULT_EVALUATIONS: usize = 2000;
/// A bound holds to this fraction of its value (or absolutely, for a bound at zero).
pub const FEASIBLE_TOL: f64 = 1e-9;
/// The scaled objective the search sees at a point whose physics fails.
pub const FAILED_OBJECTIVE: f64 = 1e6;

/// One optimised parameter: its column name, its slot in a point's values, its bounds and
/// whether the search runs on its logarithm.
#[derive(Clone, Debug, PartialEq)]
pub struct Var {
    pub name: String,
    pub slot: usize,
    pub lo: f64,
    pub hi: f64,
    pub log: bool,
}

impl Var {
    /// The value at unit coordinate u (clamped to the box).
    pub fn at(&self, u: f64) -> f64 {
        let u = u.clamp(0.0, 1.0);
        if u == 1.0 {
            return self.hi;
        }
        if self.log {
            self.lo * (self.hi / self.lo).powf(u)
        } else {
            self.lo + u * (self.hi - self.lo)
        }
    }

    /// The unit coordinate of value x.
    pub fn unit(&self, x: f64) -> f64 {
        let u = if self.log {
            (x / self.lo).ln() / (self.hi / self.lo).ln()
        } else {
            (x - self.lo) / (self.hi - self.lo)
        };
        u.clamp(0.0, 1.0)
    }
}

/// What is optimised: one job's metric, under bounds on its others, over `vars`.
#[derive(Clone, Debug)]
pub struct Problem {
    /// The job whose metrics count: "time", "frequency" or "rms".
    pub stem: &'static str,
    pub objective: String,
    pub maximize: bool,
    pub bounds: Vec<Bound>,
    pub vars: Vec<Var>,
    /// Evaluations allowed per start.
    pub evaluations: usize,
    pub method: Method,
}

/// The local method: COBYLA (derivative-free, every job) or SLSQP on the job's exact
/// sensitivities (the `[rms]` job and the linear frequency job's peaks).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Method {
    Cobyla,
    Slsqp,
}

/// The job's row at one point: the map's columns, one row (status `ok` or the reason).
pub fn evaluate(plan: &Plan, shared: &Shared, stem: &str, p: &Point) -> Vec<Column> {
    let own = own_names(plan);
    match stem {
        "rms" => {
            let mut rows = RmsRows::new(&own);
            if let Some(r) = run_rms(plan, p, &shared.wk) {
                rows.push(plan, p, r);
            }
            rows.take_columns()
        }
        "frequency" => {
            let mut rows = FreqRows::new(&own, plan.periodic());
            if let Some(r) = run_frequency(plan, p, &mut FreqScratch::default()) {
                rows.push(plan, p, r.map(|(m, _)| m));
            }
            rows.take_columns()
        }
        _ if plan.random_time.is_some() => {
            let mut rows = RandomRows::new(&own);
            if let Some(r) = run_random(plan, p, &shared.roads) {
                rows.push(plan, p, r);
            }
            rows.take_columns()
        }
        _ => {
            let mut rows = StepRows::new(&own);
            rows.push(plan, p, &run_point(plan, p));
            rows.take_columns()
        }
    }
}

/// The number in column `name` of a one-row result (None where null, missing or failed).
pub fn value_of(cols: &[Column], name: &str) -> Option<f64> {
    match &cols.iter().find(|c| c.name == name)?.data {
        ColData::F64(v) => v.first().copied().flatten(),
        ColData::I64(v) => v.first().copied().flatten().map(|x| x as f64),
        _ => None,
    }
}

/// The `status` of a one-row result.
pub fn status_of(cols: &[Column]) -> String {
    match cols.iter().find(|c| c.name == "status").map(|c| &c.data) {
        Some(ColData::Str(v)) => v.first().cloned().flatten().unwrap_or_default(),
        _ => "ok".into(),
    }
}

/// How far a bound is from holding, as a fraction of its value (≤ 0 where it holds).
pub fn violation(b: &Bound, x: f64) -> f64 {
    let scale = b.value.abs().max(f64::MIN_POSITIVE);
    match b.op {
        "<" | "<=" => (x - b.value) / scale,
        _ => (b.value - x) / scale,
    }
}

/// One start's answer.
#[derive(Clone, Debug)]
pub struct StartResult {
    /// The grid point the search started from.
    pub start: Point,
    /// Its objective there.
    pub start_objective: f64,
    /// The job's row at the answer.
    pub row: Vec<Column>,
    pub objective: Option<f64>,
    /// Every bound holds (to [`FEASIBLE_TOL`]) and the physics is `ok`.
    pub feasible: bool,
    /// The trust radius reached [`CONVERGED_RADIUS`].
    pub converged: bool,
    pub evaluations: u64,
    /// Why the search stopped, in words.
    pub stop: String,
}

/// One bound as the method asks it: ≥ 0 where it holds.
type Constraint<'a> = dyn Fn(&[f64], &mut ()) -> f64 + 'a;

/// A point's outcome as the search sees it: the scaled objective and constraints.
struct Seen {
    u: Vec<f64>,
    f: f64,
    g: Vec<f64>,
}

/// The point of `start` moved to unit coordinates `u`.
pub(crate) fn moved(problem: &Problem, start: &Point, u: &[f64]) -> Point {
    let mut p = start.clone();
    for (v, &ui) in problem.vars.iter().zip(u) {
        p.values[v.slot] = v.at(ui);
    }
    p
}

/// The signed objective (a maximum is the minimum of its negative).
pub(crate) fn signed(problem: &Problem, x: f64) -> f64 {
    if problem.maximize {
        -x
    } else {
        x
    }
}

/// COBYLA from `start`: two passes, the second from the first's answer (see the module).
pub(crate) fn solve_cobyla(
    plan: &Plan,
    shared: &Shared,
    problem: &Problem,
    start: &Point,
) -> StartResult {
    let first = evaluate(plan, shared, problem.stem, start);
    let f0 = value_of(&first, &problem.objective).unwrap_or(f64::NAN);
    let scale = if f0.is_finite() && f0 != 0.0 {
        f0.abs()
    } else {
        1.0
    };
    let count = RefCell::new(0u64);
    let last: RefCell<Option<Seen>> = RefCell::new(None);
    // COBYLA asks the objective and then each constraint at the same point: one run of the
    // job answers them all.
    let see = |u: &[f64]| -> (f64, Vec<f64>) {
        if let Some(s) = last.borrow().as_ref().filter(|s| s.u == u) {
            return (s.f, s.g.clone());
        }
        if super::host::stopping() {
            // Stopped: the answer is never written; the method ends on cheap refusals.
            return (FAILED_OBJECTIVE, vec![-1.0; problem.bounds.len()]);
        }
        *count.borrow_mut() += 1;
        let row = evaluate(plan, shared, problem.stem, &moved(problem, start, u));
        let ok = status_of(&row) == "ok";
        let obj = value_of(&row, &problem.objective).filter(|x| ok && x.is_finite());
        let (f, g) = match obj {
            Some(x) => (
                signed(problem, x) / scale,
                problem
                    .bounds
                    .iter()
                    .map(|b| {
                        value_of(&row, &b.metric)
                            .filter(|x| x.is_finite())
                            .map_or(-1.0, |x| -violation(b, x))
                    })
                    .collect(),
            ),
            None => (FAILED_OBJECTIVE, vec![-1.0; problem.bounds.len()]),
        };
        *last.borrow_mut() = Some(Seen {
            u: u.to_vec(),
            f,
            g: g.clone(),
        });
        (f, g)
    };
    let objective = |u: &[f64], _: &mut ()| see(u).0;
    let cons: Vec<Box<Constraint>> = (0..problem.bounds.len())
        .map(|k| Box::new(move |u: &[f64], _: &mut ()| see(u).1[k]) as Box<_>)
        .collect();
    let cons_ref: Vec<&dyn cobyla::Func<()>> =
        cons.iter().map(|c| c as &dyn cobyla::Func<()>).collect();
    let n = problem.vars.len();
    let box_ = vec![(0.0, 1.0); n];
    let mut u: Vec<f64> = problem
        .vars
        .iter()
        .map(|v| v.unit(start.values[v.slot]))
        .collect();
    let mut stop = String::new();
    let mut converged = false;
    for radius in [FIRST_RADIUS, POLISH_RADIUS] {
        let left = problem.evaluations.saturating_sub(*count.borrow() as usize);
        if left <= n + 1 {
            stop = format!("evaluation budget ({}) reached", problem.evaluations);
            converged = false;
            break;
        }
        let tols = cobyla::StopTols {
            xtol_abs: vec![CONVERGED_RADIUS; n],
            ..cobyla::StopTols::default()
        };
        let r = cobyla::minimize(
            objective,
            &u,
            &box_,
            &cons_ref,
            (),
            left,
            cobyla::RhoBeg::All(radius),
            Some(tols),
        );
        let (x, why) = match r {
            Ok((s, x, _)) => (x, format!("{s:?}")),
            Err((s, x, _)) => (x, format!("{s:?}")),
        };
        u = x;
        converged = matches!(why.as_str(), "XtolReached" | "FtolReached");
        stop = match why.as_str() {
            "XtolReached" => format!("converged: trust radius {CONVERGED_RADIUS:e} of each range"),
            "MaxEvalReached" => format!("evaluation budget ({}) reached", problem.evaluations),
            other => format!("stopped: {other}"),
        };
        if !converged {
            break;
        }
    }
    // Every run of the job: the start's row, the search's points and the answer's row.
    let evaluations = *count.borrow() + 2;
    answer(
        plan,
        shared,
        problem,
        start,
        f0,
        &u,
        evaluations,
        converged,
        stop,
    )
}

/// The start's result at unit coordinates `u`: the job's row there and what it says.
#[allow(clippy::too_many_arguments)]
pub(crate) fn answer(
    plan: &Plan,
    shared: &Shared,
    problem: &Problem,
    start: &Point,
    start_objective: f64,
    u: &[f64],
    evaluations: u64,
    converged: bool,
    stop: String,
) -> StartResult {
    let row = evaluate(plan, shared, problem.stem, &moved(problem, start, u));
    let ok = status_of(&row) == "ok";
    let objective = value_of(&row, &problem.objective);
    let feasible =
        ok && objective.is_some()
            && problem.bounds.iter().all(|b| {
                value_of(&row, &b.metric).is_some_and(|x| violation(b, x) <= FEASIBLE_TOL)
            });
    StartResult {
        start: start.clone(),
        start_objective,
        row,
        objective,
        feasible,
        converged,
        evaluations,
        stop,
    }
}

/// The rows of `optimum.parquet`: each start's job row (its `point` column renamed
/// `start_point`), then `objective`, `start_objective`, `feasible`, `converged`,
/// `evaluations` and `stop`.
pub fn optimum_columns(results: &[StartResult]) -> Vec<Column> {
    let mut cols: Vec<Column> = match results.first() {
        Some(r) => r
            .row
            .iter()
            .map(|c| Column {
                name: c.name.clone(),
                nullable: c.nullable,
                data: c.data.take(&[]),
            })
            .collect(),
        None => vec![],
    };
    for r in results {
        for (c, x) in cols.iter_mut().zip(&r.row) {
            c.data.append(x.data.clone());
        }
    }
    for c in &mut cols {
        if c.name == "point" {
            c.name = "start_point".into();
        }
    }
    let f = |g: &dyn Fn(&StartResult) -> Option<f64>| results.iter().map(g).collect::<Vec<_>>();
    cols.push(Column::new(
        "objective",
        true,
        ColData::F64(f(&|r| r.objective)),
    ));
    cols.push(Column::new(
        "start_objective",
        true,
        ColData::F64(f(&|r| Some(r.start_objective).filter(|x| x.is_finite()))),
    ));
    let b = |g: &dyn Fn(&StartResult) -> bool| results.iter().map(|r| Some(g(r))).collect();
    cols.push(Column::new(
        "feasible",
        false,
        ColData::Bool(b(&|r| r.feasible)),
    ));
    cols.push(Column::new(
        "converged",
        false,
        ColData::Bool(b(&|r| r.converged)),
    ));
    cols.push(Column::new(
        "evaluations",
        false,
        ColData::I64(results.iter().map(|r| Some(r.evaluations as i64)).collect()),
    ));
    cols.push(Column::new(
        "stop",
        false,
        ColData::Str(results.iter().map(|r| Some(r.stop.clone())).collect()),
    ));
    cols
}

/// The best answer: the feasible one with the best objective (converged first), else None.
pub fn best_of(problem: &Problem, results: &[StartResult]) -> Option<usize> {
    (0..results.len())
        .filter(|&i| results[i].feasible)
        .min_by(|&a, &b| {
            let key = |i: usize| {
                (
                    !results[i].converged,
                    signed(problem, results[i].objective.unwrap_or(f64::NAN)),
                )
            };
            let (ca, fa) = key(a);
            let (cb, fb) = key(b);
            ca.cmp(&cb).then(fa.total_cmp(&fb)).then(a.cmp(&b))
        })
}
