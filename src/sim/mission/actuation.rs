//! Phase 5 of a tick: from command to body. Actuation noise perturbs each command (the
//! Gaussian model), the collision monitor (`sim.safety`, [`crate::sim::safety`]) limits it
//! against the walls and the other discs, and the result becomes the body's velocity.

use super::state::MissionState;
use crate::sim::safety::{self, Obstacle};
use crate::sim::YieldStatus;
use rapier2d::prelude::{Real, Vector};

/// Buffers of the phase, reused every tick.
#[derive(Debug, Default)]
pub(crate) struct Actuation {
    noisy: Vec<[f64; 2]>,
    /// Per robot, the robots the broad phase measured it against.
    near: Vec<Vec<usize>>,
    obstacles: Vec<Obstacle>,
}

impl Actuation {
    /// Phase 5: `commands` (one per robot) through noise and the collision monitor into the
    /// bodies of the robots under control; time spent yielding is counted.
    pub fn actuate(
        &mut self,
        st: &mut MissionState<'_>,
        commands: &[[f64; 2]],
        probe: &mut dyn super::Probe,
    ) {
        let n = st.robots.len();
        self.noisy.clear();
        self.noisy.resize(n, [0.0, 0.0]);
        for k in 0..n {
            if st.robots[k].active() {
                self.noisy[k] = st.noise.perturb(commands[k]);
            }
        }
        if st.scn.sim.safety {
            self.monitor(st);
        }
        let tick = st.tick_seconds();
        // Rapier's body writes record the body in its list of modified bodies, which each step
        // takes: the list grows anew every tick (Rapier's allocation, told to the probe).
        probe.rapier(true);
        for k in 0..n {
            if !st.robots[k].active() {
                continue;
            }
            let v = self.noisy[k];
            if let Some(body) = st.world.physics.bodies.get_mut(st.robots[k].body) {
                body.set_linvel(Vector::new(v[0] as Real, v[1] as Real), true);
            }
        }
        probe.rapier(false);
        for k in 0..n {
            if st.robots[k].active() && st.robots[k].status() != YieldStatus::Driving {
                st.robots[k].report.yield_time_s += tick;
            }
        }
    }

    /// The collision monitor on every noisy command, robot by robot (each against the others'
    /// discs grown by their travel in the tick, their commands as limited so far).
    fn monitor(&mut self, st: &mut MissionState<'_>) {
        let n = st.robots.len();
        let tick = st.tick_seconds();
        // Sized once for every other robot, so that a crowd forming later allocates nothing.
        self.near.resize_with(n, || Vec::with_capacity(n));
        self.obstacles.reserve(n);
        for l in &mut self.near {
            l.clear();
        }
        for &(i, j) in &st.measures.measured {
            self.near[i].push(j);
            self.near[j].push(i);
        }
        for k in 0..n {
            if !st.robots[k].active() {
                continue;
            }
            self.obstacles.clear();
            for &j in &self.near[k] {
                if st.robots[j].active() {
                    let v = self.noisy[j];
                    self.obstacles.push(Obstacle {
                        centre: st.robots[j].pos,
                        radius: st.robots[j].radius + (v[0] * v[0] + v[1] * v[1]).sqrt() * tick,
                    });
                }
            }
            let r = &st.robots[k];
            let limited = safety::limit(
                &st.world,
                r.pos,
                r.radius,
                self.noisy[k],
                tick,
                &self.obstacles,
            );
            // A slip lasts until the robot enters a new cell; held by the monitor it never
            // would, so the slip ends when the monitor stops it.
            let (a, b) = (
                limited[0].hypot(limited[1]),
                self.noisy[k][0].hypot(self.noisy[k][1]),
            );
            if st.robots[k].slip_turn != 0 && a < 0.5 * b {
                st.robots[k].slip_turn = 0;
            }
            self.noisy[k] = limited;
        }
    }
}
