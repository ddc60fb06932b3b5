//! The checked plan: the spec's grid expanded (Cartesian product of the sweep axes, the last
//! axis varying fastest) with every value validated before any work is done. A plan hands out
//! grid points by index, so huge grids are never materialised.

use crate::columns::JobKind;
use crate::control::{Law, Sensor};
use crate::engine::StepJob;
use crate::error::Result;
use crate::frequency::FreqGrid;
use crate::model::{default_values, Layout, Param, Quantity, Values};
use crate::road::RandomRoad;
use crate::spec::SpecFile;

mod charts;
pub mod cost;
pub mod defaults;
mod display;
mod network;
mod periodic;
pub mod profile;
mod reads;
mod road;
mod sweep;
mod values;

pub use charts::{Chart, ChartKind};
pub use road::{realisation_bytes_per_second, RandomTime};
pub use sweep::{expand_range, Axis, AxisValues};
pub use values::{check_quantity, check_value};

use charts::check_charts;
use network::{custom_layout, parse_layout};
use road::{check_frequency, check_road};
use values::{check_name, key_err, parse_law, parse_sensor};

/// Default cap on the number of grid points (`--max-points` overrides it).
pub const DEFAULT_MAX_POINTS: u64 = defaults::MAX_POINTS;
/// One grid point, fully specified.
#[derive(Clone, Debug)]
pub struct Point {
    pub index: u64,
    pub layout: String,
    pub law: Law,
    pub sensor: Sensor,
    pub values: Values,
}

#[derive(Clone, Debug)]
pub struct Plan {
    pub name: String,
    pub description: String,
    pub spec_text: String,
    pub axes: Vec<Axis>,
    pub base: Point,
    pub height: f64,
    /// The deterministic road's shape (`height` is its height or amplitude).
    pub road: crate::road::RoadShape,
    pub duration: f64,
    /// Whether `[time] duration` is set (else a profile's horizon follows each point's speed).
    pub duration_set: bool,
    /// The RK4 step of the continuous laws on the step road, s.
    pub dt: f64,
    /// Whether the spec asks for the time job (`[time]`) and the frequency job.
    pub time: bool,
    /// The time job runs the Wk filter and writes the comfort metrics (`[time] comfort`).
    pub comfort: bool,
    /// The time job has end stops (`stop_gap` set or swept); lift-off is a value of each
    /// point (`tyre_lift_off`).
    pub stops: bool,
    /// A profile road's file (its name and digest are part of the plan's identity).
    pub road_file: Option<profile::RoadFile>,
    pub frequency: Option<FreqGrid>,
    /// The analytic random-road job (`[rms]`) and its road.
    pub rms: Option<RandomRoad>,
    /// The time-domain random-road job (`[time]` with an iso8608 road); then `time` is false
    /// (no step job) and this job writes `time.parquet`.
    pub random_time: Option<RandomTime>,
    pub total: u64,
    /// The `[[chart]]` tables, checked.
    pub charts: Vec<Chart>,
    /// The custom network's own parameters (`[model.params]`), in slot order from
    /// [`crate::model::OWN_BASE`].
    pub own: Vec<OwnParam>,
    layouts: Vec<Layout>,
    /// Per layout (in `layouts`' order), whether an element or mass of it reads each
    /// parameter: asked for every parameter of every row written.
    reads_by_layout: Vec<[bool; Param::ALL.len()]>,
}

/// An own parameter of the custom network: its name and what it measures (from the kind
/// of the elements that read it).
#[derive(Clone, Debug, PartialEq)]
pub struct OwnParam {
    pub name: String,
    pub quantity: Quantity,
}

