//! The collision monitor between a robot's command and its body (like nav2's collision
//! monitor): a short shape cast of the disc along the command against the wall colliders and
//! the other discs, which slides the command along a wall it would touch and slows it so the
//! disc stops short of anything it would reach within the control tick.
//!
//! The other robots are taken as static discs grown by the distance they may travel in the same
//! tick (their speed times the tick), so whatever the order in which the robots' commands are
//! limited, and however the others' commands are changed, no two discs can meet within the
//! tick: each robot stops at least [`BUFFER`] short of the grown disc of every other.

use parry2d::math::{Pose, Vector};
use parry2d::query::{self, ShapeCastHit, ShapeCastOptions, ShapeCastStatus};
use parry2d::shape::Ball;
use rapier2d::prelude::{QueryFilter, Real};

use super::world::World;

/// Gap the monitor keeps to walls and grown discs, metres. Rapier reports a contact once two
/// surfaces come within its prediction distance (0.02 m at the default length unit: speculative
/// contacts count as active), so the gap must stay above that: the buffer, and at least half
/// of it for a disc already inside it.
pub const BUFFER: f64 = 0.08;

/// Another disc near the robot: centre, radius grown by its travel in this tick.
#[derive(Debug, Clone, Copy)]
pub struct Obstacle {
    /// Centre.
    pub centre: [f64; 2],
    /// Radius plus the distance it may travel in the tick.
    pub radius: f64,
}

fn options(max_toi: f64, target: f64) -> ShapeCastOptions {
    ShapeCastOptions {
        max_time_of_impact: max_toi as Real,
        target_distance: target as Real,
        stop_at_penetration: false,
        compute_impact_geometry_on_penetration: true,
    }
}

/// The command `v` (m/s) of a disc of `radius` at `pos`, limited for a tick of `tick` seconds
/// so that the disc neither touches a wall collider nor comes within [`BUFFER`] of `others`.
pub fn limit(
    world: &World,
    pos: [f64; 2],
    radius: f64,
    v: [f64; 2],
    tick: f64,
    others: &[Obstacle],
) -> [f64; 2] {
    let speed = (v[0] * v[0] + v[1] * v[1]).sqrt();
    if speed < 1e-9 {
        return v;
    }
    let disc = Disc {
        ball: Ball::new(radius as Real),
        pose: Pose::from_translation(Vector::new(pos[0] as Real, pos[1] as Real)),
        tick,
    };
    let v = slide(world, &disc, v);
    let v = keep_off_near(world, &disc, pos, radius, v, others);
    let frac = wall_fraction(world, &disc, v, speed).min(disc_fraction(&disc, v, others));
    [v[0] * frac, v[1] * frac]
}

/// The robot's disc where it stands, and the tick it is cast over.
struct Disc {
    ball: Ball,
    pose: Pose,
    tick: f64,
}

/// Walls: slides `v` along the first wall met (drops the velocity component into it), twice at
/// most (a corner).
fn slide(world: &World, d: &Disc, mut v: [f64; 2]) -> [f64; 2] {
    for _ in 0..2 {
        let vel = Vector::new(v[0] as Real, v[1] as Real);
        let Some((_, hit)) = world.monitor_physics().cast_shape(
            &d.pose,
            vel,
            &d.ball,
            options(d.tick, BUFFER),
            QueryFilter::only_fixed(),
        ) else {
            break;
        };
        // The pipeline's `normal1` is the wall's, pointing at the robot.
        let n = -hit.normal1;
        let into = v[0] * n.x as f64 + v[1] * n.y as f64;
        if into <= 0.0 {
            break;
        }
        v = [v[0] - into * n.x as f64, v[1] - into * n.y as f64];
    }
    v
}

/// At most this many walls and discs within [`BUFFER`] of one robot are kept apart exactly
/// (a fixed array: the monitor allocates nothing); with more, the robot stops for the tick.
const MAX_NEAR: usize = 32;

