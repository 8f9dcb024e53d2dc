//! `batch`, `sweep` and `merge`: many missions, their per-run records, shards, summaries and
//! plots (the logic is in `rescue_sim::study`; this is the command line around it).

use std::collections::HashSet;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use anyhow::{bail, Context};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};

use rescue_sim::plans::Plans;
use rescue_sim::scenario::Scenario;
use rescue_sim::sim::{BatchReport, MissionReport};
use rescue_sim::sim::{Mission, MissionOptions};
use rescue_sim::study::page::{self, RecordingLink};
use rescue_sim::study::records::{self, RecordWriter, RECORDS_VERSION};
use rescue_sim::study::summary::{self, PointSummary};
use rescue_sim::study::{
    plots, prepare_variants, resume, run_missions, shard_runs, spec, Fingerprint, Format, Meta,
    Override, Points, Record, ScenarioInput, Shard, Study, StudyError, Variant,
};
use rescue_sim::text::opt_seconds;

use super::{BatchArgs, BudgetArgs};

/// Options that `batch` and `sweep` share.
#[derive(Debug, Clone, Args)]
pub struct RunsArgs {
    /// Run only shard I of N (I from 0): the runs whose index over every (point, seed) pair,
    /// point-major, is I modulo N.
    #[arg(long, value_name = "I/N", value_parser = parse_shard)]
    pub shard: Option<Shard>,
    /// Format of the records file.
    #[arg(long, value_enum, default_value = "jsonl")]
    pub format: FormatArg,
    /// Load the plans from this file (`plan --save-plans`) instead of solving them; refused
    /// when they were solved for another map or planner settings.
    #[arg(long, value_name = "FILE")]
    pub plans: Option<PathBuf>,
    /// Write 0 for wall_time_s in the records, so that they are reproducible byte for byte.
    #[arg(long)]
    pub no_wall_time: bool,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum FormatArg {
    /// One JSON object a line.
    Jsonl,
    /// Comma-separated values.
    Csv,
}

impl From<FormatArg> for Format {
    fn from(f: FormatArg) -> Self {
        match f {
            FormatArg::Jsonl => Format::Jsonl,
            FormatArg::Csv => Format::Csv,
        }
    }
}

fn parse_shard(s: &str) -> Result<Shard, String> {
    s.parse()
}

/// Progress: indicatif bars on a terminal; elsewhere a log line on stderr every few seconds
/// (`RESCUE_SIM_LOG_EVERY` seconds, default 5).
struct Progress {
    bar: Option<ProgressBar>,
    label: String,
    total: u64,
    done: AtomicU64,
    failed: AtomicU64,
    start: Instant,
    last: Mutex<Instant>,
    every: Duration,
}

impl Progress {
    fn new(label: &str, total: u64) -> Self {
        let bar = std::io::stderr().is_terminal().then(|| {
            let pb = ProgressBar::new(total);
            pb.set_style(
                ProgressStyle::with_template(
                    "{bar:40} {pos}/{len} runs, {per_sec}, {msg} [{elapsed}<{eta}]",
                )
                .expect("template"),
            );
            pb.set_message("0 failed");
            pb
        });
        let every = std::env::var("RESCUE_SIM_LOG_EVERY")
            .ok()
            .and_then(|s| s.parse::<f64>().ok())
            .filter(|s| s.is_finite() && *s >= 0.0)
            .unwrap_or(5.0);
        Self {
            bar,
            label: label.to_string(),
            total,
            done: AtomicU64::new(0),
            failed: AtomicU64::new(0),
            start: Instant::now(),
            last: Mutex::new(Instant::now()),
            every: Duration::from_secs_f64(every),
        }
    }

    fn line(&self) -> String {
        let done = self.done.load(Ordering::Relaxed);
        let t = self.start.elapsed().as_secs_f64();
        format!(
            "{}: {done}/{} runs, {:.2} missions/s, {} failed or touched so far, {t:.0} s",
            self.label,
            self.total,
            if t > 0.0 { done as f64 / t } else { 0.0 },
            self.failed.load(Ordering::Relaxed)
        )
    }

