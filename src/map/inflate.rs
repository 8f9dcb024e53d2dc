//! Clearance field (exact Euclidean distance transform) and inflation by the robot radius.
//!
//! The distance transform is Felzenszwalb and Huttenlocher's lower-envelope algorithm
//! (*Distance Transforms of Sampled Functions*, 2012): two 1-D passes, linear in the number
//! of cells, exact for the squared Euclidean distance between cell centres.

use super::{CellIndex, OccupancyGrid};

/// Every cell's clearance: the distance in metres from its centre to the nearest blocked cell.
///
/// The distance is measured from the cell centre to the *edge* of the nearest blocked cell along
/// the line of centres, `d_centres - resolution / 2`, which is exact for walls aligned with the
/// grid. Blocked cells have clearance 0 and... negative values never occur. A grid without any
/// blocked cell has infinite clearance everywhere.
#[derive(Debug, Clone, PartialEq)]
pub struct ClearanceField {
    width: usize,
    height: usize,
    resolution: f64,
    /// Squared distance between centres, in cells², per cell (`u32::MAX` if nothing is blocked).
    sq_cells: Vec<u32>,
}

impl ClearanceField {
    /// Computes the field from a blocked mask laid out like the grid's cells.
    pub fn compute(grid: &OccupancyGrid, blocked: &[bool]) -> Self {
        let (w, h) = (grid.width(), grid.height());
        assert_eq!(blocked.len(), w * h, "blocked mask does not match the grid");
        const INF: f64 = 1e20;
        let mut f = vec![0.0f64; w * h];
        // Pass 1: along columns (each column is a 1-D function over rows).
        let mut col_in = vec![0.0f64; h];
        let mut col_out = vec![0.0f64; h];
        let mut scratch = Scratch::new(w.max(h));
        for c in 0..w {
            for r in 0..h {
                col_in[r] = if blocked[r * w + c] { 0.0 } else { INF };
            }
            dt_1d(&col_in, &mut col_out, &mut scratch);
            for r in 0..h {
                f[r * w + c] = col_out[r];
            }
        }
        // Pass 2: along rows.
        let mut row_out = vec![0.0f64; w];
        let mut sq_cells = vec![0u32; w * h];
        for r in 0..h {
            dt_1d(&f[r * w..(r + 1) * w], &mut row_out, &mut scratch);
            for c in 0..w {
                let v = row_out[c];
                sq_cells[r * w + c] = if v >= INF * 0.5 {
                    u32::MAX
                } else {
                    v.round() as u32
                };
            }
        }
        Self {
            width: w,
            height: h,
            resolution: grid.resolution(),
            sq_cells,
        }
    }

    /// Squared distance in cells² from a cell centre to the nearest blocked cell centre.
    pub fn squared_cells(&self, i: usize) -> u32 {
        self.sq_cells[i]
    }

    /// Clearance of flat cell `i` in metres (`f64::INFINITY` when nothing is blocked).
    pub fn clearance(&self, i: usize) -> f64 {
        let s = self.sq_cells[i];
        if s == u32::MAX {
            f64::INFINITY
        } else if s == 0 {
            0.0
        } else {
            ((s as f64).sqrt() - 0.5) * self.resolution
        }
    }

    /// Clearance of a cell in metres.
    pub fn clearance_at(&self, c: CellIndex) -> f64 {
        self.clearance(c.row * self.width + c.col)
    }

    /// Number of columns.
    pub fn width(&self) -> usize {
        self.width
    }
    /// Number of rows.
    pub fn height(&self) -> usize {
        self.height
    }
    /// Clearance of every cell in metres, as `f32` (for figures and recorders).
    pub fn to_metres_f32(&self) -> Vec<f32> {
        (0..self.sq_cells.len())
            .map(|i| self.clearance(i) as f32)
            .collect()
    }
}

struct Scratch {
    v: Vec<usize>,
    z: Vec<f64>,
}
impl Scratch {
    fn new(n: usize) -> Self {
        Self {
            v: vec![0; n],
            z: vec![0.0; n + 1],
        }
    }
}

/// 1-D squared distance transform of a sampled function (Felzenszwalb & Huttenlocher).
fn dt_1d(f: &[f64], d: &mut [f64], s: &mut Scratch) {
    let n = f.len();
    let (v, z) = (&mut s.v, &mut s.z);
    let mut k = 0usize;
    v[0] = 0;
    z[0] = f64::NEG_INFINITY;
    z[1] = f64::INFINITY;
    for q in 1..n {
        loop {
            let p = v[k];
            let sq = ((f[q] + (q * q) as f64) - (f[p] + (p * p) as f64)) / (2.0 * (q - p) as f64);
            if sq <= z[k] && k > 0 {
                k -= 1;
                continue;
            }
            if sq <= z[k] {
                // k == 0 and the new parabola dominates everywhere.
                v[0] = q;
                z[0] = f64::NEG_INFINITY;
                z[1] = f64::INFINITY;
                break;
            }
            k += 1;
            v[k] = q;
            z[k] = sq;
            z[k + 1] = f64::INFINITY;
            break;
        }
    }
    k = 0;
    for (q, out) in d.iter_mut().enumerate().take(n) {
        while z[k + 1] < q as f64 {
            k += 1;
        }
        let p = v[k];
        let dq = q as f64 - p as f64;
        *out = dq * dq + f[p];
    }
}

/// A grid inflated by a robot radius plus a safety margin: the cells where a disc robot's
/// centre may be.
#[derive(Debug, Clone)]
pub struct InflatedMap {
    /// The clearance field of the original blocked cells.
    pub clearance: ClearanceField,
    /// `true` where the robot's centre may be: clearance >= radius + margin.
    pub admissible: Vec<bool>,
    /// The radius used, metres.
    pub radius: f64,
    /// The safety margin used, metres.
    pub margin: f64,
}

impl InflatedMap {
    /// Inflates `grid` (blocked = occupied, plus unknown unless `unknown_is_free`).
    pub fn new(grid: &OccupancyGrid, radius: f64, margin: f64, unknown_is_free: bool) -> Self {
        let blocked = grid.blocked_mask(unknown_is_free);
        let clearance = ClearanceField::compute(grid, &blocked);
        let need = radius + margin;
        // The map's border is a wall too (the simulation puts colliders around the map), so a
        // centre must also be `need` from the map's edge.
        let (w, h) = (grid.width(), grid.height());
        let res = grid.resolution();
        let edge = |i: usize| {
            let (c, r) = (i % w, i / w);
            let cells = (c.min(w - 1 - c)).min(r.min(h - 1 - r)) as f64 + 0.5;
            cells * res
        };
        let admissible = (0..grid.len())
            .map(|i| !blocked[i] && clearance.clearance(i) >= need - 1e-9 && edge(i) >= need - 1e-9)
            .collect();
        Self {
            clearance,
            admissible,
            radius,
            margin,
        }
    }

    /// Number of admissible cells.
    pub fn admissible_count(&self) -> usize {
        self.admissible.iter().filter(|&&a| a).count()
    }
}
