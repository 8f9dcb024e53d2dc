//! Straight drives past stops (`sim.shortcuts`, issue 21).
//!
//! Between the graph's stops a robot drives the 4-connected staircase of its route, up to 41 %
//! longer than the straight line in open space. A robot that may head for its next stop may
//! instead drive straight to a later stop `q` of its own route, passing the stops between,
//! when all of these hold (the argument is in `docs/coordination.md`, "Straight drives"):
//!
//! 1. **Nobody waits for the stops it passes.** No other robot's dependency asks for robot `i`
//!    to reach one of the stops strictly between `p` and `q` ([`super::Schedule::releases`]).
//!    Its progress then jumps from `p` to `q` on arrival, and no other robot's schedule changes:
//!    the temporal plan graph with those stops merged into `q` has no new edge out of them, so
//!    it stays acyclic.
//! 2. **It could head for every stop it passes now.** The execution's test for each of the stops
//!    `p + 1 ..= q` (their dependencies met, parry's clearance at their points, no victim to
//!    pick up or exit to take at a stop passed) holds when it sets off. So it never waits for a
//!    straight drive where it could have moved on stop by stop.
//! 3. **The segment stays as far from the walls** as the nearest of its stops' points or the
//!    plan's clearance (radius plus inflation), whichever is less: the exact distance from the
//!    segment to the wall cells' squares of the map as it is known when the robot sets off
//!    (sensed rubble, a collapse since the plan), unknown cells counted as walls where the
//!    plan counts them blocked.
//! 4. **The segment keeps the staircase's distance from every standing point it is not ordered
//!    against.** A graph point within `r_i + r_min + margin` of one of the stops `p ..= q`
//!    conflicts with that stop for every robot, so the schedule orders any robot standing there
//!    against `i`. Every other point must be at least `sqrt(D^2 - L^2 / 4)` from the segment,
//!    `D = r_i + r_max + margin`, `L` the graph's edge: the closest a robot driving the
//!    staircase comes to a point that conflicts with none of its stops.
//!
//! The longest drive that passes all four is taken, at most [`MAX_STOPS`] stops and
//! [`MAX_LENGTH_M`] metres ahead (a bound on the work of a departure, not on the gain: a
//! longer straight line is driven as several).

use super::graph::{CoordGraph, NONE};
use super::walls::{point_segment, Walls};
use super::Coordination;
use crate::geom::dist;
use crate::map::OccupancyGrid;

/// Most stops one straight drive may pass.
pub const MAX_STOPS: usize = 16;

/// Longest straight drive, metres.
pub const MAX_LENGTH_M: f64 = 12.0;

/// Reusable buffers of [`Coordination::shortcut`]: per graph vertex, the first stop of the
/// drive whose point it conflicts with.
#[derive(Debug, Clone, Default)]
pub struct Scratch {
    epoch: Vec<u32>,
    first: Vec<u32>,
    now: u32,
    /// Per candidate stop, the wall clearance its segment must keep.
    need: Vec<f64>,
}

impl Scratch {
    fn begin(&mut self, vertices: usize) {
        if self.epoch.len() != vertices || self.now == u32::MAX {
            self.epoch = vec![0; vertices];
            self.first = vec![0; vertices];
            self.now = 0;
        }
        self.now += 1;
    }

    /// Marks the vertices whose points are closer than `covers` to `v`'s point as conflicting
    /// with stop `k` (unless an earlier stop already does).
    fn mark(&mut self, g: &CoordGraph, stencil: &[(i64, i64)], v: u32, k: u32, covers: f64) {
        let pv = g.point(v);
        let (bc, br) = g.block_xy(v);
        for &(dc, dr) in stencil {
            let u = g.vertex_at_block(bc + dc, br + dr);
            if u == NONE || self.epoch[u as usize] == self.now {
                continue;
            }
            if dist(g.point(u), pv) < covers {
                self.epoch[u as usize] = self.now;
                self.first[u as usize] = k;
            }
        }
    }

