//! The jobs' exact parameter sensitivities at a point of a search — of every `[rms]` metric,
//! or of the linear frequency job's four `{o}_peak` gains ([`crate::frequency::sensitivity`])
//! — as `d{metric}_d{p}` columns ([`gradient_columns`]), and SLSQP on them
//! ([`solve_slsqp`], the `slsqp` crate): a gradient-based local search where the job gives
//! exact gradients.

use std::cell::RefCell;

use super::optimize::{
    answer, evaluate, moved, signed, solve_cobyla, status_of, value_of, violation, Problem,
    StartResult, CONVERGED_RADIUS, FAILED_OBJECTIVE,
};
use super::run::Shared;
use crate::frequency::sensitivity::{peak_gradient, rms_gradient};
use crate::io::parquet::{ColData, Column};
use crate::plan::{Plan, Point};

/// One bound as SLSQP asks it: ≤ 0 where it holds, its gradient written where asked.
type Constraint<'a> = dyn Fn(&[f64], Option<&mut [f64]>, &mut ()) -> f64 + 'a;

/// One point's sensitivities: per parameter of the search, per metric of [`names_of`].
type Sensitivities = Vec<Vec<f64>>;

/// The metrics of the search's job that have exact sensitivities (None: none has).
pub fn names_of(plan: &Plan, problem: &Problem) -> Option<Vec<String>> {
    match problem.stem {
        "rms" if plan.rms.is_some() => Some(
            crate::columns::RMS_METRICS
                .iter()
                .map(|m| m.to_string())
                .collect(),
        ),
        "frequency" if plan.linear_frequency() => Some(
            crate::columns::FREQUENCY_OUTPUTS
                .iter()
                .map(|o| format!("{o}_peak"))
                .collect(),
        ),
        _ => None,
    }
}

/// The sensitivities at `p`, whose job row is `row` (None where its physics failed).
fn sensitivities(
    plan: &Plan,
    shared: &Shared,
    problem: &Problem,
    p: &Point,
    row: &[Column],
) -> Option<Sensitivities> {
    if status_of(row) != "ok" {
        return None;
    }
    let slots: Vec<usize> = problem.vars.iter().map(|v| v.slot).collect();
    let layout = plan.layout(&p.layout);
    match problem.stem {
        "rms" => {
            let road = plan.rms.as_ref()?;
            let g = rms_gradient(layout, &p.values, road, &shared.wk, &slots).ok()?;
            Some(g.iter().map(|x| x.to_vec()).collect())
        }
        "frequency" if plan.linear_frequency() => {
            let outputs = crate::columns::FREQUENCY_OUTPUTS;
            let f: [f64; 4] = std::array::from_fn(|o| {
                value_of(row, &format!("{}_peak_freq", outputs[o])).unwrap_or(f64::NAN)
            });
            let g = peak_gradient(layout, &p.values, f, &slots);
            Some(g.iter().map(|x| x.to_vec()).collect())
        }
        _ => None,
    }
}

/// `d{metric}_d{p}` at each answer for every parameter of the search; null where the
/// answer's physics failed. None for the jobs that have no sensitivities (the time and
/// periodic jobs: their metrics kink where a switch appears).
pub fn gradient_columns(
    plan: &Plan,
    shared: &Shared,
    problem: &Problem,
    results: &[StartResult],
) -> Option<Vec<Column>> {
    let names = names_of(plan, problem)?;
    let grads: Vec<Option<Sensitivities>> = results
        .iter()
        .map(|r| {
            let mut p = r.start.clone();
            for v in &problem.vars {
                p.values[v.slot] = value_of(&r.row, &v.name)?;
            }
            sensitivities(plan, shared, problem, &p, &r.row)
        })
        .collect();
    let mut cols = vec![];
    for (i, m) in names.iter().enumerate() {
        for (k, v) in problem.vars.iter().enumerate() {
            cols.push(Column::new(
                &format!("d{m}_d{}", v.name),
                true,
                ColData::F64(
                    grads
                        .iter()
                        .map(|g| g.as_ref().map(|g| g[k][i]).filter(|x| x.is_finite()))
                        .collect(),
                ),
            ));
        }
    }
    Some(cols)
}

/// What SLSQP sees at a point: the scaled objective and bounds (≤ 0 where they hold) and
/// their gradients in unit coordinates.
struct Seen {
    u: Vec<f64>,
    f: f64,
    df: Vec<f64>,
    g: Vec<f64>,
    dg: Vec<Vec<f64>>,
}

/// What SLSQP sees at unit coordinates `u` (None where the physics or a gradient fails).
fn seen_at(
    plan: &Plan,
    shared: &Shared,
    problem: &Problem,
    start: &Point,
    names: &[String],
    scale: f64,
    u: &[f64],
) -> Option<Seen> {
    let col = |m: &str| names.iter().position(|n| n == m);
    let n = problem.vars.len();
    let p = moved(problem, start, u);
    let row = evaluate(plan, shared, problem.stem, &p);
    let sens = sensitivities(plan, shared, problem, &p, &row);
    let obj = value_of(&row, &problem.objective).filter(|x| x.is_finite());
    match (obj, sens, col(&problem.objective)) {
        (Some(x), Some(d), Some(io)) => {
            // dx/du of each parameter: its range, or x ln(hi/lo) on a log axis.
            let dxdu: Vec<f64> = problem
                .vars
                .iter()
                .zip(u)
                .map(|(v, &ui)| {
                    if v.log {
                        v.at(ui) * (v.hi / v.lo).ln()
                    } else {
                        v.hi - v.lo
                    }
                })
                .collect();
            let sign = signed(problem, 1.0);
            let mut g = vec![];
            let mut dg = vec![];
            for b in &problem.bounds {
                let m = value_of(&row, &b.metric).unwrap_or(f64::NAN);
                let ib = col(&b.metric).unwrap_or(io);
                let s = b.value.abs().max(f64::MIN_POSITIVE);
                let dir = if matches!(b.op, "<" | "<=") {
                    1.0
                } else {
                    -1.0
                };
                g.push(violation(b, m));
                dg.push((0..n).map(|k| dir * d[k][ib] * dxdu[k] / s).collect());
            }
            Some(Seen {
                u: u.to_vec(),
                f: signed(problem, x) / scale,
                df: (0..n).map(|k| sign * d[k][io] * dxdu[k] / scale).collect(),
                g,
                dg,
            })
        }
        _ => None,
    }
}

