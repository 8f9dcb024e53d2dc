//! The controller: follow the policy of the cell under the robot's centre.

use std::collections::VecDeque;

use crate::map::OccupancyGrid;
use crate::plans::GoalPlan;

/// Steering targets from policies, and the way back from inadmissible cells.
pub struct Navigator {
    grid: OccupancyGrid,
    admissible: Vec<bool>,
    /// For every cell, the nearest admissible cell (8-connected BFS over all cells).
    recovery: Vec<u32>,
}

impl Navigator {
    /// A navigator over `grid` whose robots may be where `admissible` is true.
    pub fn new(grid: &OccupancyGrid, admissible: Vec<bool>) -> Self {
        let (w, h) = (grid.width(), grid.height());
        let mut recovery = vec![u32::MAX; w * h];
        let mut q = VecDeque::new();
        for (i, &a) in admissible.iter().enumerate() {
            if a {
                recovery[i] = i as u32;
                q.push_back(i);
            }
        }
        while let Some(x) = q.pop_front() {
            let (c, r) = ((x % w) as i64, (x / w) as i64);
            for (dc, dr) in crate::map::OFFSETS8 {
                let (nc, nr) = (c + dc, r + dr);
                if nc < 0 || nr < 0 || nc >= w as i64 || nr >= h as i64 {
                    continue;
                }
                let y = nr as usize * w + nc as usize;
                if recovery[y] == u32::MAX {
                    recovery[y] = recovery[x];
                    q.push_back(y);
                }
            }
        }
        Self {
            grid: grid.clone(),
            admissible,
            recovery,
        }
    }

    /// The grid.
    pub fn grid(&self) -> &OccupancyGrid {
        &self.grid
    }

    /// Whether flat cell `i` is admissible.
    pub fn admissible(&self, i: usize) -> bool {
        self.admissible[i]
    }

    /// Cell under a point, clamped onto the map.
    pub fn cell_at(&self, p: [f64; 2]) -> usize {
        let [x0, y0, _, _] = self.grid.extent();
        let res = self.grid.resolution();
        let c = (((p[0] - x0) / res).floor().max(0.0) as usize).min(self.grid.width() - 1);
        let r = (((p[1] - y0) / res).floor().max(0.0) as usize).min(self.grid.height() - 1);
        r * self.grid.width() + c
    }

    /// Centre of flat cell `i`.
    pub fn center(&self, i: usize) -> [f64; 2] {
        self.grid.cell_center(self.grid.cell_of(i))
    }

    /// Where the robot at `p` steers for goal `plan`: the centre of the cell the policy's action
    /// leads to; the goal itself once in the goal's cell or next to it; the nearest admissible
    /// cell when the robot is in an inadmissible cell.
    pub fn target(&self, p: [f64; 2], plan: &GoalPlan) -> [f64; 2] {
        let i = self.cell_at(p);
        let g = plan.mdp.goal();
        let res = self.grid.resolution();
        if i == g || dist(p, plan.position) < 1.5 * res {
            return plan.position;
        }
        if !self.admissible[i] {
            let j = self.recovery[i];
            return if j == u32::MAX {
                p
            } else {
                self.center(j as usize)
            };
        }
        match plan.policy.next_cell(i) {
            Some(j) => self.center(j),
            None => plan.position,
        }
    }

    /// The robot's intended path for the next `max_cells` moves: its position, then the centres
    /// of the cells its policy leads through, ending at the goal if it is reached.
    pub fn predicted_path(&self, p: [f64; 2], plan: &GoalPlan, max_cells: usize) -> Vec<[f64; 2]> {
        let mut out = Vec::new();
        self.predicted_path_into(p, plan, max_cells, &mut out);
        out
    }

    /// [`Navigator::predicted_path`] into `out` (cleared first), which keeps its capacity.
    pub fn predicted_path_into(
        &self,
        p: [f64; 2],
        plan: &GoalPlan,
        max_cells: usize,
        out: &mut Vec<[f64; 2]>,
    ) {
        out.clear();
        out.push(p);
        let mut i = self.cell_at(p);
        let g = plan.mdp.goal();
        for _ in 0..max_cells {
            if i == g {
                out.push(plan.position);
                break;
            }
            if !self.admissible[i] {
                let j = self.recovery[i];
                if j == u32::MAX {
                    break;
                }
                i = j as usize;
                out.push(self.center(i));
                continue;
            }
            match plan.policy.next_cell(i) {
                Some(j) if j != i => {
                    i = j;
                    out.push(if j == g {
                        plan.position
                    } else {
                        self.center(j)
                    });
                }
                _ => break,
            }
        }
    }

