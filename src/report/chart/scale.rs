//! Axis scales: linear or log10 (log wherever the grid is geometric), with ticks at round
//! numbers.

use std::ops::Range;

use plotters::coord::ranged1d::{KeyPointHint, NoDefaultFormatting, Ranged, ValueFormatter};

use super::num;

/// An axis scale: linear or log10, with ticks at round numbers.
#[derive(Clone, Debug)]
pub struct Scale {
    pub lo: f64,
    pub hi: f64,
    pub log: bool,
}

impl Scale {
    pub fn t(&self, v: f64) -> f64 {
        if self.log {
            v.log10()
        } else {
            v
        }
    }

    /// Round numbers inside the range, at most about `n`.
    pub fn ticks(&self, n: usize) -> Vec<f64> {
        if self.log {
            let (a, b) = (self.lo.log10(), self.hi.log10());
            let mut out = vec![];
            for mult in [&[1.0][..], &[1.0, 2.0, 5.0], &[1.0, 2.0, 3.0, 5.0]] {
                let mut v = vec![];
                for d in (a.floor() as i32)..=(b.ceil() as i32) {
                    for m in mult {
                        let x = m * 10f64.powi(d);
                        if x >= self.lo * (1.0 - 1e-9) && x <= self.hi * (1.0 + 1e-9) {
                            v.push(x);
                        }
                    }
                }
                if v.len() > n.max(2) {
                    break;
                }
                out = v;
                if out.len() >= 4 {
                    break;
                }
            }
            if out.len() < 2 {
                out = vec![self.lo, self.hi];
            }
            out
        } else {
            nice_ticks(self.lo, self.hi, n.max(2))
        }
    }
}

/// Round-number ticks in [lo, hi]: steps of 1, 2 or 5 × 10^k, at most `n`.
pub fn nice_ticks(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    if hi <= lo {
        return vec![lo];
    }
    let raw = (hi - lo) / n.max(1) as f64;
    let e = raw.log10().floor() as i32;
    let p = 10f64.powi(e);
    let m = [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .find(|m| (hi - lo) / (m * p) <= n as f64)
        .unwrap_or(10.0);
    let step = m * p;
    // k·m × 10^e, dividing by 10^−e for negative e: the nearest double to the round number.
    let at = |k: f64| {
        if e < 0 {
            k * m / 10f64.powi(-e)
        } else {
            k * m * p
        }
    };
    let mut v = vec![];
    let mut k = (lo / step).ceil();
    while at(k) <= hi + step * 1e-9 {
        v.push(at(k));
        k += 1.0;
    }
    v
}

impl Ranged for Scale {
    type FormatOption = NoDefaultFormatting;
    type ValueType = f64;

    fn map(&self, value: &f64, limit: (i32, i32)) -> i32 {
        let (a, b) = (self.t(self.lo), self.t(self.hi));
        let f = (self.t(*value) - a) / (b - a);
        (limit.0 as f64 + f * (limit.1 - limit.0) as f64).round() as i32
    }

    fn key_points<H: KeyPointHint>(&self, hint: H) -> Vec<f64> {
        self.ticks(hint.max_num_points().min(10))
    }

    fn range(&self) -> Range<f64> {
        self.lo..self.hi
    }
}

impl ValueFormatter<f64> for Scale {
    fn format_ext(&self, value: &f64) -> String {
        num(*value)
    }
}

/// One swept axis of a map slice: its sorted distinct values.
#[derive(Clone, Debug)]
pub struct Axis {
    pub name: String,
    pub values: Vec<f64>,
    /// Geometric spacing (log axis).
    pub log: bool,
}

impl Axis {
    pub fn new(name: &str, mut values: Vec<f64>) -> Axis {
        values.sort_by(f64::total_cmp);
        values.dedup();
        let log = is_geometric(&values);
        Axis {
            name: name.to_string(),
            values,
            log,
        }
    }

    /// Cell edges around each value, midway in the axis's own scale.
    pub fn edges(&self) -> Vec<f64> {
        let s = Scale {
            lo: 1.0,
            hi: 2.0,
            log: self.log,
        };
        let u: Vec<f64> = self.values.iter().map(|&v| s.t(v)).collect();
        let n = u.len();
        let mut e = Vec::with_capacity(n + 1);
        e.push(u[0] - (u[1] - u[0]) / 2.0);
        for i in 1..n {
            e.push((u[i - 1] + u[i]) / 2.0);
        }
        e.push(u[n - 1] + (u[n - 1] - u[n - 2]) / 2.0);
        if self.log {
            e.iter().map(|x| 10f64.powf(*x)).collect()
        } else {
            e
        }
    }

    pub fn scale(&self) -> Scale {
        let e = self.edges();
        Scale {
            lo: e[0],
            hi: e[e.len() - 1],
            log: self.log,
        }
    }
}

/// Positive values with a constant ratio that are not also evenly spaced (3 or more).
pub(super) fn is_geometric(v: &[f64]) -> bool {
    if v.len() < 3 || v[0] <= 0.0 {
        return false;
    }
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-6 * a.abs().max(b.abs());
    let r0 = v[1] / v[0];
    let d0 = v[1] - v[0];
    let geometric = v.windows(2).all(|w| close(w[1] / w[0], r0));
    let linear = v.windows(2).all(|w| close(w[1] - w[0], d0));
    geometric && !linear
}
