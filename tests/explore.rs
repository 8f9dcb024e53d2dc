//! Rescue in a building the team does not know (`[knowledge]`, `docs/exploration.md`):
//! generated families explored from nothing and from a damaged floor plan, determinism, each
//! failure outcome on a floor made for it, a victim behind a wall, the schema's errors, and
//! LaCAM's parking goal.

mod common;

use rescue_sim::coord::{CoordConfig, Coordination, GoalInput, RobotInput};
use rescue_sim::generate::auto::{auto_scenario_toml, AutoLayout};
use rescue_sim::generate::family::{generate, generate_exploring, Explore, Family};
use rescue_sim::map::{Cell, OccupancyGrid};
use rescue_sim::plans::Plans;
use rescue_sim::scenario::{ExploreStrategy, Scenario};
use rescue_sim::sim::{Mission, MissionOptions, MissionReport, NoopRecorder};

fn run(scn: &Scenario) -> MissionReport {
    let plans = Plans::solve(scn).expect("plans");
    Mission::new(scn, &plans, MissionOptions::default()).run(&mut NoopRecorder)
}

/// A generated family's exploring scenario, with `extra` keys of `[knowledge]`.
fn family(kind: Family, seed: u64, robots: usize, explore: Explore, extra: &str) -> Scenario {
    let mut g = generate_exploring(kind, seed, robots, explore).expect("a family scenario");
    g.toml = format!("{}{extra}\n", g.toml);
    g.scenario().unwrap_or_else(|e| panic!("{}: {e}", g.name))
}

/// A scenario on an ASCII floor (`#` wall, `.` free; top row first) with the TOML `body`.
fn floor(name: &str, rows: &[&str], body: &str) -> Scenario {
    let toml = format!("name = \"{name}\"\n[map]\nfile = \"{name}.txt\"\n{body}");
    Scenario::from_texts(name, &toml, &format!("{name}.txt"), &rows.join("\n"))
        .unwrap_or_else(|e| panic!("{name}: {e}"))
}

fn assert_clean(r: &MissionReport, what: &str) {
    assert_eq!(r.robot_contacts, 0, "{what}: {r:?}");
    assert!(!r.deadlock, "{what}: {:?}", r.failure);
    assert!(
        r.robots.iter().all(|x| x.wall_contacts == 0),
        "{what}: wall contacts"
    );
}

/// Families explored from nothing: every victim found and out, no contact, and the search
/// recorded in the report (found times, finders, explored share).
#[test]
fn families_explored_from_nothing_rescue_every_victim_without_contact() {
    let mut ok = 0;
    for (kind, seed, n) in [
        (Family::Rooms, 3, 1),
        (Family::Rooms, 4, 2),
        (Family::Rooms, 5, 4),
        (Family::Corridor, 3, 2),
        (Family::Corridor, 4, 4),
        (Family::Warehouse, 3, 4),
        (Family::Crowd, 3, 4),
    ] {
        for strategy in ["coordinated", "nearest"] {
            let scn = family(
                kind,
                seed,
                n,
                Explore::Unknown,
                &format!("strategy = \"{strategy}\""),
            );
            let what = format!("{} {strategy}", scn.name);
            let r = run(&scn);
            assert_clean(&r, &what);
            assert!(r.success, "{what}: {:?}", r.failure);
            ok += 1;
            assert_eq!(r.victims.len(), n, "{what}");
            for v in &r.victims {
                let at = v.found_at_s.expect("found");
                assert!(v.found_by.is_some(), "{what}: {v:?}");
                assert!(v.rescue_time_s.unwrap() > at, "{what}: {v:?}");
            }
            let all = r.all_found_s.expect("all found");
            assert!(r.makespan_s.unwrap() > all);
            let explored = r.explored.as_ref().expect("explored");
            assert!(
                explored.windows(2).all(|w| w[1] >= w[0]),
                "{what}: explored never drops"
            );
        }
    }
    assert_eq!(ok, 14);
}

/// The same scenario and seed give the same mission, bit for bit (but for the wall time).
#[test]
fn an_exploring_mission_is_deterministic() {
    let scn = family(Family::Rooms, 5, 4, Explore::Unknown, "");
    let mut a = run(&scn);
    let mut b = run(&scn);
    a.wall_time_s = 0.0;
    b.wall_time_s = 0.0;
    assert_eq!(
        serde_json::to_string(&a).unwrap(),
        serde_json::to_string(&b).unwrap()
    );
}

