//! Phase 6c under `[knowledge]`: what the scans taught the team (the searched cells, victims
//! seen, the belief taken into the planning building at most once a second), and the rounds
//! that send free robots to frontiers ([`ExploreRounds`], a [`Targets`]). The rules are in
//! `docs/exploration.md`; the frontier and its assignment in [`crate::explore`].

use super::comm::OwnMaps;
use super::joint::PlanState;
use super::sense::Sensing;
use super::state::MissionState;
use super::tasks::{Targets, TaskRounds};
use crate::explore::{self, Candidate, Frontier, View};
use crate::map::Cell;
use crate::scenario::{Comm, ExploreStrategy, GoalSpec, Knowledge, Scenario};
use crate::sensing::BeliefMap;
use crate::sim::controller::dist;
use crate::sim::recorder::Recorder;

/// Seconds between two updates of the planning building from the belief.
pub const SYNC_PERIOD: f64 = 1.0;

/// How far (metres, over believed-free cells) a frontier group's standing point may be from it.
pub const STAND_REACH: f64 = 4.0;

/// Distance (metres) within which a standing point counts as one blacklisted.
pub const BLACKLIST_RADIUS: f64 = 1.0;

/// Rounds whose targets admitted no joint plan before a target is given up.
pub const MAX_PLAN_FAILURES: u32 = 3;

/// Seconds after such a round before the next is asked for.
pub const RETRY_AFTER: f64 = 2.0;

/// Seconds after a round before a robot waiting where it stands asks for another.
pub const WAIT_ASK: f64 = 5.0;

/// A robot within this distance (metres) of its target has reached it.
const ARRIVED: f64 = 0.5;

/// A victim of the scenario under `[knowledge]`.
#[derive(Debug, Clone)]
pub(crate) struct Hidden {
    pub spec: GoalSpec,
    /// Seen (or reported).
    pub found: bool,
}

/// A standing point given up.
#[derive(Debug, Clone, Copy)]
pub(crate) struct GivenUp {
    pub at: [f64; 2],
    /// Given up for a jam (its rounds admitted no joint plan: the robots around it, not the
    /// building, kept the plan from it) and not given its second chance yet.
    pub may_return: bool,
}

/// A round's frontier cells and each explorer's standing point (robot, point), for the viewer.
type Shown = (Vec<[f64; 2]>, Vec<(usize, [f64; 2])>);

/// What the team has searched and where exploration stands.
#[derive(Debug, Clone)]
pub(crate) struct Exploration {
    /// Per cell: a beam crossed it within the victim range.
    pub searched: Vec<bool>,
    /// Per robot: cells it was first to search since its last target was given.
    pub searched_by: Vec<usize>,
    /// The victim range, metres.
    pub see: f64,
    pub victims: Vec<Hidden>,
    /// Standing points given up (reached without gain, or admitting no joint plan).
    pub blacklist: Vec<GivenUp>,
    /// Frontier groups without a standing point, and blacklisted targets, at the last round.
    pub unreachable: Vec<[f64; 2]>,
    /// No target is left (or every expected victim is found): free robots head out.
    pub over: bool,
    /// Targets whose round admitted no joint plan, with how many times; one is given up at
    /// [`MAX_PLAN_FAILURES`].
    failures: Vec<([f64; 2], u32)>,
    /// Targets given their second chance ([`Exploration::reprieve_jammed`]): a second jam
    /// gives them up for good.
    reprieved: Vec<[f64; 2]>,
    /// A round is asked for again at this time (after a round whose targets admitted no plan).
    retry_at: Option<f64>,
    /// Rounds in a row whose targets admitted no plan as given: the retry waits
    /// [`RETRY_AFTER`] doubled for each after the first (at most 4 times: 8 s, well within the
    /// watchdog's 30 s), and robots waiting
    /// where they stand call no round meanwhile.
    stalls: u32,
    /// When the last round was held.
    last_round: f64,
    /// The last round's frontier cells and targets, for the recorder (sent once, then `None`).
    shown: Option<Shown>,
    /// Per cell: a wall of the collision monitor's ([`monitor_sensed_walls`]).
    monitor_walls: Vec<bool>,
    /// With `knowledge.comm = "range"`: each robot's own map and searched cells.
    pub own: Option<OwnMaps>,
    /// Per robot: the frontier target the last round gave it (`None`: told to wait where it
    /// stands). A robot whose target is not this one waits (held back when the round's
    /// targets admitted no plan, too).
    heading_to: Vec<Option<[f64; 2]>>,
    next_sync: f64,
    strategy: ExploreStrategy,
    min_cells: usize,
    expected: Option<usize>,
}

impl Exploration {
    pub fn new(scn: &Scenario, k: &Knowledge) -> Self {
        // `[knowledge]` turns `[sensing]` on (validation), with its defaults when absent.
        let see = scn.sensing.unwrap_or_default().victim_range_m;
        Self {
            searched: vec![false; scn.grid.len()],
            searched_by: vec![0; scn.robots.len()],
            see,
            victims: k
                .victims
                .iter()
                .map(|(spec, known)| Hidden {
                    spec: spec.clone(),
                    found: *known,
                })
                .collect(),
            blacklist: Vec::new(),
            unreachable: Vec::new(),
            over: false,
            failures: Vec::new(),
            reprieved: Vec::new(),
            retry_at: None,
            stalls: 0,
            last_round: 0.0,
            shown: None,
            monitor_walls: Vec::new(),
            heading_to: vec![None; scn.robots.len()],
            own: match k.comm {
                Comm::Shared => None,
                Comm::Range(range) => Some(OwnMaps::new(scn, range)),
            },
            next_sync: 0.0,
            strategy: k.strategy,
            min_cells: (k.min_frontier_m / scn.grid.resolution()).ceil().max(1.0) as usize,
            expected: k.expected_victims,
        }
    }

