//! Streams a mission to Rerun: the static scene (map, inflation, goals, value functions and
//! policies), the robots over time, the events as a text log, the robots' states as state
//! timelines, and the safety metrics as scalars. Only this module talks to Rerun.
//!
//! # Entity paths (an interface: tools and tests rely on them)
//!
//! | path | archetype | when |
//! |---|---|---|
//! | `world` | `ViewCoordinates` RFU | static |
//! | `world/map` | `GridMap` (ROS values: 0 free, 100 occupied, 255 unknown; `RvizMap` colormap) | static |
//! | `world/map/inflated` | `GridMap`, ROS costmap value 99 on inadmissible free cells, 0 (transparent) elsewhere, `RvizCostmap`, opacity 0.45 | static |
//! | `world/exits/<name>` | `Points3D` with label | static |
//! | `world/victims/<name>` | `Points3D` with label | at t = 0, moved while carried, then green, "rescued" |
//! | `world/policy/<goal>/value` | `GridMap` F32 with `Viridis` (hidden in the blueprint) | static |
//! | `world/policy/<goal>/arrows` | `Arrows3D`, at most [`MAX_ARROWS`] per goal, admissible cells only (hidden in the blueprint) | static |
//! | `world/robots/<name>` | `Points3D` (radius = robot radius, colour = state, label) | every frame; one colour/label update when it exits |
//! | `world/belief` | `GridMap` of the team's belief (`[sensing]`; unknown grey, opacity 0.6 over the map) | every simulated second |
//! | `world/robots/<name>/scan` | `Points3D`: the lidar's returns (`[sensing]`), at most [`MAX_SCAN_POINTS`] | every scan |
//! | `world/robots/<name>/trail` | `LineStrips3D` of the path so far | every [`TRAIL_EVERY`]-th frame, at exit and at the end |
//! | `world/robots/<name>/sensor` | `LineStrips3D` circle of radius `radius + yield_distance`, moved by a `Transform3D` | geometry once, transform every frame, cleared at exit |
//! | `world/routes/<name>` | `LineStrips3D` of the robot's route in the joint plan (planned coordination) | at t = 0 and at every replan |
//! | `world/robots/<name>/yields_to` | `LineStrips3D` from the robot to the robot it holds for / stops for / clears the way for | when it starts yielding; cleared when it drives on |
//! | `events` | `TextLog`: each event's one text ([`crate::sim::Event::display`]) | every event |
//! | `state/<name>/phase`, `state/<name>/yield` | `StateChange` (`yield`: "driving", "holds for r3", "stops for r1", "clears the way for r1", the words of the events they start with) | on change |
//! | `metrics/separation/<a>-<b>`, `metrics/speed/<name>`, `metrics/wall_clearance/<name>` | `Scalars` (+ static `SeriesLines` colours) | every frame |
//!
//! Time-varying data is on two timelines: `sim_time` (a duration, seconds) and `step` (the
//! control tick, a sequence).
//!
//! Victims are not logged as *static* data in a mission, although they start where the
//! scenario puts them: static data shadows any temporal data of the same entity, which would
//! hide a carried victim's motion. [`log_plans`] (no mission) logs them static.
//!
//! # World frame, y up
//!
//! Rerun 0.36.3's 2-D view has no y-up option (its `ViewCoordinates2D` arrived later), and
//! `GridMap` is a 3-D visualizer (its affinity is the 3-D view; it places the texture's first
//! row at the top, `+y`). So the map view is a *3-D view* of `world`, with `world` declared
//! `ViewCoordinates::RFU` (x right, y forward, z up) and the blueprint's eye placed above the
//! building looking straight down with `+y` up on the screen. A 3-D view of 0.36.3 shows 2-D
//! archetypes (`Points2D`, `LineStrips2D`, `Arrows2D`) only under a pinhole camera, and a 2-D
//! view shows no `GridMap`, so the robots, trails, rings, goals and arrows are the 3-D
//! archetypes, on planes a few centimetres apart around `z = 0` (see [`layer`]), in true world
//! metres: hovering shows world coordinates, labels read normally, nothing is negated.
//!
//! # Blueprint
//!
//! The `rerun::blueprint::Blueprint` builder of 0.36.3 cannot set view properties (eye,
//! grid, bounds) nor per-entity visibility, so [`MapBlueprint`] writes the blueprint store
//! itself with the blueprint archetypes and sends it with `RecordingStream::send_blueprint`.

use std::collections::HashMap;
use std::f64::consts::TAU;
use std::time::{Duration, Instant};

use rerun::components::Text;
use rerun::external::re_log_types::BlueprintActivationCommand;
use rerun::external::re_sdk_types::blueprint::archetypes as bp;
use rerun::external::re_sdk_types::blueprint::components as bpc;
use rerun::external::re_sdk_types::external::uuid::Uuid;
use rerun::{
    Arrows3D, ChannelDatatype, Color, ColorModel, EntityPath, GridMap, LineStrips3D, Points3D,
    RecordingStream, RecordingStreamError, RecordingStreamResult, Scalars, StateChange, TextLog,
    TimeColumn, Transform3D, ViewCoordinates,
};

use crate::map::Cell;
use crate::plans::{GoalPlan, Plans};
use crate::scenario::{Floor, Scenario};
use crate::sim::{Event, EventKind, Frame, MissionReport, Names, Phase, RobotView, YieldStatus};
use crate::viz::{Recorder, Scene};
use rerun::components::TextLogLevel;

/// The duration timeline (simulated seconds).
pub const TIMELINE_TIME: &str = "sim_time";
/// The sequence timeline (control ticks).
pub const TIMELINE_STEP: &str = "step";
/// At most this many policy arrows per goal (the policy is subsampled on a coarser lattice).
pub const MAX_ARROWS: usize = 2500;
/// The lattice is at least this coarse, so that the arrow fields of several goals (each on its
/// own offset of the lattice) do not sit on top of each other.
pub const MIN_ARROW_STRIDE: usize = 2;
/// A robot's trail is re-logged every this many of its frames.
pub const TRAIL_EVERY: u64 = 5;
/// Trail points closer than this to the previous one are dropped, metres.
pub const TRAIL_SPACING: f64 = 0.2;
/// Segments of the yield-distance ring.
const RING_SEGMENTS: usize = 64;