/// `comm = "range"`: every robot keeps its own map. Within range of every other robot (a range
/// wider than the floor) each robot's map knows, right after a sync, exactly the cells the
/// team's belief knows; with a range no two discs can come within (1 m: two 0.8 m discs'
/// centres are 1.6 m apart at least) no map is ever merged, so a robot's map knows only what
/// its own scans saw, and some robot's misses cells the team knows. Both missions end clean.
#[test]
fn with_range_comm_robots_merge_maps_only_in_range() {
    for (range, merges) in [(1.0e5, true), (1.0, false)] {
        let scn = family(
            Family::Rooms,
            5,
            4,
            Explore::Unknown,
            &format!("comm = \"range\"\ncomm_range_m = {range}"),
        );
        let plans = Plans::solve(&scn).expect("plans");
        let mut m = Mission::new(&scn, &plans, MissionOptions::default());
        let mut rec = NoopRecorder;
        m.start(&mut rec);
        while m.time() < 20.05 && m.tick(&mut rec).is_none() {}
        let team = m.belief().expect("a team belief");
        let n = scn.grid.len();
        let team_known = (0..n).filter(|&i| team.is_known(i)).count();
        let mut missing = 0;
        for k in 0..scn.robots.len() {
            if !m.robot_now(k).inside {
                continue;
            }
            let own = m.robot_map(k).expect("a map a robot");
            for i in 0..n {
                assert!(
                    !own.is_known(i) || team.is_known(i),
                    "range {range}: robot {k} knows cell {i} the team does not"
                );
            }
            let known = (0..n).filter(|&i| own.is_known(i)).count();
            if merges {
                assert_eq!(known, team_known, "range {range}: robot {k}");
            }
            missing = missing.max(team_known - known);
        }
        if !merges {
            assert!(
                missing > 50,
                "range {range}: every map knows all but {missing} cells"
            );
        }
        while m.tick(&mut rec).is_none() {}
        let r = m.finish(&mut rec);
        let what = format!("range {range}");
        assert_clean(&r, &what);
        assert!(r.success, "{what}: {:?}", r.failure);
    }
    // With one team map there is no map a robot.
    let shared = family(Family::Rooms, 5, 4, Explore::Unknown, "");
    let plans = Plans::solve(&shared).expect("plans");
    let m = Mission::new(&shared, &plans, MissionOptions::default());
    assert!(m.robot_map(0).is_none());
}

/// Families with maps merged only in range: every victim out, no contact, and the same run
/// twice gives the same report.
#[test]
fn families_with_range_comm_succeed_and_reproduce() {
    for (kind, seed, n) in [
        (Family::Rooms, 6, 4),
        (Family::Warehouse, 4, 4),
        (Family::Corridor, 5, 2),
    ] {
        for strategy in ["coordinated", "nearest"] {
            let scn = family(
                kind,
                seed,
                n,
                Explore::Unknown,
                &format!("strategy = \"{strategy}\"\ncomm = \"range\"\ncomm_range_m = 8.0"),
            );
            let what = format!("{} {strategy} range 8", scn.name);
            let mut a = run(&scn);
            assert_clean(&a, &what);
            assert!(a.success, "{what}: {:?}", a.failure);
            // Regression: robots waiting where they stood called a round at every sync, and on
            // the warehouse floor (seed 4) a robot crossing an aisle of parked robots was
            // re-planned each second and turned back and forth (119 rounds in 280 s).
            let rounds = a.rounds.expect("planned rounds") as f64;
            assert!(
                rounds * 3.0 <= a.sim_time_s,
                "{what}: {rounds} rounds in {:.0} s",
                a.sim_time_s
            );
            if strategy == "coordinated" {
                let mut b = run(&scn);
                a.wall_time_s = 0.0;
                b.wall_time_s = 0.0;
                assert_eq!(
                    serde_json::to_string(&a).unwrap(),
                    serde_json::to_string(&b).unwrap(),
                    "{what}"
                );
            }
        }
    }
}