    fn inc(&self, failed: bool) {
        self.done.fetch_add(1, Ordering::Relaxed);
        if failed {
            self.failed.fetch_add(1, Ordering::Relaxed);
        }
        match &self.bar {
            Some(pb) => {
                pb.inc(1);
                if failed {
                    pb.set_message(format!("{} failed", self.failed.load(Ordering::Relaxed)));
                }
            }
            None => {
                let mut last = self.last.lock().expect("progress lock");
                if last.elapsed() >= self.every {
                    *last = Instant::now();
                    eprintln!("{}", self.line());
                }
            }
        }
    }

    fn finish(&self, interrupted: bool) {
        match &self.bar {
            Some(pb) => pb.finish_and_clear(),
            None if interrupted => eprintln!("{} (interrupted)", self.line()),
            None => eprintln!("{} (done)", self.line()),
        }
    }
}

/// What `batch` and `sweep` run: points of a scenario over seeds, the shard's share of them.
struct Job<'a> {
    label: String,
    input: &'a ScenarioInput,
    base: &'a [Override],
    points: &'a [Vec<Override>],
    /// The header, its fingerprint still to come.
    meta: Meta,
    runs: &'a RunsArgs,
    records: Option<&'a Path>,
    resume: bool,
    jobs: Option<usize>,
    max_cells: Option<u64>,
}

/// What a study run leaves.
struct Outcome {
    /// The header written (with its fingerprint).
    meta: Meta,
    /// Every record of the file, those resumed and the new ones, as read back from their
    /// lines (so that a summary of them equals the summary of the same lines merged from
    /// shards or resumed).
    records: Vec<Record>,
    /// Runs of the shard.
    planned: usize,
    /// Runs the resumed file held.
    resumed: usize,
    /// Ctrl-C cut it short.
    interrupted: bool,
    /// The points' variants (those of the shard), for re-running a seed with a recording.
    variants: Vec<Option<Variant>>,
}

/// Runs the shard's missions of every point that the records (with `--resume`) do not hold
/// yet, writing each record as it finishes; stops starting runs once `cancel` is set.
fn run_study(job: &Job, cancel: &Arc<AtomicBool>) -> anyhow::Result<Outcome> {
    let runs = shard_runs(&job.meta, job.meta.shard);
    // One pool for planning and missions, so that --jobs caps both.
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(job.jobs.unwrap_or(0))
        .build()?;
    let points = pool.install(|| prepare(job, &runs))?;
    let meta = Meta {
        fingerprint: Some(fingerprint(points.fingerprint, job.runs.plans.as_deref())?),
        ..job.meta.clone()
    };
    let format: Format = job.runs.format.into();
    let opened = open_records(job.records, job.resume, format, &meta)?;
    let resumed = opened.lines.len();
    let todo: Vec<(usize, u64)> = runs
        .iter()
        .filter(|r| !opened.held.contains(r))
        .copied()
        .collect();
    let mut lines = opened.lines;
    let new =
        pool.install(|| execute(job, &meta, &points.variants, &todo, opened.writer, cancel))?;
    lines.extend(new);
    let records = read_back(format, &meta, job.records, &lines)?;
    Ok(Outcome {
        meta,
        records,
        planned: runs.len(),
        resumed,
        interrupted: super::interrupt::is_set(cancel),
        variants: points.variants,
    })
}

/// The variants of the points this shard runs, their plans loaded or solved.
fn prepare(job: &Job, runs: &[(usize, u64)]) -> Result<Points, StudyError> {
    let mut needed = vec![false; job.points.len()];
    for &(p, _) in runs {
        needed[p] = true;
    }
    let solve = plans_source(job.runs.plans.clone());
    prepare_variants(
        job.input,
        job.base,
        job.points,
        &needed,
        job.max_cells,
        &solve,
    )
}

/// Where a point's plans come from: the plans file (`--plans`), else solved.
fn plans_source(plans_file: Option<PathBuf>) -> impl Fn(&Scenario) -> Result<Plans, StudyError> {
    move |scn| match &plans_file {
        Some(p) => Ok(Plans::load(scn, p)?),
        None => Ok(Plans::solve(scn)?),
    }
}

/// The header's fingerprint: the points' scenarios and the plans file's bytes, if any.
fn fingerprint(mut f: Fingerprint, plans: Option<&Path>) -> anyhow::Result<String> {
    let bytes = plans
        .map(|p| std::fs::read(p).with_context(|| format!("{}: cannot read", p.display())))
        .transpose()?;
    f.plans_file(bytes.as_deref());
    Ok(f.hex())
}