impl Plan {
    pub fn new(sf: &SpecFile, max_points: u64) -> Result<Plan> {
        let spec = &sf.spec;
        check_name(&spec.name)?;
        if spec.time.is_none() && spec.frequency.is_none() && spec.rms.is_none() {
            return Err(key_err(
                "time",
                "the spec asks for no job: add a [time] table (e.g. duration = 5.0), a [frequency] table or an [rms] table",
            ));
        }
        let dir = std::path::Path::new(&sf.path)
            .parent()
            .unwrap_or(std::path::Path::new(""));
        let Jobs {
            frequency,
            duration,
            height,
            road,
            road_file,
            random_time,
            rms,
        } = check_jobs(spec, dir)?;
        let mut values = default_values();
        for p in Param::ALL {
            if let Some(v) = spec.model.get(p.name()) {
                check_value(&format!("model.{}", p.name()), p, v)?;
                values[p.index()] = v;
            }
        }
        match &road {
            &crate::road::RoadShape::Bump { length, speed } => {
                values[Param::Speed.index()] = speed;
                values[Param::Length.index()] = length;
            }
            crate::road::RoadShape::Profile(p) => values[Param::ProfileSpeed.index()] = p.speed(),
            _ => {}
        }
        if spec.model.tyre_lift_off == Some(true) {
            values[Param::LiftOff.index()] = 1.0;
        }
        if let Some(a) = spec.frequency.as_ref().and_then(|f| f.amplitude) {
            values[Param::Amplitude.index()] = a;
        }
        if let Some(d) = spec.control.delay {
            check_value("control.delay", Param::Delay, d)?;
            values[Param::Delay.index()] = d;
        }
        let (custom, own) = custom_layout(&spec.model.elements, &spec.model.params)?;
        for (k, o) in own.iter().enumerate() {
            let v = spec.model.params[&o.name];
            check_quantity(&format!("model.params.{}", o.name), o.quantity, v)?;
            values[crate::model::OWN_BASE + k] = v;
        }
        let layout = parse_layout(
            "model.layout",
            spec.model.layout.as_deref().unwrap_or(defaults::LAYOUT),
            custom.is_some(),
        )?;
        let law = parse_law(
            "control.law",
            spec.control.law.as_deref().unwrap_or(defaults::LAW),
        )?;
        let sensor = parse_sensor(
            "control.sensor",
            spec.control.sensor.as_deref().unwrap_or(defaults::SENSOR),
        )?;
        let base = Point {
            index: 0,
            layout,
            law,
            sensor,
            values,
        };

        let axes = sweep::axes(&spec.sweep, custom.is_some(), &own, max_points)?;

        check_band(&base, &axes)?;
        let total = grid_size(&axes, max_points)?;
        let layouts = layouts(custom, &base, &axes)?;
        check_job_laws(&base, &axes, rms.is_some())?;
        let set_dt = spec.time.as_ref().and_then(|t| t.dt);
        // Unset, the step follows a short horizon down (only a set value can be wrong).
        let dt = set_dt.unwrap_or(defaults::DT.min(duration / 10.0));
        if random_time.is_some() && set_dt.is_some() {
            return Err(key_err(
                "time.dt",
                "sets the RK4 step of a law the exact path cannot take, on the step road only; the random road runs on the exact engine",
            ));
        }
        if !(dt.is_finite() && dt > 0.0 && dt <= duration / 10.0) {
            return Err(key_err(
                "time.dt",
                format!("must be a positive step of at most a tenth of the horizon (s), got {dt}"),
            ));
        }
        let mut plan = Plan {
            dt,
            name: spec.name.clone(),
            description: spec.description.clone(),
            spec_text: sf.text.clone(),
            axes,
            base,
            height,
            road,
            duration,
            duration_set: spec.time.as_ref().and_then(|t| t.duration).is_some(),
            time: spec.time.is_some() && random_time.is_none(),
            comfort: spec
                .time
                .as_ref()
                .and_then(|t| t.comfort)
                .unwrap_or(defaults::COMFORT),
            stops: false,
            road_file,
            frequency,
            rms,
            random_time,
            total,
            charts: vec![],
            own,
            reads_by_layout: layouts
                .iter()
                .map(|l| Param::ALL.map(|p| l.uses(p)))
                .collect(),
            layouts,
        };
        periodic::check_periodic(&plan)?;
        check_delay(&plan, spec.control.delay.is_some())?;
        check_rebound(&plan)?;
        plan.stops = check_struts(&plan, &spec.model)?;
        for key in ["bump_speed", "bump_length", "profile_speed"] {
            let (kind, ok) = match key {
                "profile_speed" => (
                    "profile",
                    matches!(plan.road, crate::road::RoadShape::Profile(_)),
                ),
                _ => (
                    "bump",
                    matches!(plan.road, crate::road::RoadShape::Bump { .. }),
                ),
            };
            if plan.axes.iter().any(|a| a.key == key) && !(plan.time && ok) {
                return Err(key_err(
                    &format!("sweep.{key}"),
                    format!("is a sweep axis of the time job's {kind} road only ([road] kind = \"{kind}\" with a [time] table)"),
                ));
            }
        }
        plan.charts = check_charts(spec, &plan)?;
        Ok(plan)
    }