/// `prior = "map"`: the building is known, the victims are not, and are found.
#[test]
fn a_known_building_with_unknown_victims_is_searched_too() {
    let known = run(&family(Family::Rooms, 4, 2, Explore::Map, ""));
    assert_clean(&known, "map");
    assert!(known.success, "{:?}", known.failure);
    assert!(known.all_found_s.unwrap() > 0.0);
}

/// A damaged floor plan: the truth has rubble the plan misses, the plan shows a wall that has
/// fallen. The team plans on the plan, meets the rubble with its lidar and goes round it.
#[test]
fn a_damaged_prior_is_corrected_by_sensing() {
    let truth = [
        "##############################",
        "#............................#",
        "#............................#",
        "#.......####.................#",
        "#.......####.......###########",
        "#.......####.......#.........#",
        "#............................#",
        "#............................#",
        "#............................#",
        "#............................#",
        "##############################",
    ];
    // Before the damage: no rubble block, and the east room's west wall (x = 19) whole, which
    // has fallen since below y = 5.
    let mut prior: Vec<String> = truth.iter().map(|r| r.to_string()).collect();
    for row in prior.iter_mut().take(6).skip(3) {
        row.replace_range(8..12, "....");
    }
    for row in prior.iter_mut().take(10).skip(6) {
        row.replace_range(19..20, "#");
    }
    let dir = common::tempdir().unwrap();
    std::fs::write(dir.path().join("t.txt"), truth.join("\n")).unwrap();
    std::fs::write(dir.path().join("t.prior.txt"), prior.join("\n")).unwrap();
    let toml = r#"
name = "damaged"
[map]
file = "t.txt"
[planner]
model = "shortest"
[sim]
time_limit = 900.0
[[robots]]
name = "r1"
start = [4.5, 2.5]
[[victims]]
name = "v1"
position = [25.5, 3.5]
[[exits]]
name = "e"
position = [2.5, 5.5]
[knowledge]
prior = "t.prior.txt"
"#;
    let path = dir.path().join("t.toml");
    std::fs::write(&path, toml).unwrap();
    let scn = Scenario::load(&path).expect("valid");
    let k = scn.knowledge.as_ref().unwrap();
    // What the team knows at the start: the fallen wall still stands (out of the look's
    // range); the truth is open there, and has a rubble block the plan misses.
    let at = |g: &OccupancyGrid, p: [f64; 2]| g.get(g.world_to_cell(p).unwrap());
    assert_eq!(at(&scn.grid, [19.5, 3.5]), Cell::Occupied);
    assert_eq!(at(&k.truth, [19.5, 3.5]), Cell::Free);
    assert_eq!(at(&k.truth, [10.5, 6.5]), Cell::Occupied);
    let r = run(&scn);
    assert_clean(&r, "damaged");
    assert!(r.success, "{:?}", r.failure);
}

/// A victim behind a wall is not seen through it: the room it lies in has no door, the robot
/// passes within the victim range of it, and the mission ends with it not found.
#[test]
fn a_victim_behind_a_wall_is_not_found_through_it() {
    let rows = [
        "####################",
        "#..................#",
        "#..................#",
        "#..................#",
        "#..................#",
        "#######.....########",
        "#.....#.....#......#",
        "#.....#.....#......#",
        "####################",
    ];
    let body = r#"
[planner]
model = "shortest"
[sim]
time_limit = 600.0
[[robots]]
name = "r1"
start = [9.5, 5.5]
[[victims]]
name = "hidden"
position = [3.5, 1.5]
[[victims]]
name = "open"
position = [15.5, 6.5]
[[exits]]
name = "e"
position = [9.5, 2.5]
[knowledge]
prior = "none"
"#;
    // The victim "hidden" (row 7 from the top: y = 1.5) is in the closed west room.
    let scn = floor("walled", &rows, body);
    let r = run(&scn);
    assert_clean(&r, "walled");
    assert!(!r.success);
    let why = r.failure.clone().unwrap();
    assert!(why.starts_with("victims not found: hidden"), "{why}");
    let v: Vec<_> = r
        .victims
        .iter()
        .map(|v| (v.name.as_str(), v.status.as_str()))
        .collect();
    assert!(v.contains(&("hidden", "not_found")), "{v:?}");
    assert!(v.contains(&("open", "rescued")), "{v:?}");
    let hidden = r.victims.iter().find(|v| v.name == "hidden").unwrap();
    assert_eq!(hidden.found_at_s, None);
}

