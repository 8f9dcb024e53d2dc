//! The Rapier world: wall colliders merged from the occupancy grid, robot discs.

use std::sync::Mutex;

use rapier2d::prelude::*;

use crate::map::OccupancyGrid;

/// Distance from a robot's centre within which the nearest wall is measured, metres: clearances
/// beyond it are reported as infinite (they matter to no rule and no safety figure).
pub const WALL_QUERY_RANGE: f64 = 3.0;

/// An axis-aligned wall rectangle in world metres `[x0, y0, x1, y1]`.
pub type Rect = [f64; 4];

/// Merges the blocked cells into few rectangles, greedily: from each unmerged blocked cell
/// (bottom row first, left to right) extend right as far as possible, then up while the whole
/// span is blocked and unmerged. Every blocked cell is covered exactly once.
pub fn merge_rectangles(grid: &OccupancyGrid, blocked: &[bool]) -> Vec<Rect> {
    let (w, h) = (grid.width(), grid.height());
    let res = grid.resolution();
    let [ox, oy] = grid.origin();
    let mut used = vec![false; w * h];
    let mut out = Vec::new();
    for r in 0..h {
        let mut c = 0;
        while c < w {
            let i = r * w + c;
            if !blocked[i] || used[i] {
                c += 1;
                continue;
            }
            let mut c1 = c;
            while c1 + 1 < w && blocked[r * w + c1 + 1] && !used[r * w + c1 + 1] {
                c1 += 1;
            }
            let mut r1 = r;
            'grow: while r1 + 1 < h {
                for cc in c..=c1 {
                    let j = (r1 + 1) * w + cc;
                    if !blocked[j] || used[j] {
                        break 'grow;
                    }
                }
                r1 += 1;
            }
            for rr in r..=r1 {
                for cc in c..=c1 {
                    used[rr * w + cc] = true;
                }
            }
            out.push([
                ox + c as f64 * res,
                oy + r as f64 * res,
                ox + (c1 + 1) as f64 * res,
                oy + (r1 + 1) as f64 * res,
            ]);
            c = c1 + 1;
        }
    }
    out
}

/// The wall rectangles of a world on `grid`: the merged blocked cells and four walls closing the
/// map's border.
pub fn wall_rects(grid: &OccupancyGrid, blocked: &[bool]) -> Vec<Rect> {
    let mut walls = merge_rectangles(grid, blocked);
    let [x0, y0, x1, y1] = grid.extent();
    let t = grid.resolution();
    walls.extend([
        [x0 - t, y0 - t, x1 + t, y0],
        [x0 - t, y1, x1 + t, y1 + t],
        [x0 - t, y0, x0, y1],
        [x1, y0, x1 + t, y1],
    ]);
    walls
}

/// Collision events collected during a physics step.
#[derive(Default)]
pub(crate) struct EventSink {
    pub started: Mutex<Vec<(ColliderHandle, ColliderHandle)>>,
}

impl EventHandler for EventSink {
    fn handle_collision_event(
        &self,
        _bodies: &RigidBodySet,
        _colliders: &ColliderSet,
        event: CollisionEvent,
        _contact_pair: Option<&ContactPair>,
    ) {
        if let CollisionEvent::Started(a, b, _) = event {
            self.started.lock().expect("event sink lock").push((a, b));
        }
    }
    fn handle_contact_force_event(
        &self,
        _dt: Real,
        _bodies: &RigidBodySet,
        _colliders: &ColliderSet,
        _contact_pair: &ContactPair,
        _total_force_magnitude: Real,
    ) {
    }
    fn handle_soft_body_tear_event(&self, _soft_bodies: &SoftBodySet, _event: &SoftBodyTearEvent) {}
}

/// The physics world of a mission.
pub struct World {
    /// Rapier's bundled state.
    pub physics: PhysicsWorld,
    /// The wall rectangles.
    pub walls: Vec<Rect>,
    pub(crate) events: EventSink,
    /// The fixed body the wall colliders hang on.
    ground: RigidBodyHandle,
    /// Under `[knowledge]`, the walls the collision monitor sees: those the team has sensed
    /// (a query-only world of fixed colliders, never stepped). `None`: the monitor sees the
    /// true walls, as in every known-map mission.
    monitor: Option<MonitorWalls>,
}

/// The collision monitor's own walls, apart from the true colliders.
struct MonitorWalls {
    physics: PhysicsWorld,
    ground: RigidBodyHandle,
}

impl World {
    /// A world without gravity whose fixed colliders are the merged blocked cells of `grid`,
    /// plus four walls closing the map's border.
    pub fn new(grid: &OccupancyGrid, blocked: &[bool], dt: f64) -> Self {
        Self::with_walls(wall_rects(grid, blocked), dt)
    }

    /// A world without gravity whose fixed colliders are `walls` (see [`wall_rects`]).
    pub fn with_walls(walls: Vec<Rect>, dt: f64) -> Self {
        let mut physics = PhysicsWorld::new();
        physics.gravity = Vector::ZERO;
        physics.integration_parameters.dt = dt as Real;
        let ground = Self::insert_walls(&mut physics, &walls);
        let mut world = Self {
            physics,
            walls,
            events: EventSink::default(),
            ground,
            monitor: None,
        };
        world.refresh_queries();
        world
    }