    /// Names of the victims no robot has seen.
    pub fn unfound(&self) -> Vec<String> {
        self.victims
            .iter()
            .filter(|v| !v.found)
            .map(|v| v.spec.name.clone())
            .collect()
    }

    /// Whether the team has found the victims it was told to expect.
    fn expected_found(&self, found_now: usize) -> bool {
        self.expected.is_some_and(|e| found_now >= e)
    }

    /// A round's targets admitted no plan as given: back off (see `stalls`).
    fn stall(&mut self, now: f64) {
        self.stalls += 1;
        let wait = RETRY_AFTER * f64::from(1u32 << (self.stalls - 1).min(2));
        self.retry_at = Some(now + wait);
    }

    fn blacklisted(&self, p: [f64; 2]) -> bool {
        self.blacklist
            .iter()
            .any(|b| dist(b.at, p) < BLACKLIST_RADIUS)
    }

    /// A round with target `t` admitted no joint plan: at [`MAX_PLAN_FAILURES`] such rounds
    /// it is given up. Returns whether it was.
    fn count_failure(&mut self, t: [f64; 2]) -> bool {
        match self
            .failures
            .iter_mut()
            .find(|f| dist(f.0, t) < BLACKLIST_RADIUS)
        {
            Some(f) => {
                f.1 += 1;
                if f.1 == MAX_PLAN_FAILURES {
                    self.give_up_jammed(t);
                    return true;
                }
            }
            None => self.failures.push((t, 1)),
        }
        false
    }

    /// Target `t`'s rounds admitted no joint plan [`MAX_PLAN_FAILURES`] times: it is given up,
    /// for now if it has not had its second chance, else for good; the rounds back off from
    /// the start again (what the next round does has changed).
    fn give_up_jammed(&mut self, t: [f64; 2]) {
        let may_return = !self
            .reprieved
            .iter()
            .any(|&b| dist(b, t) < BLACKLIST_RADIUS);
        self.blacklist.push(GivenUp { at: t, may_return });
        self.stalls = 0;
    }

    /// When no other target is left, the targets given up for jams get their second chance:
    /// the robots that jammed around them have mostly left or stand idle by then, so a joint
    /// plan to them usually exists (a stress run over generated floors ended with a victim
    /// not found beside a target given up for three jams early in the search). Each target
    /// gets one, so the search still ends. Returns whether any target came back.
    fn reprieve_jammed(&mut self) -> bool {
        let back: Vec<[f64; 2]> = self
            .blacklist
            .iter()
            .filter(|b| b.may_return)
            .map(|b| b.at)
            .collect();
        if back.is_empty() {
            return false;
        }
        self.blacklist.retain(|b| !b.may_return);
        self.failures
            .retain(|f| !back.iter().any(|&j| dist(f.0, j) < BLACKLIST_RADIUS));
        self.reprieved.extend(back);
        // Their rounds back off from the start again.
        self.stalls = 0;
        true
    }
}

/// Phase 6c: the scans of this tick (`scanned`) searched cells and may have seen victims; the
/// belief goes into the planning building once a [`SYNC_PERIOD`].
pub(crate) fn after_scans(
    st: &mut MissionState<'_>,
    sensing: &Sensing,
    scanned: bool,
    rec: &mut dyn Recorder,
) {
    if st.explore.is_none() {
        return;
    }
    if let Some((cells, targets)) = st.explore.as_mut().and_then(|x| x.shown.take()) {
        rec.frontier(&cells, &targets);
    }
    if scanned {
        super::comm::integrate_own(st, sensing);
        mark_searched(st, sensing);
        monitor_seen_walls(st, sensing);
        see_victims(st, rec);
    }
    let due = st
        .explore
        .as_ref()
        .is_some_and(|x| st.time() + 1e-9 >= x.next_sync);
    if due {
        if let Some(x) = &mut st.explore {
            x.next_sync += SYNC_PERIOD;
        }
        super::comm::merge_in_range(st);
        sync_belief(st, sensing, rec);
    }
}

/// The collision monitor sees the walls of the team's building (the prior's, the look
/// around's and the belief's occupied cells, and the map's border), never a true wall the team
/// has not sensed; unknown cells are no wall to it (routes keep the inflation distance from
/// them: `docs/exploration.md`). Built at the start; afterwards cells that became walls are
/// added one cuboid each, and the set is built again (merged) only when a wall left it.
pub(crate) fn monitor_sensed_walls(st: &mut MissionState<'_>) {
    let g = st.building.grid();
    let mask: Vec<bool> = g.cells().iter().map(|&c| c == Cell::Occupied).collect();
    let Some(x) = &mut st.explore else { return };
    if x.monitor_walls.len() == mask.len() {
        let gone = x.monitor_walls.iter().zip(&mask).any(|(&m, &w)| m && !w);
        if !gone {
            let add: Vec<usize> = (0..mask.len())
                .filter(|&i| mask[i] && !x.monitor_walls[i])
                .collect();
            x.monitor_walls = mask;
            let rects: Vec<_> = add.iter().map(|&i| cell_rect(g, i)).collect();
            st.world.add_monitor_walls(&rects);
            return;
        }
    }
    let walls = crate::sim::world::wall_rects(g, &mask);
    x.monitor_walls = mask;
    st.world.set_monitor_walls(&walls);
}

