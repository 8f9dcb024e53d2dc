//! Phase 7 of a tick, after each physics step: contacts (Rapier's collision events), positions
//! and velocities read back, path lengths, wall clearances (exact, against the colliders), and
//! the separation of every pair of robots the broad phase keeps (parry's distance query).

use parry2d::query;
use parry2d::shape::Ball;
use rapier2d::prelude::ColliderHandle;

use super::state::MissionState;
use crate::sim::controller::dist;
use crate::sim::recorder::Recorder;
use crate::sim::EventKind;

/// The broad phase's buffers, reused every step, and what the last full measure found.
#[derive(Debug, Default)]
pub(crate) struct BroadPhase {
    /// (bucket, robot), sorted.
    buckets: Vec<((i64, i64), usize)>,
    /// The pairs found (swapped with the state's measured pairs).
    pairs: Vec<(usize, usize)>,
    /// Per robot, where its wall clearance was last computed exactly, and that clearance
    /// (`None`: not yet, or it was not under control then).
    walls_at: Vec<Option<([f64; 2], f64)>>,
    /// Per robot, its position and whether it was under control at the last full measure.
    full_at: Vec<([f64; 2], bool)>,
    /// Per robot, how far it is from there.
    moved: Vec<f64>,
    /// Every step measured whole (the reference the bounded steps are tested against).
    #[cfg(test)]
    pub always_exact: bool,
}

/// Slack of the bounds that let a physics step inside a control tick skip an exact query
/// (metres): far more than the error of parry's single-precision distances at the
/// coordinates of any map the scenario accepts, far less than anything the measures resolve.
const BOUND_SLACK: f64 = 0.01;

/// Rapier's contacts that started in the last step, counted and reported.
pub(crate) fn contacts(
    st: &mut MissionState<'_>,
    rec: &mut dyn Recorder,
    started: &[(ColliderHandle, ColliderHandle)],
) {
    for &(a, b) in started {
        // A trapped robot keeps its disc (a contact with it is one between robots); a failed
        // robot's body is gone, its disc rubble.
        let of = |c: ColliderHandle| st.robots.iter().position(|r| r.collider == c && r.inside());
        match (of(a), of(b)) {
            (Some(i), Some(j)) => {
                st.measures.robot_contacts += 1;
                st.emit(
                    rec,
                    EventKind::RobotContact {
                        a: i.min(j),
                        b: i.max(j),
                    },
                );
            }
            (Some(i), None) | (None, Some(i)) => {
                st.robots[i].report.wall_contacts += 1;
                st.emit(rec, EventKind::WallContact { robot: i });
            }
            (None, None) => {}
        }
    }
}

impl BroadPhase {
    /// Reads positions and updates every per-step measure exactly: each robot's wall clearance,
    /// the separation of every pair the broad phase keeps (what the coordinators and the frame
    /// read), and the smallest of each so far.
    pub fn measure(&mut self, st: &mut MissionState<'_>) {
        self.read_bodies(st);
        let n = st.robots.len();
        self.walls_at.resize(n, None);
        for k in 0..n {
            if st.robots[k].active() {
                self.exact_wall(st, k);
            } else {
                self.walls_at[k] = None;
            }
        }
        self.measure_pairs(st);
        self.full_at.clear();
        self.full_at
            .extend(st.robots.iter().map(|r| (r.pos, r.active())));
    }

