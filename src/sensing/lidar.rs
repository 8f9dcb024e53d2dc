//! A 2D lidar on the true building: rays traversed cell by cell through the occupancy grid
//! (Amanatides & Woo, 1987), the other robots' discs tested exactly.
//!
//! The grid traversal visits each cell a ray crosses once, so a ray costs a few nanoseconds a
//! cell (`rescue-sim bench sensing`); a parry ray cast against Rapier's merged wall rectangles
//! would find the same walls through a broad phase, at several times the cost a ray. Outside the
//! grid is wall, as the simulated world closes the map with four walls.

use rand::Rng;
use rand_distr::{Distribution, Normal};

use crate::map::{Cell, OccupancyGrid};
use crate::scenario::SensingConfig;

/// What a beam hit.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Return {
    /// Nothing within the lidar's range (the range reported is the largest).
    Nothing,
    /// A wall (a blocked cell, or the map's border).
    Wall,
    /// Another robot's disc (its index).
    Robot(usize),
}

/// The cells a ray crosses, in order, each with the distance (metres) at which the ray leaves
/// it: a grid traversal that never skips a cell (at an exact corner it steps in x first).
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

/// The flat index of (col, row), or `None` off the grid.
#[inline]
pub fn cell_index(grid: &OccupancyGrid, col: i64, row: i64) -> Option<usize> {
    let (w, h) = (grid.width() as i64, grid.height() as i64);
    (col >= 0 && row >= 0 && col < w && row < h).then(|| (row * w + col) as usize)
}

/// Is the cell a wall to a ray (the colliders' rule: occupied, and unknown unless
/// `unknown_is_free`)?
#[inline]
fn blocks(c: Cell, unknown_is_free: bool) -> bool {
    match c {
        Cell::Free => false,
        Cell::Occupied => true,
        Cell::Unknown => !unknown_is_free,
    }
}

/// Distance from `o` along the unit vector `d` to the first wall (a blocked cell or the map's
/// border) if it is within `max` metres. A ray that starts in a wall hits it at 0.
pub fn cast_walls(
    grid: &OccupancyGrid,
    unknown_is_free: bool,
    o: [f64; 2],
    d: [f64; 2],
    max: f64,
) -> Option<f64> {
    let cells = grid.cells();
    let mut entry = 0.0;
    for (col, row, exit) in Ray::new(grid, o, d) {
        if entry > max {
            return None;
        }
        match cell_index(grid, col, row) {
            None => return Some(entry),
            Some(i) if blocks(cells[i], unknown_is_free) => return Some(entry),
            Some(_) => {}
        }
        entry = exit;
    }
    None
}

/// Distance from `o` along the unit vector `d` to the disc of centre `c` and radius `r`, if the
/// ray meets it (0 from inside).
pub fn cast_disc(o: [f64; 2], d: [f64; 2], c: [f64; 2], r: f64) -> Option<f64> {
    let m = [o[0] - c[0], o[1] - c[1]];
    let b = m[0] * d[0] + m[1] * d[1];
    let cc = m[0] * m[0] + m[1] * m[1] - r * r;
    if cc <= 0.0 {
        return Some(0.0);
    }
    if b > 0.0 {
        return None;
    }
    let disc = b * b - cc;
    (disc >= 0.0).then(|| -b - disc.sqrt())
}

/// One scan of one robot's lidar.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Scan {
    /// The robot.
    pub robot: usize,
    /// Simulated time, seconds.
    pub time: f64,
    /// Where the lidar was (the disc's centre), world metres.
    pub origin: [f64; 2],
    /// The robot's heading, radians (the direction it last drove).
    pub heading: f64,
    /// Each beam's angle in the world frame, radians.
    pub angles: Vec<f64>,
    /// Each beam's measured range, metres (the lidar's range when it returned nothing).
    pub ranges: Vec<f32>,
    /// What each beam hit (the truth, not measured: for mapping and for tests).
    pub returns: Vec<Return>,
}

impl Scan {
    /// The world point a beam's measured range reaches.
    pub fn endpoint(&self, k: usize) -> [f64; 2] {
        let (s, c) = self.angles[k].sin_cos();
        let r = self.ranges[k] as f64;
        [self.origin[0] + r * c, self.origin[1] + r * s]
    }
}

/// A robot's disc, as the other robots' lidars see it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Disc {
    /// Robot index.
    pub robot: usize,
    /// Centre, world metres.
    pub center: [f64; 2],
    /// Radius, metres.
    pub radius: f64,
}

/// A lidar model: its beams' directions relative to the heading, its range and noise.
#[derive(Debug, Clone)]
pub struct Lidar {
    cfg: SensingConfig,
    /// Beam angles relative to the heading, radians, with their cosines and sines.
    offsets: Vec<f64>,
    rot: Vec<(f64, f64)>,
    noise: Option<Normal<f64>>,
    /// The discs within range of this scan (a reused buffer: a scan allocates nothing).
    near: Vec<Disc>,
}

