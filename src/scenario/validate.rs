//! Raw TOML values to a typed, checked [`Scenario`].

use std::collections::{HashSet, VecDeque};
use std::ops::Range;
use std::path::PathBuf;

use super::file::{line_col, RawScenario};
use super::{
    GoalSpec, ModelKind, NoiseConfig, PlannerConfig, RobotSpec, Scenario, ScenarioError, SimConfig,
    Source,
};
use crate::map::{Cell, InflatedMap, OccupancyGrid};
use crate::mdp::{ActionSet, StopRule, Sweep};

/// The shortest model's default crash cost: 1000, or more on large maps, so that it always
/// exceeds the cost of the longest path (10 m per cell of the map); a lower crash cost makes the
/// planner drive into a wall on purpose rather than take a long way round.
pub fn default_crash_cost(grid: &OccupancyGrid) -> f64 {
    1000f64.max(10.0 * grid.len() as f64 * grid.resolution())
}

/// Default inflation margin on top of the robot radius, metres.
pub const DEFAULT_MARGIN: f64 = 0.2;

struct Ctx<'a> {
    source: &'a Source,
    text: &'a str,
}

impl Ctx<'_> {
    fn err(
        &self,
        span: Option<Range<usize>>,
        key: impl Into<String>,
        message: impl Into<String>,
    ) -> ScenarioError {
        let location = match span {
            Some(s) => {
                let (l, c) = line_col(self.text, s.start);
                format!("{}:{l}:{c}", self.source)
            }
            None => self.source.to_string(),
        };
        ScenarioError::Invalid {
            location,
            key: key.into(),
            message: message.into(),
        }
    }

    fn finite(&self, key: &str, v: f64) -> Result<f64, ScenarioError> {
        if v.is_finite() {
            Ok(v)
        } else {
            Err(self.err(None, key, format!("must be a finite number, got {v}")))
        }
    }
    fn positive(&self, key: &str, v: f64) -> Result<f64, ScenarioError> {
        if v.is_finite() && v > 0.0 {
            Ok(v)
        } else {
            Err(self.err(None, key, format!("must be a positive number, got {v}")))
        }
    }
    fn non_negative(&self, key: &str, v: f64) -> Result<f64, ScenarioError> {
        if v.is_finite() && v >= 0.0 {
            Ok(v)
        } else {
            Err(self.err(None, key, format!("must be a finite number >= 0, got {v}")))
        }
    }
    fn in_range(&self, key: &str, v: f64, lo: f64, hi: f64) -> Result<f64, ScenarioError> {
        if v.is_finite() && v >= lo && v <= hi {
            Ok(v)
        } else {
            Err(self.err(None, key, format!("must be in [{lo}, {hi}], got {v}")))
        }
    }
}

/// Checks the `[map]` numbers before the map is loaded (a bad resolution would otherwise show
/// up as a map error).
pub(crate) fn check_map_numbers(raw: &RawScenario, source: &Source) -> Result<(), ScenarioError> {
    let cx = Ctx { source, text: "" };
    if let Some(r) = raw.map.resolution {
        cx.positive("map.resolution", r)?;
    }
    if let Some([x, y]) = raw.map.origin {
        cx.finite("map.origin[0]", x)?;
        cx.finite("map.origin[1]", y)?;
    }
    Ok(())
}

