//! Generated floors for tests and benchmarks.

use crate::map::{Cell, OccupancyGrid};

/// A rooms-and-doors floor: a `width x height` grid (cells) of square rooms of `room` cells
/// separated by 1-cell walls, each wall between neighbouring rooms with a door of `door` cells
/// at a position drawn from `seed` (a small xorshift generator, so the floor is the same on
/// every platform), and a closed outer wall.
pub fn rooms_and_doors(
    width: usize,
    height: usize,
    room: usize,
    door: usize,
    resolution: f64,
    seed: u64,
) -> OccupancyGrid {
    let mut s = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
    let mut next = move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        s
    };
    let mut cells = vec![Cell::Free; width * height];
    let pitch = room + 1;
    for r in 0..height {
        for c in 0..width {
            if r == 0
                || c == 0
                || r == height - 1
                || c == width - 1
                || r % pitch == 0
                || c % pitch == 0
            {
                cells[r * width + c] = Cell::Occupied;
            }
        }
    }
    let door = door.min(room.saturating_sub(1)).max(1);
    // Vertical walls (c % pitch == 0): one door per room row.
    for wc in (pitch..width - 1).step_by(pitch) {
        for r0 in (1..height - 1).step_by(pitch) {
            let span = room.min(height - 1 - r0);
            if span <= door {
                continue;
            }
            let off = (next() as usize) % (span - door + 1);
            for r in r0 + off..r0 + off + door {
                cells[r * width + wc] = Cell::Free;
            }
        }
    }
    for wr in (pitch..height - 1).step_by(pitch) {
        for c0 in (1..width - 1).step_by(pitch) {
            let span = room.min(width - 1 - c0);
            if span <= door {
                continue;
            }
            let off = (next() as usize) % (span - door + 1);
            for c in c0 + off..c0 + off + door {
                cells[wr * width + c] = Cell::Free;
            }
        }
    }
    OccupancyGrid::new(width, height, resolution, [0.0, 0.0], cells)
        .expect("generated grid is valid")
}
