//! The animation as PNG frames, an animated GIF or an MP4 (through ffmpeg).
//!
//! Every writer renders the frames of [`crate::raster`] one after the other (one pixmap reused)
//! at the trials' frame rate ([`crate::raster::fps`]) and calls `progress(done, total)` after each
//! frame, for a progress bar.
//!
//! GIF: frame delays are whole hundredths of a second, so a frame rate that does not divide 100
//! cannot be kept frame by frame; [`gif_delays_cs`] rounds the running total down instead, so the
//! error never builds up (30 frames at 30 frames/s last exactly 1.00 s). Colours: by default a
//! fixed palette ([`GifQuantizer::FixedPalette`]: every colour the renderer draws exactly, the
//! silhouettes over the sky, and a 6×6×6 colour cube for the anti-aliased edges; one
//! global table, no per-frame palette, no flicker), looked up through a 32×32×32 table; or
//! NeuQuant per frame ([`GifQuantizer::NeuQuant`], the gif crate's `Frame::from_rgba_speed`),
//! closer colours in the anti-aliased edges but a palette that changes from frame to frame and
//! about 75× slower (a 640×360 frame: 0.2 ms fixed, 16 ms NeuQuant at speed 10; rendering it
//! takes 0.4 ms, its LZW encoding 1.3 ms).

use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::OnceLock;

use tiny_skia::Pixmap;

use crate::raster::{self, RenderOptions, Renderer, Rgb};
use crate::view::SessionView;

pub use crate::error::RenderError;
pub use crate::raster::GifQuantizer;

/// Renders every frame into one reused pixmap and hands it to `each(index, total, pixmap)`.
/// Returns the number of frames.
pub fn render_frames<F>(session: &SessionView, opts: &RenderOptions, each: F) -> Result<usize, RenderError>
where
    F: FnMut(usize, usize, &mut Pixmap) -> Result<(), RenderError>,
{
    render_every(session, opts, 1, each)
}

/// Renders every `step`-th frame (0, step, 2·step …): `each(k, n, pixmap)` with k counting the
/// frames rendered and n their number.
fn render_every<F>(session: &SessionView, opts: &RenderOptions, step: usize, mut each: F) -> Result<usize, RenderError>
where
    F: FnMut(usize, usize, &mut Pixmap) -> Result<(), RenderError>,
{
    let renderer = Renderer::new(session, opts)?;
    let all = renderer.frame_count();
    if all == 0 {
        return Err(RenderError::NoFrames);
    }
    let step = step.max(1);
    let n = all.div_ceil(step);
    let mut pm = renderer.render(0)?;
    for k in 0..n {
        renderer.render_into(k * step, &mut pm);
        each(k, n, &mut pm)?;
    }
    Ok(n)
}

/// The highest frame rate a GIF plays at as written: browsers play delays under 2 cs (above
/// 50 frames/s) as 10 cs, ten times too slow.
pub const GIF_MAX_FPS: f64 = 50.0;

/// Every how many frames a GIF of `fps` data keeps one: the smallest step giving at most
/// [`GIF_MAX_FPS`] (100 Hz: every 2nd, at 50 frames/s; 120 Hz: every 3rd, at 40).
pub fn gif_frame_step(fps: f64) -> usize {
    if !(fps.is_finite() && fps > GIF_MAX_FPS) {
        return 1;
    }
    (fps / GIF_MAX_FPS - 1e-9).ceil() as usize
}

/// One output frame `k` as PNG bytes.
pub fn render_still(session: &SessionView, opts: &RenderOptions, k: usize) -> Result<Vec<u8>, RenderError> {
    let renderer = Renderer::new(session, opts)?;
    let n = renderer.frame_count();
    if n == 0 {
        return Err(RenderError::NoFrames);
    }
    let pm = renderer.render(k.min(n - 1))?;
    pm.encode_png().map_err(|e| RenderError::Png { path: "still.png".into(), message: e.to_string() })
}

