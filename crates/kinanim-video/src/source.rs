//! Frames in: a video file or a folder of images, decoded in order by the system's `ffmpeg`
//! through a pipe, each frame with its presentation time.
//!
//! The route: `ffprobe` reads the container (the stream, its codec, its rates, the frame count
//! it states); `ffmpeg -i VIDEO -map 0:v:0 -fps_mode passthrough -vf showinfo -f rawvideo
//! -pix_fmt rgb24 pipe:1` decodes every frame once, in presentation order, never seeking, with
//! no frame dropped or repeated (`passthrough`), rotated as the container's display matrix says
//! (ffmpeg's autorotation, on by default); `showinfo` prints each frame's `pts_time` and size on
//! the standard error, read by a thread beside the frames. A folder's PNG and JPEG files (in
//! natural order: `f2` before `f10`) go through ffmpeg's concat demuxer the same way, fed the
//! list on its standard input, at the rate the caller gives.
//!
//! Why the program and not bindings: any codec the system's ffmpeg decodes works, with no
//! libav* headers to build against and no ABI to match (the bindings crates follow FFmpeg's
//! major versions one by one); a decoder crash or hang stays in another process; the build
//! stays small on two cores. The cost, a copy of each frame through a pipe, is measured in
//! BENCHMARKS.md against decoding alone.

use std::io::{BufRead, BufReader, Read, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdout, Command, Stdio};
use std::sync::mpsc::{Receiver, RecvTimeoutError};

use crate::VideoError;

/// A frame: RGB, 8 bits per channel, rows top to bottom, `width × height × 3` bytes.
#[derive(Clone, Debug, PartialEq)]
pub struct Frame {
    /// 0-based, in presentation order.
    pub index: usize,
    /// The presentation time, seconds (for a folder: index / rate).
    pub time_s: f64,
    pub width: u32,
    pub height: u32,
    pub rgb: Vec<u8>,
}

/// What the container says about the video stream.
#[derive(Clone, Debug, PartialEq)]
pub struct VideoInfo {
    pub path: PathBuf,
    /// The codec (`h264`, `png`, …).
    pub codec: String,
    /// The frame rate: the stream's base rate, or its average rate where they disagree (a
    /// variable-rate phone video), frames per second.
    pub rate_hz: f64,
    /// The display rotation the container asks for, degrees counterclockwise (applied to the
    /// frames).
    pub rotation_deg: f64,
    /// The number of frames the container states, if it does.
    pub frames: Option<usize>,
    /// A folder: its image files in order.
    pub images: Option<Vec<PathBuf>>,
}

/// How a source is read.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SourceOptions {
    /// The frame rate: required for a folder of images, else it overrides the container's.
    pub rate_hz: Option<f64>,
}

/// Finds a program on `PATH`.
pub fn find_program(name: &str) -> Option<PathBuf> {
    let path = std::env::var_os("PATH")?;
    std::env::split_paths(&path).map(|d| d.join(name)).find(|p| p.is_file())
}

fn program(name: &'static str) -> Result<PathBuf, VideoError> {
    find_program(name).ok_or(VideoError::NoFfmpeg { program: name })
}

/// `a/b` or a decimal as a rate; none for zero, negative or unreadable.
fn rational(s: &str) -> Option<f64> {
    let v = match s.split_once('/') {
        Some((a, b)) => a.trim().parse::<f64>().ok()? / b.trim().parse::<f64>().ok()?,
        None => s.trim().parse::<f64>().ok()?,
    };
    (v.is_finite() && v > 0.0).then_some(v)
}