/// What can go wrong while logging.
#[derive(Debug, thiserror::Error)]
pub enum RerunError {
    /// A log call failed.
    #[error("rerun logging failed: {0}")]
    Log(#[from] RecordingStreamError),
    /// Flushing the stream at the end failed (the .rrd may be incomplete).
    #[error("rerun flush failed: {0}")]
    Flush(#[from] rerun::sink::SinkFlushError),
}

// ---------------------------------------------------------------------------------------------
// Colours.

const C_TO_VICTIM: Color = Color(rerun::datatypes::Rgba32::from_rgb(70, 160, 255));
const C_TO_EXIT: Color = Color(rerun::datatypes::Rgba32::from_rgb(40, 200, 100));
const C_WAITING: Color = Color(rerun::datatypes::Rgba32::from_rgb(245, 170, 0));
const C_CLEARING: Color = Color(rerun::datatypes::Rgba32::from_rgb(220, 40, 160));
const C_EXITED: Color = Color(rerun::datatypes::Rgba32::from_rgb(150, 150, 150));
const C_FAILED: Color = Color(rerun::datatypes::Rgba32::from_rgb(90, 60, 60));
const C_VICTIM: Color = Color(rerun::datatypes::Rgba32::from_rgb(255, 70, 80));
const C_RESCUED: Color = Color(rerun::datatypes::Rgba32::from_rgb(0, 170, 90));
const C_EXIT: Color = Color(rerun::datatypes::Rgba32::from_rgb(30, 200, 60));
/// Trail colour per robot (cycled).
const TRAIL: [[u8; 3]; 6] = [
    [240, 110, 0],
    [120, 60, 200],
    [0, 160, 180],
    [160, 90, 40],
    [200, 0, 90],
    [90, 120, 0],
];
/// Policy arrow colour per goal (cycled), translucent.
const ARROWS: [[u8; 3]; 6] = [
    [70, 110, 200],
    [200, 80, 80],
    [40, 150, 90],
    [150, 90, 180],
    [180, 140, 30],
    [60, 150, 170],
];

fn rgba(c: [u8; 3], a: u8) -> Color {
    Color::from_unmultiplied_rgba(c[0], c[1], c[2], a)
}

/// The colour of a robot's state: yielding states first, then the phase.
pub fn state_color(phase: Phase, status: YieldStatus) -> Color {
    match (phase, status) {
        (Phase::Exited, _) => C_EXITED,
        (Phase::Failed | Phase::Trapped, _) => C_FAILED,
        (_, YieldStatus::Waiting(_)) => C_WAITING,
        (_, YieldStatus::Clearing(_)) => C_CLEARING,
        (Phase::ToVictim, YieldStatus::Driving) => C_TO_VICTIM,
        (Phase::ToExit, YieldStatus::Driving) => C_TO_EXIT,
    }
}

/// The state name shown in labels: `waiting` / `clearing` while yielding, else the phase.
pub fn state_name(phase: Phase, status: YieldStatus) -> &'static str {
    match (phase, status) {
        (Phase::Exited, _) => "exited",
        (Phase::Failed, _) => "failed",
        (Phase::Trapped, _) => "trapped",
        (_, YieldStatus::Driving) => phase.name(),
        (_, s) => s.name(),
    }
}

/// A world point on the plane `z` (see [`layer`]).
fn p3(p: [f64; 2], z: f32) -> [f32; 3] {
    [p[0] as f32, p[1] as f32, z]
}

/// Heights of the layers above the `z = 0` plane, metres: the view looks straight down, so
/// they only decide what is drawn on top (3-D views have no 2-D draw order).
pub mod layer {
    /// The occupancy grid.
    pub const MAP: f32 = -0.15;
    /// The team's belief (`[sensing]`), a veil over the truth where it is unknown.
    pub const BELIEF: f32 = -0.12;
    /// The value functions.
    pub const VALUE: f32 = -0.10;
    /// The inflation.
    pub const INFLATED: f32 = -0.05;
    /// Policy arrows.
    pub const ARROWS: f32 = 0.05;
    /// Trails.
    pub const TRAIL: f32 = 0.10;
    /// Yield-distance rings.
    pub const SENSOR: f32 = 0.15;
    /// Victims and exits.
    pub const GOALS: f32 = 0.20;
    /// Robots.
    pub const ROBOTS: f32 = 0.25;
    /// Lidar returns.
    pub const SCANS: f32 = 0.30;
    /// Frontier cells and exploration targets (`[knowledge]`).
    pub const FRONTIER: f32 = 0.32;
}

/// Most lidar returns a scan shows in the viewer (every k-th beam that hit something).
pub const MAX_SCAN_POINTS: usize = 120;

// ---------------------------------------------------------------------------------------------
// Static layers.

/// Grid rows top first (the order `GridMap` draws: its first row at `+y`).
fn top_first<T: Copy>(width: usize, height: usize, cells: impl Fn(usize) -> T) -> Vec<T> {
    let mut out = Vec::with_capacity(width * height);
    for row in (0..height).rev() {
        for col in 0..width {
            out.push(cells(row * width + col));
        }
    }
    out
}

/// A grid as ROS occupancy values (0 free, 100 occupied, 255 unknown), top row first, and
/// their image format.
fn ros_occupancy(grid: &crate::map::OccupancyGrid) -> (Vec<u8>, rerun::components::ImageFormat) {
    let (w, h) = (grid.width(), grid.height());
    let cells = grid.cells();
    let occ = top_first(w, h, |i| match cells[i] {
        Cell::Free => 0u8,
        Cell::Occupied => 100,
        Cell::Unknown => 255,
    });
    let fmt = rerun::components::ImageFormat::from_color_model(
        [w as u32, h as u32],
        ColorModel::L,
        ChannelDatatype::U8,
    );
    (occ, fmt)
}

fn grid_map(
    scn: &Scenario,
    data: Vec<u8>,
    format: rerun::components::ImageFormat,
    z: f32,
) -> GridMap {
    let [ox, oy] = scn.grid.origin();
    GridMap::new(data, format, scn.grid.resolution() as f32)
        .with_translation([ox as f32, oy as f32, z])
}

/// Logs the map and its inflation: static, or on the timeline (at the stream's time) when the
/// scenario has events that change it (static data cannot be overridden later).
fn log_map(rec: &RecordingStream, scn: &Scenario, floor: Floor<'_>) -> RecordingStreamResult<()> {
    let temporal = !scn.events.is_empty();
    let put = |path: &str, m: GridMap| {
        if temporal {
            rec.log(path, &m)
        } else {
            rec.log_static(path, &m)
        }
    };
    let (w, h) = (floor.grid.width(), floor.grid.height());
    let (occ, fmt) = ros_occupancy(floor.grid);
    put(
        "world/map",
        grid_map(scn, occ, fmt, layer::MAP).with_colormap(rerun::components::Colormap::RvizMap),
    )?;

    // Cells a robot's centre may not enter although they are not walls: ROS costmap value 99
    // ("inscribed"), 0 elsewhere, which the costmap colormap leaves transparent. (GridMap
    // ignores per-pixel alpha of RGBA data in 0.36.3: transparent pixels come out black.)
    let blocked = floor.grid.blocked_mask(floor.unknown_is_free);
    let inflated = top_first(w, h, |i| {
        if !floor.inflated.admissible[i] && !blocked[i] {
            99u8
        } else {
            0
        }
    });
    let fmt = rerun::components::ImageFormat::from_color_model(
        [w as u32, h as u32],
        ColorModel::L,
        ChannelDatatype::U8,
    );
    put(
        "world/map/inflated",
        grid_map(scn, inflated, fmt, layer::INFLATED)
            .with_colormap(rerun::components::Colormap::RvizCostmap)
            .with_opacity(0.45),
    )
}

/// The team's belief at `world/belief`: a GridMap with the map's colours (free white,
/// occupied black, unknown grey) at opacity 0.6 over the true map, so that the part of the
/// building no lidar has seen shows veiled.
fn log_belief(
    rec: &RecordingStream,
    belief: &crate::sensing::BeliefMap,
) -> RecordingStreamResult<()> {
    let g = belief.to_grid();
    let (occ, fmt) = ros_occupancy(&g);
    let [ox, oy] = g.origin();
    rec.log(
        "world/belief",
        &GridMap::new(occ, fmt, g.resolution() as f32)
            .with_translation([ox as f32, oy as f32, layer::BELIEF])
            .with_colormap(rerun::components::Colormap::RvizMap)
            .with_opacity(0.6),
    )
}

/// The value function of a goal as F32 (blocked cells get the lowest admissible value, so they
/// do not stretch the colour range).
fn log_value(rec: &RecordingStream, scn: &Scenario, plan: &GoalPlan) -> RecordingStreamResult<()> {
    let (w, h) = (plan.mdp.width(), plan.mdp.height());
    let v = &plan.solution.values;
    let blocked = plan.mdp.blocked();
    let lo = (0..v.len())
        .filter(|&i| !blocked[i] && v[i].is_finite())
        .map(|i| v[i])
        .fold(f64::INFINITY, f64::min);
    let lo = if lo.is_finite() { lo } else { 0.0 };
    let mut bytes = Vec::with_capacity(w * h * 4);
    for x in top_first(w, h, |i| {
        if blocked[i] || !v[i].is_finite() {
            lo
        } else {
            v[i]
        }
    }) {
        bytes.extend_from_slice(&(x as f32).to_le_bytes());
    }
    let fmt = rerun::components::ImageFormat::from_color_model(
        [w as u32, h as u32],
        ColorModel::L,
        ChannelDatatype::F32,
    );
    rec.log_static(
        format!("world/policy/{}/value", plan.name),
        &grid_map(scn, bytes, fmt, layer::VALUE)
            .with_colormap(rerun::components::Colormap::Viridis)
            .with_opacity(0.85),
    )
}

/// The cells of goal number `k` that get a policy arrow: admissible cells with an action on a
/// lattice of stride `s >=` [`MIN_ARROW_STRIDE`] (the smallest keeping at most [`MAX_ARROWS`]),
/// shifted by `k` so that the fields of different goals interleave.
pub fn arrow_cells(plan: &GoalPlan, k: usize) -> (usize, Vec<usize>) {
    let (w, h) = (plan.mdp.width(), plan.mdp.height());
    let at = |s: usize| -> Vec<usize> {
        let (oc, or) = [(0, 0), (1, 1), (1, 0), (0, 1)][k % 4];
        let (oc, or) = (oc % s, or % s);
        (0..w * h)
            .filter(|&i| {
                let (c, r) = (i % w, i / w);
                c % s == oc
                    && r % s == or
                    && !plan.mdp.is_blocked(i)
                    && plan.policy.action(i).is_some()
            })
            .collect()
    };
    let mut s = MIN_ARROW_STRIDE.max(1);
    loop {
        let cells = at(s);
        if cells.len() <= MAX_ARROWS || s >= w.max(h) {
            return (s, cells);
        }
        s += 1;
    }
}

fn log_arrows(
    rec: &RecordingStream,
    scn: &Scenario,
    plan: &GoalPlan,
    k: usize,
) -> RecordingStreamResult<()> {
    let (s, cells) = arrow_cells(plan, k);
    let res = scn.grid.resolution();
    let len = 0.45 * res * s as f64;
    let mut origins = Vec::new();
    let mut vectors = Vec::new();
    for i in cells {
        let Some(a) = plan.policy.action(i) else {
            continue;
        };
        let (dc, dr) = a.delta();
        let n = ((dc * dc + dr * dr) as f64).sqrt();
        let d = [dc as f64 / n * len, dr as f64 / n * len];
        let center = scn.grid.cell_center(scn.grid.cell_of(i));
        origins.push(p3(
            [center[0] - d[0] / 2.0, center[1] - d[1] / 2.0],
            layer::ARROWS,
        ));
        vectors.push(p3(d, 0.0));
    }
    rec.log_static(
        format!("world/policy/{}/arrows", plan.name),
        &Arrows3D::from_vectors(vectors)
            .with_origins(origins)
            .with_radii([(0.03 * res * s as f64) as f32])
            .with_colors([rgba(ARROWS[k % ARROWS.len()], 170)]),
    )
}

fn victim_points(pos: [f64; 2], label: String, color: Color) -> Points3D {
    Points3D::new([p3(pos, layer::GOALS)])
        .with_radii([0.7])
        .with_colors([color])
        .with_labels([label])
        .with_show_labels(true)
}

fn log_goals(
    rec: &RecordingStream,
    scn: &Scenario,
    victims_static: bool,
) -> RecordingStreamResult<()> {
    for e in &scn.exits {
        rec.log_static(
            format!("world/exits/{}", e.name),
            &Points3D::new([p3(e.position, layer::GOALS)])
                .with_radii([1.0])
                .with_colors([C_EXIT])
                .with_labels([e.name.clone()])
                .with_show_labels(true),
        )?;
    }
    for v in &scn.victims {
        let p = victim_points(v.position, v.name.clone(), C_VICTIM);
        if victims_static {
            rec.log_static(format!("world/victims/{}", v.name), &p)?;
        } else {
            rec.log(format!("world/victims/{}", v.name), &p)?;
        }
    }
    Ok(())
}

fn log_layers(
    rec: &RecordingStream,
    scn: &Scenario,
    plans: &Plans,
    victims_static: bool,
) -> RecordingStreamResult<()> {
    rec.log_static("world", &ViewCoordinates::RFU())?;
    log_map(rec, scn, scn.floor())?;
    for (k, plan) in plans.victims.iter().chain(plans.exits.iter()).enumerate() {
        log_value(rec, scn, plan)?;
        log_arrows(rec, scn, plan, k)?;
    }
    log_goals(rec, scn, victims_static)
}

/// Logs the static layers of a scenario and its plans (map, inflation, victims, exits, values,
/// policies), for `rescue-sim plan` without a mission. Victims are static here.
pub fn log_plans(
    rec: &RecordingStream,
    scn: &Scenario,
    plans: &Plans,
) -> RecordingStreamResult<()> {
    log_layers(rec, scn, plans, true)
}

// ---------------------------------------------------------------------------------------------
// Blueprint.

/// The viewer layout of a scenario: the map (3-D view from above, y up) on the left, the metrics
/// and the robots' state timelines on the right, the event log below; the time cursor follows the
/// end of the recording. Built with the blueprint archetypes (see the module docs) and sent with
/// [`MapBlueprint::send`].
#[derive(Debug, Clone)]
pub struct MapBlueprint {
    /// World extent `[x0, y0, x1, y1]`, metres.
    pub extent: [f64; 4],
    /// Goal names (victims then exits): their value and arrow layers start hidden.
    pub goals: Vec<String>,
    /// Make it the active blueprint (else only the default one).
    pub make_active: bool,
}

/// The blueprint of a scenario (see [`MapBlueprint`]).
pub fn blueprint(scn: &Scenario) -> MapBlueprint {
    MapBlueprint {
        extent: scn.grid.extent(),
        goals: scn.goals().map(|g| g.name.clone()).collect(),
        make_active: true,
    }
}

/// Deterministic blueprint ids (views and containers are addressed by UUID).
fn bp_id(k: u128) -> Uuid {
    Uuid::from_u128(0x7265_7363_7565_2d73_696d_0000_0000_0000 | k)
}

impl MapBlueprint {
    /// Eye position, look target and up vector for a top-down view of the whole building
    /// (vertical field of view of the 3-D view about 55 degrees; the height is chosen for a view
    /// about 1.75 times wider than high, the map view of the blueprint in a 16:9 window).
    pub fn eye(&self) -> ([f32; 3], [f32; 3], [f32; 3]) {
        let [x0, y0, x1, y1] = self.extent;
        let (cx, cy) = ((x0 + x1) / 2.0, (y0 + y1) / 2.0);
        let half = ((x1 - x0) / 2.0 / 1.75).max((y1 - y0) / 2.0) * 1.03;
        let z = half / (55f64.to_radians() / 2.0).tan();
        (
            [cx as f32, cy as f32, z as f32],
            [cx as f32, cy as f32, 0.0],
            [0.0, 1.0, 0.0],
        )
    }