/// The collision monitor sees only the walls the team has sensed: a pillar 30 m down a
/// corridor, beyond every lidar's range at the start, is no wall to it then (though Rapier's
/// true collider is there), and is one once the robot has seen it; the mission stays clean.
#[test]
fn the_collision_monitor_sees_only_sensed_walls() {
    let rows = [
        "############################################",
        "#..........................................#",
        "#..........................................#",
        "#..........................................#",
        "#.................................##.......#",
        "#.................................##.......#",
        "#..........................................#",
        "#..........................................#",
        "#..........................................#",
        "############################################",
    ];
    let body = r#"
[planner]
model = "shortest"
[sim]
time_limit = 300.0
[[robots]]
name = "r1"
start = [2.5, 5.0]
[[victims]]
name = "v"
position = [40.5, 5.0]
[[exits]]
name = "e"
position = [2.5, 2.5]
[knowledge]
prior = "none"
"#;
    let scn = floor("pillar", &rows, body);
    let plans = Plans::solve(&scn).expect("plans");
    let mut m = Mission::new(&scn, &plans, MissionOptions::default());
    let beside = [33.5, 5.0];
    let mut rec = NoopRecorder;
    m.start(&mut rec);
    let (truth, monitor) = m.wall_distances(beside);
    assert!((truth - 0.5).abs() < 1e-3, "true distance {truth}");
    assert!(
        monitor.is_infinite(),
        "the monitor knew the pillar: {monitor}"
    );
    while m.tick(&mut rec).is_none() {}
    let (truth, monitor) = m.wall_distances(beside);
    assert!(
        (truth - monitor).abs() < 1e-3,
        "seen: true {truth}, monitor {monitor}"
    );
    let r = m.finish(&mut rec);
    assert_clean(&r, "pillar");
    assert!(r.success, "{:?}", r.failure);
}

/// A room seen through a slit too narrow for a robot: its frontier has nowhere to stand, or is
/// given up once reached without gain, and the outcome names it.
#[test]
fn a_frontier_behind_a_slit_ends_as_unreachable() {
    let rows = [
        "#####################",
        "#.........#.........#",
        "#.........#.........#",
        "#.........#.........#",
        "#...................#",
        "#.........#.........#",
        "#.........#.........#",
        "#.........#.........#",
        "#####################",
    ];
    let body = r#"
[planner]
model = "shortest"
[sim]
time_limit = 600.0
[[robots]]
name = "r1"
start = [4.5, 4.5]
[[victims]]
name = "beyond"
position = [18.5, 1.5]
[[exits]]
name = "e"
position = [2.5, 4.5]
[knowledge]
prior = "none"
"#;
    let r = run(&floor("slit", &rows, body));
    assert_clean(&r, "slit");
    let why = r.failure.clone().unwrap();
    assert!(
        why.contains("victims not found: beyond") && why.contains("frontier unreachable at"),
        "{why}"
    );
}

/// A room reached by a bent passage one cell wide: the lidar sees a cell or two into it, too
/// few for a frontier target (`min_frontier_m`), so the search ends with space unknown.
#[test]
fn no_frontier_left_with_unknown_space_remaining_is_an_outcome() {
    let rows = [
        "####################",
        "#........#.........#",
        "#........#.........#",
        "#........#.........#",
        "#........#.........#",
        "#........##.########",
        "#.........#........#",
        "#..................#",
        "####################",
    ];
    let body = r#"
[planner]
model = "shortest"
[sim]
time_limit = 600.0
[[robots]]
name = "r1"
start = [4.5, 4.5]
[[victims]]
name = "room"
position = [15.5, 6.5]
[[exits]]
name = "e"
position = [2.5, 4.5]
[knowledge]
prior = "none"
min_frontier_m = 30.0
"#;
    let r = run(&floor("bent", &rows, body));
    assert_clean(&r, "bent");
    let why = r.failure.clone().unwrap();
    assert_eq!(
        why, "victims not found: room; no frontier left with unknown space remaining",
        "{why}"
    );
}

