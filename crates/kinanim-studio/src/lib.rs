//! kinanim studio: a local web app served by kinanim itself on 127.0.0.1, opened in any
//! browser; nothing is fetched from or sent to the network.
//!
//! This first part serves the folder the user named and a video's frames: the page and its
//! script are compiled into the binary; `GET /api/files` lists the folder's videos and trial
//! files, `GET /api/video?path=P` a video's size, rate and frame count, `GET
//! /api/frame?path=P&index=N` frame N as JPEG (every frame decoded once, in order, and kept,
//! so stepping back is instant). Only files inside the folder are served: a path with `..`, an
//! absolute path, or a link leading outside is refused (403). A request the server cannot parse
//! is answered 400 and the server goes on. It binds 127.0.0.1 unless told otherwise, and a
//! non-loopback address only when allowed explicitly (`--host` on the command line).
//!
//! The server is tiny_http: small, synchronous (no async runtime for one user's browser), and
//! well kept; a few worker threads answer requests while a video decodes.

use std::collections::HashMap;
use std::net::{IpAddr, SocketAddr};
use std::path::{Component, Path, PathBuf};
use std::sync::{Arc, Condvar, Mutex};

const INDEX: &str = include_str!("app/index.html");
const SCRIPT: &str = include_str!("app/studio.js");
const STYLE: &str = include_str!("app/studio.css");

/// JPEG quality of the frames served.
const JPEG_QUALITY: u8 = 90;

/// What can stop the studio from starting.
#[derive(Debug, thiserror::Error)]
pub enum StudioError {
    /// The folder to serve is missing or not a folder.
    #[error("{path}: {message}")]
    Root { path: PathBuf, message: String },
    /// A non-loopback address without permission.
    #[error("{host}: the studio listens on this machine only (127.0.0.1 or ::1); give --host {host} to listen there")]
    NotLoopback { host: IpAddr },
    /// The address could not be bound.
    #[error("{addr}: cannot listen: {message}")]
    Bind { addr: SocketAddr, message: String },
}

/// Where and what the studio serves.
#[derive(Clone, Debug, PartialEq)]
pub struct StudioOptions {
    /// The folder served: nothing outside it is readable through the studio.
    pub root: PathBuf,
    /// A file inside it to open first (a video), relative to `root`.
    pub open: Option<PathBuf>,
    pub host: IpAddr,
    /// 0: any free port.
    pub port: u16,
    /// Whether `host` may be a non-loopback address.
    pub allow_remote: bool,
}

/// A running studio.
pub struct Studio {
    server: Arc<tiny_http::Server>,
    state: Arc<State>,
    addr: SocketAddr,
}

struct State {
    root: PathBuf,
    open: Option<String>,
    videos: Mutex<HashMap<PathBuf, Arc<VideoFrames>>>,
}

impl Studio {
    /// Binds the address; nothing is served until [`Studio::serve`].
    pub fn start(o: &StudioOptions) -> Result<Studio, StudioError> {
        if !o.host.is_loopback() && !o.allow_remote {
            return Err(StudioError::NotLoopback { host: o.host });
        }
        let root_err = |message: String| StudioError::Root { path: o.root.clone(), message };
        let root = std::fs::canonicalize(&o.root).map_err(|e| root_err(e.to_string()))?;
        if !root.is_dir() {
            return Err(root_err("not a folder".into()));
        }
        let open = match &o.open {
            Some(rel) => Some(
                relative_name(&root, &root.join(rel))
                    .ok_or_else(|| root_err(format!("{} is not inside it", rel.display())))?,
            ),
            None => None,
        };
        let want = SocketAddr::new(o.host, o.port);
        let server =
            tiny_http::Server::http(want).map_err(|e| StudioError::Bind { addr: want, message: e.to_string() })?;
        let addr = server.server_addr().to_ip().unwrap_or(want);
        let state = Arc::new(State { root, open, videos: Mutex::new(HashMap::new()) });
        Ok(Studio { server: Arc::new(server), state, addr })
    }

    /// The address it listens on.
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// The page's address.
    pub fn url(&self) -> String {
        format!("http://{}/", self.addr)
    }

    /// The folder it serves.
    pub fn root(&self) -> &Path {
        &self.state.root
    }