/// Writes `dir/frame_0001.png` … (created as needed; at least four digits) and returns the paths.
pub fn write_png_frames(
    session: &SessionView,
    opts: &RenderOptions,
    dir: &Path,
    mut progress: impl FnMut(usize, usize),
) -> Result<Vec<PathBuf>, RenderError> {
    std::fs::create_dir_all(dir).map_err(|source| RenderError::Io { path: dir.to_path_buf(), source })?;
    let mut paths = Vec::new();
    render_frames(session, opts, |k, n, pm| {
        let digits = n.to_string().len().max(4);
        let path = dir.join(format!("frame_{:0digits$}.png", k + 1));
        let bytes = pm.encode_png().map_err(|e| RenderError::Png { path: path.clone(), message: e.to_string() })?;
        // Through a temporary file and a rename, like every output: never a half-written frame.
        kinanim_io::write_atomic(&path, &bytes).map_err(|e| match e {
            kinanim_io::WriteError::Io { source, .. } => RenderError::Io { path: path.clone(), source },
            other => RenderError::Io { path: path.clone(), source: std::io::Error::other(other.to_string()) },
        })?;
        paths.push(path);
        progress(k + 1, n);
        Ok(())
    })?;
    Ok(paths)
}

/// The GIF delay of each of `n_frames` frames at `fps`, hundredths of a second (GIF delays are
/// whole hundredths): frame i lasts `⌊100·(i+1)/fps⌋ − ⌊100·i/fps⌋`, so the running total is
/// always the true time rounded down to a whole hundredth (never more than 1 cs behind, never
/// ahead) and the delays add up to `⌊100·n/fps⌋`. At 30 frames/s: 3, 3, 4, 3, 3, 4, … (30
/// frames: exactly 100 cs); at 25 frames/s: 4, 4, …; at 24: 4, 4, 4, 4, 4, 5, …. Above 100
/// frames/s some delays are 0 (which many viewers show slower). A frame rate that is not a
/// positive number is taken as 30.
pub fn gif_delays_cs(n_frames: usize, fps: f64) -> Vec<u16> {
    let fps = if fps.is_finite() && fps > 0.0 { fps } else { 30.0 };
    // The tiny nudge keeps exact multiples (300/30 = 10) from flooring to 9 after rounding.
    let at = |i: usize| (100.0 * i as f64 / fps + 1e-9).floor();
    (0..n_frames).map(|i| (at(i + 1) - at(i)).clamp(0.0, u16::MAX as f64) as u16).collect()
}

/// The session as an animated GIF that loops forever.
pub fn encode_gif(
    session: &SessionView,
    opts: &RenderOptions,
    mut progress: impl FnMut(usize, usize),
) -> Result<Vec<u8>, RenderError> {
    let (w, h) = gif_size(opts)?;
    let fixed = fixed_palette();
    let global: &[u8] = match opts.gif_quantizer {
        GifQuantizer::FixedPalette => &fixed.palette,
        GifQuantizer::NeuQuant { .. } => &[],
    };
    // At most 50 frames/s, by keeping every step-th frame (the data's own samples).
    let step = gif_frame_step(raster::fps(session));
    let fps = raster::fps(session) / step as f64;
    let renderer = Renderer::new(session, opts)?;
    let all = renderer.frame_count();
    if all == 0 {
        return Err(RenderError::NoFrames);
    }
    let n = all.div_ceil(step);
    let delays = gif_delays_cs(n, fps);
    // Each frame drawn, quantized and LZW-compressed on its own (runs of frames on the cores),
    // then written in order: the bytes of writing them one by one.
    let threads = kinanim_core::threads::budget().clamp(1, n);
    let per = n.div_ceil(threads);
    let encode_run = |run: std::ops::Range<usize>| -> Result<Vec<gif::Frame<'static>>, RenderError> {
        let mut pm = renderer.render(0)?;
        run.map(|k| {
            renderer.render_into(k * step, &mut pm);
            let mut frame = gif_frame(&mut pm, w, h, opts.gif_quantizer);
            frame.delay = delays.get(k).copied().unwrap_or(3);
            frame.make_lzw_pre_encoded();
            Ok(frame)
        })
        .collect()
    };
    let runs: Vec<std::ops::Range<usize>> = (0..n).step_by(per).map(|s| s..(s + per).min(n)).collect();
    let encoded = kinanim_core::threads::map_in_order(&runs, threads, |r| encode_run(r.clone()));
    let mut out = Vec::new();
    {
        let mut enc = gif::Encoder::new(&mut out, w, h, global)?;
        enc.set_repeat(gif::Repeat::Infinite)?;
        let mut k = 0;
        for run in encoded {
            for frame in run? {
                enc.write_lzw_pre_encoded_frame(&frame)?;
                k += 1;
                progress(k, n);
            }
        }
    }
    Ok(out)
}

