//! `rescue_sim._core.Mission`: a mission stepped from Python, one control tick a step, some of
//! its robots driven by the caller (the Gymnasium and PettingZoo environments of
//! `rescue_sim.gym`). The others follow the joint plan, which leaves the driven robots out;
//! their collision monitor keeps off them. Rapier, noise and the monitor are the mission's own.

use std::sync::Arc;

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict, PyList};

use rescue_sim::plans::Plans;
use rescue_sim::scenario::{Scenario, SensingConfig};
use rescue_sim::sim::{Event, EventKind, Mission, MissionOptions};
use rescue_sim::viz::Recorder;

use crate::{PyPlans, PyScenario};

/// What happened to each robot in the last step: pick-ups, victims brought out, contacts.
#[derive(Default)]
struct Tap {
    picked: Vec<u32>,
    rescued: Vec<u32>,
    contacts: Vec<u32>,
}

impl Tap {
    fn clear(&mut self, n: usize) {
        for v in [&mut self.picked, &mut self.rescued, &mut self.contacts] {
            v.clear();
            v.resize(n, 0);
        }
    }
}

impl Recorder for Tap {
    fn event(&mut self, e: &Event) {
        match e.kind {
            EventKind::PickedUp { robot, .. } => self.picked[robot] += 1,
            EventKind::Rescued { robot, .. } => self.rescued[robot] += 1,
            EventKind::WallContact { robot } => self.contacts[robot] += 1,
            EventKind::RobotContact { a, b } => {
                self.contacts[a] += 1;
                self.contacts[b] += 1;
            }
            _ => {}
        }
    }
}

/// A mission stepped from Python.
#[pyclass(module = "rescue_sim._core", name = "Mission", unsendable)]
pub struct PyMission {
    // Field order matters: `mission` borrows `scn` and `plans` (heap data behind the Arcs,
    // which never move), so it is declared, and dropped, first.
    mission: Option<Mission<'static>>,
    tap: Tap,
    scn: Arc<Scenario>,
    plans: Arc<Plans>,
    external: Vec<usize>,
    ended: Option<(bool, bool)>,
}

impl PyMission {
    fn build(&mut self, seed: u64) {
        self.mission = None;
        let opts = MissionOptions {
            seed: Some(seed),
            external: self.external.clone(),
            ..Default::default()
        };
        // SAFETY: the references point into the heap allocations of `self.scn` and
        // `self.plans`, which live as long as `self` and never move; the mission that borrows
        // them is dropped before them (field order, and `self.mission = None` above before a
        // new one is made), and it never leaves this struct.
        let (scn, plans): (&'static Scenario, &'static Plans) =
            unsafe { (&*Arc::as_ptr(&self.scn), &*Arc::as_ptr(&self.plans)) };
        let mut m = Mission::new(scn, plans, opts);
        self.tap.clear(scn.robots.len());
        m.start(&mut self.tap);
        self.mission = Some(m);
        self.ended = None;
    }

    fn mission(&self) -> &Mission<'static> {
        self.mission.as_ref().expect("built in new and reset")
    }
}

#[pymethods]
impl PyMission {
    /// A mission of `scn` (with `plans`) whose robots `external` (names) are driven by
    /// `step`; `lidar`: give every robot the default lidar when the scenario has no
    /// `[sensing]`.
    #[new]
    #[pyo3(signature = (scn, plans, external, seed=1, lidar=true))]
    fn new(
        scn: &PyScenario,
        plans: &PyPlans,
        external: Vec<String>,
        seed: u64,
        lidar: bool,
    ) -> PyResult<Self> {
        let plans_arc = plans.checked(&scn.scn)?;
        let mut s = (*scn.scn).clone();
        if lidar && s.sensing.is_none() {
            s.sensing = Some(SensingConfig::default());
        }
        if !lidar {
            s.sensing = None;
        }
        let mut idx = Vec::new();
        for name in &external {
            match s.robots.iter().position(|r| &r.name == name) {
                Some(k) => idx.push(k),
                None => {
                    return Err(PyValueError::new_err(format!(
                        "no robot '{name}' (robots: {})",
                        s.robots
                            .iter()
                            .map(|r| r.name.as_str())
                            .collect::<Vec<_>>()
                            .join(", ")
                    )))
                }
            }
        }
        let mut me = Self {
            mission: None,
            tap: Tap::default(),
            scn: Arc::new(s),
            plans: plans_arc,
            external: idx,
            ended: None,
        };
        me.build(seed);
        Ok(me)
    }

