//! Execution of a joint plan under delays: a temporal plan graph (Hönig et al., RA-L 2019,
//! "Persistent and robust execution of MAPF schedules in warehouses"; MAPF-POST, ICAPS 2016).
//!
//! The plan's times are dropped; only its order of visits is kept. For every stop `k` of robot
//! `i` and every other robot `j`, [`Schedule::deps`] holds the progress `j` must have made before
//! `i` may start toward that stop: one past the last stop of `j`, visited earlier in the plan,
//! whose point is too close to the stop's point. A robot's *progress* is the index of the last
//! stop it reached, or the number of its stops once it left the building. Since every
//! dependency points to a strictly earlier plan time (the transition rule of [`super::lacam`]),
//! the dependencies form no cycle, and some robot can always move: see `docs/coordination.md`.

use super::graph::CoordGraph;
use super::lacam::{JointPlan, Step};
use crate::geom::dist;

/// The order of visits of a joint plan, for execution.
#[derive(Debug, Clone)]
pub struct Schedule {
    /// Per robot, its stops.
    pub routes: Vec<Vec<Step>>,
    /// `deps[i][k]`: `(j, progress)` pairs that must hold before robot `i` heads for stop `k`.
    pub deps: Vec<Vec<Vec<(u32, u32)>>>,
}

impl Schedule {
    /// The schedule of `plan` for robots of `radii` that keep `margin` between their surfaces.
    pub fn new(graph: &CoordGraph, plan: &JointPlan, radii: &[f64], margin: f64) -> Self {
        let n = plan.routes.len();
        let rmax = radii.iter().copied().fold(0.0, f64::max);
        let stencil = graph.stencil(2.0 * rmax + margin);
        let mut arrivals: Vec<(u32, u32, u32)> = Vec::new(); // (time, robot, stop)
        for (i, route) in plan.routes.iter().enumerate() {
            for (k, st) in route.iter().enumerate() {
                arrivals.push((st.t, i as u32, k as u32));
            }
        }
        arrivals.sort_unstable();
        let mut deps: Vec<Vec<Vec<(u32, u32)>>> = plan
            .routes
            .iter()
            .map(|r| vec![Vec::new(); r.len()])
            .collect();
        // Per block, the latest visit of each robot that stood there: (robot, stop).
        let mut visits: Vec<Vec<(u32, u32)>> = vec![Vec::new(); graph.cols * graph.rows];
        let mut start = 0;
        while start < arrivals.len() {
            let t = arrivals[start].0;
            let mut end = start;
            while end < arrivals.len() && arrivals[end].0 == t {
                end += 1;
            }
            for &(_, i, k) in &arrivals[start..end] {
                let v = plan.routes[i as usize][k as usize].v;
                let pv = graph.point(v);
                let (bc, br) = graph.block_xy(v);
                let mut need = vec![0u32; n];
                for &(dc, dr) in &stencil {
                    let u = graph.vertex_at_block(bc + dc, br + dr);
                    if u == super::graph::NONE {
                        continue;
                    }
                    let pu = graph.point(u);
                    let d = dist(pu, pv);
                    for &(j, m) in &visits[graph.block(u)] {
                        if j != i && d < radii[i as usize] + radii[j as usize] + margin {
                            need[j as usize] = need[j as usize].max(m + 1);
                        }
                    }
                }
                deps[i as usize][k as usize] = need
                    .iter()
                    .enumerate()
                    .filter(|(_, &m)| m > 0)
                    .map(|(j, &m)| (j as u32, m))
                    .collect();
            }
            for &(_, i, k) in &arrivals[start..end] {
                let v = plan.routes[i as usize][k as usize].v;
                let list = &mut visits[graph.block(v)];
                match list.iter_mut().find(|(j, _)| *j == i) {
                    Some(e) => e.1 = k,
                    None => list.push((i, k)),
                }
            }
            start = end;
        }
        Self {
            routes: plan.routes.clone(),
            deps,
        }
    }