/// `expected_victims`: the search stops once that many are found, and the rest are reported.
#[test]
fn the_search_stops_at_the_expected_victims() {
    let scn = family(
        Family::Rooms,
        4,
        2,
        Explore::Unknown,
        "expected_victims = 1",
    );
    let r = run(&scn);
    assert_clean(&r, "expected");
    if !r.success {
        let why = r.failure.unwrap();
        assert!(
            why.contains("the search stopped at the 1 victim(s) expected"),
            "{why}"
        );
    }
}

/// The schema's errors under `[knowledge]`, each naming its key.
#[test]
fn knowledge_errors_name_their_key() {
    let g = generate_exploring(Family::Rooms, 4, 2, Explore::Unknown).unwrap();
    let load = |toml: &str| Scenario::from_texts(&g.name, toml, &g.map_file, &g.map_text);
    // Keys appended to the generated [knowledge] section.
    let bad = |extra: &str, key: &str| {
        let e = load(&format!("{}{extra}\n", g.toml))
            .expect_err(extra)
            .to_string();
        assert!(e.contains(key), "{extra}: {e}");
    };
    bad("strategy = \"random\"", "knowledge.strategy");
    bad("comm = \"radio\"", "knowledge.comm");
    bad("comm = \"range\"", "knowledge.comm_range_m");
    bad(
        "comm = \"range\"\ncomm_range_m = 0.0",
        "knowledge.comm_range_m",
    );
    bad(
        "comm = \"range\"\ncomm_range_m = nan",
        "knowledge.comm_range_m",
    );
    bad(
        "comm = \"range\"\ncomm_range_m = 1e9",
        "knowledge.comm_range_m",
    );
    bad("comm_range_m = 5.0", "knowledge.comm_range_m");
    bad(
        "comm = \"shared\"\ncomm_range_m = 5.0",
        "knowledge.comm_range_m",
    );
    let ok = load(&format!(
        "{}comm = \"range\"\ncomm_range_m = 12.5\n",
        g.toml
    ))
    .unwrap();
    assert_eq!(
        ok.knowledge.unwrap().comm,
        rescue_sim::scenario::Comm::Range(12.5)
    );
    // A map a robot is bounded: 2 robots on 4100 x 2100 cells is more than 2^24 robot-cells.
    let row = format!("#{}#", ".".repeat(4098));
    let mut rows = vec!["#".repeat(4100)];
    rows.extend(std::iter::repeat_n(row, 2098));
    rows.push("#".repeat(4100));
    let big = "name = \"big\"\n[map]\nfile = \"big.txt\"\n[[robots]]\nname = \"a\"\nstart = [5.5, 5.5]\n[[robots]]\nname = \"b\"\nstart = [9.5, 5.5]\n[[victims]]\nname = \"v\"\nposition = [20.5, 5.5]\n[[exits]]\nname = \"e\"\nposition = [2.5, 5.5]\n[knowledge]\ncomm = \"range\"\ncomm_range_m = 10.0\n"
        .to_string();
    let e = Scenario::from_texts("big", &big, "big.txt", &rows.join("\n"))
        .expect_err("too many robot-cells")
        .to_string();
    assert!(
        e.contains("knowledge.comm") && e.contains("robots x"),
        "{e}"
    );
    bad("min_frontier_m = -1.0", "knowledge.min_frontier_m");
    bad("min_frontier_m = nan", "knowledge.min_frontier_m");
    bad("expected_victims = -2", "knowledge.expected_victims");
    bad("flavour = 1", "flavour");
    let e = load(
        &g.toml
            .replace("prior = \"none\"", "prior = \"missing.txt\""),
    )
    .expect_err("a missing prior")
    .to_string();
    assert!(
        e.contains("knowledge.prior") && e.contains("missing.txt"),
        "{e}"
    );
    let e = load(
        &g.toml
            .replace("[sim]", "[sim]\ncoordination = \"reactive\""),
    )
    .expect_err("reactive")
    .to_string();
    assert!(e.contains("planned"), "{e}");
    // Victims assigned by hand, which the team cannot do.
    let manual = generate(Family::Rooms, 4, 2).unwrap();
    let e = Scenario::from_texts(
        &manual.name,
        &format!("{}\n[knowledge]\n", manual.toml),
        &manual.map_file,
        &manual.map_text,
    )
    .expect_err("manual")
    .to_string();
    assert!(
        e.contains("robots[0].victim") && e.contains("by hand"),
        "{e}"
    );
    // `known = false` asks for a search, which needs [knowledge].
    let toml = manual
        .toml
        .replacen("[[victims]]\n", "[[victims]]\nknown = false\n", 1);
    let e = Scenario::from_texts(&manual.name, &toml, &manual.map_file, &manual.map_text)
        .expect_err("known = false without [knowledge]")
        .to_string();
    assert!(e.contains("known"), "{e}");
    // A prior of another size.
    let dir = common::tempdir().unwrap();
    std::fs::write(dir.path().join(&g.map_file), &g.map_text).unwrap();
    std::fs::write(dir.path().join("small.txt"), "....\n....").unwrap();
    let path = dir.path().join("s.toml");
    std::fs::write(
        &path,
        g.toml.replace("prior = \"none\"", "prior = \"small.txt\""),
    )
    .unwrap();
    let e = Scenario::load(&path).expect_err("another grid").to_string();
    assert!(
        e.contains("knowledge.prior") && e.contains("4x2 cells"),
        "{e}"
    );
}

