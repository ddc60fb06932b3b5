//! Charts, the nightly regeneration and best designs.

#[allow(unused_imports)]
use crate::util::*;

const MAP3: &str = include_str!("specs/map3.toml");

/// A run of MAP3 in a fresh folder: the folder, the output folder and the map.
fn map3() -> (tempfile::TempDir, PathBuf, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let spec = write(dir.path(), "s.toml", MAP3);
    let out = dir.path().join("o");
    run_args(&spec, &out, &[]).success();
    let map = out.join("map3/time.parquet");
    (dir, out, map)
}

#[test]
fn plot_map_draws_a_heat_map_and_names_the_best_point() {
    let (dir, out, map) = map3();
    let m = map.to_str().unwrap();
    let png = dir.path().join("m.png");
    let a = plot_cmd(&[
        "map",
        m,
        "--x",
        "b",
        "--y",
        "k2",
        "--z",
        "zs_peak",
        "--where",
        "c_max=1500",
    ])
    .success();
    // Default file name beside the map.
    assert!(out.join("map3/zs_peak-b-k2.png").exists());
    let said = stdout(&a);
    // The best point, found independently from the rows of the file.
    let t = respmap::io::parquet::read_parquet(&map).unwrap();
    let (z, cm, b) = (
        f64_col(&t, "zs_peak"),
        f64_col(&t, "c_max"),
        f64_col(&t, "b"),
    );
    let (k, best) = (0..z.len())
        .filter(|&r| cm[r] == Some(1500.0))
        .map(|r| (r, z[r].unwrap()))
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .unwrap();
    let shown = format!(
        "min zs_peak = {} m at b = {} kg",
        respmap::report::chart::num(best),
        b[k].unwrap()
    );
    assert!(said.starts_with(&shown), "{said} vs {shown}");
    let p = png.to_str().unwrap();
    plot_cmd(&[
        "map",
        m,
        "--x",
        "b",
        "--y",
        "k2",
        "--z",
        "acc_rms",
        "--where",
        "c_max=1200",
        "--best",
        "max",
        "--out",
        p,
    ])
    .success();
    let (w, h, var) = png_stats(&png);
    assert_eq!((w, h), (1000, 760));
    assert!(
        var > 500.0,
        "the chart looks blank (grey-level variance {var})"
    );
    // SVG by extension: one rectangle per cell at least, the title and the axis names.
    let svg = dir.path().join("m.svg");
    let sv = svg.to_str().unwrap();
    plot_cmd(&[
        "map",
        m,
        "--x",
        "k2",
        "--y",
        "b",
        "--z",
        "zs_peak",
        "--where",
        "c_max=1500",
        "--out",
        sv,
    ])
    .success();
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(text.matches("<rect").count() >= 35, "cells missing");
    assert!(
        text.contains("map3: zs_peak over k2 × b")
            && text.contains("b (kg)")
            && text.contains("k2 (N/m)")
    );
    // Nothing but the charts: the temporary files were renamed.
    let hidden: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .filter(|n| n.starts_with('.'))
        .collect();
    assert!(hidden.is_empty(), "{hidden:?}");
}

