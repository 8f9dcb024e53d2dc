//! Multi-robot coordination: a joint plan of who goes where first, and its execution order.
//!
//! Between the policies (one per goal, from [`crate::mdp`]) and the controller (in
//! [`crate::sim`]): [`Coordination::plan`] builds the [`CoordGraph`] over the admissible cells,
//! finds a joint plan with LaCAM over disc footprints ([`lacam`]) guided by each goal's hop
//! distance (among equally short moves the one nearest the straight line of the robot's leg,
//! then the goal's MDP value), and turns it into a [`Schedule`] ([`tpg`]) that the simulation executes: a robot heads
//! for its next stop only once the robots scheduled near it before have moved on.
//!
//! This module knows nothing of Rapier, Rerun or scenarios: it takes a grid, a mask and the
//! robots' specs. The guarantee and its assumptions are in `docs/coordination.md`.

pub mod graph;
pub mod lacam;
pub mod lanes;
pub mod lns;
pub mod shortcut;
pub mod tpg;
pub mod walls;

pub use graph::CoordGraph;
pub use lacam::{AgentSpec, GoalField, JointPlan, SearchFailure, Step};
pub use lanes::Lanes;
pub use tpg::Schedule;
pub use walls::WallClearance;

use crate::geom::dist;
use crate::map::OccupancyGrid;

/// Default extra gap kept between two discs' surfaces at their planned standing points, metres.
pub const DEFAULT_MARGIN: f64 = 0.4;
/// Default bound on the joint search's memory, bytes.
pub const DEFAULT_MEMORY_BUDGET: usize = 256 << 20;

/// A goal as the coordinator sees it.
#[derive(Debug, Clone, Copy)]
pub struct GoalInput<'a> {
    /// Name, for messages.
    pub name: &'a str,
    /// World position.
    pub position: [f64; 2],
    /// Cost-to-go on every fine cell (lower is better): the MDP value, oriented.
    pub cost: &'a [f64],
}

/// A robot as the coordinator sees it.
#[derive(Debug, Clone)]
pub struct RobotInput {
    /// Name, for messages.
    pub name: String,
    /// Where it stands now; `None` once it left the building (it takes no part in the plan).
    pub position: Option<[f64; 2]>,
    /// Disc radius.
    pub radius: f64,
    /// Indices in the goals of the victims it picks up, in order (at most [`lacam::MAX_TRIP`];
    /// empty when it drives straight to its exit, carrying or not).
    pub victims: Vec<usize>,
    /// Index of its exit in the goals.
    pub exit: usize,
    /// Rank in the scenario's priority list (`usize::MAX`: none given).
    pub rank: usize,
    /// It stays at its exit goal instead of leaving there (an exploring robot's target).
    pub parks: bool,
}

/// Coordination settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CoordConfig {
    /// Gap between discs' surfaces at planned standing points, metres.
    pub margin: f64,
    /// Memory bound of the search, bytes.
    pub memory_budget: usize,
    /// Standing points moved toward the walls, lanes as wide as the building allows
    /// (`sim.coord_graph = "lanes"`, [`lanes`]); `None`: cell centres.
    pub lanes: Option<Lanes>,
    /// With `lanes`: plan on the cell centres and on lanes, and take the better plan
    /// (`sim.coord_graph = "auto"`, [`Coordination::plan`]); `false`: on lanes only.
    pub centres_fallback: bool,
    /// The search on the first plan found (`sim.coord_refine`, [`lns`]).
    pub refine: lns::Refine,
    /// Straight drives past stops where the walls allow (`sim.shortcuts`, [`shortcut`]);
    /// `None`: stop by stop.
    pub shortcuts: Option<WallClearance>,
    /// Which of equally short moves the joint search prefers (`sim.coord_ties`).
    pub ties: lacam::Ties,
}

impl Default for CoordConfig {
    fn default() -> Self {
        Self {
            margin: DEFAULT_MARGIN,
            memory_budget: DEFAULT_MEMORY_BUDGET,
            lanes: None,
            centres_fallback: false,
            refine: lns::Refine::OFF,
            shortcuts: None,
            ties: lacam::Ties::Policy,
        }
    }
}

