//! Scenario events during a mission: a collapse on a route, a collapse that cuts a victim off,
//! a failed robot whose victim another robot rescues, a victim found late, a door forced open,
//! collapse cells under a robot, determinism, and `check`'s errors for malformed events.

mod common;

use std::path::{Path, PathBuf};

use rescue_sim::plans::Plans;
use rescue_sim::scenario::Scenario;
use rescue_sim::sim::{EventKind, MemoryRecorder, Mission, MissionOptions, MissionReport};

/// A text map `w` x `h` (1 m cells) with walls around and the given blocked rectangles
/// `[x0, y0, x1, y1)` in cells.
fn map_text(w: usize, h: usize, blocks: &[[usize; 4]]) -> String {
    let mut s = String::new();
    for row in (0..h).rev() {
        for col in 0..w {
            let wall = col == 0
                || row == 0
                || col == w - 1
                || row == h - 1
                || blocks
                    .iter()
                    .any(|b| col >= b[0] && col < b[2] && row >= b[1] && row < b[3]);
            s.push(if wall { '#' } else { '.' });
        }
        s.push('\n');
    }
    s
}

/// A loop: a 44 x 24 floor with a block in the middle, corridors of 5 m below and above it.
fn loop_map() -> String {
    map_text(44, 24, &[[8, 6, 36, 18]])
}

/// A corridor along the bottom with a room above it, reached through a 4 m door.
fn room_map() -> String {
    // Corridor rows 1-6; wall rows 7-8 with a door at columns 30-33; room rows 9-18.
    map_text(40, 20, &[[1, 7, 30, 9], [34, 7, 39, 9]])
}

struct Case {
    _dir: common::TempDir,
    path: PathBuf,
}

fn write(map: &str, toml: &str) -> Case {
    let dir = common::tempdir().unwrap();
    std::fs::write(dir.path().join("floor.txt"), map).unwrap();
    let path = dir.path().join("scenario.toml");
    std::fs::write(&path, toml).unwrap();
    Case { _dir: dir, path }
}

const HEAD: &str = r#"
[map]
file = "floor.txt"
resolution = 1.0

[sim]
seed = 4
time_limit = 600.0
noise = "none"
"#;

fn load(p: &Path) -> Scenario {
    Scenario::load(p).unwrap_or_else(|e| panic!("{e}"))
}

fn run(scn: &Scenario) -> (MissionReport, MemoryRecorder) {
    let plans = Plans::solve(scn).unwrap();
    let mut rec = MemoryRecorder::default();
    let r = Mission::new(scn, &plans, MissionOptions::default()).run(&mut rec);
    (r, rec)
}

fn loop_scenario(events: &str) -> String {
    format!(
        r#"{HEAD}
[[robots]]
name = "r1"
start = [3.5, 12.5]

[[victims]]
name = "v1"
position = [40.5, 3.5]

[[exits]]
name = "exit"
position = [3.5, 20.5]
{events}"#
    )
}

#[test]
fn a_collapse_on_the_route_makes_the_robot_take_another_way() {
    let calm = write(&loop_map(), &loop_scenario(""));
    let (base, _) = run(&load(&calm.path));
    assert!(base.success, "{:?}", base.failure);
    // Rubble across the lower corridor, which the robot takes to its victim.
    let rect = [20.0, 1.0, 23.0, 6.0];
    let ev = format!(
        "\n[[events]]\ntime = 2.0\nkind = \"collapse\"\nrect = [{}, {}, {}, {}]\n",
        rect[0], rect[1], rect[2], rect[3]
    );
    let c = write(&loop_map(), &loop_scenario(&ev));
    let scn = load(&c.path);
    let (r, rec) = run(&scn);
    assert!(r.success, "{:?}", r.failure);
    assert_eq!(r.robot_contacts + r.wall_contacts(), 0);
    assert!(
        r.events.iter().any(|e| e.contains("collapse")),
        "{:?}",
        r.events
    );
    // Never inside the rubble (grown by the disc) after it fell, and a longer way round.
    let rr = 0.8;
    for f in rec.frames.iter().filter(|f| f.time > 2.0) {
        for v in &f.robots {
            let p = v.position;
            let inside = p[0] > rect[0] - rr
                && p[0] < rect[2] + rr
                && p[1] > rect[1] - rr
                && p[1] < rect[3] + rr;
            assert!(!inside, "robot at {p:?} at {} s, in the rubble", f.time);
        }
    }
    assert!(
        r.robots[0].path_length_m > base.robots[0].path_length_m + 10.0,
        "{} vs {}",
        r.robots[0].path_length_m,
        base.robots[0].path_length_m
    );
    assert!(rec
        .events
        .iter()
        .any(|e| matches!(e.kind, EventKind::Resolved { .. })));
}