pub(crate) fn validate(
    raw: RawScenario,
    source: Source,
    map_file: PathBuf,
    grid: OccupancyGrid,
    text: &str,
) -> Result<Scenario, ScenarioError> {
    check_map_numbers(&raw, &source)?;
    let cx = Ctx {
        source: &source,
        text,
    };
    let margin = cx.non_negative(
        "map.inflation_margin",
        raw.map.inflation_margin.unwrap_or(DEFAULT_MARGIN),
    )?;
    let unknown_is_free = raw.map.unknown_is_free.unwrap_or(false);

    // ---- planner
    let p = &raw.planner;
    let model = p.model.unwrap_or(ModelKind::Shortest);
    let gamma = p.gamma.unwrap_or(match model {
        ModelKind::Paper => 0.9,
        ModelKind::Shortest => 1.0,
    });
    if !(gamma.is_finite() && gamma > 0.0 && gamma <= 1.0) {
        return Err(cx.err(
            None,
            "planner.gamma",
            format!("must be in (0, 1], got {gamma}"),
        ));
    }
    if model == ModelKind::Paper && gamma >= 1.0 {
        return Err(cx.err(
            None,
            "planner.gamma",
            format!("the paper model discounts every payoff and needs gamma < 1, got {gamma}"),
        ));
    }
    let epsilon = cx.positive(
        "planner.epsilon",
        p.epsilon.unwrap_or(match model {
            ModelKind::Paper => 0.01,
            ModelKind::Shortest => 1e-6,
        }),
    )?;
    let stop = match (model, p.stop.as_deref()) {
        (ModelKind::Shortest, None) => StopRule::MaxChange,
        (ModelKind::Paper, None) | (_, Some("span")) => StopRule::Span,
        (_, Some("literal")) => StopRule::Literal,
        (_, Some("max-change")) => StopRule::MaxChange,
        (_, Some(other)) => {
            return Err(cx.err(
                None,
                "planner.stop",
                format!("unknown stopping rule '{other}' (expected \"span\", \"literal\" or \"max-change\")"),
            ))
        }
    };
    let actions = match p.actions.unwrap_or(4) {
        4 => ActionSet::Four,
        8 => ActionSet::Eight,
        n => return Err(cx.err(None, "planner.actions", format!("must be 4 or 8, got {n}"))),
    };
    let slip = cx.in_range("planner.slip", p.slip.unwrap_or(0.1), 0.0, 0.5)?;
    let goal_reward = cx.finite(
        "planner.goal_reward",
        p.goal_reward.unwrap_or(if gamma < 1.0 {
            1000.0 / (1.0 - gamma)
        } else {
            0.0
        }),
    )?;
    let crash_cost = cx.non_negative(
        "planner.crash_cost",
        p.crash_cost.unwrap_or_else(|| default_crash_cost(&grid)),
    )?;
    let sweep = match (model, p.sweep.as_deref()) {
        (ModelKind::Paper, None) | (_, Some("jacobi")) => Sweep::Jacobi,
        (_, Some("gauss-seidel")) => Sweep::GaussSeidel,
        (ModelKind::Shortest, None) | (_, Some("ordered")) => Sweep::Ordered,
        (_, Some(other)) => {
            return Err(cx.err(
                None,
                "planner.sweep",
                format!(
                "unknown sweep '{other}' (expected \"jacobi\", \"gauss-seidel\" or \"ordered\")"
            ),
            ))
        }
    };
    let max_sweeps = p.max_sweeps.unwrap_or(100_000);
    if max_sweeps == 0 {
        return Err(cx.err(None, "planner.max_sweeps", "must be at least 1"));
    }
    let planner = PlannerConfig {
        model,
        gamma,
        epsilon,
        stop,
        actions,
        slip,
        goal_reward,
        crash_cost,
        slip_crash: p.slip_crash.unwrap_or(false),
        sweep,
        max_sweeps,
        inflate: p.inflate.unwrap_or(true),
    };

    // ---- sim
    let s = &raw.sim;
    let noise = match s.noise.as_deref().unwrap_or("gaussian") {
        "none" => NoiseConfig::None,
        "gaussian" => NoiseConfig::Gaussian {
            speed_sigma: cx.non_negative("sim.speed_sigma", s.speed_sigma.unwrap_or(0.1))?,
            heading_sigma_deg: cx
                .non_negative("sim.heading_sigma_deg", s.heading_sigma_deg.unwrap_or(8.0))?,
        },
        "slip" => NoiseConfig::Slip {
            p: cx.in_range(
                "sim.slip_probability",
                s.slip_probability.unwrap_or(0.1),
                0.0,
                0.5,
            )?,
        },
        other => {
            return Err(cx.err(
                None,
                "sim.noise",
                format!("unknown noise '{other}' (expected \"gaussian\", \"slip\" or \"none\")"),
            ))
        }
    };
    let dt = cx.positive("sim.dt", s.dt.unwrap_or(1.0 / 60.0))?;
    if dt > 0.1 {
        return Err(cx.err(
            None,
            "sim.dt",
            format!("a physics step over 0.1 s is unstable, got {dt}"),
        ));
    }
    let control_rate = cx.positive("sim.control_rate", s.control_rate.unwrap_or(10.0))?;
    if 1.0 / control_rate < dt - 1e-12 {
        return Err(cx.err(
            None,
            "sim.control_rate",
            format!(
                "{control_rate} Hz is faster than the physics rate {:.1} Hz",
                1.0 / dt
            ),
        ));
    }
    let time_limit = s.time_limit.unwrap_or(900.0);
    if !(time_limit.is_finite() && time_limit > 0.0) {
        return Err(cx.err(
            None,
            "sim.time_limit",
            format!("must be a positive number of seconds, got {time_limit}"),
        ));
    }

    // ---- robots and goals
    if raw.robots.is_empty() {
        return Err(cx.err(None, "robots", "at least one [[robots]] is needed"));
    }
    if raw.victims.is_empty() {
        return Err(cx.err(None, "victims", "at least one [[victims]] is needed"));
    }
    if raw.exits.is_empty() {
        return Err(cx.err(None, "exits", "at least one [[exits]] is needed"));
    }
    let mut names = HashSet::new();
    for (key, name) in raw
        .robots
        .iter()
        .enumerate()
        .map(|(i, r)| (format!("robots[{i}].name"), &r.name))
        .chain(
            raw.victims
                .iter()
                .enumerate()
                .map(|(i, v)| (format!("victims[{i}].name"), &v.name)),
        )
        .chain(
            raw.exits
                .iter()
                .enumerate()
                .map(|(i, v)| (format!("exits[{i}].name"), &v.name)),
        )
    {
        if name.is_empty() {
            return Err(cx.err(None, key, "must not be empty"));
        }
        if !name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
        {
            return Err(cx.err(
                None,
                key,
                format!(
                    "'{name}': use letters, digits, '_' and '-' only (names become entity paths)"
                ),
            ));
        }
        if !names.insert(name.clone()) {
            return Err(cx.err(None, key, format!("duplicate name '{name}'")));
        }
    }
    let radius_max = {
        let mut m: f64 = 0.0;
        for (i, r) in raw.robots.iter().enumerate() {
            m = m.max(cx.positive(&format!("robots[{i}].radius"), r.radius.unwrap_or(0.8))?);
        }
        m
    };
    let inflated = InflatedMap::new(&grid, radius_max, margin, unknown_is_free);
    let blocked_raw = grid.blocked_mask(unknown_is_free);
    let admissible = if planner.inflate {
        inflated.admissible.clone()
    } else {
        blocked_raw.iter().map(|b| !b).collect()
    };

    let check_point = |key: &str, sp: &toml::Spanned<[f64; 2]>| -> Result<usize, ScenarioError> {
        point_cell(
            &grid,
            &admissible,
            &inflated,
            unknown_is_free,
            *sp.get_ref(),
        )
        .map_err(|m| cx.err(Some(sp.span()), key, m))
    };

    let mut victims = Vec::new();
    let mut victim_cells = Vec::new();
    for (i, v) in raw.victims.iter().enumerate() {
        victim_cells.push(check_point(
            &format!("victims[{i}].position ('{}')", v.name),
            &v.position,
        )?);
        victims.push(GoalSpec {
            name: v.name.clone(),
            position: *v.position.get_ref(),
        });
    }
    let mut exits = Vec::new();
    let mut exit_cells = Vec::new();
    for (i, v) in raw.exits.iter().enumerate() {
        exit_cells.push(check_point(
            &format!("exits[{i}].position ('{}')", v.name),
            &v.position,
        )?);
        exits.push(GoalSpec {
            name: v.name.clone(),
            position: *v.position.get_ref(),
        });
    }

    let mut robots: Vec<RobotSpec> = Vec::new();
    let mut claimed: Vec<Option<String>> = vec![None; victims.len()];
    for (i, r) in raw.robots.iter().enumerate() {
        let key = format!("robots[{i}]");
        let start_cell = check_point(&format!("{key}.start ('{}')", r.name), &r.start)?;
        let radius = r.radius.unwrap_or(0.8);
        let victim = victims
            .iter()
            .position(|v| v.name == r.victim)
            .ok_or_else(|| {
                cx.err(
                    None,
                    format!("{key}.victim"),
                    format!(
                        "'{}' is not a defined victim (victims: {})",
                        r.victim,
                        list(&victims)
                    ),
                )
            })?;
        if let Some(other) = &claimed[victim] {
            return Err(cx.err(
                None,
                format!("{key}.victim"),
                format!(
                    "victim '{}' is already assigned to robot '{other}'",
                    r.victim
                ),
            ));
        }
        claimed[victim] = Some(r.name.clone());
        let reach = bfs(&grid, &admissible, start_cell);
        if reach[victim_cells[victim]] == u32::MAX {
            return Err(cx.err(
                Some(r.start.span()),
                format!("{key}.start ('{}')", r.name),
                format!("victim '{}' at [{}, {}] cannot be reached from the start through admissible cells", r.victim, victims[victim].position[0], victims[victim].position[1]),
            ));
        }
        let from_victim = bfs(&grid, &admissible, victim_cells[victim]);
        let exit = match &r.exit {
            Some(name) => {
                let e = exits.iter().position(|x| &x.name == name).ok_or_else(|| {
                    cx.err(
                        None,
                        format!("{key}.exit"),
                        format!("'{name}' is not a defined exit (exits: {})", list(&exits)),
                    )
                })?;
                if from_victim[exit_cells[e]] == u32::MAX {
                    return Err(cx.err(
                        None,
                        format!("{key}.exit"),
                        format!("exit '{name}' cannot be reached from victim '{}'", r.victim),
                    ));
                }
                e
            }
            None => (0..exits.len())
                .filter(|&e| from_victim[exit_cells[e]] != u32::MAX)
                .min_by_key(|&e| (from_victim[exit_cells[e]], e))
                .ok_or_else(|| {
                    cx.err(
                        None,
                        format!("victims ('{}')", r.victim),
                        "no exit can be reached from this victim through admissible cells",
                    )
                })?,
        };
        let start = *r.start.get_ref();
        for o in &robots {
            let d = ((start[0] - o.start[0]).powi(2) + (start[1] - o.start[1]).powi(2)).sqrt();
            if d < radius + o.radius {
                return Err(cx.err(
                    Some(r.start.span()),
                    format!("{key}.start ('{}')", r.name),
                    format!(
                        "overlaps robot '{}' at start: centres {d:.2} m apart, radii sum {:.2} m",
                        o.name,
                        radius + o.radius
                    ),
                ));
            }
        }
        robots.push(RobotSpec {
            name: r.name.clone(),
            start,
            radius,
            victim,
            exit,
        });
    }

    if let Some(v) = claimed.iter().position(|c| c.is_none()) {
        return Err(cx.err(
            Some(raw.victims[v].position.span()),
            format!("victims[{v}] ('{}')", victims[v].name),
            "no robot is assigned to this victim, so the mission could never succeed",
        ));
    }
    let priority = match &s.priority {
        None => robots.iter().map(|r| r.name.clone()).collect(),
        Some(p) => {
            let mut seen = HashSet::new();
            for n in p {
                if !robots.iter().any(|r| &r.name == n) {
                    return Err(cx.err(None, "sim.priority", format!("'{n}' is not a robot")));
                }
                if !seen.insert(n.clone()) {
                    return Err(cx.err(None, "sim.priority", format!("'{n}' is listed twice")));
                }
            }
            if seen.len() != robots.len() {
                return Err(cx.err(None, "sim.priority", "must list every robot exactly once"));
            }
            p.clone()
        }
    };
    let sim = SimConfig {
        seed: s.seed.unwrap_or(1),
        yield_distance: cx.non_negative("sim.yield_distance", s.yield_distance.unwrap_or(5.0))?,
        time_limit,
        dt,
        control_rate,
        max_speed: cx.positive("sim.max_speed", s.max_speed.unwrap_or(1.0))?,
        noise,
        priority,
        pickup_radius: cx.positive("sim.pickup_radius", s.pickup_radius.unwrap_or(1.0))?,
        exit_radius: cx.positive("sim.exit_radius", s.exit_radius.unwrap_or(1.0))?,
        watchdog: cx.positive("sim.watchdog", s.watchdog.unwrap_or(30.0))?,
        coordination: match s.coordination.as_deref().unwrap_or("planned") {
            "planned" => super::CoordinationMode::Planned,
            "reactive" => super::CoordinationMode::Reactive,
            other => {
                return Err(cx.err(
                    None,
                    "sim.coordination",
                    format!("unknown coordination '{other}' (expected \"planned\" or \"reactive\")"),
                ))
            }
        },
        coord_margin: cx.in_range(
            "sim.coord_margin",
            s.coord_margin.unwrap_or(crate::coord::DEFAULT_MARGIN),
            0.05,
            5.0,
        )?,
        safety: s.safety.unwrap_or(true),
    };

    let name = raw.name.clone().unwrap_or_else(|| match &source {
        Source::File(p) => p
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default(),
        Source::Embedded => "paper".into(),
    });
    Ok(Scenario {
        name,
        source,
        map_file,
        grid,
        unknown_is_free,
        inflated,
        planner,
        sim,
        robots,
        victims,
        exits,
    })
}

