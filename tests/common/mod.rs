//! Helpers shared by the integration tests.
#![allow(dead_code)]

use std::path::PathBuf;

/// A regression mission of `tests/data/regressions` (each the floor and events of a bug a
/// stress run found), loaded.
pub fn regression_scenario(name: &str) -> rescue_sim::scenario::Scenario {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/regressions")
        .join(name);
    rescue_sim::scenario::Scenario::load(&path).unwrap_or_else(|e| panic!("{e}"))
}

/// The vendored public test maps (`tests/data/maps`, see its PROVENANCE.md).
///
/// Always the repository's own copy: no environment variable changes it, and a missing folder
/// fails the test that asked for it.
pub fn maps_dir() -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/maps");
    assert!(
        dir.is_dir(),
        "the vendored test maps are missing: {} (see tests/data/maps/PROVENANCE.md)",
        dir.display()
    );
    dir
}

/// A tiny deterministic PRNG (xorshift64*), so the tests need no seeding crate.
pub struct XorShift(u64);

impl XorShift {
    /// A generator from a seed (any value, 0 included).
    pub fn new(seed: u64) -> Self {
        Self(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1)
    }
    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        let mut x = self.0;
        x ^= x >> 12;
        x ^= x << 25;
        x ^= x >> 27;
        self.0 = x;
        x.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    /// Uniform in `0..n` (`n > 0`).
    pub fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n as u64) as usize
    }
    /// Uniform in `[0, 1)`.
    pub fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    /// Uniform in `[lo, hi)`.
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }
}

/// A temporary folder, removed with everything in it when dropped (the tests' own small
/// stand-in for the `tempfile` crate, which as a dev-dependency would change the features of
/// crates shared with the binary and make `cargo test` rebuild them).
pub struct TempDir(PathBuf);

