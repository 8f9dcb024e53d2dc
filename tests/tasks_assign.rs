//! Tests of the round assignment: brute-force oracle, edge cases, textbook
//! Kuhn–Munkres instances and no-panic properties.

use proptest::prelude::*;
use rescue_sim::tasks::assign::*;

const INF: f64 = f64::INFINITY;

/// Owned data behind a [`Round`].
#[derive(Debug, Clone)]
struct Data {
    to_victim: Vec<Vec<f64>>,
    between: Vec<Vec<f64>>,
    out: Vec<f64>,
    capacity: Vec<usize>,
    priority: Vec<i64>,
}

impl Data {
    fn round(&self) -> Round<'_> {
        Round {
            to_victim: &self.to_victim,
            between: &self.between,
            out: &self.out,
            capacity: &self.capacity,
            priority: &self.priority,
        }
    }
}

/// Tiny deterministic LCG (Knuth's MMIX constants).
struct Lcg(u64);

impl Lcg {
    fn next(&mut self) -> u64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        self.0 >> 33
    }
    fn below(&mut self, n: u64) -> u64 {
        self.next() % n
    }
    /// A cost: mostly small (ties happen), sometimes fractional, infinite or NaN.
    fn cost(&mut self) -> f64 {
        match self.below(20) {
            0..=2 => INF,
            3 => f64::NAN,
            4..=9 => self.below(10) as f64,
            _ => self.below(100_000) as f64 / 1000.0,
        }
    }
}

/// A random case: up to 4 robots x 6 victims, capacity 1 or mixed 1/2.
fn random_case(rng: &mut Lcg, mixed: bool) -> Data {
    let robots = rng.below(5) as usize;
    let victims = rng.below(7) as usize;
    let grid = |rng: &mut Lcg, n: usize, m: usize| -> Vec<Vec<f64>> {
        (0..n)
            .map(|_| (0..m).map(|_| rng.cost()).collect())
            .collect()
    };
    Data {
        to_victim: grid(rng, robots, victims),
        between: grid(rng, victims, victims),
        out: (0..victims)
            .map(|_| {
                if rng.below(8) == 0 {
                    INF
                } else {
                    rng.below(20) as f64 / 2.0
                }
            })
            .collect(),
        capacity: (0..robots)
            .map(|_| if mixed { 1 + rng.below(2) as usize } else { 1 })
            .collect(),
        priority: (0..victims).map(|_| rng.below(3) as i64).collect(),
    }
}

/// Rule key and objectives of a round in units.
#[derive(Debug, Clone, PartialEq, Eq)]
struct Eval {
    busy: usize,
    count: usize,
    profile: Vec<usize>,
    makespan: i64,
    sum: i64,
}

impl Eval {
    /// Larger is better on the rules.
    fn rules(&self) -> (usize, usize, Vec<usize>) {
        (self.busy, self.count, self.profile.clone())
    }
    fn objective(&self, objective: Objective) -> (i64, i64) {
        match objective {
            Objective::Makespan => (self.makespan, self.sum),
            Objective::SumOfTimes => (self.sum, 0),
        }
    }
}

/// Victims per priority value, highest priority first.
fn profile(priority: &[i64], victims: impl Iterator<Item = usize>) -> Vec<usize> {
    let mut values = priority.to_vec();
    values.sort_unstable_by(|a, b| b.cmp(a));
    values.dedup();
    let mut counts = vec![0; values.len()];
    for v in victims {
        counts[values.iter().position(|&p| p == priority[v]).unwrap()] += 1;
    }
    counts
}

