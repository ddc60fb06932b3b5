//! What a newcomer meets in the first hour: values typed back into `--where`, units per job,
//! warnings for axes that do nothing, readable summaries and numbers, suggestions for typos,
//! chunk sizes read from disk.

#[allow(unused_imports)]
use crate::util::*;

fn stderr(a: &assert_cmd::assert::Assert) -> String {
    String::from_utf8(a.get_output().stderr.clone()).unwrap()
}

fn out_text(a: &assert_cmd::assert::Assert) -> String {
    String::from_utf8(a.get_output().stdout.clone()).unwrap()
}

/// The binary with `args`, its standard output and error piped.
fn spawn_piped(args: &[&str]) -> std::process::Child {
    std::process::Command::new(assert_cmd::cargo::cargo_bin("respmap"))
        .args(args)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap()
}

/// A process that exited 0 and said nothing on standard error.
fn assert_quiet_success(done: &std::process::Output, what: &str) {
    assert!(done.status.success(), "{what}: {done:?}");
    let err = String::from_utf8_lossy(&done.stderr);
    assert!(done.stderr.is_empty(), "{what}: {err}");
}

/// `--where` takes a value as printed (four digits names the grid value it rounds to), and a
/// value that names none lists the values sorted as numbers, each of which types back.
#[test]
fn where_takes_the_values_it_prints() {
    let dir = tempfile::tempdir().unwrap();
    let spec = write(dir.path(), "s.toml", include_str!("specs/cmax30.toml"));
    let out = dir.path().join("o");
    run_args(&spec, &out, &[]).success();
    let map = out.join("cmax30/time.parquet");
    let m = map.to_str().unwrap();
    let best = |w: &str| {
        bin()
            .args(["best", m, "--minimize", "zs_peak", "--where", w])
            .assert()
    };
    // 1020.689… printed as 1021.
    let a = best("c_max=1021").success();
    assert!(
        out_text(&a).contains("c_max            1021 Ns/m"),
        "{}",
        out_text(&a)
    );
    let e = stderr(&best("c_max=1000").code(2));
    let listed = e
        .split("its values are ")
        .nth(1)
        .unwrap_or_else(|| panic!("{e}"))
        .trim();
    let values: Vec<&str> = listed.split(", ").collect();
    assert_eq!(values.len(), 30, "{e}");
    assert_eq!(&values[..3], &["800", "910.3", "1021"], "{e}");
    let nums: Vec<f64> = values.iter().map(|v| v.parse().unwrap()).collect();
    assert!(
        nums.windows(2).all(|w| w[0] < w[1]),
        "sorted as numbers: {e}"
    );
    for v in values {
        best(&format!("c_max={v}")).success();
    }
}

/// The frequency job's peaks are gains: `best` prints them in m/m and (m/s²)/m, and every map
/// carries its columns' units, own parameters included, in its metadata.
#[test]
fn units_come_from_the_job() {
    let dir = tempfile::tempdir().unwrap();
    let spec = write(
        dir.path(),
        "f.toml",
        "name = \"f\"\n[frequency]\npoints = 50\n[sweep]\nb = [220.0, 500.0]\n",
    );
    let out = dir.path().join("o");
    run_args(&spec, &out, &[]).success();
    let map = out.join("f/frequency.parquet");
    let a = bin()
        .args(["best", map.to_str().unwrap(), "--minimize", "zs_peak"])
        .assert()
        .success();
    let text = out_text(&a);
    assert!(
        text.contains(" m/m\n") && text.contains("(m/s²)/m"),
        "{text}"
    );
    assert!(
        !text.contains("zs_peak          ") || !text.contains(" m\n  zs_peak_freq"),
        "{text}"
    );
    let t = respmap::io::parquet::read_parquet(&map).unwrap();
    let units = &t.meta["respmap.units"];
    assert!(
        units.contains("zs_peak=m/m") && units.contains("b=kg"),
        "{units}"
    );
    // An own parameter's unit follows the element that reads it.
    let custom = write(
        dir.path(),
        "c.toml",
        &format!(
            "name = \"c\"\n[model]\nlayout = \"custom\"\n[model.params]\nkc = 10000.0\n{}[time]\nduration = 0.5\n",
            include_str!("specs/seed-network.toml").replace("value = \"k2\"", "value = \"kc\"")
        ),
    );
    run_args(&custom, &out, &[]).success();
    let t = respmap::io::parquet::read_parquet(&out.join("c/time.parquet")).unwrap();
    assert!(t.meta["respmap.units"].contains("kc=N/m"), "{:?}", t.meta);
}