fn gif_size(opts: &RenderOptions) -> Result<(u16, u16), RenderError> {
    let (w, h) = (opts.width_px, opts.height_px);
    match (u16::try_from(w), u16::try_from(h)) {
        (Ok(a), Ok(b)) if a > 0 && b > 0 => Ok((a, b)),
        _ => Err(RenderError::Size { width: w, height: h, reason: "a GIF is 1 to 65535 px each way" }),
    }
}

/// One frame's GIF frame (no delay set). The pixmap is opaque, so its premultiplied bytes are
/// plain RGBA; NeuQuant may rewrite them.
pub fn gif_frame(pm: &mut Pixmap, w: u16, h: u16, q: GifQuantizer) -> gif::Frame<'static> {
    match q {
        GifQuantizer::FixedPalette => gif::Frame::from_indexed_pixels(w, h, quantize_fixed(pm.data()), None),
        GifQuantizer::NeuQuant { speed } => gif::Frame::from_rgba_speed(w, h, pm.data_mut(), speed.clamp(1, 30)),
    }
}

/// The fixed GIF palette: 256 RGB triples.
pub fn fixed_palette_rgb() -> &'static [u8] {
    &fixed_palette().palette
}

/// Indices into [`fixed_palette_rgb`] of RGBA pixels (alpha ignored).
pub fn quantize_fixed(rgba: &[u8]) -> Vec<u8> {
    let lut = &fixed_palette().lut;
    rgba.chunks_exact(4)
        .map(|p| lut[((p[0] as usize >> 3) << 10) | ((p[1] as usize >> 3) << 5) | (p[2] as usize >> 3)])
        .collect()
}

struct FixedPalette {
    palette: Vec<u8>,
    lut: Vec<u8>,
}

fn fixed_palette() -> &'static FixedPalette {
    static P: OnceLock<FixedPalette> = OnceLock::new();
    P.get_or_init(build_fixed_palette)
}

fn mix(a: Rgb, b: Rgb, alpha: f32) -> Rgb {
    [0, 1, 2].map(|i| (a[i] as f32 * alpha + b[i] as f32 * (1.0 - alpha)).round() as u8)
}

