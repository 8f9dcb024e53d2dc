//! Rays on an occupancy grid: the cells a ray crosses ([`Ray`], Amanatides & Woo 1987, in
//! floats), what a look around from a point sees ([`look_around`]), and line of sight between
//! two points ([`line_of_sight`]). The lidar (`crate::sensing`) has its own fixed-point
//! traversal for its hot loop and is tested against [`Ray`].

use super::{Cell, OccupancyGrid};

/// The cells a ray crosses, in order, each with the distance (metres) at which the ray leaves
/// it: a grid traversal that never skips a cell (at an exact corner it steps in x first). In
/// floats, one cell at a time: the plain reference the lidar's own fixed-point traversal is
/// tested against (`tests/sensing.rs`), and a traversal for callers outside the hot loop.
#[derive(Debug, Clone)]
pub struct Ray {
    col: i64,
    row: i64,
    step: (i64, i64),
    /// Distance (in cells) to the next vertical and horizontal grid line.
    t_max: (f64, f64),
    t_delta: (f64, f64),
    res: f64,
    started: bool,
}

impl Ray {
    /// A ray from world point `o` along the unit vector `d` on `grid`'s lattice.
    pub fn new(grid: &OccupancyGrid, o: [f64; 2], d: [f64; 2]) -> Self {
        let res = grid.resolution();
        let [x0, y0] = grid.origin();
        let fx = (o[0] - x0) / res;
        let fy = (o[1] - y0) / res;
        let (col, row) = (fx.floor() as i64, fy.floor() as i64);
        let axis = |f: f64, c: i64, d: f64| -> (i64, f64, f64) {
            if d > 0.0 {
                (1, ((c + 1) as f64 - f) / d, 1.0 / d)
            } else if d < 0.0 {
                (-1, (f - c as f64) / -d, -1.0 / d)
            } else {
                (0, f64::INFINITY, f64::INFINITY)
            }
        };
        let (sx, tx, dx) = axis(fx, col, d[0]);
        let (sy, ty, dy) = axis(fy, row, d[1]);
        Self {
            col,
            row,
            step: (sx, sy),
            t_max: (tx, ty),
            t_delta: (dx, dy),
            res,
            started: false,
        }
    }
}

impl Iterator for Ray {
    /// (column, row, distance in metres where the ray leaves the cell). Cells off the grid are
    /// yielded too (their column or row is negative or past the edge): the caller stops there.
    type Item = (i64, i64, f64);

    fn next(&mut self) -> Option<Self::Item> {
        if !self.started {
            self.started = true;
        } else if self.t_max.0 <= self.t_max.1 {
            self.col += self.step.0;
            self.t_max.0 += self.t_delta.0;
        } else {
            self.row += self.step.1;
            self.t_max.1 += self.t_delta.1;
        }
        let exit = self.t_max.0.min(self.t_max.1) * self.res;
        Some((self.col, self.row, exit))
    }
}

/// Is the cell a wall to a ray (the colliders' rule: occupied, and unknown unless
/// `unknown_is_free`)?
#[inline]
pub fn blocks(c: Cell, unknown_is_free: bool) -> bool {
    match c {
        Cell::Free => false,
        Cell::Occupied => true,
        Cell::Unknown => !unknown_is_free,
    }
}

/// What a look around from `o` sees, noise-free: `beams` rays spread evenly over the full circle,
/// each up to `range` metres or its first blocked cell. Every cell a ray crosses before it is
/// set free in `known`, the blocked cell it stops at occupied (other entries are left as they
/// are). Used for what a team knows where it stands at the start (`[knowledge]`).
pub fn look_around(
    grid: &OccupancyGrid,
    unknown_is_free: bool,
    o: [f64; 2],
    range: f64,
    beams: usize,
    known: &mut [Cell],
) {
    let (w, h) = (grid.width() as i64, grid.height() as i64);
    for b in 0..beams.max(1) {
        let a = std::f64::consts::TAU * b as f64 / beams.max(1) as f64;
        let mut entry = 0.0;
        for (col, row, exit) in Ray::new(grid, o, [a.cos(), a.sin()]) {
            if col < 0 || row < 0 || col >= w || row >= h || entry > range {
                break;
            }
            let i = row as usize * grid.width() + col as usize;
            if blocks(grid.cells()[i], unknown_is_free) {
                known[i] = Cell::Occupied;
                break;
            }
            known[i] = Cell::Free;
            entry = exit;
        }
    }
}

/// Whether the segment from `a` to `b` crosses no blocked cell (the cells of both ends
/// included; off the grid is blocked).
pub fn line_of_sight(
    grid: &OccupancyGrid,
    unknown_is_free: bool,
    a: [f64; 2],
    b: [f64; 2],
) -> bool {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let len = (dx * dx + dy * dy).sqrt();
    let d = if len > 0.0 {
        [dx / len, dy / len]
    } else {
        [1.0, 0.0]
    };
    let (w, h) = (grid.width() as i64, grid.height() as i64);
    let mut entry = 0.0;
    for (col, row, exit) in Ray::new(grid, a, d) {
        if col < 0 || row < 0 || col >= w || row >= h {
            return false;
        }
        if blocks(
            grid.cells()[row as usize * grid.width() + col as usize],
            unknown_is_free,
        ) {
            return false;
        }
        if entry >= len || exit >= len {
            return true;
        }
        entry = exit;
    }
    true
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// A grid of ASCII rows, top row first (`#` occupied, anything else free), 1 m cells.
    pub(crate) fn grid(rows: &[&str]) -> OccupancyGrid {
        let top: Vec<Cell> = rows
            .iter()
            .flat_map(|r| {
                r.chars()
                    .map(|c| if c == '#' { Cell::Occupied } else { Cell::Free })
            })
            .collect();
        OccupancyGrid::from_top_rows(rows[0].len(), rows.len(), 1.0, [0.0, 0.0], top).unwrap()
    }

    #[test]
    fn a_wall_breaks_the_line_of_sight_and_an_open_floor_does_not() {
        let g = grid(&["....", ".#..", "...."]);
        assert!(line_of_sight(&g, false, [0.5, 0.5], [3.5, 0.5]));
        assert!(!line_of_sight(&g, false, [0.5, 1.5], [3.5, 1.5]));
        assert!(line_of_sight(&g, false, [2.5, 2.5], [2.5, 2.5]));
    }

    #[test]
    fn a_look_around_stops_at_the_first_wall() {
        let g = grid(&[".....", "..#..", "....."]);
        let mut known = vec![Cell::Unknown; g.len()];
        look_around(&g, false, [0.5, 1.5], 10.0, 360, &mut known);
        let at = |c: usize, r: usize| known[r * 5 + c];
        assert_eq!(at(1, 1), Cell::Free);
        assert_eq!(at(2, 1), Cell::Occupied);
        assert_eq!(
            at(3, 1),
            Cell::Unknown,
            "behind the wall on the row of the eye"
        );
    }
}