/// An axis no job reads is a `warning:` line in `plan` and `run`, naming it and why; `plan`
/// lists only the fixed values some job reads; a run's summary names the failing job.
#[test]
fn axes_that_do_nothing_are_warned_about() {
    let dir = tempfile::tempdir().unwrap();
    let spec = write(dir.path(), "i.toml", include_str!("specs/idle-axes.toml"));
    let plan = out_text(
        &bin()
            .args(["plan", spec.to_str().unwrap()])
            .assert()
            .success(),
    );
    assert!(
        plan.contains(
            "warning: sweep.c_max: the spec's jobs (frequency) compute the passive linear system"
        ),
        "{plan}"
    );
    assert!(
        plan.contains("warning: sweep.b: no element of the layout (conventional) has the value b"),
        "{plan}"
    );
    assert!(!plan.contains("warning: sweep.k1"), "{plan}");
    assert!(plan.contains("estimate: about"), "{plan}");
    let out = dir.path().join("o");
    let run = stderr(
        &bin()
            .args(["run", spec.to_str().unwrap(), "--out"])
            .arg(&out)
            .assert()
            .success(),
    );
    assert!(run.contains("warning: sweep.c_max:"), "{run}");
    // On-off reads c_min and c_max, not c: the time job's plan does not list c.
    let onoff = write(dir.path(), "o.toml", include_str!("specs/small.toml"));
    let plan = out_text(
        &bin()
            .args(["plan", onoff.to_str().unwrap()])
            .assert()
            .success(),
    );
    let fixed = plan.lines().find(|l| l.starts_with("fixed:")).unwrap();
    assert!(
        fixed.contains("c_min = 800") && !fixed.contains(" c = 944"),
        "{fixed}"
    );
    // A failing frequency point (ISD at b = 0: undamped inside the band) is named by its job.
    let f = write(
        dir.path(),
        "fail.toml",
        "name = \"fail\"\n[frequency]\npoints = 20\n[sweep]\nb = [0.0, 220.0]\n",
    );
    let said = stderr(
        &bin()
            .args(["run", f.to_str().unwrap(), "--out"])
            .arg(&out)
            .assert()
            .success(),
    );
    assert!(
        said.contains("2 points, 1 failed (frequency 1), in "),
        "{said}"
    );
}

/// Typos get a suggestion, naming the table and key.
#[test]
fn near_misses_of_keys_are_suggested() {
    let dir = tempfile::tempdir().unwrap();
    for (body, needle) in [
        (
            "[model]\nc_maxx = 1.0\n[time]\n",
            "model.c_maxx: unknown key in",
        ),
        ("[model]\nc_maxx = 1.0\n[time]\n", "did you mean `c_max`?"),
        (
            "[time]\n[sweep]\nc_maxx = [1.0]\n",
            "sweep.c_maxx: unknown sweep key; did you mean c_max?",
        ),
    ] {
        let spec = write(dir.path(), "t.toml", &format!("name = \"t\"\n{body}"));
        let e = stderr(
            &bin()
                .args(["plan", spec.to_str().unwrap()])
                .assert()
                .code(2),
        );
        assert!(e.contains(needle), "{e}");
    }
}

