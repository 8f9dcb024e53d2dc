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

/// The broad phase's buffers, reused every step.
#[derive(Debug, Default)]
pub(crate) struct BroadPhase {
    /// (bucket, robot), sorted.
    buckets: Vec<((i64, i64), usize)>,
    /// The pairs found (swapped with the state's measured pairs).
    pairs: Vec<(usize, usize)>,
}

/// Rapier's contacts that started in the last step, counted and reported.
pub(crate) fn contacts(
    st: &mut MissionState<'_>,
    rec: &mut dyn Recorder,
    started: &[(ColliderHandle, ColliderHandle)],
) {
    for &(a, b) in started {
        let of = |c: ColliderHandle| st.robots.iter().position(|r| r.collider == c && r.active());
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
    /// Reads positions and updates the per-step measures.
    pub fn measure(&mut self, st: &mut MissionState<'_>) {
        for k in 0..st.robots.len() {
            if !st.robots[k].active() {
                continue;
            }
            let body = &st.world.physics.bodies[st.robots[k].body];
            let t = body.translation();
            let v = body.linvel();
            let p = [t.x as f64, t.y as f64];
            let c = st.world.wall_distance(p) - st.robots[k].radius;
            let r = &mut st.robots[k];
            r.report.path_length_m += dist(p, r.pos);
            r.pos = p;
            r.vel = [v.x as f64, v.y as f64];
            r.wall_clearance = c;
            r.report.min_wall_clearance_m = r.report.min_wall_clearance_m.min(c);
        }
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
        let rmax = st.robots.iter().map(|r| r.radius).fold(0.0, f64::max);
        let reach = st.measure_range() + 2.0 * rmax;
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
