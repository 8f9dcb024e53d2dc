//! The coordination graph: where robot centres may stand, and which standing places are too close
//! for two discs.
//!
//! Vertices are the admissible cells of the planning grid, grouped into square blocks of `k x k`
//! cells on fine maps (`k` chosen so that a block is about [`TARGET_CELL_M`] wide). Each vertex
//! has one *point*, the world position a robot stands on there: a goal's or a start's exact
//! position when the block holds one (so that pick-ups, exits and starts need no extra move),
//! else the centre of the admissible cell of the block nearest the block's centre. Two blocks
//! that share a side are joined when a 4-connected path of admissible cells inside the two
//! blocks links their points, so a robot driving from point to point never leaves admissible
//! cells by more than the corner cut of a straight segment between neighbouring cells.

use std::collections::VecDeque;
use std::sync::{Arc, OnceLock};

use crate::geom::dist;
use crate::map::OccupancyGrid;

use super::lanes::{self, Lanes};

/// No vertex / no agent.
pub const NONE: u32 = u32::MAX;

/// Blocks of fine maps are grouped to about this width, metres.
pub const TARGET_CELL_M: f64 = 0.5;

/// The graph the joint plan moves robots on.
#[derive(Debug, Clone)]
pub struct CoordGraph {
    /// Fine cells per block side.
    pub k: usize,
    /// Blocks per row.
    pub cols: usize,
    /// Blocks per column.
    pub rows: usize,
    /// Block side, metres.
    pub cell: f64,
    /// Block index -> vertex (or [`NONE`]).
    vertex_of_block: Vec<u32>,
    /// Vertex -> block index.
    block_of: Vec<u32>,
    /// Vertex -> world point.
    points: Vec<[f64; 2]>,
    /// Vertex -> fine cell under its point.
    fine: Vec<usize>,
    /// Vertex -> up to four neighbours (right, left, up, down), [`NONE`] where absent.
    adj: Vec<[u32; 4]>,
    /// The first [`Near`] lists asked for ([`CoordGraph::near`]).
    near: OnceLock<Arc<Near>>,
}

/// Per vertex, the vertices whose points are nearer to its point than a distance (itself
/// included), in the order of the block stencil of that distance ([`CoordGraph::stencil`]):
/// the places where a robot standing there can conflict with another. Precomputed because the
/// joint search and the route search ask this of the same vertices millions of times.
pub struct Near {
    /// The distance.
    pub reach: f64,
    start: Vec<u32>,
    list: Vec<u32>,
}

impl std::fmt::Debug for Near {
    // The lists themselves would fill a graph's debug print.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Near")
            .field("reach", &self.reach)
            .field("entries", &self.list.len())
            .finish()
    }
}

impl Near {
    /// The vertices nearer than `reach` to `v`.
    pub fn of(&self, v: u32) -> &[u32] {
        &self.list[self.start[v as usize] as usize..self.start[v as usize + 1] as usize]
    }
}

impl CoordGraph {
    /// The graph over `grid` where `admissible` (one flag per fine cell) holds; `anchors` are
    /// points (goals, then starts) that become the points of their blocks, first one wins.
    pub fn new(grid: &OccupancyGrid, admissible: &[bool], anchors: &[[f64; 2]]) -> Self {
        Self::with_lanes(grid, admissible, anchors, None)
    }

    /// Fine cells along a block's side on a map of `resolution` metres a cell: a block is about
    /// [`TARGET_CELL_M`] wide, one cell on maps of cells that size or larger.
    pub fn block_cells(resolution: f64) -> usize {
        ((TARGET_CELL_M / resolution).floor() as usize).max(1)
    }

