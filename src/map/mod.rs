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