fn room_scenario(events: &str) -> String {
    format!(
        r#"{HEAD}
[[robots]]
name = "r1"
start = [3.5, 3.5]

[[robots]]
name = "r2"
start = [3.5, 10.5]

[[victims]]
name = "v1"
position = [20.5, 3.5]

[[victims]]
name = "v2"
position = [20.5, 14.5]

[[exits]]
name = "exit"
position = [2.5, 5.5]
{events}"#
    )
}

#[test]
fn a_collapse_that_cuts_a_victim_off_is_reported_and_the_others_are_rescued() {
    // r2 starts in the room? No: the room is above the wall rows 7-8, start r2 in the corridor.
    let toml = room_scenario(
        "\n[[events]]\ntime = 1.0\nkind = \"collapse\"\nrect = [30.0, 7.0, 34.0, 9.0]\n",
    )
    .replace("start = [3.5, 10.5]", "start = [8.5, 3.5]");
    let c = write(&room_map(), &toml);
    let scn = load(&c.path);
    let (r, _) = run(&scn);
    assert!(!r.success);
    let why = r.failure.clone().unwrap();
    assert!(why.starts_with("unreachable: v2"), "{why}");
    assert!(!r.deadlock);
    assert!(r.sim_time_s < 300.0, "ended at {} s", r.sim_time_s);
    let v1 = r.victims.iter().find(|v| v.name == "v1").unwrap();
    let v2 = r.victims.iter().find(|v| v.name == "v2").unwrap();
    assert!(v1.rescued, "{v1:?}");
    assert_eq!(v2.status, "unreachable");
    assert_eq!(r.makespan_s, None);
}

#[test]
fn a_failed_robots_victim_is_rescued_by_another() {
    let base_toml = room_scenario("").replace("start = [3.5, 10.5]", "start = [8.5, 3.5]");
    let calm = write(&room_map(), &base_toml);
    let scn = load(&calm.path);
    let (base, _) = run(&scn);
    assert!(base.success, "{:?}", base.failure);
    // The robot that goes into the room fails on its way out, carrying v2.
    let carrier = base
        .robots
        .iter()
        .find(|x| x.victims.contains(&"v2".to_string()))
        .unwrap();
    let t = carrier.pickup_time_s.unwrap() + 3.0;
    let ev = format!(
        "\n[[events]]\ntime = {t:.2}\nkind = \"robot_failure\"\nrobot = \"{}\"\n",
        carrier.name
    );
    let c = write(&room_map(), &format!("{base_toml}{ev}"));
    let scn = load(&c.path);
    let (r, _) = run(&scn);
    assert!(r.success, "{:?} {:?}", r.failure, r.events);
    assert_eq!(r.robot_contacts + r.wall_contacts(), 0);
    let failed = r.robots.iter().find(|x| x.name == carrier.name).unwrap();
    assert!(failed.failed_at_s.is_some());
    let v2 = r.victims.iter().find(|v| v.name == "v2").unwrap();
    assert!(v2.rescued);
    assert_ne!(v2.rescued_by.as_deref(), Some(carrier.name.as_str()));
}

#[test]
fn a_victim_found_late_is_rescued_after_its_report_delay() {
    let ev = "\n[[events]]\ntime = 20.0\nkind = \"victim\"\nname = \"v9\"\nposition = [25.5, 12.5]\nreport_delay = 5.0\n";
    let c = write(
        &room_map(),
        &room_scenario(ev).replace("start = [3.5, 10.5]", "start = [8.5, 3.5]"),
    );
    let scn = load(&c.path);
    let (r, rec) = run(&scn);
    assert!(r.success, "{:?}", r.failure);
    let v9 = r.victims.iter().find(|v| v.name == "v9").unwrap();
    assert!(v9.rescued);
    assert!((v9.found_at_s.unwrap() - 25.0).abs() < 0.2, "{v9:?}");
    assert!(v9.rescue_time_s.unwrap() > 25.0);
    let found = rec
        .events
        .iter()
        .find(|e| matches!(e.kind, EventKind::VictimFound { .. }))
        .unwrap();
    assert!((found.time - 25.0).abs() < 0.2);
    // Its frames: absent before it was reported.
    let before = rec.frames.iter().find(|f| f.time < 24.0).unwrap();
    assert_eq!(before.victims.len(), 2);
}