#[test]
fn plot_errors_name_the_flag_and_the_fix() {
    let (dir, _out, map) = map3();
    let m = map.to_str().unwrap();
    let fails = |args: &[&str], needle: &str| {
        plot_cmd(args)
            .code(2)
            .stderr(predicates::str::contains(needle));
    };
    let base = ["map", m, "--x", "b", "--y", "k2"];
    let with = |extra: &[&'static str]| -> Vec<String> {
        base.iter()
            .map(|s| s.to_string())
            .chain(extra.iter().map(|s| s.to_string()))
            .collect()
    };
    let v = with(&["--z", "zs_peak"]);
    let args: Vec<&str> = v.iter().map(String::as_str).collect();
    fails(
        &args,
        "--where: the map also varies over c_max (1200, 1500); fix it, e.g. --where c_max=1200",
    );
    let v = with(&["--z", "zs_peek", "--where", "c_max=1500"]);
    let args: Vec<&str> = v.iter().map(String::as_str).collect();
    fails(&args, "--z: ");
    fails(&args, "has no column \"zs_peek\"");
    let v = with(&["--z", "zs_peak", "--where", "c_max=1700"]);
    let args: Vec<&str> = v.iter().map(String::as_str).collect();
    fails(
        &args,
        "--where: no row has c_max = 1700; its values are 1200, 1500",
    );
    fails(
        &[
            "map",
            m,
            "--x",
            "k1",
            "--y",
            "k2",
            "--z",
            "zs_peak",
            "--where",
            "c_max=1500",
            "--where",
            "b=0",
        ],
        "--x: k1 is not swept in this slice (it is 42000 in every row)",
    );
    let v = with(&["--z", "zs_peak", "--where", "c_max=1500", "--out", "x.jpg"]);
    let args: Vec<&str> = v.iter().map(String::as_str).collect();
    fails(&args, "--out: x.jpg: use a .png or .svg file name");
    // A Parquet file respmap did not write.
    let foreign = dir.path().join("foreign.parquet");
    let cols = vec![respmap::io::parquet::Column::new(
        "b",
        false,
        respmap::io::parquet::ColData::F64(vec![Some(1.0)]),
    )];
    let mut w = respmap::io::parquet::ParquetOut::create(&foreign, &cols, &[]).unwrap();
    w.write_group(&cols).unwrap();
    w.finish().unwrap();
    fails(
        &[
            "map",
            foreign.to_str().unwrap(),
            "--x",
            "b",
            "--y",
            "k2",
            "--z",
            "zs_peak",
        ],
        "not a respmap file (no respmap.spec in its metadata)",
    );
    fails(&["frf", m, "--points", "0"], "has no column \"freq\"");
    // A respmap file that is not a map (gain curves) is refused by map charts and best.
    let curves =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("results/isd-frf-b/frequency_curves.parquet");
    let curves = curves.to_str().unwrap();
    let refusal = "holds gain curves (plot frf draws them): it is not a map (no status column)";
    fails(
        &[
            "map", curves, "--x", "point", "--y", "freq", "--z", "zs_gain",
        ],
        refusal,
    );
    bin()
        .args(["best", curves, "--minimize", "zs_gain"])
        .assert()
        .code(2)
        .stderr(predicates::str::contains(refusal));
}

#[test]
fn plot_history_and_frf_draw_several_curves() {
    let dir = tempfile::tempdir().unwrap();
    let spec = write(dir.path(), "s.toml", "name = \"h\"\n[time]\nduration = 3.0\n[frequency]\npoints = 200\ncurves = true\n[sweep]\nb = [220.0, 500.0]\n");
    let mut files = vec![];
    for (k, set) in [
        ["law=passive", "layout=conventional"],
        ["law=on-off", "layout=shen-isd"],
    ]
    .iter()
    .enumerate()
    {
        let f = dir.path().join(format!("h{k}.parquet"));
        bin()
            .args([
                "simulate",
                spec.to_str().unwrap(),
                "--set",
                set[0],
                "--set",
                set[1],
                "--out",
            ])
            .arg(&f)
            .assert()
            .success();
        files.push(f);
    }
    let png = dir.path().join("hist.png");
    bin()
        .args(["plot", "history"])
        .args(&files)
        .args(["--label", "passive", "--label", "ISD on-off", "--out"])
        .arg(&png)
        .assert()
        .success();
    let (w, h, var) = png_stats(&png);
    assert_eq!((w, h), (1000, 620));
    assert!(var > 100.0, "blank history chart ({var})");
    let out = dir.path().join("o");
    run_args(&spec, &out, &[]).success();
    let curves = out.join("h/frequency_curves.parquet");
    let png = dir.path().join("frf.svg");
    let p = png.to_str().unwrap();
    plot_cmd(&[
        "frf",
        curves.to_str().unwrap(),
        "--points",
        "0,1",
        "--output",
        "acc",
        "--out",
        p,
    ])
    .success();
    let text = std::fs::read_to_string(&png).unwrap();
    assert!(
        text.contains("b = 220 kg")
            && text.contains("b = 500 kg")
            && text.contains("acc_gain ((m/s²)/m)")
    );
    plot_cmd(&["frf", curves.to_str().unwrap(), "--points", "7"])
        .code(2)
        .stderr(predicates::str::contains("--points: point 7 has no curve"));
    plot_cmd(&["history", curves.to_str().unwrap()])
        .code(2)
        .stderr(predicates::str::contains("not a time history"));
}