    /// The world the collision monitor casts the discs against: the walls given by
    /// [`World::set_monitor_walls`] once there are any, else the true walls.
    pub fn monitor_physics(&self) -> &PhysicsWorld {
        self.monitor.as_ref().map_or(&self.physics, |m| &m.physics)
    }

    /// From now on the collision monitor sees `walls` instead of the true colliders (the
    /// robots' bodies still meet the true walls, and contacts are counted against them).
    pub fn set_monitor_walls(&mut self, walls: &[Rect]) {
        let mut physics = PhysicsWorld::new();
        physics.gravity = Vector::ZERO;
        let ground = Self::insert_walls(&mut physics, walls);
        physics.detect_collisions(&(), &());
        self.monitor = Some(MonitorWalls { physics, ground });
    }

    /// Adds `walls` to the monitor's walls (set by [`World::set_monitor_walls`] first).
    pub fn add_monitor_walls(&mut self, walls: &[Rect]) {
        let Some(m) = &mut self.monitor else { return };
        if walls.is_empty() {
            return;
        }
        for r in walls {
            m.physics
                .insert_collider(Self::wall_collider(r), Some(m.ground));
        }
        m.physics.detect_collisions(&(), &());
    }

    /// Replaces the wall colliders (after a collapse or a clear changed the map).
    pub fn set_walls(&mut self, walls: Vec<Rect>) {
        self.physics.remove_body_with_colliders(self.ground, true);
        self.ground = Self::insert_walls(&mut self.physics, &walls);
        self.walls = walls;
        self.refresh_queries();
    }

    /// Brings the broad phase, which scene queries read, up to date with the colliders
    /// inserted and removed since the last step, without advancing time. Without it the
    /// collision monitor's wall queries ([`World::wall_distance`], the shape casts of
    /// `safety::limit`) would see no walls at all in the control tick after [`World::set_walls`]
    /// (the old colliders gone, the new ones not yet in the tree), and a robot beside a wall
    /// could be driven into it (a regression found on a generated dead-end floor: a collapse
    /// elsewhere, and a robot 0.09 m from a wall touched it in the next tick). Contacts that
    /// start here are kept for the next [`World::step`] to return.
    fn refresh_queries(&mut self) {
        self.physics.detect_collisions(&(), &self.events);
    }

    /// A fixed body with one cuboid collider per wall rectangle.
    fn insert_walls(physics: &mut PhysicsWorld, walls: &[Rect]) -> RigidBodyHandle {
        let ground = physics.insert_body(RigidBodyBuilder::fixed());
        for r in walls {
            physics.insert_collider(Self::wall_collider(r), Some(ground));
        }
        ground
    }

    /// A cuboid collider covering the rectangle `r`.
    fn wall_collider(r: &Rect) -> ColliderBuilder {
        let hx = ((r[2] - r[0]) / 2.0) as Real;
        let hy = ((r[3] - r[1]) / 2.0) as Real;
        let cx = ((r[0] + r[2]) / 2.0) as Real;
        let cy = ((r[1] + r[3]) / 2.0) as Real;
        ColliderBuilder::cuboid(hx, hy)
            .translation(Vector::new(cx, cy))
            .friction(0.0)
    }

    /// Adds a robot disc: a dynamic body with locked rotation and a ball collider that reports
    /// collision events.
    pub fn add_robot(&mut self, start: [f64; 2], radius: f64) -> (RigidBodyHandle, ColliderHandle) {
        let body = RigidBodyBuilder::dynamic()
            .translation(Vector::new(start[0] as Real, start[1] as Real))
            .lock_rotations()
            .ccd_enabled(true)
            .can_sleep(false);
        let col = ColliderBuilder::ball(radius as Real)
            .friction(0.0)
            .restitution(0.0)
            .active_events(ActiveEvents::COLLISION_EVENTS);
        self.physics.insert(body, col)
    }

    /// One physics step; returns the collider pairs that started touching.
    pub fn step(&mut self) -> Vec<(ColliderHandle, ColliderHandle)> {
        self.physics.step_with_events(&(), &self.events);
        std::mem::take(&mut *self.events.started.lock().expect("event sink lock"))
    }

    /// Exact distance from `p` to the nearest wall collider's surface (negative inside), or
    /// infinity when no wall is within [`WALL_QUERY_RANGE`] (the query then prunes early).
    pub fn wall_distance(&self, p: [f64; 2]) -> f64 {
        Self::distance_in(&self.physics, p)
    }

    /// [`World::wall_distance`] to the walls the collision monitor sees
    /// ([`World::monitor_physics`]).
    pub fn monitor_wall_distance(&self, p: [f64; 2]) -> f64 {
        Self::distance_in(self.monitor_physics(), p)
    }

    fn distance_in(physics: &PhysicsWorld, p: [f64; 2]) -> f64 {
        let point = Vector::new(p[0] as Real, p[1] as Real);
        match physics.project_point(
            point,
            WALL_QUERY_RANGE as Real,
            true,
            QueryFilter::only_fixed(),
        ) {
            Some((_, proj)) => {
                let d = (proj.point - point).length() as f64;
                if proj.is_inside {
                    -d
                } else {
                    d
                }
            }
            None => f64::INFINITY,
        }
    }
}
