//! Scenarios: a TOML file (or the embedded paper scenario) validated into a typed [`Scenario`].
//!
//! Parsing is strict (`deny_unknown_fields`); validation loads and inflates the map and checks
//! every robot, victim and exit against it, so that a [`Scenario`] value is always runnable.

mod change;
pub use change::set_cells;
pub mod defaults;
mod error;
mod file;
mod validate;

use std::path::{Path, PathBuf};

pub use error::ScenarioError;
pub(crate) use validate::bfs;
pub use validate::default_crash_cost;
pub(crate) use validate::nearest_admissible;

use crate::map::{InflatedMap, OccupancyGrid};
use crate::mdp::{ActionSet, StopRule, Sweep};

/// The paper scenario's TOML, embedded in the binary.
pub const PAPER_TOML: &str = include_str!("../../maps/paper.toml");
/// The paper building's map, embedded in the binary.
pub const PAPER_MAP: &str = include_str!("../../maps/paper.txt");

/// Which payoff model the planner uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ModelKind {
    /// The paper's shaped payoff.
    Paper,
    /// Stochastic shortest path (the default outside the paper scenario).
    Shortest,
}

/// Planner settings, resolved (defaults filled in).
#[derive(Debug, Clone, PartialEq)]
pub struct PlannerConfig {
    /// Payoff model.
    pub model: ModelKind,
    /// Discount (paper default 0.9, shortest default 1).
    pub gamma: f64,
    /// Stopping threshold: the paper's epsilon, or the shortest model's tolerance in metres.
    pub epsilon: f64,
    /// Stopping rule.
    pub stop: StopRule,
    /// 4 or 8 actions.
    pub actions: ActionSet,
    /// Slip probability each side.
    pub slip: f64,
    /// Paper model: value of the goal (default `1000 / (1 - gamma)`).
    pub goal_reward: f64,
    /// Shortest model: cost of a crash.
    pub crash_cost: f64,
    /// Shortest model: a slip into a blocked cell crashes (true) or bumps and stays (false).
    pub slip_crash: bool,
    /// Jacobi or Gauss-Seidel.
    pub sweep: Sweep,
    /// Sweep cap (an error when reached).
    pub max_sweeps: usize,
    /// Plan on the inflated map (true) or the raw map.
    pub inflate: bool,
}

impl PlannerConfig {
    /// These settings with another model and that model's defaults for gamma, epsilon, the
    /// stopping rule, the sweep and the goal reward (actions, slip, crash cost, inflation and the
    /// sweep cap are kept).
    pub fn with_model(&self, model: ModelKind) -> Self {
        let (gamma, epsilon, stop, sweep) = defaults::model_defaults(model);
        Self {
            model,
            gamma,
            epsilon,
            stop,
            sweep,
            goal_reward: defaults::goal_reward(gamma),
            ..self.clone()
        }
    }
}

/// Actuation noise on the velocity commands.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum NoiseConfig {
    /// No noise.
    None,
    /// Speed times `1 + N(0, speed_sigma)`, heading plus `N(0, heading_sigma_deg)`, per tick.
    Gaussian {
        /// Relative speed standard deviation.
        speed_sigma: f64,
        /// Heading standard deviation, degrees.
        heading_sigma_deg: f64,
    },
    /// Per decision, with probability `p` each the command turns to one of the two
    /// perpendicular directions (the paper's transition model).
    Slip {
        /// Probability of each side.
        p: f64,
    },
}

impl NoiseConfig {
    /// `"none"`, `"gaussian"` or `"slip"`.
    pub fn name(&self) -> &'static str {
        match self {
            NoiseConfig::None => "none",
            NoiseConfig::Gaussian { .. } => "gaussian",
            NoiseConfig::Slip { .. } => "slip",
        }
    }
}

/// Where the coordination graph's robots stand (`sim.coord_graph`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum CoordGraphKind {
    /// On the cell centres (the blocks' on fine maps): the graph of every release before
    /// issue 21, the default under `[knowledge]`.
    Centres,
    /// Beside walls, moved off the centres toward them as far as the clearance allows, so that a
    /// corridor holds as many lanes as discs fit side by side in it (`coord::lanes`).
    Lanes,
    /// The default of known-map missions: each joint plan on the cell centres, and on lanes too
    /// where the centres' plan is well above its bound; the better plan is taken
    /// (`coord::Coordination::plan`, `docs/coordination.md`, "Lanes"). Small teams keep the
    /// centres' straighter routes; crowded ones get the lanes.
    Auto,
}