const NIGHT_A: &str = include_str!("specs/night-a.toml");
const NIGHT_B: &str = include_str!("specs/night-b.toml");

fn nightly(sweeps: &Path, out: &Path, extra: &[&str]) -> String {
    let a = bin()
        .args(["nightly", "--sweeps"])
        .arg(sweeps)
        .arg("--out")
        .arg(out)
        .args(extra)
        .assert()
        .success();
    String::from_utf8(a.get_output().stderr.clone()).unwrap()
}

#[test]
fn nightly_renders_declared_charts_and_skips_unchanged_specs() {
    let dir = tempfile::tempdir().unwrap();
    let sweeps = dir.path().join("sweeps");
    std::fs::create_dir(&sweeps).unwrap();
    write(&sweeps, "a.toml", NIGHT_A);
    write(&sweeps, "b.toml", NIGHT_B);
    let out = dir.path().join("results");
    let said = nightly(&sweeps, &out, &[]);
    assert!(said.contains("2 specs run, 0 unchanged"), "{said}");
    for f in [
        "a/zs_peak-b-k2.png",
        "a/steps.png",
        "a/time.parquet",
        "b/frequency.parquet",
        "index.md",
    ] {
        assert!(out.join(f).exists(), "{f} missing");
    }
    assert!(png_stats(&out.join("a/steps.png")).2 > 100.0);
    let index = std::fs::read_to_string(out.join("index.md")).unwrap();
    assert!(
        index.contains("![zs_peak over b × k2](a/zs_peak-b-k2.png)"),
        "{index}"
    );
    assert!(index.contains("Key numbers: min zs_peak = "), "{index}");
    assert!(index.contains(&format!("respmap {}", env!("CARGO_PKG_VERSION"))));
    let map_before = std::fs::read(out.join("a/time.parquet")).unwrap();
    let stamp = |p: &str| std::fs::metadata(out.join(p)).unwrap().modified().unwrap();
    let (ta, tb) = (stamp("a/nightly.toml"), stamp("b/nightly.toml"));

    // Unchanged: both skipped, nothing rewritten.
    let said = nightly(&sweeps, &out, &[]);
    assert!(said.contains("0 specs run, 2 unchanged"), "{said}");
    assert_eq!((stamp("a/nightly.toml"), stamp("b/nightly.toml")), (ta, tb));

    // A changed spec reruns, the other is skipped; a chart it no longer declares goes.
    write(
        &sweeps,
        "a.toml",
        &NIGHT_A
            .replace("duration = 2.0", "duration = 3.0")
            .replace("file = \"steps\"", "file = \"steps3\""),
    );
    let said = nightly(&sweeps, &out, &[]);
    assert!(said.contains("sweeps/a.toml: 9 points"), "{said}");
    assert!(said.contains("sweeps/b.toml: unchanged, skipped"), "{said}");
    assert_ne!(
        std::fs::read(out.join("a/time.parquet")).unwrap(),
        map_before
    );
    assert!(out.join("a/steps3.png").exists() && !out.join("a/steps.png").exists());
    assert_eq!(stamp("b/nightly.toml"), tb);

    // A missing chart file makes its spec stale; --force reruns everything.
    std::fs::remove_file(out.join("a/steps3.png")).unwrap();
    let said = nightly(&sweeps, &out, &[]);
    assert!(said.contains("1 specs run, 1 unchanged"), "{said}");
    let said = nightly(&sweeps, &out, &["--force"]);
    assert!(said.contains("2 specs run, 0 unchanged"), "{said}");
}