/// Without `[knowledge]` nothing changes: `known = true` is the old meaning, accepted.
#[test]
fn known_victims_without_knowledge_read_as_before() {
    let g = generate(Family::Rooms, 4, 2).unwrap();
    let toml = g
        .toml
        .replacen("[[victims]]\n", "[[victims]]\nknown = true\n", 1);
    let a = Scenario::from_texts(&g.name, &toml, &g.map_file, &g.map_text).unwrap();
    let b = g.scenario().unwrap();
    assert_eq!(a.victims, b.victims);
    assert!(a.knowledge.is_none());
}

/// LaCAM's parking goal: a robot with `parks` ends its route on its target and stays (it never
/// leaves), and the others still leave; every step keeps the robots the coordination distance
/// apart.
#[test]
fn a_parking_robot_ends_on_its_target_and_stays() {
    let (w, h) = (12, 5);
    let grid = OccupancyGrid::new(w, h, 1.0, [0.0, 0.0], vec![Cell::Free; w * h]).unwrap();
    let admissible: Vec<bool> = (0..w * h)
        .map(|i| {
            let (c, r) = (i % w, i / w);
            c > 0 && r > 0 && c + 1 < w && r + 1 < h
        })
        .collect();
    let centers: Vec<[f64; 2]> = (0..w * h)
        .map(|i| [(i % w) as f64 + 0.5, (i / w) as f64 + 0.5])
        .collect();
    let field = |p: [f64; 2]| -> Vec<f64> {
        centers
            .iter()
            .map(|c| ((c[0] - p[0]).powi(2) + (c[1] - p[1]).powi(2)).sqrt())
            .collect()
    };
    let exit = [1.5, 2.5];
    let target = [9.5, 2.5];
    let (fe, ft) = (field(exit), field(target));
    let goals = [
        GoalInput {
            name: "exit",
            position: exit,
            cost: &fe,
        },
        GoalInput {
            name: "target",
            position: target,
            cost: &ft,
        },
    ];
    let robot = |name: &str, at: [f64; 2], goal: usize, parks: bool| RobotInput {
        name: name.into(),
        position: Some(at),
        radius: 0.8,
        victims: Vec::new(),
        exit: goal,
        rank: usize::MAX,
        parks,
    };
    // The parker starts west and parks east; the other starts east and leaves west: they pass.
    let robots = [
        robot("parker", [2.5, 2.5], 1, true),
        robot("leaver", [8.5, 2.5], 0, false),
    ];
    let c = Coordination::plan(&grid, &admissible, &goals, &robots, CoordConfig::default())
        .expect("a plan");
    let routes = &c.plan.routes;
    let last = routes[0].last().unwrap();
    assert_eq!(c.graph.point(last.v), target);
    assert_eq!(c.plan.exits[0], None, "the parker never leaves");
    assert!(c.plan.exits[1].is_some(), "the other leaves");
    // Replay the steps: positions at every plan time, at least the coordination distance apart.
    let at = |i: usize, t: u32| {
        let r = &routes[i];
        let k = r.iter().rposition(|s| s.t <= t).unwrap_or(0);
        c.graph.point(r[k].v)
    };
    let out = c.plan.exits[1].unwrap();
    for t in 0..out {
        let (a, b) = (at(0, t), at(1, t));
        let d = ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt();
        assert!(
            d >= 1.6 + CoordConfig::default().margin - 1e-9,
            "t {t}: {d}"
        );
    }
}

