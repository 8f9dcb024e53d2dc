//! `rescue_sim._core`: the native half of the `rescue_sim` Python package.
//!
//! Scenarios are validated once, as the command line validates them (`--set` overrides by
//! TOML path, Python values converted, not parsed as text); plans come back as numpy arrays;
//! a mission's report and a batch's records come back as the dicts of `run --json` and the
//! lines of `batch --records` (the same serializer writes them). Long calls release the GIL
//! and poll the interpreter's signals, so that Ctrl-C raises `KeyboardInterrupt`; the library
//! installs no signal handler of its own.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

mod env;

use pyo3::exceptions::{PyOSError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyBytes, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};

use rescue_sim::plans::Plans;
use rescue_sim::scenario::{Scenario, ScenarioError};
use rescue_sim::sim::{Mission, MissionOptions};
use rescue_sim::study::records::RecordWriter;
use rescue_sim::study::{
    prepare_variants, run_missions, shard_runs, Format, Meta, Override, Record, ScenarioInput,
    Shard, StudyError,
};
use rescue_sim::viz::rerun_recorder::RerunRecorder;
use rescue_sim::viz::{NoopRecorder, Recorder};

/// How often a long call looks at the interpreter's signals.
const POLL: Duration = Duration::from_millis(20);

/// A library error as the Python exception users expect: `OSError` for files, `ValueError`
/// for bad input; the message is the command line's (file, line, key, problem).
fn py_err(e: impl Into<StudyError>) -> PyErr {
    let e: StudyError = e.into();
    use rescue_sim::map::MapError;
    let io = matches!(
        &e,
        StudyError::Io { .. }
            | StudyError::Scenario(ScenarioError::Io { .. })
            | StudyError::Scenario(ScenarioError::Map(MapError::Io { .. }))
            | StudyError::Scenario(ScenarioError::MapFile {
                source: MapError::Io { .. },
                ..
            })
            | StudyError::PlansFile(rescue_sim::plans::PlansFileError::Io { .. })
    );
    let msg = e.to_string();
    if io {
        PyOSError::new_err(msg)
    } else {
        PyValueError::new_err(msg)
    }
}

/// Runs `f` on a thread of its own with the GIL released, polling the interpreter's signals
/// meanwhile: on a signal's exception (Ctrl-C: `KeyboardInterrupt`) `cancel` is set, `f` is
/// waited for (it stops at its next check of `cancel`), and the exception is raised.
fn interruptible<T: Send>(
    py: Python<'_>,
    cancel: &AtomicBool,
    f: impl FnOnce() -> T + Send,
) -> PyResult<T> {
    std::thread::scope(|s| {
        let h = s.spawn(f);
        let mut raised = None;
        while !h.is_finished() {
            py.detach(|| std::thread::sleep(POLL));
            if raised.is_none() {
                if let Err(e) = py.check_signals() {
                    cancel.store(true, Ordering::SeqCst);
                    raised = Some(e);
                }
            }
        }
        let out = h.join().expect("the worker thread does not panic");
        match raised {
            Some(e) => Err(e),
            None => Ok(out),
        }
    })
}

/// Deepest nesting of lists and dicts a scenario value may have (a list that holds itself
/// would otherwise recurse until the stack overflows).
const MAX_DEPTH: usize = 16;

/// A Python value as a TOML value (bools before ints: Python's bool is an int; numpy's
/// `bool_` is a bool too).
fn toml_of(v: &Bound<'_, PyAny>, key: &str) -> PyResult<toml::Value> {
    toml_at(v, key, 0)
}

