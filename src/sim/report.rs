//! Mission and batch reports (the JSON of `run` and `batch`).

use serde::{Deserialize, Serialize};

/// A number that JSON may hold as null: serde_json writes infinities as null.
pub fn f64_or_infinity<'de, D: serde::Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::INFINITY))
}

/// Per-robot results of a mission.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RobotReport {
    /// Robot name.
    pub name: String,
    /// Its victim is out.
    pub rescued: bool,
    /// Time of its first pick-up, seconds (every pick-up: [`RobotReport::trips`]).
    pub pickup_time_s: Option<f64>,
    /// Time it last left through an exit, seconds.
    pub exit_time_s: Option<f64>,
    /// Distance driven, metres.
    pub path_length_m: f64,
    /// Collision events against walls.
    pub wall_contacts: u32,
    /// Smallest distance between its disc and a wall, metres (exact, against the colliders);
    /// infinite (JSON null) before the first measurement.
    #[serde(deserialize_with = "f64_or_infinity")]
    pub min_wall_clearance_m: f64,
    /// Times it started yielding (waiting or clearing the way).
    pub yield_events: u32,
    /// Seconds spent yielding.
    pub yield_time_s: f64,
    /// Names of the victims it brought out, in order.
    #[serde(default)]
    pub victims: Vec<String>,
    /// When it stopped for good, if it did.
    #[serde(default)]
    pub failed_at_s: Option<f64>,
    /// Its trips, in order: one from its start, and one each time it went back in.
    #[serde(default)]
    pub trips: Vec<TripReport>,
    /// `[sensing]`: the share of its scans that made no cell of the team's belief known
    /// (absent without `[sensing]`, or when it never scanned).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub idle_scans: Option<f64>,
    /// Planned coordination: simulated seconds it held at a stop with its route not done and
    /// no victim to pick up there (a dependency on another robot not met, the clearance test,
    /// a replan pending). Absent otherwise.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wait_s: Option<f64>,
}

/// One trip of a robot: from its start, or from going back in, to leaving through an exit.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct TripReport {
    /// Names of the victims it picked up on the trip, in order.
    pub victims: Vec<String>,
    /// When it picked each up, seconds.
    pub pickup_times_s: Vec<f64>,
    /// The exit it left by (`None` while the trip is unfinished).
    pub exit: Option<String>,
    /// When it left (`None` while the trip is unfinished).
    pub exit_time_s: Option<f64>,
}

/// One victim's outcome.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct VictimReport {
    /// Name.
    pub name: String,
    /// Out of the building.
    pub rescued: bool,
    /// The robot that brought it out.
    pub rescued_by: Option<String>,
    /// When it was out, seconds.
    pub rescue_time_s: Option<f64>,
    /// "rescued", "unreachable" (no working robot could reach it, or no exit from it) or
    /// "not_rescued" (the mission ended otherwise first).
    pub status: String,
    /// When the robots were told of it (0 for the scenario's victims; under `[knowledge]`,
    /// when a robot saw it, 0 for a reported one, null for one never found).
    pub found_at_s: Option<f64>,
    /// `[knowledge]`: the robot that saw it (absent otherwise, and for a reported victim).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub found_by: Option<String>,
}