/// A records file ready for new lines, with the lines and runs it already holds.
struct Opened {
    writer: Option<RecordWriter>,
    lines: Vec<String>,
    held: HashSet<(usize, u64)>,
}

/// A new records file, or with `--resume` the file continued (a new one when there is none).
fn open_records(
    path: Option<&Path>,
    resume: bool,
    format: Format,
    meta: &Meta,
) -> anyhow::Result<Opened> {
    let Some(path) = path else {
        return Ok(Opened {
            writer: None,
            lines: Vec::new(),
            held: HashSet::new(),
        });
    };
    let resumed = if resume {
        resume::resume(path, format, meta)?
    } else {
        None
    };
    let Some(r) = resumed else {
        if resume {
            eprintln!("{}: nothing to resume, starting it", path.display());
        }
        return Ok(Opened {
            writer: Some(RecordWriter::create(path, format, meta)?),
            lines: Vec::new(),
            held: HashSet::new(),
        });
    };
    if r.dropped > 0 {
        eprintln!(
            "{}: cut a partial last line ({} bytes)",
            path.display(),
            r.dropped
        );
    }
    eprintln!(
        "{}: resuming after the {} runs it holds",
        path.display(),
        r.file.records.len()
    );
    Ok(Opened {
        writer: Some(RecordWriter::append(path, format, meta)?),
        held: r.held(),
        lines: r.file.records.into_iter().map(|(_, l, _)| l).collect(),
    })
}

/// Runs `todo` on the current pool, writes each record as it finishes and returns the lines.
fn execute(
    job: &Job,
    meta: &Meta,
    variants: &[Option<Variant>],
    todo: &[(usize, u64)],
    writer: Option<RecordWriter>,
    cancel: &Arc<AtomicBool>,
) -> anyhow::Result<Vec<String>> {
    let format: Format = job.runs.format.into();
    let encoder = RecordWriter::new(Box::new(std::io::sink()), format, meta, "memory".into())?;
    let file = writer.map(Mutex::new);
    let lines: Mutex<Vec<String>> = Mutex::new(Vec::with_capacity(todo.len()));
    let write_error: Mutex<Option<StudyError>> = Mutex::new(None);
    let progress = Progress::new(&job.label, todo.len() as u64);
    run_missions(
        variants,
        todo,
        job.runs.no_wall_time,
        Some(cancel),
        &|p, r: MissionReport| {
            let rec = Record::new(p, meta.points[p].clone(), r);
            let line = encoder.encode(&rec);
            if let Some(f) = &file {
                if let Err(e) = f.lock().expect("records lock").write_line(&line) {
                    write_error.lock().expect("error lock").get_or_insert(e);
                }
            }
            progress.inc(rec.is_failure());
            lines.lock().expect("lines lock").push(line);
        },
    );
    progress.finish(super::interrupt::is_set(cancel));
    if let Some(e) = write_error.into_inner().expect("error lock") {
        return Err(e.into());
    }
    Ok(lines.into_inner().expect("lines lock"))
}

/// The records of `lines` as read back under the header of `meta`.
fn read_back(
    format: Format,
    meta: &Meta,
    path: Option<&Path>,
    lines: &[String],
) -> anyhow::Result<Vec<Record>> {
    let mut text = header_lines(format, meta);
    for l in lines {
        text.push_str(l);
        text.push('\n');
    }
    let name = path.map_or("records".into(), |p| p.display().to_string());
    let parsed = records::parse(&name, &text)?;
    Ok(parsed.records.into_iter().map(|(_, _, r)| r).collect())
}

/// Says that Ctrl-C cut the study short, what the records hold and how to continue.
fn interrupted_note(out: &Outcome, records: Option<&Path>) {
    eprintln!(
        "interrupted: {} of the {} runs are done{}",
        out.records.len(),
        out.planned,
        if out.resumed > 0 {
            format!(" ({} of them resumed)", out.resumed)
        } else {
            String::new()
        }
    );
    match records {
        Some(p) => eprintln!(
            "  {} holds complete runs only; run the same command with --resume to continue it",
            p.display()
        ),
        None => eprintln!(
            "  no records were kept: --records FILE keeps them, and --resume continues them"
        ),
    }
}