#[test]
fn a_door_forced_open_makes_a_victim_reachable() {
    // A closed room (no door) holds a victim found at 1 s; the door is forced at 15 s.
    let closed = map_text(40, 20, &[[1, 7, 39, 9]]);
    let ev = "\n[[events]]\ntime = 1.0\nkind = \"victim\"\nname = \"v9\"\nposition = [25.5, 14.5]\n\n[[events]]\ntime = 15.0\nkind = \"clear\"\nrect = [30.0, 7.0, 34.0, 9.0]\n";
    let c = write(
        &closed,
        &room_scenario(ev)
            .replace("[[victims]]\nname = \"v2\"\nposition = [20.5, 14.5]\n", "")
            .replace("start = [3.5, 10.5]", "start = [8.5, 3.5]"),
    );
    let scn = load(&c.path);
    let (r, rec) = run(&scn);
    assert!(r.success, "{:?} {:?}", r.failure, r.events);
    assert!(rec
        .events
        .iter()
        .any(|e| matches!(e.kind, EventKind::VictimUnreachable { .. }) && e.time < 15.0));
    let v9 = r.victims.iter().find(|v| v.name == "v9").unwrap();
    assert!(v9.rescued && v9.rescue_time_s.unwrap() > 15.0);
}

#[test]
fn collapse_cells_under_a_robot_close_once_it_has_left() {
    // At 0.5 s the rubble falls on the robot's start area: those cells wait, then close.
    let ev = "\n[[events]]\ntime = 0.5\nkind = \"collapse\"\nrect = [1.0, 9.0, 6.0, 16.0]\n";
    let c = write(&loop_map(), &loop_scenario(ev));
    let scn = load(&c.path);
    let (r, rec) = run(&scn);
    assert!(r.success, "{:?}", r.failure);
    assert_eq!(r.robot_contacts + r.wall_contacts(), 0);
    let collapse = rec
        .events
        .iter()
        .find_map(|e| match e.kind {
            EventKind::Collapse { cells, deferred } => Some((cells, deferred)),
            _ => None,
        })
        .unwrap();
    assert!(
        collapse.1 > 0,
        "some cells wait for the robot: {collapse:?}"
    );
    let closed = rec
        .events
        .iter()
        .find(|e| matches!(e.kind, EventKind::CellsClosed { .. }))
        .expect("the waiting cells close once the robot has left");
    // When they closed, the robot was clear of every waiting cell by its radius plus the
    // inflation distance.
    let f = rec.frames.iter().find(|f| f.time >= closed.time).unwrap();
    for v in &f.robots {
        let p = v.position;
        let dx = (p[0] - 6.0).max(1.0 - p[0]).max(0.0);
        let dy = (p[1] - 16.0).max(9.0 - p[1]).max(0.0);
        assert!(dx.hypot(dy) > 1.0, "robot at {p:?} when the cells closed");
    }
}

#[test]
fn the_same_events_and_seed_give_the_same_run() {
    let ev = "\n[[events]]\ntime = 2.0\nkind = \"collapse\"\nrect = [20.0, 1.0, 23.0, 6.0]\n\n[[events]]\ntime = 4.0\nkind = \"victim\"\nname = \"v9\"\nposition = [30.5, 20.5]\n";
    let c = write(
        &loop_map(),
        &loop_scenario(ev).replace("noise = \"none\"", "noise = \"gaussian\""),
    );
    let scn = load(&c.path);
    let (mut a, _) = run(&scn);
    let (mut b, _) = run(&scn);
    a.wall_time_s = 0.0;
    b.wall_time_s = 0.0;
    assert_eq!(a, b);
    assert!(a.success, "{:?}", a.failure);
}

fn check_error(events: &str, wanted: &[&str]) {
    let c = write(&loop_map(), &loop_scenario(events));
    let e = Scenario::load(&c.path)
        .expect_err("malformed event accepted")
        .to_string();
    assert!(e.contains("scenario.toml:"), "{e}");
    for w in wanted {
        assert!(e.contains(w), "'{w}' not in: {e}");
    }
}

