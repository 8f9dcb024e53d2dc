//! Grid MDPs: the [`GridMdp`] problem, the [`ValueIteration`] solver and the [`Policy`].
//!
//! The three are kept apart, as POMDPs.jl keeps problem, solver and policy apart: a problem
//! only says what the states, actions, transitions and payoffs are; a solver turns a problem
//! into a [`Solution`] (values); the greedy [`Policy`] is extracted from the values, and
//! [`analysis`] measures what a user cares about (coverage, path ratios, success probability).

pub mod analysis;
mod blocked;
mod error;
mod mask;
mod ordered;
mod policy;
mod problem;
mod resolve;
mod solver;

pub use error::PlanError;
pub use mask::Mask;
pub use policy::Policy;
pub use problem::{Action, ActionSet, GridMdp, Model, Outcome};
pub use resolve::{resolve_shortest, Resolve, Resolved, FALLBACK_SHARE};
pub use solver::{Solution, SolverOptions, StopRule, Sweep, ValueIteration};

/// The paper model's payoff of a move into each cell that brings the robot closer to the goal
/// (-1000 into a blocked cell; empty for the shortest model), for the C reference of
/// `rescue-sim bench`.
#[doc(hidden)]
pub fn closer_payoffs_of(mdp: &GridMdp) -> Vec<f32> {
    mdp.closer_payoffs()
}
