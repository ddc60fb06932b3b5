//! Chunked, sharded and resumed runs: the bytes of a single run, clear errors, kill -9.

#[allow(unused_imports)]
use crate::util::*;

const STEP_BOTH: &str = include_str!("specs/step-both.toml");
const RANDOM_BOTH: &str = include_str!("specs/random-both.toml");

#[test]
fn shards_merge_to_the_bytes_of_a_single_run() {
    for (name, text) in [("both", STEP_BOTH), ("road", RANDOM_BOTH)] {
        let dir = tempfile::tempdir().unwrap();
        let spec = write(dir.path(), "s.toml", text);
        let single = dir.path().join("single");
        run_args(&spec, &single, &[]).success();
        let sharded = dir.path().join("sharded");
        for i in 0..3 {
            let s = format!("{i}/3");
            run_args(&spec, &sharded, &["--shard", &s, "--chunk-points", "5"]).success();
        }
        // Chunk files only, no single files and no temporary files.
        let top: Vec<_> = std::fs::read_dir(sharded.join(name))
            .unwrap()
            .map(|e| e.unwrap().file_name().into_string().unwrap())
            .collect();
        assert!(
            top.iter()
                .all(|n| !n.ends_with(".parquet") && !n.starts_with('.')),
            "{top:?}"
        );
        // A retried task and a resized array find every chunk done.
        let again = bin()
            .args(["run", spec.to_str().unwrap(), "--out"])
            .arg(&sharded)
            .args(["--shard", "1/2", "--chunk-points", "5"])
            .assert()
            .success();
        let said = String::from_utf8(again.get_output().stderr.clone()).unwrap();
        assert!(said.contains("0 chunks written (0 points"), "{said}");
        let status = chunked("status", &spec, &sharded, "5").success();
        let text = stdout(&status);
        let chunks = if name == "both" { 9 } else { 2 };
        assert!(
            text.contains(&format!("{chunks} of {chunks} chunks done")),
            "{text}"
        );
        chunked("merge", &spec, &sharded, "5").success();
        let want = single_files(&single.join(name));
        assert_eq!(want.len(), if name == "both" { 3 } else { 2 });
        assert_eq!(single_files(&sharded.join(name)), want, "{name}");
    }
}

#[test]
fn status_lists_missing_chunks_and_merge_refuses_them() {
    let dir = tempfile::tempdir().unwrap();
    let spec = write(dir.path(), "s.toml", STEP_BOTH);
    let out = dir.path().join("o");
    run_args(&spec, &out, &["--shard", "1/4", "--chunk-points", "4"]).success();
    let st = chunked("status", &spec, &out, "4").success();
    let text = stdout(&st);
    // 42 points in 11 chunks; shard 1/4 owns chunks 1, 5 and 9 (4 + 4 + 4 points).
    assert!(
        text.contains("3 of 11 chunks done (12 of 42 points)"),
        "{text}"
    );
    assert!(text.contains("missing chunks: 0, 2-4, 6-8, 10"), "{text}");
    chunked("merge", &spec, &out, "4")
        .code(2)
        .stderr(predicates::str::contains("8 of 11 chunks are missing"));
    assert!(!out.join("both/time.parquet").exists());
}

