//! Per-run records: one line per mission (JSON Lines or CSV), after a header line that says
//! which study, points, seeds and shard they belong to.

use std::io::Write;
use std::path::Path;

use serde::{Deserialize, Serialize};

use super::StudyError;
use crate::sim::{MissionReport, RobotReport};

/// Version of the records format (the header's `rescue_sim_records`).
pub const RECORDS_VERSION: u32 = 1;

/// The most runs (points x seeds) a study may have: 2^32, years of missions on any cluster.
pub const MAX_RUNS: u64 = 1 << 32;

/// The most points a study may have: 2^20 (each is validated, its plans solved once).
pub const MAX_POINTS: u64 = 1 << 20;

/// The format of a records file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Format {
    /// One JSON object a line.
    Jsonl,
    /// Comma-separated values with a header row.
    Csv,
}

impl Format {
    /// Its name, also the records file's extension: `jsonl` or `csv`.
    pub fn name(self) -> &'static str {
        match self {
            Format::Jsonl => "jsonl",
            Format::Csv => "csv",
        }
    }
}

impl std::str::FromStr for Format {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "jsonl" => Ok(Format::Jsonl),
            "csv" => Ok(Format::Csv),
            _ => Err(format!("unknown format '{s}' (expected jsonl or csv)")),
        }
    }
}

/// `--shard I/N`: runs whose index k (over every (point, seed) pair, point-major) has
/// `k % N == I`, with I from 0.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    /// From 0.
    pub index: u64,
    /// Number of shards.
    pub count: u64,
}

impl Shard {
    /// The whole study.
    pub const ALL: Shard = Shard { index: 0, count: 1 };

    /// Does run `k` belong to this shard?
    pub fn holds(&self, k: u64) -> bool {
        k % self.count == self.index
    }
}

impl std::str::FromStr for Shard {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let bad = || format!("expected I/N with 0 <= I < N (e.g. 0/4), got '{s}'");
        let (i, n) = s.split_once('/').ok_or_else(bad)?;
        let index: u64 = i.trim().parse().map_err(|_| bad())?;
        let count: u64 = n.trim().parse().map_err(|_| bad())?;
        if count == 0 || index >= count {
            return Err(bad());
        }
        Ok(Shard { index, count })
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

/// One swept parameter of a point: its TOML path and value as text.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Param {
    /// TOML path, e.g. `sim.heading_sigma_deg`.
    pub key: String,
    /// Its value (strings bare, everything else as TOML).
    pub value: String,
}

/// A plot of a study: a metric against `x`, one line per value of `series`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlotSpec {
    /// File stem of the PNGs.
    pub name: String,
    /// The swept key on the x axis (numeric values).
    pub x: String,
    /// The key whose values make the lines (`None`: every other varying key).
    pub series: Option<String>,
    /// Only points with these values.
    #[serde(default)]
    pub filter: Vec<Param>,
}

/// The header line of a records file: everything a merge needs to know what is whole.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Meta {
    /// Format version.
    pub rescue_sim_records: u32,
    /// `"batch"` or `"sweep"`.
    pub kind: String,
    /// Study (or scenario) name.
    pub study: String,
    /// Every point of the study, each its parameters (a batch: one point, no parameters).
    pub points: Vec<Vec<Param>>,
    /// Seeds per point.
    pub seeds: u64,
    /// First seed.
    pub first_seed: u64,
    /// Which shard this file holds.
    pub shard: Shard,
    /// Plots of the study.
    #[serde(default)]
    pub plots: Vec<PlotSpec>,
    /// Fingerprint of every point's scenario (text with its overrides, map cells) and of the
    /// plans file, if one was given (absent in files of older builds).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fingerprint: Option<String>,
}

impl Meta {
    /// The header of a batch (`batch --records`, and Python's `Scenario.batch`): one point,
    /// the overrides `sets` its parameters, `seeds` from `first_seed`.
    pub fn batch(
        name: &str,
        sets: &[super::Override],
        seeds: u64,
        first_seed: u64,
        shard: Shard,
    ) -> Self {
        Self {
            rescue_sim_records: RECORDS_VERSION,
            kind: "batch".into(),
            study: name.to_string(),
            points: vec![super::spec::params(sets)],
            seeds,
            first_seed,
            shard,
            plots: Vec::new(),
            fingerprint: None,
        }
    }

