//! The command line: the flags of every subcommand ([`Cli`]) and one function per subcommand
//! ([`run`], [`best`], [`plot`], [`simulate`]): parse, build the plan, set up the worker pool
//! and the progress bar, report. No physics here.

use std::path::PathBuf;

use clap::{Parser, Subcommand};

mod best;
mod optimize;
mod pareto;
mod plot;
mod run;
pub mod signals;
mod simulate;

use crate::error::{Error, Result};
use crate::jobs::chunks::{self, Chunking};
use crate::plan::{Plan, DEFAULT_MAX_POINTS};

/// The output folder of every command that writes or reads maps, unless `-o/--out` names one.
pub const DEFAULT_OUT: &str = "results";
/// The grid points `optimize` starts from unless `--starts` says.
pub const DEFAULT_STARTS: usize = 3;
/// The ε levels of `optimize --pareto` unless `--points` says.
pub const DEFAULT_FRONT_POINTS: usize = 9;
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
    #[command(after_help = "Examples:
  respmap run sweeps/paper-step.toml                 # results/paper-step/time.parquet
  respmap run my-map.toml -o scratch -j 2 -q         # scratch/my-map/, two threads, no bar
  respmap run big.toml --chunked                     # resumable: one file per chunk
  respmap run big.toml --shard 0/4                   # chunks 0, 4, 8, … of four machines")]
    Run(RunArgs),
    /// Report the chunks of a chunked run that are done and those still missing.
    #[command(after_help = "Examples:
  respmap status big.toml                  # chunks done / total, the missing ids
  respmap status big.toml -o /scratch/maps")]
    Status(ChunkedRun),
    /// Write the single files <out>/<name>/<job>.parquet from a complete chunked run
    /// (the same bytes as an unchunked run).
    #[command(after_help = "Examples:
  respmap merge big.toml                   # results/big/time.parquet from results/big/time/
  respmap merge big.toml -o /scratch/maps")]
    Merge(ChunkedRun),
    /// Regenerate every spec in --sweeps: maps, the charts their [[chart]] tables declare,
    /// and <out>/index.md. Specs unchanged since their last run (same text, same engine) are skipped.
    #[command(after_help = "Examples:
  respmap nightly                          # sweeps/ -> results/, changed specs only
  respmap nightly --sweeps mine -o night --force")]
    Nightly(NightlyArgs),
    /// The best grid point of a map under bounds, or its Pareto set.
    #[command(after_help = "Examples:
  respmap best results/paper-b-k2/time.parquet --minimize acc_rms --subject-to \"travel_peak<0.025\"
  respmap best sweeps/paper-b-k2.toml --minimize zs_peak --where b=500      # runs the spec if needed
  respmap best my-map.toml -o scratch --pareto acc_rms,travel_peak --pareto-out front.parquet")]
    Best(BestArgs),
    /// The constrained optimum between grid points: a local search on the map's own job from
    /// its best feasible grid points, written to <out>/<name>/optimum.parquet.
    #[command(after_help = "Examples:
  respmap optimize sweeps/comfort-optimum.toml --minimize acc_rms --subject-to \"travel_rms<=0.011\"
  respmap optimize sweeps/paper-b-k2.toml --minimize zs_peak --over b,k2 --starts 5
  respmap optimize sweeps/comfort-optimum.toml --pareto acc_rms,travel_rms --points 9
  respmap plot front results/comfort-optimum/pareto.parquet")]
    Optimize(OptimizeArgs),
    /// Draw a design chart (PNG or SVG by the extension of --out) from respmap's Parquet.
    #[command(subcommand)]
    Plot(PlotCommand),
    /// Show the axes, the point count and the estimated work, without running.
    #[command(after_help = "Examples:
  respmap plan sweeps/paper-b-k2.toml")]
    Plan {
        /// The sweep spec (TOML).
        spec: String,
        /// Largest grid allowed.
        #[arg(long, default_value_t = DEFAULT_MAX_POINTS)]
        max_points: u64,
    },
    /// Write one time history (the spec's base point, with --set overrides).
    #[command(after_help = "Examples:
  respmap simulate sweeps/paper-step.toml -o seed.parquet
  respmap simulate sweeps/paper-step.toml --set b=500 --set law=passive -o passive.csv
  respmap simulate sweeps/paper-step.toml --dt-out 0.01 | head")]
    Simulate(SimulateArgs),
}

