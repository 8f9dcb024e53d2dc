//! The grid MDP problem: states, actions, transitions and payoffs.

use super::{Mask, PlanError};

/// One move on the grid.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum Action {
    /// +y (row + 1).
    Up = 0,
    /// -y.
    Down = 1,
    /// -x.
    Left = 2,
    /// +x.
    Right = 3,
    /// +x +y.
    UpRight = 4,
    /// -x +y.
    UpLeft = 5,
    /// -x -y.
    DownLeft = 6,
    /// +x -y.
    DownRight = 7,
}

impl Action {
    /// All actions in index order (the greedy tie-break order).
    pub const ALL: [Action; 8] = [
        Action::Up,
        Action::Down,
        Action::Left,
        Action::Right,
        Action::UpRight,
        Action::UpLeft,
        Action::DownLeft,
        Action::DownRight,
    ];
    /// Action of an index `0..8`.
    pub fn from_index(i: u8) -> Option<Action> {
        Self::ALL.get(i as usize).copied()
    }
    /// The (dcol, drow) of the move.
    pub fn delta(self) -> (i32, i32) {
        match self {
            Action::Up => (0, 1),
            Action::Down => (0, -1),
            Action::Left => (-1, 0),
            Action::Right => (1, 0),
            Action::UpRight => (1, 1),
            Action::UpLeft => (-1, 1),
            Action::DownLeft => (-1, -1),
            Action::DownRight => (1, -1),
        }
    }
    /// True for the four diagonal moves.
    pub fn is_diagonal(self) -> bool {
        (self as u8) >= 4
    }
    /// The two moves the robot slips into: perpendicular for straight moves, the two adjacent
    /// 45-degree moves for diagonals.
    pub fn slips(self) -> [Action; 2] {
        use Action::*;
        match self {
            Up | Down => [Left, Right],
            Left | Right => [Up, Down],
            UpRight => [Up, Right],
            UpLeft => [Up, Left],
            DownLeft => [Down, Left],
            DownRight => [Down, Right],
        }
    }
    /// Lower-case name.
    pub fn name(self) -> &'static str {
        match self {
            Action::Up => "up",
            Action::Down => "down",
            Action::Left => "left",
            Action::Right => "right",
            Action::UpRight => "up-right",
            Action::UpLeft => "up-left",
            Action::DownLeft => "down-left",
            Action::DownRight => "down-right",
        }
    }
}

/// Which moves the robot has.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum ActionSet {
    /// Up, down, left, right (the paper).
    Four,
    /// The four plus diagonals, a diagonal only when both orthogonal neighbours are free.
    Eight,
}

impl ActionSet {
    /// Number of actions.
    pub fn len(self) -> usize {
        match self {
            ActionSet::Four => 4,
            ActionSet::Eight => 8,
        }
    }
    /// Never empty.
    pub fn is_empty(self) -> bool {
        false
    }
    /// The actions.
    pub fn actions(self) -> &'static [Action] {
        &Action::ALL[..self.len()]
    }
}

/// The payoff model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Model {
    /// The paper's shaped payoff: -1000 into a blocked cell, `3 + 1000 / (d' + 2)` when the
    /// intended next cell is closer to the goal (Euclidean, metres), 3 otherwise; the paper's
    /// backup `V = gamma * max_u [r + sum p V']`. The goal is absorbing with value `goal_reward`.
    Paper {
        /// Fixed value of the goal cell (default `1000 / (1 - gamma)`).
        goal_reward: f64,
    },
    /// Stochastic shortest path over admissible cells: a move costs its length in metres,
    /// an intended move into a blocked cell is an absorbing crash costing `crash_cost`, the goal
    /// is absorbing at 0. Values are minus the expected cost to the goal.
    ///
    /// A *slip* toward a blocked cell either leaves the robot where it was (`slip_crash =
    /// false`, the default: it bumps, as in the textbook grid worlds) or crashes too. With
    /// crashing slips the optimal policy learns to dither beside narrow passages, moving back
    /// and forth so that a lucky slip carries it in rather than risk a move along a wall; its
    /// deterministic rollout then loops (measured on the paper map: coverage 0.94).
    Shortest {
        /// Cost of a crash.
        crash_cost: f64,
        /// Whether a slip into a blocked cell is a crash (true) or a bump that stays (false).
        slip_crash: bool,
    },
}

