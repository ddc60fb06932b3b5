//! Runs the local searches of `optimize` on the worker pool: each start alone, in a fixed
//! order, by the problem's method — COBYLA ([`super::optimize`]) or SLSQP on the exact
//! sensitivities ([`super::gradient`]) — so the answers do not depend on the thread count.

use rayon::prelude::*;

use super::gradient::solve_slsqp;
use super::optimize::{solve_cobyla, Method, Problem, StartResult};
use super::run::Shared;
use crate::plan::{Plan, Point};

fn solve_one(plan: &Plan, shared: &Shared, problem: &Problem, start: &Point) -> StartResult {
    match problem.method {
        Method::Slsqp => solve_slsqp(plan, shared, problem, start),
        Method::Cobyla => solve_cobyla(plan, shared, problem, start),
    }
}

/// Runs the search from every start on the current pool; the answers in the starts' order.
pub fn solve(
    plan: &Plan,
    shared: &Shared,
    problem: &Problem,
    starts: &[Point],
) -> Vec<StartResult> {
    starts
        .par_iter()
        .map(|s| solve_one(plan, shared, problem, s))
        .collect()
}

/// Runs each (problem, start) pair on the current pool — the ε-constraint solves of a
/// Pareto front, one problem each; the answers in the pairs' order.
pub fn solve_each(plan: &Plan, shared: &Shared, tasks: &[(Problem, Point)]) -> Vec<StartResult> {
    tasks
        .par_iter()
        .map(|(problem, s)| solve_one(plan, shared, problem, s))
        .collect()
}
