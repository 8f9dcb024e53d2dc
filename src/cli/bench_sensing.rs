//! `rescue-sim bench sensing`: the lidar's rays, the belief map's scan update, and missions
//! with every robot's lidar on against the same missions without.

use std::time::Instant;

use rescue_sim::generate::floors::rooms_and_doors;
use rescue_sim::map::{Cell, OccupancyGrid};
use rescue_sim::plans::Plans;
use rescue_sim::scenario::{Scenario, SensingConfig};
use rescue_sim::sensing::{cast_walls, BeliefMap, Disc, Lidar, LogOdds, Scan};
use rescue_sim::sim::{Mission, MissionOptions};
use rescue_sim::viz::NoopRecorder;

/// Free cell centres of `grid`, every `stride`-th (deterministic origins for rays).
fn origins(grid: &OccupancyGrid, n: usize) -> Vec<[f64; 2]> {
    let free: Vec<usize> = (0..grid.len())
        .filter(|&i| grid.cells()[i] == Cell::Free)
        .collect();
    let stride = (free.len() / n).max(1);
    free.iter()
        .step_by(stride)
        .take(n)
        .map(|&i| grid.cell_center(grid.cell_of(i)))
        .collect()
}

/// Nanoseconds a ray (best of 3 passes over 360 rays from each of 300 origins).
fn ns_per_ray(grid: &OccupancyGrid, range: f64) -> (f64, f64) {
    let starts = origins(grid, 300);
    let dirs: Vec<[f64; 2]> = (0..360)
        .map(|k| {
            let a = (k as f64).to_radians();
            [a.cos(), a.sin()]
        })
        .collect();
    let mut best = f64::INFINITY;
    let mut mean_len = 0.0;
    for _ in 0..3 {
        let t = Instant::now();
        let mut sum = 0.0;
        for o in &starts {
            for d in &dirs {
                sum += cast_walls(grid, false, *o, *d, range).unwrap_or(range);
            }
        }
        let n = (starts.len() * dirs.len()) as f64;
        best = best.min(t.elapsed().as_secs_f64() * 1e9 / n);
        mean_len = sum / n;
    }
    (best, mean_len)
}

/// Microseconds a scan (360 beams: the walls, the noise, the cells each beam crossed) and its
/// belief update, medians over 200 origins.
fn us_per_scan_and_update(grid: &OccupancyGrid, cfg: SensingConfig) -> (f64, f64) {
    let mut lidar = Lidar::new(cfg);
    let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(1);
    let mut scan_times = Vec::new();
    let scans: Vec<Scan> = origins(grid, 200)
        .into_iter()
        .map(|o| {
            let mut s = Scan::default();
            let disc = Disc {
                robot: 0,
                center: o,
                radius: 0.8,
            };
            // Once to warm the buffers, then timed.
            lidar.scan_into(grid, false, &disc, 0.0, 0.0, &[], &mut rng, &mut s);
            let t = Instant::now();
            lidar.scan_into(grid, false, &disc, 0.0, 0.0, &[], &mut rng, &mut s);
            scan_times.push(t.elapsed().as_secs_f64() * 1e6);
            s
        })
        .collect();
    let mut belief = BeliefMap::unknown(grid, LogOdds::default());
    let mut times: Vec<f64> = scans
        .iter()
        .map(|s| {
            let t = Instant::now();
            std::hint::black_box(belief.integrate(s));
            t.elapsed().as_secs_f64() * 1e6
        })
        .collect();
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    (median(&mut scan_times), median(&mut times))
}

/// Median real-time factor of `seeds` missions of `scn`, and the successes.
fn rtf(scn: &Scenario, plans: &Plans, seeds: u64) -> (f64, usize) {
    let mut r: Vec<f64> = Vec::new();
    let mut ok = 0;
    for seed in 1..=seeds {
        let rep = Mission::new(
            scn,
            plans,
            MissionOptions {
                seed: Some(seed),
                ..Default::default()
            },
        )
        .run(&mut NoopRecorder);
        r.push(rep.sim_time_s / rep.wall_time_s);
        ok += rep.success as usize;
    }
    r.sort_by(f64::total_cmp);
    (r[r.len() / 2], ok)
}

/// The sensing tables.
pub fn sensing(quick: bool, den: Option<Scenario>) -> anyhow::Result<()> {
    let cfg = SensingConfig::default();
    println!("## Sensing: the lidar and the belief map\n");
    println!(
        "Rays: 360 from each of 300 free cells, {} m range, best of 3 passes (`cast_walls`, \
         the walls only). A scan: {} beams from one of 200 free cells, walls, noise and the \
         cells each beam crossed (one traversal a beam), then its belief update (OctoMap's \
         rule, each cell once a scan); medians over the 200.\n",
        cfg.range_m, cfg.beams
    );
    println!("| floor | cells | ns a ray | mean range m | us a scan | us its update | us both |");
    println!("|---|---|---|---|---|---|---|");
    let rooms = rooms_and_doors(256, 256, 9, 2, 1.0, 1);
    let mut floors = vec![("rooms and doors 256 x 256, 1 m cells".to_string(), rooms)];
    if let Some(d) = &den {
        floors.push(("den520d, 1 m cells".to_string(), d.grid.clone()));
    }
    for (name, g) in &floors {
        let (ns, len) = ns_per_ray(g, cfg.range_m);
        let (scan, update) = us_per_scan_and_update(g, cfg);
        println!(
            "| {name} | {} | {ns:.1} | {len:.2} | {scan:.1} | {update:.1} | {:.1} |",
            g.len(),
            scan + update
        );
    }
    println!();
    println!("Missions with every robot's default lidar ({} beams, {} Hz) against the same missions without (median real-time factor, headless; the runs are the same bit for bit: sensing has its own random stream).\n", cfg.beams, cfg.rate_hz);
    println!("| scenario | robots | seeds | RTF without | RTF with lidar | successes |");
    println!("|---|---|---|---|---|---|");
    let seeds = if quick { 3 } else { 10 };
    let mut cases = vec![("paper".to_string(), Scenario::paper()?)];
    if let Some(d) = den {
        cases.push(("den520d (auto layout, 2 exits)".to_string(), d));
    }
    for (name, scn) in cases {
        let plans = Plans::solve(&scn)?;
        let (without, ok1) = rtf(&scn, &plans, seeds);
        let mut with = scn.clone();
        with.sensing = Some(cfg);
        let (lidar, ok2) = rtf(&with, &plans, seeds);
        println!(
            "| {name} | {} | {seeds} | {without:.0} | {lidar:.0} | {ok1}/{seeds}, {ok2}/{seeds} |",
            scn.robots.len()
        );
    }
    println!();
    Ok(())
}
