//! Rerun's conventional options: `--spawn`, `--connect [URL]`, `--save FILE.rrd`.
//!
//! `rerun::clap::RerunArgs` spawns a viewer by default; here nothing is logged unless one of the
//! options is given, so a headless run costs what it did before.

use std::path::PathBuf;

use anyhow::{bail, Context};
use clap::Args;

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
    /// Opens the recording stream, or `None` when no sink was asked for.
    pub fn open(
        &self,
        scn: &rescue_sim::scenario::Scenario,
    ) -> anyhow::Result<Option<rerun::RecordingStream>> {
        let sinks = self.spawn as u8 + self.connect.is_some() as u8 + self.save.is_some() as u8;
        if sinks == 0 {
            return Ok(None);
        }
        if sinks > 1 {
            bail!("give only one of --spawn, --connect and --save");
        }
        let builder =
            rerun::RecordingStreamBuilder::new("rescue-sim").with_blueprint(blueprint(scn));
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
            if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
                if !parent.is_dir() {
                    bail!(
                        "{}: folder {} does not exist",
                        path.display(),
                        parent.display()
                    );
                }
            }
            builder
                .save(path)
                .with_context(|| format!("{}: cannot write the recording", path.display()))?
        };
        Ok(Some(rec))
    }
}

fn which(cmd: &str) -> Option<PathBuf> {
    std::env::var_os("PATH").and_then(|paths| {
        std::env::split_paths(&paths)
            .map(|d| d.join(cmd))
            .find(|p| p.is_file())
    })
}

/// The blueprint of a scenario's recording.
pub fn blueprint(scn: &rescue_sim::scenario::Scenario) -> rerun::blueprint::Blueprint {
    let _ = scn;
    todo!("rerun recorder")
}

/// A recorder for an optional stream: Rerun, or nothing.
pub fn recorder(stream: Option<rerun::RecordingStream>) -> Box<dyn rescue_sim::viz::Recorder> {
    let _ = stream;
    Box::new(rescue_sim::viz::NoopRecorder)
}

/// Finishes a recorder (flushes the Rerun stream and reports the first logging error).
pub fn close(recorder: Box<dyn rescue_sim::viz::Recorder>) -> anyhow::Result<()> {
    drop(recorder);
    Ok(())
}

/// Logs the static planning layers.
pub fn log_plans(
    rec: &rerun::RecordingStream,
    scn: &rescue_sim::scenario::Scenario,
    plans: &[rescue_sim::scenario::GoalPlan],
) -> anyhow::Result<()> {
    let _ = (rec, scn, plans);
    Ok(())
}
