//! `respmap simulate`: one time history of the spec's base point, to CSV or Parquet.

use super::{load, SimulateArgs};
use crate::error::{Error, Result};
use std::io::Write;

use crate::io::parquet::{csv_rows, write_csv, ColData, Column, ParquetOut};

pub(super) fn simulate(a: SimulateArgs) -> Result<()> {
    let SimulateArgs {
        spec,
        set,
        dt_out,
        out,
        realisation,
    } = a;
    let mut plan = load(&spec, u64::MAX)?;
    if plan.random_time.is_none() && plan.rms.is_some() && !plan.time {
        return Err(Error::input(
                "time",
                "simulate writes a time history, and this spec's random road has only the analytic [rms] job; add a [time] table to drive one of its realisations (--realisation N)",
            ));
    }
    for kv in &set {
        let (k, v) = kv
            .split_once('=')
            .ok_or_else(|| Error::input("--set", format!("{kv:?} is not KEY=VALUE")))?;
        plan.set(k.trim(), v.trim())?;
    }
    if !(dt_out.is_finite() && dt_out > 0.0) {
        return Err(Error::input(
            "--dt-out",
            "must be a positive number of seconds",
        ));
    }
    if let Some(rt) = &plan.random_time {
        // One realisation is sampled in memory, as a run's are.
        let bytes = crate::plan::realisation_bytes_per_second(rt.road.speed, rt.spacing, 1)
            * (plan.duration + crate::road::random::WARM_UP);
        if bytes.is_nan() || bytes > crate::plan::defaults::MAX_PROFILE_BYTES {
            return Err(Error::input(
                "--set duration",
                format!(
                    "one realisation of {} s takes {:.1} GB of stations; at most {:.1} GB: simulate a shorter record",
                    plan.duration,
                    bytes / 1e9,
                    crate::plan::defaults::MAX_PROFILE_BYTES / 1e9
                ),
            ));
        }
    }
    let hist = crate::jobs::run::simulate(&plan, dt_out, realisation)?;
    match out {
        None => {
            let mut w = std::io::BufWriter::new(std::io::stdout().lock());
            let wrote = csv_rows(&mut w, &hist.columns).and_then(|()| w.flush());
            match wrote {
                // A reader that closes the pipe (`| head`) has what it wanted.
                Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => {}
                Err(e) => return Err(Error::file_because("standard output", "cannot write", e)),
                Ok(()) => {}
            }
        }
        Some(path) => {
            let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("");
            match ext {
                "csv" => write_csv(&path, &hist.columns)?,
                "parquet" => {
                    let cols: Vec<Column> = hist
                        .columns
                        .iter()
                        .map(|(n, v)| {
                            Column::new(
                                n,
                                false,
                                ColData::F64(v.iter().map(|x| Some(*x)).collect()),
                            )
                        })
                        .collect();
                    let meta = [
                        ("respmap.spec", plan.spec_text.clone()),
                        ("respmap.version", env!("CARGO_PKG_VERSION").to_string()),
                        ("respmap.overrides", set.join(" ")),
                    ];
                    let mut w = ParquetOut::create(&path, &cols, &meta)?;
                    w.write_group(&cols)?;
                    w.finish()?;
                }
                _ => {
                    return Err(Error::input(
                        "--out",
                        format!("{}: use a .parquet or .csv file name", path.display()),
                    ))
                }
            }
        }
    }
    Ok(())
}