#[test]
fn check_rejects_malformed_events_with_place_and_problem() {
    check_error(
        "\n[[events]]\ntime = -1.0\nkind = \"collapse\"\nrect = [1.0, 1.0, 2.0, 2.0]\n",
        &[
            "events[0].time",
            "must be a time >= 0",
            "scenario.toml:24:8",
        ],
    );
    check_error(
        "\n[[events]]\ntime = 700.0\nkind = \"collapse\"\nrect = [1.0, 1.0, 2.0, 2.0]\n",
        &["events[0].time", "past sim.time_limit"],
    );
    check_error(
        "\n[[events]]\ntime = 1.0\nkind = \"collapse\"\nrect = [40.0, 1.0, 50.0, 2.0]\n",
        &["events[0].rect", "outside the map"],
    );
    check_error(
        "\n[[events]]\ntime = 1.0\nkind = \"clear\"\ncells = [[3.5, 3.5], [99.0, 3.5]]\n",
        &["events[0].cells[1]"],
    );
    check_error(
        "\n[[events]]\ntime = 1.0\nkind = \"earthquake\"\n",
        &["events[0].kind", "unknown kind 'earthquake'"],
    );
    check_error(
        "\n[[events]]\ntime = 1.0\nkind = \"collapse\"\nrect = [1.0, 1.0, 2.0, 2.0]\nrobot = \"r1\"\n",
        &["events[0].robot", "does not apply to a 'collapse' event"],
    );
    check_error(
        "\n[[events]]\ntime = 1.0\nkind = \"robot_failure\"\nrobot = \"r7\"\n",
        &["events[0].robot", "'r7' is not a robot"],
    );
    check_error(
        "\n[[events]]\ntime = 1.0\nkind = \"victim\"\nname = \"v1\"\nposition = [5.5, 3.5]\n",
        &["events[0].name", "duplicate name 'v1'"],
    );
    check_error(
        "\n[[events]]\ntime = 1.0\nkind = \"victim\"\nname = \"v9\"\nposition = [20.5, 10.5]\n",
        &["events[0].position", "inside a wall"],
    );
    check_error(
        "\n[[events]]\ntime = 1.0\nkind = \"collapse\"\nrect = [1.0, 1.0, 2.0, 2.0]\nsize = 3\n",
        &["unknown field `size`"],
    );
}

