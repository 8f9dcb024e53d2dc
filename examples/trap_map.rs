//! Prints, for every goal of a scenario, an ASCII map of where the greedy policy leads:
//! `.` reaches the goal, `x` does not (a loop or a dead end of the payoff), `#` wall, ` ` the
//! inflated zone, `G` the goal. Shows at a glance where the paper's payoff traps robots.
//!
//! `cargo run --release --example trap_map -- [SCENARIO.toml]` (the paper scenario by default).
use rescue_sim::map::Cell;
use rescue_sim::mdp::analysis::{RolloutEnd, Rollouts};
use rescue_sim::plans::Plans;
use rescue_sim::scenario::Scenario;

fn main() -> anyhow::Result<()> {
    let path = std::env::args().nth(1);
    let scn = Scenario::load_or_paper(path.as_deref().map(std::path::Path::new))?;
    let plans = Plans::solve(&scn)?;
    let w = scn.grid.width();
    for plan in plans.victims.iter().chain(plans.exits.iter()) {
        let ro = Rollouts::compute(&plan.mdp, &plan.policy);
        println!("goal {} ({} model)", plan.name, plan.mdp.model().name());
        for r in (0..scn.grid.height()).rev() {
            let line: String = (0..w)
                .map(|c| {
                    let i = r * w + c;
                    if i == plan.mdp.goal() {
                        'G'
                    } else if scn.grid.cells()[i] == Cell::Occupied {
                        '#'
                    } else if plan.mdp.is_blocked(i) {
                        ' '
                    } else if ro.end[i] == RolloutEnd::Goal {
                        '.'
                    } else {
                        'x'
                    }
                })
                .collect();
            println!("{line}");
        }
    }
    Ok(())
}