    /// The blueprint store's messages for the recording's application.
    pub fn to_messages(
        &self,
        app_id: rerun::external::re_log_types::ApplicationId,
    ) -> RecordingStreamResult<Vec<rerun::log::LogMsg>> {
        let (bp_rec, storage) = rerun::RecordingStreamBuilder::new(app_id)
            .blueprint()
            .memory()?;
        bp_rec.set_time_sequence("blueprint", 0);

        let view = |rec: &RecordingStream,
                    id: Uuid,
                    class: &str,
                    name: &str,
                    origin: &str,
                    contents: &[&str]|
         -> RecordingStreamResult<String> {
            let path = format!("view/{id}");
            rec.log(
                format!("{path}/ViewContents"),
                &bp::ViewContents::new(
                    contents
                        .iter()
                        .map(|q| bpc::QueryExpression(q.to_string().into())),
                ),
            )?;
            rec.log(
                path.clone(),
                &bp::ViewBlueprint::new(bpc::ViewClass(class.to_string().into()))
                    .with_display_name(rerun::components::Name(name.to_string().into()))
                    .with_space_origin(origin),
            )?;
            Ok(path)
        };
        let container = |rec: &RecordingStream,
                         id: Uuid,
                         kind: bpc::ContainerKind,
                         children: &[String],
                         shares: &[f32]|
         -> RecordingStreamResult<String> {
            let path = format!("container/{id}");
            let mut arch = bp::ContainerBlueprint::new(kind).with_contents(
                children
                    .iter()
                    .map(|c| bpc::IncludedContent(c.as_str().into())),
            );
            if !shares.is_empty() {
                arch = match kind {
                    bpc::ContainerKind::Vertical => {
                        arch.with_row_shares(shares.iter().map(|&s| bpc::RowShare(s.into())))
                    }
                    _ => arch.with_col_shares(shares.iter().map(|&s| bpc::ColumnShare(s.into()))),
                };
            }
            rec.log(path.clone(), &arch)?;
            Ok(path)
        };

        // Map: a 3-D view of `world` seen from above.
        let map_id = bp_id(1);
        let map = view(&bp_rec, map_id, "3D", "building", "world", &["$origin/**"])?;
        let (pos, target, up) = self.eye();
        bp_rec.log(
            format!("{map}/EyeControls3D"),
            &bp::EyeControls3D::new()
                .with_kind(bpc::Eye3DKind::Orbital)
                .with_position(pos)
                .with_look_target(target)
                .with_eye_up(up),
        )?;
        bp_rec.log(
            format!("{map}/LineGrid3D"),
            &bp::LineGrid3D::new().with_visible(false),
        )?;
        bp_rec.log(
            format!("{map}/Background"),
            &bp::Background::new(bpc::BackgroundKind::SolidColor)
                .with_color(Color::from_rgb(235, 238, 242)),
        )?;
        // Policy layers start hidden (three overlapping arrow fields hide the run); the
        // viewer's eye toggles bring any of them back.
        for g in &self.goals {
            for layer in ["value", "arrows"] {
                let entity = rerun::EntityPath::from(format!("world/policy/{g}/{layer}"));
                let base =
                    bp::ViewContents::blueprint_base_visualizer_path_for_entity(map_id, &entity);
                bp_rec.log(base, &bp::EntityBehavior::new().with_visible(false))?;
            }
        }

        let whole_run = bp::TimeAxis::new().with_view_range(bpc::TimeRange(
            rerun::external::re_sdk_types::datatypes::TimeRange::EVERYTHING,
        ));
        let distances = view(
            &bp_rec,
            bp_id(2),
            "TimeSeries",
            "separation (m)",
            "metrics",
            &["metrics/separation/**"],
        )?;
        let clearance = view(
            &bp_rec,
            bp_id(6),
            "TimeSeries",
            "wall clearance (m)",
            "metrics",
            &["metrics/wall_clearance/**"],
        )?;
        let speed = view(
            &bp_rec,
            bp_id(3),
            "TimeSeries",
            "speed (m/s)",
            "metrics",
            &["metrics/speed/**"],
        )?;
        for v in [&distances, &clearance, &speed] {
            bp_rec.log(format!("{v}/TimeAxis"), &whole_run)?;
        }
        let states = view(
            &bp_rec,
            bp_id(4),
            "StateTimeline",
            "robot states",
            "state",
            &["$origin/**"],
        )?;
        let log = view(
            &bp_rec,
            bp_id(5),
            "TextLog",
            "events",
            "events",
            &["$origin"],
        )?;

        let right = container(
            &bp_rec,
            bp_id(10),
            bpc::ContainerKind::Vertical,
            &[distances, clearance, speed, states],
            &[1.0, 1.0, 1.0, 1.7],
        )?;
        let top = container(
            &bp_rec,
            bp_id(11),
            bpc::ContainerKind::Horizontal,
            &[map, right],
            &[2.0, 1.0],
        )?;
        let root = container(
            &bp_rec,
            bp_id(12),
            bpc::ContainerKind::Vertical,
            &[top, log],
            &[3.0, 1.0],
        )?;

        bp_rec.log(
            "viewport",
            &bp::ViewportBlueprint::new()
                .with_root_container(bpc::RootContainer(bp_id(12).into()))
                .with_auto_layout(false)
                .with_auto_views(false),
        )?;
        let _ = root;
        bp_rec.log(
            "blueprint_panel",
            &bp::PanelBlueprint::new().with_state(bpc::PanelState::Collapsed),
        )?;
        bp_rec.log(
            "selection_panel",
            &bp::PanelBlueprint::new().with_state(bpc::PanelState::Collapsed),
        )?;
        bp_rec.log(
            "time_panel",
            &bp::TimePanelBlueprint::new()
                .with_state(bpc::PanelState::Collapsed)
                .with_timeline(bpc::TimelineName(TIMELINE_TIME.into()))
                .with_play_state(bpc::PlayState::Following),
        )?;
        bp_rec.flush_blocking().ok();
        Ok(storage.take())
    }