#[derive(Subcommand, Debug)]
pub enum PlotCommand {
    /// Heat map of one metric over two swept axes, with iso-lines, a colour bar and the best point.
    #[command(after_help = "Examples:
  respmap plot map results/paper-b-k2/time.parquet --x b --y k2 --z zs_peak
  respmap plot map results/isd-c-b/time.parquet --x b --y c --z acc_rms -o chart.svg
  respmap plot map results/comfort-b-c/rms.parquet --x b --y c --z acc_wk_rms --where layout=shen-isd --subject-to \"travel_rms<0.011\" --zmax 1.6")]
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
        /// Hatch the cells where this metric is above zero (e.g. contact_loss_time: where the
        /// tyre leaves the road).
        #[arg(long)]
        mark: Option<String>,
        /// A bound on a metric as in `best`, METRIC<VALUE (also <=, >, >=); repeat for several.
        /// Cells that break one are drawn pale and the best marked is the constrained one.
        #[arg(long = "subject-to", value_name = "BOUND")]
        subject_to: Vec<String>,
        /// The colour scale's low end (values below take its colour; default: the lowest).
        #[arg(long, value_name = "Z", allow_negative_numbers = true)]
        zmin: Option<f64>,
        /// The colour scale's high end (values above take its colour; default: the highest).
        #[arg(long, value_name = "Z", allow_negative_numbers = true)]
        zmax: Option<f64>,
        /// A log10 colour scale (positive values only; others are drawn at its low end).
        #[arg(long)]
        log_z: bool,
        /// The chart file, .png or .svg (default: <z>-<x>-<y>.png beside FILE).
        #[arg(short, long)]
        out: Option<PathBuf>,
    },
    /// Time histories from `respmap simulate --out FILE.parquet` files, one curve per file.
    #[command(after_help = "Examples:
  respmap plot history seed.parquet passive.parquet --label on-off --label passive --y z_s")]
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
        #[arg(short, long)]
        out: Option<PathBuf>,
    },
    /// The Pareto front refined by `respmap optimize --pareto`, with the grid's front points
    /// it started from.
    #[command(after_help = "Examples:
  respmap plot front results/comfort-optimum/pareto.parquet -o front.svg")]
    Front {
        /// A pareto.parquet file.
        file: PathBuf,
        /// The chart file, .png or .svg (default: front-<M1>-<M2>.png beside FILE).
        #[arg(short, long)]
        out: Option<PathBuf>,
    },
    /// Gain curves from frequency_curves.parquet for chosen plan points.
    #[command(after_help = "Examples:
  respmap plot frf results/isd-frf-b/frequency_curves.parquet --points 0,3 --output acc")]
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
        #[arg(short, long)]
        out: Option<PathBuf>,
    },
}

/// What is best, for `best` and `optimize`: the metric to minimise or maximise and the bounds.
#[derive(clap::Args, Debug)]
pub struct Goal {
    /// The metric to minimise.
    #[arg(long, conflicts_with = "maximize")]
    pub(super) minimize: Option<String>,
    /// The metric to maximise.
    #[arg(long)]
    pub(super) maximize: Option<String>,
    /// A bound on a metric, METRIC<VALUE (also <=, >, >=); repeat for several.
    #[arg(long = "subject-to", value_name = "BOUND")]
    pub(super) subject_to: Vec<String>,
}

/// The flags of `respmap best`.
#[derive(clap::Args, Debug)]
pub struct BestArgs {
    /// A sweep spec (its map is read from --out, run first if missing or stale) or a map (.parquet).
    pub(super) input: String,
    #[command(flatten)]
    pub(super) goal: Goal,
    /// Only rows with KEY=VALUE (e.g. layout=shen-isd); repeat for several.
    #[arg(long = "where", value_name = "KEY=VALUE")]
    pub(super) wheres: Vec<String>,
    /// Write the Pareto set of these metrics (all minimised), comma-separated.
    #[arg(long, value_delimiter = ',', value_name = "M1,M2")]
    pub(super) pareto: Vec<String>,
    /// Which map of a spec: time, frequency or rms (needed when the spec writes several).
    #[arg(long)]
    pub(super) map: Option<String>,
    /// The output folder of a spec's maps, as given to `run` (the spec's map is
    /// <out>/<name>/<map>.parquet). Also spelt --results.
    #[arg(short, long = "out", visible_alias = "results", default_value = DEFAULT_OUT)]
    pub(super) out: PathBuf,
    /// The Pareto file (default: pareto-<M1>-<M2>.parquet beside the map).
    #[arg(long, value_name = "FILE")]
    pub(super) pareto_out: Option<PathBuf>,
}