fn build_fixed_palette() -> FixedPalette {
    // The renderer's own colours first, each kept exactly.
    let mut keys: Vec<Rgb> = vec![
        raster::SKY_COLOR,
        raster::GROUND_COLOR,
        raster::FLOOR_COLOR,
        raster::WALL_COLOR,
        raster::WALL_EDGE_COLOR,
        raster::TARGET_COLOR,
        raster::TEXT_COLOR,
        raster::BALL_COLOR,
        raster::BALL_EDGE_COLOR,
        raster::MARKER_COLOR,
    ];
    for c in kinanim_skeleton::palette::all_trial_colours() {
        keys.push(c);
        keys.push(mix(c, raster::SKY_COLOR, 0.42));
        keys.push(mix(c, raster::SKY_COLOR, 0.22));
    }
    let mut colors = keys.clone();
    // 9 scene colours and 27 trial colours with two tints each (90 keys), then a 5×5×5 cube.
    for r in 0..5u8 {
        for g in 0..5u8 {
            for b in 0..5u8 {
                colors.push([r * 63 + r / 4 * 3, g * 63 + g / 4 * 3, b * 63 + b / 4 * 3]);
            }
        }
    }
    colors.truncate(256);
    let d2 = |a: Rgb, b: [i32; 3]| -> i32 {
        let (dr, dg, db) = (a[0] as i32 - b[0], a[1] as i32 - b[1], a[2] as i32 - b[2]);
        // Weighted toward green, as the eye is.
        2 * dr * dr + 4 * dg * dg + 3 * db * db
    };
    let mut lut = vec![0u8; 32 * 32 * 32];
    for (i, slot) in lut.iter_mut().enumerate() {
        let c = [((i >> 10) & 31) as i32 * 8 + 4, ((i >> 5) & 31) as i32 * 8 + 4, (i & 31) as i32 * 8 + 4];
        let mut best = (0usize, i32::MAX);
        for (k, p) in colors.iter().enumerate() {
            let d = d2(*p, c);
            if d < best.1 {
                best = (k, d);
            }
        }
        *slot = best.0 as u8;
    }
    // Each key colour's cell maps to the key itself (the first key wins a shared cell).
    for (k, c) in keys.iter().enumerate().rev() {
        lut[((c[0] as usize >> 3) << 10) | ((c[1] as usize >> 3) << 5) | (c[2] as usize >> 3)] = k as u8;
    }
    let mut palette: Vec<u8> = colors.iter().flatten().copied().collect();
    palette.resize(256 * 3, 0);
    FixedPalette { palette, lut }
}

/// The `ffmpeg` program on PATH, if any (MP4 is written through it).
pub fn find_ffmpeg() -> Option<PathBuf> {
    let path = std::env::var_os("PATH")?;
    std::env::split_paths(&path).map(|d| d.join("ffmpeg")).find(|p| p.is_file())
}

/// Encodes the session as H.264 MP4 at `path` through [`Mp4Writer`]. yuv420p needs an even
/// width and height.
pub fn encode_mp4(
    session: &SessionView,
    opts: &RenderOptions,
    path: &Path,
    ffmpeg: &Path,
    mut progress: impl FnMut(usize, usize),
) -> Result<(), RenderError> {
    let mut mp4 = Mp4Writer::start(ffmpeg, path, opts.width_px, opts.height_px, raster::fps(session))?;
    let written = render_frames(session, opts, |k, n, pm| {
        mp4.write(pm.data())?;
        progress(k + 1, n);
        Ok(())
    });
    // ffmpeg's own failure explains a failed write best.
    mp4.finish()?;
    written.map(|_| ())
}

/// An H.264 MP4 written by piping raw RGBA frames to `ffmpeg` (`-f rawvideo -pix_fmt rgba -s
/// WxH -r FPS -i - -c:v libx264 -pix_fmt yuv420p -y path`).
pub struct Mp4Writer {
    child: std::process::Child,
    stdin: Option<std::process::ChildStdin>,
    stderr: Option<std::thread::JoinHandle<String>>,
    ffmpeg: PathBuf,
    path: PathBuf,
    frame_bytes: usize,
}

impl Mp4Writer {
    /// Starts ffmpeg for `width × height` frames (both even: yuv420p) at `fps`.
    pub fn start(ffmpeg: &Path, path: &Path, width: u32, height: u32, fps: f64) -> Result<Mp4Writer, RenderError> {
        if width == 0 || height == 0 || width % 2 == 1 || height % 2 == 1 {
            return Err(RenderError::Size { width, height, reason: "H.264 (yuv420p) needs an even width and height" });
        }
        let mut child = Command::new(ffmpeg)
            .args(["-hide_banner", "-loglevel", "error", "-f", "rawvideo", "-pix_fmt", "rgba", "-s"])
            .arg(format!("{width}x{height}"))
            .arg("-r")
            .arg(format!("{fps}"))
            .args(["-i", "-", "-c:v", "libx264", "-pix_fmt", "yuv420p", "-y"])
            .arg(path)
            .stdin(Stdio::piped())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .map_err(|source| RenderError::FfmpegSpawn { path: ffmpeg.to_path_buf(), source })?;
        // Read stderr on the side so a chatty ffmpeg never blocks on a full pipe.
        let stderr = child.stderr.take().map(|mut e| {
            std::thread::spawn(move || {
                let mut s = String::new();
                let _ = e.read_to_string(&mut s);
                s
            })
        });
        let stdin = child.stdin.take();
        let frame_bytes = 4 * width as usize * height as usize;
        Ok(Mp4Writer { child, stdin, stderr, ffmpeg: ffmpeg.to_path_buf(), path: path.to_path_buf(), frame_bytes })
    }