    /// Sends the blueprint to `rec` (activating it unless `make_active` is false; it always
    /// becomes the application's default).
    pub fn send(&self, rec: &RecordingStream) -> RecordingStreamResult<()> {
        let app_id = rec
            .store_info()
            .map(|info| info.application_id().clone())
            .unwrap_or_else(|| rerun::external::re_log_types::ApplicationId::from("rescue-sim"));
        let msgs = self.to_messages(app_id)?;
        let Some(blueprint_id) = msgs.first().map(|m| m.store_id().clone()) else {
            return Ok(());
        };
        rec.send_blueprint(
            msgs,
            BlueprintActivationCommand {
                blueprint_id,
                make_active: self.make_active,
                make_default: true,
            },
        );
        Ok(())
    }
}

// ---------------------------------------------------------------------------------------------
// The recorder.

/// Buffered per-frame rows (robots, sensor rings, trails, carried victims, metrics) are sent
/// with `RecordingStream::send_columns`, one chunk per entity, at least every this many frames,
/// when [`BATCH_WALL`] has passed, before a robot's exit update (its own rows) and at the end.
///
/// Every chunk costs the file writer a fixed encoding overhead (about 35 us), so batches are
/// large: sending every 50 frames and at every event made the paper mission 2.2x slower than
/// headless, against 1.8x like this.
pub const BATCH_FRAMES: u32 = 1000;
/// Buffered rows are sent at the latest when the oldest is this old on the wall clock, so a live
/// viewer (paced in real time) is never further behind than this.
pub const BATCH_WALL: Duration = Duration::from_secs(1);

/// A point on both timelines (`step`, `sim_time` in nanoseconds, as `set_duration_secs` would
/// store it).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
struct Stamp {
    step: i64,
    nanos: i64,
}

impl Stamp {
    fn new(step: u64, secs: f64) -> Self {
        Self {
            step: step as i64,
            nanos: Self::nanos(secs),
        }
    }

    fn nanos(secs: f64) -> i64 {
        Duration::try_from_secs_f64(secs).map_or(0, |d| d.as_nanos() as i64)
    }
}

/// The time points of buffered rows.
#[derive(Debug, Clone, Default)]
struct Times {
    step: Vec<i64>,
    nanos: Vec<i64>,
}

impl Times {
    fn push(&mut self, t: Stamp) {
        self.step.push(t.step);
        self.nanos.push(t.nanos);
    }

