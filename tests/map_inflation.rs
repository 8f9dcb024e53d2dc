//! The clearance field (Felzenszwalb-Huttenlocher EDT) and inflation against brute force on
//! many random grids.
mod common;

use common::XorShift;
use rescue_sim::map::{Cell, ClearanceField, InflatedMap, OccupancyGrid};

/// For every cell, the minimum over blocked cells of the squared centre distance in cells²
/// (`u32::MAX` when nothing is blocked).
fn brute_force(w: usize, h: usize, blocked: &[bool]) -> Vec<u32> {
    let pts: Vec<(i64, i64)> = (0..w * h)
        .filter(|&i| blocked[i])
        .map(|i| ((i % w) as i64, (i / w) as i64))
        .collect();
    (0..w * h)
        .map(|i| {
            let (c, r) = ((i % w) as i64, (i / w) as i64);
            pts.iter()
                .map(|&(bc, br)| ((bc - c).pow(2) + (br - r).pow(2)) as u32)
                .min()
                .unwrap_or(u32::MAX)
        })
        .collect()
}

/// Clearance in metres from a squared distance, as documented on [`ClearanceField`].
fn metres(sq: u32, res: f64) -> f64 {
    match sq {
        u32::MAX => f64::INFINITY,
        0 => 0.0,
        s => ((s as f64).sqrt() - 0.5) * res,
    }
}

/// A random grid: each cell occupied with probability `p_occ`, else unknown with `p_unk`.
fn random_grid(
    rng: &mut XorShift,
    w: usize,
    h: usize,
    p_occ: f64,
    p_unk: f64,
    res: f64,
) -> OccupancyGrid {
    let cells = (0..w * h)
        .map(|_| {
            let u = rng.unit();
            if u < p_occ {
                Cell::Occupied
            } else if u < p_occ + p_unk {
                Cell::Unknown
            } else {
                Cell::Free
            }
        })
        .collect();
    OccupancyGrid::new(
        w,
        h,
        res,
        [rng.range(-5.0, 5.0), rng.range(-5.0, 5.0)],
        cells,
    )
    .unwrap()
}

fn check_field(grid: &OccupancyGrid, blocked: &[bool], what: &str) -> Vec<u32> {
    let (w, h) = (grid.width(), grid.height());
    let field = ClearanceField::compute(grid, blocked);
    assert_eq!((field.width(), field.height()), (w, h));
    let want = brute_force(w, h, blocked);
    let metres_f32 = field.to_metres_f32();
    for i in 0..w * h {
        assert_eq!(
            field.squared_cells(i),
            want[i],
            "{what}: {w}x{h} cell ({}, {}) squared distance",
            i % w,
            i / w
        );
        let m = metres(want[i], grid.resolution());
        assert_eq!(field.clearance(i), m, "{what}: clearance of cell {i}");
        assert_eq!(field.clearance_at(grid.cell_of(i)), m);
        assert_eq!(metres_f32[i], m as f32);
        assert!(field.clearance(i) >= 0.0);
    }
    want
}

#[test]
fn clearance_field_matches_brute_force_on_random_grids() {
    let mut rng = XorShift::new(0x5eed);
    let densities = [0.0, 0.005, 0.02, 0.05, 0.1, 0.3, 0.5, 0.8, 0.95, 1.0];
    let mut n = 0;
    for round in 0..60 {
        for &p in &densities {
            // Sizes 1x1 .. 40x40, with thin strips now and then.
            let (w, h) = match round % 6 {
                0 => (1 + rng.below(40), 1),
                1 => (1, 1 + rng.below(40)),
                2 => (1 + rng.below(4), 1 + rng.below(40)),
                _ => (1 + rng.below(40), 1 + rng.below(40)),
            };
            let res = [0.05, 0.1, 0.25, 1.0][rng.below(4)];
            let grid = random_grid(&mut rng, w, h, p, 0.0, res);
            let blocked = grid.blocked_mask(false);
            check_field(&grid, &blocked, &format!("round {round} density {p}"));
            n += 1;
        }
    }
    assert_eq!(n, 600);
}

