//! The joint planner: LaCAM (Okumura, AAAI 2023) over configurations of all robots on the
//! [`CoordGraph`], with a PIBT-style configuration generator (Okumura et al., AIJ 2022) adapted
//! to disc footprints. See `docs/coordination.md` for the transition rule and the completeness
//! argument.
//!
//! A configuration gives every robot a vertex and a leg (to each victim of its trip in turn, then
//! to its exit), or "exited". A step from configuration `C` to `C'` is *valid* when, for every two robots `i, j`
//! still in the building, the points of `C'_i` and `C'_j`, of `C_i` and `C'_j`, and of `C'_i`
//! and `C_j` are all at least `r_i + r_j + margin` apart. The last two conditions (no entering
//! a place another robot is leaving in the same step) make staying put always valid, and make
//! every conflict between two visits strictly ordered in time, which the execution layer
//! ([`super::tpg`]) relies on.

use crate::geom::dist;
use std::collections::{HashMap, VecDeque};
use std::sync::Arc;

use super::graph::{CoordGraph, Near, NONE};
use super::lns::{Refine, RefineStats};

/// A state is a vertex in the low bits and the leg (victims picked up so far) above them.
const LEG_SHIFT: u32 = 28;
const VERTEX_MASK: u32 = (1 << LEG_SHIFT) - 1;
/// Most victims one trip may pick up (the leg has three bits).
pub const MAX_TRIP: usize = 7;
/// Vertices a configuration can address (the largest is reserved: `EXITED` has every bit set).
pub const MAX_VERTICES: usize = VERTEX_MASK as usize;
/// Encoded state of a robot that left the building.
pub const EXITED: u32 = NONE;

/// Distance from `p` to the line through `a` and `b` (to `a` when they coincide), rounded to a
/// millimetre so that points symmetric about the line tie exactly.
pub(super) fn off_line(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let len = dx.hypot(dy);
    let d = if len > 0.0 {
        ((p[0] - a[0]) * dy - (p[1] - a[1]) * dx).abs() / len
    } else {
        (p[0] - a[0]).hypot(p[1] - a[1])
    };
    (d * 1000.0).round()
}

/// The vertex of an encoded state (not `EXITED`).
pub(super) fn vert(s: u32) -> u32 {
    s & VERTEX_MASK
}

/// The leg of an encoded state: victims of its trip picked up so far.
pub(super) fn leg(s: u32) -> usize {
    (s >> LEG_SHIFT) as usize
}

/// One goal's guidance field on the graph.
#[derive(Debug, Clone)]
pub struct GoalField {
    /// The goal's vertex.
    pub vertex: u32,
    /// Hops from every vertex to the goal ([`NONE`] where unreachable).
    pub hops: Vec<u32>,
    /// Tie-break cost at every vertex (lower is better): the goal's MDP value, oriented.
    pub tie: Vec<f32>,
}

/// One robot of the joint problem.
#[derive(Debug, Clone)]
pub struct AgentSpec {
    /// Disc radius, metres.
    pub radius: f64,
    /// Start vertex ([`NONE`]: it left the building already).
    pub start: u32,
    /// Indices of the fields of the victims it picks up, in order (at most [`MAX_TRIP`]; empty
    /// when it carries what it carries straight to its exit).
    pub victims: Vec<usize>,
    /// Index of its exit's field.
    pub exit: usize,
    /// Initial priority, larger first (distinct across robots).
    pub priority: f64,
    /// It stays at its last goal (an exploring robot's frontier target) instead of leaving
    /// there: the plan is done when it stands there with its trip done (`docs/exploration.md`).
    pub parks: bool,
}

/// How a robot asked to make room chooses its place (the configuration generator's heuristic;
/// LaCAM is complete with either, they differ in which jams they resolve quickly).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PushMode {
    /// Free places first, and steps that only move farther from the wanted place, so a robot in
    /// a line can step aside over two steps (shorter plans in crowds).
    StepAside,
    /// Its candidates in its own order; each must clear the wanted place at once, directly or
    /// after the robots in its way make room in turn (PIBT's inheritance, strictly).
    Strict,
}

/// The joint problem.
#[derive(Debug, Clone)]
pub struct Problem<'a> {
    /// The graph.
    pub graph: &'a CoordGraph,
    /// The goal fields (victims and exits).
    pub goals: &'a [GoalField],
    /// The robots.
    pub agents: Vec<AgentSpec>,
    /// Extra distance kept between two discs' surfaces at their standing points, metres.
    pub margin: f64,
    /// Upper bound on the search's memory, bytes.
    pub memory_budget: usize,
    /// The generator's push heuristic.
    pub push: PushMode,
    /// The search on the plan found ([`super::lns`]); [`Refine::OFF`]: none.
    pub refine: Refine,
    /// Which of equally short moves the generator prefers.
    pub ties: Ties,
}

/// Which of a robot's equally short moves the configuration generator prefers
/// (`sim.coord_ties`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Ties {
    /// The one nearest the straight line from where the robot's leg began to its goal, then
    /// the lower MDP cost: an unhindered robot takes the staircase along the straight line,
    /// which straight drives past stops cut ([`super::shortcut`]).
    Line,
    /// The lower MDP cost: an unhindered robot drives its policy's route (in open space often
    /// an L, which no straight drive can cut). The default.
    #[default]
    Policy,
}

