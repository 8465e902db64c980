//! The demo's scoring: every analysed throw of the built-in session against its ground truth,
//! the per-trial summary table and the text the demo prints about it.

use std::fmt::Write;
use std::path::{Path, PathBuf};

use crate::analysis::{Analysis, InputError};

/// Accumulates squared errors.
#[derive(Default, Clone, Copy, Debug)]
struct Rms {
    sum: f64,
    n: usize,
}

impl Rms {
    fn add(&mut self, e: f64) {
        if e.is_finite() {
            self.sum += e * e;
            self.n += 1;
        }
    }
    fn value(&self) -> f64 {
        if self.n == 0 {
            f64::NAN
        } else {
            (self.sum / self.n as f64).sqrt()
        }
    }
}

/// The smallest difference between an angle in radians and one in degrees, degrees.
fn angle_error_deg(got_rad: f64, want_deg: f64) -> f64 {
    let d = (got_rad.to_degrees() - want_deg).rem_euclid(360.0);
    d.min(360.0 - d)
}

/// The header of the demo's `summary.csv`.
const SUMMARY_HEADER: &str = "# kinanim summary\ntrial,block,release_frame,true_release_frame,speed_m_per_s,true_speed_m_per_s,angle_deg,true_angle_deg,height_m,true_height_m,miss_m,true_miss_m,g_fit_m_per_s2,trunk_m,upper_arm_m,forearm_m,hand_m,worst_reconstruction_rms_m\n";

/// The built-in session's analyses scored against its truth, throw by throw.
#[derive(Clone, Debug)]
pub struct DemoScore {
    alpha: [Rms; 3],
    worst_reconstruction_m: f64,
    length_sum_m: [f64; 4],
    /// Per estimator (paper, fit, finger): speed, angle, height errors.
    estimators: [[Rms; 3]; 3],
    frame_hits: usize,
    instant_error_s: Rms,
    cutoffs_hz: Vec<f64>,
    block_miss_m: Vec<Vec<f64>>,
    trials: usize,
    summary_csv: String,
}

impl DemoScore {
    /// For a session of `trials` throws in blocks of 30.
    pub fn new(trials: usize) -> DemoScore {
        DemoScore {
            alpha: [Rms::default(); 3],
            worst_reconstruction_m: 0.0,
            length_sum_m: [0.0; 4],
            estimators: [[Rms::default(); 3]; 3],
            frame_hits: 0,
            instant_error_s: Rms::default(),
            cutoffs_hz: Vec::new(),
            block_miss_m: vec![Vec::new(); trials.div_ceil(30).max(1)],
            trials: 0,
            summary_csv: SUMMARY_HEADER.to_string(),
        }
    }

    /// Scores one analysed throw against the throw it was made from.
    pub fn add(&mut self, a: &Analysis, t: &kinanim_synth::Throw) -> Result<(), InputError> {
        let tt = &t.truth;
        for c in &a.cleaning.cutoffs {
            self.cutoffs_hz.extend(c.cutoff_hz.iter().flatten());
        }
        let k = a.kinematics()?;
        for (j, (joint, truth)) in k.joints.iter().zip(&tt.joints).enumerate().take(3) {
            for (got, want) in joint.alpha_rad.iter().zip(&truth.alpha_deg) {
                self.alpha[j].add(angle_error_deg(*got, *want));
            }
        }
        let rec = a.summary.reconstruction_rms_m.iter().copied().fold(0.0, f64::max);
        self.worst_reconstruction_m = self.worst_reconstruction_m.max(rec);
        let lengths: Vec<f64> = a.summary.segments.iter().map(|s| s.length_m.0).collect();
        for (sum, l) in self.length_sum_m.iter_mut().zip(&lengths) {
            *sum += l;
        }
        let r = a.release.as_ref().ok_or_else(|| InputError::Usage {
            path: a.path.clone(),
            message: "the demo session always has a release, this throw has none".into(),
        })?;
        self.instant_error_s.add(a.trial.start_time_s + r.time_s - tt.release_time_s);
        let frame = a.trial.frame_numbers[r.index];
        if frame == tt.release_frame {
            self.frame_hits += 1;
        }
        let states = [r.paper.map(|p| p.0), r.fit.map(|f| f.state), r.finger];
        for (k, st) in states.iter().enumerate() {
            if let Some(st) = st {
                self.estimators[k][0].add(st.speed_m_per_s() - tt.release_speed_m_per_s);
                self.estimators[k][1].add(st.angle_rad().to_degrees() - tt.release_angle_deg);
                self.estimators[k][2].add(st.position_m[1] - tt.release_height_m);
            }
        }
        let miss = r.outcome.map_or(f64::NAN, |o| o.miss_m);
        let last = self.block_miss_m.len() - 1;
        self.block_miss_m[(tt.block.max(1) - 1).min(last)].push(miss);
        let g = r.gravity.as_ref().map_or(f64::NAN, |g| g.g_fit_m_per_s2);
        let f = kinanim_io::fmt_f64;
        let length = |k: usize| f(lengths.get(k).copied().unwrap_or(f64::NAN));
        _ = writeln!(
            self.summary_csv,
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            tt.trial,
            tt.block,
            frame,
            tt.release_frame,
            f(r.state.speed_m_per_s()),
            f(tt.release_speed_m_per_s),
            f(r.state.angle_rad().to_degrees()),
            f(tt.release_angle_deg),
            f(r.state.position_m[1]),
            f(tt.release_height_m),
            f(miss),
            f(tt.miss_m),
            f(g),
            length(0),
            length(1),
            length(2),
            length(3),
            f(rec)
        );
        self.trials += 1;
        Ok(())
    }

