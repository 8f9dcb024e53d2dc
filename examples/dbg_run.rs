//! Development aid: runs a scenario headless and renders its trajectories to a PNG.
use rescue_sim::scenario::*;
use rescue_sim::sim::*;
use rescue_sim::viz::figures::*;
use rescue_sim::viz::*;
fn main() {
    let a: Vec<String> = std::env::args().collect();
    let scn = Scenario::load(std::path::Path::new(&a[1])).unwrap();
    let seed: u64 = a.get(3).map_or(1, |s| s.parse().unwrap());
    let plans = Plans::solve(&scn).unwrap();
    let mut rec = MemoryRecorder::default();
    let rep = Mission::new(
        &scn,
        &plans,
        MissionOptions {
            seed: Some(seed),
            ..Default::default()
        },
    )
    .run(&mut rec);
    println!("success {} {:?}", rep.success, rep.failure);
    let mut f = plots::inflated_map_figure(&scn, &format!("{} seed {seed}", scn.name));
    for k in 0..scn.robots.len() {
        let t = rec.trajectory(k);
        if let Some(&last) = t.last() {
            f.markers.push(Marker {
                label: format!("{} end", scn.robots[k].name),
                pos: last,
                color: palette(k),
                shape: MarkerShape::Circle { radius_m: 0.8 },
                show_in_legend: false,
            });
        }
        f.trajectories.push(Trajectory {
            label: scn.robots[k].name.clone(),
            color: palette(k),
            points: t,
            width_px: 2,
        });
    }
    if let Some(z) = a.get(4) {
        let v: Vec<f64> = z.split(',').map(|s| s.parse().unwrap()).collect();
        let _ = v; // zoom not supported by MapFigure; whole map drawn
    }
    f.render_png(std::path::Path::new(&a[2])).unwrap();
}
