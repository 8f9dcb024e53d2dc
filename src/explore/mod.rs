//! Frontier exploration, independent of missions and Rapier: where the searched part of a
//! building ends ([`frontier_targets`]), and which robot goes to which frontier ([`assign`],
//! by one of two strategies). `docs/exploration.md` has the rules; the mission
//! (`sim::mission::explore`) calls them at every round.
//!
//! - A cell is **searched** once a lidar beam crossed it within the range at which a victim is
//!   seen: a victim there would have been found. A **frontier cell** is a searched cell the
//!   team believes free with a 4-neighbour that is not searched and not believed occupied.
//!   Without a prior, searched and known coincide up to the victim range, so this is Yamauchi's
//!   frontier (known free beside unknown); with a prior (a floor plan, or the map) it is the
//!   edge of where the robots have looked, which a floor plan alone does not move.
//! - Frontier cells are grouped 8-connected; a group of fewer than `min_cells` cells is no
//!   target (explore_lite's `min_frontier_size`). A group's **target** is the cell where a
//!   robot's centre may stand (the planning floor's admissible cells) nearest to the group,
//!   found by a breadth-first search from its cells over free cells up to `reach` metres;
//!   a group with none within reach has no target (it is reported, never driven at).
//! - A target's **gain** is the number of cells within the victim range of it that are not
//!   searched and not believed occupied: what a robot standing there may still see.

pub mod assign;

pub use assign::{assign, Assignment, Candidate};

use std::collections::VecDeque;

/// The planning grid's geometry and what the team believes of each cell.
#[derive(Debug, Clone, Copy)]
pub struct View<'a> {
    /// Columns.
    pub width: usize,
    /// Rows.
    pub height: usize,
    /// Cell side, metres.
    pub resolution: f64,
    /// World position of cell (0, 0)'s lower left corner.
    pub origin: [f64; 2],
    /// Per cell: searched (a beam crossed it within the victim range).
    pub searched: &'a [bool],
    /// Per cell: believed occupied.
    pub occupied: &'a [bool],
    /// Per cell: believed free (known, not occupied).
    pub free: &'a [bool],
    /// Per cell: a robot's centre may stand there (the planning floor).
    pub admissible: &'a [bool],
}

impl View<'_> {
    /// World centre of flat cell `i`.
    pub fn center(&self, i: usize) -> [f64; 2] {
        let (c, r) = (i % self.width, i / self.width);
        [
            self.origin[0] + (c as f64 + 0.5) * self.resolution,
            self.origin[1] + (r as f64 + 0.5) * self.resolution,
        ]
    }

    /// The 4-neighbours of flat cell `i` on the grid.
    pub fn neighbors4(&self, i: usize) -> impl Iterator<Item = usize> + '_ {
        let (w, h) = (self.width, self.height);
        let (c, r) = (i % w, i / w);
        [
            (c > 0).then(|| i - 1),
            (c + 1 < w).then(|| i + 1),
            (r > 0).then(|| i - w),
            (r + 1 < h).then(|| i + w),
        ]
        .into_iter()
        .flatten()
    }

    fn neighbors8(&self, i: usize) -> impl Iterator<Item = usize> + '_ {
        let (w, h) = (self.width as i64, self.height as i64);
        let (c, r) = ((i % self.width) as i64, (i / self.width) as i64);
        (-1..=1)
            .flat_map(move |dr| (-1..=1).map(move |dc| (c + dc, r + dr)))
            .filter(move |&(x, y)| (x, y) != (c, r) && x >= 0 && y >= 0 && x < w && y < h)
            .map(move |(x, y)| (y * w + x) as usize)
    }

    /// Whether cell `i` is a frontier cell.
    pub fn is_frontier(&self, i: usize) -> bool {
        self.searched[i]
            && self.free[i]
            && self
                .neighbors4(i)
                .any(|j| !self.searched[j] && !self.occupied[j])
    }
}

/// A group of frontier cells with the place a robot stands to look past it.
#[derive(Debug, Clone, PartialEq)]
pub struct Target {
    /// The frontier cells of the group.
    pub cells: Vec<usize>,
    /// The admissible cell nearest to the group, where a robot stands.
    pub stand: usize,
    /// Its world centre.
    pub point: [f64; 2],
    /// Cells within the victim range of it not searched and not believed occupied.
    pub gain: usize,
}

/// A frontier group without a place to stand within reach (or below the size limit).
#[derive(Debug, Clone, PartialEq)]
pub struct Unreachable {
    /// World centre of the group's first cell.
    pub at: [f64; 2],
    /// Cells of the group.
    pub cells: usize,
}

/// What the frontier looks like now.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Frontier {
    /// The groups a robot can stand at.
    pub targets: Vec<Target>,
    /// Groups of at least `min_cells` without a place to stand within reach.
    pub unreachable: Vec<Unreachable>,
    /// Groups smaller than `min_cells`.
    pub small: usize,
}

