//! The text of `respmap plan`: what a plan will run, shown without running it.

use std::fmt;

use super::cost::{duration_text, size_text};
use super::Plan;
use crate::model::Param;

impl fmt::Display for Plan {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&describe(self))
    }
}

/// The text of `respmap plan`.
fn describe(plan: &Plan) -> String {
    let mut s = String::new();
    s.push_str(&format!("sweep {}", plan.name));
    if !plan.description.is_empty() {
        s.push_str(&format!(": {}", plan.description));
    }
    s.push('\n');
    let step = if plan.time {
        let road = match &plan.road {
            crate::road::RoadShape::Step => format!("step height {} m", plan.height),
            crate::road::RoadShape::Bump { .. } => format!("bump height {} m", plan.height),
            crate::road::RoadShape::Sine { frequency } => {
                format!("sine amplitude {} m at {frequency} Hz", plan.height)
            }
            crate::road::RoadShape::Profile(p) => format!(
                "profile {} ({} samples over {} m at {} m/s, largest height {} m)",
                plan.road_file.as_ref().map_or("", |f| f.name.as_str()),
                p.len(),
                p.length(),
                p.speed(),
                plan.height
            ),
        };
        let v = &plan.base.values;
        let mut strut = String::new();
        if plan.stops {
            strut.push_str(&format!(
                ", end stops at |z_s − z_u| > {} m ({} N/m)",
                v[crate::model::Param::StopGap.index()],
                v[crate::model::Param::KStop.index()]
            ));
        }
        if v[crate::model::Param::LiftOff.index()] != 0.0 {
            strut.push_str(", the tyre can lift off");
        }
        let horizon = match &plan.road {
            crate::road::RoadShape::Profile(p) if !plan.duration_set => format!(
                "horizon the profile's length over each point's speed ({} s at {} m/s)",
                plan.duration,
                p.speed()
            ),
            _ => format!("horizon {} s", plan.duration),
        };
        format!(", {road}, {horizon}{strut}")
    } else {
        String::new()
    };
    s.push_str(&format!(
        "base: layout {}, law {}, sensor {}{step}\n",
        plan.base.layout,
        plan.base.law.name(),
        plan.base.sensor.name(),
    ));
    // Only the values some job of the plan reads are listed.
    let swept = |name: &str| plan.axes.iter().any(|a| a.key == name);
    let mut fixed: Vec<String> = Param::ALL
        .iter()
        .filter(|p| !swept(p.name()) && plan.reads(**p))
        .map(|p| format!("{} = {}", p.name(), plan.base.values[p.index()]))
        .collect();
    for (k, o) in plan.own.iter().enumerate() {
        if !swept(&o.name) && plan.reads_own(k) {
            let v = plan.base.values[crate::model::OWN_BASE + k];
            fixed.push(format!("{} = {v}", o.name));
        }
    }
    s.push_str(&format!("fixed: {}\n", fixed.join(", ")));
    if plan.axes.is_empty() {
        s.push_str("axes: none (one point)\n");
    }
    for a in &plan.axes {
        s.push_str(&format!(
            "axis {} ({} values): {}\n",
            a.key,
            a.len(),
            a.describe()
        ));
    }
    for w in plan.warnings() {
        s.push_str(&format!("warning: {w}\n"));
    }
    s.push_str(&format!("points: {}\n", plan.total));
    let mut files = vec![];
    if plan.time {
        s.push_str(&format!(
            "work: {} step responses of {} s each\n",
            plan.total, plan.duration
        ));
        files.push("time.parquet");
    }
    if let Some(g) = &plan.frequency {
        s.push_str(&format!(
            "work: {} {} at {} frequencies, {} to {} Hz ({})\n",
            plan.total,
            match g.method {
                crate::frequency::FreqMethod::Linear => "frequency responses",
                crate::frequency::FreqMethod::Periodic => "periodic steady states (shooting)",
            },
            g.hz.len(),
            g.hz[0],
            g.hz[g.hz.len() - 1],
            if g.log { "log" } else { "linear" }
        ));
        files.push("frequency.parquet");
        if g.curves {
            files.push("frequency_curves.parquet");
        }
    }
    if let Some(rt) = &plan.random_time {
        s.push_str(&format!(
            "work: {} random-road simulations, {} realisations (seed {}) of {} s after {} s warm-up, Gd(n0) = {:e} m³ at {} m/s (exact, stations every {} m: {} pieces each)\n",
            plan.total,
            rt.realisations,
            rt.seed,
            rt.record,
            crate::road::random::WARM_UP,
            rt.road.gd_n0,
            rt.road.speed,
            rt.spacing,
            rt.pieces()
        ));
        files.push("time.parquet");
    }
    if let Some(r) = &plan.rms {
        s.push_str(&format!(
            "work: {} random-road RMS (analytic, H2) on Gd(n0) = {:e} m³ at {} m/s\n",
            plan.total, r.gd_n0, r.speed
        ));
        files.push("rms.parquet");
    }
    for f in files {
        s.push_str(&format!("output: <out>/{}/{f}\n", plan.name));
    }
    let e = plan.estimate();
    let threads = rayon::current_num_threads();
    s.push_str(&format!(
        "estimate: about {} on {threads} threads ({} of work) and {} of output (a cost model; machines differ)\n",
        duration_text(e.wall(threads)),
        duration_text(e.core_seconds),
        size_text(e.bytes)
    ));
    if e.suggests_chunks(plan.total) {
        s.push_str("hint: a run this size is better resumable: respmap run --chunked (docs/large-sweeps.md)\n");
    }
    s
}