impl Lidar {
    /// The lidar of `cfg`: `beams` beams over `fov_deg` centred on the heading (all round
    /// without a repeated beam at 360 degrees).
    pub fn new(cfg: SensingConfig) -> Self {
        let n = cfg.beams.max(1);
        let fov = cfg.fov_deg.to_radians();
        let offsets = if cfg.fov_deg >= 360.0 {
            (0..n)
                .map(|k| -std::f64::consts::PI + k as f64 * fov / n as f64)
                .collect()
        } else if n == 1 {
            vec![0.0]
        } else {
            (0..n)
                .map(|k| -fov / 2.0 + k as f64 * fov / (n - 1) as f64)
                .collect()
        };
        let noise = (cfg.range_sigma_m > 0.0)
            .then(|| Normal::new(0.0, cfg.range_sigma_m).expect("a finite sigma >= 0"));
        let rot = offsets.iter().map(|a: &f64| (a.cos(), a.sin())).collect();
        Self {
            cfg,
            offsets,
            rot,
            noise,
            near: Vec::new(),
        }
    }

    /// Its configuration.
    pub fn config(&self) -> &SensingConfig {
        &self.cfg
    }

    /// Scans from `disc` (whose own disc it does not see) on the true `grid` among `others`,
    /// into `out` (its buffers reused); the range noise is drawn from `rng`, one draw per beam
    /// that returned, so that the draws of a scan depend on nothing but what it saw.
    #[allow(clippy::too_many_arguments)]
    pub fn scan_into<R: Rng>(
        &mut self,
        grid: &OccupancyGrid,
        unknown_is_free: bool,
        disc: &Disc,
        heading: f64,
        time: f64,
        others: &[Disc],
        rng: &mut R,
        out: &mut Scan,
    ) {
        let max = self.cfg.range_m;
        out.robot = disc.robot;
        out.time = time;
        out.origin = disc.center;
        out.heading = heading;
        out.angles.clear();
        out.ranges.clear();
        out.returns.clear();
        // Only discs that can be within range of the origin can be hit.
        self.near.clear();
        self.near
            .extend(others.iter().filter(|o| o.robot != disc.robot).filter(|o| {
                let (dx, dy) = (o.center[0] - disc.center[0], o.center[1] - disc.center[1]);
                (dx * dx + dy * dy).sqrt() <= max + o.radius
            }));
        let (hs, hc) = heading.sin_cos();
        for (off, &(oc, os)) in self.offsets.iter().zip(&self.rot) {
            let a = heading + off;
            // The beam's direction: the offset's rotated by the heading (one sin_cos a scan).
            let d = [hc * oc - hs * os, hs * oc + hc * os];
            let mut best = (max, Return::Nothing);
            if let Some(t) = cast_walls(grid, unknown_is_free, disc.center, d, max) {
                best = (t, Return::Wall);
            }
            for o in &self.near {
                if let Some(t) = cast_disc(disc.center, d, o.center, o.radius) {
                    if t < best.0 {
                        best = (t, Return::Robot(o.robot));
                    }
                }
            }
            let range = match (best.1, &self.noise) {
                (Return::Nothing, _) | (_, None) => best.0,
                (_, Some(n)) => (best.0 + n.sample(rng)).clamp(0.0, max),
            };
            out.angles.push(a);
            out.ranges.push(range as f32);
            out.returns.push(best.1);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(rows: &[&str]) -> OccupancyGrid {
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
    fn a_ray_visits_every_cell_it_crosses_once() {
        let g = grid(&["....", "....", "....", "...."]);
        let cells: Vec<(i64, i64)> = Ray::new(&g, [0.5, 0.5], [0.6, 0.8])
            .take(6)
            .map(|(c, r, _)| (c, r))
            .collect();
        // 4-connected steps only: each cell shares an edge with the one before.
        for w in cells.windows(2) {
            assert_eq!(
                (w[0].0 - w[1].0).abs() + (w[0].1 - w[1].1).abs(),
                1,
                "{cells:?}"
            );
        }
        assert_eq!(cells[0], (0, 0));
    }

    #[test]
    fn walls_discs_and_the_border_stop_a_ray() {
        let g = grid(&["......", "...#..", "......"]);
        // From (0.5, 1.5) east: the wall cell (3, 1) starts at x = 3.
        let t = cast_walls(&g, false, [0.5, 1.5], [1.0, 0.0], 10.0).unwrap();
        assert!((t - 2.5).abs() < 1e-12, "{t}");
        // West: the border at x = 0.
        let t = cast_walls(&g, false, [0.5, 1.5], [-1.0, 0.0], 10.0).unwrap();
        assert!((t - 0.5).abs() < 1e-12, "{t}");
        // Out of range.
        assert_eq!(cast_walls(&g, false, [0.5, 1.5], [1.0, 0.0], 2.0), None);
        let t = cast_disc([0.0, 0.0], [1.0, 0.0], [5.0, 0.0], 1.0).unwrap();
        assert!((t - 4.0).abs() < 1e-12);
        assert_eq!(cast_disc([0.0, 0.0], [-1.0, 0.0], [5.0, 0.0], 1.0), None);
        assert_eq!(cast_disc([0.0, 0.0], [0.0, 1.0], [5.0, 0.0], 1.0), None);
    }
}