/// The image files of a folder (`.png`, `.jpg`, `.jpeg`, any case) in natural order.
pub fn image_files(dir: &Path) -> Result<Vec<PathBuf>, VideoError> {
    let entries =
        std::fs::read_dir(dir).map_err(|e| VideoError::Io { path: dir.to_path_buf(), message: e.to_string() })?;
    let mut files: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.is_file()
                && p.extension()
                    .and_then(|e| e.to_str())
                    .is_some_and(|e| matches!(e.to_ascii_lowercase().as_str(), "png" | "jpg" | "jpeg"))
        })
        .collect();
    files.sort_by(|a, b| natural_cmp(&a.to_string_lossy(), &b.to_string_lossy()));
    if files.is_empty() {
        return Err(VideoError::NotVideo {
            path: dir.to_path_buf(),
            message: "no .png or .jpg frames in the folder".into(),
        });
    }
    Ok(files)
}

/// Natural order: runs of digits compare as numbers (`f2` < `f10`), the rest as text.
pub fn natural_cmp(a: &str, b: &str) -> std::cmp::Ordering {
    let (mut x, mut y) = (a.as_bytes(), b.as_bytes());
    loop {
        match (x.first(), y.first()) {
            (None, None) => return a.cmp(b),
            (None, _) => return std::cmp::Ordering::Less,
            (_, None) => return std::cmp::Ordering::Greater,
            (Some(p), Some(q)) if p.is_ascii_digit() && q.is_ascii_digit() => {
                let dx = x.iter().take_while(|c| c.is_ascii_digit()).count();
                let dy = y.iter().take_while(|c| c.is_ascii_digit()).count();
                let (nx, ny) = (trim_zeros(&x[..dx]), trim_zeros(&y[..dy]));
                let o = nx.len().cmp(&ny.len()).then_with(|| nx.cmp(ny));
                if o != std::cmp::Ordering::Equal {
                    return o;
                }
                x = &x[dx..];
                y = &y[dy..];
            }
            (Some(p), Some(q)) => {
                if p != q {
                    return p.cmp(q);
                }
                x = &x[1..];
                y = &y[1..];
            }
        }
    }
}

fn trim_zeros(d: &[u8]) -> &[u8] {
    let k = d.iter().take_while(|c| **c == b'0').count();
    &d[k.min(d.len().saturating_sub(1))..]
}

/// Reads what the container says (`ffprobe`), or lists a folder's images.
pub fn probe(path: &Path, options: &SourceOptions) -> Result<VideoInfo, VideoError> {
    if let Some(r) = options.rate_hz.filter(|r| !(r.is_finite() && *r > 0.0)) {
        return Err(VideoError::Usage { message: format!("frame rate {r}: expected a positive number") });
    }
    if path.is_dir() {
        let images = image_files(path)?;
        let rate_hz = options.rate_hz.ok_or_else(|| VideoError::Usage {
            message: format!("{}: a folder of frames has no frame rate: give --rate-hz", path.display()),
        })?;
        let codec = images[0].extension().and_then(|e| e.to_str()).unwrap_or("png").to_ascii_lowercase();
        return Ok(VideoInfo {
            path: path.to_path_buf(),
            codec,
            rate_hz,
            rotation_deg: 0.0,
            frames: Some(images.len()),
            images: Some(images),
        });
    }
    if !path.is_file() {
        return Err(VideoError::NotVideo { path: path.to_path_buf(), message: "no such file".into() });
    }
    let ffprobe = program("ffprobe")?;
    let out = Command::new(ffprobe)
        .args(["-v", "error", "-select_streams", "v:0", "-show_entries"])
        .arg("stream=codec_name,r_frame_rate,avg_frame_rate,nb_frames:stream_side_data=rotation:stream_tags=rotate")
        .args(["-of", "json"])
        .arg(path)
        .stdin(Stdio::null())
        .output()
        .map_err(|e| VideoError::Io { path: path.to_path_buf(), message: format!("cannot run ffprobe: {e}") })?;
    let not_video = |message: String| VideoError::NotVideo { path: path.to_path_buf(), message };
    if !out.status.success() {
        let err = String::from_utf8_lossy(&out.stderr);
        return Err(not_video(first_line(&err).unwrap_or("ffprobe cannot read it").to_string()));
    }
    let json: serde_json::Value =
        serde_json::from_slice(&out.stdout).map_err(|e| not_video(format!("ffprobe: {e}")))?;
    let Some(stream) = json["streams"].get(0) else { return Err(not_video("no video stream".into())) };
    let codec = stream["codec_name"].as_str().unwrap_or("unknown").to_string();
    let base = stream["r_frame_rate"].as_str().and_then(rational);
    let avg = stream["avg_frame_rate"].as_str().and_then(rational);
    let rate = match (base, avg) {
        (Some(b), Some(a)) if (a - b).abs() > 1e-3 * b => Some(a),
        (Some(b), _) => Some(b),
        (None, a) => a,
    };
    let rate_hz = match options.rate_hz.or(rate) {
        Some(r) => r,
        None => return Err(not_video("the container states no frame rate (give --rate-hz)".into())),
    };
    let mut rotation_deg = 0.0;
    if let Some(list) = stream["side_data_list"].as_array() {
        if let Some(r) = list.iter().find_map(|d| d["rotation"].as_f64()) {
            rotation_deg = r;
        }
    }
    if let Some(r) = stream["tags"]["rotate"].as_str().and_then(|s| s.parse::<f64>().ok()) {
        // The old tag counts clockwise.
        rotation_deg = -r;
    }
    let frames = stream["nb_frames"].as_str().and_then(|s| s.parse::<usize>().ok()).filter(|n| *n > 0);
    Ok(VideoInfo { path: path.to_path_buf(), codec, rate_hz, rotation_deg, frames, images: None })
}