impl Model {
    /// `"paper"` or `"shortest"`.
    pub fn name(&self) -> &'static str {
        match self {
            Model::Paper { .. } => "paper",
            Model::Shortest { .. } => "shortest",
        }
    }
}

/// The cell of a `width x height` grid reached from flat cell `i` by the move `a`, or `None`
/// off the grid.
#[inline]
pub fn step(width: usize, height: usize, i: usize, a: Action) -> Option<usize> {
    let (dc, dr) = a.delta();
    let c = (i % width) as i64 + dc as i64;
    let r = (i / width) as i64 + dr as i64;
    if c < 0 || r < 0 || c >= width as i64 || r >= height as i64 {
        None
    } else {
        Some(r as usize * width + c as usize)
    }
}

/// One outcome of an action: where the robot lands and with which probability.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Outcome {
    /// Flat cell index landed in (the same cell for a move off the map).
    pub to: usize,
    /// Probability.
    pub p: f64,
    /// Length of the move in metres (a move off the map, which stays, is charged its length too:
    /// the robot spent the time trying).
    pub length: f64,
}

/// A grid MDP for one goal.
///
/// States are the cells of a `width x height` grid (flat index `row * width + col`, row 0 at the
/// bottom). `blocked[i]` marks cells the robot's centre may not be in (the inflated map), one
/// bit a cell ([`Mask`]).
#[derive(Debug, Clone)]
pub struct GridMdp {
    width: usize,
    height: usize,
    resolution: f64,
    blocked: Mask,
    goal: usize,
    actions: ActionSet,
    slip: f64,
    model: Model,
    gamma: f64,
}

/// The paper's payoff into a blocked cell.
pub const PAPER_OBSTACLE_PAYOFF: f64 = -1000.0;
/// The paper's base payoff.
pub const PAPER_STEP_PAYOFF: f64 = 3.0;