/// Evaluates trips, asserting they are feasible (disjoint, within capacity,
/// finite cost).
fn evaluate(data: &Data, trips: &[Vec<usize>]) -> Eval {
    let round = data.round();
    assert_eq!(trips.len(), data.to_victim.len());
    let mut seen = vec![false; data.out.len()];
    let (mut busy, mut makespan, mut sum) = (0, 0, 0);
    for (r, trip) in trips.iter().enumerate().filter(|(_, t)| !t.is_empty()) {
        assert!(
            trip.len() <= data.capacity[r],
            "capacity of robot {r}: {trips:?}"
        );
        for &v in trip {
            assert!(!seen[v], "victim {v} twice: {trips:?}");
            seen[v] = true;
        }
        let units = cost_units(trip_cost(&round, r, trip)).expect("infinite trip");
        busy += 1;
        makespan = makespan.max(units);
        sum += trip.len() as i64 * units;
    }
    let assigned = (0..seen.len()).filter(|&v| seen[v]);
    Eval {
        busy,
        count: assigned.clone().count(),
        profile: profile(&data.priority, assigned),
        makespan,
        sum,
    }
}

/// Cheapest units over pickup orders of `set` for robot `r` (Heap's
/// algorithm over permutations), `None` when every order is infinite.
fn best_order(data: &Data, r: usize, set: &mut [usize]) -> Option<i64> {
    fn go(data: &Data, r: usize, k: usize, a: &mut [usize], best: &mut Option<i64>) {
        if k <= 1 {
            if let Some(u) = cost_units(trip_cost(&data.round(), r, a)) {
                *best = Some(best.map_or(u, |b: i64| b.min(u)));
            }
            return;
        }
        for i in 0..k {
            go(data, r, k - 1, a, best);
            let j = if k.is_multiple_of(2) { i } else { 0 };
            a.swap(j, k - 1);
        }
    }
    let mut best = None;
    go(data, r, set.len(), set, &mut best);
    best
}

/// Brute force: the best round over every victim -> robot-or-nobody map.
fn brute(data: &Data, objective: Objective) -> Eval {
    let robots = data.to_victim.len();
    let victims = data.out.len();
    let mut best: Option<Eval> = None;
    let mut code = vec![0usize; victims];
    loop {
        if let Some(eval) = brute_eval(data, &code, robots) {
            let better = match &best {
                None => true,
                Some(b) => {
                    eval.rules() > b.rules()
                        || (eval.rules() == b.rules()
                            && eval.objective(objective) < b.objective(objective))
                }
            };
            if better {
                best = Some(eval);
            }
        }
        // Next code in base robots + 1 (digit 0 = nobody).
        let mut i = 0;
        while i < victims && code[i] == robots {
            code[i] = 0;
            i += 1;
        }
        if i == victims {
            break;
        }
        code[i] += 1;
    }
    best.unwrap()
}

/// Evaluates one map (digit d > 0 = robot d - 1), `None` when infeasible.
fn brute_eval(data: &Data, code: &[usize], robots: usize) -> Option<Eval> {
    let (mut busy, mut makespan, mut sum) = (0, 0, 0);
    for r in 0..robots {
        let mut set: Vec<usize> = (0..code.len()).filter(|&v| code[v] == r + 1).collect();
        if set.is_empty() {
            continue;
        }
        if set.len() > data.capacity[r] {
            return None;
        }
        let units = best_order(data, r, &mut set)?;
        busy += 1;
        makespan = makespan.max(units);
        sum += set.len() as i64 * units;
    }
    let assigned = (0..code.len()).filter(|&v| code[v] > 0);
    Some(Eval {
        busy,
        count: assigned.clone().count(),
        profile: profile(&data.priority, assigned),
        makespan,
        sum,
    })
}

/// Runs the oracle comparison on `cases` random cases.
fn oracle(seed: u64, cases: usize, mixed: bool) {
    let mut rng = Lcg(seed);
    for case in 0..cases {
        let data = random_case(&mut rng, mixed);
        let greedy = evaluate(&data, &assign(&data.round(), Rule::Greedy).trips);
        for objective in [Objective::SumOfTimes, Objective::Makespan] {
            let got = assign(&data.round(), Rule::Optimal(objective));
            let eval = evaluate(&data, &got.trips);
            let want = brute(&data, objective);
            assert_eq!(
                eval.rules(),
                want.rules(),
                "case {case} {objective:?}: {data:?} -> {got:?}"
            );
            assert_eq!(
                eval.objective(objective),
                want.objective(objective),
                "case {case} {objective:?}: {data:?} -> {got:?}"
            );
            // Optimal <= Greedy in the rules-then-objective order, and on x
            // itself whenever Greedy meets the same rules.
            let rules_ok = eval.rules() > greedy.rules()
                || (eval.rules() == greedy.rules()
                    && eval.objective(objective) <= greedy.objective(objective));
            assert!(
                rules_ok,
                "case {case}: optimal {eval:?} vs greedy {greedy:?}"
            );
            if eval.rules() == greedy.rules() {
                assert!(eval.objective(objective).0 <= greedy.objective(objective).0);
            }
        }
    }
}

