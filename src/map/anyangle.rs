//! Any-angle shortest paths over a grid's admissible cells (Theta*: Nash, Daniel, Koenig and
//! Felner, AAAI 2007), the reference a robot's driven path is measured against (`bench coord`).
//!
//! A path is a polyline whose segments pass through no inadmissible cell's interior (touching
//! an edge or a corner is allowed). Theta* searches the 8-connected cells and, when a cell's
//! parent sees a neighbour, links the neighbour to that parent directly; its paths are feasible
//! (an upper bound on the true any-angle shortest path) and on grids with random obstacles
//! within about one percent of it (Nash et al., JAIR 2010, on 100 x 100 and 500 x 500 grids).

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use super::OccupancyGrid;

/// A node of the open list, smallest `f` first (ties: the cell index, for a fixed order).
#[derive(PartialEq)]
struct Open {
    f: f64,
    cell: usize,
}

impl Eq for Open {}

impl Ord for Open {
    fn cmp(&self, other: &Self) -> Ordering {
        other
            .f
            .total_cmp(&self.f)
            .then_with(|| other.cell.cmp(&self.cell))
    }
}

impl PartialOrd for Open {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

/// The length of Theta*'s path from `from` to `to` (world points in admissible cells) over the
/// cells `admissible` marks, its vertices the cells' corners (so that a path bends at an
/// obstacle's corner, as in Nash et al.); `None` when either point is off them or no path
/// joins them.
pub fn theta_star_length(
    grid: &OccupancyGrid,
    admissible: &[bool],
    from: [f64; 2],
    to: [f64; 2],
) -> Option<f64> {
    let (w, h) = (grid.width(), grid.height());
    let (o, s) = (grid.origin(), grid.resolution());
    let start_cell = grid.world_to_cell(from).ok()?;
    let goal_cell = grid.world_to_cell(to).ok()?;
    if !admissible[grid.index(start_cell)] || !admissible[grid.index(goal_cell)] {
        return None;
    }
    // Nodes: the (w + 1) x (h + 1) corners, then the start and the goal.
    let corners = (w + 1) * (h + 1);
    let (start, goal) = (corners, corners + 1);
    let pos = |i: usize| {
        if i == start {
            from
        } else if i == goal {
            to
        } else {
            [
                o[0] + (i % (w + 1)) as f64 * s,
                o[1] + (i / (w + 1)) as f64 * s,
            ]
        }
    };
    let cell_corners = |c: super::CellIndex| {
        let k = c.row * (w + 1) + c.col;
        [k, k + 1, k + w + 1, k + w + 2]
    };
    let goal_corners = cell_corners(goal_cell);
    let d = |a: [f64; 2], b: [f64; 2]| (a[0] - b[0]).hypot(a[1] - b[1]);
    let sees = |a: usize, b: usize| line_of_sight(grid, admissible, pos(a), pos(b));
    let mut g = vec![f64::INFINITY; corners + 2];
    let mut parent = vec![usize::MAX; corners + 2];
    let mut closed = vec![false; corners + 2];
    let mut open = BinaryHeap::new();
    g[start] = 0.0;
    parent[start] = start;
    open.push(Open {
        f: d(from, to),
        cell: start,
    });
    let mut next = Vec::with_capacity(9);
    while let Some(Open { cell: x, .. }) = open.pop() {
        if x == goal {
            return Some(g[goal]);
        }
        if closed[x] {
            continue;
        }
        closed[x] = true;
        next.clear();
        if x == start {
            next.extend(cell_corners(start_cell));
            next.push(goal);
        } else {
            let (c, r) = ((x % (w + 1)) as i64, (x / (w + 1)) as i64);
            for (dc, dr) in crate::map::OFFSETS8 {
                let (nc, nr) = (c + dc, r + dr);
                if nc >= 0 && nr >= 0 && nc <= w as i64 && nr <= h as i64 {
                    next.push(nr as usize * (w + 1) + nc as usize);
                }
            }
            if goal_corners.contains(&x) {
                next.push(goal);
            }
        }
        for &n in &next {
            if closed[n] {
                continue;
            }
            let px = parent[x];
            let (cand, par) = if sees(px, n) {
                (g[px] + d(pos(px), pos(n)), px)
            } else if sees(x, n) {
                (g[x] + d(pos(x), pos(n)), x)
            } else {
                continue;
            };
            if cand < g[n] {
                g[n] = cand;
                parent[n] = par;
                open.push(Open {
                    f: cand + d(pos(n), to),
                    cell: n,
                });
            }
        }
    }
    None
}

/// Whether the segment `a b` lies in the union of the admissible cells' closed squares: cut at
/// every grid line it crosses, each piece's midpoint is inside an admissible cell, or on a grid
/// line beside one (a piece along a line between two inadmissible cells is not).
pub fn line_of_sight(grid: &OccupancyGrid, admissible: &[bool], a: [f64; 2], b: [f64; 2]) -> bool {
    let (o, s) = (grid.origin(), grid.resolution());
    let (w, h) = (grid.width() as i64, grid.height() as i64);
    let fa = [(a[0] - o[0]) / s, (a[1] - o[1]) / s];
    let fb = [(b[0] - o[0]) / s, (b[1] - o[1]) / s];
    let open =
        |c: i64, r: i64| c >= 0 && r >= 0 && c < w && r < h && admissible[(r * w + c) as usize];
    let mut ts = vec![0.0, 1.0];
    for axis in 0..2 {
        let (lo, hi) = (fa[axis].min(fb[axis]), fa[axis].max(fb[axis]));
        let d = fb[axis] - fa[axis];
        if d == 0.0 {
            continue;
        }
        let mut k = lo.floor() + 1.0;
        while k < hi {
            ts.push((k - fa[axis]) / d);
            k += 1.0;
        }
    }
    ts.sort_by(f64::total_cmp);
    const ON_LINE: f64 = 1e-9;
    for pair in ts.windows(2) {
        if pair[1] - pair[0] <= 1e-12 {
            continue;
        }
        let t = 0.5 * (pair[0] + pair[1]);
        let m = [fa[0] + t * (fb[0] - fa[0]), fa[1] + t * (fb[1] - fa[1])];
        let on = [
            (m[0] - m[0].round()).abs() < ON_LINE,
            (m[1] - m[1].round()).abs() < ON_LINE,
        ];
        let ok = match on {
            [false, false] => open(m[0].floor() as i64, m[1].floor() as i64),
            [true, false] => {
                let (k, r) = (m[0].round() as i64, m[1].floor() as i64);
                open(k - 1, r) || open(k, r)
            }
            [false, true] => {
                let (c, k) = (m[0].floor() as i64, m[1].round() as i64);
                open(c, k - 1) || open(c, k)
            }
            [true, true] => {
                let (c, r) = (m[0].round() as i64, m[1].round() as i64);
                open(c - 1, r - 1) || open(c, r - 1) || open(c - 1, r) || open(c, r)
            }
        };
        if !ok {
            return false;
        }
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::map::{Cell, OccupancyGrid};

    /// A grid of 1 m cells from rows of `#` (inadmissible) and `.`, top row first.
    fn grid(rows: &[&str]) -> (OccupancyGrid, Vec<bool>) {
        let h = rows.len();
        let w = rows[0].len();
        let mut adm = vec![true; w * h];
        for (k, row) in rows.iter().enumerate() {
            let r = h - 1 - k;
            for (c, ch) in row.chars().enumerate() {
                adm[r * w + c] = ch != '#';
            }
        }
        let cells = adm
            .iter()
            .map(|&a| if a { Cell::Free } else { Cell::Occupied })
            .collect();
        let g = OccupancyGrid::new(w, h, 1.0, [0.0, 0.0], cells).expect("grid");
        (g, adm)
    }

    /// Line of sight against dense sampling of the segment: a sample is inside when some
    /// admissible cell's closed square holds it.
    #[test]
    fn line_of_sight_agrees_with_sampling() {
        let (g, adm) = grid(&[
            "..........",
            "...#......",
            "......#...",
            "..#.......",
            ".......#..",
            "....#.....",
            "..........",
        ]);
        let mut seed = 7u64;
        let mut rnd = |hi: f64| {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((seed >> 11) as f64 / (1u64 << 53) as f64) * hi
        };
        let (mut blocked, mut missed) = (0, 0);
        for _ in 0..4000 {
            let a = [rnd(10.0), rnd(7.0)];
            let b = [rnd(10.0), rnd(7.0)];
            let n = 20_000;
            let sampled = (0..=n).all(|k| {
                let t = k as f64 / n as f64;
                let p = [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])];
                let (c, r) = (p[0].floor() as i64, p[1].floor() as i64);
                (c - 1..=c).any(|cc| {
                    (r - 1..=r).any(|rr| {
                        (0..10).contains(&cc)
                            && (0..7).contains(&rr)
                            && adm[(rr * 10 + cc) as usize]
                            && p[0] >= cc as f64
                            && p[0] <= (cc + 1) as f64
                            && p[1] >= rr as f64
                            && p[1] <= (rr + 1) as f64
                    })
                })
            });
            let exact = line_of_sight(&g, &adm, a, b);
            // Sampling can miss a sliver of a cell the segment only grazes, never the reverse.
            assert!(
                !exact || sampled,
                "{a:?} -> {b:?}: sees, but a sample is blocked"
            );
            blocked += !exact as usize;
            missed += (sampled && !exact) as usize;
        }
        assert!(blocked > 500, "{blocked}");
        // A sliver thinner than a sample's step is rare.
        assert!(missed < 40, "{missed}");
    }

    /// Around a wall: Theta*'s path hugs its end (the exact shortest path is two segments
    /// through the wall's corner), and on an open grid it is the straight line.
    #[test]
    fn theta_star_paths() {
        let (g, adm) = grid(&[
            "..........",
            "..........",
            ".....#....",
            ".....#....",
            ".....#....",
            "..........",
        ]);
        // Above the wall, in the open.
        let straight = theta_star_length(&g, &adm, [0.5, 4.5], [9.5, 5.5]).unwrap();
        assert!((straight - 9.0f64.hypot(1.0)).abs() < 1e-9, "{straight}");
        let around = theta_star_length(&g, &adm, [2.5, 2.5], [8.5, 2.5]).unwrap();
        // The wall fills x in [5, 6], y in [1, 4]: the shortest path passes its two top (or
        // bottom) corners, 2 * hypot(2.5, 1.5) + 1.
        let exact = 2.0 * 2.5f64.hypot(1.5) + 1.0;
        assert!((around - exact).abs() < 1e-9, "{around} vs {exact}");
        let (g, adm) = grid(&["..#..", "..#..", "..#.."]);
        assert_eq!(theta_star_length(&g, &adm, [0.5, 0.5], [4.5, 0.5]), None);
    }
}
