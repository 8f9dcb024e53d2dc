//! A 2D lidar on the true building: rays traversed cell by cell through the occupancy grid
//! (Amanatides & Woo, 1987), the other robots' discs tested exactly.
//!
//! The grid traversal visits each cell a ray crosses once, in fixed-point integers (about 1.7 ns
//! a cell here, `rescue-sim bench sensing`); a parry ray cast against Rapier's merged wall
//! rectangles would find the same walls through a broad phase, at several times the cost a ray.
//! Outside the grid is wall, as the simulated world closes the map with four walls.
//!
//! A scan does each beam's traversal once for two uses: the range, and the cells a mapper marks
//! (`Scan::free`, `Scan::hits`, each cell once a scan, tested against a re-traversal of every
//! beam), so that the team's belief costs a look-up a cell rather than a second traversal.
//! Other robots' discs are tested only on the beams their angular span can reach (tested
//! against brute force).

use rand::Rng;
use rand_distr::{Distribution, Normal};

use crate::map::ray::blocks;
pub use crate::map::Ray;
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

/// A ray's origin on a grid's lattice, computed once for all the beams of a scan.
#[derive(Debug, Clone, Copy)]
struct Origin {
    /// The origin in cells (fractional), and the cell it is in.
    fx: f64,
    fy: f64,
    col: i64,
    row: i64,
    width: i64,
    height: i64,
    res: f64,
}

impl Origin {
    fn new(grid: &OccupancyGrid, o: [f64; 2]) -> Self {
        let res = grid.resolution();
        let [x0, y0] = grid.origin();
        let fx = (o[0] - x0) / res;
        let fy = (o[1] - y0) / res;
        Self {
            fx,
            fy,
            col: fx.floor() as i64,
            row: fy.floor() as i64,
            width: grid.width() as i64,
            height: grid.height() as i64,
            res,
        }
    }
}

/// Fixed-point fraction bits of [`Trace`]'s distances (in cells): 2^-24 of a cell, far below a
/// sensor's noise and the hair of [`Lidar::scan_into`]'s ends (at least 1e-6 of a cell), with
/// room for 2^39 cells in an `i64`.
const FRAC: f64 = (1u64 << 24) as f64;
/// Distances at or beyond this (cells, fixed point) are never reached: an axis the ray runs
/// parallel to.
const NEVER: i64 = 1 << 62;

/// A distance in fixed-point units as an integer, saturating at [`NEVER`].
#[inline]
fn saturate(units: f64) -> i64 {
    if units < NEVER as f64 {
        units as i64
    } else {
        NEVER
    }
}

/// The grid traversal of one ray, the hot loop of the lidar: the steps of [`Ray`] on a flat
/// cell index, in fixed-point integers. A float traversal is bound by the latency of its
/// compare-select-add chain (about 20 cycles a cell measured here); integers cut the chain to a
/// few cycles. The origin's cell and floor are computed once a scan ([`Origin`]).
#[derive(Debug, Clone, Copy)]
struct Trace {
    col: i64,
    row: i64,
    sx: i64,
    sy: i64,
    /// Distance (cells, fixed point) to the next vertical and horizontal grid line, and
    /// between lines.
    tx: i64,
    ty: i64,
    dx: i64,
    dy: i64,
    width: i64,
    height: i64,
    /// Metres a fixed-point unit, and units a metre.
    unit: f64,
    per_metre: f64,
}

impl Trace {
    #[inline]
    fn new(o: &Origin, d: [f64; 2]) -> Self {
        #[inline]
        fn fixed(cells: f64) -> i64 {
            saturate(cells * FRAC)
        }
        #[inline]
        fn axis(f: f64, c: i64, d: f64) -> (i64, i64, i64) {
            // One division an axis: the distance between grid lines, then to the first.
            if d > 0.0 {
                let inv = 1.0 / d;
                (1, fixed(((c + 1) as f64 - f) * inv), fixed(inv))
            } else if d < 0.0 {
                let inv = -1.0 / d;
                (-1, fixed((f - c as f64) * inv), fixed(inv))
            } else {
                (0, NEVER, NEVER)
            }
        }
        let (sx, tx, dx) = axis(o.fx, o.col, d[0]);
        let (sy, ty, dy) = axis(o.fy, o.row, d[1]);
        Self {
            col: o.col,
            row: o.row,
            sx,
            sy,
            tx,
            ty,
            dx,
            dy,
            width: o.width,
            height: o.height,
            unit: o.res / FRAC,
            per_metre: FRAC / o.res,
        }
    }

