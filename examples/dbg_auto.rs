fn main() {
    let a: Vec<String> = std::env::args().collect();
    let layout = rescue_sim::scenario::auto::AutoLayout {
        robots: a[2].parse().unwrap(),
        exits: a.get(3).map_or(1, |s| s.parse().unwrap()),
        ..Default::default()
    };
    let p = std::path::Path::new(&a[1]);
    print!(
        "{}",
        rescue_sim::scenario::auto::auto_scenario_toml(
            p,
            &std::fs::canonicalize(p).unwrap().display().to_string(),
            &layout
        )
        .unwrap()
    );
}
