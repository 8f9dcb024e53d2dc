//! Plane geometry shared by the modules.

/// Euclidean distance between two points, metres (the same formula, bit for bit, as the
/// simulation's controller uses).
#[inline]
pub fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
}