    /// The current cell's flat index, or `None` off the grid.
    #[inline]
    fn index(&self) -> Option<usize> {
        ((self.col as u64) < self.width as u64 && (self.row as u64) < self.height as u64)
            .then(|| (self.row * self.width + self.col) as usize)
    }

    /// Where the ray leaves the current cell (fixed point; [`Trace::metres`] converts).
    #[inline]
    fn exit(&self) -> i64 {
        self.tx.min(self.ty)
    }

    /// A fixed-point distance in metres.
    #[inline]
    fn metres(&self, t: i64) -> f64 {
        t as f64 * self.unit
    }

    /// Metres as a fixed-point distance (saturating: a distance past every reachable one).
    #[inline]
    fn fixed(&self, m: f64) -> i64 {
        saturate(m * self.per_metre)
    }

    /// On to the next cell (x first at an exact corner, as [`Ray`]). Written without a branch:
    /// which axis a ray steps along is a coin toss to the branch predictor.
    #[inline]
    fn advance(&mut self) {
        let x = self.tx <= self.ty;
        self.col += if x { self.sx } else { 0 };
        self.row += if x { 0 } else { self.sy };
        self.tx += if x { self.dx } else { 0 };
        self.ty += if x { 0 } else { self.dy };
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
    let mut tr = Trace::new(&Origin::new(grid, o), d);
    let max_t = tr.fixed(max);
    let mut entry = 0;
    loop {
        let Some(i) = tr.index() else {
            return Some(tr.metres(entry));
        };
        if blocks(cells[i], unknown_is_free) {
            return Some(tr.metres(entry));
        }
        let exit = tr.exit();
        if exit > max_t {
            return None;
        }
        entry = exit;
        tr.advance();
    }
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

/// The beams (indices into `offsets`, the beams' angles from the heading, rising) that can
/// meet disc `o` seen from `from`: those within its angular half-width of its direction, with a
/// beam and a half to spare (the exact test is [`cast_disc`]'s). Every beam when the disc holds
/// the origin, or when the beams are too few to have a spacing.
fn beams_towards(
    offsets: &[f64],
    fov_deg: f64,
    heading: f64,
    from: [f64; 2],
    o: &Disc,
) -> impl Iterator<Item = usize> {
    use std::f64::consts::{PI, TAU};
    let n = offsets.len();
    let (dx, dy) = (o.center[0] - from[0], o.center[1] - from[1]);
    let dist = (dx * dx + dy * dy).sqrt();
    let all = n < 3 || dist <= o.radius;
    let step = if n >= 2 { offsets[1] - offsets[0] } else { 0.0 };
    let (mut spans, mut count) = ([(0i64, -1i64); 3], 0);
    if all {
        spans[0] = (0, n as i64 - 1);
        count = 1;
    } else {
        let half = (o.radius / dist).asin();
        let rel = (dy.atan2(dx) - heading + PI).rem_euclid(TAU) - PI;
        let reach = half / step + 1.5;
        let whole = fov_deg >= 360.0;
        // All round, an index wraps; over a partial field of view the disc's direction is
        // also tried a turn either way (a field of 359 degrees meets a disc at its back on
        // both ends).
        let turns: &[f64] = if whole { &[0.0] } else { &[0.0, TAU, -TAU] };
        for &turn in turns {
            let kc = (rel + turn - offsets[0]) / step;
            let (lo, hi) = ((kc - reach).floor() as i64, (kc + reach).ceil() as i64);
            if whole {
                if hi - lo + 1 >= n as i64 {
                    spans[count] = (0, n as i64 - 1);
                } else {
                    spans[count] = (lo, hi);
                }
                count += 1;
            } else {
                let (lo, hi) = (lo.max(0), hi.min(n as i64 - 1));
                if lo <= hi {
                    spans[count] = (lo, hi);
                    count += 1;
                }
            }
        }
    }
    spans
        .into_iter()
        .take(count)
        .flat_map(move |(lo, hi)| (lo..=hi).map(move |k| k.rem_euclid(n as i64) as usize))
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
    /// The cells (flat indices of the traced grid) the beams crossed on their way to their
    /// measured ends, each once a scan: what a mapper marks free. A beam that returned
    /// nothing crossed its cells out to the range, its last one included.
    pub free: Vec<u32>,
    /// The cells in which a beam's measured end lies when it hit a wall, each once: what a
    /// mapper marks occupied (a cell may be in both lists: occupied wins, as in OctoMap).
    pub hits: Vec<u32>,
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
    /// The beams' world-frame directions, the discs within range of this scan, and the nearest
    /// disc each beam meets (reused buffers: a scan allocates nothing).
    dirs: Vec<[f64; 2]>,
    near: Vec<Disc>,
    disc_hit: Vec<(f64, usize)>,
    /// Where the beam being traced leaves each cell it listed new (fixed point, [`Trace`]), in
    /// the order of `Scan::free`'s tail; reused.
    fresh_exits: Vec<i64>,
    /// The blocked cell that stopped the beam being traced, and where the beam entered it
    /// (fixed point); `None` when it left the grid or the range first.
    wall_at: Option<(u32, i64)>,
    /// The last scan that listed a cell free, or hit; the scan counter.
    free_stamp: Vec<u32>,
    hit_stamp: Vec<u32>,
    stamp: u32,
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
            dirs: Vec::new(),
            near: Vec::new(),
            disc_hit: Vec::new(),
            fresh_exits: Vec::new(),
            wall_at: None,
            free_stamp: Vec::new(),
            hit_stamp: Vec::new(),
            stamp: 0,
        }
    }

