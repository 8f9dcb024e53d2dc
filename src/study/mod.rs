//! Monte-Carlo studies: scenario overrides by TOML path, parameter sweeps, per-run records,
//! shards and their merge, summaries with Wilson intervals, plots.
//!
//! The flow: a [`Study`] (or a `batch`) expands into points, each a list of [`Override`]s of
//! one [`ScenarioInput`]; every (point, seed) pair is a run with an index over the whole study
//! (point-major), and a [`Shard`] `I/N` holds the runs whose index is `I` modulo `N`. Each
//! finished run becomes a [`Record`] line; summaries, tables and plots are computed from
//! records only, so merged shards give exactly the summary of one unsharded run.

mod error;
pub mod fingerprint;
pub mod input;
pub mod overrides;
pub mod page;
pub mod plots;
pub mod records;
pub mod resume;
pub mod spec;
pub mod summary;

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use rayon::prelude::*;

pub use error::StudyError;
pub use fingerprint::Fingerprint;
pub use input::ScenarioInput;
pub use overrides::Override;
pub use records::{Format, Meta, Param, PlotSpec, Record, Shard};
pub use spec::Study;
pub use summary::{wilson, PointSummary};

use crate::plans::Plans;
use crate::scenario::Scenario;
use crate::sim::{Mission, MissionOptions, MissionReport, Prepared};
use crate::viz::NoopRecorder;

/// A point's scenario, its plans and what its missions share.
#[derive(Debug, Clone)]
pub struct Variant {
    /// The validated scenario with the point's overrides.
    pub scn: Arc<Scenario>,
    /// Its plans (shared with every point of the same planning inputs).
    pub plans: Arc<Plans>,
    /// Walls, navigator and joint plan, built once for all its seeds.
    pub prepared: Arc<Prepared>,
}

/// The variants of a study's points and the fingerprint of every point's scenario.
#[derive(Debug, Clone)]
pub struct Points {
    /// Each point's variant, `None` for a point the shard does not run.
    pub variants: Vec<Option<Variant>>,
    /// Every point's scenario text and map (the plans file is the caller's to add).
    pub fingerprint: Fingerprint,
}

/// The runs of `meta` that `shard` holds: (point, seed), in run order.
pub fn shard_runs(meta: &Meta, shard: Shard) -> Vec<(usize, u64)> {
    (0..meta.points.len())
        .flat_map(|p| (0..meta.seeds).map(move |k| (p, meta.first_seed + k)))
        .filter(|&(p, s)| shard.holds(meta.run_index(p, s)))
        .collect()
}

/// Builds the variant of every point that `needed` marks: the scenario with `base` and the
/// point's overrides, plans from `solve` (called once per distinct planning input: the
/// scenario without `[sim]`), and the prepared setup; and the fingerprint of every point.
pub fn prepare_variants(
    input: &ScenarioInput,
    base: &[Override],
    points: &[Vec<Override>],
    needed: &[bool],
    max_cells: Option<u64>,
    solve: &dyn Fn(&Scenario) -> Result<Plans, StudyError>,
) -> Result<Points, StudyError> {
    let mut cache: Vec<(String, Arc<Plans>)> = Vec::new();
    let mut out = Vec::with_capacity(points.len());
    let mut fingerprint = Fingerprint::default();
    for (p, sets) in points.iter().enumerate() {
        let all: Vec<Override> = base.iter().chain(sets).cloned().collect();
        // Every point is validated, even one this shard does not run: a bad point is an error
        // in every shard, and every shard writes the same fingerprint.
        let scn = input.scenario(&all, max_cells)?;
        fingerprint.scenario(&input.variant_text(&all)?, &scn);
        if !needed[p] {
            out.push(None);
            continue;
        }
        let key = input.planning_key(&all)?;
        let plans = match cache.iter().find(|(k, _)| *k == key) {
            Some((_, pl)) => pl.clone(),
            None => {
                let pl = Arc::new(solve(&scn)?);
                cache.push((key, pl.clone()));
                pl
            }
        };
        let prepared = Arc::new(Prepared::new(&scn, &plans));
        out.push(Some(Variant {
            scn: Arc::new(scn),
            plans,
            prepared,
        }));
    }
    Ok(Points {
        variants: out,
        fingerprint,
    })
}

/// Runs every (point, seed) of `runs` in parallel (on the current rayon pool) and hands each
/// report to `done` as it finishes; `no_wall_time` zeroes the one field that differs between
/// runs with the same seed, so that records are reproducible byte for byte.
///
/// Once `cancel` is set, no run starts, runs under way end early (`MissionOptions::cancel`),
/// and a run that ends without success while it is set is not handed on: it may have been cut
/// short, and its report would be a failure that never happened. (Runs are deterministic, so
/// running it again later gives the report it would have had.)
pub fn run_missions(
    variants: &[Option<Variant>],
    runs: &[(usize, u64)],
    no_wall_time: bool,
    cancel: Option<&Arc<AtomicBool>>,
    done: &(dyn Fn(usize, MissionReport) + Sync),
) {
    let cancelled = || cancel.is_some_and(|c| c.load(Ordering::Relaxed));
    runs.par_iter().for_each(|&(p, seed)| {
        if cancelled() {
            return;
        }
        let v = variants[p]
            .as_ref()
            .expect("every point of the shard is prepared");
        let mut r = Mission::new(
            &v.scn,
            &v.plans,
            MissionOptions {
                seed: Some(seed),
                prepared: Some(v.prepared.clone()),
                cancel: cancel.cloned(),
                ..Default::default()
            },
        )
        .run(&mut NoopRecorder);
        if cancelled() && !r.success {
            return;
        }
        if no_wall_time {
            r.wall_time_s = 0.0;
        }
        done(p, r);
    });
}
