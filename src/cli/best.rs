//! `respmap best`: the best grid point of a map under bounds, or its Pareto set.

use std::path::PathBuf;

use super::{load, say, BestArgs};
use crate::error::{Error, Result};
use crate::plan::DEFAULT_MAX_POINTS;

/// The map file `best` reads: the file given, or a spec's current map (run if missing or stale).
pub(super) fn best_map(
    input: &str,
    map: Option<&str>,
    results: &std::path::Path,
) -> Result<PathBuf> {
    if input.ends_with(".parquet") {
        return Ok(PathBuf::from(input));
    }
    let plan = load(input, DEFAULT_MAX_POINTS)?;
    let maps: Vec<&str> = crate::jobs::run::stems(&plan)
        .into_iter()
        .filter(|s| *s != "frequency_curves")
        .collect();
    let stem = match map {
        Some(m) if maps.contains(&m) => m.to_string(),
        Some(m) => {
            return Err(Error::input(
                "--map",
                format!(
                    "{m:?} is not a map of this spec; its maps are {}",
                    maps.join(", ")
                ),
            ))
        }
        None if maps.len() == 1 => maps[0].to_string(),
        None => {
            return Err(Error::input(
                "--map",
                format!(
                    "the spec writes several maps; name one of {}",
                    maps.join(", ")
                ),
            ))
        }
    };
    let file = results.join(&plan.name).join(format!("{stem}.parquet"));
    let sha = crate::jobs::run::plan_sha256(&plan);
    let current = crate::io::parquet::read_footer(&file).is_ok_and(|(m, _)| {
        m.get("respmap.spec_sha256") == Some(&sha)
            && m.get("respmap.version").map(String::as_str) == Some(env!("CARGO_PKG_VERSION"))
    });
    if !current {
        eprintln!("{}: missing or stale, running {input}", file.display());
        crate::jobs::run::run_plan(&plan, results, &|_| {})?;
    }
    Ok(file)
}

pub(super) fn best(a: BestArgs) -> Result<()> {
    use crate::report::best::{describe_row, feasible, optimum, pareto, write_rows, Bound};
    let objective = a.goal.minimize.clone().map(|m| (m, false)).or(a
        .goal
        .maximize
        .clone()
        .map(|m| (m, true)));
    if objective.is_none() && a.pareto.is_empty() {
        return Err(Error::input(
            "--minimize",
            "say what is best: --minimize METRIC, --maximize METRIC or --pareto M1,M2",
        ));
    }
    if a.out.extension().is_some_and(|e| e == "parquet") {
        return Err(Error::input(
            "--out",
            format!(
                "{} is a file name, but --out is the maps' folder (as in `respmap run`); the Pareto file is --pareto-out FILE",
                a.out.display()
            ),
        ));
    }
    let file = best_map(&a.input, a.map.as_deref(), &a.out)?;
    let map = crate::report::map_file::MapFile::read_map(&file)?;
    let bounds = a
        .goal
        .subject_to
        .iter()
        .map(|s| Bound::parse(s))
        .collect::<Result<Vec<_>>>()?;
    let rows = feasible(&map, &bounds)?;
    let rows = crate::report::map_file::filter_rows(
        &map,
        rows,
        &crate::report::map_file::parse_wheres(&a.wheres)?,
    )?;
    let total = map.data.columns.first().map_or(0, |c| c.data.len());
    let mut conditions: Vec<String> = a.goal.subject_to.clone();
    conditions.extend(a.wheres.iter().cloned());
    let cond = if conditions.is_empty() {
        String::new()
    } else {
        format!(" subject to {}", conditions.join(", "))
    };
    if let Some((objective, max)) = &objective {
        let r = optimum(&map, &rows, objective, *max)?;
        say(&format!(
            "{} {objective}{cond}: {} of {total} points feasible; the best is point {}:\n",
            if *max { "maximise" } else { "minimise" },
            rows.len(),
            r
        ))?;
        say(&describe_row(&map, r))?;
        if let Some(note) = crate::report::best::within_spread(&map, &rows, objective, r)? {
            say(&note)?;
        }
    }
    if !a.pareto.is_empty() {
        let front = pareto(&map, &rows, &a.pareto)?;
        let out = a.pareto_out.clone().unwrap_or_else(|| {
            file.with_file_name(format!("pareto-{}.parquet", a.pareto.join("-")))
        });
        let selection = format!("pareto {}{cond}", a.pareto.join(","));
        write_rows(&map, &front, &out, &selection)?;
        say(&format!(
            "Pareto set of {}{cond}: {} of {} feasible points, written to {}\n",
            a.pareto.join(", "),
            front.len(),
            rows.len(),
            out.display()
        ))?;
    }
    Ok(())
}
