//! The one error type of respmap's pipeline. Every message names the spec key, flag or file
//! that fixes it; `main` prints the chain once and picks the exit code.

/// A failure of the pipeline (not of one grid point's physics: those are status rows).
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// Bad input in the spec or on the command line, named by its key or flag.
    #[error("{key}: {msg}")]
    Input { key: String, msg: String },
    /// A file that cannot be read or written.
    #[error("{path}: {msg}")]
    File { path: String, msg: String },
    /// A failure inside respmap (a bug or a full disk); exit code 1.
    #[error("{0}")]
    Internal(String),
}

impl Error {
    pub fn input(key: impl Into<String>, msg: impl Into<String>) -> Error {
        Error::Input {
            key: key.into(),
            msg: msg.into(),
        }
    }

    pub fn file(path: impl AsRef<std::path::Path>, msg: impl std::fmt::Display) -> Error {
        Error::File {
            path: path.as_ref().display().to_string(),
            msg: msg.to_string(),
        }
    }

    /// 2 for bad input (spec, flags, paths), 1 for internal failures.
    pub fn exit_code(&self) -> i32 {
        match self {
            Error::Input { .. } | Error::File { .. } => 2,
            Error::Internal(_) => 1,
        }
    }
}

pub type Result<T, E = Error> = std::result::Result<T, E>;