/// Walls and other discs already within [`BUFFER`]: the command nearest `v` that moves into
/// none of them (its component toward each is at most zero): the projection of `v` onto the
/// cone those half-planes leave ([`project_onto_cone`]). The disc slides along them; moving
/// square to the line toward one only ever widens the gap.
///
/// - Walls by a proximity query, not a cast: parry's shape cast with a target distance misses a
///   wall the disc stands at that distance to within rounding (0.07999 m against the buffer's
///   0.08: no hit, so neither [`slide`] nor [`wall_fraction`] held the command, and a slip
///   drove the disc into the wall: warehouse-s1088-n4 on the cell centres,
///   `tests/data/regressions`).
/// - Discs: without this, a disc pushed within the buffer (by noise, or because the other is
///   grown by its travel) froze whenever its command had the smallest component toward the
///   other; two robots that stood so, each steering back to its own route slightly toward the
///   other, were held face to face until the watchdog ended the mission (the lanes deadlocks of
///   rooms-s1001-n9, crowd-s1006-n12 and corridor-s1052-n9, `tests/data/regressions`).
/// - All at once: dropping the components one after another (walls, then discs: session 19)
///   can put back a component toward a wall already handled, which then only a cast at the
///   buffer's exact distance would catch.
fn keep_off_near(
    world: &World,
    d: &Disc,
    pos: [f64; 2],
    radius: f64,
    v: [f64; 2],
    others: &[Obstacle],
) -> [f64; 2] {
    let mut normals = [[0.0f64; 2]; MAX_NEAR];
    let mut k = 0usize;
    let mut overflow = false;
    // Unit length in f64 (parry's normals are f32): a projection then leaves no component.
    let mut push = |n: [f64; 2]| {
        let len = n[0].hypot(n[1]);
        if len < 1e-9 {
            return;
        }
        if k < MAX_NEAR {
            normals[k] = [n[0] / len, n[1] / len];
            k += 1;
        } else {
            overflow = true;
        }
    };
    let grown = Ball::new(d.ball.radius + BUFFER as Real);
    let pipeline = world
        .monitor_physics()
        .query_pipeline_with_filter(QueryFilter::only_fixed());
    for (_, collider) in pipeline.intersect_shape(d.pose, &grown) {
        if let Ok(Some(c)) = query::contact(
            &d.pose,
            &d.ball,
            collider.position(),
            collider.shape(),
            BUFFER as Real,
        ) {
            // `normal1` points from the robot toward the wall.
            push([c.normal1.x as f64, c.normal1.y as f64]);
        }
    }
    for o in others {
        let (dx, dy) = (o.centre[0] - pos[0], o.centre[1] - pos[1]);
        let dist = dx.hypot(dy);
        if dist > 1e-9 && dist - radius - o.radius < BUFFER {
            push([dx / dist, dy / dist]);
        }
    }
    if overflow {
        return [0.0, 0.0];
    }
    project_onto_cone(v, &normals[..k])
}

/// The nearest vector to `v` whose component along each unit normal of `normals` is at most
/// zero (to rounding): `v` itself when it is such a vector, else the nearest of its projections
/// onto one normal's line that is, else zero. In the plane the set is a cone whose faces are
/// those lines, so its nearest point to `v` lies on one face or at the apex.
pub fn project_onto_cone(v: [f64; 2], normals: &[[f64; 2]]) -> [f64; 2] {
    let dot = |a: [f64; 2], b: [f64; 2]| a[0] * b[0] + a[1] * b[1];
    let tol = 1e-9 * v[0].hypot(v[1]);
    let allowed = |w: [f64; 2]| normals.iter().all(|&n| dot(w, n) <= tol);
    if allowed(v) {
        return v;
    }
    let mut best: Option<([f64; 2], f64)> = None;
    for &n in normals {
        let into = dot(v, n);
        if into <= 0.0 {
            continue;
        }
        let w = [v[0] - into * n[0], v[1] - into * n[1]];
        let len2 = dot(w, w);
        if allowed(w) && best.is_none_or(|(_, b)| len2 > b) {
            best = Some((w, len2));
        }
    }
    best.map_or([0.0, 0.0], |(w, _)| w)
}

