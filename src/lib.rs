//! rescue-sim: plan and simulate autonomous rescue robots.
//!
//! The crate reproduces and extends *Intelligent Rescue Robots: Implementation of MDP and
//! Collision Avoidance for Multi Robots*: grid MDPs solved by value iteration plan a path to
//! every goal, disc robots drive the policies in a Rapier physics world with actuation noise,
//! parry proximity queries make one robot yield to another, and the whole run streams to Rerun.
//!
//! Modules, one concept each; each uses only the modules below it in this list:
//! - [`app`]: the application layer beside the binary: the paper demo and the showcase.
//! - [`study`]: overrides by TOML path, sweeps, per-run records, shards, merges, resumes.
//! - [`viz`]: implements the simulation's recorder for Rerun, and PNG figures.
//! - [`sim`]: the mission: a Rapier world of disc robots, its tick of phases (building
//!   events, trips, intent, coordination, actuation with noise and the collision monitor,
//!   physics and measurement), planned coordination by default or the paper's reactive rule.
//! - [`explore`]: frontiers of the searched part of a building, and which robot looks where.
//! - [`tasks`]: which robot rescues which victim, in rounds of assignment.
//! - [`generate`]: generated floors and scenario families, automatic layouts on any map.
//! - [`plans`]: the solved MDP of every goal, re-solved after a change, saved and loaded.
//! - [`sensing`]: a 2D lidar on the true building, and the team's belief from its scans (a
//!   log-odds occupancy grid, as in OctoMap).
//! - [`scenario`]: typed, validated scenarios (TOML) with the embedded paper scenario.
//! - [`coord`]: joint plans of the team (LaCAM) and their execution order (temporal plan graph).
//! - [`mdp`]: the grid MDP problem, the value-iteration solver, and the policy.
//! - [`map`]: occupancy grids, their file formats, the clearance field and inflation.
//! - [`geom`], [`text`]: small helpers.
//!
//! The paper's rescue, headless:
//!
//! ```
//! use rescue_sim::scenario::Scenario;
//! use rescue_sim::plans::Plans;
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

pub mod app;
pub mod coord;
pub mod explore;
pub mod generate;
pub mod geom;
pub mod map;
pub mod mdp;
pub mod plans;
pub mod scenario;
pub mod sensing;
pub mod sim;
pub mod study;
pub mod tasks;
pub mod text;
pub mod viz;