/// Results of one mission.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct MissionReport {
    /// Scenario name.
    pub scenario: String,
    /// Seed.
    pub seed: u64,
    /// Every victim is out in time, with no deadlock.
    pub success: bool,
    /// Simulated seconds.
    pub sim_time_s: f64,
    /// Wall-clock seconds (the only field that differs between runs with the same seed).
    pub wall_time_s: f64,
    /// Collision events between robots.
    pub robot_contacts: u32,
    /// Smallest surface-to-surface distance between two robots, metres (`None` for one robot).
    pub min_separation_m: Option<f64>,
    /// The watchdog ended the run.
    pub deadlock: bool,
    /// Why the mission failed, if it did.
    pub failure: Option<String>,
    /// Per robot.
    pub robots: Vec<RobotReport>,
    /// Per victim (the scenario's, then those found during the mission).
    #[serde(default)]
    pub victims: Vec<VictimReport>,
    /// When the last victim was out, if every victim was.
    #[serde(default)]
    pub makespan_s: Option<f64>,
    /// Sum of the rescued victims' rescue times, seconds.
    #[serde(default)]
    pub sum_of_times_s: f64,
    /// The scenario's events as they happened (`[[events]]`), one line each.
    #[serde(default)]
    pub events: Vec<String>,
    /// `[sensing]`: the share of the true free cells reachable from a start that some lidar
    /// has seen, at t = 0, 1, 2, ... simulated seconds (absent without `[sensing]`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub explored: Option<Vec<f64>>,
    /// `[sensing]`: the first whole second at which `explored` reached 0.5 (absent when it
    /// did not, or without `[sensing]`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub t50_s: Option<f64>,
    /// As `t50_s`, for 0.9.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub t90_s: Option<f64>,
    /// As `t50_s`, for 0.99.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub t99_s: Option<f64>,
    /// `[knowledge]`: when the last victim was found (absent while some victim is not, and
    /// without `[knowledge]`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub all_found_s: Option<f64>,
    /// Planned coordination (absent otherwise): the first joint plan's lower bound, seconds:
    /// the longest of the robots' first trips alone (shortest routes on the coordination
    /// graph through its victims to its exit, with no other robot), at `sim.max_speed` a
    /// graph edge. It counts neither the other robots, nor acceleration, corners or noise. It
    /// runs to the exit's vertex, where the plan figures below stop at the first stop within
    /// `sim.exit_radius` of it: on a coordination graph of edges shorter than that radius (maps
    /// finer than 1 m) it can exceed them by up to `exit_radius / edge` steps.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bound_s: Option<f64>,
    /// Planned coordination: the graph the first joint plan stands on, `"lanes"` or
    /// `"centres"` (`sim.coord_graph`; with `"auto"`, centres where the joint search found no
    /// plan on lanes).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub plan_graph: Option<String>,
    /// Planned coordination: the first joint plan's makespan, seconds (its steps until the
    /// last robot has left, at `sim.max_speed` a graph edge). Over `bound_s`: what planning
    /// the robots together costs.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub plan_makespan_s: Option<f64>,
    /// Planned coordination: the shortest execution the first plan's passing order allows,
    /// seconds: the longest path of its temporal plan graph, every robot at `sim.max_speed` an
    /// edge and waiting only for its dependencies (at most `plan_makespan_s`, whose steps also
    /// count the waits the search put in that the order does not need).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub plan_critical_s: Option<f64>,
    /// Planned coordination, every victim out: `makespan_s / plan_makespan_s`, what executing
    /// costs over the plan (waiting for dependencies, the clearance test, the collision
    /// monitor, driving a disc, noise, and the replans and later rounds).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub executed_over_planned: Option<f64>,
    /// Planned coordination: joint plans made again because a robot left its route.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub replans: Option<u32>,
    /// Planned coordination: task rounds after the first that came to a joint plan (a drop, a
    /// victim found, a failure, a map change).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rounds: Option<u32>,
    /// Planned coordination: simulated seconds the team spent with a replan or a round
    /// pending (no robot sets off for a new stop until every robot stands at one).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub replan_time_s: Option<f64>,
}

impl MissionReport {
    /// Total wall contacts over robots.
    pub fn wall_contacts(&self) -> u32 {
        self.robots.iter().map(|r| r.wall_contacts).sum()
    }
}

/// Results of many seeds.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BatchReport {
    /// Scenario name.
    pub scenario: String,
    /// Number of runs.
    pub runs: usize,
    /// Share of successful runs.
    pub success_rate: f64,
    /// Wall contacts over all runs.
    pub wall_contacts: u32,
    /// Robot contacts over all runs.
    pub robot_contacts: u32,
    /// Runs ended by the watchdog.
    pub deadlocks: usize,
    /// Median mission time of the successful runs, seconds.
    pub mission_time_p50_s: Option<f64>,
    /// 95th percentile.
    pub mission_time_p95_s: Option<f64>,
    /// Longest.
    pub mission_time_max_s: Option<f64>,
    /// Smallest wall clearance seen, metres.
    pub min_wall_clearance_m: f64,
    /// Smallest robot separation seen, metres.
    pub min_separation_m: Option<f64>,
    /// Seed and reason of each failed run.
    pub failures: Vec<Failure>,
}

/// A failed run of a batch.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Failure {
    /// Its seed.
    pub seed: u64,
    /// Why.
    pub reason: String,
}

impl BatchReport {
    /// Aggregates mission reports.
    pub fn from_reports(scenario: &str, reports: &[MissionReport]) -> Self {
        let mut times: Vec<f64> = reports
            .iter()
            .filter(|r| r.success)
            .map(|r| r.sim_time_s)
            .collect();
        times.sort_by(f64::total_cmp);
        let pct = |q: f64| -> Option<f64> {
            if times.is_empty() {
                None
            } else {
                let k = ((q * times.len() as f64).ceil() as usize).clamp(1, times.len()) - 1;
                Some(times[k])
            }
        };
        let failures = reports
            .iter()
            .filter(|r| !r.success || r.wall_contacts() > 0 || r.robot_contacts > 0)
            .map(|r| Failure {
                seed: r.seed,
                reason: r.failure.clone().unwrap_or_else(|| {
                    format!(
                        "{} wall contacts, {} robot contacts",
                        r.wall_contacts(),
                        r.robot_contacts
                    )
                }),
            })
            .collect();
        Self {
            scenario: scenario.to_string(),
            runs: reports.len(),
            success_rate: if reports.is_empty() {
                0.0
            } else {
                reports.iter().filter(|r| r.success).count() as f64 / reports.len() as f64
            },
            wall_contacts: reports.iter().map(|r| r.wall_contacts()).sum(),
            robot_contacts: reports.iter().map(|r| r.robot_contacts).sum(),
            deadlocks: reports.iter().filter(|r| r.deadlock).count(),
            mission_time_p50_s: pct(0.5),
            mission_time_p95_s: pct(0.95),
            mission_time_max_s: times.last().copied(),
            min_wall_clearance_m: reports
                .iter()
                .flat_map(|r| r.robots.iter().map(|x| x.min_wall_clearance_m))
                .fold(f64::INFINITY, f64::min),
            min_separation_m: reports
                .iter()
                .filter_map(|r| r.min_separation_m)
                .reduce(f64::min),
            failures,
        }
    }
}