    /// The jobs the plan runs, in the order of their files.
    pub fn job_kinds(&self) -> Vec<JobKind> {
        let curves = self.frequency.as_ref().is_some_and(|g| g.curves);
        JobKind::ALL
            .into_iter()
            .filter(|k| match k {
                JobKind::Time => self.time || self.random_time.is_some(),
                JobKind::Frequency => self.frequency.is_some(),
                JobKind::FrequencyCurves => curves,
                JobKind::Rms => self.rms.is_some(),
            })
            .collect()
    }

    /// Grid point `index` (row-major over the axes, the last axis fastest).
    pub fn point(&self, index: u64) -> Point {
        let mut p = self.base.clone();
        p.index = index;
        let mut rest = index;
        for a in self.axes.iter().rev() {
            let n = a.len() as u64;
            let k = (rest % n) as usize;
            rest /= n;
            match &a.values {
                AxisValues::Param(q, v) => p.values[q.index()] = v[k],
                AxisValues::Own(slot, _, v) => p.values[*slot] = v[k],
                AxisValues::Layout(v) => p.layout = v[k].clone(),
                AxisValues::Law(v) => p.law = v[k],
                AxisValues::Sensor(v) => p.sensor = v[k],
            }
        }
        p
    }

    pub fn layout(&self, name: &str) -> &Layout {
        &self.layouts[self.layout_index(name)]
    }

    fn layout_index(&self, name: &str) -> usize {
        self.layouts
            .iter()
            .position(|l| l.name == name)
            .expect("layout names are checked in the plan")
    }

    /// Whether the layout `name` reads parameter `p` ([`Layout::uses`]).
    fn layout_reads(&self, name: &str, p: Param) -> bool {
        self.reads_by_layout[self.layout_index(name)][p.index()]
    }

    pub fn job(&self, p: &Point) -> StepJob {
        // A bump's speed and length are the point's own (sweep axes).
        let road = match &self.road {
            crate::road::RoadShape::Bump { .. } => crate::road::RoadShape::Bump {
                length: p.values[Param::Length.index()],
                speed: p.values[Param::Speed.index()],
            },
            crate::road::RoadShape::Profile(r) => {
                let v = p.values[Param::ProfileSpeed.index()];
                if v == r.speed() {
                    self.road.clone()
                } else {
                    crate::road::RoadShape::Profile(std::sync::Arc::new(r.with_speed(v)))
                }
            }
            other => other.clone(),
        };
        StepJob {
            layout: self.layout(&p.layout).clone(),
            values: p.values,
            law: p.law,
            sensor: p.sensor,
            height: self.height,
            road,
            duration: self.duration_of(p),
            struts: crate::engine::Struts {
                stops: self.stops,
                lift_off: p.values[Param::LiftOff.index()] != 0.0,
            },
            comfort: self.comfort,
            record_from: 0.0,
            dt: self.dt,
            stations: true,
        }
    }

    /// Point p's horizon, s: the spec's, or a profile driven to its end at the point's
    /// speed when the spec sets none.
    pub fn duration_of(&self, p: &Point) -> f64 {
        match (&self.road, self.duration_set) {
            (crate::road::RoadShape::Profile(r), false) => {
                r.length() / p.values[Param::ProfileSpeed.index()]
            }
            _ => self.duration,
        }
    }

