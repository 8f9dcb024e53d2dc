//! Which free robot goes to which frontier target, by one of two strategies:
//!
//! - **coordinated** (Burgard, Moors, Stachniss, Schneider, T-RO 2005, their Table I): every
//!   target starts with its utility, its gain over the largest gain; in turn, the robot and
//!   target with the highest utility minus cost (the path length over the longest finite one,
//!   so both are in [0, 1] and weigh alike, their beta = 1) are paired, and the utility of
//!   every target within sensing range of the one taken drops by the probability that it is
//!   seen from there (`1 - d / see`, their linear visibility model). A target goes to one
//!   robot at most; a robot left without one waits where it is.
//! - **nearest** (Yamauchi, 1997; explore_lite): every robot its nearest target by path length,
//!   whatever the others do (several may choose the same one).
//!
//! Ties go to the lower robot index, then the lower target index, so a round is deterministic.

use super::Target;

/// A free robot: its path length (metres) to every target, infinite where it cannot reach it.
#[derive(Debug, Clone, PartialEq)]
pub struct Candidate {
    /// Index of the robot (the caller's).
    pub robot: usize,
    /// Path length to each target.
    pub cost: Vec<f64>,
}

/// A robot and the target it goes to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Assignment {
    /// Index of the robot.
    pub robot: usize,
    /// Index of the target.
    pub target: usize,
}

/// Pairs robots with targets by `strategy` (see the module); `see` is the distance within which
/// a target is seen from another (the victim range).
pub fn assign(
    strategy: crate::scenario::ExploreStrategy,
    targets: &[Target],
    robots: &[Candidate],
    see: f64,
) -> Vec<Assignment> {
    match strategy {
        crate::scenario::ExploreStrategy::Nearest => nearest(robots),
        crate::scenario::ExploreStrategy::Coordinated => coordinated(targets, robots, see),
    }
}

fn nearest(robots: &[Candidate]) -> Vec<Assignment> {
    robots
        .iter()
        .filter_map(|r| {
            let (t, c) = r
                .cost
                .iter()
                .enumerate()
                .min_by(|a, b| a.1.total_cmp(b.1).then(a.0.cmp(&b.0)))?;
            c.is_finite().then_some(Assignment {
                robot: r.robot,
                target: t,
            })
        })
        .collect()
}

fn coordinated(targets: &[Target], robots: &[Candidate], see: f64) -> Vec<Assignment> {
    let max_gain = targets.iter().map(|t| t.gain).max().unwrap_or(0).max(1) as f64;
    let mut utility: Vec<f64> = targets.iter().map(|t| t.gain as f64 / max_gain).collect();
    let max_cost = robots
        .iter()
        .flat_map(|r| r.cost.iter().copied())
        .filter(|c| c.is_finite())
        .fold(0.0, f64::max)
        .max(1e-9);
    let mut taken = vec![false; targets.len()];
    let mut done = vec![false; robots.len()];
    let mut out = Vec::new();
    loop {
        let mut best: Option<(f64, usize, usize)> = None;
        for (k, r) in robots.iter().enumerate() {
            if done[k] {
                continue;
            }
            for (t, &c) in r.cost.iter().enumerate() {
                if taken[t] || !c.is_finite() {
                    continue;
                }
                let score = utility[t] - c / max_cost;
                if best.is_none_or(|(b, _, _)| score > b) {
                    best = Some((score, k, t));
                }
            }
        }
        let Some((_, k, t)) = best else { break };
        done[k] = true;
        taken[t] = true;
        out.push(Assignment {
            robot: robots[k].robot,
            target: t,
        });
        let p = targets[t].point;
        for (u, other) in targets.iter().enumerate() {
            let d = crate::geom::dist(p, other.point);
            if d < see {
                utility[u] *= d / see;
            }
        }
    }
    out.sort_by_key(|a| a.robot);
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::ExploreStrategy;

    fn target(x: f64, gain: usize) -> Target {
        Target {
            cells: vec![0],
            stand: 0,
            point: [x, 0.0],
            gain,
        }
    }

    /// Two robots side by side, two frontiers: one near both robots, one far. Nearest sends
    /// both to the near one; coordinated splits them (Burgard's Fig. 1 in one dimension).
    #[test]
    fn coordinated_spreads_the_robots_where_nearest_sends_them_together() {
        let targets = [target(2.0, 50), target(30.0, 50)];
        let robots = [
            Candidate {
                robot: 0,
                cost: vec![2.0, 30.0],
            },
            Candidate {
                robot: 1,
                cost: vec![3.0, 29.0],
            },
        ];
        let n = assign(ExploreStrategy::Nearest, &targets, &robots, 5.0);
        assert_eq!(n.iter().map(|a| a.target).collect::<Vec<_>>(), vec![0, 0]);
        let c = assign(ExploreStrategy::Coordinated, &targets, &robots, 5.0);
        let mut got: Vec<usize> = c.iter().map(|a| a.target).collect();
        got.sort();
        assert_eq!(got, vec![0, 1]);
        assert_eq!(
            c[0],
            Assignment {
                robot: 0,
                target: 0
            }
        );
    }

    #[test]
    fn unreachable_targets_are_never_given() {
        let targets = [target(2.0, 50)];
        let robots = [Candidate {
            robot: 3,
            cost: vec![f64::INFINITY],
        }];
        for s in [ExploreStrategy::Nearest, ExploreStrategy::Coordinated] {
            assert!(assign(s, &targets, &robots, 5.0).is_empty());
        }
    }
}
