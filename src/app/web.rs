//! The Rerun web viewer served locally: `rescue-sim view FILE.rrd --web`, `view DIR --web`,
//! `run --web` and `demo --web`.
//!
//! One HTTP server (tiny_http, the server rerun's own `re_web_viewer_server` uses) serves
//!
//! - the Wasm viewer that the `re_web_viewer_server` crate bundles, under `/viewer/` (its
//!   page loads its script and its `.wasm` by relative paths, so it works below a prefix);
//! - what is shown: one recording under `/recordings/NAME.rrd`, a folder's files (a study's
//!   `index.html`, plots and `recordings/`) at `/`, or nothing of its own for a live gRPC stream;
//! - `/`: the viewer opened on the recording (`/viewer/?url=...`), the folder's page, or the
//!   viewer opened on the live stream.
//!
//! Files are read from disk per request; recordings carry `Access-Control-Allow-Origin: *` so
//! that a viewer served elsewhere can open them too. Nothing is downloaded at run time. There
//! is no authentication: the server binds 127.0.0.1 unless told otherwise, and bound there it
//! answers only requests that name it by a loopback name (no DNS rebinding).

use std::fs::File;
use std::io::Cursor;
use std::net::{IpAddr, Ipv4Addr, SocketAddr, TcpListener};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::Duration;

use percent_encoding::{percent_decode_str, utf8_percent_encode, AsciiSet, NON_ALPHANUMERIC};
use re_web_viewer_server::WebViewerData;
use tiny_http::{Header, Method, Request, Response, StatusCode};

use super::recording::{check_recording, NotARecording};

/// Threads answering requests: the page loads a few files at once, one of them 42 MB.
const WORKERS: usize = 4;

/// How often an idle worker looks at the stop flag.
const POLL: Duration = Duration::from_millis(100);

/// What the server shows.
#[derive(Debug, Clone)]
pub enum Content {
    /// One recording file; `/` opens the viewer on it.
    Recording(PathBuf),
    /// A folder (a study's `--out`); `/` is its page, its files are served beside it.
    Folder {
        /// The folder.
        dir: PathBuf,
        /// The page at `/` when the folder has no `index.html` of its own.
        page: Option<String>,
    },
    /// A live stream from Rerun's gRPC server on this port of the same host; `/` opens the
    /// viewer on `rerun+http://HOST:PORT/proxy`, HOST as the browser named this server.
    Live(u16),
}