impl TempDir {
    /// The folder.
    pub fn path(&self) -> &std::path::Path {
        &self.0
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// A new empty folder under the system's temporary folder, unique to this process and call.
pub fn tempdir() -> std::io::Result<TempDir> {
    use std::sync::atomic::{AtomicU64, Ordering};
    static NEXT: AtomicU64 = AtomicU64::new(0);
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.subsec_nanos());
    loop {
        let k = NEXT.fetch_add(1, Ordering::Relaxed);
        let dir = std::env::temp_dir().join(format!(
            "rescue-sim-test-{}-{nanos:09}-{k}",
            std::process::id()
        ));
        match std::fs::create_dir(&dir) {
            Ok(()) => return Ok(TempDir(dir)),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
            Err(e) => return Err(e),
        }
    }
}

/// The names of the victims a mission reported unreachable that the final map still connects to
/// an exit: breadth-first search over the admissible cells of the final map, from where the
/// victim lies (an independent check of the mission's reachability rules).
pub fn falsely_unreachable(
    scn: &rescue_sim::scenario::Scenario,
    r: &rescue_sim::sim::MissionReport,
    rec: &rescue_sim::sim::MemoryRecorder,
) -> Vec<String> {
    let Some((grid, inflated)) = rec.final_map.clone() else {
        return Vec::new();
    };
    let exits: Vec<usize> = scn
        .exits
        .iter()
        .map(|e| grid.index(grid.world_to_cell(e.position).unwrap()))
        .collect();
    let mut wrong = Vec::new();
    for (i, v) in r.victims.iter().enumerate() {
        if v.status != "unreachable" {
            continue;
        }
        let pos = rec
            .frames
            .last()
            .and_then(|f| f.victims.get(i).copied().flatten())
            .expect("an unreachable victim is still in the building");
        let start = grid.index(grid.world_to_cell(pos).unwrap());
        if !inflated.admissible[start] {
            continue;
        }
        let mut seen = vec![false; grid.len()];
        seen[start] = true;
        let mut queue = std::collections::VecDeque::from([start]);
        while let Some(x) = queue.pop_front() {
            if exits.contains(&x) {
                wrong.push(v.name.clone());
                break;
            }
            for y in grid.neighbors4(x) {
                if inflated.admissible[y] && !seen[y] {
                    seen[y] = true;
                    queue.push_back(y);
                }
            }
        }
    }
    wrong
}

/// The scenario TOML of one random case of `tasks_stress` on `map`, or `None` when the floor takes no layout.
pub fn stress_case_toml(
    map: &std::path::Path,
    rng: &mut rand_chacha::ChaCha8Rng,
    robots: usize,
    seed: u64,
) -> Option<String> {
    use rand::RngExt as _;
    let victims = rng.random_range(robots..=robots + 8);
    let toml = rescue_sim::generate::auto::auto_scenario_toml(
        map,
        &map.display().to_string(),
        &rescue_sim::generate::auto::AutoLayout {
            robots,
            victims: Some(victims),
            exits: 1 + (seed as usize % 2),
            ..Default::default()
        },
    )
    .ok()?;
    let cap = rng.random_range(1..=3usize);
    let mut toml = toml.replace("[[robots]]\n", &format!("[[robots]]\ncapacity = {cap}\n"));
    if rng.random_bool(0.4) {
        toml = toml.replace("assignment = \"optimal\"", "assignment = \"greedy\"");
    }
    if rng.random_bool(0.3) {
        toml = toml.replace("[tasks]\n", "[tasks]\nobjective = \"sum_of_times\"\n");
    }
    if rng.random_bool(0.2) {
        toml = toml.replace("model = \"shortest\"", "model = \"paper\"");
    }
    let noise = ["gaussian", "slip", "none"][rng.random_range(0..3)];
    toml = toml.replace("[sim]\n", &format!("[sim]\nnoise = \"{noise}\"\n"));
    // Time enough for one robot to do everything alone.
    Some(
        toml.lines()
            .map(|l| {
                if l.starts_with("time_limit = ") {
                    "time_limit = 5000".to_string()
                } else {
                    l.to_string()
                }
            })
            .collect::<Vec<_>>()
            .join("\n")
            + "\n",
    )
}

/// The binary under test, its progress log off.
pub fn bin() -> std::process::Command {
    let mut c = std::process::Command::new(env!("CARGO_BIN_EXE_rescue-sim"));
    c.env("RESCUE_SIM_LOG_EVERY", "0");
    c
}

/// Runs the binary with `args` in `dir`.
pub fn run(args: &[&str], dir: &std::path::Path) -> std::process::Output {
    bin()
        .args(args)
        .current_dir(dir)
        .output()
        .expect("the binary runs")
}

/// Bytes of a program's output as text.
pub fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

/// A mission that succeeded with no deadlock and no contact, else a panic naming it.
pub fn assert_clean(r: &rescue_sim::sim::MissionReport) {
    let walls: u32 = r.robots.iter().map(|x| x.wall_contacts).sum();
    assert!(
        r.success && !r.deadlock && r.robot_contacts == 0 && walls == 0,
        "{} seed {}: success {}, deadlock {}, robot contacts {}, wall contacts {walls}, failure {:?}",
        r.scenario,
        r.seed,
        r.success,
        r.deadlock,
        r.robot_contacts,
        r.failure
    );
}

/// The robots of `scn` at their starts on their first trips (`tasks::initial_trips`), as a
/// mission plans them first.
pub fn first_states(
    scn: &rescue_sim::scenario::Scenario,
    plans: &rescue_sim::plans::Plans,
) -> Vec<rescue_sim::sim::PlanState> {
    let trips = rescue_sim::tasks::initial_trips(scn, plans);
    scn.robots
        .iter()
        .zip(&trips)
        .map(|(r, t)| {
            let t = t.as_ref().expect("every robot has a trip here");
            rescue_sim::sim::PlanState {
                position: Some(r.start),
                trip: t.victims.clone(),
                exit: t.exit,
                target: None,
            }
        })
        .collect()
}