/// Why the robots cannot be coordinated.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CoordError {
    /// A robot or goal is not on the coordination graph.
    #[error("{what} at [{x:.2}, {y:.2}] is on no admissible cell of the coordination graph")]
    OffGraph {
        /// Which robot or goal.
        what: String,
        /// Position.
        x: f64,
        /// Position.
        y: f64,
    },
    /// A robot cannot reach its victim or exit on the coordination graph.
    #[error("robot {robot} cannot reach {goal} on the coordination graph (a passage narrower than its blocks of {cell:.2} m)")]
    Unreachable {
        /// Robot name.
        robot: String,
        /// Goal name.
        goal: String,
        /// Block size, metres.
        cell: f64,
    },
    /// The graph has more vertices than a configuration can encode (2^28 - 1).
    #[error("the coordination graph has {vertices} vertices, more than the 2^28 - 1 a joint plan can address")]
    TooLarge {
        /// Vertices.
        vertices: usize,
    },
    /// A trip picks up more victims than a joint plan can encode.
    #[error("robot {robot} is to pick up {victims} victims in one trip, more than the {} a joint plan can encode", lacam::MAX_TRIP)]
    TripTooLong {
        /// Robot name.
        robot: String,
        /// Victims of its trip.
        victims: usize,
    },
    /// Two robots start closer than the coordination distance.
    #[error("robots {a} and {b} start {distance:.2} m apart (centres), closer than the {required:.2} m that coordination keeps (radii + sim.coord_margin)")]
    StartsTooClose {
        /// One robot.
        a: String,
        /// The other.
        b: String,
        /// Centre distance.
        distance: f64,
        /// Required centre distance.
        required: f64,
    },
    /// No joint plan exists (or none was found within the budget).
    #[error("infeasible: {}", infeasible_message(.robots, .starts, .places, *.exhausted, *.nodes))]
    Infeasible {
        /// Robots that cannot all finish: those still in the building in the most advanced
        /// joint configuration the search reached.
        robots: Vec<String>,
        /// Where they start (where they stood when planned), world metres.
        starts: Vec<[f64; 2]>,
        /// Where they stand in that configuration, world metres.
        places: Vec<[f64; 2]>,
        /// Every reachable joint configuration was explored.
        exhausted: bool,
        /// Configurations explored.
        nodes: usize,
    },
}

/// `a`, `a and b`, `a, b and c`.
fn and_list(items: &[String]) -> String {
    match items {
        [] => String::new(),
        [one] => one.clone(),
        [rest @ .., last] => format!("{} and {last}", rest.join(", ")),
    }
}

/// The robots stuck, from where they start; then where the search left them.
fn infeasible_message(
    robots: &[String],
    starts: &[[f64; 2]],
    places: &[[f64; 2]],
    exhausted: bool,
    nodes: usize,
) -> String {
    let at = |p: &[f64; 2]| format!("[{:.1}, {:.1}]", p[0], p[1]);
    let who: Vec<String> = robots
        .iter()
        .zip(starts)
        .map(|(r, p)| format!("{r} (start {})", at(p)))
        .collect();
    let deepest: Vec<String> = robots
        .iter()
        .zip(places)
        .map(|(r, p)| format!("{r} at {}", at(p)))
        .collect();
    let (who, deepest) = (and_list(&who), deepest.join(", "));
    let blocked = match robots.len() {
        1 => "cannot finish its trip",
        2 => "cannot pass each other",
        _ => "cannot all pass each other",
    };
    if exhausted {
        format!(
            "{who} {blocked}: no joint plan exists (all {nodes} reachable joint configurations explored, no passing place lets them through); most advanced configuration searched: {deepest}"
        )
    } else {
        format!(
            "no joint plan found for {who} within the search budget ({nodes} joint configurations; they did not get past each other); most advanced configuration searched: {deepest}"
        )
    }
}