    fn len(&self) -> usize {
        self.step.len()
    }

    /// The two time columns of the buffered rows; empties the buffer.
    fn take(&mut self) -> [TimeColumn; 2] {
        [
            TimeColumn::new_sequence(TIMELINE_STEP, self.step.drain(..)),
            TimeColumn::new_duration_nanos(TIMELINE_TIME, self.nanos.drain(..)),
        ]
    }
}

/// Buffered `Scalars` rows of one entity.
#[derive(Debug, Clone)]
struct ScalarRows {
    path: EntityPath,
    times: Times,
    values: Vec<f64>,
}

impl ScalarRows {
    fn new(path: String) -> Self {
        Self {
            path: path.into(),
            times: Times::default(),
            values: Vec::new(),
        }
    }

    fn push(&mut self, t: Stamp, v: f64) {
        self.times.push(t);
        self.values.push(v);
    }

    fn send(&mut self, rec: &RecordingStream) -> RecordingStreamResult<()> {
        if self.values.is_empty() {
            return Ok(());
        }
        let times = self.times.take();
        rec.send_columns(
            self.path.clone(),
            times,
            Scalars::new(self.values.drain(..)).columns_of_unit_batches()?,
        )
    }
}

/// A robot: its scene data, what was logged last, and its buffered rows.
#[derive(Debug, Clone)]
struct RobotTrack {
    name: String,
    radius: f64,
    ring: f64,
    frames: u64,
    trail: Vec<[f32; 3]>,
    last: Option<[f64; 2]>,
    phase: Option<Phase>,
    status: Option<YieldStatus>,
    exited: bool,
    path: EntityPath,
    sensor_path: EntityPath,
    trail_path: EntityPath,
    trail_color: Color,
    /// Trips whose trail was closed (the robot went back in).
    trips: u32,
    /// A lidar scan of it was logged (`[sensing]`).
    scanned: bool,
    /// The label of the state `label_state` (reused while the state lasts).
    label_state: &'static str,
    label: Text,
    /// Per-frame rows of `world/robots/<name>`, its sensor transform and its speed.
    times: Times,
    positions: Vec<[f32; 3]>,
    colors: Vec<Color>,
    labels: Vec<Text>,
    sensor: Vec<[f32; 3]>,
    speed: ScalarRows,
    clearance: ScalarRows,
    trail_times: Times,
    trails: Vec<Vec<[f32; 3]>>,
}

impl RobotTrack {
    fn new(k: usize, name: &str, radius: f64, ring: f64) -> Self {
        Self {
            name: name.to_string(),
            radius,
            ring,
            frames: 0,
            trail: Vec::new(),
            last: None,
            phase: None,
            status: None,
            exited: false,
            path: format!("world/robots/{name}").into(),
            sensor_path: format!("world/robots/{name}/sensor").into(),
            trail_path: format!("world/robots/{name}/trail").into(),
            trail_color: rgba(TRAIL[k % TRAIL.len()], 220),
            trips: 0,
            scanned: false,
            label_state: "",
            label: Text::from(name),
            times: Times::default(),
            positions: Vec::new(),
            colors: Vec::new(),
            labels: Vec::new(),
            sensor: Vec::new(),
            speed: ScalarRows::new(format!("metrics/speed/{name}")),
            clearance: ScalarRows::new(format!("metrics/wall_clearance/{name}")),
            trail_times: Times::default(),
            trails: Vec::new(),
        }
    }

    fn send(&mut self, rec: &RecordingStream) -> RecordingStreamResult<()> {
        let n = self.times.len();
        if n > 0 {
            let times = self.times.take();
            rec.send_columns(
                self.path.clone(),
                times.clone(),
                Points3D::update_fields()
                    .with_positions(self.positions.drain(..))
                    .with_radii(std::iter::repeat_n(self.radius as f32, n))
                    .with_colors(self.colors.drain(..))
                    .with_labels(self.labels.drain(..))
                    .with_many_show_labels(std::iter::repeat_n(true, n))
                    .columns_of_unit_batches()?,
            )?;
            rec.send_columns(
                self.sensor_path.clone(),
                times,
                Transform3D::update_fields()
                    .with_many_translation(self.sensor.drain(..))
                    .columns_of_unit_batches()?,
            )?;
        }
        self.speed.send(rec)?;
        self.clearance.send(rec)?;
        let n = self.trails.len();
        if n > 0 {
            let times = self.trail_times.take();
            rec.send_columns(
                self.trail_path.clone(),
                times,
                LineStrips3D::update_fields()
                    .with_strips(self.trails.drain(..))
                    .with_radii(std::iter::repeat_n(0.15f32, n))
                    .with_colors(std::iter::repeat_n(self.trail_color, n))
                    .columns_of_unit_batches()?,
            )?;
        }
        Ok(())
    }
}

/// A victim's buffered `Points3D` rows (it moves while carried, then turns "rescued").
#[derive(Debug, Clone)]
struct VictimRows {
    path: EntityPath,
    /// The label while in the building (its name, then "carried by").
    label: Text,
    times: Times,
    positions: Vec<[f32; 3]>,
    colors: Vec<Color>,
    labels: Vec<Text>,
    show: Vec<bool>,
}

impl VictimRows {
    fn push(&mut self, t: Stamp, pos: [f64; 2], label: Text, color: Color, show: bool) {
        self.times.push(t);
        self.positions.push(p3(pos, layer::GOALS));
        self.colors.push(color);
        self.labels.push(label);
        self.show.push(show);
    }

    fn send(&mut self, rec: &RecordingStream) -> RecordingStreamResult<()> {
        let n = self.times.len();
        if n == 0 {
            return Ok(());
        }
        let times = self.times.take();
        // As `victim_points`, row by row.
        rec.send_columns(
            self.path.clone(),
            times,
            Points3D::update_fields()
                .with_positions(self.positions.drain(..))
                .with_radii(std::iter::repeat_n(0.7f32, n))
                .with_colors(self.colors.drain(..))
                .with_labels(self.labels.drain(..))
                .with_many_show_labels(self.show.drain(..))
                .columns_of_unit_batches()?,
        )
    }
}

/// A [`Recorder`] that logs to a Rerun [`RecordingStream`] (a viewer, a file, a server).
///
/// The static scene and the rare updates (events, state changes, exits) are logged row by
/// row; the per-frame rows are buffered and sent column-wise (see [`BATCH_FRAMES`]), which
/// costs a fraction of a `log` call per row.
///
/// Logging never panics: the first error is kept (see [`RerunRecorder::take_error`]) and later
/// calls keep trying.
pub struct RerunRecorder {
    rec: RecordingStream,
    send_blueprint: bool,
    robots: Vec<RobotTrack>,
    victim_names: Vec<String>,
    /// Names for the events' text.
    names: Names,
    victims: Vec<Option<[f64; 2]>>,
    victim_rows: Vec<VictimRows>,
    separations: HashMap<(usize, usize), ScalarRows>,
    carrier: HashMap<usize, usize>,
    /// The time of the frame or event being logged.
    now: Stamp,
    /// Whether the stream's own time is `now` (it is set only before a row-wise log).
    stamped: bool,
    /// Frames buffered, and the wall time of the first.
    pending: u32,
    pending_since: Option<Instant>,
    error: Option<RerunError>,
    /// Planned coordination (a robot that waits *holds* at its stop).
    planned: bool,
}

impl RerunRecorder {
    /// Logs to `rec`; the blueprint is sent with the scene.
    pub fn new(rec: RecordingStream) -> Self {
        Self {
            rec,
            send_blueprint: true,
            planned: false,
            robots: Vec::new(),
            victim_names: Vec::new(),
            names: Names::default(),
            victims: Vec::new(),
            victim_rows: Vec::new(),
            separations: HashMap::new(),
            carrier: HashMap::new(),
            now: Stamp::default(),
            stamped: false,
            pending: 0,
            pending_since: None,
            error: None,
        }
    }