fn toml_at(v: &Bound<'_, PyAny>, key: &str, depth: usize) -> PyResult<toml::Value> {
    if depth > MAX_DEPTH {
        return Err(PyValueError::new_err(format!(
            "{key}: nested deeper than {MAX_DEPTH} lists or dicts"
        )));
    }
    if v.is_instance_of::<PyBool>()
        || matches!(v.get_type().name()?.to_string().as_str(), "bool" | "bool_")
    {
        return Ok(toml::Value::Boolean(v.is_truthy()?));
    }
    if v.is_instance_of::<PyInt>() {
        let i: i64 = v.extract().map_err(|_| {
            PyValueError::new_err(format!("{key}: {v} does not fit a 64-bit integer"))
        })?;
        return Ok(toml::Value::Integer(i));
    }
    if v.is_instance_of::<PyFloat>() {
        return Ok(toml::Value::Float(v.extract()?));
    }
    if v.is_instance_of::<PyString>() {
        return Ok(toml::Value::String(v.extract()?));
    }
    if v.is_instance_of::<PyList>() || v.is_instance_of::<PyTuple>() {
        let items = v
            .try_iter()?
            .map(|x| toml_at(&x?, key, depth + 1))
            .collect::<PyResult<Vec<_>>>()?;
        return Ok(toml::Value::Array(items));
    }
    if let Ok(d) = v.cast::<PyDict>() {
        let mut t = toml::map::Map::new();
        for (k, x) in d.iter() {
            let k: String = k.extract()?;
            let inner = toml_at(&x, &format!("{key}.{k}"), depth + 1)?;
            t.insert(k, inner);
        }
        return Ok(toml::Value::Table(t));
    }
    // numpy scalars and other numbers.
    if let Ok(f) = v.call_method0("__float__").and_then(|f| f.extract::<f64>()) {
        if let Ok(i) = v.call_method0("__index__").and_then(|i| i.extract::<i64>()) {
            return Ok(toml::Value::Integer(i));
        }
        return Ok(toml::Value::Float(f));
    }
    Err(PyValueError::new_err(format!(
        "{key}: cannot use a {} as a scenario value (bool, int, float, str, list or dict)",
        v.get_type().name()?
    )))
}

/// A validated scenario and where it came from (so that `with_set` validates its variant).
#[pyclass(module = "rescue_sim._core", name = "Scenario", frozen)]
pub struct PyScenario {
    input: Arc<ScenarioInput>,
    sets: Vec<Override>,
    pub(crate) scn: Arc<Scenario>,
}

impl PyScenario {
    fn from_input(input: ScenarioInput, sets: Vec<Override>) -> PyResult<Self> {
        let scn = input.scenario(&sets, None).map_err(py_err)?;
        Ok(Self {
            input: Arc::new(input),
            sets,
            scn: Arc::new(scn),
        })
    }
}

#[pymethods]
impl PyScenario {
    /// A scenario file (TOML).
    #[staticmethod]
    fn load(path: PathBuf) -> PyResult<Self> {
        Self::from_input(
            ScenarioInput::load(Some(&path)).map_err(py_err)?,
            Vec::new(),
        )
    }

    /// The paper's scenario (embedded).
    #[staticmethod]
    fn paper() -> PyResult<Self> {
        Self::from_input(ScenarioInput::Paper, Vec::new())
    }

    /// A scenario from its TOML text; a relative `map.file` is read from `base_dir` (default:
    /// the current folder).
    #[staticmethod]
    #[pyo3(signature = (text, base_dir=None))]
    fn from_toml(text: String, base_dir: Option<PathBuf>) -> PyResult<Self> {
        let dir = match base_dir {
            Some(d) => d,
            None => std::env::current_dir().map_err(|e| PyOSError::new_err(e.to_string()))?,
        };
        let input = ScenarioInput::File {
            path: dir.join("scenario.toml"),
            text,
        };
        Self::from_input(input, Vec::new())
    }

    /// A new scenario with `{key: value}` overrides by TOML path (as `--set key=value`),
    /// validated once with the ones already applied.
    fn with_set(&self, sets: &Bound<'_, PyDict>) -> PyResult<Self> {
        let mut all = self.sets.clone();
        for (k, v) in sets.iter() {
            let key: String = k.extract()?;
            let value = toml_of(&v, &key)?;
            all.push(Override::new(&key, value).map_err(py_err)?);
        }
        Ok(Self {
            input: self.input.clone(),
            scn: Arc::new(self.input.scenario(&all, None).map_err(py_err)?),
            sets: all,
        })
    }

    /// The scenario's name.
    #[getter]
    fn name(&self) -> String {
        self.scn.name.clone()
    }