/// A joint plan ready to execute.
#[derive(Debug, Clone)]
pub struct Coordination {
    /// The graph.
    pub graph: CoordGraph,
    /// The plan.
    pub plan: JointPlan,
    /// Its execution order.
    pub schedule: Schedule,
    /// The gap kept between discs at conflicting standing points, metres (the configured
    /// margin, less [`lanes::LANE_SLACK`] with lanes).
    pub margin: f64,
    /// Radii of the robots.
    pub radii: Vec<f64>,
    /// Per robot, the vertices of the victims it picks up, in order (empty when it left).
    pub victim_vertices: Vec<Vec<u32>>,
    /// The joint plan's lower bound, in plan steps: the longest of the robots' trips alone
    /// (shortest routes on the graph through its victims to its exit, no other robot).
    pub bound_steps: u32,
    /// The wall clearance straight drives past stops keep (`None`: none are driven).
    pub shortcuts: Option<WallClearance>,
    /// Whether the plan stands on the lanes graph (`false`: on the cell centres, also where
    /// lanes were asked for on a map whose blocks are several cells).
    pub on_lanes: bool,
    /// How the graph was chosen (`sim.coord_graph = "auto"`: `CoordConfig::centres_fallback`).
    pub choice: GraphChoice,
    /// The LaCAM attempt that found the plan (its index in [`LACAM_ATTEMPTS`]); `None` when
    /// every attempt ran out of budget and a fallback made it (`plan.method` says which).
    pub attempt: Option<usize>,
}

/// LaCAM's attempts on one graph, in order: the generator's push heuristic, and whether the
/// priorities are reversed (the robots with the least to do give way first).
pub const LACAM_ATTEMPTS: [(lacam::PushMode, bool); 4] = [
    (lacam::PushMode::StepAside, false),
    (lacam::PushMode::Strict, false),
    (lacam::PushMode::StepAside, true),
    (lacam::PushMode::Strict, true),
];

/// "auto" plans on the lanes graph too when the centres' plan is more than this above its
/// bound (numerator, denominator: 6/5, the makespan more than 1.2 times the bound). Small teams'
/// plans are near their bounds, and lanes, whose points are moved toward the walls, bend their
/// routes (`docs/coordination.md`, "Lanes").
pub const AUTO_LANES_ABOVE: (u64, u64) = (6, 5);

/// "auto" takes the lanes graph's plan when its objective (makespan or sum of times, plan steps)
/// is at most this fraction of the centres' (9/10): a lanes step is as long as a centres' one or,
/// where a route turns between lanes, longer.
pub const AUTO_LANES_GAIN: (u64, u64) = (9, 10);

/// "auto" searches the lanes graph, its second opinion, with this fraction of the memory budget
/// (1/4: 64 MiB of the default 256), never less than [`AUTO_LANES_MIN_MEMORY`]
/// ([`lanes_budget`]). LaCAM either finds a plan early or thrashes among explored
/// configurations until the budget is gone: on the generated corridor, rooms, crowd and
/// warehouse floors of `bench coord` (2 to 32 robots, seeds 1000 to 1004) every lanes plan
/// took at most 54 MiB of its search's budget (all but two at most 4 MiB), and every attempt
/// that found none took all of it. A failed second search, four such attempts, was two thirds
/// of the planning of the 128-robot warehouse floors (`check` on `generate warehouse --seed
/// 1000 --robots 128`: 4.0 s on the centres alone, 7.2 s with the whole budget for lanes, 5.4 s
/// with the quarter). A lanes plan that needs more than its budget is not found, and "auto"
/// keeps the centres' plan.
pub const AUTO_LANES_BUDGET: usize = 4;

/// The least memory budget of "auto"'s lanes search (32 MiB) unless the whole budget is
/// smaller: the budget replans and task rounds have (`sim::REPLAN_MEMORY`) for each graph, as
/// they had before the fraction, so the fraction shortens only the first plans' second search,
/// the one measured.
pub const AUTO_LANES_MIN_MEMORY: usize = 32 << 20;

/// "auto": the memory budget of the lanes search when the whole is `budget`: a quarter of it
/// ([`AUTO_LANES_BUDGET`]), at least [`AUTO_LANES_MIN_MEMORY`], at most `budget`.
pub fn lanes_budget(budget: usize) -> usize {
    (budget / AUTO_LANES_BUDGET)
        .max(AUTO_LANES_MIN_MEMORY)
        .min(budget)
}

/// "auto": whether a plan on the cell centres of `makespan` steps, with a bound of `bound`,
/// is far enough above its bound to search the lanes graph too ([`AUTO_LANES_ABOVE`]).
pub fn lanes_worth_trying(makespan: u32, bound: u32) -> bool {
    u64::from(makespan) * AUTO_LANES_ABOVE.1 > u64::from(bound) * AUTO_LANES_ABOVE.0
}