#[test]
fn oracle_capacity_one() {
    oracle(1, 400, false);
}

#[test]
fn oracle_mixed_capacity() {
    oracle(2, 400, true);
}

#[test]
fn no_robots() {
    let data = Data {
        to_victim: vec![],
        between: vec![],
        out: vec![1.0, 2.0],
        capacity: vec![],
        priority: vec![0, 0],
    };
    for rule in [
        Rule::Greedy,
        Rule::Optimal(Objective::Makespan),
        Rule::Optimal(Objective::SumOfTimes),
    ] {
        let a = assign(&data.round(), rule);
        assert!(a.trips.is_empty());
        assert_eq!(a.unreachable, vec![0, 1]);
        assert_eq!((a.makespan, a.sum_of_times), (0.0, 0.0));
    }
}

#[test]
fn no_victims() {
    let data = Data {
        to_victim: vec![vec![], vec![]],
        between: vec![],
        out: vec![],
        capacity: vec![1, 2],
        priority: vec![],
    };
    for rule in [
        Rule::Greedy,
        Rule::Optimal(Objective::Makespan),
        Rule::Optimal(Objective::SumOfTimes),
    ] {
        let a = assign(&data.round(), rule);
        assert_eq!(a.trips, vec![Vec::<usize>::new(), vec![]]);
        assert!(a.unreachable.is_empty());
        assert_eq!(a.makespan, 0.0);
    }
}

#[test]
fn more_robots_than_victims() {
    let data = Data {
        to_victim: vec![
            vec![5.0, 1.0],
            vec![1.0, 5.0],
            vec![2.0, 2.0],
            vec![9.0, 9.0],
        ],
        between: vec![],
        out: vec![0.0, 0.0],
        capacity: vec![1; 4],
        priority: vec![0, 0],
    };
    for objective in [Objective::Makespan, Objective::SumOfTimes] {
        let a = assign(&data.round(), Rule::Optimal(objective));
        assert_eq!(a.trips, vec![vec![1], vec![0], vec![], vec![]]);
        assert_eq!((a.makespan, a.sum_of_times), (1.0, 2.0));
    }
}

#[test]
fn all_infinite() {
    let data = Data {
        to_victim: vec![vec![INF, INF], vec![INF, INF]],
        between: vec![vec![INF, INF], vec![INF, INF]],
        out: vec![INF, INF],
        capacity: vec![2, 1],
        priority: vec![1, 0],
    };
    for rule in [
        Rule::Greedy,
        Rule::Optimal(Objective::Makespan),
        Rule::Optimal(Objective::SumOfTimes),
    ] {
        let a = assign(&data.round(), rule);
        assert_eq!(a.trips, vec![Vec::<usize>::new(), vec![]]);
        assert_eq!(a.unreachable, vec![0, 1]);
    }
}

#[test]
fn nan_is_unreachable_and_negative_is_zero() {
    let data = Data {
        to_victim: vec![vec![f64::NAN, f64::NAN, -3.0], vec![4.0, f64::NAN, 7.0]],
        between: vec![],
        out: vec![1.0, 1.0, 1.0],
        capacity: vec![1, 1],
        priority: vec![0, 0, 0],
    };
    for rule in [
        Rule::Greedy,
        Rule::Optimal(Objective::Makespan),
        Rule::Optimal(Objective::SumOfTimes),
    ] {
        let a = assign(&data.round(), rule);
        assert_eq!(a.trips, vec![vec![2], vec![0]]);
        assert_eq!(a.unreachable, vec![1]);
        assert_eq!(a.makespan, 5.0);
    }
    assert_eq!(trip_cost(&data.round(), 0, &[0]), INF);
    assert_eq!(cost_units(f64::NAN), None);
    assert_eq!(cost_units(-1.0), Some(0));
    assert_eq!(cost_units(1.2346), Some(1235));
}

