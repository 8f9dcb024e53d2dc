//! Phase 6 of a tick: the state shown to the recorder, in a [`Frame`] the mission reuses.

use super::state::{MissionState, VictimStatus};
use crate::sim::{Frame, RobotView};

/// Fills `frame` with the state of `st` (robots in the building, failed ones included; victims
/// not yet out; the separations measured) and returns it.
pub(crate) fn fill<'f>(frame: &'f mut Frame, st: &MissionState<'_>) -> &'f Frame {
    frame.step = st.clock.step;
    frame.time = st.time();
    frame.robots.clear();
    frame.robots.extend(
        st.robots
            .iter()
            .enumerate()
            .filter(|(_, r)| r.state != super::robot::RobotState::Exited)
            .map(|(i, r)| RobotView {
                index: i,
                position: r.pos,
                velocity: r.vel,
                phase: r.phase(),
                status: r.status(),
                wall_clearance: r.wall_clearance,
            }),
    );
    frame.victims.clear();
    frame
        .victims
        .extend(st.victims.iter().map(|v| match v.status {
            VictimStatus::Rescued(..) => None,
            _ => Some(v.pos),
        }));
    frame.separations.clear();
    frame.separations.extend(
        st.measures
            .measured
            .iter()
            .filter_map(|&(i, j)| st.separation(i, j).map(|d| (i, j, d))),
    );
    frame
}