/// Regressions from stress runs over generated floors (`generate KIND --explore|--damage`), each
/// a bug this test would catch again:
/// - rooms-s22-n1 unknown: beams clipping wall corners marked the free cells at doors' edges
///   occupied, the doors closed in the belief and the robot was cut off from every exit;
/// - warehouse-s21-n1 and rooms-s22-n1 damaged: a newly seen wall's inflation took a stop a
///   robot was driving to without calling a round; the monitor held it and the watchdog called
///   a deadlock;
/// - rooms-s21-n16 unknown: robots told to wait where they stood were blacklisted there, and
///   the search ended with most victims not found;
/// - crowd-s21-n16 and warehouse-s22-n16 damaged: every target of a round whose joint plan ran
///   over budget was given up at once, and the search ended early.
#[test]
fn stress_floors_that_once_failed_now_succeed() {
    for (kind, seed, n, explore) in [
        (Family::Rooms, 22, 1, Explore::Unknown),
        (Family::Warehouse, 21, 1, Explore::Damaged),
        (Family::Rooms, 22, 1, Explore::Damaged),
        (Family::Rooms, 21, 16, Explore::Unknown),
        (Family::Crowd, 21, 16, Explore::Damaged),
        (Family::Warehouse, 22, 16, Explore::Damaged),
    ] {
        let scn = family(kind, seed, n, explore, "");
        let r = run(&scn);
        assert_clean(&r, &scn.name);
        assert!(r.success, "{}: {:?}", scn.name, r.failure);
    }
}

/// Regressions from a stress run with straight drives on (`sim.shortcuts = true`, not the
/// default under `[knowledge]`) over generated floors:
/// - warehouse-s32-n8 damaged: with jammed targets given their second chance (the first
///   version of it), rounds whose targets admitted no joint plan backed off to 8 s each while
///   they gave targets up, and the watchdog called a deadlock; a target given up now counts
///   as progress and calls the next round in 2 s (`docs/exploration.md`, "Blacklist").
#[test]
fn rounds_that_give_targets_up_are_progress() {
    let mut scn = family(Family::Warehouse, 32, 8, Explore::Damaged, "");
    scn.sim.shortcuts = true;
    let r = run(&scn);
    assert_clean(&r, &scn.name);
    assert!(r.success, "{}: {:?}", scn.name, r.failure);
}

/// Regression (the full `bench explore`: warehouse-s32-n16-unknown, nearest strategy). A round
/// whose targets admitted no joint plan even with all but one explorer waiting counted a
/// failure against every target of the round: eleven were given up at once, all of them again
/// after their second chance, and four victims deep in the aisles were never found. Now only
/// the target shown to admit no plan by itself counts (`docs/exploration.md`, "Blacklist"); the
/// events name every target given up and why.
#[test]
fn a_jammed_round_blames_only_the_target_tried_alone() {
    let scn = family(
        Family::Warehouse,
        32,
        16,
        Explore::Unknown,
        "strategy = \"nearest\"",
    );
    let r = run(&scn);
    assert_clean(&r, &scn.name);
    assert!(r.success, "{}: {:?}", scn.name, r.failure);
    let jams = jam_give_ups(&r);
    let mut times: Vec<&str> = jams.iter().map(|e| e.split(':').next().unwrap()).collect();
    times.dedup();
    assert!(
        !jams.is_empty() && times.len() == jams.len(),
        "{}: the jams give targets up one at a time: {jams:?}",
        scn.name
    );
}

/// The report's events of frontier targets given up for jams.
fn jam_give_ups(r: &MissionReport) -> Vec<&String> {
    r.events
        .iter()
        .filter(|e| e.contains("given up: 3 rounds admitted no joint plan"))
        .collect()
}

