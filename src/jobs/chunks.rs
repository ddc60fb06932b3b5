//! Chunked, sharded and resumable runs. The plan's points 0..G−1 are cut into chunks of a
//! fixed size whose ids depend only on the plan and the chunk size, never on how many
//! workers run. Each chunk is one Parquet file per job, `<out>/<name>/<stem>/chunk=NNNNNN.parquet`,
//! written under a hidden temporary name and renamed into place. This module owns the
//! chunk ids, the shard selection (`c mod N = I`), the check that a chunk on disk is
//! complete and belongs to this run, `status`, and `merge` into single files.

use std::ops::Range;
use std::path::{Path, PathBuf};

use super::files::{
    base_meta, check_out, group_rows, open_map, remove_dead_temporaries, rows_for, schema_of, stems,
};
use super::run::{run_range, Failures, Shared};
use crate::error::{Error, Result};
use crate::io::parquet::{digest_holds, digest_matches, read_footer, read_parquet, Column};
use crate::plan::Plan;

/// Points per chunk unless `--chunk-points` says otherwise (one row group of a time map).
pub const DEFAULT_CHUNK_POINTS: u64 = 65_536;

/// The chunk size the chunks of `plan` under `out` were written with (their footers say),
/// if any are there.
pub fn chunk_points_on_disk(plan: &Plan, out: &Path) -> Option<u64> {
    let dir = out.join(&plan.name);
    for stem in stems(plan) {
        let Ok(entries) = std::fs::read_dir(dir.join(stem)) else {
            continue;
        };
        for e in entries.flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            if !(name.starts_with("chunk=") && name.ends_with(".parquet")) {
                continue;
            }
            let points = read_footer(&e.path())
                .ok()
                .and_then(|(m, _)| m.get("respmap.chunk_points")?.parse().ok());
            if points.is_some() {
                return points;
            }
        }
    }
    None
}

/// The chunk size of a command: `--chunk-points` if given, else what the chunks on disk were
/// written with, else [`DEFAULT_CHUNK_POINTS`].
pub fn chunk_points(plan: &Plan, out: &Path, flag: Option<u64>) -> u64 {
    flag.or_else(|| chunk_points_on_disk(plan, out))
        .unwrap_or(DEFAULT_CHUNK_POINTS)
}

/// How a plan is cut into chunks.
#[derive(Clone, Debug)]
pub struct Chunking {
    /// Points per chunk (the last chunk may hold fewer).
    pub points: u64,
    /// Number of chunks.
    pub count: u64,
    /// Digits of a chunk id in file names (at least 6).
    width: usize,
}

impl Chunking {
    pub fn new(plan: &Plan, chunk_points: u64) -> Result<Chunking> {
        if chunk_points == 0 {
            return Err(Error::input("--chunk-points", "must be at least 1"));
        }
        let count = plan.total.div_ceil(chunk_points);
        let width = count.saturating_sub(1).to_string().len().max(6);
        Ok(Chunking {
            points: chunk_points,
            count,
            width,
        })
    }

    /// The plan indices of chunk `id`.
    pub fn range(&self, plan: &Plan, id: u64) -> Range<u64> {
        let start = id * self.points;
        start..(start + self.points).min(plan.total)
    }

    fn name(&self, id: u64) -> String {
        format!("chunk={id:0w$}.parquet", w = self.width)
    }

    /// The file of chunk `id` for the job file `stem`.
    pub fn file(&self, dir: &Path, stem: &str, id: u64) -> PathBuf {
        dir.join(stem).join(self.name(id))
    }

    /// The metadata of chunk `id`: the run's, plus where the chunk sits in the plan.
    fn meta(&self, plan: &Plan, id: u64) -> Vec<(&'static str, String)> {
        let mut m = base_meta(plan);
        let r = self.range(plan, id);
        m.push(("respmap.chunk", id.to_string()));
        m.push(("respmap.chunks", self.count.to_string()));
        m.push(("respmap.chunk_points", self.points.to_string()));
        m.push(("respmap.plan_points", plan.total.to_string()));
        m.push(("respmap.first_point", r.start.to_string()));
        m
    }
}