/// `simulate` writes numbers in their shortest round-trip form and exits quietly when its
/// reader closes the pipe.
#[test]
fn simulate_numbers_read_back_and_a_closed_pipe_is_not_an_error() {
    use std::io::BufRead;
    let dir = tempfile::tempdir().unwrap();
    let spec = write(dir.path(), "s.toml", include_str!("specs/small.toml"));
    let a = bin()
        .args(["simulate", spec.to_str().unwrap()])
        .assert()
        .success();
    let text = out_text(&a);
    for field in text.lines().skip(1).flat_map(|l| l.split(',')) {
        // No run of leading zeros: small numbers are written in scientific notation.
        assert!(
            !field.trim_start_matches('-').starts_with("0.0000"),
            "{field}"
        );
        let v: f64 = field.parse().unwrap();
        assert_eq!(
            respmap::io::parquet::csv_number(v).parse::<f64>().unwrap(),
            v
        );
    }
    let mut child = spawn_piped(&["simulate", spec.to_str().unwrap(), "--dt-out", "0.00001"]);
    let mut first = String::new();
    std::io::BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut first)
        .unwrap();
    assert!(first.starts_with("t,"), "{first}");
    assert_quiet_success(&child.wait_with_output().unwrap(), "simulate | head -1");
}

/// `status` and `merge` read the chunk size from the chunks; a wrong one is named with the
/// value that fits, and no message suggests deleting results.
#[test]
fn status_reads_the_chunk_size_from_the_chunks() {
    let dir = tempfile::tempdir().unwrap();
    let spec = write(dir.path(), "s.toml", include_str!("specs/small.toml"));
    let out = dir.path().join("o");
    run_args(&spec, &out, &["--chunked", "--chunk-points", "3"]).success();
    let s = out_text(
        &bin()
            .args(["status", spec.to_str().unwrap(), "--out"])
            .arg(&out)
            .assert()
            .success(),
    );
    assert!(s.contains("3 of 3 chunks"), "{s}");
    bin()
        .args(["merge", spec.to_str().unwrap(), "--out"])
        .arg(&out)
        .assert()
        .success();
    let e = stderr(&run_args(&spec, &out, &["--chunked", "--chunk-points", "4"]).code(2));
    assert!(e.contains("--chunk-points 3"), "{e}");
    assert!(!e.contains("remove"), "{e}");
}

/// `results/index.md` names the folder the specs came from.
#[test]
fn the_index_names_the_sweeps_folder() {
    let dir = tempfile::tempdir().unwrap();
    let sweeps = dir.path().join("my-specs");
    std::fs::create_dir(&sweeps).unwrap();
    write(&sweeps, "b.toml", include_str!("specs/night-b.toml"));
    let out = dir.path().join("res");
    bin()
        .args(["nightly", "--sweeps"])
        .arg(&sweeps)
        .arg("--out")
        .arg(&out)
        .assert()
        .success();
    let index = std::fs::read_to_string(out.join("index.md")).unwrap();
    assert!(index.contains("my-specs/`"), "{index}");
}

/// A reader that closes the pipe at once (`| head -0`) is no error for the commands that
/// print: exit 0, nothing on stderr.
#[test]
fn printing_commands_exit_quietly_on_a_closed_pipe() {
    let dir = tempfile::tempdir().unwrap();
    let spec = write(dir.path(), "s.toml", include_str!("specs/small.toml"));
    let out = dir.path().join("o");
    run_args(&spec, &out, &[]).success();
    let map = out.join("small/time.parquet");
    let spec_s = spec.to_str().unwrap();
    for args in [
        vec!["best", map.to_str().unwrap(), "--minimize", "zs_peak"],
        vec!["plan", spec_s],
    ] {
        let mut child = spawn_piped(&args);
        drop(child.stdout.take());
        assert_quiet_success(&child.wait_with_output().unwrap(), &args.join(" "));
    }
}

