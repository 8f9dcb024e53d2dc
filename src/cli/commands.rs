//! The commands behind the subcommands.

use std::process::ExitCode;

use anyhow::{bail, Context};

use rescue_sim::map::formats::DEFAULT_MAX_CELLS;
use rescue_sim::map::{load_map, InflatedMap, LoadOptions};
use rescue_sim::mdp::ActionSet;
use rescue_sim::plans::{plan_goal, summarize, PlanSummary, Plans};
use rescue_sim::scenario::defaults::{self, SPEED_RANGE};
use rescue_sim::scenario::{BareMap, ModelKind, NoiseConfig, Scenario};
use rescue_sim::sim::{Mission, MissionOptions, MissionReport, Names, Prepared, Start, TableStyle};
use rescue_sim::viz::Recorder;

use super::input::{load_scenario, plans_for, spinner};
use super::{CheckArgs, DemoArgs, MapInfoArgs, ModelArg, NoiseArg, PlanArgs, RunArgs};

fn noise_of(scn: &Scenario, arg: Option<NoiseArg>) -> Option<NoiseConfig> {
    let base = scn.sim.noise;
    arg.map(|a| match a {
        NoiseArg::None => NoiseConfig::None,
        NoiseArg::Gaussian => match base {
            g @ NoiseConfig::Gaussian { .. } => g,
            _ => NoiseConfig::GAUSSIAN,
        },
        NoiseArg::Slip => match base {
            s @ NoiseConfig::Slip { .. } => s,
            _ => NoiseConfig::SLIP,
        },
    })
}