    /// Answers requests until the process ends: a few worker threads, so a frame waiting for
    /// its decoding holds no other request.
    pub fn serve(self) {
        let workers: Vec<_> = (0..4)
            .map(|_| {
                let (server, state) = (Arc::clone(&self.server), Arc::clone(&self.state));
                std::thread::spawn(move || {
                    while let Ok(request) = server.recv() {
                        handle(&state, request);
                    }
                })
            })
            .collect();
        for w in workers {
            let _ = w.join();
        }
    }
}

/// `path` relative to `root` with `/` between its parts, if it is inside.
fn relative_name(root: &Path, path: &Path) -> Option<String> {
    let canonical = std::fs::canonicalize(path).ok()?;
    let rel = canonical.strip_prefix(root).ok()?;
    let parts: Vec<String> = rel.components().map(|c| c.as_os_str().to_string_lossy().into_owned()).collect();
    Some(parts.join("/"))
}

/// A reply: status, content type, body.
type Reply = (u16, &'static str, Vec<u8>);

/// The largest project the page may send.
const MAX_BODY: u64 = 16 << 20;

fn handle(state: &State, mut request: tiny_http::Request) {
    let mut body = Vec::new();
    if matches!(request.method(), tiny_http::Method::Put | tiny_http::Method::Post) {
        use std::io::Read as _;
        let read = request.as_reader().take(MAX_BODY + 1).read_to_end(&mut body);
        if read.is_err() || body.len() as u64 > MAX_BODY {
            let _ = request.respond(
                tiny_http::Response::from_string("the body is unreadable or over 16 MiB\n").with_status_code(413),
            );
            return;
        }
    }
    let reply = route(state, request.method(), request.url(), &body);
    let (status, kind, body) = reply;
    let mut response = tiny_http::Response::from_data(body).with_status_code(status);
    for (name, value) in [
        ("Content-Type", kind),
        ("Cache-Control", "no-store"),
        // The page loads nothing from anywhere else.
        (
            "Content-Security-Policy",
            "default-src 'self'; img-src 'self' blob: data:; style-src 'self'; script-src 'self'",
        ),
        ("X-Content-Type-Options", "nosniff"),
    ] {
        if let Ok(h) = tiny_http::Header::from_bytes(name.as_bytes(), value.as_bytes()) {
            response.add_header(h);
        }
    }
    // The browser may have gone: nothing to do about it.
    let _ = request.respond(response);
}

fn text(status: u16, message: impl Into<String>) -> Reply {
    let mut body = message.into().into_bytes();
    body.push(b'\n');
    (status, "text/plain; charset=utf-8", body)
}

fn json(value: &serde_json::Value) -> Reply {
    (200, "application/json", serde_json::to_vec(value).unwrap_or_default())
}

fn route(state: &State, method: &tiny_http::Method, url: &str, body: &[u8]) -> Reply {
    let (path, query) = url.split_once('?').unwrap_or((url, ""));
    let put = *method == tiny_http::Method::Put;
    let post = *method == tiny_http::Method::Post;
    let get = *method == tiny_http::Method::Get || *method == tiny_http::Method::Head;
    if !(get || (put && path == "/api/project") || (post && path == "/api/track")) {
        return text(
            405,
            format!("{method} {path}: the studio answers GET, PUT of a project and POST of clicks to track"),
        );
    }
    let Some(query) = parse_query(query) else { return text(400, "the query is not percent-encoded UTF-8") };
    let param = |name: &str| query.iter().find(|(k, _)| k == name).map(|(_, v)| v.as_str());
    match path {
        "/api/model" => {
            let name = param("name").unwrap_or("arm5");
            // A built-in model, or a TOML model file inside the folder.
            let spec = if name.eq_ignore_ascii_case("arm5") || name.eq_ignore_ascii_case("ball") {
                name.to_string()
            } else {
                match resolve(&state.root, name) {
                    Ok(f) => f.display().to_string(),
                    Err(reply) => return reply,
                }
            };
            match kinanim_kinematics::model::Model::load(&spec) {
                Ok(m) => json(&serde_json::json!({ "name": name, "markers": m.chain })),
                Err(e) => text(422, e.to_string()),
            }
        }
        "/api/track" => {
            let Some(rel) = param("path") else { return text(400, "give ?path=VIDEO") };
            let video = match resolve(&state.root, rel) {
                Ok(f) => f,
                Err(reply) => return reply,
            };
            let clicks: TrackRequest = match serde_json::from_slice(body) {
                Ok(c) => c,
                Err(e) => return text(400, format!("the clicks: {e}")),
            };
            match track_from_clicks(&video, clicks) {
                Ok(v) => json(&v),
                Err(e) => text(422, e),
            }
        }
        "/api/project" => {
            let Some(rel) = param("path") else { return text(400, "give ?path=VIDEO") };
            let video = match resolve(&state.root, rel) {
                Ok(f) => f,
                Err(reply) => return reply,
            };
            let mut name = video.clone().into_os_string();
            name.push(".kinanim.json");
            let file = PathBuf::from(name);
            if put {
                let project: Project = match serde_json::from_slice(body) {
                    Ok(p) => p,
                    Err(e) => return text(400, format!("the project: {e}")),
                };
                let report = match project.check() {
                    Ok(r) => r,
                    Err(e) => return text(400, format!("the project: {e}")),
                };
                let Ok(mut bytes) = serde_json::to_vec_pretty(&project) else {
                    return text(500, "the project cannot be written");
                };
                bytes.push(b'\n');
                if let Err(e) = kinanim_io::write_atomic(&file, &bytes) {
                    return text(500, e.to_string());
                }
                // What the calibration gives: its scale and uncertainty, for the page to show.
                json(&serde_json::json!({ "saved": true, "calibration": report }))
            } else {
                match std::fs::read(&file) {
                    Ok(bytes) => (200, "application/json", bytes),
                    // No project yet: `null`, not an error.
                    Err(e) if e.kind() == std::io::ErrorKind::NotFound => (200, "application/json", b"null".to_vec()),
                    Err(e) => text(500, format!("{}: {e}", file.display())),
                }
            }
        }
        "/" | "/index.html" => (200, "text/html; charset=utf-8", INDEX.as_bytes().to_vec()),
        "/studio.js" => (200, "text/javascript; charset=utf-8", SCRIPT.as_bytes().to_vec()),
        "/studio.css" => (200, "text/css; charset=utf-8", STYLE.as_bytes().to_vec()),
        "/api/files" => json(
            &serde_json::json!({ "root": state.root.display().to_string(), "open": state.open, "files": list(&state.root) }),
        ),
        "/api/video" => {
            let Some(rel) = param("path") else { return text(400, "give ?path=FILE") };
            let video = match video_at(state, rel) {
                Ok(v) => v,
                Err(reply) => return reply,
            };
            // The size is the decoded frames'.
            match video.size() {
                Ok((width, height)) => json(&serde_json::json!({
                    "path": rel,
                    "width": width,
                    "height": height,
                    "rate_hz": video.info.rate_hz,
                    "frames": video.info.frames,
                })),
                Err(FrameError::Past(_)) => text(422, format!("{rel}: no frame could be decoded")),
                Err(FrameError::Decode(e)) => text(422, e),
            }
        }
        "/api/frame" => {
            let (Some(rel), Some(index)) = (param("path"), param("index")) else {
                return text(400, "give ?path=FILE&index=N");
            };
            let Ok(index) = index.parse::<usize>() else {
                return text(400, format!("index {index:?}: expected a frame number from 0"));
            };
            let video = match video_at(state, rel) {
                Ok(v) => v,
                Err(reply) => return reply,
            };
            match video.frame(index) {
                Ok(jpeg) => (200, "image/jpeg", jpeg),
                Err(FrameError::Past(n)) => text(404, format!("frame {index}: the video has {n} frames")),
                Err(FrameError::Decode(e)) => text(422, e),
            }
        }
        _ => text(404, format!("{path}: no such page")),
    }
}

/// A project: the markers digitized on one video, saved beside it as `VIDEO.kinanim.json`.
///
/// ```text
/// { "kinanim_project": 1, "video": file name, "model": "arm5" or a TOML model's path,
///   "markers": [names], "samples": { name: [[frame, u_px, v_px, "manual" | "tracked"], …] } }
/// ```
/// Pixels are the video's: u right, v down, the top-left pixel's centre at (0, 0).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Project {
    pub kinanim_project: u32,
    pub video: String,
    pub model: String,
    pub markers: Vec<String>,
    pub samples: std::collections::BTreeMap<String, Vec<(u64, f64, f64, String)>>,
    /// The plane's calibration, as PLANE.json holds it (`kinanim track --calibration` reads
    /// that file's fields).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub calibration: Option<kinanim_video::plane::PlaneFile>,
}