fn first_line(s: &str) -> Option<&str> {
    s.lines().map(str::trim).find(|l| !l.is_empty())
}

/// What ffmpeg's standard error says: a frame's time and size, or anything else.
enum Line {
    Frame { time_s: f64, width: u32, height: u32 },
    Other(String),
}

/// `showinfo`'s line for a frame: `... n:   3 pts:  3003 pts_time:0.1001 ... s:1280x720 ...`.
fn parse_showinfo(line: &str) -> Option<(f64, u32, u32)> {
    if !line.contains("Parsed_showinfo") || !line.contains(" n:") {
        return None;
    }
    let field = |key: &str| line.split_whitespace().find_map(|w| w.strip_prefix(key));
    let time_s = field("pts_time:")?.parse::<f64>().ok()?;
    let (w, h) = field("s:")?.split_once('x')?;
    Some((time_s, w.parse().ok()?, h.parse().ok()?))
}

/// Decoded frames, in order.
pub struct Frames {
    info: VideoInfo,
    child: Child,
    stdout: ChildStdout,
    lines: Receiver<Line>,
    errors: Vec<String>,
    next_index: usize,
    done: bool,
}

/// Starts decoding `info`'s source.
pub fn open(info: &VideoInfo) -> Result<Frames, VideoError> {
    let ffmpeg = program("ffmpeg")?;
    let mut cmd = Command::new(ffmpeg);
    cmd.args(["-hide_banner", "-nostats", "-nostdin", "-loglevel", "info"]);
    let list = match &info.images {
        Some(images) => {
            cmd.args(["-f", "concat", "-safe", "0", "-protocol_whitelist", "file,pipe", "-i", "pipe:0"]);
            let mut list = String::from("ffconcat version 1.0\n");
            for p in images {
                let abs = std::fs::canonicalize(p).unwrap_or_else(|_| p.clone());
                let s = abs.to_string_lossy().replace('\'', "'\\''");
                // The list is read from a pipe: relative to it a bare path would be `pipe:…`.
                list.push_str(&format!("file 'file:{s}'\n"));
            }
            Some(list)
        }
        None => {
            cmd.arg("-i").arg(&info.path);
            None
        }
    };
    cmd.args([
        "-map",
        "0:v:0",
        "-fps_mode",
        "passthrough",
        "-vf",
        "showinfo=checksum=0",
        "-f",
        "rawvideo",
        "-pix_fmt",
        "rgb24",
    ]);
    cmd.arg("pipe:1");
    // The concat list goes in on the standard input; a video reads none (-nostdin).
    cmd.stdin(if list.is_some() { Stdio::piped() } else { Stdio::null() });
    cmd.stdout(Stdio::piped()).stderr(Stdio::piped());
    let io = |e: std::io::Error| VideoError::Io { path: info.path.clone(), message: format!("cannot run ffmpeg: {e}") };
    let mut child = cmd.spawn().map_err(io)?;
    if let (Some(list), Some(mut stdin)) = (list, child.stdin.take()) {
        // A short list: written whole, then closed so ffmpeg sees its end.
        stdin.write_all(list.as_bytes()).map_err(io)?;
    }
    let (Some(stdout), Some(stderr)) = (child.stdout.take(), child.stderr.take()) else {
        let _ = child.kill();
        return Err(VideoError::Io { path: info.path.clone(), message: "ffmpeg's pipes did not open".into() });
    };
    widen_pipe(&stdout);
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        for line in BufReader::new(stderr).lines() {
            let Ok(line) = line else { break };
            let msg = match parse_showinfo(&line) {
                Some((time_s, width, height)) => Line::Frame { time_s, width, height },
                None => Line::Other(line),
            };
            if tx.send(msg).is_err() {
                break;
            }
        }
    });
    Ok(Frames { info: info.clone(), child, stdout, lines: rx, errors: Vec::new(), next_index: 0, done: false })
}