impl CoordGraphKind {
    /// `"centres"`, `"lanes"` or `"auto"`.
    pub fn name(self) -> &'static str {
        match self {
            CoordGraphKind::Centres => "centres",
            CoordGraphKind::Lanes => "lanes",
            CoordGraphKind::Auto => "auto",
        }
    }
}

/// Which of a robot's equally short moves the joint search prefers (`sim.coord_ties`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum CoordTies {
    /// The one nearest the straight line of the robot's leg, then the MDP's (for straight
    /// drives past stops: an unhindered robot takes the staircase along the line).
    Line,
    /// The MDP's: an unhindered robot drives its policy's route (the default, and every
    /// release's before issue 21).
    Policy,
}

/// Who decides which robot goes first where their discs would meet.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum CoordinationMode {
    /// A joint plan (LaCAM over disc footprints) executed in its order of visits
    /// ([`crate::coord`]): the default.
    Planned,
    /// The paper's rule: the lower-priority robot stops within the yield distance while the
    /// other passes, clears the way when it stands in it, swaps priority when it has no room.
    Reactive,
}

impl CoordinationMode {
    /// `"planned"` or `"reactive"`.
    pub fn name(self) -> &'static str {
        match self {
            CoordinationMode::Planned => "planned",
            CoordinationMode::Reactive => "reactive",
        }
    }
}

/// `[sensing]`: a 2D lidar on every robot, resolved. Its rays hit the true walls and the other
/// robots' discs; its noise has a random stream of its own (`src/sim/sensing.rs`), so that
/// sensing never moves a robot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensingConfig {
    /// Beams a scan, spread evenly over the field of view.
    pub beams: usize,
    /// Field of view, degrees, centred on the robot's heading (360: all round).
    pub fov_deg: f64,
    /// Largest range, metres; a beam that hits nothing within it reports it.
    pub range_m: f64,
    /// Standard deviation of the range noise, metres (Gaussian, added to hits).
    pub range_sigma_m: f64,
    /// Scans a second (at most the control rate: a scan is taken on a control tick).
    pub rate_hz: f64,
    /// A victim is seen within this distance, in line of sight, metres.
    pub victim_range_m: f64,
    /// How the team's belief map weighs a scan (`sensing.logodds_*`).
    pub logodds: LogOdds,
}

/// The belief map's log-odds increments and clamps (`sensing.logodds_hit`, `logodds_miss`,
/// `logodds_min`, `logodds_max`; OctoMap's defaults: hit 0.85 = P 0.7, miss -0.4 = P 0.4,
/// clamped to [-2, 3.5] = P [0.12, 0.97]). Validated: `hit > 0 > miss`, `min < 0 < max`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LogOdds {
    /// Added at an occupied endpoint.
    pub hit: f32,
    /// Added to a traversed cell.
    pub miss: f32,
    /// Lower clamp.
    pub min: f32,
    /// Upper clamp.
    pub max: f32,
}

/// `[knowledge]`: the team does not know the building as it is, and finds its victims by
/// sensing (`docs/exploration.md`). The scenario's `grid` is then what the team knows at the
/// start (the prior and what a look around from each start and exit sees), with unknown cells
/// blocked for planning; `truth` is the building itself (Rapier's walls, the lidar's rays).
#[derive(Debug, Clone, PartialEq)]
pub struct Knowledge {
    /// What the team knew before it came in.
    pub prior: Prior,
    /// How many victims the team is told to look for.
    pub expected_victims: Option<usize>,
    /// How free robots choose where to look.
    pub strategy: ExploreStrategy,
    /// Frontier clusters smaller than this (metres of frontier) are no target.
    pub min_frontier_m: f64,
    /// How the robots share what they map.
    pub comm: Comm,
    /// The true building: the map file's grid.
    pub truth: OccupancyGrid,
    /// The map's `unknown_is_free`, for the true building (the team's own unknown is blocked).
    pub truth_unknown_is_free: bool,
    /// Every victim, in scenario order, with whether it was reported (`known = true`: the
    /// robots are told of it at time 0); the others are found when a robot sees one.
    pub victims: Vec<(GoalSpec, bool)>,
}

