//! rescue-sim: plan and simulate autonomous rescue robots.
//!
//! The crate reproduces and extends *Intelligent Rescue Robots: Implementation of MDP and
//! Collision Avoidance for Multi Robots*: grid MDPs solved by value iteration plan a path to
//! every goal, disc robots drive the policies in a Rapier physics world with actuation noise,
//! parry proximity queries make one robot yield to another, and the whole run streams to Rerun.
//!
//! Modules, one concept each:
//! - [`map`]: occupancy grids, their file formats, the clearance field and inflation.
//! - [`mdp`]: the grid MDP problem, the value-iteration solver, and the policy.
//! - [`scenario`]: typed, validated scenarios (TOML) with the embedded paper scenario.
//! - [`sim`]: the Rapier world, controller, noise, yielding and mission logic.
//! - [`study`]: overrides by TOML path, sweeps, per-run records, shards and merges.
//! - [`viz`]: the recorder trait (Rerun, in-memory, no-op) and PNG figures.
//! - [`demo`]: the paper demo and the showcase (recordings, figures, reports).
//!
//! The paper's rescue, headless:
//!
//! ```
//! use rescue_sim::scenario::{Plans, Scenario};
//! use rescue_sim::sim::{Mission, MissionOptions};
//! use rescue_sim::viz::MemoryRecorder;
//!
//! let scn = Scenario::paper().unwrap();
//! let plans = Plans::solve(&scn).unwrap();
//! let mut rec = MemoryRecorder::default();
//! let report = Mission::new(&scn, &plans, MissionOptions::default()).run(&mut rec);
//! assert!(report.success);
//! assert_eq!(report.robot_contacts, 0);
//! assert_eq!(report.robots.len(), 2);
//! ```
#![warn(missing_docs)]

pub mod coord;
pub mod demo;
pub mod geom;
pub mod map;
pub mod mdp;
pub mod scenario;
pub mod sim;
pub mod study;
pub mod tasks;
pub mod text;
pub mod viz;
