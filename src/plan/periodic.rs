//! The periodic frequency job's part of the plan: its method and amplitude, which keys
//! and parameters it reads, and what it cannot run.

use super::{key_err, AxisValues, Plan, Point, Result};
use crate::frequency::FreqMethod;
use crate::model::Param;

impl Plan {
    /// The frequency job runs the periodic steady states of the points' own laws.
    pub fn periodic(&self) -> bool {
        self.frequency
            .as_ref()
            .is_some_and(|g| g.method == FreqMethod::Periodic)
    }

    /// The frequency job is the passive linear system's.
    pub fn linear_frequency(&self) -> bool {
        self.frequency
            .as_ref()
            .is_some_and(|g| g.method == FreqMethod::Linear)
    }

    /// Whether parameter `p` matters to the periodic job at `pt`: its law's, its strut's
    /// and its amplitude, as the time job reads them; no road's speeds or lengths.
    pub(super) fn uses_periodic(&self, pt: &Point, p: Param) -> bool {
        let layout = self.layout(&pt.layout);
        match p {
            Param::Amplitude => true,
            Param::Speed | Param::Length | Param::ProfileSpeed => false,
            Param::StopGap | Param::KStop => self.stops,
            Param::LiftOff => true,
            Param::ReboundRatio => layout.controlled_damper().is_some(),
            p if p == Param::C || p.is_law_param() => pt.law.uses(p) && layout.uses(Param::C),
            p => layout.uses(p),
        }
    }
}

/// The method's own keys: `amplitude` (m, > 0) belongs to the periodic method.
pub(super) fn check_method(f: &crate::spec::FrequencySpec) -> Result<FreqMethod> {
    let method = match f.method.as_deref().unwrap_or("linear") {
        "linear" => FreqMethod::Linear,
        "periodic" => FreqMethod::Periodic,
        other => {
            return Err(key_err(
                "frequency.method",
                format!("unknown method {other:?}; expected \"linear\" (the passive system's transfer functions) or \"periodic\" (the steady states of the point's own law)"),
            ))
        }
    };
    if let Some(a) = f.amplitude {
        if method != FreqMethod::Periodic {
            return Err(key_err(
                "frequency.amplitude",
                "applies to method = \"periodic\" (the linear job's gains do not depend on it); set the method or remove it",
            ));
        }
        if !(a.is_finite() && a > 0.0) {
            return Err(key_err(
                "frequency.amplitude",
                format!("must be a positive sine amplitude in m, got {a}"),
            ));
        }
    }
    Ok(method)
}

/// What the periodic job cannot take: a swept amplitude without it, and the delayed damper
/// (its pending demands are state the period map does not carry).
pub(super) fn check_periodic(plan: &Plan) -> Result<()> {
    if plan.axes.iter().any(|a| a.key == "amplitude") && !plan.periodic() {
        return Err(key_err(
            "sweep.amplitude",
            "is a sweep axis of the periodic frequency job only ([frequency] method = \"periodic\")",
        ));
    }
    if plan.periodic() {
        let delayed = plan.base.values[Param::Delay.index()] > 0.0
            || plan.axes.iter().any(|a| {
                matches!(&a.values, AxisValues::Param(Param::Delay, v) if v.iter().any(|d| *d > 0.0))
            });
        if delayed {
            return Err(key_err(
                "control.delay",
                "the periodic frequency job has no delayed damper (the pending demands are state its period map does not carry); drop the delay or use [frequency] method = \"linear\"",
            ));
        }
    }
    Ok(())
}