struct VecSink(Arc<Mutex<Vec<u8>>>);
impl std::io::Write for VecSink {
    fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
        self.0.lock().expect("sink").extend_from_slice(b);
        Ok(b.len())
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

/// The header line(s) a records file of `meta` starts with.
fn header_lines(format: Format, meta: &Meta) -> String {
    let buf = Arc::new(Mutex::new(Vec::new()));
    let w = RecordWriter::new(Box::new(VecSink(buf.clone())), format, meta, String::new())
        .expect("in memory");
    drop(w);
    let b = buf.lock().expect("sink").clone();
    String::from_utf8(b).expect("utf-8")
}

fn exit_code(sums: &[PointSummary]) -> ExitCode {
    if sums.iter().all(|s| s.batch.failures.is_empty()) {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    }
}

fn print_batch(b: &BatchReport, meta: &Meta, noise: &str) {
    println!(
        "rescue-sim batch: scenario '{}', seeds {}..={}{}, noise {noise}",
        b.scenario,
        meta.first_seed,
        meta.first_seed + (meta.seeds - 1),
        if meta.shard == Shard::ALL {
            String::new()
        } else {
            format!(" (shard {})", meta.shard)
        }
    );
    println!(
        "  runs {}, success rate {:.1} %, deadlocks {}",
        b.runs,
        100.0 * b.success_rate,
        b.deadlocks
    );
    println!(
        "  wall contacts {}, robot contacts {}",
        b.wall_contacts, b.robot_contacts
    );
    println!(
        "  mission time p50 {}, p95 {}, max {}",
        opt_seconds(b.mission_time_p50_s),
        opt_seconds(b.mission_time_p95_s),
        opt_seconds(b.mission_time_max_s)
    );
    println!(
        "  smallest wall clearance {:.2} m, smallest robot separation {}",
        b.min_wall_clearance_m,
        b.min_separation_m
            .map_or("-".into(), |s| format!("{s:.2} m"))
    );
    for f in b.failures.iter().take(20) {
        println!("  failure: seed {}: {}", f.seed, f.reason);
    }
}

/// The overrides of a batch: `--noise`, then every `--set`.
fn batch_sets(a: &BatchArgs) -> anyhow::Result<Vec<Override>> {
    let mut sets = Vec::new();
    if let Some(n) = a.noise {
        let name = match n {
            super::NoiseArg::Gaussian => "gaussian",
            super::NoiseArg::Slip => "slip",
            super::NoiseArg::None => "none",
        };
        sets.push(Override::new(
            "sim.noise",
            toml::Value::String(name.into()),
        )?);
    }
    sets.extend(a.set.parse()?);
    Ok(sets)
}

pub fn batch(a: BatchArgs) -> anyhow::Result<ExitCode> {
    if a.seeds == 0 {
        bail!("--seeds must be at least 1");
    }
    if a.first_seed.checked_add(a.seeds - 1).is_none() {
        bail!(
            "--first-seed {} --seeds {}: the last seed would pass {} (the largest seed)",
            a.first_seed,
            a.seeds,
            u64::MAX
        );
    }
    let sets = batch_sets(&a)?;
    let input = ScenarioInput::load(a.scenario.as_deref())?;
    let scn = input.scenario(&sets, a.budget.max_cells)?;
    let meta = Meta::batch(
        &scn.name,
        &sets,
        a.seeds,
        a.first_seed,
        a.runs.shard.unwrap_or(Shard::ALL),
    );
    meta.check_counts()
        .map_err(|m| anyhow::anyhow!("--seeds {}: {m}", a.seeds))?;
    let cancel = super::interrupt::flag("no new run starts, the runs under way stop");
    let start = Instant::now();
    let job = Job {
        label: "batch".into(),
        input: &input,
        base: &[],
        points: std::slice::from_ref(&sets),
        meta,
        runs: &a.runs,
        records: a.records.as_deref(),
        resume: a.resume,
        jobs: a.jobs,
        max_cells: a.budget.max_cells,
    };
    let out = run_study(&job, &cancel)?;
    let sums = summary::summarize(&out.meta, &out.records);
    let b = sums
        .first()
        .map(|s| s.batch.clone())
        .unwrap_or_else(|| BatchReport::from_reports(&scn.name, &[]));
    if a.json {
        println!("{}", serde_json::to_string_pretty(&b)?);
    } else {
        print_batch(&b, &out.meta, scn.sim.noise.name());
        println!("  wall time {:.1} s", start.elapsed().as_secs_f64());
        if let Some(p) = &a.records {
            println!("  records: {}", p.display());
        }
    }
    if out.interrupted {
        interrupted_note(&out, a.records.as_deref());
        return Ok(super::interrupt::exit_code());
    }
    Ok(exit_code(&sums))
}

/// `rescue-sim sweep`: the points of a study file, its seeds, records, tables and plots.
#[derive(Debug, Args)]
pub struct SweepArgs {
    /// The study file (TOML; see studies/README.md).
    pub study: PathBuf,
    /// Output folder: records, summary.md, summary.csv and the plots.
    #[arg(long, default_value = "out")]
    pub out: PathBuf,
    /// Parallel jobs, planning included (default: one per core).
    #[arg(long, value_parser = super::parse_jobs)]
    pub jobs: Option<usize>,
    /// Print the per-point summaries as JSON.
    #[arg(long)]
    pub json: bool,
    /// Continue the records in --out: skip the (point, seed) runs they hold, cut a partial
    /// last line, append the rest; refused (exit 2) when their header is not the one this
    /// sweep would write.
    #[arg(long)]
    pub resume: bool,
    #[command(flatten)]
    pub runs: RunsArgs,
    #[command(flatten)]
    pub recordings: RecordArgs,
    #[command(flatten)]
    pub budget: BudgetArgs,
}

/// The recordings of failing runs on the study's page.
#[derive(Debug, Clone, Args)]
pub struct RecordArgs {
    /// Re-run the first K failing or touching runs (by seed) of each point with a recording,
    /// into OUT/recordings/p{point}-s{seed}.rrd, linked from OUT/index.html (0: none).
    #[arg(long, value_name = "K", default_value_t = 3)]
    pub record_failures: usize,
    /// Keep no recording larger than this (megabytes): a larger one is deleted and the page
    /// says so.
    #[arg(long, value_name = "MB", default_value_t = 64, value_parser = clap::value_parser!(u64).range(1..=1_000_000))]
    pub recording_max_mb: u64,
}

/// The first `k` failing or touching runs of each point, by point and seed.
fn failing_runs(records: &[Record], k: usize) -> Vec<&Record> {
    let mut bad: Vec<&Record> = records.iter().filter(|r| r.is_failure()).collect();
    bad.sort_by_key(|r| (r.point, r.report.seed));
    let mut out: Vec<&Record> = Vec::new();
    for r in bad {
        if out.iter().filter(|o| o.point == r.point).count() < k {
            out.push(r);
        }
    }
    out
}

/// Re-runs the first failing or touching runs of each point with a recording (the same
/// scenario, plans and seed give the same run), into `dir/recordings/`.
fn record_failures(
    variants: &[Option<Variant>],
    records: &[Record],
    args: &RecordArgs,
    dir: &Path,
    cancel: &Arc<AtomicBool>,
) -> anyhow::Result<Vec<RecordingLink>> {
    let chosen = failing_runs(records, args.record_failures);
    if chosen.is_empty() {
        return Ok(Vec::new());
    }
    let rec_dir = dir.join("recordings");
    std::fs::create_dir_all(&rec_dir)
        .with_context(|| format!("{}: cannot create the folder", rec_dir.display()))?;
    let cap = args.recording_max_mb * 1_000_000;
    let mut links = Vec::new();
    for r in chosen {
        if super::interrupt::is_set(cancel) {
            break;
        }
        let Some(v) = variants.get(r.point).and_then(Option::as_ref) else {
            continue;
        };
        let seed = r.report.seed;
        let name = page::recording_name(r.point, seed);
        let path = rec_dir.join(&name);
        eprintln!(
            "recording point {} seed {seed} into {}",
            r.point,
            path.display()
        );
        let stream = rerun::RecordingStreamBuilder::new("rescue-sim")
            .save(&path)
            .with_context(|| format!("{}: cannot write the recording", path.display()))?;
        let mut sink = super::viewer::sink(Some(stream));
        let again = Mission::new(
            &v.scn,
            &v.plans,
            MissionOptions {
                seed: Some(seed),
                prepared: Some(v.prepared.clone()),
                cancel: Some(cancel.clone()),
                ..Default::default()
            },
        )
        .run(sink.recorder());
        sink.close()?;
        let mut note = page::what_happened(r);
        // The record's time was read back from its JSON text, which serde_json (without its
        // float_roundtrip feature) parses to within an ulp or so: compare to 1e-9.
        let same_time = (again.sim_time_s - r.report.sim_time_s).abs()
            <= 1e-9 * r.report.sim_time_s.abs().max(1.0);
        if again.success != r.report.success
            || again.robot_contacts != r.report.robot_contacts
            || !same_time
        {
            note.push_str(&format!(
                " (the recorded re-run differs: success {}, {} robot contacts, {:.1} s)",
                again.success, again.robot_contacts, again.sim_time_s
            ));
        }
        let size = std::fs::metadata(&path).map(|m| m.len()).unwrap_or(0);
        if size > cap {
            std::fs::remove_file(&path).ok();
            note.push_str(&format!(
                "; its recording ({:.0} MB) is over --recording-max-mb {} and was not kept",
                size as f64 / 1e6,
                args.recording_max_mb
            ));
            links.push(RecordingLink {
                point: r.point,
                seed,
                file: None,
                note,
            });
        } else {
            links.push(RecordingLink {
                point: r.point,
                seed,
                file: Some(format!("recordings/{name}")),
                note,
            });
        }
    }
    Ok(links)
}

/// The records files of a study's folder (`view DIR --web`): the whole study's if there is
/// one, else its shards'.
pub fn check_study_folder(dir: &Path) -> anyhow::Result<Vec<PathBuf>> {
    let entries = std::fs::read_dir(dir)
        .with_context(|| format!("{}: cannot read the folder", dir.display()))?;
    let mut whole = Vec::new();
    let mut shards = Vec::new();
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        let ext_ok = name.ends_with(".jsonl") || name.ends_with(".csv");
        if !ext_ok || !e.path().is_file() {
            continue;
        }
        if name == "records.jsonl" || name == "records.csv" {
            whole.push(e.path());
        } else if name.starts_with("records-") && name.contains("-of-") {
            shards.push(e.path());
        }
    }
    whole.sort();
    shards.sort();
    let files = if whole.is_empty() { shards } else { whole };
    if files.is_empty() {
        bail!(
            "{}: no study here: no records file (records.jsonl or records.csv, as sweep and merge --out write)",
            dir.display()
        );
    }
    Ok(files)
}