/// SLSQP from `start` on the job's exact gradients, in the unit coordinates of COBYLA's
/// search ([`crate::jobs::optimize`]). The caller has checked that the objective and every
/// bounded metric have sensitivities ([`names_of`]).
pub fn solve_slsqp(plan: &Plan, shared: &Shared, problem: &Problem, start: &Point) -> StartResult {
    let names = names_of(plan, problem).unwrap_or_default();
    let first = evaluate(plan, shared, problem.stem, start);
    let f0 = value_of(&first, &problem.objective).unwrap_or(f64::NAN);
    let scale = if f0.is_finite() && f0 != 0.0 {
        f0.abs()
    } else {
        1.0
    };
    let n = problem.vars.len();
    let nb = problem.bounds.len();
    let count = RefCell::new(0u64);
    let last: RefCell<Option<Seen>> = RefCell::new(None);
    let failed = |u: &[f64]| Seen {
        u: u.to_vec(),
        f: FAILED_OBJECTIVE,
        df: vec![0.0; n],
        g: vec![1.0; nb],
        dg: vec![vec![0.0; n]; nb],
    };
    let see = |u: &[f64]| {
        if last.borrow().as_ref().is_some_and(|s| s.u == u) {
            return;
        }
        if super::host::stopping() {
            *last.borrow_mut() = Some(failed(u));
            return;
        }
        *count.borrow_mut() += 1;
        let seen =
            seen_at(plan, shared, problem, start, &names, scale, u).unwrap_or_else(|| failed(u));
        *last.borrow_mut() = Some(seen);
    };
    let objective = |u: &[f64], grad: Option<&mut [f64]>, _: &mut ()| {
        see(u);
        let l = last.borrow();
        let s = l.as_ref().expect("seen");
        if let Some(gr) = grad {
            gr.copy_from_slice(&s.df);
        }
        s.f
    };
    let cons: Vec<Box<Constraint>> = (0..nb)
        .map(|k| {
            let see = &see;
            let last = &last;
            Box::new(move |u: &[f64], grad: Option<&mut [f64]>, _: &mut ()| {
                see(u);
                let l = last.borrow();
                let s = l.as_ref().expect("seen");
                if let Some(gr) = grad {
                    gr.copy_from_slice(&s.dg[k]);
                }
                s.g[k]
            }) as Box<_>
        })
        .collect();
    let cons_ref: Vec<&dyn slsqp::Func<()>> =
        cons.iter().map(|c| c as &dyn slsqp::Func<()>).collect();
    let u0: Vec<f64> = problem
        .vars
        .iter()
        .map(|v| v.unit(start.values[v.slot]))
        .collect();
    let tols = slsqp::StopTols {
        xtol_abs: vec![CONVERGED_RADIUS; n],
        ftol_rel: SLSQP_FTOL,
        ..slsqp::StopTols::default()
    };
    let r = slsqp::minimize(
        objective,
        &u0,
        &vec![(0.0, 1.0); n],
        &cons_ref,
        (),
        problem.evaluations.saturating_sub(2).max(1),
        Some(tols),
    );
    let (u, why) = match r {
        Ok((s, x, _)) => (x, format!("{s:?}")),
        Err((s, x, _)) => (x, format!("{s:?}")),
    };
    let converged = matches!(why.as_str(), "Success" | "XtolReached" | "FtolReached");
    let stop = match why.as_str() {
        "Success" | "FtolReached" => "converged: SLSQP's KKT test".to_string(),
        "XtolReached" => format!("converged: steps below {CONVERGED_RADIUS:e} of each range"),
        "MaxEvalReached" => format!("evaluation budget ({}) reached", problem.evaluations),
        other => format!("stopped: {other}"),
    };
    let evaluations = *count.borrow() + 2;
    if converged || super::host::stopping() {
        return answer(
            plan,
            shared,
            problem,
            start,
            f0,
            &u,
            evaluations,
            converged,
            stop,
        );
    }
    // SLSQP's line search can end short of the optimum (a bound met on the way): COBYLA
    // goes on from where it stopped, and says whether it converged.
    let left = problem.evaluations.saturating_sub(evaluations as usize);
    let polish = Problem {
        evaluations: left,
        ..problem.clone()
    };
    let mut r = solve_cobyla(plan, shared, &polish, &moved(problem, start, &u));
    r.start = start.clone();
    r.start_objective = f0;
    r.evaluations += evaluations;
    r.stop = format!("SLSQP {stop}; COBYLA from there {}", r.stop);
    r
}

/// SLSQP stops when the objective changes by less than this fraction between iterations.
pub const SLSQP_FTOL: f64 = 1e-15;