/// The help of `plan` and `simulate` says what SPEC and --max-points are; a large plan hints
/// at --chunked; a chart over a column the map's job does not read says why it is null.
#[test]
fn help_hints_and_null_axes_say_what_they_mean() {
    for cmd in ["plan", "simulate"] {
        let h = out_text(&bin().args([cmd, "--help"]).assert().success());
        assert!(h.contains("The sweep spec (TOML)"), "{h}");
    }
    let h = out_text(&bin().args(["plan", "--help"]).assert().success());
    assert!(h.contains("Largest grid allowed"), "{h}");
    let dir = tempfile::tempdir().unwrap();
    let big = write(
        dir.path(),
        "big.toml",
        "name = \"big\"\n[control]\nlaw = \"on-off\"\n[time]\n[sweep]\nb = { start = 0.0, stop = 1000.0, steps = 2000 }\nk2 = { start = 1e3, stop = 1e5, steps = 1000 }\n",
    );
    let plan = out_text(
        &bin()
            .args(["plan", big.to_str().unwrap()])
            .assert()
            .success(),
    );
    assert!(
        plan.contains("hint: a run this size is better resumable: respmap run --chunked"),
        "{plan}"
    );
    // c_max is null in a frequency map (the job reads c): the chart says so.
    let f = write(
        dir.path(),
        "f.toml",
        "name = \"f\"\n[frequency]\npoints = 20\n[sweep]\nb = [220.0, 500.0]\nc_max = [1500.0, 2000.0]\n",
    );
    let out = dir.path().join("o");
    run_args(&f, &out, &[]).success();
    let map = out.join("f/frequency.parquet");
    let e = stderr(
        &bin()
            .args([
                "plot",
                "map",
                map.to_str().unwrap(),
                "--x",
                "b",
                "--y",
                "c_max",
                "--z",
                "zs_peak",
            ])
            .assert()
            .code(2),
    );
    assert!(
        e.contains("c_max is null in a row here: that row's job does not read it"),
        "{e}"
    );
}

/// A value printed to four digits names its grid value whatever its trailing zeros:
/// 15 848.9 on a log axis lists as `15850` in an error and as `15849` in `best`, and both
/// type back; a round number that is no grid value is still refused, and a printed value
/// that two grid values print as is ambiguous.
#[test]
fn where_takes_trailing_zeros_as_printed() {
    let dir = tempfile::tempdir().unwrap();
    let spec = write(
        dir.path(),
        "k.toml",
        "name = \"k\"\n[time]\nduration = 0.2\n[sweep]\nk2 = { start = 1e3, stop = 1e5, steps = 11, spacing = \"log\" }\nc = [944.0, 15848.0, 15851.0]\n",
    );
    let out = dir.path().join("o");
    run_args(&spec, &out, &[]).success();
    let map = out.join("k/time.parquet");
    let best = |w: &[&str]| {
        let mut args = vec!["best", map.to_str().unwrap(), "--minimize", "zs_peak"];
        for x in w {
            args.extend(["--where", x]);
        }
        bin().args(args).assert()
    };
    let e = stderr(&best(&["k2=17000", "c=944"]).code(2));
    assert!(e.contains("10000, 15850, 25120"), "{e}");
    for typed in ["k2=15850", "k2=15849", "k2=1.585e4", "k2=15848.93"] {
        let a = best(&[typed, "c=944"]).success();
        let text = out_text(&a);
        assert!(
            text.contains("k2               15849 N/m"),
            "{typed}: {text}"
        );
    }
    let e = stderr(&best(&["k2=20000", "c=944"]).code(2));
    assert!(e.contains("no row has k2 = 20000"), "{e}");
    // 15 848 and 15 851 both print as 15850 at four digits: the list gives them five.
    let e = stderr(&best(&["k2=1000", "c=15850"]).code(2));
    assert!(e.contains("could be any of 15848, 15851"), "{e}");
    best(&["k2=1000", "c=15851"]).success();
}