/// How [`MissionReport::summary`] lays out its robot table.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TableStyle {
    /// Columns padded to their widest cell, two spaces apart (a terminal).
    Aligned,
    /// A Markdown table.
    Markdown,
}

/// The columns of the robot table; the first three are text (left-aligned), the others numbers.
pub const ROBOT_COLUMNS: [&str; 11] = [
    "robot",
    "rescued",
    "victims",
    "trips",
    "first pick-up",
    "last exit",
    "path",
    "walls",
    "min clearance",
    "yields",
    "yielding",
];

/// Columns of [`ROBOT_COLUMNS`] that are text, left-aligned.
const TEXT_COLUMNS: usize = 3;

impl MissionReport {
    /// The mission's summary, the one text of it that `run` and the demo print: how it
    /// ended, one row per robot ([`MissionReport::robot_rows`]) and the robot contacts.
    pub fn summary(&self, style: TableStyle) -> String {
        let outcome = if self.success {
            format!(
                "success, every victim is out after {:.1} s simulated",
                self.sim_time_s
            )
        } else {
            format!(
                "FAILED after {:.1} s simulated: {}",
                self.sim_time_s,
                self.failure.as_deref().unwrap_or("unknown")
            )
        };
        let rows = self.robot_rows();
        let table = match style {
            TableStyle::Aligned => aligned(&rows),
            // A blank line on either side, or the table is read as part of a paragraph.
            TableStyle::Markdown => format!("\n{}\n", markdown(&rows)),
        };
        let separation = self.min_separation_m.map_or(String::new(), |m| {
            format!(", smallest separation between robots: {m:.2} m")
        });
        format!(
            "scenario '{}', seed {}: {outcome}\n{table}robot contacts: {}{separation}\n",
            self.scenario, self.seed, self.robot_contacts
        )
    }

    /// One row of cells per robot, under [`ROBOT_COLUMNS`]: the first pick-up and the last
    /// exit (every one is in [`RobotReport::trips`]).
    pub fn robot_rows(&self) -> Vec<[String; 11]> {
        self.robots.iter().map(robot_row).collect()
    }
}

fn robot_row(x: &RobotReport) -> [String; 11] {
    let seconds = crate::text::opt_seconds;
    [
        x.name.clone(),
        if x.rescued { "yes" } else { "no" }.to_string(),
        if x.victims.is_empty() {
            "-".to_string()
        } else {
            x.victims.join(", ")
        },
        x.trips.len().to_string(),
        seconds(x.pickup_time_s),
        seconds(x.exit_time_s),
        format!("{:.1} m", x.path_length_m),
        x.wall_contacts.to_string(),
        format!("{:.2} m", x.min_wall_clearance_m),
        x.yield_events.to_string(),
        format!("{:.1} s", x.yield_time_s),
    ]
}

/// The header and `rows`, each column as wide as its widest cell, two spaces apart.
fn aligned(rows: &[[String; 11]]) -> String {
    let header = ROBOT_COLUMNS.map(str::to_string);
    let all: Vec<&[String; 11]> = std::iter::once(&header).chain(rows).collect();
    let width = |k: usize| all.iter().map(|r| r[k].chars().count()).max().unwrap_or(0);
    let widths: Vec<usize> = (0..ROBOT_COLUMNS.len()).map(width).collect();
    let mut out = String::new();
    for row in all {
        let cells: Vec<String> = row
            .iter()
            .zip(&widths)
            .enumerate()
            .map(|(k, (c, &w))| {
                if k < TEXT_COLUMNS {
                    format!("{c:<w$}")
                } else {
                    format!("{c:>w$}")
                }
            })
            .collect();
        out.push_str(&cells.join("  "));
        out.push('\n');
    }
    out
}

/// The header and `rows` as a Markdown table.
fn markdown(rows: &[[String; 11]]) -> String {
    let line = |cells: &[String]| format!("| {} |\n", cells.join(" | "));
    let mut out = line(&ROBOT_COLUMNS.map(str::to_string));
    out.push_str(&format!("|{}\n", "---|".repeat(ROBOT_COLUMNS.len())));
    for r in rows {
        out.push_str(&line(r));
    }
    out
}