    /// One frame's RGBA bytes.
    pub fn write(&mut self, rgba: &[u8]) -> Result<(), RenderError> {
        if rgba.len() != self.frame_bytes {
            return Err(RenderError::Io {
                path: self.path.clone(),
                source: std::io::Error::new(std::io::ErrorKind::InvalidInput, "a frame of another size"),
            });
        }
        if let Some(pipe) = self.stdin.as_mut() {
            // A failed write means ffmpeg has quit: its exit status and message tell why.
            pipe.write_all(rgba).map_err(|source| RenderError::Io { path: self.ffmpeg.clone(), source })?;
        }
        Ok(())
    }

    /// Closes the input and waits for ffmpeg; its message where it failed.
    pub fn finish(mut self) -> Result<(), RenderError> {
        drop(self.stdin.take());
        let status =
            self.child.wait().map_err(|source| RenderError::FfmpegSpawn { path: self.ffmpeg.clone(), source })?;
        let message = self.stderr.take().and_then(|t| t.join().ok()).unwrap_or_default();
        if !status.success() {
            return Err(RenderError::Ffmpeg {
                path: self.path.clone(),
                status: status.to_string(),
                stderr: last_lines(&message, 8),
            });
        }
        Ok(())
    }
}

impl Drop for Mp4Writer {
    fn drop(&mut self) {
        // Unfinished (an error on the way): ffmpeg stops with its input closed.
        drop(self.stdin.take());
        let _ = self.child.wait();
    }
}

fn last_lines(s: &str, n: usize) -> String {
    let lines: Vec<&str> = s.lines().filter(|l| !l.trim().is_empty()).collect();
    let t = lines[lines.len().saturating_sub(n)..].join("\n");
    if t.is_empty() {
        "(no message)".into()
    } else {
        t
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn delays_at_30_fps_keep_the_running_total() {
        let d = gif_delays_cs(30, 30.0);
        assert_eq!(&d[..6], &[3, 3, 4, 3, 3, 4]);
        assert_eq!(d.iter().map(|&v| v as u32).sum::<u32>(), 100);
        let d = gif_delays_cs(72, 30.0);
        assert_eq!(d.iter().map(|&v| v as u32).sum::<u32>(), 240);
        // Every prefix is the true time rounded down to a whole hundredth.
        let mut total = 0u32;
        for (i, v) in d.iter().enumerate() {
            total += *v as u32;
            assert_eq!(total as f64, (100.0 * (i + 1) as f64 / 30.0 + 1e-9).floor());
        }
    }

    #[test]
    fn delays_at_other_rates() {
        assert!(gif_delays_cs(10, 25.0).iter().all(|&v| v == 4));
        assert!(gif_delays_cs(10, 50.0).iter().all(|&v| v == 2));
        let d = gif_delays_cs(24, 24.0);
        assert_eq!(d.iter().map(|&v| v as u32).sum::<u32>(), 100);
        assert!(d.iter().all(|&v| v == 4 || v == 5));
        assert_eq!(gif_delays_cs(3, f64::NAN), gif_delays_cs(3, 30.0));
        assert!(gif_delays_cs(0, 30.0).is_empty());
    }

    #[test]
    fn fixed_palette_keeps_the_renderer_colours() {
        let pal = fixed_palette_rgb();
        assert_eq!(pal.len(), 768);
        for c in [raster::BALL_COLOR, raster::SKY_COLOR, raster::FLOOR_COLOR, raster::PALETTE[0]] {
            let i = quantize_fixed(&[c[0], c[1], c[2], 255])[0] as usize;
            assert_eq!(&pal[3 * i..3 * i + 3], &c);
        }
    }
}
