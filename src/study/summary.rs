//! Summaries computed from records: per point, the batch statistics and Wilson intervals;
//! tables (markdown, CSV) and the merge of shards.

use std::collections::BTreeMap;

use serde::Serialize;

use super::records::{Meta, Param, Record, RecordsFile};
use super::StudyError;
use crate::sim::BatchReport;

/// The Wilson score interval of `k` successes in `n` trials at 95 % (z = 1.96).
pub fn wilson(k: usize, n: usize) -> (f64, f64) {
    if n == 0 {
        return (0.0, 1.0);
    }
    let z = 1.959_963_984_540_054_f64;
    let (k, n) = (k as f64, n as f64);
    let p = k / n;
    let z2 = z * z;
    let centre = (p + z2 / (2.0 * n)) / (1.0 + z2 / n);
    let half = z / (1.0 + z2 / n) * (p * (1.0 - p) / n + z2 / (4.0 * n * n)).sqrt();
    ((centre - half).max(0.0), (centre + half).min(1.0))
}

/// One point of a study, summarised.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PointSummary {
    /// Point index.
    pub point: usize,
    /// Its parameters.
    pub params: Vec<Param>,
    /// The keys of `batch --json`.
    #[serde(flatten)]
    pub batch: BatchReport,
    /// Successful runs.
    pub successes: usize,
    /// 95 % Wilson interval of the success rate.
    pub success_rate_ci95: [f64; 2],
    /// Runs with a wall or robot contact.
    pub runs_with_contact: usize,
    /// Runs with a wall contact.
    pub runs_with_wall_contact: usize,
    /// Share of runs with a contact.
    pub contact_rate: f64,
    /// 95 % Wilson interval of the contact rate.
    pub contact_rate_ci95: [f64; 2],
}

/// Summaries of every point that has records (`records` in any order).
pub fn summarize(meta: &Meta, records: &[Record]) -> Vec<PointSummary> {
    let mut by_point: BTreeMap<usize, Vec<&Record>> = BTreeMap::new();
    for r in records {
        by_point.entry(r.point).or_default().push(r);
    }
    by_point
        .into_iter()
        .map(|(p, mut rs)| {
            rs.sort_by_key(|r| r.report.seed);
            let reports: Vec<_> = rs.iter().map(|r| r.report.clone()).collect();
            let scenario = reports
                .first()
                .map_or(meta.study.clone(), |r| r.scenario.clone());
            let batch = BatchReport::from_reports(&scenario, &reports);
            let n = rs.len();
            let successes = rs.iter().filter(|r| r.report.success).count();
            let contact = rs
                .iter()
                .filter(|r| r.wall_contacts > 0 || r.report.robot_contacts > 0)
                .count();
            let wall = rs.iter().filter(|r| r.wall_contacts > 0).count();
            let (a, b) = wilson(successes, n);
            let (c, d) = wilson(contact, n);
            PointSummary {
                point: p,
                params: meta.points[p].clone(),
                batch,
                successes,
                success_rate_ci95: [a, b],
                runs_with_contact: contact,
                runs_with_wall_contact: wall,
                contact_rate: contact as f64 / n as f64,
                contact_rate_ci95: [c, d],
            }
        })
        .collect()
}

fn secs(v: Option<f64>) -> String {
    v.map_or("-".into(), |x| format!("{x:.1}"))
}

/// The summary table's columns after the parameters, and a row's cells.
fn row(s: &PointSummary) -> Vec<String> {
    let b = &s.batch;
    vec![
        b.runs.to_string(),
        s.successes.to_string(),
        format!("{:.3}", b.success_rate),
        format!("{:.3}", s.success_rate_ci95[0]),
        format!("{:.3}", s.success_rate_ci95[1]),
        s.runs_with_contact.to_string(),
        format!("{:.3}", s.contact_rate),
        format!("{:.3}", s.contact_rate_ci95[0]),
        format!("{:.3}", s.contact_rate_ci95[1]),
        b.wall_contacts.to_string(),
        s.runs_with_wall_contact.to_string(),
        b.robot_contacts.to_string(),
        b.deadlocks.to_string(),
        secs(b.mission_time_p50_s),
        secs(b.mission_time_p95_s),
        secs(b.mission_time_max_s),
        format!("{:.2}", b.min_wall_clearance_m),
        b.min_separation_m.map_or("-".into(), |x| format!("{x:.2}")),
    ]
}

const COLUMNS: [&str; 18] = [
    "runs",
    "successes",
    "success rate",
    "success ci95 low",
    "success ci95 high",
    "runs with a contact",
    "contact rate",
    "contact ci95 low",
    "contact ci95 high",
    "wall contacts",
    "runs with a wall contact",
    "robot contacts",
    "deadlocks",
    "time p50 s",
    "time p95 s",
    "time max s",
    "smallest wall clearance m",
    "smallest separation m",
];

