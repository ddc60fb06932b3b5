//! A mutation fuzzer of the spec parser, the plan and small runs, with a fixed seed (the same
//! mutations every run): every shipped sweep and spec fixture is mutated (values swapped for
//! extremes and wrong types, lines deleted, duplicated and swapped, keys renamed, brackets and
//! quotes inserted, the text cut short), and each mutant must either plan or be refused with
//! exit code 2 and a message that names a key or file in the user's words, never a panic.
//! Small plans that pass are run, and must finish (their points rows, failed ones with a
//! status) or be refused the same way.

use std::panic::{catch_unwind, AssertUnwindSafe};

use crate::util::*;
use respmap::error::Error;
use respmap::plan::Plan;
use respmap::spec::{Spec, SpecFile};

/// Mutants planned per run of the test.
const MUTANTS: usize = 3000;
/// At most this many of the planned mutants are run, each with at most `RUN_POINTS` points.
const RUNS: usize = 60;
const RUN_POINTS: u64 = 6;

/// xorshift64*: a small deterministic generator (no dependency, same stream everywhere).
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }

    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }

    fn pick<'a>(&mut self, from: &[&'a str]) -> &'a str {
        from[self.below(from.len())]
    }
}

/// Values a mutation puts after a key's `=`: extremes, zeros, wrong types, odd ranges.
const VALUES: &[&str] = &[
    "0",
    "-1",
    "0.0",
    "-0.0",
    "1e308",
    "-1e308",
    "1e-308",
    "5e-324",
    "nan",
    "inf",
    "-inf",
    "9223372036854775807",
    "-9223372036854775808",
    "18446744073709551615",
    "\"\"",
    "\"x\"",
    "\"../../etc\"",
    "true",
    "[]",
    "[1.0]",
    "[-1.0, 1e308]",
    "{}",
    "{ a = 1 }",
    "1979-05-27",
    "1979-05-27T07:32:00Z",
    "3",
    "1e9",
    "1e-9",
    "2.5",
    "[[1]]",
    "{ start = 0.0, stop = 1.0, steps = 1000000000000 }",
    "{ start = 1.0, stop = 0.0, steps = 3, spacing = \"log\" }",
    "{ start = -1.0, stop = 1.0, steps = 3, spacing = \"log\" }",
    "[\"on-off\", \"bogus\"]",
    "\"on-off\"",
    "\"skyhook\"",
    "\"iso8608\"",
    "\"conventional\"",
];

/// Keys a rename may put in place of another.
const KEYS: &[&str] = &[
    "b",
    "k2",
    "c",
    "c_min",
    "c_max",
    "m_s",
    "m_u",
    "k_t",
    "k1",
    "duration",
    "dt",
    "height",
    "kind",
    "law",
    "layout",
    "sensor",
    "points",
    "f_min",
    "f_max",
    "class",
    "speed",
    "seed",
    "realisations",
    "x",
    "y",
    "z",
    "where",
    "name",
    "dead_band",
    "c_sky",
    "alpha",
    "bogus",
];

/// Bytes an insertion may put anywhere.
const BYTES: &[&str] = &[
    "[", "]", "{", "}", "=", "\"", "#", ",", ".", "\n", "0", "-", "[[", "'",
];

fn mutate(text: &str, rng: &mut Rng) -> String {
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    for _ in 0..1 + rng.below(3) {
        if lines.is_empty() {
            lines.push(String::new());
        }
        let k = rng.below(lines.len());
        match rng.below(8) {
            0 | 1 => {
                if let Some((key, _)) = lines[k].split_once('=') {
                    lines[k] = format!("{key}= {}", rng.pick(VALUES));
                }
            }
            2 => {
                lines.remove(k);
            }
            3 => {
                let l = lines[k].clone();
                lines.insert(k, l);
            }
            4 => {
                if let Some((_, value)) = lines[k].split_once('=') {
                    lines[k] = format!("{} ={value}", rng.pick(KEYS));
                }
            }
            5 => {
                let l = &lines[k];
                let at = (0..=l.len())
                    .filter(|&i| l.is_char_boundary(i))
                    .nth(rng.below(l.chars().count() + 1))
                    .unwrap_or(0);
                lines[k] = format!("{}{}{}", &l[..at], rng.pick(BYTES), &l[at..]);
            }
            6 => {
                let j = rng.below(lines.len());
                lines.swap(k, j);
            }
            _ => lines.truncate(k),
        }
    }
    lines.join("\n")
}

