//! Layouts: preset limits and custom networks with their own parameters.

#[allow(unused_imports)]
use crate::util::*;

/// Limits in which one preset becomes another, in both the time and the frequency job:
/// the parallel inerter at b = 0 is the conventional suspension exactly, and the centring
/// inerter's node locks to the unsprung mass as b grows, leaving c between the masses.
#[test]
fn presets_meet_the_conventional_suspension_in_their_limits() {
    use respmap::frequency::{frequency_response, FreqGrid, FreqScratch};
    let grid = FreqGrid::new(0.1, 30.0, 800, true, false);
    let metrics = |layout: &str, law: Law, b: f64| {
        let j = job(layout, law, &[(Param::B, b)]);
        let m = step_response(&j).unwrap().metrics;
        let (f, _) = frequency_response(
            &j.layout,
            &j.values,
            &grid,
            false,
            &mut FreqScratch::default(),
        )
        .unwrap();
        (m, f)
    };
    for law in [Law::Passive, Law::OnOff] {
        let (conv, fconv) = metrics("conventional", law, 0.0);
        let (par, fpar) = metrics("parallel-inerter", law, 0.0);
        assert_eq!(format!("{conv:?}"), format!("{par:?}"), "{law:?}");
        assert_eq!(fconv.peak, fpar.peak);
        let (cen, fcen) = metrics("centring-inerter", law, 1e8);
        for name in ["zs_peak", "acc_rms", "travel_peak", "tyre_force_rms"] {
            let (a, b) = (metric(&conv, name), metric(&cen, name));
            assert!(
                (a - b).abs() <= 1e-5 * a.abs(),
                "{law:?} {name}: {a} vs {b}"
            );
        }
        for o in 0..4 {
            assert!(
                (fconv.peak[o] - fcen.peak[o]).abs() <= 1e-5 * fconv.peak[o],
                "output {o}"
            );
        }
        // And at a finite inertance the inerter changes the response.
        let (mid, _) = metrics("centring-inerter", law, 220.0);
        assert!((metric(&mid, "zs_peak") - metric(&conv, "zs_peak")).abs() > 1e-4);
    }
}

/// The time and frequency maps of two runs of spec `n` agree to the bit in every column
/// but `layout` (a custom network assembles into the same M, C, K as its preset).
fn same_maps_but_layout(po: &Path, co: &Path) {
    for file in ["time", "frequency"] {
        let a = respmap::io::parquet::read_parquet(&po.join(format!("n/{file}.parquet"))).unwrap();
        let b = respmap::io::parquet::read_parquet(&co.join(format!("n/{file}.parquet"))).unwrap();
        assert_eq!(a.columns.len(), b.columns.len());
        for (x, y) in a.columns.iter().zip(&b.columns) {
            assert_eq!(x.name, y.name);
            if x.name != "layout" {
                assert_eq!(
                    format!("{:?}", x.data),
                    format!("{:?}", y.data),
                    "{file}.{}",
                    x.name
                );
            }
        }
    }
}

/// Runs spec `n` with `layout = preset` and with the network `elements` as `custom` (both
/// with `body`), checks the maps agree but for `layout`, and returns the preset's spec.
fn preset_equals_custom(dir: &Path, preset: &str, elements: &str, body: &str) -> PathBuf {
    let p = write(
        dir,
        "p.toml",
        &format!("name = \"n\"\n[model]\nlayout = \"{preset}\"\n{body}"),
    );
    let c = write(
        dir,
        "c.toml",
        &format!("name = \"n\"\n[model]\nlayout = \"custom\"\n{elements}{body}"),
    );
    let (po, co) = (dir.join("p"), dir.join("c"));
    run_args(&p, &po, &[]).success();
    run_args(&c, &co, &[]).success();
    same_maps_but_layout(&po, &co);
    p
}

/// A spec with `[model]` body `model` is an exit-2 error whose message contains `needle`,
/// and writes nothing.
fn assert_model_error(dir: &Path, tag: &str, model: &str, needle: &str) {
    let spec = write(
        dir,
        &format!("{tag}.toml"),
        &format!("name = \"c\"\n[model]\n{model}[time]\nduration = 1.0\n"),
    );
    let out = dir.join(format!("o{tag}"));
    bin()
        .args(["run", spec.to_str().unwrap(), "--quiet", "--out"])
        .arg(&out)
        .assert()
        .code(2)
        .stderr(predicates::str::contains(needle));
    assert!(!out.exists());
}

