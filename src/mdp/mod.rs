//! Grid MDPs: the [`GridMdp`] problem, the [`ValueIteration`] solver and the [`Policy`].
//!
//! The three are kept apart, as POMDPs.jl keeps problem, solver and policy apart: a problem
//! only says what the states, actions, transitions and payoffs are; a solver turns a problem
//! into a [`Solution`] (values); the greedy [`Policy`] is extracted from the values, and
//! [`analysis`] measures what a user cares about (coverage, path ratios, success probability).

pub mod analysis;
mod error;
mod policy;
mod problem;
mod solver;

pub use error::PlanError;
pub use policy::Policy;
pub use problem::{Action, ActionSet, GridMdp, Model, Outcome};
pub use solver::{Solution, SolverOptions, StopRule, Sweep, ValueIteration};