/// Which chunks one invocation runs: those with id mod `count` = `index`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    pub index: u64,
    pub count: u64,
}

impl Shard {
    /// All chunks.
    pub const ALL: Shard = Shard { index: 0, count: 1 };

    /// Parses `I/N` (`--shard`).
    pub fn parse(s: &str) -> Result<Shard> {
        let bad = || {
            Error::input(
                "--shard",
                format!("{s:?} is not I/N with 0 ≤ I < N, e.g. --shard 0/4"),
            )
        };
        let (i, n) = s.split_once('/').ok_or_else(bad)?;
        let index: u64 = i.trim().parse().map_err(|_| bad())?;
        let count: u64 = n.trim().parse().map_err(|_| bad())?;
        Shard::new(index, count, "--shard")
    }

    /// Takes I from `SLURM_ARRAY_TASK_ID` or `JOB_COMPLETION_INDEX` (`--shard-from-env`).
    pub fn from_env(count: Option<u64>, get: impl Fn(&str) -> Option<String>) -> Result<Shard> {
        let count = count.ok_or_else(|| {
            Error::input(
                "--shard-count",
                "--shard-from-env needs the number of shards, e.g. --shard-count 8",
            )
        })?;
        for var in ["SLURM_ARRAY_TASK_ID", "JOB_COMPLETION_INDEX"] {
            if let Some(v) = get(var) {
                let index: u64 = v.trim().parse().map_err(|_| {
                    Error::input(
                        "--shard-from-env",
                        format!("{var}={v:?} is not a shard index (a whole number)"),
                    )
                })?;
                return Shard::new(index, count, "--shard-from-env");
            }
        }
        Err(Error::input(
            "--shard-from-env",
            "neither SLURM_ARRAY_TASK_ID nor JOB_COMPLETION_INDEX is set; run inside an array job or pass --shard I/N",
        ))
    }

    fn new(index: u64, count: u64, key: &str) -> Result<Shard> {
        if count == 0 {
            return Err(Error::input(key, "the number of shards must be at least 1"));
        }
        if index >= count {
            return Err(Error::input(
                key,
                format!(
                    "shard index {index} is not below the shard count {count} (indices run 0..{})",
                    count - 1
                ),
            ));
        }
        Ok(Shard { index, count })
    }

    pub fn owns(&self, chunk: u64) -> bool {
        chunk % self.count == self.index
    }
}

/// What a chunk's file on disk is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum State {
    Done,
    Missing,
    /// On disk but damaged: its footer or its rows do not read back as written.
    Damaged,
}

/// Whether chunk `id`'s file for `stem` is on disk, whole, and of this run; `verify` also
/// decodes it against its digest. A file of another run (other spec, engine version, chunk
/// size) is an error: mixing it in would give a dataset of two runs.
fn file_done(
    plan: &Plan,
    ch: &Chunking,
    path: &Path,
    stem: &str,
    id: u64,
    verify: bool,
) -> Result<State> {
    if !path.exists() {
        return Ok(State::Missing);
    }
    // A file whose footer does not read cannot be one this engine renamed into place.
    let Ok((meta, rows)) = read_footer(path) else {
        return Ok(State::Damaged);
    };
    let want = ch.meta(plan, id);
    for (key, value) in want.iter().filter(|(k, _)| *k != "respmap.spec") {
        let have = meta.get(*key).map(String::as_str).unwrap_or("(none)");
        if have != value && digest_holds(path, &meta) == Some(false) {
            // Not another run's file: this one's footer or rows were damaged.
            return Ok(State::Damaged);
        }
        if have != value {
            let (flag, what, fix) = match *key {
                "respmap.chunk_points" => (
                    "--chunk-points",
                    "another --chunk-points",
                    format!("pass --chunk-points {have} to continue that run"),
                ),
                k => (
                    "--out",
                    match k {
                        "respmap.spec_sha256" => "another spec",
                        "respmap.version" => "another respmap version",
                        _ => "another plan",
                    },
                    format!(
                        "choose another --out for this run (or move {} away)",
                        path.parent().unwrap_or(path).display()
                    ),
                ),
            };
            return Err(Error::input(
                flag,
                format!(
                    "{} belongs to another run ({what}: {key} is {have}, this run's is {value}); {fix}",
                    path.display()
                ),
            ));
        }
    }
    // One row per point; curves have no rows for a failed point.
    let r = ch.range(plan, id);
    let most = rows_for(plan, stem, r.end - r.start);
    let whole = if stem == "frequency_curves" {
        rows <= most
    } else {
        rows == most
    };
    // The rows must read back as written (the digest in the footer).
    let holds = !verify || digest_holds(path, &meta) == Some(true);
    Ok(if whole && holds {
        State::Done
    } else {
        State::Damaged
    })
}