impl Project {
    /// Whether it is one this studio writes: version 1, a calibration that calibrates, known
    /// markers, finite pixels, one sample per marker and frame, a known provenance. Returns
    /// what the calibration reports (its scale and uncertainty), if it has one.
    pub fn check(&self) -> Result<Option<kinanim_video::plane::CalibrationReport>, String> {
        if self.kinanim_project != 1 {
            return Err(format!("kinanim_project {}: this studio reads version 1", self.kinanim_project));
        }
        let report = match &self.calibration {
            Some(c) => Some(c.calibration().map_err(|e| format!("the calibration: {e}"))?.1),
            None => None,
        };
        for (name, samples) in &self.samples {
            if !self.markers.contains(name) {
                return Err(format!("samples of {name:?}, which is not one of the markers"));
            }
            let mut frames = std::collections::BTreeSet::new();
            for (frame, u, v, src) in samples {
                if !(u.is_finite() && v.is_finite()) {
                    return Err(format!("{name}, frame {frame}: the pixel must be two numbers"));
                }
                if !matches!(src.as_str(), "manual" | "tracked") {
                    return Err(format!("{name}, frame {frame}: {src:?} is neither manual nor tracked"));
                }
                if !frames.insert(*frame) {
                    return Err(format!("{name}: frame {frame} twice"));
                }
            }
        }
        Ok(report)
    }
}

