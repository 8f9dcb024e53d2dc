//! Lanes as wide as the building allows (`sim.coord_graph = "lanes"`, issue 21).
//!
//! With one map cell a block (cells of more than a quarter metre), the coordination graph's
//! standing points are cell centres. On 1 m cells the admissible centres of a 4 m corridor are
//! then two rows 1 m apart: one lane for 0.8 m discs that keep 0.4 m between them, although two
//! such discs fit side by side, 0.2 m from each wall and 0.4 m from each other.
//!
//! [`spread`] moves every standing point that lies beside an inadmissible cell off its centre,
//! toward that cell: as far as its exact clearance from the walls allows (radius plus inflation
//! margin, measured from the point to the nearest wall cell's square, not between centres), and
//! at most to [`LANE_INSET`] inside its own cell, so that the point still maps to its cell. The
//! two rows of that corridor then stand 1.005 m from their walls and 1.99 m apart.
//!
//! Two standing points conflict when they are closer than `r_i + r_j + margin - LANE_SLACK`
//! (`Coordination::plan` takes the slack off the margin). Without it the two lanes, 2.0 m apart
//! in the building, would hinge on where a float rounds: with it they are two lanes with a
//! centimetre to spare, and the discs at their points keep `margin - LANE_SLACK` (0.38 m by
//! default) between them.
//!
//! A moved point keeps every edge safe: the straight segment from it to each neighbour's point
//! keeps the clearance (or, beside a neighbour whose own point is closer to a wall, that point's
//! clearance). Where a segment does not, the point goes back to its centre. Goals and starts
//! (anchors) are never moved.

use crate::map::OccupancyGrid;

use super::graph::CoordGraph;
use super::walls::Walls;

/// How far a moved point stays inside its cell's edge, metres.
pub const LANE_INSET: f64 = 0.005;

/// What conflicts give up of the margin between discs, so that lanes exactly `d_ij` apart in
/// the building are lanes in the plan, metres.
pub const LANE_SLACK: f64 = 0.02;

/// The walls standing points are moved toward.
pub type Lanes = super::walls::WallClearance;

/// Moves the standing points of `g` (one cell a block) beside inadmissible cells toward them,
/// as the module says; `anchored` marks the vertices whose points are goals or starts.
pub(super) fn spread(
    g: &mut CoordGraph,
    grid: &OccupancyGrid,
    admissible: &[bool],
    anchored: &[bool],
    lanes: Lanes,
) {
    let walls = Walls::new(grid, lanes.clearance, lanes.unknown_is_free);
    let need = lanes.clearance;
    let (w, h) = (grid.width() as i64, grid.height() as i64);
    let adm =
        |c: i64, r: i64| c >= 0 && r >= 0 && c < w && r < h && admissible[(r * w + c) as usize];
    let reach = grid.resolution() / 2.0 - LANE_INSET;
    let n = g.len() as u32;
    let mut moved = vec![false; n as usize];
    for v in 0..n {
        if anchored[v as usize] {
            continue;
        }
        let cell = grid.cell_of(g.fine_cell(v));
        let (c, r) = (cell.col as i64, cell.row as i64);
        // Toward the one inadmissible side of each axis (none when both sides or neither are).
        let toward = |lo_open: bool, hi_open: bool| match (lo_open, hi_open) {
            (true, false) => 1.0,
            (false, true) => -1.0,
            _ => 0.0,
        };
        let s = [
            toward(adm(c - 1, r), adm(c + 1, r)) * reach,
            toward(adm(c, r - 1), adm(c, r + 1)) * reach,
        ];
        if s == [0.0, 0.0] {
            continue;
        }
        let p0 = g.point(v);
        let at = |t: f64| [p0[0] + t * s[0], p0[1] + t * s[1]];
        let ok = |t: f64| {
            let p = at(t);
            walls.clearance(p, p) >= need
        };
        if !ok(0.0) {
            continue;
        }
        let t = if ok(1.0) {
            1.0
        } else {
            // The farthest move that keeps the clearance, to a thousandth of the way.
            let (mut lo, mut hi) = (0.0, 1.0);
            for _ in 0..10 {
                let mid = 0.5 * (lo + hi);
                if ok(mid) {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            lo
        };
        if t > 0.0 {
            g.set_point(v, at(t));
            moved[v as usize] = true;
        }
    }
    // Every edge from a moved point keeps the clearance, else the point goes back. Each pass
    // only moves points back, so this ends.
    loop {
        let mut back = false;
        for v in 0..n {
            if !moved[v as usize] {
                continue;
            }
            let p = g.point(v);
            let unsafe_edge = g.neighbors(v).any(|u| {
                let q = g.point(u);
                walls.clearance(p, q) < need.min(walls.clearance(q, q)) - 1e-9
            });
            if unsafe_edge {
                let centre = grid.cell_center(grid.cell_of(g.fine_cell(v)));
                g.set_point(v, centre);
                moved[v as usize] = false;
                back = true;
            }
        }
        if !back {
            break;
        }
    }
}