pub fn run(a: RunArgs) -> anyhow::Result<ExitCode> {
    // Ctrl-C ends the mission early as a failure, so the recording is still finished (and one
    // during planning ends it at its start).
    let cancel = super::interrupt::flag(if a.web.web {
        "the mission ends now (its report follows), or after it the server stops"
    } else {
        "the mission ends now, its report follows"
    });
    if let Err(e) = defaults::check_time_limit(a.time_limit) {
        bail!("--time-limit {}", e.0);
    }
    if let Some(x) = a.speed {
        let (lo, hi) = SPEED_RANGE;
        if !(x.is_finite() && (lo..=hi).contains(&x)) {
            bail!("--speed must be in [{lo}, {hi}] simulated seconds per second, got {x}");
        }
    }
    a.web.check()?;
    if a.web.web && (a.viewer.spawn || a.viewer.connect.is_some()) {
        bail!("give --web or one of --spawn and --connect, not both (--web combines with --save)");
    }
    let scn = load_scenario(a.scenario.as_deref(), &a.set, a.budget)?;
    let plans = plans_for(&scn, a.plans.as_deref())?;
    let live_viewer = a.viewer.spawn || a.viewer.connect.is_some() || a.web.web;
    let opts = MissionOptions {
        seed: a.seed,
        noise: noise_of(&scn, a.noise),
        time_limit: a.time_limit,
        speed: a.speed.or(live_viewer.then_some(1.0)),
        cancel: Some(cancel.clone()),
        prepared: None,
        external: Vec::new(),
    };
    let (stream, web) = open_stream(&a)?;
    // The web viewer reads the stream from Rerun's gRPC server, which lives as long as the
    // stream: keep it past the mission, until Ctrl-C.
    let keep = web.as_ref().and(stream.clone());
    let report = {
        let mut sink = super::viewer::sink(stream);
        let report = if a.events {
            let mut printer = EventPrinter {
                inner: sink.recorder(),
                names: Names::of(&scn),
            };
            Mission::new(&scn, &plans, opts.clone()).run(&mut printer)
        } else {
            Mission::new(&scn, &plans, opts.clone()).run(sink.recorder())
        };
        sink.close()?;
        report
    };
    let json = serde_json::to_string_pretty(&report)?;
    if let Some(path) = &a.report {
        std::fs::write(path, &json)
            .with_context(|| format!("{}: cannot write the report", path.display()))?;
    }
    if a.json {
        println!("{json}");
    } else {
        print_mission(&report, opts.noise.unwrap_or(scn.sim.noise));
    }
    let interrupted = super::interrupt::is_set(&cancel);
    if let Some(server) = web {
        if !interrupted {
            eprintln!(
                "the mission is over; still serving it at {} (Ctrl-C stops)",
                server.url()
            );
            super::interrupt::wait(&cancel);
        }
        drop(keep);
        drop(server);
    }
    if let (Some(p), false) = (&a.viewer.save, a.json) {
        println!(
            "recording saved to {} (open it with: rerun {}, or rescue-sim view {} --web)",
            p.display(),
            p.display(),
            p.display()
        );
    }
    Ok(if interrupted {
        super::interrupt::exit_code()
    } else if report.success {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}

/// The web server of `run --web`, when there is one.
#[cfg(feature = "web")]
type LiveServer = rescue_sim::app::web::WebServer;
/// No web server in a build without the feature (`--web` is refused before).
#[cfg(not(feature = "web"))]
type LiveServer = NoServer;

/// Stands for the web server in a build without it.
#[cfg(not(feature = "web"))]
pub struct NoServer;

#[cfg(not(feature = "web"))]
impl NoServer {
    fn url(&self) -> String {
        String::new()
    }
}

/// The recording stream of `run`: `--web`'s live stream (with `--save` beside it), or the
/// sink of --spawn, --connect or --save, or none.
fn open_stream(
    a: &RunArgs,
) -> anyhow::Result<(Option<rerun::RecordingStream>, Option<LiveServer>)> {
    #[cfg(feature = "web")]
    if a.web.web {
        let (stream, server) = super::web::live(&a.web, &a.live, a.viewer.save.as_deref())?;
        eprintln!(
            "streaming to the Rerun web viewer: open {} (the mission runs at speed {})",
            server.url(),
            a.speed.unwrap_or(1.0)
        );
        return Ok((Some(stream), Some(server)));
    }
    Ok((a.viewer.open()?, None))
}

/// `rescue-sim view`: a recording in the native viewer, or (with --web) a recording or a
/// study's folder in the browser.
pub fn view(a: super::ViewArgs) -> anyhow::Result<ExitCode> {
    a.web.check()?;
    let show = if a.path.is_dir() {
        super::study::check_study_folder(&a.path)?;
        super::web::Show::Folder(a.path.clone())
    } else {
        rescue_sim::app::recording::check_recording(&a.path)?;
        super::web::Show::Recording(a.path.clone())
    };
    if a.web.web {
        super::web::serve(show, &a.web)?;
        return Ok(ExitCode::SUCCESS);
    }
    match show {
        super::web::Show::Folder(dir) => bail!(
            "{}: a study folder opens in the browser: rescue-sim view {} --web",
            dir.display(),
            dir.display()
        ),
        super::web::Show::Recording(file) => {
            if super::viewer::which("rerun").is_none() {
                bail!("the native Rerun viewer is not on PATH (pip install rerun-sdk==0.36.3); or open it in the browser: rescue-sim view {} --web", file.display());
            }
            let status = std::process::Command::new("rerun")
                .arg(&file)
                .status()
                .context("could not start the Rerun viewer")?;
            Ok(if status.success() {
                ExitCode::SUCCESS
            } else {
                ExitCode::from(1)
            })
        }
    }
}

/// Prints each event, then hands everything on.
struct EventPrinter<'a> {
    inner: &'a mut dyn Recorder,
    /// Robot, victim and exit names, with the victims found so far.
    names: Names,
}

impl Recorder for EventPrinter<'_> {
    fn scene(&mut self, s: &rescue_sim::viz::Scene<'_>) {
        self.inner.scene(s)
    }
    fn frame(&mut self, f: &rescue_sim::sim::Frame) {
        self.inner.frame(f)
    }
    fn event(&mut self, e: &rescue_sim::sim::Event) {
        self.names.note(e);
        eprintln!("{}", e.log_line(&self.names));
        self.inner.event(e)
    }
    fn plan(&mut self, c: &rescue_sim::coord::Coordination) {
        self.inner.plan(c)
    }
    fn map_changed(&mut self, change: &rescue_sim::sim::recorder::MapChange<'_>) {
        self.inner.map_changed(change)
    }
    fn scan(&mut self, scan: &rescue_sim::sensing::Scan) {
        self.inner.scan(scan)
    }
    fn belief(&mut self, belief: &rescue_sim::sensing::BeliefMap, time: f64) {
        self.inner.belief(belief, time)
    }
    fn finish(&mut self, r: &MissionReport) {
        self.inner.finish(r)
    }
}