#[test]
fn clearance_field_special_grids() {
    let mut rng = XorShift::new(99);
    for &(w, h) in &[
        (1, 1),
        (1, 2),
        (2, 1),
        (2, 2),
        (3, 1),
        (40, 40),
        (40, 1),
        (1, 40),
        (37, 23),
    ] {
        let grid = OccupancyGrid::new(w, h, 0.1, [0.0, 0.0], vec![Cell::Free; w * h]).unwrap();
        // Nothing blocked: infinite clearance everywhere.
        let none = vec![false; w * h];
        let got = check_field(&grid, &none, "none blocked");
        assert!(got.iter().all(|&s| s == u32::MAX));
        // Everything blocked.
        let all = vec![true; w * h];
        let got = check_field(&grid, &all, "all blocked");
        assert!(got.iter().all(|&s| s == 0));
        // One blocked cell at each corner, and at a random place.
        for i in [0, w - 1, w * (h - 1), w * h - 1, rng.below(w * h)] {
            let mut one = vec![false; w * h];
            one[i] = true;
            check_field(&grid, &one, &format!("{w}x{h} one blocked at {i}"));
        }
        // A full blocked row and a full blocked column.
        let mut row = vec![false; w * h];
        let r = rng.below(h);
        row[r * w..(r + 1) * w].fill(true);
        check_field(&grid, &row, "full row");
        let mut col = vec![false; w * h];
        let c = rng.below(w);
        for r in 0..h {
            col[r * w + c] = true;
        }
        check_field(&grid, &col, "full column");
    }
}

#[test]
fn inflated_map_matches_brute_force_rule() {
    let mut rng = XorShift::new(2024);
    let mut checked = 0usize;
    let mut admissible_seen = 0usize;
    for round in 0..150 {
        let w = 1 + rng.below(40);
        let h = 1 + rng.below(40);
        let res = [0.05, 0.1, 0.2, 0.5][rng.below(4)];
        let p_occ = [0.0, 0.02, 0.1, 0.3, 0.7, 1.0][round % 6];
        let p_unk = [0.0, 0.05, 0.2][rng.below(3)];
        let grid = random_grid(&mut rng, w, h, p_occ, p_unk, res);
        // Radii in cells, including exact ties with achievable clearances (sqrt(s) - 0.5).
        let radii = [
            (0.0, 0.0),
            (0.5 * res, 0.0),
            (1.5 * res, 0.0),
            (1.0 * res, 0.5 * res),
            (0.17, 0.05),
            (2.7 * res, 0.1 * res),
            ((5f64.sqrt() - 0.5) * res, 0.0),
            (4.0 * res, 1.0 * res),
        ];
        for unknown_is_free in [false, true] {
            let blocked = grid.blocked_mask(unknown_is_free);
            let sq = brute_force(w, h, &blocked);
            for &(radius, margin) in &radii {
                let inf = InflatedMap::new(&grid, radius, margin, unknown_is_free);
                assert_eq!(inf.radius, radius);
                assert_eq!(inf.margin, margin);
                assert_eq!(inf.admissible.len(), w * h);
                let need = radius + margin;
                let mut count = 0;
                for i in 0..w * h {
                    // Ties count as admissible: clearance and need are both rounded floats,
                    // so the rule allows 1e-9 m of slack.
                    // The map's border is a wall too (the simulation's border colliders).
                    let (c, r) = (i % w, i / w);
                    let edge = ((c.min(w - 1 - c)).min(r.min(h - 1 - r)) as f64 + 0.5) * res;
                    let want =
                        !blocked[i] && metres(sq[i], res) >= need - 1e-9 && edge >= need - 1e-9;
                    assert_eq!(
                        inf.admissible[i], want,
                        "round {round}: {w}x{h} res {res} r {radius} m {margin} \
                         unknown_is_free {unknown_is_free} cell {i} sq {}",
                        sq[i]
                    );
                    count += want as usize;
                    checked += 1;
                }
                assert_eq!(inf.admissible_count(), count);
                admissible_seen += count;
            }
        }
    }
    assert!(checked > 100_000, "{checked}");
    assert!(admissible_seen > 0);
}