    /// Starts again from time 0 with `seed`.
    fn reset(&mut self, seed: u64) {
        self.build(seed);
    }

    /// One control tick: `commands` (one world-frame velocity a driven robot, in the order
    /// they were given) then the tick. Returns `None` while the mission goes on, else
    /// `(success, truncated)`: truncated when the time limit or the watchdog ended it.
    fn step(&mut self, commands: Vec<(f64, f64)>) -> PyResult<Option<(bool, bool)>> {
        if commands.len() != self.external.len() {
            return Err(PyValueError::new_err(format!(
                "{} commands for {} driven robots",
                commands.len(),
                self.external.len()
            )));
        }
        let n = self.scn.robots.len();
        // Nothing happens in a step after the end: no reward counted twice.
        self.tap.clear(n);
        if let Some(e) = self.ended {
            return Ok(Some(e));
        }
        let m = self.mission.as_mut().expect("built");
        for (&k, &(vx, vy)) in self.external.iter().zip(&commands) {
            m.set_command(k, [vx, vy]);
        }
        let end = m.tick(&mut self.tap).cloned();
        if let Some(end) = end {
            let t = m.time();
            let limit = m.time_limit();
            let (success, deadlock) = match &end {
                rescue_sim::sim::End::Success => (true, false),
                rescue_sim::sim::End::Failure { deadlock, .. } => (false, *deadlock),
            };
            let truncated = deadlock || t + 1e-9 >= limit;
            self.ended = Some((success, truncated));
        }
        Ok(self.ended)
    }

    /// Robot `k` now: `(position, velocity, goal or None, carried, inside, exited)`.
    #[allow(clippy::type_complexity)]
    fn robot(
        &self,
        k: usize,
    ) -> PyResult<(
        (f64, f64),
        (f64, f64),
        Option<(f64, f64)>,
        usize,
        bool,
        bool,
    )> {
        if k >= self.scn.robots.len() {
            return Err(PyValueError::new_err(format!("no robot {k}")));
        }
        let r = self.mission().robot_now(k);
        Ok((
            (r.position[0], r.position[1]),
            (r.velocity[0], r.velocity[1]),
            r.goal.map(|g| (g[0], g[1])),
            r.carried,
            r.inside,
            r.exited,
        ))
    }