/// The page of a study's folder that has none written (a study of an older rescue-sim): made
/// from its records, its plots and the recordings beside it. `None` when `index.html` is there.
#[cfg(feature = "web")]
pub fn page_unless_written(dir: &Path) -> anyhow::Result<Option<String>> {
    let files = check_study_folder(dir)?;
    if dir.join("index.html").is_file() {
        return Ok(None);
    }
    let read = files
        .iter()
        .map(|p| records::read(p))
        .collect::<Result<Vec<_>, _>>()?;
    let merged = summary::merge(read)?;
    let sums = summary::summarize(&merged.meta, &merged.records);
    let mut plots: Vec<String> = std::fs::read_dir(dir)
        .with_context(|| format!("{}: cannot read the folder", dir.display()))?
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".png"))
        .collect();
    plots.sort();
    let links = merged
        .records
        .iter()
        .filter_map(|r| {
            let name = page::recording_name(r.point, r.report.seed);
            dir.join("recordings")
                .join(&name)
                .is_file()
                .then(|| RecordingLink {
                    point: r.point,
                    seed: r.report.seed,
                    file: Some(format!("recordings/{name}")),
                    note: page::what_happened(r),
                })
        })
        .collect::<Vec<_>>();
    Ok(Some(page::index_html(&merged.meta, &sums, &plots, &links)))
}

