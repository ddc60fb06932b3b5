//! Charts that answer a design question, read as a person would: pixels of the PNG (cells
//! drawn pale where a bound fails, clipped colour scales, the legend's band) and the text of
//! the SVG (titles naming the job and road, every decade ticked, peaks as numbers).

#[allow(unused_imports)]
use crate::util::*;

/// A run of the analytic random-road fixture: the folder and its map.
fn rms_map() -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let spec = write(dir.path(), "s.toml", include_str!("specs/rms-b-c.toml"));
    let out = dir.path().join("o");
    run_args(&spec, &out, &[]).success();
    let map = out.join("rms-b-c/rms.parquet");
    (dir, map)
}

/// The PNG's pixels as RGB.
fn pixels(path: &Path) -> image::RgbImage {
    image::open(path).unwrap().to_rgb8()
}

/// A pale cell's pixel: a colour washed towards white (every channel high, not a grey).
fn is_pale(p: &image::Rgb<u8>) -> bool {
    let [r, g, b] = p.0;
    let (lo, hi) = (r.min(g).min(b), r.max(g).max(b));
    lo >= 160 && hi < 250 && hi - lo >= 12
}

/// A cell's full colour: saturated (one channel low), not a grey.
fn is_vivid(p: &image::Rgb<u8>) -> bool {
    let [r, g, b] = p.0;
    let (lo, hi) = (r.min(g).min(b), r.max(g).max(b));
    lo < 150 && hi - lo >= 40
}

fn plot(map: &Path, png: &Path, extra: &[&str]) -> String {
    let mut args = vec![
        "map",
        map.to_str().unwrap(),
        "--x",
        "b",
        "--y",
        "c",
        "--z",
        "acc_wk_rms",
        "-o",
        png.to_str().unwrap(),
    ];
    args.extend(extra);
    stdout(&plot_cmd(&args).success())
}

/// `--subject-to` draws the cells that break the bound pale, in the share of the plot the
/// map says, and marks the best feasible cell, the one `best` picks under the same bound.
#[test]
fn bounds_draw_infeasible_cells_pale_and_mark_the_constrained_best() {
    let (dir, map) = rms_map();
    let t = respmap::io::parquet::read_parquet(&map).unwrap();
    // The b = 0 column is undamped (status rows, grey cells): the shares are of the others.
    let travel: Vec<f64> = f64_col(&t, "travel_rms").into_iter().flatten().collect();
    let mut sorted = travel.clone();
    sorted.sort_by(f64::total_cmp);
    // A bound that about a third of the grid breaks.
    let bound = sorted[sorted.len() * 2 / 3];
    let broken = travel.iter().filter(|v| **v >= bound).count() as f64 / travel.len() as f64;
    let free = dir.path().join("free.png");
    let said_free = plot(&map, &free, &[]);
    let bounded = dir.path().join("bounded.png");
    let rule = format!("travel_rms<{bound}");
    let said = plot(&map, &bounded, &["--subject-to", &rule]);
    let count = |img: &image::RgbImage| {
        let pale = img.pixels().filter(|p| is_pale(p)).count() as f64;
        let vivid = img.pixels().filter(|p| is_vivid(p)).count() as f64;
        (pale, vivid)
    };
    let (p0, v0) = count(&pixels(&free));
    let (p1, v1) = count(&pixels(&bounded));
    assert!(
        p0 < 0.01 * v0,
        "no pale cells without a bound: {p0} of {v0}"
    );
    let share = p1 / (p1 + v1);
    assert!(
        (share - broken).abs() < 0.05,
        "pale share {share:.3} vs the map's infeasible share {broken:.3}"
    );
    // The constrained best is best's answer under the same bound.
    let best = bin()
        .args([
            "best",
            map.to_str().unwrap(),
            "--minimize",
            "acc_wk_rms",
            "--subject-to",
            &rule,
        ])
        .assert()
        .success();
    let text = stdout(&best);
    let b = text
        .lines()
        .find(|l| l.trim_start().starts_with("b "))
        .unwrap();
    let c = text
        .lines()
        .find(|l| l.trim_start().starts_with("c "))
        .unwrap();
    let value = |l: &str| l.split_whitespace().nth(1).unwrap().to_string();
    assert!(
        said.contains(&format!("b = {} kg, c = {} Ns/m", value(b), value(c))),
        "{said} vs best: {text}"
    );
    assert!(said.contains(&format!("subject to {rule}")), "{said}");
    assert_ne!(said, said_free, "the bound moves the best point");
}

