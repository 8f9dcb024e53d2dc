//! A study's report as a web page (`index.html` beside `summary.md`): the summary table
//! (sortable by clicking a column), the plots, and recordings of the first failing or
//! touching runs of each point.
//!
//! Self-contained and offline: no framework, no font or script from elsewhere. Every link is
//! relative, so the page works from the file system and served by `rescue-sim view DIR
//! --web`; served, a small script turns each recording's link into the web viewer opened on
//! it (`viewer/?url=...`), and beside each link the page names that command.

use super::records::{Meta, Record};
use super::summary::{table, PointSummary, TABLE_COLUMNS};

/// A recording of one run, for the page.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RecordingLink {
    /// The point.
    pub point: usize,
    /// The seed.
    pub seed: u64,
    /// Its path relative to the page (`recordings/p0-s3.rrd`), or `None` when it was not kept
    /// (then `note` says why).
    pub file: Option<String>,
    /// What happened in the run (or why the recording is missing).
    pub note: String,
}

/// The name of a run's recording in `recordings/`.
pub fn recording_name(point: usize, seed: u64) -> String {
    format!("p{point}-s{seed}.rrd")
}

/// What went wrong in a run, in a few words (the page's note beside its recording).
pub fn what_happened(r: &Record) -> String {
    let mut parts = Vec::new();
    if !r.report.success {
        parts.push(match &r.report.failure {
            Some(f) => format!("failed: {f}"),
            None => "failed".to_string(),
        });
    }
    if r.wall_contacts > 0 {
        parts.push(format!("{} wall contacts", r.wall_contacts));
    }
    if r.report.robot_contacts > 0 {
        parts.push(format!("{} robot contacts", r.report.robot_contacts));
    }
    if parts.is_empty() {
        parts.push("succeeded".into());
    }
    parts.join("; ")
}

/// Escapes text for HTML (element content and quoted attribute values).
pub fn escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            c => out.push(c),
        }
    }
    out
}