fn list(goals: &[GoalSpec]) -> String {
    goals
        .iter()
        .map(|g| g.name.as_str())
        .collect::<Vec<_>>()
        .join(", ")
}

/// 4-connected BFS step counts over admissible cells (`u32::MAX` = unreachable).
pub(crate) fn bfs(grid: &OccupancyGrid, admissible: &[bool], from: usize) -> Vec<u32> {
    let mut d = vec![u32::MAX; grid.len()];
    let mut q = VecDeque::new();
    if !admissible[from] {
        return d;
    }
    d[from] = 0;
    q.push_back(from);
    while let Some(x) = q.pop_front() {
        for y in grid.neighbors4(x) {
            if admissible[y] && d[y] == u32::MAX {
                d[y] = d[x] + 1;
                q.push_back(y);
            }
        }
    }
    d
}

/// The admissible cell centre nearest to `p`, and its distance.
pub(crate) fn nearest_admissible(
    grid: &OccupancyGrid,
    admissible: &[bool],
    p: [f64; 2],
) -> Option<([f64; 2], f64)> {
    let mut best: Option<([f64; 2], f64)> = None;
    for (i, &a) in admissible.iter().enumerate() {
        if !a {
            continue;
        }
        let q = grid.cell_center(grid.cell_of(i));
        let d = ((q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2)).sqrt();
        if best.is_none_or(|(_, bd)| d < bd) {
            best = Some((q, d));
        }
    }
    best
}