/// The edge of the rule above: the first mover of a jammed round may be a robot coming back
/// in by an exit, with no frontier target, and fail alone. Blaming nothing then, the same round
/// failed every 9 s until the watchdog called a deadlock (this floor, coordinated, found by the
/// full `bench explore` while the rule was made); now the smallest set tried that holds a
/// frontier target is blamed.
#[test]
fn a_jammed_round_led_by_a_robot_coming_in_still_gives_a_target_up() {
    let scn = family(Family::Warehouse, 32, 16, Explore::Damaged, "");
    let r = run(&scn);
    assert_clean(&r, &scn.name);
    assert!(r.success, "{}: {:?}", scn.name, r.failure);
    assert!(!jam_give_ups(&r).is_empty(), "{}: the floor jams", scn.name);
}

/// Regression (the full `bench explore`, its willow_full case: 0.1 m cells, the auto layout
/// with 4 robots, 4 victims and 2 exits, from nothing). The last frontier target stood on an
/// exit, where no explorer parks: its robot parked 2 m away, saw nothing new from there and
/// blacklisted its parking point only, so every round gave it the same target again and both
/// exploring arms ended in the watchdog's deadlock after every victim was out. Now a robot
/// parked away from its target gives the target up (`docs/exploration.md`, "Blacklist").
#[test]
fn a_target_standing_on_an_exit_is_given_up_not_asked_for_again() {
    let map = common::maps_dir().join("ros/willow_full_navigation_stage/willow-full.yaml");
    let layout = AutoLayout {
        robots: 4,
        victims: Some(4),
        exits: 2,
        ..Default::default()
    };
    let toml = auto_scenario_toml(&map, &map.display().to_string(), &layout).expect("a layout");
    let dir = common::tempdir().expect("a temporary folder");
    let file = dir.path().join("willow.toml");
    std::fs::write(&file, format!("{toml}\n[knowledge]\nprior = \"none\"\n")).unwrap();
    for strategy in [ExploreStrategy::Coordinated, ExploreStrategy::Nearest] {
        let mut scn = Scenario::load(&file).expect("the willow scenario");
        // As the bench has it: searching takes longer than driving to known victims.
        scn.sim.time_limit *= 4.0;
        scn.knowledge.as_mut().expect("[knowledge]").strategy = strategy;
        let what = format!("willow_full, {}", strategy.name());
        let r = run(&scn);
        assert_clean(&r, &what);
        assert!(r.success, "{what}: {:?}", r.failure);
        assert!(
            r.events
                .iter()
                .any(|e| e.contains("beside it, saw nothing new")),
            "{what}: a robot parked away from its target gave it up: {:?}",
            r.events
        );
    }
}

/// `generate --damage`: the map has rubble the prior misses and free cells where the prior
/// still shows a wall, the layout is the undamaged floor's, and every start, victim and exit is
/// still reachable on the damaged floor (the scenario validates).
#[test]
fn a_damaged_floor_differs_from_its_prior_both_ways() {
    for kind in Family::SOLVABLE {
        let plain = generate(kind, 5, 4).unwrap();
        let g = generate_exploring(kind, 5, 4, Explore::Damaged).unwrap();
        let (_, prior) = g.prior.as_ref().expect("a prior");
        assert_eq!(
            prior, &plain.map_text,
            "the prior is the floor as generated"
        );
        let (a, b): (Vec<char>, Vec<char>) =
            (prior.chars().collect(), g.map_text.chars().collect());
        let rubble = a
            .iter()
            .zip(&b)
            .filter(|(p, t)| **p == '.' && **t == '#')
            .count();
        let fallen = a
            .iter()
            .zip(&b)
            .filter(|(p, t)| **p == '#' && **t == '.')
            .count();
        // Only walls one cell thick fall: the rooms' (the corridor's walls, the warehouse's
        // shelves and the crowd hall's pillars are thicker).
        let walls_fall = kind == Family::Rooms;
        assert!(
            rubble >= 4 && (fallen >= 1) == walls_fall,
            "{kind:?}: rubble {rubble}, fallen {fallen}"
        );
        let scn = g.scenario().expect("valid");
        assert!(matches!(
            scn.knowledge.as_ref().unwrap().prior,
            rescue_sim::scenario::Prior::File(_)
        ));
    }
}