impl GridMdp {
    /// Builds the problem.
    ///
    /// Errors: `width * height` overflowing ([`PlanError::SizeOverflow`]), empty grid or mask
    /// of the wrong size, goal off the grid or blocked, slip outside
    /// [0, 0.5], gamma outside (0, 1] (and gamma = 1 with the paper model, whose discounting
    /// needs gamma < 1), non-finite model numbers.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        width: usize,
        height: usize,
        resolution: f64,
        blocked: impl Into<Mask>,
        goal: (usize, usize),
        actions: ActionSet,
        slip: f64,
        model: Model,
        gamma: f64,
    ) -> Result<Self, PlanError> {
        let blocked: Mask = blocked.into();
        let bad = |m: String| Err(PlanError::BadParameter(m));
        let Some(cells) = width.checked_mul(height) else {
            return Err(PlanError::SizeOverflow { width, height });
        };
        if width == 0 || height == 0 || blocked.len() != cells {
            return bad(format!(
                "grid of {width} x {height} cells with a mask of {} cells",
                blocked.len()
            ));
        }
        if !(resolution.is_finite() && resolution > 0.0) {
            return bad(format!("resolution must be > 0, got {resolution}"));
        }
        if !(slip.is_finite() && (0.0..=0.5).contains(&slip)) {
            return bad(format!("slip must be in [0, 0.5], got {slip}"));
        }
        if !(gamma.is_finite() && gamma > 0.0 && gamma <= 1.0) {
            return bad(format!("gamma must be in (0, 1], got {gamma}"));
        }
        match model {
            Model::Paper { goal_reward } => {
                if gamma >= 1.0 {
                    return bad(format!(
                        "the paper model discounts every payoff and needs gamma < 1, got {gamma}"
                    ));
                }
                if !goal_reward.is_finite() {
                    return bad(format!("goal_reward must be finite, got {goal_reward}"));
                }
            }
            Model::Shortest { crash_cost, .. } => {
                if !(crash_cost.is_finite() && crash_cost >= 0.0) {
                    return bad(format!(
                        "crash_cost must be finite and >= 0, got {crash_cost}"
                    ));
                }
            }
        }
        let (gc, gr) = goal;
        if gc >= width || gr >= height {
            return bad(format!(
                "goal cell ({gc}, {gr}) is off the {width} x {height} grid"
            ));
        }
        let g = gr * width + gc;
        if blocked[g] {
            return Err(PlanError::GoalBlocked {
                goal: String::new(),
                col: gc,
                row: gr,
                why: "the cell is blocked or inside the inflated zone".into(),
            });
        }
        Ok(Self {
            width,
            height,
            resolution,
            blocked,
            goal: g,
            actions,
            slip,
            model,
            gamma,
        })
    }

    /// Columns.
    pub fn width(&self) -> usize {
        self.width
    }
    /// Rows.
    pub fn height(&self) -> usize {
        self.height
    }
    /// Number of states (cells).
    pub fn num_states(&self) -> usize {
        self.blocked.len()
    }
    /// Metres per cell.
    pub fn resolution(&self) -> f64 {
        self.resolution
    }
    /// Blocked mask.
    pub fn blocked(&self) -> &Mask {
        &self.blocked
    }
    /// Whether cell `i` is blocked.
    #[inline]
    pub fn is_blocked(&self, i: usize) -> bool {
        self.blocked.get(i)
    }
    /// Flat index of the goal.
    pub fn goal(&self) -> usize {
        self.goal
    }
    /// The action set.
    pub fn action_set(&self) -> ActionSet {
        self.actions
    }
    /// Slip probability (each side).
    pub fn slip(&self) -> f64 {
        self.slip
    }
    /// The payoff model.
    pub fn model(&self) -> Model {
        self.model
    }
    /// Discount factor.
    pub fn gamma(&self) -> f64 {
        self.gamma
    }

    /// Squared distance from cell `i` to the goal, in cells² (exact integer).
    #[inline]
    pub fn goal_sq(&self, i: usize) -> u64 {
        let (c, r) = (i % self.width, i / self.width);
        let (gc, gr) = (self.goal % self.width, self.goal / self.width);
        let dc = c.abs_diff(gc) as u64;
        let dr = r.abs_diff(gr) as u64;
        dc * dc + dr * dr
    }

    /// Cell reached from `i` by the move `a`, or `None` off the map.
    #[inline]
    pub fn neighbor(&self, i: usize, a: Action) -> Option<usize> {
        step(self.width, self.height, i, a)
    }

    /// The cells next to `i` on the map, in the order of the straight moves (up, down, left,
    /// right).
    #[inline]
    pub fn neighbors4(&self, i: usize) -> impl Iterator<Item = usize> {
        let (w, n) = (self.width, self.blocked.len());
        let c = i % w;
        [
            (i + w < n).then(|| i + w),
            (i >= w).then(|| i - w),
            (c > 0).then(|| i - 1),
            (c + 1 < w).then(|| i + 1),
        ]
        .into_iter()
        .flatten()
    }

    /// Whether action `a` may be taken in cell `i`: straight moves always; a diagonal only when
    /// both orthogonal neighbours it passes are on the map and not blocked (no corner cutting).
    #[inline]
    pub fn available(&self, i: usize, a: Action) -> bool {
        if !a.is_diagonal() {
            return true;
        }
        let [s1, s2] = a.slips();
        matches!(self.neighbor(i, s1), Some(j) if !self.blocked[j])
            && matches!(self.neighbor(i, s2), Some(j) if !self.blocked[j])
    }

    /// Length of move `a` in metres.
    #[inline]
    pub fn move_length(&self, a: Action) -> f64 {
        if a.is_diagonal() {
            std::f64::consts::SQRT_2 * self.resolution
        } else {
            self.resolution
        }
    }

    /// The outcomes of action `a` in cell `i`: the intended move with `1 - 2 slip`, each slip
    /// move with `slip` (outcomes with probability 0 are left out). A move off the map stays.
    /// In the shortest model without `slip_crash`, a slip into a blocked cell stays in `i`.
    pub fn outcomes(&self, i: usize, a: Action) -> Vec<Outcome> {
        let mut out = Vec::with_capacity(3);
        let [s1, s2] = a.slips();
        let bump = matches!(
            self.model,
            Model::Shortest {
                slip_crash: false,
                ..
            }
        );
        for (k, (m, p)) in [(a, 1.0 - 2.0 * self.slip), (s1, self.slip), (s2, self.slip)]
            .into_iter()
            .enumerate()
        {
            if p <= 0.0 {
                continue;
            }
            match self.neighbor(i, m) {
                Some(j) if k > 0 && bump && self.blocked[j] => out.push(Outcome {
                    to: i,
                    p,
                    length: self.move_length(m),
                }),
                Some(j) => out.push(Outcome {
                    to: j,
                    p,
                    length: self.move_length(m),
                }),
                None => out.push(Outcome {
                    to: i,
                    p,
                    length: self.move_length(m),
                }),
            }
        }
        out
    }

    /// The paper's payoff `r(x, u)` from the intended next cell.
    #[inline]
    pub fn paper_payoff(&self, i: usize, a: Action) -> f64 {
        let t = self.neighbor(i, a).unwrap_or(i);
        self.paper_payoff_to(i, t)
    }

    /// Paper model: the payoff of a move into cell `t` that brings the robot closer,
    /// `3 + 1000 / (d + 2)` rounded to f32 (d = metres from the cell centre to the goal's), or
    /// -1000 into a blocked cell. Computed when needed, not stored: a solve builds the array
    /// of all cells for its duration ([`GridMdp::closer_payoffs`]).
    #[inline]
    pub(crate) fn closer_payoff(&self, t: usize) -> f32 {
        if self.blocked[t] {
            return PAPER_OBSTACLE_PAYOFF as f32;
        }
        let (c, r) = (t % self.width, t / self.width);
        let (gc, gr) = (self.goal % self.width, self.goal / self.width);
        let d = (((c as f64 - gc as f64).powi(2) + (r as f64 - gr as f64).powi(2)).sqrt())
            * self.resolution;
        (PAPER_STEP_PAYOFF + 1000.0 / (d + 2.0)) as f32
    }

    /// [`GridMdp::closer_payoff`] of every cell (empty for the shortest model).
    pub(crate) fn closer_payoffs(&self) -> Vec<f32> {
        use rayon::prelude::*;
        match self.model {
            Model::Paper { .. } => (0..self.num_states())
                .into_par_iter()
                .map(|t| self.closer_payoff(t))
                .collect(),
            Model::Shortest { .. } => Vec::new(),
        }
    }

    /// The paper's payoff for intended next cell `t` from cell `i`.
    #[inline]
    pub(crate) fn paper_payoff_to(&self, i: usize, t: usize) -> f64 {
        if self.blocked[t] {
            PAPER_OBSTACLE_PAYOFF
        } else if self.goal_sq(t) < self.goal_sq(i) {
            self.closer_payoff(t) as f64
        } else {
            PAPER_STEP_PAYOFF
        }
    }

    /// The bracket of equations (1) and (2) for the paper model, or the one-step lookahead of
    /// the shortest model, evaluated with values `v`. `None` when `a` is not available.
    pub fn q_value(&self, v: &[f64], i: usize, a: Action) -> Option<f64> {
        if !self.available(i, a) {
            return None;
        }
        match self.model {
            Model::Paper { .. } => {
                let ev: f64 = self.outcomes(i, a).iter().map(|o| o.p * v[o.to]).sum();
                Some(self.paper_payoff(i, a) + ev)
            }
            Model::Shortest { crash_cost, .. } => {
                let mut q = 0.0;
                for o in self.outcomes(i, a) {
                    let next = if self.blocked[o.to] {
                        -crash_cost
                    } else {
                        self.gamma * v[o.to]
                    };
                    q += o.p * (next - o.length);
                }
                Some(q)
            }
        }
    }
}
