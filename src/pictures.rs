//! `kinanim render` and `kinanim report`, and the pictures `demo` writes.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use kinanim_render::anim::{encode_gif, encode_mp4, write_png_frames};
use kinanim_render::plot::{self, Plot, Series, SeriesKind};
use kinanim_render::raster::RenderOptions;
use kinanim_render::SessionView;

use crate::analysis::{Analysis, InputError};

/// A progress bar on a terminal; hidden when stderr is piped.
pub fn progress(len: u64, what: &str) -> ProgressBar {
    let bar = ProgressBar::new(len);
    if let Ok(style) = ProgressStyle::with_template("{prefix:>10} [{bar:30}] {pos}/{len} {msg}") {
        bar.set_style(style.progress_chars("=> "));
    }
    bar.set_prefix(what.to_string());
    bar
}

/// The session view of analysed trials, trial k in block `k / per_block + 1`.
pub fn session_view(analyses: &[Analysis], per_block: usize) -> Result<SessionView, InputError> {
    let mut trials =
        analyses.iter().enumerate().map(|(k, a)| a.view(k / per_block.max(1) + 1)).collect::<Result<Vec<_>, _>>()?;
    // Trials are labelled as their outputs are named: `d1/trial` and `d2/trial`, not "trial" twice.
    let paths: Vec<std::path::PathBuf> = analyses.iter().map(|a| a.path.clone()).collect();
    for (t, name) in trials.iter_mut().zip(crate::cli::output_names(&paths)) {
        t.character.name = name.to_string_lossy().replace('\\', "/");
    }
    let target = crate::analysis::session_target(analyses);
    let plane = analyses.first().map(|a| a.plane_words()).unwrap_or_default();
    Ok(SessionView { trials, target, plane })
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
            let ffmpeg = kinanim_core::tools::find("ffmpeg").ok_or_else(|| {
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

/// Plots of each coordination index per block.
pub fn coord_plots(blocks: &[kinanim_coord::BlockResult]) -> Vec<(String, Plot)> {
    let line = |name: &str, color: [u8; 3], pts: Vec<[f64; 2]>, dashed: bool| Series {
        name: name.into(),
        color,
        kind: SeriesKind::Line { points: pts, band: vec![], dashed, dots: true },
        in_legend: true,
    };
    let per = |f: &dyn Fn(&kinanim_coord::BlockResult) -> f64| -> Vec<[f64; 2]> {
        blocks.iter().map(|b| [b.block as f64, f(b)]).collect()
    };
    let base = |title: &str, y: &str| Plot {
        title: title.into(),
        subtitle: String::new(),
        x_label: "practice block".into(),
        y_label: y.into(),
        series: vec![],
        h_lines: vec![],
        v_lines: vec![],
        color_bar: None,
    };
    let mut icrv = base("ICRV per block (covariation by randomization)", "ICRV (surrogate / actual variance)");
    icrv.subtitle = "> 1: release variables covary so that their errors compensate".into();
    icrv.series.push(line("ICRV", [0x1f, 0x77, 0xb4], per(&|b| b.icrv.index), false));
    icrv.h_lines.push(1.0);
    let mut ucm = base("UCM per block", "ΔV = (V_UCM − V_ORT) / V_TOT");
    let standardized = blocks.first().is_none_or(|b| b.ucm.standardized);
    ucm.subtitle = if standardized {
        "standardized variables, per degree of freedom".into()
    } else {
        "raw units (m/s, rad, m), per degree of freedom".into()
    };
    ucm.series.push(line("ΔV", [0x2c, 0xa0, 0x2c], per(&|b| b.ucm.delta_v), false));
    ucm.h_lines.push(0.0);
    let mut tnc = base("TNC costs per block", "cost (m of mean |miss|)");
    tnc.series.push(line("T (tolerance)", [0x94, 0x67, 0xbd], per(&|b| b.tnc.t_cost_m), false));
    tnc.series.push(line("N (noise)", [0x8c, 0x56, 0x4b], per(&|b| b.tnc.n_cost_m), false));
    tnc.series.push(line("C (covariation)", [0xd6, 0x27, 0x28], per(&|b| b.tnc.c_cost_m), false));
    tnc.series.push(line("miss SD", [0x7f, 0x7f, 0x7f], per(&|b| b.miss_sd_m), true));
    tnc.h_lines.push(0.0);
    vec![("coord_icrv".into(), icrv), ("coord_ucm".into(), ucm), ("coord_tnc".into(), tnc)]
}

/// The coordination section of the report: the per-block table and the index plots.
pub fn coord_section(blocks: &[kinanim_coord::BlockResult], plots: &[(String, Plot)]) -> (String, String) {
    let mut html = String::from(
        "<p>Per practice block: ICRV (mean surrogate variance of the miss after permuting each release variable independently, over the actual variance; &gt; 1 means compensating covariation; the exact index over every shuffle with its seeded bootstrap 95&nbsp;% interval), TNC costs (Müller &amp; Sternad 2004) and UCM ΔV (Scholz &amp; Schöner 1999) with its interval. Each throw from its own release x.</p>\n<table class=\"coord\"><thead><tr><th>block</th><th>trials</th><th>miss SD (m)</th><th>ICRV</th><th>p</th><th>exact ICRV [95 % CI]</th><th>ΔV [95 % CI]</th><th>T (m)</th><th>N (m)</th><th>C (m)</th></tr></thead><tbody>\n",
    );
    let ci = |c: Option<[f64; 2]>, d: usize| c.map_or(String::new(), |[lo, hi]| format!(" [{lo:.d$}, {hi:.d$}]"));
    for b in blocks {
        html.push_str(&format!(
            "<tr><td>{}</td><td>{}–{}</td><td>{:.3}</td><td>{:.2}</td><td>{}</td><td>{:.2}{}</td><td>{:.3}{}</td><td>{:.3}</td><td>{:.3}</td><td>{:.3}</td></tr>\n",
            b.block,
            b.trials.start + 1,
            b.trials.end,
            b.miss_sd_m,
            b.icrv.index,
            crate::coord::p_text(&b.icrv).trim_start_matches("p ").replace('≤', "&le;"),
            b.icrv.exact_index,
            ci(b.icrv_ci95, 2),
            b.ucm.delta_v,
            ci(b.delta_v_ci95, 3),
            b.tnc.t_cost_m,
            b.tnc.n_cost_m,
            b.tnc.c_cost_m
        ));
    }
    html.push_str("</tbody></table>\n<div class=\"coord-plots\">\n");
    for (_, p) in plots {
        html.push_str(&p.to_svg_sized(560, 350));
        html.push('\n');
    }
    html.push_str("</div>\n");
    ("Coordination across throws".into(), html)
}