/// The square of cell `i`.
fn cell_rect(g: &crate::map::OccupancyGrid, i: usize) -> crate::sim::world::Rect {
    let [cx, cy] = g.cell_center(g.cell_of(i));
    let h = g.resolution() / 2.0;
    [cx - h, cy - h, cx + h, cy + h]
}

/// Between two syncs, a wall cell this tick's scans made occupied in the belief joins the
/// monitor's walls at once (one cuboid a cell), so that a robot is held off a wall as soon as
/// a lidar saw it (a collapse in front of it, say), not a second later.
fn monitor_seen_walls(st: &mut MissionState<'_>, sensing: &Sensing) {
    let time = st.time();
    let Some(x) = &mut st.explore else { return };
    let belief = sensing.belief();
    let g = st.building.grid();
    let mut add = Vec::new();
    for scan in sensing.scans() {
        if (scan.time - time).abs() > 1e-6 {
            continue;
        }
        for &i in &scan.hits {
            let i = i as usize;
            if !x.monitor_walls[i] && belief.cell(i) == Cell::Occupied {
                x.monitor_walls[i] = true;
                add.push(cell_rect(g, i));
            }
        }
    }
    st.world.add_monitor_walls(&add);
}

/// The cells this tick's scans crossed within the victim range become searched.
fn mark_searched(st: &mut MissionState<'_>, sensing: &Sensing) {
    let time = st.time();
    let grid = st.building.grid();
    let Some(x) = &mut st.explore else { return };
    let mut progress = false;
    for scan in sensing.scans() {
        if (scan.time - time).abs() > 1e-6 {
            continue;
        }
        let mut own = x.own.as_mut().map(|o| &mut o.searched[scan.robot]);
        for &i in &scan.free {
            let i = i as usize;
            let known_to_robot = own.as_ref().map_or(x.searched[i], |o| o[i]);
            if x.searched[i] && known_to_robot {
                continue;
            }
            let c = grid.cell_center(grid.cell_of(i));
            if dist(c, scan.origin) <= x.see {
                if !x.searched[i] {
                    x.searched[i] = true;
                    progress = true;
                }
                if !known_to_robot {
                    // New to the robot (to the team, with one team map): it searched something.
                    x.searched_by[scan.robot] += 1;
                }
                if let Some(o) = own.as_mut() {
                    o[i] = true;
                }
            }
        }
    }
    if progress {
        st.last_progress = time;
    }
}

/// A victim is found when a working robot in the building is within the victim range of it
/// with a line of sight through the true building.
fn see_victims(st: &mut MissionState<'_>, rec: &mut dyn Recorder) {
    let Some(x) = &st.explore else { return };
    let see = x.see;
    let mut seen: Vec<(usize, usize)> = Vec::new();
    for (v, h) in x.victims.iter().enumerate() {
        if h.found {
            continue;
        }
        let by = (0..st.robots.len()).find(|&k| {
            let r = &st.robots[k];
            r.active()
                && dist(r.pos, h.spec.position) <= see
                && crate::map::ray::line_of_sight(
                    st.true_grid(),
                    st.true_unknown_is_free(),
                    r.pos,
                    h.spec.position,
                )
        });
        if let Some(k) = by {
            seen.push((v, k));
        }
    }
    for (v, k) in seen {
        let spec = match &mut st.explore {
            Some(x) => {
                x.victims[v].found = true;
                x.victims[v].spec.clone()
            }
            None => return,
        };
        st.add_victim(rec, spec);
        if let Some(last) = st.victims.last_mut() {
            last.found_by = Some(k);
        }
        let (name, robot) = (
            st.victims[st.victims.len() - 1].spec.name.clone(),
            st.robots[k].name.clone(),
        );
        st.log(format_args!("victim {name} seen by {robot}"));
    }
}

