//! PNG plots of a study: success rate, contact rate (with Wilson intervals) and mission time
//! p50 / p95 against a swept parameter, one line per value of a second one.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use super::records::{Meta, PlotSpec};
use super::summary::PointSummary;
use super::StudyError;
use crate::viz::figures::{palette, LineChart, Series};

struct Line {
    label: String,
    pts: Vec<(f64, usize)>,
}

fn lines(spec: &PlotSpec, sums: &[PointSummary]) -> Vec<Line> {
    let value = |s: &PointSummary, k: &str| {
        s.params
            .iter()
            .find(|p| p.key == k)
            .map(|p| p.value.clone())
    };
    let chosen: Vec<(usize, f64)> = sums
        .iter()
        .enumerate()
        .filter(|(_, s)| {
            spec.filter
                .iter()
                .all(|f| value(s, &f.key).as_deref() == Some(f.value.as_str()))
        })
        .filter_map(|(i, s)| {
            value(s, &spec.x)
                .and_then(|v| v.parse::<f64>().ok())
                .map(|x| (i, x))
        })
        .collect();
    // The keys that make the lines: the series key, or every other key that varies.
    let keys: Vec<String> = match &spec.series {
        Some(k) => vec![k.clone()],
        None => {
            let mut ks: Vec<String> = Vec::new();
            for &(i, _) in &chosen {
                for p in &sums[i].params {
                    if p.key != spec.x && !ks.contains(&p.key) {
                        ks.push(p.key.clone());
                    }
                }
            }
            ks.retain(|k| {
                let mut vals: Vec<Option<String>> =
                    chosen.iter().map(|&(i, _)| value(&sums[i], k)).collect();
                vals.dedup();
                vals.len() > 1
            });
            ks
        }
    };
    let mut groups: Vec<Line> = Vec::new();
    for &(i, x) in &chosen {
        let label = keys
            .iter()
            .map(|k| format!("{k} = {}", value(&sums[i], k).unwrap_or("-".into())))
            .collect::<Vec<_>>()
            .join(", ");
        match groups.iter_mut().find(|g| g.label == label) {
            Some(g) => g.pts.push((x, i)),
            None => groups.push(Line {
                label,
                pts: vec![(x, i)],
            }),
        }
    }
    for g in &mut groups {
        g.pts.sort_by(|a, b| a.0.total_cmp(&b.0));
    }
    groups
}

/// Writes the plots of every spec into `dir`; returns the files written.
pub fn write_plots(
    meta: &Meta,
    sums: &[PointSummary],
    dir: &Path,
) -> Result<Vec<PathBuf>, StudyError> {
    let mut out = Vec::new();
    for spec in &meta.plots {
        let groups = lines(spec, sums);
        if groups.is_empty() {
            continue;
        }
        let runs: BTreeMap<usize, usize> = groups
            .iter()
            .flat_map(|g| g.pts.iter().map(|&(_, i)| (sums[i].batch.runs, 0)))
            .collect();
        let runs_text = if runs.len() == 1 {
            format!("{} seeds a point", runs.keys().next().copied().unwrap_or(0))
        } else {
            "seeds a point vary".to_string()
        };
        let filter = if spec.filter.is_empty() {
            String::new()
        } else {
            format!(
                ", {}",
                spec.filter
                    .iter()
                    .map(|f| format!("{} = {}", f.key, f.value))
                    .collect::<Vec<_>>()
                    .join(", ")
            )
        };
        let rate = |title: &str, f: &dyn Fn(&PointSummary) -> (f64, [f64; 2])| LineChart {
            title: format!("{}: {title}{filter}, {runs_text}", meta.study),
            x_label: spec.x.clone(),
            y_label: format!("{title} (95 % Wilson interval)"),
            log_x: false,
            series: groups
                .iter()
                .enumerate()
                .map(|(k, g)| Series {
                    label: g.label.clone(),
                    color: palette(k),
                    points: g.pts.iter().map(|&(x, i)| (x, f(&sums[i]).0)).collect(),
                    intervals: g
                        .pts
                        .iter()
                        .map(|&(x, i)| {
                            let (_, [lo, hi]) = f(&sums[i]);
                            (x, lo, hi)
                        })
                        .collect(),
                })
                .collect(),
            y_range: Some((-0.02, 1.02)),
        };
        let charts = [
            (
                "success",
                rate("success rate", &|s| {
                    (s.batch.success_rate, s.success_rate_ci95)
                }),
            ),
            (
                "contact",
                rate("runs with a contact", &|s| {
                    (s.contact_rate, s.contact_rate_ci95)
                }),
            ),
            (
                "time",
                LineChart {
                    title: format!("{}: mission time of successful runs{filter}", meta.study),
                    x_label: spec.x.clone(),
                    y_label: "mission time p50 and p95, s".into(),
                    log_x: false,
                    series: groups
                        .iter()
                        .enumerate()
                        .flat_map(|(k, g)| {
                            [("p50", 2 * k), ("p95", 2 * k + 1)].map(|(q, c)| Series {
                                label: if g.label.is_empty() {
                                    q.to_string()
                                } else {
                                    format!("{}, {q}", g.label)
                                },
                                color: palette(c),
                                points: g
                                    .pts
                                    .iter()
                                    .map(|&(x, i)| {
                                        let b = &sums[i].batch;
                                        let v = if q == "p50" {
                                            b.mission_time_p50_s
                                        } else {
                                            b.mission_time_p95_s
                                        };
                                        (x, v.unwrap_or(f64::NAN))
                                    })
                                    .collect(),
                                intervals: Vec::new(),
                            })
                        })
                        .collect(),
                    y_range: None,
                },
            ),
        ];
        for (what, chart) in charts {
            let path = dir.join(format!("{}_{what}.png", spec.name));
            chart.render_png(&path)?;
            out.push(path);
        }
    }
    Ok(out)
}
