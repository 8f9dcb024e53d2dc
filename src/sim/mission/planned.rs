//! Execution of the joint plan ([`crate::coord`]) in the mission: each robot drives from stop
//! to stop of its planned route, and heads for its next stop only when the schedule allows it
//! (every robot planned near that stop before it has moved on) and parry's distance query
//! finds the disc at that stop clear of those robots' discs.

use std::sync::Arc;

use parry2d::query;
use parry2d::shape::Ball;

use super::super::controller::dist;
use super::super::recorder::Recorder;
use super::super::{EventKind, Phase, YieldStatus};
use super::{unit, Mission};
use crate::coord::{CoordError, Coordination, GoalInput, RobotInput};
use crate::scenario::{ModelKind, Plans, Scenario};

/// Surface gap (metres) that parry must measure between a robot's disc at its next stop and the
/// disc of every robot scheduled there before it, on top of the schedule's order.
pub const CLEAR_GAP: f64 = 0.15;

/// The state of a plan's execution.
pub(crate) struct Execution {
    pub coord: Arc<Coordination>,
    /// Per robot, the index of the last stop reached (the number of stops once it left).
    pub progress: Vec<u32>,
    /// Per robot, whether it was allowed to head for its next stop and has not reached it yet.
    pub going: Vec<bool>,
}

impl Execution {
    pub fn new(coord: Arc<Coordination>) -> Self {
        let n = coord.schedule.routes.len();
        Self {
            coord,
            progress: vec![0; n],
            going: vec![false; n],
        }
    }
}

/// Plans the scenario's robots together from their starts (see [`Coordination::plan`]).
pub fn plan_coordination(scn: &Scenario, plans: &Plans) -> Result<Coordination, CoordError> {
    let admissible = scn.admissible_mask();
    let sign = match scn.planner.model {
        ModelKind::Paper => -1.0,
        ModelKind::Shortest => 1.0,
    };
    let costs: Vec<Vec<f64>> = plans
        .victims
        .iter()
        .chain(plans.exits.iter())
        .map(|g| g.solution.values.iter().map(|v| sign * v).collect())
        .collect();
    let goals: Vec<GoalInput<'_>> = plans
        .victims
        .iter()
        .chain(plans.exits.iter())
        .zip(&costs)
        .map(|(g, c)| GoalInput {
            name: &g.name,
            position: g.position,
            cost: c,
        })
        .collect();
    let robots: Vec<RobotInput> = scn
        .robots
        .iter()
        .map(|r| RobotInput {
            name: r.name.clone(),
            position: r.start,
            radius: r.radius,
            victim: r.victim,
            exit: scn.victims.len() + r.exit,
            carrying: false,
            rank: scn
                .sim
                .priority
                .iter()
                .position(|n| n == &r.name)
                .unwrap_or(usize::MAX),
        })
        .collect();
    let cfg = crate::coord::CoordConfig {
        margin: scn.sim.coord_margin,
        ..Default::default()
    };
    Coordination::plan(&scn.grid, &admissible, &goals, &robots, cfg)
}