/// The flags of `respmap optimize`.
#[derive(clap::Args, Debug)]
pub struct OptimizeArgs {
    /// The sweep spec (TOML): its [sweep] gives the bounds, its map the starts (run first if
    /// missing or stale).
    pub(super) spec: String,
    #[command(flatten)]
    pub(super) goal: Goal,
    /// The parameters to optimise, comma-separated swept axes (default: every numeric axis
    /// with two values or more).
    #[arg(long, value_delimiter = ',', value_name = "P1,P2")]
    pub(super) over: Vec<String>,
    /// How many of the best feasible grid points to start from.
    #[arg(long, default_value_t = DEFAULT_STARTS)]
    pub(super) starts: usize,
    /// Refine the Pareto front of two metrics (both minimised) instead: min M1 subject to
    /// M2 <= ε at --points levels across the grid's front, to <out>/<name>/pareto.parquet.
    #[arg(long, value_delimiter = ',', value_name = "M1,M2")]
    pub(super) pareto: Vec<String>,
    /// The ε levels of --pareto.
    #[arg(long, default_value_t = DEFAULT_FRONT_POINTS)]
    pub(super) points: usize,
    /// The local method: cobyla (derivative-free, every job) or slsqp (on the exact
    /// sensitivities: the [rms] job and the linear frequency job's peaks).
    #[arg(long, default_value = "cobyla", value_parser = ["cobyla", "slsqp"])]
    pub(super) method: String,
    /// Write the exact sensitivities d{metric}_d{p} of every metric to every searched
    /// parameter at each answer (the [rms] job).
    #[arg(long)]
    pub(super) gradient: bool,
    /// Which map of the spec: time, frequency or rms (needed when the spec writes several).
    #[arg(long)]
    pub(super) map: Option<String>,
    /// Job runs allowed per start.
    #[arg(long, default_value_t = crate::jobs::optimize::DEFAULT_EVALUATIONS)]
    pub(super) max_evaluations: usize,
    /// The output folder of the spec's maps, as given to `run`.
    #[arg(short, long, default_value = DEFAULT_OUT)]
    pub(super) out: PathBuf,
    /// Worker threads (default: all cores). Results do not depend on it.
    #[arg(short = 'j', long)]
    pub(super) threads: Option<usize>,
}

/// The flags of `respmap run`.
#[derive(clap::Args, Debug)]
pub struct RunArgs {
    /// The sweep spec (TOML).
    pub(super) spec: String,
    /// Output folder; the map goes to <out>/<name>/.
    #[arg(short, long, default_value = DEFAULT_OUT)]
    pub(super) out: PathBuf,
    /// Worker threads (default: all cores). Results do not depend on it.
    #[arg(short = 'j', long)]
    pub(super) threads: Option<usize>,
    /// No progress bar and no summary line.
    #[arg(short, long)]
    pub(super) quiet: bool,
    /// Largest grid allowed.
    #[arg(long, default_value_t = DEFAULT_MAX_POINTS)]
    pub(super) max_points: u64,
    /// Write one file per chunk under <out>/<name>/<job>/ and skip chunks already done,
    /// so a killed run resumes where it stopped.
    #[arg(long)]
    pub(super) chunked: bool,
    /// Points per chunk (chunked runs; every shard of a sweep must use the same). Default:
    /// what the chunks already under --out were written with, else 65536.
    #[arg(long)]
    pub(super) chunk_points: Option<u64>,
    /// Run only the chunks c with c mod N = I (implies --chunked).
    #[arg(long, value_name = "I/N", conflicts_with = "shard_from_env")]
    pub(super) shard: Option<String>,
    /// Take the shard index I from SLURM_ARRAY_TASK_ID or JOB_COMPLETION_INDEX (implies --chunked).
    #[arg(long, requires = "shard_count")]
    pub(super) shard_from_env: bool,
    /// The number of shards N for --shard-from-env (only with it).
    #[arg(long, value_name = "N", requires = "shard_from_env")]
    pub(super) shard_count: Option<u64>,
}