    /// The robots' names.
    #[getter]
    fn robots(&self) -> Vec<String> {
        self.scn.robots.iter().map(|r| r.name.clone()).collect()
    }

    /// The victims' names (those known at the start).
    #[getter]
    fn victims(&self) -> Vec<String> {
        self.scn.victims.iter().map(|v| v.name.clone()).collect()
    }

    /// The exits' names.
    #[getter]
    fn exits(&self) -> Vec<String> {
        self.scn.exits.iter().map(|v| v.name.clone()).collect()
    }

    /// The scenario's TOML with the overrides applied.
    #[getter]
    fn toml(&self) -> PyResult<String> {
        self.input.variant_text(&self.sets).map_err(py_err)
    }

    /// Solves the MDP of every goal (the GIL released).
    fn solve(&self, py: Python<'_>) -> PyResult<PyPlans> {
        let scn = self.scn.clone();
        let cancel = AtomicBool::new(false);
        let plans = interruptible(py, &cancel, || Plans::solve(&scn))?.map_err(py_err)?;
        Ok(PyPlans {
            scn: self.scn.clone(),
            plans: Arc::new(plans),
        })
    }

    /// Runs one mission: the report as a dict with the keys of `run --json`. `record`: an
    /// `.rrd` file to save the recording to; `plans`: plans solved before (else solved now).
    #[pyo3(signature = (seed=1, record=None, plans=None))]
    fn run<'py>(
        &self,
        py: Python<'py>,
        seed: u64,
        record: Option<PathBuf>,
        plans: Option<&PyPlans>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let plans = match plans {
            Some(p) => p.checked(&self.scn)?,
            None => self.solve(py)?.plans,
        };
        let stream = match &record {
            Some(path) => Some(
                rerun::RecordingStreamBuilder::new("rescue-sim")
                    .save(path)
                    .map_err(|e| PyOSError::new_err(format!("{}: {e}", path.display())))?,
            ),
            None => None,
        };
        let cancel = Arc::new(AtomicBool::new(false));
        let scn = self.scn.clone();
        let c = cancel.clone();
        let report = interruptible(py, &cancel, move || {
            let opts = MissionOptions {
                seed: Some(seed),
                cancel: Some(c),
                ..Default::default()
            };
            match stream {
                Some(s) => {
                    let mut rec = RerunRecorder::new(s);
                    let r = Mission::new(&scn, &plans, opts).run(&mut rec as &mut dyn Recorder);
                    let flushed = rec.stream().flush_blocking();
                    (r, flushed.err().map(|e| e.to_string()))
                }
                None => (
                    Mission::new(&scn, &plans, opts).run(&mut NoopRecorder),
                    None,
                ),
            }
        })?;
        if let (Some(e), Some(p)) = (report.1, &record) {
            return Err(PyOSError::new_err(format!("{}: {e}", p.display())));
        }
        let json = serde_json::to_string(&report.0).expect("a report serializes");
        py.import("json")?.call_method1("loads", (json,))
    }

    /// Runs `seeds` missions from `first_seed` on all cores (or `jobs` threads), the GIL
    /// released: a list of dicts equal to the lines `batch --records` writes, sorted by seed.
    #[pyo3(signature = (seeds=100, first_seed=1, jobs=None, no_wall_time=false))]
    fn batch<'py>(
        &self,
        py: Python<'py>,
        seeds: u64,
        first_seed: u64,
        jobs: Option<usize>,
        no_wall_time: bool,
    ) -> PyResult<Bound<'py, PyList>> {
        if seeds == 0 {
            return Err(PyValueError::new_err("seeds must be at least 1"));
        }
        if first_seed.checked_add(seeds - 1).is_none() {
            return Err(PyValueError::new_err(format!(
                "first_seed {first_seed}, seeds {seeds}: the last seed would pass {}",
                u64::MAX
            )));
        }
        if jobs.is_some_and(|j| !(1..=1024).contains(&j)) {
            return Err(PyValueError::new_err("jobs must be in 1..=1024"));
        }
        let meta = Meta::batch(&self.scn.name, &self.sets, seeds, first_seed, Shard::ALL);
        meta.check_counts().map_err(PyValueError::new_err)?;
        let cancel = Arc::new(AtomicBool::new(false));
        let (input, sets) = (self.input.clone(), self.sets.clone());
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(jobs.unwrap_or(0))
            .build()
            .map_err(|e| PyOSError::new_err(format!("cannot start the threads: {e}")))?;
        let c = cancel.clone();
        let lines = interruptible(py, &cancel, move || {
            batch_lines(&input, &sets, &meta, &pool, no_wall_time, &c)
        })?
        .map_err(py_err)?;
        let loads = py.import("json")?.getattr("loads")?;
        let list = PyList::empty(py);
        for (_, l) in lines {
            list.append(loads.call1((l,))?)?;
        }
        Ok(list)
    }

    fn __repr__(&self) -> String {
        format!(
            "Scenario('{}': {} robots, {} victims, {} exits, {}x{} cells)",
            self.scn.name,
            self.scn.robots.len(),
            self.scn.victims.len(),
            self.scn.exits.len(),
            self.scn.grid.width(),
            self.scn.grid.height()
        )
    }
}

