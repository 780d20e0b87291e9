//! Errors of the library. Every error names what the user must fix: the file, the line, frame or
//! key, and what was expected. `Error::exit_code` maps them to the binary's exit codes
//! (2: configuration, 1: data or anything else).

use std::fmt;
use std::path::{Path, PathBuf};

/// Where in a file a problem is.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Location {
    /// Nowhere in particular (the whole file).
    File,
    /// A 1-based line of a text file.
    Line(u64),
    /// A frame of a trial.
    Frame(u64),
    /// A named place (a dataset, a key, an individual...).
    Named(String),
}

/// Bad input data: a malformed file, a missing column, NaN where none is allowed...
#[derive(Debug, Clone, PartialEq)]
pub struct DataError {
    /// The file (or trial name) at fault.
    pub file: PathBuf,
    /// Where in it.
    pub location: Location,
    /// What was wrong and what was expected.
    pub message: String,
}

impl DataError {
    /// An error about a whole file.
    pub fn file(file: impl AsRef<Path>, message: impl Into<String>) -> Self {
        DataError {
            file: file.as_ref().to_path_buf(),
            location: Location::File,
            message: message.into(),
        }
    }

    /// An error at a 1-based line.
    pub fn line(file: impl AsRef<Path>, line: u64, message: impl Into<String>) -> Self {
        DataError {
            file: file.as_ref().to_path_buf(),
            location: Location::Line(line),
            message: message.into(),
        }
    }

    /// An error at a frame.
    pub fn frame(file: impl AsRef<Path>, frame: u64, message: impl Into<String>) -> Self {
        DataError {
            file: file.as_ref().to_path_buf(),
            location: Location::Frame(frame),
            message: message.into(),
        }
    }

    /// An error at a named place.
    pub fn at(
        file: impl AsRef<Path>,
        place: impl Into<String>,
        message: impl Into<String>,
    ) -> Self {
        DataError {
            file: file.as_ref().to_path_buf(),
            location: Location::Named(place.into()),
            message: message.into(),
        }
    }
}

impl fmt::Display for DataError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let file = self.file.display();
        match &self.location {
            Location::File => write!(f, "{file}: {}", self.message),
            Location::Line(l) => write!(f, "{file}: line {l}: {}", self.message),
            Location::Frame(t) => write!(f, "{file}: frame {t}: {}", self.message),
            Location::Named(p) => write!(f, "{file}: {p}: {}", self.message),
        }
    }
}

impl std::error::Error for DataError {}

/// A configuration problem: an unknown key, a wrong type or an out-of-range value.
#[derive(Debug, Clone, PartialEq)]
pub struct ConfigError {
    /// The configuration file (or `--set` for command-line overrides).
    pub file: PathBuf,
    /// The dotted key path (`clean.max_gap`), empty when the whole file is at fault.
    pub key: String,
    /// 1-based line of the key in the file, when known.
    pub line: Option<u64>,
    /// What was expected.
    pub message: String,
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file.display())?;
        if let Some(l) = self.line {
            write!(f, ":{l}")?;
        }
        if !self.key.is_empty() {
            write!(f, ": key `{}`", self.key)?;
        }
        write!(f, ": {}", self.message)
    }
}

impl std::error::Error for ConfigError {}

/// Any error of the library.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// Bad configuration (exit code 2).
    #[error("configuration error: {0}")]
    Config(#[from] ConfigError),
    /// Bad input data (exit code 1).
    #[error("data error: {0}")]
    Data(#[from] DataError),
    /// A file could not be read or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// Bad command-line usage detected by the library (exit code 2).
    #[error("usage error: {0}")]
    Usage(String),
    /// Stopped by a signal after saving what can be resumed (exit code 128 + the signal).
    #[error("interrupted by {signal}: {what}")]
    Interrupted {
        /// The signal.
        signal: crate::interrupt::Signal,
        /// What was saved and how to go on.
        what: String,
    },
    /// Anything else (a failed stage, an internal invariant).
    #[error("{0}")]
    Other(String),
}

impl Error {
    /// Exit code of the binary for this error.
    pub fn exit_code(&self) -> i32 {
        match self {
            Error::Config(_) | Error::Usage(_) => 2,
            Error::Interrupted { signal, .. } => signal.exit_code(),
            _ => 1,
        }
    }

    /// Wraps an I/O error with the path it concerns.
    pub fn io(path: impl AsRef<Path>, source: std::io::Error) -> Self {
        Error::Io { path: path.as_ref().to_path_buf(), source }
    }
}

/// Result with the library's error.
pub type Result<T, E = Error> = std::result::Result<T, E>;