/// `--zmax` clips the colour scale: every cell above it takes the top colour, so a median
/// clip turns about half the cells yellow; `--log-z` refuses a non-positive end by name.
#[test]
fn the_colour_scale_clips_and_takes_a_log() {
    let (dir, map) = rms_map();
    let t = respmap::io::parquet::read_parquet(&map).unwrap();
    let mut z: Vec<f64> = f64_col(&t, "acc_wk_rms").into_iter().flatten().collect();
    z.sort_by(f64::total_cmp);
    let median = z[z.len() / 2];
    let top = |p: &image::Rgb<u8>| {
        let [r, g, b] = p.0;
        r > 235 && g > 215 && b < 60
    };
    let free = dir.path().join("free.png");
    plot(&map, &free, &[]);
    let clipped = dir.path().join("clipped.png");
    plot(&map, &clipped, &["--zmax", &median.to_string()]);
    let n0 = pixels(&free).pixels().filter(|p| top(p)).count() as f64;
    let img = pixels(&clipped);
    let n1 = img.pixels().filter(|p| top(p)).count() as f64;
    let vivid = img.pixels().filter(|p| is_vivid(p)).count() as f64;
    assert!(
        n1 > 0.35 * vivid && n1 > 5.0 * n0,
        "top colour {n1} of {vivid} (unclipped {n0})"
    );
    // A high end below every value: the whole map takes the top colour, nothing breaks.
    let low = dir.path().join("low.png");
    plot(&map, &low, &["--zmax", &(0.5 * z[0]).to_string()]);
    let img = pixels(&low);
    let tops = img.pixels().filter(|p| top(p)).count() as f64;
    let vivid = img.pixels().filter(|p| is_vivid(p)).count() as f64;
    assert!(tops > 0.8 * vivid, "{tops} of {vivid}");
    let log = dir.path().join("log.svg");
    plot(&map, &log, &["--log-z", "--zmin", "1"]);
    let refused = |extra: &[&str]| {
        let mut args = vec![
            "map",
            map.to_str().unwrap(),
            "--x",
            "b",
            "--y",
            "c",
            "--z",
            "acc_wk_rms",
        ];
        args.extend(extra);
        let e = plot_cmd(&args).code(2);
        String::from_utf8_lossy(&e.get_output().stderr).to_string()
    };
    let msg = refused(&["--log-z", "--zmin", "-1"]);
    assert!(
        msg.contains("--zmin: must be a finite number > 0 with a log colour scale"),
        "{msg}"
    );
    let msg = refused(&["--zmin", "2", "--zmax", "1"]);
    assert!(msg.contains("--zmax: must be above the low end"), "{msg}");
}

/// A map's subtitle names the job, the law, the layout and the road; a step map names the
/// step's height.
#[test]
fn titles_name_the_job_law_layout_and_road() {
    let (dir, map) = rms_map();
    let svg = dir.path().join("m.svg");
    plot(&map, &svg, &[]);
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(
        text.contains(
            "analytic random-road RMS job · passive · shen-isd · ISO 8608 class C road at 20 m/s"
        ),
        "{text}"
    );
    let spec = write(
        dir.path(),
        "t.toml",
        "name = \"t\"\n[control]\nlaw = \"on-off\"\n[time]\nduration = 0.5\n[sweep]\nb = [0.0, 500.0]\nk2 = [1e3, 1e4]\n",
    );
    run_args(&spec, &dir.path().join("o"), &[]).success();
    let svg = dir.path().join("t.svg");
    plot_cmd(&[
        "map",
        dir.path().join("o/t/time.parquet").to_str().unwrap(),
        "--x",
        "b",
        "--y",
        "k2",
        "--z",
        "zs_peak",
        "-o",
        svg.to_str().unwrap(),
    ])
    .success();
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(
        text.contains("time job · on-off · shen-isd · step 0.02 m road"),
        "{text}"
    );
    // The periodic job drives a sine over its band, whatever the spec's [road] says; the law
    // is named where the slice fixes it.
    let spec = write(
        dir.path(),
        "p.toml",
        include_str!("specs/periodic-small.toml"),
    );
    run_args(&spec, &dir.path().join("o"), &[]).success();
    let map = dir.path().join("o/periodic-small/frequency.parquet");
    let m = respmap::report::map_file::MapFile::read_map(&map).unwrap();
    let all: Vec<usize> = (0..m.rows()).collect();
    let title = respmap::report::chart::title::context(&m, &all);
    assert_eq!(
        title,
        "periodic frequency job · shen-isd · sine road over the band"
    );
}

