//! Missions with fewer robots than victims: assignment rounds, repeated trips, on generated
//! floors and on real maps, with every victim out, no contact, and reports that add up.

mod common;

use rescue_sim::generate::auto::{auto_scenario_toml, AutoLayout};
use rescue_sim::plans::Plans;
use rescue_sim::scenario::Scenario;
use rescue_sim::sim::{run_seeds, MissionReport, Prepared};

/// A scenario on `map` (a path) with `robots` robots by the entrance, `victims` victims spread
/// through the building, two exits, and `extra` appended to the TOML.
pub fn layout(map: &std::path::Path, robots: usize, victims: usize, extra: &str) -> Scenario {
    let toml = auto_scenario_toml(
        map,
        &map.display().to_string(),
        &AutoLayout {
            robots,
            victims: Some(victims),
            exits: 2,
            ..Default::default()
        },
    )
    .unwrap_or_else(|e| panic!("{}: {e}", map.display()));
    let dir = common::tempdir().unwrap();
    let file = dir.path().join("tasks.toml");
    std::fs::write(&file, format!("{toml}\n{extra}")).unwrap();
    Scenario::load(&file).unwrap_or_else(|e| panic!("{}: {e}", map.display()))
}

/// Every victim out, once, by a robot that lists it; times consistent; no contact.
fn assert_rescued_all(scn: &Scenario, r: &MissionReport) {
    assert!(r.success, "seed {}: {:?}", r.seed, r.failure);
    assert_eq!(r.robot_contacts, 0, "seed {}", r.seed);
    assert_eq!(r.wall_contacts(), 0, "seed {}", r.seed);
    assert_eq!(r.victims.len(), scn.victims.len());
    let mut listed: Vec<&String> = r.robots.iter().flat_map(|x| x.victims.iter()).collect();
    listed.sort();
    let mut names: Vec<&String> = scn.victims.iter().map(|v| &v.name).collect();
    names.sort();
    assert_eq!(listed, names, "each victim rescued exactly once");
    let mut sum = 0.0;
    let mut last: f64 = 0.0;
    for v in &r.victims {
        assert!(v.rescued && v.status == "rescued", "{v:?}");
        let by = v.rescued_by.as_ref().unwrap();
        let robot = r.robots.iter().find(|x| &x.name == by).unwrap();
        assert!(robot.victims.contains(&v.name));
        let t = v.rescue_time_s.unwrap();
        assert!(t > 0.0 && t <= r.sim_time_s + 1e-9);
        sum += t;
        last = last.max(t);
    }
    assert!((r.sum_of_times_s - sum).abs() < 1e-9);
    assert_eq!(r.makespan_s, Some(last));
    // More victims than robots: some robot went back in.
    assert!(r.robots.iter().any(|x| x.victims.len() > 1));
}

fn run_all(scn: &Scenario, seeds: u64) -> Vec<MissionReport> {
    let plans = Plans::solve(scn).unwrap();
    let prepared = std::sync::Arc::new(Prepared::new(scn, &plans));
    assert!(
        prepared.coordination().is_some(),
        "{:?}",
        prepared.coordination_error()
    );
    run_seeds(scn, &plans, &prepared, 1..=seeds, None)
}

#[test]
fn three_robots_ten_victims_on_real_maps() {
    for map in ["ros/fetch_4_26_15/4_26_15.yaml", "movingai/den520d.map"] {
        let path = common::maps_dir().join(map);
        assert!(path.exists(), "missing vendored map {map}");
        let scn = layout(&path, 3, 10, "");
        for r in run_all(&scn, 3) {
            assert_rescued_all(&scn, &r);
        }
    }
}

/// The map of a generated family floor, written to a temporary folder.
fn family_map(
    family: rescue_sim::generate::family::Family,
    seed: u64,
) -> (common::TempDir, std::path::PathBuf) {
    let g = rescue_sim::generate::family::generate(family, seed, 4).unwrap();
    let dir = common::tempdir().unwrap();
    let path = dir.path().join(&g.map_file);
    std::fs::write(&path, &g.map_text).unwrap();
    (dir, path)
}

#[test]
fn three_robots_ten_victims_on_generated_floors() {
    use rescue_sim::generate::family::Family;
    for family in [Family::Rooms, Family::Warehouse, Family::Crowd] {
        for seed in [3, 11] {
            let (_dir, map) = family_map(family, seed);
            let scn = layout(&map, 3, 10, "");
            for r in run_all(&scn, 2) {
                assert_rescued_all(&scn, &r);
            }
        }
    }
}