    /// Whether parameter `p` matters to the frequency job at `pt`: the passive linear
    /// system uses c as the controlled damper's value whatever the law; the periodic job
    /// reads what the law and the strut read.
    pub fn uses_frequency(&self, pt: &Point, p: Param) -> bool {
        if self.periodic() {
            return self.uses_periodic(pt, p);
        }
        p != Param::Amplitude && !p.is_law_param() && self.layout_reads(&pt.layout, p)
    }

    /// [`Plan::uses_frequency`] for every parameter at once (indexed by [`Param::index`]),
    /// the point's layout looked up once: what a row of the frequency or RMS map asks.
    pub fn frequency_reads(&self, pt: &Point) -> [bool; Param::ALL.len()] {
        if self.periodic() {
            return Param::ALL.map(|p| self.uses_periodic(pt, p));
        }
        let reads = &self.reads_by_layout[self.layout_index(&pt.layout)];
        Param::ALL.map(|p| p != Param::Amplitude && !p.is_law_param() && reads[p.index()])
    }

    /// Whether parameter `p` matters at point `pt` (unused ones are written as null).
    pub fn uses(&self, pt: &Point, p: Param) -> bool {
        use crate::model::Role;
        use crate::road::RoadShape;
        match p.row().role {
            Role::Road => {
                self.time
                    && match p {
                        Param::ProfileSpeed => matches!(self.road, RoadShape::Profile(_)),
                        _ => matches!(self.road, RoadShape::Bump { .. }),
                    }
            }
            // Lift-off is a switch every time job has; the stops are a pair set together.
            Role::Strut => self.time && (p == Param::LiftOff || self.stops),
            // A property of the controlled damper, whatever drives it.
            Role::Damper => self.time && self.layout(&pt.layout).controlled_damper().is_some(),
            // The controlled damper's value is the law's to set.
            Role::Law => pt.law.uses(p) && self.layout_reads(&pt.layout, Param::C),
            Role::Element if p == Param::C => {
                pt.law.uses(p) && self.layout_reads(&pt.layout, Param::C)
            }
            Role::Element | Role::Periodic => self.layout_reads(&pt.layout, p),
        }
    }

    /// Whether own parameter k matters at `pt` (its network is the point's layout).
    pub fn uses_own(&self, pt: &Point, k: usize) -> bool {
        self.layout(&pt.layout)
            .uses_slot(crate::model::OWN_BASE + k)
    }

    /// Applies `key=value` overrides (for `respmap simulate --set`).
    pub fn set(&mut self, key: &str, value: &str) -> Result<()> {
        let flag = format!("--set {key}");
        match key {
            "layout" => {
                let custom = self.layouts.iter().any(|l| l.name == "custom");
                self.base.layout = parse_layout(&flag, value, custom)?
            }
            "law" => self.base.law = parse_law(&flag, value)?,
            "sensor" => self.base.sensor = parse_sensor(&flag, value)?,
            "height" | "duration" => {
                let v: f64 = value
                    .parse()
                    .map_err(|_| key_err(&flag, format!("{value:?} is not a number")))?;
                if !(v.is_finite() && v != 0.0) || (key == "duration" && v <= 0.0) {
                    return Err(key_err(
                        &flag,
                        "must be a finite, non-zero number (duration > 0)",
                    ));
                }
                if key == "height" {
                    self.height = v
                } else {
                    self.duration = v
                }
            }
            other => {
                // A switch (tyre_lift_off) also takes true and false.
                let switch = Param::from_name(other)
                    .is_some_and(|p| p.quantity() == crate::model::Quantity::Switch);
                let v: f64 = match value {
                    "true" if switch => 1.0,
                    "false" if switch => 0.0,
                    _ => value
                        .parse()
                        .map_err(|_| key_err(&flag, format!("{value:?} is not a number")))?,
                };
                if let Some(k) = self.own.iter().position(|o| o.name == other) {
                    check_quantity(&flag, self.own[k].quantity, v)?;
                    self.base.values[crate::model::OWN_BASE + k] = v;
                    return Ok(());
                }
                let p = Param::from_name(other).ok_or_else(|| {
                    key_err(
                        &flag,
                        "unknown key; expected a model parameter, an own parameter, layout, law, sensor, height or duration",
                    )
                })?;
                check_value(&flag, p, v)?;
                self.base.values[p.index()] = v;
            }
        }
        if self.base.values[Param::CMin.index()] > self.base.values[Param::CMax.index()] {
            return Err(key_err(&flag, "c_min must not exceed c_max"));
        }
        Ok(())
    }
}