/// How the robots share their maps (`knowledge.comm`; positions and plans are always shared).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Comm {
    /// One team map, every scan in it (`"shared"`, the default).
    Shared,
    /// Every robot keeps its own map and merges it with those of the robots within this many
    /// metres of it, directly or through others in range (`"range"`, `comm_range_m`).
    Range(f64),
}

/// What the team knew of the building before it came in (`knowledge.prior`).
#[derive(Debug, Clone, PartialEq)]
pub enum Prior {
    /// Nothing: all unknown but what a look around from each start and exit sees.
    None,
    /// The building as it is (the victims are not known).
    Map,
    /// A floor plan of the same grid, from this file (before the damage).
    File(PathBuf),
}

impl Prior {
    /// The TOML value.
    pub fn name(&self) -> String {
        match self {
            Prior::None => "none".into(),
            Prior::Map => "map".into(),
            Prior::File(p) => p.display().to_string(),
        }
    }
}

/// How free robots choose frontiers (`knowledge.strategy`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ExploreStrategy {
    /// Utility minus cost, the utility of targets near one taken lowered for the others
    /// (Burgard et al., T-RO 2005).
    Coordinated,
    /// Each robot its nearest frontier, uncoordinated (Yamauchi 1997).
    Nearest,
}

impl ExploreStrategy {
    /// The TOML value.
    pub fn name(self) -> &'static str {
        match self {
            ExploreStrategy::Coordinated => "coordinated",
            ExploreStrategy::Nearest => "nearest",
        }
    }
}

/// Simulation settings, resolved.
#[derive(Debug, Clone, PartialEq)]
pub struct SimConfig {
    /// Seed of the one random stream.
    pub seed: u64,
    /// Surface-to-surface distance below which the lower-priority robot yields, metres.
    pub yield_distance: f64,
    /// Simulated seconds before the mission fails.
    pub time_limit: f64,
    /// Physics step, seconds.
    pub dt: f64,
    /// Controller rate, Hz.
    pub control_rate: f64,
    /// Cruise speed, m/s.
    pub max_speed: f64,
    /// Actuation noise.
    pub noise: NoiseConfig,
    /// Robot names from highest to lowest priority.
    pub priority: Vec<String>,
    /// Distance from a victim's centre at which it is picked up, metres.
    pub pickup_radius: f64,
    /// Distance from an exit at which a robot leaves, metres.
    pub exit_radius: f64,
    /// Seconds without progress of any robot before the run is declared deadlocked.
    pub watchdog: f64,
    /// Coordination of the robots.
    pub coordination: CoordinationMode,
    /// Planned coordination: gap kept between discs' surfaces at their standing points, metres.
    pub coord_margin: f64,
    /// Planned coordination: where the coordination graph's standing points are.
    pub coord_graph: CoordGraphKind,
    /// Planned coordination: neighbourhoods the search on each joint plan tries (0: none).
    pub coord_refine: u32,
    /// Planned coordination: a robot drives straight to a later stop of its route where the
    /// walls and the schedule allow it, and the plan's routes are straightened for it (the
    /// default without `[knowledge]`; else the graph's staircase, stop by stop).
    pub shortcuts: bool,
    /// Planned coordination: which of equally short moves the joint search prefers.
    pub coord_ties: CoordTies,
    /// The collision monitor between command and body (shape casts against walls and robots).
    pub safety: bool,
    /// Planned coordination: distance from its route (metres) beyond which a robot, for
    /// `REPLAN_AFTER` seconds, makes the robots be planned again.
    pub replan_deviation: f64,
}

/// A robot of the scenario.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotSpec {
    /// Unique name.
    pub name: String,
    /// Start, world metres.
    pub start: [f64; 2],
    /// Disc radius, metres.
    pub radius: f64,
    /// `tasks.assignment = "manual"`: its victim, an index into [`Scenario::victims`].
    pub victim: Option<usize>,
    /// `tasks.assignment = "manual"`: the exit of its first trip, an index into
    /// [`Scenario::exits`] (`None`: the exit of lowest expected cost from its victim).
    pub exit: Option<usize>,
    /// Victims it carries at once (1 to [`crate::coord::lacam::MAX_TRIP`]).
    pub capacity: usize,
}

/// A named point goal (a victim or an exit).
#[derive(Debug, Clone, PartialEq)]
pub struct GoalSpec {
    /// Unique name.
    pub name: String,
    /// World metres.
    pub position: [f64; 2],
    /// Victims: higher is rescued first (default 0); exits: 0.
    pub priority: i64,
}

