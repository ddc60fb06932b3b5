//! The command line: `respmap run`, `status`, `merge`, `plan`, `simulate`. Parses flags, builds
//! the plan, sets up the worker pool and the progress bar, and reports. No physics here.

use std::io::IsTerminal;
use std::path::PathBuf;

use clap::{Parser, Subcommand};

use crate::error::{Error, Result};
use crate::jobs::chunks::{self, Chunking, Shard, DEFAULT_CHUNK_POINTS};
use crate::model::Param;
use crate::plan::{Plan, DEFAULT_MAX_POINTS};
use crate::report::parquet::{write_csv, ColData, Column, ParquetOut};
use crate::spec::SpecFile;

#[derive(Parser, Debug)]
#[command(
    name = "respmap",
    version,
    about = "Exact response maps of suspensions with an inerter"
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Run every grid point of a sweep spec: <out>/<name>/time.parquet, frequency.parquet and/or rms.parquet.
    Run {
        /// The sweep spec (TOML).
        spec: String,
        /// Output folder; the map goes to <out>/<name>/.
        #[arg(long, default_value = "results")]
        out: PathBuf,
        /// Worker threads (default: all cores). Results do not depend on it.
        #[arg(long)]
        threads: Option<usize>,
        /// No progress bar and no summary line.
        #[arg(long)]
        quiet: bool,
        /// Largest grid allowed.
        #[arg(long, default_value_t = DEFAULT_MAX_POINTS)]
        max_points: u64,
        /// Write one file per chunk under <out>/<name>/<job>/ and skip chunks already done,
        /// so a killed run resumes where it stopped.
        #[arg(long)]
        chunked: bool,
        /// Points per chunk (chunked runs; every shard of a sweep must use the same).
        #[arg(long, default_value_t = DEFAULT_CHUNK_POINTS)]
        chunk_points: u64,
        /// Run only the chunks c with c mod N = I (implies --chunked).
        #[arg(long, value_name = "I/N", conflicts_with = "shard_from_env")]
        shard: Option<String>,
        /// Take the shard index I from SLURM_ARRAY_TASK_ID or JOB_COMPLETION_INDEX (implies --chunked).
        #[arg(long, requires = "shard_count")]
        shard_from_env: bool,
        /// The number of shards N for --shard-from-env.
        #[arg(long, value_name = "N")]
        shard_count: Option<u64>,
    },
    /// Report the chunks of a chunked run that are done and those still missing.
    Status(ChunkedRun),
    /// Write the single files <out>/<name>/<job>.parquet from a complete chunked run
    /// (the same bytes as an unchunked run).
    Merge(ChunkedRun),
    /// Regenerate every spec in --sweeps: maps, the charts their [[chart]] tables declare,
    /// and <out>/index.md. Specs unchanged since their last run (same text, same engine) are skipped.
    Nightly {
        /// The folder of specs.
        #[arg(long, default_value = "sweeps")]
        sweeps: PathBuf,
        /// Where the maps, charts and index go.
        #[arg(long, default_value = "results")]
        out: PathBuf,
        /// Rerun every spec, changed or not.
        #[arg(long)]
        force: bool,
        /// Worker threads (default: all cores).
        #[arg(long)]
        threads: Option<usize>,
    },
    /// The best grid point of a map under bounds, or its Pareto set.
    Best(BestArgs),
    /// Draw a design chart (PNG or SVG by the extension of --out) from respmap's Parquet.
    #[command(subcommand)]
    Plot(PlotCommand),
    /// Show the axes, the point count and the estimated work, without running.
    Plan {
        spec: String,
        #[arg(long, default_value_t = DEFAULT_MAX_POINTS)]
        max_points: u64,
    },
    /// Write one time history (the spec's base point, with --set overrides).
    Simulate {
        spec: String,
        /// Override a value: a model parameter, layout, law, sensor, height or duration.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// Sampling step of the history, s.
        #[arg(long, default_value_t = 0.001)]
        dt_out: f64,
        /// Output file, .parquet or .csv (default: CSV on standard output).
        #[arg(long)]
        out: Option<PathBuf>,
    },
}

