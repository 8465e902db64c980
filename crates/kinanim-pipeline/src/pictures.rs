//! Pictures written to files: the animation (GIF, MP4 through ffmpeg, one PNG still, or a
//! folder of PNG frames) and the session's plots (SVG and PNG). Nothing is half-written: each
//! file is written whole and renamed into place (ffmpeg's output too).

use std::path::{Path, PathBuf};

use kinanim_render::anim::{encode_gif, encode_mp4, write_png_frames};
use kinanim_render::plot::{self, Plot};
use kinanim_render::raster::RenderOptions;
use kinanim_render::SessionView;

use crate::analysis::Analysis;
use crate::InputError;

/// What can go wrong writing pictures.
#[derive(Debug, thiserror::Error)]
pub enum PictureError {
    #[error("{0}")]
    Input(#[from] InputError),
    #[error("{0}")]
    Render(#[from] kinanim_render::anim::RenderError),
    #[error("{0}")]
    Write(#[from] kinanim_io::WriteError),
    /// The video `render --video` draws on.
    #[error("{0}")]
    Video(#[from] kinanim_video::VideoError),
    /// A folder or a rename the system refused, or ffmpeg missing: the message says which.
    #[error("{0}")]
    Other(String),
}

/// Where `kinanim render` writes: a .gif or .mp4 file, one .png still, or a folder of PNG
/// frames.
pub enum RenderTarget {
    Gif(PathBuf),
    Mp4(PathBuf),
    /// One frame: the output frame index.
    Still(PathBuf, usize),
    Frames(PathBuf),
}

impl RenderTarget {
    /// By the path: `.gif`, `.mp4`, `.png` (a still; its frame set later), no extension or an
    /// existing folder (frames); any other extension is an input error.
    pub fn from_path(p: &Path) -> Result<RenderTarget, InputError> {
        if p.is_dir() {
            return Ok(RenderTarget::Frames(p.to_path_buf()));
        }
        // An existing device or FIFO is no picture file and no folder.
        kinanim_io::check_outputs(&[], &[(p.to_path_buf(), "the picture".into())]).map_err(InputError::Output)?;
        match p.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase).as_deref() {
            Some("gif") => Ok(RenderTarget::Gif(p.to_path_buf())),
            Some("mp4") => Ok(RenderTarget::Mp4(p.to_path_buf())),
            Some("png") => Ok(RenderTarget::Still(p.to_path_buf(), 0)),
            None => Ok(RenderTarget::Frames(p.to_path_buf())),
            Some(other) => Err(InputError::Usage {
                path: p.to_path_buf(),
                message: format!(
                    "unknown picture format .{other}: write .gif, .mp4, one .png still, or a folder (no extension) of PNG frames"
                ),
            }),
        }
    }
}

impl RenderTarget {
    /// Sets a still's frame: the first trial's frame numbered `frame` in its file, or by default
    /// its release frame (its middle frame without one). An input error names the frames there
    /// are. Other targets are left as they are.
    pub fn choose_still(
        &mut self,
        first: &Analysis,
        session: &SessionView,
        frame: Option<i64>,
    ) -> Result<(), InputError> {
        let RenderTarget::Still(_, k) = self else { return Ok(()) };
        let numbers = &first.trial.frame_numbers;
        let index = match frame {
            Some(f) => numbers.iter().position(|&n| n == f).ok_or_else(|| InputError::Usage {
                path: "--frame".into(),
                message: format!(
                    "{f} is not a frame of {} (frames {} to {})",
                    first.path.display(),
                    numbers.first().copied().unwrap_or(0),
                    numbers.last().copied().unwrap_or(0)
                ),
            })?,
            None => first.release.as_ref().map_or(first.trial.n_frames() / 2, |r| r.index),
        };
        *k = kinanim_render::raster::output_frame(session, 0, index);
        Ok(())
    }

    /// Refuses an MP4 of an odd width or height (its encoder needs even ones).
    pub fn check_size(&self, opts: &RenderOptions) -> Result<(), InputError> {
        match self {
            RenderTarget::Mp4(_) if opts.width_px % 2 == 1 || opts.height_px % 2 == 1 => {
                Err(InputError::Usage { path: "--size".into(), message: "MP4 needs an even width and height".into() })
            }
            _ => Ok(()),
        }
    }

    /// Every file rendering will write, for [`crate::inputs::check_outputs`] (after
    /// [`RenderTarget::check_size`]).
    pub fn planned(&self, session: &SessionView, opts: &RenderOptions) -> Result<Vec<(PathBuf, String)>, InputError> {
        self.check_size(opts)?;
        match self {
            RenderTarget::Frames(dir) => {
                let n = kinanim_render::raster::frame_count(session, opts);
                let digits = n.to_string().len().max(4);
                Ok((1..=n).map(|k| (dir.join(format!("frame_{k:0digits$}.png")), "the frames".to_string())).collect())
            }
            RenderTarget::Gif(p) | RenderTarget::Mp4(p) | RenderTarget::Still(p, _) => {
                Ok(vec![(p.clone(), "the picture".to_string())])
            }
        }
    }
}

/// Renders the session to `target`, calling `progress(done, total)` after each frame; returns
/// the files written.
pub fn render_to(
    session: &SessionView,
    opts: &RenderOptions,
    target: &RenderTarget,
    progress: &dyn Fn(usize, usize),
) -> Result<Vec<PathBuf>, PictureError> {
    let tick = |done: usize, total: usize| progress(done, total);
    let written = match target {
        RenderTarget::Gif(path) => {
            let bytes = encode_gif(session, opts, tick)?;
            kinanim_io::write_atomic(path, &bytes)?;
            vec![path.clone()]
        }
        RenderTarget::Mp4(path) => {
            mp4_into_place(path, " (install it, or write .gif or a folder of PNG frames)", |ffmpeg, tmp| {
                Ok(encode_mp4(session, opts, tmp, ffmpeg, tick)?)
            })?;
            vec![path.clone()]
        }
        RenderTarget::Still(path, k) => {
            let bytes = kinanim_render::anim::render_still(session, opts, *k)?;
            kinanim_io::write_atomic(path, &bytes)?;
            vec![path.clone()]
        }
        RenderTarget::Frames(dir) => {
            std::fs::create_dir_all(dir)
                .map_err(|e| PictureError::Other(format!("{}: cannot create folder: {e}", dir.display())))?;
            write_png_frames(session, opts, dir, tick)?
        }
    };
    Ok(written)
}

/// An MP4 that ffmpeg (found on PATH; `hint` follows the message where it is not) writes
/// through `write(ffmpeg, temporary file)`, flushed and renamed to `path` only when it succeeded.
fn mp4_into_place(
    path: &Path,
    hint: &str,
    write: impl FnOnce(&Path, &Path) -> Result<(), PictureError>,
) -> Result<(), PictureError> {
    let ffmpeg = kinanim_render::anim::find_ffmpeg()
        .ok_or_else(|| PictureError::Other(format!("{}: writing MP4 needs ffmpeg on PATH{hint}", path.display())))?;
    let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("out.mp4");
    let tmp = path.with_file_name(format!(".{name}.tmp{}.mp4", std::process::id()));
    if let Err(e) = write(&ffmpeg, &tmp) {
        let _ = std::fs::remove_file(&tmp);
        return Err(e);
    }
    kinanim_io::commit_temporary(&tmp, path).map_err(|e| PictureError::Other(e.to_string()))
}

/// The session's plots, each as SVG and PNG into `dir`; returns the files written.
pub fn write_plots(session: &SessionView, extra: &[(String, Plot)], dir: &Path) -> Result<Vec<PathBuf>, PictureError> {
    std::fs::create_dir_all(dir)
        .map_err(|e| PictureError::Other(format!("{}: cannot create folder: {e}", dir.display())))?;
    let mut plots: Vec<(String, Plot)> = Vec::new();
    for p in plot::theta_plots(session) {
        let joint = plot::joint_names(session)
            .into_iter()
            .find(|j| p.title.contains(j.as_str()))
            .unwrap_or_else(|| "joint".into());
        plots.push((format!("theta_{joint}"), p));
    }
    for (p, joint) in plot::flexion_plots(session).into_iter().zip(plot::joint_names(session)) {
        plots.push((format!("flexion_{joint}"), p));
    }
    plots.push(("release_speed_angle".into(), plot::release_scatter(session)));
    plots.push(("learning_curve".into(), plot::learning_curve(session)));
    plots.push(("segment_lengths".into(), plot::segment_lengths(session)));
    plots.extend(extra.iter().cloned());
    // Drawn on every core, then written together (one flush for all).
    let files: Vec<(PathBuf, Vec<u8>)> = {
        use rayon::prelude::*;
        plots
            .par_iter()
            .flat_map_iter(|(name, p)| {
                [
                    (dir.join(format!("{name}.svg")), p.to_svg().into_bytes()),
                    (dir.join(format!("{name}.png")), p.to_png(plot::SVG_SIZE.0, plot::SVG_SIZE.1)),
                ]
            })
            .collect()
    };
    kinanim_io::write_atomic_all(&files)?;
    Ok(files.into_iter().map(|(p, _)| p).collect())
}

/// A trial's markers in pixels: lab metres through `calibration`.
pub fn pixel_trial(
    trial: &kinanim_core::Trial,
    calibration: &kinanim_video::plane::Calibration,
) -> crate::track::PixelTrial {
    use crate::track::{PixelMarker, PixelSample};
    // A homography inverted once, not per sample.
    let to_pixel = calibration.pixel_from_lab();
    let markers = trial
        .markers
        .iter()
        .map(|m| PixelMarker {
            name: m.name.clone(),
            samples: (m.positions_m.iter().enumerate())
                .map(|(k, &[x, y, _])| {
                    let [u_px, v_px] = (x.is_finite() && y.is_finite()).then(|| to_pixel(x, y))?;
                    let quality = m.quality.as_ref().and_then(|q| q.get(k).copied()).filter(|q| q.is_finite());
                    let manual = m.provenance.get(k) == Some(&kinanim_core::Provenance::Manual);
                    Some(PixelSample { u_px, v_px, quality, manual })
                })
                .collect(),
        })
        .collect();
    crate::track::PixelTrial { frames: trial.frame_numbers.clone(), markers }
}

/// `kinanim render --video`: the markers drawn over the video's own frames
/// ([`kinanim_render::overlay`]), as H.264 MP4 at the video's size and rate, written to a
/// temporary file renamed into place. The trial's frames are the video's frame indices (as
/// `kinanim track` numbers them, from 0). `chain` names the stick figure's markers in order; a
/// marker named `ball` is the ball. `progress(frames done, frames the container states)` after
/// each frame.
pub fn render_on_video(
    video: &Path,
    trial: &crate::track::PixelTrial,
    chain: &[String],
    out: &Path,
    progress: &dyn Fn(usize, Option<usize>),
) -> Result<PathBuf, PictureError> {
    use kinanim_render::overlay::{overlay_rgb, OverlayFrame, OverlayPoint};
    let info = kinanim_video::source::probe(video, &Default::default())?;
    let sample_of: std::collections::HashMap<i64, usize> =
        trial.frames.iter().enumerate().map(|(k, &f)| (f, k)).collect();
    let point = |i: usize, frame: i64| -> Option<OverlayPoint> {
        let m = &trial.markers[i];
        let p = (*m.samples.get(*sample_of.get(&frame)?)?)?;
        Some(OverlayPoint { name: m.name.clone(), u_px: p.u_px, v_px: p.v_px, quality: p.quality, manual: p.manual })
    };
    let find = |name: &str| trial.markers.iter().position(|m| m.name == name);
    let chain_markers: Vec<Option<usize>> = chain.iter().map(|n| find(n)).collect();
    let ball = find("ball");
    let others: Vec<usize> = (0..trial.markers.len())
        .filter(|&i| trial.markers[i].name != "ball" && !chain.contains(&trial.markers[i].name))
        .collect();
    mp4_into_place(out, " (install it)", |ffmpeg, tmp| {
        let mut writer: Option<(kinanim_render::anim::Mp4Writer, (u32, u32))> = None;
        for frame in kinanim_video::source::open(&info)? {
            let frame = frame?;
            let size = (frame.width, frame.height);
            let (mp4, first) = match writer.as_mut() {
                Some(w) => w,
                None => {
                    let (w, h) = kinanim_render::overlay::even_size(frame.width, frame.height);
                    writer.insert((kinanim_render::anim::Mp4Writer::start(ffmpeg, tmp, w, h, info.rate_hz)?, size))
                }
            };
            if *first != size {
                return Err(kinanim_video::VideoError::Decode {
                    path: video.to_path_buf(),
                    frame: frame.index,
                    message: format!("the frame size changes ({}×{} after {}×{})", size.0, size.1, first.0, first.1),
                }
                .into());
            }
            let at = frame.index as i64;
            let overlay = OverlayFrame {
                chain: chain_markers.iter().map(|m| m.and_then(|i| point(i, at))).collect(),
                others: others.iter().filter_map(|&i| point(i, at)).collect(),
                ball: ball.and_then(|i| point(i, at)),
                label: format!("frame {}  {:.3} s", frame.index, frame.time_s),
            };
            let rgba = overlay_rgb(&frame.rgb, frame.width, frame.height, &overlay).ok_or_else(|| {
                PictureError::Other(format!("{}: frame {}: a frame of no size", video.display(), frame.index))
            })?;
            mp4.write(&rgba)?;
            progress(frame.index + 1, info.frames);
        }
        match writer {
            Some((mp4, _)) => Ok(mp4.finish()?),
            None => Err(kinanim_video::VideoError::NotVideo {
                path: video.to_path_buf(),
                message: "no frame could be decoded".into(),
            }
            .into()),
        }
    })?;
    Ok(out.to_path_buf())
}

/// The largest side of a backdrop frame, pixels: a report of a two-second throw stays a few
/// megabytes.
pub const BACKDROP_MAX_PX: u32 = 640;

/// `kinanim report --video`: the analysed trial's own video frames, laid in its picture plane
/// for the report's viewer ([`kinanim_render::VideoBackdrop`]). Each frame the trial has
/// (`analysis`'s frame numbers are the video's frame indices, as `kinanim track` numbers them
/// from 0) is resampled through `calibration` (the one `track` used: pixels to lab x, y) onto
/// the plane's rectangle the video shows, at most [`BACKDROP_MAX_PX`] on a side (each output
/// pixel the mean of 2 × 2 bilinear samples), and JPEG-encoded. The trial's picture plane
/// must be the lab's x–y plane (a tracked trial's); a pixel outside the video is mid-grey.
pub fn video_backdrop(
    video: &Path,
    analysis: &Analysis,
    calibration: &kinanim_video::plane::Calibration,
    progress: &dyn Fn(usize, Option<usize>),
) -> Result<kinanim_render::VideoBackdrop, PictureError> {
    let o = &analysis.chain.orientation();
    let right = if o.flip_x { o.h.map(|c| -c) } else { o.h };
    let up = o.v;
    if right[2].abs() > 1e-9 || up[2].abs() > 1e-9 {
        return Err(InputError::Usage {
            path: analysis.path.clone(),
            message: format!(
                "the trial is drawn in the plane {}, not the lab's x–y plane a tracked video calibrates: --video needs the x,y plane (--plane x,y)",
                analysis.plane_words()
            ),
        }
        .into());
    }
    let info = kinanim_video::source::probe(video, &Default::default())?;
    let frames = &analysis.trial.frame_numbers;
    let wanted: std::collections::HashMap<i64, usize> = frames.iter().enumerate().map(|(k, &f)| (f, k)).collect();
    let mut jpegs: Vec<Option<Vec<u8>>> = vec![None; frames.len()];
    // Picture (right, up) → lab (x, y) → pixel, and back.
    let to_picture = |px: f64, py: f64| {
        let [x, y] = calibration.to_lab(px, py);
        [x * right[0] + y * right[1], x * up[0] + y * up[1]]
    };
    let mut layout: Option<Layout> = None;
    let mut found = 0usize;
    for frame in kinanim_video::source::open(&info)? {
        let frame = frame?;
        progress(frame.index + 1, info.frames);
        let (w, h) = (frame.width, frame.height);
        let Layout { width_px: bw, height_px: bh, min_m, max_m, frame: size } = match layout {
            Some(l) => l,
            None => *layout.insert(backdrop_layout(w, h, &to_picture, analysis)?),
        };
        if size != (w, h) {
            return Err(kinanim_video::VideoError::Decode {
                path: video.to_path_buf(),
                frame: frame.index,
                message: format!("the frame size changes ({w}×{h} after {}×{})", size.0, size.1),
            }
            .into());
        }
        let Some(&k) = wanted.get(&(frame.index as i64)) else { continue };
        // Backdrop pixel (i, j) → picture (right, up) → lab (x, y) → the frame's pixel.
        let (sx, sy) = ((max_m[0] - min_m[0]) / bw as f64, (max_m[1] - min_m[1]) / bh as f64);
        let picture_from_out = [[sx, 0.0, min_m[0]], [0.0, -sy, max_m[1]], [0.0, 0.0, 1.0]];
        let lab_from_picture = [[right[0], up[0], 0.0], [right[1], up[1], 0.0], [0.0, 0.0, 1.0]];
        let mul = kinanim_video::plane::mul;
        let m = mul(&calibration.pixel_from_lab_matrix(), &mul(&lab_from_picture, &picture_from_out));
        let rgb = kinanim_video::plane::resample(&frame.rgb, w as usize, h as usize, bw as usize, bh as usize, &m);
        let mut jpeg = Vec::new();
        jpeg_encoder::Encoder::new(&mut jpeg, 80)
            .encode(&rgb, bw as u16, bh as u16, jpeg_encoder::ColorType::Rgb)
            .map_err(|e| PictureError::Other(format!("{}: frame {}: JPEG: {e}", video.display(), frame.index)))?;
        jpegs[k] = Some(jpeg);
        found += 1;
        if found == frames.len() {
            // The rest of the video is not the trial's.
            break;
        }
    }
    let Some(Layout { width_px, height_px, min_m, max_m, .. }) = layout else {
        return Err(kinanim_video::VideoError::NotVideo {
            path: video.to_path_buf(),
            message: "no frame could be decoded".into(),
        }
        .into());
    };
    if found < frames.len() {
        let first_missing = jpegs.iter().position(Option::is_none).map_or(0, |k| frames[k]);
        return Err(InputError::Usage {
            path: video.to_path_buf(),
            message: format!(
                "has no frame {first_missing} of {} ({} of its {} frames are not in the video): is it this trial's video?",
                analysis.path.display(),
                frames.len() - found,
                frames.len()
            ),
        }
        .into());
    }
    let source = video.file_name().map_or_else(|| video.display().to_string(), |n| n.to_string_lossy().into_owned());
    Ok(kinanim_render::VideoBackdrop { source, width_px, height_px, min_m, max_m, frames_jpeg: jpegs })
}

/// The backdrop's size and the plane's rectangle it covers, for frames of `frame`'s size.
#[derive(Clone, Copy)]
struct Layout {
    width_px: u32,
    height_px: u32,
    min_m: [f64; 2],
    max_m: [f64; 2],
    frame: (u32, u32),
}

/// The video's corners through the calibration, clipped to 5 m around the trial's markers (a
/// tilted camera's far corners can lie near its horizon).
fn backdrop_layout(
    w: u32,
    h: u32,
    to_picture: &dyn Fn(f64, f64) -> [f64; 2],
    analysis: &Analysis,
) -> Result<Layout, PictureError> {
    let (wf, hf) = (w as f64 - 0.5, h as f64 - 0.5);
    let corners = [(-0.5, -0.5), (wf, -0.5), (-0.5, hf), (wf, hf)].map(|(u, v)| to_picture(u, v));
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for c in corners {
        for a in 0..2 {
            lo[a] = lo[a].min(c[a]);
            hi[a] = hi[a].max(c[a]);
        }
    }
    let (mut mlo, mut mhi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for m in &analysis.chain.points_m(&analysis.trial) {
        for p in m {
            for a in 0..2 {
                if p[a].is_finite() {
                    mlo[a] = mlo[a].min(p[a]);
                    mhi[a] = mhi[a].max(p[a]);
                }
            }
        }
    }
    for a in 0..2 {
        if mlo[a].is_finite() {
            lo[a] = lo[a].max(mlo[a] - 5.0);
            hi[a] = hi[a].min(mhi[a] + 5.0);
        }
    }
    let (ew, eh) = (hi[0] - lo[0], hi[1] - lo[1]);
    if !(ew.is_finite() && eh.is_finite() && ew > 0.0 && eh > 0.0) {
        return Err(InputError::Usage {
            path: analysis.path.clone(),
            message: "the calibration does not place the video's frame around the trial's markers".into(),
        }
        .into());
    }
    let long = BACKDROP_MAX_PX.min(w.max(h)) as f64;
    let (bw, bh) =
        if ew >= eh { (long, (long * eh / ew).round().max(1.0)) } else { ((long * ew / eh).round().max(1.0), long) };
    Ok(Layout { width_px: bw as u32, height_px: bh as u32, min_m: lo, max_m: hi, frame: (w, h) })
}