#[test]
fn chart_tables_are_checked_before_any_work() {
    let cases: &[(&str, &str)] = &[
        (
            "[[chart]]\nkind = \"map\"\nx = \"k1\"\ny = \"b\"\nz = \"zs_peak\"\n",
            "chart[0].x: k1 is not swept; the swept axes are b, k2",
        ),
        (
            "[[chart]]\nkind = \"map\"\nx = \"b\"\ny = \"k2\"\n",
            "chart[0].z: a map chart needs z",
        ),
        (
            "[[chart]]\nkind = \"pie\"\n",
            "chart[0].kind: \"pie\" is not \"map\", \"frf\" or \"history\"",
        ),
        (
            "[[chart]]\nkind = \"frf\"\npoints = [0]\n",
            "chart[0].kind: an frf chart needs the curves",
        ),
        (
            "[[chart]]\nkind = \"history\"\nruns = [{ label = \"x\", set = { bogus = 1.0 } }]\n",
            "chart[0].runs[0].set.bogus",
        ),
        (
            "[[chart]]\nkind = \"map\"\nx = \"b\"\ny = \"k2\"\nz = \"zs_peak\"\nformat = \"gif\"\n",
            "chart[0].format: \"gif\" is not \"png\" or \"svg\"",
        ),
        (
            "[[chart]]\nkind = \"map\"\nx = \"b\"\ny = \"k2\"\nz = \"zs_peak\"\npoints = [1]\n",
            "chart[0].points: does not apply to a map chart",
        ),
        (
            "[[chart]]\nkind = \"map\"\nx = \"b\"\ny = \"k2\"\nz = \"zs_pek\"\n",
            "chart[0].z: \"zs_pek\" is not a metric of the time map; did you mean \"zs_peak\"?",
        ),
        (
            "[[chart]]\nkind = \"map\"\nx = \"b\"\ny = \"k2\"\nz = \"zs_peak\"\nwhere = { c_max = 1700.0 }\n",
            "chart[0].where.c_max: c_max is not swept",
        ),
        (
            "[[chart]]\nkind = \"map\"\nx = \"b\"\ny = \"k2\"\nz = \"zs_peak\"\nwhere = { b = 0.0 }\n",
            "chart[0].where.b: b is an axis of the chart itself",
        ),
    ];
    let dir = tempfile::tempdir().unwrap();
    for (k, (chart, needle)) in cases.iter().enumerate() {
        let text = format!("name = \"c\"\n[time]\nduration = 1.0\n[sweep]\nb = [0.0, 500.0]\nk2 = [1e3, 1e4]\n{chart}");
        let spec = write(dir.path(), &format!("c{k}.toml"), &text);
        let out = dir.path().join(format!("o{k}"));
        bin()
            .args(["run", spec.to_str().unwrap(), "--quiet", "--out"])
            .arg(&out)
            .assert()
            .code(2)
            .stderr(predicates::str::contains(*needle));
        assert!(!out.exists());
    }
    // A fixed value that is no grid value is refused with the plan, as `--where` would.
    let text = "name = \"c\"\n[time]\nduration = 1.0\n[sweep]\nb = [0.0, 500.0]\nk2 = [1e3, 1e4]\nc_max = [1200.0, 1500.0]\n[[chart]]\nkind = \"map\"\nx = \"b\"\ny = \"k2\"\nz = \"zs_peak\"\nwhere = { c_max = 1700.0 }\n";
    let spec = write(dir.path(), "grid.toml", text);
    bin()
        .args(["plan", spec.to_str().unwrap()])
        .assert()
        .code(2)
        .stderr(predicates::str::contains(
            "chart[0].where.c_max: no row has c_max = 1700.0; its values are 1200, 1500",
        ));
}