/// The frontier of `view`: its groups of at least `min_cells` cells, each with its target
/// (the admissible cell nearest to it within `reach` metres over free cells) and its gain
/// within `see` metres. Deterministic: groups in order of their first cell. A mission passes
/// as `admissible` the cells its robots can get to ([`stands_reachable_from`]), so that no
/// group's stand is a pocket no robot reaches.
pub fn frontier_targets(view: &View<'_>, min_cells: usize, reach: f64, see: f64) -> Frontier {
    let n = view.width * view.height;
    let mut group = vec![u32::MAX; n];
    let mut out = Frontier::default();
    let mut queue = VecDeque::new();
    for s in 0..n {
        if group[s] != u32::MAX || !view.is_frontier(s) {
            continue;
        }
        let id = s as u32;
        let mut cells = vec![s];
        group[s] = id;
        queue.push_back(s);
        while let Some(i) = queue.pop_front() {
            for j in view.neighbors8(i) {
                if group[j] == u32::MAX && view.is_frontier(j) {
                    group[j] = id;
                    cells.push(j);
                    queue.push_back(j);
                }
            }
        }
        if cells.len() < min_cells.max(1) {
            out.small += 1;
            continue;
        }
        match stand_for(view, &cells, reach) {
            Some(stand) => {
                let point = view.center(stand);
                out.targets.push(Target {
                    gain: gain_at(view, point, see),
                    cells,
                    stand,
                    point,
                });
            }
            None => out.unreachable.push(Unreachable {
                at: view.center(cells[0]),
                cells: cells.len(),
            }),
        }
    }
    out
}

/// The admissible cell nearest (in 4-connected hops over free cells) to any of `cells`, up to
/// `reach` metres; ties by the order of the search.
fn stand_for(view: &View<'_>, cells: &[usize], reach: f64) -> Option<usize> {
    let max_hops = (reach / view.resolution).ceil() as u32;
    let mut hops: std::collections::HashMap<usize, u32> = std::collections::HashMap::new();
    let mut queue = VecDeque::new();
    for &c in cells {
        hops.insert(c, 0);
        queue.push_back(c);
    }
    while let Some(i) = queue.pop_front() {
        if view.admissible[i] {
            return Some(i);
        }
        let h = hops[&i];
        if h >= max_hops {
            continue;
        }
        for j in view.neighbors4(i) {
            if view.free[j] && !hops.contains_key(&j) {
                hops.insert(j, h + 1);
                queue.push_back(j);
            }
        }
    }
    None
}

/// Cells within `see` metres of `p` that are not searched and not believed occupied.
pub fn gain_at(view: &View<'_>, p: [f64; 2], see: f64) -> usize {
    let res = view.resolution;
    let span = (see / res).ceil() as i64 + 1;
    let c0 = ((p[0] - view.origin[0]) / res).floor() as i64;
    let r0 = ((p[1] - view.origin[1]) / res).floor() as i64;
    let mut count = 0;
    for r in (r0 - span).max(0)..=(r0 + span).min(view.height as i64 - 1) {
        for c in (c0 - span).max(0)..=(c0 + span).min(view.width as i64 - 1) {
            let i = r as usize * view.width + c as usize;
            if view.searched[i] || view.occupied[i] {
                continue;
            }
            let q = view.center(i);
            if (q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2) <= see * see {
                count += 1;
            }
        }
    }
    count
}

/// Hop distances (metres) from `from` over admissible cells, 4-connected (`from` itself need
/// not be admissible: a robot may stand where a wall it just saw lies within the inflation
/// distance); infinite where none leads.
pub fn distances_from(view: &View<'_>, from: usize) -> Vec<f64> {
    let n = view.width * view.height;
    let mut d = vec![f64::INFINITY; n];
    if from >= n {
        return d;
    }
    d[from] = 0.0;
    let mut queue = VecDeque::from([from]);
    while let Some(i) = queue.pop_front() {
        for j in view.neighbors4(i) {
            if view.admissible[j] && d[j].is_infinite() {
                d[j] = d[i] + view.resolution;
                queue.push_back(j);
            }
        }
    }
    d
}

/// The cells where a robot coming from any of `sources` can stand: admissible and reachable
/// from one, 4-connected (a source that is not admissible itself is not one). Passed to
/// [`frontier_targets`] as the view's `admissible` cells, it keeps every standing point one
/// the team can get to: the admissible cell nearest to a frontier group may be a pocket cut
/// off by the inflation of the unknown cells beyond it (a passage seen from afar), while a
/// reachable one lies a few cells along the same group. Found on den520d: groups whose
/// stand was such a pocket counted as unreachable, and the search ended with victims not
/// found that the known-map mission rescued.
pub fn stands_reachable_from(view: &View<'_>, sources: &[usize]) -> Vec<bool> {
    let mut reach = reachable_from(view, sources);
    for (r, &a) in reach.iter_mut().zip(view.admissible) {
        *r &= a;
    }
    reach
}