/// Points on a line: robot at 0, victims at 5, 1, 3, exit at 10.
fn line_case() -> Data {
    let x = [5.0_f64, 1.0, 3.0];
    Data {
        to_victim: vec![x.to_vec()],
        between: x
            .iter()
            .map(|a| x.iter().map(|b| (a - b).abs()).collect())
            .collect(),
        out: x.iter().map(|a| 10.0 - a).collect(),
        capacity: vec![3],
        priority: vec![0, 0, 0],
    }
}

#[test]
fn capacity_three_trip_order_is_optimal() {
    let data = line_case();
    for rule in [
        Rule::Greedy,
        Rule::Optimal(Objective::Makespan),
        Rule::Optimal(Objective::SumOfTimes),
    ] {
        let a = assign(&data.round(), rule);
        assert_eq!(a.trips, vec![vec![1, 2, 0]], "{rule:?}");
        assert_eq!(a.makespan, 10.0);
        assert_eq!(a.sum_of_times, 30.0);
    }
    assert_eq!(
        trip_cost(&data.round(), 0, &[0, 1, 2]),
        5.0 + 4.0 + 2.0 + 7.0
    );
}

#[test]
fn priority_forces_far_victim_first() {
    let data = Data {
        to_victim: vec![vec![1.0, 50.0]],
        between: vec![],
        out: vec![1.0, 50.0],
        capacity: vec![1],
        priority: vec![0, 5],
    };
    for rule in [
        Rule::Greedy,
        Rule::Optimal(Objective::Makespan),
        Rule::Optimal(Objective::SumOfTimes),
    ] {
        let a = assign(&data.round(), rule);
        assert_eq!(a.trips, vec![vec![1]], "{rule:?}");
        assert!(a.unreachable.is_empty());
    }
}

#[test]
fn one_each_before_a_second() {
    // Robot 0 (capacity 2) is nearest to both victims, robot 1 only reaches
    // victim 0: robot 1 must not idle.
    let data = Data {
        to_victim: vec![vec![1.0, 1.0], vec![10.0, INF]],
        between: vec![vec![0.0, 0.0], vec![0.0, 0.0]],
        out: vec![0.0, 0.0],
        capacity: vec![2, 1],
        priority: vec![0, 0],
    };
    for objective in [Objective::Makespan, Objective::SumOfTimes] {
        let a = assign(&data.round(), Rule::Optimal(objective));
        assert_eq!(a.trips, vec![vec![1], vec![0]]);
    }
}

#[test]
fn deterministic() {
    let mut rng = Lcg(7);
    for _ in 0..50 {
        let data = random_case(&mut rng, true);
        for rule in [
            Rule::Greedy,
            Rule::Optimal(Objective::Makespan),
            Rule::Optimal(Objective::SumOfTimes),
        ] {
            assert_eq!(
                assign(&data.round(), rule),
                assign(&data.clone().round(), rule)
            );
        }
    }
}

#[test]
fn large_capacity_two_uses_slot_heuristic_feasibly() {
    let mut rng = Lcg(11);
    let (robots, victims) = (6, 20);
    let pos: Vec<f64> = (0..victims)
        .map(|_| rng.below(1000) as f64 / 10.0)
        .collect();
    let start: Vec<f64> = (0..robots).map(|_| rng.below(1000) as f64 / 10.0).collect();
    let data = Data {
        to_victim: start
            .iter()
            .map(|s| pos.iter().map(|p| (s - p).abs()).collect())
            .collect(),
        between: pos
            .iter()
            .map(|a| pos.iter().map(|b| (a - b).abs()).collect())
            .collect(),
        out: pos.iter().map(|p| p.min(100.0 - p)).collect(),
        capacity: vec![2; robots],
        priority: (0..victims).map(|v| (v % 3) as i64).collect(),
    };
    for objective in [Objective::Makespan, Objective::SumOfTimes] {
        let a = assign(&data.round(), Rule::Optimal(objective));
        let eval = evaluate(&data, &a.trips);
        assert_eq!((eval.busy, eval.count), (robots, 2 * robots));
        // Priority 2 (6 victims) first, then 6 of the 7 of priority 1.
        assert_eq!(eval.profile, vec![6, 6, 0]);
        assert_eq!(a, assign(&data.round(), Rule::Optimal(objective)));
    }
}