    /// [`CoordGraph::new`], with the standing points beside walls moved off their cell centres
    /// toward the walls when `lanes` is given ([`Lanes`]).
    pub fn with_lanes(
        grid: &OccupancyGrid,
        admissible: &[bool],
        anchors: &[[f64; 2]],
        lanes: Option<Lanes>,
    ) -> Self {
        let res = grid.resolution();
        let k = Self::block_cells(res);
        let (w, h) = (grid.width(), grid.height());
        let (cols, rows) = (w.div_ceil(k), h.div_ceil(k));
        let mut anchor_of_block: Vec<Option<(usize, [f64; 2])>> = vec![None; cols * rows];
        for &p in anchors {
            if let Ok(c) = grid.world_to_cell(p) {
                let i = grid.index(c);
                if !admissible[i] {
                    continue;
                }
                let b = (c.row / k) * cols + c.col / k;
                if anchor_of_block[b].is_none() {
                    anchor_of_block[b] = Some((i, p));
                }
            }
        }
        let mut vertex_of_block = vec![NONE; cols * rows];
        let mut block_of = Vec::new();
        let mut points = Vec::new();
        let mut fine = Vec::new();
        let mut anchored = Vec::new();
        for br in 0..rows {
            for bc in 0..cols {
                let b = br * cols + bc;
                let pick = anchor_of_block[b].or_else(|| {
                    let centre = [
                        (bc * k) as f64 + k as f64 / 2.0,
                        (br * k) as f64 + k as f64 / 2.0,
                    ];
                    let mut best: Option<(f64, usize)> = None;
                    for r in br * k..((br + 1) * k).min(h) {
                        for c in bc * k..((bc + 1) * k).min(w) {
                            let i = r * w + c;
                            if !admissible[i] {
                                continue;
                            }
                            let d = (c as f64 + 0.5 - centre[0]).powi(2)
                                + (r as f64 + 0.5 - centre[1]).powi(2);
                            if best.is_none_or(|(bd, _)| d < bd) {
                                best = Some((d, i));
                            }
                        }
                    }
                    best.map(|(_, i)| (i, grid.cell_center(grid.cell_of(i))))
                });
                if let Some((i, p)) = pick {
                    anchored.push(anchor_of_block[b].is_some());
                    vertex_of_block[b] = points.len() as u32;
                    block_of.push(b as u32);
                    points.push(p);
                    fine.push(i);
                }
            }
        }
        let mut g = Self {
            k,
            cols,
            rows,
            cell: k as f64 * res,
            vertex_of_block,
            block_of,
            points,
            fine,
            adj: Vec::new(),
            near: OnceLock::new(),
        };
        g.adj = (0..g.len())
            .map(|v| {
                let b = g.block_of[v] as usize;
                let (bc, br) = (b % cols, b / cols);
                let mut out = [NONE; 4];
                let cand = [
                    (bc + 1 < cols).then(|| b + 1),
                    (bc > 0).then(|| b - 1),
                    (br + 1 < rows).then(|| b + cols),
                    (br > 0).then(|| b - cols),
                ];
                for (slot, nb) in out.iter_mut().zip(cand) {
                    if let Some(nb) = nb {
                        let u = g.vertex_of_block[nb];
                        if u != NONE && g.linked(grid, admissible, v, u as usize) {
                            *slot = u;
                        }
                    }
                }
                out
            })
            .collect();
        if let Some(lanes) = lanes.filter(|_| k == 1) {
            lanes::spread(&mut g, grid, admissible, &anchored, lanes);
        }
        g
    }

    /// Whether a 4-connected path of admissible fine cells inside the blocks of `a` and `b`
    /// links their points.
    fn linked(&self, grid: &OccupancyGrid, admissible: &[bool], a: usize, b: usize) -> bool {
        if self.k == 1 {
            return true;
        }
        let w = grid.width();
        let inside = |i: usize| {
            let (c, r) = (i % w, i / w);
            let blk = (r / self.k) * self.cols + c / self.k;
            blk == self.block_of[a] as usize || blk == self.block_of[b] as usize
        };
        let (s, t) = (self.fine[a], self.fine[b]);
        let mut seen = std::collections::HashSet::new();
        let mut q = VecDeque::from([s]);
        seen.insert(s);
        while let Some(x) = q.pop_front() {
            if x == t {
                return true;
            }
            for y in grid.neighbors4(x) {
                if admissible[y] && inside(y) && seen.insert(y) {
                    q.push_back(y);
                }
            }
        }
        false
    }

    /// Number of vertices.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// Whether the graph has no vertex.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// The world point of vertex `v`.
    pub fn point(&self, v: u32) -> [f64; 2] {
        self.points[v as usize]
    }