/// The scenario with its `[tasks]` table replaced by `tasks`.
fn with_tasks(scn_map: &std::path::Path, robots: usize, victims: usize, tasks: &str) -> Scenario {
    let toml = auto_scenario_toml(
        scn_map,
        &scn_map.display().to_string(),
        &AutoLayout {
            robots,
            victims: Some(victims),
            exits: 2,
            ..Default::default()
        },
    )
    .unwrap()
    .replace("[tasks]\nassignment = \"optimal\"\n", tasks);
    let dir = common::tempdir().unwrap();
    let file = dir.path().join("tasks.toml");
    std::fs::write(&file, toml).unwrap();
    Scenario::load(&file).unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn optimal_first_round_is_never_worse_than_greedy_and_missions_compare() {
    use rescue_sim::generate::family::Family;
    for seed in [3, 5, 8] {
        let (_dir, map) = family_map(Family::Rooms, seed);
        let mut rounds = Vec::new();
        let mut missions = Vec::new();
        for rule in ["optimal", "greedy"] {
            for objective in ["makespan", "sum_of_times"] {
                let scn = with_tasks(
                    &map,
                    3,
                    10,
                    &format!("[tasks]\nassignment = \"{rule}\"\nobjective = \"{objective}\"\n"),
                );
                let plans = Plans::solve(&scn).unwrap();
                // The first round's objective, from the same costs the mission uses.
                let victim_cells: Vec<usize> = scn
                    .victims
                    .iter()
                    .map(|v| rescue_sim::tasks::cell_of(&scn, v.position))
                    .collect();
                let free: Vec<rescue_sim::tasks::FreeRobot> = scn
                    .robots
                    .iter()
                    .enumerate()
                    .map(|(k, r)| {
                        rescue_sim::tasks::FreeRobot::at(
                            k,
                            rescue_sim::tasks::cell_of(&scn, r.start),
                            1,
                        )
                    })
                    .collect();
                let pool: Vec<usize> = (0..scn.victims.len()).collect();
                let prio = vec![0; scn.victims.len()];
                let round = rescue_sim::tasks::plan_round(
                    &plans.victims,
                    &plans.exits,
                    &[],
                    &victim_cells,
                    &prio,
                    &free,
                    &pool,
                    rescue_sim::tasks::rule(&scn.tasks),
                );
                rounds.push((rule, objective, round.makespan_m, round.sum_of_times_m));
                let r = run_all(&scn, 1).remove(0);
                assert_rescued_all(&scn, &r);
                missions.push((rule, objective, r.makespan_s.unwrap(), r.sum_of_times_s));
            }
        }
        // Same objective: optimal's round value <= greedy's.
        let get =
            |rule: &str, obj: &str| rounds.iter().find(|x| x.0 == rule && x.1 == obj).unwrap();
        assert!(
            get("optimal", "makespan").2 <= get("greedy", "makespan").2 + 1e-6,
            "{rounds:?}"
        );
        assert!(
            get("optimal", "sum_of_times").3 <= get("greedy", "sum_of_times").3 + 1e-6,
            "{rounds:?}"
        );
        eprintln!("seed {seed}: rounds {rounds:?}\n  missions {missions:?}");
    }
}

#[test]
fn capacity_two_carries_two_victims_in_one_trip() {
    use rescue_sim::generate::family::Family;
    let (_dir, map) = family_map(Family::Crowd, 3);
    let toml = auto_scenario_toml(
        &map,
        &map.display().to_string(),
        &AutoLayout {
            robots: 2,
            victims: Some(6),
            exits: 2,
            ..Default::default()
        },
    )
    .unwrap()
    .replace(
        "[[robots]]\nname = \"r1\"\n",
        "[[robots]]\nname = \"r1\"\ncapacity = 2\n",
    )
    .replace(
        "[[robots]]\nname = \"r2\"\n",
        "[[robots]]\nname = \"r2\"\ncapacity = 2\n",
    );
    let dir = common::tempdir().unwrap();
    let file = dir.path().join("cap.toml");
    std::fs::write(&file, toml).unwrap();
    let scn = Scenario::load(&file).unwrap();
    assert!(scn.robots.iter().all(|r| r.capacity == 2));
    let plans = Plans::solve(&scn).unwrap();
    let mut rec = rescue_sim::sim::MemoryRecorder::default();
    let r = rescue_sim::sim::Mission::new(&scn, &plans, Default::default()).run(&mut rec);
    assert_rescued_all(&scn, &r);
    // Some exit carried two victims out at once.
    let mut by_time: std::collections::HashMap<String, usize> = Default::default();
    for v in &r.victims {
        *by_time
            .entry(format!(
                "{}@{:.3}",
                v.rescued_by.as_ref().unwrap(),
                v.rescue_time_s.unwrap()
            ))
            .or_default() += 1;
    }
    assert!(by_time.values().any(|&c| c == 2), "{by_time:?}");
    assert!(by_time.values().all(|&c| c <= 2));
}

#[test]
fn higher_priority_victims_are_rescued_first() {
    use rescue_sim::generate::family::Family;
    let (_dir, map) = family_map(Family::Rooms, 5);
    let base = layout(&map, 1, 4, "");
    // The victim the optimal rule takes last with equal priorities gets the highest priority.
    let r0 = run_all(&base, 1).remove(0);
    assert_rescued_all(&base, &r0);
    let last = r0.robots[0].victims.last().unwrap().clone();
    let toml = auto_scenario_toml(
        &map,
        &map.display().to_string(),
        &AutoLayout {
            robots: 1,
            victims: Some(4),
            exits: 2,
            ..Default::default()
        },
    )
    .unwrap()
    .replace(
        &format!("[[victims]]\nname = \"{last}\"\n"),
        &format!("[[victims]]\nname = \"{last}\"\npriority = 5\n"),
    );
    let dir = common::tempdir().unwrap();
    let file = dir.path().join("prio.toml");
    std::fs::write(&file, toml).unwrap();
    let scn = Scenario::load(&file).unwrap();
    assert!(scn.victims.iter().any(|v| v.priority == 5));
    let r = run_all(&scn, 1).remove(0);
    assert_rescued_all(&scn, &r);
    assert_eq!(r.robots[0].victims[0], last, "{:?}", r.robots[0].victims);
}

#[test]
fn assignment_missions_are_deterministic() {
    use rescue_sim::generate::family::Family;
    let (_dir, map) = family_map(Family::Warehouse, 7);
    let scn = layout(&map, 3, 10, "");
    let mut a = run_all(&scn, 2);
    let mut b = run_all(&scn, 2);
    for r in a.iter_mut().chain(b.iter_mut()) {
        r.wall_time_s = 0.0;
    }
    assert_eq!(a, b);
}
