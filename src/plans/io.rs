//! Saving and loading [`Plans`]: the solved values, greedy actions and path lengths of every
//! goal, in a compact binary file (a JSON header, then the arrays as little-endian bytes), with
//! a fingerprint of each goal's MDP and solver settings so that plans are never used with a
//! scenario they were not solved for.

use std::path::Path;

use super::{build_mdp, solver_options, GoalPlan, Plans};
use crate::mdp::{GridMdp, Policy, Solution, SolverOptions};
use crate::scenario::{planning_mask, Scenario};

const MAGIC: &[u8; 8] = b"RSPLANS\0";
/// Version 2: path lengths as 4-byte floats (`GoalPlan::distances` is `Vec<f32>`); version 1
/// stored them as 8-byte floats and is refused, with a message to solve the plans again.
const VERSION: u32 = 2;

/// Why a plans file cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum PlansFileError {
    /// Read or write failed.
    #[error("{path}: {what}: {source}")]
    Io {
        /// The file.
        path: String,
        /// "cannot read" or "cannot write".
        what: &'static str,
        /// The OS error.
        source: std::io::Error,
    },
    /// Not a plans file, or truncated.
    #[error("{path}: not a rescue-sim plans file ({why})")]
    Format {
        /// The file.
        path: String,
        /// Why.
        why: String,
    },
    /// The plans were solved for another scenario.
    #[error("{path}: {why}; solve them again with `rescue-sim plan SCENARIO --save-plans FILE`")]
    Mismatch {
        /// The file.
        path: String,
        /// What differs.
        why: String,
    },
}

#[derive(serde::Serialize, serde::Deserialize)]
struct Header {
    goals: Vec<GoalHeader>,
}

#[derive(serde::Serialize, serde::Deserialize)]
struct GoalHeader {
    name: String,
    exit: bool,
    /// The position's bits (exact, whatever JSON's float parsing does).
    position: [u64; 2],
    cells: usize,
    sweeps: usize,
    residual: f64,
    seconds: f64,
    fingerprint: String,
}

