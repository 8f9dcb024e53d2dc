//! Rerun's conventional options: `--spawn`, `--connect [URL]`, `--save FILE.rrd`.
//!
//! `rerun::clap::RerunArgs` spawns a viewer by default; here nothing is logged unless one of the
//! options is given, so a headless run costs what it did before.

use std::path::PathBuf;

use anyhow::{bail, Context};
use clap::Args;
use rescue_sim::plans::{GoalPlan, Plans};
use rescue_sim::scenario::Scenario;
use rescue_sim::viz::rerun_recorder::{self, blueprint, RerunRecorder};
use rescue_sim::viz::{NoopRecorder, Recorder};

/// Where to stream the recording.
#[derive(Debug, Clone, Default, Args)]
pub struct ViewerArgs {
    /// Start a Rerun viewer and stream to it (needs the `rerun` command:
    /// `pip install rerun-sdk==0.36.3`).
    #[arg(long, help_heading = "Rerun viewer")]
    pub spawn: bool,
    /// Stream to a running Rerun viewer; URL defaults to rerun+http://127.0.0.1:9876/proxy.
    #[arg(long, value_name = "URL", num_args = 0..=1, default_missing_value = "", help_heading = "Rerun viewer")]
    pub connect: Option<String>,
    /// Save the recording to an .rrd file (open it with `rerun FILE.rrd`).
    #[arg(long, value_name = "FILE.rrd", help_heading = "Rerun viewer")]
    pub save: Option<PathBuf>,
}

impl ViewerArgs {
    /// Opens the recording stream, or `None` when no sink was asked for. The blueprint goes
    /// out with the scene (`RerunRecorder`) or with the plans (`log_plans`).
    pub fn open(&self) -> anyhow::Result<Option<rerun::RecordingStream>> {
        let sinks = self.spawn as u8 + self.connect.is_some() as u8 + self.save.is_some() as u8;
        if sinks == 0 {
            return Ok(None);
        }
        if sinks > 1 {
            bail!("give only one of --spawn, --connect and --save");
        }
        let builder = rerun::RecordingStreamBuilder::new("rescue-sim");
        let rec = if self.spawn {
            if which("rerun").is_none() {
                bail!("--spawn needs the Rerun viewer, and no `rerun` command is on PATH; install it with: pip install rerun-sdk==0.36.3");
            }
            builder
                .spawn()
                .context("could not start the Rerun viewer")?
        } else if let Some(url) = &self.connect {
            let url = if url.is_empty() {
                rerun::DEFAULT_CONNECT_URL.to_string()
            } else {
                url.clone()
            };
            builder
                .connect_grpc_opts(url.clone())
                .with_context(|| format!("could not connect to a Rerun viewer at {url}"))?
        } else {
            let path = self.save.as_ref().expect("one sink");
            check_folder(path)?;
            builder
                .save(path)
                .with_context(|| format!("{}: cannot write the recording", path.display()))?
        };
        Ok(Some(rec))
    }
}

/// Refuses a recording path whose folder does not exist (before a mission is run for it).
pub fn check_folder(path: &std::path::Path) -> anyhow::Result<()> {
    if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
        if !parent.is_dir() {
            bail!(
                "{}: folder {} does not exist",
                path.display(),
                parent.display()
            );
        }
    }
    Ok(())
}

/// The `rerun` command, if it is on PATH.
pub fn which(cmd: &str) -> Option<PathBuf> {
    std::env::var_os("PATH").and_then(|paths| {
        std::env::split_paths(&paths)
            .map(|d| d.join(cmd))
            .find(|p| p.is_file())
    })
}

/// Where a mission's state goes: a Rerun stream, or nowhere.
pub enum Sink {
    /// Headless.
    None(NoopRecorder),
    /// A Rerun viewer or file.
    Rerun(Box<RerunRecorder>),
}

impl Sink {
    /// The recorder to hand to the mission.
    pub fn recorder(&mut self) -> &mut dyn Recorder {
        match self {
            Sink::None(n) => n,
            Sink::Rerun(r) => r.as_mut(),
        }
    }

    /// Flushes the stream and drops it (finishing an .rrd file), reporting the first logging
    /// error.
    pub fn close(self) -> anyhow::Result<()> {
        if let Sink::Rerun(mut r) = self {
            let err = r.take_error();
            let flush = r.stream().flush_blocking();
            drop(r);
            if let Some(e) = err {
                return Err(anyhow::anyhow!("logging to Rerun failed: {e}"));
            }
            flush.context("flushing the Rerun recording failed")?;
        }
        Ok(())
    }
}

/// A sink for an optional stream.
pub fn sink(stream: Option<rerun::RecordingStream>) -> Sink {
    match stream {
        Some(rec) => Sink::Rerun(Box::new(RerunRecorder::new(rec))),
        None => Sink::None(NoopRecorder),
    }
}

/// Logs the static planning layers and the blueprint (for `rescue-sim plan`).
pub fn log_plans(
    rec: &rerun::RecordingStream,
    scn: &Scenario,
    plans: Vec<std::sync::Arc<GoalPlan>>,
) -> anyhow::Result<()> {
    let (victims, exits): (Vec<_>, Vec<_>) = plans
        .into_iter()
        .partition(|p| scn.victims.iter().any(|v| v.name == p.name));
    let plans = Plans { victims, exits };
    blueprint(scn)
        .send(rec)
        .context("sending the blueprint to Rerun failed")?;
    rerun_recorder::log_plans(rec, scn, &plans).context("logging to Rerun failed")?;
    rec.flush_blocking()
        .context("flushing the Rerun recording failed")?;
    Ok(())
}
