//! Straight drives past stops (`sim.shortcuts`, issue 21).
//!
//! Between the graph's stops a robot drives the 4-connected staircase of its route, up to 41 %
//! longer than the straight line in open space. A robot that may head for its next stop may
//! instead drive straight to a later stop `q` of its own route, passing the stops between,
//! when all of these hold (the argument is in `docs/coordination.md`, "Straight drives"):
//!
//! 1. **It could head for every stop it passes now.** The execution's test for each of the stops
//!    `p + 1 ..= q` (their dependencies met, parry's clearance at their points, no victim to
//!    pick up or exit to take at a stop passed) holds when it sets off. So it waits for nobody
//!    until it arrives, and the stops it merges into one drive form a node of the temporal plan
//!    graph whose every incoming edge is met: it lies on no cycle.
//! 2. **The segment stays as far from the walls** as the nearest of its stops' points or the
//!    plan's clearance (radius plus inflation), whichever is less: the exact distance from the
//!    segment to the wall cells' squares of the map as it is known when the robot sets off
//!    (sensed rubble, a collapse since the plan), unknown cells counted as walls where the
//!    plan counts them blocked.
//! 3. **The segment keeps the staircase's distance from every standing point it is not ordered
//!    against.** A graph point within `r_i + r_min + margin` of one of the stops `p ..= q`
//!    conflicts with that stop for every robot, so the schedule orders any robot standing there
//!    against `i`. Every other point must be at least `sqrt(D^2 - L^2 / 4)` from the segment,
//!    `D = r_i + r_max + margin`, `L` the graph's edge: the closest a robot driving the
//!    staircase comes to a point that conflicts with none of its stops.
//!
//! **Releases on the way.** Other robots wait for `i` to *reach* a stop `k`, meaning that it
//! has left the points before it. On a drive its progress counts as `k` to them once the rest
//! of the drive keeps that same distance, `sqrt(D^2 - L^2 / 4)`, from every point that conflicts
//! with one of the stops `p .. k - 1` and with none of `k ..= q`: those are the points the
//! robots waiting for `k` may then enter. [`Scratch::release_fractions`] gives, per stop, the
//! fraction of the segment driven from which that holds; only arrival counts as `q`.
//!
//! The longest drive that passes all three is taken, at most [`MAX_STOPS`] stops and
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
/// drive whose point it conflicts with; and the release fractions of the drive returned.
#[derive(Debug, Clone, Default)]
pub struct Scratch {
    epoch: Vec<u32>,
    first: Vec<u32>,
    now: u32,
    /// Per candidate stop, the wall clearance its segment must keep.
    need: Vec<f64>,
    /// Per vertex, `now` once a later stop of the drive returned claimed it for its release
    /// ([`Scratch::releases`] walks the stops backwards: the first claim is the last stop).
    claimed: Vec<u32>,
    /// Per stop `p + k` of the drive returned, from which fraction of it the progress counts as
    /// `p + k`.
    release: Vec<f64>,
    /// The stencil of the reach `stencil.0` on a graph of edge `stencil.1` (a plan's robots
    /// share one or a few reaches).
    stencil: (f64, f64, Vec<(i64, i64)>),
}

impl Scratch {
    /// Buffers for drives on a graph of `vertices` vertices, allocated now (so that a steady
    /// tick allocates nothing: `bench sim` counts), with the stencil of `reach` (a plan's
    /// robots of one radius share it).
    pub fn for_graph(g: &CoordGraph, reach: f64) -> Self {
        let mut s = Self::default();
        s.begin(g.len());
        s.need.reserve(MAX_STOPS + 2);
        s.release.reserve(MAX_STOPS + 2);
        s.stencil = (reach, g.cell, g.stencil(reach));
        s
    }

    /// The stencil of `reach` on `g`, computed when the reach differs from the last call's
    /// (taken out of the scratch: give it back with [`Scratch::keep_stencil`]).
    fn take_stencil(&mut self, g: &CoordGraph, reach: f64) -> Vec<(i64, i64)> {
        if (self.stencil.0, self.stencil.1) != (reach, g.cell) || self.stencil.2.is_empty() {
            self.stencil = (reach, g.cell, g.stencil(reach));
        }
        std::mem::take(&mut self.stencil.2)
    }

    fn keep_stencil(&mut self, stencil: Vec<(i64, i64)>) {
        self.stencil.2 = stencil;
    }

