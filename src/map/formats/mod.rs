//! Map file formats: ASCII `.txt`, MovingAI `.map`, ROS map_server `.yaml` (+ PGM or PNG).
//!
//! [`load_map`] chooses the format by the file's extension (case-insensitive) and then checks
//! the content strictly. Every malformed file gives a [`MapError`] naming the file and, where
//! it can, the 1-based line and column, e.g.
//! `paper.txt:3:17: unexpected character 'x' (expected '.', '#' or '@')`. Nothing panics on bad
//! input.
//!
//! # ASCII `.txt`
//! One text line per grid row, the first line being the **top** of the map. `#` and `@` are
//! walls ([`Cell::Occupied`](super::Cell::Occupied)), `.` is free. Every row must have the same
//! length; any other character (spaces and tabs included) is an error. LF or CR LF line ends are
//! accepted, as are trailing empty lines; an empty file is an error. The resolution and origin
//! come from [`LoadOptions`].
//!
//! # MovingAI `.map`
//! The header `type octile`, `height H`, `width W` (these two in either order), `map`, then `H`
//! rows of `W` characters, top row first. `.`, `G` and `S` are passable (free); `@`, `O`, `T`
//! and `W` are blocked (occupied). Trailing empty lines are accepted. The resolution and origin
//! come from [`LoadOptions`].
//!
//! # ROS map_server `.yaml`
//! A YAML mapping read by the `marked-yaml` crate (YAML 1.2 through yaml-rust2; every node keeps
//! its line and column, duplicate keys are errors, anchors and tags are refused). Values are
//! scalars or lists of scalars (`[x, y, yaw]` or a block list); numbers must be unquoted. Keys:
//!
//! | key | meaning | default |
//! |---|---|---|
//! | `image` | image path, relative to the yaml's folder (a `./` prefix is fine) or absolute | required |
//! | `resolution` | metres per pixel, > 0 | required |
//! | `origin` | `[x, y, yaw]`: world position of the **lower-left** pixel corner; yaw must be 0 | required |
//! | `negate` | `0` or `1` | `0` |
//! | `occupied_thresh` | in `[0, 1]` | `0.65` |
//! | `free_thresh` | in `[0, 1]`, below `occupied_thresh` | `0.196` |
//! | `mode` | `trinary`, `scale` or `raw` | `trinary` |
//!
//! Unknown or duplicated keys, a non-zero yaw (rotated maps are not supported), and
//! non-finite or out-of-range numbers are errors. [`LoadOptions`] are ignored: the yaml sets
//! the geometry.
//!
//! The image is recognised by its content: PGM `P5` (binary) or `P2` (plain text) with
//! `maxval` in `1..=255` (16-bit PGMs are rejected; `#` comments may appear anywhere in the
//! header) and exactly `width * height` pixels, or PNG (grey, grey + alpha, RGB or RGBA, 8 or
//! 16 bits, converted to 8-bit luma by the `image` crate; **the alpha channel is ignored**,
//! which gives map_server's classification for every mode since a partly transparent pixel
//! between the thresholds is unknown either way; map_server averages R, G and B where luma
//! weights them, so the two differ only on coloured pixels). Image row 0 is the top of the map.
//!
//! Each pixel value `v` (with `maxval` = 255 for PNG) is classified as map_server does:
//! - `trinary` and `scale`: `p = (maxval - v) / maxval`, or `p = v / maxval` with `negate: 1`;
//!   `p > occupied_thresh` is occupied, `p < free_thresh` is free, anything else is unknown
//!   (map_server's `scale` mode gives intermediate occupancy values there, which a
//!   three-state grid cannot hold).
//! - `raw`: the value itself is the occupancy in percent (`maxval - v` with `negate: 1`, as
//!   map_server does): `occupied_thresh * 100 <= v <= 100` is occupied,
//!   `v <= free_thresh * 100` is free, anything else (including 255, map_server's -1) is
//!   unknown.
//!
//! An image that is missing or malformed is a [`MapError::Image`] naming the yaml and the line
//! of its `image` key, around the image's own error (which names the image).

mod ascii;
pub use ascii::to_text as to_ascii;
mod movingai;
mod raster;
mod ros;
mod text;

use std::path::Path;

use super::{MapError, OccupancyGrid};

/// The default cell budget: maps of more cells are refused before anything of their size is
/// allocated (64 Mi cells: 64 MiB for the grid, about 1.5 GiB for a plan of one goal).
pub const DEFAULT_MAX_CELLS: u64 = 64 * 1024 * 1024;

/// Options for loading a map: geometry for formats that carry none, and the cell budget.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoadOptions {
    /// Metres per cell for `.txt` and `.map` files (a ROS yaml sets its own).
    pub resolution: f64,
    /// World position of the lower-left corner for `.txt` and `.map` files.
    pub origin: [f64; 2],
    /// The most cells a map may have, for every format ([`MapError::TooLarge`] otherwise). The
    /// size is checked from the header (MovingAI, PGM, PNG) or from the first row's width and
    /// the number of rows (ASCII) before the cells are allocated.
    pub max_cells: u64,
}

impl Default for LoadOptions {
    fn default() -> Self {
        Self {
            resolution: 1.0,
            origin: [0.0, 0.0],
            max_cells: DEFAULT_MAX_CELLS,
        }
    }
}

