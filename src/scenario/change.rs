//! Changing a building's map during a mission (a collapse blocks cells, a clear frees them).

use super::{planning_mask, Scenario};
use crate::map::{Cell, InflatedMap, OccupancyGrid};

impl Scenario {
    /// [`set_cells`] on this scenario's grid and inflation.
    ///
    /// # Panics
    /// When a cell is off the grid.
    pub fn set_cells(&mut self, cells: &[usize], blocked: bool) -> Vec<usize> {
        set_cells(
            &mut self.grid,
            &mut self.inflated,
            self.unknown_is_free,
            self.planner.inflate,
            cells,
            blocked,
        )
    }
}

/// Sets the flat cells `cells` of `grid` to blocked (`blocked = true`, [`Cell::Occupied`]) or
/// free ([`Cell::Free`]), updates `inflated`, and returns the flat cells whose planning-mask
/// state ([`planning_mask`] with `unknown_is_free` and `inflate`) changed, sorted.
///
/// The inflation is recomputed whole (the exact distance transform is linear: with the mask
/// comparison about 2 ms on 256 x 256 and 40 ms on 1024 x 1024 cells, small next to the
/// re-solve of the goals; see `BENCHMARKS.md`), so the mask is exactly that of a scenario
/// loaded with the changed map.
///
/// # Panics
/// When a cell is off the grid.
pub fn set_cells(
    grid: &mut OccupancyGrid,
    inflated: &mut InflatedMap,
    unknown_is_free: bool,
    inflate: bool,
    cells: &[usize],
    blocked: bool,
) -> Vec<usize> {
    let n = grid.len();
    let before = planning_mask(grid, inflated, unknown_is_free, inflate);
    let value = if blocked { Cell::Occupied } else { Cell::Free };
    let mut any = false;
    for &i in cells {
        assert!(i < n, "cell {i} is off the {n}-cell grid");
        let c = grid.cell_of(i);
        if grid.get(c) != value {
            grid.set(c, value);
            any = true;
        }
    }
    if !any {
        return Vec::new();
    }
    *inflated = InflatedMap::new(grid, inflated.radius, inflated.margin, unknown_is_free);
    let after = planning_mask(grid, inflated, unknown_is_free, inflate);
    (0..n).filter(|&i| before[i] != after[i]).collect()
}
