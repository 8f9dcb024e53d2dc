//! The building as it is now: the scenario's grid and inflation until the first change, then
//! the mission's own copy of them (the scenario stays an input).

use std::borrow::Cow;

use crate::map::{InflatedMap, OccupancyGrid};
use crate::scenario::{Floor, Scenario};

/// The building of one mission.
pub(crate) struct Building<'a> {
    scn: &'a Scenario,
    grid: Cow<'a, OccupancyGrid>,
    inflated: Cow<'a, InflatedMap>,
}

impl<'a> Building<'a> {
    /// The building the scenario gives.
    pub fn new(scn: &'a Scenario) -> Self {
        Self {
            scn,
            grid: Cow::Borrowed(&scn.grid),
            inflated: Cow::Borrowed(&scn.inflated),
        }
    }

    /// The occupancy grid now.
    pub fn grid(&self) -> &OccupancyGrid {
        &self.grid
    }

    /// The floor planning reads now.
    pub fn floor(&self) -> Floor<'_> {
        Floor {
            grid: &self.grid,
            inflated: &self.inflated,
            ..self.scn.floor()
        }
    }

    /// Blocks (or frees) the flat cells `cells`; returns the cells whose planning mask changed
    /// ([`crate::scenario::set_cells`]). The first change copies the scenario's grid and
    /// inflation.
    pub fn set_cells(&mut self, cells: &[usize], blocked: bool) -> Vec<usize> {
        let f = self.scn.floor();
        crate::scenario::set_cells(
            self.grid.to_mut(),
            self.inflated.to_mut(),
            f.unknown_is_free,
            f.inflate,
            cells,
            blocked,
        )
    }
}
