//! Map file formats: ASCII `.txt`, MovingAI `.map`, ROS map_server `.yaml` (+ PGM or PNG).
use std::path::Path;

use super::{MapError, OccupancyGrid};

/// Options for formats that do not carry their own geometry.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoadOptions {
    /// Metres per cell for `.txt` and `.map` files (a ROS yaml sets its own).
    pub resolution: f64,
    /// World position of the lower-left corner for `.txt` and `.map` files.
    pub origin: [f64; 2],
}

impl Default for LoadOptions {
    fn default() -> Self {
        Self { resolution: 1.0, origin: [0.0, 0.0] }
    }
}

/// Loads a map, choosing the format by extension and checking it by content.
pub fn load_map(path: &Path, opts: &LoadOptions) -> Result<OccupancyGrid, MapError> {
    let _ = (path, opts);
    todo!("formats helper")
}

/// Parses ASCII map text (`#`/`@` walls, `.` free, first line on top); `path` names it in errors.
pub fn parse_ascii(text: &str, path: &Path, opts: &LoadOptions) -> Result<OccupancyGrid, MapError> {
    let _ = (text, path, opts);
    todo!("formats helper")
}