/// What can go wrong when starting the server.
#[derive(Debug, thiserror::Error)]
pub enum WebError {
    /// The recording to serve is not one.
    #[error(transparent)]
    Recording(#[from] NotARecording),
    /// The folder to serve cannot be opened.
    #[error("{}: cannot open the folder: {problem}", path.display())]
    Folder {
        /// The path the user gave.
        path: PathBuf,
        /// Why.
        problem: String,
    },
    /// The address is taken or not ours.
    #[error("cannot listen on {addr}: {problem}")]
    Bind {
        /// The address.
        addr: SocketAddr,
        /// Why.
        problem: String,
    },
    /// The bundled viewer could not be read.
    #[error("the bundled web viewer: {0}")]
    Assets(String),
}

/// A free TCP port on `ip` (the OS picks it; it stays free until someone else takes it).
pub fn free_port(ip: IpAddr) -> Result<u16, WebError> {
    let addr = SocketAddr::new(ip, 0);
    TcpListener::bind(addr)
        .and_then(|l| l.local_addr())
        .map(|a| a.port())
        .map_err(|e| bind_error(addr, &e))
}

/// Checks that `addr` can be listened on now (for a server another crate binds later, such
/// as Rerun's gRPC server, whose own failure would only be logged).
pub fn check_port(addr: SocketAddr) -> Result<(), WebError> {
    TcpListener::bind(addr)
        .map(drop)
        .map_err(|e| bind_error(addr, &e))
}

fn bind_error(addr: SocketAddr, e: &std::io::Error) -> WebError {
    let problem = match e.kind() {
        std::io::ErrorKind::AddrInUse => format!("port {} is in use", addr.port()),
        std::io::ErrorKind::AddrNotAvailable => {
            format!("{} is not an address of this machine", addr.ip())
        }
        _ => e.to_string(),
    };
    WebError::Bind { addr, problem }
}

/// The HTTP server; it stops when dropped.
pub struct WebServer {
    inner: Arc<Inner>,
    workers: Vec<JoinHandle<()>>,
    addr: SocketAddr,
}

struct Inner {
    server: tiny_http::Server,
    /// The address listened on.
    addr: SocketAddr,
    viewer: WebViewerData,
    content: Content,
    /// The folder's canonical path (Content::Folder), to keep requests inside it.
    root: Option<PathBuf>,
    stop: AtomicBool,
}

impl WebServer {
    /// Checks `content`, binds `addr` (port 0: a free one) and starts answering.
    pub fn start(content: Content, addr: SocketAddr) -> Result<Self, WebError> {
        let root = match &content {
            Content::Recording(p) => {
                check_recording(p)?;
                None
            }
            Content::Folder { dir, .. } => {
                Some(dir.canonicalize().map_err(|e| WebError::Folder {
                    path: dir.clone(),
                    problem: e.to_string(),
                })?)
            }
            Content::Live(_) => None,
        };
        let viewer = WebViewerData::load(None).map_err(|e| WebError::Assets(e.to_string()))?;
        let listener = TcpListener::bind(addr).map_err(|e| bind_error(addr, &e))?;
        let addr = listener.local_addr().map_err(|e| bind_error(addr, &e))?;
        let server =
            tiny_http::Server::from_listener(listener, None).map_err(|e| WebError::Bind {
                addr,
                problem: e.to_string(),
            })?;
        let inner = Arc::new(Inner {
            server,
            addr,
            viewer,
            content,
            root,
            stop: AtomicBool::new(false),
        });
        let workers = (0..WORKERS)
            .map(|_| {
                let inner = inner.clone();
                std::thread::spawn(move || inner.serve())
            })
            .collect();
        Ok(Self {
            inner,
            workers,
            addr,
        })
    }

    /// The address listened on.
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// The page to open: `http://HOST:PORT/` (127.0.0.1 when bound to every address).
    pub fn url(&self) -> String {
        format!("http://{}/", host_of(self.addr))
    }

    /// The viewer opened on `data` (a URL the browser can reach).
    pub fn viewer_url(&self, data: &str) -> String {
        format!("{}viewer/?url={}", self.url(), encode(data))
    }

    /// Stops answering and waits for the workers.
    pub fn stop(mut self) {
        self.shutdown();
    }

    fn shutdown(&mut self) {
        self.inner.stop.store(true, Ordering::Release);
        self.inner.server.unblock();
        // The workers end at their next poll; one stuck writing to a client that stopped
        // reading (tiny_http sets no write timeout) must not hold up the exit: none is joined.
        self.workers.clear();
    }
}

impl Drop for WebServer {
    fn drop(&mut self) {
        self.shutdown();
    }
}

/// `ip:port` as a browser on this machine reaches it.
pub fn host_of(addr: SocketAddr) -> String {
    let ip = if addr.ip().is_unspecified() {
        IpAddr::V4(Ipv4Addr::LOCALHOST)
    } else {
        addr.ip()
    };
    SocketAddr::new(ip, addr.port()).to_string()
}

/// A query value: the unreserved characters and `:` and `/` stay (so that a URL in a URL
/// stays readable); `+`, `&`, `=`, `%`, `?` and the rest are escaped.
const QUERY: &AsciiSet = &SEGMENT.remove(b':').remove(b'/');

fn encode(s: &str) -> String {
    utf8_percent_encode(s, QUERY).to_string()
}

/// A URL path segment: the unreserved characters of RFC 3986 stay as they are.
const SEGMENT: &AsciiSet = &NON_ALPHANUMERIC
    .remove(b'-')
    .remove(b'.')
    .remove(b'_')
    .remove(b'~');

fn encode_segment(s: &str) -> String {
    utf8_percent_encode(s, SEGMENT).to_string()
}

fn header(name: &str, value: &str) -> Header {
    Header::from_bytes(name.as_bytes(), value.as_bytes()).expect("ASCII header")
}

fn mime_of(path: &str) -> &'static str {
    match path.rsplit('.').next().unwrap_or("") {
        "html" => "text/html; charset=utf-8",
        "js" => "text/javascript",
        "wasm" => "application/wasm",
        "png" => "image/png",
        "ico" => "image/x-icon",
        "svg" => "image/svg+xml",
        "css" => "text/css",
        "json" => "application/json",
        "jsonl" => "application/jsonl",
        "csv" => "text/csv; charset=utf-8",
        "md" | "txt" => "text/plain; charset=utf-8",
        "toml" => "text/plain; charset=utf-8",
        _ => "application/octet-stream",
    }
}