fn records_name(format: Format, shard: Shard) -> String {
    let ext = format.name();
    if shard == Shard::ALL {
        format!("records.{ext}")
    } else {
        format!("records-{}-of-{}.{ext}", shard.index, shard.count)
    }
}

/// Writes the tables, the plots and the page (with `recordings`); prints the markdown table
/// (or JSON).
fn report(
    meta: &Meta,
    sums: &[PointSummary],
    out: Option<&Path>,
    recordings: &[RecordingLink],
    json: bool,
) -> anyhow::Result<()> {
    let md = summary::markdown(meta, sums);
    if let Some(dir) = out {
        let write = |name: &str, text: &str| -> anyhow::Result<()> {
            let p = dir.join(name);
            std::fs::write(&p, text).with_context(|| format!("{}: cannot write", p.display()))
        };
        write("summary.md", &md)?;
        write("summary.csv", &summary::csv_table(meta, sums))?;
        let mut names = Vec::new();
        for p in plots::write_plots(meta, sums, dir)? {
            eprintln!("wrote {}", p.display());
            names.extend(p.file_name().map(|n| n.to_string_lossy().into_owned()));
        }
        write(
            "index.html",
            &page::index_html(meta, sums, &names, recordings),
        )?;
        eprintln!(
            "wrote {} (in the browser: rescue-sim view {} --web)",
            dir.join("index.html").display(),
            dir.display()
        );
    }
    if json {
        if meta.kind == "batch" && sums.len() == 1 {
            println!("{}", serde_json::to_string_pretty(&sums[0].batch)?);
        } else {
            println!("{}", serde_json::to_string_pretty(&sums)?);
        }
    } else {
        println!("{md}");
    }
    Ok(())
}