/// The planning building takes the belief's cells that changed class (free or occupied;
/// unknown cells stay blocked), the plans are solved again on it, and a round is called when
/// the change blocked a cell a robot could stand on (a route may cross it) or a robot's target
/// has nothing left to see.
fn sync_belief(st: &mut MissionState<'_>, sensing: &Sensing, rec: &mut dyn Recorder) {
    let belief = sensing.belief();
    let grid = st.building.grid();
    let mut to_block = Vec::new();
    let mut to_free = Vec::new();
    for (i, &c) in grid.cells().iter().enumerate() {
        match (belief.cell(i), c) {
            (Cell::Occupied, Cell::Occupied) | (Cell::Free, Cell::Free) | (Cell::Unknown, _) => {}
            (Cell::Occupied, _) => to_block.push(i),
            (Cell::Free, _) => to_free.push(i),
        }
    }
    let mut changed = st.building.set_cells(&to_block, true);
    changed.extend(st.building.set_cells(&to_free, false));
    if !to_block.is_empty() || !to_free.is_empty() {
        monitor_sensed_walls(st);
    }
    if !changed.is_empty() {
        changed.sort_unstable();
        changed.dedup();
        let round = st.round_due;
        st.after_map_change(rec, &changed);
        // A map change calls a round only when it may cut a route: a cell where a robot could
        // stand cannot now (its mask changed, and it is not admissible: a wall seen on it or
        // within the inflation distance of it). Cells becoming free widen the frontier, which
        // arrivals act on. (Checking only the cells seen blocked missed the stops the new
        // wall's inflation took: a robot drove on for a stop too near a wall, the collision
        // monitor held it there, and the watchdog called a deadlock.)
        let cut = changed.iter().any(|&c| !st.nav().admissible(c));
        st.round_due = round || cut;
    }
    let stale = {
        let Some(x) = &st.explore else { return };
        let team = ViewCells::of(st);
        let view = team.view(st);
        st.robots.iter().enumerate().any(|(k, r)| {
            r.active()
                && r.explore_target.is_some_and(|t| {
                    let gain = match &x.own {
                        Some(own) => {
                            let cells = ViewCells::of_map(&own.maps[k], &team.admissible);
                            explore::gain_at(&cells.view_with(st, &own.searched[k]), t, x.see)
                        }
                        None => explore::gain_at(&view, t, x.see),
                    };
                    gain == 0 && dist(r.pos, t) > ARRIVED
                })
        })
    };
    if stale {
        st.round_due = true;
    }
    let retry = st
        .explore
        .as_ref()
        .and_then(|x| x.retry_at)
        .is_some_and(|t| st.time() + 1e-9 >= t);
    if retry {
        st.round_due = true;
        if let Some(x) = &mut st.explore {
            x.retry_at = None;
        }
    }
    // A robot waiting where it stands asks again [`WAIT_ASK`] after the last round (the
    // frontier may have grown a target for it), and not while the rounds back off after a
    // round whose targets admitted no plan. Asking at every sync made a round each second:
    // on a 4-robot warehouse floor with `comm = "range"` each re-planned a robot crossing an
    // aisle of parked robots from scratch, it turned back and forth and never got there, and
    // failed searches there cost a second of wall time each.
    let may_ask = st
        .explore
        .as_ref()
        .is_some_and(|x| x.stalls == 0 && st.time() + 1e-9 >= x.last_round + WAIT_ASK);
    let heading_to = |k: usize| st.explore.as_ref().and_then(|x| x.heading_to[k]);
    let arrived = st.robots.iter().enumerate().any(|(k, r)| {
        let waiting = r.explore_target != heading_to(k);
        r.active()
            && (!waiting || may_ask)
            && r.explore_target.is_some_and(|t| dist(r.pos, t) <= ARRIVED)
    });
    if arrived {
        st.round_due = true;
    }
}

/// The cell classes a [`View`] borrows (a robot's own map borrows the team's admissible
/// cells).
struct ViewCells<'a> {
    occupied: Vec<bool>,
    free: Vec<bool>,
    admissible: std::borrow::Cow<'a, [bool]>,
}

impl<'a> ViewCells<'a> {
    /// The team's building.
    fn of(st: &MissionState<'_>) -> Self {
        let g = st.building.grid();
        Self {
            occupied: g.cells().iter().map(|&c| c == Cell::Occupied).collect(),
            free: g.cells().iter().map(|&c| c == Cell::Free).collect(),
            admissible: st.building.floor().admissible_mask().into(),
        }
    }

    /// A robot's own map (`comm = "range"`), with the team's admissible cells: routes are
    /// planned on the team's building.
    fn of_map(map: &BeliefMap, admissible: &'a [bool]) -> Self {
        let n = admissible.len();
        Self {
            occupied: (0..n).map(|i| map.cell(i) == Cell::Occupied).collect(),
            free: (0..n).map(|i| map.cell(i) == Cell::Free).collect(),
            admissible: admissible.into(),
        }
    }

    /// The view with the team's searched cells.
    fn view<'v>(&'v self, st: &'v MissionState<'_>) -> View<'v> {
        self.view_with(
            st,
            &st.explore.as_ref().expect("under [knowledge]").searched,
        )
    }

    fn view_with<'v>(&'v self, st: &MissionState<'_>, searched: &'v [bool]) -> View<'v> {
        let g = st.building.grid();
        View {
            width: g.width(),
            height: g.height(),
            resolution: g.resolution(),
            origin: g.origin(),
            searched,
            occupied: &self.occupied,
            free: &self.free,
            admissible: &self.admissible,
        }
    }
}

/// Who may take a target: anyone (`None`), or the robots whose own maps show it.
type Owners = Option<Vec<usize>>;

/// The frontier targets of a round and who may take each: with one team map, the team's
/// frontier, open to all; with `comm = "range"`, each explorer's frontier on its own map, open
/// to the robots whose maps show it. Targets of several maps with one standing cell are one
/// target (plans are shared, so it goes to one robot at most, as with one team map). When no
/// explorer's own map shows a target but the team's does, the team's are given (so that a
/// search never stalls on robots that have not met).
fn round_frontier(
    st: &MissionState<'_>,
    team: &ViewCells<'_>,
    stands: &[bool],
    explorers: &[usize],
) -> (Frontier, Vec<Owners>) {
    let x = st.explore.as_ref().expect("under [knowledge]");
    let team_frontier = || {
        let view = View {
            admissible: stands,
            ..team.view(st)
        };
        let f = explore::frontier_targets(&view, x.min_cells, STAND_REACH, x.see);
        let n = f.targets.len();
        (f, vec![None; n])
    };
    let Some(own) = &x.own else {
        return team_frontier();
    };
    let mut all = Frontier::default();
    let mut owner: Vec<Owners> = Vec::new();
    for &k in explorers {
        let cells = ViewCells::of_map(&own.maps[k], &team.admissible);
        let view = View {
            admissible: stands,
            ..cells.view_with(st, &own.searched[k])
        };
        let f = explore::frontier_targets(&view, x.min_cells, STAND_REACH, x.see);
        for t in f.targets {
            match all.targets.iter().position(|u| u.stand == t.stand) {
                Some(j) => {
                    if let Some(o) = &mut owner[j] {
                        o.push(k);
                    }
                }
                None => {
                    all.targets.push(t);
                    owner.push(Some(vec![k]));
                }
            }
        }
        for u in f.unreachable {
            if !all.unreachable.iter().any(|v| v.at == u.at) {
                all.unreachable.push(u);
            }
        }
        all.small += f.small;
    }
    if all.targets.is_empty() {
        return team_frontier();
    }
    (all, owner)
}

