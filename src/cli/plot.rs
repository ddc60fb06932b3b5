//! `respmap plot`: heat maps, histories and gain curves.

use std::path::PathBuf;

use super::PlotCommand;
use crate::error::{Error, Result};

fn beside(file: &std::path::Path, name: String) -> PathBuf {
    file.with_file_name(name)
}

pub(super) fn plot(cmd: PlotCommand) -> Result<()> {
    use crate::report::chart;
    let written = match cmd {
        PlotCommand::Map {
            file,
            x,
            y,
            z,
            wheres,
            best,
            mark,
            subject_to,
            zmin,
            zmax,
            log_z,
            out,
        } => {
            let view = chart::View {
                wheres: crate::report::map_file::parse_wheres(&wheres)?,
                mark,
                subject_to: subject_to
                    .iter()
                    .map(|b| crate::report::best::Bound::parse(b))
                    .collect::<Result<_>>()?,
                z_min: zmin,
                z_max: zmax,
                log_z,
            };
            view.check(&|o| match o {
                "zmin" => "--zmin".into(),
                _ => "--zmax".into(),
            })?;
            let map = crate::report::map_file::MapFile::read_map(&file)?;
            let s = chart::slice(&map, &x, &y, &z, &view)?;
            let out = out.unwrap_or_else(|| beside(&file, format!("{z}-{x}-{y}.png")));
            let best = match best.as_str() {
                "max" => Some(true),
                "min" => Some(false),
                _ => None,
            };
            chart::plot_map(&s, best, &out)?;
            if let Some(b) = best.and_then(|m| chart::best_text(&s, m)) {
                super::say(&format!("{b}\n"))?;
            }
            out
        }
        PlotCommand::History {
            files,
            labels,
            y,
            out,
        } => {
            if labels.len() > files.len() {
                return Err(Error::input("--label", "more labels than files"));
            }
            let named: Vec<(PathBuf, String)> = files
                .iter()
                .enumerate()
                .map(|(k, f)| {
                    let l = labels.get(k).cloned().unwrap_or_else(|| {
                        f.file_stem()
                            .map_or("history".into(), |s| s.to_string_lossy().into_owned())
                    });
                    (f.clone(), l)
                })
                .collect();
            let lines = chart::history(&named, &y)?;
            let out = out.unwrap_or_else(|| beside(&files[0], format!("history-{y}.png")));
            chart::plot_lines(&lines, &out)?;
            out
        }
        PlotCommand::Front { file, out } => {
            let (lines, a, b) = chart::front(&file)?;
            let out = out.unwrap_or_else(|| beside(&file, format!("front-{a}-{b}.png")));
            chart::plot_lines(&lines, &out)?;
            out
        }
        PlotCommand::Frf {
            file,
            points,
            output,
            out,
        } => {
            let lines = chart::frf(&file, &output, &points)?;
            let out = out.unwrap_or_else(|| beside(&file, format!("frf-{output}.png")));
            chart::plot_lines(&lines, &out)?;
            out
        }
    };
    eprintln!("{}", written.display());
    Ok(())
}