impl Inner {
    fn serve(&self) {
        while !self.stop.load(Ordering::Acquire) {
            match self.server.recv_timeout(POLL) {
                Ok(Some(req)) => {
                    // A browser that goes away mid-answer is no error of ours.
                    let _ = self.answer(req);
                }
                Ok(None) => {}
                Err(_) => std::thread::sleep(POLL),
            }
        }
    }

    fn answer(&self, req: Request) -> std::io::Result<()> {
        // Bound to the loopback, only a page of this machine's own names may talk to it: a
        // page of another site whose name was rebound to 127.0.0.1 sends its own Host.
        if self.addr.ip().is_loopback() && !loopback_host(&req) {
            return req.respond(Response::empty(403));
        }
        if *req.method() == Method::Options {
            return req.respond(cors(Response::empty(204)));
        }
        if !matches!(req.method(), Method::Get | Method::Head) {
            return req.respond(Response::empty(405));
        }
        let url = req.url().to_string();
        let (path, query) = url.split_once('?').unwrap_or((&url, ""));
        if let Some(asset) = path.strip_prefix("/viewer/") {
            return self.viewer_asset(req, asset);
        }
        match path {
            "/viewer" if query.bytes().all(|b| b.is_ascii_graphic()) => {
                redirect(req, &format!("/viewer/?{query}"))
            }
            "/viewer" => req.respond(Response::empty(400)),
            "/signed-in" => bytes(req, "text/html", self.viewer.signed_in_html()),
            "/signed-out" => bytes(req, "text/html", self.viewer.signed_out_html()),
            "/favicon.ico" => bytes(req, "image/x-icon", self.viewer.favicon()),
            _ => self.content(req, path),
        }
    }

    fn viewer_asset(&self, req: Request, asset: &str) -> std::io::Result<()> {
        let v = &self.viewer;
        let (mime, data): (&str, &[u8]) = match asset {
            "" | "index.html" => ("text/html", v.index_html()),
            "favicon.ico" => ("image/x-icon", v.favicon()),
            "apple-touch-icon.png" => ("image/png", v.apple_touch_icon()),
            "sw.js" => ("text/javascript", v.sw_js()),
            "re_viewer.js" => ("text/javascript", v.viewer_js()),
            "re_viewer_bg.wasm" => ("application/wasm", v.viewer_wasm()),
            _ => return req.respond(Response::empty(404)),
        };
        bytes(req, mime, data)
    }

    fn content(&self, req: Request, path: &str) -> std::io::Result<()> {
        match &self.content {
            Content::Recording(file) => {
                let name = file_name(file);
                if path == "/" {
                    let data = format!(
                        "http://{}/recordings/{}",
                        request_host(&req, self.addr),
                        encode_segment(&name)
                    );
                    redirect(req, &format!("/viewer/?url={}", encode(&data)))
                } else if decode(path).as_deref() == Some(&format!("/recordings/{name}")) {
                    send_file(req, file)
                } else {
                    req.respond(Response::empty(404))
                }
            }
            Content::Live(grpc_port) => {
                if path == "/" {
                    let host = request_host(&req, self.addr);
                    let name = host_name(&host);
                    let stream = format!("rerun+http://{name}:{grpc_port}/proxy");
                    redirect(req, &format!("/viewer/?url={}", encode(&stream)))
                } else {
                    req.respond(Response::empty(404))
                }
            }
            Content::Folder { page, .. } => {
                let root = self.root.as_ref().expect("a folder has a root");
                if path == "/" || path == "/index.html" {
                    let index = root.join("index.html");
                    if index.is_file() {
                        return send_file(req, &index);
                    }
                    if let Some(p) = page {
                        return bytes(req, "text/html; charset=utf-8", p.as_bytes());
                    }
                }
                match inside(root, path) {
                    Some(f) => send_file(req, &f),
                    None => req.respond(Response::empty(404)),
                }
            }
        }
    }
}