    /// Robot `k`'s last lidar ranges as float32 bytes (the lidar's range before its first
    /// scan), for `numpy.frombuffer`.
    fn lidar<'py>(&self, py: Python<'py>, k: usize) -> PyResult<Bound<'py, PyBytes>> {
        let cfg = self
            .scn
            .sensing
            .ok_or_else(|| PyValueError::new_err("this mission has no lidar"))?;
        let scans = self.mission().scans();
        let s = scans
            .get(k)
            .ok_or_else(|| PyValueError::new_err(format!("no robot {k}")))?;
        let mut b = Vec::with_capacity(cfg.beams * 4);
        if s.ranges.len() == cfg.beams {
            for r in &s.ranges {
                b.extend_from_slice(&r.to_le_bytes());
            }
        } else {
            for _ in 0..cfg.beams {
                b.extend_from_slice(&(cfg.range_m as f32).to_le_bytes());
            }
        }
        Ok(PyBytes::new(py, &b))
    }

    /// Robot `k`'s observation in one call (the environments' hot path): `(floats, carried,
    /// exited, picked_up, rescued, contacts)`, `floats` the float32 bytes of position (2),
    /// velocity clamped to +-`vclip` (2), next stop minus position (2, zero without one) and,
    /// with a lidar, its last ranges (the range before the first scan); the last three count
    /// what happened to it in the last step.
    fn observe<'py>(
        &self,
        py: Python<'py>,
        k: usize,
        vclip: f64,
    ) -> PyResult<(Bound<'py, PyBytes>, usize, bool, u32, u32, u32)> {
        if k >= self.scn.robots.len() {
            return Err(PyValueError::new_err(format!("no robot {k}")));
        }
        if vclip.is_nan() || vclip < 0.0 {
            return Err(PyValueError::new_err(format!(
                "vclip must be a number >= 0, got {vclip}"
            )));
        }
        let m = self.mission();
        let r = m.robot_now(k);
        let goal = r
            .goal
            .map_or([0.0, 0.0], |g| [g[0] - r.position[0], g[1] - r.position[1]]);
        let head = [
            r.position[0],
            r.position[1],
            r.velocity[0].clamp(-vclip, vclip),
            r.velocity[1].clamp(-vclip, vclip),
            goal[0],
            goal[1],
        ];
        let beams = self.scn.sensing.map_or(0, |c| c.beams);
        let bytes = PyBytes::new_with(py, 4 * (head.len() + beams), |b| {
            let (h, rest) = b.split_at_mut(4 * head.len());
            for (c, v) in h.chunks_exact_mut(4).zip(head) {
                c.copy_from_slice(&(v as f32).to_le_bytes());
            }
            if let Some(cfg) = self.scn.sensing {
                let scan = &m.scans()[k];
                let fallback = cfg.range_m as f32;
                for (j, c) in rest.chunks_exact_mut(4).enumerate() {
                    let v = if scan.ranges.len() == beams {
                        scan.ranges[j]
                    } else {
                        fallback
                    };
                    c.copy_from_slice(&v.to_le_bytes());
                }
            }
            Ok(())
        })?;
        Ok((
            bytes,
            r.carried,
            r.exited,
            self.tap.picked[k],
            self.tap.rescued[k],
            self.tap.contacts[k],
        ))
    }

    /// What happened to each robot in the last step: lists of pick-ups, victims brought out
    /// and contacts, by robot index.
    fn happened<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        d.set_item("picked_up", PyList::new(py, &self.tap.picked)?)?;
        d.set_item("rescued", PyList::new(py, &self.tap.rescued)?)?;
        d.set_item("contacts", PyList::new(py, &self.tap.contacts)?)?;
        Ok(d)
    }

    /// Simulated time, seconds.
    #[getter]
    fn time(&self) -> f64 {
        self.mission().time()
    }

    /// The time limit, seconds.
    #[getter]
    fn time_limit(&self) -> f64 {
        self.mission().time_limit()
    }

    /// Simulated seconds a step.
    #[getter]
    fn dt(&self) -> f64 {
        1.0 / self.scn.sim.control_rate
    }

    /// Robot names, in index order.
    #[getter]
    fn robots(&self) -> Vec<String> {
        self.scn.robots.iter().map(|r| r.name.clone()).collect()
    }

    /// The driven robots' indices.
    #[getter]
    fn external(&self) -> Vec<usize> {
        self.external.clone()
    }

    /// Largest speed, m/s.
    #[getter]
    fn max_speed(&self) -> f64 {
        self.scn.sim.max_speed
    }

    /// Victims a robot carries at once, per robot.
    #[getter]
    fn capacities(&self) -> Vec<usize> {
        self.scn.robots.iter().map(|r| r.capacity).collect()
    }

    /// `(beams, range_m)` of the lidar, or `None`.
    #[getter]
    fn lidar_shape(&self) -> Option<(usize, f64)> {
        self.scn.sensing.map(|c| (c.beams, c.range_m))
    }

    /// The map's extent `(x0, y0, x1, y1)`, metres.
    #[getter]
    fn extent(&self) -> (f64, f64, f64, f64) {
        let [a, b, c, d] = self.scn.grid.extent();
        (a, b, c, d)
    }

    /// The mission's report so far, as the dict of `run --json` (the mission is then over:
    /// `reset` starts a new one).
    fn report<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let m = self.mission.take().expect("built");
        let r = m.finish(&mut self.tap);
        let json = serde_json::to_string(&r).expect("a report serializes");
        let seed = r.seed;
        self.build(seed);
        py.import("json")?.call_method1("loads", (json,))
    }
}