/// A frame is megabytes and a pipe holds 64 KiB: at 1 MiB (Linux's default most a process may
/// ask for) ffmpeg and the reader hand a 720p frame over in 3 turns instead of 43. Where it is
/// refused the pipe simply stays as it is.
#[cfg(target_os = "linux")]
fn widen_pipe(pipe: &ChildStdout) {
    use std::os::fd::AsRawFd;
    // SAFETY: F_SETPIPE_SZ takes an int argument and changes only the pipe's capacity; the
    // descriptor is the child's standard output, open for as long as `pipe` is borrowed.
    let _ = unsafe { libc::fcntl(pipe.as_raw_fd(), libc::F_SETPIPE_SZ, 1 << 20) };
}

#[cfg(not(target_os = "linux"))]
fn widen_pipe(_: &ChildStdout) {}

impl Frames {
    pub fn info(&self) -> &VideoInfo {
        &self.info
    }

    /// Frames decoded so far.
    pub fn decoded(&self) -> usize {
        self.next_index
    }

    /// The next frame's time and size from ffmpeg's standard error; none at the end.
    fn next_header(&mut self) -> Option<(f64, u32, u32)> {
        loop {
            match self.lines.recv_timeout(std::time::Duration::from_secs(120)) {
                Ok(Line::Frame { time_s, width, height }) => return Some((time_s, width, height)),
                Ok(Line::Other(l)) => {
                    let l = l.trim();
                    // ffmpeg's informational lines (the input and output descriptions) are not
                    // errors; its error lines are what a failure reports.
                    if !l.is_empty() && !l.starts_with("Input #") && !l.starts_with("Output #") && !l.starts_with(' ') {
                        if self.errors.len() < 50 {
                            self.errors.push(l.to_string());
                        }
                    }
                }
                Err(RecvTimeoutError::Disconnected) => return None,
                Err(RecvTimeoutError::Timeout) => {
                    // ffmpeg said nothing for two minutes: stopped, not ending. Killed, so that
                    // waiting for it (`finish`) cannot wait for ever on a pipe nobody reads.
                    let _ = self.child.kill();
                    self.errors.push("error: ffmpeg gave no frame for 120 s and was stopped".into());
                    return None;
                }
            }
        }
    }

    fn failure(&self, message: String) -> VideoError {
        VideoError::Decode { path: self.info.path.clone(), frame: self.next_index, message }
    }