/// How victims are given to robots (`[tasks] assignment`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum AssignmentRule {
    /// Exact for each round (capacity 1): Kuhn–Munkres or a bottleneck matching on the
    /// expected costs (see [`crate::tasks`]); the default.
    Optimal,
    /// Nearest free victim first.
    Greedy,
    /// Each robot's `victim = ...` for its first trip; later rounds (victims found during the
    /// mission, victims a failed robot dropped) by the optimal rule.
    Manual,
}

impl AssignmentRule {
    /// The TOML name.
    pub fn name(self) -> &'static str {
        match self {
            AssignmentRule::Optimal => "optimal",
            AssignmentRule::Greedy => "greedy",
            AssignmentRule::Manual => "manual",
        }
    }
}

/// What the optimal assignment minimises in each round (`[tasks] objective`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Objective {
    /// The time the round's last victim is out (the default).
    Makespan,
    /// The sum of the times the round's victims are out.
    SumOfTimes,
}

impl Objective {
    /// The TOML name.
    pub fn name(self) -> &'static str {
        match self {
            Objective::Makespan => "makespan",
            Objective::SumOfTimes => "sum_of_times",
        }
    }
}

/// `[tasks]`, resolved.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TaskConfig {
    /// The rule.
    pub assignment: AssignmentRule,
    /// Its objective (optimal rule).
    pub objective: Objective,
}

impl Default for TaskConfig {
    fn default() -> Self {
        Self {
            assignment: AssignmentRule::Optimal,
            objective: Objective::Makespan,
        }
    }
}

/// A change of the building or the team during the mission (`[[events]]`).
#[derive(Debug, Clone, PartialEq)]
pub struct ScenarioEvent {
    /// Simulated seconds.
    pub time: f64,
    /// What happens.
    pub kind: EventSpec,
}

/// What a [`ScenarioEvent`] does.
#[derive(Debug, Clone, PartialEq)]
pub enum EventSpec {
    /// These flat cells become blocked (rubble); cells a robot stands on close once it has left
    /// them (see `docs/tasks.md`).
    Collapse {
        /// Flat cells.
        cells: Vec<usize>,
    },
    /// These flat cells become free (a door forced open).
    Clear {
        /// Flat cells.
        cells: Vec<usize>,
    },
    /// A victim is found.
    Victim {
        /// The victim.
        victim: GoalSpec,
        /// Seconds after the event before the robots are told.
        report_delay: f64,
    },
    /// A robot stops for good.
    RobotFailure {
        /// Index into [`Scenario::robots`].
        robot: usize,
    },
}

impl EventSpec {
    /// The TOML name of the kind.
    pub fn name(&self) -> &'static str {
        match self {
            EventSpec::Collapse { .. } => "collapse",
            EventSpec::Clear { .. } => "clear",
            EventSpec::Victim { .. } => "victim",
            EventSpec::RobotFailure { .. } => "robot_failure",
        }
    }
}

/// Where a scenario came from.
#[derive(Debug, Clone, PartialEq)]
pub enum Source {
    /// The embedded paper scenario.
    Embedded,
    /// A file.
    File(PathBuf),
}

impl std::fmt::Display for Source {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Source::Embedded => write!(f, "<embedded paper.toml>"),
            Source::File(p) => write!(f, "{}", p.display()),
        }
    }
}

/// Options of [`Scenario::bare_map_with`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BareMap {
    /// Metres per cell for formats that carry none.
    pub resolution: f64,
    /// Robot radius for inflation, metres.
    pub radius: f64,
    /// Safety margin on top of the radius, metres.
    pub margin: f64,
    /// The cell budget of the map.
    pub max_cells: u64,
    /// Plan on the inflated map (true) or the raw one.
    pub inflate: bool,
}

impl Default for BareMap {
    fn default() -> Self {
        Self {
            resolution: 1.0,
            radius: defaults::ROBOT_RADIUS,
            margin: defaults::INFLATION_MARGIN,
            max_cells: crate::map::formats::DEFAULT_MAX_CELLS,
            inflate: true,
        }
    }
}

/// The blocked mask the planner uses: the inflated map, or the raw map with `inflate = false`.
pub fn planning_mask(
    grid: &OccupancyGrid,
    inflated: &InflatedMap,
    unknown_is_free: bool,
    inflate: bool,
) -> Vec<bool> {
    if inflate {
        inflated.admissible.iter().map(|a| !a).collect()
    } else {
        grid.blocked_mask(unknown_is_free)
    }
}

