//! Development aid: prints, for each goal of a scenario, the map with cells whose greedy rollout
//! does not reach the goal ('x'), admissible cells that reach it ('.'), blocked ('#').
use rescue_sim::mdp::analysis::{RolloutEnd, Rollouts};
use rescue_sim::scenario::*;
fn main() {
    let path = std::env::args().nth(1);
    let scn = Scenario::load_or_paper(path.as_deref().map(std::path::Path::new)).unwrap();
    let plans = Plans::solve(&scn).unwrap();
    let w = scn.grid.width();
    for plan in plans.victims.iter().chain(plans.exits.iter()) {
        let ro = Rollouts::compute(&plan.mdp, &plan.policy);
        println!("goal {}", plan.name);
        for r in (0..scn.grid.height()).rev() {
            let line: String = (0..w)
                .map(|c| {
                    let i = r * w + c;
                    if i == plan.mdp.goal() {
                        'G'
                    } else if scn.grid.cells()[i] == rescue_sim::map::Cell::Occupied {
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
}