fn print_mission(r: &MissionReport, noise: NoiseConfig) {
    let rtf = if r.wall_time_s > 0.0 {
        r.sim_time_s / r.wall_time_s
    } else {
        f64::INFINITY
    };
    println!(
        "rescue-sim: noise {}, {:.2} s wall ({rtf:.0}x real time)",
        noise.name(),
        r.wall_time_s
    );
    for line in r.summary(TableStyle::Aligned).lines() {
        println!("  {line}");
    }
}

pub fn check(a: CheckArgs) -> anyhow::Result<ExitCode> {
    let scn = load_scenario(a.scenario.as_deref(), &a.set, a.budget)?;
    let g = &scn.grid;
    let n = g.counts();
    println!("scenario '{}' ({}) is valid", scn.name, scn.source);
    println!(
        "  map: {}, {} x {} cells at {} m ({:.1} x {:.1} m, origin [{}, {}]); free {}, occupied {}, unknown {}",
        scn.map_file.display(),
        g.width(),
        g.height(),
        g.resolution(),
        g.width() as f64 * g.resolution(),
        g.height() as f64 * g.resolution(),
        g.origin()[0],
        g.origin()[1],
        n.free,
        n.occupied,
        n.unknown
    );
    println!(
        "  inflated by radius {} m + margin {} m: {} admissible cells",
        scn.inflated.radius,
        scn.inflated.margin,
        scn.inflated.admissible_count()
    );
    for r in &scn.robots {
        println!(
            "  robot {} (radius {} m, capacity {}) at [{}, {}]",
            r.name, r.radius, r.capacity, r.start[0], r.start[1],
        );
    }
    for v in &scn.victims {
        println!(
            "  victim {} at [{}, {}], priority {}",
            v.name, v.position[0], v.position[1], v.priority
        );
    }
    for e in &scn.exits {
        println!(
            "  exit {} at [{}, {}]",
            e.name, e.position[0], e.position[1]
        );
    }
    let p = &scn.planner;
    println!(
        "  planner: {} model, gamma {}, epsilon {} ({:?} rule), {} actions, slip {}",
        match p.model {
            ModelKind::Paper => "paper",
            ModelKind::Shortest => "shortest",
        },
        p.gamma,
        p.epsilon,
        p.stop,
        p.actions.len(),
        p.slip
    );
    println!(
        "  sim: seed {}, noise {}, yield distance {} m, time limit {} s, dt {:.4} s, control {} Hz",
        scn.sim.seed,
        scn.sim.noise.name(),
        scn.sim.yield_distance,
        scn.sim.time_limit,
        scn.sim.dt,
        scn.sim.control_rate
    );
    println!(
        "  coordination: {}, collision monitor {}",
        scn.sim.coordination.name(),
        if scn.sim.safety { "on" } else { "off" }
    );
    println!(
        "  tasks: {} assignment, objective {}",
        scn.tasks.assignment.name(),
        scn.tasks.objective.name()
    );
    for e in &scn.events {
        println!("  event at {} s: {}", e.time, describe_event(&scn, &e.kind));
    }
    let plans = plans_for(&scn, a.plans.as_deref())?;
    // What `run` does at time 0, from the code the mission starts from.
    let prep = Prepared::new(&scn, &plans);
    print_first_trips(&scn, &prep);
    match prep.start() {
        Start::Reactive => {
            println!("  at time 0 the robots set off under the reactive rule (no joint plan)");
            Ok(ExitCode::SUCCESS)
        }
        Start::Planned {
            coordination: c, ..
        } => {
            let method = match c.attempt {
                Some(a) => format!(
                    "{}, attempt {} of {}",
                    c.plan.method,
                    a + 1,
                    rescue_sim::coord::LACAM_ATTEMPTS.len()
                ),
                None => format!("{}: every LaCAM attempt ran out of budget", c.plan.method),
            };
            println!(
                "  joint plan ({method}): {} robots, makespan {} steps of {:.2} m, {} joint configurations searched",
                c.plan.routes.len(),
                c.plan.makespan,
                c.graph.cell,
                c.plan.nodes
            );
            println!(
                "  coordination graph (sim.coord_graph = \"{}\"): {}",
                scn.sim.coord_graph.name(),
                graph_choice(c)
            );
            let f = &c.plan.refined;
            if f.iterations > 0 {
                println!(
                    "  refined (sim.coord_refine): makespan {} -> {} steps, sum of exits {} -> {}, {} of {} neighbourhoods kept, work {}",
                    f.makespan.0, f.makespan.1, f.sum_of_times.0, f.sum_of_times.1, f.improved, f.iterations, f.work
                );
            }
            Ok(ExitCode::SUCCESS)
        }
        Start::Fails(why) => {
            println!("  a mission fails at time 0: {why}");
            eprintln!(
                "{}: a mission fails at time 0 (exit code 1): {why}",
                scn.source
            );
            Ok(ExitCode::from(1))
        }
    }
}