    fn finish(&mut self) -> Option<Result<Frame, VideoError>> {
        self.done = true;
        let status = self.child.wait();
        let said = self.errors.iter().rev().find(|l| looks_like_error(l)).cloned();
        if !status.is_ok_and(|s| s.success()) {
            return Some(Err(self.failure(said.unwrap_or_else(|| "ffmpeg stopped".into()))));
        }
        if self.next_index == 0 {
            return Some(Err(VideoError::NotVideo {
                path: self.info.path.clone(),
                message: said.unwrap_or_else(|| "no frame could be decoded".into()),
            }));
        }
        if let Some(n) = self.info.frames.filter(|n| self.next_index < *n) {
            let why = said.map(|s| format!(": {s}")).unwrap_or_default();
            return Some(Err(
                self.failure(format!("truncated: {} of the {n} frames the file states{why}", self.next_index))
            ));
        }
        None
    }
}

fn looks_like_error(l: &str) -> bool {
    let l = l.to_ascii_lowercase();
    ["error", "invalid", "truncat", "corrupt", "missing", "could not", "no such"].iter().any(|k| l.contains(k))
}

impl Iterator for Frames {
    type Item = Result<Frame, VideoError>;

    fn next(&mut self) -> Option<Self::Item> {
        self.next_into(Vec::new())
    }
}

impl Frames {
    /// The next frame, its pixels read into `buffer`'s memory (a frame done with, handed back:
    /// no new allocation, and no fresh pages to fault in, per frame).
    pub fn next_into(&mut self, buffer: Vec<u8>) -> Option<Result<Frame, VideoError>> {
        if self.done {
            return None;
        }
        let Some((time_s, width, height)) = self.next_header() else { return self.finish() };
        let len = width as usize * height as usize * 3;
        let mut rgb = buffer;
        rgb.resize(len, 0);
        if let Err(e) = self.stdout.read_exact(&mut rgb) {
            self.done = true;
            let _ = self.child.kill();
            let _ = self.child.wait();
            return Some(Err(self.failure(format!("the frame's pixels ended early ({e})"))));
        }
        let index = self.next_index;
        self.next_index += 1;
        let time_s = if self.info.images.is_some() { index as f64 / self.info.rate_hz } else { time_s };
        Some(Ok(Frame { index, time_s, width, height, rgb }))
    }
}

impl Drop for Frames {
    fn drop(&mut self) {
        if !self.done {
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }
}

/// How far a video's frame times stray from a fixed rate: the largest |t_k − (t_0 + k / rate)|
/// and the frame where it is.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TimingCheck {
    pub max_deviation_s: f64,
    pub at_frame: usize,
}

impl TimingCheck {
    /// Adds frame `k` at `time_s` (the first frame's time `t0`).
    pub fn add(&mut self, k: usize, time_s: f64, t0: f64, rate_hz: f64) {
        let d = (time_s - (t0 + k as f64 / rate_hz)).abs();
        if d > self.max_deviation_s {
            *self = TimingCheck { max_deviation_s: d, at_frame: k };
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn natural_order() {
        let mut v = vec!["f10.png", "f2.png", "f1.png", "f02.png", "g.png", "f.png"];
        v.sort_by(|a, b| natural_cmp(a, b));
        assert_eq!(v, ["f.png", "f1.png", "f02.png", "f2.png", "f10.png", "g.png"]);
    }

    #[test]
    fn showinfo_lines() {
        let l = "[Parsed_showinfo_0 @ 0x55d] n:   3 pts:  3003 pts_time:0.1001  duration:1001 duration_time:0.0333667 fmt:yuv420p sar:1/1 s:1280x720 i:P iskey:0 type:B checksum:1 plane_checksum:[1 2 3] mean:[1 2 3] stdev:[1.0 2.0 3.0]";
        assert_eq!(parse_showinfo(l), Some((0.1001, 1280, 720)));
        assert_eq!(parse_showinfo("[Parsed_showinfo_0 @ 0x55d] config in time_base: 1/30000"), None);
        assert_eq!(rational("30000/1001").map(|r| (r * 1000.0).round()), Some(29970.0));
        assert_eq!(rational("0/0"), None);
    }
}