    /// Its configuration.
    pub fn config(&self) -> &SensingConfig {
        &self.cfg
    }

    /// A new stamp for a scan on a grid of `n` cells.
    fn next_stamp(&mut self, n: usize) -> u32 {
        if self.free_stamp.len() != n {
            self.free_stamp = vec![0; n];
            self.hit_stamp = vec![0; n];
            self.stamp = 0;
        }
        if self.stamp == u32::MAX {
            self.free_stamp.fill(0);
            self.hit_stamp.fill(0);
            self.stamp = 0;
        }
        self.stamp += 1;
        self.stamp
    }

    /// Scans from `disc` (whose own disc it does not see) on the true `grid` among `others`,
    /// into `out` (its buffers reused); the range noise is drawn from `rng`, one draw per beam
    /// that returned, so that the draws of a scan depend on nothing but what it saw.
    ///
    /// The walls are found by one traversal a beam, and the same traversal lists the cells the
    /// beam crossed up to its measured end (`out.free`, `out.hits`), so that a mapper needs no
    /// traversal of its own: the beam's cells whose exit lies before the measured end
    /// (plus a hair, see below) are free; the cell the end lies in is hit for a wall, free for
    /// nothing out to the range, unmarked for a robot (robots are not walls).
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
        let stamp = self.next_stamp(grid.len());
        out.robot = disc.robot;
        out.time = time;
        out.origin = disc.center;
        out.heading = heading;
        out.angles.clear();
        out.ranges.clear();
        out.returns.clear();
        out.free.clear();
        out.hits.clear();
        // Only discs that can be within range of the origin can be hit.
        self.near.clear();
        self.near
            .extend(others.iter().filter(|o| o.robot != disc.robot).filter(|o| {
                let (dx, dy) = (o.center[0] - disc.center[0], o.center[1] - disc.center[1]);
                (dx * dx + dy * dy).sqrt() <= max + o.radius
            }));
        let origin = Origin::new(grid, disc.center);
        let cells = grid.cells();
        // A wall's return marks the wall's cell when the measured range reaches it within five
        // sigma (at most a quarter cell): walls lie on cell boundaries, and without the slack
        // every return short by noise marked the free cell in front of the wall occupied,
        // which thickened every wall of the belief by a cell (found when planning on it).
        let slack = (5.0 * self.cfg.range_sigma_m).min(0.25 * grid.resolution());
        let (hs, hc) = heading.sin_cos();
        // Each beam's direction: its offset's rotated by the heading (one sin_cos a scan).
        self.dirs.clear();
        self.dirs.extend(
            self.rot
                .iter()
                .map(|&(oc, os)| [hc * oc - hs * os, hs * oc + hc * os]),
        );
        // The other discs first, each tested only on the beams its angular span can reach
        // (a disc 5 m away spans some 20 of 360 beams): the nearest disc a beam meets, the
        // first listed among equals.
        self.disc_hit.clear();
        self.disc_hit.resize(self.offsets.len(), (f64::INFINITY, 0));
        for o in &self.near {
            for k in beams_towards(&self.offsets, self.cfg.fov_deg, heading, disc.center, o) {
                if let Some(t) = cast_disc(disc.center, self.dirs[k], o.center, o.radius) {
                    if t < self.disc_hit[k].0 {
                        self.disc_hit[k] = (t, o.robot);
                    }
                }
            }
        }
        for k in 0..self.offsets.len() {
            let a = heading + self.offsets[k];
            let d = self.dirs[k];
            let mut tr = Trace::new(&origin, d);
            let restart = tr;
            let mut ring = Ring::default();
            let wall = self.trace_walls(
                cells,
                unknown_is_free,
                &mut tr,
                &mut ring,
                max,
                stamp,
                &mut out.free,
            );
            let mut best = match wall {
                Some(t) => (t, Return::Wall),
                None => (max, Return::Nothing),
            };
            let (t, robot) = self.disc_hit[k];
            if t < best.0 {
                best = (t, Return::Robot(robot));
            }
            let range = match (best.1, &self.noise) {
                (Return::Nothing, _) | (_, None) => best.0,
                (_, Some(n)) => (best.0 + n.sample(rng)).clamp(0.0, max),
            };
            out.angles.push(a);
            out.ranges.push(range as f32);
            out.returns.push(best.1);
            let end = match best.1 {
                Return::Wall => range as f32 as f64 + slack,
                _ => range as f32 as f64,
            };
            self.mark(&mut tr, &mut ring, restart, end, best.1, stamp, out);
        }
    }

    /// Walks `tr` to the first wall within `max` (its distance) or past the range (`None`),
    /// remembering the last cells it entered in `ring` (the wall's cell included) and listing
    /// each new cell of the scan (by `stamp`), tentatively, in `free` with its exit in
    /// `self.fresh_exits`: [`Lidar::mark`] takes back those the measured beam did not cross.
    /// Listing as it goes spares a second pass over the beam.
    #[inline]
    #[allow(clippy::too_many_arguments)]
    fn trace_walls(
        &mut self,
        cells: &[Cell],
        unknown_is_free: bool,
        tr: &mut Trace,
        ring: &mut Ring,
        max: f64,
        stamp: u32,
        free: &mut Vec<u32>,
    ) -> Option<f64> {
        self.fresh_exits.clear();
        self.wall_at = None;
        let max_t = tr.fixed(max);
        let mut entry = 0;
        loop {
            let Some(i) = tr.index() else {
                return Some(tr.metres(entry));
            };
            let exit = tr.exit();
            self.enter(i, exit, ring, stamp, free);
            if blocks(cells[i], unknown_is_free) {
                self.wall_at = Some((i as u32, entry));
                return Some(tr.metres(entry));
            }
            if exit > max_t {
                return None;
            }
            entry = exit;
            tr.advance();
        }
    }

    /// The beam enters cell `i` and leaves it at `exit`: into `ring`, and into `free` (with its
    /// exit in `self.fresh_exits`) when no beam of this scan listed it yet. Mostly it was (the
    /// cells near the lidar are crossed by many beams): a predictable branch.
    #[inline]
    fn enter(&mut self, i: usize, exit: i64, ring: &mut Ring, stamp: u32, free: &mut Vec<u32>) {
        let s = &mut self.free_stamp[i];
        if *s != stamp {
            *s = stamp;
            free.push(i as u32);
            self.fresh_exits.push(exit);
        }
        ring.enter(i as u32, exit);
    }

    /// Settles the beam's cells once its measured end `r` (the stored f32 range, read back)
    /// is known: the cells it crossed stay in `out.free`, the others are taken back, and the
    /// cell the end lies in is hit for a wall, free for nothing out to the range, unmarked for
    /// a robot. The end is taken a hair further along: a hit ends on the face of the cell it
    /// hit, and a hair further is inside that cell, not the one before it (where a ray going
    /// west or south would land by rounding, and where a range stored as f32, rounded down by
    /// up to 6e-8 of it, would end); the hair is far above both roundings and far below a
    /// cell. A noisy range past the wall's face goes on through the cells beyond it, as the
    /// measured beam would.
    #[inline]
    #[allow(clippy::too_many_arguments)]
    fn mark(
        &mut self,
        tr: &mut Trace,
        ring: &mut Ring,
        restart: Trace,
        r: f64,
        what: Return,
        stamp: u32,
        out: &mut Scan,
    ) {
        let into = tr.fixed(r + 1e-6 * (tr.unit * FRAC + r));
        if let (Return::Wall, Some((wall, entry))) = (what, self.wall_at) {
            if into >= entry {
                // The measured end (with its slack) reaches the wall's cell: the hit is that
                // cell, and every cell before it is free. Looked up along the beam instead, a
                // beam that only clips a wall's corner (a chord shorter than the slack, or none
                // at an exact corner) had its end in a free cell behind the corner, and a noisy
                // range long by more than the chord too; those free cells became walls of the
                // belief, at doors' edges mostly (found when planning on the belief).
                if out.free.last() == Some(&wall) && self.fresh_exits.pop().is_some() {
                    out.free.pop();
                    self.free_stamp[wall as usize] = 0;
                }
                let s = &mut self.hit_stamp[wall as usize];
                if *s != stamp {
                    *s = stamp;
                    out.hits.push(wall);
                }
                return;
            }
        }
        while ring.last_exit().is_some_and(|e| e < into) {
            tr.advance();
            let Some(i) = tr.index() else { break };
            self.enter(i, tr.exit(), ring, stamp, &mut out.free);
        }
        // The new cells past the end go back, newest first (this beam listed them last).
        while self.fresh_exits.last().is_some_and(|&e| e >= into) {
            self.fresh_exits.pop();
            let i = out.free.pop().expect("listed by this beam");
            self.free_stamp[i as usize] = 0;
        }
        let end = match ring.first_at_or_past(into) {
            Some(Some(end)) => end,
            // The beam ended in none of its cells (off the grid).
            Some(None) => return,
            // Further back than the ring holds (an end short of a robot's disc, or a noisy
            // range many cells short): walk the beam again to it.
            None => {
                let mut again = restart;
                loop {
                    let Some(i) = again.index() else { return };
                    if again.exit() >= into {
                        break i as u32;
                    }
                    again.advance();
                }
            }
        };
        let (list, stamps) = match what {
            Return::Wall => (&mut out.hits, &mut self.hit_stamp),
            Return::Nothing => (&mut out.free, &mut self.free_stamp),
            Return::Robot(_) => return,
        };
        let s = &mut stamps[end as usize];
        if *s != stamp {
            *s = stamp;
            list.push(end);
        }
    }
}