/// What the page sends to track from: its markers in order and their clicks on one frame
/// (`[name, frame, u_px, v_px]`).
#[derive(Debug, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct TrackRequest {
    markers: Vec<String>,
    clicks: Vec<(String, usize, f64, f64)>,
}

/// `kinanim track`'s defaults (white markers of 1.5–25 px radius, an orange ball, the frame's
/// width twice a second at most) from the clicks: per marker `[frame, u_px, v_px, quality]`
/// where tracked.
fn track_from_clicks(video: &Path, r: TrackRequest) -> Result<serde_json::Value, String> {
    use kinanim_video::detect::{DetectOptions, BALL_ORANGE};
    if r.markers.is_empty()
        || r.clicks.iter().any(|c| !(r.markers.contains(&c.0) && c.2.is_finite() && c.3.is_finite()))
    {
        return Err("give the markers and, for each, a click on the frame (name, frame, u, v)".into());
    }
    let o = kinanim_video::VideoOptions {
        source: Default::default(),
        markers: DetectOptions::default(),
        ball: Some(DetectOptions::ball(BALL_ORANGE)),
        names: r.markers.clone(),
        start: kinanim_video::track::Start::Clicks(r.clicks),
        max_speed_px_per_s: None,
        allow_vfr: true,
        look_everywhere: false,
    };
    let t = kinanim_video::track_video(video, &o, &|_, _| {}).map_err(|e| e.to_string())?;
    let mut out = serde_json::Map::new();
    for m in &t.markers {
        let rows: Vec<serde_json::Value> = (m.samples.iter().enumerate())
            .filter_map(|(k, s)| s.map(|s| serde_json::json!([k, s.u, s.v, s.quality])))
            .collect();
        out.insert(m.name.clone(), serde_json::Value::Array(rows));
    }
    Ok(serde_json::json!({ "markers": out }))
}

/// `a=1&b=x%2Fy` as pairs, percent-decoded (`+` is a space); `None` if it is not UTF-8.
fn parse_query(q: &str) -> Option<Vec<(String, String)>> {
    q.split('&')
        .filter(|p| !p.is_empty())
        .map(|pair| {
            let (k, v) = pair.split_once('=').unwrap_or((pair, ""));
            Some((percent_decode(k)?, percent_decode(v)?))
        })
        .collect()
}

fn percent_decode(s: &str) -> Option<String> {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        match b[i] {
            b'%' => {
                let hex = std::str::from_utf8(b.get(i + 1..i + 3)?).ok()?;
                out.push(u8::from_str_radix(hex, 16).ok()?);
                i += 3;
            }
            b'+' => {
                out.push(b' ');
                i += 1;
            }
            c => {
                out.push(c);
                i += 1;
            }
        }
    }
    String::from_utf8(out).ok()
}