/// The flat cell of `p` if a robot's centre may be there, else a message saying why not (off
/// the map, inside a wall, unknown, inside the inflated zone) and where the nearest admissible
/// cell is.
pub(crate) fn point_cell(
    grid: &OccupancyGrid,
    admissible: &[bool],
    inflated: &InflatedMap,
    unknown_is_free: bool,
    p: [f64; 2],
) -> Result<usize, String> {
    if !(p[0].is_finite() && p[1].is_finite()) {
        return Err(format!("[{}, {}] is not a finite point", p[0], p[1]));
    }
    let c = grid.world_to_cell(p).map_err(|e| e.to_string())?;
    let i = grid.index(c);
    if admissible[i] {
        return Ok(i);
    }
    let why = match grid.cells()[i] {
        Cell::Occupied => "is inside a wall".to_string(),
        Cell::Unknown if !unknown_is_free => {
            "is in an unknown cell (treated as blocked; set map.unknown_is_free = true to allow)"
                .to_string()
        }
        _ => format!(
            "is inside the inflated zone: clearance {:.2} m < radius {:.2} m + margin {:.2} m",
            inflated.clearance.clearance(i),
            inflated.radius,
            inflated.margin
        ),
    };
    let hint = nearest_admissible(grid, admissible, p)
        .map(|(q, d)| {
            format!(
                "; the nearest admissible cell centre is [{:.2}, {:.2}], {d:.2} m away",
                q[0], q[1]
            )
        })
        .unwrap_or_else(|| "; the map has no admissible cell".into());
    Err(format!("[{}, {}] {why}{hint}", p[0], p[1]))
}