#[test]
fn shard_flags_and_foreign_chunks_are_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    let spec = write(dir.path(), "s.toml", STEP_BOTH);
    let out = dir.path().join("o");
    let err = |extra: &[&str], envs: &[(&str, &str)], needle: &str| {
        let mut c = bin();
        c.args(["run", spec.to_str().unwrap(), "--quiet", "--out"])
            .arg(&out)
            .args(extra)
            .env_remove("SLURM_ARRAY_TASK_ID")
            .env_remove("JOB_COMPLETION_INDEX");
        for (k, v) in envs {
            c.env(k, v);
        }
        c.assert().code(2).stderr(predicates::str::contains(needle));
    };
    err(
        &["--shard", "3/3"],
        &[],
        "--shard: shard index 3 is not below the shard count 3",
    );
    err(&["--shard", "two"], &[], "--shard: \"two\" is not I/N");
    err(
        &["--shard", "0/0"],
        &[],
        "--shard: the number of shards must be at least 1",
    );
    err(
        &["--chunked", "--chunk-points", "0"],
        &[],
        "--chunk-points: must be at least 1",
    );
    err(
        &["--shard-from-env", "--shard-count", "4"],
        &[],
        "--shard-from-env: neither SLURM_ARRAY_TASK_ID nor JOB_COMPLETION_INDEX is set",
    );
    err(
        &["--shard-from-env", "--shard-count", "4"],
        &[("SLURM_ARRAY_TASK_ID", "4")],
        "--shard-from-env: shard index 4 is not below the shard count 4",
    );
    err(
        &["--shard-from-env", "--shard-count", "4"],
        &[("JOB_COMPLETION_INDEX", "x")],
        "JOB_COMPLETION_INDEX=\"x\" is not a shard index",
    );
    // A shard count without --shard-from-env would be ignored: it is refused, naming both.
    err(&["--shard-count", "3"], &[], "--shard-from-env");
    // A set but non-Unicode index is named with its value, not called unset.
    {
        use std::os::unix::ffi::OsStrExt;
        let mut c = bin();
        c.args(["run", spec.to_str().unwrap(), "--quiet", "--out"])
            .arg(&out)
            .args(["--shard-from-env", "--shard-count", "4"])
            .env_remove("JOB_COMPLETION_INDEX")
            .env("SLURM_ARRAY_TASK_ID", std::ffi::OsStr::from_bytes(&[0xff]));
        c.assert().code(2).stderr(predicates::str::contains(
            "SLURM_ARRAY_TASK_ID=\"\u{fffd}\" is not a shard index",
        ));
    }
    assert!(!out.exists(), "a refused run wrote something");
    // The index from the environment picks the same chunks as --shard.
    bin()
        .args([
            "run",
            spec.to_str().unwrap(),
            "--quiet",
            "--chunk-points",
            "4",
            "--out",
        ])
        .arg(&out)
        .args(["--shard-from-env", "--shard-count", "4"])
        .env("JOB_COMPLETION_INDEX", "2")
        .env_remove("SLURM_ARRAY_TASK_ID")
        .assert()
        .success();
    let mut names: Vec<String> = std::fs::read_dir(out.join("both/time"))
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    names.sort();
    assert_eq!(
        names,
        [
            "chunk=000002.parquet",
            "chunk=000006.parquet",
            "chunk=000010.parquet"
        ]
    );
    // Chunks of another spec, or another chunk size, are not mixed in.
    let other = write(
        dir.path(),
        "t.toml",
        &STEP_BOTH.replace("duration = 2.0", "duration = 3.0"),
    );
    bin()
        .args([
            "run",
            other.to_str().unwrap(),
            "--quiet",
            "--chunked",
            "--chunk-points",
            "4",
            "--out",
        ])
        .arg(&out)
        .assert()
        .code(2)
        .stderr(predicates::str::contains(
            "belongs to another run (another spec",
        ));
    bin()
        .args([
            "run",
            spec.to_str().unwrap(),
            "--quiet",
            "--chunked",
            "--chunk-points",
            "8",
            "--out",
        ])
        .arg(&out)
        .assert()
        .code(2)
        .stderr(predicates::str::contains(
            "was written with --chunk-points 4, this run's is 8; pass --chunk-points 4",
        ));
}