/// A round's frontier targets (the blacklisted left out; each stands where the team can get
/// to) and what each explorer's way to each costs.
struct RoundTargets {
    frontier: Frontier,
    candidates: Vec<Candidate>,
    /// Frontier groups without a standing point the team can get to, and blacklisted targets.
    unreachable: Vec<[f64; 2]>,
}

/// The admissible cells a robot of the team can get to, from where any robot stands or from
/// an exit (a robot coming in): frontier groups get their standing points among these only
/// ([`explore::stands_reachable_from`]).
fn team_stands(st: &MissionState<'_>, states: &[PlanState], view: &View<'_>) -> Vec<bool> {
    let sources: Vec<usize> = states
        .iter()
        .filter_map(|s| s.position)
        .chain(st.scn.exits.iter().map(|e| e.position))
        .map(|p| st.nav().cell_at(p))
        .collect();
    explore::stands_reachable_from(view, &sources)
}

fn round_targets(
    st: &MissionState<'_>,
    states: &[PlanState],
    cells: &ViewCells<'_>,
    explorers: &[usize],
) -> RoundTargets {
    let view = cells.view(st);
    let stands = team_stands(st, states, &view);
    let (frontier, owner, unreachable) = {
        let x = st.explore.as_ref().expect("under [knowledge]");
        let (mut f, owner) = round_frontier(st, cells, &stands, explorers);
        let (kept, dropped): (Vec<_>, Vec<_>) = f
            .targets
            .into_iter()
            .zip(owner)
            .partition(|(t, _)| !x.blacklisted(t.point));
        let (targets, owner): (Vec<_>, Vec<_>) = kept.into_iter().unzip();
        f.targets = targets;
        let mut u: Vec<[f64; 2]> = f.unreachable.iter().map(|u| u.at).collect();
        u.extend(dropped.iter().map(|(t, _)| t.point));
        (f, owner, u)
    };
    // Every target's stand is one the team can get to; those only the explorers of this round
    // cannot reach (another robot's trip is in the way) wait for a robot that can: one on a
    // trip now may be free later.
    let candidates: Vec<Candidate> = explorers
        .iter()
        .map(|&k| {
            let p = states[k].position.expect("explorers stand in the building");
            let d = explore::distances_from(&view, st.nav().cell_at(p));
            Candidate {
                robot: k,
                cost: frontier
                    .targets
                    .iter()
                    .zip(&owner)
                    .map(|(t, o)| match o {
                        Some(o) if !o.contains(&k) => f64::INFINITY,
                        _ => d[t.stand],
                    })
                    .collect(),
            }
        })
        .collect();
    RoundTargets {
        frontier,
        candidates,
        unreachable,
    }
}

/// The rounds under `[knowledge]`: found victims first ([`TaskRounds`]), then every free robot
/// in the building without a trip gets a frontier target by the scenario's strategy, or waits
/// where it stands when there are more such robots than targets; once no target is left (or
/// every expected victim is found) they head out.
#[derive(Debug, Default)]
pub(crate) struct ExploreRounds {
    /// Per robot, the standing point it was given last for a frontier target.
    given: Vec<Option<[f64; 2]>>,
    /// Per robot, that frontier target's own standing point (where its group is looked at
    /// from): the point given, or one it was parked away from ([`park`]).
    aimed: Vec<Option<[f64; 2]>>,
}

impl Targets for ExploreRounds {
    fn round(
        &mut self,
        st: &mut MissionState<'_>,
        states: &mut [PlanState],
        in_play: &[bool],
        margin: f64,
    ) -> Vec<(usize, usize)> {
        let mut reenter = TaskRounds.round(st, states, in_play, margin);
        let now = st.time();
        if let Some(x) = &mut st.explore {
            x.last_round = now;
        }
        self.given.resize(st.robots.len(), None);
        self.aimed.resize(st.robots.len(), None);
        self.blacklist_fruitless(st);
        let searching = st.explore.as_ref().is_some_and(|x| !x.over);
        let going_in: Vec<usize> = if searching {
            send_back_in(st, states, margin, &mut reenter)
        } else {
            Vec::new()
        };
        let explorers: Vec<usize> = (0..st.robots.len())
            .filter(|&k| {
                (in_play[k] || going_in.contains(&k))
                    && states[k].position.is_some()
                    && states[k].trip.is_empty()
                    && st.robots[k].carrying.is_empty()
                    && !st.robots[k].external
            })
            .collect();
        for s in states.iter_mut() {
            s.target = None;
        }
        let found = st
            .explore
            .as_ref()
            .map_or(0, |x| x.victims.iter().filter(|v| v.found).count());
        if st
            .explore
            .as_ref()
            .is_none_or(|x| x.over || x.expected_found(found))
        {
            self.finish(st);
            return reenter;
        }
        let cells = ViewCells::of(st);
        let mut r = round_targets(st, states, &cells, &explorers);
        let reprieved = !explorers.is_empty()
            && r.frontier.targets.is_empty()
            && st.explore.as_mut().is_some_and(|x| x.reprieve_jammed());
        if reprieved {
            // A state the search had not been in: the watchdog waits again from here (each
            // target comes back once, so this happens a bounded number of times).
            st.last_progress = now;
            r = round_targets(st, states, &cells, &explorers);
        }
        let RoundTargets {
            frontier,
            candidates,
            unreachable,
        } = r;
        let (see, strategy) = {
            let x = st.explore.as_ref().expect("under [knowledge]");
            (x.see, x.strategy)
        };
        let view = cells.view(st);
        if frontier.targets.is_empty() {
            if let Some(x) = &mut st.explore {
                x.unreachable = unreachable;
            }
            // Robots with trips keep them; the explorers head out.
            if !explorers.is_empty() {
                self.finish(st);
            }
            return reenter;
        }
        let assignments = explore::assign(strategy, &frontier.targets, &candidates, see);
        let parks = park(
            st,
            states,
            &explorers,
            &assignments,
            &frontier,
            margin,
            &view,
        );
        let cells: Vec<[f64; 2]> = frontier
            .targets
            .iter()
            .flat_map(|t| t.cells.iter().map(|&i| view.center(i)))
            .collect();
        if let Some(x) = &mut st.explore {
            x.unreachable = unreachable;
            x.shown = Some((cells, parks.iter().map(|&(k, p, _)| (k, p)).collect()));
        }
        if let Some(x) = &mut st.explore {
            x.heading_to.iter_mut().for_each(|w| *w = None);
        }
        for (k, p, aimed) in parks {
            let frontier_target = aimed.is_some();
            states[k].target = Some(p);
            // A robot told to wait where it stands was given no target: nothing to give up.
            self.given[k] = frontier_target.then_some(p);
            self.aimed[k] = aimed;
            if let Some(x) = &mut st.explore {
                x.searched_by[k] = 0;
                // A frontier target where the robot already stands calls no round when
                // "reached": the robot is there, so it waits like one given none.
                let away = states[k].position.is_some_and(|q| dist(q, p) > ARRIVED);
                x.heading_to[k] = (frontier_target && away).then_some(p);
            }
        }
        reenter
    }

