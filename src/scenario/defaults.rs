//! Every default of a scenario, and the accepted range of its numbers, in one place.
//!
//! The validator (`validate.rs`), the bare-map scenario of `plan --map`, the automatic layouts
//! (`auto.rs`), the command line and the benchmarks all take their defaults from here.

use super::{
    CoordGraphKind, LogOdds, ModelKind, NoiseConfig, PlannerConfig, SensingConfig, SimConfig,
};
use crate::map::OccupancyGrid;
use crate::mdp::{ActionSet, StopRule, Sweep};

/// `sim.coord_graph` under `[knowledge]` (known-map missions take `SimConfig`'s, "auto"): an
/// exploring team plans on the cell centres, where its measurements were made
/// (docs/exploration.md).
pub const EXPLORING_COORD_GRAPH: CoordGraphKind = CoordGraphKind::Centres;

/// Robot disc radius, metres (the paper's robots).
pub const ROBOT_RADIUS: f64 = 0.8;
/// `knowledge.min_frontier_m`: frontier clusters shorter than this are no target, metres.
pub const MIN_FRONTIER_M: f64 = 1.0;
/// `knowledge.comm_range_m`'s largest value, metres.
pub const MAX_COMM_RANGE: f64 = 1.0e6;
/// With `knowledge.comm = "range"` every robot keeps a map of its own: robots times grid cells
/// may be at most this (about 15 bytes each: 250 MB), e.g. 256 robots on 256 x 256 cells.
pub const MAX_RANGE_MAP_CELLS: usize = 1 << 24;
/// Safety margin added to the largest robot radius when inflating the map, metres.
pub const INFLATION_MARGIN: f64 = 0.2;
/// Most neighbourhoods `sim.coord_refine` may ask the search on a joint plan for.
pub const MAX_COORD_REFINE: i64 = 100_000;

/// Smallest physics step, seconds (10 kHz; a smaller step only multiplies the work).
pub const MIN_DT: f64 = 1e-4;
/// Largest physics step, seconds (Rapier is unstable above it for these speeds).
pub const MAX_DT: f64 = 0.1;
/// Largest simulated time limit, seconds (one simulated day).
pub const MAX_TIME_LIMIT: f64 = 86_400.0;
/// Accepted pacing of `run --speed`, simulated seconds per wall-clock second.
pub const SPEED_RANGE: (f64, f64) = (1e-3, 1e6);

/// The paper model's value of the goal for discount `gamma`: `1000 / (1 - gamma)`, or 0 when
/// `gamma >= 1`.
pub fn goal_reward(gamma: f64) -> f64 {
    if gamma < 1.0 {
        1000.0 / (1.0 - gamma)
    } else {
        0.0
    }
}

/// The shortest model's default crash cost: 1000, or more on large maps, so that it always
/// exceeds the cost of the longest path (10 m per cell of the map); a lower crash cost makes the
/// planner drive into a wall on purpose rather than take a long way round.
pub fn crash_cost(grid: &OccupancyGrid) -> f64 {
    1000f64.max(10.0 * grid.len() as f64 * grid.resolution())
}

/// A model's own defaults: gamma, epsilon, stopping rule and sweep.
pub fn model_defaults(model: ModelKind) -> (f64, f64, StopRule, Sweep) {
    match model {
        ModelKind::Paper => (0.9, 0.01, StopRule::Span, Sweep::Jacobi),
        ModelKind::Shortest => (1.0, 1e-6, StopRule::MaxChange, Sweep::Ordered),
    }
}

/// The model when a scenario names none.
pub const MODEL: ModelKind = ModelKind::Shortest;
/// Slip probability to each side.
pub const SLIP: f64 = 0.1;
/// Sweep cap of value iteration.
pub const MAX_SWEEPS: usize = 100_000;

impl PlannerConfig {
    /// Every planner default for `model` on `grid` (the crash cost grows with the map).
    pub fn defaults(model: ModelKind, grid: &OccupancyGrid) -> Self {
        let (gamma, epsilon, stop, sweep) = model_defaults(model);
        Self {
            model,
            gamma,
            epsilon,
            stop,
            actions: ActionSet::Four,
            slip: SLIP,
            goal_reward: goal_reward(gamma),
            crash_cost: crash_cost(grid),
            slip_crash: false,
            sweep,
            max_sweeps: MAX_SWEEPS,
            inflate: true,
        }
    }
}

impl NoiseConfig {
    /// Gaussian noise with the default deviations (speed 0.1, heading 8 degrees).
    pub const GAUSSIAN: Self = NoiseConfig::Gaussian {
        speed_sigma: 0.1,
        heading_sigma_deg: 8.0,
    };
    /// Slip noise with the default probability (0.1 each side).
    pub const SLIP: Self = NoiseConfig::Slip { p: 0.1 };
}