/// Random events on generated floors the tests never drew by hand: a collapse of random size
/// at a random place and time, a victim found at a random admissible cell, a robot failure.
/// Every run ends without contact or deadlock, and succeeds or names victims that are truly cut
/// off on the final map (breadth-first search from the exits, an independent check).
#[test]
fn random_events_on_generated_floors_end_cleanly() {
    use rand::{RngExt, SeedableRng};
    use rescue_sim::generate::auto::{auto_scenario_toml, AutoLayout};
    use rescue_sim::generate::family::{generate, Family};
    let mut outcomes = (0, 0);
    for (k, family) in [
        Family::Rooms,
        Family::Warehouse,
        Family::Crowd,
        Family::Corridor,
    ]
    .into_iter()
    .enumerate()
    {
        for seed in 21u64..33 {
            let g = generate(family, seed, 4).unwrap();
            let dir = common::tempdir().unwrap();
            let map = dir.path().join(&g.map_file);
            std::fs::write(&map, &g.map_text).unwrap();
            let toml = auto_scenario_toml(
                &map,
                &map.display().to_string(),
                &AutoLayout {
                    robots: 2 + (seed as usize % 4),
                    victims: Some(4 + (seed as usize % 7)),
                    exits: 2,
                    ..Default::default()
                },
            )
            .unwrap();
            let base = {
                let p = dir.path().join("base.toml");
                std::fs::write(&p, &toml).unwrap();
                load(&p)
            };
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed * 10 + k as u64);
            let admissible = base.admissible_mask();
            let free: Vec<usize> = (0..admissible.len()).filter(|&i| admissible[i]).collect();
            let at = |i: usize| base.grid.cell_center(base.grid.cell_of(i));
            let c = at(free[rng.random_range(0..free.len())]);
            let (w, h) = (rng.random_range(1..5) as f64, rng.random_range(1..5) as f64);
            let ext = base.grid.extent();
            let rect = [
                (c[0] - w / 2.0).max(ext[0]),
                (c[1] - h / 2.0).max(ext[1]),
                (c[0] + w / 2.0).min(ext[2]),
                (c[1] + h / 2.0).min(ext[3]),
            ];
            let v = at(free[rng.random_range(0..free.len())]);
            let events = format!(
                "\n[[events]]\ntime = {:.1}\nkind = \"collapse\"\nrect = [{:.2}, {:.2}, {:.2}, {:.2}]\n\n[[events]]\ntime = {:.1}\nkind = \"victim\"\nname = \"late\"\nposition = [{:.2}, {:.2}]\n\n[[events]]\ntime = {:.1}\nkind = \"robot_failure\"\nrobot = \"r{}\"\n",
                rng.random_range(1.0..60.0),
                rect[0], rect[1], rect[2], rect[3],
                rng.random_range(1.0..80.0),
                v[0], v[1],
                rng.random_range(5.0..90.0),
                rng.random_range(1..=2 + (seed as usize % 4)),
            );
            let p = dir.path().join("events.toml");
            // Time enough for one robot to do everything alone.
            let toml = toml.replace("time_limit = 900\n", "time_limit = 4000\n");
            std::fs::write(&p, format!("{toml}{events}")).unwrap();
            let scn = load(&p);
            let (r, rec) = run(&scn);
            let what = format!("{family:?} seed {seed}: {:?} {:?}", r.failure, r.events);
            assert!(!r.deadlock, "{what}");
            if r.success {
                outcomes.0 += 1;
                continue;
            }
            outcomes.1 += 1;
            let why = r.failure.clone().unwrap();
            if why.starts_with("no working robot left") {
                // Every robot failed or was cut off from every exit.
                assert!(r.robots.iter().all(|x| x.failed_at_s.is_some()), "{what}");
                continue;
            }
            assert!(why.starts_with("unreachable: "), "{what}");
            // Each victim named is cut off from every exit on the final map.
            let wrong = common::falsely_unreachable(&scn, &r, &rec);
            assert!(wrong.is_empty(), "{what}: {wrong:?} are reachable");
        }
    }
    eprintln!(
        "random events: {} succeeded, {} ended with victims cut off",
        outcomes.0, outcomes.1
    );
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig { cases: 48, ..Default::default() })]

    /// Any events of the right shape on the office floor (`maps/rescue.toml`'s robots and
    /// victims): the scenario is accepted or refused with a message naming the file, and an
    /// accepted one runs to its end without a panic, a contact or a deadlock.
    #[test]
    fn arbitrary_events_never_break_a_mission(
        t1 in -10.0f64..400.0, x in -5.0f64..90.0, y in -5.0f64..50.0,
        w in 0.0f64..8.0, h in 0.0f64..8.0,
        t2 in 0.0f64..400.0, vx in -2.0f64..85.0, vy in -2.0f64..48.0, delay in 0.0f64..30.0,
        t3 in 0.0f64..400.0, robot in 1usize..4, clear in proptest::bool::ANY,
    ) {
        let base = std::fs::read_to_string(
            Path::new(env!("CARGO_MANIFEST_DIR")).join("maps/rescue.toml"),
        )
        .unwrap();
        let head = &base[..base.find("[[events]]").unwrap()];
        let kind = if clear { "clear" } else { "collapse" };
        let events = format!(
            "[[events]]\ntime = {t1}\nkind = \"{kind}\"\nrect = [{x}, {y}, {}, {}]\n\n\
             [[events]]\ntime = {t2}\nkind = \"victim\"\nname = \"v9\"\nposition = [{vx}, {vy}]\nreport_delay = {delay}\n\n\
             [[events]]\ntime = {t3}\nkind = \"robot_failure\"\nrobot = \"r{robot}\"\n",
            x + w,
            y + h
        );
        let dir = common::tempdir().unwrap();
        std::fs::copy(
            Path::new(env!("CARGO_MANIFEST_DIR")).join("maps/office.txt"),
            dir.path().join("office.txt"),
        )
        .unwrap();
        let p = dir.path().join("prop.toml");
        std::fs::write(&p, format!("{head}{events}")).unwrap();
        match Scenario::load(&p) {
            Err(e) => proptest::prop_assert!(e.to_string().contains("prop.toml"), "{}", e),
            Ok(scn) => {
                let (r, _) = run(&scn);
                proptest::prop_assert_eq!(r.robot_contacts + r.wall_contacts(), 0, "{:?}", r.events);
                proptest::prop_assert!(!r.deadlock, "{:?} {:?}", r.failure, r.events);
            }
        }
    }
}