/// The FRF chart keeps its legend in a band under the axes (no curve is there), gives each
/// curve's peak as a number, ticks both ends of every decade and names the job.
#[test]
fn frf_legend_sits_outside_the_data_and_every_decade_is_ticked() {
    let dir = tempfile::tempdir().unwrap();
    let spec = write(
        dir.path(),
        "f.toml",
        "name = \"f\"\n[frequency]\npoints = 400\ncurves = true\n[sweep]\nlayout = [\"conventional\", \"shen-isd\"]\n",
    );
    let out = dir.path().join("o");
    run_args(&spec, &out, &[]).success();
    let curves = out.join("f/frequency_curves.parquet");
    let png = dir.path().join("f.png");
    plot_cmd(&[
        "frf",
        curves.to_str().unwrap(),
        "--points",
        "0,1",
        "-o",
        png.to_str().unwrap(),
    ])
    .success();
    let img = pixels(&png);
    let (w, h) = img.dimensions();
    // The two curves' colours (the palette's first two).
    let near = |p: &image::Rgb<u8>, c: [i32; 3]| {
        p.0.iter().zip(c).all(|(a, b)| (*a as i32 - b).abs() < 12)
    };
    let rows_of = |c: [i32; 3]| -> Vec<u32> {
        (0..h)
            .filter(|&y| (0..w).any(|x| near(img.get_pixel(x, y), c)))
            .collect()
    };
    let (blue, red) = (rows_of([31, 119, 180]), rows_of([214, 39, 40]));
    // Each colour appears in the legend band (the bottom 56 px) and above it, the curve, with
    // a gap between: no curve reaches the band.
    for rows in [&blue, &red] {
        let legend: Vec<u32> = rows.iter().copied().filter(|&y| y >= h - 56).collect();
        let curve: Vec<u32> = rows.iter().copied().filter(|&y| y < h - 56).collect();
        assert!(!legend.is_empty() && !curve.is_empty(), "{rows:?}");
        assert!(legend.len() <= 4, "a swatch, not a curve: {legend:?}");
        assert!(
            legend[0] > curve.last().unwrap() + 60,
            "{legend:?} under {curve:?}"
        );
    }
    let svg = dir.path().join("f.svg");
    plot_cmd(&[
        "frf",
        curves.to_str().unwrap(),
        "--points",
        "0,1",
        "-o",
        svg.to_str().unwrap(),
    ])
    .success();
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(
        text.contains("linear frequency (passive system) job"),
        "{text}"
    );
    assert!(text.contains("layout = conventional: peak 5.7"), "{text}");
    // zs gains run from about 1e-3 to 5.7: the axis ends at the decades around them.
    for tick in ["0.001", "0.01", "0.1", "1", "10"] {
        assert!(
            text.contains(&format!(">\n{tick}\n</text>")),
            "{tick}: {text}"
        );
    }
}

/// `[[chart]]` tables take the same bounds and colour scale as `plot map`, checked with the
/// plan (before any work) and drawn by the nightly run.
#[test]
fn chart_tables_take_bounds_and_a_colour_scale() {
    let dir = tempfile::tempdir().unwrap();
    let base = include_str!("specs/rms-b-c.toml");
    let chart = "[[chart]]\nkind = \"map\"\nx = \"b\"\ny = \"c\"\nz = \"acc_wk_rms\"\n";
    for (extra, want) in [
        ("subject_to = [\"travel_rmss<0.01\"]\n", "chart[0].subject_to[0]: \"travel_rmss\" is not a metric of the rms map; did you mean \"travel_rms\"?"),
        ("subject_to = [\"travel_rms=0.01\"]\n", "chart[0].subject_to[0]: "),
        ("zmin = 2.0\nzmax = 1.0\n", "chart[0].zmax: must be above the low end"),
        ("log_z = true\nzmin = 0.0\n", "chart[0].zmin: must be a finite number > 0"),
    ] {
        let spec = write(dir.path(), "bad.toml", &format!("{base}{chart}{extra}"));
        let e = bin().args(["plan", spec.to_str().unwrap()]).assert().code(2);
        let msg = String::from_utf8_lossy(&e.get_output().stderr).to_string();
        assert!(msg.contains(want), "{extra}: {msg}");
    }
    let sweeps = dir.path().join("sweeps");
    std::fs::create_dir_all(&sweeps).unwrap();
    write(
        &sweeps,
        "rms-b-c.toml",
        &format!("{base}{chart}subject_to = [\"travel_rms<0.011\"]\nzmax = 1.6\nfile = \"bounded.png\"\n"),
    );
    let out = dir.path().join("night");
    bin()
        .args([
            "nightly",
            "--sweeps",
            sweeps.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
        ])
        .assert()
        .success();
    let img = pixels(&out.join("rms-b-c/bounded.png"));
    assert!(img.pixels().filter(|p| is_pale(p)).count() > 10_000);
    let index = std::fs::read_to_string(out.join("index.md")).unwrap();
    assert!(index.contains("subject to travel_rms<0.011"), "{index}");
}
