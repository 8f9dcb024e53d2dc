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