fn param_cells(keys: &[String], s: &PointSummary) -> Vec<String> {
    keys.iter()
        .map(|k| {
            s.params
                .iter()
                .find(|p| &p.key == k)
                .map_or("-".into(), |p| p.value.clone())
        })
        .collect()
}

/// The columns of the summary table after the parameters (markdown and the study page).
pub const TABLE_COLUMNS: [&str; 10] = [
    "runs",
    "success rate [95 % CI]",
    "runs with a contact [95 % CI]",
    "wall contacts",
    "runs with a wall contact",
    "robot contacts",
    "deadlocks",
    "time p50 s",
    "time p95 s",
    "smallest wall clearance m",
];

/// The summary table: the parameter keys, then one row of cells per point (the parameters'
/// values, then [`TABLE_COLUMNS`]), as markdown and the study page show them.
pub fn table(meta: &Meta, sums: &[PointSummary]) -> (Vec<String>, Vec<Vec<String>>) {
    let keys = meta.param_keys();
    let rows = sums
        .iter()
        .map(|p| {
            let b = &p.batch;
            let mut cells = param_cells(&keys, p);
            cells.extend([
                b.runs.to_string(),
                format!(
                    "{}/{} = {:.3} [{:.3}, {:.3}]",
                    p.successes,
                    b.runs,
                    b.success_rate,
                    p.success_rate_ci95[0],
                    p.success_rate_ci95[1]
                ),
                format!(
                    "{}/{} = {:.3} [{:.3}, {:.3}]",
                    p.runs_with_contact,
                    b.runs,
                    p.contact_rate,
                    p.contact_rate_ci95[0],
                    p.contact_rate_ci95[1]
                ),
                b.wall_contacts.to_string(),
                p.runs_with_wall_contact.to_string(),
                b.robot_contacts.to_string(),
                b.deadlocks.to_string(),
                secs(b.mission_time_p50_s),
                secs(b.mission_time_p95_s),
                format!("{:.2}", b.min_wall_clearance_m),
            ]);
            cells
        })
        .collect();
    (keys, rows)
}

/// The summary as a markdown table (rates with their 95 % Wilson intervals in brackets).
pub fn markdown(meta: &Meta, sums: &[PointSummary]) -> String {
    let (keys, rows) = table(meta, sums);
    let mut head: Vec<String> = keys.iter().map(|k| format!("`{k}`")).collect();
    head.extend(TABLE_COLUMNS.map(String::from));
    let mut s = format!("| {} |\n|{}\n", head.join(" | "), "---|".repeat(head.len()));
    for cells in rows {
        s.push_str(&format!("| {} |\n", cells.join(" | ")));
    }
    s
}

/// The summary as CSV (one row per point).
pub fn csv_table(meta: &Meta, sums: &[PointSummary]) -> String {
    let keys = meta.param_keys();
    let mut w = csv::WriterBuilder::new()
        .terminator(csv::Terminator::Any(b'\n'))
        .from_writer(Vec::new());
    let mut head = vec!["point".to_string()];
    head.extend(keys.iter().cloned());
    head.extend(COLUMNS.iter().map(|c| c.to_string()));
    w.write_record(&head).expect("csv in memory");
    for p in sums {
        let mut cells = vec![p.point.to_string()];
        cells.extend(param_cells(&keys, p));
        cells.extend(row(p));
        w.write_record(&cells).expect("csv in memory");
    }
    String::from_utf8(w.into_inner().expect("csv in memory")).expect("utf-8")
}

/// Records of several shards put together.
#[derive(Debug, Clone)]
pub struct Merged {
    /// The study (the first file's header, shard 0/1).
    pub meta: Meta,
    /// Every record, sorted by point and seed.
    pub records: Vec<Record>,
    /// Their lines as written, in the same order.
    pub lines: Vec<String>,
    /// How many runs of the study no file holds.
    pub missing: u64,
    /// The first few of them (at most 5), (point, seed), in run order.
    pub first_missing: Vec<(usize, u64)>,
}

/// How many missing runs [`Merged::first_missing`] lists, and missing shards an error lists
/// (so that listing them takes time in the records held, not in the runs a header claims).
const LIST_MISSING: usize = 5;
const LIST_SHARDS: usize = 10;