/// A path the page names, as a regular file inside the root; else the reply refusing it.
fn resolve(root: &Path, rel: &str) -> Result<PathBuf, Reply> {
    let refuse = |why: &str| Err(text(403, format!("{rel}: {why}")));
    let p = Path::new(rel);
    if rel.is_empty() || rel.contains('\0') {
        return refuse("not a file name");
    }
    if p.components().any(|c| !matches!(c, Component::Normal(_) | Component::CurDir)) {
        return refuse("outside the studio's folder (only names inside it, without `..`, are served)");
    }
    let Ok(canonical) = std::fs::canonicalize(root.join(p)) else {
        return Err(text(404, format!("{rel}: no such file")));
    };
    if !canonical.starts_with(root) {
        return refuse("leads outside the studio's folder");
    }
    if !canonical.is_file() {
        return Err(text(404, format!("{rel}: not a file")));
    }
    Ok(canonical)
}

/// The folder's files (three levels deep at most, hidden ones left out), sorted, each with
/// its kind: `video`, `trial` (marker data) or `other`.
fn list(root: &Path) -> Vec<serde_json::Value> {
    let mut out = Vec::new();
    let mut stack = vec![(root.to_path_buf(), 0usize)];
    while let Some((dir, depth)) = stack.pop() {
        let Ok(entries) = std::fs::read_dir(&dir) else { continue };
        for e in entries.flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            if name.starts_with('.') {
                continue;
            }
            let Ok(kind) = e.file_type() else { continue };
            let path = e.path();
            if kind.is_dir() && depth < 2 {
                stack.push((path, depth + 1));
            } else if kind.is_file() {
                let Some(rel) = relative_name(root, &path) else { continue };
                let ext = path.extension().map(|x| x.to_string_lossy().to_ascii_lowercase()).unwrap_or_default();
                let kind = match ext.as_str() {
                    "mp4" | "mov" | "avi" | "mkv" | "m4v" | "webm" => "video",
                    "csv" | "trc" | "c3d" | "txt" | "tsv" => "trial",
                    _ => "other",
                };
                out.push(serde_json::json!({ "path": rel, "kind": kind, "bytes": e.metadata().map(|m| m.len()).unwrap_or(0) }));
            }
            if out.len() >= 10_000 {
                break;
            }
        }
    }
    out.sort_by(|a, b| a["path"].as_str().cmp(&b["path"].as_str()));
    out
}

/// A video's frames as JPEG, decoded once, in order, by a thread of their own.
struct VideoFrames {
    info: kinanim_video::source::VideoInfo,
    decoded: Mutex<Decoded>,
    more: Condvar,
}

#[derive(Default)]
struct Decoded {
    jpegs: Vec<Vec<u8>>,
    /// The frames' size, from the first.
    size: Option<(u32, u32)>,
    done: bool,
    error: Option<String>,
}

enum FrameError {
    /// The video ended before that frame: it has this many.
    Past(usize),
    Decode(String),
}

impl VideoFrames {
    /// The frames' size, once the first is decoded.
    fn size(&self) -> Result<(u32, u32), FrameError> {
        self.frame(0)?;
        self.decoded.lock().ok().and_then(|d| d.size).ok_or(FrameError::Past(0))
    }

    fn frame(&self, index: usize) -> Result<Vec<u8>, FrameError> {
        let Ok(mut d) = self.decoded.lock() else { return Err(FrameError::Decode("the decoder stopped".into())) };
        loop {
            if let Some(j) = d.jpegs.get(index) {
                return Ok(j.clone());
            }
            if d.done {
                return Err(match &d.error {
                    Some(e) => FrameError::Decode(e.clone()),
                    None => FrameError::Past(d.jpegs.len()),
                });
            }
            d = match self.more.wait(d) {
                Ok(d) => d,
                Err(_) => return Err(FrameError::Decode("the decoder stopped".into())),
            };
        }
    }
}

/// The frames of the video the page names, or the reply refusing it.
fn video_at(state: &State, rel: &str) -> Result<Arc<VideoFrames>, Reply> {
    let file = resolve(&state.root, rel)?;
    frames_of(state, &file).map_err(|e| text(422, e))
}

/// The video's frames, its decoding started on first asking.
fn frames_of(state: &State, file: &Path) -> Result<Arc<VideoFrames>, String> {
    let Ok(mut videos) = state.videos.lock() else { return Err("the studio's state is broken".into()) };
    if let Some(v) = videos.get(file) {
        return Ok(Arc::clone(v));
    }
    let info = kinanim_video::source::probe(file, &Default::default()).map_err(|e| e.to_string())?;
    let v = Arc::new(VideoFrames { info, decoded: Mutex::new(Decoded::default()), more: Condvar::new() });
    videos.insert(file.to_path_buf(), Arc::clone(&v));
    let worker = Arc::clone(&v);
    std::thread::spawn(move || decode_all(&worker));
    Ok(v)
}