    /// Whether [`Recorder::scene`] sends [`blueprint`] (default true).
    pub fn with_blueprint(mut self, send: bool) -> Self {
        self.send_blueprint = send;
        self
    }

    /// The stream.
    pub fn stream(&self) -> &RecordingStream {
        &self.rec
    }

    /// The first logging error since the last call, if any.
    pub fn take_error(&mut self) -> Option<RerunError> {
        self.error.take()
    }

    fn keep<E: Into<RerunError>>(&mut self, r: Result<(), E>) {
        if let Err(e) = r {
            if self.error.is_none() {
                self.error = Some(e.into());
            }
        }
    }

    /// Makes `now` the time of the stream's row-wise `log` calls.
    fn stamp(&mut self) {
        if !self.stamped {
            self.rec.set_time_sequence(TIMELINE_STEP, self.now.step);
            self.rec
                .set_time(TIMELINE_TIME, Duration::from_nanos(self.now.nanos as u64));
            self.stamped = true;
        }
    }

    fn set_now(&mut self, t: Stamp) {
        if t != self.now {
            self.now = t;
            self.stamped = false;
        }
    }

    /// Sends every buffered row (keeps going after an error, returns the first).
    fn send_buffered(&mut self) -> RecordingStreamResult<()> {
        self.pending = 0;
        self.pending_since = None;
        let mut first = Ok(());
        let mut note = |r: RecordingStreamResult<()>| {
            if first.is_ok() {
                first = r;
            }
        };
        for r in &mut self.robots {
            note(r.send(&self.rec));
        }
        for v in &mut self.victim_rows {
            note(v.send(&self.rec));
        }
        for s in self.separations.values_mut() {
            note(s.send(&self.rec));
        }
        first
    }

    fn robot_name(&self, i: usize) -> String {
        self.robots
            .get(i)
            .map_or_else(|| format!("robot {i}"), |r| r.name.clone())
    }

    /// A victim found during the mission (index `i`, the next one) appears at `position`.
    fn add_victim(
        &mut self,
        i: usize,
        name: &str,
        position: [f64; 2],
    ) -> RecordingStreamResult<()> {
        if i != self.victim_rows.len() {
            return Ok(());
        }
        self.victim_names.push(name.to_string());
        self.victims.push(Some(position));
        let mut rows = VictimRows {
            path: format!("world/victims/{name}").into(),
            label: Text::from(name),
            times: Times::default(),
            positions: Vec::new(),
            colors: Vec::new(),
            labels: Vec::new(),
            show: Vec::new(),
        };
        rows.push(self.now, position, Text::from(name), C_VICTIM, true);
        self.victim_rows.push(rows);
        Ok(())
    }

    /// Robot `k` went back in: it is drawn and its sensor ring shown again.
    fn log_reentry(&mut self, k: usize) -> RecordingStreamResult<()> {
        let Some(r) = self.robots.get_mut(k) else {
            return Ok(());
        };
        r.exited = false;
        r.phase = None;
        r.status = None;
        // The trail of the trip before stays as a strip of its own; this trip's starts here
        // (one strip would join the exit it left by to the exit it comes back through).
        r.send(&self.rec)?;
        r.trips += 1;
        let done = std::mem::take(&mut r.trail);
        let trip_path = format!("{}/trip{}", r.trail_path, r.trips);
        let trail_color = r.trail_color;
        let (sensor, ring_r) = (r.sensor_path.clone(), r.ring);
        self.carrier.retain(|_, c| *c != k);
        self.stamp();
        if done.len() >= 2 {
            self.rec.log(
                trip_path,
                &LineStrips3D::new([done])
                    .with_radii([0.15f32])
                    .with_colors([trail_color]),
            )?;
        }
        let ring: Vec<[f32; 3]> = (0..=RING_SEGMENTS)
            .map(|j| {
                let a = TAU * j as f64 / RING_SEGMENTS as f64;
                [
                    (ring_r * a.cos()) as f32,
                    (ring_r * a.sin()) as f32,
                    layer::SENSOR,
                ]
            })
            .collect();
        self.rec.log(
            sensor,
            &LineStrips3D::new([ring])
                .with_radii([0.06])
                .with_colors([rgba([90, 90, 90], 150)]),
        )
    }

    /// The names of the victims robot `k` carries, in victim order (`None`: none).
    fn carried_names(&self, k: usize) -> Option<String> {
        let mut v: Vec<usize> = self
            .carrier
            .iter()
            .filter(|(_, r)| **r == k)
            .map(|(v, _)| *v)
            .collect();
        v.sort_unstable();
        (!v.is_empty()).then(|| {
            v.into_iter()
                .map(|i| self.victim_name(i))
                .collect::<Vec<_>>()
                .join(", ")
        })
    }

    fn victim_name(&self, i: usize) -> String {
        self.victim_names
            .get(i)
            .cloned()
            .unwrap_or_else(|| format!("victim {i}"))
    }

    /// Buffers the trail of robot `k` so far at `now`.
    fn push_trail(&mut self, k: usize) {
        let now = self.now;
        let r = &mut self.robots[k];
        if r.trail.len() < 2 {
            return;
        }
        r.trail_times.push(now);
        r.trails.push(r.trail.clone());
    }

    fn log_robot(&mut self, k: usize, v: &RobotView) -> RecordingStreamResult<()> {
        let now = self.now;
        let r = &mut self.robots[k];
        r.frames += 1;
        let p = p3(v.position, layer::TRAIL);
        if r.trail.last().is_none_or(|q| {
            ((q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2)).sqrt() as f64 >= TRAIL_SPACING
        }) {
            r.trail.push(p);
        }
        r.last = Some(v.position);
        let color = state_color(v.phase, v.status);
        let state = state_name(v.phase, v.status);
        if r.label_state != state {
            r.label_state = state;
            r.label = Text::from(format!("{} {state}", r.name));
        }
        r.times.push(now);
        r.positions.push([p[0], p[1], layer::ROBOTS]);
        r.colors.push(color);
        r.labels.push(r.label.clone());
        r.sensor.push([p[0], p[1], 0.0]);
        let speed = (v.velocity[0].powi(2) + v.velocity[1].powi(2)).sqrt();
        r.speed.push(now, speed);
        if v.wall_clearance.is_finite() {
            r.clearance.push(now, v.wall_clearance);
        }

        let phase_changed = r.phase != Some(v.phase);
        let status_changed = r.status != Some(v.status);
        if !(phase_changed || status_changed) {
            return Ok(());
        }
        r.phase = Some(v.phase);
        r.status = Some(v.status);
        let name = r.name.clone();
        let sensor = r.sensor_path.clone();
        let here = p;
        self.stamp();
        if phase_changed {
            self.rec.log(
                format!("state/{name}/phase"),
                &StateChange::single(v.phase.name()),
            )?;
        }
        if status_changed {
            let (reason, other) = match v.status {
                YieldStatus::Driving => ("driving".to_string(), None),
                YieldStatus::Waiting(j) => {
                    let verb = if self.planned {
                        "holds for"
                    } else {
                        // The word of the event it starts with (EventKind::Yield).
                        "stops for"
                    };
                    (format!("{verb} {}", self.robot_name(j)), Some(j))
                }
                YieldStatus::Clearing(j) => (
                    format!("clears the way for {}", self.robot_name(j)),
                    Some(j),
                ),
            };
            self.rec
                .log(format!("state/{name}/yield"), &StateChange::single(reason))?;
            // A line from the robot to the robot it yields to, while it does.
            let line = format!("world/robots/{name}/yields_to");
            match other.and_then(|j| self.robots.get(j)).and_then(|o| o.last) {
                Some(q) => self.rec.log(
                    line,
                    &LineStrips3D::new([[here, p3(q, layer::TRAIL)]])
                        .with_radii([0.05])
                        .with_colors([rgba([230, 120, 30], 220)]),
                )?,
                None => self.rec.log(line, &rerun::Clear::flat())?,
            }
        }
        let c = color.0.to_array();
        self.rec.log(
            sensor,
            &LineStrips3D::update_fields()
                .with_colors([Color::from_unmultiplied_rgba(c[0], c[1], c[2], 170)]),
        )
    }