impl Problem<'_> {
    /// The encoded state of robot `i` arriving at `v` on leg `leg` (the leg advances at each
    /// victim of its trip it reaches, several at once where they share a vertex).
    pub(super) fn arrive(&self, i: usize, v: u32, mut leg: usize) -> u32 {
        let a = &self.agents[i];
        while leg < a.victims.len() && v == self.goals[a.victims[leg]].vertex {
            leg += 1;
        }
        v | ((leg as u32) << LEG_SHIFT)
    }

    /// The field of the goal robot `i` heads for on leg `leg`.
    pub(super) fn goal_on(&self, i: usize, leg: usize) -> &GoalField {
        let a = &self.agents[i];
        &self.goals[a.victims.get(leg).copied().unwrap_or(a.exit)]
    }

    /// Where robot `i`'s leg `leg` begins: its start, else the victim of the leg before.
    pub(super) fn leg_start(&self, i: usize, leg: usize) -> u32 {
        let a = &self.agents[i];
        match leg.checked_sub(1) {
            None => a.start,
            Some(k) => self.goals[a.victims[k]].vertex,
        }
    }

    /// Whether robot `i` in state `s` stands on its last goal with its trip done.
    pub(super) fn at_last_goal(&self, i: usize, s: u32) -> bool {
        s != EXITED
            && leg(s) == self.agents[i].victims.len()
            && vert(s) == self.goal_on(i, leg(s)).vertex
    }

    /// Hops robot `i` in state `s` (not out) has left through the rest of its trip to its
    /// last goal; at least [`NONE`] when a goal is unreachable from where it stands.
    pub(super) fn hops_left(&self, i: usize, s: u32) -> u64 {
        let mut at = vert(s);
        let mut hops = 0u64;
        for k in leg(s)..=self.agents[i].victims.len() {
            let g = self.goal_on(i, k);
            hops += g.hops[at as usize] as u64;
            at = g.vertex;
        }
        hops
    }
}

/// One stop of a robot's planned route: a vertex and the plan time it arrives there.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Step {
    /// Vertex.
    pub v: u32,
    /// Arrival time, plan steps.
    pub t: u32,
}

/// A joint plan: every robot's route to its exit, and the configuration sequence it came from.
#[derive(Debug, Clone)]
pub struct JointPlan {
    /// Per robot, its stops; consecutive stops are neighbours; the last is its exit vertex.
    pub routes: Vec<Vec<Step>>,
    /// Plan steps until the last robot has left.
    pub makespan: u32,
    /// High-level nodes the search created.
    pub nodes: usize,
    /// How it was found: `"lacam"`, `"prioritized"` (see [`prioritized`]) or `"sequential"`
    /// (see [`sequential`]).
    pub method: &'static str,
    /// Per robot, the plan step at which it is out of the building (`None` when it started
    /// out): until then it stands at its last stop reached.
    pub exits: Vec<Option<u32>>,
    /// What the search on the plan did ([`super::lns`]; all zero when it did not run).
    pub refined: RefineStats,
}

impl JointPlan {
    /// The plan's value under `objective`, in plan steps: its makespan, or the sum of the
    /// steps at which the robots are out (a robot that parks: its route's last arrival).
    pub fn cost(&self, objective: super::lns::Objective) -> u64 {
        match objective {
            super::lns::Objective::Makespan => u64::from(self.makespan),
            super::lns::Objective::SumOfTimes => self
                .routes
                .iter()
                .zip(&self.exits)
                .map(|(r, e)| u64::from(e.or(r.last().map(|s| s.t)).unwrap_or(0)))
                .sum(),
        }
    }
}

/// Why no joint plan came out.
#[derive(Debug, Clone, PartialEq)]
pub struct SearchFailure {
    /// Whether every reachable configuration was explored (a proof that none reaches the goal,
    /// under the transition rule); `false`: the memory budget ran out first.
    pub exhausted: bool,
    /// Nodes explored.
    pub nodes: usize,
    /// Robots that never left in the most advanced configuration found.
    pub stuck: Vec<usize>,
    /// Their vertices there.
    pub at: Vec<u32>,
}

struct HNode {
    config: Vec<u32>,
    prio: Vec<f64>,
    order: Vec<u32>,
    /// Its constraint nodes still to try, breadth first: a queue linked through [`LNodes`].
    tree: Queue,
    parent: u32,
}

/// A first-in first-out queue of constraint nodes, linked through their `next` fields.
#[derive(Clone, Copy)]
struct Queue {
    head: u32,
    tail: u32,
}

/// One constraint node: its parent and the one constraint it adds (robot `who` must go to
/// `at`), its depth, and the node after it in its owner's queue.
#[derive(Clone, Copy)]
struct LRec {
    parent: u32,
    who: u32,
    at: u32,
    depth: u32,
    next: u32,
}

/// The low-level (constraint) nodes of one search, as a tree in an arena; a node's constraints
/// are those on the way from the root. lacam3 gives every constraint node a copy of all its
/// constraints instead: at 256 robots, with millions of nodes up to 256 deep, those copies
/// were most of a 2 GB peak (`tests/coord_memory.rs`). Here a node takes 20 bytes, nodes are
/// never freed, and the arena grows by fixed chunks, never by doubling, so the budget's count
/// of 20 bytes a node is their memory, to within one chunk.
#[derive(Default)]
struct LNodes {
    chunks: Vec<Vec<LRec>>,
    len: usize,
}

impl LNodes {
    /// Bytes a node takes.
    const BYTES: usize = std::mem::size_of::<LRec>();
    /// Nodes a chunk holds (80 kB).
    const CHUNK: usize = 1 << 12;

    fn len(&self) -> usize {
        self.len
    }

    fn get(&self, x: u32) -> &LRec {
        &self.chunks[x as usize / Self::CHUNK][x as usize % Self::CHUNK]
    }

