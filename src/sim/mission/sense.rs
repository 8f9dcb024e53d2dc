//! Phase 6b: the lidars' scans due this tick (`[sensing]`), on the true building as it is now
//! (events included) among the other robots' discs.
//!
//! The range noise comes from a ChaCha stream of its own (stream 1 of the mission's seed; the
//! actuation noise is stream 0), so that sensing never moves a robot: a scenario with
//! `[sensing]` drives bit for bit as without it.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::state::MissionState;
use crate::scenario::SensingConfig;
use crate::sensing::{Disc, Lidar, Scan};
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
}

impl Sensing {
    /// The lidars of `cfg` for `robots` robots, seeded from the mission's `seed`.
    pub(super) fn new(cfg: SensingConfig, robots: usize, seed: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(1);
        Self {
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

    /// Scans from every robot in the building when a scan is due at the frame's time, and
    /// hands each to the recorder.
    pub(super) fn sense(&mut self, st: &MissionState, frame: &Frame, rec: &mut dyn Recorder) {
        for r in &frame.robots {
            let [vx, vy] = r.velocity;
            if (vx * vx + vy * vy).sqrt() > HEADING_SPEED {
                self.headings[r.index] = vy.atan2(vx);
            }
        }
        // A small tolerance: the clock adds dt steps, and 10 Hz on 0.1 s ticks must not slip.
        if frame.time + 1e-9 < self.next {
            return;
        }
        self.next += self.period;
        self.discs.clear();
        self.discs.extend(frame.robots.iter().map(|r| Disc {
            robot: r.index,
            center: r.position,
            radius: st.scn.robots[r.index].radius,
        }));
        let grid = st.building.grid();
        for (d, r) in self.discs.iter().zip(&frame.robots) {
            // A broken-down robot's lidar is off; its disc is still seen.
            if r.phase == crate::sim::Phase::Failed {
                continue;
            }
            let scan = &mut self.scans[d.robot];
            self.lidar.scan_into(
                grid,
                st.scn.unknown_is_free,
                d,
                self.headings[d.robot],
                frame.time,
                &self.discs,
                &mut self.rng,
                scan,
            );
            rec.scan(scan);
        }
    }
}
