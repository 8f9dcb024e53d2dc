//! Planned coordination on real maps with the showcase's automatic layout (the robots gather at
//! the most open spot, victims spread by farthest-point sampling, two exits), as a new user lays
//! out a floor they bring.

mod common;

use rescue_sim::generate::auto::{auto_scenario_toml, AutoLayout};
use rescue_sim::plans::Plans;
use rescue_sim::scenario::Scenario;
use rescue_sim::sim::{run_seeds, Prepared};

fn auto(map: &str, robots: usize) -> Scenario {
    let path = common::maps_dir().join(map);
    let toml = auto_scenario_toml(
        &path,
        &path.display().to_string(),
        &AutoLayout {
            robots,
            exits: 2,
            ..Default::default()
        },
    )
    .unwrap_or_else(|e| panic!("{map}: {e}"));
    let dir = common::tempdir().unwrap();
    let file = dir.path().join("auto.toml");
    std::fs::write(&file, toml).unwrap();
    Scenario::load(&file).unwrap_or_else(|e| panic!("{map}: {e}"))
}

fn assert_completes(map: &str, robots: usize, seeds: u64) {
    let scn = auto(map, robots);
    let plans = Plans::solve(&scn).unwrap();
    let prepared = std::sync::Arc::new(Prepared::new(&scn, &plans));
    assert!(
        prepared.coordination().is_some(),
        "{map}: {:?}",
        prepared.coordination_error()
    );
    let reports = run_seeds(&scn, &plans, &prepared, 1..=seeds, None);
    for r in reports {
        assert!(
            r.success && !r.deadlock && r.robot_contacts == 0 && r.wall_contacts() == 0,
            "{map} with {robots} robots, seed {}: {:?}",
            r.seed,
            r.failure
        );
    }
}

#[test]
fn sixteen_robots_on_den520d() {
    assert_completes("movingai/den520d.map", 16, 2);
}

#[test]
fn eight_robots_on_den312d_and_brc202d() {
    assert_completes("movingai/den312d.map", 8, 2);
    assert_completes("movingai/brc202d.map", 8, 1);
}

#[test]
fn eight_robots_on_the_fetch_office() {
    assert_completes("ros/fetch_4_26_15/4_26_15.yaml", 8, 2);
}