/// A square textbook instance: robot r to victim v costs `m[r][v]`, exits free.
fn textbook(m: Vec<Vec<f64>>) -> Data {
    let n = m.first().map_or(0, Vec::len);
    Data {
        capacity: vec![1; m.len()],
        to_victim: m,
        between: vec![],
        out: vec![0.0; n],
        priority: vec![0; n],
    }
}

#[test]
fn kuhn_munkres_textbook_wikipedia() {
    // Wikipedia "Hungarian algorithm" example (clean bathroom, sweep floors,
    // wash windows for Alice, Bob, Carol): optimum 15.
    let data = textbook(vec![
        vec![8.0, 4.0, 7.0],
        vec![5.0, 2.0, 3.0],
        vec![9.0, 4.0, 8.0],
    ]);
    let a = assign(&data.round(), Rule::Optimal(Objective::SumOfTimes));
    assert_eq!(a.trips, vec![vec![0], vec![2], vec![1]]);
    assert_eq!(a.sum_of_times, 15.0);
}

#[test]
fn kuhn_munkres_textbook_scipy() {
    // scipy.optimize.linear_sum_assignment docs example: optimum 5.
    let data = textbook(vec![
        vec![4.0, 1.0, 3.0],
        vec![2.0, 0.0, 5.0],
        vec![3.0, 2.0, 2.0],
    ]);
    let a = assign(&data.round(), Rule::Optimal(Objective::SumOfTimes));
    assert_eq!(a.trips, vec![vec![1], vec![0], vec![2]]);
    assert_eq!(a.sum_of_times, 5.0);
}

#[test]
fn bottleneck_differs_from_min_sum() {
    // Sum optimum {1, 100} = 101 has makespan 100; bottleneck {60, 60}.
    let data = textbook(vec![vec![1.0, 60.0], vec![60.0, 100.0]]);
    let sum = assign(&data.round(), Rule::Optimal(Objective::SumOfTimes));
    assert_eq!(
        (sum.trips.clone(), sum.sum_of_times),
        (vec![vec![0], vec![1]], 101.0)
    );
    let mk = assign(&data.round(), Rule::Optimal(Objective::Makespan));
    assert_eq!(
        (mk.trips.clone(), mk.makespan),
        (vec![vec![1], vec![0]], 60.0)
    );
}

fn any_cost() -> impl Strategy<Value = f64> {
    prop_oneof![
        Just(f64::NAN),
        Just(INF),
        Just(f64::NEG_INFINITY),
        Just(f64::MAX),
        -10.0..1e12f64,
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, ..ProptestConfig::default() })]

    /// Ragged, short or hostile inputs never panic and give feasible trips.
    #[test]
    fn never_panics(
        to in prop::collection::vec(prop::collection::vec(any_cost(), 0..6), 0..4),
        between in prop::collection::vec(prop::collection::vec(any_cost(), 0..6), 0..6),
        out in prop::collection::vec(any_cost(), 0..6),
        capacity in prop::collection::vec(0usize..4, 0..5),
        priority in prop::collection::vec(any::<i64>(), 0..7),
    ) {
        let round = Round { to_victim: &to, between: &between, out: &out, capacity: &capacity, priority: &priority };
        for rule in [Rule::Greedy, Rule::Optimal(Objective::Makespan), Rule::Optimal(Objective::SumOfTimes)] {
            let a = assign(&round, rule);
            prop_assert_eq!(a.trips.len(), to.len());
            for (r, trip) in a.trips.iter().enumerate() {
                prop_assert!(trip.len() <= capacity.get(r).copied().unwrap_or(1));
                if !trip.is_empty() {
                    prop_assert!(trip_cost(&round, r, trip).is_finite());
                }
            }
        }
    }
}