/// c_min ≤ c_max in every combination of the grid.
fn check_band(base: &Point, axes: &[Axis]) -> Result<()> {
    let range = |p: Param| -> (f64, f64) {
        axes.iter()
            .find_map(|a| match &a.values {
                AxisValues::Param(q, v) if *q == p => Some((
                    v.iter().copied().fold(f64::INFINITY, f64::min),
                    v.iter().copied().fold(f64::NEG_INFINITY, f64::max),
                )),
                _ => None,
            })
            .unwrap_or((base.values[p.index()], base.values[p.index()]))
    };
    let (_, cmin_hi) = range(Param::CMin);
    let (cmax_lo, _) = range(Param::CMax);
    if cmin_hi > cmax_lo {
        return Err(key_err(
            "c_min/c_max",
            format!(
                "c_min {cmin_hi} exceeds c_max {cmax_lo} in some grid points; every combination needs c_min ≤ c_max"
            ),
        ));
    }
    Ok(())
}

/// The number of grid points, at most `max_points`.
fn grid_size(axes: &[Axis], max_points: u64) -> Result<u64> {
    let mut total: u64 = 1;
    for a in axes {
        total = total.saturating_mul(a.len() as u64);
    }
    if total > max_points {
        return Err(key_err(
            "sweep",
            format!(
                "the grid has {total} points, more than the limit of {max_points}; shrink the axes or pass --max-points"
            ),
        ));
    }
    Ok(total)
}

/// The layouts a plan's points may use: the presets, and the custom network if a point uses it.
fn layouts(custom: Option<Layout>, base: &Point, axes: &[Axis]) -> Result<Vec<Layout>> {
    let mut layouts: Vec<Layout> = vec![];
    for name in Layout::PRESETS {
        layouts.push(Layout::preset(name).expect("presets exist"));
    }
    if let Some(c) = custom {
        let used = base.layout == "custom"
            || axes.iter().any(
                |a| matches!(&a.values, AxisValues::Layout(v) if v.iter().any(|l| l == "custom")),
            );
        if !used {
            return Err(key_err(
                "model.elements",
                "no point uses the network: set layout = \"custom\" (or sweep layout over it)",
            ));
        }
        layouts.push(c);
    }
    Ok(layouts)
}

/// The laws the analytic random-road job can compute (the time-domain one runs every law
/// and sensor on the exact engine).
fn check_job_laws(base: &Point, axes: &[Axis], rms: bool) -> Result<()> {
    if rms {
        let on_sweep = axes.iter().any(
            |a| matches!(&a.values, AxisValues::Law(v) if v.iter().any(|l| *l != Law::Passive)),
        );
        if on_sweep {
            return Err(key_err(
                "sweep.law",
                "the [rms] job is exact for linear systems only: sweep law over [\"passive\"], and simulate semi-active laws with a [time] table in a spec of their own",
            ));
        }
        if base.law != Law::Passive && !axes.iter().any(|a| matches!(a.values, AxisValues::Law(_)))
        {
            return Err(key_err(
                "control.law",
                "the [rms] job is exact for linear systems only: set law = \"passive\", or simulate the law with a [time] table instead",
            ));
        }
    }
    Ok(())
}

/// A response delay belongs to the on-off law (the only law whose demand is discrete: a
/// continuous law's delayed demand would not be piecewise affine), and the time job reads it.
fn check_delay(plan: &Plan, set: bool) -> Result<()> {
    let swept = plan.axes.iter().any(|a| a.key == "delay");
    if !set && !swept {
        return Ok(());
    }
    let key = if set { "control.delay" } else { "sweep.delay" };
    let on_off = plan.base.law == Law::OnOff
        || plan.axes.iter().any(|a| match &a.values {
            AxisValues::Law(v) => v.contains(&Law::OnOff),
            _ => false,
        });
    if !on_off {
        return Err(key_err(
            key,
            format!(
                "applies to the on-off law only (this spec's law is {}); remove it or set control.law = \"on-off\"",
                plan.base.law.name()
            ),
        ));
    }
    if !(plan.time || plan.random_time.is_some() || plan.periodic()) {
        return Err(key_err(
            key,
            "applies to the time job (the frequency and [rms] jobs take the ideal damper); add a [time] table or remove it",
        ));
    }
    Ok(())
}

