//! What a command reads before it runs: the scenario (a file or the paper scenario) with its
//! `--set` overrides, and the plans (from a file or solved). Used by `commands` and `study`.

use std::io::IsTerminal;
use std::path::Path;

use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};

use rescue_sim::plans::Plans;
use rescue_sim::scenario::Scenario;
use rescue_sim::study::{Override, ScenarioInput};

use super::BudgetArgs;

/// `--set KEY=VALUE` (repeatable).
#[derive(Debug, Clone, Default, Args)]
pub struct SetArgs {
    /// Override a scenario key by its TOML path (repeatable), validated as the file would be:
    /// --set sim.heading_sigma_deg=30 --set planner.model=paper --set robots[0].start=[5,38].
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub sets: Vec<String>,
}

impl SetArgs {
    /// The parsed overrides.
    pub fn parse(&self) -> anyhow::Result<Vec<Override>> {
        self.sets
            .iter()
            .map(|s| s.parse::<Override>().map_err(anyhow::Error::from))
            .collect()
    }
}

/// The scenario of a command: the file (or the paper scenario) with its `--set` overrides.
pub fn load_scenario(
    path: Option<&Path>,
    sets: &SetArgs,
    budget: BudgetArgs,
) -> anyhow::Result<Scenario> {
    let sets = sets.parse()?;
    if sets.is_empty() {
        return Ok(Scenario::load_or_paper_with(path, budget.max_cells)?);
    }
    Ok(ScenarioInput::load(path)?.scenario(&sets, budget.max_cells)?)
}

/// Plans from a file (checked against the scenario) or solved.
pub fn plans_for(scn: &Scenario, file: Option<&Path>) -> anyhow::Result<Plans> {
    match file {
        Some(p) => Ok(Plans::load(scn, p)?),
        None => solve_plans(scn),
    }
}

/// A spinner on a terminal, hidden elsewhere.
pub fn spinner(msg: &str) -> ProgressBar {
    if !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let pb = ProgressBar::new_spinner();
    pb.set_style(ProgressStyle::with_template("{spinner} {msg} [{elapsed}]").expect("template"));
    pb.set_message(msg.to_string());
    pb.enable_steady_tick(std::time::Duration::from_millis(120));
    pb
}

/// Solves every goal of a scenario, with a spinner on a terminal.
pub fn solve_plans(scn: &Scenario) -> anyhow::Result<Plans> {
    let pb = spinner(&format!(
        "solving {} goal MDPs ({} cells each)",
        scn.victims.len() + scn.exits.len(),
        scn.grid.len()
    ));
    let plans = Plans::solve(scn)?;
    pb.finish_and_clear();
    Ok(plans)
}
