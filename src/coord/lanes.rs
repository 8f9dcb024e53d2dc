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

/// How far a moved point stays inside its cell's edge, metres.
pub const LANE_INSET: f64 = 0.005;

/// What conflicts give up of the margin between discs, so that lanes exactly `d_ij` apart in
/// the building are lanes in the plan, metres.
pub const LANE_SLACK: f64 = 0.02;

/// The walls standing points are moved toward.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lanes {
    /// The clearance a robot centre keeps from every wall: the largest radius plus the
    /// inflation margin, metres.
    pub clearance: f64,
    /// Unknown cells count as free (else they are walls).
    pub unknown_is_free: bool,
}

/// Exact distances from points and segments to the walls' squares, within reach.
struct Walls<'a> {
    grid: &'a OccupancyGrid,
    blocked: Vec<bool>,
    /// Cells around a point searched: beyond them every wall is farther than the clearance.
    reach: i64,
}

impl<'a> Walls<'a> {
    fn new(grid: &'a OccupancyGrid, lanes: Lanes) -> Self {
        Self {
            grid,
            blocked: grid.blocked_mask(lanes.unknown_is_free),
            reach: (lanes.clearance / grid.resolution()).ceil() as i64 + 1,
        }
    }

    /// Whether cell `(c, r)` is a wall; beyond the map's edge everything is.
    fn wall(&self, c: i64, r: i64) -> bool {
        let (w, h) = (self.grid.width() as i64, self.grid.height() as i64);
        c < 0 || r < 0 || c >= w || r >= h || self.blocked[(r * w + c) as usize]
    }

    /// The square of cell `(c, r)`: lower-left and upper-right corners, world metres.
    fn square(&self, c: i64, r: i64) -> ([f64; 2], [f64; 2]) {
        let (o, s) = (self.grid.origin(), self.grid.resolution());
        let lo = [o[0] + c as f64 * s, o[1] + r as f64 * s];
        (lo, [lo[0] + s, lo[1] + s])
    }

    /// The cell coordinates holding `p` (possibly off the map).
    fn cell(&self, p: [f64; 2]) -> (i64, i64) {
        let (o, s) = (self.grid.origin(), self.grid.resolution());
        (
            ((p[0] - o[0]) / s).floor() as i64,
            ((p[1] - o[1]) / s).floor() as i64,
        )
    }

    /// The distance from segment `a b` to the nearest wall within reach (`f64::INFINITY` when
    /// none is): a point is a segment with `a == b`.
    fn clearance(&self, a: [f64; 2], b: [f64; 2]) -> f64 {
        let (ca, cb) = (self.cell(a), self.cell(b));
        let mut best = f64::INFINITY;
        for r in ca.1.min(cb.1) - self.reach..=ca.1.max(cb.1) + self.reach {
            for c in ca.0.min(cb.0) - self.reach..=ca.0.max(cb.0) + self.reach {
                if self.wall(c, r) {
                    let (lo, hi) = self.square(c, r);
                    best = best.min(segment_box(a, b, lo, hi));
                }
            }
        }
        best
    }
}

/// Distance from point `p` to the box `[lo, hi]`.
fn point_box(p: [f64; 2], lo: [f64; 2], hi: [f64; 2]) -> f64 {
    let dx = (lo[0] - p[0]).max(p[0] - hi[0]).max(0.0);
    let dy = (lo[1] - p[1]).max(p[1] - hi[1]).max(0.0);
    dx.hypot(dy)
}

/// Distance from point `p` to segment `a b`.
fn point_segment(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let (ux, uy) = (b[0] - a[0], b[1] - a[1]);
    let len2 = ux * ux + uy * uy;
    let t = if len2 > 0.0 {
        (((p[0] - a[0]) * ux + (p[1] - a[1]) * uy) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (a[0] + t * ux - p[0]).hypot(a[1] + t * uy - p[1])
}

/// Whether segment `a b` meets the box `[lo, hi]` (Liang and Barsky's clipping).
fn segment_meets_box(a: [f64; 2], b: [f64; 2], lo: [f64; 2], hi: [f64; 2]) -> bool {
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for axis in 0..2 {
        let d = b[axis] - a[axis];
        if d == 0.0 {
            if a[axis] < lo[axis] || a[axis] > hi[axis] {
                return false;
            }
            continue;
        }
        let (mut ta, mut tb) = ((lo[axis] - a[axis]) / d, (hi[axis] - a[axis]) / d);
        if ta > tb {
            std::mem::swap(&mut ta, &mut tb);
        }
        t0 = t0.max(ta);
        t1 = t1.min(tb);
        if t0 > t1 {
            return false;
        }
    }
    true
}

/// Distance from segment `a b` to the box `[lo, hi]`: zero where they meet, else the least of
/// the segment's ends to the box and the box's corners to the segment (two disjoint convex
/// polygons are closest at a vertex of one of them).
pub(crate) fn segment_box(a: [f64; 2], b: [f64; 2], lo: [f64; 2], hi: [f64; 2]) -> f64 {
    if segment_meets_box(a, b, lo, hi) {
        return 0.0;
    }
    let corners = [lo, [hi[0], lo[1]], hi, [lo[0], hi[1]]];
    corners
        .iter()
        .map(|&q| point_segment(q, a, b))
        .fold(point_box(a, lo, hi).min(point_box(b, lo, hi)), f64::min)
}

/// Moves the standing points of `g` (one cell a block) beside inadmissible cells toward them,
/// as the module says; `anchored` marks the vertices whose points are goals or starts.
pub(super) fn spread(
    g: &mut CoordGraph,
    grid: &OccupancyGrid,
    admissible: &[bool],
    anchored: &[bool],
    lanes: Lanes,
) {
    let walls = Walls::new(grid, lanes);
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The distance from a segment to a box, against dense sampling of the segment.
    #[test]
    fn segment_box_agrees_with_sampling() {
        let mut seed = 12345u64;
        let mut rnd = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((seed >> 11) as f64 / (1u64 << 53) as f64) * 6.0 - 3.0
        };
        for _ in 0..2000 {
            let a = [rnd(), rnd()];
            let b = [rnd(), rnd()];
            let lo = [-0.5, -0.5];
            let hi = [0.5, 0.5];
            let exact = segment_box(a, b, lo, hi);
            let sampled = (0..=4000)
                .map(|k| {
                    let t = k as f64 / 4000.0;
                    point_box([a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])], lo, hi)
                })
                .fold(f64::INFINITY, f64::min);
            let len = (b[0] - a[0]).hypot(b[1] - a[1]);
            assert!(exact <= sampled + 1e-12, "{a:?} {b:?}: {exact} > {sampled}");
            assert!(
                sampled - exact <= len / 4000.0 + 1e-12,
                "{a:?} {b:?}: {exact} vs {sampled}"
            );
        }
    }
}