/// Which graph the joint plan stands on, and why (`sim.coord_graph = "auto"` chooses).
fn graph_choice(c: &rescue_sim::coord::Coordination) -> String {
    use rescue_sim::coord::GraphChoice;
    let graph = if c.on_lanes { "lanes" } else { "cell centres" };
    match c.choice {
        GraphChoice::Asked => graph.to_string(),
        GraphChoice::NearBound => format!(
            "{graph} (the plan is within {:.1}x of its bound; lanes not tried)",
            rescue_sim::coord::AUTO_LANES_ABOVE.0 as f64
                / rescue_sim::coord::AUTO_LANES_ABOVE.1 as f64
        ),
        GraphChoice::LanesFailed => format!("{graph} (no joint plan found on lanes)"),
        GraphChoice::Compared { centres, lanes } => {
            format!("{graph} (plan steps: {centres} on the cell centres, {lanes} on lanes)")
        }
        GraphChoice::CentresInfeasible => format!("{graph} (no joint plan on the cell centres)"),
    }
}

/// Each robot's first trip, as the mission starts it.
fn print_first_trips(scn: &Scenario, prep: &Prepared) {
    if prep.everyone_out_first() {
        println!("  the first trips admit no joint plan: every robot goes out first by its best exit, and the rounds after the exits send robots back in");
    }
    for (r, t) in scn.robots.iter().zip(prep.trips()) {
        match t {
            Some(t) => println!(
                "  first trip of {}: {} -> exit {}",
                r.name,
                t.victims
                    .iter()
                    .map(|&v| scn.victims[v].name.as_str())
                    .collect::<Vec<_>>()
                    .join(", "),
                scn.exits[t.exit].name
            ),
            None => println!(
                "  first trip of {}: none (it leaves by the nearest exit)",
                r.name
            ),
        }
    }
}

#[derive(serde::Serialize)]
struct MapInfo {
    file: String,
    width: usize,
    height: usize,
    resolution: f64,
    free: usize,
    occupied: usize,
    unknown: usize,
    admissible: Option<usize>,
}

pub fn map_info(a: MapInfoArgs) -> anyhow::Result<ExitCode> {
    let grid = load_map(
        &a.file,
        &LoadOptions {
            resolution: a.resolution,
            origin: [0.0, 0.0],
            max_cells: a.budget.max_cells.unwrap_or(DEFAULT_MAX_CELLS),
        },
    )?;
    let admissible = match a.inflate {
        Some(r) => {
            if !(r.is_finite() && r > 0.0) {
                bail!("--inflate must be a positive radius in metres, got {r}");
            }
            if !(a.margin.is_finite() && a.margin >= 0.0) {
                bail!("--margin must be a finite number >= 0, got {}", a.margin);
            }
            Some(InflatedMap::new(&grid, r, a.margin, a.unknown_free).admissible_count())
        }
        None => None,
    };
    let n = grid.counts();
    let info = MapInfo {
        file: a.file.display().to_string(),
        width: grid.width(),
        height: grid.height(),
        resolution: grid.resolution(),
        free: n.free,
        occupied: n.occupied,
        unknown: n.unknown,
        admissible,
    };
    if a.json {
        println!("{}", serde_json::to_string_pretty(&info)?);
    } else {
        println!(
            "{}: {} x {} cells, {} m per cell",
            info.file, info.width, info.height, info.resolution
        );
        println!(
            "  free {}, occupied {}, unknown {}",
            info.free, info.occupied, info.unknown
        );
        if let (Some(k), Some(r)) = (admissible, a.inflate) {
            println!("  admissible for radius {r} m + margin {} m: {k}", a.margin);
        }
    }
    Ok(ExitCode::SUCCESS)
}