    /// Runs of the whole study.
    pub fn total(&self) -> u64 {
        self.points.len() as u64 * self.seeds
    }

    /// Index of the run of point `p` and seed `seed` over the whole study.
    pub fn run_index(&self, p: usize, seed: u64) -> u64 {
        p as u64 * self.seeds + (seed - self.first_seed)
    }

    /// Every parameter key of any point, in order of first appearance.
    pub fn param_keys(&self) -> Vec<String> {
        let mut keys: Vec<String> = Vec::new();
        for p in self.points.iter().flatten() {
            if !keys.contains(&p.key) {
                keys.push(p.key.clone());
            }
        }
        keys
    }

    /// The same study, whatever the shard.
    pub fn same_study(&self, o: &Meta) -> bool {
        self.mismatch(o, false).is_none()
    }

    /// The first header field in which `other` differs from `self` (the shard too, when
    /// `shard`): its name, its value in `self` and in `other`.
    pub fn mismatch(&self, other: &Meta, shard: bool) -> Option<(&'static str, String, String)> {
        let fp = |m: &Meta| m.fingerprint.clone().unwrap_or_else(|| "none".into());
        let fields: [(&'static str, String, String); 9] = [
            (
                "rescue_sim_records",
                self.rescue_sim_records.to_string(),
                other.rescue_sim_records.to_string(),
            ),
            ("kind", self.kind.clone(), other.kind.clone()),
            ("study", self.study.clone(), other.study.clone()),
            ("points", json(&self.points), json(&other.points)),
            ("seeds", self.seeds.to_string(), other.seeds.to_string()),
            (
                "first_seed",
                self.first_seed.to_string(),
                other.first_seed.to_string(),
            ),
            ("shard", self.shard.to_string(), other.shard.to_string()),
            ("plots", json(&self.plots), json(&other.plots)),
            ("scenario and plans fingerprint", fp(self), fp(other)),
        ];
        fields
            .into_iter()
            .filter(|(name, _, _)| shard || *name != "shard")
            .find(|(_, a, b)| a != b)
    }

    /// Counts that a study can hold: at least one point and seed, the last seed at most
    /// 2^64 - 1, at most [`MAX_RUNS`] runs, a shard `I/N` with `I < N`.
    pub fn check_counts(&self) -> Result<(), String> {
        if self.points.is_empty() || self.seeds == 0 {
            return Err(format!(
                "{} points x {} seeds: a study needs at least one of each",
                self.points.len(),
                self.seeds
            ));
        }
        if self.first_seed.checked_add(self.seeds - 1).is_none() {
            return Err(format!(
                "first_seed {} + seeds {}: the last seed would pass 2^64 - 1",
                self.first_seed, self.seeds
            ));
        }
        if self.points.len() as u64 > MAX_POINTS {
            return Err(format!(
                "{} points: more than {MAX_POINTS}",
                self.points.len()
            ));
        }
        let runs = (self.points.len() as u64).checked_mul(self.seeds);
        if runs.is_none_or(|n| n > MAX_RUNS) {
            return Err(format!(
                "{} points x {} seeds: more than {MAX_RUNS} runs",
                self.points.len(),
                self.seeds
            ));
        }
        if self.shard.count == 0 || self.shard.index >= self.shard.count {
            return Err(format!(
                "shard {}/{}: expected I/N with 0 <= I < N",
                self.shard.index, self.shard.count
            ));
        }
        Ok(())
    }
}

/// A header field as compact JSON, for messages.
fn json<T: Serialize>(v: &T) -> String {
    serde_json::to_string(v).expect("header fields serialise")
}

/// One mission's record: its point, the point's parameters, and every report field (with the
/// totals over robots that a table needs).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Record {
    /// Point index in the study.
    pub point: usize,
    /// The point's parameters.
    pub params: Vec<Param>,
    /// The mission report.
    #[serde(flatten)]
    pub report: MissionReport,
    /// Wall contacts over robots.
    pub wall_contacts: u32,
    /// Smallest wall clearance over robots, metres (JSON null: none measured).
    #[serde(deserialize_with = "crate::sim::f64_or_infinity")]
    pub min_wall_clearance_m: f64,
}

