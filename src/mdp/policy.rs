//! The greedy policy: one action per cell.

use super::problem::{Action, GridMdp};
use super::{Solution, ValueIteration};

/// A policy over a grid: the action of every cell (`None` at the goal and where no action is
/// defined).
#[derive(Debug, Clone, PartialEq)]
pub struct Policy {
    width: usize,
    height: usize,
    goal: usize,
    actions: Vec<u8>,
}

impl Policy {
    /// The greedy policy of a solution (equation (2) of the paper). Ties go to the first action
    /// in the order up, down, left, right, up-right, up-left, down-left, down-right.
    pub fn greedy(mdp: &GridMdp, solution: &Solution) -> Self {
        Self {
            width: mdp.width(),
            height: mdp.height(),
            goal: mdp.goal(),
            actions: ValueIteration::greedy_actions(mdp, &solution.values),
        }
    }

    /// A policy from raw action indices (`u8::MAX` = none).
    pub fn from_actions(width: usize, height: usize, goal: usize, actions: Vec<u8>) -> Self {
        assert_eq!(actions.len(), width * height);
        Self {
            width,
            height,
            goal,
            actions,
        }
    }

    /// The action of cell `i`.
    #[inline]
    pub fn action(&self, i: usize) -> Option<Action> {
        Action::from_index(self.actions[i])
    }

    /// Raw action indices (`u8::MAX` = none).
    pub fn raw(&self) -> &[u8] {
        &self.actions
    }

    /// Flat index of the goal.
    pub fn goal(&self) -> usize {
        self.goal
    }
    /// Columns.
    pub fn width(&self) -> usize {
        self.width
    }
    /// Rows.
    pub fn height(&self) -> usize {
        self.height
    }

    /// The cell the action of `i` leads to (its intended move), `None` at the goal, where no
    /// action is defined, or when the move leaves the map.
    pub fn next_cell(&self, i: usize) -> Option<usize> {
        super::problem::step(self.width, self.height, i, self.action(i)?)
    }
}