    /// The round's frontier targets admitted no joint plan (the explorers wait where they
    /// stand meanwhile): the targets of the smallest set tried that holds one each count a
    /// failure, each is given up at [`MAX_PLAN_FAILURES`], and a
    /// round is asked for again after [`RETRY_AFTER`] (a crowd that jams one round often
    /// clears by the next, as robots on trips move on), backing off. A target given up
    /// changes what the next round does, so that round comes after [`RETRY_AFTER`] again,
    /// and the watchdog counts it as progress: three rounds backed off to 8 s each, after a
    /// round's own wait, came to more than the watchdog's 30 s, and a stress run (straight
    /// drives on a damaged 8-robot warehouse floor, `generate warehouse --seed 32`) ended in
    /// a "deadlock" while the rounds were giving targets up. Targets are given up a bounded
    /// number of times (at most twice each), so the search still ends.
    fn failed(&mut self, st: &mut MissionState<'_>, tried: &[Vec<PlanState>]) {
        let now = st.time();
        let Some(x) = &mut st.explore else { return };
        // The frontier targets a set of targets tried holds: those its robots were given and
        // still head for. The smallest set tried with one is blamed: a robot coming in by an
        // exit, with no frontier target, may be the first mover and fail alone (found on
        // `generate warehouse --seed 32 --robots 16 --damage`: blaming nothing then, the same
        // round failed every 9 s until the watchdog called a deadlock).
        let blamed = |states: &[PlanState]| -> Vec<[f64; 2]> {
            let mut at = Vec::new();
            for ((s, given), aimed) in states.iter().zip(&self.given).zip(&self.aimed) {
                let (Some(t), Some(g)) = (s.target, given) else {
                    continue;
                };
                if dist(t, *g) > 1e-9 || s.position.is_some_and(|p| dist(p, t) <= ARRIVED) {
                    continue;
                }
                // The failure counts at the target's own standing point, the point rounds
                // leave blacklisted targets out by (a robot parked away from it stands
                // elsewhere).
                at.push(aimed.unwrap_or(t));
            }
            at
        };
        let blame = tried
            .iter()
            .map(|s| blamed(s))
            .find(|b| !b.is_empty())
            .unwrap_or_default();
        let gave_up: Vec<[f64; 2]> = blame.into_iter().filter(|&t| x.count_failure(t)).collect();
        self.given.iter_mut().for_each(|g| *g = None);
        self.aimed.iter_mut().for_each(|a| *a = None);
        x.stall(now);
        if !gave_up.is_empty() {
            st.last_progress = now;
        }
        for t in gave_up {
            st.log(format_args!(
                "frontier target at [{:.1}, {:.1}] given up: {MAX_PLAN_FAILURES} rounds admitted no joint plan to it",
                t[0], t[1]
            ));
        }
    }

    fn deferred(&mut self, st: &mut MissionState<'_>) {
        let now = st.time();
        if let Some(x) = &mut st.explore {
            x.stall(now);
        }
    }

    fn planned(&mut self, st: &mut MissionState<'_>) {
        if let Some(x) = &mut st.explore {
            x.stalls = 0;
        }
    }
}