    fn get_mut(&mut self, x: u32) -> &mut LRec {
        &mut self.chunks[x as usize / Self::CHUNK][x as usize % Self::CHUNK]
    }

    /// A new node below `parent` (`NONE`: a root, without constraints).
    fn push(&mut self, parent: u32, who: usize, at: u32) -> u32 {
        let depth = if parent == NONE {
            0
        } else {
            self.get(parent).depth + 1
        };
        if self.len.is_multiple_of(Self::CHUNK) {
            self.chunks.push(Vec::with_capacity(Self::CHUNK));
        }
        let chunk = self.chunks.last_mut().expect("a chunk was just ensured");
        chunk.push(LRec {
            parent,
            who: who as u32,
            at,
            depth,
            next: NONE,
        });
        self.len += 1;
        (self.len - 1) as u32
    }

    /// A queue of the one node `x`.
    fn queue_of(x: u32) -> Queue {
        Queue { head: x, tail: x }
    }

    fn push_back(&mut self, q: &mut Queue, x: u32) {
        if q.tail == NONE {
            q.head = x;
        } else {
            self.get_mut(q.tail).next = x;
        }
        q.tail = x;
    }

    fn pop_front(&self, q: &mut Queue) -> Option<u32> {
        let x = q.head;
        if x == NONE {
            return None;
        }
        q.head = self.get(x).next;
        if q.head == NONE {
            q.tail = NONE;
        }
        Some(x)
    }

    /// Constraints of node `x` from the root down, into `out`.
    fn constraints(&self, x: u32, out: &mut Vec<(usize, u32)>) {
        out.clear();
        let mut r = self.get(x);
        while r.depth > 0 {
            out.push((r.who as usize, r.at));
            r = self.get(r.parent);
        }
        out.reverse();
    }
}

/// Every robot's state at the start: its start vertex on its first leg (out when it has none).
fn initial_states(p: &Problem<'_>) -> Vec<u32> {
    p.agents
        .iter()
        .enumerate()
        .map(|(i, a)| {
            if a.start == NONE {
                EXITED
            } else {
                p.arrive(i, a.start, 0)
            }
        })
        .collect()
}

/// Plans all robots together. Deterministic: the same problem gives the same plan.
pub fn solve(p: &Problem<'_>) -> Result<JointPlan, SearchFailure> {
    let n = p.agents.len();
    let mut gen = Generator::new(p);
    let init = initial_states(p);
    // The budget counts every node ever created: a configuration node as 24 bytes a robot plus
    // 200 (its configuration twice, in the node and the explored set, its priorities and
    // order), a constraint node as the 20 bytes it takes (`LNodes`). Nothing the search creates
    // is freed before it ends, so the count bounds its memory up to what it does not count:
    // the slack of the growing node vector and explored set, and the open stack (4 bytes a
    // revisit of a known configuration). The same problem stops at the same node on every
    // machine.
    let node_bytes = 24 * n + 200;
    let over_budget = |nodes: usize, lnodes: &LNodes| {
        nodes * node_bytes + lnodes.len() * LNodes::BYTES >= p.memory_budget
    };
    let mut nodes: Vec<HNode> = Vec::new();
    let mut lnodes = LNodes::default();
    let mut cons: Vec<(usize, u32)> = Vec::with_capacity(n);
    let mut explored: HashMap<Vec<u32>, u32> = HashMap::new();
    let mut open: Vec<u32> = Vec::new();
    let prio0: Vec<f64> = p.agents.iter().map(|a| a.priority).collect();
    let root = new_node(&mut nodes, &mut lnodes, init.clone(), prio0, NONE);
    explored.insert(init, root);
    open.push(root);
    let mut best = (gen.remaining(&nodes[0].config), root);
    let mut exhausted = true;
    while let Some(&top) = open.last() {
        if over_budget(nodes.len(), &lnodes) {
            exhausted = false;
            break;
        }
        let ni = top as usize;
        if nodes[ni]
            .config
            .iter()
            .enumerate()
            .all(|(i, &s)| gen.done(i, s))
        {
            return Ok(backtrack(p, &nodes, ni, nodes.len()));
        }
        let Some(c) = lnodes.pop_front(&mut nodes[ni].tree) else {
            open.pop();
            continue;
        };
        lnodes.constraints(c, &mut cons);
        let depth = cons.len();
        if depth < n {
            let i = nodes[ni].order[depth] as usize;
            let s = nodes[ni].config[i];
            for at in gen.successors(i, s) {
                let child = lnodes.push(c, i, at);
                lnodes.push_back(&mut nodes[ni].tree, child);
            }
        }
        let Some(q) = gen.generate(top, &nodes[ni].config, &nodes[ni].order, &cons) else {
            continue;
        };
        // The rule is checked on every step the search keeps, whatever the heuristics did.
        if !gen.valid_step(&nodes[ni].config, &q) {
            continue;
        }
        if let Some(&known) = explored.get(&q) {
            open.push(known);
            continue;
        }
        let prio = next_priorities(p, &nodes[ni].config, &q, &nodes[ni].prio);
        let id = new_node(&mut nodes, &mut lnodes, q.clone(), prio, top);
        let h = gen.remaining(&q);
        if h < best.0 {
            best = (h, id);
        }
        explored.insert(q, id);
        open.push(id);
    }
    let cfg = &nodes[best.1 as usize].config;
    let stuck: Vec<usize> = (0..n).filter(|&i| !gen.done(i, cfg[i])).collect();
    Err(SearchFailure {
        exhausted,
        nodes: nodes.len(),
        at: stuck.iter().map(|&i| vert(cfg[i])).collect(),
        stuck,
    })
}

