//! `--web`: the Rerun web viewer served on this machine (`rescue-sim view`, `run`, `demo`).
//!
//! Built without the `web` feature, `--web` is refused with exit 2 and the reason.

use std::net::{IpAddr, Ipv4Addr};
use std::path::PathBuf;

use anyhow::bail;
use clap::Args;

/// Where and how to serve the web viewer.
#[derive(Debug, Clone, Default, Args)]
pub struct WebArgs {
    /// Serve the Rerun web viewer (bundled, offline) and print the URL to open; Ctrl-C stops.
    #[arg(long, help_heading = "Web viewer")]
    pub web: bool,
    /// Address to serve on (default 127.0.0.1, this machine only). There is no
    /// authentication: with another address anyone who reaches it can watch.
    #[arg(long, value_name = "IP", requires = "web", help_heading = "Web viewer")]
    pub bind: Option<IpAddr>,
    /// Port of the web page (default: a free one).
    #[arg(
        long,
        value_name = "PORT",
        requires = "web",
        help_heading = "Web viewer"
    )]
    pub web_port: Option<u16>,
}

/// The gRPC server's memory limit unless `--server-memory-limit` is given (Rerun's default).
pub const SERVER_MEMORY_LIMIT: &str = "25%";

/// What a live stream (`run --web`) adds: Rerun's gRPC server, which the viewer reads.
#[derive(Debug, Clone, Args)]
pub struct LiveArgs {
    /// Port of the gRPC server that streams the run to the viewer (default: a free one).
    #[arg(
        long,
        value_name = "PORT",
        requires = "web",
        help_heading = "Web viewer"
    )]
    pub grpc_port: Option<u16>,
    /// How much of the stream the gRPC server keeps in memory for viewers that connect late
    /// (as Rerun names it: "25%" of the machine's memory, "2GB", ...); beyond it the oldest
    /// data is dropped (the map and the plans, logged as static, never are).
    #[arg(long, value_name = "LIMIT", default_value = SERVER_MEMORY_LIMIT, requires = "web", help_heading = "Web viewer")]
    pub server_memory_limit: String,
}

impl Default for LiveArgs {
    fn default() -> Self {
        Self {
            grpc_port: None,
            server_memory_limit: SERVER_MEMORY_LIMIT.into(),
        }
    }
}

impl WebArgs {
    /// The address to bind.
    pub fn ip(&self) -> IpAddr {
        self.bind.unwrap_or(IpAddr::V4(Ipv4Addr::LOCALHOST))
    }

    /// Refuses `--web` in a build without the feature; warns about a non-loopback bind.
    pub fn check(&self) -> anyhow::Result<()> {
        if !self.web {
            return Ok(());
        }
        if !cfg!(feature = "web") {
            bail!("--web needs the web viewer, and this rescue-sim was built without it (`--no-default-features`); build it with the default features (feature `web`)");
        }
        if !self.ip().is_loopback() {
            eprintln!(
                "warning: serving on {} without authentication: anyone who can reach it can watch",
                self.ip()
            );
        }
        Ok(())
    }
}

/// What `view` shows in the browser.
pub enum Show {
    /// One recording.
    Recording(PathBuf),
    /// A study's folder.
    Folder(PathBuf),
}

#[cfg(feature = "web")]
mod serve {
    use super::*;
    use anyhow::Context;
    use rescue_sim::app::web::{check_port, free_port, host_of, Content, WebServer};
    use std::net::SocketAddr;
    use std::path::Path;

    /// Serves `show` until Ctrl-C.
    pub fn serve(show: Show, args: &WebArgs) -> anyhow::Result<()> {
        let cancel = crate::cli::interrupt::flag("the server stops");
        let content = match show {
            Show::Recording(p) => Content::Recording(p),
            Show::Folder(dir) => {
                let page = super::super::study::page_unless_written(&dir)?;
                Content::Folder { dir, page }
            }
        };
        let server = start(content, args)?;
        println!("serving the Rerun web viewer: open {}", server.url());
        println!("(Ctrl-C stops)");
        crate::cli::interrupt::wait(&cancel);
        server.stop();
        Ok(())
    }

    /// Starts the server on `args`' address.
    pub fn start(content: Content, args: &WebArgs) -> anyhow::Result<WebServer> {
        let addr = SocketAddr::new(args.ip(), args.web_port.unwrap_or(0));
        Ok(WebServer::start(content, addr)?)
    }

    /// A live stream for `run --web`: the recording stream (Rerun's gRPC server, and the file
    /// of `--save` beside it) and the web server whose page opens the viewer on it.
    pub fn live(
        web: &WebArgs,
        live: &LiveArgs,
        save: Option<&Path>,
    ) -> anyhow::Result<(rerun::RecordingStream, WebServer)> {
        let ip = web.ip();
        let limit = rerun::MemoryLimit::parse(&live.server_memory_limit)
            .map_err(|e| anyhow::anyhow!("--server-memory-limit: {e}"))?;
        let grpc_port = match live.grpc_port {
            Some(p) => p,
            None => free_port(ip)?,
        };
        let grpc = SocketAddr::new(ip, grpc_port);
        check_port(grpc)?;
        // The page's own origin, besides localhost which Rerun's server allows already.
        let web_port = match web.web_port {
            Some(p) => p,
            None => free_port(ip)?,
        };
        if web_port == grpc_port {
            anyhow::bail!("--web-port and --grpc-port must differ (both {grpc_port})");
        }
        let page = SocketAddr::new(ip, web_port);
        // The page's own origin, besides localhost which Rerun's server allows already; on an
        // address for other machines, the page by whatever name they reach it.
        let origin = if ip.is_loopback() {
            format!("http://{}", host_of(page))
        } else {
            format!("http://*:{web_port}")
        };
        let options = rerun::ServerOptions {
            memory_limit: limit,
            cors_allowed_origins: vec![origin],
            ..Default::default()
        };
        // Rerun parses "{ip}:{port}": an IPv6 address needs its brackets.
        let bind = match ip {
            IpAddr::V6(v6) => format!("[{v6}]"),
            IpAddr::V4(v4) => v4.to_string(),
        };
        let sink = rerun::grpc_server::GrpcServerSink::new(&bind, grpc_port, options)
            .context("starting Rerun's gRPC server")?;
        let builder = rerun::RecordingStreamBuilder::new("rescue-sim");
        let stream = match save {
            Some(path) => {
                super::super::viewer::check_folder(path)?;
                let file = rerun::sink::FileSink::new(path)
                    .with_context(|| format!("{}: cannot write the recording", path.display()))?;
                builder.set_sinks((sink, file))?
            }
            None => builder.set_sinks((sink,))?,
        };
        let server = WebServer::start(Content::Live(grpc.port()), page)?;
        Ok((stream, server))
    }
}

#[cfg(feature = "web")]
pub use serve::{live, serve};

/// Serves `show` until Ctrl-C (refused: this build has no web viewer).
#[cfg(not(feature = "web"))]
pub fn serve(_show: Show, args: &WebArgs) -> anyhow::Result<()> {
    args.check()
}