/// One `[[model.elements]]` table: kind, from, to, value.
fn el(kind: &str, from: &str, to: &str, value: &str) -> String {
    format!("[[model.elements]]\nkind = \"{kind}\"\nfrom = \"{from}\"\nto = \"{to}\"\nvalue = \"{value}\"\n")
}

const SEED_NETWORK: &str = include_str!("specs/seed-network.toml");

#[test]
fn the_seed_network_written_as_custom_elements_gives_the_presets_numbers() {
    let dir = tempfile::tempdir().unwrap();
    let body = "[control]\nlaw = \"on-off\"\n[time]\nduration = 3.0\n[frequency]\npoints = 100\n[sweep]\nb = [0.0, 220.0, 500.0]\nlaw = [\"passive\", \"on-off\"]\n";
    preset_equals_custom(dir.path(), "shen-isd", SEED_NETWORK, body);
    // The history of the custom network names its inerter node b too.
    let custom = dir.path().join("c.toml");
    let a = bin()
        .args(["simulate", custom.to_str().unwrap(), "--set", "b=220"])
        .assert()
        .success();
    assert!(stdout(&a).starts_with("t,z_r,z_s,z_u,z_b,"));
}

/// The series inerter–damper written as custom elements (its middle node on no spring, so
/// loose) gives the preset's bits, and its history has v_b but no z_b.
#[test]
fn the_series_inerter_network_as_custom_elements_gives_the_presets_numbers() {
    let dir = tempfile::tempdir().unwrap();
    let series = "[[model.elements]]\nkind = \"spring\"\nfrom = \"s\"\nto = \"u\"\nvalue = \"k1\"\n[[model.elements]]\nkind = \"damper\"\nfrom = \"s\"\nto = \"m\"\nvalue = \"c\"\n[[model.elements]]\nkind = \"inerter\"\nfrom = \"m\"\nto = \"u\"\nvalue = \"b\"\n[[model.elements]]\nkind = \"spring\"\nfrom = \"u\"\nto = \"road\"\nvalue = \"k_t\"\n";
    let body = "[control]\nsensor = \"damper\"\n[time]\nduration = 3.0\n[frequency]\npoints = 100\n[sweep]\nb = [0.0, 220.0, 500.0]\nlaw = [\"passive\", \"on-off\", \"skyhook\"]\n";
    let preset = preset_equals_custom(dir.path(), "series-inerter", series, body);
    let a = bin()
        .args(["simulate", preset.to_str().unwrap(), "--set", "b=220"])
        .assert()
        .success();
    assert!(
        stdout(&a).starts_with("t,z_r,z_s,z_u,v_s,v_u,v_b,"),
        "{}",
        stdout(&a)
    );
}

