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
    /// A map file is larger than any map within the cell budget can need (refused unread).
    #[error("{path}: the file has {bytes} bytes, more than the {limit} a map within the cell budget can need (raise the budget with --max-cells or map.max_cells)", path = .path.display())]
    FileTooLarge {
        /// The file.
        path: PathBuf,
        /// Its size.
        bytes: u64,
        /// The most a map within the budget can need.
        limit: u64,
    },
    /// The file declares (or holds) a map of more cells than the cell budget allows; nothing
    /// of that size was allocated.
    #[error("{}: map of {width} x {height} cells exceeds the cell budget of {limit} cells (raise it with --max-cells or the scenario key map.max_cells)", at(path, *line, *column))]
    TooLarge {
        /// The file.
        path: PathBuf,
        /// 1-based line of the size in a text header (0 when not tied to a line).
        line: usize,
        /// 1-based column (0 when not tied to a column).
        column: usize,
        /// Columns the file claims.
        width: u64,
        /// Rows the file claims (for an ASCII map: its number of lines).
        height: u64,
        /// The budget, in cells.
        limit: u64,
    },
    /// `width * height` does not fit in `usize` (a grid built in code).
    #[error("grid of {width} x {height} cells is too large: width x height overflows")]
    SizeOverflow {
        /// Columns.
        width: usize,
        /// Rows.
        height: usize,
    },
    /// The image that a ROS yaml names could not be read or decoded; `source` names the image.
    #[error("{}: image: {source}", at(yaml, *line, *column))]
    Image {
        /// The yaml file.
        yaml: PathBuf,
        /// 1-based line of its `image` key.
        line: usize,
        /// 1-based column of the value.
        column: usize,
        /// What went wrong with the image (an [`MapError::Io`], a parse error, ...).
        source: Box<MapError>,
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

/// `path`, `path:line` or `path:line:column`, as far as they are known (0 = unknown).
fn at(path: &std::path::Path, line: usize, column: usize) -> String {
    match (line, column) {
        (0, _) => path.display().to_string(),
        (l, 0) => format!("{}:{l}", path.display()),
        (l, c) => format!("{}:{l}:{c}", path.display()),
    }
}
