//! The collision monitor: with it on (the default), actuation noise at the paper's slip figure
//! doubled and heading noise of 90 degrees touch no wall and no robot on the paper map.

use rescue_sim::plans::Plans;
use rescue_sim::scenario::{NoiseConfig, Scenario};
use rescue_sim::sim::{run_seeds, Prepared};

fn contacts(noise: NoiseConfig, safety: bool, seeds: u64) -> (u32, u32, usize) {
    let mut scn = Scenario::paper().expect("paper");
    scn.sim.safety = safety;
    let plans = Plans::solve(&scn).expect("plans");
    let prepared = std::sync::Arc::new(Prepared::new(&scn, &plans));
    let reports = run_seeds(&scn, &plans, &prepared, 1..=seeds, Some(noise));
    let walls = reports
        .iter()
        .flat_map(|r| &r.robots)
        .map(|x| x.wall_contacts)
        .sum();
    let robots = reports.iter().map(|r| r.robot_contacts).sum();
    let ok = reports.iter().filter(|r| r.success).count();
    (walls, robots, ok)
}

#[test]
fn slip_noise_touches_nothing_with_the_monitor() {
    let (w, r, ok) = contacts(NoiseConfig::Slip { p: 0.2 }, true, 60);
    assert_eq!((w, r, ok), (0, 0, 60));
}

#[test]
fn heading_noise_of_90_degrees_touches_nothing_with_the_monitor() {
    let noise = NoiseConfig::Gaussian {
        speed_sigma: 0.1,
        heading_sigma_deg: 90.0,
    };
    let (w, r, ok) = contacts(noise, true, 40);
    assert_eq!((w, r, ok), (0, 0, 40));
}

#[test]
fn without_the_monitor_slip_noise_does_touch_walls() {
    // The edge of the guarantee: the same noise without the monitor is not safe, so the test
    // above measures the monitor and not an easy map.
    let (w, _, _) = contacts(NoiseConfig::Slip { p: 0.2 }, false, 30);
    assert!(w > 0);
}

fn rooms_with_heavy_noise(replan_deviation: f64) -> (Scenario, Plans) {
    let g =
        rescue_sim::generate::family::generate(rescue_sim::generate::family::Family::Rooms, 5, 8)
            .expect("layout");
    let mut scn = g.scenario().expect("scenario");
    scn.sim.noise = NoiseConfig::Gaussian {
        speed_sigma: 0.1,
        heading_sigma_deg: 90.0,
    };
    scn.sim.replan_deviation = replan_deviation;
    let plans = Plans::solve(&scn).expect("plans");
    (scn, plans)
}

/// Regression: the monitor let discs come within 0.02 m, where Rapier already reports a contact
/// (its prediction distance); eight robots under 90-degree heading noise touched in 9 of 10 runs.
#[test]
fn heading_noise_of_90_degrees_on_a_crowded_floor_touches_nothing() {
    let (scn, plans) = rooms_with_heavy_noise(1000.0);
    let prepared = std::sync::Arc::new(Prepared::new(&scn, &plans));
    for r in run_seeds(&scn, &plans, &prepared, 1..=6, None) {
        assert!(r.success, "seed {}: {:?}", r.seed, r.failure);
        assert_eq!(
            (r.robot_contacts, r.wall_contacts()),
            (0, 0),
            "seed {}",
            r.seed
        );
    }
}

/// Robots pushed off their routes make the coordinator plan them again from where they stand;
/// with a 5 cm tolerance that happens all the time, and the missions still end without contact.
#[test]
fn robots_off_their_routes_are_planned_again() {
    let (scn, plans) = rooms_with_heavy_noise(0.05);
    let mut rec = rescue_sim::viz::MemoryRecorder::default();
    let r = rescue_sim::sim::Mission::new(&scn, &plans, rescue_sim::sim::MissionOptions::default())
        .run(&mut rec);
    let replans = rec
        .events
        .iter()
        .filter(|e| matches!(e.kind, rescue_sim::sim::EventKind::Replanned { .. }))
        .count();
    assert!(replans > 10, "only {replans} replans");
    assert!(r.success, "{:?}", r.failure);
    assert_eq!((r.robot_contacts, r.wall_contacts()), (0, 0));
}

/// The wall queries the collision monitor reads see walls as soon as they exist: right after
/// the world is built and right after `set_walls` replaced them, before any physics step.
#[test]
fn wall_queries_see_rebuilt_walls_before_the_next_step() {
    use rescue_sim::sim::safety;
    use rescue_sim::sim::world::World;
    let border = vec![[0.0, 0.0, 30.0, 1.0], [0.0, 5.0, 30.0, 6.0]];
    let mut w = World::with_walls(border.clone(), 1.0 / 60.0);
    let p = [12.9, 3.0];
    // Before any step: the nearest wall is the border, 2 m below the centre.
    assert!(
        (w.wall_distance(p) - 2.0).abs() < 1e-5,
        "{}",
        w.wall_distance(p)
    );
    // Rubble 0.9 m to the left of the centre, i.e. 0.1 m from a 0.8 m disc.
    let mut walls = border.clone();
    walls.push([9.0, 1.0, 12.0, 5.0]);
    w.set_walls(walls);
    assert!(
        (w.wall_distance(p) - 0.9).abs() < 1e-5,
        "{}",
        w.wall_distance(p)
    );
    let v = safety::limit(&w, p, 0.8, [-1.2, 0.3], 0.1, &[]);
    assert!(
        v[0] > -0.3,
        "the monitor let the disc drive into the new wall: {v:?}"
    );
    // Another rebuild, elsewhere: the rubble beside the disc is still seen.
    let mut again = border;
    again.push([9.0, 1.0, 12.0, 5.0]);
    again.push([20.0, 3.0, 25.0, 4.0]);
    w.set_walls(again);
    assert!(
        (w.wall_distance(p) - 0.9).abs() < 1e-5,
        "{}",
        w.wall_distance(p)
    );
    let v = safety::limit(&w, p, 0.8, [-1.2, 0.3], 0.1, &[]);
    assert!(v[0] > -0.3, "after a second rebuild: {v:?}");
}

/// The mission that found it: a collapse rebuilt the walls while a robot stood 0.09 m from
/// rubble, and the robot touched it in the next tick (tests/data/regressions). Since the round
/// fallback (everyone out when a round's trips admit no joint plan) the mission runs another
/// way and succeeds; the test above pins the cause itself.
#[test]
fn walls_rebuilt_mid_mission_stay_untouched() {
    use rescue_sim::sim::{Mission, MissionOptions, NoopRecorder};
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/regressions/dead-end-403-events.toml");
    let scn = Scenario::load(&path).unwrap_or_else(|e| panic!("{e}"));
    let plans = Plans::solve(&scn).expect("plans");
    let r = Mission::new(&scn, &plans, MissionOptions::default()).run(&mut NoopRecorder);
    assert_eq!(r.wall_contacts(), 0, "{:?}", r.events);
    assert_eq!(r.robot_contacts, 0);
    assert!(!r.deadlock);
    assert!(r.success, "{:?} {:?}", r.failure, r.events);
}