/// The state of chunk `id`: done when every file is; damaged when any file is.
fn chunk_state(plan: &Plan, ch: &Chunking, dir: &Path, id: u64, verify: bool) -> Result<State> {
    let mut state = State::Done;
    for stem in stems(plan) {
        let path = ch.file(dir, stem, id);
        state = state.max(file_done(plan, ch, &path, stem, id, verify)?);
    }
    Ok(state)
}

/// Chunk files in `dir/<stem>/` whose names are not chunks of this plan (another chunk size,
/// a larger grid): an error, since readers would take them in.
fn check_strays(plan: &Plan, ch: &Chunking, dir: &Path) -> Result<()> {
    for stem in stems(plan) {
        let folder = dir.join(stem);
        let Ok(entries) = std::fs::read_dir(&folder) else {
            continue;
        };
        for e in entries.flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            if name.starts_with('.') || !name.ends_with(".parquet") {
                continue;
            }
            let ours = name
                .strip_prefix("chunk=")
                .and_then(|n| n.strip_suffix(".parquet"))
                .and_then(|n| n.parse::<u64>().ok())
                .is_some_and(|id| id < ch.count && ch.name(id) == name);
            if !ours {
                let path = folder.join(&name);
                let theirs = read_footer(&path)
                    .ok()
                    .and_then(|(m, _)| m.get("respmap.chunk_points").cloned())
                    .filter(|n| *n != ch.points.to_string());
                if let Some(n) = theirs {
                    return Err(Error::input(
                        "--chunk-points",
                        format!(
                            "{} was written with --chunk-points {n}, this run's is {}; pass --chunk-points {n} to continue that run, or choose another --out",
                            path.display(),
                            ch.points
                        ),
                    ));
                }
                return Err(Error::input(
                    "--out",
                    format!(
                        "{} is not a chunk of this run (its {} chunks of {} points are {} … {}); choose another --out (or move {} away)",
                        path.display(),
                        ch.count,
                        ch.points,
                        ch.name(0),
                        ch.name(ch.count.saturating_sub(1)),
                        folder.display()
                    ),
                ));
            }
        }
    }
    Ok(())
}

/// What a sharded invocation has to do.
pub struct Work {
    /// Chunks of this shard still to compute, in id order.
    pub todo: Vec<u64>,
    /// Chunks of this shard already complete.
    pub done: u64,
    /// Points in `todo`.
    pub points: u64,
    /// Chunks of `todo` that are on disk but damaged (they are recomputed).
    pub damaged: Vec<u64>,
}

/// Checks the folder and finds the chunks of `shard` still missing or damaged (each chunk
/// on disk decoded against its digest).
pub fn work(plan: &Plan, out: &Path, ch: &Chunking, shard: Shard) -> Result<Work> {
    scan(plan, out, ch, shard, true)
}

