//! The TOML schema (serde, `deny_unknown_fields`).

use serde::Deserialize;
use toml::Spanned;

use super::{ScenarioError, Source};

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawScenario {
    pub name: Option<String>,
    pub map: RawMap,
    #[serde(default)]
    pub planner: RawPlanner,
    #[serde(default)]
    pub sim: RawSim,
    #[serde(default)]
    pub tasks: RawTasks,
    #[serde(default)]
    pub robots: Vec<RawRobot>,
    #[serde(default)]
    pub victims: Vec<RawVictim>,
    #[serde(default)]
    pub exits: Vec<RawGoal>,
    #[serde(default)]
    pub events: Vec<Spanned<RawEvent>>,
    pub sensing: Option<Spanned<RawSensing>>,
    pub knowledge: Option<Spanned<RawKnowledge>>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawKnowledge {
    pub prior: Option<Spanned<String>>,
    pub expected_victims: Option<Spanned<i64>>,
    pub strategy: Option<Spanned<String>>,
    pub min_frontier_m: Option<Spanned<f64>>,
    pub comm: Option<Spanned<String>>,
    pub comm_range_m: Option<Spanned<f64>>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawSensing {
    pub beams: Option<i64>,
    pub fov_deg: Option<f64>,
    pub range_m: Option<f64>,
    pub range_sigma_m: Option<f64>,
    pub rate_hz: Option<f64>,
    pub victim_range_m: Option<f64>,
    pub logodds_hit: Option<f64>,
    pub logodds_miss: Option<f64>,
    pub logodds_min: Option<f64>,
    pub logodds_max: Option<f64>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawTasks {
    pub assignment: Option<Spanned<String>>,
    pub objective: Option<Spanned<String>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawVictim {
    pub name: String,
    pub position: Spanned<[f64; 2]>,
    pub priority: Option<i64>,
    /// Reported (its position given); under `[knowledge]` the default is false: found by
    /// sensing.
    pub known: Option<Spanned<bool>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawEvent {
    pub time: Spanned<f64>,
    pub kind: Spanned<String>,
    pub rect: Option<Spanned<[f64; 4]>>,
    pub cells: Option<Spanned<Vec<[f64; 2]>>>,
    pub name: Option<Spanned<String>>,
    pub position: Option<Spanned<[f64; 2]>>,
    pub priority: Option<Spanned<i64>>,
    pub report_delay: Option<Spanned<f64>>,
    pub robot: Option<Spanned<String>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawMap {
    pub file: Spanned<String>,
    pub resolution: Option<f64>,
    pub origin: Option<[f64; 2]>,
    pub unknown_is_free: Option<bool>,
    pub inflation_margin: Option<f64>,
    pub max_cells: Option<u64>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawPlanner {
    pub model: Option<super::ModelKind>,
    pub gamma: Option<f64>,
    pub epsilon: Option<f64>,
    pub stop: Option<String>,
    pub actions: Option<u32>,
    pub slip: Option<f64>,
    pub goal_reward: Option<f64>,
    pub crash_cost: Option<f64>,
    pub slip_crash: Option<bool>,
    pub sweep: Option<String>,
    pub max_sweeps: Option<usize>,
    pub inflate: Option<bool>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawSim {
    pub seed: Option<u64>,
    pub yield_distance: Option<f64>,
    pub time_limit: Option<f64>,
    pub dt: Option<f64>,
    pub control_rate: Option<f64>,
    pub max_speed: Option<f64>,
    pub noise: Option<String>,
    pub speed_sigma: Option<f64>,
    pub heading_sigma_deg: Option<f64>,
    pub slip_probability: Option<f64>,
    pub priority: Option<Vec<String>>,
    pub pickup_radius: Option<f64>,
    pub exit_radius: Option<f64>,
    pub watchdog: Option<f64>,
    pub coordination: Option<String>,
    pub coord_margin: Option<f64>,
    pub coord_graph: Option<String>,
    pub coord_refine: Option<i64>,
    pub shortcuts: Option<bool>,
    pub coord_ties: Option<String>,
    pub replan_deviation: Option<f64>,
    pub safety: Option<bool>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawRobot {
    pub name: String,
    pub start: Spanned<[f64; 2]>,
    pub radius: Option<f64>,
    pub victim: Option<Spanned<String>>,
    pub exit: Option<Spanned<String>>,
    pub capacity: Option<Spanned<i64>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawGoal {
    pub name: String,
    pub position: Spanned<[f64; 2]>,
}

pub(crate) fn parse(text: &str, source: &Source) -> Result<RawScenario, ScenarioError> {
    toml::from_str(text).map_err(|e| ScenarioError::Toml {
        source_name: source.to_string(),
        message: e.to_string().trim_end().replace('\n', "\n  "),
    })
}

/// 1-based line and column of a byte offset.
pub(crate) fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let col = before
        .rfind('\n')
        .map_or(before.len(), |p| before.len() - p - 1)
        + 1;
    (line, col)
}