    /// The shortest execution the schedule's order allows, in plan steps: every robot drives
    /// at full speed (an edge a step, none for a stop at the vertex it stands on) and waits only
    /// for its dependencies; the longest path of the temporal plan graph. Robot `i` leaves at
    /// its stop `ends[i]` (where the execution sees it out, at or before its last stop): a
    /// dependency on a later progress is met there. `None` if the dependencies held a cycle
    /// (they never do: see the module's documentation).
    pub fn critical_steps(&self, ends: &[usize]) -> Option<u32> {
        const UNSET: u32 = u32::MAX;
        const VISITING: u32 = u32::MAX - 1;
        let mut arrive: Vec<Vec<u32>> = self.routes.iter().map(|r| vec![UNSET; r.len()]).collect();
        // Where progress `p` of robot `j` is reached: its stop `p`, or where it leaves.
        let at = |j: usize, p: u32| (p as usize).min(ends[j]);
        let mut stack: Vec<(usize, usize)> = Vec::new();
        let mut longest = 0;
        for i in 0..self.routes.len() {
            if self.routes[i].is_empty() {
                continue;
            }
            stack.push((i, ends[i]));
            while let Some(&(a, b)) = stack.last() {
                if arrive[a][b] < VISITING {
                    stack.pop();
                    continue;
                }
                let mut prerequisites = Vec::new();
                if b > 0 {
                    prerequisites.push((a, b - 1));
                }
                prerequisites.extend(
                    self.deps[a][b]
                        .iter()
                        .map(|&(j, p)| (j as usize, at(j as usize, p))),
                );
                let missing: Vec<(usize, usize)> = prerequisites
                    .iter()
                    .copied()
                    .filter(|&(j, m)| arrive[j][m] >= VISITING)
                    .collect();
                if missing.iter().any(|&(j, m)| arrive[j][m] == VISITING) {
                    return None;
                }
                if !missing.is_empty() {
                    arrive[a][b] = VISITING;
                    stack.extend(missing);
                    continue;
                }
                stack.pop();
                let depart = prerequisites
                    .iter()
                    .map(|&(j, m)| arrive[j][m])
                    .max()
                    .unwrap_or(0);
                let moves = b > 0 && self.routes[a][b].v != self.routes[a][b - 1].v;
                arrive[a][b] = depart + moves as u32;
            }
            longest = longest.max(arrive[i][ends[i]]);
        }
        Some(longest)
    }

    /// As [`Schedule::critical_steps`], by stepping time: each step every robot moves on to
    /// its next stop when its dependencies allow (a check of the other, for tests).
    pub fn asap_steps(&self, ends: &[usize]) -> Option<u32> {
        let n = self.routes.len();
        let mut progress = vec![0usize; n];
        let mut arrive = vec![0u32; n];
        let mut t = 0;
        loop {
            if (0..n).all(|i| self.routes[i].is_empty() || progress[i] >= ends[i]) {
                return Some(arrive.into_iter().max().unwrap_or(0));
            }
            let before = progress.clone();
            let mut moved = false;
            for i in 0..n {
                if self.routes[i].is_empty() {
                    continue;
                }
                let ok = |p: usize| {
                    self.deps[i][p + 1].iter().all(|&(j, need)| {
                        before[j as usize] >= (need as usize).min(ends[j as usize])
                    })
                };
                // Stops at the vertex it stands on take no time; then one edge a step.
                while progress[i] < ends[i]
                    && self.routes[i][progress[i] + 1].v == self.routes[i][progress[i]].v
                    && ok(progress[i])
                {
                    progress[i] += 1;
                    moved = true;
                }
                if progress[i] < ends[i] && ok(progress[i]) {
                    progress[i] += 1;
                    moved = true;
                    arrive[i] = t + 1;
                }
            }
            if !moved {
                return None;
            }
            t += 1;
        }
    }

    /// Checks that executing in any order the schedule allows never puts two robots on stops
    /// too close together: an exhaustive check, for tests, of the invariant the execution
    /// relies on. Returns the first violating pair `(i, k, j, m)`.
    pub fn check_pairwise(
        &self,
        graph: &CoordGraph,
        radii: &[f64],
        margin: f64,
    ) -> Option<(usize, usize, usize, usize)> {
        // Two visits that conflict must be ordered by a dependency (directly or through the
        // earlier visits of the same robot, which the `max` of `need` covers).
        for (i, ri) in self.routes.iter().enumerate() {
            for (j, rj) in self.routes.iter().enumerate() {
                if i >= j {
                    continue;
                }
                for (k, a) in ri.iter().enumerate() {
                    for (m, b) in rj.iter().enumerate() {
                        let (pa, pb) = (graph.point(a.v), graph.point(b.v));
                        let d = dist(pa, pb);
                        if d >= radii[i] + radii[j] + margin {
                            continue;
                        }
                        let i_after = self.deps[i][k]
                            .iter()
                            .any(|&(x, need)| x as usize == j && need as usize > m);
                        let j_after = self.deps[j][m]
                            .iter()
                            .any(|&(x, need)| x as usize == i && need as usize > k);
                        // Later stops of the same robot inherit the order of earlier ones.
                        let i_after = i_after
                            || (0..k).any(|kk| {
                                self.deps[i][kk]
                                    .iter()
                                    .any(|&(x, need)| x as usize == j && need as usize > m)
                            });
                        let j_after = j_after
                            || (0..m).any(|mm| {
                                self.deps[j][mm]
                                    .iter()
                                    .any(|&(x, need)| x as usize == i && need as usize > k)
                            });
                        if !(i_after || j_after) {
                            return Some((i, k, j, m));
                        }
                    }
                }
            }
        }
        None
    }
}