/// Every shipped sweep and spec fixture.
fn corpus() -> Vec<String> {
    spec_files()
        .iter()
        .map(|p| std::fs::read_to_string(p).unwrap())
        .collect()
}

/// A refusal in the user's words: exit code 2, a key or a file named, no internal names.
fn check_refusal(e: &Error, text: &str) {
    let msg = e.chain();
    assert_eq!(e.exit_code(), 2, "{msg}\n--- spec ---\n{text}");
    match e {
        Error::Input { key, .. } => assert!(!key.is_empty(), "{msg}"),
        Error::File { path, .. } => assert!(!path.is_empty(), "{msg}"),
        Error::Internal(_) => panic!("internal error: {msg}"),
        Error::Interrupted => panic!("interrupted without a stop asked: {msg}"),
    }
    for internal in [
        "struct ",
        "Spec",
        "$__toml",
        "expected f64",
        "expected i64",
        "Some(",
    ] {
        assert!(
            !msg.contains(internal),
            "{internal:?} in: {msg}\n--- spec ---\n{text}"
        );
    }
}

fn plan_of(text: &str) -> respmap::error::Result<Plan> {
    let path = "fuzz.toml";
    let spec = Spec::parse(text, path)?;
    let sf = SpecFile {
        path: path.into(),
        text: text.into(),
        spec,
    };
    Plan::new(&sf, respmap::plan::DEFAULT_MAX_POINTS)
}

/// Small enough to run here: a few points, short random roads, modest frequency grids.
fn small(plan: &Plan) -> bool {
    plan.total <= RUN_POINTS
        && plan.random_time.as_ref().is_none_or(|r| r.record <= 60.0)
        && plan.frequency.as_ref().is_none_or(|f| f.hz.len() <= 10_000)
}

#[test]
fn mutated_specs_plan_or_are_refused_by_key_and_small_ones_run() {
    let corpus = corpus();
    assert!(corpus.len() >= 10, "the corpus is the shipped specs");
    // RESPMAP_FUZZ_SEED runs another stream (a longer campaign); the default is fixed.
    let seed = std::env::var("RESPMAP_FUZZ_SEED")
        .ok()
        .and_then(|s| s.parse::<u64>().ok())
        .filter(|&s| s != 0)
        .unwrap_or(0x9E37_79B9_7F4A_7C15);
    let mut rng = Rng(seed);
    let (mut planned, mut refused, mut ran) = (0, 0, 0);
    let dir = tempfile::tempdir().unwrap();
    for k in 0..MUTANTS {
        let text = mutate(&corpus[k % corpus.len()], &mut rng);
        let plan = match catch_unwind(|| plan_of(&text)) {
            Err(_) => panic!("the plan panicked on:\n{text}"),
            Ok(Err(e)) => {
                check_refusal(&e, &text);
                refused += 1;
                continue;
            }
            Ok(Ok(plan)) => plan,
        };
        planned += 1;
        if ran >= RUNS || !small(&plan) {
            continue;
        }
        ran += 1;
        let out = dir.path().join(format!("run{k}"));
        let run = catch_unwind(AssertUnwindSafe(|| {
            respmap::jobs::run::run_plan(&plan, &out, &|_| {})
        }));
        match run {
            Err(_) => panic!("the run panicked on:\n{text}"),
            Ok(Err(e)) => check_refusal(&e, &text),
            Ok(Ok(_)) => {
                // Every file of the plan is in place, nothing half-written beside it.
                for stem in respmap::jobs::files::stems(&plan) {
                    let f = out.join(&plan.name).join(format!("{stem}.parquet"));
                    assert!(
                        f.exists(),
                        "{}: missing after a run of\n{text}",
                        f.display()
                    );
                }
                let hidden = std::fs::read_dir(out.join(&plan.name))
                    .unwrap()
                    .filter(|e| {
                        e.as_ref()
                            .unwrap()
                            .file_name()
                            .to_string_lossy()
                            .starts_with('.')
                    })
                    .count();
                assert_eq!(hidden, 0, "temporaries left by a run of\n{text}");
            }
        }
    }
    println!("{MUTANTS} mutants: {planned} planned, {refused} refused, {ran} run");
    // The mutations reach both sides, and the runs happen (the fuzzer tests something).
    assert!(
        planned > 300 && refused > 1000,
        "{planned} planned, {refused} refused"
    );
    assert!(ran == RUNS, "only {ran} small plans ran");
}