/// `best` on a random-road time map says when the leading designs lie within the best's
/// realisation spread (c 4 Ns/m apart), naming them; a design far away (c = 300) is not named,
/// and a map without a spread (the analytic job) says nothing of it.
#[test]
fn best_says_when_the_realisations_do_not_rank_the_leaders() {
    let dir = tempfile::tempdir().unwrap();
    let spec = write(
        dir.path(),
        "r.toml",
        "name = \"r\"\n[road]\nkind = \"iso8608\"\nclass = \"C\"\nspeed = 20.0\nrealisations = 3\n[time]\nduration = 2.0\n[sweep]\nc = [300.0, 940.0, 944.0, 948.0]\n",
    );
    let out = dir.path().join("o");
    run_args(&spec, &out, &[]).success();
    let map = out.join("r/time.parquet");
    let a = bin()
        .args(["best", map.to_str().unwrap(), "--minimize", "acc_rms"])
        .assert()
        .success();
    let text = out_text(&a);
    let note = text
        .lines()
        .find(|l| l.starts_with("note:"))
        .unwrap_or_else(|| panic!("{text}"));
    assert!(
        note.contains("2 other feasible design(s)") && note.contains("3 realisations"),
        "{note}"
    );
    assert!(!note.contains("point 0 "), "{note}");
    let rms = write(
        dir.path(),
        "a.toml",
        "name = \"a\"\n[road]\nkind = \"iso8608\"\nclass = \"C\"\nspeed = 20.0\n[rms]\n[sweep]\nc = [940.0, 944.0]\n",
    );
    run_args(&rms, &out, &[]).success();
    let a = bin()
        .args([
            "best",
            out.join("a/rms.parquet").to_str().unwrap(),
            "--minimize",
            "acc_rms",
        ])
        .assert()
        .success();
    assert!(!out_text(&a).contains("note:"));
}

/// docs/random-road-design.md runs as written: its shell blocks, in order, in an empty folder
/// with respmap on the PATH, exit 0, and print the design and numbers the page quotes.
#[test]
fn the_random_road_recipe_runs_as_written() {
    let page = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/random-road-design.md"),
    )
    .unwrap();
    let script: String = page
        .split("```sh\n")
        .skip(1)
        .map(|b| b.split("```").next().unwrap())
        .collect();
    assert!(script.matches("respmap ").count() >= 9, "{script}");
    let dir = tempfile::tempdir().unwrap();
    let bin_dir = assert_cmd::cargo::cargo_bin("respmap")
        .parent()
        .unwrap()
        .to_path_buf();
    let path = format!(
        "{}:{}",
        bin_dir.display(),
        std::env::var("PATH").unwrap_or_default()
    );
    let done = std::process::Command::new("bash")
        .args(["-euo", "pipefail", "-c", &script])
        .current_dir(dir.path())
        .env("PATH", path)
        .output()
        .unwrap();
    let out = String::from_utf8_lossy(&done.stdout).to_string();
    assert!(
        done.status.success(),
        "{out}\n{}",
        String::from_utf8_lossy(&done.stderr)
    );
    for quoted in [
        "122 of 420 points feasible; the best is point 97",
        "b                250 kg",
        "c                1340 Ns/m",
        "acc_wk_rms       1.269 m/s²",
        "travel_rms       0.01059 m",
        "tyre_load_ratio  0.2325",
    ] {
        assert!(out.contains(quoted), "{quoted}: {out}");
    }
    for f in [
        "ride/comfort.png",
        "ride-frf/acc.png",
        "ride-time/a_s.png",
        "ride-time/time.parquet",
    ] {
        assert!(dir.path().join("scratch").join(f).exists(), "{f}");
    }
    let t = respmap::io::parquet::read_parquet(&dir.path().join("scratch/ride-time/time.parquet"))
        .unwrap();
    let acc = f64_col(&t, "acc_rms")[1].unwrap();
    assert!((acc - 1.6685).abs() < 1e-4, "{acc}");
}