    /// Whether `u` conflicts with one of the stops up to `q`.
    fn covered(&self, u: u32, q: u32) -> bool {
        self.epoch[u as usize] == self.now && self.first[u as usize] <= q
    }
}

impl Coordination {
    /// The stop robot `i`, which reached stop `p` and may head for `p + 1`, drives straight to:
    /// the farthest stop that passes the module's tests, `p + 1` when none does (or shortcuts
    /// are off). `grid` is the map as known now (the plan's, or one it has become: the walls
    /// are tested on it); `may_pass(k)` is the execution's part of the tests for stop
    /// `k > p + 1`: the robot may head for `k` now and needs not stop at `k - 1`.
    pub fn shortcut(
        &self,
        grid: &OccupancyGrid,
        i: usize,
        p: usize,
        scratch: &mut Scratch,
        mut may_pass: impl FnMut(usize) -> bool,
    ) -> usize {
        let route = &self.schedule.routes[i];
        let Some(spec) = self.shortcuts else {
            return p + 1;
        };
        if p + 2 >= route.len() {
            return p + 1;
        }
        let g = &self.graph;
        let a = g.point(route[p].v);
        // The farthest stop the cheap tests (1 and 2, and the bounds) allow.
        let mut last = p + 1;
        for q in p + 2..route.len().min(p + 2 + MAX_STOPS) {
            if self.schedule.releases[i][q - 1]
                || dist(a, g.point(route[q].v)) > MAX_LENGTH_M
                || !may_pass(q)
            {
                break;
            }
            last = q;
        }
        if last == p + 1 {
            return p + 1;
        }
        let ri = self.radii[i];
        let (rmin, rmax) = self
            .radii
            .iter()
            .fold((f64::INFINITY, 0.0f64), |(lo, hi), &r| {
                (lo.min(r), hi.max(r))
            });
        let covers = ri + rmin + self.margin;
        let far = ri + rmax + self.margin;
        let bound = (far * far - g.cell * g.cell / 4.0).max(0.0).sqrt();
        let stencil = g.stencil(covers);
        let walls = Walls::new(grid, spec.clearance, spec.unknown_is_free);
        scratch.begin(g.len());
        scratch.need.clear();
        let mut need = spec.clearance;
        for (k, st) in route.iter().enumerate().take(last + 1).skip(p) {
            scratch.mark(g, &stencil, st.v, k as u32, covers);
            let pk = g.point(st.v);
            need = need.min(walls.clearance(pk, pk));
            scratch.need.push(need);
        }
        // The longest drive first: in open space it is the one taken, after one test.
        (p + 2..=last)
            .rev()
            .find(|&q| {
                let b = g.point(route[q].v);
                walls.clearance(a, b) >= scratch.need[q - p] - 1e-9
                    && clear_of_unordered(g, scratch, route[p].v, route[q].v, q as u32, bound)
            })
            .unwrap_or(p + 1)
    }
}

/// Test 4: every graph point near the segment from `from`'s point to `to`'s that conflicts
/// with none of the drive's stops (up to `q`) is at least `bound` from it.
fn clear_of_unordered(
    g: &CoordGraph,
    scratch: &Scratch,
    from: u32,
    to: u32,
    q: u32,
    bound: f64,
) -> bool {
    let (a, b) = (g.point(from), g.point(to));
    let (ca, ra) = g.block_xy(from);
    let (cb, rb) = g.block_xy(to);
    let m = (bound / g.cell).ceil() as i64 + 2;
    for br in ra.min(rb) - m..=ra.max(rb) + m {
        for bc in ca.min(cb) - m..=ca.max(cb) + m {
            let u = g.vertex_at_block(bc, br);
            if u == NONE || scratch.covered(u, q) {
                continue;
            }
            if point_segment(g.point(u), a, b) < bound {
                return false;
            }
        }
    }
    true
}