    /// Moves vertex `v`'s point (within its block: [`lanes::spread`]).
    pub(super) fn set_point(&mut self, v: u32, p: [f64; 2]) {
        self.points[v as usize] = p;
        self.near = OnceLock::new();
    }

    /// The fine cell under vertex `v`'s point.
    pub fn fine_cell(&self, v: u32) -> usize {
        self.fine[v as usize]
    }

    /// The block index of vertex `v`.
    pub fn block(&self, v: u32) -> usize {
        self.block_of[v as usize] as usize
    }

    /// The vertex of block `(bc, br)`, if any.
    pub fn vertex_at_block(&self, bc: i64, br: i64) -> u32 {
        if bc < 0 || br < 0 || bc >= self.cols as i64 || br >= self.rows as i64 {
            return NONE;
        }
        self.vertex_of_block[br as usize * self.cols + bc as usize]
    }

    /// The vertex whose block holds world point `p` (with the grid's origin `origin`), if any.
    pub fn vertex_at(&self, grid: &OccupancyGrid, p: [f64; 2]) -> u32 {
        match grid.world_to_cell(p) {
            Ok(c) => self.vertex_of_block[(c.row / self.k) * self.cols + c.col / self.k],
            Err(_) => NONE,
        }
    }

    /// The neighbours of `v`.
    pub fn neighbors(&self, v: u32) -> impl Iterator<Item = u32> + '_ {
        self.adj[v as usize].iter().copied().filter(|&u| u != NONE)
    }

    /// Whether `u` and `v` are neighbours.
    pub fn adjacent(&self, u: u32, v: u32) -> bool {
        self.adj[u as usize].contains(&v)
    }

    /// The [`Near`] lists of `reach`: built once and kept for the first `reach` asked (a
    /// problem's robots share one), built anew for any other (O(vertices) each time: a caller
    /// that shares one graph between problems of different reaches should keep its own).
    pub fn near(&self, reach: f64) -> Arc<Near> {
        let cached = self.near.get_or_init(|| Arc::new(self.near_lists(reach)));
        if cached.reach == reach {
            Arc::clone(cached)
        } else {
            Arc::new(self.near_lists(reach))
        }
    }

    fn near_lists(&self, reach: f64) -> Near {
        let stencil = self.stencil(reach);
        let mut start = Vec::with_capacity(self.len() + 1);
        let mut list = Vec::new();
        for v in 0..self.len() as u32 {
            start.push(list.len() as u32);
            let (bc, br) = self.block_xy(v);
            let pv = self.point(v);
            for &(dc, dr) in &stencil {
                let u = self.vertex_at_block(bc + dc, br + dr);
                if u != NONE && dist(self.point(u), pv) < reach {
                    list.push(u);
                }
            }
        }
        start.push(list.len() as u32);
        Near { reach, start, list }
    }

    /// Block offsets `(dc, dr)` whose points can lie closer than `reach` metres to a point of
    /// the block at `(0, 0)`: the stencil of conflict look-ups.
    pub fn stencil(&self, reach: f64) -> Vec<(i64, i64)> {
        let m = (reach / self.cell).ceil() as i64 + 1;
        let mut out = Vec::new();
        for dr in -m..=m {
            for dc in -m..=m {
                let gx = (dc.abs() - 1).max(0) as f64 * self.cell;
                let gy = (dr.abs() - 1).max(0) as f64 * self.cell;
                if (gx * gx + gy * gy).sqrt() < reach {
                    out.push((dc, dr));
                }
            }
        }
        out
    }

    /// Breadth-first hop counts from `goal` to every vertex ([`NONE`] where unreachable).
    pub fn hops_to(&self, goal: u32) -> Vec<u32> {
        let mut d = vec![NONE; self.len()];
        if goal == NONE {
            return d;
        }
        d[goal as usize] = 0;
        let mut q = VecDeque::from([goal]);
        while let Some(x) = q.pop_front() {
            for y in self.neighbors(x) {
                if d[y as usize] == NONE {
                    d[y as usize] = d[x as usize] + 1;
                    q.push_back(y);
                }
            }
        }
        d
    }

    /// The block coordinates of vertex `v`.
    pub fn block_xy(&self, v: u32) -> (i64, i64) {
        let b = self.block(v);
        ((b % self.cols) as i64, (b / self.cols) as i64)
    }
}