fn new_node(
    nodes: &mut Vec<HNode>,
    lnodes: &mut LNodes,
    config: Vec<u32>,
    prio: Vec<f64>,
    parent: u32,
) -> u32 {
    let mut order: Vec<u32> = (0..config.len() as u32).collect();
    order.sort_by(|&a, &b| {
        prio[b as usize]
            .total_cmp(&prio[a as usize])
            .then(a.cmp(&b))
    });
    let root = lnodes.push(NONE, 0, NONE);
    nodes.push(HNode {
        config,
        prio,
        order,
        tree: LNodes::queue_of(root),
        parent,
    });
    (nodes.len() - 1) as u32
}

/// PIBT's priorities: +1 per step for a robot still in the building, back to its initial
/// value when it reaches a victim.
fn next_priorities(p: &Problem<'_>, from: &[u32], to: &[u32], prio: &[f64]) -> Vec<f64> {
    (0..from.len())
        .map(|i| {
            let a = &p.agents[i];
            let parked = a.parks
                && to[i] != EXITED
                && leg(to[i]) == a.victims.len()
                && vert(to[i]) == p.goals[a.exit].vertex;
            if to[i] == EXITED {
                prio[i]
            } else if parked {
                // On its target it gives way as PIBT's robots at their goals do.
                a.priority
            } else if from[i] != EXITED && leg(to[i]) > leg(from[i]) {
                p.agents[i].priority
            } else {
                prio[i] + 1.0
            }
        })
        .collect()
}

fn backtrack(p: &Problem<'_>, nodes: &[HNode], goal: usize, count: usize) -> JointPlan {
    let mut seq = Vec::new();
    let mut x = goal as u32;
    while x != NONE {
        seq.push(nodes[x as usize].config.clone());
        x = nodes[x as usize].parent;
    }
    seq.reverse();
    remove_loops(p, &mut seq);
    let refined = refine(p, &mut seq);
    plan_of_sequence(&seq, count, "lacam", refined)
}

/// The search on the plan ([`super::lns`]) when the problem asks for it: `seq` becomes the
/// better plan, checked whole against the transition rule (valid by construction; a plan that
/// were not would be dropped for the one given).
fn refine(p: &Problem<'_>, seq: &mut Vec<Vec<u32>>) -> RefineStats {
    if p.refine.iterations == 0 && !p.refine.straighten {
        return RefineStats::default();
    }
    let mut better = seq.clone();
    let stats = super::lns::improve(p, &mut better, p.refine);
    let valid = super::lns::valid_sequence(p, &better);
    debug_assert!(valid, "the search on the plan broke the transition rule");
    if valid {
        *seq = better;
        stats
    } else {
        RefineStats::default()
    }
}

/// The joint plan of the configuration sequence `seq`.
fn plan_of_sequence(
    seq: &[Vec<u32>],
    nodes: usize,
    method: &'static str,
    refined: RefineStats,
) -> JointPlan {
    let n = seq[0].len();
    let mut routes: Vec<Vec<Step>> = vec![Vec::new(); n];
    for (t, cfg) in seq.iter().enumerate() {
        for (i, &s) in cfg.iter().enumerate() {
            if s == EXITED {
                continue;
            }
            let v = vert(s);
            if routes[i].last().is_none_or(|st| st.v != v) {
                routes[i].push(Step { v, t: t as u32 });
            }
        }
    }
    let exits = (0..n)
        .map(|i| {
            if seq[0][i] == EXITED {
                None
            } else {
                seq.iter().position(|c| c[i] == EXITED).map(|t| t as u32)
            }
        })
        .collect();
    JointPlan {
        routes,
        makespan: (seq.len() - 1) as u32,
        nodes,
        method,
        exits,
        refined,
    }
}

/// The configuration sequence of the one-after-another plan (its routes and exits), each robot
/// with its leg as it goes.
fn sequence_of_plan(p: &Problem<'_>, plan: &JointPlan) -> Vec<Vec<u32>> {
    let t_len = plan.makespan as usize + 1;
    let mut seq = vec![vec![EXITED; plan.routes.len()]; t_len];
    for (i, route) in plan.routes.iter().enumerate() {
        if route.is_empty() {
            continue;
        }
        let out = plan.exits[i].map_or(t_len, |t| t as usize);
        let mut l = 0;
        for (k, st) in route.iter().enumerate() {
            let s = p.arrive(i, st.v, l);
            l = leg(s);
            let until = route.get(k + 1).map_or(out, |nx| nx.t as usize);
            for row in seq.iter_mut().take(until.min(out)).skip(st.t as usize) {
                row[i] = s;
            }
        }
    }
    seq
}

