//! Phase 3 of a tick: what each robot's policy wants. A robot entering a new cell draws its
//! slip (the slip noise model: the command turned 90 degrees until the next cell), its progress
//! along its plan feeds the watchdog, and, under a rule that reads it, the policy's direction
//! gives its noise-free command.

use super::state::MissionState;
use crate::sim::geom_unit as unit;

/// Phase 3: slips, progress and (`with_policy`) the policy's command of every robot under
/// control, into `commands` (one per robot).
pub(crate) fn intend(st: &mut MissionState<'_>, with_policy: bool, commands: &mut Vec<[f64; 2]>) {
    let speed = st.scn.sim.max_speed;
    let half_cell = 0.5 * st.scn.grid.resolution();
    for k in 0..st.robots.len() {
        if !st.robots[k].active() {
            continue;
        }
        let rem = st.remaining_of(k);
        let pos = st.robots[k].pos;
        let cell = st.nav().cell_at(pos);
        // A new cell, a new draw (under every rule, so that the random stream is the same).
        if cell != st.robots[k].last_cell {
            let turn = st.noise.decide_slip();
            let r = &mut st.robots[k];
            r.slip_turn = turn;
            r.last_cell = cell;
        }
        if with_policy {
            let target = st.nav().target(pos, st.plan_of(k));
            let mut dir = unit([target[0] - pos[0], target[1] - pos[1]]);
            let r = &mut st.robots[k];
            if r.slip_turn != 0 {
                let s = r.slip_turn as f64;
                dir = [-s * dir[1], s * dir[0]];
            }
            r.desired = [dir[0] * speed, dir[1] * speed];
        }
        let now = st.time();
        let r = &mut st.robots[k];
        if rem < r.best_remaining - half_cell {
            if r.best_remaining.is_finite() {
                st.last_progress = now;
            }
            r.best_remaining = rem;
        }
    }
    commands.clear();
    commands.extend(st.robots.iter().map(|r| r.desired));
}
