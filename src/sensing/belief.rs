//! The team's belief about the building: a log-odds occupancy grid on the planning grid,
//! updated from lidar scans as OctoMap does (Hornung et al., Autonomous Robots 2013):
//!
//! - each beam's cells from the lidar to its measured endpoint are free, its endpoint cell
//!   occupied when the beam hit a wall; a beam that returned nothing frees its cells up to the
//!   range and marks nothing occupied; a beam stopped by another robot frees its cells up to the
//!   robot and marks nothing (robots are not mapped as walls);
//! - a cell crossed by several beams of one scan is updated once, occupied winning over free
//!   (OctoMap's `computeUpdate`: the free set minus the occupied set);
//! - an update adds `hit` or `miss` to the cell's log-odds, clamped to `[min, max]`.
//!
//! A cell never updated (nor given by a prior) is unknown. The cells of each beam come with the
//! scan ([`Scan::free`], [`Scan::hits`]): the lidar lists them in the traversal that found its
//! ranges, so mapping costs a look-up a cell, not a second traversal.

use super::lidar::Scan;
use crate::map::{Cell, OccupancyGrid};
pub use crate::scenario::LogOdds;

/// A log-odds occupancy grid with the geometry of a map.
#[derive(Debug, Clone)]
pub struct BeliefMap {
    geometry: OccupancyGrid,
    params: LogOdds,
    logodds: Vec<f32>,
    known: Vec<bool>,
    /// The last scan whose hits held a cell.
    occ_stamp: Vec<u32>,
    /// When a scan last updated each cell: milliseconds of its time plus one (0: never, a
    /// prior's cell); what [`BeliefMap::merge`] orders observations by.
    updated: Vec<u32>,
    scans: u32,
    /// The cells the last scan made known (a reused buffer).
    newly: Vec<usize>,
}

/// What one scan changed.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Update {
    /// Cells updated (each once).
    pub cells: usize,
    /// Of them, cells unknown before the scan.
    pub newly_known: usize,
}

impl BeliefMap {
    /// All unknown, on `grid`'s geometry (its cells are not read).
    pub fn unknown(grid: &OccupancyGrid, params: LogOdds) -> Self {
        let n = grid.len();
        let geometry = OccupancyGrid::new(
            grid.width(),
            grid.height(),
            grid.resolution(),
            grid.origin(),
            vec![Cell::Unknown; n],
        )
        .expect("the geometry of a valid grid");
        Self {
            geometry,
            params,
            logodds: vec![0.0; n],
            known: vec![false; n],
            occ_stamp: vec![0; n],
            updated: vec![0; n],
            scans: 0,
            newly: Vec::new(),
        }
    }

    /// A belief that starts from `prior` (a floor plan of the same geometry): its free and
    /// occupied cells are known at the clamps, its unknown cells unknown.
    pub fn from_prior(prior: &OccupancyGrid, params: LogOdds) -> Self {
        let mut b = Self::unknown(prior, params);
        for (i, c) in prior.cells().iter().enumerate() {
            match c {
                Cell::Free => {
                    b.logodds[i] = params.min;
                    b.known[i] = true;
                }
                Cell::Occupied => {
                    b.logodds[i] = params.max;
                    b.known[i] = true;
                }
                Cell::Unknown => {}
            }
        }
        b
    }

    /// The log-odds parameters.
    pub fn params(&self) -> LogOdds {
        self.params
    }

    /// A cell's log-odds (0 when unknown).
    pub fn logodds(&self, i: usize) -> f32 {
        self.logodds[i]
    }

    /// A cell as the team believes it: unknown until updated, then occupied when its log-odds
    /// is above 0 (probability 0.5), free otherwise.
    pub fn cell(&self, i: usize) -> Cell {
        if !self.known[i] {
            Cell::Unknown
        } else if self.logodds[i] > 0.0 {
            Cell::Occupied
        } else {
            Cell::Free
        }
    }

    /// Number of known cells.
    pub fn known_cells(&self) -> usize {
        self.known.iter().filter(|k| **k).count()
    }

    /// The belief as an occupancy grid (for planning, figures and the viewer).
    pub fn to_grid(&self) -> OccupancyGrid {
        let cells = (0..self.logodds.len()).map(|i| self.cell(i)).collect();
        OccupancyGrid::new(
            self.geometry.width(),
            self.geometry.height(),
            self.geometry.resolution(),
            self.geometry.origin(),
            cells,
        )
        .expect("the geometry of a valid grid")
    }

    /// Integrates one scan: its `hits` get `hit`, its `free` cells that are not hits `miss`
    /// (the lidar lists each cell once a scan, from the traversal that found its ranges:
    /// [`crate::sensing::Lidar::scan_into`]). The scan must come from a grid of this map's
    /// geometry.
    pub fn integrate(&mut self, scan: &Scan) -> Update {
        if self.scans == u32::MAX {
            self.occ_stamp.fill(0);
            self.scans = 0;
        }
        self.scans += 1;
        let stamp = self.scans;
        let when = scan_stamp(scan.time);
        let p = self.params;
        let mut up = Update::default();
        self.newly.clear();
        for &i in &scan.hits {
            let i = i as usize;
            self.occ_stamp[i] = stamp;
            if !self.known[i] {
                self.newly.push(i);
                self.known[i] = true;
            }
            self.logodds[i] = (self.logodds[i] + p.hit).min(p.max);
            self.updated[i] = when;
        }
        for &i in &scan.free {
            let i = i as usize;
            if self.occ_stamp[i] == stamp {
                continue;
            }
            if !self.known[i] {
                self.newly.push(i);
                self.known[i] = true;
            }
            self.logodds[i] = (self.logodds[i] + p.miss).max(p.min);
            self.updated[i] = when;
            up.cells += 1;
        }
        up.cells += scan.hits.len();
        up.newly_known = self.newly.len();
        up
    }

    /// The cells the last [`BeliefMap::integrate`] made known (unknown before it).
    pub fn newly_known(&self) -> &[usize] {
        &self.newly
    }

    /// Is the cell known (updated by a scan, or given by the prior)?
    pub fn is_known(&self, i: usize) -> bool {
        self.known[i]
    }

    /// Takes in `other`'s map (same geometry), cell by cell: where `other` holds a newer
    /// observation (a later scan), its log-odds replace this map's; at the same time the
    /// higher log-odds wins (occupied over free, as within a scan). A cell known to one map
    /// only is copied. The rule is a maximum under one order, so merging is commutative,
    /// associative and idempotent: robots that meet in any order, any number of times, end
    /// with the same map. Returns how many cells changed.
    pub fn merge(&mut self, other: &BeliefMap) -> usize {
        assert_eq!(self.logodds.len(), other.logodds.len(), "maps of one grid");
        let mut changed = 0;
        for i in 0..self.logodds.len() {
            if !other.known[i] {
                continue;
            }
            let newer = !self.known[i]
                || (other.updated[i], other.logodds[i]) > (self.updated[i], self.logodds[i]);
            if newer {
                self.known[i] = true;
                self.updated[i] = other.updated[i];
                self.logodds[i] = other.logodds[i];
                changed += 1;
            }
        }
        changed
    }
}

/// A scan's time as a merge stamp: milliseconds plus one (saturating at `u32::MAX`, 49 days).
fn scan_stamp(time: f64) -> u32 {
    (time.max(0.0) * 1e3).round().min(f64::from(u32::MAX - 1)) as u32 + 1
}
