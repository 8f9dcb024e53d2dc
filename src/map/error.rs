use std::path::PathBuf;

/// Everything that can go wrong while reading or querying a map.
///
/// Every variant that comes from a file names the file and, where it can, the line and column.
#[derive(Debug, thiserror::Error)]
pub enum MapError {
    /// The file could not be read.
    #[error("{path}: cannot read: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// The file's content is malformed.
    #[error("{path}:{line}:{column}: {message}")]
    Parse {
        /// The file.
        path: PathBuf,
        /// 1-based line (0 when the problem is not tied to a line).
        line: usize,
        /// 1-based column (0 when the problem is not tied to a column).
        column: usize,
        /// What is wrong.
        message: String,
    },
    /// The file is well formed but its content is not acceptable (for example a non-zero yaw).
    #[error("{path}: {message}")]
    Invalid {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// The extension names no format this crate reads.
    #[error("{path}: unknown map format (expected .txt, .map or .yaml)")]
    UnknownFormat {
        /// The file.
        path: PathBuf,
    },
    /// A world point lies outside the map.
    #[error("point ({x:.3}, {y:.3}) m is off the map, which spans x {x0:.3}..{x1:.3} m and y {y0:.3}..{y1:.3} m")]
    OffMap {
        /// The point's x.
        x: f64,
        /// The point's y.
        y: f64,
        /// Map extent, lower x.
        x0: f64,
        /// Map extent, upper x.
        x1: f64,
        /// Map extent, lower y.
        y0: f64,
        /// Map extent, upper y.
        y1: f64,
    },
    /// A parameter given in code is out of range (resolution <= 0, non-finite origin, ...).
    #[error("{0}")]
    BadParameter(String),
}