/// Puts shards together: refuses files of different studies and runs held twice, counts the
/// runs held by none. Nothing here is proportional to the runs a header claims, only to the
/// records the files hold.
pub fn merge(files: Vec<RecordsFile>) -> Result<Merged, StudyError> {
    let Some(first) = files.first() else {
        return Err(StudyError::Records {
            file: "merge".into(),
            line: 0,
            message: "no records files".into(),
        });
    };
    let meta = Meta {
        shard: super::records::Shard::ALL,
        ..first.meta.clone()
    };
    for f in &files {
        if let Some((field, a, b)) = first.meta.mismatch(&f.meta, false) {
            return Err(StudyError::Records {
                file: f.name.clone(),
                line: 1,
                message: format!(
                    "belongs to another study than {} (header field {field}: {b} here, {a} there)",
                    first.name
                ),
            });
        }
    }
    let seen = unique_records(files)?;
    let missing = meta.total() - seen.len() as u64;
    let first_missing = (0..meta.total())
        .map(|k| run_of(&meta, k))
        .filter(|key| !seen.contains_key(key))
        .take(LIST_MISSING.min(missing as usize))
        .collect();
    let (lines, records) = seen.into_values().unzip();
    Ok(Merged {
        meta,
        records,
        lines,
        missing,
        first_missing,
    })
}

/// The (point, seed) of run `k` of the study.
fn run_of(meta: &Meta, k: u64) -> (usize, u64) {
    ((k / meta.seeds) as usize, meta.first_seed + k % meta.seeds)
}

/// Records with their lines, by (point, seed).
type ByRun = BTreeMap<(usize, u64), (String, Record)>;

/// Every record by (point, seed), refusing one held twice.
fn unique_records(files: Vec<RecordsFile>) -> Result<ByRun, StudyError> {
    let mut seen = ByRun::new();
    let mut where_from: BTreeMap<(usize, u64), String> = BTreeMap::new();
    for f in files {
        for (_, line, r) in f.records {
            let key = (r.point, r.report.seed);
            if let Some(prev) = where_from.get(&key) {
                return Err(StudyError::Duplicate {
                    point: key.0,
                    seed: key.1,
                    first: prev.clone(),
                    second: f.name.clone(),
                });
            }
            where_from.insert(key, f.name.clone());
            seen.insert(key, (line, r));
        }
    }
    Ok(seen)
}

impl Merged {
    /// The error listing the missing runs (and, with the shard count of the files, which
    /// shards they belong to), if any are missing.
    pub fn missing_error(&self, shards: Option<u64>) -> Option<StudyError> {
        if self.missing == 0 {
            return None;
        }
        let mut first: Vec<String> = self
            .first_missing
            .iter()
            .map(|(p, s)| format!("point {p} seed {s}"))
            .collect();
        if let Some(n) = shards {
            first.push(format!("shards missing runs: {}", self.missing_shards(n)));
        }
        Some(StudyError::Missing {
            missing: self.missing as usize,
            total: self.meta.total() as usize,
            first: first.join("; "),
        })
    }

    /// "I/N (K runs), ..." for the first shards of `n` that miss runs, and how many more do.
    fn missing_shards(&self, n: u64) -> String {
        let total = self.meta.total();
        let runs_in = |i: u64| total / n + u64::from(i < total % n);
        let mut held: BTreeMap<u64, u64> = BTreeMap::new();
        for r in &self.records {
            *held
                .entry(self.meta.run_index(r.point, r.report.seed) % n)
                .or_default() += 1;
        }
        let complete = held.iter().filter(|&(&i, &k)| k == runs_in(i)).count() as u64;
        let short = n.min(total) - complete;
        let mut list: Vec<String> = (0..n.min(total))
            .map(|i| (i, runs_in(i) - held.get(&i).copied().unwrap_or(0)))
            .filter(|&(_, k)| k > 0)
            .take(LIST_SHARDS.min(short as usize))
            .map(|(i, k)| format!("{i}/{n} ({k} runs)"))
            .collect();
        if short > list.len() as u64 {
            list.push(format!("and {} more shards", short - list.len() as u64));
        }
        list.join(", ")
    }
}

#[cfg(test)]
mod tests {
    use super::wilson;

    #[test]
    fn wilson_intervals_match_the_textbook_values() {
        let close = |a: f64, b: f64| (a - b).abs() < 5e-4;
        let (lo, hi) = wilson(0, 100);
        assert!(close(lo, 0.0) && close(hi, 0.0370), "{lo} {hi}");
        let (lo, hi) = wilson(59, 100);
        assert!(close(lo, 0.4920) && close(hi, 0.6813), "{lo} {hi}");
        let (lo, hi) = wilson(100, 100);
        assert!(close(lo, 0.9630) && close(hi, 1.0), "{lo} {hi}");
        let (lo, hi) = wilson(2, 2);
        assert!(close(lo, 0.3424) && close(hi, 1.0), "{lo} {hi}");
        assert_eq!(wilson(0, 0), (0.0, 1.0));
    }
}