/// The flags of `respmap nightly`.
#[derive(clap::Args, Debug)]
pub struct NightlyArgs {
    /// The folder of specs.
    #[arg(long, default_value = "sweeps")]
    pub(super) sweeps: PathBuf,
    /// Where the maps, charts and index go.
    #[arg(short, long, default_value = DEFAULT_OUT)]
    pub(super) out: PathBuf,
    /// Rerun every spec, changed or not.
    #[arg(long)]
    pub(super) force: bool,
    /// Worker threads (default: all cores).
    #[arg(short = 'j', long)]
    pub(super) threads: Option<usize>,
}

/// The flags of `respmap simulate`.
#[derive(clap::Args, Debug)]
pub struct SimulateArgs {
    /// The sweep spec (TOML); its base point is simulated (the sweep is ignored).
    pub(super) spec: String,
    /// Override a value: a model parameter, layout, law, sensor, height or duration.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub(super) set: Vec<String>,
    /// Sampling step of the history, s.
    #[arg(long, default_value_t = 0.001)]
    pub(super) dt_out: f64,
    /// On a random road (iso8608 with [time]): which realisation to drive, the map's r-th
    /// (default 0), over its warm-up and record.
    #[arg(long, value_name = "R")]
    pub(super) realisation: Option<u32>,
    /// Output file, .parquet or .csv (default: CSV on standard output).
    #[arg(short, long)]
    pub(super) out: Option<PathBuf>,
}

/// A chunked run on disk: the spec, the folder and the chunk size it was run with.
#[derive(clap::Args, Debug)]
pub struct ChunkedRun {
    /// The sweep spec (TOML) the chunks were run from.
    pub(super) spec: String,
    /// The output folder of the run; the chunks are under <out>/<name>/<job>/.
    #[arg(short, long, default_value = DEFAULT_OUT)]
    pub(super) out: PathBuf,
    /// Points per chunk, as given to the run. Default: read from the chunks on disk.
    #[arg(long)]
    pub(super) chunk_points: Option<u64>,
    /// Largest grid allowed.
    #[arg(long, default_value_t = DEFAULT_MAX_POINTS)]
    pub(super) max_points: u64,
}

impl ChunkedRun {
    pub(super) fn load(&self) -> Result<(Plan, Chunking)> {
        let plan = load(&self.spec, self.max_points)?;
        let n = chunks::chunk_points(&plan, &self.out, self.chunk_points);
        let ch = Chunking::new(&plan, n)?;
        Ok((plan, ch))
    }
}

fn load(spec: &str, max_points: u64) -> Result<Plan> {
    let sf = SpecFile::read(spec)?;
    Plan::new(&sf, max_points)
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

/// Writes `text` to standard output. A reader that closed the pipe (`respmap best … | head -1`)
/// has what it wanted: that is not an error, and nothing more is written.
pub(crate) fn say(text: &str) -> Result<()> {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
        Err(e) => Err(Error::file_because("standard output", "cannot write", e)),
        Ok(()) => Ok(()),
    }
}

/// Runs one command; `main` prints the error chain and picks the exit code.
pub fn main_with(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Run(args) => run::run(args),
        Command::Plot(cmd) => plot::plot(cmd),
        Command::Best(args) => best::best(args),
        Command::Optimize(args) if !args.pareto.is_empty() => pareto::front(&args),
        Command::Optimize(args) => optimize::optimize(args),
        Command::Nightly(args) => run::nightly(args),
        Command::Status(run) => {
            let (plan, ch) = run.load()?;
            say(&chunks::status(&plan, &run.out, &ch)?)
        }
        Command::Merge(run) => {
            let (plan, ch) = run.load()?;
            let files = chunks::merge(&plan, &run.out, &ch)?;
            let lines: String = files.iter().map(|p| format!("{}\n", p.display())).collect();
            say(&lines)
        }
        Command::Plan { spec, max_points } => say(&load(&spec, max_points)?.to_string()),
        Command::Simulate(args) => simulate::simulate(args),
    }
}