    /// Logs robot `k`'s exit at `now`.
    fn log_exit(&mut self, k: usize) -> RecordingStreamResult<()> {
        let Some(r) = self.robots.get_mut(k) else {
            return Ok(());
        };
        if r.exited {
            return Ok(());
        }
        r.exited = true;
        // The robot's buffered rows go first: its exit update, at the time of its last frame,
        // must come after them to win.
        r.send(&self.rec)?;
        let name = r.name.clone();
        let (path, sensor) = (r.path.clone(), r.sensor_path.clone());
        let with = self.carried_names(k).map(|v| format!(" with {v}"));
        self.stamp();
        // The disc stays where it left, greyed out, its label hidden (it would cover the exit's;
        // hovering shows it); the ring goes.
        self.rec.log(
            path,
            &Points3D::update_fields()
                .with_colors([C_EXITED])
                .with_labels([format!("{name} exited{}", with.unwrap_or_default())])
                .with_show_labels(false),
        )?;
        self.rec.log(sensor, &rerun::Clear::flat())?;
        // Its lidar's last returns go with it.
        if self.robots[k].scanned {
            self.rec
                .log(format!("world/robots/{name}/scan"), &rerun::Clear::flat())?;
        }
        self.rec.log(
            format!("state/{name}/phase"),
            &StateChange::single(Phase::Exited.name()),
        )?;
        self.rec.log(
            format!("state/{name}/yield"),
            &StateChange::single(YieldStatus::Driving.name()),
        )?;
        self.push_trail(k);
        Ok(())
    }

    fn log_frame(&mut self, frame: &Frame) -> RecordingStreamResult<()> {
        self.set_now(Stamp::new(frame.step, frame.time));
        let now = self.now;
        let mut first = Ok(());
        for v in &frame.robots {
            if v.index >= self.robots.len() {
                continue;
            }
            let r = self.log_robot(v.index, v);
            if first.is_ok() {
                first = r;
            }
            if self.robots[v.index].frames % TRAIL_EVERY == 1 {
                self.push_trail(v.index);
            }
        }
        for (i, p) in frame.victims.iter().enumerate() {
            if i >= self.victims.len() || i >= self.victim_rows.len() || self.victims[i] == *p {
                continue;
            }
            match *p {
                Some(pos) => {
                    let rows = &mut self.victim_rows[i];
                    let label = rows.label.clone();
                    rows.push(now, pos, label, C_VICTIM, true);
                    self.victims[i] = Some(pos);
                }
                None => {
                    // Out of the building: stays where it left, marked rescued (its label is
                    // hidden, the robot's says it; hovering shows it).
                    let last = self.victims[i].unwrap_or([0.0, 0.0]);
                    let label = Text::from(format!("{} rescued", self.victim_name(i)));
                    self.victim_rows[i].push(now, last, label, C_RESCUED, false);
                    self.victims[i] = None;
                }
            }
        }
        for &(a, b, d) in &frame.separations {
            if !self.separations.contains_key(&(a, b)) {
                let path = format!(
                    "metrics/separation/{}-{}",
                    self.robot_name(a),
                    self.robot_name(b)
                );
                self.separations.insert((a, b), ScalarRows::new(path));
            }
            if let Some(s) = self.separations.get_mut(&(a, b)) {
                s.push(now, d);
            }
        }
        self.pending += 1;
        let since = *self.pending_since.get_or_insert_with(Instant::now);
        if self.pending >= BATCH_FRAMES || since.elapsed() >= BATCH_WALL {
            let r = self.send_buffered();
            if first.is_ok() {
                first = r;
            }
        }
        first
    }

    fn log_event(&mut self, e: &Event) -> RecordingStreamResult<()> {
        self.set_now(Stamp::new(e.step, e.time));
        self.stamp();
        self.names.note(e);
        let level = self.event_effects(e)?;
        let text = e.display(&self.names).to_string();
        self.rec
            .log("events", &TextLog::new(text).with_level(level))
    }

    /// What an event changes in the scene (who carries whom, a robot gone out or back in, a
    /// victim found, a sensor off), and the level of its line in the text log.
    fn event_effects(&mut self, e: &Event) -> RecordingStreamResult<&'static str> {
        use TextLogLevel as L;
        Ok(match &e.kind {
            EventKind::PickedUp { robot, victim } => {
                self.carrier.insert(*victim, *robot);
                let label = format!(
                    "{} (carried by {})",
                    self.victim_name(*victim),
                    self.robot_name(*robot)
                );
                if let Some(rows) = self.victim_rows.get_mut(*victim) {
                    rows.label = Text::from(label);
                }
                L::INFO
            }
            EventKind::Exited { robot, .. } => {
                self.log_exit(*robot)?;
                L::INFO
            }
            EventKind::Rescued { victim, .. } => {
                self.carrier.remove(victim);
                L::INFO
            }
            EventKind::Reentered { robot, .. } => {
                self.log_reentry(*robot)?;
                L::INFO
            }
            EventKind::VictimFound {
                victim,
                name,
                position,
            } => {
                self.add_victim(*victim, name, *position)?;
                L::WARN
            }
            EventKind::RobotFailed { robot, .. } => {
                // It senses nothing any more: its ring goes (the disc stays, in the failed colour).
                if let Some(r) = self.robots.get(*robot) {
                    let sensor = r.sensor_path.clone();
                    self.stamp();
                    self.rec.log(sensor, &rerun::Clear::flat())?;
                }
                L::ERROR
            }
            EventKind::GoFirst { .. }
            | EventKind::Replanned { .. }
            | EventKind::WallContact { .. }
            | EventKind::RobotContact { .. }
            | EventKind::Collapse { .. }
            | EventKind::CellsClosed { .. } => L::WARN,
            EventKind::VictimUnreachable { .. } | EventKind::Failure { .. } => L::ERROR,
            _ => L::INFO,
        })
    }

    /// The joint plan's routes, one thin line per robot in its trail colour, at `now` (on the
    /// timeline, not static, so that a replan's routes replace them).
    fn log_routes(&mut self, c: &crate::coord::Coordination) -> RecordingStreamResult<()> {
        self.stamp();
        for (k, r) in self.robots.iter().enumerate() {
            let pts: Vec<[f32; 3]> = c
                .route_points(k)
                .into_iter()
                .map(|q| p3(q, layer::TRAIL - 0.02))
                .collect();
            let path = format!("world/routes/{}", r.name);
            if pts.len() >= 2 {
                self.rec.log(
                    path,
                    &LineStrips3D::new([pts])
                        .with_radii([0.07])
                        .with_colors([rgba(TRAIL[k % TRAIL.len()], 90)]),
                )?;
            } else {
                self.rec.log(path, &rerun::Clear::flat())?;
            }
        }
        Ok(())
    }

