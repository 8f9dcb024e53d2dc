//! `knowledge.comm = "range"` (`docs/exploration.md`, "Maps merged in range"): a map a robot,
//! its own scans in it, merged with the robots in range at every sync. The team's belief
//! (every scan) stays the planning floor; these maps decide where each robot looks
//! (`super::explore`'s rounds read them).

use super::sense::Sensing;
use super::state::MissionState;
use crate::scenario::Scenario;
use crate::sensing::BeliefMap;
use crate::sim::controller::dist;

/// `knowledge.comm = "range"`: every robot's own map (its scans, and what it merged from
/// robots in range) and the cells it counts as searched. The team's belief (every scan) stays
/// the planning floor; these decide where each robot looks (`docs/exploration.md`).
#[derive(Debug, Clone)]
pub(crate) struct OwnMaps {
    /// Robots within this distance (metres) of each other, directly or through others in
    /// range, merge their maps at every sync.
    pub range: f64,
    pub maps: Vec<BeliefMap>,
    pub searched: Vec<Vec<bool>>,
}

impl OwnMaps {
    pub(super) fn new(scn: &Scenario, range: f64) -> Self {
        let params = scn.sensing.unwrap_or_default().logodds;
        let start = BeliefMap::from_prior(&scn.grid, params);
        let n = scn.robots.len();
        Self {
            range,
            maps: vec![start; n],
            searched: vec![vec![false; scn.grid.len()]; n],
        }
    }

    /// The groups of robots that can talk: `members` (robot indices) linked when within
    /// `range` of each other, in connected groups (ordered by their lowest index).
    fn groups(&self, members: &[(usize, [f64; 2])]) -> Vec<Vec<usize>> {
        let mut group = vec![usize::MAX; members.len()];
        let mut out = Vec::new();
        for s in 0..members.len() {
            if group[s] != usize::MAX {
                continue;
            }
            group[s] = out.len();
            let mut g = vec![s];
            let mut k = 0;
            while k < g.len() {
                let a = members[g[k]].1;
                for (j, m) in members.iter().enumerate() {
                    if group[j] == usize::MAX && dist(a, m.1) <= self.range {
                        group[j] = out.len();
                        g.push(j);
                    }
                }
                k += 1;
            }
            let mut robots: Vec<usize> = g.iter().map(|&i| members[i].0).collect();
            robots.sort_unstable();
            out.push(robots);
        }
        out
    }

    /// Robots in each group merge maps and searched cells: the first takes in every other's,
    /// then every other takes in the first's (the merge is a join, so all end equal).
    fn merge(&mut self, members: &[(usize, [f64; 2])]) {
        for g in self.groups(members) {
            let Some((&first, rest)) = g.split_first() else {
                continue;
            };
            for &j in rest {
                let (a, b) = two(&mut self.maps, first, j);
                a.merge(b);
                let (a, b) = two(&mut self.searched, first, j);
                a.iter_mut().zip(b.iter()).for_each(|(x, y)| *x |= *y);
            }
            for &j in rest {
                let (a, b) = two(&mut self.maps, first, j);
                b.merge(a);
                let (a, b) = two(&mut self.searched, first, j);
                b.copy_from_slice(a);
            }
        }
    }
}

/// Mutable references to two different elements of `v`.
fn two<T>(v: &mut [T], i: usize, j: usize) -> (&mut T, &mut T) {
    assert_ne!(i, j);
    if i < j {
        let (a, b) = v.split_at_mut(j);
        (&mut a[i], &mut b[0])
    } else {
        let (a, b) = v.split_at_mut(i);
        (&mut b[0], &mut a[j])
    }
}

/// With `comm = "range"`, every scan of this tick goes into its robot's own map too.
pub(super) fn integrate_own(st: &mut MissionState<'_>, sensing: &Sensing) {
    let time = st.time();
    let Some(own) = st.explore.as_mut().and_then(|x| x.own.as_mut()) else {
        return;
    };
    for scan in sensing.scans() {
        if (scan.time - time).abs() <= 1e-6 {
            own.maps[scan.robot].integrate(scan);
        }
    }
}

/// With `comm = "range"`, at every sync the working robots in the building merge their maps
/// with those in range of them.
pub(super) fn merge_in_range(st: &mut MissionState<'_>) {
    let members: Vec<(usize, [f64; 2])> = st
        .robots
        .iter()
        .enumerate()
        .filter(|(_, r)| r.active())
        .map(|(k, r)| (k, r.pos))
        .collect();
    if let Some(own) = st.explore.as_mut().and_then(|x| x.own.as_mut()) {
        own.merge(&members);
    }
}