impl Record {
    /// The record of a report.
    pub fn new(point: usize, params: Vec<Param>, report: MissionReport) -> Self {
        Self {
            point,
            params,
            wall_contacts: report.wall_contacts(),
            min_wall_clearance_m: report
                .robots
                .iter()
                .map(|r| r.min_wall_clearance_m)
                .fold(f64::INFINITY, f64::min),
            report,
        }
    }

    /// A failed or touching run.
    pub fn is_failure(&self) -> bool {
        !self.report.success || self.wall_contacts > 0 || self.report.robot_contacts > 0
    }
}

/// The columns of a CSV records file after the parameters.
pub const CSV_COLUMNS: [&str; 12] = [
    "scenario",
    "seed",
    "success",
    "sim_time_s",
    "wall_time_s",
    "robot_contacts",
    "wall_contacts",
    "min_separation_m",
    "min_wall_clearance_m",
    "deadlock",
    "failure",
    "robots",
];

fn opt_f64(v: Option<f64>) -> String {
    v.map_or(String::new(), |x| x.to_string())
}

/// Writes records as they come: the header line first, then one line per record.
pub struct RecordWriter {
    out: Box<dyn Write + Send + Sync>,
    format: Format,
    params: Vec<String>,
    path: String,
}

impl RecordWriter {
    /// A writer to `path` (created or truncated), its header written and flushed.
    pub fn create(path: &Path, format: Format, meta: &Meta) -> Result<Self, StudyError> {
        let file = std::fs::File::create(path).map_err(|e| StudyError::Io {
            path: path.to_path_buf(),
            what: "cannot create the records file",
            source: e,
        })?;
        let mut w = Self::new(
            Box::new(std::io::BufWriter::new(file)),
            format,
            meta,
            path.display().to_string(),
        )?;
        w.flush()?;
        Ok(w)
    }

    /// A writer that appends records to `path`, which already holds the header of `meta`.
    pub fn append(path: &Path, format: Format, meta: &Meta) -> Result<Self, StudyError> {
        let file = std::fs::OpenOptions::new()
            .append(true)
            .open(path)
            .map_err(|e| StudyError::Io {
                path: path.to_path_buf(),
                what: "cannot open the records file to append",
                source: e,
            })?;
        Ok(Self {
            out: Box::new(std::io::BufWriter::new(file)),
            format,
            params: meta.param_keys(),
            path: path.display().to_string(),
        })
    }

    /// A writer to any stream.
    pub fn new(
        out: Box<dyn Write + Send + Sync>,
        format: Format,
        meta: &Meta,
        name: String,
    ) -> Result<Self, StudyError> {
        let params = meta.param_keys();
        let mut w = Self {
            out,
            format,
            params,
            path: name,
        };
        let head = serde_json::to_string(meta).expect("meta serialises");
        match format {
            Format::Jsonl => w.line(&head)?,
            Format::Csv => {
                w.line(&format!("# {head}"))?;
                let mut cols = vec!["point".to_string()];
                cols.extend(w.params.iter().cloned());
                cols.extend(CSV_COLUMNS.iter().map(|c| c.to_string()));
                let row = csv_row(&cols);
                w.line(&row)?;
            }
        }
        Ok(w)
    }

    fn line(&mut self, s: &str) -> Result<(), StudyError> {
        writeln!(self.out, "{s}").map_err(|e| StudyError::Io {
            path: self.path.clone().into(),
            what: "cannot write",
            source: e,
        })
    }

