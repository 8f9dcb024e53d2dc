//! `batch`, `sweep` and `merge`: many missions, their per-run records, shards, summaries and
//! plots (the logic is in `rescue_sim::study`; this is the command line around it).

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use anyhow::{bail, Context};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};

use rescue_sim::scenario::{Plans, Scenario};
use rescue_sim::sim::{BatchReport, MissionReport};
use rescue_sim::study::records::{self, RecordWriter, RECORDS_VERSION};
use rescue_sim::study::summary::{self, PointSummary};
use rescue_sim::study::{
    plots, prepare_variants, run_missions, shard_runs, spec, Format, Meta, Override, Record,
    ScenarioInput, Shard, Study, StudyError,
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

    fn finish(&self) {
        match &self.bar {
            Some(pb) => pb.finish_and_clear(),
            None => eprintln!("{} (done)", self.line()),
        }
    }
}

/// Runs the shard's missions of every point, writes each record as it finishes, and returns
/// the records as read back from their lines (so that a summary of them equals the summary
/// of the same lines merged from shards).
#[allow(clippy::too_many_arguments)]
fn run_study(
    label: &str,
    input: &ScenarioInput,
    base: &[Override],
    points: &[Vec<Override>],
    meta: &Meta,
    runs_args: &RunsArgs,
    records_path: Option<&Path>,
    jobs: Option<usize>,
    max_cells: Option<u64>,
) -> anyhow::Result<Vec<Record>> {
    let shard = runs_args.shard.unwrap_or(Shard::ALL);
    let runs = shard_runs(meta, shard);
    let mut needed = vec![false; points.len()];
    for &(p, _) in &runs {
        needed[p] = true;
    }
    // One pool for planning and missions, so that --jobs caps both.
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs.unwrap_or(0))
        .build()?;
    let plans_file = runs_args.plans.clone();
    let solve = |scn: &Scenario| -> Result<Plans, StudyError> {
        match &plans_file {
            Some(p) => Ok(Plans::load(scn, p)?),
            None => Ok(Plans::solve(scn)?),
        }
    };
    let variants =
        pool.install(|| prepare_variants(input, base, points, &needed, max_cells, &solve))?;
    let format: Format = runs_args.format.into();
    let encoder = RecordWriter::new(Box::new(std::io::sink()), format, meta, "memory".into())?;
    let file = match records_path {
        Some(p) => Some(Mutex::new(RecordWriter::create(p, format, meta)?)),
        None => None,
    };
    let lines: Mutex<Vec<String>> = Mutex::new(Vec::with_capacity(runs.len()));
    let write_error: Mutex<Option<StudyError>> = Mutex::new(None);
    let progress = Progress::new(label, runs.len() as u64);
    pool.install(|| {
        run_missions(
            &variants,
            &runs,
            runs_args.no_wall_time,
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
        )
    });
    progress.finish();
    if let Some(e) = write_error.into_inner().expect("error lock") {
        return Err(e.into());
    }
    // Read the lines back: the summary comes from the records as written.
    let mut text = header_lines(format, meta);
    for l in lines.into_inner().expect("lines lock") {
        text.push_str(&l);
        text.push('\n');
    }
    let parsed = records::parse(
        records_path
            .map_or("records".into(), |p| p.display().to_string())
            .as_str(),
        &text,
    )?;
    Ok(parsed.records.into_iter().map(|(_, _, r)| r).collect())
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
    let input = ScenarioInput::load(a.scenario.as_deref())?;
    let scn = input.scenario(&sets, a.budget.max_cells)?;
    let meta = Meta {
        rescue_sim_records: RECORDS_VERSION,
        kind: "batch".into(),
        study: scn.name.clone(),
        points: vec![spec::params(&sets)],
        seeds: a.seeds,
        first_seed: a.first_seed,
        shard: a.runs.shard.unwrap_or(Shard::ALL),
        plots: Vec::new(),
    };
    let start = Instant::now();
    let records = run_study(
        "batch",
        &input,
        &[],
        std::slice::from_ref(&sets),
        &meta,
        &a.runs,
        a.records.as_deref(),
        a.jobs,
        a.budget.max_cells,
    )?;
    let sums = summary::summarize(&meta, &records);
    let b = sums
        .first()
        .map(|s| s.batch.clone())
        .unwrap_or_else(|| BatchReport::from_reports(&scn.name, &[]));
    if a.json {
        println!("{}", serde_json::to_string_pretty(&b)?);
    } else {
        print_batch(&b, &meta, scn.sim.noise.name());
        println!("  wall time {:.1} s", start.elapsed().as_secs_f64());
        if let Some(p) = &a.records {
            println!("  records: {}", p.display());
        }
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
    #[command(flatten)]
    pub runs: RunsArgs,
    #[command(flatten)]
    pub budget: BudgetArgs,
}

fn records_name(format: Format, shard: Shard) -> String {
    let ext = match format {
        Format::Jsonl => "jsonl",
        Format::Csv => "csv",
    };
    if shard == Shard::ALL {
        format!("records.{ext}")
    } else {
        format!("records-{}-of-{}.{ext}", shard.index, shard.count)
    }
}

/// Writes the tables and plots; prints the markdown table (or JSON).
fn report(
    meta: &Meta,
    sums: &[PointSummary],
    out: Option<&Path>,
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
        for p in plots::write_plots(meta, sums, dir)? {
            eprintln!("wrote {}", p.display());
        }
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
    };
    std::fs::create_dir_all(&a.out)
        .with_context(|| format!("{}: cannot create the folder", a.out.display()))?;
    let records_path = a.out.join(records_name(a.runs.format.into(), shard));
    eprintln!(
        "study '{}': {} points x {} seeds = {} runs{}",
        study.name,
        meta.points.len(),
        meta.seeds,
        meta.total(),
        if shard == Shard::ALL {
            String::new()
        } else {
            format!(
                ", shard {shard}: {} of them",
                shard_runs(&meta, shard).len()
            )
        }
    );
    let records = run_study(
        &format!("sweep {}", study.name),
        &study.input,
        &study.base,
        &study.points,
        &meta,
        &a.runs,
        Some(&records_path),
        a.jobs,
        a.budget.max_cells,
    )?;
    eprintln!("wrote {}", records_path.display());
    let sums = summary::summarize(&meta, &records);
    if shard == Shard::ALL {
        report(&meta, &sums, Some(&a.out), a.json)?;
    } else {
        eprintln!("shard {shard} done; put the shards together with: rescue-sim merge --out DIR RECORDS...");
        report(&meta, &sums, None, a.json)?;
    }
    Ok(exit_code(&sums))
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
    report(&merged.meta, &sums, a.out.as_deref(), a.json)?;
    Ok(if missing.is_some() {
        ExitCode::from(1)
    } else {
        exit_code(&sums)
    })
}
