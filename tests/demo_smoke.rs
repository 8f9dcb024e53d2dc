//! Smoke tests of the demos: every expected file exists, is non-empty, and PNGs decode.
mod common;

use std::path::Path;

use rescue_sim::app::demo::{paper_demo, showcase, DemoOptions, ShowcaseOptions};

fn assert_files(dir: &Path, names: &[&str]) {
    for n in names {
        let p = dir.join(n);
        let len = std::fs::metadata(&p)
            .unwrap_or_else(|e| panic!("{}: {e}", p.display()))
            .len();
        assert!(len > 0, "{} is empty", p.display());
        if n.ends_with(".png") {
            let img = image::open(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
            assert!(img.width() > 100 && img.height() > 100, "{n} is tiny");
        }
    }
}

#[test]
fn paper_demo_quick_writes_every_file() {
    let tmp = common::tempdir().unwrap();
    let s = paper_demo(
        tmp.path(),
        &DemoOptions {
            quick: true,
            time_limit: Some(20.0),
            ..Default::default()
        },
    )
    .unwrap();
    let names = [
        "paper.rrd",
        "fig4_inflated_map.png",
        "fig5_final_positions.png",
        "fig6_paths_v1.png",
        "fig7_paths_v2.png",
        "fig8_value_v1.png",
        "fig9_value_v2.png",
        "fig10_value_exit.png",
        "summary.md",
    ];
    assert_files(tmp.path(), &names);
    let listed: Vec<&str> = s.files.iter().map(|f| f.name.as_str()).collect();
    assert_eq!(listed, names);
    assert!(s.epsilon.is_empty() && s.models.is_empty());
    assert!(s.fig6.starts.iter().any(|st| st.position == [81.0, 22.0]));
}

#[test]
fn showcase_office_writes_every_file() {
    let tmp = common::tempdir().unwrap();
    let s = showcase(
        tmp.path(),
        &ShowcaseOptions {
            time_limit: Some(20.0),
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(s.report.robots.len(), 4);
    assert_files(tmp.path(), &["office.rrd", "office_trajectories.png"]);
}

/// An exploring scenario's showcase also writes the explored share against time for both
/// strategies (a line of each colour), and its trajectory figure is drawn on the team's map
/// (cells never seen, grey, are left after 30 s).
#[test]
fn showcase_of_an_exploring_scenario_draws_both_strategies_and_the_belief() {
    let tmp = common::tempdir().unwrap();
    let scn = Path::new(env!("CARGO_MANIFEST_DIR")).join("maps/office_explore.toml");
    showcase(
        tmp.path(),
        &ShowcaseOptions {
            scenario: Some(scn),
            time_limit: Some(30.0),
            ..Default::default()
        },
    )
    .unwrap();
    assert_files(
        tmp.path(),
        &[
            "office_explore.rrd",
            "office_explore_trajectories.png",
            "office_explore_explored.png",
        ],
    );
    let count = |name: &str, rgb: [u8; 3]| {
        let img = image::open(tmp.path().join(name)).unwrap().to_rgb8();
        img.pixels().filter(|p| p.0 == rgb).count()
    };
    use rescue_sim::viz::figures::palette;
    for k in 0..2 {
        let n = count("office_explore_explored.png", palette(k));
        assert!(n > 500, "series {k}: {n} pixels");
    }
    let grey = count("office_explore_trajectories.png", [150, 150, 150]);
    assert!(grey > 1000, "{grey} grey pixels: no unknown cells drawn");
}

#[test]
fn showcase_on_a_map_writes_an_editable_scenario() {
    let map = Path::new(env!("CARGO_MANIFEST_DIR")).join("maps/office.txt");
    let tmp = common::tempdir().unwrap();
    let s = showcase(
        tmp.path(),
        &ShowcaseOptions {
            map: Some(map),
            time_limit: Some(20.0),
            ..Default::default()
        },
    )
    .unwrap();
    assert_files(
        tmp.path(),
        &["scenario.toml", "scenario.rrd", "scenario_trajectories.png"],
    );
    rescue_sim::scenario::Scenario::load(&s.scenario).unwrap();
}

#[test]
fn bad_time_limit_is_an_error_not_a_panic() {
    let tmp = common::tempdir().unwrap();
    let e = paper_demo(
        tmp.path(),
        &DemoOptions {
            quick: true,
            time_limit: Some(-1.0),
            ..Default::default()
        },
    );
    assert!(e.is_err());
}