/// An asymmetric damper (rebound_ratio ≠ 1) belongs to the time job's deterministic roads
/// (every law): the frequency and random-road jobs are linear in a symmetric damper.
fn check_rebound(plan: &Plan) -> Result<()> {
    let base = plan.base.values[Param::ReboundRatio.index()];
    let swept = plan.axes.iter().find_map(|a| match &a.values {
        AxisValues::Param(Param::ReboundRatio, v) => Some(v.clone()),
        _ => None,
    });
    let asymmetric = match &swept {
        Some(v) => v.iter().any(|&r| r != 1.0),
        None => base != 1.0,
    };
    if !asymmetric {
        return Ok(());
    }
    let key = if swept.is_some() {
        "sweep.rebound_ratio"
    } else {
        "model.rebound_ratio"
    };
    let time = plan.time || plan.random_time.is_some() || plan.periodic();
    if plan.linear_frequency() || plan.rms.is_some() || !time {
        return Err(key_err(
            key,
            "applies to the time job and the periodic frequency job; the linear frequency and [rms] jobs are linear in a symmetric damper, so set 1 or drop those jobs",
        ));
    }
    Ok(())
}

/// The strut's nonlinear elements: end stops where `stop_gap` is set or swept (with
/// `k_stop`, or they have no stiffness), the tyre's lift-off where asked. Both belong to the
/// time job on the deterministic roads; the frequency and random-road jobs are linear.
/// Returns whether the plan has stops.
fn check_struts(plan: &Plan, model: &crate::spec::ModelSpec) -> Result<bool> {
    let given = |p: Param| -> Option<String> {
        if plan.axes.iter().any(|a| a.key == p.name()) {
            Some(format!("sweep.{}", p.name()))
        } else {
            model.get(p.name()).map(|_| format!("model.{}", p.name()))
        }
    };
    let (gap, k) = (given(Param::StopGap), given(Param::KStop));
    match (&gap, &k) {
        (Some(key), None) => {
            return Err(key_err(
                key,
                "an end stop needs its stiffness: set model.k_stop (N/m) or sweep it",
            ))
        }
        (None, Some(key)) => {
            return Err(key_err(
                key,
                "is the end stops' stiffness: set model.stop_gap too (m, the clearance on the travel z_s − z_u), or remove it",
            ))
        }
        _ => {}
    }
    // Lift-off where the base point or any value of its axis has it.
    let lift_key = given(Param::LiftOff)
        .or_else(|| (model.tyre_lift_off == Some(true)).then(|| "model.tyre_lift_off".to_string()));
    let lifts = plan.base.values[Param::LiftOff.index()] != 0.0
        || plan
            .axes
            .iter()
            .any(|a| matches!(&a.values, AxisValues::Param(Param::LiftOff, v) if v.contains(&1.0)));
    let stops = gap.is_some();
    let time = plan.time || plan.random_time.is_some() || plan.periodic();
    if (stops || lifts) && (plan.linear_frequency() || plan.rms.is_some() || !time) {
        let key = gap
            .or(lift_key)
            .unwrap_or_else(|| "model.tyre_lift_off".into());
        return Err(key_err(
            &key,
            "applies to the time job and the periodic frequency job; the linear frequency and [rms] jobs are linear (no stops, the tyre always on the road), so drop those tables or run them from a spec without it",
        ));
    }
    Ok(stops)
}

/// The jobs of a spec and their time and road settings, checked.
struct Jobs {
    frequency: Option<FreqGrid>,
    duration: f64,
    height: f64,
    road: crate::road::RoadShape,
    road_file: Option<profile::RoadFile>,
    random_time: Option<RandomTime>,
    rms: Option<RandomRoad>,
}