fn decode_all(v: &VideoFrames) {
    let finish = |error: Option<String>| {
        if let Ok(mut d) = v.decoded.lock() {
            d.done = true;
            d.error = error;
        }
        v.more.notify_all();
    };
    let frames = match kinanim_video::source::open(&v.info) {
        Ok(f) => f,
        Err(e) => return finish(Some(e.to_string())),
    };
    for frame in frames {
        let frame = match frame {
            Ok(f) => f,
            Err(e) => return finish(Some(e.to_string())),
        };
        let (Ok(w), Ok(h)) = (u16::try_from(frame.width), u16::try_from(frame.height)) else {
            return finish(Some(format!(
                "frame {}: {}×{} is too large for JPEG",
                frame.index, frame.width, frame.height
            )));
        };
        let mut jpeg = Vec::new();
        if let Err(e) =
            jpeg_encoder::Encoder::new(&mut jpeg, JPEG_QUALITY).encode(&frame.rgb, w, h, jpeg_encoder::ColorType::Rgb)
        {
            return finish(Some(format!("frame {}: JPEG: {e}", frame.index)));
        }
        if let Ok(mut d) = v.decoded.lock() {
            d.size.get_or_insert((frame.width, frame.height));
            d.jpegs.push(jpeg);
        }
        v.more.notify_all();
    }
    finish(None);
}

/// Prints where the studio listens, for the command line.
pub fn announce(studio: &Studio, out: &mut dyn std::io::Write) -> std::io::Result<()> {
    writeln!(out, "kinanim studio: {} (serving {}; Ctrl-C stops it)", studio.url(), studio.root().display())?;
    out.flush()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_non_loopback_address_needs_permission() {
        let o = StudioOptions {
            root: std::env::temp_dir(),
            open: None,
            host: "0.0.0.0".parse().unwrap(),
            port: 0,
            allow_remote: false,
        };
        assert!(matches!(Studio::start(&o), Err(StudioError::NotLoopback { .. })));
        let v6 = StudioOptions { host: "::".parse().unwrap(), ..o.clone() };
        assert!(matches!(Studio::start(&v6), Err(StudioError::NotLoopback { .. })));
        let local = Studio::start(&StudioOptions { host: "127.0.0.1".parse().unwrap(), ..o.clone() }).unwrap();
        assert!(local.addr().ip().is_loopback() && local.addr().port() != 0);
        assert!(matches!(
            Studio::start(&StudioOptions { root: "/no/such/folder".into(), host: "127.0.0.1".parse().unwrap(), ..o }),
            Err(StudioError::Root { .. })
        ));
    }

    #[test]
    fn queries_are_percent_decoded() {
        assert_eq!(
            parse_query("path=a%2Fb+c.mp4&index=3"),
            Some(vec![("path".into(), "a/b c.mp4".into()), ("index".into(), "3".into())])
        );
        assert_eq!(parse_query(""), Some(vec![]));
        assert_eq!(parse_query("path=%zz"), None);
        assert_eq!(parse_query("path=%ff"), None, "not UTF-8");
        assert_eq!(parse_query("path=%4"), None, "cut short");
    }

    #[test]
    fn paths_outside_the_root_are_refused() {
        let dir = std::env::temp_dir().join(format!("kinanim-studio-unit-{}", std::process::id()));
        let inside = dir.join("in");
        std::fs::create_dir_all(&inside).unwrap();
        std::fs::write(inside.join("a.csv"), "x").unwrap();
        std::fs::write(dir.join("secret.txt"), "x").unwrap();
        let root = std::fs::canonicalize(&inside).unwrap();
        assert!(resolve(&root, "a.csv").is_ok());
        assert!(resolve(&root, "./a.csv").is_ok());
        for bad in ["../secret.txt", "/etc/passwd", "a.csv/../../secret.txt", ""] {
            let Err((status, _, _)) = resolve(&root, bad) else { panic!("{bad} served") };
            assert_eq!(status, 403, "{bad}");
        }
        assert_eq!(resolve(&root, "missing.csv").err().map(|r| r.0), Some(404));
        #[cfg(unix)]
        {
            std::os::unix::fs::symlink(dir.join("secret.txt"), inside.join("link.txt")).unwrap();
            assert_eq!(resolve(&root, "link.txt").err().map(|r| r.0), Some(403), "a link leading outside");
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
}