/// Loops a robot's route makes without need, taken out of a found plan: where robot `i` is in
/// the same state (vertex and leg) at steps `a < b` and moved in between, it may instead stand
/// at that vertex from `a` to `b`, if every step in between keeps the transition rule with
/// standing there (against every other robot's place before and after each step, as the plan
/// now has them). The plan stays a sequence of valid steps between the same configurations at
/// its ends, so everything `docs/coordination.md` argues of a plan holds of the result; it
/// only has fewer visits, hence fewer dependencies for the execution to wait on. The search's
/// configuration generator makes such loops where robots push each other back and forth (a
/// robot 240 times between two vertices in a 16-robot plan). Robots in order (twice), for each step it
/// leaves a vertex the longest loop back to it that keeps the rule (up to [`MAX_LOOP`] steps).
fn remove_loops(p: &Problem<'_>, seq: &mut [Vec<u32>]) {
    let t_len = seq.len();
    let n = p.agents.len();
    let g = p.graph;
    let at = |s: u32| (s != EXITED).then(|| g.point(vert(s)));
    // Two passes: a robot standing still may leave room for a loop of one before it.
    for i in (0..n).chain(0..n) {
        let mut a = 0;
        while a + 2 < t_len {
            let s = seq[a][i];
            if s == EXITED {
                break;
            }
            // A loop starts where the robot leaves `s` (standing still before that is no loop).
            if seq[a + 1][i] == s {
                a += 1;
                continue;
            }
            let here = g.point(vert(s));
            let mut removed = false;
            let last = (a + MAX_LOOP).min(t_len - 1);
            let mut tries = 0;
            for b in (a + 2..=last).rev() {
                if seq[b][i] != s {
                    continue;
                }
                if tries == MAX_TRIES {
                    break;
                }
                tries += 1;
                // Standing at `here` through the steps a..b: against every other robot's place
                // at each configuration a..=b (next against next, and across each step).
                let clear = (a..=b).all(|t| {
                    (0..n).all(|j| {
                        j == i
                            || at(seq[t][j]).is_none_or(|q| {
                                dist(q, here) >= p.agents[i].radius + p.agents[j].radius + p.margin
                            })
                    })
                });
                if clear {
                    for row in seq.iter_mut().take(b).skip(a + 1) {
                        row[i] = s;
                    }
                    removed = true;
                    a = b;
                    break;
                }
            }
            if !removed {
                a += 1;
            }
        }
    }
}

/// The longest loop [`remove_loops`] tries, in plan steps, and how many loops it checks from
/// one start (longest first), which bound its work to about `n * steps * MAX_TRIES * MAX_LOOP`
/// distance tests, each ending at the first conflict.
const MAX_LOOP: usize = 256;
const MAX_TRIES: usize = 8;

/// The plan that serves the robots one after another: in priority order, the first robot whose
/// whole route (to each victim of its trip, then to its exit) exists on the graph without coming closer than
/// the coordination distance to any other robot still in the building drives it while the
/// others stand still; then the next. Serving a robot only frees space, so this greedy choice
/// finds such an order whenever one exists. `None` when at some point no robot can go.
///
/// It is the fallback when LaCAM's search runs out of budget: executed through the schedule,
/// the robots whose routes do not meet still drive at the same time.
pub fn sequential(p: &Problem<'_>) -> Option<JointPlan> {
    let g = p.graph;
    let n = p.agents.len();
    let mut pos: Vec<u32> = p.agents.iter().map(|a| a.start).collect();
    let mut left = service_order(p);
    let mut parked: Vec<usize> = Vec::new();
    let mut routes: Vec<Vec<Step>> = pos
        .iter()
        .map(|&v| {
            if v == NONE {
                Vec::new()
            } else {
                vec![Step { v, t: 0 }]
            }
        })
        .collect();
    let mut t = 0u32;
    let mut exits = vec![None; n];
    while !left.is_empty() {
        let pick = left.iter().enumerate().find_map(|(slot, &i)| {
            let free = |u: u32| {
                let pu = g.point(u);
                left.iter().chain(&parked).all(|&j| {
                    j == i || {
                        let q = g.point(pos[j]);
                        let d = dist(pu, q);
                        d >= p.agents[i].radius + p.agents[j].radius + p.margin
                    }
                })
            };
            let a = &p.agents[i];
            let mut path = vec![pos[i]];
            for &goal in a.victims.iter().chain(std::iter::once(&a.exit)) {
                let leg = bfs_path(g, *path.last()?, p.goals[goal].vertex, &free)?;
                path.extend(leg.into_iter().skip(1));
            }
            Some((slot, i, path))
        });
        let (slot, i, path) = pick?;
        for &v in path.iter().skip(1) {
            t += 1;
            routes[i].push(Step { v, t });
        }
        pos[i] = *path.last().expect("a path has a vertex");
        if p.agents[i].parks {
            parked.push(i);
        } else {
            t += 1; // the step it leaves the building
            exits[i] = Some(t);
        }
        left.remove(slot);
    }
    let plan = JointPlan {
        routes,
        makespan: t,
        nodes: 0,
        method: "sequential",
        exits,
        refined: RefineStats::default(),
    };
    if p.refine.iterations == 0 {
        return Some(plan);
    }
    let mut seq = sequence_of_plan(p, &plan);
    debug_assert!(super::lns::valid_sequence(p, &seq));
    let refined = refine(p, &mut seq);
    Some(plan_of_sequence(&seq, 0, "sequential", refined))
}

/// Expansions one robot's route may take in the prioritized fallback ([`prioritized`]): ten
/// times a repair's in the search on the plan, as a route here may wait for many routes
/// planned before it.
pub const PRIORITIZED_EXPANSIONS: usize = 200_000;

/// Work the prioritized fallback may do in all (expansions and the vertices marked unsafe
/// while the safe intervals are built, as [`Refine::work`](super::lns::Refine::work) counts
/// them): a robot walled in by starts is tried again after every route planned, so without
/// it the fallback could search quadratically long before it gives up. The plan of 256 robots
/// on `generate warehouse --seed 1000` took 2.7 x 10^8 (expansions and unsafe marks); ten times
/// the search on the plan's budget.
pub const PRIORITIZED_WORK: u64 = 1_000_000_000;