/// "auto": whether a lanes plan of objective `lanes` beats one of `centres` on the cell centres
/// ([`AUTO_LANES_GAIN`]).
pub fn lanes_better(centres: u64, lanes: u64) -> bool {
    lanes * AUTO_LANES_GAIN.1 <= centres * AUTO_LANES_GAIN.0
}

/// How [`Coordination::plan`] chose the graph its plan stands on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GraphChoice {
    /// The one graph asked for (centres, lanes, or a map whose blocks are several cells).
    Asked,
    /// "auto": the centres' plan is near its bound ([`AUTO_LANES_ABOVE`]); lanes not tried.
    NearBound,
    /// "auto": the joint search found no plan on lanes; the centres' plan.
    LanesFailed,
    /// "auto": planned on both; the objective of each plan, in plan steps.
    Compared {
        /// The centres' plan.
        centres: u64,
        /// The lanes' plan.
        lanes: u64,
    },
    /// "auto": no plan on the cell centres; the lanes graph's.
    CentresInfeasible,
}

/// Which searches a plan on one graph may fall back to when LaCAM finds no plan.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Fallbacks {
    /// Prioritized planning, then serving the robots one after another.
    All,
    /// LaCAM only: its failure is the answer (another graph is tried next).
    LacamOnly,
}