/// The admissible cells reachable, 4-connected, from any of `sources` (which need not be
/// admissible themselves).
pub fn reachable_from(view: &View<'_>, sources: &[usize]) -> Vec<bool> {
    let n = view.width * view.height;
    let mut seen = vec![false; n];
    let mut queue: VecDeque<usize> = sources.iter().copied().filter(|&s| s < n).collect();
    for &s in &queue {
        seen[s] = true;
    }
    while let Some(i) = queue.pop_front() {
        for j in view.neighbors4(i) {
            if view.admissible[j] && !seen[j] {
                seen[j] = true;
                queue.push_back(j);
            }
        }
    }
    seen
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A view of a `w` x `h` grid of 1 m cells at the origin.
    fn unit_view<'a>(
        w: usize,
        h: usize,
        searched: &'a [bool],
        occupied: &'a [bool],
        free: &'a [bool],
        admissible: &'a [bool],
    ) -> View<'a> {
        View {
            width: w,
            height: h,
            resolution: 1.0,
            origin: [0.0, 0.0],
            searched,
            occupied,
            free,
            admissible,
        }
    }

    /// A 6x3 floor searched on its left half, free everywhere, admissible everywhere.
    #[test]
    fn the_frontier_is_the_edge_of_the_searched_part_and_its_target_stands_on_it() {
        let (w, h) = (6, 3);
        let searched: Vec<bool> = (0..w * h).map(|i| i % w < 3).collect();
        let occupied = vec![false; w * h];
        let free = vec![true; w * h];
        let admissible = vec![true; w * h];
        let view = unit_view(w, h, &searched, &occupied, &free, &admissible);
        let f = frontier_targets(&view, 1, 3.0, 10.0);
        assert_eq!(f.targets.len(), 1);
        let t = &f.targets[0];
        assert_eq!(t.cells, vec![2, 8, 14]);
        assert_eq!(t.stand, 2);
        assert_eq!(t.gain, 9, "the unsearched right half");
        // Too small a group is no target.
        let f = frontier_targets(&view, 4, 3.0, 10.0);
        assert!(f.targets.is_empty() && f.small == 1);
        // Nowhere to stand within reach: reported, not a target.
        let none = vec![false; w * h];
        let view = View {
            admissible: &none,
            ..view
        };
        let f = frontier_targets(&view, 1, 3.0, 10.0);
        assert!(f.targets.is_empty());
        assert_eq!(f.unreachable.len(), 1);
    }

    /// Regression (den520d, `bench explore`): a frontier group's nearest admissible cell is a
    /// pocket cut off from the robots; the stand must be the reachable one along the group.
    #[test]
    fn a_frontier_group_stands_where_the_team_can_get_to() {
        let (w, h) = (9, 3);
        let at = |c: usize, r: usize| r * w + c;
        // Searched and free up to column 5, unknown beyond: the frontier is column 5.
        let searched: Vec<bool> = (0..w * h).map(|i| i % w <= 5).collect();
        let free = searched.clone();
        let occupied = vec![false; w * h];
        // Admissible: columns 0-2 and (3, 2), reachable from the robot at (0, 1); and a pocket
        // at (4, 0), one hop from the frontier, joined to nothing.
        let mut admissible = vec![false; w * h];
        for r in 0..h {
            for c in 0..3 {
                admissible[at(c, r)] = true;
            }
        }
        admissible[at(3, 2)] = true;
        admissible[at(4, 0)] = true;
        let view = unit_view(w, h, &searched, &occupied, &free, &admissible);
        let plain = frontier_targets(&view, 1, 4.0, 10.0);
        assert_eq!(plain.targets.len(), 1);
        assert_eq!(
            plain.targets[0].stand,
            at(4, 0),
            "the fixture's trap: the pocket is nearest"
        );
        let stands = stands_reachable_from(&view, &[at(0, 1)]);
        assert!(!stands[at(4, 0)] && stands[at(3, 2)] && stands[at(0, 1)]);
        let f = frontier_targets(
            &View {
                admissible: &stands,
                ..view
            },
            1,
            4.0,
            10.0,
        );
        assert_eq!(f.targets.len(), 1);
        assert_eq!(
            f.targets[0].stand,
            at(3, 2),
            "the reachable stand along the group"
        );
        assert_eq!(f.targets[0].cells, plain.targets[0].cells);
        // A source that is not admissible is no stand.
        let stands = stands_reachable_from(&view, &[at(7, 1)]);
        assert!(
            stands.iter().all(|&s| !s),
            "(7, 1) joins no admissible cell"
        );
    }

    #[test]
    fn occupied_cells_beside_a_searched_cell_make_no_frontier() {
        let (w, h) = (3, 1);
        let searched = vec![true, false, false];
        let occupied = vec![false, true, false];
        let free = vec![true, false, true];
        let admissible = vec![true, false, false];
        let view = unit_view(w, h, &searched, &occupied, &free, &admissible);
        assert!(!view.is_frontier(0));
        assert!(frontier_targets(&view, 1, 3.0, 10.0).targets.is_empty());
    }
}