fn file_name(p: &Path) -> String {
    p.file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "recording.rrd".into())
}

fn decode(path: &str) -> Option<String> {
    percent_decode_str(path)
        .decode_utf8()
        .ok()
        .map(|s| s.into_owned())
}

/// The file of the folder that `path` (a URL path) names, if it is one: no `..`, no hidden
/// component, no symbolic link out of the folder.
fn inside(root: &Path, path: &str) -> Option<PathBuf> {
    let rel = decode(path)?;
    let mut p = root.to_path_buf();
    for part in rel.split('/').filter(|s| !s.is_empty()) {
        if part.starts_with('.') || part.contains('\\') {
            return None;
        }
        p.push(part);
    }
    let real = p.canonicalize().ok()?;
    (real.starts_with(root) && real.is_file()).then_some(real)
}

/// The Host header the browser sent (so that a redirect works from another machine too), or
/// the address listened on.
fn request_host(req: &Request, addr: SocketAddr) -> String {
    host_header(req).unwrap_or_else(|| host_of(addr))
}

fn host_header(req: &Request) -> Option<String> {
    req.headers()
        .iter()
        .find(|h| h.field.equiv("Host"))
        .map(|h| h.value.as_str().to_string())
        .filter(|h| !h.is_empty() && h.bytes().all(|b| b.is_ascii_graphic()))
}

/// The name part of `host[:port]` (`[::1]` kept in its brackets).
fn host_name(host: &str) -> &str {
    if host.starts_with('[') {
        host.find(']').map_or(host, |e| &host[..=e])
    } else {
        host.split(':').next().unwrap_or(host)
    }
}

/// Is the request's Host one of this machine's loopback names (or absent, as from a plain
/// HTTP/1.0 tool)?
fn loopback_host(req: &Request) -> bool {
    match host_header(req) {
        None => true,
        Some(h) => matches!(host_name(&h), "127.0.0.1" | "localhost" | "[::1]"),
    }
}

fn cors<R: std::io::Read>(r: Response<R>) -> Response<R> {
    r.with_header(header("Access-Control-Allow-Origin", "*"))
        .with_header(header("Access-Control-Allow-Methods", "GET, HEAD, OPTIONS"))
        .with_header(header("Access-Control-Allow-Headers", "*"))
}

fn redirect(req: Request, to: &str) -> std::io::Result<()> {
    req.respond(Response::empty(302).with_header(header("Location", to)))
}

fn bytes(req: Request, mime: &str, data: &[u8]) -> std::io::Result<()> {
    let r = Response::new(
        StatusCode(200),
        vec![
            header("Content-Type", mime),
            // The viewer's page reads the size of the chunked .wasm from this header.
            header("rerun-final-length", &data.len().to_string()),
            header("Cache-Control", "no-cache"),
        ],
        Cursor::new(data),
        Some(data.len()),
        None,
    );
    req.respond(r)
}

fn send_file(req: Request, path: &Path) -> std::io::Result<()> {
    match File::open(path) {
        Ok(f) => {
            let len = f.metadata().map(|m| m.len() as usize).ok();
            let name = path.to_string_lossy();
            let r = Response::new(
                StatusCode(200),
                vec![
                    header("Content-Type", mime_of(&name)),
                    header("Cache-Control", "no-cache"),
                ],
                f,
                len,
                None,
            );
            // Recordings may be opened by a viewer served elsewhere; nothing else is shared.
            if name.ends_with(".rrd") {
                req.respond(cors(r))
            } else {
                req.respond(r)
            }
        }
        Err(_) => req.respond(Response::empty(404)),
    }
}
