/// Errors of planning.
#[derive(Debug, thiserror::Error)]
pub enum PlanError {
    /// A parameter is out of range.
    #[error("{0}")]
    BadParameter(String),
    /// `width * height` does not fit in `usize`.
    #[error("grid of {width} x {height} cells is too large: width x height overflows")]
    SizeOverflow {
        /// Columns.
        width: usize,
        /// Rows.
        height: usize,
    },
    /// The goal is not a cell the robot may be in.
    #[error("goal '{goal}' at cell ({col}, {row}) is not admissible: {why}")]
    GoalBlocked {
        /// The goal's name.
        goal: String,
        /// Its column.
        col: usize,
        /// Its row.
        row: usize,
        /// Why (blocked, inside the inflated zone...).
        why: String,
    },
    /// Value iteration hit its sweep cap before the stopping rule held.
    #[error("value iteration did not converge in {sweeps} sweeps (last residual {residual:.3e}, threshold {threshold:.3e}); raise max_sweeps or loosen epsilon")]
    NotConverged {
        /// Sweeps done.
        sweeps: usize,
        /// Last residual (span or max-norm of the update).
        residual: f64,
        /// The threshold it had to fall below.
        threshold: f64,
    },
}
