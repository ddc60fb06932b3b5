//! The one error type of respmap's pipeline. Every message names the spec key, flag or file
//! that fixes it; the failure underneath (an I/O or Parquet error) is kept as the error's
//! source, and `main` prints the chain once, on one line ([`Error::chain`]), and picks the
//! exit code.

/// What an error of the pipeline wraps: the failure of a library underneath.
pub type Source = Box<dyn std::error::Error + Send + Sync + 'static>;

/// A failure of the pipeline (not of one grid point's physics: those are status rows).
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// Bad input in the spec or on the command line, named by its key or flag.
    #[error("{key}: {msg}")]
    Input {
        key: String,
        msg: String,
        #[source]
        source: Option<Source>,
    },
    /// A file that cannot be read or written.
    #[error("{path}: {msg}")]
    File {
        path: String,
        msg: String,
        #[source]
        source: Option<Source>,
    },
    /// A failure inside respmap (a bug or a full disk); exit code 1.
    #[error("{0}")]
    Internal(String),
    /// The host asked the run to stop ([`crate::jobs::host::stop`]); nothing was written.
    #[error("interrupted: nothing was written")]
    Interrupted,
}

impl Error {
    pub fn input(key: impl Into<String>, msg: impl Into<String>) -> Error {
        Error::Input {
            key: key.into(),
            msg: msg.into(),
            source: None,
        }
    }

    pub fn file(path: impl AsRef<std::path::Path>, msg: impl std::fmt::Display) -> Error {
        Error::File {
            path: path.as_ref().display().to_string(),
            msg: msg.to_string(),
            source: None,
        }
    }

    /// A file error caused by `source` (its text follows the message in [`Error::chain`]).
    pub fn file_because(
        path: impl AsRef<std::path::Path>,
        msg: impl std::fmt::Display,
        source: impl Into<Source>,
    ) -> Error {
        Error::File {
            path: path.as_ref().display().to_string(),
            msg: msg.to_string(),
            source: Some(source.into()),
        }
    }

    /// The same failure blamed on the flag or key `key` (e.g. a folder that cannot be
    /// written is the `--out` flag's fault), its source kept.
    pub fn blame(self, key: &str) -> Error {
        match self {
            Error::File { path, msg, source } => Error::Input {
                key: key.to_string(),
                msg: format!("{path}: {msg}"),
                source,
            },
            other => other,
        }
    }

    /// The message and every source under it, joined by ": " — what `main` prints.
    pub fn chain(&self) -> String {
        let mut s = self.to_string();
        let mut cur = std::error::Error::source(self);
        while let Some(e) = cur {
            s.push_str(": ");
            s.push_str(&e.to_string());
            cur = e.source();
        }
        s
    }

    /// 2 for bad input (spec, flags, paths), 1 for internal failures.
    pub fn exit_code(&self) -> i32 {
        match self {
            Error::Input { .. } | Error::File { .. } => 2,
            Error::Internal(_) => 1,
            Error::Interrupted => 130,
        }
    }
}

pub type Result<T, E = Error> = std::result::Result<T, E>;

/// The candidate closest to a mistyped `name`, if one is close enough to be what was meant
/// (an edit distance of at most 2, and less than half the name).
pub fn did_you_mean<'a>(
    name: &str,
    candidates: impl IntoIterator<Item = &'a str>,
) -> Option<&'a str> {
    let best = candidates
        .into_iter()
        .map(|c| (edit_distance(name, c), c))
        .min_by_key(|(d, _)| *d)?;
    (best.0 > 0 && best.0 <= 2 && 2 * best.0 < name.chars().count()).then_some(best.1)
}

/// Levenshtein distance over characters.
fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut prev = row[0];
        row[0] = i + 1;
        for (j, cb) in b.iter().enumerate() {
            let cur = row[j + 1];
            row[j + 1] = if ca == *cb {
                prev
            } else {
                1 + prev.min(cur).min(row[j])
            };
            prev = cur;
        }
    }
    row[b.len()]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn near_misses_are_suggested_and_strangers_are_not() {
        let keys = ["c", "c_min", "c_max", "c_sky", "dead_band"];
        assert_eq!(did_you_mean("c_maxx", keys), Some("c_max"));
        assert_eq!(did_you_mean("deadband", keys), Some("dead_band"));
        assert_eq!(did_you_mean("bogus", keys), None);
        assert_eq!(did_you_mean("c_max", keys), None);
    }

    #[test]
    fn the_chain_carries_the_source_and_blame_keeps_it() {
        let io = std::io::Error::new(std::io::ErrorKind::NotFound, "No such file");
        let e = Error::file_because("x/time.parquet", "cannot open", io);
        assert_eq!(e.to_string(), "x/time.parquet: cannot open");
        assert_eq!(e.chain(), "x/time.parquet: cannot open: No such file");
        let b = e.blame("--out");
        assert_eq!(
            b.chain(),
            "--out: x/time.parquet: cannot open: No such file"
        );
        assert_eq!(b.exit_code(), 2);
        assert!(std::error::Error::source(&b).is_some());
    }
}
