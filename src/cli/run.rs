//! `respmap run` (single files or chunks of a shard) and `respmap nightly`.

use std::io::IsTerminal;

use super::{load, pool, NightlyArgs, RunArgs};
use crate::error::{Error, Result};
use crate::jobs::chunks::{self, Chunking, Shard};

/// Runs a sweep, with a progress bar on a terminal and a summary line.
pub(super) fn run(a: RunArgs) -> Result<()> {
    let RunArgs {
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
    } = a;
    let plan = load(&spec, max_points)?;
    if !quiet {
        for w in plan.warnings() {
            eprintln!("warning: {w}");
        }
    }
    let shard = match (shard, shard_from_env) {
        (Some(s), _) => Some(Shard::parse(&s)?),
        // A variable that is set but not Unicode is read as its lossy text, so the shard's
        // parse names it and its value instead of calling it unset.
        (None, true) => Some(Shard::from_env(shard_count, |v| {
            std::env::var_os(v).map(|os| os.to_string_lossy().into_owned())
        })?),
        (None, false) => None,
    };
    let chunking = if chunked || shard.is_some() {
        let ch = Chunking::new(&plan, chunks::chunk_points(&plan, &out, chunk_points))?;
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
                "{spinner} {msg} [{bar:40}] {pos}/{len} points, {rate}, eta {eta}",
            )
            .expect("valid template")
            .with_key(
                "rate",
                |s: &indicatif::ProgressState, w: &mut dyn std::fmt::Write| {
                    let _ = w.write_str(&rate_text(s.per_sec()));
                },
            )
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
                "{}: {} points, {}, {}",
                files.join(", "),
                summary.points,
                summary.failed,
                timing(summary.points, started.elapsed().as_secs_f64())
            );
        }
        return Ok(());
    };
    let failed = pool.install(|| chunks::run_chunks(&plan, &out, &ch, &work, &set))?;
    bar.finish_and_clear();
    if !quiet {
        eprintln!(
            "{}: shard {}/{}: {} chunks written ({} points, {}), {} already done, {}",
            out.join(&plan.name).display(),
            shard.index,
            shard.count,
            work.todo.len(),
            work.points,
            failed,
            work.done,
            timing(work.points, started.elapsed().as_secs_f64()),
        );
    }
    Ok(())
}

/// "in 1.23 s, 2454 points/s", or, for a run too short to time a rate, "in 3 ms".
fn timing(points: u64, secs: f64) -> String {
    if secs < MIN_RATE_SECONDS {
        format!("in {:.0} ms", secs * 1e3)
    } else if points == 0 {
        format!("in {secs:.2} s")
    } else {
        format!("in {secs:.2} s, {}", rate_text(points as f64 / secs))
    }
}

/// A rate in points per second: whole points from 10 a second up, two significant digits
/// below (a slow random-road point reads "1.5 points/s", not "1 points/s").
fn rate_text(per_sec: f64) -> String {
    if per_sec >= 10.0 {
        format!("{per_sec:.0} points/s")
    } else {
        let digits = if per_sec >= 1.0 { 1 } else { 2 };
        format!("{per_sec:.digits$} points/s")
    }
}

/// Runs shorter than this (s) report their time only: a rate over a few milliseconds is
/// noise (process start and writing dominate).
const MIN_RATE_SECONDS: f64 = 0.05;

/// Regenerates every spec of a folder.
pub(super) fn nightly(a: NightlyArgs) -> Result<()> {
    let NightlyArgs {
        sweeps,
        out,
        force,
        threads,
    } = a;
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rates_and_times_read_as_a_person_expects() {
        assert_eq!(rate_text(2454.123), "2454 points/s");
        assert_eq!(timing(8, 0.003), "in 3 ms");
        assert_eq!(timing(0, 2.0), "in 2.00 s");
        assert_eq!(timing(4096, 0.25), "in 0.25 s, 16384 points/s");
        assert_eq!(timing(2, 1.35), "in 1.35 s, 1.5 points/s");
        assert_eq!(rate_text(0.4321), "0.43 points/s");
    }
}
