//! The collision monitor: with it on (the default), actuation noise at the paper's slip figure
//! doubled and heading noise of 90 degrees touch no wall and no robot on the paper map.

use rescue_sim::scenario::{NoiseConfig, Plans, Scenario};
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
        rescue_sim::scenario::family::generate(rescue_sim::scenario::family::Family::Rooms, 5, 8)
            .expect("layout");
    let mut scn = Scenario::from_generated(&g).expect("scenario");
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