/// A building's floor as planning reads it: a grid, its inflation, and the scenario's settings
/// that read them. [`Scenario::floor`] is the floor a scenario gives; a mission whose building
/// changes keeps its own grid and inflation and plans on their floor, so that the scenario
/// stays an input.
#[derive(Debug, Clone, Copy)]
pub struct Floor<'a> {
    /// The occupancy grid.
    pub grid: &'a OccupancyGrid,
    /// Its inflation by the robot radius.
    pub inflated: &'a InflatedMap,
    /// Unknown cells count as free.
    pub unknown_is_free: bool,
    /// The planner plans on the inflated map (`planner.inflate`).
    pub inflate: bool,
    /// Where the scenario came from (for errors).
    pub source: &'a Source,
}

impl Floor<'_> {
    /// Where robot centres may stand, per cell (see [`Scenario::admissible_mask`]).
    pub fn admissible_mask(&self) -> Vec<bool> {
        planning_mask(self.grid, self.inflated, self.unknown_is_free, self.inflate)
            .iter()
            .map(|b| !b)
            .collect()
    }

    /// The flat cell of a point where a robot's centre may be, or a message saying why not.
    pub fn admissible_cell(&self, p: [f64; 2]) -> Result<usize, String> {
        let admissible = self.admissible_mask();
        validate::point_cell(
            self.grid,
            &admissible,
            self.inflated,
            self.unknown_is_free,
            p,
        )
    }
}

/// A validated scenario: its map is loaded and inflated, every position is admissible and
/// every goal reachable.
#[derive(Debug, Clone)]
pub struct Scenario {
    /// Name.
    pub name: String,
    /// Where it came from.
    pub source: Source,
    /// The map file (or `paper.txt` for the embedded scenario).
    pub map_file: PathBuf,
    /// The occupancy grid.
    pub grid: OccupancyGrid,
    /// Unknown cells are free (default false: blocked).
    pub unknown_is_free: bool,
    /// The grid inflated by the largest robot radius plus `inflation_margin`.
    pub inflated: InflatedMap,
    /// Planner settings.
    pub planner: PlannerConfig,
    /// Simulation settings.
    pub sim: SimConfig,
    /// Robots.
    pub robots: Vec<RobotSpec>,
    /// Victims.
    pub victims: Vec<GoalSpec>,
    /// Exits.
    pub exits: Vec<GoalSpec>,
    /// How victims are given to robots.
    pub tasks: TaskConfig,
    /// Changes during the mission, in time order.
    pub events: Vec<ScenarioEvent>,
    /// The robots' lidar (`[sensing]`), when the scenario has one (always under `[knowledge]`).
    pub sensing: Option<SensingConfig>,
    /// The building as the team does not know it (`[knowledge]`), when the scenario says so.
    pub knowledge: Option<Knowledge>,
}

impl Scenario {
    /// The embedded paper scenario.
    pub fn paper() -> Result<Self, ScenarioError> {
        Self::paper_from_toml(PAPER_TOML)
    }

    /// The embedded paper scenario from edited text of its TOML (`--set` overrides): the
    /// embedded map while `map.file` is `paper.txt`, else that file relative to the current
    /// folder.
    pub fn paper_from_toml(text: &str) -> Result<Self, ScenarioError> {
        let raw = file::parse(text, &Source::Embedded)?;
        if raw.map.file.get_ref() != "paper.txt" {
            return Self::from_toml(text, Path::new("paper.toml"));
        }
        let grid = crate::map::formats::parse_ascii(
            PAPER_MAP,
            Path::new("paper.txt"),
            &crate::map::LoadOptions {
                resolution: raw.map.resolution.unwrap_or(1.0),
                origin: raw.map.origin.unwrap_or([0.0, 0.0]),
                ..Default::default()
            },
        )?;
        validate::validate(
            raw,
            Source::Embedded,
            PathBuf::from("paper.txt"),
            grid,
            text,
        )
    }

    /// A scenario from its text `toml`, named `name`, whose map file `map_file` holds the
    /// ASCII map `map_text` (a generated scenario, [`crate::generate::family`]), validated as
    /// if its files were written to the current folder.
    pub fn from_texts(
        name: &str,
        toml: &str,
        map_file: &str,
        map_text: &str,
    ) -> Result<Self, ScenarioError> {
        let path = PathBuf::from(format!("{name}.toml"));
        let source = Source::File(path.clone());
        let raw = file::parse(toml, &source)?;
        let grid = crate::map::formats::parse_ascii(
            map_text,
            Path::new(map_file),
            &crate::map::LoadOptions {
                resolution: raw.map.resolution.unwrap_or(1.0),
                origin: raw.map.origin.unwrap_or([0.0, 0.0]),
                ..Default::default()
            },
        )?;
        validate::validate(raw, source, PathBuf::from(map_file), grid, toml)
    }