/// Starts a run, waits until `ready` holds (or the run ends), then kills it with SIGKILL.
fn kill_when(mut cmd: std::process::Command, ready: impl Fn() -> bool) -> bool {
    let mut child = cmd.spawn().unwrap();
    let t0 = std::time::Instant::now();
    while !ready() {
        if child.try_wait().unwrap().is_some() {
            return false;
        }
        assert!(t0.elapsed().as_secs() < 120, "the run never got ready");
        std::thread::sleep(std::time::Duration::from_millis(2));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    true
}

const LONG: &str = include_str!("specs/long.toml");

#[test]
fn kill_9_then_rerun_gives_the_bytes_of_an_uninterrupted_run() {
    let dir = tempfile::tempdir().unwrap();
    let spec = write(dir.path(), "s.toml", LONG);
    let exe = assert_cmd::cargo::cargo_bin("respmap");
    let whole = dir.path().join("whole");
    run_args(&spec, &whole, &[]).success();
    let want = std::fs::read(whole.join("long/time.parquet")).unwrap();

    // Chunked: killed once at least one chunk is in place, then resumed.
    let out = dir.path().join("chunked");
    let time = out.join("long/time");
    let mut cmd = std::process::Command::new(&exe);
    cmd.args(["run", spec.to_str().unwrap(), "--quiet", "--threads", "1"])
        .args(["--chunked", "--chunk-points", "256", "--out"])
        .arg(&out);
    let visible = |d: &Path| -> Vec<PathBuf> {
        std::fs::read_dir(d)
            .map(|r| {
                r.map(|e| e.unwrap().path())
                    .filter(|p| !p.file_name().unwrap().to_string_lossy().starts_with('.'))
                    .collect()
            })
            .unwrap_or_default()
    };
    let killed = kill_when(cmd, || !visible(&time).is_empty());
    assert!(killed, "the run finished before it could be killed");
    // Every visible chunk is whole: a reader sees complete files only.
    let done = visible(&time);
    for p in &done {
        let (meta, rows) = respmap::io::parquet::read_footer(p).unwrap();
        let first: u64 = meta["respmap.first_point"].parse().unwrap();
        assert_eq!(rows, 256.min(4800 - first), "{}", p.display());
    }
    let st = chunked("status", &spec, &out, "256").success();
    let text = stdout(&st);
    assert!(
        text.contains(&format!("{} of 19 chunks done", done.len())),
        "{text}"
    );
    assert!(text.contains("missing chunks"), "{text}");
    run_args(&spec, &out, &["--chunked", "--chunk-points", "256"]).success();
    // The killed run's temporary file is gone, and the merged map is the whole run's.
    let hidden: Vec<_> = std::fs::read_dir(&time)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .filter(|n| n.starts_with('.'))
        .collect();
    assert!(hidden.is_empty(), "{hidden:?}");
    chunked("merge", &spec, &out, "256").success();
    assert!(std::fs::read(out.join("long/time.parquet")).unwrap() == want);

    // Unchunked: killed mid-run leaves no time.parquet, and a rerun writes the same bytes.
    let out = dir.path().join("single");
    let mut cmd = std::process::Command::new(&exe);
    cmd.args([
        "run",
        spec.to_str().unwrap(),
        "--quiet",
        "--threads",
        "1",
        "--out",
    ])
    .arg(&out);
    let started = || {
        std::fs::read_dir(out.join("long"))
            .map(|mut r| r.next().is_some())
            .unwrap_or(false)
    };
    assert!(
        kill_when(cmd, started),
        "the run finished before it could be killed"
    );
    assert!(!out.join("long/time.parquet").exists());
    run_args(&spec, &out, &[]).success();
    assert!(std::fs::read(out.join("long/time.parquet")).unwrap() == want);
    // The rerun cleared the dead run's temporary file.
    let names: Vec<_> = std::fs::read_dir(out.join("long"))
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names, vec![std::ffi::OsString::from("time.parquet")]);
}