impl ExploreRounds {
    /// A robot that reached the standing point it was given and searched nothing new on the
    /// way blacklists it (a frontier it cannot see past). A robot parked away from its
    /// target's own standing point (that point lies too near an exit or another robot's goal:
    /// [`park`]) may not see the group from where it stands, so the target itself is given up
    /// too, as a jam is (it comes back once when nothing else is left: the robots or the exit
    /// in the way, not the building, kept the robot from it), unless another robot is still
    /// on its way to it (the nearest strategy parks two robots with one target side by side,
    /// and the one parked away may arrive first). Blacklisting the parking point only, rounds
    /// gave the same target again and again: on willow_full with 4 robots from nothing the
    /// last target stood on an exit, and the mission ended in the watchdog's deadlock.
    fn blacklist_fruitless(&mut self, st: &mut MissionState<'_>) {
        let mut log = Vec::new();
        let Some(x) = &mut st.explore else { return };
        let robots = &st.robots;
        let arrived = |k: usize, g: [f64; 2]| dist(robots[k].pos, g) <= ARRIVED;
        // Robots still exploring (a robot on a trip since, failed or outside keeps the entry
        // of its last target until it explores again) that have not reached their points.
        let on_the_way: Vec<[f64; 2]> = (0..self.given.len())
            .filter_map(|k| match (self.given[k], self.aimed[k]) {
                (Some(g), Some(a))
                    if robots[k].active()
                        && robots[k].explore_target.is_some()
                        && !arrived(k, g) =>
                {
                    Some(a)
                }
                _ => None,
            })
            .collect();
        for k in 0..self.given.len() {
            let Some(t) = self.given[k] else { continue };
            if !arrived(k, t) {
                continue;
            }
            if x.searched_by[k] == 0 {
                x.blacklist.push(GivenUp {
                    at: t,
                    may_return: false,
                });
                let away = self.aimed[k].filter(|&a| dist(a, t) >= BLACKLIST_RADIUS);
                let others = away.is_some_and(|a| on_the_way.iter().any(|&b| dist(a, b) < 1e-9));
                if let (Some(a), false) = (away, others) {
                    x.give_up_jammed(a);
                }
                log.push((k, t, away, others));
            }
            self.given[k] = None;
            self.aimed[k] = None;
        }
        for (k, t, away, others) in log {
            let name = st.robots[k].name.clone();
            match away {
                None => st.log(format_args!(
                    "frontier target at [{:.1}, {:.1}] given up: {name} reached it and saw nothing new",
                    t[0], t[1]
                )),
                Some(a) if others => st.log(format_args!(
                    "parking point [{:.1}, {:.1}] given up: {name} saw nothing new there; its frontier target at [{:.1}, {:.1}] is kept, another robot is on its way to it",
                    t[0], t[1], a[0], a[1]
                )),
                Some(a) => st.log(format_args!(
                    "frontier target at [{:.1}, {:.1}] given up: {name}, parked at [{:.1}, {:.1}] beside it, saw nothing new",
                    a[0], a[1], t[0], t[1]
                )),
            }
        }
    }

    /// Exploration is over: no robot explores from now on.
    fn finish(&mut self, st: &mut MissionState<'_>) {
        if let Some(x) = &mut st.explore {
            if !x.over {
                x.over = true;
                st.log(format_args!("exploration over"));
            }
        }
        self.given.iter_mut().for_each(|g| *g = None);
        self.aimed.iter_mut().for_each(|a| *a = None);
    }
}

/// Distance (metres) within which a robot standing where the belief no longer admits it is
/// planned from the nearest admissible cell instead ([`snap_stands`]).
pub const SNAP_REACH: f64 = 2.0;

/// Where the team's building changed around a robot (a wall it just saw lies within the
/// inflation distance of its stop), the stop is no longer admissible and no joint plan could
/// start there: each such robot is planned from the nearest admissible cell centre within
/// [`SNAP_REACH`] that is clear of the other robots' stops, and drives there first. A robot
/// with none keeps its stop (the plan fails, and the round is tried again later).
pub(crate) fn snap_stands(st: &MissionState<'_>, states: &mut [PlanState], margin: f64) {
    let g = st.building.grid();
    let res = g.resolution();
    let span = (SNAP_REACH / res).ceil() as i64;
    for k in 0..states.len() {
        let Some(p) = states[k].position else {
            continue;
        };
        let here = st.nav().cell_at(p);
        if st.nav().admissible(here) {
            continue;
        }
        let (c0, r0) = ((here % g.width()) as i64, (here / g.width()) as i64);
        let mut best: Option<([f64; 2], f64)> = None;
        for r in (r0 - span).max(0)..=(r0 + span).min(g.height() as i64 - 1) {
            for c in (c0 - span).max(0)..=(c0 + span).min(g.width() as i64 - 1) {
                let i = r as usize * g.width() + c as usize;
                if !st.nav().admissible(i) {
                    continue;
                }
                let q = g.cell_center(g.cell_of(i));
                let d = dist(p, q);
                let clear = (0..states.len()).all(|j| {
                    j == k
                        || states[j].position.is_none_or(|o| {
                            dist(o, q) >= st.robots[k].radius + st.robots[j].radius + margin
                        })
                });
                if d <= SNAP_REACH && clear && best.is_none_or(|(_, b)| d < b) {
                    best = Some((q, d));
                }
            }
        }
        if let Some((q, _)) = best {
            states[k].position = Some(q);
        }
    }
}

/// Robots outside (out with their victims, say) go back in to explore while the search goes
/// on: each by the first usable exit clear of every robot's stop and of the others going in.
/// Returns them; `reenter` gets each with its exit.
fn send_back_in(
    st: &MissionState<'_>,
    states: &mut [PlanState],
    margin: f64,
    reenter: &mut Vec<(usize, usize)>,
) -> Vec<usize> {
    let mut going: Vec<(usize, [f64; 2])> = reenter
        .iter()
        .filter_map(|&(k, _)| states[k].position.map(|p| (k, p)))
        .collect();
    let mut out = Vec::new();
    for k in 0..st.robots.len() {
        let r = &st.robots[k];
        if r.state != super::robot::RobotState::Exited || r.external || states[k].position.is_some()
        {
            continue;
        }
        let entry = (0..st.scn.exits.len()).find(|&e| {
            st.exit_usable(e)
                && super::tasks::clear_at(st, states, margin, k, st.scn.exits[e].position, &going)
        });
        if let Some(e) = entry {
            let p = st.scn.exits[e].position;
            states[k].position = Some(p);
            states[k].trip.clear();
            states[k].exit = e;
            going.push((k, p));
            reenter.push((k, e));
            out.push(k);
        }
    }
    out
}

