//! The plan's unit tests: ranges and the per-row parameter reads.

use super::*;

fn table(s: &str) -> toml::Table {
    s.parse::<toml::Table>().unwrap()
}

const LIMIT: u64 = DEFAULT_MAX_POINTS;

#[test]
fn ranges_include_both_ends() {
    let b = table("start = 0.0\nstop = 1000.0\nsteps = 51");
    let (v, _) = expand_range("sweep.b", &b, LIMIT).unwrap();
    assert_eq!(v.len(), 51);
    assert_eq!((v[0], v[50], v[1]), (0.0, 1000.0, 20.0));
    let k2 = table("start = 1e3\nstop = 1e5\nsteps = 3\nspacing = \"log\"");
    let (v, s) = expand_range("sweep.k2", &k2, LIMIT).unwrap();
    assert_eq!(s, "log");
    assert_eq!(v[0], 1e3);
    assert!((v[1] - 1e4).abs() < 1e-9);
    assert_eq!(v[2], 1e5);
}

#[test]
fn bad_ranges_name_the_key() {
    let zero = table("start = 0.0\nstop = 1.0\nsteps = 0");
    let e = expand_range("sweep.b", &zero, LIMIT).unwrap_err();
    assert_eq!(e.to_string(), "sweep.b: steps must be at least 1");
    let log = table("start = 0.0\nstop = 1.0\nsteps = 3\nspacing = \"log\"");
    let e = expand_range("sweep.k2", &log, LIMIT).unwrap_err();
    assert!(e.to_string().starts_with("sweep.k2: log spacing"));
}

/// An axis longer than the grid's limit is refused before anything is allocated (steps
/// of 2⁶³ − 1 used to abort with a capacity overflow).
#[test]
fn huge_steps_are_refused_before_allocating() {
    for steps in [i64::MAX, 9_007_199_254_740_993, 100_000_001] {
        let t = table(&format!("start = 0.0\nstop = 1.0\nsteps = {steps}"));
        let e = expand_range("sweep.b", &t, LIMIT).unwrap_err();
        assert!(e.to_string().starts_with("sweep.b.steps: "), "{e}");
    }
}

/// [`Plan::frequency_reads`] (a row's mask, its layout looked up once) against
/// [`Plan::uses_frequency`] for every parameter, on every layout of the shipped linear and
/// periodic frequency sweeps and the RMS one.
#[test]
fn a_rows_parameter_mask_is_the_parameter_by_parameter_rule() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/sweeps");
    for name in [
        "paper-b-k2-frf",
        "periodic-laws",
        "comfort-b-c",
        "compare-layouts",
    ] {
        let sf = crate::spec::SpecFile::read(&format!("{dir}/{name}.toml")).unwrap();
        let plan = Plan::new(&sf, LIMIT).unwrap();
        let mut checked = 0;
        for i in (0..plan.total).step_by((plan.total / 50).max(1) as usize) {
            let pt = plan.point(i);
            let mask = plan.frequency_reads(&pt);
            for p in Param::ALL {
                assert_eq!(
                    mask[p.index()],
                    plan.uses_frequency(&pt, p),
                    "{name}: {p:?}"
                );
                checked += usize::from(mask[p.index()]);
            }
        }
        assert!(checked > 0, "{name}: no parameter read");
    }
}