/// The records of a batch, as `batch --records` writes them, with their seeds, sorted.
fn batch_lines(
    input: &ScenarioInput,
    sets: &[Override],
    meta: &Meta,
    pool: &rayon::ThreadPool,
    no_wall_time: bool,
    cancel: &Arc<AtomicBool>,
) -> Result<Vec<(u64, String)>, StudyError> {
    let solve = |scn: &Scenario| -> Result<Plans, StudyError> { Ok(Plans::solve(scn)?) };
    let points = pool.install(|| {
        prepare_variants(
            input,
            &[],
            std::slice::from_ref(&sets.to_vec()),
            &[true],
            None,
            &solve,
        )
    })?;
    let encoder = RecordWriter::new(
        Box::new(std::io::sink()),
        Format::Jsonl,
        meta,
        "memory".into(),
    )?;
    let runs = shard_runs(meta, Shard::ALL);
    let lines: Mutex<Vec<(u64, String)>> = Mutex::new(Vec::with_capacity(runs.len()));
    pool.install(|| {
        run_missions(
            &points.variants,
            &runs,
            no_wall_time,
            Some(cancel),
            &|p, r| {
                let seed = r.seed;
                let rec = Record::new(p, meta.points[p].clone(), r);
                lines
                    .lock()
                    .expect("lines lock")
                    .push((seed, encoder.encode(&rec)));
            },
        )
    });
    let mut lines = lines.into_inner().expect("lines lock");
    lines.sort_by_key(|(s, _)| *s);
    Ok(lines)
}

/// The solved plans of a scenario's goals.
#[pyclass(module = "rescue_sim._core", name = "Plans", frozen)]
pub struct PyPlans {
    scn: Arc<Scenario>,
    plans: Arc<Plans>,
}

impl PyPlans {
    /// The plans, refused for a scenario they were not solved for.
    pub(crate) fn checked(&self, scn: &Arc<Scenario>) -> PyResult<Arc<Plans>> {
        use rescue_sim::scenario::GoalSpec;
        let same_goals = |a: &[GoalSpec], b: &[GoalSpec]| {
            a.len() == b.len()
                && a.iter()
                    .zip(b)
                    .all(|(x, y)| x.name == y.name && x.position == y.position)
        };
        let mine = &self.scn;
        if !Arc::ptr_eq(mine, scn)
            && (mine.grid != scn.grid
                || mine.planner != scn.planner
                || mine.unknown_is_free != scn.unknown_is_free
                || mine.inflated.radius != scn.inflated.radius
                || mine.inflated.margin != scn.inflated.margin
                || !same_goals(&mine.victims, &scn.victims)
                || !same_goals(&mine.exits, &scn.exits))
        {
            return Err(PyValueError::new_err(
                "these plans were solved for another map, planner settings or goals",
            ));
        }
        Ok(self.plans.clone())
    }