    /// Breadth-first search (4-connected) from the cell under `from` through admissible cells
    /// where `passable(cell)` holds, for the nearest cell (other than the start) where
    /// `accept(cell)` holds, visiting at most `max_cells`. Returns the cell centres from the
    /// first step to that cell.
    pub fn search(
        &self,
        from: [f64; 2],
        passable: impl Fn(usize) -> bool,
        accept: impl Fn(usize) -> bool,
        max_cells: usize,
    ) -> Option<Vec<[f64; 2]>> {
        let s = self.cell_at(from);
        let mut parent: std::collections::HashMap<usize, usize> = Default::default();
        let mut q = VecDeque::new();
        parent.insert(s, s);
        q.push_back(s);
        while let Some(x) = q.pop_front() {
            if x != s && accept(x) {
                let mut path = vec![self.center(x)];
                let mut y = x;
                while parent[&y] != s {
                    y = parent[&y];
                    path.push(self.center(y));
                }
                path.reverse();
                return Some(path);
            }
            if parent.len() > max_cells {
                return None;
            }
            for y in self.grid.neighbors4(x) {
                if parent.contains_key(&y) || !self.admissible[y] || !passable(y) {
                    continue;
                }
                parent.insert(y, x);
                q.push_back(y);
            }
        }
        None
    }

    /// Marks every cell whose centre lies within `radius` of a point of `path` (the points are
    /// cell centres or closer together than a cell, so stamping discs covers the polyline).
    pub fn stamp(&self, mask: &mut [bool], path: &[[f64; 2]], radius: f64) {
        let res = self.grid.resolution();
        let [x0, y0, _, _] = self.grid.extent();
        let (w, h) = (self.grid.width() as i64, self.grid.height() as i64);
        let k = (radius / res).ceil() as i64 + 1;
        let mut pts: Vec<[f64; 2]> = Vec::with_capacity(path.len() * 2);
        for seg in path.windows(2) {
            let n = (dist(seg[0], seg[1]) / (0.5 * res)).ceil().max(1.0) as usize;
            for t in 0..n {
                let f = t as f64 / n as f64;
                pts.push([
                    seg[0][0] + f * (seg[1][0] - seg[0][0]),
                    seg[0][1] + f * (seg[1][1] - seg[0][1]),
                ]);
            }
        }
        pts.extend(path.last().copied());
        for p in pts {
            let c0 = ((p[0] - x0) / res).floor() as i64;
            let r0 = ((p[1] - y0) / res).floor() as i64;
            for r in (r0 - k).max(0)..(r0 + k + 1).min(h) {
                for c in (c0 - k).max(0)..(c0 + k + 1).min(w) {
                    let i = (r * w + c) as usize;
                    if !mask[i] && dist(self.center(i), p) < radius {
                        mask[i] = true;
                    }
                }
            }
        }
    }
}

pub use crate::geom::dist;

/// Distance from point `p` to the polyline `path`.
pub fn dist_to_path(p: [f64; 2], path: &[[f64; 2]]) -> f64 {
    match path.len() {
        0 => f64::INFINITY,
        1 => dist(p, path[0]),
        _ => path
            .windows(2)
            .map(|s| dist_to_segment(p, s[0], s[1]))
            .fold(f64::INFINITY, f64::min),
    }
}

fn dist_to_segment(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let ab = [b[0] - a[0], b[1] - a[1]];
    let l2 = ab[0] * ab[0] + ab[1] * ab[1];
    if l2 == 0.0 {
        return dist(p, a);
    }
    let t = (((p[0] - a[0]) * ab[0] + (p[1] - a[1]) * ab[1]) / l2).clamp(0.0, 1.0);
    dist(p, [a[0] + t * ab[0], a[1] + t * ab[1]])
}
