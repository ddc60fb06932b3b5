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