    /// The line of a record in this writer's format.
    pub fn encode(&self, r: &Record) -> String {
        match self.format {
            Format::Jsonl => serde_json::to_string(r).expect("records serialise"),
            Format::Csv => {
                let mut cols = vec![r.point.to_string()];
                for k in &self.params {
                    cols.push(
                        r.params
                            .iter()
                            .find(|p| &p.key == k)
                            .map_or(String::new(), |p| p.value.clone()),
                    );
                }
                let m = &r.report;
                cols.extend([
                    m.scenario.clone(),
                    m.seed.to_string(),
                    m.success.to_string(),
                    m.sim_time_s.to_string(),
                    m.wall_time_s.to_string(),
                    m.robot_contacts.to_string(),
                    r.wall_contacts.to_string(),
                    opt_f64(m.min_separation_m),
                    r.min_wall_clearance_m.to_string(),
                    m.deadlock.to_string(),
                    m.failure.clone().unwrap_or_default(),
                    serde_json::to_string(&m.robots).expect("robots serialise"),
                ]);
                csv_row(&cols)
            }
        }
    }

    /// Writes an encoded line and flushes it (so a killed shard keeps what it finished).
    pub fn write_line(&mut self, line: &str) -> Result<(), StudyError> {
        self.line(line)?;
        self.flush()
    }

    /// Flushes the stream.
    pub fn flush(&mut self) -> Result<(), StudyError> {
        self.out.flush().map_err(|e| StudyError::Io {
            path: self.path.clone().into(),
            what: "cannot write",
            source: e,
        })
    }
}

fn csv_row(cols: &[String]) -> String {
    let mut w = csv::WriterBuilder::new()
        .terminator(csv::Terminator::Any(b'\n'))
        .from_writer(Vec::new());
    w.write_record(cols).expect("csv in memory");
    let mut s = String::from_utf8(w.into_inner().expect("csv in memory")).expect("utf-8");
    if s.ends_with('\n') {
        s.pop();
    }
    s
}

/// A records file read back: its header, its records and each record's line as written.
#[derive(Debug, Clone)]
pub struct RecordsFile {
    /// The file's name.
    pub name: String,
    /// Its header.
    pub meta: Meta,
    /// Its format.
    pub format: Format,
    /// Records with their line number and text.
    pub records: Vec<(usize, String, Record)>,
}

/// Parses a records file (JSON Lines or CSV, told apart by the header line).
pub fn parse(name: &str, text: &str) -> Result<RecordsFile, StudyError> {
    let err = |line: usize, message: String| StudyError::Records {
        file: name.to_string(),
        line,
        message,
    };
    let mut lines = text.lines().enumerate();
    let (_, head) = lines
        .next()
        .ok_or_else(|| err(0, "empty: no header line".into()))?;
    let (format, head_json) = match head.strip_prefix("# ") {
        Some(h) => (Format::Csv, h),
        None => (Format::Jsonl, head),
    };
    let meta: Meta = serde_json::from_str(head_json)
        .map_err(|e| err(1, format!("not a records header: {e}")))?;
    if meta.rescue_sim_records != RECORDS_VERSION {
        return Err(err(
            1,
            format!(
                "records format {} (this build reads {RECORDS_VERSION})",
                meta.rescue_sim_records
            ),
        ));
    }
    meta.check_counts()
        .map_err(|m| err(1, format!("header: {m}")))?;
    let mut records = Vec::new();
    match format {
        Format::Jsonl => {
            for (i, line) in lines {
                if line.trim().is_empty() {
                    continue;
                }
                let r: Record =
                    serde_json::from_str(line).map_err(|e| err(i + 1, e.to_string()))?;
                records.push((i + 1, line.to_string(), r));
            }
        }
        Format::Csv => {
            let rest: Vec<(usize, &str)> = lines.collect();
            let Some((hi, header)) = rest.first().copied() else {
                return Err(err(2, "no column header".into()));
            };
            let cols = parse_csv_line(header).map_err(|m| err(hi + 1, m))?;
            let nparams = cols.len().checked_sub(1 + CSV_COLUMNS.len());
            let ok = nparams.is_some_and(|n| {
                cols[0] == "point" && cols[1 + n..].iter().zip(CSV_COLUMNS).all(|(a, b)| a == b)
            });
            if !ok {
                return Err(err(
                    hi + 1,
                    format!(
                        "columns must be point, the parameters, then {}",
                        CSV_COLUMNS.join(", ")
                    ),
                ));
            }
            let n = nparams.unwrap_or(0);
            for &(i, line) in &rest[1..] {
                if line.trim().is_empty() {
                    continue;
                }
                let f = parse_csv_line(line).map_err(|m| err(i + 1, m))?;
                if f.len() != cols.len() {
                    return Err(err(
                        i + 1,
                        format!("{} fields, the header has {}", f.len(), cols.len()),
                    ));
                }
                let r = csv_record(&cols[1..1 + n], &f, n).map_err(|m| err(i + 1, m))?;
                records.push((i + 1, line.to_string(), r));
            }
        }
    }
    for (line, _, r) in &records {
        if r.point >= meta.points.len() {
            return Err(err(
                *line,
                format!("point {} (the study has {})", r.point, meta.points.len()),
            ));
        }
        let seed = r.report.seed;
        if seed < meta.first_seed || seed - meta.first_seed >= meta.seeds {
            return Err(err(
                *line,
                format!(
                    "seed {seed} outside the study's seeds {}..{}",
                    meta.first_seed,
                    meta.first_seed as u128 + meta.seeds as u128
                ),
            ));
        }
        if !meta.shard.holds(meta.run_index(r.point, seed)) {
            return Err(err(
                *line,
                format!(
                    "point {} seed {seed} does not belong to shard {}",
                    r.point, meta.shard
                ),
            ));
        }
    }
    Ok(RecordsFile {
        name: name.to_string(),
        meta,
        format,
        records,
    })
}