pub fn plan(a: PlanArgs) -> anyhow::Result<ExitCode> {
    let scn = match &a.map {
        Some(map) => {
            let goal = a.goal_at.context("--map needs --goal-at X,Y")?;
            Scenario::bare_map_with(
                map,
                &[("goal".to_string(), goal)],
                &BareMap {
                    resolution: a.resolution,
                    radius: a.radius,
                    max_cells: a.budget.max_cells.unwrap_or(DEFAULT_MAX_CELLS),
                    inflate: !a.no_inflate,
                    ..BareMap::default()
                },
            )?
        }
        None => load_scenario(a.scenario.as_deref(), &a.set, a.budget)?,
    };
    if a.map.is_some() && !a.set.sets.is_empty() {
        bail!("--set applies to a scenario, not to --map");
    }
    let mut cfg = scn.planner.clone();
    if let Some(m) = a.model {
        let kind = match m {
            ModelArg::Paper => ModelKind::Paper,
            ModelArg::Shortest => ModelKind::Shortest,
        };
        if kind != cfg.model {
            cfg = cfg.with_model(kind);
        }
    }
    if let Some(n) = a.actions {
        cfg.actions = match n {
            4 => ActionSet::Four,
            8 => ActionSet::Eight,
            _ => bail!("--actions must be 4 or 8, got {n}"),
        };
    }
    if let Some(s) = a.slip {
        if !(s.is_finite() && (0.0..=0.5).contains(&s)) {
            bail!("--slip must be in [0, 0.5], got {s}");
        }
        cfg.slip = s;
    }
    if let Some(e) = a.epsilon {
        if !(e.is_finite() && e > 0.0) {
            bail!("--epsilon must be a positive number, got {e}");
        }
        cfg.epsilon = e;
    }
    if let Some(g) = a.gamma {
        if !(g.is_finite() && g > 0.0 && g <= 1.0) {
            bail!("--gamma must be in (0, 1], got {g}");
        }
        cfg.gamma = g;
        if cfg.model == ModelKind::Paper && g < 1.0 {
            cfg.goal_reward = defaults::goal_reward(g);
        }
    }
    if let Some(c) = a.crash_cost {
        if !(c.is_finite() && c >= 0.0) {
            bail!("--crash-cost must be a finite number >= 0, got {c}");
        }
        cfg.crash_cost = c;
    }
    if a.no_inflate {
        cfg.inflate = false;
    }
    // Starts and goals are checked against the map that is planned on: the raw one with
    // --no-inflate.
    let mut scn = scn;
    scn.planner = cfg.clone();
    let scn = scn;
    let goals: Vec<(String, [f64; 2])> = match &a.goal {
        Some(name) => {
            let g = scn.goals().find(|g| &g.name == name).with_context(|| {
                format!(
                    "{}: unknown goal '{name}' (goals: {})",
                    scn.source,
                    scn.goals()
                        .map(|g| g.name.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                )
            })?;
            vec![(g.name.clone(), g.position)]
        }
        None => scn.goals().map(|g| (g.name.clone(), g.position)).collect(),
    };
    for (k, p) in a.from.iter().enumerate() {
        if let Err(m) = scn.admissible_cell(*p) {
            bail!("--from #{} {m}", k + 1);
        }
    }
    let mut summaries: Vec<PlanSummary> = Vec::new();
    let mut plans = Vec::new();
    for (name, pos) in &goals {
        let pb = spinner(&format!("goal {name}"));
        let plan = plan_goal(&scn, &cfg, name, *pos, |sweep, res| {
            if sweep % 5 == 0 {
                pb.set_message(format!("goal {name}: sweep {sweep}, residual {res:.3e}"));
                pb.tick();
            }
        })?;
        pb.finish_and_clear();
        let mut starts: Vec<(String, [f64; 2])> = Vec::new();
        for r in &scn.robots {
            if r.victim
                .and_then(|v| scn.victims.get(v))
                .is_none_or(|v| &v.name == name)
                || scn.exits.iter().any(|e| &e.name == name)
            {
                starts.push((r.name.clone(), r.start));
            }
        }
        if scn.exits.iter().any(|e| &e.name == name) {
            for v in &scn.victims {
                starts.push((v.name.clone(), v.position));
            }
        }
        for (k, p) in a.from.iter().enumerate() {
            starts.push((format!("from-{}", k + 1), *p));
        }
        summaries.push(summarize(&scn.grid, &plan, &starts));
        plans.push(std::sync::Arc::new(plan));
    }
    if let Some(path) = &a.save_plans {
        let mut victims = plans;
        let exits = victims.split_off(scn.victims.len());
        let all = Plans { victims, exits };
        all.save(&scn, path)?;
        eprintln!("wrote {} ({} goals)", path.display(), goals.len());
        plans = all.victims.into_iter().chain(all.exits).collect();
    }
    if let Some(dir) = &a.png {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("{}: cannot create the folder", dir.display()))?;
        for plan in &plans {
            let path = dir.join(format!("value_{}.png", plan.name));
            rescue_sim::viz::plots::value_figure(
                &scn,
                plan,
                &format!(
                    "Value function and policy: goal {} ({} model)",
                    plan.name,
                    plan.mdp.model().name()
                ),
                &[],
            )
            .render_png(&path)?;
            eprintln!("wrote {}", path.display());
        }
    }
    if let Some(rec) = a.viewer.open()? {
        super::viewer::log_plans(&rec, &scn, plans)?;
    }
    if a.json {
        println!("{}", serde_json::to_string_pretty(&summaries)?);
    } else {
        for s in &summaries {
            print_plan(s);
        }
    }
    // Exit 1 (as a failed mission does) when the plan falls short: a start that does not reach
    // its goal, or a goal whose policy does not bring every connected cell to it.
    let short: Vec<String> = summaries
        .iter()
        .flat_map(|s| {
            let starts = s
                .starts
                .iter()
                .filter(|st| !st.reached)
                .map(move |st| format!("goal {}: start {} is not reached", s.goal, st.name));
            let cover = (s.coverage < 1.0)
                .then(|| format!("goal {}: coverage {:.4} < 1", s.goal, s.coverage));
            starts.chain(cover)
        })
        .collect();
    if short.is_empty() {
        Ok(ExitCode::SUCCESS)
    } else {
        eprintln!("plan falls short (exit code 1): {}", short.join("; "));
        Ok(ExitCode::from(1))
    }
}

