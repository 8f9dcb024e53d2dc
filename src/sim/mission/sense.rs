//! Phase 6b: the lidars' scans due this tick (`[sensing]`), on the true building as it is now
//! (events included) among the other robots' discs.
//!
//! The range noise comes from a ChaCha stream of its own (stream 1 of the mission's seed; the
//! actuation noise is stream 0), so that sensing never moves a robot: a scenario with
//! `[sensing]` drives bit for bit as without it.
//!
//! Every scan goes into one team belief ([`BeliefMap`], shared by all robots), and the share of
//! the true free cells reachable from a start that some lidar has seen is sampled every
//! simulated second (the report's `explored`, `t50_s`, `t90_s`, `t99_s`; a robot's
//! `idle_scans` is the share of its scans that saw no cell for the first time).

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::state::MissionState;
use crate::map::{Cell, OccupancyGrid};
use crate::scenario::{Scenario, SensingConfig};
use crate::sensing::{BeliefMap, Disc, Lidar, Scan};
use crate::sim::recorder::Recorder;
use crate::sim::Frame;

/// Below this speed (m/s) a robot keeps the heading it had.
const HEADING_SPEED: f64 = 1e-3;

/// The team's lidars: one model, a scan buffer and a heading per robot, the next scan's time.
pub(super) struct Sensing {
    lidar: Lidar,
    rng: ChaCha8Rng,
    period: f64,
    next: f64,
    headings: Vec<f64>,
    /// The last scan of each robot (empty until its first; kept while it is outside).
    scans: Vec<Scan>,
    discs: Vec<Disc>,
    /// The team's belief, from every scan.
    belief: BeliefMap,
    /// The true free cells reachable from a start (at time 0), and how many of them are seen.
    reachable: Vec<bool>,
    /// Cells some scan has seen (crossed or hit). Under `[knowledge]` the belief knows the
    /// prior's cells from the start; what the lidars saw is counted here.
    seen_mask: Vec<bool>,
    reachable_total: usize,
    seen: usize,
    /// `seen / reachable_total` at t = 0, 1, 2, ... s, and the next sample's time.
    explored: Vec<f64>,
    next_sample: f64,
    /// Per robot: scans, and scans that saw no cell for the first time.
    scan_count: Vec<u32>,
    idle: Vec<u32>,
}

/// What sensing adds to a mission's report.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct SensingReport {
    pub explored: Vec<f64>,
    pub t50_s: Option<f64>,
    pub t90_s: Option<f64>,
    pub t99_s: Option<f64>,
    /// Per robot, `None` for a robot that never scanned.
    pub idle_scans: Vec<Option<f64>>,
}

/// The true free cells 4-connected to a robot's start.
fn reachable_free(scn: &Scenario) -> Vec<bool> {
    let g: &OccupancyGrid = scn.knowledge.as_ref().map_or(&scn.grid, |k| &k.truth);
    reachable_from_starts(g, scn, |c| c == Cell::Free)
}

/// The cells of `g` 4-connected to a robot's start over cells that `free` admits.
pub(super) fn reachable_from_starts(
    g: &OccupancyGrid,
    scn: &Scenario,
    free: impl Fn(Cell) -> bool,
) -> Vec<bool> {
    let mut seen = vec![false; g.len()];
    let mut queue = std::collections::VecDeque::new();
    for r in &scn.robots {
        if let Ok(c) = g.world_to_cell(r.start) {
            let i = g.index(c);
            if free(g.cells()[i]) && !seen[i] {
                seen[i] = true;
                queue.push_back(i);
            }
        }
    }
    while let Some(i) = queue.pop_front() {
        for j in g.neighbors4(i) {
            if !seen[j] && free(g.cells()[j]) {
                seen[j] = true;
                queue.push_back(j);
            }
        }
    }
    seen
}