fn check_jobs(spec: &crate::spec::Spec, dir: &std::path::Path) -> Result<Jobs> {
    let frequency = spec.frequency.as_ref().map(check_frequency).transpose()?;
    let random_road = spec.road.kind.as_deref() == Some("iso8608");
    let road::Road {
        height,
        shape: road,
        random,
        file: road_file,
    } = check_road(&spec.road, &spec.sweep, dir)?;
    // A profile is driven to its end unless the spec says otherwise.
    let duration = spec
        .time
        .as_ref()
        .and_then(|t| t.duration)
        .unwrap_or(match &road_file {
            Some(f) => f.road.duration(),
            None if random_road => defaults::RANDOM_DURATION,
            None => defaults::STEP_DURATION,
        });
    if !(duration.is_finite() && duration > 0.0) {
        return Err(key_err(
            "time.duration",
            format!("must be a positive number of seconds, got {duration}"),
        ));
    }
    for (key, set) in [
        ("road.seed", spec.road.seed.is_some()),
        ("road.realisations", spec.road.realisations.is_some()),
        ("road.spacing", spec.road.spacing.is_some()),
    ] {
        if set && !(random.is_some() && spec.time.is_some()) {
            return Err(key_err(
                key,
                "applies to the time-domain random road only ([road] kind = \"iso8608\" with a [time] table)",
            ));
        }
    }
    let random_time = match (&random, &spec.time) {
        (Some(road), Some(_)) => {
            let seed = spec.road.seed.unwrap_or(defaults::SEED);
            if seed < 0 {
                return Err(key_err(
                    "road.seed",
                    format!("must be a non-negative integer, got {seed}"),
                ));
            }
            let realisations = spec.road.realisations.unwrap_or(defaults::REALISATIONS);
            if !(1..=defaults::MAX_REALISATIONS).contains(&realisations) {
                return Err(key_err(
                    "road.realisations",
                    format!("must be between 1 and 1000, got {realisations}"),
                ));
            }
            let spacing = spec.road.spacing.unwrap_or(defaults::SPACING);
            if !(spacing.is_finite() && spacing > 0.0 && spacing <= defaults::MAX_SPACING) {
                return Err(key_err(
                    "road.spacing",
                    format!(
                        "must be a station spacing in (0, {}] m (half the band's shortest wavelength, 1/(2 × {} cycles/m); coarser aliases the road), got {spacing}",
                        defaults::MAX_SPACING,
                        crate::road::random::N_HI
                    ),
                ));
            }
            // The realisations are sampled once per run (x and z at every station) and
            // shared by every point: their size is known before anything is allocated.
            let per_second =
                road::realisation_bytes_per_second(road.speed, spacing, realisations as u32);
            let bytes = per_second * (duration + crate::road::random::WARM_UP);
            if bytes.is_nan() || bytes > defaults::MAX_PROFILE_BYTES {
                let most = defaults::MAX_PROFILE_BYTES / per_second - crate::road::random::WARM_UP;
                return Err(key_err(
                    "time.duration",
                    format!(
                        "the road's {realisations} realisation(s) of {duration} s (plus {} s warm-up) at {spacing} m stations take {:.1} GB; at most {:.1} GB: use at most {:.0} s here, fewer road.realisations or a wider road.spacing",
                        crate::road::random::WARM_UP,
                        bytes / 1e9,
                        defaults::MAX_PROFILE_BYTES / 1e9,
                        most.max(0.0)
                    ),
                ));
            }
            Some(RandomTime {
                road: road.clone(),
                seed: seed as u64,
                realisations: realisations as u32,
                record: duration,
                spacing,
            })
        }
        _ => None,
    };
    let rms = match (&spec.rms, random) {
        (None, _) => None,
        (Some(_), Some(r)) => Some(r),
        (Some(_), None) => {
            return Err(key_err(
                "rms",
                "the [rms] job needs a random road: set [road] kind = \"iso8608\" with class (or gd_n0) and speed",
            ))
        }
    };
    Ok(Jobs {
        frequency,
        duration,
        height,
        road,
        road_file,
        random_time,
        rms,
    })
}

#[cfg(test)]
mod tests;
