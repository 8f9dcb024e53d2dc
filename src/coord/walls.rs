//! Exact distances from points and segments to the walls' squares of a grid: what the lanes
//! ([`super::lanes`]) and the straight drives past stops ([`super::shortcut`]) test a standing
//! point or a segment against.

use crate::map::OccupancyGrid;

/// The walls a robot centre keeps clear of, and by how much.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WallClearance {
    /// The clearance a robot centre keeps from every wall: the largest radius plus the
    /// inflation margin, metres.
    pub clearance: f64,
    /// Unknown cells count as free (else they are walls).
    pub unknown_is_free: bool,
}

/// Exact distances from points and segments to the walls' squares, within reach.
pub(crate) struct Walls<'a> {
    grid: &'a OccupancyGrid,
    unknown_is_free: bool,
    /// Cells around a point searched: beyond them every wall is farther than the clearance.
    reach: i64,
}

impl<'a> Walls<'a> {
    /// The walls of `grid` (its unknown cells too unless `unknown_is_free`), searched as far as
    /// `clearance` metres.
    pub(crate) fn new(grid: &'a OccupancyGrid, clearance: f64, unknown_is_free: bool) -> Self {
        Self {
            grid,
            unknown_is_free,
            reach: (clearance / grid.resolution()).ceil() as i64 + 1,
        }
    }

    /// Whether cell `(c, r)` is a wall; beyond the map's edge everything is.
    fn wall(&self, c: i64, r: i64) -> bool {
        let (w, h) = (self.grid.width() as i64, self.grid.height() as i64);
        if c < 0 || r < 0 || c >= w || r >= h {
            return true;
        }
        match self.grid.get(crate::map::CellIndex {
            col: c as usize,
            row: r as usize,
        }) {
            crate::map::Cell::Free => false,
            crate::map::Cell::Occupied => true,
            crate::map::Cell::Unknown => !self.unknown_is_free,
        }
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
    pub(crate) fn clearance(&self, a: [f64; 2], b: [f64; 2]) -> f64 {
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
pub(crate) fn point_segment(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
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