/// A custom network may name its own parameters (`[model.params]`) and sweep them: the
/// centring inerter written with own names `kc` and `bc` gives the preset's metrics to the
/// bit, the own columns follow the model parameters, and they are null for a preset's rows.
#[test]
fn own_parameter_names_are_values_columns_and_sweep_axes() {
    let network = [
        el("spring", "s", "u", "k1"),
        el("damper", "s", "m", "c"),
        el("inerter", "m", "u", "bc"),
        el("spring", "m", "u", "kc"),
        el("spring", "u", "road", "k_t"),
    ]
    .concat();
    let dir = tempfile::tempdir().unwrap();
    let body = "[control]\nlaw = \"on-off\"\n[time]\nduration = 3.0\n[frequency]\npoints = 100\n";
    let custom = write(
        dir.path(),
        "c.toml",
        &format!("name = \"n\"\n[model]\nlayout = \"custom\"\nparams = {{ kc = 10000.0, bc = 220.0 }}\n{network}{body}[sweep]\nbc = [220.0, 500.0]\nlayout = [\"custom\", \"centring-inerter\"]\n"),
    );
    let out = dir.path().join("o");
    run_args(&custom, &out, &[]).success();
    let t = respmap::io::parquet::read_parquet(&out.join("n/time.parquet")).unwrap();
    let names: Vec<&str> = t.columns.iter().map(|c| c.name.as_str()).collect();
    let at = |n: &str| names.iter().position(|x| *x == n).unwrap();
    // The last model parameter of a time map (the periodic job's amplitude is only in its
    // own files).
    let last = Param::ALL
        .iter()
        .rfind(|p| **p != Param::Amplitude)
        .unwrap()
        .name();
    assert_eq!((at(last) + 1, at(last) + 2), (at("bc"), at("kc")));
    let col = |n: &str| format!("{:?}", t.columns[at(n)].data);
    // Rows: (bc 220, custom), (bc 220, preset), (bc 500, custom), (bc 500, preset).
    assert_eq!(col("bc"), "F64([Some(220.0), None, Some(500.0), None])");
    for m in [
        "zs_peak",
        "acc_rms",
        "settling_time",
        "tyre_force_rms",
        "switches",
    ] {
        let c = &t.columns[at(m)].data;
        let v = format!("{c:?}");
        let parts: Vec<&str> = v
            .trim_start_matches(|ch: char| ch != '[')
            .split(", ")
            .collect();
        assert_eq!(
            parts[0].trim_start_matches('['),
            parts[1],
            "{m}: custom with own names vs preset"
        );
    }
    let cases: Vec<(String, &str)> = vec![
        (
            format!("layout = \"custom\"\nparams = {{ kc = 1.0, bc = 1.0, kx = 5.0 }}\n{network}"),
            "model.params.kx: no element of the network reads it",
        ),
        (
            format!("layout = \"custom\"\nparams = {{ k2 = 1.0 }}\n{network}"),
            "model.params.k2: the name is taken",
        ),
        (
            format!("layout = \"custom\"\nparams = {{ kc = -1.0, bc = 1.0 }}\n{network}"),
            "model.params.kc: must be zero or positive (N/m)",
        ),
        (
            "params = { kc = 1.0 }\n".to_string(),
            "model.params.kc: own parameters name values of a custom network",
        ),
        (
            format!(
                "layout = \"custom\"\nparams = {{ kc = 1.0, bc = 1.0 }}\n{network}{}",
                el("damper", "s", "u", "kc")
            ),
            "\"kc\" is already the value of a Spring",
        ),
    ];
    for (k, (model, needle)) in cases.iter().enumerate() {
        assert_model_error(dir.path(), &format!("e{k}"), model, needle);
    }
    // A swept own value is checked like a given one.
    let spec = write(dir.path(), "s.toml", &format!("name = \"e\"\n[model]\nlayout = \"custom\"\nparams = {{ kc = 1.0, bc = 1.0 }}\n{network}[time]\nduration = 1.0\n[sweep]\nbc = [-1.0]\n"));
    bin()
        .args(["plan", spec.to_str().unwrap()])
        .assert()
        .code(2)
        .stderr(predicates::str::contains(
            "sweep.bc: must be zero or positive (kg)",
        ));
}

#[test]
fn custom_networks_are_checked_with_the_key_that_fixes_them() {
    let tyre = el("spring", "u", "road", "k_t");
    let cases: Vec<(String, &str)> = vec![
        (format!("layout = \"custom\"\n{}{}{tyre}", el("spring", "s", "u", "k1"), el("damper", "s", "u", "cc")), "model.elements[1].value: unknown parameter \"cc\""),
        (format!("layout = \"custom\"\n{}{}{tyre}", el("spring", "s", "u", "k1"), el("dashpot", "s", "u", "c")), "model.elements[1].kind: \"dashpot\" is not"),
        (format!("layout = \"custom\"\n{}{}{tyre}", el("spring", "s", "s", "k1"), el("damper", "s", "u", "c")), "model.elements[0].to: the element joins s to itself"),
        (format!("layout = \"custom\"\n{}{}{}{}{tyre}", el("spring", "s", "u", "k1"), el("damper", "s", "d", "c"), el("spring", "d", "e", "k2"), el("inerter", "e", "u", "b")), "model.elements: node d is on a spring but has no path of springs to the road"),
        (format!("layout = \"custom\"\n{}{}", el("spring", "s", "u", "k1"), el("damper", "s", "u", "c")), "model.elements: there is no tyre"),
        (format!("layout = \"custom\"\n{}{}{tyre}", el("spring", "s", "road", "k1"), el("damper", "u", "road", "c")), "model.elements: only springs may end at the road"),
        (format!("layout = \"custom\"\n{}{}{tyre}", el("spring", "s", "road", "k1"), el("damper", "s", "x", "c") + &el("spring", "x", "road", "k2")), "model.elements: s and u are not connected by the strut"),
        (format!("layout = \"custom\"\n{}{tyre}", el("spring", "s", "u", "k1")), "model.elements: the law controls the damper of value c: the network needs exactly one, it has 0"),
        (format!("layout = \"shen-isd\"\n{}{}{tyre}", el("spring", "s", "u", "k1"), el("damper", "s", "u", "c")), "model.elements: no point uses the network"),
        ("layout = \"custom\"\n".to_string(), "model.layout: \"custom\" needs the network"),
    ];
    let dir = tempfile::tempdir().unwrap();
    for (k, (model, needle)) in cases.iter().enumerate() {
        assert_model_error(dir.path(), &format!("c{k}"), model, needle);
    }
}
