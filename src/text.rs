//! Formatting helpers shared by the demo's reports and the command line.

/// `"12.3 s"`, or `"-"` for `None`.
pub fn opt_seconds(v: Option<f64>) -> String {
    v.map_or("-".into(), |t| format!("{t:.1} s"))
}