pub fn sweep(a: SweepArgs) -> anyhow::Result<ExitCode> {
    let study = Study::load(&a.study)?;
    let shard = a.runs.shard.unwrap_or(Shard::ALL);
    let meta = Meta {
        rescue_sim_records: RECORDS_VERSION,
        kind: "sweep".into(),
        study: study.name.clone(),
        points: study.points.iter().map(|p| spec::params(p)).collect(),
        seeds: study.seeds,
        first_seed: study.first_seed,
        shard,
        plots: study.plots.clone(),
        fingerprint: None,
    };
    std::fs::create_dir_all(&a.out)
        .with_context(|| format!("{}: cannot create the folder", a.out.display()))?;
    let records_path = a.out.join(records_name(a.runs.format.into(), shard));
    announce(&study, &meta);
    let cancel = super::interrupt::flag("no new run starts, the runs under way stop");
    let job = Job {
        label: format!("sweep {}", study.name),
        input: &study.input,
        base: &study.base,
        points: &study.points,
        meta,
        runs: &a.runs,
        records: Some(&records_path),
        resume: a.resume,
        jobs: a.jobs,
        max_cells: a.budget.max_cells,
    };
    let out = run_study(&job, &cancel)?;
    eprintln!("wrote {}", records_path.display());
    let sums = summary::summarize(&out.meta, &out.records);
    if out.interrupted {
        // Tables and plots of a part of the runs would pass for the study's: print only.
        report(&out.meta, &sums, None, &[], a.json)?;
        interrupted_note(&out, Some(&records_path));
        return Ok(super::interrupt::exit_code());
    }
    if shard == Shard::ALL {
        let links = record_failures(&out.variants, &out.records, &a.recordings, &a.out, &cancel)?;
        if super::interrupt::is_set(&cancel) {
            report(&out.meta, &sums, None, &[], a.json)?;
            eprintln!("interrupted while recording the failing runs: the records are whole, the tables and the page are not written");
            return Ok(super::interrupt::exit_code());
        }
        report(&out.meta, &sums, Some(&a.out), &links, a.json)?;
    } else {
        eprintln!("shard {shard} done; put the shards together with: rescue-sim merge --out DIR RECORDS...");
        report(&out.meta, &sums, None, &[], a.json)?;
    }
    Ok(exit_code(&sums))
}