const STYLE: &str = "body{font-family:system-ui,sans-serif;margin:2em;color:#222;max-width:1400px}
table{border-collapse:collapse;font-size:14px}th,td{border:1px solid #ccc;padding:4px 8px;text-align:right}
th{background:#eef;cursor:pointer;user-select:none}th:hover{background:#dde}
td:first-child,th:first-child{text-align:left}tr:nth-child(even){background:#f8f8f8}
figure{display:inline-block;margin:1em}img{max-width:640px;border:1px solid #ddd}
code{background:#f2f2f2;padding:1px 4px}.bad{color:#a00}";

/// Sorts a table by the clicked column (numbers by their leading number), ascending then
/// descending; turns recording links into web-viewer links when served over HTTP.
const SCRIPT: &str = r#"function sortBy(th){const t=th.closest('table'),b=t.tBodies[0],i=[...th.parentNode.children].indexOf(th);
const asc=th.dataset.dir!=='asc';th.parentNode.querySelectorAll('th').forEach(h=>delete h.dataset.dir);th.dataset.dir=asc?'asc':'desc';
const key=r=>{const s=r.cells[i].textContent.trim(),n=parseFloat(s);return isNaN(n)?s:n};
[...b.rows].sort((x,y)=>{const a=key(x),c=key(y);const o=(typeof a==='number'&&typeof c==='number')?a-c:String(a).localeCompare(String(c));return asc?o:-o}).forEach(r=>b.appendChild(r))}
document.querySelectorAll('th').forEach(th=>th.addEventListener('click',()=>sortBy(th)));
if(location.protocol.startsWith('http')){document.querySelectorAll('a.rrd').forEach(a=>{a.href='viewer/?url='+encodeURIComponent(new URL(a.dataset.rrd,location.href).href);a.title='open in the Rerun web viewer'});
const how=document.getElementById('how');if(how)how.textContent='Each recording opens in the Rerun web viewer served with this page (or natively: rerun FILE).'}"#;

/// The page: `plots` are image files beside it, `recordings` in point and seed order.
pub fn index_html(
    meta: &Meta,
    sums: &[PointSummary],
    plots: &[String],
    recordings: &[RecordingLink],
) -> String {
    let mut h = String::new();
    let name = escape(&meta.study);
    h.push_str(&format!(
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\
         <title>rescue-sim {kind} {name}</title><style>{STYLE}</style></head><body>\n\
         <h1>{kind} <code>{name}</code></h1>\n<p>{points} points &times; {seeds} seeds \
         (first seed {first}) = {total} runs.</p>\n",
        kind = escape(&meta.kind),
        points = meta.points.len(),
        seeds = meta.seeds,
        first = meta.first_seed,
        total = meta.total(),
    ));
    h.push_str(&summary_table(meta, sums));
    if !plots.is_empty() {
        h.push_str("<h2>Plots</h2>\n");
        for p in plots {
            let p = escape(p);
            h.push_str(&format!(
                "<figure><a href=\"{p}\"><img src=\"{p}\" alt=\"{p}\"></a><figcaption>{p}</figcaption></figure>\n"
            ));
        }
    }
    h.push_str(&recordings_section(recordings));
    h.push_str(&format!("<script>{SCRIPT}</script>\n</body></html>\n"));
    h
}

fn summary_table(meta: &Meta, sums: &[PointSummary]) -> String {
    let (keys, rows) = table(meta, sums);
    let mut h = String::from(
        "<h2>Summary</h2>\n<p>Rates with their 95 % Wilson intervals; click a column to sort.</p>\n<table id=\"summary\"><thead><tr><th>point</th>",
    );
    for k in &keys {
        h.push_str(&format!("<th><code>{}</code></th>", escape(k)));
    }
    for c in TABLE_COLUMNS {
        h.push_str(&format!("<th>{}</th>", escape(c)));
    }
    h.push_str("</tr></thead><tbody>\n");
    for (p, cells) in sums.iter().zip(rows) {
        let bad = p.successes < p.batch.runs || p.runs_with_contact > 0;
        h.push_str(&format!(
            "<tr{}><td>{}</td>",
            if bad { " class=\"bad\"" } else { "" },
            p.point
        ));
        for c in cells {
            h.push_str(&format!("<td>{}</td>", escape(&c)));
        }
        h.push_str("</tr>\n");
    }
    h.push_str("</tbody></table>\n");
    h
}

fn recordings_section(recordings: &[RecordingLink]) -> String {
    let mut h = String::from("<h2>Recordings of failing or touching runs</h2>\n");
    if recordings.is_empty() {
        h.push_str("<p>None: no run failed or touched, or none was recorded (<code>--record-failures 0</code>, or <code>merge</code> without <code>--study</code>).</p>\n");
        return h;
    }
    h.push_str(
        "<p id=\"how\">Open a recording in the Rerun web viewer with <code>rescue-sim view DIR --web</code> \
         (DIR is this page's folder), or natively with <code>rerun FILE</code>.</p>\n\
         <table id=\"recordings\"><thead><tr><th>point</th><th>seed</th><th>what happened</th><th>recording</th></tr></thead><tbody>\n",
    );
    for r in recordings {
        let link = match &r.file {
            Some(f) => {
                let f = escape(f);
                format!("<a class=\"rrd\" href=\"{f}\" data-rrd=\"{f}\">{f}</a>")
            }
            None => "-".into(),
        };
        h.push_str(&format!(
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{link}</td></tr>\n",
            r.point,
            r.seed,
            escape(&r.note)
        ));
    }
    h.push_str("</tbody></table>\n");
    h
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn escapes_markup() {
        assert_eq!(
            escape("<a href=\"x\">&'"),
            "&lt;a href=&quot;x&quot;&gt;&amp;&#39;"
        );
    }
}