/// Regressions found by `arbitrary_events_never_break_a_mission`: a victim found against the
/// map's open edge (the corridor runs to the border, which is a wall in the simulation) and one
/// found in a room's corner, both off any admissible cell; each is planned at the admissible
/// point within the pick-up radius, reached and rescued.
#[test]
fn victims_found_beside_walls_and_the_border_are_rescued() {
    for pos in [[81.15, 23.02], [2.15, 1.57]] {
        let base =
            std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("maps/rescue.toml"))
                .unwrap();
        let head = &base[..base.find("[[events]]").unwrap()];
        let events = format!(
            "[[events]]\ntime = 0.0\nkind = \"victim\"\nname = \"v9\"\nposition = [{}, {}]\n\n\
             [[events]]\ntime = 0.0\nkind = \"robot_failure\"\nrobot = \"r1\"\n",
            pos[0], pos[1]
        );
        let dir = common::tempdir().unwrap();
        std::fs::copy(
            Path::new(env!("CARGO_MANIFEST_DIR")).join("maps/office.txt"),
            dir.path().join("office.txt"),
        )
        .unwrap();
        let p = dir.path().join("edge.toml");
        std::fs::write(&p, format!("{head}{events}")).unwrap();
        let (r, _) = run(&load(&p));
        assert!(r.success, "{pos:?}: {:?} {:?}", r.failure, r.events);
        assert!(r.victims.iter().any(|v| v.name == "v9" && v.rescued));
    }
}

fn regression(name: &str) -> (MissionReport, MemoryRecorder) {
    run(&common::regression_scenario(name))
}

/// A robot that carries a victim (it takes no part in rounds) and whose next victim a failed
/// robot's rubble cut off drops that victim from its trip and goes on; the victim goes back to
/// the pool. Before the fix every joint plan failed on the stale trip and the mission ended in
/// a deadlock (tests/data/regressions/corridor-547-events.toml).
#[test]
fn a_carrier_cut_off_from_the_rest_of_its_trip_goes_on() {
    let (r, _) = regression("corridor-547-events.toml");
    assert!(!r.deadlock, "{:?} {:?}", r.failure, r.events);
    assert_eq!((r.robot_contacts, r.wall_contacts()), (0, 0));
    // v10 lies beside the failed robot's rubble, cut off from both exits (the collapse buried
    // exit1); every other victim is out.
    assert!(
        r.failure
            .as_deref()
            .is_some_and(|f| f.starts_with("unreachable: v10 (")),
        "{:?}",
        r.failure
    );
    for v in r.victims.iter().filter(|v| v.name != "v10") {
        assert!(v.rescued, "{} not rescued: {:?}", v.name, r.events);
    }
}

/// A victim found inside rubble is planned once a `clear` frees a place to pick it up, and is
/// rescued (tests/data/regressions/rooms-692-events.toml). Before the fix it kept a
/// placeholder plan and stayed "unreachable".
#[test]
fn a_victim_found_in_rubble_is_rescued_once_it_is_cleared() {
    let (r, _) = regression("rooms-692-events.toml");
    assert!(r.success, "{:?} {:?}", r.failure, r.events);
    let late0 = r.victims.iter().find(|v| v.name == "late0").unwrap();
    assert!(late0.rescued);
    assert!(
        r.events
            .iter()
            .any(|e| e.contains("victim late0 can be reached now")),
        "{:?}",
        r.events
    );
}

/// A round whose trips admit no joint plan (two robots in a dead end, each needing the other
/// out of the way first) falls back to every robot going out, and the rounds after the exits
/// send robots back in: no deadlock (tests/data/regressions/dead-end-676-events.toml).
#[test]
fn a_round_with_no_joint_plan_sends_everyone_out() {
    let (r, rec) = regression("dead-end-676-events.toml");
    assert!(!r.deadlock, "{:?} {:?}", r.failure, r.events);
    assert_eq!((r.robot_contacts, r.wall_contacts()), (0, 0));
    // r1 went out and back in for v1 (the victim the failed plan had given it) and picked it up.
    let went_in = rec
        .events
        .iter()
        .filter(|e| matches!(e.kind, EventKind::Reentered { robot: 0, .. }))
        .count();
    assert!(went_in >= 2, "r1 went back in {went_in} times");
    // The collapse at 16.7 s buries the only exit after r1 has picked v1 up: r1 is trapped
    // with it, and the victims found later lie where no exit can be reached.
    assert!(
        r.failure
            .as_deref()
            .is_some_and(|f| f.starts_with("unreachable: v1, late1, late0 (")),
        "{:?}",
        r.failure
    );
}