impl Mission<'_> {
    /// Arrival tolerance at a stop, metres.
    fn stop_tolerance(&self, ex: &Execution) -> f64 {
        (0.6 * ex.coord.graph.cell).min(0.3)
    }

    /// The first robot that robot `i` must still wait for before heading for stop `k`.
    fn blocker(&self, ex: &Execution, i: usize, k: usize) -> Option<usize> {
        let sched = &ex.coord.schedule;
        let deps = sched.deps[i].get(k)?;
        let q = ex.coord.graph.point(sched.routes[i][k].v);
        for &(j, need) in deps {
            let j = j as usize;
            if ex.progress[j] < need {
                return Some(j);
            }
            let rj = &self.robots[j];
            if rj.phase == Phase::Exited {
                continue;
            }
            let pa = parry2d::math::Pose::from_translation(parry2d::math::Vector::new(
                q[0] as f32,
                q[1] as f32,
            ));
            let pb = parry2d::math::Pose::from_translation(parry2d::math::Vector::new(
                rj.pos[0] as f32,
                rj.pos[1] as f32,
            ));
            let gap = query::distance(
                &pa,
                &Ball::new(self.robots[i].radius as f32),
                &pb,
                &Ball::new(rj.radius as f32),
            )
            .map_or(f64::INFINITY, |d| d.distance as f64);
            if gap < CLEAR_GAP {
                return Some(j);
            }
        }
        None
    }

    /// One control tick of plan execution: arrivals, permissions, and the commands that drive
    /// each robot to its next stop or hold it at its current one.
    pub(super) fn execute_plan(&mut self, rec: &mut dyn Recorder, commands: &mut [[f64; 2]]) {
        let Some(mut ex) = self.execution.take() else {
            return;
        };
        let n = self.robots.len();
        let tol = self.stop_tolerance(&ex);
        let speed = self.scn.sim.max_speed;
        for i in 0..n {
            let len = ex.coord.schedule.routes[i].len() as u32;
            if self.robots[i].phase == Phase::Exited {
                ex.progress[i] = len;
                ex.going[i] = false;
            }
        }
        for i in 0..n {
            if self.robots[i].phase == Phase::Exited {
                continue;
            }
            let route_len = ex.coord.schedule.routes[i].len();
            let mut waiting_for = None;
            // At most two stops a tick: arrive at one, set off for the next.
            for _ in 0..2 {
                let p = ex.progress[i] as usize;
                if p + 1 >= route_len {
                    ex.going[i] = false;
                    break;
                }
                if !ex.going[i] {
                    match self.blocker(&ex, i, p + 1) {
                        Some(j) => {
                            waiting_for = Some(j);
                            break;
                        }
                        None => ex.going[i] = true,
                    }
                }
                let q = ex.coord.graph.point(ex.coord.schedule.routes[i][p + 1].v);
                if dist(self.robots[i].pos, q) <= tol {
                    ex.progress[i] += 1;
                    ex.going[i] = false;
                    self.last_progress = self.time;
                } else {
                    break;
                }
            }
            let p = ex.progress[i] as usize;
            let route = &ex.coord.schedule.routes[i];
            let (target, full) = if ex.going[i] {
                let next_free = p + 2 < route.len() && self.blocker(&ex, i, p + 2).is_none();
                (ex.coord.graph.point(route[p + 1].v), next_free)
            } else {
                (ex.coord.graph.point(route[p].v), false)
            };
            let r = &self.robots[i];
            let d = dist(r.pos, target);
            let s = if full {
                speed
            } else {
                speed.min(1.5 * d + 0.05)
            };
            let u = unit([target[0] - r.pos[0], target[1] - r.pos[1]]);
            let mut c = if d > 0.02 {
                [u[0] * s, u[1] * s]
            } else {
                [0.0, 0.0]
            };
            // Slip noise turns the command as it turns the policy's (a new cell, a new draw).
            if r.slip_turn != 0 {
                let t = r.slip_turn as f64;
                c = [-t * c[1], t * c[0]];
            }
            commands[i] = c;
            let status = match waiting_for {
                Some(j) => YieldStatus::Waiting(j),
                None => YieldStatus::Driving,
            };
            let before = self.robots[i].status;
            if status != before {
                self.robots[i].status = status;
                match status {
                    YieldStatus::Waiting(j) => {
                        if !matches!(before, YieldStatus::Waiting(_)) {
                            self.robots[i].report.yield_events += 1;
                        }
                        let at = ex.coord.graph.point(route[p].v);
                        self.emit(
                            rec,
                            EventKind::Hold {
                                robot: i,
                                other: j,
                                at,
                            },
                        );
                    }
                    _ => self.emit(rec, EventKind::Resume { robot: i }),
                }
            }
        }
        self.execution = Some(ex);
    }
}