impl Coordination {
    /// Plans `robots` to their victims and exits on `grid`, where robot centres may stand on
    /// the cells `admissible` marks.
    ///
    /// With `cfg.lanes` and `cfg.centres_fallback` ("auto"), on the cell centres first (with
    /// every fallback, and the lanes graph's margin); when that plan's makespan is more than
    /// [`AUTO_LANES_ABOVE`] times its bound, on the lanes graph too (LaCAM's four attempts
    /// on [`lanes_budget`] of the memory budget, no other fallback), whose plan is taken when
    /// its objective is at most
    /// [`AUTO_LANES_GAIN`] of the centres'; when no plan exists on the centres, on lanes (every
    /// fallback). Either plan is one the search made on one graph, so everything
    /// `docs/coordination.md` argues of a plan holds of the one taken.
    /// Only a failed search moves to the other graph: the other errors (a robot or goal off
    /// the graph, a goal it cannot reach, starts too close) are the same on both graphs, whose
    /// vertices and edges are the same (lanes move points, never add or drop an edge, and
    /// never move a start or a goal). The choice is made on plan steps only: deterministic.
    pub fn plan(
        grid: &OccupancyGrid,
        admissible: &[bool],
        goals: &[GoalInput<'_>],
        robots: &[RobotInput],
        cfg: CoordConfig,
    ) -> Result<Self, CoordError> {
        let lanes_apply = cfg.lanes.is_some() && CoordGraph::block_cells(grid.resolution()) == 1;
        if !(lanes_apply && cfg.centres_fallback) {
            return Self::plan_on(grid, admissible, goals, robots, cfg, Fallbacks::All);
        }
        // "auto": the cell centres first. Their margin is the lanes graph's: robots that stood
        // in two lanes of the last plan (`margin - LANE_SLACK` apart) are not too close for it.
        let centres_cfg = CoordConfig {
            lanes: None,
            margin: cfg.margin - lanes::LANE_SLACK,
            ..cfg
        };
        let centres =
            match Self::plan_on(grid, admissible, goals, robots, centres_cfg, Fallbacks::All) {
                // No plan on the centres (a one-lane corridor two robots must pass in): lanes, with
                // every fallback there.
                Err(CoordError::Infeasible { .. }) => {
                    return Self::plan_on(grid, admissible, goals, robots, cfg, Fallbacks::All).map(
                        |c| Self {
                            choice: GraphChoice::CentresInfeasible,
                            ..c
                        },
                    )
                }
                other => other?,
            };
        if !lanes_worth_trying(centres.plan.makespan, centres.bound_steps) {
            return Ok(Self {
                choice: GraphChoice::NearBound,
                ..centres
            });
        }
        let objective = cfg.refine.objective;
        // The second opinion gets a fraction of the budget (`lanes_budget`).
        let lanes_cfg = CoordConfig {
            memory_budget: lanes_budget(cfg.memory_budget),
            ..cfg
        };
        match Self::plan_on(
            grid,
            admissible,
            goals,
            robots,
            lanes_cfg,
            Fallbacks::LacamOnly,
        ) {
            Ok(on_lanes) => {
                let (c, l) = (centres.plan.cost(objective), on_lanes.plan.cost(objective));
                let choice = GraphChoice::Compared {
                    centres: c,
                    lanes: l,
                };
                if lanes_better(c, l) {
                    Ok(Self { choice, ..on_lanes })
                } else {
                    Ok(Self { choice, ..centres })
                }
            }
            Err(CoordError::Infeasible { .. }) => Ok(Self {
                choice: GraphChoice::LanesFailed,
                ..centres
            }),
            Err(e) => Err(e),
        }
    }

    /// [`Coordination::plan`] on the one graph `cfg.lanes` says, falling back as `fallbacks`
    /// says when LaCAM finds no plan.
    fn plan_on(
        grid: &OccupancyGrid,
        admissible: &[bool],
        goals: &[GoalInput<'_>],
        robots: &[RobotInput],
        cfg: CoordConfig,
        fallbacks: Fallbacks,
    ) -> Result<Self, CoordError> {
        let anchors: Vec<[f64; 2]> = goals
            .iter()
            .map(|g| g.position)
            .chain(robots.iter().filter_map(|r| r.position))
            .collect();
        let graph = CoordGraph::with_lanes(grid, admissible, &anchors, cfg.lanes);
        // Moved points give up a little of the margin (`lanes::LANE_SLACK`).
        let on_lanes = cfg.lanes.is_some() && graph.k == 1;
        let margin = if on_lanes {
            cfg.margin - lanes::LANE_SLACK
        } else {
            cfg.margin
        };
        if graph.len() >= lacam::MAX_VERTICES {
            return Err(CoordError::TooLarge {
                vertices: graph.len(),
            });
        }
        let off = |what: String, p: [f64; 2]| CoordError::OffGraph {
            what,
            x: p[0],
            y: p[1],
        };
        let mut fields = Vec::with_capacity(goals.len());
        for g in goals {
            let v = graph.vertex_at(grid, g.position);
            if v == graph::NONE {
                return Err(off(format!("goal {}", g.name), g.position));
            }
            let hops = graph.hops_to(v);
            let tie = (0..graph.len() as u32)
                .map(|u| g.cost[graph.fine_cell(u)] as f32)
                .collect();
            fields.push(GoalField {
                vertex: v,
                hops,
                tie,
            });
        }
        let mut starts = Vec::with_capacity(robots.len());
        let mut bound_steps = 0u32;
        for r in robots {
            let Some(position) = r.position else {
                starts.push(graph::NONE);
                continue;
            };
            let v = graph.vertex_at(grid, position);
            if v == graph::NONE {
                return Err(off(format!("robot {}", r.name), position));
            }
            let unreachable = |goal: usize| CoordError::Unreachable {
                robot: r.name.clone(),
                goal: goals[goal].name.to_string(),
                cell: graph.cell,
            };
            if r.victims.len() > lacam::MAX_TRIP {
                return Err(CoordError::TripTooLong {
                    robot: r.name.clone(),
                    victims: r.victims.len(),
                });
            }
            let mut from = v;
            let mut alone = 0u32;
            for &goal in r.victims.iter().chain(std::iter::once(&r.exit)) {
                let hops = fields[goal].hops[from as usize];
                if hops == graph::NONE {
                    return Err(unreachable(goal));
                }
                alone += hops;
                from = fields[goal].vertex;
            }
            bound_steps = bound_steps.max(alone);
            starts.push(v);
        }
        for a in 0..robots.len() {
            for b in a + 1..robots.len() {
                if starts[a] == graph::NONE || starts[b] == graph::NONE {
                    continue;
                }
                let (pa, pb) = (graph.point(starts[a]), graph.point(starts[b]));
                let d = dist(pa, pb);
                let need = robots[a].radius + robots[b].radius + margin;
                if d < need {
                    return Err(CoordError::StartsTooClose {
                        a: robots[a].name.clone(),
                        b: robots[b].name.clone(),
                        distance: d,
                        required: need,
                    });
                }
            }
        }
        let agents = initial_priorities(robots, &starts, &fields);
        let mut problem = lacam::Problem {
            graph: &graph,
            goals: &fields,
            agents,
            margin,
            memory_budget: cfg.memory_budget,
            push: lacam::PushMode::StepAside,
            refine: cfg.refine,
            ties: cfg.ties,
        };
        // LaCAM with each generator heuristic in turn; when neither finds a plan within the
        // budget, plan the robots one after another (prioritized), and failing that serve them
        // one after another. An exhausted search is a proof that no plan exists, and ends the
        // attempts.
        let mut failure = None;
        let mut plan = None;
        let forward: Vec<f64> = problem.agents.iter().map(|a| a.priority).collect();
        for (attempt, (push, reversed)) in LACAM_ATTEMPTS.into_iter().enumerate() {
            problem.push = push;
            // The reversed attempts give way to the robots with the least to do first.
            for (a, &p) in problem.agents.iter_mut().zip(&forward) {
                a.priority = if reversed { 1.0 - p } else { p };
            }
            match lacam::solve(&problem) {
                Ok(p) => {
                    plan = Some((p, Some(attempt)));
                    break;
                }
                Err(f) => {
                    let proof = f.exhausted;
                    failure = Some(f);
                    if proof {
                        break;
                    }
                }
            }
        }
        let (plan, attempt) = match (plan, failure) {
            (Some(p), _) => p,
            (None, Some(f)) if f.exhausted || fallbacks == Fallbacks::LacamOnly => {
                return Err(infeasible(&f, robots, &graph))
            }
            (None, Some(f)) => lacam::prioritized(&problem)
                .or_else(|| lacam::sequential(&problem))
                .map(|p| (p, None))
                .ok_or_else(|| infeasible(&f, robots, &graph))?,
            (None, None) => unreachable!("at least one search ran"),
        };
        let radii: Vec<f64> = robots.iter().map(|r| r.radius).collect();
        let schedule = Schedule::new(&graph, &plan, &radii, margin);
        let victim_vertices = robots
            .iter()
            .map(|r| {
                if r.position.is_none() {
                    Vec::new()
                } else {
                    r.victims.iter().map(|&g| fields[g].vertex).collect()
                }
            })
            .collect();
        Ok(Self {
            victim_vertices,
            bound_steps,
            shortcuts: cfg.shortcuts,
            on_lanes,
            choice: GraphChoice::Asked,
            attempt,
            graph,
            plan,
            schedule,
            margin,
            radii,
        })
    }

    /// The world points of robot `i`'s planned route.
    pub fn route_points(&self, i: usize) -> Vec<[f64; 2]> {
        self.schedule.routes[i]
            .iter()
            .map(|s| self.graph.point(s.v))
            .collect()
    }
}

fn infeasible(f: &SearchFailure, robots: &[RobotInput], graph: &CoordGraph) -> CoordError {
    CoordError::Infeasible {
        robots: f.stuck.iter().map(|&i| robots[i].name.clone()).collect(),
        starts: f
            .stuck
            .iter()
            .map(|&i| robots[i].position.unwrap_or([f64::NAN; 2]))
            .collect(),
        places: f.at.iter().map(|&v| graph.point(v)).collect(),
        exhausted: f.exhausted,
        nodes: f.nodes,
    }
}

/// PIBT's initial priorities: the scenario's priority list first, then the longest route first
/// (the robot with most to do gets its way), ties by scenario order. Values in (0, 1), distinct.
fn initial_priorities(
    robots: &[RobotInput],
    starts: &[u32],
    fields: &[GoalField],
) -> Vec<AgentSpec> {
    let n = robots.len();
    let length = |i: usize| -> u64 {
        let r = &robots[i];
        if starts[i] == graph::NONE {
            return 0;
        }
        let mut at = starts[i];
        let mut hops = 0u64;
        for &goal in r.victims.iter().chain(std::iter::once(&r.exit)) {
            hops += fields[goal].hops[at as usize] as u64;
            at = fields[goal].vertex;
        }
        hops
    };
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| {
        robots[a]
            .rank
            .cmp(&robots[b].rank)
            .then(length(b).cmp(&length(a)))
            .then(a.cmp(&b))
    });
    let mut prio = vec![0.0; n];
    for (pos, &i) in order.iter().enumerate() {
        prio[i] = (n - pos) as f64 / (n + 1) as f64;
    }
    robots
        .iter()
        .enumerate()
        .map(|(i, r)| AgentSpec {
            radius: r.radius,
            start: starts[i],
            victims: r.victims.clone(),
            exit: r.exit,
            priority: prio[i],
            parks: r.parks,
        })
        .collect()
}
