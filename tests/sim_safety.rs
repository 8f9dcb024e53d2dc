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