    /// `summary.csv`: one row per throw, estimated beside true.
    pub fn summary_csv(&self) -> &str {
        &self.summary_csv
    }

    /// What the demo prints about the session's analysis against its truth.
    pub fn text(&self, spec: &kinanim_synth::SessionSpec, truth_lengths_m: [f64; 4]) -> String {
        let mut out = String::new();
        let n = self.trials.max(1) as f64;
        let mut cutoffs = self.cutoffs_hz.clone();
        cutoffs.sort_by(f64::total_cmp);
        _ = writeln!(
            out,
            "kinanim demo: {} underhand throws at {} frames/s, {} mm digitizing noise (seed {})",
            self.trials, spec.sample_rate_hz, spec.noise_mm, spec.seed
        );
        if let (Some(lo), Some(hi)) = (cutoffs.first(), cutoffs.last()) {
            _ = writeln!(
                out,
                "  filter: Winter's residual analysis per coordinate, cutoffs {:.2}–{:.2} Hz (median {:.2} Hz); gaps up to 5 frames filled",
                lo,
                hi,
                cutoffs[cutoffs.len() / 2]
            );
        }
        _ = writeln!(
            out,
            "  segment lengths (mean over throws; truth from Winter's proportions, H = {} m):",
            spec.body_height_m
        );
        for (k, name) in ["trunk", "upper arm", "forearm", "hand"].iter().enumerate() {
            _ = writeln!(
                out,
                "    {:<10} {:.4} m   (truth {:.4} m)",
                name,
                self.length_sum_m[k] / n,
                truth_lengths_m[k]
            );
        }
        _ = writeln!(out, "  joint angle α error against ground truth (RMS over all frames, filtered):");
        for (j, name) in ["shoulder", "elbow", "wrist"].iter().enumerate() {
            _ = writeln!(out, "    {:<10} {:.3}°", name, self.alpha[j].value());
        }
        _ = writeln!(
            out,
            "  reconstruction from mean segment lengths: worst marker RMS {:.2} mm (the error the paper ignored)",
            self.worst_reconstruction_m * 1e3
        );
        _ = writeln!(
            out,
            "  release (the ball leaves between frames): frame exact in {} of {} throws, instant RMS error {:.2} ms",
            self.frame_hits,
            self.trials,
            self.instant_error_s.value() * 1e3
        );
        _ = writeln!(out, "  release estimators against truth at the instant (RMS):   speed       angle     height");
        for (k, name) in ["paper", "fit", "finger"].iter().enumerate() {
            let e = &self.estimators[k];
            _ = writeln!(
                out,
                "    {:<8} {:>28.3} m/s {:>7.2}° {:>8.1} mm",
                name,
                e[0].value(),
                e[1].value(),
                e[2].value() * 1e3
            );
        }
        _ = writeln!(out, "  miss at the wall (fit estimator), per block of 30 throws:");
        for (b, m) in self.block_miss_m.iter().enumerate() {
            let (mean, sd_pop) = kinanim_kinematics::mean_sd(m.iter().copied());
            // Sample SD (n − 1): the one convention of every miss SD kinanim reports.
            let k = m.iter().filter(|v| v.is_finite()).count() as f64;
            let sd = if k > 1.0 { sd_pop * (k / (k - 1.0)).sqrt() } else { f64::NAN };
            let abs = m.iter().map(|x| x.abs()).sum::<f64>() / m.len().max(1) as f64;
            _ = writeln!(out, "    block {}: mean {:+.3} m, SD {:.3} m, mean |miss| {:.3} m", b + 1, mean, sd, abs);
        }
        out
    }
}