/// SIGTERM and SIGINT stop a run with the shell's status (143, 130) and leave no file at
/// all: the run removes its own temporaries before it exits, single-file and chunked.
#[test]
fn sigterm_and_sigint_leave_no_temporary_file() {
    let dir = tempfile::tempdir().unwrap();
    let spec = write(dir.path(), "s.toml", LONG);
    let exe = assert_cmd::cargo::cargo_bin("respmap");
    let names = |d: &Path| -> Vec<String> {
        std::fs::read_dir(d)
            .map(|r| {
                r.map(|e| e.unwrap().file_name().into_string().unwrap())
                    .collect()
            })
            .unwrap_or_default()
    };
    for (k, (signal, status, chunked)) in [("TERM", 143, false), ("INT", 130, true)]
        .into_iter()
        .enumerate()
    {
        let out = dir.path().join(format!("o{k}"));
        let folder = if chunked {
            out.join("long/time")
        } else {
            out.join("long")
        };
        let mut cmd = std::process::Command::new(&exe);
        cmd.args(["run", spec.to_str().unwrap(), "--quiet", "--threads", "1"]);
        if chunked {
            cmd.args(["--chunked", "--chunk-points", "4800"]);
        }
        let mut child = cmd.arg("--out").arg(&out).spawn().unwrap();
        let t0 = std::time::Instant::now();
        while !names(&folder).iter().any(|n| n.contains(".tmp-")) {
            assert!(child.try_wait().unwrap().is_none(), "the run ended first");
            assert!(t0.elapsed().as_secs() < 120, "the run never started a file");
            std::thread::sleep(std::time::Duration::from_millis(2));
        }
        let sent = std::process::Command::new("kill")
            .args([format!("-{signal}"), child.id().to_string()])
            .status()
            .unwrap();
        assert!(sent.success());
        let code = child.wait().unwrap().code();
        assert_eq!(code, Some(status), "SIG{signal}");
        assert!(
            names(&folder).is_empty(),
            "SIG{signal}: {:?}",
            names(&folder)
        );
    }
}

/// STEP_BOTH run once as single files and once in chunks of 5 points: (the folder, the spec,
/// the single run's files, the chunked run's output folder).
fn single_and_chunked() -> (tempfile::TempDir, PathBuf, Vec<(String, Vec<u8>)>, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let spec = write(dir.path(), "s.toml", STEP_BOTH);
    let single = dir.path().join("single");
    run_args(&spec, &single, &[]).success();
    let want = single_files(&single.join("both"));
    let out = dir.path().join("o");
    run_args(&spec, &out, &["--chunked", "--chunk-points", "5"]).success();
    (dir, spec, want, out)
}

