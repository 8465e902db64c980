//! `kinanim render` and `kinanim report`, and the pictures `demo` writes.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use kinanim_render::anim::{encode_gif, encode_mp4, write_png_frames};
use kinanim_render::plot::{self, Plot};
use kinanim_render::raster::RenderOptions;
use kinanim_render::SessionView;

use kinanim_pipeline::InputError;

/// A progress bar on a terminal; hidden when stderr is piped.
pub fn progress(len: u64, what: &str) -> ProgressBar {
    let bar = ProgressBar::new(len);
    if let Ok(style) = ProgressStyle::with_template("{prefix:>10} [{bar:30}] {pos}/{len} {msg}") {
        bar.set_style(style.progress_chars("=> "));
    }
    bar.set_prefix(what.to_string());
    bar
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

/// Renders the session to `target`, with a progress bar; returns the files written.
pub fn render_to(session: &SessionView, opts: &RenderOptions, target: &RenderTarget) -> Result<Vec<PathBuf>> {
    let n = kinanim_render::raster::frame_count(session, opts) as u64;
    let bar = progress(n, "render");
    let tick = |done: usize, _total: usize| bar.set_position(done as u64);
    let written = match target {
        RenderTarget::Gif(path) => {
            let bytes = encode_gif(session, opts, tick)?;
            kinanim_io::write_atomic(path, &bytes)?;
            vec![path.clone()]
        }
        RenderTarget::Mp4(path) => {
            let ffmpeg = kinanim_render::anim::find_ffmpeg().ok_or_else(|| {
                anyhow::anyhow!(
                    "{}: writing MP4 needs ffmpeg on PATH (install it, or write .gif or a folder of PNG frames)",
                    path.display()
                )
            })?;
            // ffmpeg writes a temporary file that is renamed into place only when it succeeded.
            let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("out.mp4");
            let tmp = path.with_file_name(format!(".{name}.tmp{}.mp4", std::process::id()));
            let result = encode_mp4(session, opts, &tmp, &ffmpeg, tick);
            if let Err(e) = result {
                let _ = std::fs::remove_file(&tmp);
                return Err(e.into());
            }
            std::fs::rename(&tmp, path).with_context(|| format!("{}: cannot write", path.display()))?;
            vec![path.clone()]
        }
        RenderTarget::Still(path, k) => {
            let bytes = kinanim_render::anim::render_still(session, opts, *k)?;
            kinanim_io::write_atomic(path, &bytes)?;
            vec![path.clone()]
        }
        RenderTarget::Frames(dir) => {
            std::fs::create_dir_all(dir).with_context(|| format!("{}: cannot create folder", dir.display()))?;
            write_png_frames(session, opts, dir, tick)?
        }
    };
    bar.finish_and_clear();
    Ok(written)
}

/// The session's plots, each as SVG and PNG into `dir`; returns the files written.
pub fn write_plots(session: &SessionView, extra: &[(String, Plot)], dir: &Path) -> Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir).with_context(|| format!("{}: cannot create folder", dir.display()))?;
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