    /// [`Scenario::from_texts`] whose `knowledge.prior` floor plan is the ASCII map
    /// `prior_text` (a generated scenario with a damaged prior, [`crate::generate::family`]).
    pub fn from_texts_with_prior(
        name: &str,
        toml: &str,
        map_file: &str,
        map_text: &str,
        prior_text: &str,
    ) -> Result<Self, ScenarioError> {
        let path = PathBuf::from(format!("{name}.toml"));
        let source = Source::File(path.clone());
        let raw = file::parse(toml, &source)?;
        let opts = crate::map::LoadOptions {
            resolution: raw.map.resolution.unwrap_or(1.0),
            origin: raw.map.origin.unwrap_or([0.0, 0.0]),
            ..Default::default()
        };
        let grid = crate::map::formats::parse_ascii(map_text, Path::new(map_file), &opts)?;
        let prior = crate::map::formats::parse_ascii(prior_text, Path::new("prior"), &opts)?;
        validate::validate_with_prior(
            raw,
            source,
            PathBuf::from(map_file),
            grid,
            toml,
            Some(prior),
        )
    }

    /// Parses scenario text against the schema only (unknown keys, wrong types), without
    /// loading the map or validating values.
    pub fn check_schema(text: &str, source: &Source) -> Result<(), ScenarioError> {
        file::parse(text, source).map(|_| ())
    }

    /// Loads and validates a scenario file.
    pub fn load(path: &Path) -> Result<Self, ScenarioError> {
        Self::load_with(path, None)
    }

    /// Loads and validates a scenario file; `max_cells`, when given, overrides the scenario's
    /// `map.max_cells` (the command line's `--max-cells`).
    pub fn load_with(path: &Path, max_cells: Option<u64>) -> Result<Self, ScenarioError> {
        let text = std::fs::read_to_string(path).map_err(|e| ScenarioError::Io {
            path: path.to_path_buf(),
            source: e,
        })?;
        Self::from_toml_with(&text, path, max_cells)
    }

    /// Parses and validates scenario text that lives at `path` (map paths are relative to it).
    pub fn from_toml(text: &str, path: &Path) -> Result<Self, ScenarioError> {
        Self::from_toml_with(text, path, None)
    }

    /// [`Scenario::from_toml`] with `max_cells` overriding the scenario's `map.max_cells`.
    pub fn from_toml_with(
        text: &str,
        path: &Path,
        max_cells: Option<u64>,
    ) -> Result<Self, ScenarioError> {
        let source = Source::File(path.to_path_buf());
        let raw = file::parse(text, &source)?;
        let dir = path.parent().unwrap_or(Path::new("."));
        let map_file = dir.join(raw.map.file.get_ref());
        validate::check_map_numbers(&raw, &source)?;
        let opts = crate::map::LoadOptions {
            resolution: raw.map.resolution.unwrap_or(1.0),
            origin: raw.map.origin.unwrap_or([0.0, 0.0]),
            max_cells: max_cells
                .or(raw.map.max_cells)
                .unwrap_or(crate::map::formats::DEFAULT_MAX_CELLS),
        };
        let grid = crate::map::load_map(&map_file, &opts).map_err(|e| {
            let (l, c) = file::line_col(text, raw.map.file.span().start);
            ScenarioError::MapFile {
                location: format!("{source}:{l}:{c}"),
                source: e,
            }
        })?;
        validate::validate(raw, source, map_file, grid, text)
    }

    /// The loaded scenario, or the embedded paper one when `path` is `None`.
    pub fn load_or_paper(path: Option<&Path>) -> Result<Self, ScenarioError> {
        Self::load_or_paper_with(path, None)
    }

    /// [`Scenario::load_or_paper`] with `max_cells` overriding the scenario's `map.max_cells`.
    pub fn load_or_paper_with(
        path: Option<&Path>,
        max_cells: Option<u64>,
    ) -> Result<Self, ScenarioError> {
        match path {
            Some(p) => Self::load_with(p, max_cells),
            None => Self::paper(),
        }
    }