    fn log_scene(&mut self, scene: &Scene<'_>) -> RecordingStreamResult<()> {
        let scn = scene.scenario;
        self.robots = scn
            .robots
            .iter()
            .enumerate()
            .map(|(k, r)| RobotTrack::new(k, &r.name, r.radius, r.radius + scn.sim.yield_distance))
            .collect();
        self.victim_names = scn.victims.iter().map(|v| v.name.clone()).collect();
        self.names = Names::of(scn);
        self.victims = scn.victims.iter().map(|v| Some(v.position)).collect();
        self.victim_rows = scn
            .victims
            .iter()
            .map(|v| VictimRows {
                path: format!("world/victims/{}", v.name).into(),
                label: Text::from(v.name.as_str()),
                times: Times::default(),
                positions: Vec::new(),
                colors: Vec::new(),
                labels: Vec::new(),
                show: Vec::new(),
            })
            .collect();
        self.separations.clear();
        self.carrier.clear();
        self.pending = 0;
        self.pending_since = None;
        if self.send_blueprint {
            blueprint(scn).send(&self.rec)?;
        }
        self.now = Stamp::default();
        self.stamped = false;
        self.stamp();
        log_layers(&self.rec, scn, scene.plans, false)?;
        self.planned = scene.coordination.is_some();
        if let Some(c) = scene.coordination {
            self.log_routes(c)?;
        }
        // Series colours: each robot's trail colour, the separation of a pair in grey.
        for (k, r) in self.robots.iter().enumerate() {
            let c = rgba(TRAIL[k % TRAIL.len()], 255);
            for m in ["speed", "wall_clearance"] {
                self.rec.log_static(
                    format!("metrics/{m}/{}", r.name),
                    &rerun::SeriesLines::new()
                        .with_colors([c])
                        .with_names([r.name.clone()]),
                )?;
            }
            for q in &self.robots[k + 1..] {
                self.rec.log_static(
                    format!("metrics/separation/{}-{}", r.name, q.name),
                    &rerun::SeriesLines::new()
                        .with_colors([Color::from_rgb(200, 200, 200)])
                        .with_names([format!("{}-{}", r.name, q.name)]),
                )?;
            }
        }
        for r in &self.robots {
            let ring: Vec<[f32; 3]> = (0..=RING_SEGMENTS)
                .map(|k| {
                    let a = TAU * k as f64 / RING_SEGMENTS as f64;
                    [
                        (r.ring * a.cos()) as f32,
                        (r.ring * a.sin()) as f32,
                        layer::SENSOR,
                    ]
                })
                .collect();
            self.rec.log(
                r.sensor_path.clone(),
                &LineStrips3D::new([ring])
                    .with_radii([0.06])
                    .with_colors([rgba([90, 90, 90], 150)]),
            )?;
        }
        Ok(())
    }
}

impl RerunRecorder {
    /// A scan's returns (walls and robots, not the beams that saw nothing) as points at
    /// `world/robots/<name>/scan`, subsampled to [`MAX_SCAN_POINTS`].
    fn log_scan(&mut self, scan: &crate::sensing::Scan) -> Result<(), RerunError> {
        let Some(track) = self.robots.get_mut(scan.robot) else {
            return Ok(());
        };
        track.scanned = true;
        let stride = scan.ranges.len().div_ceil(MAX_SCAN_POINTS).max(1);
        let points: Vec<[f32; 3]> = (0..scan.ranges.len())
            .step_by(stride)
            .filter(|&k| scan.returns[k] != crate::sensing::Return::Nothing)
            .map(|k| {
                let [x, y] = scan.endpoint(k);
                [x as f32, y as f32, layer::SCANS]
            })
            .collect();
        let path = format!("{}/scan", track.path);
        let color = track.trail_color;
        self.stamp();
        self.rec.log(
            path,
            &Points3D::new(points).with_radii([0.2]).with_colors([color]),
        )?;
        Ok(())
    }
}

impl Drop for RerunRecorder {
    /// Rows still buffered (a mission that never finished) are sent.
    fn drop(&mut self) {
        let _ = self.send_buffered();
    }
}

impl Recorder for RerunRecorder {
    fn scene(&mut self, scene: &Scene<'_>) {
        let r = self.log_scene(scene);
        self.keep(r);
    }

    fn frame(&mut self, frame: &Frame) {
        let r = self.log_frame(frame);
        self.keep(r);
    }

    fn event(&mut self, event: &Event) {
        let r = self.log_event(event);
        self.keep(r);
    }

    fn plan(&mut self, coordination: &crate::coord::Coordination) {
        let r = self.log_routes(coordination);
        self.keep(r);
    }

    fn scan(&mut self, scan: &crate::sensing::Scan) {
        let r = self.log_scan(scan);
        self.keep(r);
    }

    fn belief(&mut self, belief: &crate::sensing::BeliefMap, _time: f64) {
        self.stamp();
        let r = log_belief(&self.rec, belief);
        self.keep(r);
    }

    fn frontier(&mut self, cells: &[[f64; 2]], targets: &[(usize, [f64; 2])]) {
        self.stamp();
        let pts: Vec<[f32; 3]> = cells
            .iter()
            .map(|p| [p[0] as f32, p[1] as f32, layer::FRONTIER])
            .collect();
        let r = self.rec.log(
            "world/explore/frontier",
            &Points3D::new(pts)
                .with_radii([0.25])
                .with_colors([rerun::Color::from_rgb(255, 140, 0)]),
        );
        self.keep(r);
        let colors: Vec<rerun::Color> = targets
            .iter()
            .map(|&(k, _)| {
                self.robots
                    .get(k)
                    .map_or(rerun::Color::from_rgb(255, 255, 255), |t| t.trail_color)
            })
            .collect();
        let labels: Vec<String> = targets
            .iter()
            .map(|&(k, _)| {
                self.robots
                    .get(k)
                    .map_or(format!("r{k}"), |t| format!("{} target", t.name))
            })
            .collect();
        let pts: Vec<[f32; 3]> = targets
            .iter()
            .map(|(_, p)| [p[0] as f32, p[1] as f32, layer::FRONTIER])
            .collect();
        let r = self.rec.log(
            "world/explore/targets",
            &Points3D::new(pts)
                .with_radii([0.6])
                .with_colors(colors)
                .with_labels(labels),
        );
        self.keep(r);
    }

    fn map_changed(&mut self, change: &crate::sim::recorder::MapChange<'_>) {
        self.set_now(Stamp::new(change.step, change.time));
        self.stamp();
        let r = log_map(&self.rec, change.scenario, change.floor);
        self.keep(r);
    }

    fn finish(&mut self, report: &MissionReport) {
        self.set_now(Stamp {
            step: self.now.step,
            nanos: Stamp::nanos(report.sim_time_s),
        });
        for k in 0..self.robots.len() {
            if !self.robots[k].exited {
                self.push_trail(k);
            }
        }
        let r = self.send_buffered();
        self.keep(r);
        self.stamp();
        let summary =
            format!(
            "{}: {} in {:.1} s (seed {}), {} wall contacts, {} robot contacts, min separation {}",
            report.scenario,
            if report.success { "success" } else { "failure" },
            report.sim_time_s,
            report.seed,
            report.wall_contacts(),
            report.robot_contacts,
            report.min_separation_m.map_or("-".to_string(), |d| format!("{d:.2} m")),
        );
        let level = if report.success {
            rerun::components::TextLogLevel::INFO
        } else {
            rerun::components::TextLogLevel::ERROR
        };
        let r = self
            .rec
            .log("events", &TextLog::new(summary).with_level(level));
        self.keep(r);
        let r = self.rec.flush_blocking();
        self.keep(r);
    }
}