    /// The measures of a physics step inside a control tick, whose only readers are the run's
    /// smallest wall clearance and separation (the coordinators and the frame read the measures
    /// of a tick's last step, which [`BroadPhase::measure`] takes). A clearance or a separation
    /// is queried exactly only where it could set a new smallest value: a disc that moved `d`
    /// since its clearance `c` was computed is at least `c - d` from the walls, and two discs
    /// that moved `d_i` and `d_j` since the last full measure are at least `s - d_i - d_j`
    /// apart if they were `s` then, and at least the measuring range less `d_i + d_j` if the
    /// broad phase did not keep them (their centres were `reach` apart, the range plus the two
    /// largest radii). Each bound less [`BOUND_SLACK`] is compared, so the smallest
    /// values, and so the report, are the same bit for bit as with an exact query every step
    /// (and are: the golden missions).
    pub fn measure_inner(&mut self, st: &mut MissionState<'_>) {
        self.read_bodies(st);
        let n = st.robots.len();
        let unchanged =
            self.full_at.len() == n && (0..n).all(|k| self.full_at[k].1 == st.robots[k].active());
        #[cfg(test)]
        let unchanged = unchanged && !self.always_exact;
        if !unchanged {
            return self.measure(st);
        }
        for k in 0..n {
            if !st.robots[k].active() {
                continue;
            }
            let least = st.robots[k].report.min_wall_clearance_m;
            let may_lower = self.walls_at[k]
                .is_none_or(|(at, c)| c - dist(at, st.robots[k].pos) - BOUND_SLACK <= least);
            if may_lower {
                self.exact_wall(st, k);
            }
        }
        self.moved.clear();
        self.moved
            .extend((0..n).map(|k| dist(self.full_at[k].0, st.robots[k].pos)));
        let moved = &self.moved;
        let Some(least) = st.measures.min_separation else {
            return self.measure_pairs(st);
        };
        // Pairs the last full measure left out were `reach` apart centre to centre, so at
        // least the measuring range apart surface to surface.
        let farthest = moved.iter().fold(0.0, |a: f64, &b| a.max(b));
        if st.measure_range() - 2.0 * farthest - BOUND_SLACK <= least {
            return self.measure_pairs(st);
        }
        let mut least = least;
        for &(i, j) in &st.measures.measured {
            let Some(s) = st.measures.separations[i * n + j] else {
                continue;
            };
            if s - moved[i] - moved[j] - BOUND_SLACK > least {
                continue;
            }
            if let Some(d) = compute_separation(st, i, j) {
                least = least.min(d);
            }
        }
        st.measures.min_separation = Some(least);
    }

    /// Positions, velocities and path lengths from the bodies.
    fn read_bodies(&mut self, st: &mut MissionState<'_>) {
        for k in 0..st.robots.len() {
            if !st.robots[k].active() {
                continue;
            }
            let body = &st.world.physics.bodies[st.robots[k].body];
            let t = body.translation();
            let v = body.linvel();
            let p = [t.x as f64, t.y as f64];
            let r = &mut st.robots[k];
            r.report.path_length_m += dist(p, r.pos);
            r.pos = p;
            r.vel = [v.x as f64, v.y as f64];
        }
    }

    /// Robot `k`'s wall clearance, exactly (against the colliders), and the smallest so far.
    fn exact_wall(&mut self, st: &mut MissionState<'_>, k: usize) {
        let p = st.robots[k].pos;
        let c = st.world.wall_distance(p) - st.robots[k].radius;
        let r = &mut st.robots[k];
        r.wall_clearance = c;
        r.report.min_wall_clearance_m = r.report.min_wall_clearance_m.min(c);
        self.walls_at[k] = Some((p, c));
    }

    /// The separation of every pair the broad phase keeps, into the state's matrix, and the
    /// smallest so far.
    fn measure_pairs(&mut self, st: &mut MissionState<'_>) {
        let n = st.robots.len();
        let m = &mut st.measures;
        for &(i, j) in &m.measured {
            m.separations[i * n + j] = None;
            m.separations[j * n + i] = None;
        }
        self.near_pairs(st);
        for &(i, j) in &self.pairs {
            let d = compute_separation(st, i, j);
            let m = &mut st.measures;
            m.separations[i * n + j] = d;
            m.separations[j * n + i] = d;
            if let Some(d) = d {
                m.min_separation = Some(m.min_separation.map_or(d, |x: f64| x.min(d)));
            }
        }
        std::mem::swap(&mut st.measures.measured, &mut self.pairs);
    }