#[test]
fn best_runs_a_stale_spec_and_names_bad_bounds() {
    let dir = tempfile::tempdir().unwrap();
    let spec = write(dir.path(), "s.toml", MAP3);
    let res = dir.path().join("res");
    let best = |extra: &[&str]| {
        bin()
            .args(["best", spec.to_str().unwrap(), "--results"])
            .arg(&res)
            .args(extra)
            .assert()
    };
    // The map is missing: best runs the spec first, then answers from it.
    let a = best(&[
        "--minimize",
        "zs_peak",
        "--where",
        "c_max=1500",
        "--subject-to",
        "travel_peak<=0.03",
    ])
    .success();
    assert!(res.join("map3/time.parquet").exists());
    let text = stdout(&a);
    let t = respmap::io::parquet::read_parquet(&res.join("map3/time.parquet")).unwrap();
    let (z, tr, cm) = (
        f64_col(&t, "zs_peak"),
        f64_col(&t, "travel_peak"),
        f64_col(&t, "c_max"),
    );
    let want = (0..z.len())
        .filter(|&r| cm[r] == Some(1500.0) && tr[r].is_some_and(|x| x <= 0.03))
        .min_by(|&a, &b| z[a].unwrap().total_cmp(&z[b].unwrap()))
        .unwrap();
    assert!(
        text.contains(&format!("the best is point {want}:")),
        "{text}"
    );
    let fails = |extra: &[&str], needle: &str| {
        best(extra)
            .code(2)
            .stderr(predicates::str::contains(needle));
    };
    fails(
        &["--minimize", "zs_peak", "--subject-to", "travel_peak~0.1"],
        "--subject-to: \"travel_peak~0.1\" is not METRIC<VALUE",
    );
    fails(
        &["--minimize", "zs_peak", "--subject-to", "travel_peak<x"],
        "--subject-to: \"travel_peak<x\": \"x\" is not a number",
    );
    fails(&["--minimize", "zs_peek"], "--minimize: ");
    fails(
        &["--minimize", "zs_peak", "--subject-to", "travel_peak<0"],
        "no grid point satisfies travel_peak<0",
    );
    fails(&[], "--minimize: say what is best");
    fails(
        &["--pareto", "zs_peak"],
        "--pareto: name at least two metrics",
    );
    fails(
        &["--minimize", "zs_peak", "--map", "rms"],
        "--map: \"rms\" is not a map of this spec",
    );
}

/// Every design column of the map's own schema must be fixed: a law gain, a dead band or an
/// own parameter swept and left unfixed is refused (exit 2, naming it), never drawn as one
/// slice; fixing it draws the chart.
#[test]
fn plot_map_refuses_any_swept_column_left_unfixed() {
    let dir = tempfile::tempdir().unwrap();
    let spec = write(
        dir.path(),
        "db.toml",
        include_str!("specs/dead-band-b-k2.toml"),
    );
    let out = dir.path().join("out");
    run_args(&spec, &out, &[]).success();
    let map = out.join("db/time.parquet");
    let m = map.to_str().unwrap();
    let png = dir.path().join("a.png");
    let p = png.to_str().unwrap();
    let b_k2 = |extra: &[&str]| {
        let args = [
            "map", m, "--x", "b", "--y", "k2", "--z", "zs_peak", "--out", p,
        ];
        plot_cmd(&[args.as_slice(), extra].concat())
    };
    let a = b_k2(&[]).code(2);
    let err = String::from_utf8(a.get_output().stderr.clone()).unwrap();
    assert!(err.contains("dead_band"), "{err}");
    assert!(!png.exists());
    b_k2(&["--where", "dead_band=0.05"]).success();
    assert!(png.exists());
}
