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
/// through `write(ffmpeg, temporary file)`, renamed to `path` only when it succeeded.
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
    std::fs::rename(&tmp, path).map_err(|e| PictureError::Other(format!("{}: cannot write: {e}", path.display())))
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
    let mut written = Vec::new();
    for (name, p) in &plots {
        let svg = dir.join(format!("{name}.svg"));
        kinanim_io::write_atomic(&svg, p.to_svg().as_bytes())?;
        let png = dir.join(format!("{name}.png"));
        kinanim_io::write_atomic(&png, &p.to_png(plot::SVG_SIZE.0, plot::SVG_SIZE.1))?;
        written.push(svg);
        written.push(png);
    }
    Ok(written)
}

/// A trial's markers in pixels: lab metres through `calibration`.
pub fn pixel_trial(
    trial: &kinanim_core::Trial,
    calibration: &kinanim_video::plane::Calibration,
) -> crate::track::PixelTrial {
    use crate::track::{PixelMarker, PixelSample};
    let markers = trial
        .markers
        .iter()
        .map(|m| PixelMarker {
            name: m.name.clone(),
            samples: (m.positions_m.iter().enumerate())
                .map(|(k, &[x, y, _])| {
                    let [u_px, v_px] = (x.is_finite() && y.is_finite()).then(|| calibration.to_pixel(x, y))?;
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