/// A robot cut off from every exit holds still with its victims and drives on once a `clear`
/// opens a way again (tests/data/regressions/corridor-607-events.toml). Before, it stopped for
/// good and its victims were reported unreachable. (Since the joint plans lost their needless
/// loops, issue 21, the team's trips differ: v10 falls to r4, which fails beside it at 61 s and
/// buries it, so the mission no longer succeeds; r5 is still trapped with its load at 88.4 s and
/// freed at 157.7 s, which is what this test is about.)
#[test]
fn a_trapped_robot_drives_on_once_a_clear_frees_it() {
    let (r, rec) = regression("corridor-607-events.toml");
    // Nothing r5 carried is lost: the only victims not out are ones it never picked up.
    let r5_load: Vec<String> = r.robots[4]
        .trips
        .iter()
        .flat_map(|t| t.victims.clone())
        .collect();
    assert!(!r5_load.is_empty());
    for v in &r.victims {
        assert!(
            v.rescued || !r5_load.contains(&v.name),
            "{} ({}) {:?}",
            v.name,
            v.status,
            r.failure
        );
    }
    assert_eq!((r.robot_contacts, r.wall_contacts()), (0, 0));
    let r5 = 4;
    let trapped = rec.events.iter().position(|e| {
        matches!(&e.kind, EventKind::RobotFailed { robot, why } if *robot == r5 && why == "trapped")
    });
    let freed = rec
        .events
        .iter()
        .position(|e| matches!(e.kind, EventKind::RobotFreed { robot } if robot == r5));
    assert!(
        matches!((trapped, freed), (Some(a), Some(b)) if a < b),
        "{trapped:?} {freed:?}"
    );
    // It held still while trapped.
    let (t0, t1) = (
        rec.events[trapped.unwrap()].time,
        rec.events[freed.unwrap()].time,
    );
    let at: Vec<[f64; 2]> = rec
        .frames
        .iter()
        .filter(|f| f.time > t0 + 0.2 && f.time < t1)
        .filter_map(|f| f.robots.iter().find(|v| v.index == r5).map(|v| v.position))
        .collect();
    assert!(!at.is_empty());
    assert!(
        at.iter().all(|p| rescue_sim::sim::dist(*p, at[0]) < 1e-3),
        "it moved while trapped"
    );
    assert_eq!(r.robots[r5].failed_at_s, None);
    // It drove out with them after the clear.
    assert_eq!(r.robots[r5].victims, r5_load);
    let out = r.robots[r5].trips.last().and_then(|t| t.exit_time_s);
    assert!(out.is_some_and(|t| t > t1), "{out:?}");
}

/// A victim found in rubble that is never cleared stays unreachable, whatever other changes
/// come, and the mission ends as soon as nothing else is left
/// (tests/data/regressions/warehouse-932-events.toml). Before, a clear elsewhere made its
/// placeholder plan look reachable and the mission waited until the time limit.
#[test]
fn a_victim_left_in_rubble_ends_the_mission_as_unreachable() {
    let (r, _) = regression("warehouse-932-events.toml");
    assert!(!r.deadlock);
    assert_eq!((r.robot_contacts, r.wall_contacts()), (0, 0));
    assert_eq!(
        r.failure.as_deref(),
        Some(
            "unreachable: late0 (no working robot can reach them, or no exit from them); \
             every other victim is out"
        )
    );
    assert!(r.sim_time_s < 200.0, "ended at {} s", r.sim_time_s);
}

/// Twelve robots trapped together by one collapse are freed together by its clear, each planned
/// from the stop it was trapped at, and every victim gets out
/// (tests/data/regressions/corridor-776-events.toml).
#[test]
fn many_trapped_robots_are_freed_together() {
    let (r, rec) = regression("corridor-776-events.toml");
    assert!(r.success, "{:?} {:?}", r.failure, r.events);
    assert_eq!((r.robot_contacts, r.wall_contacts()), (0, 0));
    let freed = rec
        .events
        .iter()
        .filter(|e| matches!(e.kind, EventKind::RobotFreed { .. }))
        .count();
    assert!(freed >= 10, "{freed} robots freed");
}
