//! TEMPORARY stand-in for the warm re-solve (replaced by the real module at merge).

use super::{plan, Plans, Scenario, ScenarioError};
use crate::map::{Cell, InflatedMap};

/// Stats.
#[derive(Debug, Clone, Default)]
pub struct ResolveStats {
    /// Buried goals.
    pub buried: Vec<String>,
    /// Region cells.
    pub region_cells: Vec<usize>,
    /// Sweeps.
    pub sweeps: Vec<usize>,
    /// Seconds.
    pub seconds: f64,
}

impl Scenario {
    /// Sets cells.
    pub fn set_cells(&mut self, cells: &[usize], blocked: bool) -> Vec<usize> {
        let before = self.admissible_mask();
        for &c in cells {
            let ci = self.grid.cell_of(c);
            self.grid.set(ci, if blocked { Cell::Occupied } else { Cell::Free });
        }
        self.inflated = InflatedMap::new(&self.grid, self.inflated.radius, self.inflated.margin, self.unknown_is_free);
        let after = self.admissible_mask();
        (0..after.len()).filter(|&i| before[i] != after[i]).collect()
    }
}

impl Plans {
    /// Cold re-solve.
    pub fn resolve(&mut self, scn: &Scenario, _changed: &[usize]) -> Result<ResolveStats, ScenarioError> {
        let t = std::time::Instant::now();
        let mut stats = ResolveStats::default();
        let admissible = scn.admissible_mask();
        let cfg = &scn.planner;
        for g in self.victims.iter_mut().chain(self.exits.iter_mut()) {
            let cell = scn.grid.world_to_cell(g.position)?;
            if !admissible[scn.grid.index(cell)] {
                stats.buried.push(g.name.clone());
                continue;
            }
            *g = plan::plan_goal(scn, cfg, &g.name.clone(), g.position, |_, _| {})?;
        }
        stats.seconds = t.elapsed().as_secs_f64();
        Ok(stats)
    }
}