/// `merge --study`: the failing runs re-run with recordings, once the study is shown to be the
/// one the records were run from (their fingerprints agree).
fn merge_recordings(
    study: &Path,
    a: &MergeArgs,
    merged: &summary::Merged,
    dir: &Path,
    cancel: &Arc<AtomicBool>,
) -> anyhow::Result<Vec<RecordingLink>> {
    let study = Study::load(study)?;
    let chosen = failing_runs(&merged.records, a.recordings.record_failures);
    let mut needed = vec![false; study.points.len()];
    for r in &chosen {
        if let Some(n) = needed.get_mut(r.point) {
            *n = true;
        }
    }
    let solve = plans_source(a.plans.clone());
    let points = prepare_variants(
        &study.input,
        &study.base,
        &study.points,
        &needed,
        None,
        &solve,
    )?;
    let theirs = merged.meta.fingerprint.clone().unwrap_or_default();
    let ours = fingerprint(points.fingerprint, a.plans.as_deref())?;
    if theirs != ours || study.points.len() != merged.meta.points.len() {
        bail!(
            "{}: the records were not run from this study (or its map, or the plans file of --plans, changed since): fingerprint {ours} against the records' {theirs}",
            study.path.display()
        );
    }
    record_failures(
        &points.variants,
        &merged.records,
        &a.recordings,
        dir,
        cancel,
    )
}

/// The study's size on stderr.
fn announce(study: &Study, meta: &Meta) {
    let shard = meta.shard;
    eprintln!(
        "study '{}': {} points x {} seeds = {} runs{}",
        study.name,
        meta.points.len(),
        meta.seeds,
        meta.total(),
        if shard == Shard::ALL {
            String::new()
        } else {
            format!(", shard {shard}: {} of them", shard_runs(meta, shard).len())
        }
    );
}

/// `rescue-sim merge`: shards of a batch or a sweep put together.
#[derive(Debug, Args)]
pub struct MergeArgs {
    /// Records files (of `batch --records` or `sweep`), any number of shards.
    #[arg(required = true)]
    pub records: Vec<PathBuf>,
    /// Write the merged records (sorted by point and seed), summary.md, summary.csv and the
    /// plots into this folder.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Print JSON: the keys of `batch --json` for a batch, one object per point for a sweep.
    #[arg(long)]
    pub json: bool,
    /// Summarise what is there even when runs are missing (they are still listed, exit 1).
    #[arg(long)]
    pub allow_missing: bool,
    /// The study file the records were run from: with --out, the first failing runs are
    /// re-run with recordings for the page (refused when the records are of another study).
    #[arg(long, value_name = "FILE", requires = "out")]
    pub study: Option<PathBuf>,
    /// The plans file the sweep ran with (`sweep --plans`), for --study.
    #[arg(long, value_name = "FILE", requires = "study")]
    pub plans: Option<PathBuf>,
    #[command(flatten)]
    pub recordings: RecordArgs,
}

pub fn merge(a: MergeArgs) -> anyhow::Result<ExitCode> {
    let files = a
        .records
        .iter()
        .map(|p| records::read(p))
        .collect::<Result<Vec<_>, _>>()?;
    let format = files[0].format;
    let counts: Vec<u64> = files.iter().map(|f| f.meta.shard.count).collect();
    let shards = counts.iter().all(|&c| c == counts[0]).then_some(counts[0]);
    let merged = summary::merge(files)?;
    let missing = merged.missing_error(shards);
    if let Some(e) = &missing {
        if !a.allow_missing {
            return Err(anyhow::anyhow!("{e}"));
        }
        eprintln!("warning: {e}");
    }
    if let Some(dir) = &a.out {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("{}: cannot create the folder", dir.display()))?;
        let mut text = header_lines(format, &merged.meta);
        for l in &merged.lines {
            text.push_str(l);
            text.push('\n');
        }
        let p = dir.join(records_name(format, Shard::ALL));
        std::fs::write(&p, text).with_context(|| format!("{}: cannot write", p.display()))?;
        eprintln!("wrote {}", p.display());
    }
    let sums = summary::summarize(&merged.meta, &merged.records);
    let links = match (&a.study, &a.out) {
        (Some(study), Some(dir)) => {
            let cancel = super::interrupt::flag("no new recording starts");
            let links = merge_recordings(study, &a, &merged, dir, &cancel)?;
            if super::interrupt::is_set(&cancel) {
                eprintln!("interrupted while recording the failing runs: the merged records are written, the tables and the page are not");
                return Ok(super::interrupt::exit_code());
            }
            links
        }
        _ => Vec::new(),
    };
    report(&merged.meta, &sums, a.out.as_deref(), &links, a.json)?;
    Ok(if missing.is_some() {
        ExitCode::from(1)
    } else {
        exit_code(&sums)
    })
}