/// `text` indented by two spaces, line by line (the demo's sub-tables).
pub fn indented(text: &str) -> String {
    text.lines().map(|l| format!("  {l}\n")).collect()
}

/// Where and how the demo runs.
#[derive(Clone, Debug)]
pub struct DemoOptions {
    /// The folder everything goes in (`session/`, `kinematics/`, `plots/`, the report …).
    pub out: PathBuf,
    pub seed: u64,
    /// Also the estimator and noise studies (`sensitivity.json`).
    pub sensitivity: bool,
}

/// What can go wrong in the demo.
#[derive(Debug, thiserror::Error)]
pub enum DemoError {
    #[error("{0}")]
    Input(#[from] InputError),
    #[error("{0}")]
    Gltf(#[from] kinanim_export::GltfError),
    #[error("{0}")]
    Write(#[from] kinanim_io::WriteError),
    #[error("{0}")]
    Picture(#[from] crate::pictures::PictureError),
    /// A folder the system refused (or a file in its way).
    #[error("{0}")]
    Io(String),
}

fn create_dir(path: &Path) -> Result<(), DemoError> {
    if path.exists() && !path.is_dir() {
        return Err(DemoError::Io(format!("{}: cannot create folder: a file is in the way", path.display())));
    }
    std::fs::create_dir_all(path).map_err(|e| DemoError::Io(format!("{}: cannot create folder: {e}", path.display())))
}

/// `value` as the JSON file `path` will hold.
fn json_bytes(path: &Path, value: &impl serde::Serialize) -> Result<Vec<u8>, DemoError> {
    crate::json_file(value).map_err(|e| DemoError::Io(format!("{}: {e}", path.display())))
}

fn write_json(path: &Path, value: &impl serde::Serialize) -> Result<(), DemoError> {
    let bytes = json_bytes(path, value)?;
    kinanim_io::write_atomic(path, &bytes)?;
    Ok(())
}

/// Writes a synthetic session's trials (CSV) and its truth (`truth.json`) into `out` (which must
/// exist); returns the throws and their files.
pub fn write_session(
    spec: &kinanim_synth::SessionSpec,
    out: &Path,
) -> Result<(Vec<kinanim_synth::Throw>, Vec<PathBuf>), kinanim_io::WriteError> {
    let (throws, truth) = kinanim_synth::session(spec);
    let mut paths = Vec::with_capacity(throws.len());
    let mut files = Vec::with_capacity(throws.len() + 1);
    for t in &throws {
        let p = out.join(&t.truth.file);
        files.push((p.clone(), kinanim_io::trial_bytes(&p, &t.trial)?));
        paths.push(p);
    }
    let truth_path = out.join("truth.json");
    let bytes = crate::json_file(&truth)
        .map_err(|e| kinanim_io::WriteError::Io { path: truth_path.clone(), source: std::io::Error::other(e) })?;
    files.push((truth_path, bytes));
    // Written, then flushed together (one syncfs), then renamed.
    kinanim_io::write_atomic_all(&files)?;
    Ok((throws, paths))
}

/// The demo (`kinanim demo`): the built-in session synthesized and written as CSV, every throw
/// read back and analysed as a user's file would be (filter `auto`, gaps up to 5 frames), scored
/// against its truth; the per-trial outputs, the summary, the session and coordination tables,
/// the early-against-late GIF and .glb, the plots and the report written into `options.out`.
/// `progress(what, done, total)` reports the analysis and the rendering. Returns the text the
/// demo prints.
pub fn run(options: &DemoOptions, progress: &dyn Fn(&str, usize, usize)) -> Result<String, DemoError> {
    use crate::analysis::{analyze_trial, Analysis, AnalyzeSettings, ReleaseSettings};
    use kinanim_ball::Target;
    use kinanim_io::ReadOptions;
    use kinanim_kinematics::{Model, Options};
    use kinanim_signal::trial::{Cleaning, Cutoff};
    use kinanim_synth::SessionSpec;
    let spec = SessionSpec { seed: options.seed, ..SessionSpec::default() };
    let session_dir = options.out.join("session");
    create_dir(&session_dir)?;
    let (throws, paths) = write_session(&spec, &session_dir)?;
    let settings = AnalyzeSettings {
        read: ReadOptions::default(),
        model: Model::arm5(),
        auto_model: false,
        kinematics: Options::default(),
        cleaning: Cleaning { cutoff: Cutoff::Auto, max_gap_frames: 5, ..Cleaning::default() },
        release: ReleaseSettings::default(),
        model_markers_only: true,
    };
    let kin_dir = options.out.join("kinematics");
    create_dir(&kin_dir)?;
    let mut score = crate::demo::DemoScore::new(throws.len());
    // The first and the last throw go into an animation together.
    let mut early_late: Vec<kinanim_export::Character> = Vec::new();
    let mut analyses: Vec<Analysis> = Vec::with_capacity(throws.len());
    let n = throws.len();
    // Analyze what was written, as a user would: the throws on every core, in order.
    let analysed: Vec<Result<(Analysis, [(PathBuf, Vec<u8>); 2]), DemoError>> = {
        use rayon::prelude::*;
        paths
            .par_iter()
            .map(|p| {
                let trial = kinanim_io::read_trial(p, &settings.read).map_err(InputError::from)?;
                let a = analyze_trial(p, trial, &settings)?;
                let s = crate::inputs::stem(p);
                let json_path = kin_dir.join(format!("{s}.json"));
                let json = json_bytes(&json_path, &a.report())?;
                let csv = (kin_dir.join(format!("{s}.angles.csv")), a.angles_csv().into_bytes());
                Ok((a, [(json_path, json), csv]))
            })
            .collect()
    };
    let mut files = Vec::with_capacity(2 * n);
    for (k, (r, t)) in analysed.into_iter().zip(&throws).enumerate() {
        progress("analyze", k + 1, n);
        let (a, outputs) = r?;
        files.extend(outputs);
        score.add(&a, t)?;
        if t.truth.trial == 1 || t.truth.trial == throws.len() {
            early_late.push(a.character()?);
        }
        analyses.push(a);
    }
    kinanim_io::write_atomic_all(&files)?;
    let rows = crate::session::session_rows(&analyses, 30)?;
    let coord_options = kinanim_coord::CoordOptions::default();
    // Pictures: early (first block) against late (last block) throws, plots, the report.
    let session = crate::view::session_view(&analyses, 30)?;
    let n_trials = session.trials.len();
    let pick: Vec<usize> = (0..n_trials.min(10)).chain(n_trials.saturating_sub(10).max(10)..n_trials).collect();
    let early_late_view = kinanim_render::SessionView {
        trials: pick.iter().map(|&k| session.trials[k].clone()).collect(),
        target: session.target,
        plane: session.plane.clone(),
    };
    let gif_path = options.out.join("early_late.gif");
    let render_opts = kinanim_render::raster::RenderOptions {
        width_px: 640,
        height_px: 360,
        layout: kinanim_render::raster::Layout::Overlay,
        color_by: kinanim_render::ColorBy::Block,
        ..kinanim_render::raster::RenderOptions::default()
    };
    // The animation is drawn on one core while the others coordinate and make every other
    // file (the plots, the report, coord.json, the .glb): none of them needs the animation.
    let cores = kinanim_core::threads::budget();
    let plots_dir = options.out.join("plots");
    let report_path = options.out.join("report.html");
    let coord_path = options.out.join("coord.json");
    let glb_path = options.out.join("early_late.glb");
    let (rendered, made) = std::thread::scope(|s| {
        let gif = s.spawn(|| {
            kinanim_core::threads::with_budget(1, || {
                crate::pictures::render_to(
                    &early_late_view,
                    &render_opts,
                    &crate::pictures::RenderTarget::Gif(gif_path.clone()),
                    &|_, _| {},
                )
            })
        });
        let made = kinanim_core::threads::with_budget(cores.saturating_sub(1).max(1), || -> Result<_, DemoError> {
            let (blocks, skipped) = crate::session::coordinate(&rows, &coord_options)?;
            let coord_plots = crate::view::coord_plots(&blocks);
            let plot_files = crate::pictures::write_plots(&session, &coord_plots, &plots_dir)?;
            // Coloured by block, as the GIF: a throw has one colour in every picture of the demo.
            let mut report_options = kinanim_render::report::ReportOptions {
                title: "kinanim demo: 150 underhand throws".into(),
                color_by: kinanim_render::ColorBy::Block,
                ..Default::default()
            };
            report_options.extra_sections.push(crate::view::coord_section(&blocks, &coord_plots));
            let report = kinanim_render::report::report_html(&session, &report_options).into_bytes();
            let coord_json = crate::session::coord_json(&rows, &blocks, &skipped, &coord_options);
            let coord_bytes = json_bytes(&coord_path, &coord_json)?;
            let glb_options = kinanim_export::gltf::GlbOptions {
                layout: kinanim_export::gltf::Layout::Overlay,
                target: Some(Target::default()),
                ..Default::default()
            };
            let glb = kinanim_export::gltf::to_glb(&early_late, &glb_options)?;
            Ok((blocks, plot_files, report, coord_json, coord_bytes, glb))
        });
        (gif.join(), made)
    });
    let (blocks, plot_files, report, coord_json, coord_bytes, glb) = made?;
    match rendered {
        Ok(r) => _ = r?,
        Err(_) => return Err(DemoError::Io(format!("{}: drawing the animation failed", gif_path.display()))),
    }
    progress("render", 1, 1);
    // Written, then flushed together (one syncfs), then renamed.
    kinanim_io::write_atomic_all(&[
        (report_path.clone(), report),
        (options.out.join("session.csv"), crate::session::session_csv(&rows).into_bytes()),
        (coord_path, coord_bytes),
        (options.out.join("summary.csv"), score.summary_csv().as_bytes().to_vec()),
        (glb_path.clone(), glb),
    ])?;
    let mut text = score.text(&spec, throws[0].truth.segment_lengths_m);
    _ = writeln!(
        text,
        "  coordination of release variables (fit estimator; ICRV 1000 permutations, UCM standardized):"
    );
    let indented = crate::demo::indented;
    text.push_str(&indented(&crate::session::block_table(&blocks)));
    text.push_str(&indented(&crate::session::details_text(&coord_json)));
    if options.sensitivity {
        let estimators = crate::session::estimator_sensitivity(&analyses, &coord_options);
        let noise = crate::session::noise_study(options.seed, &settings, &coord_options)?;
        _ = writeln!(text, "  coordination under each release estimator (exact ICRV; no bootstrap):");
        text.push_str(&indented(&crate::session::sensitivity_text(&estimators)));
        _ = writeln!(text, "  exact ICRV against digitizing noise (the same throws re-digitized):");
        text.push_str(&indented(&crate::session::noise_study_text(&noise)));
        write_json(
            &options.out.join("sensitivity.json"),
            &serde_json::json!({ "estimators": estimators, "noise_study": noise }),
        )?;
    }
    _ = writeln!(text, "wrote:");
    _ = writeln!(text, "  {}  ({} trials as CSV, truth.json)", session_dir.display(), throws.len());
    _ = writeln!(text, "  {}  (per-trial .json and .angles.csv)", kin_dir.display());
    _ = writeln!(text, "  {}", options.out.join("summary.csv").display());
    _ = writeln!(
        text,
        "  {}  and coord.json (release variables per trial; indices per block)",
        options.out.join("session.csv").display()
    );
    _ = writeln!(
        text,
        "  {}  (throws 1 and {} overlaid: skinned arm, ball, target; open in Blender or any glTF viewer)",
        glb_path.display(),
        throws.len()
    );
    _ = writeln!(
        text,
        "  {}  (the first and the last 10 throws overlaid at release, coloured by block)",
        gif_path.display()
    );
    if options.sensitivity {
        _ = writeln!(
            text,
            "  {}  (indices under each estimator and against digitizing noise)",
            options.out.join("sensitivity.json").display()
        );
    }
    _ = writeln!(text, "  {}  ({} plots as SVG and PNG: angles per block, release speed against angle, learning curve, segment lengths, coordination)", plots_dir.display(), plot_files.len() / 2);
    _ = writeln!(text, "open:");
    _ = writeln!(
        text,
        "  {}  (play the throws, pick any to overlay, angle plots, tables, coordination)",
        report_path.display()
    );
    Ok(text)
}