    /// The broad phase: pairs of robots under control whose centres lie within the measuring
    /// range plus both radii, found through buckets of that size (no all-pairs work), sorted,
    /// into `self.pairs`.
    fn near_pairs(&mut self, st: &MissionState<'_>) {
        let reach = reach(st);
        let key = |p: [f64; 2]| ((p[0] / reach).floor() as i64, (p[1] / reach).floor() as i64);
        self.buckets.clear();
        self.buckets.extend(
            st.robots
                .iter()
                .enumerate()
                .filter(|(_, r)| r.active())
                .map(|(k, r)| (key(r.pos), k)),
        );
        self.buckets.sort_unstable();
        self.pairs.clear();
        for x in 0..self.buckets.len() {
            let ((cx, cy), i) = self.buckets[x];
            for dx in -1..=1 {
                for dy in -1..=1 {
                    let b = (cx + dx, cy + dy);
                    let from = self.buckets.partition_point(|e| e.0 < b);
                    for &(bk, j) in &self.buckets[from..] {
                        if bk != b {
                            break;
                        }
                        if i < j && dist(st.robots[i].pos, st.robots[j].pos) < reach {
                            self.pairs.push((i, j));
                        }
                    }
                }
            }
        }
        self.pairs.sort_unstable();
    }
}

/// Centre distance below which the broad phase keeps a pair: the measuring range plus both
/// radii (the largest).
fn reach(st: &MissionState<'_>) -> f64 {
    let rmax = st.robots.iter().map(|r| r.radius).fold(0.0, f64::max);
    st.measure_range() + 2.0 * rmax
}

/// Surface-to-surface distance of two robots under control (parry's distance query).
fn compute_separation(st: &MissionState<'_>, i: usize, j: usize) -> Option<f64> {
    let (a, b) = (&st.robots[i], &st.robots[j]);
    if !a.active() || !b.active() {
        return None;
    }
    let pose = |p: [f64; 2]| {
        parry2d::math::Pose::from_translation(parry2d::math::Vector::new(p[0] as f32, p[1] as f32))
    };
    query::distance(
        &pose(a.pos),
        &Ball::new(a.radius as f32),
        &pose(b.pos),
        &Ball::new(b.radius as f32),
    )
    .ok()
    .map(|d| d.distance as f64)
}

#[cfg(test)]
mod tests {
    use crate::generate::family::{generate, Family};
    use crate::plans::Plans;
    use crate::scenario::Scenario;
    use crate::sim::{Mission, MissionOptions, NoopRecorder};

    /// The report of a mission, its wall time left out, with each step inside a control tick
    /// measured within bounds (the default) or whole.
    fn report(scn: &Scenario, plans: &Plans, seed: u64, exact: bool) -> serde_json::Value {
        let opts = MissionOptions {
            seed: Some(seed),
            ..Default::default()
        };
        let mut m = Mission::new(scn, plans, opts);
        m.buf.broad.always_exact = exact;
        let mut v = serde_json::to_value(m.run(&mut NoopRecorder)).unwrap();
        v.as_object_mut().unwrap().remove("wall_time_s");
        v
    }

    /// The bounded steps give the report of an exact query every step, bit for bit: on crowds
    /// (robots near each other, leaving through the exits), corridors (near the walls) and the
    /// paper's scenario (the reactive rule reads the separations).
    #[test]
    fn bounded_steps_measure_as_exact_ones() {
        let mut scenarios = vec![Scenario::paper().unwrap()];
        for (family, seed, n) in [
            (Family::Crowd, 3, 16),
            (Family::Corridor, 5, 8),
            (Family::Rooms, 2, 8),
        ] {
            scenarios.push(generate(family, seed, n).unwrap().scenario().unwrap());
        }
        for scn in &scenarios {
            let plans = Plans::solve(scn).unwrap();
            for seed in [1, 2] {
                let bounded = report(scn, &plans, seed, false);
                assert_eq!(bounded, report(scn, &plans, seed, true), "{}", scn.name);
                assert!(bounded["min_separation_m"].as_f64().is_some() || scn.robots.len() < 2);
            }
        }
    }
}