/// [`work`], decoding the chunks only if `verify` (merge decodes them itself).
fn scan(plan: &Plan, out: &Path, ch: &Chunking, shard: Shard, verify: bool) -> Result<Work> {
    check_out(out)?;
    let dir = out.join(&plan.name);
    check_strays(plan, ch, &dir)?;
    let mut w = Work {
        todo: vec![],
        done: 0,
        points: 0,
        damaged: vec![],
    };
    for id in (0..ch.count).filter(|&c| shard.owns(c)) {
        let state = chunk_state(plan, ch, &dir, id, verify)?;
        if state == State::Damaged {
            w.damaged.push(id);
        }
        if state == State::Done {
            w.done += 1;
        } else {
            let r = ch.range(plan, id);
            w.points += r.end - r.start;
            w.todo.push(id);
        }
    }
    Ok(w)
}

/// Removes the temporary files a killed run left for chunk `id`: only those whose process
/// is gone, so that a second run of the same chunks (a re-queued task) leaves the first
/// one's live files alone; both then rename the same bytes into place.
fn remove_leftovers(ch: &Chunking, dir: &Path, stem: &str, id: u64) {
    remove_dead_temporaries(&ch.file(dir, stem, id));
}

/// Computes and writes the chunks of `work` on the current rayon pool. `progress` gets the
/// points finished so far. Returns the failed points.
pub fn run_chunks(
    plan: &Plan,
    out: &Path,
    ch: &Chunking,
    work: &Work,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<Failures> {
    let dir = out.join(&plan.name);
    let shared = Shared::new(plan);
    let (mut failed, mut finished) = (Failures::default(), 0);
    for &id in &work.todo {
        let dests: Vec<(&str, PathBuf)> = stems(plan)
            .into_iter()
            .map(|s| (s, ch.file(&dir, s, id)))
            .collect();
        for (stem, _) in &dests {
            remove_leftovers(ch, &dir, stem, id);
        }
        let range = ch.range(plan, id);
        let n = range.end - range.start;
        failed.add(run_range(
            plan,
            &shared,
            range,
            &dests,
            &ch.meta(plan, id),
            &|d| progress(finished + d),
        )?);
        finished += n;
    }
    Ok(failed)
}

/// Compact list of chunk ids: `0-3, 7, 9-10`.
fn id_list(ids: &[u64]) -> String {
    let mut parts = vec![];
    let mut i = 0;
    while i < ids.len() {
        let mut j = i;
        while j + 1 < ids.len() && ids[j + 1] == ids[j] + 1 {
            j += 1;
        }
        parts.push(if i == j {
            ids[i].to_string()
        } else {
            format!("{}-{}", ids[i], ids[j])
        });
        i = j + 1;
    }
    parts.join(", ")
}

/// The text of `respmap status`: chunks done of the total, points, and the missing ids.
pub fn status(plan: &Plan, out: &Path, ch: &Chunking) -> Result<String> {
    let w = work(plan, out, ch, Shard::ALL)?;
    let dir = out.join(&plan.name);
    let mut s = format!(
        "{}: {} of {} chunks done ({} of {} points), {} points per chunk, in {}/{{{}}}/\n",
        plan.name,
        w.done,
        ch.count,
        plan.total - w.points,
        plan.total,
        ch.points,
        dir.display(),
        stems(plan).join(",")
    );
    if w.todo.is_empty() {
        s.push_str("complete\n");
    } else {
        s.push_str(&format!("missing chunks: {}\n", id_list(&w.todo)));
    }
    if !w.damaged.is_empty() {
        s.push_str(&format!(
            "damaged chunks: {} (their files do not read back as written; the next run recomputes them)\n",
            id_list(&w.damaged)
        ));
    }
    Ok(s)
}

/// Every plan point once, in order, in a merged map (curves: in order, within the plan).
fn check_points(plan: &Plan, stem: &str, cols: &[Column], dir: &Path) -> Result<()> {
    let Some(crate::io::parquet::ColData::U64(points)) = cols.first().map(|c| &c.data) else {
        return Err(Error::file(
            dir.join(stem),
            "its chunks have no point column",
        ));
    };
    let ok = if stem == "frequency_curves" {
        points.windows(2).all(|w| w[0] <= w[1]) && points.iter().all(|p| *p < plan.total)
    } else {
        points.len() as u64 == plan.total && points.iter().enumerate().all(|(i, p)| *p == i as u64)
    };
    if ok {
        Ok(())
    } else {
        let bad = points
            .iter()
            .enumerate()
            .find(|(i, p)| **p != *i as u64)
            .map_or(String::new(), |(i, p)| format!(" (row {i} has point {p})"));
        Err(Error::file(
            dir.join(stem),
            format!(
                "its chunks do not hold every plan point once, in order{bad}; run the sweep again"
            ),
        ))
    }
}

/// Writes `<out>/<name>/<stem>.parquet` from the complete chunks: the same bytes as a
/// single-machine `respmap run`. Every chunk must be done and read back as written (each is
/// decoded once, and checked against its digest there); the files are renamed into place
/// only when all of them are written.
pub fn merge(plan: &Plan, out: &Path, ch: &Chunking) -> Result<Vec<PathBuf>> {
    let w = scan(plan, out, ch, Shard::ALL, false)?;
    // Chunks the scan found damaged are named with those that fail their digest below.
    let missing: Vec<u64> = w
        .todo
        .iter()
        .copied()
        .filter(|id| !w.damaged.contains(id))
        .collect();
    if !missing.is_empty() {
        return Err(Error::input(
            "merge",
            format!(
                "{} of {} chunks are missing ({}); run the sweep to completion first (respmap status shows progress)",
                missing.len(),
                ch.count,
                id_list(&missing)
            ),
        ));
    }
    let dir = out.join(&plan.name);
    // The scan's verdict stands: a chunk whose footer says another row count is damaged
    // even where its pages still decode to their digest.
    let (mut paths, mut staged, mut damaged) = (vec![], vec![], w.damaged.clone());
    for stem in stems(plan) {
        let mut cols: Vec<Column> = schema_of(plan, stem);
        for id in 0..ch.count {
            if damaged.contains(&id) {
                continue;
            }
            let path = ch.file(&dir, stem, id);
            let Some(chunk) = read_parquet(&path)
                .ok()
                .filter(|c| digest_matches(c) == Some(true))
            else {
                damaged.push(id);
                continue;
            };
            if chunk.columns.len() != cols.len() {
                return Err(Error::file(&path, "its columns are not this run's"));
            }
            for (c, read) in cols.iter_mut().zip(chunk.columns) {
                if c.name != read.name || !c.data.append(read.data) {
                    return Err(Error::file(
                        &path,
                        format!("column {} is not this run's", read.name),
                    ));
                }
            }
        }
        if !damaged.is_empty() {
            continue;
        }
        check_points(plan, stem, &cols, &dir)?;
        let dest = dir.join(format!("{stem}.parquet"));
        let mut wr = open_map(plan, stem, &dest, &base_meta(plan))?;
        let rows = cols.first().map(|c| c.data.len()).unwrap_or(0);
        let group = group_rows(plan, stem).max(1) as usize;
        // A single run writes one empty row group for an empty map, none for empty curves.
        let empty_group = rows == 0 && stem != "frequency_curves";
        let mut start = 0;
        while start < rows || empty_group {
            let end = (start + group).min(rows);
            let part: Vec<Column> = cols
                .iter()
                .map(|c| Column {
                    name: c.name.clone(),
                    nullable: c.nullable,
                    data: c.data.slice(start..end),
                })
                .collect();
            wr.write_group(&part)?;
            if rows == 0 {
                break;
            }
            start = end;
        }
        staged.push(wr.close()?);
        paths.push(dest);
    }
    if !damaged.is_empty() {
        damaged.sort_unstable();
        damaged.dedup();
        // The staged files are dropped, so removed: nothing is half-merged.
        return Err(Error::input(
            "merge",
            format!(
                "chunks {} are damaged (their files do not read back as written); run the sweep again to recompute them, then merge",
                id_list(&damaged)
            ),
        ));
    }
    crate::io::staged::commit_all(staged)?;
    Ok(paths)
}