/// The last cells a beam entered (index and exit, fixed point), on the stack: where a beam's
/// measured end lies is nearly always among its last two cells.
#[derive(Debug, Clone, Copy, Default)]
struct Ring {
    cells: [u32; RING],
    exits: [i64; RING],
    /// Cells entered so far.
    n: usize,
}

/// Cells [`Ring`] keeps (a power of two).
const RING: usize = 4;

impl Ring {
    #[inline]
    fn enter(&mut self, i: u32, exit: i64) {
        self.cells[self.n % RING] = i;
        self.exits[self.n % RING] = exit;
        self.n += 1;
    }

    #[inline]
    fn last_exit(&self) -> Option<i64> {
        (self.n > 0).then(|| self.exits[(self.n - 1) % RING])
    }

    /// The first cell whose exit is at or past `into` (exits rise along a beam): `Some(None)`
    /// when no cell is, `None` when it lies before the cells the ring still holds.
    #[inline]
    fn first_at_or_past(&self, into: i64) -> Option<Option<u32>> {
        let held = self.n.min(RING);
        let mut found = None;
        for back in 0..held {
            let k = (self.n - 1 - back) % RING;
            if self.exits[k] >= into {
                found = Some(self.cells[k]);
            } else {
                return Some(found);
            }
        }
        if self.n > RING && found.is_some() {
            None
        } else {
            Some(found)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::map::ray::tests::grid;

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