    fn begin(&mut self, vertices: usize) {
        if self.epoch.len() != vertices || self.now == u32::MAX {
            self.epoch = vec![0; vertices];
            self.first = vec![0; vertices];
            self.claimed = vec![0; vertices];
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

    /// After [`Coordination::shortcut`] returned a drive from stop `p` to stop `q`: per stop
    /// `p + k` of `p ..= q`, the fraction of the segment from `p`'s point to `q`'s a robot on
    /// its way (its position projected on the segment) must have driven before its progress
    /// counts as `p + k` to the robots that wait for it. Non-decreasing; `0` for `p`, infinite
    /// for `q` (only arrival reaches it), and `[0, inf]` for a drive to `p + 1`.
    pub fn release_fractions(&self) -> &[f64] {
        &self.release
    }

    /// The release fractions of the drive from stop `p` to `q > p + 1` of `route`: a point
    /// whose last conflicting stop of the drive is `k` holds the release of `k + 1` (and so of
    /// every later stop) back until the rest of the segment keeps `bound` from it.
    #[allow(clippy::too_many_arguments)]
    fn releases(
        &mut self,
        g: &CoordGraph,
        stencil: &[(i64, i64)],
        route: &[super::lacam::Step],
        p: usize,
        q: usize,
        covers: f64,
        bound: f64,
    ) {
        let (a, b) = (g.point(route[p].v), g.point(route[q].v));
        self.release.clear();
        self.release.resize(q - p + 1, 0.0);
        for k in (p..=q).rev() {
            let pk = g.point(route[k].v);
            let (bc, br) = g.block_xy(route[k].v);
            for &(dc, dr) in stencil {
                let u = g.vertex_at_block(bc + dc, br + dr);
                if u == NONE || self.claimed[u as usize] == self.now {
                    continue;
                }
                let pu = g.point(u);
                if dist(pu, pk) < covers {
                    self.claimed[u as usize] = self.now;
                    if k < q {
                        let t = release_fraction(pu, a, b, bound);
                        let slot = &mut self.release[k + 1 - p];
                        *slot = slot.max(t);
                    }
                }
            }
        }
        let mut held = 0.0f64;
        for f in &mut self.release {
            held = held.max(*f);
            *f = held;
        }
        self.release[q - p] = f64::INFINITY;
    }
}

/// The least fraction `t` of the segment `a b` from which the rest of it, from
/// `a + t (b - a)` to `b`, keeps `bound` from `u`: `0` when all of it does, infinite when not
/// even `b` does.
fn release_fraction(u: [f64; 2], a: [f64; 2], b: [f64; 2], bound: f64) -> f64 {
    if dist(u, b) < bound {
        return f64::INFINITY;
    }
    if point_segment(u, a, b) >= bound {
        return 0.0;
    }
    let (ux, uy) = (b[0] - a[0], b[1] - a[1]);
    let len = ux.hypot(uy);
    // `along` may be negative (the nearest point of the segment is then `a`): the same formula.
    let along = ((u[0] - a[0]) * ux + (u[1] - a[1]) * uy) / len;
    let perp = ((u[0] - a[0]) * uy - (u[1] - a[1]) * ux).abs() / len;
    // From `t` on the nearest point of the rest is its start, at `hypot(perp, t len - along)`.
    ((along + (bound * bound - perp * perp).max(0.0).sqrt()) / len).clamp(0.0, 1.0)
}

impl Coordination {
    /// The buffers of [`Coordination::shortcut`] for this plan, allocated now.
    pub fn shortcut_scratch(&self) -> Scratch {
        let rmin = self.radii.iter().copied().fold(f64::INFINITY, f64::min);
        let covers = self.radii.first().map_or(0.0, |r| r + rmin + self.margin);
        Scratch::for_graph(&self.graph, covers)
    }

    /// The stop robot `i`, which reached stop `p` and may head for `p + 1`, drives straight to:
    /// the farthest stop that passes the module's tests, `p + 1` when none does (or shortcuts
    /// are off). `grid` is the map as known now (the plan's, or one it has become: the walls
    /// are tested on it); `may_pass(k)` is the execution's part of the tests for stop
    /// `k > p + 1`: the robot may head for `k` now and needs not stop at `k - 1`. The drive's
    /// release fractions are then in [`Scratch::release_fractions`].
    pub fn shortcut(
        &self,
        grid: &OccupancyGrid,
        i: usize,
        p: usize,
        scratch: &mut Scratch,
        mut may_pass: impl FnMut(usize) -> bool,
    ) -> usize {
        let route = &self.schedule.routes[i];
        scratch.release.clear();
        scratch.release.extend([0.0, f64::INFINITY]);
        let Some(spec) = self.shortcuts else {
            return p + 1;
        };
        if p + 2 >= route.len() {
            return p + 1;
        }
        let g = &self.graph;
        let a = g.point(route[p].v);
        // The farthest stop the cheap test (1, and the bounds) allows.
        let mut last = p + 1;
        for q in p + 2..route.len().min(p + 2 + MAX_STOPS) {
            if dist(a, g.point(route[q].v)) > MAX_LENGTH_M || !may_pass(q) {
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
        let stencil = scratch.take_stencil(g, covers);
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
        let q = (p + 2..=last).rev().find(|&q| {
            let b = g.point(route[q].v);
            walls.clearance(a, b) >= scratch.need[q - p] - 1e-9
                && clear_of_unordered(g, scratch, route[p].v, route[q].v, q as u32, bound)
        });
        if let Some(q) = q {
            scratch.releases(g, &stencil, route, p, q, covers, bound);
        }
        scratch.keep_stencil(stencil);
        q.unwrap_or(p + 1)
    }
}

/// Test 3: every graph point near the segment from `from`'s point to `to`'s that conflicts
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
