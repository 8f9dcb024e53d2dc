use super::MapError;

/// State of one occupancy-grid cell.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Cell {
    /// Known to be free.
    Free,
    /// Known to be occupied (a wall or an obstacle).
    Occupied,
    /// Not observed.
    Unknown,
}

/// Index of a cell in a grid: `col` grows with x, `row` grows with y (row 0 is the bottom).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct CellIndex {
    /// Column, 0 at the left (lowest x).
    pub col: usize,
    /// Row, 0 at the bottom (lowest y).
    pub row: usize,
}

/// Counts of each cell state.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
pub struct CellCounts {
    /// Free cells.
    pub free: usize,
    /// Occupied cells.
    pub occupied: usize,
    /// Unknown cells.
    pub unknown: usize,
}

/// A 2-D occupancy grid in the world frame (metres, x right, y up).
///
/// Cell `(col, row)` covers `origin + [col, col+1) * res` by `origin + [row, row+1) * res`,
/// with row 0 at the bottom. Cells are stored row-major from the bottom row up:
/// `cells[row * width + col]`.
#[derive(Debug, Clone, PartialEq)]
pub struct OccupancyGrid {
    width: usize,
    height: usize,
    resolution: f64,
    origin: [f64; 2],
    cells: Vec<Cell>,
}

impl OccupancyGrid {
    /// Builds a grid from cells stored bottom row first.
    ///
    /// Fails when `width * height` overflows ([`MapError::SizeOverflow`]),
    /// `cells.len() != width * height`, the grid is empty, the resolution is not a
    /// positive finite number or the origin is not finite.
    pub fn new(
        width: usize,
        height: usize,
        resolution: f64,
        origin: [f64; 2],
        cells: Vec<Cell>,
    ) -> Result<Self, MapError> {
        let Some(n) = width.checked_mul(height) else {
            return Err(MapError::SizeOverflow { width, height });
        };
        if width == 0 || height == 0 {
            return Err(MapError::BadParameter(format!(
                "map is empty ({width} x {height} cells)"
            )));
        }
        if cells.len() != n {
            return Err(MapError::BadParameter(format!(
                "map has {} cells, expected {width} x {height} = {n}",
                cells.len()
            )));
        }
        if !(resolution.is_finite() && resolution > 0.0) {
            return Err(MapError::BadParameter(format!(
                "resolution must be a positive number of metres per cell, got {resolution}"
            )));
        }
        if !(origin[0].is_finite() && origin[1].is_finite()) {
            return Err(MapError::BadParameter(format!(
                "origin must be finite, got [{}, {}]",
                origin[0], origin[1]
            )));
        }
        Ok(Self {
            width,
            height,
            resolution,
            origin,
            cells,
        })
    }

    /// Builds a grid from rows given top row first (the order of image and text formats).
    pub fn from_top_rows(
        width: usize,
        height: usize,
        resolution: f64,
        origin: [f64; 2],
        top_first: Vec<Cell>,
    ) -> Result<Self, MapError> {
        let mut cells = Vec::with_capacity(top_first.len());
        for row in top_first.chunks(width.max(1)).rev() {
            cells.extend_from_slice(row);
        }
        Self::new(width, height, resolution, origin, cells)
    }

    /// Number of columns.
    pub fn width(&self) -> usize {
        self.width
    }
    /// Number of rows.
    pub fn height(&self) -> usize {
        self.height
    }
    /// Number of cells.
    pub fn len(&self) -> usize {
        self.cells.len()
    }
    /// Always false: a grid has at least one cell.
    pub fn is_empty(&self) -> bool {
        self.cells.is_empty()
    }
    /// Metres per cell.
    pub fn resolution(&self) -> f64 {
        self.resolution
    }
    /// World position of the lower-left corner of cell (0, 0).
    pub fn origin(&self) -> [f64; 2] {
        self.origin
    }
    /// All cells, bottom row first.
    pub fn cells(&self) -> &[Cell] {
        &self.cells
    }
    /// World extent `[x0, y0, x1, y1]`.
    pub fn extent(&self) -> [f64; 4] {
        [
            self.origin[0],
            self.origin[1],
            self.origin[0] + self.width as f64 * self.resolution,
            self.origin[1] + self.height as f64 * self.resolution,
        ]
    }

    /// Flat index of a cell.
    #[inline]
    pub fn index(&self, c: CellIndex) -> usize {
        c.row * self.width + c.col
    }
    /// Cell of a flat index.
    #[inline]
    pub fn cell_of(&self, i: usize) -> CellIndex {
        CellIndex {
            col: i % self.width,
            row: i / self.width,
        }
    }
    /// State of a cell.
    #[inline]
    pub fn get(&self, c: CellIndex) -> Cell {
        self.cells[self.index(c)]
    }
    /// Sets the state of a cell.
    pub fn set(&mut self, c: CellIndex, v: Cell) {
        let i = self.index(c);
        self.cells[i] = v;
    }

    /// The 4-connected neighbours of flat cell `i` that lie on the map (east, west, north,
    /// south order: +x, -x, +y, -y).
    #[inline]
    pub fn neighbors4(&self, i: usize) -> impl Iterator<Item = usize> {
        let (w, h) = (self.width, self.height);
        let (c, r) = (i % w, i / w);
        [
            (c + 1 < w).then(|| i + 1),
            (c > 0).then(|| i - 1),
            (r + 1 < h).then(|| i + w),
            (r > 0).then(|| i - w),
        ]
        .into_iter()
        .flatten()
    }

    /// World position of a cell's centre.
    pub fn cell_center(&self, c: CellIndex) -> [f64; 2] {
        [
            self.origin[0] + (c.col as f64 + 0.5) * self.resolution,
            self.origin[1] + (c.row as f64 + 0.5) * self.resolution,
        ]
    }

    /// Cell containing a world point, or [`MapError::OffMap`].
    pub fn world_to_cell(&self, p: [f64; 2]) -> Result<CellIndex, MapError> {
        let fx = (p[0] - self.origin[0]) / self.resolution;
        let fy = (p[1] - self.origin[1]) / self.resolution;
        if !(fx.is_finite() && fy.is_finite())
            || fx < 0.0
            || fy < 0.0
            || fx >= self.width as f64
            || fy >= self.height as f64
        {
            let [x0, y0, x1, y1] = self.extent();
            return Err(MapError::OffMap {
                x: p[0],
                y: p[1],
                x0,
                x1,
                y0,
                y1,
            });
        }
        Ok(CellIndex {
            col: fx as usize,
            row: fy as usize,
        })
    }

    /// Counts of free, occupied and unknown cells.
    pub fn counts(&self) -> CellCounts {
        let mut n = CellCounts::default();
        for c in &self.cells {
            match c {
                Cell::Free => n.free += 1,
                Cell::Occupied => n.occupied += 1,
                Cell::Unknown => n.unknown += 1,
            }
        }
        n
    }

    /// Blocked mask: occupied cells, and unknown cells unless `unknown_is_free`.
    pub fn blocked_mask(&self, unknown_is_free: bool) -> Vec<bool> {
        self.cells
            .iter()
            .map(|c| match c {
                Cell::Free => false,
                Cell::Occupied => true,
                Cell::Unknown => !unknown_is_free,
            })
            .collect()
    }
}