/// The fraction of the slid command `v` that stops the disc short of the next wall.
///
/// The pipeline reports the earliest hit only: a wall the disc already slides along (hit at
/// time 0, not approached) would hide the next wall of a corner, so such walls are left out
/// and the cast repeated.
fn wall_fraction(world: &World, d: &Disc, v: [f64; 2], speed: f64) -> f64 {
    let vel = Vector::new(v[0] as Real, v[1] as Real);
    // At most one a pass (four passes): a fixed array, so the monitor allocates nothing.
    let mut skip: [Option<rapier2d::prelude::ColliderHandle>; 4] = [None; 4];
    for pass in 0..4 {
        let keep = |h: rapier2d::prelude::ColliderHandle, _: &rapier2d::prelude::Collider| {
            !skip.contains(&Some(h))
        };
        let filter = QueryFilter::only_fixed().predicate(&keep);
        let first = world.monitor_physics().cast_shape(
            &d.pose,
            vel,
            &d.ball,
            options(d.tick, BUFFER),
            filter,
        );
        let Some((handle, hit)) = first else {
            break;
        };
        // Rounding: a slid command is only about 1e-9 off the wall's plane either way.
        let sliding = hit.status == ShapeCastStatus::PenetratingOrWithinTargetDist
            && v[0] * hit.normal1.x as f64 + v[1] * hit.normal1.y as f64 >= -1e-6 * speed;
        if sliding {
            skip[pass] = Some(handle);
            continue;
        }
        let wall = |target: f64| {
            let keep =
                |h: rapier2d::prelude::ColliderHandle, _: &rapier2d::prelude::Collider| h == handle;
            world
                .monitor_physics()
                .cast_shape(
                    &d.pose,
                    vel,
                    &d.ball,
                    options(d.tick, target),
                    QueryFilter::only_fixed().predicate(&keep),
                )
                .map(|(_, hit)| hit)
        };
        return fraction(wall, v, d.tick, -1.0);
    }
    1.0
}

/// The fraction of `v` that keeps the disc [`BUFFER`] short of every grown disc of `others`.
fn disc_fraction(d: &Disc, v: [f64; 2], others: &[Obstacle]) -> f64 {
    let vel = Vector::new(v[0] as Real, v[1] as Real);
    let mut frac = 1.0f64;
    for o in others {
        let other = Ball::new(o.radius as Real);
        let op = Pose::from_translation(Vector::new(o.centre[0] as Real, o.centre[1] as Real));
        let cast = |target: f64| {
            query::cast_shapes(
                &d.pose,
                vel,
                &d.ball,
                &op,
                Vector::ZERO,
                &other,
                options(d.tick, target),
            )
            .ok()
            .flatten()
        };
        frac = frac.min(fraction(cast, v, d.tick, 1.0));
    }
    frac
}

/// The fraction of the command that keeps the disc [`BUFFER`] short of the obstacle `cast`
/// (a shape cast for a target distance) within the tick. A disc already within the buffer (after
/// noise pushed it there) may still move as long as it stays half the buffer away, so that it
/// can slide along a wall or back away instead of freezing.
/// `sign` orients the hit's `normal1` from the robot toward the obstacle (-1 for the pipeline's
/// casts, whose first shape is the collider; +1 for a cast of the robot against a disc).
fn fraction(cast: impl Fn(f64) -> Option<ShapeCastHit>, v: [f64; 2], tick: f64, sign: f64) -> f64 {
    let Some(hit) = cast(BUFFER) else {
        return 1.0;
    };
    if hit.status != ShapeCastStatus::PenetratingOrWithinTargetDist {
        return (hit.time_of_impact as f64 / tick).clamp(0.0, 1.0);
    }
    match cast(BUFFER / 2.0) {
        None => 1.0,
        Some(h) if h.status == ShapeCastStatus::PenetratingOrWithinTargetDist => {
            let n = h.normal1;
            let speed = (v[0] * v[0] + v[1] * v[1]).sqrt();
            if sign * (v[0] * n.x as f64 + v[1] * n.y as f64) > 1e-6 * speed {
                0.0
            } else {
                1.0
            }
        }
        Some(h) => (h.time_of_impact as f64 / tick).clamp(0.0, 1.0),
    }
}