fn print_plan(s: &PlanSummary) {
    println!(
        "goal {}: {} model, {} states, {} sweeps in {:.3} s",
        s.goal, s.model, s.states, s.sweeps, s.solve_seconds
    );
    println!(
        "  coverage {:.4} of {} connected admissible cells; path ratio mean {:.4}, max {:.4}",
        s.coverage, s.connected_cells, s.mean_path_ratio, s.max_path_ratio
    );
    for t in s.traps.iter().take(5) {
        println!(
            "  stuck: {} cells end in a {} at cell ({}, {})",
            t.cells, t.kind, t.cell.0, t.cell.1
        );
    }
    for st in &s.starts {
        if st.reached {
            println!(
                "  from {} [{}, {}]: reached in {} moves, {:.1} m (shortest {:.1} m), success probability {:.4}",
                st.name,
                st.position[0],
                st.position[1],
                st.steps.unwrap_or(0),
                st.path_length_m.unwrap_or(f64::NAN),
                st.shortest_m.unwrap_or(f64::NAN),
                st.success_probability
            );
        } else {
            println!(
                "  from {} [{}, {}]: NOT reached ({}), success probability {:.4}",
                st.name,
                st.position[0],
                st.position[1],
                st.stuck.as_deref().unwrap_or("?"),
                st.success_probability
            );
        }
    }
}

pub fn demo(a: DemoArgs) -> anyhow::Result<ExitCode> {
    a.web.check()?;
    super::demo::paper_demo(&a.out, a.seed, a.time_limit, a.quick)?;
    if a.web.web {
        let rrd = a.out.join("paper.rrd");
        super::web::serve(super::web::Show::Recording(rrd), &a.web)?;
    }
    Ok(ExitCode::SUCCESS)
}

/// One line for a scenario event.
fn describe_event(
    scn: &rescue_sim::scenario::Scenario,
    e: &rescue_sim::scenario::EventSpec,
) -> String {
    use rescue_sim::scenario::EventSpec;
    match e {
        EventSpec::Collapse { cells } => format!("collapse of {} cells", cells.len()),
        EventSpec::Clear { cells } => format!("clear of {} cells", cells.len()),
        EventSpec::Victim {
            victim,
            report_delay,
        } => format!(
            "victim {} found at [{}, {}] (priority {}), reported after {report_delay} s",
            victim.name, victim.position[0], victim.position[1], victim.priority
        ),
        EventSpec::RobotFailure { robot } => format!("robot {} fails", scn.robots[*robot].name),
    }
}
