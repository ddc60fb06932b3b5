//! Design charts from respmap's own Parquet: a heat map of one metric over two swept axes
//! (colour bar, iso-lines, the best point marked: [`map`]), time histories and FRF gain
//! curves ([`lines`]), as PNG or SVG by the file's extension, on axis scales that are log
//! where the grid is log-spaced ([`scale`]). This module owns units, number formats and
//! rendering. It knows no physics; a chart never averages over hidden axes.

use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::error::{Error, Result};
use crate::io::staged::Staged;

pub mod lines;
pub mod map;
pub mod scale;
#[cfg(test)]
mod tests;
pub mod title;

pub use lines::{frf, front, history, peaks, plot_lines, Lines, Series};
pub use map::{best, best_text, plot_map, slice, Slice, View};
pub use scale::{nice_ticks, Axis, Scale};

/// The unit of a column respmap writes (parameters, metrics, history columns), if it has one.
pub fn unit(name: &str) -> Option<&'static str> {
    // Model parameters carry their unit in the model.
    if let Some(p) = crate::model::Param::from_name(name) {
        return Some(p.quantity().unit());
    }
    // A time or random-road metric, or a design column, as the maps' metadata has it.
    if let Some(u) = crate::columns::unit_of("time", name) {
        return Some(u);
    }
    // The columns of a time history (`respmap simulate`).
    let u = match name {
        "c_active" => "Ns/m",
        "z_r" | "z_s" | "z_u" | "z_b" | "travel" => "m",
        "t" => "s",
        "a_s" => "m/s²",
        "tyre_force" => "N",
        "v_s" | "v_u" | "v_b" => "m/s",
        _ => {
            let (o, rest) = name.split_once('_')?;
            return match rest {
                "peak_freq" => Some("Hz"),
                "peak" | "band_rms" | "gain" => match o {
                    "zs" | "travel" => Some("m/m"),
                    "acc" => Some("(m/s²)/m"),
                    "tyre" => Some("N/m"),
                    _ => None,
                },
                "phase" => Some("rad"),
                _ => None,
            };
        }
    };
    Some(u)
}

/// The units of a file's columns: what its metadata says (`respmap.units`, written by every
/// map), else the unit a column of that name has in respmap's files ([`unit`]: histories,
/// and maps from before the metadata).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Units(pub std::collections::BTreeMap<String, String>);

impl Units {
    /// From a file's key-value metadata.
    pub fn from_meta(meta: &std::collections::BTreeMap<String, String>) -> Units {
        let pairs = meta.get("respmap.units").map_or("", String::as_str);
        Units(
            pairs
                .split(';')
                .filter_map(|kv| kv.split_once('='))
                .map(|(k, v)| (k.to_string(), v.to_string()))
                .collect(),
        )
    }

    pub fn unit(&self, name: &str) -> Option<&str> {
        self.0.get(name).map(String::as_str).or_else(|| unit(name))
    }

    /// `name (unit)`, or the name alone.
    pub fn label(&self, name: &str) -> String {
        match self.unit(name) {
            Some(u) => format!("{name} ({u})"),
            None => name.to_string(),
        }
    }

    /// `value unit`.
    pub fn with_unit(&self, name: &str, v: f64) -> String {
        match self.unit(name) {
            Some("1") | Some("count") | None => num(v),
            Some(u) => format!("{} {u}", num(v)),
        }
    }
}

/// A number in four significant digits, scientific outside [1e-3, 1e5).
pub fn num(v: f64) -> String {
    if v == 0.0 {
        // −0 (a tick at k·step with k = −0) reads as 0.
        return "0".into();
    }
    if !v.is_finite() {
        return format!("{v}");
    }
    let a = v.abs();
    if !(1e-3..1e6).contains(&a) {
        let s = format!("{v:.3e}");
        // 1.000e4 → 1e4
        let (m, e) = s.split_once('e').unwrap_or((&s, "0"));
        let m = m.trim_end_matches('0').trim_end_matches('.');
        return format!("{m}e{e}");
    }
    let digits = (3 - a.log10().floor() as i32).max(0) as usize;
    let s = format!("{v:.digits$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

pub(crate) fn font_once() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let bytes: &'static [u8] = include_bytes!("../../../assets/DejaVuSans.ttf");
        for style in [FontStyle::Normal, FontStyle::Bold] {
            // The font is part of the binary; a failure here is a bug, not bad input.
            plotters::style::register_font("sans-serif", style, bytes)
                .unwrap_or_else(|_| panic!("embedded DejaVu Sans is a valid font"));
        }
    });
}

pub(crate) type Drawn = std::result::Result<(), String>;

/// Renders with `draw` to `out` (.png or .svg) of `size`, through a temporary file.
pub(crate) fn render(
    out: &Path,
    size: (u32, u32),
    draw: impl Fn(&DrawingArea<BitMapBackend, Shift>) -> Drawn + Copy,
    draw_svg: impl Fn(&DrawingArea<SVGBackend, Shift>) -> Drawn,
) -> Result<()> {
    font_once();
    let ext = out.extension().and_then(|e| e.to_str()).unwrap_or("");
    let dir = match out.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    std::fs::create_dir_all(&dir).map_err(|e| {
        Error::input(
            "--out",
            format!("{}: cannot create the folder: {e}", dir.display()),
        )
    })?;
    // The temporary name keeps the extension: the PNG encoder picks the format from it.
    let staged = Staged::name(out, Some(ext))?;
    let tmp = staged.tmp.clone();
    let fail = |e: String| Error::file(out, format!("cannot draw the chart: {e}"));
    match ext {
        "png" => {
            let root = BitMapBackend::new(&tmp, size).into_drawing_area();
            draw(&root).map_err(fail)?;
            root.present().map_err(|e| fail(e.to_string()))?;
        }
        "svg" => {
            let root = SVGBackend::new(&tmp, size).into_drawing_area();
            draw_svg(&root).map_err(fail)?;
            root.present().map_err(|e| fail(e.to_string()))?;
        }
        _ => {
            return Err(Error::input(
                "--out",
                format!("{}: use a .png or .svg file name", out.display()),
            ))
        }
    }
    staged.commit()
}

pub(crate) fn err(e: impl std::fmt::Display) -> String {
    e.to_string()
}

pub(crate) const TITLE: (&str, u32) = ("sans-serif", 26);
pub(crate) const AXIS: (&str, u32) = ("sans-serif", 20);
pub(crate) const TICK: (&str, u32) = ("sans-serif", 16);