/// FNV-1a, 64 bits.
struct Fnv(u64);
impl Fnv {
    fn new() -> Self {
        Fnv(0xcbf2_9ce4_8422_2325)
    }
    fn bytes(&mut self, b: &[u8]) {
        for &x in b {
            self.0 ^= x as u64;
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
    fn str(&mut self, s: &str) {
        self.bytes(&(s.len() as u64).to_le_bytes());
        self.bytes(s.as_bytes());
    }
}

/// The fingerprint of a goal's problem and solver settings: grid size and resolution, the
/// blocked mask, the goal cell, model, discount, slip, actions, stopping rule and sweep.
pub fn fingerprint(mdp: &GridMdp, o: &SolverOptions) -> String {
    let mut h = Fnv::new();
    h.bytes(&(mdp.width() as u64).to_le_bytes());
    h.bytes(&(mdp.height() as u64).to_le_bytes());
    h.bytes(&mdp.resolution().to_bits().to_le_bytes());
    let mask: Vec<u8> = mdp.blocked().iter().map(u8::from).collect();
    h.bytes(&mask);
    h.bytes(&(mdp.goal() as u64).to_le_bytes());
    h.str(&format!("{:?}", mdp.model()));
    h.bytes(&mdp.gamma().to_bits().to_le_bytes());
    h.bytes(&mdp.slip().to_bits().to_le_bytes());
    h.bytes(&(mdp.action_set().len() as u64).to_le_bytes());
    h.str(&format!(
        "{:?} {:?} {:?} {}",
        o.epsilon, o.stop, o.sweep, o.max_sweeps
    ));
    format!("{:016x}", h.0)
}

fn goal_mdp(scn: &Scenario, position: [f64; 2]) -> Result<GridMdp, String> {
    let cfg = &scn.planner;
    let blocked = planning_mask(&scn.grid, &scn.inflated, scn.unknown_is_free, cfg.inflate);
    let cell = scn
        .grid
        .world_to_cell(position)
        .map_err(|e| e.to_string())?;
    build_mdp(&scn.grid, blocked, (cell.col, cell.row), cfg).map_err(|e| e.to_string())
}

impl Plans {
    /// Writes the plans of `scn` to `path`.
    pub fn save(&self, scn: &Scenario, path: &Path) -> Result<(), PlansFileError> {
        let opts = solver_options(&scn.planner);
        let goals: Vec<(&GoalPlan, bool)> = self
            .victims
            .iter()
            .map(|g| (&**g, false))
            .chain(self.exits.iter().map(|g| (&**g, true)))
            .collect();
        let header = Header {
            goals: goals
                .iter()
                .map(|(g, exit)| GoalHeader {
                    name: g.name.clone(),
                    exit: *exit,
                    position: g.position.map(f64::to_bits),
                    cells: g.solution.values.len(),
                    sweeps: g.solution.sweeps,
                    residual: g.solution.residual,
                    seconds: g.solution.seconds,
                    fingerprint: fingerprint(&g.mdp, &opts),
                })
                .collect(),
        };
        let head = serde_json::to_vec(&header).expect("header serialises");
        let mut buf = Vec::new();
        buf.extend_from_slice(MAGIC);
        buf.extend_from_slice(&VERSION.to_le_bytes());
        buf.extend_from_slice(&(head.len() as u64).to_le_bytes());
        buf.extend_from_slice(&head);
        for (g, _) in &goals {
            for v in &g.solution.values {
                buf.extend_from_slice(&v.to_le_bytes());
            }
            buf.extend_from_slice(g.policy.raw());
            for d in &g.distances {
                buf.extend_from_slice(&d.to_le_bytes());
            }
        }
        std::fs::write(path, buf).map_err(|e| PlansFileError::Io {
            path: path.display().to_string(),
            what: "cannot write",
            source: e,
        })
    }

    /// Reads plans from `path` for `scn`, checking that each goal's MDP and solver settings
    /// are those the file was solved with.
    pub fn load(scn: &Scenario, path: &Path) -> Result<Self, PlansFileError> {
        let name = path.display().to_string();
        let bytes = std::fs::read(path).map_err(|e| PlansFileError::Io {
            path: name.clone(),
            what: "cannot read",
            source: e,
        })?;
        Self::from_bytes(scn, &bytes, &name)
    }

    /// [`Plans::load`] from bytes; `name` names them in errors.
    pub fn from_bytes(scn: &Scenario, bytes: &[u8], name: &str) -> Result<Self, PlansFileError> {
        let fmt = |why: &str| PlansFileError::Format {
            path: name.to_string(),
            why: why.to_string(),
        };
        let mismatch = |why: String| PlansFileError::Mismatch {
            path: name.to_string(),
            why,
        };
        if bytes.len() < 20 || &bytes[..8] != MAGIC {
            return Err(fmt("no RSPLANS header"));
        }
        let version = u32::from_le_bytes(bytes[8..12].try_into().expect("4 bytes"));
        if version == 1 {
            return Err(PlansFileError::Mismatch {
                path: name.to_string(),
                why: format!(
                    "saved by an older rescue-sim (plans file version 1, 8-byte path lengths; this build reads version {VERSION}, 4-byte)"
                ),
            });
        }
        if version != VERSION {
            return Err(fmt(&format!(
                "version {version}, this build reads {VERSION}"
            )));
        }
        let hlen = u64::from_le_bytes(bytes[12..20].try_into().expect("8 bytes")) as usize;
        let head = bytes
            .get(20..20usize.saturating_add(hlen))
            .ok_or_else(|| fmt("truncated header"))?;
        let header: Header =
            serde_json::from_slice(head).map_err(|e| fmt(&format!("header: {e}")))?;
        let want: Vec<(String, bool)> = scn
            .victims
            .iter()
            .map(|v| (v.name.clone(), false))
            .chain(scn.exits.iter().map(|e| (e.name.clone(), true)))
            .collect();
        let have: Vec<(String, bool)> = header
            .goals
            .iter()
            .map(|g| (g.name.clone(), g.exit))
            .collect();
        if want != have {
            let list = |v: &[(String, bool)]| {
                v.iter()
                    .map(|(n, e)| format!("{} {n}", if *e { "exit" } else { "victim" }))
                    .collect::<Vec<_>>()
                    .join(", ")
            };
            return Err(mismatch(format!(
                "the plans are for goals [{}], scenario '{}' has [{}]",
                list(&have),
                scn.name,
                list(&want)
            )));
        }
        let opts = solver_options(&scn.planner);
        let mut at = 20 + hlen;
        let mut take = |n: usize| -> Result<&[u8], PlansFileError> {
            let s = bytes
                .get(at..at.saturating_add(n))
                .ok_or_else(|| fmt("truncated data"))?;
            at += n;
            Ok(s)
        };
        let mut victims = Vec::new();
        let mut exits = Vec::new();
        for (g, spec) in header.goals.iter().zip(scn.goals()) {
            let position = g.position.map(f64::from_bits);
            if position != spec.position {
                return Err(mismatch(format!(
                    "goal {} is at [{}, {}] in the plans, at [{}, {}] in the scenario",
                    g.name, position[0], position[1], spec.position[0], spec.position[1]
                )));
            }
            let mdp =
                goal_mdp(scn, position).map_err(|m| mismatch(format!("goal {}: {m}", g.name)))?;
            if g.cells != mdp.num_states() || g.fingerprint != fingerprint(&mdp, &opts) {
                return Err(mismatch(format!(
                    "goal {} was solved for another map or planner settings (fingerprint {}, this scenario {})",
                    g.name,
                    g.fingerprint,
                    fingerprint(&mdp, &opts)
                )));
            }
            let n = g.cells;
            let floats = |b: &[u8]| -> Vec<f64> {
                b.chunks_exact(8)
                    .map(|c| f64::from_le_bytes(c.try_into().expect("8 bytes")))
                    .collect()
            };
            let values = floats(take(8 * n)?);
            let actions = take(n)?.to_vec();
            let distances: Vec<f32> = take(4 * n)?
                .chunks_exact(4)
                .map(|c| f32::from_le_bytes(c.try_into().expect("4 bytes")))
                .collect();
            let policy = Policy::from_actions(mdp.width(), mdp.height(), mdp.goal(), actions);
            let plan = GoalPlan {
                name: g.name.clone(),
                position,
                solution: Solution {
                    values,
                    sweeps: g.sweeps,
                    residual: g.residual,
                    seconds: g.seconds,
                },
                policy,
                distances,
                mdp,
            };
            if g.exit {
                exits.push(std::sync::Arc::new(plan));
            } else {
                victims.push(std::sync::Arc::new(plan));
            }
        }
        if at != bytes.len() {
            return Err(fmt("trailing bytes"));
        }
        Ok(Plans { victims, exits })
    }
}