/// A byte flipped inside a finished chunk (its data pages or its footer) is found: `status`
/// names the chunk as damaged, `merge` refuses it (exit 2), and the next run recomputes only
/// that chunk, after which the merge is the single run's bytes again. Two runs of the same
/// chunks at once both succeed.
#[test]
fn damaged_chunks_are_found_recomputed_and_never_merged() {
    let (dir, spec, want, out) = single_and_chunked();
    let _keep = &dir;
    for (chunk, at) in [
        ("chunk=000001.parquet", 0.5),
        ("chunk=000003.parquet", 0.97),
    ] {
        let f = out.join("both/time").join(chunk);
        let mut bytes = std::fs::read(&f).unwrap();
        let k = (bytes.len() as f64 * at) as usize;
        bytes[k] ^= 0x5a;
        std::fs::write(&f, bytes).unwrap();
    }
    let text = stdout(&chunked("status", &spec, &out, "5").success());
    assert!(text.contains("damaged chunks: 1, 3"), "{text}");
    let e = String::from_utf8(
        chunked("merge", &spec, &out, "5")
            .code(2)
            .get_output()
            .stderr
            .clone(),
    )
    .unwrap();
    assert!(e.contains("chunks 1, 3 are damaged"), "{e}");
    // Two reruns at once: each recomputes the damaged chunks, neither fails.
    let run = || {
        std::process::Command::new(assert_cmd::cargo::cargo_bin("respmap"))
            .args([
                "run",
                spec.to_str().unwrap(),
                "--chunked",
                "--chunk-points",
                "5",
                "--out",
            ])
            .arg(&out)
            .output()
            .unwrap()
    };
    let (a, b) = std::thread::scope(|s| {
        let a = s.spawn(run);
        let b = s.spawn(run);
        (a.join().unwrap(), b.join().unwrap())
    });
    for o in [&a, &b] {
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    let text = stdout(&chunked("status", &spec, &out, "5").success());
    assert!(
        text.contains("complete") && !text.contains("damaged"),
        "{text}"
    );
    chunked("merge", &spec, &out, "5").success();
    assert_eq!(single_files(&out.join("both")), want);
}

/// Whatever byte of a chunk is flipped, no damaged value is ever merged: either `status`
/// finds the chunk damaged (and `merge` refuses), or the damage did not touch what the map
/// holds and the merge is still the single run's bytes.
#[test]
fn no_flipped_byte_reaches_a_merged_map() {
    let (dir, spec, want, out) = single_and_chunked();
    let _keep = &dir;
    let f = out.join("both/time/chunk=000002.parquet");
    let original = std::fs::read(&f).unwrap();
    let (mut found, mut harmless) = (0, 0);
    for k in (0..original.len()).step_by(original.len() / 24 + 1) {
        let mut bytes = original.clone();
        bytes[k] ^= 0x01;
        std::fs::write(&f, &bytes).unwrap();
        let a = chunked("status", &spec, &out, "5");
        let text = String::from_utf8(a.get_output().stdout.clone()).unwrap();
        if text.contains("damaged chunks: 2") {
            found += 1;
            chunked("merge", &spec, &out, "5").code(2);
        } else {
            // Undetected damage must have been harmless to the map's contents.
            let merged = chunked("merge", &spec, &out, "5");
            if merged.get_output().status.success() {
                assert_eq!(single_files(&out.join("both")), want, "byte {k}");
                harmless += 1;
            } else {
                found += 1;
            }
        }
    }
    std::fs::write(&f, &original).unwrap();
    assert!(found > 0, "no flip was found ({harmless} harmless)");
    eprintln!("flipped bytes: {found} found damaged, {harmless} harmless");
}

/// A bit flipped anywhere in a chunk never crashes a reader: every byte of a chunk with one
/// bit flipped (0x04 at even bytes, 0x10 at odd), read back in-process, is rows or an error,
/// never a panic. Where the decoder itself
/// gives up (a damaged dictionary page), `status` reports the chunk damaged (exit 0), `best`
/// and `plot` on the file exit 2 naming it, and the next chunked run recomputes it to the
/// bytes it had.
#[test]
fn a_flipped_bit_is_a_damaged_chunk_never_a_crash() {
    let dir = tempfile::tempdir().unwrap();
    let spec = write(
        dir.path(),
        "ch.toml",
        "name = \"ch\"\n[control]\nlaw = \"on-off\"\n[time]\nduration = 2.0\n[sweep]\nb = { start = 0.0, stop = 1000.0, steps = 20 }\nk2 = { start = 1e3, stop = 1e5, steps = 10, spacing = \"log\" }\n",
    );
    let out = dir.path().join("o");
    let s = spec.to_str().unwrap();
    bin()
        .args(["run", s, "-q", "--chunked", "--chunk-points", "50", "-o"])
        .arg(&out)
        .assert()
        .success();
    let chunk = out.join("ch/time/chunk=000002.parquet");
    let good = std::fs::read(&chunk).unwrap();
    let probe = dir.path().join("probe.parquet");
    let mut undecodable = None;
    for at in 0..good.len() {
        let mut bad = good.clone();
        bad[at] ^= if at % 2 == 0 { 0x04 } else { 0x10 };
        std::fs::write(&probe, &bad).unwrap();
        if let Err(e) = respmap::io::parquet::read_parquet(&probe) {
            if undecodable.is_none() && e.to_string().contains("pages do not decode") {
                undecodable = Some(bad);
            }
        }
    }
    let bad = undecodable.expect("some flip reaches the decoder's own failure");
    std::fs::write(&chunk, &bad).unwrap();
    let st = bin().args(["status", s, "-o"]).arg(&out).assert().success();
    assert!(stdout(&st).contains("damaged chunks: 2"), "{}", stdout(&st));
    for args in [
        vec!["best", chunk.to_str().unwrap(), "--minimize", "zs_peak"],
        vec![
            "plot",
            "map",
            chunk.to_str().unwrap(),
            "--x",
            "b",
            "--y",
            "k2",
            "--z",
            "zs_peak",
        ],
    ] {
        let e = bin().args(&args).assert().code(2);
        let msg = String::from_utf8_lossy(&e.get_output().stderr).to_string();
        assert!(
            msg.contains("is damaged") && !msg.contains("panicked"),
            "{msg}"
        );
    }
    bin()
        .args(["run", s, "-q", "--chunked", "-o"])
        .arg(&out)
        .assert()
        .success();
    assert_eq!(std::fs::read(&chunk).unwrap(), good);
}