    /// A scenario without robots for planning on a bare map file: the shortest model with its
    /// defaults, a robot of `radius` for inflation, and `goals` as its exits.
    pub fn bare_map(
        path: &Path,
        resolution: f64,
        radius: f64,
        margin: f64,
        goals: &[(String, [f64; 2])],
    ) -> Result<Self, ScenarioError> {
        Self::bare_map_with(
            path,
            goals,
            &BareMap {
                resolution,
                radius,
                margin,
                ..BareMap::default()
            },
        )
    }

    /// [`Scenario::bare_map`] with every option: the cell budget, and planning (and checking
    /// the goals) on the raw map when `inflate` is false.
    pub fn bare_map_with(
        path: &Path,
        goals: &[(String, [f64; 2])],
        o: &BareMap,
    ) -> Result<Self, ScenarioError> {
        let BareMap {
            resolution,
            radius,
            margin,
            max_cells,
            inflate,
        } = *o;
        let source = Source::File(path.to_path_buf());
        let bad = |key: &str, message: String| ScenarioError::Invalid {
            location: path.display().to_string(),
            key: key.to_string(),
            message,
        };
        if !(resolution.is_finite() && resolution > 0.0) {
            return Err(bad(
                "--resolution",
                format!("must be a positive number, got {resolution}"),
            ));
        }
        if !(radius.is_finite() && radius > 0.0) {
            return Err(bad(
                "--radius",
                format!("must be a positive number, got {radius}"),
            ));
        }
        if !(margin.is_finite() && margin >= 0.0) {
            return Err(bad(
                "margin",
                format!("must be a finite number >= 0, got {margin}"),
            ));
        }
        let grid = crate::map::load_map(
            path,
            &crate::map::LoadOptions {
                resolution,
                origin: [0.0, 0.0],
                max_cells,
            },
        )?;
        let inflated = InflatedMap::new(&grid, radius, margin, false);
        let admissible: Vec<bool> = planning_mask(&grid, &inflated, false, inflate)
            .iter()
            .map(|b| !b)
            .collect();
        let mut exits = Vec::new();
        for (name, p) in goals {
            validate::point_cell(&grid, &admissible, &inflated, false, *p)
                .map_err(|m| bad(&format!("goal '{name}'"), m))?;
            exits.push(GoalSpec {
                name: name.clone(),
                position: *p,
                priority: 0,
            });
        }
        let planner = PlannerConfig {
            inflate,
            ..PlannerConfig::defaults(ModelKind::Shortest, &grid)
        };
        let sim = SimConfig {
            noise: NoiseConfig::None,
            ..SimConfig::default()
        };
        let name = path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        Ok(Self {
            name,
            source,
            map_file: path.to_path_buf(),
            grid,
            unknown_is_free: false,
            inflated,
            planner,
            sim,
            robots: Vec::new(),
            victims: Vec::new(),
            exits,
            tasks: TaskConfig::default(),
            events: Vec::new(),
            sensing: None,
            knowledge: None,
        })
    }

    /// The scenario's floor as it is given (a mission changes its own copy: see [`Floor`]).
    pub fn floor(&self) -> Floor<'_> {
        Floor {
            grid: &self.grid,
            inflated: &self.inflated,
            unknown_is_free: self.unknown_is_free,
            inflate: self.planner.inflate,
            source: &self.source,
        }
    }

    /// Where robot centres may stand, per cell: the planner's admissible cells (the inflated map,
    /// or the raw map's free cells with `planner.inflate = false`).
    pub fn admissible_mask(&self) -> Vec<bool> {
        self.floor().admissible_mask()
    }

    /// The flat cell of a point where a robot's centre may be, or a message saying why not.
    pub fn admissible_cell(&self, p: [f64; 2]) -> Result<usize, String> {
        self.floor().admissible_cell(p)
    }

    /// Index of a robot by name.
    pub fn robot_index(&self, name: &str) -> Option<usize> {
        self.robots.iter().position(|r| r.name == name)
    }

    /// The largest robot radius.
    pub fn max_radius(&self) -> f64 {
        self.robots.iter().map(|r| r.radius).fold(0.0, f64::max)
    }

    /// All goals: victims first, then exits, as (name, position).
    pub fn goals(&self) -> impl Iterator<Item = &GoalSpec> {
        self.victims.iter().chain(self.exits.iter())
    }
}