/// The fallback when LaCAM's search runs out of budget, tried before [`sequential`]:
/// prioritized planning ([`super::lns::prioritized`]) in the order of the one-after-another
/// plan (leaving robots first, then parking ones, each group by priority), every robot the
/// earliest route against those before it, the later ones waiting at their starts. Its
/// plan is valid by construction (and checked); the search on the plan then improves it as
/// it does LaCAM's. `None` when a robot finds no route: then robots are served one after
/// another.
pub fn prioritized(p: &Problem<'_>) -> Option<JointPlan> {
    let init = initial_states(p);
    let mut seq = super::lns::prioritized(
        p,
        &init,
        &service_order(p),
        PRIORITIZED_EXPANSIONS,
        PRIORITIZED_WORK,
    )?;
    let refined = refine(p, &mut seq);
    Some(plan_of_sequence(&seq, 0, "prioritized", refined))
}

/// The robots in the building in the fallbacks' order: those that leave first (each only
/// frees space), then those that park (each takes its place for good), each group in priority
/// order, ties by index.
fn service_order(p: &Problem<'_>) -> Vec<usize> {
    let mut left: Vec<usize> = (0..p.agents.len())
        .filter(|&i| p.agents[i].start != NONE)
        .collect();
    left.sort_by(|&a, &b| {
        p.agents[a]
            .parks
            .cmp(&p.agents[b].parks)
            .then(p.agents[b].priority.total_cmp(&p.agents[a].priority))
            .then(a.cmp(&b))
    });
    left
}

/// Breadth-first path from `s` to `goal` through vertices where `free` holds (`s` included).
fn bfs_path(g: &CoordGraph, s: u32, goal: u32, free: &impl Fn(u32) -> bool) -> Option<Vec<u32>> {
    let mut parent: HashMap<u32, u32> = HashMap::new();
    parent.insert(s, s);
    let mut q = VecDeque::from([s]);
    while let Some(x) = q.pop_front() {
        if x == goal {
            let mut path = vec![x];
            let mut y = x;
            while y != s {
                y = parent[&y];
                path.push(y);
            }
            path.reverse();
            return Some(path);
        }
        for y in g.neighbors(x) {
            if !parent.contains_key(&y) && free(y) {
                parent.insert(y, x);
                q.push_back(y);
            }
        }
    }
    None
}

/// The configuration generator and its scratch space.
struct Generator<'p, 'a> {
    p: &'p Problem<'a>,
    /// Per vertex, the vertices nearer to it than any two robots may stand.
    near: Arc<Near>,
    /// Block -> robot standing there in the current configuration.
    occ_cur: Vec<u32>,
    /// Block -> robot that will stand there in the next configuration.
    occ_next: Vec<u32>,
    /// The high-level node whose configuration `cur` and `occ_cur` hold (`NONE`: none yet).
    loaded: u32,
    cur: Vec<u32>,
    next: Vec<u32>,
    in_push: Vec<bool>,
}

impl<'p, 'a> Generator<'p, 'a> {
    fn new(p: &'p Problem<'a>) -> Self {
        let g = p.graph;
        let rmax = p.agents.iter().map(|a| a.radius).fold(0.0, f64::max);
        let n = p.agents.len();
        Self {
            p,
            near: g.near(2.0 * rmax + p.margin),
            occ_cur: vec![NONE; g.cols * g.rows],
            occ_next: vec![NONE; g.cols * g.rows],
            loaded: NONE,
            cur: vec![EXITED; n],
            next: vec![NONE; n],
            in_push: vec![false; n],
        }
    }

    fn goal_of(&self, i: usize, s: u32) -> &GoalField {
        self.p.goal_on(i, leg(s))
    }

    /// Whether robot `i` in state `s` must leave now (it stands on its exit, its trip done).
    fn must_exit(&self, i: usize, s: u32) -> bool {
        !self.p.agents[i].parks && self.p.at_last_goal(i, s)
    }

    /// Whether robot `i` in state `s` is done: out, or parked on its last goal.
    fn done(&self, i: usize, s: u32) -> bool {
        s == EXITED || (self.p.agents[i].parks && self.p.at_last_goal(i, s))
    }

    /// Sum over robots of the hops left (a leg counts the way on through the rest of the trip
    /// to the exit too).
    fn remaining(&self, cfg: &[u32]) -> u64 {
        cfg.iter()
            .enumerate()
            .map(|(i, &s)| {
                if s == EXITED {
                    return 0;
                }
                self.p.hops_left(i, s) + u64::from(!self.p.agents[i].parks)
            })
            .sum()
    }

    /// The vertices robot `i` in state `s` may be at in the next configuration, encoded
    /// without the leg (the low-level constraints of LaCAM).
    fn successors(&self, i: usize, s: u32) -> Vec<u32> {
        if s == EXITED || self.must_exit(i, s) {
            return vec![EXITED];
        }
        let v = vert(s);
        let mut out = vec![v];
        out.extend(self.p.graph.neighbors(v));
        out
    }

    fn d_min(&self, i: usize, j: usize) -> f64 {
        self.p.agents[i].radius + self.p.agents[j].radius + self.p.margin
    }

    /// Robots other than `i` whose place in `occ` is too close to `i` standing at `v`.
    fn conflicts(&self, occ: &[u32], i: usize, v: u32, out: &mut Vec<usize>) {
        out.clear();
        let g = self.p.graph;
        let pv = g.point(v);
        for &u in self.near.of(v) {
            let j = occ[g.block(u)];
            if j == NONE || j as usize == i {
                continue;
            }
            let d = dist(g.point(u), pv);
            if d < self.d_min(i, j as usize) {
                out.push(j as usize);
            }
        }
    }