#[derive(Subcommand, Debug)]
pub enum PlotCommand {
    /// Heat map of one metric over two swept axes, with iso-lines, a colour bar and the best point.
    Map {
        /// A map: time.parquet, frequency.parquet or rms.parquet.
        file: PathBuf,
        /// Horizontal axis (a swept column).
        #[arg(long)]
        x: String,
        /// Vertical axis (a swept column).
        #[arg(long)]
        y: String,
        /// The metric shown as colour.
        #[arg(long)]
        z: String,
        /// Fix another swept axis: KEY=VALUE (repeat for each).
        #[arg(long = "where", value_name = "KEY=VALUE")]
        wheres: Vec<String>,
        /// Mark the minimum or the maximum of z, or nothing.
        #[arg(long, default_value = "min", value_parser = ["min", "max", "none"])]
        best: String,
        /// The chart file, .png or .svg (default: <z>-<x>-<y>.png beside FILE).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Time histories from `respmap simulate --out FILE.parquet` files, one curve per file.
    History {
        /// History files (Parquet).
        #[arg(required = true)]
        files: Vec<PathBuf>,
        /// Legend label of each file, in order (default: the file name).
        #[arg(long = "label")]
        labels: Vec<String>,
        /// The column to plot against t.
        #[arg(long, default_value = "z_s")]
        y: String,
        /// The chart file, .png or .svg (default: history-<y>.png beside the first file).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Gain curves from frequency_curves.parquet for chosen plan points.
    Frf {
        /// A frequency_curves.parquet file.
        file: PathBuf,
        /// Plan indices of the points, comma-separated.
        #[arg(long, value_delimiter = ',', required = true)]
        points: Vec<u64>,
        /// The output: zs, acc, travel or tyre.
        #[arg(long, default_value = "zs", value_parser = ["zs", "acc", "travel", "tyre"])]
        output: String,
        /// The chart file, .png or .svg (default: frf-<output>.png beside FILE).
        #[arg(long)]
        out: Option<PathBuf>,
    },
}

/// The flags of `respmap best`.
#[derive(clap::Args, Debug)]
pub struct BestArgs {
    /// A sweep spec (its map is read from --results, run first if missing or stale) or a map (.parquet).
    input: String,
    /// The metric to minimise.
    #[arg(long, conflicts_with = "maximize")]
    minimize: Option<String>,
    /// The metric to maximise.
    #[arg(long)]
    maximize: Option<String>,
    /// A bound on a metric, METRIC<VALUE (also <=, >, >=); repeat for several.
    #[arg(long = "subject-to", value_name = "BOUND")]
    subject_to: Vec<String>,
    /// Only rows with KEY=VALUE (e.g. layout=shen-isd); repeat for several.
    #[arg(long = "where", value_name = "KEY=VALUE")]
    wheres: Vec<String>,
    /// Write the Pareto set of these metrics (all minimised), comma-separated.
    #[arg(long, value_delimiter = ',', value_name = "M1,M2")]
    pareto: Vec<String>,
    /// Which map of a spec: time, frequency or rms (needed when the spec writes several).
    #[arg(long)]
    map: Option<String>,
    /// Where a spec's maps are.
    #[arg(long, default_value = "results")]
    results: PathBuf,
    /// The Pareto file (default: pareto-<M1>-<M2>.parquet beside the map).
    #[arg(long)]
    out: Option<PathBuf>,
}

/// The map file `best` reads: the file given, or a spec's current map (run if missing or stale).
fn best_map(input: &str, map: Option<&str>, results: &std::path::Path) -> Result<PathBuf> {
    if input.ends_with(".parquet") {
        return Ok(PathBuf::from(input));
    }
    let plan = load(input, DEFAULT_MAX_POINTS)?;
    let maps: Vec<&str> = crate::jobs::run::stems(&plan)
        .into_iter()
        .filter(|s| *s != "frequency_curves")
        .collect();
    let stem = match map {
        Some(m) if maps.contains(&m) => m.to_string(),
        Some(m) => {
            return Err(Error::input(
                "--map",
                format!(
                    "{m:?} is not a map of this spec; its maps are {}",
                    maps.join(", ")
                ),
            ))
        }
        None if maps.len() == 1 => maps[0].to_string(),
        None => {
            return Err(Error::input(
                "--map",
                format!(
                    "the spec writes several maps; name one of {}",
                    maps.join(", ")
                ),
            ))
        }
    };
    let file = results.join(&plan.name).join(format!("{stem}.parquet"));
    let sha = crate::jobs::run::spec_sha256(&plan.spec_text);
    let current = crate::report::parquet::read_footer(&file).is_ok_and(|(m, _)| {
        m.get("respmap.spec_sha256") == Some(&sha)
            && m.get("respmap.version").map(String::as_str) == Some(env!("CARGO_PKG_VERSION"))
    });
    if !current {
        eprintln!("{}: missing or stale, running {input}", file.display());
        crate::jobs::run::run_plan(&plan, results, &|_| {})?;
    }
    Ok(file)
}

fn best(a: BestArgs) -> Result<()> {
    use crate::report::best::{describe_row, feasible, optimum, pareto, write_rows, Bound};
    let objective = a
        .minimize
        .clone()
        .map(|m| (m, false))
        .or(a.maximize.clone().map(|m| (m, true)));
    if objective.is_none() && a.pareto.is_empty() {
        return Err(Error::input(
            "--minimize",
            "say what is best: --minimize METRIC, --maximize METRIC or --pareto M1,M2",
        ));
    }
    let file = best_map(&a.input, a.map.as_deref(), &a.results)?;
    let map = crate::report::map_file::MapFile::read(&file)?;
    let bounds = a
        .subject_to
        .iter()
        .map(|s| Bound::parse(s))
        .collect::<Result<Vec<_>>>()?;
    let rows = feasible(&map, &bounds)?;
    let rows = crate::report::map_file::filter_rows(
        &map,
        rows,
        &crate::report::map_file::parse_wheres(&a.wheres)?,
    )?;
    let total = map.data.columns.first().map_or(0, |c| c.data.len());
    let mut conditions: Vec<String> = a.subject_to.clone();
    conditions.extend(a.wheres.iter().cloned());
    let cond = if conditions.is_empty() {
        String::new()
    } else {
        format!(" subject to {}", conditions.join(", "))
    };
    if let Some((objective, max)) = &objective {
        let r = optimum(&map, &rows, objective, *max)?;
        println!(
            "{} {objective}{cond}: {} of {total} points feasible; the best is point {}:",
            if *max { "maximise" } else { "minimise" },
            rows.len(),
            r
        );
        print!("{}", describe_row(&map, r));
    }
    if !a.pareto.is_empty() {
        let front = pareto(&map, &rows, &a.pareto)?;
        let out = a.out.clone().unwrap_or_else(|| {
            file.with_file_name(format!("pareto-{}.parquet", a.pareto.join("-")))
        });
        let selection = format!("pareto {}{cond}", a.pareto.join(","));
        write_rows(&map, &front, &out, &selection)?;
        println!(
            "Pareto set of {}{cond}: {} of {} feasible points, written to {}",
            a.pareto.join(", "),
            front.len(),
            rows.len(),
            out.display()
        );
    }
    Ok(())
}

/// The worker pool: `threads` workers, or one per core.
fn pool(threads: Option<usize>) -> Result<rayon::ThreadPool> {
    let mut builder = rayon::ThreadPoolBuilder::new();
    if let Some(n) = threads {
        if n == 0 {
            return Err(Error::input("--threads", "must be at least 1"));
        }
        builder = builder.num_threads(n);
    }
    builder
        .build()
        .map_err(|e| Error::Internal(format!("worker pool: {e}")))
}

fn beside(file: &std::path::Path, name: String) -> PathBuf {
    file.with_file_name(name)
}

fn plot(cmd: PlotCommand) -> Result<()> {
    use crate::report::chart;
    let written = match cmd {
        PlotCommand::Map {
            file,
            x,
            y,
            z,
            wheres,
            best,
            out,
        } => {
            let map = crate::report::map_file::MapFile::read(&file)?;
            let s = chart::slice(
                &map,
                &x,
                &y,
                &z,
                &crate::report::map_file::parse_wheres(&wheres)?,
            )?;
            let out = out.unwrap_or_else(|| beside(&file, format!("{z}-{x}-{y}.png")));
            let best = match best.as_str() {
                "max" => Some(true),
                "min" => Some(false),
                _ => None,
            };
            chart::plot_map(&s, best, &out)?;
            if let Some(b) = best.and_then(|m| chart::best_text(&s, m)) {
                println!("{b}");
            }
            out
        }
        PlotCommand::History {
            files,
            labels,
            y,
            out,
        } => {
            if labels.len() > files.len() {
                return Err(Error::input("--label", "more labels than files"));
            }
            let named: Vec<(PathBuf, String)> = files
                .iter()
                .enumerate()
                .map(|(k, f)| {
                    let l = labels.get(k).cloned().unwrap_or_else(|| {
                        f.file_stem()
                            .map_or("history".into(), |s| s.to_string_lossy().into_owned())
                    });
                    (f.clone(), l)
                })
                .collect();
            let lines = chart::history(&named, &y)?;
            let out = out.unwrap_or_else(|| beside(&files[0], format!("history-{y}.png")));
            chart::plot_lines(&lines, &out)?;
            out
        }
        PlotCommand::Frf {
            file,
            points,
            output,
            out,
        } => {
            let lines = chart::frf(&file, &output, &points)?;
            let out = out.unwrap_or_else(|| beside(&file, format!("frf-{output}.png")));
            chart::plot_lines(&lines, &out)?;
            out
        }
    };
    eprintln!("{}", written.display());
    Ok(())
}

/// A chunked run on disk: the spec, the folder and the chunk size it was run with.
#[derive(clap::Args, Debug)]
pub struct ChunkedRun {
    /// The sweep spec (TOML) the chunks were run from.
    spec: String,
    /// The output folder of the run; the chunks are under <out>/<name>/<job>/.
    #[arg(long, default_value = "results")]
    out: PathBuf,
    /// Points per chunk, as given to the run.
    #[arg(long, default_value_t = DEFAULT_CHUNK_POINTS)]
    chunk_points: u64,
    /// Largest grid allowed.
    #[arg(long, default_value_t = DEFAULT_MAX_POINTS)]
    max_points: u64,
}

impl ChunkedRun {
    fn load(&self) -> Result<(Plan, Chunking)> {
        let plan = load(&self.spec, self.max_points)?;
        let ch = Chunking::new(&plan, self.chunk_points)?;
        Ok((plan, ch))
    }
}

fn load(spec: &str, max_points: u64) -> Result<Plan> {
    let sf = SpecFile::read(spec)?;
    Plan::new(&sf, max_points)
}

pub fn main_with(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Run {
            spec,
            out,
            threads,
            quiet,
            max_points,
            chunked,
            chunk_points,
            shard,
            shard_from_env,
            shard_count,
        } => {
            let plan = load(&spec, max_points)?;
            let shard = match (shard, shard_from_env) {
                (Some(s), _) => Some(Shard::parse(&s)?),
                (None, true) => Some(Shard::from_env(shard_count, |v| std::env::var(v).ok())?),
                (None, false) => None,
            };
            let chunking = if chunked || shard.is_some() {
                let ch = Chunking::new(&plan, chunk_points)?;
                let shard = shard.unwrap_or(Shard::ALL);
                let work = chunks::work(&plan, &out, &ch, shard)?;
                Some((ch, shard, work))
            } else {
                None
            };
            let pool = pool(threads)?;
            let bar = if quiet || !std::io::stderr().is_terminal() {
                indicatif::ProgressBar::hidden()
            } else {
                let todo = chunking.as_ref().map_or(plan.total, |c| c.2.points);
                let b = indicatif::ProgressBar::new(todo);
                b.set_style(
                    indicatif::ProgressStyle::with_template(
                        "{spinner} {msg} [{bar:40}] {pos}/{len} points, {per_sec}, eta {eta}",
                    )
                    .expect("valid template")
                    .progress_chars("=> "),
                );
                b.set_message(plan.name.clone());
                b
            };
            let started = std::time::Instant::now();
            let set = |done| bar.set_position(done);
            let Some((ch, shard, work)) = chunking else {
                let summary = pool.install(|| crate::jobs::run::run_plan(&plan, &out, &set))?;
                bar.finish_and_clear();
                if !quiet {
                    let files: Vec<String> = summary
                        .paths
                        .iter()
                        .map(|p| p.display().to_string())
                        .collect();
                    eprintln!(
                        "{}: {} points ({} failed) in {:.2} s, {:.0} points/s",
                        files.join(", "),
                        summary.points,
                        summary.failed,
                        started.elapsed().as_secs_f64(),
                        summary.points as f64 / started.elapsed().as_secs_f64().max(1e-9)
                    );
                }
                return Ok(());
            };
            let failed = pool.install(|| chunks::run_chunks(&plan, &out, &ch, &work, &set))?;
            bar.finish_and_clear();
            if !quiet {
                let secs = started.elapsed().as_secs_f64();
                let rate = if work.points > 0 {
                    format!(", {:.0} points/s", work.points as f64 / secs.max(1e-9))
                } else {
                    String::new()
                };
                eprintln!(
                    "{}: shard {}/{}: {} chunks written ({} points, {} failed), {} already done, in {:.2} s{rate}",
                    out.join(&plan.name).display(),
                    shard.index,
                    shard.count,
                    work.todo.len(),
                    work.points,
                    failed,
                    work.done,
                    secs,
                );
            }
            Ok(())
        }
        Command::Plot(cmd) => plot(cmd),
        Command::Best(args) => best(args),
        Command::Nightly {
            sweeps,
            out,
            force,
            threads,
        } => {
            let pool = pool(threads)?;
            let started = std::time::Instant::now();
            let sum = pool.install(|| {
                crate::jobs::nightly::nightly(&sweeps, &out, force, &|line| eprintln!("{line}"))
            })?;
            eprintln!(
                "{}: {} specs run, {} unchanged, {} failed, in {:.2} s",
                sum.index.display(),
                sum.ran.len(),
                sum.skipped.len(),
                sum.failed.len(),
                started.elapsed().as_secs_f64()
            );
            if !sum.failed.is_empty() {
                let names: Vec<&str> = sum.failed.iter().map(|f| f.0.as_str()).collect();
                return Err(Error::input(
                    "nightly",
                    format!("{} failed (see above): {}", names.len(), names.join(", ")),
                ));
            }
            Ok(())
        }
        Command::Status(run) => {
            let (plan, ch) = run.load()?;
            print!("{}", chunks::status(&plan, &run.out, &ch)?);
            Ok(())
        }
        Command::Merge(run) => {
            let (plan, ch) = run.load()?;
            for p in chunks::merge(&plan, &run.out, &ch)? {
                println!("{}", p.display());
            }
            Ok(())
        }
        Command::Plan { spec, max_points } => {
            let plan = load(&spec, max_points)?;
            print!("{}", describe(&plan));
            Ok(())
        }
        Command::Simulate {
            spec,
            set,
            dt_out,
            out,
        } => {
            let mut plan = load(&spec, u64::MAX)?;
            if plan.random_time.is_some() || plan.rms.is_some() {
                return Err(Error::input(
                    "road.kind",
                    "simulate writes step-road histories only; use kind = \"step\" (random-road maps come from respmap run)",
                ));
            }
            for kv in &set {
                let (k, v) = kv
                    .split_once('=')
                    .ok_or_else(|| Error::input("--set", format!("{kv:?} is not KEY=VALUE")))?;
                plan.set(k.trim(), v.trim())?;
            }
            if !(dt_out.is_finite() && dt_out > 0.0) {
                return Err(Error::input(
                    "--dt-out",
                    "must be a positive number of seconds",
                ));
            }
            let hist = crate::jobs::run::simulate(&plan, dt_out)?;
            match out {
                None => {
                    let names: Vec<&str> = hist.columns.iter().map(|c| c.0).collect();
                    println!("{}", names.join(","));
                    let rows = hist.columns[0].1.len();
                    for r in 0..rows {
                        let line: Vec<String> =
                            hist.columns.iter().map(|c| format!("{}", c.1[r])).collect();
                        println!("{}", line.join(","));
                    }
                }
                Some(path) => {
                    let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("");
                    match ext {
                        "csv" => write_csv(&path, &hist.columns)?,
                        "parquet" => {
                            let cols: Vec<Column> = hist
                                .columns
                                .iter()
                                .map(|(n, v)| {
                                    Column::new(
                                        n,
                                        false,
                                        ColData::F64(v.iter().map(|x| Some(*x)).collect()),
                                    )
                                })
                                .collect();
                            let meta = [
                                ("respmap.spec", plan.spec_text.clone()),
                                ("respmap.version", env!("CARGO_PKG_VERSION").to_string()),
                                ("respmap.overrides", set.join(" ")),
                            ];
                            let mut w = ParquetOut::create(&path, &cols, &meta)?;
                            w.write_group(&cols)?;
                            w.finish()?;
                        }
                        _ => {
                            return Err(Error::input(
                                "--out",
                                format!("{}: use a .parquet or .csv file name", path.display()),
                            ))
                        }
                    }
                }
            }
            Ok(())
        }
    }
}

/// The text of `respmap plan`.
pub fn describe(plan: &Plan) -> String {
    let mut s = String::new();
    s.push_str(&format!("sweep {}", plan.name));
    if !plan.description.is_empty() {
        s.push_str(&format!(": {}", plan.description));
    }
    s.push('\n');
    let step = if plan.time {
        format!(
            ", step height {} m, horizon {} s",
            plan.height, plan.duration
        )
    } else {
        String::new()
    };
    s.push_str(&format!(
        "base: layout {}, law {}, sensor {}{step}\n",
        plan.base.layout,
        plan.base.law.name(),
        plan.base.sensor.name(),
    ));
    // The continuous laws' gains are listed only when a law of the plan reads them.
    let laws: Vec<crate::control::Law> = plan
        .axes
        .iter()
        .find_map(|a| match &a.values {
            crate::plan::AxisValues::Law(v) => Some(v.clone()),
            _ => None,
        })
        .unwrap_or_else(|| vec![plan.base.law]);
    let gain = |p: Param| {
        matches!(
            p,
            Param::CSky | Param::CGnd | Param::Alpha | Param::OmegaX | Param::DeadBand
        )
    };
    let swept = |name: &str| plan.axes.iter().any(|a| a.key == name);
    let mut fixed: Vec<String> = Param::ALL
        .iter()
        .filter(|p| !swept(p.name()))
        .filter(|p| !gain(**p) || laws.iter().any(|l| l.uses(**p)))
        .map(|p| format!("{} = {}", p.name(), plan.base.values[p.index()]))
        .collect();
    for (k, o) in plan.own.iter().enumerate() {
        if !swept(&o.name) {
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
            "work: {} frequency responses at {} frequencies, {} to {} Hz ({})\n",
            plan.total,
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
            "work: {} random-road simulations, {} realisations (seed {}) of {} s after {} s warm-up, Gd(n0) = {:e} m³ at {} m/s (RK4, dt = {:.3e} s)\n",
            plan.total,
            rt.realisations,
            rt.seed,
            rt.record,
            crate::road::simulated::WARM_UP,
            rt.road.gd_n0,
            rt.road.speed,
            crate::road::simulated::step_for(&rt.road, 0.0)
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
    s
}