/// The standing point of each assigned explorer (its target's, or the nearest admissible cell
/// to it clear of the points taken before and of every goal of the robots on trips), and for
/// the explorers without a target their own stop when it is clear; an explorer with neither
/// heads out. Points are at least the coordination distance apart, so the joint plan's end
/// configuration is valid. Each comes with its frontier target's own standing point (`None`:
/// the explorer waits, with no target).
fn park(
    st: &MissionState<'_>,
    states: &[PlanState],
    explorers: &[usize],
    assignments: &[explore::Assignment],
    frontier: &Frontier,
    margin: f64,
    view: &View<'_>,
) -> Vec<(usize, [f64; 2], Option<[f64; 2]>)> {
    let mut taken: Vec<(usize, [f64; 2])> = Vec::new();
    let mut targeted: Vec<(usize, [f64; 2])> = Vec::new();
    // The goals of robots on trips, and every exit: no explorer parks on them.
    let mut fixed: Vec<[f64; 2]> = st.scn.exits.iter().map(|e| e.position).collect();
    for (k, s) in states.iter().enumerate() {
        if s.position.is_some() && !explorers.contains(&k) {
            fixed.extend(s.trip.iter().map(|&v| st.plans.victims[v].position));
            if let Some(p) = s.position {
                if s.trip.is_empty() && st.robots[k].carrying.is_empty() {
                    fixed.push(p);
                }
            }
        }
    }
    let rmax = st.robots.iter().map(|r| r.radius).fold(0.0, f64::max);
    let need = 2.0 * rmax + margin + 0.05;
    let clear = |p: [f64; 2], taken: &[(usize, [f64; 2])]| {
        fixed.iter().all(|&q| dist(p, q) >= need) && taken.iter().all(|&(_, q)| dist(p, q) >= need)
    };
    let nearest_clear = |from: usize, taken: &[(usize, [f64; 2])]| -> Option<[f64; 2]> {
        let mut seen = vec![false; view.width * view.height];
        let mut q = std::collections::VecDeque::from([(from, 0u32)]);
        seen[from] = true;
        let max_hops = (6.0 / view.resolution).ceil() as u32;
        while let Some((i, h)) = q.pop_front() {
            let p = view.center(i);
            if view.admissible[i] && clear(p, taken) {
                return Some(p);
            }
            if h >= max_hops {
                continue;
            }
            for j in view.neighbors4(i) {
                if !seen[j] && view.admissible[j] {
                    seen[j] = true;
                    q.push_back((j, h + 1));
                }
            }
        }
        None
    };
    for a in assignments {
        let t = &frontier.targets[a.target];
        if let Some(p) = nearest_clear(t.stand, &taken) {
            taken.push((a.robot, p));
            targeted.push((a.robot, t.point));
        }
    }
    for &k in explorers {
        if taken.iter().any(|&(j, _)| j == k) {
            continue;
        }
        let Some(here) = states[k].position else {
            continue;
        };
        if clear(here, &taken) {
            taken.push((k, here));
        } else if let Some(p) = nearest_clear(st.nav().cell_at(here), &taken) {
            taken.push((k, p));
        }
    }
    taken
        .into_iter()
        .map(|(k, p)| {
            let aimed = targeted.iter().find(|&&(j, _)| j == k).map(|&(_, a)| a);
            (k, p, aimed)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::{Exploration, GivenUp, MAX_PLAN_FAILURES};
    use crate::generate::family::{generate_exploring, Explore, Family};

    fn exploration() -> Exploration {
        let g = generate_exploring(Family::Rooms, 1, 2, Explore::Unknown).unwrap();
        let scn = g.scenario().unwrap();
        Exploration::new(&scn, scn.knowledge.as_ref().unwrap())
    }

    /// A jam: [`MAX_PLAN_FAILURES`] rounds with target `t` admitted no joint plan.
    fn jam(x: &mut Exploration, t: [f64; 2]) {
        for _ in 0..MAX_PLAN_FAILURES {
            x.count_failure(t);
        }
    }

    /// A target given up for jams comes back once, with its count of failures cleared; a
    /// second jam gives it up for good; a target given up for reaching nothing never comes
    /// back.
    #[test]
    fn a_jammed_target_gets_one_second_chance() {
        let mut x = exploration();
        let (jammed, fruitless) = ([4.5, 4.5], [9.5, 2.5]);
        x.blacklist.push(GivenUp {
            at: fruitless,
            may_return: false,
        });
        assert!(!x.reprieve_jammed(), "nothing was jammed");
        jam(&mut x, jammed);
        assert!(x.blacklisted(jammed) && x.blacklisted([4.9, 4.5]));
        assert!(x.reprieve_jammed());
        assert!(!x.blacklisted(jammed), "it came back");
        assert!(
            x.blacklisted(fruitless),
            "a fruitless target stays given up"
        );
        assert!(x.failures.is_empty(), "its failures start again from none");
        jam(&mut x, jammed);
        assert!(x.blacklisted(jammed));
        assert!(!x.reprieve_jammed(), "one second chance only");
        assert!(x.blacklisted(jammed));
    }
}