    /// Whether the step from `from` to `to` keeps the transition rule: for every two robots in
    /// the building, next against next, current against next and next against current at least
    /// the coordination distance apart, and each robot staying or moving to a neighbour.
    fn valid_step(&mut self, from: &[u32], to: &[u32]) -> bool {
        let g = self.p.graph;
        let n = from.len();
        let pos = |s: u32| if s == EXITED { EXITED } else { vert(s) };
        for i in 0..n {
            let (a, b) = (pos(from[i]), pos(to[i]));
            if a != EXITED && b != EXITED && a != b && !g.adjacent(a, b) {
                return false;
            }
            if a == EXITED && b != EXITED {
                return false;
            }
        }
        // Occupancy of the next configuration, then each robot's current and next place
        // against it (the near lists cover every conflicting place).
        for i in 0..n {
            let b = pos(to[i]);
            if b != EXITED {
                self.occ_next[g.block(b)] = i as u32;
            }
        }
        let mut buf = Vec::new();
        let mut ok = true;
        'check: for i in 0..n {
            for v in [pos(from[i]), pos(to[i])] {
                if v == EXITED {
                    continue;
                }
                self.conflicts(&self.occ_next, i, v, &mut buf);
                if !buf.is_empty() {
                    ok = false;
                    break 'check;
                }
            }
        }
        for i in 0..n {
            let b = pos(to[i]);
            if b != EXITED {
                self.occ_next[g.block(b)] = NONE;
            }
        }
        ok
    }

    fn assign(&mut self, i: usize, v: u32) {
        self.next[i] = v;
        if v != EXITED {
            self.occ_next[self.p.graph.block(v)] = i as u32;
        }
    }

    /// The next configuration from `config` (of high-level node `id`), with the robots of
    /// `cons` fixed to their vertices and the others chosen by PIBT in `order`; `None` when the
    /// constraints are invalid.
    fn generate(
        &mut self,
        id: u32,
        config: &[u32],
        order: &[u32],
        cons: &[(usize, u32)],
    ) -> Option<Vec<u32>> {
        let n = config.len();
        let g = self.p.graph;
        self.load(id, config);
        self.next.fill(NONE);
        let ok = self.fill(config, order, cons);
        let out = ok.then(|| {
            (0..n)
                .map(|i| {
                    let v = self.next[i];
                    if v == EXITED {
                        EXITED
                    } else {
                        self.p.arrive(i, v, leg(config[i]))
                    }
                })
                .collect()
        });
        for &v in &self.next {
            if v != NONE && v != EXITED {
                self.occ_next[g.block(v)] = NONE;
            }
        }
        out
    }

    /// Makes `config` (of node `id`) the current configuration, in `cur` and `occ_cur`. The
    /// search expands the same node many times in a row (one constraint node each), so the
    /// occupancy is kept from one call to the next and rebuilt only when the node changes.
    fn load(&mut self, id: u32, config: &[u32]) {
        if self.loaded == id {
            return;
        }
        let g = self.p.graph;
        for i in 0..config.len() {
            if self.cur[i] != EXITED {
                self.occ_cur[g.block(self.cur[i])] = NONE;
            }
            self.cur[i] = if config[i] == EXITED {
                EXITED
            } else {
                vert(config[i])
            };
        }
        for (i, &c) in self.cur.iter().enumerate() {
            if c != EXITED {
                self.occ_cur[g.block(c)] = i as u32;
            }
        }
        self.loaded = id;
    }

    fn fill(&mut self, config: &[u32], order: &[u32], cons: &[(usize, u32)]) -> bool {
        let mut buf = Vec::new();
        for &(i, v) in cons {
            if self.next[i] != NONE {
                return false;
            }
            if v == EXITED {
                if !(config[i] == EXITED || self.must_exit(i, config[i])) {
                    return false;
                }
                self.assign(i, EXITED);
                continue;
            }
            if config[i] == EXITED || self.must_exit(i, config[i]) {
                return false;
            }
            let c = self.cur[i];
            if v != c && !self.p.graph.adjacent(c, v) {
                return false;
            }
            self.conflicts(&self.occ_next, i, v, &mut buf);
            if !buf.is_empty() {
                return false;
            }
            self.conflicts(&self.occ_cur, i, v, &mut buf);
            if !buf.is_empty() {
                return false;
            }
            self.assign(i, v);
        }
        for &i in order {
            let i = i as usize;
            if self.next[i] == NONE {
                self.pibt(config, i);
            }
        }
        true
    }

    /// Candidate vertices of robot `i` (state `s`), best first: fewer hops to its goal, then
    /// staying, then the nearer to the straight line from where its leg began to its goal (so
    /// that among equally short routes an unhindered robot takes the staircase along that
    /// line, which straight drives past stops then cut: `shortcut`), then the lower MDP cost.
    fn candidates(&self, i: usize, s: u32) -> Vec<u32> {
        let v = vert(s);
        let goal = self.goal_of(i, s);
        let g = self.p.graph;
        let (from, to) = (g.point(self.p.leg_start(i, leg(s))), g.point(goal.vertex));
        let line = self.p.ties == Ties::Line;
        let off = |u: u32| {
            if line {
                off_line(g.point(u), from, to)
            } else {
                0.0
            }
        };
        let mut c: Vec<u32> = std::iter::once(v).chain(g.neighbors(v)).collect();
        c.sort_by(|&a, &b| {
            goal.hops[a as usize]
                .cmp(&goal.hops[b as usize])
                .then((a != v).cmp(&(b != v)))
                .then(off(a).total_cmp(&off(b)))
                .then(goal.tie[a as usize].total_cmp(&goal.tie[b as usize]))
                .then(a.cmp(&b))
        });
        c
    }

    /// PIBT for robot `i`: take the best candidate free of every robot's current and next
    /// place; where the best is held only by robots still to move, ask them to make room and
    /// wait one step.
    fn pibt(&mut self, config: &[u32], i: usize) {
        let s = config[i];
        if s == EXITED || self.must_exit(i, s) {
            self.assign(i, EXITED);
            return;
        }
        let cur = self.cur[i];
        let mut buf = Vec::new();
        for v in self.candidates(i, s) {
            if v == cur {
                break;
            }
            self.conflicts(&self.occ_next, i, v, &mut buf);
            if !buf.is_empty() {
                continue;
            }
            self.conflicts(&self.occ_cur, i, v, &mut buf);
            if buf.is_empty() {
                self.assign(i, v);
                return;
            }
            let blockers = buf.clone();
            let mut ok = true;
            for &j in &blockers {
                if self.next[j] == NONE && !self.push(config, j, i, v, 1) {
                    ok = false;
                }
            }
            if ok {
                break;
            }
        }
        self.assign(i, cur);
    }

    /// Robot `j` makes room for robot `by` at `want`. In order of preference it moves to a free
    /// place (clear of every robot's current and next place) that clears `want`; to a free place
    /// farther from `want` (so a robot in line can step aside over two steps instead of being
    /// pushed along the line); or it waits while the robots in the way of a place that clears
    /// `want` make room in turn. Within each kind, fewer hops to its own goal first. Returns
    /// whether `j` (or its chain) moves.
    fn push(&mut self, config: &[u32], j: usize, by: usize, want: u32, depth: usize) -> bool {
        let s = config[j];
        if s == EXITED || self.must_exit(j, s) {
            self.assign(j, EXITED);
            return true;
        }
        self.in_push[j] = true;
        let cur = self.cur[j];
        let pw = self.p.graph.point(want);
        let d_to = |q: [f64; 2]| dist(q, pw);
        let here = d_to(self.p.graph.point(cur));
        let dmin = self.d_min(j, by);
        let mut buf = Vec::new();
        // (kind, candidate rank, vertex, blockers): kind 0 free and clearing, 1 free and
        // farther, 2 clearing once its blockers make room.
        let mut options: Vec<(u8, usize, u32, Vec<usize>)> = Vec::new();
        for (rank, v) in self.candidates(j, s).into_iter().enumerate() {
            if v == cur {
                continue;
            }
            let dv = d_to(self.p.graph.point(v));
            let clears = dv >= dmin;
            if !clears && dv <= here + 1e-9 {
                continue;
            }
            self.conflicts(&self.occ_next, j, v, &mut buf);
            if !buf.is_empty() {
                continue;
            }
            self.conflicts(&self.occ_cur, j, v, &mut buf);
            match (buf.is_empty(), clears) {
                (true, true) => options.push((0, rank, v, Vec::new())),
                (true, false) => options.push((1, rank, v, Vec::new())),
                (false, true) => options.push((2, rank, v, buf.clone())),
                (false, false) => {}
            }
        }
        match self.p.push {
            PushMode::StepAside => options.sort_by_key(|o| (o.0, o.1)),
            // In candidate order, clearing places only (free or after a chain).
            PushMode::Strict => {
                options.retain(|o| o.0 != 1);
                options.sort_by_key(|o| o.1);
            }
        }
        let mut moved = false;
        for (kind, _, v, chain) in options {
            if kind < 2 {
                // A chain tried for an earlier option may have taken places since the options
                // were listed: check again.
                self.conflicts(&self.occ_next, j, v, &mut buf);
                if !buf.is_empty() {
                    continue;
                }
                self.assign(j, v);
                moved = true;
                break;
            }
            // Held by current places only: robots that already chose a next place away from
            // `v` will have left it; the others are asked to make room in turn.
            if depth < self.p.agents.len()
                && chain
                    .iter()
                    .all(|&k| self.next[k] != NONE || (!self.in_push[k] && k != by))
            {
                let mut ok = true;
                for &k in &chain {
                    if self.next[k] == NONE && !self.push(config, k, j, v, depth + 1) {
                        ok = false;
                    }
                }
                if ok {
                    self.assign(j, cur);
                    moved = true;
                    break;
                }
            }
        }
        self.in_push[j] = false;
        moved
    }
}