/// Reads and parses a records file.
pub fn read(path: &Path) -> Result<RecordsFile, StudyError> {
    let text = std::fs::read_to_string(path).map_err(|e| StudyError::Io {
        path: path.to_path_buf(),
        what: "cannot read",
        source: e,
    })?;
    parse(&path.display().to_string(), &text)
}

fn parse_csv_line(line: &str) -> Result<Vec<String>, String> {
    let mut r = csv::ReaderBuilder::new()
        .has_headers(false)
        .from_reader(line.as_bytes());
    match r.records().next() {
        Some(Ok(rec)) => Ok(rec.iter().map(str::to_string).collect()),
        Some(Err(e)) => Err(e.to_string()),
        None => Ok(Vec::new()),
    }
}

fn csv_record(param_cols: &[String], f: &[String], n: usize) -> Result<Record, String> {
    fn num<T: std::str::FromStr>(col: &str, s: &str) -> Result<T, String> {
        s.parse()
            .map_err(|_| format!("{col}: '{s}' is not a valid value"))
    }
    let c = |k: usize| f[1 + n + k].as_str();
    let robots: Vec<RobotReport> =
        serde_json::from_str(c(11)).map_err(|e| format!("robots: {e}"))?;
    let report = MissionReport {
        // CSV keeps the fixed columns only (JSONL keeps every field).
        victims: Vec::new(),
        makespan_s: None,
        sum_of_times_s: 0.0,
        events: Vec::new(),
        scenario: c(0).to_string(),
        seed: num("seed", c(1))?,
        success: num("success", c(2))?,
        sim_time_s: num("sim_time_s", c(3))?,
        wall_time_s: num("wall_time_s", c(4))?,
        robot_contacts: num("robot_contacts", c(5))?,
        min_separation_m: if c(7).is_empty() {
            None
        } else {
            Some(num("min_separation_m", c(7))?)
        },
        deadlock: num("deadlock", c(9))?,
        failure: (!c(10).is_empty()).then(|| c(10).to_string()),
        robots,
        ..Default::default()
    };
    Ok(Record {
        point: num("point", &f[0])?,
        params: param_cols
            .iter()
            .zip(&f[1..1 + n])
            .filter(|(_, v)| !v.is_empty())
            .map(|(k, v)| Param {
                key: k.clone(),
                value: v.clone(),
            })
            .collect(),
        wall_contacts: num("wall_contacts", c(6))?,
        min_wall_clearance_m: num("min_wall_clearance_m", c(8))?,
        report,
    })
}
