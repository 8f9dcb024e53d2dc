//! `rescue-sim bench explore`: rescue in a building the team does not know, the strategies side
//! by side on the same floors and seeds (docs/exploration.md): (a) the known-map mission (the
//! oracle: the same floor, robots and victims, everything known), (b) `strategy = "nearest"`,
//! (c) `"coordinated"`, each from nothing (`prior = "none"`) and from a damaged floor plan
//! (`generate --damage`), on the generated families with 1 to 16 robots and on real maps.

use std::time::Instant;

use rayon::prelude::*;

use rescue_sim::generate::auto::{auto_scenario_toml, AutoLayout};
use rescue_sim::generate::family::{generate_exploring, Explore, Family};
use rescue_sim::plans::Plans;
use rescue_sim::scenario::Scenario;
use rescue_sim::sim::{Mission, MissionOptions, MissionReport};
use rescue_sim::viz::NoopRecorder;

/// One mission's scenario, with its row and the strategy it stands for.
struct Case {
    row: String,
    arm: Arm,
    scn: Scenario,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Arm {
    Oracle,
    Nearest,
    Coordinated,
}

/// What one mission gave.
struct Outcome {
    row: String,
    arm: Arm,
    report: MissionReport,
    wall_s: f64,
}

/// The three arms of a floor: its exploring TOML (which ends with the `[knowledge]` section)
/// with each strategy, and without `[knowledge]` for the oracle (on the true map).
fn arms(
    row: &str,
    toml: &str,
    load: &dyn Fn(&str) -> anyhow::Result<Scenario>,
) -> anyhow::Result<Vec<Case>> {
    let known = match toml.find("\n[knowledge]") {
        Some(at) => &toml[..at],
        None => anyhow::bail!("{row}: no [knowledge] section"),
    };
    let mut out = vec![Case {
        row: row.to_string(),
        arm: Arm::Oracle,
        scn: load(known)?,
    }];
    for (arm, s) in [(Arm::Nearest, "nearest"), (Arm::Coordinated, "coordinated")] {
        out.push(Case {
            row: row.to_string(),
            arm,
            scn: load(&format!("{toml}strategy = \"{s}\"\n"))?,
        });
    }
    Ok(out)
}

/// The family cases: each family, robot count and seed, from nothing and damaged.
fn family_cases(quick: bool) -> anyhow::Result<Vec<Case>> {
    let counts: &[usize] = if quick { &[2, 4] } else { &[1, 2, 4, 8, 16] };
    let seeds: &[u64] = if quick { &[31] } else { &[31, 32] };
    let mut cases = Vec::new();
    for kind in [
        Family::Rooms,
        Family::Corridor,
        Family::Warehouse,
        Family::Crowd,
    ] {
        for &n in counts {
            for &seed in seeds {
                for (explore, prior) in [(Explore::Unknown, "none"), (Explore::Damaged, "damaged")]
                {
                    let g = generate_exploring(kind, seed, n, explore)?;
                    let row = format!("{} n={n} {prior}", kind.name());
                    let load = |toml: &str| -> anyhow::Result<Scenario> {
                        let mut g2 = g.clone();
                        g2.toml = toml.to_string();
                        if !toml.contains("[knowledge]") {
                            // The oracle knows the true building: no prior to give.
                            g2.prior = None;
                        }
                        Ok(g2.scenario()?)
                    };
                    cases.extend(arms(&row, &g.toml, &load)?);
                }
            }
        }
    }
    Ok(cases)
}

/// A real map's cases: the automatic layout with `n` robots and as many victims, from nothing.
fn map_cases(label: &str, map: &std::path::Path, n: usize) -> anyhow::Result<Vec<Case>> {
    let abs = std::fs::canonicalize(map)?;
    let toml = auto_scenario_toml(
        map,
        &abs.display().to_string(),
        &AutoLayout {
            robots: n,
            victims: Some(n),
            exits: 2,
            ..Default::default()
        },
    )?;
    // Searching takes longer than driving to known victims: four times the layout's limit.
    let toml = match toml.find("time_limit = ") {
        Some(at) => {
            let end = at + toml[at..].find('\n').unwrap_or(toml.len() - at);
            let limit: f64 = toml[at + 13..end].trim().parse()?;
            format!(
                "{}time_limit = {:.0}{}",
                &toml[..at],
                4.0 * limit,
                &toml[end..]
            )
        }
        None => toml,
    };
    let toml = format!("{toml}\n[knowledge]\nprior = \"none\"\n");
    let dir = std::env::temp_dir();
    let load = |text: &str| -> anyhow::Result<Scenario> {
        let tmp = dir.join(format!(
            "rescue-sim-bench-explore-{}-{label}-{n}.toml",
            std::process::id()
        ));
        std::fs::write(&tmp, text)?;
        let scn = Scenario::load(&tmp);
        let _ = std::fs::remove_file(&tmp);
        Ok(scn?)
    };
    arms(&format!("{label} n={n} none"), &toml, &load)
}

fn run(c: &Case) -> Outcome {
    let t = Instant::now();
    let report = match Plans::solve(&c.scn) {
        Ok(plans) => Mission::new(&c.scn, &plans, MissionOptions::default()).run(&mut NoopRecorder),
        Err(e) => MissionReport {
            scenario: c.scn.name.clone(),
            failure: Some(format!("plans: {e}")),
            ..Default::default()
        },
    };
    Outcome {
        row: c.row.clone(),
        arm: c.arm,
        report,
        wall_s: t.elapsed().as_secs_f64(),
    }
}

fn median(mut v: Vec<f64>) -> Option<f64> {
    v.retain(|x| x.is_finite());
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let m = v.len() / 2;
    Some(if v.len() % 2 == 1 {
        v[m]
    } else {
        0.5 * (v[m - 1] + v[m])
    })
}

fn fmt(x: Option<f64>, digits: usize) -> String {
    x.map_or("-".into(), |v| format!("{v:.digits$}"))
}

/// `rescue-sim bench explore`: the table of every row, then the ratios.
pub fn explore(quick: bool, maps: Option<&std::path::Path>) -> anyhow::Result<()> {
    let mut cases = family_cases(quick)?;
    if let Some(dir) = maps {
        let den = dir.join("movingai/den520d.map");
        let willow = dir.join("ros/willow_full_navigation_stage/willow-full.yaml");
        for n in if quick { vec![4] } else { vec![4, 8] } {
            if den.is_file() {
                cases.extend(map_cases("den520d", &den, n)?);
            }
        }
        // Willow's open area near its most open spot holds four robots 3 m apart.
        if willow.is_file() && !quick {
            cases.extend(map_cases("willow_full", &willow, 4)?);
        }
    }
    let office = std::path::Path::new("maps/office.txt");
    if office.is_file() {
        cases.extend(map_cases("office", office, 4)?);
    }
    let t = Instant::now();
    let outcomes: Vec<Outcome> = cases.par_iter().map(run).collect();
    let total = t.elapsed().as_secs_f64();
    println!("## Exploration (bench explore)\n");
    println!(
        "{} missions in {total:.0} s on {} threads. Each row: the same floors and seeds for the three arms; medians over the seeds. \
         oracle = the known-map mission (same floor, robots, victims); nearest / coordinated = `[knowledge]` with that strategy. \
         t90 = first second at which 90 % of the reachable free cells were seen. makespan = last victim out.\n",
        outcomes.len(),
        rayon::current_num_threads()
    );
    println!("| row | ok (oracle / nearest / coord) | contacts | oracle makespan s | nearest makespan s | coord makespan s | nearest t90 s | coord t90 s | coord / nearest t90 | coord / oracle makespan | RTF coord |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|");
    // Each row once, in the order of its first mission: a row's seeds are not adjacent in
    // `cases` (seed 31 from nothing, damaged, then seed 32), so a `dedup` printed every row
    // of the full suite, and its failures, twice.
    let mut rows: Vec<String> = Vec::new();
    for o in &outcomes {
        if !rows.contains(&o.row) {
            rows.push(o.row.clone());
        }
    }
    let mut failures = Vec::new();
    let mut ratios: Vec<(String, Option<f64>, Option<f64>)> = Vec::new();
    for row in &rows {
        let of = |arm: Arm| -> Vec<&Outcome> {
            outcomes
                .iter()
                .filter(|o| &o.row == row && o.arm == arm)
                .collect()
        };
        let (o, n, c) = (of(Arm::Oracle), of(Arm::Nearest), of(Arm::Coordinated));
        let ok = |v: &[&Outcome]| v.iter().filter(|x| x.report.success).count();
        let contacts: u32 = o
            .iter()
            .chain(&n)
            .chain(&c)
            .map(|x| {
                x.report.robot_contacts
                    + x.report.robots.iter().map(|r| r.wall_contacts).sum::<u32>()
            })
            .sum();
        let mk = |v: &[&Outcome]| median(v.iter().filter_map(|x| x.report.makespan_s).collect());
        let t90 = |v: &[&Outcome]| median(v.iter().filter_map(|x| x.report.t90_s).collect());
        let rtf = median(
            c.iter()
                .map(|x| x.report.sim_time_s / x.wall_s.max(1e-9))
                .collect(),
        );
        let ratio = |a: Option<f64>, b: Option<f64>| a.zip(b).map(|(a, b)| a / b);
        let r_t90 = ratio(t90(&c), t90(&n));
        let r_mk = ratio(mk(&c), mk(&o));
        ratios.push((row.clone(), r_t90, r_mk));
        println!(
            "| {row} | {}/{} / {}/{} / {}/{} | {contacts} | {} | {} | {} | {} | {} | {} | {} | {} |",
            ok(&o),
            o.len(),
            ok(&n),
            n.len(),
            ok(&c),
            c.len(),
            fmt(mk(&o), 0),
            fmt(mk(&n), 0),
            fmt(mk(&c), 0),
            fmt(t90(&n), 0),
            fmt(t90(&c), 0),
            fmt(r_t90, 2),
            fmt(r_mk, 2),
            fmt(rtf, 0),
        );
        for x in o.iter().chain(&n).chain(&c) {
            if let Some(f) = &x.report.failure {
                failures.push(format!("{row} ({:?}, {}): {f}", x.arm, x.report.scenario));
            }
        }
    }
    println!();
    // The two medians over rows of 4+ robots.
    let big = |r: &str| {
        r.split_whitespace()
            .find_map(|w| w.strip_prefix("n="))
            .and_then(|n| n.parse::<usize>().ok())
            .is_some_and(|n| n >= 4)
    };
    for (prior, what) in [("damaged", "damaged prior"), ("none", "prior none")] {
        let v: Vec<f64> = ratios
            .iter()
            .filter(|(r, ..)| big(r) && r.ends_with(prior))
            .filter_map(|(_, _, m)| *m)
            .collect();
        println!(
            "- coordinated makespan over the oracle's, median over rows of 4+ robots with {what}: {}",
            fmt(median(v), 2)
        );
    }
    let v: Vec<f64> = ratios
        .iter()
        .filter(|(r, ..)| big(r) && r.starts_with("den520d"))
        .filter_map(|(_, t, _)| *t)
        .collect();
    println!(
        "- coordinated t90 over nearest t90 on den520d at 4+ robots, median: {}\n",
        fmt(median(v), 2)
    );
    if !failures.is_empty() {
        println!("Failures:\n");
        for f in failures {
            println!("- {f}");
        }
        println!();
    }
    Ok(())
}