#[cfg(test)]
mod tests {
    use super::{LNodes, NONE};

    #[test]
    fn constraint_nodes_keep_their_constraints_and_queues_across_chunks() {
        let mut l = LNodes::default();
        let root = l.push(NONE, 0, NONE);
        let mut q = LNodes::queue_of(root);
        // A chain three deep below the root, then enough siblings to fill several chunks.
        let a = l.push(root, 5, 50);
        let b = l.push(a, 2, 20);
        let c = l.push(b, 7, 70);
        let mut out = Vec::new();
        l.constraints(c, &mut out);
        assert_eq!(out, vec![(5, 50), (2, 20), (7, 70)]);
        l.constraints(root, &mut out);
        assert!(out.is_empty());
        let n = 3 * LNodes::CHUNK + 17;
        let mut pushed = Vec::new();
        for k in 0..n {
            let x = l.push(b, k % 11, k as u32);
            l.push_back(&mut q, x);
            pushed.push(x);
        }
        assert_eq!(l.len(), n + 4);
        assert_eq!(l.pop_front(&mut q), Some(root));
        for &x in &pushed {
            assert_eq!(l.pop_front(&mut q), Some(x));
        }
        assert_eq!(l.pop_front(&mut q), None);
        l.constraints(pushed[n - 1], &mut out);
        assert_eq!(out, vec![(5, 50), (2, 20), ((n - 1) % 11, (n - 1) as u32)]);
        // An emptied queue takes nodes again.
        l.push_back(&mut q, c);
        assert_eq!(l.pop_front(&mut q), Some(c));
    }
}
