//! Missions with fewer robots than victims: assignment rounds, repeated trips, on generated
//! floors and on real maps, with every victim out, no contact, and reports that add up.

mod common;

use rescue_sim::scenario::auto::{auto_scenario_toml, AutoLayout};
use rescue_sim::scenario::{Plans, Scenario};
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
        if !path.exists() {
            panic!("missing vendored map {map}");
        }
        let scn = layout(&path, 3, 10, "");
        for r in run_all(&scn, 3) {
            assert_rescued_all(&scn, &r);
        }
    }
}