/// [`MapError::TooLarge`] unless `width * height <= limit`.
fn check_budget(
    path: &Path,
    line: usize,
    column: usize,
    width: u64,
    height: u64,
    limit: u64,
) -> Result<(), MapError> {
    match width.checked_mul(height) {
        Some(n) if n <= limit => Ok(()),
        _ => Err(MapError::TooLarge {
            path: path.to_path_buf(),
            line,
            column,
            width,
            height,
            limit,
        }),
    }
}

/// Loads a map, choosing the format by extension and checking it by content.
///
/// `.txt` is ASCII art, `.map` is MovingAI, `.yaml` (or `.yml`) is ROS map_server; see the
/// [module documentation](self) for the exact rules. Any other extension is
/// [`MapError::UnknownFormat`]; a file that cannot be read is [`MapError::Io`].
pub fn load_map(path: &Path, opts: &LoadOptions) -> Result<OccupancyGrid, MapError> {
    // The extension is checked before the file is read.
    format_of(path)?;
    parse_map_bytes(path, &read_bytes(path, opts.max_cells)?, opts)
}

/// The text formats, by extension.
enum Format {
    Ascii,
    MovingAi,
    Ros,
}

/// The format that `path`'s extension (case-insensitive) names.
fn format_of(path: &Path) -> Result<Format, MapError> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase());
    match ext.as_deref() {
        Some("txt") => Ok(Format::Ascii),
        Some("map") => Ok(Format::MovingAi),
        Some("yaml") | Some("yml") => Ok(Format::Ros),
        _ => Err(MapError::UnknownFormat {
            path: path.to_path_buf(),
        }),
    }
}

/// Parses the content of a map file that is already in memory, `bytes` standing for the file
/// at `path`: the format is chosen by `path`'s extension as in [`load_map`]. A ROS yaml's image
/// is still read from disk, relative to `path`. For fuzzing and tests.
pub fn parse_map_bytes(
    path: &Path,
    bytes: &[u8],
    opts: &LoadOptions,
) -> Result<OccupancyGrid, MapError> {
    let format = format_of(path)?;
    let text = text::utf8(path, bytes.to_vec())?;
    match format {
        Format::Ascii => ascii::parse(&text, path, opts),
        Format::MovingAi => movingai::parse(&text, path, opts),
        Format::Ros => ros::parse(&text, path, opts.max_cells),
    }
}

/// Decodes a ROS map image (PGM `P5`/`P2` or PNG, by content) that `path` names, and returns
/// its width and height in pixels. For fuzzing and tests.
pub fn decode_image(path: &Path, bytes: &[u8], max_cells: u64) -> Result<(usize, usize), MapError> {
    let g = raster::decode(path, bytes, max_cells)?;
    Ok((g.width, g.height))
}

/// Parses ASCII map text (`#`/`@` walls, `.` free, first line on top) that did not come from
/// a file of its own (the embedded paper map); `path` names it in errors.
pub fn parse_ascii(text: &str, path: &Path, opts: &LoadOptions) -> Result<OccupancyGrid, MapError> {
    ascii::parse(text, path, opts)
}

/// Bytes a map file of at most `max_cells` cells can need in any format (an ASCII `P2` PGM
/// writes up to 4 characters a cell; text maps one a cell plus line ends), plus a margin for
/// headers: larger files are refused before they are read.
pub fn max_file_bytes(max_cells: u64) -> u64 {
    max_cells.saturating_mul(4).saturating_add(1 << 20)
}

/// Reads a whole file, mapping failures to [`MapError::Io`] with the path; a file larger than
/// [`max_file_bytes`] of the cell budget is refused unread ([`MapError::FileTooLarge`]).
fn read_bytes(path: &Path, max_cells: u64) -> Result<Vec<u8>, MapError> {
    let io = |source| MapError::Io {
        path: path.to_path_buf(),
        source,
    };
    let len = std::fs::metadata(path).map_err(io)?.len();
    let limit = max_file_bytes(max_cells);
    if len > limit {
        return Err(MapError::FileTooLarge {
            path: path.to_path_buf(),
            bytes: len,
            limit,
        });
    }
    std::fs::read(path).map_err(io)
}

/// A parse error at a 1-based line and column.
fn parse_err(path: &Path, line: usize, column: usize, message: impl Into<String>) -> MapError {
    MapError::Parse {
        path: path.to_path_buf(),
        line,
        column,
        message: message.into(),
    }
}

/// A content error not tied to a line.
fn invalid(path: &Path, message: impl Into<String>) -> MapError {
    MapError::Invalid {
        path: path.to_path_buf(),
        message: message.into(),
    }
}

/// Builds the grid from top-first cells, naming the file if the grid refuses them.
fn build_grid(
    path: &Path,
    width: usize,
    height: usize,
    resolution: f64,
    origin: [f64; 2],
    top_first: Vec<super::Cell>,
) -> Result<OccupancyGrid, MapError> {
    OccupancyGrid::from_top_rows(width, height, resolution, origin, top_first).map_err(
        |e| match e {
            MapError::BadParameter(m) => invalid(path, m),
            other => other,
        },
    )
}

/// `'c'` with control characters escaped, for messages.
fn quote_char(c: char) -> String {
    format!("'{}'", c.escape_debug())
}