impl Sensing {
    /// The lidars of `cfg` for `robots` robots, seeded from the mission's `seed`.
    pub(super) fn new(cfg: SensingConfig, scn: &Scenario, seed: u64) -> Self {
        let robots = scn.robots.len();
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(1);
        let reachable = reachable_free(scn);
        Self {
            // Under [knowledge] the belief starts from what the team knows at the start.
            belief: if scn.knowledge.is_some() {
                BeliefMap::from_prior(&scn.grid, cfg.logodds)
            } else {
                BeliefMap::unknown(&scn.grid, cfg.logodds)
            },
            reachable_total: reachable.iter().filter(|r| **r).count(),
            seen_mask: vec![false; reachable.len()],
            reachable,
            seen: 0,
            explored: Vec::new(),
            next_sample: 0.0,
            scan_count: vec![0; robots],
            idle: vec![0; robots],
            lidar: Lidar::new(cfg),
            rng,
            period: 1.0 / cfg.rate_hz,
            next: 0.0,
            headings: vec![0.0; robots],
            scans: vec![Scan::default(); robots],
            discs: Vec::with_capacity(robots),
        }
    }

    /// The last scan of every robot, by robot index.
    pub(super) fn scans(&self) -> &[Scan] {
        &self.scans
    }

    /// The team's belief.
    pub(super) fn belief(&self) -> &BeliefMap {
        &self.belief
    }

    /// The share of the reachable free cells seen so far (1 when there are none).
    fn explored_now(&self) -> f64 {
        if self.reachable_total == 0 {
            1.0
        } else {
            self.seen as f64 / self.reachable_total as f64
        }
    }

    /// What sensing adds to the report.
    pub(super) fn report(&self) -> SensingReport {
        let first = |x: f64| self.explored.iter().position(|&e| e >= x).map(|k| k as f64);
        SensingReport {
            t50_s: first(0.5),
            t90_s: first(0.9),
            t99_s: first(0.99),
            explored: self.explored.clone(),
            idle_scans: self
                .scan_count
                .iter()
                .zip(&self.idle)
                .map(|(&n, &i)| (n > 0).then(|| i as f64 / n as f64))
                .collect(),
        }
    }

    /// Scans from every robot in the building when a scan is due at the frame's time, and
    /// hands each to the recorder.
    /// Returns whether scans were taken.
    pub(super) fn sense(
        &mut self,
        st: &MissionState,
        frame: &Frame,
        rec: &mut dyn Recorder,
    ) -> bool {
        for r in &frame.robots {
            let [vx, vy] = r.velocity;
            if (vx * vx + vy * vy).sqrt() > HEADING_SPEED {
                self.headings[r.index] = vy.atan2(vx);
            }
        }
        // A small tolerance: the clock adds dt steps, and 10 Hz on 0.1 s ticks must not slip.
        let sample = frame.time + 1e-9 >= self.next_sample;
        if frame.time + 1e-9 < self.next {
            if sample {
                self.sample(frame.time, rec);
            }
            return false;
        }
        self.next += self.period;
        self.discs.clear();
        self.discs.extend(frame.robots.iter().map(|r| Disc {
            robot: r.index,
            center: r.position,
            radius: st.scn.robots[r.index].radius,
        }));
        let grid = st.true_grid();
        for (d, r) in self.discs.iter().zip(&frame.robots) {
            // A broken-down robot's lidar is off; its disc is still seen.
            if r.phase == crate::sim::Phase::Failed {
                continue;
            }
            let scan = &mut self.scans[d.robot];
            self.lidar.scan_into(
                grid,
                st.true_unknown_is_free(),
                d,
                self.headings[d.robot],
                frame.time,
                &self.discs,
                &mut self.rng,
                scan,
            );
            rec.scan(scan);
            self.scan_count[d.robot] += 1;
            self.belief.integrate(scan);
            let mut newly = 0;
            for &i in scan.free.iter().chain(&scan.hits) {
                let i = i as usize;
                if !self.seen_mask[i] {
                    self.seen_mask[i] = true;
                    newly += 1;
                    self.seen += usize::from(self.reachable[i]);
                }
            }
            if newly == 0 {
                self.idle[d.robot] += 1;
            }
        }
        if sample {
            self.sample(frame.time, rec);
        }
        true
    }

    /// The explored share at a whole second, and the belief to the recorder.
    fn sample(&mut self, time: f64, rec: &mut dyn Recorder) {
        self.explored.push(self.explored_now());
        self.next_sample += 1.0;
        rec.belief(&self.belief, time);
    }
}
