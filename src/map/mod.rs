//! Occupancy grids: the grid type, file formats, clearance field and inflation.

pub mod anyangle;
mod error;
pub mod formats;
mod grid;
pub mod inflate;
pub mod ray;

pub use error::MapError;
pub use formats::{load_map, LoadOptions};
pub use grid::{Cell, CellCounts, CellIndex, OccupancyGrid};
pub use inflate::{ClearanceField, InflatedMap};
pub use ray::Ray;

/// The offsets `(column, row)` of a cell's 8 neighbours: the 4 sides (east, west, north,
/// south), then the 4 corners.
pub const OFFSETS8: [(i64, i64); 8] = [
    (1, 0),
    (-1, 0),
    (0, 1),
    (0, -1),
    (1, 1),
    (1, -1),
    (-1, 1),
    (-1, -1),
];
