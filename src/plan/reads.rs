//! Which parameters a plan's jobs read, so that `plan` lists only the fixed values that
//! matter and `plan`/`run` warn about a swept axis that does nothing (its values would give
//! identical rows).

use super::{AxisValues, Plan, Point};
use crate::control::Law;
use crate::model::{Param, OWN_BASE};

impl Plan {
    /// One point per (layout, law) pair the plan's points take.
    fn kinds(&self) -> Vec<Point> {
        let layouts = self
            .axes
            .iter()
            .find_map(|a| match &a.values {
                AxisValues::Layout(v) => Some(v.clone()),
                _ => None,
            })
            .unwrap_or_else(|| vec![self.base.layout.clone()]);
        let laws = self.laws();
        let mut out = vec![];
        for l in &layouts {
            for &law in &laws {
                let mut p = self.base.clone();
                p.layout = l.clone();
                p.law = law;
                out.push(p);
            }
        }
        out
    }

    /// The laws the plan's points take.
    pub fn laws(&self) -> Vec<Law> {
        self.axes
            .iter()
            .find_map(|a| match &a.values {
                AxisValues::Law(v) => Some(v.clone()),
                _ => None,
            })
            .unwrap_or_else(|| vec![self.base.law])
    }

    /// Whether some job of the plan reads `p` at some point.
    pub fn reads(&self, p: Param) -> bool {
        let time = self.time || self.random_time.is_some();
        let linear = self.frequency.is_some() || self.rms.is_some();
        self.kinds()
            .iter()
            .any(|pt| (time && self.uses(pt, p)) || (linear && self.uses_frequency(pt, p)))
    }

    /// Whether some point's layout reads own parameter `k`.
    pub fn reads_own(&self, k: usize) -> bool {
        self.kinds().iter().any(|pt| self.uses_own(pt, k))
    }

    /// Why no job of the plan reads `p`, in words a user can act on.
    fn idle_reason(&self, p: Param) -> String {
        let kinds = self.kinds();
        let layouts: Vec<&str> = kinds.iter().map(|k| k.layout.as_str()).collect();
        if !p.is_law_param() && !kinds.iter().any(|k| self.layout(&k.layout).uses(p)) {
            let mut l = layouts.clone();
            l.dedup();
            return format!(
                "no element of the layout ({}) has the value {}",
                l.join(", "),
                p.name()
            );
        }
        let time = self.time || self.random_time.is_some();
        if !time {
            return format!(
                "the spec's jobs ({}) compute the passive linear system with the damper at c; they do not read {}",
                self.job_names().join(", "),
                p.name()
            );
        }
        let laws: Vec<&str> = self.laws().iter().map(|l| l.name()).collect();
        format!(
            "no law of the spec ({}) reads {}",
            laws.join(", "),
            p.name()
        )
    }

    /// The stems of the maps the plan writes (its jobs but the curves).
    fn job_names(&self) -> Vec<&'static str> {
        let kinds = self.job_kinds().into_iter();
        kinds.filter(|k| k.is_map()).map(|k| k.stem()).collect()
    }

    /// One line per swept axis that no job reads: `sweep.KEY: …; its N values give identical
    /// rows`.
    pub fn warnings(&self) -> Vec<String> {
        let mut out = vec![];
        for a in &self.axes {
            let why = match &a.values {
                AxisValues::Param(p, _) if !self.reads(*p) => self.idle_reason(*p),
                AxisValues::Own(slot, ..) if !self.reads_own(slot - OWN_BASE) => {
                    format!("no element of the layouts swept reads {}", a.key)
                }
                AxisValues::Sensor(v) if v.len() > 1 && !self.laws().contains(&Law::OnOff) => {
                    "only the on-off law reads the sensor".to_string()
                }
                _ => continue,
            };
            out.push(format!(
                "sweep.{}: {why}; its {} values give identical rows",
                a.key,
                a.len()
            ));
        }
        out
    }
}