    fn goal(&self, goal: &str) -> PyResult<&rescue_sim::plans::GoalPlan> {
        self.plans
            .victims
            .iter()
            .chain(&self.plans.exits)
            .find(|p| p.name == goal)
            .map(|p| p.as_ref())
            .ok_or_else(|| {
                PyValueError::new_err(format!(
                    "no goal '{goal}' (goals: {})",
                    self.goals().join(", ")
                ))
            })
    }

    /// `rows` of `w` values, bottom row first, as a numpy array of shape (h, w), top row
    /// first (as the map file shows it).
    fn array<'py, T: Copy>(
        py: Python<'py>,
        cells: &[T],
        w: usize,
        h: usize,
        dtype: &str,
        to_bytes: impl Fn(T) -> Vec<u8>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let mut bytes = Vec::with_capacity(cells.len() * 8);
        for row in (0..h).rev() {
            for c in &cells[row * w..(row + 1) * w] {
                bytes.extend(to_bytes(*c));
            }
        }
        let np = py.import("numpy")?;
        let a = np.call_method1("frombuffer", (PyBytes::new(py, &bytes), dtype))?;
        a.call_method1("reshape", ((h, w),))?.call_method0("copy")
    }
}

#[pymethods]
impl PyPlans {
    /// The goals' names: victims, then exits.
    fn goals(&self) -> Vec<String> {
        self.plans
            .victims
            .iter()
            .chain(&self.plans.exits)
            .map(|p| p.name.clone())
            .collect()
    }

    /// The value function of `goal`: numpy float64, shape (H, W), row 0 the top row, NaN at
    /// blocked cells.
    fn values<'py>(&self, py: Python<'py>, goal: &str) -> PyResult<Bound<'py, PyAny>> {
        let p = self.goal(goal)?;
        let (w, h) = (p.mdp.width(), p.mdp.height());
        let v: Vec<f64> = (0..w * h)
            .map(|i| {
                if p.mdp.is_blocked(i) {
                    f64::NAN
                } else {
                    p.solution.values[i]
                }
            })
            .collect();
        Self::array(py, &v, w, h, "<f8", |x| x.to_le_bytes().to_vec())
    }

    /// The policy of `goal`: numpy int8, shape (H, W), row 0 the top row; the action codes
    /// 0 up (+y), 1 down, 2 left (-x), 3 right, 4-7 the diagonals; -1 where there is none.
    fn policy<'py>(&self, py: Python<'py>, goal: &str) -> PyResult<Bound<'py, PyAny>> {
        let p = self.goal(goal)?;
        let (w, h) = (p.mdp.width(), p.mdp.height());
        let a: Vec<i8> = p
            .policy
            .raw()
            .iter()
            .map(|&x| if x == u8::MAX { -1 } else { x as i8 })
            .collect();
        Self::array(py, &a, w, h, "i1", |x| vec![x as u8])
    }

    /// World position (metres) of the lower-left corner of the grid.
    #[getter]
    fn origin(&self) -> (f64, f64) {
        let [x, y] = self.scn.grid.origin();
        (x, y)
    }

    /// Metres per cell.
    #[getter]
    fn resolution(&self) -> f64 {
        self.scn.grid.resolution()
    }

    /// (H, W): rows and columns.
    #[getter]
    fn shape(&self) -> (usize, usize) {
        (self.scn.grid.height(), self.scn.grid.width())
    }

    /// Saves the plans (`plan --save-plans`' format).
    fn save(&self, path: PathBuf) -> PyResult<()> {
        self.plans.save(&self.scn, &path).map_err(py_err)
    }

    /// Plans saved for `scn` (refused when saved for another map or planner settings).
    #[staticmethod]
    fn load(path: PathBuf, scn: &PyScenario) -> PyResult<Self> {
        let plans = Plans::load(&scn.scn, Path::new(&path)).map_err(py_err)?;
        Ok(Self {
            scn: scn.scn.clone(),
            plans: Arc::new(plans),
        })
    }

    fn __repr__(&self) -> String {
        format!("Plans({} goals of '{}')", self.goals().len(), self.scn.name)
    }
}

/// The native module.
#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyScenario>()?;
    m.add_class::<PyPlans>()?;
    m.add_class::<env::PyMission>()?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