impl Default for SimConfig {
    /// The defaults of every `[sim]` key (no priority list: scenario order).
    fn default() -> Self {
        Self {
            seed: 1,
            yield_distance: 5.0,
            time_limit: 900.0,
            dt: 1.0 / 60.0,
            control_rate: 10.0,
            max_speed: 1.0,
            noise: NoiseConfig::GAUSSIAN,
            priority: Vec::new(),
            pickup_radius: 1.0,
            exit_radius: 1.0,
            watchdog: 30.0,
            coordination: super::CoordinationMode::Planned,
            coord_margin: crate::coord::DEFAULT_MARGIN,
            coord_graph: super::CoordGraphKind::Auto,
            coord_refine: 200,
            shortcuts: true,
            coord_ties: super::CoordTies::Policy,
            safety: true,
            replan_deviation: 1.5,
        }
    }
}

/// Why `control_rate` Hz cannot drive a physics step of `dt` seconds, if it cannot: the
/// controller runs every `(1 / control_rate) / dt` physics steps, which must be a whole number
/// of at least 1.
pub fn control_rate_problem(dt: f64, control_rate: f64) -> Option<String> {
    let physics = 1.0 / dt;
    let ratio = physics / control_rate;
    let k = ratio.round();
    if ratio < 1.0 - 1e-9 {
        return Some(format!(
            "{control_rate} Hz is faster than the physics rate {physics:.2} Hz"
        ));
    }
    if (ratio - k).abs() > 1e-6 * ratio {
        return Some(format!(
            "{control_rate} Hz does not divide the physics rate {physics:.2} Hz (1 / sim.dt): \
             the controller would run every {ratio:.3} physics steps, that is at {:.2} Hz; use \
             a rate that divides it",
            physics / k
        ));
    }
    None
}

/// Why `t` is not an acceptable simulated time limit, if it is not.
pub fn time_limit_problem(t: f64) -> Option<String> {
    if !(t.is_finite() && t > 0.0) {
        Some(format!("must be a positive number of seconds, got {t}"))
    } else if t > MAX_TIME_LIMIT {
        Some(format!(
            "must be at most {MAX_TIME_LIMIT} s (one simulated day), got {t}"
        ))
    } else {
        None
    }
}

/// A time limit given beside the scenario (`--time-limit`, the demo's option) that is out of
/// range: [`time_limit_problem`] says why.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("the time limit {0}")]
pub struct TimeLimitError(pub String);

/// Checks a time limit given beside the scenario (`None`: the scenario's own, which validation
/// checked), the one check the command line and the demo make.
pub fn check_time_limit(t: Option<f64>) -> Result<(), TimeLimitError> {
    match t.and_then(time_limit_problem) {
        Some(why) => Err(TimeLimitError(why)),
        None => Ok(()),
    }
}

/// Most beams a lidar scan may have.
pub const MAX_BEAMS: usize = 8192;
/// Longest lidar range, metres.
pub const MAX_LIDAR_RANGE: f64 = 1000.0;

impl Default for SensingConfig {
    /// An indoor 2D lidar: 360 beams over 360 degrees, 10 m, 1 cm noise, 10 Hz; victims seen
    /// within 5 m.
    fn default() -> Self {
        Self {
            beams: 360,
            fov_deg: 360.0,
            range_m: 10.0,
            range_sigma_m: 0.01,
            rate_hz: 10.0,
            victim_range_m: 5.0,
            logodds: LogOdds::default(),
        }
    }
}

/// Largest magnitude of a log-odds increment or clamp (P = 1 - 1e-13 at 30: beyond it a cell
/// could never change its class again in any mission's length).
pub const MAX_LOGODDS: f64 = 30.0;

impl Default for LogOdds {
    /// OctoMap's: hit 0.85 (P 0.7), miss -0.4 (P 0.4), clamped to [-2, 3.5] (P 0.12, 0.97).
    fn default() -> Self {
        Self {
            hit: 0.85,
            miss: -0.4,
            min: -2.0,
            max: 3.5,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn control_rates_that_divide_the_physics_rate_are_accepted() {
        for r in [1.0, 6.0, 10.0, 12.0, 15.0, 20.0, 30.0, 60.0] {
            assert_eq!(control_rate_problem(1.0 / 60.0, r), None, "{r} Hz");
        }
        let m = control_rate_problem(1.0 / 60.0, 7.0).unwrap();
        assert!(
            m.contains("does not divide") && m.contains("6.67 Hz"),
            "{m}"
        );
        let m = control_rate_problem(1.0 / 60.0, 120.0).unwrap();
        assert!(m.contains("faster"), "{m}");
    }

    #[test]
    fn time_limits() {
        assert_eq!(time_limit_problem(900.0), None);
        assert_eq!(check_time_limit(None), Ok(()));
        assert_eq!(check_time_limit(Some(900.0)), Ok(()));
        assert_eq!(time_limit_problem(MAX_TIME_LIMIT), None);
        for t in [0.0, -1.0, f64::NAN, f64::INFINITY, MAX_TIME_LIMIT * 2.0] {
            assert!(time_limit_problem(t).is_some(), "{t}");
            assert!(check_time_limit(Some(t)).is_err(), "{t}");
        }
    }
}
